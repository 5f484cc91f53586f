//! Perception agents through the real processes (thesis §5.5, §7.1.2): the pose forwarder puts the
//! robot's pose on the robot object, the leg detector puts a walking person in the world model
//! where the simulator has them.

use std::time::Duration;

use e2e::simulated::*;
use e2e::standin::*;
use ipc_types::domain::OwnedDomain;

const ROOM: &str = r#"
name = "room"
start = [1.0, 4.0, 0.0]
[[wall]]
points = [[0.0, 0.0], [9.0, 0.0], [9.0, 8.0], [0.0, 8.0], [0.0, 0.0]]
[[object]]
name = "chair"
kind = "chair"
shape = "legs"
at = [3.0, 5.5]
size = [0.45, 0.45]
[[person]]
name = "walker"
path = [[4.0, 6.5], [4.0, 1.5]]
repeat = true
speed = 0.5
"#;

fn world_list(d: &OwnedDomain) -> Vec<serde_json::Value> {
    let out = apctl_in(d, &["world", "list", "--json"]);
    serde_json::from_slice::<serde_json::Value>(&out.stdout)
        .ok()
        .and_then(|v| v.as_array().cloned())
        .unwrap_or_default()
}

#[test]
fn the_robot_and_a_walking_person_appear_in_the_world_model_where_they_are() {
    let root = tempfile::tempdir().expect("tmp");
    let world = root.path().join("room.toml");
    std::fs::write(&world, ROOM).expect("world");
    let d = OwnedDomain::unique("perception", root.path()).expect("domain");
    let (node, _services, names) = robot_services(&d);
    let _wm = spawn_world_model(&d, &root.path().join("world.db"));
    let _sim = spawn_sim(&d, &world, "rolloottori", 1);
    let _base = spawn_base_control(&d, &world, "rolloottori");
    let _pose = spawn_service(&d, "pose-forwarder", &[]);
    let _legs = spawn_service(&d, "leg-detector", &[]);
    let body = Body::open(&node, &names);
    body.wait_ready();

    let mut found = None;
    for _ in 0..60 {
        std::thread::sleep(Duration::from_millis(250));
        let objects = world_list(&d);
        let robot = objects.iter().find(|o| o["id"] == 1).cloned();
        let human = objects
            .iter()
            .filter(|o| o["kind"] == "human" && o["existence"].as_f64().unwrap_or(0.0) >= 0.5)
            .cloned()
            .collect::<Vec<_>>();
        let robot_there = robot
            .as_ref()
            .is_some_and(|r| (r["place"][0].as_f64().unwrap_or(0.0) - 1.0).abs() < 0.1);
        if robot_there && !human.is_empty() {
            found = Some((robot, human, body.truth_now()));
            break;
        }
    }
    let (robot, humans, truth) = found.expect("the robot's pose and a human reach the world model");
    let robot = robot.expect("robot");
    assert!(
        (robot["place"][1].as_f64().expect("y") - 4.0).abs() < 0.1,
        "{robot}"
    );
    // Where the script had the person when each human was last observed (its `time_s`): down
    // the line x = 4 from y = 6.5 to 1.5 at 0.5 m/s, and back.
    let scripted = |t: f64| {
        let along = (0.5 * t) % 10.0;
        (
            4.0,
            if along <= 5.0 {
                6.5 - along
            } else {
                1.5 + (along - 5.0)
            },
        )
    };
    let nearest = humans
        .iter()
        .map(|h| {
            let (x, y) = scripted(h["time_s"].as_f64().unwrap_or(f64::NAN));
            (h["place"][0].as_f64().unwrap_or(f64::NAN) - x)
                .hypot(h["place"][1].as_f64().unwrap_or(f64::NAN) - y)
        })
        .fold(f64::INFINITY, f64::min);
    assert!(
        nearest < 0.5,
        "nearest human {nearest:.2} m from where the person was then: {humans:?} (truth now {:?})",
        truth.people[0].pose
    );
    assert!(
        humans.iter().all(|h| {
            let (x, y) = (
                h["place"][0].as_f64().unwrap_or(0.0),
                h["place"][1].as_f64().unwrap_or(0.0),
            );
            (x - 3.0).hypot(y - 5.5) > 0.4
        }),
        "the chair is no human: {humans:?}"
    );
}
