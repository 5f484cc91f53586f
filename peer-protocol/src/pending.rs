//! Requests waiting for their answers, each with a deadline.

use std::collections::{BTreeMap, BTreeSet};

/// When an unanswered request is sent again, and when it is given up. Times are seconds on the
/// owner's clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Retry {
    /// The first deadline, after the first send.
    pub first: f64,
    /// Each later wait is the previous one times this, up to `cap`.
    pub factor: f64,
    pub cap: f64,
    /// Given up when this long has passed since the first send with no answer, and as long has
    /// passed in the waits of the deadlines it has had (`f64::INFINITY`: never; the request is
    /// sent again for as long as it is wanted). The second condition holds a request through
    /// a clock that jumps forward: a process that starts while the simulator is down runs on
    /// its own clock from 0 until the simulator's time comes, and a request it sent meanwhile
    /// is then hundreds of seconds old at once; it is sent again instead, on its schedule.
    pub give_up: f64,
}

impl Retry {
    /// Sent again after `first`, then after twice as long each time up to `cap`, for ever.
    pub const fn backoff(first: f64, cap: f64) -> Self {
        Self {
            first,
            factor: 2.0,
            cap,
            give_up: f64::INFINITY,
        }
    }

    /// The same, given up `after` the first send.
    pub const fn giving_up(self, after: f64) -> Self {
        Self {
            give_up: after,
            ..self
        }
    }
}

/// What a deadline that passed asks of the owner.
#[derive(Debug, Clone, PartialEq)]
pub enum Due<K, V> {
    /// Send request `key` again (the same id: the receiver treats a repeat as a repeat);
    /// `attempt` counts the sends, the first being 0.
    Resend { key: K, attempt: u32 },
    /// Request `key` had no answer for `waited` seconds (through its deadlines' waits, and on
    /// the clock): it is no longer pending.
    GaveUp { key: K, value: V, waited: f64 },
}

#[derive(Debug, Clone, PartialEq)]
struct Entry<V> {
    value: V,
    first_sent: f64,
    next_at: f64,
    wait: f64,
    /// The waits of the deadlines that passed, added up.
    waited: f64,
    attempts: u32,
    retry: Retry,
}

impl<V> Entry<V> {
    /// How long the request has waited: on the clock and through its deadlines, the shorter.
    fn waited(&self, now: f64) -> f64 {
        (now - self.first_sent).min(self.waited)
    }
}

/// Requests sent and not yet answered, by key (usually the request id), and by deadline: the
/// next deadline and the ones that passed are found without a pass over every request, so a
/// peer that stays away while thousands of requests wait for it costs its owner no more per
/// wake-up than one that answers.
#[derive(Debug, Clone, PartialEq)]
pub struct Pending<K, V> {
    entries: BTreeMap<K, Entry<V>>,
    deadlines: BTreeSet<(u64, K)>,
}

impl<K, V> Default for Pending<K, V> {
    fn default() -> Self {
        Self {
            entries: BTreeMap::new(),
            deadlines: BTreeSet::new(),
        }
    }
}

/// A time as an integer of the same order (IEEE 754's total order), for the deadline index.
fn order(t: f64) -> u64 {
    let b = t.to_bits();
    if b >> 63 == 1 { !b } else { b | (1 << 63) }
}

impl<K: Ord + Copy, V> Pending<K, V> {
    pub fn new() -> Self {
        Self::default()
    }

    /// Request `key` was sent at `now`; it waits for its answer with `retry`'s deadlines.
    pub fn sent(&mut self, key: K, value: V, now: f64, retry: Retry) {
        let wait = retry.first.max(0.0);
        if let Some(old) = self.entries.insert(
            key,
            Entry {
                value,
                first_sent: now,
                next_at: now + wait,
                wait,
                waited: 0.0,
                attempts: 1,
                retry,
            },
        ) {
            self.deadlines.remove(&(order(old.next_at), key));
        }
        self.deadlines.insert((order(now + wait), key));
    }

    fn take(&mut self, key: K) -> Option<Entry<V>> {
        let e = self.entries.remove(&key)?;
        self.deadlines.remove(&(order(e.next_at), key));
        Some(e)
    }

    /// Moves `key`'s deadline to `at`.
    fn reschedule(deadlines: &mut BTreeSet<(u64, K)>, key: K, e: &mut Entry<V>, at: f64) {
        deadlines.remove(&(order(e.next_at), key));
        e.next_at = at;
        deadlines.insert((order(at), key));
    }

    /// The answer to `key` came: the request is no longer pending. `None` when it was not (a
    /// late answer after a give-up, a second answer, an answer to someone else's request).
    pub fn answered(&mut self, key: K) -> Option<V> {
        self.take(key).map(|e| e.value)
    }

    pub fn get(&self, key: K) -> Option<&V> {
        self.entries.get(&key).map(|e| &e.value)
    }

    pub fn get_mut(&mut self, key: K) -> Option<&mut V> {
        self.entries.get_mut(&key).map(|e| &mut e.value)
    }

    pub fn contains(&self, key: K) -> bool {
        self.entries.contains_key(&key)
    }

    /// How many sends request `key` has had.
    pub fn attempts(&self, key: K) -> Option<u32> {
        self.entries.get(&key).map(|e| e.attempts)
    }

    /// Withdrawn: no longer wanted (not an answer).
    pub fn remove(&mut self, key: K) -> Option<V> {
        self.take(key).map(|e| e.value)
    }

    /// The deadlines that passed by `now`: requests to send again (their next deadline set, the
    /// wait grown by the backoff) and requests given up (removed), in key order.
    pub fn due(&mut self, now: f64) -> Vec<Due<K, V>> {
        let mut out = Vec::new();
        let mut gone = Vec::new();
        let mut passed: Vec<K> = self
            .deadlines
            .iter()
            .take_while(|(at, _)| *at <= order(now))
            .map(|(_, k)| *k)
            .collect();
        passed.sort_unstable();
        for key in passed {
            let Some(e) = self.entries.get_mut(&key) else {
                continue;
            };
            e.waited += e.wait;
            if e.waited(now) >= e.retry.give_up {
                gone.push(key);
                continue;
            }
            e.wait = (e.wait * e.retry.factor.max(1.0)).min(e.retry.cap.max(e.retry.first));
            Self::reschedule(&mut self.deadlines, key, e, now + e.wait);
            out.push(Due::Resend {
                key,
                attempt: e.attempts,
            });
            e.attempts += 1;
        }
        for key in gone {
            if let Some(e) = self.take(key) {
                out.push(Due::GaveUp {
                    key,
                    waited: e.waited(now),
                    value: e.value,
                });
            }
        }
        out
    }

    /// The peer these requests went to has a new life, which knows none of them: every one is to
    /// be sent again now (their deadlines start over from the first wait). Returns their keys
    /// with the attempt each resend is.
    pub fn peer_restarted(&mut self, now: f64) -> Vec<(K, u32)> {
        self.deadlines.clear();
        let deadlines = &mut self.deadlines;
        self.entries
            .iter_mut()
            .map(|(key, e)| {
                e.wait = e.retry.first.max(0.0);
                e.next_at = now + e.wait;
                deadlines.insert((order(e.next_at), *key));
                let attempt = e.attempts;
                e.attempts += 1;
                (*key, attempt)
            })
            .collect()
    }

    /// Request `key` is to be sent again now (its peer has a new life): its deadline starts over
    /// from the first wait. Returns the attempt this send is, or `None` when it is not pending.
    pub fn again(&mut self, key: K, now: f64) -> Option<u32> {
        let e = self.entries.get_mut(&key)?;
        e.wait = e.retry.first.max(0.0);
        Self::reschedule(&mut self.deadlines, key, e, now + e.wait);
        let attempt = e.attempts;
        e.attempts += 1;
        Some(attempt)
    }

    /// The earliest deadline, for the owner's next wake-up.
    pub fn poll_timeout(&self) -> Option<f64> {
        let (_, key) = self.deadlines.first()?;
        self.entries.get(key).map(|e| e.next_at)
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    pub fn keys(&self) -> impl Iterator<Item = K> + '_ {
        self.entries.keys().copied()
    }

    pub fn iter(&self) -> impl Iterator<Item = (K, &V)> {
        self.entries.iter().map(|(k, e)| (*k, &e.value))
    }

    /// Keeps only the requests for which `keep` is true (the others are no longer wanted).
    pub fn retain(&mut self, mut keep: impl FnMut(K, &V) -> bool) {
        let deadlines = &mut self.deadlines;
        self.entries.retain(|k, e| {
            let kept = keep(*k, &e.value);
            if !kept {
                deadlines.remove(&(order(e.next_at), *k));
            }
            kept
        });
    }

    /// Drops every request (the owner's side of the conversation starts over).
    pub fn clear(&mut self) {
        self.entries.clear();
        self.deadlines.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const RETRY: Retry = Retry::backoff(1.0, 4.0);

    #[test]
    fn an_answered_request_is_no_longer_pending_and_a_second_answer_finds_nothing() {
        let mut p = Pending::new();
        p.sent(7u64, "costs", 0.0, RETRY);
        assert_eq!(p.answered(7), Some("costs"));
        assert_eq!(p.answered(7), None, "the same answer twice");
        assert!(p.due(100.0).is_empty());
    }

    #[test]
    fn an_unanswered_request_is_sent_again_with_a_growing_wait_up_to_the_cap() {
        let mut p = Pending::new();
        p.sent(1u64, (), 0.0, RETRY);
        assert_eq!(p.poll_timeout(), Some(1.0));
        assert!(p.due(0.99).is_empty(), "not before its deadline");
        assert_eq!(p.due(1.0), vec![Due::Resend { key: 1, attempt: 1 }]);
        assert_eq!(p.poll_timeout(), Some(3.0), "then 2 s");
        assert_eq!(p.due(3.0), vec![Due::Resend { key: 1, attempt: 2 }]);
        assert_eq!(p.poll_timeout(), Some(7.0), "then 4 s");
        assert_eq!(p.due(7.0), vec![Due::Resend { key: 1, attempt: 3 }]);
        assert_eq!(p.poll_timeout(), Some(11.0), "capped at 4 s");
        assert_eq!(p.attempts(1), Some(4));
    }

    #[test]
    fn a_request_is_given_up_after_its_limit_and_its_late_answer_finds_nothing() {
        let mut p = Pending::new();
        p.sent(5u64, "wanted", 10.0, RETRY.giving_up(3.0));
        assert_eq!(p.due(11.0), vec![Due::Resend { key: 5, attempt: 1 }]);
        assert_eq!(
            p.due(13.0),
            vec![Due::GaveUp {
                key: 5,
                value: "wanted",
                waited: 3.0
            }]
        );
        assert!(p.is_empty());
        assert_eq!(
            p.answered(5),
            None,
            "an answer after the deadline is ignored"
        );
        assert_eq!(p.poll_timeout(), None);
    }

    #[test]
    fn a_peers_new_life_has_every_request_sent_again_at_once() {
        let mut p = Pending::new();
        p.sent(1u64, (), 0.0, RETRY);
        p.sent(2u64, (), 0.5, RETRY);
        p.due(1.0);
        assert_eq!(p.peer_restarted(2.0), vec![(1, 2), (2, 1)]);
        assert_eq!(p.poll_timeout(), Some(3.0), "deadlines start over");
    }

    /// The deadline index against a pass over every request: the same next deadline and the
    /// same requests due, in key order, through sends, answers, resends and give-ups.
    #[test]
    fn the_deadline_index_agrees_with_a_pass_over_every_request() {
        let mut p = Pending::new();
        let mut x = 12345u64;
        let mut next = || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            x >> 33
        };
        let mut now = 0.0;
        for round in 0..2000u64 {
            now += (next() % 100) as f64 / 100.0;
            match next() % 4 {
                0 | 1 => p.sent(round, round, now, RETRY.giving_up((next() % 20) as f64)),
                2 => {
                    let k = next() % (round + 1);
                    p.answered(k);
                }
                _ => {
                    let naive: Vec<u64> = p
                        .entries
                        .iter()
                        .filter(|(_, e)| now >= e.next_at)
                        .map(|(k, _)| *k)
                        .collect();
                    let due: Vec<u64> = p
                        .due(now)
                        .into_iter()
                        .map(|d| match d {
                            Due::Resend { key, .. } | Due::GaveUp { key, .. } => key,
                        })
                        .collect();
                    let mut sorted = due.clone();
                    sorted.sort_unstable();
                    assert_eq!(sorted, naive, "round {round}");
                }
            }
            let min = p.entries.values().map(|e| e.next_at).reduce(f64::min);
            assert_eq!(p.poll_timeout(), min, "round {round}");
            assert_eq!(p.deadlines.len(), p.entries.len());
        }
    }

    /// A process that started while the simulator was down sent a request at its own 0 s; the
    /// simulator's time then comes as 416 s. The request is sent again, not given up, and is
    /// given up only once its deadlines' waits have added up to the give-up time.
    #[test]
    fn a_clock_that_jumps_forward_does_not_give_a_request_up_before_its_schedule() {
        let retry = Retry::backoff(2.0, 16.0).giving_up(120.0);
        let mut p: Pending<u64, ()> = Pending::new();
        p.sent(1, (), 0.0, retry);
        let mut now = 416.0;
        assert_eq!(p.due(now), vec![Due::Resend { key: 1, attempt: 1 }]);
        let mut resends = 1;
        loop {
            now = p.poll_timeout().expect("still pending");
            match p.due(now).as_slice() {
                [Due::Resend { .. }] => resends += 1,
                [Due::GaveUp { key: 1, waited, .. }] => {
                    assert!(*waited >= 120.0 && *waited < 140.0, "{waited}");
                    break;
                }
                other => panic!("{other:?}"),
            }
        }
        // 2, 4, 8, 16, 16, …: the same sends as with a steady clock.
        assert_eq!(resends, 9);
        assert!(
            now - 416.0 >= 118.0,
            "given up {} s after the jump",
            now - 416.0
        );
    }
}
