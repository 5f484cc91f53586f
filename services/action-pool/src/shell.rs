//! The iceoryx2 shell of one pool: turns samples into [`Event`]s and [`Output`]s into samples, loads
//! the files commands name, and writes the state before any reply goes out. Every wait is the
//! WaitSet's: command, cost, Resource, executor, EL and remote notices, and a slow interval tick.
//!
//! Group commit (DESIGN.md §6, "acknowledge only after the new state is on disk"): within one
//! wake-up, commands to other processes (cost requests, aborts, reservations, aPlans) go out as
//! the pool decides them; at the end of the wake-up the state is handed to the writer thread
//! ([`crate::writer`]), and the replies go only once it is on disk. A crash in between leaves the
//! previous state on disk and nobody told of the new one; an Action that state shows running is
//! undone on restart (§5.1.1) and the executor's stale run is pre-empted by the next, as after
//! any crash (run ids of a new life skip ahead, so no two lives share one). So a pre-emption never
//! waits for a file sync, and several changes in one wake-up cost one. That bookkeeping (status,
//! state, replies) also waits, at most [`BOOKKEEPING_DELAY`], while an answer the next decision
//! needs is due (costs, the executor's abort).

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use crate::writer::StateWriter;
use action_pool::persist::Store;
use action_pool::pool::{
    ActionId, ActionPool, Command, CommandMeta, Cost, ElPhase, Event, Origin, Output, PlanOutcome,
    PoolConfig, RemoteNotice, Stage, Target,
};
use anyhow::{Context, bail};
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use iceoryx2_bb_container::vector::Vector;
use ipc_types::base::*;
use ipc_types::channel::{Ipc, Receiver, Sender, SliceReceiver, SliceSender};
use ipc_types::el::*;
use ipc_types::executor::*;
use ipc_types::pool::*;
use ipc_types::ptu::*;
use ipc_types::services::ServiceNames;
use ipc_types::{Message, Name, Pose2, ReplyStatus, Resource, Stamp, StaticVec};
use tasks::model::{Document, ElOp, ElSource, RemoteMode};
use tasks::{Library, Loader, Registry};

/// Everything the process is started with.
#[derive(Debug, Clone)]
pub struct Settings {
    pub robot: String,
    pub resource: Resource,
    pub domain: String,
    pub domain_root: PathBuf,
    pub state_dir: PathBuf,
    pub library: Vec<PathBuf>,
    pub config: PoolConfig,
    /// How long ELstart / ELfinal wait for the event-listener's replies.
    pub el_timeout: Duration,
    /// Robot-clock seconds per wall-clock second: the pool's times (execution statistics,
    /// aging, explanations) are robot time, like the HAL's cost estimates.
    pub time_scale: f64,
}

/// The ports a WaitSet listens on (borrowed by the WaitSet's guards, so apart from the rest).
struct Inputs {
    commands: Receiver<PoolCommand>,
    costs: SliceReceiver<CostReplyHeader, CostEstimate>,
    base_state: Option<Receiver<BaseState>>,
    ptu_state: Option<Receiver<PtuState>>,
    exec_results: Receiver<RunResult>,
    el_replies: Receiver<ElReply>,
    remote: Receiver<RemoteEvent>,
    /// Woken by the state writer thread when a generation is on disk.
    persisted: Listener<Ipc>,
}

/// A batch of EL interactions waiting for the event-listener's replies.
#[derive(Debug)]
struct ElBatch {
    action: ActionId,
    waiting: Vec<u64>,
    deadline: Instant,
    /// Whether the pool waits on this batch (ELstart and ELfinal do, a reversal does not).
    blocking: bool,
}

struct Core {
    settings: Settings,
    node: Node<Ipc>,
    names: ServiceNames,
    pool: ActionPool,
    writer: StateWriter,
    registry: Registry,
    loaded: std::cell::RefCell<tasks::load::LoadCache>,
    clock: ipc_types::shell::RobotClock,
    next_id: u64,
    replies: Sender<PoolReply>,
    status: Sender<PoolStatus>,
    listing: SliceSender<PoolListingHeader>,
    /// The listing changed since it was last published.
    listing_dirty: bool,
    cost_requests: SliceSender<CostRequestHeader, CostTarget>,
    base_commands: Option<Sender<BaseCommand>>,
    ptu_commands: Option<Sender<PtuCommand>>,
    exec_run: SliceSender<RunHeader>,
    exec_control: Sender<Control>,
    el_commands: SliceSender<ElCommandHeader>,
    remote_out: Sender<RemoteEvent>,
    other_pools: HashMap<String, Sender<PoolCommand>>,
    /// The reservation in progress: command id → Action.
    reservation: Option<(u64, ActionId)>,
    /// Cost request ids: ours on the wire → the pool's.
    cost_requests_open: HashMap<u64, u64>,
    el_batches: Vec<ElBatch>,
    status_seq: u64,
    /// The state changed since it was last written.
    persist_due: bool,
    /// The status changed since it was last published.
    status_due: bool,
    /// Replies of this wake-up, not yet tagged with the generation they acknowledge.
    new_replies: Vec<PoolReply>,
    /// Replies held until the generation they acknowledge is on disk, oldest first.
    held_replies: VecDeque<(u64, PoolReply)>,
}

/// How long a wake-up's bookkeeping (status, state, replies) may wait for an answer the next
/// decision needs ([`Core::awaiting_answer`]).
const BOOKKEEPING_DELAY: Duration = Duration::from_millis(2);
/// The WaitSet's timeout with nothing deferred (its 500 ms tick wakes it anyway).
const IDLE_WAIT: Duration = Duration::from_secs(60);

/// Selections, and candidates per selection, the published listing carries.
const LISTED_EXPLANATIONS: usize = 16;
const LISTED_CANDIDATES: usize = 64;

fn text<const N: usize>(s: &str) -> ipc_types::Text<N> {
    ipc_types::Text::new(s)
}

impl Core {
    fn now(&self) -> f64 {
        self.clock.now()
    }

    fn stamp(&self) -> Stamp {
        Stamp::from_secs_f64(self.clock.now())
    }

    fn id(&mut self) -> u64 {
        self.next_id += 1;
        self.next_id
    }

    fn library(&self) -> Library {
        Library::new(self.settings.library.iter().cloned())
    }

    /// Loads a library file the way validation does; every problem in one message. A file loaded
    /// before is reused while neither it nor a file it refers to changed.
    fn load(&self, file: &str) -> Result<Document, String> {
        let library = self.library();
        let path = library.resolve(file).map_err(|e| e.to_string())?;
        let doc = self
            .loaded
            .borrow_mut()
            .load(&path, || Loader::new(library, &self.registry))?;
        Ok((*doc).clone())
    }

    fn step(&mut self, event: Event) -> anyhow::Result<()> {
        let now = self.now();
        let outputs = self.pool.step(event, now);
        self.carry_out(outputs)
    }

    // ---------------------------------------------------------------------------- inputs

    fn on_command(&mut self, c: &PoolCommand) -> anyhow::Result<()> {
        let meta = CommandMeta {
            sender: c.sender.as_str().to_string(),
            id: c.id,
        };
        match self.decode(c) {
            Ok(cmd) => self.step(Event::Command(meta, cmd)),
            Err(message) => {
                // Refused before it reached the pool: nothing changed.
                self.reply(&meta, ReplyStatus::Rejected, &[], &message);
                Ok(())
            }
        }
    }

    fn decode(&self, c: &PoolCommand) -> Result<Command, String> {
        let params: Vec<(String, String)> = c
            .params
            .iter()
            .map(|p| (p.name.as_str().to_string(), p.value.as_str().to_string()))
            .collect();
        let file = c.file.as_str().to_string();
        let priority = c.has_priority.then_some(c.priority);
        let event_object = (c.event_object != 0).then_some(c.event_object);
        Ok(match c.kind {
            PoolCommandKind::Ping => Command::Ping,
            PoolCommandKind::AddTask => {
                let Document::Task(task) = self.load(&file)? else {
                    return Err(format!("`{file}` is not a Task"));
                };
                let mut actions = BTreeMap::new();
                for f in task.entries.iter().filter_map(|e| e.filename.clone()) {
                    match self.load(&f)? {
                        Document::Action(a) => {
                            actions.insert(f, a);
                        }
                        _ => return Err(format!("`{f}` is not an Action")),
                    }
                }
                Command::AddTask {
                    file,
                    task,
                    actions,
                    instances: c.instances.max(1),
                    priority,
                    params,
                    targets: c
                        .targets
                        .iter()
                        .map(|t| (t.name.as_str().to_string(), t.object))
                        .collect(),
                }
            }
            PoolCommandKind::AddAction | PoolCommandKind::AddRemoteAction => {
                let Document::Action(action) = self.load(&file)? else {
                    return Err(format!("`{file}` is not an Action"));
                };
                if c.kind == PoolCommandKind::AddRemoteAction {
                    Command::AddRemoteAction {
                        file,
                        action,
                        origin: origin_from_wire(&c.origin),
                        params,
                        event_object,
                    }
                } else {
                    Command::AddAction {
                        file,
                        action,
                        task: (c.task_id != 0).then_some(c.task_id),
                        join_set: c.join_set,
                        priority,
                        params,
                        event_object,
                        location: c
                            .has_location
                            .then(|| vec![c.location.x, c.location.y, c.location.theta]),
                    }
                }
            }
            PoolCommandKind::RemoveTask => Command::RemoveTask(c.task_id),
            PoolCommandKind::PauseTask => Command::PauseTask(c.task_id),
            PoolCommandKind::ResumeTask => Command::ResumeTask(c.task_id),
            PoolCommandKind::RemoveAction => Command::RemoveAction(c.action_id),
            PoolCommandKind::RestartAction => Command::RestartAction(c.action_id),
            PoolCommandKind::PausePool => Command::PausePool,
            PoolCommandKind::ResumePool => Command::ResumePool,
            PoolCommandKind::PauseRobot => Command::PauseRobot,
            PoolCommandKind::ResumeRobot => Command::ResumeRobot,
            PoolCommandKind::RemoveRemoteAction => Command::RemoveRemoteAction {
                origin: origin_from_wire(&c.origin),
            },
        })
    }

    fn on_costs(&mut self, h: &CostReplyHeader, estimates: &[CostEstimate]) -> anyhow::Result<()> {
        let Some(request) = self.cost_requests_open.remove(&h.id) else {
            return Ok(());
        };
        let costs = estimates
            .iter()
            .map(|e| Cost {
                action: e.action_id,
                mean: e.mean_s,
                variance: e.variance_s2,
                reachable: e.reachable,
            })
            .collect();
        self.step(Event::Costs { request, costs })
    }

    fn on_base_state(&mut self, s: &BaseState) -> anyhow::Result<()> {
        if let Some((id, action)) = self.reservation
            && s.goal_id == id
            && matches!(s.goal_status, GoalStatus::Reached | GoalStatus::Failed)
        {
            self.reservation = None;
            let ok = s.goal_status == GoalStatus::Reached;
            return self.step(Event::Reserved {
                action,
                ok,
                message: s.message.as_str().to_string(),
            });
        }
        Ok(())
    }

    fn on_ptu_state(&mut self, s: &PtuState) -> anyhow::Result<()> {
        if let Some((id, action)) = self.reservation
            && s.command_id == id
            && matches!(
                s.status,
                PtuStatus::OnTarget | PtuStatus::Tracking | PtuStatus::Failed
            )
        {
            self.reservation = None;
            let ok = s.status != PtuStatus::Failed;
            return self.step(Event::Reserved {
                action,
                ok,
                message: s.message.as_str().to_string(),
            });
        }
        Ok(())
    }

    fn on_result(&mut self, r: &RunResult) -> anyhow::Result<()> {
        let outcome = match r.outcome {
            Outcome::Succeeded => PlanOutcome::Succeeded,
            Outcome::Aborted => PlanOutcome::Aborted,
            Outcome::Failed => PlanOutcome::Failed {
                recoverable: r.severity == Severity::Recoverable,
                message: r.message.as_str().to_string(),
            },
        };
        self.step(Event::PlanResult {
            run: r.run_id,
            outcome,
            elapsed_s: r.elapsed_s,
        })
    }

    fn on_el_reply(&mut self, r: &ElReply) -> anyhow::Result<()> {
        if r.status == ReplyStatus::Rejected {
            eprintln!("action-pool: EL command {} refused: {}", r.id, r.message);
        }
        for b in &mut self.el_batches {
            b.waiting.retain(|id| *id != r.id);
        }
        self.finish_el_batches(false)
    }

    fn finish_el_batches(&mut self, timed_out: bool) -> anyhow::Result<()> {
        let now = Instant::now();
        let mut done = Vec::new();
        self.el_batches.retain(|b| {
            let expired = timed_out && now >= b.deadline;
            if b.waiting.is_empty() || expired {
                if expired {
                    eprintln!(
                        "action-pool: no reply from the event-listener for Action {}; going on",
                        b.action
                    );
                }
                if b.blocking {
                    done.push(b.action);
                }
                false
            } else {
                true
            }
        });
        for action in done {
            self.step(Event::ElOpsDone { action })?;
        }
        Ok(())
    }

    fn on_remote(&mut self, e: &RemoteEvent) -> anyhow::Result<()> {
        if e.origin.pool != self.settings.resource {
            return Ok(());
        }
        let notice = match e.kind {
            RemoteEventKind::Accepted => return Ok(()),
            RemoteEventKind::Started => RemoteNotice::Started,
            RemoteEventKind::Interrupted => RemoteNotice::Interrupted,
            RemoteEventKind::Done => RemoteNotice::Done,
            RemoteEventKind::Removed => RemoteNotice::Removed,
        };
        self.step(Event::Remote {
            action: e.origin.action_id,
            notice,
        })
    }

    // ---------------------------------------------------------------------------- outputs

    fn carry_out(&mut self, outputs: Vec<Output>) -> anyhow::Result<()> {
        for o in outputs {
            match o {
                // Written once at the end of the wake-up, before any reply ([`Core::flush`]).
                Output::Persist => self.persist_due = true,
                Output::Reply {
                    meta,
                    result,
                    duplicate,
                } => match result {
                    Ok(ids) => {
                        let status = if duplicate {
                            ReplyStatus::Duplicate
                        } else {
                            ReplyStatus::Ok
                        };
                        self.reply(&meta, status, &ids, "");
                    }
                    Err(message) => self.reply(&meta, ReplyStatus::Rejected, &[], &message),
                },
                Output::RequestCosts { request, targets } => {
                    self.request_costs(request, &targets)?
                }
                Output::Reserve { action, target } => self.reserve(action, target)?,
                Output::HaltReservation { .. } => self.halt()?,
                Output::ElOps {
                    action,
                    task,
                    phase,
                    ops,
                } => self.el_ops(action, task, phase, &ops)?,
                Output::StopTaskEls { task } => {
                    let header = ElCommandHeader {
                        id: self.id(),
                        kind: ElCommandKind::StopTask,
                        pool: self.settings.resource,
                        task_id: task,
                        ..Default::default()
                    };
                    self.el_commands.send(header, &[])?;
                }
                Output::RunPlan {
                    run,
                    action,
                    task,
                    file,
                    def,
                    params,
                    object,
                    target,
                } => {
                    let xml = tasks::write::to_xml(&Document::Action(*def))
                        .context("writing the aPlan for the executor")?;
                    let mut header = RunHeader {
                        run_id: run,
                        task_id: task,
                        action_id: action,
                        object: object.unwrap_or(0),
                        location: pose(target.location),
                        action_file: text(&file),
                        ..Default::default()
                    };
                    push_params(&mut header.params, &params);
                    if self.exec_run.send(header, xml.as_bytes())? == 0 {
                        // No executor runs: the aPlan cannot, and may once one is back.
                        self.step(Event::PlanResult {
                            run,
                            outcome: PlanOutcome::Failed {
                                recoverable: true,
                                message: "no executor is running for this Resource".into(),
                            },
                            elapsed_s: 0.0,
                        })?;
                    }
                }
                Output::PausePlan { run } => self.control(run, ControlKind::Pause)?,
                Output::ContinuePlan { run } => self.control(run, ControlKind::Continue)?,
                Output::AbortPlan { run } => self.control(run, ControlKind::Abort)?,
                Output::SendRemote {
                    pool,
                    file,
                    origin,
                    params,
                    event_object,
                } => {
                    let mut cmd = PoolCommand {
                        id: self.id(),
                        sender: text(&format!("pool/{}", self.settings.resource.as_str())),
                        kind: PoolCommandKind::AddRemoteAction,
                        file: text(&file),
                        event_object: event_object.unwrap_or(0),
                        origin: origin_to_wire(&origin, self.settings.resource),
                        ..Default::default()
                    };
                    push_params(&mut cmd.params, &params);
                    self.send_to_pool(&pool, cmd)?;
                }
                Output::RemoveRemote { pool, origin } => {
                    let cmd = PoolCommand {
                        id: self.id(),
                        sender: text(&format!("pool/{}", self.settings.resource.as_str())),
                        kind: PoolCommandKind::RemoveRemoteAction,
                        origin: origin_to_wire(&origin, self.settings.resource),
                        ..Default::default()
                    };
                    self.send_to_pool(&pool, cmd)?;
                }
                Output::NotifyOrigin { origin, notice } => {
                    let Some(origin_pool) = Resource::parse(&origin.pool) else {
                        continue;
                    };
                    let e = RemoteEvent {
                        stamp: self.stamp(),
                        from: self.settings.resource,
                        origin: RemoteOrigin {
                            pool: origin_pool,
                            task_id: origin.task,
                            action_id: origin.action,
                            mode: mode_to_wire(origin.mode),
                        },
                        remote_action_id: 0,
                        kind: match notice {
                            RemoteNotice::Started => RemoteEventKind::Started,
                            RemoteNotice::Interrupted => RemoteEventKind::Interrupted,
                            RemoteNotice::Done => RemoteEventKind::Done,
                            RemoteNotice::Removed => RemoteEventKind::Removed,
                        },
                    };
                    self.remote_out.send(e)?;
                }
                Output::TaskEnded { task, outcome } => {
                    eprintln!(
                        "action-pool {}: Task {task} ended: {outcome:?}",
                        self.settings.resource.as_str()
                    );
                }
                Output::Status => {
                    self.status_due = true;
                    self.listing_dirty = true;
                }
            }
        }
        Ok(())
    }

    fn reply(&mut self, meta: &CommandMeta, status: ReplyStatus, ids: &[u64], message: &str) {
        let mut r = PoolReply {
            id: meta.id,
            sender: text(&meta.sender),
            status,
            message: Message::new(message),
            ..Default::default()
        };
        for id in ids {
            if r.task_ids.push(*id).is_err() {
                break;
            }
        }
        self.new_replies.push(r);
    }

    /// Whether an answer the pool's next decision needs is due any moment: the Resource's costs,
    /// or the executor's report that the pre-empted aPlan is undone. The bookkeeping of a
    /// wake-up waits for it (at most [`BOOKKEEPING_DELAY`]), so it does not take the CPU the
    /// answering process and the decision need; on two cores it would.
    fn awaiting_answer(&self) -> bool {
        !self.cost_requests_open.is_empty() || self.pool.running().is_some_and(|r| r.aborting())
    }

    /// The bookkeeping after a wake-up: the status if it changed, the state handed to the
    /// writer if it changed, then the replies whose state is on disk.
    fn flush(&mut self) -> anyhow::Result<()> {
        if std::mem::take(&mut self.status_due) {
            self.publish_status()?;
        }
        if std::mem::take(&mut self.persist_due) {
            self.writer
                .submit(action_pool::persist::to_xml(&self.pool))?;
        }
        // A reply acknowledges the newest state handed over, even one that did not change it
        // (a duplicate's answer may rest on a state still being written).
        let generation = self.writer.submitted();
        self.held_replies
            .extend(self.new_replies.drain(..).map(|r| (generation, r)));
        self.release_replies()
    }

    /// Sends the replies whose state is on disk. A failed write is an error: the process ends,
    /// the supervisor restarts it from the last state on disk, and those replies are never sent.
    fn release_replies(&mut self) -> anyhow::Result<()> {
        let durable = self.writer.durable()?;
        while self
            .held_replies
            .front()
            .is_some_and(|(g, _)| *g <= durable)
        {
            if let Some((_, r)) = self.held_replies.pop_front()
                && let Err(e) = self.replies.send(r)
            {
                eprintln!("action-pool: reply not sent: {e}");
            }
        }
        Ok(())
    }

    fn request_costs(
        &mut self,
        request: u64,
        targets: &[(ActionId, Target)],
    ) -> anyhow::Result<()> {
        let id = self.id();
        let body: Vec<CostTarget> = targets
            .iter()
            .map(|(action, t)| CostTarget {
                action_id: *action,
                target: pose(t.location),
                object: t.object.unwrap_or(0),
            })
            .collect();
        self.cost_requests_open.insert(id, request);
        let header = CostRequestHeader {
            id,
            from: Pose2::default(),
        };
        if self.cost_requests.send(header, &body)? == 0 {
            // Nothing estimates for this Resource: no Action that needs it can be chosen.
            self.cost_requests_open.remove(&id);
            let costs = targets
                .iter()
                .map(|(action, _)| Cost {
                    action: *action,
                    mean: 0.0,
                    variance: 0.0,
                    reachable: false,
                })
                .collect();
            self.step(Event::Costs { request, costs })?;
        }
        Ok(())
    }

    fn reserve(&mut self, action: ActionId, target: Target) -> anyhow::Result<()> {
        let id = self.id();
        self.reservation = Some((id, action));
        let sent = match self.settings.resource {
            Resource::Base => {
                let sigma = target.sigma.unwrap_or([0.1, 0.1, -1.0]);
                let cmd = BaseCommand {
                    id,
                    kind: BaseCommandKind::Goto,
                    target: pose(target.location),
                    object: target.object.unwrap_or(0),
                    tolerance: Pose2 {
                        x: sigma[0].sqrt(),
                        y: sigma[1].sqrt(),
                        theta: if sigma[2] < 0.0 {
                            -1.0
                        } else {
                            sigma[2].sqrt()
                        },
                    },
                };
                self.base_commands
                    .as_ref()
                    .map(|s| s.send(cmd))
                    .transpose()?
            }
            Resource::Ptu => {
                let l = target.location.unwrap_or([0.0, 0.0, 1.0]);
                let cmd = PtuCommand {
                    id,
                    kind: if target.object.is_some() {
                        PtuCommandKind::PointObject
                    } else {
                        PtuCommandKind::PointAngles
                    },
                    pan: l[0],
                    tilt: l[1],
                    zoom: l[2],
                    object: target.object.unwrap_or(0),
                    ..Default::default()
                };
                self.ptu_commands
                    .as_ref()
                    .map(|s| s.send(cmd))
                    .transpose()?
            }
        };
        if sent.unwrap_or(0) == 0 {
            self.reservation = None;
            self.step(Event::Reserved {
                action,
                ok: false,
                message: format!("{}-control is not running", self.settings.resource.as_str()),
            })?;
        }
        Ok(())
    }

    /// Keeps base-control's deadman fed while this pool holds the base (reserving or running an
    /// Action): should the pool die, the base stops on its own.
    fn heartbeat(&mut self) -> anyhow::Result<()> {
        let holding = self.reservation.is_some() || self.pool.running().is_some();
        if let (true, Some(s)) = (holding, &self.base_commands) {
            s.send(BaseCommand {
                kind: BaseCommandKind::Heartbeat,
                ..Default::default()
            })?;
        }
        Ok(())
    }

    fn halt(&mut self) -> anyhow::Result<()> {
        self.reservation = None;
        let id = self.id();
        match self.settings.resource {
            Resource::Base => {
                if let Some(s) = &self.base_commands {
                    s.send(BaseCommand {
                        id,
                        kind: BaseCommandKind::Stop,
                        ..Default::default()
                    })?;
                }
            }
            Resource::Ptu => {
                if let Some(s) = &self.ptu_commands {
                    s.send(PtuCommand {
                        id,
                        kind: PtuCommandKind::Stop,
                        ..Default::default()
                    })?;
                }
            }
        }
        Ok(())
    }

    fn el_ops(
        &mut self,
        action: ActionId,
        task: u64,
        phase: ElPhase,
        ops: &[ElOp],
    ) -> anyhow::Result<()> {
        let mut waiting = Vec::new();
        // An EL that names no object watches its Action's (e.g. the human a Track human Action follows).
        let object = self
            .pool
            .action(action)
            .and_then(|a| a.target.object.or(a.info.event_object))
            .unwrap_or(0);
        for op in ops {
            let id = self.id();
            let (header, body) = match op {
                ElOp::Add(add) => {
                    let (file, body) = match &add.source {
                        ElSource::File(f) => (f.clone(), Vec::new()),
                        ElSource::Inline(def) => (
                            String::new(),
                            tasks::write::to_xml(&Document::El(def.clone()))
                                .context("writing an inline EL")?
                                .into_bytes(),
                        ),
                    };
                    (
                        ElCommandHeader {
                            id,
                            kind: ElCommandKind::Start,
                            pool: self.settings.resource,
                            task_id: add.task_id.unwrap_or(task),
                            action_id: add.action_id.unwrap_or(action),
                            el_id: add.el_id.unwrap_or(0),
                            object,
                            file: text(&file),
                        },
                        body,
                    )
                }
                ElOp::Remove(rm) => (
                    ElCommandHeader {
                        id,
                        kind: ElCommandKind::Stop,
                        pool: self.settings.resource,
                        task_id: rm.task_id.unwrap_or(task),
                        action_id: rm.action_id.unwrap_or(action),
                        el_id: rm.el_id.unwrap_or(0),
                        ..Default::default()
                    },
                    Vec::new(),
                ),
            };
            if self.el_commands.send(header, &body)? > 0 {
                waiting.push(id);
            }
        }
        let blocking = phase != ElPhase::Reverse;
        self.el_batches.push(ElBatch {
            action,
            waiting,
            deadline: Instant::now() + self.settings.el_timeout,
            blocking,
        });
        self.finish_el_batches(false)
    }

    fn control(&mut self, run: u64, kind: ControlKind) -> anyhow::Result<()> {
        if self.exec_control.send(Control { run_id: run, kind })? == 0 && kind == ControlKind::Abort
        {
            // No executor to wind down: the run is over as far as anyone can tell.
            self.step(Event::PlanResult {
                run,
                outcome: PlanOutcome::Aborted,
                elapsed_s: 0.0,
            })?;
        }
        Ok(())
    }

    fn send_to_pool(&mut self, pool: &str, cmd: PoolCommand) -> anyhow::Result<()> {
        let Some(resource) = Resource::parse(pool) else {
            eprintln!("action-pool: remote Action for unknown pool `{pool}` dropped");
            return Ok(());
        };
        if !self.other_pools.contains_key(pool) {
            let sender = Sender::open(&self.node, &self.names.pool_command(resource))?;
            self.other_pools.insert(pool.to_string(), sender);
        }
        if let Some(s) = self.other_pools.get(pool) {
            s.send(cmd)?;
        }
        Ok(())
    }

    /// Publishes the full listing when it changed (at most every tick: it can be large).
    fn publish_listing(&mut self) -> anyhow::Result<()> {
        if !self.listing_dirty {
            return Ok(());
        }
        self.listing_dirty = false;
        let listing = self
            .pool
            .listing(self.now(), LISTED_EXPLANATIONS, LISTED_CANDIDATES);
        let body = ipc_types::codec::encode(&listing);
        let header = PoolListingHeader {
            stamp: self.stamp(),
            seq: self.status_seq,
            resource: self.settings.resource,
            len: body.len() as u64,
        };
        self.listing.send(header, &body)?;
        Ok(())
    }

    fn publish_status(&mut self) -> anyhow::Result<()> {
        self.status_seq += 1;
        let running = self.pool.running();
        let running_action = running.map_or(0, |r| r.action);
        let running_def = running.and_then(|r| self.pool.action(r.action));
        let status = PoolStatus {
            stamp: self.stamp(),
            seq: self.status_seq,
            resource: self.settings.resource,
            state: if self.pool.is_robot_paused() {
                PoolRunState::RobotPaused
            } else if self.pool.is_paused() {
                PoolRunState::Paused
            } else {
                PoolRunState::Running
            },
            tasks: u32::try_from(self.pool.tasks().count()).unwrap_or(u32::MAX),
            actions: u32::try_from(self.pool.actions().count()).unwrap_or(u32::MAX),
            running_task: running_def.map_or(0, |a| a.task),
            running_action,
            running_name: Name::new(running_def.map_or("", |a| a.def.name.as_str())),
            stage: match running.map(|r| r.stage) {
                None => ActionStage::Idle,
                Some(Stage::Reserving) => ActionStage::Reserving,
                Some(Stage::ElStart) => ActionStage::ElStart,
                Some(Stage::Plan | Stage::MutualHold) => ActionStage::Plan,
                Some(Stage::ElFinal) => ActionStage::ElFinal,
            },
            selections: self.pool.selections(),
            last_selection_us: 0.0,
            t_ave_s: self.pool.t_ave(),
        };
        self.status.send(status)?;
        Ok(())
    }
}

fn pose(l: Option<[f64; 3]>) -> Pose2 {
    let l = l.unwrap_or([0.0; 3]);
    Pose2 {
        x: l[0],
        y: l[1],
        theta: l[2],
    }
}

fn push_params<const N: usize>(into: &mut StaticVec<ParamArg, N>, params: &[(String, String)]) {
    for (k, v) in params {
        if into
            .push(ParamArg {
                name: text(k),
                value: text(v),
            })
            .is_err()
        {
            eprintln!("action-pool: more than {N} parameters; `{k}` and later ones dropped");
            break;
        }
    }
}

fn mode_to_wire(m: RemoteMode) -> ipc_types::pool::RemoteMode {
    match m {
        RemoteMode::Unmonitored => ipc_types::pool::RemoteMode::Unmonitored,
        RemoteMode::Monitored => ipc_types::pool::RemoteMode::Monitored,
        RemoteMode::Mutual => ipc_types::pool::RemoteMode::Mutual,
    }
}

fn origin_to_wire(o: &Origin, me: Resource) -> RemoteOrigin {
    RemoteOrigin {
        pool: Resource::parse(&o.pool).unwrap_or(me),
        task_id: o.task,
        action_id: o.action,
        mode: mode_to_wire(o.mode),
    }
}

fn origin_from_wire(o: &RemoteOrigin) -> Origin {
    Origin {
        pool: o.pool.as_str().to_string(),
        task: o.task_id,
        action: o.action_id,
        mode: match o.mode {
            ipc_types::pool::RemoteMode::Unmonitored => RemoteMode::Unmonitored,
            ipc_types::pool::RemoteMode::Monitored => RemoteMode::Monitored,
            ipc_types::pool::RemoteMode::Mutual => RemoteMode::Mutual,
        },
    }
}

/// Opens everything, resumes the saved state and waits in the WaitSet until told to stop.
pub fn run(settings: Settings, registry: Registry) -> anyhow::Result<()> {
    ipc_types::shell::catch_stop_signals();
    let config = ipc_types::domain::config(&settings.domain, &settings.domain_root)?;
    let names = ServiceNames::new(&settings.robot)?;
    let r = settings.resource;
    let node = NodeBuilder::new()
        .name(&NodeName::new(&format!("action-pool-{}", r.as_str())).context("node name")?)
        .config(&config)
        .create::<Ipc>()
        .context("creating the iceoryx2 node")?;

    std::fs::create_dir_all(&settings.state_dir)
        .with_context(|| format!("creating {}", settings.state_dir.display()))?;
    let store = Store::new(&settings.state_dir, r.as_str());
    let mut pool = match store.load(&settings.config, &registry)? {
        Some((pool, problem)) => {
            if let Some(p) = problem {
                eprintln!("action-pool: {p}; resumed from the previous generation");
            }
            eprintln!(
                "action-pool {}: resumed {} Task(s), {} Action(s) from {}",
                r.as_str(),
                pool.tasks().count(),
                pool.actions().count(),
                store.path().display()
            );
            pool
        }
        None => ActionPool::new(settings.config.clone()),
    };
    // §5.1.1: whatever was running is undone; it is selected again. Written before anything is
    // sent, so this life's run ids are on disk as used (`RESTART_RUN_GAP`).
    pool.resume_after_restart();
    pool.begin_life();
    store.save(&pool).context("saving the pool state")?;

    let inputs = Inputs {
        commands: Receiver::open(&node, &names.pool_command(r))?,
        costs: SliceReceiver::open(&node, &names.cost_reply(r))?,
        base_state: match r {
            Resource::Base => Some(Receiver::open(&node, &names.base_state())?),
            Resource::Ptu => None,
        },
        ptu_state: match r {
            Resource::Ptu => Some(Receiver::open(&node, &names.ptu_state())?),
            Resource::Base => None,
        },
        exec_results: Receiver::open(&node, &names.exec_result(r))?,
        el_replies: Receiver::open(&node, &names.el_reply())?,
        remote: Receiver::open(&node, &names.remote_event())?,
        persisted: crate::writer::listener(&node, &names.pool_persisted(r))?,
    };
    let writer = StateWriter::start(store, config.clone(), names.pool_persisted(r))?;
    let mut core = Core {
        names: names.clone(),
        pool,
        writer,
        registry,
        loaded: Default::default(),
        clock: ipc_types::shell::RobotClock::open(&node, &names, settings.time_scale)?,
        // Ids of this life's requests (costs, reservations, EL commands) start from the wall
        // clock in nanoseconds, so a reply meant for a life before a restart never matches one.
        next_id: std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(0)),
        replies: Sender::open(&node, &names.pool_reply(r))?,
        status: Sender::open(&node, &names.pool_status(r))?,
        listing: SliceSender::open(&node, &names.pool_listing(r), 64 * 1024)?,
        listing_dirty: true,
        cost_requests: SliceSender::open(&node, &names.cost_request(r), 64)?,
        base_commands: match r {
            Resource::Base => Some(Sender::open(&node, &names.base_command())?),
            Resource::Ptu => None,
        },
        ptu_commands: match r {
            Resource::Ptu => Some(Sender::open(&node, &names.ptu_command())?),
            Resource::Base => None,
        },
        exec_run: SliceSender::open(&node, &names.exec_run(r), 16 * 1024)?,
        exec_control: Sender::open(&node, &names.exec_control(r))?,
        el_commands: SliceSender::open(&node, &names.el_command(), 4096)?,
        remote_out: Sender::open(&node, &names.remote_event())?,
        other_pools: HashMap::new(),
        reservation: None,
        cost_requests_open: HashMap::new(),
        el_batches: Vec::new(),
        status_seq: 0,
        persist_due: false,
        status_due: false,
        new_replies: Vec::new(),
        held_replies: VecDeque::new(),
        settings,
        node,
    };
    core.step(Event::Tick)?;
    core.status_due = true;
    core.flush()?;
    core.publish_listing()?;

    let waitset = WaitSetBuilder::new()
        .create::<Ipc>()
        .context("creating the WaitSet")?;
    let g_commands = waitset.attach_notification(inputs.commands.listener())?;
    let g_costs = waitset.attach_notification(inputs.costs.listener())?;
    let g_base = inputs
        .base_state
        .as_ref()
        .map(|s| waitset.attach_notification(s.listener()))
        .transpose()?;
    let g_ptu = inputs
        .ptu_state
        .as_ref()
        .map(|s| waitset.attach_notification(s.listener()))
        .transpose()?;
    let g_results = waitset.attach_notification(inputs.exec_results.listener())?;
    let g_el = waitset.attach_notification(inputs.el_replies.listener())?;
    let g_remote = waitset.attach_notification(inputs.remote.listener())?;
    let g_tick = waitset.attach_interval(Duration::from_millis(500))?;
    let g_persisted = waitset.attach_notification(&inputs.persisted)?;

    let mut failure: Option<anyhow::Error> = None;
    // Bookkeeping waiting for an answer since then.
    let mut deferred: Option<Instant> = None;
    loop {
        let timeout = deferred.map_or(IDLE_WAIT, |t| BOOKKEEPING_DELAY.saturating_sub(t.elapsed()));
        let result = waitset.wait_and_process_once_with_timeout(
            |id| {
                let mut handle = || -> anyhow::Result<()> {
                    if id.has_event_from(&g_commands) {
                        let mut cmds = Vec::new();
                        inputs.commands.drain(|c| cmds.push(c.clone()))?;
                        for c in cmds {
                            core.on_command(&c)?;
                        }
                    }
                    if id.has_event_from(&g_costs) {
                        let mut replies = Vec::new();
                        inputs.costs.drain(|h, e| replies.push((*h, e.to_vec())))?;
                        for (h, e) in replies {
                            core.on_costs(&h, &e)?;
                        }
                    }
                    if let Some(g) = &g_base
                        && id.has_event_from(g)
                        && let Some(rx) = &inputs.base_state
                    {
                        let mut states = Vec::new();
                        rx.drain(|s| states.push(*s))?;
                        for s in states {
                            core.on_base_state(&s)?;
                        }
                    }
                    if let Some(g) = &g_ptu
                        && id.has_event_from(g)
                        && let Some(rx) = &inputs.ptu_state
                    {
                        let mut states = Vec::new();
                        rx.drain(|s| states.push(*s))?;
                        for s in states {
                            core.on_ptu_state(&s)?;
                        }
                    }
                    if id.has_event_from(&g_results) {
                        let mut results = Vec::new();
                        inputs.exec_results.drain(|r| results.push(r.clone()))?;
                        for r in results {
                            core.on_result(&r)?;
                        }
                    }
                    if id.has_event_from(&g_el) {
                        let mut replies = Vec::new();
                        inputs.el_replies.drain(|r| replies.push(*r))?;
                        for r in replies {
                            core.on_el_reply(&r)?;
                        }
                    }
                    if id.has_event_from(&g_remote) {
                        let mut events = Vec::new();
                        inputs.remote.drain(|e| events.push(*e))?;
                        for e in events {
                            core.on_remote(&e)?;
                        }
                    }
                    if id.has_event_from(&g_persisted) {
                        inputs
                            .persisted
                            .try_wait(|_| {})
                            .map_err(|e| anyhow::anyhow!("state writer's event: {e:?}"))?;
                    }
                    if id.has_event_from(&g_tick) {
                        core.heartbeat()?;
                        core.finish_el_batches(true)?;
                        core.step(Event::Tick)?;
                        core.publish_listing()?;
                        // Late readers (apctl, the monitor) get the latest status and listing.
                        core.status.refresh()?;
                        core.listing.refresh()?;
                    }
                    Ok(())
                };
                match handle() {
                    Ok(()) => CallbackProgression::Continue,
                    Err(e) => {
                        failure = Some(e);
                        CallbackProgression::Stop
                    }
                }
            },
            timeout,
        );
        if let Some(e) = failure {
            return Err(e);
        }
        match result {
            Ok(WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) => break,
            Ok(_) => {}
            Err(e) => bail!("WaitSet: {e:?}"),
        }
        let since = *deferred.get_or_insert_with(Instant::now);
        if !core.awaiting_answer() || since.elapsed() >= BOOKKEEPING_DELAY {
            core.flush()?;
            deferred = None;
        }
    }
    // Stopping: what was decided is written, then acknowledged.
    core.flush()?;
    core.writer.finish()?;
    core.release_replies()?;
    eprintln!("action-pool {}: stopped", r.as_str());
    Ok(())
}
