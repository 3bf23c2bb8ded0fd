//! What the slowest 1 % of back-to-back path queries have in common: the full grid's
//! `query_cached` on the benches' haptic path (`shapes::haptic_path`, seed 7, 200,000 steps of
//! 1 mm), timed per call (one `Instant` pair, after 1,000 untimed calls) with each
//! [`MotionPrefetch`] in turn, twice, interleaved; then, for the default, the share of the slowest
//! 1 % whose nearest triangle differs from the previous point's, whose answering grid level
//! differs, and whose arithmetic alone (the same point queried just before) is slow, against the
//! same shares over all points. Each per-point time is the median of three rounds.
//!
//! ```sh
//! cargo run --release -p ew-query --example path_tail -- DIR/ew.json
//! ```

#![allow(clippy::print_stdout, reason = "an example reports its numbers")]

use std::hint::black_box;
use std::time::Instant;

use ew_query::nalgebra::Point3;
use ew_query::{Acceleration, ErgonomicWorkspace, EwFile, MotionPrefetch, QueryCache, shapes};

const STEPS: usize = 200_000;

/// Per point, the median over three rounds of the timed `query_cached` (after an untimed query
/// of the same point with a cache of its own when `same_point_before`).
fn per_point(
    grid: &ErgonomicWorkspace,
    points: &[Point3<f64>],
    prefetch: MotionPrefetch,
    same_point_before: bool,
) -> Vec<f64> {
    let rounds: Vec<Vec<f64>> = (0..3)
        .map(|_| {
            let mut cache = QueryCache::with_motion_prefetch(prefetch);
            let mut other = QueryCache::new();
            for p in points.iter().take(1000) {
                black_box(grid.query_cached(p, &mut cache));
            }
            points
                .iter()
                .map(|p| {
                    if same_point_before {
                        black_box(grid.query_cached(p, &mut other));
                    }
                    let start = Instant::now();
                    black_box(grid.query_cached(black_box(p), &mut cache));
                    start.elapsed().as_nanos() as f64
                })
                .collect()
        })
        .collect();
    (0..points.len())
        .map(|i| {
            let mut v = [rounds[0][i], rounds[1][i], rounds[2][i]];
            v.sort_by(f64::total_cmp);
            v[1]
        })
        .collect()
}

fn percentile(times: &[f64], q: f64) -> f64 {
    let mut sorted = times.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .ok_or("usage: path_tail DIR/ew.json")?;
    let file = EwFile::read(std::path::Path::new(&path))?;
    let ew = ErgonomicWorkspace::from_file(&file)?;
    let grid = ErgonomicWorkspace::from_file_with(&file, Acceleration::BvhAndSurfaceGrid)?;
    let (points, _) = shapes::haptic_path(&ew, 7, STEPS, 0.001, 0.03);
    let modes = [
        ("off", MotionPrefetch::Off),
        (
            "two nearest records (12-21)",
            MotionPrefetch::TwoNearestRecords,
        ),
        (
            "eight nearest records (default)",
            MotionPrefetch::EightNearestRecords,
        ),
    ];
    println!("| prefetch | pass | p50 ns | p99 ns | p99.9 ns |");
    println!("|---|---|---|---|---|");
    let mut default_times = Vec::new();
    for pass in 1..=2 {
        for (name, mode) in modes {
            let times = per_point(&grid, &points, mode, false);
            println!(
                "| {name} | {pass} | {:.0} | {:.0} | {:.0} |",
                percentile(&times, 0.5),
                percentile(&times, 0.99),
                percentile(&times, 0.999)
            );
            if mode == MotionPrefetch::default() {
                default_times = times;
            }
        }
    }
    let arithmetic = per_point(&grid, &points, MotionPrefetch::default(), true);
    let level: Vec<Option<usize>> = points
        .iter()
        .map(|p| grid.answering_grid_level(p))
        .collect();
    let nearest: Vec<Option<usize>> = points.iter().map(|p| grid.nearest_triangle(p)).collect();
    let arithmetic_p99 = percentile(&arithmetic, 0.99);
    let cut = percentile(&default_times, 0.99);
    let all: Vec<usize> = (1..points.len()).collect();
    let slow: Vec<usize> = all
        .iter()
        .copied()
        .filter(|&i| default_times[i] >= cut)
        .collect();
    println!(
        "default: same point just before (arithmetic only) p50 {:.0} / p99 {arithmetic_p99:.0} ns",
        percentile(&arithmetic, 0.5)
    );
    println!(
        "| points | count | nearest triangle changed | grid level changed | arithmetic beyond its p99 |"
    );
    println!("|---|---|---|---|---|");
    for (name, set) in [("all", &all), ("slowest 1 %", &slow)] {
        let share = |f: &dyn Fn(usize) -> bool| {
            100.0 * set.iter().filter(|&&i| f(i)).count() as f64 / set.len().max(1) as f64
        };
        println!(
            "| {name} | {} | {:.1} % | {:.1} % | {:.1} % |",
            set.len(),
            share(&|i| nearest[i] != nearest[i - 1]),
            share(&|i| level[i] != level[i - 1]),
            share(&|i| arithmetic[i] > arithmetic_p99),
        );
    }
    Ok(())
}
