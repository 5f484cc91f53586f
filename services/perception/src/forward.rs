//! The pose forwarder's one decision (§5.5): post the base's pose on the world model's robot
//! object when it moved more than 1 cm or 0.01 rad, or a second after the last post, so the robot
//! object is current without an observation per base state.

/// Farther than this from the last post is a move [m]; turned more, [rad]; older, a post anyway [s].
const MOVED_M: f64 = 0.01;
const TURNED_RAD: f64 = 0.01;
const AT_LEAST_EVERY_S: f64 = 1.0;

/// The last pose posted and when.
#[derive(Debug, Clone, Default)]
pub struct Forwarder {
    last: Option<([f64; 3], f64)>,
}

impl Forwarder {
    /// Whether pose `pose` ([x, y, θ]) at robot time `t` is posted; it is then the last.
    pub fn post(&mut self, pose: [f64; 3], t: f64) -> bool {
        let moved = self.last.is_none_or(|(q, at)| {
            (q[0] - pose[0]).hypot(q[1] - pose[1]) > MOVED_M
                || (q[2] - pose[2]).abs() > TURNED_RAD
                || t - at >= AT_LEAST_EVERY_S
        });
        if moved {
            self.last = Some((pose, t));
        }
        moved
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pose_is_posted_when_it_moved_or_a_second_passed() {
        let mut f = Forwarder::default();
        assert!(f.post([0.0, 0.0, 0.0], 0.0), "the first is posted");
        assert!(
            !f.post([0.005, 0.0, 0.005], 0.5),
            "half a centimetre is no move"
        );
        assert!(f.post([0.02, 0.0, 0.0], 0.6), "two centimetres are");
        assert!(!f.post([0.02, 0.0, 0.0], 1.5));
        assert!(
            f.post([0.02, 0.0, 0.0], 1.6),
            "a second after the last post"
        );
        assert!(f.post([0.02, 0.0, 0.05], 1.7), "a turn");
    }
}
