//! What happens around the input (#23): the outputs as a set, and stdout closed or full.

#![allow(clippy::unwrap_used, reason = "tests: a failed step is the failure")]

use std::path::Path;
use std::process::{Command, Stdio};

fn ew_builder() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ew-builder"))
}

/// A coarse profile that builds in about a second.
fn coarse_profile(dir: &Path) -> std::path::PathBuf {
    let profile = dir.join("operator.toml");
    std::fs::write(&profile, "resolution_m = 0.01\n").unwrap();
    profile
}

fn names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// `mkdir -p d/ew.json; echo OLD > d/ew.ply; ew-builder build --out d` replaced ew.ply and
/// exited 1: the set must not be half replaced.
#[test]
fn a_failed_build_leaves_the_previous_outputs_and_no_temporary_file() {
    let dir = tempfile::tempdir().unwrap();
    let profile = coarse_profile(dir.path());
    let out = dir.path().join("d");
    std::fs::create_dir_all(out.join("ew.json")).unwrap();
    std::fs::write(out.join("ew.ply"), "OLD\n").unwrap();
    let run = ew_builder()
        .args(["build", "--allow-low-fidelity", "--profile"])
        .arg(&profile)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    let last = stderr.lines().last().unwrap_or_default();
    assert!(
        last.starts_with("error: ") && last.contains("ew.json is a folder"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("ew.ply")).unwrap(),
        "OLD\n"
    );
    assert_eq!(names(&out), ["ew.json", "ew.ply"]);
}

/// `ew-builder profile | head -c 0`: the reader is gone before the tool writes.
#[test]
fn a_closed_stdout_ends_quietly_with_status_141() {
    for args in [&["profile"][..], &["check", "missing.json"][..]] {
        let run = ew_builder()
            .args(args)
            .stdout(output_set::testing::closed_pipe())
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        if args[0] == "check" {
            // Nothing is printed before the file fails to open: the error is the outcome.
            assert_eq!(run.status.code(), Some(1), "{stderr}");
            assert!(stderr.contains("missing.json"), "{stderr}");
        } else {
            assert_eq!(run.status.code(), Some(141), "{stderr}");
            assert_eq!(stderr, "");
        }
    }
}

#[test]
fn a_full_stdout_is_a_one_line_error() {
    let dir = tempfile::tempdir().unwrap();
    let profile = coarse_profile(dir.path());
    let out = dir.path().join("out");
    for args in [vec!["profile".to_owned()], {
        let mut build = vec!["build".to_owned(), "--no-preview".to_owned()];
        build.extend(["--allow-low-fidelity".to_owned(), "--profile".to_owned()]);
        build.push(profile.display().to_string());
        build.extend(["--out".to_owned(), out.display().to_string()]);
        build
    }] {
        let run = ew_builder()
            .args(&args)
            .stdout(output_set::testing::full_device())
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(1), "{args:?}: {stderr}");
        let errors: Vec<&str> = stderr
            .lines()
            .filter(|l| l.starts_with("error: "))
            .collect();
        assert_eq!(
            errors,
            ["error: cannot write to standard output: No space left on device (os error 28)"],
            "{args:?}: {stderr}"
        );
    }
}
