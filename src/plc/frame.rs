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

use super::modbus::{
    quantity_within, RegisterKind, MAX_READ_BITS, MAX_READ_REGISTERS, MAX_WRITE_BITS,
    MAX_WRITE_REGISTERS,
};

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

/// Appends to a buffer without ever indexing past its end.
struct Writer<'b> {
    buf: &'b mut [u8],
    pos: usize,
}

impl Writer<'_> {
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

fn quantity(function: u8, count: usize, max: u16) -> Result<u16, FrameError> {
    quantity_within(count, max).ok_or(FrameError::Quantity {
        function,
        count,
        max,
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
    let mut w = Writer {
        buf: &mut buf[..],
        pos: HEADER_LEN,
    };
    w.u8(function);
    let answer = match *request {
        Request::Read { kind, start, count } => {
            let max = if kind.is_bit() {
                MAX_READ_BITS
            } else {
                MAX_READ_REGISTERS
            };
            let count = quantity(function, usize::from(count), max)?;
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
            let count = quantity(function, bits.len(), MAX_WRITE_BITS)?;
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
            let count = quantity(function, words.len(), MAX_WRITE_REGISTERS)?;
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
    let mut h = Writer {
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
mod tests {
    //! Byte vectors from the Modbus Application Protocol Specification V1.1b3 (section 6,
    //! the "example of a request and response" of each function code), framed with the MBAP
    //! header of the Messaging on TCP/IP Implementation Guide.
    use super::*;

    const H: Header = Header {
        transaction_id: 0x1234,
        unit_id: 0x11,
    };

    /// The MBAP header for a PDU of `pdu` bytes, then the PDU.
    fn adu(h: Header, pdu: &[u8]) -> Vec<u8> {
        let mut v = h.transaction_id.to_be_bytes().to_vec();
        v.extend_from_slice(&[0, 0]);
        v.extend_from_slice(&((pdu.len() + 1) as u16).to_be_bytes());
        v.push(h.unit_id);
        v.extend_from_slice(pdu);
        v
    }

    fn encode(req: &Request<'_>) -> (Vec<u8>, Expected) {
        let mut buf = EMPTY;
        let (n, e) = encode_request(H, req, &mut buf).unwrap();
        (buf[..n].to_vec(), e)
    }

    #[test]
    fn spec_examples_encode_byte_for_byte() {
        let cases: [(Request<'_>, &[u8]); 8] = [
            (
                Request::Read {
                    kind: RegisterKind::Coil,
                    start: 19,
                    count: 19,
                },
                &[0x01, 0x00, 0x13, 0x00, 0x13],
            ),
            (
                Request::Read {
                    kind: RegisterKind::DiscreteInput,
                    start: 196,
                    count: 22,
                },
                &[0x02, 0x00, 0xC4, 0x00, 0x16],
            ),
            (
                Request::Read {
                    kind: RegisterKind::Holding,
                    start: 107,
                    count: 3,
                },
                &[0x03, 0x00, 0x6B, 0x00, 0x03],
            ),
            (
                Request::Read {
                    kind: RegisterKind::Input,
                    start: 8,
                    count: 1,
                },
                &[0x04, 0x00, 0x08, 0x00, 0x01],
            ),
            (
                Request::WriteSingleCoil {
                    address: 172,
                    value: true,
                },
                &[0x05, 0x00, 0xAC, 0xFF, 0x00],
            ),
            (
                Request::WriteSingleRegister {
                    address: 1,
                    value: 3,
                },
                &[0x06, 0x00, 0x01, 0x00, 0x03],
            ),
            (
                // Coils 20..29 = 1011 0011 10 (spec 6.11: bytes CD 01)
                Request::WriteMultipleCoils {
                    start: 19,
                    bits: &[
                        true, false, true, true, false, false, true, true, true, false,
                    ],
                },
                &[0x0F, 0x00, 0x13, 0x00, 0x0A, 0x02, 0xCD, 0x01],
            ),
            (
                Request::WriteMultipleRegisters {
                    start: 1,
                    words: &[0x000A, 0x0102],
                },
                &[0x10, 0x00, 0x01, 0x00, 0x02, 0x04, 0x00, 0x0A, 0x01, 0x02],
            ),
        ];
        for (req, pdu) in cases {
            let (bytes, _) = encode(&req);
            assert_eq!(bytes, adu(H, pdu), "{req:?}");
            assert_eq!(pdu_len(&bytes), Ok(pdu.len()));
        }
    }

    #[test]
    fn spec_example_responses_decode() {
        // FC 03: registers 108..110 = 555, 0, 100.
        let (_, e) = encode(&Request::Read {
            kind: RegisterKind::Holding,
            start: 107,
            count: 3,
        });
        let frame = adu(H, &[0x03, 0x06, 0x02, 0x2B, 0x00, 0x00, 0x00, 0x64]);
        let Ok(Reply::Words(w)) = decode_response(&frame, &e) else {
            panic!("{:?}", decode_response(&frame, &e));
        };
        assert_eq!(w.iter().collect::<Vec<_>>(), [555, 0, 100]);
        assert_eq!(w.len(), 3);

        // FC 04: register 9 = 10.
        let (_, e) = encode(&Request::Read {
            kind: RegisterKind::Input,
            start: 8,
            count: 1,
        });
        let frame = adu(H, &[0x04, 0x02, 0x00, 0x0A]);
        assert!(matches!(decode_response(&frame, &e), Ok(Reply::Words(w)) if w.iter().eq([10])));

        // FC 01: coils 20..38 = CD 6B 05 (19 bits, the last byte padded).
        let (_, e) = encode(&Request::Read {
            kind: RegisterKind::Coil,
            start: 19,
            count: 19,
        });
        let frame = adu(H, &[0x01, 0x03, 0xCD, 0x6B, 0x05]);
        let Ok(Reply::Bits(b)) = decode_response(&frame, &e) else {
            panic!()
        };
        let bits: String = b.iter().map(|x| if x { '1' } else { '0' }).collect();
        // LSB first: CD = 1011 0011, 6B = 1101 0110, 05 = 101.
        assert_eq!(bits, "1011001111010110101");
        assert_eq!(b.len(), 19);

        // FC 02: inputs 197..218 = AC DB 35 (22 bits).
        let (_, e) = encode(&Request::Read {
            kind: RegisterKind::DiscreteInput,
            start: 196,
            count: 22,
        });
        let frame = adu(H, &[0x02, 0x03, 0xAC, 0xDB, 0x35]);
        assert!(matches!(decode_response(&frame, &e), Ok(Reply::Bits(b)) if b.len() == 22));

        // Writes are answered by their echo.
        for (req, pdu) in [
            (
                Request::WriteSingleCoil {
                    address: 172,
                    value: true,
                },
                &[0x05u8, 0x00, 0xAC, 0xFF, 0x00][..],
            ),
            (
                Request::WriteSingleRegister {
                    address: 1,
                    value: 3,
                },
                &[0x06, 0x00, 0x01, 0x00, 0x03][..],
            ),
            (
                Request::WriteMultipleCoils {
                    start: 19,
                    bits: &[true; 10],
                },
                &[0x0F, 0x00, 0x13, 0x00, 0x0A][..],
            ),
            (
                Request::WriteMultipleRegisters {
                    start: 1,
                    words: &[10, 258],
                },
                &[0x10, 0x00, 0x01, 0x00, 0x02][..],
            ),
        ] {
            let (_, e) = encode(&req);
            assert_eq!(
                decode_response(&adu(H, pdu), &e),
                Ok(Reply::Written),
                "{req:?}"
            );
        }
    }

    #[test]
    fn exception_responses_are_replies_with_their_code() {
        // Spec section 7: read input registers refused with 02 (illegal data address).
        let (_, e) = encode(&Request::Read {
            kind: RegisterKind::Input,
            start: 0x04A1,
            count: 1,
        });
        assert_eq!(
            decode_response(&adu(H, &[0x84, 0x02]), &e),
            Ok(Reply::Exception(2))
        );
        let (_, e) = encode(&Request::WriteMultipleRegisters {
            start: 100,
            words: &[1, 2],
        });
        assert_eq!(
            decode_response(&adu(H, &[0x90, 0x04]), &e),
            Ok(Reply::Exception(4))
        );
        // An exception for another function is not ours.
        assert_eq!(
            decode_response(&adu(H, &[0x83, 0x02]), &e),
            Err(FrameError::FunctionCode {
                expected: 0x10,
                got: 0x83
            })
        );
        // An exception frame without its code (or with extra bytes).
        assert!(matches!(
            decode_response(&adu(H, &[0x90]), &e),
            Err(FrameError::PduLength {
                expected: 2,
                got: 1,
                ..
            })
        ));
        assert!(matches!(
            decode_response(&adu(H, &[0x90, 0x02, 0x00]), &e),
            Err(FrameError::PduLength {
                expected: 2,
                got: 3,
                ..
            })
        ));
    }

    fn read3() -> Expected {
        encode(&Request::Read {
            kind: RegisterKind::Holding,
            start: 107,
            count: 3,
        })
        .1
    }

    const GOOD: [u8; 8] = [0x03, 0x06, 0x02, 0x2B, 0x00, 0x00, 0x00, 0x64];

    #[test]
    fn another_transaction_or_unit_is_refused() {
        let e = read3();
        let other = Header {
            transaction_id: 0x1235,
            ..H
        };
        assert_eq!(
            decode_response(&adu(other, &GOOD), &e),
            Err(FrameError::TransactionId {
                expected: 0x1234,
                got: 0x1235
            })
        );
        let other = Header { unit_id: 1, ..H };
        assert_eq!(
            decode_response(&adu(other, &GOOD), &e),
            Err(FrameError::UnitId {
                expected: 0x11,
                got: 1
            })
        );
        let mut frame = adu(H, &GOOD);
        frame[3] = 1;
        assert_eq!(
            decode_response(&frame, &e),
            Err(FrameError::ProtocolId { got: 1 })
        );
    }

    #[test]
    fn another_function_code_is_refused() {
        let e = read3();
        let mut pdu = GOOD;
        pdu[0] = 0x04;
        assert_eq!(
            decode_response(&adu(H, &pdu), &e),
            Err(FrameError::FunctionCode {
                expected: 3,
                got: 4
            })
        );
        let (_, w) = encode(&Request::WriteMultipleRegisters {
            start: 1,
            words: &[10, 258],
        });
        assert_eq!(
            decode_response(&adu(H, &[0x06, 0x00, 0x01, 0x00, 0x02]), &w),
            Err(FrameError::FunctionCode {
                expected: 0x10,
                got: 0x06
            })
        );
    }

    #[test]
    fn length_fields_that_do_not_fit_are_refused() {
        let e = read3();
        let good = adu(H, &GOOD);
        assert!(matches!(decode_response(&good, &e), Ok(Reply::Words(_))));
        // The length field says one byte more than follows, or one less.
        for (field, declared) in [(10u16, 10), (8, 8)] {
            let mut f = good.clone();
            f[4..6].copy_from_slice(&field.to_be_bytes());
            assert_eq!(
                decode_response(&f, &e),
                Err(FrameError::LengthMismatch {
                    declared,
                    present: 9
                })
            );
        }
        // Out of range: 0, 1 (no room for a function code), 255 and up (PDU > 253).
        for field in [0u16, 1, 255, 0xFFFF] {
            let mut f = good.clone();
            f[4..6].copy_from_slice(&field.to_be_bytes());
            assert_eq!(pdu_len(&f), Err(FrameError::Length { got: field }));
            assert_eq!(
                decode_response(&f, &e),
                Err(FrameError::Length { got: field })
            );
        }
        assert_eq!(
            decode_response(&good[..5], &e),
            Err(FrameError::Truncated { got: 5 })
        );
        assert_eq!(pdu_len(&good[..7]), Ok(8));
    }

    #[test]
    fn byte_counts_that_do_not_fit_are_refused() {
        let e = read3();
        // Byte count 4 with 6 data bytes: the PDU is longer than the byte count says.
        let mut pdu = GOOD;
        pdu[1] = 4;
        assert!(matches!(
            decode_response(&adu(H, &pdu), &e),
            Err(FrameError::PduLength {
                expected: 6,
                got: 8,
                ..
            })
        ));
        // A consistent frame with 2 registers for the 3 requested (and 4).
        assert_eq!(
            decode_response(&adu(H, &[0x03, 0x04, 0x02, 0x2B, 0x00, 0x00]), &e),
            Err(FrameError::ByteCount {
                expected: 6,
                got: 4,
                count: 3
            })
        );
        assert!(matches!(
            decode_response(&adu(H, &[0x03, 0x08, 0, 1, 0, 2, 0, 3, 0, 4]), &e),
            Err(FrameError::ByteCount { got: 8, .. })
        ));
        // Odd byte count for registers.
        assert!(matches!(
            decode_response(&adu(H, &[0x03, 0x05, 0, 1, 0, 2, 0]), &e),
            Err(FrameError::ByteCount { got: 5, .. })
        ));
        // No byte count at all.
        assert!(matches!(
            decode_response(&adu(H, &[0x03]), &e),
            Err(FrameError::PduLength {
                expected: 2,
                got: 1,
                ..
            })
        ));
        // 19 coils need 3 bytes, not 2 or 4.
        let (_, c) = encode(&Request::Read {
            kind: RegisterKind::Coil,
            start: 19,
            count: 19,
        });
        assert!(matches!(
            decode_response(&adu(H, &[0x01, 0x02, 0xCD, 0x6B]), &c),
            Err(FrameError::ByteCount {
                expected: 3,
                got: 2,
                count: 19
            })
        ));
    }

    #[test]
    fn a_write_echo_must_match_what_was_sent() {
        let (_, e) = encode(&Request::WriteMultipleRegisters {
            start: 100,
            words: &[1, 2, 3],
        });
        assert_eq!(
            decode_response(&adu(H, &[0x10, 0x00, 0x64, 0x00, 0x02]), &e),
            Err(FrameError::Echo {
                address: 100,
                value: 3,
                got_address: 100,
                got_value: 2
            })
        );
        assert!(matches!(
            decode_response(&adu(H, &[0x10, 0x00, 0x64, 0x00, 0x03, 0x00]), &e),
            Err(FrameError::PduLength {
                expected: 5,
                got: 6,
                ..
            })
        ));
        let (_, c) = encode(&Request::WriteSingleCoil {
            address: 7,
            value: false,
        });
        assert_eq!(
            decode_response(&adu(H, &[0x05, 0x00, 0x07, 0x00, 0x00]), &c),
            Ok(Reply::Written)
        );
        assert!(matches!(
            decode_response(&adu(H, &[0x05, 0x00, 0x07, 0xFF, 0x00]), &c),
            Err(FrameError::Echo { .. })
        ));
    }

    #[test]
    fn quantities_outside_the_limits_are_not_framed() {
        let mut buf = EMPTY;
        let read = |kind, count| Request::Read {
            kind,
            start: 0,
            count,
        };
        for req in [
            read(RegisterKind::Holding, 0),
            read(RegisterKind::Holding, 126),
            read(RegisterKind::Coil, 2001),
            Request::WriteMultipleRegisters {
                start: 0,
                words: &[0; 124],
            },
            Request::WriteMultipleRegisters {
                start: 0,
                words: &[],
            },
            Request::WriteMultipleCoils {
                start: 0,
                bits: &[false; 1969],
            },
        ] {
            assert!(
                matches!(
                    encode_request(H, &req, &mut buf),
                    Err(FrameError::Quantity { .. })
                ),
                "{req:?}"
            );
        }
        // The largest requests fill the buffer exactly (or nearly).
        let (n, _) = encode_request(
            H,
            &Request::WriteMultipleRegisters {
                start: 0,
                words: &[0xABCD; 123],
            },
            &mut buf,
        )
        .unwrap();
        assert_eq!(n, HEADER_LEN + 6 + 246);
        assert_eq!(pdu_len(&buf[..n]), Ok(252));
        let (n, _) = encode_request(
            H,
            &Request::WriteMultipleCoils {
                start: 0,
                bits: &[true; 1968],
            },
            &mut buf,
        )
        .unwrap();
        assert_eq!((n, buf[n - 1]), (HEADER_LEN + 6 + 246, 0xFF));
        let (n, _) = encode_request(H, &read(RegisterKind::Input, 125), &mut buf).unwrap();
        assert_eq!(n, 12);
    }

    #[test]
    fn largest_answers_decode() {
        let (_, e) = encode(&Request::Read {
            kind: RegisterKind::Input,
            start: 0,
            count: 125,
        });
        let mut pdu = vec![0x04, 250];
        pdu.extend((0..125u16).flat_map(|i| i.to_be_bytes()));
        let frame = adu(H, &pdu);
        assert_eq!(frame.len(), 7 + 252);
        assert!(matches!(decode_response(&frame, &e), Ok(Reply::Words(w)) if w.iter().eq(0..125)));
        let (_, e) = encode(&Request::Read {
            kind: RegisterKind::DiscreteInput,
            start: 0,
            count: 2000,
        });
        let mut pdu = vec![0x02, 250];
        pdu.extend([0b0101_0101; 250]);
        let frame = adu(H, &pdu);
        let Ok(Reply::Bits(b)) = decode_response(&frame, &e) else {
            panic!()
        };
        assert_eq!(b.iter().filter(|&x| x).count(), 1000);
    }
}
