//! The world's geometry at one instant, for ray casts (laser, camera) and contact tests (bumper):
//! walls as one parry2d polyline (with its bounding-volume tree), objects as parry2d shapes,
//! people's legs and bodies as circles cast analytically.

use nalgebra::{Isometry2, Point2, Vector2};
use parry2d_f64::query::{self, Ray, RayCast};
use parry2d_f64::shape::{Ball, Cuboid, Polyline, SharedShape};

use crate::people::{BODY_RADIUS, LEG_RADIUS, Walker};
use crate::world::{ObjectShape, World};

/// Radius of a chair's or table's leg.
const OBJECT_LEG_RADIUS: f64 = 0.025;

/// What a ray hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Hit {
    Wall,
    Object {
        index: usize,
    },
    /// A person's leg (the laser) or body (the camera).
    Person {
        index: usize,
    },
}

/// Which parts of people a ray sees: the laser, low down, sees legs; the camera sees bodies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PeopleAs {
    Legs,
    Bodies,
}

#[derive(Debug)]
struct Solid {
    shapes: Vec<(Isometry2<f64>, SharedShape)>,
    height: f64,
}

/// Static geometry built once from the world file.
#[derive(Debug)]
pub struct Scene {
    walls: Option<Polyline>,
    objects: Vec<Solid>,
}

impl Scene {
    pub fn new(world: &World) -> Self {
        let lines = world.wall_lines();
        let walls = (!lines.is_empty()).then(|| {
            let mut vertices = Vec::with_capacity(lines.len() * 2);
            let mut indices = Vec::with_capacity(lines.len());
            for (a, b) in &lines {
                let i = u32::try_from(vertices.len()).expect("fewer than 2^32 wall ends");
                vertices.push(*a);
                vertices.push(*b);
                indices.push([i, i + 1]);
            }
            Polyline::new(vertices, Some(indices))
        });
        let objects = world
            .objects
            .iter()
            .map(|o| {
                let c = Vector2::new(o.at[0], o.at[1]);
                let (hx, hy) = (o.size[0] / 2.0, o.size[1] / 2.0);
                let shapes = match o.shape {
                    ObjectShape::Box => vec![(
                        Isometry2::translation(c.x, c.y),
                        SharedShape::new(Cuboid::new(Vector2::new(hx, hy))),
                    )],
                    ObjectShape::Disc => vec![(
                        Isometry2::translation(c.x, c.y),
                        SharedShape::new(Ball::new(hx)),
                    )],
                    ObjectShape::Legs => [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                        .iter()
                        .map(|(sx, sy)| {
                            (
                                Isometry2::translation(
                                    c.x + sx * (hx - OBJECT_LEG_RADIUS),
                                    c.y + sy * (hy - OBJECT_LEG_RADIUS),
                                ),
                                SharedShape::new(Ball::new(OBJECT_LEG_RADIUS)),
                            )
                        })
                        .collect(),
                };
                Solid {
                    shapes,
                    height: o.height,
                }
            })
            .collect();
        Self { walls, objects }
    }

    /// The nearest hit within `max` metres from `origin` along the unit direction `dir`.
    pub fn cast(
        &self,
        origin: (f64, f64),
        dir: (f64, f64),
        max: f64,
        people: &[Walker],
        now: f64,
        as_: PeopleAs,
    ) -> Option<(f64, Hit)> {
        let ray = Ray::new(Point2::new(origin.0, origin.1), Vector2::new(dir.0, dir.1));
        let mut best: Option<(f64, Hit)> = None;
        let mut keep = |t: f64, h: Hit| {
            if t <= max && best.is_none_or(|(b, _)| t < b) {
                best = Some((t, h));
            }
        };
        if let Some(w) = &self.walls
            && let Some(t) = w.cast_ray(&Isometry2::identity(), &ray, max, true)
        {
            keep(t, Hit::Wall);
        }
        for (index, o) in self.objects.iter().enumerate() {
            for (iso, s) in &o.shapes {
                if let Some(t) = s.cast_ray(iso, &ray, max, true) {
                    keep(t, Hit::Object { index });
                }
            }
        }
        for (index, p) in people.iter().enumerate() {
            if !p.present(now) {
                continue;
            }
            match as_ {
                PeopleAs::Legs => {
                    for leg in p.legs() {
                        if let Some(t) = ray_circle(origin, dir, leg, LEG_RADIUS) {
                            keep(t, Hit::Person { index });
                        }
                    }
                }
                PeopleAs::Bodies => {
                    if let Some(t) = ray_circle(origin, dir, (p.x, p.y), BODY_RADIUS) {
                        keep(t, Hit::Person { index });
                    }
                }
            }
        }
        best
    }

    /// Height of object `index`.
    pub fn object_height(&self, index: usize) -> f64 {
        self.objects[index].height
    }

    /// Whether a disc of `radius` at `at` touches a wall, and whether it touches anything else
    /// (an object or a person's legs).
    pub fn contacts(
        &self,
        at: (f64, f64),
        radius: f64,
        people: &[Walker],
        now: f64,
    ) -> (bool, bool) {
        let (wall, other) = self.touches(at, radius, people, now);
        (wall, other.is_some())
    }

    /// Whether a disc of `radius` at `at` touches a wall, and the first object or person it
    /// touches (as a [`Hit`]: which one).
    pub fn touches(
        &self,
        at: (f64, f64),
        radius: f64,
        people: &[Walker],
        now: f64,
    ) -> (bool, Option<Hit>) {
        let iso = Isometry2::translation(at.0, at.1);
        let disc = Ball::new(radius);
        let wall = self.walls.as_ref().is_some_and(|w| {
            query::intersection_test(&Isometry2::identity(), w, &iso, &disc).unwrap_or(false)
        });
        let object = self.objects.iter().position(|o| {
            o.shapes
                .iter()
                .any(|(i, s)| query::intersection_test(i, s.as_ref(), &iso, &disc).unwrap_or(false))
        });
        let person = || {
            people.iter().position(|p| {
                p.present(now)
                    && p.legs()
                        .iter()
                        .any(|l| (l.0 - at.0).hypot(l.1 - at.1) < radius + LEG_RADIUS)
            })
        };
        let other = match object {
            Some(index) => Some(Hit::Object { index }),
            None => person().map(|index| Hit::Person { index }),
        };
        (wall, other)
    }
}

/// Distance along a unit ray to a circle, if it hits it ahead (from outside).
pub fn ray_circle(o: (f64, f64), d: (f64, f64), c: (f64, f64), r: f64) -> Option<f64> {
    let (cx, cy) = (c.0 - o.0, c.1 - o.1);
    let along = cx * d.0 + cy * d.1;
    let perp2 = cx * cx + cy * cy - along * along;
    if perp2 > r * r {
        return None;
    }
    let t = along - (r * r - perp2).sqrt();
    (t >= 0.0).then_some(t)
}
