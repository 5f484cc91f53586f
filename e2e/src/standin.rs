//! Stand-ins for the parts of a robot a test does not run (the launcher, a HAL, an executor), and
//! a pool process to test against.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use iceoryx2::prelude::*;
use ipc_types::base::*;
use ipc_types::executor::*;
use ipc_types::pool::*;
use ipc_types::services::ServiceNames;
use ipc_types::{Name, Resource};
use runtime::channel::{Ipc, Receiver, Sender, SliceReceiver, SliceSender};
use runtime::domain::OwnedDomain;

/// How long a test waits for anything before it fails.
pub const WAIT: Duration = Duration::from_secs(20);

/// A Task of two Actions on the base, at x = 2 and x = 9.
pub const TASK: &str = r#"<Task name="Visit" priority="0.5" permanent="0" replay="0">
  <Action filename="Go.xml" order="0" wall="0" last="0"/>
  <Action filename="GoFar.xml" order="1" wall="0" last="1"/>
</Task>
"#;

/// An Action reserving the base at (x, 0) whose aPlan sleeps a second.
pub fn action(name: &str, x: f64) -> String {
    sleeping(
        name,
        &format!(r#" location="{x}, 0, 0" sigma="0.01, 0.01, 0.1""#),
    )
}

/// An Action that needs no place (it runs on a robot with no HAL) whose aPlan sleeps a second.
pub fn action_anywhere(name: &str) -> String {
    sleeping(name, "")
}

/// An Action with the attributes `place` whose aPlan sleeps a second.
fn sleeping(name: &str, place: &str) -> String {
    format!(
        r#"<Action name="{name}"{place} lambda="0.2" time="2, 1">
  <Plan>
    <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
    <SingleTask name="sleep" category="any" id="1">
      <Parameter type="Double" value="1" name="sleepTime"/>
    </SingleTask>
    <SingleTask name="FINALSTATE" category="FlowControl" id="2"/>
    <Connections>
      <Connect From="0" FromPos="3" To="1" ToPos="1"/>
      <Connect From="1" FromPos="3" To="2" ToPos="1"/>
    </Connections>
  </Plan>
</Action>
"#
    )
}

/// A service process, killed when the test ends, however it ends.
#[derive(Debug)]
pub struct Pool(pub Child);

impl Drop for Pool {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Starts `program` as a service of the test robot in `d`, with its own further `args`.
pub fn spawn_service(d: &OwnedDomain, program: &str, args: &[&std::ffi::OsStr]) -> Pool {
    Pool(
        Command::new(crate::binary(program))
            .args(["--robot", "test", "--domain", &d.prefix])
            .arg("--domain-root")
            .arg(&d.root)
            .args(args)
            .stdin(Stdio::null())
            .spawn()
            .unwrap_or_else(|e| panic!("spawn {program}: {e}")),
    )
}

/// Starts an `executor --resource base` in the domain.
pub fn spawn_executor(d: &OwnedDomain) -> Pool {
    spawn_service(d, "executor", &["--resource".as_ref(), "base".as_ref()])
}

/// Starts the `event-listener` in the domain, its ELs resolved in `lib`.
pub fn spawn_event_listener(d: &OwnedDomain, lib: &Path) -> Pool {
    spawn_service(d, "event-listener", &["--library".as_ref(), lib.as_ref()])
}

/// Starts the `world-model` in the domain with its database at `db`.
pub fn spawn_world_model(d: &OwnedDomain, db: &Path) -> Pool {
    spawn_service(d, "world-model", &["--db".as_ref(), db.as_ref()])
}

/// Runs `apctl` against the test robot in `d`.
pub fn apctl_in(d: &OwnedDomain, args: &[&str]) -> std::process::Output {
    let root = d.root.to_str().expect("utf-8 path").to_string();
    let mut all = vec![
        "--robot",
        "test",
        "--domain",
        &d.prefix,
        "--domain-root",
        &root,
    ];
    all.extend_from_slice(args);
    crate::run("apctl", &all)
}

/// Starts an `action-pool --resource base` in the domain.
pub fn spawn_pool(d: &OwnedDomain, state: &Path, lib: &Path) -> Pool {
    spawn_service(
        d,
        "action-pool",
        &[
            "--resource".as_ref(),
            "base".as_ref(),
            "--state-dir".as_ref(),
            state.as_ref(),
            "--library".as_ref(),
            lib.as_ref(),
            "--el-timeout".as_ref(),
            "1".as_ref(),
        ],
    )
}

/// The test's side of every channel a base pool talks on.
#[allow(missing_debug_implementations)]
pub struct Robot {
    pub commands: Sender<PoolCommand>,
    pub replies: Receiver<PoolReply>,
    pub status: Receiver<PoolStatus>,
    pub cost_requests: SliceReceiver<CostRequestHeader, CostTarget>,
    pub cost_replies: SliceSender<CostReplyHeader, CostEstimate>,
    pub base_commands: Receiver<BaseCommand>,
    pub base_state: Sender<BaseState>,
    pub runs: SliceReceiver<RunHeader>,
}

impl Robot {
    pub fn open(node: &Node<Ipc>, n: &ServiceNames) -> Self {
        let r = Resource::named("base");
        Self {
            commands: Sender::open(node, &n.pool_command(r)).expect("commands"),
            replies: Receiver::open(node, &n.pool_reply(r)).expect("replies"),
            status: Receiver::open(node, &n.pool_status(r)).expect("status"),
            cost_requests: SliceReceiver::open(node, &n.cost_request(r)).expect("cost requests"),
            cost_replies: SliceSender::open(node, &n.cost_reply(r), 64).expect("cost replies"),
            base_commands: Receiver::open(node, &n.base_command()).expect("base commands"),
            base_state: Sender::open(node, &n.base_state()).expect("base state"),
            runs: SliceReceiver::open(node, &n.exec_run(r)).expect("runs"),
        }
    }

    /// Sends `AddTask Visit.xml` with command id `id` until the pool answers.
    pub fn add_task(&self, id: u64) -> PoolReply {
        let cmd = PoolCommand {
            id,
            sender: Name::new("test"),
            kind: PoolCommandKind::AddTask.into(),
            file: "Visit.xml".into(),
            instances: 1,
            ..Default::default()
        };
        // The pool may still be opening its ports: resend (the same id) until it answers.
        let mut reply: Option<PoolReply> = None;
        let mut sent = 0;
        for _ in 0..40 {
            self.commands.send(cmd.clone()).expect("send");
            sent += 1;
            let got = self
                .replies
                .wait_until(Duration::from_millis(500), |r| {
                    if r.id == id {
                        reply = Some(r.clone());
                        true
                    } else {
                        false
                    }
                })
                .expect("replies");
            if got {
                break;
            }
        }
        let mut reply = reply.expect("the pool answers");
        // A repeat of our own resend is answered as a duplicate, with the first answer.
        if sent > 1 && reply.status == ipc_types::ReplyStatus::Duplicate {
            reply.status = ipc_types::ReplyStatus::Ok.into();
        }
        reply
    }

    /// Answers the next cost request: distance along x from 0.
    pub fn answer_costs(&self) -> Vec<u64> {
        let mut asked = Vec::new();
        let mut header = CostRequestHeader::default();
        assert!(
            self.cost_requests
                .wait_until(WAIT, |h, targets| {
                    header = *h;
                    asked = targets.to_vec();
                    true
                })
                .expect("cost requests"),
            "the pool asks costs"
        );
        let estimates: Vec<CostEstimate> = asked
            .iter()
            .map(|t| CostEstimate {
                action_id: t.action_id,
                mean_s: t.target.x.abs(),
                variance_s2: 0.1,
                reachable: true.into(),
            })
            .collect();
        self.cost_replies
            .send(
                CostReplyHeader {
                    id: header.id,
                    ..Default::default()
                },
                &estimates,
            )
            .expect("reply");
        asked.iter().map(|t| t.action_id).collect()
    }

    /// Waits for the reservation command and reports the goal reached.
    pub fn reach_goal(&self) -> BaseCommand {
        let mut goto = None;
        assert!(
            self.base_commands
                .wait_until(WAIT, |c| {
                    if c.kind == BaseCommandKind::Goto {
                        goto = Some(*c);
                        true
                    } else {
                        false
                    }
                })
                .expect("base commands"),
            "the pool reserves the base"
        );
        let goto = goto.expect("a goal");
        self.base_state
            .send(BaseState {
                goal_id: goto.id,
                goal: goto.target,
                goal_status: GoalStatus::Reached.into(),
                armed: true.into(),
                ..Default::default()
            })
            .expect("state");
        goto
    }

    pub fn run_request(&self) -> RunHeader {
        let mut run = None;
        assert!(
            self.runs
                .wait_until(WAIT, |h, xml| {
                    assert!(std::str::from_utf8(xml).expect("utf-8").contains("<Plan>"));
                    run = Some(h.clone());
                    true
                })
                .expect("runs"),
            "the pool runs the aPlan"
        );
        run.expect("a run")
    }

    /// The first status (from the receiver's queue on) for which `f` holds.
    pub fn status_where(&self, f: impl Fn(&PoolStatus) -> bool) -> PoolStatus {
        let mut last = None;
        let mut found = None;
        assert!(
            self.status
                .wait_until(WAIT, |s| {
                    last = Some(*s);
                    if found.is_none() && f(s) {
                        found = Some(*s);
                    }
                    found.is_some()
                })
                .expect("status"),
            "status never matched; last {last:?}"
        );
        found.expect("a status")
    }
}

/// Writes the Visit Task and its two Actions into `lib`.
pub fn write_visit_library(lib: &Path) {
    std::fs::create_dir_all(lib).expect("lib");
    std::fs::write(lib.join("Visit.xml"), TASK).expect("write");
    std::fs::write(lib.join("Go.xml"), action("Go", 2.0)).expect("write");
    std::fs::write(lib.join("GoFar.xml"), action("GoFar", 9.0)).expect("write");
}

/// A node in the domain with every robot service created, as the launcher would.
pub fn robot_services(d: &OwnedDomain) -> (Node<Ipc>, runtime::channel::Created, ServiceNames) {
    let node = NodeBuilder::new()
        .config(&d.config)
        .create::<Ipc>()
        .expect("node");
    let names = ServiceNames::new("test").expect("names");
    let created = runtime::channel::create_robot(
        &node,
        &names,
        &ipc_types::resources::Resources::default().names(),
    )
    .expect("services");
    (node, created, names)
}

/// A robot started by the real `ap-launch`, with a base pool (on CPU 0; its `cpus` also names a
/// CPU 1000, which no test machine has) and executor; its stderr lines.
#[derive(Debug)]
pub struct Launched {
    pub child: Child,
    pub lines: std::sync::mpsc::Receiver<String>,
    pub robot: String,
    pub prefix: String,
    pub domain_root: std::path::PathBuf,
}

impl Drop for Launched {
    fn drop(&mut self) {
        // A graceful stop, so the launcher stops its children; SIGKILL only if it hangs.
        if let Ok(pid) = i32::try_from(self.child.id()) {
            let _ = nix::sys::signal::kill(
                nix::unistd::Pid::from_raw(pid),
                nix::sys::signal::Signal::SIGTERM,
            );
        }
        let deadline = std::time::Instant::now() + Duration::from_secs(10);
        while std::time::Instant::now() < deadline {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Launched {
    /// Starts `ap-launch` on a configuration written under `root`, Tasks from `lib`.
    pub fn start(root: &Path, lib: &Path, tag: &str) -> Self {
        Self::start_with(root, lib, tag, "", None)
    }

    /// [`Launched::start`] with `extra` appended to the configuration (a `[bridge]` table),
    /// launched inside the network namespace `netns` when one is given (`ip netns exec`).
    pub fn start_with(
        root: &Path,
        lib: &Path,
        tag: &str,
        extra: &str,
        netns: Option<&str>,
    ) -> Self {
        Self::start_as("test", root, lib, tag, extra, netns)
    }

    /// [`Launched::start_with`] for the robot named `robot`.
    pub fn start_as(
        robot: &str,
        root: &Path,
        lib: &Path,
        tag: &str,
        extra: &str,
        netns: Option<&str>,
    ) -> Self {
        use std::io::{BufRead, BufReader};
        let prefix = format!("ap_{tag}_{}", std::process::id());
        let domain_root = root.join("domain");
        let config = format!(
            "robot = \"{robot}\"\n[domain]\nprefix = \"{prefix}\"\nroot = \"{}\"\n[paths]\nlibrary = [\"{}\"]\nstate = \"{}\"\n\n\
             [[resource]]\nname = \"base\"\nkind = \"base\"\ncpus = [0, 1000]\n\
             [resource.selection]\nfocus_raise = 0.07\naging_per_s = 0.001\nwind_up = [2.0, 0.5]\n",
            domain_root.display(),
            lib.display(),
            root.join("state").display()
        );
        let path = root.join("robot.toml");
        std::fs::write(&path, config + extra).expect("config");
        let mut command = match netns {
            Some(ns) => {
                let mut c = Command::new("ip");
                c.args(["netns", "exec", ns])
                    .arg(crate::binary("ap-launch"));
                c
            }
            None => Command::new(crate::binary("ap-launch")),
        };
        let mut child = command
            .arg(&path)
            .stderr(Stdio::piped())
            .stdin(Stdio::null())
            .spawn()
            .expect("ap-launch");
        let (tx, lines) = std::sync::mpsc::channel();
        let stderr = child.stderr.take().expect("stderr");
        std::thread::spawn(move || {
            for l in BufReader::new(stderr).lines().map_while(Result::ok) {
                eprintln!("{l}");
                let _ = tx.send(l);
            }
        });
        Self {
            child,
            lines,
            robot: robot.to_string(),
            prefix,
            domain_root,
        }
    }

    /// Waits for a launcher line that contains `what`; returns it.
    pub fn line_with(&self, what: &str) -> String {
        self.line_within(what, Duration::from_secs(30))
    }

    /// [`Launched::line_with`], waiting up to `wait`.
    pub fn line_within(&self, what: &str, wait: Duration) -> String {
        let deadline = std::time::Instant::now() + wait;
        while let Ok(l) = self
            .lines
            .recv_timeout(deadline.saturating_duration_since(std::time::Instant::now()))
        {
            if l.contains(what) {
                return l;
            }
        }
        panic!("the launcher never said `{what}`")
    }

    /// Runs `apctl` against this robot.
    pub fn apctl(&self, args: &[&str]) -> std::process::Output {
        let root = self.domain_root.to_str().expect("utf-8 path").to_string();
        let mut all = vec![
            "--robot",
            &self.robot,
            "--domain",
            &self.prefix,
            "--domain-root",
            &root,
        ];
        all.extend_from_slice(args);
        crate::run("apctl", &all)
    }
}
