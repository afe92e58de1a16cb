//! Value coding: a signal's raw register contents <-> its engineering value. Raw types in
//! the four word orders (libmodbus's names), `engineering = raw * scale + offset` with
//! range checks on the way out, and the sensor-absent sentinel. Pure functions of a value;
//! the plans ([`super::io_plan`]) apply them to whole maps.

use super::error::EncodeError;
use super::modbus::{ValueType, WordOrder};
use super::signal::Signal;

/// A raw value as stored in the PLC, before scaling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Raw {
    U16(u16),
    I16(i16),
    U32(u32),
    I32(i32),
    F32(f32),
    Bool(bool),
}

impl Raw {
    /// The value as a number (bool: 0 or 1).
    pub fn to_f64(self) -> f64 {
        match self {
            Raw::U16(v) => f64::from(v),
            Raw::I16(v) => f64::from(v),
            Raw::U32(v) => f64::from(v),
            Raw::I32(v) => f64::from(v),
            Raw::F32(v) => f64::from(v),
            Raw::Bool(v) => f64::from(u8::from(v)),
        }
    }

    /// Whether this raw value is the configured sentinel: equal to the integer value, or to
    /// the register bit pattern (so 0x8000 matches an i16 -32768 and 0x7FC00000 an f32).
    pub fn matches_sentinel(self, sentinel: i64) -> bool {
        let (int, bits): (Option<i64>, i64) = match self {
            Raw::U16(v) => (Some(i64::from(v)), i64::from(v)),
            Raw::I16(v) => (Some(i64::from(v)), i64::from(v as u16)),
            Raw::U32(v) => (Some(i64::from(v)), i64::from(v)),
            Raw::I32(v) => (Some(i64::from(v)), i64::from(v as u32)),
            Raw::F32(v) => (None, i64::from(v.to_bits())),
            Raw::Bool(_) => return false,
        };
        int == Some(sentinel) || bits == sentinel
    }
}

/// A 16-bit value as it travels in one register for this order (`badc`/`dcba` swap bytes).
pub fn u16_to_wire(value: u16, order: WordOrder) -> u16 {
    if order.bytes_swapped() {
        value.swap_bytes()
    } else {
        value
    }
}

/// Inverse of [`u16_to_wire`].
pub fn u16_from_wire(word: u16, order: WordOrder) -> u16 {
    u16_to_wire(word, order)
}

/// A 32-bit pattern as the two registers that carry it, first register first.
///
/// `0x47F12000` (123456.0f32): abcd `[47F1, 2000]`, cdab `[2000, 47F1]`,
/// badc `[F147, 0020]`, dcba `[0020, F147]` (libmodbus `modbus_set_float_*`).
pub fn u32_to_wire(value: u32, order: WordOrder) -> [u16; 2] {
    let hi = u16_to_wire((value >> 16) as u16, order);
    let lo = u16_to_wire(value as u16, order);
    if order.words_swapped() {
        [lo, hi]
    } else {
        [hi, lo]
    }
}

/// Inverse of [`u32_to_wire`].
pub fn u32_from_wire(words: [u16; 2], order: WordOrder) -> u32 {
    let (hi, lo) = if order.words_swapped() {
        (words[1], words[0])
    } else {
        (words[0], words[1])
    };
    (u32::from(u16_from_wire(hi, order)) << 16) | u32::from(u16_from_wire(lo, order))
}

/// Decode a register-kind raw value from the registers starting at its address.
/// `None` if `words` is too short or the type is `Bool`.
pub fn decode_raw(value_type: ValueType, order: WordOrder, words: &[u16]) -> Option<Raw> {
    let w16 = || words.first().map(|&w| u16_from_wire(w, order));
    let w32 = || match words {
        [a, b, ..] => Some(u32_from_wire([*a, *b], order)),
        _ => None,
    };
    Some(match value_type {
        ValueType::U16 => Raw::U16(w16()?),
        ValueType::I16 => Raw::I16(w16()? as i16),
        ValueType::U32 => Raw::U32(w32()?),
        ValueType::I32 => Raw::I32(w32()? as i32),
        ValueType::F32 => Raw::F32(f32::from_bits(w32()?)),
        ValueType::Bool => return None,
    })
}

/// Encode a register-kind raw value; returns the registers and how many of them are used
/// (1 or 2). `Bool` yields 0 registers.
pub fn encode_raw(raw: Raw, order: WordOrder) -> ([u16; 2], usize) {
    match raw {
        Raw::U16(v) => ([u16_to_wire(v, order), 0], 1),
        Raw::I16(v) => ([u16_to_wire(v as u16, order), 0], 1),
        Raw::U32(v) => (u32_to_wire(v, order), 2),
        Raw::I32(v) => (u32_to_wire(v as u32, order), 2),
        Raw::F32(v) => (u32_to_wire(v.to_bits(), order), 2),
        Raw::Bool(_) => ([0, 0], 0),
    }
}

/// engineering -> raw for a scaled signal: `raw = (value - offset) / scale`, rounded to the
/// nearest integer for integer types, and range-checked.
pub fn engineering_to_raw(
    signal: Signal,
    value_type: ValueType,
    scale: f64,
    offset: f64,
    value: f64,
) -> Result<Raw, EncodeError> {
    if !value.is_finite() {
        return Err(EncodeError::NonFinite { signal, value });
    }
    let raw = (value - offset) / scale;
    let out_of_range = || EncodeError::OutOfRange {
        signal,
        value,
        raw,
        value_type,
    };
    let int = |min: f64, max: f64| {
        let r = raw.round();
        if r.is_finite() && r >= min && r <= max {
            Ok(r)
        } else {
            Err(out_of_range())
        }
    };
    Ok(match value_type {
        ValueType::U16 => Raw::U16(int(0.0, f64::from(u16::MAX))? as u16),
        ValueType::I16 => Raw::I16(int(f64::from(i16::MIN), f64::from(i16::MAX))? as i16),
        ValueType::U32 => Raw::U32(int(0.0, f64::from(u32::MAX))? as u32),
        ValueType::I32 => Raw::I32(int(f64::from(i32::MIN), f64::from(i32::MAX))? as i32),
        ValueType::F32 => {
            let f = raw as f32;
            if !f.is_finite() {
                return Err(out_of_range());
            }
            Raw::F32(f)
        }
        ValueType::Bool => Raw::Bool(int(0.0, 1.0)? != 0.0),
    })
}

/// raw -> engineering: `raw * scale + offset`, or NaN when the raw value is the configured
/// sentinel ("sensor absent" reads like a NaN float: no value).
pub fn raw_to_engineering(raw: Raw, scale: f64, offset: f64, sentinel: Option<i64>) -> f64 {
    match sentinel {
        Some(s) if raw.matches_sentinel(s) => f64::NAN,
        _ => raw.to_f64() * scale + offset,
    }
}

/// A word signal's value: u16 from a register, 0/1 from a bit.
pub fn word_value(raw: Raw) -> u16 {
    match raw {
        Raw::U16(v) => v,
        Raw::I16(v) => v as u16,
        Raw::U32(v) => v as u16,
        Raw::I32(v) => v as u16,
        Raw::F32(v) => v as u16,
        Raw::Bool(b) => u16::from(b),
    }
}

/// Raw value of a word signal (u16 counter / bit field) for its register type: one bit
/// carries bit 0.
pub fn word_raw(value_type: ValueType, value: u16) -> Raw {
    match value_type {
        ValueType::Bool => Raw::Bool(value & 1 != 0),
        _ => Raw::U16(value),
    }
}

/// The raw value that says "no value": the sentinel's bit pattern, else NaN for f32. An
/// integer register without a sentinel cannot say it and is refused.
pub fn absent_raw(
    signal: Signal,
    value_type: ValueType,
    sentinel: Option<i64>,
) -> Result<Raw, EncodeError> {
    if let Some(s) = sentinel {
        // Map validation guarantees the sentinel fits the type's value or bit pattern.
        let bits16 = s as u16;
        let bits32 = s as u32;
        return Ok(match value_type {
            ValueType::U16 => Raw::U16(bits16),
            ValueType::I16 => Raw::I16(bits16 as i16),
            ValueType::U32 => Raw::U32(bits32),
            ValueType::I32 => Raw::I32(bits32 as i32),
            ValueType::F32 => Raw::F32(f32::from_bits(bits32)),
            ValueType::Bool => Raw::Bool(false),
        });
    }
    match value_type {
        ValueType::F32 => Ok(Raw::F32(f32::NAN)),
        value_type => Err(EncodeError::OutOfRange {
            signal,
            value: f64::NAN,
            raw: f64::NAN,
            value_type,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn f32_fixed_vectors_in_all_four_orders() {
        let f = 123_456.0f32;
        assert_eq!(f.to_bits(), 0x47F1_2000);
        let cases = [
            (WordOrder::Abcd, [0x47F1, 0x2000]),
            (WordOrder::Cdab, [0x2000, 0x47F1]),
            (WordOrder::Badc, [0xF147, 0x0020]),
            (WordOrder::Dcba, [0x0020, 0xF147]),
        ];
        for (order, words) in cases {
            assert_eq!(encode_raw(Raw::F32(f), order), (words, 2), "{order}");
            assert_eq!(
                decode_raw(ValueType::F32, order, &words),
                Some(Raw::F32(f)),
                "{order}"
            );
        }
        // 16-bit: only the byte swap matters.
        assert_eq!(encode_raw(Raw::U16(0x1234), WordOrder::Cdab).0[0], 0x1234);
        assert_eq!(encode_raw(Raw::U16(0x1234), WordOrder::Dcba).0[0], 0x3412);
        assert_eq!(
            decode_raw(ValueType::I16, WordOrder::Badc, &[0x00FF]),
            Some(Raw::I16(-256))
        );
        // i32 -2 = 0xFFFFFFFE in cdab: low word first.
        assert_eq!(
            encode_raw(Raw::I32(-2), WordOrder::Cdab).0,
            [0xFFFE, 0xFFFF]
        );
        assert_eq!(decode_raw(ValueType::U32, WordOrder::Abcd, &[1]), None);
    }

    fn order() -> impl Strategy<Value = WordOrder> {
        prop::sample::select(WordOrder::ALL.to_vec())
    }

    proptest! {
        #[test]
        fn u16_round_trips(v in any::<u16>(), o in order()) {
            let (w, n) = encode_raw(Raw::U16(v), o);
            prop_assert_eq!(decode_raw(ValueType::U16, o, &w[..n]), Some(Raw::U16(v)));
        }
        #[test]
        fn i16_round_trips(v in any::<i16>(), o in order()) {
            let (w, n) = encode_raw(Raw::I16(v), o);
            prop_assert_eq!(decode_raw(ValueType::I16, o, &w[..n]), Some(Raw::I16(v)));
        }
        #[test]
        fn u32_round_trips(v in any::<u32>(), o in order()) {
            let (w, n) = encode_raw(Raw::U32(v), o);
            prop_assert_eq!(n, 2);
            prop_assert_eq!(decode_raw(ValueType::U32, o, &w), Some(Raw::U32(v)));
        }
        #[test]
        fn i32_round_trips(v in any::<i32>(), o in order()) {
            let (w, _) = encode_raw(Raw::I32(v), o);
            prop_assert_eq!(decode_raw(ValueType::I32, o, &w), Some(Raw::I32(v)));
        }
        #[test]
        fn f32_round_trips_bit_exact(bits in any::<u32>(), o in order()) {
            let (w, _) = encode_raw(Raw::F32(f32::from_bits(bits)), o);
            match decode_raw(ValueType::F32, o, &w) {
                Some(Raw::F32(f)) => prop_assert_eq!(f.to_bits(), bits),
                other => prop_assert!(false, "{:?}", other),
            }
        }
        /// The four orders are the four permutations libmodbus defines, relative to abcd.
        #[test]
        fn orders_are_byte_permutations(bits in any::<u32>()) {
            let [a, b, c, d] = bits.to_be_bytes();
            let regs = |o| u32_to_wire(bits, o);
            let pair = |x: u8, y: u8| u16::from_be_bytes([x, y]);
            prop_assert_eq!(regs(WordOrder::Abcd), [pair(a, b), pair(c, d)]);
            prop_assert_eq!(regs(WordOrder::Cdab), [pair(c, d), pair(a, b)]);
            prop_assert_eq!(regs(WordOrder::Badc), [pair(b, a), pair(d, c)]);
            prop_assert_eq!(regs(WordOrder::Dcba), [pair(d, c), pair(b, a)]);
        }
        /// Scaled integers: engineering -> raw -> engineering is within half a step.
        #[test]
        fn scaled_integers_round_trip_within_half_a_step(
            ty in prop::sample::select(vec![ValueType::U16, ValueType::I16, ValueType::U32, ValueType::I32]),
            scale in prop::sample::select(vec![0.001, 0.01, 0.1, 10.0, -0.5]),
            offset in -100.0f64..100.0,
            frac in 0.0f64..1.0,
            o in order(),
        ) {
            let (lo, hi) = match ty {
                ValueType::U16 => (0.0, 65535.0),
                ValueType::I16 => (-32768.0, 32767.0),
                ValueType::U32 => (0.0, 4_294_967_295.0),
                _ => (-2_147_483_648.0, 2_147_483_647.0),
            };
            let raw_target = lo + frac * (hi - lo);
            let value = raw_target * scale + offset;
            let raw = engineering_to_raw(Signal::Mass, ty, scale, offset, value).unwrap();
            let (w, n) = encode_raw(raw, o);
            let back = decode_raw(ty, o, &w[..n]).unwrap().to_f64() * scale + offset;
            prop_assert!((back - value).abs() <= 0.5 * scale.abs() * (1.0 + 1e-9) + 1e-9 * value.abs(),
                "{} -> {} ({:?})", value, back, raw);
        }
    }

    #[test]
    fn sentinels_read_as_nan_and_are_written_back() {
        let raw = Raw::I16(-32768);
        assert!(raw_to_engineering(raw, 0.001, 0.0, Some(0x8000)).is_nan());
        assert_eq!(
            raw_to_engineering(Raw::I16(-52), 0.5, 1.0, Some(0x8000)),
            -25.0
        );
        assert_eq!(
            absent_raw(Signal::SwayAngle, ValueType::I16, Some(0x8000)),
            Ok(Raw::I16(-32768))
        );
        assert!(matches!(
            absent_raw(Signal::SwayAngle, ValueType::F32, None),
            Ok(Raw::F32(f)) if f.is_nan()
        ));
        assert!(absent_raw(Signal::SwayAngle, ValueType::I16, None).is_err());
        assert_eq!(word_raw(ValueType::Bool, 3), Raw::Bool(true));
        assert_eq!(word_value(Raw::Bool(true)), 1);
    }

    #[test]
    fn encode_rejects_values_that_do_not_fit() {
        let e = engineering_to_raw(Signal::Mass, ValueType::U16, 10.0, 0.0, 700_000.0);
        assert!(matches!(e, Err(EncodeError::OutOfRange { raw, .. }) if raw == 70_000.0));
        assert!(engineering_to_raw(Signal::Mass, ValueType::U16, 10.0, 0.0, 655_350.0).is_ok());
        assert!(engineering_to_raw(Signal::Mass, ValueType::U16, 1.0, 0.0, -1.0).is_err());
        assert!(engineering_to_raw(Signal::Mass, ValueType::I16, 0.001, 0.0, 32.768).is_err());
        assert_eq!(
            engineering_to_raw(Signal::Mass, ValueType::I16, 0.001, 0.0, -32.768),
            Ok(Raw::I16(-32768))
        );
        assert!(matches!(
            engineering_to_raw(Signal::Mass, ValueType::F32, 1.0, 0.0, f64::NAN),
            Err(EncodeError::NonFinite { .. })
        ));
        assert!(matches!(
            engineering_to_raw(Signal::Mass, ValueType::F32, 1.0, 0.0, 1e300),
            Err(EncodeError::OutOfRange { .. })
        ));
    }
}
