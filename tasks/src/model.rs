//! The validated task-knowledge model: Task and tPlan (§5.6, Table 6.2), Action and EL (§5.3,
//! Table 6.3), aPlan and uTask (§6.2.2, Table 6.4, appendix B).
//!
//! Values here are typed and checked; they are built only by [`crate::build`] (which reports every
//! problem with its position) and written back by [`crate::write`]. A model written and read again
//! is equal to itself.

use std::fmt;

/// Type of a parameter or return value (Tables 6.2 and 6.4). The thesis's listings also write
/// `Int` for Integer and `Float` for Double; both are read, the canonical name is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ParamType {
    Integer,
    Double,
    String,
    Unknown,
}

impl ParamType {
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "Integer" | "Int" => Some(Self::Integer),
            "Double" | "Float" => Some(Self::Double),
            "String" => Some(Self::String),
            "Unknown" => Some(Self::Unknown),
            _ => None,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Self::Integer => "Integer",
            Self::Double => "Double",
            Self::String => "String",
            Self::Unknown => "Unknown",
        }
    }

    /// Whether a literal value is of this type.
    pub fn fits(self, value: &str) -> bool {
        match self {
            Self::Integer => value.trim().parse::<i64>().is_ok(),
            Self::Double => value.trim().parse::<f64>().is_ok_and(f64::is_finite),
            Self::String | Self::Unknown => true,
        }
    }

    /// Whether a value of type `from` may be given where `self` is expected.
    pub fn accepts(self, from: ParamType) -> bool {
        self == from
            || self == Self::Unknown
            || from == Self::Unknown
            || (self == Self::Double && from == Self::Integer)
    }
}

impl fmt::Display for ParamType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A named, typed value: a Parameter or a ReturnValue.
///
/// In an aPlan a value that names a plan parameter or return value is a reference to it (appendix B:
/// `value="var_Name2"`); any other value is a literal of the declared type.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    pub name: String,
    pub ty: ParamType,
    pub value: String,
    pub description: Option<String>,
}

/// Target name that stands for the object whose event made an EL add the Action (§7.1.2: only the
/// object's reference passes from the EL to the Action).
pub const EVENT_TARGET: &str = "event";

/// A reference to a world-model object: its id, or the name of one of the Task's Targets
/// (or [`EVENT_TARGET`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ObjectRef {
    Id(u64),
    Target(String),
}

impl fmt::Display for ObjectRef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Id(id) => write!(f, "{id}"),
            Self::Target(name) => f.write_str(name),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Task and tPlan

/// The priorities a Task or an Action may have (§5.2). Eq. 5.1 adds the priority p to a time
/// term exp(−t/t_ave) that lies in (0, 1], so one unit of priority outweighs any difference in
/// expected time; the thesis's Tasks use values such as 0.123, 0.5 and 1.5. ±100 leaves room for
/// safety-critical Actions that must overrule everything, and keeps every sum exact to far below
/// the time term's resolution; what lies outside (or is not a finite number) is refused.
pub const PRIORITY_MIN: f64 = -100.0;
pub const PRIORITY_MAX: f64 = 100.0;

/// Why `p` cannot be a priority, or `None` when it can.
pub fn priority_problem(p: f64) -> Option<String> {
    if p.is_finite() && (PRIORITY_MIN..=PRIORITY_MAX).contains(&p) {
        None
    } else {
        Some(format!(
            "a priority must lie between {PRIORITY_MIN} and {PRIORITY_MAX}, not {p}"
        ))
    }
}

/// A Task (Table 6.2): metadata and a tPlan of Action entries.
#[derive(Debug, Clone, PartialEq)]
pub struct Task {
    pub name: String,
    /// Assigned by the pool; absent in a library file.
    pub id: Option<u64>,
    pub priority: f64,
    /// Continuous: the Task and its ELs stay when every Action is done (§5.6).
    pub permanent: bool,
    /// Periodic: the Task starts again from its first set when every Action is done (§5.6).
    pub replay: bool,
    pub description: Option<String>,
    pub targets: Vec<Target>,
    pub entries: Vec<TaskEntry>,
}

impl Task {
    /// The tPlan compiled from the entries' order, wall and last (§5.6).
    pub fn tplan(&self) -> TPlan {
        TPlan::compile(&self.entries).0
    }
}

/// A Task's Target: a world-model object the Task works on (Table 6.2).
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    /// The object's id; absent in a library file means it is given when the Task is added.
    pub id: Option<u64>,
    pub name: Option<String>,
    pub description: Option<String>,
}

/// One `<Action>` line of a Task: an Action file, or only a wall or the end marker.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskEntry {
    /// The Action file (a library reference); `None` for a line that only carries wall or last.
    pub filename: Option<String>,
    pub order: u32,
    pub wall: bool,
    pub last: bool,
    /// Values that override the Action file's parameters.
    pub parameters: Vec<Parameter>,
}

/// A tPlan: a series of sets of Actions separated by walls (§5.6).
///
/// Within a set every or-group must be done; within an or-group doing one Action removes the
/// others. `[A0 ∧ (A1 ∨ A2), A3 ∧ A4 ∧ A5 ∧ A6, A7]` is three sets, the first of two groups.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct TPlan {
    pub sets: Vec<ActionSet>,
}

/// One set of a tPlan: the Actions added to the pool together.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ActionSet {
    pub groups: Vec<OrGroup>,
}

/// Actions of one `order`: alternatives, of which one is done.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OrGroup {
    pub order: u32,
    /// Indices into [`Task::entries`].
    pub entries: Vec<usize>,
}

/// Something about a tPlan worth telling the author.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TPlanIssue {
    /// Entries whose order comes after the `last` entry never run.
    AfterLast { entry: usize, last_order: u32 },
    /// The tPlan has no Action at all.
    Empty,
}

impl TPlan {
    /// Compiles entries: equal `order` makes an or-group, `wall` closes the set after its order,
    /// `last` ends the Task after its order.
    pub fn compile(entries: &[TaskEntry]) -> (TPlan, Vec<TPlanIssue>) {
        let mut issues = Vec::new();
        let mut orders: Vec<u32> = entries.iter().map(|e| e.order).collect();
        orders.sort_unstable();
        orders.dedup();
        let mut plan = TPlan::default();
        let mut set = ActionSet::default();
        let mut ended_at = None;
        for order in orders {
            let group: Vec<usize> = (0..entries.len())
                .filter(|&i| entries[i].order == order)
                .collect();
            if let Some(last_order) = ended_at {
                issues.extend(
                    group
                        .iter()
                        .map(|&entry| TPlanIssue::AfterLast { entry, last_order }),
                );
                continue;
            }
            let actions: Vec<usize> = group
                .iter()
                .copied()
                .filter(|&i| entries[i].filename.is_some())
                .collect();
            if !actions.is_empty() {
                set.groups.push(OrGroup {
                    order,
                    entries: actions,
                });
            }
            let wall = group.iter().any(|&i| entries[i].wall);
            let last = group.iter().any(|&i| entries[i].last);
            if (wall || last) && !set.groups.is_empty() {
                plan.sets.push(std::mem::take(&mut set));
            }
            if last {
                ended_at = Some(order);
            }
        }
        if !set.groups.is_empty() {
            plan.sets.push(set);
        }
        if plan.sets.is_empty() {
            issues.push(TPlanIssue::Empty);
        }
        (plan, issues)
    }

    /// Writes the plan in the thesis's notation, naming entries with `name`.
    pub fn notation(&self, name: impl Fn(usize) -> String) -> String {
        let sets: Vec<String> = self
            .sets
            .iter()
            .map(|set| {
                let groups: Vec<String> = set
                    .groups
                    .iter()
                    .map(|g| {
                        let names: Vec<String> = g.entries.iter().map(|&i| name(i)).collect();
                        if names.len() > 1 && set.groups.len() > 1 {
                            format!("({})", names.join(" ∨ "))
                        } else {
                            names.join(" ∨ ")
                        }
                    })
                    .collect();
                groups.join(" ∧ ")
            })
            .collect();
        format!("[{}]", sets.join(", "))
    }
}

// ---------------------------------------------------------------------------------------------
// Action and EL

/// An Action (Table 6.3, appendix B): where to reserve the Resource, EL interactions, an aPlan.
#[derive(Debug, Clone, PartialEq)]
pub struct Action {
    pub name: String,
    /// The world-model object to reserve the Resource at; wins over `location`.
    pub object: Option<ObjectRef>,
    pub id: Option<u64>,
    pub task_id: Option<u64>,
    /// Own priority; absent: inherited from the Task (§5.2).
    pub priority: Option<f64>,
    /// Where to start the aPlan when no object is given (a pose: x, y, θ; for the PTU pan, tilt, zoom).
    pub location: Option<Vec<f64>>,
    /// Variances of the location coordinates: how closely it must be reached.
    pub sigma: Option<Vec<f64>>,
    /// Where to reserve the Resource as named free places of the robot's world (§7.2.1, "Random
    /// goto": one of ten predefined free locations): one name, several to choose from at random
    /// when the Action enters a pool, or [`Action::ANY_PLACE`]. The pool writes the chosen one
    /// back with its `location`; a `location` given beside it is that place's, and wins.
    pub place: Option<Vec<String>>,
    /// Weight of the newest run in the execution-time statistics.
    pub lambda: Option<f64>,
    /// Expected execution time of the aPlan and its variance.
    pub time: Option<TimeEstimate>,
    pub description: Option<String>,
    pub version: Option<String>,
    /// Never selected; only removal ends it (§5.2).
    pub placeholder: bool,
    pub parameters: Vec<Parameter>,
    pub el_start: Vec<ElOp>,
    pub el_final: Vec<ElOp>,
    pub remote: Option<RemoteSpec>,
    pub plan: Option<APlan>,
}

impl Action {
    /// `place="*"`: any of the world's named free places.
    pub const ANY_PLACE: &'static str = "*";
}

/// Expected time (s) and its variance (s²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeEstimate {
    pub mean: f64,
    pub variance: f64,
}

/// How a remote Action is coordinated with its origin (§5.6.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RemoteMode {
    Unmonitored,
    Monitored,
    Mutual,
}

impl RemoteMode {
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "unmonitored" => Some(Self::Unmonitored),
            "monitored" => Some(Self::Monitored),
            "mutual" => Some(Self::Mutual),
            _ => None,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Self::Unmonitored => "unmonitored",
            Self::Monitored => "monitored",
            Self::Mutual => "mutual",
        }
    }
}

/// The Action to send to another pool when this one is selected.
#[derive(Debug, Clone, PartialEq)]
pub struct RemoteSpec {
    pub pool: String,
    pub filename: String,
    pub mode: RemoteMode,
}

/// One EL interaction of ELstart / ELfinal.
#[derive(Debug, Clone, PartialEq)]
pub enum ElOp {
    Add(ElAdd),
    Remove(ElRemove),
}

/// Start an EL. Empty ids are filled by the pool with the Action's; `0` makes the EL independent
/// of the Action so it outlives it (appendix B).
#[derive(Debug, Clone, PartialEq)]
pub struct ElAdd {
    pub task_id: Option<u64>,
    pub action_id: Option<u64>,
    pub el_id: Option<u64>,
    pub comment: Option<String>,
    pub source: ElSource,
}

/// Stop an EL.
#[derive(Debug, Clone, PartialEq)]
pub struct ElRemove {
    pub task_id: Option<u64>,
    pub action_id: Option<u64>,
    pub el_id: Option<u64>,
    pub comment: Option<String>,
}

/// Where an EL's definition is.
#[derive(Debug, Clone, PartialEq)]
pub enum ElSource {
    Inline(ElDef),
    File(String),
}

/// An EL (§5.3, ELheader of Table 6.3).
#[derive(Debug, Clone, PartialEq)]
pub struct ElDef {
    pub name: Option<String>,
    /// The registered EL kind (`exeFilename`).
    pub kind: String,
    pub threshold: Option<f64>,
    pub object: Option<ObjectRef>,
    pub description: Option<String>,
    /// Loop frequency in Hz; absent: the event-listener's default.
    pub frequency: Option<f64>,
    pub responses: Vec<Response>,
}

/// What an EL does when it fires (RESPONSE of Table 6.3).
#[derive(Debug, Clone, PartialEq)]
pub struct Response {
    pub command: ResponseCommand,
    pub filename: Option<String>,
    /// The pool the command goes to; absent: the pool of the EL's Action.
    pub pool: Option<String>,
    pub action_id: Option<u64>,
    pub task_id: Option<u64>,
    pub el_id: Option<u64>,
    /// For `error`: the error string (§5.7.4); otherwise documentation.
    pub comment: Option<String>,
    /// For `error`: how bad it is (absent: recoverable).
    pub severity: Option<ErrorSeverity>,
}

/// How bad an error an EL raises is (§5.7.4): "a serious error from which there is no apparent
/// recovery … causes abortion of the Action. If there is a chance for the Action to be
/// recovered … the Action can be paused."
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ErrorSeverity {
    /// The Action is paused with the error string, until it is resumed or restarted.
    Recoverable,
    /// The Action is aborted and removed, counted as failed in its Task.
    Serious,
}

impl ErrorSeverity {
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "recoverable" => Some(Self::Recoverable),
            "serious" => Some(Self::Serious),
            _ => None,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Self::Recoverable => "recoverable",
            Self::Serious => "serious",
        }
    }
}

/// RESPONSE commands (§5.3; README, "Writing a Task").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ResponseCommand {
    AddAction,
    RemoveAction,
    AddEl,
    RemoveEl,
    AddTask,
    RemoveTask,
    PauseTask,
    RestartAction,
    /// The EL's Action (or `actionID`) has an error (§5.7.4), of a `severity`.
    Error,
}

impl ResponseCommand {
    pub const ALL: [ResponseCommand; 9] = [
        Self::AddAction,
        Self::RemoveAction,
        Self::AddEl,
        Self::RemoveEl,
        Self::AddTask,
        Self::RemoveTask,
        Self::PauseTask,
        Self::RestartAction,
        Self::Error,
    ];

    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "addAction" => Some(Self::AddAction),
            "rmAction" | "removeAction" => Some(Self::RemoveAction),
            "addEL" => Some(Self::AddEl),
            "rmEL" | "removeEL" => Some(Self::RemoveEl),
            "addTask" => Some(Self::AddTask),
            "rmTask" | "removeTask" => Some(Self::RemoveTask),
            "pauseTask" => Some(Self::PauseTask),
            "restartAction" => Some(Self::RestartAction),
            "error" => Some(Self::Error),
            _ => None,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Self::AddAction => "addAction",
            Self::RemoveAction => "rmAction",
            Self::AddEl => "addEL",
            Self::RemoveEl => "rmEL",
            Self::AddTask => "addTask",
            Self::RemoveTask => "rmTask",
            Self::PauseTask => "pauseTask",
            Self::RestartAction => "restartAction",
            Self::Error => "error",
        }
    }

    /// The root element of the file this command adds, if it adds one.
    pub fn adds(self) -> Option<&'static str> {
        match self {
            Self::AddAction => Some("Action"),
            Self::AddEl => Some("ELheader"),
            Self::AddTask => Some("Task"),
            _ => None,
        }
    }
}

// ---------------------------------------------------------------------------------------------
// aPlan

/// An aPlan (§6.2.2, Table 6.4): a graph of uTasks from STARTSTATE to FINALSTATE.
#[derive(Debug, Clone, PartialEq)]
pub struct APlan {
    /// The plan's variables with their defaults.
    pub parameters: Vec<Parameter>,
    pub return_values: Vec<Parameter>,
    pub block: Option<Block>,
    pub graph: Graph,
    pub work_tasks: Vec<WorkTask>,
}

impl APlan {
    /// Name of the workTask run when the aPlan is aborted (§5.1.1: every aPlan has a cancel routine).
    pub const CANCEL_ROUTINE: &'static str = "cancel";

    pub fn work_task(&self, name: &str) -> Option<&WorkTask> {
        self.work_tasks.iter().find(|w| w.name == name)
    }

    /// The plan's own cancel routine, if it has one beyond each uTask's own abort.
    pub fn cancel_routine(&self) -> Option<&WorkTask> {
        self.work_task(Self::CANCEL_ROUTINE)
    }

    /// Name of the workTask run when the aPlan is paused, after the running uTask has paused
    /// (§5.7.2: "each aPlan has a pause procedure … to drive the process to a safe pause state").
    pub const PAUSE_ROUTINE: &'static str = "pause";
    /// Name of the workTask run when a paused aPlan continues, before its uTask goes on.
    pub const CONTINUE_ROUTINE: &'static str = "continue";

    /// The plan's own pause routine, if it has one beyond each uTask's own pause.
    pub fn pause_routine(&self) -> Option<&WorkTask> {
        self.work_task(Self::PAUSE_ROUTINE)
    }

    /// The plan's own continue routine (what undoes its pause routine), if it has one.
    pub fn continue_routine(&self) -> Option<&WorkTask> {
        self.work_task(Self::CONTINUE_ROUTINE)
    }

    /// A plan variable (parameter or return value) by name.
    pub fn variable(&self, name: &str) -> Option<&Parameter> {
        self.parameters
            .iter()
            .chain(&self.return_values)
            .find(|p| p.name == name)
    }
}

/// SingleTasks joined by Connections.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Graph {
    pub nodes: Vec<UTaskNode>,
    pub connections: Vec<Connection>,
}

impl Graph {
    pub fn node(&self, id: u32) -> Option<&UTaskNode> {
        self.nodes.iter().find(|n| n.id == id)
    }

    /// The node the edge leaving `from` at exit `from_pos` leads to.
    pub fn next(&self, from: u32, from_pos: u32) -> Option<&Connection> {
        self.connections
            .iter()
            .find(|c| c.from == from && c.from_pos == from_pos)
    }

    pub fn start(&self) -> Option<&UTaskNode> {
        self.nodes
            .iter()
            .find(|n| n.name == crate::registry::STARTSTATE)
    }
}

/// A named group of uTasks (§6.2.2).
#[derive(Debug, Clone, PartialEq)]
pub struct WorkTask {
    pub name: String,
    pub description: Option<String>,
    pub graph: Graph,
}

/// One SingleTask: a uTask, a flow-control element, or a call of a workTask.
#[derive(Debug, Clone, PartialEq)]
pub struct UTaskNode {
    pub id: u32,
    pub name: String,
    pub category: Option<String>,
    /// "Not used in this context" (Table 6.4); kept as written.
    pub priority: Option<String>,
    pub description: Option<String>,
    pub parameters: Vec<Parameter>,
    pub return_values: Vec<Parameter>,
    pub block: Option<Block>,
}

/// An edge of the aPlan graph.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Connection {
    pub from: u32,
    pub from_pos: u32,
    pub to: u32,
    pub to_pos: u32,
}

/// How an element looks in the graphical editor (Table 6.4); kept as written.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Block {
    pub ui_block_type: Option<String>,
    pub ui_pos_x: Option<String>,
    pub ui_pos_y: Option<String>,
    pub init_text: Option<String>,
    pub exe_text: Option<String>,
    pub end_text: Option<String>,
    pub error_text: Option<String>,
}

/// Any file of the task library.
// Documents are held one at a time, never in bulk: boxing the larger variants would buy nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Document {
    Task(Task),
    Action(Action),
    El(ElDef),
}

impl Document {
    /// The root element name this document is written with.
    pub fn root(&self) -> &'static str {
        match self {
            Self::Task(_) => "Task",
            Self::Action(_) => "Action",
            Self::El(_) => "ELheader",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(file: Option<&str>, order: u32, wall: bool, last: bool) -> TaskEntry {
        TaskEntry {
            filename: file.map(Into::into),
            order,
            wall,
            last,
            parameters: vec![],
        }
    }

    fn stem(entries: &[TaskEntry]) -> impl Fn(usize) -> String + '_ {
        |i| {
            entries[i]
                .filename
                .as_deref()
                .unwrap_or("-")
                .trim_end_matches(".xml")
                .to_string()
        }
    }

    /// §5.6: [A0 ∧ (A1 ∨ A2), A3 ∧ A4 ∧ A5 ∧ A6, A7].
    #[test]
    fn tplan_of_section_5_6_compiles_to_three_sets_with_an_or_group() {
        let entries = vec![
            entry(Some("A0.xml"), 0, false, false),
            entry(Some("A1.xml"), 1, false, false),
            entry(Some("A2.xml"), 1, false, false),
            entry(None, 2, true, false),
            entry(Some("A3.xml"), 3, false, false),
            entry(Some("A4.xml"), 4, false, false),
            entry(Some("A5.xml"), 5, false, false),
            entry(Some("A6.xml"), 6, true, false),
            entry(Some("A7.xml"), 7, false, true),
        ];
        let (plan, issues) = TPlan::compile(&entries);
        assert!(issues.is_empty());
        assert_eq!(
            plan.notation(stem(&entries)),
            "[A0 ∧ (A1 ∨ A2), A3 ∧ A4 ∧ A5 ∧ A6, A7]"
        );
        assert_eq!(plan.sets[0].groups[1].entries, vec![1, 2]);
    }

    /// §6.2.1: the sample Task's wall lines make two sets of one Sleep each.
    #[test]
    fn wall_lines_of_the_sample_task_separate_two_sets() {
        let entries = vec![
            entry(Some("Sleep.xml"), 0, false, false),
            entry(None, 1, true, false),
            entry(Some("Sleep.xml"), 2, false, false),
            entry(None, 3, true, false),
            entry(None, 4, false, true),
        ];
        let (plan, issues) = TPlan::compile(&entries);
        assert!(issues.is_empty());
        assert_eq!(plan.notation(stem(&entries)), "[Sleep, Sleep]");
    }

    #[test]
    fn entries_after_last_are_reported_and_dropped() {
        let entries = vec![
            entry(Some("A.xml"), 0, false, true),
            entry(Some("B.xml"), 1, false, false),
        ];
        let (plan, issues) = TPlan::compile(&entries);
        assert_eq!(plan.sets.len(), 1);
        assert_eq!(
            issues,
            vec![TPlanIssue::AfterLast {
                entry: 1,
                last_order: 0
            }]
        );
    }

    #[test]
    fn a_task_of_only_walls_is_empty() {
        let (_, issues) = TPlan::compile(&[entry(None, 0, true, false)]);
        assert_eq!(issues, vec![TPlanIssue::Empty]);
    }

    #[test]
    fn thesis_type_names_are_read() {
        assert_eq!(ParamType::parse("Int"), Some(ParamType::Integer));
        assert_eq!(ParamType::parse("Float"), Some(ParamType::Double));
        assert!(ParamType::Integer.fits(" 12"));
        assert!(!ParamType::Integer.fits("1.5"));
        assert!(!ParamType::Double.fits("NaN"));
        assert!(ParamType::Double.accepts(ParamType::Integer));
        assert!(!ParamType::Integer.accepts(ParamType::Double));
    }
}
