//! Mutual remote Actions chained across three pools (§5.6.1: "The mutual Actions can be chained and
//! sent to many remote APs one by one"), over a simulated network that routes what each pool sends.

use std::collections::{BTreeMap, VecDeque};

use crate::common::*;
use action_pool::pool::*;
use tasks::model::*;

/// Three pools and the messages between them; plans end only when the test says.
struct Net {
    pools: BTreeMap<String, ActionPool>,
    library: BTreeMap<String, Action>,
    now: f64,
    next_cmd: u64,
    ended: Vec<(String, TaskId, TaskOutcome)>,
}

impl Net {
    fn new(names: &[&str], library: &[(&str, Action)]) -> Self {
        Self {
            pools: names
                .iter()
                .map(|n| {
                    (
                        n.to_string(),
                        ActionPool::new(PoolConfig {
                            resource: n.to_string(),
                            ..PoolConfig::default()
                        }),
                    )
                })
                .collect(),
            library: library
                .iter()
                .map(|(f, a)| (f.to_string(), a.clone()))
                .collect(),
            now: 0.0,
            next_cmd: 1,
            ended: vec![],
        }
    }

    fn meta(&mut self, sender: &str) -> CommandMeta {
        self.next_cmd += 1;
        CommandMeta {
            sender: sender.into(),
            id: self.next_cmd,
        }
    }

    fn send(&mut self, pool: &str, e: Event) {
        let mut queue = VecDeque::from([(pool.to_string(), e)]);
        while let Some((at, e)) = queue.pop_front() {
            self.now += 0.01;
            let now = self.now;
            let out = self.pools.get_mut(&at).expect("pool").step(e, now);
            for o in out {
                match o {
                    Output::RequestCosts { request, targets } => queue.push_back((
                        at.clone(),
                        Event::Costs {
                            request,
                            costs: targets
                                .iter()
                                .map(|(id, _)| Cost {
                                    action: *id,
                                    mean: 1.0,
                                    variance: 0.0,
                                    reachable: true,
                                })
                                .collect(),
                        },
                    )),
                    Output::Reserve { action, .. } => queue.push_back((
                        at.clone(),
                        Event::Reserved {
                            action,
                            ok: true,
                            message: String::new(),
                        },
                    )),
                    Output::ElOps { action, phase, .. } if phase != ElPhase::Reverse => {
                        queue.push_back((at.clone(), Event::ElOpsDone { action }))
                    }
                    Output::AbortPlan { run } => queue.push_back((
                        at.clone(),
                        Event::PlanResult {
                            run,
                            outcome: PlanOutcome::Aborted,
                            elapsed_s: 0.0,
                        },
                    )),
                    Output::SendRemote {
                        id,
                        pool,
                        file,
                        origin,
                        params,
                        event_object,
                    } => {
                        let action = self.library[&file].clone();
                        let meta = self.meta(&at);
                        queue.push_back((at.clone(), Event::Delivered { id, result: Ok(()) }));
                        queue.push_back((
                            pool,
                            Event::Command(
                                meta,
                                Command::AddRemoteAction {
                                    file,
                                    action,
                                    origin,
                                    params,
                                    event_object,
                                },
                            ),
                        ));
                    }
                    Output::NotifyOrigin { id, origin, notice } => {
                        queue.push_back((
                            origin.pool.clone(),
                            Event::Remote {
                                action: origin.action,
                                notice,
                            },
                        ));
                        queue.push_back((at.clone(), Event::Delivered { id, result: Ok(()) }));
                    }
                    Output::RemoveRemote { id, pool, origin } => {
                        let meta = self.meta(&at);
                        queue.push_back((at.clone(), Event::Delivered { id, result: Ok(()) }));
                        queue.push_back((
                            pool,
                            Event::Command(meta, Command::RemoveRemoteAction { origin }),
                        ));
                    }
                    Output::TaskEnded { task, outcome } => {
                        self.ended.push((at.clone(), task, outcome))
                    }
                    _ => {}
                }
            }
        }
    }

    fn running(&self, pool: &str) -> Option<(String, Stage)> {
        let p = &self.pools[pool];
        p.running()
            .and_then(|r| p.action(r.action).map(|a| (a.def.name.clone(), r.stage)))
    }

    fn finish_plan(&mut self, pool: &str) {
        let run = self.pools[pool]
            .running()
            .and_then(|r| r.run)
            .expect("an aPlan runs");
        self.send(
            pool,
            Event::PlanResult {
                run,
                outcome: PlanOutcome::Succeeded,
                elapsed_s: 1.0,
            },
        );
    }
}

fn mutual(name: &str, pool: &str, file: &str) -> Action {
    Action {
        remote: Some(RemoteSpec {
            pool: pool.into(),
            filename: file.into(),
            mode: RemoteMode::Mutual,
        }),
        plan: None,
        ..action(name)
    }
}

fn chain() -> (Net, TaskId) {
    let mut net = Net::new(
        &["base", "ptu", "arm"],
        &[
            ("PtuPart.xml", mutual("Hold camera", "arm", "ArmPart.xml")),
            ("ArmPart.xml", action("Grasp")),
        ],
    );
    let meta = net.meta("test");
    net.send(
        "base",
        Event::Command(
            meta,
            Command::AddTask {
                file: "fetch.xml".into(),
                task: task("fetch", 0.5, vec![entry("BasePart.xml", 0, false, true)]),
                actions: [(
                    "BasePart.xml".to_string(),
                    mutual("Hold base", "ptu", "PtuPart.xml"),
                )]
                .into(),
                instances: 1,
                priority: None,
                params: vec![],
                targets: vec![],
            },
        ),
    );
    let task = net.pools["base"].tasks().next().expect("the Task").id;
    (net, task)
}

#[test]
fn s5_6_1_chained_mutual_actions_hold_every_resource_until_the_last_one_ran() {
    let (mut net, task) = chain();
    assert_eq!(
        net.running("base"),
        Some(("Hold base".into(), Stage::MutualHold))
    );
    assert_eq!(
        net.running("ptu"),
        Some(("Hold camera".into(), Stage::MutualHold))
    );
    assert_eq!(net.running("arm"), Some(("Grasp".into(), Stage::Plan)));
    net.finish_plan("arm");
    // Done travels back along the chain; each origin then completes.
    assert_eq!(net.running("arm"), None);
    assert_eq!(net.running("ptu"), None);
    assert_eq!(net.running("base"), None);
    assert!(
        net.ended
            .contains(&("base".into(), task, TaskOutcome::Completed { failed: 0 }))
    );
    assert!(net.pools.values().all(|p| p.actions().count() == 0));
}

#[test]
fn s5_6_1_removing_the_origin_removes_the_whole_chain() {
    let (mut net, task) = chain();
    let meta = net.meta("test");
    net.send("base", Event::Command(meta, Command::RemoveTask(task)));
    for pool in ["base", "ptu", "arm"] {
        assert_eq!(net.running(pool), None, "{pool}");
        assert_eq!(net.pools[pool].actions().count(), 0, "{pool}");
    }
}

#[test]
fn s5_6_1_an_interruption_at_the_end_of_the_chain_restarts_its_origin() {
    let (mut net, _) = chain();
    // Something more urgent takes the arm: Grasp is interrupted, "Hold camera" restarts.
    let meta = net.meta("test");
    net.send(
        "arm",
        Event::Command(
            meta,
            add_alone(Action {
                priority: Some(5.0),
                ..action("Urgent")
            }),
        ),
    );
    assert_eq!(net.running("arm"), Some(("Urgent".into(), Stage::Plan)));
    let camera = net.pools["ptu"]
        .actions()
        .find(|a| a.def.name == "Hold camera")
        .expect("kept");
    assert_eq!(camera.undone, 1, "the origin restarted");
    net.finish_plan("arm");
    assert_eq!(net.running("arm"), Some(("Grasp".into(), Stage::Plan)));
    net.finish_plan("arm");
    assert!(net.pools.values().all(|p| p.actions().count() == 0));
}
