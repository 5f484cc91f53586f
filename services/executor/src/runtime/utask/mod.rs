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

/// A parameter's problem as a uTask's error: recoverable (§5.7.4; given the missing value, the
/// Action can go on).
pub(crate) fn bad(message: String) -> (String, Severity) {
    (message, Severity::Recoverable)
}

/// The object parameter `name` when it names one (above 0), else the running Action's object.
pub(crate) fn object_or_actions(
    x: &Executor,
    p: &BTreeMap<String, String>,
    name: &str,
) -> Result<Option<u64>, (String, Severity)> {
    Ok(match num(p, name).map_err(bad)? {
        Some(o) if o > 0.0 => Some(o as u64),
        _ => x.current.as_ref().and_then(|r| r.object),
    })
}

/// Sends the base request `make` builds (with a new command id) and waits for it as a motion.
pub(crate) fn drive(
    x: &mut Executor,
    make: impl FnOnce(u64) -> BaseRequest,
    now: f64,
    out: &mut Vec<Output>,
) -> Active {
    let id = x.command_id();
    let req = make(id);
    out.push(Output::Base(req));
    motion(id, HalRequest::Base(req), now)
}

/// Sends the PTU request `make` builds (with a new command id) and waits for it as a motion.
pub(crate) fn point(
    x: &mut Executor,
    make: impl FnOnce(u64) -> PtuRequest,
    now: f64,
    out: &mut Vec<Output>,
) -> Active {
    let id = x.command_id();
    let req = make(id);
    out.push(Output::Ptu(req));
    motion(id, HalRequest::Ptu(req), now)
}

/// A uTask kind: its catalogue entry and how it begins.
#[derive(Debug)]
pub struct UTaskKind {
    pub spec: UTaskSpec,
    pub(crate) begin: fn(&mut Executor, &Call, f64, &mut Vec<Output>) -> Begun,
}

pub(crate) mod arm_move;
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
