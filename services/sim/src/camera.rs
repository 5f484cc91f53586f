//! The pan-tilt-zoom camera (a Sony EVI-D31-like unit, thesis §6.1): joints that slew at their
//! rate limits, and a renderer that casts one ray per pixel into the world and colours it by what
//! it meets — a wall segment's texture, a plain wall, a person, an object, the floor or ceiling.

pub use world_and_bodies::models::PtuModel;

use crate::people::{BODY_HEIGHT, Walker};
use crate::scene::{Hit, PeopleAs, Scene};
use crate::world::World;

/// Joint positions moving towards their targets.
#[derive(Debug, Clone)]
pub struct Joints {
    pub model: PtuModel,
    pub now: [f64; 3],
    pub target: [f64; 3],
}

impl Joints {
    pub fn new(model: PtuModel) -> Self {
        let home = [0.0, 0.0, 1.0];
        Self {
            model,
            now: home,
            target: home,
        }
    }

    pub fn command(&mut self, target: [f64; 3]) {
        self.target = self.model.clamp(target);
    }

    pub fn step(&mut self, dt: f64) {
        for i in 0..3 {
            let step = self.model.rates[i] * dt;
            self.now[i] += (self.target[i] - self.now[i]).clamp(-step, step);
        }
    }

    pub fn moving(&self) -> bool {
        (0..3).any(|i| (self.target[i] - self.now[i]).abs() > 1e-9)
    }
}

/// Where the camera is and how it looks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// The robot's true pose.
    pub robot: [f64; 3],
    pub height: f64,
    pub pan: f64,
    pub tilt: f64,
    pub hfov: f64,
    pub width: u32,
    pub height_px: u32,
}

const FLOOR: [u8; 3] = [90, 80, 70];
const CEILING: [u8; 3] = [235, 235, 230];
const WALL: [u8; 3] = [200, 200, 195];
/// A person's face and hands as the camera paints them.
pub const SKIN: [u8; 3] = [225, 180, 150];
/// Above this height a person is their face (a second colour, so a picture of one is plain).
const SHOULDER: f64 = 1.45;

/// Renders `view` into `out` (RGB8, rows from the top, `width × height_px × 3` bytes).
pub fn render(world: &World, scene: &Scene, people: &[Walker], now: f64, v: &View, out: &mut [u8]) {
    let (w, h) = (v.width as usize, v.height_px as usize);
    let f = (v.width as f64 / 2.0) / (v.hfov / 2.0).tan();
    let (st, ct) = v.tilt.sin_cos();
    let yaw = v.robot[2] + v.pan;
    let (sy, cy) = yaw.sin_cos();
    let origin = (v.robot[0], v.robot[1]);
    for row in 0..h {
        let cz = -((row as f64 + 0.5) - h as f64 / 2.0) / f;
        for col in 0..w {
            let cyl = -((col as f64 + 0.5) - w as f64 / 2.0) / f;
            // Camera frame x ahead, y left, z up; pitch by tilt, then yaw.
            let xp = ct - cz * st;
            let z = st + cz * ct;
            let x = xp * cy - cyl * sy;
            let y = xp * sy + cyl * cy;
            let px = pixel(world, scene, people, now, origin, v.height, (x, y, z));
            let i = (row * w + col) * 3;
            out[i..i + 3].copy_from_slice(&px);
        }
    }
}

/// The colour seen along the 3-D direction `d` from (`origin`, `cam_z`).
fn pixel(
    world: &World,
    scene: &Scene,
    people: &[Walker],
    now: f64,
    origin: (f64, f64),
    cam_z: f64,
    d: (f64, f64, f64),
) -> [u8; 3] {
    let hn = d.0.hypot(d.1);
    let dir = (d.0 / hn, d.1 / hn);
    let slope = d.2 / hn;
    let plane = if slope < 0.0 {
        (cam_z / -slope, FLOOR)
    } else if slope > 0.0 {
        ((world.wall_height - cam_z) / slope, CEILING)
    } else {
        (f64::INFINITY, WALL)
    };
    let mut start = 0.0;
    // A ray passing over a low object or a person's head goes on to what is behind.
    for _ in 0..4 {
        let o = (origin.0 + dir.0 * start, origin.1 + dir.1 * start);
        let Some((t, hit)) = scene.cast(o, dir, 40.0, people, now, PeopleAs::Bodies) else {
            break;
        };
        let s = start + t;
        if plane.0 < s {
            return plane.1;
        }
        let z = cam_z + slope * s;
        match hit {
            Hit::Wall => {
                let p = (origin.0 + dir.0 * s, origin.1 + dir.1 * s);
                return wall_colour(world, p, z);
            }
            Hit::Person { index } if z <= BODY_HEIGHT => {
                return if z > SHOULDER {
                    SKIN
                } else {
                    people[index].spec.colour
                };
            }
            Hit::Object { index } if z <= scene.object_height(index) => {
                return world.objects[index].colour;
            }
            _ => start = s + 0.02,
        }
    }
    plane.1
}

/// A wall's colour at world point `p`, height `z`: a segment's texture where there is one.
fn wall_colour(world: &World, p: (f64, f64), z: f64) -> [u8; 3] {
    for s in &world.segments {
        let (ax, ay) = s.along();
        let (rx, ry) = (p.0 - s.from[0], p.1 - s.from[1]);
        let off = rx * ay - ry * ax;
        if off.abs() < 0.03
            && let Some(c) = s.texture(rx * ax + ry * ay, z - s.bottom)
        {
            return c;
        }
    }
    WALL
}
