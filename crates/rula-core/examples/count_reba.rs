//! Scores 1,000,000 REBA postures; run under `valgrind --tool=callgrind` to count
//! instructions per score, a figure that does not depend on how loaded the machine is.
//!
//! `cargo build --release -p rula-core --example count_reba && valgrind --tool=callgrind target/release/examples/count_reba`

use rula_core::reba::{RebaPosture, RebaSettings, score_reba};

fn main() {
    let settings = RebaSettings::default();
    let mut sum = 0u64;
    let mut p = RebaPosture::neutral();
    for i in 0..1_000_000u32 {
        p.trunk.flexion_deg = f64::from(i % 90);
        p.right.upper_arm_flexion_deg = f64::from(i % 150) - 30.0;
        p.legs.knee_flexion_deg = f64::from(i % 70);
        p.load.load_kg = f64::from(i % 13);
        sum += u64::from(score_reba(std::hint::black_box(&p), &settings).map_or(0, |s| s.score));
    }
    std::process::exit(i32::from(sum == 0));
}
