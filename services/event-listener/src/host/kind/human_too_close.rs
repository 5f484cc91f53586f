//! The `human_too_close` EL kind: a human comes nearer to the robot than threshold [m]; fires once
//! per approach.

use super::*;

pub(crate) const KIND: ElKind = ElKind {
    spec: ElKindSpec {
        name: "human_too_close",
        description: "a human comes nearer to the robot than threshold [m]; fires once per approach",
        needs_object: false,
    },
    watches_world: true,
    fires,
};

fn fires(l: &Look<'_>, m: &mut Memory) -> Vec<Option<u64>> {
    let threshold = l.threshold;
    let watched_human = l.watched_human;
    let world = l.world;
    let mut fired = Vec::new();
    for h in world
        .located_humans()
        .filter(|h| watched_human.is_none_or(|w| w == h.id))
    {
        let d = world.distance(h);
        if d < threshold {
            if m.fired.insert(h.id) {
                fired.push(Some(h.id));
            }
        } else if d > threshold * HYSTERESIS {
            m.fired.remove(&h.id);
        }
    }
    fired
}
