# The RULA node's parameters with their defaults (drivers-ros2 README, "The RULA node").
rula:
  ros__parameters:
    keypoints_frame: operator_body  # the only accepted frame_id of operator/arm_keypoints
    leader_frame: leader_base       # the only accepted frame_id of leader/pose
    arm: right                      # or left (x mirrored before scoring)
    handle_timeout_s: 0.5           # an older handle pose leaves the score unknown
    qos:
      keypoints: {reliability: best_effort, durability: volatile, depth: 10}
      leader: {reliability: best_effort, durability: volatile, depth: 10}
      rula: {reliability: reliable, durability: volatile, depth: 10}
      rula_score: {reliability: reliable, durability: volatile, depth: 10}
      diagnostics: {reliability: reliable, durability: volatile, depth: 10}
