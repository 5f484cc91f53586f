//! The base controller (thesis §6.2.3–6.2.4): goal-pose control for a differential or an
//! omni-directional drive, following Algorithm 2's path with Algorithm 1's avoidance on top, the
//! deadman, arming, and the cost estimates of §5.1. No IO: the process shell feeds it commands,
//! odometry and scans, and sends the velocity each [`Controller::tick`] returns.
//!
//! Time: `now` is the robot's clock (the simulator's, when it runs), used for motion; `wall` is
//! the computer's monotonic clock, used for the deadman, which guards against a silent commander
//! however fast simulated time runs.
//!
//! A tick allocates nothing (buffers are made when the controller is); planning, on a new goal or
//! when avoidance has lost sight of the next waypoint, does.

use nalgebra::Point2;
use world_and_bodies::models::wrap;

use crate::avoid::{AvoidConfig, Avoider, Mode as AvoidMode, Scan};
use crate::guard::{self, GuardConfig, Person};
use crate::localize::{Fit, Localizer};
use crate::{PlanError, Planner};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Drive {
    Differential,
    Omni,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ControlConfig {
    pub drive: Drive,
    /// Control period [s of robot time].
    pub period: f64,
    /// Stop when no command or heartbeat came for this long [s of wall time].
    pub deadman_s: f64,
    /// Arm on start (the simulator configurations); otherwise a pool or a person arms it.
    pub auto_arm: bool,
    pub avoid: AvoidConfig,
    /// The speed guard after avoidance: the clearances kept from things and people.
    pub guard: GuardConfig,
    /// Speed and turn rate the cost estimates assume [m/s, rad/s], and a fixed overhead [s].
    pub cost_speed: f64,
    pub cost_overhead_s: f64,
    /// Relative standard deviation of a cost estimate, and an absolute floor [s].
    pub cost_rel_sigma: f64,
    pub cost_min_sigma: f64,
    /// Give the goal up after this many panic reactions during it.
    pub max_panics: u64,
}

/// The gap kept between the robot's edge and a person's body unless the robot's configuration
/// says otherwise (`base-control --people-clearance`) [m].
pub const DEFAULT_PEOPLE_CLEARANCE: f64 = 0.3;

impl ControlConfig {
    pub fn rolloottori() -> Self {
        Self {
            drive: Drive::Differential,
            period: 0.05,
            deadman_s: 1.5,
            auto_arm: false,
            avoid: AvoidConfig::default(),
            guard: {
                let m = world_and_bodies::models::BodyModel::rolloottori();
                GuardConfig::new(m.radius, m.acc_v, DEFAULT_PEOPLE_CLEARANCE)
            },
            // Calibrated on the office (the e2e simulator test prints estimate against time):
            // the robot cuts corners of the roadmap path, so it averages about its top speed.
            cost_speed: 0.5,
            cost_overhead_s: 1.0,
            cost_rel_sigma: 0.2,
            cost_min_sigma: 1.0,
            max_panics: 4,
        }
    }

    pub fn mary() -> Self {
        let avoid = AvoidConfig {
            very_very_close: 0.4,
            side_clear: 0.6,
            very_close: 0.6,
            close: 0.9,
            near: 1.3,
            max_v: 0.45,
            ..AvoidConfig::default()
        };
        let m = world_and_bodies::models::BodyModel::mary();
        Self {
            drive: Drive::Omni,
            avoid,
            guard: GuardConfig::new(m.radius, m.acc_v, DEFAULT_PEOPLE_CLEARANCE),
            cost_speed: 0.45,
            ..Self::rolloottori()
        }
    }
}

/// A command to the base, as the shell decodes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    Heartbeat,
    /// Drive to `target` (x, y, θ) within `tolerance` metres, and `heading` radians when given.
    Goto {
        id: u64,
        target: [f64; 3],
        tolerance: f64,
        heading: Option<f64>,
    },
    Stop,
    Arm,
    Disarm,
}

/// What the controller is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    #[default]
    Disarmed,
    Idle,
    Driving,
    Avoiding,
    Panic,
    /// The deadman fired.
    Stopped,
}

#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum GoalStatus {
    #[default]
    None,
    Active,
    Reached,
    Failed(String),
}

/// Velocity in the robot frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist {
    pub vx: f64,
    pub vy: f64,
    pub w: f64,
}

#[derive(Debug)]
struct Goal {
    target: [f64; 3],
    tolerance: f64,
    heading: Option<f64>,
    path: Vec<Point2<f64>>,
    /// Index of the path point driven to now.
    next: usize,
    panics_before: u64,
    /// Within the tolerance, turning to the heading: it stays so while the believed position
    /// wanders no more than [`ALIGN_HYSTERESIS`] further (each fit of a scan moves it a little).
    aligning: bool,
}

/// How far beyond the tolerance a goal being turned to its heading may seem to wander before the
/// robot drives to it again [m].
const ALIGN_HYSTERESIS: f64 = 0.1;

/// One cost estimate: expected time and variance [s, s²]; `None` when nothing reaches the target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cost {
    pub mean: f64,
    pub variance: f64,
}

#[derive(Debug)]
pub struct Controller {
    pub config: ControlConfig,
    planner: Planner,
    avoider: Avoider,
    armed: bool,
    mode: Mode,
    /// The believed pose: odometry, corrected by the laser against the wall map when a
    /// localizer is given.
    pose: [f64; 3],
    odometry: [f64; 3],
    localizer: Option<Localizer>,
    goal: Option<Goal>,
    goal_id: u64,
    goal_target: [f64; 3],
    status: GoalStatus,
    last_heard: f64,
    angles: Vec<f64>,
    ranges: Vec<f64>,
    /// The scan's points in the robot's frame, for the guard.
    scan_points: Vec<(f64, f64)>,
    /// People the leg detector reports: who, where and how fast in the odometry frame, when.
    people: Vec<Seen>,
    /// Scratch for the guard, reused: the people in the robot's frame, and the discs kept out of.
    people_here: Vec<Person>,
    discs: Vec<guard::Disc>,
    /// Scratch for cost requests, reused.
    points: Vec<Point2<f64>>,
}

/// A person as last reported.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Seen {
    id: (u64, u64),
    at: [f64; 2],
    velocity: [f64; 2],
    stamp: f64,
}

/// A person not reported again for this long is no longer kept clear of [s]: the detector says
/// each one at every scan (10 Hz), and says a forgotten one once more with likelihood 0.
const PERSON_FORGOTTEN_S: f64 = 1.0;

/// Within this distance a waypoint counts as passed.
const WAYPOINT_REACHED: f64 = 0.35;
/// The final approach of an omni-directional base is holonomic within this distance.
const OMNI_APPROACH: f64 = 1.0;

impl Controller {
    pub fn new(config: ControlConfig, planner: Planner, beams: usize, wall: f64) -> Self {
        let armed = config.auto_arm;
        Self {
            avoider: Avoider::new(config.avoid.clone()),
            config,
            planner,
            armed,
            mode: if armed { Mode::Idle } else { Mode::Disarmed },
            pose: [0.0; 3],
            odometry: [0.0; 3],
            localizer: None,
            goal: None,
            goal_id: 0,
            goal_target: [0.0; 3],
            status: GoalStatus::None,
            last_heard: wall,
            angles: Vec::with_capacity(beams),
            ranges: Vec::with_capacity(beams),
            scan_points: Vec::with_capacity(beams),
            people: Vec::new(),
            people_here: Vec::new(),
            discs: Vec::with_capacity(beams + 32),
            points: Vec::new(),
        }
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }
    pub fn armed(&self) -> bool {
        self.armed
    }
    pub fn stress(&self) -> f64 {
        self.avoider.stress()
    }
    pub fn panics(&self) -> u64 {
        self.avoider.panics()
    }
    pub fn pose(&self) -> [f64; 3] {
        self.pose
    }
    /// The current or last goal: its id, target and status.
    pub fn goal(&self) -> (u64, [f64; 3], &GoalStatus) {
        (self.goal_id, self.goal_target, &self.status)
    }
    /// The path being followed (empty without a goal).
    pub fn path(&self) -> &[Point2<f64>] {
        self.goal.as_ref().map_or(&[], |g| &g.path[..])
    }

    /// Corrects odometry with the laser against the wall map (localize.rs) from now on.
    pub fn with_localizer(mut self, l: Localizer) -> Self {
        self.localizer = Some(l);
        self
    }

    pub fn localizer(&self) -> Option<&Localizer> {
        self.localizer.as_ref()
    }

    /// The odometry pose; the believed pose is it, corrected when there is a localizer.
    pub fn set_pose(&mut self, odometry: [f64; 3]) {
        self.odometry = odometry;
        self.pose = self
            .localizer
            .as_ref()
            .map_or(odometry, |l| l.believed(odometry));
    }

    /// Fits the last scan (taken where odometry said `at`) to the wall map, and corrects the
    /// believed pose by it.
    pub fn localize(&mut self, at: [f64; 3]) -> Option<Fit> {
        let l = self.localizer.as_mut()?;
        let fit = l.scan(at, &self.scan_points);
        self.pose = l.believed(self.odometry);
        fit
    }

    /// A scan in the robot's frame: beam `i` at `angle_min + i·increment`.
    /// A beam at `range_max` hit nothing: it is no point of anything (for the guard and the
    /// localizer), though Algorithm 1 reads it as free space.
    pub fn set_scan(&mut self, angle_min: f64, increment: f64, range_max: f64, ranges: &[f32]) {
        self.angles.clear();
        self.ranges.clear();
        self.scan_points.clear();
        for (i, r) in ranges.iter().enumerate() {
            let (a, r) = (angle_min + increment * i as f64, f64::from(*r));
            self.angles.push(a);
            self.ranges.push(r);
            if r.is_finite() && r > 0.0 && r < range_max * 0.999 {
                self.scan_points.push((r * a.cos(), r * a.sin()));
            }
        }
    }

    /// A person the leg detector reports (`id`: its life and track), in the odometry frame at
    /// robot time `stamp`; `believed` false (likelihood below its threshold) forgets them.
    pub fn see_person(
        &mut self,
        id: (u64, u64),
        at: [f64; 2],
        velocity: [f64; 2],
        stamp: f64,
        believed: bool,
    ) {
        self.people.retain(|p| p.id != id);
        if believed && at.iter().chain(&velocity).all(|v| v.is_finite()) {
            self.people.push(Seen {
                id,
                at,
                velocity,
                stamp,
            });
        }
    }

    /// The people kept clear of now, in the robot's frame, into `people_here`. A "person" nearer
    /// a mapped wall than a body can stand is the wall's own end (a door post looks like a leg to
    /// the laser): it keeps the ordinary clearance of anything the laser sees, not a person's.
    fn find_people_here(&mut self, now: f64) {
        self.people
            .retain(|p| now - p.stamp <= PERSON_FORGOTTEN_S && p.stamp <= now + 1.0);
        let [x, y, th] = self.pose;
        let (s, c) = th.sin_cos();
        let walls = self.planner.walls();
        let body = self.config.guard.person_radius * 0.8;
        self.people_here.clear();
        let people = self
            .people
            .iter()
            .filter(|p| {
                let at = Point2::new(p.at[0], p.at[1]);
                walls.free(&at, &at, body)
            })
            .map(|p| {
                let (dx, dy) = (p.at[0] - x, p.at[1] - y);
                Person {
                    x: c * dx + s * dy,
                    y: -s * dx + c * dy,
                    vx: c * p.velocity[0] + s * p.velocity[1],
                    vy: -s * p.velocity[0] + c * p.velocity[1],
                }
            });
        self.people_here.extend(people);
    }

    fn fail(&mut self, message: String) {
        if self.goal.take().is_some() || self.status == GoalStatus::Active {
            self.status = GoalStatus::Failed(message);
        }
    }

    pub fn command(&mut self, c: Command, wall: f64) {
        self.last_heard = wall;
        match c {
            Command::Heartbeat => {}
            Command::Arm => {
                self.armed = true;
                if matches!(self.mode, Mode::Disarmed | Mode::Stopped) {
                    self.mode = Mode::Idle;
                }
            }
            Command::Disarm => {
                self.armed = false;
                self.mode = Mode::Disarmed;
                self.fail("disarmed".into());
            }
            Command::Stop => {
                self.fail("stopped on command".into());
                if self.armed {
                    self.mode = Mode::Idle;
                }
            }
            Command::Goto {
                id,
                target,
                tolerance,
                heading,
            } => {
                self.fail(format!("pre-empted by goal {id}"));
                self.goal_id = id;
                self.goal_target = target;
                if !self.armed {
                    self.status = GoalStatus::Failed("the base is disarmed".into());
                    return;
                }
                match self.plan(target) {
                    Ok(path) => {
                        self.goal = Some(Goal {
                            target,
                            tolerance: tolerance.max(0.02),
                            heading,
                            path,
                            next: 1,
                            panics_before: self.avoider.panics(),
                            aligning: false,
                        });
                        self.status = GoalStatus::Active;
                        self.mode = Mode::Driving;
                    }
                    Err(e) => self.status = GoalStatus::Failed(format!("no path: {e}")),
                }
            }
        }
    }

    /// Refuses goal `id` (its target cannot be resolved), dropping any goal being driven to.
    pub fn refuse(&mut self, id: u64, message: String, wall: f64) {
        self.last_heard = wall;
        self.fail(format!("pre-empted by goal {id}"));
        self.goal_id = id;
        self.status = GoalStatus::Failed(message);
    }

    fn plan(&mut self, target: [f64; 3]) -> Result<Vec<Point2<f64>>, PlanError> {
        let from = Point2::new(self.pose[0], self.pose[1]);
        Ok(self
            .planner
            .plan(from, Point2::new(target[0], target[1]))?
            .points)
    }

    /// One control period: the velocity to command.
    pub fn tick(&mut self, now: f64, wall: f64) -> Twist {
        if !self.armed {
            self.mode = Mode::Disarmed;
            return Twist::default();
        }
        if self.goal.is_some() && wall - self.last_heard > self.config.deadman_s {
            let s = self.config.deadman_s;
            self.fail(format!("deadman: no command or heartbeat for {s} s"));
            self.mode = Mode::Stopped;
        }
        if self.goal.is_none() {
            if self.mode != Mode::Stopped {
                self.mode = Mode::Idle;
            }
            return Twist::default();
        }
        let v = self.follow(now);
        // The speed guard has the last word (guard.rs).
        self.find_people_here(now);
        let (vx, vy, w) = guard::limit_with(
            &self.config.guard,
            &self.scan_points,
            &self.people_here,
            (v.vx, v.vy, v.w),
            &mut self.discs,
        );
        Twist { vx, vy, w }
    }

    /// At the goal's place: turned to its heading, then done.
    fn align(&mut self, th: f64) -> Twist {
        let Some(goal) = self.goal.as_ref() else {
            return Twist::default();
        };
        let dth = goal.heading.map_or(0.0, |h| wrap(h - th));
        if dth.abs() <= 0.05 {
            self.goal = None;
            self.status = GoalStatus::Reached;
            self.mode = Mode::Idle;
            return Twist::default();
        }
        self.mode = Mode::Driving;
        let w = (2.0 * dth).clamp(-self.config.avoid.max_w, self.config.avoid.max_w);
        Twist {
            vx: 0.0,
            vy: 0.0,
            w,
        }
    }

    /// Passed waypoints dropped, and any the robot can already see past (the direct line); a
    /// new path planned when avoidance took the robot out of sight of its waypoint. `false`
    /// when there is none from here (the goal failed).
    fn next_waypoint(&mut self, here: Point2<f64>) -> bool {
        // Skipping ahead needs the planner's own clearance: with less, a shortcut past a door
        // frame clips it (the robot was found wedged on the office's D door with 0.19 m).
        let clearance = self.config.avoid.very_very_close;
        let Some(goal) = self.goal.as_mut() else {
            return false;
        };
        let last = goal.path.len() - 1;
        while goal.next < last
            && (nalgebra::distance(&here, &goal.path[goal.next]) < WAYPOINT_REACHED
                || self
                    .planner
                    .walls()
                    .free(&here, &goal.path[goal.next + 1], clearance))
        {
            goal.next += 1;
        }
        if !self
            .planner
            .walls()
            .free(&here, &goal.path[goal.next], clearance * 0.5)
        {
            // Avoidance took the robot out of sight of its waypoint: plan again from here.
            let target = goal.target;
            match self.plan(target) {
                Ok(path) => {
                    if let Some(g) = self.goal.as_mut() {
                        g.path = path;
                        g.next = 1;
                    }
                }
                Err(e) => {
                    self.fail(format!("no path from here: {e}"));
                    self.mode = Mode::Idle;
                    return false;
                }
            }
        }
        true
    }

    fn follow(&mut self, now: f64) -> Twist {
        let [x, y, th] = self.pose;
        let here = Point2::new(x, y);
        let Some(goal) = self.goal.as_mut() else {
            return Twist::default();
        };
        let dist = (goal.target[0] - x).hypot(goal.target[1] - y);
        goal.aligning =
            dist <= goal.tolerance || (goal.aligning && dist <= goal.tolerance + ALIGN_HYSTERESIS);
        if goal.aligning {
            return self.align(th);
        }
        if !self.next_waypoint(here) {
            return Twist::default();
        }
        let Some(goal) = self.goal.as_ref() else {
            return Twist::default();
        };
        let p = goal.path[goal.next];
        let (dx, dy) = (p.x - x, p.y - y);
        let (s, c) = th.sin_cos();
        let local = (c * dx + s * dy, -s * dx + c * dy);
        let final_leg = goal.next == goal.path.len() - 1;
        if self.config.drive == Drive::Omni && final_leg && dist < OMNI_APPROACH {
            let m = &self.config.avoid;
            let k = m.max_v / OMNI_APPROACH;
            let dth = goal.heading.map_or(0.0, |h| wrap(h - th));
            self.mode = Mode::Driving;
            return Twist {
                vx: (k * local.0).clamp(-m.max_v, m.max_v),
                vy: (k * local.1).clamp(-m.max_v, m.max_v),
                w: (2.0 * dth).clamp(-m.max_w, m.max_w),
            };
        }
        let panics_before = goal.panics_before;
        let v = self.avoider.step(
            now,
            Scan {
                angles: &self.angles,
                ranges: &self.ranges,
            },
            local,
        );
        let panics = self.avoider.panics() - panics_before;
        if panics >= self.config.max_panics {
            self.fail(format!(
                "stuck: {panics} panic reactions did not free the way"
            ));
            self.mode = Mode::Idle;
            return Twist::default();
        }
        self.mode = match self.avoider.mode() {
            AvoidMode::Goal { band: 0 | 1 } => Mode::Driving,
            _ if self.avoider.panicking() => Mode::Panic,
            _ => Mode::Avoiding,
        };
        Twist {
            vx: v.v,
            vy: 0.0,
            w: v.w,
        }
    }

    /// Expected times to reach each target from `from` (Algorithm 2's path length over the cost
    /// speed, plus an overhead), with one Dijkstra for all of them.
    pub fn costs(&mut self, from: [f64; 2], targets: &[[f64; 2]], out: &mut Vec<Option<Cost>>) {
        self.points.clear();
        self.points
            .extend(targets.iter().map(|t| Point2::new(t[0], t[1])));
        let lengths = self
            .planner
            .lengths(Point2::new(from[0], from[1]), &self.points);
        out.clear();
        let c = &self.config;
        out.extend(lengths.into_iter().map(|l| {
            l.map(|l| {
                let mean = c.cost_overhead_s + l / c.cost_speed;
                let sigma = (c.cost_rel_sigma * mean).max(c.cost_min_sigma);
                Cost {
                    mean,
                    variance: sigma * sigma,
                }
            })
        }));
    }
}
