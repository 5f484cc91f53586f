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
    /// Where registration found each usable picture landed against the others [m along the
    /// wall, m up], in the order given.
    pub shifts: Vec<[f64; 2]>,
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

/// The wall point of texel (`col`, `row`), shifted by `shift` texels (columns, rows).
struct Grid {
    start: (f64, f64),
    dir: (f64, f64),
    len: f64,
    bottom: f64,
    height: f64,
    width: u32,
    rows: u32,
}

impl Grid {
    fn new(seg: &WallSegment, width: u32, rows: u32) -> Self {
        let len = (seg.end.0 - seg.start.0).hypot(seg.end.1 - seg.start.1);
        Self {
            start: seg.start,
            dir: (
                (seg.end.0 - seg.start.0) / len,
                (seg.end.1 - seg.start.1) / len,
            ),
            len,
            bottom: seg.bottom,
            height: seg.height,
            width,
            rows,
        }
    }

    fn point(&self, col: u32, row: u32, shift: (f64, f64)) -> (f64, f64, f64) {
        let u = self.len * (f64::from(col) + 0.5 - shift.0) / f64::from(self.width);
        let v = self.height * (1.0 - (f64::from(row) + 0.5 - shift.1) / f64::from(self.rows));
        (
            self.start.0 + self.dir.0 * u,
            self.start.1 + self.dir.1 * u,
            self.bottom + v,
        )
    }

    fn texels(&self) -> usize {
        self.width as usize * self.rows as usize
    }
}

/// One picture seen on the texel grid: each texel's colour and how far inside the picture it
/// fell (0: not in it), the weight it is blended with.
struct OnGrid {
    rgb: Vec<[f32; 3]>,
    weight: Vec<f32>,
}

fn on_grid(grid: &Grid, pic: &Picture, shift: (f64, f64)) -> OnGrid {
    let n = grid.texels();
    let mut rgb = vec![[0.0; 3]; n];
    let mut weight = vec![0.0; n];
    let (w, h) = (f64::from(pic.view.width), f64::from(pic.view.height));
    for row in 0..grid.rows {
        for col in 0..grid.width {
            let Some((x, y)) = project(pic.view, grid.point(col, row, shift)) else {
                continue;
            };
            // Distance to the nearest edge, in pixels: 0 at the border, largest at the centre.
            let inside = x.min(w - x).min(y).min(h - y);
            if inside <= 0.0 {
                continue;
            }
            let i = row as usize * grid.width as usize + col as usize;
            let c = sample(pic, x, y);
            rgb[i] = [c[0] as f32, c[1] as f32, c[2] as f32];
            weight[i] = inside as f32;
        }
    }
    OnGrid { rgb, weight }
}

/// How far (in metres on the wall) a picture may land from where its believed pose puts it,
/// along the wall and up it: a few centimetres of pose error and half a degree at 1.5 m, with
/// room to spare, along; nothing up, as the tilt is the joint's own and the distance to the wall
/// is known to millimetres (a vertical shift fitted to the narrow side-by-side overlaps hurt:
/// experiment 6's D-west, seed 1, 94.0 % within 24/255 with one, 98.5 % without).
const MAX_SHIFT_M: (f64, f64) = (0.06, 0.0);
/// Two pictures are registered against each other where they share at least this many texels.
const MIN_OVERLAP: usize = 300;
/// A texel's squared colour difference counts at most this much, so a person in one of the two
/// pictures, or a glint, does not pull the registration.
const DIFF_CAP: f32 = 3.0 * 60.0 * 60.0;

/// Mean capped squared difference of `a` and `b` where both saw the wall, `b` read `(du, dv)`
/// texels on; `None` where they share too little.
fn difference(grid: &Grid, a: &OnGrid, b: &OnGrid, du: i32, dv: i32) -> Option<f64> {
    let (w, h) = (grid.width as i32, grid.rows as i32);
    let mut sum = 0.0f64;
    let mut n = 0usize;
    for row in 0.max(-dv)..h.min(h - dv) {
        for col in 0.max(-du)..w.min(w - du) {
            let i = (row * w + col) as usize;
            let j = ((row + dv) * w + col + du) as usize;
            if a.weight[i] <= 0.0 || b.weight[j] <= 0.0 {
                continue;
            }
            let d: f32 = (0..3).map(|k| (a.rgb[i][k] - b.rgb[j][k]).powi(2)).sum();
            sum += f64::from(d.min(DIFF_CAP));
            n += 1;
        }
    }
    (n >= MIN_OVERLAP).then(|| sum / n as f64)
}

/// The shift `s` (texels) with `a(t) ≈ b(t + s)` where the two overlap, to a fraction of a
/// texel (a parabola through the best whole shift and its neighbours), and how many texels it
/// rests on; `None` when they share too little or the wall there has nothing to register by
/// (the best shift is hardly better than the rest).
fn pair_shift(grid: &Grid, a: &OnGrid, b: &OnGrid, max: (i32, i32)) -> Option<(f64, f64)> {
    let mut costs = std::collections::HashMap::new();
    for dv in -max.1..=max.1 {
        for du in -max.0..=max.0 {
            if let Some(c) = difference(grid, a, b, du, dv) {
                costs.insert((du, dv), c);
            }
        }
    }
    let (&(bu, bv), &best) = costs.iter().min_by(|x, y| x.1.total_cmp(y.1))?;
    let mut all: Vec<f64> = costs.values().copied().collect();
    all.sort_by(f64::total_cmp);
    let median = all[all.len() / 2];
    if best > 0.6 * median {
        return None;
    }
    let refine = |lo: Option<&f64>, hi: Option<&f64>| match (lo, hi) {
        (Some(l), Some(h)) => {
            let curve = l + h - 2.0 * best;
            if curve > 1e-9 {
                (0.5 * (l - h) / curve).clamp(-0.5, 0.5)
            } else {
                0.0
            }
        }
        _ => 0.0,
    };
    let fu = refine(costs.get(&(bu - 1, bv)), costs.get(&(bu + 1, bv)));
    let fv = refine(costs.get(&(bu, bv - 1)), costs.get(&(bu, bv + 1)));
    Some((f64::from(bu) + fu, f64::from(bv) + fv))
}

/// Solves `e_a − e_b = s_ab` for every registered pair in the least-squares sense, with the
/// shifts' mean held at 0 (the pictures' believed poses are right on average) and a slight pull
/// of each towards 0 (a picture registered with no other stays where its pose put it).
fn solve_shifts(n: usize, pairs: &[(usize, usize, f64)]) -> Vec<f64> {
    // Normal equations of the weighted problem: (Aᵀ A + gauge + prior) e = Aᵀ s.
    let mut m = vec![vec![0.0f64; n]; n];
    let mut rhs = vec![0.0f64; n];
    for &(a, b, s) in pairs {
        m[a][a] += 1.0;
        m[b][b] += 1.0;
        m[a][b] -= 1.0;
        m[b][a] -= 1.0;
        rhs[a] += s;
        rhs[b] -= s;
    }
    for (i, row) in m.iter_mut().enumerate() {
        for v in row.iter_mut() {
            *v += 1.0;
        }
        row[i] += 1e-3;
    }
    // Gaussian elimination with partial pivoting (n is a handful of pictures).
    for c in 0..n {
        let p = (c..n)
            .max_by(|&x, &y| m[x][c].abs().total_cmp(&m[y][c].abs()))
            .unwrap_or(c);
        m.swap(c, p);
        rhs.swap(c, p);
        let d = m[c][c];
        if d.abs() < 1e-12 {
            continue;
        }
        let (pivot_row, pivot_rhs) = (m[c].clone(), rhs[c]);
        for (row, r) in m.iter_mut().zip(rhs.iter_mut()).skip(c + 1) {
            let f = row[c] / d;
            for (x, p) in row.iter_mut().zip(&pivot_row).skip(c) {
                *x -= f * p;
            }
            *r -= f * pivot_rhs;
        }
    }
    let mut e = vec![0.0; n];
    for c in (0..n).rev() {
        let tail: f64 = (c + 1..n).map(|k| m[c][k] * e[k]).sum();
        e[c] = if m[c][c].abs() < 1e-12 {
            0.0
        } else {
            (rhs[c] - tail) / m[c][c]
        };
    }
    e
}

/// Where each picture landed on the wall against the others (texels: columns, rows), found by
/// registering every overlapping pair: what is subtracted when it is blended.
fn register(grid: &Grid, seen: &[OnGrid]) -> Vec<(f64, f64)> {
    let k = f64::from(grid.width) / grid.len;
    let max = (
        (MAX_SHIFT_M.0 * k).ceil() as i32,
        (MAX_SHIFT_M.1 * f64::from(grid.rows) / grid.height).ceil() as i32,
    );
    let mut us = Vec::new();
    let mut vs = Vec::new();
    for a in 0..seen.len() {
        for b in a + 1..seen.len() {
            if let Some((du, dv)) = pair_shift(grid, &seen[a], &seen[b], max) {
                us.push((a, b, du));
                vs.push((a, b, dv));
            }
        }
    }
    let (eu, ev) = (solve_shifts(seen.len(), &us), solve_shifts(seen.len(), &vs));
    eu.into_iter().zip(ev).collect()
}

/// Stitches `pictures` of `seg` into a `width × height` texture. The pictures are first
/// registered against each other where they overlap (each believed pose is a centimetre or two
/// and a fraction of a degree off, so each picture lands a little off on the wall and the blend
/// ghosts), then blended where each landed.
pub fn stitch(seg: &WallSegment, pictures: &[Picture], width: u32, height: u32) -> Texture {
    let grid = Grid::new(seg, width, height);
    let usable: Vec<&Picture> = pictures
        .iter()
        .filter(|p| {
            p.view.format == PixelFormat::Rgb8
                && p.view.width > 1
                && p.view.height > 1
                && p.pixels.len() >= p.view.payload_len()
        })
        .collect();
    let seen: Vec<OnGrid> = usable
        .iter()
        .map(|p| on_grid(&grid, p, (0.0, 0.0)))
        .collect();
    let shifts = register(&grid, &seen);
    blend(&grid, &usable, seen, &shifts)
}

/// Blends the pictures, each read where it landed (`shifts`, texels; `seen`: each as its
/// believed pose put it).
fn blend(grid: &Grid, usable: &[&Picture], seen: Vec<OnGrid>, shifts: &[(f64, f64)]) -> Texture {
    let placed: Vec<OnGrid> = usable
        .iter()
        .zip(seen.into_iter().zip(shifts))
        .map(|(p, (g, s))| {
            if s.0.abs() < 1e-3 && s.1.abs() < 1e-3 {
                g
            } else {
                on_grid(grid, p, *s)
            }
        })
        .collect();
    let mut pixels = Vec::with_capacity(grid.texels() * 3);
    let mut seen_texels = 0usize;
    for i in 0..grid.texels() {
        let mut sum = [0.0f64; 3];
        let mut weight = 0.0f64;
        for g in &placed {
            let w = f64::from(g.weight[i]);
            if w > 0.0 {
                for (s, c) in sum.iter_mut().zip(g.rgb[i]) {
                    *s += f64::from(c) * w;
                }
                weight += w;
            }
        }
        if weight > 0.0 {
            seen_texels += 1;
            pixels.extend(
                sum.iter()
                    .map(|s| (s / weight).round().clamp(0.0, 255.0) as u8),
            );
        } else {
            pixels.extend_from_slice(&UNSEEN);
        }
    }
    let total = grid.texels().max(1);
    let m_per_texel = (
        grid.len / f64::from(grid.width),
        grid.height / f64::from(grid.rows),
    );
    Texture {
        width: grid.width,
        height: grid.rows,
        pixels,
        covered: seen_texels as f64 / total as f64,
        shifts: shifts
            .iter()
            .map(|s| [s.0 * m_per_texel.0, s.1 * m_per_texel.1])
            .collect(),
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

    /// The simulator's pictures of the segment from the Fig. 7.13 poses, picture `i` taken from a
    /// believed pose `offset(i)` away from the true one.
    fn pictures_each(
        offset: impl Fn(usize) -> (f64, f64, f64),
    ) -> (World, Vec<(ImageHeader, Vec<u8>)>) {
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
            .enumerate()
            .map(|(i, p)| {
                let offset = offset(i);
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
        stitched_each(|_| offset, true)
    }

    /// Stitched from pictures each believed `offset(i)` away, registered or (to compare) not.
    fn stitched_each(
        offset: impl Fn(usize) -> (f64, f64, f64),
        registered: bool,
    ) -> (Texture, Vec<u8>) {
        let (world, pics) = pictures_each(offset);
        let s = world.segment("north").expect("segment");
        let seg = wall(s);
        let list: Vec<Picture> = pics
            .iter()
            .map(|(h, px)| Picture {
                view: h,
                pixels: px,
            })
            .collect();
        let (w, h) = texture_size(&seg, 100.0, 320 * 240 * 3);
        let t = if registered {
            stitch(&seg, &list, w, h)
        } else {
            let grid = Grid::new(&seg, w, h);
            let usable: Vec<&Picture> = list.iter().collect();
            let seen: Vec<OnGrid> = usable
                .iter()
                .map(|p| on_grid(&grid, p, (0.0, 0.0)))
                .collect();
            let n = seen.len();
            blend(&grid, &usable, seen, &vec![(0.0, 0.0); n])
        };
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

    /// Stitching the simulator's pictures recovers the segment's texture.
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

    /// Each picture believed a centimetre or two and half a degree off its own way
    /// (as odometry drifts between them) ghosts the blend; registered against each other first,
    /// the pictures land together (their mean error stays: nothing here knows the true poses).
    #[test]
    fn pictures_registered_against_each_other_do_not_ghost() {
        // Offsets with a mean of about 0 along the wall, so what is left is the ghosting.
        let offsets = [
            (0.015, -0.01, 0.4f64.to_radians()),
            (-0.02, 0.012, -0.5f64.to_radians()),
            (0.01, 0.02, 0.3f64.to_radians()),
            (-0.015, -0.015, -0.2f64.to_radians()),
            (0.02, 0.0, 0.0),
            (-0.01, 0.01, 0.0),
        ];
        let at = |i: usize| offsets[i % offsets.len()];
        let (exact, truth) = stitched_each(|_| (0.0, 0.0, 0.0), false);
        let (ghosted, _) = stitched_each(at, false);
        let (registered, _) = stitched_each(at, true);
        let close = |t: &Texture| compare(&t.pixels, &truth, 24).1;
        let (e, g, r) = (close(&exact), close(&ghosted), close(&registered));
        eprintln!(
            "within 24/255: {:.1}% with the true poses, {:.1}% as believed, {:.1}% registered; shifts {:?}",
            e * 100.0,
            g * 100.0,
            r * 100.0,
            registered.shifts
        );
        assert!(e > 0.99, "with the true poses {e}");
        // 84 % → 94 % here; what is left is each picture's scale and perspective from its
        // distance and heading errors, which a shift does not undo.
        assert!(r > g + 0.05, "registration did not help: {g} → {r}");
    }
}
