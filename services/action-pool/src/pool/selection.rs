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
        self.sync_rows();
        let running = self.running.as_ref().map(|r| r.action);
        // In the same pass: whether every candidate's cost is fresh enough to decide on.
        let (targets, all_fresh) = self.dense.targets(running, now, self.config.cost_reuse_s);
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

    /// Eq. 5.1 over every candidate in one pass over the dense rows, the costs just answered
    /// merged in on the way; the explanation keeps the [`EXPLAINED`] best candidates in full (and
    /// the winner and the running Action) and the number of all.
    pub(super) fn decide(&mut self, why: &str, now: f64, out: &mut Vec<Output>) {
        self.sync_rows();
        let running = self.running.as_ref().map(|r| r.action);
        let wind_up = if running.is_some() {
            self.config.wind_up
        } else {
            (0.0, 0.0)
        };
        let aging = self.config.aging_per_s;
        let (t_ave, policy) = (self.t_ave.mean, self.config.policy);
        let t_ave_c = t_ave.max(f64::MIN_POSITIVE);
        let inv_t_ave = 1.0 / t_ave_c;
        // Costs come back in the order asked, the pool's id order: merged in this same pass.
        let mut costs = std::mem::take(&mut self.incoming_costs);
        if !costs.is_sorted_by_key(|c| c.action) {
            costs.sort_by_key(|c| c.action);
        }
        let asked_at = self.costs_asked_at;
        let (mut scores, mut score_rows) = std::mem::take(&mut self.spare_scores);
        scores.clear();
        score_rows.clear();
        let mut best = std::mem::take(&mut self.spare_best);
        best.clear();
        let (mut winner, mut winner_score, mut winner_running) = (None, f64::NEG_INFINITY, false);
        let mut considered = 0usize;
        self.dense.merge_costs(&costs, asked_at);
        let d = &self.dense;
        let stats = &self.stats;
        let n = d.ids.len();
        let (ids, flags, kinds) = (&d.ids[..n], &d.flags[..n], &d.kind[..n]);
        let (base_p, added) = (&d.base_p[..n], &d.added[..n]);
        let (cost_mean, cost_var) = (&d.cost_mean[..n], &d.cost_var[..n]);
        let running_id = running.unwrap_or(ActionId::MAX);
        for i in 0..n {
            let (f, id) = (flags[i], ids[i]);
            let is_running = id == running_id;
            if f & dense::LIVE == 0 || (f & dense::SELECTABLE == 0 && !is_running) {
                continue;
            }
            let (t_r, v_r) = if f & dense::IRRELEVANT != 0 {
                (0.0, 0.0)
            } else if f & dense::REACHABLE != 0 {
                (cost_mean[i], cost_var[i])
            } else {
                // Unreachable, or not estimated yet: not a candidate this time.
                continue;
            };
            let Some(s) = stats.get(kinds[i] as usize) else {
                continue;
            };
            let (t_w, v_w) = if is_running { (0.0, 0.0) } else { wind_up };
            let p = base_p[i] + aging * (now - added[i]).max(0.0);
            let bonus = match policy {
                Policy::Exploratory => EXPLORATION_WEIGHT / ((1 + s.chosen) as f64).sqrt(),
                Policy::Greedy | Policy::Roulette => 0.0,
            };
            considered += 1;
            let t_lo = s.time.mean + t_r + t_w;
            if policy != Policy::Roulette && best.len() == EXPLAINED && t_lo >= 0.0 {
                // exp(−x) ≤ 1 / q(x), q = 1 + x + x²/2 + x³/6, for x ≥ 0, and t ≥ t_lo: when
                // even that bound cannot reach the lowest kept score m (p + bonus + 1/q < m, that
                // is q·(m − p − bonus) > 1, with a margin for rounding), the candidate is neither
                // explained nor the winner, and its exponential is not needed.
                let x = t_lo * inv_t_ave;
                let q = 1.0 + x * (1.0 + x * (0.5 + x * (1.0 / 6.0)));
                if q * (best[0].0 - p - bonus) > 1.0 + 1e-9 {
                    continue;
                }
            }
            let t = t_lo + (s.time.variance + v_r + v_w).max(0.0).sqrt();
            let score = p + (-t / t_ave_c).exp() + bonus;
            // §5.2 greedy: the highest; ties go to the running Action, then the oldest.
            if score > winner_score || (score == winner_score && is_running && !winner_running) {
                (winner, winner_score, winner_running) = (Some(i), score, is_running);
            }
            if policy == Policy::Roulette {
                scores.push(score);
                score_rows.push(i);
            }
            keep_best(&mut best, score, i);
        }
        if policy == Policy::Roulette {
            winner = roulette(&scores, &mut self.rng).map(|k| score_rows[k]);
        }
        // The explanation: the best candidates, the winner and the running Action, in pool order.
        let mut rows: Vec<usize> = best.iter().map(|(_, i)| *i).collect();
        rows.extend(winner);
        if let Some(r) = running.and_then(|r| self.dense.row(r))
            && considered > 0
        {
            rows.push(r);
        }
        rows.sort_unstable();
        rows.dedup();
        let mut candidates = std::mem::take(&mut self.spare_terms);
        candidates.clear();
        for i in rows {
            if let Some(t) = self.terms_of(i, running, now, wind_up) {
                candidates.push(t);
            }
        }
        let winner = winner.map(|i| self.dense.ids[i]);
        self.spare_scores = (scores, score_rows);
        self.spare_best = best;
        self.selections += 1;
        self.explanations.push_back(Explanation {
            at: now,
            trigger: why.to_string(),
            policy: self.config.policy,
            t_ave: self.t_ave.mean,
            candidates,
            considered,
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

    /// The terms of eq. 5.1 of dense row `i` (a candidate), as the explanation keeps them.
    fn terms_of(
        &self,
        i: usize,
        running: Option<ActionId>,
        now: f64,
        wind_up: (f64, f64),
    ) -> Option<Terms> {
        let d = &self.dense;
        let id = d.ids[i];
        let f = d.flags[i];
        let (t_r, v_r) = if f & dense::IRRELEVANT != 0 {
            (0.0, 0.0)
        } else {
            (d.cost_mean[i], d.cost_var[i])
        };
        let kind = d.kind[i] as usize;
        let s = self.stats.get(kind)?;
        Some(Terms::evaluate(
            id,
            d.task[i],
            kind,
            d.base_p[i] + self.config.aging_per_s * (now - d.added[i]).max(0.0),
            (s.time.mean, s.time.variance),
            (t_r, v_r),
            wind_up,
            running == Some(id),
            s.chosen,
            self.t_ave.mean,
            self.config.policy,
        ))
    }

    // ------------------------------------------------------------------------------ execution
}

/// How many of the best candidates an explanation keeps in full.
pub const EXPLAINED: usize = 64;

/// Keeps the [`EXPLAINED`] highest scores in `best`, a min-heap by score (ties: the later row
/// goes first, so the older one stays).
#[inline]
fn keep_best(best: &mut Vec<(f64, usize)>, score: f64, i: usize) {
    if best.len() < EXPLAINED {
        best.push((score, i));
        let mut c = best.len() - 1;
        while c > 0 {
            let p = (c - 1) / 2;
            if worse(best[c], best[p]) {
                best.swap(c, p);
                c = p;
            } else {
                break;
            }
        }
    } else if score > best[0].0 {
        best[0] = (score, i);
        let mut p = 0;
        loop {
            let (l, r) = (2 * p + 1, 2 * p + 2);
            let mut m = p;
            if l < best.len() && worse(best[l], best[m]) {
                m = l;
            }
            if r < best.len() && worse(best[r], best[m]) {
                m = r;
            }
            if m == p {
                break;
            }
            best.swap(p, m);
            p = m;
        }
    }
}

/// Whether `a` ranks below `b`.
#[inline]
fn worse(a: (f64, usize), b: (f64, usize)) -> bool {
    a.0 < b.0 || (a.0 == b.0 && a.1 > b.1)
}

#[cfg(test)]
mod tests {
    //! The one-pass selection against eq. 5.1 evaluated for every candidate and chosen by
    //! [`crate::select::choose`]: the same winner, the same number weighed, and the explanation
    //! the best [`EXPLAINED`] of them with exactly their terms.

    use super::*;
    use crate::select::choose;
    use proptest::prelude::*;

    fn check(
        policy: Policy,
        aging: f64,
        t_ave: f64,
        actions: &[(f64, f64, f64, bool)],
    ) -> Result<(), TestCaseError> {
        let mut h = crate::common::H::with(PoolConfig {
            policy,
            aging_per_s: aging,
            t_ave_initial: t_ave,
            ..PoolConfig::default()
        });
        h.check_journal = false;
        h.cmd(Command::PausePool).map_err(TestCaseError::fail)?;
        let mut costs = Vec::new();
        for (k, (p, x, var, reachable)) in actions.iter().enumerate() {
            let a = tasks::model::Action {
                priority: Some(*p),
                ..crate::common::action_at(&format!("A{}", k % 7), *x)
            };
            let id = h.add_action(a);
            costs.push(Cost {
                action: id,
                mean: *x,
                variance: *var,
                reachable: *reachable,
            });
        }
        let now = 5.0;
        h.pool.dense.merge_costs(&costs, now);
        // The reference, from what the pool shows.
        let reference: Vec<Terms> = h
            .pool
            .actions()
            .filter_map(|a| {
                let c = h.pool.cost_of(a.id).filter(|c| c.reachable)?;
                let s = h.pool.kind_stats(&a.info.file)?;
                Some(Terms::evaluate(
                    a.id,
                    a.task,
                    a.kind,
                    h.pool.effective_priority(a, now),
                    (s.time.mean, s.time.variance),
                    (c.mean, c.variance),
                    (0.0, 0.0),
                    false,
                    s.chosen,
                    h.pool.t_ave(),
                    policy,
                ))
            })
            .collect();
        let mut rng = crate::select::Rng::new(1);
        let expected = choose(&reference, policy, &mut rng).map(|i| reference[i].action);
        let mut order: Vec<usize> = (0..reference.len()).collect();
        order.sort_by(|&a, &b| {
            reference[b]
                .score
                .total_cmp(&reference[a].score)
                .then(a.cmp(&b))
        });
        let mut kept: Vec<u64> = order
            .iter()
            .take(EXPLAINED)
            .map(|&i| reference[i].action)
            .collect();
        kept.sort_unstable();

        h.pool.user_paused = false;
        let mut out = Vec::new();
        h.pool.decide("test", now, &mut out);
        let e = h.pool.explanations().last().expect("explained");
        prop_assert_eq!(e.winner, expected);
        prop_assert_eq!(e.considered, reference.len());
        let explained: Vec<u64> = e.candidates.iter().map(|c| c.action).collect();
        prop_assert_eq!(&explained, &kept);
        for c in &e.candidates {
            let r = reference
                .iter()
                .find(|r| r.action == c.action)
                .expect("a candidate");
            prop_assert_eq!(c, r);
        }
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn one_pass_selection_chooses_and_explains_as_eq_5_1_over_every_candidate(
            exploratory in any::<bool>(),
            aging in prop_oneof![Just(0.0), 0.0..0.1f64],
            t_ave in 0.5..60.0f64,
            actions in prop::collection::vec(
                (-1.0..2.0f64, 0.0..80.0f64, 0.0..4.0f64, prop::bool::weighted(0.9)),
                1..200,
            ),
        ) {
            let policy = if exploratory { Policy::Exploratory } else { Policy::Greedy };
            check(policy, aging, t_ave, &actions)?;
        }
    }
}
