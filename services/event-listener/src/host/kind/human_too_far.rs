//! The `human_too_far` EL kind: the human farther from the robot than threshold [m]; fires once per
//! departure.

use super::*;

pub(crate) const KIND: ElKind = ElKind {
    spec: ElKindSpec {
        name: "human_too_far",
        description: "the human farther from the robot than threshold [m]; fires once per departure",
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
    let candidates: Vec<&Obj> = match watched_human {
        Some(id) => world
            .object(id)
            // Believed only "somewhere" (§5.4): neither near nor far.
            .filter(|o| o.existence >= HUMAN_EXISTENCE && o.located >= LOCATED)
            .into_iter()
            .collect(),
        None => world.located_humans().collect(),
    };
    for h in candidates {
        let d = world.distance(h);
        if d > threshold {
            if m.fired.insert(h.id) {
                fired.push(Some(h.id));
            }
        } else if d < threshold / HYSTERESIS {
            m.fired.remove(&h.id);
        }
    }
    // The watched human vanished from the model, or is no longer believed in (the detector
    // lost them): as far as anyone can be.
    if let Some(id) = watched_human
        && world
            .object(id)
            .is_none_or(|o| o.existence < HUMAN_EXISTENCE)
        && m.fired.insert(id)
    {
        fired.push(Some(id));
    }
    fired
}
