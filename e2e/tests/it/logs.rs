//! Every process logs through one set-up (`runtime::log`): `name: message` lines on stderr
//! (the level said unless it is `info`), filtered by `RUST_LOG` (default `info`), iceoryx2's own messages among them. Here a
//! world model started where no robot runs: it cannot open the clock and says so.

use std::process::Command;

/// Runs `world-model` in a domain of its own (no services: it fails at its first port) with
/// `RUST_LOG` as given; its stderr lines.
fn world_model(rust_log: Option<&str>) -> Vec<String> {
    let dir = tempfile::tempdir().expect("tmp");
    std::fs::create_dir(dir.path().join("domain")).expect("domain root");
    let mut cmd = Command::new(e2e::binary("world-model"));
    cmd.args(["--robot", "logs", "--domain", "ap_logs"])
        .arg("--domain-root")
        .arg(dir.path().join("domain"))
        .arg("--db")
        .arg(dir.path().join("world.db"))
        .env_remove("RUST_LOG");
    if let Some(v) = rust_log {
        cmd.env("RUST_LOG", v);
    }
    let out = cmd.output().expect("world-model");
    assert!(!out.status.success(), "no robot, no world model");
    String::from_utf8_lossy(&out.stderr)
        .lines()
        .map(str::to_string)
        .collect()
}

#[test]
fn lines_name_their_level_and_process_and_rust_log_chooses_them() {
    // Default (info): the error, named; none of iceoryx2's debug lines.
    let lines = world_model(None);
    assert!(
        lines
            .iter()
            .any(|l| l.starts_with("world-model: error: ") && l.contains("DoesNotExist")),
        "{lines:#?}"
    );
    assert!(lines.iter().all(|l| !l.contains(": debug: ")), "{lines:#?}");

    // debug: iceoryx2's own messages come through the same sink, saying whose and whence.
    let lines = world_model(Some("debug"));
    assert!(
        lines
            .iter()
            .any(|l| l.starts_with("world-model: debug: iceoryx2: ")),
        "{lines:#?}"
    );

    // Per target: iceoryx2 quiet, the rest at debug.
    let lines = world_model(Some("debug,iceoryx2=error"));
    assert!(
        lines.iter().all(|l| !l.contains("iceoryx2: ")),
        "{lines:#?}"
    );
    assert!(lines.iter().any(|l| l.starts_with("world-model: error: ")));

    // A filter that cannot be read is said, and the default used.
    let lines = world_model(Some("warn,,=x"));
    assert!(
        lines
            .iter()
            .any(|l| l.starts_with("world-model: warning: RUST_LOG=`warn,,=x`")),
        "{lines:#?}"
    );
    assert!(lines.iter().any(|l| l.starts_with("world-model: error: ")));
}
