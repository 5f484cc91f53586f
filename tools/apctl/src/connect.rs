//! Reaching a running robot: its iceoryx2 domain and service names.

use std::path::PathBuf;

use anyhow::Context;
use iceoryx2::prelude::*;
use ipc_types::Resource;
use ipc_types::resources::Resources;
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
    /// Reach the robot from another machine, through its bridge at this Zenoh endpoint
    /// (`tcp/HOST:7447`; docs/bridge.md): apctl starts `ap-bridge --operator` in a domain of its
    /// own, which mirrors the robot's services, and talks to those.
    #[arg(long, global = true, value_name = "ENDPOINT")]
    pub zenoh: Option<String>,
    /// With --zenoh: a Zenoh configuration file (JSON5) with this machine's TLS certificate or
    /// user and password.
    #[arg(long, global = true, requires = "zenoh")]
    pub zenoh_config: Option<PathBuf>,
}

/// A robot's name, domain and root, and how it is started.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Target {
    pub robot: String,
    pub domain: String,
    pub domain_root: PathBuf,
    /// The configuration it is launched from, for the hint when it is not running.
    pub config: PathBuf,
    /// Its Resources, as its configuration declares them; `None` when no configuration does
    /// (then every pool name is tried, and the shipped robots' two are looked for).
    pub resources: Option<Resources>,
}

impl RobotArgs {
    /// The robot these arguments name. A configuration that cannot be read is an error that
    /// names the file (and its line and column).
    pub fn target(&self) -> anyhow::Result<Target> {
        let given = self
            .config
            .clone()
            .or_else(|| std::env::var_os(CONFIG_ENV).map(PathBuf::from));
        let (robot, domain, domain_root, config, resources) = match &given {
            Some(path) => {
                let c = launch::config::Robot::load_with(path, &[])
                    .map_err(|e| anyhow::anyhow!("{e}"))?;
                let declared = (!c.resources.is_empty()).then_some(c.table);
                (
                    c.robot,
                    c.domain.prefix,
                    c.domain.root,
                    path.clone(),
                    declared,
                )
            }
            // The shipped robot's values, so that `apctl` finds what the README launches.
            None => (
                "rolloottori".to_string(),
                "ap_rolloottori".to_string(),
                PathBuf::from("/tmp/actionpool/rolloottori"),
                PathBuf::from(SHIPPED_CONFIG),
                None,
            ),
        };
        Ok(Target {
            robot: self.robot.clone().unwrap_or(robot),
            domain: self.domain.clone().unwrap_or(domain),
            domain_root: self.domain_root.clone().unwrap_or(domain_root),
            config,
            resources,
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
    /// The bridge to a robot on another machine (`--zenoh`), dropped after the node.
    _operator: Option<Operator>,
}

/// An operator's bridge: `ap-bridge --operator` mirroring one robot into a domain of apctl's own.
#[derive(Debug)]
pub struct Operator {
    child: std::process::Child,
    domain: String,
    root: PathBuf,
}

/// How long apctl waits for the robot's services to arrive over the network.
const OPERATOR_READY: std::time::Duration = std::time::Duration::from_secs(15);

impl Operator {
    /// Starts the bridge to `endpoint` for `robot` and waits until it has mirrored the robot's
    /// services (its `ready` line), or says why not.
    pub fn start(
        robot: &str,
        endpoint: &str,
        zenoh_config: Option<&PathBuf>,
    ) -> anyhow::Result<Self> {
        use std::io::BufRead;
        use std::os::unix::process::CommandExt;
        let exe = std::env::current_exe()
            .context("finding apctl's own binary")?
            .with_file_name("ap-bridge");
        let domain = format!("ap_op_{}", std::process::id());
        let root = std::env::temp_dir().join(format!("actionpool-operator-{}", std::process::id()));
        std::fs::create_dir_all(&root)
            .with_context(|| format!("making the operator's domain root {}", root.display()))?;
        let mut cmd = std::process::Command::new(&exe);
        cmd.args([
            "--operator",
            "--robot",
            robot,
            "--domain",
            &domain,
            "--connect",
            endpoint,
        ])
        .arg("--domain-root")
        .arg(&root)
        .stdout(std::process::Stdio::piped());
        if let Some(z) = zenoh_config {
            cmd.arg("--zenoh-config").arg(z);
        }
        // The bridge ends with apctl, however apctl ends (it asks for SIGTERM at its parent's
        // death, and checks that its parent is still this process).
        cmd.arg("--parent").arg(std::process::id().to_string());
        let _ = cmd.process_group(0);
        let mut child = cmd
            .spawn()
            .with_context(|| format!("starting {} (build the workspace)", exe.display()))?;
        let stdout = child.stdout.take().context("the bridge's output")?;
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut lines = std::io::BufReader::new(stdout).lines();
            let ready = lines
                .next()
                .and_then(|l| l.ok())
                .filter(|l| l.starts_with("ready"));
            let _ = tx.send(ready.is_some());
            // Keep reading so the bridge never blocks on a full pipe.
            for _ in lines {}
        });
        let op = Self {
            child,
            domain,
            root,
        };
        match rx.recv_timeout(OPERATOR_READY) {
            Ok(true) => Ok(op),
            Ok(false) => anyhow::bail!(
                "the bridge to {endpoint} stopped before robot `{robot}` was reached (its log is above)"
            ),
            Err(_) => anyhow::bail!(
                "no services of robot `{robot}` came from {endpoint} within {} s: is its bridge listening there (`[bridge]` in its configuration), and is the robot's name right?",
                OPERATOR_READY.as_secs()
            ),
        }
    }
}

impl Drop for Operator {
    fn drop(&mut self) {
        let pid = nix::unistd::Pid::from_raw(self.child.id() as i32);
        let _ = nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGTERM);
        let _ = self.child.wait();
        let _ = runtime::domain::remove_leftovers(&self.domain);
        let _ = std::fs::remove_dir_all(&self.root);
    }
}

impl Robot {
    pub fn connect(args: &RobotArgs) -> anyhow::Result<Self> {
        let mut target = args.target()?;
        let operator = match &args.zenoh {
            Some(endpoint) => {
                let op = Operator::start(&target.robot, endpoint, args.zenoh_config.as_ref())?;
                target.domain = op.domain.clone();
                target.domain_root = op.root.clone();
                Some(op)
            }
            None => None,
        };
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
            _operator: operator,
        })
    }

    /// The pool `r`, if the robot has it; else what it has.
    pub fn pool(&self, r: Resource) -> anyhow::Result<Resource> {
        let t = &self.target;
        match &t.resources {
            Some(table) if !table.contains(r) => anyhow::bail!(
                "robot `{}` has no pool `{r}`: its Resources are {} ({})",
                t.robot,
                table.listed(),
                t.config.display()
            ),
            _ => Ok(r),
        }
    }

    /// The robot's pools, in the order its configuration declares them; without a declaring
    /// configuration, those of the shipped robots' two whose services the robot has.
    pub fn pools(&self) -> Vec<Resource> {
        match &self.target.resources {
            Some(table) => table.names(),
            None => (Resources::default().names().into_iter())
                .filter(|r| {
                    let name = self.names.pool_status(*r);
                    runtime::channel::Receiver::<ipc_types::pool::PoolStatus>::open(
                        &self.node, &name,
                    )
                    .is_ok()
                })
                .collect(),
        }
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

/// A pool's name as `--pool` takes it; which pools a robot has is checked once it is reached
/// ([`Robot::pool`]).
pub fn parse_resource(s: &str) -> Result<Resource, String> {
    Resource::new(s).map_err(|e| e.to_string())
}
