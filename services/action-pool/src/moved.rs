//! "The Resource moved" (thesis §5.1, §5.2): a pool's reservation costs were estimated from where
//! its Resource was — and, since Resources form a tree rooted at the base's pose, from where the
//! Resources it is mounted on were (the PTU's costs to look at an object depend on the base's
//! pose). When any of them has moved far enough from where it was at the last notice, the costs
//! are stale: an idle pool selects again, so an Action that was unreachable from the old place
//! starts once it is reachable from the new one.
//!
//! No IO: the shell passes each published state in; [`crate::driver::Driver`] decides what the
//! pool hears.

/// A part of the robot whose pose a pool's costs depend on, by the kind of HAL that moves it:
/// the base's pose x, y [m], θ [rad]; the PTU's joints pan, tilt [rad] and zoom; an arm's tool
/// point x, y, z [m] in the world.
pub use ipc_types::resources::HalKind as Part;

/// How far a part moves before its pool hears of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MoveThresholds {
    /// The base: this far [m], or turned this much [rad].
    pub base_m: f64,
    pub base_rad: f64,
    /// The PTU: panned or tilted this much [rad], or zoomed this much.
    pub ptu_rad: f64,
    pub ptu_zoom: f64,
    /// An arm: its tool moved this far [m].
    pub arm_m: f64,
}

impl Default for MoveThresholds {
    fn default() -> Self {
        Self {
            base_m: 0.25,
            base_rad: 10f64.to_radians(),
            ptu_rad: 3f64.to_radians(),
            ptu_zoom: 0.25,
            arm_m: 0.05,
        }
    }
}

/// Where each part was at the last notice.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MoveWatch {
    pub thresholds: MoveThresholds,
    base: Option<[f64; 3]>,
    ptu: Option<[f64; 3]>,
    arm: Option<[f64; 3]>,
}

/// The smallest difference of two angles [rad].
fn angle(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    d.min(std::f64::consts::TAU - d)
}

impl MoveWatch {
    pub fn new(thresholds: MoveThresholds) -> Self {
        Self {
            thresholds,
            ..Self::default()
        }
    }

    /// `part` is at `pose` now: whether it moved past its threshold since the last notice (the
    /// first pose heard is where it starts, no move). A pose that is not finite is ignored.
    pub fn observe(&mut self, part: Part, pose: [f64; 3]) -> bool {
        if pose.iter().any(|v| !v.is_finite()) {
            return false;
        }
        let t = self.thresholds;
        let slot = match part {
            Part::Base => &mut self.base,
            Part::Ptu => &mut self.ptu,
            Part::Arm => &mut self.arm,
        };
        let Some(at) = *slot else {
            *slot = Some(pose);
            return false;
        };
        let moved = match part {
            Part::Base => {
                (at[0] - pose[0]).hypot(at[1] - pose[1]) >= t.base_m
                    || angle(at[2], pose[2]) >= t.base_rad
            }
            Part::Ptu => {
                angle(at[0], pose[0]) >= t.ptu_rad
                    || angle(at[1], pose[1]) >= t.ptu_rad
                    || (at[2] - pose[2]).abs() >= t.ptu_zoom
            }
            Part::Arm => {
                let d = (0..3).map(|i| (at[i] - pose[i]).powi(2)).sum::<f64>();
                d.sqrt() >= t.arm_m
            }
        };
        if moved {
            *slot = Some(pose);
        }
        moved
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_pose_is_where_it_starts_and_small_moves_add_up_to_a_notice() {
        let mut w = MoveWatch::default();
        assert!(!w.observe(Part::Base, [0.0, 0.0, 0.0]));
        // Creeping: 0.1 m at a time is heard once it is 0.25 m from the last notice.
        assert!(!w.observe(Part::Base, [0.1, 0.0, 0.0]));
        assert!(!w.observe(Part::Base, [0.2, 0.0, 0.0]));
        assert!(w.observe(Part::Base, [0.3, 0.0, 0.0]));
        assert!(!w.observe(Part::Base, [0.4, 0.0, 0.0]));
        // Turning on the spot counts, across ±π too.
        assert!(w.observe(Part::Base, [0.3, 0.0, 3.1]));
        assert!(!w.observe(Part::Base, [0.3, 0.0, -3.1]), "5° across ±π");
        assert!(w.observe(Part::Base, [0.3, 0.0, 1.0]));
    }

    #[test]
    fn the_ptu_is_watched_apart_from_the_base_and_nonsense_is_ignored() {
        let mut w = MoveWatch::default();
        assert!(!w.observe(Part::Ptu, [0.0, 0.0, 1.0]));
        assert!(
            !w.observe(Part::Base, [5.0, 5.0, 0.0]),
            "the base's first pose"
        );
        assert!(!w.observe(Part::Ptu, [0.04, 0.0, 1.0]));
        assert!(w.observe(Part::Ptu, [0.06, 0.0, 1.0]));
        assert!(w.observe(Part::Ptu, [0.06, 0.0, 2.0]), "zoomed");
        assert!(!w.observe(Part::Ptu, [f64::NAN, 9.0, 9.0]));
        assert!(!w.observe(Part::Ptu, [0.06, 0.0, 2.0]));
    }

    #[test]
    fn an_arms_tool_is_heard_once_it_moved_five_centimetres_in_any_direction() {
        let mut w = MoveWatch::default();
        assert!(!w.observe(Part::Arm, [1.0, 0.0, 0.8]));
        assert!(!w.observe(Part::Arm, [1.0, 0.03, 0.83]), "4.2 cm");
        assert!(w.observe(Part::Arm, [1.0, 0.0, 0.86]));
        assert!(!w.observe(Part::Base, [0.0, 0.0, 0.0]), "the base apart");
    }
}
