//! People walking in the world, each seen by the laser as two legs (the cue of Algorithm 3).

use crate::rng::Rng;
use crate::world::{Person, RoadmapSpec};

/// Leg radius [m], their spacing either side of the walking line and the stride amplitude.
pub const LEG_RADIUS: f64 = 0.06;
const LEG_HALF_SPACING: f64 = 0.12;
const STRIDE: f64 = 0.18;
/// A person's body radius and height, as the camera and the bumper see them.
pub const BODY_RADIUS: f64 = 0.22;
pub const BODY_HEIGHT: f64 = 1.75;

/// One walker's state.
#[derive(Debug, Clone)]
pub struct Walker {
    pub spec: Person,
    pub x: f64,
    pub y: f64,
    pub heading: f64,
    pub speed: f64,
    /// Distance walked, for the gait's phase.
    walked: f64,
    /// Index of the point walked to next (path index or roadmap node).
    next: usize,
    /// Pausing at a point until this time.
    pause_until: f64,
    rng: Rng,
    done: bool,
}

/// What a [`Walker`] is at an instant (a checkpoint; who they are comes from the world file).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WalkerState {
    pub x: f64,
    pub y: f64,
    pub heading: f64,
    pub speed: f64,
    pub walked: f64,
    pub next: usize,
    pub pause_until: f64,
    pub rng: u64,
    pub done: bool,
}

impl Walker {
    pub fn checkpoint(&self) -> WalkerState {
        WalkerState {
            x: self.x,
            y: self.y,
            heading: self.heading,
            speed: self.speed,
            walked: self.walked,
            next: self.next,
            pause_until: self.pause_until,
            rng: self.rng.state(),
            done: self.done,
        }
    }

    pub fn restore(&mut self, s: &WalkerState) {
        self.x = s.x;
        self.y = s.y;
        self.heading = s.heading;
        self.speed = s.speed;
        self.walked = s.walked;
        self.next = s.next;
        self.pause_until = s.pause_until;
        self.rng = Rng::new(s.rng);
        self.done = s.done;
    }
}

impl Walker {
    pub fn new(spec: Person, roadmap: &RoadmapSpec, mut rng: Rng) -> Self {
        let (x, y, next) = if spec.random {
            let n = rng.below(roadmap.nodes.len());
            (roadmap.nodes[n][0], roadmap.nodes[n][1], n)
        } else {
            (spec.path[0][0], spec.path[0][1], 1)
        };
        Self {
            spec,
            x,
            y,
            heading: 0.0,
            speed: 0.0,
            walked: 0.0,
            next,
            pause_until: 0.0,
            rng,
            done: false,
        }
    }

    /// In the world (after `start_s`, before `leave_s`).
    pub fn present(&self, now: f64) -> bool {
        now >= self.spec.start_s && self.spec.leave_s.is_none_or(|t| now < t)
    }

    /// Walks `dt` seconds.
    pub fn step(&mut self, now: f64, dt: f64, roadmap: &RoadmapSpec) {
        self.speed = 0.0;
        if !self.present(now) || self.done || now < self.pause_until {
            return;
        }
        let target = if self.spec.random {
            roadmap.nodes[self.next]
        } else {
            self.spec.path[self.next]
        };
        let (dx, dy) = (target[0] - self.x, target[1] - self.y);
        let d = dx.hypot(dy);
        let step = self.spec.speed * dt;
        if d > 1e-9 {
            self.heading = dy.atan2(dx);
        }
        if d <= step {
            self.x = target[0];
            self.y = target[1];
            self.walked += d;
            let pause = if self.spec.random {
                None
            } else {
                self.spec.pauses.get(self.next).copied()
            };
            self.pause_until = now + pause.unwrap_or(self.spec.pause_s);
            self.advance(roadmap);
        } else {
            self.x += dx / d * step;
            self.y += dy / d * step;
            self.walked += step;
            self.speed = self.spec.speed;
        }
    }

    fn advance(&mut self, roadmap: &RoadmapSpec) {
        if self.spec.random {
            let here = self.next;
            let neighbours: Vec<usize> = roadmap
                .edges
                .iter()
                .filter_map(|e| match *e {
                    [a, b] if a == here => Some(b),
                    [a, b] if b == here => Some(a),
                    _ => None,
                })
                .collect();
            if !neighbours.is_empty() {
                self.next = neighbours[self.rng.below(neighbours.len())];
            }
        } else if self.next + 1 < self.spec.path.len() {
            self.next += 1;
        } else if self.spec.repeat {
            self.next = 0;
        } else {
            self.done = true;
        }
    }

    /// Centres of the two legs: either side of the walking line, swinging as they walk.
    pub fn legs(&self) -> [(f64, f64); 2] {
        let (c, s) = (self.heading.cos(), self.heading.sin());
        let swing = if self.speed > 0.0 {
            STRIDE * (self.walked / (2.0 * STRIDE) * std::f64::consts::PI).sin()
        } else {
            0.0
        };
        [(1.0, swing), (-1.0, -swing)].map(|(side, fwd)| {
            (
                self.x + c * fwd - s * side * LEG_HALF_SPACING,
                self.y + s * fwd + c * side * LEG_HALF_SPACING,
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A person told to stop at one point of their path stands there that long, and only there.
    #[test]
    fn pauses_hold_a_walker_at_their_points() {
        let spec: Person = toml::from_str(
            "name = \"p\"\npath = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]\nspeed = 1.0\npauses = [0.0, 5.0]\n",
        )
        .expect("person");
        let roadmap = RoadmapSpec::default();
        let mut w = Walker::new(spec, &roadmap, Rng::seeded(1));
        let mut t = 0.0;
        let mut at = Vec::new();
        while t < 8.0 {
            w.step(t, 0.1, &roadmap);
            t += 0.1;
            at.push((t, w.x));
        }
        let x_at = |when: f64| {
            at.iter()
                .find(|(t, _)| *t >= when)
                .map_or(f64::NAN, |a| a.1)
        };
        assert!((x_at(1.5) - 1.0).abs() < 1e-9, "stands at x = 1 after 1 s");
        assert!((x_at(5.5) - 1.0).abs() < 1e-9, "still there after 5 s");
        assert!(x_at(7.5) > 1.5, "walks on after the pause");
        assert!((x_at(7.9) - 2.0).abs() < 0.3);
    }
}
