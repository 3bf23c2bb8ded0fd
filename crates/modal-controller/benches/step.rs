//! One controller step including the EW query: criterion medians, then p50/p99 from
//! per-step timings of a 4 kHz trajectory that keeps crossing the EW boundary.
//!
//! `cargo bench -p modal-controller --bench step -- --warm-up-time 1 --measurement-time 3`
//!
//! The EW is ew-query's 10,092-triangle blob, or the EW file named by `EW_QUERY_BENCH_MESH`
//! (for instance the default EW: `ew-builder build --out DIR --no-preview`, then
//! `EW_QUERY_BENCH_MESH=DIR/ew.json`). The trajectory is scaled to the EW's bounding box: on a
//! thin shell like the default EW it spends most steps far outside, where no spring would let a
//! hand stay. The last two rows use ew-query's haptic-like path instead (1 mm steps, steered back
//! within 3 cm of the surface, `shapes::haptic_path`), the workload of ew-query's own bench.
#![allow(
    clippy::print_stdout,
    reason = "the percentile table is this bench's output"
)]

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use modal_controller::ew_query::{
    Acceleration, ErgonomicWorkspace, EwFile, QueryCache, RotationalWorkspace, shapes,
};
use modal_controller::haptics::PassivitySettings;
use modal_controller::nalgebra::{Isometry3, Point3, UnitQuaternion};
use modal_controller::{
    BaselineSettings, Controller, ConventionalController, LeaderSample, MultimodalController,
    MultimodalSettings, Workspaces,
};

const DT_S: f64 = 2.5e-4;
const STEPS: usize = 200_000;

/// A hand sweeping through and around the EW (a Lissajous figure over 85 % of its bounding
/// box; for the blob, the figure of the earlier measurements), rotating in and out of the ±15°
/// box: both channels keep switching modes.
/// The leader handle's slowly turning orientation at time `t`.
fn orientation(t: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(0.2 * (0.5 * t).sin(), 0.1 * t.cos(), 0.4 * (0.8 * t).sin())
}

fn trajectory(ew: &ErgonomicWorkspace) -> Vec<LeaderSample> {
    let (min, max) = ew.aabb();
    let centre = (min.coords + max.coords) * 0.5;
    let half = (max.coords - min.coords) * 0.5 * 0.85;
    (0..STEPS)
        .map(|k| {
            #[allow(clippy::cast_precision_loss, reason = "k < 2^53")]
            let t = k as f64 * DT_S;
            let p = Point3::new(
                centre.x + half.x * (1.3 * t).sin(),
                centre.y + half.y * (0.9 * t).cos(),
                centre.z + half.z * (0.7 * t).sin(),
            );
            LeaderSample::new(t, p, orientation(t))
        })
        .collect()
}

/// ew-query's haptic-like path (`shapes::haptic_path`: 1 mm steps, steered back within 3 cm of
/// the surface), with the same slowly turning orientation as [`trajectory`].
fn haptic_trajectory(ew: &ErgonomicWorkspace) -> Vec<LeaderSample> {
    let (points, _) = shapes::haptic_path(ew, 7, STEPS, 0.001, 0.03);
    points
        .into_iter()
        .enumerate()
        .map(|(k, p)| {
            #[allow(clippy::cast_precision_loss, reason = "k < 2^53")]
            let t = k as f64 * DT_S;
            LeaderSample::new(t, p, orientation(t))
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
    time_each_then_idle(samples, &mut (), |(), s| step(s), |()| {})
}

/// As [`time_each`] with some untimed work after each step (the idle part of a cycle).
fn time_each_then_idle<S>(
    samples: &[LeaderSample],
    state: &mut S,
    mut step: impl FnMut(&mut S, &LeaderSample),
    mut idle: impl FnMut(&mut S),
) -> Vec<u64> {
    let mut out = Vec::with_capacity(samples.len());
    for s in samples {
        let start = Instant::now();
        step(state, s);
        #[allow(
            clippy::cast_possible_truncation,
            reason = "a step is far shorter than 584 years"
        )]
        out.push(start.elapsed().as_nanos() as u64);
        idle(state);
    }
    out
}

/// The configurations timed, in the order of the table.
const ROWS: [&str; 13] = [
    "timer overhead (empty body)",
    "ew-query query_placed_cached alone (peer)",
    "multimodal, defaults (SO(3), limits, slew)",
    "multimodal, thesis preset (Euler, no limits)",
    "multimodal, defaults + passivity + damping + hysteresis",
    "conventional (reports the EW query too)",
    "multimodal, defaults, 12-triangle box EW (controller + its query)",
    "multimodal, defaults + EwQueryPolicy::SkipWhileProvablyInside",
    "multimodal, defaults, EW with ew-query's surface grid",
    "haptic-like path: ew-query alone, surface grid (peer)",
    "haptic-like path: multimodal, defaults, surface grid",
    "haptic-like path: as above, prepare_next in the idle time",
    "12-triangle box EW: ew-query alone (the controller-alone row's query)",
];

/// Rounds of the whole table; the configurations are interleaved within each round so that a
/// change of machine load hits all of them alike, and each percentile is the median over rounds.
const ROUNDS: usize = 5;

fn multimodal_settings(row: usize) -> MultimodalSettings {
    match row {
        2 => MultimodalSettings::default(),
        3 => MultimodalSettings::thesis(),
        _ => MultimodalSettings {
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
    }
}

fn time_row(
    row: usize,
    ew: &ErgonomicWorkspace,
    gridded: &ErgonomicWorkspace,
    ws: &Workspaces<'_>,
    samples: &[LeaderSample],
    haptic: &[LeaderSample],
) -> Vec<u64> {
    let gridded_ws = Workspaces {
        translational: gridded,
        ..*ws
    };
    match row {
        0 => time_each(samples, |s| {
            black_box(s);
        }),
        1 => time_query(ew, ws, samples),
        2..=4 => time_multimodal(multimodal_settings(row), ws, samples),
        5 => {
            let mut c =
                ConventionalController::new(BaselineSettings::default(), &Isometry3::identity())
                    .expect("valid");
            time_each(samples, |s| {
                black_box(c.step(s, ws, DT_S));
            })
        }
        7 => {
            let settings = MultimodalSettings {
                ew_query: modal_controller::EwQueryPolicy::SkipWhileProvablyInside,
                ..MultimodalSettings::default()
            };
            time_multimodal(settings, ws, samples)
        }
        8 => time_multimodal(MultimodalSettings::default(), &gridded_ws, samples),
        9 => time_query(gridded, ws, haptic),
        10 => time_multimodal(MultimodalSettings::default(), &gridded_ws, haptic),
        11 => {
            // The step alone is timed; the warm-up runs after it, where a real loop idles
            // until the next period.
            let mut c =
                MultimodalController::new(MultimodalSettings::default(), &Isometry3::identity())
                    .expect("valid");
            time_each_then_idle(
                haptic,
                &mut c,
                |c, s| {
                    black_box(c.step(s, &gridded_ws, DT_S));
                },
                |c| c.prepare_next(&gridded_ws),
            )
        }
        6 => {
            // A small EW, to isolate the controller's own cost: this row less the last one.
            let small = box_ew();
            let ws = Workspaces {
                translational: &small,
                ..*ws
            };
            time_multimodal(MultimodalSettings::default(), &ws, samples)
        }
        _ => {
            // The box EW's query alone: what the row above spends outside the controller.
            let small = box_ew();
            time_query(&small, ws, samples)
        }
    }
}

/// A 12-triangle box EW, 30 × 26 × 30 cm. Its query is not free: a point inside a box is about
/// as near to several faces, so the BVH tests most of its triangles (docs/BENCHMARKS.md).
fn box_ew() -> ErgonomicWorkspace {
    let (v, t) =
        shapes::axis_aligned_box(Point3::new(0.0, 0.17, -0.25), Point3::new(0.3, 0.43, 0.05));
    ErgonomicWorkspace::from_mesh(v, t).expect("valid box")
}

/// Times the EW query alone (the peer) over `samples`, placed as `ws` places the EW.
fn time_query(ew: &ErgonomicWorkspace, ws: &Workspaces<'_>, samples: &[LeaderSample]) -> Vec<u64> {
    let mut cache = QueryCache::new();
    time_each(samples, |s| {
        black_box(ew.query_placed_cached(
            &ws.device_from_shoulder,
            &s.position_in_device_m,
            &mut cache,
        ));
    })
}

/// Times every step of a fresh multimodal controller with `settings` over `samples`.
fn time_multimodal(
    settings: MultimodalSettings,
    ws: &Workspaces<'_>,
    samples: &[LeaderSample],
) -> Vec<u64> {
    let mut c = MultimodalController::new(settings, &Isometry3::identity()).expect("valid");
    time_each(samples, |s| {
        black_box(c.step(s, ws, DT_S));
    })
}

fn percentile_report(
    ew: &ErgonomicWorkspace,
    gridded: &ErgonomicWorkspace,
    samples: &[LeaderSample],
    haptic: &[LeaderSample],
) {
    let ws = Workspaces {
        translational: ew,
        device_from_shoulder: Isometry3::identity(),
        rotational: RotationalWorkspace::default(),
    };
    let mut c = MultimodalController::new(MultimodalSettings::default(), &Isometry3::identity())
        .expect("valid");
    let mut velocity_share = |path: &[LeaderSample]| {
        let _ = c.reset(&Isometry3::identity());
        let velocity = path
            .iter()
            .filter(|s| c.step(s, &ws, DT_S).translation_mode == modal_controller::Mode::Velocity)
            .count();
        #[allow(clippy::cast_precision_loss, reason = "counts")]
        let share = 100.0 * velocity as f64 / path.len() as f64;
        share
    };
    let share = velocity_share(samples);
    let haptic_share = velocity_share(haptic);
    let mut results: Vec<Vec<(u64, u64, u64, u64)>> = vec![Vec::new(); ROWS.len()];
    for _ in 0..ROUNDS {
        for (row, out) in results.iter_mut().enumerate() {
            out.push(percentiles(time_row(
                row, ew, gridded, &ws, samples, haptic,
            )));
        }
    }
    println!(
        "per-step timings, {} steps at a simulated 4 kHz ({share:.0} % in translational velocity mode), \
         median over {ROUNDS} interleaved rounds (ns, timer overhead included):",
        samples.len()
    );
    println!(
        "(haptic-like path rows: ew-query's 1 mm-step path that keeps crossing the boundary, \
         {} steps, {haptic_share:.0} % in velocity mode)",
        haptic.len()
    );
    println!(
        "{:<72} {:>7} {:>7} {:>7} {:>9}",
        "", "p50", "p99", "p99.9", "max"
    );
    for (name, rounds) in ROWS.iter().zip(&results) {
        let median = |f: fn(&(u64, u64, u64, u64)) -> u64| {
            let mut v: Vec<u64> = rounds.iter().map(f).collect();
            v.sort_unstable();
            v[v.len() / 2]
        };
        println!(
            "{name:<72} {:>7} {:>7} {:>7} {:>9}",
            median(|r| r.0),
            median(|r| r.1),
            median(|r| r.2),
            median(|r| r.3)
        );
    }
}

fn step(c: &mut Criterion) {
    let (name, vertices, triangles) = match std::env::var_os("EW_QUERY_BENCH_MESH") {
        Some(path) => {
            let file = EwFile::read(std::path::Path::new(&path)).expect("readable EW file");
            (
                format!("{} ({})", file.metadata.builder, path.to_string_lossy()),
                file.vertices,
                file.triangles,
            )
        }
        None => {
            let (v, t) = shapes::blob(&shapes::BlobSettings::default());
            ("ew-query's blob".to_owned(), v, t)
        }
    };
    println!("EW: {name}, {} triangles", triangles.len());
    let gridded = ErgonomicWorkspace::from_mesh_with(
        vertices.clone(),
        triangles.clone(),
        Acceleration::BvhAndSurfaceGrid,
    )
    .expect("valid mesh");
    let ew = ErgonomicWorkspace::from_mesh(vertices, triangles).expect("valid mesh");
    let samples = trajectory(&ew);
    let haptic = haptic_trajectory(&ew);
    percentile_report(&ew, &gridded, &samples, &haptic);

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
