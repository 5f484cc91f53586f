//! The pool commands the ELs' responses send, kept until each pool has answered them
//! (ARCHITECTURE.md, "Conversations"): ids unique across the event-listener's lives, sent again
//! with a growing wait (the pool answers a repeat as it answered the first and does not apply it
//! twice), at once to a pool's new life, and given up after two minutes. A pool is named as the
//! ELs' responses name it: `ptu` on this robot, `mary/ptu` on another (through the bridges,
//! docs/bridge.md), to which the event-listener names itself with its robot. No IO: the shell
//! puts what this returns on the wire.

use std::collections::HashMap;

use ipc_types::ReplyStatus;
use ipc_types::pool::{PoolCommand, PoolReply};
use peer_protocol::{Due, Life, Peer, Pending, RequestIds, Retry, Seen};

/// Who the ELs' commands come from, as the pools see it.
pub const SENDER: &str = "event-listener";

/// Sent again after 2 s, doubling to 16 s, given up after two minutes [robot s].
pub const RETRY: Retry = Retry::backoff(2.0, 16.0).giving_up(120.0);

/// What a pool's answer or a deadline means.
#[derive(Debug, Clone, PartialEq)]
pub enum Note {
    /// The pool refused command `id`.
    Refused { pool: String, id: u64, why: String },
    /// The pool did not answer command `id` in `waited` seconds; it is no longer sent.
    GaveUp { pool: String, id: u64, waited: f64 },
}

/// The ELs' commands to the pools that are not answered yet.
#[derive(Debug)]
pub struct Orders {
    life: u64,
    ids: RequestIds,
    pending: Pending<u64, (String, PoolCommand)>,
    pools: HashMap<String, Peer>,
    /// How it names itself to another robot's pool (`rolloottori/event-listener`).
    remote_sender: String,
}

impl Orders {
    /// The orders of life `life` of robot `robot`'s event-listener.
    pub fn new(life: Life, robot: &str) -> Self {
        Self {
            life: life.get(),
            ids: RequestIds::new(life),
            pending: Pending::new(),
            pools: HashMap::new(),
            remote_sender: format!("{robot}/{SENDER}"),
        }
    }

    /// Gives `cmd` this life's next id and keeps it until `pool` answers; returns it to send.
    pub fn order(&mut self, pool: &str, mut cmd: PoolCommand, now: f64) -> PoolCommand {
        cmd.life = self.life;
        cmd.id = self.ids.next_id();
        cmd.attempt = 0;
        let sender = if pool.contains('/') {
            &self.remote_sender
        } else {
            SENDER
        };
        cmd.sender = ipc_types::Name::new(sender);
        self.pending
            .sent(cmd.id, (pool.to_string(), cmd.clone()), now, RETRY);
        cmd
    }

    /// A pool's reply (every reply of the pool is heard): the command it answers is done.
    pub fn answered(&mut self, r: &PoolReply) -> Option<Note> {
        if r.sender.as_str() != SENDER && r.sender.as_str() != self.remote_sender {
            return None;
        }
        let (pool, _) = self.pending.answered(r.id)?;
        (r.status == ReplyStatus::Rejected).then(|| Note::Refused {
            pool,
            id: r.id,
            why: r.message.as_str().to_string(),
        })
    }

    /// A pool announced life `life`: a new one gets every command not answered yet, at once.
    pub fn presence(&mut self, pool: &str, life: Life, now: f64) -> Vec<(String, PoolCommand)> {
        let seen = self
            .pools
            .entry(pool.to_string())
            .or_default()
            .observe(life);
        if seen != (Seen::New { restarted: true }) {
            return Vec::new();
        }
        let keys: Vec<u64> = self
            .pending
            .iter()
            .filter(|(_, (p, _))| p == pool)
            .map(|(k, _)| k)
            .collect();
        keys.into_iter()
            .filter_map(|k| {
                let attempt = self.pending.again(k, now)?;
                self.resend(k, attempt)
            })
            .collect()
    }

    /// The commands whose deadlines passed: to send again, and the ones given up.
    pub fn due(&mut self, now: f64) -> (Vec<(String, PoolCommand)>, Vec<Note>) {
        let mut again = Vec::new();
        let mut notes = Vec::new();
        for d in self.pending.due(now) {
            match d {
                Due::Resend { key, attempt } => again.extend(self.resend(key, attempt)),
                Due::GaveUp {
                    key,
                    value: (pool, _),
                    waited,
                } => notes.push(Note::GaveUp {
                    pool,
                    id: key,
                    waited,
                }),
            }
        }
        (again, notes)
    }

    fn resend(&self, key: u64, attempt: u32) -> Option<(String, PoolCommand)> {
        let (pool, cmd) = self.pending.get(key)?;
        let mut cmd = cmd.clone();
        cmd.attempt = attempt;
        Some((pool.clone(), cmd))
    }

    /// Whether a command to `pool` is unanswered: only then are its replies listened to.
    pub fn waits_on(&self, pool: &str) -> bool {
        self.pending.iter().any(|(_, (p, _))| p == pool)
    }

    /// The earliest deadline [robot s].
    pub fn poll_timeout(&self) -> Option<f64> {
        self.pending.poll_timeout()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::pool::PoolCommandKind;

    fn track() -> PoolCommand {
        PoolCommand {
            kind: PoolCommandKind::AddAction.into(),
            file: "TrackHuman.xml".into(),
            ..Default::default()
        }
    }

    fn reply(id: u64, status: ReplyStatus) -> PoolReply {
        PoolReply {
            id,
            sender: ipc_types::Name::new(SENDER),
            status: status.into(),
            ..Default::default()
        }
    }

    #[test]
    fn a_command_is_sent_again_marked_as_a_repeat_until_the_pool_answers() {
        let mut o = Orders::new(Life::from_raw(5), "rolloottori");
        assert!(!o.waits_on("ptu"));
        let sent = o.order("ptu", track(), 0.0);
        assert!(o.waits_on("ptu") && !o.waits_on("base"));
        assert_eq!((sent.attempt, sent.life), (0, 5));
        let (again, _) = o.due(2.0);
        assert_eq!(again.len(), 1);
        assert_eq!((again[0].1.id, again[0].1.attempt), (sent.id, 1));
        assert_eq!(o.answered(&reply(sent.id, ReplyStatus::Duplicate)), None);
        assert!(o.due(100.0).0.is_empty(), "answered: never again");
        assert!(!o.waits_on("ptu"), "nothing to hear from it");
        assert_eq!(
            o.answered(&reply(sent.id, ReplyStatus::Ok)),
            None,
            "a second answer"
        );
    }

    #[test]
    fn a_new_life_of_the_pool_gets_what_is_unanswered_at_once() {
        let mut o = Orders::new(Life::from_raw(5), "rolloottori");
        let sent = o.order("ptu", track(), 0.0);
        o.order("base", track(), 0.0);
        assert!(
            o.presence("ptu", Life::from_raw(1), 0.5).is_empty(),
            "first seen"
        );
        let again = o.presence("ptu", Life::from_raw(2), 0.6);
        assert_eq!(again.len(), 1, "only the PTU pool's");
        assert_eq!((again[0].0.as_str(), again[0].1.id), ("ptu", sent.id));
    }

    #[test]
    fn a_refusal_is_reported_and_an_unanswered_command_given_up_after_two_minutes() {
        let mut o = Orders::new(Life::from_raw(5), "rolloottori");
        let sent = o.order("ptu", track(), 0.0);
        let mut t = 0.0;
        let mut notes = Vec::new();
        while notes.is_empty() {
            t = o.poll_timeout().expect("pending");
            notes = o.due(t).1;
        }
        assert!(t >= 120.0, "{t}");
        assert!(matches!(notes[0], Note::GaveUp { id, .. } if id == sent.id));
        let refused = o.order("base", track(), t);
        let note = o.answered(&PoolReply {
            message: "no such file".into(),
            ..reply(refused.id, ReplyStatus::Rejected)
        });
        assert!(matches!(
            note,
            Some(Note::Refused { pool, .. }) if pool == "base"
        ));
    }

    /// An order to another robot's pool names the event-listener with its robot, and that
    /// pool's reply to that name answers it.
    #[test]
    fn an_order_to_another_robots_pool_names_this_robot_and_its_reply_answers_it() {
        let mut o = Orders::new(Life::from_raw(5), "rolloottori");
        let sent = o.order("mary/ptu", track(), 0.0);
        assert_eq!(sent.sender.as_str(), "rolloottori/event-listener");
        assert!(o.waits_on("mary/ptu") && !o.waits_on("ptu"));
        let (again, _) = o.due(2.0);
        assert_eq!(again[0].0, "mary/ptu");
        let mut r = reply(sent.id, ReplyStatus::Ok);
        r.sender = ipc_types::Name::new("mary/event-listener");
        assert_eq!(o.answered(&r), None);
        assert!(
            o.waits_on("mary/ptu"),
            "a reply to MARY's own event-listener"
        );
        r.sender = ipc_types::Name::new("rolloottori/event-listener");
        assert_eq!(o.answered(&r), None);
        assert!(!o.waits_on("mary/ptu"), "answered");
    }
}
