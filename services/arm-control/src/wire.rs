//! arm-control's payloads and its core ([`crate::Arm`]): commands and cost requests in, joint
//! targets, cost replies and the arm's state out. A command whose numbers are not finite is
//! refused: any process of the domain can write any bytes on the command channel, and the
//! joints must never be told NaN.

use ipc_types::arm::{ArmCommand, ArmCommandKind, ArmJointCommand, ArmState};
use ipc_types::base::{CostEstimate, CostTarget};
use ipc_types::{Message, Point3, Stamp};

use crate::{Aim, Arm, Command, JOINTS};

/// Why a command is not carried out.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("arm command {id} refused: its {what} is not finite")]
pub struct Refused {
    pub id: u64,
    pub what: &'static str,
}

fn point(p: Point3) -> [f64; 3] {
    [p.x, p.y, p.z]
}

/// A command as the core takes it.
pub fn command(c: &ArmCommand) -> Result<Command, Refused> {
    let finite = |what, v: &[f64]| match v.iter().all(|x| x.is_finite()) {
        true => Ok(()),
        false => Err(Refused { id: c.id, what }),
    };
    Ok(match c.kind.known() {
        ArmCommandKind::Stop => Command::Stop,
        ArmCommandKind::Heartbeat => Command::Heartbeat,
        ArmCommandKind::MoveJoints => {
            finite("joint angles", &c.joints)?;
            Command::Joints(c.joints)
        }
        ArmCommandKind::MoveTo => {
            finite("point", &point(c.point))?;
            finite("tolerance", &[c.tolerance])?;
            Command::To {
                point: point(c.point),
                within: c.tolerance,
            }
        }
        ArmCommandKind::PointAt => {
            finite("point", &point(c.point))?;
            Command::At(point(c.point))
        }
        ArmCommandKind::PointObject => Command::Object(c.object),
    })
}

/// Where a cost request's target points: an object (the tool pointing at it), or a world point
/// for the tip in the pose's x, y and θ (as z).
pub fn aim(t: &CostTarget) -> Aim {
    match t.object {
        0 => Aim::Point([t.target.x, t.target.y, t.target.theta]),
        o => Aim::Object(o),
    }
}

/// The estimate for `t`: the move's time, or unreachable.
pub fn estimate(
    arm: &Arm,
    t: &CostTarget,
    object: impl Fn(u64) -> Option<[f64; 3]>,
) -> CostEstimate {
    CostEstimate::of(t.action_id, arm.estimate(aim(t), object))
}

/// The joints' command number `seq` of life `life`.
pub fn joint_command(life: u64, t: f64, seq: u64, joints: [f64; JOINTS]) -> ArmJointCommand {
    ArmJointCommand {
        life,
        stamp: Stamp::from_secs_f64(t),
        seq,
        joints,
    }
}

/// The arm's state as the pools, executors and onlookers read it.
pub fn state(life: u64, t: f64, arm: &Arm) -> ArmState {
    let (command_id, status, message) = arm.status();
    let p = |v: [f64; 3]| Point3 {
        x: v[0],
        y: v[1],
        z: v[2],
    };
    ArmState {
        life,
        stamp: Stamp::from_secs_f64(t),
        joints: arm.joints(),
        tool: p(arm.tool()),
        tool_in_robot: p(arm.tool_in_robot()),
        command_id,
        status: status.into(),
        message: Message::new(message),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ArmModel;

    #[test]
    fn a_command_with_numbers_that_are_not_finite_is_refused() {
        let mut c = ArmCommand {
            id: 3,
            kind: ArmCommandKind::MoveTo.into(),
            point: Point3 {
                x: f64::NAN,
                y: 0.0,
                z: 1.0,
            },
            ..Default::default()
        };
        assert_eq!(command(&c).map_err(|e| e.what), Err("point"));
        c.kind = ArmCommandKind::MoveJoints.into();
        c.joints[2] = f64::INFINITY;
        assert_eq!(command(&c).map_err(|e| e.what), Err("joint angles"));
        c.kind = ArmCommandKind::PointObject.into();
        c.object = 12;
        assert_eq!(command(&c), Ok(Command::Object(12)));
    }

    #[test]
    fn the_state_says_where_the_tip_is_in_the_world() {
        let mut arm = Arm::new(ArmModel::pa10(), 1.5);
        arm.set_robot([1.0, 2.0, 0.0]);
        let s = state(9, 1.5, &arm);
        let up = arm.model.shoulder_point()[2] + arm.model.reach();
        assert!((s.tool.x - 1.15).abs() < 1e-9 && (s.tool.y - 2.0).abs() < 1e-9);
        assert!((s.tool.z - up).abs() < 1e-9 && (s.tool_in_robot.x - 0.15).abs() < 1e-9);
        let far = CostTarget {
            action_id: 4,
            target: ipc_types::Pose2 {
                x: f64::NAN,
                y: 0.0,
                theta: 0.0,
            },
            object: 0,
        };
        assert!(!estimate(&arm, &far, |_| None).reachable);
    }
}
