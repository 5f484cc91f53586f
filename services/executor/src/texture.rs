//! Image-taking poses for texture mapping a wall segment (thesis §7.2.2, Fig. 7.13).
//!
//! The segment's size (w, h) comes from the world model; the overlaps i (horizontal) and j
//! (vertical) and the robot's distance d from the wall are the Action's parameters. At distance d
//! one picture covers W = 2·d·tan(hfov/2) by H = 2·d·tan(vfov/2) of the wall, so N = ⌈(w − W) /
//! (W·(1 − i))⌉ + 1 columns and M rows likewise cover it with at least the requested overlaps. The
//! columns are the locations L1…LN in front of the wall, in order along it; at each, M pictures are
//! taken from the bottom up. The illustrated case is four locations of three pictures, 12 in all.

/// A wall segment: its base line on the floor from `start` to `end`, its bottom and height.
/// `start` → `end` runs left to right as seen from where the robot stands (the robot is on the
/// right of start → end), as world files and `wall_segment` objects give them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallSegment {
    pub start: (f64, f64),
    pub end: (f64, f64),
    /// Height of the segment's lower edge above the floor [m].
    pub bottom: f64,
    pub height: f64,
}

/// The camera at the zoom the pictures are taken with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Horizontal and vertical field of view [rad].
    pub hfov: f64,
    pub vfov: f64,
    /// Height of the camera above the floor [m].
    pub height: f64,
}

/// One picture to take.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImagePose {
    /// The location (L1 = 0) and the picture's row there (0 = lowest).
    pub location: usize,
    pub row: usize,
    /// Where the robot stands, facing the wall: x, y [m], θ [rad].
    pub robot: (f64, f64, f64),
    /// The picture's centre on the wall, in world coordinates [m].
    pub centre: (f64, f64, f64),
    /// PTU angles from that pose [rad] (the camera looks ahead, so pan is 0).
    pub pan: f64,
    pub tilt: f64,
    /// The part of the segment the picture covers: along it [m] and in height [m], from its
    /// start and its lower edge.
    pub along: (f64, f64),
    pub up: (f64, f64),
}

/// Why no poses can be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TextureError {
    #[error("overlap {0} must be at least 0 and below 1")]
    Overlap(f64),
    #[error("distance from the wall must be above 0 m, not {0}")]
    Distance(f64),
    #[error("the wall segment has no length or no height")]
    Degenerate,
    #[error("fields of view must be between 0 and π")]
    FieldOfView,
}

/// A picture reaches this share of its size beyond each end of the segment: a texel at a
/// picture's very border has no weight in the blend, so flush ends came out as good as unseen
/// (experiment 6's D-west: the top row 55 % wrong).
const END_MARGIN: f64 = 0.04;

/// Centres of `n` pictures of size `size` spread evenly over `extent`, each end `END_MARGIN` of a
/// picture inside the outermost one.
fn centres(extent: f64, size: f64, overlap: f64) -> Vec<f64> {
    let margin = size * END_MARGIN;
    let (extent, shift) = (extent + 2.0 * margin, -margin);
    centres_flush(extent, size, overlap)
        .into_iter()
        .map(|c| c + shift)
        .collect()
}

/// Centres of `n` pictures of size `size` spread evenly over `extent`, the ends flush.
fn centres_flush(extent: f64, size: f64, overlap: f64) -> Vec<f64> {
    if extent <= size {
        return vec![extent / 2.0];
    }
    let step = size * (1.0 - overlap);
    let n = ((extent - size) / step - 1e-9).ceil().max(0.0) as usize + 1;
    if n == 1 {
        return vec![extent / 2.0];
    }
    (0..n)
        .map(|k| size / 2.0 + k as f64 * (extent - size) / (n - 1) as f64)
        .collect()
}

/// The pictures to take of `seg`, location by location along it, bottom up at each.
pub fn image_poses(
    seg: &WallSegment,
    camera: &Camera,
    overlap_i: f64,
    overlap_j: f64,
    distance: f64,
) -> Result<Vec<ImagePose>, TextureError> {
    for o in [overlap_i, overlap_j] {
        if !(0.0..1.0).contains(&o) {
            return Err(TextureError::Overlap(o));
        }
    }
    if distance.is_nan() || distance <= 0.0 {
        return Err(TextureError::Distance(distance));
    }
    let fov_ok = |f: f64| f > 0.0 && f < std::f64::consts::PI;
    if !fov_ok(camera.hfov) || !fov_ok(camera.vfov) {
        return Err(TextureError::FieldOfView);
    }
    let (dx, dy) = (seg.end.0 - seg.start.0, seg.end.1 - seg.start.1);
    let w = dx.hypot(dy);
    if w <= 0.0 || seg.height <= 0.0 {
        return Err(TextureError::Degenerate);
    }
    let (ux, uy) = (dx / w, dy / w);
    // The right normal points to where the robot stands.
    let (nx, ny) = (uy, -ux);
    let img_w = 2.0 * distance * (camera.hfov / 2.0).tan();
    let img_h = 2.0 * distance * (camera.vfov / 2.0).tan();
    let columns = centres(w, img_w, overlap_i);
    let rows = centres(seg.height, img_h, overlap_j);
    let facing = (-ny).atan2(-nx);
    let mut out = Vec::with_capacity(columns.len() * rows.len());
    for (location, s) in columns.iter().enumerate() {
        let on_wall = (seg.start.0 + ux * s, seg.start.1 + uy * s);
        let robot = (on_wall.0 + nx * distance, on_wall.1 + ny * distance, facing);
        for (row, z) in rows.iter().enumerate() {
            let z_world = seg.bottom + z;
            out.push(ImagePose {
                location,
                row,
                robot,
                centre: (on_wall.0, on_wall.1, z_world),
                pan: 0.0,
                tilt: (z_world - camera.height).atan2(distance),
                along: (s - img_w / 2.0, s + img_w / 2.0),
                up: (z - img_h / 2.0, z + img_h / 2.0),
            });
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn camera() -> Camera {
        Camera {
            hfov: 48f64.to_radians(),
            vfov: 36f64.to_radians(),
            height: 0.7,
        }
    }

    /// Fig. 7.13: "three images, from the bottom up, are taken from four different locations,
    /// making a total of 12 images".
    #[test]
    fn fig_7_13_the_illustrated_case_is_three_images_from_each_of_four_locations() {
        let seg = WallSegment {
            start: (0.0, 0.0),
            end: (4.0, 0.0),
            bottom: 0.0,
            height: 2.0,
        };
        let poses = image_poses(&seg, &camera(), 0.2, 0.2, 1.5).expect("poses");
        assert_eq!(poses.len(), 12);
        let locations: Vec<usize> = poses.iter().map(|p| p.location).collect();
        assert_eq!(locations, [0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3]);
        // Bottom up at each location, the robot 1.5 m in front of the wall facing it.
        for p in &poses[..3] {
            assert!(
                (p.robot.1 + 1.5).abs() < 1e-9
                    && (p.robot.2 - std::f64::consts::FRAC_PI_2).abs() < 1e-9
            );
        }
        assert!(poses[0].centre.2 < poses[1].centre.2 && poses[1].centre.2 < poses[2].centre.2);
        assert!(poses[0].tilt < 0.0 && poses[2].tilt > 0.0);
    }

    #[test]
    fn a_segment_smaller_than_one_picture_needs_one() {
        let seg = WallSegment {
            start: (1.0, 1.0),
            end: (1.5, 1.0),
            bottom: 0.5,
            height: 0.3,
        };
        let poses = image_poses(&seg, &camera(), 0.3, 0.3, 2.0).expect("poses");
        assert_eq!(poses.len(), 1);
        assert!((poses[0].centre.0 - 1.25).abs() < 1e-9);
    }

    #[test]
    fn bad_parameters_are_refused() {
        let seg = WallSegment {
            start: (0.0, 0.0),
            end: (1.0, 0.0),
            bottom: 0.0,
            height: 1.0,
        };
        assert_eq!(
            image_poses(&seg, &camera(), 1.0, 0.2, 1.0),
            Err(TextureError::Overlap(1.0))
        );
        assert_eq!(
            image_poses(&seg, &camera(), 0.2, 0.2, 0.0),
            Err(TextureError::Distance(0.0))
        );
        let flat = WallSegment {
            end: (0.0, 0.0),
            ..seg
        };
        assert_eq!(
            image_poses(&flat, &camera(), 0.2, 0.2, 1.0),
            Err(TextureError::Degenerate)
        );
    }

    /// Checks that intervals of one axis cover [0, extent] with neighbours overlapping by at
    /// least `overlap` of a picture.
    fn covers(spans: &[(f64, f64)], extent: f64, size: f64, overlap: f64) -> Result<(), String> {
        let eps = 1e-9;
        if spans.first().is_none_or(|s| s.0 > eps) {
            return Err(format!("start uncovered: {spans:?}"));
        }
        if spans.last().is_none_or(|s| s.1 < extent - eps) {
            return Err(format!("end uncovered: {spans:?}"));
        }
        for w in spans.windows(2) {
            let shared = w[0].1 - w[1].0;
            if shared < overlap * size - eps {
                return Err(format!(
                    "neighbours share {shared}, less than {overlap} of {size}"
                ));
            }
        }
        Ok(())
    }

    proptest! {
        /// Other sizes: the pictures cover the whole segment with at least the requested overlaps.
        #[test]
        fn pictures_cover_the_whole_segment_with_the_requested_overlaps(
            w in 0.2f64..12.0, h in 0.2f64..4.0, d in 0.3f64..4.0,
            i in 0.0f64..0.7, j in 0.0f64..0.7,
            hfov in 0.2f64..1.6, vfov in 0.2f64..1.2, angle in -3.1f64..3.1,
        ) {
            let seg = WallSegment {
                start: (1.0, -2.0),
                end: (1.0 + w * angle.cos(), -2.0 + w * angle.sin()),
                bottom: 0.1,
                height: h,
            };
            let cam = Camera { hfov, vfov, height: 0.7 };
            let poses = image_poses(&seg, &cam, i, j, d).map_err(|e| TestCaseError::fail(e.to_string()))?;
            let img_w = 2.0 * d * (hfov / 2.0).tan();
            let img_h = 2.0 * d * (vfov / 2.0).tan();
            let columns: Vec<(f64, f64)> = poses.iter().filter(|p| p.row == 0).map(|p| p.along).collect();
            let rows: Vec<(f64, f64)> = poses.iter().filter(|p| p.location == 0).map(|p| p.up).collect();
            prop_assert_eq!(poses.len(), columns.len() * rows.len());
            if w > img_w {
                covers(&columns, w, img_w, i).map_err(TestCaseError::fail)?;
            }
            if h > img_h {
                covers(&rows, h, img_h, j).map_err(TestCaseError::fail)?;
            }
            // Every robot pose is d from the wall line, on its right.
            for p in &poses {
                let (ux, uy) = ((seg.end.0 - seg.start.0) / w, (seg.end.1 - seg.start.1) / w);
                let (rx, ry) = (p.robot.0 - seg.start.0, p.robot.1 - seg.start.1);
                let cross = ux * ry - uy * rx;
                prop_assert!((cross + d).abs() < 1e-6, "robot {} from the wall, not {}", -cross, d);
            }
        }
    }
}
