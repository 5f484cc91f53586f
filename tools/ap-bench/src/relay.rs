//! What a chain of event hops costs on this machine while a robot runs: a message relayed
//! through processes that sleep in a WaitSet and do nothing but forward it — the reaction
//! chain's transport and wake-ups without any service's work. The reaction benchmark samples it
//! after each of its chains, with the robot's graph running beside it (its simulator, the person
//! walking), so the relays wait for a core as the services do, in the same minutes, on the CPUs
//! the robot's configuration gives the chain's services (their `cpus`); pinned and alone, one hop
//! is the raw event hop of the transport table.
//!
//! `hops` messages: this process sends on `relay/0`, relay process `i` (1 ≤ i < hops) forwards
//! from `relay/i-1` to `relay/i`, and this process receives on `relay/hops-1`.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use runtime::channel::{ChannelOptions, Created, Ipc, Receiver, Sender, create};

fn name(run: &str, i: usize) -> String {
    format!("{run}/relay/{i}")
}

/// One wait of this process's WaitSet, `timeout` at most. A SIGINT or SIGTERM (Ctrl-C) is an
/// error: the benchmark stops there, and what it started (the robot, the relays) stops with it.
pub fn wait_once(waitset: &WaitSet<Ipc>, timeout: Duration) -> anyhow::Result<()> {
    match waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, timeout) {
        Ok(WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) => {
            bail!("interrupted")
        }
        Ok(_) => Ok(()),
        Err(e) => bail!("WaitSet: {e:?}"),
    }
}

/// One relay process: forwards what comes on `relay/index-1` to `relay/index` until nothing has
/// come for 120 s (the benchmark stops it when it is done; between two samples of the reaction
/// benchmark a person walks away and back, some seconds).
pub fn relay(
    domain: &str,
    root: &Path,
    run: &str,
    index: usize,
    cpus: &[usize],
) -> anyhow::Result<()> {
    if !cpus.is_empty() {
        let mut set = nix::sched::CpuSet::new();
        for &c in cpus {
            set.set(c)?;
        }
        nix::sched::sched_setaffinity(nix::unistd::Pid::from_raw(0), &set)?;
    }
    let config = runtime::domain::config(domain, root)?;
    let node = NodeBuilder::new().config(&config).create::<Ipc>()?;
    let from: Receiver<u64> = Receiver::open(&node, &name(run, index - 1))?;
    let to: Sender<u64> = Sender::open(&node, &name(run, index))?;
    let waitset = WaitSetBuilder::new().create::<Ipc>()?;
    let _g = waitset.attach_notification(from.listener())?;
    loop {
        let mut notified = false;
        let result = waitset
            .wait_and_process_once_with_timeout(
                |_| {
                    notified = true;
                    CallbackProgression::Continue
                },
                Duration::from_secs(120),
            )
            .map_err(|e| anyhow::anyhow!("WaitSet: {e:?}"))?;
        if matches!(result, WaitSetRunResult::TerminationRequest) {
            return Ok(());
        }
        if !notified {
            // Nothing for 120 s (or a signal): the benchmark is over.
            return Ok(());
        }
        // A notification with no sample is one whose sample an earlier look took already (it
        // came between that look's wake-up and its samples): the relay goes on. It ended here
        // before, and the benchmark then said "the relays did not come up" (once in 7 runs).
        let mut got = Vec::new();
        from.drain(|v| got.push(*v))?;
        for v in got {
            to.send(v)?;
        }
    }
}

struct Relays(Vec<Child>);

impl Drop for Relays {
    /// Asks each relay to stop (SIGTERM: its WaitSet returns and its node removes what it made
    /// in shared memory); one that has not stopped within 2 s is killed.
    fn drop(&mut self) {
        use nix::sys::signal::{Signal, kill};
        use nix::unistd::Pid;
        let children = std::mem::take(&mut self.0);
        let pids: Vec<Pid> = children
            .iter()
            .filter_map(|c| i32::try_from(c.id()).ok().map(Pid::from_raw))
            .collect();
        for pid in &pids {
            let _ = kill(*pid, Signal::SIGTERM);
        }
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for mut c in children {
                let _ = c.wait();
            }
            let _ = tx.send(());
        });
        if rx.recv_timeout(Duration::from_secs(2)).is_err() {
            for pid in &pids {
                let _ = kill(*pid, Signal::SIGKILL);
            }
            let _ = rx.recv_timeout(Duration::from_secs(2));
        }
    }
}

/// A chain of relay processes, kept up so it can be sampled now and then: the reaction benchmark
/// relays a few messages after each of its chains, so the floor is measured in the same minutes as
/// the chains it is compared with (a minute of this machine can be twice as slow as the next).
pub struct RelayChain {
    // Dropped first: the relays stop before what they use is removed.
    _relays: Relays,
    first: Sender<u64>,
    last: Receiver<u64>,
    seq: u64,
    _keep: Created,
    _node: Node<Ipc>,
    // Dropped after every node of this chain: the domain's own management segment in /dev/shm
    // goes with it (what a killed relay left too).
    _owned: runtime::domain::OwnedDomain,
    _dir: tempfile::TempDir,
}

impl RelayChain {
    /// Starts `hops - 1` relay processes on `cpus` (any CPU if empty) and waits until a message
    /// comes round.
    pub fn start(hops: usize, cpus: &[usize]) -> anyhow::Result<Self> {
        if hops < 2 {
            bail!("a relay chain needs at least two hops");
        }
        let dir = tempfile::tempdir()?;
        let domain = format!("aprelay{}h{hops}", std::process::id());
        let run = "bench";
        let owned = runtime::domain::OwnedDomain::new(&domain, dir.path())?;
        let node = NodeBuilder::new().config(&owned.config).create::<Ipc>()?;
        let mut keep = Created::default();
        for i in 0..hops {
            create::<u64>(&node, &name(run, i), ChannelOptions::COMMANDS, &mut keep)?;
        }
        let first: Sender<u64> = Sender::open(&node, &name(run, 0))?;
        let last: Receiver<u64> = Receiver::open(&node, &name(run, hops - 1))?;
        let exe = std::env::current_exe()?;
        let mut relays = Relays(Vec::new());
        for i in 1..hops {
            relays.0.push(
                Command::new(&exe)
                    .args(["relay", "--domain", &domain, "--run", run])
                    .arg("--root")
                    .arg(dir.path())
                    .args(["--index", &i.to_string()])
                    .args(
                        cpus.iter()
                            .flat_map(|c| ["--cpus".to_string(), c.to_string()]),
                    )
                    .stdin(Stdio::null())
                    .stdout(Stdio::null())
                    .spawn()
                    .context("starting a relay process")?,
            );
        }
        let waitset = WaitSetBuilder::new().create::<Ipc>()?;
        let _g = waitset.attach_notification(last.listener())?;
        // Until one comes round every relay is up and connected: a message sent before the next
        // relay subscribed is lost, so the first is sent again until it arrives (not timed).
        let deadline = Instant::now() + Duration::from_secs(20);
        let mut round = false;
        while !round {
            if Instant::now() > deadline {
                bail!("the relays did not come up");
            }
            first.send(0)?;
            wait_once(&waitset, Duration::from_millis(50))?;
            last.drain(|_| round = true)?;
        }
        drop(_g);
        Ok(Self {
            _relays: relays,
            first,
            last,
            seq: 0,
            _keep: keep,
            _node: node,
            _owned: owned,
            _dir: dir,
        })
    }

    /// Relays `samples` messages, one at a time, every `gap`; the one-way time of each [ns].
    pub fn sample(&mut self, samples: usize, gap: Duration) -> anyhow::Result<Vec<f64>> {
        let waitset = WaitSetBuilder::new().create::<Ipc>()?;
        let _g = waitset.attach_notification(self.last.listener())?;
        let mut times = Vec::with_capacity(samples);
        for _ in 0..samples {
            // Apart, like the reaction chain's messages: each relay is asleep when its turn comes.
            // (Nothing is in flight: the WaitSet only times out, or a signal ends the run.)
            let until = Instant::now() + gap;
            while let Some(left) = until.checked_duration_since(Instant::now()) {
                wait_once(&waitset, left)?;
            }
            self.last.drain(|_| {})?;
            self.seq += 1;
            let seq = self.seq;
            let start = Instant::now();
            self.first.send(seq)?;
            let mut arrived = false;
            while !arrived {
                wait_once(&waitset, Duration::from_secs(2))?;
                self.last.drain(|v| arrived |= *v == seq)?;
                if !arrived && start.elapsed() > Duration::from_secs(2) {
                    bail!("message {seq} did not come round");
                }
            }
            times.push(start.elapsed().as_nanos() as f64);
        }
        Ok(times)
    }
}
