//! The `handover_node` ROS node: see `drivers_ros::ros::handover` and the crate README.

fn main() {
    std::process::exit(drivers_ros::ros::handover::run());
}
