//! Score a sequence of RGB-D keypoint frames with RULA.

fn main() {}
