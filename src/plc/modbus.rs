//! The Modbus data model as this crate uses it: the four register tables, the raw value
//! types a signal may be stored as, the byte/word orders of multi-register values, and the
//! protocol's per-request limits. Shared by the register map, the plans, the client
//! session and the simulated PLC's server.

use std::fmt;

use serde::{Deserialize, Serialize};

/// Largest number of registers one read request (FC 03/04) may ask for.
pub const MAX_READ_REGISTERS: u16 = 125;
/// Largest number of bits one read request (FC 01/02) may ask for.
pub const MAX_READ_BITS: u16 = 2000;
/// Largest number of registers one write-multiple request (FC 16) may carry.
pub const MAX_WRITE_REGISTERS: u16 = 123;
/// Largest number of coils one write-multiple request (FC 15) may carry.
pub const MAX_WRITE_BITS: u16 = 1968;
/// Largest number of registers the write half of one read/write-multiple request (FC 23)
/// may carry (Modbus application protocol, 6.17).
pub const MAX_RW_WRITE_REGISTERS: u16 = 121;

/// What a request's quantity field counts, each with its limit (the `MAX_*` above): the
/// one table of the protocol's quantity rule, applied by both ends, the client's framing
/// (`frame.rs`: a framing error) and the simulated PLC's answers (`sim::plc::requests`:
/// exception 03, illegal data value).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Bits one read asks for (FC 01/02).
    ReadBits,
    /// Registers one read asks for (FC 03/04, and the read half of FC 23).
    ReadRegisters,
    /// Coils one write-multiple carries (FC 15).
    WriteBits,
    /// Registers one write-multiple carries (FC 16).
    WriteRegisters,
    /// Registers the write half of one read/write-multiple carries (FC 23).
    ReadWriteRegisters,
}

impl Quantity {
    /// The quantity of a read of `kind`: bits for coils and discrete inputs, else registers.
    pub fn read(kind: RegisterKind) -> Self {
        if kind.is_bit() {
            Quantity::ReadBits
        } else {
            Quantity::ReadRegisters
        }
    }

    /// The most items one request may carry.
    pub const fn max(self) -> u16 {
        match self {
            Quantity::ReadBits => MAX_READ_BITS,
            Quantity::ReadRegisters => MAX_READ_REGISTERS,
            Quantity::WriteBits => MAX_WRITE_BITS,
            Quantity::WriteRegisters => MAX_WRITE_REGISTERS,
            Quantity::ReadWriteRegisters => MAX_RW_WRITE_REGISTERS,
        }
    }

    /// The protocol's rule: a request carries 1 ..= [`Quantity::max`] items; `count` as
    /// the request's u16 field, or `None` for 0 or more.
    pub fn check(self, count: usize) -> Option<u16> {
        u16::try_from(count)
            .ok()
            .filter(|q| (1..=self.max()).contains(q))
    }
}

/// The four tables of the Modbus data model.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize, Default,
)]
#[serde(rename_all = "snake_case")]
pub enum RegisterKind {
    /// Holding registers (16-bit, read/write; FC 03, 06, 16).
    #[default]
    Holding,
    /// Input registers (16-bit, read-only; FC 04).
    Input,
    /// Coils (1 bit, read/write; FC 01, 05, 15).
    Coil,
    /// Discrete inputs (1 bit, read-only; FC 02).
    DiscreteInput,
}

impl RegisterKind {
    /// Coils and discrete inputs hold single bits.
    pub fn is_bit(self) -> bool {
        matches!(self, RegisterKind::Coil | RegisterKind::DiscreteInput)
    }

    /// Whether a Modbus client can write this kind.
    pub fn is_writable(self) -> bool {
        matches!(self, RegisterKind::Holding | RegisterKind::Coil)
    }

    /// The settings spelling.
    pub fn name(self) -> &'static str {
        match self {
            RegisterKind::Holding => "holding",
            RegisterKind::Input => "input",
            RegisterKind::Coil => "coil",
            RegisterKind::DiscreteInput => "discrete_input",
        }
    }
}

impl fmt::Display for RegisterKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The raw type a signal is stored as.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ValueType {
    U16,
    I16,
    U32,
    I32,
    F32,
    /// One coil or discrete input.
    Bool,
}

impl ValueType {
    /// Registers (or bits, for `Bool`) the value occupies.
    pub fn width(self) -> u16 {
        match self {
            ValueType::U32 | ValueType::I32 | ValueType::F32 => 2,
            ValueType::U16 | ValueType::I16 | ValueType::Bool => 1,
        }
    }

    /// The settings spelling.
    pub fn name(self) -> &'static str {
        match self {
            ValueType::U16 => "u16",
            ValueType::I16 => "i16",
            ValueType::U32 => "u32",
            ValueType::I32 => "i32",
            ValueType::F32 => "f32",
            ValueType::Bool => "bool",
        }
    }
}

impl fmt::Display for ValueType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Byte order on the wire, named as libmodbus names its float accessors
/// (`modbus_get_float_abcd` etc.): the letters are the bytes of the value from most to
/// least significant, in the order they travel. For 16-bit types only the byte swap
/// matters: `abcd`/`cdab` send `AB`, `badc`/`dcba` send `BA`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum WordOrder {
    /// Big-endian: high word first, high byte first (Modbus's natural order).
    #[default]
    #[serde(alias = "ABCD")]
    Abcd,
    /// Word swap: low word first, bytes big-endian within each word.
    #[serde(alias = "CDAB")]
    Cdab,
    /// Byte swap: high word first, bytes swapped within each word.
    #[serde(alias = "BADC")]
    Badc,
    /// Little-endian: low word first, bytes swapped within each word.
    #[serde(alias = "DCBA")]
    Dcba,
}

impl WordOrder {
    /// All four orders (for tests and docs).
    pub const ALL: [WordOrder; 4] = [
        WordOrder::Abcd,
        WordOrder::Cdab,
        WordOrder::Badc,
        WordOrder::Dcba,
    ];

    /// Whether the low word travels first.
    pub fn words_swapped(self) -> bool {
        matches!(self, WordOrder::Cdab | WordOrder::Dcba)
    }

    /// Whether the two bytes of each register are swapped.
    pub fn bytes_swapped(self) -> bool {
        matches!(self, WordOrder::Badc | WordOrder::Dcba)
    }
}

impl fmt::Display for WordOrder {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            WordOrder::Abcd => "abcd",
            WordOrder::Cdab => "cdab",
            WordOrder::Badc => "badc",
            WordOrder::Dcba => "dcba",
        })
    }
}

/// A run of registers (or bits) of one table of one unit: one read request, or the
/// address range one write-multiple request covers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Span {
    pub unit_id: u8,
    /// Any of the four kinds (FC 03, 04, 01, 02 to read; holding or coil to write).
    pub kind: RegisterKind,
    pub start: u16,
    /// Registers or bits; within the limits above for the direction.
    pub count: u16,
}

impl Span {
    /// Whether `address` of `kind` on `unit_id` falls inside.
    pub fn contains(&self, unit_id: u8, kind: RegisterKind, address: u32) -> bool {
        self.unit_id == unit_id
            && self.kind == kind
            && u32::from(self.start) <= address
            && address < u32::from(self.start) + u32::from(self.count)
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_quantity_rule_is_one_to_max() {
        let r = Quantity::ReadRegisters;
        assert_eq!(r.check(0), None);
        assert_eq!(r.check(1), Some(1));
        assert_eq!(r.check(125), Some(125));
        assert_eq!(r.check(126), None);
        assert_eq!(Quantity::ReadBits.check(usize::MAX), None);
        assert_eq!(Quantity::ReadBits.check(65_536), None);
    }

    /// The limits of the Modbus application protocol (V1.1b3, 6.1-6.17), by what is counted.
    #[test]
    fn the_limits_are_the_protocols() {
        let limits = [
            (Quantity::ReadBits, 2000),
            (Quantity::ReadRegisters, 125),
            (Quantity::WriteBits, 1968),
            (Quantity::WriteRegisters, 123),
            (Quantity::ReadWriteRegisters, 121),
        ];
        for (q, max) in limits {
            assert_eq!(q.max(), max, "{q:?}");
            assert_eq!(q.check(usize::from(max)), Some(max), "{q:?}");
            assert_eq!(q.check(usize::from(max) + 1), None, "{q:?}");
        }
        assert_eq!(Quantity::read(RegisterKind::Coil), Quantity::ReadBits);
        assert_eq!(
            Quantity::read(RegisterKind::DiscreteInput),
            Quantity::ReadBits
        );
        assert_eq!(
            Quantity::read(RegisterKind::Holding),
            Quantity::ReadRegisters
        );
        assert_eq!(Quantity::read(RegisterKind::Input), Quantity::ReadRegisters);
    }
}
