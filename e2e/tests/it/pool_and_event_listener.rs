//! The EL loop as processes (thesis §5.3, §7.2.5 step 3): a pool starts an EL in its Action's
//! ELstart, the event-listener watches the world model's snapshots, and when a person comes too
//! close it adds a "Track human" Action to the pool, reserving at that person.

use std::time::Duration;

use e2e::standin::*;
use ipc_types::el::{ElEvent, ElEventKind};
use ipc_types::world::{ROBOT, WmObject, WmSnapshotHeader};
use ipc_types::{Name, ReplyStatus};
use runtime::channel::{Receiver, SliceSender};
use runtime::domain::OwnedDomain;

const WATCH: &str = r#"<Task name="Visit" priority="0.5" permanent="1" replay="0">
  <Action filename="Watch.xml" order="0" wall="0" last="1"/>
</Task>
"#;

const WATCH_ACTION: &str = r#"<Action name="Watch" objectID="1">
  <ELstart>
    <ADD EL_ID="1" filename="TooClose.xml"/>
  </ELstart>
  <Plan>
    <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
    <SingleTask name="sleep" category="any" id="1">
      <Parameter type="Double" value="600" name="sleepTime"/>
    </SingleTask>
    <SingleTask name="FINALSTATE" category="FlowControl" id="2"/>
    <Connections>
      <Connect From="0" FromPos="3" To="1" ToPos="1"/>
      <Connect From="1" FromPos="3" To="2" ToPos="1"/>
    </Connections>
  </Plan>
</Action>
"#;

const TOO_CLOSE: &str = r#"<ELheader name="Human too close" threshold="2.0" exeFilename="human_too_close" frequency="20">
  <RESPONSE command="addAction" filename="Track.xml"/>
</ELheader>
"#;

const TRACK: &str = r#"<Action name="Track human" objectID="event" priority="0.9"/>
"#;

fn object(id: u64, kind: &str, x: f64) -> WmObject {
    let mut o = WmObject {
        id,
        name: Name::new(kind),
        kind: Name::new(kind),
        existence: 0.95,
        ..Default::default()
    };
    o.place[0] = x;
    o
}

#[test]
fn a_person_coming_too_close_makes_the_event_listener_add_a_track_action() {
    let root = tempfile::tempdir().expect("tmp");
    let d = OwnedDomain::unique("els", root.path()).expect("domain");
    let lib = root.path().join("lib");
    std::fs::create_dir_all(&lib).expect("lib");
    for (f, text) in [
        ("Visit.xml", WATCH),
        ("Watch.xml", WATCH_ACTION),
        ("TooClose.xml", TOO_CLOSE),
        ("Track.xml", TRACK),
    ] {
        std::fs::write(lib.join(f), text).expect("write");
    }
    let (node, _services, names) = robot_services(&d);
    let robot = Robot::open(&node, &names);
    let el_events: Receiver<ElEvent> = Receiver::open(&node, &names.el_event()).expect("el events");
    let world: SliceSender<WmSnapshotHeader, WmObject> =
        SliceSender::open(&node, &names.wm_snapshot(), 16).expect("world");
    let _listener = spawn_event_listener(&d, &lib);
    let _pool = spawn_pool(&d, &root.path().join("state"), &lib);

    let reply = robot.add_task(1);
    assert_eq!(reply.status, ReplyStatus::Ok, "{}", reply.message);
    let task = reply.task_ids[0];
    // ELstart of Watch started the EL, owned by the Task and the Action.
    let mut started = None;
    assert!(
        el_events
            .wait_until(WAIT, |e| {
                if e.event == ElEventKind::Started {
                    started = Some(*e);
                }
                started.is_some()
            })
            .expect("events"),
        "the EL starts"
    );
    let started = started.expect("started");
    assert_eq!(
        (started.task_id, started.el_id, started.kind_name.as_str()),
        (task, 1, "human_too_close")
    );

    // A person walks up: 5 m, 3 m, then 1.5 m from the robot.
    let fired = walk_up(&world, &el_events, [5.0, 3.0, 1.5, 1.4, 1.3]);
    let fired = fired.expect("the EL fired");
    assert_eq!(fired.object, 42, "for the person who came close");

    // The response added Track human to the pool, in the EL's Task, reserving at the person.
    let mut asked = Vec::new();
    robot
        .cost_requests
        .wait_until(WAIT, |_, targets| {
            asked = targets.to_vec();
            targets.iter().any(|t| t.object == 42)
        })
        .expect("cost requests");
    assert!(asked.iter().any(|t| t.object == 42), "{asked:?}");
    robot.status_where(|s| s.tasks == 1 && s.actions == 2);

    // apctl el list shows the EL with the Task and Action that own it.
    let root_dir = d.root.to_str().expect("utf-8 path").to_string();
    let out = e2e::run(
        "apctl",
        &[
            "--robot",
            "test",
            "--domain",
            &d.prefix,
            "--domain-root",
            &root_dir,
            "el",
            "list",
            "--json",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let l: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let el = &l["els"][0];
    assert_eq!(el["kind"], "human_too_close");
    assert_eq!(el["task"], task);
    assert_eq!(el["action"], started.action_id);
    assert_eq!(el["fired"], 1);
}

/// Person 42 at each of `steps` metres ahead of the robot in turn, as world-model snapshots;
/// the first EL firing seen.
fn walk_up(
    world: &SliceSender<WmSnapshotHeader, WmObject>,
    el_events: &Receiver<ElEvent>,
    steps: impl IntoIterator<Item = f64>,
) -> Option<ElEvent> {
    let mut fired = None;
    for x in steps {
        let objects = [object(ROBOT, "robot", 0.0), object(42, "human", x)];
        world
            .send(
                WmSnapshotHeader {
                    count: 2,
                    ..Default::default()
                },
                &objects,
            )
            .expect("snapshot");
        el_events
            .wait_until(Duration::from_millis(300), |e| {
                if e.event == ElEventKind::Fired {
                    fired = Some(*e);
                }
                fired.is_some()
            })
            .expect("events");
    }
    fired
}

/// A base pool and the event-listener on a library of `files`, with a sender of world-model
/// snapshots and a reader of EL events; `ptu` adds a PTU pool, `executor` the base's executor.
/// Fields drop in order: the processes first, the domain last.
struct Rig {
    _procs: Vec<Pool>,
    robot: Robot,
    el_events: Receiver<ElEvent>,
    world: SliceSender<WmSnapshotHeader, WmObject>,
    _node: iceoryx2::prelude::Node<runtime::channel::Ipc>,
    _services: runtime::channel::Created,
    d: OwnedDomain,
    _root: tempfile::TempDir,
}

impl Rig {
    fn start(tag: &str, files: &[(&str, &str)], ptu: bool, executor: bool) -> Self {
        let root = tempfile::tempdir().expect("tmp");
        let d = OwnedDomain::unique(tag, root.path()).expect("domain");
        let lib = root.path().join("lib");
        std::fs::create_dir_all(&lib).expect("lib");
        for (f, text) in files {
            std::fs::write(lib.join(f), text).expect("write");
        }
        let (node, services, names) = robot_services(&d);
        let robot = Robot::open(&node, &names);
        let el_events = Receiver::open(&node, &names.el_event()).expect("el events");
        let world = SliceSender::open(&node, &names.wm_snapshot(), 16).expect("world");
        let state = root.path().join("state");
        let mut procs = vec![spawn_event_listener(&d, &lib)];
        if executor {
            procs.push(spawn_executor(&d));
        }
        procs.push(spawn_pool(&d, &state, &lib));
        if ptu {
            procs.push(spawn_service(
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
            ));
        }
        Self {
            _procs: procs,
            robot,
            el_events,
            world,
            _node: node,
            _services: services,
            d,
            _root: root,
        }
    }

    /// Adds the Visit Task and waits for its Watch Action's EL to start; the Task's id.
    fn watching(&self) -> u64 {
        let reply = self.robot.add_task(1);
        assert_eq!(reply.status, ReplyStatus::Ok, "{}", reply.message);
        assert!(
            self.el_events
                .wait_until(WAIT, |e| e.event == ElEventKind::Started)
                .expect("events"),
            "the EL starts"
        );
        reply.task_ids[0]
    }

    /// A person walks up to the robot; the first EL event `wanted` accepts.
    fn person_walks_up(&self, wanted: impl Fn(&ElEvent) -> bool) -> Option<ElEvent> {
        let mut seen = None;
        for x in [5.0, 1.5, 1.4, 1.3] {
            let objects = [object(ROBOT, "robot", 0.0), object(42, "human", x)];
            self.world
                .send(
                    WmSnapshotHeader {
                        count: 2,
                        ..Default::default()
                    },
                    &objects,
                )
                .expect("snapshot");
            self.el_events
                .wait_until(Duration::from_millis(300), |e| {
                    if seen.is_none() && wanted(e) {
                        seen = Some(*e);
                    }
                    seen.is_some()
                })
                .expect("events");
        }
        seen
    }

    fn apctl(&self, args: &[&str]) -> std::process::Output {
        apctl_in(&self.d, args)
    }

    /// `apctl … --json` of `args` again until `done` accepts it.
    fn json_until(
        &self,
        args: &[&str],
        done: impl Fn(&serde_json::Value) -> bool,
    ) -> serde_json::Value {
        let mut last = serde_json::Value::Null;
        for _ in 0..40 {
            let out = self.apctl(args);
            if out.status.success() {
                last = serde_json::from_slice(&out.stdout).expect("JSON");
                if done(&last) {
                    return last;
                }
            }
            std::thread::sleep(Duration::from_millis(250));
        }
        panic!("`apctl {}` never as wanted: {last}", args.join(" "));
    }
}

const WATCH_FOR_PTU: &str = r#"<ELheader name="Human too close" threshold="2.0" exeFilename="human_too_close" frequency="20">
  <RESPONSE command="addAction" filename="Look.xml" pool="ptu"/>
</ELheader>
"#;

const LOOK: &str = r#"<Action name="Look at human" objectID="event" priority="0.9"/>
"#;

/// §5.7.2 across pools: the base pool's Task is paused, its EL keeps watching (the world does not
/// pause) and adds an Action to the PTU pool — which waits paused with the Task it came from,
/// shown as following it, until that Task is resumed.
#[test]
fn an_action_an_el_of_a_paused_task_adds_to_another_pool_waits_until_the_task_resumes() {
    let rig = Rig::start(
        "elpause",
        &[
            ("Visit.xml", WATCH),
            ("Watch.xml", WATCH_ACTION),
            ("TooClose.xml", WATCH_FOR_PTU),
            ("Look.xml", LOOK),
        ],
        true,
        false,
    );
    let task = rig.watching();
    let t = task.to_string();
    let out = rig.apctl(&["task", "pause", &t, "--pool", "base"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        rig.person_walks_up(|e| e.event == ElEventKind::Fired)
            .is_some(),
        "the EL of a paused Task keeps watching"
    );
    let ptu_tasks = ["task", "list", "--pool", "ptu", "--json"];
    let listed = rig.json_until(&ptu_tasks, |l| l["tasks"][0]["state"] == "paused");
    assert_eq!(
        listed["tasks"][0]["follows"],
        format!("base/{task}"),
        "{listed}"
    );
    assert_eq!(listed["actions"][0]["name"], "Look at human", "{listed}");
    let out = rig.apctl(&["task", "resume", &t, "--pool", "base"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    rig.json_until(&ptu_tasks, |l| l["tasks"][0]["state"] == "active");
}

const TOO_CLOSE_IS_AN_ERROR: &str = r#"<ELheader name="Human too close" threshold="2.0" exeFilename="human_too_close" frequency="20">
  <RESPONSE command="error" severity="recoverable" comment="someone stands too close to work"/>
</ELheader>
"#;

/// §5.7.4 through the processes: an EL that notices an error outside the control process
/// raises it for its Action; the pool pauses the Action with the EL's error string, which a
/// person reads in `apctl pool status`, and the EL's event says so. (The executor runs Watch's
/// aPlan and confirms its abort.)
#[test]
fn an_el_raises_a_recoverable_error_and_the_pool_pauses_its_action_with_the_reason() {
    let rig = Rig::start(
        "elerror",
        &[
            ("Visit.xml", WATCH),
            ("Watch.xml", WATCH_ACTION),
            ("TooClose.xml", TOO_CLOSE_IS_AN_ERROR),
        ],
        false,
        true,
    );
    rig.watching();
    let error = rig
        .person_walks_up(|e| e.event == ElEventKind::Error)
        .expect("the EL announced its error");
    assert!(
        error.message.as_str().contains("someone stands too close"),
        "{error:?}"
    );
    let listed = rig.json_until(&["pool", "status", "--pool", "base", "--json"], |l| {
        l["actions"][0]["paused"].is_string()
    });
    assert_eq!(
        listed["actions"][0]["paused"], "someone stands too close to work",
        "{listed}"
    );
}

/// The monitor's command line (the thesis's GUIs, Figs. 6.10–6.12): a person adds a Task from
/// the library, adds an EL to it and removes it, and removes the Task — each seen in the
/// event-listener's and the pool's listings.
#[test]
fn the_monitors_command_line_adds_and_removes_tasks_and_els() {
    let rig = Rig::start(
        "moncmd",
        &[
            ("Visit.xml", WATCH),
            ("Watch.xml", WATCH_ACTION),
            ("TooClose.xml", TOO_CLOSE),
            ("Track.xml", TRACK),
        ],
        false,
        false,
    );
    let monitor = |command: &str| -> String {
        let mut last = String::new();
        for _ in 0..40 {
            let out = rig.apctl(&["monitor", "--once", "--command", command]);
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            last = String::from_utf8_lossy(&out.stdout).into_owned();
            if last.lines().next().is_some_and(|l| l.contains(": done")) {
                return last;
            }
            std::thread::sleep(Duration::from_millis(250));
        }
        panic!("`{command}` never done: {last}");
    };
    let frame = monitor("task add Visit.xml base");
    let task: u64 = frame
        .lines()
        .next()
        .and_then(|l| l.rsplit('(').next())
        .and_then(|s| s.trim_end_matches(')').split(',').next())
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or_else(|| panic!("a Task id: {frame}"));
    let els = |n: usize| {
        rig.json_until(&["el", "list", "--json"], |l| {
            l["els"].as_array().is_some_and(|a| a.len() == n)
        })
    };
    // Watch's ELstart starts EL 1; the person's EL is 2, independent of any Action.
    els(1);
    monitor(&format!("el add TooClose.xml {task} base"));
    let listed = els(2);
    let mine = listed["els"]
        .as_array()
        .and_then(|a| a.iter().find(|e| e["el_id"] == 2))
        .unwrap_or_else(|| panic!("the added EL: {listed}"));
    assert_eq!(
        (mine["task"].as_u64(), mine["action"].as_u64()),
        (Some(task), Some(0))
    );
    monitor(&format!("el rm {task} 2 base"));
    els(1);
    monitor(&format!("task rm {task} base"));
    els(0);
}
