//! `apctl experiment <name>`: runs one of the thesis's experiments (Table 7.1; DESIGN.md §8) on
//! the simulated robot and checks what a user would check. It launches the robot's whole process
//! graph with `ap-launch` in a domain and directory of its own, faster than real time, commands it
//! as a person would, follows it, writes artefacts, and stops the graph.
//!
//! Experiments so far:
//! - `pose-reservation` (no. 3, §7.2.1): "Random goto" Actions, each with one of the world's free
//!   places as its location and no aPlan, added by hand to the base pool (σ 0.15 m, 0.1 rad); the pool picks by cost,
//!   the reservation is the drive. Passes when every Action ran, the robot ended each at its place
//!   and touched no wall.

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::{Context, anyhow, bail};
use ipc_types::base::BaseState;
use ipc_types::channel::Receiver;
use ipc_types::pool::{PoolCommand, PoolCommandKind, PoolStatus};
use ipc_types::sim::SimTruth;
use ipc_types::{Pose2, Resource};
use serde::{Deserialize, Serialize};

use crate::connect::{Robot, RobotArgs};
use crate::timeline::{self, Record};

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Name {
    /// Experiment 3: Random goto Actions time-share the base pose (§7.2.1).
    PoseReservation,
}

#[derive(Debug, clap::Args)]
pub struct Args {
    pub name: Name,
    /// The robot configuration to launch.
    #[arg(long, default_value = "launch/robots/rolloottori.toml")]
    pub config: PathBuf,
    /// Simulated seconds per wall-clock second.
    #[arg(long, default_value_t = 10.0)]
    pub time_scale: f64,
    /// Seed of the run (the places chosen, the simulator).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// How many Random goto Actions to add.
    #[arg(long, default_value_t = 10)]
    pub actions: usize,
    /// Where the run's artefacts go (a directory per run inside).
    #[arg(long, default_value = "target/experiments")]
    pub out: PathBuf,
    /// Give up after this many seconds of wall time.
    #[arg(long, default_value_t = 600.0)]
    pub timeout: f64,
}

/// The part of a robot configuration the runner reads.
#[derive(Debug, Deserialize)]
struct Config {
    robot: String,
    world: Option<PathBuf>,
}

/// One Action of the run and how it went, as `summary.json` lists them.
#[derive(Debug, Clone, Serialize)]
pub struct Visit {
    pub action: u64,
    pub place: String,
    pub target: [f64; 3],
    /// Robot time it started reserving and ended [s].
    pub started_s: Option<f64>,
    pub ended_s: Option<f64>,
    /// Where the robot truly was when it ended, and how far from the place.
    pub ended_at: Option<[f64; 3]>,
    pub off_m: Option<f64>,
}

#[derive(Debug, Serialize)]
pub struct Summary {
    pub experiment: String,
    pub seed: u64,
    pub time_scale: f64,
    pub visits: Vec<Visit>,
    pub wall_contacts: u32,
    pub other_contacts: u32,
    pub robot_time_s: f64,
    pub wall_time_s: f64,
    pub passed: bool,
    pub problems: Vec<String>,
}

/// The launched graph; stopped (SIGTERM, then SIGKILL after 15 s) when dropped.
struct Launched(Option<Child>);

impl Drop for Launched {
    fn drop(&mut self) {
        let Some(mut child) = self.0.take() else {
            return;
        };
        let Ok(pid) = i32::try_from(child.id()).map(nix::unistd::Pid::from_raw) else {
            return;
        };
        let _ = nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGTERM);
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let _ = tx.send(child.wait());
        });
        if rx.recv_timeout(Duration::from_secs(15)).is_err() {
            let _ = nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGKILL);
            let _ = rx.recv_timeout(Duration::from_secs(5));
        }
    }
}

fn sibling(program: &str) -> anyhow::Result<PathBuf> {
    let exe = std::env::current_exe()?;
    let path = exe
        .parent()
        .map(|d| d.join(program))
        .ok_or_else(|| anyhow!("no directory for {}", exe.display()))?;
    if !path.is_file() {
        bail!(
            "{} is not built (build the workspace: cargo build --release)",
            path.display()
        );
    }
    Ok(path)
}

pub fn run(a: &Args) -> anyhow::Result<bool> {
    let text = std::fs::read_to_string(&a.config)
        .with_context(|| format!("reading {}", a.config.display()))?;
    let config: Config =
        toml::from_str(&text).map_err(|e| anyhow!("{}: {e}", a.config.display()))?;
    let world_path = config
        .world
        .clone()
        .ok_or_else(|| anyhow!("{} names no world file", a.config.display()))?;
    let world = sim::world::World::load(&world_path)?;
    if world.places.is_empty() {
        bail!("{} has no named places", world_path.display());
    }
    let slug = match a.name {
        Name::PoseReservation => "pose-reservation",
    };
    let dir = a.out.join(format!("{slug}-seed{}", a.seed));
    if dir.exists() {
        std::fs::remove_dir_all(&dir).with_context(|| format!("clearing {}", dir.display()))?;
    }
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let started = Instant::now();
    let tag = format!("{}_{}", std::process::id(), a.seed);
    let root = PathBuf::from(format!("/tmp/actionpool/experiment-{tag}"));
    let prefix = format!("apx{tag}");
    // A fresh robot: no state or world database left by an earlier run with this tag.
    if root.exists() {
        std::fs::remove_dir_all(&root).with_context(|| format!("clearing {}", root.display()))?;
    }
    eprintln!(
        "experiment {slug}: robot `{}` in `{}`, ×{} real time, seed {}",
        config.robot, world.name, a.time_scale, a.seed
    );

    let mut child = Command::new(sibling("ap-launch")?)
        .arg(&a.config)
        .args(["--set", &format!("time_scale={}", a.time_scale)])
        .args(["--set", &format!("domain.prefix=\"{prefix}\"")])
        .args(["--set", &format!("domain.root=\"{}\"", root.display())])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .context("starting ap-launch")?;
    let stderr = child.stderr.take().context("launcher stderr")?;
    let launched = Launched(Some(child));
    let (up_tx, up_rx) = mpsc::channel();
    let log_path = dir.join("launch.log");
    let mut log = std::fs::File::create(&log_path)?;
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            let _ = writeln!(log, "{line}");
            if line.contains("services in domain") {
                let _ = up_tx.send(());
            }
        }
    });
    up_rx
        .recv_timeout(Duration::from_secs(60))
        .map_err(|_| anyhow!("the launcher did not come up; see {}", log_path.display()))?;

    let robot = Robot::connect(&RobotArgs {
        robot: config.robot.clone(),
        domain: prefix,
        domain_root: root.clone(),
    })?;
    let status: Receiver<PoolStatus> =
        Receiver::open(&robot.node, &robot.names.pool_status(Resource::Base))?;
    let base: Receiver<BaseState> = Receiver::open(&robot.node, &robot.names.base_state())?;
    let truth: Receiver<SimTruth> = Receiver::open(&robot.node, &robot.names.truth())?;
    let up = Duration::from_secs(60);
    if !base.wait_until(up, |s| s.armed)? {
        bail!(
            "base-control did not come up armed; see {}",
            log_path.display()
        );
    }
    if !status.wait_until(up, |_| true)? {
        bail!("the base pool did not come up; see {}", log_path.display());
    }

    // "Random goto": each Action's location is one of the free places, chosen at random.
    let mut rng = sim::rng::Rng::new(a.seed);
    let mut visits = Vec::new();
    for _ in 0..a.actions {
        let place = &world.places[rng.below(world.places.len())];
        let reply = crate::command::send(
            &robot,
            Resource::Base,
            PoolCommand {
                kind: PoolCommandKind::AddAction,
                file: "GotoPlace.xml".into(),
                location: Pose2 {
                    x: place.pose[0],
                    y: place.pose[1],
                    theta: place.pose[2],
                },
                has_location: true,
                ..Default::default()
            },
        )?;
        if reply.status != ipc_types::ReplyStatus::Ok {
            bail!("the pool refused an Action: {}", reply.message.as_str());
        }
        // The pool answers the ids it made: for AddAction, the Action's.
        let action = reply.task_ids.first().copied().unwrap_or(0);
        eprintln!("  added Action {action} → {}", place.name);
        visits.push(Visit {
            action,
            place: place.name.clone(),
            target: place.pose,
            started_s: None,
            ended_s: None,
            ended_at: None,
            off_m: None,
        });
    }

    let mut records: Vec<Record> = Vec::new();
    let mut last_truth = SimTruth::default();
    let mut running = 0u64;
    let deadline = started + Duration::from_secs_f64(a.timeout);
    let done = |v: &[Visit]| v.iter().all(|v| v.ended_s.is_some());
    while !done(&visits) && Instant::now() < deadline {
        let mut seen = None;
        status.wait_until(Duration::from_millis(500), |s| {
            seen = Some(*s);
            true
        })?;
        truth.drain(|t| last_truth = *t)?;
        let now = last_truth.stamp.as_secs_f64();
        if let Some(s) = seen {
            records.push(Record {
                t: now,
                pool: "base".into(),
                action: s.running_action,
                name: s.running_name.as_str().to_string(),
                stage: format!("{:?}", s.stage),
                actions: s.actions,
            });
            if s.running_action == running {
                continue;
            }
            let r = last_truth.robot;
            if let Some(v) = visits.iter_mut().find(|v| v.action == running) {
                let off = (r.x - v.target[0]).hypot(r.y - v.target[1]);
                v.ended_s = Some(now);
                v.ended_at = Some([r.x, r.y, r.theta]);
                v.off_m = Some(off);
                let n = visits.iter().filter(|v| v.ended_s.is_some()).count();
                eprintln!(
                    "  [{now:7.1} s] Action {running} done at ({:.2}, {:.2}), {off:.2} m from its place; {n} of {}",
                    r.x,
                    r.y,
                    visits.len()
                );
            }
            running = s.running_action;
            if let Some(v) = visits.iter_mut().find(|v| v.action == running) {
                v.started_s = Some(now);
                eprintln!(
                    "  [{now:7.1} s] Action {running} → {} ({:.1}, {:.1})",
                    v.place, v.target[0], v.target[1]
                );
            }
        }
    }
    truth.drain(|t| last_truth = *t)?;
    drop(launched);
    // Our ports and node go before the domain's directory does.
    drop((status, base, truth, robot));
    let _ = std::fs::remove_dir_all(&root);

    let mut problems = Vec::new();
    for v in &visits {
        match v.off_m {
            None => problems.push(format!("Action {} ({}) never ended", v.action, v.place)),
            Some(off) if off > 0.25 => problems.push(format!(
                "Action {} ended {off:.2} m from {}",
                v.action, v.place
            )),
            Some(_) => {}
        }
    }
    if last_truth.wall_contacts > 0 {
        problems.push(format!("{} wall contact(s)", last_truth.wall_contacts));
    }
    let summary = Summary {
        experiment: slug.into(),
        seed: a.seed,
        time_scale: a.time_scale,
        visits,
        wall_contacts: last_truth.wall_contacts,
        other_contacts: last_truth.other_contacts,
        robot_time_s: last_truth.stamp.as_secs_f64(),
        wall_time_s: started.elapsed().as_secs_f64(),
        passed: problems.is_empty(),
        problems,
    };
    write_artefacts(&dir, &summary, &records, slug)?;
    if summary.passed {
        eprintln!(
            "experiment {slug}: PASSED — {} Actions at their places, no wall touched, {:.0} s robot time in {:.0} s",
            summary.visits.len(),
            summary.robot_time_s,
            summary.wall_time_s
        );
    } else {
        eprintln!("experiment {slug}: FAILED");
        for p in &summary.problems {
            eprintln!("  {p}");
        }
    }
    println!("artefacts in {}:", dir.display());
    for f in ["summary.json", "timeline.svg", "status.jsonl", "launch.log"] {
        println!("  {}", dir.join(f).display());
    }
    Ok(summary.passed)
}

fn write_artefacts(
    dir: &Path,
    summary: &Summary,
    records: &[Record],
    slug: &str,
) -> anyhow::Result<()> {
    std::fs::write(
        dir.join("summary.json"),
        serde_json::to_string_pretty(summary)? + "\n",
    )?;
    let mut jsonl = String::new();
    for r in records {
        jsonl.push_str(&serde_json::to_string(r)?);
        jsonl.push('\n');
    }
    std::fs::write(dir.join("status.jsonl"), jsonl)?;
    std::fs::write(
        dir.join("timeline.svg"),
        timeline::svg(records, &format!("{slug}, seed {}", summary.seed)),
    )?;
    Ok(())
}
