//! Stitching a wall segment's pictures into its texture (thesis §7.2.2: "The distortion caused by
//! the perspective is compensated for in the image-stitching process").
//!
//! Every picture carries the view it was taken from (the robot's pose as it believed it, pan, tilt,
//! field of view, the camera's height). Each texel of the segment is a point on the wall; it is
//! projected into every picture through a pinhole model of that view, and the colours found there
//! are blended, each weighted by how far inside its picture the point falls, so seams fade
//! instead of stepping (the stitch marks of Fig. 7.17 came from the camera's auto gain, which the
//! simulator's camera does not have). Texels no picture saw stay mid grey and are counted.

use ipc_types::ptu::{ImageHeader, PixelFormat};

use crate::texture::WallSegment;

/// One picture and the view it was taken from.
#[derive(Debug, Clone, Copy)]
pub struct Picture<'a> {
    pub view: &'a ImageHeader,
    pub pixels: &'a [u8],
}

/// A stitched texture: RGB8, rows from the top of the segment down, column 0 at its start.
#[derive(Debug, Clone, PartialEq)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<u8>,
    /// Share of texels at least one picture saw, 0..1.
    pub covered: f64,
}

/// The colour of a texel no picture saw.
const UNSEEN: [u8; 3] = [128, 128, 128];

/// Where world point `p` falls in a picture taken from `v`: (column, row) in pixels, measured
/// from the picture's top-left corner, or `None` behind the camera.
pub fn project(v: &ImageHeader, p: (f64, f64, f64)) -> Option<(f64, f64)> {
    let (dx, dy, dz) = (
        p.0 - v.robot_pose.x,
        p.1 - v.robot_pose.y,
        p.2 - v.camera_height,
    );
    let (sy, cy) = (v.robot_pose.theta + v.pan).sin_cos();
    // Into the camera's frame: x ahead, y left, z up — undo the yaw, then the tilt.
    let ahead = dx * cy + dy * sy;
    let left = -dx * sy + dy * cy;
    let (st, ct) = v.tilt.sin_cos();
    let forward = ahead * ct + dz * st;
    let up = -ahead * st + dz * ct;
    if forward <= 1e-6 {
        return None;
    }
    let f = (f64::from(v.width) / 2.0) / (v.hfov / 2.0).tan();
    Some((
        f64::from(v.width) / 2.0 - left / forward * f,
        f64::from(v.height) / 2.0 - up / forward * f,
    ))
}

/// The colour at continuous pixel position (x, y) (pixel centres at +0.5), bilinear.
fn sample(pic: &Picture, x: f64, y: f64) -> [f64; 3] {
    let (w, h) = (pic.view.width as usize, pic.view.height as usize);
    let fx = (x - 0.5).clamp(0.0, (w - 1) as f64);
    let fy = (y - 0.5).clamp(0.0, (h - 1) as f64);
    let (x0, y0) = (fx.floor() as usize, fy.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (ax, ay) = (fx - x0 as f64, fy - y0 as f64);
    let at = |x: usize, y: usize, c: usize| f64::from(pic.pixels[(y * w + x) * 3 + c]);
    let mut out = [0.0; 3];
    for (c, o) in out.iter_mut().enumerate() {
        let top = at(x0, y0, c) * (1.0 - ax) + at(x1, y0, c) * ax;
        let bottom = at(x0, y1, c) * (1.0 - ax) + at(x1, y1, c) * ax;
        *o = top * (1.0 - ay) + bottom * ay;
    }
    out
}

/// Texture size for `seg` at `px_per_m`, lowered so it stays within `max_bytes` of RGB8.
pub fn texture_size(seg: &WallSegment, px_per_m: f64, max_bytes: usize) -> (u32, u32) {
    let len = (seg.end.0 - seg.start.0).hypot(seg.end.1 - seg.start.1);
    let fit = (max_bytes as f64 / 3.0 / (len * seg.height).max(1e-9)).sqrt();
    let k = px_per_m.min(fit).max(1.0);
    (
        (len * k).floor().max(1.0) as u32,
        (seg.height * k).floor().max(1.0) as u32,
    )
}

/// Stitches `pictures` of `seg` into a `width × height` texture.
pub fn stitch(seg: &WallSegment, pictures: &[Picture], width: u32, height: u32) -> Texture {
    let len = (seg.end.0 - seg.start.0).hypot(seg.end.1 - seg.start.1);
    let (ux, uy) = (
        (seg.end.0 - seg.start.0) / len,
        (seg.end.1 - seg.start.1) / len,
    );
    let usable: Vec<&Picture> = pictures
        .iter()
        .filter(|p| {
            p.view.format == PixelFormat::Rgb8
                && p.view.width > 1
                && p.view.height > 1
                && p.pixels.len() >= p.view.payload_len()
        })
        .collect();
    let mut pixels = Vec::with_capacity(width as usize * height as usize * 3);
    let mut seen = 0usize;
    for row in 0..height {
        let v = seg.height * (1.0 - (f64::from(row) + 0.5) / f64::from(height));
        for col in 0..width {
            let u = len * (f64::from(col) + 0.5) / f64::from(width);
            let p = (seg.start.0 + ux * u, seg.start.1 + uy * u, seg.bottom + v);
            let mut sum = [0.0; 3];
            let mut weight = 0.0;
            for pic in &usable {
                let Some((x, y)) = project(pic.view, p) else {
                    continue;
                };
                let (w, h) = (f64::from(pic.view.width), f64::from(pic.view.height));
                // Distance to the nearest edge, in pixels: 0 at the border, largest at the centre.
                let inside = x.min(w - x).min(y).min(h - y);
                if inside <= 0.0 {
                    continue;
                }
                let c = sample(pic, x, y);
                for k in 0..3 {
                    sum[k] += c[k] * inside;
                }
                weight += inside;
            }
            if weight > 0.0 {
                seen += 1;
                pixels.extend(
                    sum.iter()
                        .map(|s| (s / weight).round().clamp(0.0, 255.0) as u8),
                );
            } else {
                pixels.extend_from_slice(&UNSEEN);
            }
        }
    }
    let total = (width as usize * height as usize).max(1);
    Texture {
        width,
        height,
        pixels,
        covered: seen as f64 / total as f64,
    }
}

/// How far a texture is from the truth: the mean absolute difference per channel (0–255), and
/// the share of texels whose every channel is within `tolerance` of the truth.
pub fn compare(texture: &[u8], truth: &[u8], tolerance: u8) -> (f64, f64) {
    let n = texture.len().min(truth.len()) / 3;
    if n == 0 {
        return (f64::NAN, 0.0);
    }
    let mut abs = 0u64;
    let mut close = 0usize;
    for (a, b) in texture.chunks_exact(3).zip(truth.chunks_exact(3)) {
        let d: Vec<u8> = a.iter().zip(b).map(|(x, y)| x.abs_diff(*y)).collect();
        abs += d.iter().map(|&x| u64::from(x)).sum::<u64>();
        if d.iter().all(|&x| x <= tolerance) {
            close += 1;
        }
    }
    (abs as f64 / (n * 3) as f64, close as f64 / n as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::{Camera, image_poses};
    use ipc_types::Pose2;
    use sim::camera::{View, render};
    use sim::scene::Scene;
    use sim::world::World;
    use std::path::Path;

    const ROOM: &str = r#"
name = "stitch"
start = [2.0, 1.0, 0.0]
[[wall]]
points = [[0.0, 0.0], [6.0, 0.0], [6.0, 4.0], [0.0, 4.0], [0.0, 0.0]]
[[segment]]
name = "north"
from = [1.0, 4.0]
to = [4.0, 4.0]
bottom = 0.6
top = 1.8
seed = 7
"#;

    fn wall(s: &sim::world::Segment) -> WallSegment {
        WallSegment {
            start: (s.from[0], s.from[1]),
            end: (s.to[0], s.to[1]),
            bottom: s.bottom,
            height: s.top - s.bottom,
        }
    }

    const W: u32 = 320;
    const H: u32 = 240;

    /// The simulator's pictures of the segment from the Fig. 7.13 poses, each taken from a
    /// believed pose `offset` away from the true one.
    fn pictures(offset: (f64, f64, f64)) -> (World, Vec<(ImageHeader, Vec<u8>)>) {
        let world = World::parse(ROOM, Path::new("room.toml")).expect("world");
        let scene = Scene::new(&world);
        let s = world.segment("north").expect("segment");
        let seg = wall(s);
        let hfov = 48.8f64.to_radians();
        let vfov = 2.0 * ((hfov / 2.0).tan() * f64::from(H) / f64::from(W)).atan();
        let cam = Camera {
            hfov,
            vfov,
            height: 1.15,
        };
        let poses = image_poses(&seg, &cam, 0.2, 0.2, 1.5).expect("poses");
        let out = poses
            .iter()
            .map(|p| {
                let view = View {
                    robot: [p.robot.0, p.robot.1, p.robot.2],
                    height: cam.height,
                    pan: p.pan,
                    tilt: p.tilt,
                    hfov,
                    width: W,
                    height_px: H,
                };
                let mut px = vec![0u8; (W * H * 3) as usize];
                render(&world, &scene, &[], 0.0, &view, &mut px);
                let header = ImageHeader {
                    robot_pose: Pose2 {
                        x: p.robot.0 + offset.0,
                        y: p.robot.1 + offset.1,
                        theta: p.robot.2 + offset.2,
                    },
                    pan: p.pan,
                    tilt: p.tilt,
                    zoom: 1.0,
                    hfov,
                    camera_height: cam.height,
                    width: W,
                    height: H,
                    format: PixelFormat::Rgb8.into(),
                    ..Default::default()
                };
                (header, px)
            })
            .collect();
        (world, out)
    }

    fn stitched(offset: (f64, f64, f64)) -> (Texture, Vec<u8>) {
        let (world, pics) = pictures(offset);
        let s = world.segment("north").expect("segment");
        let seg = wall(s);
        let list: Vec<Picture> = pics
            .iter()
            .map(|(h, px)| Picture {
                view: h,
                pixels: px,
            })
            .collect();
        let (w, h) = texture_size(&seg, 50.0, 320 * 240 * 3);
        let t = stitch(&seg, &list, w, h);
        let (tw, th, truth) = s.texture_image(f64::from(w) / s.length());
        assert_eq!((tw, th), (w, h));
        (t, truth)
    }

    #[test]
    fn a_world_point_projects_where_the_renderer_drew_it() {
        let v = ImageHeader {
            robot_pose: Pose2 {
                x: 1.0,
                y: 2.0,
                theta: 0.3,
            },
            pan: 0.2,
            tilt: 0.1,
            hfov: 1.0,
            camera_height: 1.0,
            width: 320,
            height: 240,
            ..Default::default()
        };
        // Straight along the optical axis: the picture's centre.
        let (yaw, t) = (0.5f64, 0.1f64);
        let p = (
            1.0 + 3.0 * t.cos() * yaw.cos(),
            2.0 + 3.0 * t.cos() * yaw.sin(),
            1.0 + 3.0 * t.sin(),
        );
        let (x, y) = project(&v, p).expect("in front");
        assert!(
            (x - 160.0).abs() < 1e-6 && (y - 120.0).abs() < 1e-6,
            "{x} {y}"
        );
        // Behind the camera: nowhere.
        assert_eq!(project(&v, (1.0 - p.0 + 1.0, 2.0 - (p.1 - 2.0), 1.0)), None);
    }

    /// Issue #5: stitching the simulator's pictures recovers the segment's texture.
    #[test]
    fn the_simulators_pictures_stitch_into_the_segments_texture() {
        let (t, truth) = stitched((0.0, 0.0, 0.0));
        let (mae, close) = compare(&t.pixels, &truth, 24);
        eprintln!(
            "stitched {}x{}: covered {:.3}, mean abs error {mae:.2}/255, {:.1}% of texels within 24",
            t.width,
            t.height,
            t.covered,
            close * 100.0
        );
        assert!(t.covered > 0.999, "covered {}", t.covered);
        assert!(close > 0.9, "only {close} of the texels match the truth");
    }

    /// A picture taken from a pose the robot believed wrongly lands shifted; a few centimetres
    /// and a degree still give a texture close to the truth, a metre does not.
    #[test]
    fn pose_errors_shift_the_stitch_and_show_in_the_error() {
        let (small, truth) = stitched((0.02, -0.01, 1f64.to_radians()));
        let (big, _) = stitched((1.0, 0.0, 0.0));
        let (e_small, _) = compare(&small.pixels, &truth, 24);
        let (e_big, _) = compare(&big.pixels, &truth, 24);
        eprintln!("mean abs error: {e_small:.2} with 2 cm + 1°, {e_big:.2} with 1 m");
        assert!(e_small * 2.0 < e_big, "{e_small} vs {e_big}");
    }
}
