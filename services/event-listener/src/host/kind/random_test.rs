//! The `random_test` EL kind: the test EL of appendix B: fires at random, with probability 1 -
//! threshold per loop.

use super::*;

pub(crate) const KIND: ElKind = ElKind {
    spec: ElKindSpec {
        name: "random_test",
        description: "the test EL of appendix B: fires at random, with probability 1 - threshold per loop",
        needs_object: false,
    },
    watches_world: false,
    fires,
};

fn fires(l: &Look<'_>, m: &mut Memory) -> Vec<Option<u64>> {
    let threshold = l.threshold;
    let watched = l.watched;
    let mut fired = Vec::new();
    let mut g = seeded_rng::SplitMix64::new(m.rng);
    let x = g.uniform();
    m.rng = g.state();
    if x >= threshold {
        fired.push(watched);
    }
    fired
}
