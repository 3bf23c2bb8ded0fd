//! The `leader_sim_node` ROS node: see `drivers_ros::ros::leader_sim` and the crate README.

fn main() {
    std::process::exit(drivers_ros::ros::leader_sim::run());
}
