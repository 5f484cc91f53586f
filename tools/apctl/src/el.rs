//! `apctl el list`: every EL instance with the Task and Action that own it (§5.3, Fig. 6.12).

use std::time::Duration;

use anyhow::{Context, bail};
use ipc_types::channel::SliceReceiver;
use ipc_types::listing::ElListing;
use ipc_types::pool::PoolListingHeader;

use crate::connect::{Robot, RobotArgs};

#[derive(Debug, clap::Subcommand)]
pub enum ElCmd {
    /// Every EL instance: its pool, Task, Action, id, kind, threshold, object and firings.
    List {
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
}

pub fn run(args: &RobotArgs, cmd: &ElCmd) -> anyhow::Result<()> {
    let robot = Robot::connect(args)?;
    let ElCmd::List { json } = cmd;
    let rx: SliceReceiver<PoolListingHeader> =
        SliceReceiver::open(&robot.node, &robot.names.el_listing())
            .map_err(|e| anyhow::anyhow!("{}: {e}", robot.not_running("the event-listener")))?;
    let mut body = None;
    rx.wait_until(Duration::from_secs(3), |_, b| {
        body = Some(b.to_vec());
        true
    })?;
    let Some(body) = body else {
        bail!(
            "{} (no listing within 3 s)",
            robot.not_running("the event-listener")
        );
    };
    let l: ElListing = ipc_types::codec::decode(&body).context("decoding the EL listing")?;
    if *json {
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
