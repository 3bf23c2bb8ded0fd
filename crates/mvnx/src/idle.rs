//! Dropping idle standing periods before averaging, as the IMU thesis did by hand.
//!
//! The thesis removed "standing time periods" between task actions because
//! standing still scores low and skews the averages (its section 3). This
//! rule makes that explicit: a frame is idle when it belongs to a stretch of
//! at least [`IdleSettings::min_duration_s`] during which the trunk stays
//! upright and the pelvis and both hands stay within
//! [`IdleSettings::radius_m`] of where they were at the stretch's start.
//!
//! The filter streams: it holds back at most `min_duration_s` of frames
//! while it cannot yet tell a short pause from idle standing.

use std::collections::VecDeque;

use nalgebra::Point3;

use crate::MvnxError;
use crate::scoring::FrameScore;

/// Settings of the idle-standing rule.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct IdleSettings {
    /// Shortest stillness that counts as idle, seconds. Default 2.0: longer
    /// than the pauses within a reach-and-place cycle.
    pub min_duration_s: f64,
    /// How far the pelvis and hands may drift and still count as still, metres.
    /// Default 0.05 (sway while standing, sensor noise).
    pub radius_m: f64,
    /// Largest trunk flexion (absolute) that counts as standing upright, degrees. Default 10.
    pub max_trunk_flexion_deg: f64,
}

impl Default for IdleSettings {
    fn default() -> Self {
        Self {
            min_duration_s: 2.0,
            radius_m: 0.05,
            max_trunk_flexion_deg: 10.0,
        }
    }
}

impl IdleSettings {
    /// Checks every field is positive and finite.
    ///
    /// # Errors
    /// [`MvnxError::InvalidSetting`] naming the field.
    pub fn validate(&self) -> Result<(), MvnxError> {
        for (name, value) in [
            ("min_duration_s", self.min_duration_s),
            ("radius_m", self.radius_m),
            ("max_trunk_flexion_deg", self.max_trunk_flexion_deg),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(MvnxError::InvalidSetting {
                    name,
                    value: value.to_string(),
                    expected: "a positive finite number",
                });
            }
        }
        Ok(())
    }
}

/// The streaming idle filter: push scored frames, receive the active ones.
#[derive(Debug, Clone)]
pub struct IdleFilter {
    settings: IdleSettings,
    /// The still stretch being tested: its anchor positions and held-back frames.
    anchor: Option<[Point3<f64>; 3]>,
    start_s: f64,
    held: VecDeque<FrameScore>,
    /// Whether the current stretch is already known to be idle.
    idle: bool,
    idle_frames: u64,
    last_ordinal: Option<u64>,
}

impl IdleFilter {
    /// A new filter.
    ///
    /// # Errors
    /// As [`IdleSettings::validate`].
    pub fn new(settings: IdleSettings) -> Result<Self, MvnxError> {
        settings.validate()?;
        Ok(Self {
            settings,
            anchor: None,
            start_s: 0.0,
            held: VecDeque::new(),
            idle: false,
            idle_frames: 0,
            last_ordinal: None,
        })
    }

    fn still(&self, frame: &FrameScore) -> bool {
        frame.measured.trunk_flexion_deg.abs() <= self.settings.max_trunk_flexion_deg
    }

    fn points(frame: &FrameScore) -> [Point3<f64>; 3] {
        let p = &frame.points;
        [p.pelvis_m, p.left_hand_m, p.right_hand_m]
    }

    fn within(&self, anchor: &[Point3<f64>; 3], frame: &FrameScore) -> bool {
        Self::points(frame)
            .iter()
            .zip(anchor)
            .all(|(p, a)| (p - a).norm() <= self.settings.radius_m)
    }

    /// Ends the current stretch: held frames are active unless it proved idle.
    fn close(&mut self, emit: &mut impl FnMut(FrameScore)) {
        if self.idle {
            self.held.clear();
        } else {
            for frame in self.held.drain(..) {
                emit(frame);
            }
        }
        self.anchor = None;
        self.idle = false;
    }

    /// Adds a frame; calls `emit` for each frame now known to be active, in order.
    pub fn push(&mut self, frame: FrameScore, emit: &mut impl FnMut(FrameScore)) {
        let contiguous = self.last_ordinal.is_none_or(|o| frame.ordinal == o + 1);
        self.last_ordinal = Some(frame.ordinal);
        let continues = contiguous
            && self.still(&frame)
            && self.anchor.as_ref().is_some_and(|a| self.within(a, &frame));
        if !continues {
            self.close(emit);
            if self.still(&frame) {
                self.anchor = Some(Self::points(&frame));
                self.start_s = frame.time_s;
            } else {
                emit(frame);
                return;
            }
        }
        if self.idle {
            self.idle_frames += 1;
            return;
        }
        self.held.push_back(frame);
        if frame.time_s - self.start_s >= self.settings.min_duration_s {
            // The stretch is idle: drop what was held and everything until it ends.
            self.idle = true;
            self.idle_frames += self.held.len() as u64;
            self.held.clear();
        }
    }

    /// Flushes the frames still held back.
    pub fn finish(&mut self, emit: &mut impl FnMut(FrameScore)) {
        self.close(emit);
    }

    /// Frames dropped as idle so far.
    #[must_use]
    pub fn idle_frames(&self) -> u64 {
        self.idle_frames
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scoring::{BodyPoints, LegsSource};
    use rula_core::reba::profile::{MeasuredPosture, RebaProfile, TaskInputs};

    fn frame(ordinal: u64, hand_x: f64, trunk: f64) -> FrameScore {
        let mut measured = MeasuredPosture::neutral();
        measured.trunk_flexion_deg = trunk;
        let reba = RebaProfile::standard()
            .score(&measured, &TaskInputs::default())
            .unwrap();
        let p = Point3::new(0.0, 0.0, 1.0);
        FrameScore {
            frame_index: i64::try_from(ordinal).unwrap(),
            ordinal,
            #[allow(clippy::cast_precision_loss, reason = "small test ordinals")]
            time_s: ordinal as f64 / 10.0,
            measured,
            reba,
            legs: LegsSource::Measured,
            points: BodyPoints {
                pelvis_m: p,
                neck_m: p,
                right_hand_m: Point3::new(hand_x, 0.0, 1.0),
                left_hand_m: p,
                right_toe_m: p,
                left_toe_m: p,
                pelvis_forward: None,
            },
        }
    }

    #[test]
    fn long_stillness_is_dropped_and_short_pauses_kept() {
        // 10 Hz: frames 0..5 move, 5..40 stand still (3.5 s), 40..45 move, 45..55 pause 1 s, 55..60 move.
        let mut filter = IdleFilter::new(IdleSettings::default()).unwrap();
        let mut kept = Vec::new();
        for i in 0..60u64 {
            let moving = i < 5 || (40..45).contains(&i) || i >= 55;
            #[allow(clippy::cast_precision_loss, reason = "small test ordinals")]
            let x = if moving {
                0.1 * i as f64
            } else if i < 40 {
                5.0
            } else {
                9.0
            };
            filter.push(frame(i, x, 0.0), &mut |f| kept.push(f.ordinal));
        }
        filter.finish(&mut |f| kept.push(f.ordinal));
        let expected: Vec<u64> = (0..5).chain(40..60).collect();
        assert_eq!(kept, expected);
        assert_eq!(filter.idle_frames(), 35);
    }

    #[test]
    fn a_bent_trunk_is_never_idle() {
        let mut filter = IdleFilter::new(IdleSettings::default()).unwrap();
        let mut kept = 0;
        for i in 0..50 {
            filter.push(frame(i, 0.0, 45.0), &mut |_| kept += 1);
        }
        filter.finish(&mut |_| kept += 1);
        assert_eq!(kept, 50);
    }
}
