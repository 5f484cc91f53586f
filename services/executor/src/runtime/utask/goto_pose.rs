//! The `goto_pose` uTask: drive the base to a pose.

use super::*;

pub(crate) const KIND: UTaskKind = UTaskKind {
    spec: UTaskSpec {
        name: "goto_pose",
        resource: "base",
        description: "drive the base to a pose",
        params: &[
            P::required("x", T::Double, "[m] in the world frame"),
            P::required("y", T::Double, "[m] in the world frame"),
            P::optional("theta", T::Double, "[rad]; absent: any heading"),
            P::optional("tolerance", T::Double, "[m] how close is there"),
        ],
        returns: &[],
    },
    begin,
};

fn begin(x: &mut Executor, call: &Call, now: f64, out: &mut Vec<Output>) -> Begun {
    let p = &call.params;
    let bad = |m: String| (m, Severity::Recoverable);
    let id = x.command_id();
    let req = BaseRequest::Goto {
        id,
        x: need(p, "x").map_err(bad)?,
        y: need(p, "y").map_err(bad)?,
        theta: num(p, "theta").map_err(bad)?,
        tolerance: num(p, "tolerance").map_err(bad)?.unwrap_or(0.1),
    };
    out.push(Output::Base(req));
    Ok(Some(motion(id, Some(req), None, now)))
}
