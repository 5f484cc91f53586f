//! base-control's payloads and its core ([`crate::control::Controller`]): commands, cost
//! requests, the simulator's body and laser, and people as the leg detector posts them in; the
//! base's state, cost estimates and drive commands out. A command whose numbers are not finite
//! is refused: any process of the domain can write any bytes on the command channel, and no goal
//! may be NaN.

use ipc_types::base::{
    BaseCommand, BaseCommandKind, BaseMode, BaseState, CostEstimate, CostTarget, GoalStatus,
};
use ipc_types::sim::DriveCommand;
use ipc_types::world::WmObservation;
use ipc_types::{Message, Pose2, PoseWithCovariance, Stamp, Twist2};

use crate::control::{Command, Controller, Cost, GoalStatus as Status, Mode, Twist};
use crate::objects::Objects;

/// Why a command is not carried out.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Refused {
    #[error("goal {0} refused: its target or tolerance is not finite")]
    NotFinite(u64),
    #[error("object {0} is not in the world model")]
    NoObject(u64),
}

/// The command for the controller (a goal that names an object goes to where the world model
/// has it).
pub fn command(c: &BaseCommand, objects: &Objects) -> Result<Command, Refused> {
    Ok(match c.kind.known() {
        BaseCommandKind::Heartbeat => Command::Heartbeat,
        BaseCommandKind::Stop => Command::Stop,
        BaseCommandKind::Arm => Command::Arm,
        BaseCommandKind::Disarm => Command::Disarm,
        BaseCommandKind::Goto => {
            let (t, tol) = (c.target, c.tolerance);
            if ![t.x, t.y, t.theta, tol.x, tol.y, tol.theta]
                .iter()
                .all(|v| v.is_finite())
            {
                return Err(Refused::NotFinite(c.id));
            }
            let (target, heading) = match c.object {
                0 => ([t.x, t.y, t.theta], (tol.theta >= 0.0).then_some(t.theta)),
                o => {
                    let p = objects.get(o).ok_or(Refused::NoObject(o))?;
                    ([p[0], p[1], 0.0], None)
                }
            };
            Command::Goto {
                id: c.id,
                target,
                tolerance: tol.x.max(tol.y),
                heading,
            }
        }
    })
}

/// Where a cost request's target is: an object's place, or the pose's x and y (NaN for an
/// object the world model does not have, or a target that is not finite: unreachable).
pub fn cost_target(t: &CostTarget, objects: &Objects) -> [f64; 2] {
    let xy = match t.object {
        0 => [t.target.x, t.target.y],
        o => objects.get(o).unwrap_or([f64::NAN; 2]),
    };
    if xy.iter().all(|v| v.is_finite()) {
        xy
    } else {
        [f64::NAN; 2]
    }
}

/// The estimate for `t` at `xy` from the controller's `cost`; an object's spread adds what it
/// takes to cover it at `cost_speed`.
pub fn estimate(
    t: &CostTarget,
    cost: Option<&Cost>,
    xy: [f64; 2],
    objects: &Objects,
    cost_speed: f64,
) -> CostEstimate {
    CostEstimate::of(
        t.action_id,
        (cost.filter(|_| xy[0].is_finite())).map(|c| {
            (
                c.mean,
                c.variance + objects.spread(t.object) / cost_speed.powi(2),
            )
        }),
    )
}

pub fn mode(m: Mode) -> BaseMode {
    match m {
        Mode::Disarmed => BaseMode::Disarmed,
        Mode::Idle => BaseMode::Idle,
        Mode::Driving => BaseMode::Driving,
        Mode::Avoiding => BaseMode::Avoiding,
        Mode::Panic => BaseMode::Panic,
        Mode::Stopped => BaseMode::Stopped,
    }
}

/// A goal's status and, when it failed, why.
pub fn status(s: &Status) -> (GoalStatus, &str) {
    match s {
        Status::None => (GoalStatus::None, ""),
        Status::Active => (GoalStatus::Active, ""),
        Status::Reached => (GoalStatus::Reached, ""),
        Status::Failed(m) => (GoalStatus::Failed, m.as_str()),
    }
}

fn pose(p: [f64; 3]) -> Pose2 {
    Pose2 {
        x: p[0],
        y: p[1],
        theta: p[2],
    }
}

fn twist(v: Twist) -> Twist2 {
    Twist2 {
        vx: v.vx,
        vy: v.vy,
        omega: v.w,
    }
}

/// What the base says of itself: where it believes it is, how it moves, its goal.
#[derive(Debug)]
pub struct Said<'a> {
    pub life: u64,
    pub now: f64,
    pub velocity: Twist,
    pub bumper: bool,
    pub jitter_s: f64,
    pub message: &'a Message,
}

/// The base's state.
pub fn state(ctl: &Controller, s: &Said<'_>) -> BaseState {
    let (goal_id, goal, goal_status) = ctl.goal();
    BaseState {
        life: s.life,
        stamp: Stamp::from_secs_f64(s.now),
        pose: PoseWithCovariance {
            pose: pose(ctl.pose()),
            covariance: [0.0; 9],
        },
        velocity: twist(s.velocity),
        mode: mode(ctl.mode()).into(),
        armed: ctl.armed().into(),
        bumper: s.bumper.into(),
        stress: ctl.stress() as f32,
        goal_id,
        goal: pose(goal),
        goal_status: status(goal_status).0.into(),
        jitter_us: (s.jitter_s * 1e6) as f32,
        message: *s.message,
    }
}

/// Drive command number `seq`: velocity `v`.
pub fn drive(life: u64, now: f64, seq: u64, v: Twist) -> DriveCommand {
    DriveCommand {
        life,
        stamp: Stamp::from_secs_f64(now),
        seq,
        velocity: twist(v),
    }
}

/// A person the leg detector reports, as the speed guard takes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Person {
    /// The detector's life and a hash of the person's name.
    pub key: (u64, u64),
    pub at: [f64; 2],
    pub velocity: [f64; 2],
    /// When it was seen [robot s].
    pub t: f64,
    /// Still believed (likelihood above 0).
    pub believed: bool,
}

/// The person an observation reports; `None` for what is no person, or has numbers that are not
/// finite.
pub fn person(o: &WmObservation) -> Option<Person> {
    if o.kind.as_str() != "human" {
        return None;
    }
    let numbers = [
        o.place[0],
        o.place[1],
        o.speed[0],
        o.speed[1],
        o.stamp.as_secs_f64(),
    ];
    if !numbers.iter().all(|v| v.is_finite()) {
        return None;
    }
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    o.name.as_str().hash(&mut h);
    Some(Person {
        key: (o.life, h.finish()),
        at: [o.place[0], o.place[1]],
        velocity: [o.speed[0], o.speed[1]],
        t: o.stamp.as_secs_f64(),
        believed: o.existence > 0.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::Name;

    fn goto(x: f64) -> BaseCommand {
        BaseCommand {
            id: 7,
            kind: BaseCommandKind::Goto.into(),
            target: Pose2 {
                x,
                y: 2.0,
                theta: 0.5,
            },
            tolerance: Pose2 {
                x: 0.1,
                y: 0.2,
                theta: 0.05,
            },
            ..Default::default()
        }
    }

    #[test]
    fn a_goal_decodes_with_its_heading_and_one_not_finite_or_of_an_unknown_object_is_refused() {
        let objects = Objects::default();
        assert_eq!(
            command(&goto(1.0), &objects),
            Ok(Command::Goto {
                id: 7,
                target: [1.0, 2.0, 0.5],
                tolerance: 0.2,
                heading: Some(0.5)
            })
        );
        assert_eq!(
            command(&goto(f64::NAN), &objects),
            Err(Refused::NotFinite(7))
        );
        let by_object = BaseCommand {
            object: 9,
            ..goto(1.0)
        };
        assert_eq!(command(&by_object, &objects), Err(Refused::NoObject(9)));
        let heartbeat = BaseCommand {
            kind: BaseCommandKind::Heartbeat.into(),
            ..goto(f64::NAN)
        };
        assert_eq!(
            command(&heartbeat, &objects),
            Ok(Command::Heartbeat),
            "no goal to check"
        );
    }

    #[test]
    fn a_cost_target_not_finite_or_of_an_unknown_object_is_unreachable() {
        let objects = Objects::default();
        let t = CostTarget {
            action_id: 3,
            target: Pose2 {
                x: 1.0,
                y: f64::INFINITY,
                theta: 0.0,
            },
            object: 0,
        };
        assert!(cost_target(&t, &objects)[0].is_nan());
        let cost = Cost {
            mean: 2.0,
            variance: 0.1,
        };
        let e = estimate(&t, Some(&cost), cost_target(&t, &objects), &objects, 0.5);
        assert!(!e.reachable.known());
        let t = CostTarget { object: 4, ..t };
        assert!(cost_target(&t, &objects)[0].is_nan(), "no such object");
        let t = CostTarget {
            object: 0,
            target: Pose2 {
                x: 1.0,
                y: 1.0,
                theta: 0.0,
            },
            ..t
        };
        let e = estimate(&t, Some(&cost), cost_target(&t, &objects), &objects, 0.5);
        assert_eq!((e.action_id, e.mean_s, e.reachable.known()), (3, 2.0, true));
    }

    #[test]
    fn only_a_human_with_finite_numbers_is_a_person_for_the_guard() {
        let mut o = WmObservation {
            kind: Name::new("human"),
            name: Name::new("human-1"),
            place: [1.0, 2.0, 0.9, 0.0, 0.0, 0.0],
            existence: 0.7,
            ..Default::default()
        };
        let Person { at, believed, .. } = person(&o).expect("a person");
        assert_eq!((at, believed), ([1.0, 2.0], true));
        o.speed[0] = f64::NAN;
        assert_eq!(person(&o), None);
        o.speed[0] = 0.0;
        o.kind = Name::new("chair");
        assert_eq!(person(&o), None);
    }
}
