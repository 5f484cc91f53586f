//! The robot configuration (thesis §6.2.1: "the common configuration file" describes the structure
//! of the system): the robot's name, its iceoryx2 domain, where its files are, and the services to
//! start with their arguments, dependencies and restart policies. Read in two stages: raw TOML with
//! unknown keys refused, then checks that report every problem with `file:line:col`.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::resources::ResourceDecl;
use ipc_types::resources::Resources;

/// When a stopped service is started again.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Restart {
    Never,
    #[default]
    OnFailure,
    Always,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    pub prefix: String,
    pub root: PathBuf,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Paths {
    /// Library directories Tasks, Actions and ELs resolve in (relative to the working directory).
    pub library: Vec<PathBuf>,
    /// Where pools keep their state.
    pub state: PathBuf,
}

/// Restarts allowed within a window before a service is given up as failed.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Intensity {
    pub restarts: u32,
    pub seconds: f64,
}

impl Default for Intensity {
    fn default() -> Self {
        Self {
            restarts: 5,
            seconds: 30.0,
        }
    }
}

/// How long a service that exited waits before it starts again: `first_s`, doubled at each
/// restart up to `cap_s`; a service that ran `healthy_after_s` starts again from `first_s`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Backoff {
    pub first_s: f64,
    pub cap_s: f64,
    pub healthy_after_s: f64,
}

impl Default for Backoff {
    fn default() -> Self {
        Self {
            first_s: 0.25,
            cap_s: 8.0,
            healthy_after_s: 10.0,
        }
    }
}

/// How an Action pool weighs its candidates (thesis §5.2, eq. 5.1): the `[service.selection]`
/// table of an `action-pool` service. What is left out keeps the pool's default.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Selection {
    /// Added to a Task's priority when its first Action executes, to keep the focus on it
    /// (default 0.05).
    pub focus_raise: Option<f64>,
    /// Added to an Action's priority per second of robot time it has waited, so that waiting
    /// Actions are done in the end (default 0: off).
    pub aging_per_s: Option<f64>,
    /// The static estimate of the running Action's wind-up, `[t_w, v_w]` in s and s² (default
    /// `[1.0, 0.25]`): what pre-empting it would cost, so an equal candidate does not swap in.
    pub wind_up: Option<[f64; 2]>,
}

impl Selection {
    /// The `action-pool` arguments that carry these values.
    pub fn args(&self) -> Vec<String> {
        let mut out = Vec::new();
        if let Some(f) = self.focus_raise {
            out.extend(["--focus-raise".to_string(), f.to_string()]);
        }
        if let Some(a) = self.aging_per_s {
            out.extend(["--aging-per-s".to_string(), a.to_string()]);
        }
        if let Some([t, v]) = self.wind_up {
            out.extend(["--wind-up".to_string(), format!("{t},{v}")]);
        }
        out
    }

    /// What is wrong with these values, if anything.
    pub(crate) fn problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        let mut check = |name: &str, v: f64, max: f64| {
            if !(v.is_finite() && (0.0..=max).contains(&v)) {
                out.push(format!(
                    "`selection.{name}` must lie between 0 and {max}, not {v}"
                ));
            }
        };
        if let Some(f) = self.focus_raise {
            check("focus_raise", f, 100.0);
        }
        if let Some(a) = self.aging_per_s {
            check("aging_per_s", a, 100.0);
        }
        if let Some([t, v]) = self.wind_up {
            check("wind_up[0]", t, 1e6);
            check("wind_up[1]", v, 1e12);
        }
        out
    }
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Service {
    pub name: String,
    /// A binary of this workspace, found beside `ap-launch`.
    pub program: String,
    #[serde(default)]
    pub args: Vec<String>,
    /// Services that start first (and stop after this one).
    #[serde(default)]
    pub after: Vec<String>,
    #[serde(default)]
    pub restart: Restart,
    /// Whether the service takes `--library` and `--state-dir` from `[paths]`.
    #[serde(default)]
    pub library: bool,
    #[serde(default)]
    pub state: bool,
    /// Whether the service takes `--world` (the robot's world file or map).
    #[serde(default)]
    pub world: bool,
    /// Whether the service takes `--time-scale` (it follows the simulator's pace).
    #[serde(default)]
    pub time_scale: bool,
    /// Whether the service takes `--seed` (the robot's `seed`: one number makes a whole run's
    /// random choices, the simulated world's and the pools', again).
    #[serde(default)]
    pub seed: bool,
    /// Whether the service takes `--resources` (the robot's Resource table, from its
    /// `[[resource]]` tables).
    #[serde(default)]
    pub resources: bool,
    /// An Action pool's selection tunables (`[service.selection]`; `action-pool` only).
    #[serde(default)]
    pub selection: Option<Selection>,
    /// The CPUs the service runs on (its Linux affinity, set before it starts); unset: any.
    /// Services that hand a reaction on, one to the next, on one CPU wake each other there with
    /// the sender's caches warm (docs/reaction-chain.md). Numbers this machine does not have
    /// are left out when the service starts; with none left it runs on any.
    #[serde(default)]
    pub cpus: Option<Vec<u32>>,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Robot {
    pub robot: String,
    pub description: Option<String>,
    pub domain: Domain,
    pub paths: Paths,
    /// The world file: the simulator's world, and the map base-control plans in.
    pub world: Option<PathBuf>,
    /// Simulated seconds per wall-clock second (1: real time).
    #[serde(default = "default_time_scale")]
    pub time_scale: f64,
    /// The seed of the services marked `seed = true`.
    #[serde(default = "default_seed")]
    pub seed: u64,
    #[serde(default)]
    pub intensity: Intensity,
    #[serde(default)]
    pub backoff: Backoff,
    /// Seconds a service has between SIGTERM and SIGKILL.
    #[serde(default = "default_grace")]
    pub stop_grace_s: f64,
    /// The robot's Resources (`[[resource]]`): the launcher starts a pool and an executor for
    /// each (README, "Launching a robot").
    #[serde(rename = "resource", default)]
    pub resources: Vec<ResourceDecl>,
    /// The services to start: those of `[[service]]`, then each Resource's executor and pool,
    /// then the bridge when `[bridge]` is there.
    #[serde(rename = "service", default)]
    pub services: Vec<Service>,
    /// The robot's bridge to other hosts (`[bridge]`; docs/bridge.md): the launcher starts
    /// `ap-bridge` with it.
    pub bridge: Option<Bridge>,
    /// The Resource table `resources` make, as every process of the robot reads it.
    #[serde(skip)]
    pub table: Resources,
}

/// `[bridge]`: how the robot's services reach other hosts over Zenoh (docs/bridge.md). Unset
/// keys take `ap-bridge`'s defaults: listen on loopback only, no scouting, status, listings and
/// events exported read-only, no command accepted.
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bridge {
    /// Zenoh endpoints to listen on (`tcp/0.0.0.0:7447`, `tls/host:7448`).
    #[serde(default)]
    pub listen: Vec<String>,
    /// Other hosts' bridges to connect to.
    #[serde(default)]
    pub connect: Vec<String>,
    /// Find peers by multicast scouting too.
    #[serde(default)]
    pub scouting: bool,
    /// This robot's services readable from other hosts, as patterns after `ap/<robot>/`.
    #[serde(default)]
    pub export: Vec<String>,
    /// This robot's command channels writable from other hosts (needs `zenoh_config` that
    /// authenticates every peer).
    #[serde(default)]
    pub accept: Vec<String>,
    /// Other robots whose services are mirrored here (their pools' names in remote Actions).
    #[serde(default)]
    pub import: Vec<String>,
    /// A Zenoh configuration file (JSON5): TLS certificates, users and passwords.
    pub zenoh_config: Option<PathBuf>,
}

impl Bridge {
    /// `ap-bridge`'s arguments for this table.
    pub fn args(&self) -> Vec<String> {
        let mut a = Vec::new();
        let mut each = |flag: &str, values: &[String]| {
            for v in values {
                a.extend([format!("--{flag}"), v.clone()]);
            }
        };
        each("listen", &self.listen);
        each("connect", &self.connect);
        each("export", &self.export);
        each("accept", &self.accept);
        each("import", &self.import);
        if self.scouting {
            a.push("--scouting".into());
        }
        if let Some(z) = &self.zenoh_config {
            a.extend(["--zenoh-config".into(), z.display().to_string()]);
        }
        a
    }

    /// The launcher's service for it.
    fn service(&self) -> Service {
        Service {
            name: "bridge".into(),
            program: "ap-bridge".into(),
            args: self.args(),
            after: Vec::new(),
            restart: Restart::Always,
            library: false,
            state: false,
            world: false,
            time_scale: false,
            seed: false,
            resources: true,
            selection: None,
            cpus: None,
        }
    }
}

fn default_grace() -> f64 {
    3.0
}

fn default_time_scale() -> f64 {
    1.0
}

fn default_seed() -> u64 {
    1
}

/// Programs a configuration may start.
pub const PROGRAMS: &[&str] = &[
    "action-pool",
    "executor",
    "event-listener",
    "world-model",
    "sim",
    "base-control",
    "ptu-control",
    "arm-control",
    "leg-detector",
    "pose-forwarder",
    "object-search",
    "ap-bridge",
];

/// CPU numbers a `cpus` list may hold: the size of the set `sched_setaffinity(2)` takes.
pub const MAX_CPUS: u32 = 1024;

/// Every problem of a configuration, as `file:line:col: message`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}", .0.join("\n"))]
pub struct ConfigError(pub Vec<String>);

/// Sets `key.path=value` in `table`.
fn set(table: &mut toml::Table, o: &str) -> Result<(), String> {
    let (key, raw) = o.split_once('=').ok_or("not KEY=VALUE")?;
    let value = toml::from_str::<toml::Table>(&format!("v = {raw}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.to_string()));
    let mut parts: Vec<&str> = key.trim().split('.').collect();
    let last = parts.pop().ok_or("empty key")?;
    let mut t = table;
    for p in parts {
        t = t
            .entry(p)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or_else(|| format!("`{p}` is not a table"))?;
    }
    t.insert(last.to_string(), value);
    Ok(())
}

pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let head = &text[..offset.min(text.len())];
    let line = head.matches('\n').count() + 1;
    let col = head.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// Where `[[service]]` number `index` (0-based) starts, for messages about it.
fn service_pos(text: &str, index: usize) -> (usize, usize) {
    text.match_indices("[[service]]")
        .nth(index)
        .map_or((1, 1), |(i, _)| line_col(text, i))
}

/// Where `key = …` stands in `[[service]]` number `index`, else where the service starts.
fn service_key_pos(text: &str, index: usize, key: &str) -> (usize, usize) {
    let starts: Vec<usize> = text.match_indices("[[service]]").map(|(i, _)| i).collect();
    let Some(&start) = starts.get(index) else {
        return (1, 1);
    };
    let end = starts.get(index + 1).copied().unwrap_or(text.len());
    let mut at = start;
    for line in text[start..end].split_inclusive('\n') {
        let t = line.trim_start();
        if t.strip_prefix(key)
            .is_some_and(|rest| rest.trim_start().starts_with('='))
        {
            return line_col(text, at + (line.len() - t.len()));
        }
        at += line.len();
    }
    line_col(text, start)
}

impl Robot {
    /// Loads `path` with `overrides` (`key.path=value`, the value in TOML syntax or a bare
    /// string) applied first, e.g. `time_scale=10` or `domain.root=/tmp/run`.
    pub fn load_with(path: &Path, overrides: &[String]) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| ConfigError(vec![format!("{}: {e}", path.display())]))?;
        if overrides.is_empty() {
            return Self::parse(&text, path);
        }
        let file = path.display();
        let mut table: toml::Table = toml::from_str(&text).map_err(|e| {
            let (line, col) = e.span().map_or((1, 1), |s| line_col(&text, s.start));
            ConfigError(vec![format!("{file}:{line}:{col}: {}", e.message())])
        })?;
        for o in overrides {
            set(&mut table, o).map_err(|m| ConfigError(vec![format!("--set {o}: {m}")]))?;
        }
        let robot: Robot = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| {
                ConfigError(vec![format!("{file} with --set: {}", e.message())])
            })?;
        robot.check(&text, path)
    }

    pub fn parse(text: &str, path: &Path) -> Result<Self, ConfigError> {
        let file = path.display();
        let robot: Robot = toml::from_str(text).map_err(|e| {
            let (line, col) = e.span().map_or((1, 1), |s| line_col(text, s.start));
            ConfigError(vec![format!("{file}:{line}:{col}: {}", e.message())])
        })?;
        robot.check(text, path)
    }

    /// The checks after reading; `${root}` in paths and arguments becomes the domain's root.
    fn check(mut self, text: &str, path: &Path) -> Result<Self, ConfigError> {
        let file = path.display().to_string();
        self.expand_root();
        let mut problems = Vec::new();
        if ipc_types::services::ServiceNames::new(&self.robot).is_err() {
            problems.push(format!(
                "{file}:1:1: robot name `{}` must be letters, digits, `-` or `_`",
                self.robot
            ));
        }
        let declared = self.services.len();
        if let Some(b) = &self.bridge {
            if self.services.iter().any(|s| s.program == "ap-bridge") {
                problems.push(format!(
                    "{file}:1:1: `ap-bridge` is started from the `[bridge]` table; remove its `[[service]]`"
                ));
            }
            let expanded = b.zenoh_config.as_ref().map(|z| {
                PathBuf::from(
                    z.to_string_lossy()
                        .replace("${root}", &self.domain.root.to_string_lossy()),
                )
            });
            let mut b = b.clone();
            b.zenoh_config = expanded;
            self.bridge = Some(b.clone());
            self.services.push(b.service());
        }
        self.add_resources(&file, text, &mut problems);
        let robot = self;
        let names: Vec<&str> = robot.services.iter().map(|s| s.name.as_str()).collect();
        let mut seen = BTreeSet::new();
        for (i, s) in robot.services.iter().enumerate().take(declared) {
            if !seen.insert(s.name.as_str()) {
                let (line, col) = service_pos(text, i);
                problems.push(format!(
                    "{file}:{line}:{col}: service `{}` is defined twice",
                    s.name
                ));
            }
            s.check(&file, text, i, &names, &mut problems);
        }
        robot.check_whole(&file, &mut problems);
        if problems.is_empty() {
            Ok(robot)
        } else {
            Err(ConfigError(problems))
        }
    }

    /// The Resource table, and each Resource's pool and executor after the declared services.
    /// A pool or executor declared as a `[[service]]` (a configuration written before Resources
    /// were declared) is refused with what to write instead.
    fn add_resources(&mut self, file: &str, text: &str, problems: &mut Vec<String>) {
        for (i, s) in self.services.iter().enumerate() {
            if s.program == "action-pool" || s.program == "executor" {
                let (line, col) = service_pos(text, i);
                problems.push(format!(
                    "{file}:{line}:{col}: `{}`: pools and executors are started from the robot's `[[resource]]` tables; declare the Resource instead (`[[resource]]` with `name`, `kind` and its `selection`; README, \"Launching a robot\")",
                    s.name
                ));
            }
        }
        match crate::resources::table(&self.resources, file, text) {
            Ok(t) => self.table = t,
            Err(p) => return problems.extend(p),
        }
        let at = |i: usize| {
            let (line, col) = crate::resources::resource_pos(text, i);
            format!("{file}:{line}:{col}")
        };
        let with_world = self.world.is_some();
        problems.extend(crate::resources::expand(
            &self.resources,
            &self.table,
            with_world,
            &mut self.services,
            at,
        ));
    }

    /// `${root}` in the paths and the services' arguments made the domain's root.
    fn expand_root(&mut self) {
        let root = self.domain.root.to_string_lossy().into_owned();
        let expand = |p: &mut PathBuf| {
            let s = p.to_string_lossy();
            if s.contains("${root}") {
                *p = PathBuf::from(s.replace("${root}", &root));
            }
        };
        expand(&mut self.paths.state);
        self.paths.library.iter_mut().for_each(expand);
        if let Some(w) = &mut self.world {
            expand(w);
        }
        for s in &mut self.services {
            for a in &mut s.args {
                *a = a.replace("${root}", &root);
            }
        }
    }

    /// The checks of the robot as a whole: a world for the services that take one, the time
    /// scale, `[backoff]`, `[intensity]`, and `after` lists without a cycle.
    fn check_whole(&self, file: &str, problems: &mut Vec<String>) {
        let robot = self;
        if robot.world.is_none() && robot.services.iter().any(|s| s.world) {
            problems.push(format!(
                "{file}:1:1: a service takes `world`, but the robot names no `world` file"
            ));
        }
        if robot.time_scale.is_nan() || robot.time_scale <= 0.0 {
            problems.push(format!("{file}:1:1: `time_scale` must be positive"));
        }
        let b = robot.backoff;
        if [b.first_s, b.cap_s, b.healthy_after_s]
            .iter()
            .any(|x| x.is_nan() || *x < 0.0)
            || b.cap_s < b.first_s
        {
            problems.push(format!(
                "{file}:1:1: `[backoff]` times must be non-negative, with `cap_s` ≥ `first_s`"
            ));
        }
        if robot.intensity.seconds.is_nan() || robot.intensity.seconds < 0.0 {
            problems.push(format!(
                "{file}:1:1: `intensity.seconds` must be non-negative"
            ));
        }
        if robot.start_order().is_none() {
            problems.push(format!(
                "{file}:1:1: the services' `after` lists form a cycle"
            ));
        }
    }

    /// Indices of the services in an order that starts each after what it depends on.
    pub fn start_order(&self) -> Option<Vec<usize>> {
        let mut order = Vec::new();
        let mut placed = vec![false; self.services.len()];
        while order.len() < self.services.len() {
            let before = order.len();
            for (i, s) in self.services.iter().enumerate() {
                if placed[i] {
                    continue;
                }
                let ready = s.after.iter().all(|d| {
                    self.services
                        .iter()
                        .position(|x| &x.name == d)
                        .is_none_or(|j| placed[j])
                });
                if ready {
                    placed[i] = true;
                    order.push(i);
                }
            }
            if order.len() == before {
                return None;
            }
        }
        Some(order)
    }
}

impl Service {
    /// The checks of service `i` (its table in `text`): a known program, a `selection` only on
    /// a pool, `cpus`, `seed`, and `after` naming services of the robot.
    fn check(&self, file: &str, text: &str, i: usize, names: &[&str], problems: &mut Vec<String>) {
        let s = self;
        let (line, col) = service_pos(text, i);
        if !PROGRAMS.contains(&s.program.as_str()) {
            problems.push(format!(
                "{file}:{line}:{col}: `{}` is no ActionPool program (known: {})",
                s.program,
                PROGRAMS.join(", ")
            ));
        }
        if let Some(sel) = &s.selection {
            if s.program != "action-pool" {
                problems.push(format!(
                        "{file}:{line}:{col}: `{}` has a `selection`, which only an `action-pool` takes",
                        s.name
                    ));
            }
            for p in sel.problems() {
                problems.push(format!("{file}:{line}:{col}: `{}`: {p}", s.name));
            }
        }
        if let Some(cpus) = &s.cpus {
            check_cpus(
                file,
                service_key_pos(text, i, "cpus"),
                &s.name,
                cpus,
                problems,
            );
        }
        if s.seed && s.args.iter().any(|a| a == "--seed") {
            problems.push(format!(
                "{file}:{line}:{col}: `{}` takes the robot's `seed`; give no `--seed` in its args",
                s.name
            ));
        }
        for dep in &s.after {
            if !names.contains(&dep.as_str()) {
                problems.push(format!(
                    "{file}:{line}:{col}: `{}` starts after `{dep}`, which is not defined",
                    s.name
                ));
            }
        }
    }
}

/// A service's (or a Resource's) `cpus`, given where they stand: not empty, each CPU once and
/// one Linux can number.
pub(crate) fn check_cpus(
    file: &str,
    (line, col): (usize, usize),
    name: &str,
    cpus: &[u32],
    problems: &mut Vec<String>,
) {
    let mut each = BTreeSet::new();
    if cpus.is_empty() {
        problems.push(format!(
            "{file}:{line}:{col}: `{}` has an empty `cpus` list (leave it out to run on any CPU)",
            name
        ));
    }
    for &c in cpus {
        if c >= MAX_CPUS {
            problems.push(format!(
                            "{file}:{line}:{col}: `{}`: CPU {c} in `cpus` is past the last one Linux numbers ({})",
                            name,
                            MAX_CPUS - 1
                        ));
        } else if !each.insert(c) {
            problems.push(format!(
                "{file}:{line}:{col}: `{}`: CPU {c} is twice in `cpus`",
                name
            ));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
robot = "test"
[domain]
prefix = "ap_test"
root = "/tmp/ap_test"
[paths]
library = ["tasks/library"]
state = "/tmp/ap_test/state"

[[service]]
name = "event-listener"
program = "event-listener"
args = ["--log", "info"]
after = ["base-control"]

[[service]]
name = "base-control"
program = "base-control"
args = ["--model", "mary"]
restart = "always"

[[resource]]
name = "base"
kind = "base"
"#;

    fn service<'a>(r: &'a Robot, name: &str) -> &'a Service {
        r.services.iter().find(|s| s.name == name).expect(name)
    }

    #[test]
    fn services_start_after_what_they_depend_on() {
        let r = Robot::parse(GOOD, Path::new("r.toml")).expect("valid");
        let order: Vec<&str> = (r.start_order().expect("no cycle").into_iter())
            .map(|i| r.services[i].name.as_str())
            .collect();
        assert_eq!(
            order,
            [
                "base-control",
                "executor-base",
                "event-listener",
                "pool-base"
            ]
        );
        assert_eq!(r.services[1].restart, Restart::Always);
        assert_eq!(r.services[0].restart, Restart::OnFailure);
    }

    /// §5.1: a Resource declared in the configuration is a pool and an executor, started after
    /// its HAL, which is told which Resource it moves.
    #[test]
    fn a_declared_resource_starts_its_pool_and_executor() {
        let r = Robot::parse(GOOD, Path::new("r.toml")).expect("valid");
        assert_eq!(r.table.spec(), "base=base");
        let pool = service(&r, "pool-base");
        assert_eq!(pool.program, "action-pool");
        assert_eq!(
            pool.args,
            ["--resource", "base", "--resources", "base=base"]
        );
        assert_eq!(
            pool.after,
            ["executor-base", "event-listener", "base-control"]
        );
        assert!(pool.seed && pool.library && pool.state);
        assert_eq!(service(&r, "executor-base").program, "executor");
        assert_eq!(
            service(&r, "base-control").args,
            ["--model", "mary", "--resource", "base"]
        );
        let told = GOOD.replace("after = [\"base-control\"]", "resources = true");
        let r = Robot::parse(&told, Path::new("r.toml")).expect("valid");
        assert_eq!(
            service(&r, "event-listener").args,
            ["--log", "info", "--resources", "base=base"]
        );
    }

    #[test]
    fn a_pool_declared_as_a_service_is_refused_with_what_to_write_instead() {
        let old = format!(
            "{GOOD}\n[[service]]\nname = \"pool-ptu\"\nprogram = \"action-pool\"\nargs = [\"--resource\", \"ptu\"]\n"
        );
        let e = Robot::parse(&old, Path::new("r.toml")).expect_err("refused");
        assert!(
            e.0[0].starts_with("r.toml:26:1: `pool-ptu`: pools and executors are started from the robot's `[[resource]]` tables"),
            "{e}"
        );
        let twice = format!("{GOOD}\n[[resource]]\nname = \"base\"\nkind = \"ptu\"\n");
        let e = Robot::parse(&twice, Path::new("r.toml")).expect_err("refused");
        assert!(e.0[0].contains("declared twice"), "{e}");
        let unmoved = GOOD.replace("kind = \"base\"", "kind = \"base\"\nhal = \"wheels\"");
        let e = Robot::parse(&unmoved, Path::new("r.toml")).expect_err("refused");
        assert!(
            e.0[0].starts_with(
                "r.toml:22:1: Resource `base` is moved by `wheels`, which is not a service"
            ),
            "{e}"
        );
    }

    #[test]
    fn an_unknown_key_is_refused_at_its_line() {
        let bad = GOOD.replace(
            "restart = \"always\"",
            "restart = \"always\"\ncolour = \"red\"",
        );
        let e = Robot::parse(&bad, Path::new("r.toml")).expect_err("refused");
        assert!(
            e.0[0].starts_with("r.toml:21:1: unknown field `colour`"),
            "{e}"
        );
    }

    #[test]
    fn every_problem_is_reported() {
        let bad = GOOD
            .replace("program = \"base-control\"", "program = \"rm\"")
            .replace("after = [\"base-control\"]", "after = [\"nothing\"]");
        let e = Robot::parse(&bad, Path::new("r.toml")).expect_err("refused");
        assert_eq!(e.0.len(), 2, "{e}");
        assert!(
            e.0.iter()
                .any(|m| m.contains("`rm` is no ActionPool program"))
        );
        assert!(
            e.0.iter()
                .any(|m| m.starts_with("r.toml:10:1:") && m.contains("`nothing`"))
        );
    }

    /// §5.2: a pool's focus raise, aging and wind-up estimate come from its robot's
    /// configuration, as the pool's arguments.
    #[test]
    fn a_pools_selection_tunables_become_its_arguments() {
        let with = format!(
            "{GOOD}[resource.selection]\nfocus_raise = 0.2\naging_per_s = 0.01\nwind_up = [2.0, 0.5]\n"
        );
        let r = Robot::parse(&with, Path::new("r.toml")).expect("valid");
        let sel = service(&r, "pool-base").selection.expect("a selection");
        assert_eq!(
            sel.args(),
            [
                "--focus-raise",
                "0.2",
                "--aging-per-s",
                "0.01",
                "--wind-up",
                "2,0.5"
            ]
        );
        assert_eq!(service(&r, "executor-base").selection, None);
        assert!(Selection::default().args().is_empty());
    }

    #[test]
    fn bad_selection_tunables_are_refused_at_their_resource() {
        let bad = format!("{GOOD}[resource.selection]\naging_per_s = -1\n");
        let e = Robot::parse(&bad, Path::new("r.toml")).expect_err("refused");
        assert!(
            e.0[0].starts_with(
                "r.toml:22:1: `base`: `selection.aging_per_s` must lie between 0 and 100"
            ),
            "{e}"
        );
        let misplaced = GOOD.replace(
            "restart = \"always\"",
            "restart = \"always\"\n[service.selection]\nfocus_raise = 0.1",
        );
        let e = Robot::parse(&misplaced, Path::new("r.toml")).expect_err("refused");
        assert!(e.0[0].contains("only an `action-pool` takes"), "{e}");
        let unknown = format!("{GOOD}[resource.selection]\nfocus = 0.1\n");
        let e = Robot::parse(&unknown, Path::new("r.toml")).expect_err("refused");
        assert!(
            e.0[0].starts_with("r.toml:26:1: unknown field `focus`"),
            "{e}"
        );
    }

    /// A service's `cpus` reach the launcher; an empty list, a repeated CPU or one past what
    /// Linux numbers is refused at the `cpus` line.
    #[test]
    fn a_services_cpus_are_read_and_bad_ones_refused_at_their_line() {
        let with = GOOD.replace(
            "restart = \"always\"",
            "restart = \"always\"\ncpus = [1, 0]",
        );
        let r = Robot::parse(&with, Path::new("r.toml")).expect("valid");
        assert_eq!(r.services[1].cpus.as_deref(), Some(&[1, 0][..]));
        assert_eq!(r.services[0].cpus, None);
        for (list, says) in [
            ("[]", "an empty `cpus` list"),
            ("[1, 1]", "CPU 1 is twice in `cpus`"),
            (
                "[0, 1024]",
                "CPU 1024 in `cpus` is past the last one Linux numbers (1023)",
            ),
        ] {
            let bad = GOOD.replace(
                "restart = \"always\"",
                &format!("restart = \"always\"\n  cpus = {list}"),
            );
            let e = Robot::parse(&bad, Path::new("r.toml")).expect_err("refused");
            assert_eq!(e.0.len(), 1, "{e}");
            assert!(
                e.0[0].starts_with("r.toml:21:3: `base-control`") && e.0[0].contains(says),
                "{list}: {e}"
            );
        }
        let negative = GOOD.replace("restart = \"always\"", "restart = \"always\"\ncpus = [-1]");
        let e = Robot::parse(&negative, Path::new("r.toml")).expect_err("refused");
        assert!(e.0[0].starts_with("r.toml:21:"), "{e}");
        let pinned = format!("{GOOD}cpus = [1]\n");
        let r = Robot::parse(&pinned, Path::new("r.toml")).expect("valid");
        assert_eq!(service(&r, "pool-base").cpus.as_deref(), Some(&[1][..]));
        assert_eq!(service(&r, "executor-base").cpus.as_deref(), Some(&[1][..]));
    }

    #[test]
    fn a_dependency_cycle_is_refused() {
        let bad = GOOD.replace(
            "restart = \"always\"",
            "restart = \"always\"\nafter = [\"event-listener\"]",
        );
        assert!(Robot::parse(&bad, Path::new("r.toml")).is_err());
    }

    /// One `seed` for the robot reaches the services that take it; a service that takes it may
    /// not give its own `--seed` as well.
    #[test]
    fn the_robots_seed_is_one_setting_and_its_services_take_no_seed_of_their_own() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/rolloottori.toml");
        let r = Robot::load_with(&path, &["seed=7".into()]).expect("valid");
        assert_eq!(r.seed, 7);
        let seeded: Vec<&str> = r
            .services
            .iter()
            .filter(|s| s.seed)
            .map(|s| s.name.as_str())
            .collect();
        for name in [
            "sim",
            "pool-base",
            "pool-ptu",
            "executor-base",
            "event-listener",
        ] {
            assert!(seeded.contains(&name), "{name} takes the seed: {seeded:?}");
        }
        let both = GOOD.replace(
            "args = [\"--log\", \"info\"]",
            "args = [\"--seed\", \"3\"]\nseed = true",
        );
        assert_ne!(both, GOOD);
        let e = Robot::parse(&both, Path::new("r.toml")).expect_err("two seeds");
        assert!(
            e.to_string().contains(
                "r.toml:10:1: `event-listener` takes the robot's `seed`; give no `--seed`"
            ),
            "{e}"
        );
    }

    #[test]
    fn the_shipped_robots_are_valid() {
        for robot in ["rolloottori", "mary"] {
            let path = Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("robots")
                .join(format!("{robot}.toml"));
            let r = Robot::load_with(&path, &[]).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(r.robot, robot);
        }
    }

    #[test]
    fn overrides_apply_before_the_checks_and_root_follows_the_domain() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/rolloottori.toml");
        let r = Robot::load_with(
            &path,
            &["time_scale=10".into(), "domain.root=/tmp/run-7".into()],
        )
        .expect("valid");
        assert_eq!(r.time_scale, 10.0);
        assert_eq!(r.paths.state, PathBuf::from("/tmp/run-7/state"));
        let wm = r
            .services
            .iter()
            .find(|s| s.name == "world-model")
            .expect("wm");
        assert_eq!(wm.args, ["--db", "/tmp/run-7/world.db"]);
        let e = Robot::load_with(&path, &["time_scale=-1".into()]).expect_err("refused");
        assert!(e.to_string().contains("time_scale"), "{e}");
        let e = Robot::load_with(&path, &["nonsense=1".into()]).expect_err("refused");
        assert!(e.to_string().contains("nonsense"), "{e}");
    }
}
