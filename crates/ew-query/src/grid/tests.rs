//! The grid's tests: budgets, the lazy bricks against the full grid, sides, ties.

use super::lazy::side_is_inside;
use super::*;
use crate::bvh::Bvh;
use crate::shapes::{BlobSettings, blob};
use nalgebra::Point3;

/// A 3,072-triangle blob's BVH, mean edge and bounding box.
fn blob_bvh() -> (Bvh, f64, [f64; 3], [f64; 3]) {
    let (vertices, triangles) = blob(&BlobSettings {
        subdivisions: 16,
        ..BlobSettings::default()
    });
    let mut edges = 0.0;
    for t in &triangles {
        for i in 0..3 {
            edges += (vertices[t[(i + 1) % 3] as usize] - vertices[t[i] as usize]).norm();
        }
    }
    let mean_edge_m = edges / (3 * triangles.len()) as f64;
    let ew = crate::ErgonomicWorkspace::from_mesh(vertices, triangles).expect("closed");
    let (min, max) = ew.aabb();
    let bvh = std::sync::Arc::unwrap_or_clone(ew.bvh);
    (bvh, mean_edge_m, min.coords.into(), max.coords.into())
}

#[test]
fn the_candidate_budget_leaves_out_the_levels_that_exceed_it() {
    let (bvh, mean_edge_m, min, max) = blob_bvh();
    let full = CandidateGrid::build(&bvh, mean_edge_m, min, max).expect("a grid");
    let counts = |grid: &CandidateGrid, refined: bool| -> Vec<usize> {
        grid.levels
            .iter()
            .filter(|l| (l.refinement > 0) == refined)
            .map(|l| l.lists().map(<[Candidate]>::len).sum::<usize>())
            .collect()
    };
    let total = |grid: &CandidateGrid| -> usize {
        counts(grid, false).iter().chain(&counts(grid, true)).sum()
    };
    let (regular, refined) = (counts(&full, false), counts(&full, true));
    assert!(regular.len() >= 3, "{regular:?}");
    // The blob's middle is far from every side alike: long lists, split there.
    assert!(!refined.is_empty(), "{refined:?}");
    let all: usize = total(&full);
    // Exactly enough: every level.
    let exact = CandidateGrid::build_within(&bvh, mean_edge_m, min, max, all).expect("a grid");
    assert_eq!(exact.levels.len(), full.levels.len());
    // One short: the level built last (the last refinement) no longer fits.
    let short = CandidateGrid::build_within(&bvh, mean_edge_m, min, max, all - 1).expect("a grid");
    assert_eq!(counts(&short, false), regular);
    assert_eq!(counts(&short, true), refined[..refined.len() - 1]);
    // One short of the levels over bands: level 0 and the coarsest levels are kept, the
    // finest far level (the last of them built) no longer fits, and refinements only as
    // far as the rest allows.
    let bands: usize = regular.iter().sum();
    let few = CandidateGrid::build_within(&bvh, mean_edge_m, min, max, bands - 1).expect("a grid");
    let mut expected = regular.clone();
    expected.remove(1);
    assert_eq!(counts(&few, false), expected);
    assert!(total(&few) < bands);
    // Less than level 0 alone: only far levels that fit, level 0 left out.
    let small = regular[regular.len() - 1];
    let tiny = CandidateGrid::build_within(&bvh, mean_edge_m, min, max, small).expect("a grid");
    assert!(tiny.levels.iter().all(|l| l.cell_m > full.levels[0].cell_m));
    assert!(total(&tiny) <= small);
    assert!(CandidateGrid::build_within(&bvh, mean_edge_m, min, max, 0).is_none());
}

/// The lazy grid's lists are the full grid's level-0 lists, cell by cell, bit for bit (a
/// cell the full grid redirects to a refinement has none: the BVH answers there), and a
/// brick is built once.
#[test]
fn lazy_bricks_hold_the_full_grids_level_0_lists() {
    let (bvh, mean_edge_m, min, max) = blob_bvh();
    let full = CandidateGrid::build(&bvh, mean_edge_m, min, max).expect("a grid");
    let mut lazy = LazyGrid::new(&bvh, mean_edge_m, min, max).expect("a lazy grid");
    lazy.set_budget_bytes(MAX_BRICK_BUDGET_BYTES, [0.0; 3]);
    let level = &full.levels[0];
    assert_eq!(level.refinement, 0);
    assert_eq!(
        (level.cell_m, level.dims),
        (lazy.layout.lattice.cell_m, lazy.layout.lattice.dims)
    );
    assert_eq!(level.outer_m, lazy.layout.band_m);
    let centre: [f64; 3] = std::array::from_fn(|axis| 0.5 * (min[axis] + max[axis]));
    let half_width = (0..3).map(|axis| max[axis] - min[axis]).fold(0.0, f64::max);
    assert_eq!(lazy.prepare_around(&bvh, centre, half_width, 3), 3);
    let built = lazy.prepare_around(&bvh, centre, half_width, usize::MAX);
    assert_eq!(built + 3, lazy.bricks.len());
    assert_eq!(lazy.prepare_around(&bvh, centre, half_width, usize::MAX), 0);
    let key = |c: &Candidate| (c.distance_m.to_bits(), c.leaf, c.direction);
    let (mut compared, mut redirected) = (0, 0);
    for brick in 0..lazy.bricks.len() {
        let lists = lazy.bricks[brick].as_deref().expect("built");
        for local in 0..BRICK_CELLS {
            let mine =
                &lists.candidates[lists.starts[local] as usize..lists.starts[local + 1] as usize];
            let k = level.bricks[brick];
            let theirs: &[Candidate] = if k == NO_BRICK {
                &[]
            } else {
                let cell = k as usize * BRICK_CELLS + local;
                &level.candidates[level.starts[cell] as usize..level.starts[cell + 1] as usize]
            };
            if theirs.first().is_some_and(|c| c.leaf >= REDIRECT) {
                assert!(mine.is_empty(), "brick {brick} cell {local}");
                redirected += 1;
                continue;
            }
            let (a, b): (Vec<_>, Vec<_>) = (
                mine.iter().map(key).collect(),
                theirs.iter().map(key).collect(),
            );
            assert_eq!(a, b, "brick {brick} cell {local}");
            compared += usize::from(!mine.is_empty());
        }
    }
    assert!(compared > 10_000, "{compared}");
    let _ = redirected;
}

/// A prepared cell that lies wholly on one side answers the inside test alone; its answer is
/// the BVH query's at every point of it, and most cells away from the surface have one.
#[test]
fn lazy_sides_agree_with_the_bvh_query() {
    let (bvh, mean_edge_m, min, max) = blob_bvh();
    let mut lazy = LazyGrid::new(&bvh, mean_edge_m, min, max).expect("a lazy grid");
    lazy.set_budget_bytes(MAX_BRICK_BUDGET_BYTES, [0.0; 3]);
    let centre: [f64; 3] = std::array::from_fn(|axis| 0.5 * (min[axis] + max[axis]));
    lazy.prepare_around(&bvh, centre, 1.0, usize::MAX);
    let mut state = 3u64;
    let mut unit = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let (mut decided, mut inside) = (0, 0);
    for _ in 0..50_000 {
        let p: [f64; 3] =
            std::array::from_fn(|axis| min[axis] - 0.02 + (max[axis] - min[axis] + 0.04) * unit());
        let nearest = bvh.nearest(p, u32::MAX);
        let expected = side_is_inside(&bvh, nearest.leaf_index, p);
        if let Some(side) = lazy.side(p) {
            assert_eq!(side, expected, "at {p:?}");
            // Decided cells are away from the surface.
            assert!(nearest.closest.distance_sq.sqrt() > 0.0);
            decided += 1;
            inside += usize::from(side);
        }
    }
    assert!(decided > 5_000 && inside > 500, "{decided} {inside}");
}

/// The full grid's side bytes: where one answers, it is the BVH query's inside at that point;
/// they answer most points of the box + 10 cm (through every level over a band, not only level
/// 0), on both sides, and none on the surface (a decided cell does not meet it).
#[test]
fn full_grid_sides_agree_with_the_bvh_query() {
    let (bvh, mean_edge_m, min, max) = blob_bvh();
    let grid = CandidateGrid::build(&bvh, mean_edge_m, min, max).expect("a grid");
    let sides = GridSides::new(&grid, &bvh);
    let mut state = 5u64;
    let mut unit = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let finest = &grid.levels[0];
    let finest_reach = 0.5 * finest.cell_m * 3f64.sqrt();
    let (mut decided, mut inside, mut far, mut near) = (0, 0, 0, 0);
    for _ in 0..50_000 {
        let p: [f64; 3] =
            std::array::from_fn(|axis| min[axis] - 0.1 + (max[axis] - min[axis] + 0.2) * unit());
        let nearest = bvh.nearest(p, u32::MAX);
        let expected = side_is_inside(&bvh, nearest.leaf_index, p);
        if let Some(side) = sides.side(
            &grid,
            &bvh,
            p,
            [1e-3, 0.0, 0.0],
            super::PrefetchPlan {
                records: 8,
                record_lines: 4,
                sketches: 8,
            },
        ) {
            assert_eq!(side, expected, "at {p:?}");
            // A decided cell does not meet the surface.
            assert!(nearest.closest.distance_sq.sqrt() > 0.0, "at {p:?}");
            near += usize::from(nearest.closest.distance_sq.sqrt() < finest_reach);
            decided += 1;
            inside += usize::from(side);
            // Beyond level 0's band: a coarser level's byte answered.
            far += usize::from(finest.cell_of(p).is_none_or(|cell| {
                let (brick, local) = finest.slot(cell);
                let k = finest.bricks[brick];
                k == NO_BRICK
                    || finest.starts[k as usize * BRICK_CELLS + local]
                        == finest.starts[k as usize * BRICK_CELLS + local + 1]
            }));
        }
    }
    assert!(
        decided > 35_000 && inside > 1_000 && decided - inside > 10_000 && far > 10_000,
        "{decided} decided, {inside} inside, {far} beyond level 0, {near} near the surface"
    );
}

/// The motion prefetch changes no answer, whatever the step: none, a millimetre, across the
/// grid, absurd or not finite.
#[test]
fn the_motion_prefetch_changes_no_answer() {
    let (bvh, mean_edge_m, min, max) = blob_bvh();
    let grid = CandidateGrid::build(&bvh, mean_edge_m, min, max).expect("a grid");
    let mut state = 9u64;
    let mut unit = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let steps = [
        [0.0; 3],
        [1e-3, -5e-4, 2e-4],
        [0.3, 0.2, -0.4],
        [1e300, -1e300, 1e300],
        [f64::NAN, 0.0, f64::INFINITY],
    ];
    let mut answered = 0;
    for i in 0..20_000 {
        let p: [f64; 3] =
            std::array::from_fn(|axis| min[axis] - 0.05 + (max[axis] - min[axis] + 0.1) * unit());
        let reference = bvh.nearest(p, u32::MAX);
        let Some(plain) = grid.nearest(&bvh, p, u32::MAX) else {
            continue;
        };
        answered += 1;
        let moving = grid
            .nearest_moving(
                &bvh,
                p,
                u32::MAX,
                steps[i % steps.len()],
                super::PrefetchPlan {
                    records: i % 20,
                    record_lines: i % 5,
                    sketches: i % 17,
                },
            )
            .expect("the same cells answer");
        for found in [plain, moving] {
            assert_eq!(found.leaf_index, reference.leaf_index, "at {p:?}");
            assert_eq!(
                found.closest.distance_sq.to_bits(),
                reference.closest.distance_sq.to_bits()
            );
        }
    }
    assert!(answered > 15_000, "{answered}");
}

/// A latitude–longitude sphere of radius 0.2 m: `longitudes` triangles meet at each pole.
fn lat_long_sphere(longitudes: u32, latitudes: u32) -> (Vec<Point3<f64>>, Vec<[u32; 3]>) {
    use std::f64::consts::PI;
    let mut vertices = vec![Point3::new(0.0, 0.0, 0.2)];
    for k in 1..latitudes {
        let theta = PI * f64::from(k) / f64::from(latitudes);
        for j in 0..longitudes {
            let phi = 2.0 * PI * f64::from(j) / f64::from(longitudes);
            vertices.push(Point3::new(
                0.2 * theta.sin() * phi.cos(),
                0.2 * theta.sin() * phi.sin(),
                0.2 * theta.cos(),
            ));
        }
    }
    let south = vertices.len() as u32;
    vertices.push(Point3::new(0.0, 0.0, -0.2));
    let ring = |k: u32, j: u32| 1 + (k - 1) * longitudes + j % longitudes;
    let mut triangles = Vec::new();
    for j in 0..longitudes {
        triangles.push([0, ring(1, j), ring(1, j + 1)]);
        for k in 1..latitudes - 1 {
            triangles.push([ring(k, j + 1), ring(k, j), ring(k + 1, j)]);
            triangles.push([ring(k, j + 1), ring(k + 1, j), ring(k + 1, j + 1)]);
        }
        triangles.push([south, ring(latitudes - 1, j + 1), ring(latitudes - 1, j)]);
    }
    (vertices, triangles)
}

/// Above a pole of a sphere whose poles are vertices of 48 triangles each, all 48 are equally
/// near (the same computed distance). The grid's answer, the lowest index among them, must
/// be the BVH's (an independent traversal) for every hint. The million-point exactness test
/// compares queries, where a wrong tie-break shows only in the rounding of the closest point;
/// this one compares the triangle itself, among far more ties than a mesh usually has.
#[test]
fn ties_of_48_triangles_at_a_vertex_give_the_bvh_answer() {
    let (vertices, triangles) = lat_long_sphere(48, 8);
    let ew = crate::ErgonomicWorkspace::from_mesh(vertices, triangles).expect("closed");
    let (min, max) = ew.aabb();
    let bvh = &ew.bvh;
    let mean_edge_m = 0.2 * std::f64::consts::PI / 8.0;
    let grid = CandidateGrid::build(bvh, mean_edge_m, min.coords.into(), max.coords.into())
        .expect("a grid");
    let mut state = 7u64;
    let mut uniform = |low: f64, high: f64| {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        low + (high - low) * ((state >> 11) as f64 / (1u64 << 53) as f64)
    };
    for i in 0..2_000 {
        let pole_z: f64 = if i % 2 == 0 { 0.2 } else { -0.2 };
        let height_m = uniform(0.001, 0.09);
        let p = [
            uniform(-0.02, 0.02) * height_m,
            uniform(-0.02, 0.02) * height_m,
            pole_z + pole_z.signum() * height_m,
        ];
        let reference = bvh.nearest(p, u32::MAX);
        let ties = bvh
            .triangles
            .iter()
            .filter(|t| t.closest(p).distance_sq == reference.closest.distance_sq)
            .count();
        assert_eq!(ties, 48, "ties at {p:?}");
        let any_leaf = (i * 37 % bvh.triangles.len()) as u32;
        let hints = [u32::MAX, reference.leaf_index, any_leaf];
        for hint in hints {
            let found = grid.nearest(bvh, p, hint).expect("the grid answers");
            assert_eq!(
                (found.leaf_index, found.closest.distance_sq.to_bits()),
                (
                    reference.leaf_index,
                    reference.closest.distance_sq.to_bits()
                ),
                "at {p:?} with hint {hint}"
            );
        }
    }
}

/// The bytes of the bricks a grid holds, computed here from their contents: the record (the
/// 65 starts, the boxed slice's pointer and length, the 64 side bytes) and 12 bytes per
/// candidate.
fn bytes_held_by_count(lazy: &LazyGrid) -> (usize, usize) {
    let record = size_of::<lazy::LazyBrick>();
    assert!(record >= 65 * 4 + 16 + 64, "{record}");
    assert_eq!(size_of::<Candidate>(), 12);
    let held: Vec<&lazy::LazyBrick> = lazy.bricks.iter().filter_map(Option::as_deref).collect();
    (
        held.len(),
        held.iter().map(|b| record + 12 * b.candidates.len()).sum(),
    )
}

/// With a budget a small part of the band needs, a builder driven along a haptic path (and back
/// along it, so that released bricks are built again) keeps the bricks held within the budget
/// at every step, by the grid's own count and by the sum of the held bricks' sizes computed
/// here, and every answer from a held brick is the BVH's, bit for bit.
#[test]
fn the_budget_holds_and_released_bricks_come_back_bit_for_bit() {
    let (vertices, triangles) = blob(&BlobSettings {
        subdivisions: 16,
        ..BlobSettings::default()
    });
    let ew = crate::ErgonomicWorkspace::from_mesh(vertices, triangles).expect("closed");
    let (forward, crossings) = crate::shapes::haptic_path(&ew, 11, 3_000, 0.001, 0.03);
    assert!(crossings > 10, "{crossings}");
    let (bvh, mean_edge_m, min, max) = blob_bvh();
    let bvh = std::sync::Arc::new(bvh);
    let mut lazy = LazyGrid::new(&bvh, mean_edge_m, min, max).expect("a lazy grid");
    let budget = MIN_BRICK_BUDGET_BYTES;
    lazy.set_budget_bytes(budget, [0.0; 3]);
    let settings = BrickBuilderSettings {
        half_width_m: 0.01,
        lookahead_cycles: 10,
        max_batch_bricks: 4,
    };
    let (mut builder, mut link) =
        BrickBuilder::new(std::sync::Arc::clone(&bvh), &lazy, settings, 0);
    let mut ever = vec![false; lazy.bricks.len()];
    let (mut from_grid, mut most_held) = (0, 0);
    for p in forward.iter().chain(forward.iter().rev()) {
        let p = [p.x, p.y, p.z];
        link.observe(p);
        for _ in 0..2 {
            builder.work();
        }
        link.receive(&mut lazy);
        let (held, bytes) = bytes_held_by_count(&lazy);
        assert_eq!(bytes, lazy.held_bytes());
        assert_eq!(held, lazy.held_bricks());
        assert!(bytes <= budget, "{bytes} > {budget}");
        most_held = most_held.max(bytes);
        for (brick, slot) in lazy.bricks.iter().enumerate() {
            ever[brick] |= slot.is_some();
        }
        let expected = bvh.nearest(p, u32::MAX);
        if let Some(got) = lazy.nearest(&bvh, p, u32::MAX) {
            assert_eq!(got.leaf_index, expected.leaf_index, "at {p:?}");
            assert_eq!(
                got.closest.distance_sq.to_bits(),
                expected.closest.distance_sq.to_bits(),
                "at {p:?}"
            );
            from_grid += 1;
        }
    }
    let distinct = ever.iter().filter(|&&b| b).count() as u64;
    // Bricks were released and built again, and the budget was nearly used.
    assert!(
        builder.bricks_built() > distinct + 10,
        "{} built, {distinct} distinct",
        builder.bricks_built()
    );
    assert!(most_held > budget / 2, "{most_held}");
    assert!(
        from_grid > forward.len(),
        "{from_grid} of {}",
        2 * forward.len()
    );
}
