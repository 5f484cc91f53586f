//! A robot's Resources in its configuration (thesis §5.1): the `[[resource]]` tables. Each
//! declares a name, the kind of HAL that moves it, what it rides on, and its pool's selection
//! settings; the launcher starts one pool (`pool-<name>`) and one executor (`executor-<name>`) per
//! Resource from them, and tells every service that needs it the whole table
//! (`--resources base=base,ptu=ptu@base`).

use serde::Deserialize;

use ipc_types::Resource;
use ipc_types::resources::{HalKind, ResourceSpec, Resources};

use crate::config::{Restart, Selection, Service};

/// One `[[resource]]` table.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResourceDecl {
    /// Its name (`base`, `ptu`, `arm`): the pool's, in Task files (`pool="arm"`) and on the wire.
    pub name: String,
    /// The kind of HAL that moves it: `base`, `ptu` or `arm`.
    pub kind: String,
    /// The Resource it rides on; none for the root (the base's pose).
    pub parent: Option<String>,
    /// The service that moves it; default: the service that runs the kind's HAL program
    /// (`base-control`, `ptu-control`, `arm-control`), if the robot has one.
    pub hal: Option<String>,
    /// How its pool weighs its candidates (§5.2); what is left out keeps the pool's default.
    pub selection: Option<Selection>,
    /// The CPUs its pool and executor run on (as a service's `cpus`).
    pub cpus: Option<Vec<u32>>,
}

/// Where `[[resource]]` number `index` (0-based) starts.
pub fn resource_pos(text: &str, index: usize) -> (usize, usize) {
    text.match_indices("[[resource]]")
        .nth(index)
        .map_or((1, 1), |(i, _)| crate::config::line_col(text, i))
}

/// The table the declarations make, or what is wrong with them (`file:line:col: …`).
pub fn table(decls: &[ResourceDecl], file: &str, text: &str) -> Result<Resources, Vec<String>> {
    let mut problems = Vec::new();
    let mut specs = Vec::new();
    for (i, d) in decls.iter().enumerate() {
        let (line, col) = resource_pos(text, i);
        let at = |m: String| format!("{file}:{line}:{col}: {m}");
        let name = Resource::new(&d.name).map_err(|e| at(e.to_string()));
        let hal = HalKind::parse(&d.kind).ok_or_else(|| {
            at(format!(
                "Resource `{}`: `kind` must be base, ptu or arm, not `{}`",
                d.name, d.kind
            ))
        });
        let parent = (d.parent.as_deref())
            .map(|p| Resource::new(p).map_err(|e| at(e.to_string())))
            .transpose();
        match (name, hal, parent) {
            (Ok(name), Ok(hal), Ok(parent)) => specs.push(ResourceSpec { name, hal, parent }),
            (n, h, p) => problems.extend([n.err(), h.err(), p.err()].into_iter().flatten()),
        }
        if let Some(sel) = &d.selection {
            problems.extend(
                sel.problems()
                    .into_iter()
                    .map(|p| at(format!("`{}`: {p}", d.name))),
            );
        }
        if let Some(cpus) = &d.cpus {
            crate::config::check_cpus(file, (line, col), &d.name, cpus, &mut problems);
        }
    }
    if !problems.is_empty() {
        return Err(problems);
    }
    if specs.is_empty() {
        return Ok(Resources::none());
    }
    Resources::new(specs).map_err(|e| {
        let (line, col) = resource_pos(text, 0);
        vec![format!("{file}:{line}:{col}: {e}")]
    })
}

/// The pool and executor services of each Resource, appended to `services`; each Resource's HAL
/// service told which Resource it moves (`--resource`), and the services marked `resources`
/// told the whole table. What cannot be done is a problem at the `[[resource]]` it concerns.
pub fn expand(
    decls: &[ResourceDecl],
    table: &Resources,
    with_world: bool,
    services: &mut Vec<Service>,
    at: impl Fn(usize) -> String,
) -> Vec<String> {
    let mut problems = Vec::new();
    let spec = table.spec();
    for s in services.iter_mut().filter(|s| s.resources) {
        s.args.extend(["--resources".to_string(), spec.clone()]);
    }
    for (i, (d, r)) in decls.iter().zip(table.iter()).enumerate() {
        let hal = match &d.hal {
            Some(h) => match services.iter().position(|s| &s.name == h) {
                Some(j) => Some(j),
                None => {
                    problems.push(format!(
                        "{}: Resource `{}` is moved by `{h}`, which is not a service of the robot",
                        at(i),
                        d.name
                    ));
                    None
                }
            },
            None => services.iter().position(|s| s.program == r.hal.program()),
        };
        if let Some(j) = hal {
            services[j]
                .args
                .extend(["--resource".to_string(), d.name.clone()]);
        }
        let hal_name = hal.map(|j| services[j].name.clone());
        for generated in resource_services(d, hal_name, with_world, &spec) {
            if services.iter().any(|s| s.name == generated.name) {
                problems.push(format!(
                    "{}: Resource `{}` starts the service `{}`, which the robot defines too",
                    at(i),
                    d.name,
                    generated.name
                ));
            }
            services.push(generated);
        }
    }
    problems
}

/// A Resource's executor and pool: the pool starts after its executor, the event-listener and
/// the Resource's HAL.
fn resource_services(
    d: &ResourceDecl,
    hal: Option<String>,
    with_world: bool,
    spec: &str,
) -> [Service; 2] {
    let name = &d.name;
    let args = vec![
        "--resource".to_string(),
        name.clone(),
        "--resources".to_string(),
        spec.to_string(),
    ];
    let base = Service {
        name: format!("executor-{name}"),
        program: "executor".into(),
        args,
        after: Vec::new(),
        restart: Restart::Always,
        library: false,
        state: false,
        world: with_world,
        time_scale: true,
        seed: true,
        resources: false,
        selection: None,
        cpus: d.cpus.clone(),
    };
    let mut after = vec![base.name.clone(), "event-listener".to_string()];
    after.extend(hal);
    let pool = Service {
        name: format!("pool-{name}"),
        program: "action-pool".into(),
        after,
        library: true,
        state: true,
        selection: d.selection,
        ..base.clone()
    };
    [base, pool]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decl(name: &str, kind: &str, parent: Option<&str>) -> ResourceDecl {
        ResourceDecl {
            name: name.into(),
            kind: kind.into(),
            parent: parent.map(Into::into),
            hal: None,
            selection: None,
            cpus: None,
        }
    }

    #[test]
    fn each_resource_starts_a_pool_and_an_executor_and_tells_its_hal_which_it_moves() {
        let decls = [decl("base", "base", None), decl("arm", "arm", Some("base"))];
        let table = table(&decls, "r.toml", "").expect("valid");
        assert_eq!(table.spec(), "base=base,arm=arm@base");
        let hal = Service {
            name: "base-control".into(),
            program: "base-control".into(),
            ..resource_services(&decls[0], None, false, "")[0].clone()
        };
        let mut services = vec![hal];
        let problems = expand(&decls, &table, true, &mut services, |i| format!("#{i}"));
        assert!(problems.is_empty(), "{problems:?}");
        let names: Vec<&str> = services.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "base-control",
                "executor-base",
                "pool-base",
                "executor-arm",
                "pool-arm"
            ]
        );
        assert!(
            services[0]
                .args
                .ends_with(&["--resource".into(), "base".into()])
        );
        assert_eq!(
            services[2].after,
            ["executor-base", "event-listener", "base-control"]
        );
        assert_eq!(
            services[4].after,
            ["executor-arm", "event-listener"],
            "no arm HAL"
        );
        assert_eq!(
            services[4].args,
            ["--resource", "arm", "--resources", "base=base,arm=arm@base"]
        );
        assert!(services[4].library && services[4].state && services[4].world);
    }

    #[test]
    fn bad_declarations_are_refused_at_their_table() {
        let text =
            "robot = \"r\"\n\n[[resource]]\nname = \"base\"\n\n[[resource]]\nname = \"Arm\"\n";
        let decls = [
            decl("base", "wheel", None),
            decl("Arm", "arm", Some("base")),
        ];
        let e = table(&decls, "r.toml", text).expect_err("refused");
        assert_eq!(e.len(), 2, "{e:?}");
        assert!(
            e[0].starts_with("r.toml:3:1: Resource `base`: `kind` must be"),
            "{e:?}"
        );
        assert!(
            e[1].starts_with("r.toml:6:1: `Arm` is no Resource name"),
            "{e:?}"
        );
        let orphan = [decl("ptu", "ptu", Some("base"))];
        let e = table(&orphan, "r.toml", text).expect_err("refused");
        assert!(
            e[0].contains("rides on `base`, which is not declared before it"),
            "{e:?}"
        );
    }
}
