//! The second input stage: raw types → the validated model, reporting *every* problem with its
//! position (docs/rules.md, "Bad input and security").
//!
//! Checks: attribute values of the right form; uTask and EL kinds known to the [`Registry`]; aPlan
//! graphs whose connections name existing ids, with one STARTSTATE, one FINALSTATE, a path between
//! them and both exits on every IF; parameter values that fit their types, references to plan
//! variables that exist; file references that stay in the library and name a file of the right
//! kind; Task parameters that override something the Action has; Targets the Actions use.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::path::Path;
use std::rc::Rc;

use crate::diag::{Diagnostics, Pos};
use crate::library::LibraryRefError;
use crate::model::*;
use crate::raw::*;
use crate::registry::{self, Registry};

/// Resolves file references for cross-file checks.
pub trait Resolve {
    /// The document a reference names: `Ok(None)` when the file exists but cannot be used for
    /// checks (it is invalid — its own problems are reported against it — or too deep to follow).
    fn resolve(&mut self, reference: &str) -> Result<Option<Rc<Document>>, LibraryRefError>;
}

/// What validation of one file needs.
pub struct Checker<'a> {
    pub file: &'a Path,
    pub diags: &'a mut Diagnostics,
    pub registry: &'a Registry,
    pub resolver: &'a mut dyn Resolve,
}

impl std::fmt::Debug for Checker<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Checker").field("file", &self.file).finish()
    }
}

/// Builds the model of a raw document; `None` when any problem was found.
pub fn build_document(raw: &RawDocument, cx: &mut Checker<'_>) -> Option<Document> {
    let before = cx.diags.len();
    let doc = match raw {
        RawDocument::Task(t) => Document::Task(build_task(t, cx)),
        RawDocument::Action(a) => Document::Action(build_action(a, cx)),
        RawDocument::El(e) => Document::El(build_el(e, cx)),
    };
    (cx.diags.len() == before).then_some(doc)
}

impl Checker<'_> {
    fn err(&mut self, pos: Pos, message: impl Into<String>) {
        self.diags.push(self.file, pos, message);
    }

    fn required(&mut self, v: &Option<Val>, el: At, el_name: &str, attr: &str) -> Option<String> {
        match v {
            Some(v) => Some(v.text.clone()),
            None => {
                self.err(el.0, format!("<{el_name}> needs attribute `{attr}`"));
                None
            }
        }
    }

    fn u64_opt(&mut self, v: &Option<Val>, attr: &str) -> Option<u64> {
        let v = v.as_ref()?;
        let t = v.text.trim();
        if t.is_empty() {
            return None;
        }
        match t.parse::<u64>() {
            Ok(n) => Some(n),
            Err(_) => {
                self.err(
                    v.pos(),
                    format!(
                        "`{attr}` must be a whole number ≥ 0 or empty, not `{}`",
                        v.text
                    ),
                );
                None
            }
        }
    }

    fn u32_req(&mut self, v: &Option<Val>, el: At, el_name: &str, attr: &str) -> Option<u32> {
        let text = self.required(v, el, el_name, attr)?;
        match text.trim().parse::<u32>() {
            Ok(n) => Some(n),
            Err(_) => {
                let pos = v.as_ref().map_or(el.0, Val::pos);
                self.err(
                    pos,
                    format!("`{attr}` must be a whole number ≥ 0, not `{text}`"),
                );
                None
            }
        }
    }

    fn f64_opt(&mut self, v: &Option<Val>, attr: &str) -> Option<f64> {
        let v = v.as_ref()?;
        let t = v.text.trim();
        if t.is_empty() {
            return None;
        }
        match t.parse::<f64>() {
            Ok(x) if x.is_finite() => Some(x),
            _ => {
                self.err(
                    v.pos(),
                    format!(
                        "`{attr}` must be a finite number or empty, not `{}`",
                        v.text
                    ),
                );
                None
            }
        }
    }

    /// A `priority` attribute: a finite number inside [`crate::model::PRIORITY_MIN`] ..=
    /// [`crate::model::PRIORITY_MAX`], or empty.
    fn priority_opt(&mut self, v: &Option<Val>) -> Option<f64> {
        let p = self.f64_opt(v, "priority")?;
        let Some(why) = crate::model::priority_problem(p) else {
            return Some(p);
        };
        if let Some(v) = v {
            self.err(v.pos(), format!("`priority`: {why}"));
        }
        None
    }

    fn bool_opt(&mut self, v: &Option<Val>, attr: &str) -> bool {
        let Some(v) = v else { return false };
        match v.text.trim() {
            "" | "0" | "false" => false,
            "1" | "true" => true,
            other => {
                self.err(v.pos(), format!("`{attr}` must be 0 or 1, not `{other}`"));
                false
            }
        }
    }

    fn numbers(&mut self, v: &Option<Val>, attr: &str) -> Option<Vec<f64>> {
        let v = v.as_ref()?;
        if v.text.trim().is_empty() {
            return None;
        }
        let mut out = Vec::new();
        for part in v.text.split(|c: char| c == ',' || c.is_whitespace()) {
            if part.is_empty() {
                continue;
            }
            match part.parse::<f64>() {
                Ok(x) if x.is_finite() => out.push(x),
                _ => {
                    self.err(
                        v.pos(),
                        format!(
                            "`{attr}` must be numbers separated by commas, `{part}` is not a number"
                        ),
                    );
                    return None;
                }
            }
        }
        Some(out)
    }

    fn object_ref(&mut self, v: &Option<Val>, attr: &str) -> Option<ObjectRef> {
        let v = v.as_ref()?;
        let t = v.text.trim();
        if t.is_empty() {
            return None;
        }
        if let Ok(id) = t.parse::<u64>() {
            return Some(ObjectRef::Id(id));
        }
        if is_identifier(t) {
            return Some(ObjectRef::Target(t.to_string()));
        }
        self.err(
            v.pos(),
            format!("`{attr}` must be an object id or the name of a Target, not `{t}`"),
        );
        None
    }

    /// Checks a file reference; returns it, and the document when it resolves to a usable one.
    fn file_ref(
        &mut self,
        v: &Val,
        attr: &str,
        expect_root: Option<&str>,
    ) -> (String, Option<Rc<Document>>) {
        let reference = v.text.clone();
        match self.resolver.resolve(&reference) {
            Ok(Some(doc)) => {
                if let Some(root) = expect_root
                    && doc.root() != root
                {
                    self.err(
                        v.pos(),
                        format!(
                            "`{attr}` names `{reference}`, whose root is <{}>, but <{root}> is needed here",
                            doc.root()
                        ),
                    );
                    return (reference, None);
                }
                (reference, Some(doc))
            }
            Ok(None) => (reference, None),
            Err(e) => {
                self.err(v.pos(), e.to_string());
                (reference, None)
            }
        }
    }
}

fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    chars.next().is_some_and(|c| c.is_alphabetic() || c == '_')
        && chars.all(|c| c.is_alphanumeric() || c == '_' || c == '-' || c == '.')
}

fn text(v: &Option<Val>) -> Option<String> {
    v.as_ref().map(|v| v.text.clone())
}

// ---------------------------------------------------------------------------------------------

fn build_parameter(raw: &RawParameter, tag: &str, cx: &mut Checker<'_>) -> Option<Parameter> {
    let name = cx.required(&raw.name, raw.at, tag, "name");
    let ty = match &raw.ty {
        None => {
            cx.err(raw.at.0, format!("<{tag}> needs attribute `type`"));
            None
        }
        Some(v) => {
            let ty = ParamType::parse(v.text.trim());
            if ty.is_none() {
                cx.err(
                    v.pos(),
                    format!(
                        "unknown type `{}` (Integer, Int, Double, Float, String or Unknown)",
                        v.text
                    ),
                );
            }
            ty
        }
    };
    let name = name?;
    if name.trim().is_empty() {
        cx.err(raw.at.0, format!("<{tag}> has an empty name"));
    }
    Some(Parameter {
        name,
        ty: ty?,
        value: text(&raw.value).unwrap_or_default(),
        description: text(&raw.description),
    })
}

fn build_parameters(raws: &[RawParameter], tag: &str, cx: &mut Checker<'_>) -> Vec<Parameter> {
    let mut seen = BTreeSet::new();
    let mut out = Vec::new();
    for raw in raws {
        if let Some(p) = build_parameter(raw, tag, cx) {
            if !seen.insert(p.name.clone()) {
                cx.err(raw.at.0, format!("{tag} `{}` is given twice", p.name));
            }
            out.push(p);
        }
    }
    out
}

/// A literal must fit its declared type.
fn check_literal(p: &Parameter, at: Pos, cx: &mut Checker<'_>) {
    if !p.ty.fits(&p.value) {
        cx.err(
            at,
            format!(
                "value `{}` of `{}` is not of type {}",
                p.value, p.name, p.ty
            ),
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Task

fn build_task(raw: &RawTask, cx: &mut Checker<'_>) -> Task {
    let name = cx
        .required(&raw.name, raw.at, "Task", "name")
        .unwrap_or_default();
    let id = cx.u64_opt(&raw.id, "id");
    let priority = cx.priority_opt(&raw.priority).unwrap_or(0.0);
    let permanent = cx.bool_opt(&raw.permanent, "permanent");
    let replay = cx.bool_opt(&raw.replay, "replay");
    if permanent && replay {
        cx.err(raw.at.0, "a Task is permanent or replayed, not both");
    }
    let mut targets = Vec::new();
    let mut target_names = BTreeSet::new();
    for t in &raw.targets {
        let tid = cx.u64_opt(&t.id, "id");
        let tname = text(&t.name);
        if tid.is_none() && tname.is_none() {
            cx.err(t.at.0, "a <Target> without an `id` needs a `name` to give the id by when the Task is added");
        }
        if let Some(n) = &tname {
            if !is_identifier(n) {
                cx.err(t.at.0, format!("Target name `{n}` must be an identifier"));
            } else if !target_names.insert(n.clone()) {
                cx.err(t.at.0, format!("Target `{n}` is declared twice"));
            }
        }
        targets.push(Target {
            id: tid,
            name: tname,
            description: text(&t.description),
        });
    }
    let mut entries = Vec::new();
    for e in &raw.actions {
        if let Some(entry) = build_task_entry(e, &target_names, cx) {
            entries.push((entry, e.at.0));
        }
    }
    let (_, issues) = TPlan::compile(&entries.iter().map(|(e, _)| e.clone()).collect::<Vec<_>>());
    for issue in issues {
        match issue {
            TPlanIssue::Empty => cx.err(raw.at.0, "the Task has no Action to run"),
            TPlanIssue::AfterLast { entry, last_order } => cx.err(
                entries[entry].1,
                format!(
                    "this entry (order {}) comes after the last entry (order {last_order}) and never runs",
                    entries[entry].0.order
                ),
            ),
        }
    }
    Task {
        name,
        id,
        priority,
        permanent,
        replay,
        description: text(&raw.description),
        targets,
        entries: entries.into_iter().map(|(e, _)| e).collect(),
    }
}

fn build_task_entry(
    raw: &RawTaskAction,
    targets: &BTreeSet<String>,
    cx: &mut Checker<'_>,
) -> Option<TaskEntry> {
    let order = cx.u32_req(&raw.order, raw.at, "Action", "order");
    let wall = cx.bool_opt(&raw.wall, "wall");
    let last = cx.bool_opt(&raw.last, "last");
    let parameters = build_parameters(&raw.parameters, "Parameter", cx);
    let mut filename = None;
    match raw.filename.as_ref().filter(|v| !v.text.is_empty()) {
        Some(v) => {
            let (reference, doc) = cx.file_ref(v, "filename", Some("Action"));
            if let Some(doc) = doc
                && let Document::Action(action) = &*doc
            {
                check_overrides(&parameters, &raw.parameters, action, &reference, cx);
                check_targets_used(action, targets, &reference, v.pos(), cx);
            }
            filename = Some(reference);
        }
        None => {
            if !wall && !last {
                cx.err(
                    raw.at.0,
                    "an <Action> line without a filename must set wall or last, or it does nothing",
                );
            }
            if !parameters.is_empty() {
                cx.err(
                    raw.at.0,
                    "parameters on a line without an Action file apply to nothing",
                );
            }
        }
    }
    Some(TaskEntry {
        filename,
        order: order?,
        wall,
        last,
        parameters,
    })
}

/// Task parameters override the Action's values: each must name one and fit its type.
fn check_overrides(
    params: &[Parameter],
    raws: &[RawParameter],
    action: &Action,
    reference: &str,
    cx: &mut Checker<'_>,
) {
    for (p, raw) in params.iter().zip(raws) {
        let declared = action
            .parameters
            .iter()
            .find(|a| a.name == p.name)
            .or_else(|| action.plan.as_ref().and_then(|plan| plan.variable(&p.name)));
        match declared {
            None => cx.err(
                raw.at.0,
                format!(
                    "`{}` is not a parameter of `{reference}`, so it overrides nothing",
                    p.name
                ),
            ),
            Some(d) if !d.ty.accepts(p.ty) => cx.err(
                raw.at.0,
                format!(
                    "`{}` is {} in `{reference}`, but given as {}",
                    p.name, d.ty, p.ty
                ),
            ),
            Some(d) => {
                let as_declared = Parameter {
                    ty: d.ty,
                    ..p.clone()
                };
                check_literal(&as_declared, raw.at.0, cx);
            }
        }
    }
}

fn check_targets_used(
    action: &Action,
    targets: &BTreeSet<String>,
    reference: &str,
    at: Pos,
    cx: &mut Checker<'_>,
) {
    if let Some(ObjectRef::Target(name)) = &action.object
        && name != EVENT_TARGET
        && !targets.contains(name)
    {
        cx.err(
            at,
            format!("`{reference}` reserves at Target `{name}`, which this Task does not declare"),
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Action and EL

/// `place`: names separated by commas, or `*` alone; not beside an object to reserve at.
fn build_place(raw: &RawAction, cx: &mut Checker<'_>) -> Option<Vec<String>> {
    let v = raw.place.as_ref()?;
    let names: Vec<String> = v.text.split(',').map(|n| n.trim().to_string()).collect();
    if names.iter().any(String::is_empty) {
        cx.err(
            v.pos(),
            "`place` names places separated by commas, or is `*`",
        );
        return None;
    }
    if names.len() > 1 && names.iter().any(|n| n == Action::ANY_PLACE) {
        cx.err(v.pos(), "`*` (any place) stands alone in `place`");
        return None;
    }
    if raw.object_id.is_some() {
        cx.err(
            v.pos(),
            "an Action reserves at an object (`objectID`) or at a place, not both",
        );
    }
    Some(names)
}

fn build_action(raw: &RawAction, cx: &mut Checker<'_>) -> Action {
    let name = cx
        .required(&raw.name, raw.at, "Action", "name")
        .unwrap_or_default();
    let location = cx.numbers(&raw.location, "location");
    let sigma = cx.numbers(&raw.sigma, "sigma");
    check_sigma(raw, location.as_deref(), sigma.as_deref(), cx);
    let place = build_place(raw, cx);
    let lambda = build_lambda(raw, cx);
    let time = build_time(raw, cx);
    let plan = raw.plan.as_ref().map(|p| build_plan(p, cx));
    let parameters = build_parameters(&raw.parameters, "Parameter", cx);
    check_parameters(plan.as_ref(), &parameters, &raw.parameters, cx);
    let remote = raw.remote.as_ref().and_then(|r| build_remote(r, cx));
    let placeholder = cx.bool_opt(&raw.placeholder, "placeholder");
    if placeholder && plan.is_some() {
        cx.err(
            raw.at.0,
            "a placeholder Action is never run, so it has no Plan",
        );
    }
    Action {
        name,
        object: cx.object_ref(&raw.object_id, "objectID"),
        id: cx.u64_opt(&raw.id, "id"),
        task_id: cx.u64_opt(&raw.task_id, "taskID"),
        priority: cx.priority_opt(&raw.priority),
        location,
        sigma,
        place,
        lambda,
        time,
        description: text(&raw.description),
        version: text(&raw.version),
        placeholder,
        parameters,
        el_start: raw
            .el_start
            .as_ref()
            .map(|ops| build_el_ops(ops, cx))
            .unwrap_or_default(),
        el_final: raw
            .el_final
            .as_ref()
            .map(|ops| build_el_ops(ops, cx))
            .unwrap_or_default(),
        remote,
        plan,
    }
}

/// `sigma` as `location` has it: as many values, none negative.
fn check_sigma(
    raw: &RawAction,
    location: Option<&[f64]>,
    sigma: Option<&[f64]>,
    cx: &mut Checker<'_>,
) {
    if let (Some(l), Some(s)) = (location, sigma)
        && l.len() != s.len()
    {
        let pos = raw.sigma.as_ref().map_or(raw.at.0, Val::pos);
        cx.err(
            pos,
            format!(
                "`sigma` has {} values but `location` has {}",
                s.len(),
                l.len()
            ),
        );
    }
    if let Some(s) = sigma
        && s.iter().any(|v| *v < 0.0)
    {
        let pos = raw.sigma.as_ref().map_or(raw.at.0, Val::pos);
        cx.err(pos, "`sigma` holds variances, which cannot be negative");
    }
}

/// `lambda`, a weight between 0 and 1.
fn build_lambda(raw: &RawAction, cx: &mut Checker<'_>) -> Option<f64> {
    let lambda = cx.f64_opt(&raw.lambda, "lambda");
    if let Some(l) = lambda
        && !(0.0..=1.0).contains(&l)
    {
        let pos = raw.lambda.as_ref().map_or(raw.at.0, Val::pos);
        cx.err(
            pos,
            format!("`lambda` is a weight between 0 and 1, not {l}"),
        );
    }
    lambda
}

/// `time`: `mean, variance`, both ≥ 0.
fn build_time(raw: &RawAction, cx: &mut Checker<'_>) -> Option<TimeEstimate> {
    match cx.numbers(&raw.time, "time") {
        None => None,
        Some(v) if v.len() == 2 && v[0] >= 0.0 && v[1] >= 0.0 => Some(TimeEstimate {
            mean: v[0],
            variance: v[1],
        }),
        Some(_) => {
            let pos = raw.time.as_ref().map_or(raw.at.0, Val::pos);
            cx.err(pos, "`time` must be `mean, variance`, both ≥ 0");
            None
        }
    }
}

/// Each `<Parameter>` names a variable of the plan (when there is one), of a type it accepts,
/// with a literal that parses.
fn check_parameters(
    plan: Option<&APlan>,
    parameters: &[Parameter],
    raw: &[RawParameter],
    cx: &mut Checker<'_>,
) {
    if let Some(plan) = plan {
        for (p, r) in parameters.iter().zip(raw) {
            match plan.variable(&p.name) {
                None => cx.err(
                    r.at.0,
                    format!("`{}` is not a variable of this Action's plan", p.name),
                ),
                Some(d) if !d.ty.accepts(p.ty) => cx.err(
                    r.at.0,
                    format!(
                        "`{}` is {} in the plan, but given as {}",
                        p.name, d.ty, p.ty
                    ),
                ),
                Some(_) => check_literal(p, r.at.0, cx),
            }
        }
    } else {
        for (p, r) in parameters.iter().zip(raw) {
            check_literal(p, r.at.0, cx);
        }
    }
}

/// A `<Remote>`: the pool, the mode (unmonitored by default) and the Action file it sends.
fn build_remote(r: &RawRemote, cx: &mut Checker<'_>) -> Option<RemoteSpec> {
    let pool = cx.required(&r.pool, r.at, "Remote", "pool");
    if let (Some(p), Some(v)) = (&pool, &r.pool)
        && let Some(m) = cx.registry.unknown_remote_pool(p.trim())
    {
        cx.err(v.pos(), m);
    }
    let mode = match &r.mode {
        None => Some(RemoteMode::Unmonitored),
        Some(v) => {
            let m = RemoteMode::parse(v.text.trim());
            if m.is_none() {
                cx.err(
                    v.pos(),
                    format!(
                        "`mode` must be unmonitored, monitored or mutual, not `{}`",
                        v.text
                    ),
                );
            }
            m
        }
    };
    let filename = match &r.filename {
        Some(v) => Some(cx.file_ref(v, "filename", Some("Action")).0),
        None => {
            cx.err(r.at.0, "<Remote> needs attribute `filename`");
            None
        }
    };
    Some(RemoteSpec {
        pool: pool?,
        filename: filename?,
        mode: mode?,
    })
}

fn build_el_ops(raw: &RawElOps, cx: &mut Checker<'_>) -> Vec<ElOp> {
    let mut out = Vec::new();
    for op in &raw.ops {
        match op {
            RawElOp::Add(add) => {
                let source = match (&add.filename, &add.header) {
                    (Some(f), None) if !f.text.is_empty() => Some(ElSource::File(
                        cx.file_ref(f, "filename", Some("ELheader")).0,
                    )),
                    (None | Some(_), Some(h))
                        if add.filename.as_ref().is_none_or(|f| f.text.is_empty()) =>
                    {
                        Some(ElSource::Inline(build_el(h, cx)))
                    }
                    (Some(_), Some(_)) => {
                        cx.err(
                            add.at.0,
                            "<ADD> gives both a filename and an inline <ELheader>; give one",
                        );
                        None
                    }
                    _ => {
                        cx.err(add.at.0, "<ADD> needs a `filename` or an inline <ELheader>");
                        None
                    }
                };
                let task_id = cx.u64_opt(&add.task_id, "taskID");
                let action_id = cx.u64_opt(&add.action_id, "actionID");
                let el_id = cx.u64_opt(&add.el_id, "EL_ID");
                if let Some(source) = source {
                    out.push(ElOp::Add(ElAdd {
                        task_id,
                        action_id,
                        el_id,
                        comment: text(&add.comment),
                        source,
                    }));
                }
            }
            RawElOp::Rm(rm) => {
                let el_id = cx.u64_opt(&rm.el_id, "EL_ID");
                if el_id.is_none() {
                    cx.err(rm.at.0, "<RM> needs the `EL_ID` of the EL to stop");
                }
                out.push(ElOp::Remove(ElRemove {
                    task_id: cx.u64_opt(&rm.task_id, "taskID"),
                    action_id: cx.u64_opt(&rm.action_id, "actionID"),
                    el_id,
                    comment: text(&rm.comment),
                }));
            }
        }
    }
    out
}

fn build_el(raw: &RawElHeader, cx: &mut Checker<'_>) -> ElDef {
    let kind = match &raw.exe_filename {
        None => {
            cx.err(
                raw.at.0,
                "<ELheader> needs attribute `exeFilename` (the EL kind)",
            );
            String::new()
        }
        Some(v) => {
            match cx.registry.el_kind(v.text.trim()) {
                None => {
                    let known: Vec<&str> = cx.registry.el_kind_names().collect();
                    cx.err(
                        v.pos(),
                        format!(
                            "unknown EL kind `{}`; `exeFilename` names a built-in kind, never a program (known: {})",
                            v.text,
                            known.join(", ")
                        ),
                    );
                }
                Some(spec) => {
                    if spec.needs_object
                        && raw
                            .object_id
                            .as_ref()
                            .is_none_or(|o| o.text.trim().is_empty())
                    {
                        cx.err(
                            raw.at.0,
                            format!(
                                "EL kind `{}` watches one object: give `objectID`",
                                spec.name
                            ),
                        );
                    }
                }
            }
            v.text.trim().to_string()
        }
    };
    let frequency = cx.f64_opt(&raw.frequency, "frequency");
    if let Some(f) = frequency
        && f <= 0.0
    {
        let pos = raw.frequency.as_ref().map_or(raw.at.0, Val::pos);
        cx.err(pos, "`frequency` must be above 0 Hz");
    }
    let responses = raw
        .responses
        .iter()
        .filter_map(|r| build_response(r, cx))
        .collect();
    ElDef {
        name: text(&raw.name),
        kind,
        threshold: cx.f64_opt(&raw.threshold, "threshold"),
        object: cx.object_ref(&raw.object_id, "objectID"),
        description: text(&raw.description),
        frequency,
        responses,
    }
}

fn build_response(raw: &RawResponse, cx: &mut Checker<'_>) -> Option<Response> {
    let command = match &raw.command {
        None => {
            cx.err(raw.at.0, "<RESPONSE> needs attribute `command`");
            None
        }
        Some(v) => {
            let c = ResponseCommand::parse(v.text.trim());
            if c.is_none() {
                let known: Vec<&str> = ResponseCommand::ALL.iter().map(|c| c.as_str()).collect();
                cx.err(
                    v.pos(),
                    format!(
                        "unknown RESPONSE command `{}` (known: {})",
                        v.text,
                        known.join(", ")
                    ),
                );
            }
            c
        }
    }?;
    let filename = match (
        command.adds(),
        raw.filename.as_ref().filter(|f| !f.text.is_empty()),
    ) {
        (Some(root), Some(f)) => Some(cx.file_ref(f, "filename", Some(root)).0),
        (Some(_), None) => {
            cx.err(
                raw.at.0,
                format!(
                    "RESPONSE `{}` needs the `filename` of what it adds",
                    command.as_str()
                ),
            );
            None
        }
        (None, Some(f)) => {
            cx.err(
                f.pos(),
                format!(
                    "RESPONSE `{}` adds nothing, so `filename` has no use",
                    command.as_str()
                ),
            );
            None
        }
        (None, None) => None,
    };
    check_response_pool(raw.pool.as_ref(), command, cx);
    let severity = match raw.severity.as_ref().filter(|s| !s.text.trim().is_empty()) {
        None => None,
        Some(v) if command != ResponseCommand::Error => {
            cx.err(
                v.pos(),
                format!(
                    "RESPONSE `{}` raises no error, so `severity` has no use",
                    command.as_str()
                ),
            );
            None
        }
        Some(v) => {
            let s = ErrorSeverity::parse(v.text.trim());
            if s.is_none() {
                cx.err(
                    v.pos(),
                    format!(
                        "`severity` must be `recoverable` or `serious`, not `{}`",
                        v.text
                    ),
                );
            }
            s
        }
    };
    Some(Response {
        command,
        filename,
        pool: text(&raw.pool).filter(|p| !p.is_empty()),
        action_id: cx.u64_opt(&raw.action_id, "actionID"),
        task_id: cx.u64_opt(&raw.task_id, "taskID"),
        el_id: cx.u64_opt(&raw.el_id, "EL_ID"),
        comment: text(&raw.comment),
        severity,
    })
}

/// A RESPONSE's `pool`: a pool of this robot, or another robot's (`mary/ptu`, through the
/// bridges), which only what adds reaches, since Task and Action ids are each pool's own.
fn check_response_pool(pool: Option<&Val>, command: ResponseCommand, cx: &mut Checker<'_>) {
    let other_robot = pool.filter(|p| p.text.contains('/'));
    if let Some(p) = other_robot {
        let reaches = matches!(
            command,
            ResponseCommand::AddAction | ResponseCommand::AddTask
        );
        match cx.registry.unknown_remote_pool(p.text.trim()) {
            Some(m) => cx.err(p.pos(), m),
            None if !reaches => cx.err(
                p.pos(),
                format!(
                    "`{}` is another robot's pool, which only addAction and addTask reach, not `{}`",
                    p.text,
                    command.as_str()
                ),
            ),
            None => {}
        }
    } else if let Some(p) = pool
        && !p.text.is_empty()
        && !is_identifier(&p.text)
    {
        cx.err(
            p.pos(),
            format!("`pool` must name a pool, not `{}`", p.text),
        );
    } else if let Some(p) = pool.filter(|p| !p.text.is_empty())
        && let Some(m) = cx.registry.unknown_pool(p.text.trim())
    {
        cx.err(p.pos(), m);
    }
}

// ---------------------------------------------------------------------------------------------
// aPlan

fn build_block(raw: &RawBlock) -> Block {
    Block {
        ui_block_type: text(&raw.ui_block_type),
        ui_pos_x: text(&raw.ui_pos_x),
        ui_pos_y: text(&raw.ui_pos_y),
        init_text: text(&raw.init_text),
        exe_text: text(&raw.exe_text),
        end_text: text(&raw.end_text),
        error_text: text(&raw.error_text),
    }
}

fn build_plan(raw: &RawPlan, cx: &mut Checker<'_>) -> APlan {
    let parameters = build_parameters(&raw.parameters, "Parameter", cx);
    for (p, r) in parameters.iter().zip(&raw.parameters) {
        check_literal(p, r.at.0, cx);
    }
    let return_values = build_parameters(&raw.return_values, "ReturnValue", cx);
    let mut vars: BTreeMap<String, ParamType> = BTreeMap::new();
    for p in parameters.iter().chain(&return_values) {
        if vars.insert(p.name.clone(), p.ty).is_some() {
            cx.err(
                raw.at.0,
                format!(
                    "plan variable `{}` is both a Parameter and a ReturnValue",
                    p.name
                ),
            );
        }
    }
    let work_names: BTreeSet<String> = raw
        .work_tasks
        .iter()
        .flat_map(|w| &w.work_tasks)
        .filter_map(|w| text(&w.name))
        .collect();
    let scope = Scope {
        vars: &vars,
        work_tasks: &work_names,
    };
    let graph = build_graph(
        &raw.nodes,
        raw.connections.as_ref(),
        raw.at,
        "Plan",
        &scope,
        cx,
    );
    let mut work_tasks = Vec::new();
    let mut seen = BTreeSet::new();
    for w in raw.work_tasks.iter().flat_map(|w| &w.work_tasks) {
        let Some(name) = cx.required(&w.name, w.at, "WorkTask", "name") else {
            continue;
        };
        if !seen.insert(name.clone()) {
            cx.err(w.at.0, format!("workTask `{name}` is defined twice"));
        }
        let graph = build_graph(
            &w.nodes,
            w.connections.as_ref(),
            w.at,
            "WorkTask",
            &scope,
            cx,
        );
        work_tasks.push(WorkTask {
            name,
            description: text(&w.description),
            graph,
        });
    }
    check_work_task_recursion(&work_tasks, raw.at.0, cx);
    APlan {
        parameters,
        return_values,
        block: raw.block.as_ref().map(build_block),
        graph,
        work_tasks,
    }
}

/// Names a uTask may refer to.
struct Scope<'s> {
    vars: &'s BTreeMap<String, ParamType>,
    work_tasks: &'s BTreeSet<String>,
}

fn build_graph(
    raw_nodes: &[RawSingleTask],
    raw_conns: Option<&RawConnections>,
    at: At,
    owner: &str,
    scope: &Scope<'_>,
    cx: &mut Checker<'_>,
) -> Graph {
    let mut nodes = Vec::new();
    let mut node_pos = BTreeMap::new();
    for raw in raw_nodes {
        if let Some(node) = build_node(raw, scope, cx) {
            if node_pos.insert(node.id, raw.at.0).is_some() {
                cx.err(raw.at.0, format!("uTask id {} is used twice", node.id));
                continue;
            }
            nodes.push(node);
        }
    }
    let mut connections = Vec::new();
    for c in raw_conns.map(|c| c.connects.as_slice()).unwrap_or_default() {
        let from = cx.u32_req(&c.from, c.at, "Connect", "From");
        let from_pos = cx.u32_req(&c.from_pos, c.at, "Connect", "FromPos");
        let to = cx.u32_req(&c.to, c.at, "Connect", "To");
        let to_pos = cx.u32_req(&c.to_pos, c.at, "Connect", "ToPos");
        for (id, attr) in [(from, &c.from), (to, &c.to)] {
            if let Some(id) = id
                && !node_pos.contains_key(&id)
            {
                let pos = attr.as_ref().map_or(c.at.0, Val::pos);
                cx.err(
                    pos,
                    format!("connection to uTask id {id}, which this {owner} does not have"),
                );
            }
        }
        if let (Some(from), Some(from_pos), Some(to), Some(to_pos)) = (from, from_pos, to, to_pos) {
            connections.push((
                Connection {
                    from,
                    from_pos,
                    to,
                    to_pos,
                },
                c.at.0,
            ));
        }
    }
    let graph = Graph {
        nodes,
        connections: connections.iter().map(|(c, _)| *c).collect(),
    };
    check_graph_shape(&graph, &connections, &node_pos, at.0, owner, cx);
    graph
}

fn build_node(raw: &RawSingleTask, scope: &Scope<'_>, cx: &mut Checker<'_>) -> Option<UTaskNode> {
    let name = cx.required(&raw.name, raw.at, "SingleTask", "name");
    let id = cx.u32_req(&raw.id, raw.at, "SingleTask", "id");
    if raw.category.is_some() && raw.ps.is_some() {
        cx.err(
            raw.at.0,
            "give the category as `category` or `PS`, not both",
        );
    }
    let category = text(&raw.category).or_else(|| text(&raw.ps));
    let parameters = build_parameters(&raw.parameters, "Parameter", cx);
    let return_values = build_parameters(&raw.return_values, "ReturnValue", cx);
    let name = name?;
    let name_pos = raw.name.as_ref().map_or(raw.at.0, Val::pos);

    // Which parameters and return values this kind takes.
    let Some((params_spec, returns_spec)) =
        kind_spec(&name, category.as_deref(), name_pos, scope, cx)
    else {
        // Kept in the graph, so its connections are not reported as dangling too.
        return id.map(|id| UTaskNode {
            id,
            name,
            category,
            priority: text(&raw.priority),
            description: text(&raw.description),
            parameters,
            return_values,
            block: raw.block.as_ref().map(build_block),
        });
    };
    let is_call = category.as_deref() == Some(registry::WORK_TASK_CATEGORY);
    check_node_parameters(&name, is_call, &params_spec, &parameters, raw, scope, cx);
    check_return_values(
        &name,
        is_call,
        &returns_spec,
        &return_values,
        &raw.return_values,
        scope,
        cx,
    );
    Some(UTaskNode {
        id: id?,
        name,
        category,
        priority: text(&raw.priority),
        description: text(&raw.description),
        parameters,
        return_values,
        block: raw.block.as_ref().map(build_block),
    })
}

type Specs = (Vec<registry::ParamSpec>, Vec<registry::ParamSpec>);

/// The parameters and return values uTask kind `name` takes: none for a workTask call (which
/// must be defined in the plan) and for flow control but the IF (its input), else the registry's;
/// `None` for a kind nobody knows.
fn kind_spec(
    name: &str,
    category: Option<&str>,
    name_pos: Pos,
    scope: &Scope<'_>,
    cx: &mut Checker<'_>,
) -> Option<Specs> {
    if category == Some(registry::WORK_TASK_CATEGORY) {
        if !scope.work_tasks.contains(name) {
            cx.err(
                name_pos,
                format!("workTask `{name}` is not defined in this Plan"),
            );
        }
        Some((vec![], vec![]))
    } else if Registry::is_flow_control(name) {
        let spec = if name == registry::IF {
            vec![registry::ParamSpec::required(
                registry::IF_INPUT,
                ParamType::Unknown,
                "the condition",
            )]
        } else {
            vec![]
        };
        Some((spec, vec![]))
    } else if let Some(spec) = cx.registry.utask(name) {
        Some((spec.params.to_vec(), spec.returns.to_vec()))
    } else {
        let known: Vec<&str> = cx.registry.utask_names().collect();
        cx.err(
            name_pos,
            format!("unknown uTask kind `{name}` (known: {})", known.join(", ")),
        );
        None
    }
}

/// Each parameter of uTask `name`: one its kind takes (a workTask call takes any), of the type
/// it takes, from a plan variable of a type it accepts or a literal that parses; and every
/// required one given.
fn check_node_parameters(
    name: &str,
    is_call: bool,
    params_spec: &[registry::ParamSpec],
    parameters: &[Parameter],
    raw: &RawSingleTask,
    scope: &Scope<'_>,
    cx: &mut Checker<'_>,
) {
    for (p, r) in parameters.iter().zip(&raw.parameters) {
        let spec = params_spec.iter().find(|s| s.name == p.name);
        if spec.is_none() && !is_call {
            cx.err(
                r.at.0,
                format!("uTask `{name}` has no parameter `{}`", p.name),
            );
        }
        let expected = spec.map_or(p.ty, |s| s.ty);
        if !expected.accepts(p.ty) {
            cx.err(
                r.at.0,
                format!(
                    "parameter `{}` of `{name}` is {expected}, not {}",
                    p.name, p.ty
                ),
            );
        }
        match scope.vars.get(&p.value) {
            Some(var_ty) if !p.ty.accepts(*var_ty) => cx.err(
                r.at.0,
                format!(
                    "`{}` takes {} but plan variable `{}` is {var_ty}",
                    p.name, p.ty, p.value
                ),
            ),
            Some(_) => {}
            None => check_literal(p, r.at.0, cx),
        }
    }
    for s in params_spec.iter().filter(|s| s.required) {
        if !parameters.iter().any(|p| p.name == s.name) {
            cx.err(
                raw.at.0,
                format!("uTask `{name}` needs parameter `{}`", s.name),
            );
        }
    }
}

/// Each return value of uTask `name`: one its kind returns, stored in a plan variable of a type
/// that accepts it.
fn check_return_values(
    name: &str,
    is_call: bool,
    returns_spec: &[registry::ParamSpec],
    return_values: &[Parameter],
    raw: &[RawParameter],
    scope: &Scope<'_>,
    cx: &mut Checker<'_>,
) {
    for (rv, r) in return_values.iter().zip(raw) {
        if !is_call && !returns_spec.iter().any(|s| s.name == rv.name) {
            cx.err(r.at.0, format!("uTask `{name}` returns no `{}`", rv.name));
        }
        if !rv.value.is_empty() {
            match scope.vars.get(&rv.value) {
                None => cx.err(
                    r.at.0,
                    format!(
                        "return value `{}` is stored in `{}`, which is no plan variable",
                        rv.name, rv.value
                    ),
                ),
                Some(var_ty) if !var_ty.accepts(rv.ty) => cx.err(
                    r.at.0,
                    format!(
                        "`{}` is {} but plan variable `{}` is {var_ty}",
                        rv.name, rv.ty, rv.value
                    ),
                ),
                Some(_) => {}
            }
        }
    }
}

/// One STARTSTATE, one FINALSTATE, one exit per element (two on an IF), a path from start to final.
fn check_graph_shape(
    graph: &Graph,
    connections: &[(Connection, Pos)],
    node_pos: &BTreeMap<u32, Pos>,
    owner_pos: Pos,
    owner: &str,
    cx: &mut Checker<'_>,
) {
    let of_kind =
        |name: &str| -> Vec<&UTaskNode> { graph.nodes.iter().filter(|n| n.name == name).collect() };
    let starts = of_kind(registry::STARTSTATE);
    let finals = of_kind(registry::FINALSTATE);
    for (kind, found) in [
        (registry::STARTSTATE, &starts),
        (registry::FINALSTATE, &finals),
    ] {
        match found.len() {
            1 => {}
            0 => cx.err(owner_pos, format!("this {owner} has no {kind}")),
            _ => cx.err(
                node_pos[&found[1].id],
                format!("this {owner} has more than one {kind}"),
            ),
        }
    }
    for node in &graph.nodes {
        let pos = node_pos[&node.id];
        check_entries(node, connections, cx);
        let exits: Vec<&(Connection, Pos)> = connections
            .iter()
            .filter(|(c, _)| c.from == node.id)
            .collect();
        if node.name == registry::FINALSTATE {
            if let Some((_, p)) = exits.first() {
                cx.err(*p, "a connection leaves FINALSTATE, where the plan ends");
            }
            continue;
        }
        check_exits(node, pos, &exits, cx);
    }
    if let ([start], [fin]) = (starts.as_slice(), finals.as_slice()) {
        let mut seen = BTreeSet::from([start.id]);
        let mut queue = VecDeque::from([start.id]);
        while let Some(id) = queue.pop_front() {
            for c in graph.connections.iter().filter(|c| c.from == id) {
                if seen.insert(c.to) {
                    queue.push_back(c.to);
                }
            }
        }
        if !seen.contains(&fin.id) {
            cx.err(
                node_pos[&fin.id],
                format!("no path leads from STARTSTATE to FINALSTATE in this {owner}"),
            );
        }
    }
}

/// A node's exits: one NEXT exit, or an IF's true and false exits, each once, and no other.
fn check_exits(node: &UTaskNode, pos: Pos, exits: &[&(Connection, Pos)], cx: &mut Checker<'_>) {
    let wanted: &[u32] = if node.name == registry::IF {
        &[registry::IF_TRUE_EXIT, registry::IF_FALSE_EXIT]
    } else {
        &[registry::NEXT_EXIT]
    };
    for want in wanted {
        let n = exits.iter().filter(|(c, _)| c.from_pos == *want).count();
        if n == 0 {
            let what = if node.name == registry::IF {
                format!(
                    "IF {} has no exit {want} ({}); an IF needs both exits",
                    node.id,
                    if *want == registry::IF_TRUE_EXIT {
                        "true"
                    } else {
                        "false"
                    }
                )
            } else {
                format!("`{}` ({}) has no exit (FromPos {want})", node.name, node.id)
            };
            cx.err(pos, what);
        } else if n > 1 {
            cx.err(
                pos,
                format!(
                    "`{}` ({}) has {n} connections leaving exit {want}",
                    node.name, node.id
                ),
            );
        }
    }
    for (c, p) in exits {
        if !wanted.contains(&c.from_pos) {
            cx.err(
                *p,
                format!(
                    "`{}` ({}) has no exit {} (its exits: {})",
                    node.name,
                    node.id,
                    c.from_pos,
                    wanted
                        .iter()
                        .map(u32::to_string)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            );
        }
    }
}

/// Each connection entering `node` enters it at one of its entries ([`registry::ENTRIES`]).
fn check_entries(node: &UTaskNode, connections: &[(Connection, Pos)], cx: &mut Checker<'_>) {
    for (c, p) in connections.iter().filter(|(c, _)| c.to == node.id) {
        let (entries, name): (&[u32], &str) = if node.name == registry::STARTSTATE {
            cx.err(*p, "a connection enters STARTSTATE, where the plan begins");
            continue;
        } else if node.name == registry::IF {
            (&[registry::IF_ENTRY], "IF")
        } else {
            (&registry::ENTRIES, node.name.as_str())
        };
        if !entries.contains(&c.to_pos) {
            let list: Vec<String> = entries.iter().map(u32::to_string).collect();
            cx.err(
                *p,
                format!(
                    "`{name}` ({}) has no entry {} (ToPos; its entries: {})",
                    node.id,
                    c.to_pos,
                    list.join(", ")
                ),
            );
        }
    }
}

/// A workTask that calls itself, directly or through others, would never end.
fn check_work_task_recursion(work_tasks: &[WorkTask], at: Pos, cx: &mut Checker<'_>) {
    let calls = |w: &WorkTask| -> Vec<String> {
        w.graph
            .nodes
            .iter()
            .filter(|n| n.category.as_deref() == Some(registry::WORK_TASK_CATEGORY))
            .map(|n| n.name.clone())
            .collect()
    };
    for w in work_tasks {
        let mut stack = calls(w);
        let mut seen = BTreeSet::new();
        while let Some(name) = stack.pop() {
            if name == w.name {
                cx.err(at, format!("workTask `{}` calls itself", w.name));
                break;
            }
            if seen.insert(name.clone())
                && let Some(next) = work_tasks.iter().find(|x| x.name == name)
            {
                stack.extend(calls(next));
            }
        }
    }
}
