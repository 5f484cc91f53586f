//! `ap-bench pool`: the Action pool's durable commands through the process (issue 16 part 3).
//!
//! Starts a real `action-pool --resource base` in a domain of its own (this tool creates the
//! robot's services, as the launcher would; no HAL or executor runs, and the pool is paused, so
//! the figures are the commands' own: decode, apply, journal, sync, reply). Two threads stand in
//! for the PTU pool and the event-listener and acknowledge what the base pool tells them (each
//! Task removed is told to the other pools, and its ELs stopped, durably, until answered: without
//! them those requests pile up). For each size (0,
//! 1,000 and 10,000 Actions, filled with Tasks of ten Actions, 16 instances a command) it measures
//!
//! - **ack latency**: one command at a time, AddTask then RemoveTask of the Task it made, from
//!   sending to the reply (which the pool sends only once the change is on disk);
//! - **durable acks per second**: the same commands with `--window` outstanding;
//! - **bytes written per command**: the process's `wchar` (`/proc/<pid>/io`) over the
//!   throughput run, journal and snapshots together;
//! - the process's **RSS**.
//!
//! At the largest size the pool is killed with SIGKILL and started again, after what the dead
//! process left in the domain is cleaned up as the launcher does before a restart (timed apart):
//! **recovery** is the time the new process reports for reading its snapshot and replaying the
//! journal, when it says it is ready, and the time until it answers a command.

use std::io::BufRead as _;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use iceoryx2::prelude::*;
use ipc_types::el::{ElCommandHeader, ElReply};
use ipc_types::pool::{PoolCommand, PoolCommandKind, PoolReply};
use ipc_types::resources::Resources;
use ipc_types::services::ServiceNames;
use ipc_types::{Name, ReplyStatus, Resource};
use runtime::channel::{Ipc, Receiver, Sender, SliceReceiver};
use runtime::domain::OwnedDomain;

/// Actions each filling Task holds (all in its first set).
const FILL_ACTIONS: usize = 10;
/// Instances one AddTask makes (the wire's limit).
const FILL_INSTANCES: u32 = 16;
const WAIT: Duration = Duration::from_secs(30);

/// An Action the benchmark never runs (the pool is paused): its plan only starts and ends.
fn action_xml(name: &str, x: f64) -> String {
    format!(
        r#"<Action name="{name}" location="{x}, 1, 0" sigma="0.1, 0.1, 0.1" lambda="0.2" time="5, 1">
  <Plan>
    <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
    <SingleTask name="FINALSTATE" category="FlowControl" id="1"/>
    <Connections><Connect From="0" FromPos="3" To="1" ToPos="1"/></Connections>
  </Plan>
</Action>
"#
    )
}

/// `Fill.xml` (ten Actions in one set) and `One.xml` (one Action): what the benchmark adds.
fn write_library(lib: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(lib)?;
    let mut fill = String::from(r#"<Task name="Fill" priority="0.2" permanent="0" replay="0">"#);
    fill.push('\n');
    for i in 0..FILL_ACTIONS {
        fill.push_str(&format!(
            "  <Action filename=\"F{i}.xml\" order=\"0\" wall=\"0\" last=\"1\"/>\n"
        ));
        std::fs::write(
            lib.join(format!("F{i}.xml")),
            action_xml(&format!("F{i}"), i as f64),
        )?;
    }
    fill.push_str("</Task>\n");
    std::fs::write(lib.join("Fill.xml"), fill)?;
    std::fs::write(
        lib.join("One.xml"),
        "<Task name=\"One\" priority=\"0.5\" permanent=\"0\" replay=\"0\">\n  <Action filename=\"O.xml\" order=\"0\" wall=\"0\" last=\"1\"/>\n</Task>\n",
    )?;
    std::fs::write(lib.join("O.xml"), action_xml("O", 3.0))?;
    Ok(())
}

/// The pool process and the lines it writes to stderr, each with when it was read.
struct Proc {
    child: Child,
    lines: mpsc::Receiver<(Instant, String)>,
}

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn spawn(d: &OwnedDomain, state: &Path, lib: &Path) -> anyhow::Result<Proc> {
    let exe = std::env::current_exe()?
        .parent()
        .context("benchmark's directory")?
        .join("action-pool");
    let mut child = Command::new(&exe)
        .args([
            "--robot",
            "bench",
            "--resource",
            "base",
            "--domain",
            &d.prefix,
        ])
        .arg("--domain-root")
        .arg(&d.root)
        .arg("--state-dir")
        .arg(state)
        .arg("--library")
        .arg(lib)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .with_context(|| format!("starting {} (cargo build --release)", exe.display()))?;
    let stderr = child.stderr.take().context("stderr")?;
    let (tx, lines) = mpsc::channel();
    std::thread::spawn(move || {
        for l in std::io::BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
        {
            if tx.send((Instant::now(), l)).is_err() {
                break;
            }
        }
    });
    Ok(Proc { child, lines })
}

/// The bench's end of the pool's command channel.
struct Client {
    tx: Sender<PoolCommand>,
    rx: Receiver<PoolReply>,
    next: u64,
}

impl Client {
    fn command(
        &mut self,
        kind: PoolCommandKind,
        file: &str,
        instances: u32,
        task: u64,
    ) -> PoolCommand {
        self.next += 1;
        PoolCommand {
            id: self.next,
            life: 1,
            sender: Name::new("ap-bench"),
            kind: kind.into(),
            file: file.into(),
            instances,
            task_id: task,
            ..Default::default()
        }
    }

    /// Sends the commands, at most `window` outstanding; returns each one's latency [µs] and reply.
    fn run(
        &mut self,
        cmds: Vec<PoolCommand>,
        window: usize,
    ) -> anyhow::Result<Vec<(f64, PoolReply)>> {
        let mut sent: std::collections::HashMap<u64, Instant> = Default::default();
        let mut out = Vec::with_capacity(cmds.len());
        let mut queue = cmds.into_iter();
        let total = queue.len();
        while out.len() < total {
            while sent.len() < window {
                let Some(c) = queue.next() else { break };
                sent.insert(c.id, Instant::now());
                self.tx.send(c)?;
            }
            let got = self.rx.wait_until(WAIT, |r| {
                if let Some(t) = sent.remove(&r.id) {
                    out.push((t.elapsed().as_secs_f64() * 1e6, r.clone()));
                }
                true
            })?;
            if !got {
                bail!(
                    "no reply within {} s ({} outstanding)",
                    WAIT.as_secs(),
                    sent.len()
                );
            }
        }
        Ok(out)
    }

    /// Sends `Ping` again (the same id) until the pool answers: it may still be starting.
    fn ping(&mut self) -> anyhow::Result<()> {
        let c = self.command(PoolCommandKind::Ping, "", 0, 0);
        let until = Instant::now() + WAIT;
        while Instant::now() < until {
            self.tx.send(c.clone())?;
            if self
                .rx
                .wait_until(Duration::from_millis(200), |r| r.id == c.id)?
            {
                return Ok(());
            }
        }
        bail!("the pool did not answer within {} s", WAIT.as_secs())
    }

    fn one(
        &mut self,
        kind: PoolCommandKind,
        file: &str,
        instances: u32,
        task: u64,
    ) -> anyhow::Result<PoolReply> {
        let c = self.command(kind, file, instances, task);
        let r = self.run(vec![c], 1)?.pop().context("a reply")?.1;
        if r.status.known() == ReplyStatus::Rejected {
            bail!("{kind:?} refused: {}", r.message);
        }
        Ok(r)
    }
}

/// The other pool: acknowledges every command the base pool sends it, until `stop`.
fn other_pool(
    config: iceoryx2::config::Config,
    names: ServiceNames,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> anyhow::Result<()> {
    let node = NodeBuilder::new().config(&config).create::<Ipc>()?;
    let rx: Receiver<PoolCommand> =
        Receiver::open(&node, &names.pool_command(Resource::named("ptu")))?;
    let tx: Sender<PoolReply> = Sender::open(&node, &names.pool_reply(Resource::named("ptu")))?;
    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
        let mut got = Vec::new();
        rx.wait_until(Duration::from_millis(200), |c| {
            got.push(c.clone());
            false
        })?;
        for c in got {
            tx.send(PoolReply {
                life: 7,
                id: c.id,
                sender: c.sender,
                kind: c.kind,
                attempt: c.attempt,
                status: ReplyStatus::Ok.into(),
                ..Default::default()
            })?;
        }
    }
    Ok(())
}

/// The event-listener: acknowledges every EL command of the base pool, until `stop`.
fn event_listener(
    config: iceoryx2::config::Config,
    names: ServiceNames,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> anyhow::Result<()> {
    let node = NodeBuilder::new().config(&config).create::<Ipc>()?;
    let rx: SliceReceiver<ElCommandHeader> = SliceReceiver::open(&node, &names.el_command())?;
    let tx: Sender<ElReply> = Sender::open(&node, &names.el_reply(Resource::named("base")))?;
    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
        let mut got = Vec::new();
        rx.wait_until(Duration::from_millis(200), |h, _| {
            got.push((h.pool, h.id));
            false
        })?;
        for (pool, id) in got {
            tx.send(ElReply {
                life: 9,
                pool,
                id,
                status: ReplyStatus::Ok.into(),
                ..Default::default()
            })?;
        }
    }
    Ok(())
}

fn proc_field(pid: u32, file: &str, key: &str) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/{file}"))
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with(key))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse().ok()))
        })
        .unwrap_or(0)
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    percentile::percentile(v, q).unwrap_or(f64::NAN)
}

/// One measured size.
struct Row {
    actions: usize,
    p50: f64,
    p99: f64,
    per_s: f64,
    bytes: f64,
    rss_mib: f64,
}

pub fn run(sizes: &[usize], commands: usize, window: usize) -> anyhow::Result<()> {
    let scratch = tempfile::tempdir()?;
    let d = OwnedDomain::unique("apbpool", scratch.path())?;
    let node = NodeBuilder::new().config(&d.config).create::<Ipc>()?;
    let names = ServiceNames::new("bench")?;
    let _services = runtime::channel::create_robot(&node, &names, &Resources::default().names())?;
    let lib = scratch.path().join("lib");
    let state = scratch.path().join("state");
    write_library(&lib)?;
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let other = {
        let (config, names, stop) = (d.config.clone(), names.clone(), stop.clone());
        std::thread::spawn(move || other_pool(config, names, stop))
    };
    let el = {
        let (config, names, stop) = (d.config.clone(), names.clone(), stop.clone());
        std::thread::spawn(move || event_listener(config, names, stop))
    };
    let pool = spawn(&d, &state, &lib)?;
    let mut c = Client {
        tx: Sender::open(&node, &names.pool_command(Resource::named("base")))?,
        rx: Receiver::open(&node, &names.pool_reply(Resource::named("base")))?,
        next: 0,
    };
    c.ping()?;
    // Nothing is selected or run: the commands' own cost is what is measured.
    c.one(PoolCommandKind::PausePool, "", 0, 0)?;
    println!(
        "durable commands through the action-pool process (release; AddTask then RemoveTask; the pool paused, no HAL)"
    );
    println!(
        "{:>8} {:>9} {:>10} {:>10} {:>12} {:>12} {:>9}",
        "actions", "commands", "p50 [µs]", "p99 [µs]", "acks/s", "B/command", "RSS [MiB]"
    );
    let mut held = 0usize;
    let mut fill_tasks: Vec<u64> = Vec::new();
    let mut rows = Vec::new();
    for &size in sizes {
        resize(&mut c, &mut held, &mut fill_tasks, size)?;
        let (row, done) = measure(&mut c, pool.child.id(), held, commands, window)?;
        println!(
            "{:>8} {:>9} {:>10.0} {:>10.0} {:>12.0} {:>12.0} {:>9.1}",
            row.actions, done, row.p50, row.p99, row.per_s, row.bytes, row.rss_mib
        );
        rows.push(row);
    }
    if let (Some(first), Some(last)) = (rows.first(), rows.last()) {
        println!(
            "ack p50 at {} Actions is {:.2}× that at {}",
            last.actions,
            last.p50 / first.p50,
            first.actions
        );
    }

    let most = sizes.iter().copied().max().unwrap_or(0);
    let pool = recover(&mut c, pool, &d, &state, &lib, held, most)?;
    drop(pool);
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    other
        .join()
        .map_err(|_| anyhow::anyhow!("the other pool's stand-in panicked"))??;
    el.join()
        .map_err(|_| anyhow::anyhow!("the event-listener's stand-in panicked"))??;
    Ok(())
}

/// Fills the pool with Fill Tasks up to `size` Actions, or empties it down to that.
fn resize(
    c: &mut Client,
    held: &mut usize,
    fill_tasks: &mut Vec<u64>,
    size: usize,
) -> anyhow::Result<()> {
    while *held < size {
        let r = c.one(PoolCommandKind::AddTask, "Fill.xml", FILL_INSTANCES, 0)?;
        let made: Vec<u64> = r.task_ids.iter().copied().filter(|t| *t != 0).collect();
        *held += made.len() * FILL_ACTIONS;
        fill_tasks.extend(made);
    }
    // A smaller size later (`--sizes 0,10000,0`): the same pool emptied again, to tell what
    // the pool's size costs from what the run's time does.
    while *held >= size + FILL_ACTIONS
        && let Some(t) = fill_tasks.pop()
    {
        c.one(PoolCommandKind::RemoveTask, "", 0, t)?;
        *held -= FILL_ACTIONS;
    }
    Ok(())
}

/// One size's latency (one command at a time) and throughput (`window` outstanding), with the
/// bytes the process wrote and its RSS; and the number of commands timed for throughput.
fn measure(
    c: &mut Client,
    pid: u32,
    held: usize,
    commands: usize,
    window: usize,
) -> anyhow::Result<(Row, usize)> {
    // Latency: one at a time.
    let mut lat = Vec::with_capacity(commands);
    for _ in 0..commands / 2 {
        let add = c.command(PoolCommandKind::AddTask, "One.xml", 1, 0);
        let (t_add, r) = c.run(vec![add], 1)?.pop().context("reply")?;
        let task = r.task_ids[0];
        let rm = c.command(PoolCommandKind::RemoveTask, "", 0, task);
        let (t_rm, _) = c.run(vec![rm], 1)?.pop().context("reply")?;
        lat.extend([t_add, t_rm]);
    }
    // Throughput: `window` outstanding, adds then the removes of what they made.
    let wchar0 = proc_field(pid, "io", "wchar:");
    let t0 = Instant::now();
    let mut done = 0;
    while done < commands {
        let adds: Vec<PoolCommand> = (0..window / 2)
            .map(|_| c.command(PoolCommandKind::AddTask, "One.xml", 1, 0))
            .collect();
        let replies = c.run(adds, window)?;
        let rms: Vec<PoolCommand> = replies
            .iter()
            .map(|(_, r)| r.task_ids[0])
            .collect::<Vec<_>>()
            .into_iter()
            .map(|t| c.command(PoolCommandKind::RemoveTask, "", 0, t))
            .collect();
        let n = rms.len();
        c.run(rms, window)?;
        done += 2 * n;
    }
    let elapsed = t0.elapsed().as_secs_f64();
    let wchar = proc_field(pid, "io", "wchar:") - wchar0;
    let row = Row {
        actions: held,
        p50: percentile(&mut lat, 0.5),
        p99: percentile(&mut lat, 0.99),
        per_s: done as f64 / elapsed,
        bytes: wchar as f64 / done as f64,
        rss_mib: proc_field(pid, "status", "VmRSS:") as f64 / 1024.0,
    };
    Ok((row, done))
}

/// Recovery at `most` Actions: the pool filled up to it, killed with SIGKILL and started again;
/// prints the time to load, to ready and to the first answer. The restarted pool.
fn recover(
    c: &mut Client,
    mut pool: Proc,
    d: &OwnedDomain,
    state: &Path,
    lib: &Path,
    mut held: usize,
    most: usize,
) -> anyhow::Result<Proc> {
    while held < most {
        let r = c.one(PoolCommandKind::AddTask, "Fill.xml", FILL_INSTANCES, 0)?;
        held += r.task_ids.iter().filter(|t| **t != 0).count() * FILL_ACTIONS;
    }
    pool.child.kill()?;
    pool.child.wait()?;
    // As the launcher does before it starts a service again: what the dead process left in the
    // domain removed, so that the new one's node finds nothing to clean up.
    let tj = Instant::now();
    let dead = runtime::domain::remove_dead_nodes(&d.config);
    let janitor_ms = tj.elapsed().as_secs_f64() * 1e3;
    let t0 = Instant::now();
    let pool = spawn(d, state, lib)?;
    c.ping()?;
    let answered = t0.elapsed().as_secs_f64() * 1e3;
    let (mut resumed, mut ready) = (None, None);
    while let Ok((at, l)) = pool.lines.recv_timeout(Duration::from_secs(1)) {
        if l.contains("resumed") {
            resumed = Some(l);
        } else if l.contains(": ready") {
            ready = Some((at - t0).as_secs_f64() * 1e3);
            break;
        }
    }
    let resumed = resumed.context("the restarted pool did not say what it resumed")?;
    let load_ms = resumed
        .rsplit_once(" in ")
        .and_then(|(_, t)| t.trim_end_matches(" ms").parse::<f64>().ok());
    println!(
        "recovery after SIGKILL at {held} Actions: state loaded in {} ms; ready (its ports open, its state in) {} ms and first command answered {answered:.0} ms after the new process was started (the ping is sent again every 200 ms until answered)",
        load_ms.map_or("?".into(), |t| format!("{t:.1}")),
        ready.map_or("?".into(), |t| format!("{t:.0}")),
    );
    println!(
        "  before it: the launcher's clean-up of the {dead} dead node(s) took {janitor_ms:.1} ms"
    );
    println!("  ({resumed})");
    let bytes: u64 = std::fs::read_dir(state)?
        .flatten()
        .filter_map(|e| e.metadata().ok().map(|m| m.len()))
        .sum();
    println!("  state directory: {:.1} MB", bytes as f64 / 1e6);
    Ok(pool)
}
