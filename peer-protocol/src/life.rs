//! A process's life and the request ids it hands out.

use std::hash::{BuildHasher, Hasher};

/// One life of one process: chosen at random when it starts, carried by every message it sends.
/// `0` is never chosen; on the wire it means "no life given" (a tool, a test's stand-in).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Life(u64);

impl Life {
    /// A new life: 64 random bits (the standard library's per-process random hasher keys, mixed
    /// with the process id and the time), never 0.
    pub fn random() -> Self {
        let mut h = std::collections::hash_map::RandomState::new().build_hasher();
        h.write_u32(std::process::id());
        if let Ok(t) = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH) {
            h.write_u128(t.as_nanos());
        }
        let x = seeded_rng::mix(h.finish());
        Self(if x == 0 { 1 } else { x })
    }

    /// The life a message says it comes from.
    pub const fn from_raw(raw: u64) -> Self {
        Self(raw)
    }

    pub const fn get(self) -> u64 {
        self.0
    }
}

impl std::fmt::Display for Life {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:016x}", self.0)
    }
}

/// The one source of request ids for every service: unique across the lives of a process, and
/// across processes with overwhelming probability, so a reply or a duplicate check never confuses
/// one life's request with another's. Ids count up from a point the life determines; `0` is never
/// handed out (it means "no request" on the wire).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RequestIds {
    next: u64,
}

impl RequestIds {
    /// This life's ids: they start at a point scattered over the 64-bit space by the life, so two
    /// lives' ranges overlap only if their starts fall within a few million of each other
    /// (a chance of about 2⁻⁴⁰ per pair of lives).
    pub fn new(life: Life) -> Self {
        let start = seeded_rng::mix(life.0 ^ 0x5EED_1D5E_ED1D_5EED);
        Self {
            next: if start == 0 { 1 } else { start },
        }
    }

    /// Ids 1, 2, 3, …: for state machines driven by tests before they are given a life.
    pub fn sequential() -> Self {
        Self { next: 1 }
    }

    /// The next id.
    pub fn next_id(&mut self) -> u64 {
        let id = self.next;
        self.next = self.next.wrapping_add(1);
        if self.next == 0 {
            self.next = 1;
        }
        id
    }

    /// The id [`Self::next_id`] will return (for persisting a counter).
    pub fn peek(&self) -> u64 {
        self.next
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lives_are_random_and_never_zero() {
        let lives: std::collections::BTreeSet<u64> =
            (0..1000).map(|_| Life::random().get()).collect();
        assert_eq!(lives.len(), 1000, "no two of a thousand lives alike");
        assert!(!lives.contains(&0));
    }

    #[test]
    fn request_ids_of_two_lives_do_not_meet() {
        let (a, b) = (Life::random(), Life::random());
        let mut ia = RequestIds::new(a);
        let mut ib = RequestIds::new(b);
        let first: std::collections::BTreeSet<u64> = (0..10_000).map(|_| ia.next_id()).collect();
        assert!((0..10_000).all(|_| !first.contains(&ib.next_id())));
    }

    #[test]
    fn a_restarted_process_does_not_repeat_its_first_ids() {
        // The bug this type exists for: a process whose ids restart from 1 in each life has its
        // new life's first commands taken for duplicates of its old life's.
        let old: Vec<u64> = {
            let mut ids = RequestIds::new(Life::random());
            (0..100).map(|_| ids.next_id()).collect()
        };
        let mut new = RequestIds::new(Life::random());
        assert!((0..100).all(|_| !old.contains(&new.next_id())));
    }

    #[test]
    fn ids_are_never_zero_even_when_they_wrap() {
        let mut ids = RequestIds { next: u64::MAX };
        assert_eq!(ids.next_id(), u64::MAX);
        assert_eq!(ids.next_id(), 1);
        let mut seq = RequestIds::sequential();
        assert_eq!((seq.next_id(), seq.next_id()), (1, 2));
    }
}
