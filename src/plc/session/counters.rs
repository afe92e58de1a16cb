//! What the Modbus client session counts: every request, every failure by kind, every
//! connect, drop, late reply and deferred reconnect, monotonic since the session was made.
//! A plain record the daemon exports as metrics (`telemetry/metrics.rs`).

use crate::plc::error::ErrorKind;

/// Errors by kind (see [`ErrorKind`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ErrorCounts {
    pub timeout: u64,
    pub transport: u64,
    pub protocol: u64,
    pub exception: u64,
    pub decode: u64,
    pub encode: u64,
    pub not_connected: u64,
}

impl ErrorCounts {
    /// The count for one kind.
    pub fn get(&self, kind: ErrorKind) -> u64 {
        match kind {
            ErrorKind::Timeout => self.timeout,
            ErrorKind::Transport => self.transport,
            ErrorKind::Protocol => self.protocol,
            ErrorKind::Exception => self.exception,
            ErrorKind::Decode => self.decode,
            ErrorKind::Encode => self.encode,
            ErrorKind::NotConnected => self.not_connected,
        }
    }

    pub(super) fn bump(&mut self, kind: ErrorKind) {
        let c = match kind {
            ErrorKind::Timeout => &mut self.timeout,
            ErrorKind::Transport => &mut self.transport,
            ErrorKind::Protocol => &mut self.protocol,
            ErrorKind::Exception => &mut self.exception,
            ErrorKind::Decode => &mut self.decode,
            ErrorKind::Encode => &mut self.encode,
            ErrorKind::NotConnected => &mut self.not_connected,
        };
        *c = c.saturating_add(1);
    }

    /// Sum over all kinds.
    pub fn total(&self) -> u64 {
        ErrorKind::ALL.iter().map(|&k| self.get(k)).sum()
    }
}

/// Session counters, monotonic since the session was created.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SessionCounters {
    /// Modbus requests sent (reads and writes; connects not included).
    pub requests: u64,
    /// Failed calls by kind; connect failures count as `timeout` or `transport`.
    pub errors: ErrorCounts,
    /// Successful TCP connects, the first one included.
    pub connects: u64,
    /// Successful connects after a lost connection (`connects - 1` once connected).
    pub reconnects: u64,
    /// Connect attempts that failed.
    pub connect_failures: u64,
    /// Connections dropped because of a timeout, transport or protocol error.
    pub disconnects: u64,
    /// The last Modbus exception code received, if any.
    pub last_exception: Option<u8>,
    /// Answers that arrived after their call had stopped waiting (cancelled by the caller),
    /// matched by transaction id and dropped; the connection was kept.
    pub late_replies: u64,
    /// Connect attempts deferred because the minute's reconnect budget was spent.
    pub budget_waits: u64,
}
