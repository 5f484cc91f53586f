//! The pool's full listing for `apctl` and the monitor (§5.7): Tasks, Actions and the
//! explanations of the latest selections, as the plain rows of [`ipc_types::listing`].

use ipc_types::listing::{ActionRow, CandidateRow, EndedRow, ExplanationRow, PoolListing, TaskRow};

use crate::pool::{ActionPool, TaskOutcome};
use crate::select::Explanation;

impl ActionPool {
    /// The name a person knows a kind by: its file without `.xml`.
    pub fn kind_name(&self, kind: usize) -> String {
        self.kind_names.get(kind).map_or_else(
            || format!("kind {kind}"),
            |f| f.trim_end_matches(".xml").to_string(),
        )
    }

    /// One explanation as a listing row, its candidates best first, at most `max_candidates`.
    pub fn explanation_row(&self, e: &Explanation, max_candidates: usize) -> ExplanationRow {
        let mut order: Vec<usize> = (0..e.candidates.len()).collect();
        order.sort_by(|&a, &b| e.candidates[b].score.total_cmp(&e.candidates[a].score));
        let keep: Vec<usize> = order.iter().copied().take(max_candidates).collect();
        ExplanationRow {
            at_s: e.at,
            trigger: e.trigger.clone(),
            policy: e.policy.as_str().to_string(),
            t_ave_s: e.t_ave,
            winner: e.winner,
            // The explanation keeps the best in full; the listing fewer still.
            omitted: (e.considered.max(e.candidates.len()) - keep.len()) as u64,
            candidates: keep
                .into_iter()
                .map(|i| {
                    let c = &e.candidates[i];
                    CandidateRow {
                        action: c.action,
                        task: c.task,
                        name: self.kind_name(c.kind),
                        p: c.p,
                        t_p: c.t_p,
                        v_p: c.v_p,
                        t_r: c.t_r,
                        v_r: c.v_r,
                        t_w: c.t_w,
                        v_w: c.v_w,
                        t: c.t,
                        lambda: c.lambda,
                        running: c.running,
                    }
                })
                .collect(),
        }
    }

    /// An explanation as a table a person can read.
    pub fn render_explanation(&self, e: &Explanation) -> String {
        self.explanation_row(e, usize::MAX).render()
    }

    /// The whole pool as rows; each explanation keeps its `max_candidates` best candidates.
    pub fn listing(&self, now: f64, explanations: usize, max_candidates: usize) -> PoolListing {
        let running = self.running();
        PoolListing {
            resource: self.config().resource.clone(),
            state: if self.is_robot_paused() {
                "robot paused"
            } else if self.is_paused() {
                "paused"
            } else {
                "running"
            }
            .to_string(),
            t_ave_s: self.t_ave(),
            selections: self.selections(),
            tasks: self
                .tasks()
                .map(|t| TaskRow {
                    id: t.id,
                    name: t.def.name.clone(),
                    priority: t.priority,
                    state: if t.paused {
                        "paused"
                    } else if t.finished_sets {
                        "finished"
                    } else {
                        "active"
                    }
                    .to_string(),
                    set: t.set as u32,
                    sets: if t.placeholder {
                        1
                    } else {
                        t.def.tplan().sets.len() as u32
                    },
                    placeholder: t.placeholder,
                    permanent: t.def.permanent,
                    replay: t.def.replay,
                    follows: t
                        .origin
                        .as_ref()
                        .map_or(String::new(), |(pool, task)| format!("{pool}/{task}")),
                })
                .collect(),
            actions: self
                .actions()
                .map(|a| {
                    let s = &self.stats[a.kind];
                    ActionRow {
                        id: a.id,
                        task: a.task,
                        name: a.def.name.clone(),
                        file: a.info.file.clone(),
                        priority: self.effective_priority(a, now),
                        t_p: s.time.mean,
                        v_p: s.time.variance,
                        t_r: self.cost_of(a.id).filter(|c| c.reachable).map(|c| c.mean),
                        undone: a.undone,
                        paused: a.paused.clone(),
                        placeholder: a.def.placeholder,
                        running: running
                            .filter(|r| r.action == a.id)
                            .map(|r| r.stage.as_str().to_string()),
                        place: a.def.place.as_ref().map(|p| p.join(", ")),
                        location: a.target.location,
                    }
                })
                .collect(),
            explanations: {
                let all: Vec<&Explanation> = self.explanations().collect();
                let skip = all.len().saturating_sub(explanations);
                all[skip..]
                    .iter()
                    .map(|e| self.explanation_row(e, max_candidates))
                    .collect()
            },
            ended: self
                .ended_tasks()
                .iter()
                .map(|(task, outcome)| match outcome {
                    TaskOutcome::Completed { failed } => EndedRow {
                        task: *task,
                        outcome: "completed".into(),
                        failed: *failed,
                    },
                    TaskOutcome::Removed => EndedRow {
                        task: *task,
                        outcome: "removed".into(),
                        failed: 0,
                    },
                })
                .collect(),
        }
    }
}
