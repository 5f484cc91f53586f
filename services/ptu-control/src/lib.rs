//! The PTU HAL's logic (thesis §6.2.3): the camera Resource's three functions of §5.1 — its state
//! (pan, tilt, zoom), change state (slew there: point at angles, a world point or a world-model
//! object; keep pointing while tracking) and cost estimate (the slew time at the unit's rate
//! limits) — and taking pictures. No IO: the process shell feeds it commands, joint states, the
//! robot's pose and object positions, and sends the joint commands it returns.

pub mod wire;

pub use world_and_bodies::models::PtuModel;
use world_and_bodies::models::wrap;

/// Extra time a cost estimate allows for settling and the command's round trip [s].
pub const SETTLE_S: f64 = 0.1;
/// A picture not delivered within this long after the joints stop has failed [s].
pub const PICTURE_TIMEOUT_S: f64 = 5.0;

/// Time to slew from `from` to `to` (pan, tilt, zoom): the slowest axis at its rate.
pub fn slew_time(m: &PtuModel, from: [f64; 3], to: [f64; 3]) -> f64 {
    let to = m.clamp(to);
    (0..3)
        .map(|i| (to[i] - from[i]).abs() / m.rates[i])
        .fold(0.0, f64::max)
}

/// Pan and tilt that point a camera at `height` on a robot at `robot` (x, y, θ) at `point`.
pub fn aim(robot: [f64; 3], height: f64, point: [f64; 3]) -> (f64, f64) {
    let (dx, dy) = (point[0] - robot[0], point[1] - robot[1]);
    let pan = wrap(dy.atan2(dx) - robot[2]);
    let tilt = (point[2] - height).atan2(dx.hypot(dy));
    (pan, tilt)
}

/// A command as the shell decodes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    Stop,
    /// Slew to (pan, tilt, zoom); joints already `within` of it (standard deviations per axis,
    /// the Target's `sigma` of Table 6.3; negative: that axis is free) are there without moving.
    Angles {
        to: [f64; 3],
        within: [f64; 3],
    },
    /// A world point, keeping the zoom.
    At([f64; 3]),
    /// A world-model object, once (`track` false) or following it.
    Object {
        id: u64,
        track: bool,
    },
    Picture,
}

/// Where a cost estimate is asked for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Aim {
    /// Pan, tilt and zoom.
    Angles([f64; 3]),
    /// A world-model object, from where the robot is.
    Object(u64),
}

/// The PTU's status: the wire's own enum.
pub use ipc_types::ptu::PtuStatus as Status;

/// What the shell sends to the joints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointCommand {
    pub joints: [f64; 3],
    /// Take a picture once there, with this id (0: none).
    pub capture: u64,
}

#[derive(Debug)]
pub struct Ptu {
    pub model: PtuModel,
    pub camera_height: f64,
    joints: [f64; 3],
    moving: bool,
    target: [f64; 3],
    /// The robot's pose, once base-control has told it.
    robot: Option<[f64; 3]>,
    /// Whether the world model's objects are known (its first snapshot came): until then an
    /// object's absence proves nothing (a restarted ptu-control has not heard yet).
    world: bool,
    /// A command that needs the robot's pose or the objects, waiting for them.
    pending: Option<(u64, Command)>,
    command_id: u64,
    status: Status,
    message: String,
    tracking: Option<u64>,
    /// A picture asked for: its command id and when the joints stopped for it.
    picture: Option<(u64, Option<f64>)>,
}

impl Ptu {
    pub fn new(model: PtuModel, camera_height: f64) -> Self {
        Self {
            model,
            camera_height,
            joints: [0.0, 0.0, 1.0],
            moving: false,
            target: [0.0, 0.0, 1.0],
            robot: None,
            world: false,
            pending: None,
            command_id: 0,
            status: Status::Idle,
            message: String::new(),
            tracking: None,
            picture: None,
        }
    }

    pub fn joints(&self) -> [f64; 3] {
        self.joints
    }
    pub fn status(&self) -> (u64, Status, &str) {
        (self.command_id, self.status, &self.message)
    }
    pub fn tracking(&self) -> Option<u64> {
        self.tracking
    }

    pub fn set_robot(&mut self, pose: [f64; 3]) {
        self.robot = Some(pose);
    }

    /// The world model's objects are known (a snapshot came).
    pub fn set_world_known(&mut self) {
        self.world = true;
    }

    /// Whether `c` can be carried out with what is known.
    fn can(&self, c: &Command) -> bool {
        match c {
            Command::At(_) => self.robot.is_some(),
            Command::Object { .. } => self.robot.is_some() && self.world,
            _ => true,
        }
    }

    /// The command that waited for the robot's first pose (or the objects), carried out once
    /// they are known.
    pub fn take_pending(
        &mut self,
        object: impl Fn(u64) -> Option<[f64; 3]>,
    ) -> Option<JointCommand> {
        if !self.pending.as_ref().is_some_and(|(_, c)| self.can(c)) {
            return None;
        }
        let (id, c) = self.pending.take()?;
        self.command(id, c, object)
    }

    /// Expected time and variance to point at `aim` from where the joints are now (`object`
    /// resolves a world-model object to a point); `None` when the unit cannot point there (past
    /// its pan or tilt limits, an object it does not know, a point before the robot's pose).
    pub fn estimate(
        &self,
        aim: Aim,
        object: impl Fn(u64) -> Option<[f64; 3]>,
    ) -> Option<(f64, f64)> {
        let angles = match aim {
            Aim::Angles(a) => a,
            Aim::Object(o) => self.angles_to(object(o)?)?,
        };
        let m = self.model.clamp(angles);
        (0..2)
            .all(|i| (m[i] - angles[i]).abs() < 1e-6)
            .then(|| self.cost(angles))
    }

    /// Expected time and variance to reach `target` (angles) from where the joints are now.
    pub fn cost(&self, target: [f64; 3]) -> (f64, f64) {
        let t = slew_time(&self.model, self.joints, target) + SETTLE_S;
        (t, (0.1 * t).powi(2) + 0.01)
    }

    /// Angles to point at `point` from the robot's pose, keeping the zoom (`None` before the
    /// robot's pose is known).
    pub fn angles_to(&self, point: [f64; 3]) -> Option<[f64; 3]> {
        let (pan, tilt) = aim(self.robot?, self.camera_height, point);
        Some([pan, tilt, self.target[2]])
    }

    fn fail(&mut self, message: String) {
        self.status = Status::Failed;
        self.message = message;
    }

    /// A new command (`object` resolves a world-model object to a point). Returns the joints'
    /// new command, if any.
    pub fn command(
        &mut self,
        id: u64,
        c: Command,
        object: impl Fn(u64) -> Option<[f64; 3]>,
    ) -> Option<JointCommand> {
        // A new command gives up a picture still waited for (its commander moved on).
        self.picture = None;
        self.command_id = id;
        self.message.clear();
        self.tracking = None;
        self.pending = None;
        if !self.can(&c) {
            // Aiming needs the robot's pose (and an object, the world model's objects): the
            // command waits for base-control's first state and the model's first snapshot.
            self.pending = Some((id, c));
            self.status = Status::Slewing;
            return None;
        }
        let target = match c {
            Command::Stop => {
                self.status = Status::Idle;
                self.joints
            }
            Command::Angles { to, within } => {
                let near =
                    |i: usize| within[i] < 0.0 || (self.joints[i] - to[i]).abs() <= within[i];
                if !self.moving && within.iter().any(|w| *w != 0.0) && (0..3).all(near) {
                    // Within the reservation's tolerance (§5.1): on target where it stands.
                    self.target = self.joints;
                    self.status = Status::OnTarget;
                    return None;
                }
                to
            }
            Command::At(p) => self.angles_to(p)?,
            Command::Object { id: o, track } => match object(o) {
                Some(p) => {
                    if track {
                        self.tracking = Some(o);
                    }
                    self.angles_to(p)?
                }
                None => {
                    self.fail(format!("object {o} is not in the world model"));
                    return None;
                }
            },
            Command::Picture => {
                self.picture = Some((id, None));
                self.status = Status::Slewing;
                return Some(JointCommand {
                    joints: self.target,
                    capture: id,
                });
            }
        };
        let clamped = self.model.clamp(target);
        if c != Command::Stop && (0..2).any(|i| (clamped[i] - target[i]).abs() > 1e-6) {
            self.fail(format!(
                "pan {:.1}° tilt {:.1}° is outside the unit's range",
                target[0].to_degrees(),
                target[1].to_degrees()
            ));
            self.tracking = None;
            return None;
        }
        self.target = clamped;
        if c != Command::Stop {
            self.status = Status::Slewing;
        }
        Some(JointCommand {
            joints: clamped,
            capture: 0,
        })
    }

    /// What the joints were last told, with the picture still waited for: sent again to a new
    /// life of the joints' driver (a restarted simulator knows nothing of it). The picture's
    /// timeout starts again: it is asked for anew.
    pub fn reassert(&mut self) -> JointCommand {
        if let Some((_, stopped)) = &mut self.picture {
            *stopped = None;
        }
        JointCommand {
            joints: self.target,
            capture: self.picture.map_or(0, |(id, _)| id),
        }
    }

    /// The joints reported where they are.
    pub fn joint_state(&mut self, joints: [f64; 3], moving: bool, now: f64) {
        self.joints = joints;
        self.moving = moving;
        let there = (0..3).all(|i| (joints[i] - self.target[i]).abs() < 1e-3);
        if let Some((_, stopped)) = &mut self.picture {
            if !moving && stopped.is_none() {
                *stopped = Some(now);
            }
            return;
        }
        if self.status == Status::Slewing && !moving && there {
            self.status = if self.tracking.is_some() {
                Status::Tracking
            } else {
                Status::OnTarget
            };
        }
    }

    /// The picture for command `id` arrived: it is done.
    pub fn picture_taken(&mut self, id: u64) -> bool {
        if self.picture.is_some_and(|(p, _)| p == id) {
            self.picture = None;
            if self.command_id == id {
                self.status = Status::OnTarget;
            }
            true
        } else {
            false
        }
    }

    /// Periodic work: re-aim while tracking, time out a picture. Returns a joint command to send.
    pub fn tick(
        &mut self,
        now: f64,
        object: impl Fn(u64) -> Option<[f64; 3]>,
    ) -> Option<JointCommand> {
        if let Some((id, Some(stopped))) = self.picture
            && now - stopped > PICTURE_TIMEOUT_S
        {
            self.picture = None;
            self.command_id = id;
            self.fail("no picture came from the camera".into());
        }
        let o = self.tracking?;
        let Some(p) = object(o) else {
            self.tracking = None;
            self.fail(format!("tracked object {o} left the world model"));
            return None;
        };
        let a = self.model.clamp(self.angles_to(p)?);
        if (0..2).all(|i| (a[i] - self.target[i]).abs() < 0.005) {
            return None;
        }
        self.target = a;
        Some(JointCommand {
            joints: a,
            capture: 0,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn none(_: u64) -> Option<[f64; 3]> {
        None
    }

    #[test]
    fn slew_time_is_the_slowest_axis() {
        let m = PtuModel::default();
        let t = slew_time(
            &m,
            [0.0, 0.0, 1.0],
            [80f64.to_radians(), 10f64.to_radians(), 1.0],
        );
        assert!((t - 1.0).abs() < 1e-9, "{t}");
        let t = slew_time(&m, [0.0, 0.0, 1.0], [0.0, 0.0, 10.0]);
        assert!((t - 3.0).abs() < 1e-9, "{t}");
    }

    #[test]
    fn aiming_at_a_point_gives_pan_relative_to_the_robot_and_tilt_from_the_camera_height() {
        let (pan, tilt) = aim(
            [1.0, 1.0, std::f64::consts::FRAC_PI_2],
            1.0,
            [0.0, 1.0, 2.0],
        );
        assert!((pan - std::f64::consts::FRAC_PI_2).abs() < 1e-9, "{pan}");
        assert!((tilt - std::f64::consts::FRAC_PI_4).abs() < 1e-9, "{tilt}");
    }

    #[test]
    fn aiming_waits_for_the_robots_first_pose() {
        let mut p = Ptu::new(PtuModel::default(), 1.0);
        assert_eq!(p.command(4, Command::At([0.0, 2.0, 1.0]), none), None);
        assert_eq!(p.take_pending(none), None, "still no pose");
        p.set_robot([0.0, 0.0, 0.0]);
        let j = p.take_pending(none).expect("aimed now");
        assert!((j.joints[0] - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        assert_eq!(p.status().0, 4);
    }

    #[test]
    fn pointing_at_an_object_waits_for_the_world_models_first_snapshot() {
        let mut p = Ptu::new(PtuModel::default(), 1.0);
        p.set_robot([0.0, 0.0, 0.0]);
        let obj = |_: u64| Some([2.0, 0.0, 1.0]);
        let none_yet = |_: u64| None;
        // A restarted ptu-control: the object is unknown only because nothing was heard yet.
        assert_eq!(
            p.command(
                6,
                Command::Object {
                    id: 9,
                    track: false
                },
                none_yet
            ),
            None
        );
        assert_eq!(p.status().1, Status::Slewing, "waiting, not failed");
        assert_eq!(p.take_pending(obj), None, "no snapshot yet");
        p.set_world_known();
        assert!(p.take_pending(obj).is_some());
        assert_eq!(p.status().0, 6);
    }

    #[test]
    fn an_estimate_is_the_slew_time_or_none_past_the_units_limits() {
        let mut p = Ptu::new(PtuModel::default(), 1.0);
        let (t, v) = p
            .estimate(Aim::Angles([0.0, 0.0, 1.0]), none)
            .expect("in range");
        assert_eq!((t, v), p.cost([0.0, 0.0, 1.0]));
        assert_eq!(
            p.estimate(Aim::Angles([3.0, 0.0, 1.0]), none),
            None,
            "past ±100°"
        );
        assert_eq!(p.estimate(Aim::Object(9), none), None, "no robot pose yet");
        p.set_robot([0.0, 0.0, 0.0]);
        let obj = |_: u64| Some([2.0, 0.0, 1.0]);
        assert!(p.estimate(Aim::Object(9), obj).is_some());
        let behind = |_: u64| Some([-2.0, 0.0, 1.0]);
        assert_eq!(p.estimate(Aim::Object(9), behind), None, "behind the unit");
    }

    #[test]
    fn a_point_outside_the_range_fails_and_moves_nothing() {
        let mut p = Ptu::new(PtuModel::default(), 1.2);
        p.set_robot([0.0, 0.0, 0.0]);
        assert_eq!(p.command(7, Command::At([-3.0, 0.0, 1.2]), none), None);
        assert_eq!(p.status().1, Status::Failed);
        assert!(p.status().2.contains("outside"), "{}", p.status().2);
    }

    #[test]
    fn on_target_when_the_joints_arrive_and_tracking_follows_the_object() {
        let mut p = Ptu::new(PtuModel::default(), 1.0);
        p.set_robot([0.0, 0.0, 0.0]);
        p.set_world_known();
        let at = std::cell::Cell::new([2.0, 0.0, 1.0]);
        let obj = |_: u64| Some(at.get());
        let j = p
            .command(3, Command::Object { id: 9, track: true }, obj)
            .expect("joints");
        assert!(j.joints[0].abs() < 1e-9);
        p.joint_state(j.joints, false, 0.1);
        assert_eq!(p.status().1, Status::Tracking);
        at.set([0.0, 2.0, 1.0]);
        let j = p.tick(0.2, obj).expect("re-aimed");
        assert!((j.joints[0] - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
    }

    /// Table 6.3's `sigma` for the PTU: joints already within it of the Target stay where they
    /// are and are on target at once; outside it (or with no tolerance) the unit slews.
    #[test]
    fn table_6_3_joints_within_the_targets_sigma_are_on_target_without_moving() {
        let mut p = Ptu::new(PtuModel::default(), 1.0);
        p.joint_state([0.10, 0.0, 1.0], false, 0.0);
        let near = [0.12, -0.01, 1.0];
        let within = [0.05, 0.05, -1.0];
        assert_eq!(
            p.command(8, Command::Angles { to: near, within }, none),
            None
        );
        assert_eq!(p.status(), (8, Status::OnTarget, ""));
        assert_eq!(
            p.reassert().joints,
            [0.10, 0.0, 1.0],
            "it holds where it stands"
        );
        let far = [0.30, 0.0, 1.0];
        let j = p.command(9, Command::Angles { to: far, within }, none);
        assert_eq!(j.map(|j| j.joints), Some(far));
        assert_eq!(p.status().1, Status::Slewing);
        p.joint_state([0.10, 0.0, 1.0], false, 1.0);
        let exact = [0.0; 3];
        let j = p.command(
            10,
            Command::Angles {
                to: near,
                within: exact,
            },
            none,
        );
        assert_eq!(
            j.map(|j| j.joints),
            Some(near),
            "no tolerance: it slews exactly there"
        );
    }

    #[test]
    fn a_picture_is_done_when_it_arrives_and_fails_when_it_never_does() {
        let mut p = Ptu::new(PtuModel::default(), 1.0);
        let j = p.command(5, Command::Picture, none).expect("capture");
        assert_eq!(j.capture, 5);
        p.joint_state(j.joints, false, 1.0);
        assert_eq!(p.status().1, Status::Slewing);
        assert!(p.picture_taken(5));
        assert_eq!(p.status(), (5, Status::OnTarget, ""));
        p.command(6, Command::Picture, none);
        p.joint_state(j.joints, false, 2.0);
        p.tick(2.0 + PICTURE_TIMEOUT_S + 0.1, none);
        assert_eq!(p.status().1, Status::Failed);
    }
}
