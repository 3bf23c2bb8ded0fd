//! The follower node: `follower/reference` (PoseStamped) in, through drivers-ros's
//! `FollowerCore` (kinematics' QP tracker on the iiwa 14), joint commands out as
//! `sensor_msgs/JointState` on `joint_command` or as `std_msgs/Float64MultiArray` on
//! `/<controller>/commands`; optionally started at the measured `/joint_states`, optionally
//! publishing its commanded positions as `/joint_states` (a simulated robot).

use std::time::{Duration, Instant};

use drivers_ros::follower::{FollowerCore, FollowerParams};
use drivers_ros::gate::Stamp;
use ros2_client::{Publisher, Subscription};
use teleop_runtime::timing::LoopStats;

use super::{Setup, drain, kv, log, now};
use crate::config::{FollowerIo, FollowerOutputKind, positions_by_name};
use crate::msg::{self, type_names as ty};
use crate::qos::TopicQos;

const MAX_TAKE: usize = 1000;

enum CommandPub {
    Joints(Publisher<msg::JointState>),
    Forward(Publisher<msg::Float64MultiArray>),
}

/// Runs the follower node; returns the exit code (0 after a clean shutdown, 2 when it
/// refuses to start).
#[must_use]
pub fn run() -> i32 {
    super::run_node("follower", run_with)
}

#[allow(clippy::too_many_lines, reason = "one loop, read top to bottom")]
fn run_with(s: &mut Setup) -> Result<(), String> {
    let mut params = FollowerParams::from_source(&s.params).map_err(|e| e.to_string())?;
    let io = FollowerIo::from_source(&s.params).map_err(|e| e.to_string())?;
    let references: Subscription<msg::PoseStamped> =
        s.subscription("follower/reference", ty::POSE_STAMPED, io.qos_reference)?;
    let measured: Subscription<msg::JointState> =
        s.subscription("/joint_states", ty::JOINT_STATE, io.qos_joint_states)?;
    let command = match io.output {
        FollowerOutputKind::JointState => {
            CommandPub::Joints(s.publisher(&io.command_topic(), ty::JOINT_STATE, io.qos_command)?)
        }
        FollowerOutputKind::ForwardCommand => CommandPub::Forward(s.publisher(
            &io.command_topic(),
            ty::FLOAT64_MULTI_ARRAY,
            io.qos_command,
        )?),
    };
    let sim_states: Option<Publisher<msg::JointState>> = if io.publish_joint_states {
        Some(s.publisher("/joint_states", ty::JOINT_STATE, TopicQos::SENSOR)?)
    } else {
        None
    };
    let diagnostics: Publisher<msg::DiagnosticArray> =
        s.publisher("/diagnostics", ty::DIAGNOSTIC_ARRAY, TopicQos::COMMAND)?;

    if io.start_from_joint_states {
        log(
            "INFO",
            &s.name,
            "waiting for the measured /joint_states to start there",
        );
        let mut said = Instant::now();
        let mut start = None;
        while start.is_none() && s.is_running() {
            drain(&measured, MAX_TAKE, |m| {
                match positions_by_name(&m, &io.joint_names) {
                    Ok(q) => start = Some(q),
                    Err(why) => log("WARN", &s.name, &format!("/joint_states ignored: {why}")),
                }
            });
            if said.elapsed() > Duration::from_secs(5) {
                said = Instant::now();
                log("INFO", &s.name, "still waiting for /joint_states");
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        let Some(q) = start else { return Ok(()) };
        for (slot, v) in params.initial_positions.iter_mut().zip(&q) {
            *slot = *v;
        }
    }
    let mut core = FollowerCore::iiwa14(&params).map_err(|e| e.to_string())?;
    log(
        "INFO",
        &s.name,
        &format!(
            "iiwa 14 at {:?} rad, {} Hz, reference frame {:?}, output {:?}",
            params.initial_positions, params.rate_hz, params.reference_frame, io.output
        ),
    );
    let period = Duration::from_secs_f64(params.period_s());
    let period_ns = u64::try_from(period.as_nanos()).unwrap_or(u64::MAX);
    let epoch = Instant::now();
    let ns_since = |t: Instant| u64::try_from(t.duration_since(epoch).as_nanos()).unwrap_or(0);
    let mut next = Instant::now() + period;
    let mut next_diagnostics = Instant::now() + Duration::from_millis(100);
    let mut stats = LoopStats::new(period_ns);
    let mut rejected = 0u64;
    let mut hold_text = String::new();
    while s.is_running() {
        super::sleep_until(next, Duration::from_micros(100));
        next += period;
        if next < Instant::now() {
            next = Instant::now() + period;
        }
        let received = Stamp::from_nanos(now().as_nanos());
        drain(&references, MAX_TAKE, |m| {
            let input = crate::node::pose_input(&m, &m.header.frame_id);
            if let Err(r) = core.reference(&input, received, ns_since(Instant::now())) {
                rejected += 1;
                if rejected <= 5 || rejected.is_power_of_two() {
                    log(
                        "WARN",
                        &s.name,
                        &format!("reference rejected ({rejected} so far): {r}"),
                    );
                }
            }
        });
        let tick = Instant::now();
        stats.tick(ns_since(tick));
        let step = core.step(ns_since(tick));
        if let Some(event) = &step.event {
            log("INFO", &s.name, &event.to_string());
            hold_text = step
                .hold
                .as_ref()
                .map(ToString::to_string)
                .unwrap_or_default();
        }
        let positions: Vec<f64> = step.command.positions.iter().copied().collect();
        let velocities: Vec<f64> = step.command.velocities.iter().copied().collect();
        let stamp = now();
        let joint_state = || msg::JointState {
            header: msg::Header {
                stamp,
                frame_id: String::new(),
            },
            name: io.joint_names.clone(),
            position: positions.clone(),
            velocity: velocities.clone(),
            effort: Vec::new(),
        };
        let _ = match &command {
            CommandPub::Joints(p) => p.publish(joint_state()).is_ok(),
            CommandPub::Forward(p) => p
                .publish(msg::Float64MultiArray {
                    layout: msg::MultiArrayLayout::default(),
                    data: positions.clone(),
                })
                .is_ok(),
        };
        if let Some(p) = &sim_states {
            let _ = p.publish(joint_state());
        }
        if Instant::now() >= next_diagnostics {
            next_diagnostics += Duration::from_millis(100);
            let _ = diagnostics.publish(msg::DiagnosticArray {
                header: msg::Header {
                    stamp,
                    frame_id: String::new(),
                },
                status: vec![msg::DiagnosticStatus {
                    level: u8::from(step.hold.is_some()),
                    name: format!("{}: follower", s.name),
                    message: if step.hold.is_some() {
                        hold_text.clone()
                    } else {
                        "tracking".to_owned()
                    },
                    hardware_id: String::new(),
                    values: vec![
                        kv("rate_hz", format!("{:.1}", stats.rate_hz().unwrap_or(0.0))),
                        kv("rejected_references", rejected),
                        kv(
                            "position_error_mm",
                            format!("{:.3}", step.command.position_error_m * 1e3),
                        ),
                    ],
                }],
            });
        }
    }
    log("INFO", &s.name, "shutting down");
    Ok(())
}
