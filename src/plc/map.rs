//! The configurable register map: where each signal lives in the PLC's Modbus data model
//! and how its raw registers become an engineering value.
//!
//! In the settings file every signal is a section below `[plc.map]`:
//!
//! ```toml
//! [plc.map]
//! unit_id = 1          # default unit for every signal
//! max_gap = 0          # unused registers a read may span to merge two requests
//!
//! [plc.map.trolley_position]
//! kind = "holding"     # holding | input | coil | discrete_input
//! address = 0          # 0..=65535, zero-based (PDU) address
//! type = "f32"         # u16 | i16 | u32 | i32 | f32 | bool
//! word_order = "abcd"  # abcd | cdab | badc | dcba (libmodbus's names)
//! scale = 1.0          # engineering = raw * scale + offset
//! offset = 0.0
//! # unit_id = 2        # per-signal override
//! # sentinel = 0x8000  # raw value meaning "sensor absent"
//! ```
//!
//! A map is checked by [`RegisterMap::validate`] before anything uses it; the read and
//! write plans in [`super::io_plan`] only accept a map that passes. Which signals exist, and
//! where the default map puts them, is the signal table ([`super::signal::SIGNALS`]).

use std::fmt;

use serde::{Deserialize, Serialize};

use super::error::MapError;
use super::modbus::{RegisterKind, ValueType, WordOrder, MAX_READ_REGISTERS};
use super::signal::{Direction, Signal, SIGNALS, SIGNAL_COUNT};

fn one() -> f64 {
    1.0
}

/// Where one signal lives and how to scale it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SignalSpec {
    /// Register table; default `holding`.
    #[serde(default)]
    pub kind: RegisterKind,
    /// Zero-based (PDU) address, 0..=65535. Kept wide so that a bad value is reported by
    /// [`RegisterMap::validate`] with its key rather than as a parse error.
    pub address: u32,
    /// Raw type. Default: `bool` in coils/discrete inputs, `u16` for heartbeats and
    /// control/status words, `f32` otherwise.
    #[serde(default, rename = "type", skip_serializing_if = "Option::is_none")]
    pub value_type: Option<ValueType>,
    /// Byte/word order; default `abcd`.
    #[serde(default)]
    pub word_order: WordOrder,
    /// engineering = raw * scale + offset; default 1.
    #[serde(default = "one")]
    pub scale: f64,
    /// engineering = raw * scale + offset; default 0.
    #[serde(default)]
    pub offset: f64,
    /// Modbus unit id for this signal; default the map's `unit_id`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unit_id: Option<u8>,
    /// Raw value that means "sensor absent". Compared with the raw integer, or with the
    /// raw bit pattern (so `0x8000` works for an `i16`, `0x7FC00000` for an `f32`).
    /// An `f32` NaN always means absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sentinel: Option<i64>,
}

impl SignalSpec {
    /// A holding-register `f32`, ABCD, unscaled, on the map's unit.
    pub fn holding_f32(address: u16) -> Self {
        Self {
            kind: RegisterKind::Holding,
            address: u32::from(address),
            value_type: Some(ValueType::F32),
            word_order: WordOrder::Abcd,
            scale: 1.0,
            offset: 0.0,
            unit_id: None,
            sentinel: None,
        }
    }

    /// A holding-register `u16`.
    pub fn holding_u16(address: u16) -> Self {
        Self {
            value_type: Some(ValueType::U16),
            ..Self::holding_f32(address)
        }
    }

    /// The raw type, with the per-signal default applied when `type` is omitted.
    pub fn effective_type(&self, signal: Signal) -> ValueType {
        match self.value_type {
            Some(t) => t,
            None if self.kind.is_bit() => ValueType::Bool,
            None if signal.is_word() => ValueType::U16,
            None => ValueType::F32,
        }
    }
}

/// The whole map: one optional section per signal (required ones are checked by
/// [`RegisterMap::validate`] so the error names the key).
///
/// In TOML: `unit_id`, `max_gap`, and one table per signal keyed by [`Signal::name`];
/// unknown keys are refused.
#[derive(Debug, Clone, PartialEq)]
pub struct RegisterMap {
    /// Unit id for signals without their own; default 1.
    pub unit_id: u8,
    /// Unused registers (or bits) a read may span to merge two neighbouring requests into
    /// one; default 0 (only adjacent signals merge). Raise it only if the PLC answers reads
    /// of the registers in between.
    pub max_gap: u32,
    /// One entry per row of the signal table.
    specs: [Option<SignalSpec>; SIGNAL_COUNT],
}

impl Default for RegisterMap {
    /// The architecture's default map: every signal at its table address, holding
    /// registers, f32 ABCD (u16 for the words), unit 1.
    fn default() -> Self {
        let mut map = Self::empty();
        for info in SIGNALS {
            let spec = if info.word {
                SignalSpec::holding_u16(info.default_address)
            } else {
                SignalSpec::holding_f32(info.default_address)
            };
            *map.spec_mut(info.signal) = Some(spec);
        }
        map
    }
}

/// The keys a `[plc.map]` table may hold, for "unknown key" messages.
const MAP_KEYS: [&str; SIGNAL_COUNT + 2] = {
    let mut keys = ["unit_id"; SIGNAL_COUNT + 2];
    keys[1] = "max_gap";
    let mut i = 0;
    while i < SIGNAL_COUNT {
        keys[i + 2] = SIGNALS[i].name;
        i += 1;
    }
    keys
};

impl Serialize for RegisterMap {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let present = self.specs.iter().filter(|s| s.is_some()).count();
        let mut m = serializer.serialize_map(Some(2 + present))?;
        m.serialize_entry("unit_id", &self.unit_id)?;
        m.serialize_entry("max_gap", &self.max_gap)?;
        for signal in Signal::ALL {
            if let Some(spec) = self.spec(signal) {
                m.serialize_entry(signal.name(), spec)?;
            }
        }
        m.end()
    }
}

impl<'de> Deserialize<'de> for RegisterMap {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = RegisterMap;

            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a register map: unit_id, max_gap and one table per signal")
            }

            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut access: A,
            ) -> Result<RegisterMap, A::Error> {
                use serde::de::Error;
                let mut map = RegisterMap::empty();
                let (mut unit_id, mut max_gap) = (None, None);
                while let Some(key) = access.next_key::<String>()? {
                    match key.as_str() {
                        "unit_id" if unit_id.is_none() => unit_id = Some(access.next_value()?),
                        "max_gap" if max_gap.is_none() => max_gap = Some(access.next_value()?),
                        "unit_id" => return Err(A::Error::duplicate_field("unit_id")),
                        "max_gap" => return Err(A::Error::duplicate_field("max_gap")),
                        name => match Signal::from_name(name) {
                            Some(signal) if map.spec(signal).is_none() => {
                                *map.spec_mut(signal) = Some(access.next_value()?);
                            }
                            Some(signal) => return Err(A::Error::duplicate_field(signal.name())),
                            None => return Err(A::Error::unknown_field(name, &MAP_KEYS)),
                        },
                    }
                }
                map.unit_id = unit_id.unwrap_or(1);
                map.max_gap = max_gap.unwrap_or(0);
                Ok(map)
            }
        }
        deserializer.deserialize_map(Visitor)
    }
}

/// A signal after validation: every default applied, address narrowed to `u16`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placed {
    pub signal: Signal,
    pub unit_id: u8,
    pub kind: RegisterKind,
    pub address: u16,
    pub value_type: ValueType,
    pub word_order: WordOrder,
    pub scale: f64,
    pub offset: f64,
    pub sentinel: Option<i64>,
}

impl Placed {
    /// Registers or bits occupied.
    pub fn width(&self) -> u16 {
        self.value_type.width()
    }

    /// Last address occupied (inclusive), as `u32` so it can be compared without overflow.
    pub fn last(&self) -> u32 {
        u32::from(self.address) + u32::from(self.width()) - 1
    }
}

impl RegisterMap {
    /// A map that places no signal (unit 1, max_gap 0): the start for building one in code.
    pub fn empty() -> Self {
        Self {
            unit_id: 1,
            max_gap: 0,
            specs: Default::default(),
        }
    }

    /// The entry for a signal, if the map has one.
    pub fn spec(&self, signal: Signal) -> Option<&SignalSpec> {
        self.specs.get(signal as usize).and_then(Option::as_ref)
    }

    /// Mutable entry for a signal (to build maps in code and tests).
    pub fn spec_mut(&mut self, signal: Signal) -> &mut Option<SignalSpec> {
        // The array has one entry per signal (SIGNAL_COUNT = Signal::ALL.len()).
        &mut self.specs[signal as usize]
    }

    /// The map with `signal` placed by `spec` (or left out with `None`).
    #[must_use]
    pub fn with(mut self, signal: Signal, spec: Option<SignalSpec>) -> Self {
        *self.spec_mut(signal) = spec;
        self
    }

    /// Check the map; the first problem found is returned, naming its key.
    pub fn validate(&self) -> Result<(), MapError> {
        self.placed().map(|_| ())
    }

    /// Validate and return every present signal with defaults applied, in
    /// [`Signal::ALL`] order.
    pub fn placed(&self) -> Result<Vec<Placed>, MapError> {
        if self.max_gap > u32::from(MAX_READ_REGISTERS) {
            return Err(MapError::BadMaxGap {
                max_gap: self.max_gap,
                limit: MAX_READ_REGISTERS,
            });
        }
        let mut placed: Vec<Placed> = Vec::with_capacity(Signal::ALL.len());
        for signal in Signal::ALL {
            let Some(spec) = self.spec(signal) else {
                if signal.is_required() {
                    return Err(MapError::MissingSignal { signal });
                }
                continue;
            };
            let p = place(signal, spec, self.unit_id)?;
            for q in &placed {
                if q.unit_id != p.unit_id || q.kind != p.kind {
                    continue;
                }
                let disjoint = p.last() < u32::from(q.address) || q.last() < u32::from(p.address);
                if disjoint {
                    continue;
                }
                let (address, other, kind, unit_id) =
                    (u32::from(p.address), q.signal, q.kind, q.unit_id);
                let (other_start, other_end) = (u32::from(q.address), q.last());
                let output_on_input = signal.direction() == Direction::Output
                    && q.signal.direction() == Direction::Input;
                return Err(if output_on_input {
                    MapError::OutputOverlapsInput {
                        signal,
                        address,
                        other,
                        kind,
                        other_start,
                        other_end,
                        unit_id,
                    }
                } else {
                    MapError::Overlap {
                        signal,
                        address,
                        other,
                        kind,
                        other_start,
                        other_end,
                        unit_id,
                    }
                });
            }
            placed.push(p);
        }
        if self.spec(Signal::OperatorSpeedReference).is_none()
            && self.spec(Signal::OperatorAcceleration).is_none()
        {
            return Err(MapError::NoOperatorSignal);
        }
        Ok(placed)
    }
}

/// Check one signal's entry and apply its defaults.
fn place(signal: Signal, spec: &SignalSpec, map_unit: u8) -> Result<Placed, MapError> {
    let value_type = spec.effective_type(signal);
    let kind = spec.kind;
    if signal.direction() == Direction::Output && !kind.is_writable() {
        return Err(MapError::NotWritable { signal, kind });
    }
    let mismatch = |hint| MapError::TypeMismatch {
        signal,
        kind,
        value_type,
        hint,
    };
    if kind.is_bit() {
        if value_type != ValueType::Bool {
            return Err(mismatch(
                "coils and discrete inputs hold one bit; use type = \"bool\" (or leave `type` out)",
            ));
        }
        if !signal.is_word() {
            return Err(mismatch(
                "a measurement or command needs registers; only plc_heartbeat, control_word, daemon_heartbeat and status_word may live in a single bit",
            ));
        }
    } else if value_type == ValueType::Bool {
        return Err(mismatch(
            "\"bool\" is for coils and discrete inputs; registers take u16, i16, u32, i32 or f32",
        ));
    } else if signal.is_word() && value_type != ValueType::U16 {
        return Err(mismatch(
            "heartbeats and control/status words are 16-bit fields; use type = \"u16\"",
        ));
    }
    if spec.address > u32::from(u16::MAX) {
        return Err(MapError::AddressOutOfRange {
            signal,
            address: spec.address,
        });
    }
    if spec.address + u32::from(value_type.width()) - 1 > u32::from(u16::MAX) {
        return Err(MapError::Straddles {
            signal,
            address: spec.address,
            value_type,
        });
    }
    if !spec.scale.is_finite() || spec.scale == 0.0 {
        return Err(MapError::BadScale {
            signal,
            scale: spec.scale,
        });
    }
    if !spec.offset.is_finite() {
        return Err(MapError::BadOffset {
            signal,
            offset: spec.offset,
        });
    }
    if signal.is_word() && (spec.scale != 1.0 || spec.offset != 0.0) {
        return Err(MapError::WordScaled {
            signal,
            scale: spec.scale,
            offset: spec.offset,
        });
    }
    if let Some(sentinel) = spec.sentinel {
        check_sentinel(signal, value_type, sentinel)?;
    }
    let address = u16::try_from(spec.address).map_err(|_| MapError::AddressOutOfRange {
        signal,
        address: spec.address,
    })?;
    Ok(Placed {
        signal,
        unit_id: spec.unit_id.unwrap_or(map_unit),
        kind,
        address,
        value_type,
        word_order: spec.word_order,
        scale: spec.scale,
        offset: spec.offset,
        sentinel: spec.sentinel,
    })
}

fn check_sentinel(signal: Signal, value_type: ValueType, sentinel: i64) -> Result<(), MapError> {
    let bad = |hint| MapError::BadSentinel {
        signal,
        sentinel,
        value_type,
        hint,
    };
    if signal.direction() == Direction::Output || signal.is_word() {
        return Err(bad(
            " here: sentinels mark an absent sensor and apply to PLC -> daemon measurements only",
        ));
    }
    let ok = match value_type {
        ValueType::U16 => (0..=i64::from(u16::MAX)).contains(&sentinel),
        ValueType::I16 => (i64::from(i16::MIN)..=i64::from(u16::MAX)).contains(&sentinel),
        ValueType::U32 | ValueType::F32 => (0..=i64::from(u32::MAX)).contains(&sentinel),
        ValueType::I32 => (i64::from(i32::MIN)..=i64::from(u32::MAX)).contains(&sentinel),
        ValueType::Bool => false,
    };
    if ok {
        Ok(())
    } else {
        Err(bad(match value_type {
            ValueType::F32 => {
                " (for f32 give the 32-bit pattern, e.g. 0x7FC00000; NaN always reads as no value)"
            }
            ValueType::I16 => " (give the value, e.g. -32768, or its bit pattern, e.g. 0x8000)",
            ValueType::I32 => " (give the value or its 32-bit pattern)",
            _ => "",
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_map_is_the_architecture_table() {
        let map = RegisterMap::default();
        let placed = map.placed().unwrap();
        let addrs: Vec<(Signal, u16, ValueType)> = placed
            .iter()
            .map(|p| (p.signal, p.address, p.value_type))
            .collect();
        use Signal::*;
        use ValueType::*;
        assert_eq!(
            addrs,
            vec![
                (TrolleyPosition, 0, F32),
                (TrolleyVelocity, 2, F32),
                (CableLength, 4, F32),
                (Mass, 6, F32),
                (SwayAngle, 8, F32),
                (OperatorAcceleration, 10, F32),
                (PlcHeartbeat, 12, U16),
                (ControlWord, 13, U16),
                (TargetPosition, 14, F32),
                (HoistTarget, 16, F32),
                (HoistSpeed, 18, F32),
                (OperatorSpeedReference, 20, F32),
                (AccelerationCommand, 100, F32),
                (FrequencyHz, 102, F32),
                (SwayAngleOut, 104, F32),
                (DaemonHeartbeat, 106, U16),
                (StatusWord, 107, U16),
                (HoistSpeedCommand, 108, F32),
            ]
        );
        assert!(placed.iter().all(|p| p.unit_id == 1
            && p.kind == RegisterKind::Holding
            && p.word_order == WordOrder::Abcd));
    }

    #[test]
    fn toml_sections_parse_with_defaults_and_reject_unknown_keys() {
        let text = r#"
            unit_id = 3
            [trolley_position]
            address = 200
            type = "i32"
            word_order = "cdab"
            scale = 0.001
            [trolley_velocity]
            kind = "input"
            address = 10
            type = "i16"
            scale = 0.01
            [cable_length]
            address = 4
            [mass]
            address = 6
            type = "u16"
            scale = 10
            [operator_acceleration]
            address = 8
            [plc_heartbeat]
            address = 12
            [control_word]
            kind = "discrete_input"
            address = 0
            unit_id = 4
            [acceleration_command]
            address = 100
            [daemon_heartbeat]
            kind = "coil"
            address = 5
            [status_word]
            address = 107
        "#;
        let map: RegisterMap = toml::from_str(text).unwrap();
        let placed = map.placed().unwrap();
        let find = |s| *placed.iter().find(|p| p.signal == s).unwrap();
        let tp = find(Signal::TrolleyPosition);
        assert_eq!(
            (
                tp.unit_id,
                tp.address,
                tp.value_type,
                tp.word_order,
                tp.scale
            ),
            (3, 200, ValueType::I32, WordOrder::Cdab, 0.001)
        );
        assert_eq!(find(Signal::Mass).scale, 10.0);
        assert_eq!(find(Signal::CableLength).value_type, ValueType::F32);
        assert_eq!(find(Signal::PlcHeartbeat).value_type, ValueType::U16);
        let cw = find(Signal::ControlWord);
        assert_eq!((cw.value_type, cw.unit_id), (ValueType::Bool, 4));
        assert_eq!(find(Signal::DaemonHeartbeat).value_type, ValueType::Bool);
        assert!(placed.iter().all(|p| p.signal != Signal::SwayAngle));

        let err = toml::from_str::<RegisterMap>("[mass]\naddress = 6\nscal = 2\n").unwrap_err();
        assert!(err.to_string().contains("scal"), "{err}");
        let err = toml::from_str::<RegisterMap>("[masss]\naddress = 6\n").unwrap_err();
        assert!(err.to_string().contains("masss"), "{err}");
        assert!(
            err.to_string().contains("hoist_speed"),
            "the expected keys: {err}"
        );
        let err = toml::from_str::<RegisterMap>("unit_id = 300\n").unwrap_err();
        assert!(err.to_string().contains("300"), "{err}");
    }

    /// The way the daemon loads it: the `config` crate, a `[plc.map.*]` TOML file and an
    /// environment-style override on top.
    #[test]
    fn loads_through_the_config_crate() {
        let text = r#"
            [plc.map]
            unit_id = 2
            [plc.map.trolley_position]
            kind = "holding"
            address = 0
            type = "f32"
            word_order = "CDAB"
            [plc.map.sway_angle]
            address = 8
            type = "i16"
            scale = 0.001
            sentinel = 0x8000
        "#;
        let settings = config::Config::builder()
            .add_source(config::File::from_str(text, config::FileFormat::Toml))
            .set_override("plc.map.mass.address", 6)
            .unwrap()
            .build()
            .unwrap();
        let map: RegisterMap = settings.get("plc.map").unwrap();
        assert_eq!(map.unit_id, 2);
        let tp = map.spec(Signal::TrolleyPosition).cloned().unwrap();
        assert_eq!(tp.word_order, WordOrder::Cdab);
        let sway = map.spec(Signal::SwayAngle).cloned().unwrap();
        assert_eq!((sway.sentinel, sway.scale), (Some(0x8000), 0.001));
        assert_eq!(map.spec(Signal::Mass).map(|m| m.address), Some(6));
        // Not a complete map: validation names the first missing key.
        assert_eq!(
            map.validate().unwrap_err().to_string().split(':').next(),
            Some("plc.map.trolley_velocity")
        );
    }

    #[test]
    fn default_map_survives_a_toml_round_trip() {
        let map = RegisterMap::default();
        let text = toml::to_string(&map).unwrap();
        let back: RegisterMap = toml::from_str(&text).unwrap();
        assert_eq!(back, map);
    }

    fn with(signal: Signal, f: impl FnOnce(&mut SignalSpec)) -> RegisterMap {
        let mut map = RegisterMap::default();
        if let Some(spec) = map.spec_mut(signal).as_mut() {
            f(spec);
        }
        map
    }

    fn msg(map: &RegisterMap) -> String {
        map.validate().unwrap_err().to_string()
    }

    #[test]
    fn missing_required_signal_names_the_key() {
        let map = RegisterMap::default().with(Signal::Mass, None);
        assert_eq!(
            map.validate(),
            Err(MapError::MissingSignal {
                signal: Signal::Mass
            })
        );
        assert!(msg(&map).starts_with("plc.map.mass: required signal is missing"));
        // Optional ones may go, but one of the two operator signals must stay.
        let mut map = RegisterMap::default();
        for s in Signal::ALL.into_iter().filter(|s| !s.is_required()) {
            *map.spec_mut(s) = None;
        }
        assert_eq!(map.validate(), Err(MapError::NoOperatorSignal));
        assert!(msg(&map).starts_with("plc.map.operator_speed_reference: "));
        for keep in [Signal::OperatorSpeedReference, Signal::OperatorAcceleration] {
            let m = map
                .clone()
                .with(keep, RegisterMap::default().spec(keep).cloned());
            assert_eq!(m.validate(), Ok(()), "{keep}");
        }
    }

    #[test]
    fn overlaps_are_reported_with_both_keys() {
        let map = with(Signal::TrolleyVelocity, |s| s.address = 1);
        let m = msg(&map);
        assert!(
            m.starts_with("plc.map.trolley_velocity.address = 1 overlaps plc.map.trolley_position"),
            "{m}"
        );
        // A u16 squeezed into the second word of an f32.
        let map = with(Signal::ControlWord, |s| s.address = 11);
        assert!(matches!(
            map.validate(),
            Err(MapError::Overlap {
                signal: Signal::ControlWord,
                other: Signal::OperatorAcceleration,
                ..
            })
        ));
        // Same address but different kind or unit: no overlap.
        assert_eq!(
            with(Signal::TrolleyVelocity, |s| {
                s.address = 0;
                s.kind = RegisterKind::Input
            })
            .validate(),
            Ok(())
        );
        assert_eq!(
            with(Signal::TrolleyVelocity, |s| {
                s.address = 0;
                s.unit_id = Some(2)
            })
            .validate(),
            Ok(())
        );
    }

    #[test]
    fn outputs_overlapping_inputs_get_their_own_error() {
        let map = with(Signal::StatusWord, |s| s.address = 13);
        let m = msg(&map);
        assert!(matches!(
            map.validate(),
            Err(MapError::OutputOverlapsInput {
                signal: Signal::StatusWord,
                other: Signal::ControlWord,
                ..
            })
        ));
        assert!(m.contains("plc.map.status_word.address = 13"), "{m}");
    }

    #[test]
    fn address_range_and_straddling() {
        let map = with(Signal::Mass, |s| s.address = 65536);
        assert!(msg(&map).starts_with("plc.map.mass.address = 65536 is out of range"));
        let map = with(Signal::Mass, |s| s.address = 65535);
        assert!(matches!(
            map.validate(),
            Err(MapError::Straddles {
                signal: Signal::Mass,
                ..
            })
        ));
        // A u16 at 65535 is fine.
        let map = with(Signal::Mass, |s| {
            s.address = 65535;
            s.value_type = Some(ValueType::U16)
        });
        assert_eq!(map.validate(), Ok(()));
        let map = with(Signal::Mass, |s| s.address = 65534);
        assert_eq!(map.validate(), Ok(()));
    }

    #[test]
    fn scale_must_be_finite_and_non_zero() {
        for bad in [0.0, f64::NAN, f64::INFINITY] {
            let map = with(Signal::CableLength, |s| s.scale = bad);
            assert!(msg(&map).starts_with("plc.map.cable_length.scale"));
        }
        let map = with(Signal::CableLength, |s| s.offset = f64::NAN);
        assert!(msg(&map).starts_with("plc.map.cable_length.offset"));
        let map = with(Signal::PlcHeartbeat, |s| s.scale = 2.0);
        assert!(matches!(map.validate(), Err(MapError::WordScaled { .. })));
    }

    #[test]
    fn outputs_must_be_writable_kinds() {
        for kind in [RegisterKind::Input, RegisterKind::DiscreteInput] {
            let map = with(Signal::StatusWord, |s| {
                s.kind = kind;
                s.value_type = None
            });
            let m = msg(&map);
            assert!(m.starts_with("plc.map.status_word.kind"), "{m}");
        }
        let map = with(Signal::StatusWord, |s| {
            s.kind = RegisterKind::Coil;
            s.value_type = None
        });
        assert_eq!(map.validate(), Ok(()));
    }

    #[test]
    fn types_must_fit_kinds() {
        let map = with(Signal::Mass, |s| s.kind = RegisterKind::Coil);
        assert!(msg(&map).starts_with("plc.map.mass.type"));
        let map = with(Signal::Mass, |s| {
            s.kind = RegisterKind::Coil;
            s.value_type = Some(ValueType::Bool)
        });
        assert!(msg(&map).contains("only plc_heartbeat"));
        let map = with(Signal::Mass, |s| s.value_type = Some(ValueType::Bool));
        assert!(msg(&map).starts_with("plc.map.mass.type = \"bool\""));
        let map = with(Signal::ControlWord, |s| s.value_type = Some(ValueType::F32));
        assert!(msg(&map).contains("use type = \"u16\""));
    }

    #[test]
    fn sentinels_must_be_possible_raw_values() {
        let map = with(Signal::SwayAngle, |s| {
            s.value_type = Some(ValueType::I16);
            s.sentinel = Some(0x8000)
        });
        assert_eq!(map.validate(), Ok(()));
        let map = with(Signal::SwayAngle, |s| {
            s.value_type = Some(ValueType::I16);
            s.sentinel = Some(-32768)
        });
        assert_eq!(map.validate(), Ok(()));
        let map = with(Signal::SwayAngle, |s| {
            s.value_type = Some(ValueType::I16);
            s.sentinel = Some(70000)
        });
        assert!(msg(&map).starts_with("plc.map.sway_angle.sentinel = 70000"));
        let map = with(Signal::StatusWord, |s| s.sentinel = Some(0));
        assert!(msg(&map).contains("PLC -> daemon measurements only"));
    }

    #[test]
    fn max_gap_is_bounded() {
        let map = RegisterMap {
            max_gap: 200,
            ..RegisterMap::default()
        };
        assert!(msg(&map).starts_with("plc.map.max_gap = 200"));
    }
}
