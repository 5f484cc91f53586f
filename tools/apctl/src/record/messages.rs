//! What `apctl record` writes on each channel: JSON messages, each type with the JSON Schema the
//! recording carries for it (derived from the types here, so schema and message cannot differ).
//!
//! Where a well-known Foxglove schema fits, the type is named after it (`foxglove.FrameTransform`,
//! `foxglove.PoseInFrame`, `foxglove.LaserScan`, `foxglove.CompressedImage`,
//! `foxglove.SceneUpdate`) and holds the fields that schema requires, so Foxglove's 3D, Image and
//! Plot panels show them without configuration; the test suite validates every such message
//! against the schema Foxglove publishes (e2e/independent-reader). The rest are ours, named
//! `actionpool.*`: what a pool and the event-listener say, as `apctl` shows it.

use base64::Engine as _;
use ipc_types::Resource;
use ipc_types::arm::ArmState;
use ipc_types::base::BaseState;
use ipc_types::common::{Pose2, Stamp};
use ipc_types::el::ElEvent;
use ipc_types::executor::Utterance;
use ipc_types::pool::PoolStatus;
use ipc_types::ptu::{ImageHeader, PixelFormat, PtuState};
use ipc_types::sim::LaserScan as Scan;
use ipc_types::world::{WallGeometry, WmObject};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// The world frame every pose is in, and the robot's and the camera's frames.
pub const WORLD: &str = "world";
pub const BASE: &str = "base_link";
pub const CAMERA: &str = "ptu";
/// The frame of the arm's tool tip (MARY's arm).
pub const ARM_TOOL: &str = "arm_tool";

/// A time as Foxglove's schemas hold it: robot time, whole seconds and nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "time")]
pub struct Time {
    pub sec: u32,
    pub nsec: u32,
}

impl Time {
    pub fn of(s: Stamp) -> Self {
        Self {
            sec: u32::try_from(s.nanos / 1_000_000_000).unwrap_or(u32::MAX),
            nsec: (s.nanos % 1_000_000_000) as u32,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "foxglove.Vector3")]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "foxglove.Quaternion")]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Quaternion {
    /// A rotation by `yaw` about z, then by `pitch` about the new y (the PTU: pan, then tilt; a
    /// positive tilt looks up, which is a negative turn about y).
    pub fn yaw_pitch(yaw: f64, pitch: f64) -> Self {
        let (cy, sy) = ((yaw / 2.0).cos(), (yaw / 2.0).sin());
        let (cp, sp) = ((pitch / 2.0).cos(), (pitch / 2.0).sin());
        Self {
            x: -sy * sp,
            y: cy * sp,
            z: sy * cp,
            w: cy * cp,
        }
    }
}

impl Default for Quaternion {
    fn default() -> Self {
        Self::yaw_pitch(0.0, 0.0)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "foxglove.Pose")]
pub struct Pose {
    pub position: Vector3,
    pub orientation: Quaternion,
}

impl Pose {
    /// A planar pose at height `z`.
    pub fn planar(p: Pose2, z: f64) -> Self {
        Self {
            position: Vector3 { x: p.x, y: p.y, z },
            orientation: Quaternion::yaw_pitch(p.theta, 0.0),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "foxglove.FrameTransform")]
pub struct FrameTransform {
    pub timestamp: Time,
    pub parent_frame_id: String,
    pub child_frame_id: String,
    pub translation: Vector3,
    pub rotation: Quaternion,
}

impl FrameTransform {
    /// Where the base believes it is: world → base_link.
    pub fn base(s: &BaseState) -> Self {
        let p = Pose::planar(s.pose.pose, 0.0);
        Self {
            timestamp: Time::of(s.stamp),
            parent_frame_id: WORLD.into(),
            child_frame_id: BASE.into(),
            translation: p.position,
            rotation: p.orientation,
        }
    }

    /// The arm's tool tip: base_link → arm_tool, where the joints put it.
    pub fn arm(s: &ArmState) -> Self {
        let t = s.tool_in_robot;
        Self {
            timestamp: Time::of(s.stamp),
            parent_frame_id: BASE.into(),
            child_frame_id: ARM_TOOL.into(),
            translation: Vector3 {
                x: t.x,
                y: t.y,
                z: t.z,
            },
            rotation: Quaternion::yaw_pitch(0.0, 0.0),
        }
    }

    /// The camera on its pan-tilt unit: base_link → ptu, at the camera's height.
    pub fn ptu(s: &PtuState, camera_height: f64) -> Self {
        Self {
            timestamp: Time::of(s.stamp),
            parent_frame_id: BASE.into(),
            child_frame_id: CAMERA.into(),
            translation: Vector3 {
                x: 0.0,
                y: 0.0,
                z: camera_height,
            },
            rotation: Quaternion::yaw_pitch(s.pan, -s.tilt),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "foxglove.PoseInFrame")]
pub struct PoseInFrame {
    pub timestamp: Time,
    pub frame_id: String,
    pub pose: Pose,
}

impl PoseInFrame {
    pub fn world(stamp: Stamp, p: Pose2) -> Self {
        Self {
            timestamp: Time::of(stamp),
            frame_id: WORLD.into(),
            pose: Pose::planar(p, 0.0),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "foxglove.LaserScan")]
pub struct LaserScan {
    pub timestamp: Time,
    /// The world: `pose` is where the sensor was (the odometry's estimate), so the scan lands
    /// where the robot saw it whatever the transforms say.
    pub frame_id: String,
    pub pose: Pose,
    pub start_angle: f64,
    pub end_angle: f64,
    pub ranges: Vec<f32>,
    pub intensities: Vec<f32>,
}

impl LaserScan {
    pub fn of(s: &Scan) -> Self {
        let n = s.ranges.len();
        let start = f64::from(s.angle_min);
        Self {
            timestamp: Time::of(s.stamp),
            frame_id: WORLD.into(),
            pose: Pose::planar(s.sensor_pose.pose, 0.0),
            start_angle: start,
            end_angle: start + f64::from(s.angle_increment) * (n.max(1) - 1) as f64,
            ranges: s.ranges.to_vec(),
            intensities: Vec::new(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "foxglove.CompressedImage")]
pub struct CompressedImage {
    pub timestamp: Time,
    pub frame_id: String,
    /// The PNG file, base64 (what Foxglove reads for a `contentEncoding: base64` field).
    #[schemars(extend("contentEncoding" = "base64"))]
    pub data: String,
    pub format: String,
}

impl CompressedImage {
    /// A picture as PNG; `None` when its pixels do not fill its size.
    pub fn png(h: &ImageHeader, pixels: &[u8]) -> Option<Self> {
        let (colour, channels) = match h.format.get().ok()? {
            PixelFormat::Rgb8 => (png::ColorType::Rgb, 3),
            PixelFormat::Gray8 => (png::ColorType::Grayscale, 1),
        };
        let need = (h.width as usize) * (h.height as usize) * channels;
        if h.width == 0 || h.height == 0 || pixels.len() < need {
            return None;
        }
        let mut file = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut file, h.width, h.height);
            enc.set_color(colour);
            enc.set_depth(png::BitDepth::Eight);
            enc.set_compression(png::Compression::Fast);
            let mut w = enc.write_header().ok()?;
            w.write_image_data(&pixels[..need]).ok()?;
        }
        Some(Self {
            timestamp: Time::of(h.stamp),
            frame_id: CAMERA.into(),
            data: base64::engine::general_purpose::STANDARD.encode(&file),
            format: "png".into(),
        })
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "foxglove.Duration")]
pub struct Duration {
    pub sec: i32,
    pub nsec: u32,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "foxglove.Color")]
pub struct Color {
    pub r: f64,
    pub g: f64,
    pub b: f64,
    pub a: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "foxglove.KeyValuePair")]
pub struct KeyValuePair {
    pub key: String,
    pub value: String,
}

/// A box (wall segments, objects) or a cylinder (people) at a pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "foxglove.CubePrimitive")]
pub struct Shape {
    pub pose: Pose,
    pub size: Vector3,
    pub color: Color,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "foxglove.CylinderPrimitive")]
pub struct Cylinder {
    pub pose: Pose,
    pub size: Vector3,
    pub bottom_scale: f64,
    pub top_scale: f64,
    pub color: Color,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "foxglove.TextPrimitive")]
pub struct Text {
    pub pose: Pose,
    pub billboard: bool,
    pub font_size: f64,
    pub scale_invariant: bool,
    pub color: Color,
    pub text: String,
}

/// Primitives a world-model object never needs (arrows, lines, triangles, models): always empty.
pub type Unused = Vec<serde_json::Value>;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "foxglove.SceneEntity")]
pub struct SceneEntity {
    pub timestamp: Time,
    pub frame_id: String,
    /// `wm/<object id>`.
    pub id: String,
    /// Zero: until replaced or deleted.
    pub lifetime: Duration,
    pub frame_locked: bool,
    /// The object's name, kind and id.
    pub metadata: Vec<KeyValuePair>,
    pub arrows: Unused,
    pub cubes: Vec<Shape>,
    pub spheres: Vec<Shape>,
    pub cylinders: Vec<Cylinder>,
    pub lines: Unused,
    pub triangles: Unused,
    pub texts: Vec<Text>,
    pub models: Unused,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "foxglove.SceneEntityDeletion")]
pub struct SceneEntityDeletion {
    pub timestamp: Time,
    /// 0: the entity of this id.
    #[serde(rename = "type")]
    pub kind: u8,
    pub id: String,
}

/// The world model's objects as a 3D scene: wall segments as thin boxes, people as cylinders,
/// other objects by their shape, each labelled; objects gone since the last update deleted.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "foxglove.SceneUpdate")]
pub struct SceneUpdate {
    pub deletions: Vec<SceneEntityDeletion>,
    pub entities: Vec<SceneEntity>,
}

fn colour(kind: &str) -> Color {
    let (r, g, b) = match kind {
        ipc_types::world::WALL_SEGMENT => (0.55, 0.55, 0.6),
        "human" => (0.9, 0.45, 0.2),
        "place" => (0.3, 0.7, 0.3),
        _ => (0.2, 0.45, 0.9),
    };
    Color { r, g, b, a: 0.8 }
}

/// What Foxglove shows of an object beside its shape: its name, kind and id.
fn metadata(o: &WmObject) -> Vec<KeyValuePair> {
    [
        ("name", o.name.as_str().to_string()),
        ("kind", o.kind.as_str().to_string()),
        ("id", o.id.to_string()),
    ]
    .into_iter()
    .map(|(key, value)| KeyValuePair {
        key: key.into(),
        value,
    })
    .collect()
}

/// The scene entity of a world-model object placed in the world frame; `None` for one placed in
/// another object's frame.
pub fn entity(o: &WmObject, stamp: Stamp) -> Option<SceneEntity> {
    if o.parent != ipc_types::world::WORLD {
        return None;
    }
    let kind = o.kind.as_str();
    let size = o.size.mean.max(0.05);
    let yaw = o.place[5];
    let at = |z: f64| Pose {
        position: Vector3 {
            x: o.place[0],
            y: o.place[1],
            z,
        },
        orientation: Quaternion::yaw_pitch(yaw, 0.0),
    };
    let mut e = SceneEntity {
        timestamp: Time::of(stamp),
        frame_id: WORLD.into(),
        id: format!("wm/{}", o.id),
        lifetime: Duration { sec: 0, nsec: 0 },
        frame_locked: false,
        metadata: metadata(o),
        arrows: Vec::new(),
        cubes: Vec::new(),
        spheres: Vec::new(),
        cylinders: Vec::new(),
        lines: Vec::new(),
        triangles: Vec::new(),
        texts: Vec::new(),
        models: Vec::new(),
    };
    let top;
    if let Some(w) = WallGeometry::of(o) {
        e.cubes.push(Shape {
            pose: at(w.bottom + w.height / 2.0),
            size: Vector3 {
                x: w.length(),
                y: 0.03,
                z: w.height,
            },
            color: colour(kind),
        });
        top = w.bottom + w.height;
    } else if kind == "human" {
        let height = 1.7;
        e.cylinders.push(Cylinder {
            pose: at(height / 2.0),
            size: Vector3 {
                x: size,
                y: size,
                z: height,
            },
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: colour(kind),
        });
        top = height;
    } else {
        let z = o.place[2] + size / 2.0;
        let shape = Shape {
            pose: at(z),
            size: Vector3 {
                x: size,
                y: size,
                z: size,
            },
            color: colour(kind),
        };
        if o.shape.get() == Ok(ipc_types::world::Shape::Ball) {
            e.spheres.push(shape);
        } else {
            e.cubes.push(shape);
        }
        top = o.place[2] + size;
    }
    e.texts.push(Text {
        pose: at(top + 0.15),
        billboard: true,
        font_size: 14.0,
        scale_invariant: true,
        color: Color {
            r: 1.0,
            g: 1.0,
            b: 1.0,
            a: 1.0,
        },
        text: o.name.as_str().into(),
    });
    Some(e)
}

/// A pool's status (`PoolStatus`), as `apctl pool status` shows it.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "actionpool.PoolStatus")]
pub struct PoolStatusMsg {
    pub pool: String,
    /// The pool's life (it changes when the process restarts).
    pub life: u64,
    pub seq: u64,
    /// `Running`, `Paused` or `RobotPaused`.
    pub state: String,
    pub tasks: u32,
    pub actions: u32,
    /// The running Action (0: none), its Task, name and stage (§5.7.2), and since when [s].
    pub running_task: u64,
    pub running_action: u64,
    pub running_name: String,
    pub stage: String,
    pub stage_since_s: f64,
    pub selections: u64,
    pub last_selection_us: f32,
    pub t_ave_s: f64,
}

impl PoolStatusMsg {
    pub fn of(r: Resource, s: &PoolStatus) -> Self {
        Self {
            pool: r.as_str().into(),
            life: s.life,
            seq: s.seq,
            state: format!("{:?}", s.state),
            tasks: s.tasks,
            actions: s.actions,
            running_task: s.running_task,
            running_action: s.running_action,
            running_name: s.running_name.as_str().into(),
            stage: format!("{:?}", s.stage),
            stage_since_s: s.stage_since.as_secs_f64(),
            selections: s.selections,
            last_selection_us: s.last_selection_us,
            t_ave_s: s.t_ave_s,
        }
    }
}

/// One selection of a pool (§5.2): when, why, the winner and eq. 5.1's terms of each candidate.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "actionpool.Selection")]
pub struct SelectionMsg {
    pub pool: String,
    #[serde(flatten)]
    pub explanation: ipc_types::listing::ExplanationRow,
}

/// What changed in a pool between two of its listings: a Task added, ended or removed; an Action
/// added, started, ended or removed; the pool restarted.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "actionpool.PoolEvent")]
pub struct PoolEventMsg {
    pub pool: String,
    /// `task added`, `task completed`, `task removed`, `action added`, `action started`,
    /// `action ended`, `pool restarted`.
    pub event: String,
    pub task: u64,
    /// 0 for a Task's events.
    pub action: u64,
    pub name: String,
    /// More: the Task's priority, the Action's file, an ended Task's failed Actions.
    pub detail: String,
}

/// An EL instance's event (§5.3): started, stopped, fired (for which object), error.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "actionpool.ElEvent")]
pub struct ElEventMsg {
    pub pool: String,
    pub task: u64,
    pub action: u64,
    pub el_id: u64,
    pub kind: String,
    /// `Started`, `Stopped`, `Fired` or `Error`.
    pub event: String,
    /// The object whose event fired it (0: none).
    pub object: u64,
    pub message: String,
}

impl ElEventMsg {
    pub fn of(e: &ElEvent) -> Self {
        Self {
            pool: e.pool.as_str().into(),
            task: e.task_id,
            action: e.action_id,
            el_id: e.el_id,
            kind: e.kind_name.as_str().into(),
            event: format!("{:?}", e.event),
            object: e.object,
            message: e.message.as_str().into(),
        }
    }
}

/// What the robot said, to whom.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "actionpool.Utterance")]
pub struct UtteranceMsg {
    /// The world-model object it was said to (0: nobody in particular).
    pub person: u64,
    pub phrase: String,
}

impl UtteranceMsg {
    pub fn of(u: &Utterance) -> Self {
        Self {
            person: u.person,
            phrase: u.phrase.as_str().into(),
        }
    }
}

/// The JSON Schema of `T` as a recording carries it, and the schema's name (its title).
pub fn schema<T: JsonSchema>() -> (String, Vec<u8>) {
    let s = schemars::schema_for!(T);
    let name = s
        .get("title")
        .and_then(|t| t.as_str())
        .unwrap_or("actionpool.Unnamed")
        .to_string();
    (name, serde_json::to_vec(&s).unwrap_or_default())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schemas_are_named_as_foxglove_knows_them() {
        assert_eq!(schema::<FrameTransform>().0, "foxglove.FrameTransform");
        assert_eq!(schema::<SceneUpdate>().0, "foxglove.SceneUpdate");
        assert_eq!(schema::<PoolStatusMsg>().0, "actionpool.PoolStatus");
        let (_, image) = schema::<CompressedImage>();
        let image: serde_json::Value = serde_json::from_slice(&image).expect("JSON");
        assert_eq!(
            image["properties"]["data"]["contentEncoding"], "base64",
            "{image}"
        );
    }

    #[test]
    fn a_pan_turns_the_camera_about_z_and_a_tilt_up_about_minus_y() {
        let q = Quaternion::yaw_pitch(std::f64::consts::FRAC_PI_2, 0.0);
        assert!((q.z - 0.5f64.sqrt()).abs() < 1e-12 && q.x == 0.0 && q.y == 0.0);
        let q = Quaternion::yaw_pitch(0.0, -0.2);
        assert!(q.y < 0.0 && q.z == 0.0);
    }

    #[test]
    fn a_wall_segment_is_a_thin_box_as_long_as_the_wall() {
        let w = WallGeometry {
            from: [0.0, 0.0],
            to: [4.0, 0.0],
            bottom: 0.5,
            height: 1.0,
        };
        let mut o = w.to_object("E-north");
        o.id = 7;
        let e = entity(
            &o,
            Stamp {
                nanos: 1_500_000_000,
            },
        )
        .expect("in the world frame");
        assert_eq!(e.id, "wm/7");
        assert_eq!(e.cubes.len(), 1);
        let c = &e.cubes[0];
        assert!((c.size.x - 4.0).abs() < 1e-9 && (c.pose.position.z - 1.0).abs() < 1e-9);
        assert_eq!(
            e.timestamp,
            Time {
                sec: 1,
                nsec: 500_000_000
            }
        );
    }
}
