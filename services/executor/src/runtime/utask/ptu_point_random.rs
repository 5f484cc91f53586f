//! The `ptu_point_random` uTask: turn the PTU to a random direction (the search of §7.1.2).

use super::*;

pub(crate) const KIND: UTaskKind = UTaskKind {
    spec: UTaskSpec {
        name: "ptu_point_random",
        resource: "ptu",
        description: "turn the PTU to a random direction (the search of §7.1.2)",
        params: &[P::optional(
            "max_pan",
            T::Double,
            "[rad] largest pan either way",
        )],
        returns: &[],
    },
    begin,
};

fn begin(x: &mut Executor, call: &Call, now: f64, out: &mut Vec<Output>) -> Begun {
    let max = num(&call.params, "max_pan")
        .map_err(bad)?
        .unwrap_or(1.5)
        .abs();
    let pan = (x.rng.uniform() * 2.0 - 1.0) * max;
    let to = |id| PtuRequest::Point {
        id,
        pan,
        tilt: 0.0,
        zoom: 1.0,
    };
    Ok(Some(point(x, to, now, out)))
}
