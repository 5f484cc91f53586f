//! §5.1: Task, Action and EL files name pools by the Resource's name, checked against the pools of
//! the robot that runs them.

use tasks::registry::ElKindSpec;
use tasks::{Library, Registry};

/// The first problem of `text` (a file called `name`) on a robot with `pools`, without its path.
fn load(name: &str, text: &str, pools: &[&str]) -> Result<(), String> {
    let dir = tempfile::tempdir().expect("tmp");
    std::fs::write(dir.path().join("LookAndDwell.xml"), LOOK).expect("write");
    let path = dir.path().join(name);
    std::fs::write(&path, text).expect("write");
    let mut registry = Registry::new();
    registry.register_el_kind(ElKindSpec {
        name: "seen",
        description: "a test kind",
        needs_object: false,
    });
    registry.set_pools(pools.iter().map(|p| p.to_string()));
    let mut library = Library::default();
    library.add_dir(dir.path().to_path_buf());
    tasks::load(&path, library, &registry)
        .map(|_| ())
        .map_err(|e| e.to_string().replace(&format!("{}:", path.display()), ""))
}

const LOOK: &str = r#"<Action name="Look"><Plan>
  <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
  <SingleTask name="FINALSTATE" category="FlowControl" id="1"/>
  <Connections><Connect From="0" FromPos="3" To="1" ToPos="1"/></Connections>
</Plan></Action>
"#;

const REMOTE: &str = r#"<Action name="Point at it">
  <Remote pool="arm" filename="LookAndDwell.xml" mode="monitored"/>
</Action>
"#;

const RESPONSE: &str = r#"<ELheader name="Seen" threshold="0.7" exeFilename="seen" frequency="5">
  <RESPONSE command="addAction" filename="LookAndDwell.xml" pool="arm"/>
</ELheader>
"#;

#[test]
fn a_pool_the_robot_has_is_taken_and_another_refused_where_it_is_named() {
    let three = ["base", "ptu", "arm"];
    load("Point.xml", REMOTE, &three).expect("MARY has an arm");
    load("Seen.xml", RESPONSE, &three).expect("MARY has an arm");
    let e = load("Point.xml", REMOTE, &["base", "ptu"]).expect_err("no arm");
    assert!(
        e.starts_with("2:11: `arm` is no pool of this robot (its pools: base, ptu)"),
        "{e}"
    );
    let e = load("Seen.xml", RESPONSE, &["base", "ptu"]).expect_err("no arm");
    assert!(e.starts_with("2:61: `arm` is no pool"), "{e}");
    load("Point.xml", REMOTE, &[]).expect("pools not known: any name");
}

#[test]
fn a_remote_action_or_an_els_addition_may_name_another_robots_pool_and_a_malformed_one_is_refused()
{
    let two = ["base", "ptu"];
    let on = |pool: &str| REMOTE.replace("pool=\"arm\"", &format!("pool=\"{pool}\""));
    load("Point.xml", &on("mary/arm"), &two).expect("MARY's arm, from another robot");
    for bad in ["mary/Arm", "/arm", "mary/", "ma ry/arm", "mary/arm/x"] {
        let e = load("Point.xml", &on(bad), &two).expect_err(bad);
        assert!(e.starts_with(&format!("2:11: `{bad}` is no pool")), "{e}");
    }
    // An EL's response adds to another robot's pool; ids mean nothing there, so nothing else.
    let response = |pool: &str| RESPONSE.replace("pool=\"arm\"", &format!("pool=\"{pool}\""));
    load("Seen.xml", &response("mary/arm"), &two).expect("an Action added to MARY's arm");
    let e = load("Seen.xml", &response("mary/Arm"), &two).expect_err("no Resource name");
    assert!(e.starts_with("2:61: `mary/Arm` is no pool"), "{e}");
    let remove = response("mary/arm").replace("addAction", "removeAction");
    let e = load("Seen.xml", &remove, &two).expect_err("an id of another robot");
    assert!(
        e.contains("`mary/arm` is another robot's pool, which only addAction and addTask reach"),
        "{e}"
    );
}
