//! The obstacle profile block of path mode: `path.bins` consecutive values, one "deepest
//! rope length allowed" [m] per bin, placed by `[plc.profile]`.
//!
//! It is not a signal of the table: it is many values, and it is not read every cycle.
//! The daemon reads it every `path.profile_period_ms` while the PLC requests path mode
//! (control word bit 3), so a PLC without a ship-profile system, or a cycle that never asks
//! for path mode, sees no extra traffic. A failed profile read never fails the cycle: the
//! profile just ages, and path mode refuses a profile older than `path.profile_ttl_ms`.
//!
//! Pure: the spans to read, the decoding of their replies, and (for the simulated PLC and
//! tests) the encoding into a register image.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::image::RegisterImage;
use super::map::{Placed, RegisterMap};
use super::modbus::{Block, RegisterKind, Span, ValueType, WordOrder, MAX_READ_REGISTERS};
use super::value::{decode_raw, encode_raw, raw_to_engineering, Raw};

fn default_address() -> u32 {
    120
}

fn one() -> f64 {
    1.0
}

fn f32_type() -> ValueType {
    ValueType::F32
}

/// `[plc.profile]`: where the profile block lives.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfileBlockSpec {
    /// `holding` or `input`; default `holding`.
    #[serde(default)]
    pub kind: RegisterKind,
    /// First register of bin 0; default 120.
    #[serde(default = "default_address")]
    pub address: u32,
    /// Raw type of every bin: u16, i16, u32, i32 or f32; default f32.
    #[serde(default = "f32_type", rename = "type")]
    pub value_type: ValueType,
    /// Word order of 32-bit types; default `abcd`.
    #[serde(default)]
    pub word_order: WordOrder,
    /// engineering [m] = raw * scale + offset; default 1.
    #[serde(default = "one")]
    pub scale: f64,
    /// Default 0.
    #[serde(default)]
    pub offset: f64,
    /// Unit id; default the map's `unit_id`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unit_id: Option<u8>,
}

impl Default for ProfileBlockSpec {
    fn default() -> Self {
        Self {
            kind: RegisterKind::Holding,
            address: default_address(),
            value_type: ValueType::F32,
            word_order: WordOrder::Abcd,
            scale: 1.0,
            offset: 0.0,
            unit_id: None,
        }
    }
}

/// A `[plc.profile]` that cannot be used; the message names the key.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("plc.profile.{key}: {message}")]
pub struct ProfileBlockError {
    pub key: &'static str,
    pub message: String,
}

fn bad(key: &'static str, message: impl Into<String>) -> ProfileBlockError {
    ProfileBlockError {
        key,
        message: message.into(),
    }
}

/// A validated profile block with its read spans.
#[derive(Debug, Clone, PartialEq)]
pub struct ProfileBlock {
    unit_id: u8,
    kind: RegisterKind,
    address: u16,
    value_type: ValueType,
    word_order: WordOrder,
    scale: f64,
    offset: f64,
    bins: usize,
    reads: Vec<Span>,
}

impl ProfileBlock {
    /// Checks `spec` for `bins` values next to `map`'s signals (it must overlap none of
    /// them on the same unit and table).
    pub fn new(
        spec: &ProfileBlockSpec,
        map: &RegisterMap,
        bins: usize,
    ) -> Result<Self, ProfileBlockError> {
        let kind = spec.kind;
        if kind.is_bit() {
            return Err(bad(
                "kind",
                format!(
                    "the profile needs registers (holding or input), got {}",
                    kind.name()
                ),
            ));
        }
        let value_type = spec.value_type;
        if value_type == ValueType::Bool {
            return Err(bad("type", "must be u16, i16, u32, i32 or f32, got bool"));
        }
        if !spec.scale.is_finite() || spec.scale == 0.0 {
            return Err(bad(
                "scale",
                format!("must be finite and non-zero, got {}", spec.scale),
            ));
        }
        if !spec.offset.is_finite() {
            return Err(bad(
                "offset",
                format!("must be finite, got {}", spec.offset),
            ));
        }
        if bins == 0 {
            return Err(bad("address", "path.bins is 0: there is no block to place"));
        }
        let width = u32::from(value_type.width());
        let end = u64::from(spec.address) + bins as u64 * u64::from(width);
        if end > 1 << 16 {
            return Err(bad(
                "address",
                format!(
                    "{} bins of {} from {} run past register 65535",
                    bins,
                    value_type.name(),
                    spec.address
                ),
            ));
        }
        let address = u16::try_from(spec.address).map_err(|_| {
            bad(
                "address",
                format!("must be 0..=65535, got {}", spec.address),
            )
        })?;
        let unit_id = spec.unit_id.unwrap_or(map.unit_id);
        let last = end as u32 - 1;
        let placed: Vec<Placed> = map
            .placed()
            .map_err(|e| bad("address", format!("the register map is invalid: {e}")))?;
        if let Some(p) = placed.iter().find(|p| {
            p.unit_id == unit_id
                && p.kind == kind
                && !(p.last() < u32::from(address) || last < u32::from(p.address))
        }) {
            return Err(bad(
                "address",
                format!(
                    "the profile's {} {} registers {}..={} overlap {} at {} (unit {})",
                    bins,
                    kind.name(),
                    address,
                    last,
                    p.signal,
                    p.address,
                    unit_id
                ),
            ));
        }
        // Whole values per request, at most MAX_READ_REGISTERS registers each.
        let per_read = usize::from(MAX_READ_REGISTERS) / width as usize;
        let mut reads = Vec::new();
        let mut first = 0usize;
        while first < bins {
            let n = per_read.min(bins - first);
            reads.push(Span {
                unit_id,
                kind,
                start: (u32::from(address) + (first as u32) * width) as u16,
                count: (n as u32 * width) as u16,
            });
            first += n;
        }
        Ok(Self {
            unit_id,
            kind,
            address,
            value_type,
            word_order: spec.word_order,
            scale: spec.scale,
            offset: spec.offset,
            bins,
            reads,
        })
    }

    /// Number of bins.
    pub fn bins(&self) -> usize {
        self.bins
    }

    /// The reads of one profile refresh, in order.
    pub fn reads(&self) -> &[Span] {
        &self.reads
    }

    /// The unit and table the block is on, and its register range (inclusive).
    pub fn range(&self) -> (u8, RegisterKind, u16, u32) {
        let width = u32::from(self.value_type.width());
        (
            self.unit_id,
            self.kind,
            self.address,
            u32::from(self.address) + self.bins as u32 * width - 1,
        )
    }

    /// The bins [m] from the replies to [`ProfileBlock::reads`] (in the same order). A
    /// reply of the wrong length is `None`; a NaN register stays NaN (a bin without data).
    pub fn decode(&self, replies: &[Block], out: &mut Vec<f64>) -> Option<()> {
        out.clear();
        let width = usize::from(self.value_type.width());
        for (span, reply) in self.reads.iter().zip(replies) {
            let Block::Words(words) = reply else {
                return None;
            };
            if words.len() != usize::from(span.count) {
                return None;
            }
            for chunk in words.chunks_exact(width) {
                let raw = decode_raw(self.value_type, self.word_order, chunk)?;
                out.push(raw_to_engineering(raw, self.scale, self.offset, None));
            }
        }
        (out.len() == self.bins && replies.len() == self.reads.len()).then_some(())
    }

    /// Writes `bins` [m] into `image` (the simulated PLC's side). A value the type cannot
    /// carry (NaN in an integer type, out of range) is written as the type's largest value
    /// and counted in the result (0: all written as given).
    pub fn encode_into(&self, image: &mut RegisterImage, bins: &[f64]) -> usize {
        let mut unfit = 0;
        let width = u32::from(self.value_type.width());
        let mut words = Vec::with_capacity(self.bins * width as usize);
        for i in 0..self.bins {
            let v = bins.get(i).copied().unwrap_or(f64::NAN);
            let raw = (v - self.offset) / self.scale;
            let r = match self.value_type {
                ValueType::F32 => Raw::F32(raw as f32),
                t => {
                    let (lo, hi) = match t {
                        ValueType::U16 => (0.0, f64::from(u16::MAX)),
                        ValueType::I16 => (f64::from(i16::MIN), f64::from(i16::MAX)),
                        ValueType::U32 => (0.0, f64::from(u32::MAX)),
                        _ => (f64::from(i32::MIN), f64::from(i32::MAX)),
                    };
                    let x = raw.round();
                    let x = if x.is_finite() && x >= lo && x <= hi {
                        x
                    } else {
                        unfit += 1;
                        hi
                    };
                    match t {
                        ValueType::U16 => Raw::U16(x as u16),
                        ValueType::I16 => Raw::I16(x as i16),
                        ValueType::U32 => Raw::U32(x as u32),
                        _ => Raw::I32(x as i32),
                    }
                }
            };
            let (w, n) = encode_raw(r, self.word_order);
            words.extend_from_slice(&w[..n]);
        }
        image.ensure_unit(self.unit_id);
        if !image.write_words(self.unit_id, self.kind, self.address, &words) {
            unfit = self.bins;
        }
        unfit
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_block_is_read_in_whole_values_and_round_trips() {
        let map = RegisterMap::default();
        let b = ProfileBlock::new(&ProfileBlockSpec::default(), &map, 64).unwrap();
        // 64 f32 = 128 registers: 62 values (124 registers) then 2.
        let counts: Vec<(u16, u16)> = b.reads().iter().map(|s| (s.start, s.count)).collect();
        assert_eq!(counts, vec![(120, 124), (244, 4)]);
        let bins: Vec<f64> = (0..64)
            .map(|i| {
                if i == 7 {
                    f64::NAN
                } else {
                    10.0 + f64::from(i) * 0.5
                }
            })
            .collect();
        let mut image = RegisterImage::default();
        assert_eq!(b.encode_into(&mut image, &bins), 0);
        let replies: Vec<Block> = b.reads().iter().map(|s| image.read(s).unwrap()).collect();
        let mut out = Vec::new();
        assert_eq!(b.decode(&replies, &mut out), Some(()));
        assert_eq!(out.len(), 64);
        assert!(out[7].is_nan());
        assert_eq!(out[63], 41.5);
        // A short reply is not a profile.
        let mut short = replies.clone();
        short[1] = Block::Words(vec![0; 2]);
        assert_eq!(b.decode(&short, &mut out), None);
    }

    #[test]
    fn scaled_integers_carry_centimetres() {
        let spec = ProfileBlockSpec {
            kind: RegisterKind::Input,
            address: 300,
            value_type: ValueType::U16,
            scale: 0.01,
            ..ProfileBlockSpec::default()
        };
        let b = ProfileBlock::new(&spec, &RegisterMap::default(), 200).unwrap();
        assert_eq!(b.reads().len(), 2);
        let mut image = RegisterImage::default();
        assert_eq!(b.encode_into(&mut image, &vec![23.45; 200]), 0);
        let replies: Vec<Block> = b.reads().iter().map(|s| image.read(s).unwrap()).collect();
        let mut out = Vec::new();
        b.decode(&replies, &mut out).unwrap();
        assert!(out.iter().all(|v| (v - 23.45).abs() <= 1e-9), "{out:?}");
    }

    #[test]
    fn bad_blocks_name_their_key() {
        let map = RegisterMap::default();
        let at = |address, bins| {
            ProfileBlock::new(
                &ProfileBlockSpec {
                    address,
                    ..ProfileBlockSpec::default()
                },
                &map,
                bins,
            )
            .map_err(|e| e.key)
        };
        // Over the acceleration command (100..101).
        assert_eq!(at(90, 8), Err("address"));
        assert_eq!(at(65_530, 8), Err("address"));
        assert!(at(110, 64).is_ok());
        let coil = ProfileBlockSpec {
            kind: RegisterKind::Coil,
            ..ProfileBlockSpec::default()
        };
        assert_eq!(
            ProfileBlock::new(&coil, &map, 8).map_err(|e| e.key),
            Err("kind")
        );
        let zero = ProfileBlockSpec {
            scale: 0.0,
            ..ProfileBlockSpec::default()
        };
        assert_eq!(
            ProfileBlock::new(&zero, &map, 8).map_err(|e| e.key),
            Err("scale")
        );
    }
}
