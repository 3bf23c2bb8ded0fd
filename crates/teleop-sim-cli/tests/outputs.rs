//! What happens around the input (#23), on the binary: the run's files as one set, and stdout
//! closed or full.

#![allow(clippy::unwrap_used, reason = "tests: a failed step is the failure")]

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

/// A scenario of a fifth of a second: the proposed controller at rest.
fn short_scenario(dir: &Path) -> PathBuf {
    let path = dir.join("short.toml");
    std::fs::write(
        &path,
        "name = \"short\"\ndescription = \"rest\"\n\n[simulation]\nrate_hz = 1000.0\n\
         max_duration_s = 5.0\n\n[[steps]]\nkind = \"pause\"\nduration_s = 0.2\n",
    )
    .unwrap();
    path
}

fn run_short(dir: &Path, out: &Path, stdout: Stdio) -> Output {
    Command::new(env!("CARGO_BIN_EXE_teleop-sim"))
        .arg("run")
        .arg(short_scenario(dir))
        .arg("--out")
        .arg(out)
        .args(["--controllers", "proposed", "--coarse"])
        .stdout(stdout)
        .stderr(Stdio::piped())
        .output()
        .unwrap()
}

fn names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn a_failed_output_leaves_the_previous_set_and_no_temporary_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir_all(out.join("short_proposed.mcap")).unwrap();
    std::fs::write(out.join("summary.md"), "OLD").unwrap();
    let run = run_short(dir.path(), &out, Stdio::piped());
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("short_proposed.mcap is a folder"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("summary.md")).unwrap(),
        "OLD"
    );
    assert_eq!(names(&out), ["short_proposed.mcap", "summary.md"]);
}

#[test]
fn a_closed_stdout_ends_quietly_after_the_files_and_a_full_one_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let closed = run_short(dir.path(), &out, output_set::testing::closed_pipe());
    let stderr = String::from_utf8_lossy(&closed.stderr);
    assert_eq!(closed.status.code(), Some(141), "{stderr}");
    assert!(!stderr.contains("error"), "{stderr}");
    // The files were in place before the table was printed.
    assert!(out.join("summary.json").is_file());
    assert!(!names(&out).iter().any(|n| n.ends_with(".tmp")));

    let full = run_short(
        dir.path(),
        &dir.path().join("again"),
        output_set::testing::full_device(),
    );
    let stderr = String::from_utf8_lossy(&full.stderr);
    assert_eq!(full.status.code(), Some(1), "{stderr}");
    assert_eq!(
        stderr.lines().last().unwrap(),
        "error: cannot write to standard output: No space left on device (os error 28)"
    );
}
