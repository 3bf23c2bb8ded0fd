//! The latency probe: a leader that publishes a ramp of unique positions on `leader/pose` and
//! times, for each one, the first `follower/reference` that reflects it.
//!
//! It holds the handle still for `~warmup_s` (the commander anchors), then moves it along x by
//! `~step_m` per message at `~rate_hz`: in pose mode inside the EW the reference moves 1:1, so
//! the reference's x offset from its warm-up value names the newest leader message it
//! contains. Latency = arrival of that reference − publication of that leader message, both on
//! this process's monotonic clock: transport both ways plus the commander's wait and step.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use super::msg::geometry_msgs::PoseStamped;
use super::{Monotonic, RosParams, now_stamp, pose_stamped};
use crate::params;
use crate::timing::{Histogram, LoopStats, Pacer, sleep_until};

/// Runs the probe; returns the exit code.
#[must_use]
#[allow(clippy::too_many_lines, reason = "one measurement, read top to bottom")]
pub fn run() -> i32 {
    super::init_node("latency_probe");
    let read = || -> Result<(f64, f64, f64, f64, String), crate::Error> {
        Ok((
            params::f64_in(&RosParams, "~rate_hz", 1000.0, 1.0, 10_000.0)?,
            params::f64_in(&RosParams, "~duration_s", 10.0, 0.1, 3600.0)?,
            params::f64_in(&RosParams, "~warmup_s", 1.0, 0.1, 60.0)?,
            params::f64_in(&RosParams, "~step_m", 1e-6, 1e-9, 1e-3)?,
            params::string(&RosParams, "~frame_id", "leader_base")?,
        ))
    };
    let (rate_hz, duration_s, warmup_s, step_m, frame) = match read() {
        Ok(p) => p,
        Err(e) => {
            rosrust::ros_fatal!("latency_probe refuses to start: {e}");
            return 2;
        }
    };
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        reason = "bounded parameters"
    )]
    let (n, warmup_n, period_ns) = (
        (duration_s * rate_hz) as usize,
        (warmup_s * rate_hz) as usize,
        (1e9 / rate_hz).round() as u64,
    );
    let clock = Monotonic::start();
    // Publication time of ramp step k (ns + 1; 0 = not yet sent), and the reference's x at rest.
    let sent: Arc<Vec<AtomicU64>> = Arc::new((0..=n).map(|_| AtomicU64::new(0)).collect());
    // The header stamp (ROS time, ns) of ramp step k, to split the latency below.
    let sent_stamp: Arc<Vec<AtomicU64>> = Arc::new((0..=n).map(|_| AtomicU64::new(0)).collect());
    let base_x = Arc::new(AtomicU64::new(f64::NAN.to_bits()));
    let covered = Arc::new(AtomicU64::new(0));
    // Leader message → reference; reference stamp → arrival here (the commander's outbound
    // transport); leader messages stamped before the reference was but missing from it.
    let latency = Arc::new(std::sync::Mutex::new((
        Histogram::new(100_000),
        LoopStats::new(period_ns),
        Histogram::new(100_000),
        [0_u64; 4],
    )));
    let ramp_started = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let publisher = match rosrust::publish::<PoseStamped>("leader/pose", 1000) {
        Ok(p) => p,
        Err(e) => {
            rosrust::ros_fatal!("latency_probe cannot advertise: {e}");
            return 1;
        }
    };
    let subscriber = {
        let (sent, sent_stamp, base_x, covered, latency, ramp_started) = (
            Arc::clone(&sent),
            Arc::clone(&sent_stamp),
            Arc::clone(&base_x),
            Arc::clone(&covered),
            Arc::clone(&latency),
            Arc::clone(&ramp_started),
        );
        rosrust::subscribe("follower/reference", 1000, move |m: PoseStamped| {
            let now = clock.ns();
            let now_ros_ns = now_stamp().as_nanos();
            let Ok(mut guard) = latency.lock() else {
                return;
            };
            let (hist, stats, outbound, missing) = &mut *guard;
            stats.tick(now);
            let x = m.pose.position.x;
            if !ramp_started.load(Ordering::Acquire) {
                base_x.store(x.to_bits(), Ordering::Release);
                return;
            }
            let base = f64::from_bits(base_x.load(Ordering::Acquire));
            #[allow(
                clippy::cast_possible_truncation,
                clippy::cast_sign_loss,
                reason = "non-negative, below n"
            )]
            let k = (((x - base) / step_m).round().max(0.0) as usize).min(n);
            let done = usize::try_from(covered.load(Ordering::Relaxed)).unwrap_or(0);
            for j in (done + 1)..=k {
                let t = sent[j].load(Ordering::Acquire);
                if t > 0 {
                    hist.record(now.saturating_sub(t - 1));
                }
            }
            if k > done {
                covered.store(k as u64, Ordering::Relaxed);
                let stamp_ns =
                    u64::from(m.header.stamp.sec) * 1_000_000_000 + u64::from(m.header.stamp.nsec);
                outbound.record(now_ros_ns.saturating_sub(stamp_ns));
                let mut later = 0;
                while k + later < n && {
                    let t = sent_stamp[k + later + 1].load(Ordering::Acquire);
                    t > 0 && t <= stamp_ns
                } {
                    later += 1;
                }
                missing[later.min(3)] += 1;
            }
        })
    };
    let Ok(subscriber) = subscriber else {
        rosrust::ros_fatal!("latency_probe cannot subscribe");
        return 1;
    };
    // Wait for the commander to connect.
    let wait_start = clock.ns();
    while publisher.subscriber_count() == 0 && clock.ns() - wait_start < 20_000_000_000 {
        std::thread::sleep(Duration::from_millis(10));
    }
    let mut pacer = Pacer::new(period_ns, clock.ns());
    let spin = Duration::from_micros(50);
    let rest = nalgebra::Isometry3::identity();
    for _ in 0..warmup_n {
        sleep_until(clock.instant(pacer.deadline_ns()), spin);
        let _ = publisher.send(pose_stamped(&rest, &frame, now_stamp()));
        pacer.advance(clock.ns());
    }
    // The ramp follows the rest without a pause: a gap longer than the commander's stale
    // limit makes it hold and re-anchor on the first ramp message, whose step then
    // never reaches the reference, and every reference would lag the ramp by one message (the
    // "one-period hold" this probe once reported). Rest references still arriving map to step 0.
    ramp_started.store(true, Ordering::Release);
    for k in 1..=n {
        if !rosrust::is_ok() {
            break;
        }
        sleep_until(clock.instant(pacer.deadline_ns()), spin);
        #[allow(clippy::cast_precision_loss, reason = "k below 2^53")]
        let pose = nalgebra::Isometry3::translation(k as f64 * step_m, 0.0, 0.0);
        let stamp = now_stamp();
        let msg = pose_stamped(&pose, &frame, stamp);
        sent_stamp[k].store(stamp.as_nanos(), Ordering::Release);
        sent[k].store(clock.ns() + 1, Ordering::Release);
        let _ = publisher.send(msg);
        pacer.advance(clock.ns());
    }
    std::thread::sleep(Duration::from_millis(200));
    drop(subscriber);
    let Ok(guard) = latency.lock() else { return 1 };
    let (hist, stats, outbound, missing) = &*guard;
    let us = |ns: Option<u64>| {
        #[allow(clippy::cast_precision_loss, reason = "display")]
        ns.map_or_else(|| "-".to_owned(), |v| format!("{:.1}", v as f64 / 1e3))
    };
    rosrust::ros_info!(
        "latency_probe: {} of {} leader messages matched; leader message to reference p50 {} us, p99 {} us, max {} us; \
         references arrived at {:.2} Hz, interval p50 {} us, p99 {} us; {} sender overruns; \
         reference stamp to arrival p50 {} us, p99 {} us; leader messages stamped before the reference \
         but not in it: 0 in {}, 1 in {}, 2 in {}, more in {} references",
        hist.count(),
        n,
        us(hist.quantile_ns(0.5)),
        us(hist.quantile_ns(0.99)),
        us(Some(hist.max_ns())),
        stats.rate_hz().unwrap_or(0.0),
        us(stats.intervals().quantile_ns(0.5)),
        us(stats.intervals().quantile_ns(0.99)),
        pacer.overruns(),
        us(outbound.quantile_ns(0.5)),
        us(outbound.quantile_ns(0.99)),
        missing[0],
        missing[1],
        missing[2],
        missing[3]
    );
    i32::from(hist.count() == 0)
}
