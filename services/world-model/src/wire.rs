//! The world model's payloads and its core ([`crate::model`], [`crate::store`]): observations,
//! edits and textures in; replies, changes, snapshots and kept pictures out. A texture whose
//! pixels are not what its header says (width × height × the format's bytes) or whose face is
//! none of the three is refused with a reply that says so: any process of the domain can write
//! any bytes on the texture channel.

use ipc_types::ptu::PixelFormat;
use ipc_types::world::{
    FACE_BACK, FACE_FRONT, FACE_PICTURE, TextureHeader, WallGeometry, WmChange, WmCommand,
    WmCommandKind, WmReply, WmSnapshotHeader, fields,
};
use ipc_types::{Message, ReplyStatus, Stamp};

use crate::model::Change;
use crate::store::{Picture, Texture, format_name};

/// A texture channel's sample, as it is stored.
#[derive(Debug, Clone, PartialEq)]
pub enum Stored {
    /// An object's front or back texture (Table A.2's `pic_front`, `pic_back`).
    Texture(Texture),
    /// A picture kept for stitching the object's texture (§7.2.2).
    Picture(Picture),
}

/// Why a texture is not stored.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Refused {
    #[error("texture of object {object}: {got} bytes for {width}×{height} {format}")]
    Size {
        object: u64,
        got: usize,
        width: u32,
        height: u32,
        format: &'static str,
    },
    #[error("texture of object {object}: no face {face}")]
    Face { object: u64, face: u32 },
}

/// A texture or picture to store, if its header and pixels agree.
pub fn stored(h: &TextureHeader, px: &[u8]) -> Result<Stored, Refused> {
    let format = h.format.known();
    let bytes = match format {
        PixelFormat::Rgb8 => 3,
        PixelFormat::Gray8 => 1,
    };
    let want = (h.width as usize)
        .checked_mul(h.height as usize)
        .and_then(|n| n.checked_mul(bytes));
    if want != Some(px.len()) {
        return Err(Refused::Size {
            object: h.object,
            got: px.len(),
            width: h.width,
            height: h.height,
            format: format_name(format),
        });
    }
    match h.face {
        FACE_PICTURE => Ok(Stored::Picture(Picture {
            object: h.object,
            index: h.index,
            view: h.view,
            pixels: px.to_vec(),
        })),
        FACE_FRONT | FACE_BACK => Ok(Stored::Texture(Texture {
            id: 0,
            object: h.object,
            face: h.face,
            width: h.width,
            height: h.height,
            format: format_name(format).into(),
            pixels: px.to_vec(),
        })),
        face => Err(Refused::Face {
            object: h.object,
            face,
        }),
    }
}

/// The answer to request `id` about `object`: done, or refused with why.
pub fn reply(life: u64, id: u64, object: u64, outcome: Result<(), String>) -> WmReply {
    match outcome {
        Ok(()) => WmReply {
            life,
            id,
            status: ReplyStatus::Ok.into(),
            object,
            ..Default::default()
        },
        Err(why) => WmReply {
            life,
            id,
            status: ReplyStatus::Rejected.into(),
            object,
            message: Message::new(&why),
        },
    }
}

/// The answer to a `SendPictures` request, sent after the pictures: it counts them.
pub fn pictures_sent(life: u64, id: u64, count: usize) -> WmReply {
    WmReply {
        life,
        id,
        status: ReplyStatus::Ok.into(),
        object: count as u64,
        message: Message::new(&format!("{count} picture(s)")),
    }
}

/// A kept picture as the answer to request `id` carries it.
pub fn picture_sent(life: u64, id: u64, p: &Picture) -> TextureHeader {
    TextureHeader {
        life,
        id,
        request: 0,
        object: p.object,
        face: FACE_PICTURE,
        index: p.index,
        width: p.view.width,
        height: p.view.height,
        format: p.view.format,
        view: p.view,
    }
}

/// The edit that names texture `id` as `object`'s front or back texture.
pub fn attach_texture(
    life: u64,
    mut object: ipc_types::world::WmObject,
    face: u32,
    id: u64,
) -> WmCommand {
    if face == FACE_FRONT {
        object.texture_front = id;
    } else {
        object.texture_back = id;
    }
    WmCommand {
        life,
        id: 0,
        kind: WmCommandKind::Set.into(),
        fields: fields::TEXTURES,
        object,
    }
}

/// What changed, as the model announces it.
pub fn change(life: u64, stamp: Stamp, seq: u64, c: &Change) -> WmChange {
    WmChange {
        life,
        stamp,
        seq,
        object: c.object,
        kind: c.kind.into(),
    }
}

/// The header of a snapshot of `count` objects.
pub fn snapshot(life: u64, stamp: Stamp, seq: u64, count: usize) -> WmSnapshotHeader {
    WmSnapshotHeader {
        life,
        stamp,
        seq,
        count: count as u64,
    }
}

/// The edit that adds a world file's wall segment.
pub fn add_segment(s: &world_and_bodies::world::Segment) -> WmCommand {
    let geometry = WallGeometry {
        from: s.from,
        to: s.to,
        bottom: s.bottom,
        height: s.top - s.bottom,
    };
    WmCommand {
        life: 0,
        id: 0,
        kind: WmCommandKind::Add.into(),
        fields: fields::ALL,
        object: geometry.to_object(&s.name),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(face: u32, width: u32, height: u32) -> TextureHeader {
        TextureHeader {
            object: 5,
            face,
            width,
            height,
            format: PixelFormat::Rgb8.into(),
            ..Default::default()
        }
    }

    #[test]
    fn a_texture_is_stored_by_its_face_and_one_whose_pixels_disagree_is_refused() {
        let px = vec![0u8; 2 * 3 * 3];
        assert!(matches!(
            stored(&header(FACE_FRONT, 2, 3), &px),
            Ok(Stored::Texture(t)) if t.face == FACE_FRONT && t.format == "rgb8"
        ));
        assert!(matches!(
            stored(&header(FACE_PICTURE, 2, 3), &px),
            Ok(Stored::Picture(p)) if p.object == 5
        ));
        let e = stored(&header(FACE_BACK, 2, 4), &px).expect_err("24 bytes wanted");
        assert_eq!(e.to_string(), "texture of object 5: 18 bytes for 2×4 rgb8");
        let huge = stored(&header(FACE_BACK, u32::MAX, u32::MAX), &px);
        assert!(matches!(huge, Err(Refused::Size { .. })), "no overflow");
        let e = stored(&header(7, 2, 3), &px).expect_err("no face 7");
        assert_eq!(e, Refused::Face { object: 5, face: 7 });
    }

    #[test]
    fn a_reply_says_ok_or_why_not() {
        let ok = reply(1, 9, 4, Ok(()));
        assert_eq!(
            (ok.id, ok.object, ok.status.known()),
            (9, 4, ReplyStatus::Ok)
        );
        let no = reply(1, 9, 4, Err("no object 4".into()));
        assert_eq!(no.status.known(), ReplyStatus::Rejected);
        assert_eq!(no.message.as_str(), "no object 4");
        let texture = attach_texture(1, Default::default(), FACE_BACK, 12);
        assert_eq!(
            (texture.object.texture_back, texture.fields),
            (12, fields::TEXTURES)
        );
    }
}
