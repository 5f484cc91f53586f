//! The `template` uTask: does nothing: the template of appendix B; returns varName2 as retName1.

use super::*;

pub(crate) const KIND: UTaskKind = UTaskKind {
    spec: UTaskSpec {
        name: "template",
        resource: "any",
        description: "does nothing: the template of appendix B; returns varName2 as retName1",
        params: &[
            P::optional("varName1", T::String, "pseudo variable 1"),
            P::optional(
                "varName2",
                T::Integer,
                "pseudo variable 2, returned as retName1",
            ),
            P::optional("varName3", T::Double, "pseudo variable 3"),
        ],
        returns: &[P::optional("retName1", T::Integer, "varName2")],
    },
    begin,
};

fn begin(x: &mut Executor, call: &Call, _now: f64, _out: &mut Vec<Output>) -> Begun {
    // Appendix B's template returns varName2 as retName1.
    if let Some(v) = call.params.get("varName2") {
        x.immediate = Some(BTreeMap::from([("retName1".to_string(), v.clone())]));
    }
    Ok(None)
}
