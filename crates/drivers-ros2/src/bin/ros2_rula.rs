//! The ROS 2 RULA node (`drivers_ros2::ros2::rula`).

fn main() {
    std::process::exit(drivers_ros2::ros2::rula::run());
}
