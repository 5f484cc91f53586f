//! `apctl pool status | explain`: what a pool holds and why it chose what it runs (§5.2, §5.7).

use std::time::Duration;

use anyhow::{Context, bail};
use ipc_types::Resource;
use ipc_types::listing::PoolListing;
use ipc_types::pool::PoolListingHeader;
use runtime::channel::SliceReceiver;

use crate::connect::{Robot, RobotArgs, parse_resource};

#[derive(Debug, clap::Subcommand)]
pub enum PoolCmd {
    /// The pool's Tasks and Actions.
    Status(Show),
    /// The latest selections: each candidate's p, t_p, t_r, t_w, variances and λ, and the winner.
    Explain {
        #[command(flatten)]
        show: Show,
        /// How many of the latest selections.
        #[arg(long, default_value_t = 1)]
        last: usize,
    },
    /// Stop selecting and pause the running Action's aPlan (§5.7.2).
    Pause(Which),
    /// Select again and continue the paused aPlan (a robot-wide pause stays until the robot is
    /// resumed).
    Resume(Which),
    /// Write the pool's whole state as one XML file now (the thesis's format, §6.2.1) and print
    /// its path: to read, or to edit while the pool is stopped.
    Snapshot(Which),
}

#[derive(Debug, clap::Args)]
pub struct Which {
    /// The pool: base or ptu.
    #[arg(long, default_value = "base", value_parser = parse_resource)]
    pub pool: Resource,
}

#[derive(Debug, clap::Args)]
pub struct Show {
    /// The pool: base or ptu.
    #[arg(long, default_value = "base", value_parser = parse_resource)]
    pub pool: Resource,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// The latest listing the pool published (the service keeps it for late readers).
pub fn fetch(robot: &Robot, pool: Resource, timeout: Duration) -> anyhow::Result<PoolListing> {
    let pool = robot.pool(pool)?;
    let rx: SliceReceiver<PoolListingHeader> =
        SliceReceiver::open(&robot.node, &robot.names.pool_listing(pool)).map_err(|e| {
            anyhow::anyhow!(
                "{}: {e}",
                robot.not_running(&format!("the {} pool", pool.as_str()))
            )
        })?;
    let mut body = None;
    rx.wait_until(timeout, |_, b| {
        body = Some(b.to_vec());
        true
    })?;
    let Some(body) = body else {
        bail!(
            "{} (no listing within {} s)",
            robot.not_running(&format!("the {} pool", pool.as_str())),
            timeout.as_secs()
        );
    };
    ipc_types::codec::decode(&body).context("decoding the pool's listing")
}

pub fn run(args: &RobotArgs, cmd: &PoolCmd) -> anyhow::Result<()> {
    match cmd {
        PoolCmd::Pause(w) => {
            return crate::command::pause(
                args,
                &[w.pool],
                ipc_types::pool::PoolCommandKind::PausePool,
                "paused",
            );
        }
        PoolCmd::Resume(w) => {
            return crate::command::pause(
                args,
                &[w.pool],
                ipc_types::pool::PoolCommandKind::ResumePool,
                "resumed",
            );
        }
        PoolCmd::Snapshot(w) => return crate::command::snapshot(args, w.pool),
        _ => {}
    }
    let robot = Robot::connect(args)?;
    match cmd {
        PoolCmd::Status(show) => {
            let l = fetch(&robot, show.pool, Duration::from_secs(3))?;
            if show.json {
                println!("{}", serde_json::to_string_pretty(&l)?);
                return Ok(());
            }
            println!(
                "pool {}: {}, {} Task(s), {} Action(s), {} selections, t_ave {:.2} s",
                l.resource,
                l.state,
                l.tasks.len(),
                l.actions.len(),
                l.selections,
                l.t_ave_s
            );
            for t in &l.tasks {
                println!(
                    "  task {:>5} {:<32} p {:>6.3}  {:<8} set {}/{}{}{}{}",
                    t.id,
                    t.name,
                    t.priority,
                    t.state,
                    t.set + 1,
                    t.sets,
                    if t.permanent { " permanent" } else { "" },
                    if t.replay { " replay" } else { "" },
                    if t.follows.is_empty() {
                        String::new()
                    } else {
                        format!(" follows Task {}", t.follows)
                    }
                );
            }
            for a in &l.actions {
                println!(
                    "  action {:>5} task {:>5} {:<28} p {:>6.3} t_p {:>7.2} t_r {:>7}{}{}{}",
                    a.id,
                    a.task,
                    a.name,
                    a.priority,
                    a.t_p,
                    a.t_r.map_or("-".to_string(), |t| format!("{t:.2}")),
                    a.running
                        .as_ref()
                        .map_or(String::new(), |s| format!("  RUNNING ({s})")),
                    if a.placeholder { "  placeholder" } else { "" },
                    a.paused
                        .as_ref()
                        .map_or(String::new(), |m| format!("  paused: {m}"))
                );
            }
        }
        PoolCmd::Explain { show, last } => {
            let l = fetch(&robot, show.pool, Duration::from_secs(3))?;
            let skip = l.explanations.len().saturating_sub(*last);
            let rows = &l.explanations[skip..];
            if show.json {
                println!("{}", serde_json::to_string_pretty(rows)?);
                return Ok(());
            }
            if rows.is_empty() {
                println!("pool {}: no selection yet", l.resource);
            }
            for e in rows {
                print!("{}", e.render());
            }
        }
        PoolCmd::Pause(_) | PoolCmd::Resume(_) | PoolCmd::Snapshot(_) => {}
    }
    Ok(())
}
