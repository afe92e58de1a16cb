//! Every signal of the PLC contract, in ONE table: its settings key, which way it travels,
//! whether a map must place it, whether it is a bit-field word, and where the default map
//! puts it. The register map, the plans, the decoded records, the daemon's fault names and
//! the metric labels all take these facts from [`SIGNALS`], so adding a signal means one
//! variant, one row here and its field in [`super::contract`].

use std::fmt;

/// Which way a signal travels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// PLC -> daemon (the daemon reads it).
    Input,
    /// Daemon -> PLC (the daemon writes it).
    Output,
}

/// Every signal the map can place. The settings key of each is its [`Signal::name`].
///
/// The discriminant is the row of [`SIGNALS`] (checked by a test).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Signal {
    TrolleyPosition,
    TrolleyVelocity,
    CableLength,
    Mass,
    SwayAngle,
    OperatorAcceleration,
    PlcHeartbeat,
    ControlWord,
    TargetPosition,
    HoistTarget,
    HoistSpeed,
    OperatorSpeedReference,
    AccelerationCommand,
    FrequencyHz,
    SwayAngleOut,
    DaemonHeartbeat,
    StatusWord,
    HoistSpeedCommand,
}

/// The facts about one signal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SignalInfo {
    pub signal: Signal,
    /// The settings key below `plc.map`, the log name and the metric label.
    pub name: &'static str,
    pub direction: Direction,
    /// A map without it is refused. Optional inputs decode to `None` when not mapped.
    pub required: bool,
    /// A counter or bit field: carried as `u16` (or one bit in a coil/discrete input),
    /// never scaled.
    pub word: bool,
    /// Holding-register address in the default map (f32 ABCD, or u16 for a word).
    pub default_address: u16,
}

const fn row(
    signal: Signal,
    name: &'static str,
    direction: Direction,
    required: bool,
    word: bool,
    default_address: u16,
) -> SignalInfo {
    SignalInfo {
        signal,
        name,
        direction,
        required,
        word,
        default_address,
    }
}

/// Number of signals.
pub const SIGNAL_COUNT: usize = 18;

/// The signal table, inputs first, in the order maps are checked and listed.
pub const SIGNALS: [SignalInfo; SIGNAL_COUNT] = {
    use Direction::{Input as In, Output as Out};
    use Signal as S;
    [
        row(S::TrolleyPosition, "trolley_position", In, true, false, 0),
        row(S::TrolleyVelocity, "trolley_velocity", In, true, false, 2),
        row(S::CableLength, "cable_length", In, true, false, 4),
        row(S::Mass, "mass", In, true, false, 6),
        // Optional: leave it out when no sway sensor is fitted.
        row(S::SwayAngle, "sway_angle", In, false, false, 8),
        // The operator's acceleration demand: optional since the speed reference (20)
        // exists; a map must place at least one of the two.
        row(
            S::OperatorAcceleration,
            "operator_acceleration",
            In,
            false,
            false,
            10,
        ),
        row(S::PlcHeartbeat, "plc_heartbeat", In, true, true, 12),
        row(S::ControlWord, "control_word", In, true, true, 13),
        // Positioning mode (control word bit 2); optional, NaN = none / unknown.
        row(S::TargetPosition, "target_position", In, false, false, 14),
        row(S::HoistTarget, "hoist_target", In, false, false, 16),
        row(S::HoistSpeed, "hoist_speed", In, false, false, 18),
        // The joystick's trolley speed reference [m/s] (NaN = not provided: the
        // acceleration demand at 10 is used).
        row(
            S::OperatorSpeedReference,
            "operator_speed_reference",
            In,
            false,
            false,
            20,
        ),
        row(
            S::AccelerationCommand,
            "acceleration_command",
            Out,
            true,
            false,
            100,
        ),
        // Informational outputs a PLC may have no room for.
        row(S::FrequencyHz, "frequency_hz", Out, false, false, 102),
        row(S::SwayAngleOut, "sway_angle_out", Out, false, false, 104),
        row(S::DaemonHeartbeat, "daemon_heartbeat", Out, true, true, 106),
        row(S::StatusWord, "status_word", Out, true, true, 107),
        // Path mode (control word bit 3): the hoist speed command [m/s, + = lowering],
        // forwarded by the PLC only while status bits 0 and 14 are set and 2 is clear;
        // 0 in every other cycle.
        row(
            S::HoistSpeedCommand,
            "hoist_speed_command",
            Out,
            false,
            false,
            108,
        ),
    ]
};

impl Signal {
    /// All signals, in [`SIGNALS`] order.
    pub const ALL: [Signal; SIGNAL_COUNT] = {
        let mut all = [Signal::TrolleyPosition; SIGNAL_COUNT];
        let mut i = 0;
        while i < SIGNAL_COUNT {
            all[i] = SIGNALS[i].signal;
            i += 1;
        }
        all
    };

    /// This signal's row of [`SIGNALS`].
    pub const fn info(self) -> &'static SignalInfo {
        &SIGNALS[self as usize]
    }

    /// The settings key below `plc.map`.
    pub const fn name(self) -> &'static str {
        self.info().name
    }

    pub const fn direction(self) -> Direction {
        self.info().direction
    }

    /// Optional signals may be left out of the map.
    pub const fn is_required(self) -> bool {
        self.info().required
    }

    /// Counters and bit fields: carried as `u16` (or a single bit in a coil/discrete input),
    /// never scaled.
    pub const fn is_word(self) -> bool {
        self.info().word
    }

    /// The signal whose settings key is `name`.
    pub fn from_name(name: &str) -> Option<Signal> {
        SIGNALS.iter().find(|i| i.name == name).map(|i| i.signal)
    }

    /// The PLC -> daemon signals, in table order.
    pub fn inputs() -> impl Iterator<Item = Signal> {
        Self::ALL
            .into_iter()
            .filter(|s| s.direction() == Direction::Input)
    }
}

impl fmt::Display for Signal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A set of signals (one bit each), for "which inputs were rejected this cycle" without
/// allocating.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SignalSet(u32);

impl SignalSet {
    pub const EMPTY: SignalSet = SignalSet(0);

    pub fn insert(&mut self, signal: Signal) {
        self.0 |= 1 << signal as u32;
    }

    pub fn contains(self, signal: Signal) -> bool {
        self.0 & (1 << signal as u32) != 0
    }

    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The members, in table order.
    pub fn iter(self) -> impl Iterator<Item = Signal> {
        Signal::ALL.into_iter().filter(move |s| self.contains(*s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_is_indexed_by_the_discriminant_and_names_are_unique() {
        for (i, info) in SIGNALS.iter().enumerate() {
            assert_eq!(info.signal as usize, i, "{}", info.name);
            assert_eq!(Signal::ALL[i], info.signal);
            assert_eq!(Signal::from_name(info.name), Some(info.signal));
        }
        let mut names: Vec<&str> = SIGNALS.iter().map(|i| i.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), SIGNAL_COUNT);
        const { assert!(SIGNAL_COUNT < 32, "SignalSet holds one bit per signal") };
        // Inputs first: the read plan and the decoded record list them in this order.
        let first_output = SIGNALS
            .iter()
            .position(|i| i.direction == Direction::Output)
            .unwrap_or(SIGNAL_COUNT);
        assert!(SIGNALS[first_output..]
            .iter()
            .all(|i| i.direction == Direction::Output));
    }

    #[test]
    fn signal_sets_hold_what_was_inserted() {
        let mut s = SignalSet::EMPTY;
        assert!(s.is_empty());
        s.insert(Signal::SwayAngle);
        s.insert(Signal::ControlWord);
        assert!(s.contains(Signal::SwayAngle) && !s.contains(Signal::Mass));
        assert_eq!(
            s.iter().collect::<Vec<_>>(),
            vec![Signal::SwayAngle, Signal::ControlWord]
        );
    }
}
