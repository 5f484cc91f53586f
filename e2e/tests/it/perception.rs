//! Perception agents through the real processes (thesis §5.5, §7.1.2): the pose forwarder puts the
//! robot's pose on the robot object, the leg detector puts a walking person in the world model
//! where the simulator has them.

use std::time::Duration;

use e2e::simulated::*;
use e2e::standin::*;
use runtime::domain::OwnedDomain;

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

const CORRIDOR: &str = r#"
name = "corridor"
start = [1.0, 4.0, 0.0]
[[wall]]
points = [[0.0, 0.0], [9.0, 0.0], [9.0, 8.0], [0.0, 8.0], [0.0, 0.0]]
[[person]]
name = "visitor"
path = [[6.5, 4.3], [2.0, 4.3]]
repeat = true
speed = 0.6
"#;

const TOO_CLOSE: &str = r#"<ELheader name="Human too close" threshold="2.0" exeFilename="human_too_close" frequency="10">
  <RESPONSE command="addAction" filename="Noted.xml" pool="ptu"/>
</ELheader>"#;
const TOO_FAR: &str = r#"<ELheader name="Human too far" threshold="3.0" exeFilename="human_too_far" frequency="10">
  <RESPONSE command="addAction" filename="Noted.xml" pool="ptu"/>
</ELheader>"#;
const NOTED: &str = r#"<Action name="Noted" lambda="0.2" time="1, 0.5"></Action>"#;

/// §7.1.2 and §7.2.3 through the real processes: a person walks up to the robot and away, again
/// and again; the leg detector puts them in the world model, and the event listener's "human too
/// close" (2 m) fires once per approach and "human too far" (3 m) once per leaving.
#[test]
fn a_person_approaching_fires_too_close_once_per_approach_and_too_far_when_leaving() {
    use ipc_types::el::ElEvent;
    use runtime::channel::Receiver;

    let root = tempfile::tempdir().expect("tmp");
    let world = root.path().join("corridor.toml");
    std::fs::write(&world, CORRIDOR).expect("world");
    let lib = root.path().join("lib");
    std::fs::create_dir_all(&lib).expect("lib");
    std::fs::write(lib.join("Noted.xml"), NOTED).expect("write");
    let d = OwnedDomain::unique("approach", root.path()).expect("domain");
    let (node, _services, names) = robot_services(&d);
    let events: Receiver<ElEvent> = Receiver::open(&node, &names.el_event()).expect("events");
    // The host's answers go to the pool that asked only (one channel per pool).
    let answers = |r| -> Receiver<ipc_types::el::ElReply> {
        Receiver::open(&node, &names.el_reply(r)).expect("el replies")
    };
    let (ptu_answers, base_answers) = (
        answers(ipc_types::Resource::named("ptu")),
        answers(ipc_types::Resource::named("base")),
    );
    let _wm = spawn_world_model(&d, &root.path().join("world.db"));
    let _sim = spawn_sim(&d, &world, "rolloottori", 1);
    let _base = spawn_base_control(&d, &world, "rolloottori");
    let _pose = spawn_service(&d, "pose-forwarder", &[]);
    let _legs = spawn_service(&d, "leg-detector", &[]);
    let _els = spawn_scaled(&d, "event-listener", &["--library".as_ref(), lib.as_ref()]);
    let body = Body::open(&node, &names);
    body.wait_ready();

    // Started as a pool's ELstart would: owned by Task 1, watching everyone (no object).
    let _commands = start_els(&node, &names, &[(1, TOO_CLOSE), (2, TOO_FAR)]);

    let mut answered = Vec::new();
    ptu_answers
        .wait_until(Duration::from_secs(20), |r| {
            answered.push(r.id);
            answered.len() == 2
        })
        .expect("el replies");
    answered.sort_unstable();
    assert_eq!(answered, [1, 2], "both Starts answered to the PTU pool");

    // Three approaches: 4.5 m each way at 0.6 m/s is 15 s of robot time a round.
    let fired = firings(&events, &body, 46.0);
    eprintln!("fired: {fired:?}");
    let mut to_base = Vec::new();
    base_answers
        .drain(|r| to_base.push(r.id))
        .expect("el replies");
    assert!(
        to_base.is_empty(),
        "the base pool got answers to the PTU pool's: {to_base:?}"
    );
    let kinds: Vec<&str> = fired.iter().map(|f| f.0.as_str()).collect();
    let closes = kinds.iter().filter(|k| **k == "human_too_close").count();
    assert_eq!(closes, 3, "once per approach: {fired:?}");
    // Far when first seen (6.5 m), then after each approach: alternating with close.
    assert_eq!(kinds.first(), Some(&"human_too_far"), "{fired:?}");
    for pair in kinds.windows(2) {
        assert_ne!(
            pair[0], pair[1],
            "each fires once until the other did: {fired:?}"
        );
    }
    // Fired where the person really was (the detector and the EL loop lag a little).
    for (kind, _, distance) in &fired {
        match kind.as_str() {
            "human_too_close" => assert!(*distance < 2.4, "{fired:?}"),
            _ => assert!(*distance > 2.6, "{fired:?}"),
        }
    }
}

const LAB: &str = r#"
name = "lab"
start = [1.0, 1.0, 0.0]
[[wall]]
points = [[0.0, 0.0], [10.0, 0.0], [10.0, 8.0], [0.0, 8.0], [0.0, 0.0]]
[[object]]
name = "blue-ball"
kind = "ball"
shape = "disc"
at = [6.0, 3.0]
size = [0.3, 0.3]
height = 0.3
colour = [30, 60, 220]
"#;

/// §7.1.2's "search for an object" through the real processes: the PTU looks somewhere and takes
/// a picture; the object search finds the known ball in it and the world model places it where
/// the simulator has it. A picture of somewhere else finds nothing.
#[test]
fn the_object_search_puts_the_ball_it_sees_in_the_world_model_where_it_is() {
    let root = tempfile::tempdir().expect("tmp");
    let world = root.path().join("lab.toml");
    std::fs::write(&world, LAB).expect("world");
    let d = OwnedDomain::unique("search", root.path()).expect("domain");
    let (node, _services, names) = robot_services(&d);
    let _wm = spawn_world_model(&d, &root.path().join("world.db"));
    let _sim = spawn_sim(&d, &world, "mary", 1);
    let _base = spawn_base_control(&d, &world, "mary");
    let _ptu = spawn_ptu_control(&d, "mary");
    let catalogue = e2e::repo().join("launch/objects/known.toml");
    let _search = spawn_service(
        &d,
        "object-search",
        &["--objects".as_ref(), catalogue.as_ref()],
    );
    Body::open(&node, &names).wait_ready();
    let png = root.path().join("shot.png");
    let snapshot = |pan: &str| {
        let out = apctl_in(&d, &["ptu", "point", pan, "-12"]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stdout)
        );
        let out = apctl_in(&d, &["ptu", "snapshot", png.to_str().expect("utf-8")]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    let balls = || -> Vec<serde_json::Value> {
        world_list(&d)
            .into_iter()
            .filter(|o| o["name"] == "blue-ball")
            .collect()
    };

    // Away from the ball: nothing found.
    snapshot("-60");
    std::thread::sleep(Duration::from_millis(500));
    assert!(balls().is_empty(), "{:?}", balls());

    // Towards it (21.8° from (1, 1)): found, placed near (6, 3); a second look fuses into it.
    snapshot("20");
    snapshot("24");
    let mut found = Vec::new();
    for _ in 0..20 {
        found = balls();
        if !found.is_empty() {
            break;
        }
        std::thread::sleep(Duration::from_millis(250));
    }
    assert_eq!(found.len(), 1, "one ball, both looks fused: {found:?}");
    let b = &found[0];
    let (x, y) = (
        b["place"][0].as_f64().expect("x"),
        b["place"][1].as_f64().expect("y"),
    );
    let off = (x - 6.0).hypot(y - 3.0);
    eprintln!("ball placed at ({x:.2}, {y:.2}), {off:.2} m from where it is");
    assert!(off < 0.4, "{b}");
    assert_eq!(b["kind"], "ball");
}

/// The ELs `els` (id, XML) started on the PTU pool's Task 1, as its ELstart would; the sender,
/// to be kept until they are answered (a dropped publisher's samples are never read).
#[must_use]
fn start_els(
    node: &iceoryx2::node::Node<runtime::channel::Ipc>,
    names: &ipc_types::services::ServiceNames,
    els: &[(u64, &str)],
) -> runtime::channel::SliceSender<ipc_types::el::ElCommandHeader> {
    use ipc_types::el::{ElCommandHeader, ElCommandKind};
    use runtime::channel::SliceSender;
    let commands: SliceSender<ElCommandHeader> =
        SliceSender::open(node, &names.el_command(), 1024).expect("el commands");
    for &(el_id, xml) in els {
        let header = ElCommandHeader {
            id: el_id,
            kind: ElCommandKind::Start.into(),
            pool: ipc_types::Resource::named("ptu"),
            task_id: 1,
            el_id,
            file: format!("el{el_id}.xml").as_str().into(),
            ..Default::default()
        };
        let deadline = std::time::Instant::now() + Duration::from_secs(20);
        while commands.send(header, xml.as_bytes()).expect("send") == 0 {
            assert!(
                std::time::Instant::now() < deadline,
                "the event listener listens"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }
    commands
}

/// Every EL firing for `seconds` of robot time: its kind, when, and how far the person truly was
/// from the robot just after.
fn firings(
    events: &runtime::channel::Receiver<ipc_types::el::ElEvent>,
    body: &Body,
    seconds: f64,
) -> Vec<(String, f64, f64)> {
    use ipc_types::el::ElEventKind;
    let mut fired: Vec<(String, f64, f64)> = Vec::new();
    let start = body.truth_now().stamp.as_secs_f64();
    loop {
        let mut now_fired = Vec::new();
        events
            .wait_until(Duration::from_millis(20), |e| {
                if e.event == ElEventKind::Fired {
                    now_fired.push(e.kind_name.as_str().to_string());
                }
                false
            })
            .expect("events");
        // The truth just after the event (20 ms of wall time is 0.2 s of robot time here).
        let truth = body.truth_now();
        let t = truth.stamp.as_secs_f64();
        let p = truth.people[0].pose;
        let distance = (p.x - truth.robot.x).hypot(p.y - truth.robot.y);
        fired.extend(now_fired.into_iter().map(|k| (k, t, distance)));
        if t - start > seconds {
            break;
        }
    }
    fired
}
