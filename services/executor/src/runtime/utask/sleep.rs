//! The `sleep` uTask: wait for a time without using the CPU.

use super::*;

pub(crate) const KIND: UTaskKind = UTaskKind {
    spec: UTaskSpec {
        name: "sleep",
        resource: "any",
        description: "wait for a time without using the CPU",
        params: &[P::required("sleepTime", T::Double, "time to sleep [s]")],
        returns: &[],
    },
    begin,
};

fn begin(_x: &mut Executor, call: &Call, now: f64, out: &mut Vec<Output>) -> Begun {
    let p = &call.params;
    let t = need(p, "sleepTime").map_err(bad)?;
    out.push(Output::WakeAt(now + t.max(0.0)));
    Ok(Some(Active::Sleep {
        until: now + t.max(0.0),
        left: None,
    }))
}
