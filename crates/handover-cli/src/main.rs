//! Plan REBA-driven cobot handover targets from an MVNX recording.

fn main() {}
