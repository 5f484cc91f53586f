//! What one side of a conversation knows of the other's life.

use std::collections::VecDeque;

use crate::Life;

/// How many ended lives a peer remembers, to recognise their late messages.
const REMEMBERED: usize = 8;

/// What a message's life says about its sender.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Seen {
    /// The life we know: the message is current.
    Known,
    /// A life not seen before: the peer started. `restarted` when an earlier life was known —
    /// whatever that life held is gone, and the owner of the desired state sends it all again.
    New { restarted: bool },
    /// A life that ended (a later one was seen, or its death): its message is history, ignored.
    Stale,
}

/// One peer's lives, as messages and presence announcements reveal them.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Peer {
    current: Option<Life>,
    ended: VecDeque<Life>,
}

impl Peer {
    pub fn new() -> Self {
        Self::default()
    }

    /// The life of a message from the peer (or of its presence announcement).
    pub fn observe(&mut self, life: Life) -> Seen {
        if self.current == Some(life) {
            return Seen::Known;
        }
        if self.ended.contains(&life) {
            return Seen::Stale;
        }
        let restarted = self.current.is_some() || !self.ended.is_empty();
        if let Some(old) = self.current.replace(life) {
            self.retire(old);
        }
        Seen::New { restarted }
    }

    /// The peer died (its node's lock was released): its life ends. Returns that life, if one was
    /// known.
    pub fn gone(&mut self) -> Option<Life> {
        let old = self.current.take()?;
        self.retire(old);
        Some(old)
    }

    /// The life the peer lives now, when one is known.
    pub fn life(&self) -> Option<Life> {
        self.current
    }

    fn retire(&mut self, life: Life) {
        if self.ended.len() == REMEMBERED {
            self.ended.pop_front();
        }
        self.ended.push_back(life);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const A: Life = Life::from_raw(11);
    const B: Life = Life::from_raw(22);
    const C: Life = Life::from_raw(33);

    #[test]
    fn the_first_life_is_new_and_then_known() {
        let mut p = Peer::new();
        assert_eq!(p.observe(A), Seen::New { restarted: false });
        assert_eq!(p.observe(A), Seen::Known);
        assert_eq!(p.life(), Some(A));
    }

    #[test]
    fn a_second_life_is_a_restart_and_the_first_lifes_late_messages_are_stale() {
        let mut p = Peer::new();
        p.observe(A);
        assert_eq!(p.observe(B), Seen::New { restarted: true });
        assert_eq!(
            p.observe(A),
            Seen::Stale,
            "a late message of the ended life"
        );
        assert_eq!(p.observe(B), Seen::Known);
    }

    #[test]
    fn after_a_death_the_dead_life_is_stale_and_the_next_is_a_restart() {
        let mut p = Peer::new();
        p.observe(A);
        assert_eq!(p.gone(), Some(A));
        assert_eq!(p.life(), None);
        assert_eq!(p.gone(), None, "told twice, it died once");
        assert_eq!(p.observe(A), Seen::Stale);
        assert_eq!(p.observe(B), Seen::New { restarted: true });
    }

    #[test]
    fn only_the_last_few_ended_lives_are_remembered() {
        let mut p = Peer::new();
        p.observe(C);
        for i in 100..=100 + REMEMBERED as u64 {
            p.observe(Life::from_raw(i));
        }
        assert_eq!(p.observe(Life::from_raw(100)), Seen::Stale);
        // C was pushed out: seen again it counts as a new life (the peer still resynchronises).
        assert_eq!(p.observe(C), Seen::New { restarted: true });
    }
}
