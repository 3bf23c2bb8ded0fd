//! The leader simulator node: a recorded log or drivers-ros's scripted trajectory, published
//! as `leader/pose` (PoseStamped, stamped with the wall clock) or, with
//! `message_type: point`, as `leader/position` (Point, as ros_force_dimension does).

use std::time::{Duration, Instant};

use drivers_ros::leader_sim::{AtEnd, LeaderLog, LeaderSimParams, LeaderSource};
use drivers_ros::params::{self, ParamSource};
use nalgebra::Isometry3;
use ros2_client::Publisher;

use super::{Setup, log, now, pose_msg};
use crate::msg::{self, type_names as ty};
use crate::qos::TopicQos;

enum Out {
    Pose(Publisher<msg::PoseStamped>),
    Point(Publisher<msg::Point>),
}

/// Runs the leader simulator; returns the exit code (0 after a clean shutdown or the end of
/// a log with `at_end: exit`, 2 when it refuses to start).
#[must_use]
pub fn run() -> i32 {
    super::run_node("leader_sim", run_with)
}

fn run_with(s: &mut Setup) -> Result<(), String> {
    let p = LeaderSimParams::from_source(&s.params).map_err(|e| e.to_string())?;
    let kind = params::choice(
        &s.params as &dyn ParamSource,
        "~message_type",
        &["pose_stamped", "point"],
    )
    .map_err(|e| e.to_string())?;
    let qos =
        TopicQos::from_params(&s.params, "leader", TopicQos::SENSOR).map_err(|e| e.to_string())?;
    let out = if kind == "point" {
        Out::Point(s.publisher("leader/position", ty::POINT, qos)?)
    } else {
        Out::Pose(s.publisher("leader/pose", ty::POSE_STAMPED, qos)?)
    };
    let log_samples = match &p.source {
        LeaderSource::Log(path) => Some(LeaderLog::read(path).map_err(|e| e.to_string())?),
        LeaderSource::Script(_) => None,
    };
    let start = Instant::now();
    let stop_after = (p.duration_s > 0.0).then(|| Duration::from_secs_f64(p.duration_s));
    let mut k: u64 = 0;
    let mut index = 0usize;
    let mut lap_start_s = 0.0;
    let mut stopped = false;
    log(
        "INFO",
        &s.name,
        &format!(
            "publishing {kind} at {} Hz in frame {:?}",
            p.rate_hz, p.frame_id
        ),
    );
    while s.is_running() {
        if stop_after.is_some_and(|d| start.elapsed() >= d) {
            log("INFO", &s.name, "duration reached");
            break;
        }
        let (at, pose): (Duration, Isometry3<f64>) = match (&p.source, &log_samples) {
            (LeaderSource::Script(script), _) => {
                #[allow(clippy::cast_precision_loss, reason = "sample counts below 2^52")]
                let t = k as f64 / p.rate_hz;
                (Duration::from_secs_f64(t), script.pose_at(t))
            }
            (LeaderSource::Log(_), Some(log_file)) => {
                let samples = log_file.samples();
                if index >= samples.len() {
                    match p.at_end {
                        AtEnd::Repeat => {
                            lap_start_s += log_file.duration_s() + 1.0 / p.rate_hz;
                            index = 0;
                        }
                        AtEnd::Stop => {
                            if !stopped {
                                stopped = true;
                                log("INFO", &s.name, "end of the log: stopped publishing");
                            }
                            std::thread::sleep(Duration::from_millis(10));
                            continue;
                        }
                        AtEnd::Exit => {
                            log("INFO", &s.name, "end of the log: exiting");
                            break;
                        }
                    }
                }
                let sample = samples[index];
                index += 1;
                (
                    Duration::from_secs_f64(lap_start_s + sample.time_s),
                    sample.pose,
                )
            }
            (LeaderSource::Log(_), None) => return Err("log not read".to_owned()),
        };
        k += 1;
        super::sleep_until(start + at, Duration::from_micros(100));
        let m = pose_msg(&pose);
        let _ = match &out {
            Out::Pose(publisher) => publisher
                .publish(msg::PoseStamped {
                    header: msg::Header {
                        stamp: now(),
                        frame_id: p.frame_id.clone(),
                    },
                    pose: m,
                })
                .is_ok(),
            Out::Point(publisher) => publisher.publish(m.position).is_ok(),
        };
    }
    log("INFO", &s.name, "shutting down");
    Ok(())
}
