//! One pool process's logic with no IO: the pool's state machine ([`crate::pool`]), its
//! conversations ([`crate::links`]) and the group commit's held replies (docs/rules.md,
//! "Reliability": a reply leaves only once the state it acknowledges is on disk). The shell turns
//! samples into calls of this and what they return into samples — and does nothing else.
//!
//! Time is the pool's (robot time, seconds), passed in with every call.

use std::collections::VecDeque;

use ipc_types::ReplyStatus;
use ipc_types::pool::PoolCommandKind;

use crate::links::{Control, In, Links, RunRequest, Step, Wire};
use crate::moved::{MoveWatch, Part};
use crate::pool::{ActionPool, Command, CommandMeta, Event, Outgoing, Output, WantedEl};

/// A reply to a command, held until the state it acknowledges is on disk.
#[derive(Debug, Clone, PartialEq)]
pub struct Reply {
    pub meta: CommandMeta,
    pub kind: PoolCommandKind,
    pub attempt: u32,
    pub status: ReplyStatus,
    /// What the command made or acted on (for AddAction: the Action's id, then its Task's).
    pub ids: Vec<u64>,
    pub message: String,
}

/// What the shell does.
#[derive(Debug, Clone, PartialEq)]
pub enum Out {
    Send(Wire),
    /// The summary changed: publish the status (and, later, the listing).
    Status,
    Log(String),
}

/// What a wake-up's bookkeeping hands the shell.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Flush {
    /// What changed in the state, to journal (it changed).
    pub state: Option<crate::persist::Changes>,
    /// The status to publish (it changed).
    pub status: bool,
}

/// The pool of one Resource and everything it says to other processes.
#[derive(Debug)]
pub struct Driver {
    pool: ActionPool,
    links: Links,
    persist_due: bool,
    /// What the journal holds of the numbered lists.
    journaled: crate::persist::Journaled,
    status_due: bool,
    /// The command being applied: its kind and attempt, echoed by its reply.
    current: Option<(PoolCommandKind, u32)>,
    new_replies: Vec<Reply>,
    held: VecDeque<(u64, Reply)>,
    /// How long the pool's latest step that selected took [µs of wall time]: the one measured
    /// figure here, for the status (§5.2's selection cost as the pool grows).
    last_selection_us: f64,
    moves: MoveWatch,
}

impl Driver {
    /// `pool`'s state is what the journal holds (what it touched before is forgotten).
    pub fn new(mut pool: ActionPool, links: Links) -> Self {
        crate::persist::forget_changes(&mut pool);
        Self {
            journaled: crate::persist::Journaled::of(&pool),
            pool,
            links,
            persist_due: false,
            status_due: true,
            current: None,
            new_replies: Vec::new(),
            held: VecDeque::new(),
            last_selection_us: 0.0,
            moves: MoveWatch::default(),
        }
    }

    pub fn pool(&self) -> &ActionPool {
        &self.pool
    }

    pub fn links(&self) -> &Links {
        &self.links
    }

    /// Wall time of the latest step that made a selection [µs]; 0 before the first.
    pub fn last_selection_us(&self) -> f64 {
        self.last_selection_us
    }

    /// The process started: its peers are told what it wants, and it selects.
    pub fn start(&mut self, now: f64) -> Vec<Out> {
        let mut steps = Vec::new();
        let wanted: Vec<WantedEl> = self.pool.wanted_els().cloned().collect();
        let outbox: Vec<(u64, Outgoing)> =
            self.pool.outbox().map(|(id, m)| (id, m.clone())).collect();
        self.links.start(wanted, outbox, now, &mut steps);
        let mut out = Vec::new();
        self.steps(steps, now, &mut out);
        self.apply(Event::Tick, now, &mut out);
        out
    }

    /// A command from apctl, the event-listener, an executor or another pool; `decoded` is its
    /// loaded form, or why it was refused before it reached the pool (nothing changed then).
    pub fn command(
        &mut self,
        meta: CommandMeta,
        kind: PoolCommandKind,
        attempt: u32,
        decoded: Result<Command, String>,
        now: f64,
    ) -> Vec<Out> {
        let mut out = Vec::new();
        match decoded {
            Ok(cmd) => {
                self.current = Some((kind, attempt));
                self.apply(Event::Command(meta, cmd), now, &mut out);
                self.current = None;
            }
            Err(message) => self.new_replies.push(Reply {
                meta,
                kind,
                attempt,
                status: ReplyStatus::Rejected,
                ids: Vec::new(),
                message,
            }),
        }
        out
    }

    /// Something a peer sent.
    pub fn input(&mut self, input: In, now: f64) -> Vec<Out> {
        let mut steps = Vec::new();
        let pool = &self.pool;
        self.links.input(
            input,
            now,
            || pool.wanted_els().cloned().collect(),
            |id| {
                pool.outbox()
                    .find(|(i, _)| *i == id)
                    .map(|(_, m)| m.clone())
            },
            &mut steps,
        );
        let mut out = Vec::new();
        self.steps(steps, now, &mut out);
        out
    }

    /// A part this pool's costs depend on is at `pose` (from its HAL's published state; for the
    /// PTU pool the base's too). Once it has moved far enough, an idle pool selects again with
    /// fresh costs (§5.1, [`crate::moved`]); a pool running an Action selects when it ends, with
    /// fresh costs anyway.
    pub fn resource_at(&mut self, part: Part, pose: [f64; 3], now: f64) -> Vec<Out> {
        let mut out = Vec::new();
        // Only an idle pool with something to choose gains from new costs; the others would only
        // publish a status that says nothing new (and crowd out the ones that do).
        if self.moves.observe(part, pose)
            && self.pool.running().is_none()
            && self.pool.has_candidates()
        {
            self.apply(Event::ResourceMoved, now, &mut out);
        }
        out
    }

    /// Time passed: the requests' and the stages' deadlines.
    pub fn tick(&mut self, now: f64) -> Vec<Out> {
        let mut steps = Vec::new();
        let pool = &self.pool;
        self.links.tick(
            now,
            |id| {
                pool.outbox()
                    .find(|(i, _)| *i == id)
                    .map(|(_, m)| m.clone())
            },
            &mut steps,
        );
        let mut out = Vec::new();
        self.steps(steps, now, &mut out);
        self.apply(Event::Tick, now, &mut out);
        out
    }

    /// The earliest deadline [robot s].
    pub fn poll_timeout(&self) -> Option<f64> {
        self.links.poll_timeout()
    }

    /// Whether an answer the next decision needs is due any moment (the bookkeeping may wait).
    pub fn awaiting_answer(&self) -> bool {
        self.links.awaiting_answer() || self.pool.running().is_some_and(|r| r.aborting())
    }

    /// Whether the pool holds its Resource (reserving or running an Action): the base's deadman
    /// is fed meanwhile.
    pub fn holding(&self) -> bool {
        self.links.reserving() || self.pool.running().is_some()
    }

    /// The bookkeeping of a wake-up: the state to write and whether the status changed. The
    /// replies of the wake-up wait for [`Self::submitted`].
    pub fn flush(&mut self) -> Flush {
        Flush {
            state: std::mem::take(&mut self.persist_due)
                .then(|| crate::persist::changes(&mut self.pool, &mut self.journaled)),
            status: std::mem::take(&mut self.status_due),
        }
    }

    /// The newest state handed to the writer is generation `generation`: the wake-up's replies
    /// acknowledge it (even those that changed nothing: a duplicate's answer may rest on it).
    pub fn submitted(&mut self, generation: u64) {
        self.held
            .extend(self.new_replies.drain(..).map(|r| (generation, r)));
    }

    /// Generation `generation` is on disk: the replies that acknowledge it, or an older one.
    pub fn durable(&mut self, generation: u64) -> Vec<Reply> {
        let mut out = Vec::new();
        while self.held.front().is_some_and(|(g, _)| *g <= generation) {
            if let Some((_, r)) = self.held.pop_front() {
                out.push(r);
            }
        }
        out
    }

    /// Replies not yet released (for tests and the stop).
    pub fn held_replies(&self) -> usize {
        self.held.len() + self.new_replies.len()
    }

    fn steps(&mut self, steps: Vec<Step>, now: f64, out: &mut Vec<Out>) {
        let mut events = VecDeque::new();
        for s in steps {
            match s {
                Step::Send(w) => out.push(Out::Send(w)),
                Step::Pool(e) => events.push_back(e),
                Step::Log(m) => out.push(Out::Log(m)),
            }
        }
        while let Some(e) = events.pop_front() {
            self.apply(e, now, out);
        }
    }

    /// Steps the pool with `event` and carries out what it asks, until nothing follows.
    fn apply(&mut self, event: Event, now: f64, out: &mut Vec<Out>) {
        let mut events = VecDeque::from([event]);
        while let Some(e) = events.pop_front() {
            let selections = self.pool.selections();
            let began = std::time::Instant::now();
            let outputs = self.pool.step(e, now);
            if self.pool.selections() != selections {
                // At least 0.001 µs, so a selection always shows as measured.
                self.last_selection_us = (began.elapsed().as_secs_f64() * 1e6).max(1e-3);
            }
            let mut steps = Vec::new();
            for o in outputs {
                self.carry(o, now, &mut steps, out);
            }
            for s in steps {
                match s {
                    Step::Send(w) => out.push(Out::Send(w)),
                    Step::Pool(e) => events.push_back(e),
                    Step::Log(m) => out.push(Out::Log(m)),
                }
            }
        }
    }

    /// A command's reply, held until the record it acknowledges is on disk.
    fn reply(
        &mut self,
        meta: CommandMeta,
        result: Result<Vec<u64>, String>,
        duplicate: bool,
        note: String,
    ) {
        let (kind, attempt) = self.current.unwrap_or((PoolCommandKind::Ping, 0));
        let (status, ids, message) = match result {
            Ok(ids) if duplicate => (ReplyStatus::Duplicate, ids, note),
            Ok(ids) => (ReplyStatus::Ok, ids, note),
            Err(m) => (ReplyStatus::Rejected, Vec::new(), m),
        };
        self.new_replies.push(Reply {
            meta,
            kind,
            attempt,
            status,
            ids,
            message,
        });
    }

    fn carry(&mut self, o: Output, now: f64, steps: &mut Vec<Step>, out: &mut Vec<Out>) {
        let l = &mut self.links;
        match o {
            Output::Persist => self.persist_due = true,
            Output::Reply {
                meta,
                result,
                duplicate,
                note,
            } => self.reply(meta, result, duplicate, note),
            Output::RequestCosts { request, targets } => {
                l.request_costs(request, targets, now, steps)
            }
            Output::Reserve { action, target } => l.reserve(action, target, now, steps),
            Output::HaltReservation { .. } => l.halt(steps),
            Output::ElOps {
                action,
                task,
                phase,
                ops,
                object,
            } => l.el_ops(action, task, phase, &ops, object, now, steps),
            Output::StopTaskEls { task } => l.stop_task_els(task, now, steps),
            Output::RunPlan {
                run,
                action,
                task,
                file,
                def,
                params,
                object,
                target,
            } => l.run(
                run,
                RunRequest {
                    action,
                    task,
                    file,
                    def,
                    params,
                    object,
                    target,
                },
                now,
                steps,
            ),
            Output::PausePlan { run } => l.control(run, Control::Pause, now, steps),
            Output::ContinuePlan { run } => l.control(run, Control::Continue, now, steps),
            Output::AbortPlan { run } => l.control(run, Control::Abort, now, steps),
            Output::SendRemote {
                id,
                pool,
                file,
                origin,
                params,
                event_object,
            } => l.to_pool(
                id,
                Outgoing::AddRemote {
                    pool,
                    file,
                    origin,
                    params,
                    event_object,
                },
                now,
                steps,
            ),
            Output::RemoveRemote { id, pool, origin } => {
                l.to_pool(id, Outgoing::RemoveRemote { pool, origin }, now, steps)
            }
            Output::NotifyOrigin { id, origin, notice } => {
                l.to_pool(id, Outgoing::Notice { origin, notice }, now, steps)
            }
            Output::TellPool {
                id,
                pool,
                task,
                notice,
            } => l.to_pool(id, Outgoing::TaskNotice { pool, task, notice }, now, steps),
            Output::TaskEnded { task, outcome } => {
                out.push(Out::Log(format!("Task {task} ended: {outcome:?}")))
            }
            Output::Status => {
                self.status_due = true;
                out.push(Out::Status);
            }
            Output::Log(m) => out.push(Out::Log(m)),
        }
    }
}
