//! Remote Actions (§5.6.1) and what the pools tell each other: messages kept in the outbox until
//! the other pool answers, the notices about a remote Action's start, interruption, end and
//! removal, and the pauses of Tasks whose ELs added Actions elsewhere (§5.7.2).

use super::*;

impl ActionPool {
    /// Sends a message to another pool; it is kept (and written to disk) until answered.
    pub(super) fn send_to_pool(&mut self, msg: Outgoing, out: &mut Vec<Output>) {
        let id = self.ids.next_id();
        out.push(match &msg {
            Outgoing::AddRemote {
                pool,
                file,
                origin,
                params,
                event_object,
            } => Output::SendRemote {
                id,
                pool: pool.clone(),
                file: file.clone(),
                origin: origin.clone(),
                params: params.clone(),
                event_object: *event_object,
            },
            Outgoing::RemoveRemote { pool, origin } => Output::RemoveRemote {
                id,
                pool: pool.clone(),
                origin: origin.clone(),
            },
            Outgoing::Notice { origin, notice } => Output::NotifyOrigin {
                id,
                origin: origin.clone(),
                notice: *notice,
            },
            Outgoing::TaskNotice { pool, task, notice } => Output::TellPool {
                id,
                pool: pool.clone(),
                task: *task,
                notice: *notice,
            },
        });
        self.outbox.insert(id, msg);
        self.changed();
    }

    /// The other pool answered message `id`. A refused remote Action fails the Action that sent
    /// it (§5.7.4, unrecoverable: the other pool cannot take it).
    pub(super) fn on_delivered(
        &mut self,
        id: u64,
        result: Result<(), String>,
        now: f64,
        out: &mut Vec<Output>,
    ) {
        let Some(msg) = self.outbox.remove(&id) else {
            return;
        };
        self.changed();
        let (Outgoing::AddRemote { origin, pool, .. }, Err(why)) = (msg, result) else {
            return;
        };
        out.push(Output::Log(format!(
            "the {pool} pool refused the remote Action of Action {}: {why}",
            origin.action
        )));
        let action = origin.action;
        if self.running.as_ref().is_some_and(|r| r.action == action) {
            if let Some(a) = self.actions.get_mut(&action) {
                a.remote_sent = false;
            }
            self.finish_abort(AbortThen::Fail, now, out);
        } else if self.actions.get(&action).is_some_and(|a| a.remote_sent) {
            if let Some(a) = self.actions.get_mut(&action) {
                a.remote_sent = false;
            }
            self.fail_action(action, false, now, out);
            self.want_selection("remote Action refused");
        }
    }

    /// The other pools hear what happened to Task `task`, for the Actions its ELs added there.
    pub(super) fn tell_other_pools(
        &mut self,
        task: TaskId,
        notice: TaskNotice,
        out: &mut Vec<Output>,
    ) {
        for pool in self.config.other_pools.clone() {
            self.send_to_pool(Outgoing::TaskNotice { pool, task, notice }, out);
        }
    }

    /// The remote Action that Action `id` sent ran while `id` is not running here (a monitored
    /// placeholder; a mutual origin interrupted meanwhile): `id` is executed too (§5.6.1, Table
    /// 5.1). Its ELfinal is carried out without waiting for it, as the Resource is not held.
    pub(super) fn remote_executed(&mut self, id: ActionId, now: f64, out: &mut Vec<Output>) {
        let Some(a) = self.actions.get(&id) else {
            return;
        };
        if !a.def.el_final.is_empty() {
            let ops = self.resolve_el_ops(id, &a.def.el_final);
            let task = a.task;
            self.emit_el_ops(id, task, ElPhase::Final, ops, out);
        }
        let Some(mut a) = self.actions.remove(&id) else {
            return;
        };
        a.remote_sent = false;
        self.changed();
        self.executed(a, now, out);
    }

    /// Removes the monitored or mutual remote Action that Action `id` sent from the other pool.
    pub(super) fn withdraw_remote(&mut self, id: ActionId, out: &mut Vec<Output>) {
        let Some(a) = self.actions.get_mut(&id) else {
            return;
        };
        let Some(remote) = a.def.remote.clone() else {
            return;
        };
        if !a.remote_sent || remote.mode == RemoteMode::Unmonitored {
            return;
        }
        a.remote_sent = false;
        let origin = Origin {
            pool: self.config.resource.clone(),
            task: a.task,
            action: a.id,
            mode: remote.mode,
        };
        self.changed();
        self.send_to_pool(
            Outgoing::RemoveRemote {
                pool: remote.pool,
                origin,
            },
            out,
        );
    }

    pub(super) fn on_remote(
        &mut self,
        action: ActionId,
        notice: RemoteNotice,
        now: f64,
        out: &mut Vec<Output>,
    ) {
        let Some(a) = self.actions.get(&action) else {
            return;
        };
        let Some(remote) = a.def.remote.clone() else {
            return;
        };
        let sent = a.remote_sent;
        let stage = self
            .running
            .as_ref()
            .filter(|r| r.action == action)
            .map(|r| r.stage);
        match (remote.mode, notice) {
            (_, RemoteNotice::Started) => {}
            (RemoteMode::Monitored, RemoteNotice::Done) => {
                // The remote Action ran: the placeholder is executed, its ELfinal included.
                self.remote_executed(action, now, out);
                self.want_selection("monitored remote Action done");
            }
            (RemoteMode::Mutual, RemoteNotice::Done) if !sent => {
                // Withdrawn since (the origin was let go): the origin sends it again when it holds.
                self.status_changed = true;
                return;
            }
            (RemoteMode::Mutual, RemoteNotice::Done) => match stage {
                Some(Stage::MutualHold) => {
                    if let Some(x) = self.actions.get_mut(&action) {
                        x.remote_sent = false;
                    }
                    self.enter_el_final(now, out);
                }
                // Selected again after an interruption, on its way back to holding.
                Some(_) => self.abort_running(AbortThen::Executed, now, out),
                None => {
                    self.remote_executed(action, now, out);
                    self.want_selection("mutual remote Action done");
                }
            },
            (RemoteMode::Mutual, RemoteNotice::Interrupted) if stage == Some(Stage::MutualHold) => {
                // §5.6.1: an interrupted mutual Action restarts its origin; the remote one stays
                // in its pool, treated like any other Action there.
                self.finish_abort(AbortThen::Requeue, now, out);
            }
            (_, RemoteNotice::Removed) => {
                if let Some(x) = self.actions.get_mut(&action) {
                    x.remote_sent = false;
                }
                self.remove_action(action, false, now, out);
            }
            _ => {}
        }
        self.status_changed = true;
    }
}
