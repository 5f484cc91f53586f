//! Writing the model back as XML, in the same format it is read from (§6.2.1: the pool saves and
//! resumes its state in it). Absent optional values are left out, never written empty.

use crate::model::*;
use crate::raw::*;

fn val(s: impl Into<String>) -> Option<Val> {
    Some(Val::new(s))
}

fn opt(s: &Option<String>) -> Option<Val> {
    s.as_ref().map(|s| Val::new(s.clone()))
}

fn num(x: f64) -> String {
    // `{}` prints the shortest text that reads back as the same f64.
    format!("{x}")
}

fn nums(xs: &[f64]) -> String {
    xs.iter().map(|x| num(*x)).collect::<Vec<_>>().join(", ")
}

fn flag(b: bool) -> Option<Val> {
    val(if b { "1" } else { "0" })
}

fn id(v: Option<u64>) -> Option<Val> {
    v.map(|v| Val::new(v.to_string()))
}

fn object(o: &Option<ObjectRef>) -> Option<Val> {
    o.as_ref().map(|o| Val::new(o.to_string()))
}

fn parameter(p: &Parameter) -> RawParameter {
    RawParameter {
        ty: val(p.ty.as_str()),
        value: val(p.value.clone()),
        name: val(p.name.clone()),
        description: opt(&p.description),
        ..Default::default()
    }
}

fn parameters(ps: &[Parameter]) -> Vec<RawParameter> {
    ps.iter().map(parameter).collect()
}

pub fn task_to_raw(t: &Task) -> RawTask {
    RawTask {
        name: val(t.name.clone()),
        id: id(t.id),
        priority: val(num(t.priority)),
        permanent: flag(t.permanent),
        replay: flag(t.replay),
        description: opt(&t.description),
        targets: t
            .targets
            .iter()
            .map(|x| RawTarget {
                id: id(x.id),
                name: opt(&x.name),
                description: opt(&x.description),
                ..Default::default()
            })
            .collect(),
        actions: t
            .entries
            .iter()
            .map(|e| RawTaskAction {
                filename: val(e.filename.clone().unwrap_or_default()),
                order: val(e.order.to_string()),
                wall: flag(e.wall),
                last: flag(e.last),
                parameters: parameters(&e.parameters),
                ..Default::default()
            })
            .collect(),
        ..Default::default()
    }
}

pub fn action_to_raw(a: &Action) -> RawAction {
    RawAction {
        name: val(a.name.clone()),
        object_id: object(&a.object),
        id: id(a.id),
        task_id: id(a.task_id),
        priority: a.priority.map(|p| Val::new(num(p))),
        location: a.location.as_ref().map(|l| Val::new(nums(l))),
        sigma: a.sigma.as_ref().map(|s| Val::new(nums(s))),
        place: a.place.as_ref().map(|p| Val::new(p.join(", "))),
        lambda: a.lambda.map(|l| Val::new(num(l))),
        time: a.time.map(|t| Val::new(nums(&[t.mean, t.variance]))),
        description: opt(&a.description),
        version: opt(&a.version),
        placeholder: a.placeholder.then(|| Val::new("1")),
        parameters: parameters(&a.parameters),
        el_start: el_ops(&a.el_start),
        el_final: el_ops(&a.el_final),
        remote: a.remote.as_ref().map(|r| RawRemote {
            pool: val(r.pool.clone()),
            filename: val(r.filename.clone()),
            mode: val(r.mode.as_str()),
            ..Default::default()
        }),
        plan: a.plan.as_ref().map(plan_to_raw),
        ..Default::default()
    }
}

fn el_ops(ops: &[ElOp]) -> Option<RawElOps> {
    if ops.is_empty() {
        return None;
    }
    Some(RawElOps {
        ops: ops
            .iter()
            .map(|op| match op {
                ElOp::Add(a) => {
                    let (filename, header) = match &a.source {
                        ElSource::File(f) => (val(f.clone()), None),
                        ElSource::Inline(def) => (None, Some(el_to_raw(def))),
                    };
                    RawElOp::Add(RawElAdd {
                        task_id: id(a.task_id),
                        action_id: id(a.action_id),
                        el_id: id(a.el_id),
                        filename,
                        comment: opt(&a.comment),
                        header,
                        ..Default::default()
                    })
                }
                ElOp::Remove(r) => RawElOp::Rm(RawElRm {
                    task_id: id(r.task_id),
                    action_id: id(r.action_id),
                    el_id: id(r.el_id),
                    comment: opt(&r.comment),
                    ..Default::default()
                }),
            })
            .collect(),
        ..Default::default()
    })
}

pub fn el_to_raw(e: &ElDef) -> RawElHeader {
    RawElHeader {
        name: opt(&e.name),
        threshold: e.threshold.map(|t| Val::new(num(t))),
        object_id: object(&e.object),
        exe_filename: val(e.kind.clone()),
        description: opt(&e.description),
        frequency: e.frequency.map(|f| Val::new(num(f))),
        responses: e
            .responses
            .iter()
            .map(|r| RawResponse {
                command: val(r.command.as_str()),
                filename: opt(&r.filename),
                pool: opt(&r.pool),
                action_id: id(r.action_id),
                task_id: id(r.task_id),
                el_id: id(r.el_id),
                comment: opt(&r.comment),
                severity: r.severity.map(|s| Val::new(s.as_str())),
                ..Default::default()
            })
            .collect(),
        ..Default::default()
    }
}

fn block(b: &Block) -> RawBlock {
    RawBlock {
        ui_block_type: opt(&b.ui_block_type),
        ui_pos_x: opt(&b.ui_pos_x),
        ui_pos_y: opt(&b.ui_pos_y),
        init_text: opt(&b.init_text),
        exe_text: opt(&b.exe_text),
        end_text: opt(&b.end_text),
        error_text: opt(&b.error_text),
        ..Default::default()
    }
}

fn nodes(g: &Graph) -> Vec<RawSingleTask> {
    g.nodes
        .iter()
        .map(|n| RawSingleTask {
            name: val(n.name.clone()),
            category: opt(&n.category),
            id: val(n.id.to_string()),
            priority: opt(&n.priority),
            description: opt(&n.description),
            parameters: parameters(&n.parameters),
            return_values: parameters(&n.return_values),
            block: n.block.as_ref().map(block),
            ..Default::default()
        })
        .collect()
}

fn connections(g: &Graph) -> Option<RawConnections> {
    if g.connections.is_empty() {
        return None;
    }
    Some(RawConnections {
        connects: g
            .connections
            .iter()
            .map(|c| RawConnect {
                from: val(c.from.to_string()),
                from_pos: val(c.from_pos.to_string()),
                to: val(c.to.to_string()),
                to_pos: val(c.to_pos.to_string()),
                ..Default::default()
            })
            .collect(),
        ..Default::default()
    })
}

fn plan_to_raw(p: &APlan) -> RawPlan {
    RawPlan {
        parameters: parameters(&p.parameters),
        return_values: parameters(&p.return_values),
        block: p.block.as_ref().map(block),
        nodes: nodes(&p.graph),
        connections: connections(&p.graph),
        work_tasks: (!p.work_tasks.is_empty()).then(|| RawWorkTasks {
            work_tasks: p
                .work_tasks
                .iter()
                .map(|w| RawWorkTask {
                    name: val(w.name.clone()),
                    description: opt(&w.description),
                    nodes: nodes(&w.graph),
                    connections: connections(&w.graph),
                    ..Default::default()
                })
                .collect(),
            ..Default::default()
        }),
        ..Default::default()
    }
}

pub fn document_to_raw(d: &Document) -> RawDocument {
    match d {
        Document::Task(t) => RawDocument::Task(task_to_raw(t)),
        Document::Action(a) => RawDocument::Action(action_to_raw(a)),
        Document::El(e) => RawDocument::El(el_to_raw(e)),
    }
}

/// The document as XML text.
pub fn to_xml(d: &Document) -> Result<String, quick_xml::SeError> {
    document_to_raw(d).to_xml()
}
