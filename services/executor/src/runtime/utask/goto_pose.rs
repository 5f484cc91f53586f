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
    let (gx, gy) = (need(p, "x").map_err(bad)?, need(p, "y").map_err(bad)?);
    let theta = num(p, "theta").map_err(bad)?;
    let tolerance = num(p, "tolerance").map_err(bad)?.unwrap_or(0.1);
    let goto = |id| BaseRequest::Goto {
        id,
        x: gx,
        y: gy,
        theta,
        tolerance,
    };
    Ok(Some(drive(x, goto, now, out)))
}
