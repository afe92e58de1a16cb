//! The per-cycle traffic of a validated map: which reads the daemon issues, which
//! write-multiple requests carry its outputs, and where every signal sits in them.
//!
//! Two mirror-image users:
//! - the CLIENT (daemon) issues [`IoPlan::reads`], hands the responses to
//!   [`IoPlan::decode_inputs`], and writes what [`IoPlan::encode_outputs`] returns;
//! - the SERVER (simulated PLC, harness) puts the crane state into a [`RegisterImage`]
//!   with [`IoPlan::encode_inputs_into`] and reads the daemon's outputs back with
//!   [`IoPlan::decode_outputs_from`].
//!
//! Decoding is total: whatever numbers the registers hold (NaN, infinity, the sentinel)
//! come back as values; only a response of the wrong shape is an error. Judging the values
//! is the daemon's job. No I/O, no clocks.

use super::contract::{PlcInputs, PlcOutputs, Value};
use super::error::{DecodeError, EncodeError, MapError};
use super::image::{Dst, RegisterImage, Src};
use super::map::{Placed, RegisterMap};
use super::modbus::{
    Block, Span, ValueType, WriteBlock, MAX_READ_BITS, MAX_READ_REGISTERS, MAX_WRITE_BITS,
    MAX_WRITE_REGISTERS,
};
use super::signal::{Direction, Signal};
use super::value::{
    absent_raw, decode_raw, encode_raw, engineering_to_raw, raw_to_engineering, word_raw,
    word_value, Raw,
};

#[derive(Debug, Clone, Copy)]
struct Slot {
    placed: Placed,
    /// Index of the span holding the signal.
    block: usize,
    /// Offset of the signal's first register/bit within that span.
    offset: usize,
}

/// Group signals into runs per (unit, kind): a signal joins the current run if it starts at
/// most `max_gap` registers after the run's end and the run stays within `limit`.
fn coalesce(mut signals: Vec<Placed>, max_gap: u32, limits: (u16, u16)) -> (Vec<Span>, Vec<Slot>) {
    signals.sort_by_key(|p| (p.unit_id, p.kind, p.address));
    let mut runs: Vec<Span> = Vec::new();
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
                runs.push(Span {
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

/// The per-cycle read and write plan of a validated map (the register traffic, not a
/// motion: that is `control::feedforward::planner::Plan`). Built once at start; cheap to
/// use every cycle.
#[derive(Debug, Clone)]
pub struct IoPlan {
    placed: Vec<Placed>,
    reads: Vec<Span>,
    read_slots: Vec<Slot>,
    writes: Vec<Span>,
    write_slots: Vec<Slot>,
}

impl IoPlan {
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
    /// [`IoPlan::decode_inputs`].
    pub fn reads(&self) -> &[Span] {
        &self.reads
    }

    /// The address ranges the outputs are written to, in write order: the span holding
    /// `daemon_heartbeat` is always last.
    pub fn writes(&self) -> &[Span] {
        &self.writes
    }

    /// CLIENT: decode one cycle's responses (one [`Block`] per [`IoPlan::reads`]). Total on
    /// values; an error only for responses that do not fit the plan.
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
        let mut inputs = PlcInputs::default();
        for slot in &self.read_slots {
            let p = &slot.placed;
            let src = match responses.get(slot.block) {
                Some(Block::Words(w)) => Src::Words(w.get(slot.offset..).unwrap_or(&[])),
                Some(Block::Bits(b)) => Src::Bits(b.get(slot.offset..).unwrap_or(&[])),
                None => Src::Words(&[]),
            };
            let raw = read_raw(p, src).ok_or(DecodeError::ShortResponse {
                kind: p.kind,
                unit_id: p.unit_id,
                start: p.address,
                expected: p.width(),
                got: 0,
            })?;
            inputs.set(p.signal, value_of(p, raw));
        }
        Ok(inputs)
    }

    /// CLIENT: the write-multiple requests carrying these outputs, one per span. Values
    /// that are non-finite or do not fit their integer type are refused: a PLC never sees
    /// NaN from the daemon.
    pub fn encode_outputs(&self, outputs: &PlcOutputs) -> Result<Vec<WriteBlock>, EncodeError> {
        let mut blocks = self.new_write_blocks();
        self.encode_outputs_to(outputs, &mut blocks)?;
        Ok(blocks)
    }

    /// CLIENT: one zeroed [`WriteBlock`] per span of [`IoPlan::writes`], for
    /// [`IoPlan::encode_outputs_to`] to fill every cycle (allocated once, by the session).
    pub fn new_write_blocks(&self) -> Vec<WriteBlock> {
        self.writes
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
            .collect()
    }

    /// CLIENT: one empty [`Block`] per read of [`IoPlan::reads`] with room for its whole
    /// response, for the session to fill every cycle without allocating.
    pub fn new_read_blocks(&self) -> Vec<Block> {
        self.reads
            .iter()
            .map(|r| {
                if r.kind.is_bit() {
                    Block::Bits(Vec::with_capacity(usize::from(r.count)))
                } else {
                    Block::Words(Vec::with_capacity(usize::from(r.count)))
                }
            })
            .collect()
    }

    /// CLIENT: [`IoPlan::encode_outputs`] into blocks made by [`IoPlan::new_write_blocks`]
    /// (the same checks, no allocation). A block that is not the plan's is an error, never
    /// a partial write: the blocks are only sent after this returned `Ok`.
    pub fn encode_outputs_to(
        &self,
        outputs: &PlcOutputs,
        blocks: &mut [WriteBlock],
    ) -> Result<(), EncodeError> {
        for block in blocks.iter_mut() {
            match &mut block.data {
                Block::Words(w) => w.fill(0),
                Block::Bits(b) => b.fill(false),
            }
        }
        for slot in &self.write_slots {
            let p = &slot.placed;
            let raw = match outputs.get(p.signal) {
                Some(Value::Number(v)) => scaled(p, v)?,
                Some(Value::Word(w)) => word_raw(p.value_type, w),
                Some(Value::Absent) | None => return Err(not_in_image_enc(p)),
            };
            let dst = match blocks.get_mut(slot.block).map(|b| &mut b.data) {
                Some(Block::Words(w)) => Dst::Words(w.get_mut(slot.offset..).unwrap_or(&mut [])),
                Some(Block::Bits(b)) => Dst::Bits(b.get_mut(slot.offset..).unwrap_or(&mut [])),
                None => Dst::Words(&mut []),
            };
            if !write_raw(raw, p.word_order, dst) {
                return Err(not_in_image_enc(p));
            }
        }
        Ok(())
    }

    /// The outputs written straight into `image` (an in-process PLC: the deterministic
    /// harness, the allocation test), with [`IoPlan::encode_outputs`]'s checks and without
    /// building request blocks.
    pub fn encode_outputs_into(
        &self,
        outputs: &PlcOutputs,
        image: &mut RegisterImage,
    ) -> Result<(), EncodeError> {
        for slot in &self.write_slots {
            let p = &slot.placed;
            let raw = match outputs.get(p.signal) {
                Some(Value::Number(v)) => scaled(p, v)?,
                Some(Value::Word(w)) => word_raw(p.value_type, w),
                Some(Value::Absent) | None => return Err(not_in_image_enc(p)),
            };
            put(image, p, raw)?;
        }
        Ok(())
    }

    /// SERVER: an empty image with tables for every unit the map uses.
    pub fn new_image(&self) -> RegisterImage {
        let mut image = RegisterImage::default();
        for p in &self.placed {
            image.ensure_unit(p.unit_id);
        }
        image
    }

    /// SERVER: write the PLC-owned signals into the image. A missing optional value (and a
    /// NaN in an integer register) is written as the sentinel, or NaN for f32; an integer
    /// register without a sentinel cannot say "no value" and is refused. An f32 register
    /// carries NaN and infinity as they are (a PLC may send them; the daemon must cope).
    pub fn encode_inputs_into(
        &self,
        inputs: &PlcInputs,
        image: &mut RegisterImage,
    ) -> Result<(), EncodeError> {
        for slot in &self.read_slots {
            let p = &slot.placed;
            let raw = match inputs.get(p.signal) {
                Some(Value::Number(v)) if v.is_finite() => scaled(p, v)?,
                Some(Value::Number(v)) if p.value_type == ValueType::F32 => Raw::F32(v as f32),
                Some(Value::Number(_) | Value::Absent) => {
                    absent_raw(p.signal, p.value_type, p.sentinel)?
                }
                Some(Value::Word(w)) => word_raw(p.value_type, w),
                None => return Err(not_in_image_enc(p)),
            };
            put(image, p, raw)?;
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
            out.set(p.signal, value_of(p, raw));
        }
        Ok(out)
    }

    /// Whether a client may write `count` registers/bits of `kind` at `start` on `unit_id`:
    /// only if every one of them belongs to a daemon -> PLC signal. For the server.
    pub fn is_daemon_writable(
        &self,
        unit_id: u8,
        kind: super::modbus::RegisterKind,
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
    /// only within the spans this map reads or writes (so gaps our own read plan spans are
    /// readable, anything else is an illegal address). For the server.
    pub fn is_readable(
        &self,
        unit_id: u8,
        kind: super::modbus::RegisterKind,
        start: u16,
        count: u16,
    ) -> bool {
        let (s, e) = (u32::from(start), u32::from(start) + u32::from(count));
        count > 0
            && (s..e).all(|a| {
                self.reads
                    .iter()
                    .chain(&self.writes)
                    .any(|r| r.contains(unit_id, kind, a))
            })
    }
}

/// The value a signal's raw registers carry: the word, or the engineering number (NaN for
/// the sentinel).
fn value_of(p: &Placed, raw: Raw) -> Value {
    if p.signal.is_word() {
        Value::Word(word_value(raw))
    } else {
        Value::Number(raw_to_engineering(raw, p.scale, p.offset, p.sentinel))
    }
}

fn read_raw(p: &Placed, src: Src<'_>) -> Option<Raw> {
    match src {
        Src::Words(w) => decode_raw(p.value_type, p.word_order, w),
        Src::Bits(b) if p.value_type == ValueType::Bool => b.first().map(|&v| Raw::Bool(v)),
        Src::Bits(_) => None,
    }
}

fn write_raw(raw: Raw, order: super::modbus::WordOrder, dst: Dst<'_>) -> bool {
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

/// `raw` into `p`'s registers (or bit) of `image` (the server's two encoders).
fn put(image: &mut RegisterImage, p: &Placed, raw: Raw) -> Result<(), EncodeError> {
    let dst = image
        .tables_mut(p.unit_id)
        .map(|t| t.dst(p.kind, p.address))
        .ok_or_else(|| not_in_image_enc(p))?;
    if write_raw(raw, p.word_order, dst) {
        Ok(())
    } else {
        Err(not_in_image_enc(p))
    }
}

fn scaled(p: &Placed, value: f64) -> Result<Raw, EncodeError> {
    engineering_to_raw(p.signal, p.value_type, p.scale, p.offset, value)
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

#[cfg(test)]
mod tests;
