//! Fuzzes mesh validation and the query structure directly: bytes become a small mesh on a
//! coarse lattice (so that shared vertices and closed surfaces are common), which must either be
//! rejected with an error or answer queries with finite, consistent results.

#![no_main]

use ew_query::ErgonomicWorkspace;
use ew_query::nalgebra::Point3;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&vertex_count, rest)) = data.split_first() else {
        return;
    };
    let vertex_count = usize::from(vertex_count % 64) + 1;
    if rest.len() < 3 * vertex_count {
        return;
    }
    let (coordinates, indices) = rest.split_at(3 * vertex_count);
    let vertices: Vec<Point3<f64>> = coordinates
        .chunks_exact(3)
        .map(|c| Point3::new(f64::from(c[0] % 8), f64::from(c[1] % 8), f64::from(c[2] % 8)) * 0.05)
        .collect();
    let triangles: Vec<[u32; 3]> = indices
        .chunks_exact(3)
        .map(|t| [0, 1, 2].map(|i| u32::from(t[i]) % (vertex_count as u32 + 1)))
        .collect();
    let Ok(ew) = ErgonomicWorkspace::from_mesh(vertices, triangles) else {
        return;
    };
    let (min, max) = ew.aabb();
    for k in 0..27u32 {
        let f = |i: u32, lo: f64, hi: f64| lo - 0.1 + (hi - lo + 0.2) * f64::from(i) / 2.0;
        let p = Point3::new(f(k % 3, min.x, max.x), f(k / 3 % 3, min.y, max.y), f(k / 9, min.z, max.z));
        let q = ew.query(&p);
        assert!(q.distance_m.is_finite() && q.distance_m >= 0.0);
        assert_eq!(q.signed_distance_m < 0.0, q.inside && q.distance_m > 0.0);
        assert!((q.outward_normal.norm() - 1.0).abs() < 1e-9);
    }
});
