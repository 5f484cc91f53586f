//! The `ptu_point_at` uTask: point the camera at a world point.

use super::*;

pub(crate) const KIND: UTaskKind = UTaskKind {
    spec: UTaskSpec {
        name: "ptu_point_at",
        resource: "ptu",
        description: "point the camera at a world point",
        params: &[
            P::required("x", T::Double, "[m]"),
            P::required("y", T::Double, "[m]"),
            P::optional("z", T::Double, "[m]; absent: camera height"),
        ],
        returns: &[],
    },
    begin,
};

fn begin(x: &mut Executor, call: &Call, now: f64, out: &mut Vec<Output>) -> Begun {
    let p = &call.params;
    let bad = |m: String| (m, Severity::Recoverable);
    let id = x.command_id();
    let req = PtuRequest::PointAt {
        id,
        x: need(p, "x").map_err(bad)?,
        y: need(p, "y").map_err(bad)?,
        z: num(p, "z").map_err(bad)?.unwrap_or(1.2),
    };
    out.push(Output::Ptu(req));
    Ok(Some(motion(id, None, Some(req), now)))
}
