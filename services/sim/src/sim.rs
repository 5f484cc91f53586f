//! One simulated robot in its world, stepped at a fixed simulated period. No IO: the process shell
//! feeds it commands and publishes what it senses.

use crate::arm::ArmJoints;
use crate::body::{Body, BodyModel, Twist};
use crate::camera::{Joints, PtuModel, View, render};
use crate::people::{Robot, Walker};
use crate::rng::Rng;
use crate::scene::{Hit, PeopleAs, Scene};
use crate::world::World;

/// A Hokuyo URG-04LX: 240°, 682 beams, 5.6 m, 10 Hz, ±10 mm.
#[derive(Debug, Clone, PartialEq)]
pub struct LaserModel {
    pub beams: usize,
    pub fov: f64,
    pub range_min: f64,
    pub range_max: f64,
    pub period: f64,
    pub sigma: f64,
}

impl Default for LaserModel {
    fn default() -> Self {
        Self {
            beams: ipc_types::sim::LASER_BEAMS,
            fov: 240f64.to_radians(),
            range_min: 0.02,
            range_max: 5.6,
            period: 0.1,
            sigma: 0.01,
        }
    }
}

impl LaserModel {
    pub fn angle_min(&self) -> f64 {
        -self.fov / 2.0
    }
    pub fn increment(&self) -> f64 {
        self.fov / (self.beams - 1) as f64
    }
}

/// What became due in a step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Due {
    pub laser: bool,
    /// A picture asked with this id can be taken now (the joints reached their target).
    pub capture: Option<u64>,
}

#[derive(Debug)]
pub struct Sim {
    pub world: World,
    scene: Scene,
    pub body: Body,
    pub people: Vec<Walker>,
    pub joints: Joints,
    /// The arm's joints, on a body that has one (MARY).
    pub arm: Option<ArmJoints>,
    pub laser: LaserModel,
    /// Simulated seconds since the start.
    pub now: f64,
    pub dt: f64,
    pub steps: u64,
    pub seed: u64,
    laser_rng: Rng,
    next_laser: f64,
    capture: Option<u64>,
    /// The last touch of something that is not a wall.
    pub last_contact: Option<Contact>,
}

/// A touch of a person or an object (not a wall).
#[derive(Debug, Clone, PartialEq)]
pub struct Contact {
    pub t: f64,
    /// `person` or `object`.
    pub kind: &'static str,
    pub with: String,
    pub robot_at: [f64; 2],
    pub robot_speed: f64,
}

/// Everything of a running simulation that changes, at one instant: written now and then by the
/// process, so that a restarted simulator goes on with the world where it was (robot pose, people,
/// clock) as real hardware does when its driver restarts. The world file, the body model and the
/// seed give the rest.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SimState {
    /// The world's name and the seed it ran with: a checkpoint of another world is not taken.
    pub world: String,
    pub seed: u64,
    pub now: f64,
    pub steps: u64,
    pub body: crate::body::BodyState,
    pub people: Vec<crate::people::WalkerState>,
    pub joints: [f64; 3],
    pub joints_target: [f64; 3],
    /// The arm's joints and their targets, on a body that has one.
    pub arm: Option<(Vec<f64>, Vec<f64>)>,
    pub laser_rng: u64,
    pub next_laser: f64,
    pub capture: Option<u64>,
}

/// Why a checkpoint cannot be taken up.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RestoreError {
    #[error(
        "the checkpoint is of world `{0}` with seed {1}, this simulation is `{2}` with seed {3}"
    )]
    OtherWorld(String, u64, String, u64),
    #[error("the checkpoint has {0} people, the world {1}")]
    People(usize, usize),
}

impl Sim {
    /// The simulation's state now.
    pub fn checkpoint(&self) -> SimState {
        SimState {
            world: self.world.name.clone(),
            seed: self.seed,
            now: self.now,
            steps: self.steps,
            body: self.body.checkpoint(),
            people: self.people.iter().map(|p| p.checkpoint()).collect(),
            joints: self.joints.now,
            joints_target: self.joints.target,
            arm: (self.arm.as_ref()).map(|a| (a.now.to_vec(), a.target.to_vec())),
            laser_rng: self.laser_rng.state(),
            next_laser: self.next_laser,
            capture: self.capture,
        }
    }

    /// Goes on from `s`, which must be of this world and seed; the clock then reads at least
    /// `not_before` (time went on while the simulator was down).
    pub fn restore(&mut self, s: &SimState, not_before: f64) -> Result<(), RestoreError> {
        if s.world != self.world.name || s.seed != self.seed {
            return Err(RestoreError::OtherWorld(
                s.world.clone(),
                s.seed,
                self.world.name.clone(),
                self.seed,
            ));
        }
        if s.people.len() != self.people.len() {
            return Err(RestoreError::People(s.people.len(), self.people.len()));
        }
        self.body.restore(&s.body);
        for (p, st) in self.people.iter_mut().zip(&s.people) {
            p.restore(st);
        }
        self.joints.now = s.joints;
        self.joints.target = s.joints_target;
        if let (Some(a), Some((now, target))) = (&mut self.arm, &s.arm) {
            let copy = |into: &mut [f64], from: &[f64]| {
                (into.iter_mut().zip(from)).for_each(|(i, f)| *i = *f);
            };
            copy(&mut a.now, now);
            copy(&mut a.target, target);
        }
        self.laser_rng = Rng::new(s.laser_rng);
        self.capture = s.capture;
        let skipped = (not_before - s.now).max(0.0);
        self.now = s.now + skipped;
        self.steps = s.steps + (skipped / self.dt).round() as u64;
        self.next_laser = s.next_laser + skipped;
        Ok(())
    }

    pub fn new(world: World, model: BodyModel, seed: u64, dt: f64) -> Self {
        let mut rng = Rng::seeded(seed);
        let scene = Scene::new(&world);
        let people = world
            .people
            .iter()
            .enumerate()
            .map(|(i, p)| Walker::new(p.clone(), &world.roadmap, rng.fork(i as u64 + 1)))
            .collect();
        let arm = world_and_bodies::arm::ArmModel::by_name(model.name).map(ArmJoints::new);
        let body = Body::new(model, world.start, rng.fork(1000));
        Self {
            world,
            scene,
            body,
            people,
            joints: Joints::new(PtuModel::default()),
            arm,
            laser: LaserModel::default(),
            now: 0.0,
            dt,
            steps: 0,
            seed,
            laser_rng: rng.fork(2000),
            next_laser: 0.0,
            capture: None,
            last_contact: None,
        }
    }

    pub fn drive(&mut self, t: Twist) {
        self.body.command(self.now, t);
    }

    /// Joints to slew to, and a picture to take once there (`capture` ≠ 0).
    pub fn ptu(&mut self, joints: [f64; 3], capture: u64) {
        self.joints.command(joints);
        if capture != 0 {
            self.capture = Some(capture);
        }
    }

    /// Joints for the arm to move to (nothing on a body without one).
    pub fn arm(&mut self, joints: [f64; world_and_bodies::arm::JOINTS]) {
        if let Some(a) = &mut self.arm {
            a.command(joints);
        }
    }

    /// Advances one period.
    pub fn step(&mut self) -> Due {
        let dt = self.dt;
        let robot = Robot {
            x: self.body.pose[0],
            y: self.body.pose[1],
            radius: self.body.model.radius,
        };
        for p in &mut self.people {
            p.step(self.now, dt, &self.world.roadmap, Some(robot));
        }
        if let Some(hit) = self.body.step(self.now, dt, &self.scene, &self.people) {
            self.report_contact(hit);
        }
        self.joints.step(dt);
        if let Some(a) = &mut self.arm {
            a.step(dt);
        }
        self.now += dt;
        self.steps += 1;
        let mut due = Due::default();
        if self.now + 1e-9 >= self.next_laser {
            self.next_laser += self.laser.period;
            due.laser = true;
        }
        if !self.joints.moving() {
            due.capture = self.capture.take();
        }
        due
    }

    /// Says what the robot touched (not a wall), where, and how fast each was moving: a service
    /// robot must not bump into people or furniture, so each one is worth finding in the log.
    fn report_contact(&mut self, hit: Hit) {
        let [x, y, th] = self.body.pose;
        let v = self.body.velocity;
        let speed = v.vx.hypot(v.vy);
        let (kind, with, detail) = match hit {
            Hit::Person { index } => {
                self.people
                    .get(index)
                    .map_or(("person", String::new(), String::new()), |p| {
                        (
                            "person",
                            p.spec.name.clone(),
                            format!(
                                " at ({:.2}, {:.2}) walking {:.2} m/s heading {:.2} rad",
                                p.x, p.y, p.speed, p.heading
                            ),
                        )
                    })
            }
            Hit::Object { index } => (
                "object",
                self.world
                    .objects
                    .get(index)
                    .map_or(String::new(), |o| o.name.clone()),
                String::new(),
            ),
            Hit::Wall => ("wall", String::new(), String::new()),
        };
        tracing::warn!(
            "contact at t = {:.2} s with {kind} `{with}`{detail}; robot at ({x:.2}, {y:.2}) heading {th:.2} rad, driving {speed:.2} m/s, {:.2} rad/s",
            self.now,
            v.w,
        );
        self.last_contact = Some(Contact {
            t: self.now,
            kind,
            with,
            robot_at: [x, y],
            robot_speed: speed,
        });
    }

    /// One scan from the true pose into `ranges` (beams counter-clockwise from the right).
    pub fn scan(&mut self, ranges: &mut [f32]) {
        let [x, y, th] = self.body.pose;
        let l = &self.laser;
        for (i, r) in ranges.iter_mut().enumerate().take(l.beams) {
            let a = th + l.angle_min() + l.increment() * i as f64;
            let hit = self
                .scene
                .cast(
                    (x, y),
                    (a.cos(), a.sin()),
                    l.range_max,
                    &self.people,
                    self.now,
                    PeopleAs::Legs,
                )
                .map(|(t, _)| t);
            *r = match hit {
                Some(t) => {
                    (t + l.sigma * self.laser_rng.gaussian()).clamp(l.range_min, l.range_max) as f32
                }
                None => l.range_max as f32,
            };
        }
    }

    /// What the camera sees now, `width × height` RGB8 into `out`; returns the view it used.
    pub fn picture(&self, width: u32, height: u32, out: &mut [u8]) -> View {
        let v = View {
            robot: self.body.pose,
            height: self.body.model.camera_height,
            pan: self.joints.now[0],
            tilt: self.joints.now[1],
            hfov: self.joints.model.hfov(self.joints.now[2]),
            width,
            height_px: height,
        };
        render(&self.world, &self.scene, &self.people, self.now, &v, out);
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn corridor() -> World {
        World::parse(
            r#"
name = "corridor"
start = [1.0, 1.0, 0.0]
[[wall]]
points = [[0.0, 0.0], [10.0, 0.0], [10.0, 2.0], [0.0, 2.0], [0.0, 0.0]]
[[segment]]
name = "end"
from = [10.0, 0.0]
to = [10.0, 2.0]
bottom = 0.5
top = 1.7
seed = 5
[[person]]
name = "p"
path = [[5.0, 1.0], [5.0, 1.5]]
"#,
            Path::new("corridor.toml"),
        )
        .expect("valid")
    }

    #[test]
    fn the_laser_sees_the_far_wall_and_a_persons_two_legs() {
        let mut sim = Sim::new(corridor(), BodyModel::rolloottori(), 1, 0.02);
        sim.step();
        let mut r = vec![0f32; sim.laser.beams];
        sim.scan(&mut r);
        let mid = sim.laser.beams / 2;
        // Straight ahead: the person's legs at 4 m (minus leg radius), not the wall at 9 m.
        assert!(
            (r[mid] - 3.94).abs() < 0.1 || (3.7..4.0).contains(&r[mid]),
            "{}",
            r[mid]
        );
        // Side beams reach the corridor walls at 1 m.
        let left = mid + (90f64.to_radians() / sim.laser.increment()) as usize;
        assert!((r[left] - 1.0).abs() < 0.05, "{}", r[left]);
    }

    #[test]
    fn the_same_seed_gives_the_same_run_and_another_seed_another() {
        let run = |seed| {
            let mut sim = Sim::new(corridor(), BodyModel::rolloottori(), seed, 0.02);
            let mut r = vec![0f32; sim.laser.beams];
            for _ in 0..50 {
                sim.drive(Twist {
                    vx: 0.3,
                    vy: 0.0,
                    w: 0.1,
                });
                sim.step();
            }
            sim.scan(&mut r);
            (sim.body.odometry().0, r)
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
    }

    #[test]
    fn the_body_stops_at_a_wall_and_counts_the_touch() {
        let mut sim = Sim::new(corridor(), BodyModel::rolloottori(), 1, 0.02);
        sim.body.pose = [1.0, 1.0, std::f64::consts::FRAC_PI_2];
        for _ in 0..200 {
            sim.drive(Twist {
                vx: 0.5,
                vy: 0.0,
                w: 0.0,
            });
            sim.step();
        }
        assert!(sim.body.pose[1] < 2.0 - 0.2, "{:?}", sim.body.pose);
        assert_eq!(sim.body.wall_contacts, 1);
        assert!(sim.body.bumper);
    }

    #[test]
    fn the_drive_stops_when_commands_stop() {
        let mut sim = Sim::new(corridor(), BodyModel::rolloottori(), 1, 0.02);
        sim.drive(Twist {
            vx: 0.3,
            vy: 0.0,
            w: 0.0,
        });
        for _ in 0..150 {
            sim.step();
        }
        assert_eq!(sim.body.velocity.vx, 0.0);
    }

    #[test]
    fn the_camera_sees_the_segment_texture_ahead() {
        let mut world = corridor();
        world.people.clear();
        let mut sim = Sim::new(world, BodyModel::rolloottori(), 1, 0.02);
        let (w, h) = (64u32, 48u32);
        let mut img = vec![0u8; (w * h * 3) as usize];
        sim.ptu([0.0, 0.0, 4.0], 0);
        for _ in 0..100 {
            sim.step();
        }
        sim.picture(w, h, &mut img);
        // The image centre looks at (10, 1) at the camera's height, 0.65 m above the bottom.
        let s = sim.world.segment("end").expect("segment");
        let truth = s
            .texture(1.0, sim.body.model.camera_height - 0.5)
            .expect("inside");
        let c = ((h / 2 * w + w / 2) * 3) as usize;
        let near = |a: u8, b: u8| a.abs_diff(b) <= 1;
        // A pixel beside the centre may fall in the next cell; one of the four centre pixels matches.
        let any = [c, c - 3, c - (w * 3) as usize, c - (w * 3) as usize - 3]
            .iter()
            .any(|&i| (0..3).all(|k| near(img[i + k], truth[k])));
        assert!(any, "centre {:?} truth {truth:?}", &img[c..c + 3]);
    }
}
