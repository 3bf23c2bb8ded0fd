//! Sweep throughput and the end-to-end default build (criterion).

fn main() {}
