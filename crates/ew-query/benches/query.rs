//! Latency of the full EW query on one thread: p50 and p99 per query on a haptic-like trajectory
//! (1 mm steps crossing the boundary) and on uniform points, against parry3d-f64's
//! `TriMesh::project_point` and brute force over all triangles, measured in the same run.
//!
//! Run: `cargo bench -p ew-query --bench query -- --warm-up-time 1 --measurement-time 3`.
//! The percentile table is printed first (each figure the median over five interleaved rounds of
//! per-call timings, so that a burst of load on a shared machine moves one round, not the
//! figure); a split of one round by distance and by grid coverage follows, then criterion's
//! throughput benchmarks. Before them it prints the grid's levels and the machine's latency of
//! one dependent random load in 1 to 128 MB, the memory floor under queries at random points.
//! The row "the same point queried just before" is the other floor: the query's arithmetic
//! alone, with everything it reads in the caches and its branches just seen.
//!
//! The mesh is `benches/data/default-ew.json` (the default EW written by ew-builder) when that
//! file exists, else the crate's 10,092-triangle blob (`shapes::blob` with default settings),
//! a representative closed, non-convex EW-sized mesh.

#![allow(clippy::print_stdout, reason = "a benchmark reports its numbers")]
#![allow(clippy::unwrap_used, reason = "a benchmark fails loudly on bad setup")]
#![allow(
    missing_docs,
    reason = "criterion's macros generate undocumented items"
)]

#[path = "../tests/support/mod.rs"]
mod support;

use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput};
use ew_query::nalgebra::Point3;
use ew_query::shapes::{self, BlobSettings};
use ew_query::{Acceleration, ErgonomicWorkspace, EwFile, MotionPrefetch, QueryCache};
use parry3d_f64::math::{Pose, Vector as PVector};
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::{TriMesh, TriMeshFlags};
use support::Rng;

const TRAJECTORY_STEPS: usize = 200_000;
const UNIFORM_POINTS: usize = 200_000;
const BRUTE_FORCE_POINTS: usize = 2_000;

fn load_mesh() -> (String, Vec<Point3<f64>>, Vec<[u32; 3]>) {
    let default_path = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/benches/data/default-ew.json"
    ));
    let chosen = std::env::var_os("EW_QUERY_BENCH_MESH");
    let path = chosen.as_deref().map_or(default_path, Path::new);
    if path.exists() {
        let file = EwFile::read(path).unwrap();
        let name = format!(
            "default EW from {} ({})",
            file.metadata.builder,
            path.display()
        );
        return (name, file.vertices, file.triangles);
    }
    let (vertices, triangles) = shapes::blob(&BlobSettings::default());
    (
        "shapes::blob default (stand-in for the default EW)".to_owned(),
        vertices,
        triangles,
    )
}

/// The haptic-like path of [`shapes::haptic_path`]: 1 mm steps, steered back within 3 cm.
fn trajectory(ew: &ErgonomicWorkspace, seed: u64, steps: usize) -> (Vec<Point3<f64>>, usize) {
    shapes::haptic_path(ew, seed, steps, 0.001, 0.03)
}

fn uniform(ew: &ErgonomicWorkspace, rng: &mut Rng, n: usize) -> Vec<Point3<f64>> {
    let (min, max) = ew.aabb();
    (0..n)
        .map(|_| {
            Point3::new(
                rng.range(min.x - 0.1, max.x + 0.1),
                rng.range(min.y - 0.1, max.y + 0.1),
                rng.range(min.z - 0.1, max.z + 0.1),
            )
        })
        .collect()
}

/// Per-call latencies in nanoseconds (timer included), one `Instant` pair around each call.
fn per_call(points: &[Point3<f64>], f: impl FnMut(&Point3<f64>)) -> Vec<f64> {
    per_call_around(points, f, |_, _| {})
}

/// When the untimed work of [`per_call_around`] runs.
#[derive(Clone, Copy, PartialEq, Eq)]
enum When {
    BeforeTheCall,
    AfterTheCall,
}

/// The timing loop: `untimed(i, when)` runs untimed before and after the timed call at
/// `points[i]`, after a warm-up of the caches and branch predictors on a prefix.
fn per_call_around(
    points: &[Point3<f64>],
    mut f: impl FnMut(&Point3<f64>),
    mut untimed: impl FnMut(usize, When),
) -> Vec<f64> {
    for p in points.iter().take(1000) {
        f(p);
    }
    let mut times = Vec::with_capacity(points.len());
    for (i, p) in points.iter().enumerate() {
        untimed(i, When::BeforeTheCall);
        let start = Instant::now();
        f(black_box(p));
        times.push(start.elapsed().as_nanos() as f64);
        untimed(i, When::AfterTheCall);
    }
    times
}

/// Where a second grid query (with its own cache, untimed) runs beside each timed one.
#[derive(Clone, Copy)]
enum Untimed {
    /// At the same point just before: the caches hold what the timed call reads and the branch
    /// predictors have just seen its branches, so what is left is the arithmetic, the floor
    /// that no memory layout can go below.
    SamePointBefore,
    /// Just after, at the point the path is predicted to reach next (one increment further):
    /// the idle part of a haptic cycle, as modal-controller's `Controller::prepare_next` runs it.
    NextPointAfter,
}

/// The grid's `query_cached` per call, with the untimed second query of `untimed`.
fn grid_with_untimed(
    gridded: &ErgonomicWorkspace,
    points: &[Point3<f64>],
    untimed: Untimed,
) -> Vec<f64> {
    let (mut cache, mut untimed_cache) = (QueryCache::new(), QueryCache::new());
    per_call_around(
        points,
        |p| {
            black_box(gridded.query_cached(p, &mut cache));
        },
        |i, when| {
            let at = match (untimed, when) {
                (Untimed::SamePointBefore, When::BeforeTheCall) => points[i],
                (Untimed::NextPointAfter, When::AfterTheCall) => {
                    points[i] + (points[i] - points[i.saturating_sub(1)])
                }
                _ => return,
            };
            black_box(gridded.query_cached(&at, &mut untimed_cache));
        },
    )
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    let index = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[index]
}

#[derive(Clone, Copy)]
struct Stats {
    p50: f64,
    p99: f64,
    mean: f64,
}

/// Interleaved measurement rounds per method in the percentile table.
const ROUNDS: usize = 5;

/// Per statistic, the median over the rounds.
fn median_of_rounds(rounds: &[Stats]) -> Stats {
    let median = |f: fn(&Stats) -> f64| {
        let mut v: Vec<f64> = rounds.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    Stats {
        p50: median(|s| s.p50),
        p99: median(|s| s.p99),
        mean: median(|s| s.mean),
    }
}

fn stats(mut times: Vec<f64>) -> Stats {
    times.sort_by(f64::total_cmp);
    let mean = times.iter().sum::<f64>() / times.len() as f64;
    Stats {
        p50: percentile(&times, 0.5),
        p99: percentile(&times, 0.99),
        mean,
    }
}

/// Nanoseconds per dependent load from a random place in `bytes` of memory: a pointer chase
/// along one random cycle (Sattolo's shuffle), each load waiting for the one before. The floor
/// under a query at a random point, which needs its cell's list and then a triangle record.
fn dependent_load_ns(bytes: usize, rng: &mut Rng) -> f64 {
    let n = bytes / size_of::<usize>();
    let mut order: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        order.swap(i, rng.index(i));
    }
    let mut next = vec![0usize; n];
    for k in 0..n {
        next[order[k]] = order[(k + 1) % n];
    }
    let loads = 2_000_000;
    let mut at = 0;
    let start = Instant::now();
    for _ in 0..loads {
        at = next[at];
    }
    black_box(at);
    start.elapsed().as_nanos() as f64 / loads as f64
}

fn timer_overhead_ns() -> f64 {
    let mut times = Vec::with_capacity(100_000);
    for _ in 0..100_000 {
        let start = Instant::now();
        times.push(black_box(start).elapsed().as_nanos() as f64);
    }
    stats(times).p50
}

fn parry_mesh(vertices: &[Point3<f64>], triangles: &[[u32; 3]]) -> TriMesh {
    let points = vertices
        .iter()
        .map(|p| PVector::new(p.x, p.y, p.z))
        .collect();
    let mut mesh = TriMesh::with_flags(points, triangles.to_vec(), TriMeshFlags::ORIENTED).unwrap();
    mesh.set_flags(TriMeshFlags::HALF_EDGE_TOPOLOGY | TriMeshFlags::ORIENTED)
        .unwrap();
    mesh
}

fn percentile_report(
    ew: &ErgonomicWorkspace,
    gridded: &ErgonomicWorkspace,
    parry: &TriMesh,
    name: &str,
) {
    let mut rng = Rng::new(8);
    let (path, crossings) = trajectory(ew, 7, TRAJECTORY_STEPS);
    let cloud = uniform(ew, &mut rng, UNIFORM_POINTS);
    let overhead = timer_overhead_ns();
    let pose = Pose::IDENTITY;
    println!();
    println!(
        "ew-query latency, one thread: {name}, {} triangles",
        ew.triangles().len()
    );
    println!(
        "trajectory: {TRAJECTORY_STEPS} steps of 1 mm, {crossings} boundary crossings; uniform: {UNIFORM_POINTS} points in the box + 10 cm"
    );
    println!(
        "per-call times include the timer (Instant pair, median {overhead:.0} ns); each figure is the median over {ROUNDS} interleaved rounds (brute force: one round)"
    );
    println!("| workload | method | p50 ns | p99 ns | mean ns |");
    println!("|---|---|---|---|---|");
    for (workload, points) in [("trajectory", &path), ("uniform", &cloud)] {
        // Interleaved rounds, each timing every method once; the medians over the rounds are
        // reported, so that a burst of load from other processes moves one round, not a figure.
        let mut rounds: [Vec<Stats>; 4] = Default::default();
        // The path only: the query with the predicted next point queried untimed between calls,
        // as modal-controller's `Controller::prepare_next` does in the idle part of a cycle.
        let mut prepared_rounds = Vec::new();
        let mut warmed_rounds = Vec::new();
        // The grid without the motion prefetch (the previous point forgotten before each call;
        // the warm start kept), and the inside test alone.
        let mut still_rounds = Vec::new();
        let mut inside_rounds = Vec::new();
        // The motion prefetch of 12-21 (two records ahead, not eight).
        let mut two_records_rounds = Vec::new();
        for _ in 0..ROUNDS {
            let mut cache = QueryCache::new();
            rounds[0].push(stats(per_call(points, |p| {
                black_box(ew.query_cached(p, &mut cache));
            })));
            rounds[1].push(stats(per_call(points, |p| {
                black_box(ew.query(p));
            })));
            let mut cache = QueryCache::new();
            rounds[2].push(stats(per_call(points, |p| {
                black_box(gridded.query_cached(p, &mut cache));
            })));
            rounds[3].push(stats(per_call(points, |p| {
                black_box(parry.project_point(&pose, PVector::new(p.x, p.y, p.z), true));
            })));
            let mut cache = QueryCache::new();
            still_rounds.push(stats(per_call(points, |p| {
                // One store, inside the timed call.
                cache.forget_position();
                black_box(gridded.query_cached(p, &mut cache));
            })));
            let mut cache = QueryCache::with_motion_prefetch(MotionPrefetch::TwoNearestRecords);
            two_records_rounds.push(stats(per_call(points, |p| {
                black_box(gridded.query_cached(p, &mut cache));
            })));
            let mut cache = QueryCache::new();
            inside_rounds.push(stats(per_call(points, |p| {
                black_box(gridded.inside_cached(p, &mut cache));
            })));
            warmed_rounds.push(stats(grid_with_untimed(
                gridded,
                points,
                Untimed::SamePointBefore,
            )));
            if workload == "trajectory" {
                prepared_rounds.push(stats(grid_with_untimed(
                    gridded,
                    points,
                    Untimed::NextPointAfter,
                )));
            }
        }
        let [warm, cold, grid, parry_stats] = rounds.each_ref().map(|r| median_of_rounds(r));
        let (warm, cold, grid, parry_stats) = (&warm, &cold, &grid, &parry_stats);
        let prepared = (!prepared_rounds.is_empty()).then(|| median_of_rounds(&prepared_rounds));
        let warmed = median_of_rounds(&warmed_rounds);
        let still = median_of_rounds(&still_rounds);
        let two_records = median_of_rounds(&two_records_rounds);
        let inside = median_of_rounds(&inside_rounds);
        // Brute force once: at thousands of times slower, round-to-round noise is immaterial.
        let brute = stats(per_call(&points[..BRUTE_FORCE_POINTS], |p| {
            black_box(support::brute_force_closest(
                ew.vertices(),
                ew.triangles(),
                p,
            ));
        }));
        let mut rows = vec![
            ("ew-query BVH, query_cached (warm start)", warm),
            ("ew-query BVH, query (cold)", cold),
            ("ew-query BVH + surface grid, query_cached", grid),
            (
                "ew-query BVH + surface grid, query_cached, prefetching two records ahead (12-21)",
                &two_records,
            ),
            (
                "ew-query BVH + surface grid, query_cached without the motion prefetch",
                &still,
            ),
            (
                "ew-query BVH + surface grid, inside_cached (inside alone)",
                &inside,
            ),
        ];
        if let Some(prepared) = &prepared {
            rows.push((
                "ew-query BVH + surface grid, next point queried between calls",
                prepared,
            ));
        }
        rows.push((
            "ew-query BVH + surface grid, the same point queried just before (arithmetic only)",
            &warmed,
        ));
        rows.push(("parry3d-f64 TriMesh::project_point", parry_stats));
        rows.push((
            "brute force over all triangles (closest point only)",
            &brute,
        ));
        for (method, s) in rows {
            println!(
                "| {workload} | {method} | {:.0} | {:.0} | {:.0} |",
                s.p50, s.p99, s.mean
            );
        }
        for (label, s) in [("BVH cached", warm), ("BVH + grid", grid)] {
            println!(
                "| {workload} | ratio parry / ew-query {label} | {:.1}x (p50) | {:.1}x (p99) | |",
                parry_stats.p50 / s.p50,
                parry_stats.p99 / s.p99
            );
            println!(
                "| {workload} | ratio brute force / ew-query {label} | {:.0}x (p50) | {:.0}x (p99) | |",
                brute.p50 / s.p50,
                brute.p99 / s.p99
            );
        }
    }
    println!();
    split_report(ew, gridded, &path, &cloud);
}

/// Where the time goes: the same per-call latencies (BVH, warm start; and the grid) split by
/// signed distance to the surface, by distance from the shoulder (the frame's origin), and by
/// what answers the point: a level of the grid over a band, a refined cell, or the BVH.
fn split_report(
    ew: &ErgonomicWorkspace,
    gridded: &ErgonomicWorkspace,
    path: &[Point3<f64>],
    cloud: &[Point3<f64>],
) {
    type Bucket = (&'static str, fn(&ErgonomicWorkspace, &Point3<f64>) -> bool);
    let buckets: [Bucket; 6] = [
        ("within 1 cm of the surface", |ew, p| {
            ew.query(p).distance_m <= 0.01
        }),
        ("1-5 cm inside", |ew, p| {
            (-0.05..-0.01).contains(&ew.query(p).signed_distance_m)
        }),
        ("1-5 cm outside", |ew, p| {
            let d = ew.query(p).signed_distance_m;
            d > 0.01 && d <= 0.05
        }),
        ("more than 5 cm inside", |ew, p| {
            ew.query(p).signed_distance_m < -0.05
        }),
        ("more than 5 cm outside", |ew, p| {
            ew.query(p).signed_distance_m > 0.05
        }),
        ("within 15 cm of the shoulder", |_, p| {
            p.coords.norm() < 0.15
        }),
    ];
    println!("split (p50 / p99 ns of the same kind of call, share of the points):");
    println!("| workload | points | share | BVH query_cached p50 / p99 | BVH + grid p50 / p99 |");
    println!("|---|---|---|---|---|");
    for (workload, points) in [("trajectory", path), ("uniform", cloud)] {
        let mut cache = QueryCache::new();
        let warm = per_call(points, |p| {
            black_box(ew.query_cached(p, &mut cache));
        });
        let mut cache = QueryCache::new();
        let grid = per_call(points, |p| {
            black_box(gridded.query_cached(p, &mut cache));
        });
        let row = |name: &str, keep: &dyn Fn(&Point3<f64>) -> bool| {
            let chosen: Vec<usize> = (0..points.len()).filter(|&i| keep(&points[i])).collect();
            if chosen.is_empty() {
                println!("| {workload} | {name} | 0 points | – | – |");
                return;
            }
            let a = stats(chosen.iter().map(|&i| warm[i]).collect());
            let b = stats(chosen.iter().map(|&i| grid[i]).collect());
            println!(
                "| {workload} | {name} | {:.1} % | {:.0} / {:.0} | {:.0} / {:.0} |",
                100.0 * chosen.len() as f64 / points.len() as f64,
                a.p50,
                a.p99,
                b.p50,
                b.p99
            );
        };
        for (name, keep) in buckets {
            row(name, &|p| keep(ew, p));
        }
        let levels = gridded.grid_levels();
        row("answered by a level over a band", &|p| {
            gridded
                .answering_grid_level(p)
                .is_some_and(|level| levels[level].refinement == 0)
        });
        row("answered by a refined cell", &|p| {
            gridded
                .answering_grid_level(p)
                .is_some_and(|level| levels[level].refinement > 0)
        });
        row("left to the BVH by the grid", &|p| {
            gridded.answering_grid_level(p).is_none()
        });
    }
    println!();
}

fn criterion_benches(
    c: &mut Criterion,
    ew: &ErgonomicWorkspace,
    gridded: &ErgonomicWorkspace,
    parry: &TriMesh,
) {
    let mut rng = Rng::new(12);
    let (path, _) = trajectory(ew, 11, 4_000);
    let cloud = uniform(ew, &mut rng, 4_000);
    let pose = Pose::IDENTITY;
    for (workload, points) in [("trajectory", &path), ("uniform", &cloud)] {
        let mut group = c.benchmark_group(format!("ew-query/{workload}"));
        group.throughput(Throughput::Elements(points.len() as u64));
        group.bench_function("query_cached", |b| {
            b.iter(|| {
                let mut cache = QueryCache::new();
                for p in points.iter() {
                    black_box(ew.query_cached(black_box(p), &mut cache));
                }
            });
        });
        group.bench_function("query_cached_with_surface_grid", |b| {
            b.iter(|| {
                let mut cache = QueryCache::new();
                for p in points.iter() {
                    black_box(gridded.query_cached(black_box(p), &mut cache));
                }
            });
        });
        group.bench_function("query_cached_with_surface_grid_no_motion_prefetch", |b| {
            b.iter(|| {
                let mut cache = QueryCache::new();
                for p in points.iter() {
                    cache.forget_position();
                    black_box(gridded.query_cached(black_box(p), &mut cache));
                }
            });
        });
        group.bench_function("inside_cached_with_surface_grid", |b| {
            b.iter(|| {
                let mut cache = QueryCache::new();
                for p in points.iter() {
                    black_box(gridded.inside_cached(black_box(p), &mut cache));
                }
            });
        });
        group.bench_function("query", |b| {
            b.iter(|| {
                for p in points.iter() {
                    black_box(ew.query(black_box(p)));
                }
            });
        });
        group.bench_function("parry_project_point", |b| {
            b.iter(|| {
                for p in points.iter() {
                    black_box(parry.project_point(&pose, PVector::new(p.x, p.y, p.z), true));
                }
            });
        });
        group.finish();
    }
}

fn main() {
    let (name, vertices, triangles) = load_mesh();
    let start = Instant::now();
    let ew = ErgonomicWorkspace::from_mesh(vertices.clone(), triangles.clone()).unwrap();
    let build = start.elapsed();
    let start = Instant::now();
    let gridded = ErgonomicWorkspace::from_mesh_with(
        vertices.clone(),
        triangles.clone(),
        Acceleration::BvhAndSurfaceGrid,
    )
    .unwrap();
    let build_grid = start.elapsed();
    let parry = parry_mesh(&vertices, &triangles);
    println!(
        "build: validation + BVH {:.1} ms ({:.1} MB); with the grid {:.0} ms ({:.1} MB), {} threads",
        build.as_secs_f64() * 1e3,
        ew.acceleration_heap_bytes() as f64 / 1e6,
        build_grid.as_secs_f64() * 1e3,
        gridded.acceleration_heap_bytes() as f64 / 1e6,
        std::thread::available_parallelism().map_or(1, std::num::NonZero::get)
    );
    println!("| grid level | cell mm | band out to mm | cells with lists | mean list | MB |");
    println!("|---|---|---|---|---|---|");
    let levels = gridded.grid_levels();
    for (i, level) in levels.iter().filter(|l| l.refinement == 0).enumerate() {
        println!(
            "| {i} | {:.1} | {:.0} | {} | {:.1} | {:.1} |",
            level.cell_m * 1e3,
            level.band_outer_m * 1e3,
            level.cells_with_lists,
            level.candidates as f64 / level.cells_with_lists.max(1) as f64,
            level.list_bytes as f64 / 1e6
        );
    }
    // The refinements of the long-list cells, one row per depth over all levels.
    for depth in 1..=levels.iter().map(|l| l.refinement).max().unwrap_or(0) {
        let refined: Vec<_> = levels.iter().filter(|l| l.refinement == depth).collect();
        let cell_mm = |pick: fn(f64, f64) -> f64| {
            refined
                .iter()
                .map(|l| l.cell_m * 1e3)
                .fold(refined[0].cell_m * 1e3, pick)
        };
        let cells: usize = refined.iter().map(|l| l.cells_with_lists).sum();
        let candidates: usize = refined.iter().map(|l| l.candidates).sum();
        let bytes: usize = refined.iter().map(|l| l.list_bytes).sum();
        println!(
            "| refined, depth {depth} ({} levels) | {:.1}-{:.1} | as refined | {cells} | {:.1} | {:.1} |",
            refined.len(),
            cell_mm(f64::min),
            cell_mm(f64::max),
            candidates as f64 / cells.max(1) as f64,
            bytes as f64 / 1e6
        );
    }
    let mut rng = Rng::new(5);
    let latencies: Vec<String> = [1, 4, 8, 64, 128]
        .map(|mb| format!("{mb} MB {:.0} ns", dependent_load_ns(mb << 20, &mut rng)))
        .to_vec();
    println!(
        "memory: one dependent load from a random place in {}",
        latencies.join(", ")
    );
    percentile_report(&ew, &gridded, &parry, &name);
    let mut c = Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .sample_size(20)
        .configure_from_args();
    criterion_benches(&mut c, &ew, &gridded, &parry);
    c.final_summary();
}
