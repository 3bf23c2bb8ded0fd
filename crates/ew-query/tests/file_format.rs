//! The EW file format: round trip, checksum by an independent implementation, and rejection of
//! every kind of bad file with the reason named.

#![allow(clippy::unwrap_used, reason = "tests: a panic is the failure report")]

mod support;

use ew_query::nalgebra::Point3;
use ew_query::shapes::{self, BlobSettings};
use ew_query::{EwError, EwFile, EwMetadata, Fidelity};

fn metadata() -> EwMetadata {
    EwMetadata {
        builder: "ew-query tests".to_owned(),
        created_by: "file_format.rs".to_owned(),
        resolution_m: 0.005,
        profile: serde_json::json!({ "upper_arm_m": 0.30, "forearm_m": 0.29, "arm": "right" }),
        fidelity: Some(Fidelity {
            recall: 0.999,
            precision: 0.995,
            hausdorff_m: 0.003,
        }),
    }
}

fn small_file() -> EwFile {
    let (vertices, triangles) = shapes::blob(&BlobSettings {
        subdivisions: 3,
        ..BlobSettings::default()
    });
    EwFile {
        metadata: metadata(),
        vertices,
        triangles,
    }
}

/// FNV-1a written out here from the format document, not taken from the crate.
fn reference_checksum(vertices: &[Point3<f64>], triangles: &[[u32; 3]]) -> String {
    let mut bytes = Vec::new();
    for p in vertices {
        for c in [p.x, p.y, p.z] {
            bytes.extend_from_slice(&c.to_le_bytes());
        }
    }
    for t in triangles {
        for i in t {
            bytes.extend_from_slice(&i.to_le_bytes());
        }
    }
    let mut hash: u64 = 14_695_981_039_346_656_037;
    for b in bytes {
        hash ^= u64::from(b);
        hash = hash.wrapping_mul(1_099_511_628_211);
    }
    format!("fnv1a64:{hash:016x}")
}

#[test]
fn fnv1a_matches_the_format_document() {
    // FNV-1a 64 of the empty input is the offset basis.
    assert_eq!(ew_query::checksum(&[], &[]), 0xcbf2_9ce4_8422_2325);
    let (vertices, triangles) = shapes::blob(&BlobSettings {
        subdivisions: 2,
        ..BlobSettings::default()
    });
    assert_eq!(
        ew_query::checksum_string(&vertices, &triangles),
        reference_checksum(&vertices, &triangles)
    );
    assert_eq!(
        ew_query::checksum_string(&[], &[[0x61, 0, 7]]),
        reference_checksum(&[], &[[0x61, 0, 7]])
    );
}

#[test]
fn round_trip_is_exact_and_checksum_is_independent() {
    let file = small_file();
    let bytes = file.to_vec().unwrap();
    let text = String::from_utf8(bytes.clone()).unwrap();
    assert!(text.contains(&reference_checksum(&file.vertices, &file.triangles)));
    let json: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
    assert_eq!(json["format"], "ergonomic-workspace");
    assert_eq!(json["version"], 1);
    assert_eq!(json["frame"], "shoulder");
    assert_eq!(json["units"], "m");
    assert_eq!(
        json["vertices"].as_array().unwrap().len(),
        file.vertices.len()
    );
    let back = EwFile::from_slice(&bytes).unwrap();
    assert_eq!(back, file, "bit-exact round trip");
}

#[test]
fn write_is_atomic_and_read_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ew.json");
    small_file().write(&path).unwrap();
    assert_eq!(EwFile::read(&path).unwrap(), small_file());
    let leftovers: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(leftovers.len(), 1, "no temporary file left behind");

    // An invalid EW is never written, and an existing file is left alone.
    let mut bad = small_file();
    bad.triangles.pop();
    let err = bad.write(&path).unwrap_err();
    assert!(err.to_string().contains("ew.json"), "{err}");
    assert_eq!(EwFile::read(&path).unwrap(), small_file());

    let missing = dir.path().join("missing.json");
    let err = EwFile::read(&missing).unwrap_err();
    assert!(matches!(err, EwError::InFile { .. }));
    assert!(err.to_string().contains("missing.json"), "{err}");
    // The message holds the reason, so the error does not also return it as its source
    // (a printed chain would say it twice).
    let reason = std::fs::read(&missing).unwrap_err().to_string();
    assert!(err.to_string().contains(&reason), "{err}");
    assert!(std::error::Error::source(&err).is_none());
}

fn reencode(mutate: impl FnOnce(&mut serde_json::Value)) -> Vec<u8> {
    let mut json: serde_json::Value =
        serde_json::from_slice(&small_file().to_vec().unwrap()).unwrap();
    mutate(&mut json);
    serde_json::to_vec(&json).unwrap()
}

/// Sets the checksum to what the mesh in the JSON gives, so that later checks are reached.
fn fix_checksum(json: &mut serde_json::Value) {
    let vertices: Vec<Point3<f64>> = json["vertices"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| {
            Point3::new(
                v[0].as_f64().unwrap(),
                v[1].as_f64().unwrap(),
                v[2].as_f64().unwrap(),
            )
        })
        .collect();
    let triangles: Vec<[u32; 3]> = json["triangles"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| [0, 1, 2].map(|i| t[i].as_u64().unwrap() as u32))
        .collect();
    json["checksum"] = reference_checksum(&vertices, &triangles).into();
}

#[test]
fn bad_files_are_rejected_with_the_reason() {
    let err = EwFile::from_slice(b"{ not json").unwrap_err();
    assert!(matches!(err, EwError::Json { line: 1, .. }), "{err}");
    // The place is given once (serde_json appends its own " at line 1 column 3").
    assert_eq!(err.to_string().matches("line 1").count(), 1, "{err}");

    let err = EwFile::from_slice(&reencode(|j| j["format"] = "stl".into())).unwrap_err();
    assert!(
        matches!(
            err,
            EwError::Header {
                field: "format",
                ..
            }
        ),
        "{err}"
    );
    let err = EwFile::from_slice(&reencode(|j| j["version"] = 2.into())).unwrap_err();
    assert!(
        matches!(
            err,
            EwError::UnsupportedVersion {
                found: 2,
                supported: 1
            }
        ),
        "{err}"
    );
    let err = EwFile::from_slice(&reencode(|j| j["frame"] = "device".into())).unwrap_err();
    assert!(
        matches!(err, EwError::Header { field: "frame", .. }),
        "{err}"
    );
    let err = EwFile::from_slice(&reencode(|j| j["units"] = "mm".into())).unwrap_err();
    assert!(
        matches!(err, EwError::Header { field: "units", .. }),
        "{err}"
    );
    let err = EwFile::from_slice(&reencode(|j| j["extra"] = 1.into())).unwrap_err();
    assert!(matches!(err, EwError::Json { .. }), "{err}");

    // One coordinate nudged by one ulp: the checksum catches it.
    let err = EwFile::from_slice(&reencode(|j| {
        let x = j["vertices"][3][0].as_f64().unwrap();
        j["vertices"][3][0] = f64::from_bits(x.to_bits() + 1).into();
    }))
    .unwrap_err();
    assert!(matches!(err, EwError::Checksum { .. }), "{err}");

    let err = EwFile::from_slice(&reencode(|j| {
        j["metadata"]["resolution_m"] = (-1.0).into();
    }))
    .unwrap_err();
    assert!(
        matches!(
            err,
            EwError::Metadata {
                field: "resolution_m",
                ..
            }
        ),
        "{err}"
    );
    let err = EwFile::from_slice(&reencode(|j| {
        j["metadata"]["fidelity"]["recall"] = 1.5.into();
    }))
    .unwrap_err();
    assert!(
        matches!(
            err,
            EwError::Metadata {
                field: "fidelity.recall",
                ..
            }
        ),
        "{err}"
    );

    // Mesh problems, each with a correct checksum so that validation is what rejects them.
    let err = EwFile::from_slice(&reencode(|j| {
        j["triangles"][5][1] = 100_000.into();
        fix_checksum(j);
    }))
    .unwrap_err();
    assert!(
        matches!(
            err,
            EwError::IndexOutOfRange {
                triangle: 5,
                index: 100_000,
                ..
            }
        ),
        "{err}"
    );
    let err = EwFile::from_slice(&reencode(|j| {
        j["triangles"].as_array_mut().unwrap().remove(7);
        fix_checksum(j);
    }))
    .unwrap_err();
    assert!(matches!(err, EwError::OpenEdge { .. }), "{err}");
    let err = EwFile::from_slice(&reencode(|j| {
        let t = j["triangles"][4].clone();
        j["triangles"][4] = serde_json::json!([t[0], t[2], t[1]]);
        fix_checksum(j);
    }))
    .unwrap_err();
    assert!(
        matches!(err, EwError::InconsistentOrientation { .. }),
        "{err}"
    );
    let err = EwFile::from_slice(&reencode(|j| {
        for t in j["triangles"].as_array_mut().unwrap() {
            *t = serde_json::json!([t[0], t[2], t[1]]);
        }
        fix_checksum(j);
    }))
    .unwrap_err();
    assert!(
        matches!(err, EwError::InwardOrientation { triangle: 0, .. }),
        "{err}"
    );
    let err = EwFile::from_slice(&reencode(|j| {
        j["vertices"][2][1] = 1e7.into();
        fix_checksum(j);
    }))
    .unwrap_err();
    assert!(
        matches!(
            err,
            EwError::BadCoordinate {
                vertex: 2,
                axis: 1,
                ..
            }
        ),
        "{err}"
    );
    let err = EwFile::from_slice(&reencode(|j| {
        j["vertices"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!([0.0, 0.0, 0.0]));
        fix_checksum(j);
    }))
    .unwrap_err();
    assert!(matches!(err, EwError::IsolatedVertex { .. }), "{err}");
}

#[test]
fn mesh_validation_names_each_defect() {
    use ew_query::ErgonomicWorkspace;
    let cube = || shapes::axis_aligned_box(Point3::new(0.0, 0.0, 0.0), Point3::new(1.0, 1.0, 1.0));
    assert!(ErgonomicWorkspace::from_mesh(cube().0, cube().1).is_ok());

    let (mut v, t) = cube();
    v[3].x = f64::NAN;
    assert!(matches!(
        ErgonomicWorkspace::from_mesh(v, t),
        Err(EwError::BadCoordinate {
            vertex: 3,
            axis: 0,
            ..
        })
    ));

    let (v, mut t) = cube();
    t[2] = [4, 4, 6];
    assert!(matches!(
        ErgonomicWorkspace::from_mesh(v, t),
        Err(EwError::DegenerateTriangle { triangle: 2, .. })
    ));

    // Collinear corners: zero area without a repeated index.
    let (mut v, t) = cube();
    v.push(Point3::new(0.5, 0.0, 0.0));
    let mut t2 = t.clone();
    t2.push([0, 8, 1]);
    assert!(matches!(
        ErgonomicWorkspace::from_mesh(v, t2),
        Err(EwError::DegenerateTriangle { triangle: 12, .. })
    ));

    assert!(matches!(
        ErgonomicWorkspace::from_mesh(cube().0, cube().1[..3].to_vec()),
        Err(EwError::TooFewTriangles {
            count: 3,
            minimum: 4
        })
    ));

    // Two cubes sharing one corner vertex: closed and edge-manifold, but a pinched vertex.
    let (mut v, mut t) = cube();
    let (v2, t2) = shapes::axis_aligned_box(Point3::new(1.0, 1.0, 1.0), Point3::new(2.0, 2.0, 2.0));
    let offset = v.len() as u32;
    v.extend(v2.iter().skip(1));
    // The second cube's vertex 0 is (1, 1, 1), the first cube's vertex 7.
    let remap = |i: u32| if i == 0 { 7 } else { i - 1 + offset };
    t.extend(t2.iter().map(|tri| tri.map(remap)));
    let err = ErgonomicWorkspace::from_mesh(v, t).unwrap_err();
    assert!(
        matches!(err, EwError::NonManifoldVertex { vertex: 7, fans: 2 }),
        "{err}"
    );

    // Three cubes around one edge make a non-manifold edge (and duplicated faces here).
    let (mut v, mut t) = cube();
    t.extend(cube().1.iter().copied());
    let err = ErgonomicWorkspace::from_mesh(v.clone(), t.clone()).unwrap_err();
    assert!(
        matches!(
            err,
            EwError::NonManifoldEdge {
                triangle_count: 4,
                ..
            }
        ),
        "{err}"
    );
    v.clear();
    assert!(ErgonomicWorkspace::from_mesh(v, t).is_err());
}
