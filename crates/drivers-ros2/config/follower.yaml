# The follower node's parameters with their defaults (drivers-ros2 README, "Parameters").
follower:
  ros__parameters:
    rate_hz: 1000.0
    reference_frame: iiwa_link_0
    initial_positions: [0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0]
    start_from_joint_states: false  # true with a real robot: start at the measured state
    publish_joint_states: false     # true in simulation only: commanded positions as /joint_states
    output: joint_state             # or forward_command (/<controller>/commands)
    controller: forward_position_controller
    joint_names: [A1, A2, A3, A4, A5, A6, A7]
    reference_timeout_s: 0.05
    max_reference_jump_m: 0.05
    error_gain_per_s: 100.0
    max_linear_speed_m_per_s: 0.5
    max_angular_speed_rad_per_s: 1.0
    qos:
      reference: {reliability: reliable, durability: volatile, depth: 10}
      command: {reliability: reliable, durability: volatile, depth: 10}
      joint_states: {reliability: best_effort, durability: volatile, depth: 10}
