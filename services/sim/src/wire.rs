//! The simulator's payloads: drive and joint commands in, the clock, the body, the laser, the
//! joints, pictures and the ground truth out. A command whose numbers are not finite is refused:
//! any process of the domain can write any bytes there, and the simulated world must not take a
//! NaN velocity.

use ipc_types::arm::{ARM_JOINTS, ArmJointCommand, ArmJointState};
use ipc_types::ptu::{ImageHeader, PixelFormat};
use ipc_types::sim::{
    BodyState, ContactTruth, DriveCommand, LASER_BEAMS, LaserScan, MAX_PEOPLE, PersonTruth,
    PtuJointCommand, PtuJointState, SimClock, SimTruth,
};
use ipc_types::{Name, Pose2, PoseWithCovariance, Stamp, Twist2};

use crate::body::Twist;
use crate::sim::Sim;

/// Why a command is not taken.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Refused {
    #[error("a drive command with a velocity that is not finite")]
    Drive,
    #[error("a joint command with angles that are not finite")]
    Joints,
}

/// An arm joint command's targets.
pub fn arm_joints(c: &ArmJointCommand) -> Result<[f64; ARM_JOINTS], Refused> {
    if !c.joints.iter().all(|x| x.is_finite()) {
        return Err(Refused::Joints);
    }
    Ok(c.joints)
}

/// The arm's joints now, on a body that has an arm.
pub fn arm_joint_state(life: u64, sim: &Sim) -> Option<ArmJointState> {
    let a = sim.arm.as_ref()?;
    Some(ArmJointState {
        life,
        stamp: Stamp::from_secs_f64(sim.now),
        joints: a.now,
        moving: a.moving().into(),
    })
}

/// A drive command's velocity.
pub fn drive(c: &DriveCommand) -> Result<Twist, Refused> {
    let v = c.velocity;
    if ![v.vx, v.vy, v.omega].iter().all(|x| x.is_finite()) {
        return Err(Refused::Drive);
    }
    Ok(Twist {
        vx: v.vx,
        vy: v.vy,
        w: v.omega,
    })
}

/// A joint command's target (pan, tilt, zoom) and the picture to take there (0: none).
pub fn joints(c: &PtuJointCommand) -> Result<([f64; 3], u64), Refused> {
    let j = [c.pan, c.tilt, c.zoom];
    if !j.iter().all(|x| x.is_finite()) {
        return Err(Refused::Joints);
    }
    Ok((j, c.capture_id))
}

fn pose(p: [f64; 3]) -> Pose2 {
    Pose2 {
        x: p[0],
        y: p[1],
        theta: p[2],
    }
}

fn velocity(sim: &Sim) -> Twist2 {
    let v = sim.body.velocity;
    Twist2 {
        vx: v.vx,
        vy: v.vy,
        omega: v.w,
    }
}

/// The clock every process follows.
pub fn clock(life: u64, sim: &Sim, time_scale: f64) -> SimClock {
    SimClock {
        life,
        now: Stamp::from_secs_f64(sim.now),
        time_scale,
        step: sim.steps,
        seed: sim.seed,
    }
}

/// Where odometry puts the body, with its variances.
pub fn odometry(sim: &Sim) -> PoseWithCovariance {
    let (odo, var) = sim.body.odometry();
    let mut covariance = [0.0; 9];
    covariance[0] = var[0];
    covariance[4] = var[1];
    covariance[8] = var[2];
    PoseWithCovariance {
        pose: pose(odo),
        covariance,
    }
}

/// The body as its drive reports it: odometry, velocity, bumper.
pub fn body(life: u64, sim: &Sim) -> BodyState {
    BodyState {
        life,
        stamp: Stamp::from_secs_f64(sim.now),
        odometry: odometry(sim),
        velocity: velocity(sim),
        bumper: sim.body.bumper.into(),
    }
}

/// Scan number `seq`, cast now, from where odometry puts the sensor.
pub fn laser(life: u64, sim: &mut Sim, seq: u64) -> LaserScan {
    let mut ranges = [0f32; LASER_BEAMS];
    sim.scan(&mut ranges);
    LaserScan {
        life,
        stamp: Stamp::from_secs_f64(sim.now),
        seq,
        sensor_pose: odometry(sim),
        angle_min: sim.laser.angle_min() as f32,
        angle_increment: sim.laser.increment() as f32,
        range_min: sim.laser.range_min as f32,
        range_max: sim.laser.range_max as f32,
        ranges,
    }
}

/// Where the joints are and whether they move.
pub fn joint_state(life: u64, sim: &Sim) -> PtuJointState {
    let j = sim.joints.now;
    PtuJointState {
        life,
        stamp: Stamp::from_secs_f64(sim.now),
        pan: j[0],
        tilt: j[1],
        zoom: j[2],
        moving: sim.joints.moving().into(),
    }
}

/// Picture `id` of `width` × `height`, rendered into `image`, and its header.
pub fn picture(
    life: u64,
    sim: &Sim,
    id: u64,
    (width, height): (u32, u32),
    image: &mut [u8],
) -> ImageHeader {
    let view = sim.picture(width, height, image);
    let j = sim.joints.now;
    ImageHeader {
        life,
        stamp: Stamp::from_secs_f64(sim.now),
        id,
        command_id: id,
        robot_pose: pose(sim.body.odometry().0),
        pan: j[0],
        tilt: j[1],
        zoom: j[2],
        hfov: view.hfov,
        camera_height: view.height,
        width,
        height,
        format: PixelFormat::Rgb8.into(),
    }
}

/// The ground truth, for tests and benchmarks only: where the robot and the people truly are,
/// and every contact.
pub fn truth(life: u64, sim: &Sim) -> SimTruth {
    let contact = sim.last_contact.as_ref();
    let mut t = SimTruth {
        life,
        stamp: Stamp::from_secs_f64(sim.now),
        robot: pose(sim.body.pose),
        velocity: velocity(sim),
        wall_contacts: sim.body.wall_contacts,
        other_contacts: sim.body.other_contacts,
        last_contact: contact.map_or_else(Default::default, |c| ContactTruth {
            stamp: Stamp::from_secs_f64(c.t),
            with: Name::new(&c.with),
            kind: Name::new(c.kind),
            robot_speed: c.robot_speed,
            robot_at: c.robot_at,
        }),
        ptu: sim.joints.now,
        ..Default::default()
    };
    for (slot, p) in t.people.iter_mut().zip(&sim.people).take(MAX_PEOPLE) {
        *slot = PersonTruth {
            name: Name::new(&p.spec.name),
            pose: Pose2 {
                x: p.x,
                y: p.y,
                theta: p.heading,
            },
            speed: p.speed,
            present: p.present(sim.now).into(),
        };
    }
    t.people_len = sim.people.len().min(MAX_PEOPLE) as u32;
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_that_are_not_finite_are_refused() {
        let mut d = DriveCommand::default();
        d.velocity.vx = 0.3;
        assert_eq!(drive(&d).map(|t| t.vx), Ok(0.3));
        d.velocity.omega = f64::NAN;
        assert_eq!(drive(&d).err(), Some(Refused::Drive));
        let mut j = PtuJointCommand {
            pan: 0.1,
            zoom: 1.0,
            capture_id: 4,
            ..Default::default()
        };
        assert_eq!(joints(&j), Ok(([0.1, 0.0, 1.0], 4)));
        j.tilt = f64::NEG_INFINITY;
        assert_eq!(joints(&j), Err(Refused::Joints));
    }
}
