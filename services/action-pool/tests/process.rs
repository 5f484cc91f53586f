//! The `action-pool` process through iceoryx2, with this test standing in for the launcher, the
//! base HAL and the executor: it takes commands, reserves, runs aPlans, and after a SIGKILL it
//! resumes its Tasks from disk with the running Action undone (§5.1.1, DESIGN.md §6).

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use iceoryx2::prelude::*;
use ipc_types::base::*;
use ipc_types::channel::{self, Ipc, Receiver, Sender, SliceReceiver, SliceSender};
use ipc_types::domain::OwnedDomain;
use ipc_types::executor::*;
use ipc_types::pool::*;
use ipc_types::services::ServiceNames;
use ipc_types::{Name, ReplyStatus, Resource};

const WAIT: Duration = Duration::from_secs(20);

const TASK: &str = r#"<Task name="Visit" priority="0.5" permanent="0" replay="0">
  <Action filename="Go.xml" order="0" wall="0" last="0"/>
  <Action filename="GoFar.xml" order="1" wall="0" last="1"/>
</Task>
"#;

fn action(name: &str, x: f64) -> String {
    format!(
        r#"<Action name="{name}" location="{x}, 0, 0" sigma="0.01, 0.01, 0.1" lambda="0.2" time="2, 1">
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

/// Kills the pool when the test ends, however it ends.
struct Pool(Child);

impl Drop for Pool {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn spawn(d: &OwnedDomain, state: &Path, lib: &Path) -> Pool {
    Pool(
        Command::new(env!("CARGO_BIN_EXE_action-pool"))
            .args([
                "--robot",
                "test",
                "--resource",
                "base",
                "--domain",
                &d.prefix,
            ])
            .arg("--domain-root")
            .arg(&d.root)
            .arg("--state-dir")
            .arg(state)
            .arg("--library")
            .arg(lib)
            .args(["--el-timeout", "1"])
            .stdin(Stdio::null())
            .spawn()
            .expect("spawn action-pool"),
    )
}

/// The test's side of every channel the pool talks on.
struct Robot {
    commands: Sender<PoolCommand>,
    replies: Receiver<PoolReply>,
    status: Receiver<PoolStatus>,
    cost_requests: SliceReceiver<CostRequestHeader, CostTarget>,
    cost_replies: SliceSender<CostReplyHeader, CostEstimate>,
    base_commands: Receiver<BaseCommand>,
    base_state: Sender<BaseState>,
    runs: SliceReceiver<RunHeader>,
}

impl Robot {
    fn open(node: &Node<Ipc>, n: &ServiceNames) -> Self {
        let r = Resource::Base;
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

    fn add_task(&self, id: u64) -> PoolReply {
        let cmd = PoolCommand {
            id,
            sender: Name::new("test"),
            kind: PoolCommandKind::AddTask,
            file: "Visit.xml".into(),
            instances: 1,
            ..Default::default()
        };
        // The pool may still be opening its ports: resend until it answers.
        let mut reply = None;
        for _ in 0..40 {
            self.commands.send(cmd.clone()).expect("send");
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
        reply.expect("the pool answers")
    }

    /// Answers the next cost request: distance along x from 0.
    fn answer_costs(&self) -> Vec<u64> {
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
                reachable: true,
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
    fn reach_goal(&self) -> BaseCommand {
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
                goal_status: GoalStatus::Reached,
                armed: true,
                ..Default::default()
            })
            .expect("state");
        goto
    }

    fn run_request(&self) -> RunHeader {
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

    fn status_where(&self, f: impl Fn(&PoolStatus) -> bool) -> PoolStatus {
        let mut last = None;
        assert!(
            self.status
                .wait_until(WAIT, |s| {
                    last = Some(*s);
                    f(s)
                })
                .expect("status"),
            "status never matched; last {last:?}"
        );
        last.expect("a status")
    }
}

#[test]
fn a_pool_killed_with_sigkill_resumes_its_tasks_with_the_running_action_undone() {
    let root = tempfile::tempdir().expect("tmp");
    let d = OwnedDomain::unique("pool", root.path()).expect("domain");
    let lib = root.path().join("lib");
    let state = root.path().join("state");
    std::fs::create_dir_all(&lib).expect("lib");
    std::fs::write(lib.join("Visit.xml"), TASK).expect("write");
    std::fs::write(lib.join("Go.xml"), action("Go", 2.0)).expect("write");
    std::fs::write(lib.join("GoFar.xml"), action("GoFar", 9.0)).expect("write");

    let node = NodeBuilder::new()
        .config(&d.config)
        .create::<Ipc>()
        .expect("node");
    let names = ServiceNames::new("test").expect("names");
    let _services = channel::create_robot(&node, &names).expect("services");
    let robot = Robot::open(&node, &names);

    let mut pool = spawn(&d, &state, &lib);
    let reply = robot.add_task(1);
    assert_eq!(reply.status, ReplyStatus::Ok, "{}", reply.message);
    let task = reply.task_ids[0];
    assert!(
        state.join("base.state.xml").exists(),
        "on disk before it was acknowledged"
    );

    // Both Actions are costed in one request; the nearer one is reserved and run.
    assert_eq!(robot.answer_costs().len(), 2);
    let goto = robot.reach_goal();
    assert_eq!(goto.target.x, 2.0);
    let run = robot.run_request();
    assert_eq!(run.task_id, task);
    robot.status_where(|s| s.running_action == run.action_id && s.stage == ActionStage::Plan);

    // Killed mid-aPlan, with no chance to clean up.
    pool.0.kill().expect("SIGKILL");
    pool.0.wait().expect("reaped");
    let _restarted = spawn(&d, &state, &lib);

    // The Task is back with both Actions; the one that was running starts again from its
    // reservation.
    let s = robot.status_where(|s| s.tasks == 1 && s.actions == 2);
    assert_eq!(s.running_action, 0);
    let asked = robot.answer_costs();
    assert!(asked.contains(&run.action_id), "{asked:?}");
    let again = robot.reach_goal();
    assert_eq!(again.target.x, 2.0);
    let rerun = robot.run_request();
    assert_eq!(rerun.action_id, run.action_id);
    assert!(rerun.run_id > run.run_id, "a new run id");

    // A command it acknowledged before the kill is still recognised as a repeat.
    let dup = robot.add_task(1);
    assert_eq!(dup.status, ReplyStatus::Duplicate);
}
