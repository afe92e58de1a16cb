//! The register image: full Modbus tables per unit id, as a server (the simulated PLC, the
//! deterministic harness) holds them. Reads and writes are bounds-checked and say `None` /
//! `false` instead of panicking on an address outside the table.

use std::collections::BTreeMap;

use super::modbus::{Block, RegisterKind, Span, WriteBlock};

/// The registers (or bits) from one address to the end of its table.
#[derive(Clone, Copy)]
pub(crate) enum Src<'a> {
    Words(&'a [u16]),
    Bits(&'a [bool]),
}

/// Where one signal's registers go when encoded.
pub(crate) enum Dst<'a> {
    Words(&'a mut [u16]),
    Bits(&'a mut [bool]),
}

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

    pub(crate) fn src(&self, kind: RegisterKind, address: u16) -> Src<'_> {
        let a = usize::from(address);
        match kind {
            RegisterKind::Holding => Src::Words(self.holding.get(a..).unwrap_or(&[])),
            RegisterKind::Input => Src::Words(self.input.get(a..).unwrap_or(&[])),
            RegisterKind::Coil => Src::Bits(self.coils.get(a..).unwrap_or(&[])),
            RegisterKind::DiscreteInput => Src::Bits(self.discretes.get(a..).unwrap_or(&[])),
        }
    }

    pub(crate) fn dst(&mut self, kind: RegisterKind, address: u16) -> Dst<'_> {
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
    pub fn read(&self, req: &Span) -> Option<Block> {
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
