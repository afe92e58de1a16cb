//! The systemd notifier against a real unix datagram socket, the way systemd listens.

use std::os::unix::net::UnixDatagram;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use antisway::telemetry::Notifier;

fn temp_socket(tag: &str) -> PathBuf {
    let p = std::env::temp_dir().join(format!("antisway-notify-{}-{tag}.sock", std::process::id()));
    let _ = std::fs::remove_file(&p);
    p
}

fn recv(sock: &UnixDatagram) -> String {
    sock.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
    let mut buf = [0u8; 4096];
    let n = sock.recv(&mut buf).expect("no datagram from the notifier");
    String::from_utf8(buf[..n].to_vec()).unwrap()
}

fn assert_nothing_pending(sock: &UnixDatagram) {
    sock.set_nonblocking(true).unwrap();
    let mut buf = [0u8; 64];
    let r = sock.recv(&mut buf);
    assert!(
        r.is_err(),
        "unexpected datagram: {:?}",
        r.map(|n| String::from_utf8_lossy(&buf[..n]).into_owned())
    );
    sock.set_nonblocking(false).unwrap();
}

#[test]
fn messages_on_the_wire() {
    let path = temp_socket("msgs");
    let server = UnixDatagram::bind(&path).unwrap();
    let n = Notifier::with_socket(&path, None).unwrap();
    assert!(n.is_enabled());

    n.ready("mode active, 0.0991 Hz (Eq. 47)").unwrap();
    assert_eq!(
        recv(&server),
        "READY=1\nSTATUS=mode active, 0.0991 Hz (Eq. 47)\n"
    );
    n.status("mode fault: plc_unreachable").unwrap();
    assert_eq!(recv(&server), "STATUS=mode fault: plc_unreachable\n");
    n.stopping().unwrap();
    assert_eq!(recv(&server), "STOPPING=1\n");
    n.watchdog_now().unwrap();
    assert_eq!(recv(&server), "WATCHDOG=1\n");
    // No watchdog configured: the paced ping sends nothing.
    assert!(!n.watchdog().unwrap());
    assert_nothing_pending(&server);
    let _ = std::fs::remove_file(&path);
}

#[test]
fn watchdog_is_paced_to_a_quarter_interval() {
    let path = temp_socket("wd");
    let server = UnixDatagram::bind(&path).unwrap();
    let n = Notifier::with_socket(&path, Some(Duration::from_millis(400))).unwrap();
    assert_eq!(n.watchdog_interval(), Some(Duration::from_millis(400)));
    let t0 = Instant::now();
    // Called "every cycle" at 1 kHz for 250 ms: pings at 0, 100, 200 ms only.
    let mut sent = 0;
    for ms in 0..250u64 {
        if n.watchdog_at(t0 + Duration::from_millis(ms)).unwrap() {
            sent += 1;
            assert_eq!(recv(&server), "WATCHDOG=1\n");
        }
    }
    assert_eq!(sent, 3);
    assert_nothing_pending(&server);
    let _ = std::fs::remove_file(&path);
}

#[test]
fn abstract_namespace_socket() {
    use std::os::linux::net::SocketAddrExt;
    let name = format!("antisway-test-{}", std::process::id());
    let addr = std::os::unix::net::SocketAddr::from_abstract_name(name.as_bytes()).unwrap();
    let server = UnixDatagram::bind_addr(&addr).unwrap();
    let n = Notifier::with_socket(format!("@{name}"), None).unwrap();
    n.status("hello").unwrap();
    assert_eq!(recv(&server), "STATUS=hello\n");
}

#[test]
fn missing_socket_is_an_error_naming_it() {
    let path = temp_socket("absent");
    let err = Notifier::with_socket(&path, None).unwrap_err().to_string();
    assert!(err.contains("antisway-notify-"), "{err}");
}

#[test]
fn disabled_notifier_is_a_no_op() {
    let n = Notifier::disabled();
    assert!(!n.is_enabled());
    n.ready("x").unwrap();
    n.status("x").unwrap();
    n.stopping().unwrap();
    assert!(!n.watchdog().unwrap());
}

/// `from_env` reads NOTIFY_SOCKET, WATCHDOG_USEC and WATCHDOG_PID. Environment variables are
/// process-wide, so the test re-runs itself as child processes with them set.
#[test]
fn from_env_in_child_processes() {
    const CHILD: &str = "ANTISWAY_NOTIFY_TEST_CHILD";
    match std::env::var(CHILD).as_deref() {
        Ok("enabled") => {
            let n = Notifier::from_env().unwrap();
            assert!(n.is_enabled());
            assert_eq!(n.watchdog_interval(), Some(Duration::from_millis(1500)));
            n.ready("child ready").unwrap();
            assert!(n.watchdog().unwrap());
            return;
        }
        Ok("other_pid") => {
            let n = Notifier::from_env().unwrap();
            assert!(n.is_enabled());
            assert_eq!(
                n.watchdog_interval(),
                None,
                "WATCHDOG_PID of another process"
            );
            n.status("other pid").unwrap();
            return;
        }
        Ok("absent") => {
            let n = Notifier::from_env().unwrap();
            assert!(!n.is_enabled());
            n.ready("nobody listens").unwrap();
            assert!(!n.watchdog().unwrap());
            return;
        }
        _ => {}
    }
    let path = temp_socket("env");
    let server = UnixDatagram::bind(&path).unwrap();
    // This test's name as libtest lists it: its module path less the binary's name.
    let module = module_path!()
        .split_once("::")
        .map(|(_, m)| format!("{m}::"))
        .unwrap_or_default();
    let name = format!("{module}from_env_in_child_processes");
    let child = |mode: &str, envs: &[(&str, &std::ffi::OsStr)]| {
        let mut c = std::process::Command::new(std::env::current_exe().unwrap());
        c.args(["--exact", &name, "--test-threads=1"])
            .env(CHILD, mode)
            .env_remove("NOTIFY_SOCKET")
            .env_remove("WATCHDOG_USEC")
            .env_remove("WATCHDOG_PID");
        for (k, v) in envs {
            c.env(k, v);
        }
        let out = c.output().unwrap();
        assert!(
            out.status.success(),
            "child {mode} failed:\n{}",
            String::from_utf8_lossy(&out.stdout)
        );
    };
    let sock = path.as_os_str();
    child(
        "enabled",
        &[
            ("NOTIFY_SOCKET", sock),
            ("WATCHDOG_USEC", "1500000".as_ref()),
        ],
    );
    assert_eq!(recv(&server), "READY=1\nSTATUS=child ready\n");
    assert_eq!(recv(&server), "WATCHDOG=1\n");
    child(
        "other_pid",
        &[
            ("NOTIFY_SOCKET", sock),
            ("WATCHDOG_USEC", "1500000".as_ref()),
            ("WATCHDOG_PID", "1".as_ref()),
        ],
    );
    assert_eq!(recv(&server), "STATUS=other pid\n");
    child("absent", &[]);
    assert_nothing_pending(&server);
    let _ = std::fs::remove_file(&path);
}
