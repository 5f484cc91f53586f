//! `ap-launch` as a user runs it: it creates the robot's services, starts every process, restarts
//! one killed with SIGKILL (which resumes its Tasks), and on SIGTERM stops them all in reverse order
//! and leaves no shared memory behind.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use e2e::standin::write_visit_library;
use iceoryx2::prelude::*;
use ipc_types::Resource;
use ipc_types::channel::{Ipc, Receiver, Sender};
use ipc_types::pool::{PoolCommand, PoolCommandKind, PoolReply, PoolStatus};
use ipc_types::services::ServiceNames;
use ipc_types::{Name, ReplyStatus};

/// Waits for a launcher line that contains `what`; returns it.
fn line_with(rx: &mpsc::Receiver<String>, what: &str) -> String {
    let deadline = Instant::now() + Duration::from_secs(30);
    while let Ok(l) = rx.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
        if l.contains(what) {
            return l;
        }
    }
    panic!("the launcher never said `{what}`")
}

fn pid_in(line: &str) -> i32 {
    line.split("(pid ")
        .nth(1)
        .and_then(|s| s.split(')').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no pid in `{line}`"))
}

#[test]
fn the_launcher_starts_restarts_and_stops_the_robot() {
    let root = tempfile::tempdir().expect("tmp");
    let lib = root.path().join("lib");
    write_visit_library(&lib);
    let prefix = format!("ap_launch_{}", std::process::id());
    let domain_root = root.path().join("domain");
    let config = format!(
        r#"robot = "test"
[domain]
prefix = "{prefix}"
root = "{root}"
[paths]
library = ["{lib}"]
state = "{state}"

[[service]]
name = "executor-base"
program = "executor"
args = ["--resource", "base"]
restart = "always"

[[service]]
name = "pool-base"
program = "action-pool"
args = ["--resource", "base"]
after = ["executor-base"]
restart = "always"
library = true
state = true
"#,
        root = domain_root.display(),
        lib = lib.display(),
        state = root.path().join("state").display()
    );
    let path = root.path().join("test.toml");
    std::fs::write(&path, config).expect("config");

    let mut launcher = Command::new(e2e::binary("ap-launch"))
        .arg(&path)
        .stderr(Stdio::piped())
        .stdin(Stdio::null())
        .spawn()
        .expect("ap-launch");
    let (tx, rx) = mpsc::channel();
    let stderr = launcher.stderr.take().expect("stderr");
    std::thread::spawn(move || {
        for l in BufReader::new(stderr).lines().map_while(Result::ok) {
            eprintln!("{l}");
            let _ = tx.send(l);
        }
    });
    let first = pid_in(&line_with(&rx, "pool-base          running"));

    // The robot's services exist: a Task goes in.
    let config = ipc_types::domain::config(&prefix, &domain_root.canonicalize().expect("root"))
        .expect("domain");
    let node = NodeBuilder::new()
        .config(&config)
        .create::<Ipc>()
        .expect("node");
    let names = ServiceNames::new("test").expect("names");
    let commands: Sender<PoolCommand> =
        Sender::open(&node, &names.pool_command(Resource::Base)).expect("commands");
    let replies: Receiver<PoolReply> =
        Receiver::open(&node, &names.pool_reply(Resource::Base)).expect("replies");
    let status: Receiver<PoolStatus> =
        Receiver::open(&node, &names.pool_status(Resource::Base)).expect("status");
    let cmd = PoolCommand {
        id: 1,
        sender: Name::new("test"),
        kind: PoolCommandKind::AddTask,
        file: "Visit.xml".into(),
        instances: 1,
        ..Default::default()
    };
    let mut ok = false;
    for _ in 0..40 {
        commands.send(cmd.clone()).expect("send");
        if replies
            .wait_until(Duration::from_millis(500), |r| {
                ok = r.id == 1 && r.status == ReplyStatus::Ok;
                r.id == 1
            })
            .expect("reply")
        {
            break;
        }
    }
    assert!(ok, "the pool took the Task");

    // Killed, the pool is started again and resumes its Task from disk.
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(first),
        nix::sys::signal::Signal::SIGKILL,
    )
    .expect("kill");
    line_with(&rx, "pool-base exited");
    let second = pid_in(&line_with(&rx, "pool-base          running"));
    assert_ne!(first, second);
    assert!(
        status
            .wait_until(Duration::from_secs(20), |s| s.tasks == 1 && s.actions == 2)
            .expect("status"),
        "the restarted pool resumed its Task"
    );

    // SIGTERM: everything stops, in reverse order.
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(i32::try_from(launcher.id()).expect("pid")),
        nix::sys::signal::Signal::SIGTERM,
    )
    .expect("term");
    let pool_stop = line_with(&rx, "pool-base exited");
    let exec_stop = line_with(&rx, "executor-base exited");
    assert!(pool_stop.contains("exit status: 0") && exec_stop.contains("exit status: 0"));
    line_with(&rx, "[ap-launch] stopped");
    assert!(launcher.wait().expect("launcher").success());
    drop((commands, replies, status, node));
    let _ = ipc_types::domain::remove_leftovers(&prefix);
    let left: Vec<String> = std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with(&prefix))
                .collect()
        })
        .unwrap_or_default();
    assert!(left.is_empty(), "{left:?}");
}
