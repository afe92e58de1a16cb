//! A Modbus TCP server over a [`RegisterImage`], with the access rules of a PLC that owns
//! the PLC -> daemon signals: the building block of the simulated crane PLC
//! (`antisway sim`) and of the in-process benchmark peer.
//!
//! Rules, from the register map:
//! - reads are allowed only inside the blocks the map's read/write plans cover (anything
//!   else: exception 02 Illegal Data Address);
//! - writes are allowed only to daemon -> PLC registers/coils (PLC-owned or unmapped: 02);
//! - quantities outside the Modbus limits: 03 Illegal Data Value; unknown units: 0B;
//!   other function codes: 01 Illegal Function.
//!
//! Every connection gets its own task (tokio-modbus); they share the image behind a mutex
//! held only for the copy. No request can panic the server.

use std::future::{ready, Future, Ready};
use std::io;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

use tokio::net::TcpListener;
use tokio_modbus::prelude::{ExceptionCode, Request, Response, SlaveRequest};
use tokio_modbus::server::tcp::{accept_tcp_connection, Server};

use super::codec::{Codec, RegisterImage};
use super::map::{
    RegisterKind, MAX_READ_BITS, MAX_READ_REGISTERS, MAX_WRITE_BITS, MAX_WRITE_REGISTERS,
};

/// Server-side counters (atomics: updated from every connection's task).
#[derive(Debug, Default)]
pub struct ServerStats {
    /// Requests answered (normally or with an exception).
    pub requests: AtomicU64,
    /// Requests answered with an exception.
    pub exceptions: AtomicU64,
    /// Connections accepted.
    pub connections: AtomicU64,
}

/// The image a server serves, shared with whoever updates it (the plant loop).
pub type SharedImage = Arc<Mutex<RegisterImage>>;

/// Lock the image; a poisoned lock (a panic elsewhere while holding it) still yields the
/// data: registers are plain values, always consistent word by word.
pub fn lock_image(image: &SharedImage) -> MutexGuard<'_, RegisterImage> {
    image.lock().unwrap_or_else(|e| e.into_inner())
}

/// The request handler: one per connection, all sharing the codec, image and stats.
#[derive(Debug, Clone)]
pub struct ImageService {
    codec: Arc<Codec>,
    image: SharedImage,
    stats: Arc<ServerStats>,
}

impl ImageService {
    /// Serve `image` with the access rules of `codec`'s map.
    pub fn new(codec: Arc<Codec>, image: SharedImage, stats: Arc<ServerStats>) -> Self {
        Self {
            codec,
            image,
            stats,
        }
    }

    /// Answer one request (the whole server logic, callable without a socket).
    pub fn handle(&self, unit_id: u8, request: &Request<'_>) -> Result<Response, ExceptionCode> {
        self.stats.requests.fetch_add(1, Ordering::Relaxed);
        let result = self.answer(unit_id, request);
        if result.is_err() {
            self.stats.exceptions.fetch_add(1, Ordering::Relaxed);
        }
        result
    }

    fn answer(&self, unit: u8, request: &Request<'_>) -> Result<Response, ExceptionCode> {
        use RegisterKind::{Coil, DiscreteInput, Holding, Input};
        if lock_image(&self.image).tables(unit).is_none() {
            return Err(ExceptionCode::GatewayTargetDevice);
        }
        match request {
            Request::ReadHoldingRegisters(start, n) => self
                .read_words(unit, Holding, *start, *n)
                .map(Response::ReadHoldingRegisters),
            Request::ReadInputRegisters(start, n) => self
                .read_words(unit, Input, *start, *n)
                .map(Response::ReadInputRegisters),
            Request::ReadCoils(start, n) => self
                .read_bits(unit, Coil, *start, *n)
                .map(Response::ReadCoils),
            Request::ReadDiscreteInputs(start, n) => self
                .read_bits(unit, DiscreteInput, *start, *n)
                .map(Response::ReadDiscreteInputs),
            Request::WriteMultipleRegisters(start, words) => {
                let n = self.write_words(unit, *start, words, MAX_WRITE_REGISTERS)?;
                Ok(Response::WriteMultipleRegisters(*start, n))
            }
            Request::WriteSingleRegister(addr, word) => {
                self.write_words(unit, *addr, &[*word], 1)?;
                Ok(Response::WriteSingleRegister(*addr, *word))
            }
            Request::WriteMultipleCoils(start, bits) => {
                let n = self.write_bits(unit, *start, bits, MAX_WRITE_BITS)?;
                Ok(Response::WriteMultipleCoils(*start, n))
            }
            Request::WriteSingleCoil(addr, bit) => {
                self.write_bits(unit, *addr, &[*bit], 1)?;
                Ok(Response::WriteSingleCoil(*addr, *bit))
            }
            Request::ReadWriteMultipleRegisters(read_start, read_n, write_start, words) => {
                // Check both halves before changing anything; the write happens first.
                let max_rw_write = 121;
                self.check_write(unit, Holding, *write_start, words.len(), max_rw_write)?;
                self.check_read(unit, Holding, *read_start, *read_n, MAX_READ_REGISTERS)?;
                self.write_words(unit, *write_start, words, max_rw_write)?;
                self.read_words(unit, Holding, *read_start, *read_n)
                    .map(Response::ReadWriteMultipleRegisters)
            }
            _ => Err(ExceptionCode::IllegalFunction),
        }
    }

    fn check_read(
        &self,
        unit: u8,
        kind: RegisterKind,
        start: u16,
        n: u16,
        limit: u16,
    ) -> Result<(), ExceptionCode> {
        if n == 0 || n > limit {
            return Err(ExceptionCode::IllegalDataValue);
        }
        if !self.codec.is_readable(unit, kind, start, n) {
            return Err(ExceptionCode::IllegalDataAddress);
        }
        Ok(())
    }

    fn check_write(
        &self,
        unit: u8,
        kind: RegisterKind,
        start: u16,
        len: usize,
        limit: u16,
    ) -> Result<u16, ExceptionCode> {
        let n = u16::try_from(len)
            .ok()
            .filter(|&n| n > 0 && n <= limit)
            .ok_or(ExceptionCode::IllegalDataValue)?;
        if !self.codec.is_daemon_writable(unit, kind, start, n) {
            return Err(ExceptionCode::IllegalDataAddress);
        }
        Ok(n)
    }

    fn read_words(
        &self,
        unit: u8,
        kind: RegisterKind,
        start: u16,
        n: u16,
    ) -> Result<Vec<u16>, ExceptionCode> {
        self.check_read(unit, kind, start, n, MAX_READ_REGISTERS)?;
        lock_image(&self.image)
            .read_words(unit, kind, start, n)
            .map(<[u16]>::to_vec)
            .ok_or(ExceptionCode::IllegalDataAddress)
    }

    fn read_bits(
        &self,
        unit: u8,
        kind: RegisterKind,
        start: u16,
        n: u16,
    ) -> Result<Vec<bool>, ExceptionCode> {
        self.check_read(unit, kind, start, n, MAX_READ_BITS)?;
        lock_image(&self.image)
            .read_bits(unit, kind, start, n)
            .map(<[bool]>::to_vec)
            .ok_or(ExceptionCode::IllegalDataAddress)
    }

    fn write_words(
        &self,
        unit: u8,
        start: u16,
        words: &[u16],
        limit: u16,
    ) -> Result<u16, ExceptionCode> {
        let n = self.check_write(unit, RegisterKind::Holding, start, words.len(), limit)?;
        if lock_image(&self.image).write_words(unit, RegisterKind::Holding, start, words) {
            Ok(n)
        } else {
            Err(ExceptionCode::IllegalDataAddress)
        }
    }

    fn write_bits(
        &self,
        unit: u8,
        start: u16,
        bits: &[bool],
        limit: u16,
    ) -> Result<u16, ExceptionCode> {
        let n = self.check_write(unit, RegisterKind::Coil, start, bits.len(), limit)?;
        if lock_image(&self.image).write_bits(unit, RegisterKind::Coil, start, bits) {
            Ok(n)
        } else {
            Err(ExceptionCode::IllegalDataAddress)
        }
    }
}

impl tokio_modbus::server::Service for ImageService {
    type Request = SlaveRequest<'static>;
    type Response = Response;
    type Exception = ExceptionCode;
    type Future = Ready<Result<Response, ExceptionCode>>;

    fn call(&self, req: Self::Request) -> Self::Future {
        ready(self.handle(req.slave, &req.request))
    }
}

/// A running-or-ready Modbus server over an image.
#[derive(Debug, Clone)]
pub struct ImageServer {
    service: ImageService,
}

impl ImageServer {
    /// A server with a fresh (zeroed) image for every unit of the map.
    pub fn new(codec: Codec) -> Self {
        let image = Arc::new(Mutex::new(codec.new_image()));
        Self {
            service: ImageService::new(Arc::new(codec), image, Arc::default()),
        }
    }

    /// The shared image (update PLC-owned signals, read what the daemon wrote).
    pub fn image(&self) -> SharedImage {
        Arc::clone(&self.service.image)
    }

    /// The codec (map) the server enforces.
    pub fn codec(&self) -> Arc<Codec> {
        Arc::clone(&self.service.codec)
    }

    /// Request/exception/connection counters.
    pub fn stats(&self) -> Arc<ServerStats> {
        Arc::clone(&self.service.stats)
    }

    /// Accept clients on `listener` until `shutdown` completes. Each client is served
    /// concurrently; a client sending garbage only loses its own connection.
    pub async fn serve(
        &self,
        listener: TcpListener,
        shutdown: impl Future<Output = ()> + Send + Sync + 'static,
    ) -> io::Result<()> {
        let service = self.service.clone();
        let on_connected = move |stream: tokio::net::TcpStream, peer: SocketAddr| {
            let service = service.clone();
            async move {
                // One small response per request: never wait for Nagle.
                let _ = stream.set_nodelay(true);
                service.stats.connections.fetch_add(1, Ordering::Relaxed);
                tracing::debug!(%peer, "Modbus client connected");
                accept_tcp_connection(stream, peer, |_| Ok(Some(service.clone())))
            }
        };
        let on_error = |e: io::Error| tracing::debug!(error = %e, "Modbus client connection ended");
        Server::new(listener)
            .serve_until(&on_connected, on_error, shutdown)
            .await
            .map(|_| ())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plc::codec::{PlcInputs, PlcOutputs};
    use crate::plc::map::RegisterMap;
    use std::borrow::Cow;

    fn service() -> ImageService {
        let server = ImageServer::new(Codec::new(&RegisterMap::default()).unwrap());
        server.service
    }

    #[test]
    fn access_rules_of_the_default_map() {
        let s = service();
        let ok = s.handle(1, &Request::ReadHoldingRegisters(0, 14));
        assert!(matches!(ok, Ok(Response::ReadHoldingRegisters(ref w)) if w.len() == 14));
        // Outputs are readable back, too.
        assert!(s.handle(1, &Request::ReadHoldingRegisters(100, 8)).is_ok());
        // Beyond the map: 02.
        for req in [
            Request::ReadHoldingRegisters(0, 15),
            Request::ReadHoldingRegisters(50, 1),
            Request::ReadHoldingRegisters(65535, 1),
            Request::ReadInputRegisters(0, 1),
            Request::ReadCoils(0, 1),
        ] {
            assert_eq!(
                s.handle(1, &req),
                Err(ExceptionCode::IllegalDataAddress),
                "{req:?}"
            );
        }
        // Quantity limits: 03.
        assert_eq!(
            s.handle(1, &Request::ReadHoldingRegisters(0, 0)),
            Err(ExceptionCode::IllegalDataValue)
        );
        assert_eq!(
            s.handle(1, &Request::ReadHoldingRegisters(0, 126)),
            Err(ExceptionCode::IllegalDataValue)
        );
        // Writes to PLC-owned registers: 02, image unchanged.
        assert_eq!(
            s.handle(1, &Request::WriteSingleRegister(12, 7)),
            Err(ExceptionCode::IllegalDataAddress)
        );
        assert_eq!(
            s.handle(
                1,
                &Request::WriteMultipleRegisters(99, Cow::Owned(vec![1, 2]))
            ),
            Err(ExceptionCode::IllegalDataAddress)
        );
        assert_eq!(
            s.handle(1, &Request::WriteMultipleRegisters(100, Cow::Owned(vec![]))),
            Err(ExceptionCode::IllegalDataValue)
        );
        assert_eq!(
            lock_image(&s.image).read_words(1, RegisterKind::Holding, 12, 1),
            Some(&[0][..])
        );
        // Daemon writes land; other units and functions are refused.
        assert_eq!(
            s.handle(1, &Request::WriteSingleRegister(106, 9)),
            Ok(Response::WriteSingleRegister(106, 9))
        );
        assert_eq!(
            s.handle(2, &Request::ReadHoldingRegisters(0, 1)),
            Err(ExceptionCode::GatewayTargetDevice)
        );
        assert_eq!(
            s.handle(1, &Request::MaskWriteRegister(106, 0, 0)),
            Err(ExceptionCode::IllegalFunction)
        );
        let c = Codec::new(&RegisterMap::default()).unwrap();
        let out = c.decode_outputs_from(&lock_image(&s.image)).unwrap();
        assert_eq!(out.daemon_heartbeat, 9);
        assert!(s.stats.exceptions.load(Ordering::Relaxed) >= 10);
    }

    #[test]
    fn image_round_trip_through_the_service() {
        let s = service();
        let c = Codec::new(&RegisterMap::default()).unwrap();
        let inputs = PlcInputs {
            cable_length: 25.0,
            mass: 30_000.0,
            plc_heartbeat: 3,
            ..PlcInputs::default()
        };
        c.encode_inputs_into(&inputs, &mut lock_image(&s.image))
            .unwrap();
        let Ok(Response::ReadHoldingRegisters(words)) =
            s.handle(1, &Request::ReadHoldingRegisters(0, 14))
        else {
            panic!("read failed")
        };
        let decoded = c
            .decode_inputs(&[crate::plc::codec::Block::Words(words)])
            .unwrap();
        assert_eq!(decoded.cable_length, 25.0);
        assert_eq!(decoded.sway_angle, None); // written as NaN
        let out = PlcOutputs {
            acceleration_command: 0.25,
            daemon_heartbeat: 5,
            status_word: 1,
            ..PlcOutputs::default()
        };
        for b in c.encode_outputs(&out).unwrap() {
            let crate::plc::codec::Block::Words(w) = b.data else {
                panic!()
            };
            assert!(s
                .handle(1, &Request::WriteMultipleRegisters(b.start, Cow::Owned(w)))
                .is_ok());
        }
        let back = c.decode_outputs_from(&lock_image(&s.image)).unwrap();
        assert_eq!(
            (back.acceleration_command, back.daemon_heartbeat),
            (0.25, 5)
        );
    }
}
