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
