//! End to end: `depth-pose synth` writes a sequence, `depth-pose score` turns it into a CSV
//! whose angles agree with the sequence's truth.

use std::path::Path;
use std::process::Command;

fn run(args: &[&str]) -> std::process::Output {
    let out = Command::new(env!("CARGO_BIN_EXE_depth-pose"))
        .args(args)
        .output()
        .expect("the binary runs");
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut reader = csv::Reader::from_path(path).expect("csv");
    let header = reader
        .headers()
        .expect("header")
        .iter()
        .map(str::to_owned)
        .collect();
    let rows = reader
        .records()
        .map(|r| r.expect("row").iter().map(str::to_owned).collect())
        .collect();
    (header, rows)
}

#[test]
fn synth_then_score_recovers_the_truth() {
    let dir = tempfile::tempdir().expect("tempdir");
    let seq = dir.path().join("seq");
    let s = seq.to_str().expect("utf-8 path");
    run(&["synth", "--out", s, "--frames", "6", "--azimuth-deg", "45"]);
    let csv_path = dir.path().join("rula.csv");
    run(&[
        "score",
        "--keypoints",
        &format!("{s}/keypoints"),
        "--depth",
        &format!("{s}/depth"),
        "--intrinsics",
        &format!("{s}/intrinsics.json"),
        "--settings",
        &format!("{s}/settings.json"),
        "--handle",
        &format!("{s}/handle.csv"),
        "-o",
        csv_path.to_str().expect("utf-8 path"),
    ]);
    let (header, rows) = read_csv(&csv_path);
    let (_, truth) = read_csv(&seq.join("truth.csv"));
    assert_eq!(rows.len(), 6);
    let col = |name: &str| header.iter().position(|h| h == name).expect(name);
    let (mut known, mut compared) = (0, 0);
    for (row, t) in rows.iter().zip(&truth) {
        assert_eq!(row[0], t[0]);
        if row[col("right_arm_rula")].is_empty() {
            assert!(
                !row[col("right_arm_rula_reason")].is_empty(),
                "an unknown score has a reason"
            );
            continue;
        }
        known += 1;
        let rula: u8 = row[col("right_arm_rula")].parse().expect("a score");
        assert!((1..=9).contains(&rula));
        if t[5] == "true" {
            compared += 1;
            let bend: f64 = row[col("right_elbow_bend_deg")].parse().expect("a number");
            let true_bend: f64 = t[4].parse().expect("a number");
            assert!((bend - true_bend).abs() < 5.0, "{bend} vs {true_bend}");
        }
    }
    assert!(known >= 3, "{known} of 6 frames scored");
    assert!(compared >= 1, "no frame with the right arm visible");
}

#[test]
fn bad_files_are_reported_and_good_frames_still_scored() {
    let dir = tempfile::tempdir().expect("tempdir");
    let seq = dir.path().join("seq");
    let s = seq.to_str().expect("utf-8 path");
    run(&["synth", "--out", s, "--frames", "3", "--z16"]);
    std::fs::write(
        seq.join("keypoints/frame_000001.json"),
        "[{\"keypoints\": 3}]",
    )
    .expect("write");
    let csv_path = dir.path().join("rula.csv");
    let out = run(&[
        "score",
        "--keypoints",
        &format!("{s}/keypoints"),
        "--depth",
        &format!("{s}/depth"),
        "--intrinsics",
        &format!("{s}/intrinsics.json"),
        "--neutral-handle",
        "--no-filter",
        "-o",
        csv_path.to_str().expect("utf-8 path"),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("frame_000001") && stderr.contains("keypoints"),
        "{stderr}"
    );
    let (header, rows) = read_csv(&csv_path);
    assert_eq!(rows.len(), 3);
    let reason = header
        .iter()
        .position(|h| h == "right_angles_reason")
        .expect("column");
    assert!(rows[1][reason].contains("invalid frame"), "{:?}", rows[1]);

    // A missing intrinsics file is an error naming it, and no CSV is written.
    let missing = Command::new(env!("CARGO_BIN_EXE_depth-pose"))
        .args([
            "score",
            "--keypoints",
            s,
            "--depth",
            s,
            "--intrinsics",
            "/nonexistent.json",
            "-o",
        ])
        .arg(dir.path().join("none.csv"))
        .output()
        .expect("runs");
    assert!(!missing.status.success());
    assert!(String::from_utf8_lossy(&missing.stderr).contains("/nonexistent.json"));
    assert!(!dir.path().join("none.csv").exists());

    // A field out of range: one line, the file, the field and what is allowed.
    let intrinsics = seq.join("intrinsics.json");
    let text = std::fs::read_to_string(&intrinsics).expect("read");
    let broken = text.replace("\"fx\": 615.0", "\"fx\": -1.0");
    assert_ne!(broken, text);
    std::fs::write(&intrinsics, broken).expect("write");
    let bad = Command::new(env!("CARGO_BIN_EXE_depth-pose"))
        .args(["score", "--keypoints", s, "--depth", s, "--intrinsics"])
        .arg(&intrinsics)
        .arg("-o")
        .arg(dir.path().join("bad.csv"))
        .output()
        .expect("runs");
    assert!(!bad.status.success());
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(
        stderr.trim_end(),
        format!(
            "error: {}: invalid intrinsics field fx: -1 must be a finite number > 0",
            intrinsics.display()
        ),
        "{stderr}"
    );
    assert!(!dir.path().join("bad.csv").exists());
}
