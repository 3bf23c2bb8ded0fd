//! What the nodes' message handling shares: the gate's rejections counted by kind (the
//! commander's and the RULA node's counters), a message stamp and a `PoseStamped` as
//! drivers-ros's gate takes them, and a node's `/diagnostics` array of one status.

use drivers_ros::gate::{PoseInput, Rejection, RejectionKind, Stamp};

use crate::msg;

/// The gate's rejections of one input, counted by kind (drivers-ros's [`RejectionKind`], a
/// wrong `frame_id` apart), reported on `/diagnostics` as `rejected_<kind>`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct GateRejections {
    /// NaN or infinite fields.
    pub non_finite: u64,
    /// A `frame_id` other than the expected one.
    pub wrong_frame: u64,
    /// Otherwise malformed (a bad quaternion or stamp, the wrong number of poses, an
    /// implausible posture).
    pub malformed: u64,
    /// Not newer than the last accepted message.
    pub out_of_order: u64,
}

impl GateRejections {
    /// Counts one rejection under its kind.
    pub fn count(&mut self, r: &Rejection) {
        match (r, r.kind()) {
            (Rejection::WrongFrame { .. }, _) => self.wrong_frame += 1,
            (_, RejectionKind::NonFinite) => self.non_finite += 1,
            (_, RejectionKind::OutOfOrder) => self.out_of_order += 1,
            (_, RejectionKind::Malformed) => self.malformed += 1,
        }
    }

    /// All rejections together.
    #[must_use]
    pub fn total(&self) -> u64 {
        self.non_finite + self.wrong_frame + self.malformed + self.out_of_order
    }
}

/// A message stamp as the gate's [`Stamp`] (a negative `sec` becomes 0).
#[must_use]
pub fn gate_stamp(t: msg::Time) -> Stamp {
    Stamp {
        sec: u32::try_from(t.sec).unwrap_or(0),
        nsec: t.nanosec,
    }
}

/// A received `PoseStamped` as the gate's input, with `frame_id` as the frame it is in (the
/// message's own, or the one a node substitutes for an empty one).
#[must_use]
pub fn pose_input<'a>(m: &msg::PoseStamped, frame_id: &'a str) -> PoseInput<'a> {
    let (p, q) = (m.pose.position, m.pose.orientation);
    PoseInput {
        stamp: gate_stamp(m.header.stamp),
        frame_id,
        position_m: [p.x, p.y, p.z],
        orientation_xyzw: [q.x, q.y, q.z, q.w],
    }
}

/// A `DiagnosticArray` holding one status (`level` 0 OK, 1 WARN, 2 ERROR) named `name`, of
/// `hardware_id`, with `values` as its key-value pairs in order.
#[must_use]
pub fn status_array(
    name: &str,
    hardware_id: &str,
    header: msg::Header,
    level: u8,
    message: String,
    values: Vec<(String, String)>,
) -> msg::DiagnosticArray {
    msg::DiagnosticArray {
        header,
        status: vec![msg::DiagnosticStatus {
            level,
            name: name.to_owned(),
            message,
            hardware_id: hardware_id.to_owned(),
            values: values
                .into_iter()
                .map(|(key, value)| msg::KeyValue { key, value })
                .collect(),
        }],
    }
}

/// A node's counters as `/diagnostics` key-value pairs, in their order.
#[must_use]
pub fn counter_values(counters: &[(&str, u64)]) -> Vec<(String, String)> {
    counters
        .iter()
        .map(|(k, v)| ((*k).to_owned(), v.to_string()))
        .collect()
}

/// The header of a node's `/diagnostics` array: `stamp`, no frame.
#[must_use]
pub fn diagnostics_header(stamp: msg::Time) -> msg::Header {
    msg::Header {
        stamp,
        frame_id: String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_rejection_is_counted_under_its_kind_and_a_wrong_frame_apart() {
        let mut c = GateRejections::default();
        c.count(&Rejection::WrongFrame {
            expected: "device".into(),
            found: "world".into(),
        });
        c.count(&Rejection::NonFinite {
            field: "pose.position.x",
        });
        c.count(&Rejection::Implausible {
            reason: "not a unit quaternion".into(),
        });
        assert_eq!(
            c,
            GateRejections {
                non_finite: 1,
                wrong_frame: 1,
                malformed: 1,
                out_of_order: 0,
            }
        );
        assert_eq!(c.total(), 3);
    }

    #[test]
    fn a_pose_stamped_becomes_the_gates_input_field_by_field() {
        let m = msg::PoseStamped {
            header: msg::Header {
                stamp: msg::Time {
                    sec: -1,
                    nanosec: 7,
                },
                frame_id: "device".into(),
            },
            pose: msg::Pose {
                position: msg::Point {
                    x: 1.0,
                    y: 2.0,
                    z: 3.0,
                },
                orientation: msg::Quaternion {
                    x: 0.0,
                    y: 0.6,
                    z: 0.0,
                    w: 0.8,
                },
            },
        };
        let input = pose_input(&m, "leader");
        assert_eq!(input.stamp, Stamp { sec: 0, nsec: 7 });
        assert_eq!(input.frame_id, "leader");
        assert_eq!(input.position_m, [1.0, 2.0, 3.0]);
        assert_eq!(input.orientation_xyzw, [0.0, 0.6, 0.0, 0.8]);
    }
}
