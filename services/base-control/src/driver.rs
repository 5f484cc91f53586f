//! The base HAL's boundary to the drive (thesis §6.2.3): what the controller needs from the
//! hardware each period and the one thing it sends. The process runs it on the simulator's topics
//! (`sim/body`, `sim/laser`, `sim/clock` in, `sim/drive` out); a hardware driver — motor
//! controller, laser, odometry — implements the same trait behind a cargo feature, and nothing
//! above base-control knows which one runs.

use crate::control::{Controller, Twist};

/// What the drive reported since the last period, besides what it gave the controller.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sensed {
    /// Velocity the wheels achieved, robot frame.
    pub velocity: Twist,
    pub bumper: bool,
    /// The robot's clock (the simulator's, which may run faster than the wall clock); `None` to
    /// use the computer's own.
    pub now: Option<f64>,
}

pub trait BaseDriver {
    /// Gives the controller the latest odometry pose and range scan; returns the rest.
    fn sense(&mut self, ctl: &mut Controller) -> anyhow::Result<Sensed>;
    /// Commands a velocity; the drive applies its own limits.
    fn drive(&mut self, now: f64, v: Twist) -> anyhow::Result<()>;
}
