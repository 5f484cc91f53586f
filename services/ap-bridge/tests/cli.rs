//! `ap-bridge` refuses what it cannot do safely before it touches the domain, and says why: a
//! Zenoh configuration file with a mistake (named by file, line and column), a missing one, and
//! commands accepted from other hosts without authentication. (The bridge between hosts is
//! tested in `e2e/tests/it/bridge.rs`; those tests run this binary too.)

use std::path::Path;
use std::process::{Command, Output};

fn bridge(root: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ap-bridge"))
        .args(["--robot", "test", "--domain", "ap_bridgecli"])
        .arg("--domain-root")
        .arg(root.join("domain"))
        .args(args)
        .current_dir(root)
        .output()
        .expect("run ap-bridge")
}

/// Refused with exit code 1 and `want` in its error line, and the domain's directory never made.
fn refused(root: &Path, args: &[&str], want: &str) -> String {
    let out = bridge(root, args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("ap-bridge: error: "), "{stderr}");
    assert!(stderr.contains(want), "no `{want}` in\n{stderr}");
    assert!(
        !root.join("domain").exists(),
        "a refused bridge made its domain: {stderr}"
    );
    stderr
}

#[test]
fn a_mistake_in_the_zenoh_configuration_is_named_by_file_line_and_column() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(
        dir.path().join("bad.json5"),
        "{\n  mode: \"peer\",\n  listen: { endpoints: [ \"tcp/127.0.0.1:1\" \n",
    )
    .expect("write");
    let e = refused(dir.path(), &["--zenoh-config", "bad.json5"], "bad.json5:3:");
    assert!(!e.contains(".cargo"), "Zenoh's own source place: {e}");
}

#[test]
fn a_missing_zenoh_configuration_is_named() {
    let dir = tempfile::tempdir().expect("tempdir");
    refused(
        dir.path(),
        &["--zenoh-config", "nowhere.json5"],
        "nowhere.json5: No such file",
    );
}

#[test]
fn accepting_commands_without_authentication_is_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    refused(
        dir.path(),
        &["--accept", "*/pool/command"],
        "needs a Zenoh configuration that authenticates every peer",
    );
    // A configuration that exists but authenticates nobody is no better.
    std::fs::write(dir.path().join("open.json5"), "{ mode: \"peer\" }\n").expect("write");
    refused(
        dir.path(),
        &["--accept", "*/pool/command", "--zenoh-config", "open.json5"],
        "docs/bridge.md",
    );
}
