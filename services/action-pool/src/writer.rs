//! The pool's state written on a thread of its own (docs/rules.md, "Reliability": durability, as a
//! group commit).
//!
//! The main thread turns the state into text and hands it over with a generation number; the
//! thread writes it durably ([`Store::write`]: temporary file, fsync, rename, fsync of the
//! directory) and wakes the main thread through an iceoryx2 event, which its WaitSet waits on.
//! While one write is under way, newer states queue; the thread writes only the newest, since it
//! contains every older one. Replies wait for the generation they acknowledge; everything else
//! the pool does — deciding, pre-empting, reserving — goes on while the disk works.

use std::sync::mpsc;
use std::thread::JoinHandle;

use anyhow::{Context, anyhow};
use iceoryx2::config::Config;
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use ipc_types::channel::Ipc;
use nix::sys::signal::{SigSet, SigmaskHow, Signal, pthread_sigmask};

use action_pool::persist::Store;

/// The main thread's end of the writer.
pub struct StateWriter {
    jobs: Option<mpsc::Sender<(u64, String)>>,
    done: mpsc::Receiver<Result<u64, String>>,
    thread: Option<JoinHandle<()>>,
    submitted: u64,
    durable: u64,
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
    /// Starts the thread; it opens `service` (made by [`listener`] first) in the domain `config`.
    pub fn start(store: Store, config: Config, service: String) -> anyhow::Result<Self> {
        let (jobs, inbox) = mpsc::channel::<(u64, String)>();
        let (report, done) = mpsc::channel::<Result<u64, String>>();
        // Started with the stop signals blocked (a thread inherits its creator's mask), so a
        // SIGTERM always reaches the main thread, whose WaitSet it ends; never this one.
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
            .spawn(move || write_loop(&store, &config, &service, &inbox, &report));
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
            submitted: 0,
            durable: 0,
        })
    }

    /// Hands over a state; returns its generation.
    pub fn submit(&mut self, text: String) -> anyhow::Result<u64> {
        self.submitted += 1;
        self.jobs
            .as_ref()
            .context("state writer stopped")?
            .send((self.submitted, text))
            .map_err(|_| anyhow!("state writer thread ended"))?;
        Ok(self.submitted)
    }

    /// The newest generation handed over.
    pub fn submitted(&self) -> u64 {
        self.submitted
    }

    /// The newest generation on disk, after taking in what the thread reported. A failed write
    /// is an error: the caller ends the process, so it restarts from what is on disk.
    pub fn durable(&mut self) -> anyhow::Result<u64> {
        while let Ok(r) = self.done.try_recv() {
            let generation = r.map_err(|e| anyhow!("saving the pool state: {e}"))?;
            self.durable = self.durable.max(generation);
        }
        Ok(self.durable)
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
    store: &Store,
    config: &Config,
    service: &str,
    inbox: &mpsc::Receiver<(u64, String)>,
    report: &mpsc::Sender<Result<u64, String>>,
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
    let _ = report.send(Ok(0));
    // Blocks until a state comes; ends when the main thread drops its sender.
    while let Ok((mut generation, mut text)) = inbox.recv() {
        while let Ok((g, t)) = inbox.try_recv() {
            (generation, text) = (g, t);
        }
        let result = store
            .write(&text)
            .map(|()| generation)
            .map_err(|e| e.to_string());
        let failed = result.is_err();
        let _ = report.send(result);
        let _ = notifier.notify();
        if failed {
            return;
        }
    }
}
