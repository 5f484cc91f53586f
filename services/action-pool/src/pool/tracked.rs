//! A map that remembers which of its entries were touched since it was last asked: the pool's
//! journal writes only those ([`crate::persist::Changes`]), so a change costs its own size, not
//! the pool's (docs/rules.md, "Reliability").
//!
//! Every way to reach an entry mutably marks it, whether or not it is then changed; reading goes
//! through [`std::ops::Deref`] to the plain map. What the state file does not hold (an Action's
//! cost estimate) is not kept in the map at all (see `dense.rs`).

use std::collections::{BTreeMap, BTreeSet};
use std::ops::Deref;

#[derive(Debug, Clone)]
pub struct Tracked<K: Ord + Copy, V> {
    map: BTreeMap<K, V>,
    touched: BTreeSet<K>,
    /// The group each entry is in (an Action's Task), which never changes for an entry, and the
    /// entries of each group: "every Action of Task t" without a pass over all of them.
    group_of: Option<fn(&V) -> u64>,
    groups: BTreeMap<u64, BTreeSet<K>>,
    /// A second reader's touched keys (the selection's dense rows), for a grouped map.
    rows: BTreeSet<K>,
}

impl<K: Ord + Copy, V> Default for Tracked<K, V> {
    fn default() -> Self {
        Self {
            map: BTreeMap::new(),
            touched: BTreeSet::new(),
            group_of: None,
            groups: BTreeMap::new(),
            rows: BTreeSet::new(),
        }
    }
}

impl<K: Ord + Copy, V> Deref for Tracked<K, V> {
    type Target = BTreeMap<K, V>;
    fn deref(&self) -> &BTreeMap<K, V> {
        &self.map
    }
}

impl<K: Ord + Copy, V> Tracked<K, V> {
    pub fn new() -> Self {
        Self::default()
    }

    /// A map whose entries are also found by `group_of` ([`Self::group`]).
    pub fn grouped(group_of: fn(&V) -> u64) -> Self {
        Self {
            group_of: Some(group_of),
            ..Self::default()
        }
    }

    fn mark(&mut self, k: K) {
        self.touched.insert(k);
        if self.group_of.is_some() {
            self.rows.insert(k);
        }
    }

    /// The keys touched since the last call, for the second reader (a grouped map's).
    pub fn take_rows(&mut self) -> BTreeSet<K> {
        std::mem::take(&mut self.rows)
    }

    fn ungroup(&mut self, k: &K, v: &V) {
        if let Some(f) = self.group_of {
            let g = f(v);
            if let Some(set) = self.groups.get_mut(&g) {
                set.remove(k);
                if set.is_empty() {
                    self.groups.remove(&g);
                }
            }
        }
    }

    /// The entries of group `g`, in key order (all of them, for a map made with [`Self::new`]).
    pub fn group(&self, g: u64) -> impl Iterator<Item = &V> + '_ {
        debug_assert!(self.group_of.is_some(), "a map without groups");
        self.groups
            .get(&g)
            .into_iter()
            .flatten()
            .filter_map(|k| self.map.get(k))
    }

    /// Calls `f` on every entry of group `g` that `which` picks, marking those.
    pub fn update_group(&mut self, g: u64, which: impl Fn(&V) -> bool, mut f: impl FnMut(&mut V)) {
        let Some(keys) = self.groups.get(&g) else {
            return;
        };
        for k in keys {
            if let Some(v) = self.map.get_mut(k)
                && which(v)
            {
                self.touched.insert(*k);
                self.rows.insert(*k);
                f(v);
            }
        }
    }

    pub fn get_mut(&mut self, k: &K) -> Option<&mut V> {
        if !self.map.contains_key(k) {
            return None;
        }
        self.mark(*k);
        self.map.get_mut(k)
    }

    pub fn insert(&mut self, k: K, v: V) -> Option<V> {
        self.mark(k);
        if let Some(f) = self.group_of {
            self.groups.entry(f(&v)).or_default().insert(k);
        }
        let old = self.map.insert(k, v)?;
        if let Some(f) = self.group_of
            && self.map.get(&k).is_some_and(|new| f(new) != f(&old))
        {
            self.ungroup(&k, &old);
        }
        Some(old)
    }

    pub fn remove(&mut self, k: &K) -> Option<V> {
        let v = self.map.remove(k)?;
        self.mark(*k);
        self.ungroup(k, &v);
        Some(v)
    }

    /// Keeps the entries `keep` says; the others are removed (and marked).
    pub fn retain(&mut self, mut keep: impl FnMut(&K, &V) -> bool) {
        let mut gone = Vec::new();
        self.map.retain(|k, v| {
            let kept = keep(k, v);
            if !kept {
                gone.push(*k);
            }
            kept
        });
        self.touched.extend(gone.iter().copied());
        if self.group_of.is_some() {
            self.rows.extend(gone.iter().copied());
            for set in self.groups.values_mut() {
                for k in &gone {
                    set.remove(k);
                }
            }
            self.groups.retain(|_, s| !s.is_empty());
        }
    }

    /// Calls `f` on every entry `which` picks, marking those.
    pub fn update_where(&mut self, which: impl Fn(&V) -> bool, mut f: impl FnMut(&mut V)) {
        let grouped = self.group_of.is_some();
        for (k, v) in &mut self.map {
            if which(v) {
                self.touched.insert(*k);
                if grouped {
                    self.rows.insert(*k);
                }
                f(v);
            }
        }
    }

    /// Adds entries just read from the state (a key twice keeps the last): not marked for the
    /// journal, which holds them already, but all of them the second reader's. Into an empty map
    /// the map is built at once from the sorted entries.
    pub fn load(&mut self, entries: Vec<(K, V)>) {
        if self.map.is_empty() {
            self.map = entries.into_iter().collect();
        } else {
            self.map.extend(entries);
        }
        if let Some(f) = self.group_of {
            self.groups.clear();
            for (k, v) in &self.map {
                self.groups.entry(f(v)).or_default().insert(*k);
            }
            self.rows = self.map.keys().copied().collect();
        }
    }

    /// Calls `f` on every entry to remake what the state does not hold (caches of the rest, after
    /// a load): nothing is marked for the journal, and every entry is the second reader's again.
    pub fn update_derived(&mut self, f: impl FnMut(&mut V)) {
        self.map.values_mut().for_each(f);
        if self.group_of.is_some() {
            self.rows = self.map.keys().copied().collect();
        }
    }

    /// The keys touched since the last call, and forgets them.
    pub fn take_touched(&mut self) -> BTreeSet<K> {
        std::mem::take(&mut self.touched)
    }

    /// Forgets what was touched.
    pub fn clear_touched(&mut self) {
        self.touched.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_mutable_way_in_marks_and_reading_does_not() {
        let mut m: Tracked<u64, i32> = Tracked::new();
        m.insert(1, 10);
        m.insert(2, 20);
        m.insert(3, 30);
        assert_eq!(m.take_touched(), BTreeSet::from([1, 2, 3]));
        assert_eq!(m.get(&2), Some(&20));
        assert!(m.take_touched().is_empty(), "a read marks nothing");
        *m.get_mut(&2).expect("there") += 1;
        assert!(m.get_mut(&9).is_none());
        m.retain(|k, _| *k != 3);
        assert_eq!(m.take_touched(), BTreeSet::from([2, 3]));
        m.update_where(|v| *v > 15, |v| *v += 1);
        assert_eq!(m.take_touched(), BTreeSet::from([2]));
        m.remove(&1);
        m.remove(&1);
        assert_eq!(m.take_touched(), BTreeSet::from([1]));
    }

    #[test]
    fn groups_follow_insertions_and_removals() {
        let mut m: Tracked<u64, (u64, i32)> = Tracked::grouped(|v| v.0);
        m.insert(1, (7, 10));
        m.insert(2, (8, 20));
        m.insert(3, (7, 30));
        let of = |m: &Tracked<u64, (u64, i32)>, g| m.group(g).map(|v| v.1).collect::<Vec<_>>();
        assert_eq!(of(&m, 7), vec![10, 30]);
        m.remove(&1);
        assert_eq!(of(&m, 7), vec![30]);
        m.retain(|k, _| *k != 3);
        assert!(of(&m, 7).is_empty());
        m.insert(2, (7, 21));
        assert_eq!(of(&m, 7), vec![21]);
        assert!(of(&m, 8).is_empty(), "moved to its new group");
        m.take_touched();
        m.update_group(7, |v| v.1 > 0, |v| v.1 += 1);
        assert_eq!(of(&m, 7), vec![22]);
        assert_eq!(m.take_touched(), BTreeSet::from([2]));
        m.insert(4, (8, 40));
        m.take_touched();
        m.take_rows();
        m.update_derived(|v| v.1 += 1);
        assert!(
            m.take_touched().is_empty(),
            "a cache remade is not the journal's"
        );
        assert_eq!(
            m.take_rows(),
            BTreeSet::from([2, 4]),
            "but every row is remade"
        );
        assert_eq!(of(&m, 8), vec![41]);
        m.load(vec![(6, (8, 60)), (5, (9, 50)), (6, (8, 61))]);
        assert!(
            m.take_touched().is_empty(),
            "what was read is the journal's already"
        );
        assert_eq!(m.take_rows(), BTreeSet::from([2, 4, 5, 6]));
        let mut empty: Tracked<u64, (u64, i32)> = Tracked::grouped(|v| v.0);
        empty.load(vec![(6, (8, 60)), (5, (9, 50)), (6, (8, 61))]);
        assert_eq!(
            empty.get(&6),
            Some(&(8, 61)),
            "into an empty map too, the later one"
        );
        assert_eq!(empty.take_rows(), BTreeSet::from([5, 6]));
        assert_eq!(of(&m, 8), vec![41, 61], "the later of a key twice");
        assert_eq!(of(&m, 9), vec![50]);
    }
}
