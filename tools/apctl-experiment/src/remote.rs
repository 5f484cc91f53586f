//! The three kinds of remote Action (thesis §5.6.1) through the running robot: the shipped Task
//! `LookThreeWays.xml`, added to the base pool, sends the PTU pool a "Look and dwell" three times,
//! one set each —
//!
//! 1. **mutual** (`LookTogether.xml`): the base pool holds its Resource for as long as the PTU
//!    looks around, as an aPlan that needs both Resources at once would;
//! 2. **monitored** (`LookWhileFree.xml`): a placeholder holds the Task, not the base, until the
//!    PTU looked: the base is free meanwhile, and the next set waits;
//! 3. **unmonitored** (`LookSometime.xml`): sent, and the Task ends without waiting.
//!
//! What each pool ran is read from their status streams (robot time); the run passes when the
//! PTU looked three times, the base was held through the first and free during the
//! second, the Task had ended before the third was over, and both pools are empty at the end.

use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::bail;
use ipc_types::Resource;
use ipc_types::pool::{ActionStage, PoolCommand, PoolCommandKind, PoolStatus};
use serde::Serialize;

use super::{Args, Config, Follow, Summary, launch, write_artefacts};

/// The Task this run adds, and the PTU Action each of its remote Actions sends.
const TASK: &str = "LookThreeWays.xml";
const PTU_ACTION: &str = "Look and dwell";
const MUTUAL_ORIGIN: &str = "Look together";
/// How far apart two pools' stamps of one moment may be [robot s]: each stamps its status when
/// it publishes it, a pool after its state is on disk.
const SKEW_S: f64 = 0.15;

/// One of the PTU's runs of "Look and dwell" and what the base pool did meanwhile.
#[derive(Debug, Clone, Serialize)]
pub struct RemoteRun {
    /// `mutual`, `monitored` or `unmonitored`: the set that sent it, in order.
    pub mode: String,
    /// Robot time the PTU pool started and ended it [s].
    pub started_s: f64,
    pub ended_s: f64,
    /// What the base pool was running just after its start and just before its end ("" for
    /// nothing), and in which stage (the stamps of two pools may differ by [`SKEW_S`]).
    pub base_at_start: String,
    pub base_at_end: String,
    /// How many Tasks the base pool held just before it ended.
    pub base_tasks_at_end: u32,
}

#[derive(Debug, Clone, Serialize)]
pub struct RemoteReport {
    pub runs: Vec<RemoteRun>,
    /// Robot time the base pool's Task ended (it held no Task again) [s].
    pub task_ended_s: Option<f64>,
}

#[derive(Debug, Clone)]
struct Sample {
    t: f64,
    action: u64,
    name: String,
    stage: ActionStage,
    tasks: u32,
}

/// What the pool was running at robot time `t`: its last status before then.
fn at(log: &[Sample], t: f64) -> Option<&Sample> {
    log.iter().rev().find(|s| s.t <= t)
}

fn describe(s: Option<&Sample>) -> String {
    match s {
        Some(s) if s.action != 0 => format!("{} ({:?})", s.name, s.stage),
        _ => String::new(),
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
    let mut follow = Follow::open(robot)?;
    follow.start_chaos(a, robot)?;
    add_task(robot, TASK, "the base pool")?;
    let deadline = graph.started + Duration::from_secs_f64(a.timeout);
    let log = follow_pools(|t| follow.step(t), deadline)?;
    let mut run = Judged::end(follow, robot, graph.started, log)?;
    run.recorded = graph.stop();
    run.report(
        a,
        dir,
        TASK,
        "mutual held the base, monitored held only the Task, unmonitored did not wait",
    )
}

/// A followed run of the three modes, to judge and report.
pub(super) struct Judged {
    pub(super) log: PoolLog,
    pub(super) ended: super::Ended,
    pub(super) wall_time: f64,
    pub(super) chaos: Option<super::chaos::ChaosReport>,
    pub(super) recorded: Option<apctl::record::RecordSummary>,
}

impl Judged {
    /// Ends following `robot` (started at `started`): the last statuses, the chaos report, how
    /// the run ended. The recording comes once the graph is stopped.
    pub(super) fn end(
        mut follow: Follow,
        robot: &apctl::connect::Robot,
        started: Instant,
        log: PoolLog,
    ) -> anyhow::Result<Self> {
        follow.step(Duration::ZERO)?;
        let chaos = follow.end_chaos(robot)?;
        let wall_time = started.elapsed().as_secs_f64();
        Ok(Self {
            log,
            ended: follow.finish(),
            wall_time,
            chaos,
            recorded: None,
        })
    }

    /// The looks, printed, judged against what `task` sends, and written with the artefacts;
    /// `what` heads the headline.
    pub(super) fn report(
        self,
        a: &Args,
        dir: &Path,
        task: &str,
        what: &str,
    ) -> anyhow::Result<Summary> {
        let headline = format!(
            "{what}; {:.0} s robot time in {:.0} s",
            self.ended.truth.stamp.as_secs_f64(),
            self.wall_time
        );
        let runs = looks(&self.log);
        let problems = judge(&runs, &self.log, task);
        for r in &runs {
            print_run(r);
        }
        let task_ended_s = self.log.task_ended_s;
        let summary = Summary {
            remote: Some(RemoteReport { runs, task_ended_s }),
            ..Summary::new(a, headline, &self.ended, self.wall_time, problems)
        }
        .with_chaos(self.chaos);
        write_artefacts(dir, summary, self.recorded, a.name.slug())
    }
}

/// Adds `task` to `robot`'s base pool (`whose`: how the log names that pool).
pub(super) fn add_task(
    robot: &apctl::connect::Robot,
    task: &str,
    whose: &str,
) -> anyhow::Result<()> {
    let reply = apctl::command::send(
        robot,
        Resource::named("base"),
        PoolCommand {
            kind: PoolCommandKind::AddTask.into(),
            file: task.into(),
            instances: 1,
            ..Default::default()
        },
    )?;
    if reply.status != ipc_types::ReplyStatus::Ok {
        bail!("{whose} refused {task}: {}", reply.message.as_str());
    }
    eprintln!("  added {task} to {whose}");
    Ok(())
}

/// Both pools' statuses over the run, and when the base pool's Task ended.
pub(super) struct PoolLog {
    base: Vec<Sample>,
    ptu: Vec<Sample>,
    pub(super) task_ended_s: Option<f64>,
}

/// Follows both pools until the PTU looked three times, the Task ended and the PTU pool is
/// empty, or `deadline`; `step` waits up to its argument for their statuses (each with its
/// pool: `base` or `ptu`).
pub(super) fn follow_pools(
    mut step: impl FnMut(Duration) -> anyhow::Result<Vec<(Resource, PoolStatus)>>,
    deadline: Instant,
) -> anyhow::Result<PoolLog> {
    let (mut base, mut ptu): (Vec<Sample>, Vec<Sample>) = (Vec::new(), Vec::new());
    let mut task_seen = false;
    let mut task_ended_s = None;
    let mut looks_ended = 0;
    while Instant::now() < deadline {
        for (pool, s) in step(Duration::from_millis(500))? {
            let sample = Sample {
                t: s.stamp.as_secs_f64(),
                action: s.running_action,
                name: s.running_name.as_str().to_string(),
                stage: s.stage.known(),
                tasks: s.tasks,
            };
            match pool.as_str() {
                "base" => {
                    task_seen |= s.tasks > 0;
                    if task_seen && s.tasks == 0 && task_ended_s.is_none() {
                        task_ended_s = Some(sample.t);
                        eprintln!("  [{:7.1} s] the base pool's Task ended", sample.t);
                    }
                    base.push(sample);
                }
                "ptu" => {
                    let was = ptu.last().map(|p: &Sample| (p.action, p.name.clone()));
                    if was.as_ref().map(|w| w.0) != Some(sample.action) {
                        if let Some((id, name)) = &was
                            && *id != 0
                            && name == PTU_ACTION
                        {
                            looks_ended += 1;
                            eprintln!("  [{:7.1} s] the PTU looked ({looks_ended})", sample.t);
                        }
                        if sample.action != 0 {
                            eprintln!("  [{:7.1} s] the PTU runs {}", sample.t, sample.name);
                        }
                    }
                    ptu.push(sample);
                }
                _ => {}
            }
        }
        let ptu_empty = ptu.last().is_some_and(|p| p.tasks == 0 && p.action == 0);
        if looks_ended >= 3 && task_ended_s.is_some() && ptu_empty {
            break;
        }
    }
    Ok(PoolLog {
        base,
        ptu,
        task_ended_s,
    })
}

/// The PTU's runs of Look and dwell, from its status samples (a run lasts while one Action id
/// runs), with what the base ran at their start and end.
pub(super) fn looks(log: &PoolLog) -> Vec<RemoteRun> {
    let (base, ptu) = (&log.base, &log.ptu);
    let mut runs = Vec::new();
    let mut i = 0;
    while i < ptu.len() {
        let s = &ptu[i];
        if s.action == 0 || s.name != PTU_ACTION {
            i += 1;
            continue;
        }
        let end = ptu[i..]
            .iter()
            .position(|x| x.action != s.action)
            .map(|k| i + k);
        let Some(end) = end else { break };
        let (t0, t1) = (s.t, ptu[end].t);
        let mode = ["mutual", "monitored", "unmonitored"]
            .get(runs.len())
            .copied()
            .unwrap_or("more");
        runs.push(RemoteRun {
            mode: mode.to_string(),
            started_s: t0,
            ended_s: t1,
            base_at_start: describe(at(base, t0 + SKEW_S)),
            base_at_end: describe(at(base, t1 - SKEW_S)),
            base_tasks_at_end: at(base, t1 - SKEW_S).map_or(0, |b| b.tasks),
        });
        i = end;
    }

    runs
}

/// What fails the run: not three looks, a mode that did not hold the base (or the Task) as its
/// kind says, a Task that never ended, Tasks left in the PTU pool.
pub(super) fn judge(runs: &[RemoteRun], log: &PoolLog, task: &str) -> Vec<String> {
    let (ptu, task_ended_s) = (&log.ptu, log.task_ended_s);
    let mut problems = Vec::new();
    if runs.len() != 3 {
        problems.push(format!(
            "the PTU looked {} time(s), not 3 (one per remote Action)",
            runs.len()
        ));
    }
    if let Some(r) = runs.first() {
        for (when, b) in [("start", &r.base_at_start), ("end", &r.base_at_end)] {
            if !b.starts_with(MUTUAL_ORIGIN) {
                problems.push(format!(
                    "mutual: the base was not held by `{MUTUAL_ORIGIN}` at the {when} of the PTU's look (it ran `{b}`)"
                ));
            }
        }
    }
    if let Some(r) = runs.get(1) {
        if !r.base_at_start.is_empty() || !r.base_at_end.is_empty() {
            problems.push(format!(
                "monitored: the base was not free while the PTU looked (`{}`, `{}`)",
                r.base_at_start, r.base_at_end
            ));
        }
        if r.base_tasks_at_end == 0 {
            problems.push("monitored: the Task did not wait for the PTU's look".into());
        }
    }
    if let Some(r) = runs.get(2)
        && task_ended_s.is_none_or(|t| t > r.ended_s - SKEW_S)
    {
        problems.push("unmonitored: the Task waited for the PTU's look instead of going on".into());
    }
    if task_ended_s.is_none() {
        problems.push(format!("{task} never ended"));
    }
    if ptu.last().is_none_or(|p| p.tasks != 0) {
        problems.push("the PTU pool still holds Tasks at the end".into());
    }
    problems
}

pub(super) fn print_run(r: &RemoteRun) {
    eprintln!(
        "  {:<11} PTU {:6.1}–{:6.1} s; base at start: {:<28} at end: {:<28} base Tasks at end: {}",
        r.mode,
        r.started_s,
        r.ended_s,
        if r.base_at_start.is_empty() {
            "free"
        } else {
            &r.base_at_start
        },
        if r.base_at_end.is_empty() {
            "free"
        } else {
            &r.base_at_end
        },
        r.base_tasks_at_end
    );
}
