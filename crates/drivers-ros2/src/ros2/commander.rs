//! The commander node: `leader/pose` (or `leader/position`), `/joint_states` and
//! `operator/shoulder_pose` in; `follower/reference` (PoseStamped or TwistStamped),
//! `leader/wrench`, `~/modes`, `/diagnostics` and `/tf` out, on teleop-runtime's `TeleopLoop`
//! ([`crate::commander::CommanderRun`]).

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use drivers_ros::commander::{LogLevel, SyncMode, modes_key, modes_line};
use drivers_ros::gate::Stamp;
use modal_controller::LeaderSample;
use nalgebra::Isometry3;
use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token};
use ros2_client::{Publisher, Subscription};
use teleop_runtime::timing::{Histogram, LoopStats};

use super::{Setup, drain, kv, log, now, pose_msg};
use crate::commander::CommanderRun;
use crate::config::{LeaderInputKind, ReferenceKind};
use crate::frames::twist_between;
use crate::msg::{self, type_names as ty};
use crate::qos::TopicQos;

/// The most leader messages taken per cycle (a bound on a flood).
const MAX_TAKE: usize = 1000;
/// The most log lines per second about rejected messages (every one is counted).
const LOG_BURST_PER_S: u32 = 5;

enum LeaderSub {
    Pose(Subscription<msg::PoseStamped>),
    Point(Subscription<msg::Point>),
}

enum ReferencePub {
    Pose(Publisher<msg::PoseStamped>),
    Twist(Publisher<msg::TwistStamped>),
}

struct Fresh {
    stamp: Stamp,
    sample: LeaderSample,
    arrived: Instant,
}

/// Runs the commander node; returns the exit code (0 after a clean shutdown, 2 when it
/// refuses to start).
#[must_use]
pub fn run() -> i32 {
    super::run_node("commander", run_with)
}

#[allow(clippy::too_many_lines, reason = "one loop, read top to bottom")]
fn run_with(s: &mut Setup) -> Result<(), String> {
    let name = s.name.clone();
    let mut run = CommanderRun::from_source(&s.params).map_err(|e| e.to_string())?;
    let params = run.params().clone();
    let io = run.io().clone();
    log(
        "INFO",
        &name,
        &format!(
            "EW {} ({} triangles, {}), {} controller at {} Hz, sync {:?}, leader {:?} in frame {:?}{}, reference as {:?} in {:?}",
            params.ew_file.display(),
            run.core().ew_triangles(),
            run.core().ew_checksum(),
            params.controller,
            params.rate_hz,
            params.sync,
            io.leader_input,
            params.leader_frame,
            if io.accept_empty_frame {
                " (or empty)"
            } else {
                ""
            },
            io.reference,
            params.follower_frame,
        ),
    );
    let mut leader = match io.leader_input {
        LeaderInputKind::PoseStamped => {
            LeaderSub::Pose(s.subscription("leader/pose", ty::POSE_STAMPED, io.qos.leader)?)
        }
        LeaderInputKind::Point => {
            LeaderSub::Point(s.subscription("leader/position", ty::POINT, io.qos.leader)?)
        }
    };
    let joints: Subscription<msg::JointState> =
        s.subscription("/joint_states", ty::JOINT_STATE, io.qos.joint_states)?;
    let shoulder: Subscription<msg::PoseStamped> = s.subscription(
        "operator/shoulder_pose",
        ty::POSE_STAMPED,
        TopicQos::COMMAND,
    )?;
    let reference = match io.reference {
        ReferenceKind::PoseStamped => ReferencePub::Pose(s.publisher(
            "follower/reference",
            ty::POSE_STAMPED,
            io.qos.reference,
        )?),
        ReferenceKind::TwistStamped => ReferencePub::Twist(s.publisher(
            "follower/reference",
            ty::TWIST_STAMPED,
            io.qos.reference,
        )?),
    };
    let wrench: Publisher<msg::WrenchStamped> =
        s.publisher("leader/wrench", ty::WRENCH_STAMPED, io.qos.wrench)?;
    let modes: Publisher<msg::StringMsg> = s.publisher("~/modes", ty::STRING, io.qos.modes)?;
    let diagnostics: Publisher<msg::DiagnosticArray> =
        s.publisher("/diagnostics", ty::DIAGNOSTIC_ARRAY, io.qos.diagnostics)?;
    let tf: Publisher<msg::TfMessage> = s.publisher("/tf", ty::TF_MESSAGE, io.qos.tf)?;

    let mut poll = Poll::new().map_err(|e| format!("cannot create a poll: {e}"))?;
    let registered = match &mut leader {
        LeaderSub::Pose(sub) => poll.registry().register(sub, Token(0), Interest::READABLE),
        LeaderSub::Point(sub) => poll.registry().register(sub, Token(0), Interest::READABLE),
    };
    registered.map_err(|e| format!("cannot poll the leader subscription: {e}"))?;
    let mut events = Events::with_capacity(16);

    let period = Duration::from_secs_f64(1.0 / params.rate_hz);
    let period_ns = u64::try_from(period.as_nanos()).unwrap_or(u64::MAX);
    let spin = Duration::from_secs_f64(params.spin_us * 1e-6);
    let timeout = Duration::from_secs_f64(io.leader_timeout_periods / params.rate_hz);
    let diagnostics_every = Duration::from_secs_f64(1.0 / params.diagnostics_rate_hz);
    let epoch = Instant::now();
    let ns_since = |t: Instant| u64::try_from(t.duration_since(epoch).as_nanos()).unwrap_or(0);
    let mut next_deadline = Instant::now() + period;
    let mut next_diagnostics = Instant::now() + diagnostics_every;
    let mut queue: VecDeque<Fresh> = VecDeque::new();
    let mut last_step = Instant::now();
    let mut last_step_fresh = false;
    let mut last_stamp = now();
    let mut last_reference: Option<Isometry3<f64>> = None;
    let mut last_modes = None;
    let mut stats = LoopStats::new(period_ns);
    let mut latency = Histogram::new(20_000);
    let mut publish_failures = 0u64;
    let mut log_budget = LOG_BURST_PER_S;
    let mut log_window = Instant::now();
    let mut fault_text = String::new();

    let take_leader =
        |run: &mut CommanderRun, queue: &mut VecDeque<Fresh>, log_budget: &mut u32| {
            let received = Stamp::from_nanos(now().as_nanos());
            let arrived = Instant::now();
            let mut accept =
                |run: &mut CommanderRun, input: &drivers_ros::gate::PoseInput<'_>| match run
                    .leader(input, received)
                {
                    Ok((stamp, sample)) => queue.push_back(Fresh {
                        stamp,
                        sample,
                        arrived,
                    }),
                    Err(r) => {
                        if *log_budget > 0 {
                            *log_budget -= 1;
                            log("WARN", &name, &format!("leader message rejected: {r}"));
                        }
                    }
                };
            match &leader {
                LeaderSub::Pose(sub) => drain(sub, MAX_TAKE, |m| {
                    accept(run, &io.pose_input(&m, &params.leader_frame));
                }),
                LeaderSub::Point(sub) => drain(sub, MAX_TAKE, |m| {
                    accept(run, &crate::config::point_input(&m, &params.leader_frame));
                }),
            }
        };

    while s.is_running() {
        if log_window.elapsed() >= Duration::from_secs(1) {
            log_window = Instant::now();
            log_budget = LOG_BURST_PER_S;
        }
        drain(&joints, MAX_TAKE, |m| {
            if let Err(why) = run.joint_states(&m) {
                if log_budget > 0 {
                    log_budget -= 1;
                    log("WARN", &s.name, &format!("/joint_states ignored: {why}"));
                }
            }
        });
        drain(&shoulder, MAX_TAKE, |m| {
            let input = io.pose_input(&m, &params.leader_frame);
            let p = input.position_m;
            let q = input.orientation_xyzw;
            run.shoulder(Isometry3::from_parts(
                nalgebra::Translation3::new(p[0], p[1], p[2]),
                nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                    q[3], q[0], q[1], q[2],
                )),
            ));
        });
        let fresh = match params.sync {
            SyncMode::Timer => {
                super::sleep_until(next_deadline, spin);
                next_deadline += period;
                if next_deadline < Instant::now() {
                    next_deadline = Instant::now() + period;
                }
                take_leader(&mut run, &mut queue, &mut log_budget);
                // The newest sample wins: pose-mode increments telescope, nothing is lost.
                let newest = queue.pop_back();
                queue.clear();
                newest
            }
            SyncMode::Leader => {
                // One step per leader message, in order, so that a recorded stream replays
                // into the same steps; a step without one `leader_timeout_periods` after the
                // last message, then every period, so that the watchdog runs.
                if queue.is_empty() {
                    take_leader(&mut run, &mut queue, &mut log_budget);
                }
                let wait = if last_step_fresh { timeout } else { period };
                let deadline = last_step + wait;
                while queue.is_empty() && s.is_running() {
                    let left = deadline.saturating_duration_since(Instant::now());
                    if left.is_zero() {
                        break;
                    }
                    let _ = poll.poll(&mut events, Some(left.min(Duration::from_millis(100))));
                    take_leader(&mut run, &mut queue, &mut log_budget);
                }
                queue.pop_front()
            }
        };
        let stepped = Instant::now();
        stats.tick(ns_since(stepped));
        last_step = stepped;
        last_step_fresh = fresh.is_some();
        let arrived = fresh.as_ref().map(|f| f.arrived);
        if let Some(f) = &fresh {
            last_stamp = msg::Time::from_nanos(f.stamp.as_nanos());
        }
        let out = run.step(fresh.map(|f| (f.stamp, f.sample)));
        let report = &out.step.report;
        if let Some(r) = &out.reference_in_base {
            let header = msg::Header {
                stamp: last_stamp,
                frame_id: params.follower_frame.clone(),
            };
            let sent = match &reference {
                ReferencePub::Pose(p) => p
                    .publish(msg::PoseStamped {
                        header,
                        pose: pose_msg(r),
                    })
                    .is_ok(),
                ReferencePub::Twist(p) => {
                    let (v, w) = twist_between(last_reference.as_ref().unwrap_or(r), r, out.dt_s);
                    p.publish(msg::TwistStamped {
                        header,
                        twist: msg::Twist {
                            linear: msg::Point {
                                x: v.x,
                                y: v.y,
                                z: v.z,
                            },
                            angular: msg::Point {
                                x: w.x,
                                y: w.y,
                                z: w.z,
                            },
                        },
                    })
                    .is_ok()
                }
            };
            if !sent {
                publish_failures += 1;
            }
            last_reference = Some(*r);
            if let Some(a) = arrived {
                latency.record(u64::try_from(a.elapsed().as_nanos()).unwrap_or(u64::MAX));
            }
        }
        let f = report.wrench_sent.force_n;
        let t = report.wrench_sent.torque_n_m;
        if wrench
            .publish(msg::WrenchStamped {
                header: msg::Header {
                    stamp: now(),
                    frame_id: params.leader_frame.clone(),
                },
                wrench: msg::Wrench {
                    force: msg::Point {
                        x: f.x,
                        y: f.y,
                        z: f.z,
                    },
                    torque: msg::Point {
                        x: t.x,
                        y: t.y,
                        z: t.z,
                    },
                },
            })
            .is_err()
        {
            publish_failures += 1;
        }
        let key = modes_key(report);
        if last_modes != Some(key) {
            last_modes = Some(key);
            let _ = modes.publish(msg::StringMsg {
                data: modes_line(report),
            });
        }
        if let Some(event) = out.step.event {
            let level = match event.level() {
                LogLevel::Info => "INFO",
                LogLevel::Warn => "WARN",
            };
            log(level, &s.name, &event.to_string());
        }
        if report.fault_changed {
            fault_text = report.fault.map(|f| f.to_string()).unwrap_or_default();
        }
        if Instant::now() >= next_diagnostics {
            next_diagnostics += diagnostics_every;
            let rej = run.rejections();
            let us = |q: f64| latency.quantile_ns(q).map_or(-1.0, |ns| ns as f64 * 1e-3);
            let level = u8::from(report.fault.is_some());
            let mut values = vec![
                kv("phase", report.phase.as_str()),
                kv("fault", report.fault.map_or("none", |f| f.name())),
                kv("rate_hz", format!("{:.1}", stats.rate_hz().unwrap_or(0.0))),
                kv("latency_p50_us", format!("{:.1}", us(0.5))),
                kv("latency_p99_us", format!("{:.1}", us(0.99))),
                kv(
                    "stale_after_ms",
                    format!("{:.2}", report.stale_after_s * 1e3),
                ),
                kv(
                    "leader_interval_ms",
                    report
                        .leader_interval_s
                        .map_or_else(|| "none".to_owned(), |i| format!("{:.3}", i * 1e3)),
                ),
                kv("rejected_non_finite", rej.gate.non_finite),
                kv("rejected_wrong_frame", rej.gate.wrong_frame),
                kv("rejected_malformed", rej.gate.malformed),
                kv("rejected_out_of_order", rej.gate.out_of_order),
                kv("rejected_joint_states", rej.joint_states),
                kv("publish_failures", publish_failures),
                kv("cycles", report.cycle + 1),
            ];
            values.push(kv("controller", params.controller));
            let _ = diagnostics.publish(msg::DiagnosticArray {
                header: msg::Header {
                    stamp: now(),
                    frame_id: String::new(),
                },
                status: vec![msg::DiagnosticStatus {
                    level,
                    name: format!("{}: teleoperation loop", s.name),
                    message: if fault_text.is_empty() {
                        report.phase.as_str().to_owned()
                    } else {
                        fault_text.clone()
                    },
                    hardware_id: String::new(),
                    values,
                }],
            });
            if io.publish_tf {
                let stamp = now();
                let d = io.device_in_base_xyz;
                let base_from_device = Isometry3::from_parts(
                    nalgebra::Translation3::new(d[0], d[1], d[2]),
                    io.alignment.base_from_device,
                );
                let transform = |parent: &str, child: &str, p: &Isometry3<f64>| {
                    let m = pose_msg(p);
                    msg::TransformStamped {
                        header: msg::Header {
                            stamp,
                            frame_id: parent.to_owned(),
                        },
                        child_frame_id: child.to_owned(),
                        transform: msg::Transform {
                            translation: m.position,
                            rotation: m.orientation,
                        },
                    }
                };
                let _ = tf.publish(msg::TfMessage {
                    transforms: vec![
                        transform(
                            &params.follower_frame,
                            &params.leader_frame,
                            &base_from_device,
                        ),
                        transform(
                            &params.leader_frame,
                            &io.shoulder_frame,
                            &params.device_from_shoulder,
                        ),
                    ],
                });
            }
        }
    }
    log("INFO", &s.name, "shutting down");
    Ok(())
}
