//! The `ptu_point_object` and `ptu_track` uTasks: point the camera at a world-model object; keep
//! the camera on a moving world-model object.

use super::*;

pub(crate) const PTU_POINT_OBJECT: UTaskKind = UTaskKind {
    spec: UTaskSpec {
        name: "ptu_point_object",
        resource: "ptu",
        description: "point the camera at a world-model object",
        params: &[P::optional(
            "object",
            T::Integer,
            "world-model id; absent: the Action's object",
        )],
        returns: &[],
    },
    begin,
};

pub(crate) const PTU_TRACK: UTaskKind = UTaskKind {
    spec: UTaskSpec {
        name: "ptu_track",
        resource: "ptu",
        description: "keep the camera on a moving world-model object",
        params: &[
            P::optional(
                "object",
                T::Integer,
                "world-model id; absent: the Action's object",
            ),
            P::optional("duration", T::Double, "[s]; absent or 0: until aborted"),
        ],
        returns: &[],
    },
    begin,
};

fn begin(x: &mut Executor, call: &Call, now: f64, out: &mut Vec<Output>) -> Begun {
    let p = &call.params;
    let id = x.command_id();
    let target = object_or_actions(x, p, "object")?
        .ok_or_else(|| bad("no object to point at: give `object`".into()))?;
    if call.kind == "ptu_track" {
        let request = PtuRequest::Track { id, object: target };
        out.push(Output::Ptu(request));
        let until = num(p, "duration")
            .map_err(bad)?
            .filter(|d| *d > 0.0)
            .map(|d| now + d);
        if let Some(t) = until {
            out.push(Output::WakeAt(t));
        }
        return Ok(Some(Active::Track {
            id,
            request,
            until,
            left: None,
        }));
    }
    let req = PtuRequest::PointObject { id, object: target };
    out.push(Output::Ptu(req));
    Ok(Some(motion(id, HalRequest::Ptu(req), now)))
}
