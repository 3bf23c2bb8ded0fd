//! The hardware ports: what the loop needs from a leader device, a follower robot, a body
//! tracker and a clock. Adapters (a ROS node, a device SDK, a simulation) implement them; the
//! loop never knows which.
//!
//! Every method is called from the loop's thread once per cycle and must return at once: no
//! blocking, no allocation, no locks that another thread holds for long (an adapter that
//! receives on another thread hands over through a lock-free slot or a bounded channel's
//! `try_recv`).

use modal_controller::LeaderSample;
use modal_controller::haptics::Wrench;
use nalgebra::Isometry3;

/// The most joints a [`JointState`] holds (7 for the iiwa and the Sawyer).
pub const MAX_JOINTS: usize = 8;

/// Joint positions of a follower, radians, in a fixed-size buffer (no allocation per cycle).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointState {
    positions_rad: [f64; MAX_JOINTS],
    count: usize,
}

impl JointState {
    /// The joint positions in `positions_rad`, or `None` for more than [`MAX_JOINTS`].
    #[must_use]
    pub fn new(positions_rad: &[f64]) -> Option<Self> {
        let mut buffer = [0.0; MAX_JOINTS];
        buffer
            .get_mut(..positions_rad.len())?
            .copy_from_slice(positions_rad);
        Some(Self {
            positions_rad: buffer,
            count: positions_rad.len(),
        })
    }

    /// The joint positions, radians.
    #[must_use]
    pub fn positions_rad(&self) -> &[f64] {
        &self.positions_rad[..self.count]
    }

    /// Whether every position is finite.
    #[must_use]
    pub fn is_finite(&self) -> bool {
        self.positions_rad().iter().all(|q| q.is_finite())
    }
}

/// What a follower measured: its tool pose and, where it has them, its joint positions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowerState {
    /// The measured tool (flange) pose in the robot's base frame.
    pub base_from_tool: Isometry3<f64>,
    /// The measured joint positions, if the robot reports them.
    pub joints: Option<JointState>,
}

/// A reference for the follower.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FollowerReference {
    /// A tool pose in the robot's base frame: what [`crate::TeleopLoop`] sends (the controller's
    /// output, checked by the supervisor). A robot that takes joint references converts it in
    /// its adapter (e.g. with `kinematics::FollowerTracker`, a QP differential IK).
    Cartesian {
        /// The reference tool pose in the base frame.
        base_from_tool: Isometry3<f64>,
    },
    /// Joint positions, radians, for adapters and tests that command a robot directly.
    Joints(JointState),
}

/// The leader device (a sigma.7, a simulated device, a ROS topic).
pub trait LeaderDevice {
    /// The newest handle sample, with the device's own timestamp: the same sample again (an
    /// equal `timestamp_s`) when nothing new arrived since the last call, `None` before the
    /// first. The controller counts an equal stamp as a repeat, so the loop measures the
    /// device's rate from the stamps.
    fn latest_sample(&mut self) -> Option<LeaderSample>;

    /// Renders `wrench` (force N, torque N·m, in the device frame) until the next call.
    fn render_wrench(&mut self, wrench: &Wrench);
}

/// The follower robot.
pub trait FollowerRobot {
    /// The newest measured state, `None` until the robot reports one.
    fn measured_state(&mut self) -> Option<FollowerState>;

    /// Takes the reference for this cycle.
    fn send_reference(&mut self, reference: &FollowerReference);
}

/// Where the operator's shoulder is (depth-pose's estimate, Appendix E: the EW moves with it).
pub trait BodyTracker {
    /// The newest `device_from_shoulder` (the shoulder frame in the leader device's frame), or
    /// `None` while there is none (the loop keeps the last one, or the configured placement).
    fn device_from_shoulder(&mut self) -> Option<Isometry3<f64>>;
}

/// A body tracker for a fixed seat: always the same placement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixedPlacement(pub Isometry3<f64>);

impl BodyTracker for FixedPlacement {
    fn device_from_shoulder(&mut self) -> Option<Isometry3<f64>> {
        Some(self.0)
    }
}

/// The loop's clock: monotonic nanoseconds, and a way to wait for a deadline.
pub trait Clock {
    /// Nanoseconds since an arbitrary fixed origin, never decreasing.
    fn now_ns(&self) -> u64;

    /// Returns at `deadline_ns` (at once if it has passed), the last `spin_ns` of it
    /// busy-waiting where the clock is real.
    fn sleep_until_ns(&mut self, deadline_ns: u64, spin_ns: u64);
}

/// The process's monotonic clock ([`std::time::Instant`]), nanoseconds since its creation.
#[derive(Debug, Clone, Copy)]
pub struct MonotonicClock {
    origin: std::time::Instant,
}

impl MonotonicClock {
    /// A clock whose origin is now.
    #[must_use]
    pub fn start() -> Self {
        Self {
            origin: std::time::Instant::now(),
        }
    }

    /// The instant of `ns` on this clock.
    #[must_use]
    pub fn instant(&self, ns: u64) -> std::time::Instant {
        self.origin + std::time::Duration::from_nanos(ns)
    }

    /// The time of `instant` on this clock, ns (0 before the origin).
    #[must_use]
    pub fn ns_at(&self, instant: std::time::Instant) -> u64 {
        u64::try_from(instant.saturating_duration_since(self.origin).as_nanos()).unwrap_or(u64::MAX)
    }
}

impl Clock for MonotonicClock {
    fn now_ns(&self) -> u64 {
        self.ns_at(std::time::Instant::now())
    }

    fn sleep_until_ns(&mut self, deadline_ns: u64, spin_ns: u64) {
        crate::timing::sleep_until(
            self.instant(deadline_ns),
            std::time::Duration::from_nanos(spin_ns),
        );
    }
}
