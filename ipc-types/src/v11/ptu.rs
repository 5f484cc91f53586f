//! Executor / pool ↔ ptu-control: the PTU Resource's state, commands and pictures (§5.1, §6.2.3).
//! Cost estimates use the base module's cost payloads with (pan, tilt, zoom) as the target.

use iceoryx2::prelude::ZeroCopySend;

use crate::wire::Tag;

use crate::common::{CorrelationId, Message, Point3, Pose2, Stamp};

crate::wire_enum! {
    /// What a [`PtuCommand`] asks.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
    #[repr(C)]
    pub enum PtuCommandKind {
        #[default]
        Stop,
        /// Slew to `pan`, `tilt`, `zoom`.
        PointAngles,
        /// Point at `point` in the world.
        PointAt,
        /// Point at world-model object `object`.
        PointObject,
        /// Keep pointing at world-model object `object` as it moves.
        Track,
        /// Take a picture where the PTU points now.
        TakePicture,
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct PtuCommand {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub id: CorrelationId,
    pub kind: Tag<PtuCommandKind>,
    pub pan: f64,
    pub tilt: f64,
    pub zoom: f64,
    pub point: Point3,
    pub object: u64,
    /// For `PointAngles`: how near (pan, tilt, zoom) the joints must be, as standard deviations
    /// (the Target's `sigma`, Table 6.3); joints already that near do not move. 0: exactly
    /// there; negative: that axis is free.
    pub tolerance: Point3,
}

crate::wire_enum! {
    /// Outcome of the current or last PTU command.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
    #[repr(C)]
    pub enum PtuStatus {
        #[default]
        Idle,
        Slewing,
        OnTarget,
        Tracking,
        Failed,
    }
}

/// The PTU's published state.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct PtuState {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub stamp: Stamp,
    pub pan: f64,
    pub tilt: f64,
    pub zoom: f64,
    pub command_id: CorrelationId,
    pub status: Tag<PtuStatus>,
    pub tracking_object: u64,
    pub message: Message,
}

crate::wire_enum! {
    /// Pixel formats of a picture.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
    #[repr(C)]
    pub enum PixelFormat {
        #[default]
        Rgb8,
        Gray8,
    }
}

/// Header of a picture; the sample's payload is the `[u8]` pixels, row by row.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct ImageHeader {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub stamp: Stamp,
    /// Unique per camera within a run; the `TakePicture` command's id when it asked for it.
    pub id: u64,
    pub command_id: CorrelationId,
    /// Where the robot was when the picture was taken.
    pub robot_pose: Pose2,
    pub pan: f64,
    pub tilt: f64,
    pub zoom: f64,
    /// Horizontal field of view at this zoom [rad].
    pub hfov: f64,
    /// Height of the camera's centre above the floor [m] (with pan, tilt and the robot's pose:
    /// where the picture was taken from, so it can be projected back onto the world).
    pub camera_height: f64,
    pub width: u32,
    pub height: u32,
    pub format: Tag<PixelFormat>,
}

impl ImageHeader {
    /// Bytes of pixel data the header describes; `usize::MAX` (more than any picture holds) when
    /// a hostile header's width × height × bytes per pixel does not fit in a `usize`.
    pub fn payload_len(&self) -> usize {
        let bpp = match self.format.known() {
            PixelFormat::Rgb8 => 3,
            PixelFormat::Gray8 => 1,
        };
        (self.width as usize)
            .saturating_mul(self.height as usize)
            .saturating_mul(bpp)
    }
}

// What each payload must hold to be believed on receipt (`crate::wire::Checked`).
crate::checked!(PtuCommand; tag kind);
crate::checked!(PtuState; tag status);
crate::checked!(ImageHeader; tag format);
