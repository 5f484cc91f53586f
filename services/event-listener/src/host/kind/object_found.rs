//! The `object_found` EL kind: the robot found a thing (not a person, not a wall): fires once per
//! world-model object of another kind whose existence rises above threshold — what the object
//! search agent writes when a known object shows in the PTU's pictures (§7.1.2).

use super::*;

pub(crate) const KIND: ElKind = ElKind {
    spec: ElKindSpec {
        name: "object_found",
        description: "a thing (not a person, not a wall) is found: fires once per object whose existence rises above threshold",
        needs_object: false,
    },
    watches_world: true,
    fires,
};

/// Kinds that are no thing found: people, walls, the world model's own two objects, and the
/// robot's own parts (an arm's tool tip).
const NO_FINDS: [&str; 5] = [
    "human",
    ipc_types::world::WALL_SEGMENT,
    "world",
    "robot",
    "arm_tool",
];

fn fires(l: &Look<'_>, m: &mut Memory) -> Vec<Option<u64>> {
    let present: BTreeSet<u64> = (l.world.objects.iter())
        .filter(|o| !NO_FINDS.contains(&o.kind.as_str()))
        .filter(|o| o.existence >= l.threshold)
        .map(|o| o.id)
        .collect();
    let mut fired = Vec::new();
    for id in &present {
        if m.fired.insert(*id) {
            fired.push(Some(*id));
        }
    }
    // A thing lost can be found again.
    m.fired.retain(|id| present.contains(id));
    fired
}
