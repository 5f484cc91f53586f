//! The iceoryx2 shell of one pool: it turns samples into calls of the [`Driver`] and what those
//! return into samples, loads the files commands name, and hands the state to the writer thread.
//! Nothing else: what the pool decides is the pool's ([`action_pool::pool`]), what it says to
//! whom, with which deadline, is its conversations' ([`action_pool::links`]), and when a reply may
//! go is the driver's. Every wait is the WaitSet's: commands, costs, the Resource's state, the
//! executor, the event-listener, the other pools, presence announcements, the writer, a slow
//! interval tick, and the earliest deadline.
//!
//! Group commit (docs/rules.md, "Reliability": no reply before its change is on disk): within one
//! wake-up, commands to other processes (cost requests, aborts, reservations, aPlans) go out as
//! the pool decides them; at the end of the wake-up the state is handed to the writer thread
//! ([`crate::writer`]), and the replies go only once it is on disk. A crash in between leaves the
//! previous state on disk and nobody told of the new one; an Action that state shows running is
//! undone on restart (§5.1.1) and the executor's stale run is pre-empted by the next. That
//! bookkeeping (status, state, replies) also waits, at most [`BOOKKEEPING_DELAY`], while an
//! answer the next decision needs is due (costs, the executor's abort).

use std::collections::{BTreeMap, HashMap};
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use crate::hal::{HalPort, pose};
use crate::writer::StateWriter;
use action_pool::driver::{Driver, Out, Reply};
use action_pool::journal::Journal;
use action_pool::links::{
    Control as LinkControl, ElCommand, HalPhase, In, LinkConfig, Links, PeerNames, Wire,
};
use action_pool::moved::Part;
use action_pool::persist::Store;
use action_pool::pool::{
    ActionPool, Command, CommandMeta, Cost, Origin, Outgoing, PlanOutcome, PoolConfig,
    RemoteNotice, Stage, TaskNotice,
};
use anyhow::Context;
use conversation::Life;
use iceoryx2::prelude::*;
use iceoryx2::waitset::{WaitSet, WaitSetGuard};
use ipc_types::base::*;
use ipc_types::channel::{Ipc, Receiver, Sender, SliceReceiver, SliceSender};
use ipc_types::el::*;
use ipc_types::executor::*;
use ipc_types::pool::*;
use ipc_types::ptu::*;
use ipc_types::services::ServiceNames;
use ipc_types::shell::Woke;
use ipc_types::{List, Message, Name, Pose2, ReplyStatus, Resource, Stamp};
use tasks::model::{Document, ElSource, RemoteMode};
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
    pub links: LinkConfig,
    /// Robot-clock seconds per wall-clock second: the pool's times (execution statistics,
    /// aging, explanations, deadlines) are robot time, like the HAL's cost estimates.
    pub time_scale: f64,
}

/// The ports a WaitSet listens on (borrowed by the WaitSet's guards, so apart from the rest).
struct Inputs {
    commands: Receiver<PoolCommand>,
    costs: SliceReceiver<CostReplyHeader, CostEstimate>,
    base_state: Option<Receiver<BaseState>>,
    ptu_state: Option<Receiver<PtuState>>,
    exec_results: Receiver<RunResult>,
    exec_status: Receiver<ExecStatus>,
    exec_progress: Receiver<Progress>,
    el_replies: Receiver<ElReply>,
    /// The other pools' replies (to this pool's remote-Action messages).
    other_replies: Vec<(Resource, Receiver<PoolReply>)>,
    presence: Receiver<ipc_types::Presence>,
    /// Woken by the state writer thread when a generation is on disk.
    persisted: iceoryx2::port::listener::Listener<Ipc>,
}

/// The WaitSet's attachments, one per input of [`Inputs`], and the slow tick.
struct Guards<'w> {
    commands: WaitSetGuard<'w, 'w, Ipc>,
    costs: WaitSetGuard<'w, 'w, Ipc>,
    base_state: Option<WaitSetGuard<'w, 'w, Ipc>>,
    ptu_state: Option<WaitSetGuard<'w, 'w, Ipc>>,
    exec_results: WaitSetGuard<'w, 'w, Ipc>,
    exec_status: WaitSetGuard<'w, 'w, Ipc>,
    exec_progress: WaitSetGuard<'w, 'w, Ipc>,
    el_replies: WaitSetGuard<'w, 'w, Ipc>,
    /// Attached only while a message to that pool is unanswered ([`Core::listen_to_pools`]).
    other_replies: Vec<Option<WaitSetGuard<'w, 'w, Ipc>>>,
    presence: WaitSetGuard<'w, 'w, Ipc>,
    persisted: WaitSetGuard<'w, 'w, Ipc>,
    tick: WaitSetGuard<'w, 'static, Ipc>,
}

impl Inputs {
    /// Opens every input of the pool of `r` (`others`: the other Resources).
    fn open(
        node: &Node<Ipc>,
        names: &ServiceNames,
        r: Resource,
        others: &[Resource],
    ) -> anyhow::Result<Self> {
        Ok(Self {
            commands: Receiver::open(node, &names.pool_command(r))?,
            costs: SliceReceiver::open(node, &names.cost_reply(r))?,
            // Every pool's costs depend on the base's pose (the root of the Resource tree, §5.1).
            base_state: Some(Receiver::open(node, &names.base_state())?),
            ptu_state: match r {
                Resource::Ptu => Some(Receiver::open(node, &names.ptu_state())?),
                Resource::Base => None,
            },
            exec_results: Receiver::open(node, &names.exec_result(r))?,
            exec_status: Receiver::open(node, &names.exec_status(r))?,
            exec_progress: Receiver::open(node, &names.exec_progress(r))?,
            el_replies: Receiver::open(node, &names.el_reply(r))?,
            other_replies: others
                .iter()
                .map(|o| Ok((*o, Receiver::open(node, &names.pool_reply(*o))?)))
                .collect::<anyhow::Result<_>>()?,
            presence: Receiver::open(node, &names.presence())?,
            persisted: crate::writer::listener(node, &names.pool_persisted(r))?,
        })
    }

    fn attach<'w>(&'w self, waitset: &'w WaitSet<Ipc>) -> anyhow::Result<Guards<'w>> {
        let optional = |rx: Option<&'w iceoryx2::port::listener::Listener<Ipc>>| {
            rx.map(|l| waitset.attach_notification(l)).transpose()
        };
        Ok(Guards {
            commands: waitset.attach_notification(self.commands.listener())?,
            costs: waitset.attach_notification(self.costs.listener())?,
            base_state: optional(self.base_state.as_ref().map(|s| s.listener()))?,
            ptu_state: optional(self.ptu_state.as_ref().map(|s| s.listener()))?,
            exec_results: waitset.attach_notification(self.exec_results.listener())?,
            exec_status: waitset.attach_notification(self.exec_status.listener())?,
            exec_progress: waitset.attach_notification(self.exec_progress.listener())?,
            el_replies: waitset.attach_notification(self.el_replies.listener())?,
            other_replies: self.other_replies.iter().map(|_| None).collect(),
            presence: waitset.attach_notification(self.presence.listener())?,
            persisted: waitset.attach_notification(&self.persisted)?,
            tick: waitset.attach_interval(TICK)?,
        })
    }
}

/// What the pool sends on, opened before its state is in (and moved into [`Core`]).
struct Outlets {
    clock: ipc_types::shell::RobotClock,
    replies: Sender<PoolReply>,
    status: Sender<PoolStatus>,
    listing: SliceSender<PoolListingHeader>,
    cost_requests: SliceSender<CostRequestHeader, CostTarget>,
    /// The Resource's HAL: base-control or ptu-control.
    hal: HalPort,
    exec_run: SliceSender<RunHeader>,
    exec_control: Sender<Control>,
    el_commands: SliceSender<ElCommandHeader>,
    other_pools: HashMap<Resource, Sender<PoolCommand>>,
}

impl Outlets {
    fn open(
        node: &Node<Ipc>,
        names: &ServiceNames,
        r: Resource,
        others: &[Resource],
        time_scale: f64,
    ) -> anyhow::Result<Self> {
        Ok(Self {
            clock: ipc_types::shell::RobotClock::open(node, names, time_scale)?,
            replies: Sender::open(node, &names.pool_reply(r))?,
            status: Sender::open(node, &names.pool_status(r))?,
            listing: SliceSender::open(node, &names.pool_listing(r), 64 * 1024)?,
            cost_requests: SliceSender::open(node, &names.cost_request(r), 64)?,
            hal: HalPort::open(node, names, r)?,
            exec_run: SliceSender::open(node, &names.exec_run(r), 16 * 1024)?,
            exec_control: Sender::open(node, &names.exec_control(r))?,
            el_commands: SliceSender::open(node, &names.el_command(), 4096)?,
            other_pools: others
                .iter()
                .map(|o| Ok((*o, Sender::open(node, &names.pool_command(*o))?)))
                .collect::<anyhow::Result<_>>()?,
        })
    }
}

struct Core {
    /// What it sends on.
    out: Outlets,
    settings: Settings,
    driver: Driver,
    writer: StateWriter,
    registry: Registry,
    /// The library directories, made once (each load used to make it anew: 7-10 µs of an EL's
    /// `addAction` on a cold cache).
    library: Library,
    loaded: std::cell::RefCell<tasks::load::LoadCache>,
    life: u64,
    /// This pool as the sender of its messages to other pools.
    sender: String,
    /// The listing changed since it was last published.
    listing_dirty: bool,
    /// How long the listing last published was [bytes]: a small one goes out with every
    /// change, a large one at most every tick.
    listing_bytes: usize,
    status_seq: u64,
    /// `apctl pool snapshot` commands waiting for a snapshot holding this record.
    snapshot_waiting: Vec<(u64, Reply)>,
}

/// How long a wake-up's bookkeeping (status, state, replies) may wait for an answer the next
/// decision needs ([`Driver::awaiting_answer`]).
const BOOKKEEPING_DELAY: Duration = Duration::from_millis(2);
/// A listing up to this long [bytes] is published with every change that publishes the status,
/// so a recording sees every Task and Action come and go (a PTU's picture lives a fraction of a
/// tick); a longer one (thousands of Actions) waits for the tick.
const EAGER_LISTING_BYTES: usize = 64 * 1024;
/// The slow tick: deadlines, the deadman's heartbeat, peers' deaths, late readers.
const TICK: Duration = Duration::from_millis(500);

/// Selections, and candidates per selection, the published listing carries.
const LISTED_EXPLANATIONS: usize = 16;
const LISTED_CANDIDATES: usize = 64;

fn text<const N: usize>(s: &str) -> ipc_types::Text<N> {
    ipc_types::Text::new(s)
}

impl Core {
    fn now(&self) -> f64 {
        self.out.clock.now()
    }

    fn stamp(&self) -> Stamp {
        Stamp::from_secs_f64(self.out.clock.now())
    }

    /// Loads a library file the way validation does; every problem in one message. A file loaded
    /// before is reused while neither it nor a file it refers to changed.
    fn load(&self, file: &str) -> Result<Document, String> {
        let library = &self.library;
        let doc = self.loaded.borrow_mut().load_reference(library, file, || {
            Loader::new(library.clone(), &self.registry)
        })?;
        Ok((*doc).clone())
    }

    // ---------------------------------------------------------------------------- inputs

    fn on_command(&mut self, c: &PoolCommand) -> anyhow::Result<()> {
        let meta = CommandMeta {
            sender: c.sender.as_str().to_string(),
            id: c.id,
        };
        if c.kind.known() == PoolCommandKind::Snapshot {
            // The writer thread writes it; answered once on disk ([`Self::release_replies`]).
            let seq = self.writer.snapshot()?;
            self.snapshot_waiting.push((
                seq,
                Reply {
                    meta,
                    kind: PoolCommandKind::Snapshot,
                    attempt: c.attempt,
                    status: ReplyStatus::Ok,
                    ids: Vec::new(),
                    message: String::new(),
                },
            ));
            return Ok(());
        }
        let decoded = self.decode(c);
        let now = self.now();
        let outs = self
            .driver
            .command(meta, c.kind.known(), c.attempt, decoded, now);
        self.carry_out(outs)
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
        Ok(match c.kind.known() {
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
                        origin: origin_from_wire(&c.origin)?,
                        params,
                        event_object,
                    }
                } else {
                    Command::AddAction {
                        file,
                        action,
                        task: (c.task_id != 0).then_some(c.task_id),
                        join_set: c.join_set.known(),
                        priority,
                        params,
                        event_object,
                        location: c
                            .has_location
                            .then(|| vec![c.location.x, c.location.y, c.location.theta]),
                        // An EL of another pool's Task names it as the origin (§5.7.2).
                        from_task: (c.task_id == 0
                            && c.origin.task_id != 0
                            && c.origin.pool != self.settings.resource)
                            .then(|| (c.origin.pool.as_str().to_string(), c.origin.task_id)),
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
                origin: origin_from_wire(&c.origin)?,
            },
            PoolCommandKind::RemoteNotice => Command::RemoteNotice {
                origin: origin_from_wire(&c.origin)?,
                notice: match c.notice {
                    NOTICE_STARTED => RemoteNotice::Started,
                    NOTICE_INTERRUPTED => RemoteNotice::Interrupted,
                    NOTICE_DONE => RemoteNotice::Done,
                    NOTICE_REMOVED => RemoteNotice::Removed,
                    other => return Err(format!("no remote notice {other}")),
                },
            },
            PoolCommandKind::AddEl => {
                let Document::El(_) = self.load(&file)? else {
                    return Err(format!("`{file}` is not an EL (ELheader)"));
                };
                Command::AddEl {
                    task: c.task_id,
                    file,
                    el_id: c.el_id,
                }
            }
            PoolCommandKind::RemoveEl => Command::RemoveEl {
                task: c.task_id,
                el_id: c.el_id,
            },
            // Answered by the shell before it reaches here.
            PoolCommandKind::Snapshot => Command::Ping,
            PoolCommandKind::ActionError => Command::ActionError {
                action: c.action_id,
                serious: match c.notice {
                    ERROR_RECOVERABLE => false,
                    ERROR_SERIOUS => true,
                    other => return Err(format!("no error severity {other}")),
                },
                message: c.message.as_str().to_string(),
            },
            PoolCommandKind::TaskNotice => Command::OriginTask {
                pool: c.origin.pool.as_str().to_string(),
                task: c.origin.task_id,
                notice: match c.notice {
                    TASK_PAUSED => TaskNotice::Paused,
                    TASK_RESUMED => TaskNotice::Resumed,
                    TASK_REMOVED => TaskNotice::Removed,
                    other => return Err(format!("no Task notice {other}")),
                },
            },
        })
    }

    fn input(&mut self, input: In) -> anyhow::Result<()> {
        let now = self.now();
        let outs = self.driver.input(input, now);
        self.carry_out(outs)
    }

    fn on_costs(&mut self, h: &CostReplyHeader, estimates: &[CostEstimate]) -> anyhow::Result<()> {
        let costs = estimates
            .iter()
            .map(|e| Cost {
                action: e.action_id,
                mean: e.mean_s,
                variance: e.variance_s2,
                reachable: e.reachable.known(),
            })
            .collect();
        self.input(In::CostReply {
            life: Life::from_raw(h.life),
            id: h.id,
            costs,
        })
    }

    fn on_base_state(&mut self, s: &BaseState) -> anyhow::Result<()> {
        let now = self.now();
        let p = s.pose.pose;
        let outs = self
            .driver
            .resource_at(Part::Base, [p.x, p.y, p.theta], now);
        self.carry_out(outs)?;
        if self.settings.resource != Resource::Base {
            // The PTU pool hears the base only for where it is (its costs depend on it).
            return Ok(());
        }
        let phase = match s.goal_status.known() {
            GoalStatus::Active => HalPhase::Active,
            GoalStatus::Reached => HalPhase::Reached,
            GoalStatus::Failed => HalPhase::Failed,
            GoalStatus::None => HalPhase::Other,
        };
        self.input(In::HalState {
            life: Life::from_raw(s.life),
            command: s.goal_id,
            phase,
            message: s.message.as_str().to_string(),
        })
    }

    fn on_ptu_state(&mut self, s: &PtuState) -> anyhow::Result<()> {
        let now = self.now();
        let outs = self
            .driver
            .resource_at(Part::Ptu, [s.pan, s.tilt, s.zoom], now);
        self.carry_out(outs)?;
        let phase = match s.status.known() {
            PtuStatus::OnTarget | PtuStatus::Tracking => HalPhase::Reached,
            PtuStatus::Failed => HalPhase::Failed,
            PtuStatus::Slewing => HalPhase::Active,
            PtuStatus::Idle => HalPhase::Other,
        };
        self.input(In::HalState {
            life: Life::from_raw(s.life),
            command: s.command_id,
            phase,
            message: s.message.as_str().to_string(),
        })
    }

    fn on_result(&mut self, r: &RunResult) -> anyhow::Result<()> {
        let outcome = match r.outcome.known() {
            Outcome::Succeeded => PlanOutcome::Succeeded,
            Outcome::Aborted => PlanOutcome::Aborted,
            Outcome::Failed => PlanOutcome::Failed {
                recoverable: r.severity == Severity::Recoverable,
                message: r.message.as_str().to_string(),
            },
        };
        self.input(In::RunResult {
            life: Life::from_raw(r.life),
            run: r.run_id,
            outcome,
            elapsed_s: r.elapsed_s,
        })
    }

    fn on_el_reply(&mut self, r: &ElReply) -> anyhow::Result<()> {
        self.input(In::ElReply {
            life: Life::from_raw(r.life),
            id: r.id,
            ok: r.status != ReplyStatus::Rejected,
            message: r.message.as_str().to_string(),
        })
    }

    fn on_presence(&mut self, p: &ipc_types::Presence) -> anyhow::Result<()> {
        let node = p.node.as_str().to_string();
        match p.ready() {
            Some(true) => self.input(In::Presence {
                node,
                life: Life::from_raw(p.life),
            }),
            Some(false) => self.input(In::Gone { node }),
            None => {
                tracing::warn!(
                    "presence of `{node}` with no such state ({}) dropped",
                    p.state
                );
                Ok(())
            }
        }
    }

    /// Every input that woke the process, in a fixed order: presence first (a peer's new life
    /// before its messages), then commands, costs, the Resources' states, the executor (its
    /// result first), the event-listener, the other pools, the writer.
    fn on_inputs(&mut self, i: &Inputs, g: &Guards, woke: &Woke<'_, Ipc>) -> anyhow::Result<()> {
        if woke.by(&g.presence) {
            for p in take(&i.presence)? {
                self.on_presence(&p)?;
            }
        }
        if woke.by(&g.commands) {
            for c in take(&i.commands)? {
                self.on_command(&c)?;
            }
        }
        if woke.by(&g.costs) {
            let mut replies = Vec::new();
            i.costs.drain(|h, e| replies.push((*h, e.to_vec())))?;
            for (h, e) in replies {
                self.on_costs(&h, &e)?;
            }
        }
        if let (Some(g), Some(rx)) = (&g.base_state, &i.base_state)
            && woke.by(g)
        {
            for s in take(rx)? {
                self.on_base_state(&s)?;
            }
        }
        if let (Some(g), Some(rx)) = (&g.ptu_state, &i.ptu_state)
            && woke.by(g)
        {
            for s in take(rx)? {
                self.on_ptu_state(&s)?;
            }
        }
        // The executor's result before its status and reports, which only mark a run taken up
        // (a run's id is never reused, so one that ended stays ended): the decision that follows
        // a result (the next Action's reservation) is what the robot waits on.
        if woke.by(&g.exec_results) {
            for r in take(&i.exec_results)? {
                self.on_result(&r)?;
            }
        }
        if woke.by(&g.exec_status) {
            for s in take(&i.exec_status)? {
                self.input(In::ExecStatus {
                    life: Life::from_raw(s.life),
                    run: s.run_id,
                })?;
            }
        }
        if woke.by(&g.exec_progress) {
            for p in take(&i.exec_progress)? {
                self.input(In::Progress {
                    life: Life::from_raw(p.life),
                    run: p.run_id,
                })?;
            }
        }
        if woke.by(&g.el_replies) {
            for r in take(&i.el_replies)? {
                // The event-listener answers each pool on its own channel; a reply naming
                // another pool is no answer to this one (any process can write there).
                if r.pool == self.settings.resource {
                    self.on_el_reply(&r)?;
                }
            }
        }
        for ((pool, rx), g) in i.other_replies.iter().zip(&g.other_replies) {
            if g.as_ref().is_some_and(|g| woke.by(g)) {
                for rep in take(rx)? {
                    self.on_pool_reply(*pool, &rep)?;
                }
            }
        }
        if woke.by(&g.persisted) {
            i.persisted
                .try_wait(|_| {})
                .map_err(|e| anyhow::anyhow!("state writer's event: {e:?}"))?;
        }
        Ok(())
    }

    /// Another pool's reply: only those to this pool's own messages.
    fn on_pool_reply(&mut self, pool: Resource, rep: &PoolReply) -> anyhow::Result<()> {
        if rep.sender.as_str() != self.sender {
            return Ok(());
        }
        self.input(In::PoolReply {
            pool: pool.as_str().to_string(),
            life: Life::from_raw(rep.life),
            id: rep.id,
            ok: rep.status != ReplyStatus::Rejected,
            message: rep.message.as_str().to_string(),
        })
    }

    /// Listens to another pool's replies only while a message to it is unanswered.
    fn listen_to_pools<'w>(
        &self,
        i: &'w Inputs,
        waitset: &'w WaitSet<Ipc>,
        g: &mut Guards<'w>,
    ) -> anyhow::Result<()> {
        for ((pool, rx), g) in i.other_replies.iter().zip(&mut g.other_replies) {
            let wanted = self.driver.links().waits_on_pool(pool.as_str());
            ipc_types::shell::attach_while(waitset, rx.listener(), wanted, g)?;
        }
        Ok(())
    }

    // ---------------------------------------------------------------------------- outputs

    /// Sends what a step decided: first what the Resource's HAL and the executor wait on, then
    /// what goes to the event-listener and the other pools, the log last. On two cores a woken
    /// receiver often takes this process's core at once, so a message to an onlooker sent first
    /// delays the one the robot's reaction waits for (docs/reaction-chain.md).
    fn carry_out(&mut self, mut outs: Vec<Out>) -> anyhow::Result<()> {
        outs.sort_by_key(|o| match o {
            Out::Send(
                Wire::Costs { .. }
                | Wire::Reserve { .. }
                | Wire::Halt { .. }
                | Wire::Run { .. }
                | Wire::Control { .. },
            ) => 0,
            Out::Send(Wire::El { .. } | Wire::ToPool { .. }) => 1,
            Out::Status | Out::Log(_) => 2,
        });
        for o in outs {
            match o {
                Out::Send(w) => self.send(w)?,
                Out::Status => self.listing_dirty = true,
                Out::Log(m) => tracing::info!("{m}"),
            }
        }
        Ok(())
    }

    fn send(&mut self, w: Wire) -> anyhow::Result<()> {
        match w {
            Wire::Costs { id, targets } => {
                let body: Vec<CostTarget> = targets
                    .iter()
                    .map(|(action, t)| CostTarget {
                        action_id: *action,
                        target: pose(t.location),
                        object: t.object.unwrap_or(0),
                    })
                    .collect();
                let header = CostRequestHeader {
                    life: self.life,
                    id,
                    from: Pose2::default(),
                };
                self.out.cost_requests.send(header, &body)?;
            }
            Wire::Reserve { id, target } => self.out.hal.reserve(self.life, id, &target)?,
            Wire::Halt { id } => self.out.hal.halt(self.life, id)?,
            Wire::Run { run, request } => {
                let xml = tasks::write::to_xml(&Document::Action((*request.def).clone()))
                    .context("writing the aPlan for the executor")?;
                let mut header = RunHeader {
                    life: self.life,
                    run_id: run,
                    task_id: request.task,
                    action_id: request.action,
                    object: request.object.unwrap_or(0),
                    location: pose(request.target.location),
                    action_file: text(&request.file),
                    ..Default::default()
                };
                push_params(&mut header.params, &request.params);
                self.out.exec_run.send(header, xml.as_bytes())?;
            }
            Wire::Control { run, control } => {
                self.out.exec_control.send(Control {
                    life: self.life,
                    run_id: run,
                    kind: match control {
                        LinkControl::Pause => ControlKind::Pause.into(),
                        LinkControl::Continue => ControlKind::Continue.into(),
                        LinkControl::Abort => ControlKind::Abort.into(),
                    },
                })?;
            }
            Wire::El { id, command } => self.el(id, command)?,
            Wire::ToPool {
                id,
                attempt,
                message,
            } => self.send_to_pool(id, attempt, message)?,
        }
        Ok(())
    }

    fn el(&mut self, id: u64, command: ElCommand) -> anyhow::Result<()> {
        let mut header = ElCommandHeader {
            life: self.life,
            id,
            pool: self.settings.resource.into(),
            ..Default::default()
        };
        let body = match command {
            ElCommand::Start {
                task,
                action,
                el_id,
                source,
                object,
            } => {
                header.kind = ElCommandKind::Start.into();
                header.task_id = task;
                header.action_id = action;
                header.el_id = el_id;
                header.object = object.unwrap_or(0);
                match source {
                    ElSource::File(f) => {
                        header.file = text(&f);
                        Vec::new()
                    }
                    ElSource::Inline(def) => tasks::write::to_xml(&Document::El(def))
                        .context("writing an inline EL")?
                        .into_bytes(),
                }
            }
            ElCommand::Stop {
                task,
                action,
                el_id,
            } => {
                header.kind = ElCommandKind::Stop.into();
                header.task_id = task;
                header.action_id = action;
                header.el_id = el_id;
                Vec::new()
            }
            ElCommand::StopTask { task } => {
                header.kind = ElCommandKind::StopTask.into();
                header.task_id = task;
                Vec::new()
            }
            ElCommand::Sync { wanted } => {
                header.kind = ElCommandKind::Sync.into();
                let mut els = Vec::with_capacity(wanted.len());
                for w in wanted {
                    let (file, inline) = match w.source {
                        ElSource::File(f) => (f, None),
                        ElSource::Inline(def) => (
                            String::new(),
                            Some(
                                tasks::write::to_xml(&Document::El(def))
                                    .context("writing an inline EL")?,
                            ),
                        ),
                    };
                    els.push(ipc_types::listing::WantedEl {
                        task: w.task,
                        action: w.action,
                        el_id: w.el_id,
                        file,
                        inline,
                        object: w.object.unwrap_or(0),
                    });
                }
                ipc_types::codec::encode(&ipc_types::listing::WantedEls { els })
            }
        };
        self.out.el_commands.send(header, &body)?;
        Ok(())
    }

    fn send_to_pool(&mut self, id: u64, attempt: u32, message: Outgoing) -> anyhow::Result<()> {
        let mut cmd = PoolCommand {
            life: self.life,
            id,
            attempt,
            sender: text(&self.sender),
            ..Default::default()
        };
        let pool = message.pool().to_string();
        match message {
            Outgoing::AddRemote {
                file,
                origin,
                params,
                event_object,
                ..
            } => {
                cmd.kind = PoolCommandKind::AddRemoteAction.into();
                cmd.file = text(&file);
                cmd.event_object = event_object.unwrap_or(0);
                cmd.origin = origin_to_wire(&origin, self.settings.resource);
                push_params(&mut cmd.params, &params);
            }
            Outgoing::RemoveRemote { origin, .. } => {
                cmd.kind = PoolCommandKind::RemoveRemoteAction.into();
                cmd.origin = origin_to_wire(&origin, self.settings.resource);
            }
            Outgoing::TaskNotice { task, notice, .. } => {
                cmd.kind = PoolCommandKind::TaskNotice.into();
                cmd.origin = RemoteOrigin {
                    pool: self.settings.resource.into(),
                    task_id: task,
                    ..Default::default()
                };
                cmd.notice = match notice {
                    TaskNotice::Paused => TASK_PAUSED,
                    TaskNotice::Resumed => TASK_RESUMED,
                    TaskNotice::Removed => TASK_REMOVED,
                };
            }
            Outgoing::Notice { origin, notice } => {
                cmd.kind = PoolCommandKind::RemoteNotice.into();
                cmd.origin = origin_to_wire(&origin, self.settings.resource);
                cmd.notice = match notice {
                    RemoteNotice::Started => NOTICE_STARTED,
                    RemoteNotice::Interrupted => NOTICE_INTERRUPTED,
                    RemoteNotice::Done => NOTICE_DONE,
                    RemoteNotice::Removed => NOTICE_REMOVED,
                };
            }
        }
        let Some(resource) = Resource::parse(&pool) else {
            tracing::warn!("message for unknown pool `{pool}` dropped");
            return Ok(());
        };
        if let Some(s) = self.out.other_pools.get(&resource) {
            s.send(cmd)?;
        }
        Ok(())
    }

    /// Keeps base-control's deadman fed while this pool holds the base (reserving or running an
    /// Action): should the pool die, the base stops on its own.
    fn heartbeat(&mut self) -> anyhow::Result<()> {
        if self.driver.holding() {
            self.out.hal.heartbeat(self.life)?;
        }
        Ok(())
    }

    fn tick(&mut self) -> anyhow::Result<()> {
        let now = self.now();
        let outs = self.driver.tick(now);
        self.carry_out(outs)
    }

    /// The bookkeeping after a wake-up: the status if it changed, the state handed to the
    /// writer if it changed, then the replies whose state is on disk.
    fn flush(&mut self) -> anyhow::Result<()> {
        let f = self.driver.flush();
        if f.status {
            self.publish_status()?;
        }
        let generation = match f.state {
            Some(changes) => self.writer.submit(changes)?,
            None => self.writer.submitted(),
        };
        self.driver.submitted(generation);
        self.release_replies()?;
        // After the replies: a reader of the listing is an onlooker, a reply's sender waits.
        if f.status && self.listing_bytes <= EAGER_LISTING_BYTES {
            self.publish_listing()?;
        }
        Ok(())
    }

    /// Sends the replies whose state is on disk. A failed write is an error: the process ends,
    /// the supervisor restarts it from the last state on disk, and those replies are never sent.
    fn release_replies(&mut self) -> anyhow::Result<()> {
        let durable = self.writer.durable()?;
        let mut ready = self.driver.durable(durable);
        if let Some(&done) = self.writer.take_snapshots().iter().max() {
            let path = self.writer_path();
            let (now, later) = std::mem::take(&mut self.snapshot_waiting)
                .into_iter()
                .partition::<Vec<_>, _>(|(seq, _)| *seq <= done);
            self.snapshot_waiting = later;
            ready.extend(now.into_iter().map(|(_, mut r)| {
                r.message = format!("{path} (holds journal record {done})");
                r
            }));
        }
        for r in ready {
            if let Err(e) = self.out.replies.send(self.wire_reply(&r)) {
                tracing::warn!("reply not sent: {e}");
            }
        }
        Ok(())
    }

    /// The snapshot's path.
    fn writer_path(&self) -> String {
        Store::new(&self.settings.state_dir, self.settings.resource.as_str())
            .path()
            .display()
            .to_string()
    }

    fn wire_reply(&self, r: &Reply) -> PoolReply {
        let mut w = PoolReply {
            life: self.life,
            id: r.meta.id,
            sender: text(&r.meta.sender),
            kind: r.kind.into(),
            attempt: r.attempt,
            status: r.status.into(),
            message: Message::new(&r.message),
            ..Default::default()
        };
        let ids: &[u64] = match r.kind {
            // The Action it made, then the Task it is in.
            PoolCommandKind::AddAction | PoolCommandKind::AddRemoteAction if !r.ids.is_empty() => {
                w.action_id = r.ids[0];
                &r.ids[1..]
            }
            _ => &r.ids,
        };
        for id in ids {
            if w.task_ids.push(*id).is_err() {
                break;
            }
        }
        w
    }

    /// Publishes the full listing when it changed.
    fn publish_listing(&mut self) -> anyhow::Result<()> {
        if !self.listing_dirty {
            return Ok(());
        }
        self.listing_dirty = false;
        let listing =
            self.driver
                .pool()
                .listing(self.now(), LISTED_EXPLANATIONS, LISTED_CANDIDATES);
        let body = ipc_types::codec::encode(&listing);
        self.listing_bytes = body.len();
        let header = PoolListingHeader {
            life: self.life,
            stamp: self.stamp(),
            seq: self.status_seq,
            resource: self.settings.resource.into(),
            len: body.len() as u64,
        };
        self.out.listing.send(header, &body)?;
        Ok(())
    }

    fn publish_status(&mut self) -> anyhow::Result<()> {
        self.status_seq += 1;
        let pool = self.driver.pool();
        let running = pool.running();
        let running_action = running.map_or(0, |r| r.action);
        let running_def = running.and_then(|r| pool.action(r.action));
        let status = PoolStatus {
            life: self.life,
            stamp: self.stamp(),
            seq: self.status_seq,
            resource: self.settings.resource.into(),
            state: if pool.is_robot_paused() {
                PoolRunState::RobotPaused.into()
            } else if pool.is_paused() {
                PoolRunState::Paused.into()
            } else {
                PoolRunState::Running.into()
            },
            tasks: u32::try_from(pool.task_count()).unwrap_or(u32::MAX),
            actions: u32::try_from(pool.action_count()).unwrap_or(u32::MAX),
            running_task: running_def.map_or(0, |a| a.task),
            running_action,
            running_name: Name::new(running_def.map_or("", |a| a.def.name.as_str())),
            stage: match running.map(|r| r.stage) {
                None => ActionStage::Idle.into(),
                Some(Stage::Reserving) => ActionStage::Reserving.into(),
                Some(Stage::ElStart) => ActionStage::ElStart.into(),
                Some(Stage::Plan | Stage::MutualHold) => ActionStage::Plan.into(),
                Some(Stage::ElFinal) => ActionStage::ElFinal.into(),
            },
            stage_since: Stamp::from_secs_f64(running.map_or(0.0, |r| r.stage_since.max(0.0))),
            selections: pool.selections(),
            last_selection_us: self.driver.last_selection_us() as f32,
            t_ave_s: pool.t_ave(),
        };
        self.out.status.send(status)?;
        Ok(())
    }
}

fn push_params<const N: usize>(into: &mut List<ParamArg, N>, params: &[(String, String)]) {
    for (k, v) in params {
        if into
            .push(ParamArg {
                name: text(k),
                value: text(v),
            })
            .is_err()
        {
            tracing::warn!("more than {N} parameters; `{k}` and later ones dropped");
            break;
        }
    }
}

/// Each remote mode and its wire value (`MODE_`), one table read both ways.
const MODES: [(RemoteMode, u32); 3] = [
    (RemoteMode::Unmonitored, MODE_UNMONITORED),
    (RemoteMode::Monitored, MODE_MONITORED),
    (RemoteMode::Mutual, MODE_MUTUAL),
];

fn origin_to_wire(o: &Origin, me: Resource) -> RemoteOrigin {
    RemoteOrigin {
        pool: Resource::parse(&o.pool).unwrap_or(me).into(),
        task_id: o.task,
        action_id: o.action,
        mode: MODES
            .iter()
            .find(|(m, _)| *m == o.mode)
            .map_or(0, |(_, w)| *w),
    }
}

/// A received origin; an unknown mode is refused (any process can write any bytes there).
fn origin_from_wire(o: &RemoteOrigin) -> Result<Origin, String> {
    let Some((mode, _)) = MODES.iter().find(|(_, w)| *w == o.mode) else {
        return Err(format!("no remote mode {}", o.mode));
    };
    Ok(Origin {
        pool: o.pool.as_str().to_string(),
        task: o.task_id,
        action: o.action_id,
        mode: *mode,
    })
}

/// Drains a receiver into a vector (the samples are handled after the borrow ends).
fn take<T: Clone + std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + ipc_types::wire::Checked>(
    rx: &Receiver<T>,
) -> anyhow::Result<Vec<T>> {
    let mut v = Vec::new();
    rx.drain(|x| v.push(x.clone()))?;
    Ok(v)
}

/// Opens everything, resumes the saved state and waits in the WaitSet until told to stop.
pub fn run(settings: Settings, registry: Registry) -> anyhow::Result<()> {
    ipc_types::shell::catch_stop_signals();
    let config = ipc_types::domain::config(&settings.domain, &settings.domain_root)?;
    let names = ServiceNames::new(&settings.robot)?;
    let r = settings.resource;
    let node_name = format!("action-pool-{}", r.as_str());
    let life = Life::random();
    std::fs::create_dir_all(&settings.state_dir)
        .with_context(|| format!("creating {}", settings.state_dir.display()))?;
    let store = Store::new(&settings.state_dir, r.as_str());
    let others: Vec<Resource> = Resource::ALL.into_iter().filter(|o| *o != r).collect();
    // The saved state is read on a thread of its own while the node is made and the ports and
    // the presence channel are opened (making the node after a predecessor was killed cleans up
    // what it left, unless the launcher did first, which takes about as long as reading a state
    // of thousands of Actions). Nothing is read or sent before the state is in. The node is kept
    // to the end: every port is of it.
    let (recovered, load_time, _node, inputs, out, presence) =
        std::thread::scope(|s| -> anyhow::Result<_> {
            let reading = s.spawn(|| {
                let started = Instant::now();
                store
                    .recover(&settings.config, &registry)
                    .map(|r| (r, started.elapsed()))
            });
            let node = NodeBuilder::new()
                .name(&NodeName::new(&node_name).context("node name")?)
                .config(&config)
                .create::<Ipc>()
                .context("creating the iceoryx2 node")?;
            let inputs = Inputs::open(&node, &names, r, &others)?;
            let out = Outlets::open(&node, &names, r, &others, settings.time_scale)?;
            let presence = ipc_types::shell::Presence::open(&node, &names, &node_name, life.get())?;
            let (recovered, load_time) = reading
                .join()
                .map_err(|_| anyhow::anyhow!("reading the saved state panicked"))??;
            Ok((recovered, load_time, node, inputs, out, presence))
        })?;
    for p in &recovered.problems {
        tracing::info!("{p}");
    }
    let mut pool = match recovered.pool {
        Some(pool) => {
            tracing::info!(
                "resumed {} Task(s), {} Action(s) from {} and {} journal record(s) in {:.1} ms",
                pool.task_count(),
                pool.action_count(),
                store.path().display(),
                recovered.replayed,
                load_time.as_secs_f64() * 1e3,
            );
            pool
        }
        None => ActionPool::new(settings.config.clone()),
    };
    // §5.1.1: whatever was running is undone; it is selected again.
    pool.resume_after_restart();
    pool.begin_life(life);

    let other_names: Vec<&str> = others.iter().map(|o| o.as_str()).collect();
    let peers = PeerNames::of(r.as_str(), &other_names);
    let mut watch_names = vec![
        peers.hal.clone(),
        peers.executor.clone(),
        peers.event_listener.clone(),
    ];
    watch_names.extend(peers.pools.values().cloned());
    let watch = ipc_types::peers::PeerWatch::new(&watch_names)?;
    let links = Links::new(life, peers, settings.links);

    // The new life's journal starts with whatever the load itself changed (the running Action
    // undone); the writer keeps the state as elements from there on.
    let mut journaled = action_pool::persist::Journaled::of(&pool);
    let first = action_pool::persist::changes(&mut pool, &mut journaled);
    let journal = Journal::open(
        store,
        recovered.header,
        recovered.entries,
        recovered.seq,
        recovered.snapshot_seq,
    )?;
    let mut writer = StateWriter::start(journal, config.clone(), names.pool_persisted(r))?;
    writer.submit(first)?;
    let mut core = Core {
        driver: Driver::new(pool, links),
        writer,
        registry,
        library: Library::new(settings.library.iter().cloned()),
        loaded: Default::default(),
        out,
        life: life.get(),
        sender: format!("pool/{}", r.as_str()),
        listing_dirty: true,
        // Not known before the first listing: that one goes out once the pool is ready (a
        // listing of thousands of Actions takes milliseconds to make), not with the first flush.
        listing_bytes: usize::MAX,
        status_seq: 0,
        snapshot_waiting: Vec::new(),
        settings,
    };
    let now = core.now();
    let outs = core.driver.start(now);
    core.carry_out(outs)?;
    core.flush()?;

    let waitset = WaitSetBuilder::new()
        .create::<Ipc>()
        .context("creating the WaitSet")?;
    let mut guards = inputs.attach(&waitset)?;
    // A peer's death wakes the pool at once (its pidfd); one that was down is looked for again
    // at each tick.
    let g_peers = waitset.attach_notification(&watch)?;
    presence.ready()?;
    tracing::info!("ready (life {life})");
    core.publish_listing()?;

    // Bookkeeping waiting for an answer since then.
    let mut deferred: Option<Instant> = None;
    ipc_types::shell::serve_until(&waitset, |woke| {
        core.on_inputs(&inputs, &guards, &woke)?;
        let ticked = woke.by(&guards.tick);
        if ticked || woke.by(&g_peers) {
            for node in watch.dead(&config)? {
                tracing::info!("`{node}` died");
                core.input(In::Gone { node })?;
            }
        }
        if ticked {
            core.heartbeat()?;
            core.tick()?;
            core.publish_listing()?;
            // Late readers (apctl, the monitor) get the latest status and listing.
            core.out.status.refresh()?;
            core.out.listing.refresh()?;
            presence.refresh();
        }
        if core.driver.poll_timeout().is_some_and(|t| core.now() >= t) {
            core.tick()?;
        }
        let since = *deferred.get_or_insert_with(Instant::now);
        if !core.driver.awaiting_answer() || since.elapsed() >= BOOKKEEPING_DELAY {
            core.flush()?;
            deferred = None;
        }
        core.listen_to_pools(&inputs, &waitset, &mut guards)?;
        let mut timeout = deferred.map_or(Duration::MAX, |t| {
            BOOKKEEPING_DELAY.saturating_sub(t.elapsed())
        });
        if let Some(t) = core.driver.poll_timeout() {
            timeout = timeout.min(core.out.clock.until(t));
        }
        Ok(ControlFlow::Continue(timeout))
    })?;
    // Stopping: what was decided is written, then acknowledged.
    let _ = presence.stopping();
    core.flush()?;
    core.writer.finish()?;
    core.release_replies()?;
    tracing::info!("stopped");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_remote_mode_crosses_the_wire_and_an_unknown_one_is_refused() {
        for (mode, _) in MODES {
            let o = Origin {
                pool: "ptu".into(),
                task: 4,
                action: 9,
                mode,
            };
            let back = origin_from_wire(&origin_to_wire(&o, Resource::Base)).expect("known mode");
            assert_eq!((back.pool.as_str(), back.task, back.action), ("ptu", 4, 9));
            assert_eq!(back.mode, mode);
        }
        let hostile = RemoteOrigin {
            mode: 7,
            ..Default::default()
        };
        let e = origin_from_wire(&hostile).expect_err("mode 7 is no mode");
        assert!(e.contains("no remote mode 7"), "{e}");
    }
}
