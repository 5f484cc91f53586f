//! The Action pool of one Resource as a state machine with no IO (thesis §5.1–5.7).
//!
//! [`ActionPool::step`] takes one [`Event`] — a command, costs from the Resource, the end of a
//! reservation, of EL interactions or of an aPlan, a notice about a remote Action, a tick — and
//! returns the [`Output`]s the shell carries out: reserve the Resource, start or stop ELs, run,
//! pause or abort an aPlan, send remote Actions, reply, persist. When the state changed, the first
//! output is [`Output::Persist`]: the shell writes the new state before any reply goes out (it
//! may send commands to other processes first; see the shell's group commit).
//!
//! An Action goes through the stages of §5.7.2: the reservation (the context switch, §5.1.1), the
//! EL interactions before the aPlan (ELstart), the aPlan, the EL interactions after it (ELfinal).
//! Interrupted, it is undone and later starts again from its reservation.

mod commands;
mod dense;
mod remote;
mod selection;
mod stages;
mod tplan;
mod tracked;

pub use dense::Targets;
pub use tracked::Tracked;

use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet, VecDeque};

use peer_protocol::{Life, RequestIds};
use tasks::model::{
    Action, EVENT_TARGET, ElOp, ElRemove, ElSource, ObjectRef, RemoteMode, Task, TaskEntry,
};

use crate::select::{EXPLORATION_WEIGHT, Explanation, Policy, Rng, Terms, roulette};
use crate::stats::{Estimate, KindStats};

pub type TaskId = u64;
pub type ActionId = u64;

/// The world-model id of the robot itself: an Action reserving at it needs no Resource motion
/// (§7.2.2: "a reference to the robot itself is used for Actions … where the Resource is irrelevant").
pub const ROBOT_OBJECT: u64 = 1;

/// Tunables of one pool.
#[derive(Debug, Clone, PartialEq)]
pub struct PoolConfig {
    /// The Resource's name (`base`, `ptu`): the origin named in remote Actions.
    pub resource: String,
    pub policy: Policy,
    pub seed: u64,
    /// Added to a Task's priority when its first Action executes (§5.2 focus).
    pub focus_raise: f64,
    /// Added to an Action's priority per second it has waited (§5.2 aging); 0 turns it off.
    pub aging_per_s: f64,
    /// Static wind-up estimate of the running Action, t_w and v_w (§5.2).
    pub wind_up: (f64, f64),
    /// t_ave before any context switch was measured [s].
    pub t_ave_initial: f64,
    /// Weight of each measured context switch in t_ave.
    pub t_ave_lambda: f64,
    /// `lambda` for Actions that do not give one.
    pub default_lambda: f64,
    /// `time` for Actions that do not give one.
    pub default_time: (f64, f64),
    /// Selections whose explanation is kept.
    pub explanations: usize,
    /// At most this many candidates' terms are kept over all explanations (the latest always).
    pub explanation_terms: usize,
    /// Command ids remembered to ignore duplicates.
    pub remembered_commands: usize,
    /// A selection uses the costs it has when every candidate's is at most this old [s of robot
    /// time], instead of asking the Resource again: a Resource moves for at most that long in
    /// between, so the estimate is off by at most about that. A pre-emption then reserves the
    /// new Action as soon as the old one is undone, without a second round trip. 0: always ask.
    pub cost_reuse_s: f64,
    /// How long the stages that wait on another process may take.
    pub deadlines: Deadlines,
    /// The robot's other pools: told when a Task of this pool is paused, resumed or removed, as
    /// its ELs may have added Actions there (§5.7.2).
    pub other_pools: Vec<String>,
    /// The named free places of the robot's world (x, y, θ), where an Action's `place` reserves
    /// the Resource (§7.2.1); empty: the pool knows none.
    pub places: Vec<(String, [f64; 3])>,
}

/// How long a stage that waits on another process may take before the pool stops waiting
/// [s of robot time] (ARCHITECTURE.md, "Conversations"). Each expiry is the Action's recoverable
/// error (§5.7.4): it is paused with the reason, for a person to resume.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Deadlines {
    /// A reservation may take the larger of this and `reserve_factor` times its cost estimate.
    pub reserve_min_s: f64,
    pub reserve_factor: f64,
    /// ELstart waits this long for the event-listener to confirm its ELs; ELfinal this long
    /// before the Action is done anyway (the ELs it stops are no longer wanted either way, and
    /// the next resynchronisation stops them).
    pub el_s: f64,
}

impl Default for Deadlines {
    fn default() -> Self {
        Self {
            reserve_min_s: 120.0,
            reserve_factor: 5.0,
            el_s: 30.0,
        }
    }
}

/// Tasks that ended that the pool keeps (on disk too), newest last.
pub const ENDED_KEPT: usize = 4096;

impl Default for PoolConfig {
    fn default() -> Self {
        Self {
            resource: "base".into(),
            policy: Policy::Greedy,
            seed: 1,
            focus_raise: 0.05,
            aging_per_s: 0.0,
            wind_up: (1.0, 0.25),
            t_ave_initial: 5.0,
            t_ave_lambda: 0.1,
            default_lambda: 0.1,
            default_time: (1.0, 1.0),
            explanations: 64,
            explanation_terms: 50_000,
            cost_reuse_s: 0.1,
            remembered_commands: 1024,
            deadlines: Deadlines::default(),
            other_pools: Vec::new(),
            places: Vec::new(),
        }
    }
}

/// Where an Action reserves the Resource (§5.1: an explicit location or an object reference).
/// A location is a pose (x, y, θ) for the base, (pan, tilt, zoom) for the PTU: the first three
/// values of the Action's `location`, missing ones 0.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Target {
    pub object: Option<u64>,
    pub location: Option<[f64; 3]>,
    pub sigma: Option<[f64; 3]>,
}

/// The first three values of a coordinate list.
pub fn first3(v: &[f64]) -> [f64; 3] {
    let mut out = [0.0; 3];
    for (o, x) in out.iter_mut().zip(v) {
        *o = *x;
    }
    out
}

impl Target {
    /// Whether reserving needs no motion of the Resource.
    pub fn is_irrelevant(&self) -> bool {
        self.object == Some(ROBOT_OBJECT) || (self.object.is_none() && self.location.is_none())
    }
}

/// Where a remote Action came from (§5.6.1).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Origin {
    pub pool: String,
    pub task: TaskId,
    pub action: ActionId,
    pub mode: RemoteMode,
}

/// How a Task ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TaskOutcome {
    /// Every set ran; `failed` Actions of it ended in unrecoverable errors.
    Completed {
        failed: u32,
    },
    Removed,
}

/// How an aPlan run ended, as the executor reports it.
#[derive(Debug, Clone, PartialEq)]
pub enum PlanOutcome {
    Succeeded,
    Failed { recoverable: bool, message: String },
    Aborted,
}

/// What happened to a remote Action, as its pool tells the origin.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RemoteNotice {
    Started,
    Interrupted,
    Done,
    Removed,
}

impl RemoteNotice {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Started => "started",
            Self::Interrupted => "interrupted",
            Self::Done => "done",
            Self::Removed => "removed",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        [Self::Started, Self::Interrupted, Self::Done, Self::Removed]
            .into_iter()
            .find(|n| n.as_str() == s)
    }
}

/// A message to another pool about a remote Action (§5.6.1). Each is kept, on disk too, until the
/// other pool has answered it ([`Event::Delivered`]), so neither side's restart loses it.
#[derive(Debug, Clone, PartialEq)]
pub enum Outgoing {
    /// Add the remote Action `file` to `pool` for `origin`.
    AddRemote {
        pool: String,
        file: String,
        origin: Origin,
        params: Vec<(String, String)>,
        event_object: Option<u64>,
    },
    /// The origin removed it (a monitored placeholder, a mutual origin).
    RemoveRemote { pool: String, origin: Origin },
    /// Tell `origin`'s pool what happened to the remote Action that came from it.
    Notice {
        origin: Origin,
        notice: RemoteNotice,
    },
    /// Tell `pool` what happened to this pool's Task `task`: the Actions its ELs added there
    /// follow it (§5.7.2: "if the ELs add some Actions to the pool, they are also omitted").
    TaskNotice {
        pool: String,
        task: TaskId,
        notice: TaskNotice,
    },
}

impl Outgoing {
    /// The pool it goes to.
    pub fn pool(&self) -> &str {
        match self {
            Self::AddRemote { pool, .. }
            | Self::RemoveRemote { pool, .. }
            | Self::TaskNotice { pool, .. } => pool,
            Self::Notice { origin, .. } => &origin.pool,
        }
    }
}

/// What happened to a Task whose ELs may have added Actions to another pool (§5.7.2, §5.7.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TaskNotice {
    Paused,
    Resumed,
    Removed,
}

impl TaskNotice {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Paused => "paused",
            Self::Resumed => "resumed",
            Self::Removed => "removed",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "paused" => Some(Self::Paused),
            "resumed" => Some(Self::Resumed),
            "removed" => Some(Self::Removed),
            _ => None,
        }
    }
}

/// An EL an Action of this pool started (ELstart, or a placeholder's on entering) and has not
/// stopped: the pool wants it running, and tells every new life of the event-listener so.
#[derive(Debug, Clone, PartialEq)]
pub struct WantedEl {
    pub task: TaskId,
    /// 0: independent of its Action (it outlives it).
    pub action: ActionId,
    pub el_id: u64,
    pub source: ElSource,
    /// The object it watches when it names none: its Action's.
    pub object: Option<u64>,
}

/// Where an Action is in its execution (§5.7.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    Reserving,
    ElStart,
    Plan,
    ElFinal,
    /// A mutual remote Action's origin holds its Resource while the remote one runs (§5.6.1).
    MutualHold,
}

impl Stage {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Reserving => "reserving",
            Self::ElStart => "ELstart",
            Self::Plan => "aPlan",
            Self::ElFinal => "ELfinal",
            Self::MutualHold => "mutual hold",
        }
    }
}

/// What to do with an interrupted Action once its aPlan has wound down.
#[derive(Debug, Clone, PartialEq)]
enum AbortThen {
    /// Undone: back in the pool, to start again from its reservation (§5.1.1).
    Requeue,
    /// Gone (removed, or its Task removed).
    Remove,
    /// Paused by a recoverable error (§5.7.4).
    Pause(String),
    /// Failed unrecoverably (§5.7.4): removed, counted against its Task.
    Fail,
    /// Its remote Action ran while it was not yet holding (§5.6.1): it is executed.
    Executed,
}

/// The Action the Resource is given to.
#[derive(Debug, Clone, PartialEq)]
pub struct Running {
    pub action: ActionId,
    pub stage: Stage,
    /// Id of the current aPlan run, when one was asked for.
    pub run: Option<u64>,
    pub stage_since: f64,
    pub reserve_started: f64,
    /// ELstart interactions are done (the pool may wait here while paused).
    pub el_start_done: bool,
    /// Paused with the pool (§5.7.2: the aPlan's pause procedure was called).
    pub paused: bool,
    abort: Option<AbortThen>,
}

impl Running {
    /// It is being undone (pre-empted, removed, …): the executor's report is awaited.
    pub fn aborting(&self) -> bool {
        self.abort.is_some()
    }
}

/// Text made once from data that never changes (a definition as the XML the state file holds),
/// kept beside it. Never part of a comparison: two states are equal whether or not it was made.
#[derive(Clone, Default)]
pub struct TextCache(std::sync::OnceLock<std::sync::Arc<str>>);

impl TextCache {
    /// Made already (shared by every definition that reads the same).
    pub fn made(text: std::sync::Arc<str>) -> Self {
        Self(std::sync::OnceLock::from(text))
    }

    pub fn get_or_init(&self, make: impl FnOnce() -> String) -> &str {
        self.0.get_or_init(|| make().into())
    }
}

impl PartialEq for TextCache {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl std::fmt::Debug for TextCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.get().is_some() {
            "TextCache(made)"
        } else {
            "TextCache"
        })
    }
}

/// One Task in the pool.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskState {
    pub id: TaskId,
    pub def: Task,
    /// The Action files of the tPlan, by reference (shared by the Tasks made from one file).
    pub actions: std::sync::Arc<BTreeMap<String, Action>>,
    pub priority: f64,
    pub focus_raised: bool,
    /// Index of the current tPlan set.
    pub set: usize,
    pub paused: bool,
    /// All sets ran; a permanent Task stays (its ELs keep watching, §5.6).
    pub finished_sets: bool,
    pub params: Vec<(String, String)>,
    pub targets: BTreeMap<String, u64>,
    /// A lone Action's placeholder Task (§5.7.1).
    pub placeholder: bool,
    /// The placeholder of an Action that an EL of Task `.1` of pool `.0` added here: it is
    /// paused, resumed and removed with that Task (§5.7.2).
    pub origin: Option<(String, TaskId)>,
    pub failed: u32,
    /// `def` and `actions` as the state file holds them (neither changes once in the pool).
    pub definitions_xml: TextCache,
}

/// One Action in the pool.
#[derive(Debug, Clone, PartialEq)]
pub struct ActionState {
    pub id: ActionId,
    pub task: TaskId,
    /// What selection never reads, kept out of the way.
    pub info: Box<ActionInfo>,
    /// The definition, shared by the Actions made from the same text (a pool read back from its
    /// state holds one per distinct definition, not one per Action). Its ids may be absent:
    /// the Action's own are `id` and `task`.
    pub def: std::sync::Arc<Action>,
    /// The or-group (order) it belongs to in its Task's current set; `None`: outside the sets.
    pub group: Option<u32>,
    pub added_at: f64,
    /// Paused by a recoverable error, with its string (§5.7.4).
    pub paused: Option<String>,
    pub target: Target,
    /// A remote Action it sent and waits on (monitored: as a placeholder; mutual: holding).
    pub remote_sent: bool,
    /// Times it was interrupted and put back undone.
    pub undone: u32,
    /// Index of its kind in the pool's statistics.
    pub(crate) kind: usize,
    /// Its priority before aging: its own or its Task's, with the Task's focus raise (§5.2).
    pub(crate) inherited_p: f64,
    /// Its Task is paused.
    pub(crate) task_paused: bool,
    /// `def.placeholder`, and whether `def` is a monitored remote Action, kept beside the hot fields.
    pub(crate) placeholder_def: bool,
    pub(crate) monitored_remote: bool,
}

/// The parts of an Action in the pool that selection does not read.
#[derive(Debug, Clone, PartialEq)]
pub struct ActionInfo {
    /// The Action file: its kind, for statistics.
    pub file: String,
    pub params: Vec<(String, String)>,
    pub event_object: Option<u64>,
    /// Where it came from, when it is a remote Action (§5.6.1).
    pub origin: Option<Origin>,
    /// Its `def` as the state file holds it (a definition does not change once in the pool).
    pub definition_xml: TextCache,
}

impl ActionState {
    fn is_placeholder(&self) -> bool {
        self.placeholder_def || (self.remote_sent && self.monitored_remote)
    }

    pub(crate) fn flags_of(def: &Action) -> (bool, bool) {
        (
            def.placeholder,
            def.remote
                .as_ref()
                .is_some_and(|r| r.mode == RemoteMode::Monitored),
        )
    }
}

/// Who sent a command and under which id (§5.7; duplicates are ignored).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct CommandMeta {
    pub sender: String,
    pub id: u64,
}

/// A command, already decoded and with its files loaded by the shell.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    AddTask {
        file: String,
        task: Task,
        actions: BTreeMap<String, Action>,
        instances: u32,
        priority: Option<f64>,
        params: Vec<(String, String)>,
        targets: Vec<(String, u64)>,
    },
    AddAction {
        file: String,
        action: Action,
        /// The Task it joins (an EL's or a uTask's Task); `None`: a new placeholder Task.
        task: Option<TaskId>,
        /// Joins the Task's current set, so the set waits for it (added by the Task's own aPlan).
        join_set: bool,
        priority: Option<f64>,
        params: Vec<(String, String)>,
        event_object: Option<u64>,
        location: Option<Vec<f64>>,
        /// Added by an EL of Task `.1` of pool `.0` (another pool): its placeholder Task
        /// follows that Task's pauses and removal (§5.7.2).
        from_task: Option<(String, TaskId)>,
    },
    AddRemoteAction {
        file: String,
        action: Action,
        origin: Origin,
        params: Vec<(String, String)>,
        event_object: Option<u64>,
    },
    RemoveRemoteAction {
        origin: Origin,
    },
    /// What happened to the remote Action this pool's `origin.action` sent (from its pool).
    RemoteNotice {
        origin: Origin,
        notice: RemoteNotice,
    },
    /// A person starts EL `file` as EL `el_id` of Task `task`, independent of its Actions (the
    /// thesis's EL GUI, Fig. 6.12); the pool wants it running from then on.
    AddEl {
        task: TaskId,
        file: String,
        el_id: u64,
    },
    /// A person stops EL `el_id` of Task `task`.
    RemoveEl {
        task: TaskId,
        el_id: u64,
    },
    /// What happened to Task `task` of pool `pool`, whose ELs may have added Actions here.
    OriginTask {
        pool: String,
        task: TaskId,
        notice: TaskNotice,
    },
    RemoveTask(TaskId),
    PauseTask(TaskId),
    ResumeTask(TaskId),
    RemoveAction(ActionId),
    RestartAction(ActionId),
    /// An EL noticed an error of the Action (§5.7.4): recoverable, it is paused with `message`
    /// (aborted and put back undone when it runs) until resumed or restarted; serious, it is
    /// aborted and removed, counted as failed in its Task.
    ActionError {
        action: ActionId,
        serious: bool,
        message: String,
    },
    PausePool,
    ResumePool,
    PauseRobot,
    ResumeRobot,
    Ping,
}

/// Something the pool reacts to.
// Events are handled one at a time as they arrive; a large command needs no boxing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    Command(CommandMeta, Command),
    /// Reservation costs for a batch asked with [`Output::RequestCosts`].
    Costs {
        request: u64,
        costs: Vec<Cost>,
    },
    /// The Resource's state changed enough to change costs.
    ResourceMoved,
    /// The reservation of `action` ended.
    Reserved {
        action: ActionId,
        ok: bool,
        message: String,
    },
    /// The EL interactions of `action` for its current stage were carried out.
    ElOpsDone {
        action: ActionId,
    },
    PlanResult {
        run: u64,
        outcome: PlanOutcome,
        elapsed_s: f64,
    },
    /// A notice about a remote Action this pool sent for `action`.
    Remote {
        action: ActionId,
        notice: RemoteNotice,
    },
    /// The other pool answered outgoing message `id` (`Err`: it refused it).
    Delivered {
        id: u64,
        result: Result<(), String>,
    },
    /// Time passed: the stages' deadlines are checked.
    Tick,
}

/// The reservation cost of one Action (t_r, v_r of eq. 5.1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cost {
    pub action: ActionId,
    pub mean: f64,
    pub variance: f64,
    pub reachable: bool,
}

/// Which EL interactions an [`Output::ElOps`] carries out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ElPhase {
    Start,
    Final,
    /// Undoing ELstart's ADDs of an interrupted Action (§5.7.2 stage 2).
    Reverse,
    /// An EL a person adds to a Task or removes (`apctl el add|remove`, the monitor); nothing
    /// waits for it.
    Command,
}

/// What the shell must do.
#[derive(Debug, Clone, PartialEq)]
pub enum Output {
    /// Write the whole state durably before carrying out the outputs after this one.
    Persist,
    Reply {
        meta: CommandMeta,
        result: Result<Vec<u64>, String>,
        duplicate: bool,
        /// What an accepted command's reply says besides its ids (an added Action's place).
        note: String,
    },
    RequestCosts {
        request: u64,
        targets: Targets,
    },
    /// Move the Resource to the Action's target (the context switch).
    Reserve {
        action: ActionId,
        target: Target,
    },
    HaltReservation {
        action: ActionId,
    },
    /// EL interactions, with the empty ids filled: task / action id 0 means independent.
    /// `object`: what an EL that names no object watches (the Action's).
    ElOps {
        action: ActionId,
        task: TaskId,
        phase: ElPhase,
        ops: Vec<ElOp>,
        object: Option<u64>,
    },
    /// Stop every EL the Task's Actions started (§5.7.3).
    StopTaskEls {
        task: TaskId,
    },
    RunPlan {
        run: u64,
        action: ActionId,
        task: TaskId,
        file: String,
        def: Box<Action>,
        params: Vec<(String, String)>,
        object: Option<u64>,
        target: Target,
    },
    PausePlan {
        run: u64,
    },
    ContinuePlan {
        run: u64,
    },
    AbortPlan {
        run: u64,
    },
    /// Outgoing message `id` ([`Outgoing::AddRemote`]): kept until [`Event::Delivered`].
    SendRemote {
        id: u64,
        pool: String,
        file: String,
        origin: Origin,
        params: Vec<(String, String)>,
        event_object: Option<u64>,
    },
    /// Outgoing message `id` ([`Outgoing::RemoveRemote`]).
    RemoveRemote {
        id: u64,
        pool: String,
        origin: Origin,
    },
    /// Tell the pool a remote Action came from what happened to it: outgoing message `id`
    /// ([`Outgoing::Notice`]).
    NotifyOrigin {
        id: u64,
        origin: Origin,
        notice: RemoteNotice,
    },
    /// Tell another pool what happened to a Task here: outgoing message `id`
    /// ([`Outgoing::TaskNotice`]).
    TellPool {
        id: u64,
        pool: String,
        task: TaskId,
        notice: TaskNotice,
    },
    /// Something a person chasing a problem wants to read (a deadline that passed, …).
    Log(String),
    TaskEnded {
        task: TaskId,
        outcome: TaskOutcome,
    },
    /// The summary changed: publish the status.
    Status,
}

/// Why a command was refused; nothing changed.
fn reject<T>(msg: impl Into<String>) -> Result<T, String> {
    Err(msg.into())
}

/// The pool of one Resource.
#[derive(Debug, Clone)]
pub struct ActionPool {
    pub(crate) config: PoolConfig,
    pub(crate) tasks: Tracked<TaskId, TaskState>,
    pub(crate) actions: Tracked<ActionId, ActionState>,
    /// What selection reads of each Action, dense, with the cost estimates.
    pub(crate) dense: dense::Dense,
    pub(crate) next_task: TaskId,
    pub(crate) next_action: ActionId,
    /// aPlan runs asked for in all (the state file's `nextRun`; runs' ids are `ids`').
    pub(crate) next_run: u64,
    pub(crate) next_request: u64,
    /// Ids of aPlan runs and of outgoing messages: unique across the pool's lives.
    pub(crate) ids: RequestIds,
    /// The ELs the pool's Actions started and have not stopped, by (Task, Action, EL id).
    pub(crate) wanted_els: Tracked<(TaskId, ActionId, u64), WantedEl>,
    /// Messages to other pools not answered yet, by id.
    pub(crate) outbox: Tracked<u64, Outgoing>,
    /// Tasks of other pools that are paused, as their [`TaskNotice`]s said: an Action their ELs
    /// add here waits paused until the Task is resumed (§5.7.2).
    pub(crate) paused_origins: BTreeSet<(String, TaskId)>,
    /// The paused origins changed since the journal last looked.
    pub(crate) paused_origins_changed: bool,
    /// Kinds whose statistics changed since the journal last looked.
    pub(crate) stats_changed: BTreeSet<usize>,
    /// Commands ever remembered in this life (the journal's key of the newest in `seen`).
    pub(crate) seen_pushed: u64,
    /// Tasks ever ended in this life (the journal's key of the newest in `ended`).
    pub(crate) ended_pushed: u64,
    pub(crate) running: Option<Running>,
    pub(crate) user_paused: bool,
    pub(crate) robot_paused: bool,
    /// Statistics per Action kind (file), indexed by `kind_index`.
    pub(crate) stats: Vec<KindStats>,
    pub(crate) kind_names: Vec<String>,
    pub(crate) kind_index: HashMap<String, usize>,
    pub(crate) t_ave: Estimate,
    pub(crate) rng: Rng,
    /// The places Actions settle on (§7.2.1), apart from selection's draws.
    place_rng: Rng,
    pub(crate) explanations: VecDeque<Explanation>,
    pub(crate) seen: VecDeque<CommandMeta>,
    seen_set: HashSet<CommandMeta>,
    /// What each remembered command answered, so a repeat (a sender retrying after a lost
    /// reply) gets the same answer.
    answers: HashMap<CommandMeta, Vec<u64>>,
    pending_costs: Option<(u64, String)>,
    /// When the costs last asked for were asked [s].
    costs_asked_at: f64,
    /// Candidates' terms held by the explanations, bounded by the configuration.
    explanation_terms: usize,
    /// Costs just answered, merged into the Actions by the next selection's one pass.
    incoming_costs: Vec<Cost>,
    /// The buffer of the last evicted explanation, reused by the next selection.
    spare_terms: Vec<Terms>,
    /// What selection keeps while it weighs (and the last one's best, weighed first next time).
    kept: selection::Kept,
    select_wanted: Option<String>,
    reselect_after_costs: bool,
    dirty: bool,
    status_changed: bool,
    pub(crate) selections: u64,
    pub(crate) ended: Vec<(TaskId, TaskOutcome)>,
    /// Placeholder Actions just added whose ELstart is due: a placeholder is never selected, so
    /// its ELs start when it enters the pool (a Task "on hold" watching, §5.2, Fig. 7.15).
    placeholder_els: Vec<ActionId>,
}

impl ActionPool {
    pub fn new(config: PoolConfig) -> Self {
        let rng = Rng::new(config.seed);
        let place_rng = Rng::new(seeded_rng::mix(config.seed ^ 0x721));
        let t_ave = Estimate::new(config.t_ave_initial, 0.0);
        Self {
            config,
            tasks: Tracked::new(),
            actions: Tracked::grouped(|a: &ActionState| a.task),
            dense: dense::Dense::default(),
            next_task: 1,
            next_action: 1,
            next_run: 1,
            next_request: 1,
            ids: RequestIds::sequential(),
            wanted_els: Tracked::new(),
            outbox: Tracked::new(),
            paused_origins: BTreeSet::new(),
            paused_origins_changed: false,
            stats_changed: BTreeSet::new(),
            seen_pushed: 0,
            ended_pushed: 0,
            running: None,
            user_paused: false,
            robot_paused: false,
            stats: Vec::new(),
            kind_names: Vec::new(),
            kind_index: HashMap::new(),
            t_ave,
            rng,
            place_rng,
            explanations: VecDeque::new(),
            seen: VecDeque::new(),
            seen_set: HashSet::new(),
            answers: HashMap::new(),
            pending_costs: None,
            costs_asked_at: f64::NEG_INFINITY,
            explanation_terms: 0,
            spare_terms: Vec::new(),
            kept: selection::Kept::default(),
            incoming_costs: Vec::new(),
            select_wanted: None,
            reselect_after_costs: false,
            dirty: false,
            status_changed: false,
            selections: 0,
            ended: Vec::new(),
            placeholder_els: Vec::new(),
        }
    }

    // ------------------------------------------------------------------------------ queries

    pub fn config(&self) -> &PoolConfig {
        &self.config
    }

    pub fn task_count(&self) -> usize {
        self.tasks.len()
    }

    pub fn action_count(&self) -> usize {
        self.actions.len()
    }

    pub fn tasks(&self) -> impl Iterator<Item = &TaskState> {
        self.tasks.values()
    }

    pub fn task(&self, id: TaskId) -> Option<&TaskState> {
        self.tasks.get(&id)
    }

    pub fn actions(&self) -> impl Iterator<Item = &ActionState> {
        self.actions.values()
    }

    pub fn action(&self, id: ActionId) -> Option<&ActionState> {
        self.actions.get(&id)
    }

    pub fn running(&self) -> Option<&Running> {
        self.running.as_ref()
    }

    pub fn is_paused(&self) -> bool {
        self.user_paused || self.robot_paused
    }

    pub fn is_robot_paused(&self) -> bool {
        self.robot_paused
    }

    /// t_ave of eq. 5.1.
    pub fn t_ave(&self) -> f64 {
        self.t_ave.mean
    }

    pub fn kind_stats(&self, file: &str) -> Option<&KindStats> {
        self.kind_index.get(file).map(|&i| &self.stats[i])
    }

    /// The statistics of every Action kind, by file.
    pub fn all_kind_stats(&self) -> impl Iterator<Item = (&str, &KindStats)> {
        self.kind_names.iter().map(String::as_str).zip(&self.stats)
    }

    /// The index of a kind's statistics, created from the Action's `time` when new.
    fn kind(&mut self, file: &str, def: &Action) -> usize {
        if let Some(&i) = self.kind_index.get(file) {
            return i;
        }
        let (mean, var) = def
            .time
            .map_or(self.config.default_time, |t| (t.mean, t.variance));
        self.push_kind(
            file.to_string(),
            KindStats {
                time: Estimate::new(mean, var),
                chosen: 0,
            },
        )
    }

    pub(crate) fn push_kind(&mut self, file: String, stats: KindStats) -> usize {
        let i = self.stats.len();
        self.stats.push(stats);
        self.stat_changed(i);
        self.kind_index.insert(file.clone(), i);
        self.kind_names.push(file);
        i
    }

    /// Marks kind `k`'s statistics changed: for the journal, and in selection's copy of them.
    pub(crate) fn stat_changed(&mut self, k: usize) {
        self.stats_changed.insert(k);
        if let Some(s) = self.stats.get(k) {
            self.dense.set_kind(k, s);
        }
    }

    /// Recomputes what each Action caches of its Task and kind (after a load).
    pub(crate) fn rebuild_caches(&mut self) {
        // Kinds with no saved statistics first (from each one's own time estimate).
        let missing: Vec<(String, Action)> = self
            .actions
            .values()
            .filter(|a| !self.kind_index.contains_key(&a.info.file))
            .map(|a| (a.info.file.clone(), (*a.def).clone()))
            .collect();
        for (file, def) in missing {
            self.kind(&file, &def);
        }
        // One pass: none of it is in the state file (the journal has nothing to write).
        let (kinds, tasks, focus_raise) = (&self.kind_index, &self.tasks, self.config.focus_raise);
        self.actions.update_derived(|a| {
            if let Some(&k) = kinds.get(&a.info.file) {
                a.kind = k;
            }
            if let Some(t) = tasks.get(&a.task) {
                let raise = if t.focus_raised { focus_raise } else { 0.0 };
                a.inherited_p = a.def.priority.map_or(t.priority, |own| own + raise);
                a.task_paused = t.paused;
            }
        });
    }

    fn refresh_action_cache(&mut self, id: ActionId) {
        let Some(a) = self.actions.get(&id) else {
            return;
        };
        let Some(t) = self.tasks.get(&a.task) else {
            return;
        };
        let raise = if t.focus_raised {
            self.config.focus_raise
        } else {
            0.0
        };
        let (p, paused) = (
            a.def.priority.map_or(t.priority, |own| own + raise),
            t.paused,
        );
        if let Some(a) = self.actions.get_mut(&id) {
            a.inherited_p = p;
            a.task_paused = paused;
        }
    }

    /// Copies a Task's priority and pause into its Actions, which selection reads for each of them.
    fn refresh_task_cache(&mut self, task: TaskId) {
        let Some(t) = self.tasks.get(&task) else {
            return;
        };
        let (p, paused, raised) = (t.priority, t.paused, t.focus_raised);
        let raise = if raised { self.config.focus_raise } else { 0.0 };
        self.actions.update_group(
            task,
            |_| true,
            |a| {
                a.inherited_p = a.def.priority.map_or(p, |own| own + raise);
                a.task_paused = paused;
            },
        );
    }

    /// The explanations of the latest selections, oldest first.
    pub fn explanations(&self) -> impl Iterator<Item = &Explanation> {
        self.explanations.iter()
    }

    pub fn selections(&self) -> u64 {
        self.selections
    }

    /// Tasks that ended, with their outcomes, the latest [`ENDED_KEPT`] (oldest first; kept
    /// on disk too).
    pub fn ended_tasks(&self) -> &[(TaskId, TaskOutcome)] {
        &self.ended
    }

    /// The ELs this pool wants running (what a new event-listener life is told).
    pub fn wanted_els(&self) -> impl Iterator<Item = &WantedEl> {
        self.wanted_els.values()
    }

    /// Messages to other pools that wait for their answers, by id.
    pub fn outbox(&self) -> impl Iterator<Item = (u64, &Outgoing)> {
        self.outbox.iter().map(|(id, m)| (*id, m))
    }

    /// The priority selection uses for an Action now (§5.2: inherited, focus-raised, aged). An
    /// Action's own priority stands in for its Task's; the Task's focus raise applies to both.
    pub fn effective_priority(&self, action: &ActionState, now: f64) -> f64 {
        action.inherited_p + self.config.aging_per_s * (now - action.added_at).max(0.0)
    }

    /// The last estimate of an Action's reservation cost.
    pub fn cost_of(&self, action: ActionId) -> Option<Cost> {
        self.dense.cost(action)
    }

    /// Copies every Action touched since into the dense rows selection reads.
    pub(crate) fn sync_rows(&mut self) {
        for id in self.actions.take_rows() {
            match self.actions.get(&id) {
                Some(a) => self.dense.upsert(a),
                None => self.dense.remove(id),
            }
        }
    }

    pub(crate) fn selectable(a: &ActionState) -> bool {
        !(a.is_placeholder() || a.paused.is_some() || a.task_paused)
    }

    /// Whether any Action waits that selection could choose (not a placeholder, not paused).
    pub fn has_candidates(&self) -> bool {
        self.actions.values().any(Self::selectable)
    }

    // ------------------------------------------------------------------------------ step

    /// Applies one event at pool time `now` [s]; returns what the shell must do, in order.
    pub fn step(&mut self, event: Event, now: f64) -> Vec<Output> {
        let mut out = Vec::new();
        match event {
            Event::Command(meta, cmd) => self.on_command(meta, cmd, now, &mut out),
            Event::Costs { request, costs } => self.on_costs(request, costs, now, &mut out),
            Event::ResourceMoved => {
                // Every estimate was from where the Resource was.
                self.dense.forget_cost_times();
                self.want_selection("Resource moved")
            }
            Event::Reserved {
                action,
                ok,
                message,
            } => self.on_reserved(action, ok, message, now, &mut out),
            Event::ElOpsDone { action } => self.on_el_ops_done(action, now, &mut out),
            Event::PlanResult {
                run,
                outcome,
                elapsed_s,
            } => self.on_plan_result(run, outcome, elapsed_s, now, &mut out),
            Event::Remote { action, notice } => self.on_remote(action, notice, now, &mut out),
            Event::Delivered { id, result } => self.on_delivered(id, result, now, &mut out),
            Event::Tick => self.check_deadlines(now, &mut out),
        }
        for id in std::mem::take(&mut self.placeholder_els) {
            if let Some(a) = self.actions.get(&id) {
                let ops = self.resolve_el_ops(id, &a.def.el_start);
                let task = a.task;
                self.emit_el_ops(id, task, ElPhase::Start, ops, &mut out);
            }
        }
        // A selection can end an Action at once (nothing to reserve, no aPlan), which wants the
        // next selection: keep going while each round consumes the request.
        for _ in 0..1024 {
            if !self.maybe_select(now, &mut out) {
                break;
            }
        }
        self.sync_rows();
        if self.dirty {
            out.insert(0, Output::Persist);
        }
        if self.dirty || self.status_changed {
            out.push(Output::Status);
        }
        self.dirty = false;
        self.status_changed = false;
        out
    }

    fn changed(&mut self) {
        self.dirty = true;
    }

    fn want_selection(&mut self, why: &str) {
        if self.select_wanted.is_none() {
            self.select_wanted = Some(why.to_string());
        }
    }

    // ------------------------------------------------------------------------------ commands

    fn on_command(&mut self, meta: CommandMeta, cmd: Command, now: f64, out: &mut Vec<Output>) {
        if self.seen_set.contains(&meta) {
            let ids = self.answers.get(&meta).cloned().unwrap_or_default();
            out.push(Output::Reply {
                note: String::new(),
                meta,
                result: Ok(ids),
                duplicate: true,
            });
            return;
        }
        let adds_action = matches!(cmd, Command::AddAction { .. });
        let result = self.apply(cmd, now, out);
        let mut note = String::new();
        if let Ok(ids) = &result {
            self.remember(meta.clone());
            self.answers.insert(meta.clone(), ids.clone());
            self.changed();
            // §7.2.1: the place the Action settled on, for whoever added it.
            if adds_action
                && let Some(p) = ids
                    .first()
                    .and_then(|id| self.actions.get(id))
                    .and_then(|a| a.def.place.as_ref())
            {
                note = format!("place {}", p.join(", "));
            }
        }
        out.push(Output::Reply {
            meta,
            result,
            duplicate: false,
            note,
        });
    }

    fn remember(&mut self, meta: CommandMeta) {
        if self.config.remembered_commands == 0 {
            return;
        }
        if self.seen.len() >= self.config.remembered_commands
            && let Some(old) = self.seen.pop_front()
        {
            self.seen_set.remove(&old);
            self.answers.remove(&old);
        }
        self.seen_set.insert(meta.clone());
        self.seen.push_back(meta);
        self.seen_pushed += 1;
    }

    pub(crate) fn restore_ended(&mut self, task: TaskId, outcome: TaskOutcome) {
        self.push_ended(task, outcome);
    }

    pub(crate) fn push_ended(&mut self, task: TaskId, outcome: TaskOutcome) {
        if self.ended.len() >= ENDED_KEPT {
            self.ended.remove(0);
        }
        self.ended.push((task, outcome));
        self.ended_pushed += 1;
    }

    pub(crate) fn restore_seen(&mut self, seen: Vec<CommandMeta>) {
        for m in seen {
            self.remember(m);
        }
    }

    /// A process starts with this state in life `life`: its aPlan runs and outgoing messages get
    /// ids of this life ([`RequestIds`]), so a stale run's result never passes for a new one's.
    pub fn begin_life(&mut self, life: Life) {
        self.ids = RequestIds::new(life);
    }

    /// After a restart: the Action found running is undone (§5.1.1) and selected again from its
    /// reservation; a pending cost request is forgotten.
    pub fn resume_after_restart(&mut self) {
        if let Some(r) = self.running.take()
            && let Some(a) = self.actions.get_mut(&r.action)
        {
            a.undone += 1;
        }
        self.pending_costs = None;
        self.reselect_after_costs = false;
        self.want_selection("pool restarted");
    }

    /// Ids of the Actions in the current set of a Task (for listings and tests).
    pub fn set_actions(&self, task: TaskId) -> BTreeSet<ActionId> {
        self.actions
            .group(task)
            .filter(|a| a.group.is_some())
            .map(|a| a.id)
            .collect()
    }
}
