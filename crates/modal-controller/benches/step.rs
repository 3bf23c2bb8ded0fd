//! One controller step including the EW query: criterion medians, then p50/p99 from
//! per-step timings of a 4 kHz trajectory that keeps crossing the EW boundary.
//!
//! `cargo bench -p modal-controller --bench step -- --warm-up-time 1 --measurement-time 3`
#![allow(
    clippy::print_stdout,
    reason = "the percentile table is this bench's output"
)]

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use modal_controller::ew_query::{ErgonomicWorkspace, QueryCache, RotationalWorkspace, shapes};
use modal_controller::haptics::PassivitySettings;
use modal_controller::nalgebra::{Isometry3, Point3, UnitQuaternion};
use modal_controller::{
    BaselineSettings, Controller, ConventionalController, LeaderSample, MultimodalController,
    MultimodalSettings, Workspaces,
};

const DT_S: f64 = 2.5e-4;
const STEPS: usize = 400_000;

/// A hand sweeping through and around the default blob EW (10,092 triangles), rotating in and
/// out of the ±15° box: both channels keep switching modes.
fn trajectory() -> Vec<LeaderSample> {
    (0..STEPS)
        .map(|k| {
            #[allow(clippy::cast_precision_loss, reason = "k < 2^53")]
            let t = k as f64 * DT_S;
            let p = Point3::new(
                0.15 + 0.17 * (1.3 * t).sin(),
                0.30 + 0.15 * (0.9 * t).cos(),
                -0.10 + 0.17 * (0.7 * t).sin(),
            );
            let r = UnitQuaternion::from_euler_angles(
                0.2 * (0.5 * t).sin(),
                0.1 * t.cos(),
                0.4 * (0.8 * t).sin(),
            );
            LeaderSample::new(t, p, r)
        })
        .collect()
}

fn percentiles(mut ns: Vec<u64>) -> (u64, u64, u64, u64) {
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
    (at(0.5), at(0.99), at(0.999), ns[ns.len() - 1])
}

fn time_each(samples: &[LeaderSample], mut step: impl FnMut(&LeaderSample)) -> Vec<u64> {
    let mut out = Vec::with_capacity(samples.len());
    for s in samples {
        let start = Instant::now();
        step(s);
        #[allow(
            clippy::cast_possible_truncation,
            reason = "a step is far shorter than 584 years"
        )]
        out.push(start.elapsed().as_nanos() as u64);
    }
    out
}

fn percentile_report(ew: &ErgonomicWorkspace, samples: &[LeaderSample]) {
    let ws = Workspaces {
        translational: ew,
        device_from_shoulder: Isometry3::identity(),
        rotational: RotationalWorkspace::default(),
    };
    let timer = time_each(samples, |s| {
        black_box(s);
    });
    let mut rows = Vec::new();
    rows.push(("timer overhead (empty body)", percentiles(timer)));
    let mut cache = QueryCache::new();
    rows.push((
        "ew-query query_placed_cached alone",
        percentiles(time_each(samples, |s| {
            black_box(ew.query_placed_cached(
                &ws.device_from_shoulder,
                &s.position_in_device_m,
                &mut cache,
            ));
        })),
    ));
    let configs = [
        (
            "multimodal, defaults (SO(3), limits, slew)",
            MultimodalSettings::default(),
        ),
        (
            "multimodal, thesis preset (Euler, no limits)",
            MultimodalSettings::thesis(),
        ),
        (
            "multimodal, defaults + passivity + damping + hysteresis",
            MultimodalSettings {
                guidance: modal_controller::haptics::GuidanceSettings {
                    damping_n_s_per_m: 5.0,
                    passivity: Some(PassivitySettings::default()),
                    ..Default::default()
                },
                boundary: modal_controller::Boundary::Hysteresis {
                    band_m: 0.003,
                    band_rad: 0.0175,
                },
                ..MultimodalSettings::default()
            },
        ),
    ];
    for (name, settings) in configs {
        let mut c =
            MultimodalController::new(settings, &Isometry3::identity()).expect("valid settings");
        let mut velocity_steps = 0usize;
        let ns = time_each(samples, |s| {
            let cmd = c.step(s, &ws, DT_S);
            velocity_steps += usize::from(cmd.translation_mode == modal_controller::Mode::Velocity);
            black_box(cmd);
        });
        #[allow(clippy::cast_precision_loss, reason = "counts")]
        let share = velocity_steps as f64 / samples.len() as f64;
        println!(
            "  ({name}: {:.0} % of steps in translational velocity mode)",
            100.0 * share
        );
        rows.push((name, percentiles(ns)));
    }
    let mut conventional =
        ConventionalController::new(BaselineSettings::default(), &Isometry3::identity())
            .expect("valid");
    rows.push((
        "conventional (reports the EW query too)",
        percentiles(time_each(samples, |s| {
            black_box(conventional.step(s, &ws, DT_S));
        })),
    ));
    println!(
        "per-step timings over {} steps at a simulated 4 kHz (ns, timer overhead included):",
        samples.len()
    );
    println!(
        "{:<58} {:>7} {:>7} {:>7} {:>7}",
        "", "p50", "p99", "p99.9", "max"
    );
    for (name, (p50, p99, p999, max)) in rows {
        println!("{name:<58} {p50:>7} {p99:>7} {p999:>7} {max:>7}");
    }
}

fn step(c: &mut Criterion) {
    let (vertices, triangles) = shapes::blob(&shapes::BlobSettings::default());
    let ew = ErgonomicWorkspace::from_mesh(vertices, triangles).expect("valid mesh");
    let samples = trajectory();
    percentile_report(&ew, &samples);

    let ws = Workspaces {
        translational: &ew,
        device_from_shoulder: Isometry3::identity(),
        rotational: RotationalWorkspace::default(),
    };
    let mut controller =
        MultimodalController::new(MultimodalSettings::default(), &Isometry3::identity())
            .expect("valid settings");
    let mut k = 0usize;
    c.bench_function("modal_controller_step_defaults", |b| {
        b.iter(|| {
            k = (k + 1) % samples.len();
            if k == 0 {
                let _ = controller.reset(&Isometry3::identity());
            }
            black_box(controller.step(black_box(&samples[k]), &ws, DT_S))
        });
    });
}

criterion_group!(benches, step);
criterion_main!(benches);
