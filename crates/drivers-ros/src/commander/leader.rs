//! The leader input: the pose gate and the leader sample clock.

use modal_controller::LeaderSample;

use crate::gate::{PoseGate, PoseGateSettings, PoseInput, Rejection, Stamp};

/// The leader input: validates `PoseStamped` messages ([`PoseGate`]) and turns accepted ones
/// into [`LeaderSample`]s on a clock that starts at the first accepted stamp (so that `f64`
/// seconds keep nanosecond resolution).
#[derive(Debug, Clone)]
pub struct LeaderInput {
    gate: PoseGate,
    epoch: Option<Stamp>,
}

impl LeaderInput {
    /// A leader input with the commander's gate settings.
    #[must_use]
    pub fn new(settings: PoseGateSettings) -> Self {
        Self {
            gate: PoseGate::new(settings),
            epoch: None,
        }
    }

    /// Validates one message received at `received`.
    ///
    /// # Errors
    ///
    /// The [`Rejection`]: the message is not forwarded and changes nothing.
    pub fn accept(
        &mut self,
        msg: &PoseInput<'_>,
        received: Stamp,
    ) -> Result<(Stamp, LeaderSample), Rejection> {
        let accepted = self.gate.accept(msg, received)?;
        let epoch = *self.epoch.get_or_insert(accepted.stamp);
        #[allow(
            clippy::cast_precision_loss,
            reason = "ns since the first sample, exact below 2^53 ns (104 days)"
        )]
        let timestamp_s = (accepted.stamp.as_nanos() - epoch.as_nanos()) as f64 * 1e-9;
        let sample = LeaderSample::new(
            timestamp_s,
            accepted.pose.translation.vector.into(),
            accepted.pose.rotation,
        );
        Ok((accepted.stamp, sample))
    }
}
