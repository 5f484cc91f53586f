//! The world model as a person uses it (thesis §5.4): objects added, listed, changed and removed
//! with apctl, kept in SQLite across a restart.

use e2e::standin::*;
use ipc_types::domain::OwnedDomain;

fn ok(out: &std::process::Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn list(d: &OwnedDomain) -> serde_json::Value {
    serde_json::from_str(&ok(&apctl_in(d, &["world", "list", "--json"]))).expect("JSON")
}

#[test]
fn a_person_edits_the_world_model_and_it_survives_a_restart() {
    let root = tempfile::tempdir().expect("tmp");
    let d = OwnedDomain::unique("world", root.path()).expect("domain");
    let (_node, _services, _names) = robot_services(&d);
    let db = root.path().join("world.db");
    let wm = spawn_world_model(&d, &db);

    let mut added = String::new();
    for _ in 0..40 {
        let out = apctl_in(
            &d,
            &[
                "world",
                "add",
                "--name",
                "cup",
                "--kind",
                "object",
                "--x",
                "1.5",
                "--y",
                "-2",
                "--existence",
                "0.8",
            ],
        );
        if out.status.success() {
            added = String::from_utf8_lossy(&out.stdout).into_owned();
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(250));
    }
    assert_eq!(
        added.trim(),
        "added object 2",
        "ids 0 and 1 are the world and the robot"
    );
    ok(&apctl_in(&d, &["world", "set", "2", "--x", "3"]));
    let objects = list(&d);
    let cup = objects
        .as_array()
        .expect("objects")
        .iter()
        .find(|o| o["id"] == 2)
        .expect("the cup")
        .clone();
    assert_eq!(
        (
            cup["name"].as_str(),
            cup["place"][0].as_f64(),
            cup["place"][1].as_f64()
        ),
        (Some("cup"), Some(3.0), Some(-2.0))
    );

    // The robot cannot be removed; a refusal says why.
    let refused = apctl_in(&d, &["world", "rm", "1"]);
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains("reserved"));

    // Restarted, the model comes back from its database.
    drop(wm);
    let _wm = spawn_world_model(&d, &db);
    let mut again = serde_json::Value::Null;
    for _ in 0..40 {
        let out = apctl_in(&d, &["world", "list", "--json"]);
        if out.status.success() {
            again = serde_json::from_slice(&out.stdout).expect("JSON");
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(250));
    }
    let names: Vec<&str> = again
        .as_array()
        .expect("objects")
        .iter()
        .filter_map(|o| o["name"].as_str())
        .collect();
    assert_eq!(names, ["world", "robot", "cup"]);
    ok(&apctl_in(&d, &["world", "rm", "2"]));
    assert_eq!(list(&d).as_array().map(Vec::len), Some(2));
}

#[test]
fn the_x3d_snapshot_is_well_formed_xml_with_a_node_per_object() {
    let root = tempfile::tempdir().expect("tmp");
    let d = OwnedDomain::unique("x3d", root.path()).expect("domain");
    let (_node, _services, _names) = robot_services(&d);
    let _wm = spawn_world_model(&d, &root.path().join("world.db"));
    let mut added = 0;
    for (name, kind, x) in [
        ("cup", "object", "1"),
        ("anna", "human", "2"),
        ("a & b", "chair", "3"),
    ] {
        for _ in 0..40 {
            let out = apctl_in(
                &d,
                &["world", "add", "--name", name, "--kind", kind, "--x", x],
            );
            if out.status.success() {
                added += 1;
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(250));
        }
    }
    assert_eq!(added, 3);
    let x3d = root.path().join("world.x3d");
    let out = ok(&apctl_in(
        &d,
        &["world", "x3d", x3d.to_str().expect("utf-8")],
    ));
    let objects = list(&d)
        .as_array()
        .expect("list")
        .iter()
        .filter(|o| o["id"] != 0)
        .count();
    assert!(out.contains(&format!("{objects} object(s)")), "{out}");
    let elements = e2e::xml_elements(&x3d);
    assert_eq!(elements.first().map(|e| e.0.as_str()), Some("X3D"));
    let nodes: Vec<&String> = elements
        .iter()
        .filter(|(n, _)| n == "Transform")
        .filter_map(|(_, a)| a.iter().find(|(k, _)| k == "DEF").map(|(_, v)| v))
        .collect();
    assert_eq!(nodes.len(), objects, "a node per object: {nodes:?}");
    assert!(nodes.iter().all(|n| n.starts_with("obj")));
}
