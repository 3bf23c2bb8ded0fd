//! The robots shipped with the crate: URDF text and ready-made chains.
//!
//! The files live in `crates/kinematics/urdf/`; see `docs/kinematics.md` for their sources.

use crate::{Chain, KinematicsError};

/// URDF of the KUKA LBR iiwa 14 R820 (kinematics and limits, no meshes).
pub const IIWA14_URDF: &str = include_str!("../urdf/iiwa14.urdf");

/// URDF of the Rethink Robotics Sawyer (kinematics and limits, no meshes).
pub const SAWYER_URDF: &str = include_str!("../urdf/sawyer.urdf");

/// The iiwa 14 chain from `iiwa_link_0` to the media flange `iiwa_link_ee_kuka` (7 joints),
/// oriented as `iiwa_link_7`.
///
/// The frame carries Drake's name. Drake's `iiwa_link_ee` (not in the shipped file, which
/// stays one serial chain) is the same point rotated by Ry(−90°) from the flange (its x axis
/// along the flange's z axis); what IFL-CAMP/iiwa_stack calls `iiwa_link_ee` is this flange.
///
/// # Errors
/// None in practice (the shipped file is tested); the parser's errors otherwise.
pub fn iiwa14() -> Result<Chain, KinematicsError> {
    Chain::from_urdf_str(IIWA14_URDF, "iiwa_link_0", IIWA14_FLANGE_LINK)
}

/// The link [`iiwa14`] ends at: the media flange, Drake's `iiwa_link_ee_kuka`.
pub const IIWA14_FLANGE_LINK: &str = "iiwa_link_ee_kuka";

/// The Sawyer arm chain from `base` to `right_hand` (7 joints), the frames of the vendor's IK
/// service. The URDF has no acceleration limits: set them with
/// [`Chain::set_acceleration_limits`] before tracking.
///
/// # Errors
/// None in practice (the shipped file is tested); the parser's errors otherwise.
pub fn sawyer() -> Result<Chain, KinematicsError> {
    Chain::from_urdf_str(SAWYER_URDF, "base", "right_hand")
}
