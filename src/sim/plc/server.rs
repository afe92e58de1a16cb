//! The simulated crane PLC as a Modbus TCP server (tokio-modbus): the [`SimulatedPlc`]
//! stepped at its physics step against the wall clock ([`CraneClock`]), its register image
//! served to any number of clients at once.
//!
//! Each request is answered by [`answer`] (pure, on the image under the lock); see
//! [`super::requests`] for the access rules.
//!
//! Frames tokio-modbus cannot decode close that client's connection (its codec's
//! behaviour); the server and the other clients carry on.
//!
//! Neighbours cannot lock a real client out: a connection that sends no complete request
//! for `sim.idle_timeout_ms` is closed, one IP address holds at most
//! `sim.max_clients_per_peer` connections, and a new client is always admitted: at a cap
//! the least useful connection (one that never sent a request, oldest first; else the one
//! idle longest) is closed to make room (the peer's own at the per-peer cap). A client that
//! keeps requesting, like the daemon every cycle, is the last to go.

use std::future::Future;
use std::io;
use std::net::{IpAddr, SocketAddr};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::task::Waker;
use std::time::{Duration, Instant};

use tokio::net::{TcpListener, TcpStream};
use tokio_modbus::prelude::{ExceptionCode, Response, SlaveRequest};
use tokio_modbus::server::tcp::Server;

use crate::plc::{RegisterImage, RegisterKind, RegisterMap};

use super::crane_clock::CraneClock;
use super::error::SimError;
use super::requests::answer;
use super::sim_registers::{Layout, Range};
use super::simulated_plc::{scenario_for, SimSnapshot, SimulatedPlc};
use crate::settings::SimSettings;
use crate::sim::plant::scenario::Scenario;

pub use crate::settings::sim_section::MAX_CLIENTS;

/// First pause after a failed `accept()` (grows linearly to 20x).
const ACCEPT_BACKOFF: Duration = Duration::from_millis(50);

/// One client connection's bookkeeping: when it last sent a complete request, and a way
/// for the server to close it from outside (idle timeout, eviction).
#[derive(Debug)]
struct Conn {
    id: u64,
    peer: IpAddr,
    /// Nanoseconds since [`Clients::epoch`] of the connect.
    opened_ns: u64,
    /// Nanoseconds since [`Clients::epoch`] of the last request answered (0 = none yet).
    last_request_ns: AtomicU64,
    requests: AtomicU64,
    closed: AtomicBool,
    /// The connection task's read waker: woken so that a closed connection ends now.
    waker: Mutex<Option<Waker>>,
}

impl Conn {
    fn last_activity_ns(&self) -> u64 {
        self.last_request_ns
            .load(Ordering::Relaxed)
            .max(self.opened_ns)
    }

    /// Which connection goes first when room is needed: one that never sent a request
    /// (oldest first), then the one whose last request is oldest.
    fn eviction_key(&self) -> (bool, u64) {
        (
            self.requests.load(Ordering::Relaxed) > 0,
            self.last_activity_ns(),
        )
    }

    fn close(&self) {
        self.closed.store(true, Ordering::Relaxed);
        let waker = self.waker.lock().unwrap_or_else(|e| e.into_inner()).take();
        if let Some(w) = waker {
            w.wake();
        }
    }

    fn is_closed(&self) -> bool {
        self.closed.load(Ordering::Relaxed)
    }
}

/// The open client connections: admission with the per-peer and total caps, and the idle
/// timeout.
#[derive(Debug)]
struct Clients {
    list: Mutex<Vec<Arc<Conn>>>,
    epoch: Instant,
    next_id: AtomicU64,
    max_per_peer: usize,
    idle_timeout: Duration,
    /// Connections closed by the server (idle timeout or eviction).
    closed_by_server: AtomicU64,
}

impl Clients {
    fn new(settings: &SimSettings) -> Self {
        Self {
            list: Mutex::new(Vec::new()),
            epoch: Instant::now(),
            next_id: AtomicU64::new(0),
            max_per_peer: (settings.max_clients_per_peer.max(1) as usize).min(MAX_CLIENTS as usize),
            idle_timeout: Duration::from_secs_f64(settings.idle_timeout_ms.max(1.0) / 1000.0),
            closed_by_server: AtomicU64::new(0),
        }
    }

    fn now_ns(&self) -> u64 {
        u64::try_from(self.epoch.elapsed().as_nanos()).unwrap_or(u64::MAX)
    }

    fn lock(&self) -> MutexGuard<'_, Vec<Arc<Conn>>> {
        self.list.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Registers a new connection from `peer`. A peer at its cap first loses its own least
    /// useful connection; at the total cap, the least useful of all goes. The newcomer is
    /// always admitted.
    fn admit(&self, peer: IpAddr) -> Arc<Conn> {
        let conn = Arc::new(Conn {
            id: self.next_id.fetch_add(1, Ordering::Relaxed),
            peer,
            opened_ns: self.now_ns(),
            last_request_ns: AtomicU64::new(0),
            requests: AtomicU64::new(0),
            closed: AtomicBool::new(false),
            waker: Mutex::new(None),
        });
        let mut list = self.lock();
        list.retain(|c| !c.is_closed());
        let same_peer = list.iter().filter(|c| c.peer == peer).count();
        let victim = if same_peer >= self.max_per_peer {
            list.iter()
                .enumerate()
                .filter(|(_, c)| c.peer == peer)
                .min_by_key(|(_, c)| c.eviction_key())
                .map(|(i, _)| i)
        } else if list.len() as u64 >= MAX_CLIENTS {
            list.iter()
                .enumerate()
                .min_by_key(|(_, c)| c.eviction_key())
                .map(|(i, _)| i)
        } else {
            None
        };
        if let Some(i) = victim {
            let old = list.swap_remove(i);
            old.close();
            self.closed_by_server.fetch_add(1, Ordering::Relaxed);
            tracing::debug!(peer = %old.peer, requests = old.requests.load(Ordering::Relaxed), "Modbus client closed to make room for a new one");
        }
        list.push(Arc::clone(&conn));
        conn
    }

    fn remove(&self, id: u64) {
        self.lock().retain(|c| c.id != id);
    }

    /// Closes every connection idle (no complete request) for longer than the timeout.
    fn reap_idle(&self) {
        let now = self.now_ns();
        let limit = u64::try_from(self.idle_timeout.as_nanos()).unwrap_or(u64::MAX);
        let mut list = self.lock();
        list.retain(|c| {
            if c.is_closed() {
                return false;
            }
            if now.saturating_sub(c.last_activity_ns()) > limit {
                c.close();
                self.closed_by_server.fetch_add(1, Ordering::Relaxed);
                tracing::debug!(peer = %c.peer, "Modbus client closed: idle past sim.idle_timeout_ms");
                return false;
            }
            true
        });
    }

    fn open(&self) -> usize {
        self.lock().iter().filter(|c| !c.is_closed()).count()
    }
}

/// A client connection: ends (reads as end of stream) once the server closes it, and
/// leaves the client list when dropped.
struct CountedStream {
    inner: TcpStream,
    conn: Arc<Conn>,
    clients: Arc<Clients>,
}

impl Drop for CountedStream {
    fn drop(&mut self) {
        self.clients.remove(self.conn.id);
    }
}

impl tokio::io::AsyncRead for CountedStream {
    fn poll_read(
        mut self: std::pin::Pin<&mut Self>,
        cx: &mut std::task::Context<'_>,
        buf: &mut tokio::io::ReadBuf<'_>,
    ) -> std::task::Poll<io::Result<()>> {
        if self.conn.is_closed() {
            return std::task::Poll::Ready(Ok(())); // end of stream: the task ends
        }
        {
            let mut w = self.conn.waker.lock().unwrap_or_else(|e| e.into_inner());
            if !w.as_ref().is_some_and(|w| w.will_wake(cx.waker())) {
                *w = Some(cx.waker().clone());
            }
        }
        // Closed between the check and the waker's registration: end now.
        if self.conn.is_closed() {
            return std::task::Poll::Ready(Ok(()));
        }
        std::pin::Pin::new(&mut self.inner).poll_read(cx, buf)
    }
}

impl tokio::io::AsyncWrite for CountedStream {
    fn poll_write(
        mut self: std::pin::Pin<&mut Self>,
        cx: &mut std::task::Context<'_>,
        buf: &[u8],
    ) -> std::task::Poll<io::Result<usize>> {
        std::pin::Pin::new(&mut self.inner).poll_write(cx, buf)
    }

    fn poll_flush(
        mut self: std::pin::Pin<&mut Self>,
        cx: &mut std::task::Context<'_>,
    ) -> std::task::Poll<io::Result<()>> {
        std::pin::Pin::new(&mut self.inner).poll_flush(cx)
    }

    fn poll_shutdown(
        mut self: std::pin::Pin<&mut Self>,
        cx: &mut std::task::Context<'_>,
    ) -> std::task::Poll<io::Result<()>> {
        std::pin::Pin::new(&mut self.inner).poll_shutdown(cx)
    }
}

/// Request counters (for tests and logs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ServerStats {
    /// Connections accepted so far.
    pub connections: u64,
    /// Requests answered (normal responses and exceptions).
    pub requests: u64,
    /// Requests answered with an exception.
    pub exceptions: u64,
    /// Clients connected now.
    pub connected: u64,
    /// Wall time of the last PLC scan (register refresh under the image lock) [ns].
    pub last_scan_ns: u64,
    /// Connections the server closed: idle past `sim.idle_timeout_ms`, or to make room
    /// for a new client (`sim.max_clients_per_peer`, [`MAX_CLIENTS`]).
    pub closed_by_server: u64,
}

#[derive(Debug)]
struct State {
    image: RegisterImage,
    snapshot: SimSnapshot,
}

#[derive(Debug)]
struct Shared {
    state: Mutex<State>,
    layout: Layout,
    addr: SocketAddr,
    connections: AtomicU64,
    requests: AtomicU64,
    exceptions: AtomicU64,
    /// Open client connections (a [`PlcService`] lives as long as its connection).
    connected: AtomicU64,
    /// Wall nanoseconds of the last scan.
    last_scan_ns: AtomicU64,
    clients: Arc<Clients>,
}

impl Shared {
    /// The lock is never held across an await or a panic path; a poisoned lock (which
    /// would need a panic while holding it) still holds a usable image.
    fn lock(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn handle(&self, req: SlaveRequest<'static>) -> Result<Response, ExceptionCode> {
        self.requests.fetch_add(1, Ordering::Relaxed);
        let result = answer(&mut self.lock().image, &self.layout, &req);
        if result.is_err() {
            self.exceptions.fetch_add(1, Ordering::Relaxed);
        }
        result
    }

    fn panel_word(&self, offset: u32) -> u16 {
        let p = self.layout.panel;
        self.lock()
            .image
            .read_words(
                p.unit_id,
                RegisterKind::Holding,
                (p.start + offset) as u16,
                1,
            )
            .and_then(|w| w.first().copied())
            .unwrap_or(0)
    }

    fn set_panel_word(&self, offset: u32, value: u16) {
        let p: Range = self.layout.panel;
        self.lock().image.write_words(
            p.unit_id,
            RegisterKind::Holding,
            (p.start + offset) as u16,
            &[value],
        );
    }
}

/// One connection's view of the PLC (cheap: a reference to the shared image). Counted in
/// `connected` from creation to drop, i.e. for the life of its connection.
struct PlcService {
    shared: Arc<Shared>,
    conn: Arc<Conn>,
}

impl PlcService {
    fn new(shared: Arc<Shared>, conn: Arc<Conn>) -> Self {
        shared.connected.fetch_add(1, Ordering::Relaxed);
        Self { shared, conn }
    }
}

impl Drop for PlcService {
    fn drop(&mut self) {
        self.shared.connected.fetch_sub(1, Ordering::Relaxed);
    }
}

impl tokio_modbus::server::Service for PlcService {
    type Request = SlaveRequest<'static>;
    type Response = Response;
    type Exception = ExceptionCode;
    type Future = std::future::Ready<Result<Response, ExceptionCode>>;

    fn call(&self, req: Self::Request) -> Self::Future {
        // A complete request: the connection is in use (idle timeout, eviction order).
        self.conn.requests.fetch_add(1, Ordering::Relaxed);
        self.conn
            .last_request_ns
            .store(self.shared.clients.now_ns(), Ordering::Relaxed);
        std::future::ready(self.shared.handle(req))
    }
}

/// A handle on a running (or bound) simulator: truth, counters and the operator panel,
/// for a test or a daemon in the same process. Cheap to clone.
#[derive(Debug, Clone)]
pub struct SimHandle {
    shared: Arc<Shared>,
}

impl SimHandle {
    /// The address the server listens on (the real port when bound to port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.shared.addr
    }

    /// The state after the last PLC scan.
    pub fn snapshot(&self) -> SimSnapshot {
        self.shared.lock().snapshot
    }

    /// Request counters.
    pub fn stats(&self) -> ServerStats {
        ServerStats {
            connections: self.shared.connections.load(Ordering::Relaxed),
            requests: self.shared.requests.load(Ordering::Relaxed),
            exceptions: self.shared.exceptions.load(Ordering::Relaxed),
            connected: self.shared.connected.load(Ordering::Relaxed),
            last_scan_ns: self.shared.last_scan_ns.load(Ordering::Relaxed),
            closed_by_server: self.shared.clients.closed_by_server.load(Ordering::Relaxed),
        }
    }

    /// The control word on the panel (published at the next scan).
    pub fn control_word(&self) -> u16 {
        self.shared.panel_word(0)
    }

    /// Sets the PLC control word (bit 0 enable request, bit 1 shadow request); it is
    /// published, and used by the forwarding logic, from the next scan on.
    pub fn set_control_word(&self, word: u16) {
        self.shared.set_panel_word(0, word);
    }

    /// The fault-injection bits on the panel.
    pub fn faults(&self) -> u16 {
        self.shared.panel_word(1)
    }

    /// Sets the fault-injection bits ([`super::sim_registers::faults`]).
    pub fn set_faults(&self, bits: u16) {
        self.shared.set_panel_word(1, bits);
    }
}

/// A bound simulator, not yet running: the port is open (clients may connect and will be
/// served once [`SimServer::run`] is polled).
#[derive(Debug)]
pub struct SimServer {
    listener: TcpListener,
    shared: Arc<Shared>,
    plc: SimulatedPlc,
    settings: SimSettings,
}

fn listen(addr: SocketAddr) -> io::Result<TcpListener> {
    use socket2::{Domain, Socket, Type};
    let socket = Socket::new(Domain::for_address(addr), Type::STREAM, None)?;
    // A restarted simulator must get its port back while old connections sit in TIME_WAIT.
    socket.set_reuse_address(true)?;
    socket.set_nonblocking(true)?;
    socket.bind(&addr.into())?;
    socket.listen(1024)?;
    TcpListener::from_std(socket.into())
}

impl SimServer {
    /// Builds the PLC for `scenario` (overrides from `settings` already applied, see
    /// [`scenario_for`]) serving `map`, runs the first scan and opens the listen socket.
    pub async fn bind(
        settings: &SimSettings,
        scenario: &Scenario,
        map: &RegisterMap,
    ) -> Result<Self, SimError> {
        let path = crate::control::path::PathSettings::default();
        let profile = crate::plc::ProfileBlockSpec::default();
        Self::bind_with_path(settings, scenario, map, &path, &profile).await
    }

    /// As [`SimServer::bind`], with path mode's bin geometry and profile block for a
    /// scenario with a `[path]` section (see [`SimulatedPlc::with_path`]).
    pub async fn bind_with_path(
        settings: &SimSettings,
        scenario: &Scenario,
        map: &RegisterMap,
        path: &crate::control::path::PathSettings,
        profile: &crate::plc::ProfileBlockSpec,
    ) -> Result<Self, SimError> {
        let mut plc =
            SimulatedPlc::new(scenario, map, settings)?.with_path(scenario, path, profile, map)?;
        let addr = settings.bind_addr()?;
        let listener = listen(addr).map_err(|source| SimError::Bind { addr, source })?;
        let addr = listener
            .local_addr()
            .map_err(|source| SimError::Bind { addr, source })?;
        let mut image = plc.new_image();
        plc.scan(&mut image);
        let snapshot = plc.snapshot();
        let shared = Arc::new(Shared {
            state: Mutex::new(State { image, snapshot }),
            layout: plc.layout().clone(),
            addr,
            connections: AtomicU64::new(0),
            requests: AtomicU64::new(0),
            exceptions: AtomicU64::new(0),
            connected: AtomicU64::new(0),
            last_scan_ns: AtomicU64::new(0),
            clients: Arc::new(Clients::new(settings)),
        });
        Ok(Self {
            listener,
            shared,
            plc,
            settings: settings.clone(),
        })
    }

    /// [`SimServer::bind`] with the scenario of the settings and the default register map.
    pub async fn from_settings(settings: &SimSettings) -> Result<Self, SimError> {
        let scenario = scenario_for(settings)?;
        Self::bind(settings, &scenario, &RegisterMap::default()).await
    }

    /// The address the server listens on.
    pub fn local_addr(&self) -> SocketAddr {
        self.shared.addr
    }

    /// A handle for truth, counters and the panel.
    pub fn handle(&self) -> SimHandle {
        SimHandle {
            shared: Arc::clone(&self.shared),
        }
    }

    /// Serves and steps the plant until `shutdown` completes; returns the last snapshot.
    /// Dropping the future stops the server and closes every client connection.
    pub async fn run(self, shutdown: impl Future<Output = ()>) -> Result<SimSnapshot, SimError> {
        let Self {
            listener,
            shared,
            plc,
            settings,
        } = self;
        let server = Server::new(listener);
        let svc_shared = Arc::clone(&shared);
        let on_connected = move |stream: TcpStream, peer: SocketAddr| {
            let shared = Arc::clone(&svc_shared);
            async move {
                // A PLC answers small requests: do not let Nagle hold responses back.
                if let Err(e) = stream.set_nodelay(true) {
                    tracing::debug!(%peer, "TCP_NODELAY not set: {e}");
                }
                // Always admitted: at a cap the least useful connection makes room.
                let conn = shared.clients.admit(peer.ip());
                shared.connections.fetch_add(1, Ordering::Relaxed);
                tracing::debug!(%peer, open = shared.clients.open(), "Modbus client connected");
                let stream = CountedStream {
                    inner: stream,
                    conn: Arc::clone(&conn),
                    clients: Arc::clone(&shared.clients),
                };
                Ok(Some((PlcService::new(shared, conn), stream)))
            }
        };
        let on_process_error = |e: io::Error| {
            tracing::debug!("Modbus client connection closed: {e}");
        };
        let plant = tokio::spawn(run_plant(plc, Arc::clone(&shared), settings));
        let abort = plant.abort_handle();
        let reaper = tokio::spawn(reap_idle(Arc::clone(&shared.clients)));
        // An accept() failure (e.g. "too many open files") ends tokio-modbus's loop; the
        // simulator logs it (rate-limited), backs off and serves again instead of exiting.
        let serve_forever = async {
            let mut failures: u64 = 0;
            loop {
                let e = match server.serve(&on_connected, on_process_error).await {
                    Ok(()) => io::Error::other("Modbus server loop ended"),
                    Err(e) => e,
                };
                failures += 1;
                let pause = ACCEPT_BACKOFF.saturating_mul(failures.min(20) as u32);
                if failures.is_power_of_two() {
                    tracing::warn!(error = %e, failures, retry_in = ?pause, "simulated PLC: accept failed; serving again after a pause");
                }
                tokio::time::sleep(pause).await;
            }
        };
        let result: Result<(), SimError> = tokio::select! {
            () = serve_forever => Ok(()),
            () = shutdown => Ok(()),
        };
        abort.abort();
        reaper.abort();
        // The plant task has no await point that holds the lock; it stops at its next tick.
        let _ = plant.await;
        result.map(|()| shared.lock().snapshot)
    }

    /// Runs the server on the current tokio runtime in a task of its own.
    pub fn spawn(self) -> RunningSim {
        let handle = self.handle();
        let (tx, rx) = tokio::sync::oneshot::channel::<()>();
        let task = tokio::spawn(self.run(async move {
            let _ = rx.await;
        }));
        RunningSim {
            handle,
            stop: Some(tx),
            task,
        }
    }
}

/// A simulator running in its own task (see [`SimServer::spawn`]). Dropping it stops the
/// server as well (the stop channel closes).
#[derive(Debug)]
pub struct RunningSim {
    handle: SimHandle,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    task: tokio::task::JoinHandle<Result<SimSnapshot, SimError>>,
}

impl RunningSim {
    pub fn handle(&self) -> &SimHandle {
        &self.handle
    }

    pub fn local_addr(&self) -> SocketAddr {
        self.handle.local_addr()
    }

    /// Stops the server (closing every connection) and returns the last snapshot.
    pub async fn stop(mut self) -> Result<SimSnapshot, SimError> {
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
        match (&mut self.task).await {
            Ok(r) => r,
            Err(e) => Err(SimError::Serve(io::Error::other(e.to_string()))),
        }
    }
}

/// Closes idle connections: checks four times per idle timeout (at most every 25 ms), so
/// a connection is closed between 1 and 1.25 timeouts after its last request.
async fn reap_idle(clients: Arc<Clients>) {
    let every = (clients.idle_timeout / 4).max(Duration::from_millis(25));
    let mut tick = tokio::time::interval(every);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        tick.tick().await;
        clients.reap_idle();
    }
}

/// The plant loop: wake every wall millisecond, run the physics steps the crane clock says are
/// due, scan the PLC (under the image lock) whenever a scan falls due.
async fn run_plant(mut plc: SimulatedPlc, shared: Arc<Shared>, settings: SimSettings) {
    let mut clock = CraneClock::new(
        plc.physics_step(),
        settings.speed,
        settings.max_lag_ms / 1000.0,
    );
    let mut tick = tokio::time::interval(Duration::from_millis(1));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let start = Instant::now();
    let mut reported_slip = 0;
    let mut last_warning = None;
    loop {
        tick.tick().await;
        let due = clock.due(start.elapsed().as_secs_f64());
        for _ in 0..due {
            if plc.scan_due() {
                plc.note_slipped(clock.slipped());
                let t0 = Instant::now();
                let mut st = shared.lock();
                plc.scan(&mut st.image);
                st.snapshot = plc.snapshot();
                drop(st);
                let ns = u64::try_from(t0.elapsed().as_nanos()).unwrap_or(u64::MAX);
                shared.last_scan_ns.store(ns, Ordering::Relaxed);
            }
            plc.physics_step_once();
        }
        if let Some(e) = plc.take_error() {
            tracing::warn!("simulated PLC cannot refresh its registers: {e} (counted in encode_errors; logged once)");
        }
        // Slips are counted always, logged at most every 10 s.
        if clock.slipped() > reported_slip
            && last_warning.is_none_or(|t: Instant| t.elapsed() >= Duration::from_secs(10))
        {
            tracing::warn!(
                slipped_steps = clock.slipped(),
                "the simulator fell more than {} ms behind the wall clock; crane time slipped (lower --speed, or the machine is overloaded)",
                settings.max_lag_ms
            );
            reported_slip = clock.slipped();
            last_warning = Some(Instant::now());
        }
    }
}

/// Runs the simulated PLC with the settings' scenario and the default register map until
/// `shutdown` completes; logs the bound address. Returns the last snapshot.
pub async fn run_sim(
    settings: SimSettings,
    shutdown: impl Future<Output = ()>,
) -> Result<SimSnapshot, SimError> {
    let server = SimServer::from_settings(&settings).await?;
    tracing::info!(addr = %server.local_addr(), speed = settings.speed, "simulated crane PLC listening");
    server.run(shutdown).await
}
