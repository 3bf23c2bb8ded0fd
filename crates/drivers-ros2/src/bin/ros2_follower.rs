//! The ROS 2 follower node (`drivers_ros2::ros2::follower`).

fn main() {
    std::process::exit(drivers_ros2::ros2::follower::run());
}
