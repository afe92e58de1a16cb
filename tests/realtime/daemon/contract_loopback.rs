//! The daemon's PLC contract over real loopback Modbus TCP, against a register-image PLC
//! whose inputs the test sets: modes through the control word, SHADOW writes the operator
//! demand, frozen heartbeat and invalid values -> FAULT with the right bits and bypass =
//! the operator demand, automatic recovery, one log line per change, the counters,
//! SIGTERM writes the bypass status and exits 0, and promtool accepts /metrics. The same
//! contract cycle by cycle, without sockets: `tests/offline/daemon/contract_cycles.rs`.

use std::time::Duration;

use crate::common::{free_port, metric, wait_until, Daemon, TestPlc};
use antisway::plc::StatusWord as W;

const CW: usize = 13;
const DEMAND: usize = 10;
const CMD: usize = 100;
const FREQ: usize = 102;
const HB: usize = 106;
const STATUS: usize = 107;

fn start() -> (TestPlc, Daemon) {
    let plc = TestPlc::start(free_port());
    plc.image.set_f32(DEMAND, 0.3);
    let d = Daemon::start(plc.addr, &[("ANTISWAY__CYCLE__RECOVERY_CYCLES", "10")]);
    (plc, d)
}

#[test]
fn modes_follow_the_control_word_and_shadow_writes_the_demand_over_loopback_modbus() {
    let (plc, mut d) = start();
    let img = &plc.image;
    // OFF: heartbeat counting, no mode bits, command = operator demand
    let hb0 = img.u16(HB);
    assert!(
        wait_until(Duration::from_secs(5), || img.u16(HB).wrapping_sub(hb0)
            > 20)
        .is_some(),
        "daemon heartbeat not advancing; log:\n{}",
        d.log_text()
    );
    assert_eq!(
        img.u16(STATUS) & (W::ACTIVE | W::SHADOW | W::FAULT),
        0,
        "{:#x}",
        img.u16(STATUS)
    );
    assert_eq!(img.f32(CMD), 0.3);

    // SHADOW: bit 1, command still exactly the demand, frequency published (Eq. 47)
    img.set_u16(CW, 0b10);
    assert!(wait_until(Duration::from_secs(2), || img.u16(STATUS) & W::SHADOW != 0).is_some());
    std::thread::sleep(Duration::from_millis(100));
    assert_eq!(img.u16(STATUS) & W::ACTIVE, 0);
    assert_eq!(img.f32(CMD), 0.3, "SHADOW writes the operator demand");
    let p = antisway::model::CraneParams::default();
    let eq47 = antisway::model::elastic_omega_sq(&p, 25.0, 30_000.0).sqrt() / std::f64::consts::TAU;
    let f = f64::from(img.f32(FREQ));
    assert!(
        (f - eq47).abs() / eq47 < 0.01,
        "frequency {f} vs Eq. 47 {eq47}"
    );

    // ACTIVE: bit 0; the command is the controller's, finite and within the 1 m/s^2 limit
    img.set_u16(CW, 0b01);
    assert!(wait_until(Duration::from_secs(2), || img.u16(STATUS) & W::ACTIVE != 0).is_some());
    for _ in 0..50 {
        let c = img.f32(CMD);
        assert!(c.is_finite() && c.abs() <= 1.0, "command {c}");
        std::thread::sleep(Duration::from_millis(5));
    }
    let m = d.metrics();
    assert_eq!(
        metric(&m, "antisway_mode{mode=\"active\"}"),
        Some(1.0),
        "{m}"
    );

    // back to OFF (after the bumpless transfer-out)
    img.set_u16(CW, 0);
    assert!(wait_until(Duration::from_secs(3), || img.u16(STATUS)
        & (W::ACTIVE | W::SHADOW)
        == 0)
    .is_some());
    std::thread::sleep(Duration::from_millis(50));
    assert_eq!(img.f32(CMD), 0.3);

    let log = d.log_text_with("mode active -> off", Duration::from_secs(2));
    for t in [
        "mode off -> shadow",
        "mode shadow -> active",
        "mode active -> off",
    ] {
        assert_eq!(
            log.matches(t).count(),
            1,
            "expected one `{t}` line in\n{log}"
        );
    }
    assert_eq!(d.terminate(), Some(0));
}

#[test]
fn frozen_heartbeat_and_invalid_values_fault_then_recover() {
    let (plc, mut d) = start();
    let img = &plc.image;
    img.set_u16(CW, 0b01);
    assert!(
        wait_until(Duration::from_secs(5), || img.u16(STATUS) & W::ACTIVE != 0).is_some(),
        "never ACTIVE; log:\n{}",
        d.log_text()
    );

    // frozen PLC heartbeat: FAULT + stale bit after 500 ms, not before ~400 ms
    plc.freeze_heartbeat
        .store(true, std::sync::atomic::Ordering::Relaxed);
    let took =
        wait_until(Duration::from_secs(3), || img.u16(STATUS) & W::FAULT != 0).expect("no FAULT");
    assert!(took >= Duration::from_millis(400), "tripped after {took:?}");
    assert_eq!(
        img.u16(STATUS) & (W::STALE_INPUT | W::ACTIVE),
        W::STALE_INPUT
    );
    let hb = img.u16(HB);
    std::thread::sleep(Duration::from_millis(50));
    assert_ne!(img.u16(HB), hb, "daemon heartbeat keeps counting in FAULT");
    let (code, body) = d.readyz();
    assert_eq!(code, 503, "{body}");
    plc.freeze_heartbeat
        .store(false, std::sync::atomic::Ordering::Relaxed);
    assert!(wait_until(Duration::from_secs(3), || img.u16(STATUS) & W::ACTIVE != 0).is_some());
    assert_eq!(d.readyz().0, 200);

    // NaN from the (mapped) sway sensor: dropped, status bit 8, no FAULT, still ACTIVE
    img.set_f32(8, f32::NAN);
    assert!(
        wait_until(Duration::from_secs(2), || img.u16(STATUS)
            & W::SWAY_SENSOR_REJECTED
            != 0)
        .is_some(),
        "bit 8 never set: {:#x}",
        img.u16(STATUS)
    );
    assert_eq!(img.u16(STATUS) & (W::ACTIVE | W::FAULT), W::ACTIVE);
    img.set_f32(8, 0.0);
    assert!(wait_until(Duration::from_secs(2), || img.u16(STATUS)
        & W::SWAY_SENSOR_REJECTED
        == 0)
    .is_some());

    // NaN mass (after the bounded hold): FAULT + invalid bit; bypass writes exactly the
    // operator demand, never NaN and never 0
    img.set_f32(6, f32::NAN);
    assert!(wait_until(Duration::from_secs(2), || img.u16(STATUS)
        & W::INVALID_INPUT
        != 0)
    .is_some());
    for _ in 0..40 {
        assert_eq!(img.f32(CMD), 0.3, "bypass command = operator demand");
        assert_eq!(img.u16(STATUS) & W::ACTIVE, 0);
        std::thread::sleep(Duration::from_millis(5));
    }
    img.set_f32(6, 30_000.0);
    assert!(wait_until(Duration::from_secs(3), || img.u16(STATUS) & W::ACTIVE != 0).is_some());

    let m = d.metrics();
    assert_eq!(
        metric(&m, "antisway_faults_total{reason=\"plc_heartbeat_frozen\"}"),
        Some(1.0),
        "{m}"
    );
    assert_eq!(
        metric(&m, "antisway_faults_total{reason=\"invalid_input\"}"),
        Some(1.0),
        "{m}"
    );
    let log = d.log_text();
    assert_eq!(
        log.matches("FAULT: PLC heartbeat frozen").count(),
        1,
        "{log}"
    );
    assert_eq!(
        log.matches("FAULT: invalid input: mass").count(),
        1,
        "{log}"
    );
    assert_eq!(log.matches("recovered from").count(), 2, "{log}");
    assert!(
        metric(&m, "antisway_invalid_inputs_total{signal=\"mass\"}").unwrap_or(0.0) >= 10.0,
        "every cycle without a usable mass is counted: {m}"
    );
    assert!(
        metric(
            &m,
            "antisway_invalid_inputs_total{signal=\"plc_heartbeat\"}"
        )
        .unwrap_or(0.0)
            >= 1.0,
        "{m}"
    );
    assert!(
        metric(&m, "antisway_invalid_inputs_total{signal=\"sway_angle\"}").unwrap_or(0.0) >= 1.0,
        "a dropped sway reading is counted: {m}"
    );
    // Every fault reason of the daemon's fault type is exported before it happens.
    assert_eq!(
        metric(&m, "antisway_faults_total{reason=\"authority_exceeded\"}"),
        Some(0.0),
        "{m}"
    );

    // SIGTERM: bypass status written at once (ACTIVE cleared, command = demand), exit 0
    assert_eq!(d.terminate(), Some(0), "{}", d.log_text());
    assert_eq!(img.u16(STATUS), 0);
    assert_eq!(img.f32(CMD), 0.3);
}

#[test]
fn plc_gone_and_back_faults_then_reconnects_and_metrics_pass_promtool() {
    let (mut plc, d) = start();
    plc.image.set_u16(CW, 0b01);
    assert!(
        wait_until(Duration::from_secs(5), || plc.image.u16(STATUS) & W::ACTIVE
            != 0)
        .is_some()
    );
    plc.stop();
    // while gone: the daemon keeps running, /readyz 503, mode fault in metrics
    assert!(
        wait_until(Duration::from_secs(2), || d.readyz().0 == 503).is_some(),
        "readyz stayed ready"
    );
    // a 3 s outage: the reconnect backoff reaches its 1 s cap
    std::thread::sleep(Duration::from_millis(3000));
    let m = d.metrics();
    assert_eq!(
        metric(&m, "antisway_mode{mode=\"fault\"}"),
        Some(1.0),
        "{m}"
    );
    assert_eq!(metric(&m, "antisway_plc_connected"), Some(0.0), "{m}");
    assert!(d.readyz().1.contains("not ready"));
    plc.restart();
    let took = wait_until(Duration::from_secs(5), || {
        plc.image.u16(STATUS) & W::ACTIVE != 0
    })
    .expect("never ACTIVE again");
    eprintln!("reconnected and ACTIVE {took:?} after the PLC came back");
    assert!(took < Duration::from_secs(2), "took {took:?}");
    assert!(wait_until(Duration::from_secs(1), || d.readyz().0 == 200).is_some());
    let m = d.metrics();
    assert!(
        metric(&m, "antisway_plc_reconnects_total").unwrap_or(0.0) >= 1.0,
        "{m}"
    );

    crate::common::promtool_check(&m);
}
