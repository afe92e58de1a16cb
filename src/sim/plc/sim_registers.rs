//! The simulator's own registers, beside the PLC register map: an operator panel (holding
//! registers a test or a person at the "PLC" may write) and a truth block (input registers
//! with what really happens, for tests and the demo; a real PLC has no such thing).
//!
//! Both live on the map's default unit id. Offsets from `[sim] panel_address` (default
//! 200, holding) and `[sim] truth_address` (default 300, input registers):
//!
//! | panel | type | meaning |
//! |---|---|---|
//! | +0 | u16 | PLC control word published on the map's `control_word` (bit0 enable request, bit1 shadow-only request) |
//! | +1 | u16 | fault injection bits, see [`faults`] |
//!
//! | truth | type | meaning | unit |
//! |---|---|---|---|
//! | +0 | f32 | crane time | s |
//! | +2 | f32 | true sway angle of the cable | rad |
//! | +4 | f32 | true payload lateral offset from the trolley, x - u | m |
//! | +6 | f32 | trolley acceleration the drive applied over the last step | m/s^2 |
//! | +8 | f32 | acceleration command the PLC gives the drive (daemon's or operator's) | m/s^2 |
//! | +10 | f32 | true suspended mass | kg |
//! | +12 | f32 | operator reference position (the demand through an ideal drive) | m |
//! | +14 | u16 | drive source: 0 operator, 1 daemon | |
//! | +15 | u16 | fallback reasons (bits of [`super::plc_logic::fallback`]; 0 = daemon drives) | |
//! | +16 | u16 | watchdog trips (saturating) | |
//! | +17 | u16 | operator -> daemon handovers (saturating) | |
//! | +18 | u16 | physics steps slipped against the wall clock (saturating) | |
//! | +19 | f32 | true clearance of the load to the ship profile (path scenarios; NaN otherwise) | m |
//!
//! f32 values are ABCD (high word first), like the default map.

use crate::plc::map::Placed;
use crate::plc::value::u32_to_wire;
use crate::plc::{Direction, RegisterKind, WordOrder};

use super::error::SimError;

/// Registers of the operator panel.
pub const PANEL_LEN: u16 = 2;
/// Registers of the truth block.
pub const TRUTH_LEN: u16 = 21;

/// Fault-injection bits (panel +1).
pub mod faults {
    /// The PLC heartbeat stops counting (a PLC whose program hangs).
    pub const FREEZE_HEARTBEAT: u16 = 1 << 0;
    /// The sway register reads "no value" (NaN, or the map's sentinel).
    pub const SENSOR_ABSENT: u16 = 1 << 1;
    /// No PLC -> daemon register is refreshed (stale inputs, heartbeat frozen too).
    pub const FREEZE_INPUTS: u16 = 1 << 2;
    /// The cable-length register reads NaN (or the map's sentinel).
    pub const CABLE_NAN: u16 = 1 << 3;
}

/// What the truth block carries.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TruthRegisters {
    pub time: f64,
    pub sway_angle: f64,
    pub lateral_offset: f64,
    pub applied_acceleration: f64,
    pub drive_command: f64,
    pub mass: f64,
    pub operator_position: f64,
    pub drive_source: u16,
    pub fallback_reasons: u16,
    pub watchdog_trips: u64,
    pub handovers: u64,
    pub slipped_steps: u64,
    /// True clearance to the profile [m] (NaN without a `[path]` scenario).
    pub clearance: f64,
}

fn f32_words(v: f64) -> [u16; 2] {
    u32_to_wire((v as f32).to_bits(), WordOrder::Abcd)
}

fn sat(v: u64) -> u16 {
    u16::try_from(v).unwrap_or(u16::MAX)
}

impl TruthRegisters {
    /// The block's registers, first register first.
    pub fn to_words(&self) -> [u16; TRUTH_LEN as usize] {
        let mut w = [0u16; TRUTH_LEN as usize];
        let floats = [
            self.time,
            self.sway_angle,
            self.lateral_offset,
            self.applied_acceleration,
            self.drive_command,
            self.mass,
            self.operator_position,
        ];
        for (pair, v) in w.chunks_exact_mut(2).zip(floats) {
            pair.copy_from_slice(&f32_words(v));
        }
        let words = [
            self.drive_source,
            self.fallback_reasons,
            sat(self.watchdog_trips),
            sat(self.handovers),
            sat(self.slipped_steps),
        ];
        if let Some(tail) = w.get_mut(14..19) {
            tail.copy_from_slice(&words);
        }
        if let Some(pair) = w.get_mut(19..21) {
            pair.copy_from_slice(&f32_words(self.clearance));
        }
        w
    }
}

/// A half-open address range of one table of one unit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Range {
    pub unit_id: u8,
    pub kind: RegisterKind,
    /// First address.
    pub start: u32,
    /// One past the last address.
    pub end: u32,
}

impl Range {
    fn contains(&self, unit_id: u8, kind: RegisterKind, address: u32) -> bool {
        self.unit_id == unit_id && self.kind == kind && self.start <= address && address < self.end
    }

    fn overlaps(&self, other: &Range) -> bool {
        self.unit_id == other.unit_id
            && self.kind == other.kind
            && self.start < other.end
            && other.start < self.end
    }

    fn of(p: &Placed) -> Range {
        Range {
            unit_id: p.unit_id,
            kind: p.kind,
            start: u32::from(p.address),
            end: p.last() + 1,
        }
    }
}

/// Which addresses the simulated PLC answers, and which a client may write.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// The map's default unit: home of the panel and the truth block.
    pub unit_id: u8,
    pub panel: Range,
    pub truth: Range,
    readable: Vec<Range>,
    writable: Vec<Range>,
    units: Vec<u8>,
}

impl Layout {
    /// The layout for a validated map's signals (`placed`) and the read blocks of its
    /// plan (`read_blocks`, which may span gaps the map allows reads across).
    pub fn new(
        unit_id: u8,
        placed: &[Placed],
        read_blocks: &[Range],
        panel_address: u16,
        truth_address: u16,
    ) -> Result<Self, SimError> {
        let block = |key: &str, kind, start: u16, len: u16| {
            let end = u32::from(start) + u32::from(len);
            if end > 1 << 16 {
                return Err(SimError::Setting {
                    key: format!("sim.{key}"),
                    message: format!(
                        "{start} + {len} registers runs past address 65535; use at most {}",
                        (1u32 << 16) - u32::from(len)
                    ),
                });
            }
            let r = Range {
                unit_id,
                kind,
                start: u32::from(start),
                end,
            };
            if let Some(p) = placed.iter().find(|p| Range::of(p).overlaps(&r)) {
                return Err(SimError::Setting {
                    key: format!("sim.{key}"),
                    message: format!(
                        "{kind} registers {start}..{end} (unit {unit_id}) overlap plc.map.{} at {}; move the sim block",
                        p.signal, p.address
                    ),
                });
            }
            Ok(r)
        };
        let panel = block(
            "panel_address",
            RegisterKind::Holding,
            panel_address,
            PANEL_LEN,
        )?;
        let truth = block(
            "truth_address",
            RegisterKind::Input,
            truth_address,
            TRUTH_LEN,
        )?;
        let mut readable: Vec<Range> = read_blocks.to_vec();
        readable.extend(placed.iter().map(Range::of));
        readable.extend([panel, truth]);
        let mut writable: Vec<Range> = placed
            .iter()
            .filter(|p| p.signal.direction() == Direction::Output)
            .map(Range::of)
            .collect();
        writable.push(panel);
        let mut units: Vec<u8> = placed.iter().map(|p| p.unit_id).collect();
        units.push(unit_id);
        units.sort_unstable();
        units.dedup();
        Ok(Self {
            unit_id,
            panel,
            truth,
            readable,
            writable,
            units,
        })
    }

    /// Also answers reads of `range` (the path scenario's profile block).
    pub fn add_readable(&mut self, range: Range) {
        if !self.units.contains(&range.unit_id) {
            self.units.push(range.unit_id);
            self.units.sort_unstable();
        }
        self.readable.push(range);
    }

    /// Whether the simulated PLC has tables for this unit id.
    pub fn serves_unit(&self, unit_id: u8) -> bool {
        self.units.contains(&unit_id)
    }

    /// Unit ids served.
    pub fn units(&self) -> &[u8] {
        &self.units
    }

    fn all_in(ranges: &[Range], unit_id: u8, kind: RegisterKind, start: u16, count: u16) -> bool {
        let s = u32::from(start);
        let e = s + u32::from(count);
        count > 0
            && e <= 1 << 16
            && (s..e).all(|a| ranges.iter().any(|r| r.contains(unit_id, kind, a)))
    }

    /// Whether every address of the request is one the PLC answers.
    pub fn is_readable(&self, unit_id: u8, kind: RegisterKind, start: u16, count: u16) -> bool {
        Self::all_in(&self.readable, unit_id, kind, start, count)
    }

    /// Whether every address of the request is a daemon output or a panel register.
    pub fn is_writable(&self, unit_id: u8, kind: RegisterKind, start: u16, count: u16) -> bool {
        Self::all_in(&self.writable, unit_id, kind, start, count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plc::value::u32_from_wire;
    use crate::plc::{IoPlan, RegisterMap};

    fn layout(panel: u16, truth: u16) -> Result<Layout, SimError> {
        let map = RegisterMap::default();
        let plan = IoPlan::new(&map).unwrap();
        Layout::new(1, plan.placed(), &[], panel, truth)
    }

    #[test]
    fn default_layout_answers_the_map_and_the_sim_blocks() {
        let l = layout(200, 300).unwrap();
        use RegisterKind::*;
        assert!(l.is_readable(1, Holding, 0, 22));
        assert!(l.is_readable(1, Holding, 100, 8));
        assert!(!l.is_readable(1, Holding, 0, 23));
        assert!(!l.is_readable(1, Holding, 22, 1));
        assert!(l.is_readable(1, Holding, 200, 2));
        assert!(!l.is_readable(1, Holding, 200, 3));
        assert!(l.is_readable(1, Input, 300, TRUTH_LEN));
        assert!(!l.is_readable(1, Input, 300, TRUTH_LEN + 1));
        assert!(!l.is_readable(1, Input, 0, 1));
        assert!(!l.is_readable(1, Holding, 65535, 2));
        assert!(!l.is_readable(1, Holding, 0, 0));
        assert!(!l.is_readable(2, Holding, 0, 1));
        assert!(l.is_writable(1, Holding, 100, 8));
        assert!(l.is_writable(1, Holding, 106, 1));
        assert!(l.is_writable(1, Holding, 200, 2));
        assert!(!l.is_writable(1, Holding, 13, 1));
        assert!(!l.is_writable(1, Holding, 99, 2));
        assert!(!l.is_writable(1, Input, 300, 1));
        assert!(l.serves_unit(1) && !l.serves_unit(2));
    }

    #[test]
    fn sim_blocks_may_not_overlap_the_map_or_run_off_the_end() {
        let e = layout(12, 300).unwrap_err().to_string();
        assert!(e.starts_with("sim.panel_address"), "{e}");
        assert!(e.contains("plc.map.plc_heartbeat"), "{e}");
        let e = layout(200, 65530).unwrap_err().to_string();
        assert!(e.starts_with("sim.truth_address"), "{e}");
        // Input registers 0.. are free in the default map (it uses holding registers).
        assert!(layout(200, 0).is_ok());
    }

    #[test]
    fn truth_words_are_abcd_floats_then_words() {
        let t = TruthRegisters {
            time: 12.5,
            sway_angle: -0.02,
            drive_source: 1,
            fallback_reasons: 0,
            watchdog_trips: 70_000,
            handovers: 3,
            ..TruthRegisters::default()
        };
        let w = t.to_words();
        assert_eq!(
            f32::from_bits(u32_from_wire([w[0], w[1]], WordOrder::Abcd)),
            12.5
        );
        assert_eq!(
            f32::from_bits(u32_from_wire([w[2], w[3]], WordOrder::Abcd)),
            -0.02
        );
        assert_eq!(&w[14..19], &[1, 0, u16::MAX, 3, 0]);
    }
}
