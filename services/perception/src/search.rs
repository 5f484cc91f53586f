//! The object search of §7.1.2 ("search for an object"): known objects found in the PTU's
//! pictures, each posted with its distance and bearing.
//!
//! The thesis matched SIFT feature points against a reference set and took the distance from the
//! ratio of the points' scales to the reference's, the bearing from their mean position and the
//! PTU's orientation. The simulator paints an object in one flat colour, so here the reference is
//! an object's colour and its physical width: the picture's pixels near that colour are grouped
//! into connected blobs, the largest blob not cut by the picture's edge is the object, its
//! apparent width against the known width gives the distance (the same scale-ratio idea), and its
//! centre column with the pan and the robot's heading gives the bearing.
//!
//! The catalogue of known objects is a TOML file (`[[object]]` name, kind, colour, width,
//! height); a bad one is refused with its file, line and column.

use std::path::Path;

use ipc_types::ptu::{ImageHeader, PixelFormat};
use serde::Deserialize;

/// One object the search knows how to recognise.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Known {
    pub name: String,
    pub kind: String,
    /// Its colour as the camera sees it, 0–255 each.
    pub colour: [u8; 3],
    /// Its width across [m] (a ball's diameter) and height [m].
    pub width: f64,
    pub height: f64,
    /// How far a pixel's channels may be from `colour` and still be the object.
    #[serde(default = "default_tolerance")]
    pub tolerance: u8,
}

fn default_tolerance() -> u8 {
    24
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct CatalogueFile {
    #[serde(rename = "object", default)]
    objects: Vec<Known>,
}

/// Why a catalogue cannot be used: `file:line:col: problem` each.
#[derive(Debug, Clone, PartialEq)]
pub struct CatalogueError(pub Vec<String>);

impl std::fmt::Display for CatalogueError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0.join("\n"))
    }
}

impl std::error::Error for CatalogueError {}

/// Reads a catalogue of known objects.
pub fn load(path: &Path) -> Result<Vec<Known>, CatalogueError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CatalogueError(vec![format!("{}: {e}", path.display())]))?;
    parse(&text, path)
}

pub fn parse(text: &str, path: &Path) -> Result<Vec<Known>, CatalogueError> {
    let at = |offset: usize| {
        let before = &text[..offset.min(text.len())];
        let line = before.matches('\n').count() + 1;
        let col = before
            .rfind('\n')
            .map_or(before.len(), |i| before.len() - i - 1)
            + 1;
        (line, col)
    };
    let file: CatalogueFile = toml::from_str(text).map_err(|e| {
        let (line, col) = e.span().map_or((1, 1), |s| at(s.start));
        CatalogueError(vec![format!(
            "{}:{line}:{col}: {}",
            path.display(),
            e.message()
        )])
    })?;
    let mut problems = Vec::new();
    for o in &file.objects {
        if !(o.width > 0.0 && o.height > 0.0) {
            // Point at the object's name: the table it is in.
            let (line, col) = text.find(&format!("\"{}\"", o.name)).map_or((1, 1), at);
            problems.push(format!(
                "{}:{line}:{col}: object `{}`: width and height must be above 0 m",
                path.display(),
                o.name
            ));
        }
    }
    if problems.is_empty() {
        Ok(file.objects)
    } else {
        Err(CatalogueError(problems))
    }
}

/// A known object found in a picture.
#[derive(Debug, Clone, PartialEq)]
pub struct Found {
    pub name: String,
    pub kind: String,
    /// From the camera to the object's centre [m], and its direction in the world [rad].
    pub distance: f64,
    pub bearing: f64,
    /// Where that puts it on the floor plan [m].
    pub x: f64,
    pub y: f64,
    /// Pixels of the blob.
    pub pixels: usize,
}

/// A blob of matching pixels: its size and its column and row extents.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Blob {
    pixels: usize,
    left: usize,
    right: usize,
    top: usize,
    bottom: usize,
}

/// How far (as a share of the distance) the size's distance may differ from where the object's
/// lowest pixel meets the floor.
const FLOOR_AGREEMENT: f64 = 0.25;

/// Blobs smaller than this are noise, not an object.
const MIN_PIXELS: usize = 12;

/// Connected (4-neighbour) blobs of pixels within `tol` of `colour`.
fn blobs(h: &ImageHeader, px: &[u8], colour: [u8; 3], tol: u8) -> Vec<Blob> {
    let (w, ht) = (h.width as usize, h.height as usize);
    let near = |i: usize| (0..3).all(|k| px[i * 3 + k].abs_diff(colour[k]) <= tol);
    let mut seen = vec![false; w * ht];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for start in 0..w * ht {
        if seen[start] || !near(start) {
            continue;
        }
        seen[start] = true;
        stack.push(start);
        let mut b = Blob {
            pixels: 0,
            left: usize::MAX,
            right: 0,
            top: usize::MAX,
            bottom: 0,
        };
        while let Some(i) = stack.pop() {
            let (x, y) = (i % w, i / w);
            b.pixels += 1;
            b.left = b.left.min(x);
            b.right = b.right.max(x);
            b.top = b.top.min(y);
            b.bottom = b.bottom.max(y);
            let mut visit = |j: usize| {
                if !seen[j] && near(j) {
                    seen[j] = true;
                    stack.push(j);
                }
            };
            if x > 0 {
                visit(i - 1);
            }
            if x + 1 < w {
                visit(i + 1);
            }
            if y > 0 {
                visit(i - w);
            }
            if y + 1 < ht {
                visit(i + w);
            }
        }
        out.push(b);
    }
    out
}

/// The known objects in one picture, with distance and bearing.
pub fn search(h: &ImageHeader, px: &[u8], known: &[Known]) -> Vec<Found> {
    if h.format != PixelFormat::Rgb8 || px.len() < h.payload_len() || h.width < 3 || h.height < 3 {
        return Vec::new();
    }
    let (w, ht) = (h.width as usize, h.height as usize);
    let f = (f64::from(h.width) / 2.0) / (h.hfov / 2.0).tan();
    let mut out = Vec::new();
    for k in known {
        // A blob cut by the picture's edge has an unknown width: not measured.
        let best = blobs(h, px, k.colour, k.tolerance)
            .into_iter()
            .filter(|b| b.pixels >= MIN_PIXELS && b.left > 0 && b.right + 1 < w)
            .filter(|b| b.top > 0 && b.bottom + 1 < ht)
            .max_by_key(|b| b.pixels);
        let Some(b) = best else { continue };
        // Angles of the blob's outer edges from the optical axis (left positive).
        let angle = |col: f64| (f64::from(h.width) / 2.0 - col).atan2(f);
        let (a_left, a_right) = (angle(b.left as f64), angle(b.right as f64 + 1.0));
        let half = (a_left - a_right).abs() / 2.0;
        if half <= 0.0 {
            continue;
        }
        // A round object of radius r at distance d subtends 2·asin(r / d).
        let distance = (k.width / 2.0) / half.sin();
        let bearing = h.robot_pose.theta + h.pan + (a_left + a_right) / 2.0;
        // The distance is along the ray, tilted; on the floor plan it is shorter.
        let row = (b.top + b.bottom) as f64 / 2.0 + 0.5;
        let elevation = h.tilt + (f64::from(h.height) / 2.0 - row).atan2(f);
        let plan = distance * elevation.cos();
        // A check the size cannot give: the object stands on the floor, so the ray to its lowest
        // pixel meets the floor about where it is. A blob partly hidden (by a table leg, say)
        // looks narrower and so farther; the two then disagree and the sighting is dropped.
        let down = -(h.tilt + (f64::from(h.height) / 2.0 - (b.bottom as f64 + 1.0)).atan2(f));
        if down > 0.0 {
            let floor = h.camera_height / down.tan();
            if (plan - floor).abs() > FLOOR_AGREEMENT * floor.max(0.5) {
                continue;
            }
        }
        out.push(Found {
            name: k.name.clone(),
            kind: k.kind.clone(),
            distance,
            bearing,
            x: h.robot_pose.x + plan * bearing.cos(),
            y: h.robot_pose.y + plan * bearing.sin(),
            pixels: b.pixels,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::Pose2;
    use sim::camera::{View, render};
    use sim::scene::Scene;
    use sim::world::World;

    const LAB: &str = r#"
name = "lab"
start = [1.0, 1.0, 0.0]
[[wall]]
points = [[0.0, 0.0], [10.0, 0.0], [10.0, 8.0], [0.0, 8.0], [0.0, 0.0]]
[[object]]
name = "blue-ball"
kind = "ball"
shape = "disc"
at = [6.0, 3.0]
size = [0.3, 0.3]
height = 0.3
colour = [30, 60, 220]
[[object]]
name = "crate"
kind = "box"
shape = "box"
at = [3.0, 6.0]
size = [0.6, 0.6]
height = 0.5
colour = [200, 120, 40]
"#;

    const CATALOGUE: &str = r#"
[[object]]
name = "blue-ball"
kind = "ball"
colour = [30, 60, 220]
width = 0.3
height = 0.3
"#;

    /// A 320×240 picture from the robot at `robot` with the camera at 1.35 m turned by `pan`,
    /// tilted by `tilt`.
    fn picture(robot: [f64; 3], pan: f64, tilt: f64) -> (ImageHeader, Vec<u8>) {
        let world = World::parse(LAB, Path::new("lab.toml")).expect("world");
        let scene = Scene::new(&world);
        let hfov = 48.8f64.to_radians();
        let view = View {
            robot,
            height: 1.35,
            pan,
            tilt,
            hfov,
            width: 320,
            height_px: 240,
        };
        let mut px = vec![0u8; 320 * 240 * 3];
        render(&world, &scene, &[], 0.0, &view, &mut px);
        let h = ImageHeader {
            robot_pose: Pose2 {
                x: robot[0],
                y: robot[1],
                theta: robot[2],
            },
            pan,
            tilt,
            zoom: 1.0,
            hfov,
            camera_height: 1.35,
            width: 320,
            height: 240,
            format: PixelFormat::Rgb8.into(),
            ..Default::default()
        };
        (h, px)
    }

    fn catalogue() -> Vec<Known> {
        parse(CATALOGUE, Path::new("known.toml")).expect("catalogue")
    }

    #[test]
    fn the_ball_is_found_where_it_is_from_its_apparent_size_and_bearing() {
        // From (1, 1) the ball at (6, 3) is 5.39 m away at 21.8°; the camera looks a little off
        // it and down at it.
        for (pan, tilt) in [(0.38, -0.2), (0.25, -0.15), (0.5, -0.25)] {
            let (h, px) = picture([1.0, 1.0, 0.0], pan, tilt);
            let found = search(&h, &px, &catalogue());
            assert_eq!(found.len(), 1, "pan {pan}: {found:?}");
            let f = &found[0];
            let off = (f.x - 6.0).hypot(f.y - 3.0);
            eprintln!(
                "pan {pan}: {} px, {:.2} m at {:.1}°, {off:.2} m from the ball",
                f.pixels,
                f.distance,
                f.bearing.to_degrees()
            );
            assert!(off < 0.35, "{f:?} is {off:.2} m off");
            assert!((f.bearing - 2f64.atan2(5.0)).abs() < 0.02, "{f:?}");
        }
    }

    #[test]
    fn a_picture_without_the_object_finds_nothing_and_other_colours_are_not_it() {
        // Turned away from the ball, towards the crate (another colour).
        let (h, px) = picture([1.0, 1.0, 0.0], 1.2, -0.15);
        assert!(search(&h, &px, &catalogue()).is_empty());
    }

    /// Half the ball hidden behind a post: it looks half as wide, so twice as far — but its
    /// lowest pixel is where it is, and the two disagree: no sighting rather than a wrong one.
    #[test]
    fn a_partly_hidden_object_is_not_placed_where_its_size_says() {
        let (h, mut px) = picture([1.0, 1.0, 0.0], 0.38, -0.2);
        let found = search(&h, &px, &catalogue());
        assert_eq!(found.len(), 1);
        // Paint the blob's left half grey (the post in front of it).
        let ball = [30u8, 60, 220];
        let cols: Vec<usize> = (0..320)
            .filter(|c| (0..240).any(|r| px[(r * 320 + c) * 3..][..3] == ball))
            .collect();
        let mid = (cols[0] + cols[cols.len() - 1]) / 2;
        for r in 0..240 {
            for c in cols[0]..mid {
                let i = (r * 320 + c) * 3;
                if px[i..i + 3] == ball {
                    px[i..i + 3].copy_from_slice(&[90, 90, 90]);
                }
            }
        }
        assert!(search(&h, &px, &catalogue()).is_empty());
    }

    #[test]
    fn an_object_cut_by_the_edge_of_the_picture_is_not_measured() {
        // The ball just at the left edge: its width cannot be known.
        let (h, px) = picture([1.0, 1.0, 0.0], 0.38 - 24.0f64.to_radians(), -0.2);
        assert!(search(&h, &px, &catalogue()).is_empty());
    }

    #[test]
    fn a_bad_catalogue_is_refused_with_file_line_and_column() {
        let bad = CATALOGUE.replace("width = 0.3", "widht = 0.3");
        let e = parse(&bad, Path::new("known.toml")).expect_err("refused");
        assert!(e.to_string().starts_with("known.toml:6:1:"), "{e}");
        let zero = CATALOGUE.replace("width = 0.3", "width = 0.0");
        let e = parse(&zero, Path::new("known.toml")).expect_err("refused");
        assert!(e.to_string().contains("`blue-ball`"), "{e}");
    }
}
