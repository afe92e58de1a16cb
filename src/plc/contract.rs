//! The PLC contract as data: the values one cycle reads from the PLC and writes to it, and
//! the meaning of every bit of the control word (PLC -> daemon) and of the status word
//! (daemon -> PLC). The daemon, the simulated PLC and the tests all use these definitions;
//! none keeps its own copy of a bit.
//!
//! The records carry values AS READ: a NaN, an infinity or a sensor-absent sentinel is a
//! value here (a sentinel reads as NaN), and `None` only means that the map does not place
//! the optional signal. Judging what is usable is the daemon's job (`daemon::validate`).

/// The largest sway angle magnitude a PLC value may carry [rad]: the input validator
/// refuses a larger sway reading, and the `sway_angle_out` encoding must carry this range.
pub const MAX_SWAY_ANGLE: f64 = 1.0;

use std::fmt;

use super::signal::{Direction, Signal, SIGNALS, SIGNAL_COUNT};

/// The PLC's request word (register 13 in the default map).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ControlWord(pub u16);

impl ControlWord {
    /// bit 0: anti-sway enable request.
    pub const ENABLE: u16 = 1 << 0;
    /// bit 1: shadow-only request (compute and publish, command = operator demand).
    pub const SHADOW: u16 = 1 << 1;
    /// bit 2: positioning (target) mode request: the daemon plans the move to
    /// `target_position` itself.
    pub const POSITIONING: u16 = 1 << 2;
    /// bit 3: path mode request: the daemon plans trolley and hoist together to
    /// `target_position` and `hoist_target` over the obstacle profile and writes the hoist
    /// speed command (`hoist_speed_command`).
    pub const PATH: u16 = 1 << 3;
    /// Every bit with a meaning; the others are reserved and should be 0.
    pub const DEFINED: u16 = Self::ENABLE | Self::SHADOW | Self::POSITIONING | Self::PATH;

    pub const fn bits(self) -> u16 {
        self.0
    }

    pub const fn enable(self) -> bool {
        self.0 & Self::ENABLE != 0
    }

    pub const fn shadow(self) -> bool {
        self.0 & Self::SHADOW != 0
    }

    pub const fn positioning(self) -> bool {
        self.0 & Self::POSITIONING != 0
    }

    pub const fn path(self) -> bool {
        self.0 & Self::PATH != 0
    }

    /// The PLC asks for anti-sway on its drive: enable set, shadow clear.
    pub const fn requests_drive(self) -> bool {
        self.enable() && !self.shadow()
    }

    /// Reserved bits that are set (0 from a PLC that keeps the contract).
    pub const fn reserved(self) -> u16 {
        self.0 & !Self::DEFINED
    }
}

/// The daemon's status word (register 107 in the default map). The PLC forwards the
/// command only while ACTIVE is set, FAULT is clear and the daemon heartbeat moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StatusWord(pub u16);

impl StatusWord {
    /// bit 0: the command register carries anti-sway; the PLC may forward it.
    pub const ACTIVE: u16 = 1 << 0;
    /// bit 1: SHADOW: everything computed and published, command = operator demand.
    pub const SHADOW: u16 = 1 << 1;
    /// bit 2: FAULT: bypass because of a fault (reason in logs and metrics).
    pub const FAULT: u16 = 1 << 2;
    /// bit 3: this cycle's inputs are not fresh (read failed/timed out, expired, PLC frozen).
    pub const STALE_INPUT: u16 = 1 << 3;
    /// bit 4: this cycle's inputs were rejected (NaN/infinite/out of physical range).
    pub const INVALID_INPUT: u16 = 1 << 4;
    /// bit 5: no sway source (no valid sensor and no estimate available).
    pub const NO_SWAY_SOURCE: u16 = 1 << 5;
    /// bit 6: the command was limited (acceleration, jerk, speed or correction clamp).
    pub const COMMAND_LIMITED: u16 = 1 << 6;
    /// bit 7: the sway angle in use is the sensorless estimate.
    pub const SENSORLESS: u16 = 1 << 7;
    /// bit 8: the mapped sway sensor sent no usable value this cycle (NaN, the sentinel,
    /// infinity or an implausible angle); it was ignored.
    pub const SWAY_SENSOR_REJECTED: u16 = 1 << 8;
    /// bit 9: positioning mode, a planned move to the target is running.
    pub const POSITIONING: u16 = 1 << 9;
    /// bit 10: the target was refused or no sway-free plan exists: shaped stop instead.
    pub const TARGET_REFUSED: u16 = 1 << 10;
    /// bit 11: coasting on the model through a late or missing read (`cycle.max_coast_ms`).
    pub const COASTING: u16 = 1 << 11;
    /// bit 12: the load cell sent no usable value; the last good mass is held (for at most
    /// `control::sense::mass_filter::MAX_HELD_SAMPLES` controller steps, then FAULT).
    pub const MASS_HELD: u16 = 1 << 12;
    /// bit 13: inconsistent input or authority exceeded; the reason in logs and metrics
    /// (`inconsistent_input`: a signal disagrees with the others, `daemon::consistency`;
    /// `authority_exceeded`: a command would have left the envelope, `control::feedback::authority`).
    pub const INCONSISTENT: u16 = 1 << 13;
    /// bit 14: path mode, a planned move of trolley and hoist is running: the PLC forwards
    /// the hoist speed command (with ACTIVE set and FAULT clear).
    pub const PATH_ACTIVE: u16 = 1 << 14;
    /// bit 15: path mode refused (target unreachable, profile not clearable, profile
    /// missing or stale) or stopped (the clearance monitor, the hoist off its plan beyond
    /// its authority envelope, the joystick); the reason in logs and metrics.
    pub const PATH_REFUSED: u16 = 1 << 15;

    pub const fn bits(self) -> u16 {
        self.0
    }

    /// Whether every bit of `mask` is set.
    pub const fn has(self, mask: u16) -> bool {
        self.0 & mask == mask
    }

    /// The word with the bits of `mask` set when `on`.
    #[must_use]
    pub const fn with(self, mask: u16, on: bool) -> Self {
        if on {
            Self(self.0 | mask)
        } else {
            self
        }
    }

    /// The word with the bits of `mask` cleared when `off`.
    #[must_use]
    pub const fn without(self, mask: u16, off: bool) -> Self {
        if off {
            Self(self.0 & !mask)
        } else {
            self
        }
    }

    /// What the PLC forwards on: ACTIVE set and FAULT clear.
    pub const fn forwardable(self) -> bool {
        self.has(Self::ACTIVE) && !self.has(Self::FAULT)
    }
}

/// One cycle's values read from the PLC, in engineering units (SI), as read: one value per
/// PLC -> daemon signal of the table ([`Signal::inputs`]), so a new signal needs no new
/// field. Numbers may be NaN or infinite; an optional signal the map does not place is
/// [`Value::Absent`].
#[derive(Clone, Copy, PartialEq)]
pub struct PlcInputs {
    values: [Value; SIGNAL_COUNT],
}

impl Default for PlcInputs {
    /// Zero for every required number and word and for the acceleration demand (the one
    /// operator signal every map had before the speed reference), absent for every other
    /// optional signal.
    fn default() -> Self {
        let mut values = [Value::Absent; SIGNAL_COUNT];
        for (slot, info) in values.iter_mut().zip(SIGNALS) {
            let zero = info.required || info.signal == Signal::OperatorAcceleration;
            if info.direction == Direction::Input && zero {
                *slot = if info.word {
                    Value::Word(0)
                } else {
                    Value::Number(0.0)
                };
            }
        }
        Self { values }
    }
}

impl fmt::Debug for PlcInputs {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut m = f.debug_map();
        for s in Signal::inputs() {
            m.entry(&s.name(), &self.get(s));
        }
        m.finish()
    }
}

/// One cycle's values the daemon writes to the PLC.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlcOutputs {
    /// Trolley acceleration command [m/s^2].
    pub acceleration_command: f64,
    /// Sway frequency in use [Hz] (written only if the map has `frequency_hz`).
    pub frequency_hz: f64,
    /// Sway angle in use [rad] (written only if the map has `sway_angle_out`).
    pub sway_angle: f64,
    /// Daemon heartbeat counter.
    pub daemon_heartbeat: u16,
    /// Status bits.
    pub status_word: StatusWord,
    /// Hoist speed command [m/s, + = paying rope out] (written only if the map has
    /// `hoist_speed_command`; 0 unless path mode is active).
    pub hoist_speed_command: f64,
}

/// One signal's value in a record: a number in engineering units, or a word.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// A measurement or command [SI units]; may be NaN or infinite.
    Number(f64),
    /// A counter or bit field.
    Word(u16),
    /// An optional signal with no value (not mapped, or the server has none to serve).
    Absent,
}

impl From<f64> for Value {
    fn from(v: f64) -> Self {
        Value::Number(v)
    }
}

impl From<Option<f64>> for Value {
    fn from(v: Option<f64>) -> Self {
        v.map_or(Value::Absent, Value::Number)
    }
}

impl From<u16> for Value {
    fn from(w: u16) -> Self {
        Value::Word(w)
    }
}

impl From<ControlWord> for Value {
    fn from(w: ControlWord) -> Self {
        Value::Word(w.bits())
    }
}

impl PlcInputs {
    /// The value of an input signal (`None` for an output signal).
    pub fn get(&self, signal: Signal) -> Option<Value> {
        (signal.direction() == Direction::Input)
            .then(|| self.values.get(signal as usize).copied())
            .flatten()
    }

    /// Stores a value of an input signal; an output signal, or a word for a number (or the
    /// reverse), is ignored.
    pub fn set(&mut self, signal: Signal, value: Value) {
        let fits = match value {
            Value::Word(_) => signal.is_word(),
            Value::Number(_) | Value::Absent => !signal.is_word(),
        };
        if fits && signal.direction() == Direction::Input {
            if let Some(slot) = self.values.get_mut(signal as usize) {
                *slot = value;
            }
        }
    }

    /// The record with `signal` set to `value` (builds a record in one expression).
    #[must_use]
    pub fn with(mut self, signal: Signal, value: impl Into<Value>) -> Self {
        self.set(signal, value.into());
        self
    }

    /// A number signal's value; NaN when absent.
    pub fn number(&self, signal: Signal) -> f64 {
        self.optional(signal).unwrap_or(f64::NAN)
    }

    /// A number signal's value; `None` when absent (the map does not place it).
    pub fn optional(&self, signal: Signal) -> Option<f64> {
        match self.get(signal) {
            Some(Value::Number(v)) => Some(v),
            _ => None,
        }
    }

    /// A word signal's value (0 when absent).
    pub fn word(&self, signal: Signal) -> u16 {
        match self.get(signal) {
            Some(Value::Word(w)) => w,
            _ => 0,
        }
    }

    /// The PLC's request bits.
    pub fn control_word(&self) -> ControlWord {
        ControlWord(self.word(Signal::ControlWord))
    }
}

impl PlcOutputs {
    /// The value of an output signal (`None` for an input signal).
    pub fn get(&self, signal: Signal) -> Option<Value> {
        Some(match signal {
            Signal::AccelerationCommand => Value::Number(self.acceleration_command),
            Signal::FrequencyHz => Value::Number(self.frequency_hz),
            Signal::SwayAngleOut => Value::Number(self.sway_angle),
            Signal::DaemonHeartbeat => Value::Word(self.daemon_heartbeat),
            Signal::StatusWord => Value::Word(self.status_word.bits()),
            Signal::HoistSpeedCommand => Value::Number(self.hoist_speed_command),
            _ => return None,
        })
    }

    /// Stores a decoded value; a mismatched kind or an input signal is ignored.
    pub fn set(&mut self, signal: Signal, value: Value) {
        match (signal, value) {
            (Signal::AccelerationCommand, Value::Number(v)) => self.acceleration_command = v,
            (Signal::FrequencyHz, Value::Number(v)) => self.frequency_hz = v,
            (Signal::SwayAngleOut, Value::Number(v)) => self.sway_angle = v,
            (Signal::DaemonHeartbeat, Value::Word(w)) => self.daemon_heartbeat = w,
            (Signal::StatusWord, Value::Word(w)) => self.status_word = StatusWord(w),
            (Signal::HoistSpeedCommand, Value::Number(v)) => self.hoist_speed_command = v,
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn control_word_bits() {
        let cw = ControlWord(0b101);
        assert!(cw.enable() && !cw.shadow() && cw.positioning() && cw.requests_drive());
        assert!(!ControlWord(0b11).requests_drive());
        assert_eq!(ControlWord(0xff07).reserved(), 0xff00);
        assert_eq!(ControlWord(0b1111).reserved(), 0);
        assert!(ControlWord(0b1001).path() && !ControlWord(0b111).path());
    }

    #[test]
    fn status_word_bits_are_the_documented_table() {
        let bits = [
            StatusWord::ACTIVE,
            StatusWord::SHADOW,
            StatusWord::FAULT,
            StatusWord::STALE_INPUT,
            StatusWord::INVALID_INPUT,
            StatusWord::NO_SWAY_SOURCE,
            StatusWord::COMMAND_LIMITED,
            StatusWord::SENSORLESS,
            StatusWord::SWAY_SENSOR_REJECTED,
            StatusWord::POSITIONING,
            StatusWord::TARGET_REFUSED,
            StatusWord::COASTING,
            StatusWord::MASS_HELD,
            StatusWord::INCONSISTENT,
            StatusWord::PATH_ACTIVE,
            StatusWord::PATH_REFUSED,
        ];
        for (i, b) in bits.iter().enumerate() {
            assert_eq!(*b, 1 << i);
        }
        let w = StatusWord::default().with(StatusWord::ACTIVE, true);
        assert!(w.forwardable());
        assert!(!w.with(StatusWord::FAULT, true).forwardable());
        assert!(!StatusWord(0).forwardable());
    }

    #[test]
    fn every_signal_belongs_to_exactly_one_record() {
        let i = PlcInputs::default();
        let o = PlcOutputs::default();
        for s in Signal::ALL {
            let input = s.direction() == Direction::Input;
            assert_eq!(i.get(s).is_some(), input, "{s}");
            assert_eq!(o.get(s).is_some(), !input, "{s}");
        }
    }

    #[test]
    fn set_then_get_gives_the_value_back() {
        let mut i = PlcInputs::default();
        for (n, s) in Signal::inputs().enumerate() {
            let v = if s.is_word() {
                Value::Word(n as u16 + 1)
            } else {
                Value::Number(n as f64 + 0.5)
            };
            i.set(s, v);
            assert_eq!(i.get(s), Some(v), "{s}");
        }
        i.set(Signal::SwayAngle, Value::Absent);
        assert_eq!(i.optional(Signal::SwayAngle), None);
        assert!(i.number(Signal::SwayAngle).is_nan());
        // Kinds must fit: a number for a word signal is ignored.
        i.set(Signal::PlcHeartbeat, Value::Number(3.0));
        assert_eq!(i.get(Signal::PlcHeartbeat), Some(Value::Word(7)));
        let d = PlcInputs::default();
        assert_eq!(d.get(Signal::Mass), Some(Value::Number(0.0)));
        assert_eq!(d.get(Signal::TargetPosition), Some(Value::Absent));
        assert_eq!(d.control_word(), ControlWord(0));
        let mut o = PlcOutputs::default();
        o.set(Signal::StatusWord, Value::Word(5));
        o.set(Signal::AccelerationCommand, Value::Number(-0.25));
        assert_eq!(o.status_word, StatusWord(5));
        assert_eq!(
            o.get(Signal::AccelerationCommand),
            Some(Value::Number(-0.25))
        );
    }
}
