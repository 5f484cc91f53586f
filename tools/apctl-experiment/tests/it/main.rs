//! `apctl-experiment` as a user meets it before any robot starts: what it knows, and bad input
//! refused with the file named and nothing written. (The experiments themselves run in the e2e
//! tests, through `apctl experiment`.)

use std::process::{Command, Output};

fn harness(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_apctl-experiment"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .output()
        .expect("apctl-experiment runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn help_lists_every_experiment() {
    let o = harness(&["--help"]);
    assert!(o.status.success());
    let help = String::from_utf8_lossy(&o.stdout);
    for name in [
        "pose-reservation",
        "photograph-search",
        "texture-segment",
        "texture-exception",
        "texture-segments",
        "remote-modes",
        "three-pools",
    ] {
        assert!(help.contains(name), "{name} missing from:\n{help}");
    }
}

#[test]
fn an_unknown_experiment_is_refused_with_the_known_ones_named() {
    let o = harness(&["texture-everything"]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("texture-everything") && e.contains("texture-segments"),
        "{e}"
    );
}

#[test]
fn a_missing_configuration_is_named_and_nothing_is_written() {
    let out = tempfile::tempdir().expect("a temporary directory");
    let o = harness(&[
        "texture-segment",
        "--config",
        "/nonexistent/robot.toml",
        "--out",
        out.path().to_str().expect("a UTF-8 path"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("/nonexistent/robot.toml"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        std::fs::read_dir(out.path())
            .expect("the output directory")
            .count(),
        0
    );
}

#[test]
fn a_configuration_that_is_no_toml_is_refused_at_its_line() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let config = dir.path().join("robot.toml");
    std::fs::write(&config, "robot = \"x\"\nworld = [unclosed\n")
        .expect("writing the configuration");
    let out = dir.path().join("out");
    let o = harness(&[
        "texture-segment",
        "--config",
        config.to_str().expect("a UTF-8 path"),
        "--out",
        out.to_str().expect("a UTF-8 path"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains(config.to_str().expect("a UTF-8 path")) && e.contains("line 2"),
        "{e}"
    );
    assert!(!out.exists());
}
