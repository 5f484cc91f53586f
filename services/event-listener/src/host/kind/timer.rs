//! The `timer` EL kind: fires every threshold [s].

use super::*;

pub(crate) const KIND: ElKind = ElKind {
    spec: ElKindSpec {
        name: "timer",
        description: "fires every threshold [s]",
        needs_object: false,
    },
    watches_world: false,
    fires,
};

fn fires(l: &Look<'_>, m: &mut Memory) -> Vec<Option<u64>> {
    let threshold = l.threshold;
    let watched = l.watched;
    let now = l.now;
    let mut fired = Vec::new();
    let period = threshold.max(1e-3);
    let since = m.last_fire.unwrap_or(l.started);
    if now - since >= period {
        m.last_fire = Some(now);
        fired.push(watched);
    }
    fired
}
