//! The simulated arm (MARY's, world-and-bodies' `arm`): each joint moves towards its target at no
//! more than its top speed and stops at its limits — what a position-controlled manipulator does
//! behind its joint servos.

use world_and_bodies::arm::{ArmModel, JOINTS};

#[derive(Debug, Clone, PartialEq)]
pub struct ArmJoints {
    pub model: ArmModel,
    pub now: [f64; JOINTS],
    pub target: [f64; JOINTS],
}

impl ArmJoints {
    /// At rest, straight up.
    pub fn new(model: ArmModel) -> Self {
        Self {
            model,
            now: [0.0; JOINTS],
            target: [0.0; JOINTS],
        }
    }

    /// Joints to move to; out-of-range ones stop at their limits, non-finite ones are ignored.
    pub fn command(&mut self, target: [f64; JOINTS]) {
        if target.iter().all(|v| v.is_finite()) {
            self.target = self.model.clamp(target);
        }
    }

    pub fn moving(&self) -> bool {
        (self.now.iter().zip(&self.target)).any(|(a, b)| (a - b).abs() > 1e-9)
    }

    pub fn step(&mut self, dt: f64) {
        for i in 0..JOINTS {
            let step = self.model.speeds[i] * dt;
            let d = self.target[i] - self.now[i];
            self.now[i] += d.clamp(-step, step);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_joint_moves_at_its_top_speed_and_stops_at_its_limit() {
        let mut a = ArmJoints::new(ArmModel::pa10());
        a.command([1.0, 5.0, 0.0, 0.0, 0.0, 0.0, 0.5]);
        assert!(a.moving());
        a.step(0.5);
        let s1 = a.model.speeds[0] * 0.5;
        assert!((a.now[0] - s1).abs() < 1e-12, "S1 at its speed");
        assert!((a.now[6] - 0.5).abs() < 1e-12, "W2 is fast: there");
        for _ in 0..100 {
            a.step(0.05);
        }
        assert!(!a.moving());
        assert!(
            (a.now[1] - a.model.limits[1].1).abs() < 1e-12,
            "S2 at its limit"
        );
        a.command([f64::NAN; JOINTS]);
        assert!(!a.moving(), "nonsense is ignored");
    }
}
