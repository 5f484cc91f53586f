//! The `texture_image_poses` uTask: compute image-taking poses for a wall segment and add an Action
//! per pose (Fig. 7.13).

use super::*;

pub(crate) const KIND: UTaskKind = UTaskKind {
    spec: UTaskSpec {
        name: "texture_image_poses",
        resource: "any",
        description: "compute image-taking poses for a wall segment and add an Action per pose (Fig. 7.13)",
        params: &[
            P::required("segment", T::Integer, "world-model id of the wall segment"),
            P::optional("overlap_i", T::Double, "horizontal overlap, 0..1"),
            P::optional("overlap_j", T::Double, "vertical overlap, 0..1"),
            P::optional("distance", T::Double, "[m] from the wall"),
            P::optional(
                "take_action",
                T::String,
                "base Action file added per location",
            ),
            P::optional(
                "picture_action",
                T::String,
                "PTU Action file each location sends",
            ),
            P::optional("hfov", T::Double, "[rad] camera's horizontal field of view"),
            P::optional("aspect", T::Double, "picture height / width"),
            P::optional("camera_height", T::Double, "[m] camera above the floor"),
            P::optional("zoom", T::Double, "zoom the pictures are taken at"),
        ],
        returns: &[P::optional(
            "count",
            T::Integer,
            "number of pictures (Actions added)",
        )],
    },
    begin,
};

fn begin(x: &mut Executor, call: &Call, now: f64, out: &mut Vec<Output>) -> Begun {
    let p = &call.params;
    x.begin_image_poses(p, now, out)
}
