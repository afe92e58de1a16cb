//! Unit tests of `plan` (the module's private items through `super::*`).

use super::*;
use crate::plc::contract::{ControlWord, StatusWord};
use crate::plc::map::SignalSpec;
use crate::plc::modbus::{RegisterKind, WordOrder};
use crate::plc::signal::SIGNAL_COUNT;
use crate::plc::value::{u32_from_wire, u32_to_wire};
use proptest::prelude::*;
use RegisterKind::{Holding, Input};

fn order() -> impl Strategy<Value = WordOrder> {
    prop::sample::select(WordOrder::ALL.to_vec())
}

fn kind_for_input() -> impl Strategy<Value = RegisterKind> {
    prop::sample::select(vec![RegisterKind::Holding, RegisterKind::Input])
}

proptest! {
    /// Whole-map round trip: every signal in a random word order, every input in a
    /// random register kind, f32 or scaled i32, packed at random gaps; server encode ->
    /// read plan -> client decode gives the values back (exactly for f32-representable
    /// values, within half a step for scaled integers), and outputs likewise client ->
    /// image -> server.
    #[test]
    fn whole_map_round_trips(
        orders in prop::collection::vec(order(), SIGNAL_COUNT),
        kinds in prop::collection::vec(kind_for_input(), SIGNAL_COUNT),
        ints in prop::collection::vec(any::<bool>(), SIGNAL_COUNT),
        gaps in prop::collection::vec(0u32..4, SIGNAL_COUNT),
        max_gap in 0u32..4,
        vals in prop::collection::vec(-1000.0f32..1000.0, SIGNAL_COUNT),
        words in prop::collection::vec(any::<u16>(), SIGNAL_COUNT),
    ) {
        let mut map = RegisterMap::default();
        map.max_gap = max_gap;
        let mut next = 1000u32;
        for (i, signal) in Signal::ALL.into_iter().enumerate() {
            let Some(spec) = map.spec_mut(signal).as_mut() else { continue };
            spec.word_order = orders[i];
            if signal.direction() == Direction::Input {
                spec.kind = kinds[i];
            }
            if !signal.is_word() && ints[i] {
                spec.value_type = Some(ValueType::I32);
                spec.scale = 0.001;
            }
            next += gaps[i];
            spec.address = next;
            next += u32::from(spec.effective_type(signal).width());
        }
        let value = |i: usize, s: Signal| if s.is_word() {
            Value::Word(words[i])
        } else {
            Value::Number(f64::from(vals[i]))
        };
        let close = |i: usize, got: Option<Value>, want: Value| match (got, want) {
            (Some(Value::Number(g)), Value::Number(w)) => {
                let tol = if ints[i] { 0.0005 + 1e-9 } else { 0.0 };
                (g - w).abs() <= tol
            }
            (g, w) => g == Some(w),
        };
        let c = IoPlan::new(&map).unwrap();
        let mut image = c.new_image();
        let mut inputs = PlcInputs::default();
        let mut outputs = PlcOutputs::default();
        for (i, s) in Signal::ALL.into_iter().enumerate() {
            inputs.set(s, value(i, s));
            outputs.set(s, value(i, s));
        }
        c.encode_inputs_into(&inputs, &mut image).unwrap();
        let blocks = read_all(&c, &image);
        let got = c.decode_inputs(&blocks).unwrap();
        for (i, s) in Signal::ALL.into_iter().enumerate() {
            if s.direction() == Direction::Input {
                prop_assert!(close(i, got.get(s), value(i, s)), "{}: {:?}", s, got.get(s));
            }
        }
        // Reads never exceed the limits and never cover an output register.
        for r in c.reads() {
            prop_assert!(r.count <= MAX_READ_REGISTERS);
            prop_assert!(!c.is_daemon_writable(r.unit_id, r.kind, r.start, 1));
        }
        for b in c.encode_outputs(&outputs).unwrap() {
            prop_assert!(image.apply(&b));
        }
        let back = c.decode_outputs_from(&image).unwrap();
        for (i, s) in Signal::ALL.into_iter().enumerate() {
            if s.direction() == Direction::Output {
                prop_assert!(close(i, back.get(s), value(i, s)), "{}: {:?}", s, back.get(s));
            }
        }
    }
}

/// `n` registers of the image (empty when outside it).
fn regs(image: &RegisterImage, unit: u8, kind: RegisterKind, a: u16, n: u16) -> Vec<u16> {
    image
        .read_words(unit, kind, a, n)
        .map(<[u16]>::to_vec)
        .unwrap_or_default()
}

/// What a client's reads of the plan get from the image.
fn read_all(plan: &IoPlan, image: &RegisterImage) -> Vec<Block> {
    plan.reads()
        .iter()
        .map(|r| image.read(r).unwrap())
        .collect()
}

fn default_plan() -> IoPlan {
    IoPlan::new(&RegisterMap::default()).unwrap()
}

fn sample_inputs() -> PlcInputs {
    PlcInputs::default()
        .with(Signal::TrolleyPosition, 12.5)
        .with(Signal::TrolleyVelocity, -1.25)
        .with(Signal::CableLength, 25.0)
        .with(Signal::Mass, 30_000.0)
        .with(Signal::SwayAngle, 0.03125)
        .with(Signal::OperatorAcceleration, 0.5)
        .with(Signal::PlcHeartbeat, 4242)
        .with(
            Signal::ControlWord,
            ControlWord(ControlWord::ENABLE | ControlWord::SHADOW),
        )
        .with(Signal::TargetPosition, -3.5)
        .with(Signal::HoistTarget, 12.0)
        .with(Signal::HoistSpeed, 0.75)
        .with(Signal::OperatorSpeedReference, 1.5)
}

#[test]
fn default_map_reads_one_block_and_writes_one_block() {
    let c = default_plan();
    assert_eq!(
        c.reads(),
        &[Span {
            unit_id: 1,
            kind: RegisterKind::Holding,
            start: 0,
            count: 22
        }]
    );
    assert_eq!(
        c.writes(),
        &[Span {
            unit_id: 1,
            kind: RegisterKind::Holding,
            start: 100,
            count: 10
        }]
    );
}

#[test]
fn server_image_and_client_decode_agree() {
    let c = default_plan();
    let mut image = c.new_image();
    let inputs = sample_inputs();
    c.encode_inputs_into(&inputs, &mut image).unwrap();
    // Exact register contents of the default map (f32 ABCD): 12.5 = 0x41480000.
    assert_eq!(regs(&image, 1, Holding, 0, 2), [0x4148, 0x0000]);
    assert_eq!(regs(&image, 1, Holding, 12, 2), [4242, 3]);
    let blocks = read_all(&c, &image);
    assert_eq!(c.decode_inputs(&blocks), Ok(inputs));

    let outputs = PlcOutputs {
        acceleration_command: -0.375,
        frequency_hz: 0.0995,
        sway_angle: 0.0125,
        daemon_heartbeat: 65535,
        status_word: StatusWord(0b1000_0001),
        hoist_speed_command: -1.25,
    };
    for block in c.encode_outputs(&outputs).unwrap() {
        assert!(image.apply(&block));
    }
    let back = c.decode_outputs_from(&image).unwrap();
    assert_eq!(back.acceleration_command, -0.375);
    assert_eq!(back.frequency_hz, f64::from(0.0995f32));
    assert_eq!(
        (back.daemon_heartbeat, back.status_word),
        (65535, StatusWord(0b1000_0001))
    );
}

#[test]
fn nan_infinity_and_missing_values_decode_as_values() {
    let c = default_plan();
    let mut image = c.new_image();
    let inputs = sample_inputs()
        .with(Signal::SwayAngle, None)
        .with(Signal::TargetPosition, None);
    c.encode_inputs_into(&inputs, &mut image).unwrap();
    // A missing optional value is written as a NaN f32.
    let w = image.read_words(1, RegisterKind::Holding, 8, 2).unwrap();
    assert!(f32::from_bits(u32_from_wire([w[0], w[1]], WordOrder::Abcd)).is_nan());
    let read = |image: &RegisterImage| {
        let blocks = read_all(&c, image);
        c.decode_inputs(&blocks)
    };
    let got = read(&image).unwrap();
    let nan = |s| got.optional(s).is_some_and(f64::is_nan);
    assert!(nan(Signal::SwayAngle), "mapped: a value, NaN");
    assert!(nan(Signal::TargetPosition));
    // +inf on the sway sensor and NaN on the cable length: values too, no error.
    image.write_words(
        1,
        RegisterKind::Holding,
        8,
        &u32_to_wire(f32::INFINITY.to_bits(), WordOrder::Abcd),
    );
    image.write_words(1, RegisterKind::Holding, 4, &[0x7FC0, 0]);
    let got = read(&image).unwrap();
    assert_eq!(got.optional(Signal::SwayAngle), Some(f64::INFINITY));
    assert!(got.number(Signal::CableLength).is_nan());
    assert_eq!(got.number(Signal::TrolleyPosition), 12.5);
    // A sensor the map does not place is absent.
    let c = IoPlan::new(&RegisterMap::default().with(Signal::SwayAngle, None)).unwrap();
    let blocks = read_all(&c, &image);
    assert_eq!(
        c.decode_inputs(&blocks)
            .unwrap()
            .optional(Signal::SwayAngle),
        None
    );
}

/// A non-default map like a real retrofit: other addresses, CDAB floats, input
/// registers, scaled integers, sway sensor as i16 milliradians with 0x8000 = no reading.
fn retrofit_map() -> RegisterMap {
    toml::from_str(include_str!("../testdata/retrofit_map.toml")).unwrap()
}

#[test]
fn retrofit_map_plans_merge_across_small_gaps_only() {
    let c = IoPlan::new(&retrofit_map()).unwrap();
    let reqs: Vec<(RegisterKind, u16, u16)> = c
        .reads()
        .iter()
        .map(|r| (r.kind, r.start, r.count))
        .collect();
    // 300..=304 and 310..=313: the gap 305..=309 is 5 > max_gap 4 -> two requests.
    assert_eq!(
        reqs,
        vec![
            (RegisterKind::Input, 300, 5),
            (RegisterKind::Input, 310, 4),
            (RegisterKind::DiscreteInput, 20, 1),
        ]
    );
    let mut map = retrofit_map();
    map.max_gap = 5;
    let c5 = IoPlan::new(&map).unwrap();
    assert_eq!(c5.reads().len(), 2);
    assert_eq!(c5.reads()[0].count, 14);
    // Writes: 500..=503 contiguous, 510 separate (never written across the gap).
    let w: Vec<(u16, u16)> = c.writes().iter().map(|r| (r.start, r.count)).collect();
    // The heartbeat's block (500..=503) is written last.
    assert_eq!(w, vec![(510, 1), (500, 4)]);
    assert!(c.reads().iter().all(|r| r.unit_id == 7));
}

#[test]
fn retrofit_map_scaled_values_and_sentinel() {
    let c = IoPlan::new(&retrofit_map()).unwrap();
    let mut image = c.new_image();
    let inputs = PlcInputs::default()
        .with(Signal::TrolleyPosition, 41.25)
        .with(Signal::TrolleyVelocity, -2.345)
        .with(Signal::CableLength, 31.337)
        .with(Signal::Mass, 40_750.0)
        .with(Signal::SwayAngle, -0.052)
        .with(Signal::OperatorAcceleration, 0.25)
        .with(Signal::PlcHeartbeat, 17u16)
        .with(Signal::ControlWord, ControlWord(ControlWord::ENABLE));
    c.encode_inputs_into(&inputs, &mut image).unwrap();
    // Exact raw registers.
    assert_eq!(regs(&image, 7, Input, 300, 2), [0x0000, 0x4225]);
    assert_eq!(regs(&image, 7, Input, 302, 1), [(-2345i16) as u16]);
    assert_eq!(regs(&image, 7, Input, 303, 2), [31337, 0]);
    assert_eq!(
        regs(&image, 7, Input, 310, 4),
        [4075, (-52i16) as u16, 750, 17]
    );
    assert_eq!(
        image.read_bits(7, RegisterKind::DiscreteInput, 20, 1),
        Some(&[true][..])
    );
    let blocks = read_all(&c, &image);
    let got = c.decode_inputs(&blocks).unwrap();
    let v = |s| got.number(s);
    assert!((v(Signal::TrolleyVelocity) - -2.345).abs() < 1e-12);
    assert!((v(Signal::CableLength) - 31.337).abs() < 1e-9);
    assert_eq!(v(Signal::Mass), 40_750.0);
    assert!((v(Signal::SwayAngle) - -0.052).abs() < 1e-12);
    assert!((v(Signal::OperatorAcceleration) - 0.25).abs() < 1e-12);
    assert_eq!(
        (got.word(Signal::PlcHeartbeat), got.control_word()),
        (17, ControlWord(ControlWord::ENABLE))
    );

    // No reading: the server writes the sentinel 0x8000, the client decodes NaN (the
    // daemon, not the decoder, decides that the sensor has nothing to say).
    c.encode_inputs_into(&inputs.with(Signal::SwayAngle, None), &mut image)
        .unwrap();
    assert_eq!(regs(&image, 7, Input, 311, 1), [0x8000]);
    let blocks = read_all(&c, &image);
    let got = c.decode_inputs(&blocks).unwrap();
    assert!(got.number(Signal::SwayAngle).is_nan());
    // Not in the retrofit map: the positioning signals decode as absent.
    assert_eq!(
        (
            got.optional(Signal::TargetPosition),
            got.optional(Signal::HoistTarget),
            got.optional(Signal::HoistSpeed)
        ),
        (None, None, None)
    );

    // Outputs: a mass too big for u16*10 is refused on the server side, a too-high
    // frequency on the client side.
    assert!(matches!(
        c.encode_inputs_into(&inputs.with(Signal::Mass, 700_000.0), &mut image),
        Err(EncodeError::OutOfRange {
            signal: Signal::Mass,
            ..
        })
    ));
    let out = PlcOutputs {
        acceleration_command: 0.3,
        frequency_hz: 7.0,
        sway_angle: 0.0,
        daemon_heartbeat: 1,
        status_word: StatusWord(1),
        hoist_speed_command: 0.0,
    };
    let e = c.encode_outputs(&out).unwrap_err();
    assert!(e.to_string().contains("plc.map.frequency_hz"), "{e}");
    let blocks = c
        .encode_outputs(&PlcOutputs {
            frequency_hz: 0.1234,
            ..out
        })
        .unwrap();
    assert_eq!(blocks.len(), 2);
    assert_eq!((blocks[0].start, blocks[1].start), (510, 500));
    assert_eq!(
        blocks[1].data,
        Block::Words({
            let [a, b] = u32_to_wire(0.3f32.to_bits(), WordOrder::Dcba);
            vec![a, b, 1234, 1]
        })
    );
    assert_eq!(blocks[0].data, Block::Words(vec![1]));
}

#[test]
fn a_sentinel_on_a_required_signal_reads_as_nan() {
    let mut map = retrofit_map();
    if let Some(m) = map.spec_mut(Signal::Mass).as_mut() {
        m.sentinel = Some(0xFFFF);
    }
    let c = IoPlan::new(&map).unwrap();
    let mut image = c.new_image();
    c.encode_inputs_into(&PlcInputs::default().with(Signal::Mass, 1000.0), &mut image)
        .unwrap();
    image.write_words(7, RegisterKind::Input, 310, &[0xFFFF]);
    let blocks = read_all(&c, &image);
    assert!(c
        .decode_inputs(&blocks)
        .unwrap()
        .number(Signal::Mass)
        .is_nan());
    // And the server writes a NaN mass as that sentinel.
    c.encode_inputs_into(
        &PlcInputs::default().with(Signal::Mass, f64::NAN),
        &mut image,
    )
    .unwrap();
    assert_eq!(regs(&image, 7, Input, 310, 1), [0xFFFF]);
}

#[test]
fn malformed_responses_are_errors_not_panics() {
    let c = default_plan();
    assert!(matches!(
        c.decode_inputs(&[]),
        Err(DecodeError::ResponseCount { .. })
    ));
    assert!(matches!(
        c.decode_inputs(&[Block::Words(vec![0; 21])]),
        Err(DecodeError::ShortResponse {
            expected: 22,
            got: 21,
            ..
        })
    ));
    assert!(matches!(
        c.decode_inputs(&[Block::Bits(vec![false; 22])]),
        Err(DecodeError::WrongShape { .. })
    ));
    // Longer than asked is tolerated (the extra is ignored).
    assert!(c.decode_inputs(&[Block::Words(vec![0; 30])]).is_ok());
}

#[test]
fn coil_heartbeat_toggles_and_status_bit() {
    let coil = |address| SignalSpec {
        kind: RegisterKind::Coil,
        value_type: None,
        ..SignalSpec::holding_u16(address)
    };
    let map = RegisterMap::default()
        .with(Signal::DaemonHeartbeat, Some(coil(0)))
        .with(Signal::StatusWord, Some(coil(1)));
    let c = IoPlan::new(&map).unwrap();
    let w: Vec<(RegisterKind, u16, u16)> = c
        .writes()
        .iter()
        .map(|r| (r.kind, r.start, r.count))
        .collect();
    assert_eq!(
        w,
        vec![
            (RegisterKind::Holding, 100, 6),
            (RegisterKind::Holding, 108, 2),
            (RegisterKind::Coil, 0, 2)
        ]
    );
    let out = PlcOutputs {
        daemon_heartbeat: 3,
        status_word: StatusWord(0b10),
        ..PlcOutputs::default()
    };
    let blocks = c.encode_outputs(&out).unwrap();
    assert_eq!(blocks[2].data, Block::Bits(vec![true, false]));
}

#[test]
fn server_ownership_checks() {
    let c = default_plan();
    assert!(c.is_daemon_writable(1, RegisterKind::Holding, 100, 10));
    assert!(!c.is_daemon_writable(1, RegisterKind::Holding, 100, 11));
    assert!(!c.is_daemon_writable(1, RegisterKind::Holding, 0, 1));
    assert!(!c.is_daemon_writable(2, RegisterKind::Holding, 100, 1));
    assert!(c.is_readable(1, RegisterKind::Holding, 0, 22));
    assert!(c.is_readable(1, RegisterKind::Holding, 104, 4));
    assert!(!c.is_readable(1, RegisterKind::Holding, 0, 23));
    assert!(!c.is_readable(1, RegisterKind::Input, 0, 1));
    assert!(!c.is_readable(1, RegisterKind::Holding, 65535, 0));
}
