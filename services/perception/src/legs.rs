//! Human detection with a laser scanner, the thesis's Algorithm 3 (§7.1.2):
//!
//! - steps 1–2: detect clusters from the scan's hits (neighbouring beams whose points are close);
//!   predict the humans found before to now (constant velocity);
//! - steps 3–4: judge each cluster a leg or not by the heuristics: its diameter between a minimum
//!   and a maximum, its cross-section roundish (the middle of the cluster bulges towards the
//!   sensor);
//! - steps 5–6: pair legs into humans — two legs, not too far apart, the centre between them —
//!   merging pairs closer than the minimum distance between two humans, and match them to the
//!   humans found before, never faster than a human walks; a lone leg keeps a known human alive;
//! - step 7: update each human's likelihood of being one (a Bayesian filter in log-odds: seen
//!   raises it, more when the legs move; not seen lowers it).
//!
//! The world frame throughout: the scan comes with the sensor's pose.

/// The heuristics' numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct LegConfig {
    /// Neighbouring hits farther apart than this start a new cluster [m].
    pub cluster_gap: f64,
    /// Leg diameter range [m] (a chair's or table's leg is thinner).
    pub min_diameter: f64,
    pub max_diameter: f64,
    /// Bulge of the cross-section relative to its width (a flat surface has none).
    pub min_roundness: f64,
    /// Farthest apart two legs of one human are [m].
    pub max_leg_spacing: f64,
    /// Two humans are at least this far apart [m].
    pub min_human_distance: f64,
    /// Fastest a human walks [m/s].
    pub max_speed: f64,
    /// Speed above which the legs count as moving [m/s].
    pub moving_speed: f64,
    /// Log-odds gained per detection, per moving detection, lost per miss; the prior.
    pub hit: f64,
    pub moving_hit: f64,
    pub miss: f64,
    pub prior: f64,
    /// Sensor range: a human beyond it is not expected to be seen.
    pub range_max: f64,
}

impl Default for LegConfig {
    fn default() -> Self {
        Self {
            cluster_gap: 0.1,
            min_diameter: 0.08,
            max_diameter: 0.25,
            min_roundness: 0.15,
            max_leg_spacing: 0.55,
            min_human_distance: 0.4,
            max_speed: 2.0,
            moving_speed: 0.15,
            hit: 0.6,
            moving_hit: 1.2,
            miss: 0.5,
            prior: -1.0,
            range_max: 5.0,
        }
    }
}

/// One scan in the world frame: the sensor's pose and the beams.
#[derive(Debug, Clone, Copy)]
pub struct Scan<'a> {
    pub pose: [f64; 3],
    pub angle_min: f64,
    pub increment: f64,
    pub range_max: f64,
    pub ranges: &'a [f32],
}

/// A human being tracked.
#[derive(Debug, Clone, PartialEq)]
pub struct Human {
    pub id: u64,
    pub x: f64,
    pub y: f64,
    pub vx: f64,
    pub vy: f64,
    /// Log-odds of being a human.
    pub log_odds: f64,
    pub last_seen: f64,
    /// Seen with moving legs at least once.
    pub moved: bool,
}

impl Human {
    /// The likelihood of being a human (0–1).
    pub fn existence(&self) -> f64 {
        1.0 / (1.0 + (-self.log_odds).exp())
    }
}

/// A leg candidate: centre and diameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leg {
    pub x: f64,
    pub y: f64,
    pub diameter: f64,
}

#[derive(Debug, Clone)]
pub struct Detector {
    pub config: LegConfig,
    humans: Vec<Human>,
    next_id: u64,
    last: Option<f64>,
}

/// What the leg detector has told the world model: the tracks it posted last, with where each
/// was. A track no longer believed is said once more, with likelihood 0 where it was last, so the
/// world model lets go of it at once rather than when its lease runs out.
#[derive(Debug, Clone, Default)]
pub struct Posted {
    tracks: Vec<(u64, [f64; 2])>,
}

/// One observation the detector posts: a track, where it is, its velocity and its likelihood.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Post {
    pub track: u64,
    pub at: [f64; 2],
    pub velocity: [f64; 2],
    pub existence: f64,
}

impl Posted {
    /// What to post after a scan in which `humans` are tracked: each believed (likelihood at
    /// least `threshold`), then each posted last time that no longer is, with likelihood 0.
    pub fn update(&mut self, humans: &[Human], threshold: f64) -> Vec<Post> {
        let mut posts: Vec<Post> = (humans.iter())
            .filter(|h| h.existence() >= threshold)
            .map(|h| Post {
                track: h.id,
                at: [h.x, h.y],
                velocity: [h.vx, h.vy],
                existence: h.existence(),
            })
            .collect();
        let believed: Vec<(u64, [f64; 2])> = posts.iter().map(|p| (p.track, p.at)).collect();
        posts.extend(
            (self.tracks.iter())
                .filter(|(id, _)| !believed.iter().any(|(b, _)| b == id))
                .map(|&(track, at)| Post {
                    track,
                    at,
                    velocity: [0.0, 0.0],
                    existence: 0.0,
                }),
        );
        self.tracks = believed;
        posts
    }
}

/// Humans whose likelihood falls below this are forgotten.
const FORGET: f64 = -3.0;
const MAX_LOG_ODDS: f64 = 6.0;

impl Detector {
    pub fn new(config: LegConfig) -> Self {
        Self {
            config,
            humans: Vec::new(),
            next_id: 1,
            last: None,
        }
    }

    pub fn humans(&self) -> &[Human] {
        &self.humans
    }

    /// Steps 1, 3, 4: the scan's clusters that look like legs.
    pub fn legs(&self, s: &Scan<'_>) -> Vec<Leg> {
        let c = &self.config;
        let mut out = Vec::new();
        let mut cluster: Vec<(f64, f64)> = Vec::new();
        let (sx, sy, th) = (s.pose[0], s.pose[1], s.pose[2]);
        let mut flush = |cluster: &mut Vec<(f64, f64)>| {
            if let Some(leg) = leg_of(cluster, (sx, sy), c) {
                out.push(leg);
            }
            cluster.clear();
        };
        for (i, r) in s.ranges.iter().enumerate() {
            let r = f64::from(*r);
            if r >= s.range_max - 1e-3 || r <= 0.0 {
                flush(&mut cluster);
                continue;
            }
            let a = th + s.angle_min + s.increment * i as f64;
            let p = (sx + r * a.cos(), sy + r * a.sin());
            if let Some(q) = cluster.last()
                && (p.0 - q.0).hypot(p.1 - q.1) > c.cluster_gap
            {
                flush(&mut cluster);
            }
            cluster.push(p);
        }
        flush(&mut cluster);
        out
    }

    /// One scan at time `now`: the whole of Algorithm 3. Returns the humans being tracked.
    pub fn step(&mut self, now: f64, s: &Scan<'_>) -> &[Human] {
        let c = self.config.clone();
        let dt = self.last.map_or(0.0, |t| (now - t).max(0.0));
        self.last = Some(now);
        // 2. Predict.
        for h in &mut self.humans {
            h.x += h.vx * dt;
            h.y += h.vy * dt;
        }
        let legs = self.legs(s);
        let (found, lone) = pair_legs(&legs, &c);
        let (seen, unmatched) = self.match_detections(found, &lone, dt, now, &c);
        self.fade_unseen(&seen, s.pose, &c);
        self.add_new(unmatched, now, &c);
        &self.humans
    }

    /// Detections matched to known humans within what a human can walk since (`dt`), each
    /// folded into its human; a lone leg near a known human keeps it (the other leg hidden
    /// behind it). Which humans were seen, and the detections that matched none.
    fn match_detections(
        &mut self,
        found: Vec<(f64, f64)>,
        lone: &[(f64, f64)],
        dt: f64,
        now: f64,
        c: &LegConfig,
    ) -> (Vec<bool>, Vec<(f64, f64)>) {
        let gate = c.max_speed * dt.max(0.1) + 0.3;
        let mut seen = vec![false; self.humans.len()];
        let mut unmatched = Vec::new();
        for f in found {
            let best = self
                .humans
                .iter()
                .enumerate()
                .filter(|(k, _)| !seen[*k])
                .map(|(k, h)| (k, (h.x - f.0).hypot(h.y - f.1)))
                .filter(|(_, d)| *d <= gate)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            match best {
                Some((k, _)) => {
                    seen[k] = true;
                    let h = &mut self.humans[k];
                    update(h, f, dt, now, c);
                }
                None => unmatched.push(f),
            }
        }
        for l in lone.iter().copied() {
            if let Some((k, _)) = self
                .humans
                .iter()
                .enumerate()
                .filter(|(k, _)| !seen[*k])
                .map(|(k, h)| (k, (h.x - l.0).hypot(h.y - l.1)))
                .filter(|(_, d)| *d <= c.max_leg_spacing)
                .min_by(|a, b| a.1.total_cmp(&b.1))
            {
                seen[k] = true;
                self.humans[k].last_seen = now;
            }
        }
        (seen, unmatched)
    }

    /// Step 7: expected but not seen, less likely. Out of the sensor's reach nothing confirms
    /// it either, so it fades there too, more slowly. Forgotten below the floor, and of two
    /// tracks closer than two humans can be, the likelier kept.
    fn fade_unseen(&mut self, seen: &[bool], pose: [f64; 3], c: &LegConfig) {
        let (sx, sy) = (pose[0], pose[1]);
        for (h, seen) in self.humans.iter_mut().zip(seen) {
            if *seen {
                continue;
            }
            let in_range = (h.x - sx).hypot(h.y - sy) < c.range_max;
            h.log_odds -= if in_range { c.miss } else { c.miss / 2.0 };
            h.vx *= 0.5;
            h.vy *= 0.5;
        }
        self.humans.retain(|h| h.log_odds > FORGET);
        // Two tracks closer than two humans can be are one human: keep the likelier.
        self.humans
            .sort_by(|a, b| b.log_odds.total_cmp(&a.log_odds).then(a.id.cmp(&b.id)));
        let mut kept: Vec<Human> = Vec::with_capacity(self.humans.len());
        for h in self.humans.drain(..) {
            if !kept
                .iter()
                .any(|k| (k.x - h.x).hypot(k.y - h.y) < c.min_human_distance)
            {
                kept.push(h);
            }
        }
        self.humans = kept;
    }

    /// New tracks for detections that matched nobody, unless a track is already that close.
    fn add_new(&mut self, unmatched: Vec<(f64, f64)>, now: f64, c: &LegConfig) {
        for f in unmatched {
            if self
                .humans
                .iter()
                .any(|h| (h.x - f.0).hypot(h.y - f.1) < c.min_human_distance)
            {
                continue;
            }
            let id = self.next_id;
            self.next_id += 1;
            self.humans.push(Human {
                id,
                x: f.0,
                y: f.1,
                vx: 0.0,
                vy: 0.0,
                log_odds: c.prior,
                last_seen: now,
                moved: false,
            });
        }
    }
}

/// A point on the floor (x, y) [m].
type Point = (f64, f64);

/// Steps 5–6: legs paired, nearest pairs first, into humans at their centres (a second pair
/// this close to a human is the same human); and the legs left alone.
fn pair_legs(legs: &[Leg], c: &LegConfig) -> (Vec<Point>, Vec<Point>) {
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for i in 0..legs.len() {
        for j in i + 1..legs.len() {
            let d = (legs[i].x - legs[j].x).hypot(legs[i].y - legs[j].y);
            if d <= c.max_leg_spacing {
                pairs.push((d, i, j));
            }
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut used = vec![false; legs.len()];
    let mut found: Vec<(f64, f64)> = Vec::new();
    for (_, i, j) in pairs {
        if used[i] || used[j] {
            continue;
        }
        used[i] = true;
        used[j] = true;
        let centre = ((legs[i].x + legs[j].x) / 2.0, (legs[i].y + legs[j].y) / 2.0);
        // Humans keep a distance: a second pair this close is the same human.
        if !found
            .iter()
            .any(|f| (f.0 - centre.0).hypot(f.1 - centre.1) < c.min_human_distance)
        {
            found.push(centre);
        }
    }
    let lone: Vec<(f64, f64)> = legs
        .iter()
        .zip(&used)
        .filter(|(_, u)| !**u)
        .map(|(l, _)| (l.x, l.y))
        .collect();
    (found, lone)
}

/// Folds detection `f` into `h`: position and velocity smoothed, likelihood raised.
fn update(h: &mut Human, f: (f64, f64), dt: f64, now: f64, c: &LegConfig) {
    if dt > 0.0 {
        let (vx, vy) = ((f.0 - h.x) / dt + h.vx, (f.1 - h.y) / dt + h.vy);
        h.vx = 0.6 * h.vx + 0.4 * vx;
        h.vy = 0.6 * h.vy + 0.4 * vy;
        let speed = h.vx.hypot(h.vy);
        if speed > c.max_speed {
            h.vx *= c.max_speed / speed;
            h.vy *= c.max_speed / speed;
        }
    }
    h.x = 0.5 * h.x + 0.5 * f.0;
    h.y = 0.5 * h.y + 0.5 * f.1;
    let moving = h.vx.hypot(h.vy) > c.moving_speed;
    h.moved |= moving;
    h.log_odds = (h.log_odds + if moving { c.moving_hit } else { c.hit }).min(MAX_LOG_ODDS);
    h.last_seen = now;
}

/// A cluster that passes the leg heuristics, as a leg.
fn leg_of(points: &[(f64, f64)], sensor: (f64, f64), c: &LegConfig) -> Option<Leg> {
    if points.len() < 3 {
        return None;
    }
    let (a, b) = (points[0], points[points.len() - 1]);
    let width = (b.0 - a.0).hypot(b.1 - a.1);
    // Seen from one side, a leg's visible chord is a little narrower than its diameter.
    if width < c.min_diameter * 0.85 || width > c.max_diameter {
        return None;
    }
    // Roundness: the points in the middle lie nearer the sensor than the chord between the ends.
    let (ux, uy) = ((b.0 - a.0) / width, (b.1 - a.1) / width);
    let towards = {
        let mid = ((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0);
        let (dx, dy) = (sensor.0 - mid.0, sensor.1 - mid.1);
        // The chord's normal pointing at the sensor.
        let (nx, ny) = (-uy, ux);
        if nx * dx + ny * dy >= 0.0 {
            (nx, ny)
        } else {
            (uy, -ux)
        }
    };
    let bulge = points
        .iter()
        .map(|p| (p.0 - a.0) * towards.0 + (p.1 - a.1) * towards.1)
        .fold(0.0, f64::max);
    if bulge < c.min_roundness * width {
        return None;
    }
    let n = points.len() as f64;
    let (cx, cy) = points
        .iter()
        .fold((0.0, 0.0), |s, p| (s.0 + p.0 / n, s.1 + p.1 / n));
    // The centre lies behind the visible surface, half a diameter from the sensor's side.
    let (dx, dy) = (cx - sensor.0, cy - sensor.1);
    let d = dx.hypot(dy).max(1e-9);
    let r = width / 2.0;
    Some(Leg {
        x: cx + dx / d * r * 0.5,
        y: cy + dy / d * r * 0.5,
        diameter: width,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn human(id: u64, x: f64, log_odds: f64) -> Human {
        Human {
            id,
            x,
            y: 1.0,
            vx: 0.5,
            vy: 0.0,
            log_odds,
            last_seen: 0.0,
            moved: true,
        }
    }

    #[test]
    fn a_track_no_longer_believed_is_posted_once_more_with_likelihood_0_where_it_was() {
        let mut posted = Posted::default();
        let first = posted.update(&[human(1, 2.0, 3.0), human(2, 4.0, -2.0)], 0.5);
        assert_eq!(first.len(), 1, "only the believed one: {first:?}");
        assert_eq!((first[0].track, first[0].at), (1, [2.0, 1.0]));
        let second = posted.update(&[human(1, 2.5, -2.0)], 0.5);
        assert_eq!(
            second,
            [Post {
                track: 1,
                at: [2.0, 1.0],
                velocity: [0.0, 0.0],
                existence: 0.0
            }]
        );
        assert!(posted.update(&[], 0.5).is_empty(), "said once, not again");
    }
}
