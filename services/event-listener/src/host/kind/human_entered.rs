//! The `human_entered` EL kind: a human appears: fires once per human whose existence rises above
//! threshold.

use super::*;

pub(crate) const KIND: ElKind = ElKind {
    spec: ElKindSpec {
        name: "human_entered",
        description: "a human appears: fires once per human whose existence rises above threshold",
        needs_object: false,
    },
    watches_world: true,
    fires,
};

fn fires(l: &Look<'_>, m: &mut Memory) -> Vec<Option<u64>> {
    let threshold = l.threshold;
    let world = l.world;
    let mut fired = Vec::new();
    let present: BTreeSet<u64> = world
        .humans()
        .filter(|h| h.existence >= threshold.max(HUMAN_EXISTENCE))
        .map(|h| h.id)
        .collect();
    for id in &present {
        if m.fired.insert(*id) {
            fired.push(Some(*id));
        }
    }
    // A human who left can enter again.
    m.fired.retain(|id| present.contains(id));
    fired
}
