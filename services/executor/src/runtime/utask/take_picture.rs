//! The `take_picture` uTask: take a picture with the PTU camera.

use super::*;

pub(crate) const KIND: UTaskKind = UTaskKind {
    spec: UTaskSpec {
        name: "take_picture",
        resource: "ptu",
        description: "take a picture with the PTU camera",
        params: &[
            P::optional(
                "texture_of",
                T::Integer,
                "store the picture as this object's texture; 0: the Action's object",
            ),
            P::optional(
                "segment",
                T::Integer,
                "keep the picture for stitching this wall segment",
            ),
            P::optional(
                "index",
                T::Integer,
                "the picture's place in the segment's grid",
            ),
        ],
        returns: &[P::optional("image", T::Integer, "id of the stored picture")],
    },
    begin,
};

fn begin(x: &mut Executor, call: &Call, now: f64, out: &mut Vec<Output>) -> Begun {
    let p = &call.params;
    let object = x.current.as_ref().and_then(|r| r.object);
    let id = x.command_id();
    let req = PtuRequest::Picture { id };
    out.push(Output::Ptu(req));
    let texture_of = match num(p, "texture_of").map_err(bad)? {
        Some(o) if o > 0.0 => Some(o as u64),
        Some(_) => object,
        None => None,
    };
    // A picture of a wall segment is kept for stitching, at its place in the grid.
    let keep = match num(p, "segment").map_err(bad)? {
        Some(s) if s > 0.0 => {
            let index = num(p, "index").map_err(bad)?.unwrap_or(0.0);
            Some((s as u64, FACE_PICTURE, index.max(0.0) as u32))
        }
        _ => texture_of.map(|o| (o, FACE_FRONT, 0)),
    };
    let mut m = motion(id, HalRequest::Ptu(req), now);
    if let Active::Motion { returns, then, .. } = &mut m {
        returns.insert("image".into(), id.to_string());
        *then = keep.map(|(object, face, index)| Output::StoreTexture {
            // Given when the picture is there.
            id: 0,
            picture: id,
            object,
            face,
            index,
        });
    }
    Ok(Some(m))
}
