//! End-to-end tests of the `mvnx` binary.
#![allow(
    clippy::unwrap_used,
    reason = "test helpers outside #[test] functions panic on failure by design"
)]

use std::path::Path;
use std::process::{Command, Output};

fn mvnx(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mvnx"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

fn ok(output: &Output) -> String {
    assert!(
        output.status.success(),
        "stdout: {}\nstderr: {}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8(output.stdout.clone()).unwrap()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

#[test]
fn score_writes_frames_summary_and_figure_that_agree() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&mvnx(&["generate", "task.mvnx", "--frames", "960"], d));
    let table = ok(&mvnx(&["score", "task.mvnx", "--figure", "-o", "out"], d));
    assert!(table.contains("task"), "{table}");
    let csv = std::fs::read_to_string(d.join("out/task.frames.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let reba_col = header.iter().position(|h| *h == "reba").unwrap();
    let scores: Vec<u32> = lines
        .map(|l| l.split(',').nth(reba_col).unwrap().parse().unwrap())
        .collect();
    assert_eq!(scores.len(), 960);
    // The summary's statistics, recomputed from the per-frame rows.
    let summary = json(&d.join("out/task.summary.json"));
    let stats = &summary["summary"]["reba"];
    let mean = f64::from(scores.iter().sum::<u32>()) / scores.len() as f64;
    assert!((stats["mean"].as_f64().unwrap() - mean).abs() < 1e-9);
    let mut sorted = scores.clone();
    sorted.sort_unstable();
    assert_eq!(
        stats["median"].as_u64().unwrap(),
        u64::from(sorted[(sorted.len() - 1) / 2])
    );
    assert_eq!(
        stats["max"].as_u64().unwrap(),
        u64::from(*sorted.last().unwrap())
    );
    let low = scores.iter().filter(|&&s| (2..=3).contains(&s)).count() as f64 / 960.0;
    assert!((stats["band_share"][1].as_f64().unwrap() - low).abs() < 1e-12);
    // The optimal frame respects the clamp.
    let d_m = summary["optimal"]["d_m"].as_f64().unwrap();
    assert!((0.5..=0.8).contains(&d_m));
    assert!(
        std::fs::read_to_string(d.join("out/task.reba.svg"))
            .unwrap()
            .contains("<svg")
    );
    assert_eq!(
        &std::fs::read(d.join("out/task.reba.png")).unwrap()[1..4],
        b"PNG"
    );
}

#[test]
fn window_idle_filter_and_jsonl_reduce_the_frames() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&mvnx(&["generate", "task.mvnx.gz", "--frames", "1200"], d));
    ok(&mvnx(
        &[
            "score",
            "task.mvnx.gz",
            "--from",
            "2",
            "--to",
            "10",
            "--format",
            "jsonl",
            "-o",
            "w",
        ],
        d,
    ));
    let rows = std::fs::read_to_string(d.join("w/task.frames.jsonl")).unwrap();
    let times: Vec<f64> = rows
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["time_s"]
                .as_f64()
                .unwrap()
        })
        .collect();
    assert!(times.iter().all(|t| (2.0..=10.0).contains(t)));
    assert_eq!(times.len(), 481);
    ok(&mvnx(
        &[
            "score",
            "task.mvnx.gz",
            "--drop-idle",
            "-o",
            "i",
            "--no-frames",
        ],
        d,
    ));
    let summary = json(&d.join("i/task.summary.json"));
    // The 8 s task cycle stands still for 3 s (2 s at the very start): 7–8 s of the 20 s are idle.
    let dropped = summary["idle_frames_dropped"].as_u64().unwrap();
    assert!((360..=560).contains(&dropped), "{dropped}");
    let kept = summary["summary"]["reba"]["frames"].as_u64().unwrap();
    assert_eq!(kept + dropped, summary["frames_scored"].as_u64().unwrap());
    assert!(!d.join("i/task.frames.csv").exists());
}

#[test]
fn every_command_names_the_bad_recording_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&mvnx(&["generate", "good.mvnx", "--frames", "60"], d));
    let good = std::fs::read(d.join("good.mvnx")).unwrap();
    std::fs::write(d.join("cut.mvnx"), &good[..good.len() / 2]).unwrap();
    std::fs::write(d.join("binary.mvnx"), b"\x00\xff not xml").unwrap();
    for (args, file, reason) in [
        (
            &["info", "binary.mvnx"][..],
            "binary.mvnx",
            "before the root element",
        ),
        (
            &["optimal", "binary.mvnx"][..],
            "binary.mvnx",
            "malformed xml",
        ),
        (&["optimal", "cut.mvnx"][..], "cut.mvnx", "truncated"),
        (
            &["score", "cut.mvnx", "-o", "out"][..],
            "cut.mvnx",
            "truncated",
        ),
        (
            &["score", "binary.mvnx", "-o", "out"][..],
            "binary.mvnx",
            "malformed xml",
        ),
    ] {
        let output = mvnx(args, d);
        assert!(!output.status.success(), "{args:?}");
        let stderr = String::from_utf8_lossy(&output.stderr);
        let line = stderr
            .lines()
            .find(|line| line.contains(reason))
            .unwrap_or_else(|| panic!("{args:?}: no {reason:?} in {stderr}"));
        assert_eq!(line.matches(file).count(), 1, "{args:?}: {line}");
        assert!(
            line.starts_with(&format!("error: {file}: ")),
            "{args:?}: {line}"
        );
    }
}

#[test]
fn optimal_says_why_no_frame_was_left() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&mvnx(&["generate", "good.mvnx", "--frames", "60"], d));
    // Every joint angle of every frame NaN: each frame is skipped with its own error.
    let text = std::fs::read_to_string(d.join("good.mvnx")).unwrap();
    let mut parts = text.split("<jointAngle>");
    let mut broken = parts.next().unwrap().to_owned();
    for part in parts {
        let (_, rest) = part.split_once("</jointAngle>").unwrap();
        broken.push_str("<jointAngle>nan</jointAngle>");
        broken.push_str(rest);
    }
    std::fs::write(d.join("nan.mvnx"), broken).unwrap();
    let output = mvnx(&["optimal", "nan.mvnx"], d);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains(
            "nan.mvnx: no normal frame in the window to search: 60 frames were skipped, the first: "
        ) && stderr.contains("\"nan\" is not a finite number"),
        "{stderr}"
    );
}

#[test]
fn a_bad_file_fails_alone_and_leaves_no_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&mvnx(&["generate", "good.mvnx", "--frames", "120"], d));
    let good = std::fs::read(d.join("good.mvnx")).unwrap();
    std::fs::write(d.join("cut.mvnx"), &good[..good.len() / 2]).unwrap();
    let output = mvnx(
        &[
            "score",
            "good.mvnx",
            "cut.mvnx",
            "missing.mvnx",
            "-o",
            "out",
        ],
        d,
    );
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("cut.mvnx") && stderr.contains("truncated"),
        "{stderr}"
    );
    assert!(stderr.contains("missing.mvnx"), "{stderr}");
    // The system's reason is said once, not once per error in the chain.
    let reason = std::fs::read(d.join("missing.mvnx"))
        .unwrap_err()
        .to_string();
    assert_eq!(stderr.matches(reason.as_str()).count(), 1, "{stderr}");
    assert!(d.join("out/good.summary.json").exists());
    assert!(!d.join("out/cut.summary.json").exists());
    assert!(!d.join("out/cut.frames.csv").exists());
    let leftovers: Vec<_> = std::fs::read_dir(d.join("out"))
        .unwrap()
        .filter_map(Result::ok)
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    // Keeping what was read before the cut.
    ok(&mvnx(
        &["score", "cut.mvnx", "--allow-truncated", "-o", "kept"],
        d,
    ));
    let summary = json(&d.join("kept/cut.summary.json"));
    assert!(summary["truncated"].as_str().unwrap().contains("line"));
    assert!(summary["frames_scored"].as_u64().unwrap() > 10);
}

#[test]
fn optimal_prints_h_d_and_the_rule_and_upper_body_is_flagged() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&mvnx(
        &[
            "generate",
            "upper.mvnx",
            "--frames",
            "600",
            "--configuration",
            "upper-body",
        ],
        d,
    ));
    let output = mvnx(
        &[
            "optimal",
            "upper.mvnx",
            "--rule",
            "first-minimum",
            "--handedness",
            "left",
        ],
        d,
    );
    let text = ok(&output);
    let optimal: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(optimal["rule"], "first_minimum");
    assert_eq!(optimal["handedness"], "left");
    assert_eq!(optimal["legs"], "assumed_upper_body");
    let h = optimal["h_m"].as_f64().unwrap();
    let hand_z = optimal["hand_m"][2].as_f64().unwrap();
    let toe_z = optimal["toe_m"][2].as_f64().unwrap();
    assert!((h - (hand_z - toe_z).abs()).abs() < 1e-12);
    assert!(String::from_utf8_lossy(&output.stderr).contains("not measured"));
    let table = ok(&mvnx(&["score", "upper.mvnx", "-o", "o", "--no-frames"], d));
    assert!(table.contains("legs not tracked"), "{table}");
}

#[test]
fn conflicting_outputs_and_bad_inputs_are_refused_with_a_reason() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&mvnx(&["generate", "a.mvnx", "--frames", "10"], d));
    std::fs::create_dir(d.join("x")).unwrap();
    std::fs::copy(d.join("a.mvnx"), d.join("x/a.mvnx")).unwrap();
    let output = mvnx(&["score", "a.mvnx", "x/a.mvnx"], d);
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("same outputs"));
    let output = mvnx(&["score", "a.mvnx", "--from", "5", "--to", "1"], d);
    assert!(String::from_utf8_lossy(&output.stderr).contains("time window"));
    let output = mvnx(&["score", "a.mvnx", "--load-kg=-3"], d);
    assert!(String::from_utf8_lossy(&output.stderr).contains("load-kg"));
    // Above rula-core's 1000 kg too, before any frame is scored.
    let output = mvnx(&["score", "a.mvnx", "--load-kg=2000"], d);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success());
    assert!(
        stderr.contains("--load-kg: load.load_kg = 2000 is outside the allowed range [0, 1000]"),
        "{stderr}"
    );
    let output = mvnx(&["score", "a.mvnx", "--median-window", "4"], d);
    assert!(String::from_utf8_lossy(&output.stderr).contains("median_window_frames"));
}
