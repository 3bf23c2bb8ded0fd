//! The ROS 2 leader_sim node (`drivers_ros2::ros2::leader_sim`).

fn main() {
    std::process::exit(drivers_ros2::ros2::leader_sim::run());
}
