//! The executor on the simulated robot, through the real processes: an aPlan that points the PTU
//! at a textured wall and takes a picture ends with the picture stored as the object's texture in
//! the world model (thesis §6.2.2; §7.2.2's picture-taking Action). The test plays the pool.

use std::time::{Duration, Instant};

use e2e::simulated::*;
use e2e::standin::*;
use ipc_types::Resource;
use ipc_types::executor::{Control, ControlKind, Outcome, RunHeader, RunResult};
use runtime::channel::{Receiver, SliceSender};
use runtime::domain::OwnedDomain;

const WALL: &str = r#"
name = "textured"
start = [2.0, 1.5, 0.0]
[[wall]]
points = [[0.0, 0.0], [5.0, 0.0], [5.0, 3.0], [0.0, 3.0], [0.0, 0.0]]
[[segment]]
name = "target"
from = [5.0, 2.5]
to = [5.0, 0.5]
bottom = 0.6
top = 1.8
seed = 42
"#;

const PICTURE: &str = r#"<Action name="Picture of the wall" lambda="0.2" time="1, 0.5">
  <Plan>
    <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
    <SingleTask name="ptu_point_at" category="ptu" id="1">
      <Parameter type="Double" value="5" name="x"/>
      <Parameter type="Double" value="1.5" name="y"/>
      <Parameter type="Double" value="1.15" name="z"/>
    </SingleTask>
    <SingleTask name="take_picture" category="ptu" id="2">
      <Parameter type="Integer" value="0" name="texture_of"/>
    </SingleTask>
    <SingleTask name="FINALSTATE" category="FlowControl" id="3"/>
    <Connections>
      <Connect From="0" FromPos="3" To="1" ToPos="1"/>
      <Connect From="1" FromPos="3" To="2" ToPos="1"/>
      <Connect From="2" FromPos="3" To="3" ToPos="1"/>
    </Connections>
  </Plan>
</Action>
"#;

const EDIT: &str = r#"<Action name="Mark the wall" lambda="0.2" time="1, 0.5">
  <Plan>
    <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
    <SingleTask name="wm_write" category="any" id="1">
      <Parameter type="String" value="existence" name="attribute"/>
      <Parameter type="Unknown" value="0.9" name="value"/>
    </SingleTask>
    <SingleTask name="FINALSTATE" category="FlowControl" id="2"/>
    <Connections>
      <Connect From="0" FromPos="3" To="1" ToPos="1"/>
      <Connect From="1" FromPos="3" To="2" ToPos="1"/>
    </Connections>
  </Plan>
</Action>
"#;

/// Plays the pool of `pool`: sends `xml` as run `run_id` (at `object`) until an executor
/// listens, and returns the run's result.
fn run_plan(
    node: &iceoryx2::prelude::Node<runtime::channel::Ipc>,
    names: &ipc_types::services::ServiceNames,
    pool: Resource,
    run_id: u64,
    object: u64,
    xml: &str,
) -> RunResult {
    let runs: SliceSender<RunHeader> =
        SliceSender::open(node, &names.exec_run(pool), 4096).expect("runs");
    let results: Receiver<RunResult> =
        Receiver::open(node, &names.exec_result(pool)).expect("results");
    let header = RunHeader {
        run_id,
        object,
        action_file: format!("run{run_id}.xml").as_str().into(),
        ..Default::default()
    };
    // Until the executor listens, nobody receives the run.
    let deadline = Instant::now() + Duration::from_secs(20);
    while runs.send(header.clone(), xml.as_bytes()).expect("run") == 0 {
        assert!(Instant::now() < deadline, "the executor listens");
        std::thread::sleep(Duration::from_millis(100));
    }
    let mut result = None;
    assert!(
        results
            .wait_until(Duration::from_secs(60), |r| {
                result = Some(r.clone());
                r.run_id == run_id
            })
            .expect("results"),
        "run {run_id} ends"
    );
    result.expect("result")
}

#[test]
fn a_picture_taking_plan_stores_the_wall_as_the_objects_texture_and_an_edit_lands() {
    let root = tempfile::tempdir().expect("tmp");
    let world_path = root.path().join("textured.toml");
    std::fs::write(&world_path, WALL).expect("world");
    let segment = sim::world::World::load(&world_path)
        .expect("world")
        .segment("target")
        .expect("segment")
        .clone();
    let d = OwnedDomain::unique("exec-sim", root.path()).expect("domain");
    let (node, _services, names) = robot_services(&d);
    let db = root.path().join("world.db");
    let _wm = spawn_world_model(&d, &db);
    let _sim = spawn_sim(&d, &world_path, "rolloottori", 1);
    let _base = spawn_base_control(&d, &world_path, "rolloottori");
    let _ptu = spawn_ptu_control(&d, "rolloottori");
    let _exec = spawn_scaled_executor(&d, "ptu");
    Body::open(&node, &names).wait_ready();

    // The wall segment as a world-model object (id 2: 0 and 1 are the world and the robot).
    let mut added = false;
    for _ in 0..40 {
        let out = apctl_in(
            &d,
            &[
                "world", "add", "--name", "target", "--kind", "segment", "--x", "5", "--y", "1.5",
            ],
        );
        if out.status.success() {
            added = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(250));
    }
    assert!(added, "the world model takes the segment");

    let r = run_plan(&node, &names, Resource::named("ptu"), 7, 2, PICTURE);
    assert_eq!(r.outcome, Outcome::Succeeded, "{}", r.message.as_str());

    // The world model names the stored texture; the texture is the wall as the camera saw it.
    let texture = texture_of(&d, 2);
    assert_ne!(texture, 0, "the object has a texture");
    let store = world_model::store::Store::open(&db).expect("db");
    let t = store.texture(texture).expect("read").expect("stored");
    assert_eq!((t.width, t.height, t.format.as_str()), (320, 240, "rgb8"));
    // The picture's centre is the wall's point (5, 1.5) at the camera's height: that cell's colour.
    let truth = segment.texture(1.0, 1.15 - segment.bottom).expect("inside");
    let near = |i: usize| (0..3).all(|k| t.pixels[i + k].abs_diff(truth[k]) <= 2);
    let centre = (120 * 320 + 160) * 3;
    assert!(
        [centre, centre - 3, centre - 320 * 3, centre - 320 * 3 - 3]
            .into_iter()
            .any(near),
        "centre {:?} truth {truth:?}",
        &t.pixels[centre..centre + 3]
    );

    // The X3D snapshot carries the texture, written beside it as a PNG.
    assert_eq!(x3d_texture_size(&d, root.path(), &db), (320, 240));

    // A plan that edits the object: the world model applies it and answers the executor.
    let r = run_plan(&node, &names, Resource::named("ptu"), 8, 2, EDIT);
    assert_eq!(r.outcome, Outcome::Succeeded, "{}", r.message.as_str());
    let out = apctl_in(&d, &["world", "list", "--json"]);
    let list: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let wall = list
        .as_array()
        .and_then(|a| a.iter().find(|o| o["id"] == 2))
        .expect("object 2");
    assert_eq!(wall["existence"], 0.9, "{wall}");

    // A greeting is published (and spoken where espeak-ng is installed), to the Action's object.
    let speech: Receiver<ipc_types::executor::Utterance> =
        Receiver::open(&node, &names.speech()).expect("speech");
    let r = run_plan(&node, &names, Resource::named("ptu"), 9, 2, GREET);
    assert_eq!(r.outcome, Outcome::Succeeded, "{}", r.message.as_str());
    let mut heard = None;
    speech
        .wait_until(Duration::from_secs(5), |u| {
            heard = Some((u.person, u.phrase.as_str().to_string()));
            true
        })
        .expect("speech");
    assert_eq!(heard, Some((2, "Good morning!".to_string())));
}

const GREET: &str = r#"<Action name="Greet" lambda="0.2" time="1, 0.5">
  <Plan>
    <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
    <SingleTask name="greet" category="any" id="1">
      <Parameter type="String" value="Good morning!" name="phrase"/>
    </SingleTask>
    <SingleTask name="FINALSTATE" category="FlowControl" id="2"/>
    <Connections>
      <Connect From="0" FromPos="3" To="1" ToPos="1"/>
      <Connect From="1" FromPos="3" To="2" ToPos="1"/>
    </Connections>
  </Plan>
</Action>
"#;

/// A PTU Action: reserve = point the camera (pan 0.5 rad), plan = take a picture.
const PEEK: &str = r#"<Action name="Peek" location="0.5, 0, 1" sigma="0.0001, 0.0001, 0.01" lambda="0.2" time="1, 0.5">
  <Plan>
    <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
    <SingleTask name="take_picture" category="ptu" id="1"/>
    <SingleTask name="FINALSTATE" category="FlowControl" id="2"/>
    <Connections>
      <Connect From="0" FromPos="3" To="1" ToPos="1"/>
      <Connect From="1" FromPos="3" To="2" ToPos="1"/>
    </Connections>
  </Plan>
</Action>
"#;

/// A base Action whose plan sends Peek to the PTU pool and waits until it ran (§7.2.2's
/// "Take wall image").
const ASK_PTU: &str = r#"<Action name="Ask the PTU" lambda="0.2" time="1, 0.5">
  <Plan>
    <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
    <SingleTask name="send_remote_action" category="any" id="1">
      <Parameter type="String" value="ptu" name="pool"/>
      <Parameter type="String" value="Peek.xml" name="filename"/>
      <Parameter type="String" value="monitored" name="mode"/>
    </SingleTask>
    <SingleTask name="FINALSTATE" category="FlowControl" id="2"/>
    <Connections>
      <Connect From="0" FromPos="3" To="1" ToPos="1"/>
      <Connect From="1" FromPos="3" To="2" ToPos="1"/>
    </Connections>
  </Plan>
</Action>
"#;

#[test]
fn a_base_plan_sends_a_remote_action_and_waits_until_the_ptu_pool_ran_it() {
    let root = tempfile::tempdir().expect("tmp");
    let world_path = root.path().join("textured.toml");
    std::fs::write(&world_path, WALL).expect("world");
    let lib = root.path().join("lib");
    std::fs::create_dir_all(&lib).expect("lib");
    std::fs::write(lib.join("Peek.xml"), PEEK).expect("write");
    let d = OwnedDomain::unique("remote", root.path()).expect("domain");
    let (node, _services, names) = robot_services(&d);
    let _sim = spawn_sim(&d, &world_path, "rolloottori", 1);
    let _ptu = spawn_ptu_control(&d, "rolloottori");
    let _el = spawn_event_listener(&d, &lib);
    let _exec_ptu = spawn_scaled_executor(&d, "ptu");
    let _exec_base = spawn_scaled_executor(&d, "base");
    let state = root.path().join("state");
    let _pool_ptu = spawn_scaled(
        &d,
        "action-pool",
        &[
            "--resource".as_ref(),
            "ptu".as_ref(),
            "--state-dir".as_ref(),
            state.as_ref(),
            "--library".as_ref(),
            lib.as_ref(),
        ],
    );
    let body = Body::open(&node, &names);
    body.truth_now();

    let r = run_plan(&node, &names, Resource::named("base"), 11, 0, ASK_PTU);
    assert_eq!(r.outcome, Outcome::Succeeded, "{}", r.message.as_str());
    // The PTU pool reserved its Resource for the remote Action: the camera points where it said.
    let t = body.truth_now();
    assert!((t.ptu[0] - 0.5).abs() < 0.02, "pan {:.3}", t.ptu[0]);
}

/// A PTU survey with the pause procedure of `tasks/library/SurveyWithParking.xml`, and a sleep
/// between its turns so that a pause finds it running.
const SURVEY: &str = r#"<Action name="Survey with parking" lambda="0.2" time="6, 1">
  <Plan>
    <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
    <SingleTask name="ptu_point" category="ptu" id="1">
      <Parameter type="Double" value="0.8" name="pan"/>
      <Parameter type="Double" value="0" name="tilt"/>
    </SingleTask>
    <SingleTask name="sleep" category="any" id="2">
      <Parameter type="Double" value="30" name="sleepTime"/>
    </SingleTask>
    <SingleTask name="ptu_point" category="ptu" id="3">
      <Parameter type="Double" value="-0.8" name="pan"/>
      <Parameter type="Double" value="0" name="tilt"/>
    </SingleTask>
    <SingleTask name="FINALSTATE" category="FlowControl" id="4"/>
    <Connections>
      <Connect From="0" FromPos="3" To="1" ToPos="1"/>
      <Connect From="1" FromPos="3" To="2" ToPos="1"/>
      <Connect From="2" FromPos="3" To="3" ToPos="1"/>
      <Connect From="3" FromPos="3" To="4" ToPos="1"/>
    </Connections>
    <workTasks>
      <WorkTask name="pause">
        <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
        <SingleTask name="ptu_point" category="ptu" id="1">
          <Parameter type="Double" value="0" name="pan"/>
          <Parameter type="Double" value="-0.4" name="tilt"/>
        </SingleTask>
        <SingleTask name="FINALSTATE" category="FlowControl" id="2"/>
        <Connections>
          <Connect From="0" FromPos="3" To="1" ToPos="1"/>
          <Connect From="1" FromPos="3" To="2" ToPos="1"/>
        </Connections>
      </WorkTask>
    </workTasks>
  </Plan>
</Action>
"#;

/// §5.7.2 through the processes: the pool pauses a running PTU plan, and the camera goes where
/// the plan's pause procedure parks it (looking down) instead of merely stopping; continued, the
/// plan goes on from its sleep and ends looking right.
#[test]
fn s5_7_2_a_paused_plan_parks_the_camera_as_its_pause_routine_says() {
    let root = tempfile::tempdir().expect("tmp");
    let world_path = root.path().join("textured.toml");
    std::fs::write(&world_path, WALL).expect("world");
    let d = OwnedDomain::unique("pause-routine", root.path()).expect("domain");
    let (node, _services, names) = robot_services(&d);
    let _sim = spawn_sim(&d, &world_path, "rolloottori", 1);
    let _ptu = spawn_ptu_control(&d, "rolloottori");
    let _exec = spawn_scaled_executor(&d, "ptu");
    let body = Body::open(&node, &names);
    body.truth_now();
    // The test plays the PTU's pool; the executor winds a plan down when its pool's node is gone.
    let _pool = iceoryx2::prelude::NodeBuilder::new()
        .name(&"action-pool-ptu".try_into().expect("node name"))
        .config(&d.config)
        .create::<runtime::channel::Ipc>()
        .expect("the pool's node");

    let runs: SliceSender<RunHeader> =
        SliceSender::open(&node, &names.exec_run(Resource::named("ptu")), 8192).expect("runs");
    let controls: runtime::channel::Sender<Control> =
        runtime::channel::Sender::open(&node, &names.exec_control(Resource::named("ptu")))
            .expect("controls");
    let results: Receiver<RunResult> =
        Receiver::open(&node, &names.exec_result(Resource::named("ptu"))).expect("results");
    let header = RunHeader {
        run_id: 21,
        action_file: "Survey.xml".into(),
        ..Default::default()
    };
    let deadline = Instant::now() + Duration::from_secs(20);
    while runs.send(header.clone(), SURVEY.as_bytes()).expect("run") == 0 {
        assert!(Instant::now() < deadline, "the executor listens");
        std::thread::sleep(Duration::from_millis(100));
    }
    // Polls the simulator's truth until the camera is at `pan`, `tilt`.
    let camera_at = |pan: f64, tilt: f64| {
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            let t = body.truth_now();
            if (t.ptu[0] - pan).abs() < 0.02 && (t.ptu[1] - tilt).abs() < 0.02 {
                return;
            }
            assert!(
                Instant::now() < deadline,
                "the camera never reached pan {pan} tilt {tilt}: {:?}",
                t.ptu
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    };
    camera_at(0.8, 0.0);
    let control = |kind| {
        controls
            .send(Control {
                life: 0,
                run_id: 21,
                kind,
            })
            .expect("control");
    };
    control(ControlKind::Pause.into());
    camera_at(0.0, -0.4);
    let mut ended = false;
    results.drain(|r| ended |= r.run_id == 21).expect("results");
    assert!(!ended, "a paused plan does not end");

    control(ControlKind::Continue.into());
    let mut result = None;
    assert!(
        results
            .wait_until(Duration::from_secs(60), |r| {
                result = Some(r.clone());
                r.run_id == 21
            })
            .expect("results"),
        "the run ends"
    );
    let r = result.expect("result");
    assert_eq!(r.outcome, Outcome::Succeeded, "{}", r.message.as_str());
    camera_at(-0.8, 0.0);
}

/// The texture world-model object `id` names on its front, once it has one (0 if it never does).
fn texture_of(d: &OwnedDomain, id: u64) -> u64 {
    let mut texture = 0;
    for _ in 0..40 {
        let out = apctl_in(d, &["world", "list", "--json"]);
        let list: serde_json::Value = serde_json::from_slice(&out.stdout).expect("world list JSON");
        texture = list
            .as_array()
            .and_then(|a| a.iter().find(|o| o["id"] == id))
            .and_then(|o| o["texture_front"].as_u64())
            .unwrap_or(0);
        if texture != 0 {
            break;
        }
        std::thread::sleep(Duration::from_millis(250));
    }
    texture
}

/// The size of the one texture of the X3D snapshot `apctl world x3d` writes of `db` in `root`.
fn x3d_texture_size(d: &OwnedDomain, root: &std::path::Path, db: &std::path::Path) -> (u32, u32) {
    let x3d = root.join("scene.x3d");
    let out = apctl_in(
        d,
        &[
            "world",
            "x3d",
            x3d.to_str().expect("utf-8"),
            "--db",
            db.to_str().expect("utf-8"),
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let textures: Vec<String> = e2e::xml_elements(&x3d)
        .into_iter()
        .filter(|(n, _)| n == "ImageTexture")
        .filter_map(|(_, a)| a.into_iter().find(|(k, _)| k == "url").map(|(_, v)| v))
        .collect();
    assert_eq!(textures.len(), 1, "{textures:?}");
    let png = root.join(textures[0].trim_matches('"'));
    let reader = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(&png).expect("texture PNG"),
    ))
    .read_info()
    .expect("a PNG");
    (reader.info().width, reader.info().height)
}
