//! The commander node: `leader/pose`, `follower/flange_pose` (the follower's measured flange),
//! `operator/shoulder_pose` and `~arm` (the arming step) in; `follower/reference`, `leader/wrench`, `~modes` and
//! `diagnostics` out, at `~rate_hz`, on teleop-runtime's `TeleopLoop` (the core in
//! `crate::commander`). Run-time `rosparam set`s are polled once a second and applied at a
//! cycle boundary or refused with a log line.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use modal_controller::LeaderSample;

use super::msg::geometry_msgs::{PoseStamped, WrenchStamped};
use super::msg::std_msgs;
use super::{
    Level, MasterWatch, Monotonic, Rejections, RosParams, diagnostic_array, now_stamp, pose_input,
    pose_stamped, private_params, to_time,
};
use crate::commander::{
    CommanderCore, CommanderParams, LeaderInput, LogLevel, PlannedChange, SyncMode, modes_key,
    modes_line, plan_changes, snapshot,
};
use crate::gate::LogThrottle;
use crate::timing::{Histogram, LoopStats, Pacer, sleep_until};

/// Topic names (relative: remap them in a launch file).
const LEADER_POSE: &str = "leader/pose";
/// `device_from_shoulder` as a pose in the leader frame (depth-pose's shoulder, Appendix E).
const SHOULDER_POSE: &str = "operator/shoulder_pose";
/// The follower's measured flange pose (`follower_node` publishes it): the reference starts
/// there.
const FLANGE_POSE: &str = "follower/flange_pose";
/// How often the parameter server is polled for run-time changes.
const PARAM_POLL: Duration = Duration::from_secs(1);
/// The documented arming step (`std_msgs/Empty`), for `~arming:=explicit`.
const ARM: &str = "~arm";
const REFERENCE: &str = "follower/reference";
const WRENCH: &str = "leader/wrench";
const MODES: &str = "~modes";
const DIAGNOSTICS: &str = "/diagnostics";

/// A fresh, validated leader sample and when it arrived.
#[derive(Debug, Clone, Copy)]
struct Fresh {
    sample: LeaderSample,
    arrived: Instant,
    /// ROS time at arrival minus the message's stamp, ns: the transport from the sender (one
    /// clock on one machine).
    transport_ns: u64,
}

struct Publishers {
    reference: rosrust::Publisher<PoseStamped>,
    wrench: rosrust::Publisher<WrenchStamped>,
    modes: rosrust::Publisher<std_msgs::String>,
    diagnostics: rosrust::Publisher<super::msg::diagnostic_msgs::DiagnosticArray>,
}

impl Publishers {
    fn advertise() -> Result<Self, rosrust::error::Error> {
        // The modes line is a state: sent when it changes, latched for late subscribers.
        let mut modes = rosrust::publish(MODES, 100)?;
        modes.set_latching(true);
        Ok(Self {
            reference: rosrust::publish(REFERENCE, 100)?,
            wrench: rosrust::publish(WRENCH, 100)?,
            modes,
            diagnostics: rosrust::publish(DIAGNOSTICS, 10)?,
        })
    }
}

/// Runs the commander node; returns the exit code (0 after a clean shutdown, 2 when it
/// refuses to start).
#[must_use]
pub fn run() -> i32 {
    super::init_node("commander");
    let params = match CommanderParams::from_source(&RosParams) {
        Ok(p) => p,
        Err(e) => {
            rosrust::ros_fatal!("commander refuses to start: {e}");
            return 2;
        }
    };
    let core = match CommanderCore::load_with_progress(&params, &mut |p| {
        rosrust::ros_info!("commander: {p}");
    }) {
        Ok(c) => c,
        Err(e) => {
            rosrust::ros_fatal!("commander refuses to start: {e}");
            return 2;
        }
    };
    rosrust::ros_info!(
        "commander: EW {} ({} triangles, {}), {} controller at {} Hz, sync {:?}, leader frame {:?}",
        params.ew_file.display(),
        core.ew_triangles(),
        core.ew_checksum(),
        params.controller,
        params.rate_hz,
        params.sync,
        params.leader_frame
    );
    rosrust::ros_info!(
        "commander: safety box {:?} to {:?} m in {}, orientation limit {} deg from the measured start, \
         stale limit {} x the leader's interval within [{}, {}] s; the reference starts at the follower's \
         measured pose on {FLANGE_POSE}",
        params.safety_box.min_in_base_m.coords.as_slice(),
        params.safety_box.max_in_base_m.coords.as_slice(),
        params.follower_frame,
        params.max_orientation_deg,
        params.stale.intervals,
        params.stale.min_stale_after_s,
        params.stale.max_stale_after_s
    );
    let publishers = match Publishers::advertise() {
        Ok(p) => p,
        Err(e) => {
            rosrust::ros_fatal!("commander cannot advertise its topics: {e}");
            return 1;
        }
    };
    let (tx, rx) = mpsc::sync_channel::<Fresh>(1024);
    let rejections = Arc::new(Rejections::default());
    let clock = Monotonic::start();
    let subscribe = {
        let input = Arc::new(Mutex::new((
            LeaderInput::new(params.gate_settings()),
            LogThrottle::default(),
        )));
        let rejections = Arc::clone(&rejections);
        move || {
            let input = Arc::clone(&input);
            let rejections = Arc::clone(&rejections);
            let tx = tx.clone();
            rosrust::subscribe(LEADER_POSE, 1000, move |m: PoseStamped| {
                let arrived = Instant::now();
                let received = now_stamp();
                let Ok(mut guard) = input.lock() else { return };
                let (input, throttle) = &mut *guard;
                match input.accept(&pose_input(&m), received) {
                    Ok((stamp, sample)) => {
                        rejections.accepted();
                        let transport_ns = received.as_nanos().saturating_sub(stamp.as_nanos());
                        match tx.try_send(Fresh {
                            sample,
                            arrived,
                            transport_ns,
                        }) {
                            Ok(()) | Err(TrySendError::Disconnected(_)) => {}
                            Err(TrySendError::Full(_)) => {
                                rosrust::ros_warn!(
                                    "commander: control loop is not keeping up; leader sample dropped"
                                );
                            }
                        }
                    }
                    Err(rejection) => {
                        rejections.rejected(LEADER_POSE, &rejection, throttle, clock.ns());
                    }
                }
            })
        }
    };
    let subscriber = match subscribe() {
        Ok(s) => s,
        Err(e) => {
            rosrust::ros_fatal!("commander cannot subscribe to {LEADER_POSE}: {e}");
            return 1;
        }
    };
    // The EW moves with the operator's shoulder: validated like the leader's poses.
    let (shoulder_tx, shoulder_rx) = mpsc::sync_channel::<nalgebra::Isometry3<f64>>(64);
    let shoulder_subscriber = {
        let gate = Mutex::new((
            crate::gate::PoseGate::new(params.gate_settings()),
            LogThrottle::default(),
        ));
        let rejections = Rejections::default();
        rosrust::subscribe(SHOULDER_POSE, 10, move |m: PoseStamped| {
            let Ok(mut guard) = gate.lock() else { return };
            let (gate, throttle) = &mut *guard;
            match gate.accept(&pose_input(&m), now_stamp()) {
                Ok(accepted) => {
                    let _ = shoulder_tx.try_send(accepted.pose);
                }
                Err(rejection) => {
                    rejections.rejected(SHOULDER_POSE, &rejection, throttle, clock.ns());
                }
            }
        })
    };
    let Ok(shoulder_subscriber) = shoulder_subscriber else {
        rosrust::ros_fatal!("commander cannot subscribe to {SHOULDER_POSE}");
        return 1;
    };
    // The follower's measured flange, in the follower's base frame: validated like the leader's
    // poses (finite, unit quaternion, `~follower_frame`, newer stamps).
    let (flange_tx, flange_rx) = mpsc::sync_channel::<nalgebra::Isometry3<f64>>(64);
    let flange_subscriber = {
        let gate = Mutex::new((
            crate::gate::PoseGate::new(crate::gate::PoseGateSettings {
                frame_id: params.follower_frame.clone(),
                quaternion_tolerance: params.quaternion_tolerance,
                stamp_source: params.stamp_source,
            }),
            LogThrottle::default(),
        ));
        let rejections = Rejections::default();
        rosrust::subscribe(FLANGE_POSE, 10, move |m: PoseStamped| {
            let Ok(mut guard) = gate.lock() else { return };
            let (gate, throttle) = &mut *guard;
            match gate.accept(&pose_input(&m), now_stamp()) {
                Ok(accepted) => {
                    let _ = flange_tx.try_send(accepted.pose);
                }
                Err(rejection) => {
                    rejections.rejected(FLANGE_POSE, &rejection, throttle, clock.ns());
                }
            }
        })
    };
    let Ok(flange_subscriber) = flange_subscriber else {
        rosrust::ros_fatal!("commander cannot subscribe to {FLANGE_POSE}");
        return 1;
    };
    // The documented arming step: a message on `~arm` (an operator's button, a GUI).
    let (arm_tx, arm_rx) = mpsc::sync_channel::<()>(4);
    let Ok(arm_subscriber) = rosrust::subscribe(ARM, 4, move |_: std_msgs::Empty| {
        let _ = arm_tx.try_send(());
    }) else {
        rosrust::ros_fatal!("commander cannot subscribe to {ARM}");
        return 1;
    };
    // Run-time parameter changes: polled here, applied (or refused) by the loop at a cycle
    // boundary.
    let (changes_tx, changes_rx) = mpsc::sync_channel::<PlannedChange>(64);
    let running = Arc::new(AtomicBool::new(true));
    let poller = {
        let running = Arc::clone(&running);
        std::thread::Builder::new()
            .name("commander-params".into())
            .spawn(move || {
                // One `getParam` of the node's namespace per poll (not one per parameter).
                let read = || match private_params() {
                    Ok(p) => Some(p),
                    Err(e) => {
                        rosrust::ros_warn!("commander: cannot read its parameters: {e}");
                        None
                    }
                };
                let mut before = read().map_or_else(|| snapshot(&RosParams), |p| snapshot(&p));
                while running.load(Ordering::Relaxed) && rosrust::is_ok() {
                    std::thread::sleep(PARAM_POLL);
                    let Some(now) = read() else { continue };
                    let after = snapshot(&now);
                    for planned in plan_changes(&before, &after, &now) {
                        if changes_tx.try_send(planned).is_err() {
                            rosrust::ros_warn!(
                                "commander: run-time parameter changes are not being taken; dropped"
                            );
                        }
                    }
                    before = after;
                }
            })
    };
    let Ok(poller) = poller else {
        rosrust::ros_fatal!("commander cannot start its parameter poller");
        return 1;
    };
    let loop_thread = {
        let running = Arc::clone(&running);
        let rejections = Arc::clone(&rejections);
        let params = params.clone();
        std::thread::Builder::new()
            .name("commander-loop".into())
            .spawn(move || {
                control_loop(
                    core,
                    &params,
                    &Inputs {
                        leader: rx,
                        shoulder: shoulder_rx,
                        flange: flange_rx,
                        changes: changes_rx,
                        arm: arm_rx,
                    },
                    &publishers,
                    &rejections,
                    &running,
                    clock,
                );
            })
    };
    let loop_thread = match loop_thread {
        Ok(t) => t,
        Err(e) => {
            rosrust::ros_fatal!("commander cannot start its loop thread: {e}");
            return 1;
        }
    };
    let mut watch = MasterWatch::new();
    watch.run(
        Duration::from_millis(500),
        || {
            let p = Publishers::advertise()?;
            // A second subscription shares the first one's connections and callback list; its
            // own callback does nothing, so each message is still handled once.
            let s = rosrust::subscribe(LEADER_POSE, 1, |_: PoseStamped| {})?;
            let t = rosrust::subscribe(SHOULDER_POSE, 1, |_: PoseStamped| {})?;
            let u = rosrust::subscribe(FLANGE_POSE, 1, |_: PoseStamped| {})?;
            let a = rosrust::subscribe(ARM, 1, |_: std_msgs::Empty| {})?;
            Ok(vec![
                Box::new(u),
                Box::new(a),
                Box::new(p.reference),
                Box::new(p.wrench),
                Box::new(p.modes),
                Box::new(p.diagnostics),
                Box::new(s),
                Box::new(t),
            ])
        },
        || !loop_thread.is_finished(),
    );
    running.store(false, Ordering::Relaxed);
    drop((
        subscriber,
        shoulder_subscriber,
        flange_subscriber,
        arm_subscriber,
    ));
    let _ = poller.join();
    match loop_thread.join() {
        Ok(()) => 0,
        Err(_) => {
            rosrust::ros_err!("commander: the control loop panicked");
            1
        }
    }
}

/// What the subscriber callbacks and the parameter poller hand to the loop.
struct Inputs {
    leader: Receiver<Fresh>,
    shoulder: Receiver<nalgebra::Isometry3<f64>>,
    flange: Receiver<nalgebra::Isometry3<f64>>,
    changes: Receiver<PlannedChange>,
    arm: Receiver<()>,
}

#[allow(clippy::too_many_lines, reason = "one loop, read top to bottom")]
fn control_loop(
    mut core: CommanderCore,
    params: &CommanderParams,
    inputs: &Inputs,
    publishers: &Publishers,
    rejections: &Rejections,
    running: &AtomicBool,
    clock: Monotonic,
) {
    let period_ns = params.period_ns();
    #[allow(clippy::cast_precision_loss, reason = "period below 1 s")]
    let period_s = period_ns as f64 * 1e-9;
    let spin = Duration::from_nanos(core.teleop_loop().settings().spin_ns);
    let mut pacer = Pacer::new(period_ns, clock.ns());
    let mut window = LoopStats::new(period_ns);
    let mut total = LoopStats::new(period_ns);
    let mut latency = Histogram::new(20_000);
    let mut latency_window = Histogram::new(20_000);
    let mut transport = Histogram::new(100_000);
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        reason = "rate in [0.1, 100] Hz"
    )]
    let diagnostics_every_ns = (1e9 / params.diagnostics_rate_hz) as u64;
    let mut next_diagnostics_ns = clock.ns() + diagnostics_every_ns;
    // Controller time already integrated, on the leader's clock (sync = leader).
    let mut integrated_s: Option<f64> = None;
    let mut max_dt_s = params.stale.min_stale_after_s;
    let mut last_report = None;
    let rx = &inputs.leader;
    let mut last_early = false;
    let mut last_modes = None;
    while running.load(Ordering::Relaxed) && rosrust::is_ok() {
        // The cycle boundary: run-time changes, the shoulder, the follower's measured pose.
        while let Ok(planned) = inputs.changes.try_recv() {
            match planned {
                PlannedChange::Apply { parameters, change } => match core.apply(&change) {
                    Ok(()) => {
                        rosrust::ros_info!(
                            "commander: parameter {parameters} changed at run time: applied at a cycle boundary"
                        );
                    }
                    Err(reason) => {
                        rosrust::ros_warn!(
                            "commander: parameter {parameters} changed at run time: refused: {reason} (the running value stays)"
                        );
                    }
                },
                PlannedChange::Refuse { parameters, reason } => {
                    rosrust::ros_warn!(
                        "commander: parameter {parameters} changed at run time: refused: {reason}"
                    );
                }
            }
        }
        while let Ok(device_from_shoulder) = inputs.shoulder.try_recv() {
            core.set_device_from_shoulder(device_from_shoulder);
        }
        while let Ok(flange) = inputs.flange.try_recv() {
            core.set_follower_pose(flange);
        }
        while let Ok(()) = inputs.arm.try_recv() {
            if core.arm() {
                rosrust::ros_info!(
                    "commander: arming requested on {ARM}: arms at the next valid sample"
                );
            } else {
                rosrust::ros_info!(
                    "commander: arming requested on {ARM}: already running, ignored"
                );
            }
        }
        let mut fresh: Option<Fresh> = None;
        let mut early = false;
        match params.sync {
            SyncMode::Timer => sleep_until(clock.instant(pacer.deadline_ns()), spin),
            // One step per leader message, in order (queued ones right away), so that a
            // recorded stream replays into the same sequence of steps.
            SyncMode::Leader => {
                // After a message step the timer step waits half a period longer: a message
                // that is merely late then still gets its own step with its whole stamp
                // interval as `dt`, instead of a timer step first, which would leave it the
                // remainder of the interval and let the follower limits hold its increment
                // back to the next message (one period of latency; p99 1.2 → 0.5 ms measured).
                let grace_ns = if last_early { period_ns / 2 } else { 0 };
                let wait = Duration::from_nanos(
                    (pacer.deadline_ns() + grace_ns).saturating_sub(clock.ns()),
                );
                match rx
                    .try_recv()
                    .map_err(|_| RecvTimeoutError::Timeout)
                    .or_else(|_| rx.recv_timeout(wait))
                {
                    Ok(f) => {
                        fresh = Some(f);
                        early = true;
                    }
                    Err(RecvTimeoutError::Timeout) => {}
                    Err(RecvTimeoutError::Disconnected) => break,
                }
            }
        }
        if params.sync == SyncMode::Timer {
            // The newest sample wins: pose-mode increments telescope, nothing is lost.
            while let Ok(f) = rx.try_recv() {
                fresh = Some(f);
            }
        }
        let tick_ns = clock.ns();
        let dt_s = match (params.sync, &fresh) {
            (SyncMode::Leader, Some(f)) => {
                let t = f.sample.timestamp_s;
                let dt = integrated_s.map_or(period_s, |done| (t - done).clamp(1e-6, max_dt_s));
                integrated_s = Some(integrated_s.map_or(t, |done| done.max(t)));
                dt
            }
            (SyncMode::Leader, None) => {
                integrated_s = integrated_s.map(|done| done + period_s);
                period_s
            }
            (SyncMode::Timer, _) => period_s,
        };
        let step = core.step_with_dt(fresh.as_ref().map(|f| &f.sample), dt_s);
        let report = &step.report;
        max_dt_s = report.stale_after_s;
        let stamp = now_stamp();
        // Publishing fails only once rosrust shuts down; the loop then ends on `is_ok`.
        // Nothing is sent to the follower before its measured pose arrived.
        if let Some(reference) = &report.reference_sent {
            let _ =
                publishers
                    .reference
                    .send(pose_stamped(reference, &params.follower_frame, stamp));
        }
        let mut wrench = WrenchStamped::default();
        wrench.header.stamp = to_time(stamp);
        wrench.header.frame_id.clone_from(&params.leader_frame);
        let (f, t) = crate::commander::wrench_fields(
            &report.wrench_sent.force_n,
            &report.wrench_sent.torque_n_m,
        );
        (
            wrench.wrench.force.x,
            wrench.wrench.force.y,
            wrench.wrench.force.z,
        ) = (f[0], f[1], f[2]);
        (
            wrench.wrench.torque.x,
            wrench.wrench.torque.y,
            wrench.wrench.torque.z,
        ) = (t[0], t[1], t[2]);
        let _ = publishers.wrench.send(wrench);
        let modes = modes_key(report);
        if last_modes != Some(modes) {
            last_modes = Some(modes);
            let _ = publishers.modes.send(std_msgs::String {
                data: modes_line(report),
            });
        }
        if let Some(f) = &fresh {
            let ns = clock.ns().saturating_sub(clock.ns_at(f.arrived));
            latency.record(ns);
            latency_window.record(ns);
            transport.record(f.transport_ns);
        }
        match step.event {
            Some(event) if event.level() == LogLevel::Warn => {
                rosrust::ros_warn!("{event}");
            }
            Some(event) => {
                rosrust::ros_info!("{event}");
            }
            None => {}
        }
        window.tick(tick_ns);
        total.tick(tick_ns);
        last_early = early;
        if early {
            pacer.rephase(tick_ns);
        } else {
            pacer.advance(clock.ns());
        }
        if tick_ns >= next_diagnostics_ns {
            next_diagnostics_ns = tick_ns + diagnostics_every_ns;
            let _ = publishers.diagnostics.send(diagnostics(
                &core,
                params,
                report,
                &window,
                &latency_window,
                rejections,
                pacer.overruns(),
            ));
            window.clear();
            latency_window.clear();
        }
        // The loop's idle part (prepare_next) ran inside the step, after the outputs.
        last_report = Some(step.report);
    }
    let _ = last_report;
    rosrust::ros_info!(
        "commander: {}",
        summary(&total, &latency, pacer.overruns(), rejections)
    );
    rosrust::ros_info!(
        "commander: leader stamp to arrival (sender to this node) p50 {} us, p99 {} us, max {} us",
        us(transport.quantile_ns(0.5)),
        us(transport.quantile_ns(0.99)),
        us(Some(transport.max_ns()))
    );
}

fn us(ns: Option<u64>) -> String {
    #[allow(clippy::cast_precision_loss, reason = "display")]
    ns.map_or_else(|| "-".to_owned(), |ns| format!("{:.1}", ns as f64 / 1e3))
}

fn summary(
    total: &LoopStats,
    latency: &Histogram,
    overruns: u64,
    rejections: &Rejections,
) -> String {
    format!(
        "loop ran {} ticks at {:.2} Hz; |period error| p50 {} us, p99 {} us, max {} us; overruns {}; \
         leader arrival to reference sent p50 {} us, p99 {} us, max {} us over {} samples; {} accepted, {} rejected",
        total.ticks(),
        total.rate_hz().unwrap_or(0.0),
        us(total.jitter().quantile_ns(0.5)),
        us(total.jitter().quantile_ns(0.99)),
        us(Some(total.jitter().max_ns())),
        overruns,
        us(latency.quantile_ns(0.5)),
        us(latency.quantile_ns(0.99)),
        us(Some(latency.max_ns())),
        latency.count(),
        rejections.accepted_count(),
        crate::gate::RejectionKind::ALL
            .iter()
            .map(|k| rejections.count(*k))
            .sum::<u64>(),
    )
}

fn diagnostics(
    core: &CommanderCore,
    params: &CommanderParams,
    report: &teleop_runtime::CycleReport,
    window: &LoopStats,
    latency: &Histogram,
    rejections: &Rejections,
    overruns: u64,
) -> super::msg::diagnostic_msgs::DiagnosticArray {
    let (level, message) = match &report.fault {
        None => (Level::Ok, modes_line(report)),
        Some(fault) => (Level::Warn, format!("holding: {fault}")),
    };
    let sb = core.teleop_loop().settings().safety_box;
    let mut values = vec![
        ("modes".to_owned(), modes_line(report)),
        ("phase".to_owned(), report.phase.to_string()),
        (
            "fault".to_owned(),
            report.fault.map_or_else(String::new, |f| f.to_string()),
        ),
        (
            "sample_age_s".to_owned(),
            report.command.map_or_else(
                || "-".to_owned(),
                |c| format!("{:.6}", c.diagnostics.sample_age_s),
            ),
        ),
        (
            "stale_after_s".to_owned(),
            format!("{:.4}", report.stale_after_s),
        ),
        (
            "leader_interval_s".to_owned(),
            report
                .leader_interval_s
                .map_or_else(|| "-".to_owned(), |s| format!("{s:.6}")),
        ),
        (
            "safety_box".to_owned(),
            format!(
                "[{}, {}, {}] to [{}, {}, {}] m",
                sb.min_in_base_m.x,
                sb.min_in_base_m.y,
                sb.min_in_base_m.z,
                sb.max_in_base_m.x,
                sb.max_in_base_m.y,
                sb.max_in_base_m.z
            ),
        ),
        (
            "loop_rate_hz".to_owned(),
            format!("{:.2}", window.rate_hz().unwrap_or(0.0)),
        ),
        (
            "period_error_p50_us".to_owned(),
            us(window.jitter().quantile_ns(0.5)),
        ),
        (
            "period_error_p99_us".to_owned(),
            us(window.jitter().quantile_ns(0.99)),
        ),
        (
            "period_error_max_us".to_owned(),
            us(Some(window.jitter().max_ns())),
        ),
        ("overruns".to_owned(), overruns.to_string()),
        ("latency_p50_us".to_owned(), us(latency.quantile_ns(0.5))),
        ("latency_p99_us".to_owned(), us(latency.quantile_ns(0.99))),
        ("ew_file".to_owned(), params.ew_file.display().to_string()),
        ("ew_checksum".to_owned(), core.ew_checksum().to_owned()),
        ("rate_hz".to_owned(), params.rate_hz.to_string()),
        (
            "sync".to_owned(),
            format!("{:?}", params.sync).to_lowercase(),
        ),
    ];
    values.extend(rejections.key_values("leader_"));
    diagnostic_array("commander", level, message, values)
}
