//! One controller step including the EW query.

use criterion::{Criterion, criterion_group, criterion_main};
use modal_controller::ew_query::{ErgonomicWorkspace, RotationalWorkspace, shapes};
use modal_controller::nalgebra::{Isometry3, Point3, UnitQuaternion};
use modal_controller::{
    Controller, LeaderSample, MultimodalController, MultimodalSettings, Workspaces,
};
use std::hint::black_box;

fn step(c: &mut Criterion) {
    let (vertices, triangles) = shapes::blob(&shapes::BlobSettings::default());
    let ew = ErgonomicWorkspace::from_mesh(vertices, triangles).expect("valid mesh");
    let workspaces = Workspaces {
        translational: &ew,
        device_from_shoulder: Isometry3::identity(),
        rotational: RotationalWorkspace::default(),
    };
    let mut controller =
        MultimodalController::new(MultimodalSettings::default(), &Isometry3::identity())
            .expect("valid settings");
    let mut k = 0u64;
    c.bench_function("modal_controller_step", |b| {
        b.iter(|| {
            k += 1;
            #[allow(clippy::cast_precision_loss, reason = "bench counter")]
            let t = k as f64 * 2.5e-4;
            let p = Point3::new(
                0.3 * (t * 0.7).sin(),
                0.3 * (t * 0.5).cos(),
                0.1 * (t * 0.3).sin(),
            );
            let sample = LeaderSample::new(
                t,
                p,
                UnitQuaternion::from_euler_angles(0.0, 0.0, 0.4 * (t * 0.2).sin()),
            );
            black_box(controller.step(black_box(&sample), &workspaces, 2.5e-4))
        });
    });
}

criterion_group!(benches, step);
criterion_main!(benches);
