//! Reaching a running robot: its iceoryx2 domain and service names.

use std::path::PathBuf;

use anyhow::Context;
use iceoryx2::prelude::*;
use ipc_types::Resource;
use ipc_types::channel::Ipc;
use ipc_types::services::ServiceNames;

/// Which robot to talk to (the same defaults as the services').
#[derive(Debug, Clone, clap::Args)]
pub struct RobotArgs {
    /// The robot's name (service names start with `ap/<robot>/`).
    #[arg(long, global = true, default_value = "rolloottori")]
    pub robot: String,
    /// The robot's iceoryx2 domain prefix.
    #[arg(long, global = true, default_value = "actionpool")]
    pub domain: String,
    /// The robot's iceoryx2 domain root directory.
    #[arg(long, global = true, default_value = "/tmp/actionpool")]
    pub domain_root: PathBuf,
}

/// A connection to one robot.
#[derive(Debug)]
pub struct Robot {
    pub node: Node<Ipc>,
    pub names: ServiceNames,
    pub args: RobotArgs,
    /// This process's life (every message it sends carries it) and its request ids, unique
    /// across lives (ARCHITECTURE.md, "Conversations").
    pub life: u64,
    ids: std::cell::RefCell<conversation::RequestIds>,
}

impl Robot {
    pub fn connect(args: &RobotArgs) -> anyhow::Result<Self> {
        let config = ipc_types::domain::config(&args.domain, &args.domain_root)?;
        let node = NodeBuilder::new()
            .config(&config)
            .create::<Ipc>()
            .context("creating an iceoryx2 node")?;
        let life = conversation::Life::random();
        Ok(Self {
            node,
            names: ServiceNames::new(&args.robot)?,
            args: args.clone(),
            life: life.get(),
            ids: std::cell::RefCell::new(conversation::RequestIds::new(life)),
        })
    }

    /// A request id no other request of any life has.
    pub fn next_id(&self) -> u64 {
        self.ids.borrow_mut().next_id()
    }

    /// Explains a failure to open a service: usually the robot is not running in that domain.
    pub fn not_running(&self, what: &str) -> String {
        format!(
            "cannot reach {what} of robot `{}` (domain `{}` at {}): is it running?",
            self.args.robot,
            self.args.domain,
            self.args.domain_root.display()
        )
    }
}

pub fn parse_resource(s: &str) -> Result<Resource, String> {
    Resource::parse(s).ok_or_else(|| format!("`{s}` is no pool (base, ptu)"))
}
