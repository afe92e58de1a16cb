//! The Debian package (issue 11): `cargo deb` from the `[package.metadata.deb]` of
//! Cargo.toml holds the binary, both systemd units, the sysusers file, the settings as the
//! conffile /etc/antisway/antisway.toml, and the docs (`dpkg-deb -c`, `dpkg-deb -I`).
//!
//! Packaging needs the release binary: `.ci/run` builds it with `cargo deb` before the
//! tests (an LTO release build is minutes on 2 cores; doing it inside `cargo test` would
//! compete with the timing-sensitive tests). This test packages that binary again with
//! `--no-build` into a temp dir and reads the package back.

mod common;

use std::process::Command;

use common::{repo_path, tool_available};

#[test]
fn the_deb_holds_the_binary_units_sysusers_conffile_and_docs() {
    if !tool_available("cargo-deb") || !tool_available("dpkg-deb") {
        return;
    }
    let binary = repo_path("target/release/antisway");
    if !binary.exists() {
        assert!(
            std::env::var_os("CI").is_none(),
            "target/release/antisway missing: .ci/run builds it with `cargo deb` first"
        );
        eprintln!("SKIPPED: no release binary (run `cargo deb` or `cargo build --release`)");
        return;
    }
    let dir = std::env::temp_dir().join(format!("antisway-deb-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let deb = dir.join("antisway.deb");
    let out = Command::new("cargo")
        .args([
            "deb",
            "--no-build",
            "--no-strip",
            "--fast",
            "--locked",
            "--output",
        ])
        .arg(&deb)
        .current_dir(repo_path(""))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "cargo deb: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let list = Command::new("dpkg-deb")
        .arg("-c")
        .arg(&deb)
        .output()
        .unwrap();
    let info = Command::new("dpkg-deb")
        .arg("-I")
        .arg(&deb)
        .output()
        .unwrap();
    let ctrl = dir.join("control");
    let extracted = Command::new("dpkg-deb")
        .arg("-e")
        .arg(&deb)
        .arg(&ctrl)
        .status()
        .unwrap();
    assert!(extracted.success());
    let conffiles = std::fs::read_to_string(ctrl.join("conffiles")).unwrap_or_default();
    let postinst = std::fs::read_to_string(ctrl.join("postinst")).unwrap_or_default();
    let _ = std::fs::remove_dir_all(&dir);
    let list = String::from_utf8_lossy(&list.stdout).to_string();
    for (path, mode) in [
        ("./usr/bin/antisway", "-rwxr-xr-x"),
        ("./usr/lib/systemd/system/antisway.service", "-rw-r--r--"),
        ("./usr/lib/systemd/system/antisway@.service", "-rw-r--r--"),
        ("./usr/lib/sysusers.d/antisway.conf", "-rw-r--r--"),
        ("./etc/antisway/antisway.toml", "-rw-r--r--"),
        ("./usr/share/doc/antisway/README.md", "-rw-r--r--"),
        ("./usr/share/doc/antisway/operations.md", "-rw-r--r--"),
        ("./usr/share/doc/antisway/copyright", "-rw-r--r--"),
    ] {
        let line = list
            .lines()
            .find(|l| l.ends_with(path))
            .unwrap_or_else(|| panic!("{path} not in the package:\n{list}"));
        assert!(line.starts_with(mode), "{line}");
    }
    let info = String::from_utf8_lossy(&info.stdout).to_string();
    assert!(info.contains("Package: antisway"), "{info}");
    assert!(
        conffiles
            .lines()
            .any(|l| l == "/etc/antisway/antisway.toml"),
        "conffiles: {conffiles:?}"
    );
    assert!(
        postinst.contains("systemd-sysusers antisway.conf"),
        "{postinst}"
    );
}
