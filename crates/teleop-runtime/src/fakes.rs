//! In-memory fakes of every port, for tests, benches and the examples: each keeps what the
//! loop sent, and the test sets what it reads.

use modal_controller::LeaderSample;
use modal_controller::haptics::Wrench;
use nalgebra::Isometry3;

use crate::ports::{
    BodyTracker, Clock, FollowerReference, FollowerRobot, FollowerState, LeaderDevice,
};

/// A leader device whose newest sample the test sets; it keeps the last wrench rendered.
#[derive(Debug, Clone, Default)]
pub struct FakeLeader {
    /// What [`LeaderDevice::latest_sample`] returns.
    pub sample: Option<LeaderSample>,
    /// The last wrench rendered.
    pub last_wrench: Option<Wrench>,
    /// How many wrenches were rendered.
    pub wrenches_rendered: u64,
}

impl FakeLeader {
    /// A device with no sample yet.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }
}

impl LeaderDevice for FakeLeader {
    fn latest_sample(&mut self) -> Option<LeaderSample> {
        self.sample
    }

    fn render_wrench(&mut self, wrench: &Wrench) {
        self.last_wrench = Some(*wrench);
        self.wrenches_rendered += 1;
    }
}

/// How [`FakeFollower`]'s measurement follows its reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FakeTracking {
    /// The measurement stays where the test put it.
    #[default]
    Still,
    /// The measured pose becomes each Cartesian reference at once (a perfect follower).
    Perfect,
}

/// A follower whose measurement the test sets; it keeps the last reference.
#[derive(Debug, Clone, Default)]
pub struct FakeFollower {
    /// What [`FollowerRobot::measured_state`] returns.
    pub measured: Option<FollowerState>,
    /// Whether the measurement follows the reference.
    pub tracking: FakeTracking,
    /// The last reference sent.
    pub last_reference: Option<FollowerReference>,
    /// How many references were sent.
    pub references_sent: u64,
}

impl FakeFollower {
    /// A follower measured at `base_from_tool` (no joints), standing still.
    #[must_use]
    pub fn at(base_from_tool: Isometry3<f64>) -> Self {
        Self {
            measured: Some(FollowerState {
                base_from_tool,
                joints: None,
            }),
            ..Self::default()
        }
    }

    /// The last Cartesian reference sent, if any.
    #[must_use]
    pub fn last_cartesian(&self) -> Option<Isometry3<f64>> {
        match self.last_reference {
            Some(FollowerReference::Cartesian { base_from_tool }) => Some(base_from_tool),
            _ => None,
        }
    }
}

impl FollowerRobot for FakeFollower {
    fn measured_state(&mut self) -> Option<FollowerState> {
        self.measured
    }

    fn send_reference(&mut self, reference: &FollowerReference) {
        self.last_reference = Some(*reference);
        self.references_sent += 1;
        if let (FakeTracking::Perfect, FollowerReference::Cartesian { base_from_tool }) =
            (self.tracking, reference)
        {
            let joints = self.measured.and_then(|m| m.joints);
            self.measured = Some(FollowerState {
                base_from_tool: *base_from_tool,
                joints,
            });
        }
    }
}

/// A body tracker whose estimate the test sets.
#[derive(Debug, Clone, Copy, Default)]
pub struct FakeBodyTracker {
    /// What [`BodyTracker::device_from_shoulder`] returns.
    pub device_from_shoulder: Option<Isometry3<f64>>,
}

impl BodyTracker for FakeBodyTracker {
    fn device_from_shoulder(&mut self) -> Option<Isometry3<f64>> {
        self.device_from_shoulder
    }
}

/// A clock the test moves: `sleep_until_ns` jumps to the deadline, so paced runs take no
/// real time.
#[derive(Debug, Clone, Copy, Default)]
pub struct FakeClock {
    /// The current time, ns.
    pub now_ns: u64,
    /// How many times [`Clock::sleep_until_ns`] was called.
    pub sleeps: u64,
}

impl FakeClock {
    /// A clock at `now_ns`.
    #[must_use]
    pub fn at(now_ns: u64) -> Self {
        Self { now_ns, sleeps: 0 }
    }

    /// Moves the time forward by `ns`.
    pub fn advance_ns(&mut self, ns: u64) {
        self.now_ns += ns;
    }
}

impl Clock for FakeClock {
    fn now_ns(&self) -> u64 {
        self.now_ns
    }

    fn sleep_until_ns(&mut self, deadline_ns: u64, _spin_ns: u64) {
        self.sleeps += 1;
        self.now_ns = self.now_ns.max(deadline_ns);
    }
}
