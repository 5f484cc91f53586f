//! The `object_moved` EL kind: the object moved more than threshold [m] from where the EL first saw
//! it.

use super::*;

pub(crate) const KIND: ElKind = ElKind {
    spec: ElKindSpec {
        name: "object_moved",
        description: "the object moved more than threshold [m] from where the EL first saw it",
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
    // A place believed only "somewhere" (§5.4) says nothing of a move.
    if let Some(o) = watched
        .and_then(|id| world.object(id))
        .filter(|o| o.located >= LOCATED)
    {
        let first = *m.first_seen.get_or_insert((o.x, o.y));
        let moved = (o.x - first.0).hypot(o.y - first.1);
        if moved > threshold {
            if m.fired.insert(o.id) {
                fired.push(Some(o.id));
            }
        } else if moved < threshold / HYSTERESIS {
            m.fired.remove(&o.id);
        }
    }
    fired
}
