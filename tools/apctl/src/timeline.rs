//! `apctl timeline <run>`: a run's timing diagram (thesis Fig. 7.21: each pool's running Action
//! over time, reservation and plan apart) above the pools' contents over time (Fig. 7.20), as SVG,
//! drawn from the status stream a run records (`status.jsonl`, one [`Record`] per line).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use anyhow::Context;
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

pub fn read(path: &Path) -> anyhow::Result<Vec<Record>> {
    let text = std::fs::read_to_string(path).with_context(|| path.display().to_string())?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            serde_json::from_str(l).with_context(|| format!("{}:{}:1", path.display(), i + 1))
        })
        .collect()
}

fn bars(records: &[Record], end: f64) -> Vec<Bar> {
    let mut open: BTreeMap<String, Bar> = BTreeMap::new();
    let mut out = Vec::new();
    for r in records {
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

/// The SVG of a run.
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
    let (left, width, lane, gap) = (90.0, 900.0, 36.0, 14.0);
    let x = |t: f64| left + t / end * width;
    let chart_top = 40.0;
    let el_top = chart_top + pools.len() as f64 * (lane + gap);
    let el_row = 14.0;
    let contents_top = el_top + els.len() as f64 * el_row + 40.0;
    let contents_h = 120.0;
    let height = contents_top + contents_h + 50.0;
    let max_actions = records.iter().map(|r| r.actions).max().unwrap_or(1).max(1);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{}" height="{height}" font-family="sans-serif" font-size="11">"#,
        left + width + 30.0
    );
    let _ = writeln!(
        s,
        r#"<text x="{left}" y="20" font-size="14">{}</text>"#,
        crate::xml_text(title)
    );
    for (i, p) in pools.iter().enumerate() {
        let y = chart_top + i as f64 * (lane + gap);
        let _ = writeln!(
            s,
            r##"<text x="8" y="{}">{} pool</text><rect x="{left}" y="{y}" width="{width}" height="{lane}" fill="#f4f4f4"/>"##,
            y + lane / 2.0 + 4.0,
            crate::xml_text(p)
        );
    }
    for b in bars(records, end) {
        let Some(i) = pools.iter().position(|p| *p == b.pool) else {
            continue;
        };
        let y = chart_top + i as f64 * (lane + gap);
        let colour = match b.stage.as_str() {
            "Reserving" => "#9ecae1",
            "Plan" => "#3182bd",
            _ => "#fdae6b",
        };
        let (x0, x1) = (x(b.from), x(b.to));
        let _ = writeln!(
            s,
            r#"<rect x="{x0:.1}" y="{y}" width="{:.1}" height="{lane}" fill="{colour}" stroke="white"><title>{} {} ({}) {:.1}–{:.1} s</title></rect>"#,
            (x1 - x0).max(0.5),
            b.action,
            crate::xml_text(&b.name),
            b.stage,
            b.from,
            b.to
        );
        if x1 - x0 > 24.0 {
            let _ = writeln!(
                s,
                r#"<text x="{:.1}" y="{}" fill="black">{}</text>"#,
                x0 + 2.0,
                y + lane / 2.0 + 4.0,
                b.action
            );
        }
    }
    // The ELs: a thin bar while each lives, a red mark where it fired (Fig. 7.21).
    for (i, (label, lives, fired)) in els.iter().enumerate() {
        let y = el_top + i as f64 * el_row;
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
                x(*from),
                y + 3.0,
                (x(*to) - x(*from)).max(0.5),
                crate::xml_text(label)
            );
        }
        for (t, object) in fired {
            let _ = writeln!(
                s,
                r##"<path d="M{0:.1},{1} l4,5 l-4,5 l-4,-5 z" fill="#de2d26"><title>{2} fired for object {object} at {t:.1} s</title></path>"##,
                x(*t),
                y + 1.0,
                crate::xml_text(label)
            );
        }
    }
    // The pools' contents over time (Fig. 7.20).
    let _ = writeln!(
        s,
        r#"<text x="8" y="{}">Actions</text><text x="8" y="{}">in pool</text>"#,
        contents_top + 20.0,
        contents_top + 34.0
    );
    let colours = ["#e6550d", "#31a354", "#756bb1", "#636363"];
    for (i, p) in pools.iter().enumerate() {
        let mut path = String::new();
        let mut last_y = None;
        for r in records.iter().filter(|r| r.pool == *p) {
            let y =
                contents_top + contents_h * (1.0 - f64::from(r.actions) / f64::from(max_actions));
            match last_y {
                None => {
                    let _ = write!(path, "M{:.1},{y:.1}", x(r.t));
                }
                Some(_) => {
                    let _ = write!(path, " H{:.1} V{y:.1}", x(r.t));
                }
            }
            last_y = Some(y);
        }
        let _ = write!(path, " H{:.1}", x(end));
        let _ = writeln!(
            s,
            r#"<path d="{path}" fill="none" stroke="{}" stroke-width="2"><title>{} pool</title></path>"#,
            colours[i % colours.len()],
            crate::xml_text(p)
        );
    }
    let axis_y = contents_top + contents_h + 15.0;
    let _ = writeln!(
        s,
        r#"<line x1="{left}" y1="{axis_y}" x2="{}" y2="{axis_y}" stroke="black"/>"#,
        left + width
    );
    let step = [1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0]
        .into_iter()
        .find(|s| end / s <= 12.0)
        .unwrap_or(1000.0);
    let mut t = 0.0;
    while t <= end {
        let _ = writeln!(
            s,
            r#"<line x1="{0:.1}" y1="{axis_y}" x2="{0:.1}" y2="{1}" stroke="black"/><text x="{0:.1}" y="{2}" text-anchor="middle">{t}</text>"#,
            x(t),
            axis_y + 4.0,
            axis_y + 16.0
        );
        t += step;
    }
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" text-anchor="end">robot time [s]</text>"#,
        left + width,
        axis_y + 32.0
    );
    s.push_str("</svg>\n");
    s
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
            2 + 3,
            "two lanes and three bars"
        );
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
        assert_eq!(svg.matches("fired for object 42").count(), 2);
    }
}
