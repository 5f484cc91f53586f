//! The lives of the executor's peers — its Resource's HAL, the world model, the pools — as their
//! messages and presence announcements show them (ARCHITECTURE.md, "Conversations"). A message
//! from a life that ended is to be ignored; a peer's new life becomes the runtime's
//! [`Event::PeerRestarted`], and a new life of the executor's own pool also winds the running
//! aPlan down ([`Event::PoolGone`]: the restarted pool undoes the Action, §5.1.1). No IO.

use std::collections::HashMap;

use peer_protocol::{Life, Peer as Lives, Seen};

use crate::runtime::{Event, Peer};

/// What one message's life means.
#[derive(Debug, Clone, PartialEq)]
pub enum Heard {
    /// Current: act on the message.
    Current,
    /// From a life that ended: ignore it.
    Stale,
    /// Current, from a new life of the peer: these events first.
    Restarted(Vec<Event>),
}

/// The peers' lives, by node name.
#[derive(Debug)]
pub struct Peers {
    own_pool: String,
    lives: HashMap<String, Lives>,
}

impl Peers {
    /// For the executor of pool `own` (`base`, `ptu`).
    pub fn new(own: &str) -> Self {
        Self {
            own_pool: format!("action-pool-{own}"),
            lives: HashMap::new(),
        }
    }

    /// A message (or announcement) of life `life` from node `node`. Nodes the executor does not
    /// talk to are always current.
    pub fn heard(&mut self, node: &str, life: u64) -> Heard {
        let hal = matches!(node, "base-control" | "ptu-control" | "arm-control");
        let pool = node.strip_prefix("action-pool-");
        if !hal && pool.is_none() && node != "world-model" {
            return Heard::Current;
        }
        match self
            .lives
            .entry(node.to_string())
            .or_default()
            .observe(Life::from_raw(life))
        {
            Seen::Known | Seen::New { restarted: false } => Heard::Current,
            Seen::Stale => Heard::Stale,
            Seen::New { restarted: true } => {
                let mut events = Vec::new();
                if hal {
                    events.push(Event::PeerRestarted(Peer::Hal));
                } else if let Some(p) = pool {
                    if node == self.own_pool {
                        events.push(Event::PoolGone);
                    }
                    events.push(Event::PeerRestarted(Peer::Pool(p.to_string())));
                } else {
                    events.push(Event::PeerRestarted(Peer::World));
                }
                Heard::Restarted(events)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_peers_new_life_asks_again_and_its_old_lifes_messages_are_stale() {
        let mut p = Peers::new("base");
        assert_eq!(p.heard("world-model", 1), Heard::Current);
        assert_eq!(
            p.heard("world-model", 2),
            Heard::Restarted(vec![Event::PeerRestarted(Peer::World)])
        );
        assert_eq!(p.heard("world-model", 1), Heard::Stale);
        assert_eq!(p.heard("world-model", 2), Heard::Current);
        assert_eq!(p.heard("leg-detector", 7), Heard::Current, "not a peer");
    }

    #[test]
    fn the_own_pools_new_life_winds_the_plan_down_another_pools_does_not() {
        let mut p = Peers::new("base");
        p.heard("action-pool-base", 1);
        p.heard("action-pool-ptu", 1);
        assert_eq!(
            p.heard("action-pool-ptu", 2),
            Heard::Restarted(vec![Event::PeerRestarted(Peer::Pool("ptu".into()))])
        );
        assert_eq!(
            p.heard("action-pool-base", 2),
            Heard::Restarted(vec![
                Event::PoolGone,
                Event::PeerRestarted(Peer::Pool("base".into()))
            ])
        );
    }
}
