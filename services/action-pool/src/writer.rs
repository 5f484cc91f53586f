//! The pool's state written on a thread of its own (docs/rules.md, "Reliability": durability, as a
//! group commit).
//!
//! The main thread hands over what changed in each wake-up ([`Changes`]), numbered; the thread
//! appends it to the journal and syncs it ([`Journal::append`]), then wakes the main thread
//! through an iceoryx2 event, which its WaitSet waits on. While one write is under way, newer
//! records queue; the next write takes them all at once (one write, one sync). Snapshots are
//! written by the journal on a thread of its own. Replies wait for the record they acknowledge;
//! everything else the pool does — deciding, pre-empting, reserving — goes on while the disk
//! works.

use std::sync::mpsc;
use std::thread::JoinHandle;

use anyhow::{Context, anyhow};
use iceoryx2::config::Config;
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use nix::sys::signal::{SigSet, SigmaskHow, Signal, pthread_sigmask};
use runtime::channel::Ipc;

use action_pool::journal::Journal;
use action_pool::persist::Changes;

/// What the main thread hands over.
enum Job {
    /// A record: what changed.
    Record(Changes),
    /// Write a snapshot now (`apctl pool snapshot`).
    Snapshot,
}

/// What the writer thread reports.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Report {
    /// Records up to this number are on disk.
    Durable(u64),
    /// A snapshot holding the records up to this number is on disk.
    Snapshot(u64),
}

/// The main thread's end of the writer.
pub struct StateWriter {
    jobs: Option<mpsc::Sender<Job>>,
    done: mpsc::Receiver<Result<Report, String>>,
    thread: Option<JoinHandle<()>>,
    submitted: u64,
    durable: u64,
    /// Snapshots on disk since last asked.
    snapshots: Vec<u64>,
}

/// Creates the event service the writer thread notifies on, and the main thread's listener.
pub fn listener(node: &Node<Ipc>, service: &str) -> anyhow::Result<Listener<Ipc>> {
    let name = ServiceName::new(service).map_err(|e| anyhow!("{service}: {e:?}"))?;
    node.service_builder(&name)
        .event()
        .open_or_create()
        .map_err(|e| anyhow!("{service}: {e:?}"))?
        .listener_builder()
        .create()
        .map_err(|e| anyhow!("{service}: {e:?}"))
}

impl StateWriter {
    /// Starts the thread with the journal opened on the recovered state; it opens `service`
    /// (made by [`listener`] first) in the domain `config`.
    pub fn start(journal: Journal, config: Config, service: String) -> anyhow::Result<Self> {
        let (jobs, inbox) = mpsc::channel::<Job>();
        let (report, done) = mpsc::channel::<Result<Report, String>>();
        let submitted = journal.seq();
        // Started with the stop signals blocked (a thread inherits its creator's mask), so a
        // SIGTERM always reaches the main thread, whose WaitSet it ends; never this one (nor the
        // snapshot threads it starts).
        let stop_signals: SigSet = [
            Signal::SIGTERM,
            Signal::SIGINT,
            Signal::SIGHUP,
            Signal::SIGQUIT,
        ]
        .into_iter()
        .collect();
        let mut before = SigSet::empty();
        pthread_sigmask(
            SigmaskHow::SIG_BLOCK,
            Some(&stop_signals),
            Some(&mut before),
        )
        .context("blocking signals for the state writer")?;
        let thread = std::thread::Builder::new()
            .name("state-writer".into())
            .spawn(move || write_loop(journal, &config, &service, &inbox, &report));
        pthread_sigmask(SigmaskHow::SIG_SETMASK, Some(&before), None)
            .context("restoring the signal mask")?;
        let thread = thread.context("starting the state writer thread")?;
        // The thread says it is ready (or why not) before anything is handed to it.
        match done.recv() {
            Ok(Ok(_)) => {}
            Ok(Err(e)) => return Err(anyhow!("state writer: {e}")),
            Err(_) => return Err(anyhow!("state writer: ended before it was ready")),
        }
        Ok(Self {
            jobs: Some(jobs),
            done,
            thread: Some(thread),
            submitted,
            durable: submitted,
            snapshots: Vec::new(),
        })
    }

    fn send(&self, job: Job) -> anyhow::Result<()> {
        self.jobs
            .as_ref()
            .context("state writer stopped")?
            .send(job)
            .map_err(|_| anyhow!("state writer thread ended"))
    }

    /// Hands over a record; returns its number (the generation replies wait for).
    pub fn submit(&mut self, changes: Changes) -> anyhow::Result<u64> {
        self.send(Job::Record(changes))?;
        self.submitted += 1;
        Ok(self.submitted)
    }

    /// Asks for a snapshot of everything handed over so far; [`Self::snapshots`] tells when.
    pub fn snapshot(&mut self) -> anyhow::Result<u64> {
        self.send(Job::Snapshot)?;
        Ok(self.submitted)
    }

    /// The newest record handed over.
    pub fn submitted(&self) -> u64 {
        self.submitted
    }

    /// The newest record on disk, after taking in what the thread reported. A failed write
    /// is an error: the caller ends the process, so it restarts from what is on disk.
    pub fn durable(&mut self) -> anyhow::Result<u64> {
        while let Ok(r) = self.done.try_recv() {
            match r.map_err(|e| anyhow!("saving the pool state: {e}"))? {
                Report::Durable(seq) => self.durable = self.durable.max(seq),
                Report::Snapshot(seq) => self.snapshots.push(seq),
            }
        }
        Ok(self.durable)
    }

    /// The snapshots that reached the disk since last asked (call [`Self::durable`] first).
    pub fn take_snapshots(&mut self) -> Vec<u64> {
        std::mem::take(&mut self.snapshots)
    }

    /// Waits until everything handed over is on disk, and stops the thread.
    pub fn finish(&mut self) -> anyhow::Result<u64> {
        self.jobs = None;
        if let Some(t) = self.thread.take() {
            t.join()
                .map_err(|_| anyhow!("state writer thread panicked"))?;
        }
        self.durable()
    }
}

fn write_loop(
    mut journal: Journal,
    config: &Config,
    service: &str,
    inbox: &mpsc::Receiver<Job>,
    report: &mpsc::Sender<Result<Report, String>>,
) {
    let notifier = (|| -> Result<_, String> {
        let node = NodeBuilder::new()
            .config(config)
            .create::<Ipc>()
            .map_err(|e| format!("creating its iceoryx2 node: {e:?}"))?;
        let name = ServiceName::new(service).map_err(|e| format!("{service}: {e:?}"))?;
        let notifier = node
            .service_builder(&name)
            .event()
            .open()
            .map_err(|e| format!("{service}: {e:?}"))?
            .notifier_builder()
            .create()
            .map_err(|e| format!("{service}: {e:?}"))?;
        Ok((node, notifier))
    })();
    let (_node, notifier) = match notifier {
        Ok(n) => n,
        Err(e) => {
            let _ = report.send(Err(e));
            return;
        }
    };
    let _ = report.send(Ok(Report::Durable(journal.seq())));
    // Blocks until a job comes; ends when the main thread drops its sender. Everything queued
    // meanwhile is one group commit: one write, one sync.
    let mut stopping = false;
    while !stopping {
        let Ok(first) = inbox.recv() else { break };
        let mut batch = Vec::new();
        let mut snapshot = false;
        let mut take = |job: Job| match job {
            Job::Record(c) => batch.push(c),
            Job::Snapshot => snapshot = true,
        };
        take(first);
        loop {
            match inbox.try_recv() {
                Ok(job) => take(job),
                Err(mpsc::TryRecvError::Empty) => break,
                Err(mpsc::TryRecvError::Disconnected) => {
                    stopping = true;
                    break;
                }
            }
        }
        let mut result = journal.append(batch).map(Report::Durable);
        let mut snapshot_done = None;
        if result.is_ok() && snapshot {
            snapshot_done = match journal
                .maybe_snapshot(true)
                .and_then(|_| journal.finish_snapshot())
            {
                Ok(done) => done,
                Err(e) => {
                    result = Err(e);
                    None
                }
            };
        }
        let failed = result.is_err();
        let _ = report.send(result.map_err(|e| e.to_string()));
        if let Some(seq) = snapshot_done {
            let _ = report.send(Ok(Report::Snapshot(seq)));
        }
        let _ = notifier.notify();
        if failed {
            return;
        }
    }
    // A snapshot under way is finished before the process ends.
    if let Err(e) = journal.finish_snapshot() {
        let _ = report.send(Err(e.to_string()));
    }
}
