//! The independent reader of recordings (`e2e/independent-reader/`): MCAP's own TypeScript
//! reader and Foxglove's published JSON Schemas, installed by npm into a directory of their own
//! the first time a test asks. Where node or npm is missing or the packages cannot be installed,
//! the check is skipped and says why.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Where the reader's packages are installed (kept between runs; reinstalled when
/// `package.json` changes).
fn install_dir() -> PathBuf {
    std::env::temp_dir().join("actionpool-independent-reader")
}

/// Installs the reader; its directory, or why it could not be.
fn install() -> Result<PathBuf, String> {
    let source = crate::repo().join("e2e/independent-reader");
    let dir = install_dir();
    let package = std::fs::read(source.join("package.json")).map_err(|e| e.to_string())?;
    std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    std::fs::copy(source.join("check.mjs"), dir.join("check.mjs")).map_err(|e| e.to_string())?;
    let installed = std::fs::read(dir.join("package.json")).ok();
    if installed.as_deref() == Some(package.as_slice()) && dir.join("node_modules").is_dir() {
        return Ok(dir);
    }
    std::fs::write(dir.join("package.json"), &package).map_err(|e| e.to_string())?;
    let out = Command::new("npm")
        .args(["install", "--no-audit", "--no-fund", "--silent"])
        .current_dir(&dir)
        .output()
        .map_err(|e| format!("npm: {e}"))?;
    if !out.status.success() {
        let _ = std::fs::remove_file(dir.join("package.json"));
        return Err(format!(
            "npm install failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    Ok(dir)
}

/// What the independent reader says of `file` (its JSON report, and whether it found the file
/// whole and every Foxglove message valid), or `None` when it cannot run here (said on stderr).
pub fn read(file: &Path) -> Option<(bool, serde_json::Value)> {
    let dir = match install() {
        Ok(d) => d,
        Err(why) => {
            eprintln!("SKIPPED the independent MCAP reader: {why}");
            return None;
        }
    };
    let out = match Command::new("node")
        .arg(dir.join("check.mjs"))
        .arg(file)
        .output()
    {
        Ok(o) => o,
        Err(e) => {
            eprintln!("SKIPPED the independent MCAP reader: node: {e}");
            return None;
        }
    };
    let report = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "the independent reader printed no report ({e}): {}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    Some((out.status.success(), report))
}
