//! The leader simulator node: publishes `leader/pose` from a recorded log or a script.

use std::time::Duration;

use super::msg::geometry_msgs::PoseStamped;
use super::{MasterWatch, Monotonic, RosParams, now_stamp, pose_stamped};
use crate::leader_sim::{AtEnd, LeaderLog, LeaderSimParams, LeaderSource};
use crate::timing::{Pacer, sleep_until};

const LEADER_POSE: &str = "leader/pose";

/// Runs the leader simulator; returns the exit code (2 when it refuses to start).
#[must_use]
pub fn run() -> i32 {
    super::init_node("leader_sim");
    let params = match LeaderSimParams::from_source(&RosParams) {
        Ok(p) => p,
        Err(e) => {
            rosrust::ros_fatal!("leader_sim refuses to start: {e}");
            return 2;
        }
    };
    let log = match &params.source {
        LeaderSource::Log(path) => match LeaderLog::read(path) {
            Ok(log) => {
                rosrust::ros_info!(
                    "leader_sim: replaying {} ({} samples over {:.3} s), at end: {:?}",
                    path.display(),
                    log.samples().len(),
                    log.duration_s(),
                    params.at_end
                );
                Some(log)
            }
            Err(e) => {
                rosrust::ros_fatal!("leader_sim refuses to start: {e}");
                return 2;
            }
        },
        LeaderSource::Script(s) => {
            rosrust::ros_info!(
                "leader_sim: scripted trajectory at {} Hz: {s:?}",
                params.rate_hz
            );
            None
        }
    };
    let publisher = match rosrust::publish::<PoseStamped>(LEADER_POSE, 100) {
        Ok(p) => p,
        Err(e) => {
            rosrust::ros_fatal!("leader_sim cannot advertise {LEADER_POSE}: {e}");
            return 1;
        }
    };
    let worker = {
        let params = params.clone();
        std::thread::Builder::new()
            .name("leader-sim".into())
            .spawn(move || publish_loop(&params, log.as_ref(), &publisher))
    };
    let Ok(worker) = worker else {
        rosrust::ros_fatal!("leader_sim cannot start its thread");
        return 1;
    };
    MasterWatch::new().run(
        Duration::from_millis(500),
        || {
            Ok(vec![Box::new(rosrust::publish::<PoseStamped>(
                LEADER_POSE,
                100,
            )?)])
        },
        || !worker.is_finished(),
    );
    let exit = worker.join().unwrap_or(1);
    if exit == 0 && params.at_end == AtEnd::Exit {
        rosrust::shutdown();
    }
    exit
}

fn publish_loop(
    params: &LeaderSimParams,
    log: Option<&LeaderLog>,
    publisher: &rosrust::Publisher<PoseStamped>,
) -> i32 {
    if params.wait_for_subscribers > 0 {
        rosrust::ros_info!(
            "leader_sim: waiting for {} subscribers on {LEADER_POSE}",
            params.wait_for_subscribers
        );
        let give_up = std::time::Instant::now() + Duration::from_secs(30);
        while publisher.subscriber_count() < params.wait_for_subscribers
            && std::time::Instant::now() < give_up
            && rosrust::is_ok()
        {
            std::thread::sleep(Duration::from_millis(10));
        }
        // Let the new connections settle before the first message.
        std::thread::sleep(Duration::from_millis(200));
    }
    let clock = Monotonic::start();
    let spin = Duration::from_micros(50);
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        reason = "duration in [0, 1e6] s"
    )]
    let stop_after_ns = (params.duration_s > 0.0).then_some((params.duration_s * 1e9) as u64);
    let within = |ns: u64| stop_after_ns.is_none_or(|stop| ns < stop);
    let mut sent: u64 = 0;
    match (&params.source, log) {
        (LeaderSource::Log(_), Some(log)) => {
            let mut offset_ns = 0_u64;
            'replay: loop {
                for s in log.samples() {
                    #[allow(
                        clippy::cast_possible_truncation,
                        clippy::cast_sign_loss,
                        reason = "times >= 0"
                    )]
                    let due = offset_ns + (s.time_s * 1e9) as u64;
                    if !rosrust::is_ok() || !within(due) {
                        break 'replay;
                    }
                    sleep_until(clock.instant(due), spin);
                    let _ = publisher.send(pose_stamped(&s.pose, &params.frame_id, now_stamp()));
                    sent += 1;
                }
                match params.at_end {
                    AtEnd::Repeat => {
                        // The next pass starts one mean sample interval after the last sample.
                        #[allow(
                            clippy::cast_possible_truncation,
                            clippy::cast_sign_loss,
                            clippy::cast_precision_loss,
                            reason = "times >= 0"
                        )]
                        let gap = (log.duration_s() / (log.samples().len().max(2) - 1) as f64 * 1e9)
                            as u64;
                        #[allow(
                            clippy::cast_possible_truncation,
                            clippy::cast_sign_loss,
                            reason = "times >= 0"
                        )]
                        let length = (log.duration_s() * 1e9) as u64;
                        offset_ns += length + gap.max(1);
                    }
                    AtEnd::Stop | AtEnd::Exit => break,
                }
            }
        }
        (LeaderSource::Script(script), _) => {
            #[allow(
                clippy::cast_possible_truncation,
                clippy::cast_sign_loss,
                reason = "rate in [1, 1e4] Hz"
            )]
            let period_ns = (1e9 / params.rate_hz).round() as u64;
            let mut pacer = Pacer::new(period_ns, 0);
            while rosrust::is_ok() && within(pacer.deadline_ns()) {
                sleep_until(clock.instant(pacer.deadline_ns()), spin);
                #[allow(clippy::cast_precision_loss, reason = "ns since start")]
                let t_s = pacer.deadline_ns() as f64 * 1e-9;
                let _ = publisher.send(pose_stamped(
                    &script.pose_at(t_s),
                    &params.frame_id,
                    now_stamp(),
                ));
                sent += 1;
                pacer.advance(clock.ns());
            }
        }
        (LeaderSource::Log(_), None) => return 1,
    }
    rosrust::ros_info!("leader_sim: published {sent} poses");
    if params.at_end == AtEnd::Stop {
        while rosrust::is_ok() {
            std::thread::sleep(Duration::from_millis(100));
        }
    }
    0
}
