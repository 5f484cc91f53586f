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
    let (px, py) = (need(p, "x").map_err(bad)?, need(p, "y").map_err(bad)?);
    let z = num(p, "z").map_err(bad)?.unwrap_or(1.2);
    let at = |id| PtuRequest::PointAt {
        id,
        x: px,
        y: py,
        z,
    };
    Ok(Some(point(x, at, now, out)))
}
