//! The standard `process_*` metrics (CPU seconds, resident memory, threads, open fds, start
//! time), read from Linux `/proc/self` on each scrape; the start time once, at launch.
//!
//! The start time needs `btime` from `/proc/stat`, which systemd's `ProcSubset=pid` hides:
//! then the wall clock when the metrics are built (daemon start, before the first PLC
//! connection) stands in, so `process_start_time_seconds` is never 0 and still moves on
//! every restart.
//!
//! The `prometheus` crate's own process collector needs the `procfs` crate, which this project
//! does not carry; the few fields needed are parsed here instead. The names are the ones every
//! Prometheus client library uses (no `antisway_` prefix), so stock dashboards and alerts on
//! `process_resident_memory_bytes` work unchanged.

use prometheus::{Counter, Gauge, IntGauge, Registry};

use super::metrics_error::MetricsError;

/// Clock ticks per second of `/proc/<pid>/stat` times (`USER_HZ`). It is 100 on every
/// mainstream Linux architecture (x86, arm, arm64, riscv, ppc, s390); reading it would need
/// `sysconf(_SC_CLK_TCK)`, i.e. unsafe FFI, which this crate forbids.
const USER_HZ: f64 = 100.0;

/// The fields of `/proc/self/stat` we export.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ProcStat {
    /// User + system CPU time of all threads [s].
    pub cpu_seconds: f64,
    /// Number of threads.
    pub threads: i64,
    /// Start time after boot [s].
    pub start_after_boot_seconds: f64,
    /// Virtual memory size [bytes].
    pub virtual_bytes: f64,
}

/// Parse `/proc/<pid>/stat`. The command name (field 2) is in parentheses and may contain
/// spaces or parentheses, so fields are counted from the last `)`.
pub(crate) fn parse_stat(text: &str) -> Option<ProcStat> {
    let (_, rest) = text.rsplit_once(')')?;
    let f: Vec<&str> = rest.split_whitespace().collect();
    // f[0] is field 3 (state); field N is f[N - 3].
    let num = |field: usize| -> Option<f64> { f.get(field - 3)?.parse::<f64>().ok() };
    Some(ProcStat {
        cpu_seconds: (num(14)? + num(15)?) / USER_HZ,
        threads: f.get(20 - 3)?.parse().ok()?,
        start_after_boot_seconds: num(22)? / USER_HZ,
        virtual_bytes: num(23)?,
    })
}

/// `VmRSS` from `/proc/<pid>/status`, in bytes (the file gives kB).
pub(crate) fn parse_status_rss(text: &str) -> Option<f64> {
    let line = text.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

/// `btime` (boot time, Unix seconds) from `/proc/stat`.
pub(crate) fn parse_boot_time(text: &str) -> Option<f64> {
    let line = text.lines().find(|l| l.starts_with("btime "))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// `process_start_time_seconds`: boot time + the process' start after boot when `/proc`
/// shows both, else `now` (Unix seconds, taken at launch).
pub(crate) fn start_time_seconds(
    self_stat: Option<&str>,
    proc_stat: Option<&str>,
    now: f64,
) -> f64 {
    match (
        self_stat.and_then(parse_stat),
        proc_stat.and_then(parse_boot_time),
    ) {
        (Some(s), Some(boot)) => boot + s.start_after_boot_seconds,
        _ => now,
    }
}

/// The process start time, read now (call once, at launch).
fn read_start_time() -> f64 {
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64());
    start_time_seconds(
        std::fs::read_to_string("/proc/self/stat").ok().as_deref(),
        std::fs::read_to_string("/proc/stat").ok().as_deref(),
        now,
    )
}

/// The `process_*` metric handles; [`ProcessMetrics::refresh`] runs at scrape time.
#[derive(Clone)]
pub(crate) struct ProcessMetrics {
    cpu: Counter,
    rss: Gauge,
    vsize: Gauge,
    threads: IntGauge,
    open_fds: IntGauge,
}

impl ProcessMetrics {
    pub(crate) fn register(registry: &Registry) -> Result<Self, MetricsError> {
        let cpu = Counter::new(
            "process_cpu_seconds_total",
            "Total user and system CPU time spent in seconds.",
        )?;
        let rss = Gauge::new(
            "process_resident_memory_bytes",
            "Resident memory size in bytes.",
        )?;
        let vsize = Gauge::new(
            "process_virtual_memory_bytes",
            "Virtual memory size in bytes.",
        )?;
        let threads = IntGauge::new("process_threads", "Number of OS threads in the process.")?;
        let open_fds = IntGauge::new("process_open_fds", "Number of open file descriptors.")?;
        let start_time = Gauge::new(
            "process_start_time_seconds",
            "Start time of the process since unix epoch in seconds.",
        )?;
        registry.register(Box::new(cpu.clone()))?;
        registry.register(Box::new(rss.clone()))?;
        registry.register(Box::new(vsize.clone()))?;
        registry.register(Box::new(threads.clone()))?;
        registry.register(Box::new(open_fds.clone()))?;
        registry.register(Box::new(start_time.clone()))?;
        start_time.set(read_start_time());
        let me = Self {
            cpu,
            rss,
            vsize,
            threads,
            open_fds,
        };
        me.refresh();
        Ok(me)
    }

    /// Re-read `/proc/self`. A missing or unparsable file (not Linux, a locked-down /proc)
    /// leaves the previous values: the scrape must not fail because of it.
    pub(crate) fn refresh(&self) {
        if let Some(s) = std::fs::read_to_string("/proc/self/stat")
            .ok()
            .as_deref()
            .and_then(parse_stat)
        {
            // A counter only goes up: add the increase since the last scrape.
            let delta = s.cpu_seconds - self.cpu.get();
            if delta > 0.0 {
                self.cpu.inc_by(delta);
            }
            self.threads.set(s.threads);
            self.vsize.set(s.virtual_bytes);
        }
        if let Some(rss) = std::fs::read_to_string("/proc/self/status")
            .ok()
            .as_deref()
            .and_then(parse_status_rss)
        {
            self.rss.set(rss);
        }
        if let Ok(dir) = std::fs::read_dir("/proc/self/fd") {
            // The directory handle itself is one of the entries; do not count it.
            let n = dir.count().saturating_sub(1);
            self.open_fds.set(i64::try_from(n).unwrap_or(i64::MAX));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_a_stat_line_with_a_hostile_comm() {
        // Field layout from proc(5); comm contains spaces and a ')'.
        let line = "4242 (anti sway) x) S 1 4242 4242 0 -1 4194560 600 0 0 0 \
                    250 50 0 0 20 0 7 0 123456 987654321 2500 18446744073709551615";
        let s = parse_stat(line).unwrap();
        assert_eq!(s.cpu_seconds, 3.0); // (250 + 50) / 100
        assert_eq!(s.threads, 7);
        assert_eq!(s.start_after_boot_seconds, 1234.56);
        assert_eq!(s.virtual_bytes, 987_654_321.0);
        assert_eq!(parse_stat("garbage"), None);
        assert_eq!(parse_stat("1 (x) S 1 2"), None);
    }

    #[test]
    fn parses_status_and_boot_time() {
        let status = "Name:\tantisway\nVmPeak:\t  9000 kB\nVmRSS:\t    5120 kB\nThreads:\t3\n";
        assert_eq!(parse_status_rss(status), Some(5120.0 * 1024.0));
        assert_eq!(parse_status_rss("Name: x\n"), None);
        assert_eq!(
            parse_boot_time("cpu  1 2 3\nbtime 1765600000\nprocesses 9\n"),
            Some(1_765_600_000.0)
        );
    }

    #[test]
    fn start_time_falls_back_to_launch_time_without_proc_stat() {
        let line = "4242 (antisway) S 1 4242 4242 0 -1 4194560 600 0 0 0 \
                    250 50 0 0 20 0 7 0 123456 987654321 2500 18446744073709551615";
        let boot = "cpu  1 2 3\nbtime 1765600000\n";
        assert_eq!(
            start_time_seconds(Some(line), Some(boot), 5.0),
            1_765_600_000.0 + 1234.56
        );
        // ProcSubset=pid: /proc/stat is absent; the launch time stands in, never 0.
        let now = 1_765_700_000.5;
        assert_eq!(start_time_seconds(Some(line), None, now), now);
        assert_eq!(start_time_seconds(None, Some(boot), now), now);
        assert_eq!(start_time_seconds(Some(line), Some("cpu 1\n"), now), now);
    }

    #[test]
    fn real_proc_self_values_are_plausible() {
        let r = Registry::new();
        let p = ProcessMetrics::register(&r).unwrap();
        // Burn a little CPU and allocate, then refresh.
        let v: Vec<u64> = (0..2_000_000u64).map(|x| x.wrapping_mul(31)).collect();
        assert!(v.iter().sum::<u64>() > 0);
        p.refresh();
        let rss = p.rss.get();
        assert!(rss > 1e6 && rss < 4e9, "rss {rss}");
        assert!(p.threads.get() >= 1);
        assert!(p.open_fds.get() >= 3, "stdin/out/err at least");
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_secs_f64();
        let text = prometheus::TextEncoder::new()
            .encode_to_string(&r.gather())
            .unwrap();
        let start: f64 = text
            .lines()
            .find_map(|l| l.strip_prefix("process_start_time_seconds "))
            .unwrap()
            .parse()
            .unwrap();
        assert!(
            start > now - 3600.0 && start <= now + 1.0,
            "start {start} now {now}"
        );
        let cpu1 = p.cpu.get();
        assert!(cpu1 >= 0.0);
        p.refresh();
        assert!(p.cpu.get() >= cpu1, "counter must not go down");
    }
}
