//! What happens around the input (#23): a recording's outputs as a set, interruption, and
//! stdout closed or full, on the binary as a user runs it.

#![allow(clippy::unwrap_used, reason = "tests: a failed step is the failure")]

use std::io::Write as _;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn mvnx() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mvnx"))
}

fn names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

fn generate(path: &Path, frames: u32) {
    let run = mvnx()
        .arg("generate")
        .arg(path)
        .args(["--frames", &frames.to_string()])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
}

/// A later output that cannot be written (the summary's name is a folder) leaves the earlier
/// run's frames file as it was, and no temporary file.
#[test]
fn a_failed_output_leaves_the_previous_set_and_no_temporary_file() {
    let dir = tempfile::tempdir().unwrap();
    let recording = dir.path().join("walk.mvnx");
    generate(&recording, 120);
    let out = dir.path().join("out");
    std::fs::create_dir_all(out.join("walk.summary.json")).unwrap();
    std::fs::write(out.join("walk.frames.csv"), "OLD\n").unwrap();
    let run = mvnx()
        .arg("score")
        .arg(&recording)
        .arg("--output-dir")
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("walk.summary.json is a folder"), "{stderr}");
    assert_eq!(
        std::fs::read_to_string(out.join("walk.frames.csv")).unwrap(),
        "OLD\n"
    );
    assert_eq!(names(&out), ["walk.frames.csv", "walk.summary.json"]);
}

/// SIGINT while a recording is being scored (the frames file half written, under its
/// temporary name): the process ends with 130, no temporary file is left, the old set stays.
#[test]
fn an_interrupted_score_leaves_no_temporary_file() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole.mvnx");
    generate(&whole, 600);
    let text = std::fs::read(&whole).unwrap();
    let fifo = dir.path().join("live.mvnx");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("live.frames.csv"), "OLD\n").unwrap();
    let mut child = mvnx()
        .arg("score")
        .arg(&fifo)
        .arg("--output-dir")
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Half the recording, and the pipe kept open: the tool is mid-run.
    let mut writer = std::fs::OpenOptions::new().write(true).open(&fifo).unwrap();
    writer.write_all(&text[..text.len() / 2]).unwrap();
    writer.flush().unwrap();
    let started = Instant::now();
    while !names(&out).iter().any(|n| n.ends_with(".tmp")) {
        assert!(
            started.elapsed() < Duration::from_secs(30),
            "no frames file started"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let status = child.wait().unwrap();
    drop(writer);
    assert_eq!(status.code(), Some(130));
    assert_eq!(names(&out), ["live.frames.csv"]);
    assert_eq!(
        std::fs::read_to_string(out.join("live.frames.csv")).unwrap(),
        "OLD\n"
    );
}

/// `-o /dev/null` writes into the device, never over it, and a FIFO gets the recording.
#[test]
fn generate_writes_into_devices_and_fifos_without_replacing_them() {
    use std::os::unix::fs::FileTypeExt as _;
    generate(Path::new("/dev/null"), 10);
    assert!(
        std::fs::symlink_metadata("/dev/null")
            .unwrap()
            .file_type()
            .is_char_device()
    );
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe.mvnx");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let reader = {
        let fifo = fifo.clone();
        std::thread::Builder::new()
            .name("fifo-reader".to_owned())
            .spawn(move || std::fs::read(fifo).unwrap())
            .unwrap()
    };
    generate(&fifo, 10);
    let bytes = reader.join().unwrap();
    assert!(
        bytes.starts_with(b"<?xml"),
        "{:?}",
        &bytes[..bytes.len().min(20)]
    );
    assert!(
        std::fs::symlink_metadata(&fifo)
            .unwrap()
            .file_type()
            .is_fifo()
    );
}

#[test]
fn a_closed_stdout_ends_quietly_and_a_full_one_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let recording = dir.path().join("walk.mvnx");
    generate(&recording, 10);
    let closed = mvnx()
        .arg("info")
        .arg(&recording)
        .stdout(output_set::testing::closed_pipe())
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    assert_eq!(closed.status.code(), Some(141));
    assert_eq!(String::from_utf8_lossy(&closed.stderr), "");
    let full = mvnx()
        .arg("info")
        .arg(&recording)
        .stdout(output_set::testing::full_device())
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    assert_eq!(full.status.code(), Some(1));
    assert_eq!(
        String::from_utf8_lossy(&full.stderr),
        "error: cannot write to standard output: No space left on device (os error 28)\n"
    );
}
