//! Project automation, after matklad's cargo-xtask.
//!
//! `cargo xtask ci` runs what CI runs on the whole workspace with every feature
//! on (the ROS nodes included; they build without ROS): the formatting check,
//! clippy with warnings denied, the tests, and the docs with warnings denied. The
//! three cargo steps share one feature set, so the docs reuse clippy's checked
//! dependencies and the ROS integration tests (`.ci/run`) reuse the test build.
//! `cargo xtask tidy` checks the architecture invariants of `docs/ARCHITECTURE.md`;
//! the same checks run as a `#[test]` in `cargo test`.
//! `cargo xtask bench [--record] [-p CRATE]... [--note TEXT] [-- CRITERION ARGS]` runs
//! `cargo bench` and, with `--record`, appends criterion's summaries with the commit and the
//! machine to `docs/bench-history/criterion.csv` (`docs/bench-history/README.md`).

use std::process::{Command, ExitCode};

mod bench;
mod tidy;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("ci") => ci(),
        Some("bench") => bench::run(&args[1..]),
        Some("tidy") => tidy::check_workspace().map_err(|errors| errors.join("\n")),
        _ => Err("usage: cargo xtask <ci|tidy|bench>".to_owned()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            #[allow(clippy::print_stderr, reason = "xtask is a command-line tool")]
            {
                eprintln!("xtask: {message}");
            }
            ExitCode::FAILURE
        }
    }
}

/// The test step's command line. `crates/drivers-ros/ci/ros-integration.sh` runs the
/// same with `--no-run` to find (or, alone, build) the node binaries: any other flags
/// would resolve other features and rebuild the workspace.
const TEST_ARGS: [&str; 4] = ["test", "--workspace", "--all-features", "--locked"];

/// Runs the CI steps in order, stopping at the first failure.
fn ci() -> Result<(), String> {
    run("cargo", &["fmt", "--all", "--", "--check"], &[])?;
    run(
        "cargo",
        &[
            "clippy",
            "--workspace",
            "--all-targets",
            "--all-features",
            "--locked",
            "--",
            "-D",
            "warnings",
        ],
        &[],
    )?;
    run("cargo", &TEST_ARGS, &[])?;
    run(
        "cargo",
        &[
            "doc",
            "--workspace",
            "--all-features",
            "--no-deps",
            "--locked",
        ],
        &[("RUSTDOCFLAGS", "-D warnings")],
    )?;
    Ok(())
}

pub(crate) fn run(program: &str, args: &[&str], envs: &[(&str, &str)]) -> Result<(), String> {
    let status = Command::new(program)
        .args(args)
        .envs(envs.iter().copied())
        .status()
        .map_err(|e| format!("cannot start {program}: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!(
            "`{program} {}` failed with {status}",
            args.join(" ")
        ))
    }
}
