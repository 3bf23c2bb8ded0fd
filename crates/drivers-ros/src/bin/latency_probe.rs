//! The `latency_probe` ROS node: see `drivers_ros::ros::probe` and docs/BENCHMARKS.md.

fn main() {
    std::process::exit(drivers_ros::ros::probe::run());
}
