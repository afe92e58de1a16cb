//! The simulated crane PLC as a Modbus TCP server (tokio-modbus): the [`SimulatedPlc`]
//! stepped at its physics step against the wall clock ([`Pacer`]), its register image
//! served to any number of clients at once.
//!
//! Request handling (any unit id the map uses; 0 and 255 mean the map's default unit):
//! - FC 01/02/03/04 reads, FC 05/06/15/16 writes, FC 22 mask write, FC 23 read/write.
//!   Other function codes: exception 01 (IllegalFunction).
//! - Quantity 0, or above the Modbus limits (125 registers read, 123 written, 121 in
//!   FC 23, 2000 bits read, 1968 written): exception 03 (IllegalDataValue).
//! - An address the PLC does not serve (outside the map's blocks and the sim-only
//!   panel/truth blocks, or running past 65535): exception 02 (IllegalDataAddress).
//! - A write touching a PLC-owned register (anything but the daemon outputs and the
//!   panel): exception 02 (IllegalDataAddress), nothing written.
//! - A unit id the map does not use: exception 0B (GatewayTargetDevice).
//!
//! Frames tokio-modbus cannot decode close that client's connection (its codec's
//! behaviour); the server and the other clients carry on.

use std::future::Future;
use std::io;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use thiserror::Error;
use tokio::net::{TcpListener, TcpStream};
use tokio_modbus::prelude::{ExceptionCode, Request, Response, SlaveRequest};
use tokio_modbus::server::tcp::Server;

use crate::plc::map::{RegisterKind, MAX_READ_BITS, MAX_READ_REGISTERS};
use crate::plc::map::{MAX_WRITE_BITS, MAX_WRITE_REGISTERS};
use crate::plc::{MapError, RegisterImage, RegisterMap};

use super::pacer::Pacer;
use super::settings::SimSettings;
use super::sim_registers::{Layout, Range};
use super::simulated_plc::{scenario_for, SimSnapshot, SimulatedPlc};
use crate::sim::plant::scenario::{Scenario, ScenarioError};

/// Registers one FC 23 request may write (Modbus application protocol, 6.17).
const MAX_RW_WRITE_REGISTERS: u16 = 121;

/// Why the simulator could not start or stopped.
#[derive(Debug, Error)]
pub enum SimError {
    /// A bad `[sim]` setting; `key` is the full settings key.
    #[error("{key}: {message}")]
    Setting { key: String, message: String },
    /// The settings file or environment cannot be read or parsed.
    #[error("settings {origin}: {message}")]
    Config { origin: String, message: String },
    /// The scenario file cannot be read or is invalid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The register map is invalid (the message names the `plc.map` key).
    #[error(transparent)]
    Map(#[from] MapError),
    /// The listen socket could not be opened.
    #[error("cannot listen on {addr}: {source}; is another simulator (or PLC) already using the port? pick another with --bind")]
    Bind {
        addr: SocketAddr,
        #[source]
        source: io::Error,
    },
    /// The accept loop failed.
    #[error("Modbus TCP server stopped: {0}")]
    Serve(#[source] io::Error),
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
}

impl Shared {
    /// The lock is never held across an await or a panic path; a poisoned lock (which
    /// would need a panic while holding it) still holds a usable image.
    fn lock(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn handle(&self, req: SlaveRequest<'static>) -> Result<Response, ExceptionCode> {
        self.requests.fetch_add(1, Ordering::Relaxed);
        let result = self.answer(req);
        if result.is_err() {
            self.exceptions.fetch_add(1, Ordering::Relaxed);
        }
        result
    }

    fn answer(&self, req: SlaveRequest<'static>) -> Result<Response, ExceptionCode> {
        use ExceptionCode::{IllegalDataAddress, IllegalDataValue, IllegalFunction};
        use RegisterKind::{Coil, DiscreteInput, Holding, Input};
        let unit = match req.slave {
            0 | 255 => self.layout.unit_id,
            u => u,
        };
        let l = &self.layout;
        let quantity = |q: usize, max: u16| -> Result<u16, ExceptionCode> {
            match u16::try_from(q) {
                Ok(q) if q >= 1 && q <= max => Ok(q),
                _ => Err(IllegalDataValue),
            }
        };
        let readable = |kind, a, q| {
            if l.is_readable(unit, kind, a, q) {
                Ok(())
            } else {
                Err(IllegalDataAddress)
            }
        };
        let writable = |kind, a, q| {
            if l.is_writable(unit, kind, a, q) {
                Ok(())
            } else {
                Err(IllegalDataAddress)
            }
        };
        let known = matches!(
            req.request,
            Request::ReadCoils(..)
                | Request::ReadDiscreteInputs(..)
                | Request::ReadHoldingRegisters(..)
                | Request::ReadInputRegisters(..)
                | Request::WriteSingleCoil(..)
                | Request::WriteMultipleCoils(..)
                | Request::WriteSingleRegister(..)
                | Request::WriteMultipleRegisters(..)
                | Request::MaskWriteRegister(..)
                | Request::ReadWriteMultipleRegisters(..)
        );
        if !known {
            return Err(IllegalFunction);
        }
        if !l.serves_unit(unit) {
            return Err(ExceptionCode::GatewayTargetDevice);
        }
        let read_bits = |st: &State, kind, a, q| {
            st.image
                .read_bits(unit, kind, a, q)
                .map(<[bool]>::to_vec)
                .ok_or(IllegalDataAddress)
        };
        let read_words = |st: &State, kind, a, q| {
            st.image
                .read_words(unit, kind, a, q)
                .map(<[u16]>::to_vec)
                .ok_or(IllegalDataAddress)
        };
        match req.request {
            Request::ReadCoils(a, q) | Request::ReadDiscreteInputs(a, q) => {
                let kind = if matches!(req.request, Request::ReadCoils(..)) {
                    Coil
                } else {
                    DiscreteInput
                };
                let q = quantity(usize::from(q), MAX_READ_BITS)?;
                readable(kind, a, q)?;
                let bits = read_bits(&self.lock(), kind, a, q)?;
                Ok(if kind == Coil {
                    Response::ReadCoils(bits)
                } else {
                    Response::ReadDiscreteInputs(bits)
                })
            }
            Request::ReadHoldingRegisters(a, q) | Request::ReadInputRegisters(a, q) => {
                let kind = if matches!(req.request, Request::ReadHoldingRegisters(..)) {
                    Holding
                } else {
                    Input
                };
                let q = quantity(usize::from(q), MAX_READ_REGISTERS)?;
                readable(kind, a, q)?;
                let words = read_words(&self.lock(), kind, a, q)?;
                Ok(if kind == Holding {
                    Response::ReadHoldingRegisters(words)
                } else {
                    Response::ReadInputRegisters(words)
                })
            }
            Request::WriteSingleCoil(a, v) => {
                writable(Coil, a, 1)?;
                self.write_bits(unit, a, &[v])?;
                Ok(Response::WriteSingleCoil(a, v))
            }
            Request::WriteMultipleCoils(a, bits) => {
                let q = quantity(bits.len(), MAX_WRITE_BITS)?;
                writable(Coil, a, q)?;
                self.write_bits(unit, a, &bits)?;
                Ok(Response::WriteMultipleCoils(a, q))
            }
            Request::WriteSingleRegister(a, v) => {
                writable(Holding, a, 1)?;
                self.write_words(unit, a, &[v])?;
                Ok(Response::WriteSingleRegister(a, v))
            }
            Request::WriteMultipleRegisters(a, words) => {
                let q = quantity(words.len(), MAX_WRITE_REGISTERS)?;
                writable(Holding, a, q)?;
                self.write_words(unit, a, &words)?;
                Ok(Response::WriteMultipleRegisters(a, q))
            }
            Request::MaskWriteRegister(a, and, or) => {
                writable(Holding, a, 1)?;
                let mut st = self.lock();
                let cur = read_words(&st, Holding, a, 1)?
                    .first()
                    .copied()
                    .ok_or(IllegalDataAddress)?;
                let new = (cur & and) | (or & !and);
                if !st.image.write_words(unit, Holding, a, &[new]) {
                    return Err(IllegalDataAddress);
                }
                Ok(Response::MaskWriteRegister(a, and, or))
            }
            Request::ReadWriteMultipleRegisters(ra, rq, wa, words) => {
                let rq = quantity(usize::from(rq), MAX_READ_REGISTERS)?;
                let wq = quantity(words.len(), MAX_RW_WRITE_REGISTERS)?;
                writable(Holding, wa, wq)?;
                readable(Holding, ra, rq)?;
                // The write happens before the read (Modbus application protocol, 6.17).
                let mut st = self.lock();
                if !st.image.write_words(unit, Holding, wa, &words) {
                    return Err(IllegalDataAddress);
                }
                Ok(Response::ReadWriteMultipleRegisters(read_words(
                    &st, Holding, ra, rq,
                )?))
            }
            _ => Err(IllegalFunction),
        }
    }

    fn write_words(&self, unit: u8, a: u16, words: &[u16]) -> Result<(), ExceptionCode> {
        if self
            .lock()
            .image
            .write_words(unit, RegisterKind::Holding, a, words)
        {
            Ok(())
        } else {
            Err(ExceptionCode::IllegalDataAddress)
        }
    }

    fn write_bits(&self, unit: u8, a: u16, bits: &[bool]) -> Result<(), ExceptionCode> {
        if self
            .lock()
            .image
            .write_bits(unit, RegisterKind::Coil, a, bits)
        {
            Ok(())
        } else {
            Err(ExceptionCode::IllegalDataAddress)
        }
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

/// One connection's view of the PLC (cheap: a reference to the shared image).
struct PlcService {
    shared: Arc<Shared>,
}

impl tokio_modbus::server::Service for PlcService {
    type Request = SlaveRequest<'static>;
    type Response = Response;
    type Exception = ExceptionCode;
    type Future = std::future::Ready<Result<Response, ExceptionCode>>;

    fn call(&self, req: Self::Request) -> Self::Future {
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
        let mut plc = SimulatedPlc::new(scenario, map, settings)?;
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
                shared.connections.fetch_add(1, Ordering::Relaxed);
                tracing::debug!(%peer, "Modbus client connected");
                Ok(Some((PlcService { shared }, stream)))
            }
        };
        let on_process_error = |e: io::Error| {
            tracing::debug!("Modbus client connection closed: {e}");
        };
        let plant = tokio::spawn(run_plant(plc, Arc::clone(&shared), settings));
        let abort = plant.abort_handle();
        let result = tokio::select! {
            r = server.serve(&on_connected, on_process_error) => r.map_err(SimError::Serve),
            () = shutdown => Ok(()),
        };
        abort.abort();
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

/// The plant loop: wake every wall millisecond, run the physics steps the pacer says are
/// due, scan the PLC (under the image lock) whenever a scan falls due.
async fn run_plant(mut plc: SimulatedPlc, shared: Arc<Shared>, settings: SimSettings) {
    let mut pacer = Pacer::new(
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
        let due = pacer.due(start.elapsed().as_secs_f64());
        for _ in 0..due {
            if plc.scan_due() {
                plc.note_slipped(pacer.slipped());
                let mut st = shared.lock();
                plc.scan(&mut st.image);
                st.snapshot = plc.snapshot();
            }
            plc.physics_step_once();
        }
        if let Some(e) = plc.take_error() {
            tracing::warn!("simulated PLC cannot refresh its registers: {e} (counted in encode_errors; logged once)");
        }
        // Slips are counted always, logged at most every 10 s.
        if pacer.slipped() > reported_slip
            && last_warning.is_none_or(|t: Instant| t.elapsed() >= Duration::from_secs(10))
        {
            tracing::warn!(
                slipped_steps = pacer.slipped(),
                "the simulator fell more than {} ms behind the wall clock; crane time slipped (lower --speed, or the machine is overloaded)",
                settings.max_lag_ms
            );
            reported_slip = pacer.slipped();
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
