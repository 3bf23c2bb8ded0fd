//! The `follower_node` ROS node: see `drivers_ros::ros::follower` and the crate README.

fn main() {
    std::process::exit(drivers_ros::ros::follower::run());
}
