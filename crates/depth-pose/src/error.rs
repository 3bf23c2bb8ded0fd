//! The crate's one error type: bad input files and settings.
//!
//! Missing data in a frame (a keypoint below the confidence threshold, a hole in the depth
//! image) is not an error: it makes the affected score [`crate::Unknown`].

use std::path::PathBuf;

/// Why an input could not be read or a setting is invalid.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DepthPoseError {
    /// Camera intrinsics are unusable.
    #[error("invalid intrinsics field {field}: {reason}")]
    InvalidIntrinsics {
        /// The field (`fx`, `model`, `coeffs`, ...).
        field: &'static str,
        /// What is wrong and what is allowed.
        reason: String,
    },
    /// An intrinsics file in one of the tools' formats lacks a field or holds a bad value.
    #[error("{format} intrinsics at {at}: {reason}")]
    IntrinsicsFile {
        /// The format it was read as (`ros camera_info`, `rs-enumerate-devices -c`, ...).
        format: &'static str,
        /// The field, line or stream.
        at: String,
        /// What is wrong and what is expected.
        reason: String,
    },
    /// A JSON document does not parse.
    #[error("invalid {what} json at line {line}, column {column}: {message}")]
    Json {
        /// What the document should hold (`intrinsics`, `mmpose keypoints`).
        what: &'static str,
        /// Line of the error (1-based; 0 if unknown).
        line: usize,
        /// Column of the error (1-based; 0 if unknown).
        column: usize,
        /// The parser's message.
        message: String,
    },
    /// A keypoint document parses as JSON but not as one of the accepted MMPose layouts.
    #[error("mmpose keypoints at {at}: {reason}")]
    Keypoints {
        /// JSON path of the offending value, e.g. `[0].keypoints[5]`.
        at: String,
        /// What is wrong and what is accepted.
        reason: String,
    },
    /// A PNG depth image cannot be decoded or is not a 16-bit single-channel image.
    #[error("depth png: {reason}")]
    Png {
        /// What is wrong.
        reason: String,
    },
    /// A raw Z16 buffer has the wrong length for the image size.
    #[error(
        "raw z16 depth of {got_bytes} bytes does not match {width}x{height} (expected {expected_bytes} bytes)"
    )]
    Z16Length {
        /// Image width in pixels.
        width: u32,
        /// Image height in pixels.
        height: u32,
        /// `2 * width * height`.
        expected_bytes: usize,
        /// Bytes given.
        got_bytes: usize,
    },
    /// A depth PNG declares more pixels than a PNG of unknown size may have.
    #[error(
        "depth png declares {width}x{height} pixels, more than the {max_pixels} allowed (4096x4096)"
    )]
    PngTooLarge {
        /// Width the PNG's header declares.
        width: u32,
        /// Height the PNG's header declares.
        height: u32,
        /// The most pixels allowed ([`crate::depth::MAX_PNG_PIXELS`]).
        max_pixels: u64,
    },
    /// A depth image and the intrinsics disagree on the image size (for a PNG, the size its
    /// header declares, checked before decoding).
    #[error(
        "depth image is {depth_width}x{depth_height} but the intrinsics describe {width}x{height}"
    )]
    SizeMismatch {
        /// Width from the intrinsics.
        width: u32,
        /// Height from the intrinsics.
        height: u32,
        /// Width of the depth image.
        depth_width: u32,
        /// Height of the depth image.
        depth_height: u32,
    },
    /// A setting is outside its allowed range.
    #[error("setting {field} = {value} is invalid: {allowed}")]
    InvalidSetting {
        /// The setting, as a dotted path (`depth.patch_radius_px`).
        field: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range.
        allowed: &'static str,
    },
    /// A rula-core setting is invalid.
    #[error("invalid {group} setting: {cause}")]
    InvalidRulaSetting {
        /// `arm` (the arm-only RULA) or `rula` (the full RULA).
        group: &'static str,
        /// rula-core's error, naming the field and its range.
        cause: rula_core::RulaError,
    },
    /// A file cannot be read.
    #[error("cannot read {}: {cause}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        cause: std::io::Error,
    },
}

/// Checks that a setting is finite and in `[min, max]`.
pub(crate) fn check_setting(
    field: &'static str,
    value: f64,
    min: f64,
    max: f64,
    allowed: &'static str,
) -> Result<(), DepthPoseError> {
    if value.is_finite() && value >= min && value <= max {
        Ok(())
    } else {
        Err(DepthPoseError::InvalidSetting {
            field,
            value,
            allowed,
        })
    }
}

impl DepthPoseError {
    /// [`DepthPoseError::Json`] for a document meant to hold `what`. serde_json's message ends
    /// with " at line L column C"; the error's own message gives the place, so that is cut.
    pub(crate) fn json(what: &'static str, error: &serde_json::Error) -> Self {
        let message = error.to_string();
        let place = format!(" at line {} column {}", error.line(), error.column());
        let message = match message.strip_suffix(&place) {
            Some(stripped) => stripped.to_owned(),
            None => message,
        };
        DepthPoseError::Json {
            what,
            line: error.line(),
            column: error.column(),
            message,
        }
    }
}
