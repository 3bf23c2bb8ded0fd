//! What the loop adds to the controller step: criterion medians, then p50/p99 of per-cycle
//! timings on a 4 kHz haptic-like path (ew-query's `shapes::haptic_path`: 1 mm steps that keep
//! crossing the surface of ew-query's 10,092-triangle blob, queried through its surface grid).
//!
//! `cargo bench -p teleop-runtime --bench loop_overhead -- --warm-up-time 1 --measurement-time 3`
//!
//! Both rows time the same work on the same samples: the controller's `step` plus its idle-time
//! `prepare_next`, alone or inside [`TeleopLoop::step`] with the in-memory fakes and the real
//! monotonic clock (reading the ports, the stale limit, the supervisor's box and orientation
//! checks, sending, the timing statistics). The difference is the loop's overhead (target: at
//! most 1 µs at p99).
#![allow(
    clippy::print_stdout,
    reason = "the percentile table is this bench's output"
)]

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use teleop_runtime::fakes::{FakeFollower, FakeLeader};
use teleop_runtime::modal_controller::ew_query::{
    Acceleration, ErgonomicWorkspace, RotationalWorkspace, shapes,
};
use teleop_runtime::modal_controller::nalgebra::{Isometry3, Point3, UnitQuaternion};
use teleop_runtime::modal_controller::{
    Controller, ControllerKind, LeaderSample, MultimodalController, MultimodalSettings, Workspaces,
};
use teleop_runtime::{
    Arming, FixedPlacement, LoopSettings, MonotonicClock, OrientationLimit, Phase, Ports,
    SafetyBox, TeleopLoop,
};

const DT_S: f64 = 2.5e-4;
const STEPS: usize = 100_000;
const ROUNDS: usize = 5;

type Loop<'a> =
    TeleopLoop<&'a ErgonomicWorkspace, FakeLeader, FakeFollower, FixedPlacement, MonotonicClock>;

fn workspace() -> ErgonomicWorkspace {
    let (v, t) = shapes::blob(&shapes::BlobSettings::default());
    ErgonomicWorkspace::from_mesh_with(v, t, Acceleration::BvhAndSurfaceGrid).expect("valid blob")
}

fn samples(ew: &ErgonomicWorkspace) -> Vec<LeaderSample> {
    let (points, _) = shapes::haptic_path(ew, 7, STEPS, 0.001, 0.03);
    points
        .into_iter()
        .enumerate()
        .map(|(k, p)| {
            #[allow(clippy::cast_precision_loss, reason = "k < 2^53")]
            let t = k as f64 * DT_S;
            let r = UnitQuaternion::from_euler_angles(
                0.2 * (0.5 * t).sin(),
                0.1 * t.cos(),
                0.4 * (0.8 * t).sin(),
            );
            LeaderSample::new(t, p, r)
        })
        .collect()
}

fn start() -> Isometry3<f64> {
    Isometry3::translation(0.6, 0.0, 0.5)
}

fn controller() -> MultimodalController {
    MultimodalController::new(MultimodalSettings::default(), &start()).expect("valid")
}

/// A loop at 4 kHz, armed and running, whose supervisor checks but never trips.
fn running_loop<'a>(ew: &'a ErgonomicWorkspace, first: &LeaderSample) -> Loop<'a> {
    let mut settings = LoopSettings::new(ControllerKind::Proposed);
    settings.rate_hz = 4000.0;
    settings.arming = Arming::Explicit;
    settings.safety_box = SafetyBox::new(
        Point3::new(-100.0, -100.0, -100.0),
        Point3::new(100.0, 100.0, 100.0),
    );
    settings.orientation_limit = Some(OrientationLimit {
        nominal: None,
        max_angle_rad: std::f64::consts::PI,
    });
    let ports = Ports {
        leader: FakeLeader::new(),
        follower: FakeFollower::at(start()),
        body: FixedPlacement(Isometry3::identity()),
        clock: MonotonicClock::start(),
    };
    let mut lp = TeleopLoop::new(settings, ew, ports).expect("valid settings");
    lp.arm();
    for k in 0..3 {
        let mut s = *first;
        s.timestamp_s -= f64::from(3 - k) * DT_S;
        lp.ports_mut().leader.sample = Some(s);
        lp.step();
    }
    assert_eq!(lp.phase(), Phase::Running);
    lp
}

fn nanos(start: Instant) -> u64 {
    u64::try_from(start.elapsed().as_nanos()).unwrap_or(u64::MAX)
}

fn time_controller(ew: &ErgonomicWorkspace, samples: &[LeaderSample]) -> Vec<u64> {
    let mut c = controller();
    let ws = Workspaces {
        translational: ew,
        device_from_shoulder: Isometry3::identity(),
        rotational: RotationalWorkspace::default(),
    };
    samples
        .iter()
        .map(|s| {
            let t = Instant::now();
            black_box(c.step(s, &ws, DT_S));
            c.prepare_next(&ws);
            nanos(t)
        })
        .collect()
}

fn time_loop(ew: &ErgonomicWorkspace, samples: &[LeaderSample]) -> Vec<u64> {
    let mut lp = running_loop(ew, &samples[0]);
    let out = samples
        .iter()
        .map(|s| {
            lp.ports_mut().leader.sample = Some(*s);
            let t = Instant::now();
            black_box(lp.step());
            nanos(t)
        })
        .collect();
    assert!(lp.ports().follower.references_sent > 0);
    out
}

fn percentiles(mut ns: Vec<u64>) -> [u64; 3] {
    ns.sort_unstable();
    let at = |q: f64| {
        #[allow(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            clippy::cast_precision_loss,
            reason = "index"
        )]
        let i = ((ns.len() - 1) as f64 * q).round() as usize;
        ns[i]
    };
    [at(0.5), at(0.99), at(0.999)]
}

fn median(mut v: Vec<u64>) -> u64 {
    v.sort_unstable();
    v[v.len() / 2]
}

fn bench(c: &mut Criterion) {
    let ew = workspace();
    let samples = samples(&ew);
    let mut group = c.benchmark_group("cycle");
    group.bench_function("controller step + prepare_next", |b| {
        let mut ctl = controller();
        let ws = Workspaces {
            translational: &ew,
            device_from_shoulder: Isometry3::identity(),
            rotational: RotationalWorkspace::default(),
        };
        let mut k = 0;
        b.iter(|| {
            let s = &samples[k % samples.len()];
            k += 1;
            black_box(ctl.step(s, &ws, DT_S));
            ctl.prepare_next(&ws);
        });
    });
    group.bench_function("TeleopLoop::step (fakes, monotonic clock)", |b| {
        let mut lp = running_loop(&ew, &samples[0]);
        let mut k = 0;
        b.iter(|| {
            lp.ports_mut().leader.sample = Some(samples[k % samples.len()]);
            k += 1;
            black_box(lp.step());
        });
    });
    group.finish();

    // Interleaved rounds: a change of machine load hits both rows alike; each percentile is
    // the median over rounds.
    let mut rows: [Vec<[u64; 3]>; 2] = [Vec::new(), Vec::new()];
    for _ in 0..ROUNDS {
        rows[0].push(percentiles(time_controller(&ew, &samples)));
        rows[1].push(percentiles(time_loop(&ew, &samples)));
    }
    let summary: Vec<[u64; 3]> = rows
        .iter()
        .map(|r| [0, 1, 2].map(|i| median(r.iter().map(|p| p[i]).collect())))
        .collect();
    println!(
        "\n{STEPS} cycles at 4 kHz on the haptic-like path, 10,092-triangle blob with surface grid, median of {ROUNDS} rounds (ns):"
    );
    println!("{:<52} {:>7} {:>7} {:>7}", "", "p50", "p99", "p99.9");
    for (name, p) in [
        "controller step + prepare_next",
        "TeleopLoop::step (fakes, monotonic clock)",
    ]
    .iter()
    .zip(&summary)
    {
        println!("{name:<52} {:>7} {:>7} {:>7}", p[0], p[1], p[2]);
    }
    #[allow(clippy::cast_possible_wrap, reason = "ns below 2^63")]
    let added = [0, 1, 2].map(|i| summary[1][i] as i64 - summary[0][i] as i64);
    println!(
        "{:<52} {:>7} {:>7} {:>7}",
        "loop overhead (difference)", added[0], added[1], added[2]
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
