//! What every service process's shell does the same way: take the robot and its iceoryx2 domain
//! from the command line, open its node, wait in one WaitSet until asked to stop, and turn an
//! error into a message and a failing exit code.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use iceoryx2::node::{Node, NodeBuilder};
use iceoryx2::prelude::CallbackProgression;
use iceoryx2::prelude::NodeName;
use iceoryx2::waitset::{WaitSet, WaitSetAttachmentId, WaitSetRunResult};

use crate::channel::Ipc;
use crate::services::ServiceNames;

/// The robot a service serves and the domain its services live in (`--robot`, `--domain`,
/// `--domain-root`, as the launcher passes them).
#[derive(Debug, Clone, clap::Args)]
pub struct Endpoint {
    #[arg(long, default_value = "rolloottori")]
    pub robot: String,
    #[arg(long, default_value = "actionpool")]
    pub domain: String,
    #[arg(long, default_value = "/tmp/actionpool")]
    pub domain_root: PathBuf,
}

impl Endpoint {
    /// Opens this process's node, named `node`, and the robot's service names.
    pub fn open(&self, node: &str) -> anyhow::Result<(Node<Ipc>, ServiceNames)> {
        let config = crate::domain::config(&self.domain, &self.domain_root)?;
        let names = ServiceNames::new(&self.robot)?;
        let node = NodeBuilder::new()
            .name(&NodeName::new(node).context("node name")?)
            .config(&config)
            .create::<Ipc>()
            .context("creating the iceoryx2 node")?;
        Ok((node, names))
    }
}

/// The process's exit: success, or the error with its causes on stderr, prefixed by `program`.
pub fn exit(program: &str, result: anyhow::Result<()>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{program}: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Waits in `waitset` and hands each wake-up's attachment to `on` until a termination request
/// (SIGTERM, SIGINT) or the first error.
pub fn serve(
    waitset: &WaitSet<Ipc>,
    mut on: impl FnMut(WaitSetAttachmentId<Ipc>) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    loop {
        let mut failure = None;
        let result = waitset.wait_and_process_once(|id| match on(id) {
            Ok(()) => CallbackProgression::Continue,
            Err(e) => {
                failure = Some(e);
                CallbackProgression::Stop
            }
        });
        if let Some(e) = failure {
            return Err(e);
        }
        match result {
            Ok(WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) => return Ok(()),
            Ok(_) => {}
            Err(e) => anyhow::bail!("WaitSet: {e:?}"),
        }
    }
}
