//! The simulated crane PLC over real Modbus TCP on loopback, with tokio-modbus as the
//! client: decoded values are the plant's, exceptions are the documented ones, several
//! clients are served at once, and the PLC contract (heartbeat watchdog, status word,
//! control word) decides who drives the trolley.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use antisway::plc::value::{u32_from_wire, u32_to_wire};
use antisway::plc::{Block, ControlWord, IoPlan, RegisterMap, Signal, StatusWord, WordOrder};
use antisway::settings::SimSettings;
use antisway::sim::plc_logic::{fallback, DriveSource};
use antisway::sim::sim_registers::{faults, TRUTH_LEN};
use antisway::sim::{RunningSim, SimServer, SimSnapshot};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio_modbus::client::Context;
use tokio_modbus::prelude::*;
use StatusWord as W;

async fn start(settings: SimSettings) -> RunningSim {
    let s = SimSettings {
        bind: "127.0.0.1:0".into(),
        ..settings
    };
    SimServer::from_settings(&s).await.unwrap().spawn()
}

async fn connect(addr: SocketAddr) -> Context {
    tcp::connect_slave(addr, Slave(1)).await.unwrap()
}

fn f32_of(w: &[u16]) -> f32 {
    f32::from_bits(u32_from_wire([w[0], w[1]], WordOrder::Abcd))
}

async fn read_inputs(ctx: &mut Context) -> antisway::plc::PlcInputs {
    let plan = IoPlan::new(&RegisterMap::default()).unwrap();
    let mut blocks = Vec::new();
    for r in plan.reads() {
        let w = ctx
            .read_holding_registers(r.start, r.count)
            .await
            .unwrap()
            .unwrap();
        blocks.push(Block::Words(w));
    }
    plan.decode_inputs(&blocks).unwrap()
}

/// Crane time from the truth block [s].
async fn crane_time(ctx: &mut Context) -> f64 {
    let w = ctx.read_input_registers(300, 2).await.unwrap().unwrap();
    f64::from(f32_of(&w))
}

/// The daemon's output block 100..=107: command, frequency, sway, heartbeat, status.
fn daemon_block(cmd: f32, hb: u16, status: u16) -> Vec<u16> {
    let [a, b] = u32_to_wire(cmd.to_bits(), WordOrder::Abcd);
    let [f0, f1] = u32_to_wire(0.1f32.to_bits(), WordOrder::Abcd);
    vec![a, b, f0, f1, 0, 0, hb, status]
}

/// Polls the handle until `pred` holds (or panics after `timeout` of wall time).
async fn wait_for(
    sim: &RunningSim,
    timeout: Duration,
    pred: impl Fn(&SimSnapshot) -> bool,
) -> SimSnapshot {
    let t0 = Instant::now();
    loop {
        let s = sim.handle().snapshot();
        if pred(&s) {
            return s;
        }
        assert!(t0.elapsed() < timeout, "condition not reached: {s:#?}");
        tokio::time::sleep(Duration::from_millis(2)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn our_client_decodes_the_plant() {
    let sim = start(SimSettings::default()).await;
    let mut ctx = connect(sim.local_addr()).await;
    // The container cycle starts by picking up a 40 t box at 30 m of cable (hoist 15..30 m);
    // the load cell takes the pick-up over `LOAD_TRANSFER_TIME` (1 s), so read after it.
    tokio::time::sleep(Duration::from_millis(1200)).await;
    let a = read_inputs(&mut ctx).await;
    let t_a = crane_time(&mut ctx).await;
    let snap = sim.handle().snapshot();
    assert!(
        (15.0..=30.0).contains(&a.number(Signal::CableLength)),
        "{a:?}"
    );
    assert!((a.number(Signal::CableLength) - snap.truth.cable_length).abs() < 0.05);
    // Load cell: 40 t with 200 kg noise.
    assert!((a.number(Signal::Mass) - 40_000.0).abs() < 1_200.0, "{a:?}");
    assert!((a.number(Signal::Mass) - snap.truth.mass).abs() < 1_200.0);
    // Sway sensor fitted, payload nearly still during the pick-up.
    let sway = a.optional(Signal::SwayAngle).unwrap();
    assert!(sway.abs() < 0.01, "{sway}");
    assert!(a.number(Signal::OperatorAcceleration).abs() <= 0.5 + 1e-6);
    assert_eq!(a.control_word(), ControlWord(1));
    assert!(
        a.number(Signal::TrolleyPosition).abs() < 1e-3
            && a.number(Signal::TrolleyVelocity).abs() < 1e-3
    );

    // The heartbeat counts PLC scans: one per 10 ms of crane time.
    tokio::time::sleep(Duration::from_millis(200)).await;
    let b = read_inputs(&mut ctx).await;
    let t_b = crane_time(&mut ctx).await;
    let beats = b
        .word(Signal::PlcHeartbeat)
        .wrapping_sub(a.word(Signal::PlcHeartbeat));
    let scans = ((t_b - t_a) / 0.01).round();
    assert!(beats >= 10, "{beats}");
    assert!(
        (f64::from(beats) - scans).abs() <= 2.0,
        "{beats} beats in {scans} scans"
    );
    // Crane time runs with the wall clock at speed 1 (and the truth block agrees).
    assert!(t_b > t_a + 0.1, "{t_a} -> {t_b}");
    let snap = sim.handle().snapshot();
    assert!((snap.time - t_b).abs() < 0.05);
    assert_eq!(snap.source, DriveSource::Operator);
    assert_eq!(
        snap.fallback_reasons & fallback::NO_HEARTBEAT,
        fallback::NO_HEARTBEAT
    );
    sim.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn exceptions_for_bad_requests_and_plc_owned_writes() {
    let sim = start(SimSettings::default()).await;
    let addr = sim.local_addr();
    let mut ctx = connect(addr).await;
    let ill_addr = Some(ExceptionCode::IllegalDataAddress);
    let ill_value = Some(ExceptionCode::IllegalDataValue);
    // Not served.
    assert_eq!(
        ctx.read_holding_registers(22, 1).await.unwrap().err(),
        ill_addr
    );
    assert_eq!(
        ctx.read_holding_registers(0, 23).await.unwrap().err(),
        ill_addr
    );
    assert_eq!(
        ctx.read_holding_registers(65535, 2).await.unwrap().err(),
        ill_addr
    );
    assert_eq!(
        ctx.read_input_registers(0, 1).await.unwrap().err(),
        ill_addr
    );
    assert_eq!(
        ctx.read_input_registers(300, TRUTH_LEN + 1)
            .await
            .unwrap()
            .err(),
        ill_addr
    );
    assert_eq!(ctx.read_coils(0, 1).await.unwrap().err(), ill_addr);
    // Quantity out of the Modbus limits.
    assert_eq!(
        ctx.read_holding_registers(0, 0).await.unwrap().err(),
        ill_value
    );
    assert_eq!(
        ctx.read_holding_registers(0, 126).await.unwrap().err(),
        ill_value
    );
    // PLC-owned registers cannot be written, and nothing changes.
    let before = ctx.read_holding_registers(4, 2).await.unwrap().unwrap();
    assert_eq!(
        ctx.write_single_register(4, 0).await.unwrap().err(),
        ill_addr
    );
    assert_eq!(
        ctx.write_multiple_registers(4, &[0, 0])
            .await
            .unwrap()
            .err(),
        ill_addr
    );
    assert_eq!(
        ctx.write_single_register(13, 0).await.unwrap().err(),
        ill_addr
    );
    assert_eq!(
        ctx.write_single_register(12, 0).await.unwrap().err(),
        ill_addr,
        "heartbeat"
    );
    // A block reaching past the daemon outputs (110 is not served).
    assert_eq!(
        ctx.write_multiple_registers(108, &[1, 2, 3])
            .await
            .unwrap()
            .err(),
        ill_addr
    );
    let after = ctx.read_holding_registers(4, 2).await.unwrap().unwrap();
    assert_eq!(f32_of(&before), 30.0);
    assert_eq!(f32_of(&after), 30.0);
    // Daemon outputs and the panel are writable and read back.
    ctx.write_multiple_registers(100, &daemon_block(0.25, 9, 0))
        .await
        .unwrap()
        .unwrap();
    let back = ctx.read_holding_registers(100, 8).await.unwrap().unwrap();
    assert_eq!(back, daemon_block(0.25, 9, 0));
    ctx.masked_write_register(107, 0xFFFF, 0x0000)
        .await
        .unwrap()
        .unwrap();
    assert_eq!(
        ctx.read_write_multiple_registers(106, 2, 106, &[10, 0])
            .await
            .unwrap()
            .unwrap(),
        vec![10, 0]
    );
    // Unsupported function codes and unknown units.
    assert_eq!(
        ctx.call(Request::ReportServerId).await.unwrap().err(),
        Some(ExceptionCode::IllegalFunction)
    );
    ctx.set_slave(Slave(7));
    assert_eq!(
        ctx.read_holding_registers(0, 1).await.unwrap(),
        Err(ExceptionCode::GatewayTargetDevice)
    );
    // Unit 255 (the Modbus TCP "no unit") is the map's unit.
    ctx.set_slave(Slave(255));
    assert_eq!(
        ctx.read_holding_registers(4, 2)
            .await
            .unwrap()
            .unwrap()
            .len(),
        2
    );
    let stats = sim.handle().stats();
    assert!(stats.exceptions >= 14, "{stats:?}");
    sim.stop().await.unwrap();
}

/// Raw frames: a custom function code gets exception 01; frames the codec cannot decode
/// (a quantity/byte-count mismatch, an overflowing quantity) close that connection only.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn malformed_frames_do_not_take_the_server_down() {
    // Count panics anywhere in the process (a connection task would be one).
    static PANICS: AtomicUsize = AtomicUsize::new(0);
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        PANICS.fetch_add(1, Ordering::SeqCst);
        previous(info);
    }));
    let sim = start(SimSettings::default()).await;
    let addr = sim.local_addr();
    let frame = |tid: u16, pdu: &[u8]| {
        let mut f = Vec::new();
        f.extend_from_slice(&tid.to_be_bytes());
        f.extend_from_slice(&[0, 0]);
        f.extend_from_slice(&(pdu.len() as u16 + 1).to_be_bytes());
        f.push(1);
        f.extend_from_slice(pdu);
        f
    };
    let mut s = tokio::net::TcpStream::connect(addr).await.unwrap();
    s.write_all(&frame(1, &[0x41, 0x12, 0x34])).await.unwrap();
    let mut resp = [0u8; 9];
    s.read_exact(&mut resp).await.unwrap();
    assert_eq!(&resp[7..], &[0xC1, 0x01], "custom FC -> IllegalFunction");
    // FC 03 with quantity 0 and with quantity 0xFFFF: IllegalDataValue.
    for q in [0u16, 0xFFFF] {
        let [q0, q1] = q.to_be_bytes();
        s.write_all(&frame(2, &[0x03, 0, 0, q0, q1])).await.unwrap();
        s.read_exact(&mut resp).await.unwrap();
        assert_eq!(&resp[7..], &[0x83, 0x03], "quantity {q}");
    }
    for bad in [
        // FC 16, quantity 0x8000, byte count 0 (quantity * 2 overflows 16 bits).
        vec![0x10, 0x00, 0x64, 0x80, 0x00, 0x00],
        // FC 16, quantity 2, byte count 3.
        vec![0x10, 0x00, 0x64, 0x00, 0x02, 0x03, 1, 2, 3],
        // FC 0x2B with an unknown MEI type.
        vec![0x2B, 0x0D, 0x01, 0x00],
        // An exception function code as a request.
        vec![0x83, 0x02],
    ] {
        let mut s = tokio::net::TcpStream::connect(addr).await.unwrap();
        s.write_all(&frame(3, &bad)).await.unwrap();
        let mut buf = [0u8; 16];
        let n = tokio::time::timeout(Duration::from_secs(2), s.read(&mut buf))
            .await
            .expect("the server answers or closes")
            .unwrap_or(0);
        assert_eq!(n, 0, "{bad:02X?}: connection closed without an answer");
    }
    // Everyone else is still served, and nothing panicked on the way.
    let mut ctx = connect(addr).await;
    let a = read_inputs(&mut ctx).await;
    assert_eq!(a.number(Signal::CableLength), 30.0);
    assert_eq!(PANICS.load(Ordering::SeqCst), 0);
    sim.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn several_clients_at_once() {
    let sim = start(SimSettings::default()).await;
    let addr = sim.local_addr();
    let mut tasks = Vec::new();
    for _ in 0..8 {
        tasks.push(tokio::spawn(async move {
            let mut ctx = connect(addr).await;
            let mut last_beat = None::<u16>;
            let mut advanced = 0;
            for _ in 0..100 {
                let i = read_inputs(&mut ctx).await;
                assert!((15.0..=30.0).contains(&i.number(Signal::CableLength)));
                if let Some(b) = last_beat {
                    // Never backwards (mod 2^16, well within one wrap).
                    assert!(i.word(Signal::PlcHeartbeat).wrapping_sub(b) < 1000);
                    if i.word(Signal::PlcHeartbeat) != b {
                        advanced += 1;
                    }
                }
                last_beat = Some(i.word(Signal::PlcHeartbeat));
                tokio::time::sleep(Duration::from_millis(1)).await;
            }
            advanced
        }));
    }
    let mut total = 0;
    for t in tasks {
        total += t.await.unwrap();
    }
    assert!(total > 8 * 10, "heartbeat seen advancing {total} times");
    let stats = sim.handle().stats();
    assert!(stats.connections >= 8 && stats.requests >= 800, "{stats:?}");
    assert_eq!(stats.exceptions, 0);
    sim.stop().await.unwrap();
}

/// A daemon that beats every 10 ms; returns the last heartbeat written.
async fn beat(ctx: &mut Context, hb: &mut u16, cmd: f32, status: u16, wall: Duration) {
    let mut tick = tokio::time::interval(Duration::from_millis(10));
    let t0 = Instant::now();
    while t0.elapsed() < wall {
        tick.tick().await;
        *hb = hb.wrapping_add(1);
        ctx.write_multiple_registers(100, &daemon_block(cmd, *hb, status))
            .await
            .unwrap()
            .unwrap();
    }
}

/// The PLC contract at speed 1 on a parked crane (operator demand 0): a live ACTIVE daemon
/// drives the trolley; when its heartbeat stops, the operator has the drive back after the
/// watchdog (100 ms) plus at most one 10 ms scan.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn trolley_follows_a_live_daemon_and_returns_to_the_operator() {
    let sim = start(SimSettings {
        operator_demand: Some(0.0),
        ..SimSettings::default()
    })
    .await;
    let mut ctx = connect(sim.local_addr()).await;
    let mut hb = 0;
    beat(
        &mut ctx,
        &mut hb,
        0.3,
        W::ACTIVE,
        Duration::from_millis(800),
    )
    .await;
    let s = sim.handle().snapshot();
    assert_eq!(s.source, DriveSource::Daemon, "{s:#?}");
    assert_eq!(s.fallback_reasons, 0);
    assert!((s.drive_command - 0.3).abs() < 1e-6);
    assert!((s.truth.trolley.acceleration - 0.3).abs() < 0.005, "{s:#?}");
    assert!(
        s.truth.trolley.velocity > 0.15,
        "{}",
        s.truth.trolley.velocity
    );
    // The truth registers say the same.
    let w = ctx
        .read_input_registers(300, TRUTH_LEN)
        .await
        .unwrap()
        .unwrap();
    assert_eq!(w[14], 1, "drive source register");
    assert!((f32_of(&w[8..10]) - 0.3).abs() < 1e-6);

    // The daemon hangs (connection still open, heartbeat frozen).
    let s = wait_for(&sim, Duration::from_secs(3), |s| {
        s.source == DriveSource::Operator
    })
    .await;
    let last = s.last_heartbeat_change.unwrap();
    let gap = s.source_since - last;
    eprintln!("speed 1: operator has the drive {gap:.3} s of crane time after the last beat");
    assert!(
        gap > 0.1 && gap <= 0.11 + 1e-9,
        "handed back {gap} s after the last beat"
    );
    assert_eq!(s.fallback_reasons, fallback::HEARTBEAT_STALE);
    assert_eq!((s.watchdog_trips, s.handovers), (1, 1));
    assert_eq!(s.drive_command, 0.0);
    // The drive follows the operator's 0 within its 50 ms lag.
    let s = wait_for(&sim, Duration::from_secs(3), |x| x.time > s.time + 0.4).await;
    assert!(
        s.truth.trolley.acceleration.abs() < 0.001,
        "{}",
        s.truth.trolley.acceleration
    );
    sim.stop().await.unwrap();
}

/// Under --speed 10 the watchdog (100 ms of wall time, the daemon's time base) is 1 s of
/// crane time: a daemon beating every 10 ms of wall time (100 ms of crane time) keeps the
/// drive without a single trip, and loses it 1 s of crane time after its last beat.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn speed_scales_crane_time_and_the_watchdog() {
    let sim = start(SimSettings {
        operator_demand: Some(0.0),
        speed: 10.0,
        ..SimSettings::default()
    })
    .await;
    let mut ctx = connect(sim.local_addr()).await;
    let t0 = Instant::now();
    let mut hb = 0;
    beat(
        &mut ctx,
        &mut hb,
        -0.2,
        W::ACTIVE,
        Duration::from_millis(600),
    )
    .await;
    let wall = t0.elapsed().as_secs_f64();
    let s = sim.handle().snapshot();
    assert_eq!(s.source, DriveSource::Daemon);
    assert_eq!((s.handovers, s.watchdog_trips), (1, 0), "{s:#?}");
    // Crane time (plus any slipped steps) is ten times the wall time, to a scan and the
    // crane clock's 100 ms catch-up bound.
    let crane = s.time + s.slipped_steps as f64 * 1e-3;
    assert!(
        crane <= 10.0 * wall + 0.02,
        "{crane} crane s in {wall} wall s"
    );
    assert!(
        crane >= 10.0 * (wall - 0.15),
        "{crane} crane s in {wall} wall s"
    );
    // -0.2 m/s^2 for ~6 s of crane time.
    assert!(
        s.truth.trolley.velocity < -0.8,
        "{}",
        s.truth.trolley.velocity
    );
    let s = wait_for(&sim, Duration::from_secs(3), |s| {
        s.source == DriveSource::Operator
    })
    .await;
    let gap = s.source_since - s.last_heartbeat_change.unwrap();
    eprintln!("speed 10: operator has the drive {gap:.3} s of crane time after the last beat");
    assert!(
        gap > 1.0 && gap <= 1.01 + 1e-9,
        "handed back {gap} s after the last beat"
    );
    sim.stop().await.unwrap();
}

/// The status word and the PLC's own control word (set through the panel register)
/// gate the forwarding too.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn status_and_control_word_gate_the_command() {
    let sim = start(SimSettings {
        operator_demand: Some(0.05),
        ..SimSettings::default()
    })
    .await;
    let mut ctx = connect(sim.local_addr()).await;
    let mut hb = 0;
    let ms = Duration::from_millis(150);
    beat(&mut ctx, &mut hb, 0.3, W::ACTIVE, ms).await;
    assert_eq!(sim.handle().snapshot().source, DriveSource::Daemon);
    // FAULT: operator.
    beat(&mut ctx, &mut hb, 0.3, W::ACTIVE | W::FAULT, ms).await;
    let s = sim.handle().snapshot();
    assert_eq!(
        (s.source, s.fallback_reasons),
        (DriveSource::Operator, fallback::FAULT)
    );
    assert!((s.drive_command - 0.05).abs() < 1e-9);
    // NaN command: operator.
    beat(&mut ctx, &mut hb, f32::NAN, W::ACTIVE, ms).await;
    let s = sim.handle().snapshot();
    assert_eq!(s.fallback_reasons, fallback::COMMAND_NOT_FINITE);
    // Beyond the 1 m/s^2 drive limit: operator.
    beat(&mut ctx, &mut hb, 2.5, W::ACTIVE, ms).await;
    assert_eq!(
        sim.handle().snapshot().fallback_reasons,
        fallback::COMMAND_OUT_OF_RANGE
    );
    // The operator panel withdraws the enable request: operator, and register 13 says 0.
    ctx.write_single_register(200, 0).await.unwrap().unwrap();
    beat(&mut ctx, &mut hb, 0.3, W::ACTIVE, ms).await;
    let s = sim.handle().snapshot();
    assert_eq!(
        (s.source, s.fallback_reasons),
        (DriveSource::Operator, fallback::NOT_REQUESTED)
    );
    assert_eq!(
        ctx.read_holding_registers(13, 1).await.unwrap().unwrap(),
        vec![0]
    );
    // Re-enabled through the in-process handle.
    sim.handle().set_control_word(1);
    beat(&mut ctx, &mut hb, 0.3, W::ACTIVE, ms).await;
    assert_eq!(sim.handle().snapshot().source, DriveSource::Daemon);
    assert_eq!(
        ctx.read_holding_registers(200, 1).await.unwrap().unwrap(),
        vec![1]
    );
    assert_eq!(sim.handle().snapshot().handovers, 2);
    sim.stop().await.unwrap();
}

/// Fault injection through the panel: a frozen PLC heartbeat and an absent sway sensor,
/// as the daemon sees them over Modbus.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn panel_fault_injection() {
    let sim = start(SimSettings::default()).await;
    let mut ctx = connect(sim.local_addr()).await;
    ctx.write_single_register(201, faults::FREEZE_HEARTBEAT | faults::SENSOR_ABSENT)
        .await
        .unwrap()
        .unwrap();
    tokio::time::sleep(Duration::from_millis(50)).await;
    let a = read_inputs(&mut ctx).await;
    tokio::time::sleep(Duration::from_millis(100)).await;
    let b = read_inputs(&mut ctx).await;
    assert_eq!(a.word(Signal::PlcHeartbeat), b.word(Signal::PlcHeartbeat));
    assert!(
        b.optional(Signal::SwayAngle).is_some_and(f64::is_nan),
        "mapped, no value: NaN"
    );
    let raw = ctx.read_holding_registers(8, 2).await.unwrap().unwrap();
    assert!(f32_of(&raw).is_nan());
    assert_eq!(sim.handle().faults(), 3);
    sim.handle().set_faults(0);
    tokio::time::sleep(Duration::from_millis(50)).await;
    let c = read_inputs(&mut ctx).await;
    assert_ne!(c.word(Signal::PlcHeartbeat), b.word(Signal::PlcHeartbeat));
    assert!(c.optional(Signal::SwayAngle).is_some_and(f64::is_finite));
    sim.stop().await.unwrap();
}

/// A stopped simulator closes its connections and a new one gets the same port back
/// immediately (SO_REUSEADDR), which is what a client's reconnect test needs.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn restart_on_the_same_port() {
    let sim = start(SimSettings::default()).await;
    let addr = sim.local_addr();
    let mut old = connect(addr).await;
    read_inputs(&mut old).await;
    let last = sim.stop().await.unwrap();
    assert!(last.scans >= 1);
    assert!(old.read_holding_registers(0, 2).await.is_err());
    let again = SimServer::from_settings(&SimSettings {
        bind: addr.to_string(),
        ..SimSettings::default()
    })
    .await
    .unwrap()
    .spawn();
    assert_eq!(again.local_addr(), addr);
    let mut ctx = connect(addr).await;
    assert_eq!(
        read_inputs(&mut ctx).await.number(Signal::CableLength),
        30.0
    );
    again.stop().await.unwrap();
}

/// The daemon's own client, `plc::Session`, against the simulator: it decodes the plant,
/// its ACTIVE outputs drive the trolley, and when the simulator is stopped and restarted on
/// the same port it reconnects by itself (one reconnect counted) and carries on.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn plc_session_against_the_simulator() {
    use antisway::plc::{PlcOutputs, Session, SessionSettings};
    let settings = SimSettings {
        operator_demand: Some(0.0),
        ..SimSettings::default()
    };
    let sim = start(settings.clone()).await;
    let addr = sim.local_addr();
    let mut session = Session::new(
        SessionSettings {
            address: addr.to_string(),
            backoff_min: Duration::from_millis(20),
            backoff_max: Duration::from_millis(100),
            ..SessionSettings::default()
        },
        &RegisterMap::default(),
    )
    .unwrap();
    let i = session.read_inputs().await.unwrap();
    let snap = sim.handle().snapshot();
    assert_eq!(i.number(Signal::CableLength), 30.0);
    assert_eq!(i.number(Signal::CableLength), snap.truth.cable_length);
    assert!((i.number(Signal::Mass) - 10_000.0).abs() < 1_200.0, "{i:?}");
    assert_eq!(i.control_word(), ControlWord(1));

    // Ten-millisecond daemon cycle: read, write an ACTIVE 0.15 m/s^2 with a fresh heartbeat.
    let mut tick = tokio::time::interval(Duration::from_millis(10));
    let mut hb: u16 = 0;
    let cycle = |hb: &mut u16| {
        *hb = hb.wrapping_add(1);
        PlcOutputs {
            acceleration_command: 0.15,
            frequency_hz: 0.09,
            sway_angle: 0.0,
            daemon_heartbeat: *hb,
            status_word: StatusWord(W::ACTIVE),
            hoist_speed_command: 0.0,
        }
    };
    for _ in 0..50 {
        tick.tick().await;
        session.read_inputs().await.unwrap();
        session.write_outputs(&cycle(&mut hb)).await.unwrap();
    }
    let s = sim.handle().snapshot();
    assert_eq!(s.source, DriveSource::Daemon, "{s:#?}");
    assert!((s.truth.trolley.acceleration - 0.15).abs() < 0.005);
    let read = session.read_inputs().await.unwrap();
    assert!(read.number(Signal::TrolleyVelocity) > 0.03, "{read:?}");

    // The PLC goes away and comes back on the same port.
    sim.stop().await.unwrap();
    assert!(session.read_inputs().await.is_err());
    let again = SimServer::from_settings(&SimSettings {
        bind: addr.to_string(),
        ..settings
    })
    .await
    .unwrap()
    .spawn();
    let t0 = Instant::now();
    let fresh = loop {
        tick.tick().await;
        if let Ok(i) = session.read_inputs().await {
            break i;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(3),
            "{:?}",
            session.counters()
        );
    };
    // A new simulator: the trolley is back at 0, parked.
    assert_eq!(fresh.number(Signal::TrolleyPosition), 0.0);
    assert_eq!(session.counters().reconnects, 1, "{:?}", session.counters());
    for _ in 0..30 {
        tick.tick().await;
        session.read_inputs().await.unwrap();
        session.write_outputs(&cycle(&mut hb)).await.unwrap();
    }
    assert_eq!(again.handle().snapshot().source, DriveSource::Daemon);
    again.stop().await.unwrap();
}

/// A retrofit-style map (input registers, CDAB, scaled integers, a sentinel, a discrete
/// input and a coil, another unit id): the simulator serves exactly that map and the
/// daemon's session decodes it to the plant's values and drives through it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn non_default_map_served_and_driven() {
    use antisway::plc::{
        PlcOutputs, RegisterKind, Session, SessionSettings, SignalSpec, ValueType,
    };
    let reg = |kind, address: u32, t: ValueType, order, scale: f64| SignalSpec {
        kind,
        address,
        value_type: Some(t),
        word_order: order,
        scale,
        offset: 0.0,
        unit_id: None,
        sentinel: None,
    };
    use RegisterKind::{Coil, DiscreteInput, Holding, Input};
    use ValueType::{F32, I16, I32, U16};
    let mut map = RegisterMap::empty()
        .with(
            Signal::TrolleyPosition,
            Some(reg(Input, 500, I32, WordOrder::Cdab, 0.001)),
        )
        .with(
            Signal::TrolleyVelocity,
            Some(reg(Input, 502, I16, WordOrder::Abcd, 0.001)),
        )
        .with(
            Signal::CableLength,
            Some(reg(Holding, 20, U16, WordOrder::Abcd, 0.01)),
        )
        .with(
            Signal::Mass,
            Some(reg(Holding, 21, U16, WordOrder::Abcd, 10.0)),
        )
        .with(
            Signal::SwayAngle,
            Some(SignalSpec {
                sentinel: Some(0x8000),
                ..reg(Holding, 22, I16, WordOrder::Abcd, 1e-4)
            }),
        )
        .with(
            Signal::OperatorAcceleration,
            Some(reg(Holding, 23, F32, WordOrder::Dcba, 1.0)),
        )
        .with(
            Signal::PlcHeartbeat,
            Some(reg(Holding, 25, U16, WordOrder::Abcd, 1.0)),
        )
        .with(
            Signal::ControlWord,
            Some(SignalSpec {
                value_type: None,
                ..reg(DiscreteInput, 0, U16, WordOrder::Abcd, 1.0)
            }),
        )
        .with(
            Signal::AccelerationCommand,
            Some(reg(Holding, 600, F32, WordOrder::Cdab, 1.0)),
        )
        .with(
            Signal::DaemonHeartbeat,
            Some(SignalSpec {
                value_type: None,
                ..reg(Coil, 7, U16, WordOrder::Abcd, 1.0)
            }),
        )
        .with(
            Signal::StatusWord,
            Some(reg(Holding, 603, U16, WordOrder::Abcd, 1.0)),
        );
    map.unit_id = 3;
    let settings = SimSettings {
        bind: "127.0.0.1:0".into(),
        operator_demand: Some(-0.05),
        sensor_present: Some(false),
        ..SimSettings::default()
    };
    let scenario = antisway::sim::simulated_plc::scenario_for(&settings).unwrap();
    let sim = SimServer::bind(&settings, &scenario, &map)
        .await
        .unwrap()
        .spawn();
    let addr = sim.local_addr();
    // The default map's registers are not served here.
    let mut raw = tcp::connect_slave(addr, Slave(3)).await.unwrap();
    assert_eq!(
        raw.read_holding_registers(0, 2).await.unwrap().err(),
        Some(ExceptionCode::IllegalDataAddress)
    );
    assert_eq!(
        raw.read_input_registers(300, 2)
            .await
            .unwrap()
            .unwrap()
            .len(),
        2
    );
    raw.set_slave(Slave(1));
    assert_eq!(
        raw.read_holding_registers(20, 1).await.unwrap().err(),
        Some(ExceptionCode::GatewayTargetDevice)
    );
    let mut session = Session::new(
        SessionSettings {
            address: addr.to_string(),
            ..SessionSettings::default()
        },
        &map,
    )
    .unwrap();
    let i = session.read_inputs().await.unwrap();
    assert_eq!(i.number(Signal::CableLength), 30.0);
    assert!((i.number(Signal::Mass) - 10_000.0).abs() < 1_200.0, "{i:?}");
    assert!(
        i.optional(Signal::SwayAngle).is_some_and(f64::is_nan),
        "no reading: the sentinel, decoded as NaN"
    );
    assert_eq!(i.optional(Signal::TargetPosition), None, "not in this map");
    assert_eq!(i.number(Signal::OperatorAcceleration), -0.05f32 as f64);
    assert_eq!(i.control_word(), ControlWord(1));
    // The operator's -0.05 m/s^2 moves the trolley: scaled i32 CDAB position, i16 velocity.
    tokio::time::sleep(Duration::from_millis(300)).await;
    let i = session.read_inputs().await.unwrap();
    let snap = sim.handle().snapshot();
    assert!(i.number(Signal::TrolleyVelocity) < -0.005, "{i:?}");
    assert!((i.number(Signal::TrolleyVelocity) - snap.truth.trolley.velocity).abs() < 0.003);
    assert!((i.number(Signal::TrolleyPosition) - snap.truth.trolley.position).abs() < 0.005);
    // Drive through the map: the heartbeat coil toggles every cycle.
    let mut tick = tokio::time::interval(Duration::from_millis(10));
    for hb in 1..=40u16 {
        tick.tick().await;
        session
            .write_outputs(&PlcOutputs {
                acceleration_command: 0.25,
                frequency_hz: f64::NAN,
                sway_angle: f64::NAN,
                daemon_heartbeat: hb,
                status_word: StatusWord(W::ACTIVE),
                hoist_speed_command: 0.0,
            })
            .await
            .unwrap();
    }
    let s = sim.handle().snapshot();
    assert_eq!(s.source, DriveSource::Daemon, "{s:#?}");
    assert!((s.drive_command - 0.25).abs() < 1e-6);
    sim.stop().await.unwrap();
}
