//! `apctl` commands a robot started by `ap-launch` (thesis §5.7): Tasks added, listed, paused,
//! resumed and removed; the pool paused and resumed; refusals explained.

use e2e::standin::{Launched, write_visit_library};

fn ok(out: &std::process::Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn a_user_commands_the_pool_with_apctl() {
    let root = tempfile::tempdir().expect("tmp");
    let lib = root.path().join("lib");
    write_visit_library(&lib);
    let robot = Launched::start(root.path(), &lib, "apctl");
    robot.line_with("pool-base          running");

    // The pool may still be opening its ports when apctl first asks.
    let mut added = String::new();
    for _ in 0..40 {
        let out = robot.apctl(&[
            "task",
            "add",
            "Visit.xml",
            "--pool",
            "base",
            "--instances",
            "2",
        ]);
        if out.status.success() {
            added = String::from_utf8_lossy(&out.stdout).into_owned();
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(250));
    }
    assert_eq!(added.trim(), "added Task: 1, 2");

    let listing: serde_json::Value =
        serde_json::from_str(&ok(&robot.apctl(&["task", "list", "--json"]))).expect("JSON");
    let tasks = listing["tasks"].as_array().expect("tasks");
    assert_eq!(tasks.len(), 2, "{listing}");
    assert_eq!(listing["actions"].as_array().map(Vec::len), Some(4));

    assert_eq!(
        ok(&robot.apctl(&["task", "pause", "1"])).trim(),
        "paused Task: 1"
    );
    assert_eq!(ok(&robot.apctl(&["pool", "pause"])).trim(), "paused base");
    assert_eq!(ok(&robot.apctl(&["pool", "resume"])).trim(), "resumed base");
    assert_eq!(
        ok(&robot.apctl(&["task", "remove", "2"])).trim(),
        "removed Task: 2"
    );

    // A refused command says why and changes nothing.
    let refused = robot.apctl(&["task", "add", "Missing.xml"]);
    assert!(!refused.status.success());
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(
        err.contains("refused") && err.contains("Missing.xml"),
        "{err}"
    );
    let after: serde_json::Value =
        serde_json::from_str(&ok(&robot.apctl(&["pool", "status", "--json"]))).expect("JSON");
    let states: Vec<&str> = after["tasks"]
        .as_array()
        .expect("tasks")
        .iter()
        .map(|t| t["state"].as_str().unwrap_or(""))
        .collect();
    assert_eq!(states, ["paused"]);
}
