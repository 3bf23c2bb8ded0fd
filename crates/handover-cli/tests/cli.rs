//! The `handover` binary: a plan from (h, d) and the shipped task, and the failure path that
//! writes no plan.

use std::path::PathBuf;
use std::process::Command;

fn task_file(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../handover/tasks")
        .join(name)
}

fn handover() -> Command {
    Command::new(env!("CARGO_BIN_EXE_handover"))
}

#[test]
fn plans_the_thesis_task_and_writes_the_plan() {
    let dir = tempfile::tempdir().unwrap();
    let output = dir.path().join("plan.json");
    let run = handover()
        .args(["plan", "--task"])
        .arg(task_file("thesis_trial_type_3.toml"))
        .args(["--h", "1.05", "--d", "0.6", "--output"])
        .arg(&output)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(report["all_reachable"], true);
    assert_eq!(report["targets"]["targets"][0]["name"], "bottom");
    let z = report["targets"]["targets"][0]["position_m"][2]
        .as_f64()
        .unwrap();
    assert!((z - 0.605).abs() < 1e-12);
    assert_eq!(report["solutions"].as_array().unwrap().len(), 4);
    assert_eq!(
        report["solutions"][3]["joint_positions_rad"]
            .as_array()
            .unwrap()
            .len(),
        7
    );
    let plan: serde_json::Value = serde_json::from_slice(&std::fs::read(&output).unwrap()).unwrap();
    assert_eq!(plan["steps"].as_array().unwrap().len(), 20);
    assert_eq!(plan["steps"][0]["then"]["kind"], "dwell");
}

#[test]
fn a_task_field_out_of_range_is_named_with_its_file() {
    let dir = tempfile::tempdir().unwrap();
    let task = std::fs::read_to_string(task_file("thesis_trial_type_3.toml")).unwrap();
    let broken = task.replace("load_kg = 0.0", "load_kg = -3.0");
    assert_ne!(broken, task);
    let path = dir.path().join("heavy.toml");
    std::fs::write(&path, broken).unwrap();
    let run = handover()
        .args(["plan", "--task"])
        .arg(&path)
        .args(["--h", "1.0", "--d", "0.6"])
        .output()
        .unwrap();
    assert!(!run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains("heavy.toml: task field reba.load.load_kg is -3, allowed [0, 1000]"),
        "{stderr}"
    );
}

#[test]
fn a_target_beyond_the_safety_bound_is_an_error_and_writes_no_plan() {
    let dir = tempfile::tempdir().unwrap();
    let output = dir.path().join("plan.json");
    // z_bottom = 2.5 - 0.92 + 0.475 = 2.055 m, above the task's 1.0 m workspace bound.
    let run = handover()
        .args(["plan", "--task"])
        .arg(task_file("thesis_trial_type_3.toml"))
        .args(["--h", "2.5", "--d", "0.6", "--output"])
        .arg(&output)
        .output()
        .unwrap();
    assert!(!run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains("target bottom") && stderr.contains("safety workspace"),
        "{stderr}"
    );
    assert!(!output.exists());
}

#[test]
fn an_unreachable_target_prints_the_report_but_writes_no_plan() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(task_file("thesis_trial_type_3.toml"))
        .unwrap()
        .replace("workspace_x_m = [0.0, 0.85]", "workspace_x_m = [0.0, 3.0]")
        .replace(
            "position_m = [0.198, -0.419, 0.275]",
            "position_m = [2.0, 0.0, 0.3]",
        )
        .replace("seed_rad", "restarts = 2\nseed_rad");
    let task = dir.path().join("far.toml");
    std::fs::write(&task, text).unwrap();
    let output = dir.path().join("plan.json");
    let run = handover()
        .args(["plan", "--task"])
        .arg(&task)
        .args(["--h", "1.05", "--d", "0.6", "--output"])
        .arg(&output)
        .output()
        .unwrap();
    assert!(!run.status.success());
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(report["all_reachable"], false);
    assert_eq!(report["solutions"][3]["reachable"], false);
    assert!(report["plan"].is_null());
    assert!(String::from_utf8_lossy(&run.stderr).contains("target exchange is unreachable"));
    assert!(!output.exists());
}

#[test]
fn a_missing_recording_is_named_with_the_reason_said_once() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.mvnx");
    let run = handover()
        .args(["plan", "--task"])
        .arg(task_file("thesis_trial_type_3.toml"))
        .arg("--mvnx")
        .arg(&missing)
        .output()
        .unwrap();
    assert!(!run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr);
    let reason = std::fs::read(&missing).unwrap_err().to_string();
    assert!(stderr.contains("missing.mvnx"), "{stderr}");
    // One error line, the system's reason in it once (a chain of errors that each repeat
    // their cause printed it three times).
    assert_eq!(stderr.matches(reason.as_str()).count(), 1, "{stderr}");
    assert_eq!(
        stderr.lines().filter(|l| l.starts_with("error")).count(),
        1,
        "{stderr}"
    );
}

#[test]
fn prints_the_example_task() {
    let run = handover().args(["example-task"]).output().unwrap();
    assert!(run.status.success());
    assert!(String::from_utf8_lossy(&run.stdout).contains("z_offset_m = 0.475"));
}

/// The real MVNX exports the mvnx crate keeps as test data (not written by this project).
fn real(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../mvnx/tests/data")
        .join(name)
}

#[test]
fn an_upper_body_recordings_h_is_said_to_be_not_measured() {
    for (name, upper_body) in [("test_mocap.mvnx", true), ("Meri-020.mvnx", false)] {
        let run = handover()
            .args(["plan", "--task"])
            .arg(task_file("thesis_trial_type_3.toml"))
            .arg("--mvnx")
            .arg(real(name))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(
            stderr.contains("is not measured: the legs of this recording are not tracked"),
            upper_body,
            "{name}: {stderr}"
        );
        // Whether or not the plan is reachable, the report carries the flag.
        if let Ok(report) = serde_json::from_slice::<serde_json::Value>(&run.stdout) {
            assert_eq!(report["optimal_frame"]["h_measured"], !upper_body, "{name}");
        }
    }
}

#[test]
fn an_upper_body_recording_takes_h_from_the_task_file_when_it_gives_one() {
    let dir = tempfile::tempdir().unwrap();
    let task = std::fs::read_to_string(task_file("thesis_trial_type_3.toml")).unwrap();
    let with_h = task.replace(
        "pelvis_distance_from_base_m = 1.2",
        "pelvis_distance_from_base_m = 1.2\nhand_height_m = 1.05",
    );
    assert_ne!(with_h, task);
    let path = dir.path().join("measured.toml");
    std::fs::write(&path, with_h).unwrap();
    let run = handover()
        .args(["plan", "--task"])
        .arg(&path)
        .arg("--mvnx")
        .arg(real("test_mocap.mvnx"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains("h = 1.050 m is the task file's worker_to_robot.hand_height_m"),
        "{stderr}"
    );
    // The task's rule: z_center = h - 0.92 (base height), bottom = z_center + 0.475.
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let z = report["targets"]["targets"][0]["position_m"][2]
        .as_f64()
        .unwrap();
    assert!((z - (1.05 - 0.92 + 0.475)).abs() < 1e-12, "{z}");
    assert_eq!(report["optimal_frame"]["h_measured"], false);
    // Out of its range, it is refused with the file and the field.
    let bad = task.replace(
        "pelvis_distance_from_base_m = 1.2",
        "pelvis_distance_from_base_m = 1.2\nhand_height_m = -1.0",
    );
    std::fs::write(&path, bad).unwrap();
    let run = handover()
        .args(["plan", "--task"])
        .arg(&path)
        .args(["--h", "1", "--d", "0.6"])
        .output()
        .unwrap();
    assert!(!run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains("measured.toml") && stderr.contains("worker_to_robot.hand_height_m"),
        "{stderr}"
    );
}

/// `handover plan` on the shipped task at a reachable (h, d), with `--output OUTPUT`.
fn plan_to(output: &std::path::Path) -> std::process::Output {
    handover()
        .args(["plan", "--task"])
        .arg(task_file("thesis_trial_type_3.toml"))
        .args(["--h", "1.05", "--d", "0.6", "--output"])
        .arg(output)
        .output()
        .expect("handover runs")
}

#[test]
fn the_plan_goes_into_a_fifo_which_stays_a_fifo() {
    use std::os::unix::fs::FileTypeExt as _;
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("plan.fifo");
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
    let run = plan_to(&fifo);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    // Still a FIFO (checked first: had it been replaced, the reader would wait for ever).
    assert!(
        std::fs::symlink_metadata(&fifo)
            .unwrap()
            .file_type()
            .is_fifo()
    );
    let plan: serde_json::Value = serde_json::from_slice(&reader.join().unwrap()).unwrap();
    assert_eq!(plan["steps"].as_array().unwrap().len(), 20);
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn the_plan_to_dev_null_leaves_the_device() {
    use std::os::unix::fs::FileTypeExt as _;
    let run = plan_to(std::path::Path::new("/dev/null"));
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(
        std::fs::symlink_metadata("/dev/null")
            .unwrap()
            .file_type()
            .is_char_device()
    );
}

#[test]
fn the_plan_through_a_symlink_replaces_its_target_and_keeps_the_link() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("real.json");
    std::fs::write(&target, "OLD").unwrap();
    let link = dir.path().join("plan.json");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    let run = plan_to(&link);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert_eq!(std::fs::read_link(&link).unwrap(), target);
    let plan: serde_json::Value = serde_json::from_slice(&std::fs::read(&target).unwrap()).unwrap();
    assert_eq!(plan["cycles"], 5);
}

#[test]
fn a_read_only_plan_file_is_refused_and_kept() {
    use std::os::unix::fs::PermissionsExt as _;
    let dir = tempfile::tempdir().unwrap();
    let output = dir.path().join("plan.json");
    std::fs::write(&output, "OLD").unwrap();
    std::fs::set_permissions(&output, std::fs::Permissions::from_mode(0o444)).unwrap();
    let run = plan_to(&output);
    assert_eq!(run.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.starts_with("error: cannot write the plan: ") && stderr.contains("read-only"),
        "{stderr}"
    );
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert_eq!(std::fs::read_to_string(&output).unwrap(), "OLD");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

/// Runs `handover ARGS` with its stdout a pipe whose read end is already closed.
fn with_closed_stdout(args: &[&str]) -> std::process::Output {
    handover()
        .args(args)
        .stdout(output_set::testing::closed_pipe())
        .stderr(std::process::Stdio::piped())
        .output()
        .expect("handover runs")
}

/// Runs `handover ARGS` with its stdout `/dev/full`.
fn with_full_stdout(args: &[&str]) -> std::process::Output {
    handover()
        .args(args)
        .stdout(output_set::testing::full_device())
        .stderr(std::process::Stdio::piped())
        .output()
        .expect("handover runs")
}

fn plan_args(task: &str) -> Vec<&str> {
    vec!["plan", "--task", task, "--h", "1.05", "--d", "0.6"]
}

#[test]
fn a_closed_stdout_ends_every_printing_command_quietly_with_status_141() {
    let task = task_file("thesis_trial_type_3.toml");
    let task = task.to_str().unwrap();
    for args in [
        vec!["example-task"],
        vec!["example-task", "--trial", "fixed"],
        plan_args(task),
    ] {
        let run = with_closed_stdout(&args);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(141), "{args:?}: {stderr}");
        assert!(stderr.is_empty(), "{args:?}: {stderr}");
    }
}

#[test]
fn a_full_stdout_is_a_one_line_error_with_status_1_for_every_printing_command() {
    let task = task_file("thesis_trial_type_3.toml");
    let task = task.to_str().unwrap();
    for args in [vec!["example-task"], plan_args(task)] {
        let run = with_full_stdout(&args);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(
            stderr.starts_with("error: cannot write to standard output: "),
            "{args:?}: {stderr}"
        );
        assert_eq!(stderr.lines().count(), 1, "{args:?}: {stderr}");
    }
}

#[test]
fn a_report_that_cannot_be_printed_writes_no_plan() {
    let dir = tempfile::tempdir().unwrap();
    let output = dir.path().join("plan.json");
    std::fs::write(&output, "OLD").unwrap();
    let task = task_file("thesis_trial_type_3.toml");
    let mut args = plan_args(task.to_str().unwrap());
    args.extend(["--output", output.to_str().unwrap()]);
    let run = with_full_stdout(&args);
    assert_eq!(run.status.code(), Some(1));
    assert_eq!(std::fs::read_to_string(&output).unwrap(), "OLD");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn cycles_beyond_the_bound_are_refused_with_the_field_value_and_range() {
    let dir = tempfile::tempdir().unwrap();
    let task = std::fs::read_to_string(task_file("thesis_trial_type_3.toml")).unwrap();
    for cycles in ["10001", "1000000", "0"] {
        let text = task.replace("cycles = 5", &format!("cycles = {cycles}"));
        assert_ne!(text, task);
        let path = dir.path().join("long.toml");
        std::fs::write(&path, text).unwrap();
        let output = dir.path().join("plan.json");
        let run = handover()
            .args(["plan", "--task"])
            .arg(&path)
            .args(["--h", "1.05", "--d", "0.6", "--output"])
            .arg(&output)
            .output()
            .unwrap();
        assert_eq!(run.status.code(), Some(1));
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(
            stderr.contains(&format!(
                "long.toml: task field plan.cycles is {cycles}, allowed [1, 10000]"
            )),
            "{stderr}"
        );
        assert!(run.stdout.is_empty());
        assert!(!output.exists());
    }
}

#[test]
fn a_recording_without_frames_plans_nothing_and_exits_1() {
    use handover::mvnx::{Configuration, Writer, WriterSettings, synthetic};
    let dir = tempfile::tempdir().unwrap();
    let recording = dir.path().join("no-frames.mvnx");
    let header = synthetic::header(Configuration::FullBody, 60.0, 4);
    let file = std::fs::File::create(&recording).unwrap();
    Writer::new(file, &header, WriterSettings::default())
        .unwrap()
        .finish()
        .unwrap();
    let output = dir.path().join("plan.json");
    let run = handover()
        .args(["plan", "--task"])
        .arg(task_file("thesis_trial_type_3.toml"))
        .arg("--mvnx")
        .arg(&recording)
        .arg("--output")
        .arg(&output)
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.starts_with("error: recording ")
            && stderr.contains("no-frames.mvnx: no normal frame to search for the optimal frame"),
        "{stderr}"
    );
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(run.stdout.is_empty());
    assert!(!output.exists());
}

/// The `mvnx` binary beside this one (`cargo test --workspace` builds both).
fn mvnx() -> Command {
    let path = std::path::Path::new(env!("CARGO_BIN_EXE_handover")).with_file_name("mvnx");
    assert!(
        path.exists(),
        "{} is missing: build it with `cargo build -p mvnx-cli` (cargo test --workspace does)",
        path.display()
    );
    Command::new(path)
}

#[test]
fn handover_and_mvnx_optimal_find_the_same_frame_with_a_window_and_the_idle_filter() {
    let dir = tempfile::tempdir().unwrap();
    // The upper-body export: h from the task so that the plan is reachable.
    let task = std::fs::read_to_string(task_file("thesis_trial_type_3.toml")).unwrap();
    let with_h = task.replace(
        "pelvis_distance_from_base_m = 1.2",
        "pelvis_distance_from_base_m = 1.2\nhand_height_m = 1.05",
    );
    let task_path = dir.path().join("task.toml");
    std::fs::write(&task_path, with_h).unwrap();
    let recording = real("test_mocap.mvnx");
    let json = |run: std::process::Output| {
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        serde_json::from_slice::<serde_json::Value>(&run.stdout).unwrap()
    };
    let plan = |flags: &[&str]| {
        json(
            handover()
                .args(["plan", "--scoring", "standard", "--task"])
                .arg(&task_path)
                .arg("--mvnx")
                .arg(&recording)
                .args(flags)
                .output()
                .unwrap(),
        )
    };
    let global = plan(&[])["optimal_frame"].clone();
    // A window that leaves the whole recording's optimum (t = 0.6 s) out, and the idle filter.
    let global_time = global["time_s"].as_f64().unwrap();
    assert!(!(0.65..=1.9).contains(&global_time), "{global_time}");
    let flags = [
        "--from",
        "0.65",
        "--to",
        "1.9",
        "--drop-idle",
        "--idle-min-s",
        "0.3",
    ];
    let report = plan(&flags);
    let from_mvnx = json(
        mvnx()
            .args(["optimal", "--profile", "standard"])
            .arg(&recording)
            .args(flags)
            .output()
            .unwrap(),
    );
    let from_handover = &report["optimal_frame"];
    for field in [
        "frame_index",
        "ordinal",
        "time_s",
        "reba",
        "h_m",
        "d_unclamped_m",
        "d_m",
    ] {
        assert_eq!(from_handover[field], from_mvnx[field], "{field}");
    }
    // The window left the whole recording's optimum out.
    assert_ne!(from_handover["frame_index"], global["frame_index"]);
    // The worker's d is the frame's, before the task's safety range.
    assert_eq!(
        report["targets"]["worker"]["d_m"],
        from_mvnx["d_unclamped_m"]
    );
}
