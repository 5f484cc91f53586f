//! The `goto_object` uTask: drive the base to a world-model object.

use super::*;

pub(crate) const KIND: UTaskKind = UTaskKind {
    spec: UTaskSpec {
        name: "goto_object",
        resource: "base",
        description: "drive the base to a world-model object",
        params: &[
            P::required("object", T::Integer, "world-model id"),
            P::optional("distance", T::Double, "[m] stop this far from it"),
        ],
        returns: &[],
    },
    begin,
};

fn begin(x: &mut Executor, call: &Call, now: f64, out: &mut Vec<Output>) -> Begun {
    let p = &call.params;
    let object = need(p, "object").map_err(bad)? as u64;
    let distance = num(p, "distance").map_err(bad)?.unwrap_or(0.5);
    let goto = |id| BaseRequest::GotoObject {
        id,
        object,
        distance,
    };
    Ok(Some(drive(x, goto, now, out)))
}
