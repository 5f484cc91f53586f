//! The speed guard: the last word on every velocity the base commands, after Algorithm 1
//! (§6.2.4) and the final holonomic approach. Algorithm 1's bands look at the nearest range in a
//! cone ahead; a person walking in from 50° off the heading, or a chair leg beside the path, is
//! outside that cone until the robot's edge is already on it. The guard looks along the way the
//! robot is about to move instead:
//!
//! - every range point and every person the leg detector reports is a disc to keep out of the
//!   robot's swept disc: range points by `clearance`, people by `people_clearance` (the robot's
//!   configuration sets both; a service robot keeps a wider berth from people than from walls);
//! - a walking person is kept out of along where they will be within `horizon` seconds too;
//! - the free travel along the motion gives the most speed from which the base still stops
//!   short of it, after `latency` seconds of going on (v ≤ √(2·a·s));
//! - turning on the spot sweeps nothing for a round base and is never limited.
//!
//! It only ever slows or stops the robot along its motion: the thesis's reactions, the stress
//! level and the panics still decide where to go (docs/thesis-map.md, §6.2.4).

/// Distances in metres, speeds in m/s, times in seconds.
#[derive(Debug, Clone, PartialEq)]
pub struct GuardConfig {
    /// The base's own radius.
    pub radius: f64,
    /// Kept between the robot's edge and anything the laser sees.
    pub clearance: f64,
    /// Kept between the robot's edge and a person's body.
    pub people_clearance: f64,
    /// A person's body radius, around where the leg detector puts them.
    pub person_radius: f64,
    /// How far ahead a walking person's way is kept clear [s].
    pub horizon: f64,
    /// The braking the guard counts on [m/s²] (below the drive's own limit).
    pub decel: f64,
    /// Time from a range reading to the drive acting on the command after it [s].
    pub latency: f64,
}

impl GuardConfig {
    /// A base of `radius` m braking at `acc_v` m/s², keeping `people_clearance` m from people.
    pub fn new(radius: f64, acc_v: f64, people_clearance: f64) -> Self {
        Self {
            radius,
            clearance: 0.05,
            people_clearance,
            person_radius: 0.22,
            horizon: 1.0,
            decel: 0.6 * acc_v,
            latency: 0.2,
        }
    }
}

/// A person in the robot's frame: where and how fast [m, m/s].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Person {
    pub x: f64,
    pub y: f64,
    pub vx: f64,
    pub vy: f64,
}

/// Steps along the robot's way at which the swept disc is checked [m].
const STEP: f64 = 0.02;

/// Where the centre is after `s` metres along a way that starts in the unit direction `d` and
/// turns `k` radians per metre (the robot's frame at the start).
fn along(d: (f64, f64), k: f64, s: f64) -> (f64, f64) {
    let (fwd, side) = if (k * s).abs() < 1e-6 {
        (s, 0.0)
    } else {
        ((k * s).sin() / k, (1.0 - (k * s).cos()) / k)
    };
    (d.0 * fwd - d.1 * side, d.1 * fwd + d.0 * side)
}

/// How far the robot can go along its way (direction `d`, turning `k` rad/m) before its edge
/// comes within the clearance of something, looking no further than `reach`: range points
/// (robot frame) are kept `radius + clearance` away, and each of `people` (and where they will
/// be within the horizon) `radius + person_radius + people_clearance`. Something already that
/// near counts only when the way goes nearer still, so the robot can always move off.
/// A disc to keep out of: its centre, its radius and how near it is at the start.
pub type Disc = ((f64, f64), f64, f64);

pub fn free_travel(
    c: &GuardConfig,
    points: &[(f64, f64)],
    people: &[Person],
    (d, k, reach): ((f64, f64), f64, f64),
    discs: &mut Vec<Disc>,
) -> f64 {
    let keep = c.radius + c.clearance;
    let keep_person = c.radius + c.person_radius + c.people_clearance;
    let steps = 4;
    discs.clear();
    discs.extend(
        points
            .iter()
            .filter(|p| p.0.hypot(p.1) < reach + keep)
            .map(|p| (*p, keep, p.0.hypot(p.1))),
    );
    for p in people {
        for i in 0..=steps {
            let t = c.horizon * f64::from(i) / f64::from(steps);
            let at = (p.x + p.vx * t, p.y + p.vy * t);
            if at.0.hypot(at.1) < reach + keep_person {
                discs.push((at, keep_person, at.0.hypot(at.1)));
            }
        }
    }
    // Nearer than it is at the start, within its keep, is the limit.
    let mut s = 0.0;
    while s < reach {
        let next = s + STEP;
        let q = along(d, k, next);
        let hit = discs.iter().any(|(p, keep, d0)| {
            let dist = (p.0 - q.0).hypot(p.1 - q.1);
            dist < *keep && dist < *d0
        });
        if hit {
            return s;
        }
        s = next;
    }
    f64::INFINITY
}

/// The velocity `(vx, vy, w)` slowed, along its own way, to what stops short of everything on
/// it (`points`: the range scan in the robot's frame); the turn rate is left as it is (turning
/// on the spot sweeps nothing, and the way is checked again next period).
pub fn limit(
    c: &GuardConfig,
    points: &[(f64, f64)],
    people: &[Person],
    v: (f64, f64, f64),
) -> (f64, f64, f64) {
    limit_with(c, points, people, v, &mut Vec::new())
}

/// [`limit`] with a scratch buffer of the caller's (a control tick allocates nothing).
pub fn limit_with(
    c: &GuardConfig,
    points: &[(f64, f64)],
    people: &[Person],
    v: (f64, f64, f64),
    discs: &mut Vec<Disc>,
) -> (f64, f64, f64) {
    let speed = v.0.hypot(v.1);
    if speed < 1e-9 {
        return v;
    }
    let d = (v.0 / speed, v.1 / speed);
    // Beyond what stopping from this speed needs, nothing limits it.
    let reach = speed * c.latency + speed * speed / (2.0 * c.decel) + STEP;
    let s = free_travel(c, points, people, (d, v.2 / speed, reach), discs);
    if !s.is_finite() {
        return v;
    }
    // The most speed v with v·latency + v²/2a ≤ s.
    let (a, l) = (c.decel, c.latency);
    let allowed = (-a * l + ((a * l).powi(2) + 2.0 * a * s).sqrt()).max(0.0);
    if speed <= allowed {
        v
    } else {
        let f = allowed / speed;
        (v.0 * f, v.1 * f, v.2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config() -> GuardConfig {
        GuardConfig::new(0.21, 1.0, 0.3)
    }

    #[test]
    fn nothing_in_the_way_leaves_the_velocity_alone() {
        let c = config();
        assert_eq!(
            limit(&c, &[(3.0, 0.0)], &[], (0.5, 0.0, 0.0)),
            (0.5, 0.0, 0.0)
        );
        // Beside the path, beyond the robot's edge and the clearance.
        assert_eq!(
            limit(&c, &[(0.6, 0.3)], &[], (0.5, 0.0, 0.0)),
            (0.5, 0.0, 0.0)
        );
        // Turning on the spot sweeps nothing.
        assert_eq!(
            limit(&c, &[(0.22, 0.0)], &[], (0.0, 0.0, 1.0)),
            (0.0, 0.0, 1.0)
        );
    }

    /// Whether the robot stops within `travel` from speed `v`: what the guard promises.
    fn stops_within(c: &GuardConfig, v: f64, travel: f64) -> bool {
        v * c.latency + v * v / (2.0 * c.decel) <= travel + STEP
    }

    #[test]
    fn a_leg_off_the_cone_ahead_slows_a_robot_turning_onto_it() {
        // 61° left, 0.31 m away: outside Algorithm 1's ±35° cone, and a straight way passes
        // it by; turning left onto it (as in the contacts of experiment 6) does not.
        let c = config();
        let leg = [(0.15, 0.27)];
        assert_eq!(limit(&c, &leg, &[], (0.3, 0.0, 0.0)), (0.3, 0.0, 0.0));
        let (v, _, w) = limit(&c, &leg, &[], (0.3, 0.0, 0.6));
        assert!(v < 0.3, "{v}");
        let travel = free_travel(&c, &leg, &[], ((1.0, 0.0), 0.6 / v, 1.0), &mut Vec::new());
        assert!(stops_within(&c, v, travel), "{v} in {travel}");
        assert_eq!(w, 0.6, "it may still turn");
        // Backing off from it is never limited.
        assert_eq!(limit(&c, &leg, &[], (-0.15, 0.0, 0.0)), (-0.15, 0.0, 0.0));
    }

    #[test]
    fn the_speed_falls_with_the_free_travel_and_stops_short_of_the_clearance() {
        let c = config();
        let at = |x: f64| limit(&c, &[(x, 0.0)], &[], (0.5, 0.0, 0.0)).0;
        let (near, mid, far) = (at(0.35), at(0.45), at(0.55));
        assert!(near < mid && mid < far, "{near} {mid} {far}");
        // From the speed it allows the robot stops before the clearance.
        assert!(stops_within(&c, mid, 0.45 - (c.radius + c.clearance)));
        // Already within the clearance of a wall: moving along it or away is allowed.
        assert_eq!(
            limit(&c, &[(0.0, 0.24)], &[], (0.3, 0.0, 0.0)),
            (0.3, 0.0, 0.0)
        );
    }

    #[test]
    fn people_get_their_wider_clearance_and_are_kept_out_of_along_their_walk() {
        let c = config();
        // 0.7 m ahead and 0.5 m to the left: a wall point there does not slow the robot, but a
        // person's body and clearance reach over its way.
        let still = Person {
            x: 0.7,
            y: 0.5,
            vx: 0.0,
            vy: 0.0,
        };
        assert_eq!(limit(&c, &[(0.7, 0.5)], &[], (0.5, 0.0, 0.0)).0, 0.5);
        let slowed = limit(&c, &[], &[still], (0.5, 0.0, 0.0)).0;
        assert!(slowed < 0.5, "{slowed}");
        // Someone 1.6 m to the left, walking across the robot's way at 1 m/s: kept out of
        // where they will be; walking away, not.
        let crossing = Person {
            x: 0.6,
            y: 1.6,
            vx: 0.0,
            vy: -1.0,
        };
        let leaving = Person {
            vy: 1.0,
            ..crossing
        };
        assert_eq!(limit(&c, &[], &[leaving], (0.5, 0.0, 0.0)).0, 0.5);
        assert!(limit(&c, &[], &[crossing], (0.5, 0.0, 0.0)).0 < 0.5);
    }

    #[test]
    fn an_omni_base_is_limited_along_its_own_direction() {
        let c = config();
        // Something 0.3 m to the left: driving sideways towards it is slowed to what stops in
        // the 4 cm left, away is not.
        let towards = limit(&c, &[(0.0, 0.3)], &[], (0.0, 0.4, 0.0));
        assert!(
            towards.1 < 0.4 && stops_within(&c, towards.1, 0.04),
            "{towards:?}"
        );
        assert_eq!(towards.0, 0.0);
        assert_eq!(
            limit(&c, &[(0.0, 0.3)], &[], (0.0, -0.4, 0.0)),
            (0.0, -0.4, 0.0)
        );
    }
}
