//! Fuzzes the EW file loader: any bytes either load into a valid workspace or give an error,
//! never a panic or unbounded allocation.
//!
//! Random bytes almost never carry a matching checksum, which would stop the fuzzer at the
//! checksum test; so every input that is JSON with `vertices` and `triangles` arrays is also
//! retried with its checksum recomputed, which sends it through the mesh validation.

#![no_main]

use ew_query::nalgebra::Point3;
use ew_query::{ErgonomicWorkspace, EwFile};
use libfuzzer_sys::fuzz_target;

fn exercise(bytes: &[u8]) {
    let Ok(file) = EwFile::from_slice(bytes) else {
        return;
    };
    // A file that loads must write, reload identically and build a workspace.
    let written = file.to_vec().expect("a loaded file writes");
    let reloaded = EwFile::from_slice(&written).expect("a written file loads");
    assert_eq!(reloaded, file);
    let ew = ErgonomicWorkspace::from_file(&file).expect("a loaded file builds");
    let (min, max) = ew.aabb();
    for p in [min, max, nalgebra_center(min, max), Point3::origin()] {
        let q = ew.query(&p);
        assert!(q.distance_m.is_finite() && q.distance_m >= 0.0);
        assert!((q.outward_normal.norm() - 1.0).abs() < 1e-9);
    }
}

fn nalgebra_center(a: Point3<f64>, b: Point3<f64>) -> Point3<f64> {
    Point3::from((a.coords + b.coords) * 0.5)
}

/// Reads `vertices` and `triangles` the way the format does, leniently.
fn mesh_of(json: &serde_json::Value) -> Option<(Vec<Point3<f64>>, Vec<[u32; 3]>)> {
    let vertices = json.get("vertices")?.as_array()?;
    let triangles = json.get("triangles")?.as_array()?;
    let vertices = vertices
        .iter()
        .map(|v| {
            let v = v.as_array()?;
            Some(Point3::new(v.first()?.as_f64()?, v.get(1)?.as_f64()?, v.get(2)?.as_f64()?))
        })
        .collect::<Option<Vec<_>>>()?;
    let triangles = triangles
        .iter()
        .map(|t| {
            let t = t.as_array()?;
            let index = |i: usize| t.get(i)?.as_u64().and_then(|x| u32::try_from(x).ok());
            Some([index(0)?, index(1)?, index(2)?])
        })
        .collect::<Option<Vec<_>>>()?;
    Some((vertices, triangles))
}

fuzz_target!(|data: &[u8]| {
    exercise(data);
    if let Ok(mut json) = serde_json::from_slice::<serde_json::Value>(data) {
        if let Some((vertices, triangles)) = mesh_of(&json) {
            json["checksum"] = ew_query::checksum_string(&vertices, &triangles).into();
            if let Ok(patched) = serde_json::to_vec(&json) {
                exercise(&patched);
            }
        }
    }
});
