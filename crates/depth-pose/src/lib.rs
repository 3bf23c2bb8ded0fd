#![doc = include_str!("../README.md")]
//!
//! ## API
//!
//! Live RULA from RGB-D keypoints: deprojection, robust depth, 3D stick model, posture angles.
//!
//! Input: the 17 COCO keypoints of the operator from any 2D detector (MMPose's JSON is read
//! by [`mmpose`]), a depth image aligned to the keypoints' image ([`DepthImage`]: 16-bit PNG
//! or raw Z16), and the RealSense intrinsics ([`Intrinsics`]). Output per frame
//! ([`FrameResult`]): joint centres in the camera frame, the torso and shoulder frames
//! (`camera_from_shoulder`, the EW's placement), the arm angles, the teleoperation thesis's
//! arm-only RULA and the full RULA, each [`Estimate::Unknown`] with its reason where the data
//! do not allow it.
//!
//! ```
//! use depth_pose::synthetic::{Operator, RenderSettings, Scene, Stance};
//! use depth_pose::{Frame, HandleRotation, LiveRula, LiveSettings, Side};
//!
//! // A synthetic operator 1 m from a D435-like camera that stands 35 degrees to the
//! // operator's right; right upper arm hanging, elbow bent 80 degrees (RULA 1); no noise.
//! let scene = Scene::d435_oblique(1.0, 35.0);
//! let mut operator = Operator { stance: Stance::Standing, ..Operator::default() };
//! operator.right.elbow_bend_deg = 80.0;
//! let frame = scene.render(&operator, &RenderSettings::noiseless(), 1)?;
//!
//! let mut live = LiveRula::new(scene.intrinsics, LiveSettings { filter: None, ..scene.settings() })?;
//! let result = live.process(&Frame {
//!     time_s: 0.0,
//!     keypoints: Some(&frame.keypoints),
//!     depth: frame.depth.view(),
//!     handle: Some(HandleRotation { yaw_deg: 0.0, roll_deg: 0.0 }),
//! });
//! let arm = result.arm(Side::Right);
//! let angles = arm.angles.known().expect("every keypoint is visible");
//! assert!((angles.elbow_bend_deg - 80.0).abs() < 3.0);
//! assert_eq!(arm.arm_rula.known().map(|r| r.score), Some(1));
//! # Ok::<(), depth_pose::DepthPoseError>(())
//! ```

pub mod body;
pub mod camera;
pub mod coco;
pub mod depth;
mod error;
mod estimate;
pub mod filter;
mod head;
pub mod intrinsics_io;
pub mod limbs;
mod live;
pub mod mmpose;
mod occlusion;
pub mod report;
pub mod synthetic;

pub use body::{Side, Skeleton3d, UpAxis};
pub use camera::{DeprojectionVariant, DistortionModel, Intrinsics};
pub use coco::{Instance, Joint, Keypoint2d, Keypoints2d, OperatorSelection};
pub use depth::{DepthImage, DepthView, PatchDepthSettings};
pub use error::DepthPoseError;
pub use estimate::{Estimate, KeypointMiss, Unknown};
pub use filter::OneEuroSettings;
pub use live::{
    ArmAngles, ArmResult, Frame, FrameResult, HandleRotation, HeadModel, JointDepthOffsets,
    LiveRula, LiveSettings, OcclusionSettings, PostureSettings, WorksheetInputs,
    device_from_shoulder, evaluate,
};
pub use nalgebra;
pub use rula_core;
