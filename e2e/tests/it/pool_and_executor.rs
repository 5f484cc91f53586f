//! The mission and aPlan layers as processes: an `action-pool` and its `executor` run a Task to
//! its end, with this test as the base HAL (it answers cost requests and reaches every goal).

use std::time::Duration;

use e2e::standin::*;
use ipc_types::ReplyStatus;
use ipc_types::Resource;
use ipc_types::executor::{Progress, UTaskEvent};
use runtime::channel::Receiver;
use runtime::domain::OwnedDomain;

#[test]
fn a_task_runs_to_its_end_through_the_pool_and_the_executor() {
    let root = tempfile::tempdir().expect("tmp");
    let d = OwnedDomain::unique("layers", root.path()).expect("domain");
    let lib = root.path().join("lib");
    write_visit_library(&lib);
    let (node, _services, names) = robot_services(&d);
    let robot = Robot::open(&node, &names);
    let progress: Receiver<Progress> =
        Receiver::open(&node, &names.exec_progress(Resource::named("base"))).expect("progress");
    let _executor = spawn_executor(&d);
    let _pool = spawn_pool(&d, &root.path().join("state"), &lib);

    let reply = robot.add_task(1);
    assert_eq!(reply.status, ReplyStatus::Ok, "{}", reply.message);
    // Two Actions, each reserved at its place and then slept through by the executor.
    let mut goals = Vec::new();
    for _ in 0..2 {
        robot.answer_costs();
        goals.push(robot.reach_goal().target.x);
    }
    assert_eq!(goals, [2.0, 9.0], "the nearer first");
    // Not the empty pool it started as: the one that selected both and ended the Task.
    let done = robot.status_where(|s| s.tasks == 0 && s.actions == 0 && s.selections >= 3);
    assert_eq!(done.running_action, 0);

    // The executor reported each sleep's start and success.
    let mut events = Vec::new();
    progress
        .wait_until(Duration::from_secs(2), |p| {
            events.push((p.utask.as_str().to_string(), p.event.known()));
            events.len() >= 4
        })
        .expect("progress");
    assert_eq!(
        events,
        [
            ("sleep".to_string(), UTaskEvent::Started),
            ("sleep".to_string(), UTaskEvent::Succeeded),
            ("sleep".to_string(), UTaskEvent::Started),
            ("sleep".to_string(), UTaskEvent::Succeeded),
        ]
    );
}

#[test]
fn an_executor_whose_pool_dies_winds_its_plan_down() {
    let root = tempfile::tempdir().expect("tmp");
    let d = OwnedDomain::unique("orphan", root.path()).expect("domain");
    let lib = root.path().join("lib");
    write_visit_library(&lib);
    // The first Action sleeps a minute instead of a second.
    let long = action("Go", 2.0).replace(
        r#"value="1" name="sleepTime""#,
        r#"value="60" name="sleepTime""#,
    );
    std::fs::write(lib.join("Go.xml"), long).expect("write");
    let (node, _services, names) = robot_services(&d);
    let robot = Robot::open(&node, &names);
    let progress: Receiver<Progress> =
        Receiver::open(&node, &names.exec_progress(Resource::named("base"))).expect("progress");
    let _executor = spawn_executor(&d);
    let mut pool = spawn_pool(&d, &root.path().join("state"), &lib);
    assert_eq!(robot.add_task(1).status, ReplyStatus::Ok);
    robot.answer_costs();
    robot.reach_goal();
    let saw = |event: UTaskEvent| {
        progress
            .wait_until(WAIT, |p| p.utask.as_str() == "sleep" && p.event == event)
            .expect("progress")
    };
    assert!(saw(UTaskEvent::Started), "the minute's sleep began");

    pool.0.kill().expect("SIGKILL");
    pool.0.wait().expect("reaped");
    // Aborted (not ended: the sleep had most of a minute to go) once the executor noticed.
    assert!(saw(UTaskEvent::Aborted), "the plan was wound down");
}
