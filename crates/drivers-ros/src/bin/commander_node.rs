//! The `commander_node` ROS node: see `drivers_ros::ros::commander` and the crate README.

fn main() {
    std::process::exit(drivers_ros::ros::commander::run());
}
