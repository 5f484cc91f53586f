//! `apctl el list | add | remove`: every EL instance with the Task and Action that own it, and
//! a person's own ELs on a Task (§5.3, the EL GUI of Fig. 6.12). An EL is added through the pool
//! of its Task, which wants it running from then on (and tells a restarted event-listener so).

use std::time::Duration;

use anyhow::{Context, bail};
use ipc_types::listing::ElListing;
use ipc_types::pool::{PoolCommand, PoolCommandKind, PoolListingHeader, PoolReply};
use ipc_types::{ReplyStatus, Resource};
use runtime::channel::SliceReceiver;

use crate::connect::{Robot, RobotArgs, parse_resource};

#[derive(Debug, clap::Subcommand)]
pub enum ElCmd {
    /// Every EL instance: its pool, Task, Action, id, kind, threshold, object and firings.
    List {
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Start an EL file from the library on a Task, independent of its Actions; it runs until
    /// removed or the Task ends.
    Add {
        file: String,
        /// The Task it belongs to.
        #[arg(long)]
        task: u64,
        /// The pool that holds the Task: base or ptu.
        #[arg(long, default_value = "base", value_parser = parse_resource)]
        pool: Resource,
        /// Its id in the Task (default: one more than the Task's largest).
        #[arg(long)]
        el_id: Option<u64>,
    },
    /// Stop EL `--el-id` of a Task.
    Remove {
        #[arg(long)]
        task: u64,
        #[arg(long)]
        el_id: u64,
        #[arg(long, default_value = "base", value_parser = parse_resource)]
        pool: Resource,
    },
}

/// The event-listener's latest listing.
pub fn fetch(robot: &Robot, wait: Duration) -> anyhow::Result<ElListing> {
    let rx: SliceReceiver<PoolListingHeader> =
        SliceReceiver::open(&robot.node, &robot.names.el_listing())
            .map_err(|e| anyhow::anyhow!("{}: {e}", robot.not_running("the event-listener")))?;
    let mut body = None;
    rx.wait_until(wait, |_, b| {
        body = Some(b.to_vec());
        true
    })?;
    let Some(body) = body else {
        bail!(
            "{} (no listing within {} s)",
            robot.not_running("the event-listener"),
            wait.as_secs()
        );
    };
    ipc_types::codec::decode(&body).context("decoding the EL listing")
}

/// The id a new EL of Task `task` of `pool` gets: one more than the largest it has.
pub fn next_el_id(listing: Option<&ElListing>, pool: Resource, task: u64) -> u64 {
    listing
        .into_iter()
        .flat_map(|l| &l.els)
        .filter(|e| e.pool == pool.as_str() && e.task == task)
        .map(|e| e.el_id)
        .max()
        .unwrap_or(0)
        + 1
}

/// The pool command that starts `file` as EL `el_id` of Task `task`.
pub fn add_command(file: &str, task: u64, el_id: u64) -> PoolCommand {
    PoolCommand {
        kind: PoolCommandKind::AddEl.into(),
        file: file.into(),
        task_id: task,
        el_id,
        instances: 1,
        ..Default::default()
    }
}

/// The pool command that stops EL `el_id` of Task `task`.
pub fn remove_command(task: u64, el_id: u64) -> PoolCommand {
    PoolCommand {
        kind: PoolCommandKind::RemoveEl.into(),
        task_id: task,
        el_id,
        instances: 1,
        ..Default::default()
    }
}

/// What a person reads of a pool's answer to an EL command.
pub fn outcome(r: &PoolReply, done: &str) -> Result<String, String> {
    match r.status.known() {
        ReplyStatus::Ok | ReplyStatus::Duplicate => Ok(done.to_string()),
        _ => Err(format!("refused: {}", r.message.as_str())),
    }
}

pub fn run(args: &RobotArgs, cmd: &ElCmd) -> anyhow::Result<()> {
    let robot = Robot::connect(args)?;
    match cmd {
        ElCmd::List { json } => list(&robot, *json),
        ElCmd::Add {
            file,
            task,
            pool,
            el_id,
        } => {
            let id = match el_id {
                Some(id) => *id,
                None => next_el_id(
                    fetch(&robot, Duration::from_secs(3)).ok().as_ref(),
                    *pool,
                    *task,
                ),
            };
            let r = crate::command::send(&robot, *pool, add_command(file, *task, id))?;
            match outcome(&r, &format!("added EL {id} to Task {task}")) {
                Ok(m) => println!("{m}"),
                Err(m) => bail!("{m}"),
            }
            Ok(())
        }
        ElCmd::Remove { task, el_id, pool } => {
            let r = crate::command::send(&robot, *pool, remove_command(*task, *el_id))?;
            match outcome(&r, &format!("removed EL {el_id} of Task {task}")) {
                Ok(m) => println!("{m}"),
                Err(m) => bail!("{m}"),
            }
            Ok(())
        }
    }
}

fn list(robot: &Robot, json: bool) -> anyhow::Result<()> {
    let l = fetch(robot, Duration::from_secs(3))?;
    if json {
        println!("{}", serde_json::to_string_pretty(&l)?);
        return Ok(());
    }
    if l.els.is_empty() {
        println!("no EL is running");
        return Ok(());
    }
    println!(
        "{:<5} {:>6} {:>7} {:>5}  {:<18} {:<16} {:>9} {:>7} {:>6}  file",
        "pool", "task", "action", "EL", "name", "kind", "threshold", "object", "fired"
    );
    for e in &l.els {
        println!(
            "{:<5} {:>6} {:>7} {:>5}  {:<18} {:<16} {:>9} {:>7} {:>6}  {}",
            e.pool,
            e.task,
            if e.action == 0 {
                "-".to_string()
            } else {
                e.action.to_string()
            },
            e.el_id,
            e.name,
            e.kind,
            e.threshold.map_or("-".to_string(), |t| format!("{t}")),
            e.object.map_or("-".to_string(), |o| o.to_string()),
            e.fired,
            e.file
        );
    }
    Ok(())
}
