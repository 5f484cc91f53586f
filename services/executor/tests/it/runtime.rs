//! The executor's state machine: runs, pauses, continues and aborts an aPlan, leaving the Resource
//! safe (thesis §6.2.2, §5.1.1, §5.7.2).

use executor::runtime::*;
use tasks::Registry;
use tasks::model::*;

fn registry() -> Registry {
    let mut r = Registry::new();
    executor::register_utasks(&mut r);
    r
}

fn node(id: u32, name: &str, params: &[(&str, ParamType, &str)]) -> UTaskNode {
    UTaskNode {
        id,
        name: name.into(),
        category: Some(
            if matches!(name, "STARTSTATE" | "FINALSTATE") {
                "FlowControl"
            } else {
                "any"
            }
            .into(),
        ),
        priority: None,
        description: None,
        parameters: params
            .iter()
            .map(|(n, ty, v)| Parameter {
                name: n.to_string(),
                ty: *ty,
                value: v.to_string(),
                description: None,
            })
            .collect(),
        return_values: vec![],
        block: None,
    }
}

fn action(middle: UTaskNode, cancel: Option<UTaskNode>) -> Action {
    let chain = |nodes: Vec<UTaskNode>| Graph {
        connections: nodes
            .windows(2)
            .map(|w| Connection {
                from: w[0].id,
                from_pos: 3,
                to: w[1].id,
                to_pos: 1,
            })
            .collect(),
        nodes,
    };
    Action {
        name: "a".into(),
        object: None,
        id: None,
        task_id: None,
        priority: None,
        location: None,
        sigma: None,
        place: None,
        lambda: None,
        time: None,
        description: None,
        version: None,
        placeholder: false,
        parameters: vec![],
        el_start: vec![],
        el_final: vec![],
        remote: None,
        plan: Some(APlan {
            parameters: vec![],
            return_values: vec![],
            block: None,
            graph: chain(vec![
                node(0, "STARTSTATE", &[]),
                middle,
                node(9, "FINALSTATE", &[]),
            ]),
            work_tasks: cancel
                .into_iter()
                .map(|c| WorkTask {
                    name: "cancel".into(),
                    description: None,
                    graph: chain(vec![
                        node(0, "STARTSTATE", &[]),
                        c,
                        node(9, "FINALSTATE", &[]),
                    ]),
                })
                .collect(),
        }),
    }
}

thread_local! {
    /// Runs started in this test (each test has a thread of its own): a pool never asks for
    /// the same run twice, so each run gets the next id, the first 1.
    static RUNS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

fn run(e: &mut Executor, a: Action, now: f64) -> Vec<Output> {
    let id = RUNS.with(|r| {
        r.set(r.get() + 1);
        r.get()
    });
    e.step(
        Event::Run {
            run: id,
            action: Box::new(a),
            params: vec![],
            object: Some(42),
            task: 7,
        },
        now,
    )
}

fn result(out: &[Output]) -> Option<&RunEnd> {
    out.iter().find_map(|o| match o {
        Output::Result { end, .. } => Some(end),
        _ => None,
    })
}

#[test]
fn a_sleep_ends_when_its_time_has_passed() {
    let mut e = Executor::new(registry());
    let out = run(
        &mut e,
        action(
            node(1, "sleep", &[("sleepTime", ParamType::Double, "2")]),
            None,
        ),
        0.0,
    );
    assert!(out.contains(&Output::WakeAt(2.0)));
    assert!(result(&e.step(Event::Tick, 1.0)).is_none());
    let out = e.step(Event::Tick, 2.0);
    assert!(
        matches!(result(&out), Some(RunEnd::Succeeded(_))),
        "{out:?}"
    );
}

#[test]
fn a_paused_sleep_keeps_what_was_left_of_it() {
    let mut e = Executor::new(registry());
    run(
        &mut e,
        action(
            node(1, "sleep", &[("sleepTime", ParamType::Double, "2")]),
            None,
        ),
        0.0,
    );
    e.step(Event::Pause { run: 1 }, 1.5);
    assert!(result(&e.step(Event::Tick, 10.0)).is_none(), "paused");
    let out = e.step(Event::Continue { run: 1 }, 10.0);
    assert!(out.contains(&Output::WakeAt(10.5)), "{out:?}");
    // The shell learns the new end from the state too: the first WakeAt (2.0) has passed.
    assert_eq!(e.poll_timeout(), Some(10.5));
    assert!(matches!(
        result(&e.step(Event::Tick, 10.5)),
        Some(RunEnd::Succeeded(_))
    ));
}

#[test]
fn aborting_a_motion_stops_the_resource_and_runs_the_cancel_routine() {
    let mut e = Executor::new(registry());
    let goto = node(
        1,
        "goto_pose",
        &[("x", ParamType::Double, "1"), ("y", ParamType::Double, "2")],
    );
    let out = run(
        &mut e,
        action(
            goto,
            Some(node(1, "greet", &[("phrase", ParamType::String, "sorry")])),
        ),
        0.0,
    );
    assert!(out.iter().any(
        |o| matches!(o, Output::Base(BaseRequest::Goto { x, y, .. }) if *x == 1.0 && *y == 2.0)
    ));
    let out = e.step(Event::Abort { run: 1 }, 1.0);
    assert!(
        out.iter()
            .any(|o| matches!(o, Output::Base(BaseRequest::Stop { .. }))),
        "the base is stopped"
    );
    assert!(
        out.contains(&Output::Say {
            phrase: "sorry".into(),
            person: 42
        }),
        "the cancel routine ran"
    );
    assert_eq!(result(&out), Some(&RunEnd::Aborted));
    assert_eq!(e.running(), None);
}

#[test]
fn aborting_a_ptu_motion_stops_the_ptu() {
    let mut e = Executor::new(registry());
    run(&mut e, action(node(1, "ptu_track", &[]), None), 0.0);
    let out = e.step(Event::Abort { run: 1 }, 1.0);
    assert!(
        out.iter()
            .any(|o| matches!(o, Output::Ptu(PtuRequest::Stop { .. })))
    );
    assert_eq!(result(&out), Some(&RunEnd::Aborted));
}

#[test]
fn aborting_a_sleep_ends_the_plan_aborted() {
    let mut e = Executor::new(registry());
    run(
        &mut e,
        action(
            node(1, "sleep", &[("sleepTime", ParamType::Double, "5")]),
            None,
        ),
        0.0,
    );
    assert_eq!(
        result(&e.step(Event::Abort { run: 1 }, 1.0)),
        Some(&RunEnd::Aborted)
    );
}

#[test]
fn a_failed_motion_reaches_the_pool_with_its_string_and_severity() {
    let mut e = Executor::new(registry());
    let out = run(
        &mut e,
        action(
            node(
                1,
                "goto_pose",
                &[("x", ParamType::Double, "1"), ("y", ParamType::Double, "2")],
            ),
            None,
        ),
        0.0,
    );
    let id = out
        .iter()
        .find_map(|o| match o {
            Output::Base(BaseRequest::Goto { id, .. }) => Some(*id),
            _ => None,
        })
        .expect("a goal");
    let out = e.step(
        Event::Command {
            id,
            status: CommandStatus::Failed("no path to (1, 2)".into()),
        },
        3.0,
    );
    assert_eq!(
        result(&out),
        Some(&RunEnd::Failed {
            message: "no path to (1, 2)".into(),
            severity: executor::interp::Severity::Unrecoverable
        })
    );
}

#[test]
fn a_missing_parameter_is_a_recoverable_error() {
    let mut e = Executor::new(registry());
    let out = run(
        &mut e,
        action(
            node(1, "ptu_point", &[("pan", ParamType::Double, "0.5")]),
            None,
        ),
        0.0,
    );
    assert!(
        matches!(result(&out), Some(RunEnd::Failed { message, severity: executor::interp::Severity::Recoverable }) if message.contains("tilt")),
        "{out:?}"
    );
}

#[test]
fn point_at_object_uses_the_actions_object_when_none_is_given() {
    let mut e = Executor::new(registry());
    let out = run(&mut e, action(node(1, "ptu_point_object", &[]), None), 0.0);
    assert!(
        out.iter()
            .any(|o| matches!(o, Output::Ptu(PtuRequest::PointObject { object: 42, .. }))),
        "{out:?}"
    );
}

/// Runs a plan of the one uTask `kind` at time 0.
fn one(e: &mut Executor, kind: &str, params: &[(&str, ParamType, &str)]) -> Vec<Output> {
    run(e, action(node(1, kind, params), None), 0.0)
}

/// Reports base or PTU command `id` reached at `now`.
fn reached(e: &mut Executor, id: u64, now: f64) -> Vec<Output> {
    e.step(
        Event::Command {
            id,
            status: CommandStatus::Reached,
        },
        now,
    )
}

fn places() -> Vec<(String, [f64; 3])> {
    vec![
        ("desk".into(), [1.0, 2.0, 0.5]),
        ("door".into(), [5.0, 1.0, 0.0]),
        ("window".into(), [3.0, 4.0, -1.0]),
    ]
}

fn base_goal(out: &[Output]) -> Option<(u64, f64, f64, Option<f64>)> {
    out.iter().find_map(|o| match o {
        Output::Base(BaseRequest::Goto {
            id, x, y, theta, ..
        }) => Some((*id, *x, *y, *theta)),
        _ => None,
    })
}

#[test]
fn random_goto_drives_to_one_of_the_named_places_and_returns_its_name() {
    let mut e = Executor::new(registry()).with_places(places(), 3);
    let a = action(
        node(
            1,
            "random_goto",
            &[("places", ParamType::String, "door, window")],
        ),
        None,
    );
    let out = run(&mut e, a, 0.0);
    let (id, x, y, theta) = base_goal(&out).expect("a goal");
    let chosen = places()
        .into_iter()
        .find(|(_, p)| p[0] == x && p[1] == y)
        .expect("a named place");
    assert_ne!(chosen.0, "desk", "only the places asked for");
    assert_eq!(theta, Some(chosen.1[2]));
    let out = reached(&mut e, id, 5.0);
    assert!(
        matches!(result(&out), Some(RunEnd::Succeeded(_))),
        "{out:?}"
    );
    // Different seeds choose differently over a few runs; the same seed the same.
    let picks = |seed| {
        let mut e = Executor::new(registry()).with_places(places(), seed);
        (0..8)
            .map(|_| {
                let out = one(&mut e, "random_goto", &[]);
                let (id, x, _, _) = base_goal(&out).expect("goal");
                reached(&mut e, id, 1.0);
                x
            })
            .collect::<Vec<f64>>()
    };
    assert_eq!(picks(5), picks(5));
    assert_ne!(picks(5), picks(6));
}

#[test]
fn random_goto_without_places_is_a_recoverable_error_naming_the_fix() {
    let mut e = Executor::new(registry());
    let out = one(&mut e, "random_goto", &[]);
    let Some(RunEnd::Failed { message, severity }) = result(&out) else {
        panic!("{out:?}")
    };
    assert_eq!(*severity, executor::interp::Severity::Recoverable);
    assert!(message.contains("--world"), "{message}");
}

#[test]
fn take_picture_waits_for_the_ptu_and_stores_the_texture_of_the_actions_object() {
    let mut e = Executor::new(registry());
    let out = one(
        &mut e,
        "take_picture",
        &[("texture_of", ParamType::Integer, "0")],
    );
    let id = out
        .iter()
        .find_map(|o| match o {
            Output::Ptu(PtuRequest::Picture { id }) => Some(*id),
            _ => None,
        })
        .expect("a picture asked");
    assert!(result(&out).is_none(), "waits for the picture");
    let out = reached(&mut e, id, 1.0);
    let store = out
        .iter()
        .find_map(|o| match o {
            Output::StoreTexture {
                id: store,
                picture,
                object: 42,
                face: ipc_types::world::FACE_FRONT,
                index: 0,
            } if *picture == id => Some(*store),
            _ => None,
        })
        .expect("the picture stored as the object's texture");
    assert!(result(&out).is_none(), "done once it is stored: {out:?}");
    let out = e.step(
        Event::WorldReply {
            id: store,
            result: Ok(()),
        },
        1.1,
    );
    assert!(
        matches!(result(&out), Some(RunEnd::Succeeded(_))),
        "{out:?}"
    );
}

#[test]
fn a_store_the_world_model_does_not_answer_is_sent_again_and_then_given_up() {
    let mut e = Executor::new(registry());
    let out = one(
        &mut e,
        "take_picture",
        &[("texture_of", ParamType::Integer, "0")],
    );
    let id = out
        .iter()
        .find_map(|o| match o {
            Output::Ptu(PtuRequest::Picture { id }) => Some(*id),
            _ => None,
        })
        .expect("a picture asked");
    let out = reached(&mut e, id, 1.0);
    let stores = |out: &[Output]| {
        out.iter()
            .filter(|o| matches!(o, Output::StoreTexture { .. }))
            .count()
    };
    assert_eq!(stores(&out), 1);
    assert_eq!(e.poll_timeout(), Some(3.0), "its first deadline");
    let out = e.step(Event::Tick, 3.0);
    assert_eq!(stores(&out), 1, "sent again: {out:?}");
    // A world model that never answers: the uTask's recoverable error after a minute.
    let mut t = 3.0;
    let mut last = Vec::new();
    while t < 62.0 {
        t = e.poll_timeout().expect("a deadline");
        last = e.step(Event::Tick, t);
    }
    assert!(
        matches!(result(&last), Some(RunEnd::Failed { severity: executor::interp::Severity::Recoverable, message }) if message.contains("did not answer")),
        "{last:?}"
    );
    // Its answer coming after that changes nothing.
    assert!(
        e.step(
            Event::WorldReply {
                id: 999,
                result: Ok(())
            },
            t + 1.0
        )
        .is_empty()
    );
}

#[test]
fn aborting_a_picture_stops_the_ptu_and_stores_nothing() {
    let mut e = Executor::new(registry());
    run(
        &mut e,
        action(
            node(
                1,
                "take_picture",
                &[("texture_of", ParamType::Integer, "7")],
            ),
            Some(node(
                10,
                "ptu_point",
                &[
                    ("pan", ParamType::Double, "0"),
                    ("tilt", ParamType::Double, "0"),
                ],
            )),
        ),
        0.0,
    );
    let out = e.step(Event::Abort { run: 1 }, 0.5);
    assert!(
        out.iter()
            .any(|o| matches!(o, Output::Ptu(PtuRequest::Stop { .. }))),
        "{out:?}"
    );
    assert!(!out.iter().any(|o| matches!(o, Output::StoreTexture { .. })));
}

#[test]
fn point_at_a_world_point_and_at_random_send_ptu_commands() {
    let mut e = Executor::new(registry());
    let out = one(
        &mut e,
        "ptu_point_at",
        &[
            ("x", ParamType::Double, "3"),
            ("y", ParamType::Double, "-1"),
        ],
    );
    assert!(out.iter().any(|o| matches!(
        o,
        Output::Ptu(PtuRequest::PointAt { x, y, .. }) if *x == 3.0 && *y == -1.0
    )));
    let mut e = Executor::new(registry());
    let out = one(
        &mut e,
        "ptu_point_random",
        &[("max_pan", ParamType::Double, "0.5")],
    );
    assert!(out.iter().any(|o| matches!(
        o,
        Output::Ptu(PtuRequest::Point { pan, .. }) if pan.abs() <= 0.5
    )));
}

fn world() -> Vec<ipc_types::world::WmObject> {
    let o = |id: u64, kind: &str, x: f64| ipc_types::world::WmObject {
        id,
        name: ipc_types::Name::new(&format!("o{id}")),
        kind: ipc_types::Name::new(kind),
        place: [x, 0.0, 0.0, 0.0, 0.0, 0.0],
        existence: 0.5,
        ..Default::default()
    };
    vec![o(1, "robot", 0.0), o(42, "human", 2.0), o(43, "human", 1.0)]
}

#[test]
fn world_model_reads_and_queries_end_at_once_with_their_values() {
    let mut e = Executor::new(registry());
    e.set_world(&world());
    let out = one(
        &mut e,
        "wm_query",
        &[
            ("kind", ParamType::String, "human"),
            ("x", ParamType::Double, "0"),
            ("y", ParamType::Double, "0"),
        ],
    );
    assert!(
        matches!(result(&out), Some(RunEnd::Succeeded(_))),
        "{out:?}"
    );
    let out = one(
        &mut e,
        "wm_read",
        &[("attribute", ParamType::String, "placeX")],
    );
    assert!(
        matches!(result(&out), Some(RunEnd::Succeeded(_))),
        "{out:?}"
    );
    let out = one(
        &mut e,
        "wm_read",
        &[
            ("object", ParamType::Integer, "7"),
            ("attribute", ParamType::String, "placeX"),
        ],
    );
    let Some(RunEnd::Failed { message, .. }) = result(&out) else {
        panic!("{out:?}")
    };
    assert!(
        message.contains("object 7 is not in the world model"),
        "{message}"
    );
}

#[test]
fn a_world_model_write_waits_for_the_answer_even_across_a_pause() {
    let mut e = Executor::new(registry());
    e.set_world(&world());
    let out = one(
        &mut e,
        "wm_write",
        &[
            ("attribute", ParamType::String, "existence"),
            ("value", ParamType::String, "0.9"),
        ],
    );
    let (id, object, fields) = out
        .iter()
        .find_map(|o| match o {
            Output::WorldEdit { id, object, fields } => Some((*id, object.clone(), *fields)),
            _ => None,
        })
        .expect("an edit");
    assert_eq!((object.id, object.existence), (42, 0.9));
    assert_eq!(fields, ipc_types::world::fields::EXISTENCE);
    e.step(Event::Pause { run: 1 }, 0.1);
    let out = e.step(Event::WorldReply { id, result: Ok(()) }, 0.2);
    assert!(result(&out).is_none(), "paused: the plan does not go on");
    let out = e.step(Event::Continue { run: 1 }, 0.3);
    assert!(
        matches!(result(&out), Some(RunEnd::Succeeded(_))),
        "{out:?}"
    );
    // A refused edit is a recoverable error with the world model's reason.
    run(
        &mut e,
        action(
            node(
                1,
                "wm_write",
                &[
                    ("attribute", ParamType::String, "existence"),
                    ("value", ParamType::String, "0.2"),
                ],
            ),
            None,
        ),
        1.0,
    );
    let out = e.step(
        Event::WorldReply {
            id: id + 1,
            result: Err("no such object".into()),
        },
        1.1,
    );
    let Some(RunEnd::Failed { message, severity }) = result(&out) else {
        panic!("{out:?}")
    };
    assert_eq!(
        (message.as_str(), *severity),
        ("no such object", executor::interp::Severity::Recoverable)
    );
}

/// `a` with plan return variable `var`, bound to the middle uTask's return value `ret`.
fn returning(mut a: Action, ret: &str, var: &str) -> Action {
    let plan = a.plan.as_mut().expect("plan");
    plan.return_values.push(Parameter {
        name: var.into(),
        ty: ParamType::String,
        value: String::new(),
        description: None,
    });
    for n in &mut plan.graph.nodes {
        if n.id == 1 {
            n.return_values.push(Parameter {
                name: ret.into(),
                ty: ParamType::String,
                value: var.into(),
                description: None,
            });
        }
    }
    a
}

#[test]
fn a_query_returns_the_nearest_match_and_random_goto_the_place_through_the_plan() {
    let mut e = Executor::new(registry()).with_places(places(), 1);
    e.set_world(&world());
    let q = node(
        1,
        "wm_query",
        &[
            ("kind", ParamType::String, "human"),
            ("x", ParamType::Double, "0"),
            ("y", ParamType::Double, "0"),
        ],
    );
    let out = run(&mut e, returning(action(q, None), "object", "found"), 0.0);
    let Some(RunEnd::Succeeded(returns)) = result(&out) else {
        panic!("{out:?}")
    };
    assert_eq!(
        returns.get("found").map(String::as_str),
        Some("43"),
        "the nearer human"
    );

    let a = returning(action(node(1, "random_goto", &[]), None), "place", "where");
    let out = run(&mut e, a, 0.0);
    let (id, x, y, _) = base_goal(&out).expect("goal");
    let out = reached(&mut e, id, 3.0);
    let Some(RunEnd::Succeeded(returns)) = result(&out) else {
        panic!("{out:?}")
    };
    let name = &places()
        .into_iter()
        .find(|(_, p)| p[0] == x && p[1] == y)
        .expect("place")
        .0;
    assert_eq!(returns.get("where"), Some(name));
}

fn remote_sent(out: &[Output]) -> u64 {
    out.iter()
        .find_map(|o| match o {
            Output::AddRemote {
                id,
                pool,
                file,
                object,
                ..
            } => {
                assert_eq!(
                    (pool.as_str(), file.as_str(), *object),
                    ("ptu", "WallPicture.xml", 42)
                );
                Some(*id)
            }
            _ => None,
        })
        .expect("a remote Action sent")
}

fn send_remote(mode: &str) -> UTaskNode {
    node(
        1,
        "send_remote_action",
        &[
            ("pool", ParamType::String, "ptu"),
            ("filename", ParamType::String, "WallPicture.xml"),
            ("mode", ParamType::String, mode),
        ],
    )
}

#[test]
fn an_unmonitored_remote_action_ends_the_utask_once_the_pool_took_it() {
    let mut e = Executor::new(registry()).with_pool("base");
    let out = run(&mut e, action(send_remote("unmonitored"), None), 0.0);
    let id = remote_sent(&out);
    assert!(result(&out).is_none());
    let out = e.step(
        Event::PoolReply {
            id,
            task: 0,
            result: Ok(9),
        },
        0.1,
    );
    assert!(
        matches!(result(&out), Some(RunEnd::Succeeded(_))),
        "{out:?}"
    );
}

#[test]
fn a_monitored_remote_action_waits_until_it_ran_in_the_other_pool() {
    let mut e = Executor::new(registry()).with_pool("base");
    let id = remote_sent(&run(&mut e, action(send_remote("monitored"), None), 0.0));
    let pool = || "ptu".to_string();
    assert!(
        result(&e.step(
            Event::PoolReply {
                id,
                task: 0,
                result: Ok(9)
            },
            0.1
        ))
        .is_none()
    );
    assert!(
        result(&e.step(
            Event::PoolActions {
                pool: pool(),
                actions: vec![3, 9],
                ended: vec![],
            },
            0.2
        ))
        .is_none()
    );
    assert!(
        result(&e.step(
            Event::PoolRunning {
                pool: pool(),
                action: 9
            },
            0.3
        ))
        .is_none()
    );
    // Another pool's notices are not about it.
    assert!(
        result(&e.step(
            Event::PoolActions {
                pool: "base".into(),
                actions: vec![],
                ended: vec![],
            },
            0.4
        ))
        .is_none()
    );
    let out = e.step(
        Event::PoolActions {
            pool: pool(),
            actions: vec![3],
            ended: vec![],
        },
        0.5,
    );
    assert!(
        matches!(result(&out), Some(RunEnd::Succeeded(_))),
        "{out:?}"
    );
}

#[test]
fn a_remote_action_ends_as_the_pools_listing_says_its_task_ended() {
    // A short Action's statuses can outrun the status queue: the pool's listing says whether its
    // Task completed. A listing that knows nothing of the Task is older than the Action.
    let listing = |ended: Vec<(u64, bool)>| Event::PoolActions {
        pool: "ptu".into(),
        actions: vec![3],
        ended,
    };
    let sent = || {
        let mut e = Executor::new(registry()).with_pool("base");
        let id = remote_sent(&run(&mut e, action(send_remote("monitored"), None), 0.0));
        let reply = Event::PoolReply {
            id,
            task: 4,
            result: Ok(9),
        };
        assert!(result(&e.step(reply, 0.1)).is_none());
        e
    };
    let mut e = sent();
    assert!(result(&e.step(listing(vec![(2, true)]), 0.2)).is_none());
    let out = e.step(listing(vec![(2, true), (4, true)]), 0.3);
    assert!(
        matches!(result(&out), Some(RunEnd::Succeeded(_))),
        "{out:?}"
    );
    let mut e = sent();
    let out = e.step(listing(vec![(4, false)]), 0.2);
    assert!(
        matches!(result(&out), Some(RunEnd::Failed { message, .. }) if message.contains("without running")),
        "{out:?}"
    );
}

#[test]
fn an_executor_waits_on_a_pool_only_while_a_remote_action_or_its_removal_is_unanswered() {
    // The shell listens to a pool's replies, status and listing only while this says so.
    let mut e = Executor::new(registry()).with_pool("base");
    assert!(!e.waits_on_pool("ptu") && !e.waits_on_pool("base"));
    let id = remote_sent(&run(&mut e, action(send_remote("monitored"), None), 0.0));
    assert!(e.waits_on_pool("ptu"), "the command is unanswered");
    assert!(!e.waits_on_pool("base"), "nothing waits on the own pool");
    e.step(
        Event::PoolReply {
            id,
            task: 4,
            result: Ok(9),
        },
        0.1,
    );
    assert!(
        e.waits_on_pool("ptu"),
        "the uTask waits until its Task ended"
    );
    // Aborted while it waits: the removal it sends is unanswered, so the pool is still listened to.
    let out = e.step(Event::Abort { run: 1 }, 0.2);
    let remove = out
        .iter()
        .find_map(|o| match o {
            Output::RemoveRemote { id, .. } => Some(*id),
            _ => None,
        })
        .unwrap_or_else(|| panic!("{out:?}"));
    assert!(e.waits_on_pool("ptu"));
    e.step(
        Event::PoolReply {
            id: remove,
            task: 4,
            result: Ok(9),
        },
        0.3,
    );
    assert!(!e.waits_on_pool("ptu"), "all answered, the run over");
}

#[test]
fn a_remote_action_removed_before_it_ran_fails_and_aborting_removes_it() {
    let mut e = Executor::new(registry()).with_pool("base");
    let id = remote_sent(&run(&mut e, action(send_remote("mutual"), None), 0.0));
    e.step(
        Event::PoolReply {
            id,
            task: 0,
            result: Ok(9),
        },
        0.1,
    );
    let out = e.step(
        Event::PoolActions {
            pool: "ptu".into(),
            actions: vec![],
            ended: vec![],
        },
        0.2,
    );
    let Some(RunEnd::Failed { message, .. }) = result(&out) else {
        panic!("{out:?}")
    };
    assert!(message.contains("without running"), "{message}");

    let id = remote_sent(&run(&mut e, action(send_remote("monitored"), None), 1.0));
    e.step(
        Event::PoolReply {
            id,
            task: 0,
            result: Ok(10),
        },
        1.1,
    );
    let out = e.step(Event::Abort { run: 2 }, 1.2);
    assert!(
        out.iter()
            .any(|o| matches!(o, Output::RemoveRemote { pool, action: 10, .. } if pool == "ptu")),
        "{out:?}"
    );

    // A pool's refusal is the uTask's error; the own pool is no remote.
    let id = remote_sent(&run(&mut e, action(send_remote("monitored"), None), 2.0));
    let out = e.step(
        Event::PoolReply {
            id,
            task: 0,
            result: Err("no such file".into()),
        },
        2.1,
    );
    assert!(
        matches!(result(&out), Some(RunEnd::Failed { message, .. }) if message.contains("no such file"))
    );
    let mut own = Executor::new(registry()).with_pool("ptu");
    let out = run(&mut own, action(send_remote("monitored"), None), 0.0);
    assert!(
        matches!(result(&out), Some(RunEnd::Failed { message, .. }) if message.contains("another pool"))
    );
}

/// The office's `E-north` segment as the world model seeds it: 3 m × 1.2 m, 0.6 m up.
fn wall_world() -> Vec<ipc_types::world::WmObject> {
    let mut seg = ipc_types::world::WallGeometry {
        from: [8.5, 12.0],
        to: [11.5, 12.0],
        bottom: 0.6,
        height: 1.2,
    }
    .to_object("E-north");
    seg.id = 20;
    let mut v = world();
    v.push(seg);
    v
}

fn image_poses_node() -> UTaskNode {
    node(
        1,
        "texture_image_poses",
        &[
            ("segment", ParamType::Integer, "20"),
            ("distance", ParamType::Double, "1.5"),
        ],
    )
}

#[test]
fn image_poses_add_a_picture_action_per_pose_to_the_own_task_and_wait_for_the_pool() {
    let mut e = Executor::new(registry()).with_pool("base");
    e.set_world(&wall_world());
    let out = run(&mut e, action(image_poses_node(), None), 0.0);
    type Added = (u64, [f64; 3], Vec<(String, String)>);
    let added: Vec<Added> = out
        .iter()
        .filter_map(|o| match o {
            Output::AddOwn {
                id,
                task,
                file,
                location,
                params,
                ..
            } => {
                assert_eq!((*task, file.as_str()), (7, "TakeWallImage.xml"));
                Some((*id, *location, params.clone()))
            }
            _ => None,
        })
        .collect();
    // 3 m wide at 1.5 m with a 48.8° camera: three locations of two pictures (1.2 m high).
    assert_eq!(added.len(), 6, "{out:?}");
    for (_, at, params) in &added {
        // In the room, 1.5 m in front of the wall, facing it (+y).
        assert!((at[1] - 10.5).abs() < 1e-9 && (at[2] - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        assert!((8.5..=11.5).contains(&at[0]), "{at:?}");
        let remote = &params
            .iter()
            .find(|(k, _)| k == "var_remote_params")
            .expect("remote")
            .1;
        assert!(remote.starts_with("segment=20; var_index="), "{remote}");
    }
    assert!(result(&out).is_none(), "waits until the pool took them");
    let mut last = Vec::new();
    for (id, _, _) in &added {
        last = e.step(
            Event::PoolReply {
                id: *id,
                task: 0,
                result: Ok(100 + id),
            },
            0.1,
        );
    }
    assert!(
        matches!(result(&last), Some(RunEnd::Succeeded(_))),
        "{last:?}"
    );
}

#[test]
fn image_poses_of_an_object_that_is_no_wall_segment_fail_recoverably() {
    let mut e = Executor::new(registry()).with_pool("base");
    e.set_world(&wall_world());
    let a = action(
        node(
            1,
            "texture_image_poses",
            &[("segment", ParamType::Integer, "42")],
        ),
        None,
    );
    let out = run(&mut e, a, 0.0);
    match result(&out) {
        Some(RunEnd::Failed { message, severity }) => {
            assert!(message.contains("no wall segment"), "{message}");
            assert_eq!(*severity, executor::interp::Severity::Recoverable);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_refused_picture_action_fails_the_image_poses() {
    let mut e = Executor::new(registry()).with_pool("base");
    e.set_world(&wall_world());
    let out = run(&mut e, action(image_poses_node(), None), 0.0);
    let ids: Vec<u64> = out
        .iter()
        .filter_map(|o| match o {
            Output::AddOwn { id, .. } => Some(*id),
            _ => None,
        })
        .collect();
    let mut last = e.step(
        Event::PoolReply {
            id: ids[0],
            task: 0,
            result: Err("no such file".into()),
        },
        0.1,
    );
    for id in &ids[1..] {
        last = e.step(
            Event::PoolReply {
                id: *id,
                task: 0,
                result: Ok(1),
            },
            0.1,
        );
    }
    assert!(
        matches!(result(&last), Some(RunEnd::Failed { message, .. }) if message.contains("no such file")),
        "{last:?}"
    );
}

#[test]
fn a_wall_picture_is_kept_for_stitching_at_its_index() {
    let mut e = Executor::new(registry());
    let out = one(
        &mut e,
        "take_picture",
        &[
            ("segment", ParamType::Integer, "20"),
            ("index", ParamType::Integer, "3"),
        ],
    );
    let id = out
        .iter()
        .find_map(|o| match o {
            Output::Ptu(PtuRequest::Picture { id }) => Some(*id),
            _ => None,
        })
        .expect("a picture asked");
    let out = reached(&mut e, id, 1.0);
    assert!(
        out.iter().any(|o| matches!(o, Output::StoreTexture {
            picture,
            object: 20,
            face: ipc_types::world::FACE_PICTURE,
            index: 3,
            ..
        } if *picture == id)),
        "{out:?}"
    );
}

#[test]
fn a_remote_action_carries_its_location_and_parameter_values() {
    let mut e = Executor::new(registry()).with_pool("base");
    let a = action(
        node(
            1,
            "send_remote_action",
            &[
                ("pool", ParamType::String, "ptu"),
                ("filename", ParamType::String, "WallPicture.xml"),
                ("location", ParamType::String, "0, -0.25, 1"),
                ("params", ParamType::String, "segment=20; var_index=2"),
            ],
        ),
        None,
    );
    let out = run(&mut e, a, 0.0);
    let sent = out.iter().find_map(|o| match o {
        Output::AddRemote {
            location, params, ..
        } => Some((*location, params.clone())),
        _ => None,
    });
    assert_eq!(
        sent,
        Some((
            Some([0.0, -0.25, 1.0]),
            vec![
                ("segment".into(), "20".into()),
                ("var_index".into(), "2".into())
            ]
        ))
    );
    let bad = action(
        node(
            1,
            "send_remote_action",
            &[
                ("pool", ParamType::String, "ptu"),
                ("filename", ParamType::String, "WallPicture.xml"),
                ("location", ParamType::String, "left"),
            ],
        ),
        None,
    );
    let out = run(&mut Executor::new(registry()).with_pool("base"), bad, 0.0);
    assert!(
        matches!(result(&out), Some(RunEnd::Failed { message, .. }) if message.contains("three numbers")),
        "{out:?}"
    );
}

fn stitch_node() -> UTaskNode {
    node(
        1,
        "texture_stitch",
        &[
            ("segment", ParamType::Integer, "20"),
            ("px_per_m", ParamType::Double, "50"),
        ],
    )
}

fn fetch_id(out: &[Output]) -> u64 {
    out.iter()
        .find_map(|o| match o {
            Output::FetchPictures { id, object: 20 } => Some(*id),
            _ => None,
        })
        .expect("pictures asked of the world model")
}

#[test]
fn stitching_asks_for_the_pictures_and_stores_a_texture_of_the_segments_size() {
    let mut e = Executor::new(registry()).with_pool("base");
    e.set_world(&wall_world());
    let out = run(&mut e, action(stitch_node(), None), 0.0);
    let id = fetch_id(&out);
    // A pause while the world model answers: the pictures wait for the continue.
    e.step(Event::Pause { run: 1 }, 0.1);
    // One picture straight at the segment's middle from 1.5 m.
    let view = ipc_types::ptu::ImageHeader {
        robot_pose: ipc_types::Pose2 {
            x: 10.0,
            y: 10.5,
            theta: std::f64::consts::FRAC_PI_2,
        },
        tilt: (1.2f64 - 1.15).atan2(1.5),
        hfov: 48.8f64.to_radians(),
        camera_height: 1.15,
        width: 32,
        height: 24,
        ..Default::default()
    };
    let out = e.step(
        Event::Pictures {
            id,
            pictures: vec![(view, vec![200; 32 * 24 * 3])],
        },
        0.2,
    );
    assert!(
        !out.iter().any(|o| matches!(o, Output::SaveTexture { .. })),
        "{out:?}"
    );
    let out = e.step(Event::Continue { run: 1 }, 0.3);
    let saved = out.iter().find_map(|o| match o {
        Output::SaveTexture {
            id,
            object,
            width,
            height,
            pixels,
        } => Some((*id, *object, *width, *height, pixels.clone())),
        _ => None,
    });
    let (store, object, w, h, px) = saved.expect("a texture stored");
    assert_eq!((object, w, h), (20, 150, 60));
    // The middle of the segment was seen (the picture's colour), its ends were not (grey).
    let at = |c: u32, r: u32| px[((r * w + c) * 3) as usize];
    assert_eq!(at(75, 30), 200);
    assert_eq!(at(0, 30), 128);
    assert!(result(&out).is_none(), "done once stored: {out:?}");
    let out = e.step(
        Event::WorldReply {
            id: store,
            result: Ok(()),
        },
        0.4,
    );
    assert!(
        matches!(result(&out), Some(RunEnd::Succeeded(_))),
        "{out:?}"
    );
}

#[test]
fn stitching_without_pictures_fails_and_stores_nothing() {
    let mut e = Executor::new(registry()).with_pool("base");
    e.set_world(&wall_world());
    let out = run(&mut e, action(stitch_node(), None), 0.0);
    let id = fetch_id(&out);
    let out = e.step(
        Event::Pictures {
            id,
            pictures: vec![],
        },
        0.2,
    );
    assert!(!out.iter().any(|o| matches!(o, Output::SaveTexture { .. })));
    assert!(
        matches!(result(&out), Some(RunEnd::Failed { message, .. }) if message.contains("no pictures")),
        "{out:?}"
    );
}

fn track_id(out: &[Output]) -> u64 {
    out.iter()
        .find_map(|o| match o {
            Output::Ptu(PtuRequest::Track { id, object: 42 }) => Some(*id),
            _ => None,
        })
        .expect("tracking asked")
}

/// §7.2.5 step 4: "Track human" keeps the camera on the person until "human too far" removes
/// the Action; the PTU saying it tracks is not the end of the uTask.
#[test]
fn tracking_goes_on_until_aborted_and_the_abort_stops_the_ptu() {
    let mut e = Executor::new(registry());
    let out = one(&mut e, "ptu_track", &[]);
    let id = track_id(&out);
    let out = reached(&mut e, id, 1.0);
    assert!(result(&out).is_none(), "still tracking: {out:?}");
    let out = e.step(Event::Tick, 30.0);
    assert!(result(&out).is_none(), "no duration: until aborted");
    let out = e.step(Event::Abort { run: 1 }, 31.0);
    assert!(
        out.iter()
            .any(|o| matches!(o, Output::Ptu(PtuRequest::Stop { .. }))),
        "{out:?}"
    );
    assert_eq!(result(&out), Some(&RunEnd::Aborted));
}

#[test]
fn tracking_for_a_duration_ends_then_and_a_lost_object_fails_it() {
    let mut e = Executor::new(registry());
    let out = one(&mut e, "ptu_track", &[("duration", ParamType::Double, "5")]);
    let id = track_id(&out);
    assert!(out.contains(&Output::WakeAt(5.0)), "{out:?}");
    reached(&mut e, id, 1.0);
    assert!(result(&e.step(Event::Tick, 4.0)).is_none());
    let out = e.step(Event::Tick, 5.0);
    assert!(
        matches!(result(&out), Some(RunEnd::Succeeded(_))),
        "{out:?}"
    );

    let mut e = Executor::new(registry());
    let id = track_id(&one(&mut e, "ptu_track", &[]));
    let out = e.step(
        Event::Command {
            id,
            status: CommandStatus::Failed("object 42 is out of reach".into()),
        },
        2.0,
    );
    assert!(
        matches!(result(&out), Some(RunEnd::Failed { message, .. }) if message.contains("out of reach")),
        "{out:?}"
    );
}

// ------------------------------------------------------------- conversations (ARCHITECTURE.md)

fn goto_node() -> UTaskNode {
    node(
        1,
        "goto_pose",
        &[("x", ParamType::Double, "1"), ("y", ParamType::Double, "2")],
    )
}

fn gotos(out: &[Output]) -> Vec<u64> {
    out.iter()
        .filter_map(|o| match o {
            Output::Base(BaseRequest::Goto { id, .. }) => Some(*id),
            _ => None,
        })
        .collect()
}

#[test]
fn a_motion_the_hal_has_not_taken_up_is_sent_again_and_a_new_hal_life_gets_it_again() {
    let mut e = Executor::new(registry());
    let out = run(&mut e, action(goto_node(), None), 0.0);
    let id = gotos(&out)[0];
    assert_eq!(e.poll_timeout(), Some(executor::runtime::MOTION_ACK_S));
    assert_eq!(
        gotos(&e.step(Event::Tick, 2.0)),
        [id],
        "the same goal again"
    );
    // base-control shows it took it up: no more resends …
    e.step(Event::HalState { command: id }, 2.1);
    assert!(gotos(&e.step(Event::Tick, 10.0)).is_empty());
    // … until base-control has a new life, which knows nothing of the goal.
    let out = e.step(Event::PeerRestarted(Peer::Hal), 11.0);
    assert_eq!(gotos(&out), [id]);
    assert!(result(&reached(&mut e, id, 12.0)).is_some());
}

#[test]
fn a_run_asked_for_twice_runs_once_and_a_finished_runs_repeat_gets_its_result() {
    let mut e = Executor::new(registry());
    let a = action(goto_node(), None);
    let run_event = |a: &Action| Event::Run {
        run: 77,
        action: Box::new(a.clone()),
        params: vec![],
        object: None,
        task: 7,
    };
    let out = e.step(run_event(&a), 0.0);
    let id = gotos(&out)[0];
    assert!(
        e.step(run_event(&a), 0.5).is_empty(),
        "the run in progress goes on"
    );
    let done = reached(&mut e, id, 1.0);
    assert!(matches!(result(&done), Some(RunEnd::Succeeded(_))));
    // The pool had no sign of it and asks again: the result again, nothing run twice.
    let again = e.step(run_event(&a), 2.0);
    assert!(gotos(&again).is_empty());
    assert!(
        matches!(result(&again), Some(RunEnd::Succeeded(_))),
        "{again:?}"
    );
    // So does an abort that comes after the end.
    let late = e.step(Event::Abort { run: 77 }, 2.5);
    assert!(
        matches!(result(&late), Some(RunEnd::Succeeded(_))),
        "{late:?}"
    );
}

#[test]
fn a_remote_action_is_asked_for_again_until_the_pool_answers_and_at_once_of_its_new_life() {
    let mut e = Executor::new(registry()).with_pool("base");
    let out = run(&mut e, action(send_remote("monitored"), None), 0.0);
    let id = remote_sent(&out);
    let attempts = |out: &[Output]| -> Vec<(u64, u32)> {
        out.iter()
            .filter_map(|o| match o {
                Output::AddRemote { id, attempt, .. } => Some((*id, *attempt)),
                _ => None,
            })
            .collect()
    };
    assert_eq!(attempts(&out), [(id, 0)]);
    assert_eq!(
        attempts(&e.step(Event::Tick, 2.0)),
        [(id, 1)],
        "the same command again, marked as a repeat"
    );
    assert_eq!(
        attempts(&e.step(Event::PeerRestarted(Peer::Pool("ptu".into())), 2.5)),
        [(id, 2)]
    );
    assert!(attempts(&e.step(Event::PeerRestarted(Peer::Pool("base".into())), 2.6)).is_empty());
    e.step(
        Event::PoolReply {
            id,
            task: 0,
            result: Ok(9),
        },
        3.0,
    );
    assert!(
        attempts(&e.step(Event::Tick, 10.0)).is_empty(),
        "answered: no more"
    );
    // A second answer to it changes nothing.
    assert!(
        e.step(
            Event::PoolReply {
                id,
                task: 0,
                result: Ok(9)
            },
            11.0
        )
        .is_empty()
    );
}

#[test]
fn a_restarted_executor_waits_for_the_world_models_snapshot_before_it_judges_a_wall() {
    // A new life of the executor is given a stitch before any snapshot came: the segment is not
    // missing, it is not known yet.
    let mut e = Executor::new(registry()).with_pool("base");
    let out = run(&mut e, action(stitch_node(), None), 0.0);
    assert!(result(&out).is_none(), "waits: {out:?}");
    assert!(e.waits_for_world());
    e.set_world(&wall_world());
    let out = e.step(Event::Tick, 0.5);
    let id = fetch_id(&out);
    assert!(id > 0);
    // With no world model at all, it runs after WORLD_WAIT_S and fails for what it is.
    let mut e = Executor::new(registry()).with_pool("base");
    run(&mut e, action(stitch_node(), None), 0.0);
    let out = e.step(Event::Tick, executor::runtime::WORLD_WAIT_S);
    assert!(
        matches!(result(&out), Some(RunEnd::Failed { message, .. }) if message.contains("not in the world model")),
        "{out:?}"
    );
}

/// Appendix B's template returns its `varName2` as `retName1`, through the plan's variables.
#[test]
fn the_template_returns_var_name_2_as_ret_name_1() {
    let mut e = Executor::new(registry());
    let t = node(1, "template", &[("varName2", ParamType::Integer, "7")]);
    let out = run(&mut e, returning(action(t, None), "retName1", "got"), 0.0);
    let Some(RunEnd::Succeeded(returns)) = result(&out) else {
        panic!("{out:?}")
    };
    assert_eq!(returns.get("got").map(String::as_str), Some("7"));
}

// ---------------------------------------------------------------------------------------------
// §5.7.2: an aPlan's own pause procedure

/// `a` with a pause routine (the workTask `pause`) and a continue routine (`continue`) of one
/// uTask each.
fn with_routines(mut a: Action, pause: Option<UTaskNode>, resume: Option<UTaskNode>) -> Action {
    let plan = a.plan.as_mut().expect("a plan");
    for (name, n) in [("pause", pause), ("continue", resume)] {
        let Some(n) = n else { continue };
        let id = n.id;
        plan.work_tasks.push(WorkTask {
            name: name.into(),
            description: None,
            graph: Graph {
                nodes: vec![node(0, "STARTSTATE", &[]), n, node(9, "FINALSTATE", &[])],
                connections: vec![
                    Connection {
                        from: 0,
                        from_pos: 3,
                        to: id,
                        to_pos: 1,
                    },
                    Connection {
                        from: id,
                        from_pos: 3,
                        to: 9,
                        to_pos: 1,
                    },
                ],
            },
        });
    }
    a
}

fn goto_1_2() -> UTaskNode {
    node(
        1,
        "goto_pose",
        &[("x", ParamType::Double, "1"), ("y", ParamType::Double, "2")],
    )
}

fn park_ptu() -> UTaskNode {
    node(
        5,
        "ptu_point",
        &[
            ("pan", ParamType::Double, "0"),
            ("tilt", ParamType::Double, "-0.5"),
        ],
    )
}

fn base_goto_id(out: &[Output]) -> Option<u64> {
    out.iter().find_map(|o| match o {
        Output::Base(BaseRequest::Goto { id, .. }) => Some(*id),
        _ => None,
    })
}

fn ptu_park_id(out: &[Output]) -> Option<u64> {
    out.iter().find_map(|o| match o {
        Output::Ptu(PtuRequest::Point { id, tilt, .. }) if *tilt == -0.5 => Some(*id),
        _ => None,
    })
}

/// §5.7.2: "each aPlan has a pause procedure which is then called to drive the process to a safe
/// pause state". Pausing stops the running motion, then runs the plan's `pause` workTask (here:
/// park the camera); the run is paused until it and the continue are done. Continuing runs the
/// `continue` workTask, then the motion goes on and the plan ends as it would have.
#[test]
fn s5_7_2_pausing_runs_the_plans_pause_routine_and_continuing_its_continue_routine() {
    let mut e = Executor::new(registry());
    let a = with_routines(
        action(goto_1_2(), None),
        Some(park_ptu()),
        Some(node(
            6,
            "greet",
            &[("phrase", ParamType::String, "back to work")],
        )),
    );
    let out = run(&mut e, a, 0.0);
    let goto = base_goto_id(&out).expect("the base drives");

    let out = e.step(Event::Pause { run: 1 }, 1.0);
    assert!(
        out.iter()
            .any(|o| matches!(o, Output::Base(BaseRequest::Stop { .. }))),
        "the motion stops first: {out:?}"
    );
    let park = ptu_park_id(&out).expect("the pause routine parks the PTU");
    assert!(e.paused());
    // The base arriving now is not the plan's: it is paused.
    assert!(result(&reached(&mut e, goto, 1.5)).is_none());
    let out = reached(&mut e, park, 2.0);
    assert!(result(&out).is_none() && e.paused(), "paused: {out:?}");

    let out = e.step(Event::Continue { run: 1 }, 3.0);
    let said = out
        .iter()
        .position(|o| matches!(o, Output::Say { phrase, .. } if phrase == "back to work"));
    let again = out
        .iter()
        .position(|o| matches!(o, Output::Base(BaseRequest::Goto { .. })));
    assert!(
        matches!((said, again), (Some(s), Some(g)) if s < g),
        "the continue routine, then the motion again: {out:?}"
    );
    assert!(!e.paused());
    let again = base_goto_id(&out).expect("the goal again");
    assert!(matches!(
        result(&reached(&mut e, again, 4.0)),
        Some(RunEnd::Succeeded(_))
    ));
}

/// A plan without routines pauses and continues as before (each uTask's own pause); a plan whose
/// pause routine fails is paused all the same, and says why.
#[test]
fn s5_7_2_without_routines_or_with_a_failing_one_the_run_still_pauses_and_goes_on() {
    let mut e = Executor::new(registry());
    let out = run(&mut e, action(goto_1_2(), None), 0.0);
    assert!(base_goto_id(&out).is_some());
    let out = e.step(Event::Pause { run: 1 }, 1.0);
    assert!(ptu_park_id(&out).is_none() && e.paused());
    let out = e.step(Event::Continue { run: 1 }, 2.0);
    assert!(base_goto_id(&out).is_some() && !e.paused());

    let mut e = Executor::new(registry());
    let broken = node(5, "ptu_point", &[("pan", ParamType::Double, "left")]);
    run(
        &mut e,
        with_routines(action(goto_1_2(), None), Some(broken), None),
        0.0,
    );
    let out = e.step(Event::Pause { run: 2 }, 1.0);
    assert!(
        out.iter()
            .any(|o| matches!(o, Output::Log(m) if m.contains("pause routine failed"))),
        "{out:?}"
    );
    assert!(e.paused() && result(&out).is_none());
    let out = e.step(Event::Continue { run: 2 }, 2.0);
    assert!(base_goto_id(&out).is_some(), "{out:?}");
}

/// An answer for the paused uTask that comes while the pause routine runs is kept for the
/// continue, as any answer a paused uTask gets.
#[test]
fn s5_7_2_an_answer_for_the_paused_utask_waits_while_the_pause_routine_runs() {
    let mut e = Executor::new(registry());
    e.set_world(&world());
    let write = node(
        1,
        "wm_write",
        &[
            ("attribute", ParamType::String, "existence"),
            ("value", ParamType::String, "0.9"),
        ],
    );
    let nap = node(5, "sleep", &[("sleepTime", ParamType::Double, "1")]);
    let out = run(
        &mut e,
        with_routines(action(write, None), Some(nap), None),
        0.0,
    );
    let id = out
        .iter()
        .find_map(|o| match o {
            Output::WorldEdit { id, .. } => Some(*id),
            _ => None,
        })
        .expect("an edit");
    let out = e.step(Event::Pause { run: 1 }, 0.1);
    assert!(
        out.contains(&Output::WakeAt(1.1)),
        "the pause routine sleeps: {out:?}"
    );
    assert!(result(&e.step(Event::WorldReply { id, result: Ok(()) }, 0.5)).is_none());
    assert!(
        result(&e.step(Event::Tick, 1.1)).is_none(),
        "paused after its routine"
    );
    let out = e.step(Event::Continue { run: 1 }, 2.0);
    assert!(
        matches!(result(&out), Some(RunEnd::Succeeded(_))),
        "the kept answer ends the write: {out:?}"
    );
}

/// Aborting while the pause routine runs stops the routine's motion, then runs the cancel
/// routine; a continue asked for while pausing goes on once the pause routine is done.
#[test]
fn s5_7_2_aborting_or_continuing_while_the_pause_routine_runs() {
    let mut e = Executor::new(registry());
    let sorry = node(1, "greet", &[("phrase", ParamType::String, "sorry")]);
    run(
        &mut e,
        with_routines(action(goto_1_2(), Some(sorry)), Some(park_ptu()), None),
        0.0,
    );
    e.step(Event::Pause { run: 1 }, 1.0);
    let out = e.step(Event::Abort { run: 1 }, 1.5);
    assert!(
        out.iter()
            .any(|o| matches!(o, Output::Ptu(PtuRequest::Stop { .. }))),
        "the routine's motion stops: {out:?}"
    );
    assert!(
        out.iter()
            .any(|o| matches!(o, Output::Say { phrase, .. } if phrase == "sorry"))
    );
    assert_eq!(result(&out), Some(&RunEnd::Aborted));

    let mut e = Executor::new(registry());
    run(
        &mut e,
        with_routines(action(goto_1_2(), None), Some(park_ptu()), None),
        0.0,
    );
    let park = ptu_park_id(&e.step(Event::Pause { run: 2 }, 1.0)).expect("parking");
    let out = e.step(Event::Continue { run: 2 }, 1.2);
    assert!(
        base_goto_id(&out).is_none() && e.paused(),
        "not before the PTU is parked"
    );
    let out = reached(&mut e, park, 2.0);
    assert!(
        base_goto_id(&out).is_some() && !e.paused(),
        "then at once: {out:?}"
    );
}

/// A plan paused in its sleep between two turns of the camera: the pause routine parks the
/// camera, and continued, the sleep's rest runs out and the second turn ends the plan.
#[test]
fn s5_7_2_a_sleep_paused_between_two_turns_goes_on_after_the_pause_routine() {
    let mut e = Executor::new(registry());
    let turn = |id: u32, pan: &str| {
        node(
            id,
            "ptu_point",
            &[
                ("pan", ParamType::Double, pan),
                ("tilt", ParamType::Double, "0"),
            ],
        )
    };
    let mut a = action(turn(1, "0.8"), None);
    let plan = a.plan.as_mut().expect("plan");
    plan.graph
        .nodes
        .push(node(2, "sleep", &[("sleepTime", ParamType::Double, "30")]));
    plan.graph.nodes.push(turn(3, "-0.8"));
    plan.graph.connections = [(0, 1), (1, 2), (2, 3), (3, 9)]
        .into_iter()
        .map(|(from, to)| Connection {
            from,
            from_pos: 3,
            to,
            to_pos: 1,
        })
        .collect();
    let a = with_routines(a, Some(park_ptu()), None);
    let point = |out: &[Output]| {
        out.iter().find_map(|o| match o {
            Output::Ptu(PtuRequest::Point { id, .. }) => Some(*id),
            _ => None,
        })
    };
    let first = point(&run(&mut e, a, 0.0)).expect("the first turn");
    let out = reached(&mut e, first, 1.0);
    assert!(out.contains(&Output::WakeAt(31.0)), "{out:?}");
    let park = ptu_park_id(&e.step(Event::Pause { run: 1 }, 11.0)).expect("parking");
    // The first turn's command is still the PTU's latest until the park is taken up.
    reached(&mut e, first, 11.5);
    reached(&mut e, park, 12.0);
    let out = e.step(Event::Continue { run: 1 }, 20.0);
    assert!(
        out.contains(&Output::WakeAt(40.0)),
        "the sleep's 20 s left: {out:?}"
    );
    let second = point(&e.step(Event::Tick, 40.0)).expect("the second turn");
    assert!(matches!(
        result(&reached(&mut e, second, 41.0)),
        Some(RunEnd::Succeeded(_))
    ));
}
