//! Typed errors of the PLC layer: a bad register map (a setting the user fixes), a value
//! that cannot be decoded from or encoded into its registers, and (in the session) a
//! request that failed on the wire.
//!
//! Every map error names the full settings key (`plc.map.<signal>.<field>`) so that the
//! message points at the line of the configuration file to change.

use thiserror::Error;

use super::modbus::{RegisterKind, ValueType};
use super::signal::Signal;

/// The settings prefix of the register map; error messages name keys below it.
pub const MAP_KEY_PREFIX: &str = "plc.map";

/// A register map that cannot be used. Each variant names the offending key.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MapError {
    /// A signal the daemon cannot run without has no entry in the map.
    #[error("{MAP_KEY_PREFIX}.{signal}: required signal is missing; add a [{MAP_KEY_PREFIX}.{signal}] section with at least `address`")]
    MissingSignal { signal: Signal },

    /// Neither operator signal is mapped: the daemon would not know what the operator asks.
    #[error("{MAP_KEY_PREFIX}.operator_speed_reference: the map places neither the joystick speed reference nor the acceleration demand (plc.map.operator_acceleration); add at least one of the two sections")]
    NoOperatorSignal,

    /// The address is beyond the Modbus data model (0..=65535).
    #[error("{MAP_KEY_PREFIX}.{signal}.address = {address} is out of range; Modbus addresses are 0..=65535")]
    AddressOutOfRange { signal: Signal, address: u32 },

    /// A two-register value starts at the last address, so its second word would be 65536.
    #[error("{MAP_KEY_PREFIX}.{signal}.address = {address}: a {value_type} takes 2 registers and would run past address 65535; move it to 65534 or lower")]
    Straddles {
        signal: Signal,
        address: u32,
        value_type: ValueType,
    },

    /// Two signals of the same direction share a register (or bit).
    #[error("{MAP_KEY_PREFIX}.{signal}.address = {address} overlaps {MAP_KEY_PREFIX}.{other} ({kind} registers {other_start}..={other_end}, unit {unit_id}); give each signal its own registers")]
    Overlap {
        signal: Signal,
        address: u32,
        other: Signal,
        kind: RegisterKind,
        other_start: u32,
        other_end: u32,
        unit_id: u8,
    },

    /// A daemon->PLC signal shares a register (or bit) with a PLC->daemon signal.
    #[error("{MAP_KEY_PREFIX}.{signal}.address = {address}: this output (daemon -> PLC) overlaps the input {MAP_KEY_PREFIX}.{other} ({kind} registers {other_start}..={other_end}, unit {unit_id}); the daemon would overwrite a PLC value")]
    OutputOverlapsInput {
        signal: Signal,
        address: u32,
        other: Signal,
        kind: RegisterKind,
        other_start: u32,
        other_end: u32,
        unit_id: u8,
    },

    /// A daemon->PLC signal lives in a kind Modbus clients cannot write.
    #[error("{MAP_KEY_PREFIX}.{signal}.kind = \"{kind}\": the daemon writes this signal, so it must be \"holding\" (or \"coil\" for a heartbeat/status bit); {kind} registers are read-only for a Modbus client")]
    NotWritable { signal: Signal, kind: RegisterKind },

    /// A bit kind (coil, discrete input) used for a measurement, or a register type given
    /// for a bit kind, or a non-u16 type for a word signal.
    #[error(
        "{MAP_KEY_PREFIX}.{signal}.type = \"{value_type}\" does not fit kind \"{kind}\": {hint}"
    )]
    TypeMismatch {
        signal: Signal,
        kind: RegisterKind,
        value_type: ValueType,
        hint: &'static str,
    },

    /// Scale is zero or not a finite number.
    #[error("{MAP_KEY_PREFIX}.{signal}.scale = {scale}: must be a finite, non-zero number (engineering = raw * scale + offset)")]
    BadScale { signal: Signal, scale: f64 },

    /// Offset is not a finite number.
    #[error("{MAP_KEY_PREFIX}.{signal}.offset = {offset}: must be a finite number (engineering = raw * scale + offset)")]
    BadOffset { signal: Signal, offset: f64 },

    /// Heartbeats, control and status words are bit fields: scaling them is meaningless.
    #[error("{MAP_KEY_PREFIX}.{signal}: scale/offset must be 1/0 for a counter or bit-field word (got scale {scale}, offset {offset})")]
    WordScaled {
        signal: Signal,
        scale: f64,
        offset: f64,
    },

    /// The sentinel cannot occur in the signal's raw type.
    #[error("{MAP_KEY_PREFIX}.{signal}.sentinel = {sentinel}: not a possible raw {value_type} value{hint}")]
    BadSentinel {
        signal: Signal,
        sentinel: i64,
        value_type: ValueType,
        hint: &'static str,
    },

    /// `max_gap` is beyond what one read request can span.
    #[error("{MAP_KEY_PREFIX}.max_gap = {max_gap}: must be at most {limit} registers")]
    BadMaxGap { max_gap: u32, limit: u16 },
}

/// A response that does not fit the read plan (or, server side, an image lookup outside
/// the tables). Values never fail to decode: NaN and sentinels are values.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DecodeError {
    /// The server answered with fewer registers/bits than requested.
    #[error("short response for {kind} registers {start}..+{expected} (unit {unit_id}): got {got} values")]
    ShortResponse {
        kind: RegisterKind,
        unit_id: u8,
        start: u16,
        expected: u16,
        got: usize,
    },
    /// A register response was given where bits were expected, or the reverse.
    #[error("response for {kind} registers at {start} (unit {unit_id}) has the wrong shape (bits vs words)")]
    WrongShape {
        kind: RegisterKind,
        unit_id: u8,
        start: u16,
    },
    /// The number of responses does not match the read plan.
    #[error("expected {expected} read responses, got {got}")]
    ResponseCount { expected: usize, got: usize },
    /// The obstacle profile's replies do not hold `bins` values.
    #[error("the obstacle profile's replies do not hold its {bins} bins")]
    ProfileShape { bins: usize },
    /// A register image lookup outside the table (server side).
    #[error("{signal}: {kind} address {address} (unit {unit_id}) is not in the register image")]
    NotInImage {
        signal: Signal,
        kind: RegisterKind,
        unit_id: u8,
        address: u32,
    },
}

/// A daemon value that cannot be put on the wire in the configured type.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EncodeError {
    /// NaN or infinity: never written to a PLC.
    #[error("{signal}: refusing to write the non-finite value {value}")]
    NonFinite { signal: Signal, value: f64 },
    /// After `raw = (value - offset) / scale` the raw value does not fit the type.
    #[error("{signal}: value {value} (raw {raw}) does not fit {value_type}; change the scale/offset or type in {MAP_KEY_PREFIX}.{signal}")]
    OutOfRange {
        signal: Signal,
        value: f64,
        raw: f64,
        value_type: ValueType,
    },
    /// A register image lookup outside the table (server side).
    #[error("{signal}: {kind} address {address} (unit {unit_id}) is not in the register image")]
    NotInImage {
        signal: Signal,
        kind: RegisterKind,
        unit_id: u8,
        address: u32,
    },
}

/// What a failed session request was doing, for messages and logs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Operation {
    /// Opening the TCP connection.
    Connect,
    /// A read request (FC 01-04).
    Read {
        kind: RegisterKind,
        unit_id: u8,
        start: u16,
        count: u16,
    },
    /// A write-multiple request (FC 15/16).
    Write {
        kind: RegisterKind,
        unit_id: u8,
        start: u16,
        count: u16,
    },
}

impl std::fmt::Display for Operation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Operation::Connect => f.write_str("connect"),
            Operation::Read {
                kind,
                unit_id,
                start,
                count,
            } => write!(f, "read {count} {kind} at {start} (unit {unit_id})"),
            Operation::Write {
                kind,
                unit_id,
                start,
                count,
            } => write!(f, "write {count} {kind} at {start} (unit {unit_id})"),
        }
    }
}

/// The kind of a [`PlcError`], as the `kind` label of the error counter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ErrorKind {
    Timeout,
    Transport,
    Protocol,
    Exception,
    Decode,
    Encode,
    NotConnected,
}

impl ErrorKind {
    /// All kinds, for exporting every counter (also the zero ones).
    pub const ALL: [ErrorKind; 7] = [
        ErrorKind::Timeout,
        ErrorKind::Transport,
        ErrorKind::Protocol,
        ErrorKind::Exception,
        ErrorKind::Decode,
        ErrorKind::Encode,
        ErrorKind::NotConnected,
    ];

    /// Label value (`snake_case`).
    pub fn as_str(self) -> &'static str {
        match self {
            ErrorKind::Timeout => "timeout",
            ErrorKind::Transport => "transport",
            ErrorKind::Protocol => "protocol",
            ErrorKind::Exception => "exception",
            ErrorKind::Decode => "decode",
            ErrorKind::Encode => "encode",
            ErrorKind::NotConnected => "not_connected",
        }
    }

    /// Whether the session drops the connection after this kind of error.
    pub fn drops_connection(self) -> bool {
        matches!(
            self,
            ErrorKind::Timeout | ErrorKind::Transport | ErrorKind::Protocol
        )
    }
}

impl std::fmt::Display for ErrorKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The name of a Modbus exception code (Modbus Application Protocol v1.1b3, section 7).
pub fn exception_name(code: u8) -> &'static str {
    match code {
        0x01 => "illegal function",
        0x02 => "illegal data address",
        0x03 => "illegal data value",
        0x04 => "server device failure",
        0x05 => "acknowledge",
        0x06 => "server device busy",
        0x08 => "memory parity error",
        0x0A => "gateway path unavailable",
        0x0B => "gateway target device failed to respond",
        _ => "non-standard exception",
    }
}

/// A failed session call. Timeouts, transport and protocol errors drop the connection (the
/// session reconnects with backoff); exceptions, decode and encode errors keep it.
#[derive(Debug, Error)]
pub enum PlcError {
    /// No answer within the request (or connect) timeout.
    #[error("PLC {op}: no answer within {after:?}; check that the PLC is reachable and not overloaded, or raise the timeout")]
    Timeout {
        op: Operation,
        after: std::time::Duration,
    },
    /// The TCP connection failed (refused, reset, closed by the peer).
    #[error("PLC {op}: {}", describe_transport(source))]
    Transport {
        op: Operation,
        #[source]
        source: std::io::Error,
    },
    /// The peer answered, but not with a valid response to our request.
    #[error("PLC {op}: protocol error: {message}")]
    Protocol { op: Operation, message: String },
    /// The PLC at the address is not the configured crane: its crane id register does
    /// not hold `plc.expected_crane_id` (or could not be read). Nothing is written to it.
    #[error("wrong PLC: crane id register {address} reads {got}, plc.expected_crane_id is {expected}; nothing is written to this PLC")]
    WrongPlc {
        address: u16,
        expected: u16,
        got: String,
    },
    /// The PLC refused the request with a Modbus exception.
    #[error("PLC {op}: Modbus exception {code:#04x} ({}); check the register map against the PLC program", exception_name(*code))]
    Exception { op: Operation, code: u8 },
    /// The registers arrived but do not fit the read plan.
    #[error("PLC inputs: {0}")]
    Decode(#[from] DecodeError),
    /// The outputs cannot be written in the configured types.
    #[error("PLC outputs: {0}")]
    Encode(#[from] EncodeError),
    /// Not connected; the next connection attempt is due in `retry_in`.
    #[error("PLC not connected (next attempt in {retry_in:?}; last error: {last_error})")]
    NotConnected {
        retry_in: std::time::Duration,
        last_error: String,
    },
}

impl PlcError {
    /// The counter label for this error.
    pub fn kind(&self) -> ErrorKind {
        match self {
            PlcError::Timeout { .. } => ErrorKind::Timeout,
            PlcError::Transport { .. } => ErrorKind::Transport,
            PlcError::Protocol { .. } | PlcError::WrongPlc { .. } => ErrorKind::Protocol,
            PlcError::Exception { .. } => ErrorKind::Exception,
            PlcError::Decode(_) => ErrorKind::Decode,
            PlcError::Encode(_) => ErrorKind::Encode,
            PlcError::NotConnected { .. } => ErrorKind::NotConnected,
        }
    }
}

/// What a failed TCP exchange with the PLC means for the person reading the log. A PLC that
/// was killed or unplugged shows up as EOF, reset, EAGAIN (os error 11) or EINPROGRESS
/// (os error 115) depending on where the read was: all of them say the same thing.
pub fn describe_transport(e: &std::io::Error) -> String {
    use std::io::ErrorKind as K;
    const EAGAIN: i32 = 11;
    const EINPROGRESS: i32 = 115;
    match e.kind() {
        K::UnexpectedEof
        | K::ConnectionReset
        | K::ConnectionAborted
        | K::BrokenPipe
        | K::WouldBlock
        | K::NotConnected => "PLC closed the connection / not answering".into(),
        K::ConnectionRefused => {
            "connection refused: nothing listens at plc.address (PLC down, wrong address or port)"
                .into()
        }
        K::TimedOut => "PLC not answering (TCP timeout)".into(),
        K::HostUnreachable | K::NetworkUnreachable => {
            format!("PLC network unreachable ({e}): check cabling, routes and plc.address")
        }
        _ if matches!(e.raw_os_error(), Some(EAGAIN | EINPROGRESS)) => {
            "PLC closed the connection / not answering".into()
        }
        _ => format!("connection error: {e}"),
    }
}

#[cfg(test)]
mod transport_tests {
    use super::describe_transport;
    use std::io::{Error, ErrorKind};

    #[test]
    fn a_dead_plc_is_named_not_an_os_error_number() {
        for e in [
            Error::from_raw_os_error(11),
            Error::from_raw_os_error(115),
            Error::from(ErrorKind::UnexpectedEof),
            Error::from(ErrorKind::ConnectionReset),
            Error::from(ErrorKind::BrokenPipe),
        ] {
            let text = describe_transport(&e);
            assert_eq!(text, "PLC closed the connection / not answering", "{e}");
        }
        let refused = describe_transport(&Error::from_raw_os_error(111));
        assert!(refused.starts_with("connection refused"), "{refused}");
        let other = describe_transport(&Error::other("weird"));
        assert_eq!(other, "connection error: weird");
    }
}
