//! `handover follow` over loopback UDP: a recording streamed to it in which the worker lowers
//! and draws in the hand moves the targets, inside the safety box and no faster than the limit;
//! when the stream stops the targets hold.
#![allow(
    clippy::unwrap_used,
    reason = "test helpers outside #[test] functions panic on failure by design"
)]

use std::io::{BufRead, BufReader};
use std::net::UdpSocket;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use handover::mvnx::nalgebra::Point3;
use handover::mvnx::synthetic::{self, SyntheticPose};
use handover::mvnx::{Configuration, Frame};
use mvn_stream::{Encoder, EncoderSettings};

const MAX_SPEED: f64 = 0.2;

/// 1.5 s with the right hand high and far (shoulder 60°), 1.5 s lower and nearer (10°), 120 Hz.
fn frames() -> (handover::mvnx::Header, Vec<Frame>) {
    let header = synthetic::header(Configuration::FullBody, 120.0, 4);
    let frames = (0..360u32)
        .map(|i| {
            let mut pose = SyntheticPose::default();
            let (shoulder, hand) = if i < 180 {
                (60.0, Point3::new(0.70, -0.2, 1.20))
            } else {
                (10.0, Point3::new(0.55, -0.2, 1.05))
            };
            pose.measured.right_arm.shoulder_flexion_deg = shoulder;
            pose.right_hand_m = Some(hand);
            synthetic::frame(&header, &pose, u64::from(i), f64::from(i) * 1000.0 / 120.0)
        })
        .collect();
    (header, frames)
}

#[test]
fn streamed_worker_moves_the_targets_within_the_box_and_the_speed_limit() {
    let task =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../handover/tasks/thesis_trial_type_3.toml");
    let mut child = Command::new(env!("CARGO_BIN_EXE_handover"))
        .args(["follow", "--task", task.to_str().unwrap()])
        .args([
            "--bind",
            "127.0.0.1",
            "--port",
            "0",
            "--scoring",
            "standard",
        ])
        .args(["--update-interval-s", "0.05", "--optimal-window-s", "0.5"])
        .args([
            "--max-speed-m-per-s",
            &MAX_SPEED.to_string(),
            "--idle-timeout-s",
            "1.5",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    stderr.read_line(&mut line).unwrap();
    let addr = line
        .split_whitespace()
        .find(|w| w.starts_with("127.0.0.1:"))
        .unwrap()
        .to_owned();
    let stdout = child.stdout.take().unwrap();
    let reader = std::thread::Builder::new()
        .name("follow-stdout".to_owned())
        .spawn(move || {
            BufReader::new(stdout)
                .lines()
                .map(|l| serde_json::from_str::<serde_json::Value>(&l.unwrap()).unwrap())
                .collect::<Vec<_>>()
        })
        .unwrap();

    let (header, frames) = frames();
    let encoder = Encoder::new(&header, EncoderSettings::default()).unwrap();
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    let start = Instant::now();
    let mut datagrams = Vec::new();
    for (i, frame) in frames.iter().enumerate() {
        let due = Duration::from_secs_f64(frame.time_s());
        if let Some(wait) = (start + due).checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        datagrams.clear();
        encoder
            .frame_datagrams(frame, u32::try_from(i).unwrap(), &mut datagrams)
            .unwrap();
        for d in &datagrams {
            socket.send_to(d, &addr).unwrap();
        }
    }
    assert!(child.wait().unwrap().success());
    let updates = reader.join().unwrap();
    assert!(updates.len() > 40, "{}", updates.len());

    let f = |v: &serde_json::Value| v.as_f64().unwrap();
    let with_targets: Vec<_> = updates.iter().filter(|u| !u["targets"].is_null()).collect();
    let first = &with_targets[0]["commanded"];
    let last_goal = &with_targets.last().unwrap()["goal"];
    // The goal moved with the worker: 0.15 m lower and 0.15 m nearer.
    assert!(
        (f(&first["h_m"]) - f(&last_goal["h_m"]) - 0.15).abs() < 0.01,
        "{first} {last_goal}"
    );
    assert!(
        (f(&first["d_m"]) - f(&last_goal["d_m"]) - 0.15).abs() < 0.01,
        "{first} {last_goal}"
    );
    let [x_max, z_min, z_max] = [0.85, -0.6, 1.0];
    let mut fastest: f64 = 0.0;
    for pair in with_targets.windows(2) {
        let dt = f(&pair[1]["time_s"]) - f(&pair[0]["time_s"]);
        let a = pair[0]["targets"]["targets"].as_array().unwrap();
        let b = pair[1]["targets"]["targets"].as_array().unwrap();
        for (p, q) in a.iter().zip(b) {
            let pq: Vec<f64> = (0..3)
                .map(|k| f(&q["position_m"][k]) - f(&p["position_m"][k]))
                .collect();
            let d = pq.iter().map(|v| v * v).sum::<f64>().sqrt();
            assert!(
                d <= MAX_SPEED * dt + 1e-9,
                "{} moved {d} m in {dt} s",
                p["name"]
            );
            fastest = fastest.max(d / dt);
            let z = f(&q["position_m"][2]);
            assert!(f(&q["position_m"][0]) <= x_max + 1e-12 && (z_min..=z_max).contains(&z));
        }
    }
    assert!(fastest > 0.5 * MAX_SPEED, "{fastest}");
    // After the stream stopped, the targets held (stale) until the idle timeout ended the run.
    let end = updates.last().unwrap();
    assert_eq!(end["state"], "holding");
    assert!(end["reason"].as_str().unwrap().contains("stale"));
}

#[test]
fn a_follow_run_that_received_no_worker_fails() {
    let task =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../handover/tasks/thesis_trial_type_3.toml");
    let out = Command::new(env!("CARGO_BIN_EXE_handover"))
        .args(["follow", "--task", task.to_str().unwrap()])
        .args([
            "--bind",
            "127.0.0.1",
            "--port",
            "0",
            "--idle-timeout-s",
            "0.3",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(err.contains("nothing followed"), "{err}");
}
