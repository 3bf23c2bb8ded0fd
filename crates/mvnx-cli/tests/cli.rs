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

// ---- Real recordings (crates/mvnx/tests/data, see its README) and issue #23 ----

/// The real MVNX exports the mvnx crate keeps as test data (not written by this project).
fn real(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../mvnx/tests/data")
        .join(name)
}

/// Copies a real recording into `dir` and returns its text.
fn copy_real(name: &str, dir: &Path) -> String {
    std::fs::copy(real(name), dir.join(name)).unwrap();
    std::fs::read_to_string(real(name)).unwrap()
}

/// The `type` and `index` of every `<frame ...>` start tag, read from the text.
fn frame_tags(text: &str) -> Vec<(String, Option<i64>)> {
    let attribute = |tag: &str, name: &str| {
        let key = format!(" {name}=\"");
        tag.find(&key).map(|at| {
            let rest = &tag[at + key.len()..];
            rest[..rest.find('"').unwrap()].to_owned()
        })
    };
    text.match_indices("<frame ")
        .map(|(i, _)| {
            let tag = &text[i..i + text[i..].find('>').unwrap()];
            (
                attribute(tag, "type").unwrap(),
                attribute(tag, "index").map(|v| v.parse().unwrap()),
            )
        })
        .collect()
}

fn failed(output: &Output) -> String {
    assert!(
        !output.status.success(),
        "stdout: {}",
        String::from_utf8_lossy(&output.stdout)
    );
    String::from_utf8(output.stderr.clone()).unwrap()
}

fn csv_column(csv: &str, name: &str) -> Vec<f64> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == name).unwrap();
    lines
        .map(|l| l.split(',').nth(col).unwrap().parse().unwrap())
        .collect()
}

#[test]
fn every_command_reads_both_real_recordings() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (name, version, configuration, normal, special) in [
        ("test_mocap.mvnx", "4", "UpperBody", 112u64, 3u64),
        ("Meri-020.mvnx", "3", "FullBody", 4, 2),
    ] {
        let text = copy_real(name, d);
        let tags = frame_tags(&text);
        // The counts, from the text: normal frames have type "normal" and no negative index.
        let normal_in_text = tags
            .iter()
            .filter(|(t, i)| t == "normal" && i.is_none_or(|i| i >= 0))
            .count() as u64;
        assert_eq!(
            (normal_in_text, tags.len() as u64 - normal_in_text),
            (normal, special)
        );
        let info = ok(&mvnx(&["info", name], d));
        assert!(
            info.contains(&format!("mvnx version    {version}")),
            "{info}"
        );
        assert!(
            info.contains(&format!("configuration   {configuration}")),
            "{info}"
        );
        let output = mvnx(&["score", name, "--figure", "-o", "out"], d);
        let table = ok(&output);
        let stderr = String::from_utf8_lossy(&output.stderr);
        // Nothing skipped: no frame errors (the MVN 4 special frames and the hyperextended
        // elbows were errors before), no unknown types.
        assert!(
            !stderr.contains("skipped") && !stderr.contains("warning"),
            "{stderr}"
        );
        assert!(table.contains(&name.replace(".mvnx", "")), "{table}");
        let stem = name.trim_end_matches(".mvnx");
        let summary = json(&d.join(format!("out/{stem}.summary.json")));
        assert_eq!(summary["frames_read"], normal, "{name}");
        assert_eq!(summary["special_frames"], special, "{name}");
        assert_eq!(summary["frames_scored"], normal, "{name}");
        assert_eq!(summary["frames_with_errors"], 0, "{name}");
        assert_eq!(summary["summary"]["reba"]["frames"], normal, "{name}");
        let csv = std::fs::read_to_string(d.join(format!("out/{stem}.frames.csv"))).unwrap();
        assert_eq!(csv.lines().count() as u64, normal + 1);
        assert!(d.join(format!("out/{stem}.reba.png")).exists());
        ok(&mvnx(
            &[
                "score",
                name,
                "--format",
                "jsonl",
                "--all-channels",
                "-o",
                "j",
            ],
            d,
        ));
        let rows = std::fs::read_to_string(d.join(format!("j/{stem}.frames.jsonl"))).unwrap();
        assert_eq!(rows.lines().count() as u64, normal);
        for rule in ["longest-run", "first-minimum"] {
            let output = mvnx(&["optimal", name, "--rule", rule], d);
            let optimal: serde_json::Value = serde_json::from_str(&ok(&output)).unwrap();
            assert!(optimal["d_m"].as_f64().unwrap().is_finite());
            // Upper body: h from an untracked toe is said to be not measured, in the JSON
            // and on stderr.
            let upper = configuration == "UpperBody";
            assert_eq!(optimal["h_measured"], !upper, "{name}");
            assert_eq!(
                String::from_utf8_lossy(&output.stderr).contains("h is not measured"),
                upper
            );
        }
        assert_eq!(
            summary["optimal"]["h_measured"],
            configuration != "UpperBody"
        );
        assert_eq!(
            table.contains("h is not measured"),
            configuration == "UpperBody",
            "{table}"
        );
    }
    // test_mocap's hyperextended left elbow (below -30 deg in 12 frames) is scored in the
    // published end band, lower arm "< 60°" → 2, not skipped.
    let csv = std::fs::read_to_string(d.join("out/test_mocap.frames.csv")).unwrap();
    let elbow = csv_column(&csv, "left_elbow_flexion_deg");
    let lower_arm = csv_column(&csv, "left_lower_arm");
    let hyper: Vec<usize> = (0..elbow.len()).filter(|&i| elbow[i] < -30.0).collect();
    assert_eq!(hyper.len(), 12);
    assert!(hyper.iter().all(|&i| lower_arm[i] == 2.0));
}

#[test]
fn nothing_scored_fails_and_the_summary_holds_no_statistics() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let text = copy_real("Meri-020.mvnx", d);
    // A window past the end (the 4 frames span 0..0.012 s).
    let stderr = failed(&mvnx(
        &["score", "Meri-020.mvnx", "--from", "100", "-o", "w"],
        d,
    ));
    assert!(
        stderr.contains(
            "Meri-020.mvnx: nothing to summarise: no normal frame lies in the window --from 100 s"
        ),
        "{stderr}"
    );
    let summary = json(&d.join("w/Meri-020.summary.json"));
    assert!(summary["summary"].is_null(), "{summary}");
    assert_eq!(summary["frames_read"], 4);
    // No frames at all, and only the special frames.
    let first = text.find("<frame ").unwrap();
    let normal = text.find("<frame time=\"0\" index=\"0\"").unwrap();
    let end = text.find("</frames>").unwrap();
    std::fs::write(
        d.join("none.mvnx"),
        format!("{}{}", &text[..first], &text[end..]),
    )
    .unwrap();
    std::fs::write(
        d.join("special.mvnx"),
        format!("{}{}", &text[..normal], &text[end..]),
    )
    .unwrap();
    for name in ["none", "special"] {
        let stderr = failed(&mvnx(&["score", &format!("{name}.mvnx"), "-o", "n"], d));
        assert!(stderr.contains("has no normal frame to score"), "{stderr}");
        assert!(json(&d.join(format!("n/{name}.summary.json")))["summary"].is_null());
        let stderr = failed(&mvnx(&["optimal", &format!("{name}.mvnx")], d));
        assert!(stderr.contains("no normal frame"), "{stderr}");
    }
    // Every frame skipped.
    ok(&mvnx(&["generate", "good.mvnx", "--frames", "30"], d));
    let good = std::fs::read_to_string(d.join("good.mvnx")).unwrap();
    let mut parts = good.split("<jointAngle>");
    let mut broken = parts.next().unwrap().to_owned();
    for part in parts {
        broken.push_str("<jointAngle>nan");
        broken.push_str(&part[part.find('<').unwrap()..]);
    }
    std::fs::write(d.join("nan.mvnx"), broken).unwrap();
    let output = mvnx(&["score", "nan.mvnx", "good.mvnx", "-o", "s"], d);
    let stderr = failed(&output);
    assert!(
        stderr.contains(
            "nan.mvnx: nothing to summarise: none of the 30 frames in the window could be scored"
        ),
        "{stderr}"
    );
    assert!(stderr.contains("1 of 2 files failed"), "{stderr}");
    // No statistics of nothing anywhere: the other file's row is there, this one's is not.
    let table = String::from_utf8_lossy(&output.stdout);
    assert!(table.contains("good") && !table.contains("nan "), "{table}");
    assert!(json(&d.join("s/nan.summary.json"))["summary"].is_null());
    // Every frame idle: the task cycle's first 2 s stand still (a 2 mm sway).
    ok(&mvnx(&["generate", "idle.mvnx", "--frames", "100"], d));
    let stderr = failed(&mvnx(
        &[
            "score",
            "idle.mvnx",
            "--drop-idle",
            "--idle-min-s",
            "1",
            "-o",
            "i",
        ],
        d,
    ));
    assert!(
        stderr.contains(
            "idle.mvnx: nothing to summarise: all 100 scored frames were dropped as idle"
        ),
        "{stderr}"
    );
    assert!(json(&d.join("i/idle.summary.json"))["summary"].is_null());
    assert!(
        json(&d.join("s/good.summary.json"))["summary"]["reba"]["mean"]
            .as_f64()
            .unwrap()
            >= 1.0
    );
}

#[test]
fn frames_of_an_unknown_type_are_reported_not_skipped_silently() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let text = copy_real("Meri-020.mvnx", d);
    let changed = text.replacen(
        "index=\"1\" tc=\"15:59:46:066\" ms=\"1478188786276\" type=\"normal\"",
        "index=\"1\" tc=\"15:59:46:066\" ms=\"1478188786276\" type=\"walking\"",
        1,
    );
    assert_ne!(changed, text);
    let tag = text.find("index=\"1\" tc=").unwrap();
    let line = text[..tag].matches('\n').count() + 1;
    std::fs::write(d.join("walk.mvnx"), changed).unwrap();
    for args in [
        &["score", "walk.mvnx", "-o", "o"][..],
        &["optimal", "walk.mvnx"],
    ] {
        let output = mvnx(args, d);
        ok(&output);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(
            stderr.contains("warning: walk.mvnx: 1 frames of an unknown type were not scored")
                && stderr.contains(&format!("frame 1 at line {line}, byte "))
                && stderr.contains("type \"walking\""),
            "{args:?}: {stderr}"
        );
    }
    let summary = json(&d.join("o/walk.summary.json"));
    assert_eq!(summary["unknown_type_frames"], 1);
    assert_eq!(summary["frames_read"], 3);
}

#[test]
fn two_concatenated_recordings_are_an_error_not_the_first_one_silently() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let text = copy_real("Meri-020.mvnx", d);
    std::fs::write(d.join("twice.mvnx"), format!("{text}{text}")).unwrap();
    let second_root = text.len() + text.match_indices("<mvnx ").nth(1).unwrap().0;
    let line = format!("{text}{text}")[..second_root].matches('\n').count() + 1;
    for args in [
        &["score", "twice.mvnx", "-o", "o"][..],
        &["optimal", "twice.mvnx"],
    ] {
        let stderr = failed(&mvnx(args, d));
        assert!(
            stderr.contains(&format!(
                "error: twice.mvnx: content after the root element at line {line}"
            )) && stderr.contains("found <mvnx>"),
            "{args:?}: {stderr}"
        );
    }
    // Keeping the first recording is a choice the user makes, and is told about.
    let output = mvnx(&["score", "twice.mvnx", "--allow-truncated", "-o", "k"], d);
    ok(&output);
    assert!(
        String::from_utf8_lossy(&output.stderr)
            .contains("read stopped early: content after the root")
    );
    assert_eq!(json(&d.join("k/twice.summary.json"))["frames_scored"], 4);
}

#[test]
fn a_zero_quaternion_is_a_frame_error_with_its_place_not_a_nan_d() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let text = copy_real("Meri-020.mvnx", d);
    // Frame 2's pelvis orientation (its first four numbers) becomes 0 0 0 0.
    let tag = text.find("<frame time=\"8\" index=\"2\"").unwrap();
    let line = text[..tag].matches('\n').count() + 1;
    let at = tag + text[tag..].find("<orientation>").unwrap() + "<orientation>".len();
    let mut rest = &text[at..];
    for _ in 0..4 {
        rest = rest.trim_start();
        rest = &rest[rest.find(' ').unwrap()..];
    }
    std::fs::write(d.join("zero.mvnx"), format!("{}0 0 0 0{rest}", &text[..at])).unwrap();
    let output = mvnx(&["score", "zero.mvnx", "-o", "o"], d);
    let table = ok(&output);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains(&format!(
            "warning: zero.mvnx: 1 frames skipped, first: frame 2 at line {line}, byte "
        )) && stderr.contains("<orientation> of segment Pelvis is (0, 0, 0, 0), of norm 0"),
        "{stderr}"
    );
    assert!(!table.contains("NaN"), "{table}");
    for axis in ["pelvis", "y"] {
        let optimal = ok(&mvnx(&["optimal", "zero.mvnx", "--axis", axis], d));
        assert!(
            !optimal.contains("NaN") && !optimal.contains("null"),
            "{optimal}"
        );
        let optimal: serde_json::Value = serde_json::from_str(&optimal).unwrap();
        assert_ne!(optimal["frame_index"], 2);
        assert!(optimal["d_unclamped_m"].as_f64().unwrap().is_finite());
    }
}

#[test]
fn generate_refuses_what_its_scorer_would_reject_and_writes_mvn_4_style_mvnx_3() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (args, reason) in [
        (
            &["--decimals", "0"][..],
            "--decimals 0 is invalid: expected 3..=17",
        ),
        (&["--decimals", "2"], "--decimals 2 is invalid"),
        (&["--decimals", "18"], "--decimals 18 is invalid"),
        (&["--frames", "0"], "--frames 0 is invalid"),
        (
            &["--frames", "1000001"],
            "--frames 1000001 is invalid: expected at most 1000000",
        ),
        (&["--frame-rate", "0"], "--frame-rate 0 is invalid"),
        (&["--frame-rate", "NaN"], "--frame-rate NaN is invalid"),
        (&["--frame-rate", "5000"], "--frame-rate 5000 is invalid"),
        (&["--mvnx-version", "5"], "--mvnx-version 5 is invalid"),
    ] {
        let mut all = vec!["generate", "x.mvnx"];
        all.extend_from_slice(args);
        let stderr = failed(&mvnx(&all, d));
        assert!(
            stderr.starts_with(&format!("error: {reason}")),
            "{args:?}: {stderr}"
        );
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert!(!d.join("x.mvnx").exists());
    }
    // The smallest accepted precision still scores every frame.
    ok(&mvnx(
        &["generate", "p3.mvnx", "--frames", "600", "--decimals", "3"],
        d,
    ));
    ok(&mvnx(&["score", "p3.mvnx", "-o", "o", "--no-frames"], d));
    let summary = json(&d.join("o/p3.summary.json"));
    assert_eq!(
        (
            summary["frames_scored"].as_u64(),
            summary["frames_with_errors"].as_u64()
        ),
        (Some(600), Some(0))
    );
    // MVNX 3 as MVN 4.x writes it (Meri-020.mvnx): npose -3 and tpose -2 first, read as
    // special frames.
    ok(&mvnx(
        &[
            "generate",
            "v3.mvnx",
            "--frames",
            "20",
            "--mvnx-version",
            "3",
            "--frame-rate",
            "240",
        ],
        d,
    ));
    let ours = frame_tags(&std::fs::read_to_string(d.join("v3.mvnx")).unwrap());
    let theirs = frame_tags(&std::fs::read_to_string(real("Meri-020.mvnx")).unwrap());
    assert_eq!(ours[..3], theirs[..3]);
    let output = mvnx(&["score", "v3.mvnx", "-o", "o"], d);
    ok(&output);
    assert!(!String::from_utf8_lossy(&output.stderr).contains("warning"));
    let summary = json(&d.join("o/v3.summary.json"));
    assert_eq!(
        (
            summary["frames_read"].as_u64(),
            summary["special_frames"].as_u64()
        ),
        (Some(20), Some(2))
    );
}

/// Runs `mvnx` and kills it after `limit`: a run that never finishes fails the test.
fn mvnx_within(args: &[&str], dir: &Path, limit: std::time::Duration) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_mvnx"))
        .args(args)
        .current_dir(dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > limit {
            child.kill().unwrap();
            panic!("mvnx {args:?} ran longer than {limit:?}");
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    child.wait_with_output().unwrap()
}

#[test]
fn jobs_are_capped_at_the_machines_cores() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    copy_real("Meri-020.mvnx", d);
    let cores = std::thread::available_parallelism().unwrap().get();
    // 100,000 threads were started before (8,300 of them, then it hung).
    let output = mvnx_within(
        &["score", "Meri-020.mvnx", "--jobs", "100000", "-o", "o"],
        d,
        std::time::Duration::from_secs(60),
    );
    ok(&output);
    assert!(
        String::from_utf8_lossy(&output.stderr).contains(&format!(
            "note: --jobs 100000 is more than this machine's {cores} cores: using {cores}"
        )),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let stderr = failed(&mvnx(&["score", "Meri-020.mvnx", "--jobs", "0"], d));
    assert!(stderr.contains("--jobs 0 is invalid"), "{stderr}");
}

#[test]
fn a_closed_stdout_ends_quietly_with_141_and_a_full_one_is_a_one_line_error() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    copy_real("test_mocap.mvnx", d);
    for args in [
        &["info", "test_mocap.mvnx"][..],
        &["optimal", "test_mocap.mvnx"],
        &["score", "test_mocap.mvnx", "-o", "o", "--no-frames"],
    ] {
        // `{ sleep 1; mvnx ...; } | true`: the reader has exited when mvnx starts, so its
        // first write meets a broken pipe (a shell pipeline, as a user has it).
        let status = d.join("status");
        let output = Command::new("sh")
            .arg("-c")
            .arg("{ sleep 1; \"$0\" \"$@\"; echo $? > status; } | true")
            .arg(env!("CARGO_BIN_EXE_mvnx"))
            .args(args)
            .current_dir(d)
            .output()
            .unwrap();
        assert!(output.status.success());
        let code = std::fs::read_to_string(&status).unwrap();
        std::fs::remove_file(&status).unwrap();
        assert_eq!(code.trim(), "141", "{args:?}");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(
            !stderr.contains("error") && !stderr.contains("panicked"),
            "{args:?}: {stderr}"
        );
        if Path::new("/dev/full").exists() {
            let full = output_set::testing::full_device();
            let output = Command::new(env!("CARGO_BIN_EXE_mvnx"))
                .args(args)
                .current_dir(d)
                .stdout(full)
                .output()
                .unwrap();
            assert_eq!(output.status.code(), Some(1), "{args:?}");
            let stderr = String::from_utf8_lossy(&output.stderr);
            let errors: Vec<&str> = stderr
                .lines()
                .filter(|l| !l.starts_with("note: "))
                .collect();
            assert_eq!(
                errors,
                ["error: cannot write to standard output: No space left on device (os error 28)"],
                "{args:?}: {stderr}"
            );
        }
    }
}

/// The real upper-body export the mvnx crate keeps as test data.
fn test_mocap() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../mvnx/tests/data/test_mocap.mvnx")
}

#[test]
fn optimal_and_score_print_the_librarys_pass_with_the_window_and_the_idle_filter() {
    use mvnx::idle::IdleSettings;
    use mvnx::pass::{self, PassSettings, TimeWindow};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let file = test_mocap();
    let file = file.to_str().unwrap();
    let parse = |s: &str| serde_json::from_str::<serde_json::Value>(s).unwrap();
    let global = parse(&ok(&mvnx(&["optimal", file], d)));
    // A window that leaves the whole recording's optimum (t = 0.6 s) out.
    let (from, to) = (0.65, 1.9);
    let global_time = global["time_s"].as_f64().unwrap();
    assert!(!(from..=to).contains(&global_time), "{global_time}");
    let flags = [
        "--from",
        "0.65",
        "--to",
        "1.9",
        "--drop-idle",
        "--idle-min-s",
        "0.3",
    ];
    let optimal = parse(&ok(&mvnx(&[&["optimal", file][..], &flags].concat(), d)));
    let settings = PassSettings {
        window: TimeWindow::new(Some(from), Some(to)).unwrap(),
        idle: Some(IdleSettings {
            min_duration_s: 0.3,
            ..IdleSettings::default()
        }),
        ..PassSettings::new(
            mvnx::ScoringSettings::standard(mvnx::rula_core::reba::profile::TaskInputs::default()),
            mvnx::OptimalSettings::new(mvnx::Handedness::Right),
        )
    };
    let report = pass::run_file(Path::new(file), &settings, &mut pass::NoRows).unwrap();
    assert!(report.idle_frames_dropped > 0);
    assert_eq!(
        optimal,
        serde_json::to_value(report.optimal.unwrap()).unwrap()
    );
    assert_ne!(optimal["frame_index"], global["frame_index"]);
    let time = optimal["time_s"].as_f64().unwrap();
    assert!((from..=to).contains(&time), "{time}");
    // `score` with the same flags: the same optimal frame and the pass's counts.
    ok(&mvnx(
        &[&["score", file, "-o", "s"][..], &flags].concat(),
        d,
    ));
    let summary = json(&d.join("s/test_mocap.summary.json"));
    assert_eq!(summary["optimal"], optimal);
    assert_eq!(summary["idle_frames_dropped"], report.idle_frames_dropped);
    assert_eq!(summary["frames_in_window"], report.frames_in_window);
}
