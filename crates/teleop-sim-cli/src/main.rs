//! Run the thesis's teleoperation validation task in simulation.

fn main() {}
