# The leader simulator's parameters with their defaults (drivers-ros2 README, "Parameters").
leader_sim:
  ros__parameters:
    message_type: pose_stamped      # or point (on leader/position)
    frame_id: leader_base
    rate_hz: 1000.0
    log_file: ""                    # a CSV log to replay; empty: the scripted trajectory
    centre_xyz: [0.0, 0.0, 0.0]
    amplitude_xyz: [0.0, 0.08, 0.0]
    yaw_amplitude_deg: 25.0
    period_s: 8.0
    at_end: repeat                  # or stop, exit
    duration_s: 0.0                 # 0: until shut down
    qos:
      leader: {reliability: best_effort, durability: volatile, depth: 10}
