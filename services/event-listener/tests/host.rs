//! The EL host's kinds and responses (thesis §5.3, §7.2.3–7.2.5), driven by world snapshots.

use event_listener::host::*;
use ipc_types::Resource;
use tasks::model::{ElDef, ErrorSeverity, ObjectRef, Response, ResponseCommand};

fn el(kind: &str, threshold: f64, responses: Vec<Response>) -> ElDef {
    ElDef {
        name: None,
        kind: kind.into(),
        threshold: Some(threshold),
        object: None,
        description: None,
        frequency: Some(10.0),
        responses,
    }
}

fn response(command: ResponseCommand, file: Option<&str>) -> Response {
    Response {
        command,
        filename: file.map(Into::into),
        pool: None,
        action_id: None,
        task_id: None,
        el_id: None,
        comment: None,
        severity: None,
    }
}

fn human(id: u64, x: f64, speed: f64) -> Obj {
    Obj {
        id,
        kind: "human".into(),
        x,
        y: 0.0,
        speed,
        existence: 0.9,
        located: 1.0,
    }
}

fn world(objects: Vec<Obj>) -> World {
    World {
        robot: (0.0, 0.0),
        objects,
    }
}

const KEY: ElKey = ElKey {
    pool: Resource::named("ptu"),
    task: 3,
    action: 7,
    el_id: 1,
};

fn start(host: &mut ElHost, def: ElDef, object: Option<u64>) {
    host.step(
        Event::Start {
            key: KEY,
            pool: "ptu".into(),
            def: Box::new(def),
            object,
            file: "E.xml".into(),
            root: None,
        },
        0.0,
    );
}

fn orders(out: &[Output]) -> Vec<&PoolOrder> {
    out.iter()
        .filter_map(|o| match o {
            Output::Order(p) => Some(p),
            _ => None,
        })
        .collect()
}

/// A person walks up to the robot, stays, leaves and comes back.
fn approach_and_leave(host: &mut ElHost) -> Vec<Vec<Output>> {
    let xs = [
        5.0, 4.0, 3.0, 1.8, 1.5, 1.9, 2.1, 1.7, 3.0, 4.5, 6.0, 2.0, 1.0,
    ];
    xs.iter()
        .enumerate()
        .map(|(i, x)| host.step(Event::World(world(vec![human(42, *x, 0.5)])), i as f64))
        .collect()
}

/// §7.2.5 step 3: "A human approaching the robot triggers the EL to add a Track Human Action".
#[test]
fn human_too_close_fires_once_per_approach_with_the_human_as_the_actions_object() {
    let mut host = ElHost::new(1);
    start(
        &mut host,
        el(
            "human_too_close",
            2.0,
            vec![response(ResponseCommand::AddAction, Some("TrackHuman.xml"))],
        ),
        None,
    );
    let steps = approach_and_leave(&mut host);
    let fired_at: Vec<usize> = steps
        .iter()
        .enumerate()
        .filter(|(_, out)| out.iter().any(|o| matches!(o, Output::Fired { .. })))
        .map(|(i, _)| i)
        .collect();
    // Closer than 2 m at step 3; wobbling round 2 m (within the hysteresis) does not fire again;
    // after leaving past 2.4 m it fires on the next approach (at 1 m; 2 m is not closer than 2).
    assert_eq!(fired_at, [3, 12]);
    let o = orders(&steps[3]);
    assert_eq!(o.len(), 1);
    assert_eq!(
        (o[0].command, o[0].file.as_deref()),
        (ResponseCommand::AddAction, Some("TrackHuman.xml"))
    );
    assert_eq!(
        (o[0].pool.as_str(), o[0].task, o[0].event_object),
        ("ptu", 3, Some(42))
    );
}

/// §5.4: a person believed only "somewhere in this room" (most of the place belief uniform) is
/// at no distance one could measure: "too close" does not fire on the Gaussian's mean, and does
/// once a sighting has located them there.
#[test]
fn s5_4_a_human_believed_only_somewhere_is_not_too_close() {
    let mut host = ElHost::new(1);
    start(
        &mut host,
        el(
            "human_too_close",
            2.0,
            vec![response(ResponseCommand::AddAction, Some("TrackHuman.xml"))],
        ),
        None,
    );
    let somewhere = Obj {
        located: 0.2,
        ..human(42, 1.0, 0.0)
    };
    let out = host.step(Event::World(world(vec![somewhere])), 1.0);
    assert!(
        !out.iter().any(|o| matches!(o, Output::Fired { .. })),
        "{out:?}"
    );
    let out = host.step(Event::World(world(vec![human(42, 1.0, 0.0)])), 2.0);
    assert!(
        out.iter().any(|o| matches!(o, Output::Fired { .. })),
        "{out:?}"
    );
}

/// §7.2.5 step 4: "This EL is triggered once the human moves further away and as a response, it
/// removes the Track Human Action."
#[test]
fn human_too_far_fires_when_the_watched_human_leaves_and_removes_its_action() {
    let mut host = ElHost::new(1);
    start(
        &mut host,
        el(
            "human_too_far",
            3.0,
            vec![response(ResponseCommand::RemoveAction, None)],
        ),
        Some(42),
    );
    let steps = approach_and_leave(&mut host);
    let fired: Vec<usize> = steps
        .iter()
        .enumerate()
        .filter(|(_, out)| out.iter().any(|o| matches!(o, Output::Fired { .. })))
        .map(|(i, _)| i)
        .collect();
    // Far at the start (5 m), then again when leaving (4.5 m) after having come close.
    assert_eq!(fired, [0, 9]);
    let o = orders(&steps[9]);
    assert_eq!(
        (o[0].command, o[0].action),
        (ResponseCommand::RemoveAction, 7),
        "its own Action"
    );
}

/// A person the detector lost stays in the model, no longer believed in, where they were last
/// seen (maybe close by): for the EL watching them they are gone, as far as anyone can be.
#[test]
fn human_too_far_fires_when_the_watched_human_is_no_longer_believed_in() {
    let mut host = ElHost::new(1);
    start(
        &mut host,
        el(
            "human_too_far",
            3.0,
            vec![response(ResponseCommand::RemoveAction, None)],
        ),
        Some(42),
    );
    let close = human(42, 1.0, 0.0);
    let out = host.step(Event::World(world(vec![close.clone()])), 1.0);
    assert!(!out.iter().any(|o| matches!(o, Output::Fired { .. })));
    let lost = Obj {
        existence: 0.01,
        ..close
    };
    let out = host.step(Event::World(world(vec![lost])), 2.0);
    assert!(
        out.iter().any(|o| matches!(
            o,
            Output::Fired {
                object: Some(42),
                ..
            }
        )),
        "{out:?}"
    );
}

#[test]
fn human_entered_fires_once_per_human() {
    let mut host = ElHost::new(1);
    start(
        &mut host,
        el(
            "human_entered",
            0.7,
            vec![response(
                ResponseCommand::AddAction,
                Some("UpdateTexture.xml"),
            )],
        ),
        None,
    );
    let a = host.step(Event::World(world(vec![human(1, 3.0, 0.5)])), 1.0);
    let b = host.step(
        Event::World(world(vec![human(1, 2.9, 0.5), human(2, 4.0, 0.5)])),
        2.0,
    );
    let c = host.step(
        Event::World(world(vec![human(1, 2.8, 0.5), human(2, 4.0, 0.5)])),
        3.0,
    );
    let objects = |out: &[Output]| -> Vec<Option<u64>> {
        out.iter()
            .filter_map(|o| match o {
                Output::Fired { object, .. } => Some(*object),
                _ => None,
            })
            .collect()
    };
    assert_eq!(
        (objects(&a), objects(&b), objects(&c)),
        (vec![Some(1)], vec![Some(2)], vec![])
    );
}

/// "Point the arm at each object the PTU finds": a thing found fires once, with itself as the
/// Action's object; people and walls are no finds, and a thing lost can be found again.
#[test]
fn object_found_fires_once_per_thing_found_and_not_for_people_or_walls() {
    let mut host = ElHost::new(1);
    let point = response(ResponseCommand::AddAction, Some("PointArmAt.xml"));
    start(&mut host, el("object_found", 0.5, vec![point]), None);
    let thing = |id, kind: &str, existence| Obj {
        kind: kind.into(),
        existence,
        ..human(id, 2.0, 0.0)
    };
    let seen = |host: &mut ElHost, objects, t| -> Vec<Option<u64>> {
        (host.step(Event::World(world(objects)), t).iter())
            .filter_map(|o| match o {
                Output::Fired { object, .. } => Some(*object),
                _ => None,
            })
            .collect()
    };
    let walls_and_people = vec![
        thing(0, "world", 1.0),
        thing(1, "robot", 1.0),
        thing(3, "wall_segment", 1.0),
        thing(6, "arm_tool", 1.0),
        human(2, 3.0, 0.5),
    ];
    assert!(seen(&mut host, walls_and_people, 1.0).is_empty());
    let faint = vec![thing(5, "ball", 0.3)];
    assert!(
        seen(&mut host, faint, 2.0).is_empty(),
        "below the threshold"
    );
    assert_eq!(seen(&mut host, vec![thing(5, "ball", 0.8)], 3.0), [Some(5)]);
    assert!(
        seen(&mut host, vec![thing(5, "ball", 0.9)], 4.0).is_empty(),
        "once"
    );
    assert!(seen(&mut host, vec![], 5.0).is_empty());
    assert_eq!(
        seen(&mut host, vec![thing(5, "ball", 0.8)], 6.0),
        [Some(5)],
        "again"
    );
}

#[test]
fn human_stopped_fires_after_standing_still_for_its_threshold() {
    let mut host = ElHost::new(1);
    start(
        &mut host,
        el(
            "human_stopped",
            1.0,
            vec![response(ResponseCommand::AddAction, Some("GreetHuman.xml"))],
        ),
        None,
    );
    let mut fired = vec![];
    for (t, speed) in [
        (0.0, 0.8),
        (0.5, 0.05),
        (1.0, 0.05),
        (1.4, 0.05),
        (1.6, 0.05),
        (2.0, 0.05),
    ] {
        let out = host.step(Event::World(world(vec![human(5, 1.0, speed)])), t);
        if out.iter().any(|o| matches!(o, Output::Fired { .. })) {
            fired.push(t);
        }
    }
    assert_eq!(fired, [1.6]);
}

#[test]
fn a_world_change_is_looked_at_when_it_arrives_and_time_at_the_frequency() {
    let mut host = ElHost::new(1);
    let mut def = el("human_too_close", 2.0, vec![]);
    def.frequency = Some(2.0);
    start(&mut host, def, None);
    assert!(host.step(Event::World(world(vec![])), 0.0).is_empty());
    // Too close at 0.1 s, well inside the EL's 0.5 s loop: noticed with the change itself.
    let out = host.step(Event::World(world(vec![human(1, 1.0, 0.0)])), 0.1);
    assert!(out.iter().any(|o| matches!(o, Output::Fired { .. })));
    assert_eq!(host.next_due(), Some(0.6));

    // A kind that depends on time only (the timer) keeps to its frequency, changes or not.
    let mut host = ElHost::new(1);
    let mut timer = el("timer", 0.2, vec![]);
    timer.frequency = Some(2.0);
    start(&mut host, timer, None);
    let fired_at: Vec<f64> = [0.1, 0.3, 0.45, 0.5, 0.7, 1.0]
        .into_iter()
        .filter(|t| {
            host.step(Event::World(world(vec![])), *t)
                .iter()
                .any(|o| matches!(o, Output::Fired { .. }))
        })
        .collect();
    assert_eq!(fired_at, [0.5, 1.0]);
}

#[test]
fn responses_add_and_remove_els_of_the_same_task() {
    let mut host = ElHost::new(1);
    let mut add = response(ResponseCommand::AddEl, Some("GreetTooFar.xml"));
    add.el_id = Some(11);
    let mut rm_self = response(ResponseCommand::RemoveEl, None);
    rm_self.el_id = None;
    start(
        &mut host,
        el("human_too_close", 1.5, vec![add, rm_self]),
        None,
    );
    let out = host.step(Event::World(world(vec![human(9, 1.0, 0.0)])), 1.0);
    assert!(out.contains(&Output::StartFromFile {
        key: ElKey {
            pool: Resource::named("ptu"),
            task: 3,
            action: 7,
            el_id: 11
        },
        pool: "ptu".into(),
        file: "GreetTooFar.xml".into(),
        object: Some(9),
        root: KEY,
    }));
    assert!(out.contains(&Output::Stopped(KEY)), "it removed itself");
    assert_eq!(host.instances().count(), 0);
}

#[test]
fn removing_a_task_stops_every_el_its_actions_started_and_no_other_pools() {
    let mut host = ElHost::new(1);
    start(&mut host, el("timer", 1.0, vec![]), None);
    let other = |pool: Resource, el_id: u64| Event::Start {
        key: ElKey {
            pool,
            task: 3,
            action: 0,
            el_id,
        },
        pool: pool.as_str().into(),
        def: Box::new(el("timer", 1.0, vec![])),
        object: None,
        file: String::new(),
        root: None,
    };
    host.step(other(Resource::named("ptu"), 2), 0.0);
    // Task 3 of the base pool is another Task: ids are each pool's own.
    host.step(other(Resource::named("base"), 2), 0.0);
    let out = host.step(
        Event::StopTask {
            pool: Resource::named("ptu"),
            task: 3,
        },
        1.0,
    );
    let stopped: Vec<ElKey> = out
        .iter()
        .filter_map(|o| match o {
            Output::Stopped(k) => Some(*k),
            _ => None,
        })
        .collect();
    assert_eq!(stopped.len(), 2, "{stopped:?}");
    assert!(stopped.iter().all(|k| k.pool == Resource::named("ptu")));
    assert_eq!(
        host.instances().count(),
        1,
        "the base pool's Task 3 keeps its EL"
    );
}

#[test]
fn a_timer_fires_every_threshold_seconds() {
    let mut host = ElHost::new(1);
    start(
        &mut host,
        el(
            "timer",
            2.0,
            vec![response(ResponseCommand::RestartAction, None)],
        ),
        None,
    );
    let fired: Vec<u32> = (1..=7)
        .filter(|t| !orders(&host.step(Event::Tick, f64::from(*t))).is_empty())
        .collect();
    assert_eq!(fired, [2, 4, 6]);
}

/// Appendix B's test EL "randomly cause[s] an event": with threshold 0.9, about one loop in ten.
#[test]
fn the_random_test_el_fires_about_one_loop_in_ten_and_repeats_for_a_seed() {
    let count = |seed| {
        let mut host = ElHost::new(seed);
        let mut def = el(
            "test_EL.py",
            0.9,
            vec![response(ResponseCommand::AddAction, Some("Sleep.xml"))],
        );
        def.object = Some(ObjectRef::Id(1));
        start(&mut host, def, None);
        (1..=2000)
            .filter(|t| !orders(&host.step(Event::Tick, f64::from(*t))).is_empty())
            .count()
    };
    let n = count(7);
    assert!((120..=280).contains(&n), "{n}");
    assert_eq!(count(7), n);
}

#[test]
fn state_violated_protects_a_causal_link() {
    let mut host = ElHost::new(1);
    let mut def = el(
        "state_violated",
        0.5,
        vec![response(ResponseCommand::AddAction, Some("Redo.xml"))],
    );
    def.object = Some(ObjectRef::Id(20));
    start(&mut host, def, None);
    let there = Obj {
        id: 20,
        kind: "door".into(),
        x: 1.0,
        y: 1.0,
        speed: 0.0,
        existence: 0.9,
        located: 1.0,
    };
    assert!(orders(&host.step(Event::World(world(vec![there.clone()])), 1.0)).is_empty());
    let out = host.step(Event::World(world(vec![])), 2.0);
    assert_eq!(orders(&out)[0].file.as_deref(), Some("Redo.xml"));
}

// ------------------------------------------------------------- resynchronisation (ARCHITECTURE.md)

fn key(el_id: u64) -> ElKey {
    ElKey { el_id, ..KEY }
}

fn wanted(el_id: u64, def: ElDef) -> Wanted {
    Wanted {
        key: key(el_id),
        def,
        object: None,
        file: format!("E{el_id}.xml"),
    }
}

fn started(out: &[Output]) -> Vec<u64> {
    out.iter()
        .filter_map(|o| match o {
            Output::Started(k) => Some(k.el_id),
            _ => None,
        })
        .collect()
}

fn stopped(out: &[Output]) -> Vec<u64> {
    out.iter()
        .filter_map(|o| match o {
            Output::Stopped(k) => Some(k.el_id),
            _ => None,
        })
        .collect()
}

#[test]
fn a_new_host_is_rebuilt_by_a_sync_and_a_pools_unwanted_els_stop() {
    let mut host = ElHost::new(1);
    // Another pool's EL, and one of this pool the pool no longer wants (its stop was lost).
    let other = ElKey {
        pool: Resource::named("base"),
        ..key(5)
    };
    for (k, file) in [(other, "O.xml"), (key(9), "E9.xml")] {
        host.step(
            Event::Start {
                key: k,
                pool: k.pool.as_str().into(),
                def: Box::new(el("timer", 5.0, vec![])),
                object: None,
                file: file.into(),
                root: None,
            },
            0.0,
        );
    }
    let out = host.step(
        Event::Sync {
            pool: Resource::named("ptu"),
            wanted: vec![
                wanted(1, el("timer", 5.0, vec![])),
                wanted(2, el("timer", 5.0, vec![])),
            ],
        },
        1.0,
    );
    assert_eq!(started(&out), [1, 2]);
    assert_eq!(stopped(&out), [9]);
    let mut keys: Vec<ElKey> = host.instances().map(|i| i.key).collect();
    keys.sort();
    assert_eq!(
        keys,
        [other, key(1), key(2)],
        "the other pool's EL untouched"
    );
    // The same sync again (a repeat, or a restarted pool's) changes nothing.
    let out = host.step(
        Event::Sync {
            pool: Resource::named("ptu"),
            wanted: vec![
                wanted(1, el("timer", 5.0, vec![])),
                wanted(2, el("timer", 5.0, vec![])),
            ],
        },
        2.0,
    );
    assert!(
        started(&out).is_empty() && stopped(&out).is_empty(),
        "{out:?}"
    );
}

#[test]
fn a_sync_leaves_alone_the_els_that_a_wanted_els_responses_started() {
    // "Human too close" hands over to EL 11 and removes itself (the greeting of §7.2.5).
    let mut host = ElHost::new(1);
    let mut add = response(ResponseCommand::AddEl, Some("GreetTooFar.xml"));
    add.el_id = Some(11);
    let mut rm_self = response(ResponseCommand::RemoveEl, None);
    rm_self.el_id = None;
    let root = el("human_too_close", 1.5, vec![add, rm_self]);
    start(&mut host, root.clone(), None);
    let out = host.step(Event::World(world(vec![human(9, 1.0, 0.0)])), 1.0);
    let Some(Output::StartFromFile {
        key: k, root: r, ..
    }) = out
        .iter()
        .find(|o| matches!(o, Output::StartFromFile { .. }))
        .cloned()
    else {
        panic!("{out:?}")
    };
    assert_eq!(r, KEY, "EL 11 descends from EL 1");
    host.step(
        Event::Start {
            key: k,
            pool: "ptu".into(),
            def: Box::new(el("human_too_far", 3.0, vec![])),
            object: Some(9),
            file: "GreetTooFar.xml".into(),
            root: Some(r),
        },
        1.0,
    );
    // The pool (restarted, say) wants EL 1: its lineage lives on in EL 11, so nothing changes.
    let out = host.step(
        Event::Sync {
            pool: Resource::named("ptu"),
            wanted: vec![wanted(1, root)],
        },
        2.0,
    );
    assert!(
        started(&out).is_empty() && stopped(&out).is_empty(),
        "{out:?}"
    );
    assert_eq!(
        host.instances().map(|i| i.key.el_id).collect::<Vec<_>>(),
        [11]
    );
    // Not wanted any more: the whole lineage stops.
    let out = host.step(
        Event::Sync {
            pool: Resource::named("ptu"),
            wanted: vec![],
        },
        3.0,
    );
    assert_eq!(stopped(&out), [11]);
}

#[test]
fn an_el_that_ended_by_its_own_response_is_not_started_again_by_a_sync() {
    let mut host = ElHost::new(1);
    let mut rm_self = response(ResponseCommand::RemoveEl, None);
    rm_self.el_id = None;
    let once = el("human_too_close", 1.5, vec![rm_self]);
    start(&mut host, once.clone(), None);
    let out = host.step(Event::World(world(vec![human(9, 1.0, 0.0)])), 1.0);
    assert_eq!(stopped(&out), [1], "it removed itself");
    let out = host.step(
        Event::Sync {
            pool: Resource::named("ptu"),
            wanted: vec![wanted(1, once.clone())],
        },
        2.0,
    );
    assert!(started(&out).is_empty(), "its lineage ended: {out:?}");
    // The pool starting it again (its Action's ELstart) does (and, the person still close, it
    // fires again at once).
    let out = host.step(
        Event::Start {
            key: KEY,
            pool: "ptu".into(),
            def: Box::new(once),
            object: None,
            file: "E.xml".into(),
            root: None,
        },
        3.0,
    );
    assert_eq!(started(&out), [1]);
    assert!(out.iter().any(|o| matches!(o, Output::Fired { .. })));
}

#[test]
fn a_repeated_start_changes_nothing_so_the_el_does_not_fire_twice() {
    let mut host = ElHost::new(1);
    let def = el(
        "human_too_close",
        2.0,
        vec![response(ResponseCommand::AddAction, Some("TrackHuman.xml"))],
    );
    start(&mut host, def.clone(), None);
    let out = host.step(Event::World(world(vec![human(9, 1.0, 0.0)])), 1.0);
    assert_eq!(orders(&out).len(), 1);
    // A pool that had no answer sends the same start again.
    let out = host.step(
        Event::Start {
            key: KEY,
            pool: "ptu".into(),
            def: Box::new(def),
            object: None,
            file: "E.xml".into(),
            root: None,
        },
        1.1,
    );
    assert!(out.is_empty(), "{out:?}");
    let out = host.step(Event::World(world(vec![human(9, 1.0, 0.0)])), 1.2);
    assert!(
        orders(&out).is_empty(),
        "the person it fired for is still close: no new firing"
    );
}

/// §5.7.4: "error conditions can also be initiated by causes external to the control process.
/// Then the error is handled by the EL": an `error` RESPONSE raises one for the EL's Action, in
/// the pool that holds it, with its severity and error string, and the error is announced.
#[test]
fn s5_7_4_an_el_raises_an_error_for_its_action_with_its_severity() {
    for (severity, expected) in [
        (None, ErrorSeverity::Recoverable),
        (Some(ErrorSeverity::Serious), ErrorSeverity::Serious),
    ] {
        let mut host = ElHost::new(1);
        start(
            &mut host,
            el(
                "human_too_close",
                2.0,
                vec![Response {
                    comment: Some("someone stands in the way".into()),
                    severity,
                    // A pool named elsewhere does not move the error: it is the Action's.
                    pool: Some("base".into()),
                    ..response(ResponseCommand::Error, None)
                }],
            ),
            None,
        );
        let out = host.step(Event::World(world(vec![human(42, 1.0, 0.0)])), 1.0);
        let o = orders(&out);
        assert_eq!(o.len(), 1, "{out:?}");
        assert_eq!(
            (o[0].command, o[0].pool.as_str(), o[0].task, o[0].action),
            (ResponseCommand::Error, "ptu", KEY.task, KEY.action)
        );
        assert_eq!(
            o[0].error,
            Some((expected, "someone stands in the way".to_string()))
        );
        assert!(
            out.iter()
                .any(|x| matches!(x, Output::Error { key, message }
                if *key == KEY && message.contains("someone stands in the way"))),
            "{out:?}"
        );
    }
}
