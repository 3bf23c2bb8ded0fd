//! `mvnx replay` and `mvnx live` over loopback UDP: a replayed recording scores as `mvnx score`
//! scores the file, frame for frame; Ctrl-C ends `mvnx live` with its summary written.
#![allow(
    clippy::unwrap_used,
    reason = "test helpers outside #[test] functions panic on failure by design"
)]

use std::io::{BufRead, BufReader};
use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use mvn_stream::{LiveReba, LiveSettings, Reassembler, SampleAssembler};
use mvnx::rula_core::reba::profile::TaskInputs;
use mvnx::{
    Configuration, Frame, FrameScore, FrameScorer, Handedness, OptimalSettings, Reader,
    ScoringSettings,
};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../mvnx/tests/data")
        .join(name)
}

fn file_scores(path: &Path, settings: &ScoringSettings) -> Vec<FrameScore> {
    let mut reader = Reader::open(path).unwrap();
    let scorer = FrameScorer::new(reader.header(), settings.clone()).unwrap();
    let mut frame = Frame::default();
    let mut out = Vec::new();
    while reader.read_frame(&mut frame).unwrap() {
        if frame.is_normal() {
            out.push(scorer.score(&frame).unwrap());
        }
    }
    out
}

/// Receives what `mvnx replay` sends to a socket of this test and scores it live.
fn replay_and_score(
    path: &Path,
    configuration: Configuration,
    scoring: &ScoringSettings,
    extra: &[&str],
) -> Vec<FrameScore> {
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    socket
        .set_read_timeout(Some(Duration::from_millis(300)))
        .unwrap();
    let to = socket.local_addr().unwrap().to_string();
    let mut child = Command::new(env!("CARGO_BIN_EXE_mvnx"))
        .args([
            "replay",
            path.to_str().unwrap(),
            "--to",
            &to,
            "--speed",
            "5",
        ])
        .args(extra)
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let mut live = LiveReba::new(LiveSettings {
        scoring: scoring.clone(),
        optimal: OptimalSettings::new(Handedness::Right),
        configuration,
        summary_window_s: 10.0,
        optimal_window_s: 3600.0,
    })
    .unwrap();
    let (mut reassembler, mut samples) = (Reassembler::new(), SampleAssembler::new());
    let mut scores = Vec::new();
    let mut buf = vec![0u8; 65_536];
    loop {
        match socket.recv(&mut buf) {
            Ok(n) => {
                if let Some(m) = reassembler.push(&buf[..n]).unwrap()
                    && let Some(s) = samples.push(&m).unwrap()
                {
                    scores.push(live.push(&s.frame).unwrap());
                }
            }
            Err(_) => {
                if child.try_wait().unwrap().is_some() {
                    break;
                }
            }
        }
    }
    assert!(child.wait().unwrap().success());
    assert_eq!(reassembler.stats().dropped(), 0);
    scores
}

fn assert_same(live: &[FrameScore], file: &[FrameScore]) {
    assert_eq!(live.len(), file.len());
    for (l, f) in live.iter().zip(file) {
        assert_eq!(l.frame_index, f.frame_index);
        assert_eq!(l.time_s, f.time_s, "frame {}", f.frame_index);
        // Every sub-score and the legs' source exactly; the angles as f32 carries them.
        assert_eq!(l.reba, f.reba, "frame {}", f.frame_index);
        assert_eq!(l.legs, f.legs);
        let (a, b) = (l.measured, f.measured);
        for (x, y) in [
            (a.neck_flexion_deg, b.neck_flexion_deg),
            (a.trunk_flexion_deg, b.trunk_flexion_deg),
            (a.trunk_twist_deg, b.trunk_twist_deg),
            (
                a.right_arm.shoulder_flexion_deg,
                b.right_arm.shoulder_flexion_deg,
            ),
            (a.left_arm.elbow_flexion_deg, b.left_arm.elbow_flexion_deg),
            (a.right_knee_flexion_deg, b.right_knee_flexion_deg),
        ] {
            assert!((x - y).abs() < 1e-4 * (1.0 + y.abs()), "{x} vs {y}");
        }
    }
}

#[test]
fn a_replayed_recording_scores_as_the_file_frame_for_frame() {
    for (name, configuration) in [
        ("test_mocap.mvnx", Configuration::UpperBody),
        ("Meri-020.mvnx", Configuration::FullBody),
    ] {
        for scoring in [
            ScoringSettings::standard(TaskInputs::default()),
            ScoringSettings::imu_thesis(TaskInputs::default()),
        ] {
            let file = file_scores(&data(name), &scoring);
            // Whole samples, and samples split into datagrams of at most 200 bytes.
            for extra in [&[][..], &["--max-datagram-bytes", "200"][..]] {
                let live = replay_and_score(&data(name), configuration.clone(), &scoring, extra);
                assert_same(&live, &file);
            }
        }
    }
}

#[test]
fn the_replay_refuses_a_speed_out_of_range() {
    let out = Command::new(env!("CARGO_BIN_EXE_mvnx"))
        .args([
            "replay",
            data("Meri-020.mvnx").to_str().unwrap(),
            "--to",
            "127.0.0.1:9",
            "--speed",
            "0",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--speed 0 is out of range"), "{err}");
}

fn csv_rows(path: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect()
}

#[test]
fn mvnx_live_writes_what_mvnx_score_writes_and_ends_cleanly_on_ctrl_c() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut live = Command::new(env!("CARGO_BIN_EXE_mvnx"))
        .args(["live", "--bind", "127.0.0.1", "--port", "0"])
        .args(["--configuration", "upper-body", "-o"])
        .arg(d)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The first line names the port it got.
    let mut stderr = BufReader::new(live.stderr.take().unwrap());
    let mut line = String::new();
    stderr.read_line(&mut line).unwrap();
    let addr = line
        .split_whitespace()
        .find(|w| w.starts_with("127.0.0.1:"))
        .unwrap()
        .to_owned();
    let file = data("test_mocap.mvnx");
    let replay = Command::new(env!("CARGO_BIN_EXE_mvnx"))
        .args([
            "replay",
            file.to_str().unwrap(),
            "--to",
            &addr,
            "--speed",
            "5",
        ])
        .output()
        .unwrap();
    assert!(replay.status.success());
    std::thread::sleep(Duration::from_millis(500));
    // Ctrl-C.
    assert!(
        Command::new("kill")
            .args(["-INT", &live.id().to_string()])
            .status()
            .unwrap()
            .success()
    );
    let status = live.wait().unwrap();
    assert!(status.success(), "{status}");
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("live.summary.json")).unwrap()).unwrap();
    assert_eq!(summary["ended_by"], "signal (Ctrl-C)");
    assert_eq!(summary["frames_scored"], 112);
    assert_eq!(summary["stream"]["corrupt"], 0);

    let score = Command::new(env!("CARGO_BIN_EXE_mvnx"))
        .args(["score", file.to_str().unwrap(), "-o"])
        .arg(d)
        .output()
        .unwrap();
    assert!(score.status.success());
    let offline: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("test_mocap.summary.json")).unwrap()).unwrap();
    // The whole-run summary and the optimal frame are those of the recording.
    assert_eq!(summary["summary"], offline["summary"]);
    assert_eq!(
        summary["optimal"]["frame_index"],
        offline["optimal"]["frame_index"]
    );
    let a = csv_rows(&d.join("live.frames.csv"));
    let b = csv_rows(&d.join("test_mocap.frames.csv"));
    assert_eq!(a.len(), 113);
    assert_eq!(a.len(), b.len());
    assert_eq!(a[0], b[0]);
    for (x, y) in a.iter().zip(&b).skip(1) {
        for ((name, u), v) in a[0].iter().zip(x).zip(y) {
            if name.ends_with("_deg") {
                let (u, v): (f64, f64) = (u.parse().unwrap(), v.parse().unwrap());
                assert!((u - v).abs() < 1e-4 * (1.0 + v.abs()), "{name}: {u} vs {v}");
            } else {
                assert_eq!(u, v, "{name}");
            }
        }
    }
}

#[test]
fn a_live_run_that_scored_nothing_fails_and_still_writes_its_summary() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_mvnx"))
        .args(["live", "--bind", "127.0.0.1", "--port", "0"])
        .args(["--idle-timeout-s", "0.3", "--output-dir"])
        .arg(dir.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(err.contains("nothing scored"), "{err}");
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("live.summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["frames_scored"], 0, "{summary}");
}
