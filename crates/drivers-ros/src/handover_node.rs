//! The handover node's ROS-free core: MVN network-stream datagrams in (mvn-stream), live REBA
//! and the live optimal frame, handover's [`TargetFollower`] out: the Sawyer's targets, moved
//! with a deadband and a rate limit, inside the task's safety box and reachable.
//!
//! The adapter (`ros::handover`) receives the UDP datagrams on a thread of its own, hands each
//! to [`HandoverCore::datagram`], and calls [`HandoverCore::update`] at `~update_rate_hz`.

use handover::mvnx::{Configuration, Handedness, OptimalSettings, ScoringSettings};
use handover::{
    FollowSettings, FollowUpdate, HandoverPlanner, TargetFollower, TaskDescription, worker_point_of,
};
use mvn_stream::{LiveReba, LiveSettings, Reassembler, SampleAssembler, StreamStats};

use crate::Error;
use crate::params::{self, ParamSource};

/// The handover node's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct HandoverParams {
    /// `~task`: the task description (TOML, `handover example-task`). Required.
    pub task_path: String,
    /// `~bind`: the address the UDP socket listens on. Default `"0.0.0.0"`.
    pub bind: String,
    /// `~port`: MVN's network-stream port. Default 9763 (MVN's); 0 to 65535.
    pub port: u16,
    /// `~character`: the worker's character ID in the stream. Default 0; 0 to 255.
    pub character: u8,
    /// `~configuration`: `full_body` (default) or `upper_body` (legs not tracked: h from the
    /// task's `worker_to_robot.hand_height_m`).
    pub configuration: Configuration,
    /// `~hand`: `right` (default) or `left`.
    pub handedness: Handedness,
    /// `~scoring`: `imu_thesis` (default) or `standard`.
    pub standard_scoring: bool,
    /// `~optimal_window_s`: the live optimal frame's window. Default 10 s; 0.1 to 3600.
    pub optimal_window_s: f64,
    /// `~update_rate_hz`: target updates per second. Default 10; 0.1 to 100.
    pub update_rate_hz: f64,
    /// `~hysteresis_m`, `~max_speed_m_per_s`, `~stale_after_s`: the follower's (defaults
    /// 0.03 m, 0.05 m/s, 0.5 s; ranges as [`FollowSettings::validate`]).
    pub follow: FollowSettings,
    /// `~frame_id`: the robot base frame the targets are in. Default `"base"`.
    pub frame_id: String,
}

impl HandoverParams {
    /// Reads and validates the parameters.
    ///
    /// # Errors
    /// [`Error::MissingParameter`] without `~task`; [`Error::InvalidParameter`] naming the
    /// first bad parameter.
    pub fn from_source(p: &dyn ParamSource) -> Result<Self, Error> {
        let whole = |name: &str, default: f64, max: f64| -> Result<f64, Error> {
            let v = params::f64_in(p, name, default, 0.0, max)?;
            if v.fract() != 0.0 {
                return Err(Error::invalid(name, v, "a whole number"));
            }
            Ok(v)
        };
        #[allow(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            reason = "range checked"
        )]
        let port = whole("~port", 9763.0, 65_535.0)? as u16;
        #[allow(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            reason = "range checked"
        )]
        let character = whole("~character", 0.0, 255.0)? as u8;
        let follow = FollowSettings {
            hysteresis_m: params::f64_in(p, "~hysteresis_m", 0.03, 0.0, 0.5)?,
            max_speed_m_per_s: params::f64_in(p, "~max_speed_m_per_s", 0.05, 1e-6, 1.0)?,
            stale_after_s: params::f64_in(p, "~stale_after_s", 0.5, 1e-3, 60.0)?,
        };
        Ok(Self {
            task_path: params::required_string(
                p,
                "~task",
                "the handover task file (TOML; `handover example-task` prints one)",
            )?,
            bind: params::string(p, "~bind", "0.0.0.0")?,
            port,
            character,
            configuration: match params::choice(p, "~configuration", &["full_body", "upper_body"])?
            {
                "upper_body" => Configuration::UpperBody,
                _ => Configuration::FullBody,
            },
            handedness: match params::choice(p, "~hand", &["right", "left"])? {
                "left" => Handedness::Left,
                _ => Handedness::Right,
            },
            standard_scoring: params::choice(p, "~scoring", &["imu_thesis", "standard"])?
                == "standard",
            optimal_window_s: params::f64_in(p, "~optimal_window_s", 10.0, 0.1, 3600.0)?,
            update_rate_hz: params::f64_in(p, "~update_rate_hz", 10.0, 0.1, 100.0)?,
            follow,
            frame_id: params::string(p, "~frame_id", "base")?,
        })
    }
}

/// Stream decoding, live REBA and the follower.
#[derive(Debug)]
pub struct HandoverCore {
    character: u8,
    task: TaskDescription,
    reassembler: Reassembler,
    samples: SampleAssembler,
    live: LiveReba,
    follower: TargetFollower,
    fresh: bool,
    dropped: u64,
}

impl HandoverCore {
    /// A core for `params` with the task already read.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] when the task or the settings are refused.
    pub fn new(params: &HandoverParams, task: TaskDescription) -> Result<Self, Error> {
        let refused = |name: &str, e: &dyn std::fmt::Display| {
            Error::invalid(name, &params.task_path, e.to_string())
        };
        let scoring = if params.standard_scoring {
            ScoringSettings::standard(task.reba)
        } else {
            ScoringSettings::imu_thesis(task.reba)
        };
        let optimal = OptimalSettings {
            d_min_m: task.safety.d_range_m[0],
            d_max_m: task.safety.d_range_m[1],
            ..OptimalSettings::new(params.handedness)
        };
        let live = LiveReba::new(LiveSettings {
            scoring,
            optimal,
            configuration: params.configuration.clone(),
            summary_window_s: params.optimal_window_s,
            optimal_window_s: params.optimal_window_s,
        })
        .map_err(|e| refused("~optimal_window_s", &e))?;
        let planner = HandoverPlanner::sawyer(task.clone()).map_err(|e| refused("~task", &e))?;
        let follower = TargetFollower::new(planner, params.follow)
            .map_err(|e| refused("~max_speed_m_per_s", &e))?;
        Ok(Self {
            character: params.character,
            task,
            reassembler: Reassembler::new(),
            samples: SampleAssembler::new(),
            live,
            follower,
            fresh: false,
            dropped: 0,
        })
    }

    /// Takes one UDP datagram. Returns whether it completed a scored sample of the worker.
    /// A defective datagram, sample or frame is counted ([`HandoverCore::dropped`],
    /// [`HandoverCore::stream_stats`]) and changes nothing.
    pub fn datagram(&mut self, bytes: &[u8]) -> bool {
        let message = match self.reassembler.push(bytes) {
            Ok(Some(m)) if m.header.character_id == self.character => m,
            Ok(_) => return false,
            Err(_) => {
                self.dropped += 1;
                return false;
            }
        };
        match self.samples.push(&message) {
            Ok(Some(s)) => {
                if self.live.push(&s.frame).is_ok() {
                    self.fresh = true;
                    true
                } else {
                    self.dropped += 1;
                    false
                }
            }
            Ok(None) => false,
            Err(_) => {
                self.dropped += 1;
                false
            }
        }
    }

    /// Datagrams, samples and frames dropped as defective.
    #[must_use]
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// The stream's counts.
    #[must_use]
    pub fn stream_stats(&self) -> &StreamStats {
        self.reassembler.stats()
    }

    /// One follower update at `time_s` (monotonic seconds): the live optimal point when a new
    /// sample came since the last update, else none (the follower holds once it is stale).
    ///
    /// # Errors
    /// [`Error::Kinematics`] for an IK solver failure.
    pub fn update(&mut self, time_s: f64) -> Result<FollowUpdate, Error> {
        let point = if std::mem::take(&mut self.fresh) {
            self.live
                .optimal()
                .ok()
                .map(|o| worker_point_of(&o, &self.task))
        } else {
            None
        };
        self.follower
            .update(time_s, point)
            .map_err(|e| Error::Kinematics {
                reason: e.to_string(),
            })
    }
}

/// The targets of an update as (position m, orientation x, y, z, w), in the task's order
/// (what the adapter puts in a `geometry_msgs/PoseArray`); empty without targets.
#[must_use]
pub fn target_poses(update: &FollowUpdate) -> Vec<([f64; 3], [f64; 4])> {
    update.targets.as_ref().map_or_else(Vec::new, |set| {
        set.targets
            .iter()
            .map(|t| {
                let [x, y, z, w] = t.orientation_xyzw;
                let n = (x * x + y * y + z * z + w * w).sqrt();
                (t.position_m, [x / n, y / n, z / n, w / n])
            })
            .collect()
    })
}
