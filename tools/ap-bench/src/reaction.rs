//! The reaction chain through the real processes (issue 8 part 4, DESIGN.md §9): a person steps
//! in front of the simulated robot → the leg detector's observation → the world model's change →
//! the "human too close" EL fires → its addAction reaches the PTU pool → the pool pre-empts the
//! running Action (the executor is told to abort) → the PTU command of the new Action's
//! reservation. An observer process (this one) subscribes to each hop's channel and stamps the
//! first message of each hop with one monotonic clock; the chain starts at the first observation
//! that puts a person within the EL's threshold. Against it: the sum of raw iceoryx2 event hops,
//! measured in the same run (`raw-event`, 64 B).
//!
//! The EL used here runs at 1 kHz (the shipped one at 10 Hz, which alone would add up to 100 ms);
//! the person walks up to 1.2 m in front of the robot and back, again and again.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use iceoryx2::prelude::*;
use ipc_types::Resource;
use ipc_types::base::BaseState;
use ipc_types::channel::{Ipc, Receiver};
use ipc_types::el::{ElEvent, ElEventKind};
use ipc_types::executor::{Control, ControlKind};
use ipc_types::pool::{PoolCommand, PoolCommandKind};
use ipc_types::ptu::{PtuCommand, PtuCommandKind};
use ipc_types::services::ServiceNames;
use ipc_types::world::{WmChange, WmObservation};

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
const TOO_CLOSE: &str = r#"<ELheader name="Human too close" threshold="2.0" exeFilename="human_too_close" frequency="1000">
  <RESPONSE command="addAction" filename="TrackHuman.xml" pool="ptu"/>
</ELheader>"#;

/// The EL's threshold [m]: the chain starts when an observation puts a person nearer.
const THRESHOLD: f64 = 2.0;

const HOPS: [&str; 6] = [
    "observation → world-model change",
    "change → EL fired",
    "EL fired → addAction at the pool",
    "addAction → executor told to abort",
    "abort → PTU command",
    "end to end",
];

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
    person: Option<u64>,
    at: [Option<Instant>; 6],
}

pub fn run(config: &Path, chains: usize, raw_p50_ns: f64) -> anyhow::Result<()> {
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
    let _graph = Launched(child);
    // The launcher creates the domain and its services first.
    let deadline = Instant::now() + Duration::from_secs(30);
    let node = loop {
        if root.is_dir()
            && let Ok(config_i) = ipc_types::domain::config(&prefix, &root)
            && let Ok(n) = NodeBuilder::new().config(&config_i).create::<Ipc>()
        {
            break n;
        }
        if Instant::now() > deadline {
            bail!("the robot did not come up");
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    let robot = toml_robot(config)?;
    let names = ServiceNames::new(&robot)?;
    let deadline = Instant::now() + Duration::from_secs(30);
    let ports = loop {
        match Ports::open(&node, &names) {
            Ok(p) => break p,
            Err(e) if Instant::now() > deadline => return Err(e),
            Err(_) => std::thread::sleep(Duration::from_millis(200)),
        }
    };
    // The Watch Task on the PTU pool: Patrol runs, watched by the 1 kHz EL.
    let add = PoolCommand {
        id: 1,
        sender: ipc_types::Name::new("ap-bench"),
        kind: PoolCommandKind::AddTask,
        file: "Watch.xml".into(),
        instances: 1,
        ..Default::default()
    };
    let pool: ipc_types::channel::Sender<PoolCommand> =
        ipc_types::channel::Sender::open(&node, &names.pool_command(Resource::Ptu))?;
    let replies: Receiver<ipc_types::pool::PoolReply> =
        Receiver::open(&node, &names.pool_reply(Resource::Ptu))?;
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
    eprintln!("reaction: robot up; a person steps up to 1.2 m in front of it, {chains} times");

    let waitset = WaitSetBuilder::new().create::<Ipc>()?;
    let _guards = [
        waitset.attach_notification(ports.observations.listener())?,
        waitset.attach_notification(ports.changes.listener())?,
        waitset.attach_notification(ports.els.listener())?,
        waitset.attach_notification(ports.pool.listener())?,
        waitset.attach_notification(ports.control.listener())?,
        waitset.attach_notification(ports.ptu.listener())?,
    ];
    let mut robot_at = (2.0, 4.0);
    let mut current = Chain::default();
    let mut done: Vec<Chain> = Vec::new();
    let mut armed = true;
    let end = Instant::now() + Duration::from_secs(30 + 8 * chains as u64);
    while done.len() < chains && Instant::now() < end {
        waitset
            .wait_and_process_once_with_timeout(
                |_| CallbackProgression::Continue,
                Duration::from_millis(500),
            )
            .map_err(|e| anyhow::anyhow!("WaitSet: {e:?}"))?;
        // Everything that came in this wake-up gets one stamp, taken in hop order: messages
        // delivered together cannot be ordered by when this process looked at them.
        let now = Instant::now();
        let hit = |k: usize, c: &mut Chain| {
            if c.at[k].is_none() && c.at[k - 1].is_some() {
                c.at[k] = Some(now);
            }
        };
        ports
            .base
            .drain(|s| robot_at = (s.pose.pose.x, s.pose.pose.y))?;
        ports.observations.drain(|o| {
            if o.kind.as_str() != "human" || o.existence <= 0.0 {
                return;
            }
            let d = (o.place[0] - robot_at.0).hypot(o.place[1] - robot_at.1);
            if armed && d < THRESHOLD && current.at[0].is_none() {
                current.at[0] = Some(now);
            }
            if d > 3.0 {
                armed = true;
            }
        })?;
        // The robot's own pose changes many times a second: not this chain's.
        ports.changes.drain(|c| {
            if c.object != ipc_types::world::ROBOT {
                hit(1, &mut current);
            }
        })?;
        ports.els.drain(|e| {
            if e.event == ElEventKind::Fired && e.kind_name.as_str() == "human_too_close" {
                current.person = Some(e.object);
                hit(2, &mut current);
            }
        })?;
        ports.pool.drain(|c| {
            if c.kind == PoolCommandKind::AddAction && c.sender.as_str() == "event-listener" {
                hit(3, &mut current);
            }
        })?;
        ports.control.drain(|c| {
            if c.kind == ControlKind::Abort {
                hit(4, &mut current);
            }
        })?;
        ports.ptu.drain(|c| {
            if matches!(c.kind, PtuCommandKind::PointObject | PtuCommandKind::Track) {
                hit(5, &mut current);
            }
        })?;
        if current.at[5].is_some() {
            armed = false;
            done.push(std::mem::take(&mut current));
            eprintln!("reaction: chain {} of {chains}", done.len());
        } else if current.at[0].is_some_and(|t| t.elapsed() > Duration::from_secs(3)) {
            let got: Vec<bool> = current.at.iter().map(Option::is_some).collect();
            eprintln!("reaction: a person came close but the chain stopped (hops seen: {got:?})");
            // A person within the threshold that did not set the chain off (the EL had fired for
            // them already, or Patrol was not running): start again with the next one.
            current = Chain::default();
        }
    }
    if done.is_empty() {
        bail!("no reaction chain completed");
    }
    let hop = |k: usize| -> Vec<f64> {
        done.iter()
            .filter_map(|c| {
                let (a, b) = if k == 5 {
                    (c.at[0]?, c.at[5]?)
                } else {
                    (c.at[k]?, c.at[k + 1]?)
                };
                Some(b.saturating_duration_since(a).as_nanos() as f64)
            })
            .collect()
    };
    let raw_sum = 5.0 * raw_p50_ns;
    println!();
    println!(
        "reaction chain through the processes ({} chains; observer-stamped, one monotonic clock):",
        done.len()
    );
    println!("{:<40} {:>10} {:>10} {:>10}", "hop", "p50", "p99", "max");
    for (k, name) in HOPS.iter().enumerate() {
        let s = summarize(&hop(k));
        println!(
            "{name:<40} {:>10} {:>10} {:>10}",
            fmt_ns(s.p50),
            fmt_ns(s.p99),
            fmt_ns(s.max)
        );
    }
    let e2e = summarize(&hop(5));
    println!(
        "raw iceoryx2 event hop p50 {} × 5 hops = {}; end to end p50 / that = {:.1} (aim ≤ 1.5), p99 {} (aim < 2 ms)",
        fmt_ns(raw_p50_ns),
        fmt_ns(raw_sum),
        e2e.p50 / raw_sum.max(1.0),
        fmt_ns(e2e.p99)
    );
    Ok(())
}

fn toml_robot(config: &Path) -> anyhow::Result<String> {
    let text = std::fs::read_to_string(config)?;
    text.lines()
        .find_map(|l| {
            l.strip_prefix("robot")
                .and_then(|r| r.trim().strip_prefix('='))
                .map(|v| v.trim().trim_matches('"').to_string())
        })
        .context("the configuration names no robot")
}

struct Ports {
    observations: Receiver<WmObservation>,
    base: Receiver<BaseState>,
    changes: Receiver<WmChange>,
    els: Receiver<ElEvent>,
    pool: Receiver<PoolCommand>,
    control: Receiver<Control>,
    ptu: Receiver<PtuCommand>,
}

impl Ports {
    fn open(node: &Node<Ipc>, n: &ServiceNames) -> anyhow::Result<Self> {
        Ok(Self {
            observations: Receiver::open(node, &n.wm_observation())?,
            base: Receiver::open(node, &n.base_state())?,
            changes: Receiver::open(node, &n.wm_change())?,
            els: Receiver::open(node, &n.el_event())?,
            pool: Receiver::open(node, &n.pool_command(Resource::Ptu))?,
            control: Receiver::open(node, &n.exec_control(Resource::Ptu))?,
            ptu: Receiver::open(node, &n.ptu_command())?,
        })
    }
}
