//! The uTask kinds of the executor (thesis §6.2.2: "uTasks are functions utilising the HAL"),
//! registered by name in the tasks crate's [`Registry`]. Names are keys, never paths to run.

use tasks::model::ParamType::{Double, Integer, String, Unknown};
use tasks::registry::{ParamSpec as P, Registry, UTaskSpec};

/// Every uTask kind, in the order `apctl` lists them.
pub const UTASKS: &[UTaskSpec] = &[
    UTaskSpec {
        name: "sleep",
        resource: "any",
        description: "wait for a time without using the CPU",
        params: &[P::required("sleepTime", Double, "time to sleep [s]")],
        returns: &[],
    },
    UTaskSpec {
        name: "template",
        resource: "any",
        description: "does nothing: the template of appendix B; returns varName2 as retName1",
        params: &[
            P::optional("varName1", String, "pseudo variable 1"),
            P::optional(
                "varName2",
                Integer,
                "pseudo variable 2, returned as retName1",
            ),
            P::optional("varName3", Double, "pseudo variable 3"),
        ],
        returns: &[P::optional("retName1", Integer, "varName2")],
    },
    UTaskSpec {
        name: "goto_pose",
        resource: "base",
        description: "drive the base to a pose",
        params: &[
            P::required("x", Double, "[m] in the world frame"),
            P::required("y", Double, "[m] in the world frame"),
            P::optional("theta", Double, "[rad]; absent: any heading"),
            P::optional("tolerance", Double, "[m] how close is there"),
        ],
        returns: &[],
    },
    UTaskSpec {
        name: "goto_object",
        resource: "base",
        description: "drive the base to a world-model object",
        params: &[
            P::required("object", Integer, "world-model id"),
            P::optional("distance", Double, "[m] stop this far from it"),
        ],
        returns: &[],
    },
    UTaskSpec {
        name: "base_stop",
        resource: "base",
        description: "stop the base",
        params: &[],
        returns: &[],
    },
    UTaskSpec {
        name: "random_goto",
        resource: "base",
        description: "drive to one of the world's named free places, chosen at random (§7.2.1)",
        params: &[P::optional(
            "places",
            String,
            "comma-separated place names to choose from; absent: every named place",
        )],
        returns: &[P::optional("place", String, "the place reached")],
    },
    UTaskSpec {
        name: "ptu_point",
        resource: "ptu",
        description: "turn the PTU to pan, tilt and zoom",
        params: &[
            P::required("pan", Double, "[rad]"),
            P::required("tilt", Double, "[rad]"),
            P::optional("zoom", Double, "zoom factor, 1 = widest"),
        ],
        returns: &[],
    },
    UTaskSpec {
        name: "ptu_point_at",
        resource: "ptu",
        description: "point the camera at a world point",
        params: &[
            P::required("x", Double, "[m]"),
            P::required("y", Double, "[m]"),
            P::optional("z", Double, "[m]; absent: camera height"),
        ],
        returns: &[],
    },
    UTaskSpec {
        name: "ptu_point_object",
        resource: "ptu",
        description: "point the camera at a world-model object",
        params: &[P::optional(
            "object",
            Integer,
            "world-model id; absent: the Action's object",
        )],
        returns: &[],
    },
    UTaskSpec {
        name: "ptu_point_random",
        resource: "ptu",
        description: "turn the PTU to a random direction (the search of §7.1.2)",
        params: &[P::optional(
            "max_pan",
            Double,
            "[rad] largest pan either way",
        )],
        returns: &[],
    },
    UTaskSpec {
        name: "ptu_track",
        resource: "ptu",
        description: "keep the camera on a moving world-model object",
        params: &[
            P::optional(
                "object",
                Integer,
                "world-model id; absent: the Action's object",
            ),
            P::optional("duration", Double, "[s]; absent or 0: until aborted"),
        ],
        returns: &[],
    },
    UTaskSpec {
        name: "take_picture",
        resource: "ptu",
        description: "take a picture with the PTU camera",
        params: &[
            P::optional(
                "texture_of",
                Integer,
                "store the picture as this object's texture; 0: the Action's object",
            ),
            P::optional(
                "segment",
                Integer,
                "keep the picture for stitching this wall segment",
            ),
            P::optional(
                "index",
                Integer,
                "the picture's place in the segment's grid",
            ),
        ],
        returns: &[P::optional("image", Integer, "id of the stored picture")],
    },
    UTaskSpec {
        name: "wm_read",
        resource: "any",
        description: "read an attribute of a world-model object",
        params: &[
            P::optional(
                "object",
                Integer,
                "world-model id; absent: the Action's object",
            ),
            P::required("attribute", String, "Table A.2 column"),
        ],
        returns: &[P::optional("value", Unknown, "the attribute's value")],
    },
    UTaskSpec {
        name: "wm_write",
        resource: "any",
        description: "write an attribute of a world-model object",
        params: &[
            P::optional(
                "object",
                Integer,
                "world-model id; absent: the Action's object",
            ),
            P::required("attribute", String, "Table A.2 column"),
            P::required("value", Unknown, "the new value"),
        ],
        returns: &[],
    },
    UTaskSpec {
        name: "wm_query",
        resource: "any",
        description: "find world-model objects by kind, name or distance from a point",
        params: &[
            P::optional("kind", String, "object kind"),
            P::optional("name", String, "object name"),
            P::optional("x", Double, "[m] centre of a distance query"),
            P::optional("y", Double, "[m] centre of a distance query"),
            P::optional("radius", Double, "[m] of a distance query"),
        ],
        returns: &[
            P::optional("object", Integer, "nearest match, 0 if none"),
            P::optional("count", Integer, "number of matches"),
        ],
    },
    UTaskSpec {
        name: "send_remote_action",
        resource: "any",
        description: "send an Action to another pool and wait as the mode says (§5.6.1)",
        params: &[
            P::required("pool", String, "the remote pool"),
            P::required("filename", String, "the Action file"),
            P::optional(
                "mode",
                String,
                "unmonitored (go on at once), monitored or mutual (both: wait, this Resource held by the aPlan, until it ran); absent: monitored; an Action's own <Remote> is §5.6.1's mutual Action",
            ),
            P::optional("object", Integer, "object the remote Action reserves at"),
            P::optional(
                "location",
                String,
                "\"a, b, c\": where the remote Action reserves (a pose or pan, tilt, zoom)",
            ),
            P::optional(
                "params",
                String,
                "\"name=value; …\": values overriding the remote Action's parameters",
            ),
        ],
        returns: &[P::optional("action", Integer, "id of the remote Action")],
    },
    UTaskSpec {
        name: "texture_image_poses",
        resource: "any",
        description: "compute image-taking poses for a wall segment and add an Action per pose (Fig. 7.13)",
        params: &[
            P::required("segment", Integer, "world-model id of the wall segment"),
            P::optional("overlap_i", Double, "horizontal overlap, 0..1"),
            P::optional("overlap_j", Double, "vertical overlap, 0..1"),
            P::optional("distance", Double, "[m] from the wall"),
            P::optional("take_action", String, "base Action file added per location"),
            P::optional(
                "picture_action",
                String,
                "PTU Action file each location sends",
            ),
            P::optional("hfov", Double, "[rad] camera's horizontal field of view"),
            P::optional("aspect", Double, "picture height / width"),
            P::optional("camera_height", Double, "[m] camera above the floor"),
            P::optional("zoom", Double, "zoom the pictures are taken at"),
        ],
        returns: &[P::optional(
            "count",
            Integer,
            "number of pictures (Actions added)",
        )],
    },
    UTaskSpec {
        name: "texture_stitch",
        resource: "any",
        description: "stitch a wall segment's pictures into its texture and store it in the world model",
        params: &[
            P::required("segment", Integer, "world-model id of the wall segment"),
            P::optional("px_per_m", Double, "texture resolution [pixels per metre]"),
        ],
        returns: &[
            P::optional("pictures", Integer, "pictures stitched"),
            P::optional("covered", Double, "share of the segment some picture saw"),
            P::optional("width", Integer, "texture width [px]"),
            P::optional("height", Integer, "texture height [px]"),
        ],
    },
    UTaskSpec {
        name: "greet",
        resource: "any",
        description: "greet a person: publish the phrase and speak it with espeak-ng when installed",
        params: &[
            P::optional("phrase", String, "what to say"),
            P::optional(
                "person",
                Integer,
                "world-model id; absent: the Action's object",
            ),
        ],
        returns: &[],
    },
];

/// The names the thesis's own listings use for kinds above (appendix B).
const ALIASES: &[(&str, &str)] = &[("PS_uTaskSleep", "sleep"), ("PS_uTaskTemplate", "template")];

/// Adds every uTask kind of the executor to `registry`.
pub fn register_utasks(registry: &mut Registry) {
    for spec in UTASKS {
        registry.register_utask(spec.clone());
    }
    for (alias, name) in ALIASES {
        registry.register_utask_alias(alias, name);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_alias_names_a_registered_kind() {
        let mut reg = Registry::new();
        register_utasks(&mut reg);
        for (alias, name) in ALIASES {
            assert_eq!(reg.utask(alias).map(|s| s.name), Some(*name));
        }
    }

    #[test]
    fn kind_names_are_unique_and_parameters_unique_per_kind() {
        let mut names: Vec<&str> = UTASKS.iter().map(|s| s.name).collect();
        names.sort_unstable();
        let before = names.len();
        names.dedup();
        assert_eq!(names.len(), before);
        for spec in UTASKS {
            let mut params: Vec<&str> = spec.params.iter().map(|p| p.name).collect();
            params.sort_unstable();
            let n = params.len();
            params.dedup();
            assert_eq!(params.len(), n, "{}", spec.name);
        }
    }
}
