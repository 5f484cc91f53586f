//! `ap-launch --check` on the shipped robots and on a broken configuration.

use std::process::Command;

fn ap_launch(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ap-launch"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .output()
        .expect("run ap-launch")
}

#[test]
fn the_shipped_robots_check() {
    for (robot, says) in [
        (
            "launch/robots/rolloottori.toml",
            "valid, 12 service(s), Resources base=base,ptu=ptu@base",
        ),
        // MARY's arm: arm-control, and the arm's pool and executor.
        (
            "launch/robots/mary.toml",
            "valid, 15 service(s), Resources base=base,ptu=ptu@base,arm=arm@base",
        ),
    ] {
        let out = ap_launch(&["--check", robot]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(stdout.contains(says), "{stdout}");
    }
}

#[test]
fn a_broken_configuration_names_the_file_line_and_column_and_starts_nothing() {
    let dir = tempfile::tempdir().expect("tmp");
    let path = dir.path().join("bad.toml");
    std::fs::write(
        &path,
        "robot = \"x\"\n[domain]\nprefix = \"p\"\nroot = \"/tmp/x\"\n[paths]\nlibrary = []\nstate = \"/tmp/x\"\n\n[[service]]\nname = \"a\"\nprogram = \"/bin/sh\"\n",
    )
    .expect("write");
    let out = ap_launch(&[path.to_str().expect("utf-8 path")]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!(
            "{}:9:1: `/bin/sh` is no ActionPool program",
            path.display()
        )),
        "{err}"
    );
}
