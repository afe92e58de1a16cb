//! How the simulated PLC answers one Modbus request, as a pure function of its register
//! image and layout (the TCP server calls it under its lock; a test can call it directly).
//!
//! Rules (any unit id the map uses; 0 and 255 mean the map's default unit):
//! - FC 01/02/03/04 reads, FC 05/06/15/16 writes, FC 22 mask write, FC 23 read/write.
//!   Other function codes: exception 01 (IllegalFunction).
//! - Quantity 0, or above the protocol's limit for what it counts (`plc::modbus::Quantity`,
//!   the one table the client's framing applies too): exception 03 (IllegalDataValue).
//! - An address the PLC does not serve (outside the map's blocks and the sim-only
//!   panel/truth blocks, or running past 65535): exception 02 (IllegalDataAddress).
//! - A write touching a PLC-owned register (anything but the daemon outputs and the
//!   panel): exception 02 (IllegalDataAddress), nothing written.
//! - A unit id the map does not use: exception 0B (GatewayTargetDevice).

use tokio_modbus::prelude::{ExceptionCode, Request, Response, SlaveRequest};

use crate::plc::modbus::Quantity;
use crate::plc::{RegisterImage, RegisterKind};

use super::sim_registers::Layout;

use ExceptionCode::{IllegalDataAddress, IllegalDataValue, IllegalFunction};
use RegisterKind::{Coil, DiscreteInput, Holding, Input};

/// The protocol's quantity rule ([`Quantity`], shared with the client's framing), refused
/// as exception 03.
fn quantity(q: usize, rule: Quantity) -> Result<u16, ExceptionCode> {
    rule.check(q).ok_or(IllegalDataValue)
}

fn allowed(ok: bool) -> Result<(), ExceptionCode> {
    if ok {
        Ok(())
    } else {
        Err(IllegalDataAddress)
    }
}

/// The answer to `req`: a response, or the exception the PLC sends back.
pub fn answer(
    image: &mut RegisterImage,
    layout: &Layout,
    req: &SlaveRequest<'_>,
) -> Result<Response, ExceptionCode> {
    let unit = match req.slave {
        0 | 255 => layout.unit_id,
        u => u,
    };
    let readable = |kind, a, q| allowed(layout.is_readable(unit, kind, a, q));
    let writable = |kind, a, q| allowed(layout.is_writable(unit, kind, a, q));
    let known = matches!(
        req.request,
        Request::ReadCoils(..)
            | Request::ReadDiscreteInputs(..)
            | Request::ReadHoldingRegisters(..)
            | Request::ReadInputRegisters(..)
            | Request::WriteSingleCoil(..)
            | Request::WriteMultipleCoils(..)
            | Request::WriteSingleRegister(..)
            | Request::WriteMultipleRegisters(..)
            | Request::MaskWriteRegister(..)
            | Request::ReadWriteMultipleRegisters(..)
    );
    if !known {
        return Err(IllegalFunction);
    }
    if !layout.serves_unit(unit) {
        return Err(ExceptionCode::GatewayTargetDevice);
    }
    let words = |image: &RegisterImage, kind, a, q| {
        image
            .read_words(unit, kind, a, q)
            .map(<[u16]>::to_vec)
            .ok_or(IllegalDataAddress)
    };
    let bits = |image: &RegisterImage, kind, a, q| {
        image
            .read_bits(unit, kind, a, q)
            .map(<[bool]>::to_vec)
            .ok_or(IllegalDataAddress)
    };
    let store =
        |image: &mut RegisterImage, a, w: &[u16]| allowed(image.write_words(unit, Holding, a, w));
    match &req.request {
        Request::ReadCoils(a, q) => {
            let q = quantity(usize::from(*q), Quantity::read(Coil))?;
            readable(Coil, *a, q)?;
            Ok(Response::ReadCoils(bits(image, Coil, *a, q)?))
        }
        Request::ReadDiscreteInputs(a, q) => {
            let q = quantity(usize::from(*q), Quantity::read(DiscreteInput))?;
            readable(DiscreteInput, *a, q)?;
            Ok(Response::ReadDiscreteInputs(bits(
                image,
                DiscreteInput,
                *a,
                q,
            )?))
        }
        Request::ReadHoldingRegisters(a, q) => {
            let q = quantity(usize::from(*q), Quantity::read(Holding))?;
            readable(Holding, *a, q)?;
            Ok(Response::ReadHoldingRegisters(words(
                image, Holding, *a, q,
            )?))
        }
        Request::ReadInputRegisters(a, q) => {
            let q = quantity(usize::from(*q), Quantity::read(Input))?;
            readable(Input, *a, q)?;
            Ok(Response::ReadInputRegisters(words(image, Input, *a, q)?))
        }
        Request::WriteSingleCoil(a, v) => {
            writable(Coil, *a, 1)?;
            allowed(image.write_bits(unit, Coil, *a, &[*v]))?;
            Ok(Response::WriteSingleCoil(*a, *v))
        }
        Request::WriteMultipleCoils(a, b) => {
            let q = quantity(b.len(), Quantity::WriteBits)?;
            writable(Coil, *a, q)?;
            allowed(image.write_bits(unit, Coil, *a, b))?;
            Ok(Response::WriteMultipleCoils(*a, q))
        }
        Request::WriteSingleRegister(a, v) => {
            writable(Holding, *a, 1)?;
            store(image, *a, &[*v])?;
            Ok(Response::WriteSingleRegister(*a, *v))
        }
        Request::WriteMultipleRegisters(a, w) => {
            let q = quantity(w.len(), Quantity::WriteRegisters)?;
            writable(Holding, *a, q)?;
            store(image, *a, w)?;
            Ok(Response::WriteMultipleRegisters(*a, q))
        }
        Request::MaskWriteRegister(a, and, or) => {
            writable(Holding, *a, 1)?;
            let cur = words(image, Holding, *a, 1)?
                .first()
                .copied()
                .ok_or(IllegalDataAddress)?;
            store(image, *a, &[(cur & and) | (or & !and)])?;
            Ok(Response::MaskWriteRegister(*a, *and, *or))
        }
        Request::ReadWriteMultipleRegisters(ra, rq, wa, w) => {
            let rq = quantity(usize::from(*rq), Quantity::ReadRegisters)?;
            let wq = quantity(w.len(), Quantity::ReadWriteRegisters)?;
            writable(Holding, *wa, wq)?;
            readable(Holding, *ra, rq)?;
            // The write happens before the read (Modbus application protocol, 6.17).
            store(image, *wa, w)?;
            Ok(Response::ReadWriteMultipleRegisters(words(
                image, Holding, *ra, rq,
            )?))
        }
        _ => Err(IllegalFunction),
    }
}
