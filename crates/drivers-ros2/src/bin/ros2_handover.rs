//! The ROS 2 handover node (`drivers_ros2::ros2::handover`).

fn main() {
    std::process::exit(drivers_ros2::ros2::handover::run());
}
