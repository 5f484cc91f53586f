//! apctl / event-listener / other pools ↔ action-pool (thesis §5.7): commands with correlation ids,
//! their replies, the pool's status, and the notices one pool sends another about remote Actions
//! (§5.6.1). The pool's full listing (Tasks, Actions, the explanation of each selection) varies in
//! structure, so it travels as an encoded `[u8]` sample behind [`PoolListingHeader`].

use iceoryx2::prelude::ZeroCopySend;

use crate::wire::{Flag, List, Tag};

use crate::common::{CorrelationId, FileRef, Message, Name, Pose2, ReplyStatus, Resource, Stamp};

/// Most Task parameters one command carries.
pub const MAX_PARAMS: usize = 16;
/// Most Targets one command carries.
pub const MAX_TARGETS: usize = 8;
/// Most instances one `AddTask` creates.
pub const MAX_INSTANCES: usize = 16;

crate::wire_enum! {
    /// What a [`PoolCommand`] asks (§5.7, and the RESPONSE commands of an EL, Table 6.3).
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
    #[repr(C)]
    pub enum PoolCommandKind {
        /// Nothing; answers with the status (a liveness probe).
        #[default]
        Ping,
        /// Add `instances` instances of the Task in `file` (§5.7.1).
        AddTask,
        /// Add the Action in `file`: to Task `task_id`, or in a new placeholder Task (§5.7.1).
        AddAction,
        RemoveTask,
        PauseTask,
        ResumeTask,
        /// Remove Action `action_id` (an EL's `rmAction`).
        RemoveAction,
        /// Abort Action `action_id` if it runs and put it back, undone (§5.3).
        RestartAction,
        PausePool,
        ResumePool,
        /// Pause every pool of the robot (each pool receives it).
        PauseRobot,
        ResumeRobot,
        /// A remote Action sent by another pool (§5.6.1); `origin` says from where and how.
        AddRemoteAction,
        /// The origin of a remote Action removed it (monitored placeholder or mutual origin removed).
        RemoveRemoteAction,
        /// What happened to a remote Action (`notice`, one of the `NOTICE_` values), told by the pool
        /// that runs it to the pool it came from (`origin`); answered once the origin has taken it in.
        RemoteNotice,
        /// Task `origin.task_id` of pool `origin.pool` was paused, resumed or removed (`notice`, one
        /// of the `TASK_` values): the Actions its ELs added to this pool follow it (§5.7.2).
        TaskNotice,
        /// An EL noticed an error of Action `action_id` (§5.7.4): `notice` is its severity, one of
        /// the `ERROR_` values, `message` its error string.
        ActionError,
        /// Start the EL in `file` as EL `el_id` of Task `task_id` (a person's command).
        AddEl,
        /// Stop EL `el_id` of Task `task_id` (a person's command).
        RemoveEl,
        /// Write the state as one XML file now (§6.2.1), for a person who reads or edits it;
        /// answered once it is on disk, with its path as the message.
        Snapshot,
    }
}

/// [`PoolCommand::notice`] of a [`PoolCommandKind::RemoteNotice`] (checked on receipt).
pub const NOTICE_STARTED: u32 = 1;
pub const NOTICE_INTERRUPTED: u32 = 2;
pub const NOTICE_DONE: u32 = 3;
pub const NOTICE_REMOVED: u32 = 4;

/// [`PoolCommand::notice`] of a [`PoolCommandKind::TaskNotice`] (checked on receipt).
pub const TASK_PAUSED: u32 = 1;
pub const TASK_RESUMED: u32 = 2;
pub const TASK_REMOVED: u32 = 3;

/// [`PoolCommand::notice`] of a [`PoolCommandKind::ActionError`] (checked on receipt): the
/// Action is paused with the error string, or aborted and removed as failed.
pub const ERROR_RECOVERABLE: u32 = 1;
pub const ERROR_SERIOUS: u32 = 2;

/// A parameter value given with a command; overrides the Action files' values.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct ParamArg {
    pub name: Name,
    pub value: FileRef,
}

/// A Target given with a command: the world-model object a Task's Target names.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct TargetArg {
    pub name: Name,
    pub object: u64,
}

/// How a remote Action is tied to its origin (§5.6.1), as [`RemoteOrigin::mode`] carries it: an
/// integer, checked on receipt (the model's `tasks::model::RemoteMode` is the one enum).
pub const MODE_UNMONITORED: u32 = 0;
pub const MODE_MONITORED: u32 = 1;
pub const MODE_MUTUAL: u32 = 2;

/// Where a remote Action comes from.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct RemoteOrigin {
    /// The robot of `pool` (its `ap/<robot>/` name); empty: the receiver's own robot.
    pub robot: Name,
    pub pool: Resource,
    pub task_id: u64,
    pub action_id: u64,
    /// One of the `MODE_` values.
    pub mode: u32,
}

/// A command to one pool. `id` is unique across the sender's lives (`peer_protocol::RequestIds`);
/// a repeated id is not applied twice. A sender that has no answer sends the same command again
/// with the same id and a higher `attempt`.
#[derive(Debug, Clone, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct PoolCommand {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub id: CorrelationId,
    /// 0 for the first send, then 1, 2, … for each resend of the same command.
    pub attempt: u32,
    /// For [`PoolCommandKind::RemoteNotice`]: one of the `NOTICE_` values; for
    /// [`PoolCommandKind::TaskNotice`], one of the `TASK_` values; for
    /// [`PoolCommandKind::ActionError`], one of the `ERROR_` values.
    pub notice: u32,
    /// Who sent it (`apctl`, `event-listener`, `pool/base`), for the reply's routing and the log.
    pub sender: Name,
    pub kind: Tag<PoolCommandKind>,
    /// A library file reference (Task or Action), for the adding commands.
    pub file: FileRef,
    pub task_id: u64,
    pub action_id: u64,
    /// Overrides the file's priority when `has_priority`.
    pub priority: f64,
    pub has_priority: Flag,
    pub instances: u32,
    /// The world-model object whose event added this (an EL's `event` Target), 0 for none.
    pub event_object: u64,
    /// An explicit reservation location, when `has_location` (e.g. a computed image pose).
    pub location: Pose2,
    pub has_location: Flag,
    /// The added Action joins its Task's current set (added by the Task's own aPlan).
    pub join_set: Flag,
    pub params: List<ParamArg, MAX_PARAMS>,
    pub targets: List<TargetArg, MAX_TARGETS>,
    pub origin: RemoteOrigin,
    /// For [`PoolCommandKind::ActionError`]: the error string.
    pub message: Message,
    /// For [`PoolCommandKind::AddEl`] and [`PoolCommandKind::RemoveEl`]: the EL's id in its Task.
    pub el_id: u64,
}

/// The reply to one [`PoolCommand`], sent only once the new state is on disk.
#[derive(Debug, Clone, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct PoolReply {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub id: CorrelationId,
    pub sender: Name,
    /// The command's kind and the attempt answered, echoed (an onlooker counts the duplicates of
    /// commands that were no resends).
    pub kind: Tag<PoolCommandKind>,
    pub attempt: u32,
    pub status: Tag<ReplyStatus>,
    /// The Tasks the command created (one per instance; for AddAction the Task the Action is in),
    /// or the one it acted on.
    pub task_ids: List<u64, MAX_INSTANCES>,
    /// For AddAction, the Action it created.
    pub action_id: u64,
    pub message: Message,
}

crate::wire_enum! {
    /// Whether a pool selects and runs Actions.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
    #[repr(C)]
    pub enum PoolRunState {
        #[default]
        Running,
        /// Paused by a user or an error (§5.7.2).
        Paused,
        /// Paused because the whole robot is.
        RobotPaused,
    }
}

crate::wire_enum! {
    /// The stage of the running Action (§5.7.2 names three abort stages after the reservation).
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
    #[repr(C)]
    pub enum ActionStage {
        #[default]
        Idle,
        /// The context switch: the Resource moves to the Action's location.
        Reserving,
        ElStart,
        Plan,
        ElFinal,
    }
}

/// A pool's summary, published on every change.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct PoolStatus {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub stamp: Stamp,
    pub seq: u64,
    pub resource: Resource,
    pub state: Tag<PoolRunState>,
    pub tasks: u32,
    pub actions: u32,
    pub running_task: u64,
    pub running_action: u64,
    pub running_name: Name,
    pub stage: Tag<ActionStage>,
    /// Robot time the running Action entered its stage.
    pub stage_since: Stamp,
    /// Selections made since start, and how long the last one took [µs].
    pub selections: u64,
    pub last_selection_us: f32,
    /// t_ave of eq. 5.1: the Resource's average context-switch time [s].
    pub t_ave_s: f64,
}

/// Header of a pool's full listing; the payload is the encoded listing (see the pool's codec).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct PoolListingHeader {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub stamp: Stamp,
    pub seq: u64,
    pub resource: Resource,
    pub len: u64,
}

// What each payload must hold to be believed on receipt (`crate::wire::Checked`).
impl crate::wire::Checked for ParamArg {}
impl crate::wire::Checked for TargetArg {}
crate::checked!(RemoteOrigin; nested pool);
crate::checked!(PoolCommand; tag kind; flag has_priority; flag has_location; flag join_set; list params; list targets; nested origin);
crate::checked!(PoolReply; tag kind; tag status; list task_ids);
crate::checked!(PoolStatus; tag state; tag stage; nested resource);
crate::checked!(PoolListingHeader; nested resource);
