//! The perception agents' payloads and their cores: a laser scan, the base's state and a PTU
//! picture in; observations for the world model out, each stamped with the agent's life. A
//! sample whose numbers cannot be a scan or a pose (not finite, no beams) is refused: any
//! process of the domain can write any bytes there.

use ipc_types::arm::ArmState;
use ipc_types::base::BaseState;
use ipc_types::sim::LaserScan;
use ipc_types::world::{Gaussian, ROBOT, WORLD, WmObservation};
use ipc_types::{Name, Stamp};

use crate::legs::{Post, Scan};
use crate::search::Found;

/// Why a sample is no input for an agent.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Refused {
    #[error("a scan with a pose or angles that are not finite")]
    Scan,
    #[error("a base state with a pose that is not finite")]
    Pose,
    #[error("an arm state with a tool point that is not finite")]
    Tool,
}

/// The kind of the world model's object that is an arm's tool tip (a part of the robot, never a
/// thing the robot found).
pub const ARM_TOOL: &str = "arm_tool";

/// Where an arm's tool tip is in the world [m], and when [robot s].
pub fn arm_tool(s: &ArmState) -> Result<([f64; 3], f64), Refused> {
    let t = [s.tool.x, s.tool.y, s.tool.z];
    if !t.iter().all(|v| v.is_finite()) {
        return Err(Refused::Tool);
    }
    Ok((t, s.stamp.as_secs_f64()))
}

/// The arm's tool tip as the world model's object `arm-tool` (kind [`ARM_TOOL`]) at the tip's
/// world point, beside the robot object: what the world model holds of where the arm is (its
/// observations place objects in the world frame).
pub fn arm_observation(life: u64, s: &ArmState) -> WmObservation {
    let t = s.tool;
    WmObservation {
        life,
        stamp: s.stamp,
        source: Name::new("pose-forwarder"),
        object: 0,
        kind: Name::new(ARM_TOOL),
        name: Name::new("arm-tool"),
        parent: WORLD,
        place: [t.x, t.y, t.z, 0.0, 0.0, 0.0],
        place_var: [1e-4, 1e-4, 1e-4, 0.0, 0.0, 0.0],
        speed: [0.0; 3],
        size: Gaussian {
            mean: 0.05,
            var: 0.0,
        },
        existence: 1.0,
    }
}

/// A laser scan as the leg detector reads it: in the world frame, from where the sensor was.
pub fn scan(s: &LaserScan) -> Result<Scan<'_>, Refused> {
    let p = s.sensor_pose.pose;
    let numbers = [
        p.x,
        p.y,
        p.theta,
        f64::from(s.angle_min),
        f64::from(s.angle_increment),
    ];
    if !numbers.iter().all(|v| v.is_finite()) || !s.range_max.is_finite() {
        return Err(Refused::Scan);
    }
    Ok(Scan {
        pose: [p.x, p.y, p.theta],
        angle_min: f64::from(s.angle_min),
        increment: f64::from(s.angle_increment),
        range_max: f64::from(s.range_max),
        ranges: &s.ranges,
    })
}

/// The base's believed pose [x, y, θ] and its robot time.
pub fn base_pose(s: &BaseState) -> Result<([f64; 3], f64), Refused> {
    let p = s.pose.pose;
    let pose = [p.x, p.y, p.theta];
    let t = s.stamp.as_secs_f64();
    if !pose.iter().all(|v| v.is_finite()) || !t.is_finite() {
        return Err(Refused::Pose);
    }
    Ok((pose, t))
}

/// The robot object (id 1) at the base's believed pose, with its covariance's variances (at
/// least 10⁻⁴, so fusion never divides by nothing) and its velocity.
pub fn robot_observation(life: u64, s: &BaseState) -> WmObservation {
    let p = s.pose.pose;
    let c = s.pose.covariance;
    WmObservation {
        life,
        stamp: s.stamp,
        source: Name::new("pose-forwarder"),
        object: ROBOT,
        kind: Name::new("robot"),
        name: Name::new("robot"),
        parent: WORLD,
        place: [p.x, p.y, 0.0, 0.0, 0.0, p.theta],
        place_var: [
            c[0].max(1e-4),
            c[4].max(1e-4),
            0.0,
            0.0,
            0.0,
            c[8].max(1e-4),
        ],
        speed: [s.velocity.vx, s.velocity.vy, s.velocity.omega],
        size: Gaussian {
            mean: 0.42,
            var: 0.0,
        },
        existence: 1.0,
    }
}

/// Height of a person's centre of gravity [m].
const PERSON_CENTRE: f64 = 0.9;

/// A human the leg detector of life `life` posts. Its name carries the life's first hex digits,
/// as track numbers start again in each life: a new life's `human-1` is not the old one's.
pub fn human_observation(life: u64, stamp: Stamp, p: &Post) -> WmObservation {
    let [vx, vy] = p.velocity;
    WmObservation {
        life,
        stamp,
        source: Name::new("leg-detector"),
        object: 0,
        kind: Name::new("human"),
        name: Name::new(&format!("human-{:04x}-{}", life >> 48, p.track)),
        parent: WORLD,
        // At the height of a person's centre of gravity, not on the floor: what the PTU aims at
        // when it tracks or photographs them (the floor right in front of the robot is beyond
        // the PTU's tilt).
        place: [p.at[0], p.at[1], PERSON_CENTRE, 0.0, 0.0, vy.atan2(vx)],
        place_var: [0.01, 0.01, 0.0, 0.0, 0.0, 0.1],
        speed: [vx, vy, 0.0],
        size: Gaussian {
            mean: 0.5,
            var: 0.01,
        },
        existence: p.existence,
    }
}

/// A known object the object search found, `height` tall, at the place its distance and bearing
/// give; the uncertainty along the view grows with the distance (a pixel of width error is a few
/// per cent of it), the bearing is better known.
pub fn object_observation(life: u64, stamp: Stamp, f: &Found, height: f64) -> WmObservation {
    let along = (0.05 * f.distance).powi(2) + 0.01;
    WmObservation {
        life,
        stamp,
        source: Name::new("object-search"),
        object: 0,
        kind: Name::new(&f.kind),
        name: Name::new(&f.name),
        parent: WORLD,
        place: [f.x, f.y, height / 2.0, 0.0, 0.0, 0.0],
        place_var: [along, along, 0.01, 0.0, 0.0, 0.0],
        speed: [0.0; 3],
        size: Gaussian {
            mean: height,
            var: 0.01,
        },
        existence: 0.9,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_arms_tool_is_an_object_of_its_own_at_its_world_point() {
        let mut a = ArmState {
            tool: ipc_types::Point3 {
                x: 2.2,
                y: 4.0,
                z: 1.1,
            },
            ..Default::default()
        };
        let o = arm_observation(7, &a);
        assert_eq!((o.kind.as_str(), o.name.as_str()), (ARM_TOOL, "arm-tool"));
        assert_eq!(
            (o.parent, o.place[..3].to_vec()),
            (WORLD, vec![2.2, 4.0, 1.1])
        );
        assert_eq!(arm_tool(&a).ok().map(|(t, _)| t), Some([2.2, 4.0, 1.1]));
        a.tool.z = f64::NAN;
        assert_eq!(arm_tool(&a).err(), Some(Refused::Tool));
    }

    #[test]
    fn a_scan_or_a_pose_that_is_not_finite_is_refused() {
        let mut s = LaserScan::default();
        assert!(scan(&s).is_ok());
        s.angle_increment = f32::NAN;
        assert_eq!(scan(&s).err(), Some(Refused::Scan));
        let mut b = BaseState::default();
        b.pose.pose.x = 2.0;
        assert_eq!(base_pose(&b).ok().map(|(p, _)| p[0]), Some(2.0));
        b.pose.pose.theta = f64::INFINITY;
        assert_eq!(base_pose(&b).err(), Some(Refused::Pose));
    }

    #[test]
    fn observations_carry_the_life_and_a_human_is_named_by_it() {
        let post = Post {
            track: 7,
            at: [1.0, 2.0],
            velocity: [0.0, 1.0],
            existence: 0.8,
        };
        let o = human_observation(0xabcd_0000_0000_0001, Stamp::from_secs_f64(3.0), &post);
        assert_eq!(o.life, 0xabcd_0000_0000_0001);
        assert_eq!(o.name.as_str(), "human-abcd-7");
        assert_eq!(
            (o.place[0], o.place[1], o.place[2]),
            (1.0, 2.0, PERSON_CENTRE)
        );
        assert!(
            (o.place[5] - std::f64::consts::FRAC_PI_2).abs() < 1e-12,
            "facing its way"
        );
        let mut b = BaseState::default();
        b.pose.covariance = [0.0; 9];
        let r = robot_observation(5, &b);
        assert_eq!((r.life, r.object), (5, ROBOT));
        assert!(r.place_var[0] > 0.0, "never a zero variance");
    }
}
