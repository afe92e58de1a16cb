//! The Modbus TCP frames the daemon's client sends and accepts: an MBAP header (transaction
//! id, protocol id 0, length, unit id) and a PDU, encoded into and checked in place in
//! fixed-size buffers. Pure (no sockets, no clocks) and allocation-free, so that the
//! control cycle can run a request every millisecond without touching the heap; the session
//! ([`super::session`]) owns the socket and the two buffers.
//!
//! A response is taken only if it answers exactly the request that was sent: the same
//! transaction and unit id, the same function code (or its exception, `code | 0x80`), a
//! length field that matches the bytes that follow it, and the byte count, quantity or echo
//! the request asked for. Anything else is a [`FrameError`], and the session drops the
//! connection: a frame that does not fit cannot be trusted to end where it says.
//!
//! References: Modbus Application Protocol Specification V1.1b3 (function codes, PDU
//! layouts, exception responses) and Modbus Messaging on TCP/IP Implementation Guide
//! V1.0b (MBAP header).

use thiserror::Error;

use super::modbus::{Quantity, RegisterKind};

/// MBAP header: transaction id (2), protocol id (2), length (2), unit id (1).
pub const HEADER_LEN: usize = 7;
/// Largest PDU (function code + data) a Modbus TCP frame carries.
pub const MAX_PDU_LEN: usize = 253;
/// Largest frame (ADU): header + largest PDU.
pub const MAX_ADU_LEN: usize = HEADER_LEN + MAX_PDU_LEN;

/// One frame buffer, big enough for any request or response.
pub type Buffer = [u8; MAX_ADU_LEN];

/// A zeroed frame buffer.
pub const EMPTY: Buffer = [0; MAX_ADU_LEN];

pub const FC_READ_COILS: u8 = 0x01;
pub const FC_READ_DISCRETE_INPUTS: u8 = 0x02;
pub const FC_READ_HOLDING_REGISTERS: u8 = 0x03;
pub const FC_READ_INPUT_REGISTERS: u8 = 0x04;
pub const FC_WRITE_SINGLE_COIL: u8 = 0x05;
pub const FC_WRITE_SINGLE_REGISTER: u8 = 0x06;
pub const FC_WRITE_MULTIPLE_COILS: u8 = 0x0F;
pub const FC_WRITE_MULTIPLE_REGISTERS: u8 = 0x10;

/// Set in the function code of an exception response.
const EXCEPTION_BIT: u8 = 0x80;

/// A coil's ON value in FC 05 (request and echo).
const COIL_ON: u16 = 0xFF00;

/// The two MBAP fields the client chooses per request.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Header {
    pub transaction_id: u16,
    pub unit_id: u8,
}

/// A request of the function codes the client uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Request<'a> {
    /// FC 01 (coils), 02 (discrete inputs), 03 (holding), 04 (input registers).
    Read {
        kind: RegisterKind,
        start: u16,
        count: u16,
    },
    /// FC 05.
    WriteSingleCoil { address: u16, value: bool },
    /// FC 06.
    WriteSingleRegister { address: u16, value: u16 },
    /// FC 15.
    WriteMultipleCoils { start: u16, bits: &'a [bool] },
    /// FC 16.
    WriteMultipleRegisters { start: u16, words: &'a [u16] },
}

impl Request<'_> {
    /// The function code on the wire.
    pub fn function_code(&self) -> u8 {
        match self {
            Request::Read { kind, .. } => match kind {
                RegisterKind::Coil => FC_READ_COILS,
                RegisterKind::DiscreteInput => FC_READ_DISCRETE_INPUTS,
                RegisterKind::Holding => FC_READ_HOLDING_REGISTERS,
                RegisterKind::Input => FC_READ_INPUT_REGISTERS,
            },
            Request::WriteSingleCoil { .. } => FC_WRITE_SINGLE_COIL,
            Request::WriteSingleRegister { .. } => FC_WRITE_SINGLE_REGISTER,
            Request::WriteMultipleCoils { .. } => FC_WRITE_MULTIPLE_COILS,
            Request::WriteMultipleRegisters { .. } => FC_WRITE_MULTIPLE_REGISTERS,
        }
    }
}

/// What the answer to one encoded request must look like (kept by the caller between
/// sending and receiving; borrows nothing).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Expected {
    pub header: Header,
    pub function: u8,
    pub answer: Answer,
}

/// The body of a normal response to the request.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Answer {
    /// FC 03/04: a byte count of 2 per register, then the registers.
    Words(u16),
    /// FC 01/02: a byte count of ceil(n / 8), then the bits packed LSB first.
    Bits(u16),
    /// FC 05/06/15/16: these two words echoed (address, then value or quantity).
    Echo(u16, u16),
}

/// A frame that is not the answer to the request (or a request that cannot be framed).
/// The session reports each as a protocol error and drops the connection.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum FrameError {
    /// A request quantity outside the protocol's limits (the plan never builds one).
    #[error("function {function:#04x}: quantity {count} is outside 1..={max}")]
    Quantity {
        function: u8,
        count: usize,
        max: u16,
    },
    /// A request longer than the largest frame (the quantity limits rule it out).
    #[error("request of {len} bytes does not fit a Modbus TCP frame")]
    TooLong { len: usize },
    /// Fewer bytes than an MBAP header.
    #[error("frame of {got} bytes is shorter than the 7-byte MBAP header")]
    Truncated { got: usize },
    /// The protocol id is not 0 (Modbus).
    #[error("protocol id {got} is not 0 (Modbus)")]
    ProtocolId { got: u16 },
    /// The length field is outside 2..=254 (unit id + a PDU of 1..=253 bytes).
    #[error("MBAP length field {got} is outside 2..=254")]
    Length { got: u16 },
    /// The length field does not match the bytes that follow the header.
    #[error("MBAP length field says {declared} bytes after the header's length field, the frame has {present}")]
    LengthMismatch { declared: usize, present: usize },
    /// The answer belongs to another request.
    #[error("transaction id {got} answers no request in flight (sent {expected})")]
    TransactionId { expected: u16, got: u16 },
    /// The answer comes from another unit.
    #[error("unit id {got} in the answer, request went to unit {expected}")]
    UnitId { expected: u8, got: u8 },
    /// The answer is for another function.
    #[error("function code {got:#04x} in the answer, request was {expected:#04x}")]
    FunctionCode { expected: u8, got: u8 },
    /// The PDU is not as long as its function (and byte count) say.
    #[error("function {function:#04x}: PDU of {got} bytes, expected {expected}")]
    PduLength {
        function: u8,
        expected: usize,
        got: usize,
    },
    /// The byte count is not the one the requested quantity needs.
    #[error("byte count {got}, the {count} values requested need {expected}")]
    ByteCount {
        expected: usize,
        got: u8,
        count: u16,
    },
    /// More bytes arrived than the one frame owed for the one request in flight.
    #[error("{received} bytes received for one request, its answer frame has {frame}")]
    Trailing { frame: usize, received: usize },
    /// A write answered with another address, value or quantity than was sent.
    #[error("write not acknowledged as sent: answer echoes {got_address}/{got_value}, sent {address}/{value}")]
    Echo {
        address: u16,
        value: u16,
        got_address: u16,
        got_value: u16,
    },
}

/// A valid answer, borrowing the receive buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reply<'a> {
    /// FC 03/04: exactly the requested registers.
    Words(Words<'a>),
    /// FC 01/02: exactly the requested bits.
    Bits(Bits<'a>),
    /// FC 05/06/15/16, echoed as sent.
    Written,
    /// The server refused the request with this exception code (the connection is fine).
    Exception(u8),
}

/// Registers as they travel (big-endian byte pairs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Words<'a>(&'a [u8]);

impl<'a> Words<'a> {
    /// Number of registers.
    pub fn len(&self) -> usize {
        self.0.len() / 2
    }

    pub fn is_empty(&self) -> bool {
        self.0.len() < 2
    }

    /// The registers in order.
    pub fn iter(&self) -> impl Iterator<Item = u16> + 'a {
        self.0.chunks_exact(2).map(|c| match c {
            [hi, lo] => u16::from_be_bytes([*hi, *lo]),
            _ => 0,
        })
    }
}

/// Bits as they travel (packed, first bit in the LSB of the first byte).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Bits<'a> {
    bytes: &'a [u8],
    count: u16,
}

impl<'a> Bits<'a> {
    /// Number of bits (the requested quantity; the padding of the last byte is not one).
    pub fn len(&self) -> usize {
        usize::from(self.count)
    }

    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// The bits in order.
    pub fn iter(&self) -> impl Iterator<Item = bool> + 'a {
        let bytes = self.bytes;
        (0..usize::from(self.count))
            .map(move |i| bytes.get(i / 8).is_some_and(|b| (b >> (i % 8)) & 1 == 1))
    }
}

/// Appends big-endian bytes to a frame buffer without ever indexing past its end (the
/// position still counts what did not fit, so an overlong frame is seen by its length).
struct FrameAppender<'b> {
    buf: &'b mut [u8],
    pos: usize,
}

impl FrameAppender<'_> {
    fn u8(&mut self, v: u8) {
        if let Some(b) = self.buf.get_mut(self.pos) {
            *b = v;
        }
        self.pos += 1;
    }

    fn u16(&mut self, v: u16) {
        let [hi, lo] = v.to_be_bytes();
        self.u8(hi);
        self.u8(lo);
    }
}

/// The protocol's quantity rule ([`Quantity`], the simulated PLC applies the same),
/// refused as a framing error.
fn quantity(function: u8, count: usize, rule: Quantity) -> Result<u16, FrameError> {
    rule.check(count).ok_or(FrameError::Quantity {
        function,
        count,
        max: rule.max(),
    })
}

/// Bytes that carry `n` packed bits.
fn bit_bytes(n: u16) -> usize {
    usize::from(n).div_ceil(8)
}

/// Frames `request` into `buf`; returns the frame's length and what its answer must be.
/// Every request within the protocol's quantity limits fits [`MAX_ADU_LEN`].
pub fn encode_request(
    header: Header,
    request: &Request<'_>,
    buf: &mut Buffer,
) -> Result<(usize, Expected), FrameError> {
    let function = request.function_code();
    let mut w = FrameAppender {
        buf: &mut buf[..],
        pos: HEADER_LEN,
    };
    w.u8(function);
    let answer = match *request {
        Request::Read { kind, start, count } => {
            let count = quantity(function, usize::from(count), Quantity::read(kind))?;
            w.u16(start);
            w.u16(count);
            if kind.is_bit() {
                Answer::Bits(count)
            } else {
                Answer::Words(count)
            }
        }
        Request::WriteSingleCoil { address, value } => {
            let v = if value { COIL_ON } else { 0 };
            w.u16(address);
            w.u16(v);
            Answer::Echo(address, v)
        }
        Request::WriteSingleRegister { address, value } => {
            w.u16(address);
            w.u16(value);
            Answer::Echo(address, value)
        }
        Request::WriteMultipleCoils { start, bits } => {
            let count = quantity(function, bits.len(), Quantity::WriteBits)?;
            w.u16(start);
            w.u16(count);
            // At most 1968 bits: 246 bytes.
            w.u8(bit_bytes(count) as u8);
            for chunk in bits.chunks(8) {
                let byte = chunk
                    .iter()
                    .enumerate()
                    .fold(0u8, |acc, (i, &b)| acc | (u8::from(b) << i));
                w.u8(byte);
            }
            Answer::Echo(start, count)
        }
        Request::WriteMultipleRegisters { start, words } => {
            let count = quantity(function, words.len(), Quantity::WriteRegisters)?;
            w.u16(start);
            w.u16(count);
            // At most 123 registers: 246 bytes.
            w.u8((usize::from(count) * 2) as u8);
            for &word in words {
                w.u16(word);
            }
            Answer::Echo(start, count)
        }
    };
    let len = w.pos;
    if len > MAX_ADU_LEN {
        return Err(FrameError::TooLong { len });
    }
    // unit id + PDU; at most 1 + 253.
    let length_field = (len - HEADER_LEN + 1) as u16;
    let mut h = FrameAppender {
        buf: &mut buf[..],
        pos: 0,
    };
    h.u16(header.transaction_id);
    h.u16(0);
    h.u16(length_field);
    h.u8(header.unit_id);
    Ok((
        len,
        Expected {
            header,
            function,
            answer,
        },
    ))
}

fn be16(bytes: &[u8], at: usize) -> u16 {
    match bytes.get(at..at + 2) {
        Some([hi, lo]) => u16::from_be_bytes([*hi, *lo]),
        _ => 0,
    }
}

/// Checks an MBAP header as it arrives and returns how many PDU bytes follow it: the
/// receiver reads exactly that many (at most [`MAX_PDU_LEN`]), or gives up on the frame.
pub fn pdu_len(header: &[u8]) -> Result<usize, FrameError> {
    if header.len() < HEADER_LEN {
        return Err(FrameError::Truncated { got: header.len() });
    }
    let protocol = be16(header, 2);
    if protocol != 0 {
        return Err(FrameError::ProtocolId { got: protocol });
    }
    let length = be16(header, 4);
    if !(2..=(MAX_PDU_LEN as u16 + 1)).contains(&length) {
        return Err(FrameError::Length { got: length });
    }
    Ok(usize::from(length) - 1)
}

/// Checks one whole received frame against the request it must answer. Total: any bytes
/// give an answer or a [`FrameError`], never a panic.
pub fn decode_response<'a>(adu: &'a [u8], expected: &Expected) -> Result<Reply<'a>, FrameError> {
    let pdu_bytes = pdu_len(adu)?;
    let pdu = adu.get(HEADER_LEN..).unwrap_or(&[]);
    if pdu.len() != pdu_bytes {
        return Err(FrameError::LengthMismatch {
            declared: pdu_bytes + 1,
            present: adu.len() - (HEADER_LEN - 1),
        });
    }
    let tid = be16(adu, 0);
    if tid != expected.header.transaction_id {
        return Err(FrameError::TransactionId {
            expected: expected.header.transaction_id,
            got: tid,
        });
    }
    let unit = adu.get(6).copied().unwrap_or(0);
    if unit != expected.header.unit_id {
        return Err(FrameError::UnitId {
            expected: expected.header.unit_id,
            got: unit,
        });
    }
    let function = expected.function;
    let got = pdu.first().copied().unwrap_or(0);
    let pdu_length = |expected: usize| -> Result<(), FrameError> {
        if pdu.len() == expected {
            Ok(())
        } else {
            Err(FrameError::PduLength {
                function: got,
                expected,
                got: pdu.len(),
            })
        }
    };
    if got == function | EXCEPTION_BIT {
        pdu_length(2)?;
        return Ok(Reply::Exception(pdu.get(1).copied().unwrap_or(0)));
    }
    if got != function {
        return Err(FrameError::FunctionCode {
            expected: function,
            got,
        });
    }
    match expected.answer {
        Answer::Words(count) | Answer::Bits(count) => {
            let Some(&byte_count) = pdu.get(1) else {
                return Err(FrameError::PduLength {
                    function,
                    expected: 2,
                    got: pdu.len(),
                });
            };
            pdu_length(2 + usize::from(byte_count))?;
            let data = pdu.get(2..).unwrap_or(&[]);
            let (need, reply) = match expected.answer {
                Answer::Bits(_) => (bit_bytes(count), Reply::Bits(Bits { bytes: data, count })),
                _ => (usize::from(count) * 2, Reply::Words(Words(data))),
            };
            if usize::from(byte_count) != need {
                return Err(FrameError::ByteCount {
                    expected: need,
                    got: byte_count,
                    count,
                });
            }
            Ok(reply)
        }
        Answer::Echo(address, value) => {
            pdu_length(5)?;
            let (got_address, got_value) = (be16(pdu, 1), be16(pdu, 3));
            if (got_address, got_value) != (address, value) {
                return Err(FrameError::Echo {
                    address,
                    value,
                    got_address,
                    got_value,
                });
            }
            Ok(Reply::Written)
        }
    }
}

#[cfg(test)]
mod tests;
