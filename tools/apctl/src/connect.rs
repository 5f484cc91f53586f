//! Reaching a running robot: its iceoryx2 domain and service names.

use std::path::PathBuf;

use anyhow::Context;
use iceoryx2::prelude::*;
use ipc_types::Resource;
use ipc_types::services::ServiceNames;
use runtime::channel::Ipc;

/// The robot configuration a bare `apctl` talks to: the shipped robot, as the README starts it.
pub const SHIPPED_CONFIG: &str = "launch/robots/rolloottori.toml";
/// The environment variable that names a robot configuration, as `--config` does.
pub const CONFIG_ENV: &str = "APCTL_CONFIG";

/// Which robot to talk to: its configuration (`--config`, or `$APCTL_CONFIG`) gives its name,
/// domain and root; the three flags override it; with neither, the shipped robot's values.
#[derive(Debug, Clone, clap::Args)]
pub struct RobotArgs {
    /// The robot configuration the robot was launched from (`ap-launch <config>`): its name,
    /// iceoryx2 domain and root are taken from it. Default: `$APCTL_CONFIG`, else the shipped
    /// robot's values (launch/robots/rolloottori.toml).
    #[arg(long, global = true)]
    pub config: Option<PathBuf>,
    /// The robot's name (service names start with `ap/<robot>/`).
    #[arg(long, global = true)]
    pub robot: Option<String>,
    /// The robot's iceoryx2 domain prefix.
    #[arg(long, global = true)]
    pub domain: Option<String>,
    /// The robot's iceoryx2 domain root directory.
    #[arg(long, global = true)]
    pub domain_root: Option<PathBuf>,
}

/// A robot's name, domain and root, and how it is started.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Target {
    pub robot: String,
    pub domain: String,
    pub domain_root: PathBuf,
    /// The configuration it is launched from, for the hint when it is not running.
    pub config: PathBuf,
}

impl RobotArgs {
    /// The robot these arguments name. A configuration that cannot be read is an error that
    /// names the file (and its line and column).
    pub fn target(&self) -> anyhow::Result<Target> {
        let given = self
            .config
            .clone()
            .or_else(|| std::env::var_os(CONFIG_ENV).map(PathBuf::from));
        let (robot, domain, domain_root, config) = match &given {
            Some(path) => {
                let c = launch::config::Robot::load_with(path, &[])
                    .map_err(|e| anyhow::anyhow!("{e}"))?;
                (c.robot, c.domain.prefix, c.domain.root, path.clone())
            }
            // The shipped robot's values, so that `apctl` finds what the README launches.
            None => (
                "rolloottori".to_string(),
                "ap_rolloottori".to_string(),
                PathBuf::from("/tmp/actionpool/rolloottori"),
                PathBuf::from(SHIPPED_CONFIG),
            ),
        };
        Ok(Target {
            robot: self.robot.clone().unwrap_or(robot),
            domain: self.domain.clone().unwrap_or(domain),
            domain_root: self.domain_root.clone().unwrap_or(domain_root),
            config,
        })
    }
}

/// A connection to one robot.
#[derive(Debug)]
pub struct Robot {
    pub node: Node<Ipc>,
    pub names: ServiceNames,
    pub target: Target,
    /// This process's life (every message it sends carries it) and its request ids, unique
    /// across lives (ARCHITECTURE.md, "Conversations").
    pub life: u64,
    ids: std::cell::RefCell<peer_protocol::RequestIds>,
}

impl Robot {
    pub fn connect(args: &RobotArgs) -> anyhow::Result<Self> {
        let target = args.target()?;
        let config = runtime::domain::config(&target.domain, &target.domain_root)?;
        let node = NodeBuilder::new()
            .config(&config)
            .create::<Ipc>()
            .context("creating an iceoryx2 node")?;
        let life = peer_protocol::Life::random();
        Ok(Self {
            node,
            names: ServiceNames::new(&target.robot)?,
            target,
            life: life.get(),
            ids: std::cell::RefCell::new(peer_protocol::RequestIds::new(life)),
        })
    }

    /// A request id no other request of any life has.
    pub fn next_id(&self) -> u64 {
        self.ids.borrow_mut().next_id()
    }

    /// Explains a failure to open a service, in one line: usually the robot is not running in
    /// that domain, and this says how to start it.
    pub fn not_running(&self, what: &str) -> String {
        let t = &self.target;
        format!(
            "cannot reach {what} of robot `{}` (domain `{}` at {}): is it running? Start it with `ap-launch {}`, or name its configuration with --config",
            t.robot,
            t.domain,
            t.domain_root.display(),
            t.config.display()
        )
    }
}

pub fn parse_resource(s: &str) -> Result<Resource, String> {
    Resource::parse(s).ok_or_else(|| format!("`{s}` is no pool (base, ptu)"))
}
