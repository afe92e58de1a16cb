//! Pure register encoding and decoding: raw types and word orders, scaling, sensor-absent
//! conventions, and the per-cycle read and write plans.
//!
//! Two mirror-image users:
//! - the CLIENT (daemon) reads [`Codec::read_requests`], hands the responses to
//!   [`Codec::decode_inputs`], and writes what [`Codec::encode_outputs`] returns;
//! - the SERVER (simulated PLC) puts the crane state into a [`RegisterImage`] with
//!   [`Codec::encode_inputs_into`] and reads the daemon's outputs back with
//!   [`Codec::decode_outputs_from`].
//!
//! No I/O, no clocks: everything here is a function of the map and the values.

use std::collections::BTreeMap;

use super::error::{DecodeError, EncodeError, MapError};
use super::map::{
    Direction, Placed, RegisterKind, RegisterMap, Signal, ValueType, WordOrder, MAX_READ_BITS,
    MAX_READ_REGISTERS, MAX_WRITE_BITS, MAX_WRITE_REGISTERS,
};
use crate::control::io::ControllerInputs;

/// One cycle's values read from the PLC, in engineering units (SI).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlcInputs {
    /// Trolley position [m].
    pub trolley_position: f64,
    /// Trolley velocity [m/s].
    pub trolley_velocity: f64,
    /// Hoist (unstretched cable) length [m].
    pub cable_length: f64,
    /// Load-cell suspended mass [kg].
    pub mass: f64,
    /// Sway angle [rad]; `None` when the map has no sway sensor, or the PLC sends NaN /
    /// infinity / the configured sentinel.
    pub sway_angle: Option<f64>,
    /// Operator trolley acceleration demand [m/s^2].
    pub operator_acceleration: f64,
    /// PLC heartbeat counter.
    pub plc_heartbeat: u16,
    /// PLC control word: bit 0 anti-sway enable request, bit 1 shadow-only request.
    pub control_word: u16,
}

/// Control-word bit 0: anti-sway enable request.
pub const CONTROL_ENABLE: u16 = 1 << 0;
/// Control-word bit 1: shadow-only request.
pub const CONTROL_SHADOW: u16 = 1 << 1;

impl PlcInputs {
    /// The controller's view of these inputs (control word split into its bits).
    pub fn to_controller_inputs(&self) -> ControllerInputs {
        ControllerInputs {
            trolley_position: self.trolley_position,
            trolley_velocity: self.trolley_velocity,
            cable_length: self.cable_length,
            mass: self.mass,
            sway_angle: self.sway_angle,
            operator_acceleration: self.operator_acceleration,
            enable: self.control_word & CONTROL_ENABLE != 0,
            shadow: self.control_word & CONTROL_SHADOW != 0,
            ..ControllerInputs::default()
        }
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
    /// Status word (bit table in the README).
    pub status_word: u16,
}

// ---------------------------------------------------------------------------------------
// Raw values and word orders
// ---------------------------------------------------------------------------------------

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

/// What one signal's registers say.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Reading {
    /// engineering = raw * scale + offset (may be NaN/inf for f32).
    Value(f64),
    /// The raw value is the configured sentinel.
    Absent(i64),
}

/// The registers (or bits) of one signal, starting at its address.
#[derive(Clone, Copy)]
enum Src<'a> {
    Words(&'a [u16]),
    Bits(&'a [bool]),
}

fn read_raw(p: &Placed, src: Src<'_>) -> Option<Raw> {
    match src {
        Src::Words(w) => decode_raw(p.value_type, p.word_order, w),
        Src::Bits(b) if p.value_type == ValueType::Bool => b.first().map(|&v| Raw::Bool(v)),
        Src::Bits(_) => None,
    }
}

fn reading(p: &Placed, raw: Raw) -> Reading {
    if let Some(s) = p.sentinel {
        if raw.matches_sentinel(s) {
            return Reading::Absent(s);
        }
    }
    Reading::Value(raw.to_f64() * p.scale + p.offset)
}

/// A word signal's value: u16 from a register, 0/1 from a bit.
fn word_value(raw: Raw) -> u16 {
    match raw {
        Raw::U16(v) => v,
        Raw::I16(v) => v as u16,
        Raw::U32(v) => v as u16,
        Raw::I32(v) => v as u16,
        Raw::F32(v) => v as u16,
        Raw::Bool(b) => u16::from(b),
    }
}

/// Where one signal's registers go when encoded.
enum Dst<'a> {
    Words(&'a mut [u16]),
    Bits(&'a mut [bool]),
}

fn write_raw(raw: Raw, order: WordOrder, dst: Dst<'_>) -> bool {
    match (raw, dst) {
        (Raw::Bool(b), Dst::Bits(bits)) => match bits.first_mut() {
            Some(slot) => {
                *slot = b;
                true
            }
            None => false,
        },
        (Raw::Bool(_), Dst::Words(_)) | (_, Dst::Bits(_)) => false,
        (raw, Dst::Words(words)) => {
            let (regs, n) = encode_raw(raw, order);
            match (words.get_mut(..n), regs.get(..n)) {
                (Some(slot), Some(regs)) => {
                    slot.copy_from_slice(regs);
                    true
                }
                _ => false,
            }
        }
    }
}

/// Raw value of a word signal (u16 counter / bit field) for its register type.
fn word_raw(p: &Placed, value: u16) -> Raw {
    match p.value_type {
        ValueType::Bool => Raw::Bool(value & 1 != 0),
        _ => Raw::U16(value),
    }
}

// ---------------------------------------------------------------------------------------
// Plans
// ---------------------------------------------------------------------------------------

/// One read request of the cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReadRequest {
    pub unit_id: u8,
    /// Any of the four kinds (FC 03, 04, 01, 02).
    pub kind: RegisterKind,
    pub start: u16,
    /// Registers or bits; at most 125 registers / 2000 bits.
    pub count: u16,
}

/// A response (read) or a payload (write).
#[derive(Debug, Clone, PartialEq)]
pub enum Block {
    Words(Vec<u16>),
    Bits(Vec<bool>),
}

/// One write-multiple request of the cycle (FC 16 for holding, FC 15 for coils).
#[derive(Debug, Clone, PartialEq)]
pub struct WriteBlock {
    pub unit_id: u8,
    /// `Holding` or `Coil`.
    pub kind: RegisterKind,
    pub start: u16,
    pub data: Block,
}

#[derive(Debug, Clone, Copy)]
struct Slot {
    placed: Placed,
    /// Index of the request (read) or block (write) holding the signal.
    block: usize,
    /// Offset of the signal's first register/bit within that block.
    offset: usize,
}

/// Group signals into runs per (unit, kind): a signal joins the current run if it starts at
/// most `max_gap` registers after the run's end and the run stays within `limit`.
fn coalesce(
    mut signals: Vec<Placed>,
    max_gap: u32,
    limits: (u16, u16),
) -> (Vec<ReadRequest>, Vec<Slot>) {
    signals.sort_by_key(|p| (p.unit_id, p.kind, p.address));
    let mut runs: Vec<ReadRequest> = Vec::new();
    let mut slots = Vec::with_capacity(signals.len());
    for p in signals {
        let limit = u32::from(if p.kind.is_bit() { limits.1 } else { limits.0 });
        let joined = runs.last_mut().and_then(|run| {
            let end = u32::from(run.start) + u32::from(run.count); // one past the run
            let start = u32::from(p.address);
            let same = run.unit_id == p.unit_id && run.kind == p.kind;
            if !same || start < end || start - end > max_gap {
                return None;
            }
            // Sorted by address within (unit, kind), so p.last() >= run.start here.
            let span = p.last() + 1 - u32::from(run.start);
            let count = u16::try_from(span).ok().filter(|_| span <= limit)?;
            run.count = count;
            Some(start - u32::from(run.start))
        });
        let offset = match joined {
            Some(off) => off as usize,
            None => {
                runs.push(ReadRequest {
                    unit_id: p.unit_id,
                    kind: p.kind,
                    start: p.address,
                    count: p.width(),
                });
                0
            }
        };
        slots.push(Slot {
            placed: p,
            block: runs.len() - 1,
            offset,
        });
    }
    (runs, slots)
}

/// The per-cycle plan for a validated map: which reads to issue, which writes to send,
/// and where every signal sits in them. Built once at start; cheap to use every cycle.
#[derive(Debug, Clone)]
pub struct Codec {
    placed: Vec<Placed>,
    reads: Vec<ReadRequest>,
    read_slots: Vec<Slot>,
    writes: Vec<ReadRequest>,
    write_slots: Vec<Slot>,
}

impl Codec {
    /// Validate the map and plan the cycle's traffic.
    pub fn new(map: &RegisterMap) -> Result<Self, MapError> {
        let placed = map.placed()?;
        let (inputs, outputs): (Vec<Placed>, Vec<Placed>) = placed
            .iter()
            .partition(|p| p.signal.direction() == Direction::Input);
        let (reads, read_slots) =
            coalesce(inputs, map.max_gap, (MAX_READ_REGISTERS, MAX_READ_BITS));
        // Writes never span a gap: that would overwrite registers we do not own.
        let (mut writes, mut write_slots) =
            coalesce(outputs, 0, (MAX_WRITE_REGISTERS, MAX_WRITE_BITS));
        // The heartbeat's block goes last: if a cycle's writes fail half-way, the PLC must
        // not see a fresh heartbeat next to a stale command.
        if let Some(hb) = write_slots
            .iter()
            .find(|s| s.placed.signal == Signal::DaemonHeartbeat)
            .map(|s| s.block)
        {
            let last = writes.len() - 1;
            writes.swap(hb, last);
            for slot in &mut write_slots {
                if slot.block == hb {
                    slot.block = last;
                } else if slot.block == last {
                    slot.block = hb;
                }
            }
        }
        Ok(Self {
            placed,
            reads,
            read_slots,
            writes,
            write_slots,
        })
    }

    /// Every mapped signal, defaults applied.
    pub fn placed(&self) -> &[Placed] {
        &self.placed
    }

    /// The reads to issue each cycle, in order; pass the responses in the same order to
    /// [`Codec::decode_inputs`].
    pub fn read_requests(&self) -> &[ReadRequest] {
        &self.reads
    }

    /// The address ranges the outputs are written to (kind, start, count per block), in
    /// write order: the block holding `daemon_heartbeat` is always last.
    pub fn write_layout(&self) -> &[ReadRequest] {
        &self.writes
    }

    /// CLIENT: decode one cycle's responses (one [`Block`] per [`Codec::read_requests`]).
    pub fn decode_inputs(&self, responses: &[Block]) -> Result<PlcInputs, DecodeError> {
        if responses.len() != self.reads.len() {
            return Err(DecodeError::ResponseCount {
                expected: self.reads.len(),
                got: responses.len(),
            });
        }
        for (req, resp) in self.reads.iter().zip(responses) {
            let got = match resp {
                Block::Words(w) if !req.kind.is_bit() => w.len(),
                Block::Bits(b) if req.kind.is_bit() => b.len(),
                _ => {
                    return Err(DecodeError::WrongShape {
                        kind: req.kind,
                        unit_id: req.unit_id,
                        start: req.start,
                    })
                }
            };
            if got < usize::from(req.count) {
                return Err(DecodeError::ShortResponse {
                    kind: req.kind,
                    unit_id: req.unit_id,
                    start: req.start,
                    expected: req.count,
                    got,
                });
            }
        }
        assemble_inputs(&self.read_slots, |slot| {
            let src = match responses.get(slot.block) {
                Some(Block::Words(w)) => Src::Words(w.get(slot.offset..).unwrap_or(&[])),
                Some(Block::Bits(b)) => Src::Bits(b.get(slot.offset..).unwrap_or(&[])),
                None => Src::Words(&[]),
            };
            read_raw(&slot.placed, src).ok_or(DecodeError::ShortResponse {
                kind: slot.placed.kind,
                unit_id: slot.placed.unit_id,
                start: slot.placed.address,
                expected: slot.placed.width(),
                got: 0,
            })
        })
    }

    /// CLIENT: the write-multiple requests carrying these outputs, one per contiguous
    /// block. Values that are non-finite or do not fit their integer type are refused.
    pub fn encode_outputs(&self, outputs: &PlcOutputs) -> Result<Vec<WriteBlock>, EncodeError> {
        let mut blocks: Vec<WriteBlock> = self
            .writes
            .iter()
            .map(|w| WriteBlock {
                unit_id: w.unit_id,
                kind: w.kind,
                start: w.start,
                data: if w.kind.is_bit() {
                    Block::Bits(vec![false; usize::from(w.count)])
                } else {
                    Block::Words(vec![0; usize::from(w.count)])
                },
            })
            .collect();
        for slot in &self.write_slots {
            let p = &slot.placed;
            let raw = output_raw(p, outputs)?;
            let dst = match blocks.get_mut(slot.block).map(|b| &mut b.data) {
                Some(Block::Words(w)) => Dst::Words(w.get_mut(slot.offset..).unwrap_or(&mut [])),
                Some(Block::Bits(b)) => Dst::Bits(b.get_mut(slot.offset..).unwrap_or(&mut [])),
                None => Dst::Words(&mut []),
            };
            if !write_raw(raw, p.word_order, dst) {
                return Err(not_in_image_enc(p));
            }
        }
        Ok(blocks)
    }

    /// SERVER: an empty image with tables for every unit the map uses.
    pub fn new_image(&self) -> RegisterImage {
        let mut image = RegisterImage::default();
        for p in &self.placed {
            image.ensure_unit(p.unit_id);
        }
        image
    }

    /// SERVER: write the PLC-owned signals into the image. An absent sway angle is written
    /// as NaN (f32) or the sentinel; an integer sway register without a sentinel cannot say
    /// "absent" and is refused.
    pub fn encode_inputs_into(
        &self,
        inputs: &PlcInputs,
        image: &mut RegisterImage,
    ) -> Result<(), EncodeError> {
        for slot in &self.read_slots {
            let p = &slot.placed;
            let raw = input_raw(p, inputs)?;
            let dst = match image.tables_mut(p.unit_id) {
                Some(t) => t.dst(p.kind, p.address),
                None => return Err(not_in_image_enc(p)),
            };
            if !write_raw(raw, p.word_order, dst) {
                return Err(not_in_image_enc(p));
            }
        }
        Ok(())
    }

    /// SERVER: read the daemon-written signals from the image. Values are returned as
    /// written (NaN included) so the PLC logic can judge them; unmapped optional outputs
    /// read as NaN.
    pub fn decode_outputs_from(&self, image: &RegisterImage) -> Result<PlcOutputs, DecodeError> {
        let mut out = PlcOutputs {
            frequency_hz: f64::NAN,
            sway_angle: f64::NAN,
            ..PlcOutputs::default()
        };
        for slot in &self.write_slots {
            let p = &slot.placed;
            let src = image
                .tables(p.unit_id)
                .map(|t| t.src(p.kind, p.address))
                .ok_or_else(|| not_in_image_dec(p))?;
            let raw = read_raw(p, src).ok_or_else(|| not_in_image_dec(p))?;
            let value = match reading(p, raw) {
                Reading::Value(v) => v,
                Reading::Absent(_) => f64::NAN,
            };
            match p.signal {
                Signal::AccelerationCommand => out.acceleration_command = value,
                Signal::FrequencyHz => out.frequency_hz = value,
                Signal::SwayAngleOut => out.sway_angle = value,
                Signal::DaemonHeartbeat => out.daemon_heartbeat = word_value(raw),
                Signal::StatusWord => out.status_word = word_value(raw),
                _ => {}
            }
        }
        Ok(out)
    }

    /// Whether a client may write `count` registers/bits of `kind` at `start` on `unit_id`:
    /// only if every one of them belongs to a daemon -> PLC signal. For the server.
    pub fn is_daemon_writable(
        &self,
        unit_id: u8,
        kind: RegisterKind,
        start: u16,
        count: u16,
    ) -> bool {
        let end = u32::from(start) + u32::from(count); // one past
        count > 0
            && (u32::from(start)..end).all(|a| {
                self.write_slots.iter().any(|s| {
                    let p = &s.placed;
                    p.unit_id == unit_id
                        && p.kind == kind
                        && u32::from(p.address) <= a
                        && a <= p.last()
                })
            })
    }

    /// Whether a client may read `count` registers/bits of `kind` at `start` on `unit_id`:
    /// only within the blocks this map reads or writes (so gaps our own read plan spans are
    /// readable, anything else is an illegal address). For the server.
    pub fn is_readable(&self, unit_id: u8, kind: RegisterKind, start: u16, count: u16) -> bool {
        let (s, e) = (u32::from(start), u32::from(start) + u32::from(count));
        count > 0
            && (s..e).all(|a| {
                self.reads.iter().chain(&self.writes).any(|r| {
                    r.unit_id == unit_id
                        && r.kind == kind
                        && u32::from(r.start) <= a
                        && a < u32::from(r.start) + u32::from(r.count)
                })
            })
    }
}

fn not_in_image_enc(p: &Placed) -> EncodeError {
    EncodeError::NotInImage {
        signal: p.signal,
        kind: p.kind,
        unit_id: p.unit_id,
        address: u32::from(p.address),
    }
}

fn not_in_image_dec(p: &Placed) -> DecodeError {
    DecodeError::NotInImage {
        signal: p.signal,
        kind: p.kind,
        unit_id: p.unit_id,
        address: u32::from(p.address),
    }
}

/// Build [`PlcInputs`] from the raw value of each mapped input signal.
fn assemble_inputs(
    slots: &[Slot],
    mut raw_of: impl FnMut(&Slot) -> Result<Raw, DecodeError>,
) -> Result<PlcInputs, DecodeError> {
    let mut inputs = PlcInputs::default();
    for slot in slots {
        let p = &slot.placed;
        let raw = raw_of(slot)?;
        let signal = p.signal;
        let required = |r: Reading| match r {
            Reading::Value(v) if v.is_finite() => Ok(v),
            Reading::Value(value) => Err(DecodeError::NonFinite { signal, value }),
            Reading::Absent(raw) => Err(DecodeError::Absent { signal, raw }),
        };
        match signal {
            Signal::TrolleyPosition => inputs.trolley_position = required(reading(p, raw))?,
            Signal::TrolleyVelocity => inputs.trolley_velocity = required(reading(p, raw))?,
            Signal::CableLength => inputs.cable_length = required(reading(p, raw))?,
            Signal::Mass => inputs.mass = required(reading(p, raw))?,
            Signal::OperatorAcceleration => {
                inputs.operator_acceleration = required(reading(p, raw))?
            }
            Signal::SwayAngle => {
                inputs.sway_angle = match reading(p, raw) {
                    Reading::Value(v) if v.is_finite() => Some(v),
                    _ => None,
                }
            }
            Signal::PlcHeartbeat => inputs.plc_heartbeat = word_value(raw),
            Signal::ControlWord => inputs.control_word = word_value(raw),
            _ => {}
        }
    }
    Ok(inputs)
}

fn scaled(p: &Placed, value: f64) -> Result<Raw, EncodeError> {
    engineering_to_raw(p.signal, p.value_type, p.scale, p.offset, value)
}

fn output_raw(p: &Placed, o: &PlcOutputs) -> Result<Raw, EncodeError> {
    match p.signal {
        Signal::AccelerationCommand => scaled(p, o.acceleration_command),
        Signal::FrequencyHz => scaled(p, o.frequency_hz),
        Signal::SwayAngleOut => scaled(p, o.sway_angle),
        Signal::DaemonHeartbeat => Ok(word_raw(p, o.daemon_heartbeat)),
        Signal::StatusWord => Ok(word_raw(p, o.status_word)),
        other => Err(EncodeError::NotInImage {
            signal: other,
            kind: p.kind,
            unit_id: p.unit_id,
            address: u32::from(p.address),
        }),
    }
}

fn input_raw(p: &Placed, i: &PlcInputs) -> Result<Raw, EncodeError> {
    match p.signal {
        Signal::TrolleyPosition => scaled(p, i.trolley_position),
        Signal::TrolleyVelocity => scaled(p, i.trolley_velocity),
        Signal::CableLength => scaled(p, i.cable_length),
        Signal::Mass => scaled(p, i.mass),
        Signal::OperatorAcceleration => scaled(p, i.operator_acceleration),
        Signal::SwayAngle => match i.sway_angle {
            Some(v) => scaled(p, v),
            None => absent_raw(p),
        },
        Signal::PlcHeartbeat => Ok(word_raw(p, i.plc_heartbeat)),
        Signal::ControlWord => Ok(word_raw(p, i.control_word)),
        other => Err(EncodeError::NotInImage {
            signal: other,
            kind: p.kind,
            unit_id: p.unit_id,
            address: u32::from(p.address),
        }),
    }
}

/// The raw value that says "no sensor": the sentinel's bit pattern, else NaN for f32.
fn absent_raw(p: &Placed) -> Result<Raw, EncodeError> {
    if let Some(s) = p.sentinel {
        // Validation guarantees the sentinel fits the type's value or bit pattern.
        let bits16 = s as u16;
        let bits32 = s as u32;
        return Ok(match p.value_type {
            ValueType::U16 => Raw::U16(bits16),
            ValueType::I16 => Raw::I16(bits16 as i16),
            ValueType::U32 => Raw::U32(bits32),
            ValueType::I32 => Raw::I32(bits32 as i32),
            ValueType::F32 => Raw::F32(f32::from_bits(bits32)),
            ValueType::Bool => Raw::Bool(false),
        });
    }
    match p.value_type {
        ValueType::F32 => Ok(Raw::F32(f32::NAN)),
        value_type => Err(EncodeError::OutOfRange {
            signal: p.signal,
            value: f64::NAN,
            raw: f64::NAN,
            value_type,
        }),
    }
}

// ---------------------------------------------------------------------------------------
// Register image (server side)
// ---------------------------------------------------------------------------------------

/// The four full-size tables (65536 entries each) of one unit.
#[derive(Debug, Clone, PartialEq)]
pub struct Tables {
    pub holding: Vec<u16>,
    pub input: Vec<u16>,
    pub coils: Vec<bool>,
    pub discretes: Vec<bool>,
}

impl Default for Tables {
    fn default() -> Self {
        const N: usize = 1 << 16;
        Self {
            holding: vec![0; N],
            input: vec![0; N],
            coils: vec![false; N],
            discretes: vec![false; N],
        }
    }
}

impl Tables {
    /// Registers of a register kind (`None` for bit kinds).
    pub fn words(&self, kind: RegisterKind) -> Option<&[u16]> {
        match kind {
            RegisterKind::Holding => Some(&self.holding),
            RegisterKind::Input => Some(&self.input),
            _ => None,
        }
    }

    /// Mutable registers of a register kind.
    pub fn words_mut(&mut self, kind: RegisterKind) -> Option<&mut [u16]> {
        match kind {
            RegisterKind::Holding => Some(&mut self.holding),
            RegisterKind::Input => Some(&mut self.input),
            _ => None,
        }
    }

    /// Bits of a bit kind (`None` for register kinds).
    pub fn bits(&self, kind: RegisterKind) -> Option<&[bool]> {
        match kind {
            RegisterKind::Coil => Some(&self.coils),
            RegisterKind::DiscreteInput => Some(&self.discretes),
            _ => None,
        }
    }

    /// Mutable bits of a bit kind.
    pub fn bits_mut(&mut self, kind: RegisterKind) -> Option<&mut [bool]> {
        match kind {
            RegisterKind::Coil => Some(&mut self.coils),
            RegisterKind::DiscreteInput => Some(&mut self.discretes),
            _ => None,
        }
    }

    fn src(&self, kind: RegisterKind, address: u16) -> Src<'_> {
        let a = usize::from(address);
        match kind {
            RegisterKind::Holding => Src::Words(self.holding.get(a..).unwrap_or(&[])),
            RegisterKind::Input => Src::Words(self.input.get(a..).unwrap_or(&[])),
            RegisterKind::Coil => Src::Bits(self.coils.get(a..).unwrap_or(&[])),
            RegisterKind::DiscreteInput => Src::Bits(self.discretes.get(a..).unwrap_or(&[])),
        }
    }

    fn dst(&mut self, kind: RegisterKind, address: u16) -> Dst<'_> {
        let a = usize::from(address);
        match kind {
            RegisterKind::Holding => Dst::Words(self.holding.get_mut(a..).unwrap_or(&mut [])),
            RegisterKind::Input => Dst::Words(self.input.get_mut(a..).unwrap_or(&mut [])),
            RegisterKind::Coil => Dst::Bits(self.coils.get_mut(a..).unwrap_or(&mut [])),
            RegisterKind::DiscreteInput => {
                Dst::Bits(self.discretes.get_mut(a..).unwrap_or(&mut []))
            }
        }
    }
}

/// The simulated PLC's memory: full tables per unit id.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RegisterImage {
    units: BTreeMap<u8, Tables>,
}

impl RegisterImage {
    /// Add zeroed tables for a unit if it has none.
    pub fn ensure_unit(&mut self, unit_id: u8) -> &mut Tables {
        self.units.entry(unit_id).or_default()
    }

    /// The tables of a unit, if the image serves it.
    pub fn tables(&self, unit_id: u8) -> Option<&Tables> {
        self.units.get(&unit_id)
    }

    /// Mutable tables of a unit.
    pub fn tables_mut(&mut self, unit_id: u8) -> Option<&mut Tables> {
        self.units.get_mut(&unit_id)
    }

    /// Unit ids served.
    pub fn units(&self) -> impl Iterator<Item = u8> + '_ {
        self.units.keys().copied()
    }

    /// `count` registers at `start`, or `None` if the unit/kind/range is not in the image.
    pub fn read_words(
        &self,
        unit_id: u8,
        kind: RegisterKind,
        start: u16,
        count: u16,
    ) -> Option<&[u16]> {
        let s = usize::from(start);
        self.tables(unit_id)?
            .words(kind)?
            .get(s..s + usize::from(count))
    }

    /// `count` bits at `start`, or `None` if not in the image.
    pub fn read_bits(
        &self,
        unit_id: u8,
        kind: RegisterKind,
        start: u16,
        count: u16,
    ) -> Option<&[bool]> {
        let s = usize::from(start);
        self.tables(unit_id)?
            .bits(kind)?
            .get(s..s + usize::from(count))
    }

    /// Store registers at `start`; `false` (nothing written) if not in the image.
    pub fn write_words(
        &mut self,
        unit_id: u8,
        kind: RegisterKind,
        start: u16,
        words: &[u16],
    ) -> bool {
        let s = usize::from(start);
        match self
            .tables_mut(unit_id)
            .and_then(|t| t.words_mut(kind))
            .and_then(|w| w.get_mut(s..s + words.len()))
        {
            Some(slot) => {
                slot.copy_from_slice(words);
                true
            }
            None => false,
        }
    }

    /// Store bits at `start`; `false` (nothing written) if not in the image.
    pub fn write_bits(
        &mut self,
        unit_id: u8,
        kind: RegisterKind,
        start: u16,
        bits: &[bool],
    ) -> bool {
        let s = usize::from(start);
        match self
            .tables_mut(unit_id)
            .and_then(|t| t.bits_mut(kind))
            .and_then(|b| b.get_mut(s..s + bits.len()))
        {
            Some(slot) => {
                slot.copy_from_slice(bits);
                true
            }
            None => false,
        }
    }

    /// Answer a read request from the image (what a server does), as a [`Block`].
    pub fn read(&self, req: &ReadRequest) -> Option<Block> {
        if req.kind.is_bit() {
            self.read_bits(req.unit_id, req.kind, req.start, req.count)
                .map(|b| Block::Bits(b.to_vec()))
        } else {
            self.read_words(req.unit_id, req.kind, req.start, req.count)
                .map(|w| Block::Words(w.to_vec()))
        }
    }

    /// Apply a write block (what a server does on FC 15/16).
    pub fn apply(&mut self, block: &WriteBlock) -> bool {
        match &block.data {
            Block::Words(w) => self.write_words(block.unit_id, block.kind, block.start, w),
            Block::Bits(b) => self.write_bits(block.unit_id, block.kind, block.start, b),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plc::map::SignalSpec;
    use proptest::prelude::*;

    /// libmodbus's documented example: 123456.0f32 = 0x47F12000.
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

    fn kind_for_input() -> impl Strategy<Value = RegisterKind> {
        prop::sample::select(vec![RegisterKind::Holding, RegisterKind::Input])
    }

    proptest! {
        /// Whole-map round trip: every input signal in a random register kind, word order and
        /// f32/scaled-i32 type, packed at random gaps; server encode -> read plan -> client
        /// decode gives the values back (exactly for f32-representable values, within half
        /// a step for scaled integers), and outputs likewise client -> image -> server.
        #[test]
        fn whole_map_round_trips(
            orders in prop::collection::vec(order(), 13),
            kinds in prop::collection::vec(kind_for_input(), 8),
            ints in prop::collection::vec(any::<bool>(), 13),
            gaps in prop::collection::vec(0u32..4, 13),
            max_gap in 0u32..4,
            vals in prop::collection::vec(-1000.0f32..1000.0, 8),
            hb in any::<u16>(),
            cw in any::<u16>(),
        ) {
            let mut map = RegisterMap { max_gap, ..RegisterMap::default() };
            let mut next = 1000u32;
            for (i, signal) in Signal::ALL.into_iter().enumerate() {
                let Some(spec) = map.spec_mut(signal).as_mut() else { continue };
                spec.word_order = orders[i];
                if signal.direction() == Direction::Input {
                    spec.kind = kinds[i.min(7)];
                }
                if !signal.is_word() && ints[i] {
                    spec.value_type = Some(ValueType::I32);
                    spec.scale = 0.001;
                }
                next += gaps[i];
                spec.address = next;
                next += u32::from(spec.effective_type(signal).width());
            }
            let c = Codec::new(&map).unwrap();
            let mut image = c.new_image();
            let inputs = PlcInputs {
                trolley_position: f64::from(vals[0]),
                trolley_velocity: f64::from(vals[1]),
                cable_length: f64::from(vals[2]),
                mass: f64::from(vals[3]),
                sway_angle: Some(f64::from(vals[4])),
                operator_acceleration: f64::from(vals[5]),
                plc_heartbeat: hb,
                control_word: cw,
            };
            c.encode_inputs_into(&inputs, &mut image).unwrap();
            let blocks: Vec<Block> = c.read_requests().iter().map(|r| image.read(r).unwrap()).collect();
            let got = c.decode_inputs(&blocks).unwrap();
            let pairs = [
                (got.trolley_position, inputs.trolley_position, 0),
                (got.trolley_velocity, inputs.trolley_velocity, 1),
                (got.cable_length, inputs.cable_length, 2),
                (got.mass, inputs.mass, 3),
                (got.sway_angle.unwrap_or(f64::NAN), vals[4].into(), 4),
                (got.operator_acceleration, inputs.operator_acceleration, 5),
            ];
            for (g, want, i) in pairs {
                let tol = if ints[i] { 0.0005 + 1e-9 } else { 0.0 };
                prop_assert!((g - want).abs() <= tol, "signal {}: {} vs {}", i, g, want);
            }
            prop_assert_eq!((got.plc_heartbeat, got.control_word), (hb, cw));
            // Reads never exceed the limits and never cover an output register.
            for r in c.read_requests() {
                prop_assert!(r.count <= MAX_READ_REGISTERS);
                prop_assert!(!c.is_daemon_writable(r.unit_id, r.kind, r.start, 1));
            }
            let outputs = PlcOutputs {
                acceleration_command: f64::from(vals[6]),
                frequency_hz: f64::from(vals[7]),
                sway_angle: f64::from(vals[0]),
                daemon_heartbeat: hb,
                status_word: cw,
            };
            for b in c.encode_outputs(&outputs).unwrap() {
                prop_assert!(image.apply(&b));
            }
            let back = c.decode_outputs_from(&image).unwrap();
            let out_pairs = [
                (back.acceleration_command, outputs.acceleration_command, 8),
                (back.frequency_hz, outputs.frequency_hz, 9),
                (back.sway_angle, outputs.sway_angle, 10),
            ];
            for (g, want, i) in out_pairs {
                let tol = if ints[i] { 0.0005 + 1e-9 } else { 0.0 };
                prop_assert!((g - want).abs() <= tol, "output {}: {} vs {}", i, g, want);
            }
            prop_assert_eq!((back.daemon_heartbeat, back.status_word), (hb, cw));
        }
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

    fn default_codec() -> Codec {
        Codec::new(&RegisterMap::default()).unwrap()
    }

    fn sample_inputs() -> PlcInputs {
        PlcInputs {
            trolley_position: 12.5,
            trolley_velocity: -1.25,
            cable_length: 25.0,
            mass: 30_000.0,
            sway_angle: Some(0.03125),
            operator_acceleration: 0.5,
            plc_heartbeat: 4242,
            control_word: CONTROL_ENABLE | CONTROL_SHADOW,
        }
    }

    #[test]
    fn default_map_reads_one_block_and_writes_one_block() {
        let c = default_codec();
        assert_eq!(
            c.read_requests(),
            &[ReadRequest {
                unit_id: 1,
                kind: RegisterKind::Holding,
                start: 0,
                count: 14
            }]
        );
        assert_eq!(
            c.write_layout(),
            &[ReadRequest {
                unit_id: 1,
                kind: RegisterKind::Holding,
                start: 100,
                count: 8
            }]
        );
    }

    #[test]
    fn server_image_and_client_decode_agree() {
        let c = default_codec();
        let mut image = c.new_image();
        let inputs = sample_inputs();
        c.encode_inputs_into(&inputs, &mut image).unwrap();
        // Exact register contents of the default map (f32 ABCD): 12.5 = 0x41480000.
        assert_eq!(
            image.read_words(1, RegisterKind::Holding, 0, 2),
            Some(&[0x4148, 0x0000][..])
        );
        assert_eq!(
            image.read_words(1, RegisterKind::Holding, 12, 2),
            Some(&[4242, 3][..])
        );
        let blocks: Vec<Block> = c
            .read_requests()
            .iter()
            .map(|r| image.read(r).unwrap())
            .collect();
        assert_eq!(c.decode_inputs(&blocks), Ok(inputs));

        let outputs = PlcOutputs {
            acceleration_command: -0.375,
            frequency_hz: 0.0995,
            sway_angle: 0.0125,
            daemon_heartbeat: 65535,
            status_word: 0b1000_0001,
        };
        for block in c.encode_outputs(&outputs).unwrap() {
            assert!(image.apply(&block));
        }
        let back = c.decode_outputs_from(&image).unwrap();
        assert_eq!(back.acceleration_command, -0.375);
        assert_eq!(back.frequency_hz, f64::from(0.0995f32));
        assert_eq!(
            (back.daemon_heartbeat, back.status_word),
            (65535, 0b1000_0001)
        );
        let ci = inputs.to_controller_inputs();
        assert!(ci.enable && ci.shadow && ci.cable_length == 25.0);
    }

    #[test]
    fn nan_sway_means_no_sensor_but_nan_elsewhere_is_an_error() {
        let c = default_codec();
        let mut image = c.new_image();
        let inputs = PlcInputs {
            sway_angle: None,
            ..sample_inputs()
        };
        c.encode_inputs_into(&inputs, &mut image).unwrap();
        // Absent sway is written as a NaN f32.
        let w = image.read_words(1, RegisterKind::Holding, 8, 2).unwrap();
        assert!(f32::from_bits(u32_from_wire([w[0], w[1]], WordOrder::Abcd)).is_nan());
        let read = |image: &RegisterImage| {
            let blocks: Vec<Block> = c
                .read_requests()
                .iter()
                .map(|r| image.read(r).unwrap())
                .collect();
            c.decode_inputs(&blocks)
        };
        assert_eq!(read(&image).unwrap().sway_angle, None);
        // +inf on the sway sensor: invalid, so None too.
        image.write_words(
            1,
            RegisterKind::Holding,
            8,
            &u32_to_wire(f32::INFINITY.to_bits(), WordOrder::Abcd),
        );
        assert_eq!(read(&image).unwrap().sway_angle, None);
        // NaN cable length: a decode error naming the signal.
        image.write_words(1, RegisterKind::Holding, 4, &[0x7FC0, 0]);
        let e = read(&image).unwrap_err();
        assert!(matches!(
            e,
            DecodeError::NonFinite {
                signal: Signal::CableLength,
                ..
            }
        ));
        assert!(e.to_string().starts_with("cable_length"), "{e}");
    }

    /// A non-default map like a real retrofit: other addresses, CDAB floats, input
    /// registers, scaled integers, sway sensor as i16 milliradians with 0x8000 = absent.
    fn retrofit_map() -> RegisterMap {
        let text = r#"
            unit_id = 7
            max_gap = 4
            [trolley_position]
            kind = "input"
            address = 300
            word_order = "cdab"
            [trolley_velocity]
            kind = "input"
            address = 302
            type = "i16"
            scale = 0.001
            [cable_length]
            kind = "input"
            address = 303
            type = "u32"
            word_order = "cdab"
            scale = 0.001
            [mass]
            kind = "input"
            address = 310
            type = "u16"
            scale = 10
            [sway_angle]
            kind = "input"
            address = 311
            type = "i16"
            scale = 0.001
            sentinel = 0x8000
            [operator_acceleration]
            kind = "input"
            address = 312
            type = "i16"
            scale = 0.001
            offset = -0.5
            [plc_heartbeat]
            kind = "input"
            address = 313
            [control_word]
            kind = "discrete_input"
            address = 20
            [acceleration_command]
            address = 500
            word_order = "dcba"
            [frequency_hz]
            address = 502
            type = "u16"
            scale = 0.0001
            [daemon_heartbeat]
            address = 503
            [status_word]
            address = 510
        "#;
        toml::from_str(text).unwrap()
    }

    #[test]
    fn retrofit_map_plans_merge_across_small_gaps_only() {
        let c = Codec::new(&retrofit_map()).unwrap();
        let reqs: Vec<(RegisterKind, u16, u16)> = c
            .read_requests()
            .iter()
            .map(|r| (r.kind, r.start, r.count))
            .collect();
        // 300..=304 and 310..=313: the gap 305..=309 is 5 > max_gap 4 -> two requests.
        assert_eq!(
            reqs,
            vec![
                (RegisterKind::Input, 300, 5),
                (RegisterKind::Input, 310, 4),
                (RegisterKind::DiscreteInput, 20, 1),
            ]
        );
        let mut map = retrofit_map();
        map.max_gap = 5;
        let c5 = Codec::new(&map).unwrap();
        assert_eq!(c5.read_requests().len(), 2);
        assert_eq!(c5.read_requests()[0].count, 14);
        // Writes: 500..=503 contiguous, 510 separate (never written across the gap).
        let w: Vec<(u16, u16)> = c
            .write_layout()
            .iter()
            .map(|r| (r.start, r.count))
            .collect();
        // The heartbeat's block (500..=503) is written last.
        assert_eq!(w, vec![(510, 1), (500, 4)]);
        assert!(c.read_requests().iter().all(|r| r.unit_id == 7));
    }

    #[test]
    fn retrofit_map_scaled_values_and_sentinel() {
        let c = Codec::new(&retrofit_map()).unwrap();
        let mut image = c.new_image();
        let inputs = PlcInputs {
            trolley_position: 41.25,
            trolley_velocity: -2.345,
            cable_length: 31.337,
            mass: 40_750.0,
            sway_angle: Some(-0.052),
            operator_acceleration: 0.25,
            plc_heartbeat: 17,
            control_word: CONTROL_ENABLE,
        };
        c.encode_inputs_into(&inputs, &mut image).unwrap();
        // Exact raw registers.
        assert_eq!(
            image.read_words(7, RegisterKind::Input, 300, 2),
            Some(&[0x0000, 0x4225][..])
        );
        assert_eq!(
            image.read_words(7, RegisterKind::Input, 302, 1),
            Some(&[(-2345i16) as u16][..])
        );
        assert_eq!(
            image.read_words(7, RegisterKind::Input, 303, 2),
            Some(&[31337, 0][..])
        );
        assert_eq!(
            image.read_words(7, RegisterKind::Input, 310, 4),
            Some(&[4075, (-52i16) as u16, 750, 17][..])
        );
        assert_eq!(
            image.read_bits(7, RegisterKind::DiscreteInput, 20, 1),
            Some(&[true][..])
        );
        let blocks: Vec<Block> = c
            .read_requests()
            .iter()
            .map(|r| image.read(r).unwrap())
            .collect();
        let got = c.decode_inputs(&blocks).unwrap();
        assert!((got.trolley_velocity - -2.345).abs() < 1e-12);
        assert!((got.cable_length - 31.337).abs() < 1e-9);
        assert_eq!(got.mass, 40_750.0);
        assert!((got.sway_angle.unwrap() - -0.052).abs() < 1e-12);
        assert!((got.operator_acceleration - 0.25).abs() < 1e-12);
        assert_eq!((got.plc_heartbeat, got.control_word), (17, CONTROL_ENABLE));

        // Sensor absent: the server writes 0x8000, the client decodes None.
        c.encode_inputs_into(
            &PlcInputs {
                sway_angle: None,
                ..inputs
            },
            &mut image,
        )
        .unwrap();
        assert_eq!(
            image.read_words(7, RegisterKind::Input, 311, 1),
            Some(&[0x8000][..])
        );
        let blocks: Vec<Block> = c
            .read_requests()
            .iter()
            .map(|r| image.read(r).unwrap())
            .collect();
        assert_eq!(c.decode_inputs(&blocks).unwrap().sway_angle, None);

        // Outputs: a mass too big for u16*10 is refused on the server side, a too-high
        // frequency on the client side.
        assert!(matches!(
            c.encode_inputs_into(
                &PlcInputs {
                    mass: 700_000.0,
                    ..inputs
                },
                &mut image
            ),
            Err(EncodeError::OutOfRange {
                signal: Signal::Mass,
                ..
            })
        ));
        let out = PlcOutputs {
            acceleration_command: 0.3,
            frequency_hz: 7.0,
            sway_angle: 0.0,
            daemon_heartbeat: 1,
            status_word: 1,
        };
        let e = c.encode_outputs(&out).unwrap_err();
        assert!(e.to_string().contains("plc.map.frequency_hz"), "{e}");
        let blocks = c
            .encode_outputs(&PlcOutputs {
                frequency_hz: 0.1234,
                ..out
            })
            .unwrap();
        assert_eq!(blocks.len(), 2);
        assert_eq!((blocks[0].start, blocks[1].start), (510, 500));
        assert_eq!(
            blocks[1].data,
            Block::Words({
                let [a, b] = u32_to_wire(0.3f32.to_bits(), WordOrder::Dcba);
                vec![a, b, 1234, 1]
            })
        );
        assert_eq!(blocks[0].data, Block::Words(vec![1]));
    }

    #[test]
    fn required_signal_with_sentinel_is_a_named_error() {
        let mut map = retrofit_map();
        if let Some(m) = map.mass.as_mut() {
            m.sentinel = Some(0xFFFF);
        }
        let c = Codec::new(&map).unwrap();
        let mut image = c.new_image();
        c.encode_inputs_into(
            &PlcInputs {
                mass: 1000.0,
                ..PlcInputs::default()
            },
            &mut image,
        )
        .unwrap();
        image.write_words(7, RegisterKind::Input, 310, &[0xFFFF]);
        let blocks: Vec<Block> = c
            .read_requests()
            .iter()
            .map(|r| image.read(r).unwrap())
            .collect();
        assert_eq!(
            c.decode_inputs(&blocks),
            Err(DecodeError::Absent {
                signal: Signal::Mass,
                raw: 0xFFFF
            })
        );
    }

    #[test]
    fn malformed_responses_are_errors_not_panics() {
        let c = default_codec();
        assert!(matches!(
            c.decode_inputs(&[]),
            Err(DecodeError::ResponseCount { .. })
        ));
        assert!(matches!(
            c.decode_inputs(&[Block::Words(vec![0; 13])]),
            Err(DecodeError::ShortResponse {
                expected: 14,
                got: 13,
                ..
            })
        ));
        assert!(matches!(
            c.decode_inputs(&[Block::Bits(vec![false; 14])]),
            Err(DecodeError::WrongShape { .. })
        ));
        // Longer than asked is tolerated (the extra is ignored).
        assert!(c.decode_inputs(&[Block::Words(vec![0; 20])]).is_ok());
    }

    #[test]
    fn coil_heartbeat_toggles_and_status_bit() {
        let map = RegisterMap {
            daemon_heartbeat: Some(SignalSpec {
                kind: RegisterKind::Coil,
                value_type: None,
                ..SignalSpec::holding_u16(0)
            }),
            status_word: Some(SignalSpec {
                kind: RegisterKind::Coil,
                value_type: None,
                ..SignalSpec::holding_u16(1)
            }),
            ..RegisterMap::default()
        };
        let c = Codec::new(&map).unwrap();
        let w: Vec<(RegisterKind, u16, u16)> = c
            .write_layout()
            .iter()
            .map(|r| (r.kind, r.start, r.count))
            .collect();
        assert_eq!(
            w,
            vec![(RegisterKind::Holding, 100, 6), (RegisterKind::Coil, 0, 2)]
        );
        let out = PlcOutputs {
            daemon_heartbeat: 3,
            status_word: 0b10,
            ..PlcOutputs::default()
        };
        let blocks = c.encode_outputs(&out).unwrap();
        assert_eq!(blocks[1].data, Block::Bits(vec![true, false]));
    }

    #[test]
    fn server_ownership_checks() {
        let c = default_codec();
        assert!(c.is_daemon_writable(1, RegisterKind::Holding, 100, 8));
        assert!(!c.is_daemon_writable(1, RegisterKind::Holding, 100, 9));
        assert!(!c.is_daemon_writable(1, RegisterKind::Holding, 0, 1));
        assert!(!c.is_daemon_writable(2, RegisterKind::Holding, 100, 1));
        assert!(c.is_readable(1, RegisterKind::Holding, 0, 14));
        assert!(c.is_readable(1, RegisterKind::Holding, 104, 4));
        assert!(!c.is_readable(1, RegisterKind::Holding, 0, 15));
        assert!(!c.is_readable(1, RegisterKind::Input, 0, 1));
        assert!(!c.is_readable(1, RegisterKind::Holding, 65535, 0));
    }
}
