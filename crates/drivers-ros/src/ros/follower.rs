//! The follower node: `follower/reference` in, `follower/joint_command`
//! (`sensor_msgs/JointState`: positions and velocities of the iiwa's 7 joints) and
//! `follower/flange_pose` (the commanded flange pose) out at `~rate_hz`.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use super::msg::geometry_msgs::PoseStamped;
use super::msg::sensor_msgs::JointState;
use super::{
    MasterWatch, Monotonic, Rejections, RosParams, now_stamp, pose_input, pose_stamped, to_time,
};
use crate::follower::{FollowerCore, FollowerEvent, FollowerParams};
use crate::gate::LogThrottle;
use crate::timing::{Pacer, sleep_until};

const REFERENCE: &str = "follower/reference";
const JOINT_COMMAND: &str = "follower/joint_command";
const FLANGE_POSE: &str = "follower/flange_pose";

/// Runs the follower node; returns the exit code (2 when it refuses to start).
#[must_use]
pub fn run() -> i32 {
    super::init_node("follower");
    let params = match FollowerParams::from_source(&RosParams) {
        Ok(p) => p,
        Err(e) => {
            rosrust::ros_fatal!("follower refuses to start: {e}");
            return 2;
        }
    };
    let core = match FollowerCore::iiwa14(&params) {
        Ok(c) => c,
        Err(e) => {
            rosrust::ros_fatal!("follower refuses to start: {e}");
            return 2;
        }
    };
    let (xyz, _) = crate::commander::pose_fields(&core.tip_pose());
    rosrust::ros_info!(
        "follower: iiwa 14 at {:?} rad, flange at {xyz:?} m in {}, {} Hz",
        params.initial_positions,
        params.reference_frame,
        params.rate_hz
    );
    let (joints, flange) = match (
        rosrust::publish::<JointState>(JOINT_COMMAND, 100),
        rosrust::publish::<PoseStamped>(FLANGE_POSE, 100),
    ) {
        (Ok(j), Ok(f)) => (j, f),
        (Err(e), _) | (_, Err(e)) => {
            rosrust::ros_fatal!("follower cannot advertise its topics: {e}");
            return 1;
        }
    };
    let core = Arc::new(Mutex::new(core));
    let clock = Monotonic::start();
    let rejections = Arc::new(Rejections::default());
    let subscriber = {
        let core = Arc::clone(&core);
        let rejections = Arc::clone(&rejections);
        let throttle = Mutex::new(LogThrottle::default());
        rosrust::subscribe(REFERENCE, 100, move |m: PoseStamped| {
            let received = now_stamp();
            let arrived = clock.ns();
            let Ok(mut core) = core.lock() else { return };
            match core.reference(&pose_input(&m), received, arrived) {
                Ok(()) => rejections.accepted(),
                Err(r) => {
                    if let Ok(mut t) = throttle.lock() {
                        rejections.rejected(REFERENCE, &r, &mut t, arrived);
                    }
                }
            }
        })
    };
    let Ok(subscriber) = subscriber else {
        rosrust::ros_fatal!("follower cannot subscribe to {REFERENCE}");
        return 1;
    };
    let worker = {
        let core = Arc::clone(&core);
        let frame = params.reference_frame.clone();
        #[allow(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            reason = "rate in [1, 1e4] Hz"
        )]
        let period_ns = (1e9 / params.rate_hz).round() as u64;
        std::thread::Builder::new()
            .name("follower-loop".into())
            .spawn(move || {
                let mut pacer = Pacer::new(period_ns, clock.ns());
                while rosrust::is_ok() {
                    sleep_until(
                        clock.instant(pacer.deadline_ns()),
                        Duration::from_micros(50),
                    );
                    let Ok(mut core) = core.lock() else { return };
                    let step = core.step(clock.ns());
                    let tip = core.tip_pose();
                    let names = core.joint_names().to_vec();
                    drop(core);
                    let stamp = now_stamp();
                    let mut js = JointState::default();
                    js.header.stamp = to_time(stamp);
                    js.name = names;
                    js.position = step.command.positions.iter().copied().collect();
                    js.velocity = step.command.velocities.iter().copied().collect();
                    let _ = joints.send(js);
                    let _ = flange.send(pose_stamped(&tip, &frame, stamp));
                    match step.event {
                        Some(e @ FollowerEvent::Braking(_)) => {
                            rosrust::ros_warn!("{e}");
                        }
                        Some(e @ FollowerEvent::Tracking) => {
                            rosrust::ros_info!("{e}");
                        }
                        None => {}
                    }
                    pacer.advance(clock.ns());
                }
            })
    };
    let Ok(worker) = worker else {
        rosrust::ros_fatal!("follower cannot start its loop thread");
        return 1;
    };
    MasterWatch::new().run(
        Duration::from_millis(500),
        || {
            let j = rosrust::publish::<JointState>(JOINT_COMMAND, 100)?;
            let f = rosrust::publish::<PoseStamped>(FLANGE_POSE, 100)?;
            let s = rosrust::subscribe(REFERENCE, 1, |_: PoseStamped| {})?;
            Ok(vec![Box::new(j), Box::new(f), Box::new(s)])
        },
        || !worker.is_finished(),
    );
    drop(subscriber);
    i32::from(worker.join().is_err())
}
