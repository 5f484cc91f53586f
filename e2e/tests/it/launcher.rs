//! `ap-launch` as a user runs it: it creates the robot's services, starts every process, restarts
//! one killed with SIGKILL (which resumes its Tasks), and on SIGTERM stops them all in reverse order
//! and leaves no shared memory behind.

use std::time::Duration;

use e2e::standin::{Launched, write_visit_library};
use iceoryx2::prelude::*;
use ipc_types::Resource;
use ipc_types::pool::{PoolCommand, PoolCommandKind, PoolReply, PoolStatus};
use ipc_types::services::ServiceNames;
use ipc_types::{Name, ReplyStatus};
use runtime::channel::{Ipc, Receiver, Sender};

fn pid_in(line: &str) -> i32 {
    line.split("(pid ")
        .nth(1)
        .and_then(|s| s.split(')').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no pid in `{line}`"))
}

/// The CPUs process `pid` may run on, as `/proc` lists them (`0`, `0-1`, …).
fn cpus_of(pid: i32) -> String {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).expect("status");
    status
        .lines()
        .find_map(|l| l.strip_prefix("Cpus_allowed_list:"))
        .map(|v| v.trim().to_string())
        .expect("Cpus_allowed_list")
}

#[test]
fn the_launcher_starts_restarts_and_stops_the_robot() {
    let root = tempfile::tempdir().expect("tmp");
    let lib = root.path().join("lib");
    write_visit_library(&lib);
    let robot = Launched::start(root.path(), &lib, "launch");
    let (prefix, domain_root) = (robot.prefix.clone(), robot.domain_root.clone());
    let first = pid_in(&robot.line_with("pool-base          running"));
    // Its `cpus = [0, 1000]`: every thread of the pool runs on CPU 0 only (this machine has no
    // CPU 1000; a configuration written for a larger one still runs).
    assert_eq!(cpus_of(first), "0", "the pool's CPUs");

    // The robot's services exist: a Task goes in.
    let config = runtime::domain::config(&prefix, &domain_root.canonicalize().expect("root"))
        .expect("domain");
    let node = NodeBuilder::new()
        .config(&config)
        .create::<Ipc>()
        .expect("node");
    let names = ServiceNames::new("test").expect("names");
    let commands: Sender<PoolCommand> =
        Sender::open(&node, &names.pool_command(Resource::named("base"))).expect("commands");
    let replies: Receiver<PoolReply> =
        Receiver::open(&node, &names.pool_reply(Resource::named("base"))).expect("replies");
    let status: Receiver<PoolStatus> =
        Receiver::open(&node, &names.pool_status(Resource::named("base"))).expect("status");
    let cmd = PoolCommand {
        id: 1,
        sender: Name::new("test"),
        kind: PoolCommandKind::AddTask.into(),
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
    robot.line_with("pool-base exited");
    // What the killed pool published before it died must not count as the new one's.
    status.drain(|_| {}).expect("drain");
    let second = pid_in(&robot.line_with("pool-base          running"));
    assert_ne!(first, second);
    assert_eq!(cpus_of(second), "0", "the restarted pool's CPUs");
    assert!(
        status
            .wait_until(Duration::from_secs(20), |s| s.tasks == 1 && s.actions == 2)
            .expect("status"),
        "the restarted pool resumed its Task"
    );

    // SIGTERM: everything stops, in reverse order.
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(i32::try_from(robot.child.id()).expect("pid")),
        nix::sys::signal::Signal::SIGTERM,
    )
    .expect("term");
    let pool_stop = robot.line_with("pool-base exited");
    let exec_stop = robot.line_with("executor-base exited");
    assert!(
        pool_stop.contains("exit status: 0") && exec_stop.contains("exit status: 0"),
        "{pool_stop} / {exec_stop}"
    );
    robot.line_with("[ap-launch] stopped");
    drop(robot);
    drop((commands, replies, status, node));
    let _ = runtime::domain::remove_leftovers(&prefix);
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

#[test]
fn a_launcher_killed_with_sigkill_takes_its_services_with_it() {
    let root = tempfile::tempdir().expect("tmp");
    let lib = root.path().join("lib");
    write_visit_library(&lib);
    let mut robot = Launched::start(root.path(), &lib, "orphan");
    let prefix = robot.prefix.clone();
    let executor = pid_in(&robot.line_with("executor-base      running"));
    let pool = pid_in(&robot.line_with("pool-base          running"));
    // Up and serving: the pool has published its status.
    let config = runtime::domain::config(&prefix, &robot.domain_root.canonicalize().expect("root"))
        .expect("domain");
    let node = NodeBuilder::new()
        .config(&config)
        .create::<Ipc>()
        .expect("node");
    let names = ServiceNames::new("test").expect("names");
    let status: Receiver<PoolStatus> =
        Receiver::open(&node, &names.pool_status(Resource::named("base"))).expect("status");
    assert!(
        status
            .wait_until(Duration::from_secs(20), |_| true)
            .expect("status"),
        "the pool came up"
    );

    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(i32::try_from(robot.child.id()).expect("pid")),
        nix::sys::signal::Signal::SIGKILL,
    )
    .expect("kill");
    robot.child.wait().expect("launcher reaped");

    // The services write to the launcher's stderr pipe: it closes when the last of them is gone.
    let closed = loop {
        match robot.lines.recv_timeout(Duration::from_secs(20)) {
            Ok(_) => continue,
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break true,
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => break false,
        }
    };
    // A process closes its files a moment before it is gone: give it that moment.
    let running = |p: &i32| {
        std::fs::read_to_string(format!("/proc/{p}/stat")).is_ok_and(|s| {
            !s.rsplit(')')
                .next()
                .unwrap_or("")
                .trim_start()
                .starts_with('Z')
        })
    };
    let deadline = std::time::Instant::now() + Duration::from_secs(5);
    while closed && [executor, pool].iter().any(running) && std::time::Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    let alive: Vec<i32> = [executor, pool].into_iter().filter(running).collect();
    for p in &alive {
        let _ = nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(*p),
            nix::sys::signal::Signal::SIGKILL,
        );
    }
    drop((status, node));
    let _ = runtime::domain::remove_leftovers(&prefix);
    assert!(closed && alive.is_empty(), "still running: {alive:?}");
}

fn services(robot: &Launched) -> Vec<serde_json::Value> {
    let out = robot.apctl(&["service", "list", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice::<serde_json::Value>(&out.stdout)
        .expect("JSON")
        .as_array()
        .cloned()
        .expect("rows")
}

fn pid_of(rows: &[serde_json::Value], name: &str) -> Option<u64> {
    rows.iter()
        .find(|r| r["name"] == name)
        .and_then(|r| r["pid"].as_u64())
}

#[test]
fn a_person_restarts_stops_and_starts_one_service_while_the_rest_runs() {
    let root = tempfile::tempdir().expect("tmp");
    let lib = root.path().join("lib");
    write_visit_library(&lib);
    let robot = Launched::start(root.path(), &lib, "svc");
    robot.line_with("pool-base          running");
    let before = services(&robot);
    assert_eq!(before.len(), 2);
    assert!(before.iter().all(|r| r["state"] == "running"), "{before:?}");
    let (pool, exec) = (
        pid_of(&before, "pool-base"),
        pid_of(&before, "executor-base"),
    );
    // The pool was started with its configuration's `[service.selection]` (§5.2).
    let cmdline = std::fs::read(format!("/proc/{}/cmdline", pool.expect("a pool pid")))
        .expect("the pool's command line");
    let args: Vec<String> = cmdline
        .split(|b| *b == 0)
        .map(|a| String::from_utf8_lossy(a).into_owned())
        .collect();
    for (flag, value) in [
        ("--focus-raise", "0.07"),
        ("--aging-per-s", "0.001"),
        ("--wind-up", "2,0.5"),
    ] {
        let at = args.iter().position(|a| a == flag);
        assert_eq!(
            at.and_then(|i| args.get(i + 1)).map(String::as_str),
            Some(value),
            "{args:?}"
        );
    }

    let out = robot.apctl(&["service", "restart", "pool-base"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    robot.line_with("pool-base exited");
    robot.line_with("pool-base          running");
    let after = services(&robot);
    assert_ne!(pid_of(&after, "pool-base"), pool, "a new pool process");
    assert_eq!(
        pid_of(&after, "executor-base"),
        exec,
        "the executor kept running"
    );

    // Stopped, it stays stopped though its policy is `always`; started, it runs again.
    assert!(
        robot
            .apctl(&["service", "stop", "pool-base"])
            .status
            .success()
    );
    robot.line_with("pool-base exited");
    let stopped = services(&robot);
    let row = stopped
        .iter()
        .find(|r| r["name"] == "pool-base")
        .expect("row");
    assert_eq!(row["state"], "stopped", "{row}");
    assert!(
        robot
            .apctl(&["service", "start", "pool-base"])
            .status
            .success()
    );
    robot.line_with("pool-base          running");

    let out = robot.apctl(&["service", "restart", "no-such"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no service `no-such`") && err.contains("pool-base"),
        "{err}"
    );
}

/// A debugger or `strace` attaching, a person's `kill -STOP` and `kill -CONT`: every process
/// stopped and continued. That is no death: nothing is restarted and the robot goes on taking
/// commands.
#[test]
fn a_robot_stopped_and_continued_goes_on_without_a_restart() {
    use nix::sys::signal::{Signal, kill};
    use nix::unistd::Pid;
    let root = tempfile::tempdir().expect("tmp");
    let lib = root.path().join("lib");
    write_visit_library(&lib);
    let robot = Launched::start(root.path(), &lib, "stopcont");
    robot.line_with("pool-base          running");
    robot.line_with("action-pool base: ready");
    let before = services(&robot);
    let mut pids: Vec<Pid> = before
        .iter()
        .filter_map(|r| r["pid"].as_u64())
        .map(|p| Pid::from_raw(i32::try_from(p).expect("pid")))
        .collect();
    assert_eq!(pids.len(), 2, "{before:?}");
    pids.push(Pid::from_raw(i32::try_from(robot.child.id()).expect("pid")));

    for round in 0..3 {
        for p in &pids {
            kill(*p, Signal::SIGSTOP).expect("SIGSTOP");
        }
        std::thread::sleep(Duration::from_millis(200));
        for p in &pids {
            kill(*p, Signal::SIGCONT).expect("SIGCONT");
            // A terminal's Ctrl-Z: caught, it suspends nothing and ends nothing.
            kill(*p, Signal::SIGTSTP).expect("SIGTSTP");
        }
        // A task added right after: the pool and the launcher's command thread both answer.
        let out = robot.apctl(&["task", "add", "Visit.xml"]);
        assert!(
            out.status.success(),
            "round {round}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let after = services(&robot);
    for (b, a) in before.iter().zip(&after) {
        assert_eq!(a["state"], "running", "{a}");
        assert_eq!(a["pid"], b["pid"], "the same process: {a}");
        assert_eq!(a["restarts"], 0, "{a}");
    }
    let exited: Vec<String> = robot
        .lines
        .try_iter()
        .filter(|l| l.contains("exited") || l.contains("stopped"))
        .collect();
    assert!(exited.is_empty(), "{exited:?}");
}

/// `apctl monitor --once`: the frame the live monitor draws, as text — each pool with its
/// Actions and the terms of eq. 5.1, its Tasks, the ELs; a pool that is not running says so.
#[test]
fn the_monitor_shows_each_pools_actions_with_their_terms_and_tasks() {
    let root = tempfile::tempdir().expect("tmp");
    let lib = root.path().join("lib");
    write_visit_library(&lib);
    let robot = Launched::start(root.path(), &lib, "mon");
    robot.line_with("pool-base          running");
    let mut added = false;
    for _ in 0..40 {
        if robot.apctl(&["task", "add", "Visit.xml"]).status.success() {
            added = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(250));
    }
    assert!(added, "the pool takes the Task");
    let mut frame = String::new();
    for _ in 0..20 {
        let out = robot.apctl(&["monitor", "--once"]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        frame = String::from_utf8_lossy(&out.stdout).into_owned();
        if frame.contains("Visit") {
            break;
        }
        std::thread::sleep(Duration::from_millis(250));
    }
    eprintln!("{frame}");
    assert!(
        frame.contains("ActionPool monitor — robot `test`"),
        "{frame}"
    );
    assert!(frame.contains("base pool — running"), "{frame}");
    // The robot declares one Resource: the monitor shows the one pool.
    assert!(
        !frame.contains("ptu pool"),
        "this robot has no PTU: {frame}"
    );
    for column in [
        "Action",
        "t_p",
        "t_r",
        "t_w",
        "λ",
        "Task",
        "Event Listeners",
    ] {
        assert!(frame.contains(column), "{column}: {frame}");
    }
    assert!(frame.contains("Go"), "the Visit Task's Actions: {frame}");
    assert!(frame.contains("Visit"), "the Task: {frame}");
}
