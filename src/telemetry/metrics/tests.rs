//! Unit tests of `metrics` (the module's private items through `super::*`).

use super::*;

fn sample_value(text: &str, series: &str) -> f64 {
    let line = text
        .lines()
        .find(|l| !l.starts_with('#') && l.rsplit_once(' ').map(|(s, _)| s) == Some(series))
        .unwrap_or_else(|| panic!("series {series} missing in\n{text}"));
    line.rsplit_once(' ').unwrap().1.parse().unwrap()
}

fn sample(duration_ms: u64, mode: Mode) -> CycleSample {
    CycleSample {
        duration: Duration::from_millis(duration_ms),
        trolley_position: 12.5,
        trolley_velocity: 1.5,
        hoist_length: 25.0,
        mass: 30_000.0,
        operator_demand: 0.4,
        command: 0.31,
        sway_angle: -0.02,
        frequency_hz: 0.0991,
        rigid_frequency_hz: 0.0997,
        mode,
    }
}

#[test]
fn rejects_zero_period() {
    assert!(matches!(
        Metrics::new(Duration::ZERO),
        Err(MetricsError::InvalidCyclePeriod(_))
    ));
}

#[test]
fn buckets_scale_with_period() {
    let m = Metrics::new(Duration::from_millis(10)).unwrap();
    let text = m.encode();
    for (bound, f) in ["0.0001", "0.0002", "0.0005", "0.001", "0.002", "0.005"]
        .iter()
        .zip(CYCLE_BUCKET_FACTORS)
    {
        let series = format!("antisway_cycle_duration_seconds_bucket{{le=\"{bound}\"}}");
        assert_eq!(sample_value(&text, &series), 0.0, "factor {f}");
    }
    // 1 kHz: the 1x bucket is 1 ms.
    let m = Metrics::new(Duration::from_millis(1)).unwrap();
    m.observe_cycle(&sample(0, Mode::Active)); // 0 s lands in the lowest bucket
    let text = m.encode();
    assert_eq!(
        sample_value(
            &text,
            "antisway_cycle_duration_seconds_bucket{le=\"0.001\"}"
        ),
        1.0
    );
    assert_eq!(sample_value(&text, "antisway_cycle_period_seconds"), 0.001);
}

#[test]
fn observe_cycle_publishes_every_signal() {
    let m = Metrics::new(Duration::from_millis(10)).unwrap();
    m.observe_cycle(&sample(3, Mode::Active));
    m.observe_cycle(&sample(12, Mode::Active));
    let t = m.encode();
    assert_eq!(m.cycles(), 2);
    assert_eq!(sample_value(&t, "antisway_cycles_total"), 2.0);
    assert_eq!(
        sample_value(&t, "antisway_cycle_duration_seconds_count"),
        2.0
    );
    assert!((sample_value(&t, "antisway_cycle_duration_seconds_sum") - 0.015).abs() < 1e-12);
    // 3 ms <= 5 ms (0.5 x period) bucket; 12 ms only in the 20 ms (2x) bucket and above.
    assert_eq!(
        sample_value(&t, "antisway_cycle_duration_seconds_bucket{le=\"0.005\"}"),
        1.0
    );
    assert_eq!(
        sample_value(&t, "antisway_cycle_duration_seconds_bucket{le=\"0.01\"}"),
        1.0
    );
    assert_eq!(
        sample_value(&t, "antisway_cycle_duration_seconds_bucket{le=\"0.02\"}"),
        2.0
    );
    assert_eq!(sample_value(&t, "antisway_hoist_length_meters"), 25.0);
    assert_eq!(sample_value(&t, "antisway_load_mass_grams"), 30_000_000.0);
    assert_eq!(sample_value(&t, "antisway_trolley_position_meters"), 12.5);
    assert_eq!(
        sample_value(&t, "antisway_trolley_velocity_meters_per_second"),
        1.5
    );
    assert_eq!(
        sample_value(
            &t,
            "antisway_command_acceleration_meters_per_second_squared"
        ),
        0.31
    );
    assert_eq!(
        sample_value(&t, "antisway_operator_demand_meters_per_second_squared"),
        0.4
    );
    assert_eq!(sample_value(&t, "antisway_sway_angle_radians"), -0.02);
    assert_eq!(sample_value(&t, "antisway_sway_frequency_hertz"), 0.0991);
    assert_eq!(
        sample_value(&t, "antisway_sway_frequency_rigid_hertz"),
        0.0997
    );
    assert!((sample_value(&t, "antisway_sway_period_seconds") - 1.0 / 0.0991).abs() < 1e-9);
}

#[test]
fn signal_gauges_are_nan_before_first_cycle() {
    let t = Metrics::new(Duration::from_millis(10)).unwrap().encode();
    assert!(sample_value(&t, "antisway_sway_frequency_hertz").is_nan());
    assert!(sample_value(&t, "antisway_hoist_length_meters").is_nan());
    assert_eq!(sample_value(&t, "antisway_plc_connected"), 0.0);
    assert_eq!(sample_value(&t, "antisway_mode{mode=\"off\"}"), 1.0);
}

#[test]
fn status_bits_are_one_gauge_per_bit() {
    let m = Metrics::new(Duration::from_millis(10)).unwrap();
    let bit =
        |t: &str, name: &str| sample_value(t, &format!("antisway_status_bit{{bit=\"{name}\"}}"));
    assert_eq!(bit(&m.encode(), "command_limited"), 0.0);
    m.set_status_bits(StatusWord::ACTIVE | StatusWord::COMMAND_LIMITED | StatusWord::SENSORLESS);
    let t = m.encode();
    for (mask, name) in STATUS_BITS {
        let on =
            mask & (StatusWord::ACTIVE | StatusWord::COMMAND_LIMITED | StatusWord::SENSORLESS) != 0;
        assert_eq!(bit(&t, name), if on { 1.0 } else { 0.0 }, "{name}");
    }
    m.set_status_bits(StatusWord::SWAY_SENSOR_REJECTED);
    let t = m.encode();
    assert_eq!(bit(&t, "sway_sensor_rejected"), 1.0);
    assert_eq!(bit(&t, "command_limited"), 0.0);
    assert!(sample_value(&t, "antisway_payload_offset_meters").is_nan());
    m.set_payload_offset(-0.25);
    assert_eq!(
        sample_value(&m.encode(), "antisway_payload_offset_meters"),
        -0.25
    );
}

#[test]
fn zero_frequency_gives_nan_period() {
    let m = Metrics::new(Duration::from_millis(10)).unwrap();
    m.set_frequency(0.0, 0.1);
    assert!(sample_value(&m.encode(), "antisway_sway_period_seconds").is_nan());
}

#[test]
fn mode_is_a_state_set_with_exactly_one_true() {
    let m = Metrics::new(Duration::from_millis(10)).unwrap();
    for mode in Mode::ALL {
        m.set_mode(mode);
        let t = m.encode();
        let mut ones = 0;
        for other in Mode::ALL {
            let v = sample_value(&t, &format!("antisway_mode{{mode=\"{}\"}}", other.as_str()));
            assert_eq!(v, if other == mode { 1.0 } else { 0.0 });
            ones += v as i32;
        }
        assert_eq!(ones, 1);
    }
}

#[test]
fn counters_by_label() {
    let m = Metrics::new(Duration::from_millis(10)).unwrap();
    let t0 = m.encode();
    // Every label child exists at 0 before anything happened.
    for k in ModbusErrorKind::ALL {
        let s = format!("antisway_modbus_errors_total{{kind=\"{}\"}}", k.as_str());
        assert_eq!(sample_value(&t0, &s), 0.0);
    }
    for s in Signal::inputs() {
        let s = format!("antisway_invalid_inputs_total{{signal=\"{}\"}}", s.name());
        assert_eq!(sample_value(&t0, &s), 0.0);
    }
    assert!(
        !t0.contains("antisway_invalid_inputs_total{signal=\"status_word\"}"),
        "outputs are never invalid inputs"
    );
    m.declare_fault_reasons(["plc_unreachable", "stale_input"]);
    let t0 = m.encode();
    for r in ["plc_unreachable", "stale_input"] {
        let s = format!("antisway_faults_total{{reason=\"{r}\"}}");
        assert_eq!(sample_value(&t0, &s), 0.0);
    }

    for _ in 0..3 {
        m.modbus_request(ModbusOp::Read);
    }
    m.modbus_request(ModbusOp::Write);
    m.modbus_error(ModbusErrorKind::Timeout);
    m.modbus_error(ModbusErrorKind::Timeout);
    m.modbus_error(ModbusErrorKind::Exception);
    m.plc_reconnected();
    m.cycle_overrun();
    m.ticks_skipped(4);
    m.invalid_input(Signal::Mass);
    m.invalid_input(Signal::StatusWord);
    m.fault("plc_unreachable");
    m.fault("a_new_reason");
    let t = m.encode();
    assert_eq!(
        sample_value(&t, "antisway_modbus_requests_total{op=\"read\"}"),
        3.0
    );
    assert_eq!(
        sample_value(&t, "antisway_modbus_requests_total{op=\"write\"}"),
        1.0
    );
    assert_eq!(
        sample_value(&t, "antisway_modbus_errors_total{kind=\"timeout\"}"),
        2.0
    );
    assert_eq!(
        sample_value(&t, "antisway_modbus_errors_total{kind=\"exception\"}"),
        1.0
    );
    assert_eq!(
        sample_value(&t, "antisway_modbus_errors_total{kind=\"decode\"}"),
        0.0
    );
    assert_eq!(sample_value(&t, "antisway_plc_reconnects_total"), 1.0);
    assert_eq!(sample_value(&t, "antisway_plc_connected"), 1.0);
    assert_eq!(sample_value(&t, "antisway_cycle_overruns_total"), 1.0);
    assert_eq!(sample_value(&t, "antisway_skipped_ticks_total"), 4.0);
    assert_eq!(
        sample_value(&t, "antisway_invalid_inputs_total{signal=\"mass\"}"),
        1.0
    );
    assert_eq!(
        sample_value(&t, "antisway_faults_total{reason=\"plc_unreachable\"}"),
        1.0
    );
    assert_eq!(
        sample_value(&t, "antisway_faults_total{reason=\"a_new_reason\"}"),
        1.0
    );
    m.set_plc_connected(false);
    assert_eq!(sample_value(&m.encode(), "antisway_plc_connected"), 0.0);
}

#[test]
fn build_info_carries_the_crate_version() {
    let t = Metrics::new(Duration::from_millis(10)).unwrap().encode();
    let s = format!(
        "antisway_build_info{{version=\"{}\"}}",
        env!("CARGO_PKG_VERSION")
    );
    assert_eq!(sample_value(&t, &s), 1.0);
}

#[test]
fn every_metric_is_prefixed_and_counters_end_in_total() {
    let m = Metrics::new(Duration::from_millis(10)).unwrap();
    for mf in m.registry().gather() {
        // The standard process_* names are shared by every Prometheus client library.
        assert!(
            mf.name().starts_with("antisway_") || mf.name().starts_with("process_"),
            "{}",
            mf.name()
        );
        if mf.get_field_type() == prometheus::proto::MetricType::COUNTER {
            assert!(mf.name().ends_with("_total"), "{}", mf.name());
        }
    }
}
