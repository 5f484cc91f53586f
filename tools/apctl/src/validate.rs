//! `apctl validate <files or directories>`: loads every XML file with the validation the pools use
//! and prints each problem as `file:line:col: message`; the exit code is 1 when there is any.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use tasks::{Library, Loader, Registry};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Files, or directories whose *.xml files are all checked (not recursively).
    #[arg(required = true)]
    paths: Vec<PathBuf>,
    /// Another directory file references resolve in (the given directories, and the
    /// directories of the given files, always are).
    #[arg(long = "library", short = 'L')]
    library: Vec<PathBuf>,
}

/// Every kind the services register: what validation checks names against.
pub fn registry() -> Registry {
    let mut reg = Registry::new();
    executor::register_utasks(&mut reg);
    event_listener::register_el_kinds(&mut reg);
    reg
}

/// With a robot configuration named (`--config`, `$APCTL_CONFIG`), the pools the files name are
/// checked against that robot's Resources too.
pub fn run(args: &Args, robot: &crate::connect::RobotArgs) -> anyhow::Result<ExitCode> {
    let mut files = Vec::new();
    let mut library = Library::default();
    for path in &args.paths {
        if path.is_dir() {
            library.add_dir(path.clone());
            files.extend(xml_files(path)?);
        } else if path.is_file() {
            library.add_dir(parent(path));
            files.push(path.clone());
        } else {
            bail!("{}: no such file or directory", path.display());
        }
    }
    for dir in &args.library {
        if !dir.is_dir() {
            bail!("{}: --library needs a directory", dir.display());
        }
        library.add_dir(dir.clone());
    }
    let mut registry = registry();
    if (robot.config.is_some() || std::env::var_os(crate::connect::CONFIG_ENV).is_some())
        && let Some(table) = robot.target()?.resources
    {
        registry.set_pools(table.names().iter().map(|r| r.to_string()));
    }
    let mut loader = Loader::new(library, &registry);
    for file in &files {
        loader.load_file(file);
    }
    let problems = loader.into_diagnostics().into_sorted();
    for d in &problems {
        println!("{d}");
    }
    let files_with_problems = {
        let mut f: Vec<&Path> = problems.iter().map(|d| d.file.as_path()).collect();
        f.dedup();
        f.len()
    };
    eprintln!(
        "{} file(s) checked: {} problem(s) in {} file(s)",
        files.len(),
        problems.len(),
        files_with_problems
    );
    Ok(if problems.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

fn parent(file: &Path) -> PathBuf {
    match file.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

fn xml_files(dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))? {
        let path = entry?.path();
        if path.is_file() && path.extension().is_some_and(|e| e == "xml") {
            out.push(path);
        }
    }
    out.sort();
    Ok(out)
}
