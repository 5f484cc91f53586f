//! The stages of the running Action (§5.7.2): the reservation (the context switch, §5.1.1),
//! ELstart, the aPlan (or the hold of a mutual remote Action), ELfinal; aborting, pausing and
//! resuming in each stage; the deadlines of the stages that wait on another process.

use super::*;

impl ActionPool {
    /// The stages that wait on another process, past their deadlines (§5.7.4: the Action's
    /// recoverable error; it is paused with the reason).
    pub(super) fn check_deadlines(&mut self, now: f64, out: &mut Vec<Output>) {
        let Some(r) = &self.running else { return };
        if r.abort.is_some() {
            return;
        }
        let d = self.config.deadlines;
        let waited = now - r.stage_since;
        let action = r.action;
        match r.stage {
            Stage::Reserving => {
                let expected = self.cost_of(action).map_or(0.0, |c| c.mean);
                let limit = d.reserve_min_s.max(d.reserve_factor * expected);
                if waited > limit {
                    out.push(Output::HaltReservation { action });
                    self.finish_abort(
                        AbortThen::Pause(format!("the reservation took longer than {limit:.0} s")),
                        now,
                        out,
                    );
                }
            }
            Stage::ElStart if !r.el_start_done && waited > d.el_s => {
                // The ELs may run or not: none is wanted any more.
                if let Some(task) = self.actions.get(&action).map(|a| a.task) {
                    let undo = self.el_start_undone(action, "ELstart was not confirmed");
                    if !undo.is_empty() {
                        self.emit_el_ops(action, task, ElPhase::Reverse, undo, out);
                    }
                }
                self.finish_abort(
                    AbortThen::Pause(format!(
                        "the event-listener did not confirm ELstart within {:.0} s",
                        d.el_s
                    )),
                    now,
                    out,
                );
            }
            Stage::ElFinal if waited > d.el_s => {
                out.push(Output::Log(format!(
                    "the event-listener did not confirm ELfinal of Action {action} within {:.0} s; the Action is done",
                    d.el_s
                )));
                self.finish_executed(now, out);
            }
            _ => {}
        }
    }

    // ------------------------------------------------------------------------------ removal

    pub(super) fn start(&mut self, id: ActionId, now: f64, out: &mut Vec<Output>) {
        let Some(a) = self.actions.get(&id) else {
            return;
        };
        let task = a.task;
        let kind = a.kind;
        let target = a.target;
        let origin = a.info.origin.clone();
        if let Some(t) = self.tasks.get_mut(&task)
            && !t.focus_raised
        {
            // §5.2: the Task's first executing Action raises its priority, to keep the focus.
            t.focus_raised = true;
            t.priority += self.config.focus_raise;
            self.refresh_task_cache(task);
        }
        self.stats[kind].chosen += 1;
        self.stat_changed(kind);
        if let Some(origin) = origin
            && origin.mode != RemoteMode::Unmonitored
        {
            self.send_to_pool(
                Outgoing::Notice {
                    origin,
                    notice: RemoteNotice::Started,
                },
                out,
            );
        }
        self.running = Some(Running {
            action: id,
            stage: Stage::Reserving,
            run: None,
            stage_since: now,
            reserve_started: now,
            el_start_done: false,
            paused: false,
            abort: None,
        });
        self.changed();
        if target.is_irrelevant() {
            self.enter_el_start(now, out);
        } else {
            out.push(Output::Reserve { action: id, target });
        }
    }

    pub(super) fn set_stage(&mut self, stage: Stage, now: f64) {
        if let Some(r) = &mut self.running {
            r.stage = stage;
            r.stage_since = now;
        }
        self.changed();
    }

    pub(super) fn on_reserved(
        &mut self,
        action: ActionId,
        ok: bool,
        message: String,
        now: f64,
        out: &mut Vec<Output>,
    ) {
        let Some(r) = &self.running else { return };
        if r.action != action || r.stage != Stage::Reserving {
            return;
        }
        let took = now - r.reserve_started;
        if !ok {
            // The Resource could not get there: recoverable, so the Action is paused (§5.7.4).
            self.finish_abort(
                AbortThen::Pause(format!("reservation failed: {message}")),
                now,
                out,
            );
            return;
        }
        self.t_ave.update(took.max(0.0), self.config.t_ave_lambda);
        if self.t_ave.mean <= 0.0 {
            self.t_ave.mean = self.config.t_ave_initial;
        }
        self.enter_el_start(now, out);
    }

    pub(super) fn ids_for(&self, action: ActionId) -> Option<(TaskId, ActionId)> {
        self.actions.get(&action).map(|a| (a.task, a.id))
    }

    /// Fills the empty ids of EL interactions with the Action's and its Task's (appendix B).
    pub(super) fn resolve_el_ops(&self, action: ActionId, ops: &[ElOp]) -> Vec<ElOp> {
        let Some((task, aid)) = self.ids_for(action) else {
            return vec![];
        };
        ops.iter()
            .map(|op| match op {
                ElOp::Add(add) => {
                    let mut add = add.clone();
                    add.task_id = Some(add.task_id.unwrap_or(task));
                    add.action_id = Some(add.action_id.unwrap_or(aid));
                    ElOp::Add(add)
                }
                ElOp::Remove(rm) => {
                    let mut rm = rm.clone();
                    rm.task_id = Some(rm.task_id.unwrap_or(task));
                    rm.action_id = Some(rm.action_id.unwrap_or(aid));
                    ElOp::Remove(rm)
                }
            })
            .collect()
    }

    /// Sends the running Action's EL interactions of `phase`; false when it has none.
    pub(super) fn send_el_ops(&mut self, phase: ElPhase, out: &mut Vec<Output>) -> bool {
        let Some(id) = self.running.as_ref().map(|r| r.action) else {
            return false;
        };
        let Some(a) = self.actions.get(&id) else {
            return false;
        };
        let ops = match phase {
            ElPhase::Start => &a.def.el_start,
            ElPhase::Final => &a.def.el_final,
            ElPhase::Reverse | ElPhase::Command => return false,
        };
        if ops.is_empty() {
            return false;
        }
        let ops = self.resolve_el_ops(id, ops);
        let task = a.task;
        self.emit_el_ops(id, task, phase, ops, out);
        true
    }

    /// Sends EL interactions of Action `action`, and keeps the set of wanted ELs in step with
    /// them: an ADD wants its EL running, an RM (or a reversal) no longer.
    pub(super) fn emit_el_ops(
        &mut self,
        action: ActionId,
        task: TaskId,
        phase: ElPhase,
        ops: Vec<ElOp>,
        out: &mut Vec<Output>,
    ) {
        // An EL that names no object watches its Action's (e.g. the human "Track human" follows).
        let object = self
            .actions
            .get(&action)
            .and_then(|a| a.target.object.or(a.info.event_object));
        for op in &ops {
            match op {
                ElOp::Add(add) => {
                    let key = (
                        add.task_id.unwrap_or(task),
                        add.action_id.unwrap_or(action),
                        add.el_id.unwrap_or(0),
                    );
                    self.wanted_els.insert(
                        key,
                        WantedEl {
                            task: key.0,
                            action: key.1,
                            el_id: key.2,
                            source: add.source.clone(),
                            object,
                        },
                    );
                }
                ElOp::Remove(rm) => {
                    // As the event-listener does: this exact instance, or the Task's EL of that id.
                    let (t, el) = (rm.task_id.unwrap_or(task), rm.el_id.unwrap_or(0));
                    self.wanted_els.retain(|k, _| !(k.0 == t && k.2 == el));
                }
            }
        }
        self.changed();
        out.push(Output::ElOps {
            action,
            task,
            phase,
            ops,
            object,
        });
    }

    pub(super) fn enter_el_start(&mut self, now: f64, out: &mut Vec<Output>) {
        self.set_stage(Stage::ElStart, now);
        if !self.send_el_ops(ElPhase::Start, out) {
            self.el_start_finished(now, out);
        }
    }

    pub(super) fn on_el_ops_done(&mut self, action: ActionId, now: f64, out: &mut Vec<Output>) {
        let Some(r) = &self.running else { return };
        if r.action != action {
            return;
        }
        match r.stage {
            Stage::ElStart => self.el_start_finished(now, out),
            Stage::ElFinal => self.finish_executed(now, out),
            _ => {}
        }
    }

    pub(super) fn el_start_finished(&mut self, now: f64, out: &mut Vec<Output>) {
        let Some(r) = &mut self.running else { return };
        r.el_start_done = true;
        if let Some(then) = r.abort.clone() {
            // §5.7.2 stage 2: the abort takes effect after the blocking ELstart, which is reversed.
            self.reverse_el_start(out);
            self.finish_abort(then, now, out);
            return;
        }
        if r.paused {
            // Paused with the pool: the aPlan starts on resume.
            return;
        }
        self.enter_plan(now, out);
    }

    pub(super) fn enter_plan(&mut self, now: f64, out: &mut Vec<Output>) {
        self.set_stage(Stage::Plan, now);
        let Some(r) = &self.running else { return };
        let id = r.action;
        let Some(a) = self.actions.get(&id).cloned() else {
            return;
        };
        if let Some(remote) = &a.def.remote {
            let origin = Origin {
                pool: self.config.resource.clone(),
                task: a.task,
                action: a.id,
                mode: remote.mode,
            };
            if !a.remote_sent {
                self.send_to_pool(
                    Outgoing::AddRemote {
                        pool: remote.pool.clone(),
                        file: remote.filename.clone(),
                        origin,
                        params: self.merged_params(&a),
                        event_object: a.info.event_object,
                    },
                    out,
                );
                if let Some(x) = self.actions.get_mut(&id) {
                    x.remote_sent = remote.mode != RemoteMode::Unmonitored;
                }
            }
            match remote.mode {
                RemoteMode::Unmonitored => self.enter_el_final(now, out),
                RemoteMode::Monitored => {
                    // A placeholder now, until the remote Action ran; the Resource is free.
                    self.running = None;
                    self.changed();
                    self.want_selection("monitored remote Action sent");
                }
                RemoteMode::Mutual => self.set_stage(Stage::MutualHold, now),
            }
            return;
        }
        let Some(_) = &a.def.plan else {
            self.enter_el_final(now, out);
            return;
        };
        let run = self.ids.next_id();
        self.next_run += 1;
        if let Some(r) = &mut self.running {
            r.run = Some(run);
        }
        out.push(Output::RunPlan {
            run,
            action: id,
            task: a.task,
            file: a.info.file.clone(),
            // With its ids (what the executor is given is the whole Action).
            def: Box::new(Action {
                id: Some(id),
                task_id: Some(a.task),
                ..(*a.def).clone()
            }),
            params: self.merged_params(&a),
            object: a.target.object,
            target: a.target,
        });
    }

    /// Parameters for the aPlan: the Task's command values, then the tPlan entry's, then the
    /// Action's own command values, later ones overriding; Targets by name.
    pub(super) fn merged_params(&self, a: &ActionState) -> Vec<(String, String)> {
        let mut merged: BTreeMap<String, String> = BTreeMap::new();
        if let Some(t) = self.tasks.get(&a.task) {
            for (name, id) in &t.targets {
                merged.insert(name.clone(), id.to_string());
            }
            for (k, v) in &t.params {
                merged.insert(k.clone(), v.clone());
            }
        }
        for (k, v) in &a.info.params {
            merged.insert(k.clone(), v.clone());
        }
        merged.into_iter().collect()
    }

    pub(super) fn on_plan_result(
        &mut self,
        run: u64,
        outcome: PlanOutcome,
        elapsed: f64,
        now: f64,
        out: &mut Vec<Output>,
    ) {
        let Some(r) = &self.running else { return };
        if r.run != Some(run) {
            return;
        }
        if let Some(then) = r.abort.clone() {
            self.reverse_el_start(out);
            self.finish_abort(then, now, out);
            return;
        }
        match outcome {
            PlanOutcome::Succeeded => {
                if let Some((kind, lambda)) =
                    self.actions.get(&r.action).map(|a| (a.kind, a.def.lambda))
                {
                    self.stats[kind].time.update(
                        elapsed.max(0.0),
                        lambda.unwrap_or(self.config.default_lambda),
                    );
                    self.stat_changed(kind);
                }
                self.enter_el_final(now, out);
            }
            PlanOutcome::Failed {
                recoverable,
                message,
            } => {
                self.reverse_el_start(out);
                let then = if recoverable {
                    AbortThen::Pause(message)
                } else {
                    AbortThen::Fail
                };
                self.finish_abort(then, now, out);
            }
            PlanOutcome::Aborted => {
                // Not asked for (e.g. the executor restarted): the Action is undone.
                self.reverse_el_start(out);
                self.finish_abort(AbortThen::Requeue, now, out);
            }
        }
    }

    pub(super) fn enter_el_final(&mut self, now: f64, out: &mut Vec<Output>) {
        self.set_stage(Stage::ElFinal, now);
        if !self.send_el_ops(ElPhase::Final, out) {
            self.finish_executed(now, out);
        }
    }

    /// The running Action's ELfinal is done: it was executed.
    pub(super) fn finish_executed(&mut self, now: f64, out: &mut Vec<Output>) {
        let Some(r) = self.running.take() else { return };
        self.changed();
        let Some(a) = self.actions.remove(&r.action) else {
            self.want_selection("Action executed");
            return;
        };
        self.executed(a, now, out);
    }

    /// Action `a`, executed and out of the pool: whoever sent it is told, its or-alternatives
    /// leave with it (§5.6), and its Task moves on.
    pub(super) fn executed(&mut self, a: ActionState, now: f64, out: &mut Vec<Output>) {
        if let Some(origin) = &a.info.origin
            && origin.mode != RemoteMode::Unmonitored
        {
            self.send_to_pool(
                Outgoing::Notice {
                    origin: origin.clone(),
                    notice: RemoteNotice::Done,
                },
                out,
            );
        }
        if let Some(order) = a.group.filter(|o| *o != u32::MAX) {
            let alternatives: Vec<ActionId> = self
                .actions
                .group(a.task)
                .filter(|x| x.group == Some(order))
                .map(|x| x.id)
                .collect();
            for alt in alternatives {
                self.drop_action(alt, true, now, out);
            }
        }
        self.after_action_left(&a, now, out);
        self.want_selection("Action executed");
    }

    pub(super) fn reverse_el_start(&mut self, out: &mut Vec<Output>) {
        let Some(r) = &self.running else { return };
        if !r.el_start_done {
            return;
        }
        let id = r.action;
        let Some(task) = self.actions.get(&id).map(|a| a.task) else {
            return;
        };
        let reversed = self.el_start_undone(id, "reversing ELstart of an interrupted Action");
        if !reversed.is_empty() {
            self.emit_el_ops(id, task, ElPhase::Reverse, reversed, out);
        }
    }

    /// The removals that undo Action `id`'s ELstart (its ADDs), saying `why`.
    pub(super) fn el_start_undone(&self, id: ActionId, why: &str) -> Vec<ElOp> {
        let Some(a) = self.actions.get(&id) else {
            return Vec::new();
        };
        self.resolve_el_ops(id, &a.def.el_start)
            .into_iter()
            .filter_map(|op| match op {
                ElOp::Add(add) => Some(ElOp::Remove(ElRemove {
                    task_id: add.task_id,
                    action_id: add.action_id,
                    el_id: add.el_id,
                    comment: Some(why.into()),
                })),
                ElOp::Remove(_) => None,
            })
            .collect()
    }

    /// Interrupts the running Action according to its stage (§5.7.2).
    pub(super) fn abort_running(&mut self, then: AbortThen, now: f64, out: &mut Vec<Output>) {
        let Some(r) = &mut self.running else { return };
        if r.abort.is_some() {
            // Already winding down: the stronger outcome wins.
            let weaker = matches!(r.abort, Some(AbortThen::Requeue | AbortThen::Pause(_)));
            if matches!(then, AbortThen::Remove | AbortThen::Fail)
                || (weaker && matches!(then, AbortThen::Executed))
            {
                r.abort = Some(then);
            }
            return;
        }
        match r.stage {
            Stage::Reserving => {
                // Stage 1: the reservation is simply halted.
                let action = r.action;
                out.push(Output::HaltReservation { action });
                self.finish_abort(then, now, out);
            }
            Stage::ElStart if !r.el_start_done => {
                // Stage 2: ELstart blocks; the abort takes effect when it is done.
                r.abort = Some(then);
            }
            Stage::ElStart => {
                self.reverse_el_start(out);
                self.finish_abort(then, now, out);
            }
            Stage::Plan => match r.run {
                Some(run) => {
                    r.abort = Some(then);
                    out.push(Output::AbortPlan { run });
                }
                None => self.finish_abort(then, now, out),
            },
            Stage::ElFinal => {
                // Stage 3: the effect is already in place; the Action completes.
                if matches!(then, AbortThen::Remove) {
                    r.abort = None;
                }
            }
            Stage::MutualHold => {
                // §5.6.1: a mutual Action needs both Resources at once; once this one is let go
                // (paused, pre-empted, restarted, removed), the remote one may not run without it.
                // Selected again, the origin sends it anew.
                let action = r.action;
                if !matches!(then, AbortThen::Executed) {
                    self.withdraw_remote(action, out);
                }
                self.finish_abort(then, now, out);
            }
        }
        self.changed();
    }

    /// The interrupted Action has wound down: requeue it undone, pause it or drop it.
    pub(super) fn finish_abort(&mut self, then: AbortThen, now: f64, out: &mut Vec<Output>) {
        let Some(r) = self.running.take() else { return };
        self.changed();
        let id = r.action;
        match then {
            AbortThen::Requeue | AbortThen::Pause(_) => {
                let mut tell = None;
                if let Some(a) = self.actions.get_mut(&id) {
                    a.undone += 1;
                    if let AbortThen::Pause(msg) = then {
                        a.paused = Some(msg);
                    }
                    if let Some(origin) = &a.info.origin
                        && origin.mode != RemoteMode::Unmonitored
                    {
                        tell = Some(origin.clone());
                    }
                }
                if let Some(origin) = tell {
                    self.send_to_pool(
                        Outgoing::Notice {
                            origin,
                            notice: RemoteNotice::Interrupted,
                        },
                        out,
                    );
                }
            }
            AbortThen::Remove => self.drop_action(id, true, now, out),
            AbortThen::Fail => self.fail_action(id, true, now, out),
            AbortThen::Executed => self.remote_executed(id, now, out),
        }
        self.want_selection("Action interrupted");
    }

    pub(super) fn pause_running(&mut self, now: f64, out: &mut Vec<Output>) {
        let Some(r) = &mut self.running else { return };
        if r.paused {
            return;
        }
        match r.stage {
            Stage::Reserving => self.abort_running(AbortThen::Requeue, now, out),
            Stage::ElStart => r.paused = true,
            Stage::Plan => {
                r.paused = true;
                if let Some(run) = r.run {
                    out.push(Output::PausePlan { run });
                }
            }
            // Holding for a mutual Action: let go, and the remote Action with it (§5.6.1).
            Stage::MutualHold => self.abort_running(AbortThen::Requeue, now, out),
            Stage::ElFinal => {}
        }
    }

    pub(super) fn resume_running(&mut self, now: f64, out: &mut Vec<Output>) {
        if self.is_paused() {
            return;
        }
        if let Some(r) = &mut self.running
            && r.paused
        {
            r.paused = false;
            match r.stage {
                Stage::ElStart if r.el_start_done => self.enter_plan(now, out),
                Stage::Plan => {
                    if let Some(run) = r.run {
                        out.push(Output::ContinuePlan { run });
                    }
                }
                _ => {}
            }
        }
        self.want_selection("pool resumed");
    }
}
