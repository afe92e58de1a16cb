//! Shared helpers of the daemon integration tests: a register-image PLC on loopback Modbus
//! TCP (tokio-modbus server) whose inputs the test sets, free ports, the daemon as a child
//! process, HTTP GET.
#![allow(dead_code)]

use std::future;
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tokio_modbus::prelude::{ExceptionCode, Request, Response};
use tokio_modbus::server::tcp::{accept_tcp_connection, Server};

/// A free loopback port (bound then released; good enough on a test machine).
pub fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// Holding registers 0..256 shared between the test and the Modbus service.
#[derive(Clone, Default)]
pub struct Image {
    regs: Arc<Mutex<Vec<u16>>>,
}

impl Image {
    pub fn new() -> Self {
        Self {
            regs: Arc::new(Mutex::new(vec![0; 256])),
        }
    }
    pub fn set_f32(&self, addr: usize, v: f32) {
        let b = v.to_bits();
        let mut r = self.regs.lock().unwrap();
        r[addr] = (b >> 16) as u16;
        r[addr + 1] = b as u16;
    }
    pub fn f32(&self, addr: usize) -> f32 {
        let r = self.regs.lock().unwrap();
        f32::from_bits((u32::from(r[addr]) << 16) | u32::from(r[addr + 1]))
    }
    pub fn set_u16(&self, addr: usize, v: u16) {
        self.regs.lock().unwrap()[addr] = v;
    }
    pub fn u16(&self, addr: usize) -> u16 {
        self.regs.lock().unwrap()[addr]
    }
}

#[derive(Clone)]
struct Service {
    image: Image,
    /// 0: writes accepted; else every write is answered with this exception code.
    reject_writes: Arc<std::sync::atomic::AtomicU8>,
}

impl tokio_modbus::server::Service for Service {
    type Request = Request<'static>;
    type Response = Response;
    type Exception = ExceptionCode;
    type Future = future::Ready<Result<Response, ExceptionCode>>;

    fn call(&self, req: Request<'static>) -> Self::Future {
        let mut regs = self.image.regs.lock().unwrap();
        let res = match req {
            Request::ReadHoldingRegisters(a, n) => {
                let (a, n) = (a as usize, n as usize);
                match regs.get(a..a + n) {
                    Some(s) => Ok(Response::ReadHoldingRegisters(s.to_vec())),
                    None => Err(ExceptionCode::IllegalDataAddress),
                }
            }
            Request::WriteMultipleRegisters(..)
                if self.reject_writes.load(Ordering::Relaxed) != 0 =>
            {
                Err(exception(self.reject_writes.load(Ordering::Relaxed)))
            }
            Request::WriteMultipleRegisters(a, words) => {
                let start = a as usize;
                if start + words.len() > regs.len() || start < 100 {
                    Err(ExceptionCode::IllegalDataAddress)
                } else {
                    regs[start..start + words.len()].copy_from_slice(&words);
                    Ok(Response::WriteMultipleRegisters(a, words.len() as u16))
                }
            }
            _ => Err(ExceptionCode::IllegalFunction),
        };
        future::ready(res)
    }
}

/// The exception of a Modbus exception code (01 illegal function, 02 illegal data
/// address, 03 illegal data value, 04 server device failure, 06 server device busy).
pub fn exception(code: u8) -> ExceptionCode {
    match code {
        1 => ExceptionCode::IllegalFunction,
        2 => ExceptionCode::IllegalDataAddress,
        3 => ExceptionCode::IllegalDataValue,
        6 => ExceptionCode::ServerDeviceBusy,
        _ => ExceptionCode::ServerDeviceFailure,
    }
}

/// The default-map PLC: inputs at 0..20 (f32 ABCD, heartbeat 12, control word 13, the
/// positioning signals at 14..20), outputs at 100..108. A background thread advances the PLC heartbeat every 10 ms unless frozen.
/// Runs on its own tokio runtime: `stop()` drops it, which closes every connection, like a
/// PLC that went away.
pub struct TestPlc {
    pub image: Image,
    pub addr: SocketAddr,
    pub freeze_heartbeat: Arc<AtomicBool>,
    /// Set to an exception code to refuse every write with it (0: accept).
    pub reject_writes: Arc<std::sync::atomic::AtomicU8>,
    rt: Option<tokio::runtime::Runtime>,
}

impl TestPlc {
    pub fn start(port: u16) -> Self {
        let image = Image::new();
        image.set_f32(0, 10.0); // trolley position
        image.set_f32(2, 0.0); // velocity
        image.set_f32(4, 25.0); // cable length
        image.set_f32(6, 30_000.0); // mass
        image.set_f32(8, 0.0); // sway sensor
        image.set_f32(10, 0.0); // operator demand
        image.set_f32(14, f32::NAN); // no positioning target
        image.set_f32(16, f32::NAN); // hoist target unknown
        image.set_f32(18, f32::NAN); // hoist speed unknown
        image.set_f32(20, f32::NAN); // no speed reference: the acceleration demand at 10
        let freeze = Arc::new(AtomicBool::new(false));
        let mut plc = Self {
            image,
            addr: SocketAddr::from(([127, 0, 0, 1], port)),
            freeze_heartbeat: freeze,
            reject_writes: Arc::new(std::sync::atomic::AtomicU8::new(0)),
            rt: None,
        };
        plc.restart();
        let (img, fr) = (plc.image.clone(), plc.freeze_heartbeat.clone());
        std::thread::spawn(move || loop {
            if !fr.load(Ordering::Relaxed) {
                let hb = img.u16(12).wrapping_add(1);
                img.set_u16(12, hb);
            }
            std::thread::sleep(Duration::from_millis(10));
            if Arc::strong_count(&fr) == 1 {
                break;
            }
        });
        plc
    }

    /// (Re)binds the port and serves.
    pub fn restart(&mut self) {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .unwrap();
        let image = self.image.clone();
        let reject = self.reject_writes.clone();
        let addr = self.addr;
        let listener = rt.block_on(async {
            let sock = tokio::net::TcpSocket::new_v4().unwrap();
            sock.set_reuseaddr(true).unwrap();
            sock.bind(addr).unwrap();
            sock.listen(16).unwrap()
        });
        rt.spawn(async move {
            let server = Server::new(listener);
            let on_connected = |stream, socket_addr| {
                let image = image.clone();
                let reject = reject.clone();
                async move {
                    accept_tcp_connection(stream, socket_addr, move |_| {
                        Ok(Some(Service {
                            image: image.clone(),
                            reject_writes: reject.clone(),
                        }))
                    })
                }
            };
            let _ = server.serve(&on_connected, |_e| {}).await;
        });
        self.rt = Some(rt);
    }

    /// Drops the server and every connection, and clears the daemon -> PLC registers (a
    /// restarted PLC starts from zero).
    pub fn stop(&mut self) {
        if let Some(rt) = self.rt.take() {
            rt.shutdown_timeout(Duration::from_millis(100));
        }
        for a in 100..110 {
            self.image.set_u16(a, 0);
        }
    }
}

impl Drop for TestPlc {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The `antisway` binary under test.
pub fn antisway() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_antisway"));
    // Never pick up a developer's /etc or repo settings by accident: tests pass --config
    // or rely on the env only, from a neutral working directory.
    c.current_dir(std::env::temp_dir());
    c.env_remove("RUST_LOG");
    for (k, _) in std::env::vars() {
        if k.starts_with("ANTISWAY_") {
            c.env_remove(k);
        }
    }
    c
}

/// A running `antisway run`, killed on drop.
pub struct Daemon {
    pub child: Child,
    pub http: SocketAddr,
    pub log: PathBuf,
}

impl Daemon {
    /// Starts the daemon against `plc` with extra `ANTISWAY__` overrides.
    pub fn start(plc: SocketAddr, extra: &[(&str, &str)]) -> Self {
        let http = SocketAddr::from(([127, 0, 0, 1], free_port()));
        let log = std::env::temp_dir().join(format!(
            "antisway-daemon-{}-{}.log",
            std::process::id(),
            http.port()
        ));
        let logf = std::fs::File::create(&log).unwrap();
        let mut c = antisway();
        // Flight recordings of test daemons go to the temp dir, never /var/lib.
        let recordings = std::env::temp_dir().join(format!(
            "antisway-recordings-{}-{}",
            std::process::id(),
            http.port()
        ));
        c.arg("run")
            .env("ANTISWAY__RECORDER__DIR", &recordings)
            .env("ANTISWAY__PLC__ADDRESS", plc.to_string())
            .env("ANTISWAY__TELEMETRY__BIND", http.to_string())
            .stdout(Stdio::null())
            .stderr(logf);
        for (k, v) in extra {
            c.env(k, v);
        }
        let child = c.spawn().unwrap();
        let d = Self { child, http, log };
        d.wait_http(Duration::from_secs(10));
        d
    }

    fn wait_http(&self, limit: Duration) {
        let t0 = Instant::now();
        while t0.elapsed() < limit {
            if http_get(self.http, "/healthz").is_some() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        panic!("daemon HTTP never came up; log:\n{}", self.log_text());
    }

    pub fn log_text(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    /// The log once it holds `line` (or after `timeout`): the cycle hands its log lines to
    /// another thread, so a line can reach the file a little after the PLC saw the change.
    pub fn log_text_with(&self, line: &str, timeout: Duration) -> String {
        let start = Instant::now();
        loop {
            let log = self.log_text();
            if log.contains(line) || start.elapsed() > timeout {
                return log;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    pub fn metrics(&self) -> String {
        http_get(self.http, "/metrics")
            .map(|(_, b)| b)
            .unwrap_or_default()
    }

    pub fn readyz(&self) -> (u16, String) {
        http_get(self.http, "/readyz").unwrap_or((0, String::new()))
    }

    pub fn child_alive(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }

    /// Sends SIGTERM and waits for the exit code.
    pub fn terminate(&mut self) -> Option<i32> {
        self.signal("TERM")
    }

    /// Sends the signal (`kill -NAME`) and waits up to 5 s for the exit code.
    pub fn signal(&mut self, name: &str) -> Option<i32> {
        let pid = self.child.id().to_string();
        Command::new("kill")
            .args([&format!("-{name}"), &pid])
            .status()
            .unwrap();
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(5) {
            if let Some(s) = self.child.try_wait().unwrap() {
                return s.code();
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        None
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_file(&self.log);
    }
}

/// A minimal HTTP/1.1 GET: (status, body).
pub fn http_get(addr: SocketAddr, path: &str) -> Option<(u16, String)> {
    let mut s = TcpStream::connect_timeout(&addr, Duration::from_millis(200)).ok()?;
    s.set_read_timeout(Some(Duration::from_secs(2))).ok()?;
    write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n"
    )
    .ok()?;
    let mut buf = String::new();
    s.read_to_string(&mut buf).ok()?;
    let status: u16 = buf.split_whitespace().nth(1)?.parse().ok()?;
    let body = buf.split_once("\r\n\r\n")?.1.to_string();
    Some((status, body))
}

/// The value of one series in a Prometheus text exposition.
pub fn metric(text: &str, series: &str) -> Option<f64> {
    text.lines().filter(|l| !l.starts_with('#')).find_map(|l| {
        let (name, v) = l.rsplit_once(' ')?;
        (name == series).then(|| v.parse().ok()).flatten()
    })
}

/// Polls `f` every 10 ms until it returns true or `limit` passes; returns the time it took.
pub fn wait_until(limit: Duration, mut f: impl FnMut() -> bool) -> Option<Duration> {
    let t0 = Instant::now();
    while t0.elapsed() < limit {
        if f() {
            return Some(t0.elapsed());
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    None
}

/// A blocking Modbus TCP client for the tests (tokio-modbus on a private runtime).
pub struct Probe {
    rt: tokio::runtime::Runtime,
    ctx: tokio_modbus::client::Context,
}

impl Probe {
    pub fn connect(addr: SocketAddr) -> Option<Self> {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .ok()?;
        let ctx = rt
            .block_on(async {
                tokio::time::timeout(
                    Duration::from_millis(500),
                    tokio_modbus::client::tcp::connect(addr),
                )
                .await
            })
            .ok()?
            .ok()?;
        Some(Self { rt, ctx })
    }

    pub fn holding(&mut self, addr: u16, n: u16) -> Option<Vec<u16>> {
        use tokio_modbus::client::Reader;
        let fut = self.ctx.read_holding_registers(addr, n);
        self.rt
            .block_on(async { tokio::time::timeout(Duration::from_millis(500), fut).await })
            .ok()?
            .ok()?
            .ok()
    }

    pub fn input(&mut self, addr: u16, n: u16) -> Option<Vec<u16>> {
        use tokio_modbus::client::Reader;
        let fut = self.ctx.read_input_registers(addr, n);
        self.rt
            .block_on(async { tokio::time::timeout(Duration::from_millis(500), fut).await })
            .ok()?
            .ok()?
            .ok()
    }

    pub fn write(&mut self, addr: u16, words: &[u16]) -> Option<()> {
        use tokio_modbus::client::Writer;
        let fut = self.ctx.write_multiple_registers(addr, words);
        self.rt
            .block_on(async { tokio::time::timeout(Duration::from_millis(500), fut).await })
            .ok()?
            .ok()?
            .ok()
    }
}

/// An ABCD f32 from two registers.
pub fn f32_at(words: &[u16], i: usize) -> f64 {
    f64::from(f32::from_bits(
        (u32::from(words[i]) << 16) | u32::from(words[i + 1]),
    ))
}

/// A running `antisway sim` child process, killed on drop.
pub struct Sim {
    pub child: Child,
    pub addr: SocketAddr,
    args: Vec<String>,
    envs: Vec<(String, String)>,
}

impl Sim {
    /// `antisway sim --bind 127.0.0.1:PORT ARGS...` with `ANTISWAY__` env overrides; waits
    /// until it answers Modbus.
    pub fn start(port: u16, args: &[&str], envs: &[(&str, &str)]) -> Self {
        let addr = SocketAddr::from(([127, 0, 0, 1], port));
        let args: Vec<String> = args.iter().map(|a| a.to_string()).collect();
        let envs: Vec<(String, String)> = envs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        let child = Self::spawn_child(addr, &args, &envs);
        Self {
            child,
            addr,
            args,
            envs,
        }
    }

    fn spawn_child(addr: SocketAddr, args: &[String], envs: &[(String, String)]) -> Child {
        let mut c = antisway();
        c.arg("sim")
            .arg("--bind")
            .arg(addr.to_string())
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::null());
        for (k, v) in envs {
            c.env(k, v);
        }
        let child = c.spawn().unwrap();
        let ok = wait_until(Duration::from_secs(10), || Probe::connect(addr).is_some());
        assert!(ok.is_some(), "antisway sim did not come up on {addr}");
        child
    }

    /// SIGKILL: the PLC vanishes without closing anything politely.
    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    pub fn restart(&mut self) {
        self.child = Self::spawn_child(self.addr, &self.args, &self.envs);
    }
}

impl Drop for Sim {
    fn drop(&mut self) {
        self.kill();
    }
}

/// The repository path of a file (tests run from anywhere).
pub fn repo_path(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// Whether the external `tool` can be run. A missing tool FAILS the test in CI (the `CI`
/// environment variable is set; `.ci/run` sets it and installs every tool), and skips it
/// elsewhere with the reason printed, so a developer machine without it still runs the rest.
pub fn tool_available(tool: &str) -> bool {
    let found = Command::new("sh")
        .args(["-c", &format!("command -v {tool}")])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !found {
        assert!(
            std::env::var_os("CI").is_none(),
            "{tool} is not installed, and CI must run this test (.ci/run installs it)"
        );
        eprintln!(
            "SKIPPED: {tool} is not installed (only allowed outside CI; .ci/run installs it)"
        );
    }
    found
}

/// Whether `python3` with the `pymodbus` module can run the peer scripts (same rule as
/// [`tool_available`]: missing fails in CI, skips elsewhere).
pub fn pymodbus_available() -> bool {
    if !tool_available("python3") {
        return false;
    }
    let found = Command::new("python3")
        .args(["-c", "import pymodbus"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !found {
        assert!(
            std::env::var_os("CI").is_none(),
            "python3 has no pymodbus, and CI must run this test (.ci/run installs it)"
        );
        eprintln!(
            "SKIPPED: python3 has no pymodbus (only allowed outside CI; .ci/run installs it)"
        );
    }
    found
}

/// `promtool check metrics` must accept the exposition (lint included).
pub fn promtool_check(text: &str) {
    if !tool_available("promtool") {
        return;
    }
    let path = std::env::temp_dir().join(format!(
        "antisway-metrics-{}-{}.txt",
        std::process::id(),
        free_port()
    ));
    std::fs::write(&path, text).unwrap();
    let out = Command::new("promtool")
        .args(["check", "metrics"])
        .stdin(std::fs::File::open(&path).unwrap())
        .output()
        .expect("promtool found but cannot be run");
    let _ = std::fs::remove_file(&path);
    assert!(
        out.status.success(),
        "promtool: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
