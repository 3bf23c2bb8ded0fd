//! The per-frame CSV of a scored recording: one definition of its columns and rows, shared by
//! the `mvnx score` command and the Python package.
//!
//! ```
//! use mvnx::frames_csv::{CSV_HEADER, columns};
//!
//! assert!(CSV_HEADER.starts_with("frame_index,time_s,reba,risk,"));
//! assert_eq!(columns().count(), 49);
//! ```

use std::io::Write;

use rula_core::reba::WorseSide;

use crate::FrameScore;
use crate::summary::{risk_name, side_score};

/// The header row (without the line end): the column names, comma-separated.
pub const CSV_HEADER: &str = "frame_index,time_s,reba,risk,worse_side,left_reba,right_reba,\
score_a,table_a,load,neck,neck_base,trunk,trunk_base,legs,legs_base,legs_source,\
left_upper_arm,left_lower_arm,left_wrist,left_table_b,left_score_b,\
right_upper_arm,right_lower_arm,right_wrist,right_table_b,right_score_b,table_c,activity,\
neck_flexion_deg,neck_lateral_bend_deg,neck_twist_deg,trunk_flexion_deg,trunk_lateral_bend_deg,\
trunk_twist_deg,left_knee_flexion_deg,right_knee_flexion_deg,\
left_shoulder_flexion_deg,left_shoulder_abduction_deg,left_elbow_flexion_deg,left_wrist_flexion_deg,\
left_wrist_deviation_deg,left_wrist_twist_deg,right_shoulder_flexion_deg,right_shoulder_abduction_deg,\
right_elbow_flexion_deg,right_wrist_flexion_deg,right_wrist_deviation_deg,right_wrist_twist_deg";

/// `left`, `right` or `equal`, as the CSV's `worse_side` column writes it.
#[must_use]
pub fn side_name(side: WorseSide) -> &'static str {
    match side {
        WorseSide::Left => "left",
        WorseSide::Right => "right",
        WorseSide::Equal => "equal",
    }
}

/// Writes one frame's row, with its line end, in [`CSV_HEADER`]'s column order.
///
/// # Errors
/// The writer's.
pub fn write_csv_row(out: &mut impl Write, s: &FrameScore) -> std::io::Result<()> {
    let r = &s.reba;
    let m = &s.measured;
    write!(
        out,
        "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        s.frame_index,
        s.time_s,
        r.score,
        risk_name(r.risk),
        side_name(r.worse_side),
        side_score(r, WorseSide::Left),
        side_score(r, WorseSide::Right),
        r.score_a,
        r.table_a,
        r.load,
        r.neck.total,
        r.neck.base,
        r.trunk.total,
        r.trunk.base,
        r.legs.total,
        r.legs.base,
        s.legs.as_str()
    )?;
    for arm in [&r.left, &r.right] {
        write!(
            out,
            ",{},{},{},{},{}",
            arm.upper_arm.total, arm.lower_arm.total, arm.wrist.total, arm.table_b, arm.score_b
        )?;
    }
    write!(out, ",{},{}", r.table_c, r.activity)?;
    for v in [
        m.neck_flexion_deg,
        m.neck_lateral_bend_deg,
        m.neck_twist_deg,
        m.trunk_flexion_deg,
        m.trunk_lateral_bend_deg,
        m.trunk_twist_deg,
        m.left_knee_flexion_deg,
        m.right_knee_flexion_deg,
    ] {
        write!(out, ",{v}")?;
    }
    for a in [&m.left_arm, &m.right_arm] {
        for v in [
            a.shoulder_flexion_deg,
            a.shoulder_abduction_deg,
            a.elbow_flexion_deg,
            a.wrist_flexion_deg,
            a.wrist_deviation_deg,
            a.wrist_twist_deg,
        ] {
            write!(out, ",{v}")?;
        }
    }
    writeln!(out)
}

/// The column names of [`CSV_HEADER`], in order.
pub fn columns() -> impl Iterator<Item = &'static str> {
    CSV_HEADER.split(',')
}
