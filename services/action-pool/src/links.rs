//! The pool's conversations with the processes it works with — its Resource's HAL, its executor,
//! the event-listener and the other pools — as a state machine with no IO (ARCHITECTURE.md,
//! "Conversations between services"). [`crate::driver::Driver`] joins it to the pool.
//!
//! Every request it sends has a deadline in the pool's own (robot) time, and each expiry has an
//! outcome: sent again (the same id, so the receiver sees a repeat), or given up with a defined
//! meaning for the pool. The pool is the durable owner of what it wants, so whenever a peer has a
//! new life (a restart) it asserts all of it again:
//!
//! | peer | what a new life gets | a death or new life while waiting |
//! | --- | --- | --- |
//! | HAL (`base-control`, `ptu-control`) | the reservation in progress, the cost request | re-sent to the new life |
//! | executor | — | the running Action is interrupted: undone, selected again (§5.1.1) |
//! | event-listener | every EL the pool wants (`Sync`) | the waiting ELstart/ELfinal completes with the sync |
//! | other pool | every message not answered yet | re-sent |
//!
//! A message from a life that ended (a late reply of a dead process) is ignored and logged; so is
//! an answer to a request that is no longer pending (answered already, or given up).

use std::collections::{BTreeMap, BTreeSet};

use peer_protocol::{Due, Life, Peer, Pending, Retry, Seen};
use tasks::model::{Action, ElOp, ElSource};

use crate::pool::{
    ActionId, Cost, ElPhase, Event, Outgoing, PlanOutcome, Target, TaskId, WantedEl,
};

/// Deadlines of the pool's requests [s of robot time].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkConfig {
    /// Cost requests: sent again after `first`, doubling; given up (the Actions count as
    /// unreachable this time) after `give_up`.
    pub costs: Retry,
    /// Asked again this long after costs were given up.
    pub costs_again_s: f64,
    /// A reservation or an aPlan run that its receiver has not acknowledged within this is sent
    /// again (the same id).
    pub ack_s: f64,
    /// EL commands: sent again until answered (ELstart's own deadline bounds the wait).
    pub el: Retry,
    /// An aPlan run that no executor has taken within this is given up: the Action is undone.
    pub run_accept_s: f64,
    /// An abort the executor has not confirmed within this: the run is taken as ended.
    pub abort_s: f64,
    /// Messages to other pools: sent again until answered, for as long as they are wanted.
    pub pools: Retry,
}

impl Default for LinkConfig {
    fn default() -> Self {
        Self {
            costs: Retry::backoff(1.0, 4.0).giving_up(10.0),
            costs_again_s: 5.0,
            ack_s: 2.0,
            el: Retry::backoff(1.0, 8.0),
            run_accept_s: 30.0,
            abort_s: 20.0,
            pools: Retry::backoff(1.0, 16.0),
        }
    }
}

/// The peers by their node names (what their presence announcements and node watches name).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PeerNames {
    pub hal: String,
    pub executor: String,
    pub event_listener: String,
    /// The other pools' nodes, by pool name.
    pub pools: BTreeMap<String, String>,
}

impl PeerNames {
    /// The peers of pool `resource`, moved by the HAL program `hal`, as the launcher names
    /// their nodes.
    pub fn of(resource: &str, hal: &str, others: &[&str]) -> Self {
        Self {
            hal: hal.to_string(),
            executor: format!("executor-{resource}"),
            event_listener: "event-listener".into(),
            pools: others
                .iter()
                .map(|p| (p.to_string(), format!("action-pool-{p}")))
                .collect(),
        }
    }
}

impl PeerNames {
    /// The node another robot's pool `robot/resource` is known by here (`robot/action-pool-resource`).
    pub fn remote_pool_node(pool: &str) -> String {
        pool.replacen('/', "/action-pool-", 1)
    }
}

/// Where the HAL says its current command is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HalPhase {
    /// Under way (driving, slewing).
    Active,
    /// There (the base reached its goal; the PTU is on target or tracking).
    Reached,
    Failed,
    /// Anything else (idle, disarmed, …).
    Other,
}

/// What arrived from a peer, decoded by the shell.
#[derive(Debug, Clone, PartialEq)]
pub enum In {
    /// A process announced itself (or a message showed its life).
    Presence { node: String, life: Life },
    /// A process's node died.
    Gone { node: String },
    CostReply {
        life: Life,
        id: u64,
        costs: Vec<Cost>,
    },
    /// The HAL's published state: its current command and where that is.
    HalState {
        life: Life,
        command: u64,
        phase: HalPhase,
        message: String,
    },
    /// The executor's run in progress (0: none).
    ExecStatus { life: Life, run: u64 },
    /// A uTask of run `run` started or ended.
    Progress { life: Life, run: u64 },
    RunResult {
        life: Life,
        run: u64,
        outcome: PlanOutcome,
        elapsed_s: f64,
    },
    ElReply {
        life: Life,
        id: u64,
        ok: bool,
        message: String,
    },
    /// Another pool answered one of this pool's messages.
    PoolReply {
        pool: String,
        life: Life,
        id: u64,
        ok: bool,
        message: String,
    },
}

/// An EL command, as the shell puts it on the wire.
#[derive(Debug, Clone, PartialEq)]
pub enum ElCommand {
    Start {
        task: TaskId,
        action: ActionId,
        el_id: u64,
        source: ElSource,
        object: Option<u64>,
    },
    Stop {
        task: TaskId,
        action: ActionId,
        el_id: u64,
    },
    StopTask {
        task: TaskId,
    },
    /// Every EL the pool wants: the event-listener makes its instances of this pool equal to it.
    Sync {
        wanted: Vec<WantedEl>,
    },
}

/// What to run, as the pool asked for it ([`crate::pool::Output::RunPlan`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RunRequest {
    pub action: ActionId,
    pub task: TaskId,
    pub file: String,
    pub def: Box<Action>,
    pub params: Vec<(String, String)>,
    pub object: Option<u64>,
    pub target: Target,
}

/// How an aPlan is to be controlled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    Pause,
    Continue,
    Abort,
}

/// What the shell must send.
#[derive(Debug, Clone, PartialEq)]
pub enum Wire {
    Costs {
        id: u64,
        targets: crate::pool::Targets,
    },
    Reserve {
        id: u64,
        target: Target,
    },
    Halt {
        id: u64,
    },
    Run {
        run: u64,
        request: RunRequest,
    },
    Control {
        run: u64,
        control: Control,
    },
    El {
        id: u64,
        command: ElCommand,
    },
    /// A message to another pool (`attempt` 0 the first time).
    ToPool {
        id: u64,
        attempt: u32,
        message: Outgoing,
    },
}

/// What the conversations tell the shell and the pool.
// One at a time, handled at once: a pool event needs no box.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    Send(Wire),
    /// For the pool's state machine.
    Pool(Event),
    /// For a person reading the log.
    Log(String),
}

#[derive(Debug, Clone, PartialEq)]
struct CostAsk {
    id: u64,
    request: u64,
    targets: crate::pool::Targets,
}

#[derive(Debug, Clone, PartialEq)]
struct Reservation {
    id: u64,
    action: ActionId,
    target: Target,
    acked: bool,
    sent_at: f64,
}

#[derive(Debug, Clone, PartialEq)]
struct RunAsk {
    run: u64,
    request: RunRequest,
    first_sent: f64,
    sent_at: f64,
    /// The executor life known when it was last sent, and the one that took it.
    sent_to: Option<Life>,
    taken_by: Option<Life>,
    /// An abort asked for, and when it was last sent.
    abort: Option<(f64, f64)>,
}

#[derive(Debug, Clone, PartialEq)]
struct ElBatch {
    action: ActionId,
    waiting: BTreeSet<u64>,
    /// ELstart and ELfinal block their Action; a reversal or a Task's stop does not.
    blocking: bool,
}

/// The pool's side of every conversation.
#[derive(Debug, Clone)]
pub struct Links {
    config: LinkConfig,
    names: PeerNames,
    hal: Peer,
    executor: Peer,
    event_listener: Peer,
    pools: BTreeMap<String, Peer>,
    ids: peer_protocol::RequestIds,
    costs: Pending<u64, CostAsk>,
    costs_again_at: Option<f64>,
    reservation: Option<Reservation>,
    run: Option<RunAsk>,
    el: Pending<u64, ElCommand>,
    batches: Vec<ElBatch>,
    /// The EL sync in flight, if any.
    sync: Option<u64>,
    to_pools: Pending<u64, String>,
}

impl Links {
    pub fn new(life: Life, names: PeerNames, config: LinkConfig) -> Self {
        Self {
            config,
            names,
            hal: Peer::new(),
            executor: Peer::new(),
            event_listener: Peer::new(),
            pools: BTreeMap::new(),
            ids: peer_protocol::RequestIds::new(life),
            costs: Pending::new(),
            costs_again_at: None,
            reservation: None,
            run: None,
            el: Pending::new(),
            batches: Vec::new(),
            sync: None,
            to_pools: Pending::new(),
        }
    }

    pub fn config(&self) -> &LinkConfig {
        &self.config
    }

    /// Whether an answer the pool's next decision needs is due any moment (costs, or the
    /// executor's report that an aborted aPlan is undone).
    pub fn awaiting_answer(&self) -> bool {
        !self.costs.is_empty() || self.run.as_ref().is_some_and(|r| r.abort.is_some())
    }

    /// Whether a reservation is under way (the shell keeps the base's deadman fed meanwhile).
    pub fn reserving(&self) -> bool {
        self.reservation.is_some()
    }

    // -------------------------------------------------------------------------- start

    /// The pool's process started: it cannot know what its peers hold, so it tells the
    /// event-listener every EL it wants, and sends every message to other pools not yet answered
    /// (as repeats: the receiver may have them).
    pub fn start(
        &mut self,
        wanted: Vec<WantedEl>,
        outbox: Vec<(u64, Outgoing)>,
        now: f64,
        out: &mut Vec<Step>,
    ) {
        self.send_sync(wanted, now, out);
        for (id, message) in outbox {
            self.send_to_pool(id, 1, message, now, out);
        }
    }

    // -------------------------------------------------------------------------- the pool's requests

    pub fn request_costs(
        &mut self,
        request: u64,
        targets: crate::pool::Targets,
        now: f64,
        out: &mut Vec<Step>,
    ) {
        // One question at a time: a newer one replaces what is still unanswered.
        self.costs.clear();
        self.costs_again_at = None;
        let id = self.ids.next_id();
        out.push(Step::Send(Wire::Costs {
            id,
            targets: targets.clone(),
        }));
        self.costs.sent(
            id,
            CostAsk {
                id,
                request,
                targets,
            },
            now,
            self.config.costs,
        );
    }

    pub fn reserve(&mut self, action: ActionId, target: Target, now: f64, out: &mut Vec<Step>) {
        let id = self.ids.next_id();
        self.reservation = Some(Reservation {
            id,
            action,
            target,
            acked: false,
            sent_at: now,
        });
        out.push(Step::Send(Wire::Reserve { id, target }));
    }

    pub fn halt(&mut self, out: &mut Vec<Step>) {
        self.reservation = None;
        let id = self.ids.next_id();
        out.push(Step::Send(Wire::Halt { id }));
    }

    pub fn run(&mut self, run: u64, request: RunRequest, now: f64, out: &mut Vec<Step>) {
        self.run = Some(RunAsk {
            run,
            request: request.clone(),
            first_sent: now,
            sent_at: now,
            sent_to: self.executor.life(),
            taken_by: None,
            abort: None,
        });
        out.push(Step::Send(Wire::Run { run, request }));
    }

    pub fn control(&mut self, run: u64, control: Control, now: f64, out: &mut Vec<Step>) {
        if control == Control::Abort
            && let Some(r) = self.run.as_mut().filter(|r| r.run == run)
        {
            r.abort = Some((now, now));
        }
        out.push(Step::Send(Wire::Control { run, control }));
    }

    #[allow(clippy::too_many_arguments)]
    pub fn el_ops(
        &mut self,
        action: ActionId,
        task: TaskId,
        phase: ElPhase,
        ops: &[ElOp],
        object: Option<u64>,
        now: f64,
        out: &mut Vec<Step>,
    ) {
        let mut waiting = BTreeSet::new();
        for op in ops {
            let command = match op {
                ElOp::Add(add) => ElCommand::Start {
                    task: add.task_id.unwrap_or(task),
                    action: add.action_id.unwrap_or(action),
                    el_id: add.el_id.unwrap_or(0),
                    source: add.source.clone(),
                    object,
                },
                ElOp::Remove(rm) => ElCommand::Stop {
                    task: rm.task_id.unwrap_or(task),
                    action: rm.action_id.unwrap_or(action),
                    el_id: rm.el_id.unwrap_or(0),
                },
            };
            waiting.insert(self.send_el(command, now, out));
        }
        let blocking = !matches!(phase, ElPhase::Reverse | ElPhase::Command);
        if waiting.is_empty() {
            if blocking {
                out.push(Step::Pool(Event::ElOpsDone { action }));
            }
            return;
        }
        self.batches.push(ElBatch {
            action,
            waiting,
            blocking,
        });
    }

    pub fn stop_task_els(&mut self, task: TaskId, now: f64, out: &mut Vec<Step>) {
        self.send_el(ElCommand::StopTask { task }, now, out);
    }

    fn send_el(&mut self, command: ElCommand, now: f64, out: &mut Vec<Step>) -> u64 {
        let id = self.ids.next_id();
        out.push(Step::Send(Wire::El {
            id,
            command: command.clone(),
        }));
        self.el.sent(id, command, now, self.config.el);
        id
    }

    /// Tells the event-listener the whole set of ELs this pool wants. What was in flight is
    /// covered by it: ELstart and ELfinal waiting on their commands now wait on the sync.
    fn send_sync(&mut self, wanted: Vec<WantedEl>, now: f64, out: &mut Vec<Step>) {
        let old: Vec<u64> = self.el.keys().collect();
        self.el.clear();
        let id = self.send_el(ElCommand::Sync { wanted }, now, out);
        for b in &mut self.batches {
            if b.waiting.iter().any(|w| old.contains(w)) {
                b.waiting.retain(|w| !old.contains(w));
                b.waiting.insert(id);
            }
        }
        self.sync = Some(id);
    }

    pub fn to_pool(&mut self, id: u64, message: Outgoing, now: f64, out: &mut Vec<Step>) {
        self.send_to_pool(id, 0, message, now, out);
    }

    fn send_to_pool(
        &mut self,
        id: u64,
        attempt: u32,
        message: Outgoing,
        now: f64,
        out: &mut Vec<Step>,
    ) {
        self.to_pools
            .sent(id, message.pool().to_string(), now, self.config.pools);
        out.push(Step::Send(Wire::ToPool {
            id,
            attempt,
            message,
        }));
    }

    // -------------------------------------------------------------------------- what arrived

    /// `wanted`: the ELs the pool wants now, for a resynchronisation; `outbox`: the pool's
    /// messages not yet answered (to send again to a pool with a new life). A message from a
    /// peer's life that ended is dropped (and logged) before it is looked at.
    pub fn input(
        &mut self,
        input: In,
        now: f64,
        wanted: impl FnOnce() -> Vec<WantedEl>,
        outbox: impl Fn(u64) -> Option<Outgoing>,
        out: &mut Vec<Step>,
    ) {
        let (from, life) = match &input {
            In::Presence { node, life } => {
                self.observe_node(node, *life, now, wanted, &outbox, out);
                return;
            }
            In::Gone { node } => return self.gone(node, out),
            In::CostReply { life, .. } | In::HalState { life, .. } => {
                (self.names.hal.clone(), *life)
            }
            In::ExecStatus { life, .. }
            | In::Progress { life, .. }
            | In::RunResult { life, .. } => (self.names.executor.clone(), *life),
            In::ElReply { life, .. } => (self.names.event_listener.clone(), *life),
            In::PoolReply { pool, life, .. } => match self.names.pools.get(pool) {
                Some(node) => (node.clone(), *life),
                // Another robot's pool (`mary/base`): its lives are known from its replies (its
                // presence stays on its robot).
                None if pool.contains('/') => {
                    let node = PeerNames::remote_pool_node(pool);
                    self.names.pools.insert(pool.clone(), node.clone());
                    (node, *life)
                }
                None => return,
            },
        };
        if !self.observe_node(&from, life, now, wanted, &outbox, out) {
            return;
        }
        match input {
            In::Presence { .. } | In::Gone { .. } => {}
            In::CostReply { id, costs, .. } => match self.costs.answered(id) {
                Some(ask) => out.push(Step::Pool(Event::Costs {
                    request: ask.request,
                    costs,
                })),
                None => out.push(Step::Log(format!(
                    "cost reply {id} ignored: answered already, given up, or not ours"
                ))),
            },
            In::HalState {
                command,
                phase,
                message,
                ..
            } => self.hal_state(command, phase, message, out),
            In::ExecStatus { life, run } | In::Progress { life, run } => {
                if let Some(r) = self.run.as_mut().filter(|r| r.run == run && run != 0) {
                    r.taken_by = Some(life);
                }
            }
            In::RunResult {
                run,
                outcome,
                elapsed_s,
                ..
            } => self.run_result(run, outcome, elapsed_s, out),
            In::ElReply {
                id, ok, message, ..
            } => self.el_reply(id, ok, message, out),
            In::PoolReply {
                id, ok, message, ..
            } => {
                if self.to_pools.answered(id).is_some() {
                    out.push(Step::Pool(Event::Delivered {
                        id,
                        result: if ok { Ok(()) } else { Err(message) },
                    }));
                }
            }
        }
    }

    /// The HAL's state: the reservation it shows acknowledged, and ended when it is reached or
    /// failed.
    fn hal_state(&mut self, command: u64, phase: HalPhase, message: String, out: &mut Vec<Step>) {
        let Some(r) = self.reservation.as_mut().filter(|r| r.id == command) else {
            return;
        };
        r.acked = true;
        let action = r.action;
        match phase {
            HalPhase::Reached | HalPhase::Failed => {
                self.reservation = None;
                out.push(Step::Pool(Event::Reserved {
                    action,
                    ok: phase == HalPhase::Reached,
                    message,
                }));
            }
            HalPhase::Active | HalPhase::Other => {}
        }
    }

    /// A run's result: the run in progress ends; any other is logged and dropped.
    fn run_result(&mut self, run: u64, outcome: PlanOutcome, elapsed_s: f64, out: &mut Vec<Step>) {
        if self.run.as_ref().is_some_and(|r| r.run == run) {
            self.run = None;
            out.push(Step::Pool(Event::PlanResult {
                run,
                outcome,
                elapsed_s,
            }));
        } else {
            out.push(Step::Log(format!(
                "result of run {run} ignored: not the run in progress"
            )));
        }
    }

    /// The event-listener's answer to one of the pool's EL commands.
    fn el_reply(&mut self, id: u64, ok: bool, message: String, out: &mut Vec<Step>) {
        if self.el.answered(id).is_none() {
            out.push(Step::Log(format!(
                "EL reply {id} ignored: answered already, or not ours"
            )));
            return;
        }
        if !ok {
            out.push(Step::Log(format!("EL command {id} refused: {message}")));
        }
        if self.sync == Some(id) {
            self.sync = None;
        }
        self.el_answered(id, out);
    }

    fn el_answered(&mut self, id: u64, out: &mut Vec<Step>) {
        let mut done = Vec::new();
        self.batches.retain_mut(|b| {
            b.waiting.remove(&id);
            if b.waiting.is_empty() {
                if b.blocking {
                    done.push(b.action);
                }
                false
            } else {
                true
            }
        });
        for action in done {
            out.push(Step::Pool(Event::ElOpsDone { action }));
        }
    }

    /// Takes in the life of a message or announcement from `node`; false when the message is
    /// from a life that ended (to be ignored). A new life of a known peer is resynchronised.
    fn observe_node(
        &mut self,
        node: &str,
        life: Life,
        now: f64,
        wanted: impl FnOnce() -> Vec<WantedEl>,
        outbox: &impl Fn(u64) -> Option<Outgoing>,
        out: &mut Vec<Step>,
    ) -> bool {
        let seen = if node == self.names.hal {
            self.hal.observe(life)
        } else if node == self.names.executor {
            self.executor.observe(life)
        } else if node == self.names.event_listener {
            self.event_listener.observe(life)
        } else if let Some(pool) = self
            .names
            .pools
            .iter()
            .find(|(_, n)| n.as_str() == node)
            .map(|(p, _)| p.clone())
        {
            self.pools.entry(pool).or_default().observe(life)
        } else {
            return true;
        };
        match seen {
            Seen::Known => true,
            Seen::Stale => {
                out.push(Step::Log(format!(
                    "a message from an ended life ({life}) of {node} ignored"
                )));
                false
            }
            Seen::New { restarted: false } => true,
            Seen::New { restarted: true } => {
                out.push(Step::Log(format!("{node} has a new life ({life})")));
                self.new_life(node, life, now, wanted, outbox, out);
                true
            }
        }
    }

    /// `node` has a life the pool has not worked with: what it was asked is asserted again.
    fn new_life(
        &mut self,
        node: &str,
        life: Life,
        now: f64,
        wanted: impl FnOnce() -> Vec<WantedEl>,
        outbox: &impl Fn(u64) -> Option<Outgoing>,
        out: &mut Vec<Step>,
    ) {
        if node == self.names.hal {
            if let Some(r) = &mut self.reservation {
                let id = self.ids.next_id();
                r.id = id;
                r.acked = false;
                r.sent_at = now;
                out.push(Step::Send(Wire::Reserve {
                    id,
                    target: r.target,
                }));
            }
            let asks: Vec<CostAsk> = self.costs.iter().map(|(_, a)| a.clone()).collect();
            for ask in asks {
                self.costs.remove(ask.id);
                let id = self.ids.next_id();
                out.push(Step::Send(Wire::Costs {
                    id,
                    targets: ask.targets.clone(),
                }));
                self.costs
                    .sent(id, CostAsk { id, ..ask }, now, self.config.costs);
            }
            // Where the Resource is may have changed with it.
            out.push(Step::Pool(Event::ResourceMoved));
        } else if node == self.names.executor {
            match &mut self.run {
                // Sent when no executor was known: the new one is asked at once.
                Some(r) if r.taken_by.is_none() && r.sent_to.is_none() => {
                    r.sent_at = now;
                    r.sent_to = Some(life);
                    let (run, request) = (r.run, r.request.clone());
                    out.push(Step::Send(Wire::Run { run, request }));
                }
                Some(_) => self.executor_lost(node, out),
                None => {}
            }
        } else if node == self.names.event_listener {
            self.send_sync(wanted(), now, out);
        } else if let Some(pool) = self
            .names
            .pools
            .iter()
            .find(|(_, n)| n.as_str() == node)
            .map(|(p, _)| p.clone())
        {
            let ids: Vec<u64> = self
                .to_pools
                .iter()
                .filter(|(_, p)| **p == pool)
                .map(|(id, _)| id)
                .collect();
            for id in ids {
                let attempt = self.to_pools.attempts(id).unwrap_or(1);
                match outbox(id) {
                    Some(message) => {
                        self.to_pools.sent(id, pool.clone(), now, self.config.pools);
                        out.push(Step::Send(Wire::ToPool {
                            id,
                            attempt,
                            message,
                        }));
                    }
                    None => {
                        self.to_pools.remove(id);
                    }
                }
            }
        }
    }

    /// The run in progress died with its executor (a new life, or the node's death): the Action is
    /// interrupted (§5.1.1), undone, and selected again.
    fn executor_lost(&mut self, node: &str, out: &mut Vec<Step>) {
        if let Some(r) = self.run.take() {
            out.push(Step::Log(format!(
                "run {} of Action {} lost with {node}: the Action is undone",
                r.run, r.request.action
            )));
            out.push(Step::Pool(Event::PlanResult {
                run: r.run,
                outcome: PlanOutcome::Aborted,
                elapsed_s: 0.0,
            }));
        }
    }

    fn gone(&mut self, node: &str, out: &mut Vec<Step>) {
        if node == self.names.hal {
            self.hal.gone();
        } else if node == self.names.executor {
            let dead = self.executor.gone();
            if dead.is_some()
                && self
                    .run
                    .as_ref()
                    .is_some_and(|r| r.taken_by == dead || r.sent_to == dead)
            {
                self.executor_lost(node, out);
            }
        } else if node == self.names.event_listener {
            self.event_listener.gone();
        } else if let Some(p) = self
            .names
            .pools
            .iter()
            .find(|(_, n)| n.as_str() == node)
            .map(|(p, _)| p.clone())
        {
            self.pools.entry(p).or_default().gone();
        }
    }

    // -------------------------------------------------------------------------- time

    /// The deadlines that passed by `now`.
    pub fn tick(
        &mut self,
        now: f64,
        outbox: impl Fn(u64) -> Option<Outgoing>,
        out: &mut Vec<Step>,
    ) {
        self.tick_costs(now, out);
        self.tick_reservation(now, out);
        self.tick_run(now, out);
        for due in self.el.due(now) {
            if let Due::Resend { key, .. } = due
                && let Some(command) = self.el.get(key)
            {
                out.push(Step::Send(Wire::El {
                    id: key,
                    command: command.clone(),
                }));
            }
        }
        for due in self.to_pools.due(now) {
            match due {
                Due::Resend { key, attempt } => match outbox(key) {
                    Some(message) => out.push(Step::Send(Wire::ToPool {
                        id: key,
                        attempt,
                        message,
                    })),
                    None => {
                        self.to_pools.remove(key);
                    }
                },
                Due::GaveUp { key, waited, .. } => out.push(Step::Log(format!(
                    "message {key} to another pool unanswered after {waited:.0} s"
                ))),
            }
        }
    }

    /// Cost requests sent again, or given up (their Actions no candidates this time, asked
    /// again later).
    fn tick_costs(&mut self, now: f64, out: &mut Vec<Step>) {
        for due in self.costs.due(now) {
            match due {
                Due::Resend { key, .. } => {
                    if let Some(ask) = self.costs.get(key) {
                        out.push(Step::Send(Wire::Costs {
                            id: key,
                            targets: ask.targets.clone(),
                        }));
                    }
                }
                Due::GaveUp { value, waited, .. } => {
                    out.push(Step::Log(format!(
                        "no cost estimate from {} in {waited:.1} s: its Actions are not candidates this time",
                        self.names.hal
                    )));
                    let costs = value
                        .targets
                        .iter()
                        .map(|(action, _)| Cost {
                            action: *action,
                            mean: 0.0,
                            variance: 0.0,
                            reachable: false,
                        })
                        .collect();
                    out.push(Step::Pool(Event::Costs {
                        request: value.request,
                        costs,
                    }));
                    self.costs_again_at = Some(now + self.config.costs_again_s);
                }
            }
        }
        if self.costs_again_at.is_some_and(|t| now >= t) {
            self.costs_again_at = None;
            out.push(Step::Pool(Event::ResourceMoved));
        }
    }

    /// A reservation the HAL has not shown taken up, sent again.
    fn tick_reservation(&mut self, now: f64, out: &mut Vec<Step>) {
        if let Some(r) = &mut self.reservation
            && !r.acked
            && now - r.sent_at >= self.config.ack_s
        {
            r.sent_at = now;
            out.push(Step::Log(format!(
                "reservation {} of Action {} not taken up by {}: sent again",
                r.id, r.action, self.names.hal
            )));
            out.push(Step::Send(Wire::Reserve {
                id: r.id,
                target: r.target,
            }));
        }
    }

    /// The run's abort or the run itself sent again; given up (the Action undone) when nobody
    /// confirms it in time.
    fn tick_run(&mut self, now: f64, out: &mut Vec<Step>) {
        let mut lost = None;
        if let Some(r) = &mut self.run {
            if let Some((since, sent)) = r.abort {
                if now - since >= self.config.abort_s {
                    lost = Some(format!(
                        "the abort of run {} was not confirmed in {:.0} s",
                        r.run, self.config.abort_s
                    ));
                } else if now - sent >= self.config.ack_s {
                    r.abort = Some((since, now));
                    out.push(Step::Send(Wire::Control {
                        run: r.run,
                        control: Control::Abort,
                    }));
                }
            } else if r.taken_by.is_none() {
                if now - r.first_sent >= self.config.run_accept_s {
                    lost = Some(format!(
                        "no executor took run {} in {:.0} s",
                        r.run, self.config.run_accept_s
                    ));
                } else if now - r.sent_at >= self.config.ack_s {
                    r.sent_at = now;
                    r.sent_to = self.executor.life();
                    out.push(Step::Send(Wire::Run {
                        run: r.run,
                        request: r.request.clone(),
                    }));
                }
            }
        }
        if let Some(why) = lost
            && let Some(r) = self.run.take()
        {
            out.push(Step::Log(format!("{why}: the Action is undone")));
            out.push(Step::Pool(Event::PlanResult {
                run: r.run,
                outcome: PlanOutcome::Aborted,
                elapsed_s: 0.0,
            }));
        }
    }

    /// Whether a message to pool `pool` is unanswered: only then are its replies listened to
    /// (it answers the executors, the event-listener and the CLI on the same channel).
    pub fn waits_on_pool(&self, pool: &str) -> bool {
        self.to_pools.iter().any(|(_, p)| p == pool)
    }

    /// The earliest deadline [robot s].
    pub fn poll_timeout(&self) -> Option<f64> {
        let mut t = [
            self.costs.poll_timeout(),
            self.costs_again_at,
            self.el.poll_timeout(),
            self.to_pools.poll_timeout(),
            self.reservation
                .as_ref()
                .filter(|r| !r.acked)
                .map(|r| r.sent_at + self.config.ack_s),
        ]
        .into_iter()
        .flatten()
        .reduce(f64::min);
        if let Some(r) = &self.run {
            let due = match r.abort {
                Some((since, sent)) => {
                    Some((since + self.config.abort_s).min(sent + self.config.ack_s))
                }
                None if r.taken_by.is_none() => Some(
                    (r.first_sent + self.config.run_accept_s).min(r.sent_at + self.config.ack_s),
                ),
                None => None,
            };
            t = [t, due].into_iter().flatten().reduce(f64::min);
        }
        t
    }
}
