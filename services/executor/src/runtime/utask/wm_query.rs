//! The `wm_query` uTask: find world-model objects by kind, name or distance from a point.

use super::*;

pub(crate) const KIND: UTaskKind = UTaskKind {
    spec: UTaskSpec {
        name: "wm_query",
        resource: "any",
        description: "find world-model objects by kind, name or distance from a point",
        params: &[
            P::optional("kind", T::String, "object kind"),
            P::optional("name", T::String, "object name"),
            P::optional("x", T::Double, "[m] centre of a distance query"),
            P::optional("y", T::Double, "[m] centre of a distance query"),
            P::optional("radius", T::Double, "[m] of a distance query"),
        ],
        returns: &[
            P::optional("object", T::Integer, "nearest match, 0 if none"),
            P::optional("count", T::Integer, "number of matches"),
        ],
    },
    begin,
};

fn begin(x: &mut Executor, call: &Call, _now: f64, _out: &mut Vec<Output>) -> Begun {
    let p = &call.params;
    let text = |k: &str| p.get(k).filter(|v| !v.trim().is_empty()).cloned();
    let near = match (num(p, "x"), num(p, "y"), num(p, "radius")) {
        (Ok(Some(x)), Ok(Some(y)), Ok(r)) => Some((x, y, r.unwrap_or(f64::INFINITY))),
        (Err(e), ..) | (_, Err(e), _) | (.., Err(e)) => return Err(bad(e)),
        _ => None,
    };
    let q = crate::world::Query {
        kind: text("kind"),
        name: text("name"),
        near,
    };
    let hits = crate::world::query(x.world.iter(), &q);
    x.immediate = Some(BTreeMap::from([
        (
            "object".to_string(),
            hits.first().copied().unwrap_or(0).to_string(),
        ),
        ("count".to_string(), hits.len().to_string()),
    ]));
    Ok(None)
}
