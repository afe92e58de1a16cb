//! The Modbus TCP client session: one connection to the PLC, owned by the control cycle.
//!
//! Behaviour (the daemon relies on it):
//! - The TCP stream is built here (TCP_NODELAY, keepalive, connect timeout); every request
//!   runs under `request_timeout`. The frames are this crate's own ([`super::frame`]):
//!   encoded into and received in two buffers of the session, and read into response
//!   blocks made once from the plan, so a cycle's reads and writes do not allocate.
//! - At most one request is on the wire at a time. A call whose future is dropped while
//!   its request is out (the cycle's read budget ran out: a LATE reply, not a broken link)
//!   leaves that request pending, with its own deadline (sent + `request_timeout`). The
//!   next call first finishes a send that was cut mid-frame, then takes the late answer,
//!   matched by its transaction id, checked against its request and dropped (counted in
//!   [`SessionCounters::late_replies`]), and only then sends its own request. The
//!   connection is kept as long as the stream is intact; every byte is cancel-safe state
//!   of the connection (a frame half received is finished by the next call).
//! - A timeout (of the pending request or of the call's own), a transport error or a
//!   protocol error (a transaction id that answers no request in flight, another unit id
//!   or function code, a length or byte count that does not fit the request, a write not
//!   echoed as sent, bytes beyond the one frame owed) DROPS the connection: a frame that
//!   does not fit cannot be trusted to end where it says.
//! - A Modbus exception is counted and returned but keeps the connection: the PLC is alive
//!   and answering; the map is wrong or the PLC is refusing for its own reasons.
//! - When to reconnect and what to log is the [`LinkPolicy`]'s (pure, tested in virtual
//!   time): capped exponential backoff with jitter, at most
//!   [`SessionSettings::max_connects_per_minute`] connect attempts in any minute, the
//!   backoff reset only after [`SessionSettings::stable_after`] of service. Until the next
//!   attempt is due, calls fail fast with `NotConnected`, so the cycle never blocks on a
//!   dead PLC longer than one connect timeout.
//! - Every outcome is counted in [`SessionCounters`] (a plain struct the daemon exports).
//!   Logs: "PLC connected" once, then one line when a failure episode starts, at most one
//!   summary a minute while it lasts, and one line with the episode's counts when the link
//!   is stable again.

use std::io;
use std::net::SocketAddr;
use std::time::Duration;

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpSocket, TcpStream};
use tokio::time::{timeout, Instant};

use super::contract::{PlcInputs, PlcOutputs};
use super::error::{DecodeError, ErrorKind, MapError, Operation, PlcError};
use super::frame::{self, Buffer, Expected, FrameError, Header, Reply, Request};
use super::io_plan::IoPlan;
use super::link_policy::{LinkPolicy, PolicySettings, Say};
use super::map::RegisterMap;
use super::modbus::{Block, RegisterKind, Span, WriteBlock};
use super::profile_block::ProfileBlock;

mod counters;
pub use counters::{ErrorCounts, SessionCounters};

/// How to reach the PLC and how patient to be.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionSettings {
    /// `host:port`, e.g. `192.168.10.20:502`; resolved on every connect.
    pub address: String,
    /// Limit for resolving and opening the TCP connection.
    pub connect_timeout: Duration,
    /// Limit for each request/response.
    pub request_timeout: Duration,
    /// First reconnect delay (jittered to 50..100 %).
    pub backoff_min: Duration,
    /// Reconnect delay cap.
    pub backoff_max: Duration,
    /// TCP keepalive idle time (probes then every second, 3 probes).
    pub keepalive_idle: Duration,
    /// A connection counts as stable (the backoff starts again from `backoff_min`) once it
    /// has served this long without an error.
    pub stable_after: Duration,
    /// Connect attempts allowed in any 60 s window (`plc.max_reconnects_per_minute`).
    pub max_connects_per_minute: u32,
    /// Optional identity check on every connect: (unit id, holding register, expected
    /// value). A PLC whose register holds another value is disconnected and never written.
    pub identity: Option<(u8, u16, u16)>,
}

impl Default for SessionSettings {
    fn default() -> Self {
        Self {
            address: "127.0.0.1:5020".to_owned(),
            connect_timeout: Duration::from_millis(1000),
            request_timeout: Duration::from_millis(100),
            backoff_min: Duration::from_millis(50),
            backoff_max: Duration::from_secs(5),
            keepalive_idle: Duration::from_secs(5),
            stable_after: Duration::from_secs(5),
            max_connects_per_minute: 12,
            identity: None,
        }
    }
}

/// The request on the wire whose answer has not been taken yet.
#[derive(Debug, Clone, Copy)]
struct Pending {
    expected: Expected,
    /// Sent + `request_timeout`: no answer by then, and the link is dead.
    deadline: Instant,
}

/// An open connection and the state of the one exchange on it, kept across calls so a
/// call cancelled at any await leaves the stream whole for the next one.
struct Connection {
    stream: TcpStream,
    /// The next request's transaction id (wraps).
    next_tid: u16,
    /// Bytes of the request frame in the session's `tx` buffer, and how many were sent.
    tx_len: usize,
    tx_sent: usize,
    /// Bytes of the answer frame received so far into the session's `rx` buffer.
    rx_filled: usize,
    /// The request out on the wire, if its answer has not been taken.
    pending: Option<Pending>,
}

impl Connection {
    fn new(stream: TcpStream) -> Self {
        Self {
            stream,
            next_tid: 0,
            tx_len: 0,
            tx_sent: 0,
            rx_filled: 0,
            pending: None,
        }
    }

    fn header(&mut self, unit_id: u8) -> Header {
        let transaction_id = self.next_tid;
        self.next_tid = self.next_tid.wrapping_add(1);
        Header {
            transaction_id,
            unit_id,
        }
    }
}

/// The two frame buffers, made with the session and reused for every request.
struct Frames {
    tx: Buffer,
    rx: Buffer,
}

/// How one request/response exchange failed, before it is named for an operation.
enum Failed {
    Timeout,
    Io(io::Error),
    Frame(FrameError),
    /// A reply that does not fit the block of its request.
    Shape,
}

impl Failed {
    fn into_error(self, op: Operation, after: Duration) -> PlcError {
        match self {
            Failed::Timeout => PlcError::Timeout { op, after },
            Failed::Io(source) => PlcError::Transport { op, source },
            Failed::Frame(e) => PlcError::Protocol {
                op,
                message: e.to_string(),
            },
            Failed::Shape => PlcError::Protocol {
                op,
                message: "response does not fit the request".to_owned(),
            },
        }
    }
}

/// One Modbus TCP connection to the PLC with the read and write plan of its register map.
pub struct Session {
    settings: SessionSettings,
    plan: IoPlan,
    conn: Option<Connection>,
    frames: Box<Frames>,
    /// One per read of the plan, with room for its response (filled every cycle).
    read_blocks: Vec<Block>,
    /// The obstacle profile's replies (path mode), kept like `read_blocks`.
    profile_blocks: Vec<Block>,
    /// One per write of the plan (filled every cycle).
    write_blocks: Vec<WriteBlock>,
    /// When to reconnect and what to log (pure; this shell feeds it events and the time).
    policy: LinkPolicy,
    counters: SessionCounters,
    last_error: String,
    /// The last connect found the wrong PLC (identity check): what its register read.
    wrong_plc: Option<String>,
}

impl std::fmt::Debug for Session {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Session")
            .field("address", &self.settings.address)
            .field("connected", &self.conn.is_some())
            .field("counters", &self.counters)
            .finish_non_exhaustive()
    }
}

/// A uniform draw in `[0, 1)` for the backoff's jitter.
fn jitter() -> f64 {
    rand::random_range(0.0..1.0)
}

impl Session {
    /// Validate the map and prepare (not open) the connection.
    pub fn new(settings: SessionSettings, map: &RegisterMap) -> Result<Self, MapError> {
        Ok(Self::with_plan(settings, IoPlan::new(map)?))
    }

    /// A session over an already built plan.
    pub fn with_plan(settings: SessionSettings, plan: IoPlan) -> Self {
        let policy = LinkPolicy::new(PolicySettings {
            backoff_min: settings.backoff_min,
            backoff_max: settings.backoff_max,
            stable_after: settings.stable_after,
            max_connects_per_minute: settings.max_connects_per_minute,
        });
        Self {
            settings,
            conn: None,
            frames: Box::new(Frames {
                tx: frame::EMPTY,
                rx: frame::EMPTY,
            }),
            read_blocks: plan.new_read_blocks(),
            profile_blocks: Vec::new(),
            write_blocks: plan.new_write_blocks(),
            plan,
            policy,
            counters: SessionCounters::default(),
            last_error: "never connected".to_owned(),
            wrong_plc: None,
        }
    }

    /// The map's read/write plan.
    pub fn plan(&self) -> &IoPlan {
        &self.plan
    }

    /// The settings in use.
    pub fn settings(&self) -> &SessionSettings {
        &self.settings
    }

    /// A copy of the counters.
    pub fn counters(&self) -> SessionCounters {
        SessionCounters {
            budget_waits: self.policy.budget_waits(),
            ..self.counters
        }
    }

    /// Whether a connection is open (it may still turn out dead on the next request).
    pub fn is_connected(&self) -> bool {
        self.conn.is_some()
    }

    /// Open the connection now if it is not open, unless the policy says not yet (backoff
    /// or the minute's budget; then `NotConnected`). `read_inputs`/`write_outputs` call
    /// this themselves.
    pub async fn connect(&mut self) -> Result<(), PlcError> {
        if self.conn.is_some() {
            return Ok(());
        }
        let now = Instant::now();
        if let Err(retry_in) = self.policy.begin_attempt(now.into_std(), jitter()) {
            self.counters.errors.bump(ErrorKind::NotConnected);
            return Err(PlcError::NotConnected {
                retry_in,
                last_error: self.last_error.clone(),
            });
        }
        let opened = match open(&self.settings).await {
            Ok((stream, peer)) => {
                let mut conn = Connection::new(stream);
                match self.check_identity(&mut conn).await {
                    Ok(()) => Ok((conn, peer)),
                    Err(e) => Err(e),
                }
            }
            Err(e) => Err(e),
        };
        let at = Instant::now().into_std();
        match opened {
            Ok((conn, peer)) => {
                self.wrong_plc = None;
                self.conn = Some(conn);
                self.policy.connected(at);
                self.counters.connects += 1;
                if self.counters.connects > 1 {
                    self.counters.reconnects += 1;
                    tracing::debug!(%peer, reconnects = self.counters.reconnects, "PLC connection re-opened");
                } else {
                    tracing::info!(%peer, "PLC connected");
                }
                Ok(())
            }
            Err(e) => {
                self.counters.connect_failures += 1;
                self.counters.errors.bump(e.kind());
                let say = self.policy.connect_failed(at);
                tracing::debug!(address = %self.settings.address, error = %e, "PLC connect failed");
                self.say(say, "PLC connect failed", &e);
                self.last_error = e.to_string();
                Err(e)
            }
        }
    }

    /// Writes the policy's line, if it has one (`what` happened: the episode's first line
    /// starts with it).
    fn say(&self, say: Option<Say>, what: &str, e: &PlcError) {
        let address = &self.settings.address;
        let c = &self.counters;
        match say {
            None => {}
            Some(Say::Lost { retry_in }) => tracing::warn!(
                %address,
                error = %e,
                retry_in = ?retry_in,
                connects = c.connects,
                "{what}: {e}; reconnecting with backoff (at most {} connects a minute; one summary a minute until the link is stable again)",
                self.settings.max_connects_per_minute
            ),
            Some(Say::StillFailing {
                for_how_long,
                counts,
                retry_in,
            }) => tracing::warn!(
                %address,
                error = %e,
                seconds = for_how_long.as_secs(),
                attempts = counts.attempts,
                connects = counts.connects,
                failed_connects = counts.failed_connects,
                drops = counts.drops,
                budget_waits = counts.budget_waits,
                late_replies = c.late_replies,
                retry_in = ?retry_in,
                "PLC link still failing after {} s: {} connect attempts ({} opened, {} failed), {} connections dropped; last error: {e}",
                for_how_long.as_secs(),
                counts.attempts,
                counts.connects,
                counts.failed_connects,
                counts.drops
            ),
            Some(Say::Stable { .. }) => {}
        }
    }

    /// The identity check (if configured) on a fresh connection.
    async fn check_identity(&mut self, conn: &mut Connection) -> Result<(), PlcError> {
        let Some((unit, address, expected)) = self.settings.identity else {
            return Ok(());
        };
        self.counters.requests += 1;
        let request = Request::Read {
            kind: RegisterKind::Holding,
            start: address,
            count: 1,
        };
        let got = match transact(
            conn,
            &mut self.frames,
            unit,
            &request,
            self.settings.request_timeout,
            &mut self.counters.late_replies,
        )
        .await
        {
            Ok(Reply::Words(w)) => match w.iter().next() {
                Some(v) if v == expected => return Ok(()),
                Some(v) => v.to_string(),
                None => "nothing (no valid answer)".to_owned(),
            },
            Ok(Reply::Exception(code)) => format!("nothing (exception {code:#04x})"),
            Ok(_) | Err(Failed::Io(_) | Failed::Frame(_) | Failed::Shape) => {
                "nothing (no valid answer)".to_owned()
            }
            Err(Failed::Timeout) => "nothing (timed out)".to_owned(),
        };
        self.wrong_plc = Some(got.clone());
        Err(PlcError::WrongPlc {
            address,
            expected,
            got,
        })
    }

    /// The last connect found another PLC than the configured one (identity check).
    pub fn wrong_plc(&self) -> Option<&str> {
        self.wrong_plc.as_deref()
    }

    /// Close the connection cleanly (for shutdown). The next call reconnects.
    pub async fn disconnect(&mut self) {
        if let Some(mut conn) = self.conn.take() {
            let _ = timeout(self.settings.request_timeout, conn.stream.shutdown()).await;
        }
    }

    /// Read and decode one cycle's inputs: one request per block of the read plan, each
    /// response checked against its request and copied into the block made for it.
    pub async fn read_inputs(&mut self) -> Result<PlcInputs, PlcError> {
        self.connect().await?;
        for i in 0..self.plan.reads().len() {
            let Some(&req) = self.plan.reads().get(i) else {
                break;
            };
            self.read_span(req, Slot::Inputs(i)).await?;
        }
        match self.plan.decode_inputs(&self.read_blocks) {
            Ok(inputs) => {
                self.served();
                Ok(inputs)
            }
            Err(e) => Err(self.fail(PlcError::Decode(e))),
        }
    }

    /// Reads one span into its block. Replies land in the session's own buffers, so a
    /// call cancelled at any await leaves them whole for the next one. A failure is
    /// counted (and drops the connection where its kind says so).
    async fn read_span(&mut self, req: Span, slot: Slot) -> Result<(), PlcError> {
        let op = Operation::Read {
            kind: req.kind,
            unit_id: req.unit_id,
            start: req.start,
            count: req.count,
        };
        let request = Request::Read {
            kind: req.kind,
            start: req.start,
            count: req.count,
        };
        let Some(conn) = self.conn.as_mut() else {
            return Err(self.not_connected());
        };
        self.counters.requests += 1;
        let after = self.settings.request_timeout;
        let outcome = transact(
            conn,
            &mut self.frames,
            req.unit_id,
            &request,
            after,
            &mut self.counters.late_replies,
        )
        .await;
        let block = match slot {
            Slot::Inputs(i) => self.read_blocks.get_mut(i),
            Slot::Profile(i) => self.profile_blocks.get_mut(i),
        };
        let failed = match outcome {
            Ok(Reply::Exception(code)) => PlcError::Exception { op, code },
            Ok(reply) => match store(reply, block) {
                Ok(()) => return Ok(()),
                Err(e) => e.into_error(op, after),
            },
            Err(e) => e.into_error(op, after),
        };
        Err(self.fail(failed))
    }

    /// Reads the obstacle profile block (path mode) into `out`, one value [m] per bin.
    pub async fn read_profile(
        &mut self,
        block: &ProfileBlock,
        out: &mut Vec<f64>,
    ) -> Result<(), PlcError> {
        self.connect().await?;
        if self.profile_blocks.len() != block.reads().len() {
            self.profile_blocks = block
                .reads()
                .iter()
                .map(|s| Block::Words(Vec::with_capacity(usize::from(s.count))))
                .collect();
        }
        for (i, &req) in block.reads().iter().enumerate() {
            self.read_span(req, Slot::Profile(i)).await?;
        }
        match block.decode(&self.profile_blocks, out) {
            Some(()) => Ok(()),
            None => Err(self.fail(PlcError::Decode(DecodeError::ProfileShape {
                bins: block.bins(),
            }))),
        }
    }

    /// Encode and write one cycle's outputs: one write-multiple per contiguous block, the
    /// heartbeat's block last. Stops at the first failure (so the heartbeat is not
    /// refreshed next to a command that did not arrive).
    pub async fn write_outputs(&mut self, outputs: &PlcOutputs) -> Result<(), PlcError> {
        if let Err(e) = self.plan.encode_outputs_to(outputs, &mut self.write_blocks) {
            return Err(self.fail(PlcError::Encode(e)));
        }
        self.connect().await?;
        for i in 0..self.write_blocks.len() {
            let Some(block) = self.write_blocks.get(i) else {
                break;
            };
            let (request, count) = match &block.data {
                Block::Words(words) => (
                    Request::WriteMultipleRegisters {
                        start: block.start,
                        words,
                    },
                    words.len(),
                ),
                Block::Bits(bits) => (
                    Request::WriteMultipleCoils {
                        start: block.start,
                        bits,
                    },
                    bits.len(),
                ),
            };
            let op = Operation::Write {
                kind: block.kind,
                unit_id: block.unit_id,
                start: block.start,
                count: u16::try_from(count).unwrap_or(u16::MAX),
            };
            let Some(conn) = self.conn.as_mut() else {
                return Err(self.not_connected());
            };
            self.counters.requests += 1;
            let outcome = transact(
                conn,
                &mut self.frames,
                block.unit_id,
                &request,
                self.settings.request_timeout,
                &mut self.counters.late_replies,
            )
            .await;
            let failed = match outcome {
                Ok(Reply::Written) => continue,
                Ok(Reply::Exception(code)) => PlcError::Exception { op, code },
                Ok(Reply::Words(_) | Reply::Bits(_)) => PlcError::Protocol {
                    op,
                    message: "a write answered with data".to_owned(),
                },
                Err(e) => e.into_error(op, self.settings.request_timeout),
            };
            return Err(self.fail(failed));
        }
        self.served();
        Ok(())
    }

    /// A transaction succeeded: once the connection has served for `stable_after`, the
    /// link is stable again (the policy ends the episode with one line).
    fn served(&mut self) {
        let Some(Say::Stable {
            for_how_long,
            counts,
        }) = self.policy.served(Instant::now().into_std())
        else {
            return;
        };
        tracing::info!(
            address = %self.settings.address,
            seconds = for_how_long.as_secs_f64(),
            attempts = counts.attempts,
            connects = counts.connects,
            failed_connects = counts.failed_connects,
            drops = counts.drops,
            budget_waits = counts.budget_waits,
            late_replies = self.counters.late_replies,
            "PLC link stable again after {:.1} s: {} connect attempts ({} opened, {} failed), {} connections dropped",
            for_how_long.as_secs_f64(),
            counts.attempts,
            counts.connects,
            counts.failed_connects,
            counts.drops
        );
    }

    /// The error for a call that found no connection.
    fn not_connected(&mut self) -> PlcError {
        self.counters.errors.bump(ErrorKind::NotConnected);
        PlcError::NotConnected {
            retry_in: Duration::ZERO,
            last_error: self.last_error.clone(),
        }
    }

    /// Count an error; drop the connection for timeouts, transport and protocol errors.
    fn fail(&mut self, e: PlcError) -> PlcError {
        let kind = e.kind();
        self.counters.errors.bump(kind);
        if let PlcError::Exception { code, .. } = &e {
            self.counters.last_exception = Some(*code);
        }
        if kind.drops_connection() && self.conn.take().is_some() {
            self.counters.disconnects += 1;
            let say = self.policy.dropped(Instant::now().into_std(), jitter());
            tracing::debug!(address = %self.settings.address, error = %e, "PLC connection dropped");
            self.say(say, "PLC connection dropped", &e);
        } else {
            tracing::debug!(error = %e, "PLC request failed");
        }
        self.last_error = e.to_string();
        e
    }
}

/// Which of the session's buffers a read fills.
#[derive(Debug, Clone, Copy)]
enum Slot {
    /// The cycle's input read, span `i` of the plan.
    Inputs(usize),
    /// The obstacle profile, span `i` of the block.
    Profile(usize),
}

/// Copies a read's reply into its block (whose capacity holds the whole response, so no
/// allocation): registers into a word block, bits into a bit block.
fn store(reply: Reply<'_>, block: Option<&mut Block>) -> Result<(), Failed> {
    match (reply, block) {
        (Reply::Words(w), Some(Block::Words(dst))) => {
            dst.clear();
            dst.extend(w.iter());
            Ok(())
        }
        (Reply::Bits(b), Some(Block::Bits(dst))) => {
            dst.clear();
            dst.extend(b.iter());
            Ok(())
        }
        // decode_response answers a read only with its own shape, and the plan made the
        // blocks: not reached, but not a panic either.
        _ => Err(Failed::Shape),
    }
}

/// One request and its response on `conn`. First the exchange a cancelled call left
/// behind: the rest of its request frame is sent and its late answer taken (by that
/// request's own deadline), checked against that request and dropped (`late` counts it).
/// Then this request: framed into `tx`, sent, and its answer received into `rx` by
/// `after` from now and checked against it. Every step keeps its progress in `conn`, so
/// this future may be dropped at any await and the next call carries on.
async fn transact<'f>(
    conn: &mut Connection,
    frames: &'f mut Frames,
    unit_id: u8,
    request: &Request<'_>,
    after: Duration,
    late: &mut u64,
) -> Result<Reply<'f>, Failed> {
    let Frames { tx, rx } = frames;
    if let Some(p) = conn.pending {
        let n = exchange(conn, tx, rx, p.deadline).await?;
        let frame = rx.get(..n).unwrap_or(&[]);
        frame::decode_response(frame, &p.expected).map_err(Failed::Frame)?;
        *late = late.saturating_add(1);
    }
    let header = conn.header(unit_id);
    let (len, expected) = frame::encode_request(header, request, tx).map_err(Failed::Frame)?;
    conn.tx_len = len;
    conn.tx_sent = 0;
    conn.rx_filled = 0;
    conn.pending = Some(Pending {
        expected,
        deadline: Instant::now() + after,
    });
    let n = exchange(conn, tx, rx, Instant::now() + after).await?;
    let rx: &'f Buffer = rx;
    frame::decode_response(rx.get(..n).unwrap_or(&[]), &expected).map_err(Failed::Frame)
}

/// Sends the rest of the pending request and receives its whole answer frame by
/// `deadline`; on success nothing is pending any more. Returns the frame's length in `rx`.
async fn exchange(
    conn: &mut Connection,
    tx: &Buffer,
    rx: &mut Buffer,
    deadline: Instant,
) -> Result<usize, Failed> {
    let work = async {
        while conn.tx_sent < conn.tx_len {
            let rest = tx.get(conn.tx_sent..conn.tx_len).unwrap_or(&[]);
            let n = conn.stream.write(rest).await.map_err(Failed::Io)?;
            if n == 0 {
                return Err(Failed::Io(io::ErrorKind::WriteZero.into()));
            }
            conn.tx_sent += n;
        }
        receive(&mut conn.stream, rx, &mut conn.rx_filled).await
    };
    let n = match tokio::time::timeout_at(deadline, work).await {
        Ok(r) => r?,
        Err(_) => return Err(Failed::Timeout),
    };
    conn.pending = None;
    conn.rx_filled = 0;
    conn.tx_len = 0;
    conn.tx_sent = 0;
    Ok(n)
}

/// Receives one frame into `rx` (`filled` bytes of it are already in, from a call that was
/// cancelled) and returns its length. Reads what the socket has (usually the whole answer
/// in one call) until the header and the PDU it announces are in. With one request in
/// flight the server owes exactly one frame: bytes beyond it answer nothing and are a
/// protocol error (the connection is dropped, so they are never taken for the next
/// answer). Each `read` either completes (its bytes counted in `filled`) or takes nothing,
/// so the future is cancel-safe.
async fn receive(
    stream: &mut TcpStream,
    rx: &mut Buffer,
    filled: &mut usize,
) -> Result<usize, Failed> {
    loop {
        if *filled >= frame::HEADER_LEN {
            let head = rx.get(..frame::HEADER_LEN).unwrap_or(&[]);
            let want = frame::HEADER_LEN + frame::pdu_len(head).map_err(Failed::Frame)?;
            if *filled > want {
                return Err(Failed::Frame(FrameError::Trailing {
                    frame: want,
                    received: *filled,
                }));
            }
            if *filled == want {
                return Ok(want);
            }
        }
        let free = rx.get_mut(*filled..).unwrap_or(&mut []);
        if free.is_empty() {
            return Err(Failed::Frame(FrameError::TooLong { len: *filled }));
        }
        let n = stream.read(free).await.map_err(Failed::Io)?;
        if n == 0 {
            return Err(Failed::Io(io::ErrorKind::UnexpectedEof.into()));
        }
        *filled += n;
    }
}

/// Resolve and connect under the connect timeout; the first address that connects wins.
async fn open(settings: &SessionSettings) -> Result<(TcpStream, SocketAddr), PlcError> {
    let op = Operation::Connect;
    let idle = settings.keepalive_idle;
    let attempt = async {
        let mut last: Option<io::Error> = None;
        for addr in tokio::net::lookup_host(settings.address.as_str()).await? {
            match connect_one(addr, idle).await {
                Ok(stream) => return Ok((stream, addr)),
                Err(e) => last = Some(e),
            }
        }
        Err(last.unwrap_or_else(|| {
            io::Error::new(
                io::ErrorKind::NotFound,
                format!("{} resolved to no address", settings.address),
            )
        }))
    };
    match timeout(settings.connect_timeout, attempt).await {
        Err(_) => Err(PlcError::Timeout {
            op,
            after: settings.connect_timeout,
        }),
        Ok(Err(source)) => Err(PlcError::Transport { op, source }),
        Ok(Ok(ok)) => Ok(ok),
    }
}

/// A socket with TCP_NODELAY (one small request per cycle: never wait for Nagle) and
/// keepalive (notice a silently dead peer even between requests).
async fn connect_one(addr: SocketAddr, keepalive_idle: Duration) -> io::Result<TcpStream> {
    let socket = if addr.is_ipv4() {
        TcpSocket::new_v4()?
    } else {
        TcpSocket::new_v6()?
    };
    socket.set_nodelay(true)?;
    let keepalive = socket2::TcpKeepalive::new()
        .with_time(keepalive_idle)
        .with_interval(Duration::from_secs(1))
        .with_retries(3);
    socket2::SockRef::from(&socket).set_tcp_keepalive(&keepalive)?;
    socket.connect(addr).await
}
