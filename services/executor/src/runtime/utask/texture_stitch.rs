//! The `texture_stitch` uTask: stitch a wall segment's pictures into its texture and store it in
//! the world model.

use super::*;

pub(crate) const KIND: UTaskKind = UTaskKind {
    spec: UTaskSpec {
        name: "texture_stitch",
        resource: "any",
        description: "stitch a wall segment's pictures into its texture and store it in the world model",
        params: &[
            P::required("segment", T::Integer, "world-model id of the wall segment"),
            P::optional(
                "px_per_m",
                T::Double,
                "texture resolution [pixels per metre]",
            ),
        ],
        returns: &[
            P::optional("pictures", T::Integer, "pictures stitched"),
            P::optional(
                "covered",
                T::Double,
                "share of the segment some picture saw",
            ),
            P::optional("width", T::Integer, "texture width [px]"),
            P::optional("height", T::Integer, "texture height [px]"),
        ],
    },
    begin,
};

fn begin(x: &mut Executor, call: &Call, now: f64, out: &mut Vec<Output>) -> Begun {
    let p = &call.params;
    let segment = need(p, "segment").map_err(bad)? as u64;
    let wall = x.wall(segment).map_err(bad)?;
    let px_per_m = num(p, "px_per_m").map_err(bad)?.unwrap_or(100.0);
    if px_per_m <= 0.0 {
        return Err(bad(format!("px_per_m must be above 0, not {px_per_m}")));
    }
    let size = crate::stitch::texture_size(&segment_of(&wall), px_per_m, MAX_TEXTURE);
    let id = x.command_id();
    x.request(
        Output::FetchPictures {
            id,
            object: segment,
        },
        now,
        out,
    );
    Ok(Some(Active::Stitch {
        id,
        segment,
        wall,
        size,
        got: None,
    }))
}
