//! A person's commands to the launcher (`apctl service list | restart | stop | start`): taken on
//! a thread of their own, which wakes the main loop the way a child's exit does, and answered,
//! with the services' listing, from the main loop.

use std::sync::mpsc;

use iceoryx2::prelude::*;
use ipc_types::launch::{LaunchCommand, LaunchCommandKind, LaunchReply, ServiceListing};
use ipc_types::pool::PoolListingHeader;
use ipc_types::services::ServiceNames;
use runtime::channel::{Receiver, Sender, SliceSender};

use crate::supervisor::{ExitEvents, Launcher};

/// Starts the thread that takes commands; they come out of the returned receiver, each followed
/// by a notification through `events`.
pub fn listen(
    config: iceoryx2::config::Config,
    names: &ServiceNames,
    events: &ExitEvents,
) -> anyhow::Result<mpsc::Receiver<LaunchCommand>> {
    let (tx, rx) = mpsc::channel::<LaunchCommand>();
    let name = names.launch_command();
    let notifier = events
        .notifier_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("command notifier: {e:?}"))?;
    std::thread::spawn(move || {
        let take = || -> anyhow::Result<()> {
            let node = NodeBuilder::new()
                .config(&config)
                .create::<ipc::Service>()?;
            let commands: Receiver<LaunchCommand> = Receiver::open(&node, &name)?;
            // Leaves SIGINT and SIGTERM to the main loop: a stop signal is taken by the first
            // wait that looks, and this thread lives as long as the launcher anyway.
            let waitset = WaitSetBuilder::new()
                .signal_handling_mode(SignalHandlingMode::Disabled)
                .create::<ipc::Service>()?;
            let guard = waitset.attach_notification(commands.listener())?;
            // The first call, before any wait, takes a command that came before the WaitSet was
            // attached (apctl sends a launcher command once).
            runtime::serve_until(&waitset, |woke| {
                let _ = woke.by(&guard);
                commands.drain(|c| {
                    let _ = tx.send(*c);
                })?;
                let _ = notifier.notify();
                Ok(std::ops::ControlFlow::Continue(std::time::Duration::MAX))
            })
        };
        if let Err(e) = take() {
            tracing::error!("commands: {e:#}");
        }
    });
    Ok(rx)
}

/// The launcher's answers: a reply to each command and the services' listing, published when it
/// changes or was asked for.
pub struct Answers {
    life: u64,
    replies: Sender<LaunchReply>,
    status: SliceSender<PoolListingHeader>,
    published: Option<ServiceListing>,
    seq: u64,
}

impl Answers {
    pub fn open(
        node: &Node<ipc::Service>,
        names: &ServiceNames,
        life: u64,
    ) -> anyhow::Result<Self> {
        Ok(Self {
            life,
            replies: Sender::open(node, &names.launch_reply())?,
            status: SliceSender::open(node, &names.launch_status(), 4096)?,
            published: None,
            seq: 0,
        })
    }

    /// Carries out the commands that came and answers each, then publishes the listing.
    pub fn answer(
        &mut self,
        launcher: &mut Launcher,
        commands: &mpsc::Receiver<LaunchCommand>,
    ) -> anyhow::Result<()> {
        let mut listed = false;
        while let Ok(c) = commands.try_recv() {
            let (status, message) = match launcher.command(&c) {
                Ok(m) => (ipc_types::ReplyStatus::Ok, m),
                Err(m) => (ipc_types::ReplyStatus::Rejected, m),
            };
            listed |= c.kind == LaunchCommandKind::List;
            self.replies.send(LaunchReply {
                life: self.life,
                id: c.id,
                status: status.into(),
                message: ipc_types::Message::new(&message),
            })?;
        }
        let now = launcher.listing();
        if listed || self.published.as_ref() != Some(&now) {
            self.seq += 1;
            let bytes = ipc_types::codec::encode(&now);
            let header = PoolListingHeader {
                seq: self.seq,
                len: bytes.len() as u64,
                ..Default::default()
            };
            self.status.send(header, &bytes)?;
            self.published = Some(now);
        }
        Ok(())
    }
}
