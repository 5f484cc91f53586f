//! The world model (thesis §5.4, appendix A) as a state machine with no IO: objects with the
//! attributes of Table A.2, edits by people and uTasks, and observations from perception agents
//! fused by their uncertainty — each coordinate a Gaussian update, existence a Bayesian one — not
//! overwritten. Ids 0 (the world) and 1 (the robot) are reserved.

use std::collections::BTreeMap;

use ipc_types::world::{
    Gaussian, ROBOT, WORLD, WmChangeKind, WmCommand, WmCommandKind, WmObject, WmObservation, fields,
};
use ipc_types::{Name, Stamp};

/// How far [m] an observation without an object id may lie from an object of its kind to be
/// taken for it.
pub const ASSOCIATION_GATE: f64 = 1.0;
/// Variance given to a place nobody said anything about (Table A.2's default 99.9).
pub const UNKNOWN_VARIANCE: f64 = 99.9;

/// Why an edit was refused; nothing changed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum EditError {
    #[error("object {0} does not exist")]
    NoSuchObject(u64),
    #[error("object {0} is reserved (0 = world, 1 = robot) and cannot be removed")]
    Reserved(u64),
    #[error("object {0} already exists")]
    Exists(u64),
    #[error("parent {0} does not exist")]
    NoParent(u64),
    #[error("object {0} cannot be placed in {1}: {1} is inside {0} (frames form a tree)")]
    Cycle(u64, u64),
    #[error("object {0} is the frame of {1} (and maybe others): move or remove those first")]
    HasChildren(u64, u64),
    #[error("this command is not an edit of the model")]
    NotAnEdit,
}

/// The pose of object `id` in the world frame: its place (x, y, z, yaw) composed through its
/// parents' (the tree of frames of §5.4; 0 is the world). `None` for an unknown id or a broken
/// chain.
pub fn world_pose(objects: &[WmObject], id: u64) -> Option<[f64; 4]> {
    let get = |i: u64| objects.iter().find(|o| o.id == i);
    let mut chain = Vec::new();
    let mut at = id;
    while at != WORLD {
        let o = get(at)?;
        if chain.len() > objects.len() {
            return None; // a cycle cannot be stored, but a snapshot is not trusted blindly
        }
        chain.push(o);
        at = o.parent;
    }
    let mut pose = [0.0f64; 4];
    for o in chain.iter().rev() {
        let (s, c) = pose[3].sin_cos();
        let (x, y) = (o.place[0], o.place[1]);
        pose = [
            pose[0] + c * x - s * y,
            pose[1] + s * x + c * y,
            pose[2] + o.place[2],
            pose[3] + o.place[5],
        ];
    }
    Some(pose)
}

/// One change, for the change notices.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Change {
    pub object: u64,
    pub kind: WmChangeKind,
}

/// How fast an object's place grows uncertain without evidence [m² (or rad²) per second].
pub const PROCESS_NOISE: f64 = 0.05;

/// Fuses two estimates of one quantity (inverse-variance weighting).
pub fn fuse(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    let (ma, va) = (a.0, a.1.max(1e-12));
    let (mb, vb) = (b.0, b.1.max(1e-12));
    let v = 1.0 / (1.0 / va + 1.0 / vb);
    (v * (ma / va + mb / vb), v)
}

/// The chance that a detection came from something else (clutter, another object): what lets
/// a belief keep part of its uniform "somewhere in this region" after one sighting (§5.4).
pub const FALSE_DETECTION: f64 = 0.05;

/// §5.4's pose belief, a Gaussian and a uniform part, updated in x and y by an observation
/// (Bayes' rule on the mixture): the detection is the object's (with the observation's
/// Gaussian noise) or, with [`FALSE_DETECTION`], anything anywhere in the region. Of the four
/// parts that gives — the Gaussian corrected by the detection, the Gaussian as it was, the
/// detection itself where the uniform part held the object, the uniform part as it was — the
/// first three become one Gaussian (by their moments) and the last stays the uniform part, with
/// its new weight. A detection outside the region is nothing the uniform part explains.
pub fn fuse_with_uniform(cur: &mut WmObject, obs: &WmObservation, dt: f64) {
    let u = cur.uniform_weight();
    let g = 1.0 - u;
    let area = cur.region_area();
    let r = cur.place_region;
    let z = [obs.place[0], obs.place[1]];
    let inside = z[0] >= r[0] && z[0] <= r[2] && z[1] >= r[1] && z[1] <= r[3];
    let mut corrected = [(0.0, 0.0); 2];
    let mut prior = [(0.0, 0.0); 2];
    let mut seen = [(0.0, 0.0); 2];
    let mut likelihood = 1.0;
    for i in 0..2 {
        let pv = cur.place_var[i] + PROCESS_NOISE * dt;
        let rv = obs.place_var[i].max(1e-12);
        let sv = pv + rv;
        likelihood *= (-(z[i] - cur.place[i]).powi(2) / (2.0 * sv)).exp()
            / (2.0 * std::f64::consts::PI * sv).sqrt();
        corrected[i] = fuse((cur.place[i], pv), (z[i], rv));
        prior[i] = (cur.place[i], pv);
        seen[i] = (z[i], rv);
    }
    let f = FALSE_DETECTION;
    let parts = [
        (g * (1.0 - f) * likelihood, corrected),
        (g * f / area, prior),
        (if inside { u * (1.0 - f) / area } else { 0.0 }, seen),
    ];
    let uniform = u * f / area;
    let gaussian: f64 = parts.iter().map(|(w, _)| w).sum();
    let total = gaussian + uniform;
    if !(total.is_finite() && total > 0.0 && gaussian > 0.0) {
        return;
    }
    for i in 0..2 {
        let mean = parts.iter().map(|(w, p)| w * p[i].0).sum::<f64>() / gaussian;
        let second = parts
            .iter()
            .map(|(w, p)| w * (p[i].1 + p[i].0.powi(2)))
            .sum::<f64>()
            / gaussian;
        cur.place[i] = mean;
        cur.place_var[i] = (second - mean.powi(2)).max(1e-12);
    }
    cur.place_uniform = uniform / total;
}

/// How sure the model lets itself be that an object exists, or does not. Agents such as the leg
/// detector post their own filtered likelihood with every scan; fused again and again without a
/// bound it climbed to 1 − 10⁻⁶, and a detector's final "gone" (0) then only brought it back to
/// 0.5 — the person stayed in the model. Bounded, one "gone" takes it to about 10⁻⁴.
pub const EXISTENCE_BOUND: f64 = 0.01;

/// Bayes' rule for existence: prior `p`, an observation saying `e`; the posterior stays within
/// [`EXISTENCE_BOUND`] of 0 and 1.
pub fn existence_update(p: f64, e: f64) -> f64 {
    let (p, e) = (p.clamp(1e-6, 1.0 - 1e-6), e.clamp(1e-6, 1.0 - 1e-6));
    let post = p * e / (p * e + (1.0 - p) * (1.0 - e));
    post.clamp(EXISTENCE_BOUND, 1.0 - EXISTENCE_BOUND)
}

/// How long a person stays believed in with no new evidence [robot s]. A detector posts every
/// person it tracks with every scan (10 Hz) and says once when it lost one; that once can be lost
/// (the detector or the model killed at that moment, a restarted detector knowing nothing of its
/// old life's tracks), so belief in a person is a lease the evidence renews, not a flag a message
/// clears: past it, the person is let go as if the detector had said so.
pub const HUMAN_LEASE_S: f64 = 3.0;

/// The default object of Table A.2.
pub fn blank(id: u64, name: &str, kind: &str, parent: u64) -> WmObject {
    WmObject {
        id,
        name: Name::new(name),
        kind: Name::new(kind),
        parent,
        place_var: [UNKNOWN_VARIANCE; 6],
        place_cov: [UNKNOWN_VARIANCE; 3],
        size: Gaussian {
            mean: 0.0,
            var: 0.5,
        },
        weight: Gaussian {
            mean: 99.9,
            var: 1.0,
        },
        colour: Gaussian {
            mean: 0.5,
            var: 1.0,
        },
        existence: 0.95,
        ..Default::default()
    }
}

/// Every object the robot knows of.
#[derive(Debug, Clone)]
pub struct WorldModel {
    objects: BTreeMap<u64, WmObject>,
    next_id: u64,
    seq: u64,
}

impl Default for WorldModel {
    fn default() -> Self {
        Self::new()
    }
}

impl WorldModel {
    /// A model with only the world and the robot.
    pub fn new() -> Self {
        let mut objects = BTreeMap::new();
        objects.insert(WORLD, blank(WORLD, "world", "world", WORLD));
        let mut robot = blank(ROBOT, "robot", "robot", WORLD);
        robot.place_var = [0.01; 6];
        objects.insert(ROBOT, robot);
        Self {
            objects,
            next_id: 2,
            seq: 0,
        }
    }

    /// A model holding `objects` (as loaded from storage); the reserved ones are added if missing.
    pub fn from_objects(objects: impl IntoIterator<Item = WmObject>) -> Self {
        let mut m = Self::new();
        for o in objects {
            m.next_id = m.next_id.max(o.id + 1);
            m.objects.insert(o.id, o);
        }
        m
    }

    pub fn objects(&self) -> impl Iterator<Item = &WmObject> {
        self.objects.values()
    }

    pub fn get(&self, id: u64) -> Option<&WmObject> {
        self.objects.get(&id)
    }

    /// The sequence number of the latest change.
    pub fn seq(&self) -> u64 {
        self.seq
    }

    /// Objects of `kind` within `radius` of (x, y), nearest first.
    pub fn near(&self, kind: Option<&str>, x: f64, y: f64, radius: f64) -> Vec<&WmObject> {
        let mut v: Vec<(&WmObject, f64)> = self
            .objects
            .values()
            .filter(|o| kind.is_none_or(|k| o.kind.as_str() == k))
            .map(|o| (o, (o.place[0] - x).hypot(o.place[1] - y)))
            .filter(|(_, d)| *d <= radius)
            .collect();
        v.sort_by(|a, b| a.1.total_cmp(&b.1));
        v.into_iter().map(|(o, _)| o).collect()
    }

    fn changed(&mut self, object: u64, kind: WmChangeKind) -> Change {
        self.seq += 1;
        Change { object, kind }
    }

    /// Applies an edit (apctl world add / set / rm, or a uTask's).
    pub fn edit(&mut self, cmd: &WmCommand, now: Stamp) -> Result<Change, EditError> {
        let o = cmd.object;
        match cmd.kind.known() {
            WmCommandKind::SendPictures => Err(EditError::NotAnEdit),
            WmCommandKind::Add => {
                let id = if o.id == 0 { self.next_id } else { o.id };
                if self.objects.contains_key(&id) {
                    return Err(EditError::Exists(id));
                }
                if !self.objects.contains_key(&o.parent) {
                    return Err(EditError::NoParent(o.parent));
                }
                let mut obj = o;
                obj.id = id;
                if obj.time.nanos == 0 {
                    obj.time = now;
                }
                if obj.name.is_empty() {
                    obj.name = Name::new(&format!("object{id}"));
                }
                self.next_id = self.next_id.max(id + 1);
                self.objects.insert(id, obj);
                Ok(self.changed(id, WmChangeKind::Added))
            }
            WmCommandKind::Set => {
                if cmd.fields & fields::PARENT != 0 {
                    if !self.objects.contains_key(&o.parent) {
                        return Err(EditError::NoParent(o.parent));
                    }
                    // The new parent may not be the object itself or inside it.
                    let mut at = o.parent;
                    while at != WORLD {
                        if at == o.id {
                            return Err(EditError::Cycle(o.id, o.parent));
                        }
                        at = self.objects.get(&at).map_or(WORLD, |p| p.parent);
                    }
                }
                let cur = self
                    .objects
                    .get_mut(&o.id)
                    .ok_or(EditError::NoSuchObject(o.id))?;
                set_fields(cur, &o, cmd.fields);
                cur.time = now;
                let id = o.id;
                Ok(self.changed(id, WmChangeKind::Updated))
            }
            WmCommandKind::Remove => {
                if o.id == WORLD || o.id == ROBOT {
                    return Err(EditError::Reserved(o.id));
                }
                if let Some(child) = self.objects.values().find(|c| c.parent == o.id) {
                    return Err(EditError::HasChildren(o.id, child.id));
                }
                if self.objects.remove(&o.id).is_none() {
                    return Err(EditError::NoSuchObject(o.id));
                }
                Ok(self.changed(o.id, WmChangeKind::Removed))
            }
        }
    }

    /// Lets go of the people with no evidence for [`HUMAN_LEASE_S`] by `now` (their existence
    /// falls as a "gone" observation makes it fall); returns the changes.
    pub fn expire(&mut self, now: Stamp) -> Vec<Change> {
        let stale: Vec<u64> = self
            .objects
            .values()
            .filter(|o| {
                o.kind.as_str() == "human"
                    && o.existence > EXISTENCE_BOUND
                    && now.as_secs_f64() - o.time.as_secs_f64() > HUMAN_LEASE_S
            })
            .map(|o| o.id)
            .collect();
        stale
            .into_iter()
            .map(|id| {
                if let Some(o) = self.objects.get_mut(&id) {
                    o.existence = existence_update(o.existence, 0.0);
                    o.speed = [0.0; 3];
                }
                self.changed(id, WmChangeKind::Updated)
            })
            .collect()
    }

    /// Fuses an observation into the object it is of: the one it names by id, else the one of its
    /// kind and name (an agent's track), else the nearest of its kind within the gate, else a new
    /// object. An observation of existence 0 says the agent no longer sees it: only the existence
    /// is updated.
    pub fn observe(&mut self, obs: &WmObservation) -> Change {
        let by_name = || {
            (!obs.name.is_empty())
                .then(|| {
                    self.objects.values().find(|o| {
                        o.kind.as_str() == obs.kind.as_str() && o.name.as_str() == obs.name.as_str()
                    })
                })
                .flatten()
                .map(|o| o.id)
        };
        let target = if obs.object != 0 && self.objects.contains_key(&obs.object) {
            Some(obs.object)
        } else if let Some(id) = by_name() {
            Some(id)
        } else {
            self.near(
                Some(obs.kind.as_str()),
                obs.place[0],
                obs.place[1],
                ASSOCIATION_GATE,
            )
            .first()
            .map(|o| o.id)
            .filter(|id| *id != WORLD)
        };
        match target {
            Some(id) => {
                let Some(cur) = self.objects.get_mut(&id) else {
                    return Change {
                        object: id,
                        kind: WmChangeKind::Updated,
                    };
                };
                if obs.existence <= 0.0 {
                    cur.existence = existence_update(cur.existence, 0.0);
                    cur.speed = [0.0; 3];
                    cur.time = obs.stamp;
                    return self.changed(id, WmChangeKind::Updated);
                }
                // Predict first: the object moved at its speed since its last evidence, and its
                // place is that much less certain (without this a walking person's estimate
                // grew so sure that it lagged 0.6 m behind them).
                let dt = (obs.stamp.as_secs_f64() - cur.time.as_secs_f64()).max(0.0);
                cur.place[0] += cur.speed[0] * dt;
                cur.place[1] += cur.speed[1] * dt;
                let planar = if cur.uniform_weight() > 0.0 {
                    fuse_with_uniform(cur, obs, dt);
                    2
                } else {
                    0
                };
                for i in planar..6 {
                    let predicted = cur.place_var[i] + PROCESS_NOISE * dt;
                    let (m, v) = fuse((cur.place[i], predicted), (obs.place[i], obs.place_var[i]));
                    cur.place[i] = m;
                    cur.place_var[i] = v;
                }
                if id == ROBOT {
                    // The robot's own pose comes from odometry / localisation: the latest wins.
                    cur.place = obs.place;
                    cur.place_var = obs.place_var;
                }
                cur.speed = obs.speed;
                if obs.size.var > 0.0 {
                    let (m, v) = fuse((cur.size.mean, cur.size.var), (obs.size.mean, obs.size.var));
                    cur.size = Gaussian { mean: m, var: v };
                }
                cur.existence = existence_update(cur.existence, obs.existence);
                cur.time = obs.stamp;
                self.changed(id, WmChangeKind::Updated)
            }
            None => {
                let id = self.next_id;
                self.next_id += 1;
                let mut o = blank(
                    id,
                    if obs.name.is_empty() {
                        obs.kind.as_str()
                    } else {
                        obs.name.as_str()
                    },
                    obs.kind.as_str(),
                    WORLD,
                );
                o.place = obs.place;
                o.place_var = obs.place_var;
                o.speed = obs.speed;
                o.size = obs.size;
                o.existence = obs.existence.clamp(EXISTENCE_BOUND, 1.0 - EXISTENCE_BOUND);
                o.time = obs.stamp;
                self.objects.insert(id, o);
                self.changed(id, WmChangeKind::Added)
            }
        }
    }
}

/// The fields whose bits `mask` has (`fields::*`) copied from `o` into `cur`.
fn set_fields(cur: &mut WmObject, o: &WmObject, mask: u64) {
    let set = |bit: u64| mask & bit != 0;
    if set(fields::NAME) {
        cur.name = o.name;
    }
    if set(fields::KIND) {
        cur.kind = o.kind;
    }
    if set(fields::PARENT) {
        cur.parent = o.parent;
    }
    if set(fields::PLACE) {
        cur.place = o.place;
        cur.place_var = o.place_var;
        cur.place_cov = o.place_cov;
        cur.place_uniform = o.place_uniform;
        cur.place_region = o.place_region;
    }
    if set(fields::SHAPE) {
        cur.shape = o.shape;
        cur.shape_ratio = o.shape_ratio;
    }
    if set(fields::SIZE) {
        cur.size = o.size;
    }
    if set(fields::WEIGHT) {
        cur.weight = o.weight;
    }
    if set(fields::COLOUR) {
        cur.colour = o.colour;
    }
    if set(fields::SPEED) {
        cur.speed = o.speed;
    }
    if set(fields::EXISTENCE) {
        cur.existence = o.existence;
    }
    if set(fields::ASSOCIATIONS) {
        cur.associations = o.associations;
    }
    if set(fields::TEXTURES) {
        cur.texture_front = o.texture_front;
        cur.texture_back = o.texture_back;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obs(kind: &str, x: f64, var: f64, existence: f64) -> WmObservation {
        let mut o = WmObservation {
            kind: Name::new(kind),
            existence,
            ..Default::default()
        };
        o.place[0] = x;
        o.place_var = [var; 6];
        o
    }

    /// A cup the user said is "somewhere in room B" (x 0..4, y 0..4): its place is all uniform.
    fn cup_somewhere(m: &mut WorldModel) -> u64 {
        let mut cup = blank(0, "cup", "object", WORLD);
        cup.place_uniform = 1.0;
        cup.place_region = [0.0, 0.0, 4.0, 4.0];
        let cmd = WmCommand {
            kind: WmCommandKind::Add.into(),
            fields: fields::ALL,
            object: cup,
            ..Default::default()
        };
        m.edit(&cmd, Stamp::default()).expect("added").object
    }

    fn seen_at(id: u64, x: f64, y: f64) -> WmObservation {
        let mut o = obs("object", x, 0.01, 0.9);
        o.object = id;
        o.place[1] = y;
        o
    }

    /// §5.4: "the pose is represented as a union of Gaussian distribution and uniform
    /// distribution". Believed somewhere in the room, the cup is at the room's middle give or
    /// take the room's spread; seen once inside it, the belief is a Gaussian at the sighting with
    /// only the false-detection share left uniform; a second sighting leaves less.
    #[test]
    fn s5_4_a_belief_somewhere_in_a_room_becomes_a_gaussian_where_the_object_is_seen() {
        let mut m = WorldModel::new();
        let id = cup_somewhere(&mut m);
        let (mean, var) = m.get(id).expect("cup").place_xy();
        assert_eq!(mean, [2.0, 2.0], "the room's middle");
        assert!(
            (var[0] - 16.0 / 12.0).abs() < 1e-9,
            "a uniform's variance: {var:?}"
        );

        m.observe(&seen_at(id, 1.0, 3.0));
        let cup = *m.get(id).expect("cup");
        assert!(
            (cup.place_uniform - FALSE_DETECTION).abs() < 1e-9,
            "{}",
            cup.place_uniform
        );
        assert!((cup.place[0] - 1.0).abs() < 1e-9 && (cup.place[1] - 3.0).abs() < 1e-9);
        assert!(
            (cup.place_var[0] - 0.01).abs() < 1e-9,
            "{}",
            cup.place_var[0]
        );
        let (mean, _) = cup.place_xy();
        assert!(
            (mean[0] - (0.95 * 1.0 + 0.05 * 2.0)).abs() < 1e-9,
            "{mean:?}"
        );

        m.observe(&seen_at(id, 1.05, 3.0));
        let again = m.get(id).expect("cup");
        assert!(
            again.place_uniform < cup.place_uniform / 10.0,
            "{}",
            again.place_uniform
        );
        assert!(
            again.place_var[0] < 0.01,
            "two sightings agree: {}",
            again.place_var[0]
        );
    }

    /// A sighting outside the region is nothing the uniform part explains: a cup believed only
    /// somewhere in room B is still believed there.
    #[test]
    fn s5_4_a_sighting_outside_the_region_leaves_a_uniform_belief_as_it_was() {
        let mut m = WorldModel::new();
        let id = cup_somewhere(&mut m);
        m.observe(&seen_at(id, 9.0, 9.0));
        let cup = m.get(id).expect("cup");
        assert_eq!(cup.place_uniform, 1.0);
        assert_eq!(cup.place_xy().0, [2.0, 2.0]);
    }

    /// A Gaussian belief with a little uniform part: a sighting near the Gaussian corrects it as
    /// a Kalman update would, and the uniform share shrinks.
    #[test]
    fn s5_4_a_sighting_near_the_gaussian_corrects_it_and_shrinks_the_uniform_part() {
        let mut m = WorldModel::new();
        let id = cup_somewhere(&mut m);
        let mut set = *m.get(id).expect("cup");
        set.place = [2.0, 2.0, 0.0, 0.0, 0.0, 0.0];
        set.place_var = [0.04; 6];
        set.place_uniform = 0.2;
        let cmd = WmCommand {
            kind: WmCommandKind::Set.into(),
            fields: fields::PLACE,
            object: set,
            ..Default::default()
        };
        m.edit(&cmd, Stamp::default()).expect("set");
        m.observe(&seen_at(id, 2.1, 2.0));
        let cup = m.get(id).expect("cup");
        assert!(cup.place_uniform < 0.01, "{}", cup.place_uniform);
        assert!(cup.place[0] > 2.0 && cup.place[0] < 2.1, "{}", cup.place[0]);
        assert!(cup.place_var[0] < 0.04, "{}", cup.place_var[0]);
    }

    /// §6.2.1: "the uncertainty of the numerical properties is modelled with the first and second
    /// moments": two observations of one person fuse, the more certain one weighing more.
    #[test]
    fn observations_fuse_by_their_uncertainty_not_overwrite() {
        let mut m = WorldModel::new();
        let first = m.observe(&obs("human", 2.0, 1.0, 0.6));
        assert_eq!(first.kind, WmChangeKind::Added);
        let second = m.observe(&obs("human", 2.4, 0.25, 0.6));
        assert_eq!(
            (second.object, second.kind),
            (first.object, WmChangeKind::Updated)
        );
        let h = m.get(first.object).expect("human");
        assert!((h.place[0] - 2.32).abs() < 1e-9, "{}", h.place[0]);
        assert!((h.place_var[0] - 0.2).abs() < 1e-9);
        // Existence rises with agreeing evidence.
        assert!(h.existence > 0.6);
    }

    #[test]
    fn an_observation_beyond_the_gate_is_another_object() {
        let mut m = WorldModel::new();
        let a = m.observe(&obs("human", 2.0, 0.1, 0.7)).object;
        let b = m.observe(&obs("human", 5.0, 0.1, 0.7)).object;
        assert_ne!(a, b);
        let c = m.observe(&obs("chair", 2.1, 0.1, 0.7)).object;
        assert_ne!(a, c, "another kind is another object");
    }

    #[test]
    fn reserved_objects_cannot_be_removed_and_edits_change_nothing_when_refused() {
        let mut m = WorldModel::new();
        let rm = |id| WmCommand {
            kind: WmCommandKind::Remove.into(),
            object: WmObject {
                id,
                ..Default::default()
            },
            ..Default::default()
        };
        assert_eq!(
            m.edit(&rm(ROBOT), Stamp::default()),
            Err(EditError::Reserved(ROBOT))
        );
        assert_eq!(
            m.edit(&rm(77), Stamp::default()),
            Err(EditError::NoSuchObject(77))
        );
        assert_eq!(m.objects().count(), 2);
        assert_eq!(m.seq(), 0);
    }

    #[test]
    fn queries_find_objects_by_kind_and_distance_nearest_first() {
        let mut m = WorldModel::new();
        m.observe(&obs("human", 3.0, 0.1, 0.9));
        m.observe(&obs("human", 1.0, 0.1, 0.9));
        m.observe(&obs("plant", 0.5, 0.1, 0.9));
        let near: Vec<f64> = m
            .near(Some("human"), 0.0, 0.0, 5.0)
            .iter()
            .map(|o| o.place[0])
            .collect();
        assert_eq!(near, [1.0, 3.0]);
    }

    #[test]
    fn a_person_with_no_evidence_for_the_lease_is_let_go_and_others_stay() {
        let mut m = WorldModel::default();
        let mut seen = obs("human", 1.0, 0.01, 0.9);
        seen.stamp = Stamp::from_secs_f64(10.0);
        let person = m.observe(&seen).object;
        let mut ball = obs("object", 4.0, 0.01, 0.9);
        ball.stamp = Stamp::from_secs_f64(10.0);
        let ball = m.observe(&ball).object;
        assert!(
            m.expire(Stamp::from_secs_f64(12.0)).is_empty(),
            "within the lease"
        );
        let gone = m.expire(Stamp::from_secs_f64(13.5));
        assert_eq!(gone.len(), 1);
        assert_eq!(gone[0].object, person);
        assert!(m.get(person).expect("kept").existence <= EXISTENCE_BOUND + 1e-12);
        assert!(
            m.get(ball).expect("kept").existence > 0.5,
            "things do not walk away"
        );
        assert!(
            m.expire(Stamp::from_secs_f64(20.0)).is_empty(),
            "let go once"
        );
    }

    #[test]
    fn bayes_existence_falls_with_contrary_evidence() {
        let p = existence_update(0.9, 0.2);
        assert!(p < 0.9);
        assert!((existence_update(0.5, 0.5) - 0.5).abs() < 1e-12);
    }

    /// A detector posting its own likelihood (0.997) every scan for a minute, then "gone" (0):
    /// the person leaves the model's humans at once.
    #[test]
    fn a_track_seen_for_long_is_let_go_by_one_gone() {
        let mut m = WorldModel::new();
        let mut o = obs("human", 2.0, 0.01, 0.997);
        o.name = Name::new("human-7");
        for k in 0..600 {
            o.stamp = Stamp::from_secs_f64(f64::from(k) * 0.1);
            m.observe(&o);
        }
        let id = m.near(Some("human"), 2.0, 0.0, 0.5)[0].id;
        assert!(m.get(id).expect("there").existence <= 1.0 - EXISTENCE_BOUND + 1e-12);
        // "gone" is posted where it was last seen, but by name it finds its track anyway.
        let mut gone = obs("human", 9.0, 0.01, 0.0);
        gone.name = Name::new("human-7");
        m.observe(&gone);
        let h = m.get(id).expect("kept, not believed");
        assert!(h.existence <= EXISTENCE_BOUND, "{}", h.existence);
        assert!(
            (h.place[0] - 2.0).abs() < 1e-6,
            "a gone leaves the place alone"
        );
        assert_eq!(
            m.near(Some("human"), 9.0, 0.0, 0.5).len(),
            0,
            "no new human"
        );
    }

    fn placed(id: u64, parent: u64, x: f64, y: f64, yaw: f64) -> WmCommand {
        let mut o = blank(id, &format!("o{id}"), "thing", parent);
        o.place = [x, y, 0.5, 0.0, 0.0, yaw];
        WmCommand {
            life: 0,
            id,
            kind: WmCommandKind::Add.into(),
            fields: fields::ALL,
            object: o,
        }
    }

    /// §5.4: each pose is relative to its parent's frame; the world pose composes them.
    #[test]
    fn frames_form_a_tree_whose_poses_compose() {
        let mut m = WorldModel::new();
        let now = Stamp::default();
        m.edit(
            &placed(10, WORLD, 2.0, 0.0, std::f64::consts::FRAC_PI_2),
            now,
        )
        .expect("table");
        m.edit(&placed(11, 10, 1.0, 0.0, 0.0), now)
            .expect("cup on the table");
        let all: Vec<WmObject> = m.objects().copied().collect();
        let p = world_pose(&all, 11).expect("pose");
        assert!(
            (p[0] - 2.0).abs() < 1e-9 && (p[1] - 1.0).abs() < 1e-9,
            "{p:?}"
        );
        assert!((p[2] - 1.0).abs() < 1e-9, "heights add: {p:?}");
        // No cycles: the table cannot be put on the cup.
        let mut up = placed(10, 11, 0.0, 0.0, 0.0);
        up.kind = WmCommandKind::Set.into();
        up.fields = fields::PARENT;
        assert_eq!(m.edit(&up, now), Err(EditError::Cycle(10, 11)));
        // A frame with something in it stays until that is moved.
        let rm = WmCommand {
            life: 0,
            id: 9,
            kind: WmCommandKind::Remove.into(),
            fields: 0,
            object: blank(10, "", "", WORLD),
        };
        assert_eq!(m.edit(&rm, now), Err(EditError::HasChildren(10, 11)));
    }

    /// A walking person observed every 0.1 s: the estimate follows them instead of growing so
    /// sure of an old place that it lags behind.
    #[test]
    fn a_moving_objects_estimate_follows_it() {
        let mut m = WorldModel::new();
        let mut id = 0;
        for k in 0..30 {
            let t = f64::from(k) * 0.1;
            let mut o = obs("human", 0.5 * t, 0.01, 0.9);
            o.speed = [0.5, 0.0, 0.0];
            o.stamp = Stamp::from_secs_f64(t);
            id = m.observe(&o).object;
        }
        let h = m.get(id).expect("human");
        assert!(
            (h.place[0] - 0.5 * 2.9).abs() < 0.05,
            "estimate {:.3} at 1.45",
            h.place[0]
        );
    }
}
