//! Localization against the wall map: the laser's view of the walls corrects odometry's drift.
//!
//! Odometry wanders a centimetre or two and half a degree from the truth (it integrates wheel
//! motion); the thesis's robot lived with that, and so did this one until the textures of §7.2.2
//! showed it: each picture is projected onto its wall from the pose the robot believed, so a
//! picture taken from 1.5 cm off lands 1.5 cm off. The laser sees the same walls the map has, to
//! ±1 cm a beam and hundreds of beams a scan, so the pose the scan fits best is known to a few
//! millimetres wherever the walls pin it.
//!
//! Each scan is matched to the map by point-to-line ICP from the pose odometry and the last
//! correction predict: every beam's end is paired with the nearest wall within a gate that
//! narrows each round, and the small rigid motion that brings the ends onto their walls is solved
//! in the least-squares sense (Huber weights, so a person's leg or a chair near a wall pulls
//! little). A direction the walls do not pin (along a bare corridor) is held where odometry put it
//! by a weak prior, so the fit never slides along it. A fit with too few ends on walls, or one that
//! would move the robot further than odometry can drift, is not taken. The believed pose is then
//! the correction (a rigid transform) applied to odometry, until the next scan.

use nalgebra::Point2;

/// Tuning, metres and radians.
#[derive(Debug, Clone, PartialEq)]
pub struct LocalizeConfig {
    /// A beam's end is paired with a wall within this distance in the first round, and within a
    /// third of it by the last.
    pub gate: f64,
    /// Residuals beyond this count linearly (Huber), not squared.
    pub huber: f64,
    pub rounds: usize,
    /// Ends on walls a fit needs.
    pub min_pairs: usize,
    /// The most a fit may move the pose from the prediction (odometry drifts less).
    pub max_step: f64,
    pub max_turn: f64,
    /// Every how many beams one is used.
    pub beam_step: usize,
    /// A scan is fitted once odometry moved this far or turned this much since the last one
    /// fitted (its drift grows over metres, not scans; the fit costs a few hundred thousand
    /// distance tests).
    pub every_m: f64,
    pub every_rad: f64,
}

impl Default for LocalizeConfig {
    fn default() -> Self {
        Self {
            gate: 0.15,
            huber: 0.02,
            rounds: 6,
            min_pairs: 40,
            max_step: 0.15,
            max_turn: 3f64.to_radians(),
            beam_step: 3,
            every_m: 0.1,
            every_rad: 3f64.to_radians(),
        }
    }
}

type Xy = (f64, f64);

/// Where the walls are, as line segments.
#[derive(Debug, Clone)]
pub struct WallMap {
    walls: Vec<(Point2<f64>, Point2<f64>)>,
}

impl WallMap {
    pub fn new(walls: Vec<(Point2<f64>, Point2<f64>)>) -> Self {
        Self { walls }
    }

    /// The nearest point on any wall to `p` and that wall's unit normal, if one is within `gate`.
    fn nearest(&self, p: (f64, f64), gate: f64) -> Option<(Xy, Xy)> {
        let mut best: Option<(f64, Xy, Xy)> = None;
        for (a, b) in &self.walls {
            let (dx, dy) = (b.x - a.x, b.y - a.y);
            let len2 = dx * dx + dy * dy;
            if len2 < 1e-12 {
                continue;
            }
            // Cheap reject: outside the segment's box grown by the gate.
            if p.0 < a.x.min(b.x) - gate
                || p.0 > a.x.max(b.x) + gate
                || p.1 < a.y.min(b.y) - gate
                || p.1 > a.y.max(b.y) + gate
            {
                continue;
            }
            let t = (((p.0 - a.x) * dx + (p.1 - a.y) * dy) / len2).clamp(0.0, 1.0);
            let c = (a.x + t * dx, a.y + t * dy);
            let d = (p.0 - c.0).hypot(p.1 - c.1);
            if d <= gate && best.is_none_or(|(bd, ..)| d < bd) {
                let len = len2.sqrt();
                best = Some((d, c, (-dy / len, dx / len)));
            }
        }
        best.map(|(_, c, n)| (c, n))
    }
}

/// The pose `p` ⊕ the point `q` of its frame.
fn apply(p: [f64; 3], q: (f64, f64)) -> (f64, f64) {
    let (s, c) = p[2].sin_cos();
    (p[0] + c * q.0 - s * q.1, p[1] + s * q.0 + c * q.1)
}

/// How one scan fitted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    pub pose: [f64; 3],
    /// Ends paired with walls in the last round, and their RMS distance [m].
    pub pairs: usize,
    pub rms: f64,
}

/// The pose that best puts the scan's ends (`points`, robot frame) on the map's walls, from
/// `predicted`; `None` when it does not fit well enough to be believed.
pub fn fit(
    c: &LocalizeConfig,
    map: &WallMap,
    points: &[(f64, f64)],
    predicted: [f64; 3],
) -> Option<Fit> {
    let mut p = predicted;
    let mut pairs = 0;
    let mut rms = f64::INFINITY;
    for round in 0..c.rounds {
        let gate = c.gate * (1.0 - 2.0 / 3.0 * round as f64 / (c.rounds - 1).max(1) as f64);
        // Normal equations for the increment (δx, δy, δθ), θ about the robot's centre.
        let mut h = [[0.0f64; 3]; 3];
        let mut g = [0.0f64; 3];
        let (mut n, mut sq) = (0usize, 0.0);
        for q in points.iter().step_by(c.beam_step.max(1)) {
            let w = apply(p, *q);
            let Some((on, normal)) = map.nearest(w, gate) else {
                continue;
            };
            let r = (w.0 - on.0) * normal.0 + (w.1 - on.1) * normal.1;
            let arm = (w.0 - p[0], w.1 - p[1]);
            let j = [normal.0, normal.1, normal.1 * arm.0 - normal.0 * arm.1];
            let weight = if r.abs() <= c.huber {
                1.0
            } else {
                c.huber / r.abs()
            };
            for a in 0..3 {
                for b in 0..3 {
                    h[a][b] += weight * j[a] * j[b];
                }
                g[a] += weight * j[a] * r;
            }
            n += 1;
            sq += r * r;
        }
        pairs = n;
        if n < c.min_pairs {
            return None;
        }
        rms = (sq / n as f64).sqrt();
        // The prior: a direction no wall pins stays where it was (a bare corridor's length).
        let prior = 2e-3 * n as f64;
        for (a, row) in h.iter_mut().enumerate() {
            row[a] += prior;
        }
        let delta = solve3(h, [-g[0], -g[1], -g[2]])?;
        // Rotate about the robot's centre, then move.
        p = [p[0] + delta[0], p[1] + delta[1], p[2] + delta[2]];
        if delta[0].hypot(delta[1]) < 1e-5 && delta[2].abs() < 1e-6 && round > 0 {
            break;
        }
    }
    let moved = (p[0] - predicted[0]).hypot(p[1] - predicted[1]);
    let turned = wrap(p[2] - predicted[2]).abs();
    (moved <= c.max_step && turned <= c.max_turn && rms <= c.huber * 2.0).then_some(Fit {
        pose: [p[0], p[1], wrap(p[2])],
        pairs,
        rms,
    })
}

fn wrap(a: f64) -> f64 {
    world_and_bodies::models::wrap(a)
}

/// `m x = v` for a symmetric 3 × 3 `m` (Cramer's rule); `None` when singular.
fn solve3(m: [[f64; 3]; 3], v: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(&m);
    if d.abs() < 1e-15 {
        return None;
    }
    let mut out = [0.0; 3];
    for (k, o) in out.iter_mut().enumerate() {
        let mut mk = m;
        for r in 0..3 {
            mk[r][k] = v[r];
        }
        *o = det(&mk) / d;
    }
    Some(out)
}

/// Odometry with its correction: the believed pose is the correction applied to odometry.
#[derive(Debug, Clone)]
pub struct Localizer {
    pub config: LocalizeConfig,
    map: WallMap,
    /// The rigid transform from odometry's frame to the map's: rotation, then translation.
    correction: [f64; 3],
    /// Odometry at the last scan fitted, and at the last scan.
    last_fitted: Option<[f64; 3]>,
    last_scan: Option<[f64; 3]>,
    fits: u64,
    refused: u64,
}

impl Localizer {
    pub fn new(config: LocalizeConfig, map: WallMap) -> Self {
        Self {
            config,
            map,
            correction: [0.0; 3],
            last_fitted: None,
            last_scan: None,
            fits: 0,
            refused: 0,
        }
    }

    /// The believed pose of an odometry pose.
    pub fn believed(&self, odometry: [f64; 3]) -> [f64; 3] {
        let c = self.correction;
        let (x, y) = apply(c, (odometry[0], odometry[1]));
        [x, y, wrap(odometry[2] + c[2])]
    }

    /// A scan taken at odometry pose `odometry` (`points`: beam ends in the robot's frame):
    /// fitted to the map, it corrects odometry from then on. Returns the fit, or `None` when it
    /// was not believed, or not fitted: the robot has not moved `every_m` or turned `every_rad`
    /// since the last one fitted, nor come to rest somewhere else.
    pub fn scan(&mut self, odometry: [f64; 3], points: &[(f64, f64)]) -> Option<Fit> {
        let apart =
            |a: [f64; 3], b: [f64; 3]| ((a[0] - b[0]).hypot(a[1] - b[1]), wrap(a[2] - b[2]).abs());
        // Come to rest somewhere not fitted yet: fitted once more (where pictures are taken).
        let at_rest = self.last_scan.is_some_and(|s| {
            let (d, t) = apart(s, odometry);
            d < 1e-6 && t < 1e-6
        });
        self.last_scan = Some(odometry);
        if let Some(o) = self.last_fitted {
            let (d, t) = apart(o, odometry);
            let due = d >= self.config.every_m || t >= self.config.every_rad;
            let settled = at_rest && (d >= 1e-3 || t >= 1e-3);
            if !due && !settled {
                return None;
            }
        }
        let predicted = self.believed(odometry);
        let Some(f) = fit(&self.config, &self.map, points, predicted) else {
            self.refused += 1;
            return None;
        };
        // correction ∘ odometry = fitted: the rotation is the heading's difference, the
        // translation what is left.
        let dth = wrap(f.pose[2] - odometry[2]);
        let (s, c) = dth.sin_cos();
        self.correction = [
            f.pose[0] - (c * odometry[0] - s * odometry[1]),
            f.pose[1] - (s * odometry[0] + c * odometry[1]),
            dth,
        ];
        self.last_fitted = Some(odometry);
        self.fits += 1;
        Some(f)
    }

    /// Scans fitted and scans not believed so far.
    pub fn counts(&self) -> (u64, u64) {
        (self.fits, self.refused)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 6 × 4 m room with a 1 m notch in one wall, so every direction is pinned.
    fn room() -> WallMap {
        let pts = [
            (0.0, 0.0),
            (6.0, 0.0),
            (6.0, 4.0),
            (3.0, 4.0),
            (3.0, 3.0),
            (2.0, 3.0),
            (2.0, 4.0),
            (0.0, 4.0),
            (0.0, 0.0),
        ];
        WallMap::new(
            pts.windows(2)
                .map(|w| (Point2::new(w[0].0, w[0].1), Point2::new(w[1].0, w[1].1)))
                .collect(),
        )
    }

    /// A 240° scan of `map` from the true pose `at`, every beam's end to ±`noise` (a fixed
    /// pattern: deterministic).
    fn scan(map: &WallMap, at: [f64; 3], noise: f64) -> Vec<(f64, f64)> {
        let beams = 480;
        (0..beams)
            .filter_map(|i| {
                let a = -120f64.to_radians() + 240f64.to_radians() * i as f64 / (beams - 1) as f64;
                let dir = ((at[2] + a).cos(), (at[2] + a).sin());
                let mut best = f64::INFINITY;
                for (p, q) in &map.walls {
                    // Ray against segment.
                    let (ex, ey) = (q.x - p.x, q.y - p.y);
                    let den = dir.0 * ey - dir.1 * ex;
                    if den.abs() < 1e-12 {
                        continue;
                    }
                    let (wx, wy) = (p.x - at[0], p.y - at[1]);
                    let t = (wx * ey - wy * ex) / den;
                    let u = (wx * dir.1 - wy * dir.0) / den;
                    if t > 0.0 && (0.0..=1.0).contains(&u) {
                        best = best.min(t);
                    }
                }
                let r = best + noise * ((i * 7919 % 13) as f64 / 6.0 - 1.0);
                best.is_finite().then(|| (r * a.cos(), r * a.sin()))
            })
            .collect()
    }

    #[test]
    fn a_scan_puts_a_drifted_pose_back_where_the_walls_say() {
        let map = room();
        let truth = [2.5, 1.5, 0.3];
        let pts = scan(&map, truth, 0.01);
        // Odometry believes 2 cm, 1.5 cm and 0.6° off.
        let drifted = [2.52, 1.485, 0.3 + 0.6f64.to_radians()];
        let f = fit(&LocalizeConfig::default(), &map, &pts, drifted).expect("a fit");
        let off = (f.pose[0] - truth[0]).hypot(f.pose[1] - truth[1]);
        let turn = (f.pose[2] - truth[2]).abs().to_degrees();
        assert!(off < 0.003 && turn < 0.05, "{off} m, {turn}° off");
    }

    #[test]
    fn the_correction_follows_odometry_until_the_next_scan() {
        let map = room();
        let mut l = Localizer::new(LocalizeConfig::default(), map.clone());
        // Odometry 3 cm and 1° off from the start.
        let err = |p: [f64; 3]| [p[0] + 0.03, p[1] - 0.01, p[2] + 1f64.to_radians()];
        let truth = [2.5, 1.5, 0.0];
        assert!(l.scan(err(truth), &scan(&map, truth, 0.005)).is_some());
        // Moved 0.5 m ahead; odometry's error the same: the believed pose is right before the
        // next scan, and again after it.
        let truth2 = [3.0, 1.5, 0.0];
        let b = l.believed(err(truth2));
        assert!((b[0] - truth2[0]).hypot(b[1] - truth2[1]) < 0.01, "{b:?}");
        l.scan(err(truth2), &scan(&map, truth2, 0.005));
        let b = l.believed(err(truth2));
        assert!((b[0] - truth2[0]).hypot(b[1] - truth2[1]) < 0.003, "{b:?}");
        assert_eq!(l.counts(), (2, 0));
    }

    #[test]
    fn a_bare_corridor_holds_its_length_where_odometry_put_it() {
        // Two long parallel walls: across is pinned, along is not.
        let map = WallMap::new(vec![
            (Point2::new(-50.0, 0.0), Point2::new(50.0, 0.0)),
            (Point2::new(-50.0, 2.0), Point2::new(50.0, 2.0)),
        ]);
        let truth = [0.0, 1.0, 0.0];
        let pts = scan(&map, truth, 0.005);
        let f = fit(&LocalizeConfig::default(), &map, &pts, [0.05, 1.02, 0.0]).expect("a fit");
        assert!((f.pose[1] - 1.0).abs() < 0.003, "across: {:?}", f.pose);
        assert!((f.pose[0] - 0.05).abs() < 0.01, "along stays: {:?}", f.pose);
    }

    #[test]
    fn a_scan_of_somewhere_else_is_not_believed() {
        let map = room();
        // What a scan sees from a pose 1 m from the predicted one fits nothing near.
        let pts = scan(&map, [4.5, 2.0, 1.0], 0.0);
        assert_eq!(
            fit(&LocalizeConfig::default(), &map, &pts, [2.5, 1.5, 0.3]),
            None
        );
    }
}
