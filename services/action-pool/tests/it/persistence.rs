//! The pool's state survives a restart (§6.2.1; docs/rules.md, "Reliability"): written in the
//! thesis's XML format, checked on load, the previous generation kept, the running Action undone
//! (§5.1.1).

use crate::common::*;
use action_pool::persist::{PersistError, Store, from_xml, to_xml};
use action_pool::pool::*;
use tasks::Registry;
use tasks::model::*;

fn busy_pool() -> H {
    filled_pool(false)
}

fn filled_pool(paused: bool) -> H {
    let mut h = H::with(PoolConfig {
        other_pools: vec!["ptu".into()],
        ..PoolConfig::default()
    });
    if paused {
        h.cmd(Command::PausePool).expect("paused");
    }
    let mut t = task(
        "texture",
        0.4,
        vec![
            entry("A.xml", 0, false, false),
            entry("B.xml", 1, true, false),
            entry("C.xml", 2, false, true),
        ],
    );
    t.targets.push(tasks::model::Target {
        id: None,
        name: Some("segment".into()),
        description: Some("a \"wall\" & <more>".into()),
    });
    h.cmd(Command::AddTask {
        file: "texture.xml".into(),
        task: t,
        actions: [
            (
                "A.xml".to_string(),
                Action {
                    el_start: vec![el_add(1)],
                    ..action_at("A", 2.0)
                },
            ),
            ("B.xml".to_string(), action_at("B", 4.0)),
            ("C.xml".to_string(), action("C")),
        ]
        .into(),
        instances: 2,
        priority: Some(0.6),
        params: vec![("var_overlap".into(), "0.25\nline two".into())],
        targets: vec![("segment".into(), 17)],
    })
    .expect("accepted");
    h.add_action(Action {
        placeholder: true,
        plan: None,
        ..action("Hold")
    });
    h.cmd(Command::AddRemoteAction {
        file: "Shoot.xml".into(),
        action: action_at("Shoot", 1.0),
        origin: Origin {
            pool: "base".into(),
            task: 3,
            action: 9,
            mode: RemoteMode::Mutual,
        },
        params: vec![],
        event_object: Some(55),
    })
    .expect("accepted");
    // §5.7.2: an Action an EL of the ptu pool's Task 4 added, a paused Task over there, and a
    // notice of a pause here not answered yet.
    h.cmd(Command::AddAction {
        file: "Look.xml".into(),
        action: action("Look"),
        task: None,
        join_set: false,
        priority: None,
        params: vec![],
        event_object: None,
        location: None,
        from_task: Some(("ptu".into(), 4)),
    })
    .expect("accepted");
    h.cmd(Command::OriginTask {
        pool: "ptu".into(),
        task: 5,
        notice: TaskNotice::Paused,
    })
    .expect("taken");
    let first = h.pool.tasks().next().expect("a Task").id;
    h.cmd(Command::PauseTask(first)).expect("paused");
    h.cmd(Command::ResumeTask(first)).expect("resumed");
    h
}

fn reload(h: &H) -> ActionPool {
    let xml = to_xml(&h.pool);
    from_xml(
        &xml,
        std::path::Path::new("base.state.xml"),
        h.pool.config().clone(),
        &Registry::new(),
    )
    .expect("reloads")
}

#[test]
fn the_whole_state_reads_back_as_it_was_written() {
    let h = filled_pool(true);
    assert!(h.running().is_none());
    let before = to_xml(&h.pool);
    let again = reload(&h);
    assert_eq!(to_xml(&again), before);
    assert_eq!(again.tasks().count(), h.pool.tasks().count());
    assert_eq!(again.actions().count(), h.pool.actions().count());
    let t = again.tasks().find(|t| !t.placeholder).expect("a Task");
    assert_eq!(t.targets.get("segment"), Some(&17));
    assert_eq!(
        t.params,
        vec![("var_overlap".to_string(), "0.25\nline two".to_string())]
    );
    assert!(again.is_paused());
    let follower = again
        .tasks()
        .find(|t| t.origin.is_some())
        .expect("the EL-added Action's Task");
    assert_eq!(follower.origin, Some(("ptu".to_string(), 4)));
    assert_eq!(
        again
            .outbox()
            .filter(|(_, m)| matches!(m, Outgoing::TaskNotice { .. }))
            .count(),
        2,
        "the pause and resume notices wait for their answers"
    );
    assert!(
        before.contains("<PausedOrigin pool=\"ptu\" task=\"5\"/>"),
        "{before}"
    );
}

#[test]
fn the_saved_file_is_the_thesis_format_with_a_checksum() {
    let h = busy_pool();
    let xml = to_xml(&h.pool);
    assert!(xml.starts_with("<ActionPool format=\"2\" resource=\"base\""));
    // An Action whose definition is its Task's file's is not written twice.
    assert!(xml.contains(" definition=\"task\">"), "{xml}");
    // Each definition as its file has it; the ids the pool gave are the wrapper's.
    assert!(xml.contains("<PoolTask id=\"1\""));
    assert!(xml.contains("<Task name=\"texture\" priority="));
    assert!(xml.contains("<Action name=\"A\""));
    assert!(
        xml.lines()
            .last()
            .expect("lines")
            .starts_with("<!-- checksum wordmix64 ")
    );
}

#[test]
fn an_action_found_running_is_undone_and_selected_again_from_its_reservation() {
    let h = busy_pool();
    let (running, _) = h.running().expect("something runs");
    let undone_before = h.pool.action(running).expect("running").undone;
    let mut again = reload(&h);
    assert!(again.running().is_none());
    assert_eq!(
        again.action(running).expect("kept").undone,
        undone_before + 1
    );
    let out = again.step(Event::Tick, 10.0);
    assert!(
        out.iter().any(|o| matches!(o, Output::RequestCosts { targets, .. } if targets.iter().any(|(id, _)| *id == running))),
        "{out:?}"
    );
}

#[test]
fn a_damaged_file_is_refused_by_its_checksum() {
    let h = busy_pool();
    let xml = to_xml(&h.pool).replacen("priority=\"0.", "priority=\"9.", 1);
    let err = from_xml(
        &xml,
        std::path::Path::new("s.xml"),
        h.pool.config().clone(),
        &Registry::new(),
    )
    .expect_err("refused");
    assert!(matches!(err, PersistError::Checksum { .. }));
    let cut = &to_xml(&h.pool)[..200];
    assert!(
        from_xml(
            cut,
            std::path::Path::new("s.xml"),
            h.pool.config().clone(),
            &Registry::new()
        )
        .is_err()
    );
}

#[test]
fn a_file_with_the_earlier_checksum_still_loads() {
    let h = busy_pool();
    let xml = to_xml(&h.pool);
    let body = &xml[..xml.trim_end().rfind('\n').expect("a checksum line") + 1];
    // FNV-1a over every byte: what states were written with before.
    let mut sum: u64 = 0xcbf2_9ce4_8422_2325;
    for b in body.bytes() {
        sum = (sum ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
    }
    let old = format!("{body}<!-- checksum fnv1a64 {sum:016x} -->\n");
    let config = h.pool.config().clone();
    let loaded = from_xml(
        &old,
        std::path::Path::new("s.xml"),
        config.clone(),
        &Registry::new(),
    )
    .expect("loads");
    assert_eq!(loaded.tasks().count(), h.pool.tasks().count());
    let damaged = old.replacen("priority=\"0.", "priority=\"9.", 1);
    assert!(matches!(
        from_xml(
            &damaged,
            std::path::Path::new("s.xml"),
            config,
            &Registry::new()
        ),
        Err(PersistError::Checksum { .. })
    ));
}

#[test]
fn saving_keeps_the_previous_generation_and_falls_back_to_it() {
    let dir = tempfile::tempdir().expect("tmp");
    let store = Store::new(dir.path(), "base");
    let config = PoolConfig::default();
    assert!(
        store
            .load(&config, &Registry::new())
            .expect("nothing yet")
            .is_none()
    );

    let mut h = busy_pool();
    store.save(&h.pool).expect("saved");
    let first = to_xml(&h.pool);
    h.cmd(Command::PausePool).expect("paused");
    store.save(&h.pool).expect("saved again");
    assert!(!dir.path().join("base.state.xml.tmp").exists());
    assert_eq!(
        std::fs::read_to_string(dir.path().join("base.state.xml.prev")).expect("prev"),
        first
    );

    // The current generation is damaged: the previous one is used, and the damage reported.
    std::fs::write(store.path(), "<ActionPool").expect("damage");
    let (pool, problem) = store
        .load(&config, &Registry::new())
        .expect("loads")
        .expect("a state");
    assert!(
        !pool.is_paused(),
        "the previous generation, before the pause"
    );
    assert!(matches!(problem, Some(PersistError::Checksum { .. })));
}

#[test]
fn command_ids_seen_before_a_restart_are_still_ignored() {
    let mut h = H::new();
    let meta = CommandMeta {
        sender: "apctl".into(),
        id: 7,
    };
    h.ev(Event::Command(meta.clone(), Command::PausePool));
    let mut again = reload(&h);
    let out = again.step(Event::Command(meta, Command::ResumePool), 1.0);
    assert!(out.iter().any(|o| matches!(
        o,
        Output::Reply {
            duplicate: true,
            ..
        }
    )));
    assert!(again.is_paused());
}

#[test]
fn a_state_of_another_pool_is_refused() {
    let h = busy_pool();
    let xml = to_xml(&h.pool);
    let ptu = PoolConfig {
        resource: "ptu".into(),
        ..PoolConfig::default()
    };
    let err =
        from_xml(&xml, std::path::Path::new("s.xml"), ptu, &Registry::new()).expect_err("refused");
    assert!(
        err.to_string().contains("saved by the `base` pool"),
        "{err}"
    );
}
