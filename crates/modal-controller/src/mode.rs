//! The control mode of a channel (translation or rotation), with its one spelling in logs.

/// The control mode of one channel (translation or rotation) in one cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum Mode {
    /// Pose–pose: the follower follows the handle's increments (thesis control mode 1).
    Pose,
    /// Force–velocity: the follower moves at a velocity proportional to the force (or torque)
    /// the operator holds against the guidance (thesis control mode 2).
    Velocity,
    /// The clutch is pressed: the follower holds, the handle moves freely.
    Clutched,
    /// A fault (see [`crate::Diagnostics::fault`]): the follower reference is held, the wrench is zero.
    Held,
}

impl Mode {
    /// Every mode, in declaration order.
    pub const ALL: [Self; 4] = [Self::Pose, Self::Velocity, Self::Clutched, Self::Held];

    /// The mode's one spelling in logs, topics and files: `pose`, `velocity`, `clutched` or
    /// `held` (what [`std::fmt::Display`] writes).
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Pose => "pose",
            Self::Velocity => "velocity",
            Self::Clutched => "clutched",
            Self::Held => "held",
        }
    }

    /// The mode written by [`Mode::as_str`], or `None` for any other text.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.as_str() == name)
    }
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}
