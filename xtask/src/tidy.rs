//! Architecture invariants, checked over `cargo metadata`.
//!
//! These are the "must never depend on" rules of `docs/ARCHITECTURE.md`, and its convention
//! for error messages.

use std::collections::{BTreeMap, BTreeSet};
use std::process::Command;

/// Crates that run inside the haptic loop: pure state and math.
const REAL_TIME: &[&str] = &["ew-query", "haptics", "modal-controller", "teleop-runtime"];
/// The workspace crates each of these may reach at all (docs/ARCHITECTURE.md's "depends
/// only on" rules, transitive): the real-time crates sit on top of each other and nothing else
/// (only ew-query and haptics below modal-controller; teleop-runtime below its adapters, never
/// the reverse), rula-core and output-set on no workspace crate.
const WORKSPACE_REACH: &[(&str, &[&str])] = &[
    ("rula-core", &[]),
    ("output-set", &[]),
    ("haptics", &[]),
    ("ew-query", &["output-set"]),
    ("modal-controller", &["ew-query", "haptics", "output-set"]),
    (
        "teleop-runtime",
        &["modal-controller", "ew-query", "haptics", "output-set"],
    ),
];
/// The only direct dependencies of these (ARCHITECTURE.md: rula-core "nothing heavier than
/// nalgebra", output-set "nothing but thiserror and signal-hook").
const DIRECT_DEPS_ONLY: &[(&str, &[&str])] = &[
    ("rula-core", &["nalgebra", "serde", "thiserror"]),
    ("output-set", &["thiserror", "signal-hook"]),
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

/// The workspace as `cargo metadata` resolves it.
struct Workspace {
    /// Every package of the resolved graph (workspace members and their dependencies, for the
    /// features the workspace turns on by default) → the names of its normal dependencies.
    graph: BTreeMap<String, BTreeSet<String>>,
    /// The workspace's own packages → their `license` field (empty when unset).
    members: BTreeMap<String, String>,
}

/// Reads the resolved dependency graph (normal dependencies only, through external crates
/// too: a rule on a crate holds for everything it pulls in).
fn workspace() -> Result<Workspace, String> {
    let output = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_owned()))
        .args(["metadata", "--format-version", "1", "--offline"])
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
    let mut names = BTreeMap::new();
    for package in metadata["packages"].as_array().into_iter().flatten() {
        names.insert(
            package["id"].as_str().unwrap_or_default().to_owned(),
            package["name"].as_str().unwrap_or_default().to_owned(),
        );
    }
    let ids: BTreeSet<&str> = metadata["workspace_members"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(serde_json::Value::as_str)
        .collect();
    let members = metadata["packages"]
        .as_array()
        .into_iter()
        .flatten()
        .filter(|p| ids.contains(p["id"].as_str().unwrap_or_default()))
        .map(|p| {
            (
                p["name"].as_str().unwrap_or_default().to_owned(),
                p["license"].as_str().unwrap_or_default().to_owned(),
            )
        })
        .collect();
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for node in metadata["resolve"]["nodes"]
        .as_array()
        .into_iter()
        .flatten()
    {
        let name = names
            .get(node["id"].as_str().unwrap_or_default())
            .cloned()
            .unwrap_or_default();
        let deps = node["deps"]
            .as_array()
            .into_iter()
            .flatten()
            .filter(|d| {
                d["dep_kinds"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .any(|k| k["kind"].is_null())
            })
            .filter_map(|d| names.get(d["pkg"].as_str().unwrap_or_default()).cloned());
        graph.entry(name).or_default().extend(deps);
    }
    Ok(Workspace { graph, members })
}

/// Every crate `root` depends on, directly or through others.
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
    let Workspace { graph, members } = workspace().map_err(|e| vec![e])?;
    let mut errors = Vec::new();
    for &crate_name in REAL_TIME {
        let deps = reachable(&graph, crate_name);
        for &forbidden in FORBIDDEN_IN_REAL_TIME {
            if deps.contains(forbidden) {
                errors.push(format!(
                    "{crate_name} must not depend on {forbidden}, directly or through another crate (real-time crate)"
                ));
            }
        }
    }
    for &(crate_name, allowed) in WORKSPACE_REACH {
        for dep in reachable(&graph, crate_name) {
            if members.contains_key(&dep) && !allowed.contains(&dep.as_str()) {
                errors.push(format!(
                    "{crate_name} must not depend on {dep}, directly or not (it may reach only {allowed:?}: docs/ARCHITECTURE.md)"
                ));
            }
        }
    }
    for &(crate_name, allowed) in DIRECT_DEPS_ONLY {
        for dep in graph.get(crate_name).into_iter().flatten() {
            if !allowed.contains(&dep.as_str()) {
                errors.push(format!(
                    "{crate_name} must not depend on {dep} (its dependencies are only {allowed:?}: docs/ARCHITECTURE.md)"
                ));
            }
        }
    }
    for (name, license) in &members {
        if license.trim().is_empty() {
            errors.push(format!(
                "{name}: no `license` in its Cargo.toml (`license.workspace = true`)"
            ));
        }
        let deps = graph.get(name).cloned().unwrap_or_default();
        let is_cli = name.ends_with("-cli") || name == "xtask" || name.starts_with("drivers-ros");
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
    for name in members.keys() {
        if name != "drivers-ros2" && reachable(&graph, name).contains("ros2-client") {
            errors.push(format!(
                "{name} must not depend on ros2-client: only drivers-ros2 knows ROS 2"
            ));
        }
    }
    errors.extend(files_without_module_docs()?);
    errors.extend(readmes_not_crate_docs()?);
    errors.extend(references_outside_the_repository()?);
    errors.extend(data_without_licence()?);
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

/// Source files whose first line is not a module doc (`//!`): every file says what it is for.
fn files_without_module_docs() -> Result<Vec<String>, Vec<String>> {
    Ok(crate_sources()?
        .into_iter()
        .filter(|(_, text)| !has_module_doc(text))
        .map(|(path, _)| {
            format!(
                "{}: no module doc (`//!` on its first line)",
                path.display()
            )
        })
        .collect())
}

/// The crate doc that makes a README's code blocks doctests (docs/ARCHITECTURE.md, "Docs").
const README_AS_CRATE_DOC: &str = "#![doc = include_str!(\"../README.md\")]";

/// A file opens with its module doc: a `//!` line, or (a crate root) its README as the doc.
fn has_module_doc(text: &str) -> bool {
    text.lines()
        .find(|l| !l.trim().is_empty())
        .is_some_and(|l| {
            let l = l.trim();
            l.starts_with("//!") || l == README_AS_CRATE_DOC
        })
}

/// Library crates whose `lib.rs` does not open with its README as the crate doc, so that the
/// README's code blocks would not be compiled and run as doctests.
fn readmes_not_crate_docs() -> Result<Vec<String>, Vec<String>> {
    Ok(crate_sources()?
        .into_iter()
        .filter(|(path, _)| {
            path.parent()
                .and_then(std::path::Path::parent)
                .is_some_and(|krate| krate.join("src").join("lib.rs") == *path)
        })
        .filter(|(_, text)| !readme_is_crate_doc(text))
        .map(|(path, _)| {
            format!(
                "{}: the crate doc must be the README (`{README_AS_CRATE_DOC}` on its first line), so its code blocks are doctests",
                path.display()
            )
        })
        .collect())
}

fn readme_is_crate_doc(text: &str) -> bool {
    text.lines()
        .find(|l| !l.trim().is_empty())
        .is_some_and(|l| l.trim() == README_AS_CRATE_DOC)
}

/// Spellings of a path outside the repository: the team's shared folder beside the checkout,
/// the tool library, a machine's work folder. Built from pieces so this file does not match.
fn outside_paths() -> [String; 3] {
    [
        ["..", "/shared/"].concat(),
        ["..", "/.library"].concat(),
        ["/wo", "rk/"].concat(),
    ]
}

/// Tracked text files that refer to a path outside the repository (a user's clone has none of
/// it).
fn references_outside_the_repository() -> Result<Vec<String>, Vec<String>> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let output = Command::new("git")
        .arg("-C")
        .arg(&root)
        .args(["ls-files", "-z"])
        .output()
        .map_err(|e| vec![format!("cannot run git ls-files: {e}")])?;
    if !output.status.success() {
        return Err(vec![format!(
            "git ls-files failed: {}",
            String::from_utf8_lossy(&output.stderr)
        )]);
    }
    let patterns = outside_paths();
    let mut errors = Vec::new();
    for name in output.stdout.split(|b| *b == 0).filter(|n| !n.is_empty()) {
        let name = String::from_utf8_lossy(name);
        let Ok(bytes) = std::fs::read(root.join(&*name)) else {
            continue; // deleted in the work tree, or a submodule
        };
        if bytes.contains(&0) {
            continue; // binary
        }
        let text = String::from_utf8_lossy(&bytes);
        for (index, line) in text.lines().enumerate() {
            if let Some(p) = patterns.iter().find(|p| line.contains(p.as_str())) {
                errors.push(format!(
                    "{name}:{}: refers to `{p}`, outside the repository",
                    index + 1
                ));
            }
        }
    }
    Ok(errors)
}

/// Third-party data lives in folders named `data` (our own fixtures in `fixtures`): each has a
/// README.md saying where it came from and a LICENSE file of its terms.
fn data_without_licence() -> Result<Vec<String>, Vec<String>> {
    fn walk(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) -> std::io::Result<()> {
        for entry in std::fs::read_dir(dir)? {
            let path = entry?.path();
            if path.is_dir()
                && path
                    .file_name()
                    .is_some_and(|n| n != "target" && n != ".git")
            {
                if path.file_name().is_some_and(|n| n == "data") {
                    out.push(path.clone());
                }
                walk(&path, out)?;
            }
        }
        Ok(())
    }
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut dirs = Vec::new();
    for top in ["crates", "examples"] {
        let dir = root.join(top);
        if dir.is_dir() {
            walk(&dir, &mut dirs)
                .map_err(|e| vec![format!("cannot list {}: {e}", dir.display())])?;
        }
    }
    let mut errors = Vec::new();
    for dir in dirs {
        let names: Vec<String> = std::fs::read_dir(&dir)
            .map_err(|e| vec![format!("cannot list {}: {e}", dir.display())])?
            .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
            .collect();
        if !names.iter().any(|n| n == "README.md")
            || !names.iter().any(|n| n.starts_with("LICENSE"))
        {
            errors.push(format!(
                "{}: third-party data needs a README.md (its source) and a LICENSE* file (its terms)",
                dir.display()
            ));
        }
    }
    Ok(errors)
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
    fn module_docs_are_the_first_line() {
        assert!(super::has_module_doc("\n//! What this is.\nuse x;"));
        assert!(!super::has_module_doc("use x;\n//! late"));
        assert!(!super::has_module_doc("/// an item doc\nfn f() {}"));
        assert!(super::has_module_doc(
            "#![doc = include_str!(\"../README.md\")]\n//!\n//! ## API"
        ));
        assert!(!super::has_module_doc("#![doc = \"inline\"]\nuse x;"));
        assert!(super::readme_is_crate_doc(
            "\n#![doc = include_str!(\"../README.md\")]\nuse x;"
        ));
        assert!(!super::readme_is_crate_doc("//! A crate.\nuse x;"));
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
