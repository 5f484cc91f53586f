//! The `greet` uTask: greet a person: publish the phrase and speak it with espeak-ng when
//! installed.

use super::*;

pub(crate) const KIND: UTaskKind = UTaskKind {
    spec: UTaskSpec {
        name: "greet",
        resource: "any",
        description: "greet a person: publish the phrase and speak it with espeak-ng when installed",
        params: &[
            P::optional("phrase", T::String, "what to say"),
            P::optional(
                "person",
                T::Integer,
                "world-model id; absent: the Action's object",
            ),
        ],
        returns: &[],
    },
    begin,
};

fn begin(x: &mut Executor, call: &Call, _now: f64, out: &mut Vec<Output>) -> Begun {
    let p = &call.params;
    let phrase = p
        .get("phrase")
        .cloned()
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "Hello!".to_string());
    let person = object_or_actions(x, p, "person")?.unwrap_or(0);
    out.push(Output::Say { phrase, person });
    Ok(None)
}
