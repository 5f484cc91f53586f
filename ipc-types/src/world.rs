//! perception agents / executors / apctl ↔ world-model (thesis §5.4–5.5, appendix A): objects with
//! the attributes of Table A.2, observations fused by their uncertainty, edits, change notices, and
//! the whole model published as a `[WmObject]` slice so readers need no copies.

use iceoryx2::prelude::ZeroCopySend;

use crate::common::{CorrelationId, Message, Name, ReplyStatus, Stamp};

/// Reserved ids (Table A.2).
pub const WORLD: u64 = 0;
pub const ROBOT: u64 = 1;

/// Basic shape of an object's bounding volume (Table A.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[repr(C)]
pub enum Shape {
    #[default]
    Ball,
    Cube,
    Box,
    Cone,
    Plane,
    Cylinder,
}

/// A mean and its variance: every numeric attribute has both (§6.2.1).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct Gaussian {
    pub mean: f64,
    pub var: f64,
}

/// One world-model object: the columns of Table A.2.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct WmObject {
    pub id: u64,
    pub name: Name,
    /// What it is (`human`, `wall_segment`, `place`, `object`), for queries by kind.
    pub kind: Name,
    /// The frame it is placed in (`node` of Table A.2): its parent's id.
    pub parent: u64,
    /// X, Y, Z [m] and the Euler angles A, B, G [rad] in the parent's frame.
    pub place: [f64; 6],
    /// Variances of the six place values.
    pub place_var: [f64; 6],
    /// Covariances XY, XZ, YZ.
    pub place_cov: [f64; 3],
    pub shape: Shape,
    pub shape_ratio: f64,
    pub size: Gaussian,
    pub weight: Gaussian,
    /// Hue, 0..1.
    pub colour: Gaussian,
    /// Velocity along X and Y [m/s] and about Z [rad/s].
    pub speed: [f64; 3],
    /// Time of the last evidence.
    pub time: Stamp,
    /// Probability that it exists.
    pub existence: f64,
    pub associations: [Name; 5],
    /// Id of its front and back textures in the texture store (0: none).
    pub texture_front: u64,
    pub texture_back: u64,
}

/// An observation from a perception agent: fused with the object it is associated with.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct WmObservation {
    pub stamp: Stamp,
    /// The agent that saw it.
    pub source: Name,
    /// The object it is of; 0 lets the world model associate it by kind and place.
    pub object: u64,
    pub kind: Name,
    pub name: Name,
    pub parent: u64,
    pub place: [f64; 6],
    pub place_var: [f64; 6],
    pub speed: [f64; 3],
    pub size: Gaussian,
    /// The agent's probability that the object exists, from this observation alone.
    pub existence: f64,
}

/// What a [`WmCommand`] asks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[repr(C)]
pub enum WmCommandKind {
    /// Add `object` (id 0: the model assigns one).
    #[default]
    Add,
    /// Overwrite the fields of `object` named by `fields`.
    Set,
    Remove,
}

/// Bits of [`WmCommand::fields`], one per group of Table A.2 columns.
pub mod fields {
    pub const NAME: u64 = 1 << 0;
    pub const KIND: u64 = 1 << 1;
    pub const PARENT: u64 = 1 << 2;
    pub const PLACE: u64 = 1 << 3;
    pub const SHAPE: u64 = 1 << 4;
    pub const SIZE: u64 = 1 << 5;
    pub const WEIGHT: u64 = 1 << 6;
    pub const COLOUR: u64 = 1 << 7;
    pub const SPEED: u64 = 1 << 8;
    pub const EXISTENCE: u64 = 1 << 9;
    pub const ASSOCIATIONS: u64 = 1 << 10;
    pub const TEXTURES: u64 = 1 << 11;
    pub const ALL: u64 = (1 << 12) - 1;
}

/// An edit by a person or a uTask.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct WmCommand {
    pub id: CorrelationId,
    pub kind: WmCommandKind,
    pub fields: u64,
    pub object: WmObject,
}

#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct WmReply {
    pub id: CorrelationId,
    pub status: ReplyStatus,
    pub object: u64,
    pub message: Message,
}

/// What happened to an object.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[repr(C)]
pub enum WmChangeKind {
    #[default]
    Added,
    Updated,
    Removed,
}

/// A change notice; the new state is in the next snapshot.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct WmChange {
    pub stamp: Stamp,
    pub seq: u64,
    pub object: u64,
    pub kind: WmChangeKind,
}

/// Header of a snapshot; the payload is every object as a `[WmObject]` slice.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct WmSnapshotHeader {
    pub stamp: Stamp,
    /// The last change included.
    pub seq: u64,
    pub count: u64,
}

/// Header of a texture; the payload is its pixels (see [`crate::ptu::ImageHeader`] for formats).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct TextureHeader {
    pub id: CorrelationId,
    pub object: u64,
    /// 0: front (`pic_front`), 1: back (`pic_back`).
    pub face: u32,
    pub width: u32,
    pub height: u32,
    pub format: crate::ptu::PixelFormat,
}
