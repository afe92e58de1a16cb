//! Looks for the external programs some integration tests drive (mbpoll, promtool,
//! pymodbus, lintian, ...), so that a test whose program is missing shows as `ignored` in
//! `cargo test`'s summary, with the reason, instead of passing after printing "SKIPPED".
//!
//! Each missing program sets a `missing_<name>` cfg; the tests carry
//! `#[cfg_attr(missing_<name>, ignore = "...")]`. Under CI (the `CI` variable set, as
//! `.ci/run` does) nothing is marked missing: CI installs every program, and a test whose
//! program is missing there must fail, not be ignored. The search follows `PATH` and is
//! redone when `PATH`, `CI` or a `PATH` directory changes (a package installed).
//!
//! Nothing here affects the library or the binary: only tests look at these cfgs.

use std::env;
use std::path::Path;
use std::process::Command;

/// (cfg, program): the program looked up on `PATH` (or the absolute path given).
const PROGRAMS: &[(&str, &str)] = &[
    ("missing_mbpoll", "mbpoll"),
    ("missing_promtool", "promtool"),
    ("missing_prometheus", "prometheus"),
    ("missing_alertmanager", "prometheus-alertmanager"),
    ("missing_systemd_analyze", "systemd-analyze"),
    ("missing_cargo_deb", "cargo-deb"),
    ("missing_dpkg_deb", "dpkg-deb"),
    ("missing_lintian", "lintian"),
    ("missing_python3", "python3"),
    ("missing_gnu_time", "/usr/bin/time"),
];

/// The Python module the Modbus peer scripts need.
const PYMODBUS: &str = "missing_pymodbus";

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=PATH");
    println!("cargo:rerun-if-env-changed=CI");
    for (cfg, _) in PROGRAMS {
        println!("cargo:rustc-check-cfg=cfg({cfg})");
    }
    println!("cargo:rustc-check-cfg=cfg({PYMODBUS})");
    let path = env::var_os("PATH").unwrap_or_default();
    let dirs: Vec<_> = env::split_paths(&path).filter(|d| d.is_dir()).collect();
    for d in &dirs {
        println!("cargo:rerun-if-changed={}", d.display());
    }
    if env::var_os("CI").is_some() {
        return;
    }
    let found = |program: &str| -> bool {
        if program.starts_with('/') {
            return executable(Path::new(program));
        }
        dirs.iter().any(|d| executable(&d.join(program)))
    };
    for (cfg, program) in PROGRAMS {
        if !found(program) {
            println!("cargo:rustc-cfg={cfg}");
        }
    }
    let pymodbus = found("python3")
        && Command::new("python3")
            .args(["-c", "import pymodbus"])
            .output()
            .is_ok_and(|o| o.status.success());
    if !pymodbus {
        println!("cargo:rustc-cfg={PYMODBUS}");
    }
}

/// A file someone may execute.
fn executable(p: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    p.metadata()
        .is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
}
