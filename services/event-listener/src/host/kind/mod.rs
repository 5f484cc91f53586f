//! One module per EL kind (thesis §5.3): each declares its catalogue entry and its condition —
//! for which objects (or `None`, for kinds that watch no object) it fires now, given what it
//! remembers between loops. Hysteresis, lineages, responses and timing are the host's, the same
//! for every kind. Adding a kind: a file here and its line in `catalogue::KINDS`.

pub(crate) use super::*;
pub(crate) use tasks::registry::ElKindSpec;

/// What one evaluation of an EL sees: its threshold, the object it watches (and that object
/// when it is a person the human kinds watch alone), the world, the time, and when it started.
#[derive(Debug, Clone, Copy)]
pub struct Look<'a> {
    pub threshold: f64,
    pub watched: Option<u64>,
    pub watched_human: Option<u64>,
    pub world: &'a World,
    pub now: f64,
    pub started: f64,
}

/// An EL kind: its catalogue entry, whether it looks at every world change (the time-driven
/// kinds look only at their frequency), and its condition.
#[derive(Debug)]
pub struct ElKind {
    pub spec: ElKindSpec,
    pub watches_world: bool,
    pub(crate) fires: fn(&Look<'_>, &mut Memory) -> Vec<Option<u64>>,
}

pub(crate) mod human_entered;
pub(crate) mod human_stopped;
pub(crate) mod human_too_close;
pub(crate) mod human_too_far;
pub(crate) mod object_found;
pub(crate) mod object_moved;
pub(crate) mod random_test;
pub(crate) mod state_violated;
pub(crate) mod timer;
