//! Postures scored per second for each method (target: 20 million REBA scores per second on one core).
//!
//! Run: `cargo bench -p rula-core --bench scoring`.

#![allow(missing_docs, reason = "criterion macros generate undocumented items")]

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rula_core::arm::{ArmPosture, ArmRulaSettings, score_arm};
use rula_core::nalgebra::Point3;
use rula_core::reba::profile::{MeasuredPosture, RebaProfile, TaskInputs};
use rula_core::reba::{RebaPosture, RebaSettings, score_reba};
use rula_core::rula::{RulaPosture, RulaSettings, score_rula};

const N: usize = 1024;

/// Deterministic spread of postures over the whole range (a small LCG, no RNG dependency).
fn spread(i: usize, lo: f64, hi: f64) -> f64 {
    let x = (i as u64)
        .wrapping_mul(6_364_136_223_846_793_005)
        .wrapping_add(1_442_695_040_888_963_407);
    lo + (hi - lo) * ((x >> 11) as f64 / (1u64 << 53) as f64)
}

fn reba_postures() -> Vec<RebaPosture> {
    (0..N)
        .map(|i| {
            let mut p = RebaPosture::neutral();
            p.neck.flexion_deg = spread(i, -30.0, 60.0);
            p.trunk.flexion_deg = spread(i + 1, -30.0, 90.0);
            p.legs.knee_flexion_deg = spread(i + 2, 0.0, 90.0);
            p.right.upper_arm_flexion_deg = spread(i + 3, -40.0, 150.0);
            p.left.elbow_flexion_deg = spread(i + 4, 0.0, 150.0);
            p.right.wrist_flexion_deg = spread(i + 5, -40.0, 40.0);
            p.load.load_kg = spread(i + 6, 0.0, 15.0);
            p
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("score");
    group.throughput(Throughput::Elements(N as u64));

    let reba = reba_postures();
    let settings = RebaSettings::default();
    group.bench_function("reba", |b| {
        b.iter(|| {
            let mut sum = 0u32;
            for p in &reba {
                sum += u32::from(score_reba(black_box(p), &settings).map_or(0, |s| s.score));
            }
            sum
        });
    });

    let measured: Vec<MeasuredPosture> = (0..N)
        .map(|i| {
            let mut m = MeasuredPosture::neutral();
            m.trunk_flexion_deg = spread(i, -10.0, 80.0);
            m.trunk_twist_deg = spread(i + 1, -10.0, 10.0);
            m.right_arm.shoulder_flexion_deg = spread(i + 2, -30.0, 120.0);
            m.left_knee_flexion_deg = spread(i + 3, 0.0, 80.0);
            m
        })
        .collect();
    let profile = RebaProfile::imu_thesis();
    let task = TaskInputs::default();
    group.bench_function("reba_imu_profile", |b| {
        b.iter(|| {
            let mut sum = 0u32;
            for m in &measured {
                sum += u32::from(profile.score(black_box(m), &task).map_or(0, |s| s.score));
            }
            sum
        });
    });

    let rula: Vec<RulaPosture> = (0..N)
        .map(|i| {
            let mut p = RulaPosture::neutral();
            p.upper_arm.flexion_deg = spread(i, -40.0, 150.0);
            p.lower_arm.flexion_deg = spread(i + 1, 0.0, 150.0);
            p.neck.flexion_deg = spread(i + 2, -10.0, 40.0);
            p.trunk.flexion_deg = spread(i + 3, 0.0, 80.0);
            p
        })
        .collect();
    let rula_settings = RulaSettings::default();
    group.bench_function("rula", |b| {
        b.iter(|| {
            let mut sum = 0u32;
            for p in &rula {
                sum += u32::from(score_rula(black_box(p), &rula_settings).map_or(0, |s| s.score));
            }
            sum
        });
    });

    let arms: Vec<ArmPosture> = (0..N)
        .filter_map(|i| {
            let e = Point3::new(
                spread(i, -0.1, 0.2),
                spread(i + 1, -0.1, 0.25),
                -spread(i + 2, 0.1, 0.3),
            );
            let w = e + nalgebra_offset(i);
            ArmPosture::try_new(e, w, spread(i + 3, -20.0, 20.0), spread(i + 4, -20.0, 20.0)).ok()
        })
        .collect();
    let arm_settings = ArmRulaSettings::default();
    group.throughput(Throughput::Elements(arms.len() as u64));
    group.bench_function("arm_only_rula", |b| {
        b.iter(|| {
            let mut sum = 0u32;
            for p in &arms {
                sum += u32::from(score_arm(black_box(p), &arm_settings).score);
            }
            sum
        });
    });
    group.finish();
}

fn nalgebra_offset(i: usize) -> rula_core::nalgebra::Vector3<f64> {
    rula_core::nalgebra::Vector3::new(
        spread(i + 5, -0.1, 0.1),
        spread(i + 6, 0.1, 0.28),
        spread(i + 7, -0.1, 0.1),
    )
}

criterion_group!(benches, bench);
criterion_main!(benches);
