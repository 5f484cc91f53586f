//! action-pool ↔ executor (thesis §6.2.2): run an aPlan, pause / continue / abort it, and the
//! progress and result the executor reports. The aPlan travels as the Action's XML (a `[u8]` slice)
//! behind [`RunHeader`], with the Task's parameters already merged in.

use iceoryx2::prelude::ZeroCopySend;

use crate::wire::{List, Tag};

use crate::common::{CorrelationId, FileRef, Message, Name, Pose2, Stamp};
use crate::pool::ParamArg;

/// A phrase the robot said (the `greet` uTask, §7.2.4): published whether or not a speech
/// synthesiser spoke it, so a person or a test can see that a greeting happened.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct Utterance {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    /// Robot time it was said.
    pub stamp: Stamp,
    /// The world-model object it was said to (0: nobody in particular).
    pub person: u64,
    pub phrase: Message,
}

/// Header of a run request; the payload is the Action's XML.
#[derive(Debug, Clone, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct RunHeader {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub run_id: CorrelationId,
    pub task_id: u64,
    pub action_id: u64,
    /// The world-model object the Action reserved at (0: none).
    pub object: u64,
    /// The location it reserved at.
    pub location: Pose2,
    /// Values that override the plan's parameters (from the Task and the command that added it).
    pub params: List<ParamArg, 16>,
    pub action_file: FileRef,
}

crate::wire_enum! {
    /// What a [`Control`] asks.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
    #[repr(C)]
    pub enum ControlKind {
        #[default]
        Pause,
        Continue,
        /// Run the plan's cancel routine and end (§5.1.1).
        Abort,
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct Control {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub run_id: CorrelationId,
    pub kind: Tag<ControlKind>,
}

crate::wire_enum! {
    /// What happened to one uTask.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
    #[repr(C)]
    pub enum UTaskEvent {
        #[default]
        Started,
        Paused,
        Continued,
        Succeeded,
        Failed,
        Aborted,
    }
}

/// Progress of a run, one per uTask event.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct Progress {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub stamp: Stamp,
    pub run_id: CorrelationId,
    pub utask_id: u32,
    pub utask: Name,
    pub event: Tag<UTaskEvent>,
}

crate::wire_enum! {
    /// How serious an error is (§5.7.4).
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
    #[repr(C)]
    pub enum Severity {
        /// Could be repaired (e.g. a missing parameter): the pool pauses the Action.
        #[default]
        Recoverable,
        /// No recovery: the pool aborts the Action.
        Unrecoverable,
    }
}

crate::wire_enum! {
    /// How a run ended.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
    #[repr(C)]
    pub enum Outcome {
        #[default]
        Succeeded,
        Failed,
        /// Ended by an abort, after the cancel routine ran.
        Aborted,
    }
}

/// The end of a run.
#[derive(Debug, Clone, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct RunResult {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub stamp: Stamp,
    pub run_id: CorrelationId,
    pub outcome: Tag<Outcome>,
    pub severity: Tag<Severity>,
    /// The error's string: its type, probable cause and source (§5.7.4).
    pub message: Message,
    pub failed_utask: u32,
    /// The plan's return values.
    pub returns: List<ParamArg, 8>,
    /// How long the aPlan ran [s], for the execution-time statistics.
    pub elapsed_s: f64,
}

/// [`ExecStatus::state`]: no aPlan runs.
pub const EXEC_IDLE: u32 = 0;
/// An aPlan runs (`run_id`).
pub const EXEC_RUNNING: u32 = 1;
/// The aPlan `run_id` is paused.
pub const EXEC_PAUSED: u32 = 2;

/// What the executor runs, published on every change (a state topic): how its pool learns that a
/// run it asked for was taken, and, from `life`, that the executor it was given to has gone.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct ExecStatus {
    /// The executor's life (ARCHITECTURE.md, "Conversations").
    pub life: u64,
    pub stamp: Stamp,
    /// The run in progress (0: none).
    pub run_id: CorrelationId,
    /// The life of the pool that asked for it.
    pub pool_life: u64,
    /// `EXEC_IDLE`, `EXEC_RUNNING` or `EXEC_PAUSED` (checked on receipt).
    pub state: u32,
}

// What each payload must hold to be believed on receipt (`crate::wire::Checked`).
impl crate::wire::Checked for Utterance {}
crate::checked!(RunHeader; list params);
crate::checked!(Control; tag kind);
crate::checked!(Progress; tag event);
crate::checked!(RunResult; tag outcome; tag severity; list returns);
impl crate::wire::Checked for ExecStatus {}
