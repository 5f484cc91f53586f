//! The robots' bodies (thesis §6.1): Rolloottori's differential drive and MARY's omni-directional
//! base, with speed and acceleration limits, a drive watchdog, a bumper and noisy odometry.

pub use world_and_bodies::models::{BodyModel, Drive, wrap};

use crate::people::Walker;
use crate::rng::Rng;
use crate::scene::{Hit, Scene};

/// Velocity in the robot frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist {
    pub vx: f64,
    pub vy: f64,
    pub w: f64,
}

#[derive(Debug, Clone)]
pub struct Body {
    pub model: BodyModel,
    /// Ground truth x, y, θ.
    pub pose: [f64; 3],
    pub velocity: Twist,
    command: Twist,
    command_at: f64,
    /// The odometry's error (x, y, θ), an Ornstein–Uhlenbeck process: bounded, correlated in time.
    error: [f64; 3],
    rng: Rng,
    pub bumper: bool,
    /// Touches that began, against walls and against anything else.
    pub wall_contacts: u32,
    pub other_contacts: u32,
    touching: (bool, bool),
}

/// What a [`Body`] is at an instant (a checkpoint; the model comes from the world file).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BodyState {
    pub pose: [f64; 3],
    pub velocity: [f64; 3],
    pub command: [f64; 3],
    pub command_at: f64,
    pub error: [f64; 3],
    pub rng: u64,
    pub bumper: bool,
    pub wall_contacts: u32,
    pub other_contacts: u32,
    pub touching: (bool, bool),
}

impl Body {
    pub fn checkpoint(&self) -> BodyState {
        let t = |t: &Twist| [t.vx, t.vy, t.w];
        BodyState {
            pose: self.pose,
            velocity: t(&self.velocity),
            command: t(&self.command),
            command_at: self.command_at,
            error: self.error,
            rng: self.rng.state(),
            bumper: self.bumper,
            wall_contacts: self.wall_contacts,
            other_contacts: self.other_contacts,
            touching: self.touching,
        }
    }

    pub fn restore(&mut self, s: &BodyState) {
        let t = |v: [f64; 3]| Twist {
            vx: v[0],
            vy: v[1],
            w: v[2],
        };
        self.pose = s.pose;
        self.velocity = t(s.velocity);
        self.command = t(s.command);
        self.command_at = s.command_at;
        self.error = s.error;
        self.rng = Rng::new(s.rng);
        self.bumper = s.bumper;
        self.wall_contacts = s.wall_contacts;
        self.other_contacts = s.other_contacts;
        self.touching = s.touching;
    }
}

/// Correlation time of the odometry error [s].
const ERROR_TAU: f64 = 5.0;

fn approach(from: f64, to: f64, max_step: f64) -> f64 {
    from + (to - from).clamp(-max_step, max_step)
}

impl Body {
    pub fn new(model: BodyModel, start: [f64; 3], rng: Rng) -> Self {
        Self {
            model,
            pose: start,
            velocity: Twist::default(),
            command: Twist::default(),
            command_at: f64::NEG_INFINITY,
            error: [0.0; 3],
            rng,
            bumper: false,
            wall_contacts: 0,
            other_contacts: 0,
            touching: (false, false),
        }
    }

    /// A velocity command from the HAL, clamped to the drive's limits.
    pub fn command(&mut self, now: f64, t: Twist) {
        let m = &self.model;
        self.command = Twist {
            vx: t.vx.clamp(-m.max_v, m.max_v),
            vy: match m.drive {
                Drive::Differential => 0.0,
                Drive::Omni => t.vy.clamp(-m.max_v, m.max_v),
            },
            w: t.w.clamp(-m.max_w, m.max_w),
        };
        self.command_at = now;
    }

    /// Moves `dt` seconds: accelerates towards the command, refuses a move into contact. Returns
    /// the object or person a touch that began now is with.
    pub fn step(&mut self, now: f64, dt: f64, scene: &Scene, people: &[Walker]) -> Option<Hit> {
        let m = &self.model;
        let target = if now - self.command_at > m.watchdog_s {
            Twist::default()
        } else {
            self.command
        };
        let v = Twist {
            vx: approach(self.velocity.vx, target.vx, m.acc_v * dt),
            vy: approach(self.velocity.vy, target.vy, m.acc_v * dt),
            w: approach(self.velocity.w, target.w, m.acc_w * dt),
        };
        let [x, y, th] = self.pose;
        let mid = th + v.w * dt / 2.0;
        let next = [
            x + (v.vx * mid.cos() - v.vy * mid.sin()) * dt,
            y + (v.vx * mid.sin() + v.vy * mid.cos()) * dt,
            wrap(th + v.w * dt),
        ];
        let (now_wall, now_other) = scene.touches((x, y), m.radius, people, now);
        let (next_wall, next_other) = scene.touches((next[0], next[1]), m.radius, people, now);
        let now_touch = (now_wall, now_other.is_some());
        let next_touch = (next_wall, next_other.is_some());
        let blocked = (next_touch.0 || next_touch.1) && !(now_touch.0 || now_touch.1);
        if blocked {
            self.velocity = Twist::default();
        } else {
            self.pose = next;
            self.velocity = v;
        }
        // A touch ends only once the body is 2 cm clear, so pressing on counts once.
        let here = (self.pose[0], self.pose[1]);
        let near = scene.contacts(here, m.radius + 0.02, people, now);
        let touch = if blocked {
            next_touch
        } else {
            (
                now_touch.0 || near.0 && self.touching.0,
                now_touch.1 || near.1 && self.touching.1,
            )
        };
        if touch.0 && !self.touching.0 {
            self.wall_contacts += 1;
        }
        let began = touch.1 && !self.touching.1;
        if began {
            self.other_contacts += 1;
        }
        self.touching = touch;
        self.bumper = touch.0 || touch.1;
        self.drift(dt);
        if began {
            // With what: the one met, or (pressing on) the one still there.
            next_other.or(now_other).or_else(|| {
                let here = (self.pose[0], self.pose[1]);
                scene.touches(here, self.model.radius + 0.02, people, now).1
            })
        } else {
            None
        }
    }

    fn drift(&mut self, dt: f64) {
        let moving = self.velocity.vx.abs() + self.velocity.vy.abs() + self.velocity.w.abs() > 1e-6;
        if !moving {
            return;
        }
        let (sp, sh) = self.model.odometry_sigma;
        let k = (2.0 * dt / ERROR_TAU).sqrt();
        for (i, s) in [sp, sp, sh].into_iter().enumerate() {
            self.error[i] += -self.error[i] * dt / ERROR_TAU + s * k * self.rng.gaussian();
        }
    }

    /// The pose odometry reports, and its covariance's diagonal.
    pub fn odometry(&self) -> ([f64; 3], [f64; 3]) {
        let (sp, sh) = self.model.odometry_sigma;
        (
            [
                self.pose[0] + self.error[0],
                self.pose[1] + self.error[1],
                wrap(self.pose[2] + self.error[2]),
            ],
            [sp * sp, sp * sp, sh * sh],
        )
    }
}
