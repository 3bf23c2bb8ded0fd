//! Ergonomic Workspace file format and exact inside/closest-point queries at haptic rates.
