//! A harness that drives one pool (or several, joined by a simulated network) without any IPC:
//! a fake Resource that answers cost requests from distances and reservations at once, and an
//! executor that runs plans when told.

#![allow(dead_code)]

use std::collections::{BTreeMap, VecDeque};

use action_pool::persist::{Journaled, Key, changes, entries, header, materialize, to_xml};
use action_pool::pool::*;
use tasks::model::*;

pub fn action(name: &str) -> Action {
    Action {
        name: name.into(),
        object: None,
        id: None,
        task_id: None,
        priority: None,
        location: None,
        sigma: None,
        place: None,
        lambda: Some(0.5),
        time: Some(TimeEstimate {
            mean: 1.0,
            variance: 0.0,
        }),
        description: None,
        version: None,
        placeholder: false,
        parameters: vec![],
        el_start: vec![],
        el_final: vec![],
        remote: None,
        plan: Some(minimal_plan()),
    }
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

/// STARTSTATE → FINALSTATE: the smallest valid aPlan.
pub fn minimal_plan() -> APlan {
    APlan {
        parameters: vec![],
        return_values: vec![],
        block: None,
        graph: Graph {
            nodes: vec![flow(0, "STARTSTATE"), flow(1, "FINALSTATE")],
            connections: vec![Connection {
                from: 0,
                from_pos: 3,
                to: 1,
                to_pos: 1,
            }],
        },
        work_tasks: vec![],
    }
}

/// An Action reserving at (x, 0).
pub fn action_at(name: &str, x: f64) -> Action {
    Action {
        location: Some(vec![x, 0.0, 0.0]),
        ..action(name)
    }
}

pub fn el_add(el_id: u64) -> ElOp {
    ElOp::Add(ElAdd {
        task_id: None,
        action_id: None,
        el_id: Some(el_id),
        comment: None,
        source: ElSource::File("E.xml".into()),
    })
}

pub fn entry(file: &str, order: u32, wall: bool, last: bool) -> TaskEntry {
    TaskEntry {
        filename: Some(file.into()),
        order,
        wall,
        last,
        parameters: vec![],
    }
}

pub fn wall(order: u32) -> TaskEntry {
    TaskEntry {
        filename: None,
        order,
        wall: true,
        last: false,
        parameters: vec![],
    }
}

pub fn task(name: &str, priority: f64, entries: Vec<TaskEntry>) -> Task {
    Task {
        name: name.into(),
        id: None,
        priority,
        permanent: false,
        replay: false,
        description: None,
        targets: vec![],
        entries,
    }
}

/// The command that adds `a` alone, from `<name>.xml`, in a placeholder Task of its own.
pub fn add_alone(a: Action) -> Command {
    Command::AddAction {
        file: format!("{}.xml", a.name),
        action: a,
        task: None,
        join_set: false,
        priority: None,
        params: vec![],
        event_object: None,
        location: None,
        from_task: None,
    }
}

/// One pool with a fake Resource and executor.
pub struct H {
    pub pool: ActionPool,
    pub now: f64,
    /// Every output so far, oldest first.
    pub log: Vec<Output>,
    /// Where the fake Resource is (x).
    pub at: f64,
    next_cmd: u64,
    /// Answer cost requests and reservations by themselves.
    pub auto_resource: bool,
    /// The state as a journal of the pool's changes holds it: after every event it must be the
    /// pool's, to the byte (what the pool touched is all a record writes).
    journal: (String, BTreeMap<Key, String>, Journaled),
    /// Off for a test that journals the pool itself.
    pub check_journal: bool,
}

impl H {
    pub fn new() -> Self {
        Self::with(PoolConfig::default())
    }

    pub fn with(config: PoolConfig) -> Self {
        let pool = ActionPool::new(config);
        Self {
            journal: (
                header(&pool),
                entries(&pool).collect(),
                Journaled::of(&pool),
            ),
            check_journal: true,
            pool,
            now: 0.0,
            log: vec![],
            at: 0.0,
            next_cmd: 1,
            auto_resource: true,
        }
    }

    /// Applies an event and whatever the fake Resource answers at once.
    pub fn ev(&mut self, e: Event) -> Vec<Output> {
        let mut all = Vec::new();
        let mut queue = VecDeque::from([e]);
        while let Some(e) = queue.pop_front() {
            let out = self.pool.step(e, self.now);
            for o in &out {
                if self.auto_resource {
                    match o {
                        Output::RequestCosts { request, targets } => {
                            let costs = targets
                                .iter()
                                .map(|(id, t)| {
                                    let x = t.location.as_ref().map_or(self.at, |l| l[0]);
                                    Cost {
                                        action: *id,
                                        mean: (x - self.at).abs(),
                                        variance: 0.0,
                                        reachable: true,
                                    }
                                })
                                .collect();
                            queue.push_back(Event::Costs {
                                request: *request,
                                costs,
                            });
                        }
                        Output::Reserve { action, target } => {
                            if let Some(l) = &target.location {
                                self.at = l[0];
                            }
                            queue.push_back(Event::Reserved {
                                action: *action,
                                ok: true,
                                message: String::new(),
                            });
                        }
                        _ => {}
                    }
                }
            }
            all.extend(out);
        }
        if self.check_journal {
            let (h, e, j) = &mut self.journal;
            changes(&mut self.pool, j).apply(h, e);
            assert_eq!(
                materialize(h, e),
                to_xml(&self.pool),
                "the journal missed a change"
            );
        }
        self.log.extend(all.clone());
        all
    }

    pub fn cmd(&mut self, c: Command) -> Result<Vec<u64>, String> {
        let meta = CommandMeta {
            sender: "test".into(),
            id: self.next_cmd,
        };
        self.next_cmd += 1;
        let out = self.ev(Event::Command(meta.clone(), c));
        out.into_iter()
            .find_map(|o| match o {
                Output::Reply {
                    meta: m, result, ..
                } if m == meta => Some(result),
                _ => None,
            })
            .expect("every command is answered")
    }

    pub fn add_task(&mut self, t: Task, actions: &[(&str, Action)]) -> Vec<u64> {
        self.add_task_n(t, actions, 1)
    }

    pub fn add_task_n(&mut self, t: Task, actions: &[(&str, Action)], n: u32) -> Vec<u64> {
        let actions: BTreeMap<String, Action> = actions
            .iter()
            .map(|(f, a)| (f.to_string(), a.clone()))
            .collect();
        self.cmd(Command::AddTask {
            file: format!("{}.xml", t.name),
            task: t,
            actions,
            instances: n,
            priority: None,
            params: vec![],
            targets: vec![],
        })
        .expect("task accepted")
    }

    pub fn add_action(&mut self, a: Action) -> u64 {
        self.cmd(add_alone(a)).expect("action accepted")[0]
    }

    pub fn running(&self) -> Option<(u64, Stage)> {
        self.pool.running().map(|r| (r.action, r.stage))
    }

    pub fn running_name(&self) -> Option<String> {
        self.pool
            .running()
            .and_then(|r| self.pool.action(r.action))
            .map(|a| a.def.name.clone())
    }

    pub fn run_id(&self) -> u64 {
        self.pool
            .running()
            .and_then(|r| r.run)
            .expect("an aPlan is running")
    }

    /// Ends the running aPlan with `outcome` after `elapsed` seconds.
    pub fn finish_plan(&mut self, outcome: PlanOutcome, elapsed: f64) -> Vec<Output> {
        self.now += elapsed;
        let run = self.run_id();
        self.ev(Event::PlanResult {
            run,
            outcome,
            elapsed_s: elapsed,
        })
    }

    /// Runs the running Action to its end: aPlan succeeds, EL interactions acknowledged.
    pub fn complete(&mut self) -> String {
        let name = self.running_name().expect("something runs");
        let id = self.running().expect("running").0;
        loop {
            match self.running() {
                Some((a, Stage::ElStart)) | Some((a, Stage::ElFinal)) if a == id => {
                    self.ev(Event::ElOpsDone { action: a });
                }
                Some((a, Stage::Plan)) if a == id => {
                    self.finish_plan(PlanOutcome::Succeeded, 1.0);
                }
                _ => return name,
            }
        }
    }

    pub fn outputs_since(&self, mark: usize) -> &[Output] {
        &self.log[mark..]
    }

    pub fn names_in_pool(&self) -> Vec<String> {
        self.pool.actions().map(|a| a.def.name.clone()).collect()
    }
}

impl Default for H {
    fn default() -> Self {
        Self::new()
    }
}
