//! The handover node: MVN's network stream (UDP, `bind`:`port`) in, through drivers-ros's
//! `HandoverCore`; `handover/targets` (`geometry_msgs/PoseArray`, the Sawyer's targets in
//! `frame_id`, in the task's order, only while the follower has some) and `handover/status`
//! (`diagnostic_msgs/DiagnosticArray`) out at `update_rate_hz`, as the ROS 1 node
//! ([`crate::handover`]).

use std::net::UdpSocket;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use drivers_ros::handover_node::{HandoverCore, HandoverParams};
use handover::TaskDescription;
use ros2_client::Publisher;

use super::{Setup, log, now};
use crate::handover::{HandoverQos, StreamCounts, status_msg, targets_msg};
use crate::msg::{self, type_names as ty};

const TARGETS: &str = "handover/targets";
const STATUS: &str = "handover/status";

/// Runs the handover node; returns the exit code (0 after a clean shutdown, 2 when it refuses
/// to start).
#[must_use]
pub fn run() -> i32 {
    super::run_node("handover", run_with)
}

fn run_with(s: &mut Setup) -> Result<(), String> {
    let params = HandoverParams::from_source(&s.params).map_err(|e| e.to_string())?;
    let qos = HandoverQos::from_source(&s.params).map_err(|e| e.to_string())?;
    let task = TaskDescription::read(std::path::Path::new(&params.task_path))
        .map_err(|e| format!("parameter task ({}): {e}", params.task_path))?;
    let core = HandoverCore::new(&params, task).map_err(|e| e.to_string())?;
    let socket = UdpSocket::bind((params.bind.as_str(), params.port))
        .map_err(|e| format!("cannot listen on {}:{}: {e}", params.bind, params.port))?;
    socket
        .set_read_timeout(Some(Duration::from_millis(100)))
        .map_err(|e| format!("UDP socket: {e}"))?;
    let targets_pub: Publisher<msg::PoseArray> =
        s.publisher(TARGETS, ty::POSE_ARRAY, qos.targets)?;
    let status_pub: Publisher<msg::DiagnosticArray> =
        s.publisher(STATUS, ty::DIAGNOSTIC_ARRAY, qos.status)?;
    let full_name = format!("{}/{}", s.ns.trim_end_matches('/'), s.name);
    let core = Arc::new(Mutex::new(core));
    let running = Arc::new(AtomicBool::new(true));
    // The datagrams are read on a thread of their own: the socket is drained as they come,
    // whatever the update rate.
    let receiver = {
        let core = Arc::clone(&core);
        let running = Arc::clone(&running);
        std::thread::Builder::new()
            .name("handover-udp".to_owned())
            .spawn(move || {
                let mut buf = vec![0u8; 65_536];
                while running.load(Ordering::Relaxed) {
                    if let Ok(n) = socket.recv(&mut buf)
                        && let Ok(mut core) = core.lock()
                    {
                        core.datagram(&buf[..n]);
                    }
                }
            })
            .map_err(|e| format!("cannot start the UDP thread: {e}"))?
    };
    log(
        "INFO",
        &s.name,
        &format!(
            "following the worker on {}:{}, publishing {} at {} Hz in {:?}",
            params.bind,
            params.port,
            s.topic_name(TARGETS)?,
            params.update_rate_hz,
            params.frame_id
        ),
    );
    let period = Duration::from_secs_f64(1.0 / params.update_rate_hz);
    let start = Instant::now();
    let mut next = start;
    let mut failed_said = false;
    while s.is_running() {
        next += period;
        if let Some(wait) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        let Ok(mut locked) = core.lock() else { break };
        // The stamp is the follower's time of the update (its IK after it takes a while).
        let stamp = now();
        let update = locked.update(start.elapsed().as_secs_f64());
        let stats = locked.stream_stats();
        let counts = StreamCounts {
            datagrams: stats.datagrams,
            dropped: stats.dropped() + locked.dropped(),
            unknown_type: stats.unknown_type,
        };
        drop(locked);
        let update = match update {
            Ok(u) => {
                failed_said = false;
                u
            }
            Err(e) => {
                if !failed_said {
                    failed_said = true;
                    log("ERROR", &s.name, &format!("update failed: {e}"));
                }
                continue;
            }
        };
        if let Some(targets) = targets_msg(&update, &params.frame_id, stamp) {
            let _ = targets_pub.publish(targets);
        }
        let _ = status_pub.publish(status_msg(&update, counts, &full_name, stamp));
    }
    log("INFO", &s.name, "shutting down");
    running.store(false, Ordering::Relaxed);
    let _ = receiver.join();
    Ok(())
}
