//! The simulated robot's real-time layer as tests drive it: `sim`, `base-control` and
//! `ptu-control` processes in a test domain, and the test's side of their channels.

use std::path::Path;
use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
use ipc_types::base::*;
use ipc_types::ptu::{ImageHeader, PtuCommand, PtuState};
use ipc_types::services::ServiceNames;
use ipc_types::sim::{SimClock, SimTruth};
use ipc_types::{Pose2, Resource};
use runtime::channel::{Ipc, Receiver, Sender, SliceReceiver, SliceSender};
use runtime::domain::OwnedDomain;

use crate::standin::{Pool, spawn_service};

/// Simulated seconds per wall-clock second in these tests.
pub const TIME_SCALE: f64 = 10.0;

/// Starts `program` with `args` and `--time-scale TIME_SCALE`: every process of a simulated
/// robot follows the simulator's pace.
pub fn spawn_scaled(d: &OwnedDomain, program: &str, args: &[&std::ffi::OsStr]) -> Pool {
    let scale = TIME_SCALE.to_string();
    let mut all = args.to_vec();
    all.extend([
        std::ffi::OsStr::new("--time-scale"),
        std::ffi::OsStr::new(&scale),
    ]);
    spawn_service(d, program, &all)
}

/// Starts `sim` on `world` (a path), `TIME_SCALE` times faster than real time.
pub fn spawn_sim(d: &OwnedDomain, world: &Path, model: &str, seed: u64) -> Pool {
    let seed = seed.to_string();
    spawn_scaled(
        d,
        "sim",
        &[
            "--world".as_ref(),
            world.as_ref(),
            "--model".as_ref(),
            model.as_ref(),
            "--seed".as_ref(),
            seed.as_ref(),
        ],
    )
}

/// Starts `base-control`, armed, on the same map.
pub fn spawn_base_control(d: &OwnedDomain, world: &Path, model: &str) -> Pool {
    spawn_scaled(
        d,
        "base-control",
        &[
            "--world".as_ref(),
            world.as_ref(),
            "--model".as_ref(),
            model.as_ref(),
            "--auto-arm".as_ref(),
        ],
    )
}

pub fn spawn_ptu_control(d: &OwnedDomain, model: &str) -> Pool {
    spawn_scaled(d, "ptu-control", &["--model".as_ref(), model.as_ref()])
}

/// Starts an `executor` for `resource` at the simulator's pace.
pub fn spawn_scaled_executor(d: &OwnedDomain, resource: &str) -> Pool {
    spawn_scaled(d, "executor", &["--resource".as_ref(), resource.as_ref()])
}

/// What happened during a drive to a goal.
#[derive(Debug, Clone)]
pub struct Drive {
    pub status: GoalStatus,
    pub message: String,
    /// Simulated seconds from the command to the end.
    pub took_s: f64,
    pub truth: SimTruth,
    /// Modes the base went through.
    pub modes: Vec<BaseMode>,
    /// Closest the robot came to any person [m], centre to centre.
    pub closest_person: f64,
    /// Every true robot position seen on the way.
    pub track: Vec<(f64, f64)>,
}

/// The test's ports on the simulated robot.
#[allow(missing_debug_implementations)]
pub struct Body {
    pub base: Sender<BaseCommand>,
    pub state: Receiver<BaseState>,
    pub truth: Receiver<SimTruth>,
    pub clock: Receiver<SimClock>,
    pub cost_requests: SliceSender<CostRequestHeader, CostTarget>,
    pub cost_replies: SliceReceiver<CostReplyHeader, CostEstimate>,
    pub ptu_costs: SliceSender<CostRequestHeader, CostTarget>,
    pub ptu_cost_replies: SliceReceiver<CostReplyHeader, CostEstimate>,
    pub ptu: Sender<PtuCommand>,
    pub ptu_state: Receiver<PtuState>,
    pub images: SliceReceiver<ImageHeader>,
    next_id: std::cell::Cell<u64>,
}

impl Body {
    pub fn open(node: &Node<Ipc>, n: &ServiceNames) -> Self {
        Self {
            base: Sender::open(node, &n.base_command()).expect("base commands"),
            state: Receiver::open(node, &n.base_state()).expect("base state"),
            truth: Receiver::open(node, &n.truth()).expect("truth"),
            clock: Receiver::open(node, &n.clock()).expect("clock"),
            cost_requests: SliceSender::open(node, &n.cost_request(Resource::named("base")), 64)
                .expect("cost requests"),
            cost_replies: SliceReceiver::open(node, &n.cost_reply(Resource::named("base")))
                .expect("cost replies"),
            ptu_costs: SliceSender::open(node, &n.cost_request(Resource::named("ptu")), 8)
                .expect("ptu cost requests"),
            ptu_cost_replies: SliceReceiver::open(node, &n.cost_reply(Resource::named("ptu")))
                .expect("ptu cost replies"),
            ptu: Sender::open(node, &n.ptu_command()).expect("ptu commands"),
            ptu_state: Receiver::open(node, &n.ptu_state()).expect("ptu state"),
            images: SliceReceiver::open(node, &n.ptu_image()).expect("images"),
            next_id: std::cell::Cell::new(100),
        }
    }

    pub fn id(&self) -> u64 {
        let id = self.next_id.get() + 1;
        self.next_id.set(id);
        id
    }

    /// The latest ground truth (waits for the simulator's first step).
    pub fn truth_now(&self) -> SimTruth {
        let mut last = None;
        self.truth.drain(|t| last = Some(*t)).expect("truth");
        if let Some(t) = last {
            return t;
        }
        assert!(
            self.truth
                .wait_until(Duration::from_secs(20), |t| {
                    last = Some(*t);
                    true
                })
                .expect("truth"),
            "the simulator publishes its ground truth"
        );
        last.expect("truth")
    }

    /// Waits until base-control publishes (it is up and has read the map).
    pub fn wait_ready(&self) -> BaseState {
        let mut s = None;
        assert!(
            self.state
                .wait_until(Duration::from_secs(30), |b| {
                    s = Some(*b);
                    b.armed.known()
                })
                .expect("state"),
            "base-control comes up armed; last {s:?}"
        );
        self.truth_now();
        s.expect("a state")
    }

    /// Drives to `target` within `tolerance`, keeping the deadman fed when `heartbeat`, for at
    /// most `limit_s` simulated seconds.
    pub fn drive(&self, target: Pose2, tolerance: f64, heartbeat: bool, limit_s: f64) -> Drive {
        let id = self.id();
        let start = self.truth_now();
        self.base
            .send(BaseCommand {
                life: 0,
                id,
                kind: BaseCommandKind::Goto.into(),
                target,
                tolerance: Pose2 {
                    x: tolerance,
                    y: tolerance,
                    theta: 0.1,
                },
                object: 0,
            })
            .expect("goto");
        let mut d = Drive {
            status: GoalStatus::Active,
            message: String::new(),
            took_s: 0.0,
            truth: start,
            modes: Vec::new(),
            closest_person: f64::INFINITY,
            track: Vec::new(),
        };
        let wall_limit = Instant::now() + Duration::from_secs_f64(limit_s / TIME_SCALE + 30.0);
        let mut beat = Instant::now();
        while Instant::now() < wall_limit {
            if heartbeat && beat.elapsed() > Duration::from_millis(200) {
                beat = Instant::now();
                self.base
                    .send(BaseCommand {
                        life: 0,
                        kind: BaseCommandKind::Heartbeat.into(),
                        ..Default::default()
                    })
                    .expect("heartbeat");
            }
            self.state
                .wait_until(Duration::from_millis(100), |s| {
                    if s.goal_id == id {
                        if d.modes.last() != Some(&s.mode.known()) {
                            d.modes.push(s.mode.known());
                        }
                        if matches!(
                            s.goal_status.known(),
                            GoalStatus::Reached | GoalStatus::Failed
                        ) {
                            d.status = s.goal_status.known();
                            d.message = s.message.as_str().to_string();
                        }
                    }
                    false
                })
                .expect("state");
            self.truth
                .drain(|t| {
                    d.truth = *t;
                    d.track.push((t.robot.x, t.robot.y));
                    for p in t.people.iter().take(t.people_len as usize) {
                        if p.present.known() {
                            let r = (p.pose.x - t.robot.x).hypot(p.pose.y - t.robot.y);
                            d.closest_person = d.closest_person.min(r);
                        }
                    }
                })
                .expect("truth");
            d.took_s = (d.truth.stamp.as_secs_f64() - start.stamp.as_secs_f64()).max(0.0);
            if d.status != GoalStatus::Active || d.took_s > limit_s {
                break;
            }
        }
        d
    }

    /// Asks base-control for the cost of reaching each of `targets` from where the robot is.
    pub fn costs(&self, targets: &[Pose2]) -> Vec<CostEstimate> {
        ask_costs(&self.cost_requests, &self.cost_replies, self.id(), targets)
    }

    pub fn ptu_cost(&self, angles: Pose2) -> CostEstimate {
        ask_costs(
            &self.ptu_costs,
            &self.ptu_cost_replies,
            self.id(),
            &[angles],
        )[0]
    }
}

fn ask_costs(
    tx: &SliceSender<CostRequestHeader, CostTarget>,
    rx: &SliceReceiver<CostReplyHeader, CostEstimate>,
    id: u64,
    targets: &[Pose2],
) -> Vec<CostEstimate> {
    let body: Vec<CostTarget> = targets
        .iter()
        .enumerate()
        .map(|(i, t)| CostTarget {
            action_id: i as u64,
            target: *t,
            object: 0,
        })
        .collect();
    let mut out = Vec::new();
    for _ in 0..10 {
        tx.send(
            CostRequestHeader {
                life: 0,
                id,
                from: Pose2::default(),
            },
            &body,
        )
        .expect("cost request");
        let got = rx
            .wait_until(Duration::from_secs(2), |h, e| {
                if h.id == id {
                    out = e.to_vec();
                    true
                } else {
                    false
                }
            })
            .expect("cost reply");
        if got {
            return out;
        }
    }
    panic!("no cost reply to request {id}");
}
