//! How far from the rest point the conventional (1:1) operator must move the handle to score a
//! given arm-only RULA: for the default seating and arm, the nearest handle position (device
//! frame, 1 cm grid within `RADIUS_M` of the workspace centre) of each score, with the handle
//! level and with it yawed 90° (the thesis task's rotation). docs/teleop-sim.md, "Targets A
//! and B", quotes its output.
//!
//! `cargo run --release -p teleop-sim --example conventional_reach [RADIUS_M]` (default 0.3).
#![allow(clippy::print_stdout, reason = "an example that prints its table")]

use std::collections::BTreeMap;

use nalgebra::Point3;
use teleop_sim::operator::{ArmModel, ArmSettings, Seating};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let radius_m: f64 = std::env::args()
        .nth(1)
        .map_or(Ok(0.3), |a| a.parse())
        .map_err(|e| format!("RADIUS_M: {e}"))?;
    if !(0.01..=1.0).contains(&radius_m) {
        return Err(format!("RADIUS_M {radius_m} out of range: allowed 0.01 to 1 m").into());
    }
    // Optional second argument: a natural elbow at this swivel (degrees, positive outward)
    // instead of the RULA-minimising one.
    let natural_deg: Option<f64> = std::env::args()
        .nth(2)
        .map(|a| a.parse())
        .transpose()
        .map_err(|e| format!("NATURAL_SWIVEL_DEG: {e}"))?;
    if let Some(v) = natural_deg.filter(|v| !(-180.0..=180.0).contains(v)) {
        return Err(format!("NATURAL_SWIVEL_DEG {v} out of range: allowed -180 to 180").into());
    }
    let arm = ArmModel::new(
        ArmSettings {
            preferred_swivel_rad: natural_deg.unwrap_or(0.0).to_radians(),
            minimise_rula: natural_deg.is_none(),
            ..ArmSettings::default()
        },
        rula_core::arm::ArmRulaSettings::default(),
    )?;
    let device_from_shoulder = Seating::default().device_from_shoulder(0.0);
    let step_m = 0.01;
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        reason = "at most 100 steps"
    )]
    let n = (radius_m / step_m).round() as i32;
    println!(
        "| handle yaw (deg) | RULA | nearest handle position (mm) | distance from rest (mm) |"
    );
    println!("|---:|---:|---|---:|");
    for yaw_deg in [0.0, 90.0] {
        let mut nearest: BTreeMap<u8, (Point3<f64>, f64)> = BTreeMap::new();
        for i in -n..=n {
            for j in -n..=n {
                for k in -n..=n {
                    let p = Point3::new(f64::from(i), f64::from(j), f64::from(k)) * step_m;
                    let d = p.coords.norm();
                    if d > radius_m {
                        continue;
                    }
                    let wrist =
                        arm.wrist_for_handle(&device_from_shoulder.inverse_transform_point(&p));
                    let pose = arm.solve(&wrist, yaw_deg, 0.0)?;
                    if !pose.within_reach {
                        continue;
                    }
                    let entry = nearest.entry(pose.rula.score).or_insert((p, f64::INFINITY));
                    if d < entry.1 {
                        *entry = (p, d);
                    }
                }
            }
        }
        for (score, (p, d)) in &nearest {
            println!(
                "| {yaw_deg:.0} | {score} | ({:.0}, {:.0}, {:.0}) | {:.0} |",
                p.x * 1e3,
                p.y * 1e3,
                p.z * 1e3,
                d * 1e3
            );
        }
    }
    Ok(())
}
