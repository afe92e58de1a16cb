//! One quantity rule at both ends of the link: for every request the client frames, the
//! largest quantity the protocol allows is framed by the client and not refused as a
//! quantity by the simulated PLC, and one more is refused by both (a framing error at the
//! client, exception 03 at the simulated PLC), because both apply `plc::modbus::Quantity`.

use std::borrow::Cow;

use antisway::plc::frame::{self, FrameError, Header};
use antisway::plc::modbus::Quantity;
use antisway::plc::{IoPlan, RegisterImage, RegisterKind, RegisterMap};
use antisway::sim::plc::requests::answer;
use antisway::sim::plc::sim_registers::Layout;
use tokio_modbus::prelude::{ExceptionCode, Request, SlaveRequest};

/// The client's verdict: framed, or refused for its quantity.
fn client_frames(kind: RegisterKind, write: bool, n: usize) -> bool {
    let words = vec![0u16; n];
    let bits = vec![false; n];
    let request = match (write, kind.is_bit()) {
        (false, _) => frame::Request::Read {
            kind,
            start: 0,
            count: u16::try_from(n).unwrap(),
        },
        (true, false) => frame::Request::WriteMultipleRegisters {
            start: 0,
            words: &words,
        },
        (true, true) => frame::Request::WriteMultipleCoils {
            start: 0,
            bits: &bits,
        },
    };
    let header = Header {
        transaction_id: 1,
        unit_id: 1,
    };
    let mut buf = frame::EMPTY;
    match frame::encode_request(header, &request, &mut buf) {
        Ok(_) => true,
        Err(FrameError::Quantity { .. }) => false,
        Err(e) => panic!("{kind} {n}: {e}"),
    }
}

/// The simulated PLC's verdict: anything but exception 03 means the quantity passed.
fn server_takes(kind: RegisterKind, write: bool, n: usize) -> bool {
    let plan = IoPlan::new(&RegisterMap::default()).unwrap();
    let layout = Layout::new(1, plan.placed(), &[], 200, 300).unwrap();
    let mut image = RegisterImage::default();
    image.ensure_unit(1);
    let q = u16::try_from(n).unwrap();
    let request = match (write, kind) {
        (false, RegisterKind::Coil) => Request::ReadCoils(0, q),
        (false, RegisterKind::DiscreteInput) => Request::ReadDiscreteInputs(0, q),
        (false, RegisterKind::Holding) => Request::ReadHoldingRegisters(0, q),
        (false, RegisterKind::Input) => Request::ReadInputRegisters(0, q),
        (true, RegisterKind::Coil) => Request::WriteMultipleCoils(0, Cow::Owned(vec![false; n])),
        (true, _) => Request::WriteMultipleRegisters(0, Cow::Owned(vec![0; n])),
    };
    let r = answer(&mut image, &layout, &SlaveRequest { slave: 1, request });
    r != Err(ExceptionCode::IllegalDataValue)
}

#[test]
fn the_client_and_the_simulated_plc_draw_the_same_quantity_limits() {
    let cases = [
        (RegisterKind::Coil, false, Quantity::ReadBits),
        (RegisterKind::DiscreteInput, false, Quantity::ReadBits),
        (RegisterKind::Holding, false, Quantity::ReadRegisters),
        (RegisterKind::Input, false, Quantity::ReadRegisters),
        (RegisterKind::Coil, true, Quantity::WriteBits),
        (RegisterKind::Holding, true, Quantity::WriteRegisters),
    ];
    for (kind, write, rule) in cases {
        let max = usize::from(rule.max());
        for (n, ok) in [(0, false), (1, true), (max, true), (max + 1, false)] {
            assert_eq!(
                client_frames(kind, write, n),
                ok,
                "client {kind} write={write} {n}"
            );
            assert_eq!(
                server_takes(kind, write, n),
                ok,
                "server {kind} write={write} {n}"
            );
        }
    }
    // FC 23, which only the simulated PLC serves: its write half has its own limit.
    let plan = IoPlan::new(&RegisterMap::default()).unwrap();
    let layout = Layout::new(1, plan.placed(), &[], 200, 300).unwrap();
    let mut image = RegisterImage::default();
    image.ensure_unit(1);
    let max = usize::from(Quantity::ReadWriteRegisters.max());
    for (n, ok) in [(max, true), (max + 1, false)] {
        let request = Request::ReadWriteMultipleRegisters(0, 1, 100, Cow::Owned(vec![0; n]));
        let r = answer(&mut image, &layout, &SlaveRequest { slave: 1, request });
        assert_eq!(
            r != Err(ExceptionCode::IllegalDataValue),
            ok,
            "FC 23 {n}: {r:?}"
        );
    }
}
