//! The ROS 2 commander's core without ROS: drivers-ros's [`CommanderCore`] (teleop-runtime's
//! `TeleopLoop` around the controller kind named by `controller`, modal-controller's
//! [`ControllerKind`](modal_controller::ControllerKind)) with the ROS 2 connections of
//! [`CommanderIo`]: the measured follower pose from `/joint_states` (forward kinematics of
//! the iiwa 14), the device-to-base alignment, the rejection counters, and the step timing of
//! `sync: leader`.
//!
//! The node (`ros2::commander`) moves messages in and out; `commander_replay` runs this same
//! core over a recorded input so that a test can compare the node with the library.

use drivers_ros::commander::{CommanderCore, CommanderParams, LeaderInput, Step, SyncMode};
use drivers_ros::gate::{PoseInput, Rejection, Stamp, StampSource};
use drivers_ros::params::ParamSource;
use kinematics::Chain;
use modal_controller::LeaderSample;
use nalgebra::Isometry3;

use crate::Error;
use crate::config::{CommanderIo, LeaderInputKind, positions_by_name};
use crate::msg;
use crate::node::GateRejections;

/// Rejection counters, reported on `/diagnostics`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Rejections {
    /// Leader messages (and shoulder poses) rejected, by kind: a `frame_id` other than
    /// `leader_frame` is `wrong_frame`, a bad quaternion or stamp (or a non-finite shoulder
    /// pose) `malformed`.
    pub gate: GateRejections,
    /// `/joint_states` messages that do not name the follower's joints or carry NaN.
    pub joint_states: u64,
}

/// One step's output, in the robot's base frame.
#[derive(Debug, Clone, Copy)]
pub struct Output {
    /// The core's step (its report's reference is in the device-aligned frame).
    pub step: Step,
    /// The reference sent, in the base frame.
    pub reference_in_base: Option<Isometry3<f64>>,
    /// The leader stamp of the fresh sample this step used, ns.
    pub leader_stamp_ns: Option<u64>,
    /// The integration step, s.
    pub dt_s: f64,
}

/// The commander without ROS.
#[derive(Debug)]
pub struct CommanderRun {
    core: CommanderCore,
    params: CommanderParams,
    io: CommanderIo,
    input: LeaderInput,
    chain: Chain,
    rejections: Rejections,
    integrated_s: Option<f64>,
    max_dt_s: f64,
}

impl CommanderRun {
    /// Reads the parameters (drivers-ros's commander parameters and [`CommanderIo`]'s) and
    /// loads the EW.
    ///
    /// # Errors
    ///
    /// The first bad parameter, or an unreadable EW file.
    pub fn from_source(p: &dyn ParamSource) -> Result<Self, Error> {
        let mut params = CommanderParams::from_source(p)?;
        let io = CommanderIo::from_source(p)?;
        if io.leader_input == LeaderInputKind::Point {
            // A Point has no header: its time is its arrival.
            params.stamp_source = StampSource::Receive;
        }
        Self::new(params, io)
    }

    /// From read parameters.
    ///
    /// # Errors
    ///
    /// An unreadable EW file or bad settings.
    pub fn new(mut params: CommanderParams, io: CommanderIo) -> Result<Self, Error> {
        // The loop runs in the device-aligned frame: so is its safety box.
        params.safety_box = io.alignment.aligned_box(&params.safety_box);
        let core = CommanderCore::load(&params)?;
        let chain = kinematics::robots::iiwa14().map_err(|e| {
            Error::Core(drivers_ros::Error::Kinematics {
                reason: e.to_string(),
            })
        })?;
        Ok(Self {
            input: LeaderInput::new(params.gate_settings()),
            max_dt_s: params.stale.min_stale_after_s,
            core,
            params,
            io,
            chain,
            rejections: Rejections::default(),
            integrated_s: None,
        })
    }

    /// The commander's parameters (the safety box as the loop sees it, device-aligned).
    #[must_use]
    pub fn params(&self) -> &CommanderParams {
        &self.params
    }

    /// The connections.
    #[must_use]
    pub fn io(&self) -> &CommanderIo {
        &self.io
    }

    /// The core (timing, phase).
    #[must_use]
    pub fn core(&self) -> &CommanderCore {
        &self.core
    }

    /// The counters.
    #[must_use]
    pub fn rejections(&self) -> Rejections {
        self.rejections
    }

    /// A measured `/joint_states`: its forward kinematics is the follower's measured flange.
    ///
    /// # Errors
    ///
    /// Why it was ignored (counted).
    pub fn joint_states(&mut self, m: &msg::JointState) -> Result<(), String> {
        let q = positions_by_name(m, &self.io.joint_names).inspect_err(|_| {
            self.rejections.joint_states += 1;
        })?;
        let flange = self.chain.tip_pose(&q).map_err(|e| {
            self.rejections.joint_states += 1;
            e.to_string()
        })?;
        self.core
            .set_follower_pose(self.io.alignment.to_aligned(&flange));
        Ok(())
    }

    /// The operator's shoulder in the device frame (a body tracker's `operator/shoulder_pose`),
    /// taken at the next step; a non-finite pose is ignored (counted as malformed).
    pub fn shoulder(&mut self, device_from_shoulder: Isometry3<f64>) {
        let finite = device_from_shoulder
            .translation
            .vector
            .iter()
            .all(|v| v.is_finite())
            && device_from_shoulder
                .rotation
                .coords
                .iter()
                .all(|v| v.is_finite());
        if finite {
            self.core.set_device_from_shoulder(device_from_shoulder);
        } else {
            self.rejections.gate.malformed += 1;
        }
    }

    /// A leader message as the gate's input, received at `received`.
    ///
    /// # Errors
    ///
    /// The [`Rejection`] (counted); nothing changes.
    pub fn leader(
        &mut self,
        msg: &PoseInput<'_>,
        received: Stamp,
    ) -> Result<(Stamp, LeaderSample), Rejection> {
        self.input
            .accept(msg, received)
            .inspect_err(|r| self.rejections.gate.count(r))
    }

    /// One step with a fresh sample (and its stamp) or without. In `sync: leader` a fresh
    /// sample integrates the time since the last one's stamp (at most the stale limit), a step
    /// without one the nominal period; in `sync: timer` every step integrates the period.
    pub fn step(&mut self, fresh: Option<(Stamp, LeaderSample)>) -> Output {
        let period_s = 1.0 / self.params.rate_hz;
        let dt_s = match (self.params.sync, &fresh) {
            (SyncMode::Leader, Some((_, s))) => {
                let t = s.timestamp_s;
                let dt = self
                    .integrated_s
                    .map_or(period_s, |done| (t - done).clamp(1e-6, self.max_dt_s));
                self.integrated_s = Some(self.integrated_s.map_or(t, |done| done.max(t)));
                dt
            }
            (SyncMode::Leader, None) => {
                self.integrated_s = self.integrated_s.map(|done| done + period_s);
                period_s
            }
            (SyncMode::Timer, _) => period_s,
        };
        let step = self.core.step_with_dt(fresh.as_ref().map(|(_, s)| s), dt_s);
        self.max_dt_s = step.report.stale_after_s;
        Output {
            reference_in_base: step
                .report
                .reference_sent
                .map(|r| self.io.alignment.to_base(&r)),
            leader_stamp_ns: fresh.map(|(st, _)| st.as_nanos()),
            step,
            dt_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use drivers_ros::params::{MapParams, ParamValue};

    use super::*;

    fn ew() -> String {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../drivers-ros/tests/fixtures/ew_box.json")
            .display()
            .to_string()
    }

    fn joint_states(q: &[f64]) -> msg::JointState {
        msg::JointState {
            name: crate::config::IIWA_JOINTS
                .iter()
                .map(|s| (*s).to_owned())
                .collect(),
            position: q.to_vec(),
            ..msg::JointState::default()
        }
    }

    fn pose(stamp_ns: u64, xyz: [f64; 3], frame: &str) -> msg::PoseStamped {
        let mut m = msg::PoseStamped::default();
        m.header.stamp = msg::Time::from_nanos(stamp_ns);
        m.header.frame_id = frame.to_owned();
        m.pose.position = msg::Point {
            x: xyz[0],
            y: xyz[1],
            z: xyz[2],
        };
        m
    }

    const Q0: [f64; 7] = [0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0];

    #[test]
    fn the_reference_starts_at_the_forward_kinematics_of_joint_states() {
        let p = MapParams::new().with("~ew_file", ParamValue::String(ew()));
        let mut run = CommanderRun::from_source(&p).unwrap();
        // Nothing is sent before the follower is measured.
        assert!(run.step(None).reference_in_base.is_none());
        run.joint_states(&joint_states(&Q0)).unwrap();
        let m = pose(1_000_000_000, [0.0; 3], "leader_base");
        let fresh = run
            .leader(&run.io.pose_input(&m, "leader_base"), Stamp::from_nanos(1))
            .unwrap();
        let out = run.step(Some(fresh));
        let expected = kinematics::robots::iiwa14().unwrap().tip_pose(&Q0).unwrap();
        let r = out.reference_in_base.unwrap();
        assert!((r.translation.vector - expected.translation.vector).norm() < 1e-12);
        assert_eq!(out.leader_stamp_ns, Some(1_000_000_000));
    }

    #[test]
    fn a_yawed_device_moves_the_follower_along_the_turned_axis() {
        // Device turned 180° about z in the base: a handle push along the device's +y must
        // move the reference along the base's -y, and a straight run of the loop in the
        // base frame (identity alignment) moves it along +y by the same amount.
        let run_with = |yaw: f64| {
            let p = MapParams::new()
                .with("~ew_file", ParamValue::String(ew()))
                .with("~controller", ParamValue::String("conventional".into()))
                .with("~sync", ParamValue::String("leader".into()))
                .with(
                    "~device_in_base_rpy_deg",
                    ParamValue::List(vec![
                        ParamValue::Double(0.0),
                        ParamValue::Double(0.0),
                        ParamValue::Double(yaw),
                    ]),
                );
            let mut run = CommanderRun::from_source(&p).unwrap();
            run.joint_states(&joint_states(&Q0)).unwrap();
            let mut last = None;
            for k in 0..200u64 {
                let y = 0.02 * (k as f64 / 200.0);
                let m = pose(1_000_000_000 + k * 1_000_000, [0.0, y, 0.0], "leader_base");
                let fresh = run
                    .leader(&run.io.pose_input(&m, "leader_base"), Stamp::from_nanos(1))
                    .unwrap();
                if let Some(r) = run.step(Some(fresh)).reference_in_base {
                    last = Some(r);
                }
            }
            last.unwrap()
        };
        let start = kinematics::robots::iiwa14().unwrap().tip_pose(&Q0).unwrap();
        let straight = run_with(0.0).translation.vector - start.translation.vector;
        let turned = run_with(180.0).translation.vector - start.translation.vector;
        assert!(straight.y > 0.005, "{straight:?}");
        assert!(
            (turned.x + straight.x).abs() < 1e-9,
            "{turned:?} {straight:?}"
        );
        assert!(
            (turned.y + straight.y).abs() < 1e-9,
            "{turned:?} {straight:?}"
        );
        assert!(
            (turned.z - straight.z).abs() < 1e-9,
            "{turned:?} {straight:?}"
        );
    }

    #[test]
    fn nan_and_wrong_frames_are_counted_apart() {
        let p = MapParams::new().with("~ew_file", ParamValue::String(ew()));
        let mut run = CommanderRun::from_source(&p).unwrap();
        let nan = pose(1, [f64::NAN, 0.0, 0.0], "leader_base");
        let wrong = pose(2, [0.0; 3], "world");
        let io = run.io.clone();
        assert!(
            run.leader(&io.pose_input(&nan, "leader_base"), Stamp::from_nanos(1))
                .is_err()
        );
        assert!(
            run.leader(&io.pose_input(&wrong, "leader_base"), Stamp::from_nanos(1))
                .is_err()
        );
        assert!(
            run.leader(&io.pose_input(&wrong, "leader_base"), Stamp::from_nanos(1))
                .is_err()
        );
        assert!(run.joint_states(&joint_states(&[f64::NAN; 7])).is_err());
        assert_eq!(
            run.rejections(),
            Rejections {
                gate: GateRejections {
                    non_finite: 1,
                    wrong_frame: 2,
                    malformed: 0,
                    out_of_order: 0,
                },
                joint_states: 1
            }
        );
    }
}
