//! Settings that each pass on their own but cannot work together, and environment
//! variables that name no key: refused by the real `antisway check-config` (and `run`)
//! with exit 2 and the key named, before anything starts.

use std::process::Output;

use crate::common::antisway;

fn write(name: &str, text: &str) -> std::path::PathBuf {
    let p = std::env::temp_dir().join(format!(
        "antisway-crosstest-{}-{name}.toml",
        std::process::id()
    ));
    std::fs::write(&p, text).unwrap();
    p
}

fn check_config(file: Option<&std::path::Path>, env: &[(&str, &str)]) -> Output {
    let mut c = antisway();
    c.arg("check-config");
    if let Some(f) = file {
        c.arg("--config").arg(f);
    }
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().unwrap()
}

fn refused(out: &Output) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{err}");
    err
}

#[test]
fn command_encodings_that_cannot_carry_max_acceleration_are_refused() {
    let cmd = "ANTISWAY__PLC__MAP__ACCELERATION_COMMAND";
    let cases: [&[(&str, &str)]; 3] = [
        // f32 whose raw value would be 1e300: no f32 holds it
        &[(&format!("{cmd}__SCALE"), "1e-300")],
        // i16 at 1e-5: carries +-0.33 m/s^2 of the +-1 needed (the default limit)
        &[
            (&format!("{cmd}__TYPE"), "i16"),
            (&format!("{cmd}__SCALE"), "0.00001"),
        ],
        // i16 at 0.01: the range fits, the resolution (10 mm/s^2) does not
        &[
            (&format!("{cmd}__TYPE"), "i16"),
            (&format!("{cmd}__SCALE"), "0.01"),
        ],
    ];
    for env in cases {
        let err = refused(&check_config(None, env));
        assert!(
            err.contains(
                "plc.map.acceleration_command.scale: must carry -1 .. 1 m/s^2 (+-controller.limits.max_acceleration) at a resolution of 0.001 m/s^2 or finer"
            ),
            "{env:?}: {err}"
        );
        eprintln!("{env:?}:\n{err}");
    }
    // The range follows the limit: i16 at 1e-4 carries +-3.2767, enough for 1, not for 4.
    let ok = check_config(
        None,
        &[
            (&format!("{cmd}__TYPE"), "i16"),
            (&format!("{cmd}__SCALE"), "0.0001"),
        ],
    );
    assert_eq!(
        ok.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let err = refused(&check_config(
        None,
        &[
            (&format!("{cmd}__TYPE"), "i16"),
            (&format!("{cmd}__SCALE"), "0.0001"),
            ("ANTISWAY__CONTROLLER__LIMITS__MAX_ACCELERATION", "4"),
            ("ANTISWAY__PLC__DRIVE__ACCELERATION", "0.5"),
        ],
    ));
    assert!(
        err.contains("plc.map.acceleration_command.scale: must carry -4 .. 4 m/s^2"),
        "{err}"
    );
}

#[test]
fn the_other_outputs_are_checked_too() {
    // The sway angle in i16 at 1e-4 rad carries +-3.3 rad; at 1e-5 only +-0.33 of +-1.
    let err = refused(&check_config(
        None,
        &[
            ("ANTISWAY__PLC__MAP__SWAY_ANGLE_OUT__TYPE", "i16"),
            ("ANTISWAY__PLC__MAP__SWAY_ANGLE_OUT__SCALE", "0.00001"),
        ],
    ));
    assert!(
        err.contains("plc.map.sway_angle_out.scale: must carry -1 .. 1 rad"),
        "{err}"
    );
    // The frequency in u16 at 0.01 Hz is too coarse (1e-4 Hz needed).
    let err = refused(&check_config(
        None,
        &[
            ("ANTISWAY__PLC__MAP__FREQUENCY_HZ__TYPE", "u16"),
            ("ANTISWAY__PLC__MAP__FREQUENCY_HZ__SCALE", "0.01"),
        ],
    ));
    assert!(
        err.contains("plc.map.frequency_hz.scale: must carry 0 .. 0.44"),
        "{err}"
    );
}

#[test]
fn the_crane_id_register_on_a_mapped_register_is_refused() {
    for (address, signal) in [
        (100, "acceleration_command"),
        (107, "status_word"),
        (12, "plc_heartbeat"),
    ] {
        let f = write(
            &format!("craneid-{address}"),
            &format!("[plc]\nexpected_crane_id = 7\ncrane_id_address = {address}\n"),
        );
        let err = refused(&check_config(Some(&f), &[]));
        assert!(
            err.contains(&format!(
                "plc.crane_id_address: {address} is a register of plc.map.{signal}"
            )),
            "{address}: {err}"
        );
        // The same without the identity check turned on: the key is dormant, not right.
        let err = refused(&check_config(
            None,
            &[("ANTISWAY__PLC__CRANE_ID_ADDRESS", &address.to_string())],
        ));
        assert!(err.contains("plc.crane_id_address"), "{err}");
    }
    let ok = check_config(None, &[("ANTISWAY__PLC__CRANE_ID_ADDRESS", "22")]);
    assert_eq!(ok.status.code(), Some(0));
}

#[test]
fn an_antisway_variable_that_names_no_key_is_refused_with_a_hint() {
    for var in ["ANTISWAY_CYCLE_PERIOD_MS", "ANTISWAY_CYCLE__PERIOD_MS"] {
        for cmd in ["check-config", "run"] {
            let out = antisway().arg(cmd).env(var, "5").output().unwrap();
            let err = refused(&out);
            assert!(
                err.contains(&format!(
                    "cycle.period_ms: {var} names no settings key (levels are separated by a double underscore); did you mean ANTISWAY__CYCLE__PERIOD_MS?"
                )),
                "{cmd} {var}: {err}"
            );
        }
    }
    let err = refused(
        &antisway()
            .arg("check-config")
            .env("ANTISWAY_FOO", "1")
            .output()
            .unwrap(),
    );
    assert!(
        err.contains("ANTISWAY_FOO: ANTISWAY_FOO names no settings key"),
        "{err}"
    );
    // Double underscores with an unknown key: refused by the key check, key named.
    let err = refused(
        &antisway()
            .arg("check-config")
            .env("ANTISWAY__CYCLE__PERIOD_MSS", "5")
            .output()
            .unwrap(),
    );
    assert!(err.contains("cycle.period_mss: unknown key"), "{err}");
    // The right spelling works.
    let out = antisway()
        .arg("check-config")
        .env("ANTISWAY__CYCLE__PERIOD_MS", "5")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&out.stdout).contains("period_ms = 5.0"));
}
