//! The base controller closed around the simulator in one process (no IPC): goal-pose control for
//! both drive types, the deadman, arming, and a control tick that allocates nothing.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;

use base_control::control::{Command, ControlConfig, Controller, GoalStatus, Mode};
use sim::body::{BodyModel, Twist};
use sim::sim::Sim;
use sim::world::World;

/// Counts the allocations of a thread while its `COUNTING` is on (this test binary only; the
/// tests run in parallel threads, so the count is per thread).
struct Counting;
thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: forwards every call unchanged to the system allocator; only counts.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.with(|n| n.set(n.get() + 1));
        }
        // SAFETY: the caller's contract is passed on as it is.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn world(name: &str) -> World {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../launch/worlds")
        .join(name);
    World::load(&p).expect("shipped world")
}

struct Loop {
    sim: Sim,
    ctl: Controller,
    ranges: Vec<f32>,
    tick_allocations: u64,
}

impl Loop {
    fn new(world: World, body: BodyModel, mut config: ControlConfig) -> Self {
        config.auto_arm = true;
        let planner = base_control::planner(&world, config.avoid.very_very_close).expect("planner");
        let mut ctl = Controller::new(config, planner, ipc_types::sim::LASER_BEAMS, 0.0);
        let sim = Sim::new(world, body, 1, 0.02);
        ctl.set_pose(sim.body.pose);
        Self {
            sim,
            ctl,
            ranges: vec![0.0; ipc_types::sim::LASER_BEAMS],
            tick_allocations: 0,
        }
    }

    /// One simulator step; the controller is given the scan (and fits it) when one is due, and
    /// odometry.
    fn step_and_sense(&mut self) {
        if self.sim.step().laser {
            self.sim.scan(&mut self.ranges);
            self.ctl.set_scan(
                self.sim.laser.angle_min(),
                self.sim.laser.increment(),
                self.sim.laser.range_max,
                &self.ranges,
            );
            self.ctl.localize(self.sim.body.odometry().0);
        }
        self.ctl.set_pose(self.sim.body.odometry().0);
    }

    /// Runs until the goal ends or `limit` simulated seconds pass, heartbeating on wall = robot time.
    fn run(&mut self, limit: f64) -> GoalStatus {
        let end = self.sim.now + limit;
        while self.sim.now < end {
            self.step_and_sense();
            if self.sim.steps.is_multiple_of(2) {
                self.ctl.command(Command::Heartbeat, self.sim.now);
                let before = ALLOCATIONS.with(Cell::get);
                COUNTING.with(|c| c.set(true));
                let v = self.ctl.tick(self.sim.now, self.sim.now);
                COUNTING.with(|c| c.set(false));
                self.tick_allocations += ALLOCATIONS.with(Cell::get) - before;
                self.sim.drive(Twist {
                    vx: v.vx,
                    vy: v.vy,
                    w: v.w,
                });
            }
            if *self.ctl.goal().2 != GoalStatus::Active {
                break;
            }
        }
        self.ctl.goal().2.clone()
    }

    /// Stands `seconds` (driving nothing), sensing as it goes.
    fn rest(&mut self, seconds: f64) {
        let end = self.sim.now + seconds;
        self.sim.drive(Twist::default());
        while self.sim.now < end {
            self.step_and_sense();
        }
    }

    fn goto(&mut self, target: [f64; 3], heading: Option<f64>) {
        self.ctl.command(
            Command::Goto {
                id: 1,
                target,
                tolerance: 0.15,
                heading,
            },
            self.sim.now,
        );
    }
}

#[test]
fn a_control_tick_allocates_nothing() {
    let mut l = Loop::new(
        world("office.toml"),
        BodyModel::rolloottori(),
        ControlConfig::rolloottori(),
    );
    // Straight down the empty corridor: no replanning, so no tick may allocate.
    l.goto([12.0, 6.0, 0.0], None);
    assert_eq!(l.run(120.0), GoalStatus::Reached);
    assert_eq!(l.tick_allocations, 0, "allocations during ticks");
}

#[test]
fn the_differential_base_reaches_a_pose_and_its_heading() {
    let mut l = Loop::new(
        world("office.toml"),
        BodyModel::rolloottori(),
        ControlConfig::rolloottori(),
    );
    let target = [5.5, 2.5, 1.0];
    l.goto(target, Some(target[2]));
    assert_eq!(l.run(120.0), GoalStatus::Reached);
    let p = l.sim.body.pose;
    assert!((p[0] - target[0]).hypot(p[1] - target[1]) < 0.25, "{p:?}");
    assert!(sim::body::wrap(p[2] - target[2]).abs() < 0.1, "{p:?}");
    assert_eq!(l.sim.body.wall_contacts, 0);
}

#[test]
fn the_omni_directional_base_reaches_a_pose_and_its_heading() {
    let mut l = Loop::new(
        world("mary-lab.toml"),
        BodyModel::mary(),
        ControlConfig::mary(),
    );
    let target = [8.8, 4.0, -1.5];
    l.goto(target, Some(target[2]));
    assert_eq!(l.run(120.0), GoalStatus::Reached);
    let p = l.sim.body.pose;
    assert!((p[0] - target[0]).hypot(p[1] - target[1]) < 0.25, "{p:?}");
    assert!(sim::body::wrap(p[2] - target[2]).abs() < 0.1, "{p:?}");
    assert_eq!(l.sim.body.wall_contacts, 0);
}

/// Drives to every named place of `world_file` with the localizer on, resting a second at each;
/// the worst distance of the believed pose from the truth there, and odometry's.
fn localized_tour(world_file: &str, body: BodyModel, config: ControlConfig) -> (f64, f64) {
    let w = world(world_file);
    let places: Vec<[f64; 3]> = w.places.iter().map(|p| p.pose).collect();
    let map = base_control::localize::WallMap::new(w.wall_lines());
    let mut l = Loop::new(w, body, config);
    let ctl = std::mem::replace(
        &mut l.ctl,
        Controller::new(
            ControlConfig::rolloottori(),
            base_control::planner(&world(world_file), 0.32).expect("planner"),
            1,
            0.0,
        ),
    );
    l.ctl = ctl.with_localizer(base_control::localize::Localizer::new(
        Default::default(),
        map,
    ));
    let mut worst = (0.0f64, 0.0f64);
    for (i, target) in places.iter().enumerate() {
        l.goto(*target, Some(target[2]));
        let status = l.run(240.0);
        // Where a picture would be taken: at rest there.
        l.rest(1.0);
        let (b, t) = (l.ctl.pose(), l.sim.body.pose);
        let off = (b[0] - t[0]).hypot(b[1] - t[1]);
        let (o, _) = l.sim.body.odometry();
        let odo_off = (o[0] - t[0]).hypot(o[1] - t[1]);
        eprintln!(
            "{world_file} place {i} {target:?}: {status:?}, believed {off:.4} m from the truth (odometry {odo_off:.4} m)"
        );
        assert_eq!(status, GoalStatus::Reached, "place {i}");
        assert_eq!(
            l.sim.body.wall_contacts, 0,
            "a wall touched on the way to place {i}"
        );
        worst = (worst.0.max(off), worst.1.max(odo_off));
    }
    let (fitted, refused) = l.ctl.localizer().expect("localizer").counts();
    eprintln!(
        "{world_file}: worst believed {:.4} m off, odometry {:.4} m; {fitted} scans fitted, {refused} not believed",
        worst.0, worst.1
    );
    assert!(fitted > 10 * refused, "{fitted} fitted, {refused} refused");
    worst
}

/// Odometry drifts a centimetre or two; localized against the wall map by the laser,
/// the base believes itself where it truly is, at every named place of the office and of MARY's
/// lab.
#[test]
fn a_localized_base_believes_itself_where_it_truly_is_at_every_place() {
    for (world, body, config) in [
        (
            "office.toml",
            BodyModel::rolloottori(),
            ControlConfig::rolloottori(),
        ),
        ("mary-lab.toml", BodyModel::mary(), ControlConfig::mary()),
    ] {
        let (believed, odometry) = localized_tour(world, body, config);
        // Millimetres in the rooms; a centimetre at the corridor's east end looking west, where
        // only the door posts behind the robot's back say how far along it is.
        assert!(
            believed < 0.015,
            "{world}: believed {believed} m from the truth"
        );
        assert!(believed < odometry, "{world}: no better than odometry");
    }
}

#[test]
fn the_deadman_counts_wall_time_and_a_disarmed_base_refuses_goals() {
    let planner = base_control::planner(&world("office.toml"), 0.32).expect("planner");
    let mut c = Controller::new(ControlConfig::rolloottori(), planner, 10, 0.0);
    c.set_pose([1.5, 6.0, 0.0]);
    let goto = Command::Goto {
        id: 7,
        target: [10.0, 6.0, 0.0],
        tolerance: 0.2,
        heading: None,
    };
    c.command(goto, 0.0);
    assert_eq!(
        c.goal(),
        (
            7,
            [10.0, 6.0, 0.0],
            &GoalStatus::Failed("the base is disarmed".into())
        )
    );
    assert_eq!(c.tick(0.0, 0.0), Default::default());
    c.command(Command::Arm, 0.0);
    c.command(goto, 0.0);
    // Robot time runs far ahead (a fast simulation); the deadman waits for wall time.
    assert!(c.tick(100.0, 1.0).vx > 0.0 || c.mode() == Mode::Driving);
    assert_eq!(c.goal().2, &GoalStatus::Active);
    let v = c.tick(101.0, 1.6);
    assert_eq!(v, Default::default());
    assert_eq!(c.mode(), Mode::Stopped);
    assert!(matches!(c.goal().2, GoalStatus::Failed(m) if m.contains("deadman")));
}
