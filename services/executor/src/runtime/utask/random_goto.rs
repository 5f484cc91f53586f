//! The `random_goto` uTask: drive to one of the world's named free places, chosen at random
//! (§7.2.1).

use super::*;

pub(crate) const KIND: UTaskKind = UTaskKind {
    spec: UTaskSpec {
        name: "random_goto",
        resource: "base",
        description: "drive to one of the world's named free places, chosen at random (§7.2.1)",
        params: &[P::optional(
            "places",
            T::String,
            "comma-separated place names to choose from; absent: every named place",
        )],
        returns: &[P::optional("place", T::String, "the place reached")],
    },
    begin,
};

fn begin(x: &mut Executor, call: &Call, now: f64, out: &mut Vec<Output>) -> Begun {
    let p = &call.params;
    let wanted: Vec<&str> = p
        .get("places")
        .map(|s| {
            s.split(',')
                .map(str::trim)
                .filter(|s| !s.is_empty())
                .collect()
        })
        .unwrap_or_default();
    let choices: Vec<(String, [f64; 3])> = x
        .places
        .iter()
        .filter(|(n, _)| wanted.is_empty() || wanted.contains(&n.as_str()))
        .cloned()
        .collect();
    if choices.is_empty() {
        return Err(bad(if x.places.is_empty() {
            "no named places: start the executor with --world".into()
        } else {
            format!("none of the places `{}` is in the world", wanted.join(", "))
        }));
    }
    let (name, at) = choices[x.rng.below(choices.len())].clone();
    let goto = |id| BaseRequest::Goto {
        id,
        x: at[0],
        y: at[1],
        theta: Some(at[2]),
        tolerance: 0.2,
    };
    let mut m = drive(x, goto, now, out);
    if let Active::Motion { returns, .. } = &mut m {
        returns.insert("place".into(), name);
    }
    Ok(Some(m))
}
