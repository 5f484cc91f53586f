//! `apctl experiment … --chaos SECONDS`: while the experiment runs, `kill -9` one service of the
//! launched robot every SECONDS of wall time (any service but the launcher; chosen at random with
//! `--chaos-seed`, or each in turn with `--chaos-order each`), let the launcher restart it, and
//! report what a user of a robot that must survive its parts' crashes wants to know
//! (ARCHITECTURE.md, "Conversations"): kills per service and the time from each kill to the new
//! life's first ready announcement, the Tasks the pools acknowledged and where each is now (none
//! may vanish), the commands answered `Duplicate` that were no resends, and the longest any
//! Action spent in one stage.

use std::collections::{BTreeMap, BTreeSet};
use std::time::{Duration, Instant};

use ipc_types::launch::{ServiceListing, ServiceRow};
use ipc_types::pool::{ActionStage, PoolCommandKind, PoolListingHeader, PoolReply, PoolStatus};
use ipc_types::{Presence, ReplyStatus, Resource};
use runtime::channel::{Receiver, SliceReceiver};
use serde::Serialize;

use apctl::connect::Robot;

/// How the next service to kill is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Order {
    /// At random (seeded by `--chaos-seed`).
    Random,
    /// Each service in turn, in the configuration's order from one the seed picks: every kind
    /// is killed in one round.
    Each,
}

/// The launcher settings a chaos run sets: restarts are never given up, and start again at once
/// (the backoff guards against a service that crashes by itself, not one killed from outside).
pub const LAUNCH_OVERRIDES: &[&str] = &[
    "intensity.restarts=100000",
    "backoff.first_s=0.05",
    "backoff.cap_s=0.25",
];

/// One kill and what followed.
#[derive(Debug, Clone, Serialize)]
pub struct Kill {
    pub service: String,
    pub pid: u32,
    /// Wall time of the kill [s since the chaos began].
    pub at_s: f64,
    /// From the kill to the new life's ready announcement [ms]; none if it was not ready by the
    /// end of the run.
    pub ready_ms: Option<f64>,
}

/// One service's kills.
#[derive(Debug, Clone, Serialize)]
pub struct ServiceKills {
    pub service: String,
    pub kills: usize,
    pub ready_p50_ms: Option<f64>,
    pub ready_p99_ms: Option<f64>,
    /// Kills after which the service was not ready again by the end.
    pub not_ready: usize,
}

/// An acknowledged Task and where it is at the end.
#[derive(Debug, Clone, Serialize)]
pub struct TaskFate {
    pub pool: String,
    pub task: u64,
    /// `in the pool`, `completed`, `removed`, or `VANISHED` (neither in the pool nor ended).
    pub fate: String,
}

/// The longest time an Action spent in a stage.
#[derive(Debug, Clone, Serialize)]
pub struct StageTime {
    pub pool: String,
    pub stage: String,
    pub action: u64,
    pub name: String,
    pub seconds: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct ChaosReport {
    pub interval_s: f64,
    pub order: Order,
    pub seed: u64,
    pub kills: Vec<Kill>,
    pub per_service: Vec<ServiceKills>,
    pub ready_p50_ms: Option<f64>,
    pub ready_p99_ms: Option<f64>,
    pub tasks: Vec<TaskFate>,
    pub vanished: usize,
    /// Commands answered `Duplicate` on their first send (a duplicate that was no resend: a new
    /// life's command taken for an old one's).
    pub fresh_duplicates: usize,
    /// Per pool and stage, the longest stay (robot time).
    pub longest_stages: Vec<StageTime>,
}

/// The chaos of one run.
pub struct Chaos {
    interval: Duration,
    order: Order,
    seed: u64,
    /// The services that may be killed (empty: all).
    only: Vec<String>,
    rng: sim::rng::Rng,
    turn: usize,
    started: Instant,
    next: Instant,
    services: Vec<ServiceRow>,
    launch_status: SliceReceiver<PoolListingHeader>,
    presence: Receiver<Presence>,
    /// Ready announcements by process id: wall time [ns since the epoch].
    ready: BTreeMap<u32, u64>,
    kills: Vec<(Kill, u64)>,
    replies: Vec<(Resource, Receiver<PoolReply>)>,
    acked: BTreeSet<(Resource, u64)>,
    fresh_duplicates: usize,
    /// Per pool: the running Action, its stage and since when (robot time), as statuses said.
    current: BTreeMap<Resource, (u64, ActionStage, f64, String)>,
    longest: BTreeMap<(Resource, String), StageTime>,
}

impl std::fmt::Debug for Chaos {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Chaos({} kills)", self.kills.len())
    }
}

fn unix_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

/// The nearest-rank percentile `p` (0–100) of `v` (sorted here).
fn percentile(v: &mut [f64], p: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    percentile::percentile(v, p / 100.0)
}

fn stage_name(s: ActionStage) -> &'static str {
    match s {
        ActionStage::Idle => "idle",
        ActionStage::Reserving => "reserving",
        ActionStage::ElStart => "ELstart",
        ActionStage::Plan => "aPlan",
        ActionStage::ElFinal => "ELfinal",
    }
}

impl Chaos {
    /// Starts the chaos against the launched robot: the first kill comes one interval from now.
    pub fn start(
        robot: &Robot,
        interval_s: f64,
        order: Order,
        seed: u64,
        only: &[String],
    ) -> anyhow::Result<Self> {
        let listing = apctl::service::listing(robot)?;
        for o in only {
            if !listing.services.iter().any(|s| &s.name == o) {
                anyhow::bail!(
                    "--chaos-services: the robot has no service `{o}` (it has: {})",
                    listing
                        .services
                        .iter()
                        .map(|s| s.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                );
            }
        }
        let interval = Duration::from_secs_f64(interval_s.max(0.05));
        let now = Instant::now();
        Ok(Self {
            interval,
            order,
            seed,
            only: only.to_vec(),
            rng: sim::rng::Rng::seeded(seed ^ 0xC4A0_5EED),
            turn: usize::try_from(seed).unwrap_or(0) % listing.services.len().max(1),
            started: now,
            next: now + interval,
            services: listing.services,
            launch_status: SliceReceiver::open(&robot.node, &robot.names.launch_status())?,
            presence: Receiver::open(&robot.node, &robot.names.presence())?,
            ready: BTreeMap::new(),
            kills: Vec::new(),
            replies: (robot.pools().into_iter())
                .map(|r| Ok((r, Receiver::open(&robot.node, &robot.names.pool_reply(r))?)))
                .collect::<anyhow::Result<_>>()?,
            acked: BTreeSet::new(),
            fresh_duplicates: 0,
            current: BTreeMap::new(),
            longest: BTreeMap::new(),
        })
    }

    /// Takes in what happened and kills the next service when its time has come. Call it often
    /// (every follow step); `statuses` are the pools' statuses the step read.
    pub fn tick(&mut self, statuses: &[(Resource, PoolStatus)]) -> anyhow::Result<()> {
        self.observe(statuses)?;
        if Instant::now() >= self.next {
            self.next += self.interval;
            self.kill_one();
        }
        Ok(())
    }

    fn observe(&mut self, statuses: &[(Resource, PoolStatus)]) -> anyhow::Result<()> {
        let mut latest: Option<ServiceListing> = None;
        self.launch_status.drain(|_, bytes| {
            if let Ok(l) = ipc_types::codec::decode::<ServiceListing>(bytes) {
                latest = Some(l);
            }
        })?;
        if let Some(l) = latest {
            self.services = l.services;
        }
        let ready = &mut self.ready;
        self.presence.drain(|p| {
            if p.ready() == Some(true) {
                ready.entry(p.pid).or_insert(p.unix_ns);
            }
        })?;
        for (pool, rx) in &self.replies {
            let (acked, fresh) = (&mut self.acked, &mut self.fresh_duplicates);
            rx.drain(|r| {
                if r.status == ReplyStatus::Duplicate && r.attempt == 0 {
                    *fresh += 1;
                }
                let creates = matches!(
                    r.kind.known(),
                    PoolCommandKind::AddTask
                        | PoolCommandKind::AddAction
                        | PoolCommandKind::AddRemoteAction
                );
                if creates && r.status != ReplyStatus::Rejected {
                    for t in r.task_ids.iter() {
                        acked.insert((*pool, *t));
                    }
                }
            })?;
        }
        for (kill, at_ns) in &mut self.kills {
            if kill.ready_ms.is_some() {
                continue;
            }
            let now_pid = self
                .services
                .iter()
                .find(|s| s.name == kill.service)
                .and_then(|s| s.pid)
                .filter(|p| *p != kill.pid);
            if let Some(t) = now_pid.and_then(|p| self.ready.get(&p)) {
                kill.ready_ms = Some(t.saturating_sub(*at_ns) as f64 * 1e-6);
            }
        }
        for (pool, s) in statuses {
            let now = (
                s.running_action,
                s.stage.known(),
                s.stage_since.as_secs_f64(),
                s.running_name.as_str().to_string(),
            );
            let t = s.stamp.as_secs_f64();
            if let Some(prev) = self.current.get(pool)
                && (prev.0, prev.1) != (now.0, now.1)
                && prev.0 != 0
            {
                let stay = (t - prev.2).max(0.0);
                let key = (*pool, stage_name(prev.1).to_string());
                if self.longest.get(&key).is_none_or(|l| stay > l.seconds) {
                    self.longest.insert(
                        key,
                        StageTime {
                            pool: pool.as_str().into(),
                            stage: stage_name(prev.1).into(),
                            action: prev.0,
                            name: prev.3.clone(),
                            seconds: stay,
                        },
                    );
                }
            }
            self.current.insert(*pool, now);
        }
        Ok(())
    }

    /// Whether `s` may be killed now.
    fn eligible(&self, s: &ServiceRow) -> bool {
        s.state == "running"
            && s.pid.is_some()
            && (self.only.is_empty() || self.only.contains(&s.name))
    }

    fn kill_one(&mut self) {
        let running: Vec<&ServiceRow> = self.services.iter().filter(|s| self.eligible(s)).collect();
        if running.is_empty() {
            return;
        }
        let target = match self.order {
            Order::Random => running[self.rng.below(running.len())].clone(),
            Order::Each => {
                // The next service in the configuration's order that runs now.
                let n = self.services.len();
                let mut pick = None;
                for k in 0..n {
                    let s = &self.services[(self.turn + k) % n];
                    if self.eligible(s) {
                        self.turn = (self.turn + k + 1) % n;
                        pick = Some(s.clone());
                        break;
                    }
                }
                match pick {
                    Some(p) => p,
                    None => return,
                }
            }
        };
        let Some(pid) = target.pid else { return };
        let Ok(raw) = i32::try_from(pid) else { return };
        let at_ns = unix_ns();
        if nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(raw),
            nix::sys::signal::Signal::SIGKILL,
        )
        .is_err()
        {
            return;
        }
        let at_s = self.started.elapsed().as_secs_f64();
        eprintln!("  [chaos {at_s:6.1} s] kill -9 {} (pid {pid})", target.name);
        self.kills.push((
            Kill {
                service: target.name.clone(),
                pid,
                at_s,
                ready_ms: None,
            },
            at_ns,
        ));
    }

    /// Waits (at most `settle`) for the last killed services to be ready again, then reports;
    /// `listings` are the pools' listings at the end.
    pub fn finish(
        mut self,
        settle: Duration,
        listings: &[(Resource, ipc_types::listing::PoolListing)],
    ) -> anyhow::Result<ChaosReport> {
        let until = Instant::now() + settle;
        while self.kills.iter().any(|(k, _)| k.ready_ms.is_none()) && Instant::now() < until {
            // What comes while waiting counts (the wait hands it over, not to `observe`).
            let ready = &mut self.ready;
            self.presence.wait_until(Duration::from_millis(100), |p| {
                if p.ready() == Some(true) {
                    ready.entry(p.pid).or_insert(p.unix_ns);
                }
                true
            })?;
            self.observe(&[])?;
        }
        let mut per: BTreeMap<String, Vec<&Kill>> = BTreeMap::new();
        for (k, _) in &self.kills {
            per.entry(k.service.clone()).or_default().push(k);
        }
        let per_service = per
            .iter()
            .map(|(service, ks)| {
                let mut ms: Vec<f64> = ks.iter().filter_map(|k| k.ready_ms).collect();
                ServiceKills {
                    service: service.clone(),
                    kills: ks.len(),
                    not_ready: ks.iter().filter(|k| k.ready_ms.is_none()).count(),
                    ready_p50_ms: percentile(&mut ms, 50.0),
                    ready_p99_ms: percentile(&mut ms, 99.0),
                }
            })
            .collect();
        let mut all: Vec<f64> = self.kills.iter().filter_map(|(k, _)| k.ready_ms).collect();
        let tasks: Vec<TaskFate> = self
            .acked
            .iter()
            .map(|(pool, task)| {
                let listing = listings.iter().find(|(r, _)| r == pool).map(|(_, l)| l);
                let fate = match listing {
                    Some(l) if l.tasks.iter().any(|t| t.id == *task) => "in the pool".into(),
                    Some(l) => l
                        .ended
                        .iter()
                        .find(|e| e.task == *task)
                        .map_or_else(|| "VANISHED".to_string(), |e| e.outcome.clone()),
                    None => "unknown (no listing)".into(),
                };
                TaskFate {
                    pool: pool.to_string(),
                    task: *task,
                    fate,
                }
            })
            .collect();
        Ok(ChaosReport {
            interval_s: self.interval.as_secs_f64(),
            order: self.order,
            seed: self.seed,
            vanished: tasks.iter().filter(|t| t.fate == "VANISHED").count(),
            tasks,
            ready_p50_ms: percentile(&mut all, 50.0),
            ready_p99_ms: percentile(&mut all, 99.0),
            kills: self.kills.into_iter().map(|(k, _)| k).collect(),
            per_service,
            fresh_duplicates: self.fresh_duplicates,
            longest_stages: self.longest.into_values().collect(),
        })
    }
}

impl ChaosReport {
    /// What a chaos run must not show, as problems of the experiment.
    pub fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        if self.vanished > 0 {
            p.push(format!(
                "{} acknowledged Task(s) vanished under chaos",
                self.vanished
            ));
        }
        if self.fresh_duplicates > 0 {
            p.push(format!(
                "{} fresh command(s) answered Duplicate",
                self.fresh_duplicates
            ));
        }
        p
    }

    /// The table a person reads at the end of the run.
    pub fn print(&self) {
        let ms = |v: Option<f64>| v.map_or("—".to_string(), |x| format!("{x:.0}"));
        eprintln!(
            "  chaos: {} kill(s), one every {:.1} s ({:?}, seed {}); restart to ready p50 {} ms, p99 {} ms",
            self.kills.len(),
            self.interval_s,
            self.order,
            self.seed,
            ms(self.ready_p50_ms),
            ms(self.ready_p99_ms)
        );
        eprintln!(
            "    {:<16} {:>5} {:>10} {:>10} {:>9}",
            "service", "kills", "p50 [ms]", "p99 [ms]", "not ready"
        );
        for s in &self.per_service {
            eprintln!(
                "    {:<16} {:>5} {:>10} {:>10} {:>9}",
                s.service,
                s.kills,
                ms(s.ready_p50_ms),
                ms(s.ready_p99_ms),
                s.not_ready
            );
        }
        let ended = self
            .tasks
            .iter()
            .filter(|t| t.fate != "in the pool")
            .count();
        eprintln!(
            "    Tasks acknowledged: {} ({} ended, {} in a pool, {} vanished); fresh commands answered Duplicate: {}",
            self.tasks.len(),
            ended - self.vanished.min(ended),
            self.tasks.len() - ended,
            self.vanished,
            self.fresh_duplicates
        );
        for s in &self.longest_stages {
            eprintln!(
                "    longest {} in the {} pool: {:.1} s (Action {} \"{}\")",
                s.stage, s.pool, s.seconds, s.action, s.name
            );
        }
    }
}
