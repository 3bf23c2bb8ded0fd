//! The handover node: MVN's network stream (UDP, `~bind`:`~port`) in; `handover/targets`
//! (`geometry_msgs/PoseArray`, the Sawyer's targets in `~frame_id`, in the task's order) and
//! `handover/status` (`diagnostic_msgs/DiagnosticArray`: state, reason, worker point, goal,
//! stream counts) out at `~update_rate_hz`. Targets are published only while the follower has
//! some; a holding follower republishes the held ones.

use std::net::UdpSocket;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use handover::{FollowState, TaskDescription};

use super::msg::diagnostic_msgs::DiagnosticArray;
use super::msg::geometry_msgs::{Point, Pose, PoseArray, Quaternion};
use super::{Level, MasterWatch, RosParams, diagnostic_array};
use crate::handover_node::{HandoverCore, HandoverParams, target_poses};

const TARGETS: &str = "handover/targets";
const STATUS: &str = "handover/status";

/// Runs the handover node; returns the exit code (2 when it refuses to start).
#[must_use]
pub fn run() -> i32 {
    super::init_node("handover");
    let params = match HandoverParams::from_source(&RosParams) {
        Ok(p) => p,
        Err(e) => {
            rosrust::ros_fatal!("handover refuses to start: {e}");
            return 2;
        }
    };
    let core = match TaskDescription::read(std::path::Path::new(&params.task_path))
        .map_err(|e| crate::Error::invalid("~task", &params.task_path, e.to_string()))
        .and_then(|task| HandoverCore::new(&params, task))
    {
        Ok(c) => c,
        Err(e) => {
            rosrust::ros_fatal!("handover refuses to start: {e}");
            return 2;
        }
    };
    let socket = match UdpSocket::bind((params.bind.as_str(), params.port)) {
        Ok(s) => s,
        Err(e) => {
            rosrust::ros_fatal!(
                "handover cannot listen on {}:{}: {e}",
                params.bind,
                params.port
            );
            return 2;
        }
    };
    let _ = socket.set_read_timeout(Some(Duration::from_millis(100)));
    let (targets_pub, status_pub) = match (
        rosrust::publish::<PoseArray>(TARGETS, 10),
        rosrust::publish::<DiagnosticArray>(STATUS, 10),
    ) {
        (Ok(t), Ok(s)) => (t, s),
        (Err(e), _) | (_, Err(e)) => {
            rosrust::ros_fatal!("handover cannot advertise its topics: {e}");
            return 1;
        }
    };
    let core = Arc::new(Mutex::new(core));
    let running = Arc::new(AtomicBool::new(true));
    let receiver = {
        let core = Arc::clone(&core);
        let running = Arc::clone(&running);
        std::thread::Builder::new()
            .name("handover-udp".to_owned())
            .spawn(move || {
                let mut buf = vec![0u8; 65_536];
                while running.load(Ordering::SeqCst) && rosrust::is_ok() {
                    if let Ok(n) = socket.recv(&mut buf)
                        && let Ok(mut core) = core.lock()
                    {
                        core.datagram(&buf[..n]);
                    }
                }
            })
    };
    let publisher = {
        let core = Arc::clone(&core);
        let running = Arc::clone(&running);
        let frame_id = params.frame_id.clone();
        let period = Duration::from_secs_f64(1.0 / params.update_rate_hz);
        std::thread::Builder::new()
            .name("handover-publish".to_owned())
            .spawn(move || {
                let start = Instant::now();
                let mut next = start;
                while running.load(Ordering::SeqCst) && rosrust::is_ok() {
                    next += period;
                    if let Some(wait) = next.checked_duration_since(Instant::now()) {
                        std::thread::sleep(wait);
                    }
                    // The stamp is read beside the follower's clock, before its update (the
                    // IK's run time would otherwise jitter the stamps against the rate limit).
                    let stamp = rosrust::now();
                    let t_s = start.elapsed().as_secs_f64();
                    let Ok(mut core) = core.lock() else { return };
                    let update = match core.update(t_s) {
                        Ok(u) => u,
                        Err(e) => {
                            rosrust::ros_err!("handover: {e}");
                            continue;
                        }
                    };
                    let stats = core.stream_stats().clone();
                    let dropped = core.dropped();
                    drop(core);
                    let poses = target_poses(&update);
                    if !poses.is_empty() {
                        let mut array = PoseArray::default();
                        array.header.stamp = stamp;
                        array.header.frame_id.clone_from(&frame_id);
                        array.poses = poses
                            .into_iter()
                            .map(|(p, q)| Pose {
                                position: Point {
                                    x: p[0],
                                    y: p[1],
                                    z: p[2],
                                },
                                orientation: Quaternion {
                                    x: q[0],
                                    y: q[1],
                                    z: q[2],
                                    w: q[3],
                                },
                            })
                            .collect();
                        let _ = targets_pub.send(array);
                    }
                    let level = match update.state {
                        FollowState::Moving | FollowState::Settled => Level::Ok,
                        FollowState::Waiting | FollowState::Holding => Level::Warn,
                    };
                    let point = |p: Option<handover::WorkerPoint>| {
                        p.map_or_else(
                            || "none".to_owned(),
                            |p| format!("{:.4} {:.4}", p.h_m, p.d_m),
                        )
                    };
                    let state = format!("{:?}", update.state).to_lowercase();
                    let values = vec![
                        ("state".to_owned(), state.clone()),
                        (
                            "reason".to_owned(),
                            update.reason.clone().unwrap_or_default(),
                        ),
                        ("input_h_d_m".to_owned(), point(update.input)),
                        ("goal_h_d_m".to_owned(), point(update.goal)),
                        ("commanded_h_d_m".to_owned(), point(update.commanded)),
                        ("rate_limited".to_owned(), update.rate_limited.to_string()),
                        ("datagrams".to_owned(), stats.datagrams.to_string()),
                        (
                            "dropped".to_owned(),
                            (stats.dropped() + dropped).to_string(),
                        ),
                        ("unknown_type".to_owned(), stats.unknown_type.to_string()),
                    ];
                    let _ = status_pub.send(diagnostic_array("handover", level, state, values));
                }
            })
    };
    let (Ok(receiver), Ok(publisher)) = (receiver, publisher) else {
        rosrust::ros_fatal!("handover cannot start its threads");
        return 1;
    };
    rosrust::ros_info!(
        "handover: following the worker on {}:{}, publishing {TARGETS} at {} Hz",
        params.bind,
        params.port,
        params.update_rate_hz
    );
    MasterWatch::new().run(
        Duration::from_millis(500),
        || {
            let t = rosrust::publish::<PoseArray>(TARGETS, 10)?;
            let s = rosrust::publish::<DiagnosticArray>(STATUS, 10)?;
            Ok(vec![Box::new(t), Box::new(s)])
        },
        || true,
    );
    running.store(false, Ordering::SeqCst);
    let _ = receiver.join();
    let _ = publisher.join();
    0
}
