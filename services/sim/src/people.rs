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

/// The robot as people see it: where it is and how big.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Robot {
    pub x: f64,
    pub y: f64,
    pub radius: f64,
}

/// How far ahead a walker notices the robot in their way [m], the gap they leave when passing
/// it [m], and how far aside of their way they turn to pass [rad].
const NOTICE: f64 = 2.0;
const PASSING_GAP: f64 = 0.5;
const SIDESTEP: f64 = 0.9;

/// People are not blind: a walker whose way to their next point (`to_go` ahead) runs into the
/// robot steps aside to pass it (to the side the robot is not on; to the right when it is dead
/// ahead), slowing as they come near, and straight aside when it is right in front of them. Returns
/// the heading to walk and the share of their pace, or `None` when the robot is not in their way
/// (a robot beyond their point is not). The scripted path and its pauses are kept: past the
/// robot, the walker heads for their next point again.
fn give_way(at: (f64, f64), heading: f64, to_go: f64, r: Robot) -> Option<(f64, f64)> {
    let (c, s) = (heading.cos(), heading.sin());
    let (rx, ry) = (r.x - at.0, r.y - at.1);
    let ahead = rx * c + ry * s;
    let left = -rx * s + ry * c;
    let touching = r.radius + BODY_RADIUS;
    let wide = touching + PASSING_GAP;
    if ahead <= 0.0 || ahead > NOTICE + touching || ahead - touching > to_go || left.abs() >= wide {
        return None;
    }
    let gap = rx.hypot(ry) - touching;
    let side = if left > 0.0 { -1.0 } else { 1.0 };
    // Right in front of them they step straight aside (which only takes them further from it:
    // a robot that waits for them to pass is never waited for in turn), else on at an angle.
    let (turn, pace) = if gap < 0.15 {
        (std::f64::consts::FRAC_PI_2, 0.3)
    } else {
        (SIDESTEP, ((gap / 0.6) + 0.3).clamp(0.3, 1.0))
    };
    Some((heading + side * turn, pace))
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

    /// Walks `dt` seconds, giving way to the robot (a disc at `robot`): see [`give_way`].
    pub fn step(&mut self, now: f64, dt: f64, roadmap: &RoadmapSpec, robot: Option<Robot>) {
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
        let mut step = self.spec.speed * dt;
        if d > 1e-9 {
            self.heading = dy.atan2(dx);
        }
        // The robot stands on their point or so near it that they cannot stand there with a gap:
        // near it is as far as they go, and they go on from there (else they would walk round
        // it for as long as it stays).
        let occupied = robot.is_some_and(|r| {
            let touching = r.radius + BODY_RADIUS;
            (r.x - target[0]).hypot(r.y - target[1]) < touching + PASSING_GAP + 0.1
                && (r.x - self.x).hypot(r.y - self.y) < touching + PASSING_GAP + 0.2
        });
        let way = robot
            .filter(|_| d > step && !occupied)
            .and_then(|r| give_way((self.x, self.y), self.heading, d, r));
        if let Some((heading, pace)) = way {
            self.heading = heading;
            step *= pace;
        }
        if let Some((_, pace)) = way {
            let (c, s) = (self.heading.cos(), self.heading.sin());
            self.x += c * step;
            self.y += s * step;
            self.walked += step;
            self.speed = self.spec.speed * pace;
        } else if d <= step || occupied {
            if !occupied {
                self.x = target[0];
                self.y = target[1];
                self.walked += d;
            }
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

    /// Walks `w` for `seconds` past a robot standing at `robot`; the least gap between a leg's
    /// edge and the robot's edge, and where the walker ends.
    fn walk_past(mut w: Walker, robot: Robot, seconds: f64) -> (f64, (f64, f64)) {
        let roadmap = RoadmapSpec::default();
        let mut least = f64::INFINITY;
        let mut t = 0.0;
        while t < seconds {
            w.step(t, 0.05, &roadmap, Some(robot));
            for l in w.legs() {
                let gap = (l.0 - robot.x).hypot(l.1 - robot.y) - robot.radius - LEG_RADIUS;
                least = least.min(gap);
            }
            t += 0.05;
        }
        (least, (w.x, w.y))
    }

    fn walker(path: &str) -> Walker {
        let spec: Person =
            toml::from_str(&format!("name = \"p\"\npath = {path}\nspeed = 0.5\n")).expect("person");
        Walker::new(spec, &RoadmapSpec::default(), Rng::seeded(1))
    }

    #[test]
    fn a_walker_passes_a_robot_in_their_way_and_goes_on_to_their_point() {
        let robot = Robot {
            x: 2.0,
            y: 0.0,
            radius: 0.21,
        };
        // Dead ahead, and a little to either side of the way.
        for y in [0.0, 0.15, -0.15] {
            let (least, end) = walk_past(
                walker("[[0.0, 0.0], [4.0, 0.0]]"),
                Robot { y, ..robot },
                14.0,
            );
            assert!(
                least > 0.05,
                "a leg came within {least:.3} m of the robot at y = {y}"
            );
            assert!(
                (end.0 - 4.0).abs() < 0.05 && end.1.abs() < 0.05,
                "ended at {end:?}"
            );
        }
        // Not in the way: the walk is the scripted one, straight; nor is a robot 1.2 m beyond
        // the walker's point.
        let (_, end) = walk_past(
            walker("[[0.0, 0.0], [4.0, 0.0]]"),
            Robot { y: 1.0, ..robot },
            9.0,
        );
        assert_eq!(end, (4.0, 0.0));
        let (_, end) = walk_past(walker("[[0.0, 0.0], [0.8, 0.0]]"), robot, 9.0);
        assert_eq!(end, (0.8, 0.0));
        // A point too near the robot to stand at with a gap: they stop short of it.
        let (least, end) = walk_past(walker("[[0.0, 0.0], [1.4, 0.0]]"), robot, 9.0);
        assert!(
            least > 0.2 && end.0 < 1.4,
            "ended at {end:?}, {least:.3} m from it"
        );
        // The robot standing on their point: they stop short of it and go on to the next.
        let (least, end) = walk_past(walker("[[0.0, 0.0], [2.1, 0.0], [2.1, 3.0]]"), robot, 20.0);
        assert!(least > 0.05, "came within {least:.3} m");
        assert!(
            (end.0 - 2.1).abs() < 0.05 && (end.1 - 3.0).abs() < 0.05,
            "ended at {end:?}"
        );
    }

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
            w.step(t, 0.1, &roadmap, None);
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
