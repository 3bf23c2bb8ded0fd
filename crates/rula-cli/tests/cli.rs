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
