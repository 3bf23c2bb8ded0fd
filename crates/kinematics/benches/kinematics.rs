//! Speed of the follower's inner loop: FK + Jacobian of the iiwa 14 (against the `k` crate in the
//! same run), one warm differential-IK QP step, one follower tracking step, and full positional
//! IK solves on the iiwa and the Sawyer.
//!
//! Run: `cargo bench -p kinematics --bench kinematics -- --warm-up-time 1 --measurement-time 3`.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use kinematics::nalgebra::{Matrix6xX, Vector3};
use kinematics::{
    DiffIkSettings, DifferentialIk, FollowerTracker, PositionIk, PositionIkSettings,
    TrackerSettings, Twist, robots,
};

const Q: [f64; 7] = [0.3, 0.6, -0.4, -1.2, 0.5, 0.9, -0.2];

fn fk_and_jacobian(c: &mut Criterion) {
    let chain = robots::iiwa14().expect("shipped iiwa model");
    let mut group = c.benchmark_group("iiwa14_fk_jacobian");
    group.throughput(Throughput::Elements(1));
    let mut jacobian = Matrix6xX::zeros(7);
    group.bench_function("kinematics", |b| {
        b.iter(|| {
            let tip = chain
                .tip_pose_and_jacobian(black_box(&Q), &mut jacobian)
                .expect("valid positions");
            black_box((tip, &jacobian));
        });
    });
    group.bench_function("kinematics_fk_only", |b| {
        b.iter(|| black_box(chain.tip_pose(black_box(&Q)).expect("valid positions")));
    });
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/iiwa14.urdf");
    let reference = k::SerialChain::new_unchecked(
        k::Chain::<f64>::from_urdf_file(path).expect("k reads the shipped iiwa model"),
    );
    group.bench_function("k_crate", |b| {
        b.iter(|| {
            reference
                .set_joint_positions(black_box(&Q))
                .expect("within limits");
            let tip = reference.end_transform();
            let jacobian = k::jacobian(&reference);
            black_box((tip, jacobian));
        });
    });
    group.finish();
}

fn qp_step(c: &mut Criterion) {
    let chain = robots::iiwa14().expect("shipped iiwa model");
    let mut ik = DifferentialIk::new(chain, &DiffIkSettings::default()).expect("valid settings");
    let twist = Twist {
        linear_m_per_s: Vector3::new(0.05, -0.02, 0.03),
        angular_rad_per_s: Vector3::new(0.0, 0.1, -0.05),
    };
    let velocities = [0.01; 7];
    let mut group = c.benchmark_group("iiwa14_qp");
    group.throughput(Throughput::Elements(1));
    group.bench_function("warm_differential_ik_step", |b| {
        b.iter(|| {
            black_box(
                ik.step(black_box(&Q), &velocities, &twist, 0.001)
                    .expect("feasible"),
            )
        });
    });
    let mut tracker = FollowerTracker::new(
        robots::iiwa14().expect("model"),
        TrackerSettings::default(),
        &Q,
    )
    .expect("valid start");
    let centre = tracker.tip_pose();
    let mut k = 0u32;
    group.bench_function("tracker_step_1khz", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let phase = f64::from(k % 2000) * std::f64::consts::PI / 1000.0;
            let mut reference = centre;
            reference.translation.vector +=
                Vector3::new(0.02 * phase.cos(), 0.02 * phase.sin(), 0.0);
            black_box(tracker.track(&reference, 0.001).expect("tracks"))
        });
    });
    group.finish();
}

fn positional_ik(c: &mut Criterion) {
    let mut group = c.benchmark_group("positional_ik");
    group.throughput(Throughput::Elements(1));
    for (name, chain, truth, seed) in [
        (
            "iiwa14",
            robots::iiwa14().expect("model"),
            Q,
            [0.0, 0.3, 0.0, -1.0, 0.0, 0.5, 0.0],
        ),
        (
            "sawyer",
            robots::sawyer().expect("model"),
            [0.2, -0.6, 0.3, 1.2, -0.3, 0.8, 0.4],
            [0.7, 0.4, -1.7, 1.4, -1.1, -1.6, -0.4],
        ),
    ] {
        let target = chain.tip_pose(&truth).expect("valid positions");
        let mut ik = PositionIk::new(chain, PositionIkSettings::default()).expect("valid settings");
        group.bench_function(name, |b| {
            b.iter(|| black_box(ik.solve(black_box(&target), &seed).expect("reachable")));
        });
    }
    group.finish();
}

criterion_group!(benches, fk_and_jacobian, qp_step, positional_ik);
criterion_main!(benches);
