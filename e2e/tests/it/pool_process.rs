//! The `action-pool` process through iceoryx2, with this test standing in for the launcher, the
//! base HAL and the executor: it takes commands, reserves, runs aPlans, and after a SIGKILL it
//! resumes its Tasks from disk with the running Action undone (§5.1.1; docs/rules.md,
//! "Reliability"). And `apctl pool explain` shows why it chose what it runs.

use e2e::standin::*;
use ipc_types::ReplyStatus;
use ipc_types::pool::ActionStage;
use runtime::domain::OwnedDomain;

#[test]
fn a_pool_killed_with_sigkill_resumes_its_tasks_with_the_running_action_undone() {
    let root = tempfile::tempdir().expect("tmp");
    let d = OwnedDomain::unique("pool", root.path()).expect("domain");
    let lib = root.path().join("lib");
    let state = root.path().join("state");
    write_visit_library(&lib);
    let (node, _services, names) = robot_services(&d);
    let robot = Robot::open(&node, &names);

    let mut pool = spawn_pool(&d, &state, &lib);
    let reply = robot.add_task(1);
    assert_eq!(reply.status, ReplyStatus::Ok, "{}", reply.message);
    let task = reply.task_ids[0];
    // What changed is journaled on a thread of its own; the reply waits for it. The journal's
    // records hold the changed elements of the state file as they are.
    let journaled: Vec<u8> = std::fs::read_dir(&state)
        .expect("state dir")
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with("base.journal."))
        .flat_map(|e| std::fs::read(e.path()).expect("segment"))
        .collect();
    assert!(
        String::from_utf8_lossy(&journaled).contains(&format!("<PoolTask id=\"{task}\"")),
        "the Task was on disk before it was acknowledged"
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
    let _restarted = spawn_pool(&d, &state, &lib);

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
    assert_ne!(
        rerun.run_id, run.run_id,
        "a new run id: the old run's result never passes for it"
    );

    // A command it acknowledged before the kill is still recognised as a repeat.
    let dup = robot.add_task(1);
    assert_eq!(dup.status, ReplyStatus::Duplicate);
}

#[test]
fn apctl_pool_explain_shows_every_candidates_terms_and_the_winner() {
    let root = tempfile::tempdir().expect("tmp");
    let d = OwnedDomain::unique("explain", root.path()).expect("domain");
    let lib = root.path().join("lib");
    write_visit_library(&lib);
    let (node, _services, names) = robot_services(&d);
    let robot = Robot::open(&node, &names);
    let _pool = spawn_pool(&d, &root.path().join("state"), &lib);
    assert_eq!(robot.add_task(1).status, ReplyStatus::Ok);
    robot.answer_costs();
    // The status says how long that selection took (it is measured, never 0 once one was made).
    let status = robot.status_where(|s| s.running_action != 0);
    assert!(status.selections >= 1, "{status:?}");
    assert!(status.last_selection_us > 0.0, "{status:?}");

    let domain_root = d.root.to_str().expect("utf-8 path").to_string();
    let apctl = |args: &[&str]| {
        let mut all = vec![
            "--robot",
            "test",
            "--domain",
            &d.prefix,
            "--domain-root",
            &domain_root,
        ];
        all.extend_from_slice(args);
        e2e::run("apctl", &all)
    };
    // The listing is published on the pool's next tick.
    let mut text = String::new();
    for _ in 0..20 {
        let out = apctl(&["pool", "explain", "--pool", "base"]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        text = String::from_utf8_lossy(&out.stdout).into_owned();
        if text.contains("winner: action") {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(250));
    }
    assert!(text.contains("policy greedy"), "{text}");
    let rows: Vec<&str> = text.lines().filter(|l| l.contains(" Go")).collect();
    assert_eq!(rows.len(), 2, "{text}");
    // The nearer Action won and is marked; its t_r is 2, the other's 9.
    let winner = rows
        .iter()
        .find(|l| l.trim_start().starts_with('*'))
        .expect("a winner row");
    assert!(winner.contains("Go ") && winner.contains("2.00"), "{text}");
    assert!(
        rows.iter()
            .any(|l| l.contains("GoFar") && l.contains("9.00")),
        "{text}"
    );

    let json = apctl(&["pool", "status", "--pool", "base", "--json"]);
    assert!(
        json.status.success(),
        "{}",
        String::from_utf8_lossy(&json.stderr)
    );
    let listing: serde_json::Value = serde_json::from_slice(&json.stdout).expect("JSON");
    assert_eq!(listing["tasks"].as_array().map(Vec::len), Some(1));
    assert_eq!(listing["actions"].as_array().map(Vec::len), Some(2));
}

#[test]
fn apctl_says_clearly_when_no_robot_runs() {
    let root = tempfile::tempdir().expect("tmp");
    let d = OwnedDomain::unique("absent", root.path()).expect("domain");
    let out = e2e::run(
        "apctl",
        &[
            "--robot",
            "nobody",
            "--domain",
            &d.prefix,
            "--domain-root",
            d.root.to_str().expect("utf-8"),
            "pool",
            "status",
        ],
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("is it running?"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
}

/// `apctl --config <robot.toml>` (or `$APCTL_CONFIG`) finds the robot that configuration launches:
/// its name, domain and root; without either, the shipped robot's, and a robot that is not
/// running is told in one line with the command that starts it.
#[test]
fn apctl_finds_its_robot_from_the_configuration_and_says_how_to_start_one_that_is_not_running() {
    let root = tempfile::tempdir().expect("tmp");
    let d = OwnedDomain::unique("config", root.path()).expect("domain");
    let lib = root.path().join("lib");
    write_visit_library(&lib);
    let (node, _services, names) = robot_services(&d);
    let robot = Robot::open(&node, &names);
    let _pool = spawn_pool(&d, &root.path().join("state"), &lib);
    assert_eq!(robot.add_task(1).status, ReplyStatus::Ok);
    let config = root.path().join("test.toml");
    std::fs::write(
        &config,
        format!(
            "robot = \"test\"\n[domain]\nprefix = \"{}\"\nroot = \"{}\"\n[paths]\nlibrary = [\"lib\"]\nstate = \"st\"\n",
            d.prefix,
            d.root.display()
        ),
    )
    .expect("config");
    let config = config.to_str().expect("utf-8").to_string();
    let apctl = |env: Option<&str>, args: &[&str]| {
        let mut c = std::process::Command::new(e2e::binary("apctl"));
        c.args(args)
            .current_dir(e2e::repo())
            .env_remove("APCTL_CONFIG");
        if let Some(v) = env {
            c.env("APCTL_CONFIG", v);
        }
        c.output().expect("apctl runs")
    };
    // The pool's listing is published on its next tick.
    let mut listed = String::new();
    for _ in 0..20 {
        let out = apctl(None, &["--config", &config, "pool", "status"]);
        listed = String::from_utf8_lossy(&out.stdout).into_owned();
        if out.status.success() && listed.contains("1 Task(s)") {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(250));
    }
    assert!(
        listed.contains("pool base") && listed.contains("1 Task(s)"),
        "{listed}"
    );
    let by_env = apctl(Some(&config), &["pool", "status"]);
    assert!(
        by_env.status.success(),
        "{}",
        String::from_utf8_lossy(&by_env.stderr)
    );

    // The shipped robot is not running here (its domain is its own): one line, how to start it.
    let shipped = apctl(
        None,
        &[
            "--domain-root",
            d.root.to_str().expect("utf-8"),
            "pool",
            "status",
        ],
    );
    assert!(!shipped.status.success());
    let err = String::from_utf8_lossy(&shipped.stderr);
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    assert!(err.contains("robot `rolloottori`"), "{err}");
    assert!(
        err.contains("ap-launch launch/robots/rolloottori.toml"),
        "{err}"
    );

    // A configuration that cannot be read is named with its line.
    let bad = root.path().join("bad.toml");
    std::fs::write(&bad, "robot = \"x\"\n[domain\n").expect("bad config");
    let out = apctl(
        None,
        &["--config", bad.to_str().expect("utf-8"), "pool", "status"],
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.toml:2:"), "{err}");
}

/// §6.2.1: `apctl pool snapshot` has the pool write its whole state as one file in the thesis's
/// format, and names it; the pool's later records follow it, and a restart reads it with them.
#[test]
fn apctl_pool_snapshot_writes_the_whole_state_and_a_restart_reads_it_with_what_came_after() {
    let root = tempfile::tempdir().expect("tmp");
    let d = OwnedDomain::unique("snap", root.path()).expect("domain");
    let lib = root.path().join("lib");
    let state = root.path().join("state");
    write_visit_library(&lib);
    let (node, _services, names) = robot_services(&d);
    let robot = Robot::open(&node, &names);
    let mut pool = spawn_pool(&d, &state, &lib);
    let first = robot.add_task(1);
    assert_eq!(first.status, ReplyStatus::Ok, "{}", first.message);

    let out = apctl_in(&d, &["pool", "snapshot", "--pool", "base"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let said = String::from_utf8_lossy(&out.stdout).into_owned();
    let path = said.split(" (").next().expect("a path").trim().to_string();
    assert!(path.ends_with("base.state.xml"), "{said}");
    let text = std::fs::read_to_string(&path).expect("the snapshot");
    assert!(text.starts_with("<ActionPool format=\"2\""), "{text}");
    assert!(
        text.contains(&format!("<PoolTask id=\"{}\"", first.task_ids[0])),
        "the acknowledged Task is in it"
    );
    assert!(text.trim_end().ends_with("-->"), "sealed with its checksum");

    // A Task after the snapshot is only in the journal; killed, the pool has both.
    let second = robot.add_task(2);
    assert_eq!(second.status, ReplyStatus::Ok, "{}", second.message);
    pool.0.kill().expect("SIGKILL");
    pool.0.wait().expect("reaped");
    let _restarted = spawn_pool(&d, &state, &lib);
    robot.status_where(|s| s.tasks == 2);
}
