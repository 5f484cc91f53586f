//! The two listings printed in the thesis: the Task of §6.2.1 and the Action of appendix B parse,
//! validate and round-trip; the Task as printed (its `<Target>` never closed) is refused at that line.

use crate::common::{apctl, fixture, library, library_dir, load, round_trip};
use tasks::model::*;

#[test]
fn task_of_section_6_2_1_as_printed_is_refused_at_its_unclosed_target() {
    let file = fixture("task_6_2_1_as_printed.xml");
    let out = apctl(&[
        "validate",
        "-L",
        library_dir().to_str().expect("utf-8 path"),
        file.to_str().expect("utf-8 path"),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        stdout.trim(),
        format!(
            "{}:4:3: <Target> is never closed (found </Task> at 13:1 instead)",
            file.display()
        )
    );
}

#[test]
fn task_of_section_6_2_1_with_its_target_closed_validates() {
    let doc = load(&fixture("task_6_2_1.xml"));
    let Document::Task(task) = &*doc else {
        panic!("not a Task")
    };
    assert_eq!(task.name, "sampleTask");
    assert_eq!(task.id, Some(12345));
    assert_eq!(task.priority, 0.123);
    assert!(!task.permanent && !task.replay);
    assert_eq!(task.targets[0].name.as_deref(), Some("sleeper"));
    assert_eq!(task.targets[0].id, Some(1));
    // `type="Int"` is the thesis's spelling of Integer.
    assert_eq!(task.entries[0].parameters[0].ty, ParamType::Integer);
    assert_eq!(task.entries[0].parameters[0].value, "5");
    let names = |i: usize| task.entries[i].filename.clone().unwrap_or_default();
    assert_eq!(task.tplan().notation(names), "[Sleep.xml, Sleep.xml]");
    assert_eq!(round_trip(&doc), *doc);
}

#[test]
fn action_of_appendix_b_validates_with_every_attribute() {
    let doc = load(&fixture("action_appendix_b.xml"));
    let Document::Action(a) = &*doc else {
        panic!("not an Action")
    };
    assert_eq!(a.name, "Template");
    assert_eq!(a.object, Some(ObjectRef::Id(1)));
    assert_eq!((a.id, a.task_id), (Some(123), Some(123)));
    assert_eq!(a.priority, Some(0.345));
    assert_eq!(a.location.as_deref(), Some(&[0.5, 0.3, 0.4][..]));
    assert_eq!(a.sigma.as_deref(), Some(&[0.1, 0.2, 0.8][..]));
    assert_eq!(a.lambda, Some(0.08));
    assert_eq!(
        a.time,
        Some(TimeEstimate {
            mean: 123.4,
            variance: 40.5
        })
    );
    assert_eq!(a.version.as_deref(), Some("0.1"));

    let [ElOp::Add(start)] = a.el_start.as_slice() else {
        panic!("ELstart is one ADD")
    };
    assert_eq!(
        (start.task_id, start.action_id, start.el_id),
        (None, None, Some(1))
    );
    assert_eq!(
        start.comment.as_deref(),
        Some("IDs will get actions IDs, 0s will be independent")
    );
    let ElSource::Inline(el) = &start.source else {
        panic!("inline ELheader")
    };
    assert_eq!((el.kind.as_str(), el.threshold), ("test_EL.py", Some(0.9)));
    assert_eq!(el.responses[0].command, ResponseCommand::AddAction);
    assert_eq!(el.responses[0].filename.as_deref(), Some("Sleep.xml"));
    assert_eq!(el.responses[0].pool.as_deref(), Some("PS"));
    assert_eq!(el.responses[0].action_id, Some(999));

    let [ElOp::Add(fin), ElOp::Remove(rm)] = a.el_final.as_slice() else {
        panic!("ELfinal is ADD then RM")
    };
    assert_eq!((fin.task_id, fin.action_id), (Some(0), Some(0)));
    assert_eq!(fin.source, ElSource::File("ELtest.xml".into()));
    assert_eq!(rm.el_id, Some(1));

    let plan = a.plan.as_ref().expect("a Plan");
    assert_eq!(plan.parameters.len(), 2);
    assert_eq!(plan.return_values[0].ty, ParamType::Unknown);
    let names: Vec<&str> = plan.graph.nodes.iter().map(|n| n.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "STARTSTATE",
            "PS_uTaskTemplate",
            "PS_uTaskSleep",
            "IF",
            "FINALSTATE"
        ]
    );
    // The IF's two exits: back to the sleep, or on to FINALSTATE.
    assert_eq!(plan.graph.next(4, 3).map(|c| c.to), Some(2));
    assert_eq!(plan.graph.next(4, 2).map(|c| c.to), Some(5));
    assert_eq!(
        plan.graph.node(2).expect("sleep").parameters[0].ty,
        ParamType::Double
    );
    assert_eq!(round_trip(&doc), *doc);
}

#[test]
fn both_listings_validate_through_apctl() {
    let out = apctl(&[
        "validate",
        "-L",
        library_dir().to_str().expect("utf-8 path"),
        fixture("task_6_2_1.xml").to_str().expect("utf-8 path"),
        fixture("action_appendix_b.xml")
            .to_str()
            .expect("utf-8 path"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    assert!(library().dirs().contains(&library_dir()));
}
