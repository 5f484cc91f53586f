//! The `base_stop` uTask: stop the base.

use super::*;

pub(crate) const KIND: UTaskKind = UTaskKind {
    spec: UTaskSpec {
        name: "base_stop",
        resource: "base",
        description: "stop the base",
        params: &[],
        returns: &[],
    },
    begin,
};

fn begin(x: &mut Executor, _call: &Call, _now: f64, out: &mut Vec<Output>) -> Begun {
    let id = x.command_id();
    out.push(Output::Base(BaseRequest::Stop { id }));
    Ok(None)
}
