//! Reactive obstacle avoidance, the thesis's Algorithm 1 (§6.2.4, PanicRolloottori), with its
//! stress level and three panic reactions. A state machine: each control period gets the time,
//! the latest range scan in the robot's frame and the goal's direction, and gives a velocity.
//!
//! The four distance bands, measured from the robot's centre along the beams ahead:
//! 1. *near*: slow the linear velocity;
//! 2. *close*: steer away (to the side with more room) and slow;
//! 3. *very close*: stop and turn until the way ahead is clear, then go ahead a little;
//! 4. *very, very close*: stop, back a little, turn more than 45°.
//!
//! The stress level rises while avoiding (bands 2–4) and falls in free space; past its limit
//! one panic reaction runs, in turn: go ahead 5 s, turn a lot (to face away from the goal) and
//! go ahead 3 s, wait 10 s.
//! One addition: something passing beside the robot closer than `side_clear` steers it away and
//! slows it (the thesis's bands look ahead only; a person's leg then passes a few cm away).
//! One deviation, for safety among people: no reaction ever drives forward while something is
//! within the *very, very close* band ahead (the thesis's robot pushed chairs aside).

use std::f64::consts::PI;

/// Distances in metres from the robot's centre, speeds in m/s and rad/s, times in seconds.
#[derive(Debug, Clone, PartialEq)]
pub struct AvoidConfig {
    pub near: f64,
    pub close: f64,
    pub very_close: f64,
    pub very_very_close: f64,
    /// Beside the robot (within 90° of ahead), keep this far from things.
    pub side_clear: f64,
    /// Half-angle of the cone "ahead".
    pub ahead_half_angle: f64,
    pub max_v: f64,
    pub max_w: f64,
    /// Going ahead "a little" after band 3, backing "a little" in band 4.
    pub little: f64,
    /// Stress gained per second of avoiding, lost per second in free space; panic past `panic_at`.
    pub stress_up: f64,
    pub stress_down: f64,
    pub panic_at: f64,
}

impl Default for AvoidConfig {
    /// Rolloottori (0.42 m wide).
    fn default() -> Self {
        Self {
            near: 1.2,
            close: 0.8,
            very_close: 0.5,
            very_very_close: 0.32,
            side_clear: 0.5,
            ahead_half_angle: 35f64.to_radians(),
            max_v: 0.5,
            max_w: 1.2,
            little: 0.3,
            stress_up: 1.0,
            stress_down: 0.5,
            panic_at: 15.0,
        }
    }
}

/// A range scan in the robot's frame: beam angles (0 = ahead, positive = left) and ranges.
#[derive(Debug, Clone, Copy)]
pub struct Scan<'a> {
    pub angles: &'a [f64],
    pub ranges: &'a [f64],
}

impl Scan<'_> {
    fn min_where(&self, keep: impl Fn(f64) -> bool) -> f64 {
        self.angles
            .iter()
            .zip(self.ranges)
            .filter(|(a, r)| keep(**a) && r.is_finite())
            .map(|(_, r)| *r)
            .fold(f64::INFINITY, f64::min)
    }
}

/// What the base should do this period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Velocity {
    pub v: f64,
    pub w: f64,
}

/// Which rule is acting, for the base's state and for tests.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mode {
    /// Heading for the goal; `band` 0 = free, 1 = near (slowed), 2 = close (steering away).
    Goal { band: u8 },
    /// Band 3: turning on the spot towards `dir` (+1 left, −1 right) until the way is clear.
    TurnClear { dir: f64 },
    /// Band 3's "then go ahead a little", or a panic reaction's going ahead.
    Ahead { until: f64 },
    /// Band 4: backing a little.
    Back { until: f64, dir: f64 },
    /// Band 4 and panic 2: turning `left` radians more (positive = left).
    Turn { left: f64, then_ahead: f64 },
    /// Panic 3.
    Wait { until: f64 },
}

#[derive(Debug, Clone)]
pub struct Avoider {
    pub config: AvoidConfig,
    mode: Mode,
    stress: f64,
    panics: u64,
    panicking: bool,
    last: Option<f64>,
}

impl Avoider {
    pub fn new(config: AvoidConfig) -> Self {
        Self {
            config,
            mode: Mode::Goal { band: 0 },
            stress: 0.0,
            panics: 0,
            panicking: false,
            last: None,
        }
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }
    pub fn stress(&self) -> f64 {
        self.stress
    }
    /// A panic reaction is running (not yet back to steering for the goal or a band reaction).
    pub fn panicking(&self) -> bool {
        self.panicking
    }
    /// Panic reactions started so far.
    pub fn panics(&self) -> u64 {
        self.panics
    }

    /// One control period at time `now`: `goal` is the goal's position in the robot's frame.
    pub fn step(&mut self, now: f64, scan: Scan<'_>, goal: (f64, f64)) -> Velocity {
        let c = self.config.clone();
        let dt = self.last.map_or(0.0, |t| (now - t).max(0.0));
        self.last = Some(now);
        let ahead = scan.min_where(|a| a.abs() <= c.ahead_half_angle);
        let left = scan.min_where(|a| a > 0.0 && a < PI / 2.0);
        let right = scan.min_where(|a| a < 0.0 && a > -PI / 2.0);
        let roomier = if left >= right { 1.0 } else { -1.0 };
        let blocked = ahead < c.very_very_close;
        if ahead < c.close {
            self.stress += c.stress_up * dt;
        } else if ahead >= c.near {
            self.stress = (self.stress - c.stress_down * dt).max(0.0);
        }

        // Something beside the robot: steer away from it (`side_w`), slowly.
        let side = left.min(right);
        let side_w = if side < c.side_clear {
            let away = if left < right { -1.0 } else { 1.0 };
            let push = (c.side_clear - side) / (c.side_clear - c.very_very_close).max(1e-6);
            away * c.max_w * 0.5 * push.min(1.0)
        } else {
            0.0
        };

        // Reactions that run for a while.
        let out = self.ongoing(&c, now, dt, ahead, blocked, side_w);
        if let Some(v) = out {
            return v;
        }

        // Band 4, band 3, then steering for the goal within bands 0–2.
        self.panicking = false;
        if blocked {
            self.mode = Mode::Back {
                until: now + c.little / (c.max_v * 0.3),
                dir: roomier,
            };
            return Velocity {
                v: -c.max_v * 0.3,
                w: 0.0,
            };
        }
        if ahead < c.very_close {
            self.mode = Mode::TurnClear { dir: roomier };
            return Velocity {
                v: 0.0,
                w: roomier * c.max_w * 0.5,
            };
        }
        let band = if ahead < c.close {
            2
        } else if ahead < c.near {
            1
        } else {
            0
        };
        if self.stress > c.panic_at {
            return self.panic(now, roomier, goal.1.atan2(goal.0));
        }
        self.mode = Mode::Goal { band };
        let heading = goal.1.atan2(goal.0);
        let distance = goal.0.hypot(goal.1);
        let mut w = (1.5 * heading).clamp(-c.max_w, c.max_w);
        let mut v = (c.max_v * heading.cos().max(0.0)).min(distance);
        match band {
            1 => v *= (ahead - c.close) / (c.near - c.close) * 0.5 + 0.5,
            2 => {
                // Steering away outweighs steering for the goal, or the two balance and the
                // robot creeps at the obstacle.
                v *= 0.2 + 0.3 * (ahead - c.very_close) / (c.close - c.very_close);
                w = (0.4 * w + roomier * c.max_w * 0.6).clamp(-c.max_w, c.max_w);
            }
            _ => {}
        }
        if side_w != 0.0 {
            w = (w + side_w).clamp(-c.max_w, c.max_w);
            v *= 0.6;
        }
        Velocity { v, w }
    }

    /// The reaction under way, while it runs: going ahead, backing, turning, turning until
    /// clear, waiting. `None` when none is (or it just ended).
    fn ongoing(
        &mut self,
        c: &AvoidConfig,
        now: f64,
        dt: f64,
        ahead: f64,
        blocked: bool,
        side_w: f64,
    ) -> Option<Velocity> {
        match self.mode {
            Mode::Ahead { until } if now < until && !blocked => Some(Velocity {
                v: c.max_v * 0.5,
                w: side_w,
            }),
            Mode::Back { until, .. } if now < until => Some(Velocity {
                v: -c.max_v * 0.3,
                w: 0.0,
            }),
            Mode::Back { dir, .. } => Some(self.turn(dir * 60f64.to_radians(), 0.0, dt, now)),
            Mode::Turn { left, then_ahead } => Some(self.turn(left, then_ahead, dt, now)),
            Mode::TurnClear { dir } if ahead < c.close => Some(Velocity {
                v: 0.0,
                w: dir * c.max_w * 0.5,
            }),
            Mode::TurnClear { .. } => {
                self.mode = Mode::Ahead {
                    until: now + c.little / (c.max_v * 0.5),
                };
                Some(Velocity {
                    v: c.max_v * 0.5,
                    w: 0.0,
                })
            }
            Mode::Wait { until } if now < until => Some(Velocity { v: 0.0, w: 0.0 }),
            _ => None,
        }
    }

    /// Turns `left` radians more (at half speed), then goes ahead `then_ahead` seconds.
    fn turn(&mut self, left: f64, then_ahead: f64, dt: f64, now: f64) -> Velocity {
        let c = &self.config;
        let w = left.signum() * c.max_w * 0.5;
        let remaining = left - w * dt;
        if remaining * left.signum() <= 0.0 {
            self.mode = if then_ahead > 0.0 {
                Mode::Ahead {
                    until: now + then_ahead,
                }
            } else {
                Mode::Goal { band: 0 }
            };
            return Velocity { v: 0.0, w: 0.0 };
        }
        self.mode = Mode::Turn {
            left: remaining,
            then_ahead,
        };
        Velocity { v: 0.0, w }
    }

    /// The three panic reactions, in turn.
    /// "Turn a lot" turns to face away from the goal (`goal_bearing`, robot frame) — out of a
    /// dead end the way it came — and at least a quarter turn, towards the roomier side.
    fn panic(&mut self, now: f64, roomier: f64, goal_bearing: f64) -> Velocity {
        let mut away = goal_bearing + PI;
        if away > PI {
            away -= 2.0 * PI;
        }
        if away.abs() < PI / 2.0 {
            away = roomier * PI / 2.0;
        }
        self.stress = 0.0;
        self.panics += 1;
        self.panicking = true;
        self.mode = match self.panics % 3 {
            1 => Mode::Ahead { until: now + 5.0 },
            2 => Mode::Turn {
                left: away,
                then_ahead: 3.0,
            },
            _ => Mode::Wait { until: now + 10.0 },
        };
        Velocity { v: 0.0, w: 0.0 }
    }
}
