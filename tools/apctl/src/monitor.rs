//! `apctl monitor`: the robot live in a terminal — what the thesis's three GUIs showed (Figs.
//! 6.10–6.12): each pool's Actions with the terms of eq. 5.1 from its latest selection and the
//! running one marked, each pool's Tasks with their state, the ELs with the Task and Action that
//! own them, and the robot's pose. Keys: Tab / ←→ choose a pool, ↑↓ an Action; `p` pauses and `r`
//! resumes the chosen Action's Task, `x` removes the Action, `X` its Task, `P` / `R` pause and
//! resume the pool, `:` opens a command line (what the GUIs' buttons did: add a Task from the
//! library, remove one, add or remove an EL; see [`COMMANDS`]), `q` quits.
//!
//! It waits in an iceoryx2 WaitSet on the pools' and the event-listener's notifications, waking
//! at least every 200 ms for the keyboard. `--once` prints one frame as text and exits (for
//! scripts, and for the tests).

use std::time::Duration;

use iceoryx2::prelude::*;
use ipc_types::Resource;
use ipc_types::base::BaseState;
use ipc_types::listing::{ElListing, PoolListing};
use ipc_types::pool::{PoolCommand, PoolCommandKind, PoolListingHeader, PoolStatus};
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Modifier, Style};
use ratatui::text::Line;
use ratatui::widgets::{Block, Paragraph, Row, Table};
use runtime::channel::{Ipc, Receiver, SliceReceiver};

use crate::connect::{Robot, RobotArgs};

/// What the monitor shows.
#[derive(Debug, Clone, Default)]
pub struct View {
    pub robot: String,
    pub pose: Option<BaseState>,
    /// An arm's state, on a robot that has one.
    pub arm: Option<ipc_types::arm::ArmState>,
    pub pools: Vec<(Resource, Option<PoolListing>)>,
    pub els: Option<ElListing>,
    /// The chosen pool and Action row.
    pub pool: usize,
    pub row: usize,
    /// The last key's outcome.
    pub message: String,
    /// The command line being typed after `:`.
    pub input: Option<String>,
}

/// The monitor's command line; `POOL` (one of the robot's, e.g. base, ptu) defaults to the
/// chosen pool.
pub const COMMANDS: &str = "task add FILE [POOL] · task rm ID [POOL] · action add FILE [POOL] · \
el add FILE TASK [EL_ID] [POOL] · el rm TASK EL_ID [POOL]";

/// A command line as the pool command it sends, to which pool, and what it is called.
pub fn parse_command(line: &str, view: &View) -> Result<(Resource, PoolCommand, String), String> {
    let words: Vec<&str> = line.split_whitespace().collect();
    let chosen = (view.pools.get(view.pool).or(view.pools.first()))
        .map(|p| p.0)
        .ok_or("the robot has no pools")?;
    // A trailing pool name, if any, and the words before it.
    let (words, pool) = match words.split_last() {
        Some((last, rest)) => match view.pools.iter().find(|p| p.0.as_str() == *last) {
            Some(&(r, _)) if rest.len() >= 2 => (rest.to_vec(), r),
            _ => (words.clone(), chosen),
        },
        None => (words.clone(), chosen),
    };
    let id = |w: &str, what: &str| -> Result<u64, String> {
        w.parse()
            .map_err(|_| format!("{what} must be a number, not `{w}`"))
    };
    let usage = || format!("commands: {COMMANDS}");
    let p = pool.as_str();
    let cmd = |kind| PoolCommand {
        kind,
        instances: 1,
        ..Default::default()
    };
    match words.as_slice() {
        ["task", "add", file] => Ok((
            pool,
            PoolCommand {
                file: (*file).into(),
                ..cmd(PoolCommandKind::AddTask.into())
            },
            format!("add Task {file} to the {p} pool"),
        )),
        ["task", "rm" | "remove", t] => Ok((
            pool,
            PoolCommand {
                task_id: id(t, "a Task id")?,
                ..cmd(PoolCommandKind::RemoveTask.into())
            },
            format!("remove Task {t} of the {p} pool"),
        )),
        ["action", "add", file] => Ok((
            pool,
            PoolCommand {
                file: (*file).into(),
                ..cmd(PoolCommandKind::AddAction.into())
            },
            format!("add Action {file} to the {p} pool"),
        )),
        ["el", "add", file, t, rest @ ..] if rest.len() <= 1 => {
            let task = id(t, "a Task id")?;
            let el = match rest.first() {
                Some(e) => id(e, "an EL id")?,
                None => crate::el::next_el_id(view.els.as_ref(), pool, task),
            };
            Ok((
                pool,
                crate::el::add_command(file, task, el),
                format!("add EL {el} ({file}) to Task {task} of the {p} pool"),
            ))
        }
        ["el", "rm" | "remove", t, e] => {
            let (task, el) = (id(t, "a Task id")?, id(e, "an EL id")?);
            Ok((
                pool,
                crate::el::remove_command(task, el),
                format!("remove EL {el} of Task {task} of the {p} pool"),
            ))
        }
        [] => Err(usage()),
        _ => Err(format!("`{line}`? {}", usage())),
    }
}

/// Runs a command line; what happened, for the message line.
pub fn run_command(robot: &Robot, view: &View, line: &str) -> String {
    match parse_command(line, view) {
        Err(e) => e,
        Ok((pool, cmd, what)) => match crate::command::send(robot, pool, cmd) {
            Ok(r) if r.status == ipc_types::ReplyStatus::Ok => {
                let ids: Vec<String> = r.task_ids.iter().map(u64::to_string).collect();
                format!("{what}: done ({})", ids.join(", "))
            }
            Ok(r) => format!("{what}: refused: {}", r.message.as_str()),
            Err(e) => format!("{what}: {e:#}"),
        },
    }
}

impl View {
    /// The chosen Action: its pool, id and Task.
    fn chosen(&self) -> Option<(Resource, u64, u64)> {
        let (r, listing) = self.pools.get(self.pool)?;
        let a = listing.as_ref()?.actions.get(self.row)?;
        Some((*r, a.id, a.task))
    }
}

fn f(v: f64) -> String {
    format!("{v:.2}")
}

/// One pool's block: its Actions with eq. 5.1's terms, its Tasks.
fn draw_pool(frame: &mut Frame, area: Rect, view: &View, k: usize) {
    let (r, listing) = &view.pools[k];
    let chosen = k == view.pool;
    let title = match listing {
        Some(l) => format!(
            " {} pool — {}, t_ave {:.1} s, {} selection(s) ",
            r.as_str(),
            l.state,
            l.t_ave_s,
            l.selections
        ),
        None => format!(" {} pool — no listing (not running?) ", r.as_str()),
    };
    let block = Block::bordered().title(title).border_style(if chosen {
        Style::default().add_modifier(Modifier::BOLD)
    } else {
        Style::default()
    });
    let Some(l) = listing else {
        frame.render_widget(block, area);
        return;
    };
    let inner = block.inner(area);
    frame.render_widget(block, area);
    let [actions_area, tasks_area] =
        Layout::horizontal([Constraint::Percentage(68), Constraint::Percentage(32)]).areas(inner);
    let selected = chosen.then_some(view.row);
    frame.render_widget(actions_table(l, selected), actions_area);
    frame.render_widget(tasks_table(l), tasks_area);
}

/// A pool's Actions with the terms of eq. 5.1 from its latest selection; `selected`: the row
/// the cursor is on, in the chosen pool.
fn actions_table(l: &PoolListing, selected: Option<usize>) -> Table<'static> {
    // λ terms from the latest selection's candidates.
    let latest = l.explanations.last();
    let term = |id: u64| latest.and_then(|e| e.candidates.iter().find(|c| c.action == id));
    let rows: Vec<Row> = l
        .actions
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let c = term(a.id);
            let mark = match (&a.running, selected == Some(i)) {
                (Some(_), true) => "▶>",
                (Some(_), false) => "▶ ",
                (None, true) => " >",
                (None, false) => "  ",
            };
            let state = a
                .running
                .clone()
                .or_else(|| a.paused.as_ref().map(|_| "paused".to_string()))
                .or_else(|| a.placeholder.then(|| "placeholder".to_string()))
                .unwrap_or_default();
            Row::new(vec![
                mark.to_string(),
                a.id.to_string(),
                a.name.clone(),
                a.task.to_string(),
                state,
                f(c.map_or(a.priority, |c| c.p)),
                f(c.map_or(a.t_p, |c| c.t_p)),
                c.map(|c| f(c.t_r))
                    .or(a.t_r.map(f))
                    .unwrap_or_else(|| "-".into()),
                c.map(|c| f(c.t_w)).unwrap_or_else(|| "-".into()),
                c.map(|c| f(c.lambda)).unwrap_or_else(|| "-".into()),
            ])
        })
        .collect();
    Table::new(
        rows,
        [
            Constraint::Length(2),
            Constraint::Length(4),
            Constraint::Min(16),
            Constraint::Length(4),
            Constraint::Length(11),
            Constraint::Length(5),
            Constraint::Length(6),
            Constraint::Length(6),
            Constraint::Length(6),
            Constraint::Length(6),
        ],
    )
    .header(
        Row::new([
            "", "id", "Action", "task", "stage", "p", "t_p", "t_r", "t_w", "λ",
        ])
        .style(Style::default().add_modifier(Modifier::UNDERLINED)),
    )
}

/// A pool's Tasks: state, set, priority.
fn tasks_table(l: &PoolListing) -> Table<'static> {
    let tasks: Vec<Row> = l
        .tasks
        .iter()
        .map(|t| {
            Row::new(vec![
                t.id.to_string(),
                t.name.clone(),
                t.state.clone(),
                format!("{}/{}", (t.set + 1).min(t.sets.max(1)), t.sets),
                f(t.priority),
            ])
        })
        .collect();
    Table::new(
        tasks,
        [
            Constraint::Length(4),
            Constraint::Min(12),
            Constraint::Length(8),
            Constraint::Length(5),
            Constraint::Length(5),
        ],
    )
    .header(
        Row::new(["id", "Task", "state", "set", "p"])
            .style(Style::default().add_modifier(Modifier::UNDERLINED)),
    )
}

/// The whole screen.
pub fn draw(frame: &mut Frame, view: &View) {
    let n = view.pools.len() as u32;
    let mut constraints = vec![Constraint::Length(1)];
    constraints.extend((0..n).map(|_| Constraint::Ratio(2, 3 * n.max(1))));
    constraints.push(Constraint::Ratio(1, 3));
    constraints.push(Constraint::Length(1));
    let areas = Layout::vertical(constraints).split(frame.area());
    let pose = match &view.pose {
        Some(s) => {
            let p = s.pose.pose;
            format!(
                "pose ({:.2}, {:.2}, {:.0}°) {:?}{}",
                p.x,
                p.y,
                p.theta.to_degrees(),
                s.mode,
                if s.armed.known() { "" } else { ", disarmed" }
            )
        }
        None => "pose: no base state".into(),
    };
    let arm = view.arm.map_or(String::new(), |a| {
        let t = a.tool;
        format!(
            " — arm tool at ({:.2}, {:.2}, {:.2}) {:?}",
            t.x, t.y, t.z, a.status
        )
    });
    frame.render_widget(
        Paragraph::new(Line::from(format!(
            "ActionPool monitor — robot `{}` — {pose}{arm}",
            view.robot
        ))),
        areas[0],
    );
    for k in 0..view.pools.len() {
        draw_pool(frame, areas[1 + k], view, k);
    }
    let els: Vec<Row> = view
        .els
        .as_ref()
        .map(|l| {
            l.els
                .iter()
                .map(|e| {
                    Row::new(vec![
                        e.el_id.to_string(),
                        e.name.clone(),
                        e.kind.clone(),
                        e.threshold.map(f).unwrap_or_default(),
                        format!("{} pool", e.pool),
                        e.task.to_string(),
                        if e.action == 0 {
                            "-".into()
                        } else {
                            e.action.to_string()
                        },
                        e.object.map(|o| o.to_string()).unwrap_or_default(),
                        e.fired.to_string(),
                    ])
                })
                .collect()
        })
        .unwrap_or_default();
    let els = Table::new(
        els,
        [
            Constraint::Length(4),
            Constraint::Min(16),
            Constraint::Length(16),
            Constraint::Length(6),
            Constraint::Length(9),
            Constraint::Length(5),
            Constraint::Length(7),
            Constraint::Length(7),
            Constraint::Length(6),
        ],
    )
    .header(
        Row::new([
            "EL", "name", "kind", "thr", "owner", "task", "action", "object", "fired",
        ])
        .style(Style::default().add_modifier(Modifier::UNDERLINED)),
    )
    .block(Block::bordered().title(" Event Listeners "));
    frame.render_widget(els, areas[1 + view.pools.len()]);
    let help = match (&view.input, view.message.is_empty()) {
        (Some(line), _) => format!(":{line}▏  (Enter runs, Esc cancels; {COMMANDS})"),
        (None, true) => "Tab/←→ pool  ↑↓ Action  p/r pause/resume its Task  x remove it  X its Task  P/R pool  : command  q quit".into(),
        (None, false) => view.message.clone(),
    };
    frame.render_widget(Paragraph::new(help), areas[2 + view.pools.len()]);
}

/// The robot's ports the monitor reads.
struct Ports {
    listings: Vec<(Resource, SliceReceiver<PoolListingHeader>)>,
    statuses: Vec<Receiver<PoolStatus>>,
    els: SliceReceiver<PoolListingHeader>,
    base: Receiver<BaseState>,
    /// On a robot with an arm.
    arm: Option<Receiver<ipc_types::arm::ArmState>>,
}

impl Ports {
    fn open(robot: &Robot) -> anyhow::Result<Self> {
        Ok(Self {
            listings: (robot.pools().into_iter())
                .map(|r| {
                    Ok((
                        r,
                        SliceReceiver::open(&robot.node, &robot.names.pool_listing(r))?,
                    ))
                })
                .collect::<anyhow::Result<_>>()?,
            statuses: (robot.pools().into_iter())
                .map(|r| Ok(Receiver::open(&robot.node, &robot.names.pool_status(r))?))
                .collect::<anyhow::Result<_>>()?,
            els: SliceReceiver::open(&robot.node, &robot.names.el_listing())?,
            base: Receiver::open(&robot.node, &robot.names.base_state())?,
            arm: (robot.target.resources.as_ref())
                .and_then(|t| t.of_kind(ipc_types::resources::HalKind::Arm))
                .map(|_| Receiver::open(&robot.node, &robot.names.arm_state()))
                .transpose()?,
        })
    }

    /// Takes whatever came since the last look.
    fn update(&self, view: &mut View) -> anyhow::Result<()> {
        for (k, (_, rx)) in self.listings.iter().enumerate() {
            rx.drain(|_, body| {
                if let Ok(l) = ipc_types::codec::decode::<PoolListing>(body) {
                    view.pools[k].1 = Some(l);
                }
            })?;
        }
        for rx in &self.statuses {
            rx.drain(|_| {})?;
        }
        self.els.drain(|_, body| {
            if let Ok(l) = ipc_types::codec::decode::<ElListing>(body) {
                view.els = Some(l);
            }
        })?;
        self.base.drain(|s| view.pose = Some(*s))?;
        if let Some(rx) = &self.arm {
            rx.drain(|s| view.arm = Some(*s))?;
        }
        if let Some((_, Some(l))) = view.pools.get(view.pool) {
            view.row = view.row.min(l.actions.len().saturating_sub(1));
        }
        Ok(())
    }
}

/// Carries out a key; false: quit.
fn key(robot: &Robot, view: &mut View, code: ratatui::crossterm::event::KeyCode) -> bool {
    use ratatui::crossterm::event::KeyCode;
    let n = view.pools.len().max(1);
    if let Some(line) = &mut view.input {
        match code {
            KeyCode::Esc => view.input = None,
            KeyCode::Enter => {
                let line = std::mem::take(line);
                view.input = None;
                view.message = run_command(robot, view, &line);
            }
            KeyCode::Backspace => {
                line.pop();
            }
            KeyCode::Char(c) => line.push(c),
            _ => {}
        }
        return true;
    }
    let order = |kind: PoolCommandKind, pool: Resource, task: u64, action: u64, what: &str| {
        let cmd = PoolCommand {
            kind: kind.into(),
            task_id: task,
            action_id: action,
            ..Default::default()
        };
        match crate::command::send(robot, pool, cmd) {
            Ok(r) if r.status == ipc_types::ReplyStatus::Ok => format!("{what}: done"),
            Ok(r) => format!("{what}: refused: {}", r.message.as_str()),
            Err(e) => format!("{what}: {e:#}"),
        }
    };
    match code {
        KeyCode::Char('q') | KeyCode::Esc => return false,
        KeyCode::Tab | KeyCode::Right => view.pool = (view.pool + 1) % n,
        KeyCode::Left => view.pool = (view.pool + n - 1) % n,
        KeyCode::Down => view.row += 1,
        KeyCode::Up => view.row = view.row.saturating_sub(1),
        KeyCode::Char(':') => view.input = Some(String::new()),
        KeyCode::Char(c @ ('p' | 'r' | 'x' | 'X')) => match view.chosen() {
            Some((pool, action, task)) => {
                view.message = match c {
                    'p' => order(
                        PoolCommandKind::PauseTask,
                        pool,
                        task,
                        0,
                        &format!("pause Task {task}"),
                    ),
                    'r' => order(
                        PoolCommandKind::ResumeTask,
                        pool,
                        task,
                        0,
                        &format!("resume Task {task}"),
                    ),
                    'X' => order(
                        PoolCommandKind::RemoveTask,
                        pool,
                        task,
                        0,
                        &format!("remove Task {task}"),
                    ),
                    _ => order(
                        PoolCommandKind::RemoveAction,
                        pool,
                        0,
                        action,
                        &format!("remove Action {action}"),
                    ),
                }
            }
            None => view.message = "no Action chosen".into(),
        },
        KeyCode::Char(c @ ('P' | 'R')) => {
            let pool = view.pools[view.pool % n].0;
            let (kind, what) = if c == 'P' {
                (PoolCommandKind::PausePool, "pause the pool")
            } else {
                (PoolCommandKind::ResumePool, "resume the pool")
            };
            view.message = order(kind, pool, 0, 0, what);
        }
        _ => {}
    }
    true
}

/// The frame as text lines (for `--once`).
pub fn render_text(view: &View, width: u16, height: u16) -> anyhow::Result<String> {
    let backend = ratatui::backend::TestBackend::new(width, height);
    let mut terminal = ratatui::Terminal::new(backend)?;
    terminal.draw(|f| draw(f, view))?;
    let buffer = terminal.backend().buffer();
    let mut out = String::new();
    for y in 0..buffer.area.height {
        let line: String = (0..buffer.area.width)
            .map(|x| buffer[(x, y)].symbol().to_string())
            .collect();
        out.push_str(line.trim_end());
        out.push('\n');
    }
    Ok(out)
}

/// `commands`: command lines run first, as typed after `:` (with `once`, for scripts and tests).
pub fn run(args: &RobotArgs, once: bool, commands: &[String]) -> anyhow::Result<()> {
    let robot = Robot::connect(args)?;
    let ports = Ports::open(&robot)?;
    let mut view = View {
        robot: robot.target.robot.clone(),
        pools: robot.pools().into_iter().map(|r| (r, None)).collect(),
        ..Default::default()
    };
    for c in commands {
        ports.update(&mut view)?;
        view.message = run_command(&robot, &view, c);
        if once {
            println!("{}", view.message);
        }
    }
    if once {
        // The listings keep their latest for late readers: wait for them a moment.
        let deadline = std::time::Instant::now() + Duration::from_secs(3);
        while std::time::Instant::now() < deadline {
            ports.update(&mut view)?;
            if view.pools.iter().all(|(_, l)| l.is_some())
                && view.els.is_some()
                && view.pose.is_some()
            {
                break;
            }
            // A bounded wait in a one-shot tool (draining a receiver here would lose its sample).
            std::thread::sleep(Duration::from_millis(100));
        }
        print!("{}", render_text(&view, 140, 44)?);
        return Ok(());
    }
    let waitset = WaitSetBuilder::new().create::<Ipc>()?;
    let mut guards = Vec::new();
    for (_, rx) in &ports.listings {
        guards.push(waitset.attach_notification(rx.listener())?);
    }
    for rx in &ports.statuses {
        guards.push(waitset.attach_notification(rx.listener())?);
    }
    guards.push(waitset.attach_notification(ports.els.listener())?);
    let mut terminal = ratatui::init();
    // Keys first (never waiting), then the robot's notifications or 200 ms.
    let result = runtime::serve_until(&waitset, |_| {
        use ratatui::crossterm::event::{self, Event, KeyEventKind};
        ports.update(&mut view)?;
        terminal.draw(|f| draw(f, &view))?;
        while event::poll(Duration::ZERO)? {
            if let Event::Key(k) = event::read()?
                && k.kind == KeyEventKind::Press
                && !key(&robot, &mut view, k.code)
            {
                return Ok(std::ops::ControlFlow::Break(()));
            }
        }
        Ok(std::ops::ControlFlow::Continue(Duration::from_millis(200)))
    });
    ratatui::restore();
    drop(guards);
    result
}

/// The monitor's views of a recording, one per change of a pool's or the ELs' listing, each with
/// its robot time [s]; the pose is the latest recorded before it.
pub fn replay_views(rec: &crate::recording::Recording) -> anyhow::Result<Vec<(f64, View)>> {
    use crate::record::messages::PoseInFrame;
    let mut view = View {
        robot: rec.path.display().to_string(),
        ..Default::default()
    };
    let mut order: Vec<&crate::recording::Message> = rec.messages.iter().collect();
    order.sort_by_key(|m| m.log_time);
    let mut out = Vec::new();
    for m in order {
        let undecodable = |e: serde_json::Error| {
            anyhow::anyhow!(
                "{}: a message on {} at {:.3} s does not decode: {e}",
                rec.path.display(),
                m.topic,
                m.t()
            )
        };
        // The pools are those the recording has listings of, in the order they first appear.
        let pool = (m.topic.strip_prefix("/pool/"))
            .and_then(|t| t.strip_suffix("/listing"))
            .and_then(Resource::parse)
            .map(|r| match view.pools.iter().position(|p| p.0 == r) {
                Some(k) => k,
                None => {
                    view.pools.push((r, None));
                    view.pools.len() - 1
                }
            });
        if let Some(k) = pool {
            view.pools[k].1 = Some(serde_json::from_slice(&m.data).map_err(undecodable)?);
        } else if m.topic == "/el/listing" {
            view.els = Some(serde_json::from_slice(&m.data).map_err(undecodable)?);
        } else if m.topic == "/base/pose" {
            let p: PoseInFrame = serde_json::from_slice(&m.data).map_err(undecodable)?;
            let q = p.pose.orientation;
            let theta = (2.0 * (q.w * q.z + q.x * q.y)).atan2(1.0 - 2.0 * (q.y * q.y + q.z * q.z));
            let mut s = view.pose.unwrap_or_default();
            s.pose.pose = ipc_types::common::Pose2 {
                x: p.pose.position.x,
                y: p.pose.position.y,
                theta,
            };
            s.armed = true.into();
            view.pose = Some(s);
            continue;
        } else {
            continue;
        }
        out.push((m.t(), view.clone()));
    }
    Ok(out)
}

/// The header of a replayed frame: the file, the robot time and where in the recording.
fn replay_title(views: &[(f64, View)], k: usize) -> View {
    let (t, v) = &views[k];
    let mut v = v.clone();
    v.robot = format!(
        "{} — replay at {t:.2} s, change {} of {}",
        v.robot,
        k + 1,
        views.len()
    );
    v.message =
        "replay: ←/→ one change · PgUp/PgDn ten · Home/End · Tab pool · ↑↓ Action · q quit".into();
    v
}

/// `apctl monitor --replay FILE`: steps through a recording; `--once` prints the frame at `at` (or
/// the last) as text.
pub fn replay(file: &std::path::Path, at: Option<f64>, once: bool) -> anyhow::Result<()> {
    use ratatui::crossterm::event::{self, Event, KeyCode, KeyEventKind};
    let rec = crate::recording::Recording::open(file)?;
    let views = replay_views(&rec)?;
    if views.is_empty() {
        anyhow::bail!(
            "{}: no pool or EL listing recorded: nothing to replay",
            rec.path.display()
        );
    }
    let mut k = match at {
        Some(t) => views.partition_point(|(s, _)| *s <= t).saturating_sub(1),
        None => views.len() - 1,
    };
    if once {
        print!("{}", render_text(&replay_title(&views, k), 140, 44)?);
        return Ok(());
    }
    let (mut pool, mut row) = (0usize, 0usize);
    let mut terminal = ratatui::init();
    // Nothing changes between keys: the replay waits for the next one.
    let result = (|| -> anyhow::Result<()> {
        loop {
            let mut v = replay_title(&views, k);
            v.pool = pool;
            v.row = row;
            terminal.draw(|f| draw(f, &v))?;
            let Event::Key(key) = event::read()? else {
                continue;
            };
            if key.kind != KeyEventKind::Press {
                continue;
            }
            let last = views.len() - 1;
            match key.code {
                KeyCode::Char('q') | KeyCode::Esc => return Ok(()),
                KeyCode::Right => k = (k + 1).min(last),
                KeyCode::Left => k = k.saturating_sub(1),
                KeyCode::PageDown => k = (k + 10).min(last),
                KeyCode::PageUp => k = k.saturating_sub(10),
                KeyCode::Home => k = 0,
                KeyCode::End => k = last,
                KeyCode::Tab => pool = (pool + 1) % v.pools.len().max(1),
                KeyCode::Down => row += 1,
                KeyCode::Up => row = row.saturating_sub(1),
                _ => {}
            }
        }
    })();
    ratatui::restore();
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::listing::{ElListing, ElRow};

    fn view() -> View {
        View {
            pools: (ipc_types::resources::Resources::default()
                .names()
                .into_iter())
            .map(|r| (r, None))
            .collect(),
            pool: 1,
            els: Some(ElListing {
                els: vec![ElRow {
                    pool: "ptu".into(),
                    task: 3,
                    el_id: 10,
                    ..Default::default()
                }],
            }),
            ..Default::default()
        }
    }

    #[test]
    fn the_command_line_says_what_the_guis_buttons_did() {
        let v = view();
        let (pool, c, what) = parse_command("task add Visit.xml", &v).expect("valid");
        assert_eq!(
            (pool, c.kind.known(), c.file.as_str()),
            (
                Resource::named("ptu"),
                PoolCommandKind::AddTask,
                "Visit.xml"
            )
        );
        assert_eq!(what, "add Task Visit.xml to the ptu pool");
        let (pool, c, _) = parse_command("task rm 7 base", &v).expect("valid");
        assert_eq!(
            (pool, c.kind.known(), c.task_id),
            (Resource::named("base"), PoolCommandKind::RemoveTask, 7)
        );
        // An EL's id defaults to one more than the Task's largest.
        let (_, c, _) = parse_command("el add Watch.xml 3", &v).expect("valid");
        assert_eq!(
            (c.kind.known(), c.task_id, c.el_id, c.file.as_str()),
            (PoolCommandKind::AddEl, 3, 11, "Watch.xml")
        );
        let (_, c, _) = parse_command("el rm 3 10", &v).expect("valid");
        assert_eq!(
            (c.kind.known(), c.task_id, c.el_id),
            (PoolCommandKind::RemoveEl, 3, 10)
        );
        assert!(
            parse_command("task rm seven", &v)
                .expect_err("refused")
                .contains("must be a number, not `seven`")
        );
        assert!(
            parse_command("fly away", &v)
                .expect_err("refused")
                .contains("task add FILE")
        );
        assert!(parse_command("", &v).is_err());
    }
}
