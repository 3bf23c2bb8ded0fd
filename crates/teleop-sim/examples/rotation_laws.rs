//! Both rotation laws of the proposed controller on the same scripted yaw push, without an
//! operator (docs/teleop-sim.md, "The Fig. 4 preset"): the handle turns to −20° of yaw (beyond
//! the ±15° box) with an unintended 3° of pitch and holds there for 6 s. Writes
//! `fig_rotation_laws.{svg,png}` into DIR and prints the end values.
//!
//! `cargo run --release -p teleop-sim --example rotation_laws -- DIR`
#![allow(clippy::print_stdout, reason = "an example that prints its table")]

use std::path::PathBuf;

use modal_controller::MultimodalSettings;
use nalgebra::Point3;
use teleop_sim::operator::Seating;
use teleop_sim::plots::RotationLawFigure;
use teleop_sim::sim::OperatorEw;
use teleop_sim::study::rotation_law_push;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .map_or_else(|| PathBuf::from("teleop-sim-rotation-laws"), PathBuf::from);
    std::fs::create_dir_all(&out)?;
    let operator = OperatorEw::build_coarse(0.01)?;
    let placed = Seating::default().device_from_shoulder(0.0);
    let (yaw, pitch) = (20f64.to_radians(), 3f64.to_radians());
    let so3 = rotation_law_push(
        &MultimodalSettings::default(),
        &operator,
        &placed,
        Point3::origin(),
        yaw,
        pitch,
        6.0,
    )?;
    let euler = rotation_law_push(
        &MultimodalSettings::thesis(),
        &operator,
        &placed,
        Point3::origin(),
        yaw,
        pitch,
        6.0,
    )?;
    println!("| law | reference yaw (deg) | reference tilt (deg) | tilt of R_ref R_h^-1 (deg) |");
    println!("|---|---:|---:|---:|");
    for (name, samples) in [("SO(3) (default)", &so3), ("thesis Euler (Fig. 4)", &euler)] {
        if let Some(s) = samples.last() {
            println!(
                "| {name} | {:.2} | {:.3} | {:.3} |",
                s.reference_yaw_rad.to_degrees(),
                s.reference_tilt_rad.to_degrees(),
                s.map_tilt_rad.to_degrees()
            );
        }
    }
    let figure = RotationLawFigure {
        title: "one yaw push (handle at -20 deg yaw, 3 deg unintended pitch), both rotation laws",
        laws: vec![
            ("SO(3) law (default)", so3.as_slice()),
            ("thesis Euler law (Fig. 4, preset thesis)", euler.as_slice()),
        ],
    };
    let mut outputs = output_set::OutputSet::new();
    figures::add_svg_and_png(
        &mut outputs,
        &figure,
        &out.join("fig_rotation_laws"),
        (1000, 800),
    )?;
    outputs.commit()?;
    Ok(())
}
