//! End-to-end tests of the `rula` binary.

use std::process::Command;

fn rula() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rula"))
}

const EXAMPLES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/postures.jsonl");

#[test]
fn scores_the_shipped_examples() {
    let out = rula().arg(EXAMPLES).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<serde_json::Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert!(lines.len() >= 5);
    // The neutral REBA posture of the examples scores 1 (worksheet: all parts minimal).
    let neutral = lines.iter().find(|l| l["id"] == "reba-neutral").unwrap();
    assert_eq!(neutral["score"], 1);
    assert_eq!(neutral["level"], "negligible");
    // The arm hanging with the forearm level is the thesis's RULA 1.
    let arm = lines.iter().find(|l| l["id"] == "arm-good").unwrap();
    assert_eq!(arm["score"], 1);
}

#[test]
fn a_bad_line_is_reported_with_its_number_and_field_and_the_rest_is_scored() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.jsonl");
    std::fs::write(
        &input,
        concat!(
            r#"{"method":"arm","posture":{"elbow_in_shoulder_m":[0,0,-0.3],"wrist_in_shoulder_m":[0,0.29,-0.3]}}"#,
            "\n",
            r#"{"method":"arm","posture":{"elbow_in_shoulder_m":[0,0,-0.3],"wrist_in_shoulder_m":[0,0.29,-0.3],"handle_yaw_deg":500}}"#,
            "\n",
            "not json\n",
            r#"{"method":"reba","posture":{"neck":{"flexion_deg":10},"trunk":{"flexion_deg":0},"legs":{"knee_flexion_deg":0},"left":{"upper_arm_flexion_deg":0,"elbow_flexion_deg":80,"wrist_flexion_deg":0},"right":{"upper_arm_flexion_deg":0,"elbow_flexion_deg":80,"wrist_flexion_deg":0}}}"#,
            "\n"
        ),
    )
    .unwrap();
    let output = dir.path().join("out.csv");
    let out = rula()
        .arg(&input)
        .args(["--format", "csv", "-o"])
        .arg(&output)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("in.jsonl:2: invalid request: handle_yaw_deg = 500"),
        "{stderr}"
    );
    assert!(stderr.contains("[-180, 180]"), "{stderr}");
    assert!(stderr.contains("in.jsonl:3: invalid JSON"), "{stderr}");
    let csv = std::fs::read_to_string(&output).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 3, "header plus the two good lines: {csv}");
    assert!(rows[1].starts_with("1,"));
    assert!(rows[2].starts_with("4,"));
}

#[test]
fn reads_standard_input() {
    use std::io::Write;
    let mut child = rula()
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(br#"{"method":"arm","posture":{"elbow_in_shoulder_m":[0,0.3,0],"wrist_in_shoulder_m":[0,0.59,0]}}"#)
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // Pitch 90° → 3, straight elbow → 2: Table A (3, 2, 1, 1) = 3.
    assert_eq!(v["score"], 3);
}

const ARM_LINE: &str = r#"{"method":"arm","posture":{"elbow_in_shoulder_m":[0,0.3,0],"wrist_in_shoulder_m":[0,0.59,0]}}"#;

/// `n` scorable lines.
fn arm_lines(n: usize) -> String {
    format!("{ARM_LINE}\n").repeat(n)
}

/// Runs `rula ARGS` on `input` (written to a file in `dir`) with stdout and stderr captured.
fn rula_on(dir: &std::path::Path, input: &str, args: &[&std::ffi::OsStr]) -> std::process::Output {
    let path = dir.join("in.jsonl");
    std::fs::write(&path, input).expect("the input is written");
    rula().arg(&path).args(args).output().expect("rula runs")
}

#[test]
fn output_to_a_fifo_is_written_into_and_the_fifo_stays() {
    use std::os::unix::fs::FileTypeExt as _;
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("results.fifo");
    let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::Builder::new()
            .name("fifo-reader".to_owned())
            .spawn(move || std::fs::read_to_string(fifo).unwrap())
            .unwrap()
    };
    let out = rula_on(
        dir.path(),
        &arm_lines(3),
        &["-o".as_ref(), fifo.as_os_str()],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Still a FIFO: written into, not renamed over (checked first: had it been replaced, the
    // reader would wait for ever for a writer).
    assert!(
        std::fs::symlink_metadata(&fifo)
            .unwrap()
            .file_type()
            .is_fifo()
    );
    let received = reader.join().unwrap();
    assert_eq!(received.lines().count(), 3, "{received}");
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(left.len(), 2, "only the input and the FIFO: {left:?}");
}

#[test]
fn output_to_dev_null_leaves_the_device() {
    use std::os::unix::fs::FileTypeExt as _;
    let dir = tempfile::tempdir().unwrap();
    let out = rula_on(
        dir.path(),
        &arm_lines(2),
        &["-o".as_ref(), "/dev/null".as_ref()],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let kind = std::fs::symlink_metadata("/dev/null").unwrap().file_type();
    assert!(kind.is_char_device());
}

#[test]
fn output_through_a_symlink_replaces_its_target_and_keeps_the_link() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("real.jsonl");
    std::fs::write(&target, "OLD\n").unwrap();
    let link = dir.path().join("link.jsonl");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    let out = rula_on(
        dir.path(),
        &arm_lines(2),
        &["-o".as_ref(), link.as_os_str()],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert_eq!(std::fs::read_link(&link).unwrap(), target);
    let written = std::fs::read_to_string(&target).unwrap();
    assert_eq!(written.lines().count(), 2, "{written}");
    assert!(!written.contains("OLD"));
}

#[test]
fn a_read_only_output_is_refused_and_kept() {
    use std::os::unix::fs::PermissionsExt as _;
    let dir = tempfile::tempdir().unwrap();
    let output = dir.path().join("kept.jsonl");
    std::fs::write(&output, "OLD\n").unwrap();
    std::fs::set_permissions(&output, std::fs::Permissions::from_mode(0o444)).unwrap();
    let out = rula_on(
        dir.path(),
        &arm_lines(2),
        &["-o".as_ref(), output.as_os_str()],
    );
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.starts_with("rula: ") && stderr.contains("kept.jsonl is read-only"),
        "{stderr}"
    );
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert_eq!(std::fs::read_to_string(&output).unwrap(), "OLD\n");
    let mode = std::fs::metadata(&output).unwrap().permissions().mode();
    assert_eq!(mode & 0o777, 0o444);
}

#[test]
fn a_run_with_failed_lines_still_puts_the_good_results_in_place() {
    let dir = tempfile::tempdir().unwrap();
    let output = dir.path().join("out.jsonl");
    std::fs::write(&output, "OLD\n").unwrap();
    let input = format!("{ARM_LINE}\nnot json\n{ARM_LINE}\n");
    let out = rula_on(dir.path(), &input, &["-o".as_ref(), output.as_os_str()]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("in.jsonl:2: invalid JSON"), "{stderr}");
    assert!(stderr.contains("rula: 1 of 3 line(s) failed"), "{stderr}");
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(&output)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 2);
    assert_eq!(
        (lines[0]["line"].clone(), lines[1]["line"].clone()),
        (1.into(), 3.into())
    );
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(left.len(), 2, "no temporary file left: {left:?}");
}

#[test]
fn an_unreadable_input_leaves_the_previous_output_and_no_temporary_file() {
    let dir = tempfile::tempdir().unwrap();
    let output = dir.path().join("out.jsonl");
    std::fs::write(&output, "OLD\n").unwrap();
    // Line 2 is not UTF-8: reading stops there, a fatal error.
    let path = dir.path().join("in.jsonl");
    let mut bytes = format!("{ARM_LINE}\n").into_bytes();
    bytes.extend_from_slice(b"\xff\xfe\n");
    std::fs::write(&path, bytes).unwrap();
    let out = rula().arg(&path).arg("-o").arg(&output).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("line 2"));
    assert_eq!(std::fs::read_to_string(&output).unwrap(), "OLD\n");
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(left.len(), 2, "no temporary file left: {left:?}");
}

#[test]
fn empty_input_scores_nothing_says_so_and_exits_1() {
    let dir = tempfile::tempdir().unwrap();
    let output = dir.path().join("out.csv");
    let out = rula_on(
        dir.path(),
        "// only a comment\n\n",
        &[
            "--format".as_ref(),
            "csv".as_ref(),
            "-o".as_ref(),
            output.as_os_str(),
        ],
    );
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("rula: no requests in the input"),
        "{stderr}"
    );
    // The CSV holds its header only.
    assert_eq!(std::fs::read_to_string(&output).unwrap().lines().count(), 1);
}

#[test]
fn a_closed_stdout_ends_quietly_with_status_141() {
    use std::io::Write as _;
    // The read end is closed before rula writes anything: every write is a broken pipe.
    let mut child = rula()
        .stdin(std::process::Stdio::piped())
        .stdout(output_set::testing::closed_pipe())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(arm_lines(10).as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(141),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_closed_pipe_mid_stream_ends_quietly_with_status_141() {
    // More output than a pipe holds, so rula writes after `head` has gone.
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.jsonl");
    std::fs::write(&input, arm_lines(5000)).unwrap();
    // `sh` reports the pipeline's last status; rula's own is read through a status file.
    let status = dir.path().join("status");
    let script = format!(
        "{{ '{}' '{}'; echo $? > '{}'; }} | head -c 1 > /dev/null",
        env!("CARGO_BIN_EXE_rula"),
        input.display(),
        status.display()
    );
    let out = Command::new("sh").arg("-c").arg(&script).output().unwrap();
    assert!(out.status.success());
    assert_eq!(std::fs::read_to_string(&status).unwrap().trim(), "141");
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_full_stdout_is_a_one_line_error_with_status_2() {
    let full = output_set::testing::full_device();
    let out = rula()
        .arg(EXAMPLES)
        .stdout(full)
        .stderr(std::process::Stdio::piped())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.starts_with("rula: cannot write to standard output"),
        "{stderr}"
    );
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
}

#[test]
fn sigterm_mid_run_leaves_the_previous_output_and_no_temporary_file() {
    use std::io::Write as _;
    let dir = tempfile::tempdir().unwrap();
    let output = dir.path().join("out.jsonl");
    std::fs::write(&output, "OLD\n").unwrap();
    let mut child = rula()
        .arg("-o")
        .arg(&output)
        .stdin(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    stdin.write_all(arm_lines(100).as_bytes()).unwrap();
    stdin.flush().unwrap();
    // rula is now streaming into its temporary file and waiting for more input.
    let temporary = || {
        std::fs::read_dir(dir.path())
            .unwrap()
            .filter_map(Result::ok)
            .any(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
    };
    let start = std::time::Instant::now();
    while !temporary() {
        assert!(start.elapsed().as_secs() < 30, "no temporary file appeared");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let out = child.wait_with_output().unwrap();
    drop(stdin);
    assert_eq!(out.status.code(), Some(128 + 15));
    assert!(!temporary(), "a temporary file was left");
    assert_eq!(std::fs::read_to_string(&output).unwrap(), "OLD\n");
}

#[test]
fn results_stream_out_while_the_input_is_still_open() {
    // #23 item 5: rula held every result until the end of its input (154 MB resident for a
    // 100 MB file). Here stdin stays open: the results of the lines already written must come
    // out before it closes, whatever the size of rula's output buffer (2,000 lines give well
    // over 64 KiB of results).
    use std::io::{BufRead as _, Write as _};
    let mut child = rula()
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let stdout = child.stdout.take().unwrap();
    let (lines_tx, lines_rx) = std::sync::mpsc::channel();
    let reader = std::thread::Builder::new()
        .name("rula-stdout".to_owned())
        .spawn(move || {
            for line in std::io::BufReader::new(stdout).lines() {
                if lines_tx.send(line.unwrap()).is_err() {
                    break;
                }
            }
        })
        .unwrap();
    stdin.write_all(arm_lines(2000).as_bytes()).unwrap();
    stdin.flush().unwrap();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    let mut received = 0;
    while received < 1000 {
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        match lines_rx.recv_timeout(left) {
            Ok(line) => {
                let value: serde_json::Value = serde_json::from_str(&line).unwrap();
                assert!(value.get("score").is_some(), "{line}");
                received += 1;
            }
            Err(_) => panic!("only {received} results came out while stdin was open"),
        }
    }
    drop(stdin);
    let status = child.wait().unwrap();
    reader.join().unwrap();
    assert!(status.success());
    assert_eq!(received + lines_rx.iter().count(), 2000);
}
