//! The reaction chain through the real processes (docs/rules.md, "Performance"): a person steps
//! in front of the simulated robot → the leg detector's observation → the world model's snapshot
//! in which a believed person is within the EL's threshold → the "human too close" EL fires → its
//! addAction reaches the PTU pool → the pool asks ptu-control what reserving costs → the answer →
//! the pool pre-empts the running Action (the executor is told to abort) → the executor's result →
//! the PTU command of the new Action's reservation. An observer process (this one) subscribes to
//! each hop's channel and stamps the first message of each hop with one monotonic clock. The
//! chain starts at the last observation before the snapshot that makes the EL's condition true
//! (a person is believed once the detector has seen them a few times, so the first observation
//! within 2 m is not the one the EL can react to). Against it: the sum of raw iceoryx2 event hops,
//! measured in the same run (`raw-event`, 64 B), for the eight process-to-process messages the
//! chain needs and for the five stages the issue names.
//!
//! The EL is the shipped one's condition at its shipped 10 Hz: an EL looks at every world-model
//! change when it arrives. The person walks up to 1.2 m in front of the robot and back, again and
//! again.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use iceoryx2::prelude::*;
use ipc_types::Resource;
use ipc_types::base::{CostEstimate, CostReplyHeader, CostRequestHeader, CostTarget};
use ipc_types::el::{ElEvent, ElEventKind};
use ipc_types::executor::{Control, ControlKind, Outcome, RunResult};
use ipc_types::pool::{PoolCommand, PoolCommandKind};
use ipc_types::ptu::{PtuCommand, PtuCommandKind};
use ipc_types::services::ServiceNames;
use ipc_types::world::{WmObject, WmObservation, WmSnapshotHeader};
use runtime::channel::{Ipc, Receiver, SliceReceiver};

use crate::{fmt_ns, summarize};

const HALL: &str = r#"
name = "reaction hall"
start = [2.0, 4.0, 0.0]
[[wall]]
points = [[0.0, 0.0], [10.0, 0.0], [10.0, 8.0], [0.0, 8.0], [0.0, 0.0]]
[[person]]
name = "stepper"
path = [[3.2, 7.0], [3.2, 4.3], [3.2, 7.0]]
pauses = [3.0, 2.0, 3.0]
repeat = true
speed = 1.2
start_s = 2.0
"#;

/// The PTU's standing Action: a long sleep, watched by "human too close".
const WATCH: &str = r#"<Task name="Watch" priority="0.5" permanent="0" replay="1">
  <Action filename="Patrol.xml" order="0" wall="0" last="1"/>
</Task>"#;
const PATROL: &str = r#"<Action name="Patrol" location="0, 0, 1" lambda="0.2" time="60, 1">
  <ELstart><ADD EL_ID="1" filename="BenchTooClose.xml"/></ELstart>
  <ELfinal><RM EL_ID="1"/></ELfinal>
  <Plan>
    <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
    <SingleTask name="sleep" category="any" id="1">
      <Parameter type="Double" value="600" name="sleepTime"/>
    </SingleTask>
    <SingleTask name="FINALSTATE" category="FlowControl" id="2"/>
    <Connections>
      <Connect From="0" FromPos="3" To="1" ToPos="1"/>
      <Connect From="1" FromPos="3" To="2" ToPos="1"/>
    </Connections>
  </Plan>
</Action>"#;
const TOO_CLOSE: &str = r#"<ELheader name="Human too close" threshold="2.0" exeFilename="human_too_close" frequency="10">
  <RESPONSE command="addAction" filename="TrackHuman.xml" pool="ptu"/>
</ELheader>"#;

/// The EL's threshold [m]: the chain starts when a believed person is nearer.
const THRESHOLD: f64 = 2.0;
/// Existence from which the EL takes an object for a person (`event_listener::host`).
const BELIEVED: f64 = 0.5;

/// The stamps of one chain, in order.
const STAGES: usize = 9;
const HOPS: [&str; STAGES - 1] = [
    "observation → world-model snapshot",
    "snapshot → EL fired",
    "EL fired → addAction at the pool",
    "addAction → cost request",
    "cost request → cost reply",
    "cost reply → executor told to abort",
    "abort → executor's result",
    "result → PTU command",
];
/// Process-to-process messages on the chain: leg-detector → world model → event-listener →
/// pool → ptu-control → pool → executor → pool → ptu-control.
const MESSAGES: f64 = 8.0;
/// Messages relayed through forward-only processes, for the chain's floor beside the robot
/// (spread over the chains: at least this many in all, the same number after each chain —
/// 10 after each of 16 chains, 160).
const RELAY_SAMPLES: usize = 150;
/// Between two relayed messages: each relay is asleep when its turn comes, as a service is.
const RELAY_GAP: Duration = Duration::from_millis(20);
/// The stages the issue names: perception → world model → EL → pool → executor → PTU command.
const STAGE_HOPS: f64 = 5.0;

struct Launched(Child);

impl Drop for Launched {
    fn drop(&mut self) {
        if let Ok(pid) = i32::try_from(self.0.id()) {
            let _ = nix::sys::signal::kill(
                nix::unistd::Pid::from_raw(pid),
                nix::sys::signal::Signal::SIGTERM,
            );
        }
        let deadline = Instant::now() + Duration::from_secs(15);
        while Instant::now() < deadline {
            if let Ok(Some(_)) = self.0.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// One chain's stamps: when each hop's first message arrived.
#[derive(Debug, Default, Clone)]
struct Chain {
    at: [Option<Instant>; STAGES],
}

/// The bench's robot, launched in a domain of its own, with the channels it stamps open.
struct Bench {
    _graph: Launched,
    _dir: tempfile::TempDir,
    node: Node<Ipc>,
    names: ServiceNames,
    robot: launch::config::Robot,
    ports: Ports,
}

pub fn run(config: &Path, chains: usize, ends_only: bool, raw_p50_ns: f64) -> anyhow::Result<()> {
    let bench = launch_robot(config, ends_only)?;
    add_watch_task(&bench)?;
    eprintln!("reaction: robot up; a person steps up to 1.2 m in front of it, {chains} times");
    let (done, relayed_ns) = observe(&bench, chains, ends_only)?;
    if done.is_empty() {
        bail!("no reaction chain completed");
    }
    report(&done, &relayed_ns, ends_only, raw_p50_ns);
    Ok(())
}

/// Launches `config`'s robot in real time in the bench's hall, with its Tasks, and opens the
/// channels to stamp once the launcher has created them.
fn launch_robot(config: &Path, ends_only: bool) -> anyhow::Result<Bench> {
    let launch = crate::launcher()?;
    let dir = tempfile::tempdir()?;
    let lib = dir.path().join("lib");
    std::fs::create_dir_all(&lib)?;
    for (f, text) in [
        ("Watch.xml", WATCH),
        ("Patrol.xml", PATROL),
        ("BenchTooClose.xml", TOO_CLOSE),
    ] {
        std::fs::write(lib.join(f), text)?;
    }
    let world = dir.path().join("hall.toml");
    std::fs::write(&world, HALL)?;
    let root = dir.path().join("root");
    let prefix = format!("apreact{}", std::process::id());
    let shipped = std::fs::canonicalize("tasks/library").context("run from the repository root")?;
    let child = Command::new(&launch)
        .arg(config)
        .args(["--set", &format!("world={:?}", world.display().to_string())])
        .args(["--set", "time_scale=1"])
        .args(["--set", &format!("domain.prefix={prefix:?}")])
        .args([
            "--set",
            &format!("domain.root={:?}", root.display().to_string()),
        ])
        .args([
            "--set",
            &format!(
                "paths.library=[{:?}, {:?}]",
                lib.display().to_string(),
                shipped.display().to_string()
            ),
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .context("starting ap-launch")?;
    let graph = Launched(child);
    // The launcher creates the domain and its services first.
    let deadline = Instant::now() + Duration::from_secs(30);
    let node = loop {
        if root.is_dir()
            && let Ok(config_i) = runtime::domain::config(&prefix, &root)
            && let Ok(n) = NodeBuilder::new().config(&config_i).create::<Ipc>()
        {
            break n;
        }
        if Instant::now() > deadline {
            bail!("the robot did not come up");
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    let robot = launch::config::Robot::load_with(config, &[])?;
    let names = ServiceNames::new(&robot.robot)?;
    let deadline = Instant::now() + Duration::from_secs(30);
    let ports = loop {
        match Ports::open(&node, &names, ends_only) {
            Ok(p) => break p,
            Err(e) if Instant::now() > deadline => return Err(e),
            Err(_) => std::thread::sleep(Duration::from_millis(200)),
        }
    };
    Ok(Bench {
        _graph: graph,
        _dir: dir,
        node,
        names,
        robot,
        ports,
    })
}

/// The Watch Task on the PTU pool, sent until the pool answers: Patrol runs, watched by the EL.
fn add_watch_task(bench: &Bench) -> anyhow::Result<()> {
    let (node, names) = (&bench.node, &bench.names);
    let life = peer_protocol::Life::random();
    let mut add = PoolCommand {
        life: life.get(),
        id: peer_protocol::RequestIds::new(life).next_id(),
        sender: ipc_types::Name::new("ap-bench"),
        kind: PoolCommandKind::AddTask.into(),
        file: "Watch.xml".into(),
        instances: 1,
        ..Default::default()
    };
    let pool: runtime::channel::Sender<PoolCommand> =
        runtime::channel::Sender::open(node, &names.pool_command(Resource::named("ptu")))?;
    let replies: Receiver<ipc_types::pool::PoolReply> =
        Receiver::open(node, &names.pool_reply(Resource::named("ptu")))?;
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut answer = None;
    while answer.is_none() {
        if Instant::now() > deadline {
            bail!("the PTU pool never took the Watch Task");
        }
        if pool.send(add.clone())? > 0 {
            replies.wait_until(Duration::from_millis(500), |r| {
                if r.id == add.id && r.sender.as_str() == "ap-bench" {
                    answer = Some(r.clone());
                }
                answer.is_some()
            })?;
            // Sent again (the same id) until answered: marked as the repeat it is.
            add.attempt += 1;
        } else {
            std::thread::sleep(Duration::from_millis(200));
        }
    }
    if let Some(r) = answer.filter(|r| r.status != ipc_types::ReplyStatus::Ok) {
        bail!(
            "the PTU pool refused the Watch Task: {}",
            r.message.as_str()
        );
    }
    Ok(())
}

/// Stamps each hop of `chains` chains as its first message arrives, and samples the relay floors
/// after each; the chains completed and the floors' one-way times [ns].
fn observe(
    bench: &Bench,
    chains: usize,
    ends_only: bool,
) -> anyhow::Result<(Vec<Chain>, [Vec<f64>; 2])> {
    let ports = &bench.ports;
    let waitset = WaitSetBuilder::new().create::<Ipc>()?;
    let ends = [
        ports.observations.listener(),
        ports.snapshots.listener(),
        ports.ptu.listener(),
    ];
    let between = ports.between.as_ref().map(|b| {
        [
            b.els.listener(),
            b.pool.listener(),
            b.cost_requests.listener(),
            b.cost_replies.listener(),
            b.control.listener(),
            b.results.listener(),
        ]
    });
    let mut _guards = Vec::new();
    for l in ends.into_iter().chain(between.into_iter().flatten()) {
        _guards.push(waitset.attach_notification(l)?);
    }
    // The same eight hops with no service's work in them, beside the running robot; and five.
    // Sampled after each chain (while the person walks away), so the floor and the chains are
    // measured in the same minutes.
    // Placed as the chain's services are (the PTU pool's `cpus`), so that the floor's hops wake
    // their next as the chain's do.
    let placed = chain_cpus(&bench.robot)?;
    let mut relays = [
        crate::relay::RelayChain::start(MESSAGES as usize, &placed)?,
        crate::relay::RelayChain::start(STAGE_HOPS as usize, &placed)?,
    ];
    let mut relayed_ns: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    let per_chain = RELAY_SAMPLES.div_ceil(chains.max(1));
    let mut watch = Watch {
        current: Chain::default(),
        last_near_observation: None,
        armed: true,
    };
    let mut done: Vec<Chain> = Vec::new();
    let end = Instant::now() + Duration::from_secs(30 + 8 * chains as u64);
    while done.len() < chains && Instant::now() < end {
        crate::relay::wait_once(&waitset, Duration::from_millis(500))?;
        stamp(ports, ends_only, &mut watch)?;
        if watch.current.at[STAGES - 1].is_some() {
            watch.armed = false;
            done.push(std::mem::take(&mut watch.current));
            eprintln!("reaction: chain {} of {chains}", done.len());
            // No chain can start before the person has walked away (re-armed): seconds.
            for (r, ns) in relays.iter_mut().zip(&mut relayed_ns) {
                ns.extend(r.sample(per_chain, RELAY_GAP)?);
            }
        } else if watch.current.at[0].is_some_and(|t| t.elapsed() > Duration::from_secs(3)) {
            let got: Vec<bool> = watch.current.at.iter().map(Option::is_some).collect();
            eprintln!("reaction: a person came close but the chain stopped (hops seen: {got:?})");
            // A person within the threshold that did not set the chain off (the EL had fired for
            // them already, or Patrol was not running): start again with the next one.
            watch.armed = false;
            watch.current = Chain::default();
        }
    }
    Ok((done, relayed_ns))
}

/// What the observer knows between wake-ups: the chain being stamped, the latest observation of
/// a person within the threshold not yet followed by a snapshot, and whether a person coming
/// near starts a chain (not before the last one walked away).
struct Watch {
    current: Chain,
    last_near_observation: Option<Instant>,
    armed: bool,
}

/// Takes what came in one wake-up and stamps the hops it shows.
fn stamp(ports: &Ports, ends_only: bool, w: &mut Watch) -> anyhow::Result<()> {
    // Everything that came in this wake-up gets one stamp, taken in hop order: messages
    // delivered together cannot be ordered by when this process looked at them.
    let now = Instant::now();
    let hit = |k: usize, c: &mut Chain| {
        if c.at[k].is_none() && hit_from(ends_only, k, c).is_some() {
            c.at[k] = Some(now);
        }
    };
    ports.observations.drain(|o| {
        if o.kind.as_str() == "human" && o.existence > 0.0 {
            w.last_near_observation = Some(now);
        }
    })?;
    // The EL's condition, as it sees the world: a believed person nearer than the threshold.
    ports.snapshots.drain(|_, objects| {
        let robot = objects
            .iter()
            .find(|o| o.id == ipc_types::world::ROBOT)
            .map_or((0.0, 0.0), |r| (r.place[0], r.place[1]));
        let nearest = objects
            .iter()
            .filter(|o| o.kind.as_str() == "human" && o.existence >= BELIEVED)
            .map(|o| (o.place[0] - robot.0).hypot(o.place[1] - robot.1))
            .fold(f64::INFINITY, f64::min);
        if w.armed && nearest < THRESHOLD && w.current.at[1].is_none() {
            w.current.at[0] = w.last_near_observation.or(Some(now));
            w.current.at[1] = Some(now);
        }
        // "Too close" clears at 1.2 times its threshold: then it can fire again.
        if nearest > THRESHOLD * 1.3 {
            w.armed = true;
        }
        w.last_near_observation = None;
    })?;
    if let Some(b) = &ports.between {
        b.els.drain(|e| {
            if e.event == ElEventKind::Fired && e.kind_name.as_str() == "human_too_close" {
                hit(2, &mut w.current);
            }
        })?;
        b.pool.drain(|c| {
            if c.kind == PoolCommandKind::AddAction && c.sender.as_str() == "event-listener" {
                // The EL sends its pool command before it announces the firing: the
                // command is the firing, when it is seen first.
                hit(2, &mut w.current);
                hit(3, &mut w.current);
            }
        })?;
        b.cost_requests.drain(|_, _| hit(4, &mut w.current))?;
        b.cost_replies.drain(|_, _| hit(5, &mut w.current))?;
        b.control.drain(|c| {
            if c.kind == ControlKind::Abort {
                hit(6, &mut w.current);
            }
        })?;
        b.results.drain(|r| {
            if r.outcome == Outcome::Aborted {
                hit(7, &mut w.current);
            }
        })?;
    }
    ports.ptu.drain(|c| {
        if matches!(
            c.kind.known(),
            PtuCommandKind::PointObject | PtuCommandKind::Track
        ) {
            hit(8, &mut w.current);
        }
    })?;
    Ok(())
}

/// The hop a stamp counts from: the one before, or with the ends only the first (the hops
/// between are not stamped).
fn hit_from(ends_only: bool, k: usize, c: &Chain) -> Option<Instant> {
    if ends_only { c.at[1] } else { c.at[k - 1] }
}

/// Prints each hop's p50, p99 and max, the end to end, and its ratios to the raw and relayed hops.
fn report(done: &[Chain], relayed_ns: &[Vec<f64>; 2], ends_only: bool, raw_p50_ns: f64) {
    let relayed_samples = relayed_ns[0].len();
    let relayed = summarize(&relayed_ns[0]);
    let relayed_stages = summarize(&relayed_ns[1]);
    let span = |c: &Chain, a: usize, b: usize| -> Option<f64> {
        Some(c.at[b]?.saturating_duration_since(c.at[a]?).as_nanos() as f64)
    };
    println!();
    println!(
        "reaction chain through the processes ({} chains; observer-stamped, one monotonic clock):",
        done.len()
    );
    println!("{:<40} {:>10} {:>10} {:>10}", "hop", "p50", "p99", "max");
    let row = |name: &str, v: Vec<f64>| {
        let s = summarize(&v);
        println!(
            "{name:<40} {:>10} {:>10} {:>10}",
            fmt_ns(s.p50),
            fmt_ns(s.p99),
            fmt_ns(s.max)
        );
    };
    if ends_only {
        row(HOPS[0], done.iter().filter_map(|c| span(c, 0, 1)).collect());
        row(
            "snapshot → PTU command",
            done.iter().filter_map(|c| span(c, 1, STAGES - 1)).collect(),
        );
    } else {
        for (k, name) in HOPS.iter().enumerate() {
            row(
                name,
                done.iter().filter_map(|c| span(c, k, k + 1)).collect(),
            );
        }
    }
    let e2e: Vec<f64> = done.iter().filter_map(|c| span(c, 0, STAGES - 1)).collect();
    row("end to end", e2e.clone());
    let e2e = summarize(&e2e);
    for (hops, what) in [
        (MESSAGES, "messages on the chain"),
        (STAGE_HOPS, "stages named"),
    ] {
        let raw = hops * raw_p50_ns;
        println!(
            "raw iceoryx2 event hop p50 {} × {hops} {what} = {}; end to end p50 / that = {:.1}",
            fmt_ns(raw_p50_ns),
            fmt_ns(raw),
            e2e.p50 / raw.max(1.0),
        );
    }
    for (hops, r) in [(MESSAGES, &relayed), (STAGE_HOPS, &relayed_stages)] {
        println!(
            "{hops} hops relayed through processes that only forward, beside the running robot ({relayed_samples} messages, a few after each chain): p50 {} ({:.1} × the raw hops), p99 {}; end to end p50 / that = {:.1}{}",
            fmt_ns(r.p50),
            r.p50 / (hops * raw_p50_ns).max(1.0),
            fmt_ns(r.p99),
            e2e.p50 / r.p50.max(1.0),
            if hops == MESSAGES {
                " (aim ≤ 1.5)"
            } else {
                ""
            },
        );
    }
    println!("end to end p99 {} (aim < 1 ms)", fmt_ns(e2e.p99));
}

/// The CPUs the robot's PTU pool runs on, as its configuration places it (empty: any) — those of
/// the CPUs this process may use, as the launcher keeps them.
fn chain_cpus(robot: &launch::config::Robot) -> anyhow::Result<Vec<usize>> {
    let listed = robot
        .services
        .iter()
        .find(|s| s.program == "action-pool" && s.args.iter().any(|a| a == "ptu"))
        .and_then(|s| s.cpus.clone())
        .unwrap_or_default();
    let allowed = nix::sched::sched_getaffinity(nix::unistd::Pid::from_raw(0))?;
    Ok(listed
        .into_iter()
        .map(|c| c as usize)
        .filter(|&c| allowed.is_set(c).unwrap_or(false))
        .collect())
}

struct Ports {
    observations: Receiver<WmObservation>,
    snapshots: SliceReceiver<WmSnapshotHeader, WmObject>,
    ptu: Receiver<PtuCommand>,
    /// The hops between the ends; not opened with `--ends-only` (no sample is copied to this
    /// process on the way, no look at them wakes it).
    between: Option<Between>,
}

struct Between {
    els: Receiver<ElEvent>,
    pool: Receiver<PoolCommand>,
    cost_requests: SliceReceiver<CostRequestHeader, CostTarget>,
    cost_replies: SliceReceiver<CostReplyHeader, CostEstimate>,
    control: Receiver<Control>,
    results: Receiver<RunResult>,
}

impl Ports {
    fn open(node: &Node<Ipc>, n: &ServiceNames, ends_only: bool) -> anyhow::Result<Self> {
        let ptu = Resource::named("ptu");
        let between = if ends_only {
            None
        } else {
            Some(Between {
                els: Receiver::open(node, &n.el_event())?,
                pool: Receiver::open(node, &n.pool_command(ptu))?,
                cost_requests: SliceReceiver::open(node, &n.cost_request(ptu))?,
                cost_replies: SliceReceiver::open(node, &n.cost_reply(ptu))?,
                control: Receiver::open(node, &n.exec_control(ptu))?,
                results: Receiver::open(node, &n.exec_result(ptu))?,
            })
        };
        Ok(Self {
            observations: Receiver::open(node, &n.wm_observation())?,
            snapshots: SliceReceiver::open(node, &n.wm_snapshot())?,
            ptu: Receiver::open(node, &n.ptu_command())?,
            between,
        })
    }
}
