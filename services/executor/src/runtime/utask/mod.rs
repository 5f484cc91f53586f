//! One module per uTask kind (thesis §6.2.2: "uTasks are functions utilising the HAL"): each
//! declares its catalogue entry — name, Resource, parameters with their types and defaults,
//! return values — and how it begins: what it sends, and which wait ([`Active`]) follows. What a
//! wait does with what it meets (the HAL's answers, pause, continue, abort, deadlines) is the
//! runtime's, shared by every kind that waits that way. Adding a kind: a file here and its line
//! in `catalogue::KINDS`.

pub(crate) use super::*;
pub(crate) use tasks::model::ParamType as T;
pub(crate) use tasks::registry::{ParamSpec as P, UTaskSpec};

/// What beginning a uTask gives: the wait that follows, `None` when it is already done, or
/// the error (§5.7.4) with its severity.
pub(crate) type Begun = Result<Option<Active>, (String, Severity)>;

/// A uTask kind: its catalogue entry and how it begins.
#[derive(Debug)]
pub struct UTaskKind {
    pub spec: UTaskSpec,
    pub(crate) begin: fn(&mut Executor, &Call, f64, &mut Vec<Output>) -> Begun,
}

pub(crate) mod base_stop;
pub(crate) mod goto_object;
pub(crate) mod goto_pose;
pub(crate) mod greet;
pub(crate) mod ptu_point;
pub(crate) mod ptu_point_at;
pub(crate) mod ptu_point_object;
pub(crate) mod ptu_point_random;
pub(crate) mod random_goto;
pub(crate) mod send_remote_action;
pub(crate) mod sleep;
pub(crate) mod take_picture;
pub(crate) mod template;
pub(crate) mod texture_image_poses;
pub(crate) mod texture_stitch;
pub(crate) mod wm_query;
pub(crate) mod wm_read_write;
