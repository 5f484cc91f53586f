//! Commanding a pool (thesis §5.7): add, pause, resume and remove Tasks and Actions, pause and
//! resume a pool or the whole robot. Each command carries an id; the pool answers once its new
//! state is on disk.

use std::fmt::Debug;
use std::time::Duration;

use anyhow::{anyhow, bail};
use iceoryx2::prelude::ZeroCopySend;
use ipc_types::pool::{ParamArg, PoolCommand, PoolCommandKind, PoolReply, TargetArg};
use ipc_types::{Name, ReplyStatus, Resource};
use runtime::channel::{Receiver, Sender};

use crate::connect::{Robot, RobotArgs, parse_resource};

#[derive(Debug, clap::Subcommand)]
pub enum TaskCmd {
    /// Add a Task file from the pool's library (several instances with --instances).
    Add {
        file: String,
        #[command(flatten)]
        opts: AddOpts,
        #[arg(long, default_value_t = 1)]
        instances: u32,
        /// A Target's world-model object: NAME=ID (repeatable).
        #[arg(long = "target", value_parser = parse_target)]
        targets: Vec<(String, u64)>,
    },
    /// The pool's Tasks (as `apctl pool status`).
    List {
        #[arg(long, default_value = "base", value_parser = parse_resource)]
        pool: Resource,
        #[arg(long)]
        json: bool,
    },
    /// Pause a Task (§5.7.2): its running Action is aborted and put back undone, its Actions are
    /// left out of selection, its ELs keep watching; what they add waits, in any pool.
    Pause(Id),
    /// Resume a paused Task: its Actions are selectable again.
    Resume(Id),
    /// Remove a Task (§5.7.3): its running Action is aborted, its Actions and ELs go, and so do
    /// the Actions its ELs added to other pools.
    Remove(Id),
}

#[derive(Debug, clap::Subcommand)]
pub enum ActionCmd {
    /// Add an Action file: to a Task (--task), or in a placeholder Task of its own.
    Add {
        file: String,
        #[command(flatten)]
        opts: AddOpts,
        #[arg(long)]
        task: Option<u64>,
    },
    /// Remove an Action from its pool (aborted first when it runs).
    Remove(Id),
}

#[derive(Debug, clap::Args)]
pub struct AddOpts {
    #[arg(long, default_value = "base", value_parser = parse_resource)]
    pub pool: Resource,
    /// Overrides the file's priority.
    #[arg(long)]
    pub priority: Option<f64>,
    /// A parameter value: NAME=VALUE (repeatable); overrides the files' values.
    #[arg(long = "param", value_parser = parse_param)]
    pub params: Vec<(String, String)>,
}

#[derive(Debug, clap::Args)]
pub struct Id {
    /// The Task's or Action's id in its pool (`apctl pool status` lists them).
    pub id: u64,
    /// The pool that holds it: base or ptu.
    #[arg(long, default_value = "base", value_parser = parse_resource)]
    pub pool: Resource,
}

fn parse_param(s: &str) -> Result<(String, String), String> {
    s.split_once('=')
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .ok_or_else(|| format!("`{s}` is not NAME=VALUE"))
}

fn parse_target(s: &str) -> Result<(String, u64), String> {
    let (k, v) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}` is not NAME=ID"))?;
    let id = v
        .parse()
        .map_err(|_| format!("`{v}` is not an object id"))?;
    Ok((k.to_string(), id))
}

const RESEND_AFTER: Duration = Duration::from_secs(2);
const RESENDS: u32 = 5;

/// Sends one command and waits for its reply.
pub fn send(robot: &Robot, pool: Resource, mut cmd: PoolCommand) -> anyhow::Result<PoolReply> {
    let pool = robot.pool(pool)?;
    let what = format!("the {} pool", pool.as_str());
    let tx: Sender<PoolCommand> = Sender::open(&robot.node, &robot.names.pool_command(pool))
        .map_err(|e| anyhow!("{}: {e}", robot.not_running(&what)))?;
    let rx: Receiver<PoolReply> = Receiver::open(&robot.node, &robot.names.pool_reply(pool))
        .map_err(|e| anyhow!("{}: {e}", robot.not_running(&what)))?;
    let sender = format!("apctl-{}", std::process::id());
    cmd.sender = Name::new(&sender);
    cmd.life = robot.life;
    cmd.id = robot.next_id();
    let id = cmd.id;
    exchange_marked(
        robot,
        &tx,
        &rx,
        &cmd,
        &what,
        |r: &PoolReply| r.id == id && r.sender.as_str() == sender,
        |c: &mut PoolCommand, n| c.attempt = n,
    )
}

/// Sends `cmd` and waits for the reply `is_reply` recognises. A reply can be lost while a service
/// is still starting, so the same command (same id) is sent again; the services answer a repeat
/// with what they answered the first time and do not carry it out twice.
pub fn exchange<C, R>(
    robot: &Robot,
    tx: &Sender<C>,
    rx: &Receiver<R>,
    cmd: &C,
    what: &str,
    is_reply: impl Fn(&R) -> bool,
) -> anyhow::Result<R>
where
    C: ZeroCopySend + Debug + Clone + 'static,
    R: ZeroCopySend + Debug + Clone + ipc_types::wire::Checked + 'static,
{
    exchange_marked(robot, tx, rx, cmd, what, is_reply, |_, _| {})
}

/// Like [`exchange`], marking each send of the command with its attempt (0, 1, …), so a receiver
/// can tell a repeat from a fresh command that happens to share an id.
pub fn exchange_marked<C, R>(
    robot: &Robot,
    tx: &Sender<C>,
    rx: &Receiver<R>,
    cmd: &C,
    what: &str,
    is_reply: impl Fn(&R) -> bool,
    mark: impl Fn(&mut C, u32),
) -> anyhow::Result<R>
where
    C: ZeroCopySend + Debug + Clone + 'static,
    R: ZeroCopySend + Debug + Clone + ipc_types::wire::Checked + 'static,
{
    exchange_with(
        robot,
        tx,
        rx,
        cmd,
        what,
        is_reply,
        mark,
        RESENDS,
        RESEND_AFTER,
    )
}

/// Like [`exchange`], for a service that does not recognise repeats: sent once, answered within
/// 10 s.
pub fn exchange_once<C, R>(
    robot: &Robot,
    tx: &Sender<C>,
    rx: &Receiver<R>,
    cmd: &C,
    what: &str,
    is_reply: impl Fn(&R) -> bool,
) -> anyhow::Result<R>
where
    C: ZeroCopySend + Debug + Clone + 'static,
    R: ZeroCopySend + Debug + Clone + ipc_types::wire::Checked + 'static,
{
    exchange_with(
        robot,
        tx,
        rx,
        cmd,
        what,
        is_reply,
        |_, _| {},
        1,
        Duration::from_secs(10),
    )
}

/// How long a command waits for its service's receiver to be there (a service just started
/// opens its ports a moment after it says it runs).
const RECEIVER_GRACE: Duration = Duration::from_secs(2);

/// Sends `cmd`; when nobody receives it yet, looks again for a while. False: still nobody.
fn send_when_heard<C: ZeroCopySend + Debug + Clone + 'static>(
    tx: &Sender<C>,
    cmd: &C,
) -> anyhow::Result<bool> {
    let deadline = std::time::Instant::now() + RECEIVER_GRACE;
    loop {
        if tx.send(cmd.clone())? > 0 {
            return Ok(true);
        }
        if std::time::Instant::now() >= deadline {
            return Ok(false);
        }
        std::thread::sleep(Duration::from_millis(50));
        tx.refresh()?;
    }
}

#[allow(clippy::too_many_arguments)]
fn exchange_with<C, R>(
    robot: &Robot,
    tx: &Sender<C>,
    rx: &Receiver<R>,
    cmd: &C,
    what: &str,
    is_reply: impl Fn(&R) -> bool,
    mark: impl Fn(&mut C, u32),
    sends: u32,
    wait: Duration,
) -> anyhow::Result<R>
where
    C: ZeroCopySend + Debug + Clone + 'static,
    R: ZeroCopySend + Debug + Clone + ipc_types::wire::Checked + 'static,
{
    let mut reply = None;
    for attempt in 0..sends {
        let mut cmd = cmd.clone();
        mark(&mut cmd, attempt);
        if !send_when_heard(tx, &cmd)? {
            bail!("{} (nobody receives its commands)", robot.not_running(what));
        }
        rx.wait_until(wait, |r| {
            if is_reply(r) {
                reply = Some(r.clone());
            }
            reply.is_some()
        })?;
        if let Some(r) = reply {
            return Ok(r);
        }
    }
    bail!(
        "{what} did not answer within {} s",
        (wait * sends).as_secs()
    )
}

fn base(kind: PoolCommandKind) -> PoolCommand {
    PoolCommand {
        kind: kind.into(),
        instances: 1,
        ..Default::default()
    }
}

fn with_opts(mut cmd: PoolCommand, file: &str, o: &AddOpts) -> anyhow::Result<PoolCommand> {
    cmd.file = file.into();
    if let Some(p) = o.priority {
        cmd.priority = p;
        cmd.has_priority = true.into();
    }
    for (k, v) in &o.params {
        cmd.params
            .push(ParamArg {
                name: Name::new(k),
                value: v.as_str().into(),
            })
            .map_err(|_| anyhow!("at most {} parameters", ipc_types::pool::MAX_PARAMS))?;
    }
    Ok(cmd)
}

fn report(r: &PoolReply, done: &str) -> anyhow::Result<()> {
    match r.status.known() {
        ReplyStatus::Ok | ReplyStatus::Duplicate => {
            let ids: Vec<String> = r.task_ids.iter().map(u64::to_string).collect();
            if r.action_id != 0 {
                println!("{done}: {} (in Task {})", r.action_id, ids.join(", "));
            } else if ids.is_empty() {
                println!("{done}");
            } else {
                println!("{done}: {}", ids.join(", "));
            }
            Ok(())
        }
        ReplyStatus::Rejected => bail!("refused: {}", r.message),
    }
}

pub fn task(args: &RobotArgs, cmd: &TaskCmd) -> anyhow::Result<()> {
    if let TaskCmd::List { pool, json } = cmd {
        return crate::pool::run(
            args,
            &crate::pool::PoolCmd::Status(crate::pool::Show {
                pool: *pool,
                json: *json,
            }),
        );
    }
    let robot = Robot::connect(args)?;
    match cmd {
        TaskCmd::Add {
            file,
            opts,
            instances,
            targets,
        } => {
            let mut c = with_opts(base(PoolCommandKind::AddTask), file, opts)?;
            c.instances = (*instances).max(1);
            for (name, object) in targets {
                c.targets
                    .push(TargetArg {
                        name: Name::new(name),
                        object: *object,
                    })
                    .map_err(|_| anyhow!("at most {} targets", ipc_types::pool::MAX_TARGETS))?;
            }
            report(&send(&robot, opts.pool, c)?, "added Task")
        }
        TaskCmd::Pause(id) => task_op(&robot, id, PoolCommandKind::PauseTask, "paused Task"),
        TaskCmd::Resume(id) => task_op(&robot, id, PoolCommandKind::ResumeTask, "resumed Task"),
        TaskCmd::Remove(id) => task_op(&robot, id, PoolCommandKind::RemoveTask, "removed Task"),
        TaskCmd::List { .. } => Ok(()),
    }
}

fn task_op(robot: &Robot, id: &Id, kind: PoolCommandKind, done: &str) -> anyhow::Result<()> {
    let mut c = base(kind);
    c.task_id = id.id;
    report(&send(robot, id.pool, c)?, done)
}

pub fn action(args: &RobotArgs, cmd: &ActionCmd) -> anyhow::Result<()> {
    let robot = Robot::connect(args)?;
    match cmd {
        ActionCmd::Add { file, opts, task } => {
            let mut c = with_opts(base(PoolCommandKind::AddAction), file, opts)?;
            c.task_id = task.unwrap_or(0);
            report(&send(&robot, opts.pool, c)?, "added Action")
        }
        ActionCmd::Remove(id) => {
            let mut c = base(PoolCommandKind::RemoveAction);
            c.action_id = id.id;
            report(&send(&robot, id.pool, c)?, "removed Action")
        }
    }
}

/// `apctl pool pause|resume` and `apctl robot pause|resume`.
/// `apctl pool snapshot`: the pool writes its state file and names it.
pub fn snapshot(args: &RobotArgs, pool: Resource) -> anyhow::Result<()> {
    let robot = Robot::connect(args)?;
    let r = send(&robot, pool, base(PoolCommandKind::Snapshot))?;
    match r.status.known() {
        ReplyStatus::Ok | ReplyStatus::Duplicate => {
            println!("{}", r.message.as_str());
            Ok(())
        }
        ReplyStatus::Rejected => bail!("refused: {}", r.message),
    }
}

/// Pauses or resumes `pools`; none named: every pool of the robot.
pub fn pause(
    args: &RobotArgs,
    pools: &[Resource],
    kind: PoolCommandKind,
    done: &str,
) -> anyhow::Result<()> {
    let robot = Robot::connect(args)?;
    let pools = if pools.is_empty() {
        robot.pools()
    } else {
        pools.to_vec()
    };
    for p in &pools {
        report(
            &send(&robot, *p, base(kind))?,
            &format!("{done} {}", p.as_str()),
        )?;
    }
    Ok(())
}
