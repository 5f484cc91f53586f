//! Simulator ↔ HAL and sensors (thesis §6.2.3; docs/rules.md, "The simulator"): the clock every
//! process follows, the laser scan, odometry and bumper of the simulated body, and the drive
//! commands the HAL sends it. A hardware driver publishes the same sensor payloads, so nothing
//! above the HAL knows which runs.

use iceoryx2::prelude::ZeroCopySend;

use crate::wire::Flag;

use crate::common::{PoseWithCovariance, Stamp, Twist2};

/// Beams of a Hokuyo URG-04LX over its 240° field of view.
pub const LASER_BEAMS: usize = 682;

/// The simulator's clock: published every step, so every process can follow simulated time.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct SimClock {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub now: Stamp,
    /// Simulated seconds per wall-clock second (1 = real time, 10 = ten times faster).
    pub time_scale: f64,
    pub step: u64,
    /// The seed the run is deterministic for.
    pub seed: u64,
}

/// One laser scan: ranges counter-clockwise from `angle_min` in the sensor frame.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct LaserScan {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub stamp: Stamp,
    pub seq: u64,
    /// Where the sensor was in the world when it scanned (odometry estimate).
    pub sensor_pose: PoseWithCovariance,
    pub angle_min: f32,
    pub angle_increment: f32,
    pub range_min: f32,
    /// A beam that hits nothing reads this.
    pub range_max: f32,
    pub ranges: [f32; LASER_BEAMS],
}

impl Default for LaserScan {
    fn default() -> Self {
        Self {
            life: 0,
            stamp: Stamp::default(),
            seq: 0,
            sensor_pose: PoseWithCovariance::default(),
            angle_min: 0.0,
            angle_increment: 0.0,
            range_min: 0.0,
            range_max: 0.0,
            ranges: [0.0; LASER_BEAMS],
        }
    }
}

/// Odometry and contact sensors of the body, published every simulation step.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct BodyState {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub stamp: Stamp,
    /// Pose by odometry, with noise, and its covariance.
    pub odometry: PoseWithCovariance,
    /// Velocity the wheels achieved, robot frame.
    pub velocity: Twist2,
    /// A bumper segment is pressed.
    pub bumper: Flag,
}

/// Velocity command to the (simulated) drive: the HAL's output. The body applies its actuator limits.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct DriveCommand {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub stamp: Stamp,
    pub seq: u64,
    pub velocity: Twist2,
}

/// Joint command to the (simulated) PTU: angles it slews to at its rate limits.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct PtuJointCommand {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub stamp: Stamp,
    pub seq: u64,
    pub pan: f64,
    pub tilt: f64,
    pub zoom: f64,
    /// Ask the camera for a picture once these joints are reached; 0 = none.
    pub capture_id: u64,
}

/// Joint state of the (simulated) PTU.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct PtuJointState {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub stamp: Stamp,
    pub pan: f64,
    pub tilt: f64,
    pub zoom: f64,
    pub moving: Flag,
}

/// People the simulator's ground truth reports at most.
pub const MAX_PEOPLE: usize = 16;

/// Where one simulated person really is.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct PersonTruth {
    pub name: crate::common::Name,
    pub pose: crate::common::Pose2,
    pub speed: f64,
    /// In the world now (people come and go on their scripts).
    pub present: Flag,
}

/// The simulator's ground truth, for tests, benchmarks and the precision/recall of perception.
/// A touch of something that is not a wall: when, what (a person's or an object's name), the
/// robot's speed and where the robot was.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct ContactTruth {
    pub stamp: Stamp,
    pub with: crate::Name,
    /// `person` or `object`.
    pub kind: crate::Name,
    pub robot_speed: f64,
    pub robot_at: [f64; 2],
}

/// Only the simulator publishes it; nothing that would also run on hardware may read it.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct SimTruth {
    /// The sender's life (ARCHITECTURE.md, "Conversations"; 0: none given).
    pub life: u64,
    pub stamp: Stamp,
    /// The robot's true pose (odometry has noise).
    pub robot: crate::common::Pose2,
    pub velocity: Twist2,
    /// Touches that began since the start: against walls, and against objects or people.
    pub wall_contacts: u32,
    pub other_contacts: u32,
    /// The last touch of an object or a person (stamp 0: none yet).
    pub last_contact: ContactTruth,
    /// The PTU's true joints: pan, tilt, zoom.
    pub ptu: [f64; 3],
    pub people_len: u32,
    pub people: [PersonTruth; MAX_PEOPLE],
}

// What each payload must hold to be believed on receipt (`crate::wire::Checked`).
impl crate::wire::Checked for SimClock {}
impl crate::wire::Checked for LaserScan {}
crate::checked!(BodyState; flag bumper);
impl crate::wire::Checked for DriveCommand {}
impl crate::wire::Checked for PtuJointCommand {}
crate::checked!(PtuJointState; flag moving);
crate::checked!(PersonTruth; flag present);
impl crate::wire::Checked for ContactTruth {}
impl crate::wire::Checked for SimTruth {
    const TRIVIAL: bool = false;

    fn check(&self) -> Result<(), crate::wire::Unknown> {
        self.people.iter().try_for_each(crate::wire::Checked::check)
    }
}
