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

use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet, VecDeque};

use conversation::{Life, RequestIds};
use tasks::model::{
    Action, EVENT_TARGET, ElOp, ElRemove, ElSource, ObjectRef, RemoteMode, Task, TaskEntry,
};

use crate::select::{Explanation, Policy, Rng, Terms, choose};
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
    /// The Action files of the tPlan, by reference.
    pub actions: BTreeMap<String, Action>,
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
    /// The definition, boxed: selection reads only the fields above, which stay close together.
    pub def: Box<Action>,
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
    /// Its last reservation cost estimate.
    pub cost: Option<Cost>,
    /// When that estimate was asked for [s].
    pub(crate) cost_at: f64,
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
    },
    RequestCosts {
        request: u64,
        targets: Vec<(ActionId, Target)>,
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
    pub(crate) tasks: BTreeMap<TaskId, TaskState>,
    pub(crate) actions: BTreeMap<ActionId, ActionState>,
    pub(crate) next_task: TaskId,
    pub(crate) next_action: ActionId,
    /// aPlan runs asked for in all (the state file's `nextRun`; runs' ids are `ids`').
    pub(crate) next_run: u64,
    pub(crate) next_request: u64,
    /// Ids of aPlan runs and of outgoing messages: unique across the pool's lives.
    pub(crate) ids: RequestIds,
    /// The ELs the pool's Actions started and have not stopped, by (Task, Action, EL id).
    pub(crate) wanted_els: BTreeMap<(TaskId, ActionId, u64), WantedEl>,
    /// Messages to other pools not answered yet, by id.
    pub(crate) outbox: BTreeMap<u64, Outgoing>,
    /// Tasks of other pools that are paused, as their [`TaskNotice`]s said: an Action their ELs
    /// add here waits paused until the Task is resumed (§5.7.2).
    pub(crate) paused_origins: BTreeSet<(String, TaskId)>,
    pub(crate) running: Option<Running>,
    pub(crate) user_paused: bool,
    pub(crate) robot_paused: bool,
    /// Statistics per Action kind (file), indexed by `kind_index`.
    pub(crate) stats: Vec<KindStats>,
    pub(crate) kind_names: Vec<String>,
    pub(crate) kind_index: HashMap<String, usize>,
    pub(crate) t_ave: Estimate,
    pub(crate) rng: Rng,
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
    select_wanted: Option<String>,
    reselect_after_costs: bool,
    dirty: bool,
    status_changed: bool,
    pub(crate) selections: u64,
    ended: Vec<(TaskId, TaskOutcome)>,
    /// Placeholder Actions just added whose ELstart is due: a placeholder is never selected, so
    /// its ELs start when it enters the pool (a Task "on hold" watching, §5.2, Fig. 7.15).
    placeholder_els: Vec<ActionId>,
}

impl ActionPool {
    pub fn new(config: PoolConfig) -> Self {
        let rng = Rng::new(config.seed);
        let t_ave = Estimate::new(config.t_ave_initial, 0.0);
        Self {
            config,
            tasks: BTreeMap::new(),
            actions: BTreeMap::new(),
            next_task: 1,
            next_action: 1,
            next_run: 1,
            next_request: 1,
            ids: RequestIds::sequential(),
            wanted_els: BTreeMap::new(),
            outbox: BTreeMap::new(),
            paused_origins: BTreeSet::new(),
            running: None,
            user_paused: false,
            robot_paused: false,
            stats: Vec::new(),
            kind_names: Vec::new(),
            kind_index: HashMap::new(),
            t_ave,
            rng,
            explanations: VecDeque::new(),
            seen: VecDeque::new(),
            seen_set: HashSet::new(),
            answers: HashMap::new(),
            pending_costs: None,
            costs_asked_at: f64::NEG_INFINITY,
            explanation_terms: 0,
            spare_terms: Vec::new(),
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
        self.kind_index.insert(file.clone(), i);
        self.kind_names.push(file);
        i
    }

    /// Recomputes what each Action caches of its Task and kind (after a load).
    pub(crate) fn rebuild_caches(&mut self) {
        let ids: Vec<ActionId> = self.actions.keys().copied().collect();
        for id in ids {
            let Some(a) = self.actions.get(&id) else {
                continue;
            };
            let (file, def) = (a.info.file.clone(), a.def.clone());
            let kind = self.kind(&file, &def);
            if let Some(a) = self.actions.get_mut(&id) {
                a.kind = kind;
            }
        }
        let tasks: Vec<TaskId> = self.tasks.keys().copied().collect();
        for t in tasks {
            self.refresh_task_cache(t);
        }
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
        for a in self.actions.values_mut().filter(|a| a.task == task) {
            a.inherited_p = a.def.priority.map_or(p, |own| own + raise);
            a.task_paused = paused;
        }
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

    fn selectable(a: &ActionState) -> bool {
        !(a.is_placeholder() || a.paused.is_some() || a.task_paused)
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
                for a in self.actions.values_mut() {
                    a.cost_at = f64::NEG_INFINITY;
                }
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
                meta,
                result: Ok(ids),
                duplicate: true,
            });
            return;
        }
        let result = self.apply(cmd, now, out);
        if let Ok(ids) = &result {
            self.remember(meta.clone());
            self.answers.insert(meta.clone(), ids.clone());
            self.changed();
        }
        out.push(Output::Reply {
            meta,
            result,
            duplicate: false,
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
    }

    pub(crate) fn restore_ended(&mut self, task: TaskId, outcome: TaskOutcome) {
        if self.ended.len() >= ENDED_KEPT {
            self.ended.remove(0);
        }
        self.ended.push((task, outcome));
    }

    pub(crate) fn restore_seen(&mut self, seen: Vec<CommandMeta>) {
        for m in seen {
            self.remember(m);
        }
    }

    fn apply(&mut self, cmd: Command, now: f64, out: &mut Vec<Output>) -> Result<Vec<u64>, String> {
        if let Command::AddTask {
            priority: Some(p), ..
        }
        | Command::AddAction {
            priority: Some(p), ..
        } = &cmd
            && let Some(why) = tasks::model::priority_problem(*p)
        {
            return reject(why);
        }
        match cmd {
            Command::AddTask {
                file,
                task,
                actions,
                instances,
                priority,
                params,
                targets,
            } => self.add_task(
                file, task, actions, instances, priority, params, targets, now,
            ),
            Command::AddAction {
                file,
                action,
                task,
                join_set,
                priority,
                params,
                event_object,
                location,
                from_task,
            } => {
                let mut action = action;
                if priority.is_some() {
                    action.priority = priority;
                }
                if location.is_some() {
                    action.location = location;
                }
                let task_id = match task {
                    Some(t) if self.tasks.contains_key(&t) => t,
                    Some(t) => return reject(format!("no Task {t} in this pool")),
                    None => {
                        let id = self.placeholder_task(&file, &action);
                        if let (Some(from), Some(t)) = (from_task, self.tasks.get_mut(&id)) {
                            // §5.7.2: added while its Task is paused, it waits paused too.
                            t.paused = self.paused_origins.contains(&from);
                            t.origin = Some(from);
                        }
                        id
                    }
                };
                let group = if join_set || task.is_none() {
                    Some(u32::MAX)
                } else {
                    None
                };
                let id = match self.insert_action(
                    task_id,
                    file,
                    action,
                    group,
                    params,
                    event_object,
                    None,
                    now,
                ) {
                    Ok(id) => id,
                    Err(e) => {
                        // A refused command changes nothing: not even a placeholder is left.
                        if task.is_none() {
                            self.tasks.remove(&task_id);
                            self.next_task = task_id;
                        }
                        return Err(e);
                    }
                };
                self.want_selection("Action added");
                Ok(vec![id, task_id])
            }
            Command::AddRemoteAction {
                file,
                action,
                origin,
                params,
                event_object,
            } => {
                let task_id = self.placeholder_task(&file, &action);
                let id = match self.insert_action(
                    task_id,
                    file,
                    action,
                    Some(u32::MAX),
                    params,
                    event_object,
                    Some(origin),
                    now,
                ) {
                    Ok(id) => id,
                    Err(e) => {
                        self.tasks.remove(&task_id);
                        self.next_task = task_id;
                        return Err(e);
                    }
                };
                self.want_selection("remote Action added");
                Ok(vec![id, task_id])
            }
            Command::RemoteNotice { origin, notice } => {
                self.on_remote(origin.action, notice, now, out);
                Ok(vec![])
            }
            Command::RemoveRemoteAction { origin } => {
                let ids: Vec<ActionId> = self
                    .actions
                    .values()
                    .filter(|a| a.info.origin.as_ref() == Some(&origin))
                    .map(|a| a.id)
                    .collect();
                for id in &ids {
                    self.remove_action(*id, false, now, out);
                }
                Ok(ids)
            }
            Command::RemoveTask(t) => {
                if !self.tasks.contains_key(&t) {
                    return reject(format!("no Task {t} in this pool"));
                }
                self.remove_task(t, TaskOutcome::Removed, now, out);
                self.tell_other_pools(t, TaskNotice::Removed, out);
                Ok(vec![t])
            }
            Command::PauseTask(t) => {
                if !self.tasks.contains_key(&t) {
                    return reject(format!("no Task {t} in this pool"));
                }
                self.pause_task(t, now, out);
                self.tell_other_pools(t, TaskNotice::Paused, out);
                Ok(vec![t])
            }
            Command::ResumeTask(t) => {
                if !self.tasks.contains_key(&t) {
                    return reject(format!("no Task {t} in this pool"));
                }
                self.resume_task(t);
                self.tell_other_pools(t, TaskNotice::Resumed, out);
                Ok(vec![t])
            }
            Command::AddEl { task, file, el_id } => {
                if !self.tasks.contains_key(&task) {
                    return reject(format!("no Task {task} in this pool"));
                }
                if el_id == 0 {
                    return reject("an EL a person adds needs an id other than 0");
                }
                if self.wanted_els.keys().any(|k| k.0 == task && k.2 == el_id) {
                    return reject(format!("Task {task} already has an EL {el_id}"));
                }
                let op = ElOp::Add(tasks::model::ElAdd {
                    task_id: Some(task),
                    action_id: Some(0),
                    el_id: Some(el_id),
                    comment: None,
                    source: ElSource::File(file),
                });
                self.emit_el_ops(0, task, ElPhase::Command, vec![op], out);
                Ok(vec![task, el_id])
            }
            Command::RemoveEl { task, el_id } => {
                if !self.wanted_els.keys().any(|k| k.0 == task && k.2 == el_id) {
                    return reject(format!("Task {task} has no EL {el_id} running"));
                }
                let op = ElOp::Remove(ElRemove {
                    task_id: Some(task),
                    action_id: None,
                    el_id: Some(el_id),
                    comment: None,
                });
                self.emit_el_ops(0, task, ElPhase::Command, vec![op], out);
                Ok(vec![task, el_id])
            }
            Command::OriginTask { pool, task, notice } => {
                let key = (pool, task);
                match notice {
                    TaskNotice::Paused => {
                        self.paused_origins.insert(key.clone());
                    }
                    TaskNotice::Resumed | TaskNotice::Removed => {
                        self.paused_origins.remove(&key);
                    }
                }
                self.changed();
                let followers: Vec<TaskId> = self
                    .tasks
                    .values()
                    .filter(|t| t.origin.as_ref() == Some(&key))
                    .map(|t| t.id)
                    .collect();
                for t in &followers {
                    match notice {
                        TaskNotice::Paused => self.pause_task(*t, now, out),
                        TaskNotice::Resumed => self.resume_task(*t),
                        TaskNotice::Removed => self.remove_task(*t, TaskOutcome::Removed, now, out),
                    }
                }
                Ok(followers)
            }
            Command::RemoveAction(a) => {
                if !self.actions.contains_key(&a) {
                    return reject(format!("no Action {a} in this pool"));
                }
                self.remove_action(a, true, now, out);
                Ok(vec![a])
            }
            Command::RestartAction(a) => {
                let Some(action) = self.actions.get_mut(&a) else {
                    return reject(format!("no Action {a} in this pool"));
                };
                action.paused = None;
                if self.running.as_ref().is_some_and(|r| r.action == a) {
                    self.abort_running(AbortThen::Requeue, now, out);
                } else {
                    self.want_selection("Action restarted");
                }
                Ok(vec![a])
            }
            Command::ActionError {
                action,
                serious,
                message,
            } => {
                if !self.actions.contains_key(&action) {
                    return reject(format!("no Action {action} in this pool"));
                }
                out.push(Output::Log(format!(
                    "Action {action}: {} error raised by an EL: {message}",
                    if serious { "serious" } else { "recoverable" }
                )));
                let then = if serious {
                    AbortThen::Fail
                } else {
                    AbortThen::Pause(message)
                };
                if self.running.as_ref().is_some_and(|r| r.action == action) {
                    self.abort_running(then, now, out);
                } else if let AbortThen::Pause(message) = then {
                    if let Some(a) = self.actions.get_mut(&action) {
                        a.paused = Some(message);
                    }
                    self.changed();
                } else {
                    if let Some(t) = self
                        .actions
                        .get(&action)
                        .map(|a| a.task)
                        .and_then(|t| self.tasks.get_mut(&t))
                    {
                        t.failed += 1;
                    }
                    self.drop_action(action, true, now, out);
                    self.want_selection("Action failed");
                }
                Ok(vec![action])
            }
            Command::PausePool => {
                self.user_paused = true;
                self.pause_running(now, out);
                Ok(vec![])
            }
            Command::PauseRobot => {
                self.robot_paused = true;
                self.pause_running(now, out);
                Ok(vec![])
            }
            Command::ResumePool => {
                self.user_paused = false;
                self.resume_running(now, out);
                Ok(vec![])
            }
            Command::ResumeRobot => {
                self.robot_paused = false;
                self.resume_running(now, out);
                Ok(vec![])
            }
            Command::Ping => Ok(vec![]),
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn add_task(
        &mut self,
        _file: String,
        task: Task,
        actions: BTreeMap<String, Action>,
        instances: u32,
        priority: Option<f64>,
        params: Vec<(String, String)>,
        targets: Vec<(String, u64)>,
        now: f64,
    ) -> Result<Vec<u64>, String> {
        // Every check first: a refused command changes nothing.
        let mut resolved = BTreeMap::new();
        for t in &task.targets {
            if let (Some(name), Some(id)) = (&t.name, t.id) {
                resolved.insert(name.clone(), id);
            }
        }
        for (name, id) in &targets {
            if !task
                .targets
                .iter()
                .any(|t| t.name.as_deref() == Some(name.as_str()))
            {
                return reject(format!("Task `{}` has no Target `{name}`", task.name));
            }
            resolved.insert(name.clone(), *id);
        }
        for t in &task.targets {
            if t.id.is_none()
                && let Some(name) = &t.name
                && !resolved.contains_key(name)
            {
                return reject(format!(
                    "Target `{name}` of Task `{}` needs an object id (--target {name}=ID)",
                    task.name
                ));
            }
        }
        for e in &task.entries {
            if let Some(f) = &e.filename
                && !actions.contains_key(f)
            {
                return reject(format!(
                    "Action file `{f}` of Task `{}` was not loaded",
                    task.name
                ));
            }
        }
        if task.tplan().sets.is_empty() {
            return reject(format!("Task `{}` has no Action to run", task.name));
        }
        let mut ids = Vec::new();
        for _ in 0..instances.max(1) {
            let id = self.next_task;
            self.next_task += 1;
            let mut def = task.clone();
            def.id = Some(id);
            self.tasks.insert(
                id,
                TaskState {
                    id,
                    priority: priority.unwrap_or(def.priority),
                    def,
                    actions: actions.clone(),
                    focus_raised: false,
                    set: 0,
                    paused: false,
                    finished_sets: false,
                    params: params.clone(),
                    targets: resolved.clone(),
                    placeholder: false,
                    origin: None,
                    failed: 0,
                    definitions_xml: TextCache::default(),
                },
            );
            self.add_set(id, now);
            ids.push(id);
        }
        self.want_selection("Task added");
        Ok(ids)
    }

    /// A Task holding a lone Action, so it is listed and ELs can refer back to it (§5.7.1).
    fn placeholder_task(&mut self, file: &str, action: &Action) -> TaskId {
        let id = self.next_task;
        self.next_task += 1;
        let def = Task {
            name: if action.name.is_empty() {
                file.to_string()
            } else {
                action.name.clone()
            },
            id: Some(id),
            priority: action.priority.unwrap_or(0.0),
            permanent: false,
            replay: false,
            description: Some("placeholder Task of a lone Action".into()),
            targets: vec![],
            entries: vec![TaskEntry {
                filename: Some(file.to_string()),
                order: 0,
                wall: false,
                last: true,
                parameters: vec![],
            }],
        };
        let mut actions = BTreeMap::new();
        actions.insert(file.to_string(), action.clone());
        self.tasks.insert(
            id,
            TaskState {
                id,
                priority: def.priority,
                def,
                actions,
                focus_raised: false,
                // Its one set is filled by the Action being added, not from the tPlan.
                set: 0,
                paused: false,
                finished_sets: false,
                params: vec![],
                targets: BTreeMap::new(),
                placeholder: true,
                origin: None,
                failed: 0,
                definitions_xml: TextCache::default(),
            },
        );
        id
    }

    /// Adds the Actions of the Task's current set (§5.6: all of one set at the same time).
    fn add_set(&mut self, task: TaskId, now: f64) {
        let Some(t) = self.tasks.get(&task) else {
            return;
        };
        let plan = t.def.tplan();
        let Some(set) = plan.sets.get(t.set) else {
            return;
        };
        let mut adds = Vec::new();
        for group in &set.groups {
            for &i in &group.entries {
                let entry = &t.def.entries[i];
                let Some(file) = &entry.filename else {
                    continue;
                };
                let Some(def) = t.actions.get(file) else {
                    continue;
                };
                let params = entry
                    .parameters
                    .iter()
                    .map(|p| (p.name.clone(), p.value.clone()))
                    .collect();
                adds.push((file.clone(), def.clone(), group.order, params));
            }
        }
        for (file, def, order, params) in adds {
            // Cannot fail for tPlan Actions: their Task exists.
            let _ = self.insert_action(task, file, def, Some(order), params, None, None, now);
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn insert_action(
        &mut self,
        task: TaskId,
        file: String,
        def: Action,
        group: Option<u32>,
        params: Vec<(String, String)>,
        event_object: Option<u64>,
        origin: Option<Origin>,
        now: f64,
    ) -> Result<ActionId, String> {
        let target = self.resolve_target(task, &def, event_object)?;
        let id = self.next_action;
        self.next_action += 1;
        let mut def = def;
        def.id = Some(id);
        def.task_id = Some(task);
        let kind = self.kind(&file, &def);
        let (placeholder_def, monitored_remote) = ActionState::flags_of(&def);
        self.actions.insert(
            id,
            ActionState {
                id,
                task,
                info: Box::new(ActionInfo {
                    file,
                    params,
                    event_object,
                    origin,
                    definition_xml: TextCache::default(),
                }),
                def: Box::new(def),
                placeholder_def,
                monitored_remote,
                group,
                added_at: now,
                paused: None,
                target,
                remote_sent: false,
                undone: 0,
                cost: None,
                cost_at: f64::NEG_INFINITY,
                kind,
                inherited_p: 0.0,
                task_paused: false,
            },
        );
        self.refresh_action_cache(id);
        if placeholder_def
            && self
                .actions
                .get(&id)
                .is_some_and(|a| !a.def.el_start.is_empty())
        {
            self.placeholder_els.push(id);
        }
        Ok(id)
    }

    fn resolve_target(
        &self,
        task: TaskId,
        def: &Action,
        event_object: Option<u64>,
    ) -> Result<Target, String> {
        let object = match &def.object {
            None => None,
            Some(ObjectRef::Id(id)) => Some(*id),
            Some(ObjectRef::Target(name)) if name == EVENT_TARGET => match event_object {
                Some(o) => Some(o),
                None => {
                    return reject(format!(
                        "Action `{}` reserves at the object of an event, but none was given",
                        def.name
                    ));
                }
            },
            Some(ObjectRef::Target(name)) => {
                match self.tasks.get(&task).and_then(|t| t.targets.get(name)) {
                    Some(id) => Some(*id),
                    None => {
                        return reject(format!(
                            "Action `{}` reserves at Target `{name}`, which its Task does not give",
                            def.name
                        ));
                    }
                }
            }
        };
        Ok(Target {
            object,
            location: def.location.as_deref().map(first3),
            sigma: def.sigma.as_deref().map(first3),
        })
    }

    /// Sends a message to another pool; it is kept (and written to disk) until answered.
    fn send_to_pool(&mut self, msg: Outgoing, out: &mut Vec<Output>) {
        let id = self.ids.next_id();
        out.push(match &msg {
            Outgoing::AddRemote {
                pool,
                file,
                origin,
                params,
                event_object,
            } => Output::SendRemote {
                id,
                pool: pool.clone(),
                file: file.clone(),
                origin: origin.clone(),
                params: params.clone(),
                event_object: *event_object,
            },
            Outgoing::RemoveRemote { pool, origin } => Output::RemoveRemote {
                id,
                pool: pool.clone(),
                origin: origin.clone(),
            },
            Outgoing::Notice { origin, notice } => Output::NotifyOrigin {
                id,
                origin: origin.clone(),
                notice: *notice,
            },
            Outgoing::TaskNotice { pool, task, notice } => Output::TellPool {
                id,
                pool: pool.clone(),
                task: *task,
                notice: *notice,
            },
        });
        self.outbox.insert(id, msg);
        self.changed();
    }

    /// The other pool answered message `id`. A refused remote Action fails the Action that sent
    /// it (§5.7.4, unrecoverable: the other pool cannot take it).
    fn on_delivered(
        &mut self,
        id: u64,
        result: Result<(), String>,
        now: f64,
        out: &mut Vec<Output>,
    ) {
        let Some(msg) = self.outbox.remove(&id) else {
            return;
        };
        self.changed();
        let (Outgoing::AddRemote { origin, pool, .. }, Err(why)) = (msg, result) else {
            return;
        };
        out.push(Output::Log(format!(
            "the {pool} pool refused the remote Action of Action {}: {why}",
            origin.action
        )));
        let action = origin.action;
        if self.running.as_ref().is_some_and(|r| r.action == action) {
            if let Some(a) = self.actions.get_mut(&action) {
                a.remote_sent = false;
            }
            self.finish_abort(AbortThen::Fail, now, out);
        } else if self.actions.get(&action).is_some_and(|a| a.remote_sent) {
            if let Some(a) = self.actions.get_mut(&action) {
                a.remote_sent = false;
            }
            if let Some(t) = self
                .actions
                .get(&action)
                .map(|a| a.task)
                .and_then(|t| self.tasks.get_mut(&t))
            {
                t.failed += 1;
            }
            self.drop_action(action, false, now, out);
            self.want_selection("remote Action refused");
        }
    }

    /// The stages that wait on another process, past their deadlines (§5.7.4: the Action's
    /// recoverable error; it is paused with the reason).
    fn check_deadlines(&mut self, now: f64, out: &mut Vec<Output>) {
        let Some(r) = &self.running else { return };
        if r.abort.is_some() {
            return;
        }
        let d = self.config.deadlines;
        let waited = now - r.stage_since;
        let action = r.action;
        match r.stage {
            Stage::Reserving => {
                let expected = self
                    .actions
                    .get(&action)
                    .and_then(|a| a.cost)
                    .map_or(0.0, |c| c.mean);
                let limit = d.reserve_min_s.max(d.reserve_factor * expected);
                if waited > limit {
                    out.push(Output::HaltReservation { action });
                    self.finish_abort(
                        AbortThen::Pause(format!("the reservation took longer than {limit:.0} s")),
                        now,
                        out,
                    );
                }
            }
            Stage::ElStart if !r.el_start_done && waited > d.el_s => {
                // The ELs may run or not: none is wanted any more.
                if let Some(task) = self.actions.get(&action).map(|a| a.task) {
                    let undo = self.el_start_undone(action, "ELstart was not confirmed");
                    if !undo.is_empty() {
                        self.emit_el_ops(action, task, ElPhase::Reverse, undo, out);
                    }
                }
                self.finish_abort(
                    AbortThen::Pause(format!(
                        "the event-listener did not confirm ELstart within {:.0} s",
                        d.el_s
                    )),
                    now,
                    out,
                );
            }
            Stage::ElFinal if waited > d.el_s => {
                out.push(Output::Log(format!(
                    "the event-listener did not confirm ELfinal of Action {action} within {:.0} s; the Action is done",
                    d.el_s
                )));
                self.finish_executed(now, out);
            }
            _ => {}
        }
    }

    // ------------------------------------------------------------------------------ removal

    /// Removes an Action; when it is running, it is aborted first (its aPlan winds down).
    /// `notify_remote`: tell the origin of a remote Action that it was removed here.
    fn remove_action(
        &mut self,
        id: ActionId,
        notify_remote: bool,
        now: f64,
        out: &mut Vec<Output>,
    ) {
        if self.running.as_ref().is_some_and(|r| r.action == id) {
            if let Some(a) = self.actions.get_mut(&id)
                && !notify_remote
            {
                a.info.origin = None;
            }
            self.abort_running(AbortThen::Remove, now, out);
            return;
        }
        self.drop_action(id, notify_remote, now, out);
        self.want_selection("Action removed");
    }

    /// Takes an Action out of the pool and keeps its Task's sets moving.
    fn drop_action(&mut self, id: ActionId, notify_remote: bool, now: f64, out: &mut Vec<Output>) {
        let Some(a) = self.actions.remove(&id) else {
            return;
        };
        self.changed();
        if let Some(remote) = &a.def.remote
            && a.remote_sent
            && remote.mode != RemoteMode::Unmonitored
        {
            // §5.6.1: removing a monitored placeholder or a mutual origin removes the remote Action.
            self.send_to_pool(
                Outgoing::RemoveRemote {
                    pool: remote.pool.clone(),
                    origin: Origin {
                        pool: self.config.resource.clone(),
                        task: a.task,
                        action: a.id,
                        mode: remote.mode,
                    },
                },
                out,
            );
        }
        if notify_remote && let Some(origin) = &a.info.origin {
            self.send_to_pool(
                Outgoing::Notice {
                    origin: origin.clone(),
                    notice: RemoteNotice::Removed,
                },
                out,
            );
        }
        self.after_action_left(&a, now, out);
    }

    /// Moves the Task on once an Action of its current set is executed or removed.
    fn after_action_left(&mut self, a: &ActionState, now: f64, out: &mut Vec<Output>) {
        let task = a.task;
        let Some(t) = self.tasks.get(&task) else {
            return;
        };
        let set_pending = self
            .actions
            .values()
            .any(|x| x.task == task && x.group.is_some());
        if set_pending || (a.group.is_none() && !t.placeholder) {
            return;
        }
        self.advance_task(task, now, out);
    }

    fn advance_task(&mut self, task: TaskId, now: f64, out: &mut Vec<Output>) {
        let Some(t) = self.tasks.get_mut(&task) else {
            return;
        };
        if t.finished_sets {
            return;
        }
        let sets = if t.placeholder {
            1
        } else {
            t.def.tplan().sets.len()
        };
        if t.set + 1 < sets {
            t.set += 1;
            self.add_set(task, now);
            self.want_selection("next set of a Task");
            return;
        }
        // The last set is done (§5.6): episodic ends, permanent stays, replayed starts over.
        if t.def.replay {
            t.set = 0;
            // §5.2: the focus was on this round; the next one earns it again when it executes.
            if t.focus_raised {
                t.focus_raised = false;
                t.priority -= self.config.focus_raise;
            }
            self.refresh_task_cache(task);
            self.add_set(task, now);
            self.want_selection("Task replayed");
        } else if t.def.permanent {
            t.finished_sets = true;
        } else {
            let failed = t.failed;
            self.end_task(task, TaskOutcome::Completed { failed }, out);
        }
    }

    fn end_task(&mut self, task: TaskId, outcome: TaskOutcome, out: &mut Vec<Output>) {
        let loose: Vec<ActionId> = self
            .actions
            .values()
            .filter(|a| a.task == task)
            .map(|a| a.id)
            .collect();
        for id in loose {
            if let Some(a) = self.actions.remove(&id)
                && let Some(origin) = &a.info.origin
            {
                self.send_to_pool(
                    Outgoing::Notice {
                        origin: origin.clone(),
                        notice: RemoteNotice::Removed,
                    },
                    out,
                );
            }
        }
        if self.tasks.remove(&task).is_some() {
            self.wanted_els.retain(|k, _| k.0 != task);
            out.push(Output::StopTaskEls { task });
            out.push(Output::TaskEnded { task, outcome });
            if self.ended.len() >= ENDED_KEPT {
                self.ended.remove(0);
            }
            self.ended.push((task, outcome));
            self.changed();
        }
    }

    /// §5.7.2: a paused Task's Actions are left out of selection; its running one is aborted
    /// and put back undone. Its ELs go on (the world does not pause).
    fn pause_task(&mut self, t: TaskId, now: f64, out: &mut Vec<Output>) {
        let Some(task) = self.tasks.get_mut(&t) else {
            return;
        };
        task.paused = true;
        self.refresh_task_cache(t);
        self.changed();
        if let Some(r) = &self.running
            && self.actions.get(&r.action).is_some_and(|a| a.task == t)
        {
            self.abort_running(AbortThen::Requeue, now, out);
        }
    }

    fn resume_task(&mut self, t: TaskId) {
        let Some(task) = self.tasks.get_mut(&t) else {
            return;
        };
        task.paused = false;
        for a in self.actions.values_mut().filter(|a| a.task == t) {
            a.paused = None;
        }
        self.refresh_task_cache(t);
        self.changed();
        self.want_selection("Task resumed");
    }

    /// The other pools hear what happened to Task `task`, for the Actions its ELs added there.
    fn tell_other_pools(&mut self, task: TaskId, notice: TaskNotice, out: &mut Vec<Output>) {
        for pool in self.config.other_pools.clone() {
            self.send_to_pool(Outgoing::TaskNotice { pool, task, notice }, out);
        }
    }

    fn remove_task(&mut self, task: TaskId, outcome: TaskOutcome, now: f64, out: &mut Vec<Output>) {
        let running_here = self
            .running
            .as_ref()
            .and_then(|r| self.actions.get(&r.action))
            .is_some_and(|a| a.task == task);
        let ids: Vec<ActionId> = self
            .actions
            .values()
            .filter(|a| a.task == task)
            .map(|a| a.id)
            .collect();
        // Remote Actions tied to the removed ones go too.
        for id in &ids {
            if self.running.as_ref().is_some_and(|r| r.action == *id) {
                continue;
            }
            if let Some(a) = self.actions.get(id) {
                let a = a.clone();
                if let Some(remote) = &a.def.remote
                    && a.remote_sent
                    && remote.mode != RemoteMode::Unmonitored
                {
                    self.send_to_pool(
                        Outgoing::RemoveRemote {
                            pool: remote.pool.clone(),
                            origin: Origin {
                                pool: self.config.resource.clone(),
                                task,
                                action: a.id,
                                mode: remote.mode,
                            },
                        },
                        out,
                    );
                }
                if let Some(origin) = &a.info.origin {
                    self.send_to_pool(
                        Outgoing::Notice {
                            origin: origin.clone(),
                            notice: RemoteNotice::Removed,
                        },
                        out,
                    );
                }
                self.actions.remove(id);
            }
        }
        if running_here {
            self.abort_running(AbortThen::Remove, now, out);
        }
        self.end_task(task, outcome, out);
        self.want_selection("Task removed");
    }

    // ------------------------------------------------------------------------------ selection

    /// Runs a wanted selection; false when none was wanted or it has to wait.
    fn maybe_select(&mut self, now: f64, out: &mut Vec<Output>) -> bool {
        let Some(why) = self.select_wanted.clone() else {
            return false;
        };
        if self.is_paused() {
            return false;
        }
        if let Some(r) = &self.running
            && (r.abort.is_some() || matches!(r.stage, Stage::ElFinal | Stage::MutualHold))
        {
            // Not interruptible now: select again when it ends.
            return false;
        }
        if self.pending_costs.is_some() {
            self.reselect_after_costs = true;
            self.select_wanted = None;
            return false;
        }
        self.select_wanted = None;
        let running = self.running.as_ref().map(|r| r.action);
        let reuse = self.config.cost_reuse_s;
        // In the same pass: whether every candidate's cost is fresh enough to decide on.
        let mut all_fresh = reuse > 0.0;
        let targets: Vec<(ActionId, Target)> = self
            .actions
            .values()
            .filter(|a| (running == Some(a.id) || Self::selectable(a)) && !a.target.is_irrelevant())
            .inspect(|a| all_fresh &= a.cost.is_some() && now - a.cost_at <= reuse)
            .map(|a| (a.id, a.target))
            .collect();
        if targets.is_empty() || all_fresh {
            self.decide(&why, now, out);
        } else {
            let request = self.next_request;
            self.next_request += 1;
            self.pending_costs = Some((request, why));
            self.costs_asked_at = now;
            out.push(Output::RequestCosts { request, targets });
        }
        true
    }

    fn on_costs(&mut self, request: u64, costs: Vec<Cost>, now: f64, out: &mut Vec<Output>) {
        let Some((pending, why)) = self.pending_costs.clone() else {
            return;
        };
        if pending != request {
            return;
        }
        self.pending_costs = None;
        self.incoming_costs = costs;
        if self.reselect_after_costs {
            self.reselect_after_costs = false;
            self.want_selection(&why);
        }
        if self.running.as_ref().is_some_and(|r| r.abort.is_some()) || self.is_paused() {
            return;
        }
        self.decide(&why, now, out);
    }

    fn decide(&mut self, why: &str, now: f64, out: &mut Vec<Output>) {
        let running = self.running.as_ref().map(|r| r.action);
        let wind_up = if running.is_some() {
            self.config.wind_up
        } else {
            (0.0, 0.0)
        };
        let aging = self.config.aging_per_s;
        let (t_ave, policy) = (self.t_ave.mean, self.config.policy);
        let mut candidates = std::mem::take(&mut self.spare_terms);
        candidates.clear();
        candidates.reserve(self.actions.len());
        // Costs come back in the order asked, the pool's id order: merged in this same pass.
        let mut costs = std::mem::take(&mut self.incoming_costs);
        if !costs.is_sorted_by_key(|c| c.action) {
            costs.sort_by_key(|c| c.action);
        }
        let mut ci = 0;
        let asked_at = self.costs_asked_at;
        let stats = &self.stats;
        for a in self.actions.values_mut() {
            while ci < costs.len() && costs[ci].action < a.id {
                ci += 1;
            }
            if ci < costs.len() && costs[ci].action == a.id {
                a.cost = Some(costs[ci]);
                a.cost_at = asked_at;
                ci += 1;
            }
            let is_running = running == Some(a.id);
            if !is_running && !Self::selectable(a) {
                continue;
            }
            let (t_r, v_r) = if a.target.is_irrelevant() {
                (0.0, 0.0)
            } else {
                match a.cost {
                    Some(c) if c.reachable => (c.mean, c.variance),
                    // Unreachable, or not estimated yet: not a candidate this time.
                    _ => continue,
                }
            };
            let s = &stats[a.kind];
            candidates.push(Terms::evaluate(
                a.id,
                a.task,
                a.kind,
                a.inherited_p + aging * (now - a.added_at).max(0.0),
                (s.time.mean, s.time.variance),
                (t_r, v_r),
                wind_up,
                is_running,
                s.chosen,
                t_ave,
                policy,
            ));
        }
        let winner =
            choose(&candidates, self.config.policy, &mut self.rng).map(|i| candidates[i].action);
        self.selections += 1;
        self.explanations.push_back(Explanation {
            at: now,
            trigger: why.to_string(),
            policy: self.config.policy,
            t_ave: self.t_ave.mean,
            candidates,
            winner,
        });
        self.explanation_terms += self.explanations.back().map_or(0, |e| e.candidates.len());
        while self.explanations.len() > 1
            && (self.explanations.len() > self.config.explanations.max(1)
                || self.explanation_terms > self.config.explanation_terms)
        {
            if let Some(old) = self.explanations.pop_front() {
                self.explanation_terms -= old.candidates.len();
                self.spare_terms = old.candidates;
            }
        }
        self.status_changed = true;
        match (winner, running) {
            (Some(w), Some(r)) if w == r => {}
            (Some(_), Some(_)) => {
                // Pre-empted (§7.2.5 step 4): undone, and selection runs again once it has wound down.
                self.abort_running(AbortThen::Requeue, now, out);
                self.want_selection("pre-empted");
            }
            (Some(w), None) => self.start(w, now, out),
            (None, _) => {}
        }
    }

    // ------------------------------------------------------------------------------ execution

    fn start(&mut self, id: ActionId, now: f64, out: &mut Vec<Output>) {
        let Some(a) = self.actions.get(&id) else {
            return;
        };
        let task = a.task;
        let kind = a.kind;
        let target = a.target;
        let origin = a.info.origin.clone();
        if let Some(t) = self.tasks.get_mut(&task)
            && !t.focus_raised
        {
            // §5.2: the Task's first executing Action raises its priority, to keep the focus.
            t.focus_raised = true;
            t.priority += self.config.focus_raise;
            self.refresh_task_cache(task);
        }
        self.stats[kind].chosen += 1;
        if let Some(origin) = origin
            && origin.mode != RemoteMode::Unmonitored
        {
            self.send_to_pool(
                Outgoing::Notice {
                    origin,
                    notice: RemoteNotice::Started,
                },
                out,
            );
        }
        self.running = Some(Running {
            action: id,
            stage: Stage::Reserving,
            run: None,
            stage_since: now,
            reserve_started: now,
            el_start_done: false,
            paused: false,
            abort: None,
        });
        self.changed();
        if target.is_irrelevant() {
            self.enter_el_start(now, out);
        } else {
            out.push(Output::Reserve { action: id, target });
        }
    }

    fn set_stage(&mut self, stage: Stage, now: f64) {
        if let Some(r) = &mut self.running {
            r.stage = stage;
            r.stage_since = now;
        }
        self.changed();
    }

    fn on_reserved(
        &mut self,
        action: ActionId,
        ok: bool,
        message: String,
        now: f64,
        out: &mut Vec<Output>,
    ) {
        let Some(r) = &self.running else { return };
        if r.action != action || r.stage != Stage::Reserving {
            return;
        }
        let took = now - r.reserve_started;
        if !ok {
            // The Resource could not get there: recoverable, so the Action is paused (§5.7.4).
            self.finish_abort(
                AbortThen::Pause(format!("reservation failed: {message}")),
                now,
                out,
            );
            return;
        }
        self.t_ave.update(took.max(0.0), self.config.t_ave_lambda);
        if self.t_ave.mean <= 0.0 {
            self.t_ave.mean = self.config.t_ave_initial;
        }
        self.enter_el_start(now, out);
    }

    fn ids_for(&self, action: ActionId) -> Option<(TaskId, ActionId)> {
        self.actions.get(&action).map(|a| (a.task, a.id))
    }

    /// Fills the empty ids of EL interactions with the Action's and its Task's (appendix B).
    fn resolve_el_ops(&self, action: ActionId, ops: &[ElOp]) -> Vec<ElOp> {
        let Some((task, aid)) = self.ids_for(action) else {
            return vec![];
        };
        ops.iter()
            .map(|op| match op {
                ElOp::Add(add) => {
                    let mut add = add.clone();
                    add.task_id = Some(add.task_id.unwrap_or(task));
                    add.action_id = Some(add.action_id.unwrap_or(aid));
                    ElOp::Add(add)
                }
                ElOp::Remove(rm) => {
                    let mut rm = rm.clone();
                    rm.task_id = Some(rm.task_id.unwrap_or(task));
                    rm.action_id = Some(rm.action_id.unwrap_or(aid));
                    ElOp::Remove(rm)
                }
            })
            .collect()
    }

    /// Sends the running Action's EL interactions of `phase`; false when it has none.
    fn send_el_ops(&mut self, phase: ElPhase, out: &mut Vec<Output>) -> bool {
        let Some(id) = self.running.as_ref().map(|r| r.action) else {
            return false;
        };
        let Some(a) = self.actions.get(&id) else {
            return false;
        };
        let ops = match phase {
            ElPhase::Start => &a.def.el_start,
            ElPhase::Final => &a.def.el_final,
            ElPhase::Reverse | ElPhase::Command => return false,
        };
        if ops.is_empty() {
            return false;
        }
        let ops = self.resolve_el_ops(id, ops);
        let task = a.task;
        self.emit_el_ops(id, task, phase, ops, out);
        true
    }

    /// Sends EL interactions of Action `action`, and keeps the set of wanted ELs in step with
    /// them: an ADD wants its EL running, an RM (or a reversal) no longer.
    fn emit_el_ops(
        &mut self,
        action: ActionId,
        task: TaskId,
        phase: ElPhase,
        ops: Vec<ElOp>,
        out: &mut Vec<Output>,
    ) {
        // An EL that names no object watches its Action's (e.g. the human "Track human" follows).
        let object = self
            .actions
            .get(&action)
            .and_then(|a| a.target.object.or(a.info.event_object));
        for op in &ops {
            match op {
                ElOp::Add(add) => {
                    let key = (
                        add.task_id.unwrap_or(task),
                        add.action_id.unwrap_or(action),
                        add.el_id.unwrap_or(0),
                    );
                    self.wanted_els.insert(
                        key,
                        WantedEl {
                            task: key.0,
                            action: key.1,
                            el_id: key.2,
                            source: add.source.clone(),
                            object,
                        },
                    );
                }
                ElOp::Remove(rm) => {
                    // As the event-listener does: this exact instance, or the Task's EL of that id.
                    let (t, el) = (rm.task_id.unwrap_or(task), rm.el_id.unwrap_or(0));
                    self.wanted_els.retain(|k, _| !(k.0 == t && k.2 == el));
                }
            }
        }
        self.changed();
        out.push(Output::ElOps {
            action,
            task,
            phase,
            ops,
            object,
        });
    }

    fn enter_el_start(&mut self, now: f64, out: &mut Vec<Output>) {
        self.set_stage(Stage::ElStart, now);
        if !self.send_el_ops(ElPhase::Start, out) {
            self.el_start_finished(now, out);
        }
    }

    fn on_el_ops_done(&mut self, action: ActionId, now: f64, out: &mut Vec<Output>) {
        let Some(r) = &self.running else { return };
        if r.action != action {
            return;
        }
        match r.stage {
            Stage::ElStart => self.el_start_finished(now, out),
            Stage::ElFinal => self.finish_executed(now, out),
            _ => {}
        }
    }

    fn el_start_finished(&mut self, now: f64, out: &mut Vec<Output>) {
        let Some(r) = &mut self.running else { return };
        r.el_start_done = true;
        if let Some(then) = r.abort.clone() {
            // §5.7.2 stage 2: the abort takes effect after the blocking ELstart, which is reversed.
            self.reverse_el_start(out);
            self.finish_abort(then, now, out);
            return;
        }
        if r.paused {
            // Paused with the pool: the aPlan starts on resume.
            return;
        }
        self.enter_plan(now, out);
    }

    fn enter_plan(&mut self, now: f64, out: &mut Vec<Output>) {
        self.set_stage(Stage::Plan, now);
        let Some(r) = &self.running else { return };
        let id = r.action;
        let Some(a) = self.actions.get(&id).cloned() else {
            return;
        };
        if let Some(remote) = &a.def.remote {
            let origin = Origin {
                pool: self.config.resource.clone(),
                task: a.task,
                action: a.id,
                mode: remote.mode,
            };
            if !a.remote_sent {
                self.send_to_pool(
                    Outgoing::AddRemote {
                        pool: remote.pool.clone(),
                        file: remote.filename.clone(),
                        origin,
                        params: self.merged_params(&a),
                        event_object: a.info.event_object,
                    },
                    out,
                );
                if let Some(x) = self.actions.get_mut(&id) {
                    x.remote_sent = remote.mode != RemoteMode::Unmonitored;
                }
            }
            match remote.mode {
                RemoteMode::Unmonitored => self.enter_el_final(now, out),
                RemoteMode::Monitored => {
                    // A placeholder now, until the remote Action ran; the Resource is free.
                    self.running = None;
                    self.changed();
                    self.want_selection("monitored remote Action sent");
                }
                RemoteMode::Mutual => self.set_stage(Stage::MutualHold, now),
            }
            return;
        }
        let Some(_) = &a.def.plan else {
            self.enter_el_final(now, out);
            return;
        };
        let run = self.ids.next_id();
        self.next_run += 1;
        if let Some(r) = &mut self.running {
            r.run = Some(run);
        }
        out.push(Output::RunPlan {
            run,
            action: id,
            task: a.task,
            file: a.info.file.clone(),
            def: a.def.clone(),
            params: self.merged_params(&a),
            object: a.target.object,
            target: a.target,
        });
    }

    /// Parameters for the aPlan: the Task's command values, then the tPlan entry's, then the
    /// Action's own command values, later ones overriding; Targets by name.
    fn merged_params(&self, a: &ActionState) -> Vec<(String, String)> {
        let mut merged: BTreeMap<String, String> = BTreeMap::new();
        if let Some(t) = self.tasks.get(&a.task) {
            for (name, id) in &t.targets {
                merged.insert(name.clone(), id.to_string());
            }
            for (k, v) in &t.params {
                merged.insert(k.clone(), v.clone());
            }
        }
        for (k, v) in &a.info.params {
            merged.insert(k.clone(), v.clone());
        }
        merged.into_iter().collect()
    }

    fn on_plan_result(
        &mut self,
        run: u64,
        outcome: PlanOutcome,
        elapsed: f64,
        now: f64,
        out: &mut Vec<Output>,
    ) {
        let Some(r) = &self.running else { return };
        if r.run != Some(run) {
            return;
        }
        if let Some(then) = r.abort.clone() {
            self.reverse_el_start(out);
            self.finish_abort(then, now, out);
            return;
        }
        match outcome {
            PlanOutcome::Succeeded => {
                if let Some((kind, lambda)) =
                    self.actions.get(&r.action).map(|a| (a.kind, a.def.lambda))
                {
                    self.stats[kind].time.update(
                        elapsed.max(0.0),
                        lambda.unwrap_or(self.config.default_lambda),
                    );
                }
                self.enter_el_final(now, out);
            }
            PlanOutcome::Failed {
                recoverable,
                message,
            } => {
                self.reverse_el_start(out);
                let then = if recoverable {
                    AbortThen::Pause(message)
                } else {
                    AbortThen::Fail
                };
                self.finish_abort(then, now, out);
            }
            PlanOutcome::Aborted => {
                // Not asked for (e.g. the executor restarted): the Action is undone.
                self.reverse_el_start(out);
                self.finish_abort(AbortThen::Requeue, now, out);
            }
        }
    }

    fn enter_el_final(&mut self, now: f64, out: &mut Vec<Output>) {
        self.set_stage(Stage::ElFinal, now);
        if !self.send_el_ops(ElPhase::Final, out) {
            self.finish_executed(now, out);
        }
    }

    /// The running Action's ELfinal is done: it was executed.
    fn finish_executed(&mut self, now: f64, out: &mut Vec<Output>) {
        let Some(r) = self.running.take() else { return };
        self.changed();
        let Some(a) = self.actions.remove(&r.action) else {
            self.want_selection("Action executed");
            return;
        };
        self.executed(a, now, out);
    }

    /// The remote Action that Action `id` sent ran while `id` is not running here (a monitored
    /// placeholder; a mutual origin interrupted meanwhile): `id` is executed too (§5.6.1, Table
    /// 5.1). Its ELfinal is carried out without waiting for it, as the Resource is not held.
    fn remote_executed(&mut self, id: ActionId, now: f64, out: &mut Vec<Output>) {
        let Some(a) = self.actions.get(&id) else {
            return;
        };
        if !a.def.el_final.is_empty() {
            let ops = self.resolve_el_ops(id, &a.def.el_final);
            let task = a.task;
            self.emit_el_ops(id, task, ElPhase::Final, ops, out);
        }
        let Some(mut a) = self.actions.remove(&id) else {
            return;
        };
        a.remote_sent = false;
        self.changed();
        self.executed(a, now, out);
    }

    /// Action `a`, executed and out of the pool: whoever sent it is told, its or-alternatives
    /// leave with it (§5.6), and its Task moves on.
    fn executed(&mut self, a: ActionState, now: f64, out: &mut Vec<Output>) {
        if let Some(origin) = &a.info.origin
            && origin.mode != RemoteMode::Unmonitored
        {
            self.send_to_pool(
                Outgoing::Notice {
                    origin: origin.clone(),
                    notice: RemoteNotice::Done,
                },
                out,
            );
        }
        if let Some(order) = a.group.filter(|o| *o != u32::MAX) {
            let alternatives: Vec<ActionId> = self
                .actions
                .values()
                .filter(|x| x.task == a.task && x.group == Some(order))
                .map(|x| x.id)
                .collect();
            for alt in alternatives {
                self.drop_action(alt, true, now, out);
            }
        }
        self.after_action_left(&a, now, out);
        self.want_selection("Action executed");
    }

    fn reverse_el_start(&mut self, out: &mut Vec<Output>) {
        let Some(r) = &self.running else { return };
        if !r.el_start_done {
            return;
        }
        let id = r.action;
        let Some(task) = self.actions.get(&id).map(|a| a.task) else {
            return;
        };
        let reversed = self.el_start_undone(id, "reversing ELstart of an interrupted Action");
        if !reversed.is_empty() {
            self.emit_el_ops(id, task, ElPhase::Reverse, reversed, out);
        }
    }

    /// The removals that undo Action `id`'s ELstart (its ADDs), saying `why`.
    fn el_start_undone(&self, id: ActionId, why: &str) -> Vec<ElOp> {
        let Some(a) = self.actions.get(&id) else {
            return Vec::new();
        };
        self.resolve_el_ops(id, &a.def.el_start)
            .into_iter()
            .filter_map(|op| match op {
                ElOp::Add(add) => Some(ElOp::Remove(ElRemove {
                    task_id: add.task_id,
                    action_id: add.action_id,
                    el_id: add.el_id,
                    comment: Some(why.into()),
                })),
                ElOp::Remove(_) => None,
            })
            .collect()
    }

    /// Interrupts the running Action according to its stage (§5.7.2).
    fn abort_running(&mut self, then: AbortThen, now: f64, out: &mut Vec<Output>) {
        let Some(r) = &mut self.running else { return };
        if r.abort.is_some() {
            // Already winding down: the stronger outcome wins.
            let weaker = matches!(r.abort, Some(AbortThen::Requeue | AbortThen::Pause(_)));
            if matches!(then, AbortThen::Remove | AbortThen::Fail)
                || (weaker && matches!(then, AbortThen::Executed))
            {
                r.abort = Some(then);
            }
            return;
        }
        match r.stage {
            Stage::Reserving => {
                // Stage 1: the reservation is simply halted.
                let action = r.action;
                out.push(Output::HaltReservation { action });
                self.finish_abort(then, now, out);
            }
            Stage::ElStart if !r.el_start_done => {
                // Stage 2: ELstart blocks; the abort takes effect when it is done.
                r.abort = Some(then);
            }
            Stage::ElStart => {
                self.reverse_el_start(out);
                self.finish_abort(then, now, out);
            }
            Stage::Plan => match r.run {
                Some(run) => {
                    r.abort = Some(then);
                    out.push(Output::AbortPlan { run });
                }
                None => self.finish_abort(then, now, out),
            },
            Stage::ElFinal => {
                // Stage 3: the effect is already in place; the Action completes.
                if matches!(then, AbortThen::Remove) {
                    r.abort = None;
                }
            }
            Stage::MutualHold => {
                // §5.6.1: a mutual Action needs both Resources at once; once this one is let go
                // (paused, pre-empted, restarted, removed), the remote one may not run without it.
                // Selected again, the origin sends it anew.
                let action = r.action;
                if !matches!(then, AbortThen::Executed) {
                    self.withdraw_remote(action, out);
                }
                self.finish_abort(then, now, out);
            }
        }
        self.changed();
    }

    /// Removes the monitored or mutual remote Action that Action `id` sent from the other pool.
    fn withdraw_remote(&mut self, id: ActionId, out: &mut Vec<Output>) {
        let Some(a) = self.actions.get_mut(&id) else {
            return;
        };
        let Some(remote) = a.def.remote.clone() else {
            return;
        };
        if !a.remote_sent || remote.mode == RemoteMode::Unmonitored {
            return;
        }
        a.remote_sent = false;
        let origin = Origin {
            pool: self.config.resource.clone(),
            task: a.task,
            action: a.id,
            mode: remote.mode,
        };
        self.changed();
        self.send_to_pool(
            Outgoing::RemoveRemote {
                pool: remote.pool,
                origin,
            },
            out,
        );
    }

    /// The interrupted Action has wound down: requeue it undone, pause it or drop it.
    fn finish_abort(&mut self, then: AbortThen, now: f64, out: &mut Vec<Output>) {
        let Some(r) = self.running.take() else { return };
        self.changed();
        let id = r.action;
        match then {
            AbortThen::Requeue | AbortThen::Pause(_) => {
                let mut tell = None;
                if let Some(a) = self.actions.get_mut(&id) {
                    a.undone += 1;
                    if let AbortThen::Pause(msg) = then {
                        a.paused = Some(msg);
                    }
                    if let Some(origin) = &a.info.origin
                        && origin.mode != RemoteMode::Unmonitored
                    {
                        tell = Some(origin.clone());
                    }
                }
                if let Some(origin) = tell {
                    self.send_to_pool(
                        Outgoing::Notice {
                            origin,
                            notice: RemoteNotice::Interrupted,
                        },
                        out,
                    );
                }
            }
            AbortThen::Remove => self.drop_action(id, true, now, out),
            AbortThen::Fail => {
                if let Some(task) = self.actions.get(&id).map(|a| a.task)
                    && let Some(t) = self.tasks.get_mut(&task)
                {
                    t.failed += 1;
                }
                self.drop_action(id, true, now, out);
            }
            AbortThen::Executed => self.remote_executed(id, now, out),
        }
        self.want_selection("Action interrupted");
    }

    fn pause_running(&mut self, now: f64, out: &mut Vec<Output>) {
        let Some(r) = &mut self.running else { return };
        if r.paused {
            return;
        }
        match r.stage {
            Stage::Reserving => self.abort_running(AbortThen::Requeue, now, out),
            Stage::ElStart => r.paused = true,
            Stage::Plan => {
                r.paused = true;
                if let Some(run) = r.run {
                    out.push(Output::PausePlan { run });
                }
            }
            // Holding for a mutual Action: let go, and the remote Action with it (§5.6.1).
            Stage::MutualHold => self.abort_running(AbortThen::Requeue, now, out),
            Stage::ElFinal => {}
        }
    }

    fn resume_running(&mut self, now: f64, out: &mut Vec<Output>) {
        if self.is_paused() {
            return;
        }
        if let Some(r) = &mut self.running
            && r.paused
        {
            r.paused = false;
            match r.stage {
                Stage::ElStart if r.el_start_done => self.enter_plan(now, out),
                Stage::Plan => {
                    if let Some(run) = r.run {
                        out.push(Output::ContinuePlan { run });
                    }
                }
                _ => {}
            }
        }
        self.want_selection("pool resumed");
    }

    fn on_remote(
        &mut self,
        action: ActionId,
        notice: RemoteNotice,
        now: f64,
        out: &mut Vec<Output>,
    ) {
        let Some(a) = self.actions.get(&action) else {
            return;
        };
        let Some(remote) = a.def.remote.clone() else {
            return;
        };
        let sent = a.remote_sent;
        let stage = self
            .running
            .as_ref()
            .filter(|r| r.action == action)
            .map(|r| r.stage);
        match (remote.mode, notice) {
            (_, RemoteNotice::Started) => {}
            (RemoteMode::Monitored, RemoteNotice::Done) => {
                // The remote Action ran: the placeholder is executed, its ELfinal included.
                self.remote_executed(action, now, out);
                self.want_selection("monitored remote Action done");
            }
            (RemoteMode::Mutual, RemoteNotice::Done) if !sent => {
                // Withdrawn since (the origin was let go): the origin sends it again when it holds.
                self.status_changed = true;
                return;
            }
            (RemoteMode::Mutual, RemoteNotice::Done) => match stage {
                Some(Stage::MutualHold) => {
                    if let Some(x) = self.actions.get_mut(&action) {
                        x.remote_sent = false;
                    }
                    self.enter_el_final(now, out);
                }
                // Selected again after an interruption, on its way back to holding.
                Some(_) => self.abort_running(AbortThen::Executed, now, out),
                None => {
                    self.remote_executed(action, now, out);
                    self.want_selection("mutual remote Action done");
                }
            },
            (RemoteMode::Mutual, RemoteNotice::Interrupted) if stage == Some(Stage::MutualHold) => {
                // §5.6.1: an interrupted mutual Action restarts its origin; the remote one stays
                // in its pool, treated like any other Action there.
                self.finish_abort(AbortThen::Requeue, now, out);
            }
            (_, RemoteNotice::Removed) => {
                if let Some(x) = self.actions.get_mut(&action) {
                    x.remote_sent = false;
                }
                self.remove_action(action, false, now, out);
            }
            _ => {}
        }
        self.status_changed = true;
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
            .values()
            .filter(|a| a.task == task && a.group.is_some())
            .map(|a| a.id)
            .collect()
    }
}
