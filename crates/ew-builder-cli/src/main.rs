//! Build and check per-operator Ergonomic Workspace files.

fn main() {}
