//! Per-cycle cost of the follower models: one `Follower::track` call on a moving reference
//! (a 0.1 m/s line with a 0.5 rad/s yaw, what the thesis task asks of the follower), the iiwa 14
//! through `kinematics::FollowerTracker` next to the first-order lag model.
//!
//! `cargo bench -p teleop-sim --bench follower -- --warm-up-time 1 --measurement-time 3`

#![allow(
    missing_docs,
    reason = "criterion's macros generate undocumented items"
)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use teleop_sim::follower::{Follower, FollowerModel, FollowerSettings};
use teleop_sim::nalgebra::{Isometry3, UnitQuaternion, Vector3};

fn reference(k: usize) -> Isometry3<f64> {
    // A back-and-forth path so the benchmark can run for any number of cycles within reach.
    let t = (k % 4000) as f64 * 1e-3;
    let s = if t < 2.0 { t } else { 4.0 - t };
    Isometry3::from_parts(
        Vector3::new(0.0, 0.1 * s, 0.0).into(),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -0.5 * s),
    )
}

fn follower_cycle(c: &mut Criterion) {
    let mut group = c.benchmark_group("follower_cycle");
    for model in [FollowerModel::Iiwa14, FollowerModel::Kinematic] {
        let settings = FollowerSettings {
            model,
            ..FollowerSettings::default()
        };
        let mut follower = Follower::new(&settings).expect("default settings are valid");
        let mut k = 0usize;
        group.bench_function(model.as_str(), |b| {
            b.iter(|| {
                k += 1;
                black_box(follower.track(&reference(k), 1e-3))
            });
        });
    }
    group.finish();
}

criterion_group!(benches, follower_cycle);
criterion_main!(benches);
