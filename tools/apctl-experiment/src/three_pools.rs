//! Three pools at once (MARY, thesis §5.1 with the arm as a third Resource): the base visits
//! named places (Random goto, §7.2.1), the PTU searches for known objects (§7.1.2), and each
//! object the search finds, an EL (`object_found`) hands to the arm's pool, whose Action points
//! the arm at it. It passes when each pool ran Actions, the three ran at the same time, no pool
//! sat with work waiting on another, and every object found was pointed at.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::bail;
use ipc_types::Resource;
use ipc_types::pool::{PoolCommand, PoolCommandKind, PoolRunState, PoolStatus};
use ipc_types::world::{WALL_SEGMENT, WmObject, WmSnapshotHeader};
use runtime::channel::SliceReceiver;
use serde::Serialize;

use crate::{Args, Config, Follow, Runs, Summary, launch, write_artefacts};

/// A pool with work is waiting on something when it runs nothing for longer than this [robot s]:
/// a selection and its cost round trip take a fraction of it.
pub const WAIT_LIMIT_S: f64 = 3.0;
/// The pools of the experiment, in the robot's order.
const POOLS: [Resource; 3] = [
    Resource::named("base"),
    Resource::named("ptu"),
    Resource::named("arm"),
];

/// What one pool did.
#[derive(Debug, Clone, Default, Serialize)]
pub struct PoolActivity {
    pub pool: String,
    /// Actions it ran to their end (a new one took over, or it went idle).
    pub actions_run: u32,
    /// Robot time it ran an Action [s].
    pub busy_s: f64,
    /// The longest it held Actions and ran none, and when that began [robot s].
    pub longest_wait_s: f64,
    pub longest_wait_at_s: f64,
}

/// How the three pools shared the run, as `summary.json` lists it.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ThreePoolsReport {
    pub pools: Vec<PoolActivity>,
    /// Robot time all three ran an Action at once [s].
    pub all_three_s: f64,
    /// The objects the search found (name, world-model id) and those the arm pointed at.
    pub found: Vec<(String, u64)>,
    pub pointed_at: Vec<u64>,
}

/// Where each pool is in the run.
#[derive(Debug, Default)]
struct Tracked {
    running: u64,
    since: f64,
    /// Since when it held Actions and ran none, while its pool was running.
    waiting_since: Option<f64>,
    activity: PoolActivity,
}

impl Tracked {
    /// Its status at robot time `t`.
    fn status(&mut self, s: &PoolStatus, t: f64) {
        if s.running_action != self.running {
            if self.running != 0 {
                self.activity.actions_run += 1;
                self.activity.busy_s += t - self.since;
            }
            (self.running, self.since) = (s.running_action, t);
        }
        let waits =
            s.running_action == 0 && s.actions > 0 && s.state.known() == PoolRunState::Running;
        match (waits, self.waiting_since) {
            (true, None) => self.waiting_since = Some(t),
            (false, Some(from)) => self.waited(from, t),
            _ => {}
        }
    }

    fn waited(&mut self, from: f64, to: f64) {
        self.waiting_since = None;
        if to - from > self.activity.longest_wait_s {
            self.activity.longest_wait_s = to - from;
            self.activity.longest_wait_at_s = from;
        }
    }
}

pub fn run(
    a: &Args,
    config: &Config,
    world: &sim::world::World,
    dir: &Path,
    world_file: Option<&Path>,
) -> anyhow::Result<Summary> {
    let graph = launch(a, config, dir, &world.name, world_file)?;
    let robot = &graph.robot;
    for p in POOLS {
        robot
            .pool(p)
            .map_err(|e| anyhow::anyhow!("{e}: three-pools needs MARY's arm"))?;
    }
    let mut follow = Follow::open(robot)?;
    follow.start_chaos(a, robot)?;
    let snapshots: SliceReceiver<WmSnapshotHeader, WmObject> =
        SliceReceiver::open(&robot.node, &robot.names.wm_snapshot())?;
    let mut arm_runs = Runs::open(robot, POOLS[2])?;
    add_work(a, robot, &follow)?;
    let deadline = graph.started + Duration::from_secs_f64(a.timeout);
    let mut tracked: BTreeMap<Resource, Tracked> = BTreeMap::new();
    let (mut report, mut latest) = (ThreePoolsReport::default(), Vec::new());
    let mut last = follow.now();
    while follow.now() < a.duration && Instant::now() < deadline {
        for (pool, s) in follow.step(Duration::from_millis(200))? {
            tracked.entry(pool).or_default().status(&s, follow.now());
        }
        let now = follow.now();
        if POOLS
            .iter()
            .all(|p| tracked.get(p).is_some_and(|t| t.running != 0))
        {
            report.all_three_s += now - last;
        }
        last = now;
        arm_runs.drain(|h| {
            if h.action_file.as_str().ends_with("PointArmAt.xml") && h.object != 0 {
                eprintln!("  [{now:7.1} s] the arm points at object {}", h.object);
                report.pointed_at.push(h.object);
            }
        })?;
        snapshots.drain(|_, objects| latest = objects.to_vec())?;
    }
    follow.step(Duration::ZERO)?;
    let chaos = follow.end_chaos(robot)?;
    let end = follow.now();
    report.found = found(&latest);
    for p in POOLS {
        let mut t = tracked.remove(&p).unwrap_or_default();
        if let Some(from) = t.waiting_since {
            t.waited(from, end);
        }
        t.activity.pool = p.to_string();
        report.pools.push(t.activity);
    }
    let wall_time = graph.started.elapsed().as_secs_f64();
    drop(snapshots);
    let ended = follow.finish();
    let recorded = graph.stop();
    let problems = judge(&report);
    let headline = headline(&report, ended.truth.stamp.as_secs_f64(), wall_time);
    let summary = Summary {
        three_pools: Some(report),
        ..Summary::new(a, headline, &ended, wall_time, problems)
    }
    .with_chaos(chaos);
    write_artefacts(dir, summary, recorded, a.name.slug())
}

/// The base's visits, and the PTU's two Tasks: search for objects, and hand each find to the arm.
fn add_work(a: &Args, robot: &apctl::connect::Robot, follow: &Follow) -> anyhow::Result<()> {
    let mut orders = vec![(POOLS[0], PoolCommandKind::AddAction, "GotoPlace.xml"); a.actions];
    orders.push((POOLS[1], PoolCommandKind::AddTask, "SearchObject.xml"));
    orders.push((POOLS[1], PoolCommandKind::AddTask, "PointAtFinds.xml"));
    for (pool, kind, file) in orders {
        let cmd = PoolCommand {
            kind: kind.into(),
            file: file.into(),
            instances: 1,
            ..Default::default()
        };
        let reply = apctl::command::send(robot, pool, cmd)?;
        if reply.status != ipc_types::ReplyStatus::Ok {
            bail!("the {pool} pool refused {file}: {}", reply.message.as_str());
        }
    }
    eprintln!(
        "  [{:7.1} s] {} visits for the base, the search and the arm's Task for the PTU",
        follow.now(),
        a.actions
    );
    Ok(())
}

/// The things the world model believes in (not people, not walls): what the search found.
fn found(objects: &[WmObject]) -> Vec<(String, u64)> {
    (objects.iter())
        .filter(|o| {
            !["human", WALL_SEGMENT, "world", "robot", "arm_tool"].contains(&o.kind.as_str())
        })
        .filter(|o| o.existence >= 0.5)
        .map(|o| (o.name.as_str().to_string(), o.id))
        .collect()
}

/// What makes the run fail.
fn judge(r: &ThreePoolsReport) -> Vec<String> {
    let mut problems = Vec::new();
    for p in &r.pools {
        if p.actions_run == 0 {
            problems.push(format!("the {} pool ran no Action to its end", p.pool));
        }
        if p.longest_wait_s > WAIT_LIMIT_S {
            problems.push(format!(
                "the {} pool held Actions and ran none for {:.1} s from {:.1} s",
                p.pool, p.longest_wait_s, p.longest_wait_at_s
            ));
        }
    }
    if r.all_three_s <= 0.0 {
        problems.push("the three pools never ran Actions at the same time".into());
    }
    if r.found.is_empty() {
        problems.push("the search found nothing for the arm to point at".into());
    }
    for (name, id) in &r.found {
        if !r.pointed_at.contains(id) {
            problems.push(format!("the arm never pointed at `{name}` (object {id})"));
        }
    }
    problems
}

fn headline(r: &ThreePoolsReport, robot_s: f64, wall_s: f64) -> String {
    let each: Vec<String> = (r.pools.iter())
        .map(|p| {
            format!(
                "{} {} Action(s), busy {:.0} s, longest wait {:.1} s",
                p.pool, p.actions_run, p.busy_s, p.longest_wait_s
            )
        })
        .collect();
    format!(
        "{}; all three at once {:.0} s; the arm pointed at {} of {} find(s); {robot_s:.0} s robot time in {wall_s:.0} s",
        each.join("; "),
        r.all_three_s,
        (r.found.iter())
            .filter(|(_, id)| r.pointed_at.contains(id))
            .count(),
        r.found.len()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn status(action: u64, actions: u32) -> PoolStatus {
        PoolStatus {
            running_action: action,
            actions,
            ..Default::default()
        }
    }

    #[test]
    fn a_pool_that_holds_work_and_runs_none_is_waiting() {
        let mut t = Tracked::default();
        t.status(&status(0, 1), 0.0);
        t.status(&status(4, 1), 0.5);
        t.status(&status(0, 2), 10.0);
        t.status(&status(5, 1), 14.5);
        t.status(&status(0, 0), 20.0);
        let a = &t.activity;
        assert_eq!((a.actions_run, a.busy_s), (2, 15.0));
        assert_eq!((a.longest_wait_s, a.longest_wait_at_s), (4.5, 10.0));
        let r = ThreePoolsReport {
            pools: vec![a.clone()],
            all_three_s: 3.0,
            found: vec![("blue-ball".into(), 7)],
            pointed_at: vec![],
        };
        let problems = judge(&r);
        assert!(
            problems
                .iter()
                .any(|p| p.contains("ran none for 4.5 s from 10.0 s"))
        );
        assert!(
            problems
                .iter()
                .any(|p| p.contains("never pointed at `blue-ball`"))
        );
    }
}
