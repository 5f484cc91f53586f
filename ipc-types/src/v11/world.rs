//! perception agents / executors / apctl ↔ world-model (thesis §5.4–5.5, appendix A): objects with
//! the attributes of Table A.2, observations fused by their uncertainty, edits, change notices, and
//! the whole model published as a `[WmObject]` slice so readers need no copies.

use iceoryx2::prelude::ZeroCopySend;

use crate::wire::Tag;

use crate::common::{CorrelationId, Message, Name, ReplyStatus, Stamp};

/// Reserved ids (Table A.2).
pub const WORLD: u64 = 0;
pub const ROBOT: u64 = 1;

crate::wire_enum! {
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
    /// §5.4: "the pose is represented as a union of Gaussian distribution and uniform
    /// distribution". The weight of the uniform part (0: the Gaussian above is all; 1: only
    /// "somewhere in `place_region`"), and its region: x and y from, x and y to [m], in the
    /// parent's frame. The Gaussian holds the rest, 1 − `place_uniform`.
    pub place_uniform: f64,
    pub place_region: [f64; 4],
    pub shape: Tag<Shape>,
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

impl WmObject {
    /// The area of the uniform part's region [m²] (0 when it has none).
    pub fn region_area(&self) -> f64 {
        let r = self.place_region;
        ((r[2] - r[0]).max(0.0)) * ((r[3] - r[1]).max(0.0))
    }

    /// The weight of the uniform part, 0 when it has no region (a belief needs somewhere to be
    /// uniform over), and always within 0..1 (the payload is input: any bytes may be there).
    pub fn uniform_weight(&self) -> f64 {
        if self.region_area() > 0.0 && self.place_uniform.is_finite() {
            self.place_uniform.clamp(0.0, 1.0)
        } else {
            0.0
        }
    }

    /// The place's x, y as one number each, and the variance around them: the mean and the
    /// variances of the whole belief, Gaussian and uniform part together (§5.4). For a belief
    /// with no uniform part, the Gaussian's mean and its variances.
    pub fn place_xy(&self) -> ([f64; 2], [f64; 2]) {
        let u = self.uniform_weight();
        if u == 0.0 {
            return (
                [self.place[0], self.place[1]],
                [self.place_var[0], self.place_var[1]],
            );
        }
        let g = 1.0 - u;
        let r = self.place_region;
        let centre = [(r[0] + r[2]) / 2.0, (r[1] + r[3]) / 2.0];
        // A uniform over [a, b] has variance (b − a)² / 12.
        let spread = [(r[2] - r[0]).powi(2) / 12.0, (r[3] - r[1]).powi(2) / 12.0];
        let mut mean = [0.0; 2];
        let mut var = [0.0; 2];
        for i in 0..2 {
            mean[i] = g * self.place[i] + u * centre[i];
            let second = g * (self.place_var[i] + self.place[i].powi(2))
                + u * (spread[i] + centre[i].powi(2));
            var[i] = (second - mean[i].powi(2)).max(0.0);
        }
        (mean, var)
    }
}

/// An observation from a perception agent: fused with the object it is associated with.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct WmObservation {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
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

crate::wire_enum! {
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
        /// Publish every picture kept of `object.id` on `world/picture` (with this command's id),
        /// then reply; the reply's `object` is their number.
        SendPictures,
    }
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
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub id: CorrelationId,
    pub kind: Tag<WmCommandKind>,
    pub fields: u64,
    pub object: WmObject,
}

#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct WmReply {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub id: CorrelationId,
    pub status: Tag<ReplyStatus>,
    pub object: u64,
    pub message: Message,
}

crate::wire_enum! {
    /// What happened to an object.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
    #[repr(C)]
    pub enum WmChangeKind {
        #[default]
        Added,
        Updated,
        Removed,
    }
}

/// A change notice; the new state is in the next snapshot.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct WmChange {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub stamp: Stamp,
    pub seq: u64,
    pub object: u64,
    pub kind: Tag<WmChangeKind>,
}

/// Header of a snapshot; the payload is every object as a `[WmObject]` slice.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct WmSnapshotHeader {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub stamp: Stamp,
    /// The last change included.
    pub seq: u64,
    pub count: u64,
}

/// Header of a texture or of a picture kept for stitching; the payload is its pixels (see
/// [`crate::ptu::ImageHeader`] for formats).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct TextureHeader {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub id: CorrelationId,
    /// A texture or picture sent to be stored: the sender's request id, answered by a [`WmReply`]
    /// with this id once it is on disk (0: no answer wanted). A repeat is stored again (a later
    /// picture of an index replaces the earlier one), so a sender that has no answer resends.
    pub request: CorrelationId,
    pub object: u64,
    /// [`FACE_FRONT`] (`pic_front`), [`FACE_BACK`] (`pic_back`) or [`FACE_PICTURE`].
    pub face: u32,
    /// For [`FACE_PICTURE`]: the picture's place in the object's grid (a later one with the same
    /// index replaces it).
    pub index: u32,
    pub width: u32,
    pub height: u32,
    pub format: Tag<crate::ptu::PixelFormat>,
    /// For [`FACE_PICTURE`]: the picture's header as the camera gave it — where it was taken from.
    pub view: crate::ptu::ImageHeader,
}

/// The object's front texture.
pub const FACE_FRONT: u32 = 0;
/// The object's back texture.
pub const FACE_BACK: u32 = 1;
/// A picture of the object kept for stitching its texture (§7.2.2), with the view it was taken
/// from; [`WmCommandKind::SendPictures`] sends them back.
pub const FACE_PICTURE: u32 = 2;

/// The kind of a wall segment to texture (§7.2.2).
pub const WALL_SEGMENT: &str = "wall_segment";

/// A wall segment's geometry, as a `wall_segment` object holds it: its base line on the floor
/// runs from `from` to `to`, left to right as seen from the room (the side the robot stands on
/// is on the right of `from` → `to`); its lower edge is `bottom` above the floor.
///
/// In the object: `place` = the base line's midpoint (x, y), `bottom` (z) and the line's
/// direction as yaw (G); `size` = its length; `shape` = plane; `shape_ratio` = height / length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallGeometry {
    pub from: [f64; 2],
    pub to: [f64; 2],
    pub bottom: f64,
    pub height: f64,
}

impl WallGeometry {
    pub fn length(&self) -> f64 {
        (self.to[0] - self.from[0]).hypot(self.to[1] - self.from[1])
    }

    /// The object that holds it (id 0: the world model numbers it), placed in the world frame.
    pub fn to_object(&self, name: &str) -> WmObject {
        let w = self.length();
        WmObject {
            name: Name::new(name),
            kind: Name::new(WALL_SEGMENT),
            parent: WORLD,
            place: [
                (self.from[0] + self.to[0]) / 2.0,
                (self.from[1] + self.to[1]) / 2.0,
                self.bottom,
                0.0,
                0.0,
                (self.to[1] - self.from[1]).atan2(self.to[0] - self.from[0]),
            ],
            place_var: [1e-4; 6],
            shape: Shape::Plane.into(),
            shape_ratio: if w > 0.0 { self.height / w } else { 0.0 },
            size: Gaussian { mean: w, var: 1e-4 },
            existence: 1.0,
            ..Default::default()
        }
    }

    /// The geometry of a `wall_segment` object placed in the world frame; `None` for another
    /// kind or one without a length.
    pub fn of(o: &WmObject) -> Option<Self> {
        if o.kind.as_str() != WALL_SEGMENT || o.size.mean <= 0.0 {
            return None;
        }
        let (w, yaw) = (o.size.mean, o.place[5]);
        let (hx, hy) = (yaw.cos() * w / 2.0, yaw.sin() * w / 2.0);
        Some(Self {
            from: [o.place[0] - hx, o.place[1] - hy],
            to: [o.place[0] + hx, o.place[1] + hy],
            bottom: o.place[2],
            height: o.shape_ratio * w,
        })
    }
}

// What each payload must hold to be believed on receipt (`crate::wire::Checked`).
impl crate::wire::Checked for Gaussian {}
crate::checked!(WmObject; tag shape);
impl crate::wire::Checked for WmObservation {}
crate::checked!(WmCommand; tag kind; nested object);
crate::checked!(WmReply; tag status);
crate::checked!(WmChange; tag kind);
impl crate::wire::Checked for WmSnapshotHeader {}
crate::checked!(TextureHeader; tag format; nested view);

#[cfg(test)]
mod wall_tests {
    use super::*;

    #[test]
    fn a_wall_segment_survives_the_trip_through_its_object() {
        let g = WallGeometry {
            from: [11.5, 0.0],
            to: [8.5, 0.0],
            bottom: 0.6,
            height: 1.2,
        };
        let o = g.to_object("B-south");
        let back = WallGeometry::of(&o).expect("a wall segment");
        for (a, b) in [
            (back.from[0], 11.5),
            (back.from[1], 0.0),
            (back.to[0], 8.5),
            (back.to[1], 0.0),
            (back.bottom, 0.6),
            (back.height, 1.2),
        ] {
            assert!((a - b).abs() < 1e-9, "{back:?}");
        }
        let mut chair = o;
        chair.kind = Name::new("chair");
        assert_eq!(WallGeometry::of(&chair), None);
    }

    /// §5.4's belief read from a payload: the mean and variance of the Gaussian and uniform
    /// parts together; a weight outside 0..1, not a number, or a region of no area (any bytes may
    /// be in shared memory) reads as the Gaussian alone or clamped.
    #[test]
    fn s5_4_a_places_mean_and_spread_count_its_uniform_part() {
        let mut o = WmObject {
            place: [1.0, 1.0, 0.0, 0.0, 0.0, 0.0],
            place_var: [0.04; 6],
            ..Default::default()
        };
        assert_eq!(o.place_xy(), ([1.0, 1.0], [0.04, 0.04]));
        o.place_region = [2.0, 0.0, 6.0, 2.0];
        o.place_uniform = 0.5;
        let (mean, var) = o.place_xy();
        assert_eq!(mean, [(1.0 + 4.0) / 2.0, (1.0 + 1.0) / 2.0]);
        // x: half at 1 (±0.2), half uniform over 2..6: E[x²] − E[x]².
        let second = 0.5 * (0.04 + 1.0) + 0.5 * (16.0 / 12.0 + 16.0);
        assert!((var[0] - (second - 2.5f64.powi(2))).abs() < 1e-9, "{var:?}");
        for hostile in [f64::NAN, 7.0, -3.0] {
            o.place_uniform = hostile;
            assert!((0.0..=1.0).contains(&o.uniform_weight()), "{hostile}");
        }
        o.place_uniform = 1.0;
        o.place_region = [6.0, 0.0, 2.0, 2.0];
        assert_eq!(o.uniform_weight(), 0.0, "a region of no area holds nothing");
    }
}
