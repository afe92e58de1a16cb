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
