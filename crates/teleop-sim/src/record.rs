//! Per-cycle recording and its two file formats: CSV (one row per cycle) and MCAP (JSON messages
//! on JSON-schema channels, readable by Foxglove and the `mcap` Python package).

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;

use serde::Serialize;

use modal_controller::Mode;

use crate::error::SimError;

/// The operator policy's phase in a cycle (what the virtual operator is doing, not a controller mode).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum OperatorPhase {
    /// Moving the handle toward where it brings the follower onto the target (pose control).
    Reach,
    /// Holding the handle outside the EW against the guidance to reindex.
    Push,
    /// Moving the handle back with the clutch held.
    Recentre,
    /// Returning to a comfortable posture after a push (the perceptual operator).
    Relax,
    /// Interacting with the target: the step's dwell period.
    Interact,
    /// Holding the hand at a fixed device point (Appendix E scenario).
    HoldHand,
    /// Leaning the trunk.
    Lean,
    /// The task is over.
    Done,
}

impl OperatorPhase {
    /// The phase's name as written in the logs.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Reach => "reach",
            Self::Push => "push",
            Self::Recentre => "recentre",
            Self::Relax => "relax",
            Self::Interact => "interact",
            Self::HoldHand => "hold_hand",
            Self::Lean => "lean",
            Self::Done => "done",
        }
    }
}

/// Everything recorded in one control cycle. Leader quantities are in the device frame, follower
/// quantities in the follower's global frame, arm quantities in the shoulder frame.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct CycleRecord {
    /// Simulation time.
    pub time_s: f64,
    /// Index of the task step being performed (the step count once the task is over).
    pub step: usize,
    /// The operator's phase.
    pub phase: OperatorPhase,
    /// Whether this cycle lies in an interaction (dwell) period.
    pub interaction: bool,
    /// Handle position x.
    pub leader_x_m: f64,
    /// Handle position y.
    pub leader_y_m: f64,
    /// Handle position z.
    pub leader_z_m: f64,
    /// Handle pitch (about x).
    pub leader_pitch_rad: f64,
    /// Handle roll (about y).
    pub leader_roll_rad: f64,
    /// Handle yaw (about z).
    pub leader_yaw_rad: f64,
    /// Handle orientation in the device frame (`device_from_handle`), quaternion component w.
    pub leader_quat_w: f64,
    /// Handle orientation in the device frame (`device_from_handle`), quaternion component x.
    pub leader_quat_x: f64,
    /// Handle orientation in the device frame (`device_from_handle`), quaternion component y.
    pub leader_quat_y: f64,
    /// Handle orientation in the device frame (`device_from_handle`), quaternion component z.
    pub leader_quat_z: f64,
    /// Distance from the handle to the EW (0 inside).
    pub ew_distance_m: f64,
    /// Error vector from the handle to the closest EW point, x (0 inside).
    pub ew_error_x_m: f64,
    /// Error vector y.
    pub ew_error_y_m: f64,
    /// Error vector z.
    pub ew_error_z_m: f64,
    /// Rotational EW violation, pitch (0 inside the box).
    pub rot_error_pitch_rad: f64,
    /// Rotational EW violation, roll.
    pub rot_error_roll_rad: f64,
    /// Rotational EW violation, yaw.
    pub rot_error_yaw_rad: f64,
    /// Rendered force on the handle, x.
    pub force_x_n: f64,
    /// Rendered force y.
    pub force_y_n: f64,
    /// Rendered force z.
    pub force_z_n: f64,
    /// Rendered torque about x.
    pub torque_x_n_m: f64,
    /// Rendered torque about y.
    pub torque_y_n_m: f64,
    /// Rendered torque about z.
    pub torque_z_n_m: f64,
    /// Follower reference position x.
    pub reference_x_m: f64,
    /// Follower reference position y.
    pub reference_y_m: f64,
    /// Follower reference position z.
    pub reference_z_m: f64,
    /// Follower reference yaw (about global z).
    pub reference_yaw_rad: f64,
    /// Follower reference orientation in the global frame (identity at the start), quaternion component w.
    pub reference_quat_w: f64,
    /// Follower reference orientation in the global frame (identity at the start), quaternion component x.
    pub reference_quat_x: f64,
    /// Follower reference orientation in the global frame (identity at the start), quaternion component y.
    pub reference_quat_y: f64,
    /// Follower reference orientation in the global frame (identity at the start), quaternion component z.
    pub reference_quat_z: f64,
    /// Follower reference velocity x.
    pub reference_vx_m_per_s: f64,
    /// Follower reference velocity y.
    pub reference_vy_m_per_s: f64,
    /// Follower reference velocity z.
    pub reference_vz_m_per_s: f64,
    /// Follower reference angular velocity about global z.
    pub reference_wz_rad_per_s: f64,
    /// Follower (tracked) position x.
    pub follower_x_m: f64,
    /// Follower position y.
    pub follower_y_m: f64,
    /// Follower position z.
    pub follower_z_m: f64,
    /// Follower yaw.
    pub follower_yaw_rad: f64,
    /// Follower tool orientation in the global frame, same convention as the reference, quaternion component w.
    pub follower_quat_w: f64,
    /// Follower tool orientation in the global frame, same convention as the reference, quaternion component x.
    pub follower_quat_x: f64,
    /// Follower tool orientation in the global frame, same convention as the reference, quaternion component y.
    pub follower_quat_y: f64,
    /// Follower tool orientation in the global frame, same convention as the reference, quaternion component z.
    pub follower_quat_z: f64,
    /// The translation channel's mode.
    pub translation_mode: Mode,
    /// The rotation channel's mode.
    pub rotation_mode: Mode,
    /// Whether the operator holds the clutch.
    pub clutch_pressed: bool,
    /// Arm-only RULA score (Table A, 1..=9).
    pub rula: u8,
    /// Upper-arm score.
    pub rula_upper_arm: u8,
    /// Lower-arm score.
    pub rula_lower_arm: u8,
    /// Wrist score.
    pub rula_wrist: u8,
    /// Wrist-twist score.
    pub rula_wrist_twist: u8,
    /// Shoulder pitch (flexion positive).
    pub shoulder_pitch_deg: f64,
    /// Shoulder abduction.
    pub shoulder_abduction_deg: f64,
    /// Elbow bend (0 = straight arm).
    pub elbow_bend_deg: f64,
    /// Elbow position in the shoulder frame, x.
    pub elbow_x_m: f64,
    /// Elbow y.
    pub elbow_y_m: f64,
    /// Elbow z.
    pub elbow_z_m: f64,
    /// Wrist position in the shoulder frame, x.
    pub wrist_x_m: f64,
    /// Wrist y.
    pub wrist_y_m: f64,
    /// Wrist z.
    pub wrist_z_m: f64,
    /// Whether the wrist lay within the arm's reach.
    pub within_reach: bool,
    /// Shoulder position in the device frame, x (where the EW is placed).
    pub shoulder_x_m: f64,
    /// Shoulder y.
    pub shoulder_y_m: f64,
    /// Shoulder z.
    pub shoulder_z_m: f64,
    /// Trunk lean forward.
    pub lean_forward_rad: f64,
    /// Follower joint 1 position (iiwa14; NaN for the kinematic model).
    pub follower_joint_1_rad: f64,
    /// Follower joint 2 position.
    pub follower_joint_2_rad: f64,
    /// Follower joint 3 position.
    pub follower_joint_3_rad: f64,
    /// Follower joint 4 position.
    pub follower_joint_4_rad: f64,
    /// Follower joint 5 position.
    pub follower_joint_5_rad: f64,
    /// Follower joint 6 position.
    pub follower_joint_6_rad: f64,
    /// Follower joint 7 position.
    pub follower_joint_7_rad: f64,
    /// Follower joint 1 velocity (iiwa14; NaN for the kinematic model).
    pub follower_joint_1_rad_per_s: f64,
    /// Follower joint 2 velocity.
    pub follower_joint_2_rad_per_s: f64,
    /// Follower joint 3 velocity.
    pub follower_joint_3_rad_per_s: f64,
    /// Follower joint 4 velocity.
    pub follower_joint_4_rad_per_s: f64,
    /// Follower joint 5 velocity.
    pub follower_joint_5_rad_per_s: f64,
    /// Follower joint 6 velocity.
    pub follower_joint_6_rad_per_s: f64,
    /// Follower joint 7 velocity.
    pub follower_joint_7_rad_per_s: f64,
    /// Tracking error, reference minus achieved tool position, x (global frame).
    pub tracking_error_x_m: f64,
    /// Tracking error y.
    pub tracking_error_y_m: f64,
    /// Tracking error z.
    pub tracking_error_z_m: f64,
    /// Norm of the position tracking error.
    pub tracking_error_m: f64,
    /// Angle between the reference and the achieved tool orientation.
    pub tracking_error_rad: f64,
    /// A joint position limit shaped the follower's step (iiwa14).
    pub follower_at_joint_limit: bool,
    /// A joint velocity/acceleration limit or the tool speed cap shaped the follower's step.
    pub follower_at_rate_limit: bool,
    /// The tracking error exceeded the off-track thresholds (reference outran or out of reach).
    pub follower_off_track: bool,
    /// The follower rejected the reference or its tracker failed, and braked (iiwa14) or held.
    pub follower_holding: bool,
}

impl CycleRecord {
    /// The follower's joint positions (all NaN for the kinematic model).
    #[must_use]
    pub fn follower_joint_positions_rad(&self) -> [f64; 7] {
        [
            self.follower_joint_1_rad,
            self.follower_joint_2_rad,
            self.follower_joint_3_rad,
            self.follower_joint_4_rad,
            self.follower_joint_5_rad,
            self.follower_joint_6_rad,
            self.follower_joint_7_rad,
        ]
    }

    /// The follower's joint velocities (all NaN for the kinematic model).
    #[must_use]
    pub fn follower_joint_velocities_rad_per_s(&self) -> [f64; 7] {
        [
            self.follower_joint_1_rad_per_s,
            self.follower_joint_2_rad_per_s,
            self.follower_joint_3_rad_per_s,
            self.follower_joint_4_rad_per_s,
            self.follower_joint_5_rad_per_s,
            self.follower_joint_6_rad_per_s,
            self.follower_joint_7_rad_per_s,
        ]
    }

    /// Sets the follower's joint positions and velocities.
    pub fn set_follower_joints(
        &mut self,
        positions_rad: &[f64; 7],
        velocities_rad_per_s: &[f64; 7],
    ) {
        let [q1, q2, q3, q4, q5, q6, q7] = *positions_rad;
        let [v1, v2, v3, v4, v5, v6, v7] = *velocities_rad_per_s;
        self.follower_joint_1_rad = q1;
        self.follower_joint_2_rad = q2;
        self.follower_joint_3_rad = q3;
        self.follower_joint_4_rad = q4;
        self.follower_joint_5_rad = q5;
        self.follower_joint_6_rad = q6;
        self.follower_joint_7_rad = q7;
        self.follower_joint_1_rad_per_s = v1;
        self.follower_joint_2_rad_per_s = v2;
        self.follower_joint_3_rad_per_s = v3;
        self.follower_joint_4_rad_per_s = v4;
        self.follower_joint_5_rad_per_s = v5;
        self.follower_joint_6_rad_per_s = v6;
        self.follower_joint_7_rad_per_s = v7;
    }
}

/// Adds `records` as CSV (a header row, then one row per cycle) to `outputs`.
///
/// # Errors
/// [`SimError::Write`] naming `path` when serialising or writing fails.
pub fn write_csv(
    outputs: &mut output_set::OutputSet,
    path: &Path,
    records: &[CycleRecord],
) -> Result<(), SimError> {
    write_csv_every(outputs, path, records, 1)
}

/// Like [`write_csv`], keeping only every `every`-th cycle (the first, then every `every`-th
/// after it; 1 keeps all). The MCAP keeps every cycle.
///
/// # Errors
/// [`SimError::InvalidSetting`] for `every` outside `1..=`[`MAX_CSV_EVERY`]; [`SimError::Write`]
/// naming `path` when encoding fails.
pub fn write_csv_every(
    outputs: &mut output_set::OutputSet,
    path: &Path,
    records: &[CycleRecord],
    every: usize,
) -> Result<(), SimError> {
    if !(1..=MAX_CSV_EVERY).contains(&every) {
        return Err(crate::error::invalid(
            "csv_every",
            every,
            &format!("[1, {MAX_CSV_EVERY}]"),
        ));
    }
    let write_error = |message: String| SimError::Write {
        path: path.to_owned(),
        message,
    };
    let mut writer = csv::Writer::from_writer(Vec::with_capacity(records.len() * 600));
    for r in records.iter().step_by(every) {
        writer
            .serialize(r)
            .map_err(|e| write_error(e.to_string()))?;
    }
    let bytes = writer
        .into_inner()
        .map_err(|e| write_error(e.to_string()))?;
    outputs.write(path, &bytes)?;
    Ok(())
}

/// The largest CSV decimation factor (one row per 10 s at 1 kHz).
pub const MAX_CSV_EVERY: usize = 10_000;

/// Reads a CSV written by [`write_csv`] back as rows of named values (for checks and tools).
///
/// # Errors
/// [`SimError::Write`] (with the path) when the file cannot be read or parsed.
pub fn read_csv_columns(path: &Path) -> Result<BTreeMap<String, Vec<String>>, SimError> {
    let read_error = |message: String| SimError::Write {
        path: path.to_owned(),
        message,
    };
    let mut reader = csv::Reader::from_path(path).map_err(|e| read_error(e.to_string()))?;
    let headers: Vec<String> = reader
        .headers()
        .map_err(|e| read_error(e.to_string()))?
        .iter()
        .map(str::to_owned)
        .collect();
    let mut columns: BTreeMap<String, Vec<String>> =
        headers.iter().map(|h| (h.clone(), Vec::new())).collect();
    for row in reader.records() {
        let row = row.map_err(|e| read_error(e.to_string()))?;
        for (h, v) in headers.iter().zip(row.iter()) {
            if let Some(col) = columns.get_mut(h) {
                col.push(v.to_owned());
            }
        }
    }
    Ok(columns)
}

/// The MCAP channels: topic, schema name and JSON schema.
const CHANNEL_COUNT: usize = 9;
const CHANNELS: &[(&str, &str, &str); CHANNEL_COUNT] = &[
    (
        "/leader/pose",
        "teleop_sim.LeaderPose",
        r##"{"type":"object","title":"LeaderPose","description":"Handle pose in the device frame","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"position_m":{"$ref":"#/$defs/vec3"},"rotation_rad":{"type":"object","description":"pitch about x, roll about y, yaw about z","properties":{"pitch":{"type":"number"},"roll":{"type":"number"},"yaw":{"type":"number"}}}},"$defs":{"vec3":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}}}}"##,
    ),
    (
        "/leader/ew_error",
        "teleop_sim.EwError",
        r##"{"type":"object","title":"EwError","description":"Error from the handle to the translational and rotational EW","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"distance_m":{"type":"number"},"error_m":{"$ref":"#/$defs/vec3"},"rotation_violation_rad":{"$ref":"#/$defs/vec3"}},"$defs":{"vec3":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}}}}"##,
    ),
    (
        "/leader/wrench",
        "teleop_sim.Wrench",
        r##"{"type":"object","title":"Wrench","description":"Guidance force and torque rendered on the handle","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"force_n":{"$ref":"#/$defs/vec3"},"torque_n_m":{"$ref":"#/$defs/vec3"}},"$defs":{"vec3":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}}}}"##,
    ),
    (
        "/follower/reference",
        "teleop_sim.FollowerReference",
        r##"{"type":"object","title":"FollowerReference","description":"Follower reference pose and velocity in the global frame, and the tracked follower","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"position_m":{"$ref":"#/$defs/vec3"},"yaw_rad":{"type":"number"},"velocity_m_per_s":{"$ref":"#/$defs/vec3"},"yaw_rate_rad_per_s":{"type":"number"},"follower_position_m":{"$ref":"#/$defs/vec3"},"follower_yaw_rad":{"type":"number"}},"$defs":{"vec3":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}}}}"##,
    ),
    (
        "/controller/mode",
        "teleop_sim.Mode",
        r##"{"type":"object","title":"Mode","description":"Each channel's control mode and the operator's phase","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"translation":{"type":"string","enum":["pose","velocity","clutched","held"]},"rotation":{"type":"string","enum":["pose","velocity","clutched","held"]},"clutch_pressed":{"type":"boolean"},"phase":{"type":"string"},"step":{"type":"integer"},"interaction":{"type":"boolean"}}}"##,
    ),
    (
        "/operator/rula",
        "teleop_sim.ArmRula",
        r##"{"type":"object","title":"ArmRula","description":"Arm-only RULA of the virtual operator","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"score":{"type":"integer","minimum":1,"maximum":9},"upper_arm":{"type":"integer"},"lower_arm":{"type":"integer"},"wrist":{"type":"integer"},"wrist_twist":{"type":"integer"},"shoulder_pitch_deg":{"type":"number"},"shoulder_abduction_deg":{"type":"number"},"elbow_bend_deg":{"type":"number"},"elbow_in_shoulder_m":{"$ref":"#/$defs/vec3"},"wrist_in_shoulder_m":{"$ref":"#/$defs/vec3"},"within_reach":{"type":"boolean"}},"$defs":{"vec3":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}}}}"##,
    ),
    (
        "/operator/shoulder",
        "teleop_sim.Shoulder",
        r##"{"type":"object","title":"Shoulder","description":"Shoulder (EW origin) in the device frame","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"position_m":{"$ref":"#/$defs/vec3"},"lean_forward_rad":{"type":"number"}},"$defs":{"vec3":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}}}}"##,
    ),
    (
        "/follower/joints",
        "teleop_sim.FollowerJoints",
        r##"{"type":"object","title":"FollowerJoints","description":"The follower robot's commanded joint positions and velocities (null for the kinematic lag model, which has no joints)","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"positions_rad":{"type":"array","items":{"type":["number","null"]},"minItems":7,"maxItems":7},"velocities_rad_per_s":{"type":"array","items":{"type":["number","null"]},"minItems":7,"maxItems":7}}}"##,
    ),
    (
        "/follower/tracking",
        "teleop_sim.FollowerTracking",
        r##"{"type":"object","title":"FollowerTracking","description":"Reference minus achieved tool pose in the global frame, and the limits that shaped the follower's step","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"position_error_m":{"$ref":"#/$defs/vec3"},"position_error_norm_m":{"type":["number","null"]},"rotation_error_rad":{"type":["number","null"]},"at_joint_limit":{"type":"boolean"},"at_rate_limit":{"type":"boolean"},"off_track":{"type":"boolean"},"holding":{"type":"boolean"}},"$defs":{"vec3":{"type":"object","properties":{"x":{"type":["number","null"]},"y":{"type":["number","null"]},"z":{"type":["number","null"]}}}}}"##,
    ),
];

/// The topics written by [`write_mcap`].
#[must_use]
pub fn mcap_topics() -> Vec<&'static str> {
    CHANNELS.iter().map(|c| c.0).collect()
}

fn vec3(x: f64, y: f64, z: f64) -> serde_json::Value {
    serde_json::json!({ "x": x, "y": y, "z": z })
}

fn messages(r: &CycleRecord, ns: u64) -> [serde_json::Value; CHANNEL_COUNT] {
    let stamp = stamp(ns);
    [
        serde_json::json!({
            "timestamp": stamp,
            "position_m": vec3(r.leader_x_m, r.leader_y_m, r.leader_z_m),
            "rotation_rad": { "pitch": r.leader_pitch_rad, "roll": r.leader_roll_rad, "yaw": r.leader_yaw_rad },
        }),
        serde_json::json!({
            "timestamp": stamp,
            "distance_m": r.ew_distance_m,
            "error_m": vec3(r.ew_error_x_m, r.ew_error_y_m, r.ew_error_z_m),
            "rotation_violation_rad": vec3(r.rot_error_pitch_rad, r.rot_error_roll_rad, r.rot_error_yaw_rad),
        }),
        serde_json::json!({
            "timestamp": stamp,
            "force_n": vec3(r.force_x_n, r.force_y_n, r.force_z_n),
            "torque_n_m": vec3(r.torque_x_n_m, r.torque_y_n_m, r.torque_z_n_m),
        }),
        serde_json::json!({
            "timestamp": stamp,
            "position_m": vec3(r.reference_x_m, r.reference_y_m, r.reference_z_m),
            "yaw_rad": r.reference_yaw_rad,
            "velocity_m_per_s": vec3(r.reference_vx_m_per_s, r.reference_vy_m_per_s, r.reference_vz_m_per_s),
            "yaw_rate_rad_per_s": r.reference_wz_rad_per_s,
            "follower_position_m": vec3(r.follower_x_m, r.follower_y_m, r.follower_z_m),
            "follower_yaw_rad": r.follower_yaw_rad,
        }),
        serde_json::json!({
            "timestamp": stamp,
            "translation": r.translation_mode.as_str(),
            "rotation": r.rotation_mode.as_str(),
            "clutch_pressed": r.clutch_pressed,
            "phase": r.phase.as_str(),
            "step": r.step,
            "interaction": r.interaction,
        }),
        serde_json::json!({
            "timestamp": stamp,
            "score": r.rula,
            "upper_arm": r.rula_upper_arm,
            "lower_arm": r.rula_lower_arm,
            "wrist": r.rula_wrist,
            "wrist_twist": r.rula_wrist_twist,
            "shoulder_pitch_deg": r.shoulder_pitch_deg,
            "shoulder_abduction_deg": r.shoulder_abduction_deg,
            "elbow_bend_deg": r.elbow_bend_deg,
            "elbow_in_shoulder_m": vec3(r.elbow_x_m, r.elbow_y_m, r.elbow_z_m),
            "wrist_in_shoulder_m": vec3(r.wrist_x_m, r.wrist_y_m, r.wrist_z_m),
            "within_reach": r.within_reach,
        }),
        serde_json::json!({
            "timestamp": stamp,
            "position_m": vec3(r.shoulder_x_m, r.shoulder_y_m, r.shoulder_z_m),
            "lean_forward_rad": r.lean_forward_rad,
        }),
        serde_json::json!({
            "timestamp": stamp,
            "positions_rad": r.follower_joint_positions_rad(),
            "velocities_rad_per_s": r.follower_joint_velocities_rad_per_s(),
        }),
        serde_json::json!({
            "timestamp": stamp,
            "position_error_m": vec3(r.tracking_error_x_m, r.tracking_error_y_m, r.tracking_error_z_m),
            "position_error_norm_m": r.tracking_error_m,
            "rotation_error_rad": r.tracking_error_rad,
            "at_joint_limit": r.follower_at_joint_limit,
            "at_rate_limit": r.follower_at_rate_limit,
            "off_track": r.follower_off_track,
            "holding": r.follower_holding,
        }),
    ]
}

/// Writes `records` as an MCAP file to `outputs`: one JSON-schema channel per quantity (see
/// [`mcap_topics`]), every cycle on every channel, and the channels in Foxglove's well-known
/// schemas ([`FOXGLOVE_TOPICS`], frames [`FOXGLOVE_FRAMES`]) that its 3D panel shows: the
/// frames, the poses, the EW and the targets (`/scene`, once), the robot's joints by name. Log
/// times are `scene.start_unix_ns` plus each cycle's simulation time. `metadata` goes into an
/// MCAP metadata record named `teleop_sim` (with `log_time_origin_unix_ns` added).
///
/// # Errors
/// [`SimError::Write`] naming `path` when encoding or writing fails.
pub fn write_mcap(
    outputs: &mut output_set::OutputSet,
    path: &Path,
    records: &[CycleRecord],
    metadata: &BTreeMap<String, String>,
    scene: &McapScene<'_>,
) -> Result<(), SimError> {
    let write_error = |message: String| SimError::Write {
        path: path.to_owned(),
        message,
    };
    let mcap_error = |e: mcap::McapError| write_error(e.to_string());
    let mut buffer = Cursor::new(Vec::with_capacity(records.len() * 1024));
    {
        let mut writer = mcap::Writer::with_options(
            &mut buffer,
            mcap::WriteOptions::new().profile("").library("teleop-sim"),
        )
        .map_err(mcap_error)?;
        let mut ids = [0u16; CHANNEL_COUNT];
        for (id, (topic, name, schema)) in ids.iter_mut().zip(CHANNELS) {
            let schema_id = writer
                .add_schema(name, "jsonschema", schema.as_bytes())
                .map_err(mcap_error)?;
            *id = writer
                .add_channel(schema_id, topic, "json", &BTreeMap::new())
                .map_err(mcap_error)?;
        }
        let mut add = |name: &str, schema: &str, topic: &str| -> Result<u16, SimError> {
            let schema_id = writer
                .add_schema(name, "jsonschema", schema.as_bytes())
                .map_err(mcap_error)?;
            writer
                .add_channel(schema_id, topic, "json", &BTreeMap::new())
                .map_err(mcap_error)
        };
        let pose_schema = pose_in_frame_schema();
        let tf = add("foxglove.FrameTransform", &frame_transform_schema(), "/tf")?;
        let handle_pose = add("foxglove.PoseInFrame", &pose_schema, "/leader/handle_pose")?;
        let reference_pose = add(
            "foxglove.PoseInFrame",
            &pose_schema,
            "/follower/reference_pose",
        )?;
        let follower_pose = add("foxglove.PoseInFrame", &pose_schema, "/follower/pose")?;
        let scene_channel = add("foxglove.SceneUpdate", &scene_update_schema(), "/scene")?;
        let joints = if scene.base_from_follower_origin.is_some() {
            Some(add(
                "sensor_msgs/msg/JointState",
                JOINT_STATE_SCHEMA,
                "/joint_states",
            )?)
        } else {
            None
        };
        let mut sequence = BTreeMap::<u16, u32>::new();
        let mut put = |writer: &mut mcap::Writer<_>,
                       channel_id: u16,
                       ns: u64,
                       message: &serde_json::Value|
         -> Result<(), SimError> {
            let data = serde_json::to_vec(message).map_err(|e| write_error(e.to_string()))?;
            let seq = sequence.entry(channel_id).or_default();
            writer
                .write_to_known_channel(
                    &mcap::records::MessageHeader {
                        channel_id,
                        sequence: *seq,
                        log_time: ns,
                        publish_time: ns,
                    },
                    &data,
                )
                .map_err(mcap_error)?;
            *seq = seq.saturating_add(1);
            Ok(())
        };
        for (index, r) in records.iter().enumerate() {
            #[allow(
                clippy::cast_possible_truncation,
                clippy::cast_sign_loss,
                reason = "simulation times are non-negative and far below 584 years"
            )]
            let ns = scene
                .start_unix_ns
                .saturating_add((r.time_s * 1e9).round().max(0.0) as u64);
            for (id, message) in ids.iter().zip(messages(r, ns)) {
                put(&mut writer, *id, ns, &message)?;
            }
            if index == 0 {
                put(&mut writer, scene_channel, ns, &scene_json(ns, scene))?;
            }
            let mut frames = vec![
                transform_json(ns, "world", "device", &r.world_from_device()),
                transform_json(ns, "device", "shoulder", &r.device_from_shoulder()),
                transform_json(ns, "device", "handle", &r.device_from_handle()),
                transform_json(ns, "world", "reference", &r.world_from_reference()),
                transform_json(ns, "world", "follower", &r.world_from_follower()),
            ];
            if let Some(base_from_origin) = &scene.base_from_follower_origin {
                frames.push(transform_json(
                    ns,
                    "world",
                    "iiwa_link_0",
                    &base_from_origin.inverse(),
                ));
            }
            for frame in &frames {
                put(&mut writer, tf, ns, frame)?;
            }
            put(
                &mut writer,
                handle_pose,
                ns,
                &pose_json(ns, "device", &r.device_from_handle()),
            )?;
            put(
                &mut writer,
                reference_pose,
                ns,
                &pose_json(ns, "world", &r.world_from_reference()),
            )?;
            put(
                &mut writer,
                follower_pose,
                ns,
                &pose_json(ns, "world", &r.world_from_follower()),
            )?;
            if let Some(joints) = joints {
                let message = serde_json::json!({
                    "header": {
                        "stamp": { "sec": ns / 1_000_000_000, "nanosec": ns % 1_000_000_000 },
                        "frame_id": "",
                    },
                    "name": scene.joint_names,
                    "position": r.follower_joint_positions_rad(),
                    "velocity": r.follower_joint_velocities_rad_per_s(),
                    "effort": [],
                });
                put(&mut writer, joints, ns, &message)?;
            }
        }
        let mut metadata = metadata.clone();
        metadata.insert(
            "log_time_origin_unix_ns".to_owned(),
            scene.start_unix_ns.to_string(),
        );
        writer
            .write_metadata(&mcap::records::Metadata {
                name: "teleop_sim".to_owned(),
                metadata,
            })
            .map_err(mcap_error)?;
        writer.finish().map_err(mcap_error)?;
    }
    outputs.write(path, buffer.get_ref())?;
    Ok(())
}

// --- Foxglove's well-known schemas ------------------------------------------------------------

/// Foxglove's `Time`/`Duration`, `Vector3`, `Quaternion`, `Pose` and `Color` as JSON-schema
/// definitions, shared by the schemas below (field names and types as Foxglove publishes them).
const FOXGLOVE_DEFS: &str = r##""$defs":{"time":{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}},"vector3":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}},"quaternion":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}},"pose":{"type":"object","properties":{"position":{"$ref":"#/$defs/vector3"},"orientation":{"$ref":"#/$defs/quaternion"}}},"color":{"type":"object","properties":{"r":{"type":"number"},"g":{"type":"number"},"b":{"type":"number"},"a":{"type":"number"}}}}"##;

fn foxglove_schema(title: &str, properties: &str) -> String {
    format!(
        r#"{{"title":"foxglove.{title}","type":"object","properties":{{{properties}}},{FOXGLOVE_DEFS}}}"#
    )
}

/// `foxglove.FrameTransform`.
fn frame_transform_schema() -> String {
    foxglove_schema(
        "FrameTransform",
        r##""timestamp":{"$ref":"#/$defs/time"},"parent_frame_id":{"type":"string"},"child_frame_id":{"type":"string"},"translation":{"$ref":"#/$defs/vector3"},"rotation":{"$ref":"#/$defs/quaternion"}"##,
    )
}

/// `foxglove.PoseInFrame`.
fn pose_in_frame_schema() -> String {
    foxglove_schema(
        "PoseInFrame",
        r##""timestamp":{"$ref":"#/$defs/time"},"frame_id":{"type":"string"},"pose":{"$ref":"#/$defs/pose"}"##,
    )
}

/// `foxglove.SceneUpdate` with the primitives this crate writes (cubes, arrows, texts,
/// triangle lists); the other primitive lists are written empty.
fn scene_update_schema() -> String {
    let primitive = |extra: &str| {
        format!(
            r##"{{"type":"array","items":{{"type":"object","properties":{{"pose":{{"$ref":"#/$defs/pose"}},"color":{{"$ref":"#/$defs/color"}}{extra}}}}}}}"##
        )
    };
    let entity = format!(
        r##"{{"type":"object","properties":{{"timestamp":{{"$ref":"#/$defs/time"}},"frame_id":{{"type":"string"}},"id":{{"type":"string"}},"lifetime":{{"$ref":"#/$defs/time"}},"frame_locked":{{"type":"boolean"}},"metadata":{{"type":"array","items":{{"type":"object","properties":{{"key":{{"type":"string"}},"value":{{"type":"string"}}}}}}}},"arrows":{arrows},"cubes":{cubes},"spheres":{{"type":"array"}},"cylinders":{{"type":"array"}},"lines":{{"type":"array"}},"triangles":{triangles},"texts":{texts},"models":{{"type":"array"}}}}}}"##,
        arrows = primitive(
            r#","shaft_length":{"type":"number"},"shaft_diameter":{"type":"number"},"head_length":{"type":"number"},"head_diameter":{"type":"number"}"#
        ),
        cubes = primitive(r##","size":{"$ref":"#/$defs/vector3"}"##),
        triangles = primitive(
            r##","points":{"type":"array","items":{"$ref":"#/$defs/vector3"}},"colors":{"type":"array","items":{"$ref":"#/$defs/color"}},"indices":{"type":"array","items":{"type":"integer","minimum":0}}"##
        ),
        texts = primitive(
            r#","billboard":{"type":"boolean"},"font_size":{"type":"number"},"scale_invariant":{"type":"boolean"},"text":{"type":"string"}"#
        ),
    );
    foxglove_schema(
        "SceneUpdate",
        &format!(
            r##""deletions":{{"type":"array","items":{{"type":"object","properties":{{"timestamp":{{"$ref":"#/$defs/time"}},"type":{{"type":"integer","enum":[0,1]}},"id":{{"type":"string"}}}}}}}},"entities":{{"type":"array","items":{entity}}}"##
        ),
    )
}

/// ROS 2's `sensor_msgs/msg/JointState` in JSON (Foxglove's URDF layer animates a robot from
/// it by joint name).
const JOINT_STATE_SCHEMA: &str = r##"{"title":"sensor_msgs/msg/JointState","type":"object","properties":{"header":{"type":"object","properties":{"stamp":{"type":"object","properties":{"sec":{"type":"integer"},"nanosec":{"type":"integer"}}},"frame_id":{"type":"string"}}},"name":{"type":"array","items":{"type":"string"}},"position":{"type":"array","items":{"type":"number"}},"velocity":{"type":"array","items":{"type":"number"}},"effort":{"type":"array","items":{"type":"number"}}}}"##;

/// The frame names of the Foxglove channels: `world` is the follower's global frame (the task
/// frame), `device` the leader device's frame placed where it currently maps into the world
/// (the reindexed workspace), `shoulder` the operator's shoulder (the EW's frame) in the device
/// frame, `handle` the handle in the device frame, `reference` and `follower` the reference and
/// the tracked tool in the world, `iiwa_link_0` the robot's base in the world (iiwa only).
pub const FOXGLOVE_FRAMES: [&str; 7] = [
    "world",
    "device",
    "shoulder",
    "handle",
    "reference",
    "follower",
    "iiwa_link_0",
];

/// A target drawn in the scene: its label, position and yaw in the follower's global frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneTarget {
    /// Label (A, B, ...).
    pub label: String,
    /// Position in the follower's global frame.
    pub position_m: nalgebra::Point3<f64>,
    /// Yaw of the target's frame about the global z axis.
    pub yaw_rad: f64,
}

/// What the MCAP's Foxglove channels need beyond the records.
#[derive(Debug, Clone, Copy)]
pub struct McapScene<'a> {
    /// Wall-clock time of the run's start, nanoseconds since the UNIX epoch: every log time is
    /// this plus the cycle's simulation time.
    pub start_unix_ns: u64,
    /// Where the follower's global frame sits in the robot's base (`None`: no robot, no joints).
    pub base_from_follower_origin: Option<nalgebra::Isometry3<f64>>,
    /// The follower's joint names, in the order of the records' joint columns.
    pub joint_names: &'a [&'a str],
    /// The EW mesh in the shoulder frame.
    pub ew_vertices: &'a [nalgebra::Point3<f64>],
    /// The EW mesh's triangles.
    pub ew_triangles: &'a [[u32; 3]],
    /// The task's targets.
    pub targets: &'a [SceneTarget],
}

fn stamp(ns: u64) -> serde_json::Value {
    serde_json::json!({ "sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000 })
}

fn quat(q: &nalgebra::UnitQuaternion<f64>) -> serde_json::Value {
    serde_json::json!({ "x": q.i, "y": q.j, "z": q.k, "w": q.w })
}

fn transform_json(
    ns: u64,
    parent: &str,
    child: &str,
    pose: &nalgebra::Isometry3<f64>,
) -> serde_json::Value {
    let t = pose.translation.vector;
    serde_json::json!({
        "timestamp": stamp(ns),
        "parent_frame_id": parent,
        "child_frame_id": child,
        "translation": vec3(t.x, t.y, t.z),
        "rotation": quat(&pose.rotation),
    })
}

fn pose_json(ns: u64, frame: &str, pose: &nalgebra::Isometry3<f64>) -> serde_json::Value {
    let t = pose.translation.vector;
    serde_json::json!({
        "timestamp": stamp(ns),
        "frame_id": frame,
        "pose": { "position": vec3(t.x, t.y, t.z), "orientation": quat(&pose.rotation) },
    })
}

fn isometry(p: [f64; 3], q: [f64; 4]) -> nalgebra::Isometry3<f64> {
    let rotation = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        q[0], q[1], q[2], q[3],
    ));
    nalgebra::Isometry3::from_parts(nalgebra::Translation3::new(p[0], p[1], p[2]), rotation)
}

impl CycleRecord {
    /// `device_from_handle`.
    #[must_use]
    pub fn device_from_handle(&self) -> nalgebra::Isometry3<f64> {
        isometry(
            [self.leader_x_m, self.leader_y_m, self.leader_z_m],
            [
                self.leader_quat_w,
                self.leader_quat_x,
                self.leader_quat_y,
                self.leader_quat_z,
            ],
        )
    }

    /// The reference pose in the follower's global frame.
    #[must_use]
    pub fn world_from_reference(&self) -> nalgebra::Isometry3<f64> {
        isometry(
            [self.reference_x_m, self.reference_y_m, self.reference_z_m],
            [
                self.reference_quat_w,
                self.reference_quat_x,
                self.reference_quat_y,
                self.reference_quat_z,
            ],
        )
    }

    /// The tracked follower tool in the follower's global frame.
    #[must_use]
    pub fn world_from_follower(&self) -> nalgebra::Isometry3<f64> {
        isometry(
            [self.follower_x_m, self.follower_y_m, self.follower_z_m],
            [
                self.follower_quat_w,
                self.follower_quat_x,
                self.follower_quat_y,
                self.follower_quat_z,
            ],
        )
    }

    /// The shoulder (the EW's frame) in the device frame: its position, turned by the lean.
    #[must_use]
    pub fn device_from_shoulder(&self) -> nalgebra::Isometry3<f64> {
        nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::new(self.shoulder_x_m, self.shoulder_y_m, self.shoulder_z_m),
            nalgebra::UnitQuaternion::from_axis_angle(
                &nalgebra::Vector3::x_axis(),
                -self.lean_forward_rad,
            ),
        )
    }

    /// Where the device frame maps into the follower's world this cycle: the handle maps onto the
    /// reference (`world_from_reference · handle_from_device`), the reindexed workspace.
    #[must_use]
    pub fn world_from_device(&self) -> nalgebra::Isometry3<f64> {
        self.world_from_reference() * self.device_from_handle().inverse()
    }
}

fn color(r: f64, g: f64, b: f64, a: f64) -> serde_json::Value {
    serde_json::json!({ "r": r, "g": g, "b": b, "a": a })
}

fn identity_pose() -> serde_json::Value {
    serde_json::json!({ "position": vec3(0.0, 0.0, 0.0), "orientation": { "x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0 } })
}

fn entity(ns: u64, frame: &str, id: &str) -> serde_json::Value {
    serde_json::json!({
        "timestamp": stamp(ns), "frame_id": frame, "id": id,
        "lifetime": { "sec": 0, "nsec": 0 }, "frame_locked": true, "metadata": [],
        "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": [],
        "triangles": [], "texts": [], "models": [],
    })
}

/// The scene: the EW mesh (frame `shoulder`, so it moves with the reindexed device frame) and
/// one entity per target (frame `world`: a cube, an arrow along the target's x axis, a label).
fn scene_json(ns: u64, scene: &McapScene<'_>) -> serde_json::Value {
    let mut ew = entity(ns, "shoulder", "ew");
    let points: Vec<serde_json::Value> = scene
        .ew_triangles
        .iter()
        .flat_map(|t| t.iter())
        .filter_map(|&i| scene.ew_vertices.get(i as usize))
        .map(|p| vec3(p.x, p.y, p.z))
        .collect();
    ew["triangles"] = serde_json::json!([{
        "pose": identity_pose(), "points": points, "color": color(0.2, 0.7, 0.3, 0.35),
        "colors": [], "indices": [],
    }]);
    ew["metadata"] =
        serde_json::json!([{ "key": "triangles", "value": scene.ew_triangles.len().to_string() }]);
    let mut entities = vec![ew];
    for target in scene.targets {
        let mut e = entity(ns, "world", &format!("target_{}", target.label));
        let rotation =
            nalgebra::UnitQuaternion::from_axis_angle(&nalgebra::Vector3::z_axis(), target.yaw_rad);
        let p = target.position_m;
        let pose =
            serde_json::json!({ "position": vec3(p.x, p.y, p.z), "orientation": quat(&rotation) });
        e["cubes"] = serde_json::json!([{ "pose": pose, "size": vec3(0.01, 0.01, 0.01), "color": color(0.85, 0.2, 0.2, 0.9) }]);
        e["arrows"] = serde_json::json!([{ "pose": pose, "shaft_length": 0.03, "shaft_diameter": 0.002, "head_length": 0.01, "head_diameter": 0.005, "color": color(0.85, 0.2, 0.2, 1.0) }]);
        e["texts"] = serde_json::json!([{ "pose": pose, "billboard": true, "font_size": 14.0, "scale_invariant": true, "color": color(1.0, 1.0, 1.0, 1.0), "text": target.label }]);
        e["metadata"] =
            serde_json::json!([{ "key": "yaw_rad", "value": target.yaw_rad.to_string() }]);
        entities.push(e);
    }
    serde_json::json!({ "deletions": [], "entities": entities })
}

/// The Foxglove channels' topics, in the order they are written: `/tf` (`foxglove.FrameTransform`,
/// one message per child frame and cycle), `/leader/handle_pose`, `/follower/reference_pose`,
/// `/follower/pose` (`foxglove.PoseInFrame`), `/scene` (`foxglove.SceneUpdate`, once at the
/// start), `/joint_states` (`sensor_msgs/msg/JointState`, iiwa only).
pub const FOXGLOVE_TOPICS: [&str; 6] = [
    "/tf",
    "/leader/handle_pose",
    "/follower/reference_pose",
    "/follower/pose",
    "/scene",
    "/joint_states",
];
