//! The world file (docs/rules.md, "The simulator"): the wall line map (the thesis's "line vector
//! map", Fig. 6.9), the roadmap of Algorithm 2, wall segments with their size and texture (§7.2.4),
//! objects, named places (the "predefined free places" of §7.2.1) and people with scripted or
//! random walks.
//!
//! TOML, read in two stages like the robot configuration: serde with unknown keys refused (the
//! error names file, line and column), then checks that report every problem at once.

use std::path::{Path, PathBuf};

use nalgebra::Point2;
use serde::Deserialize;

use seeded_rng::hash01;

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct World {
    pub name: String,
    /// Height of every wall [m] (the camera sees the ceiling above it).
    #[serde(default = "default_wall_height")]
    pub wall_height: f64,
    /// Where the robot starts: x, y [m], θ [rad].
    pub start: [f64; 3],
    #[serde(default, rename = "wall")]
    pub walls: Vec<Wall>,
    #[serde(default)]
    pub roadmap: RoadmapSpec,
    #[serde(default, rename = "place")]
    pub places: Vec<Place>,
    #[serde(default, rename = "segment")]
    pub segments: Vec<Segment>,
    #[serde(default, rename = "object")]
    pub objects: Vec<Object>,
    #[serde(default, rename = "person")]
    pub people: Vec<Person>,
}

fn default_wall_height() -> f64 {
    2.4
}

/// A wall as a polyline through `points`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wall {
    pub points: Vec<[f64; 2]>,
}

#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadmapSpec {
    #[serde(default)]
    pub nodes: Vec<[f64; 2]>,
    /// Pairs of node indices (0-based).
    #[serde(default)]
    pub edges: Vec<[usize; 2]>,
}

/// A named free place: x, y, θ.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Place {
    pub name: String,
    pub pose: [f64; 3],
}

/// A rectangle on a wall, from `from` to `to` along it and `bottom` to `top` in height, covered by
/// a texture of coloured square cells (each cell's colour a hash of `seed` and its indices), so a
/// stitched picture of it can be compared with this ground truth cell by cell.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Segment {
    pub name: String,
    pub from: [f64; 2],
    pub to: [f64; 2],
    pub bottom: f64,
    pub top: f64,
    #[serde(default = "default_cell")]
    pub cell: f64,
    #[serde(default)]
    pub seed: u64,
}

fn default_cell() -> f64 {
    0.1
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ObjectShape {
    /// An axis-aligned box of `size` = (x extent, y extent).
    Box,
    /// A disc of diameter `size[0]`.
    Disc,
    /// Four thin legs at the corners of `size` (a chair or a table, as the laser sees it).
    Legs,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Object {
    pub name: String,
    pub kind: String,
    pub shape: ObjectShape,
    /// Centre x, y [m].
    pub at: [f64; 2],
    pub size: [f64; 2],
    #[serde(default = "default_object_height")]
    pub height: f64,
    /// 0–255 each.
    #[serde(default = "default_colour")]
    pub colour: [u8; 3],
}

fn default_object_height() -> f64 {
    0.8
}
fn default_colour() -> [u8; 3] {
    [120, 90, 60]
}

/// A person: walks the `path` waypoints (looping when `repeat`), or, with `random`, from roadmap
/// node to a neighbouring node at random; appears at `start_s` and pauses `pause_s` at each point
/// (or `pauses[i]` at path point i).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Person {
    pub name: String,
    #[serde(default)]
    pub path: Vec<[f64; 2]>,
    #[serde(default)]
    pub random: bool,
    #[serde(default = "default_speed")]
    pub speed: f64,
    #[serde(default)]
    pub start_s: f64,
    /// Leaves the world (is no longer seen) after this time, if given.
    pub leave_s: Option<f64>,
    #[serde(default)]
    pub pause_s: f64,
    /// Pauses at the points of `path` in turn [s], where they differ from `pause_s` (a person
    /// who stops to look at a wall, say); points beyond the list pause `pause_s`.
    #[serde(default)]
    pub pauses: Vec<f64>,
    #[serde(default)]
    pub repeat: bool,
    #[serde(default = "default_shirt")]
    pub colour: [u8; 3],
}

fn default_speed() -> f64 {
    0.6
}
fn default_shirt() -> [u8; 3] {
    [200, 40, 40]
}

/// Every problem of a world file, as `file:line:col: message`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}", .0.join("\n"))]
pub struct WorldError(pub Vec<String>);

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let head = &text[..offset.min(text.len())];
    let line = head.matches('\n').count() + 1;
    let col = head.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// Where the `index`-th `[[table]]` starts (1-based line, column).
fn table_pos(text: &str, table: &str, index: usize) -> (usize, usize) {
    if table == "roadmap-edges" {
        return text.find("edges").map_or((1, 1), |o| line_col(text, o));
    }
    let header = format!("[[{table}]]");
    text.match_indices(&header)
        .nth(index)
        .map_or((1, 1), |(i, _)| line_col(text, i))
}

impl World {
    pub fn load(path: &Path) -> Result<Self, WorldError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| WorldError(vec![format!("{}: {e}", path.display())]))?;
        Self::parse(&text, path)
    }

    pub fn parse(text: &str, path: &Path) -> Result<Self, WorldError> {
        let file = path.display();
        let world: World = toml::from_str(text).map_err(|e| {
            let (line, col) = e.span().map_or((1, 1), |s| line_col(text, s.start));
            WorldError(vec![format!("{file}:{line}:{col}: {}", e.message())])
        })?;
        let mut problems = Vec::new();
        let mut at = |table: &str, i: usize, msg: String| {
            let (line, col) = table_pos(text, table, i);
            problems.push(format!("{file}:{line}:{col}: {msg}"));
        };
        world.check_layout(&mut at);
        world.check_people(&mut at);
        if problems.is_empty() {
            Ok(world)
        } else {
            Err(WorldError(problems))
        }
    }

    /// The walls, roadmap, places, segments and objects: each problem given to `at` with the
    /// table and index it is in.
    fn check_layout(&self, at: &mut impl FnMut(&str, usize, String)) {
        let world = self;
        for (i, w) in world.walls.iter().enumerate() {
            if w.points.len() < 2 {
                at("wall", i, "a wall needs at least two points".into());
            }
        }
        let n = world.roadmap.nodes.len();
        for (i, e) in world.roadmap.edges.iter().enumerate() {
            if e[0] >= n || e[1] >= n {
                at(
                    "roadmap-edges",
                    0,
                    format!(
                        "roadmap edge {i} ({}, {}) names a node beyond the {n} nodes",
                        e[0], e[1]
                    ),
                );
            }
        }
        let mut names = std::collections::BTreeSet::new();
        for (i, p) in world.places.iter().enumerate() {
            if !names.insert(p.name.as_str()) {
                at("place", i, format!("place `{}` is defined twice", p.name));
            }
        }
        for (i, s) in world.segments.iter().enumerate() {
            if s.top <= s.bottom || s.bottom < 0.0 || s.top > world.wall_height {
                at(
                    "segment",
                    i,
                    format!(
                        "segment `{}`: need 0 <= bottom < top <= wall_height ({})",
                        s.name, world.wall_height
                    ),
                );
            }
            if s.cell <= 0.0 || s.length() < s.cell {
                at(
                    "segment",
                    i,
                    format!(
                        "segment `{}`: its cell must be positive and fit in it",
                        s.name
                    ),
                );
            }
        }
        for (i, o) in world.objects.iter().enumerate() {
            if o.size[0] <= 0.0 || o.size[1] <= 0.0 || o.height <= 0.0 {
                at(
                    "object",
                    i,
                    format!("object `{}`: sizes must be positive", o.name),
                );
            }
        }
    }

    /// The people: a path or a random walk (which needs roadmap edges), a positive speed, and
    /// pauses that fit their path.
    fn check_people(&self, at: &mut impl FnMut(&str, usize, String)) {
        let world = self;
        for (i, p) in world.people.iter().enumerate() {
            if p.random != p.path.is_empty() {
                at(
                    "person",
                    i,
                    format!(
                        "person `{}`: give either a `path` or `random = true`",
                        p.name
                    ),
                );
            }
            if p.random && world.roadmap.edges.is_empty() {
                at(
                    "person",
                    i,
                    format!(
                        "person `{}` walks at random, which needs roadmap edges",
                        p.name
                    ),
                );
            }
            if p.speed <= 0.0 {
                at(
                    "person",
                    i,
                    format!("person `{}`: speed must be positive", p.name),
                );
            }
            if p.pauses.len() > p.path.len() || p.pauses.iter().any(|t| t.is_nan() || *t < 0.0) {
                at(
                    "person",
                    i,
                    format!(
                        "person `{}`: `pauses` gives at most one time of 0 s or more per point of `path`",
                        p.name
                    ),
                );
            }
        }
    }

    /// Every wall as line segments.
    pub fn wall_lines(&self) -> Vec<(Point2<f64>, Point2<f64>)> {
        self.walls
            .iter()
            .flat_map(|w| {
                w.points
                    .windows(2)
                    .map(|p| (Point2::new(p[0][0], p[0][1]), Point2::new(p[1][0], p[1][1])))
            })
            .collect()
    }

    pub fn place(&self, name: &str) -> Option<&Place> {
        self.places.iter().find(|p| p.name == name)
    }

    pub fn segment(&self, name: &str) -> Option<&Segment> {
        self.segments.iter().find(|s| s.name == name)
    }
}

/// The named free places (name, x, y, θ) of the world file given on a command line (found as
/// [`resolve`] finds it): where `random_goto` drives and an Action's `place` reserves (§7.2.1).
pub fn named_places(path: &Path) -> Result<Vec<(String, [f64; 3])>, WorldError> {
    let world = World::load(&resolve(path))?;
    Ok(world.places.into_iter().map(|p| (p.name, p.pose)).collect())
}

/// Finds a world file given on the command line: as given, else relative to the workspace.
pub fn resolve(path: &Path) -> PathBuf {
    if path.exists() {
        return path.to_path_buf();
    }
    let here = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(path);
    if here.exists() {
        here
    } else {
        path.to_path_buf()
    }
}

impl Segment {
    pub fn length(&self) -> f64 {
        (self.to[0] - self.from[0]).hypot(self.to[1] - self.from[1])
    }

    /// Unit vector along the segment, from `from` to `to`.
    pub fn along(&self) -> (f64, f64) {
        let l = self.length().max(f64::MIN_POSITIVE);
        (
            (self.to[0] - self.from[0]) / l,
            (self.to[1] - self.from[1]) / l,
        )
    }

    /// The world point at `u` metres along the segment and height `z`.
    pub fn point(&self, u: f64, z: f64) -> [f64; 3] {
        let (ax, ay) = self.along();
        [self.from[0] + ax * u, self.from[1] + ay * u, z]
    }

    /// Ground truth: the texture's colour at `u` metres along and `v` metres above `bottom`, or
    /// `None` outside the segment.
    pub fn texture(&self, u: f64, v: f64) -> Option<[u8; 3]> {
        if !(0.0..self.length()).contains(&u) || !(0.0..self.top - self.bottom).contains(&v) {
            return None;
        }
        let i = (u / self.cell).floor() as i64;
        let j = (v / self.cell).floor() as i64;
        let s = self.seed as i64;
        let c = |k: i64| (40.0 + 200.0 * hash01(&[s, i, j, k])) as u8;
        Some([c(0), c(1), c(2)])
    }

    /// The texture as an image of `px_per_m` pixels per metre, rows from the top down (RGB8).
    pub fn texture_image(&self, px_per_m: f64) -> (u32, u32, Vec<u8>) {
        let w = (self.length() * px_per_m).round().max(1.0) as u32;
        let h = ((self.top - self.bottom) * px_per_m).round().max(1.0) as u32;
        let mut out = Vec::with_capacity(w as usize * h as usize * 3);
        for row in 0..h {
            let v = self.top - self.bottom - (f64::from(row) + 0.5) / px_per_m;
            for col in 0..w {
                let u = (f64::from(col) + 0.5) / px_per_m;
                out.extend_from_slice(&self.texture(u, v).unwrap_or([0, 0, 0]));
            }
        }
        (w, h, out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str = r#"
name = "t"
start = [1.0, 1.0, 0.0]
[[wall]]
points = [[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [0.0, 3.0], [0.0, 0.0]]
[[segment]]
name = "s"
from = [0.0, 3.0]
to = [2.0, 3.0]
bottom = 0.5
top = 1.5
seed = 3
"#;

    #[test]
    fn a_small_world_reads_and_its_texture_is_stable() {
        let w = World::parse(SMALL, Path::new("small.toml")).expect("valid");
        assert_eq!(w.wall_lines().len(), 4);
        let s = w.segment("s").expect("segment");
        assert_eq!(s.texture(0.05, 0.05), s.texture(0.01, 0.09));
        assert_ne!(s.texture(0.05, 0.05), s.texture(0.15, 0.05));
        assert_eq!(s.texture(2.1, 0.5), None);
        let (w_px, h_px, img) = s.texture_image(50.0);
        assert_eq!((w_px, h_px), (100, 50));
        assert_eq!(img.len(), 100 * 50 * 3);
    }

    #[test]
    fn an_unknown_key_is_refused_with_its_line_and_column() {
        let bad = SMALL.replace("seed = 3", "sed = 3");
        let e = World::parse(&bad, Path::new("w.toml")).expect_err("refused");
        assert!(e.to_string().starts_with("w.toml:"), "{e}");
        assert!(e.to_string().contains("sed"), "{e}");
    }

    #[test]
    fn every_problem_is_reported_at_its_table() {
        let bad = format!(
            "{SMALL}\n[[person]]\nname = \"p\"\nspeed = -1.0\n[[segment]]\nname = \"x\"\nfrom = [0.0, 0.0]\nto = [1.0, 0.0]\nbottom = 2.0\ntop = 1.0\n"
        );
        let e = World::parse(&bad, Path::new("w.toml")).expect_err("refused");
        let lines: Vec<&str> = e.0.iter().map(String::as_str).collect();
        assert_eq!(lines.len(), 3, "{lines:?}");
        assert!(lines.iter().any(|l| l.contains("either a `path`")));
        assert!(lines.iter().any(|l| l.contains("speed must be positive")));
        assert!(
            lines
                .iter()
                .any(|l| l.starts_with("w.toml:17:1:") && l.contains("bottom < top"))
        );
    }
}
