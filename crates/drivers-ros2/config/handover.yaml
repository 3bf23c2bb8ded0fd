# The handover node's parameters with their defaults (drivers-ros2 README, "The handover node").
# `task` (the task file, TOML; `handover example-task` prints one) has no default: give it with
# `-p task:=FILE` or add it here.
handover:
  ros__parameters:
    bind: 0.0.0.0                # the address the UDP socket listens on
    port: 9763                   # MVN's network-stream port
    character: 0                 # the worker's character ID in the stream, 0 to 255
    configuration: full_body     # or upper_body (legs not tracked: h from the task)
    hand: right                  # or left
    scoring: imu_thesis          # or standard
    optimal_window_s: 10.0       # the live optimal frame's window
    update_rate_hz: 10.0         # target updates per second, 0.1 to 100
    hysteresis_m: 0.03           # the follower's deadband
    max_speed_m_per_s: 0.05      # the follower's rate limit
    stale_after_s: 0.5           # the follower holds without a sample this long
    frame_id: base               # the robot base frame the targets are in
    qos:
      targets: {reliability: reliable, durability: volatile, depth: 10}
      status: {reliability: reliable, durability: volatile, depth: 10}
