//! The table `antisway run --bench-seconds N` prints: the daemon's own cycle samples
//! (`daemon::stats::CycleStats`, recorded by the cycle) summed into quantiles, against the
//! bare tokio-modbus loop of the same run (`bench_baseline.rs`), with the process's CPU
//! time and resident memory read from `/proc/self`. Measurement for the bench only, so it
//! lives with the command, not in the daemon.

use std::time::Duration;

use antisway::daemon::service::ServiceSummary;

use super::bench_baseline::Baseline;

/// The `q` quantile (0..=1) of `xs` (nearest rank), NaN when empty.
pub fn quantile(xs: &[f64], q: f64) -> f64 {
    if xs.is_empty() {
        return f64::NAN;
    }
    let mut v: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let rank = ((q.clamp(0.0, 1.0) * v.len() as f64).ceil() as usize).clamp(1, v.len());
    v.get(rank - 1).copied().unwrap_or(f64::NAN)
}

/// CPU time (user + system) of this process, from `/proc/self/stat` (Linux).
pub fn process_cpu_time() -> Option<Duration> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = stat.rsplit_once(')')?.1;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let utime: u64 = fields.get(11)?.parse().ok()?;
    let stime: u64 = fields.get(12)?.parse().ok()?;
    // USER_HZ is 100 on every Linux platform Rust supports.
    let ticks = utime + stime;
    Some(Duration::from_millis(ticks * 10))
}

/// Resident set size [bytes] (`VmRSS`) and its peak (`VmHWM`) from `/proc/self/status`.
pub fn process_rss() -> Option<(u64, u64)> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let field = |name: &str| -> Option<u64> {
        let line = status.lines().find(|l| l.starts_with(name))?;
        let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
        Some(kb * 1024)
    };
    Some((field("VmRSS:")?, field("VmHWM:")?))
}

/// Prints the bench table: the daemon's cycle against the bare loop of the same run.
pub fn print_bench(
    s: &antisway::settings::Settings,
    r: &ServiceSummary,
    cpu0: Option<Duration>,
    cpu1: Option<Duration>,
    bare: Result<Baseline, String>,
) {
    let us = |v: f64| v * 1e6;
    let st = &r.stats;
    let cpu = match (cpu0, cpu1) {
        (Some(a), Some(b)) => 100.0 * b.saturating_sub(a).as_secs_f64() / r.wall.as_secs_f64(),
        _ => f64::NAN,
    };
    let (rss, peak) = process_rss().unwrap_or((0, 0));
    let pct = |n: u64| 100.0 * n as f64 / (st.cycles.max(1)) as f64;
    println!(
        "antisway run --bench-seconds {:.0}: period {} ms ({:.0} Hz), PLC {}, realtime_priority {}",
        r.wall.as_secs_f64(),
        s.cycle.period_ms,
        1.0 / s.cycle.wall_period_s(),
        s.plc.address,
        s.cycle.realtime_priority
    );
    println!("| metric | daemon cycle | bare tokio-modbus loop | ratio |");
    println!("|---|---|---|---|");
    let (bare_lat, bare_line) = match &bare {
        Ok(b) => (
            b.latency.clone(),
            format!(
                "{} ({} failed, {} overruns)",
                b.latency.len(),
                b.failed,
                b.overruns
            ),
        ),
        Err(e) => (Vec::new(), format!("not run: {e}")),
    };
    println!(
        "| cycles | {} ({} with a fault) | {bare_line} | |",
        st.cycles, st.faulted
    );
    for (name, q) in [("p50", 0.5), ("p99", 0.99), ("p99.9", 0.999), ("max", 1.0)] {
        let d = quantile(&st.latency, q);
        let b = quantile(&bare_lat, q);
        println!(
            "| latency read->write {name} | {:.1} us | {:.1} us | {:.2} |",
            us(d),
            us(b),
            d / b
        );
    }
    println!(
        "| wake-up after the deadline p50 / p99 / p99.9 | {:.1} / {:.1} / {:.1} us | | |",
        us(quantile(&st.wake, 0.5)),
        us(quantile(&st.wake, 0.99)),
        us(quantile(&st.wake, 0.999))
    );
    println!(
        "| period jitter p50 / p99 | {:.1} / {:.1} us | | |",
        us(quantile(&st.jitter, 0.5)),
        us(quantile(&st.jitter, 0.99))
    );
    println!(
        "| overruns (ended after the next deadline) | {} ({:.3} %) | | |",
        st.overruns,
        pct(st.overruns)
    );
    println!("| skipped deadlines | {} | | |", st.skipped);
    println!("| coasted cycles | {} | | |", st.coasted);
    println!(
        "| stale-input FAULTs (link / time to live) | {} | | |",
        st.stale_faults
    );
    println!("| CPU (daemon process) | {cpu:.2} % of one core | | |");
    println!(
        "| RSS now / peak | {:.1} MB / {:.1} MB | | |",
        rss as f64 / 1e6,
        peak as f64 / 1e6
    );
    println!("| bypass written at stop | {} | | |", r.bypass_written);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_by_nearest_rank() {
        let xs: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(quantile(&xs, 0.5), 50.0);
        assert_eq!(quantile(&xs, 0.99), 99.0);
        assert_eq!(quantile(&xs, 1.0), 100.0);
        assert!(quantile(&[], 0.5).is_nan());
    }

    #[test]
    fn proc_readers_work_on_linux() {
        let (rss, peak) = process_rss().unwrap();
        assert!(rss > 100_000 && peak >= rss, "rss {rss} peak {peak}");
        // burn a little CPU so the counter is non-zero
        let t0 = std::time::Instant::now();
        let mut x = 0u64;
        while t0.elapsed() < Duration::from_millis(50) {
            x = x.wrapping_mul(31).wrapping_add(7);
        }
        assert!(x != 1);
        assert!(process_cpu_time().unwrap() >= Duration::from_millis(10));
    }
}
