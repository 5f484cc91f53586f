//! `apctl experiment <name>` (the `apctl-experiment` binary): runs one of the thesis's experiments (Table 7.1; docs/rules.md, "The
//! experiments") on the simulated robot and checks what a user would check. It launches the robot's
//! whole process graph with `ap-launch` in a domain and directory of its own, faster than real
//! time, commands it as a person would, follows it, writes artefacts, and stops the graph.
//!
//! Experiments so far:
//! - `pose-reservation` (no. 3, §7.2.1): "Random goto" Actions (`GotoPlace.xml`, no aPlan) added by
//!   hand to the base pool; each settles on one of the world's free places at random as it enters
//!   the pool (σ 0.15 m, 0.1 rad), the pool picks by cost, the reservation is the drive. Passes when every Action ran, the robot ended each at its place
//!   and touched no wall.
//! - `texture-segment` (no. 4, §7.2.2, Figs. 7.12–7.13): the "texture wall segment" Task for one
//!   of the world's segments (`--segment`, the world model has them from the world file). Its first
//!   Action computes the image poses and adds a base Action per picture; each drives there and
//!   sends a picture Action to the PTU pool; the stitch Action projects the pictures back onto the
//!   wall. Passes when the segment got a texture that matches the simulator's (80 % of texels
//!   within 24 of 255 on every channel) and no wall was touched. Artefacts add `texture.png`,
//!   `truth.png` and `world.x3d`.
//! - `texture-exception` (no. 5, §7.2.3, §7.2.5 steps 1–6): the same with "texture wall segment
//!   with exception" while a visitor (`launch/worlds/extras/e-visitor.toml`, appended to the
//!   robot's world; `--people` for others) stands between the robot and the wall. The picture
//!   Action's "human too close" EL adds "Track human", which pre-empts it; "human too far" removes
//!   that when the visitor goes; the picture is retaken. Passes when the texture matches and
//!   shows no person, and the exception ran. `--no-exception` runs the plain Task on the same seed
//!   for comparison (the visitor is then in the texture).
//!
//! - `photograph-search` (no. 2, §7.1.2, on MARY by default): "search for an object" (permanent,
//!   priority 0.2: random looks, each picture searched by `object-search`) and "photograph a
//!   human" (priority 0.8: its "human entered" EL adds "Update texture" for each person who
//!   appears) share the PTU for `--duration` robot seconds. Passes when both ran, someone's
//!   texture shows them and the known object was placed within 0.5 m of where it is.
//!
//! Each run is recorded by an `apctl record` process beside the robot (`run.mcap`, every topic of
//! [`apctl::record::topics`] but the raw camera; Foxglove opens it), which is the run's one record:
//! its timing diagram (`timeline.svg`) is drawn from it, as `apctl timeline run.mcap` draws it
//! again. An X3D snapshot of the world model (`world.x3d`) is left too. `--no-record` runs without
//! the recorder (to measure what it costs).
//!
//! `--chaos SECONDS` kills one service of the robot with SIGKILL every SECONDS of wall time while
//! the experiment runs (see [`chaos`]); the launcher restarts it, and `summary.json` says how the
//! robot took it. However `apctl experiment` itself ends — even by SIGKILL — its launcher stops
//! the robot (`ap-launch --parent`).

use std::collections::HashSet;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::{Context, anyhow, bail};
use ipc_types::Resource;
use ipc_types::base::BaseState;
use ipc_types::executor::RunHeader;
use ipc_types::pool::{PoolCommand, PoolCommandKind, PoolStatus};
use ipc_types::sim::SimTruth;
use runtime::channel::{Receiver, SliceReceiver};
use serde::{Deserialize, Serialize};

use apctl::connect::{Robot, RobotArgs};

pub mod chaos;
mod photo;
mod remote;
mod textures;
mod three_pools;
mod two_robots;
use apctl::record::RecordSummary;
use apctl::timeline;
pub use photo::PhotoReport;
pub use remote::RemoteReport;
pub use textures::{Greeting, PtuReport, TextureReport};
pub use three_pools::ThreePoolsReport;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Name {
    /// Experiments 1 and 3: Random goto Actions time-share the base pose (§7.2.1).
    PoseReservation,
    /// Experiment 2: "photograph a human" and a permanent, lower-priority "search for an
    /// object" time-share MARY's PTU (§7.1.2).
    PhotographSearch,
    /// Experiment 4: texture map a wall segment with the base and the PTU (§7.2.2).
    TextureSegment,
    /// Experiment 5: the same with the "human too close" exception, a visitor walking by
    /// (§7.2.3, §7.2.5 steps 1–6).
    TextureException,
    /// Experiment 6: every wall segment, each with the exception, and "greet humans" sharing
    /// the PTU (§7.2.4).
    TextureSegments,
    /// The three kinds of remote Action between the base and PTU pools — mutual, monitored,
    /// unmonitored (§5.6.1) — as the shipped Task `LookThreeWays.xml` sends them.
    RemoteModes,
    /// MARY's three pools at once (§5.1): the base visits places, the PTU searches, the arm
    /// points at each object found.
    ThreePools,
    /// The three kinds of remote Action between two robots (§5.6.1 across the bridges,
    /// docs/bridge.md): Rolloottori's base pool sends them to MARY's PTU pool, each robot in a
    /// domain of its own, joined over Zenoh (`LookThreeWaysAtMary.xml`).
    TwoRobots,
}

impl Name {
    pub fn slug(self) -> &'static str {
        match self {
            Name::PoseReservation => "pose-reservation",
            Name::PhotographSearch => "photograph-search",
            Name::TextureSegment => "texture-segment",
            Name::TextureException => "texture-exception",
            Name::TextureSegments => "texture-segments",
            Name::RemoteModes => "remote-modes",
            Name::ThreePools => "three-pools",
            Name::TwoRobots => "two-robots",
        }
    }
}

#[derive(Debug, clap::Args)]
pub struct Args {
    pub name: Name,
    /// The robot configuration to launch (default: `launch/robots/mary.toml` for
    /// photograph-search, as in the thesis, and three-pools, else
    /// `launch/robots/rolloottori.toml`).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// How long photograph-search and three-pools run [robot s] (their Tasks are permanent).
    #[arg(long, default_value_t = 150.0)]
    pub duration: f64,
    /// Simulated seconds per wall-clock second.
    #[arg(long, default_value_t = 10.0)]
    pub time_scale: f64,
    /// Seed of the run: the robot's `seed` (the simulated world, the places the pool chooses, the
    /// executors' and the event-listener's random choices).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// How many Random goto Actions to add.
    #[arg(long, default_value_t = 10)]
    pub actions: usize,
    /// The wall segment to texture (texture-segment, texture-exception).
    #[arg(long, default_value = "E-north")]
    pub segment: String,
    /// texture-exception without its exception: the plain Task of experiment 4 on the same
    /// world and seed, to see what the "human too close" EL keeps out of the texture.
    #[arg(long)]
    pub no_exception: bool,
    /// People (files of TOML `[[person]]` tables) added to the robot's world for this run
    /// (repeatable). Without it texture-exception adds `launch/worlds/extras/e-visitor.toml`,
    /// texture-segments that and `d-greeter.toml`.
    #[arg(long)]
    pub people: Vec<PathBuf>,
    /// Where the run's artefacts go (a directory per run inside).
    #[arg(long, default_value = "target/experiments")]
    pub out: PathBuf,
    /// Give up after this many seconds of wall time.
    #[arg(long, default_value_t = 600.0)]
    pub timeout: f64,
    /// Kill (SIGKILL) one service of the robot every this many seconds of wall time while the
    /// experiment runs; the launcher restarts it. The report is in `summary.json` (`chaos`).
    #[arg(long, value_name = "SECONDS")]
    pub chaos: Option<f64>,
    /// Which service --chaos kills next: `random` (seeded by --chaos-seed) or `each` in turn.
    #[arg(long, value_enum, default_value = "random")]
    pub chaos_order: chaos::Order,
    #[arg(long, default_value_t = 1)]
    pub chaos_seed: u64,
    /// Only these services (configuration names, comma-separated) are killed; all by default.
    #[arg(long, value_delimiter = ',')]
    pub chaos_services: Vec<String>,
    /// Run without `apctl record` beside the robot: no `run.mcap` and no `timeline.svg` (to
    /// measure what recording costs).
    #[arg(long)]
    pub no_record: bool,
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
    /// One line on how it went.
    pub headline: String,
    pub visits: Vec<Visit>,
    /// Each wall segment's texture against the truth (experiments 4–6).
    pub textures: Vec<TextureReport>,
    pub ptu: Option<PtuReport>,
    /// What the robot said, when, to whom (experiment 6).
    pub greetings: Vec<Greeting>,
    /// Who was photographed and what was found (experiment 2).
    pub photo: Option<PhotoReport>,
    /// What the base pool did while the PTU ran each remote Action (remote-modes).
    pub remote: Option<RemoteReport>,
    /// How the base, PTU and arm pools shared the run (three-pools).
    pub three_pools: Option<ThreePoolsReport>,
    pub wall_contacts: u32,
    pub other_contacts: u32,
    /// Each touch of a person or an object, as the simulator saw it.
    pub contacts: Vec<ContactReport>,
    pub robot_time_s: f64,
    pub wall_time_s: f64,
    /// How the robot took `--chaos`.
    pub chaos: Option<chaos::ChaosReport>,
    /// What `run.mcap` holds and what recording it cost (none with `--no-record`).
    pub recording: Option<RecordSummary>,
    pub passed: bool,
    pub problems: Vec<String>,
}

/// A touch of a person or an object: a service robot must not bump into either.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContactReport {
    /// Robot time [s].
    pub t: f64,
    /// `person` or `object`, and its name.
    pub kind: String,
    pub with: String,
    /// How fast the robot itself was driving [m/s] (0: it was walked into), and where it was.
    pub robot_speed: f64,
    pub robot_at: [f64; 2],
}

/// How a run ended: the last ground truth, and every contact the simulator reported on the way.
#[derive(Debug)]
pub struct Ended {
    pub truth: SimTruth,
    pub contacts: Vec<ContactReport>,
}

impl Summary {
    /// A run's summary from what every experiment checks: a wall, a person or an object touched
    /// is a problem.
    fn new(
        a: &Args,
        headline: String,
        ended: &Ended,
        wall_time_s: f64,
        mut problems: Vec<String>,
    ) -> Self {
        let truth = &ended.truth;
        if truth.wall_contacts > 0 {
            problems.push(format!("{} wall contact(s)", truth.wall_contacts));
        }
        if truth.other_contacts > 0 {
            let listed: Vec<String> = ended
                .contacts
                .iter()
                .map(|c| {
                    format!(
                        "{} `{}` at {:.1} s (robot driving {:.2} m/s)",
                        c.kind, c.with, c.t, c.robot_speed
                    )
                })
                .collect();
            problems.push(format!(
                "{} contact(s) with people or objects{}{}",
                truth.other_contacts,
                if listed.is_empty() { "" } else { ": " },
                listed.join(", ")
            ));
        }
        Self {
            experiment: a.name.slug().into(),
            seed: a.seed,
            time_scale: a.time_scale,
            headline,
            visits: Vec::new(),
            textures: Vec::new(),
            ptu: None,
            greetings: Vec::new(),
            photo: None,
            remote: None,
            three_pools: None,
            wall_contacts: truth.wall_contacts,
            other_contacts: truth.other_contacts,
            contacts: ended.contacts.clone(),
            robot_time_s: truth.stamp.as_secs_f64(),
            wall_time_s,
            chaos: None,
            recording: None,
            passed: problems.is_empty(),
            problems,
        }
    }

    /// Adds the chaos report and what it counts as problems.
    pub fn with_chaos(mut self, report: Option<chaos::ChaosReport>) -> Self {
        if let Some(r) = &report {
            self.problems.extend(r.problems());
            self.passed = self.problems.is_empty();
        }
        self.chaos = report;
        self
    }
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

/// The `apctl record` process of a run, writing `run.mcap`.
struct Recorder {
    child: Child,
    file: PathBuf,
}

impl Recorder {
    /// Starts recording the robot `robot` into `file`; it ends when asked, or when this process
    /// is gone.
    fn start(robot: &Robot, file: &Path) -> anyhow::Result<Self> {
        let t = &robot.target;
        let child = Command::new(sibling("apctl")?)
            .arg("--config")
            .arg(&t.config)
            .args(["--robot", &t.robot, "--domain", &t.domain])
            .arg("--domain-root")
            .arg(&t.domain_root)
            .arg("record")
            .arg("--out")
            .arg(file)
            .args(["--json", "--parent", &std::process::id().to_string()])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .context("starting apctl record")?;
        Ok(Self {
            child,
            file: file.to_path_buf(),
        })
    }

    /// Stops it (SIGTERM: it finishes the file) and takes its summary; `None`, said on stderr,
    /// when it did not end well.
    fn finish(self) -> Option<RecordSummary> {
        let pid = i32::try_from(self.child.id()).ok()?;
        let _ = nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(pid),
            nix::sys::signal::Signal::SIGTERM,
        );
        let out = self.child.wait_with_output();
        let summary = out.as_ref().ok().and_then(|o| {
            let line = String::from_utf8_lossy(&o.stdout);
            serde_json::from_str::<RecordSummary>(line.trim()).ok()
        });
        if summary.is_none() {
            eprintln!(
                "  the recorder of {} did not end well ({:?})",
                self.file.display(),
                out.map(|o| o.status)
            );
        }
        summary
    }
}

/// The launched graph of one run, and where its artefacts go.
struct Graph {
    launched: Launched,
    recorder: Option<Recorder>,
    robot: Robot,
    root: PathBuf,
    log_path: PathBuf,
    started: Instant,
}

impl Graph {
    /// Stops the recorder (what it wrote: its summary), then the graph, and removes its domain
    /// directory. Our node goes before the graph: left until after the launcher removed the
    /// services, it would find them gone and warn of corruption.
    fn stop(self) -> Option<RecordSummary> {
        let Graph {
            launched,
            recorder,
            robot,
            root,
            ..
        } = self;
        let recorded = recorder.and_then(Recorder::finish);
        drop(robot);
        drop(launched);
        let _ = std::fs::remove_dir_all(&root);
        recorded
    }
}

/// Follows the pools' status streams and the simulator's ground truth, recording the timeline.
struct Follow {
    status: Vec<(Resource, Receiver<PoolStatus>)>,
    truth: Receiver<SimTruth>,
    last_truth: SimTruth,
    /// Touches of people and objects, as the simulator reported them.
    contacts: Vec<ContactReport>,
    /// The robot's true pose over time (robot time, x, y, θ), for judging what it believed.
    truth_log: Vec<(f64, [f64; 3])>,
    /// `--chaos`: killing services while the run goes on.
    chaos: Option<chaos::Chaos>,
}

impl Follow {
    fn open(robot: &Robot) -> anyhow::Result<Self> {
        let status = (robot.pools().into_iter())
            .map(|r| Ok((r, Receiver::open(&robot.node, &robot.names.pool_status(r))?)))
            .collect::<anyhow::Result<_>>()?;
        Ok(Self {
            status,
            truth: Receiver::open(&robot.node, &robot.names.truth())?,
            last_truth: SimTruth::default(),
            contacts: Vec::new(),
            truth_log: Vec::new(),
            chaos: None,
        })
    }

    /// Starts `--chaos` (when asked for) against the launched robot.
    fn start_chaos(&mut self, a: &Args, robot: &Robot) -> anyhow::Result<()> {
        if let Some(s) = a.chaos {
            eprintln!(
                "  chaos: a service killed every {s} s ({:?}, seed {})",
                a.chaos_order, a.chaos_seed
            );
            self.chaos = Some(chaos::Chaos::start(
                robot,
                s,
                a.chaos_order,
                a.chaos_seed,
                &a.chaos_services,
            )?);
        }
        Ok(())
    }

    /// Ends the chaos: the last killed services get a few seconds to come back, then the report
    /// (printed too), judged against the pools' listings now.
    fn end_chaos(&mut self, robot: &Robot) -> anyhow::Result<Option<chaos::ChaosReport>> {
        let Some(c) = self.chaos.take() else {
            return Ok(None);
        };
        let mut listings = Vec::new();
        for r in robot.pools() {
            if let Ok(l) = apctl::pool::fetch(robot, r, Duration::from_secs(5)) {
                listings.push((r, l));
            }
        }
        let report = c.finish(Duration::from_secs(5), &listings)?;
        report.print();
        Ok(Some(report))
    }

    /// Waits up to `timeout` for a change of the first pool's status (the base's on the shipped
    /// robots), then takes every pool's statuses that came; returns them in order, each with
    /// its pool.
    fn step(&mut self, timeout: Duration) -> anyhow::Result<Vec<(Resource, PoolStatus)>> {
        if runtime::stop_requested() {
            bail!("stopped by a signal; the robot is stopped too");
        }
        let mut seen = Vec::new();
        let (first, rx) = &self.status[0];
        rx.wait_until(timeout, |s| {
            seen.push((*first, *s));
            true
        })?;
        for (r, rx) in &self.status[1..] {
            rx.drain(|s| seen.push((*r, *s)))?;
        }
        rx.drain(|s| seen.push((*first, *s)))?;
        let (log, contacts) = (&mut self.truth_log, &mut self.contacts);
        self.truth.drain(|t| {
            let c = &t.last_contact;
            if c.stamp.nanos > 0 && c.stamp != self.last_truth.last_contact.stamp {
                contacts.push(ContactReport {
                    t: c.stamp.as_secs_f64(),
                    kind: c.kind.as_str().into(),
                    with: c.with.as_str().into(),
                    robot_speed: c.robot_speed,
                    robot_at: c.robot_at,
                });
            }
            self.last_truth = *t;
            let r = t.robot;
            log.push((t.stamp.as_secs_f64(), [r.x, r.y, r.theta]));
        })?;
        if let Some(c) = &mut self.chaos {
            c.tick(&seen)?;
        }
        Ok(seen)
    }

    fn now(&self) -> f64 {
        self.last_truth.stamp.as_secs_f64()
    }

    /// Where the robot truly was at robot time `t` (the nearest sample).
    fn true_pose(&self, t: f64) -> Option<[f64; 3]> {
        let i = self.truth_log.partition_point(|(s, _)| *s < t);
        [i.checked_sub(1), Some(i)]
            .into_iter()
            .flatten()
            .filter_map(|k| self.truth_log.get(k))
            .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
            .map(|(_, p)| *p)
    }

    /// How the run ended; the ports close here (before the graph stops).
    fn finish(self) -> Ended {
        Ended {
            truth: self.last_truth,
            contacts: self.contacts,
        }
    }
}

impl Args {
    /// The robot configuration this run launches.
    pub fn config_path(&self) -> PathBuf {
        self.config.clone().unwrap_or_else(|| {
            PathBuf::from(match self.name {
                Name::PhotographSearch | Name::ThreePools => "launch/robots/mary.toml",
                _ => "launch/robots/rolloottori.toml",
            })
        })
    }
}

/// The runs a pool sent its executor, each taken once: by the pool's life and the run's id (a run
/// is sent again until the executor takes it, and a pool's next life numbers its runs anew). The
/// pools' status, which [`Follow`] samples, keeps only its latest few changes, so a short Action
/// between two looks would be missed there; every run sent is seen here.
struct Runs {
    sent: SliceReceiver<RunHeader>,
    counted: HashSet<(u64, u64)>,
}

impl Runs {
    fn open(robot: &Robot, pool: Resource) -> anyhow::Result<Self> {
        Ok(Self {
            sent: SliceReceiver::open(&robot.node, &robot.names.exec_run(pool))?,
            counted: HashSet::new(),
        })
    }

    /// Calls `f` with the header of each run sent since the last call and not seen before.
    fn drain(&mut self, mut f: impl FnMut(&RunHeader)) -> anyhow::Result<()> {
        let counted = &mut self.counted;
        self.sent.drain(|h, _| {
            if counted.insert((h.life, h.run_id)) {
                f(h);
            }
        })?;
        Ok(())
    }
}

/// Waits up to `limit` for a sample `f` accepts, in short slices so a stop signal is heard.
fn wait_or_stop<
    T: iceoryx2::prelude::ZeroCopySend + std::fmt::Debug + ipc_types::wire::Checked + 'static,
>(
    rx: &Receiver<T>,
    limit: Duration,
    mut f: impl FnMut(&T) -> bool,
) -> anyhow::Result<bool> {
    let until = Instant::now() + limit;
    while Instant::now() < until {
        if rx.wait_until(Duration::from_millis(200), &mut f)? {
            return Ok(true);
        }
        if runtime::stop_requested() {
            bail!("stopped by a signal; the robot is stopped too");
        }
    }
    Ok(false)
}

/// One robot of a run as it is launched: its configuration, where its log goes, what the run
/// sets in its configuration besides the run's own overrides, and whether it is recorded.
struct Part<'a> {
    config_path: PathBuf,
    /// Its domain's prefix and root end with this (empty for the run's one robot).
    suffix: &'a str,
    log: &'a str,
    sets: Vec<String>,
    /// The file in the run's directory it is recorded into, if it is.
    recording: Option<&'a str>,
}

impl Part<'_> {
    /// The run's robot: `a.config`, logged to `launch.log`, recorded unless `--no-record`.
    fn main(a: &Args) -> Self {
        Part {
            config_path: a.config_path(),
            suffix: "",
            log: "launch.log",
            sets: Vec::new(),
            recording: (!a.no_record).then_some("run.mcap"),
        }
    }
}

/// Starts `ap-launch` with the run's overrides, its log written to `part.log` in `dir`, and
/// waits until it has created the robot's services.
fn start_launcher(
    a: &Args,
    part: &Part<'_>,
    dir: &Path,
    world_file: Option<&Path>,
    prefix: &str,
    root: &Path,
) -> anyhow::Result<(Launched, PathBuf)> {
    let mut launcher = Command::new(sibling("ap-launch")?);
    for o in &part.sets {
        launcher.args(["--set", o]);
    }
    if let Some(w) = world_file {
        launcher.args(["--set", &format!("world={:?}", w.display().to_string())]);
    }
    if a.chaos.is_some() {
        for o in chaos::LAUNCH_OVERRIDES {
            launcher.args(["--set", o]);
        }
    }
    let mut child = launcher
        .arg(&part.config_path)
        // However this process ends, its robot stops.
        .args(["--parent", &std::process::id().to_string()])
        .args(["--set", &format!("time_scale={}", a.time_scale)])
        .args(["--set", &format!("seed={}", a.seed)])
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
    let log_path = dir.join(part.log);
    let mut log = std::fs::File::create(&log_path)?;
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            let _ = writeln!(log, "{line}");
            if line.contains("services in domain") {
                let _ = up_tx.send(());
            }
        }
    });
    let until = Instant::now() + Duration::from_secs(60);
    loop {
        if up_rx.recv_timeout(Duration::from_millis(200)).is_ok() {
            break;
        }
        if runtime::stop_requested() {
            bail!("stopped by a signal; the robot is stopped too");
        }
        if Instant::now() >= until {
            bail!("the launcher did not come up; see {}", log_path.display());
        }
    }
    Ok((launched, log_path))
}

/// Waits until base-control is armed and each pool publishes its status.
fn wait_until_up(graph: &Graph) -> anyhow::Result<()> {
    let up = Duration::from_secs(60);
    let base: Receiver<BaseState> =
        Receiver::open(&graph.robot.node, &graph.robot.names.base_state())?;
    if !wait_or_stop(&base, up, |s| s.armed.known())? {
        bail!(
            "base-control did not come up armed; see {}",
            graph.log_path.display()
        );
    }
    for r in graph.robot.pools() {
        let status: Receiver<PoolStatus> =
            Receiver::open(&graph.robot.node, &graph.robot.names.pool_status(r))?;
        if !wait_or_stop(&status, up, |_| true)? {
            bail!(
                "the {} pool did not come up; see {}",
                r.as_str(),
                graph.log_path.display()
            );
        }
    }
    Ok(())
}

/// Launches the robot of `a.config` in a domain of its own and waits until it is up.
fn launch(
    a: &Args,
    config: &Config,
    dir: &Path,
    world: &str,
    world_file: Option<&Path>,
) -> anyhow::Result<Graph> {
    launch_part(a, &Part::main(a), config, dir, world, world_file)
}

/// Launches one robot of a run, `part`, in a domain of its own and waits until it is up.
fn launch_part(
    a: &Args,
    part: &Part<'_>,
    config: &Config,
    dir: &Path,
    world: &str,
    world_file: Option<&Path>,
) -> anyhow::Result<Graph> {
    let started = Instant::now();
    let tag = format!("{}_{}{}", std::process::id(), a.seed, part.suffix);
    let root = PathBuf::from(format!("/tmp/actionpool/experiment-{tag}"));
    let prefix = format!("apx{tag}");
    // A fresh robot: no state or world database left by an earlier run with this tag.
    if root.exists() {
        std::fs::remove_dir_all(&root).with_context(|| format!("clearing {}", root.display()))?;
    }
    eprintln!(
        "experiment {}: robot `{}` in `{world}`, ×{} real time, seed {}",
        a.name.slug(),
        config.robot,
        a.time_scale,
        a.seed
    );
    let (launched, log_path) = start_launcher(a, part, dir, world_file, &prefix, &root)?;
    // The configuration gives the robot's Resources; the run's own domain overrides its domain.
    let robot = Robot::connect(&RobotArgs {
        config: Some(part.config_path.clone()),
        robot: Some(config.robot.clone()),
        domain: Some(prefix),
        domain_root: Some(root.clone()),
        zenoh: None,
        zenoh_config: None,
    })?;
    // Recording from the moment the services exist, before the pools come up.
    let recorder = match part.recording {
        Some(file) => Some(Recorder::start(&robot, &dir.join(file))?),
        None => None,
    };
    let graph = Graph {
        launched,
        recorder,
        robot,
        root,
        log_path,
        started,
    };
    wait_until_up(&graph)?;
    Ok(graph)
}

pub fn run(a: &Args) -> anyhow::Result<bool> {
    // SIGINT and SIGTERM end the run cleanly (its loops look); SIGKILL ends it at once, and the
    // launcher, started with `--parent`, stops the robot either way.
    runtime::catch_stop_signals();
    let config_path = a.config_path();
    let text = std::fs::read_to_string(&config_path)
        .with_context(|| format!("reading {}", config_path.display()))?;
    let config: Config =
        toml::from_str(&text).map_err(|e| anyhow!("{}: {e}", config_path.display()))?;
    let world_path = config
        .world
        .clone()
        .ok_or_else(|| anyhow!("{} names no world file", config_path.display()))?;
    let slug = a.name.slug();
    let variant = if a.no_exception { "-without" } else { "" };
    let dir = a.out.join(format!("{slug}{variant}-seed{}", a.seed));
    if dir.exists() {
        std::fs::remove_dir_all(&dir).with_context(|| format!("clearing {}", dir.display()))?;
    }
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let world_file = world_with_people(a, &world_path, &dir)?;
    let world = sim::world::World::load(world_file.as_ref().unwrap_or(&world_path))?;
    let w = world_file.as_deref();
    let named = || {
        world.segment(&a.segment).ok_or_else(|| {
            anyhow!(
                "world `{}` has no segment `{}` (it has: {})",
                world.name,
                a.segment,
                world
                    .segments
                    .iter()
                    .map(|s| s.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
    };
    let (plain, guarded) = (
        "TextureWallSegment.xml",
        "TextureWallSegmentWithException.xml",
    );
    let summary = match a.name {
        Name::PoseReservation => pose_reservation(a, &config, &world, &dir, w)?,
        Name::PhotographSearch => photo::run(a, &config, &world, &dir, w)?,
        Name::RemoteModes => remote::run(a, &config, &world, &dir, w)?,
        Name::ThreePools => three_pools::run(a, &config, &world, &dir, w)?,
        Name::TwoRobots => two_robots::run(a, &config, &world, &dir, w)?,
        Name::TextureSegment => {
            textures::run(a, &config, &world, &dir, w, plain, &[named()?], false)?
        }
        Name::TextureException => {
            let task = if a.no_exception { plain } else { guarded };
            textures::run(a, &config, &world, &dir, w, task, &[named()?], false)?
        }
        Name::TextureSegments => {
            if world.segments.is_empty() {
                bail!("world `{}` has no wall segments", world.name);
            }
            let all: Vec<&sim::world::Segment> = world.segments.iter().collect();
            let task = if a.no_exception { plain } else { guarded };
            textures::run(a, &config, &world, &dir, w, task, &all, true)?
        }
    };
    report(slug, &summary, &dir)?;
    Ok(summary.passed)
}

/// The robot's world with the run's people appended (`--people`, or the experiment's own), as
/// `world.toml` in the run's directory (an artefact too: what the simulator ran); `None` when
/// the run adds nobody.
fn world_with_people(a: &Args, world_path: &Path, dir: &Path) -> anyhow::Result<Option<PathBuf>> {
    let extras = |names: &[&str]| -> Vec<PathBuf> {
        names
            .iter()
            .map(|n| PathBuf::from("launch/worlds/extras").join(n))
            .collect()
    };
    let people = match (a.people.is_empty(), a.name) {
        (false, _) => a.people.clone(),
        (true, Name::TextureException) => extras(&["e-visitor.toml"]),
        (true, Name::TextureSegments) => extras(&["e-visitor.toml", "d-greeter.toml"]),
        (true, _) => Vec::new(),
    };
    Ok(if people.is_empty() {
        None
    } else {
        let mut text = std::fs::read_to_string(world_path)
            .with_context(|| format!("reading {}", world_path.display()))?;
        for p in &people {
            text.push_str("\n# added for this run from ");
            text.push_str(&p.display().to_string());
            text.push('\n');
            text.push_str(
                &std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?,
            );
        }
        let file = std::path::absolute(dir.join("world.toml"))?;
        std::fs::write(&file, text)?;
        Some(file)
    })
}

/// Prints the verdict, every problem of a failed run, and the artefacts' paths.
fn report(slug: &str, summary: &Summary, dir: &Path) -> anyhow::Result<()> {
    if summary.passed {
        eprintln!("experiment {slug}: PASSED — {}", summary.headline);
    } else {
        eprintln!("experiment {slug}: FAILED");
        for p in &summary.problems {
            eprintln!("  {p}");
        }
    }
    println!("artefacts in {}:", dir.display());
    let mut files: Vec<String> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path().display().to_string()))
        .collect();
    files.sort();
    for f in files {
        println!("  {f}");
    }
    Ok(())
}

/// Experiment 3 (or 1 on MARY): Random goto Actions time-share the base pose (§7.2.1).
fn pose_reservation(
    a: &Args,
    config: &Config,
    world: &sim::world::World,
    dir: &Path,
    world_file: Option<&Path>,
) -> anyhow::Result<Summary> {
    if world.places.is_empty() {
        bail!("world `{}` has no named places", world.name);
    }
    let graph = launch(a, config, dir, &world.name, world_file)?;
    let robot = &graph.robot;
    let mut follow = Follow::open(robot)?;
    follow.start_chaos(a, robot)?;

    let mut visits = add_visits(a, robot, world)?;
    let deadline = graph.started + Duration::from_secs_f64(a.timeout);
    follow_visits(&mut follow, &mut visits, deadline)?;
    follow.step(Duration::ZERO)?;
    let chaos = follow.end_chaos(robot)?;
    let objects = apctl::world::snapshot(robot).unwrap_or_default();
    let store = world_model::store::Store::open(&graph.root.join("world.db")).ok();
    apctl::world::write_x3d(&objects, store.as_ref(), &dir.join("world.x3d"))?;
    drop(store);
    let wall_time = graph.started.elapsed().as_secs_f64();
    let ended = follow.finish();
    let truth = &ended.truth;
    let recorded = graph.stop();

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
    let headline = format!(
        "{} Actions at their places, no wall touched, {:.0} s robot time in {wall_time:.0} s",
        visits.len(),
        truth.stamp.as_secs_f64()
    );
    let summary = Summary {
        visits,
        ..Summary::new(a, headline, &ended, wall_time, problems)
    }
    .with_chaos(chaos);
    write_artefacts(dir, summary, recorded, a.name.slug())
}

/// "Random goto" (§7.2.1): `a.actions` GotoPlace Actions, each settling on one of the world's
/// free places, at random, as it enters the pool; the pool's reply names the place.
fn add_visits(a: &Args, robot: &Robot, world: &sim::world::World) -> anyhow::Result<Vec<Visit>> {
    let mut visits = Vec::new();
    for _ in 0..a.actions {
        let reply = apctl::command::send(
            robot,
            Resource::named("base"),
            PoolCommand {
                kind: PoolCommandKind::AddAction.into(),
                file: "GotoPlace.xml".into(),
                ..Default::default()
            },
        )?;
        if reply.status != ipc_types::ReplyStatus::Ok {
            bail!("the pool refused an Action: {}", reply.message.as_str());
        }
        let said = reply.message.as_str();
        let Some(place) = said
            .strip_prefix("place ")
            .and_then(|name| world.places.iter().find(|p| p.name == name))
        else {
            bail!("the pool's reply names no place of the world: `{said}`");
        };
        // The pool answers the ids it made: for AddAction, the Action's.
        let action = reply.action_id;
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

    Ok(visits)
}

/// Follows the base pool until every visit ended or `deadline`: when each started, and where
/// the robot truly was when it ended.
fn follow_visits(
    follow: &mut Follow,
    visits: &mut [Visit],
    deadline: Instant,
) -> anyhow::Result<()> {
    let mut running = 0u64;
    let done = |v: &[Visit]| v.iter().all(|v| v.ended_s.is_some());
    while !done(visits) && Instant::now() < deadline {
        for (pool, s) in follow.step(Duration::from_millis(500))? {
            if pool != Resource::named("base") || s.running_action == running {
                continue;
            }
            let now = follow.now();
            let r = follow.last_truth.robot;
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
    Ok(())
}

/// Writes `summary.json` and, from the run's recording, `timeline.svg`; the summary, with what
/// was recorded (a recording that cannot be read is a problem of the run).
fn write_artefacts(
    dir: &Path,
    mut summary: Summary,
    recorded: Option<RecordSummary>,
    slug: &str,
) -> anyhow::Result<Summary> {
    let file = apctl::record::run_file(dir);
    if recorded.is_some() || file.exists() {
        match apctl::recording::Recording::open(&file).and_then(|r| r.timeline()) {
            Ok(records) => std::fs::write(
                dir.join("timeline.svg"),
                timeline::svg(&records, &format!("{slug}, seed {}", summary.seed)),
            )?,
            Err(e) => {
                summary.problems.push(format!("the recording: {e:#}"));
                summary.passed = false;
            }
        }
    }
    summary.recording = recorded;
    std::fs::write(
        dir.join("summary.json"),
        serde_json::to_string_pretty(&summary)? + "\n",
    )?;
    Ok(summary)
}
