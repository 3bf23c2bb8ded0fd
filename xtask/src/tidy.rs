//! Architecture invariants, checked over `cargo metadata`.
//!
//! These are the "must never depend on" rules of `docs/ARCHITECTURE.md`, and its convention
//! for error messages.

use std::collections::{BTreeMap, BTreeSet};
use std::process::Command;

/// Crates that run inside the haptic loop: pure state and math.
const REAL_TIME: &[&str] = &["ew-query", "haptics", "modal-controller", "teleop-runtime"];
/// teleop-runtime is below its adapters: they depend on it, never the reverse, and it knows
/// no middleware, simulation, robot model or EW building.
const BELOW_RUNTIME: &[&str] = &[
    "drivers-ros",
    "drivers-ros2",
    "teleop-sim",
    "teleop-sim-cli",
    "kinematics",
    "ew-builder",
    "figures",
];
/// Dependencies the real-time crates must never have (threads, I/O stacks, ROS, the builder).
const FORBIDDEN_IN_REAL_TIME: &[&str] = &[
    "rayon",
    "ew-builder",
    "rosrust",
    "ros2-client",
    "clap",
    "anyhow",
    "indicatif",
    "plotters",
    "mcap",
    "tokio",
];
/// The Python package (crates/python): a leaf, no crate may depend on it.
const PYTHON_PACKAGE: &str = "ergo-teleop-python";
/// Only the CLI crates and xtask may use these.
const CLI_ONLY: &[&str] = &["clap", "anyhow", "indicatif"];

/// Reads the workspace's dependency graph (normal dependencies only).
fn workspace_dependencies() -> Result<BTreeMap<String, BTreeSet<String>>, String> {
    let output = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_owned()))
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
        ])
        .output()
        .map_err(|e| format!("cannot run cargo metadata: {e}"))?;
    if !output.status.success() {
        return Err(format!(
            "cargo metadata failed: {}",
            String::from_utf8_lossy(&output.stderr)
        ));
    }
    let metadata: serde_json::Value = serde_json::from_slice(&output.stdout)
        .map_err(|e| format!("cargo metadata printed invalid JSON: {e}"))?;
    let mut graph = BTreeMap::new();
    for package in metadata["packages"].as_array().into_iter().flatten() {
        let name = package["name"].as_str().unwrap_or_default().to_owned();
        let deps = package["dependencies"]
            .as_array()
            .into_iter()
            .flatten()
            .filter(|d| d["kind"].is_null())
            .filter_map(|d| d["name"].as_str().map(str::to_owned))
            .collect();
        graph.insert(name, deps);
    }
    Ok(graph)
}

/// All crates reachable from `root` through workspace-internal edges, plus their direct external deps.
fn reachable(graph: &BTreeMap<String, BTreeSet<String>>, root: &str) -> BTreeSet<String> {
    let mut seen = BTreeSet::new();
    let mut stack = vec![root.to_owned()];
    while let Some(name) = stack.pop() {
        if let Some(deps) = graph.get(&name) {
            for dep in deps {
                if seen.insert(dep.clone()) {
                    stack.push(dep.clone());
                }
            }
        }
    }
    seen
}

/// Checks every invariant and returns all violations at once.
pub(crate) fn check_workspace() -> Result<(), Vec<String>> {
    let graph = workspace_dependencies().map_err(|e| vec![e])?;
    let mut errors = Vec::new();
    for &crate_name in REAL_TIME {
        let deps = reachable(&graph, crate_name);
        for &forbidden in FORBIDDEN_IN_REAL_TIME {
            if deps.contains(forbidden) {
                errors.push(format!(
                    "{crate_name} must not depend on {forbidden} (real-time crate)"
                ));
            }
        }
    }
    let runtime_deps = reachable(&graph, "teleop-runtime");
    for &adapter in BELOW_RUNTIME {
        if runtime_deps.contains(adapter) {
            errors.push(format!(
                "teleop-runtime must not depend on {adapter}: adapters depend on teleop-runtime, never the reverse"
            ));
        }
    }
    for (name, deps) in &graph {
        let is_cli = name.ends_with("-cli") || name == "xtask" || name == "drivers-ros";
        if !is_cli {
            for &cli_only in CLI_ONLY {
                if deps.contains(cli_only) {
                    errors.push(format!(
                        "library {name} must not depend on {cli_only} (CLIs only)"
                    ));
                }
            }
        }
        if deps.contains(PYTHON_PACKAGE) {
            errors.push(format!(
                "{name} must not depend on {PYTHON_PACKAGE}: the Python package depends on the libraries, never the reverse"
            ));
        }
        // drivers-ros2 uses drivers-ros's ROS-free cores, never its `ros` feature (its own
        // Cargo.toml asks for none), so rosrust is reachable there only as an optional edge.
        if name != "drivers-ros"
            && name != "drivers-ros2"
            && reachable(&graph, name).contains("rosrust")
        {
            errors.push(format!(
                "{name} must not depend on rosrust: only drivers-ros knows ROS"
            ));
        }
    }
    for name in graph.keys() {
        if name != "drivers-ros2" && reachable(&graph, name).contains("ros2-client") {
            errors.push(format!(
                "{name} must not depend on ros2-client: only drivers-ros2 knows ROS 2"
            ));
        }
    }
    errors.extend(error_convention_violations()?);
    errors.extend(writes_outside_output_set()?);
    if errors.is_empty() {
        Ok(())
    } else {
        Err(errors)
    }
}

/// The calls that create or replace a file; outside `crates/output-set` only its `OutputSet`
/// may (docs/ARCHITECTURE.md, "Outputs"). Test modules (after `#[cfg(test)]`) are exempt.
const FILE_WRITES: [&str; 4] = ["fs::write(", "File::create(", "fs::rename(", "OpenOptions"];

/// Lines of library and CLI code that write a file without the output set.
fn writes_outside_output_set() -> Result<Vec<String>, Vec<String>> {
    let mut errors = Vec::new();
    for (path, text) in crate_sources()? {
        if path.components().any(|c| c.as_os_str() == "output-set") {
            continue;
        }
        for (index, line) in file_writes_in(&text) {
            errors.push(format!(
                "{}:{index}: `{line}` writes a file outside output-set's OutputSet",
                path.display()
            ));
        }
    }
    Ok(errors)
}

/// The non-test lines of `text` that call one of [`FILE_WRITES`], with their line numbers.
fn file_writes_in(text: &str) -> Vec<(usize, String)> {
    text.lines()
        .enumerate()
        .take_while(|(_, line)| line.trim_start() != "#[cfg(test)]")
        .filter(|(_, line)| {
            let code = line.trim_start();
            !code.starts_with("//") && FILE_WRITES.iter().any(|w| code.contains(w))
        })
        .map(|(index, line)| (index + 1, line.trim().to_owned()))
        .collect()
}

/// The `.rs` files under `crates/*/src` that derive `thiserror::Error`.
fn error_sources() -> Result<Vec<(std::path::PathBuf, String)>, Vec<String>> {
    Ok(crate_sources()?
        .into_iter()
        .filter(|(_, text)| text.contains("thiserror::Error"))
        .collect())
}

/// Every `.rs` file under `crates/*/src`, with its text.
fn crate_sources() -> Result<Vec<(std::path::PathBuf, String)>, Vec<String>> {
    fn walk(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) -> std::io::Result<()> {
        for entry in std::fs::read_dir(dir)? {
            let path = entry?.path();
            if path.is_dir() {
                walk(&path, out)?;
            } else if path.extension().is_some_and(|e| e == "rs") {
                out.push(path);
            }
        }
        Ok(())
    }
    let crates = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../crates");
    let mut files = Vec::new();
    let unreadable = |e: std::io::Error| vec![format!("cannot list {}: {e}", crates.display())];
    for entry in std::fs::read_dir(&crates).map_err(unreadable)? {
        let src = entry.map_err(unreadable)?.path().join("src");
        if src.is_dir() {
            walk(&src, &mut files).map_err(unreadable)?;
        }
    }
    let mut out = Vec::new();
    for path in files {
        let text = std::fs::read_to_string(&path)
            .map_err(|e| vec![format!("cannot read {}: {e}", path.display())])?;
        out.push((path, text));
    }
    Ok(out)
}

/// Library errors put their cause's message in their own and do not also return the cause
/// from `source()` (docs/ARCHITECTURE.md, "Errors"): no `#[source]`, no field named
/// `source` (thiserror makes it the source), no `#[from]` except on `#[error(transparent)]`.
fn error_convention_violations() -> Result<Vec<String>, Vec<String>> {
    let mut errors = Vec::new();
    for (path, text) in error_sources()? {
        errors.extend(
            violations_in(&text)
                .into_iter()
                .map(|(line, what)| format!("{}:{line}: {what}", path.display())),
        );
    }
    Ok(errors)
}

/// The error-convention violations in one file's text, with their line numbers.
fn violations_in(text: &str) -> Vec<(usize, &'static str)> {
    let mut found = Vec::new();
    let mut transparent = false;
    for (index, line) in text.lines().enumerate() {
        let code = line.trim_start();
        if code.starts_with("//") {
            continue;
        }
        if code.starts_with("#[error(") {
            transparent = code.starts_with("#[error(transparent)]");
        }
        if code.contains("#[source]") {
            found.push((
                index + 1,
                "`#[source]`: the cause is in the message already",
            ));
        }
        if code.contains("#[from]") && !transparent {
            found.push((
                index + 1,
                "`#[from]` makes the cause the source too: write the `From` by hand",
            ));
        }
        if code.starts_with("source:") {
            found.push((
                index + 1,
                "a field named `source` is the error's source: name it `cause`",
            ));
        }
    }
    found
}

#[cfg(test)]
mod tests {
    #[test]
    fn architecture_invariants_hold() {
        if let Err(errors) = super::check_workspace() {
            panic!("architecture invariants violated:\n{}", errors.join("\n"));
        }
    }

    #[test]
    fn the_error_check_finds_each_way_of_repeating_a_cause() {
        let text = [
            "#[derive(Debug, thiserror::Error)]",
            "pub enum E {",
            "    #[error(\"cannot read {path}: {source}\")]",
            "    Open {",
            "        path: String,",
            "        source: std::io::Error,",
            "    },",
            "    #[error(\"settings: {0}\")]",
            "    Settings(#[from] std::fmt::Error),",
            "    #[error(\"scoring: {inner}\")]",
            "    Scoring {",
            "        #[source]",
            "        inner: std::fmt::Error,",
            "    },",
            "    #[error(transparent)]",
            "    Other(#[from] std::num::ParseIntError),",
            "    #[error(\"whole: {cause}\")]",
            "    Whole { cause: std::io::Error },",
            "}",
        ]
        .join("\n");
        let lines: Vec<usize> = super::violations_in(&text).iter().map(|v| v.0).collect();
        assert_eq!(lines, [6, 9, 12], "{:?}", super::violations_in(&text));
    }

    #[test]
    fn the_write_check_finds_file_writes_outside_tests() {
        let text = [
            "fn save() {",
            "    std::fs::write(path, bytes)?;",
            "    // std::fs::write in a comment",
            "    let f = std::fs::File::create(path)?;",
            "}",
            "#[cfg(test)]",
            "mod tests { fn t() { std::fs::write(p, b).unwrap(); } }",
        ]
        .join("\n");
        let lines: Vec<usize> = super::file_writes_in(&text).iter().map(|v| v.0).collect();
        assert_eq!(lines, [2, 4]);
    }

    #[test]
    fn reachability_follows_internal_edges() {
        let mut graph = std::collections::BTreeMap::new();
        graph.insert("a".to_owned(), ["b".to_owned()].into());
        graph.insert("b".to_owned(), ["rayon".to_owned()].into());
        assert!(super::reachable(&graph, "a").contains("rayon"));
        assert!(!super::reachable(&graph, "b").contains("a"));
    }
}
