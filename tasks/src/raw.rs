//! Raw types: the XML of Tables 6.2–6.4 and appendix B exactly as written, every attribute a string.
//!
//! This is the first of the two input stages. Each raw type knows its attributes and child elements;
//! anything else is reported (with its position) and ignored, so one read lists every unknown name.
//! The second stage, [`crate::build`], turns raw types into the validated model. Raw types are also
//! what the model is written back through, with serde and quick-xml's serializer.
//!
//! A few attributes go beyond the thesis's tables; each is marked *extension* where it is declared.

use serde::{Serialize, Serializer};

use crate::diag::{Diagnostics, Pos};
use crate::xml::{Attr, Element};
use std::path::Path;

/// Where something was read; equal to every other position, so raw values compare by content.
#[derive(Debug, Clone, Copy, Default)]
pub struct At(pub Pos);

impl PartialEq for At {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// One attribute value as written, with where it was written.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Val {
    pub text: String,
    pub at: At,
}

impl Val {
    pub fn new(text: impl Into<String>) -> Self {
        Self {
            text: text.into(),
            at: At::default(),
        }
    }

    fn read(attr: &Attr) -> Self {
        Self {
            text: attr.value.clone(),
            at: At(attr.pos),
        }
    }

    pub fn pos(&self) -> Pos {
        self.at.0
    }
}

impl Serialize for Val {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.text)
    }
}

/// What a raw read needs: the file it reports against and where it reports.
#[derive(Debug)]
pub struct RawCx<'a> {
    pub file: &'a Path,
    pub diags: &'a mut Diagnostics,
}

impl RawCx<'_> {
    fn unknown_attr(&mut self, el: &Element, attr: &Attr, known: &[&str]) {
        self.diags.push(
            self.file,
            attr.pos,
            format!(
                "unknown attribute `{}` on <{}> (known: {})",
                attr.name,
                el.name,
                list(known)
            ),
        );
    }

    fn unknown_child(&mut self, parent: &Element, child: &Element, known: &[&str]) {
        let message = if known.is_empty() {
            format!(
                "<{}> takes no child elements, found <{}>",
                parent.name, child.name
            )
        } else {
            format!(
                "unknown element <{}> in <{}> (known: {})",
                child.name,
                parent.name,
                list(known)
            )
        };
        self.diags.push(self.file, child.pos, message);
    }
}

fn list(names: &[&str]) -> String {
    if names.is_empty() {
        "none".to_string()
    } else {
        names
            .iter()
            .map(|n| n.trim_start_matches('@'))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// A raw type read from one element.
pub trait FromElement: Sized {
    fn from_element(el: &Element, cx: &mut RawCx<'_>) -> Self;
}

/// A field holding child elements: a list, or at most one.
pub trait ChildSlot {
    fn put(&mut self, el: &Element, cx: &mut RawCx<'_>);
    fn is_empty(&self) -> bool;
}

impl<T: FromElement> ChildSlot for Vec<T> {
    fn put(&mut self, el: &Element, cx: &mut RawCx<'_>) {
        self.push(T::from_element(el, cx));
    }
    fn is_empty(&self) -> bool {
        Vec::is_empty(self)
    }
}

impl<T: FromElement> ChildSlot for Option<T> {
    fn put(&mut self, el: &Element, cx: &mut RawCx<'_>) {
        let value = T::from_element(el, cx);
        if self.is_some() {
            cx.diags.push(
                cx.file,
                el.pos,
                format!("<{}> may appear only once here", el.name),
            );
        } else {
            *self = Some(value);
        }
    }
    fn is_empty(&self) -> bool {
        self.is_none()
    }
}

/// Declares a raw element type: its attributes (`field = "@xmlName"`) and its child slots
/// (`field: Vec<T> or Option<T> = "serdeName" ["Tag", ..]`).
macro_rules! raw_element {
    (
        $(#[$meta:meta])*
        $ty:ident = $tag:literal {
            attrs { $( $(#[$ameta:meta])* $a:ident = $an:literal ),* $(,)? }
            children { $( $(#[$cmeta:meta])* $c:ident : $cty:ty = $cser:literal [ $($ctag:literal),+ ] ),* $(,)? }
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Default, PartialEq, Serialize)]
        #[serde(rename = $tag)]
        pub struct $ty {
            #[serde(skip)]
            pub at: At,
            $( $(#[$ameta])* #[serde(rename = $an, skip_serializing_if = "Option::is_none")] pub $a: Option<Val>, )*
            $( $(#[$cmeta])* #[serde(rename = $cser, skip_serializing_if = "ChildSlot::is_empty")] pub $c: $cty, )*
        }

        impl $ty {
            /// Attribute names this element takes, in serde's spelling (`@name`).
            pub const ATTRS: &'static [&'static str] = &[$( $an ),*];
            /// Child element names this element takes.
            pub const CHILDREN: &'static [&'static str] = &[$( $($ctag),+ ),*];
        }

        impl FromElement for $ty {
            #[allow(unused_mut)]
            fn from_element(el: &Element, cx: &mut RawCx<'_>) -> Self {
                let mut out = Self { at: At(el.pos), ..Default::default() };
                #[allow(unused_variables)]
                for attr in &el.attrs {
                    let name = attr.name.as_str();
                    $( if name == &$an[1..] { out.$a = Some(Val::read(attr)); continue; } )*
                    cx.unknown_attr(el, attr, Self::ATTRS);
                }
                for child in &el.children {
                    match child.name.as_str() {
                        $( $($ctag)|+ => ChildSlot::put(&mut out.$c, child, cx), )*
                        _ => cx.unknown_child(el, child, Self::CHILDREN),
                    }
                }
                if let Some(pos) = el.text_at {
                    cx.diags.push(cx.file, pos, format!("<{}> takes no text", el.name));
                }
                out
            }
        }
    };
}

raw_element! {
    /// `<Task>` (Table 6.2).
    RawTask = "Task" {
        attrs {
            name = "@name",
            id = "@id",
            priority = "@priority",
            permanent = "@permanent",
            replay = "@replay",
            description = "@description",
        }
        children {
            targets: Vec<RawTarget> = "Target" ["Target"],
            actions: Vec<RawTaskAction> = "Action" ["Action"],
        }
    }
}

raw_element! {
    /// `<Target>` of a Task: a reference to a world-model object (Table 6.2).
    RawTarget = "Target" {
        attrs { id = "@id", name = "@name", description = "@description" }
        children {}
    }
}

raw_element! {
    /// `<Action>` inside a Task: one entry of the tPlan (Table 6.2).
    RawTaskAction = "Action" {
        attrs { filename = "@filename", order = "@order", wall = "@wall", last = "@last" }
        children { parameters: Vec<RawParameter> = "Parameter" ["Parameter"] }
    }
}

raw_element! {
    /// `<Parameter>` or `<ReturnValue>` (Tables 6.2 and 6.4).
    RawParameter = "Parameter" {
        attrs { ty = "@type", value = "@value", name = "@name", description = "@description" }
        children {}
    }
}

raw_element! {
    /// `<Action>` as the root of an Action file (Table 6.3, appendix B).
    RawAction = "Action" {
        attrs {
            name = "@name",
            object_id = "@objectID",
            id = "@id",
            task_id = "@taskID",
            priority = "@priority",
            location = "@location",
            sigma = "@sigma",
            /// Extension: reserve at a named free place of the robot's world (§7.2.1).
            place = "@place",
            lambda = "@lambda",
            time = "@time",
            description = "@description",
            version = "@version",
            /// Extension: `1` marks a placeholder Action that selection never picks (§5.2).
            placeholder = "@placeholder",
        }
        children {
            /// Extension: Action-level values that override the plan's parameter defaults.
            parameters: Vec<RawParameter> = "Parameter" ["Parameter"],
            el_start: Option<RawElOps> = "ELstart" ["ELstart"],
            el_final: Option<RawElOps> = "ELfinal" ["ELfinal"],
            /// Extension: makes this a remote Action (§5.6.1).
            remote: Option<RawRemote> = "Remote" ["Remote"],
            plan: Option<RawPlan> = "Plan" ["Plan"],
        }
    }
}

raw_element! {
    /// Extension `<Remote pool=".." filename=".." mode="unmonitored|monitored|mutual"/>` (§5.6.1).
    RawRemote = "Remote" {
        attrs { pool = "@pool", filename = "@filename", mode = "@mode" }
        children {}
    }
}

raw_element! {
    /// `<ELstart>` or `<ELfinal>`: EL interactions in the order they run (Table 6.3).
    RawElOps = "ELstart" {
        attrs {}
        children { ops: Vec<RawElOp> = "$value" ["ADD", "RM"] }
    }
}

/// `<ADD>` or `<RM>` inside `<ELstart>` / `<ELfinal>`.
// An Action holds a handful of these; an inline ELheader makes ADD larger, and that is fine.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum RawElOp {
    #[serde(rename = "ADD")]
    Add(RawElAdd),
    #[serde(rename = "RM")]
    Rm(RawElRm),
}

impl FromElement for RawElOp {
    fn from_element(el: &Element, cx: &mut RawCx<'_>) -> Self {
        if el.name == "ADD" {
            Self::Add(RawElAdd::from_element(el, cx))
        } else {
            Self::Rm(RawElRm::from_element(el, cx))
        }
    }
}

raw_element! {
    /// `<ADD>`: start an EL, given inline or by file (Table 6.3).
    RawElAdd = "ADD" {
        attrs {
            task_id = "@taskID",
            action_id = "@actionID",
            el_id = "@EL_ID",
            filename = "@filename",
            comment = "@comment",
        }
        children { header: Option<RawElHeader> = "ELheader" ["ELheader"] }
    }
}

raw_element! {
    /// `<RM>`: stop an EL (Table 6.3).
    RawElRm = "RM" {
        attrs { task_id = "@taskID", action_id = "@actionID", el_id = "@EL_ID", comment = "@comment" }
        children {}
    }
}

raw_element! {
    /// `<ELheader>`: an EL definition, inline or as the root of an EL file (Table 6.3).
    RawElHeader = "ELheader" {
        attrs {
            /// Extension: a name to show in listings.
            name = "@name",
            threshold = "@threshold",
            object_id = "@objectID",
            exe_filename = "@exeFilename",
            description = "@description",
            /// Extension: the EL's loop frequency in Hz (§5.3, Fig. 5.3).
            frequency = "@frequency",
        }
        children { responses: Vec<RawResponse> = "RESPONSE" ["RESPONSE"] }
    }
}

raw_element! {
    /// `<RESPONSE>`: one thing an EL does when it fires (Table 6.3).
    RawResponse = "RESPONSE" {
        attrs {
            command = "@command",
            filename = "@filename",
            pool = "@pool",
            action_id = "@actionID",
            /// Extension: the Task a Task command applies to (empty: the EL's own Task).
            task_id = "@taskID",
            /// Extension: the EL an `rmEL` removes (empty: the EL itself).
            el_id = "@EL_ID",
            comment = "@comment",
            /// Extension: for `error`, `recoverable` (the default) or `serious` (§5.7.4).
            severity = "@severity",
        }
        children {}
    }
}

raw_element! {
    /// `<Plan>`: an aPlan (Table 6.4, appendix B).
    RawPlan = "Plan" {
        attrs {}
        children {
            parameters: Vec<RawParameter> = "Parameter" ["Parameter"],
            return_values: Vec<RawParameter> = "ReturnValue" ["ReturnValue"],
            block: Option<RawBlock> = "Block" ["Block"],
            nodes: Vec<RawSingleTask> = "SingleTask" ["SingleTask"],
            connections: Option<RawConnections> = "Connections" ["Connections"],
            work_tasks: Option<RawWorkTasks> = "workTasks" ["workTasks"],
        }
    }
}

raw_element! {
    /// `<Block>`: the element's look in the graphical editor (Table 6.4).
    RawBlock = "Block" {
        attrs {
            ui_block_type = "@uiBlockType",
            ui_pos_x = "@uiPosX",
            ui_pos_y = "@uiPosY",
            init_text = "@InitText",
            exe_text = "@ExeText",
            end_text = "@EndText",
            error_text = "@ErrorText",
        }
        children {}
    }
}

raw_element! {
    /// `<SingleTask>`: one uTask, or STARTSTATE / FINALSTATE / IF (Table 6.4).
    RawSingleTask = "SingleTask" {
        attrs {
            name = "@name",
            category = "@category",
            /// Table 6.4 names the category attribute `PS`; appendix B writes `category`.
            ps = "@PS",
            id = "@id",
            priority = "@priority",
            description = "@description",
        }
        children {
            parameters: Vec<RawParameter> = "Parameter" ["Parameter"],
            return_values: Vec<RawParameter> = "ReturnValue" ["ReturnValue"],
            block: Option<RawBlock> = "Block" ["Block"],
        }
    }
}

raw_element! {
    /// `<Connections>` (Table 6.4).
    RawConnections = "Connections" {
        attrs {}
        children { connects: Vec<RawConnect> = "Connect" ["Connect"] }
    }
}

raw_element! {
    /// `<Connect>`: an edge of the aPlan graph (Table 6.4).
    RawConnect = "Connect" {
        attrs { from = "@From", from_pos = "@FromPos", to = "@To", to_pos = "@ToPos" }
        children {}
    }
}

raw_element! {
    /// `<workTasks>`: named groups of uTasks (§6.2.2).
    RawWorkTasks = "workTasks" {
        attrs {}
        children { work_tasks: Vec<RawWorkTask> = "WorkTask" ["WorkTask"] }
    }
}

raw_element! {
    /// `<WorkTask>`: a named sub-graph, called by a SingleTask of category `WorkTask`.
    RawWorkTask = "WorkTask" {
        attrs { name = "@name", description = "@description" }
        children {
            nodes: Vec<RawSingleTask> = "SingleTask" ["SingleTask"],
            connections: Option<RawConnections> = "Connections" ["Connections"],
        }
    }
}

/// The root of a file in the task library.
// One document at a time: boxing the larger variants would buy nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum RawDocument {
    Task(RawTask),
    Action(RawAction),
    El(RawElHeader),
}

/// Root element names and what they hold.
pub const ROOTS: &[(&str, &str)] = &[
    ("Task", "a Task"),
    ("Action", "an Action"),
    ("ELheader", "an EL"),
];

impl RawDocument {
    /// Reads the root element; `None` (with a diagnostic) when it is no known root.
    pub fn from_root(el: &Element, cx: &mut RawCx<'_>) -> Option<Self> {
        match el.name.as_str() {
            "Task" => Some(Self::Task(RawTask::from_element(el, cx))),
            "Action" => Some(Self::Action(RawAction::from_element(el, cx))),
            "ELheader" => Some(Self::El(RawElHeader::from_element(el, cx))),
            other => {
                cx.diags.push(
                    cx.file,
                    el.pos,
                    format!("root element <{other}> is not <Task>, <Action> or <ELheader>"),
                );
                None
            }
        }
    }

    /// Serialises as indented XML.
    pub fn to_xml(&self) -> Result<String, quick_xml::SeError> {
        let mut out = String::new();
        let mut ser = quick_xml::se::Serializer::new(&mut out);
        ser.indent(' ', 2);
        match self {
            Self::Task(t) => t.serialize(ser)?,
            Self::Action(a) => a.serialize(ser)?,
            Self::El(e) => e.serialize(ser)?,
        };
        out.push('\n');
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::xml::{Limits, parse};

    fn raw(xml: &str) -> (Option<RawDocument>, Diagnostics) {
        let el = parse(xml.as_bytes(), &Limits::DEFAULT).expect("well-formed");
        let mut diags = Diagnostics::new();
        let doc = RawDocument::from_root(
            &el,
            &mut RawCx {
                file: Path::new("t.xml"),
                diags: &mut diags,
            },
        );
        (doc, diags)
    }

    #[test]
    fn every_unknown_attribute_and_element_is_reported_with_its_position() {
        let (_, diags) = raw(concat!(
            "<Task name=\"t\" colour=\"red\">\n",
            "  <Action filename=\"a.xml\" order=\"0\" speed=\"2\"/>\n",
            "  <Wall/>\n",
            "</Task>"
        ));
        let msgs: Vec<String> = diags.iter().map(ToString::to_string).collect();
        assert_eq!(msgs.len(), 3, "{msgs:?}");
        assert!(msgs[0].starts_with("t.xml:1:16: unknown attribute `colour` on <Task>"));
        assert!(msgs[1].starts_with("t.xml:2:38: unknown attribute `speed` on <Action>"));
        assert!(msgs[2].starts_with("t.xml:3:3: unknown element <Wall> in <Task>"));
    }

    #[test]
    fn second_plan_is_reported() {
        let (_, diags) = raw("<Action><Plan/>\n<Plan/></Action>");
        assert_eq!(diags.len(), 1);
        assert!(
            diags
                .to_string()
                .contains("2:1: <Plan> may appear only once here")
        );
    }

    #[test]
    fn el_operations_keep_their_order_when_written() {
        let xml = "<Action><ELfinal><RM EL_ID=\"1\"/><ADD EL_ID=\"2\" filename=\"e.xml\"/><RM EL_ID=\"3\"/></ELfinal></Action>";
        let (doc, diags) = raw(xml);
        assert!(diags.is_empty());
        let written = doc.expect("root").to_xml().expect("serialises");
        let (again, _) = raw(&written);
        let Some(RawDocument::Action(a)) = again else {
            panic!("not an action: {written}")
        };
        let ids: Vec<String> = a
            .el_final
            .expect("ELfinal")
            .ops
            .iter()
            .map(|op| match op {
                RawElOp::Add(a) => format!("ADD{}", a.el_id.as_ref().expect("id").text),
                RawElOp::Rm(r) => format!("RM{}", r.el_id.as_ref().expect("id").text),
            })
            .collect();
        assert_eq!(ids, ["RM1", "ADD2", "RM3"]);
    }
}
