//! Score postures (RULA, arm-only RULA, REBA) from JSON Lines.

fn main() {}
