//! What a chain of event hops costs on this machine while a robot runs: a message relayed
//! through processes that sleep in a WaitSet and do nothing but forward it — the reaction
//! chain's transport and wake-ups without any service's work. The reaction benchmark runs it
//! after its chains, with the robot's graph still running beside it (its simulator, the person
//! walking), so the relays wait for a core as the services do; pinned and alone, one hop is the
//! raw event hop of the transport table.
//!
//! `hops` messages: this process sends on `relay/0`, relay process `i` (1 ≤ i < hops) forwards
//! from `relay/i-1` to `relay/i`, and this process receives on `relay/hops-1`.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use iceoryx2::prelude::*;
use ipc_types::channel::{ChannelOptions, Created, Ipc, Receiver, Sender, create};

fn name(run: &str, i: usize) -> String {
    format!("{run}/relay/{i}")
}

/// One relay process: forwards what comes on `relay/index-1` to `relay/index` until nothing has
/// come for 30 s (the benchmark kills it when it is done).
pub fn relay(domain: &str, root: &Path, run: &str, index: usize) -> anyhow::Result<()> {
    let config = ipc_types::domain::config(domain, root)?;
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
                Duration::from_secs(30),
            )
            .map_err(|e| anyhow::anyhow!("WaitSet: {e:?}"))?;
        if matches!(
            result,
            iceoryx2::waitset::WaitSetRunResult::TerminationRequest
        ) {
            return Ok(());
        }
        if !notified {
            // Nothing for 30 s (or a signal): the benchmark is over.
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

/// Relays `samples` messages through `hops` hops, one at a time, every `gap`; the one-way time
/// of each [ns].
pub fn measure(hops: usize, samples: usize, gap: Duration) -> anyhow::Result<Vec<f64>> {
    if hops < 2 {
        bail!("a relay chain needs at least two hops");
    }
    let dir = tempfile::tempdir()?;
    let domain = format!("aprelay{}", std::process::id());
    let run = "bench";
    // Dropped after every node of this function: the domain's own management segment in
    // /dev/shm goes with it (what a killed relay left too).
    let owned = ipc_types::domain::OwnedDomain::new(&domain, dir.path())?;
    let config = &owned.config;
    let node = NodeBuilder::new().config(config).create::<Ipc>()?;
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
        waitset
            .wait_and_process_once_with_timeout(
                |_| CallbackProgression::Continue,
                Duration::from_millis(50),
            )
            .map_err(|e| anyhow::anyhow!("WaitSet: {e:?}"))?;
        last.drain(|_| round = true)?;
    }
    let mut times = Vec::with_capacity(samples);
    for seq in 1..=samples as u64 {
        // Apart, like the reaction chain's messages: each relay is asleep when its turn comes.
        std::thread::sleep(gap);
        last.drain(|_| {})?;
        let start = Instant::now();
        first.send(seq)?;
        let mut arrived = false;
        while !arrived {
            waitset
                .wait_and_process_once_with_timeout(
                    |_| CallbackProgression::Continue,
                    Duration::from_secs(2),
                )
                .map_err(|e| anyhow::anyhow!("WaitSet: {e:?}"))?;
            last.drain(|v| arrived |= *v == seq)?;
            if !arrived && start.elapsed() > Duration::from_secs(2) {
                bail!("message {seq} did not come round");
            }
        }
        times.push(start.elapsed().as_nanos() as f64);
    }
    drop(relays);
    Ok(times)
}
