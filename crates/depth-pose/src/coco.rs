//! The COCO-17 body keypoint layout and 2D detections.

use nalgebra::Point2;

/// The 17 COCO body keypoints, in the order every COCO-trained detector writes them
/// (MMPose, RTMPose, Detectron2, YOLO-pose; the first 17 of Halpe-26 and COCO-WholeBody).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[allow(missing_docs, reason = "the names are the COCO keypoint names")]
pub enum Joint {
    Nose,
    LeftEye,
    RightEye,
    LeftEar,
    RightEar,
    LeftShoulder,
    RightShoulder,
    LeftElbow,
    RightElbow,
    LeftWrist,
    RightWrist,
    LeftHip,
    RightHip,
    LeftKnee,
    RightKnee,
    LeftAnkle,
    RightAnkle,
}

impl Joint {
    /// Every joint in COCO order (`ALL[j.index()] == j`).
    pub const ALL: [Self; 17] = [
        Self::Nose,
        Self::LeftEye,
        Self::RightEye,
        Self::LeftEar,
        Self::RightEar,
        Self::LeftShoulder,
        Self::RightShoulder,
        Self::LeftElbow,
        Self::RightElbow,
        Self::LeftWrist,
        Self::RightWrist,
        Self::LeftHip,
        Self::RightHip,
        Self::LeftKnee,
        Self::RightKnee,
        Self::LeftAnkle,
        Self::RightAnkle,
    ];

    /// The index in the COCO-17 layout (0 = nose .. 16 = right ankle).
    #[must_use]
    pub fn index(self) -> usize {
        self as usize
    }

    /// The COCO name (`left_shoulder`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Nose => "nose",
            Self::LeftEye => "left_eye",
            Self::RightEye => "right_eye",
            Self::LeftEar => "left_ear",
            Self::RightEar => "right_ear",
            Self::LeftShoulder => "left_shoulder",
            Self::RightShoulder => "right_shoulder",
            Self::LeftElbow => "left_elbow",
            Self::RightElbow => "right_elbow",
            Self::LeftWrist => "left_wrist",
            Self::RightWrist => "right_wrist",
            Self::LeftHip => "left_hip",
            Self::RightHip => "right_hip",
            Self::LeftKnee => "left_knee",
            Self::RightKnee => "right_knee",
            Self::LeftAnkle => "left_ankle",
            Self::RightAnkle => "right_ankle",
        }
    }
}

impl std::fmt::Display for Joint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// One detected 2D keypoint: pixel coordinates (librealsense convention: `[0, 0]` is the centre
/// of the top-left pixel) and the detector's confidence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Keypoint2d {
    /// Pixel position.
    pub pixel: Point2<f64>,
    /// Detector confidence (MMPose's `keypoint_scores`; heatmap models give 0..1, SimCC
    /// models such as RTMPose may exceed 1).
    pub score: f64,
}

/// The 17 keypoints of one person; `None` where the detector gave no value.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Keypoints2d {
    points: [Option<Keypoint2d>; 17],
}

impl Keypoints2d {
    /// Keypoints in COCO order.
    #[must_use]
    pub fn new(points: [Option<Keypoint2d>; 17]) -> Self {
        Self { points }
    }

    /// The keypoint of a joint.
    #[must_use]
    pub fn get(&self, joint: Joint) -> Option<Keypoint2d> {
        self.points[joint.index()]
    }

    /// Replaces the keypoint of a joint.
    pub fn set(&mut self, joint: Joint, keypoint: Option<Keypoint2d>) {
        self.points[joint.index()] = keypoint;
    }

    /// All keypoints in COCO order.
    #[must_use]
    pub fn as_array(&self) -> &[Option<Keypoint2d>; 17] {
        &self.points
    }

    /// Mean confidence over the 17 joints (a missing joint counts as 0).
    #[must_use]
    pub fn mean_score(&self) -> f64 {
        self.points
            .iter()
            .map(|k| k.map_or(0.0, |k| k.score))
            .sum::<f64>()
            / 17.0
    }

    /// Area of the axis-aligned box around the detected keypoints, in square pixels.
    #[must_use]
    pub fn extent_area_px2(&self) -> f64 {
        let mut lo = Point2::new(f64::INFINITY, f64::INFINITY);
        let mut hi = Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
        for k in self.points.iter().flatten() {
            lo = lo.inf(&k.pixel);
            hi = hi.sup(&k.pixel);
        }
        if lo.x <= hi.x {
            (hi.x - lo.x) * (hi.y - lo.y)
        } else {
            0.0
        }
    }
}

/// One detected person.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Instance {
    /// The person's keypoints.
    pub keypoints: Keypoints2d,
    /// Bounding box `[x1, y1, x2, y2]` in pixels, where the file gives one.
    pub bbox: Option<[f64; 4]>,
    /// The person detector's confidence, where the file gives one.
    pub bbox_score: Option<f64>,
}

/// How to pick the operator among the people in a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OperatorSelection {
    /// The person with the highest mean keypoint confidence (default: the operator sits
    /// close to the camera and is seen best).
    #[default]
    HighestMeanScore,
    /// The person with the largest bounding box (from the file, or around the keypoints).
    LargestBox,
    /// The `n`-th person in the file's order (0-based).
    Index(usize),
}

impl OperatorSelection {
    /// The selected person, or `None` for an empty frame (or an index past the end).
    #[must_use]
    pub fn select<'a>(&self, instances: &'a [Instance]) -> Option<&'a Instance> {
        let by =
            |f: &dyn Fn(&Instance) -> f64| instances.iter().max_by(|a, b| f(a).total_cmp(&f(b)));
        match *self {
            Self::HighestMeanScore => by(&|i| i.keypoints.mean_score()),
            Self::LargestBox => by(&|i| {
                i.bbox.map_or_else(
                    || i.keypoints.extent_area_px2(),
                    |b| (b[2] - b[0]).abs() * (b[3] - b[1]).abs(),
                )
            }),
            Self::Index(n) => instances.get(n),
        }
    }
}
