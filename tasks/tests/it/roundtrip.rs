//! A model written and read again is equal: a property over generated Tasks, Actions and ELs with
//! absent optional values, empty strings, markup characters and unicode (§6.2.1: the pool saves and
//! resumes its state in the same format).

use std::path::Path;
use std::rc::Rc;

use proptest::prelude::*;
use tasks::build::{Checker, Resolve, build_document};
use tasks::library::LibraryRefError;
use tasks::model::*;
use tasks::raw::{RawCx, RawDocument};
use tasks::registry::{ElKindSpec, ParamSpec, Registry, UTaskSpec};
use tasks::xml::{Limits, parse};
use tasks::{Diagnostics, write};

/// Every reference exists but is not followed: this property is about one file.
struct AnyFile;

impl Resolve for AnyFile {
    fn resolve(&mut self, _: &str) -> Result<Option<Rc<Document>>, LibraryRefError> {
        Ok(None)
    }
}

const PARAMS: &[ParamSpec] = &[
    ParamSpec::optional("p_int", ParamType::Integer, ""),
    ParamSpec::optional("p_dbl", ParamType::Double, ""),
    ParamSpec::optional("p_str", ParamType::String, ""),
    ParamSpec::optional("p_unk", ParamType::Unknown, ""),
];

const RETURNS: &[ParamSpec] = &[ParamSpec::optional("r_int", ParamType::Integer, "")];

fn registry() -> Registry {
    let mut reg = Registry::new();
    reg.register_utask(UTaskSpec {
        name: "u_any",
        resource: "any",
        description: "",
        params: PARAMS,
        returns: RETURNS,
    });
    reg.register_el_kind(ElKindSpec {
        name: "el_any",
        description: "",
        needs_object: false,
    });
    reg
}

fn read_back(doc: &Document) -> Result<Document, String> {
    let xml = write::to_xml(doc).map_err(|e| e.to_string())?;
    let root = parse(xml.as_bytes(), &Limits::DEFAULT).map_err(|e| format!("{e}\n{xml}"))?;
    let mut diags = Diagnostics::new();
    let file = Path::new("gen.xml");
    let raw = RawDocument::from_root(
        &root,
        &mut RawCx {
            file,
            diags: &mut diags,
        },
    );
    let registry = registry();
    let built = raw.and_then(|raw| {
        build_document(
            &raw,
            &mut Checker {
                file,
                diags: &mut diags,
                registry: &registry,
                resolver: &mut AnyFile,
            },
        )
    });
    built.ok_or_else(|| format!("{diags}\n{xml}"))
}

// ------------------------------------------------------------------------------- generators

/// Any text XML 1.0 can carry, markup characters and line breaks included.
fn text() -> impl Strategy<Value = String> {
    prop_oneof![
        Just(String::new()),
        "[a-zA-Z0-9 _.,-]{1,10}",
        "[<>&\"' \t\n\r]{1,6}",
        "[\\PC<>&\"'\n]{0,12}",
        "[äöüÅ€∧∨→ 漢字😀]{1,6}",
    ]
}

fn opt_text() -> impl Strategy<Value = Option<String>> {
    prop::option::of(text())
}

fn ident() -> impl Strategy<Value = String> {
    "[a-zA-Z_][a-zA-Z0-9_]{0,8}"
}

fn number() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(0.0),
        -1e6f64..1e6,
        prop::num::f64::NORMAL,
        prop::num::f64::SUBNORMAL
    ]
}

/// Priorities inside their range (`tasks::model::PRIORITY_MIN..=PRIORITY_MAX`), ends included.
fn priority() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(0.0),
        Just(tasks::model::PRIORITY_MIN),
        Just(tasks::model::PRIORITY_MAX),
        tasks::model::PRIORITY_MIN..=tasks::model::PRIORITY_MAX,
        prop::num::f64::SUBNORMAL
    ]
}

fn unit() -> impl Strategy<Value = f64> {
    0.0f64..=1.0
}

fn nonneg() -> impl Strategy<Value = f64> {
    prop_oneof![Just(0.0), 0.0f64..1e9]
}

fn param_type() -> impl Strategy<Value = ParamType> {
    prop_oneof![
        Just(ParamType::Integer),
        Just(ParamType::Double),
        Just(ParamType::String),
        Just(ParamType::Unknown),
    ]
}

fn literal(ty: ParamType) -> BoxedStrategy<String> {
    match ty {
        ParamType::Integer => any::<i64>().prop_map(|v| v.to_string()).boxed(),
        ParamType::Double => number().prop_map(|v| format!("{v}")).boxed(),
        // Never `var_…`, so a literal is never mistaken for a plan variable.
        ParamType::String | ParamType::Unknown => text()
            .prop_filter("not a variable name", |s| !s.starts_with("var_"))
            .boxed(),
    }
}

fn parameter(name: String, ty: ParamType) -> impl Strategy<Value = Parameter> {
    (literal(ty), opt_text()).prop_map(move |(value, description)| Parameter {
        name: name.clone(),
        ty,
        value,
        description,
    })
}

/// Parameters with unique names `prefix0`, `prefix1`, …
fn parameters(prefix: &'static str, max: usize) -> impl Strategy<Value = Vec<Parameter>> {
    prop::collection::vec(param_type(), 0..=max).prop_flat_map(move |types| {
        types
            .into_iter()
            .enumerate()
            .map(|(i, ty)| parameter(format!("{prefix}{i}"), ty))
            .collect::<Vec<_>>()
    })
}

fn object_ref() -> impl Strategy<Value = Option<ObjectRef>> {
    prop::option::of(prop_oneof![
        any::<u64>().prop_map(ObjectRef::Id),
        ident().prop_map(ObjectRef::Target),
    ])
}

fn file_ref() -> impl Strategy<Value = String> {
    "[a-zA-Z][a-zA-Z0-9_]{0,8}(/[a-z]{1,4})?\\.xml"
}

fn block() -> impl Strategy<Value = Option<Block>> {
    prop::option::of(
        (
            opt_text(),
            opt_text(),
            opt_text(),
            opt_text(),
            opt_text(),
            opt_text(),
            opt_text(),
        )
            .prop_map(|(a, b, c, d, e, f, g)| Block {
                ui_block_type: a,
                ui_pos_x: b,
                ui_pos_y: c,
                init_text: d,
                exe_text: e,
                end_text: f,
                error_text: g,
            }),
    )
}

fn flow(id: u32, name: &str) -> UTaskNode {
    UTaskNode {
        id,
        name: name.into(),
        category: Some("FlowControl".into()),
        priority: None,
        description: None,
        parameters: vec![],
        return_values: vec![],
        block: None,
    }
}

/// A uTask node with literal arguments for some of `u_any`'s parameters.
fn utask(id: u32) -> BoxedStrategy<UTaskNode> {
    (
        prop::sample::subsequence(PARAMS.to_vec(), 0..=PARAMS.len()),
        opt_text(),
        opt_text(),
        block(),
        any::<bool>(),
    )
        .prop_flat_map(move |(specs, priority, description, block, ret)| {
            let params: Vec<_> = specs
                .iter()
                .map(|s| parameter(s.name.to_string(), s.ty))
                .collect();
            (params, Just((priority, description, block, ret)))
        })
        .prop_map(
            move |(parameters, (priority, description, block, ret))| UTaskNode {
                id,
                name: "u_any".into(),
                category: Some("any".into()),
                priority,
                description,
                parameters,
                return_values: if ret {
                    vec![Parameter {
                        name: "r_int".into(),
                        ty: ParamType::Integer,
                        value: "var_ret".into(),
                        description: None,
                    }]
                } else {
                    vec![]
                },
                block,
            },
        )
        .boxed()
}

/// START → n uTasks (→ IF looping back) → FINAL, ids offset by `base`.
fn graph(base: u32) -> BoxedStrategy<Graph> {
    (1usize..4, any::<bool>())
        .prop_flat_map(move |(n, with_if)| {
            let nodes: Vec<_> = (0..n).map(|i| utask(base + 1 + i as u32)).collect();
            (nodes, Just(with_if)).prop_map(move |(mut middle, with_if)| {
                let start = base;
                let fin = base + 10;
                let mut nodes = vec![flow(start, "STARTSTATE")];
                let mut connections = Vec::new();
                let mut prev = start;
                for node in &middle {
                    connections.push(Connection {
                        from: prev,
                        from_pos: 3,
                        to: node.id,
                        to_pos: 1,
                    });
                    prev = node.id;
                }
                if with_if {
                    let iff = base + 9;
                    let mut node = flow(iff, "IF");
                    node.parameters.push(Parameter {
                        name: "IFINPUT".into(),
                        ty: ParamType::Integer,
                        value: "var_ret".into(),
                        description: None,
                    });
                    middle.push(node);
                    connections.push(Connection {
                        from: prev,
                        from_pos: 3,
                        to: iff,
                        to_pos: 1,
                    });
                    connections.push(Connection {
                        from: iff,
                        from_pos: 3,
                        to: base + 1,
                        to_pos: 2,
                    });
                    connections.push(Connection {
                        from: iff,
                        from_pos: 2,
                        to: fin,
                        to_pos: 1,
                    });
                } else {
                    connections.push(Connection {
                        from: prev,
                        from_pos: 3,
                        to: fin,
                        to_pos: 1,
                    });
                }
                nodes.extend(middle);
                nodes.push(flow(fin, "FINALSTATE"));
                Graph { nodes, connections }
            })
        })
        .boxed()
}

fn aplan() -> BoxedStrategy<APlan> {
    (
        parameters("var_p", 3),
        block(),
        graph(0),
        prop::option::of((opt_text(), graph(100))),
    )
        .prop_map(|(mut parameters, block, graph, work)| {
            parameters.push(Parameter {
                name: "var_ret".into(),
                ty: ParamType::Integer,
                value: "1".into(),
                description: None,
            });
            APlan {
                parameters,
                return_values: vec![Parameter {
                    name: "RETURNVALUE0".into(),
                    ty: ParamType::Unknown,
                    value: String::new(),
                    description: Some(String::new()),
                }],
                block,
                graph,
                work_tasks: work
                    .map(|(description, graph)| WorkTask {
                        name: "cancel".into(),
                        description,
                        graph,
                    })
                    .into_iter()
                    .collect(),
            }
        })
        .boxed()
}

fn ids() -> impl Strategy<Value = (Option<u64>, Option<u64>, Option<u64>)> {
    (
        prop::option::of(any::<u64>()),
        prop::option::of(any::<u64>()),
        prop::option::of(any::<u64>()),
    )
}

fn response() -> impl Strategy<Value = Response> {
    (
        prop::sample::select(ResponseCommand::ALL.to_vec()),
        file_ref(),
        prop::option::of(ident()),
        ids(),
        opt_text(),
    )
        .prop_map(|(command, file, pool, (a, t, e), comment)| Response {
            command,
            filename: command.adds().map(|_| file),
            pool,
            action_id: a,
            task_id: t,
            el_id: e,
            severity: (command == ResponseCommand::Error).then(|| {
                if e.is_some_and(|e| e % 2 == 0) {
                    ErrorSeverity::Serious
                } else {
                    ErrorSeverity::Recoverable
                }
            }),
            comment,
        })
}

fn el_def() -> BoxedStrategy<ElDef> {
    (
        opt_text(),
        prop::option::of(number()),
        object_ref(),
        opt_text(),
        prop::option::of(0.001f64..1000.0),
        prop::collection::vec(response(), 0..4),
    )
        .prop_map(
            |(name, threshold, object, description, frequency, responses)| ElDef {
                name,
                kind: "el_any".into(),
                threshold,
                object,
                description,
                frequency,
                responses,
            },
        )
        .boxed()
}

fn el_ops() -> BoxedStrategy<Vec<ElOp>> {
    prop::collection::vec(
        prop_oneof![
            (
                ids(),
                opt_text(),
                prop_oneof![
                    file_ref().prop_map(ElSource::File),
                    el_def().prop_map(ElSource::Inline),
                ]
            )
                .prop_map(|((t, a, e), comment, source)| ElOp::Add(ElAdd {
                    task_id: t,
                    action_id: a,
                    el_id: e,
                    comment,
                    source,
                })),
            (ids(), any::<u64>(), opt_text()).prop_map(|((t, a, _), e, comment)| ElOp::Remove(
                ElRemove {
                    task_id: t,
                    action_id: a,
                    el_id: Some(e),
                    comment,
                }
            )),
        ],
        0..4,
    )
    .boxed()
}

fn action() -> impl Strategy<Value = Action> {
    let location = (1usize..7).prop_flat_map(|n| {
        (
            prop::collection::vec(number(), n),
            prop::option::of(prop::collection::vec(nonneg(), n)),
        )
    });
    let remote = prop::option::of(
        (
            ident(),
            file_ref(),
            prop::sample::select(vec![
                RemoteMode::Unmonitored,
                RemoteMode::Monitored,
                RemoteMode::Mutual,
            ]),
        )
            .prop_map(|(pool, filename, mode)| RemoteSpec {
                pool,
                filename,
                mode,
            }),
    );
    (
        (text(), object_ref(), ids(), prop::option::of(priority())),
        (
            prop::option::of(location),
            prop::option::of(unit()),
            prop::option::of((nonneg(), nonneg())),
            opt_text(),
            opt_text(),
        ),
        (el_ops(), el_ops(), remote, prop::option::of(aplan())),
    )
        .prop_map(
            |(
                (name, object, (id, task_id, _), priority),
                (location, lambda, time, description, version),
                (el_start, el_final, remote, plan),
            )| {
                let (location, sigma) = match location {
                    Some((l, s)) => (Some(l), s),
                    None => (None, None),
                };
                // Action-level values override plan variables: give each one the plan has.
                let parameters = plan
                    .as_ref()
                    .map(|p: &APlan| {
                        p.parameters
                            .iter()
                            .filter(|v| v.name.starts_with("var_p"))
                            .cloned()
                            .collect()
                    })
                    .unwrap_or_default();
                // A place (§7.2.1) only where no object is: names, or any place.
                let place = match (object.is_none(), id.map(|i| i % 3)) {
                    (true, Some(1)) => Some(vec!["desk".to_string(), "door 2".to_string()]),
                    (true, Some(2)) => Some(vec![Action::ANY_PLACE.to_string()]),
                    _ => None,
                };
                Action {
                    name,
                    object,
                    id,
                    task_id,
                    priority,
                    location,
                    sigma,
                    place,
                    lambda,
                    time: time.map(|(mean, variance)| TimeEstimate { mean, variance }),
                    description,
                    version,
                    placeholder: plan.is_none() && id.is_some_and(|i| i % 2 == 0),
                    parameters,
                    el_start,
                    el_final,
                    remote,
                    plan,
                }
            },
        )
}

fn task() -> impl Strategy<Value = Task> {
    let target = (prop::option::of(any::<u64>()), opt_text())
        .prop_map(|(id, description)| (id, description));
    let entry = (
        prop::option::of(file_ref()),
        0u32..20,
        any::<bool>(),
        parameters("var_t", 2),
    );
    (
        (
            text(),
            prop::option::of(any::<u64>()),
            priority(),
            0u8..3,
            opt_text(),
        ),
        prop::collection::vec(target, 0..3),
        (
            file_ref(),
            prop::collection::vec(entry, 0..6),
            any::<bool>(),
        ),
    )
        .prop_map(
            |((name, id, priority, episodic, description), targets, (first, entries, end))| {
                let targets = targets
                    .into_iter()
                    .enumerate()
                    .map(|(i, (id, description))| Target {
                        id,
                        name: Some(format!("t{i}")),
                        description,
                    })
                    .collect();
                let mut list = vec![TaskEntry {
                    filename: Some(first),
                    order: 0,
                    wall: false,
                    last: false,
                    parameters: vec![],
                }];
                for (filename, order, wall, parameters) in entries {
                    let does_something = filename.is_some() || wall;
                    list.push(TaskEntry {
                        parameters: if filename.is_some() {
                            parameters
                        } else {
                            vec![]
                        },
                        filename,
                        order,
                        wall: wall || !does_something,
                        last: false,
                    });
                }
                if end {
                    list.push(TaskEntry {
                        filename: None,
                        order: 20,
                        wall: false,
                        last: true,
                        parameters: vec![],
                    });
                }
                Task {
                    name,
                    id,
                    priority,
                    permanent: episodic == 1,
                    replay: episodic == 2,
                    description,
                    targets,
                    entries: list,
                }
            },
        )
}

/// Runs the property on a thread with a large stack: the generated values nest deeply and a
/// debug build's frames outgrow the test harness's default 2 MiB.
fn check<T: std::fmt::Debug + 'static, S: Strategy<Value = T> + 'static>(
    strategy: fn() -> S,
    wrap: fn(T) -> Document,
) {
    let worker = std::thread::Builder::new()
        .stack_size(64 << 20)
        .spawn(move || {
            let mut runner =
                proptest::test_runner::TestRunner::new(ProptestConfig::with_cases(256));
            runner
                .run(&strategy(), |value| {
                    let doc = wrap(value);
                    prop_assert_eq!(read_back(&doc).map_err(TestCaseError::fail)?, doc);
                    Ok(())
                })
                .map_err(|e| e.to_string())
        })
        .expect("spawn the property thread");
    if let Err(e) = worker.join().expect("property thread panicked") {
        panic!("{e}");
    }
}

#[test]
fn task_written_and_read_again_is_equal() {
    check(task, Document::Task);
}

#[test]
fn action_written_and_read_again_is_equal() {
    check(action, Document::Action);
}

#[test]
fn el_written_and_read_again_is_equal() {
    check(el_def, Document::El);
}
