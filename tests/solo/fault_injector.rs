//! The fault injector: a Modbus TCP proxy between the daemon and the simulated PLC that
//! parses every frame (MBAP header + PDU, requests and responses in lockstep, as the daemon
//! sends them) and can refuse connections, reset mid-request, delay past the timeout,
//! stall, drop one direction, answer exceptions on reads or writes, corrupt read values,
//! freeze the PLC heartbeat and toggle the control word. It records every write the daemon
//! sends (command, status word) and whether the read before it was corrupted.
#![allow(dead_code)]

use std::net::SocketAddr;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};

/// A value written into a read response.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Corruption {
    /// This f32 at this register address of the default map.
    F32(u16, f32),
    /// Random bits in these two registers (a fresh draw per response).
    Random(u16),
}

/// Which requests an exception answers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum On {
    Reads,
    Writes,
}

/// What the proxy does now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fault {
    /// Forward everything.
    Pass,
    /// Close every connection and refuse (reset) new ones.
    Refuse,
    /// Reset the connection when a request arrives (nothing forwarded).
    ResetMidRequest,
    /// Hold each response this long before passing it on.
    Delay(Duration),
    /// Forward requests, never answer (the connection stays open).
    Stall,
    /// Requests are swallowed (daemon -> PLC direction dropped).
    DropRequests,
    /// Responses are swallowed (PLC -> daemon direction dropped).
    DropResponses,
    /// Answer with this Modbus exception code instead of forwarding.
    Exception(u8, On),
    /// Change a value in every read response.
    Corrupt(Corruption),
    /// The PLC heartbeat (register 12) keeps the value it had when the fault started.
    FreezeHeartbeat,
    /// The control word (register 13) alternates enable / nothing on every read.
    ToggleControlWord,
    /// A flapping link: each connection answers its first request, then resets.
    Flap,
}

/// One write the daemon sent (to the output block at 100).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WriteRecord {
    pub at: Instant,
    pub command: f32,
    pub status: u16,
    pub heartbeat: u16,
    /// The read response delivered just before it on the same connection was corrupted.
    pub after_corrupt_read: bool,
    /// The PLC acknowledged it (it reached the register image).
    pub acked: bool,
}

#[derive(Debug)]
struct State {
    fault: Fault,
    frozen_heartbeat: Option<u16>,
    toggle: bool,
    writes: Vec<WriteRecord>,
    connections: u64,
    generation: u64,
}

/// A running proxy (its own tokio runtime; dropped = stopped).
pub struct Proxy {
    pub addr: SocketAddr,
    state: Arc<Mutex<State>>,
    _rt: tokio::runtime::Runtime,
}

impl Proxy {
    /// Listens on a free loopback port and forwards to `upstream`.
    pub fn start(upstream: SocketAddr) -> Self {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .unwrap();
        let listener = rt
            .block_on(TcpListener::bind(SocketAddr::from(([127, 0, 0, 1], 0))))
            .unwrap();
        let addr = listener.local_addr().unwrap();
        let state = Arc::new(Mutex::new(State {
            fault: Fault::Pass,
            frozen_heartbeat: None,
            toggle: false,
            writes: Vec::new(),
            connections: 0,
            generation: 0,
        }));
        let st = state.clone();
        rt.spawn(async move {
            loop {
                let Ok((client, _)) = listener.accept().await else {
                    tokio::time::sleep(Duration::from_millis(10)).await;
                    continue;
                };
                let refuse = {
                    let mut s = st.lock().unwrap();
                    s.connections += 1;
                    s.fault == Fault::Refuse
                };
                if refuse {
                    reset(client);
                    continue;
                }
                let st = st.clone();
                tokio::spawn(async move {
                    let _ = serve(client, upstream, st).await;
                });
            }
        });
        Self {
            addr,
            state,
            _rt: rt,
        }
    }

    /// Switches the fault (every open connection sees it at its next frame; `Refuse` also
    /// closes them).
    pub fn set(&self, fault: Fault) {
        let mut s = self.state.lock().unwrap();
        s.fault = fault;
        s.frozen_heartbeat = None;
        s.generation += 1;
    }

    pub fn fault(&self) -> Fault {
        self.state.lock().unwrap().fault
    }

    /// The writes recorded since `since`.
    pub fn writes_since(&self, since: Instant) -> Vec<WriteRecord> {
        self.state
            .lock()
            .unwrap()
            .writes
            .iter()
            .filter(|w| w.at >= since)
            .copied()
            .collect()
    }

    /// Every write recorded so far.
    pub fn all_writes(&self) -> Vec<WriteRecord> {
        self.state.lock().unwrap().writes.clone()
    }

    /// The last acknowledged write.
    pub fn last_acked(&self) -> Option<WriteRecord> {
        self.state
            .lock()
            .unwrap()
            .writes
            .iter()
            .rev()
            .find(|w| w.acked)
            .copied()
    }

    /// Forget the recorded writes (a long soak keeps its memory flat).
    pub fn clear_writes(&self) {
        self.state.lock().unwrap().writes.clear();
    }
}

/// Close with RST (SO_LINGER 0), as a refusing or crashing peer does.
fn reset(s: TcpStream) {
    let _ = socket2::SockRef::from(&s).set_linger(Some(Duration::ZERO));
    drop(s);
}

/// One Modbus TCP frame: the 7-byte MBAP header and the PDU.
async fn read_frame(s: &mut TcpStream) -> std::io::Result<Vec<u8>> {
    let mut head = [0u8; 7];
    s.read_exact(&mut head).await?;
    let len = usize::from(u16::from_be_bytes([head[4], head[5]]));
    if !(2..=260).contains(&len) {
        return Err(std::io::Error::other("bad MBAP length"));
    }
    let mut frame = head.to_vec();
    frame.resize(7 + len - 1, 0);
    s.read_exact(&mut frame[7..]).await?;
    Ok(frame)
}

/// An exception response to `req`.
fn exception(req: &[u8], code: u8) -> Vec<u8> {
    vec![req[0], req[1], 0, 0, 0, 3, req[6], req[7] | 0x80, code]
}

/// Waits until the fault generation changes or the client closes.
async fn hold(client: &mut TcpStream, st: &Arc<Mutex<State>>) {
    let generation = st.lock().unwrap().generation;
    let mut buf = [0u8; 64];
    loop {
        tokio::select! {
            r = client.read(&mut buf) => {
                if matches!(r, Ok(0) | Err(_)) { return; }
            }
            () = tokio::time::sleep(Duration::from_millis(10)) => {
                if st.lock().unwrap().generation != generation { return; }
            }
        }
    }
}

async fn serve(
    mut client: TcpStream,
    upstream: SocketAddr,
    st: Arc<Mutex<State>>,
) -> std::io::Result<()> {
    client.set_nodelay(true)?;
    let mut plc = TcpStream::connect(upstream).await?;
    plc.set_nodelay(true)?;
    let mut last_read_corrupt = false;
    let mut served: u64 = 0;
    loop {
        let req = read_frame(&mut client).await?;
        served += 1;
        let mut fault = st.lock().unwrap().fault;
        if fault == Fault::Flap && served > 1 {
            fault = Fault::ResetMidRequest;
        }
        let fc = req.get(7).copied().unwrap_or(0);
        let is_write = fc == 0x10 || fc == 0x06;
        let is_read = fc == 0x03 || fc == 0x04;
        let start = u16::from_be_bytes([req[8], req[9]]);
        let write_at = Instant::now();
        let record = |acked: bool| {
            if fc == 0x10 && start == 100 && req.len() >= 13 + 16 {
                let w = |i: usize| u16::from_be_bytes([req[13 + 2 * i], req[14 + 2 * i]]);
                let command = f32::from_bits((u32::from(w(0)) << 16) | u32::from(w(1)));
                Some(WriteRecord {
                    at: write_at,
                    command,
                    status: w(7),
                    heartbeat: w(6),
                    after_corrupt_read: last_read_corrupt,
                    acked,
                })
            } else {
                None
            }
        };
        match fault {
            Fault::Refuse | Fault::ResetMidRequest => {
                if let Some(w) = record(false) {
                    st.lock().unwrap().writes.push(w);
                }
                reset(client);
                return Ok(());
            }
            Fault::DropRequests => {
                if let Some(w) = record(false) {
                    st.lock().unwrap().writes.push(w);
                }
                hold(&mut client, &st).await;
                return Ok(());
            }
            Fault::Exception(code, on)
                if (on == On::Reads && is_read) || (on == On::Writes && is_write) =>
            {
                if let Some(w) = record(false) {
                    st.lock().unwrap().writes.push(w);
                }
                client.write_all(&exception(&req, code)).await?;
                continue;
            }
            _ => {}
        }
        plc.write_all(&req).await?;
        let mut resp = read_frame(&mut plc).await?;
        let fault = st.lock().unwrap().fault;
        match fault {
            Fault::Stall | Fault::DropResponses => {
                if let Some(w) = record(true) {
                    st.lock().unwrap().writes.push(w);
                }
                hold(&mut client, &st).await;
                return Ok(());
            }
            Fault::Delay(d) => tokio::time::sleep(d).await,
            _ => {}
        }
        let acked = resp.get(7).is_some_and(|f| f & 0x80 == 0);
        if let Some(w) = record(acked) {
            st.lock().unwrap().writes.push(w);
        }
        if fc == 0x03 && acked && start == 0 {
            last_read_corrupt = modify_read(&mut resp, fault, &st);
        } else if is_read {
            last_read_corrupt = false;
        }
        client.write_all(&resp).await?;
    }
}

/// Applies a value fault to a read response of registers from 0; whether it changed a
/// value the daemon must not act on (a corrupt read).
fn modify_read(resp: &mut [u8], fault: Fault, st: &Arc<Mutex<State>>) -> bool {
    let n = usize::from(resp.get(8).copied().unwrap_or(0)) / 2;
    let heartbeat = if 12 < n {
        u16::from_be_bytes([resp[9 + 24], resp[10 + 24]])
    } else {
        0
    };
    let mut set = |addr: u16, v: u16| {
        let a = usize::from(addr);
        if a < n {
            resp[9 + 2 * a..11 + 2 * a].copy_from_slice(&v.to_be_bytes());
        }
    };
    match fault {
        Fault::Corrupt(Corruption::F32(addr, v)) => {
            let b = v.to_bits();
            set(addr, (b >> 16) as u16);
            set(addr + 1, b as u16);
            true
        }
        Fault::Corrupt(Corruption::Random(addr)) => {
            let b: u32 = rand::random();
            set(addr, (b >> 16) as u16);
            set(addr + 1, b as u16);
            true
        }
        Fault::FreezeHeartbeat => {
            let frozen = *st.lock().unwrap().frozen_heartbeat.get_or_insert(heartbeat);
            set(12, frozen);
            false
        }
        Fault::ToggleControlWord => {
            let on = {
                let mut s = st.lock().unwrap();
                s.toggle = !s.toggle;
                s.toggle
            };
            set(13, u16::from(on));
            false
        }
        _ => false,
    }
}
