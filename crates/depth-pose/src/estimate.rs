//! Known values and "unknown, because ..." outcomes.

use rula_core::RulaError;

use crate::coco::Joint;

/// Why one keypoint has no 3D position in this frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum KeypointMiss {
    /// The detector gave no value (no person, or a `null` keypoint).
    NotDetected,
    /// The detector's confidence is below the threshold.
    LowConfidence {
        /// The detector's score.
        score: f64,
        /// The threshold ([`crate::LiveSettings::confidence_threshold`]).
        threshold: f64,
    },
    /// The keypoint lies outside the depth image (or its coordinates are not finite).
    OutsideImage,
    /// Too few depth pixels around the keypoint agree (holes, edges, out of range).
    NoDepth {
        /// Agreeing pixels found.
        inliers: u32,
        /// Agreeing pixels required.
        required: u32,
    },
    /// Self-occlusion: the keypoint's depth lies in front of every place the calibrated limb
    /// length allows for it (its depth is another body part's, usually the forearm or the hand
    /// in front of it).
    Occluded {
        /// How far in front of the nearest allowed place, metres.
        in_front_m: f64,
        /// The segment whose length was used (`right upper arm`).
        segment: &'static str,
    },
}

/// Why a value is unknown in this frame.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Unknown {
    /// A keypoint the value needs is missing.
    Keypoint {
        /// The keypoint.
        joint: Joint,
        /// Why it is missing.
        miss: KeypointMiss,
    },
    /// The keypoints are present but their geometry does not define the value.
    Degenerate {
        /// What is degenerate.
        what: &'static str,
    },
    /// A recovered body segment has an impossible length (usually an occluded keypoint whose
    /// depth belongs to the body part in front of it).
    ImplausibleSegment {
        /// The segment (`right upper arm`).
        segment: &'static str,
        /// Its recovered length, metres.
        length_m: f64,
        /// Shortest accepted, metres.
        min_m: f64,
        /// Longest accepted, metres.
        max_m: f64,
    },
    /// The arm-only RULA needs the handle's yaw and roll, and the frame gave none.
    HandleRotationNotSupplied,
    /// The frame itself is unusable.
    InvalidFrame {
        /// What is wrong.
        what: &'static str,
    },
    /// The depth image's size is not the intrinsics' (the frame cannot be scored at all).
    DepthSizeMismatch {
        /// Width of the depth image, pixels.
        depth_width: u32,
        /// Height of the depth image, pixels.
        depth_height: u32,
        /// Width the intrinsics describe, pixels.
        width: u32,
        /// Height the intrinsics describe, pixels.
        height: u32,
    },
    /// rula-core rejected the values (an angle outside the human range).
    Rejected(RulaError),
}

impl std::fmt::Display for Unknown {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Keypoint { joint, miss } => match miss {
                KeypointMiss::NotDetected => write!(f, "{joint} not detected"),
                KeypointMiss::LowConfidence { score, threshold } => {
                    write!(f, "{joint} confidence {score:.3} below {threshold}")
                }
                KeypointMiss::OutsideImage => write!(f, "{joint} outside the depth image"),
                KeypointMiss::Occluded {
                    in_front_m,
                    segment,
                } => write!(
                    f,
                    "{joint} occluded: its depth is {in_front_m:.3} m in front of where the calibrated {segment} length allows"
                ),
                KeypointMiss::NoDepth { inliers, required } => {
                    write!(
                        f,
                        "{joint} has no valid depth ({inliers} of {required} pixels)"
                    )
                }
            },
            Self::Degenerate { what } => write!(f, "degenerate geometry: {what}"),
            Self::ImplausibleSegment {
                segment,
                length_m,
                min_m,
                max_m,
            } => {
                write!(
                    f,
                    "{segment} length {length_m:.3} m outside [{min_m}, {max_m}] m (occlusion?)"
                )
            }
            Self::HandleRotationNotSupplied => f.write_str("handle rotation not supplied"),
            Self::InvalidFrame { what } => write!(f, "invalid frame: {what}"),
            Self::DepthSizeMismatch {
                depth_width,
                depth_height,
                width,
                height,
            } => write!(
                f,
                "invalid frame: depth image is {depth_width}x{depth_height} but the intrinsics describe {width}x{height}"
            ),
            Self::Rejected(e) => write!(f, "rejected by rula-core: {e}"),
        }
    }
}

/// A value of this frame, or the reason it is unknown. Never a guess.
#[derive(Debug, Clone, PartialEq)]
pub enum Estimate<T> {
    /// The value.
    Known(T),
    /// Why there is none.
    Unknown(Unknown),
}

impl<T> Estimate<T> {
    /// The value, if known.
    #[must_use]
    pub fn known(&self) -> Option<&T> {
        match self {
            Self::Known(v) => Some(v),
            Self::Unknown(_) => None,
        }
    }

    /// The reason, if unknown.
    #[must_use]
    pub fn reason(&self) -> Option<&Unknown> {
        match self {
            Self::Known(_) => None,
            Self::Unknown(u) => Some(u),
        }
    }

    /// Whether the value is known.
    #[must_use]
    pub fn is_known(&self) -> bool {
        matches!(self, Self::Known(_))
    }

    /// Converts to a `Result` (for `?` inside computations).
    ///
    /// # Errors
    /// The [`Unknown`] reason.
    pub fn into_result(self) -> Result<T, Unknown> {
        match self {
            Self::Known(v) => Ok(v),
            Self::Unknown(u) => Err(u),
        }
    }

    /// Borrowing conversion to a `Result`.
    ///
    /// # Errors
    /// A copy of the [`Unknown`] reason.
    pub fn as_result(&self) -> Result<&T, Unknown> {
        match self {
            Self::Known(v) => Ok(v),
            Self::Unknown(u) => Err(u.clone()),
        }
    }
}

impl<T> From<Result<T, Unknown>> for Estimate<T> {
    fn from(r: Result<T, Unknown>) -> Self {
        match r {
            Ok(v) => Self::Known(v),
            Err(u) => Self::Unknown(u),
        }
    }
}
