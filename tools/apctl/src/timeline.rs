//! `apctl timeline <run>`: a run's timing diagram (thesis Fig. 7.21: each pool's running Action
//! over time, reservation and plan apart) above the pools' contents over time (Fig. 7.20), as SVG,
//! drawn from a run's recording (`run.mcap`: the pools' statuses and the EL events; see
//! [`crate::recording::Recording::timeline`]).

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

/// One pool status as a run records it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Robot time [s].
    pub t: f64,
    pub pool: String,
    /// The running Action (0: none), its name and stage.
    pub action: u64,
    pub name: String,
    pub stage: String,
    /// Actions in the pool.
    pub actions: u32,
}

/// A stretch of one Action running on one pool.
#[derive(Debug, Clone, PartialEq)]
struct Bar {
    pool: String,
    action: u64,
    name: String,
    stage: String,
    from: f64,
    to: f64,
}

fn bars(records: &[Record], end: f64) -> Vec<Bar> {
    let mut open: BTreeMap<String, Bar> = BTreeMap::new();
    let mut out = Vec::new();
    for r in records.iter().filter(|r| r.pool != EL_LANE) {
        let same = open
            .get(&r.pool)
            .is_some_and(|b| b.action == r.action && b.stage == r.stage);
        if same {
            continue;
        }
        if let Some(mut b) = open.remove(&r.pool) {
            b.to = r.t;
            out.push(b);
        }
        if r.action != 0 {
            open.insert(
                r.pool.clone(),
                Bar {
                    pool: r.pool.clone(),
                    action: r.action,
                    name: r.name.clone(),
                    stage: r.stage.clone(),
                    from: r.t,
                    to: end,
                },
            );
        }
    }
    out.extend(open.into_values());
    out
}

/// The records of EL events: pool `el`, the EL's kind as the name, the event as the stage, the
/// object it fired for as the action and its EL id as `actions`.
pub const EL_LANE: &str = "el";

/// One EL instance on the timeline: its label, its lives (started → stopped [s]) and its firings
/// (when [s], for which object).
type ElRow = (String, Vec<(f64, f64)>, Vec<(f64, u64)>);

/// Each EL instance's lives and firings, one row per instance.
fn el_rows(records: &[Record], end: f64) -> Vec<ElRow> {
    let mut rows: Vec<ElRow> = Vec::new();
    let mut open: BTreeMap<(String, u32), f64> = BTreeMap::new();
    for r in records.iter().filter(|r| r.pool == EL_LANE) {
        let key = (r.name.clone(), r.actions);
        let label = format!("{} #{}", r.name, r.actions);
        let row = match rows.iter().position(|(l, ..)| *l == label) {
            Some(i) => i,
            None => {
                rows.push((label, Vec::new(), Vec::new()));
                rows.len() - 1
            }
        };
        match r.stage.as_str() {
            "Started" => {
                open.insert(key, r.t);
            }
            "Stopped" => {
                let from = open.remove(&key).unwrap_or(r.t);
                rows[row].1.push((from, r.t));
            }
            "Fired" => rows[row].2.push((r.t, r.action)),
            _ => {}
        }
    }
    for ((name, id), from) in open {
        let label = format!("{name} #{id}");
        if let Some(row) = rows.iter_mut().find(|(l, ..)| *l == label) {
            row.1.push((from, end));
        }
    }
    rows
}

/// What each bar's colour means: the running Action's stage (§5.7.2), in the order of a run.
const STAGES: [(&str, &str, &str); 4] = [
    (
        "Reserving",
        "#9ecae1",
        "reserving: the Resource moves to the Action's place (the context switch)",
    ),
    (
        "ElStart",
        "#fdae6b",
        "ELstart: the Action's Event Listeners are started",
    ),
    ("Plan", "#3182bd", "plan: the Action's aPlan runs"),
    (
        "ElFinal",
        "#fd8d3c",
        "ELfinal: its Event Listeners are stopped",
    ),
];

/// A stage's colour (an unknown stage from an older recording is grey).
fn stage_colour(stage: &str) -> &'static str {
    STAGES
        .iter()
        .find(|(name, ..)| *name == stage)
        .map_or("#bdbdbd", |(_, colour, _)| colour)
}

/// The colours of the pools' lines under "Actions in pool", in the pools' order.
const LINE_COLOURS: [&str; 4] = ["#e6550d", "#31a354", "#756bb1", "#636363"];

/// Where everything goes: one column of parts, each below the last, on one time axis.
struct Layout {
    end: f64,
    left: f64,
    width: f64,
    lane: f64,
    gap: f64,
    chart_top: f64,
    el_top: f64,
    el_row: f64,
    contents_top: f64,
    contents_h: f64,
    axis_y: f64,
    key_top: f64,
}

impl Layout {
    fn new(end: f64, pools: usize, els: usize) -> Self {
        let (lane, gap, el_row, contents_h) = (36.0, 14.0, 14.0, 120.0);
        let chart_top = 40.0;
        let el_top = chart_top + pools as f64 * (lane + gap);
        let contents_top = el_top + els as f64 * el_row + 40.0;
        let axis_y = contents_top + contents_h + 15.0;
        Self {
            end,
            left: 90.0,
            width: 900.0,
            lane,
            gap,
            chart_top,
            el_top,
            el_row,
            contents_top,
            contents_h,
            axis_y,
            key_top: axis_y + 56.0,
        }
    }

    fn x(&self, t: f64) -> f64 {
        self.left + t / self.end * self.width
    }

    fn lane_y(&self, i: usize) -> f64 {
        self.chart_top + i as f64 * (self.lane + self.gap)
    }
}

/// The SVG of a run: each pool's running Action over time, the ELs' lives and firings, the
/// pools' contents with their scale, the time axis, and a key to all of it (Figs. 7.20–7.22).
pub fn svg(records: &[Record], title: &str) -> String {
    let end = records.iter().map(|r| r.t).fold(1.0, f64::max);
    let pools: Vec<String> = {
        let mut p: Vec<String> = records
            .iter()
            .filter(|r| r.pool != EL_LANE)
            .map(|r| r.pool.clone())
            .collect();
        p.sort();
        p.dedup();
        p
    };
    let els = el_rows(records, end);
    let bars = bars(records, end);
    let l = Layout::new(end, pools.len(), els.len());
    let mut body = String::new();
    let _ = writeln!(
        body,
        r#"<text x="{}" y="20" font-size="14">{}</text>"#,
        l.left,
        crate::xml_text(title)
    );
    draw_bars(&mut body, &l, &pools, &bars);
    draw_els(&mut body, &l, &els);
    draw_contents(&mut body, &l, &pools, records);
    draw_axis(&mut body, &l);
    let height = draw_key(&mut body, &l, &bars, !els.is_empty());
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{height}\" font-family=\"sans-serif\" font-size=\"11\">\n{body}</svg>\n",
        l.left + l.width + 30.0
    )
}

/// One lane per pool, a bar per stretch of one Action in one stage, labelled with the Action's
/// number and as much of its name as fits.
fn draw_bars(s: &mut String, l: &Layout, pools: &[String], bars: &[Bar]) {
    for (i, p) in pools.iter().enumerate() {
        let _ = writeln!(
            s,
            r##"<text x="8" y="{}">{} pool</text><rect x="{}" y="{}" width="{}" height="{}" fill="#f4f4f4"/>"##,
            l.lane_y(i) + l.lane / 2.0 + 4.0,
            crate::xml_text(p),
            l.left,
            l.lane_y(i),
            l.width,
            l.lane
        );
    }
    for b in bars {
        let Some(i) = pools.iter().position(|p| *p == b.pool) else {
            continue;
        };
        let y = l.lane_y(i);
        let (x0, x1) = (l.x(b.from), l.x(b.to));
        let _ = writeln!(
            s,
            r#"<rect x="{x0:.1}" y="{y}" width="{:.1}" height="{}" fill="{}" stroke="white"><title>{} {} ({}) {:.1}–{:.1} s</title></rect>"#,
            (x1 - x0).max(0.5),
            l.lane,
            stage_colour(&b.stage),
            b.action,
            crate::xml_text(&b.name),
            b.stage,
            b.from,
            b.to
        );
        // About 6 px a character at this size.
        let room = ((x1 - x0 - 4.0) / 6.0).floor().max(0.0) as usize;
        let number = b.action.to_string();
        if room >= number.len() {
            let label = if room > number.len() + 3 {
                let name: String = b.name.chars().take(room - number.len() - 1).collect();
                format!("{number} {name}")
            } else {
                number
            };
            let _ = writeln!(
                s,
                r#"<text x="{:.1}" y="{}" fill="black">{}</text>"#,
                x0 + 2.0,
                y + l.lane / 2.0 + 4.0,
                crate::xml_text(&label)
            );
        }
    }
}

/// The ELs: a thin bar while each lives, a red mark where it fired (Fig. 7.21).
fn draw_els(s: &mut String, l: &Layout, els: &[ElRow]) {
    for (i, (label, lives, fired)) in els.iter().enumerate() {
        let y = l.el_top + i as f64 * l.el_row;
        let _ = writeln!(
            s,
            r#"<text x="8" y="{}" font-size="9">{}</text>"#,
            y + 9.0,
            crate::xml_text(label)
        );
        for (from, to) in lives {
            let _ = writeln!(
                s,
                r##"<rect x="{:.1}" y="{}" width="{:.1}" height="6" fill="#bdbdbd"><title>{} {from:.1}–{to:.1} s</title></rect>"##,
                l.x(*from),
                y + 3.0,
                (l.x(*to) - l.x(*from)).max(0.5),
                crate::xml_text(label)
            );
        }
        for (t, object) in fired {
            let _ = writeln!(
                s,
                r##"<path d="M{0:.1},{1} l4,5 l-4,5 l-4,-5 z" fill="#de2d26"><title>{2} fired for object {object} at {t:.1} s</title></path>"##,
                l.x(*t),
                y + 1.0,
                crate::xml_text(label)
            );
        }
    }
}

/// The pools' contents over time (Fig. 7.20): a line per pool, with a scale of Actions on the
/// left and a legend naming each line.
fn draw_contents(s: &mut String, l: &Layout, pools: &[String], records: &[Record]) {
    let max_actions = records
        .iter()
        .filter(|r| r.pool != EL_LANE)
        .map(|r| r.actions)
        .max()
        .unwrap_or(1)
        .max(1);
    let (top, h) = (l.contents_top, l.contents_h);
    let y_of = |n: u32| top + h * (1.0 - f64::from(n) / f64::from(max_actions));
    let _ = writeln!(
        s,
        r#"<text x="8" y="{}">Actions</text><text x="8" y="{}">in pool</text>"#,
        top + 20.0,
        top + 34.0
    );
    // The scale: 0, the most, and the middle when it is a whole number.
    let _ = writeln!(
        s,
        r#"<line x1="{0}" y1="{top}" x2="{0}" y2="{1}" stroke="black"/>"#,
        l.left,
        top + h
    );
    let mut ticks = vec![0, max_actions];
    if max_actions % 2 == 0 && max_actions > 2 {
        ticks.insert(1, max_actions / 2);
    }
    for n in ticks {
        let _ = writeln!(
            s,
            r#"<line x1="{0}" y1="{1:.1}" x2="{2}" y2="{1:.1}" stroke="black"/><text x="{3}" y="{4:.1}" text-anchor="end">{n}</text>"#,
            l.left - 4.0,
            y_of(n),
            l.left,
            l.left - 6.0,
            y_of(n) + 4.0
        );
    }
    for (i, p) in pools.iter().enumerate() {
        let colour = LINE_COLOURS[i % LINE_COLOURS.len()];
        let mut path = String::new();
        for r in records.iter().filter(|r| r.pool == *p) {
            if path.is_empty() {
                let _ = write!(path, "M{:.1},{:.1}", l.x(r.t), y_of(r.actions));
            } else {
                let _ = write!(path, " H{:.1} V{:.1}", l.x(r.t), y_of(r.actions));
            }
        }
        if path.is_empty() {
            continue;
        }
        let _ = write!(path, " H{:.1}", l.x(l.end));
        let _ = writeln!(
            s,
            r#"<path d="{path}" fill="none" stroke="{colour}" stroke-width="2"><title>{} pool</title></path>"#,
            crate::xml_text(p)
        );
        // The legend, top right of the plot, one line per pool.
        let (lx, ly) = (l.left + l.width - 130.0, top + 4.0 + i as f64 * 14.0);
        let _ = writeln!(
            s,
            r#"<line x1="{lx}" y1="{ly}" x2="{}" y2="{ly}" stroke="{colour}" stroke-width="2"/><text x="{}" y="{}">{} pool</text>"#,
            lx + 20.0,
            lx + 26.0,
            ly + 4.0,
            crate::xml_text(p)
        );
    }
}

/// The time axis under everything, in robot seconds.
fn draw_axis(s: &mut String, l: &Layout) {
    let axis_y = l.axis_y;
    let _ = writeln!(
        s,
        r#"<line x1="{}" y1="{axis_y}" x2="{}" y2="{axis_y}" stroke="black"/>"#,
        l.left,
        l.left + l.width
    );
    let step = [1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0]
        .into_iter()
        .find(|s| l.end / s <= 12.0)
        .unwrap_or(1000.0);
    let mut t = 0.0;
    while t <= l.end {
        let _ = writeln!(
            s,
            r#"<line x1="{0:.1}" y1="{axis_y}" x2="{0:.1}" y2="{1}" stroke="black"/><text x="{0:.1}" y="{2}" text-anchor="middle">{t}</text>"#,
            l.x(t),
            axis_y + 4.0,
            axis_y + 16.0
        );
        t += step;
    }
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" text-anchor="end">robot time [s]</text>"#,
        l.left + l.width,
        axis_y + 32.0
    );
}

/// The key: what each colour of bar means, the EL marks, and every Action by its number.
/// Returns the drawing's height.
fn draw_key(s: &mut String, l: &Layout, bars: &[Bar], els: bool) -> f64 {
    let mut y = l.key_top;
    let _ = writeln!(s, r#"<text x="8" y="{y}" font-weight="bold">Key</text>"#);
    y += 16.0;
    let seen: Vec<&str> = bars.iter().map(|b| b.stage.as_str()).collect();
    let mut x = l.left;
    for (_, colour, meaning) in STAGES.iter().filter(|(n, ..)| seen.contains(n)) {
        let _ = writeln!(
            s,
            r#"<rect x="{x}" y="{}" width="14" height="10" fill="{colour}"/><text x="{}" y="{y}">{}</text>"#,
            y - 9.0,
            x + 18.0,
            crate::xml_text(meaning)
        );
        y += 15.0;
    }
    if els {
        let _ = writeln!(
            s,
            r##"<rect x="{x}" y="{}" width="14" height="6" fill="#bdbdbd"/><text x="{}" y="{y}">an Event Listener alive (one row per EL instance: kind #id)</text>"##,
            y - 7.0,
            x + 18.0
        );
        y += 15.0;
        let _ = writeln!(
            s,
            r##"<path d="M{},{} l4,5 l-4,5 l-4,-5 z" fill="#de2d26"/><text x="{}" y="{y}">it fired (for the object in its tooltip)</text>"##,
            x + 7.0,
            y - 10.0,
            x + 18.0
        );
        y += 15.0;
    }
    // Every Action by pool and number, in three columns.
    let mut actions: Vec<(&str, u64, &str)> = bars
        .iter()
        .map(|b| (b.pool.as_str(), b.action, b.name.as_str()))
        .collect();
    actions.sort();
    actions.dedup();
    if actions.is_empty() {
        return y + 10.0;
    }
    y += 6.0;
    let _ = writeln!(s, r#"<text x="8" y="{y}">Actions</text>"#);
    let col_w = l.width / 3.0;
    let rows = actions.len().div_ceil(3);
    for (k, (pool, id, name)) in actions.iter().enumerate() {
        x = l.left + (k / rows) as f64 * col_w;
        let row_y = y + (k % rows) as f64 * 14.0;
        let label: String = format!("{pool} {id}: {name}").chars().take(48).collect();
        let _ = writeln!(
            s,
            r#"<text x="{x:.1}" y="{row_y}">{}</text>"#,
            crate::xml_text(&label)
        );
    }
    y + rows as f64 * 14.0 + 10.0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(t: f64, pool: &str, action: u64, stage: &str, actions: u32) -> Record {
        Record {
            t,
            pool: pool.into(),
            action,
            name: format!("a{action}"),
            stage: stage.into(),
            actions,
        }
    }

    #[test]
    fn a_run_becomes_bars_per_action_and_stage() {
        let r = vec![
            rec(0.0, "base", 0, "Idle", 2),
            rec(1.0, "base", 7, "Reserving", 2),
            rec(4.0, "base", 7, "Plan", 2),
            rec(6.0, "base", 0, "Idle", 1),
            rec(6.5, "ptu", 9, "Plan", 1),
        ];
        let b = bars(&r, 10.0);
        let base: Vec<(u64, &str, f64, f64)> = b
            .iter()
            .filter(|b| b.pool == "base")
            .map(|b| (b.action, b.stage.as_str(), b.from, b.to))
            .collect();
        assert_eq!(base, [(7, "Reserving", 1.0, 4.0), (7, "Plan", 4.0, 6.0)]);
        assert!(b.iter().any(|b| b.pool == "ptu" && b.to == 10.0));
        let svg = svg(&r, "test <run>");
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>\n"));
        assert!(svg.contains("test &lt;run&gt;"));
        assert_eq!(
            svg.matches("<rect").count(),
            2 + 3 + 2,
            "two lanes, three bars and the key's two stages"
        );
    }

    #[test]
    fn the_key_names_every_action_each_colour_and_each_line() {
        let r = vec![
            rec(0.0, "base", 7, "Reserving", 2),
            rec(4.0, "base", 7, "Plan", 2),
            rec(6.0, "base", 0, "Idle", 1),
            rec(6.5, "ptu", 9, "Plan", 4),
            rec(9.0, "ptu", 0, "Idle", 3),
        ];
        let svg = svg(&r, "key");
        assert!(svg.contains(">base 7: a7<") && svg.contains(">ptu 9: a9<"));
        assert!(svg.contains("reserving: the Resource moves"));
        assert!(svg.contains("plan: the Action&apos;s aPlan runs"));
        assert!(!svg.contains("ELstart"), "only the stages the run has");
        assert!(svg.contains("pool</text>") && svg.contains(">base pool<"));
        // The scale of "Actions in pool" goes from 0 to the most any pool held, 4.
        assert!(svg.contains(r#"text-anchor="end">0</text>"#));
        assert!(svg.contains(r#"text-anchor="end">4</text>"#));
        assert!(svg.contains(r#"text-anchor="end">2</text>"#));
    }

    #[test]
    fn el_events_are_a_lane_of_their_own_with_lives_and_firings() {
        let el = |t: f64, name: &str, stage: &str, object: u64, id: u32| Record {
            t,
            pool: EL_LANE.into(),
            action: object,
            name: name.into(),
            stage: stage.into(),
            actions: id,
        };
        let r = vec![
            rec(0.0, "ptu", 3, "Plan", 1),
            el(1.0, "human_too_close", "Started", 0, 1),
            el(2.0, "human_too_close", "Fired", 42, 1),
            el(2.1, "human_too_close", "Stopped", 0, 1),
            el(2.5, "human_too_far", "Started", 0, 2),
            el(5.0, "human_too_far", "Fired", 42, 2),
            rec(8.0, "ptu", 0, "Idle", 0),
        ];
        let rows = el_rows(&r, 8.0);
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].1, [(1.0, 2.1)]);
        assert_eq!(rows[0].2, [(2.0, 42)]);
        assert_eq!(rows[1].1, [(2.5, 8.0)], "still alive at the end");
        let svg = svg(&r, "els");
        assert!(!svg.contains("el pool"), "ELs are no pool");
        assert!(!svg.contains(">el "), "nor Actions in the key");
        assert_eq!(svg.matches("fired for object 42").count(), 2);
    }
}
