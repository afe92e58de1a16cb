//! The simulated crane PLC's Modbus TCP server over real loopback TCP, seen by the
//! daemon's own client (`plc::Session`, several at once, with writes), by an independent
//! pymodbus client probing the access rules, and by garbage on the wire.
//!
//! (Ported from the former `plc::server::ImageServer` tests. Its mbpoll test is covered by
//! `tests/realtime/sim/independent_readers.rs::mbpoll_reads_the_simulator`; its unit-level access-rule test mostly by
//! `tests/realtime/sim/modbus_server.rs::exceptions_for_bad_requests_and_plc_owned_writes`, the rest below.)

use std::io::{Read, Write};
use std::process::Command;
use std::time::Duration;

use antisway::plc::Signal;
use antisway::plc::{PlcInputs, PlcOutputs, RegisterMap, Session, SessionSettings};
use antisway::settings::SimSettings;
use antisway::sim::{RunningSim, SimServer};

/// A simulator (built-in container cycle, default map) on a free loopback port.
async fn start_server() -> (RunningSim, u16) {
    let settings = SimSettings {
        bind: "127.0.0.1:0".into(),
        ..SimSettings::default()
    };
    let sim = SimServer::from_settings(&settings).await.unwrap().spawn();
    let port = sim.local_addr().port();
    (sim, port)
}

/// The container cycle's first seconds: the spreader (10 t) picks up a 40 t box at 30 m
/// of cable (load cell noise 200 kg), PLC control word 1.
fn assert_pick_up(i: &PlcInputs) {
    assert!(
        (15.0..=30.0).contains(&i.number(Signal::CableLength)),
        "{i:?}"
    );
    assert!(
        (8_800.0..=41_200.0).contains(&i.number(Signal::Mass)),
        "{i:?}"
    );
    assert_eq!(i.control_word().bits(), 1, "{i:?}");
}

fn session(port: u16) -> Session {
    Session::new(
        SessionSettings {
            address: format!("127.0.0.1:{port}"),
            request_timeout: Duration::from_secs(2),
            ..SessionSettings::default()
        },
        &RegisterMap::default(),
    )
    .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn our_client_against_our_server_with_several_clients_at_once() {
    let (server, port) = start_server().await;
    let mut tasks = Vec::new();
    for k in 0..4u16 {
        tasks.push(tokio::spawn(async move {
            let mut s = session(port);
            for i in 0..100u16 {
                assert_pick_up(&s.read_inputs().await.unwrap());
                s.write_outputs(&PlcOutputs {
                    acceleration_command: 0.125 * f64::from(k),
                    frequency_hz: 0.0995,
                    sway_angle: 0.01,
                    daemon_heartbeat: i,
                    status_word: antisway::plc::StatusWord(1),
                    hoist_speed_command: 0.0,
                })
                .await
                .unwrap();
            }
            s.counters()
        }));
    }
    for t in tasks {
        let c = t.await.unwrap();
        assert_eq!((c.requests, c.errors.total(), c.connects), (200, 0, 1));
    }
    let stats = server.handle().stats();
    assert_eq!(stats.connections, 4);
    assert_eq!(stats.requests, 800);
    assert_eq!(stats.exceptions, 0);
    // What the daemon wrote, as the PLC saw it at its next scan (every 10 ms).
    tokio::time::sleep(Duration::from_millis(50)).await;
    let out = server.handle().snapshot().daemon;
    assert_eq!((out.daemon_heartbeat, out.status_word.bits()), (99, 1));
    assert!([0.0, 0.125, 0.25, 0.375].contains(&out.acceleration_command));
    assert_eq!(out.frequency_hz, f64::from(0.0995f32));
    server.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[cfg_attr(
    missing_pymodbus,
    ignore = "python3 with pymodbus is not installed (.ci/run installs it)"
)]
async fn pymodbus_decodes_the_registers_and_is_refused_where_a_plc_would_refuse() {
    if !crate::common::pymodbus_available() {
        return;
    }
    let (server, port) = start_server().await;
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/peers/sim_client.py");
    let out = tokio::task::spawn_blocking(move || {
        Command::new("python3")
            .arg(script)
            .arg(port.to_string())
            .output()
            .expect("python3 with pymodbus 3.16")
    })
    .await
    .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let num = |k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k} in {v}"));
    // Decoded by Python's own struct code: the plant during the pick-up.
    assert_eq!(num("trolley_position"), 0.0);
    assert_eq!(num("trolley_velocity"), 0.0);
    assert_eq!(num("cable_length"), 30.0);
    assert!((8_800.0..=41_200.0).contains(&num("mass")), "{v}");
    assert!(num("sway_angle").abs() < 0.01, "{v}");
    assert!(num("operator_acceleration").abs() <= 0.5 + 1e-6, "{v}");
    assert!(num("plc_heartbeat") >= 1.0, "{v}");
    assert_eq!(v["control_word"], 1);
    // Exception 02 for reads beyond the map, the (unmapped) input table, writes to
    // PLC-owned registers and writes running past the outputs.
    for key in [
        "read_beyond_map",
        "read_input_table",
        "write_plc_owned",
        "write_past_outputs",
    ] {
        assert_eq!(v[key], 2, "{key}: {v}");
    }
    assert_eq!(v["write_command_ok"], true);
    assert_eq!(v["command_read_back"].as_f64(), Some(-0.5));
    // The PLC saw the command at its next scan.
    tokio::time::sleep(Duration::from_millis(50)).await;
    assert_eq!(server.handle().snapshot().daemon.acceleration_command, -0.5);
    assert_eq!(server.handle().stats().exceptions, 4);
    server.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn garbage_on_the_wire_does_not_hurt_the_server() {
    let (server, port) = start_server().await;
    let frames: Vec<Vec<u8>> = vec![
        b"GET / HTTP/1.1\r\n\r\n".to_vec(),
        // MBAP header claiming 0 bytes of PDU.
        vec![0, 1, 0, 0, 0, 0, 1],
        // Unknown function code 0x41.
        vec![0, 2, 0, 0, 0, 2, 1, 0x41],
        // FC 03 with a truncated PDU.
        vec![0, 3, 0, 0, 0, 3, 1, 3, 0],
        // FC 16 whose byte count disagrees with its quantity.
        vec![0, 4, 0, 0, 0, 9, 1, 0x10, 0, 100, 0, 2, 4, 0, 1],
        (0..=255u8).cycle().take(4096).collect(),
    ];
    for frame in frames {
        let mut s = std::net::TcpStream::connect(("127.0.0.1", port)).unwrap();
        s.set_read_timeout(Some(Duration::from_millis(300)))
            .unwrap();
        let _ = s.write_all(&frame);
        let mut buf = [0u8; 256];
        let _ = s.read(&mut buf);
    }
    // The unknown function code gets a proper exception 01 response.
    let mut s = std::net::TcpStream::connect(("127.0.0.1", port)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
    s.write_all(&[0, 9, 0, 0, 0, 2, 1, 0x41]).unwrap();
    let mut buf = [0u8; 9];
    s.read_exact(&mut buf).unwrap();
    assert_eq!(buf, [0, 9, 0, 0, 0, 3, 1, 0xC1, 0x01]);
    // And a normal client is still served.
    let mut client = session(port);
    assert_pick_up(&client.read_inputs().await.unwrap());
    server.stop().await.unwrap();
}

/// The old image server's unit-level access rules not already in tests/realtime/sim/modbus_server.rs: a
/// write starting just below the daemon outputs (99..=100) and a read in the gap between
/// the input and output blocks are refused with 02; an FC 16 of no registers with 03.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn writes_below_the_outputs_and_reads_in_the_gap_are_refused() {
    use tokio_modbus::prelude::*;
    let (server, port) = start_server().await;
    let addr: std::net::SocketAddr = ([127, 0, 0, 1], port).into();
    let mut ctx = tcp::connect_slave(addr, Slave(1)).await.unwrap();
    assert_eq!(
        ctx.write_multiple_registers(99, &[1, 2])
            .await
            .unwrap()
            .err(),
        Some(ExceptionCode::IllegalDataAddress)
    );
    assert_eq!(
        ctx.read_holding_registers(50, 1).await.unwrap().err(),
        Some(ExceptionCode::IllegalDataAddress)
    );
    // FC 16 at 100, quantity 0, byte count 0: IllegalDataValue.
    let mut s = std::net::TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
    s.write_all(&[0, 5, 0, 0, 0, 7, 1, 0x10, 0, 100, 0, 0, 0])
        .unwrap();
    let mut buf = [0u8; 9];
    s.read_exact(&mut buf).unwrap();
    assert_eq!(buf, [0, 5, 0, 0, 0, 3, 1, 0x90, 0x03]);
    // Nothing landed: the daemon outputs are still zero.
    let back = ctx.read_holding_registers(100, 8).await.unwrap().unwrap();
    assert_eq!(back, vec![0; 8]);
    server.stop().await.unwrap();
}
