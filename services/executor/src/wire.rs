//! The runtime's events and outputs as the payloads of `ipc-types` (the wire protocol of
//! ARCHITECTURE.md): a run request, a pool's control, the answers of the pools, the world model
//! and the HAL in; motions, run results, progress, pool commands, world-model edits and
//! pictures out. Each conversion is written here once; the `executor` process only moves them.
//! A run whose aPlan does not read as the pools read it, or whose parameters do not fit a pool
//! command, is refused with the problem.

use ipc_types::arm::{ArmCommand, ArmCommandKind, ArmState, ArmStatus};
use ipc_types::base::{BaseCommand, BaseCommandKind, BaseState, GoalStatus};
use ipc_types::executor::{
    Control, ControlKind, EXEC_IDLE, EXEC_PAUSED, EXEC_RUNNING, ExecStatus, Outcome, Progress,
    RunHeader, RunResult, Utterance,
};
use ipc_types::listing::PoolListing;
use ipc_types::pool::{ActionStage, ParamArg, PoolCommand, PoolCommandKind, PoolReply, PoolStatus};
use ipc_types::ptu::{ImageHeader, PixelFormat, PtuCommand, PtuCommandKind, PtuState, PtuStatus};
use ipc_types::world::{FACE_FRONT, TextureHeader, WmCommand, WmCommandKind, WmObject, WmReply};
use ipc_types::{Message, Name, Point3, Pose2, ReplyStatus, Stamp};
use tasks::load::LibraryFiles;
use tasks::model::Document;

use crate::interp::Severity;
use crate::runtime::{
    ArmRequest, BaseRequest, CommandStatus, Event, PtuRequest, RunEnd, UTaskEvent,
};

/// A run request as the runtime's event: the Action's XML read with the same validation pools
/// use.
pub fn run(h: &RunHeader, xml: &[u8], files: &LibraryFiles) -> Result<Event, String> {
    let name = format!("run {} ({})", h.run_id, h.action_file.as_str());
    let Document::Action(action) = files.parse(&name, xml)? else {
        return Err(format!("{name} is no Action"));
    };
    let params = (h.params.iter())
        .map(|p| (p.name.as_str().to_string(), p.value.as_str().to_string()))
        .collect();
    Ok(Event::Run {
        run: h.run_id,
        action: Box::new(action),
        params,
        object: (h.object != 0).then_some(h.object),
        task: h.task_id,
    })
}

/// A pool's pause, continue or abort of its run.
pub fn control(c: &Control) -> Event {
    match c.kind.known() {
        ControlKind::Pause => Event::Pause { run: c.run_id },
        ControlKind::Continue => Event::Continue { run: c.run_id },
        ControlKind::Abort => Event::Abort { run: c.run_id },
    }
}

/// A pool's answer to one of the executor's commands: the Action it made (and its Task), or why
/// not.
pub fn pool_reply(r: &PoolReply) -> Event {
    Event::PoolReply {
        id: r.id,
        task: r.task_ids.as_slice().first().copied().unwrap_or(0),
        result: match r.status.known() {
            ReplyStatus::Rejected => Err(r.message.as_str().to_string()),
            _ => Ok(r.action_id),
        },
    }
}

/// A pool's running Action whose plan runs: the reservation (a context switch) is no run yet.
pub fn pool_running(pool: &str, s: &PoolStatus) -> Event {
    let runs = matches!(s.stage.known(), ActionStage::Plan | ActionStage::ElFinal);
    Event::PoolRunning {
        pool: pool.to_string(),
        action: if runs { s.running_action } else { 0 },
    }
}

/// A pool's listing: its Actions, and the Tasks it lists as ended with whether each completed.
pub fn pool_actions(pool: &str, listing: &[u8]) -> Result<Event, String> {
    let l: PoolListing = ipc_types::codec::decode(listing)
        .map_err(|e| format!("the {pool} pool's listing does not decode: {e}"))?;
    Ok(Event::PoolActions {
        pool: pool.to_string(),
        actions: l.actions.iter().map(|a| a.id).collect(),
        ended: l
            .ended
            .iter()
            .map(|e| (e.task, e.outcome == "completed"))
            .collect(),
    })
}

/// The world model's answer to an edit or a stored picture.
pub fn world_reply(w: &WmReply) -> Event {
    Event::WorldReply {
        id: w.id,
        result: match w.status.known() {
            ReplyStatus::Rejected => Err(w.message.as_str().to_string()),
            _ => Ok(()),
        },
    }
}

/// What base-control's state tells the runtime: the command it is on, and that a goal ended.
pub fn base_state(s: &BaseState) -> Vec<Event> {
    let mut events = vec![Event::HalState { command: s.goal_id }];
    let status = match s.goal_status.known() {
        GoalStatus::Reached => Some(CommandStatus::Reached),
        GoalStatus::Failed => Some(CommandStatus::Failed(s.message.as_str().to_string())),
        _ => None,
    };
    events.extend(status.map(|status| Event::Command {
        id: s.goal_id,
        status,
    }));
    events
}

/// What ptu-control's state tells the runtime: the command it is on, and that one ended.
pub fn ptu_state(s: &PtuState) -> Vec<Event> {
    let mut events = vec![Event::HalState {
        command: s.command_id,
    }];
    let status = match s.status.known() {
        PtuStatus::OnTarget | PtuStatus::Tracking => Some(CommandStatus::Reached),
        PtuStatus::Failed => Some(CommandStatus::Failed(s.message.as_str().to_string())),
        _ => None,
    };
    events.extend(status.map(|status| Event::Command {
        id: s.command_id,
        status,
    }));
    events
}

/// What arm-control's state tells the runtime: the command it is on, and that one ended.
pub fn arm_state(s: &ArmState) -> Vec<Event> {
    let mut events = vec![Event::HalState {
        command: s.command_id,
    }];
    let status = match s.status.known() {
        ArmStatus::Reached => Some(CommandStatus::Reached),
        ArmStatus::Failed => Some(CommandStatus::Failed(s.message.as_str().to_string())),
        ArmStatus::Moving | ArmStatus::Idle => None,
    };
    events.extend(status.map(|status| Event::Command {
        id: s.command_id,
        status,
    }));
    events
}

/// An arm request as arm-control's command.
pub fn arm_command(life: u64, req: ArmRequest) -> ArmCommand {
    let mut cmd = ArmCommand {
        life,
        ..Default::default()
    };
    let point = |x, y, z| Point3 { x, y, z };
    (cmd.id, cmd.kind) = match req {
        ArmRequest::Joints { id, joints } => {
            cmd.joints = joints;
            (id, ArmCommandKind::MoveJoints.into())
        }
        ArmRequest::To { id, x, y, z } => {
            cmd.point = point(x, y, z);
            (id, ArmCommandKind::MoveTo.into())
        }
        ArmRequest::At { id, x, y, z } => {
            cmd.point = point(x, y, z);
            (id, ArmCommandKind::PointAt.into())
        }
        ArmRequest::Object { id, object } => {
            cmd.object = object;
            (id, ArmCommandKind::PointObject.into())
        }
        ArmRequest::Stop { id } => (id, ArmCommandKind::Stop.into()),
    };
    cmd
}

/// A uTask's progress report.
pub fn progress(
    life: u64,
    stamp: Stamp,
    run: u64,
    node: u32,
    kind: &str,
    event: UTaskEvent,
) -> Progress {
    Progress {
        life,
        stamp,
        run_id: run,
        utask_id: node,
        utask: Name::new(kind),
        event: event.into(),
    }
}

/// What the robot says, to whom.
pub fn utterance(life: u64, stamp: Stamp, person: u64, phrase: &str) -> Utterance {
    Utterance {
        life,
        stamp,
        person,
        phrase: Message::new(phrase),
    }
}

/// What runs (0: nothing), for its pool's life, paused or not: how a pool learns the run it
/// asked for was taken.
pub fn status(life: u64, stamp: Stamp, run: u64, pool_life: u64, paused: bool) -> ExecStatus {
    ExecStatus {
        life,
        stamp,
        run_id: run,
        pool_life: if run == 0 { 0 } else { pool_life },
        state: match (run, paused) {
            (0, _) => EXEC_IDLE,
            (_, true) => EXEC_PAUSED,
            (_, false) => EXEC_RUNNING,
        },
    }
}

/// An AddAction of `file` from executor `sender`, with `params` overriding the Action's values;
/// refused when they are more than a pool command holds.
pub fn add_action(
    life: u64,
    sender: &str,
    request: (u64, u32),
    file: &str,
    params: &[(String, String)],
) -> Result<PoolCommand, String> {
    let (id, attempt) = request;
    let mut cmd = PoolCommand {
        life,
        id,
        attempt,
        sender: Name::new(sender),
        kind: PoolCommandKind::AddAction.into(),
        file: file.into(),
        ..Default::default()
    };
    for (name, value) in params {
        let arg = ParamArg {
            name: Name::new(name),
            value: value.as_str().into(),
        };
        if cmd.params.push(arg).is_err() {
            return Err(format!(
                "more than {} parameters for one Action",
                cmd.params.capacity()
            ));
        }
    }
    Ok(cmd)
}

/// A location as a pool command's pose.
pub fn location(l: [f64; 3]) -> Pose2 {
    Pose2 {
        x: l[0],
        y: l[1],
        theta: l[2],
    }
}

/// A RemoveAction of `action` from executor `sender`.
pub fn remove_action(life: u64, sender: &str, request: (u64, u32), action: u64) -> PoolCommand {
    PoolCommand {
        life,
        id: request.0,
        attempt: request.1,
        sender: Name::new(sender),
        kind: PoolCommandKind::RemoveAction.into(),
        action_id: action,
        ..Default::default()
    }
}

/// An edit of the world-model object `object`: the attributes `fields` names.
pub fn world_edit(life: u64, id: u64, object: WmObject, fields: u64) -> WmCommand {
    WmCommand {
        life,
        id,
        kind: WmCommandKind::Set.into(),
        fields,
        object,
    }
}

/// A request for every picture the world model keeps of `object`.
pub fn fetch_pictures(life: u64, id: u64, object: u64) -> WmCommand {
    WmCommand {
        life,
        id,
        kind: WmCommandKind::SendPictures.into(),
        fields: 0,
        object: WmObject {
            id: object,
            ..Default::default()
        },
    }
}

/// A stitched texture (RGB8) of `width` × `height` to store as `object`'s front texture.
pub fn stitched_texture(life: u64, id: u64, object: u64, width: u32, height: u32) -> TextureHeader {
    TextureHeader {
        life,
        request: id,
        object,
        face: FACE_FRONT,
        width,
        height,
        format: PixelFormat::Rgb8.into(),
        ..Default::default()
    }
}

/// The picture of PTU command `picture` (header `view`) to store with `object`, as its `face`
/// at `index`.
pub fn picture_texture(
    life: u64,
    id: u64,
    view: &ImageHeader,
    object: u64,
    face: u32,
    index: u32,
) -> TextureHeader {
    TextureHeader {
        life,
        request: id,
        id: view.command_id,
        object,
        face,
        index,
        width: view.width,
        height: view.height,
        format: view.format,
        view: *view,
    }
}

impl From<Severity> for ipc_types::executor::Severity {
    fn from(s: Severity) -> Self {
        match s {
            Severity::Recoverable => Self::Recoverable,
            Severity::Unrecoverable => Self::Unrecoverable,
        }
    }
}

/// The end of run `run` as the pool reads it: the outcome, the returns (as many as the payload
/// holds), the error and its severity.
pub fn run_result(life: u64, stamp: Stamp, run: u64, end: RunEnd, elapsed_s: f64) -> RunResult {
    let mut r = RunResult {
        life,
        stamp,
        run_id: run,
        elapsed_s,
        ..Default::default()
    };
    match end {
        RunEnd::Succeeded(returns) => {
            r.outcome = Outcome::Succeeded.into();
            for (k, v) in returns {
                let arg = ParamArg {
                    name: Name::new(&k),
                    value: v.as_str().into(),
                };
                if r.returns.push(arg).is_err() {
                    break;
                }
            }
        }
        RunEnd::Failed { message, severity } => {
            r.outcome = Outcome::Failed.into();
            r.message = Message::new(&message);
            r.severity = ipc_types::executor::Severity::from(severity).into();
        }
        RunEnd::Aborted => r.outcome = Outcome::Aborted.into(),
    }
    r
}

/// A base request as base-control's command. A goal with a heading holds it within 0.1 rad; one
/// without leaves the heading free (−1).
pub fn base_command(life: u64, req: BaseRequest) -> BaseCommand {
    match req {
        BaseRequest::Goto {
            id,
            x,
            y,
            theta,
            tolerance,
        } => BaseCommand {
            life,
            id,
            kind: BaseCommandKind::Goto.into(),
            target: Pose2 {
                x,
                y,
                theta: theta.unwrap_or(0.0),
            },
            object: 0,
            tolerance: Pose2 {
                x: tolerance,
                y: tolerance,
                theta: if theta.is_some() { 0.1 } else { -1.0 },
            },
        },
        BaseRequest::GotoObject {
            id,
            object,
            distance,
        } => BaseCommand {
            life,
            id,
            kind: BaseCommandKind::Goto.into(),
            object,
            tolerance: Pose2 {
                x: distance,
                y: distance,
                theta: -1.0,
            },
            ..Default::default()
        },
        BaseRequest::Stop { id } => BaseCommand {
            life,
            id,
            kind: BaseCommandKind::Stop.into(),
            ..Default::default()
        },
    }
}

/// A PTU request as ptu-control's command.
pub fn ptu_command(life: u64, req: PtuRequest) -> PtuCommand {
    let (id, kind) = match req {
        PtuRequest::Point { id, .. } => (id, PtuCommandKind::PointAngles),
        PtuRequest::PointObject { id, .. } => (id, PtuCommandKind::PointObject),
        PtuRequest::Track { id, .. } => (id, PtuCommandKind::Track),
        PtuRequest::PointAt { id, .. } => (id, PtuCommandKind::PointAt),
        PtuRequest::Picture { id } => (id, PtuCommandKind::TakePicture),
        PtuRequest::Stop { id } => (id, PtuCommandKind::Stop),
    };
    let mut cmd = PtuCommand {
        life,
        id,
        kind: kind.into(),
        ..Default::default()
    };
    match req {
        PtuRequest::Point {
            pan, tilt, zoom, ..
        } => (cmd.pan, cmd.tilt, cmd.zoom) = (pan, tilt, zoom),
        PtuRequest::PointObject { object, .. } | PtuRequest::Track { object, .. } => {
            cmd.object = object;
        }
        PtuRequest::PointAt { x, y, z, .. } => cmd.point = Point3 { x, y, z },
        PtuRequest::Picture { .. } | PtuRequest::Stop { .. } => {}
    }
    cmd
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    #[test]
    fn a_goal_without_a_heading_leaves_the_heading_free() {
        let c = base_command(
            5,
            BaseRequest::Goto {
                id: 9,
                x: 1.0,
                y: 2.0,
                theta: None,
                tolerance: 0.2,
            },
        );
        assert_eq!(
            (c.life, c.id, c.kind.known()),
            (5, 9, BaseCommandKind::Goto)
        );
        assert_eq!((c.tolerance.x, c.tolerance.theta), (0.2, -1.0));
    }

    #[test]
    fn a_track_request_names_its_object() {
        let c = ptu_command(1, PtuRequest::Track { id: 4, object: 77 });
        assert_eq!(
            (c.id, c.kind.known(), c.object),
            (4, PtuCommandKind::Track, 77)
        );
        let c = ptu_command(
            1,
            PtuRequest::PointAt {
                id: 5,
                x: 1.0,
                y: 2.0,
                z: 3.0,
            },
        );
        assert_eq!((c.kind.known(), c.point.z), (PtuCommandKind::PointAt, 3.0));
    }

    #[test]
    fn a_run_whose_aplan_does_not_read_is_refused_with_its_problem() {
        let mut registry = tasks::Registry::new();
        crate::register_utasks(&mut registry);
        let files = LibraryFiles::new([], registry);
        let h = RunHeader {
            run_id: 7,
            action_file: "Broken.xml".into(),
            ..Default::default()
        };
        let e = run(&h, b"<Action><Nonsense/></Action>", &files).expect_err("no aPlan");
        assert!(e.contains("run 7 (Broken.xml)"), "{e}");
        let too_many: Vec<(String, String)> =
            (0..100).map(|i| (format!("p{i}"), "1".into())).collect();
        let e = add_action(1, "executor-base", (3, 0), "A.xml", &too_many).expect_err("full");
        assert!(e.starts_with("more than"), "{e}");
    }

    #[test]
    fn a_hal_state_says_which_command_it_is_on_and_when_one_ended() {
        let s = PtuState {
            command_id: 4,
            status: PtuStatus::Failed.into(),
            message: Message::new("outside the range"),
            ..Default::default()
        };
        let events = ptu_state(&s);
        assert_eq!(events[0], Event::HalState { command: 4 });
        assert_eq!(
            events[1],
            Event::Command {
                id: 4,
                status: CommandStatus::Failed("outside the range".into())
            }
        );
        let slewing = PtuState {
            status: PtuStatus::Slewing.into(),
            ..s
        };
        assert_eq!(ptu_state(&slewing).len(), 1);
        let status = status(1, Stamp::default(), 0, 9, true);
        assert_eq!(
            (status.state, status.pool_life),
            (EXEC_IDLE, 0),
            "nothing runs"
        );
    }

    #[test]
    fn a_runs_returns_and_its_error_reach_the_pool() {
        let mut returns = BTreeMap::new();
        returns.insert("retName1".to_string(), "42".to_string());
        let r = run_result(1, Stamp::default(), 3, RunEnd::Succeeded(returns), 2.5);
        assert_eq!(r.outcome, Outcome::Succeeded);
        assert_eq!(r.returns.len(), 1);
        let r = run_result(
            1,
            Stamp::default(),
            3,
            RunEnd::Failed {
                message: "no object".into(),
                severity: Severity::Unrecoverable,
            },
            1.0,
        );
        assert_eq!(r.outcome, Outcome::Failed);
        assert_eq!(r.severity, ipc_types::executor::Severity::Unrecoverable);
        assert_eq!(r.message.as_str(), "no object");
    }
}
