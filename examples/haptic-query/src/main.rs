//! Query an EW file from a haptic loop with ew-query alone:
//! `cargo run -p haptic-query [-- EW.json]`.
//!
//! The EW file (default: `examples/data/ew/operator.ew.json`, written by
//! `examples/operator-ew` from `examples/data/operator.toml`) is read and checked once (its
//! checksum and mesh), then a 1 kHz loop moves the leader handle from the operator's ideal
//! posture forward by 15 cm, out of the EW, holds it there and brings it back. Every cycle asks
//! ew-query whether the handle is inside and, if not, for the closest EW point: the guidance
//! spring `f = k (closest − handle)` (100 N/m, saturated at 12 N as a sigma.7 renders) is what
//! a haptics crate would render. The EW sits in the device frame through the shoulder's pose,
//! taken from the file's profile.
#![allow(clippy::print_stdout, reason = "an example prints its report")]

use std::path::{Path, PathBuf};
use std::time::Instant;

use ew_query::nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use ew_query::{ErgonomicWorkspace, EwFile, QueryCache};

/// The guidance spring's stiffness (the thesis's 100 N/m).
const STIFFNESS_N_PER_M: f64 = 100.0;
/// The leader device's force limit.
const MAX_FORCE_N: f64 = 12.0;
/// The loop's period.
const DT_S: f64 = 1e-3;
/// How far forward of the start the handle is carried.
const REACH_M: f64 = 0.15;

/// One control cycle.
#[derive(Debug, Clone, Copy)]
struct Cycle {
    time_s: f64,
    handle_in_device_m: Point3<f64>,
    inside: bool,
    distance_m: f64,
    force_n: Vector3<f64>,
}

fn default_ew() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/ew/operator.ew.json")
}

/// The shoulder's pose in the device frame, from the profile the EW file records
/// (`shoulder_in_device`, as ew-builder writes it).
fn device_from_shoulder(file: &EwFile) -> Result<Isometry3<f64>, String> {
    let placement = &file.metadata.profile["shoulder_in_device"];
    let triple = |name: &str| -> Result<[f64; 3], String> {
        let values: Vec<f64> = placement[name]
            .as_array()
            .map(|a| a.iter().filter_map(|v| v.as_f64()).collect())
            .unwrap_or_default();
        <[f64; 3]>::try_from(values).map_err(|_| {
            format!("the EW file's metadata.profile.shoulder_in_device.{name} is not three numbers")
        })
    };
    let t = triple("translation_m")?;
    let [roll, pitch, yaw] = triple("rotation_rpy_deg")?.map(f64::to_radians);
    Ok(Isometry3::from_parts(
        Translation3::new(t[0], t[1], t[2]),
        UnitQuaternion::from_euler_angles(roll, pitch, yaw),
    ))
}

/// Where the hand holds the handle at `t_s`, in the device frame: at `start` for 0.2 s,
/// forward (device +y) by [`REACH_M`] by 1.2 s, held until 2.0 s, back by 3.0 s.
fn handle_at(start: &Point3<f64>, t_s: f64) -> Point3<f64> {
    let s = if t_s < 0.2 {
        0.0
    } else if t_s < 1.2 {
        (t_s - 0.2) / 1.0
    } else if t_s < 2.0 {
        1.0
    } else {
        (1.0 - (t_s - 2.0) / 1.0).max(0.0)
    };
    start + Vector3::y() * (REACH_M * s)
}

/// Runs the loop for 3 s; returns every cycle and each query's time in nanoseconds.
fn run(
    ew: &ErgonomicWorkspace,
    device_from_shoulder: &Isometry3<f64>,
    start_in_device: &Point3<f64>,
) -> (Vec<Cycle>, Vec<u64>) {
    let cycles = 3000;
    let mut out = Vec::with_capacity(cycles + 1);
    let mut times_ns = Vec::with_capacity(cycles + 1);
    let mut cache = QueryCache::new();
    for k in 0..=cycles {
        let time_s = f64::from(u32::try_from(k).unwrap_or(u32::MAX)) * DT_S;
        let handle = handle_at(start_in_device, time_s);
        let started = Instant::now();
        let q = ew.query_placed_cached(device_from_shoulder, &handle, &mut cache);
        times_ns.push(u64::try_from(started.elapsed().as_nanos()).unwrap_or(u64::MAX));
        // Inside the EW the hand is free; outside, the spring pulls it back to the surface.
        let force_n = if q.inside {
            Vector3::zeros()
        } else {
            let f = (q.closest_point - handle) * STIFFNESS_N_PER_M;
            f * (MAX_FORCE_N / f.norm().max(MAX_FORCE_N))
        };
        out.push(Cycle {
            time_s,
            handle_in_device_m: handle,
            inside: q.inside,
            distance_m: q.distance_m,
            force_n,
        });
    }
    (out, times_ns)
}

/// The operator's ideal wrist position (upper arm hanging, forearm level and forward) in the
/// shoulder frame, from the profile's arm lengths.
fn ideal_in_shoulder(file: &EwFile) -> Result<Point3<f64>, String> {
    let length = |name: &str| {
        file.metadata.profile[name]
            .as_f64()
            .ok_or_else(|| format!("the EW file's metadata.profile.{name} is not a number"))
    };
    Ok(Point3::new(
        0.0,
        length("forearm_m")?,
        -length("upper_arm_m")?,
    ))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args_os()
        .nth(1)
        .map_or_else(default_ew, PathBuf::from);
    let file = EwFile::read(&path)?;
    let placement = device_from_shoulder(&file)?;
    let start = placement * ideal_in_shoulder(&file)?;
    // The BVH alone: built in milliseconds. `from_file_with(&file,
    // Acceleration::BvhAndSurfaceGrid)` adds the surface grid (faster queries near the surface,
    // a longer build: use a release build for it).
    let ew = ErgonomicWorkspace::from_file(&file)?;
    println!(
        "{}: {} triangles, checksum {}",
        path.file_name().map_or_else(
            || path.display().to_string(),
            |n| n.to_string_lossy().into_owned()
        ),
        ew.triangles().len(),
        file.checksum()
    );
    let (cycles, mut times_ns) = run(&ew, &placement, &start);
    let outside: Vec<&Cycle> = cycles.iter().filter(|c| !c.inside).collect();
    let deepest = cycles
        .iter()
        .max_by(|a, b| a.force_n.norm().total_cmp(&b.force_n.norm()));
    println!(
        "{} cycles at 1 kHz: {} inside the EW, {} outside",
        cycles.len(),
        cycles.len() - outside.len(),
        outside.len()
    );
    if let (Some(first), Some(deepest)) = (outside.first(), deepest) {
        println!(
            "left the EW at {:.3} s, {:.1} mm forward of the start",
            first.time_s,
            (first.handle_in_device_m - start).norm() * 1e3
        );
        println!(
            "farthest out at {:.3} s: {:.1} mm from the EW, guidance force {:.2} N",
            deepest.time_s,
            deepest.distance_m * 1e3,
            deepest.force_n.norm()
        );
    }
    times_ns.sort_unstable();
    let at = |q: f64| {
        let i = ((times_ns.len() - 1) as f64 * q).round();
        times_ns[i as usize]
    };
    println!(
        "query time: median {} ns, p99 {} ns (this machine, this build)",
        at(0.5),
        at(0.99)
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The point of triangle `abc` closest to `p` (Ericson, Real-Time Collision Detection,
    /// 5.1.5), written here so the test does not use ew-query's own.
    fn closest_on_triangle(
        p: &Point3<f64>,
        a: &Point3<f64>,
        b: &Point3<f64>,
        c: &Point3<f64>,
    ) -> Point3<f64> {
        let (ab, ac, ap) = (b - a, c - a, p - a);
        let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
        if d1 <= 0.0 && d2 <= 0.0 {
            return *a;
        }
        let bp = p - b;
        let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
        if d3 >= 0.0 && d4 <= d3 {
            return *b;
        }
        let vc = d1 * d4 - d3 * d2;
        if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
            return a + ab * (d1 / (d1 - d3));
        }
        let cp = p - c;
        let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
        if d6 >= 0.0 && d5 <= d6 {
            return *c;
        }
        let vb = d5 * d2 - d1 * d6;
        if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
            return a + ac * (d2 / (d2 - d6));
        }
        let va = d3 * d6 - d5 * d4;
        if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
            return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
        }
        let denom = 1.0 / (va + vb + vc);
        a + ab * (vb * denom) + ac * (vc * denom)
    }

    /// Inside by ray parity (Möller–Trumbore crossings along a fixed skew direction).
    fn inside_by_parity(p: &Point3<f64>, vertices: &[Point3<f64>], triangles: &[[u32; 3]]) -> bool {
        let dir = Vector3::new(0.5773, 0.5774, 0.5775); // need not be a unit vector
        let mut crossings = 0;
        for t in triangles {
            let [a, b, c] = t.map(|i| vertices[i as usize]);
            let (e1, e2) = (b - a, c - a);
            let h = dir.cross(&e2);
            let det = e1.dot(&h);
            if det.abs() < 1e-15 {
                continue;
            }
            let s = p - a;
            let u = s.dot(&h) / det;
            let q = s.cross(&e1);
            let v = dir.dot(&q) / det;
            let t = e2.dot(&q) / det;
            if (0.0..=1.0).contains(&u) && v >= 0.0 && u + v <= 1.0 && t > 0.0 {
                crossings += 1;
            }
        }
        crossings % 2 == 1
    }

    /// Every 10th cycle of the loop against a brute force over every triangle: the distance to
    /// the surface and the inside test; the loop leaves the EW and comes back.
    #[test]
    fn the_loop_queries_agree_with_a_brute_force_over_the_mesh() {
        let file = EwFile::read(&default_ew()).unwrap();
        let placement = device_from_shoulder(&file).unwrap();
        let start = placement * ideal_in_shoulder(&file).unwrap();
        let ew = ErgonomicWorkspace::from_file(&file).unwrap();
        let (cycles, _) = run(&ew, &placement, &start);
        assert_eq!(cycles.len(), 3001);
        assert!(cycles[0].inside && cycles[3000].inside);
        assert!(
            cycles.iter().any(|c| !c.inside),
            "the handle never left the EW"
        );
        let (vertices, triangles) = (&file.vertices, &file.triangles);
        for c in cycles.iter().step_by(10) {
            let p = placement.inverse_transform_point(&c.handle_in_device_m);
            let nearest = triangles
                .iter()
                .map(|t| {
                    let [a, b, cc] = t.map(|i| vertices[i as usize]);
                    (closest_on_triangle(&p, &a, &b, &cc) - p).norm()
                })
                .fold(f64::INFINITY, f64::min);
            assert!(
                (c.distance_m - nearest).abs() < 1e-9,
                "at {} s: {} vs brute force {nearest}",
                c.time_s,
                c.distance_m
            );
            if nearest > 1e-6 {
                assert_eq!(
                    c.inside,
                    inside_by_parity(&p, vertices, triangles),
                    "at {} s",
                    c.time_s
                );
            }
            // The spring pulls toward the EW, k d up to the device's limit.
            let expected = if c.inside {
                0.0
            } else {
                (STIFFNESS_N_PER_M * nearest).min(MAX_FORCE_N)
            };
            assert!(
                (c.force_n.norm() - expected).abs() < 1e-6,
                "at {} s",
                c.time_s
            );
        }
    }
}
