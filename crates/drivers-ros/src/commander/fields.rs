//! Conversions to the fields of ROS messages.

use nalgebra::{Isometry3, Vector3};

/// An `Isometry3` as `geometry_msgs/Pose` fields: position (x, y, z) and orientation (x, y, z, w).
#[must_use]
pub fn pose_fields(pose: &Isometry3<f64>) -> ([f64; 3], [f64; 4]) {
    let t = pose.translation.vector;
    let q = pose.rotation.quaternion();
    ([t.x, t.y, t.z], [q.i, q.j, q.k, q.w])
}

/// A wrench as `geometry_msgs/Wrench` fields: force (N) and torque (N·m).
#[must_use]
pub fn wrench_fields(force_n: &Vector3<f64>, torque_n_m: &Vector3<f64>) -> ([f64; 3], [f64; 3]) {
    (
        [force_n.x, force_n.y, force_n.z],
        [torque_n_m.x, torque_n_m.y, torque_n_m.z],
    )
}
