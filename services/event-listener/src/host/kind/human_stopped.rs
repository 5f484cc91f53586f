//! The `human_stopped` EL kind: a human near the robot stands still for threshold [s].

use super::*;

pub(crate) const KIND: ElKind = ElKind {
    spec: ElKindSpec {
        name: "human_stopped",
        description: "a human near the robot stands still for threshold [s]",
        needs_object: false,
    },
    watches_world: true,
    fires,
};

fn fires(l: &Look<'_>, m: &mut Memory) -> Vec<Option<u64>> {
    let threshold = l.threshold;
    let watched_human = l.watched_human;
    let world = l.world;
    let now = l.now;
    let mut fired = Vec::new();
    for h in world
        .humans()
        .filter(|h| watched_human.is_none_or(|w| w == h.id))
    {
        if h.speed < STILL_SPEED {
            let since = *m.still_since.entry(h.id).or_insert(now);
            if now - since >= threshold && m.fired.insert(h.id) {
                fired.push(Some(h.id));
            }
        } else if h.speed > STILL_SPEED * HYSTERESIS {
            m.still_since.remove(&h.id);
            m.fired.remove(&h.id);
        }
    }
    fired
}
