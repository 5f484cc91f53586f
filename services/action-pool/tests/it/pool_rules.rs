//! Every rule of the Action pool, each test named after what a user would notice and the thesis
//! section it covers.

use crate::common::*;
use action_pool::pool::*;
use tasks::model::*;

// ------------------------------------------------------------------------- §5.2 selection

#[test]
fn s5_2_adding_a_task_asks_every_cost_in_one_batch_and_starts_the_nearest() {
    let mut h = H::new();
    h.at = 0.0;
    let t = task(
        "two",
        0.5,
        vec![
            entry("Far.xml", 0, false, false),
            entry("Near.xml", 1, false, false),
        ],
    );
    h.add_task(
        t,
        &[
            ("Far.xml", action_at("Far", 10.0)),
            ("Near.xml", action_at("Near", 1.0)),
        ],
    );
    let batches: Vec<usize> = h
        .log
        .iter()
        .filter_map(|o| match o {
            Output::RequestCosts { targets, .. } => Some(targets.len()),
            _ => None,
        })
        .collect();
    assert_eq!(batches, vec![2], "one request for both Actions");
    assert_eq!(h.running_name().as_deref(), Some("Near"));
    assert!(h.log.iter().any(
        |o| matches!(o, Output::Reserve { target, .. } if target.location == Some([1.0, 0.0, 0.0]))
    ));
}

#[test]
fn s5_2_removing_the_running_action_selects_the_next() {
    let mut h = H::new();
    let a = h.add_action(action_at("A", 1.0));
    let _b = h.add_action(action_at("B", 5.0));
    assert_eq!(h.running().map(|r| r.0), Some(a));
    h.cmd(Command::RemoveAction(a)).expect("removed");
    // The aPlan winds down first.
    h.finish_plan(PlanOutcome::Aborted, 0.1);
    assert_eq!(h.running_name().as_deref(), Some("B"));
    assert_eq!(h.names_in_pool(), vec!["B"]);
}

/// §5.2: a priority given with a command has the range the Task files have; one outside it is
/// refused with the range named, and the pool is left as it was.
#[test]
fn s5_2_a_commands_priority_outside_its_range_is_refused_and_changes_nothing() {
    let mut h = H::new();
    for p in [1e308, -101.0, f64::NAN, f64::INFINITY] {
        let why = h
            .cmd(Command::AddAction {
                file: "A.xml".into(),
                action: action_at("A", 1.0),
                task: None,
                join_set: false,
                priority: Some(p),
                params: vec![],
                event_object: None,
                location: None,
                from_task: None,
            })
            .expect_err("refused");
        assert!(why.contains("between -100 and 100"), "{p}: {why}");
        let t = task("T", 0.5, vec![entry("A.xml", 0, false, false)]);
        let why = h
            .cmd(Command::AddTask {
                file: "T.xml".into(),
                task: t,
                actions: [("A.xml".to_string(), action_at("A", 1.0))].into(),
                instances: 1,
                priority: Some(p),
                params: vec![],
                targets: vec![],
            })
            .expect_err("refused");
        assert!(why.contains("between -100 and 100"), "{p}: {why}");
    }
    assert_eq!(h.pool.tasks().count(), 0);
    assert_eq!(h.pool.actions().count(), 0);
    // The ends of the range are priorities.
    let t = task("T", 0.5, vec![entry("A.xml", 0, false, false)]);
    h.cmd(Command::AddTask {
        file: "T.xml".into(),
        task: t,
        actions: [("A.xml".to_string(), action_at("A", 1.0))].into(),
        instances: 1,
        priority: Some(100.0),
        params: vec![],
        targets: vec![],
    })
    .expect("accepted");
}

fn last_cost_request(h: &H) -> (u64, action_pool::pool::Targets) {
    h.log
        .iter()
        .rev()
        .find_map(|o| match o {
            Output::RequestCosts { request, targets } => Some((*request, targets.clone())),
            _ => None,
        })
        .expect("costs were asked")
}

#[test]
fn s5_2_the_resource_moving_reselects_when_idle() {
    let mut h = H::new();
    h.auto_resource = false;
    let a = h.add_action(action_at("Behind a door", 3.0));
    let (request, _) = last_cost_request(&h);
    h.ev(Event::Costs {
        request,
        costs: vec![Cost {
            action: a,
            mean: 0.0,
            variance: 0.0,
            reachable: false,
        }],
    });
    assert_eq!(h.running(), None, "unreachable from here");
    h.ev(Event::ResourceMoved);
    let (again, targets) = last_cost_request(&h);
    assert!(again > request, "asked again after the move");
    assert_eq!(targets.len(), 1);
    h.ev(Event::Costs {
        request: again,
        costs: vec![Cost {
            action: a,
            mean: 2.0,
            variance: 0.1,
            reachable: true,
        }],
    });
    assert_eq!(h.running(), Some((a, Stage::Reserving)));
}

#[test]
fn s5_2_selection_is_explained_with_every_term_and_the_winner() {
    let mut h = H::new();
    h.cmd(Command::PausePool).expect("paused");
    h.add_action(action_at("Near", 1.0));
    h.add_action(Action {
        priority: Some(0.3),
        ..action_at("Far", 20.0)
    });
    h.cmd(Command::ResumePool).expect("resumed");
    let e = h.pool.explanations().last().expect("explained").clone();
    assert_eq!(e.candidates.len(), 2);
    let named = |name: &str| {
        e.candidates
            .iter()
            .find(|c| h.pool.action(c.action).is_some_and(|a| a.def.name == name))
            .expect("a candidate")
            .clone()
    };
    let (near, far) = (named("Near"), named("Far"));
    assert_eq!((near.t_r, far.t_r), (1.0, 20.0));
    assert_eq!(far.p, 0.3);
    assert_eq!(e.winner, Some(near.action));
    let text = h.pool.render_explanation(&e);
    assert!(text.contains("winner: action"), "{text}");
    assert!(text.contains(" Near "), "{text}");
}

#[test]
fn s5_2_the_running_action_is_spared_the_wind_up_so_it_is_not_swapped_for_an_equal_one() {
    let mut h = H::new();
    let a = h.add_action(action_at("A", 0.0));
    h.add_action(action_at("B", 0.0));
    assert_eq!(h.running().map(|r| r.0), Some(a));
    let e = h.pool.explanations().last().expect("explained");
    let running = e
        .candidates
        .iter()
        .find(|c| c.running)
        .expect("A is running");
    let other = e.candidates.iter().find(|c| !c.running).expect("B waits");
    assert_eq!(running.t_w, 0.0);
    assert_eq!(other.t_w, h.pool.config().wind_up.0);
    assert!(running.lambda > other.lambda);
    assert_eq!(h.running().map(|r| r.0), Some(a), "not pre-empted");
}

#[test]
fn s5_2_execution_time_statistics_follow_each_run_with_the_actions_lambda() {
    let mut h = H::new();
    h.add_action(Action {
        lambda: Some(0.5),
        time: Some(TimeEstimate {
            mean: 2.0,
            variance: 0.0,
        }),
        ..action("Work")
    });
    h.finish_plan(PlanOutcome::Succeeded, 4.0);
    let s = h.pool.kind_stats("Work.xml").expect("stats");
    assert_eq!(s.time.mean, 3.0);
    assert_eq!(s.time.runs, 1);
    assert_eq!(s.chosen, 1);
}

#[test]
fn s5_2_t_ave_follows_measured_context_switches() {
    let mut h = H::new();
    h.auto_resource = false;
    let before = h.pool.t_ave();
    h.add_action(action_at("A", 3.0));
    // Answer the cost, then let the reservation take 20 s.
    let (request, targets) = h
        .log
        .iter()
        .find_map(|o| match o {
            Output::RequestCosts { request, targets } => Some((*request, targets.clone())),
            _ => None,
        })
        .expect("costs asked");
    h.ev(Event::Costs {
        request,
        costs: vec![Cost {
            action: targets[0].0,
            mean: 3.0,
            variance: 0.0,
            reachable: true,
        }],
    });
    h.now += 20.0;
    let a = h.running().expect("reserving").0;
    h.ev(Event::Reserved {
        action: a,
        ok: true,
        message: String::new(),
    });
    let w = h.pool.config().t_ave_lambda;
    assert!((h.pool.t_ave() - (before + w * (20.0 - before))).abs() < 1e-9);
}

#[test]
fn s5_2_actions_inherit_their_tasks_priority_and_the_first_executed_raises_it() {
    let mut h = H::new();
    let t = task(
        "focus",
        0.4,
        vec![
            entry("A.xml", 0, false, false),
            entry("B.xml", 1, false, false),
        ],
    );
    let ids = h.add_task(t, &[("A.xml", action("A")), ("B.xml", action("B"))]);
    let task = h.pool.task(ids[0]).expect("task").clone();
    assert!(task.focus_raised);
    assert!((task.priority - (0.4 + h.pool.config().focus_raise)).abs() < 1e-12);
    let waiting = h
        .pool
        .actions()
        .find(|a| Some(a.id) != h.running().map(|r| r.0))
        .expect("the other Action")
        .clone();
    assert!((h.pool.effective_priority(&waiting, h.now) - task.priority).abs() < 1e-12);
    // Raised once per Task, not per Action.
    h.complete();
    assert!((h.pool.task(ids[0]).expect("task").priority - task.priority).abs() < 1e-12);
}

/// §5.2: a periodic Task's focus raise belongs to one round: when it replays, its priority is
/// its own again until its first Action of the new round executes, which raises it once more.
#[test]
fn s5_2_a_replayed_task_loses_its_focus_raise_until_it_executes_again() {
    let mut h = H::with(PoolConfig {
        focus_raise: 0.3,
        ..PoolConfig::default()
    });
    let mut t = task("again", 0.2, vec![entry("A.xml", 0, false, true)]);
    t.replay = true;
    let ids = h.add_task(t, &[("A.xml", action("A"))]);
    let p = |h: &H| h.pool.task(ids[0]).expect("task").priority;
    assert!((p(&h) - 0.5).abs() < 1e-12, "raised: {}", p(&h));
    h.cmd(Command::PausePool).expect("paused");
    assert_eq!(h.complete(), "A");
    assert_eq!(h.running(), None, "the pool is paused");
    assert!(!h.pool.task(ids[0]).expect("task").focus_raised);
    assert!((p(&h) - 0.2).abs() < 1e-12, "its own again: {}", p(&h));
    let waiting = h.pool.actions().next().expect("A again").clone();
    assert!((h.pool.effective_priority(&waiting, h.now) - 0.2).abs() < 1e-12);
    h.cmd(Command::ResumePool).expect("resumed");
    assert_eq!(h.running_name().as_deref(), Some("A"));
    assert!((p(&h) - 0.5).abs() < 1e-12, "raised once more: {}", p(&h));
}

#[test]
fn s5_2_waiting_raises_priority_when_aging_is_on() {
    let mut h = H::with(PoolConfig {
        aging_per_s: 0.01,
        ..PoolConfig::default()
    });
    h.cmd(Command::PausePool).expect("paused");
    let id = h.add_action(action("Old"));
    h.now += 50.0;
    let a = h.pool.action(id).expect("in pool").clone();
    assert!((h.pool.effective_priority(&a, h.now) - 0.5).abs() < 1e-9);
}

#[test]
fn s5_2_placeholder_actions_are_never_selected_and_end_only_by_removal() {
    let mut h = H::new();
    let id = h.add_action(Action {
        placeholder: true,
        plan: None,
        ..action("Hold")
    });
    assert_eq!(h.running(), None);
    h.ev(Event::Tick);
    assert_eq!(h.running(), None);
    assert!(h.pool.action(id).is_some());
    h.cmd(Command::RemoveAction(id)).expect("removed");
    assert!(h.pool.action(id).is_none());
}

/// Fig. 7.15: "greet humans" holds its Task open with a placeholder whose ELs watch for people.
/// A placeholder is never selected, so its ELstart runs when it enters the pool.
#[test]
fn s5_2_a_placeholder_starts_its_els_when_it_enters_the_pool() {
    let mut h = H::new();
    let id = h.add_action(Action {
        placeholder: true,
        plan: None,
        el_start: vec![el_add(10)],
        ..action("Watch")
    });
    assert_eq!(h.running(), None);
    let started = h.log.iter().any(|o| {
        matches!(o, Output::ElOps { action, phase: ElPhase::Start, ops, .. }
            if *action == id && ops.len() == 1)
    });
    assert!(started, "{:?}", h.log);
    // Once: a later event does not start them again.
    let mark = h.log.len();
    h.ev(Event::Tick);
    assert!(
        !h.log[mark..]
            .iter()
            .any(|o| matches!(o, Output::ElOps { .. }))
    );
}

// ------------------------------------------------------------------------- §5.6 Tasks

#[test]
fn s5_6_the_next_set_is_added_only_when_every_action_of_the_set_is_done() {
    let mut h = H::new();
    let t = task(
        "sets",
        0.5,
        vec![
            entry("A.xml", 0, false, false),
            entry("B.xml", 1, true, false),
            entry("C.xml", 2, false, true),
        ],
    );
    h.add_task(
        t,
        &[
            ("A.xml", action("A")),
            ("B.xml", action("B")),
            ("C.xml", action("C")),
        ],
    );
    let mut names = h.names_in_pool();
    names.sort();
    assert_eq!(names, vec!["A", "B"]);
    h.complete();
    assert!(!h.names_in_pool().contains(&"C".to_string()));
    h.complete();
    assert_eq!(h.names_in_pool(), vec!["C"]);
}

#[test]
fn s5_6_executing_one_alternative_removes_the_others() {
    let mut h = H::new();
    // [A0 ∧ (A1 ∨ A2)]: A1 is nearer, so it runs and A2 goes.
    let t = task(
        "or",
        0.5,
        vec![
            entry("A0.xml", 0, false, false),
            entry("A1.xml", 1, false, false),
            entry("A2.xml", 1, false, false),
        ],
    );
    h.at = 0.0;
    h.add_task(
        t,
        &[
            ("A0.xml", action_at("A0", 50.0)),
            ("A1.xml", action_at("A1", 1.0)),
            ("A2.xml", action_at("A2", 30.0)),
        ],
    );
    assert_eq!(h.running_name().as_deref(), Some("A1"));
    h.complete();
    assert_eq!(h.names_in_pool(), vec!["A0"]);
}

#[test]
fn s5_6_an_episodic_task_ends_with_its_els_when_its_last_set_is_done() {
    let mut h = H::new();
    let ids = h.add_task(
        task("ep", 0.5, vec![entry("A.xml", 0, false, true)]),
        &[("A.xml", action("A"))],
    );
    let mark = h.log.len();
    h.complete();
    assert!(h.pool.task(ids[0]).is_none());
    assert!(
        h.outputs_since(mark)
            .contains(&Output::StopTaskEls { task: ids[0] })
    );
    assert!(h.outputs_since(mark).contains(&Output::TaskEnded {
        task: ids[0],
        outcome: TaskOutcome::Completed { failed: 0 }
    }));
}

#[test]
fn s5_6_a_permanent_task_stays_with_its_els() {
    let mut h = H::new();
    let mut t = task("perm", 0.5, vec![entry("A.xml", 0, false, true)]);
    t.permanent = true;
    let ids = h.add_task(t, &[("A.xml", action("A"))]);
    h.complete();
    let task = h.pool.task(ids[0]).expect("stays");
    assert!(task.finished_sets);
    assert!(!h.log.contains(&Output::StopTaskEls { task: ids[0] }));
}

#[test]
fn s5_6_a_replayed_task_starts_again_from_its_first_set() {
    let mut h = H::new();
    let mut t = task(
        "again",
        0.2,
        vec![
            entry("A.xml", 0, true, false),
            entry("B.xml", 1, false, true),
        ],
    );
    t.replay = true;
    h.add_task(t, &[("A.xml", action("A")), ("B.xml", action("B"))]);
    let order: Vec<String> = (0..5).map(|_| h.complete()).collect();
    assert_eq!(order, ["A", "B", "A", "B", "A"]);
}

#[test]
fn s5_7_1_several_instances_of_one_task_get_unique_ids() {
    let mut h = H::new();
    h.cmd(Command::PausePool).expect("paused");
    let ids = h.add_task_n(
        task("t", 0.5, vec![entry("A.xml", 0, false, true)]),
        &[("A.xml", action("A"))],
        3,
    );
    assert_eq!(ids.len(), 3);
    let mut unique = ids.clone();
    unique.dedup();
    assert_eq!(unique.len(), 3);
    assert_eq!(h.pool.actions().count(), 3);
    let tasks: Vec<u64> = h.pool.actions().map(|a| a.task).collect();
    assert_eq!(tasks, ids);
}

#[test]
fn s5_7_1_a_lone_action_gets_a_placeholder_task() {
    let mut h = H::new();
    let id = h.add_action(action("Lone"));
    let a = h.pool.action(id).expect("in pool").clone();
    let t = h.pool.task(a.task).expect("its Task");
    assert!(t.placeholder);
    assert_eq!(t.def.name, "Lone");
    h.complete();
    assert!(h.pool.task(a.task).is_none(), "ends with its Action");
}

#[test]
fn s5_7_1_a_refused_task_changes_nothing() {
    let mut h = H::new();
    let mut t = task("needs", 0.5, vec![entry("A.xml", 0, false, true)]);
    t.targets.push(tasks::model::Target {
        id: None,
        name: Some("segment".into()),
        description: None,
    });
    let before = h.pool.tasks().count();
    let err = h
        .cmd(Command::AddTask {
            file: "needs.xml".into(),
            task: t,
            actions: [("A.xml".to_string(), action("A"))].into(),
            instances: 1,
            priority: None,
            params: vec![],
            targets: vec![],
        })
        .expect_err("refused");
    assert!(err.contains("segment"), "{err}");
    assert_eq!(h.pool.tasks().count(), before);
    assert!(!h.log.contains(&Output::Persist));
}

#[test]
fn s5_7_a_repeated_command_id_is_not_applied_twice() {
    let mut h = H::new();
    h.cmd(Command::PausePool).expect("paused");
    let meta = CommandMeta {
        sender: "apctl".into(),
        id: 99,
    };
    let add = add_alone(action("A"));
    let first = h.ev(Event::Command(meta.clone(), add.clone()));
    let out = h.ev(Event::Command(meta, add));
    let ids = |out: &[Output], dup: bool| {
        out.iter().find_map(|o| match o {
            Output::Reply {
                result: Ok(ids),
                duplicate,
                ..
            } if *duplicate == dup => Some(ids.clone()),
            _ => None,
        })
    };
    // A sender retrying after a lost reply gets the same answer, and nothing is applied twice.
    // The Action made, and the placeholder Task it is in.
    assert!(ids(&first, false).is_some_and(|v| v.len() == 2));
    assert_eq!(ids(&out, true), ids(&first, false));
    assert_eq!(h.pool.actions().count(), 1);
}

#[test]
fn s5_7_the_state_is_persisted_before_a_command_is_answered() {
    let mut h = H::new();
    let meta = CommandMeta {
        sender: "apctl".into(),
        id: 5,
    };
    let out = h.ev(Event::Command(meta, Command::PausePool));
    let persist = out
        .iter()
        .position(|o| *o == Output::Persist)
        .expect("persisted");
    let reply = out
        .iter()
        .position(|o| matches!(o, Output::Reply { .. }))
        .expect("answered");
    assert!(persist < reply);
}

// ------------------------------------------------------------------------- §5.6.1 remote Actions

fn remote(mode: RemoteMode) -> Action {
    Action {
        remote: Some(RemoteSpec {
            pool: "ptu".into(),
            filename: "Shoot.xml".into(),
            mode,
        }),
        plan: None,
        ..action("Ask")
    }
}

fn sent_origin(h: &H) -> Origin {
    h.log
        .iter()
        .find_map(|o| match o {
            Output::SendRemote { origin, .. } => Some(origin.clone()),
            _ => None,
        })
        .expect("a remote Action was sent")
}

#[test]
fn s5_6_1_an_unmonitored_remote_action_is_sent_and_forgotten() {
    let mut h = H::new();
    let ids = h.add_task(
        task(
            "t",
            0.5,
            vec![
                entry("Ask.xml", 0, true, false),
                entry("Next.xml", 1, false, true),
            ],
        ),
        &[
            ("Ask.xml", remote(RemoteMode::Unmonitored)),
            ("Next.xml", action("Next")),
        ],
    );
    assert_eq!(sent_origin(&h).mode, RemoteMode::Unmonitored);
    // The Task went on at once.
    assert_eq!(h.running_name().as_deref(), Some("Next"));
    h.cmd(Command::RemoveTask(ids[0])).expect("removed");
    assert!(
        !h.log
            .iter()
            .any(|o| matches!(o, Output::RemoveRemote { .. })),
        "stays in the remote pool"
    );
}

#[test]
fn s5_6_1_a_monitored_remote_action_holds_the_task_until_it_ran() {
    let mut h = H::new();
    h.add_task(
        task(
            "t",
            0.5,
            vec![
                entry("Ask.xml", 0, true, false),
                entry("Next.xml", 1, false, true),
            ],
        ),
        &[
            ("Ask.xml", remote(RemoteMode::Monitored)),
            ("Next.xml", action("Next")),
        ],
    );
    let origin = sent_origin(&h);
    assert_eq!(h.running(), None, "the Resource is free meanwhile");
    assert_eq!(h.names_in_pool(), vec!["Ask"], "a placeholder waits");
    h.ev(Event::Remote {
        action: origin.action,
        notice: RemoteNotice::Done,
    });
    assert_eq!(h.running_name().as_deref(), Some("Next"));
}

#[test]
fn s5_6_1_removing_a_monitored_placeholder_removes_the_remote_action() {
    let mut h = H::new();
    h.add_task(
        task("t", 0.5, vec![entry("Ask.xml", 0, false, true)]),
        &[("Ask.xml", remote(RemoteMode::Monitored))],
    );
    let origin = sent_origin(&h);
    h.cmd(Command::RemoveAction(origin.action))
        .expect("removed");
    assert!(removed_remote(&h.log, "ptu", &origin));
}

#[test]
fn s5_6_1_a_mutual_origin_keeps_its_resource_until_both_ran() {
    let mut h = H::new();
    h.add_task(
        task("t", 0.5, vec![entry("Ask.xml", 0, false, true)]),
        &[("Ask.xml", remote(RemoteMode::Mutual))],
    );
    let origin = sent_origin(&h);
    assert_eq!(h.running(), Some((origin.action, Stage::MutualHold)));
    h.add_action(action("Other"));
    assert_eq!(
        h.running(),
        Some((origin.action, Stage::MutualHold)),
        "not interruptible while held"
    );
    h.ev(Event::Remote {
        action: origin.action,
        notice: RemoteNotice::Done,
    });
    assert_eq!(h.running_name().as_deref(), Some("Other"));
}

#[test]
fn s5_6_1_an_interrupted_mutual_action_restarts_its_origin_without_sending_again() {
    let mut h = H::new();
    h.add_task(
        task("t", 0.5, vec![entry("Ask.xml", 0, false, true)]),
        &[("Ask.xml", remote(RemoteMode::Mutual))],
    );
    let origin = sent_origin(&h);
    h.ev(Event::Remote {
        action: origin.action,
        notice: RemoteNotice::Interrupted,
    });
    // Restarted from its reservation and holding again, the remote one still pending over there.
    assert_eq!(h.running(), Some((origin.action, Stage::MutualHold)));
    assert_eq!(h.pool.action(origin.action).expect("origin").undone, 1);
    let sends = h
        .log
        .iter()
        .filter(|o| matches!(o, Output::SendRemote { .. }))
        .count();
    assert_eq!(sends, 1);
}

#[test]
fn s5_6_1_removing_a_mutual_origin_removes_the_remote_action() {
    let mut h = H::new();
    let ids = h.add_task(
        task("t", 0.5, vec![entry("Ask.xml", 0, false, true)]),
        &[("Ask.xml", remote(RemoteMode::Mutual))],
    );
    let origin = sent_origin(&h);
    h.cmd(Command::RemoveTask(ids[0])).expect("removed");
    assert!(removed_remote(&h.log, "ptu", &origin));
    assert_eq!(h.running(), None);
}

#[test]
fn s5_6_1_the_remote_pool_reports_start_interruption_and_end_to_the_origin() {
    let mut h = H::new();
    let origin = Origin {
        pool: "base".into(),
        task: 7,
        action: 70,
        mode: RemoteMode::Monitored,
    };
    h.cmd(Command::AddRemoteAction {
        file: "Shoot.xml".into(),
        action: action("Shoot"),
        origin: origin.clone(),
        params: vec![],
        event_object: None,
    })
    .expect("accepted");
    assert!(notified(&h.log, &origin, RemoteNotice::Started));
    // A more important Action pre-empts it: interrupted, treated like any other Action here.
    h.add_action(Action {
        priority: Some(5.0),
        ..action("Urgent")
    });
    h.finish_plan(PlanOutcome::Aborted, 0.1);
    assert!(notified(&h.log, &origin, RemoteNotice::Interrupted));
    assert_eq!(h.complete(), "Urgent");
    assert_eq!(h.complete(), "Shoot");
    assert!(notified(&h.log, &origin, RemoteNotice::Done));
}

#[test]
fn s5_6_1_the_origin_removing_its_remote_action_removes_it_here() {
    let mut h = H::new();
    h.cmd(Command::PausePool).expect("paused");
    let origin = Origin {
        pool: "base".into(),
        task: 7,
        action: 70,
        mode: RemoteMode::Monitored,
    };
    h.cmd(Command::AddRemoteAction {
        file: "Shoot.xml".into(),
        action: action("Shoot"),
        origin: origin.clone(),
        params: vec![],
        event_object: None,
    })
    .expect("accepted");
    h.cmd(Command::RemoveRemoteAction { origin })
        .expect("removed");
    assert_eq!(h.pool.actions().count(), 0);
}

fn sends(h: &H) -> usize {
    h.log
        .iter()
        .filter(|o| matches!(o, Output::SendRemote { .. }))
        .count()
}

fn el_final_of(log: &[Output], action: u64) -> bool {
    log.iter().any(
        |o| matches!(o, Output::ElOps { action: a, phase: ElPhase::Final, .. } if *a == action),
    )
}

/// §5.6.1: a mutual Action interrupted over there restarts its origin here; when a more
/// important Action takes the Resource meanwhile and the remote one then runs to its end, the
/// origin is executed — it does not wait in the pool to hold for an answer that already came.
#[test]
fn s5_6_1_a_mutual_remote_done_while_its_origin_waits_executes_the_origin() {
    let mut h = H::new();
    let ids = h.add_task(
        task("t", 0.5, vec![entry("Ask.xml", 0, false, true)]),
        &[(
            "Ask.xml",
            Action {
                el_final: vec![el_add(9)],
                ..remote(RemoteMode::Mutual)
            },
        )],
    );
    let origin = sent_origin(&h);
    h.add_action(Action {
        priority: Some(5.0),
        ..action("Urgent")
    });
    h.ev(Event::Remote {
        action: origin.action,
        notice: RemoteNotice::Interrupted,
    });
    assert_eq!(h.running_name().as_deref(), Some("Urgent"));
    let mark = h.log.len();
    h.ev(Event::Remote {
        action: origin.action,
        notice: RemoteNotice::Done,
    });
    assert!(
        h.pool.action(origin.action).is_none(),
        "the origin is executed"
    );
    assert!(
        el_final_of(h.outputs_since(mark), origin.action),
        "with its ELfinal"
    );
    assert!(h.pool.task(ids[0]).is_none(), "and its Task ended");
    assert_eq!(h.complete(), "Urgent");
    assert_eq!(h.running(), None, "nothing holds for an answer that came");
    assert_eq!(sends(&h), 1);
}

/// §5.6.1: the remote Action's Done can also come while the origin, selected again after an
/// interruption, is still on its way back to holding (here: reserving): it is executed then.
#[test]
fn s5_6_1_a_mutual_remote_done_while_its_origin_reserves_again_executes_the_origin() {
    let mut h = H::new();
    h.add_task(
        task("t", 0.5, vec![entry("Ask.xml", 0, false, true)]),
        &[(
            "Ask.xml",
            Action {
                location: Some(vec![3.0, 0.0, 0.0]),
                ..remote(RemoteMode::Mutual)
            },
        )],
    );
    let origin = sent_origin(&h);
    h.auto_resource = false;
    h.at = 0.0;
    h.ev(Event::Remote {
        action: origin.action,
        notice: RemoteNotice::Interrupted,
    });
    let request = h
        .log
        .iter()
        .rev()
        .find_map(|o| match o {
            Output::RequestCosts { request, .. } => Some(*request),
            _ => None,
        })
        .expect("costs asked");
    h.ev(Event::Costs {
        request,
        costs: vec![Cost {
            action: origin.action,
            mean: 3.0,
            variance: 0.0,
            reachable: true,
        }],
    });
    assert_eq!(h.running(), Some((origin.action, Stage::Reserving)));
    let mark = h.log.len();
    h.ev(Event::Remote {
        action: origin.action,
        notice: RemoteNotice::Done,
    });
    assert!(
        h.outputs_since(mark)
            .iter()
            .any(|o| matches!(o, Output::HaltReservation { action } if *action == origin.action)),
        "the reservation is halted"
    );
    assert!(
        h.pool.action(origin.action).is_none(),
        "the origin is executed"
    );
    assert_eq!(h.running(), None);
}

/// §5.6.1, §5.7.2: a mutual Action uses both Resources at once, so pausing its origin's Task
/// or its pool while the origin holds lets the Resource go and removes the remote Action; a Done
/// for the withdrawn Action changes nothing, and on resuming the origin sends it anew.
#[test]
fn s5_6_1_pausing_a_holding_mutual_origin_withdraws_the_remote_action() {
    for pause_pool in [false, true] {
        let mut h = H::new();
        let ids = h.add_task(
            task("t", 0.5, vec![entry("Ask.xml", 0, false, true)]),
            &[("Ask.xml", remote(RemoteMode::Mutual))],
        );
        let origin = sent_origin(&h);
        assert_eq!(h.running(), Some((origin.action, Stage::MutualHold)));
        let (pause, resume) = if pause_pool {
            (Command::PausePool, Command::ResumePool)
        } else {
            (Command::PauseTask(ids[0]), Command::ResumeTask(ids[0]))
        };
        h.cmd(pause).expect("paused");
        assert!(
            removed_remote(&h.log, "ptu", &origin),
            "pool paused: {pause_pool}"
        );
        assert_eq!(h.running(), None, "pool paused: {pause_pool}");
        h.ev(Event::Remote {
            action: origin.action,
            notice: RemoteNotice::Done,
        });
        assert!(
            h.pool.action(origin.action).is_some(),
            "a stale Done is ignored"
        );
        h.cmd(resume).expect("resumed");
        assert_eq!(h.running(), Some((origin.action, Stage::MutualHold)));
        assert_eq!(sends(&h), 2, "sent anew; pool paused: {pause_pool}");
    }
}

/// Table 5.1, §5.6: a monitored remote Action that ran executes its placeholder like any other
/// Action: the placeholder's ELfinal is carried out and its or-alternatives leave with it.
#[test]
fn s5_6_1_a_monitored_remote_action_done_runs_elfinal_and_removes_the_alternatives() {
    let mut h = H::new();
    h.auto_resource = false;
    let ids = h.add_task(
        task(
            "t",
            0.5,
            vec![
                entry("Ask.xml", 0, false, false),
                entry("Alt.xml", 0, true, false),
                entry("Next.xml", 1, false, true),
            ],
        ),
        &[
            (
                "Ask.xml",
                Action {
                    el_final: vec![el_add(4)],
                    ..remote(RemoteMode::Monitored)
                },
            ),
            ("Alt.xml", action_at("Alt", 10.0)),
            ("Next.xml", action("Next")),
        ],
    );
    // Only the alternative needs the Resource; it cannot get there now, so the placeholder wins.
    let request = h
        .log
        .iter()
        .find_map(|o| match o {
            Output::RequestCosts { request, .. } => Some(*request),
            _ => None,
        })
        .expect("costs asked");
    let alt = h
        .pool
        .actions()
        .find(|a| a.def.name == "Alt")
        .expect("Alt")
        .id;
    h.ev(Event::Costs {
        request,
        costs: vec![Cost {
            action: alt,
            mean: 0.0,
            variance: 0.0,
            reachable: false,
        }],
    });
    let origin = sent_origin(&h);
    assert_eq!(h.running(), None);
    let mark = h.log.len();
    h.ev(Event::Remote {
        action: origin.action,
        notice: RemoteNotice::Done,
    });
    assert!(
        el_final_of(h.outputs_since(mark), origin.action),
        "ELfinal ran"
    );
    assert!(
        h.pool
            .wanted_els()
            .any(|e| e.el_id == 4 && e.task == ids[0]),
        "the EL its ELfinal adds is wanted"
    );
    assert!(h.pool.action(alt).is_none(), "the alternative left with it");
    assert_eq!(h.names_in_pool(), vec!["Next"], "the Task moved on");
}

// ------------------------------------------------------------------------- §5.7.2 pausing

fn el_added(h: &mut H, name: &str, from: (&str, u64)) -> (u64, u64) {
    let ids = h
        .cmd(Command::AddAction {
            file: format!("{name}.xml"),
            action: action(name),
            task: None,
            join_set: false,
            priority: None,
            params: vec![],
            event_object: Some(42),
            location: None,
            from_task: Some((from.0.to_string(), from.1)),
        })
        .expect("accepted");
    (ids[0], ids[1])
}

fn origin_task(h: &mut H, task: u64, notice: TaskNotice) -> Vec<u64> {
    h.cmd(Command::OriginTask {
        pool: "base".into(),
        task,
        notice,
    })
    .expect("taken")
}

/// §5.7.2: "If the ELs add some Actions to the pool, they are also omitted in the selection" —
/// also when the EL's Task is in another pool: an Action an EL of a paused Task adds here waits
/// paused, and runs once that Task is resumed.
#[test]
fn s5_7_2_an_action_an_el_of_a_paused_task_adds_to_another_pool_waits_for_its_resume() {
    let mut h = H::with(PoolConfig {
        resource: "ptu".into(),
        ..PoolConfig::default()
    });
    origin_task(&mut h, 7, TaskNotice::Paused);
    let (a, t) = el_added(&mut h, "Track", ("base", 7));
    assert_eq!(h.running(), None, "its Task is paused");
    let task = h.pool.task(t).expect("its placeholder Task");
    assert!(task.paused);
    assert_eq!(task.origin, Some(("base".to_string(), 7)));
    // Another Task's pause is not this one's.
    origin_task(&mut h, 8, TaskNotice::Resumed);
    assert_eq!(h.running(), None);
    assert_eq!(origin_task(&mut h, 7, TaskNotice::Resumed), vec![t]);
    assert_eq!(h.running(), Some((a, Stage::Plan)));
}

/// §5.7.2, §5.7.3: an Action an EL added here before its Task was paused is paused with it
/// (aborted when running, put back undone) and resumed with it; removing the Task removes it.
#[test]
fn s5_7_2_actions_an_el_added_follow_their_tasks_pause_resume_and_removal() {
    let mut h = H::with(PoolConfig {
        resource: "ptu".into(),
        ..PoolConfig::default()
    });
    let (a, t) = el_added(&mut h, "Track", ("base", 7));
    assert_eq!(h.running(), Some((a, Stage::Plan)));
    origin_task(&mut h, 7, TaskNotice::Paused);
    h.finish_plan(PlanOutcome::Aborted, 0.1);
    assert_eq!(h.running(), None, "paused with its Task");
    assert_eq!(h.pool.action(a).expect("still here").undone, 1);
    origin_task(&mut h, 7, TaskNotice::Resumed);
    assert_eq!(h.running(), Some((a, Stage::Plan)));
    assert_eq!(origin_task(&mut h, 7, TaskNotice::Removed), vec![t]);
    h.finish_plan(PlanOutcome::Aborted, 0.1);
    assert!(h.pool.task(t).is_none());
    assert_eq!(h.pool.actions().count(), 0);
}

/// The origin's side: pausing, resuming or removing a Task tells every other pool, reliably
/// (kept in the outbox, so in the state file, until the other pool answers).
#[test]
fn s5_7_2_a_pool_tells_the_others_when_it_pauses_resumes_or_removes_a_task() {
    let mut h = H::with(PoolConfig {
        other_pools: vec!["ptu".into()],
        ..PoolConfig::default()
    });
    h.cmd(Command::PausePool).expect("paused");
    let ids = h.add_task(
        task("t", 0.5, vec![entry("A.xml", 0, false, true)]),
        &[("A.xml", action("A"))],
    );
    let told = |h: &H| -> Vec<(String, u64, TaskNotice)> {
        h.log
            .iter()
            .filter_map(|o| match o {
                Output::TellPool {
                    pool, task, notice, ..
                } => Some((pool.clone(), *task, *notice)),
                _ => None,
            })
            .collect()
    };
    assert!(told(&h).is_empty(), "adding tells nobody");
    h.cmd(Command::PauseTask(ids[0])).expect("paused");
    h.cmd(Command::ResumeTask(ids[0])).expect("resumed");
    h.cmd(Command::RemoveTask(ids[0])).expect("removed");
    let ptu = |n| ("ptu".to_string(), ids[0], n);
    assert_eq!(
        told(&h),
        vec![
            ptu(TaskNotice::Paused),
            ptu(TaskNotice::Resumed),
            ptu(TaskNotice::Removed)
        ]
    );
    assert_eq!(h.pool.outbox().count(), 3, "until the ptu pool answers");
}

fn busy_task(h: &mut H, action: Action) -> u64 {
    h.add_task(
        task("busy", 0.5, vec![entry("A.xml", 0, false, true)]),
        &[("A.xml", action)],
    )[0]
}

#[test]
fn s5_7_2_pausing_during_the_reservation_halts_it() {
    let mut h = H::new();
    h.auto_resource = false;
    let t = busy_task(&mut h, action_at("A", 4.0));
    let (request, targets) = h
        .log
        .iter()
        .find_map(|o| match o {
            Output::RequestCosts { request, targets } => Some((*request, targets.clone())),
            _ => None,
        })
        .expect("asked");
    h.ev(Event::Costs {
        request,
        costs: vec![Cost {
            action: targets[0].0,
            mean: 4.0,
            variance: 0.0,
            reachable: true,
        }],
    });
    let a = h.running().expect("reserving").0;
    h.cmd(Command::PauseTask(t)).expect("paused");
    assert!(h.log.contains(&Output::HaltReservation { action: a }));
    assert_eq!(h.running(), None);
    assert_eq!(h.pool.action(a).expect("still there").undone, 1);
}

#[test]
fn s5_7_2_pausing_during_elstart_takes_effect_after_it_and_reverses_it() {
    let mut h = H::new();
    let t = busy_task(
        &mut h,
        Action {
            el_start: vec![el_add(3)],
            ..action("A")
        },
    );
    let (a, stage) = h.running().expect("running");
    assert_eq!(stage, Stage::ElStart);
    h.cmd(Command::PauseTask(t)).expect("paused");
    assert_eq!(h.running(), Some((a, Stage::ElStart)), "ELstart blocks");
    let mark = h.log.len();
    h.ev(Event::ElOpsDone { action: a });
    let reversed = h.outputs_since(mark).iter().any(|o| {
        matches!(o, Output::ElOps { phase: ElPhase::Reverse, ops, .. }
            if matches!(ops.as_slice(), [ElOp::Remove(rm)] if rm.el_id == Some(3) && rm.action_id == Some(a)))
    });
    assert!(reversed);
    assert!(
        !h.outputs_since(mark)
            .iter()
            .any(|o| matches!(o, Output::RunPlan { .. }))
    );
    assert_eq!(h.running(), None);
}

#[test]
fn s5_7_2_pausing_during_the_aplan_aborts_it_and_the_action_is_undone() {
    let mut h = H::new();
    let t = busy_task(
        &mut h,
        Action {
            el_start: vec![el_add(3)],
            ..action("A")
        },
    );
    let a = h.running().expect("running").0;
    h.ev(Event::ElOpsDone { action: a });
    let run = h.run_id();
    h.cmd(Command::PauseTask(t)).expect("paused");
    assert!(h.log.contains(&Output::AbortPlan { run }));
    assert!(
        h.running().is_some(),
        "the Resource is busy until the cancel routine ran"
    );
    h.finish_plan(PlanOutcome::Aborted, 0.2);
    assert_eq!(h.running(), None);
    assert!(h.log.iter().any(|o| matches!(
        o,
        Output::ElOps {
            phase: ElPhase::Reverse,
            ..
        }
    )));
    // Paused Task: not selected again until resumed, then from its reservation.
    h.ev(Event::Tick);
    assert_eq!(h.running(), None);
    h.cmd(Command::ResumeTask(t)).expect("resumed");
    assert_eq!(h.running(), Some((a, Stage::ElStart)));
}

#[test]
fn s5_7_2_pausing_in_the_window_after_the_aplan_lets_the_action_complete() {
    let mut h = H::new();
    let t = busy_task(
        &mut h,
        Action {
            el_final: vec![el_add(4)],
            ..action("A")
        },
    );
    h.finish_plan(PlanOutcome::Succeeded, 1.0);
    let a = h.running().expect("ELfinal").0;
    assert_eq!(h.running(), Some((a, Stage::ElFinal)));
    h.cmd(Command::PauseTask(t)).expect("paused");
    h.ev(Event::ElOpsDone { action: a });
    assert!(h.pool.action(a).is_none(), "executed");
}

#[test]
fn s5_7_2_pausing_the_pool_pauses_the_aplan_and_selection() {
    let mut h = H::new();
    h.add_action(action("A"));
    let run = h.run_id();
    h.cmd(Command::PausePool).expect("paused");
    assert!(h.log.contains(&Output::PausePlan { run }));
    h.add_action(Action {
        priority: Some(9.0),
        ..action("Urgent")
    });
    assert_eq!(
        h.running_name().as_deref(),
        Some("A"),
        "no selection while paused"
    );
    h.cmd(Command::ResumePool).expect("resumed");
    assert!(h.log.contains(&Output::ContinuePlan { run }));
}

#[test]
fn s5_7_2_a_robot_pause_is_not_lifted_by_resuming_the_pool() {
    let mut h = H::new();
    h.cmd(Command::PauseRobot).expect("paused");
    h.cmd(Command::ResumePool).expect("resumed");
    h.add_action(action("A"));
    assert_eq!(h.running(), None);
    h.cmd(Command::ResumeRobot).expect("resumed");
    assert_eq!(h.running_name().as_deref(), Some("A"));
}

#[test]
fn s5_7_2_els_of_a_paused_task_keep_running_and_what_they_add_waits() {
    let mut h = H::new();
    let ids = h.add_task(
        task("watch", 0.5, vec![entry("W.xml", 0, false, true)]),
        &[(
            "W.xml",
            Action {
                placeholder: true,
                plan: None,
                ..action("W")
            },
        )],
    );
    h.cmd(Command::PauseTask(ids[0])).expect("paused");
    assert!(!h.log.contains(&Output::StopTaskEls { task: ids[0] }));
    // An EL of the Task adds an Action to it: skipped while the Task is paused.
    h.cmd(Command::AddAction {
        file: "Photo.xml".into(),
        action: action("Photo"),
        task: Some(ids[0]),
        join_set: false,
        priority: None,
        params: vec![],
        event_object: None,
        location: None,
        from_task: None,
    })
    .expect("accepted");
    assert_eq!(h.running(), None);
    h.cmd(Command::ResumeTask(ids[0])).expect("resumed");
    assert_eq!(h.running_name().as_deref(), Some("Photo"));
}

// ------------------------------------------------------------------------- §5.7.3, §5.7.4

#[test]
fn s5_7_3_removing_a_task_aborts_its_running_action_and_removes_its_actions_and_els() {
    let mut h = H::new();
    let ids = h.add_task(
        task(
            "t",
            0.5,
            vec![
                entry("A.xml", 0, false, false),
                entry("B.xml", 1, false, true),
            ],
        ),
        &[
            ("A.xml", action_at("A", 1.0)),
            ("B.xml", action_at("B", 2.0)),
        ],
    );
    let run = h.run_id();
    h.cmd(Command::RemoveTask(ids[0])).expect("removed");
    assert!(h.log.contains(&Output::AbortPlan { run }));
    assert!(h.log.contains(&Output::StopTaskEls { task: ids[0] }));
    h.finish_plan(PlanOutcome::Aborted, 0.1);
    assert_eq!(h.pool.actions().count(), 0);
    assert!(h.pool.task(ids[0]).is_none());
    assert_eq!(h.pool.ended_tasks(), &[(ids[0], TaskOutcome::Removed)]);
}

#[test]
fn s5_7_4_an_unrecoverable_error_aborts_the_action() {
    let mut h = H::new();
    let ids = busy_task(&mut h, action("A"));
    h.finish_plan(
        PlanOutcome::Failed {
            recoverable: false,
            message: "camera unplugged".into(),
        },
        0.5,
    );
    assert_eq!(h.pool.actions().count(), 0);
    assert_eq!(
        h.pool.ended_tasks(),
        &[(ids, TaskOutcome::Completed { failed: 1 })]
    );
}

#[test]
fn s5_7_4_a_recoverable_error_pauses_the_action_until_it_is_resumed() {
    let mut h = H::new();
    let t = busy_task(&mut h, action("A"));
    h.finish_plan(
        PlanOutcome::Failed {
            recoverable: true,
            message: "missing parameter sleepTime".into(),
        },
        0.5,
    );
    let a = h.pool.actions().next().expect("kept").clone();
    assert_eq!(a.paused.as_deref(), Some("missing parameter sleepTime"));
    assert_eq!(h.running(), None);
    h.cmd(Command::ResumeTask(t)).expect("resumed");
    assert_eq!(h.running_name().as_deref(), Some("A"));
}

#[test]
fn s5_7_4_a_failed_reservation_pauses_the_action() {
    let mut h = H::new();
    h.auto_resource = false;
    h.add_action(action_at("A", 4.0));
    let (request, targets) = h
        .log
        .iter()
        .find_map(|o| match o {
            Output::RequestCosts { request, targets } => Some((*request, targets.clone())),
            _ => None,
        })
        .expect("asked");
    h.ev(Event::Costs {
        request,
        costs: vec![Cost {
            action: targets[0].0,
            mean: 4.0,
            variance: 0.0,
            reachable: true,
        }],
    });
    let a = h.running().expect("reserving").0;
    h.ev(Event::Reserved {
        action: a,
        ok: false,
        message: "no path".into(),
    });
    assert!(
        h.pool
            .action(a)
            .expect("kept")
            .paused
            .as_deref()
            .is_some_and(|m| m.contains("no path"))
    );
}

// ------------------------------------------------------------------------- §7.2.5 pre-emption

#[test]
fn s7_2_5_a_more_important_action_preempts_and_the_interrupted_one_is_retaken() {
    let mut h = H::new();
    h.add_action(action("Take image"));
    let run = h.run_id();
    let urgent = h.add_action(Action {
        priority: Some(0.9),
        ..action("Track human")
    });
    assert!(h.log.contains(&Output::AbortPlan { run }));
    h.finish_plan(PlanOutcome::Aborted, 0.1);
    assert_eq!(h.running().map(|r| r.0), Some(urgent));
    // "Human too far" removes the tracking; the picture is taken again from its reservation.
    h.cmd(Command::RemoveAction(urgent)).expect("removed");
    h.finish_plan(PlanOutcome::Aborted, 0.1);
    assert_eq!(h.running_name().as_deref(), Some("Take image"));
    let take = h
        .pool
        .action(h.running().expect("running").0)
        .expect("take image");
    assert_eq!(take.undone, 1);
}

/// Pre-empts "Take image" with "Track human"; the abort takes `abort_s` of robot time. Returns
/// whether the pool asked for costs again between the abort and reserving "Track human".
fn asks_again_after_a_preemption(abort_s: f64) -> bool {
    let mut h = H::new();
    h.add_action(action_at("Take image", 2.0));
    let run = h.run_id();
    let urgent = h.add_action(Action {
        priority: Some(0.9),
        ..action_at("Track human", 3.0)
    });
    assert!(h.log.contains(&Output::AbortPlan { run }));
    let mark = h.log.len();
    h.finish_plan(PlanOutcome::Aborted, abort_s);
    assert_eq!(h.running().map(|r| r.0), Some(urgent));
    let since = h.outputs_since(mark);
    let reserve = since
        .iter()
        .position(|o| matches!(o, Output::Reserve { action, .. } if *action == urgent))
        .expect("Track human reserved");
    since[..reserve]
        .iter()
        .any(|o| matches!(o, Output::RequestCosts { .. }))
}

#[test]
fn s7_2_5_a_preemption_reserves_with_the_costs_it_was_decided_on_while_they_are_fresh() {
    assert!(
        !asks_again_after_a_preemption(0.002),
        "an abort of 2 ms: the costs the pre-emption was decided on are used"
    );
    assert!(
        asks_again_after_a_preemption(0.5),
        "an abort of 0.5 s: the Resource may have moved, costs are asked again"
    );
}

#[test]
fn actions_reserving_at_the_robot_itself_need_no_costs() {
    let mut h = H::new();
    h.add_action(Action {
        object: Some(ObjectRef::Id(ROBOT_OBJECT)),
        ..action("Stitch")
    });
    assert!(
        !h.log
            .iter()
            .any(|o| matches!(o, Output::RequestCosts { .. } | Output::Reserve { .. }))
    );
    assert_eq!(h.running_name().as_deref(), Some("Stitch"));
}

#[test]
fn an_action_of_an_event_reserves_at_the_events_object() {
    let mut h = H::new();
    h.cmd(Command::AddAction {
        file: "Track.xml".into(),
        action: Action {
            object: Some(ObjectRef::Target(EVENT_TARGET.into())),
            ..action("Track")
        },
        task: None,
        join_set: false,
        priority: None,
        params: vec![],
        event_object: Some(42),
        location: None,
        from_task: None,
    })
    .expect("accepted");
    assert!(
        h.log
            .iter()
            .any(|o| matches!(o, Output::Reserve { target, .. } if target.object == Some(42)))
    );
}

/// Whether the pool sent `origin`'s pool `notice` about the remote Action that came from it.
fn notified(log: &[Output], origin: &Origin, notice: RemoteNotice) -> bool {
    log.iter().any(|o| {
        matches!(o, Output::NotifyOrigin { origin: got, notice: n, .. } if got == origin && *n == notice)
    })
}

/// Whether the pool told `pool` to remove the remote Action of `origin`.
fn removed_remote(log: &[Output], pool: &str, origin: &Origin) -> bool {
    log.iter().any(|o| {
        matches!(o, Output::RemoveRemote { pool: p, origin: got, .. } if p == pool && got == origin)
    })
}

/// §5.7.4 for an error an EL raises: recoverable, the Action is paused with the error string
/// (the running one aborted and put back undone) until it is restarted; serious, it is aborted
/// and removed, counted as failed in its Task — which then ends.
#[test]
fn s5_7_4_an_el_raised_error_pauses_a_recoverable_action_and_fails_a_serious_one() {
    let mut h = H::new();
    let a = h.add_action(action("Look"));
    assert_eq!(h.running(), Some((a, Stage::Plan)));
    h.cmd(Command::ActionError {
        action: a,
        serious: false,
        message: "the lens is fogged".into(),
    })
    .expect("taken");
    h.finish_plan(PlanOutcome::Aborted, 0.1);
    assert_eq!(h.running(), None);
    let paused = h.pool.action(a).expect("still in the pool");
    assert_eq!(paused.paused.as_deref(), Some("the lens is fogged"));
    assert_eq!(paused.undone, 1);
    h.cmd(Command::RestartAction(a)).expect("restarted");
    assert_eq!(h.running(), Some((a, Stage::Plan)));

    let ids = h.add_task(
        task("t", 0.1, vec![entry("B.xml", 0, false, true)]),
        &[("B.xml", action("B"))],
    );
    let b = h.pool.actions().find(|x| x.task == ids[0]).expect("B").id;
    h.cmd(Command::ActionError {
        action: b,
        serious: true,
        message: "the object is broken".into(),
    })
    .expect("taken");
    assert!(h.pool.action(b).is_none(), "removed");
    assert!(
        h.pool
            .ended_tasks()
            .iter()
            .any(|(t, o)| *t == ids[0] && *o == TaskOutcome::Completed { failed: 1 }),
        "{:?}",
        h.pool.ended_tasks()
    );
    assert!(
        h.cmd(Command::ActionError {
            action: 999,
            serious: true,
            message: String::new(),
        })
        .is_err(),
        "no such Action"
    );
}

/// §5.3, Fig. 6.12: a person adds an EL to a Task and removes it again; the pool wants it
/// running meanwhile (so a restarted event-listener is told of it), nothing waits for it, and
/// what cannot be is refused.
#[test]
fn s5_3_a_person_adds_an_el_to_a_task_and_removes_it() {
    let mut h = H::new();
    h.cmd(Command::PausePool).expect("paused");
    let ids = h.add_task(
        task("t", 0.5, vec![entry("A.xml", 0, false, true)]),
        &[("A.xml", action("A"))],
    );
    let t = ids[0];
    let mark = h.log.len();
    h.cmd(Command::AddEl {
        task: t,
        file: "Watch.xml".into(),
        el_id: 5,
    })
    .expect("added");
    assert!(h.outputs_since(mark).iter().any(|o| matches!(o,
        Output::ElOps { phase: ElPhase::Command, ops, task, .. }
            if *task == t && matches!(&ops[..], [ElOp::Add(a)] if a.el_id == Some(5) && a.action_id == Some(0)))));
    assert!(
        h.pool
            .wanted_els()
            .any(|w| (w.task, w.action, w.el_id) == (t, 0, 5))
    );
    for (task, el_id, why) in [
        (t, 5, "already has an EL 5"),
        (99, 6, "no Task 99"),
        (t, 0, "other than 0"),
    ] {
        let e = h
            .cmd(Command::AddEl {
                task,
                file: "Watch.xml".into(),
                el_id,
            })
            .expect_err("refused");
        assert!(e.contains(why), "{e}");
    }
    h.cmd(Command::RemoveEl { task: t, el_id: 5 })
        .expect("removed");
    assert!(!h.pool.wanted_els().any(|w| w.task == t));
    assert!(
        h.cmd(Command::RemoveEl { task: t, el_id: 5 })
            .expect_err("gone")
            .contains("no EL 5")
    );
}

// ---------------------------------------------------------------------------------------------
// §7.2.1: "Random goto" settles on one of the world's named free places

fn with_places() -> H {
    H::with(PoolConfig {
        places: vec![
            ("desk".into(), [1.0, 0.0, 0.0]),
            ("door".into(), [5.0, 0.0, 0.0]),
            ("window".into(), [9.0, 0.0, 0.0]),
        ],
        ..PoolConfig::default()
    })
}

fn goto_place(spec: &[&str]) -> Action {
    Action {
        place: Some(spec.iter().map(|s| s.to_string()).collect()),
        plan: None,
        ..action("Random goto")
    }
}

/// A lone `GotoPlace.xml` whose `place` is `spec`.
fn add_goto(spec: &[&str]) -> Command {
    Command::AddAction {
        file: "GotoPlace.xml".into(),
        action: goto_place(spec),
        task: None,
        join_set: false,
        priority: None,
        params: vec![],
        event_object: None,
        location: None,
        from_task: None,
    }
}

/// §7.2.1: the Action "selects one of ten predefined free locations … and considers that to be
/// the target location". Entering the pool, an Action whose `place` is `*` or several names
/// settles on one of them at random and reserves there; the reply names it, and the Action keeps
/// it (its definition now names that one place, at its location).
#[test]
fn s7_2_1_an_action_settles_on_one_of_its_places_and_reserves_there() {
    let mut h = with_places();
    h.auto_resource = false;
    let mut seen = std::collections::BTreeSet::new();
    for k in 0..12 {
        let meta = CommandMeta {
            sender: "test".into(),
            id: 100 + k,
        };
        let out = h.ev(Event::Command(meta.clone(), add_goto(&["*"])));
        let (ids, note) = out
            .iter()
            .find_map(|o| match o {
                Output::Reply {
                    meta: m,
                    result: Ok(ids),
                    note,
                    ..
                } if *m == meta => Some((ids.clone(), note.clone())),
                _ => None,
            })
            .expect("accepted");
        let a = h.pool.action(ids[0]).expect("in the pool");
        let place = a.def.place.clone().expect("a place");
        assert_eq!(place.len(), 1, "settled on one: {place:?}");
        let x = match place[0].as_str() {
            "desk" => 1.0,
            "door" => 5.0,
            "window" => 9.0,
            other => panic!("no place {other}"),
        };
        assert_eq!(a.target.location, Some([x, 0.0, 0.0]));
        assert_eq!(note, format!("place {}", place[0]));
        seen.insert(place[0].clone());
    }
    assert!(seen.len() >= 2, "chosen at random: {seen:?}");

    // Among named ones only; a named place alone is that place.
    let id = h.add_action(goto_place(&["door"]));
    assert_eq!(
        h.pool.action(id).and_then(|a| a.target.location),
        Some([5.0, 0.0, 0.0])
    );
}

/// A place the world does not have, or a pool that knows no places, refuses the Action (and a
/// Task holding one) with the reason, and nothing is added.
#[test]
fn s7_2_1_an_unknown_place_is_refused_and_changes_nothing() {
    let mut h = with_places();
    let e = h.cmd(add_goto(&["desk", "attic"])).expect_err("no attic");
    assert!(
        e.contains("no place `attic` (its places: desk, door, window)"),
        "{e}"
    );
    let e = h
        .cmd(Command::AddTask {
            file: "Rounds.xml".into(),
            task: task("Rounds", 0.5, vec![entry("GotoPlace.xml", 0, false, true)]),
            actions: [("GotoPlace.xml".to_string(), goto_place(&["attic"]))].into(),
            instances: 1,
            priority: None,
            params: vec![],
            targets: vec![],
        })
        .expect_err("no attic");
    assert!(e.contains("attic"), "{e}");
    assert_eq!(h.pool.tasks().count(), 0);

    let mut bare = H::new();
    let e = bare.cmd(add_goto(&["*"])).expect_err("no places known");
    assert!(e.contains("start it with --world"), "{e}");
    assert_eq!(bare.pool.actions().count(), 0);
}
