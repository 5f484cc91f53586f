//! ptu-control's payloads and its core ([`crate::Ptu`]): commands and cost requests in, joint
//! commands, cost replies and the unit's state out. A command whose numbers are not finite is
//! refused: any process of the domain can write any bytes on the command channel, and the
//! joints must never be told NaN.

use ipc_types::base::{CostEstimate, CostTarget};
use ipc_types::ptu::{PtuCommand, PtuCommandKind, PtuState};
use ipc_types::sim::PtuJointCommand;
use ipc_types::{Message, Stamp};

use crate::{Aim, Command, JointCommand, Ptu};

/// Why a command is not carried out.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("PTU command {id} refused: its {what} is not finite")]
pub struct Refused {
    pub id: u64,
    pub what: &'static str,
}

/// A command as the core takes it.
pub fn command(c: &PtuCommand) -> Result<Command, Refused> {
    let finite = |what, v: &[f64]| match v.iter().all(|x| x.is_finite()) {
        true => Ok(()),
        false => Err(Refused { id: c.id, what }),
    };
    Ok(match c.kind.known() {
        PtuCommandKind::Stop => Command::Stop,
        PtuCommandKind::PointAngles => {
            let (to, within) = ([c.pan, c.tilt, c.zoom], c.tolerance);
            finite("pan, tilt or zoom", &to)?;
            let within = [within.x, within.y, within.z];
            finite("tolerance", &within)?;
            Command::Angles { to, within }
        }
        PtuCommandKind::PointAt => {
            let at = [c.point.x, c.point.y, c.point.z];
            finite("point", &at)?;
            Command::At(at)
        }
        PtuCommandKind::PointObject => Command::Object {
            id: c.object,
            track: false,
        },
        PtuCommandKind::Track => Command::Object {
            id: c.object,
            track: true,
        },
        PtuCommandKind::TakePicture => Command::Picture,
    })
}

/// Where a cost request's target points: an object, or (pan, tilt, zoom) in the pose's x, y and
/// θ, the zoom at least 1.
pub fn aim(t: &CostTarget) -> Aim {
    match t.object {
        0 => Aim::Angles([t.target.x, t.target.y, t.target.theta.max(1.0)]),
        o => Aim::Object(o),
    }
}

/// The estimate for `t`: its slew time, or unreachable (also for a target that is not finite).
pub fn estimate(
    ptu: &Ptu,
    t: &CostTarget,
    object: impl Fn(u64) -> Option<[f64; 3]>,
) -> CostEstimate {
    let finite = [t.target.x, t.target.y, t.target.theta]
        .iter()
        .all(|v| v.is_finite());
    let estimate = finite.then(|| ptu.estimate(aim(t), object)).flatten();
    CostEstimate::of(t.action_id, estimate)
}

/// The joints' command number `seq` of life `life`.
pub fn joint_command(life: u64, t: f64, seq: u64, j: JointCommand) -> PtuJointCommand {
    PtuJointCommand {
        life,
        stamp: Stamp::from_secs_f64(t),
        seq,
        pan: j.joints[0],
        tilt: j.joints[1],
        zoom: j.joints[2],
        capture_id: j.capture,
    }
}

/// The unit's state as the pools and executors read it.
pub fn state(life: u64, t: f64, ptu: &Ptu) -> PtuState {
    let (command_id, status, message) = ptu.status();
    let j = ptu.joints();
    PtuState {
        life,
        stamp: Stamp::from_secs_f64(t),
        pan: j[0],
        tilt: j[1],
        zoom: j[2],
        command_id,
        status: status.into(),
        tracking_object: ptu.tracking().unwrap_or(0),
        message: Message::new(message),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PtuModel;
    use ipc_types::Point3;

    #[test]
    fn every_command_kind_decodes_and_numbers_that_are_not_finite_are_refused() {
        let mut c = PtuCommand {
            id: 3,
            kind: PtuCommandKind::PointAngles.into(),
            pan: 0.5,
            tilt: 0.1,
            zoom: 2.0,
            ..Default::default()
        };
        let within = [0.0; 3];
        assert_eq!(
            command(&c),
            Ok(Command::Angles {
                to: [0.5, 0.1, 2.0],
                within
            })
        );
        c.tilt = f64::NAN;
        assert_eq!(
            command(&c),
            Err(Refused {
                id: 3,
                what: "pan, tilt or zoom"
            })
        );
        c.kind = PtuCommandKind::PointAt.into();
        c.point = Point3 {
            x: f64::INFINITY,
            y: 0.0,
            z: 1.0,
        };
        assert!(command(&c).is_err());
        c.kind = PtuCommandKind::Track.into();
        c.object = 9;
        assert_eq!(command(&c), Ok(Command::Object { id: 9, track: true }));
        c.kind = PtuCommandKind::TakePicture.into();
        assert_eq!(command(&c), Ok(Command::Picture));
    }

    #[test]
    fn a_cost_target_past_the_limits_or_not_finite_is_unreachable() {
        let ptu = Ptu::new(PtuModel::default(), 1.0);
        let none = |_: u64| None;
        let mut t = CostTarget {
            action_id: 4,
            ..Default::default()
        };
        let e = estimate(&ptu, &t, none);
        assert_eq!((e.action_id, e.reachable.known()), (4, true));
        t.target.x = 3.0;
        assert!(!estimate(&ptu, &t, none).reachable.known(), "past ±100°");
        t.target.x = f64::NAN;
        assert!(!estimate(&ptu, &t, none).reachable.known());
        assert_eq!(aim(&CostTarget { object: 7, ..t }), Aim::Object(7));
    }
}
