//! Live RULA from RGB-D keypoints: deprojection, robust depth, 3D stick model, posture angles.
