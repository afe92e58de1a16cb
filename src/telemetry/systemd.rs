//! systemd service notifications (`sd_notify(3)` protocol) for `Type=notify` + `WatchdogSec=`.
//!
//! The message texts come from the `sd-notify` crate's [`NotifyState`]; the socket is opened
//! once here and reused, because the control loop may call [`Notifier::watchdog`] every cycle
//! (up to 1 kHz) and `sd_notify::notify` opens a new socket per call. [`Notifier::watchdog`]
//! is paced to a quarter of `WATCHDOG_USEC`, so calling it every cycle is cheap, and because it
//! is called *from the control loop*, a stalled loop stops the pings and systemd restarts us.
//!
//! Without `NOTIFY_SOCKET` (not started by systemd, tests, the demo) every call is a no-op.

use std::ffi::OsString;
use std::os::unix::net::UnixDatagram;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use sd_notify::NotifyState;
use thiserror::Error;

/// A notification could not be delivered.
#[derive(Debug, Error)]
pub enum SystemdError {
    /// Connecting to or sending on `NOTIFY_SOCKET` failed.
    #[error("systemd notification {message:?} to {socket:?} failed: {source}")]
    Send {
        /// The message text.
        message: String,
        /// The socket path (`@` = abstract namespace).
        socket: String,
        /// The OS error.
        source: std::io::Error,
    },
}

/// A connection to the service manager's notification socket, or nothing.
#[derive(Debug)]
pub struct Notifier {
    target: Option<Target>,
    watchdog: Option<Duration>,
    epoch: Instant,
    /// Nanoseconds since `epoch` of the last watchdog ping, plus one; 0 = never.
    last_ping: AtomicU64,
}

#[derive(Debug)]
struct Target {
    path: OsString,
    socket: UnixDatagram,
}

fn connect(path: &OsString) -> std::io::Result<UnixDatagram> {
    let socket = UnixDatagram::unbound()?;
    let bytes = std::os::unix::ffi::OsStrExt::as_bytes(path.as_os_str());
    if let Some(name) = bytes.strip_prefix(b"@") {
        // Abstract-namespace socket (systemd uses these in containers and for user managers).
        use std::os::linux::net::SocketAddrExt;
        let addr = std::os::unix::net::SocketAddr::from_abstract_name(name)?;
        socket.connect_addr(&addr)?;
    } else {
        socket.connect(path)?;
    }
    Ok(socket)
}

impl Notifier {
    /// A notifier for the environment systemd gives us: `NOTIFY_SOCKET` (absent = no-op) and
    /// `WATCHDOG_USEC`/`WATCHDOG_PID` (absent or another PID = no watchdog).
    pub fn from_env() -> Result<Self, SystemdError> {
        let path = std::env::var_os("NOTIFY_SOCKET").filter(|p| !p.is_empty());
        let watchdog = sd_notify::watchdog_enabled();
        match path {
            Some(p) => Self::with_socket(p, watchdog),
            None => Ok(Self::disabled()),
        }
    }

    /// A notifier that does nothing.
    pub fn disabled() -> Self {
        Self {
            target: None,
            watchdog: None,
            epoch: Instant::now(),
            last_ping: AtomicU64::new(0),
        }
    }

    /// A notifier sending to `socket` with an optional watchdog interval.
    pub fn with_socket(
        socket: impl Into<OsString>,
        watchdog: Option<Duration>,
    ) -> Result<Self, SystemdError> {
        let path = socket.into();
        let sock = connect(&path).map_err(|source| SystemdError::Send {
            message: String::from("(connect)"),
            socket: path.to_string_lossy().into_owned(),
            source,
        })?;
        Ok(Self {
            target: Some(Target { path, socket: sock }),
            watchdog,
            epoch: Instant::now(),
            last_ping: AtomicU64::new(0),
        })
    }

    /// True when a notification socket is configured.
    pub fn is_enabled(&self) -> bool {
        self.target.is_some()
    }

    /// The watchdog interval systemd expects pings within (`WatchdogSec=`), if any.
    pub fn watchdog_interval(&self) -> Option<Duration> {
        self.watchdog
    }

    fn send(&self, states: &[NotifyState<'_>]) -> Result<(), SystemdError> {
        let Some(t) = &self.target else {
            return Ok(());
        };
        let mut msg = String::new();
        for s in states {
            msg.push_str(&s.to_string());
            msg.push('\n');
        }
        let err = |source| SystemdError::Send {
            message: msg.trim_end().to_owned(),
            socket: t.path.to_string_lossy().into_owned(),
            source,
        };
        match t.socket.send(msg.as_bytes()) {
            Ok(n) if n == msg.len() => Ok(()),
            Ok(_) => Err(err(std::io::Error::new(
                std::io::ErrorKind::WriteZero,
                "incomplete datagram",
            ))),
            // The manager re-created its socket (daemon-reexec): reconnect once.
            Err(_) => {
                let s = connect(&t.path).map_err(err)?;
                s.send(msg.as_bytes()).map_err(err)?;
                Ok(())
            }
        }
    }

    /// `READY=1` (with a status line): startup finished, the first good cycle ran.
    pub fn ready(&self, status: &str) -> Result<(), SystemdError> {
        self.send(&[NotifyState::Ready, NotifyState::Status(status)])
    }

    /// `STATUS=...`: one line shown by `systemctl status`.
    pub fn status(&self, status: &str) -> Result<(), SystemdError> {
        self.send(&[NotifyState::Status(status)])
    }

    /// `STOPPING=1`: shutdown began (the bypass status is being written).
    pub fn stopping(&self) -> Result<(), SystemdError> {
        self.send(&[NotifyState::Stopping])
    }

    /// `WATCHDOG=1`, paced: sends only if the watchdog is enabled and a quarter of its
    /// interval passed since the last ping, so it can be called every cycle. Returns whether a
    /// ping was sent.
    pub fn watchdog(&self) -> Result<bool, SystemdError> {
        self.watchdog_at(Instant::now())
    }

    /// [`Notifier::watchdog`] with the caller's clock reading.
    pub fn watchdog_at(&self, now: Instant) -> Result<bool, SystemdError> {
        let Some(interval) = self.watchdog else {
            return Ok(false);
        };
        if self.target.is_none() {
            return Ok(false);
        }
        let now_ns = u64::try_from(now.saturating_duration_since(self.epoch).as_nanos())
            .unwrap_or(u64::MAX - 1)
            .saturating_add(1);
        let last = self.last_ping.load(Ordering::Relaxed);
        let pace = u64::try_from((interval / 4).as_nanos()).unwrap_or(u64::MAX);
        if last != 0 && now_ns.saturating_sub(last) < pace {
            return Ok(false);
        }
        self.last_ping.store(now_ns, Ordering::Relaxed);
        self.send(&[NotifyState::Watchdog])?;
        Ok(true)
    }

    /// `WATCHDOG=1` now, unpaced.
    pub fn watchdog_now(&self) -> Result<(), SystemdError> {
        self.send(&[NotifyState::Watchdog])
    }
}
