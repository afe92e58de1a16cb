//! The Docker image's build stage builds: `deploy/docker_check.sh`
//! replays the Dockerfile's COPY and RUN lines in an empty temp dir with cargo offline, so
//! a source file the Dockerfile forgets to copy fails CI although no container engine runs
//! here. And the check is not a rubber stamp: the image as it was (no `COPY config`, while
//! src/ include_str!s config/scenarios/) fails it, naming the missing file.

use std::process::Command;

use crate::common::{repo_path, tool_available};

fn docker_check(dockerfile: Option<&std::path::Path>) -> (bool, String) {
    let mut c = Command::new("bash");
    c.arg(repo_path("deploy/docker_check.sh"));
    if let Some(f) = dockerfile {
        c.env("ANTISWAY_DOCKERFILE", f);
    }
    let out = c.output().unwrap();
    let log = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.success(), log)
}

#[test]
#[cfg_attr(
    missing_python3,
    ignore = "python3 is not installed (.ci/run installs it)"
)]
fn the_build_stage_builds_from_what_the_dockerfile_copies() {
    if !tool_available("python3") {
        return;
    }
    let (ok, log) = docker_check(None);
    assert!(ok, "deploy/docker_check.sh failed:\n{log}");
    // The real sources were compiled after they were copied (the stub layer may be cached
    // in target/docker-check from an earlier run, as Docker's layer cache would be). Cargo
    // prints one line for the package: "Checking" when only the crate is checked,
    // "Compiling" when its build script (copied after the stub layer) is built too, which
    // is what the first of the two tests sharing that cache does.
    let after_copy = log.split("== COPY src src").nth(1).unwrap_or_default();
    assert!(
        after_copy.contains("Checking antisway v") || after_copy.contains("Compiling antisway v"),
        "{log}"
    );
    assert!(log.contains("== COPY config config"), "{log}");
}

#[test]
#[cfg_attr(
    missing_python3,
    ignore = "python3 is not installed (.ci/run installs it)"
)]
fn a_dockerfile_that_forgets_config_fails_the_check() {
    if !tool_available("python3") {
        return;
    }
    let good = std::fs::read_to_string(repo_path("Dockerfile")).unwrap();
    assert!(good.contains("\nCOPY config config\n"));
    let dir = std::env::temp_dir().join(format!("antisway-dockerfile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("Dockerfile");
    std::fs::write(&bad, good.replace("\nCOPY config config\n", "\n")).unwrap();
    let (ok, log) = docker_check(Some(&bad));
    let _ = std::fs::remove_dir_all(&dir);
    assert!(!ok, "a Dockerfile without config/ passed:\n{log}");
    assert!(
        log.contains("config/scenarios/") && log.contains("No such file"),
        "{log}"
    );
}
