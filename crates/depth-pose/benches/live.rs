//! Frames per second from keypoints plus a 640 × 480 depth image to RULA, on one core.
//!
//! `cargo bench -p depth-pose --bench live -- --warm-up-time 1 --measurement-time 3`

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use depth_pose::nalgebra::Point2;
use depth_pose::synthetic::{Operator, RenderSettings, Scene};
use depth_pose::{
    DeprojectionVariant, DepthImage, DistortionModel, Frame, HandleRotation, LiveRula, LiveSettings,
};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let scene = Scene::d435_oblique(1.0, 25.0);
    let mut operator = Operator::default();
    operator.right.flexion_deg = 35.0;
    operator.right.elbow_bend_deg = 95.0;
    let frame = scene
        .render(&operator, &RenderSettings::default(), 7)
        .expect("valid render settings");
    let handle = Some(HandleRotation {
        yaw_deg: 3.0,
        roll_deg: -8.0,
    });

    let mut group = c.benchmark_group("depth_pose");
    group.throughput(Throughput::Elements(1));
    for (name, filter) in [
        ("process_640x480_filtered", true),
        ("process_640x480_unfiltered", false),
    ] {
        let settings = LiveSettings {
            filter: if filter {
                scene.settings().filter
            } else {
                None
            },
            ..scene.settings()
        };
        let mut live = LiveRula::new(scene.intrinsics, settings).expect("valid settings");
        let mut t = 0.0;
        group.bench_function(name, |b| {
            b.iter(|| {
                t += 1.0 / 30.0;
                let result = live.process(&Frame {
                    time_s: t,
                    keypoints: Some(black_box(&frame.keypoints)),
                    depth: frame.depth.view(),
                    handle,
                });
                black_box(result.right.arm_rula.known().map(|r| r.score))
            });
        });
    }
    let png = frame.depth.to_png_bytes().expect("encodable");
    group.bench_function("decode_png16_640x480", |b| {
        b.iter(|| DepthImage::from_png_bytes(black_box(&png), 0.001).map(|d| d.width()));
    });
    let z16 = frame.depth.to_z16_bytes();
    group.bench_function("decode_z16_640x480", |b| {
        b.iter(|| DepthImage::from_z16_bytes(640, 480, black_box(&z16), 0.001).map(|d| d.width()));
    });
    let mut distorted = scene.intrinsics;
    distorted.model = DistortionModel::InverseBrownConrady;
    distorted.coeffs = [0.12, -0.21, 0.0012, -0.0008, 0.09];
    for (name, variant) in [
        ("deproject_iterative", DeprojectionVariant::Iterative),
        ("deproject_closed_form", DeprojectionVariant::ClosedForm),
    ] {
        group.bench_function(name, |b| {
            b.iter(|| distorted.deproject(black_box(Point2::new(100.0, 80.0)), 1.0, variant));
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
