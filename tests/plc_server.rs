//! The register-image Modbus server (the simulated PLC's Modbus side) over real loopback
//! TCP: our client, several clients at once, a pymodbus client decoding independently,
//! mbpoll, and garbage on the wire.

use std::io::{Read, Write};
use std::process::Command;
use std::time::Duration;

use antisway::plc::{
    Codec, ImageServer, PlcInputs, PlcOutputs, RegisterMap, Session, SessionSettings,
};

fn inputs() -> PlcInputs {
    PlcInputs {
        trolley_position: 12.5,
        trolley_velocity: -1.25,
        cable_length: 25.0,
        mass: 30_000.0,
        sway_angle: Some(0.03125),
        operator_acceleration: 0.5,
        plc_heartbeat: 4242,
        control_word: 3,
    }
}

/// A server on a free loopback port with `inputs()` in its image.
async fn start_server() -> (ImageServer, u16) {
    let server = ImageServer::new(Codec::new(&RegisterMap::default()).unwrap());
    server
        .codec()
        .encode_inputs_into(&inputs(), &mut server.image().lock().unwrap())
        .unwrap();
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let port = listener.local_addr().unwrap().port();
    let srv = server.clone();
    tokio::spawn(async move { srv.serve(listener, std::future::pending()).await });
    (server, port)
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
                assert_eq!(s.read_inputs().await.unwrap(), inputs());
                s.write_outputs(&PlcOutputs {
                    acceleration_command: 0.125 * f64::from(k),
                    frequency_hz: 0.0995,
                    sway_angle: 0.01,
                    daemon_heartbeat: i,
                    status_word: 1,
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
    let stats = server.stats();
    assert_eq!(
        stats.connections.load(std::sync::atomic::Ordering::Relaxed),
        4
    );
    assert_eq!(
        stats.requests.load(std::sync::atomic::Ordering::Relaxed),
        800
    );
    let out = server
        .codec()
        .decode_outputs_from(&server.image().lock().unwrap())
        .unwrap();
    assert_eq!((out.daemon_heartbeat, out.status_word), (99, 1));
    assert!([0.0, 0.125, 0.25, 0.375].contains(&out.acceleration_command));
    assert_eq!(out.frequency_hz, f64::from(0.0995f32));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pymodbus_decodes_the_registers_and_is_refused_where_a_plc_would_refuse() {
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
    let i = inputs();
    assert_eq!(v["trolley_position"].as_f64(), Some(i.trolley_position));
    assert_eq!(v["trolley_velocity"].as_f64(), Some(i.trolley_velocity));
    assert_eq!(v["cable_length"].as_f64(), Some(i.cable_length));
    assert_eq!(v["mass"].as_f64(), Some(i.mass));
    assert_eq!(v["sway_angle"].as_f64(), i.sway_angle);
    assert_eq!(
        v["operator_acceleration"].as_f64(),
        Some(i.operator_acceleration)
    );
    assert_eq!(v["plc_heartbeat"], 4242);
    assert_eq!(v["control_word"], 3);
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
    // The refused write did not touch the PLC-owned heartbeat.
    let image = server.image();
    let back = server
        .codec()
        .decode_outputs_from(&image.lock().unwrap())
        .unwrap();
    assert_eq!(back.acceleration_command, -0.5);
    let blocks: Vec<_> = server
        .codec()
        .read_requests()
        .iter()
        .map(|r| image.lock().unwrap().read(r).unwrap())
        .collect();
    assert_eq!(
        server.codec().decode_inputs(&blocks).unwrap().plc_heartbeat,
        4242
    );
}

fn mbpoll(args: &[&str]) -> String {
    let out = Command::new("mbpoll")
        .args(args)
        .output()
        .expect("mbpoll installed");
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn mbpoll_reads_the_registers() {
    let (_server, port) = start_server().await;
    let p = port.to_string();
    // mbpoll uses 1-based references; -B: big-endian word order (ABCD) for floats.
    let floats = tokio::task::spawn_blocking(move || {
        mbpoll(&[
            "-m",
            "tcp",
            "-a",
            "1",
            "-p",
            &p,
            "-t",
            "4:float",
            "-B",
            "-r",
            "1",
            "-c",
            "6",
            "-1",
            "-q",
            "127.0.0.1",
        ])
    })
    .await
    .unwrap();
    for expected in [
        "[1]: \t12.5",
        "[3]: \t-1.25",
        "[5]: \t25",
        "[7]: \t30000",
        "[9]: \t0.03125",
        "[11]: \t0.5",
    ] {
        assert!(
            floats.contains(expected),
            "missing {expected:?} in:\n{floats}"
        );
    }
    let p = port.to_string();
    let words = tokio::task::spawn_blocking(move || {
        mbpoll(&[
            "-m",
            "tcp",
            "-a",
            "1",
            "-p",
            &p,
            "-t",
            "4",
            "-r",
            "13",
            "-c",
            "2",
            "-1",
            "-q",
            "127.0.0.1",
        ])
    })
    .await
    .unwrap();
    assert!(
        words.contains("[13]: \t4242") && words.contains("[14]: \t3"),
        "{words}"
    );
    let p = port.to_string();
    let refused = tokio::task::spawn_blocking(move || {
        mbpoll(&[
            "-m",
            "tcp",
            "-a",
            "1",
            "-p",
            &p,
            "-t",
            "4",
            "-r",
            "1",
            "-c",
            "15",
            "-1",
            "-q",
            "127.0.0.1",
        ])
    })
    .await
    .unwrap();
    assert!(refused.contains("Illegal data address"), "{refused}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn garbage_on_the_wire_does_not_hurt_the_server() {
    let (_server, port) = start_server().await;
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
    assert_eq!(client.read_inputs().await.unwrap(), inputs());
}
