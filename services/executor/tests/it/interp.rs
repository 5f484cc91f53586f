//! The aPlan interpreter on the Action of appendix B and on plans built for one rule each
//! (thesis §6.2.2, Table 6.4).

use std::collections::BTreeMap;
use std::path::Path;

use executor::interp::*;
use tasks::model::*;
use tasks::{Library, Loader, Registry};

fn registry() -> Registry {
    let mut r = Registry::new();
    executor::register_utasks(&mut r);
    event_listener::register_el_kinds(&mut r);
    r
}

fn repo(path: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(path)
}

fn appendix_b() -> Action {
    let reg = registry();
    let mut loader = Loader::new(Library::new([repo("tasks/library")]), &reg);
    let doc = loader.load_file(&repo("tasks/tests/fixtures/thesis/action_appendix_b.xml"));
    assert!(loader.diagnostics().is_empty(), "{}", loader.diagnostics());
    match doc.as_deref() {
        Some(Document::Action(a)) => a.clone(),
        _ => panic!("not an Action"),
    }
}

fn returns(pairs: &[(&str, &str)]) -> UTaskOutcome {
    UTaskOutcome::Succeeded(
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
    )
}

fn kind(step: &Step) -> &str {
    match step {
        Step::Run(c) => &c.kind,
        Step::Done(_) => "DONE",
        Step::Failed { .. } => "FAILED",
        Step::Aborted => "ABORTED",
        Step::RoutineDone { .. } => "ROUTINE DONE",
    }
}

/// Appendix B: STARTSTATE → template → sleep → IF → FINALSTATE, or back to the sleep.
#[test]
fn appendix_b_plan_ends_when_its_if_input_is_false() {
    let a = appendix_b();
    let plan = a.plan.as_ref().expect("a plan");
    let mut run = Interpreter::new(plan, &a.parameters, &[], &registry()).expect("starts");
    let first = run.start();
    let Step::Run(call) = &first else {
        panic!("{first:?}")
    };
    assert_eq!(call.kind, "template");
    // varName1 refers to the plan variable var_Name1; the others are literals.
    assert_eq!(call.params["varName1"], "Plan param");
    assert_eq!(call.params["varName2"], "12");
    assert_eq!(call.params["varName3"], "1.2");
    // The template returns 0 into var_Name2, the IF's input.
    let s = run.complete(returns(&[("retName1", "0")]));
    assert_eq!(kind(&s), "sleep");
    let Step::Run(sleep) = &s else { panic!() };
    assert_eq!(sleep.params["sleepTime"], "5.0");
    let s = run.complete(returns(&[]));
    assert_eq!(
        s,
        Step::Done(BTreeMap::from([(
            "RETURNVALUE0".to_string(),
            String::new()
        )]))
    );
}

#[test]
fn appendix_b_plan_loops_back_to_the_sleep_while_its_if_input_is_true() {
    let a = appendix_b();
    let plan = a.plan.as_ref().expect("a plan");
    let mut run = Interpreter::new(plan, &a.parameters, &[], &registry()).expect("starts");
    run.start();
    let mut s = run.complete(returns(&[("retName1", "1")]));
    for _ in 0..5 {
        assert_eq!(kind(&s), "sleep");
        s = run.complete(returns(&[]));
    }
    assert_eq!(run.var("var_Name2"), Some("1"));
    let ids: Vec<u32> = run.trace.iter().map(|(id, _)| *id).collect();
    assert_eq!(ids, [1, 2, 2, 2, 2, 2, 2]);
    assert_eq!(run.abort(), Step::Aborted);
}

#[test]
fn task_values_override_the_actions_which_override_the_plans_defaults() {
    let a = appendix_b();
    let plan = a.plan.as_ref().expect("a plan");
    let own = vec![Parameter {
        name: "var_Name1".into(),
        ty: ParamType::String,
        value: "from the Action".into(),
        description: None,
    }];
    let mut run = Interpreter::new(plan, &own, &[], &registry()).expect("starts");
    let Step::Run(call) = run.start() else {
        panic!()
    };
    assert_eq!(call.params["varName1"], "from the Action");
    let mut run = Interpreter::new(
        plan,
        &own,
        &[("var_Name1".into(), "from the Task".into())],
        &registry(),
    )
    .expect("starts");
    let Step::Run(call) = run.start() else {
        panic!()
    };
    assert_eq!(call.params["varName1"], "from the Task");
}

#[test]
fn an_override_of_the_wrong_type_is_a_recoverable_error() {
    let a = appendix_b();
    let plan = a.plan.as_ref().expect("a plan");
    let err = Interpreter::new(
        plan,
        &[],
        &[("var_Name2".into(), "lots".into())],
        &registry(),
    )
    .expect_err("refused");
    assert!(
        matches!(
            err,
            Step::Failed {
                severity: Severity::Recoverable,
                ..
            }
        ),
        "{err:?}"
    );
}

#[test]
fn a_failing_utask_ends_the_plan_with_its_string_and_severity() {
    let a = appendix_b();
    let plan = a.plan.as_ref().expect("a plan");
    let mut run = Interpreter::new(plan, &[], &[], &registry()).expect("starts");
    run.start();
    let s = run.complete(UTaskOutcome::Failed {
        message: "camera not found".into(),
        severity: Severity::Unrecoverable,
    });
    assert_eq!(
        s,
        Step::Failed {
            message: "camera not found".into(),
            severity: Severity::Unrecoverable,
            node: Some(1)
        }
    );
}

// ------------------------------------------------------------------- plans built for a rule

fn node(id: u32, name: &str, category: &str, params: &[(&str, ParamType, &str)]) -> UTaskNode {
    UTaskNode {
        id,
        name: name.into(),
        category: Some(category.into()),
        priority: None,
        description: None,
        parameters: params
            .iter()
            .map(|(n, ty, v)| Parameter {
                name: n.to_string(),
                ty: *ty,
                value: v.to_string(),
                description: None,
            })
            .collect(),
        return_values: vec![],
        block: None,
    }
}

fn chain(nodes: Vec<UTaskNode>) -> Graph {
    let connections = nodes
        .windows(2)
        .map(|w| Connection {
            from: w[0].id,
            from_pos: 3,
            to: w[1].id,
            to_pos: 1,
        })
        .collect();
    Graph { nodes, connections }
}

fn start(id: u32) -> UTaskNode {
    node(id, "STARTSTATE", "FlowControl", &[])
}

fn fin(id: u32) -> UTaskNode {
    node(id, "FINALSTATE", "FlowControl", &[])
}

fn plan(graph: Graph, work_tasks: Vec<WorkTask>) -> APlan {
    APlan {
        parameters: vec![],
        return_values: vec![],
        block: None,
        graph,
        work_tasks,
    }
}

#[test]
fn a_work_task_runs_its_own_graph_and_comes_back() {
    let w = WorkTask {
        name: "look".into(),
        description: None,
        graph: chain(vec![
            start(0),
            node(1, "ptu_point_random", "ptu", &[]),
            node(2, "take_picture", "ptu", &[]),
            fin(3),
        ]),
    };
    let p = plan(
        chain(vec![
            start(0),
            node(1, "look", "WorkTask", &[]),
            node(2, "sleep", "any", &[("sleepTime", ParamType::Double, "1")]),
            fin(3),
        ]),
        vec![w],
    );
    let mut run = Interpreter::new(&p, &[], &[], &registry()).expect("starts");
    let mut order = vec![kind(&run.start()).to_string()];
    loop {
        let s = run.complete(returns(&[]));
        order.push(kind(&s).to_string());
        if !matches!(s, Step::Run(_)) {
            break;
        }
    }
    assert_eq!(order, ["ptu_point_random", "take_picture", "sleep", "DONE"]);
}

#[test]
fn an_abort_runs_the_cancel_routine_then_ends_aborted() {
    let cancel = WorkTask {
        name: "cancel".into(),
        description: None,
        graph: chain(vec![start(0), node(1, "base_stop", "base", &[]), fin(2)]),
    };
    let p = plan(
        chain(vec![
            start(0),
            node(
                1,
                "goto_pose",
                "base",
                &[("x", ParamType::Double, "1"), ("y", ParamType::Double, "2")],
            ),
            fin(2),
        ]),
        vec![cancel],
    );
    let mut run = Interpreter::new(&p, &[], &[], &registry()).expect("starts");
    assert_eq!(kind(&run.start()), "goto_pose");
    let s = run.abort();
    let Step::Run(call) = &s else { panic!("{s:?}") };
    assert_eq!((call.kind.as_str(), call.cancelling), ("base_stop", true));
    assert_eq!(run.complete(returns(&[])), Step::Aborted);
    // Aborting during the cancel routine ends at once.
    let mut run = Interpreter::new(&p, &[], &[], &registry()).expect("starts");
    run.start();
    run.abort();
    assert_eq!(run.abort(), Step::Aborted);
}

#[test]
fn an_if_that_loops_on_itself_is_stopped() {
    let mut g = chain(vec![
        start(0),
        node(
            1,
            "IF",
            "FlowControl",
            &[("IFINPUT", ParamType::Integer, "1")],
        ),
        fin(2),
    ]);
    g.connections = vec![
        Connection {
            from: 0,
            from_pos: 3,
            to: 1,
            to_pos: 1,
        },
        Connection {
            from: 1,
            from_pos: 3,
            to: 1,
            to_pos: 2,
        },
        Connection {
            from: 1,
            from_pos: 2,
            to: 2,
            to_pos: 1,
        },
    ];
    let mut run = Interpreter::new(&plan(g, vec![]), &[], &[], &registry()).expect("starts");
    let s = run.start();
    assert!(
        matches!(&s, Step::Failed { message, severity: Severity::Unrecoverable, .. } if message.contains("endless loop")),
        "{s:?}"
    );
}

#[test]
fn if_inputs_are_true_when_non_zero_or_non_empty() {
    for (v, t) in [
        ("1", true),
        ("0", false),
        ("0.0", false),
        ("-2", true),
        ("", false),
        ("false", false),
        ("yes", true),
    ] {
        assert_eq!(truthy(v), t, "{v:?}");
    }
}

/// §5.7.2 in the shipped library: `SurveyWithParking.xml` names its pause procedure (the workTask
/// `pause`) and what undoes it (`continue`). Paused at its first uTask, the interpreter runs the
/// pause routine's uTask and then reports it done; continued, the continue routine's; then the
/// plan goes on from where it paused, and a routine never ends the plan.
#[test]
fn s5_7_2_a_plans_pause_and_continue_routines_run_around_its_own_place() {
    let reg = registry();
    let mut loader = Loader::new(Library::new([repo("tasks/library")]), &reg);
    let doc = loader.load_file(&repo("tasks/library/SurveyWithParking.xml"));
    assert!(loader.diagnostics().is_empty(), "{}", loader.diagnostics());
    let Some(Document::Action(a)) = doc.as_deref() else {
        panic!("not an Action")
    };
    let plan = a.plan.as_ref().expect("a plan");
    let mut run = Interpreter::new(plan, &a.parameters, &[], &reg).expect("starts");
    let Step::Run(left) = run.start() else {
        panic!("the first uTask")
    };
    assert_eq!(
        (left.work_task.as_deref(), left.params["pan"].as_str()),
        (None, "0.8")
    );

    let Some(Step::Run(park)) = run.pause() else {
        panic!("the pause routine")
    };
    assert_eq!(park.work_task.as_deref(), Some("pause"));
    assert_eq!(park.params["tilt"], "-0.4");
    assert_eq!(run.routine(), Some(Routine::Pause));
    assert_eq!(run.pause(), None, "pausing already");
    assert_eq!(
        run.complete(returns(&[])),
        Step::RoutineDone {
            routine: Routine::Pause,
            failure: None
        }
    );
    assert_eq!(run.routine(), None);

    let Some(Step::Run(ahead)) = run.resume() else {
        panic!("the continue routine")
    };
    assert_eq!(ahead.work_task.as_deref(), Some("continue"));
    assert!(matches!(
        run.complete(returns(&[])),
        Step::RoutineDone {
            routine: Routine::Continue,
            ..
        }
    ));
    // Back where it paused: the first uTask ends, and the plan goes on to the second.
    let Step::Run(right) = run.complete(returns(&[])) else {
        panic!("the second uTask")
    };
    assert_eq!(right.params["pan"], "-0.8");
    assert!(matches!(run.complete(returns(&[])), Step::Done(_)));
}
