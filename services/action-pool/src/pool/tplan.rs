//! Tasks and their tPlan sets (§5.6, §5.7.1–5.7.3): adding a Task or a lone Action, the next set
//! once a set is done (or-groups: one of each), the end of episodic, permanent and periodic Tasks,
//! pausing and removal.

use super::*;

impl ActionPool {
    #[allow(clippy::too_many_arguments)]
    pub(super) fn add_task(
        &mut self,
        _file: String,
        task: Task,
        actions: BTreeMap<String, Action>,
        instances: u32,
        priority: Option<f64>,
        params: Vec<(String, String)>,
        targets: Vec<(String, u64)>,
        now: f64,
    ) -> Result<Vec<u64>, String> {
        // Every check first: a refused command changes nothing.
        let mut resolved = BTreeMap::new();
        for t in &task.targets {
            if let (Some(name), Some(id)) = (&t.name, t.id) {
                resolved.insert(name.clone(), id);
            }
        }
        for (name, id) in &targets {
            if !task
                .targets
                .iter()
                .any(|t| t.name.as_deref() == Some(name.as_str()))
            {
                return reject(format!("Task `{}` has no Target `{name}`", task.name));
            }
            resolved.insert(name.clone(), *id);
        }
        for t in &task.targets {
            if t.id.is_none()
                && let Some(name) = &t.name
                && !resolved.contains_key(name)
            {
                return reject(format!(
                    "Target `{name}` of Task `{}` needs an object id (--target {name}=ID)",
                    task.name
                ));
            }
        }
        for e in &task.entries {
            if let Some(f) = &e.filename
                && !actions.contains_key(f)
            {
                return reject(format!(
                    "Action file `{f}` of Task `{}` was not loaded",
                    task.name
                ));
            }
        }
        if task.tplan().sets.is_empty() {
            return reject(format!("Task `{}` has no Action to run", task.name));
        }
        for def in actions.values() {
            self.places_of(def)?;
        }
        let mut ids = Vec::new();
        let shared = std::sync::Arc::new(actions);
        for _ in 0..instances.max(1) {
            let id = self.next_task;
            self.next_task += 1;
            let mut def = task.clone();
            def.id = Some(id);
            self.tasks.insert(
                id,
                TaskState {
                    id,
                    priority: priority.unwrap_or(def.priority),
                    def,
                    actions: shared.clone(),
                    focus_raised: false,
                    set: 0,
                    paused: false,
                    finished_sets: false,
                    params: params.clone(),
                    targets: resolved.clone(),
                    placeholder: false,
                    origin: None,
                    failed: 0,
                    definitions_xml: TextCache::default(),
                },
            );
            self.add_set(id, now);
            ids.push(id);
        }
        self.want_selection("Task added");
        Ok(ids)
    }

    /// A Task holding a lone Action, so it is listed and ELs can refer back to it (§5.7.1).
    pub(super) fn placeholder_task(&mut self, file: &str, action: &Action) -> TaskId {
        let id = self.next_task;
        self.next_task += 1;
        let def = Task {
            name: if action.name.is_empty() {
                file.to_string()
            } else {
                action.name.clone()
            },
            id: Some(id),
            priority: action.priority.unwrap_or(0.0),
            permanent: false,
            replay: false,
            description: Some("placeholder Task of a lone Action".into()),
            targets: vec![],
            entries: vec![TaskEntry {
                filename: Some(file.to_string()),
                order: 0,
                wall: false,
                last: true,
                parameters: vec![],
            }],
        };
        let mut actions = BTreeMap::new();
        actions.insert(file.to_string(), action.clone());
        self.tasks.insert(
            id,
            TaskState {
                id,
                priority: def.priority,
                def,
                actions: std::sync::Arc::new(actions),
                focus_raised: false,
                // Its one set is filled by the Action being added, not from the tPlan.
                set: 0,
                paused: false,
                finished_sets: false,
                params: vec![],
                targets: BTreeMap::new(),
                placeholder: true,
                origin: None,
                failed: 0,
                definitions_xml: TextCache::default(),
            },
        );
        id
    }

    /// Adds the Actions of the Task's current set (§5.6: all of one set at the same time).
    pub(super) fn add_set(&mut self, task: TaskId, now: f64) {
        let Some(t) = self.tasks.get(&task) else {
            return;
        };
        let plan = t.def.tplan();
        let Some(set) = plan.sets.get(t.set) else {
            return;
        };
        let mut adds = Vec::new();
        for group in &set.groups {
            for &i in &group.entries {
                let entry = &t.def.entries[i];
                let Some(file) = &entry.filename else {
                    continue;
                };
                let Some(def) = t.actions.get(file) else {
                    continue;
                };
                let params = entry
                    .parameters
                    .iter()
                    .map(|p| (p.name.clone(), p.value.clone()))
                    .collect();
                adds.push((file.clone(), def.clone(), group.order, params));
            }
        }
        for (file, def, order, params) in adds {
            // Cannot fail for tPlan Actions: their Task exists.
            let _ = self.insert_action(task, file, def, Some(order), params, None, None, now);
        }
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn insert_action(
        &mut self,
        task: TaskId,
        file: String,
        def: Action,
        group: Option<u32>,
        params: Vec<(String, String)>,
        event_object: Option<u64>,
        origin: Option<Origin>,
        now: f64,
    ) -> Result<ActionId, String> {
        let mut def = def;
        self.settle_place(&mut def)?;
        let target = self.resolve_target(task, &def, event_object)?;
        let id = self.next_action;
        self.next_action += 1;
        def.id = Some(id);
        def.task_id = Some(task);
        let kind = self.kind(&file, &def);
        let (placeholder_def, monitored_remote) = ActionState::flags_of(&def);
        self.actions.insert(
            id,
            ActionState {
                id,
                task,
                info: Box::new(ActionInfo {
                    file,
                    params,
                    event_object,
                    origin,
                    definition_xml: TextCache::default(),
                }),
                def: std::sync::Arc::new(def),
                placeholder_def,
                monitored_remote,
                group,
                added_at: now,
                paused: None,
                target,
                remote_sent: false,
                undone: 0,
                kind,
                inherited_p: 0.0,
                task_paused: false,
            },
        );
        self.refresh_action_cache(id);
        if placeholder_def
            && self
                .actions
                .get(&id)
                .is_some_and(|a| !a.def.el_start.is_empty())
        {
            self.placeholder_els.push(id);
        }
        Ok(id)
    }

    /// The world's places an Action's `place` names (§7.2.1), or why it names none the pool
    /// knows. An Action without `place`, or with a `location` already, needs none.
    pub(super) fn places_of(&self, def: &Action) -> Result<Vec<(String, [f64; 3])>, String> {
        let Some(names) = def.place.as_ref().filter(|_| def.location.is_none()) else {
            return Ok(Vec::new());
        };
        let known = &self.config.places;
        if known.is_empty() {
            return reject(format!(
                "Action `{}` reserves at a place, but this pool knows no places (start it with \
                 --world)",
                def.name
            ));
        }
        if names.len() == 1 && names[0] == Action::ANY_PLACE {
            return Ok(known.clone());
        }
        names
            .iter()
            .map(|n| {
                known.iter().find(|(k, _)| k == n).cloned().ok_or_else(|| {
                    let all: Vec<&str> = known.iter().map(|(k, _)| k.as_str()).collect();
                    format!(
                        "Action `{}`: the world has no place `{n}` (its places: {})",
                        def.name,
                        all.join(", ")
                    )
                })
            })
            .collect()
    }

    /// §7.2.1: "the Random goto Action selects one of ten predefined free locations … and
    /// considers that to be the target location". The Action entering the pool settles on one of
    /// the places it names, at random, and keeps it: its `place` is that one name from now on and
    /// its `location` that place's pose (so the state file and a restart keep the choice).
    fn settle_place(&mut self, def: &mut Action) -> Result<(), String> {
        let choices = self.places_of(def)?;
        if choices.is_empty() {
            return Ok(());
        }
        let (name, pose) = choices[self.place_rng.below(choices.len())].clone();
        def.place = Some(vec![name]);
        def.location = Some(pose.to_vec());
        Ok(())
    }

    pub(super) fn resolve_target(
        &self,
        task: TaskId,
        def: &Action,
        event_object: Option<u64>,
    ) -> Result<Target, String> {
        let object = match &def.object {
            None => None,
            Some(ObjectRef::Id(id)) => Some(*id),
            Some(ObjectRef::Target(name)) if name == EVENT_TARGET => match event_object {
                Some(o) => Some(o),
                None => {
                    return reject(format!(
                        "Action `{}` reserves at the object of an event, but none was given",
                        def.name
                    ));
                }
            },
            Some(ObjectRef::Target(name)) => {
                match self.tasks.get(&task).and_then(|t| t.targets.get(name)) {
                    Some(id) => Some(*id),
                    None => {
                        return reject(format!(
                            "Action `{}` reserves at Target `{name}`, which its Task does not give",
                            def.name
                        ));
                    }
                }
            }
        };
        Ok(Target {
            object,
            location: def.location.as_deref().map(first3),
            sigma: def.sigma.as_deref().map(first3),
        })
    }

    /// Removes an Action; when it is running, it is aborted first (its aPlan winds down).
    /// `notify_remote`: tell the origin of a remote Action that it was removed here.
    pub(super) fn remove_action(
        &mut self,
        id: ActionId,
        notify_remote: bool,
        now: f64,
        out: &mut Vec<Output>,
    ) {
        if self.running.as_ref().is_some_and(|r| r.action == id) {
            if let Some(a) = self.actions.get_mut(&id)
                && !notify_remote
            {
                a.info.origin = None;
            }
            self.abort_running(AbortThen::Remove, now, out);
            return;
        }
        self.drop_action(id, notify_remote, now, out);
        self.want_selection("Action removed");
    }

    /// Takes an Action out of the pool and keeps its Task's sets moving.
    pub(super) fn drop_action(
        &mut self,
        id: ActionId,
        notify_remote: bool,
        now: f64,
        out: &mut Vec<Output>,
    ) {
        // §5.6.1: removing a monitored placeholder or a mutual origin removes the remote Action.
        self.withdraw_remote(id, out);
        let Some(a) = self.actions.remove(&id) else {
            return;
        };
        self.changed();
        if notify_remote {
            self.tell_origin_removed(&a, out);
        }
        self.after_action_left(&a, now, out);
    }

    /// Action `id` failed for good (§5.7.4): it leaves the pool, counted against its Task.
    pub(super) fn fail_action(
        &mut self,
        id: ActionId,
        notify_remote: bool,
        now: f64,
        out: &mut Vec<Output>,
    ) {
        if let Some(t) = self
            .actions
            .get(&id)
            .map(|a| a.task)
            .and_then(|t| self.tasks.get_mut(&t))
        {
            t.failed += 1;
        }
        self.drop_action(id, notify_remote, now, out);
    }

    /// A remote Action that leaves this pool: the pool it came from is told it was removed.
    fn tell_origin_removed(&mut self, a: &ActionState, out: &mut Vec<Output>) {
        if let Some(origin) = &a.info.origin {
            self.send_to_pool(
                Outgoing::Notice {
                    origin: origin.clone(),
                    notice: RemoteNotice::Removed,
                },
                out,
            );
        }
    }

    /// Moves the Task on once an Action of its current set is executed or removed.
    pub(super) fn after_action_left(&mut self, a: &ActionState, now: f64, out: &mut Vec<Output>) {
        let task = a.task;
        let Some(t) = self.tasks.get(&task) else {
            return;
        };
        let set_pending = self.actions.group(task).any(|x| x.group.is_some());
        if set_pending || (a.group.is_none() && !t.placeholder) {
            return;
        }
        self.advance_task(task, now, out);
    }

    pub(super) fn advance_task(&mut self, task: TaskId, now: f64, out: &mut Vec<Output>) {
        let Some(t) = self.tasks.get_mut(&task) else {
            return;
        };
        if t.finished_sets {
            return;
        }
        let sets = if t.placeholder {
            1
        } else {
            t.def.tplan().sets.len()
        };
        if t.set + 1 < sets {
            t.set += 1;
            self.add_set(task, now);
            self.want_selection("next set of a Task");
            return;
        }
        // The last set is done (§5.6): episodic ends, permanent stays, replayed starts over.
        if t.def.replay {
            t.set = 0;
            // §5.2: the focus was on this round; the next one earns it again when it executes.
            if t.focus_raised {
                t.focus_raised = false;
                t.priority -= self.config.focus_raise;
            }
            self.refresh_task_cache(task);
            self.add_set(task, now);
            self.want_selection("Task replayed");
        } else if t.def.permanent {
            t.finished_sets = true;
        } else {
            let failed = t.failed;
            self.end_task(task, TaskOutcome::Completed { failed }, out);
        }
    }

    pub(super) fn end_task(&mut self, task: TaskId, outcome: TaskOutcome, out: &mut Vec<Output>) {
        let loose: Vec<ActionId> = self.actions.group(task).map(|a| a.id).collect();
        for id in loose {
            if let Some(a) = self.actions.remove(&id)
                && let Some(origin) = &a.info.origin
            {
                self.send_to_pool(
                    Outgoing::Notice {
                        origin: origin.clone(),
                        notice: RemoteNotice::Removed,
                    },
                    out,
                );
            }
        }
        if self.tasks.remove(&task).is_some() {
            self.wanted_els.retain(|k, _| k.0 != task);
            out.push(Output::StopTaskEls { task });
            out.push(Output::TaskEnded { task, outcome });
            self.push_ended(task, outcome);
            self.changed();
        }
    }

    /// §5.7.2: a paused Task's Actions are left out of selection; its running one is aborted
    /// and put back undone. Its ELs go on (the world does not pause).
    pub(super) fn pause_task(&mut self, t: TaskId, now: f64, out: &mut Vec<Output>) {
        let Some(task) = self.tasks.get_mut(&t) else {
            return;
        };
        task.paused = true;
        self.refresh_task_cache(t);
        self.changed();
        if let Some(r) = &self.running
            && self.actions.get(&r.action).is_some_and(|a| a.task == t)
        {
            self.abort_running(AbortThen::Requeue, now, out);
        }
    }

    pub(super) fn resume_task(&mut self, t: TaskId) {
        let Some(task) = self.tasks.get_mut(&t) else {
            return;
        };
        task.paused = false;
        self.actions.update_group(t, |_| true, |a| a.paused = None);
        self.refresh_task_cache(t);
        self.changed();
        self.want_selection("Task resumed");
    }

    pub(super) fn remove_task(
        &mut self,
        task: TaskId,
        outcome: TaskOutcome,
        now: f64,
        out: &mut Vec<Output>,
    ) {
        let running_here = self
            .running
            .as_ref()
            .and_then(|r| self.actions.get(&r.action))
            .is_some_and(|a| a.task == task);
        let ids: Vec<ActionId> = self.actions.group(task).map(|a| a.id).collect();
        // Remote Actions tied to the removed ones go too.
        for id in &ids {
            if self.running.as_ref().is_some_and(|r| r.action == *id) {
                continue;
            }
            self.withdraw_remote(*id, out);
            if let Some(a) = self.actions.remove(id) {
                self.tell_origin_removed(&a, out);
            }
        }
        if running_here {
            self.abort_running(AbortThen::Remove, now, out);
        }
        self.end_task(task, outcome, out);
        self.want_selection("Task removed");
    }

    // ------------------------------------------------------------------------------ selection
}
