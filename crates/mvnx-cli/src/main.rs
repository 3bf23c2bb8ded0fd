//! Score Xsens MVNX recordings with REBA frame by frame.

fn main() {}
