//! The ROS 2 commander node (`drivers_ros2::ros2::commander`).

fn main() {
    std::process::exit(drivers_ros2::ros2::commander::run());
}
