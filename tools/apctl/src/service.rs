//! `apctl service list | restart | stop | start`: the launcher's supervised services while the
//! robot runs — restart one (e.g. to swap in a rebuilt binary) while the rest keeps running.

use std::time::Duration;

use anyhow::{anyhow, bail};
use ipc_types::launch::{LaunchCommand, LaunchCommandKind, LaunchReply, ServiceListing};
use ipc_types::pool::PoolListingHeader;
use ipc_types::{Name, ReplyStatus};
use runtime::channel::{Receiver, Sender, SliceReceiver};

use crate::connect::{Robot, RobotArgs};

#[derive(Debug, clap::Subcommand)]
pub enum ServiceCmd {
    /// Every service with its state, pid and restarts.
    List {
        #[arg(long)]
        json: bool,
    },
    /// Stop a service and start it again at once (its binary is read anew).
    Restart { name: String },
    /// Stop a service and keep it stopped, whatever its restart policy.
    Stop { name: String },
    /// Start a stopped or failed service.
    Start { name: String },
}

/// Asks the launcher to publish its listing (a new reader gets it on the next publish) and reads it.
pub fn listing(robot: &Robot) -> anyhow::Result<ServiceListing> {
    let rx: SliceReceiver<PoolListingHeader> =
        SliceReceiver::open(&robot.node, &robot.names.launch_status())
            .map_err(|e| anyhow!("{}: {e}", robot.not_running("the launcher")))?;
    send(robot, LaunchCommandKind::List, "")?;
    let mut got = None;
    rx.wait_until(Duration::from_secs(3), |_, bytes| {
        got = ipc_types::codec::decode::<ServiceListing>(bytes).ok();
        got.is_some()
    })?;
    got.ok_or_else(|| {
        anyhow!(
            "{} (no listing within 3 s)",
            robot.not_running("the launcher")
        )
    })
}

pub fn run(args: &RobotArgs, cmd: &ServiceCmd) -> anyhow::Result<()> {
    let robot = Robot::connect(args)?;
    let (kind, name) = match cmd {
        ServiceCmd::List { json } => {
            let l = listing(&robot)?;
            if *json {
                println!("{}", serde_json::to_string_pretty(&l.services)?);
            } else {
                println!(
                    "{:<18} {:<16} {:<11} {:>8} {:>8}",
                    "service", "program", "state", "pid", "restarts"
                );
                for s in &l.services {
                    println!(
                        "{:<18} {:<16} {:<11} {:>8} {:>8}",
                        s.name,
                        s.program,
                        s.state,
                        s.pid.map_or("-".into(), |p| p.to_string()),
                        s.restarts
                    );
                }
            }
            return Ok(());
        }
        ServiceCmd::Restart { name } => (LaunchCommandKind::Restart, name),
        ServiceCmd::Stop { name } => (LaunchCommandKind::Stop, name),
        ServiceCmd::Start { name } => (LaunchCommandKind::Start, name),
    };
    println!("{}", send(&robot, kind, name)?);
    Ok(())
}

/// Sends one command to the launcher; its answer's message.
fn send(robot: &Robot, kind: LaunchCommandKind, name: &str) -> anyhow::Result<String> {
    let tx: Sender<LaunchCommand> = Sender::open(&robot.node, &robot.names.launch_command())
        .map_err(|e| anyhow!("{}: {e}", robot.not_running("the launcher")))?;
    let rx: Receiver<LaunchReply> = Receiver::open(&robot.node, &robot.names.launch_reply())?;
    let cmd = LaunchCommand {
        life: robot.life,
        id: robot.next_id(),
        kind: kind.into(),
        service: Name::new(name),
    };
    // The launcher carries a command out once: no resend (a second restart would restart twice).
    let reply =
        crate::command::exchange_once(robot, &tx, &rx, &cmd, "the launcher", |r| r.id == cmd.id)?;
    if reply.status != ReplyStatus::Ok {
        bail!("{}", reply.message.as_str());
    }
    Ok(reply.message.as_str().to_string())
}
