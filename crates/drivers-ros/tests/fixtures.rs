//! The fixtures of the ROS integration tests (`ci/ros-integration.sh`), checked against the
//! formulas that make them. `DRIVERS_ROS_WRITE_FIXTURES=1 cargo test -p drivers-ros --test
//! fixtures` rewrites them.

use std::path::PathBuf;

use drivers_ros::leader_sim::LeaderLog;
use ew_query::nalgebra::Point3;
use ew_query::{ErgonomicWorkspace, EwFile, EwMetadata, shapes};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

fn write_requested() -> bool {
    std::env::var_os("DRIVERS_ROS_WRITE_FIXTURES").is_some()
}

/// A 10 cm cube centred on the shoulder frame's origin: the EW of the integration tests (with
/// the default identity `~shoulder_in_device`, centred on the device's origin too).
fn box_ew() -> EwFile {
    let (vertices, triangles) = shapes::axis_aligned_box(
        Point3::new(-0.05, -0.05, -0.05),
        Point3::new(0.05, 0.05, 0.05),
    );
    EwFile {
        metadata: EwMetadata {
            builder: "drivers-ros tests/fixtures.rs".to_owned(),
            created_by: "drivers-ros integration-test fixture: a 10 cm cube".to_owned(),
            resolution_m: 0.01,
            profile: serde_json::Value::Null,
            fidelity: None,
        },
        vertices,
        triangles,
    }
}

/// 2.2 s at 500 Hz inside the cube and the ±15° box: 0.2 s at rest, then x = 3 cm sin(πt),
/// y = 1 cm sin(πt), yaw = 10° sin(πt) for t from 0 to 2 s.
fn leader_log_csv() -> String {
    let mut out = String::from("time_s,x_m,y_m,z_m,qx,qy,qz,qw\n");
    for i in 0..1100_u32 {
        let t = f64::from(i) * 2e-3 - 0.2;
        let s = (std::f64::consts::PI * t.max(0.0)).sin();
        let half_yaw = 0.5 * 10f64.to_radians() * s;
        out.push_str(&format!(
            "{:.3},{:.9},{:.9},0,0,0,{:.12},{:.12}\n",
            t + 0.2,
            0.03 * s,
            0.01 * s,
            half_yaw.sin(),
            half_yaw.cos()
        ));
    }
    out
}

#[test]
fn the_ew_fixture_is_the_cube_and_valid() {
    let path = fixture("ew_box.json");
    if write_requested() {
        box_ew().write(&path).unwrap();
    }
    let file = EwFile::read(&path).unwrap();
    assert_eq!(file.vertices, box_ew().vertices);
    let ew = ErgonomicWorkspace::from_file(&file).unwrap();
    assert!((ew.volume_m3() - 1e-3).abs() < 1e-12);
    assert!(ew.query(&Point3::origin()).inside);
    assert!(!ew.query(&Point3::new(0.08, 0.0, 0.0)).inside);
}

#[test]
fn the_leader_log_fixture_is_the_formula() {
    let path = fixture("leader_log.csv");
    if write_requested() {
        std::fs::write(&path, leader_log_csv()).unwrap();
    }
    assert_eq!(std::fs::read_to_string(&path).unwrap(), leader_log_csv());
    let log = LeaderLog::read(&path).unwrap();
    assert_eq!(log.samples().len(), 1100);
    assert!((log.duration_s() - 2.198).abs() < 1e-12);
}
