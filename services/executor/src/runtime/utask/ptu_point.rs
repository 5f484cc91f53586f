//! The `ptu_point` uTask: turn the PTU to pan, tilt and zoom.

use super::*;

pub(crate) const KIND: UTaskKind = UTaskKind {
    spec: UTaskSpec {
        name: "ptu_point",
        resource: "ptu",
        description: "turn the PTU to pan, tilt and zoom",
        params: &[
            P::required("pan", T::Double, "[rad]"),
            P::required("tilt", T::Double, "[rad]"),
            P::optional("zoom", T::Double, "zoom factor, 1 = widest"),
        ],
        returns: &[],
    },
    begin,
};

fn begin(x: &mut Executor, call: &Call, now: f64, out: &mut Vec<Output>) -> Begun {
    let p = &call.params;
    let (pan, tilt) = (need(p, "pan").map_err(bad)?, need(p, "tilt").map_err(bad)?);
    let zoom = num(p, "zoom").map_err(bad)?.unwrap_or(1.0);
    let to = |id| PtuRequest::Point {
        id,
        pan,
        tilt,
        zoom,
    };
    Ok(Some(point(x, to, now, out)))
}
