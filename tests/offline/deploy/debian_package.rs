//! The Debian package: `cargo deb` from the `[package.metadata.deb]` of Cargo.toml holds the
//! binary, the man page and completions, both systemd units and the sysusers file (through
//! cargo-deb's systemd integration), the settings as the conffile
//! /etc/antisway/antisway.toml and the docs; its maintainer scripts restart a running
//! daemon after an upgrade, stop it on removal and enable nothing; Debian's `lintian` finds
//! no error in it, and every other tag it reports is one docs/packaging.md explains.
//!
//! The package is built from the binary under test (`CARGO_BIN_EXE_antisway`; what the
//! package holds does not depend on how the binary was optimised), copied into a target
//! directory of this test's own: `cargo deb` stages its files under the target directory,
//! and the repository's `target/debian/` (where `cargo deb` puts the package a user
//! installs) must be left as it was.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common::{antisway, repo_path, tool_available};

/// Files of `dir` with their lengths and modification times (None: no such directory).
fn snapshot(dir: &Path) -> Option<BTreeSet<(String, u64, std::time::SystemTime)>> {
    let rd = std::fs::read_dir(dir).ok()?;
    Some(
        rd.filter_map(|e| e.ok())
            .filter_map(|e| {
                let m = e.metadata().ok()?;
                Some((
                    e.file_name().to_string_lossy().into_owned(),
                    m.len(),
                    m.modified().ok()?,
                ))
            })
            .collect(),
    )
}

struct Built {
    dir: PathBuf,
    deb: PathBuf,
}

impl Drop for Built {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// Builds the package into a temp dir, in a target directory of its own.
fn build(tag: &str) -> Option<Built> {
    if !tool_available("cargo-deb") || !tool_available("dpkg-deb") {
        return None;
    }
    let dir = std::env::temp_dir().join(format!("antisway-deb-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let target = dir.join("target");
    std::fs::create_dir_all(target.join("release")).unwrap();
    std::fs::copy(
        env!("CARGO_BIN_EXE_antisway"),
        target.join("release/antisway"),
    )
    .unwrap();
    let deb = dir.join("antisway.deb");
    let before = snapshot(&repo_path("target/debian"));
    let out = Command::new("cargo")
        .args([
            "deb",
            "--no-build",
            "--strip",
            "--fast",
            "--locked",
            "--output",
        ])
        .arg(&deb)
        .env("CARGO_TARGET_DIR", &target)
        .current_dir(repo_path(""))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "cargo deb: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        snapshot(&repo_path("target/debian")),
        before,
        "building the test's package touched the repository's target/debian/"
    );
    Some(Built { dir, deb })
}

fn dpkg_deb(args: &[&str], deb: &Path) -> String {
    let out = Command::new("dpkg-deb")
        .args(args)
        .arg(deb)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
#[cfg_attr(
    any(missing_cargo_deb, missing_dpkg_deb),
    ignore = "cargo-deb or dpkg-deb is not installed (.ci/run installs it)"
)]
fn the_deb_holds_the_binary_units_sysusers_conffile_man_page_and_docs() {
    let Some(b) = build("content") else { return };
    let list = dpkg_deb(&["-c"], &b.deb);
    let info = dpkg_deb(&["-I"], &b.deb);
    for (suffix, mode) in [
        ("/usr/bin/antisway", "-rwxr-xr-x"),
        ("/systemd/system/antisway.service", "-rw-r--r--"),
        ("/systemd/system/antisway@.service", "-rw-r--r--"),
        ("/sysusers.d/antisway.conf", "-rw-r--r--"),
        ("./etc/antisway/antisway.toml", "-rw-r--r--"),
        ("./usr/share/man/man1/antisway.1.gz", "-rw-r--r--"),
        (
            "./usr/share/bash-completion/completions/antisway",
            "-rw-r--r--",
        ),
        ("./usr/share/zsh/vendor-completions/_antisway", "-rw-r--r--"),
        (
            "./usr/share/fish/vendor_completions.d/antisway.fish",
            "-rw-r--r--",
        ),
        ("./usr/share/doc/antisway/README.md", "-rw-r--r--"),
        ("./usr/share/doc/antisway/operations.md", "-rw-r--r--"),
        ("./usr/share/doc/antisway/commissioning.md", "-rw-r--r--"),
        ("./usr/share/doc/antisway/runbook.md", "-rw-r--r--"),
        ("./usr/share/doc/antisway/packaging.md", "-rw-r--r--"),
        (
            "./usr/share/doc/antisway/examples/realtime.conf",
            "-rw-r--r--",
        ),
        (
            "./usr/share/doc/antisway/examples/grafana-dashboard.json",
            "-rw-r--r--",
        ),
        ("./usr/share/doc/antisway/copyright", "-rw-r--r--"),
        ("./usr/share/doc/antisway/changelog.Debian.gz", "-rw-r--r--"),
    ] {
        let line = list
            .lines()
            .find(|l| l.ends_with(suffix))
            .unwrap_or_else(|| panic!("{suffix} not in the package:\n{list}"));
        assert!(line.starts_with(mode), "{line}");
    }
    assert!(info.contains("Package: antisway"), "{info}");
    // postinst creates the user with systemd-sysusers.
    assert!(
        info.contains("Depends:") && info.contains("systemd | systemd-standalone-sysusers"),
        "{info}"
    );

    let ctrl = b.dir.join("control");
    let ok = Command::new("dpkg-deb")
        .arg("-e")
        .arg(&b.deb)
        .arg(&ctrl)
        .status()
        .unwrap();
    assert!(ok.success());
    let read = |f: &str| std::fs::read_to_string(ctrl.join(f)).unwrap_or_default();
    let conffiles = read("conffiles");
    assert!(
        conffiles
            .lines()
            .any(|l| l == "/etc/antisway/antisway.toml"),
        "conffiles: {conffiles:?}"
    );
    let (postinst, prerm, postrm) = (read("postinst"), read("prerm"), read("postrm"));
    // The marker cargo-deb replaces with its systemd part (Debian's name for it).
    let marker = ["#DEB", "HEL", "PER#"].concat();
    for (name, script) in [
        ("postinst", &postinst),
        ("prerm", &prerm),
        ("postrm", &postrm),
    ] {
        assert!(!script.is_empty(), "no {name}");
        assert!(
            !script.contains(&marker),
            "{name}: cargo-deb's marker {marker} left:\n{script}"
        );
        let sh = Command::new("sh")
            .arg("-n")
            .arg(ctrl.join(name))
            .status()
            .unwrap();
        assert!(sh.success(), "{name} is not valid sh");
    }
    // The user and the state directory.
    let sysusers = postinst
        .find("systemd-sysusers")
        .unwrap_or_else(|| panic!("no systemd-sysusers:\n{postinst}"));
    assert!(postinst[sysusers..]
        .lines()
        .next()
        .unwrap()
        .ends_with(" antisway.conf"));
    // The directory is made for the user, so after the user exists.
    let dir = postinst.find("install -d -o antisway").unwrap_or(0);
    assert!(
        dir > sysusers,
        "the state directory is made before the user:\n{postinst}"
    );
    assert!(
        postinst.contains("install -d -o antisway -g antisway -m 0750 /var/lib/antisway"),
        "{postinst}"
    );
    // Upgrade: the running daemon is restarted after the new files are in place.
    assert!(
        postinst.contains("restart") && postinst.contains("antisway.service"),
        "no restart on upgrade:\n{postinst}"
    );
    // Removal: stopped (prerm). Not on upgrade: it keeps running until postinst restarts it.
    assert!(
        prerm.contains("\"$1\" = remove") || prerm.contains("\"$1\" = \"remove\""),
        "{prerm}"
    );
    assert!(
        prerm.contains("stop antisway.service"),
        "no stop on removal:\n{prerm}"
    );
    // The per-crane instances as well.
    assert!(prerm.contains("stop 'antisway@*.service'"), "{prerm}");
    assert!(
        postinst.contains("try-restart 'antisway@*.service'"),
        "{postinst}"
    );
    // Nothing enabled or started by a first install: the settings need a PLC address first.
    assert!(
        !postinst.contains("deb-systemd-invoke start"),
        "a first install starts the daemon:\n{postinst}"
    );
    // The only enabling is cargo-deb's re-enable of a unit the admin had enabled before.
    let enables = postinst
        .lines()
        .filter(|l| l.contains(" enable antisway"))
        .count();
    assert!(
        enables == 0 || postinst.contains("--quiet was-enabled antisway.service"),
        "units enabled on install:\n{postinst}"
    );
    assert!(postrm.contains("rm -rf /var/lib/antisway"), "{postrm}");
}

/// The man page and the completions in deploy/debian/ are what the binary generates from
/// its clap definitions (regenerate: see docs/packaging.md).
#[test]
fn the_shipped_man_page_and_completions_match_the_command_line() {
    for (args, file) in [
        (vec!["manpage"], "deploy/debian/antisway.1"),
        (
            vec!["completions", "bash"],
            "deploy/debian/completions/antisway.bash",
        ),
        (
            vec!["completions", "zsh"],
            "deploy/debian/completions/_antisway",
        ),
        (
            vec!["completions", "fish"],
            "deploy/debian/completions/antisway.fish",
        ),
    ] {
        let out = antisway().args(&args).output().unwrap();
        assert!(out.status.success(), "antisway {args:?}");
        let shipped = std::fs::read(repo_path(file)).unwrap_or_default();
        assert!(
            out.stdout == shipped,
            "{file} is stale: regenerate it with `antisway {}` (docs/packaging.md)",
            args.join(" ")
        );
    }
    let man =
        String::from_utf8(std::fs::read(repo_path("deploy/debian/antisway.1")).unwrap()).unwrap();
    for needed in [
        ".TH antisway 1",
        "ANTISWAY RUN",
        "ANTISWAY CHECK-CONFIG",
        "EXIT STATUS",
        "/var/lib/antisway/recordings",
    ] {
        assert!(man.contains(needed), "man page lacks {needed}");
    }
}

/// The tags docs/packaging.md explains: the rows of its lintian table, "| `tag` | ...".
fn explained_tags() -> BTreeSet<String> {
    let doc = std::fs::read_to_string(repo_path("docs/packaging.md")).unwrap();
    doc.lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split('`').next())
        .map(str::to_string)
        .collect()
}

#[test]
#[cfg_attr(
    any(missing_cargo_deb, missing_dpkg_deb, missing_lintian),
    ignore = "cargo-deb, dpkg-deb or lintian is not installed (.ci/run installs it)"
)]
fn lintian_finds_no_error_and_every_other_tag_is_explained() {
    if !tool_available("lintian") {
        return;
    }
    let Some(b) = build("lintian") else { return };
    let out = Command::new("lintian")
        .args([
            "--tag-display-limit",
            "0",
            "--display-info",
            "--fail-on",
            "error",
        ])
        .arg(&b.deb)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    eprintln!("lintian:\n{text}");
    // "E: antisway: tag-name detail..." / "W: ..." / "I: ..."
    let tags: Vec<(char, String)> = text
        .lines()
        .filter_map(|l| {
            let (kind, rest) = l.split_once(": ")?;
            let kind = kind.chars().next()?;
            let tag = rest.split_once(": ")?.1.split_whitespace().next()?;
            Some((kind, tag.to_string()))
        })
        .collect();
    let errors: Vec<&String> = tags
        .iter()
        .filter(|(k, _)| *k == 'E')
        .map(|(_, t)| t)
        .collect();
    assert!(errors.is_empty(), "lintian errors {errors:?}:\n{text}");
    assert!(
        out.status.success(),
        "lintian failed: {}\n{text}",
        String::from_utf8_lossy(&out.stderr)
    );
    let explained = explained_tags();
    for (kind, tag) in &tags {
        assert!(
            explained.contains(tag),
            "lintian {kind}: {tag} is not explained in docs/packaging.md:\n{text}"
        );
    }
}
