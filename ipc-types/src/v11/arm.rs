//! Executor / pool ↔ arm-control, and arm-control ↔ the simulated joints: the arm Resource's
//! state, commands and joints (§5.1; MARY's arm, world-and-bodies' `arm`). Cost estimates use
//! the base module's cost payloads with the target as a world point.

use iceoryx2::prelude::ZeroCopySend;

use crate::common::{CorrelationId, Message, Point3, Stamp};
use crate::wire::{Flag, Tag};

/// Joints of the arm (the PA-10 has seven).
pub const ARM_JOINTS: usize = 7;

crate::wire_enum! {
    /// What an [`ArmCommand`] asks.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
    #[repr(C)]
    pub enum ArmCommandKind {
        /// Hold where it is.
        #[default]
        Stop,
        /// Move the joints to `joints` [rad].
        MoveJoints,
        /// Put the tool's tip at `point` in the world (inverse kinematics; fails out of reach).
        MoveTo,
        /// Point the tool at `point` in the world: at it when in reach, else towards it.
        PointAt,
        /// Point the tool at world-model object `object`.
        PointObject,
        /// Feeds the deadman: a move goes on only while its commander is alive.
        Heartbeat,
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct ArmCommand {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub id: CorrelationId,
    pub kind: Tag<ArmCommandKind>,
    pub joints: [f64; ARM_JOINTS],
    pub point: Point3,
    pub object: u64,
    /// How near the tool's tip must come [m]; a tip already that near does not move (0: the
    /// HAL's own 1 cm).
    pub tolerance: f64,
}

crate::wire_enum! {
    /// Where the arm's current or last command is.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
    #[repr(C)]
    pub enum ArmStatus {
        #[default]
        Idle,
        Moving,
        Reached,
        Failed,
    }
}

/// The arm's published state.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct ArmState {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub stamp: Stamp,
    pub joints: [f64; ARM_JOINTS],
    /// The tool's tip in the world (the base's believed pose and the joints) [m].
    pub tool: Point3,
    /// The tool's tip in the robot's frame [m].
    pub tool_in_robot: Point3,
    pub command_id: CorrelationId,
    pub status: Tag<ArmStatus>,
    pub message: Message,
}

/// Joint targets for the (simulated) arm.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct ArmJointCommand {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub stamp: Stamp,
    pub seq: u64,
    pub joints: [f64; ARM_JOINTS],
}

/// Joint state of the (simulated) arm.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct ArmJointState {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub stamp: Stamp,
    pub joints: [f64; ARM_JOINTS],
    pub moving: Flag,
}

// What each payload must hold to be believed on receipt (`crate::wire::Checked`).
crate::checked!(ArmCommand; tag kind);
crate::checked!(ArmState; tag status);
impl crate::wire::Checked for ArmJointCommand {}
crate::checked!(ArmJointState; flag moving);
