//! The pool's payloads and its core ([`crate::driver::Driver`]): commands, cost replies, the
//! Resources' states, the executor's results and reports, the event-listener's and the other
//! pools' answers, presence announcements in; cost requests, reservations, runs, controls, EL
//! commands, messages to other pools, replies and the status out. Each conversion is written
//! here once, and the shell only moves samples.
//!
//! Any process of the domain can write any bytes on a pool's command channel: a command whose
//! notice, severity or remote mode means nothing, or whose file is not the kind of document it
//! names, is refused with a reason, and changes nothing.

use std::collections::BTreeMap;

use ipc_types::arm::{ArmCommand, ArmCommandKind, ArmState, ArmStatus};
use ipc_types::base::{
    BaseCommand, BaseCommandKind, BaseState, CostEstimate, CostRequestHeader, CostTarget,
    GoalStatus,
};
use ipc_types::el::{ElCommandHeader, ElCommandKind, ElReply};
use ipc_types::executor::{Control, ControlKind, Outcome, RunHeader, RunResult, Severity};
use ipc_types::pool::*;
use ipc_types::ptu::{PtuCommand, PtuCommandKind, PtuState, PtuStatus};
use ipc_types::resources::PoolAddress;
use ipc_types::services::ServiceNames;
use ipc_types::{List, Message, Name, Point3, Pose2, ReplyStatus, Resource, Stamp, Text};
use peer_protocol::Life;
use tasks::model::{Document, ElSource, RemoteMode};

use crate::driver::{Driver, Reply};
use crate::links::{Control as LinkControl, ElCommand, HalPhase, In, RunRequest};
use crate::pool::{
    Command, Cost, Origin, Outgoing, PlanOutcome, RemoteNotice, Stage, Target, TaskNotice,
};

fn text<const N: usize>(s: &str) -> Text<N> {
    Text::new(s)
}

/// Who a pool is: its robot and its Resource.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Me<'a> {
    pub robot: &'a str,
    pub resource: Resource,
}

/// A command as the pool `me` takes it; `load` reads a library file the way validation does
/// (every problem in one message).
pub fn command(
    c: &PoolCommand,
    me: Me<'_>,
    load: impl Fn(&str) -> Result<Document, String>,
) -> Result<Command, String> {
    Ok(match c.kind.known() {
        PoolCommandKind::Ping | PoolCommandKind::Snapshot => Command::Ping,
        PoolCommandKind::AddTask => add_task(c, &load)?,
        PoolCommandKind::AddAction | PoolCommandKind::AddRemoteAction => add_action(c, me, &load)?,
        PoolCommandKind::RemoveTask => Command::RemoveTask(c.task_id),
        PoolCommandKind::PauseTask => Command::PauseTask(c.task_id),
        PoolCommandKind::ResumeTask => Command::ResumeTask(c.task_id),
        PoolCommandKind::RemoveAction => Command::RemoveAction(c.action_id),
        PoolCommandKind::RestartAction => Command::RestartAction(c.action_id),
        PoolCommandKind::PausePool => Command::PausePool,
        PoolCommandKind::ResumePool => Command::ResumePool,
        PoolCommandKind::PauseRobot => Command::PauseRobot,
        PoolCommandKind::ResumeRobot => Command::ResumeRobot,
        PoolCommandKind::RemoveRemoteAction => Command::RemoveRemoteAction {
            origin: origin_from_wire(&c.origin, me.robot)?,
        },
        PoolCommandKind::RemoteNotice => Command::RemoteNotice {
            origin: origin_from_wire(&c.origin, me.robot)?,
            notice: remote_notice(c.notice)?,
        },
        PoolCommandKind::AddEl => {
            let file = c.file.as_str().to_string();
            let Document::El(_) = load(&file)? else {
                return Err(format!("`{file}` is not an EL (ELheader)"));
            };
            Command::AddEl {
                task: c.task_id,
                file,
                el_id: c.el_id,
            }
        }
        PoolCommandKind::RemoveEl => Command::RemoveEl {
            task: c.task_id,
            el_id: c.el_id,
        },
        PoolCommandKind::ActionError => Command::ActionError {
            action: c.action_id,
            serious: match c.notice {
                ERROR_RECOVERABLE => false,
                ERROR_SERIOUS => true,
                other => return Err(format!("no error severity {other}")),
            },
            message: c.message.as_str().to_string(),
        },
        PoolCommandKind::TaskNotice => Command::OriginTask {
            pool: origin_pool(&c.origin, me.robot)?,
            task: c.origin.task_id,
            notice: match c.notice {
                TASK_PAUSED => TaskNotice::Paused,
                TASK_RESUMED => TaskNotice::Resumed,
                TASK_REMOVED => TaskNotice::Removed,
                other => return Err(format!("no Task notice {other}")),
            },
        },
    })
}

fn params(c: &PoolCommand) -> Vec<(String, String)> {
    (c.params.iter())
        .map(|p| (p.name.as_str().to_string(), p.value.as_str().to_string()))
        .collect()
}

/// An AddTask: the Task file and every Action file it names.
fn add_task(
    c: &PoolCommand,
    load: &impl Fn(&str) -> Result<Document, String>,
) -> Result<Command, String> {
    let file = c.file.as_str().to_string();
    let Document::Task(task) = load(&file)? else {
        return Err(format!("`{file}` is not a Task"));
    };
    let mut actions = BTreeMap::new();
    for f in task.entries.iter().filter_map(|e| e.filename.clone()) {
        match load(&f)? {
            Document::Action(a) => {
                actions.insert(f, a);
            }
            _ => return Err(format!("`{f}` is not an Action")),
        }
    }
    Ok(Command::AddTask {
        file,
        task,
        actions,
        instances: c.instances.max(1),
        priority: c.has_priority.then_some(c.priority),
        params: params(c),
        targets: (c.targets.iter())
            .map(|t| (t.name.as_str().to_string(), t.object))
            .collect(),
    })
}

/// An AddAction, or another pool's remote Action (§5.6.1).
fn add_action(
    c: &PoolCommand,
    me: Me<'_>,
    load: &impl Fn(&str) -> Result<Document, String>,
) -> Result<Command, String> {
    let file = c.file.as_str().to_string();
    let Document::Action(action) = load(&file)? else {
        return Err(format!("`{file}` is not an Action"));
    };
    let event_object = (c.event_object != 0).then_some(c.event_object);
    if c.kind == PoolCommandKind::AddRemoteAction {
        return Ok(Command::AddRemoteAction {
            file,
            action,
            origin: origin_from_wire(&c.origin, me.robot)?,
            params: params(c),
            event_object,
        });
    }
    Ok(Command::AddAction {
        file,
        action,
        task: (c.task_id != 0).then_some(c.task_id),
        join_set: c.join_set.known(),
        priority: c.has_priority.then_some(c.priority),
        params: params(c),
        event_object,
        location: (c.has_location.known())
            .then(|| vec![c.location.x, c.location.y, c.location.theta]),
        // An EL of another pool's Task names it as the origin (§5.7.2).
        from_task: match origin_pool(&c.origin, me.robot) {
            Ok(pool) if c.task_id == 0 && c.origin.task_id != 0 && pool != me.resource.as_str() => {
                Some((pool, c.origin.task_id))
            }
            _ => None,
        },
    })
}

/// Each remote notice and its wire value (`NOTICE_`), one table read both ways.
const NOTICES: [(RemoteNotice, u32); 4] = [
    (RemoteNotice::Started, NOTICE_STARTED),
    (RemoteNotice::Interrupted, NOTICE_INTERRUPTED),
    (RemoteNotice::Done, NOTICE_DONE),
    (RemoteNotice::Removed, NOTICE_REMOVED),
];

fn remote_notice(wire: u32) -> Result<RemoteNotice, String> {
    (NOTICES.iter())
        .find(|(_, w)| *w == wire)
        .map(|(n, _)| *n)
        .ok_or_else(|| format!("no remote notice {wire}"))
}

/// Each remote mode and its wire value (`MODE_`), one table read both ways.
const MODES: [(RemoteMode, u32); 3] = [
    (RemoteMode::Unmonitored, MODE_UNMONITORED),
    (RemoteMode::Monitored, MODE_MONITORED),
    (RemoteMode::Mutual, MODE_MUTUAL),
];

/// A remote Action's origin as the wire carries it, from pool `me`: its robot always named (an
/// unknown pool name reads as this pool's).
pub fn origin_to_wire(o: &Origin, me: Me<'_>) -> RemoteOrigin {
    let at = PoolAddress::parse(&o.pool, me.robot);
    RemoteOrigin {
        robot: text(at.and_then(|a| a.robot).unwrap_or(me.robot)),
        pool: at.map_or(me.resource, |a| a.resource),
        task_id: o.task,
        action_id: o.action,
        mode: (MODES.iter())
            .find(|(m, _)| *m == o.mode)
            .map_or(0, |(_, w)| *w),
    }
}

/// The pool an origin names, as this robot's (`own`) Tasks name it: `base`, or `mary/base` for
/// another robot's; a robot that is no name is refused.
fn origin_pool(o: &RemoteOrigin, own: &str) -> Result<String, String> {
    let robot = o.robot.as_str();
    let robot = (!robot.is_empty() && robot != own).then_some(robot);
    if let Some(r) = robot {
        ServiceNames::new(r).map_err(|e| e.to_string())?;
    }
    Ok(PoolAddress {
        robot,
        resource: o.pool,
    }
    .name())
}

/// A received origin, on robot `own`; an unknown mode or a robot that is no name is refused.
pub fn origin_from_wire(o: &RemoteOrigin, own: &str) -> Result<Origin, String> {
    let Some((mode, _)) = MODES.iter().find(|(_, w)| *w == o.mode) else {
        return Err(format!("no remote mode {}", o.mode));
    };
    Ok(Origin {
        pool: origin_pool(o, own)?,
        task: o.task_id,
        action: o.action_id,
        mode: *mode,
    })
}

/// The HAL's answer to a cost request.
pub fn cost_reply(life: u64, id: u64, estimates: &[CostEstimate]) -> In {
    let costs = (estimates.iter())
        .map(|e| Cost {
            action: e.action_id,
            mean: e.mean_s,
            variance: e.variance_s2,
            reachable: e.reachable.known(),
        })
        .collect();
    In::CostReply {
        life: Life::from_raw(life),
        id,
        costs,
    }
}

/// Where base-control says the base is, and its current goal.
pub fn base_state(s: &BaseState) -> ([f64; 3], In) {
    let p = s.pose.pose;
    let phase = match s.goal_status.known() {
        GoalStatus::Active => HalPhase::Active,
        GoalStatus::Reached => HalPhase::Reached,
        GoalStatus::Failed => HalPhase::Failed,
        GoalStatus::None => HalPhase::Other,
    };
    let state = In::HalState {
        life: Life::from_raw(s.life),
        command: s.goal_id,
        phase,
        message: s.message.as_str().to_string(),
    };
    ([p.x, p.y, p.theta], state)
}

/// Where ptu-control says the unit points, and its current command.
pub fn ptu_state(s: &PtuState) -> ([f64; 3], In) {
    let phase = match s.status.known() {
        PtuStatus::OnTarget | PtuStatus::Tracking => HalPhase::Reached,
        PtuStatus::Failed => HalPhase::Failed,
        PtuStatus::Slewing => HalPhase::Active,
        PtuStatus::Idle => HalPhase::Other,
    };
    let state = In::HalState {
        life: Life::from_raw(s.life),
        command: s.command_id,
        phase,
        message: s.message.as_str().to_string(),
    };
    ([s.pan, s.tilt, s.zoom], state)
}

/// Where arm-control says the tool's tip is (in the robot's frame: the joints' part; the base's
/// is watched apart), and its current command.
pub fn arm_state(s: &ArmState) -> ([f64; 3], In) {
    let phase = match s.status.known() {
        ArmStatus::Reached => HalPhase::Reached,
        ArmStatus::Failed => HalPhase::Failed,
        ArmStatus::Moving => HalPhase::Active,
        ArmStatus::Idle => HalPhase::Other,
    };
    let state = In::HalState {
        life: Life::from_raw(s.life),
        command: s.command_id,
        phase,
        message: s.message.as_str().to_string(),
    };
    let t = s.tool_in_robot;
    ([t.x, t.y, t.z], state)
}

/// How the executor says a run ended.
pub fn run_result(r: &RunResult) -> In {
    let outcome = match r.outcome.known() {
        Outcome::Succeeded => PlanOutcome::Succeeded,
        Outcome::Aborted => PlanOutcome::Aborted,
        Outcome::Failed => PlanOutcome::Failed {
            recoverable: r.severity == Severity::Recoverable,
            message: r.message.as_str().to_string(),
        },
    };
    In::RunResult {
        life: Life::from_raw(r.life),
        run: r.run_id,
        outcome,
        elapsed_s: r.elapsed_s,
    }
}

/// The event-listener's answer; `None` for an answer to another pool (each pool has its own
/// channel, but any process can write there).
pub fn el_reply(r: &ElReply, me: Resource) -> Option<In> {
    (r.pool == me).then(|| In::ElReply {
        life: Life::from_raw(r.life),
        id: r.id,
        ok: r.status != ReplyStatus::Rejected,
        message: r.message.as_str().to_string(),
    })
}

/// Pool `pool`'s answer (as this pool's Tasks name it); `None` for an answer to another sender.
pub fn pool_reply(pool: &str, rep: &PoolReply, sender: &str) -> Option<In> {
    (rep.sender.as_str() == sender).then(|| In::PoolReply {
        pool: pool.to_string(),
        life: Life::from_raw(rep.life),
        id: rep.id,
        ok: rep.status != ReplyStatus::Rejected,
        message: rep.message.as_str().to_string(),
    })
}

/// A presence announcement: a process ready or stopping; one with no such state is refused.
pub fn presence(p: &ipc_types::Presence) -> Result<In, String> {
    let node = p.node.as_str().to_string();
    match p.ready() {
        Some(true) => Ok(In::Presence {
            node,
            life: Life::from_raw(p.life),
        }),
        Some(false) => Ok(In::Gone { node }),
        None => Err(format!(
            "presence of `{node}` with no such state ({})",
            p.state
        )),
    }
}

/// A cost request for every target, in one message.
pub fn cost_request(
    life: u64,
    id: u64,
    targets: &[(u64, Target)],
) -> (CostRequestHeader, Vec<CostTarget>) {
    let body = (targets.iter())
        .map(|(action, t)| CostTarget {
            action_id: *action,
            target: pose(t.location),
            object: t.object.unwrap_or(0),
        })
        .collect();
    (
        CostRequestHeader {
            life,
            id,
            from: Pose2::default(),
        },
        body,
    )
}

/// A run for the executor: its header and the Action's XML.
pub fn run(life: u64, run: u64, request: &RunRequest) -> Result<(RunHeader, String), String> {
    let xml = tasks::write::to_xml(&Document::Action((*request.def).clone()))
        .map_err(|e| format!("writing the aPlan for the executor: {e}"))?;
    let mut header = RunHeader {
        life,
        run_id: run,
        task_id: request.task,
        action_id: request.action,
        object: request.object.unwrap_or(0),
        location: pose(request.target.location),
        action_file: text(&request.file),
        ..Default::default()
    };
    push_params(&mut header.params, &request.params);
    Ok((header, xml))
}

/// A pause, continue or abort of run `run`.
pub fn control(life: u64, run: u64, control: LinkControl) -> Control {
    Control {
        life,
        run_id: run,
        kind: match control {
            LinkControl::Pause => ControlKind::Pause.into(),
            LinkControl::Continue => ControlKind::Continue.into(),
            LinkControl::Abort => ControlKind::Abort.into(),
        },
    }
}

fn inline_el(def: tasks::model::ElDef) -> Result<String, String> {
    tasks::write::to_xml(&Document::El(def)).map_err(|e| format!("writing an inline EL: {e}"))
}

/// An EL command of pool `me`: its header and body (an inline EL, or the set a `Sync` wants).
pub fn el_command(
    life: u64,
    me: Resource,
    id: u64,
    command: ElCommand,
) -> Result<(ElCommandHeader, Vec<u8>), String> {
    let mut h = ElCommandHeader {
        life,
        id,
        pool: me,
        ..Default::default()
    };
    let body = match command {
        ElCommand::Start {
            task,
            action,
            el_id,
            source,
            object,
        } => {
            (h.kind, h.task_id, h.action_id, h.el_id) =
                (ElCommandKind::Start.into(), task, action, el_id);
            h.object = object.unwrap_or(0);
            match source {
                ElSource::File(f) => {
                    h.file = text(&f);
                    Vec::new()
                }
                ElSource::Inline(def) => inline_el(def)?.into_bytes(),
            }
        }
        ElCommand::Stop {
            task,
            action,
            el_id,
        } => {
            (h.kind, h.task_id, h.action_id, h.el_id) =
                (ElCommandKind::Stop.into(), task, action, el_id);
            Vec::new()
        }
        ElCommand::StopTask { task } => {
            (h.kind, h.task_id) = (ElCommandKind::StopTask.into(), task);
            Vec::new()
        }
        ElCommand::Sync { wanted } => {
            h.kind = ElCommandKind::Sync.into();
            let mut els = Vec::with_capacity(wanted.len());
            for w in wanted {
                let (file, inline) = match w.source {
                    ElSource::File(f) => (f, None),
                    ElSource::Inline(def) => (String::new(), Some(inline_el(def)?)),
                };
                let (task, action, el_id, object) =
                    (w.task, w.action, w.el_id, w.object.unwrap_or(0));
                els.push(ipc_types::listing::WantedEl {
                    task,
                    action,
                    el_id,
                    file,
                    inline,
                    object,
                });
            }
            ipc_types::codec::encode(&ipc_types::listing::WantedEls { els })
        }
    };
    Ok((h, body))
}

/// Where a message to another pool goes: a pool of this robot, or of robot `robot`.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Dest {
    pub robot: Option<String>,
    pub resource: Resource,
}

/// How pool `sender` (`pool/base`) names itself to another robot's pool: with its robot
/// (`rolloottori/pool/base`), so replies on that pool's channel are told apart from those to the
/// other robot's own pool of the same name.
pub fn remote_sender(robot: &str, sender: &str) -> String {
    format!("{robot}/{sender}")
}

/// A message of pool `me` (as `sender`) to another pool, and where it goes; `None` for a pool
/// that is no name.
pub fn to_pool(
    life: u64,
    me: Me<'_>,
    sender: &str,
    request: (u64, u32),
    message: Outgoing,
) -> Option<(Dest, PoolCommand)> {
    let to = PoolAddress::parse(message.pool(), me.robot)?;
    let dest = Dest {
        robot: to.robot.map(str::to_string),
        resource: to.resource,
    };
    let sender = match to.robot {
        Some(_) => remote_sender(me.robot, sender),
        None => sender.to_string(),
    };
    let mut cmd = PoolCommand {
        life,
        id: request.0,
        attempt: request.1,
        sender: text(&sender),
        ..Default::default()
    };
    match message {
        Outgoing::AddRemote {
            file,
            origin,
            params,
            event_object,
            ..
        } => {
            cmd.kind = PoolCommandKind::AddRemoteAction.into();
            cmd.file = text(&file);
            cmd.event_object = event_object.unwrap_or(0);
            cmd.origin = origin_to_wire(&origin, me);
            push_params(&mut cmd.params, &params);
        }
        Outgoing::RemoveRemote { origin, .. } => {
            cmd.kind = PoolCommandKind::RemoveRemoteAction.into();
            cmd.origin = origin_to_wire(&origin, me);
        }
        Outgoing::TaskNotice { task, notice, .. } => {
            cmd.kind = PoolCommandKind::TaskNotice.into();
            cmd.origin = RemoteOrigin {
                robot: text(me.robot),
                pool: me.resource,
                task_id: task,
                ..Default::default()
            };
            cmd.notice = match notice {
                TaskNotice::Paused => TASK_PAUSED,
                TaskNotice::Resumed => TASK_RESUMED,
                TaskNotice::Removed => TASK_REMOVED,
            };
        }
        Outgoing::Notice { origin, notice } => {
            cmd.kind = PoolCommandKind::RemoteNotice.into();
            cmd.origin = origin_to_wire(&origin, me);
            cmd.notice = (NOTICES.iter())
                .find(|(n, _)| *n == notice)
                .map_or(0, |(_, w)| *w);
        }
    }
    Some((dest, cmd))
}

/// The reply to a command, as its sender reads it.
pub fn reply(life: u64, r: &Reply) -> PoolReply {
    let mut w = PoolReply {
        life,
        id: r.meta.id,
        sender: text(&r.meta.sender),
        kind: r.kind.into(),
        attempt: r.attempt,
        status: r.status.into(),
        message: Message::new(&r.message),
        ..Default::default()
    };
    let ids: &[u64] = match r.kind {
        // The Action it made, then the Task it is in.
        PoolCommandKind::AddAction | PoolCommandKind::AddRemoteAction if !r.ids.is_empty() => {
            w.action_id = r.ids[0];
            &r.ids[1..]
        }
        _ => &r.ids,
    };
    for id in ids {
        if w.task_ids.push(*id).is_err() {
            break;
        }
    }
    w
}

/// The pool's status: its state, counts, the running Action and its stage, selections.
pub fn status(life: u64, stamp: Stamp, seq: u64, me: Resource, driver: &Driver) -> PoolStatus {
    let pool = driver.pool();
    let running = pool.running();
    let running_def = running.and_then(|r| pool.action(r.action));
    PoolStatus {
        life,
        stamp,
        seq,
        resource: me,
        state: match (pool.is_robot_paused(), pool.is_paused()) {
            (true, _) => PoolRunState::RobotPaused.into(),
            (false, true) => PoolRunState::Paused.into(),
            (false, false) => PoolRunState::Running.into(),
        },
        tasks: u32::try_from(pool.task_count()).unwrap_or(u32::MAX),
        actions: u32::try_from(pool.action_count()).unwrap_or(u32::MAX),
        running_task: running_def.map_or(0, |a| a.task),
        running_action: running.map_or(0, |r| r.action),
        running_name: Name::new(running_def.map_or("", |a| a.def.name.as_str())),
        stage: match running.map(|r| r.stage) {
            None => ActionStage::Idle.into(),
            Some(Stage::Reserving) => ActionStage::Reserving.into(),
            Some(Stage::ElStart) => ActionStage::ElStart.into(),
            Some(Stage::Plan | Stage::MutualHold) => ActionStage::Plan.into(),
            Some(Stage::ElFinal) => ActionStage::ElFinal.into(),
        },
        stage_since: Stamp::from_secs_f64(running.map_or(0.0, |r| r.stage_since.max(0.0))),
        selections: pool.selections(),
        last_selection_us: driver.last_selection_us() as f32,
        t_ave_s: pool.t_ave(),
    }
}

fn push_params<const N: usize>(into: &mut List<ParamArg, N>, params: &[(String, String)]) {
    for (k, v) in params {
        if into
            .push(ParamArg {
                name: text(k),
                value: text(v),
            })
            .is_err()
        {
            tracing::warn!("more than {N} parameters; `{k}` and later ones dropped");
            break;
        }
    }
}
/// The standard deviations of a Target's `sigma` (variances, Table 6.3) as a tolerance; a
/// negative variance leaves that coordinate free (−1). Without `sigma`, `default`.
fn tolerance(sigma: Option<[f64; 3]>, default: [f64; 3]) -> [f64; 3] {
    sigma
        .unwrap_or(default)
        .map(|v| if v < 0.0 { -1.0 } else { v.sqrt() })
}

/// The base's reservation: go to the Target's pose (or object) within its `sigma`.
pub fn base_goto(life: u64, id: u64, target: &Target) -> BaseCommand {
    let t = tolerance(target.sigma, [0.1, 0.1, -1.0]);
    BaseCommand {
        life,
        id,
        kind: BaseCommandKind::Goto.into(),
        target: pose(target.location),
        object: target.object.unwrap_or(0),
        tolerance: Pose2 {
            x: t[0],
            y: t[1],
            theta: t[2],
        },
    }
}

/// The PTU's reservation: point at the Target's object, or at its (pan, tilt, zoom) within its
/// `sigma` (without one, exactly there).
pub fn ptu_point(life: u64, id: u64, target: &Target) -> PtuCommand {
    let l = target.location.unwrap_or([0.0, 0.0, 1.0]);
    let t = tolerance(target.sigma, [0.0; 3]);
    PtuCommand {
        life,
        id,
        kind: if target.object.is_some() {
            PtuCommandKind::PointObject.into()
        } else {
            PtuCommandKind::PointAngles.into()
        },
        pan: l[0],
        tilt: l[1],
        zoom: l[2],
        object: target.object.unwrap_or(0),
        tolerance: Point3 {
            x: t[0],
            y: t[1],
            z: t[2],
        },
        ..Default::default()
    }
}

/// The arm's reservation: point the tool at the Target's object, or put its tip at the Target's
/// world point (x, y, z) within its `sigma` (the largest, as a distance; without one, 1 cm).
pub fn arm_reserve(life: u64, id: u64, target: &Target) -> ArmCommand {
    let l = target.location.unwrap_or([0.0; 3]);
    let t = tolerance(target.sigma, [0.0; 3]);
    ArmCommand {
        life,
        id,
        kind: if target.object.is_some() {
            ArmCommandKind::PointObject.into()
        } else {
            ArmCommandKind::MoveTo.into()
        },
        point: Point3 {
            x: l[0],
            y: l[1],
            z: l[2],
        },
        object: target.object.unwrap_or(0),
        tolerance: t.iter().copied().fold(0.0, f64::max),
        ..Default::default()
    }
}

/// A halt of whatever the arm is doing for this pool.
pub fn arm_stop(life: u64, id: u64) -> ArmCommand {
    ArmCommand {
        life,
        id,
        kind: ArmCommandKind::Stop.into(),
        ..Default::default()
    }
}

/// A heartbeat for arm-control's deadman.
pub fn arm_heartbeat(life: u64) -> ArmCommand {
    ArmCommand {
        life,
        kind: ArmCommandKind::Heartbeat.into(),
        ..Default::default()
    }
}

/// A Target's location as a pose (missing: the origin).
pub fn pose(l: Option<[f64; 3]>) -> Pose2 {
    let l = l.unwrap_or([0.0; 3]);
    Pose2 {
        x: l[0],
        y: l[1],
        theta: l[2],
    }
}

/// A halt of whatever the base is doing for this pool.
pub fn base_stop(life: u64, id: u64) -> BaseCommand {
    BaseCommand {
        life,
        id,
        kind: BaseCommandKind::Stop.into(),
        ..Default::default()
    }
}

/// A heartbeat for base-control's deadman.
pub fn base_heartbeat(life: u64) -> BaseCommand {
    BaseCommand {
        life,
        kind: BaseCommandKind::Heartbeat.into(),
        ..Default::default()
    }
}

/// A halt of whatever the PTU is doing for this pool.
pub fn ptu_stop(life: u64, id: u64) -> PtuCommand {
    PtuCommand {
        life,
        id,
        kind: PtuCommandKind::Stop.into(),
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn me(resource: &'static str) -> Me<'static> {
        Me {
            robot: "rolloottori",
            resource: Resource::named(resource),
        }
    }

    #[test]
    fn the_base_reserves_within_the_targets_sigma_as_standard_deviations() {
        let t = Target {
            object: None,
            location: Some([1.0, 2.0, 0.5]),
            sigma: Some([0.04, 0.09, -1.0]),
        };
        let c = base_goto(7, 3, &t);
        assert_eq!(c.kind, BaseCommandKind::Goto);
        assert_eq!((c.target.x, c.target.y, c.target.theta), (1.0, 2.0, 0.5));
        assert!((c.tolerance.x - 0.2).abs() < 1e-12);
        assert!((c.tolerance.y - 0.3).abs() < 1e-12);
        assert_eq!(c.tolerance.theta, -1.0, "a negative variance leaves θ free");
    }

    #[test]
    fn the_ptu_points_at_an_object_when_the_target_names_one_else_at_its_angles() {
        let at_object = Target {
            object: Some(42),
            location: None,
            sigma: None,
        };
        let c = ptu_point(1, 2, &at_object);
        assert_eq!(
            (c.kind.known(), c.object),
            (PtuCommandKind::PointObject, 42)
        );
        let at_angles = Target {
            object: None,
            location: Some([0.3, -0.2, 2.0]),
            sigma: None,
        };
        let c = ptu_point(1, 2, &at_angles);
        assert_eq!(c.kind, PtuCommandKind::PointAngles);
        assert_eq!((c.pan, c.tilt, c.zoom), (0.3, -0.2, 2.0));
        assert_eq!(c.tolerance, Point3::default(), "no sigma: exactly there");
    }

    /// Table 6.3: the PTU pool reserves within the Target's `sigma` too, as the base does.
    #[test]
    fn table_6_3_the_ptu_reserves_within_the_targets_sigma() {
        let t = Target {
            object: None,
            location: Some([0.3, -0.2, 2.0]),
            sigma: Some([0.0025, 0.01, -1.0]),
        };
        let c = ptu_point(1, 2, &t);
        assert!((c.tolerance.x - 0.05).abs() < 1e-12 && (c.tolerance.y - 0.1).abs() < 1e-12);
        assert_eq!(
            c.tolerance.z, -1.0,
            "a negative variance leaves the zoom free"
        );
    }

    #[test]
    fn every_remote_mode_crosses_the_wire_and_an_unknown_one_is_refused() {
        for (mode, _) in MODES {
            let o = Origin {
                pool: "ptu".into(),
                task: 4,
                action: 9,
                mode,
            };
            let back = origin_from_wire(&origin_to_wire(&o, me("base")), "rolloottori")
                .expect("known mode");
            assert_eq!((back.pool.as_str(), back.task, back.action), ("ptu", 4, 9));
            assert_eq!(back.mode, mode);
        }
        let hostile = RemoteOrigin {
            mode: 7,
            ..Default::default()
        };
        let e = origin_from_wire(&hostile, "rolloottori").expect_err("mode 7 is no mode");
        assert!(e.contains("no remote mode 7"), "{e}");
    }

    /// §5.6.1 across robots: Rolloottori's base pool sends a remote Action to `mary/base`; the
    /// command goes to MARY's pool with the sender and origin naming Rolloottori, MARY's pool
    /// reads the origin as `rolloottori/base`, and its notice back reaches Rolloottori's own
    /// `base`.
    #[test]
    fn a_remote_action_to_another_robot_names_its_origins_robot_both_ways() {
        let sent = Outgoing::AddRemote {
            pool: "mary/base".into(),
            file: "LookAndDwell.xml".into(),
            origin: Origin {
                pool: "base".into(),
                task: 3,
                action: 8,
                mode: RemoteMode::Mutual,
            },
            params: Vec::new(),
            event_object: None,
        };
        let (dest, c) = to_pool(1, me("base"), "pool/base", (5, 0), sent).expect("a pool");
        assert_eq!(
            (dest.robot.as_deref(), dest.resource.as_str()),
            (Some("mary"), "base")
        );
        assert_eq!(c.sender.as_str(), "rolloottori/pool/base");
        assert_eq!(
            (c.origin.robot.as_str(), c.origin.pool.as_str()),
            ("rolloottori", "base")
        );
        let at_mary = origin_from_wire(&c.origin, "mary").expect("origin");
        assert_eq!(at_mary.pool, "rolloottori/base");
        // MARY's notice back: to Rolloottori's pool, read there as its own `base`.
        let mary = Me {
            robot: "mary",
            resource: Resource::named("base"),
        };
        let notice = Outgoing::Notice {
            origin: at_mary,
            notice: RemoteNotice::Done,
        };
        let (dest, n) = to_pool(2, mary, "pool/base", (9, 0), notice).expect("a pool");
        assert_eq!(dest.robot.as_deref(), Some("rolloottori"));
        assert_eq!(n.sender.as_str(), "mary/pool/base");
        let back = origin_from_wire(&n.origin, "rolloottori").expect("origin");
        assert_eq!((back.pool.as_str(), back.task, back.action), ("base", 3, 8));
        // Within one robot nothing changes: no robot in the sender, the pool by its Resource.
        let local = Outgoing::RemoveRemote {
            pool: "ptu".into(),
            origin: back,
        };
        let (dest, l) = to_pool(1, me("base"), "pool/base", (6, 0), local).expect("a pool");
        assert_eq!((dest.robot, l.sender.as_str()), (None, "pool/base"));
        // A robot in an origin that is no name is refused, not taken as a pool.
        let mut hostile = c.origin;
        hostile.robot = text("ma/ry");
        assert!(origin_from_wire(&hostile, "mary").is_err());
    }

    /// The shipped library, loaded as a pool loads it.
    fn shipped() -> impl Fn(&str) -> Result<Document, String> {
        let mut registry = tasks::Registry::new();
        executor::register_utasks(&mut registry);
        event_listener::register_el_kinds(&mut registry);
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tasks/library");
        let files = tasks::load::LibraryFiles::new([dir], registry);
        move |f| files.load(f).map(|d| (*d).clone())
    }

    fn cmd(kind: PoolCommandKind, file: &str) -> PoolCommand {
        PoolCommand {
            kind: kind.into(),
            file: file.into(),
            ..Default::default()
        }
    }

    #[test]
    fn a_task_is_added_with_every_action_it_names_and_a_file_of_another_kind_is_refused() {
        let load = shipped();
        let c = cmd(PoolCommandKind::AddTask, "TextureWallSegment.xml");
        match command(&c, me("base"), &load) {
            Ok(Command::AddTask {
                actions, instances, ..
            }) => {
                assert!(
                    actions.contains_key("ComputeImagePoses.xml"),
                    "{:?}",
                    actions.keys()
                );
                assert_eq!(instances, 1, "at least one instance");
            }
            other => panic!("{other:?}"),
        }
        let not_a_task = cmd(PoolCommandKind::AddTask, "WallPicture.xml");
        let e = command(&not_a_task, me("base"), &load).expect_err("an Action");
        assert_eq!(e, "`WallPicture.xml` is not a Task");
        let not_an_el = cmd(PoolCommandKind::AddEl, "WallPicture.xml");
        assert!(command(&not_an_el, me("base"), &load).is_err());
        let missing = cmd(PoolCommandKind::AddAction, "NoSuch.xml");
        assert!(command(&missing, me("base"), &load).is_err());
    }

    #[test]
    fn a_notice_severity_or_mode_that_means_nothing_is_refused() {
        let load = shipped();
        let mut c = cmd(PoolCommandKind::ActionError, "");
        c.notice = 99;
        let e = command(&c, me("ptu"), &load).expect_err("no severity 99");
        assert_eq!(e, "no error severity 99");
        c.kind = PoolCommandKind::TaskNotice.into();
        assert_eq!(
            command(&c, me("ptu"), &load).expect_err("no notice"),
            "no Task notice 99"
        );
        c.kind = PoolCommandKind::RemoteNotice.into();
        c.origin.mode = MODE_MUTUAL;
        assert_eq!(
            command(&c, me("ptu"), &load).expect_err("no notice"),
            "no remote notice 99"
        );
        c.notice = NOTICE_DONE;
        assert!(matches!(
            command(&c, me("ptu"), &load),
            Ok(Command::RemoteNotice {
                notice: RemoteNotice::Done,
                ..
            })
        ));
    }

    #[test]
    fn an_action_an_el_of_another_pools_task_adds_follows_that_task() {
        let load = shipped();
        let mut c = cmd(PoolCommandKind::AddAction, "TrackHuman.xml");
        c.origin = RemoteOrigin {
            pool: Resource::named("base"),
            task_id: 12,
            ..Default::default()
        };
        match command(&c, me("ptu"), &load) {
            Ok(Command::AddAction {
                from_task, task, ..
            }) => {
                assert_eq!((from_task, task), (Some(("base".to_string(), 12)), None));
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn answers_for_another_pool_or_sender_and_presence_with_no_state_are_not_taken() {
        let r = ElReply {
            pool: Resource::named("base"),
            ..Default::default()
        };
        assert!(el_reply(&r, Resource::named("ptu")).is_none());
        assert!(el_reply(&r, Resource::named("base")).is_some());
        let rep = PoolReply {
            sender: text("executor-base"),
            ..Default::default()
        };
        assert!(pool_reply("ptu", &rep, "pool/base").is_none());
        let p = ipc_types::Presence {
            state: 9,
            ..Default::default()
        };
        assert!(presence(&p).is_err());
    }

    #[test]
    fn an_added_actions_reply_carries_the_action_then_its_task() {
        let r = Reply {
            meta: crate::pool::CommandMeta {
                sender: "apctl".into(),
                id: 5,
            },
            kind: PoolCommandKind::AddAction,
            attempt: 1,
            status: ReplyStatus::Ok,
            ids: vec![40, 7],
            message: String::new(),
        };
        let w = reply(3, &r);
        assert_eq!(
            (w.action_id, w.task_ids.as_slice(), w.id),
            (40, &[7][..], 5)
        );
    }
}
