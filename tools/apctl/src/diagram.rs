//! `apctl diagram <task.xml>`: a Task drawn as the swimlane graph of thesis §5.6.2 (Figs. 5.6,
//! 5.7, 7.4, 7.14, 7.15), in SVG.
//!
//! Each Action pool has a lane, with its name at the top; the ELs have a lane of their own; an
//! Action that an EL or another Action's plan adds to a pool goes into a second lane of that pool,
//! since its place between the sets is not defined. The graph reads from the top: the initial
//! state (a solid circle) in the Task's lane, its sets of Actions one below the other with walls
//! between them — alternatives side by side — and the final state (a ringed circle) with the
//! Task's end condition under it. An Action is a block of three: its ELstart above its name, its
//! ELfinal below. ELs are rounded blocks named by their event. A solid arrow adds, a dashed one
//! removes.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, anyhow, bail};
use tasks::model::{Action, Document, ElDef, ElOp, ElSource, ResponseCommand, Task};
use tasks::{Library, Loader, Registry};

/// Where a block sits: its lane and its row.
#[derive(Debug, Clone)]
struct Block {
    lane: usize,
    row: usize,
    /// Column within the lane's row (alternatives side by side).
    col: usize,
    kind: BlockKind,
    title: String,
    before: Vec<String>,
    after: Vec<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum BlockKind {
    Action,
    El,
}

#[derive(Debug, Clone)]
struct Arrow {
    from: usize,
    to: usize,
    remove: bool,
    label: String,
}

/// The graph before layout.
struct Graph<'a> {
    library: &'a Library,
    registry: &'a Registry,
    lanes: Vec<String>,
    blocks: Vec<Block>,
    arrows: Vec<Arrow>,
    /// EL blocks by their EL id.
    els: BTreeMap<u64, usize>,
    /// Actions added outside the sets, by file, so a second addition points at the first.
    added: BTreeMap<(String, String), usize>,
    /// Per (lane, row): how many blocks are in it.
    used: BTreeMap<(usize, usize), usize>,
    rows: usize,
    /// Removals of ELs (block, EL id, label) drawn once every EL is placed: an rmEL may name one
    /// a later response adds.
    removals: Vec<(usize, u64, &'static str)>,
}

fn load(library: &Library, registry: &Registry, file: &str) -> anyhow::Result<Document> {
    let path = library.resolve(file).map_err(|e| anyhow!("{file}: {e}"))?;
    let mut loader = Loader::new(library.clone(), registry);
    match loader.load_file(&path) {
        Some(doc) if loader.diagnostics().is_empty() => Ok((*doc).clone()),
        _ => bail!("{}", loader.diagnostics().to_string().trim()),
    }
}

fn op_text(op: &ElOp) -> String {
    match op {
        ElOp::Add(a) => format!(
            "ADD {}{}",
            a.el_id.map(|i| format!("#{i} ")).unwrap_or_default(),
            match &a.source {
                ElSource::File(f) => f.trim_end_matches(".xml").to_string(),
                ElSource::Inline(d) => d.name.clone().unwrap_or_else(|| d.kind.clone()),
            }
        ),
        ElOp::Remove(r) => format!("RM #{}", r.el_id.unwrap_or(0)),
    }
}

impl<'a> Graph<'a> {
    fn lane(&mut self, name: &str) -> usize {
        if let Some(i) = self.lanes.iter().position(|l| l == name) {
            return i;
        }
        self.lanes.push(name.to_string());
        self.lanes.len() - 1
    }

    fn place(&mut self, lane: usize, row: usize, kind: BlockKind, title: String) -> usize {
        let used = self.used.entry((lane, row)).or_insert(0);
        let col = *used;
        *used += 1;
        self.rows = self.rows.max(row + 1);
        self.blocks.push(Block {
            lane,
            row,
            col,
            kind,
            title,
            before: Vec::new(),
            after: Vec::new(),
        });
        self.blocks.len() - 1
    }

    fn arrow(&mut self, from: usize, to: usize, remove: bool, label: &str) {
        self.arrows.push(Arrow {
            from,
            to,
            remove,
            label: label.to_string(),
        });
    }

    /// An Action block of `pool` at `row`, with its ELs, remote and added Actions, recursively.
    fn action(
        &mut self,
        pool: &str,
        lane: usize,
        row: usize,
        action: &Action,
        depth: usize,
    ) -> usize {
        let b = self.place(lane, row, BlockKind::Action, action.name.clone());
        self.blocks[b].before = action.el_start.iter().map(op_text).collect();
        self.blocks[b].after = action.el_final.iter().map(op_text).collect();
        if depth > 6 {
            return b;
        }
        for op in action.el_start.iter().chain(&action.el_final) {
            self.el_op(pool, b, row, op, depth);
        }
        // What its plan sends or adds: remote Actions to other pools, Actions to its own.
        let Some(plan) = &action.plan else { return b };
        let value = |v: &str| {
            plan.parameters
                .iter()
                .find(|p| p.name == v)
                .map_or(v.to_string(), |p| p.value.clone())
        };
        for node in &plan.graph.nodes {
            let param = |n: &str| {
                node.parameters
                    .iter()
                    .find(|p| p.name == n)
                    .map(|p| value(&p.value))
            };
            let (to_pool, file, label, overrides) = match node.name.as_str() {
                "send_remote_action" => (
                    param("pool").unwrap_or_default(),
                    param("filename"),
                    param("mode").unwrap_or_else(|| "monitored".into()),
                    Vec::new(),
                ),
                // Its picture Action travels as the added Action's `var_picture`.
                "texture_image_poses" => (
                    pool.to_string(),
                    param("take_action").or(Some("TakeWallImage.xml".into())),
                    "per picture".into(),
                    param("picture_action")
                        .map(|p| vec![("var_picture".to_string(), p)])
                        .unwrap_or_default(),
                ),
                _ => continue,
            };
            let Some(file) = file.filter(|f| !f.is_empty()) else {
                continue;
            };
            if let Some(to) = self.added_action(&to_pool, &file, &overrides, row, depth) {
                self.arrow(b, to, false, &label);
            }
        }
        b
    }

    /// An Action added outside the sets (by an EL or a plan) to `pool`'s second lane, its plan's
    /// parameters given `overrides`.
    fn added_action(
        &mut self,
        pool: &str,
        file: &str,
        overrides: &[(String, String)],
        row: usize,
        depth: usize,
    ) -> Option<usize> {
        let key = (pool.to_string(), format!("{file}{overrides:?}"));
        if let Some(b) = self.added.get(&key) {
            return Some(*b);
        }
        let doc = load(self.library, self.registry, file).ok()?;
        let Document::Action(mut a) = doc else {
            return None;
        };
        if let Some(plan) = &mut a.plan {
            for (name, value) in overrides {
                if let Some(p) = plan.parameters.iter_mut().find(|p| p.name == *name) {
                    p.value = value.clone();
                }
            }
        }
        let lane = self.lane(&format!("{pool} (added)"));
        let b = self.action(pool, lane, row, &a, depth + 1);
        self.added.insert(key, b);
        Some(b)
    }

    fn el_op(&mut self, pool: &str, owner: usize, row: usize, op: &ElOp, depth: usize) {
        match op {
            ElOp::Add(add) => {
                let def = match &add.source {
                    ElSource::File(f) => match load(self.library, self.registry, f) {
                        Ok(Document::El(d)) => d,
                        _ => return,
                    },
                    ElSource::Inline(d) => d.clone(),
                };
                let el = self.el(pool, owner, add.el_id.unwrap_or(0), &def, row, depth);
                self.arrow(owner, el, false, "");
            }
            ElOp::Remove(rm) => self.removals.push((owner, rm.el_id.unwrap_or(0), "")),
        }
    }

    /// An EL block (one per EL id) and what its responses do.
    fn el(
        &mut self,
        pool: &str,
        owner: usize,
        id: u64,
        def: &ElDef,
        row: usize,
        depth: usize,
    ) -> usize {
        if let Some(b) = self.els.get(&id) {
            return *b;
        }
        let lane = self.lane("ELs");
        let title = def.name.clone().unwrap_or_else(|| def.kind.clone());
        let b = self.place(lane, row, BlockKind::El, title);
        self.blocks[b].before = vec![format!(
            "{}{}",
            def.kind,
            def.threshold.map(|t| format!(" > {t}")).unwrap_or_default()
        )];
        self.els.insert(id, b);
        if depth > 6 {
            return b;
        }
        for r in &def.responses {
            let to_pool = r.pool.clone().unwrap_or_else(|| pool.to_string());
            match r.command {
                ResponseCommand::AddAction => {
                    if let Some(f) = &r.filename
                        && let Some(to) = self.added_action(&to_pool, f, &[], row + 1, depth)
                    {
                        self.arrow(b, to, false, "addAction");
                    }
                }
                ResponseCommand::RemoveAction => self.arrow(b, owner, true, "rmAction"),
                ResponseCommand::Error => self.arrow(b, owner, true, "error"),
                ResponseCommand::AddEl => {
                    let Some(f) = &r.filename else { continue };
                    let Ok(Document::El(d)) = load(self.library, self.registry, f) else {
                        continue;
                    };
                    let el = self.el(pool, owner, r.el_id.unwrap_or(0), &d, row + 1, depth + 1);
                    self.arrow(b, el, false, "addEL");
                }
                ResponseCommand::RemoveEl => self.removals.push((b, r.el_id.unwrap_or(id), "rmEL")),
                ResponseCommand::AddTask
                | ResponseCommand::RemoveTask
                | ResponseCommand::PauseTask
                | ResponseCommand::RestartAction => {}
            }
        }
        b
    }
}

/// The SVG of Task `task` (loaded from `file`), assigned to `pool`.
pub fn svg(library: &Library, registry: &Registry, task: &Task, pool: &str) -> String {
    let (g, home) = graph(library, registry, task, pool);
    let sets = task.tplan().sets.len();
    let final_row = (1 + 2 * sets).max(g.rows);
    let at = Layout::of(&g, final_row);
    let mut s = String::new();
    header(&mut s, &g, &at, task);
    states(&mut s, &at, task, home, sets, final_row);
    for b in &g.blocks {
        block(&mut s, &at, b);
    }
    for a in &g.arrows {
        arrow(&mut s, &at, &g.blocks, a);
    }
    s.push_str("</svg>\n");
    s
}

/// The Task's graph: its lanes, the blocks of its Actions and ELs in their rows, and the arrows
/// between them; and the Task's own lane.
fn graph<'a>(
    library: &'a Library,
    registry: &'a Registry,
    task: &Task,
    pool: &str,
) -> (Graph<'a>, usize) {
    let mut g = Graph {
        library,
        registry,
        lanes: Vec::new(),
        blocks: Vec::new(),
        arrows: Vec::new(),
        els: BTreeMap::new(),
        added: BTreeMap::new(),
        used: BTreeMap::new(),
        rows: 1,
        removals: Vec::new(),
    };
    let home = g.lane(pool);
    let plan = task.tplan();
    // Row 0 is the initial state; each set takes a row; the final state the last.
    for (k, set) in plan.sets.iter().enumerate() {
        for group in &set.groups {
            for &i in &group.entries {
                let Some(file) = &task.entries[i].filename else {
                    continue;
                };
                let Ok(Document::Action(a)) = load(library, registry, file) else {
                    continue;
                };
                g.action(pool, home, 1 + 2 * k, &a, 0);
            }
        }
    }
    for (from, id, label) in std::mem::take(&mut g.removals) {
        // An EL removing itself points nowhere.
        if let Some(el) = g.els.get(&id).copied().filter(|el| *el != from) {
            g.arrow(from, el, true, label);
        }
    }
    (g, home)
}

/// Where the lanes, rows and blocks are drawn.
struct Layout {
    lane_x: Vec<f64>,
    lane_w: Vec<f64>,
    width: f64,
    height: f64,
}

/// A block's width and height, and the gap between two.
const BW: f64 = 150.0;
const BH: f64 = 64.0;
const GAP: f64 = 18.0;
/// A row's height, and where the first begins.
const ROW_H: f64 = BH + 40.0;
const TOP: f64 = 60.0;

impl Layout {
    fn of(g: &Graph<'_>, final_row: usize) -> Layout {
        let (bw, gap) = (BW, GAP);
        let lane_w: Vec<f64> = (0..g.lanes.len())
            .map(|l| {
                let most = g
                    .used
                    .iter()
                    .filter(|((lane, _), _)| *lane == l)
                    .map(|(_, n)| *n)
                    .max()
                    .unwrap_or(1);
                most as f64 * (bw + gap) + gap
            })
            .collect();
        let lane_x: Vec<f64> = lane_w
            .iter()
            .scan(0.0, |x, w| {
                let at = *x;
                *x += w;
                Some(at)
            })
            .collect();
        let width = lane_x.last().copied().unwrap_or(0.0) + lane_w.last().copied().unwrap_or(200.0);
        let height = row_y(final_row) + 80.0;
        Layout {
            lane_x,
            lane_w,
            width,
            height,
        }
    }

    fn centre(&self, b: &Block) -> (f64, f64) {
        (
            self.lane_x[b.lane] + GAP + b.col as f64 * (BW + GAP) + BW / 2.0,
            row_y(b.row) + BH / 2.0,
        )
    }
}

/// Where row `r` begins.
fn row_y(r: usize) -> f64 {
    TOP + r as f64 * ROW_H
}

/// The SVG's start, the Task's title and the lanes.
fn header(s: &mut String, g: &Graph<'_>, at: &Layout, task: &Task) {
    let (width, height) = (at.width, at.height);
    let (lane_x, lane_w) = (&at.lane_x, &at.lane_w);
    let _ = writeln!(
        s,
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" font-family="sans-serif" font-size="10"><defs><marker id="head" viewBox="0 0 10 10" refX="10" refY="5" markerWidth="7" markerHeight="7" orient="auto"><path d="M0,0 L10,5 L0,10 z"/></marker></defs>"##
    );
    let _ = writeln!(
        s,
        r#"<text x="8" y="18" font-size="14">{} (priority {}{}{})</text>"#,
        crate::xml_text(&task.name),
        task.priority,
        if task.permanent { ", permanent" } else { "" },
        if task.replay { ", replay" } else { "" }
    );
    for (l, name) in g.lanes.iter().enumerate() {
        let fill = if name == "ELs" { "#fff7e6" } else { "#f2f6fa" };
        let _ = writeln!(
            s,
            r##"<rect x="{}" y="28" width="{}" height="{}" fill="{fill}" stroke="#999"/><text x="{}" y="44" text-anchor="middle" font-weight="bold">{}</text>"##,
            lane_x[l],
            lane_w[l],
            height - 36.0,
            lane_x[l] + lane_w[l] / 2.0,
            crate::xml_text(name)
        );
    }
}

/// The initial state, the walls between the sets and the final state, in the Task's lane, with
/// the flow down it.
fn states(s: &mut String, at: &Layout, task: &Task, home: usize, sets: usize, final_row: usize) {
    let (bw, bh, gap) = (BW, BH, GAP);
    let (lane_x, lane_w) = (&at.lane_x, &at.lane_w);
    let cx = lane_x[home] + gap + bw / 2.0;
    let _ = writeln!(
        s,
        r#"<circle cx="{cx}" cy="{}" r="9" fill="black"><title>initial state</title></circle>"#,
        row_y(0) + bh / 2.0
    );
    for k in 1..sets {
        let y = row_y(2 * k) + bh / 2.0;
        let _ = writeln!(
            s,
            r#"<line x1="{}" y1="{y}" x2="{}" y2="{y}" stroke="black" stroke-width="4"><title>wall</title></line>"#,
            lane_x[home] + 4.0,
            lane_x[home] + lane_w[home] - 4.0
        );
    }
    let fy = row_y(final_row) + 20.0;
    let end = if task.permanent {
        "permanent: stays when done"
    } else if task.replay {
        "replay: starts again"
    } else {
        "ends when done"
    };
    let _ = writeln!(
        s,
        r#"<circle cx="{cx}" cy="{fy}" r="11" fill="white" stroke="black" stroke-width="2"/><circle cx="{cx}" cy="{fy}" r="6" fill="black"><title>final state</title></circle><text x="{cx}" y="{}" text-anchor="middle">{end}</text>"#,
        fy + 26.0
    );
    // The flow down the Task's lane: initial → each set → final.
    let firsts: Vec<(f64, f64)> = (0..sets).map(|k| (cx, row_y(1 + 2 * k))).collect();
    let mut prev = (cx, row_y(0) + bh / 2.0 + 9.0);
    for (x, y) in firsts.iter().copied() {
        let _ = writeln!(
            s,
            r#"<line x1="{}" y1="{}" x2="{x}" y2="{y}" stroke="black" marker-end="url(#head)"/>"#,
            prev.0, prev.1
        );
        prev = (x, y + bh);
    }
    let _ = writeln!(
        s,
        r#"<line x1="{}" y1="{}" x2="{cx}" y2="{}" stroke="black" marker-end="url(#head)"/>"#,
        prev.0,
        prev.1,
        fy - 11.0
    );
}

/// An Action's or an EL's block.
fn block(s: &mut String, at: &Layout, b: &Block) {
    let (bw, bh) = (BW, BH);
    let (x, y) = (at.centre(b).0 - bw / 2.0, row_y(b.row));
    let title = crate::xml_text(&b.title);
    match b.kind {
        BlockKind::Action => {
            let _ = writeln!(
                s,
                r##"<g><title>Action {title}</title><rect x="{x}" y="{y}" width="{bw}" height="{bh}" fill="white" stroke="#1f4e79"/><rect x="{}" y="{y}" width="{}" height="16" rx="8" fill="#dde8f3" stroke="#1f4e79"/><text x="{}" y="{}" text-anchor="middle" font-size="8">{}</text><text x="{}" y="{}" text-anchor="middle" font-weight="bold">{title}</text><rect x="{}" y="{}" width="{}" height="16" rx="8" fill="#dde8f3" stroke="#1f4e79"/><text x="{}" y="{}" text-anchor="middle" font-size="8">{}</text></g>"##,
                x + 6.0,
                bw - 12.0,
                x + bw / 2.0,
                y + 11.0,
                crate::xml_text(&b.before.join(", ")),
                x + bw / 2.0,
                y + bh / 2.0 + 4.0,
                x + 6.0,
                y + bh - 16.0,
                bw - 12.0,
                x + bw / 2.0,
                y + bh - 5.0,
                crate::xml_text(&b.after.join(", ")),
            );
        }
        BlockKind::El => {
            let _ = writeln!(
                s,
                r##"<g><title>EL {title}</title><rect x="{x}" y="{}" width="{bw}" height="{}" rx="16" fill="#ffe9c2" stroke="#b36b00"/><text x="{}" y="{}" text-anchor="middle" font-weight="bold">{title}</text><text x="{}" y="{}" text-anchor="middle" font-size="8">{}</text></g>"##,
                y + 8.0,
                bh - 16.0,
                x + bw / 2.0,
                y + bh / 2.0,
                x + bw / 2.0,
                y + bh / 2.0 + 12.0,
                crate::xml_text(&b.before.join(", ")),
            );
        }
    }
}

/// An arrow between two blocks: an EL or Action adding (solid) or removing (dashed) another.
fn arrow(s: &mut String, at: &Layout, blocks: &[Block], a: &Arrow) {
    let (bw, bh) = (BW, BH);
    let (p, q) = (at.centre(&blocks[a.from]), at.centre(&blocks[a.to]));
    // From the side of the block facing the other one.
    let side = |c: (f64, f64), toward: (f64, f64)| {
        if (toward.0 - c.0).abs() < 1.0 {
            // One above the other: bottom to top.
            let down = if toward.1 > c.1 { 1.0 } else { -1.0 };
            (c.0, c.1 + down * (bh / 2.0 - 8.0))
        } else if toward.0 > c.0 {
            (c.0 + bw / 2.0, c.1)
        } else {
            (c.0 - bw / 2.0, c.1)
        }
    };
    let (a0, a1) = (side(p, q), side(q, p));
    let dash = if a.remove {
        r#" stroke-dasharray="5,4""#
    } else {
        ""
    };
    let _ = writeln!(
        s,
        r##"<path d="M{:.1},{:.1} C{:.1},{:.1} {:.1},{:.1} {:.1},{:.1}" fill="none" stroke="#333"{dash} marker-end="url(#head)"><title>{} {}</title></path>"##,
        a0.0,
        a0.1,
        (a0.0 + a1.0) / 2.0,
        a0.1,
        (a0.0 + a1.0) / 2.0,
        a1.1,
        a1.0,
        a1.1,
        if a.remove { "removes" } else { "adds" },
        crate::xml_text(&a.label)
    );
    if !a.label.is_empty() {
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" font-size="8" text-anchor="middle">{}</text>"#,
            (a0.0 + a1.0) / 2.0,
            (a0.1 + a1.1) / 2.0 - 3.0,
            crate::xml_text(&a.label)
        );
    }
}

/// `apctl diagram FILE [--pool P] [--out F]`: loads the Task and writes its graph.
pub fn run(
    file: &Path,
    pool: &str,
    out: Option<&Path>,
    library: Vec<std::path::PathBuf>,
) -> anyhow::Result<()> {
    let mut dirs = library;
    if let Some(dir) = file.parent().filter(|d| !d.as_os_str().is_empty()) {
        dirs.push(dir.to_path_buf());
    }
    let library = Library::new(dirs);
    let registry = crate::validate::registry();
    let mut loader = Loader::new(library.clone(), &registry);
    let doc = loader.load_file(file);
    if !loader.diagnostics().is_empty() {
        bail!("{}", loader.diagnostics().to_string().trim());
    }
    let Some(doc) = doc else {
        bail!("{}: nothing to draw", file.display());
    };
    let Document::Task(task) = &*doc else {
        bail!(
            "{} is not a Task (an Action or EL has no graph of its own)",
            file.display()
        );
    };
    let svg = svg(&library, &registry, task, pool);
    let out = out
        .map(Path::to_path_buf)
        .unwrap_or_else(|| file.with_extension("svg"));
    std::fs::write(&out, svg).with_context(|| format!("writing {}", out.display()))?;
    println!("{}", out.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn library() -> Library {
        Library::new([Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tasks/library")])
    }

    fn task(file: &str) -> Task {
        match load(&library(), &crate::validate::registry(), file).expect("loads") {
            Document::Task(t) => t,
            other => panic!("{other:?}"),
        }
    }

    fn titles(svg: &str, what: &str) -> Vec<String> {
        svg.split(&format!("<title>{what} "))
            .skip(1)
            .filter_map(|s| s.split("</title>").next())
            .map(str::to_string)
            .collect()
    }

    /// Fig. 7.14: "texture mapping a wall segment with exception" — the base pool's two sets with
    /// a wall between, the picture Actions its plans add, the PTU's Take image with its "human too
    /// close" EL, which adds Track human, whose "human too far" removes it.
    #[test]
    fn the_exception_task_draws_as_fig_7_14() {
        let t = task("TextureWallSegmentWithException.xml");
        let svg = svg(&library(), &crate::validate::registry(), &t, "base");
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        let lanes: Vec<&str> = ["base", "base (added)", "ptu (added)", "ELs"]
            .into_iter()
            .filter(|l| svg.contains(&format!(">{}</text>", crate::xml_text(l))))
            .collect();
        assert_eq!(lanes.len(), 4, "{svg}");
        assert_eq!(
            titles(&svg, "Action"),
            [
                "Compute image poses",
                "Take wall image",
                "Take image",
                "Track human",
                "Stitch texture"
            ]
        );
        assert_eq!(titles(&svg, "EL"), ["Human too close", "Human too far"]);
        assert_eq!(
            svg.matches("<title>wall</title>").count(),
            1,
            "two sets, one wall"
        );
        assert!(
            svg.contains("<title>initial state</title>")
                && svg.contains("<title>final state</title>")
        );
        // Adds are solid, removals dashed: the ELfinal RMs and "human too far"'s rmAction.
        assert!(svg.contains("<title>adds addAction</title>"));
        assert!(svg.contains("<title>removes rmAction</title>"));
        assert!(svg.matches("stroke-dasharray").count() >= 3);
    }

    /// Fig. 7.15: "greet humans" — a placeholder's EL adds two more ELs, one of which adds the
    /// greeting; the ELs point at one another (each EL drawn once).
    #[test]
    fn greet_humans_draws_its_chain_of_els_once_each() {
        let t = task("GreetHumans.xml");
        let svg = svg(&library(), &crate::validate::registry(), &t, "ptu");
        let mut els = titles(&svg, "EL");
        els.sort();
        assert_eq!(els, ["Human stopped", "Human too close", "Human too far"]);
        assert_eq!(
            titles(&svg, "Action"),
            ["Watch for visitors", "Greet human"]
        );
        assert!(svg.contains("<title>adds addEL</title>"));
        assert!(svg.contains("<title>removes rmEL</title>"));
    }
}
