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

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The SVG of a run.
pub fn svg(records: &[Record], title: &str) -> String {
    let end = records.iter().map(|r| r.t).fold(1.0, f64::max);
    let pools: Vec<String> = {
        let mut p: Vec<String> = records.iter().map(|r| r.pool.clone()).collect();
        p.sort();
        p.dedup();
        p
    };
    let (left, width, lane, gap) = (90.0, 900.0, 36.0, 14.0);
    let x = |t: f64| left + t / end * width;
    let chart_top = 40.0;
    let contents_top = chart_top + pools.len() as f64 * (lane + gap) + 40.0;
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
        escape(title)
    );
    for (i, p) in pools.iter().enumerate() {
        let y = chart_top + i as f64 * (lane + gap);
        let _ = writeln!(
            s,
            r##"<text x="8" y="{}">{} pool</text><rect x="{left}" y="{y}" width="{width}" height="{lane}" fill="#f4f4f4"/>"##,
            y + lane / 2.0 + 4.0,
            escape(p)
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
            escape(&b.name),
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
            escape(p)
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
}
