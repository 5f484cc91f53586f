//! The commands a pool takes (§5.7: adding Tasks and Actions, pausing, removing, a person's ELs,
//! errors ELs raise, what other pools tell): each checked, then carried out; a refused command
//! changes nothing. [`ActionPool::apply`] dispatches, one method per kind of command.

use super::*;

impl ActionPool {
    pub(super) fn apply(
        &mut self,
        cmd: Command,
        now: f64,
        out: &mut Vec<Output>,
    ) -> Result<Vec<u64>, String> {
        if let Command::AddTask {
            priority: Some(p), ..
        }
        | Command::AddAction {
            priority: Some(p), ..
        } = &cmd
            && let Some(why) = tasks::model::priority_problem(*p)
        {
            return reject(why);
        }
        match cmd {
            Command::AddTask {
                file,
                task,
                actions,
                instances,
                priority,
                params,
                targets,
            } => self.add_task(
                file, task, actions, instances, priority, params, targets, now,
            ),
            Command::AddAction {
                file,
                action,
                task,
                join_set,
                priority,
                params,
                event_object,
                location,
                from_task,
            } => {
                let mut action = action;
                if priority.is_some() {
                    action.priority = priority;
                }
                if location.is_some() {
                    action.location = location;
                }
                self.add_action(
                    file,
                    action,
                    task,
                    join_set,
                    params,
                    event_object,
                    from_task,
                    now,
                )
            }
            Command::AddRemoteAction {
                file,
                action,
                origin,
                params,
                event_object,
            } => self.add_remote_action(file, action, origin, params, event_object, now),
            Command::RemoteNotice { origin, notice } => {
                self.on_remote(origin.action, notice, now, out);
                Ok(vec![])
            }
            Command::RemoveRemoteAction { origin } => self.remove_remote_action(&origin, now, out),
            Command::RemoveTask(t) => self.task_command(t, TaskNotice::Removed, now, out),
            Command::PauseTask(t) => self.task_command(t, TaskNotice::Paused, now, out),
            Command::ResumeTask(t) => self.task_command(t, TaskNotice::Resumed, now, out),
            Command::AddEl { task, file, el_id } => self.add_el(task, file, el_id, out),
            Command::RemoveEl { task, el_id } => self.remove_el(task, el_id, out),
            Command::OriginTask { pool, task, notice } => {
                self.origin_task(pool, task, notice, now, out)
            }
            Command::RemoveAction(a) => {
                if !self.actions.contains_key(&a) {
                    return reject(format!("no Action {a} in this pool"));
                }
                self.remove_action(a, true, now, out);
                Ok(vec![a])
            }
            Command::RestartAction(a) => self.restart_action(a, now, out),
            Command::ActionError {
                action,
                serious,
                message,
            } => self.action_error(action, serious, message, now, out),
            Command::PausePool => self.hold(false, true, now, out),
            Command::PauseRobot => self.hold(true, true, now, out),
            Command::ResumePool => self.hold(false, false, now, out),
            Command::ResumeRobot => self.hold(true, false, now, out),
            Command::Ping => Ok(vec![]),
        }
    }

    /// The pool (`robot`: the whole robot) paused or resumed: the running Action with it.
    fn hold(
        &mut self,
        robot: bool,
        pause: bool,
        now: f64,
        out: &mut Vec<Output>,
    ) -> Result<Vec<u64>, String> {
        if robot {
            self.robot_paused = pause;
        } else {
            self.user_paused = pause;
        }
        if pause {
            self.pause_running(now, out);
        } else {
            self.resume_running(now, out);
        }
        Ok(vec![])
    }

    /// §5.7.1: an Action into Task `task` (joining its current set with `join_set`), or into a
    /// placeholder Task of its own; one an EL of another pool's Task added follows that Task.
    #[allow(clippy::too_many_arguments)]
    fn add_action(
        &mut self,
        file: String,
        action: Action,
        task: Option<TaskId>,
        join_set: bool,
        params: Vec<(String, String)>,
        event_object: Option<u64>,
        from_task: Option<(String, TaskId)>,
        now: f64,
    ) -> Result<Vec<u64>, String> {
        let task_id = match task {
            Some(t) if self.tasks.contains_key(&t) => t,
            Some(t) => return reject(format!("no Task {t} in this pool")),
            None => {
                let id = self.placeholder_task(&file, &action);
                if let (Some(from), Some(t)) = (from_task, self.tasks.get_mut(&id)) {
                    // §5.7.2: added while its Task is paused, it waits paused too.
                    t.paused = self.paused_origins.contains(&from);
                    t.origin = Some(from);
                }
                id
            }
        };
        let group = if join_set || task.is_none() {
            Some(u32::MAX)
        } else {
            None
        };
        let id = match self.insert_action(
            task_id,
            file,
            action,
            group,
            params,
            event_object,
            None,
            now,
        ) {
            Ok(id) => id,
            Err(e) => {
                // A refused command changes nothing: not even a placeholder is left.
                if task.is_none() {
                    self.tasks.remove(&task_id);
                    self.next_task = task_id;
                }
                return Err(e);
            }
        };
        self.want_selection("Action added");
        Ok(vec![id, task_id])
    }

    /// §5.6.1: a remote Action another pool sent, in a placeholder Task of its own.
    fn add_remote_action(
        &mut self,
        file: String,
        action: Action,
        origin: Origin,
        params: Vec<(String, String)>,
        event_object: Option<u64>,
        now: f64,
    ) -> Result<Vec<u64>, String> {
        let task_id = self.placeholder_task(&file, &action);
        let id = match self.insert_action(
            task_id,
            file,
            action,
            Some(u32::MAX),
            params,
            event_object,
            Some(origin),
            now,
        ) {
            Ok(id) => id,
            Err(e) => {
                self.tasks.remove(&task_id);
                self.next_task = task_id;
                return Err(e);
            }
        };
        self.want_selection("remote Action added");
        Ok(vec![id, task_id])
    }

    /// §5.6.1: the origin removed the remote Action it sent here.
    fn remove_remote_action(
        &mut self,
        origin: &Origin,
        now: f64,
        out: &mut Vec<Output>,
    ) -> Result<Vec<u64>, String> {
        let ids: Vec<ActionId> = self
            .actions
            .values()
            .filter(|a| a.info.origin.as_ref() == Some(origin))
            .map(|a| a.id)
            .collect();
        for id in &ids {
            self.remove_action(*id, false, now, out);
        }
        Ok(ids)
    }

    /// §5.7.2, §5.7.3: Task `t` paused, resumed or removed (`what`); the other pools are told.
    fn task_command(
        &mut self,
        t: TaskId,
        what: TaskNotice,
        now: f64,
        out: &mut Vec<Output>,
    ) -> Result<Vec<u64>, String> {
        if !self.tasks.contains_key(&t) {
            return reject(format!("no Task {t} in this pool"));
        }
        match what {
            TaskNotice::Removed => self.remove_task(t, TaskOutcome::Removed, now, out),
            TaskNotice::Paused => self.pause_task(t, now, out),
            TaskNotice::Resumed => self.resume_task(t),
        }
        self.tell_other_pools(t, what, out);
        Ok(vec![t])
    }

    /// §5.3, Fig. 6.12: a person starts EL `file` on Task `task`, independent of its Actions.
    fn add_el(
        &mut self,
        task: TaskId,
        file: String,
        el_id: u64,
        out: &mut Vec<Output>,
    ) -> Result<Vec<u64>, String> {
        if !self.tasks.contains_key(&task) {
            return reject(format!("no Task {task} in this pool"));
        }
        if el_id == 0 {
            return reject("an EL a person adds needs an id other than 0");
        }
        if self.wanted_els.keys().any(|k| k.0 == task && k.2 == el_id) {
            return reject(format!("Task {task} already has an EL {el_id}"));
        }
        let op = ElOp::Add(tasks::model::ElAdd {
            task_id: Some(task),
            action_id: Some(0),
            el_id: Some(el_id),
            comment: None,
            source: ElSource::File(file),
        });
        self.emit_el_ops(0, task, ElPhase::Command, vec![op], out);
        Ok(vec![task, el_id])
    }

    /// A person stops EL `el_id` of Task `task`.
    fn remove_el(
        &mut self,
        task: TaskId,
        el_id: u64,
        out: &mut Vec<Output>,
    ) -> Result<Vec<u64>, String> {
        if !self.wanted_els.keys().any(|k| k.0 == task && k.2 == el_id) {
            return reject(format!("Task {task} has no EL {el_id} running"));
        }
        let op = ElOp::Remove(ElRemove {
            task_id: Some(task),
            action_id: None,
            el_id: Some(el_id),
            comment: None,
        });
        self.emit_el_ops(0, task, ElPhase::Command, vec![op], out);
        Ok(vec![task, el_id])
    }

    /// §5.7.2: Task `task` of pool `pool` was paused, resumed or removed; the placeholders of
    /// the Actions its ELs added here follow it, and one added later starts paused.
    fn origin_task(
        &mut self,
        pool: String,
        task: TaskId,
        notice: TaskNotice,
        now: f64,
        out: &mut Vec<Output>,
    ) -> Result<Vec<u64>, String> {
        let key = (pool, task);
        match notice {
            TaskNotice::Paused => {
                self.paused_origins.insert(key.clone());
                self.paused_origins_changed = true;
            }
            TaskNotice::Resumed | TaskNotice::Removed => {
                self.paused_origins.remove(&key);
                self.paused_origins_changed = true;
            }
        }
        self.changed();
        let followers: Vec<TaskId> = self
            .tasks
            .values()
            .filter(|t| t.origin.as_ref() == Some(&key))
            .map(|t| t.id)
            .collect();
        for t in &followers {
            match notice {
                TaskNotice::Paused => self.pause_task(*t, now, out),
                TaskNotice::Resumed => self.resume_task(*t),
                TaskNotice::Removed => self.remove_task(*t, TaskOutcome::Removed, now, out),
            }
        }
        Ok(followers)
    }

    /// §5.3 `restartAction`: the Action is resumed if paused, and undone and selected again if
    /// it runs.
    fn restart_action(
        &mut self,
        a: ActionId,
        now: f64,
        out: &mut Vec<Output>,
    ) -> Result<Vec<u64>, String> {
        let Some(action) = self.actions.get_mut(&a) else {
            return reject(format!("no Action {a} in this pool"));
        };
        action.paused = None;
        if self.running.as_ref().is_some_and(|r| r.action == a) {
            self.abort_running(AbortThen::Requeue, now, out);
        } else {
            self.want_selection("Action restarted");
        }
        Ok(vec![a])
    }

    /// §5.7.4: an error an EL raised for Action `action`.
    fn action_error(
        &mut self,
        action: ActionId,
        serious: bool,
        message: String,
        now: f64,
        out: &mut Vec<Output>,
    ) -> Result<Vec<u64>, String> {
        if !self.actions.contains_key(&action) {
            return reject(format!("no Action {action} in this pool"));
        }
        out.push(Output::Log(format!(
            "Action {action}: {} error raised by an EL: {message}",
            if serious { "serious" } else { "recoverable" }
        )));
        let then = if serious {
            AbortThen::Fail
        } else {
            AbortThen::Pause(message)
        };
        if self.running.as_ref().is_some_and(|r| r.action == action) {
            self.abort_running(then, now, out);
        } else if let AbortThen::Pause(message) = then {
            if let Some(a) = self.actions.get_mut(&action) {
                a.paused = Some(message);
            }
            self.changed();
        } else {
            self.fail_action(action, true, now, out);
            self.want_selection("Action failed");
        }
        Ok(vec![action])
    }
}
