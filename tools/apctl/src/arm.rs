//! `apctl arm`: move a robot's arm by hand through arm-control, as `apctl base` and `apctl ptu`
//! do their HALs: to joint angles, its tool's tip to a world point (inverse kinematics), or the
//! tool pointing at a point or a world-model object; waiting until it is there, and feeding the
//! arm's deadman meanwhile.

use std::time::{Duration, Instant};

use anyhow::{anyhow, bail};
use ipc_types::arm::{ARM_JOINTS, ArmCommand, ArmCommandKind, ArmState, ArmStatus};
use ipc_types::{CorrelationId, Point3};

use crate::connect::{Robot, RobotArgs};
use crate::hal::Hal;

#[derive(Debug, clap::Subcommand)]
pub enum ArmCmd {
    /// Move the joints (--joints, radians), the tool's tip to a world point (--to X Y Z), or the
    /// tool pointing at a point (--at X Y Z) or an object (--object ID); wait until there.
    Move {
        #[arg(
            long,
            value_delimiter = ',',
            allow_negative_numbers = true,
            num_args = 1
        )]
        joints: Option<Vec<f64>>,
        #[arg(long, num_args = 3, allow_negative_numbers = true, value_names = ["X", "Y", "Z"])]
        to: Option<Vec<f64>>,
        #[arg(long, num_args = 3, allow_negative_numbers = true, value_names = ["X", "Y", "Z"])]
        at: Option<Vec<f64>>,
        #[arg(long)]
        object: Option<u64>,
    },
    /// Hold the arm where it is.
    Stop,
    /// Print the joints, where the tool's tip is and the status.
    State {
        #[arg(long)]
        json: bool,
    },
}

type Arm<'r> = Hal<'r, ArmCommand, ArmState>;

/// How long a move may take before `apctl` gives up on it.
const MOVE_LIMIT: Duration = Duration::from_secs(30);
/// The heartbeat's period while a move is under way (arm-control's deadman is 1.5 s).
const HEARTBEAT: Duration = Duration::from_millis(400);

/// The command `apctl arm move` gives: exactly one of joints, a point to reach, a point or an
/// object to point at.
pub fn move_command(
    joints: Option<&[f64]>,
    to: Option<&[f64]>,
    at: Option<&[f64]>,
    object: Option<u64>,
) -> anyhow::Result<ArmCommand> {
    let point = |p: &[f64]| Point3 {
        x: p[0],
        y: p[1],
        z: p[2],
    };
    let mut c = ArmCommand::default();
    match (joints, to, at, object) {
        (Some(j), None, None, None) => {
            c.joints = j
                .try_into()
                .map_err(|_| anyhow!("--joints takes {ARM_JOINTS} angles, not {}", j.len()))?;
            c.kind = ArmCommandKind::MoveJoints.into();
        }
        (None, Some(p), None, None) => {
            (c.kind, c.point) = (ArmCommandKind::MoveTo.into(), point(p))
        }
        (None, None, Some(p), None) => {
            (c.kind, c.point) = (ArmCommandKind::PointAt.into(), point(p));
        }
        (None, None, None, Some(o)) => (c.kind, c.object) = (ArmCommandKind::PointObject.into(), o),
        _ => bail!("give one of --joints, --to X Y Z, --at X Y Z or --object ID"),
    }
    Ok(c)
}

pub fn run(args: &RobotArgs, cmd: &ArmCmd) -> anyhow::Result<bool> {
    let robot = Robot::connect(args)?;
    let hal = Arm::open(
        &robot,
        "arm-control",
        &robot.names.arm_command(),
        &robot.names.arm_state(),
    )?;
    match cmd {
        ArmCmd::State { json } => {
            print_state(&hal.latest()?, *json)?;
            Ok(true)
        }
        ArmCmd::Stop => {
            send(&hal, ArmCommand::default())?;
            println!("stopped");
            Ok(true)
        }
        ArmCmd::Move {
            joints,
            to,
            at,
            object,
        } => {
            let c = move_command(joints.as_deref(), to.as_deref(), at.as_deref(), *object)?;
            let id = send(&hal, c)?;
            let s = wait(&hal, id)?;
            print_state(&s, false)?;
            Ok(s.status != ArmStatus::Failed)
        }
    }
}

/// Sends one command with a new id; its id.
fn send(hal: &Arm<'_>, mut c: ArmCommand) -> anyhow::Result<CorrelationId> {
    c.id = hal.robot.next_id();
    c.life = hal.robot.life;
    hal.send(c)?;
    Ok(c.id)
}

/// Waits until command `id` reached or failed, feeding the deadman; what the arm says while it
/// moves (waiting for the base to bring a point within reach) is printed once.
fn wait(hal: &Arm<'_>, id: CorrelationId) -> anyhow::Result<ArmState> {
    let until = Instant::now() + MOVE_LIMIT;
    let mut said = String::new();
    while Instant::now() < until {
        let mut end = None;
        hal.rx.wait_until(HEARTBEAT, |s| {
            let done = matches!(s.status.known(), ArmStatus::Reached | ArmStatus::Failed);
            if s.command_id == id && done {
                end = Some(*s);
            } else if s.command_id == id && !s.message.is_empty() && said != s.message.as_str() {
                said = s.message.as_str().to_string();
                eprintln!("arm: {said}");
            }
            end.is_some()
        })?;
        if let Some(s) = end {
            return Ok(s);
        }
        hal.send(ArmCommand {
            life: hal.robot.life,
            kind: ArmCommandKind::Heartbeat.into(),
            ..Default::default()
        })?;
    }
    bail!("the arm did not report command {id} done within {MOVE_LIMIT:?}")
}

fn print_state(s: &ArmState, json: bool) -> anyhow::Result<()> {
    let (t, r) = (s.tool, s.tool_in_robot);
    if json {
        let v = serde_json::json!({
            "joints_rad": s.joints, "status": format!("{:?}", s.status), "command": s.command_id,
            "tool": {"x": t.x, "y": t.y, "z": t.z},
            "tool_in_robot": {"x": r.x, "y": r.y, "z": r.z}, "message": s.message.as_str(),
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        let deg: Vec<String> = s
            .joints
            .iter()
            .map(|j| format!("{:.1}", j.to_degrees()))
            .collect();
        println!(
            "{:?}: tool at ({:.2}, {:.2}, {:.2}), joints [{}]° {}",
            s.status,
            t.x,
            t.y,
            t.z,
            deg.join(", "),
            s.message.as_str()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_move_is_one_of_joints_a_point_to_reach_a_point_or_an_object_to_point_at() {
        let j = [0.1, 0.2, 0.0, 0.5, 0.0, 0.0, 0.0];
        let c = move_command(Some(&j), None, None, None).expect("joints");
        assert_eq!((c.kind.known(), c.joints), (ArmCommandKind::MoveJoints, j));
        let c = move_command(None, Some(&[1.0, 2.0, 0.8]), None, None).expect("a point");
        assert_eq!((c.kind.known(), c.point.y), (ArmCommandKind::MoveTo, 2.0));
        let c = move_command(None, None, None, Some(4)).expect("an object");
        assert_eq!((c.kind.known(), c.object), (ArmCommandKind::PointObject, 4));
        let e = move_command(Some(&[0.0; 3]), None, None, None).expect_err("three angles");
        assert!(e.to_string().contains("takes 7 angles, not 3"), "{e}");
        assert!(move_command(None, None, None, None).is_err());
        assert!(
            move_command(Some(&j), None, None, Some(4)).is_err(),
            "one at a time"
        );
    }
}
