//! Replay a recorded RGB-D keypoint sequence to a live RULA (depth-pose):
//! `cargo run --release -p depth-pose-replay [-- SEQUENCE_DIR]`.
//!
//! The sequence (default: `examples/data/depth-pose/`) is what a camera loop hands depth-pose
//! each frame: COCO-17 keypoints from a 2D detector (MMPose JSON, `keypoints/<frame>.json`),
//! the depth image aligned to them (16-bit PNG, `depth/<frame>.png`, 1 mm per unit), the
//! camera's intrinsics (`intrinsics.json`, RealSense's fields), the live settings
//! (`settings.json`), the capture times (`truth.csv`'s `time_s`) and the leader handle's yaw
//! and roll (`handle.csv`), the thesis's wrist input. [`depth_pose::LiveRula::process`] turns
//! each frame into the arm angles, the arm-only RULA, the full RULA where the trunk and neck are
//! seen, and the shoulder pose that places the EW; a value the data do not support is unknown,
//! with its reason. The committed frames come from `depth-pose synth` (a seated stick figure
//! rendered with a D435's noise), whose true angles are in `truth.csv`.
#![allow(clippy::print_stdout, reason = "an example prints its report")]

use std::path::{Path, PathBuf};

use depth_pose::{
    DepthImage, Frame, FrameResult, HandleRotation, Intrinsics, LiveRula, LiveSettings,
    OperatorSelection, mmpose::read_mmpose,
};

/// One row of `truth.csv`: the frame's name, its capture time and the true right-arm angles
/// (pitch, abduction, elbow bend), with whether the camera sees the arm's own surface.
#[derive(Debug, Clone)]
struct TruthRow {
    frame: String,
    time_s: f64,
    right_deg: [f64; 3],
    right_arm_visible: bool,
}

fn default_sequence() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/depth-pose")
}

/// Reads a small CSV with a header line; each row through `parse` (its fields and its line
/// number, for the error).
fn read_rows<T>(
    path: &Path,
    parse: impl Fn(&[&str]) -> Option<T>,
) -> Result<Vec<T>, Box<dyn std::error::Error>> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let mut rows = Vec::new();
    for (index, line) in text.lines().enumerate().skip(1) {
        let fields: Vec<&str> = line.split(',').collect();
        let row = parse(&fields).ok_or_else(|| {
            format!(
                "{}:{}: cannot read the row `{line}`",
                path.display(),
                index + 1
            )
        })?;
        rows.push(row);
    }
    Ok(rows)
}

/// Replays the sequence in `dir`: every frame of `truth.csv`, in order, through one
/// [`LiveRula`]. Returns each frame's row and result.
fn replay(dir: &Path) -> Result<Vec<(TruthRow, FrameResult)>, Box<dyn std::error::Error>> {
    let intrinsics_path = dir.join("intrinsics.json");
    let intrinsics = Intrinsics::from_json_str(
        &std::fs::read_to_string(&intrinsics_path)
            .map_err(|e| format!("cannot read {}: {e}", intrinsics_path.display()))?,
    )?;
    let settings_path = dir.join("settings.json");
    let settings: LiveSettings = serde_json::from_str(
        &std::fs::read_to_string(&settings_path)
            .map_err(|e| format!("cannot read {}: {e}", settings_path.display()))?,
    )
    .map_err(|e| format!("{}: {e}", settings_path.display()))?;
    let truth = read_rows(&dir.join("truth.csv"), |f| {
        Some(TruthRow {
            frame: (*f.first()?).to_owned(),
            time_s: f.get(1)?.parse().ok()?,
            right_deg: [
                f.get(2)?.parse().ok()?,
                f.get(3)?.parse().ok()?,
                f.get(4)?.parse().ok()?,
            ],
            right_arm_visible: f.get(5)?.parse().ok()?,
        })
    })?;
    let handle = read_rows(&dir.join("handle.csv"), |f| {
        Some((
            (*f.first()?).to_owned(),
            HandleRotation {
                yaw_deg: f.get(1)?.parse().ok()?,
                roll_deg: f.get(2)?.parse().ok()?,
            },
        ))
    })?;
    let (width, height) = (intrinsics.width, intrinsics.height);
    let mut live = LiveRula::new(intrinsics, settings)?;
    let mut out = Vec::with_capacity(truth.len());
    for row in truth {
        let people = read_mmpose(&dir.join("keypoints").join(format!("{}.json", row.frame)))?;
        let instances: Vec<_> = people.into_iter().flat_map(|f| f.instances).collect();
        let operator = OperatorSelection::default().select(&instances);
        let depth = DepthImage::read_png_sized(
            &dir.join("depth").join(format!("{}.png", row.frame)),
            width,
            height,
            0.001,
        )?;
        let rotation = handle.iter().find(|(f, _)| *f == row.frame).map(|h| h.1);
        let result = live.process(&Frame {
            time_s: row.time_s,
            keypoints: operator.map(|o| &o.keypoints),
            depth: depth.view(),
            handle: rotation,
        });
        out.push((row, result));
    }
    Ok(out)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args_os()
        .nth(1)
        .map_or_else(default_sequence, PathBuf::from);
    let frames = replay(&dir)?;
    println!("frame          time_s  right arm: pitch abduction elbow (deg)  arm RULA  full RULA");
    for (row, result) in &frames {
        let arm = &result.right;
        let mut angles = arm.angles.known().map_or_else(
            || {
                format!(
                    "unknown: {}",
                    arm.angles
                        .reason()
                        .map(ToString::to_string)
                        .unwrap_or_default()
                )
            },
            |a| {
                format!(
                    "{:5.1} {:9.1} {:5.1} (true {:.1} {:.1} {:.1})",
                    a.pitch_deg,
                    a.abduction_deg,
                    a.elbow_bend_deg,
                    row.right_deg[0],
                    row.right_deg[1],
                    row.right_deg[2]
                )
            },
        );
        if !row.right_arm_visible {
            angles.push_str(" [the arm's own surface is hidden]");
        }
        println!(
            "{}  {:.3}  {angles}  {}  {}",
            row.frame,
            row.time_s,
            arm.arm_rula.known().map_or_else(
                || format!(
                    "unknown ({})",
                    arm.arm_rula
                        .reason()
                        .map(ToString::to_string)
                        .unwrap_or_default()
                ),
                |r| r.score.to_string()
            ),
            arm.full_rula.known().map_or_else(
                || format!(
                    "unknown ({})",
                    arm.full_rula
                        .reason()
                        .map(ToString::to_string)
                        .unwrap_or_default()
                ),
                |r| r.score.to_string()
            ),
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use depth_pose::rula_core::arm::{ArmPosture, score_arm};

    /// The replayed angles against the synthetic truth (the renderer's skeleton, not the
    /// estimator); the live arm RULA is rula-core's score of the estimated elbow and wrist
    /// with this frame's handle rotation from `handle.csv` (the wrist input reaches the score).
    #[test]
    fn the_replay_recovers_the_true_angles_and_scores_them() {
        let dir = default_sequence();
        let frames = replay(&dir).unwrap();
        let settings: LiveSettings =
            serde_json::from_str(&std::fs::read_to_string(dir.join("settings.json")).unwrap())
                .unwrap();
        let handle = std::fs::read_to_string(dir.join("handle.csv")).unwrap();
        assert_eq!(frames.len(), 4);
        let mut checked = 0;
        for (row, result) in &frames {
            let arm = &result.right;
            let Some(a) = arm.angles.known() else {
                assert!(!row.right_arm_visible, "{}: visible but unknown", row.frame);
                continue;
            };
            if row.right_arm_visible {
                checked += 1;
                let estimated = [a.pitch_deg, a.abduction_deg, a.elbow_bend_deg];
                for (k, name) in ["pitch", "abduction", "elbow bend"].iter().enumerate() {
                    let error = (estimated[k] - row.right_deg[k]).abs();
                    // depth-pose meets 3° on a held posture (crates/depth-pose/tests); here the
                    // elbow bends at 36°/s from the first frame and the One Euro filter lags.
                    assert!(error < 6.0, "{}: {name} off by {error:.2} deg", row.frame);
                }
            }
            if let (Some(rula), Some(e), Some(w)) = (
                arm.arm_rula.known(),
                arm.elbow_in_shoulder_m.known(),
                arm.wrist_in_shoulder_m.known(),
            ) {
                let line = handle
                    .lines()
                    .find(|l| l.starts_with(&format!("{},", row.frame)))
                    .unwrap();
                let f: Vec<f64> = line
                    .split(',')
                    .skip(1)
                    .map(|v| v.parse().unwrap())
                    .collect();
                let posture = ArmPosture::try_new(*e, *w, f[0], f[1]).unwrap();
                assert_eq!(
                    rula.score,
                    score_arm(&posture, &settings.arm).score,
                    "{}",
                    row.frame
                );
            }
        }
        assert!(
            checked >= 3,
            "only {checked} frames with the right arm in view"
        );
    }
}
