//! Model-based test: random sequences of add / remove / pause / resume / complete / fail /
//! crash-and-reload against a small reference model. The pool never loses an acknowledged Task,
//! never runs two Actions on the Resource at once, never starts an Action of a paused Task, and
//! ends every Task with an explicit outcome.

use std::collections::{BTreeMap, BTreeSet, VecDeque};

use crate::common::*;
use action_pool::persist::{
    Changes, Journaled, Key, changes, entries, from_elements, from_xml, header, materialize, to_xml,
};
use action_pool::pool::*;
use proptest::prelude::*;
use tasks::Registry;

#[derive(Debug, Clone)]
enum Op {
    /// A Task of `sets` sets of up to three Actions at x positions, `alternatives` making or-groups.
    AddTask {
        sets: Vec<Vec<(f64, bool)>>,
        el: bool,
    },
    AddLone {
        x: f64,
    },
    Remove(usize),
    Pause(usize),
    Resume(usize),
    PausePool,
    ResumePool,
    Complete,
    Fail {
        recoverable: bool,
    },
    CrashAndReload,
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        3 => (prop::collection::vec(prop::collection::vec((0.0f64..20.0, any::<bool>()), 1..4), 1..4), any::<bool>())
            .prop_map(|(sets, el)| Op::AddTask { sets, el }),
        1 => (0.0f64..20.0).prop_map(|x| Op::AddLone { x }),
        1 => (0usize..8).prop_map(Op::Remove),
        1 => (0usize..8).prop_map(Op::Pause),
        1 => (0usize..8).prop_map(Op::Resume),
        1 => Just(Op::PausePool),
        1 => Just(Op::ResumePool),
        6 => Just(Op::Complete),
        1 => any::<bool>().prop_map(|recoverable| Op::Fail { recoverable }),
        1 => Just(Op::CrashAndReload),
    ]
}

/// What the reference model knows: acknowledged Tasks, which are paused, how each ended.
#[derive(Default)]
struct Model {
    acked: Vec<u64>,
    paused: BTreeSet<u64>,
    ended: BTreeMap<u64, TaskOutcome>,
    pool_paused: bool,
}

struct Sut {
    pool: ActionPool,
    now: f64,
    next_cmd: u64,
    /// The aPlan run holding the Resource, if any.
    open_run: Option<u64>,
    /// The Action the Resource is reserved for or busy with.
    holder: Option<u64>,
    model: Model,
    /// The state as the journal holds it: its records applied to the elements.
    journal: (String, BTreeMap<Key, String>),
    journaled: Journaled,
}

impl Sut {
    fn new() -> Self {
        let pool = ActionPool::new(PoolConfig::default());
        Self {
            journal: (header(&pool), entries(&pool).collect()),
            journaled: Journaled::of(&pool),
            pool,
            now: 0.0,
            next_cmd: 1,
            open_run: None,
            holder: None,
            model: Model::default(),
        }
    }

    /// Journals what the step changed; the journal's state must be the pool's, to the byte.
    fn journal_step(&mut self) -> Result<(), TestCaseError> {
        let c = changes(&mut self.pool, &mut self.journaled);
        c.apply(&mut self.journal.0, &mut self.journal.1);
        prop_assert_eq!(
            materialize(&self.journal.0, &self.journal.1),
            to_xml(&self.pool),
            "the journal missed a change"
        );
        Ok(())
    }

    /// Delivers an event, answering the Resource and EL interactions at once, checking every
    /// output against the invariants.
    fn ev(&mut self, e: Event) -> Result<Vec<Output>, TestCaseError> {
        let mut all = Vec::new();
        let mut queue = VecDeque::from([e]);
        while let Some(e) = queue.pop_front() {
            self.now += 0.01;
            let out = self.pool.step(e, self.now);
            for o in &out {
                self.check(o)?;
                match o {
                    Output::RequestCosts { request, targets } => queue.push_back(Event::Costs {
                        request: *request,
                        costs: targets
                            .iter()
                            .map(|(id, t)| Cost {
                                action: *id,
                                mean: t.location.as_ref().map_or(0.0, |l| l[0]),
                                variance: 0.1,
                                reachable: true,
                            })
                            .collect(),
                    }),
                    Output::Reserve { action, .. } => queue.push_back(Event::Reserved {
                        action: *action,
                        ok: true,
                        message: String::new(),
                    }),
                    Output::ElOps { action, phase, .. } if *phase != ElPhase::Reverse => {
                        queue.push_back(Event::ElOpsDone { action: *action })
                    }
                    Output::AbortPlan { run } => {
                        // The executor runs the cancel routine and reports; the Resource is then free.
                        if self.open_run == Some(*run) {
                            self.open_run = None;
                        }
                        queue.push_back(Event::PlanResult {
                            run: *run,
                            outcome: PlanOutcome::Aborted,
                            elapsed_s: 0.1,
                        })
                    }
                    _ => {}
                }
            }
            all.extend(out);
            // The Resource is free whenever nothing runs.
            if self.pool.running().is_none() {
                self.holder = None;
            }
        }
        Ok(all)
    }

    fn check(&mut self, o: &Output) -> Result<(), TestCaseError> {
        let task_of = |pool: &ActionPool, a: u64| pool.action(a).map(|x| x.task);
        match o {
            Output::Reserve { action, .. } | Output::RunPlan { action, .. } => {
                // The holder may have let go earlier in this same step (its aPlan ended and the
                // next selection used costs it already had): then it runs no more and no aPlan
                // of it is open.
                let let_go = self.holder.is_some_and(|h| {
                    self.open_run.is_none() && self.pool.running().is_none_or(|r| r.action != h)
                });
                prop_assert!(
                    self.holder.is_none() || self.holder == Some(*action) || let_go,
                    "{action} given the Resource while {:?} holds it",
                    self.holder
                );
                self.holder = Some(*action);
                if let Some(t) = task_of(&self.pool, *action) {
                    prop_assert!(
                        !self.model.paused.contains(&t),
                        "Action {action} of paused Task {t} started"
                    );
                }
                prop_assert!(
                    !self.model.pool_paused,
                    "Action {action} started in a paused pool"
                );
                if let Output::RunPlan { run, .. } = o {
                    prop_assert!(self.open_run.is_none(), "two aPlans at once");
                    self.open_run = Some(*run);
                }
            }
            Output::TaskEnded { task, outcome } => {
                prop_assert!(
                    self.model.ended.insert(*task, *outcome).is_none(),
                    "Task {task} ended twice"
                );
            }
            _ => {}
        }
        Ok(())
    }

    fn cmd(&mut self, c: Command) -> Result<Result<Vec<u64>, String>, TestCaseError> {
        let meta = CommandMeta {
            sender: "model".into(),
            id: self.next_cmd,
        };
        self.next_cmd += 1;
        let out = self.ev(Event::Command(meta.clone(), c))?;
        Ok(out
            .into_iter()
            .find_map(|o| match o {
                Output::Reply {
                    meta: m, result, ..
                } if m == meta => Some(result),
                _ => None,
            })
            .expect("answered"))
    }

    fn finish_run(&mut self, outcome: PlanOutcome) -> Result<(), TestCaseError> {
        if let Some(run) = self.pool.running().and_then(|r| r.run) {
            self.open_run = None;
            self.ev(Event::PlanResult {
                run,
                outcome,
                elapsed_s: 1.0,
            })?;
        }
        Ok(())
    }

    fn known(&self, i: usize) -> Option<u64> {
        if self.model.acked.is_empty() {
            None
        } else {
            Some(self.model.acked[i % self.model.acked.len()])
        }
    }

    fn apply(&mut self, op: Op) -> Result<(), TestCaseError> {
        match op {
            Op::AddTask { sets, el } => self.add_task(&sets, el)?,
            Op::AddLone { x } => {
                let r = self.cmd(add_alone(action_at("Lone", x)))?;
                let id = r.map_err(TestCaseError::fail)?[0];
                let task = self.pool.action(id).map(|a| a.task);
                if let Some(t) = task {
                    self.model.acked.push(t);
                } else {
                    // Already executed within the same step is impossible: it needs an aPlan result.
                    prop_assert!(false, "lone Action {id} vanished");
                }
            }
            Op::Remove(i) => {
                if let Some(t) = self.known(i)
                    && !self.model.ended.contains_key(&t)
                {
                    self.cmd(Command::RemoveTask(t))?
                        .map_err(TestCaseError::fail)?;
                    prop_assert_eq!(self.model.ended.get(&t), Some(&TaskOutcome::Removed));
                }
            }
            Op::Pause(i) => {
                if let Some(t) = self.known(i)
                    && !self.model.ended.contains_key(&t)
                {
                    self.model.paused.insert(t);
                    self.cmd(Command::PauseTask(t))?
                        .map_err(TestCaseError::fail)?;
                }
            }
            Op::Resume(i) => {
                if let Some(t) = self.known(i)
                    && !self.model.ended.contains_key(&t)
                {
                    self.model.paused.remove(&t);
                    self.cmd(Command::ResumeTask(t))?
                        .map_err(TestCaseError::fail)?;
                }
            }
            Op::PausePool => {
                self.model.pool_paused = true;
                self.cmd(Command::PausePool)?.map_err(TestCaseError::fail)?;
            }
            Op::ResumePool => {
                self.model.pool_paused = false;
                self.cmd(Command::ResumePool)?
                    .map_err(TestCaseError::fail)?;
            }
            Op::Complete => self.finish_run(PlanOutcome::Succeeded)?,
            Op::Fail { recoverable } => self.finish_run(PlanOutcome::Failed {
                recoverable,
                message: "generated".into(),
            })?,
            Op::CrashAndReload => self.crash_and_reload()?,
        }
        self.journal_step()?;
        self.check_model()
    }

    /// A generated Task of `sets` (each Action's x, and whether it is an alternative of the one
    /// before), its Actions starting an EL when `el`.
    fn add_task(&mut self, sets: &[Vec<(f64, bool)>], el: bool) -> Result<(), TestCaseError> {
        let mut entries = Vec::new();
        let mut actions = BTreeMap::new();
        let mut order = 0;
        for (s, set) in sets.iter().enumerate() {
            for (i, (x, alt)) in set.iter().enumerate() {
                let file = format!("S{s}A{i}.xml");
                let mut a = action_at(&file, *x);
                if el {
                    a.el_start = vec![el_add(1)];
                }
                actions.insert(file.clone(), a);
                // An alternative shares the previous Action's order.
                if !(*alt && i > 0) {
                    order += 1;
                }
                entries.push(entry(&file, order, false, false));
            }
            order += 1;
            entries.push(wall(order));
        }
        let t = task("gen", 0.5, entries);
        let r = self.cmd(Command::AddTask {
            file: "gen.xml".into(),
            task: t,
            actions,
            instances: 1,
            priority: None,
            params: vec![],
            targets: vec![],
        })?;
        let ids = r.map_err(TestCaseError::fail)?;
        self.model.acked.extend(ids);
        Ok(())
    }

    /// The pool killed and read back from what its journal holds.
    fn crash_and_reload(&mut self) -> Result<(), TestCaseError> {
        // What recovery reads: the journal's state, not the pool's, read element by
        // element as recovery does; the whole file read at once gives the same.
        let path = std::path::Path::new("crash.xml");
        let (header, elements) = &self.journal;
        self.pool = from_elements(
            header,
            elements,
            path,
            PoolConfig::default(),
            &Registry::new(),
        )
        .map_err(|e| TestCaseError::fail(e.to_string()))?;
        let whole = from_xml(
            &materialize(header, elements),
            path,
            PoolConfig::default(),
            &Registry::new(),
        )
        .map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(to_xml(&self.pool), to_xml(&whole));
        // The new life starts its journal with what the load touched, which must be all
        // it changed.
        let full = Changes::between(elements, &self.pool);
        let mut journaled = Journaled::of(&self.pool);
        let first = changes(&mut self.pool, &mut journaled);
        let mut by_full = self.journal.clone();
        full.apply(&mut by_full.0, &mut by_full.1);
        first.apply(&mut self.journal.0, &mut self.journal.1);
        prop_assert_eq!(
            materialize(&self.journal.0, &self.journal.1),
            materialize(&by_full.0, &by_full.1),
            "the load changed more than it touched"
        );
        self.journaled = journaled;
        // The executor winds its aPlan down when its pool dies; the Resource is free again.
        self.open_run = None;
        self.holder = None;
        self.ev(Event::Tick)?;
        Ok(())
    }

    fn check_model(&self) -> Result<(), TestCaseError> {
        for t in &self.model.acked {
            if !self.model.ended.contains_key(t) {
                prop_assert!(self.pool.task(*t).is_some(), "acknowledged Task {t} lost");
            } else {
                prop_assert!(
                    self.pool.task(*t).is_none(),
                    "ended Task {t} still in the pool"
                );
            }
        }
        Ok(())
    }

    /// Resumes everything and runs the pool dry: every Task must end with an outcome.
    fn drain(&mut self) -> Result<(), TestCaseError> {
        self.model.pool_paused = false;
        self.model.paused.clear();
        self.cmd(Command::ResumePool)?
            .map_err(TestCaseError::fail)?;
        for t in self.model.acked.clone() {
            if !self.model.ended.contains_key(&t) {
                self.cmd(Command::ResumeTask(t))?
                    .map_err(TestCaseError::fail)?;
            }
        }
        for _ in 0..10_000 {
            if self.pool.running().is_none() {
                break;
            }
            self.finish_run(PlanOutcome::Succeeded)?;
        }
        prop_assert!(
            self.pool.running().is_none(),
            "still running after draining"
        );
        prop_assert_eq!(self.pool.actions().count(), 0, "Actions left behind");
        for t in &self.model.acked {
            prop_assert!(self.model.ended.contains_key(t), "Task {t} has no outcome");
        }
        Ok(())
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn random_command_sequences_keep_the_pools_promises(ops in prop::collection::vec(op(), 1..60)) {
        let mut sut = Sut::new();
        for op in ops {
            sut.apply(op)?;
        }
        sut.drain()?;
    }
}
