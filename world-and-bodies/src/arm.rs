//! MARY's manipulator (thesis §6.1): a 7-joint arm of the Mitsubishi PA-10's build, mounted on the
//! base — the arm-control HAL controls to these numbers and the simulator simulates them.
//!
//! The chain alternates yaw/roll and pitch joints as the PA-10's does: S1 (yaw about the base's
//! vertical), S2 (shoulder pitch), S3 (upper-arm roll), E1 (elbow pitch), E2 (forearm roll), W1
//! (wrist pitch), W2 (flange roll), with the published link lengths, joint ranges and joint speeds.
//! With all joints at 0 the arm points straight up. A tool of [`ArmModel::tool`] sits on the
//! flange; its tip is the point the arm is moved to and reports.
//!
//! Forward kinematics is exact; inverse kinematics for a point (three coordinates for seven
//! joints: the redundancy is spent on staying near the current joints) is damped least squares,
//! each step clamped to the joint ranges, so a solution always respects them.

use nalgebra::{Matrix3, Rotation3, Vector3};

/// The number of joints.
pub const JOINTS: usize = 7;

/// An arm's fixed properties.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmModel {
    /// Where the arm's base (S1's axis on the mounting plate) sits on the robot: forward, left,
    /// up from the base's centre on the floor [m].
    pub mount: [f64; 3],
    /// Mounting plate to the shoulder (S2) [m].
    pub shoulder: f64,
    /// Shoulder to elbow (E1) and elbow to wrist (W1) [m].
    pub upper_arm: f64,
    pub forearm: f64,
    /// Wrist to the tool's tip (flange and tool) [m].
    pub tool: f64,
    /// Each joint's range [rad].
    pub limits: [(f64, f64); JOINTS],
    /// Each joint's top speed [rad/s].
    pub speeds: [f64; JOINTS],
}

/// Why no joint angles put the tool where it was asked.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("the point is {distance:.2} m from the shoulder, past the arm's reach of {reach:.2} m")]
pub struct Unreachable {
    pub distance: f64,
    pub reach: f64,
}

fn deg(d: f64) -> f64 {
    d.to_radians()
}

impl ArmModel {
    /// The PA-10 (7 joints) on MARY's base, its mounting plate 0.45 m up at the front.
    pub fn pa10() -> Self {
        Self {
            mount: [0.15, 0.0, 0.45],
            shoulder: 0.317,
            upper_arm: 0.45,
            forearm: 0.48,
            tool: 0.07 + 0.13,
            limits: [
                (deg(-177.0), deg(177.0)),
                (deg(-91.0), deg(91.0)),
                (deg(-174.0), deg(174.0)),
                (deg(-137.0), deg(137.0)),
                (deg(-255.0), deg(255.0)),
                (deg(-165.0), deg(165.0)),
                (deg(-255.0), deg(255.0)),
            ],
            speeds: [
                deg(57.0),
                deg(57.0),
                deg(114.0),
                deg(114.0),
                deg(360.0),
                deg(360.0),
                deg(360.0),
            ],
        }
    }

    /// The robot model's arm, if it has one (`mary`).
    pub fn by_name(robot: &str) -> Option<Self> {
        (robot == "mary").then(Self::pa10)
    }

    /// The shoulder (S2's axis) in the robot's frame [m].
    pub fn shoulder_point(&self) -> [f64; 3] {
        let m = self.mount;
        [m[0], m[1], m[2] + self.shoulder]
    }

    /// The farthest the tool's tip gets from the shoulder [m].
    pub fn reach(&self) -> f64 {
        self.upper_arm + self.forearm + self.tool
    }

    /// Joints clamped into their ranges.
    pub fn clamp(&self, q: [f64; JOINTS]) -> [f64; JOINTS] {
        let mut out = q;
        for (i, v) in out.iter_mut().enumerate() {
            *v = v.clamp(self.limits[i].0, self.limits[i].1);
        }
        out
    }

    /// Whether every joint is finite and in its range.
    pub fn within_limits(&self, q: &[f64; JOINTS]) -> bool {
        (q.iter().zip(&self.limits)).all(|(v, (lo, hi))| v.is_finite() && lo <= v && v <= hi)
    }

    /// The tool's tip in the robot's frame for joints `q` [m].
    pub fn forward(&self, q: &[f64; JOINTS]) -> [f64; 3] {
        let z = Vector3::z();
        let yaw = |a: f64| Rotation3::from_axis_angle(&Vector3::z_axis(), a);
        let pitch = |a: f64| Rotation3::from_axis_angle(&Vector3::y_axis(), a);
        let s = self.shoulder_point();
        let mut p = Vector3::new(s[0], s[1], s[2]);
        let mut r = yaw(q[0]) * pitch(q[1]) * yaw(q[2]);
        p += r * z * self.upper_arm;
        r = r * pitch(q[3]) * yaw(q[4]);
        p += r * z * self.forearm;
        r = r * pitch(q[5]) * yaw(q[6]);
        p += r * z * self.tool;
        [p.x, p.y, p.z]
    }

    /// Joints near `from` that put the tool's tip at `target` (robot frame), within 1 mm.
    pub fn inverse(
        &self,
        target: [f64; 3],
        from: &[f64; JOINTS],
    ) -> Result<[f64; JOINTS], Unreachable> {
        let s = self.shoulder_point();
        let distance = (0..3)
            .map(|i| (target[i] - s[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        let unreachable = Unreachable {
            distance,
            reach: self.reach(),
        };
        if !distance.is_finite() || distance > self.reach() {
            return Err(unreachable);
        }
        let goal = Vector3::from(target);
        // Start away from the straight arm, where the Jacobian loses rank.
        let mut q = self.clamp(*from);
        if q[3].abs() < 0.2 {
            q[3] = 0.3;
        }
        for _ in 0..200 {
            let e = goal - Vector3::from(self.forward(&q));
            if e.norm() < 1e-3 {
                return Ok(q);
            }
            let j = self.jacobian(&q);
            // Damped least squares: dq = Jᵀ (J Jᵀ + λ² I)⁻¹ e, steps of at most 0.2 m.
            let e = if e.norm() > 0.2 {
                e * (0.2 / e.norm())
            } else {
                e
            };
            let jjt: Matrix3<f64> = j * j.transpose() + Matrix3::identity() * 0.01;
            let Some(inv) = jjt.try_inverse() else {
                break;
            };
            let dq = j.transpose() * (inv * e);
            for (i, v) in q.iter_mut().enumerate() {
                *v += dq[i];
            }
            q = self.clamp(q);
        }
        Err(unreachable)
    }

    /// ∂tip/∂q, by central differences (the chain is short; exact enough for the solver).
    fn jacobian(&self, q: &[f64; JOINTS]) -> nalgebra::SMatrix<f64, 3, JOINTS> {
        let mut j = nalgebra::SMatrix::<f64, 3, JOINTS>::zeros();
        let h = 1e-6;
        for i in 0..JOINTS {
            let (mut a, mut b) = (*q, *q);
            a[i] += h;
            b[i] -= h;
            let (pa, pb) = (self.forward(&a), self.forward(&b));
            for k in 0..3 {
                j[(k, i)] = (pa[k] - pb[k]) / (2.0 * h);
            }
        }
        j
    }

    /// Time to move from `from` to `to`: the slowest joint at its top speed [s].
    pub fn move_time(&self, from: &[f64; JOINTS], to: &[f64; JOINTS]) -> f64 {
        let to = self.clamp(*to);
        (0..JOINTS)
            .map(|i| (to[i] - from[i]).abs() / self.speeds[i])
            .fold(0.0, f64::max)
    }

    /// A point of the robot's frame in the world, the base at `pose` (x, y, θ).
    pub fn to_world(pose: [f64; 3], p: [f64; 3]) -> [f64; 3] {
        let (s, c) = pose[2].sin_cos();
        [
            pose[0] + c * p[0] - s * p[1],
            pose[1] + s * p[0] + c * p[1],
            p[2],
        ]
    }

    /// A world point in the robot's frame, the base at `pose` (x, y, θ).
    pub fn to_robot(pose: [f64; 3], p: [f64; 3]) -> [f64; 3] {
        let (dx, dy) = (p[0] - pose[0], p[1] - pose[1]);
        let (s, c) = pose[2].sin_cos();
        [c * dx + s * dy, -s * dx + c * dy, p[2]]
    }

    /// Where the tool's tip goes to point at `target` (robot frame): the target itself when the
    /// arm reaches it, else the point nine tenths of the reach along the line from the shoulder.
    pub fn aim_point(&self, target: [f64; 3]) -> [f64; 3] {
        let s = self.shoulder_point();
        let d = [target[0] - s[0], target[1] - s[1], target[2] - s[2]];
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let r = 0.9 * self.reach();
        if n <= r || n == 0.0 {
            return target;
        }
        [
            s[0] + d[0] * r / n,
            s[1] + d[1] * r / n,
            s[2] + d[2] * r / n,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
        (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
    }

    #[test]
    fn straight_up_the_tip_is_the_links_above_the_shoulder() {
        let m = ArmModel::pa10();
        let tip = m.forward(&[0.0; JOINTS]);
        let s = m.shoulder_point();
        assert!(dist(tip, [s[0], s[1], s[2] + m.reach()]) < 1e-9, "{tip:?}");
        // The shoulder pitched 90° forward: the arm lies along the robot's x axis.
        let flat = m.forward(&[0.0, deg(90.0), 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert!(
            dist(flat, [s[0] + m.reach(), s[1], s[2]]) < 1e-9,
            "{flat:?}"
        );
        // S1 turns it to the left.
        let left = m.forward(&[deg(90.0), deg(90.0), 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert!(
            dist(left, [s[0], s[1] + m.reach(), s[2]]) < 1e-9,
            "{left:?}"
        );
    }

    #[test]
    fn inverse_kinematics_reaches_points_in_the_envelope_within_the_joint_limits() {
        let m = ArmModel::pa10();
        let s = m.shoulder_point();
        let mut from = [0.0; JOINTS];
        for target in [
            [0.8, 0.0, 0.9],
            [0.5, 0.5, 0.4],
            [0.3, -0.6, 1.2],
            [s[0] + 0.2, s[1], s[2] + 0.9],
            [0.9, 0.1, 0.3],
        ] {
            let q = m.inverse(target, &from).expect("in reach");
            assert!(m.within_limits(&q), "{q:?}");
            assert!(dist(m.forward(&q), target) < 1e-3, "{target:?}");
            from = q;
        }
        let far = [s[0] + 2.0, s[1], s[2]];
        let e = m.inverse(far, &from).expect_err("too far");
        assert!((e.distance - 2.0).abs() < 1e-9 && e.reach < 1.2, "{e}");
    }

    #[test]
    fn a_move_takes_as_long_as_its_slowest_joint_and_pointing_stays_in_reach() {
        let m = ArmModel::pa10();
        let to = [deg(57.0), 0.0, 0.0, deg(57.0), 0.0, 0.0, 0.0];
        assert!(
            (m.move_time(&[0.0; JOINTS], &to) - 1.0).abs() < 1e-9,
            "S1 at 57°/s"
        );
        let s = m.shoulder_point();
        let aim = m.aim_point([s[0] + 5.0, s[1], s[2]]);
        assert!((dist(aim, s) - 0.9 * m.reach()).abs() < 1e-9);
        assert_eq!(
            m.aim_point([0.6, 0.0, 0.8]),
            [0.6, 0.0, 0.8],
            "in reach: itself"
        );
        let pose = [2.0, 1.0, deg(90.0)];
        let w = ArmModel::to_world(pose, [1.0, 0.0, 0.5]);
        assert!(dist(w, [2.0, 2.0, 0.5]) < 1e-12);
        assert!(dist(ArmModel::to_robot(pose, w), [1.0, 0.0, 0.5]) < 1e-12);
    }
}
