//! Selection (§5.2, eq. 5.1): when one is wanted, the costs asked in one batch (or reused while
//! fresh), the choice by the policy with its explanation, and pre-emption of the running Action.

use super::*;

impl ActionPool {
    /// Runs a wanted selection; false when none was wanted or it has to wait.
    pub(super) fn maybe_select(&mut self, now: f64, out: &mut Vec<Output>) -> bool {
        let Some(why) = self.select_wanted.clone() else {
            return false;
        };
        if self.is_paused() {
            return false;
        }
        if let Some(r) = &self.running
            && (r.abort.is_some() || matches!(r.stage, Stage::ElFinal | Stage::MutualHold))
        {
            // Not interruptible now: select again when it ends.
            return false;
        }
        if self.pending_costs.is_some() {
            self.reselect_after_costs = true;
            self.select_wanted = None;
            return false;
        }
        self.select_wanted = None;
        let running = self.running.as_ref().map(|r| r.action);
        let reuse = self.config.cost_reuse_s;
        // In the same pass: whether every candidate's cost is fresh enough to decide on.
        let mut all_fresh = reuse > 0.0;
        let targets: Vec<(ActionId, Target)> = self
            .actions
            .values()
            .filter(|a| (running == Some(a.id) || Self::selectable(a)) && !a.target.is_irrelevant())
            .inspect(|a| all_fresh &= a.cost.is_some() && now - a.cost_at <= reuse)
            .map(|a| (a.id, a.target))
            .collect();
        if targets.is_empty() || all_fresh {
            self.decide(&why, now, out);
        } else {
            let request = self.next_request;
            self.next_request += 1;
            self.pending_costs = Some((request, why));
            self.costs_asked_at = now;
            out.push(Output::RequestCosts { request, targets });
        }
        true
    }

    pub(super) fn on_costs(
        &mut self,
        request: u64,
        costs: Vec<Cost>,
        now: f64,
        out: &mut Vec<Output>,
    ) {
        let Some((pending, why)) = self.pending_costs.clone() else {
            return;
        };
        if pending != request {
            return;
        }
        self.pending_costs = None;
        self.incoming_costs = costs;
        if self.reselect_after_costs {
            self.reselect_after_costs = false;
            self.want_selection(&why);
        }
        if self.running.as_ref().is_some_and(|r| r.abort.is_some()) || self.is_paused() {
            return;
        }
        self.decide(&why, now, out);
    }

    pub(super) fn decide(&mut self, why: &str, now: f64, out: &mut Vec<Output>) {
        let running = self.running.as_ref().map(|r| r.action);
        let wind_up = if running.is_some() {
            self.config.wind_up
        } else {
            (0.0, 0.0)
        };
        let aging = self.config.aging_per_s;
        let (t_ave, policy) = (self.t_ave.mean, self.config.policy);
        let mut candidates = std::mem::take(&mut self.spare_terms);
        candidates.clear();
        candidates.reserve(self.actions.len());
        // Costs come back in the order asked, the pool's id order: merged in this same pass.
        let mut costs = std::mem::take(&mut self.incoming_costs);
        if !costs.is_sorted_by_key(|c| c.action) {
            costs.sort_by_key(|c| c.action);
        }
        let mut ci = 0;
        let asked_at = self.costs_asked_at;
        let stats = &self.stats;
        for a in self.actions.untracked_mut() {
            while ci < costs.len() && costs[ci].action < a.id {
                ci += 1;
            }
            if ci < costs.len() && costs[ci].action == a.id {
                a.cost = Some(costs[ci]);
                a.cost_at = asked_at;
                ci += 1;
            }
            let is_running = running == Some(a.id);
            if !is_running && !Self::selectable(a) {
                continue;
            }
            let (t_r, v_r) = if a.target.is_irrelevant() {
                (0.0, 0.0)
            } else {
                match a.cost {
                    Some(c) if c.reachable => (c.mean, c.variance),
                    // Unreachable, or not estimated yet: not a candidate this time.
                    _ => continue,
                }
            };
            let s = &stats[a.kind];
            candidates.push(Terms::evaluate(
                a.id,
                a.task,
                a.kind,
                a.inherited_p + aging * (now - a.added_at).max(0.0),
                (s.time.mean, s.time.variance),
                (t_r, v_r),
                wind_up,
                is_running,
                s.chosen,
                t_ave,
                policy,
            ));
        }
        let winner =
            choose(&candidates, self.config.policy, &mut self.rng).map(|i| candidates[i].action);
        self.selections += 1;
        self.explanations.push_back(Explanation {
            at: now,
            trigger: why.to_string(),
            policy: self.config.policy,
            t_ave: self.t_ave.mean,
            candidates,
            winner,
        });
        self.explanation_terms += self.explanations.back().map_or(0, |e| e.candidates.len());
        while self.explanations.len() > 1
            && (self.explanations.len() > self.config.explanations.max(1)
                || self.explanation_terms > self.config.explanation_terms)
        {
            if let Some(old) = self.explanations.pop_front() {
                self.explanation_terms -= old.candidates.len();
                self.spare_terms = old.candidates;
            }
        }
        self.status_changed = true;
        match (winner, running) {
            (Some(w), Some(r)) if w == r => {}
            (Some(_), Some(_)) => {
                // Pre-empted (§7.2.5 step 4): undone, and selection runs again once it has wound down.
                self.abort_running(AbortThen::Requeue, now, out);
                self.want_selection("pre-empted");
            }
            (Some(w), None) => self.start(w, now, out),
            (None, _) => {}
        }
    }

    // ------------------------------------------------------------------------------ execution
}
