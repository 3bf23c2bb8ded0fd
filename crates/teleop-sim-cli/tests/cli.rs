//! End-to-end tests of the `teleop-sim` binary: scenario names that would leave the output
//! folder, and a closed or full standard output.

use std::path::Path;
use std::process::{Command, Output, Stdio};

fn teleop_sim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_teleop-sim"))
}

/// A short scenario named `name` on the first-order follower.
fn scenario(name: &str) -> String {
    format!(
        "name = {name:?}\n[simulation]\nmax_duration_s = 1.0\n[follower]\nmodel = \"kinematic\"\n\
         [[steps]]\nkind = \"pause\"\nduration_s = 0.2\n"
    )
}

/// Every file below `dir`, relative to it.
fn files_below(dir: &Path) -> Vec<String> {
    let mut found = Vec::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(folder) = stack.pop() {
        for entry in std::fs::read_dir(&folder).expect("the folder lists") {
            let path = entry.expect("an entry").path();
            if path.is_dir() {
                stack.push(path.clone());
            }
            let relative = path.strip_prefix(dir).expect("below dir");
            found.push(relative.display().to_string());
        }
    }
    found.sort();
    found
}

#[test]
fn a_scenario_name_that_leaves_the_output_folder_or_is_empty_is_refused() {
    for name in ["../../escape", "sub/dir", "..", "", "   "] {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("s.toml");
        std::fs::write(&file, scenario(name)).unwrap();
        let out = dir.path().join("a/b/out");
        let run = teleop_sim()
            .arg("run")
            .arg(&file)
            .arg("--out")
            .arg(&out)
            .args(["--coarse", "--controllers", "proposed"])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(1), "{name:?}: {stderr}");
        assert!(
            stderr.starts_with(&format!(
                "error: invalid scenario {}, field name = {name:?} (allowed a non-empty name without '/'",
                file.display()
            )),
            "{name:?}: {stderr}"
        );
        assert_eq!(stderr.lines().count(), 1, "{name:?}: {stderr}");
        // Nothing written anywhere: not in --out, not above it.
        assert_eq!(files_below(dir.path()), ["s.toml"], "{name:?}");
    }
}

/// Runs a short scenario with `stdout` as standard output.
fn run_with_stdout(dir: &Path, stdout: Stdio) -> Output {
    let file = dir.join("short.toml");
    std::fs::write(&file, scenario("short")).expect("the scenario is written");
    teleop_sim()
        .arg("run")
        .arg(&file)
        .arg("--out")
        .arg(dir.join("out"))
        .args(["--coarse", "--controllers", "proposed"])
        .stdout(stdout)
        .stderr(Stdio::piped())
        .output()
        .expect("teleop-sim runs")
}

/// The write end of a pipe whose read end is already closed: every write into it fails with a
/// broken pipe, however soon the child writes. A FIFO opened at both ends (the reader on a
/// thread, as each open waits for the other), then the reader closed. (`std::io::pipe` needs
/// Rust 1.87, above the workspace's MSRV.)
fn closed_pipe(dir: &Path) -> std::fs::File {
    let fifo = dir.join("closed.fifo");
    let made = Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("mkfifo runs");
    assert!(made.success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::Builder::new()
            .name("fifo-reader".to_owned())
            .spawn(move || std::fs::File::open(fifo).expect("the read end opens"))
            .expect("a thread starts")
    };
    let writer = std::fs::OpenOptions::new()
        .write(true)
        .open(&fifo)
        .expect("the write end opens");
    drop(reader.join().expect("the reader thread ends"));
    writer
}

#[test]
fn a_closed_or_full_stdout_is_a_quiet_141_or_a_one_line_error() {
    let dir = tempfile::tempdir().unwrap();
    let run = run_with_stdout(dir.path(), closed_pipe(dir.path()).into());
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(141), "{stderr}");
    assert!(!stderr.contains("error"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");

    let full = std::fs::File::create("/dev/full").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let run = run_with_stdout(dir.path(), full.into());
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error")).collect();
    assert_eq!(
        errors,
        ["error: cannot write to standard output: No space left on device (os error 28)"],
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
}
