//! The `state_violated` EL kind: causal-link protection (§5.6): the object's existence fell below
//! threshold.

use super::*;

pub(crate) const KIND: ElKind = ElKind {
    spec: ElKindSpec {
        name: "state_violated",
        description: "causal-link protection (§5.6): the object's existence fell below threshold",
        needs_object: true,
    },
    watches_world: true,
    fires,
};

fn fires(l: &Look<'_>, m: &mut Memory) -> Vec<Option<u64>> {
    let threshold = l.threshold;
    let watched = l.watched;
    let world = l.world;
    let mut fired = Vec::new();
    if let Some(id) = watched {
        let existence = world.object(id).map_or(0.0, |o| o.existence);
        if existence < threshold {
            if m.fired.insert(id) {
                fired.push(Some(id));
            }
        } else {
            m.fired.remove(&id);
        }
    }
    fired
}
