//! The pool's conversations with its peers, driven without any process (ARCHITECTURE.md,
//! "Conversations between services"): every request has a deadline and an outcome when it
//! passes, a peer's new life gets what the pool wants again, a running Action whose executor died
//! is undone and selected again (§5.1.1), and a reply that comes late, twice or from an ended
//! life is ignored and logged, never applied.

use crate::common::*;
use action_pool::driver::{Driver, Out};
use action_pool::links::{ElCommand, HalPhase, In, LinkConfig, Links, PeerNames, Wire};
use action_pool::pool::*;
use ipc_types::ReplyStatus;
use ipc_types::pool::PoolCommandKind;
use peer_protocol::Life;
use tasks::model::*;

const HAL_1: Life = Life::from_raw(0x11);
const HAL_2: Life = Life::from_raw(0x12);
const EXEC_1: Life = Life::from_raw(0x21);
const EXEC_2: Life = Life::from_raw(0x22);
const EL_1: Life = Life::from_raw(0x31);
const EL_2: Life = Life::from_raw(0x32);

/// A base pool and its conversations, driven by hand.
struct T {
    d: Driver,
    now: f64,
    next_cmd: u64,
    /// Everything sent, oldest first.
    sent: Vec<Wire>,
    logs: Vec<String>,
}

impl T {
    fn new() -> Self {
        Self::with(ActionPool::new(PoolConfig::default()))
    }

    fn with(pool: ActionPool) -> Self {
        let links = Links::new(
            Life::from_raw(0xAA),
            PeerNames::of("base", "base-control", &["ptu"]),
            LinkConfig::default(),
        );
        Self::with_driver(Driver::new(pool, links))
    }

    fn with_driver(d: Driver) -> Self {
        let mut t = Self {
            d,
            now: 0.0,
            next_cmd: 1,
            sent: Vec::new(),
            logs: Vec::new(),
        };
        let outs = t.d.start(0.0);
        t.take(outs);
        t
    }

    fn take(&mut self, outs: Vec<Out>) -> Vec<Wire> {
        let mut now = Vec::new();
        for o in outs {
            match o {
                Out::Send(w) => now.push(w),
                Out::Log(m) => self.logs.push(m),
                Out::Status => {}
            }
        }
        self.sent.extend(now.clone());
        now
    }

    fn input(&mut self, i: In) -> Vec<Wire> {
        let outs = self.d.input(i, self.now);
        self.take(outs)
    }

    fn at(&mut self, t: f64) -> Vec<Wire> {
        self.now = t;
        let outs = self.d.tick(t);
        self.take(outs)
    }

    fn add(&mut self, a: Action) -> Vec<Wire> {
        let meta = CommandMeta {
            sender: "test".into(),
            id: self.next_cmd,
        };
        self.next_cmd += 1;
        let outs = self.d.command(
            meta,
            PoolCommandKind::AddAction,
            0,
            Ok(add_alone(a)),
            self.now,
        );
        self.take(outs)
    }

    fn running(&self) -> Option<(ActionId, Stage)> {
        self.d.pool().running().map(|r| (r.action, r.stage))
    }
}

fn costs_asked(w: &[Wire]) -> Vec<(u64, Vec<ActionId>)> {
    w.iter()
        .filter_map(|w| match w {
            Wire::Costs { id, targets } => Some((*id, targets.iter().map(|t| t.0).collect())),
            _ => None,
        })
        .collect()
}

fn reservations(w: &[Wire]) -> Vec<u64> {
    w.iter()
        .filter_map(|w| match w {
            Wire::Reserve { id, .. } => Some(*id),
            _ => None,
        })
        .collect()
}

fn runs(w: &[Wire]) -> Vec<u64> {
    w.iter()
        .filter_map(|w| match w {
            Wire::Run { run, .. } => Some(*run),
            _ => None,
        })
        .collect()
}

fn el_commands(w: &[Wire]) -> Vec<(u64, ElCommand)> {
    w.iter()
        .filter_map(|w| match w {
            Wire::El { id, command } => Some((*id, command.clone())),
            _ => None,
        })
        .collect()
}

fn reachable(ids: &[ActionId]) -> Vec<Cost> {
    ids.iter()
        .map(|a| Cost {
            action: *a,
            mean: 2.0,
            variance: 0.1,
            reachable: true,
        })
        .collect()
}

/// Adds an Action at x = 3 and answers its costs: it is reserving, with reservation `id`.
fn reserving(t: &mut T) -> (ActionId, u64) {
    let out = t.add(action_at("Go", 3.0));
    let (id, actions) = costs_asked(&out).pop().expect("costs asked");
    let out = t.input(In::CostReply {
        life: HAL_1,
        id,
        costs: reachable(&actions),
    });
    let r = reservations(&out).pop().expect("reserving");
    (actions[0], r)
}

/// ... and the reservation reached: the aPlan runs as run `run`.
fn running_plan(t: &mut T) -> (ActionId, u64) {
    let (action, r) = reserving(t);
    let out = t.input(In::HalState {
        life: HAL_1,
        command: r,
        phase: HalPhase::Reached,
        message: String::new(),
    });
    let run = runs(&out).pop().expect("the aPlan asked for");
    t.input(In::ExecStatus { life: EXEC_1, run });
    assert_eq!(t.running(), Some((action, Stage::Plan)));
    (action, run)
}

#[test]
fn a_cost_request_unanswered_is_sent_again_then_given_up_and_asked_again_later() {
    let mut t = T::new();
    let out = t.add(action_at("Go", 3.0));
    let (id, _) = costs_asked(&out).pop().expect("costs asked");
    // The same request again after its first deadline (1 s), with the same id.
    assert_eq!(costs_asked(&t.at(1.0)), [(id, vec![1])]);
    // Sent again after 2 s and 4 s; no answer in 10 s (seen at the deadline after): the Action
    // is no candidate this time (nothing runs) …
    assert_eq!(costs_asked(&t.at(3.0)).len(), 1);
    assert_eq!(costs_asked(&t.at(7.0)).len(), 1);
    assert!(costs_asked(&t.at(11.0)).is_empty());
    assert!(
        t.logs.iter().any(|l| l.contains("no cost estimate")),
        "{:?}",
        t.logs
    );
    assert_eq!(t.running(), None);
    // … and the costs are asked again a while later.
    let again = costs_asked(&t.at(16.0));
    assert_eq!(again.len(), 1, "{again:?}");
    assert_ne!(again[0].0, id, "a new request");
    // A late answer to the one given up changes nothing.
    t.input(In::CostReply {
        life: HAL_1,
        id,
        costs: reachable(&[1]),
    });
    assert_eq!(t.running(), None);
    assert!(
        t.logs
            .iter()
            .any(|l| l.contains(&format!("cost reply {id} ignored")))
    );
}

#[test]
fn a_second_answer_to_a_cost_request_is_ignored() {
    let mut t = T::new();
    let out = t.add(action_at("Go", 3.0));
    let (id, actions) = costs_asked(&out).pop().expect("costs asked");
    let reply = In::CostReply {
        life: HAL_1,
        id,
        costs: reachable(&actions),
    };
    assert_eq!(reservations(&t.input(reply.clone())).len(), 1);
    assert!(t.input(reply).is_empty(), "answered twice, applied once");
}

#[test]
fn a_reservation_is_asserted_again_to_a_new_life_of_the_hal() {
    let mut t = T::new();
    let (action, r) = reserving(&mut t);
    t.input(In::HalState {
        life: HAL_1,
        command: r,
        phase: HalPhase::Active,
        message: String::new(),
    });
    // base-control restarts: its new life knows nothing of the goal.
    let out = t.input(In::Presence {
        node: "base-control".into(),
        life: HAL_2,
    });
    let again = reservations(&out);
    assert_eq!(again.len(), 1, "{out:?}");
    assert_ne!(again[0], r, "a new id for the new life");
    // The old life's last word (goal reached) is history: ignored, logged.
    t.input(In::HalState {
        life: HAL_1,
        command: r,
        phase: HalPhase::Reached,
        message: String::new(),
    });
    assert_eq!(t.running(), Some((action, Stage::Reserving)));
    assert!(
        t.logs.iter().any(|l| l.contains("ended life")),
        "{:?}",
        t.logs
    );
    // The new life reaches it.
    let out = t.input(In::HalState {
        life: HAL_2,
        command: again[0],
        phase: HalPhase::Reached,
        message: String::new(),
    });
    assert_eq!(runs(&out).len(), 1);
    assert_eq!(t.running(), Some((action, Stage::Plan)));
}

#[test]
fn a_reservation_the_hal_has_not_taken_up_is_sent_again() {
    let mut t = T::new();
    let (_, r) = reserving(&mut t);
    assert!(
        reservations(&t.at(1.0)).is_empty(),
        "not before its deadline"
    );
    assert_eq!(reservations(&t.at(2.0)), [r], "the same goal again");
    t.input(In::HalState {
        life: HAL_1,
        command: r,
        phase: HalPhase::Active,
        message: String::new(),
    });
    assert!(reservations(&t.at(10.0)).is_empty(), "taken up: no more");
}

#[test]
fn a_reservation_that_takes_too_long_pauses_the_action_with_the_reason() {
    let mut t = T::new();
    let (action, r) = reserving(&mut t);
    t.input(In::HalState {
        life: HAL_1,
        command: r,
        phase: HalPhase::Active,
        message: String::new(),
    });
    t.at(100.0);
    assert_eq!(t.running(), Some((action, Stage::Reserving)));
    // §5.7.4: a recoverable error; the deadline is the larger of 120 s and 5 × the estimate.
    let out = t.at(121.0);
    assert!(
        out.iter().any(|w| matches!(w, Wire::Halt { .. })),
        "{out:?}"
    );
    assert_eq!(t.running(), None);
    let paused = t.d.pool().action(action).and_then(|a| a.paused.clone());
    assert!(
        paused
            .as_deref()
            .is_some_and(|p| p.contains("longer than 120 s")),
        "{paused:?}"
    );
}

#[test]
fn the_running_action_whose_executor_restarts_is_undone_and_selected_again() {
    let mut t = T::new();
    let (action, run) = running_plan(&mut t);
    let out = t.input(In::Presence {
        node: "executor-base".into(),
        life: EXEC_2,
    });
    // §5.1.1: undone, and selected again from its reservation.
    assert_eq!(t.d.pool().action(action).map(|a| a.undone), Some(1));
    assert_eq!(t.running(), Some((action, Stage::Reserving)), "{out:?}");
    assert!(t.logs.iter().any(|l| l.contains("lost with executor-base")));
    // The dead life's result, if it comes at all, is not this run's end.
    t.input(In::RunResult {
        life: EXEC_1,
        run,
        outcome: PlanOutcome::Succeeded,
        elapsed_s: 1.0,
    });
    assert_eq!(t.running(), Some((action, Stage::Reserving)));
}

#[test]
fn the_running_action_whose_executor_dies_is_undone() {
    let mut t = T::new();
    let (action, _) = running_plan(&mut t);
    t.input(In::Gone {
        node: "executor-base".into(),
    });
    assert_eq!(t.d.pool().action(action).map(|a| a.undone), Some(1));
    assert_eq!(t.running(), Some((action, Stage::Reserving)));
}

#[test]
fn a_run_no_executor_takes_is_sent_again_then_the_action_is_undone() {
    let mut t = T::new();
    let (action, r) = reserving(&mut t);
    let out = t.input(In::HalState {
        life: HAL_1,
        command: r,
        phase: HalPhase::Reached,
        message: String::new(),
    });
    let run = runs(&out)[0];
    assert_eq!(runs(&t.at(2.0)), [run], "the same run again");
    // A new executor life that was not there when the run was sent is asked at once.
    let out = t.input(In::Presence {
        node: "executor-base".into(),
        life: EXEC_1,
    });
    assert!(runs(&out).is_empty(), "its first life is no restart");
    for s in [4.0, 6.0, 10.0, 20.0, 29.0] {
        t.at(s);
    }
    assert_eq!(t.running(), Some((action, Stage::Plan)));
    t.at(30.0);
    assert_eq!(t.d.pool().action(action).map(|a| a.undone), Some(1));
    assert!(t.logs.iter().any(|l| l.contains("no executor took run")));
}

#[test]
fn an_abort_the_executor_does_not_confirm_is_sent_again_then_taken_as_done() {
    let mut t = T::new();
    let (first, _) = running_plan(&mut t);
    // A more important Action pre-empts it.
    let out = t.add(Action {
        priority: Some(3.0),
        ..action_at("Urgent", 5.0)
    });
    let (id, actions) = costs_asked(&out).pop().expect("costs asked");
    let out = t.input(In::CostReply {
        life: HAL_1,
        id,
        costs: reachable(&actions),
    });
    assert!(out.iter().any(|w| matches!(
        w,
        Wire::Control {
            control: action_pool::links::Control::Abort,
            ..
        }
    )));
    let aborts = |w: &[Wire]| {
        w.iter()
            .filter(|w| {
                matches!(
                    w,
                    Wire::Control {
                        control: action_pool::links::Control::Abort,
                        ..
                    }
                )
            })
            .count()
    };
    assert_eq!(aborts(&t.at(2.0)), 1, "sent again");
    for s in [4.0, 6.0, 10.0, 15.0] {
        t.at(s);
    }
    assert_eq!(
        t.running(),
        Some((first, Stage::Plan)),
        "still winding down"
    );
    let out = t.at(20.0);
    assert_eq!(t.d.pool().action(first).map(|a| a.undone), Some(1));
    assert!(
        reservations(&out).len() + costs_asked(&out).len() > 0,
        "the next selected: {out:?}"
    );
}

/// An Action whose ELstart starts EL 1 (a file) and whose ELfinal stops it.
fn guarded() -> Action {
    Action {
        el_start: vec![el_add(1)],
        el_final: vec![ElOp::Remove(ElRemove {
            task_id: None,
            action_id: None,
            el_id: Some(1),
            comment: None,
        })],
        ..action("Guarded")
    }
}

#[test]
fn a_new_event_listener_life_is_told_every_wanted_el_and_elstart_goes_on_with_its_answer() {
    let mut t = T::new();
    let out = t.add(guarded());
    let (start_id, cmd) = el_commands(&out).pop().expect("ELstart sent");
    assert!(matches!(cmd, ElCommand::Start { el_id: 1, .. }), "{cmd:?}");
    assert_eq!(
        t.running().map(|r| r.1),
        Some(Stage::ElStart),
        "waits for the event-listener"
    );
    // The event-listener restarts before it answered: its new life is told the whole set.
    t.input(In::ElReply {
        life: EL_1,
        id: 9999,
        ok: true,
        message: String::new(),
    });
    let out = t.input(In::Presence {
        node: "event-listener".into(),
        life: EL_2,
    });
    let (sync_id, sync) = el_commands(&out).pop().expect("a sync");
    let ElCommand::Sync { wanted } = sync else {
        panic!("{sync:?}")
    };
    assert_eq!(wanted.len(), 1);
    assert_eq!((wanted[0].task, wanted[0].el_id), (1, 1));
    // The old life's late answer to the start is ignored; the sync's answer lets ELstart go on.
    t.input(In::ElReply {
        life: EL_1,
        id: start_id,
        ok: true,
        message: String::new(),
    });
    assert_eq!(t.running().map(|r| r.1), Some(Stage::ElStart));
    let out = t.input(In::ElReply {
        life: EL_2,
        id: sync_id,
        ok: true,
        message: String::new(),
    });
    assert_eq!(t.running().map(|r| r.1), Some(Stage::Plan), "{out:?}");
}

#[test]
fn an_el_command_unanswered_is_sent_again_and_elstart_gives_up_after_its_deadline() {
    let mut t = T::new();
    let out = t.add(guarded());
    let (id, _) = el_commands(&out).pop().expect("ELstart sent");
    // Sent again, as is the pool's first sync (nobody answers here).
    let again = el_commands(&t.at(1.0));
    assert!(
        again
            .iter()
            .any(|(i, c)| *i == id && matches!(c, ElCommand::Start { .. }))
    );
    for s in [3.0, 7.0, 15.0, 25.0] {
        t.at(s);
    }
    let action = t.running().map(|r| r.0).expect("running");
    let out = t.at(31.0);
    // §5.7.4: paused with the reason; the EL it may have started is no longer wanted.
    let paused = t.d.pool().action(action).and_then(|a| a.paused.clone());
    assert!(
        paused
            .as_deref()
            .is_some_and(|p| p.contains("did not confirm ELstart"))
    );
    assert_eq!(t.d.pool().wanted_els().count(), 0);
    assert!(
        el_commands(&out)
            .iter()
            .any(|(_, c)| matches!(c, ElCommand::Stop { el_id: 1, .. })),
        "{out:?}"
    );
}

#[test]
fn a_restarted_pool_tells_the_event_listener_the_els_it_wants_from_its_state() {
    let mut pool = ActionPool::new(PoolConfig::default());
    // A pool whose placeholder started an EL that outlives its Action (§5.3).
    let watch = Action {
        placeholder: true,
        plan: None,
        ..guarded()
    };
    let meta = CommandMeta {
        sender: "test".into(),
        id: 1,
    };
    pool.step(Event::Command(meta, add_alone(watch)), 0.0);
    let saved = action_pool::persist::to_xml(&pool);
    let registry = tasks::Registry::new();
    let back = action_pool::persist::from_xml(
        &saved,
        std::path::Path::new("base.state.xml"),
        PoolConfig::default(),
        &registry,
    )
    .expect("the state reads back");
    let t = T::with(back);
    let syncs: Vec<_> = el_commands(&t.sent)
        .into_iter()
        .filter_map(|(_, c)| match c {
            ElCommand::Sync { wanted } => Some(wanted),
            _ => None,
        })
        .collect();
    assert_eq!(syncs.len(), 1, "{:?}", t.sent);
    assert_eq!(syncs[0].len(), 1);
    assert_eq!(syncs[0][0].el_id, 1);
}

#[test]
fn a_message_to_another_pool_is_sent_again_until_answered_and_at_once_to_its_new_life() {
    let mut t = T::new();
    let ask = Action {
        remote: Some(RemoteSpec {
            pool: "ptu".into(),
            filename: "Shoot.xml".into(),
            mode: RemoteMode::Monitored,
        }),
        plan: None,
        ..action("Ask")
    };
    let out = t.add(ask);
    let sends = |w: &[Wire]| -> Vec<(u64, u32)> {
        w.iter()
            .filter_map(|w| match w {
                Wire::ToPool { id, attempt, .. } => Some((*id, *attempt)),
                _ => None,
            })
            .collect()
    };
    let (id, attempt) = sends(&out)[0];
    assert_eq!(attempt, 0);
    assert_eq!(
        sends(&t.at(1.0)),
        [(id, 1)],
        "the same message, marked as a repeat"
    );
    t.input(In::PoolReply {
        pool: "ptu".into(),
        life: Life::from_raw(0x41),
        id: 777,
        ok: true,
        message: String::new(),
    });
    // The other pool restarts: what it has not answered goes to its new life at once.
    let out = t.input(In::Presence {
        node: "action-pool-ptu".into(),
        life: Life::from_raw(0x42),
    });
    assert_eq!(sends(&out), [(id, 2)]);
    t.input(In::PoolReply {
        pool: "ptu".into(),
        life: Life::from_raw(0x42),
        id,
        ok: true,
        message: String::new(),
    });
    assert_eq!(t.d.pool().outbox().count(), 0, "answered: no longer kept");
    assert!(sends(&t.at(30.0)).is_empty());
}

#[test]
fn a_reply_leaves_only_once_its_state_is_on_disk() {
    let mut t = T::new();
    t.add(action("A"));
    let flush = t.d.flush();
    assert!(flush.state.is_some(), "the new state to write");
    t.d.submitted(1);
    assert!(t.d.durable(0).is_empty(), "generation 1 is not on disk yet");
    let replies = t.d.durable(1);
    assert_eq!(replies.len(), 1);
    assert_eq!(replies[0].status, ReplyStatus::Ok);
    assert_eq!(replies[0].kind, PoolCommandKind::AddAction);
    // The Action and the placeholder Task it is in.
    assert_eq!(replies[0].ids.len(), 2);
}

/// §5.1, §5.2: an Action its Resource cannot reach from where it is waits; once the base has
/// moved (here: pushed, or driven by another pool's Action), the idle pool asks its costs again
/// and the Action starts. Moves below the threshold, or while an Action runs, ask nothing.
#[test]
fn s5_2_an_unreachable_action_starts_once_the_base_moves() {
    use action_pool::moved::Part;
    let mut t = T::new();
    let out = t.add(action_at("Behind a door", 3.0));
    let (id, actions) = costs_asked(&out).pop().expect("costs asked");
    let unreachable = vec![Cost {
        action: actions[0],
        mean: 0.0,
        variance: 0.0,
        reachable: false,
    }];
    t.input(In::CostReply {
        life: HAL_1,
        id,
        costs: unreachable,
    });
    assert_eq!(t.running(), None, "unreachable from here");
    let outs = t.d.resource_at(Part::Base, [0.0, 0.0, 0.0], t.now);
    assert!(costs_asked(&t.take(outs)).is_empty(), "where it starts");
    let outs = t.d.resource_at(Part::Base, [0.1, 0.0, 0.0], t.now);
    assert!(costs_asked(&t.take(outs)).is_empty(), "a small move");
    t.now = 1.0;
    let outs = t.d.resource_at(Part::Base, [1.0, 0.0, 0.0], t.now);
    let (again, asked) = costs_asked(&t.take(outs)).pop().expect("asked again");
    assert_eq!(asked, actions);
    let out = t.input(In::CostReply {
        life: HAL_1,
        id: again,
        costs: reachable(&asked),
    });
    assert_eq!(reservations(&out).len(), 1, "it starts");
    assert_eq!(t.running(), Some((actions[0], Stage::Reserving)));
    // Driving there is no reason to ask again.
    let outs = t.d.resource_at(Part::Base, [2.0, 0.0, 0.0], t.now);
    assert!(costs_asked(&t.take(outs)).is_empty(), "busy");
}

/// §5.1: the PTU is mounted on the base, so the PTU pool's costs depend on the base's pose too:
/// the PTU pool selects again when the base moves, as when the PTU itself does.
#[test]
fn s5_1_the_ptu_pool_hears_the_base_move() {
    use action_pool::moved::Part;
    let links = Links::new(
        Life::from_raw(0xAB),
        PeerNames::of("ptu", "ptu-control", &["base"]),
        LinkConfig::default(),
    );
    let mut t = T::with_driver(Driver::new(
        ActionPool::new(PoolConfig {
            resource: "ptu".into(),
            ..PoolConfig::default()
        }),
        links,
    ));
    let out = t.add(action_at("Look", 1.0));
    let (id, actions) = costs_asked(&out).pop().expect("costs asked");
    t.input(In::CostReply {
        life: HAL_1,
        id,
        costs: vec![Cost {
            action: actions[0],
            mean: 0.0,
            variance: 0.0,
            reachable: false,
        }],
    });
    for part in [Part::Base, Part::Ptu] {
        let outs = t.d.resource_at(part, [0.0, 0.0, 1.0], t.now);
        assert!(costs_asked(&t.take(outs)).is_empty());
    }
    let outs = t.d.resource_at(Part::Base, [0.0, 0.0, 1.0], t.now);
    assert!(costs_asked(&t.take(outs)).is_empty(), "standing still");
    let outs = t.d.resource_at(Part::Base, [0.0, 0.0, 0.5], t.now);
    assert_eq!(costs_asked(&t.take(outs)).len(), 1, "the base turned");
}

/// A pool with nothing to choose from (only a placeholder holding its Task open, as "greet
/// humans" does) hears the base move without selecting or saying anything.
#[test]
fn a_pool_with_nothing_to_choose_ignores_the_resource_moving() {
    use action_pool::moved::Part;
    let mut t = T::new();
    t.add(Action {
        placeholder: true,
        plan: None,
        ..action("Hold")
    });
    let selections = t.d.pool().selections();
    t.d.resource_at(Part::Base, [0.0, 0.0, 0.0], t.now);
    let outs = t.d.resource_at(Part::Base, [3.0, 0.0, 0.0], t.now);
    assert!(outs.is_empty(), "{outs:?}");
    assert_eq!(t.d.pool().selections(), selections);
}
