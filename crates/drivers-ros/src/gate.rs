//! Validation of incoming messages: what a node accepts, and the one log line for what it
//! rejects.
//!
//! A rejected message is never forwarded. Every check has its own [`Rejection`] variant, so a
//! log line names what was wrong; [`LogThrottle`] keeps a flood of bad messages from flooding
//! the log (every rejection is still counted).

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

/// A ROS time stamp (`secs`, `nsecs`), as in `std_msgs/Header`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default, Hash)]
pub struct Stamp {
    /// Whole seconds.
    pub sec: u32,
    /// Nanoseconds, `< 1_000_000_000` in a well-formed stamp.
    pub nsec: u32,
}

impl Stamp {
    /// A stamp from nanoseconds (saturating at the largest representable stamp).
    #[must_use]
    pub fn from_nanos(nanos: u64) -> Self {
        let sec = u32::try_from(nanos / 1_000_000_000).unwrap_or(u32::MAX);
        let nsec = u32::try_from(nanos % 1_000_000_000).unwrap_or(0);
        Self { sec, nsec }
    }

    /// The stamp in nanoseconds.
    #[must_use]
    pub fn as_nanos(&self) -> u64 {
        u64::from(self.sec) * 1_000_000_000 + u64::from(self.nsec)
    }

    /// The stamp in seconds.
    #[must_use]
    pub fn as_secs_f64(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nsec) * 1e-9
    }

    /// Whether the stamp is zero (the message was never stamped).
    #[must_use]
    pub fn is_zero(&self) -> bool {
        self.sec == 0 && self.nsec == 0
    }
}

impl std::fmt::Display for Stamp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}.{:09}", self.sec, self.nsec)
    }
}

/// A `geometry_msgs/PoseStamped` as plain data, field for field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseInput<'a> {
    /// `header.stamp`.
    pub stamp: Stamp,
    /// `header.frame_id`.
    pub frame_id: &'a str,
    /// `pose.position` (x, y, z), metres.
    pub position_m: [f64; 3],
    /// `pose.orientation` (x, y, z, w).
    pub orientation_xyzw: [f64; 4],
}

/// Why a message was rejected. `Display` is the log line's reason.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Rejection {
    /// A NaN or infinite field.
    NonFinite {
        /// The field (`pose.position.x`, ...).
        field: &'static str,
    },
    /// The orientation quaternion's norm is further from 1 than the tolerance.
    NonUnitQuaternion {
        /// Its norm.
        norm: f64,
        /// The accepted deviation from 1.
        tolerance: f64,
    },
    /// `header.frame_id` is not the expected frame.
    WrongFrame {
        /// The frame the node expects.
        expected: String,
        /// The frame in the message.
        found: String,
    },
    /// `header.stamp` is zero while the node uses header stamps.
    Unstamped,
    /// `header.stamp.nsecs` is not below one second.
    MalformedStamp {
        /// The nanoseconds field.
        nsec: u32,
    },
    /// The stamp is not later than the last accepted one (out of order or a duplicate).
    NotNewer {
        /// The message's stamp.
        stamp: Stamp,
        /// The last accepted stamp.
        last: Stamp,
    },
    /// The content is well formed but not a plausible body posture (rula-core's reason).
    Implausible {
        /// Why.
        reason: String,
    },
    /// The message has the wrong number of elements (e.g. keypoints).
    WrongLength {
        /// The field.
        field: &'static str,
        /// Elements found.
        found: usize,
        /// Elements expected.
        expected: usize,
    },
}

impl Rejection {
    /// A short, stable name of the kind of rejection (for counters and diagnostics).
    #[must_use]
    pub fn kind(&self) -> RejectionKind {
        match self {
            Self::NonFinite { .. } => RejectionKind::NonFinite,
            Self::NonUnitQuaternion { .. }
            | Self::WrongFrame { .. }
            | Self::Unstamped
            | Self::MalformedStamp { .. }
            | Self::WrongLength { .. }
            | Self::Implausible { .. } => RejectionKind::Malformed,
            Self::NotNewer { .. } => RejectionKind::OutOfOrder,
        }
    }
}

impl std::fmt::Display for Rejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NonFinite { field } => write!(f, "{field} is not finite"),
            Self::NonUnitQuaternion { norm, tolerance } => write!(
                f,
                "orientation quaternion has norm {norm}, allowed 1 ± {tolerance}"
            ),
            Self::WrongFrame { expected, found } => {
                write!(f, "header.frame_id is {found:?}, expected {expected:?}")
            }
            Self::Unstamped => f.write_str("header.stamp is zero (the sender did not stamp it)"),
            Self::MalformedStamp { nsec } => {
                write!(f, "header.stamp.nsecs is {nsec}, allowed below 1000000000")
            }
            Self::NotNewer { stamp, last } => write!(
                f,
                "header.stamp {stamp} is not later than the last accepted {last} (out of order or repeated)"
            ),
            Self::Implausible { reason } => write!(f, "not a plausible posture: {reason}"),
            Self::WrongLength {
                field,
                found,
                expected,
            } => {
                write!(f, "{field} has {found} elements, expected {expected}")
            }
        }
    }
}

/// The three classes of bad input that diagnostics count separately.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RejectionKind {
    /// NaN or infinite values.
    NonFinite,
    /// Wrong frame, bad quaternion, unstamped or malformed stamp, wrong length.
    Malformed,
    /// Not newer than the last accepted message.
    OutOfOrder,
}

impl RejectionKind {
    /// All kinds, in the order diagnostics list them.
    pub const ALL: [RejectionKind; 3] = [Self::NonFinite, Self::Malformed, Self::OutOfOrder];

    /// The name used in diagnostics (`rejected_non_finite`, ...).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::NonFinite => "non_finite",
            Self::Malformed => "malformed",
            Self::OutOfOrder => "out_of_order",
        }
    }

    /// Index into a per-kind counter array.
    #[must_use]
    pub fn index(self) -> usize {
        match self {
            Self::NonFinite => 0,
            Self::Malformed => 1,
            Self::OutOfOrder => 2,
        }
    }
}

/// Which time a node takes as a message's time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StampSource {
    /// `header.stamp`; unstamped messages are rejected. The default: the device's own clock is
    /// the one the watchdog and the velocity law should see.
    #[default]
    Header,
    /// The time the node received the message (for senders that do not stamp).
    Receive,
}

/// Settings of a [`PoseGate`].
#[derive(Debug, Clone, PartialEq)]
pub struct PoseGateSettings {
    /// The only accepted `header.frame_id`. Default for the leader: `"leader_base"`.
    pub frame_id: String,
    /// The accepted deviation of the quaternion's norm from 1; accepted quaternions are
    /// renormalised. Default 1e-3 (a hand-typed `0.7071` passes, a zero quaternion does not).
    pub quaternion_tolerance: f64,
    /// Which time is the message's time. Default [`StampSource::Header`].
    pub stamp_source: StampSource,
}

/// An accepted pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AcceptedPose {
    /// The message's time (per [`StampSource`]).
    pub stamp: Stamp,
    /// The pose, with a unit quaternion.
    pub pose: Isometry3<f64>,
}

/// Validates a stream of `PoseStamped` messages: finite fields, a unit quaternion, the
/// expected frame, a well-formed stamp later than the last accepted one.
#[derive(Debug, Clone)]
pub struct PoseGate {
    settings: PoseGateSettings,
    last: Option<Stamp>,
}

impl PoseGate {
    /// A gate that has accepted nothing yet.
    #[must_use]
    pub fn new(settings: PoseGateSettings) -> Self {
        Self {
            settings,
            last: None,
        }
    }

    /// The settings.
    #[must_use]
    pub fn settings(&self) -> &PoseGateSettings {
        &self.settings
    }

    /// Checks one message received at `received`; on success it becomes the last accepted one.
    ///
    /// # Errors
    ///
    /// The first check that fails, in the order: finite fields, quaternion norm, frame,
    /// stamp, order. A rejected message changes nothing.
    pub fn accept(
        &mut self,
        msg: &PoseInput<'_>,
        received: Stamp,
    ) -> Result<AcceptedPose, Rejection> {
        const POSITION: [&str; 3] = ["pose.position.x", "pose.position.y", "pose.position.z"];
        const ORIENTATION: [&str; 4] = [
            "pose.orientation.x",
            "pose.orientation.y",
            "pose.orientation.z",
            "pose.orientation.w",
        ];
        for (value, field) in msg.position_m.iter().zip(POSITION) {
            if !value.is_finite() {
                return Err(Rejection::NonFinite { field });
            }
        }
        for (value, field) in msg.orientation_xyzw.iter().zip(ORIENTATION) {
            if !value.is_finite() {
                return Err(Rejection::NonFinite { field });
            }
        }
        let [x, y, z, w] = msg.orientation_xyzw;
        let q = Quaternion::new(w, x, y, z);
        let norm = q.norm();
        if (norm - 1.0).abs() > self.settings.quaternion_tolerance {
            return Err(Rejection::NonUnitQuaternion {
                norm,
                tolerance: self.settings.quaternion_tolerance,
            });
        }
        if msg.frame_id != self.settings.frame_id {
            return Err(Rejection::WrongFrame {
                expected: self.settings.frame_id.clone(),
                found: msg.frame_id.to_owned(),
            });
        }
        let stamp = self.stamp_of(msg.stamp, received)?;
        self.check_order(stamp)?;
        self.last = Some(stamp);
        let position = msg.position_m;
        Ok(AcceptedPose {
            stamp,
            pose: Isometry3::from_parts(
                Translation3::new(position[0], position[1], position[2]),
                UnitQuaternion::new_normalize(q),
            ),
        })
    }

    fn stamp_of(&self, stamp: Stamp, received: Stamp) -> Result<Stamp, Rejection> {
        match self.settings.stamp_source {
            StampSource::Receive => Ok(received),
            StampSource::Header => check_stamp(stamp),
        }
    }

    fn check_order(&self, stamp: Stamp) -> Result<(), Rejection> {
        match self.last {
            Some(last) if stamp <= last => Err(Rejection::NotNewer { stamp, last }),
            _ => Ok(()),
        }
    }
}

/// Checks that a header stamp is set and well formed.
///
/// # Errors
///
/// [`Rejection::Unstamped`] for zero, [`Rejection::MalformedStamp`] for `nsec >= 1e9`.
pub fn check_stamp(stamp: Stamp) -> Result<Stamp, Rejection> {
    if stamp.is_zero() {
        Err(Rejection::Unstamped)
    } else if stamp.nsec >= 1_000_000_000 {
        Err(Rejection::MalformedStamp { nsec: stamp.nsec })
    } else {
        Ok(stamp)
    }
}

/// Orders a stream of stamps: accepts only stamps later than the last accepted one.
#[derive(Debug, Clone, Copy, Default)]
pub struct StampOrder {
    last: Option<Stamp>,
}

impl StampOrder {
    /// Accepts `stamp` if it is later than the last accepted one.
    ///
    /// # Errors
    ///
    /// [`Rejection::NotNewer`] otherwise (nothing changes).
    pub fn accept(&mut self, stamp: Stamp) -> Result<(), Rejection> {
        if let Some(last) = self.last
            && stamp <= last
        {
            return Err(Rejection::NotNewer { stamp, last });
        }
        self.last = Some(stamp);
        Ok(())
    }
}

/// What to do with one log line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogDecision {
    /// Write it.
    Write,
    /// Write it, preceded by a line saying that `suppressed` earlier lines were dropped.
    WriteAfterSuppressed {
        /// Lines dropped since the last one written.
        suppressed: u64,
    },
    /// Drop it (counted, reported with the next written line).
    Suppress,
}

/// At most `burst` rejection lines per window (default one second): the first rejections of a
/// flood are each logged on their own line, the rest are counted and reported once the window
/// has passed.
#[derive(Debug, Clone)]
pub struct LogThrottle {
    burst: u32,
    window_ns: u64,
    window_start_ns: Option<u64>,
    in_window: u32,
    suppressed: u64,
}

impl LogThrottle {
    /// `burst` lines per `window_ns` nanoseconds.
    #[must_use]
    pub fn new(burst: u32, window_ns: u64) -> Self {
        Self {
            burst,
            window_ns,
            window_start_ns: None,
            in_window: 0,
            suppressed: 0,
        }
    }

    /// Decides about a line at `now_ns` (monotonic nanoseconds).
    pub fn decide(&mut self, now_ns: u64) -> LogDecision {
        let fresh = self
            .window_start_ns
            .is_none_or(|start| now_ns.saturating_sub(start) >= self.window_ns);
        if fresh {
            self.window_start_ns = Some(now_ns);
            self.in_window = 0;
        }
        if self.in_window >= self.burst {
            self.suppressed += 1;
            return LogDecision::Suppress;
        }
        self.in_window += 1;
        match std::mem::take(&mut self.suppressed) {
            0 => LogDecision::Write,
            suppressed => LogDecision::WriteAfterSuppressed { suppressed },
        }
    }
}

impl Default for LogThrottle {
    /// 10 lines per second.
    fn default() -> Self {
        Self::new(10, 1_000_000_000)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gate() -> PoseGate {
        PoseGate::new(PoseGateSettings {
            frame_id: "leader_base".into(),
            quaternion_tolerance: 1e-3,
            stamp_source: StampSource::Header,
        })
    }

    fn pose(sec: u32, nsec: u32) -> PoseInput<'static> {
        PoseInput {
            stamp: Stamp { sec, nsec },
            frame_id: "leader_base",
            position_m: [0.01, 0.02, 0.03],
            orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
        }
    }

    const NOW: Stamp = Stamp { sec: 100, nsec: 0 };

    #[test]
    #[allow(
        clippy::approx_constant,
        reason = "a quaternion hand-typed to four digits, as rostopic users type it"
    )]
    fn a_good_pose_is_accepted_and_converted() {
        let mut g = gate();
        let mut m = pose(10, 5);
        // 90° about z, hand-typed to four digits.
        m.orientation_xyzw = [0.0, 0.0, 0.7071, 0.7071];
        let a = g.accept(&m, NOW).unwrap();
        assert_eq!(a.stamp, Stamp { sec: 10, nsec: 5 });
        assert!((a.pose.translation.vector.y - 0.02).abs() < 1e-15);
        let x_axis = a.pose.rotation * nalgebra::Vector3::x();
        assert!(
            (x_axis - nalgebra::Vector3::y()).norm() < 1e-12,
            "renormalised quaternion"
        );
    }

    #[test]
    fn each_bad_field_is_named() {
        let mut g = gate();
        let mut m = pose(1, 0);
        m.position_m[1] = f64::NAN;
        assert_eq!(
            g.accept(&m, NOW).unwrap_err().to_string(),
            "pose.position.y is not finite"
        );
        let mut m = pose(1, 0);
        m.orientation_xyzw[3] = f64::INFINITY;
        assert_eq!(
            g.accept(&m, NOW).unwrap_err().kind(),
            RejectionKind::NonFinite
        );
        let mut m = pose(1, 0);
        m.orientation_xyzw = [0.0; 4];
        assert!(matches!(
            g.accept(&m, NOW),
            Err(Rejection::NonUnitQuaternion { .. })
        ));
        let mut m = pose(1, 0);
        m.frame_id = "world";
        assert_eq!(
            g.accept(&m, NOW).unwrap_err().to_string(),
            "header.frame_id is \"world\", expected \"leader_base\""
        );
        assert_eq!(
            g.accept(&pose(0, 0), NOW).unwrap_err(),
            Rejection::Unstamped
        );
        assert_eq!(
            g.accept(&pose(1, 1_000_000_000), NOW).unwrap_err(),
            Rejection::MalformedStamp {
                nsec: 1_000_000_000
            }
        );
        // Nothing was accepted: the first good message still passes.
        assert!(g.accept(&pose(1, 0), NOW).is_ok());
    }

    #[test]
    fn out_of_order_and_repeated_stamps_are_rejected_without_changing_state() {
        let mut g = gate();
        g.accept(&pose(5, 0), NOW).unwrap();
        let e = g.accept(&pose(4, 999_999_999), NOW).unwrap_err();
        assert_eq!(e.kind(), RejectionKind::OutOfOrder);
        assert_eq!(
            e.to_string(),
            "header.stamp 4.999999999 is not later than the last accepted 5.000000000 (out of order or repeated)"
        );
        assert!(g.accept(&pose(5, 0), NOW).is_err(), "a repeat is rejected");
        assert!(g.accept(&pose(5, 1), NOW).is_ok());
    }

    #[test]
    fn receive_time_replaces_missing_stamps_when_asked() {
        let mut g = PoseGate::new(PoseGateSettings {
            stamp_source: StampSource::Receive,
            ..gate().settings().clone()
        });
        assert_eq!(g.accept(&pose(0, 0), NOW).unwrap().stamp, NOW);
        assert!(
            g.accept(&pose(0, 0), NOW).is_err(),
            "the same receive time twice is a repeat"
        );
    }

    #[test]
    fn stamps_convert_exactly() {
        let s = Stamp::from_nanos(1_700_000_000_123_456_789);
        assert_eq!(
            s,
            Stamp {
                sec: 1_700_000_000,
                nsec: 123_456_789
            }
        );
        assert_eq!(s.as_nanos(), 1_700_000_000_123_456_789);
        assert!(
            Stamp { sec: 1, nsec: 0 }
                > Stamp {
                    sec: 0,
                    nsec: 999_999_999
                }
        );
    }

    #[test]
    fn the_throttle_writes_a_burst_then_counts() {
        let mut t = LogThrottle::new(2, 1000);
        assert_eq!(t.decide(0), LogDecision::Write);
        assert_eq!(t.decide(1), LogDecision::Write);
        assert_eq!(t.decide(2), LogDecision::Suppress);
        assert_eq!(t.decide(3), LogDecision::Suppress);
        assert_eq!(
            t.decide(1000),
            LogDecision::WriteAfterSuppressed { suppressed: 2 }
        );
        assert_eq!(t.decide(1001), LogDecision::Write);
    }

    #[test]
    fn stamp_order_accepts_only_later_stamps() {
        let mut o = StampOrder::default();
        o.accept(Stamp { sec: 2, nsec: 0 }).unwrap();
        assert!(o.accept(Stamp { sec: 1, nsec: 0 }).is_err());
        o.accept(Stamp { sec: 2, nsec: 1 }).unwrap();
    }
}
