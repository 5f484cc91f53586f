//! Executor / pool ↔ base-control: the base Resource's three functions of §5.1 — query state (the
//! published [`BaseState`]), change state ([`BaseCommand`] `Goto`, the reservation) and cost
//! estimate ([`CostRequestHeader`] + a `[CostTarget]` slice, answered by [`CostReplyHeader`] + a
//! `[CostEstimate]` slice, many targets in one request).

use iceoryx2::prelude::ZeroCopySend;

use crate::wire::{Flag, Tag};

use crate::common::{CorrelationId, Message, Pose2, PoseWithCovariance, Stamp, Twist2};

crate::wire_enum! {
    /// What a [`BaseCommand`] asks.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
    #[repr(C)]
    pub enum BaseCommandKind {
        /// Keep the deadman fed; changes nothing.
        #[default]
        Heartbeat,
        /// Drive to `target` within `tolerance` (the reservation, §5.1.1).
        Goto,
        /// Stop now and drop the goal.
        Stop,
        /// Allow motion (the base starts disarmed, and after every restart).
        Arm,
        /// Stop and refuse motion until armed again.
        Disarm,
    }
}

/// A command to base-control. The deadman stops the base when none arrives within its deadline.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct BaseCommand {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub id: CorrelationId,
    pub kind: Tag<BaseCommandKind>,
    pub target: Pose2,
    /// A world-model object to drive to instead of `target` (0: none); resolved by base-control.
    pub object: u64,
    /// Position [m] and heading [rad] tolerance; a negative heading tolerance means any heading.
    pub tolerance: Pose2,
}

crate::wire_enum! {
    /// State of the base controller.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
    #[repr(C)]
    pub enum BaseMode {
        #[default]
        Disarmed,
        Idle,
        Driving,
        /// Algorithm 1 is steering around an obstacle.
        Avoiding,
        /// One of the three panic reactions of §6.2.4 is running.
        Panic,
        /// The deadman fired: no command or heartbeat within the deadline.
        Stopped,
    }
}

crate::wire_enum! {
    /// Outcome of the current or last goal.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
    #[repr(C)]
    pub enum GoalStatus {
        #[default]
        None,
        Active,
        Reached,
        /// No path, or stopped, disarmed or pre-empted; `message` says which.
        Failed,
    }
}

/// The base's published state: pose, velocity, controller mode, current goal.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct BaseState {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub stamp: Stamp,
    pub pose: PoseWithCovariance,
    pub velocity: Twist2,
    pub mode: Tag<BaseMode>,
    pub armed: Flag,
    pub bumper: Flag,
    /// The "stress level" of §6.2.4, 0 (free space) upwards.
    pub stress: f32,
    pub goal_id: CorrelationId,
    pub goal: Pose2,
    pub goal_status: Tag<GoalStatus>,
    /// Control-loop period jitter, worst in the last second [µs].
    pub jitter_us: f32,
    pub message: Message,
}

/// Header of a cost-estimate request; the sample's payload is a `[CostTarget]` slice.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct CostRequestHeader {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub id: CorrelationId,
    /// From where; usually the Resource's current state.
    pub from: Pose2,
}

/// One target whose reservation cost is asked.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct CostTarget {
    /// The Action the estimate is for, echoed in the reply.
    pub action_id: u64,
    /// For the base a pose; for the PTU (pan, tilt, zoom).
    pub target: Pose2,
    /// A world-model object to reserve at instead of `target` (0: none); resolved by the HAL.
    pub object: u64,
}

/// Header of a cost-estimate reply; the payload is a `[CostEstimate]` slice in request order.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct CostReplyHeader {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub id: CorrelationId,
    pub stamp: Stamp,
}

/// Expected reservation time and its variance (t_r, v_r of eq. 5.1).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct CostEstimate {
    pub action_id: u64,
    pub mean_s: f64,
    pub variance_s2: f64,
    /// False when no path reaches the target; the estimate is then meaningless.
    pub reachable: Flag,
}

impl CostEstimate {
    /// The reply for Action `action_id`: the expected time [s] and its variance [s²], or
    /// unreachable when there is none.
    pub fn of(action_id: u64, estimate: Option<(f64, f64)>) -> Self {
        match estimate {
            Some((mean_s, variance_s2)) => Self {
                action_id,
                mean_s,
                variance_s2,
                reachable: true.into(),
            },
            None => Self {
                action_id,
                reachable: false.into(),
                ..Default::default()
            },
        }
    }
}

// What each payload must hold to be believed on receipt (`crate::wire::Checked`).
crate::checked!(BaseCommand; tag kind);
crate::checked!(BaseState; tag mode; tag goal_status; flag armed; flag bumper);
impl crate::wire::Checked for CostRequestHeader {}
impl crate::wire::Checked for CostTarget {}
impl crate::wire::Checked for CostReplyHeader {}
crate::checked!(CostEstimate; flag reachable);
