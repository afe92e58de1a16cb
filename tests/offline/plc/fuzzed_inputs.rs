//! Bounded fuzzing in the normal suite (proptest; cargo-fuzz needs a nightly toolchain, which
//! this project's CI does not install): the register decode plus input validation, the
//! settings loader, the simulator's request handling and the client's Modbus TCP frame
//! decoder, each on random input, must never panic, and what they accept must be safe to
//! act on. 512 cases each (`PROPTEST_CASES`
//! raises it: `PROPTEST_CASES=20000 cargo test --test offline fuzzed_inputs`).

use std::borrow::Cow;
use std::collections::HashMap;
use std::io::Write;

use antisway::daemon::core::CycleCore;
use antisway::plc::frame::{self, Header, Reply};
use antisway::plc::{Block, IoPlan, RegisterImage, RegisterKind, RegisterMap};
use antisway::settings::{load_from, Settings};
use antisway::sim::plc::requests::answer;
use antisway::sim::plc::sim_registers::Layout;
use proptest::prelude::*;
use tokio_modbus::prelude::{Request, SlaveRequest};

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: std::env::var("PROPTEST_CASES")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(512),
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(config())]

    /// Any register contents (any length) decode or fail cleanly; a decoded read that the
    /// cycle core acts on gives a finite command within the limits, and no ACTIVE with FAULT.
    #[test]
    fn register_decode_and_the_cycle_never_panic(words in prop::collection::vec(any::<u16>(), 0..40), steps in 1usize..20) {
        let plan = IoPlan::new(&RegisterMap::default()).unwrap();
        let mut core = CycleCore::new(&Settings::default()).unwrap();
        let mut w = words.clone();
        for k in 0..steps {
            if let Some(x) = w.get_mut(12) {
                *x = k as u16; // a live heartbeat
            }
            let decoded = plan.decode_inputs(&[Block::Words(w.clone())]);
            let t = k as f64 * 0.01;
            let read = decoded.map(|i| (i, t)).map_err(|_| antisway::daemon::fault::DaemonFault::PlcProtocol);
            let r = core.step(read, t);
            let c = r.outputs.acceleration_command;
            prop_assert!(c.is_finite() && c.abs() <= 1.0, "command {c}");
            let s = r.outputs.status_word;
            prop_assert!(!(s.has(antisway::plc::StatusWord::ACTIVE) && s.has(antisway::plc::StatusWord::FAULT)));
        }
    }

    /// Random settings text never panics the loader: it loads (then it validates) or is
    /// refused with a message naming a key or the parse error.
    #[test]
    fn the_settings_loader_never_panics(
        section in prop::sample::select(vec!["cycle", "plc", "controller", "controller.limits", "telemetry", "sim", "crane", "plc.map.mass", "nonsense"]),
        key in prop::sample::select(vec!["period_ms", "recovery_cycles", "address", "max_acceleration", "bind", "speed", "k", "type", "scale", "x"]),
        value in prop::sample::select(vec!["true", "1.5", "-1", "0", "1e308", "nan", "inf", "\"500\"", "[1, 2]", "{ a = 1 }", "\"127.0.0.1:0\"", "99999999999999999999", "\"f32\""]),
        junk in "[ -~]{0,20}",
    ) {
        static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let path = std::env::temp_dir().join(format!("antisway-fuzz-{}-{n}.toml", std::process::id()));
        let text = format!("[{section}]\n{key} = {value}\n# {junk}\n");
        std::fs::File::create(&path).unwrap().write_all(text.as_bytes()).unwrap();
        let env: HashMap<String, String> = [(format!("ANTISWAY__{}__{}", section.replace('.', "__").to_uppercase(), key.to_uppercase()), junk.clone())].into_iter().collect();
        for e in [HashMap::new(), env] {
            match load_from(Some(&path), &[], e) {
                Ok(l) => prop_assert!(l.settings.validate().is_ok()),
                Err(err) => prop_assert!(!err.to_string().is_empty()),
            }
        }
        let _ = std::fs::remove_file(&path);
    }

    /// Any request to the simulated PLC is answered or refused with an exception, never a
    /// panic, whatever its unit, function, address and quantity.
    #[test]
    fn the_simulators_request_handling_never_panics(
        unit in any::<u8>(),
        function in 0u8..10,
        address in any::<u16>(),
        quantity in any::<u16>(),
        words in prop::collection::vec(any::<u16>(), 0..130),
    ) {
        let plan = IoPlan::new(&RegisterMap::default()).unwrap();
        let layout = Layout::new(1, plan.placed(), &[], 200, 300).unwrap();
        let mut image = RegisterImage::default();
        image.ensure_unit(1);
        let bits: Vec<bool> = words.iter().map(|w| w & 1 == 1).collect();
        let request = match function {
            0 => Request::ReadHoldingRegisters(address, quantity),
            1 => Request::ReadInputRegisters(address, quantity),
            2 => Request::ReadCoils(address, quantity),
            3 => Request::ReadDiscreteInputs(address, quantity),
            4 => Request::WriteSingleRegister(address, quantity),
            5 => Request::WriteMultipleRegisters(address, Cow::Owned(words.clone())),
            6 => Request::WriteSingleCoil(address, quantity & 1 == 1),
            7 => Request::WriteMultipleCoils(address, Cow::Owned(bits)),
            8 => Request::MaskWriteRegister(address, quantity, !quantity),
            _ => Request::ReadWriteMultipleRegisters(address, quantity, address.wrapping_add(7), Cow::Owned(words.clone())),
        };
        let _ = answer(&mut image, &layout, &SlaveRequest { slave: unit, request });
    }

    /// Any bytes received as the answer to any request the client sends never panic the
    /// frame decoder: the header check and the decoder agree on the length, and an accepted
    /// read carries exactly the requested quantity.
    #[test]
    fn any_response_bytes_never_panic_the_frame_decoder(
        bytes in prop::collection::vec(any::<u8>(), 0..300),
        function in 0u8..8,
        start in any::<u16>(),
        count in 0u16..2100,
        tid in any::<u16>(),
        unit in any::<u8>(),
        words in prop::collection::vec(any::<u16>(), 0..130),
    ) {
        let bits: Vec<bool> = words.iter().map(|w| w & 1 == 1).collect();
        let kinds = [RegisterKind::Holding, RegisterKind::Input, RegisterKind::Coil, RegisterKind::DiscreteInput];
        let request = match function {
            0..=3 => frame::Request::Read { kind: kinds[usize::from(function)], start, count },
            4 => frame::Request::WriteSingleRegister { address: start, value: count },
            5 => frame::Request::WriteSingleCoil { address: start, value: count & 1 == 1 },
            6 => frame::Request::WriteMultipleRegisters { start, words: &words },
            _ => frame::Request::WriteMultipleCoils { start, bits: &bits },
        };
        let header = Header { transaction_id: tid, unit_id: unit };
        let mut buf = frame::EMPTY;
        let Ok((_, expected)) = frame::encode_request(header, &request, &mut buf) else {
            return Ok(()); // a quantity the protocol does not allow: never sent
        };
        // Three frames: the random bytes; a random PDU behind a header that matches the
        // request (so the decoder gets past the header checks); and the well-formed answer
        // (the requested byte count with random data, or the echo) with one random byte
        // changed, or none.
        let mbap = |pdu: &[u8]| {
            let mut v = tid.to_be_bytes().to_vec();
            v.extend_from_slice(&[0, 0]);
            v.extend_from_slice(&((pdu.len() + 1) as u16).to_be_bytes());
            v.push(unit);
            v.extend_from_slice(pdu);
            v
        };
        let random_pdu = mbap(&bytes[..bytes.len().min(253)]);
        let fc = request.function_code();
        let mut pdu = vec![fc];
        match request {
            frame::Request::Read { kind, count, .. } => {
                let n = if kind.is_bit() { usize::from(count).div_ceil(8) } else { usize::from(count) * 2 };
                pdu.push(n as u8);
                pdu.extend((0..n).map(|i| bytes.get(i).copied().unwrap_or(i as u8)));
            }
            _ => pdu.extend_from_slice(&buf[8..12]), // the request's address and value/quantity
        }
        let mut answer = mbap(&pdu);
        let good = answer.clone();
        if let (Some(&at), Some(&x)) = (bytes.first(), bytes.get(1)) {
            let at = usize::from(at) % (answer.len() + 1);
            if let Some(b) = answer.get_mut(at) {
                *b ^= x;
            }
        }
        prop_assert!(frame::decode_response(&good, &expected).is_ok());
        for adu in [&bytes[..], &random_pdu[..], &answer[..]] {
            let announced = frame::pdu_len(adu);
            match frame::decode_response(adu, &expected) {
                Ok(reply) => {
                    prop_assert_eq!(announced.ok(), Some(adu.len() - frame::HEADER_LEN));
                    match (reply, request) {
                        (Reply::Words(w), frame::Request::Read { count, kind, .. }) => {
                            prop_assert!(!kind.is_bit());
                            prop_assert_eq!(w.len(), usize::from(count));
                            prop_assert_eq!(w.iter().count(), usize::from(count));
                        }
                        (Reply::Bits(b), frame::Request::Read { count, kind, .. }) => {
                            prop_assert!(kind.is_bit());
                            prop_assert_eq!(b.iter().count(), usize::from(count));
                        }
                        (Reply::Written, r) => {
                            let is_read = matches!(r, frame::Request::Read { .. });
                            prop_assert!(!is_read);
                        }
                        (Reply::Exception(_), _) => prop_assert_eq!(adu.len(), frame::HEADER_LEN + 2),
                        (other, r) => prop_assert!(false, "{:?} for {:?}", other, r),
                    }
                }
                Err(e) => prop_assert!(!e.to_string().is_empty()),
            }
        }
    }
}
