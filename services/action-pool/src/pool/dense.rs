//! What selection reads of every Action (§5.2, eq. 5.1), kept dense beside the map: one array per
//! field, in id order, so that a selection over ten thousand Actions is a pass over a few
//! contiguous arrays rather than a walk of a tree of large records.
//!
//! The rows follow the map: every Action the pool touched ([`super::Tracked`]) is copied again
//! at the end of each step ([`super::ActionPool::step`]). The reservation cost estimates live only
//! here (the state file does not hold them). A removed Action's row is marked dead and the arrays
//! are compacted once the dead are many. The cost request's targets are kept as one shared list,
//! made again only when the candidates or their targets changed.

use std::sync::Arc;

use super::{ActionId, ActionState, Cost, Target};
use crate::select::EXPLORATION_WEIGHT;
use crate::stats::KindStats;

/// The targets of one cost request, shared (a selection asks for the same ones again and again).
pub type Targets = Arc<[(ActionId, Target)]>;

pub(crate) const LIVE: u8 = 1;
pub(crate) const SELECTABLE: u8 = 2;
pub(crate) const IRRELEVANT: u8 = 4;
pub(crate) const COSTED: u8 = 8;
pub(crate) const REACHABLE: u8 = 16;
/// A removed Action's row, until the arrays are compacted.
pub(crate) const DEAD: u8 = 32;
/// The row's kind has statistics (selection weighs no other).
pub(crate) const KNOWN: u8 = 64;

#[derive(Debug, Clone, Default)]
pub(crate) struct Dense {
    pub ids: Vec<ActionId>,
    pub flags: Vec<u8>,
    pub kind: Vec<u32>,
    pub task: Vec<u64>,
    /// Priority before aging (inherited, focus-raised).
    pub base_p: Vec<f64>,
    pub added: Vec<f64>,
    pub cost_mean: Vec<f64>,
    pub cost_var: Vec<f64>,
    /// When the estimate was asked for [s].
    pub cost_at: Vec<f64>,
    pub target: Vec<Target>,
    /// The expected aPlan time t_p of the row's kind and its variance v_p (NaN for a kind with no
    /// statistics): copies per row, so selection reads contiguous arrays and not the statistics.
    pub tp: Vec<f64>,
    pub tv: Vec<f64>,
    /// Per Action kind (indexed as the pool's statistics): t_p, v_p and the exploratory bonus.
    pub kind_time: Vec<(f64, f64)>,
    pub kind_bonus: Vec<f64>,
    /// The largest exploratory bonus of any kind (an upper bound for the rows' bound test).
    pub max_bonus: f64,
    dead: usize,
    /// Changes whenever rows move (one inserted before others, the dead compacted away).
    layout: u64,
    /// Changes whenever a row's candidacy or target does.
    version: u64,
    /// The last cost request's targets: for `(version, running)`.
    targets: Option<(u64, Option<ActionId>, Targets)>,
}

impl Dense {
    /// Copies what selection's bound test reads of kind `k`'s statistics (a new kind gets its entry).
    pub fn set_kind(&mut self, k: usize, s: &KindStats) {
        if self.kind_time.len() <= k {
            self.kind_time.resize(k + 1, (f64::NAN, f64::NAN));
            self.kind_bonus.resize(k + 1, 0.0);
        }
        let bonus = EXPLORATION_WEIGHT / ((1 + s.chosen) as f64).sqrt();
        let lowered = bonus < self.kind_bonus[k];
        self.kind_bonus[k] = bonus;
        if lowered || bonus > self.max_bonus {
            self.max_bonus = self.kind_bonus.iter().copied().fold(0.0, f64::max);
        }
        let (old, new) = (self.kind_time[k], (s.time.mean, s.time.variance));
        if (old.0.to_bits(), old.1.to_bits()) != (new.0.to_bits(), new.1.to_bits()) {
            self.kind_time[k] = new;
            let k = u32::try_from(k).unwrap_or(u32::MAX);
            for (((tp, tv), f), _) in (self.tp.iter_mut().zip(self.tv.iter_mut()))
                .zip(self.flags.iter_mut())
                .zip(&self.kind)
                .filter(|(_, kind)| **kind == k)
            {
                (*tp, *tv) = new;
                if *f & LIVE != 0 {
                    *f |= KNOWN;
                }
            }
        }
    }

    /// The live row of `id`.
    pub fn row(&self, id: ActionId) -> Option<usize> {
        let i = self.ids.binary_search(&id).ok()?;
        (self.flags[i] & LIVE != 0).then_some(i)
    }

    fn flags_of(a: &ActionState) -> u8 {
        let mut f = LIVE;
        if super::ActionPool::selectable(a) {
            f |= SELECTABLE;
        }
        if a.target.is_irrelevant() {
            f |= IRRELEVANT;
        }
        f
    }

    /// Copies what selection reads of `a` (a new Action gets a row; its cost is unknown).
    pub fn upsert(&mut self, a: &ActionState) {
        let kind = u32::try_from(a.kind).unwrap_or(u32::MAX);
        let known = if (kind as usize) < self.kind_time.len() {
            KNOWN
        } else {
            0
        };
        let flags = Self::flags_of(a) | known;
        let i = match self.ids.binary_search(&a.id) {
            Ok(i) => i,
            Err(i) => {
                if i < self.ids.len() {
                    self.layout += 1;
                }
                self.ids.insert(i, a.id);
                self.flags.insert(i, 0);
                self.kind.insert(i, kind);
                self.task.insert(i, a.task);
                self.base_p.insert(i, 0.0);
                self.added.insert(i, 0.0);
                self.cost_mean.insert(i, 0.0);
                self.cost_var.insert(i, 0.0);
                self.cost_at.insert(i, f64::NEG_INFINITY);
                self.target.insert(i, a.target);
                self.tp.insert(i, f64::NAN);
                self.tv.insert(i, f64::NAN);
                self.version += 1;
                i
            }
        };
        if self.flags[i] & DEAD != 0 {
            // A dead row revived (the same id again): its old estimate means nothing.
            self.dead -= 1;
            self.flags[i] = 0;
            self.cost_at[i] = f64::NEG_INFINITY;
        }
        let kept = self.flags[i] & (COSTED | REACHABLE);
        if (self.flags[i] & !(COSTED | REACHABLE)) != flags || self.target[i] != a.target {
            self.version += 1;
        }
        self.flags[i] = flags | kept;
        self.kind[i] = kind;
        (self.tp[i], self.tv[i]) = self
            .kind_time
            .get(kind as usize)
            .copied()
            .unwrap_or((f64::NAN, f64::NAN));
        self.task[i] = a.task;
        self.base_p[i] = a.inherited_p;
        self.added[i] = a.added_at;
        self.target[i] = a.target;
    }

    pub fn remove(&mut self, id: ActionId) {
        let Some(i) = self.row(id) else { return };
        self.flags[i] = DEAD;
        self.dead += 1;
        self.version += 1;
        if self.dead > 64 && self.dead * 2 > self.ids.len() {
            self.compact();
        }
    }

    /// Which arrangement of the rows this is: a row number kept from an earlier selection is the
    /// same row while this is unchanged.
    pub fn layout(&self) -> u64 {
        self.layout
    }

    fn compact(&mut self) {
        self.layout += 1;
        let keep: Vec<bool> = self.flags.iter().map(|f| f & LIVE != 0).collect();
        fn keep_only<T: Copy>(v: &mut Vec<T>, keep: &[bool]) {
            let mut k = keep.iter();
            v.retain(|_| *k.next().unwrap_or(&false));
        }
        keep_only(&mut self.ids, &keep);
        keep_only(&mut self.flags, &keep);
        keep_only(&mut self.kind, &keep);
        keep_only(&mut self.task, &keep);
        keep_only(&mut self.base_p, &keep);
        keep_only(&mut self.added, &keep);
        keep_only(&mut self.cost_mean, &keep);
        keep_only(&mut self.cost_var, &keep);
        keep_only(&mut self.cost_at, &keep);
        keep_only(&mut self.target, &keep);
        keep_only(&mut self.tp, &keep);
        keep_only(&mut self.tv, &keep);
        self.dead = 0;
    }

    /// The last estimate of `id`'s reservation cost.
    pub fn cost(&self, id: ActionId) -> Option<Cost> {
        let i = self.row(id)?;
        (self.flags[i] & COSTED != 0).then(|| Cost {
            action: id,
            mean: self.cost_mean[i],
            variance: self.cost_var[i],
            reachable: self.flags[i] & REACHABLE != 0,
        })
    }

    /// Takes in the estimates just answered, asked at `at`: false, having taken in only some, when
    /// they are not in id order (as asked); sorted, they are all taken in.
    #[must_use]
    pub fn merge_costs(&mut self, costs: &[Cost], at: f64) -> bool {
        let n = self.ids.len();
        let (ids, flags) = (&self.ids[..n], &mut self.flags[..n]);
        let (mean, var, when) = (
            &mut self.cost_mean[..n],
            &mut self.cost_var[..n],
            &mut self.cost_at[..n],
        );
        let (mut j, mut row, mut last) = (0, 0, 0);
        // Blocks of estimates for as many consecutive rows (an answer to a request for every
        // row, the usual case) are copied with no search and no branch.
        const BLOCK: usize = 8;
        loop {
            if let (Some(cs), Some(is)) = (costs.get(j..j + BLOCK), ids.get(row..row + BLOCK))
                && cs[0].action >= last
                && cs.iter().zip(is).all(|(c, id)| c.action == *id)
            {
                for (k, c) in cs.iter().enumerate() {
                    let r = row + k;
                    // A removed row's estimate is written too: it is never read (a row that comes
                    // back is marked not costed).
                    mean[r] = c.mean;
                    var[r] = c.variance;
                    when[r] = at;
                    let f = flags[r];
                    let reach = if c.reachable { REACHABLE } else { 0 };
                    flags[r] = if f & LIVE != 0 {
                        (f & !REACHABLE) | COSTED | reach
                    } else {
                        f
                    };
                }
                last = cs[BLOCK - 1].action;
                j += BLOCK;
                row += BLOCK;
                continue;
            }
            let Some(c) = costs.get(j) else { break };
            if c.action < last {
                return false;
            }
            while row < n && ids[row] < c.action {
                row += 1;
            }
            if row == n {
                break;
            }
            last = c.action;
            j += 1;
            if ids[row] == c.action {
                if flags[row] & LIVE != 0 {
                    mean[row] = c.mean;
                    var[row] = c.variance;
                    when[row] = at;
                    flags[row] = (flags[row] & !REACHABLE)
                        | COSTED
                        | if c.reachable { REACHABLE } else { 0 };
                }
                row += 1;
            }
        }
        // Those past every row match none, but must be in order too.
        let rest = &costs[j..];
        rest.first().is_none_or(|c| c.action >= last) && rest.is_sorted_by_key(|c| c.action)
    }

    /// Every estimate stale (the Resource moved).
    pub fn forget_cost_times(&mut self) {
        self.cost_at.fill(f64::NEG_INFINITY);
    }

    /// Whether row `i` is a candidate: live and selectable, or the running Action.
    #[inline]
    pub fn candidate(&self, i: usize, running: Option<ActionId>) -> bool {
        let f = self.flags[i];
        f & LIVE != 0 && (f & SELECTABLE != 0 || running == Some(self.ids[i]))
    }

    /// The candidates whose Resource position matters, with their targets (one shared list while
    /// they stay the same), and whether each one's estimate is younger than `reuse` at `now`.
    pub fn targets(&mut self, running: Option<ActionId>, now: f64, reuse: f64) -> (Targets, bool) {
        let mut all_fresh = reuse > 0.0;
        let mut any = false;
        for i in 0..self.ids.len() {
            if self.candidate(i, running) && self.flags[i] & IRRELEVANT == 0 {
                any = true;
                all_fresh &= self.flags[i] & COSTED != 0 && now - self.cost_at[i] <= reuse;
                if !all_fresh {
                    break;
                }
            }
        }
        if let Some((v, r, t)) = &self.targets
            && *v == self.version
            && *r == running
        {
            return (t.clone(), all_fresh && any);
        }
        let list: Targets = (0..self.ids.len())
            .filter(|&i| self.candidate(i, running) && self.flags[i] & IRRELEVANT == 0)
            .map(|i| (self.ids[i], self.target[i]))
            .collect();
        self.targets = Some((self.version, running, list.clone()));
        (list, all_fresh && any)
    }
}
