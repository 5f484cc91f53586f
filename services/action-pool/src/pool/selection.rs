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

    /// Eq. 5.1 over every candidate in one pass over the dense rows, with the costs just answered
    /// taken in first; the explanation keeps the [`EXPLAINED`] best candidates in full (and the
    /// winner and the running Action) and the number of all.
    pub(super) fn decide(&mut self, why: &str, now: f64, out: &mut Vec<Output>) {
        self.sync_rows();
        let running = self.running.as_ref().map(|r| r.action);
        let policy = self.config.policy;
        self.take_costs();
        let d = &self.dense;
        debug_assert!(
            self.rows_match_stats(),
            "selection's copy of the kinds' statistics is stale (a change not marked by stat_changed)"
        );
        let t_ave_c = self.t_ave.mean.max(f64::MIN_POSITIVE);
        let rows = Rows::new(
            d,
            running.and_then(|r| d.row(r)),
            Consts {
                policy,
                wind_up: if running.is_some() {
                    self.config.wind_up
                } else {
                    (0.0, 0.0)
                },
                aging: self.config.aging_per_s,
                now,
                t_ave_c,
                inv_t_ave: 1.0 / t_ave_c,
            },
        );
        let mut kept = std::mem::take(&mut self.kept);
        kept.clear();
        weigh_candidates(&rows, &mut kept, policy, d.layout());
        let considered = kept.considered;
        let mut winner = kept.winner.map(|(_, _, i)| i);
        if policy == Policy::Roulette {
            winner = roulette(&kept.scores, &mut self.rng).map(|k| kept.score_rows[k]);
        }
        kept.seeds.clear();
        kept.seeds.extend(kept.best.iter().map(|(_, i)| *i));
        kept.seeds.sort_unstable();
        kept.seed_layout = Some(d.layout());
        // The explanation: the best candidates, the winner and the running Action, in pool order.
        let mut winner_rows: Vec<usize> = kept.seeds.clone();
        winner_rows.extend(winner);
        if let Some(r) = running.and_then(|r| self.dense.row(r))
            && considered > 0
        {
            winner_rows.push(r);
        }
        winner_rows.sort_unstable();
        winner_rows.dedup();
        self.kept = kept;
        let winner = winner.map(|i| self.dense.ids[i]);
        self.explain(why, now, winner_rows, running, considered, winner);
        self.status_changed = true;
        self.act_on(winner, running, now, out);
    }

    /// The costs just answered, merged into the dense rows (sorted first when they did not come
    /// back in the order asked, the pool's id order).
    fn take_costs(&mut self) {
        let mut costs = std::mem::take(&mut self.incoming_costs);
        if !self.dense.merge_costs(&costs, self.costs_asked_at) {
            costs.sort_by_key(|c| c.action);
            let sorted = self.dense.merge_costs(&costs, self.costs_asked_at);
            debug_assert!(sorted);
        }
        drop(costs);
    }

    /// Whether selection's copy of each kind's statistics, and each row's, is what the stats say.
    fn rows_match_stats(&self) -> bool {
        let (d, stats) = (&self.dense, &self.stats);
        stats.len() == d.kind_time.len()
            && stats.iter().enumerate().all(|(k, s)| {
                (d.kind_time[k].0.to_bits(), d.kind_time[k].1.to_bits())
                    == (s.time.mean.to_bits(), s.time.variance.to_bits())
                    && d.kind_bonus[k].to_bits()
                        == (EXPLORATION_WEIGHT / ((1 + s.chosen) as f64).sqrt()).to_bits()
            })
            && (0..d.ids.len()).all(|i| {
                let known = (d.kind[i] as usize) < d.kind_time.len();
                d.flags[i] & dense::LIVE == 0 || (d.flags[i] & dense::KNOWN != 0) == known
            })
            && (0..d.ids.len()).all(|i| {
                d.kind_time.get(d.kind[i] as usize).is_none_or(|&(m, v)| {
                    (d.tp[i].to_bits(), d.tv[i].to_bits()) == (m.to_bits(), v.to_bits())
                })
            })
    }

    /// The explanation of this selection: the terms of `rows` (the best candidates, the winner
    /// and the running Action, in pool order); the oldest explanations dropped past the limits.
    fn explain(
        &mut self,
        why: &str,
        now: f64,
        rows: Vec<usize>,
        running: Option<ActionId>,
        considered: usize,
        winner: Option<ActionId>,
    ) {
        let wind_up = if running.is_some() {
            self.config.wind_up
        } else {
            (0.0, 0.0)
        };
        let mut candidates = std::mem::take(&mut self.spare_terms);
        candidates.clear();
        for i in rows {
            if let Some(t) = self.terms_of(i, running, now, wind_up) {
                candidates.push(t);
            }
        }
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
    }

    /// Starts the winner, or pre-empts the running Action for it.
    fn act_on(
        &mut self,
        winner: Option<ActionId>,
        running: Option<ActionId>,
        now: f64,
        out: &mut Vec<Output>,
    ) {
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

/// Weighs every candidate of `rows` into `kept`: the last selection's best first (while the rows
/// are where they were: with the lowest kept score high from the start, the bound rules out more
/// of the rest), then the rows in chunks.
fn weigh_candidates(rows: &Rows<'_>, kept: &mut Kept, policy: Policy, layout: u64) {
    // The roulette weighs every candidate in the pool's order, so it takes no seeds; nor does
    // a pool whose candidates all fit in the explanation (nothing is ruled out there).
    let mut seeded = std::mem::take(&mut kept.seeded);
    seeded.clear();
    if policy != Policy::Roulette && rows.n > EXPLAINED && kept.seed_layout == Some(layout) {
        for &i in &kept.seeds {
            if i < rows.n && rows.candidate(i) {
                seeded.push(i);
            }
        }
    }
    kept.considered += seeded.len();
    for &i in &seeded {
        kept.weigh(rows, i);
    }
    // The rows go by in chunks: a first pass over a chunk, with no branch, marks its
    // candidates and those the bound test cannot rule out with the lowest kept score as it
    // was when the chunk began (it only grows, so this rules out no more than the test does
    // row by row); the second weighs only those.
    let mut next_seed = 0;
    let mut c = 0;
    while c < rows.n {
        let end = (c + CHUNK).min(rows.n);
        let (mut cands, mut open) = if end - c == CHUNK && kept.full() {
            rows.filter(c, kept.lowest())
        } else {
            let mut cands = 0u32;
            for i in c..end {
                cands |= u32::from(rows.candidate(i)) << (i - c);
            }
            (cands, cands)
        };
        // The seeds in this chunk (in row order) were weighed and counted already.
        while let Some(&i) = seeded.get(next_seed)
            && i < end
        {
            let bit = 1u32 << (i - c);
            cands &= !bit;
            open &= !bit;
            next_seed += 1;
        }
        kept.considered += cands.count_ones() as usize;
        while open != 0 {
            let i = c + open.trailing_zeros() as usize;
            open &= open - 1;
            kept.weigh(rows, i);
        }
        c = end;
    }
    kept.seeded = seeded;
}

/// What one selection weighs every row with.
#[derive(Debug, Clone, Copy)]
struct Consts {
    policy: Policy,
    /// The wind-up (t_w, v_w) of every row but the running Action's; zero when none runs.
    wind_up: (f64, f64),
    aging: f64,
    now: f64,
    /// t_ave, kept above zero, and its inverse.
    t_ave_c: f64,
    inv_t_ave: f64,
}

/// The dense rows as one selection reads them.
struct Rows<'a> {
    n: usize,
    flags: &'a [u8],
    kinds: &'a [u32],
    tp: &'a [f64],
    tv: &'a [f64],
    base_p: &'a [f64],
    added: &'a [f64],
    cost_mean: &'a [f64],
    cost_var: &'a [f64],
    kind_bonus: &'a [f64],
    /// The largest bonus any kind gets (zero unless exploratory).
    bonus_hi: f64,
    running_row: usize,
    k: Consts,
}

impl<'a> Rows<'a> {
    fn new(d: &'a dense::Dense, running_row: Option<usize>, k: Consts) -> Self {
        let n = d.ids.len();
        Self {
            n,
            flags: &d.flags[..n],
            kinds: &d.kind[..n],
            tp: &d.tp[..n],
            tv: &d.tv[..n],
            base_p: &d.base_p[..n],
            added: &d.added[..n],
            cost_mean: &d.cost_mean[..n],
            cost_var: &d.cost_var[..n],
            kind_bonus: &d.kind_bonus,
            bonus_hi: if k.policy == Policy::Exploratory {
                d.max_bonus
            } else {
                0.0
            },
            running_row: running_row.unwrap_or(usize::MAX),
            k,
        }
    }

    /// Whether row `i` is weighed at all: live and selectable (or running), its cost known and
    /// reachable (or its position irrelevant), of a kind with statistics.
    #[inline]
    fn candidate(&self, i: usize) -> bool {
        let f = self.flags[i];
        f & dense::LIVE != 0
            && (f & dense::SELECTABLE != 0 || i == self.running_row)
            && f & (dense::IRRELEVANT | dense::REACHABLE) != 0
            && f & dense::KNOWN != 0
    }

    /// Row `i`'s priority after aging (without aging, the default, `added` is not read).
    #[inline]
    fn priority(&self, i: usize) -> f64 {
        if self.k.aging == 0.0 {
            self.base_p[i]
        } else {
            self.base_p[i] + self.k.aging * (self.k.now - self.added[i]).max(0.0)
        }
    }

    /// The first pass over the [`CHUNK`] rows from `c`, against the lowest kept score `m`: the
    /// rows that are candidates (a bit mask), and those of them the bound test cannot rule out.
    /// exp(−x) ≤ 1 / q(x), q = 1 + x + x²/2 + x³/6 for x ≥ 0, and t ≥ t_lo = t_p + t_r + t_w: a
    /// row whose p + bonus + 1/q stays below `m` is neither explained nor the winner. Every term
    /// is the exact test's, or a bound of it (the largest bonus), so it rules out no row the
    /// exact test keeps; the running Action's row (whose wind-up is zero) is left to that test.
    #[inline]
    fn filter(&self, c: usize, m: f64) -> (u32, u32) {
        if self.k.aging == 0.0 {
            self.filter_with::<false>(c, m)
        } else {
            self.filter_with::<true>(c, m)
        }
    }

    /// [`Self::filter`] written with no branch, so that it runs as vector operations.
    #[inline(always)]
    fn filter_with<const AGING: bool>(&self, c: usize, m: f64) -> (u32, u32) {
        let flags = &self.flags[c..c + CHUNK];
        let (tp, cost_mean) = (&self.tp[c..c + CHUNK], &self.cost_mean[c..c + CHUNK]);
        let (base_p, added) = (&self.base_p[c..c + CHUNK], &self.added[c..c + CHUNK]);
        let mut cand = [0u8; CHUNK];
        const NEEDED: u8 = dense::LIVE | dense::SELECTABLE | dense::KNOWN;
        for j in 0..CHUNK {
            let f = flags[j];
            let costed = f & (dense::IRRELEVANT | dense::REACHABLE) != 0;
            cand[j] = u8::from((f & NEEDED == NEEDED) & costed);
        }
        let mut open = [0u8; CHUNK];
        for j in 0..CHUNK {
            // Every load unconditional and every choice a select.
            let (f, cm) = (flags[j], cost_mean[j]);
            let t_r = if f & dense::IRRELEVANT != 0 { 0.0 } else { cm };
            let t_lo = tp[j] + t_r + self.k.wind_up.0;
            let x = t_lo * self.k.inv_t_ave;
            let q = 1.0 + x * (1.0 + x * (0.5 + x * (1.0 / 6.0)));
            let aged = if AGING {
                self.k.aging * (self.k.now - added[j]).max(0.0)
            } else {
                0.0
            };
            let p = base_p[j] + aged + self.bonus_hi;
            let ruled_out = (t_lo >= 0.0) & (q * (m - p) > 1.0 + 1e-9);
            open[j] = cand[j] & u8::from(!ruled_out);
        }
        let (mut cands, mut open) = (bits(&cand), bits(&open));
        if (c..c + CHUNK).contains(&self.running_row) {
            let bit = 1u32 << (self.running_row - c);
            let is = if self.candidate(self.running_row) {
                bit
            } else {
                0
            };
            cands = (cands & !bit) | is;
            open = (open & !bit) | is;
        }
        (cands, open)
    }
}

/// What one selection keeps while it weighs the rows (reused by the next, so it allocates none).
#[derive(Debug, Clone, Default)]
pub(super) struct Kept {
    /// The [`EXPLAINED`] best (score, row), a min-heap by score (ties: the later row lower).
    best: Vec<(f64, usize)>,
    /// The best by §5.2 greedy: (score, running, row).
    winner: Option<(f64, bool, usize)>,
    considered: usize,
    /// The roulette's scores and their rows, in the pool's order.
    scores: Vec<f64>,
    score_rows: Vec<usize>,
    /// The last selection's best rows (in row order) and the rows' layout they belong to.
    seeds: Vec<usize>,
    seed_layout: Option<u64>,
    /// Scratch: the seeds that were candidates.
    seeded: Vec<usize>,
}

impl Kept {
    fn clear(&mut self) {
        self.best.clear();
        self.winner = None;
        self.considered = 0;
        self.scores.clear();
        self.score_rows.clear();
    }

    fn full(&self) -> bool {
        self.best.len() == EXPLAINED && self.scores.is_empty()
    }

    /// The lowest kept score (the heap is full).
    fn lowest(&self) -> f64 {
        self.best[0].0
    }

    /// Weighs candidate row `i` by eq. 5.1: t = t_p + t_r + t_w + √(v_p + v_r + v_w), λ = p +
    /// exp(−t / t_ave) (+ the exploratory bonus), unless its bound rules it out first.
    #[inline]
    fn weigh(&mut self, r: &Rows<'_>, i: usize) {
        let k = &r.k;
        let is_running = i == r.running_row;
        let (t_r, v_r) = if r.flags[i] & dense::IRRELEVANT == 0 {
            (r.cost_mean[i], r.cost_var[i])
        } else {
            (0.0, 0.0)
        };
        let (t_w, v_w) = if is_running { (0.0, 0.0) } else { k.wind_up };
        let p = r.priority(i);
        let bonus = if k.policy == Policy::Exploratory {
            r.kind_bonus[r.kinds[i] as usize]
        } else {
            0.0
        };
        let t_lo = r.tp[i] + t_r + t_w;
        if k.policy != Policy::Roulette && self.best.len() == EXPLAINED && t_lo >= 0.0 {
            // The bound test of [`Rows::filter`], exact and with the lowest kept score as it is
            // now: when p + bonus + 1/q(x) < m the exponential is not needed.
            let x = t_lo * k.inv_t_ave;
            let q = 1.0 + x * (1.0 + x * (0.5 + x * (1.0 / 6.0)));
            if q * (self.best[0].0 - p - bonus) > 1.0 + 1e-9 {
                return;
            }
        }
        let t = t_lo + (r.tv[i] + v_r + v_w).max(0.0).sqrt();
        let score = p + (-t / k.t_ave_c).exp() + bonus;
        // §5.2 greedy: the highest; ties go to the running Action, then the oldest (the order
        // rows are weighed in does not matter).
        let better = match self.winner {
            None => true,
            Some((s, running, row)) => {
                score > s
                    || (score == s
                        && (is_running && !running || (is_running == running && i < row)))
            }
        };
        if better {
            self.winner = Some((score, is_running, i));
        }
        if k.policy == Policy::Roulette {
            self.scores.push(score);
            self.score_rows.push(i);
        }
        keep_best(&mut self.best, score, i);
    }
}

/// Rows per chunk of selection's first pass.
const CHUNK: usize = 16;

/// The bit mask of [`CHUNK`] bytes that are each 0 or 1 (byte `j` to bit `j`).
#[inline(always)]
fn bits(b: &[u8; CHUNK]) -> u32 {
    let mut mask = 0;
    for (h, half) in b.chunks_exact(8).enumerate() {
        let mut w = [0u8; 8];
        w.copy_from_slice(half);
        // Each byte's low bit moved to bit 56 + its index, then shifted down.
        let gathered = (u64::from_le_bytes(w).wrapping_mul(0x0102_0408_1020_4080) >> 56) as u32;
        mask |= gathered << (8 * h);
    }
    mask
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
    } else if worse(best[0], (score, i)) {
        // The lowest replaced: the new one sinks to its place, the children it passes moving up
        // into the hole it leaves.
        let item = (score, i);
        let n = best.len();
        let mut p = 0;
        loop {
            let l = 2 * p + 1;
            if l >= n {
                break;
            }
            let c = if l + 1 < n && worse(best[l + 1], best[l]) {
                l + 1
            } else {
                l
            };
            if !worse(best[c], item) {
                break;
            }
            best[p] = best[c];
            p = c;
        }
        best[p] = item;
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
        h.pool.user_paused = false;
        // Two selections: the second (the Resource elsewhere, every cost changed; the first's
        // winner running, its kind chosen once more) weighs the first's best first.
        for round in 0..2 {
            let now = 5.0 + round as f64;
            if round == 1 {
                for (k, c) in costs.iter_mut().enumerate() {
                    c.mean = (c.mean * 7.3 + k as f64) % 80.0;
                }
            }
            assert!(h.pool.dense.merge_costs(&costs, now), "costs in id order");
            let running = h.pool.running().map(|r| r.action);
            let wind_up = if running.is_some() {
                h.pool.config.wind_up
            } else {
                (0.0, 0.0)
            };
            // The reference, from what the pool shows.
            let reference = reference_terms(&h.pool, now, wind_up, running, policy);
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
            kept.extend(running.filter(|_| !reference.is_empty()));
            kept.extend(expected);
            kept.sort_unstable();
            kept.dedup();

            let mut out = Vec::new();
            h.pool.decide("test", now, &mut out);
            let e = h.pool.explanations().last().expect("explained");
            prop_assert_eq!(e.winner, expected, "round {}", round);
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
        }
        Ok(())
    }

    /// Eq. 5.1's terms of every reachable candidate, from what the pool shows of it.
    fn reference_terms(
        pool: &ActionPool,
        now: f64,
        wind_up: (f64, f64),
        running: Option<ActionId>,
        policy: Policy,
    ) -> Vec<Terms> {
        pool.actions()
            .filter_map(|a| {
                let c = pool.cost_of(a.id).filter(|c| c.reachable)?;
                let s = pool.kind_stats(&a.info.file)?;
                Some(Terms::evaluate(
                    a.id,
                    a.task,
                    a.kind,
                    pool.effective_priority(a, now),
                    (s.time.mean, s.time.variance),
                    (c.mean, c.variance),
                    wind_up,
                    running == Some(a.id),
                    s.chosen,
                    pool.t_ave(),
                    policy,
                ))
            })
            .collect()
    }

    /// An answer is taken in whole when it is in id order (as asked), with blocks for rows in a
    /// row and single estimates around a removed Action; out of order anywhere, even past the
    /// last row, it is refused, and sorted it is taken in whole.
    #[test]
    fn an_answer_is_taken_in_whole_in_id_order_and_refused_out_of_it() {
        let mut h = crate::common::H::new();
        h.check_journal = false;
        h.cmd(Command::PausePool).expect("paused");
        let ids: Vec<u64> = (0..40)
            .map(|k| h.add_action(crate::common::action_at(&format!("A{}", k % 3), k as f64)))
            .collect();
        let gone = ids[13];
        h.cmd(Command::RemoveAction(gone)).expect("removed");
        h.pool.sync_rows();
        let answer = |ids: &[u64]| -> Vec<Cost> {
            ids.iter()
                .map(|&id| Cost {
                    action: id,
                    mean: id as f64 * 0.5,
                    variance: 0.25,
                    reachable: id % 5 != 0,
                })
                .collect()
        };
        let costs = answer(&ids);
        assert!(h.pool.dense.merge_costs(&costs, 1.0));
        for c in &costs {
            if c.action == gone {
                assert_eq!(
                    h.pool.cost_of(c.action),
                    None,
                    "a removed Action has no cost"
                );
            } else {
                assert_eq!(h.pool.cost_of(c.action).as_ref(), Some(c));
            }
        }
        let mut late = answer(&[ids[0], ids[1], ids[39] + 100, ids[2]]);
        assert!(
            !h.pool.dense.merge_costs(&late, 2.0),
            "out of order past the last row"
        );
        let mut shuffled = answer(&ids);
        shuffled.swap(3, 30);
        assert!(!h.pool.dense.merge_costs(&shuffled, 2.0));
        for c in &mut shuffled {
            c.mean += 1.0;
        }
        shuffled.sort_by_key(|c| c.action);
        assert!(h.pool.dense.merge_costs(&shuffled, 2.0));
        for c in shuffled.iter().filter(|c| c.action != gone) {
            assert_eq!(h.pool.cost_of(c.action).as_ref(), Some(c));
        }
        late.sort_by_key(|c| c.action);
        assert!(h.pool.dense.merge_costs(&late, 3.0));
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
