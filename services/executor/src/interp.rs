//! The aPlan interpreter (thesis §6.2.2, Table 6.4, appendix B), a state machine with no IO.
//!
//! It walks the plan's graph from STARTSTATE along its Connections: every element leaves by its
//! exit 3, an IF by exit 3 when its IFINPUT is true and by exit 2 when it is false, a SingleTask of
//! category WorkTask runs that workTask's own graph and comes back. A Connection's ToPos names the
//! entry it reaches (1, the top, or 2, the side a loop comes back to; an IF only at its top): the
//! reader refuses any other, and either entry starts the element the same way. Parameters and return values
//! pass by name: a value that names a plan variable is that variable's current value, anything
//! else is a literal; a uTask's ReturnValue stores into the variable its value names. Plan
//! defaults are overridden by the Action's own Parameters, and those by the values the pool sends
//! (the Task's and the command's).
//!
//! The interpreter stops at each uTask and hands it out as a [`Call`]; the executor runs it and
//! reports back with [`Interpreter::complete`]. On [`Interpreter::abort`] the plan's cancel
//! routine (the workTask named `cancel`, §5.1.1) runs before the plan ends as aborted. A plan's
//! pause procedure (§5.7.2) is its workTask named `pause`, and what undoes it the one named
//! `continue`: [`Interpreter::pause`] and [`Interpreter::resume`] run them while the plan's own
//! place in its graph waits, and [`Step::RoutineDone`] says when one has ended.

use std::collections::BTreeMap;

use tasks::model::{APlan, Graph, ParamType, Parameter, UTaskNode};
use tasks::registry::{self, Registry};

/// Most flow-control steps between two uTasks: a loop of IFs alone never ends otherwise.
pub const MAX_FLOW_STEPS: usize = 10_000;

/// How serious a failure is (§5.7.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Severity {
    /// Could be repaired, e.g. by giving a missing parameter: the pool pauses the Action.
    Recoverable,
    /// Cannot be repaired: the pool aborts the Action.
    Unrecoverable,
}

/// A uTask to run, with its parameters resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct Call {
    /// The node's id and the graph it is in (`None`: the plan itself; `Some(name)`: a workTask).
    pub node: u32,
    pub work_task: Option<String>,
    /// The registered kind (aliases resolved).
    pub kind: String,
    pub params: BTreeMap<String, String>,
    /// Whether it runs as part of the cancel routine.
    pub cancelling: bool,
}

/// How a uTask ended.
#[derive(Debug, Clone, PartialEq)]
pub enum UTaskOutcome {
    Succeeded(BTreeMap<String, String>),
    Failed { message: String, severity: Severity },
}

/// What the interpreter wants next.
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    Run(Call),
    /// The plan reached FINALSTATE; the values of its return values.
    Done(BTreeMap<String, String>),
    Failed {
        message: String,
        severity: Severity,
        node: Option<u32>,
    },
    /// Aborted, after the cancel routine (if any) ran.
    Aborted,
    /// The pause or continue routine reached its end (`failure`: the uTask that failed in it,
    /// which ends the routine there); the plan is back at the uTask it paused.
    RoutineDone {
        routine: Routine,
        failure: Option<String>,
    },
}

/// The plan's own routines around a pause (§5.7.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Routine {
    /// Drives the process to a safe pause state (the workTask `pause`).
    Pause,
    /// Brings it back from there before the plan goes on (the workTask `continue`).
    Continue,
}

impl Routine {
    pub fn work_task(self) -> &'static str {
        match self {
            Self::Pause => tasks::model::APlan::PAUSE_ROUTINE,
            Self::Continue => tasks::model::APlan::CONTINUE_ROUTINE,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
struct Frame {
    work_task: Option<String>,
    node: u32,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Normal,
    Cancelling,
    /// A pause or continue routine runs; the plan's own stack waits in `parked`.
    Routine(Routine),
    Finished,
}

/// One run of one aPlan.
#[derive(Debug, Clone)]
pub struct Interpreter {
    plan: APlan,
    registry: Registry,
    vars: BTreeMap<String, (ParamType, String)>,
    /// The call stack: the innermost graph last, at the node being run.
    stack: Vec<Frame>,
    /// The plan's own stack while a routine runs.
    parked: Vec<Frame>,
    mode: Mode,
    /// Per-uTask progress, for reporting: (node, kind) of each call started, in order.
    pub trace: Vec<(u32, String)>,
}

fn err(message: impl Into<String>, severity: Severity, node: Option<u32>) -> Step {
    Step::Failed {
        message: message.into(),
        severity,
        node,
    }
}

impl Interpreter {
    /// A run of `plan`; `action_params` (the Action's own) and then `overrides` (from the pool)
    /// replace the plan's defaults. An override of no plan variable is refused (recoverable).
    pub fn new(
        plan: &APlan,
        action_params: &[Parameter],
        overrides: &[(String, String)],
        registry: &Registry,
    ) -> Result<Self, Step> {
        let mut vars = BTreeMap::new();
        for p in plan.parameters.iter().chain(&plan.return_values) {
            vars.insert(p.name.clone(), (p.ty, p.value.clone()));
        }
        for p in action_params {
            if let Some(v) = vars.get_mut(&p.name) {
                v.1 = p.value.clone();
            }
        }
        // Values meant for other Actions of the Task (Targets, shared parameters) pass by.
        for (name, value) in overrides {
            if let Some((ty, v)) = vars.get_mut(name) {
                if !ty.fits(value) {
                    return Err(err(
                        format!("parameter `{name}` = `{value}` is not of type {ty}"),
                        Severity::Recoverable,
                        None,
                    ));
                }
                *v = value.clone();
            }
        }
        Ok(Self {
            plan: plan.clone(),
            registry: registry.clone(),
            vars,
            stack: Vec::new(),
            parked: Vec::new(),
            mode: Mode::Normal,
            trace: Vec::new(),
        })
    }

    /// A plan variable's current value.
    pub fn var(&self, name: &str) -> Option<&str> {
        self.vars.get(name).map(|(_, v)| v.as_str())
    }

    fn graph(&self, work_task: Option<&str>) -> Option<&Graph> {
        match work_task {
            None => Some(&self.plan.graph),
            Some(name) => self.plan.work_task(name).map(|w| &w.graph),
        }
    }

    /// Starts at STARTSTATE and runs to the first uTask (or the end).
    pub fn start(&mut self) -> Step {
        let Some(start) = self.plan.graph.start().map(|n| n.id) else {
            return err("the aPlan has no STARTSTATE", Severity::Unrecoverable, None);
        };
        self.stack = vec![Frame {
            work_task: None,
            node: start,
        }];
        self.advance_from_current(registry::NEXT_EXIT)
    }

    /// The uTask handed out last has ended.
    pub fn complete(&mut self, outcome: UTaskOutcome) -> Step {
        if self.mode == Mode::Finished {
            return err("the aPlan has already ended", Severity::Unrecoverable, None);
        }
        let Some(frame) = self.stack.last().cloned() else {
            return err("no uTask is running", Severity::Unrecoverable, None);
        };
        match outcome {
            UTaskOutcome::Succeeded(returns) => {
                if let Some(node) = self.node(&frame).cloned() {
                    for rv in &node.return_values {
                        if rv.value.is_empty() {
                            continue;
                        }
                        if let (Some(value), Some(var)) =
                            (returns.get(&rv.name), self.vars.get_mut(&rv.value))
                        {
                            var.1 = value.clone();
                        }
                    }
                }
                self.advance_from_current(registry::NEXT_EXIT)
            }
            UTaskOutcome::Failed { message, severity } => {
                if let Mode::Routine(routine) = self.mode {
                    // The routine ends at its failure; the plan is back where it paused.
                    self.end_routine();
                    return Step::RoutineDone {
                        routine,
                        failure: Some(message),
                    };
                }
                if self.mode == Mode::Cancelling {
                    // The cancel routine failed: the plan is aborted all the same.
                    self.mode = Mode::Finished;
                    return Step::Aborted;
                }
                self.mode = Mode::Finished;
                err(message, severity, Some(frame.node))
            }
        }
    }

    /// Pauses the plan (§5.7.2): `None` when it has no pause routine (each uTask's own pause is
    /// all), else the routine's first step. Only a plan that runs normally pauses.
    pub fn pause(&mut self) -> Option<Step> {
        self.begin_routine(Routine::Pause)
    }

    /// Continues a paused plan: `None` when it has no continue routine (its uTask goes on at
    /// once), else the routine's first step.
    pub fn resume(&mut self) -> Option<Step> {
        self.begin_routine(Routine::Continue)
    }

    /// Whether a pause or continue routine runs, and which.
    pub fn routine(&self) -> Option<Routine> {
        match self.mode {
            Mode::Routine(r) => Some(r),
            _ => None,
        }
    }

    fn begin_routine(&mut self, routine: Routine) -> Option<Step> {
        if self.mode != Mode::Normal {
            return None;
        }
        let start = self.plan.work_task(routine.work_task())?.graph.start()?.id;
        self.parked = std::mem::take(&mut self.stack);
        self.stack = vec![Frame {
            work_task: Some(routine.work_task().to_string()),
            node: start,
        }];
        self.mode = Mode::Routine(routine);
        Some(self.advance_from_current(registry::NEXT_EXIT))
    }

    fn end_routine(&mut self) {
        self.stack = std::mem::take(&mut self.parked);
        self.mode = Mode::Normal;
    }

    /// Interrupts the plan: its cancel routine runs (from the next step), then it ends aborted.
    /// A pause or continue routine in progress is given up first.
    pub fn abort(&mut self) -> Step {
        if matches!(self.mode, Mode::Routine(_)) {
            self.end_routine();
        }
        if self.mode != Mode::Normal {
            self.mode = Mode::Finished;
            return Step::Aborted;
        }
        match self
            .plan
            .cancel_routine()
            .and_then(|w| w.graph.start())
            .map(|n| n.id)
        {
            Some(start) => {
                self.mode = Mode::Cancelling;
                self.stack = vec![Frame {
                    work_task: Some(tasks::model::APlan::CANCEL_ROUTINE.to_string()),
                    node: start,
                }];
                self.advance_from_current(registry::NEXT_EXIT)
            }
            None => {
                self.mode = Mode::Finished;
                Step::Aborted
            }
        }
    }

    fn node(&self, frame: &Frame) -> Option<&UTaskNode> {
        self.graph(frame.work_task.as_deref())?.node(frame.node)
    }

    /// Leaves the current node by `exit` and walks flow control until the next uTask.
    fn advance_from_current(&mut self, mut exit: u32) -> Step {
        for _ in 0..MAX_FLOW_STEPS {
            let node = match self.follow_exit(exit) {
                Ok(node) => node,
                Err(step) => return step,
            };
            let flow = if node.name == registry::FINALSTATE {
                self.reach_final()
            } else if node.name == registry::IF {
                Flow::Exit(self.if_exit(&node))
            } else if node.name == registry::STARTSTATE {
                Flow::Exit(registry::NEXT_EXIT)
            } else if node.category.as_deref() == Some(registry::WORK_TASK_CATEGORY) {
                self.call_work_task(&node)
            } else {
                Flow::Stop(self.run_utask(&node))
            };
            match flow {
                Flow::Exit(e) => exit = e,
                Flow::Stop(step) => return step,
            }
        }
        err(
            format!(
                "more than {MAX_FLOW_STEPS} flow-control steps without a uTask: an endless loop"
            ),
            Severity::Unrecoverable,
            None,
        )
    }

    /// Moves the top frame along the current node's `exit`; the node it reaches.
    fn follow_exit(&mut self, exit: u32) -> Result<UTaskNode, Step> {
        let Some(frame) = self.stack.last().cloned() else {
            return Err(err("empty call stack", Severity::Unrecoverable, None));
        };
        let Some(graph) = self.graph(frame.work_task.as_deref()) else {
            return Err(err(
                format!(
                    "workTask `{}` is not defined",
                    frame.work_task.unwrap_or_default()
                ),
                Severity::Unrecoverable,
                None,
            ));
        };
        let Some(next) = graph.next(frame.node, exit).map(|c| c.to) else {
            return Err(err(
                format!("uTask {} has no exit {exit}", frame.node),
                Severity::Unrecoverable,
                Some(frame.node),
            ));
        };
        let Some(node) = graph.node(next).cloned() else {
            return Err(err(
                format!("no uTask {next}"),
                Severity::Unrecoverable,
                Some(frame.node),
            ));
        };
        if let Some(top) = self.stack.last_mut() {
            top.node = next;
        }
        Ok(node)
    }

    /// At a FINALSTATE: back from a workTask to after its call, or the end of a routine, of the
    /// cancel routine or of the plan (with its return values).
    fn reach_final(&mut self) -> Flow {
        if self.stack.len() > 1 {
            self.stack.pop();
            return Flow::Exit(registry::NEXT_EXIT);
        }
        if let Mode::Routine(routine) = self.mode {
            self.end_routine();
            return Flow::Stop(Step::RoutineDone {
                routine,
                failure: None,
            });
        }
        let cancelled = self.mode == Mode::Cancelling;
        self.mode = Mode::Finished;
        if cancelled {
            return Flow::Stop(Step::Aborted);
        }
        let returns = self
            .plan
            .return_values
            .iter()
            .map(|p| {
                (
                    p.name.clone(),
                    self.var(&p.name).unwrap_or_default().to_string(),
                )
            })
            .collect();
        Flow::Stop(Step::Done(returns))
    }

    /// The exit an IF takes: 3 when its input is true, 2 when false.
    fn if_exit(&self, node: &UTaskNode) -> u32 {
        let input = node
            .parameters
            .iter()
            .find(|p| p.name == registry::IF_INPUT)
            .map(|p| self.resolve(p));
        if input.is_some_and(|v| truthy(&v)) {
            registry::IF_TRUE_EXIT
        } else {
            registry::IF_FALSE_EXIT
        }
    }

    /// Into a workTask: a frame at its STARTSTATE.
    fn call_work_task(&mut self, node: &UTaskNode) -> Flow {
        let Some(start) = self
            .plan
            .work_task(&node.name)
            .and_then(|w| w.graph.start())
            .map(|n| n.id)
        else {
            return Flow::Stop(err(
                format!("workTask `{}` has no STARTSTATE", node.name),
                Severity::Unrecoverable,
                Some(node.id),
            ));
        };
        if self.stack.len() > 64 {
            return Flow::Stop(err(
                "workTasks nested too deep",
                Severity::Unrecoverable,
                Some(node.id),
            ));
        }
        self.stack.push(Frame {
            work_task: Some(node.name.clone()),
            node: start,
        });
        Flow::Exit(registry::NEXT_EXIT)
    }

    /// A uTask to run, with its parameters resolved.
    fn run_utask(&mut self, node: &UTaskNode) -> Step {
        let Some(spec) = self.registry.utask(&node.name) else {
            return err(
                format!("unknown uTask kind `{}`", node.name),
                Severity::Unrecoverable,
                Some(node.id),
            );
        };
        let params = node
            .parameters
            .iter()
            .map(|p| (p.name.clone(), self.resolve(p)))
            .collect();
        self.trace.push((node.id, spec.name.to_string()));
        Step::Run(Call {
            node: node.id,
            work_task: self.stack.last().and_then(|f| f.work_task.clone()),
            kind: spec.name.to_string(),
            params,
            cancelling: self.mode == Mode::Cancelling,
        })
    }

    /// A parameter's value: the named plan variable's, or the literal.
    fn resolve(&self, p: &Parameter) -> String {
        match self.vars.get(&p.value) {
            Some((_, v)) => v.clone(),
            None => p.value.clone(),
        }
    }
}

/// An IF's input is true when it is a non-zero number or a non-empty text other than false.
pub fn truthy(v: &str) -> bool {
    let t = v.trim();
    if let Ok(x) = t.parse::<f64>() {
        return x != 0.0;
    }
    !(t.is_empty() || t.eq_ignore_ascii_case("false"))
}

/// Where walking the flow goes from a node: on along an exit, or it stops with a step.
enum Flow {
    Exit(u32),
    Stop(Step),
}
