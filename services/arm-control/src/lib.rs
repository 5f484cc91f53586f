//! The arm HAL's logic (thesis §5.1, for MARY's arm): the arm Resource's three functions — its
//! state (the joints, and where the tool's tip is in the robot's frame and the world), change
//! state (move to joint angles, put the tip at a world point through inverse kinematics, point
//! the tool at a world point or a world-model object) and cost estimate (the slowest joint's time
//! at its top speed, and when the point is out of the arm's reach from where the base stands, the
//! base's drive there first: the arm rides on the base, §5.1's Resource tree). A deadman stops a
//! move whose commander has gone quiet. No IO: the process shell feeds it commands, joint states,
//! the robot's pose and the objects, and sends the joint targets it returns.

pub mod wire;

pub use ipc_types::arm::ArmStatus as Status;
pub use world_and_bodies::arm::{ArmModel, JOINTS};

/// Time a cost estimate adds for settling and the command's round trip [s].
pub const SETTLE_S: f64 = 0.2;
/// How near the tool's tip must come when the command says nothing [m].
pub const DEFAULT_TOLERANCE_M: f64 = 0.01;
/// How near each joint must come for a move to joint angles [rad].
pub const JOINT_TOLERANCE_RAD: f64 = 0.005;
/// The base's speed a cost estimate assumes for a drive that brings a point within reach [m/s]
/// (below MARY's top speed: it accelerates and turns on the way).
pub const BASE_SPEED: f64 = 0.35;
/// A move not there after twice its time and this long has failed [s].
pub const ARRIVAL_SLACK_S: f64 = 3.0;

/// A command as the shell decodes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    Stop,
    Heartbeat,
    /// Joint angles [rad].
    Joints([f64; JOINTS]),
    /// Put the tip at a world point; out of reach, wait until the base brings it within reach. A
    /// tip already `within` [m] of it (0: [`DEFAULT_TOLERANCE_M`]) does not move.
    To {
        point: [f64; 3],
        within: f64,
    },
    /// Point the tool at a world point.
    At([f64; 3]),
    /// Point the tool at a world-model object.
    Object(u64),
}

/// Where a cost estimate is asked for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Aim {
    /// The tip at a world point.
    Point([f64; 3]),
    /// The tool pointing at a world-model object.
    Object(u64),
}

/// A move under way.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Goal {
    id: u64,
    /// The joints it goes to; `None` while a world point is out of reach.
    joints: Option<[f64; JOINTS]>,
    /// The world point it waits to reach (`Command::To`).
    waiting_for: Option<[f64; 3]>,
    since: f64,
    expected_s: f64,
}

#[derive(Debug)]
pub struct Arm {
    pub model: ArmModel,
    joints: [f64; JOINTS],
    /// The base's believed pose (x, y, θ).
    robot: [f64; 3],
    goal: Option<Goal>,
    status: (u64, Status, String),
    heartbeat: f64,
    /// A move stops when no command or heartbeat came for this long [robot s].
    pub deadman_s: f64,
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

impl Arm {
    pub fn new(model: ArmModel, deadman_s: f64) -> Self {
        Self {
            model,
            joints: [0.0; JOINTS],
            robot: [0.0; 3],
            goal: None,
            status: (0, Status::Idle, String::new()),
            heartbeat: 0.0,
            deadman_s,
        }
    }

    pub fn set_robot(&mut self, pose: [f64; 3]) {
        if pose.iter().all(|v| v.is_finite()) {
            self.robot = pose;
        }
    }

    pub fn joints(&self) -> [f64; JOINTS] {
        self.joints
    }

    /// The tool's tip in the robot's frame.
    pub fn tool_in_robot(&self) -> [f64; 3] {
        self.model.forward(&self.joints)
    }

    /// The tool's tip in the world.
    pub fn tool(&self) -> [f64; 3] {
        ArmModel::to_world(self.robot, self.tool_in_robot())
    }

    /// The current or last command, its status and why.
    pub fn status(&self) -> (u64, Status, &str) {
        (self.status.0, self.status.1, &self.status.2)
    }

    fn fail(&mut self, id: u64, why: String) -> Option<[f64; JOINTS]> {
        self.goal = None;
        self.status = (id, Status::Failed, why);
        None
    }

    /// Carries out command `id`; the joint targets to send, if any.
    pub fn command(
        &mut self,
        id: u64,
        command: Command,
        object: impl Fn(u64) -> Option<[f64; 3]>,
        now: f64,
    ) -> Option<[f64; JOINTS]> {
        self.heartbeat = now;
        let target = match command {
            Command::Heartbeat => return None,
            Command::Stop => {
                self.goal = None;
                self.status = (id, Status::Idle, "stopped".into());
                return Some(self.joints);
            }
            Command::Joints(q) if !self.model.within_limits(&q) => {
                return self.fail(id, "a joint angle is out of its range".into());
            }
            Command::Joints(q) => Ok(q),
            Command::To { point, within } => {
                let within = if within > 0.0 {
                    within
                } else {
                    DEFAULT_TOLERANCE_M
                };
                if dist(self.tool(), point) <= within {
                    self.goal = None;
                    self.status = (id, Status::Reached, String::new());
                    return None;
                }
                self.solve(point, false)
            }
            Command::At(p) => self.solve(p, true),
            Command::Object(o) => match object(o) {
                Some(p) => self.solve(p, true),
                None => return self.fail(id, format!("no object {o} in the world model")),
            },
        };
        self.status = (id, Status::Moving, String::new());
        let waiting_for = match (command, &target) {
            (Command::To { point, .. }, Err(_)) => Some(point),
            _ => None,
        };
        let joints = match target {
            Ok(q) => Some(q),
            Err(e) if waiting_for.is_some() => {
                self.status.2 =
                    format!("waiting for the base to bring the point within reach: {e}");
                None
            }
            Err(e) => return self.fail(id, e),
        };
        self.start(id, joints, waiting_for, now)
    }

    fn start(
        &mut self,
        id: u64,
        joints: Option<[f64; JOINTS]>,
        waiting_for: Option<[f64; 3]>,
        now: f64,
    ) -> Option<[f64; JOINTS]> {
        let expected_s = joints.map_or(0.0, |q| self.model.move_time(&self.joints, &q));
        self.goal = Some(Goal {
            id,
            joints,
            waiting_for,
            since: now,
            expected_s,
        });
        if joints.is_some_and(|q| self.at(&q)) {
            return self.arrived();
        }
        joints
    }

    /// Joints that put the tip at world point `p` (or, `pointing`, aim the tool at it).
    fn solve(&self, p: [f64; 3], pointing: bool) -> Result<[f64; JOINTS], String> {
        if !p.iter().all(|v| v.is_finite()) {
            return Err("the point is not finite".into());
        }
        let mut r = ArmModel::to_robot(self.robot, p);
        if pointing {
            r = self.model.aim_point(r);
        }
        self.model
            .inverse(r, &self.joints)
            .map_err(|e| e.to_string())
    }

    fn at(&self, q: &[f64; JOINTS]) -> bool {
        (self.joints.iter().zip(q)).all(|(a, b)| (a - b).abs() <= JOINT_TOLERANCE_RAD)
    }

    fn arrived(&mut self) -> Option<[f64; JOINTS]> {
        if let Some(g) = self.goal.take() {
            self.status = (g.id, Status::Reached, String::new());
        }
        None
    }

    /// The joints now, as the driver reports them.
    pub fn joint_state(&mut self, q: [f64; JOINTS], now: f64) {
        if !q.iter().all(|v| v.is_finite()) {
            return;
        }
        self.joints = q;
        let Some(g) = self.goal else { return };
        match g.joints {
            Some(target) if self.at(&target) => {
                self.arrived();
            }
            Some(_) if now - g.since > 2.0 * g.expected_s + ARRIVAL_SLACK_S => {
                self.fail(g.id, "the joints did not arrive".into());
            }
            _ => {}
        }
    }

    /// Time passed: the deadman, and a point waited for that the base brought within reach.
    pub fn tick(&mut self, now: f64) -> Option<[f64; JOINTS]> {
        let g = self.goal?;
        if now - self.heartbeat > self.deadman_s {
            let why = format!(
                "deadman: nothing heard for {:.1} s; stopped",
                self.deadman_s
            );
            self.fail(g.id, why);
            return Some(self.joints);
        }
        let p = g.waiting_for.filter(|_| g.joints.is_none())?;
        let q = self.solve(p, false).ok()?;
        self.status.2.clear();
        self.start(g.id, Some(q), None, now)
    }

    /// The joints to send again (the driver restarted): the goal's, or where they are.
    pub fn reassert(&self) -> [f64; JOINTS] {
        (self.goal.and_then(|g| g.joints)).unwrap_or(self.joints)
    }

    /// Expected time [s] and variance [s²] to reach `aim` from here; `None` when no joints do.
    pub fn estimate(
        &self,
        aim: Aim,
        object: impl Fn(u64) -> Option<[f64; 3]>,
    ) -> Option<(f64, f64)> {
        let (point, pointing) = match aim {
            Aim::Point(p) => (p, false),
            Aim::Object(o) => (object(o)?, true),
        };
        if !point.iter().all(|v| v.is_finite()) {
            return None;
        }
        let r = ArmModel::to_robot(self.robot, point);
        let shoulder = self.model.shoulder_point();
        let reach = self.model.reach();
        // Out of reach of a tip that must get there: the base drives until it is within
        // nine tenths of the reach, then the arm moves.
        let drive_m = match pointing {
            true => 0.0,
            false => (dist(r, shoulder) - 0.9 * reach).max(0.0),
        };
        let arm_goal = self.model.aim_point(r);
        let q = self.model.inverse(arm_goal, &self.joints).ok()?;
        let arm_s = self.model.move_time(&self.joints, &q) + SETTLE_S;
        let base_s = drive_m / BASE_SPEED;
        // Joint moves are repeatable; a drive first is as uncertain as the base's own.
        let variance = (0.1 * arm_s).powi(2) + (0.3 * base_s).powi(2);
        Some((arm_s + base_s, variance))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arm() -> Arm {
        Arm::new(ArmModel::pa10(), 1.5)
    }

    /// Runs the joints to their targets at the model's speeds, `dt` a step, up to `secs`.
    fn drive(a: &mut Arm, target: [f64; JOINTS], t: &mut f64, secs: f64) {
        let dt = 0.05;
        let mut q = a.joints();
        let end = *t + secs;
        while *t < end {
            for i in 0..JOINTS {
                let step = a.model.speeds[i] * dt;
                q[i] += (target[i] - q[i]).clamp(-step, step);
            }
            *t += dt;
            a.joint_state(q, *t);
            a.command(0, Command::Heartbeat, |_| None, *t);
        }
    }

    #[test]
    fn a_world_point_in_reach_is_reached_through_inverse_kinematics() {
        let mut a = arm();
        a.set_robot([2.0, 1.0, std::f64::consts::FRAC_PI_2]);
        let p = [2.0, 1.8, 0.9];
        let to = Command::To {
            point: p,
            within: 0.0,
        };
        let q = a.command(7, to, |_| None, 0.0).expect("joint targets");
        assert_eq!(a.status().1, Status::Moving);
        let mut t = 0.0;
        drive(&mut a, q, &mut t, 5.0);
        assert_eq!(a.status(), (7, Status::Reached, ""));
        assert!(dist(a.tool(), p) < 0.005, "{:?}", a.tool());
        let again = Command::To {
            point: p,
            within: 0.02,
        };
        assert_eq!(
            a.command(8, again, |_| None, t),
            None,
            "already there: no move"
        );
        assert_eq!(a.status(), (8, Status::Reached, ""));
    }

    #[test]
    fn a_point_out_of_reach_waits_for_the_base_and_costs_its_drive() {
        let mut a = arm();
        let far = [3.0, 0.0, 0.8];
        let near = a
            .estimate(Aim::Point([0.9, 0.0, 0.8]), |_| None)
            .expect("in reach");
        let (mean, var) = a
            .estimate(Aim::Point(far), |_| None)
            .expect("after a drive");
        assert!(
            mean > near.0 + 4.0 && var > near.1,
            "{mean} {var} vs {near:?}"
        );
        let pointing = a.estimate(Aim::Object(5), |_| Some(far)).expect("pointing");
        assert!(pointing.0 < 3.0, "pointing needs no drive: {pointing:?}");
        let to = Command::To {
            point: far,
            within: 0.0,
        };
        assert_eq!(a.command(3, to, |_| None, 0.0), None);
        assert!(
            a.status().2.contains("waiting for the base"),
            "{:?}",
            a.status()
        );
        assert_eq!(a.tick(0.5), None, "still out of reach");
        a.set_robot([2.2, 0.0, 0.0]);
        assert!(a.tick(1.0).is_some(), "within reach now: it moves");
        assert_eq!(a.status().1, Status::Moving);
    }

    #[test]
    fn the_deadman_stops_a_move_whose_commander_went_quiet() {
        let mut a = arm();
        let q = [0.5, 0.5, 0.0, 0.5, 0.0, 0.0, 0.0];
        a.command(4, Command::Joints(q), |_| None, 0.0)
            .expect("targets");
        assert_eq!(a.tick(1.0), None);
        let hold = a.tick(2.0).expect("stopped where it is");
        assert_eq!(hold, a.joints());
        let (id, status, why) = a.status();
        assert_eq!((id, status), (4, Status::Failed));
        assert!(why.starts_with("deadman"), "{why}");
    }

    #[test]
    fn bad_commands_fail_with_the_reason() {
        let mut a = arm();
        let out = [0.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        assert_eq!(a.command(1, Command::Joints(out), |_| None, 0.0), None);
        assert_eq!(a.status().2, "a joint angle is out of its range");
        assert_eq!(a.command(2, Command::Object(9), |_| None, 0.0), None);
        assert_eq!(a.status().2, "no object 9 in the world model");
        assert_eq!(
            a.command(3, Command::At([f64::NAN; 3]), |_| None, 0.0),
            None
        );
        assert_eq!(a.status().1, Status::Failed);
        assert!(a.command(4, Command::Stop, |_| None, 0.0).is_some());
        assert_eq!(a.status().1, Status::Idle);
    }
}
