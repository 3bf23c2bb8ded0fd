//! One CSV row per frame: the columns the `depth-pose` CLI writes (and a ROS node may log).
//!
//! Unknown values are empty cells; each group has a `*_reason` column saying why.
//! Angles in degrees, lengths in metres, the shoulder pose as `camera_from_shoulder`
//! (translation and unit quaternion `w, x, y, z`).

use std::fmt::Write as _;

use crate::estimate::Estimate;
use crate::live::{ArmResult, FrameResult};
use rula_core::rula::RulaScore;

const ARM_COLUMNS: [&str; 18] = [
    "pitch_deg",
    "abduction_deg",
    "elbow_bend_deg",
    "wrist_x_m",
    "angles_reason",
    "upper_arm",
    "lower_arm",
    "arm_rula",
    "arm_rula_reason",
    "full_rula",
    "full_rula_reason",
    "shoulder_x_m",
    "shoulder_y_m",
    "shoulder_z_m",
    "shoulder_qw",
    "shoulder_qx",
    "shoulder_qy",
    "shoulder_qz",
];

/// The column names.
#[must_use]
pub fn csv_header() -> Vec<String> {
    let mut h = vec!["frame".to_owned(), "time_s".to_owned()];
    for side in ["right", "left"] {
        h.extend(ARM_COLUMNS.iter().map(|c| format!("{side}_{c}")));
    }
    for part in ["trunk", "neck"] {
        for c in ["flexion_deg", "side_bend_deg", "twist_deg", "reason"] {
            h.push(format!("{part}_{c}"));
        }
    }
    h.push("occluded_keypoints".to_owned());
    for side in ["right", "left"] {
        h.extend(FULL_RULA_PARTS.iter().map(|c| format!("{side}_full_{c}")));
    }
    h
}

/// The full RULA's parts written after the `occluded_keypoints` column, per arm
/// (`right_full_upper_arm`, ...): rula-core's [`RulaScore`] fields of that name; empty while
/// the arm's full RULA is unknown (its `*_full_rula_reason` says why).
pub const FULL_RULA_PARTS: [&str; 9] = [
    "upper_arm",
    "lower_arm",
    "wrist",
    "wrist_twist",
    "table_a",
    "neck",
    "trunk",
    "legs",
    "table_b",
];

fn full_rula_part_cells(score: Option<&RulaScore>, out: &mut Vec<String>) {
    match score {
        Some(r) => out.extend(
            [
                r.upper_arm.total,
                r.lower_arm.total,
                r.wrist.total,
                r.wrist_twist,
                r.table_a,
                r.neck.total,
                r.trunk.total,
                r.legs,
                r.table_b,
            ]
            .iter()
            .map(ToString::to_string),
        ),
        None => out.extend(std::iter::repeat_n(String::new(), FULL_RULA_PARTS.len())),
    }
}

/// The keypoints found self-occluded in this frame ([`crate::KeypointMiss::Occluded`]).
#[must_use]
pub fn occluded_joints(result: &FrameResult) -> Vec<crate::Joint> {
    crate::Joint::ALL
        .into_iter()
        .filter(|j| {
            matches!(
                result.joints[j.index()].reason(),
                Some(crate::Unknown::Keypoint {
                    miss: crate::KeypointMiss::Occluded { .. },
                    ..
                })
            )
        })
        .collect()
}

fn num(v: f64, decimals: usize) -> String {
    let mut s = String::new();
    let _ = write!(s, "{v:.decimals$}");
    s
}

fn reason<T>(e: &Estimate<T>) -> String {
    e.reason().map(ToString::to_string).unwrap_or_default()
}

fn arm_cells(arm: &ArmResult, out: &mut Vec<String>) {
    match arm.angles.known() {
        Some(a) => out.extend([
            num(a.pitch_deg, 2),
            num(a.abduction_deg, 2),
            num(a.elbow_bend_deg, 2),
            num(a.wrist_x_m, 4),
        ]),
        None => out.extend(std::iter::repeat_n(String::new(), 4)),
    }
    out.push(reason(&arm.angles));
    out.push(
        arm.upper_arm
            .known()
            .map(|s| s.total.to_string())
            .unwrap_or_default(),
    );
    out.push(
        arm.lower_arm
            .known()
            .map(|s| s.total.to_string())
            .unwrap_or_default(),
    );
    out.push(
        arm.arm_rula
            .known()
            .map(|s| s.score.to_string())
            .unwrap_or_default(),
    );
    out.push(reason(&arm.arm_rula));
    out.push(
        arm.full_rula
            .known()
            .map(|s| s.score.to_string())
            .unwrap_or_default(),
    );
    out.push(reason(&arm.full_rula));
    match arm.camera_from_shoulder.known() {
        Some(p) => {
            let t = p.translation.vector;
            let q = p.rotation.quaternion();
            out.extend([
                num(t.x, 4),
                num(t.y, 4),
                num(t.z, 4),
                num(q.w, 6),
                num(q.i, 6),
                num(q.j, 6),
                num(q.k, 6),
            ]);
        }
        None => out.extend(std::iter::repeat_n(String::new(), 7)),
    }
}

/// The cells of one frame, in [`csv_header`]'s order.
#[must_use]
pub fn csv_record(frame: &str, result: &FrameResult) -> Vec<String> {
    let mut out = Vec::with_capacity(2 + 2 * ARM_COLUMNS.len() + 9 + 2 * FULL_RULA_PARTS.len());
    out.push(frame.to_owned());
    out.push(num(result.time_s, 6));
    arm_cells(&result.right, &mut out);
    arm_cells(&result.left, &mut out);
    match result.trunk.known() {
        Some(t) => out.extend([
            num(t.flexion_deg, 2),
            num(t.side_bend_deg, 2),
            num(t.twist_deg, 2),
        ]),
        None => out.extend(std::iter::repeat_n(String::new(), 3)),
    }
    out.push(reason(&result.trunk));
    match result.neck.known() {
        Some(n) => out.extend([
            num(n.flexion_deg, 2),
            num(n.side_bend_deg, 2),
            num(n.twist_deg, 2),
        ]),
        None => out.extend(std::iter::repeat_n(String::new(), 3)),
    }
    out.push(reason(&result.neck));
    out.push(
        occluded_joints(result)
            .iter()
            .map(|j| j.name())
            .collect::<Vec<_>>()
            .join(";"),
    );
    full_rula_part_cells(result.right.full_rula.known(), &mut out);
    full_rula_part_cells(result.left.full_rula.known(), &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimate::Unknown;

    #[test]
    fn a_record_has_a_cell_per_column_and_unknowns_are_empty_with_a_reason() {
        let r = FrameResult::all_unknown(
            1.5,
            &Unknown::InvalidFrame {
                what: "no person detected",
            },
        );
        let header = csv_header();
        let row = csv_record("frame_000001", &r);
        assert_eq!(header.len(), row.len());
        let at = |name: &str| row[header.iter().position(|h| h == name).unwrap()].clone();
        assert_eq!(at("time_s"), "1.500000");
        assert_eq!(at("right_arm_rula"), "");
        assert_eq!(
            at("right_arm_rula_reason"),
            "invalid frame: no person detected"
        );
        assert_eq!(at("neck_reason"), "invalid frame: no person detected");
    }
}
