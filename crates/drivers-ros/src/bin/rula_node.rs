//! The `rula_node` ROS node: see `drivers_ros::ros::rula` and the crate README.

fn main() {
    std::process::exit(drivers_ros::ros::rula::run());
}
