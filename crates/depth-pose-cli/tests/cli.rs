//! End to end: `depth-pose synth` writes a sequence, `depth-pose score` turns it into a CSV
//! whose angles agree with the sequence's truth.

use std::path::Path;
use std::process::{Command, Stdio};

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

/// Runs the binary on `args` with the given stdout and stderr, without checking the outcome.
fn run_with(args: &[&str], stdout: Stdio, stderr: Stdio) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_depth-pose"))
        .args(args)
        .stdout(stdout)
        .stderr(stderr)
        .output()
        .expect("the binary runs")
}

fn score_args(s: &str, output: &str) -> Vec<String> {
    [
        "score",
        "--keypoints",
        &format!("{s}/keypoints"),
        "--depth",
        &format!("{s}/depth"),
        "--intrinsics",
        &format!("{s}/intrinsics.json"),
        "--neutral-handle",
        "-o",
        output,
    ]
    .map(str::to_owned)
    .to_vec()
}

fn strs(args: &[String]) -> Vec<&str> {
    args.iter().map(String::as_str).collect()
}

#[test]
fn a_run_that_scores_nothing_fails_without_statistics_and_keeps_the_old_csv() {
    let dir = tempfile::tempdir().expect("tempdir");
    let seq = dir.path().join("seq");
    let s = seq.to_str().expect("utf-8 path");
    run(&["synth", "--out", s, "--frames", "3"]);
    for i in 0..3 {
        std::fs::write(seq.join(format!("depth/frame_{i:06}.png")), "not a png").expect("write");
    }
    let csv_path = dir.path().join("rula.csv");
    std::fs::write(&csv_path, "OLD\n").expect("write");
    let args = score_args(s, csv_path.to_str().expect("utf-8 path"));
    let out = run_with(&strs(&args), Stdio::null(), Stdio::piped());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 4, "{stderr}");
    assert!(
        lines[..3].iter().all(|l| l.starts_with("warning: frame")),
        "{stderr}"
    );
    assert_eq!(
        lines[3],
        "error: nothing could be scored: 3 of 3 frames unreadable (see the warnings); no csv written"
    );
    assert!(!stderr.contains("frames scored"), "{stderr}");
    assert_eq!(std::fs::read_to_string(&csv_path).expect("read"), "OLD\n");

    // No frames at all: an MMPose video file whose frames have no depth image to pair with.
    let instances = std::fs::read_to_string(seq.join("keypoints/frame_000000.json")).expect("read");
    let video = dir.path().join("video.json");
    std::fs::write(
        &video,
        format!("[{{\"frame_id\": 0, \"instances\": {instances}}}]"),
    )
    .expect("write");
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).expect("mkdir");
    let out = run_with(
        &[
            "score",
            "--keypoints",
            video.to_str().expect("utf-8"),
            "--depth",
            empty.to_str().expect("utf-8"),
            "--intrinsics",
            &format!("{s}/intrinsics.json"),
            "--neutral-handle",
            "-o",
            csv_path.to_str().expect("utf-8"),
        ],
        Stdio::null(),
        Stdio::piped(),
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert_eq!(
        stderr.lines().last(),
        Some(
            format!(
                "error: nothing to score: no keypoint frame is paired with a depth image in {}; no csv written",
                empty.display()
            )
            .as_str()
        ),
        "{stderr}"
    );
    assert!(!stderr.contains("frames scored"), "{stderr}");
    assert_eq!(std::fs::read_to_string(&csv_path).expect("read"), "OLD\n");
}

#[test]
fn synth_refuses_parameters_outside_their_ranges_and_writes_nothing() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out_dir = dir.path().join("seq");
    let o = out_dir.to_str().expect("utf-8 path");
    // Ranges as the README documents them: frames [1, 18000], distance [0.3, 5] m (the D435's
    // minimum depth to the scorer's default maximum depth of 6 m), azimuth [-180, 180] deg.
    for (flag, value, range) in [
        ("--distance-m", "NaN", "[0.3, 5] m"),
        ("--distance-m", "inf", "[0.3, 5] m"),
        ("--distance-m", "0", "[0.3, 5] m"),
        ("--distance-m", "-1", "[0.3, 5] m"),
        ("--distance-m", "0.29", "[0.3, 5] m"),
        ("--distance-m", "5.01", "[0.3, 5] m"),
        ("--azimuth-deg", "NaN", "[-180, 180] deg"),
        ("--azimuth-deg", "-inf", "[-180, 180] deg"),
        ("--azimuth-deg", "180.5", "[-180, 180] deg"),
        ("--frames", "0", "[1, 18000]"),
        ("--frames", "18001", "[1, 18000]"),
    ] {
        let out = run_with(
            &["synth", "--out", o, &format!("{flag}={value}")],
            Stdio::null(),
            Stdio::piped(),
        );
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{flag} {value}: {stderr}");
        let shown = value.parse::<f64>().expect("a number");
        assert_eq!(
            stderr.trim_end(),
            format!("error: {flag} {shown} is outside the allowed range {range}"),
            "{flag} {value}"
        );
        assert!(!out_dir.exists(), "{flag} {value} wrote {o}");
    }
    // The ends of the ranges are allowed, and what they write is scored.
    for (distance, azimuth) in [("0.3", "-180"), ("5", "180")] {
        let seq = dir.path().join(format!("seq-{distance}"));
        let s = seq.to_str().expect("utf-8 path");
        run(&[
            "synth",
            "--out",
            s,
            "--frames",
            "1",
            "--distance-m",
            distance,
            "--azimuth-deg",
            azimuth,
        ]);
        let csv_path = dir.path().join(format!("rula-{distance}.csv"));
        let mut args = score_args(s, csv_path.to_str().expect("utf-8 path"));
        args.extend(["--settings".to_owned(), format!("{s}/settings.json")]);
        run(&strs(&args));
        assert_eq!(read_csv(&csv_path).1.len(), 1);
    }
}

/// CRC-32 (ISO 3309, the PNG chunk checksum), bit by bit.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFF_u32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 == 1 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

#[test]
fn a_depth_png_of_another_size_than_the_intrinsics_is_refused_naming_both() {
    assert_eq!(
        crc32(b"123456789"),
        0xCBF4_3926,
        "the published CRC-32 check value"
    );
    let dir = tempfile::tempdir().expect("tempdir");
    let seq = dir.path().join("seq");
    let s = seq.to_str().expect("utf-8 path");
    run(&["synth", "--out", s, "--frames", "3"]);
    // Frame 1: a whole, valid 16-bit PNG of 1280 x 720 (the intrinsics say 640 x 480).
    let wrong = depth_pose::DepthImage::try_new(1280, 720, vec![1000; 1280 * 720], 0.001)
        .expect("image")
        .to_png_bytes()
        .expect("png");
    let wrong_path = seq.join("depth/frame_000001.png");
    std::fs::write(&wrong_path, wrong).expect("write");
    // Frame 2: only a PNG header declaring 20000 x 20000 (800 MB of pixels). Refused from the
    // header alone, so no decoder reads on to find that the image data are missing.
    let mut ihdr = b"IHDR".to_vec();
    ihdr.extend(20_000_u32.to_be_bytes());
    ihdr.extend(20_000_u32.to_be_bytes());
    ihdr.extend([16, 0, 0, 0, 0]);
    let mut huge = vec![0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1A, b'\n'];
    huge.extend(13_u32.to_be_bytes());
    huge.extend(&ihdr);
    huge.extend(crc32(&ihdr).to_be_bytes());
    let huge_path = seq.join("depth/frame_000002.png");
    std::fs::write(&huge_path, huge).expect("write");

    let csv_path = dir.path().join("rula.csv");
    let args = score_args(s, csv_path.to_str().expect("utf-8 path"));
    let out = run(&strs(&args));
    let stderr = String::from_utf8_lossy(&out.stderr);
    for (frame, path, size) in [
        ("frame_000001", &wrong_path, "1280x720"),
        ("frame_000002", &huge_path, "20000x20000"),
    ] {
        let line = format!(
            "warning: frame \"{frame}\" skipped: {}: depth image is {size} but the intrinsics describe 640x480",
            path.display()
        );
        assert!(stderr.lines().any(|l| l == line), "{line}\n{stderr}");
    }
    assert!(stderr.contains("1 frames scored, 2 unreadable"), "{stderr}");
    assert_eq!(read_csv(&csv_path).1.len(), 3);
}

#[test]
fn stdout_broken_pipe_exits_141_quietly_and_a_full_disk_is_a_one_line_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    let seq = dir.path().join("seq");
    let s = seq.to_str().expect("utf-8 path");
    run(&["synth", "--out", s, "--frames", "2", "--z16"]);
    let csv_path = dir.path().join("rula.csv");
    let to_file = score_args(s, csv_path.to_str().expect("utf-8 path"));
    run(&strs(&to_file));
    let to_stdout = score_args(s, "-");

    // `-o -` writes the same csv to stdout.
    let out = run_with(&strs(&to_stdout), Stdio::piped(), Stdio::piped());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(out.stdout, std::fs::read(&csv_path).expect("read"));

    let no_space = "error: cannot write to standard output: No space left on device (os error 28)";
    for (args, full_message) in [
        (vec!["--help"], no_space.to_owned()),
        (vec!["--version"], no_space.to_owned()),
        (
            strs(&to_stdout),
            format!(
                "error: cannot write the csv: {}",
                &no_space["error: ".len()..]
            ),
        ),
    ] {
        // Broken pipe: exit status 141 (128 + SIGPIPE), nothing on stderr but the warnings.
        let out = run_with(&args, output_set::testing::closed_pipe(), Stdio::piped());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(141), "{args:?}: {stderr}");
        assert!(
            !stderr.contains("error") && !stderr.contains("panicked"),
            "{args:?}: {stderr}"
        );
        // Full disk: one line, exit status 1.
        let out = run_with(&args, output_set::testing::full_device(), Stdio::piped());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert_eq!(
            stderr.lines().last(),
            Some(full_message.as_str()),
            "{args:?}"
        );
        assert_eq!(
            stderr.lines().filter(|l| l.starts_with("error")).count(),
            1,
            "{args:?}: {stderr}"
        );
    }
    // A stderr that cannot be written is no panic: the exit status still tells (1 for a
    // missing intrinsics file, 0 for a good run).
    let mut missing = to_file.clone();
    missing[6] = "/nonexistent.json".to_owned();
    let out = run_with(
        &strs(&missing),
        Stdio::null(),
        output_set::testing::full_device(),
    );
    assert_eq!(out.status.code(), Some(1));
    let out = run_with(
        &strs(&to_file),
        Stdio::null(),
        output_set::testing::full_device(),
    );
    assert_eq!(out.status.code(), Some(0));
}

/// Renames the synth sequence's frames `frame_00000i` to `i` (unpadded), so that a plain
/// sort would put `10` before `2`.
fn unpad(seq: &Path, frames: usize) {
    for i in 0..frames {
        for (dir, ext) in [("keypoints", "json"), ("depth", "png")] {
            std::fs::rename(
                seq.join(format!("{dir}/frame_{i:06}.{ext}")),
                seq.join(format!("{dir}/{i}.{ext}")),
            )
            .expect("rename");
        }
    }
}

#[test]
fn a_missing_keypoint_file_keeps_its_slot_and_time_and_frames_are_in_natural_order() {
    let dir = tempfile::tempdir().expect("tempdir");
    let seq = dir.path().join("seq");
    let s = seq.to_str().expect("utf-8 path");
    run(&["synth", "--out", s, "--frames", "12"]);
    unpad(&seq, 12);
    std::fs::remove_file(seq.join("keypoints/3.json")).expect("remove");
    let csv_path = dir.path().join("rula.csv");
    let args = score_args(s, csv_path.to_str().expect("utf-8 path"));
    let out = run(&strs(&args));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("warning: frame \"3\" skipped: no keypoint file for frame \"3\""),
        "{stderr}"
    );
    assert!(
        stderr.contains("11 frames scored, 1 unreadable"),
        "{stderr}"
    );
    let (header, rows) = read_csv(&csv_path);
    let names: Vec<&str> = rows.iter().map(|r| r[0].as_str()).collect();
    let expected: Vec<String> = (0..12).map(|i| i.to_string()).collect();
    assert_eq!(
        names,
        expected.iter().map(String::as_str).collect::<Vec<_>>()
    );
    let time = header.iter().position(|h| h == "time_s").expect("column");
    for (i, row) in rows.iter().enumerate() {
        let t: f64 = row[time].parse().expect("a time");
        assert!((t - i as f64 / 30.0).abs() < 1e-6, "frame {i}: {t}");
    }
    let reason = header
        .iter()
        .position(|h| h == "right_full_rula_reason")
        .expect("column");
    assert!(rows[3][reason].contains("invalid frame"), "{:?}", rows[3]);
}

#[test]
fn duplicate_rows_in_handle_and_timestamps_are_errors_naming_both_lines() {
    let dir = tempfile::tempdir().expect("tempdir");
    let seq = dir.path().join("seq");
    let s = seq.to_str().expect("utf-8 path");
    run(&["synth", "--out", s, "--frames", "2"]);
    let csv_path = dir.path().join("rula.csv");
    for (flag, file, text) in [
        (
            "--handle",
            "handle_dup.csv",
            "frame,yaw_deg,roll_deg\nframe_000000,1,2\nframe_000001,1,2\nframe_000000,3,4\n",
        ),
        (
            "--timestamps",
            "time_dup.csv",
            "frame,time_s\nframe_000000,0.0\nframe_000000,0.5\n",
        ),
    ] {
        let path = seq.join(file);
        std::fs::write(&path, text).expect("write");
        let mut args = score_args(s, csv_path.to_str().expect("utf-8 path"));
        if flag == "--handle" {
            args.retain(|a| a != "--neutral-handle");
        }
        args.push(flag.to_owned());
        args.push(path.to_str().expect("utf-8").to_owned());
        let out = run_with(&strs(&args), Stdio::null(), Stdio::piped());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{stderr}");
        let line = if flag == "--handle" { 4 } else { 3 };
        assert!(
            stderr.contains(&format!(
                "{}: line {line}: frame \"frame_000000\" is already given on line 2",
                path.display()
            )),
            "{stderr}"
        );
        assert!(!csv_path.exists());
    }
}

#[test]
fn depth_images_named_by_capture_time_give_the_time_column() {
    let dir = tempfile::tempdir().expect("tempdir");
    let seq = dir.path().join("seq");
    let s = seq.to_str().expect("utf-8 path");
    run(&["synth", "--out", s, "--frames", "3"]);
    // Times whose plain and natural orders both differ from their numeric order.
    let times = ["9.5", "10.25", "10.5"];
    for (i, t) in times.iter().enumerate() {
        for (d, ext) in [("keypoints", "json"), ("depth", "png")] {
            std::fs::rename(
                seq.join(format!("{d}/frame_{i:06}.{ext}")),
                seq.join(format!("{d}/{t}.{ext}")),
            )
            .expect("rename");
        }
    }
    let csv_path = dir.path().join("rula.csv");
    run(&strs(&score_args(s, csv_path.to_str().expect("utf-8"))));
    let (_, rows) = read_csv(&csv_path);
    let got: Vec<(&str, &str)> = rows
        .iter()
        .map(|r| (r[0].as_str(), r[1].as_str()))
        .collect();
    assert_eq!(
        got,
        [
            ("9.5", "9.500000"),
            ("10.25", "10.250000"),
            ("10.5", "10.500000")
        ]
    );
}

/// The synth sequence's keypoints of frame `i`: (x, y, score) per COCO keypoint.
fn synth_keypoints(seq: &Path, i: usize) -> Vec<(f64, f64, f64)> {
    let text =
        std::fs::read_to_string(seq.join(format!("keypoints/frame_{i:06}.json"))).expect("read");
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    let inst = &v[0];
    let points = inst["keypoints"].as_array().expect("list");
    let scores = inst["keypoint_scores"].as_array().expect("list");
    points
        .iter()
        .zip(scores)
        .map(|(p, s)| {
            (
                p[0].as_f64().expect("x"),
                p[1].as_f64().expect("y"),
                s.as_f64().expect("score"),
            )
        })
        .collect()
}

/// One instance as MMPose's `split_instances` writes it (the demo's `--save-predictions`).
fn mmpose_instance(kp: &[(f64, f64, f64)]) -> serde_json::Value {
    let xs: Vec<f64> = kp.iter().map(|k| k.0).collect();
    let ys: Vec<f64> = kp.iter().map(|k| k.1).collect();
    let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let max = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    serde_json::json!({
        "keypoints": kp.iter().map(|k| [k.0, k.1]).collect::<Vec<_>>(),
        "keypoint_scores": kp.iter().map(|k| k.2).collect::<Vec<_>>(),
        "bbox": [[min(&xs), min(&ys), max(&xs), max(&ys)]],
        "bbox_score": 0.98,
    })
}

fn column(path: &Path, name: &str) -> Vec<String> {
    let (header, rows) = read_csv(path);
    let c = header.iter().position(|h| h == name).expect(name);
    rows.into_iter().map(|r| r[c].clone()).collect()
}

#[test]
fn mmpose_per_image_results_coco_results_and_video_json_pair_with_the_right_depth() {
    let dir = tempfile::tempdir().expect("tempdir");
    let seq = dir.path().join("seq");
    let s = seq.to_str().expect("utf-8 path");
    let n = 4;
    run(&["synth", "--out", s, "--frames", "4", "--azimuth-deg", "35"]);
    let base = dir.path().join("base.csv");
    let mut args = score_args(s, base.to_str().expect("utf-8"));
    args.push("--no-filter".to_owned());
    run(&strs(&args));
    let want = column(&base, "right_pitch_deg");
    assert!(
        want.iter().filter(|c| !c.is_empty()).count() >= 2,
        "{want:?}"
    );
    let kps: Vec<Vec<(f64, f64, f64)>> = (0..n).map(|i| synth_keypoints(&seq, i)).collect();
    let score_with = |keypoints: &Path, depth: &Path, out: &str| {
        let out = dir.path().join(out);
        let mut a = score_args(s, out.to_str().expect("utf-8"));
        a[2] = keypoints.to_str().expect("utf-8").to_owned();
        a[4] = depth.to_str().expect("utf-8").to_owned();
        a.push("--no-filter".to_owned());
        run(&strs(&a));
        out
    };

    // 1. The demo's per-image `results_<stem>.json`, paired with `<stem>.png`.
    let per_image = dir.path().join("per_image");
    std::fs::create_dir(&per_image).expect("mkdir");
    for (i, kp) in kps.iter().enumerate() {
        let doc = serde_json::json!({
            "meta_info": {"dataset_name": "coco", "num_keypoints": 17},
            "instance_info": [mmpose_instance(kp)],
        });
        std::fs::write(
            per_image.join(format!("results_frame_{i:06}.json")),
            serde_json::to_string_pretty(&doc).expect("json"),
        )
        .expect("write");
    }
    let out = score_with(&per_image, &seq.join("depth"), "per_image.csv");
    assert_eq!(column(&out, "right_pitch_deg"), want);

    // 2. A COCO results file for the whole set, in another order, with a second person on
    // one image; depth images named by the COCO image_id.
    let coco_depth = dir.path().join("coco_depth");
    std::fs::create_dir(&coco_depth).expect("mkdir");
    let mut results = Vec::new();
    for i in [2, 0, 3, 1] {
        let id = 100 + i;
        std::fs::copy(
            seq.join(format!("depth/frame_{i:06}.png")),
            coco_depth.join(format!("{id:012}.png")),
        )
        .expect("copy");
        let flat: Vec<f64> = kps[i].iter().flat_map(|k| [k.0, k.1, k.2]).collect();
        results.push(serde_json::json!({
            "image_id": id, "category_id": 1, "keypoints": flat, "score": 0.97,
            "bbox": [10.0, 20.0, 300.0, 400.0],
        }));
        if i == 3 {
            let faint: Vec<f64> = kps[i].iter().flat_map(|k| [k.0 + 5.0, k.1, 0.1]).collect();
            results.push(serde_json::json!({
                "image_id": id, "category_id": 1, "keypoints": faint, "score": 0.2,
            }));
        }
    }
    let coco = dir.path().join("person_keypoints_results.json");
    std::fs::write(&coco, serde_json::to_string(&results).expect("json")).expect("write");
    let out = score_with(&coco, &coco_depth, "coco.csv");
    assert_eq!(column(&out, "right_pitch_deg"), want);

    // 3. The demo's video JSON, frame_id counted from 1 and listed out of order, frame 3
    // (frame_id 3) missing: paired by frame_id, not by position.
    let frames: Vec<serde_json::Value> = [3, 0, 1]
        .iter()
        .map(|&i| serde_json::json!({"frame_id": i + 1, "instances": [mmpose_instance(&kps[i])]}))
        .collect();
    let video = dir.path().join("results_video.json");
    std::fs::write(
        &video,
        serde_json::to_string(&serde_json::json!({"meta_info": {}, "instance_info": frames}))
            .expect("json"),
    )
    .expect("write");
    let out = score_with(&video, &seq.join("depth"), "video.csv");
    let got = column(&out, "right_pitch_deg");
    assert_eq!(got.len(), n);
    for i in [0, 1, 3] {
        assert_eq!(got[i], want[i], "frame {i}");
    }
    assert_eq!(got[2], "");
    assert!(column(&out, "right_angles_reason")[2].contains("invalid frame"));
}

#[test]
fn intrinsics_from_a_ros_camera_info_and_rs_enumerate_devices_score_like_realsense_json() {
    let dir = tempfile::tempdir().expect("tempdir");
    let seq = dir.path().join("seq");
    let s = seq.to_str().expect("utf-8 path");
    run(&["synth", "--out", s, "--frames", "2"]);
    let base = dir.path().join("base.csv");
    run(&strs(&score_args(s, base.to_str().expect("utf-8"))));
    let want = column(&base, "right_pitch_deg");
    // The synth camera (fx 615, principal point 320.5, 239.5) as ROS 2 and
    // rs-enumerate-devices print it.
    let ros2 = dir.path().join("camera_info.yaml");
    std::fs::write(
        &ros2,
        "header:\n  stamp:\n    sec: 0\n    nanosec: 0\n  frame_id: camera_color_optical_frame\nheight: 480\nwidth: 640\ndistortion_model: plumb_bob\nd:\n- 0.0\n- 0.0\n- 0.0\n- 0.0\n- 0.0\nk:\n- 615.0\n- 0.0\n- 320.5\n- 0.0\n- 615.0\n- 239.5\n- 0.0\n- 0.0\n- 1.0\nr:\n- 1.0\n- 0.0\n- 0.0\n- 0.0\n- 1.0\n- 0.0\n- 0.0\n- 0.0\n- 1.0\np:\n- 615.0\n- 0.0\n- 320.5\n- 0.0\n- 0.0\n- 615.0\n- 239.5\n- 0.0\n- 0.0\n- 0.0\n- 1.0\n- 0.0\nbinning_x: 0\nbinning_y: 0\nroi:\n  x_offset: 0\n  y_offset: 0\n  height: 0\n  width: 0\n  do_rectify: false\n---\n",
    )
    .expect("write");
    let rs = dir.path().join("calib.txt");
    std::fs::write(
        &rs,
        " Intrinsic of \"Color\" / 640x480 / {YUYV/RGB8/BGR8/RGBA8/BGRA8/Y16}\n  Width:      \t640\n  Height:     \t480\n  PPX:        \t320.5\n  PPY:        \t239.5\n  Fx:         \t615\n  Fy:         \t615\n  Distortion: \tInverse Brown Conrady\n  Coeffs:     \t0  \t0  \t0  \t0  \t0  \n  FOV (deg):  \t54.97 x 42.63\n\n",
    )
    .expect("write");
    for (file, name) in [(&ros2, "ros2.csv"), (&rs, "rs.csv")] {
        let out = dir.path().join(name);
        let mut a = score_args(s, out.to_str().expect("utf-8"));
        a[6] = file.to_str().expect("utf-8").to_owned();
        run(&strs(&a));
        assert_eq!(column(&out, "right_pitch_deg"), want, "{name}");
    }
}
