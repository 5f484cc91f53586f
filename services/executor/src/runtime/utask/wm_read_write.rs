//! The `wm_read` and `wm_write` uTasks: read an attribute of a world-model object; write an
//! attribute of a world-model object.

use super::*;

pub(crate) const WM_READ: UTaskKind = UTaskKind {
    spec: UTaskSpec {
        name: "wm_read",
        resource: "any",
        description: "read an attribute of a world-model object",
        params: &[
            P::optional(
                "object",
                T::Integer,
                "world-model id; absent: the Action's object",
            ),
            P::required("attribute", T::String, "Table A.2 column"),
        ],
        returns: &[P::optional("value", T::Unknown, "the attribute's value")],
    },
    begin,
};

pub(crate) const WM_WRITE: UTaskKind = UTaskKind {
    spec: UTaskSpec {
        name: "wm_write",
        resource: "any",
        description: "write an attribute of a world-model object",
        params: &[
            P::optional(
                "object",
                T::Integer,
                "world-model id; absent: the Action's object",
            ),
            P::required("attribute", T::String, "Table A.2 column"),
            P::required("value", T::Unknown, "the new value"),
        ],
        returns: &[],
    },
    begin,
};

fn begin(x: &mut Executor, call: &Call, now: f64, out: &mut Vec<Output>) -> Begun {
    let p = &call.params;
    let target =
        object_or_actions(x, p, "object")?.ok_or_else(|| bad("no object: give `object`".into()))?;
    let attribute = p.get("attribute").map(String::as_str).unwrap_or("");
    let Some(mut o) = x.world.iter().find(|o| o.id == target).copied() else {
        return Err(bad(format!("object {target} is not in the world model")));
    };
    if call.kind == "wm_read" {
        let value = crate::world::read(&o, attribute).map_err(bad)?;
        x.immediate = Some(BTreeMap::from([("value".to_string(), value)]));
        return Ok(None);
    }
    let value = p.get("value").map(String::as_str).unwrap_or("");
    let fields = crate::world::write(&mut o, attribute, value).map_err(bad)?;
    let id = x.command_id();
    x.request(
        Output::WorldEdit {
            id,
            object: Box::new(o),
            fields,
        },
        now,
        out,
    );
    Ok(Some(Active::Edit { id, done: None }))
}
