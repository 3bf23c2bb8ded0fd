//! The leader simulator's ROS-free core: a recorded log to replay, or a scripted trajectory,
//! and its parameters.
//!
//! Logs are CSV with a header row. Two layouts are read, recognised by their column names:
//! - teleop-sim's recording (`time_s`, `leader_x_m`, `leader_y_m`, `leader_z_m`,
//!   `leader_pitch_rad`, `leader_roll_rad`, `leader_yaw_rad`, other columns ignored), so a
//!   simulated session can be replayed into the real graph;
//! - a plain pose log (`time_s`, `x_m`, `y_m`, `z_m`, and optionally `qx`, `qy`, `qz`, `qw`;
//!   identity orientation when absent).
//!
//! Times must increase strictly; positions must be finite; quaternions of unit norm (within
//! 1e-3, then renormalised). A bad row is an error naming its line and column: a replay
//! never skips or invents a sample.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, Unit, UnitQuaternion, Vector3};

use crate::Error;
use crate::params::{self, ParamSource};

/// One recorded leader sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogSample {
    /// Time since the log's start, s (the first sample is at 0).
    pub time_s: f64,
    /// The handle pose in the device frame.
    pub pose: Isometry3<f64>,
}

/// A recorded leader log, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct LeaderLog {
    samples: Vec<LogSample>,
}

impl LeaderLog {
    /// Reads and validates a CSV log.
    ///
    /// # Errors
    ///
    /// [`Error::LeaderLog`] naming the file, the line and what is wrong.
    pub fn read(path: &Path) -> Result<Self, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::LeaderLog {
            path: path.to_owned(),
            line: 0,
            reason: e.to_string(),
        })?;
        Self::parse(&text).map_err(|(line, reason)| Error::LeaderLog {
            path: path.to_owned(),
            line,
            reason,
        })
    }

    /// Parses a CSV log held in memory; errors are `(line, reason)`.
    ///
    /// # Errors
    ///
    /// The first bad line (1-based) and what is wrong with it.
    pub fn parse(text: &str) -> Result<Self, (usize, String)> {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let Some((_, header)) = lines.next() else {
            return Err((0, "the log is empty (a header row is required)".to_owned()));
        };
        let columns: Vec<&str> = header.split(',').map(str::trim).collect();
        let find = |name: &str| columns.iter().position(|c| *c == name);
        let layout = if let (Some(t), Some(x), Some(y), Some(z)) = (
            find("time_s"),
            find("leader_x_m"),
            find("leader_y_m"),
            find("leader_z_m"),
        ) {
            let angles = [
                find("leader_pitch_rad"),
                find("leader_roll_rad"),
                find("leader_yaw_rad"),
            ];
            Layout::TeleopSim {
                t,
                xyz: [x, y, z],
                angles,
            }
        } else if let (Some(t), Some(x), Some(y), Some(z)) =
            (find("time_s"), find("x_m"), find("y_m"), find("z_m"))
        {
            let q = match (find("qx"), find("qy"), find("qz"), find("qw")) {
                (Some(a), Some(b), Some(c), Some(d)) => Some([a, b, c, d]),
                (None, None, None, None) => None,
                _ => {
                    return Err((
                        1,
                        "columns qx, qy, qz, qw must all be present or all absent".to_owned(),
                    ));
                }
            };
            Layout::Plain {
                t,
                xyz: [x, y, z],
                q,
            }
        } else {
            return Err((
                1,
                "header needs time_s and x_m, y_m, z_m (plain log) or leader_x_m, leader_y_m, leader_z_m (teleop-sim)"
                    .to_owned(),
            ));
        };
        let mut samples: Vec<LogSample> = Vec::new();
        let mut t0 = None;
        for (index, line) in lines {
            let line_no = index + 1;
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            let number = |col: usize| -> Result<f64, (usize, String)> {
                let raw = fields
                    .get(col)
                    .ok_or_else(|| (line_no, format!("column {} is missing", columns[col])))?;
                let x: f64 = raw.parse().map_err(|_| {
                    (
                        line_no,
                        format!("column {} is {raw:?}, not a number", columns[col]),
                    )
                })?;
                if x.is_finite() {
                    Ok(x)
                } else {
                    Err((
                        line_no,
                        format!("column {} is {raw}, allowed a finite number", columns[col]),
                    ))
                }
            };
            let (t, position, rotation) = match &layout {
                Layout::TeleopSim { t, xyz, angles } => {
                    let mut a = [0.0; 3];
                    for (slot, col) in a.iter_mut().zip(angles) {
                        if let Some(col) = col {
                            *slot = number(*col)?;
                        }
                    }
                    (
                        number(*t)?,
                        xyz_of(&number, xyz)?,
                        UnitQuaternion::from_euler_angles(a[0], a[1], a[2]),
                    )
                }
                Layout::Plain { t, xyz, q } => {
                    let rotation = match q {
                        None => UnitQuaternion::identity(),
                        Some([qx, qy, qz, qw]) => {
                            let q = Quaternion::new(
                                number(*qw)?,
                                number(*qx)?,
                                number(*qy)?,
                                number(*qz)?,
                            );
                            if (q.norm() - 1.0).abs() > 1e-3 {
                                return Err((
                                    line_no,
                                    format!("quaternion has norm {}, allowed 1 ± 0.001", q.norm()),
                                ));
                            }
                            Unit::new_normalize(q)
                        }
                    };
                    (number(*t)?, xyz_of(&number, xyz)?, rotation)
                }
            };
            let start = *t0.get_or_insert(t);
            let time_s = t - start;
            if let Some(prev) = samples.last()
                && time_s <= prev.time_s
            {
                return Err((
                    line_no,
                    format!("time_s {t} is not later than the previous row's"),
                ));
            }
            samples.push(LogSample {
                time_s,
                pose: Isometry3::from_parts(Translation3::from(position.coords), rotation),
            });
        }
        if samples.is_empty() {
            return Err((0, "the log has a header but no samples".to_owned()));
        }
        Ok(Self { samples })
    }

    /// The samples, the first at time 0.
    #[must_use]
    pub fn samples(&self) -> &[LogSample] {
        &self.samples
    }

    /// The log's duration, s.
    #[must_use]
    pub fn duration_s(&self) -> f64 {
        self.samples.last().map_or(0.0, |s| s.time_s)
    }
}

enum Layout {
    TeleopSim {
        t: usize,
        xyz: [usize; 3],
        angles: [Option<usize>; 3],
    },
    Plain {
        t: usize,
        xyz: [usize; 3],
        q: Option<[usize; 4]>,
    },
}

fn xyz_of(
    number: &dyn Fn(usize) -> Result<f64, (usize, String)>,
    cols: &[usize; 3],
) -> Result<Point3<f64>, (usize, String)> {
    Ok(Point3::new(
        number(cols[0])?,
        number(cols[1])?,
        number(cols[2])?,
    ))
}

/// A built-in trajectory for running the graph without hardware or logs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScriptedTrajectory {
    /// Where the handle rests (device frame), m.
    pub centre_m: Point3<f64>,
    /// Direction and amplitude of the out-and-back motion, m: `p(t) = centre + a sin(2π t/T)`.
    pub amplitude_m: Vector3<f64>,
    /// Yaw amplitude, rad: `yaw(t) = Y sin(2π t/T)`.
    pub yaw_amplitude_rad: f64,
    /// The period `T`, s.
    pub period_s: f64,
}

impl ScriptedTrajectory {
    /// The handle pose at `t_s`.
    #[must_use]
    pub fn pose_at(&self, t_s: f64) -> Isometry3<f64> {
        let phase = (std::f64::consts::TAU * t_s / self.period_s).sin();
        let p = self.centre_m + self.amplitude_m * phase;
        Isometry3::from_parts(
            Translation3::from(p.coords),
            UnitQuaternion::from_euler_angles(0.0, 0.0, self.yaw_amplitude_rad * phase),
        )
    }
}

/// Where the simulated leader's poses come from.
#[derive(Debug, Clone, PartialEq)]
pub enum LeaderSource {
    /// `~log_file` set: replay its samples at their recorded times.
    Log(PathBuf),
    /// Otherwise: the scripted trajectory, sampled at `~rate_hz`.
    Script(ScriptedTrajectory),
}

/// What the leader simulator does after the end of a log.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AtEnd {
    /// Start again (the default): timestamps keep increasing.
    Repeat,
    /// Stop publishing (the commander's watchdog then holds) and keep the node alive.
    Stop,
    /// Shut the node down.
    Exit,
}

/// The leader simulator's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct LeaderSimParams {
    /// `~frame_id` of the published poses. Default `"leader_base"` (the commander's default).
    pub frame_id: String,
    /// `~rate_hz`: publishing rate of the scripted trajectory. Default 1000 Hz; allowed 1 to 10000.
    pub rate_hz: f64,
    /// The source: `~log_file` (CSV) if set, else the script from `~centre_xyz` (default
    /// `[0, 0, 0]` m), `~amplitude_xyz` (default `[0, 0.08, 0]` m: past a ±5 cm EW and back),
    /// `~yaw_amplitude_deg` (default 25°: past the ±15° box) and `~period_s` (default 8 s).
    pub source: LeaderSource,
    /// `~at_end`: `repeat` (default), `stop` or `exit`.
    pub at_end: AtEnd,
    /// `~duration_s`: stop after this long (0: run until shut down). Default 0; allowed 0 to 1e6.
    pub duration_s: f64,
    /// `~wait_for_subscribers`: before the first pose, wait (up to 30 s) until this many
    /// subscribers are connected, so that a recorder misses nothing. Default 0; allowed 0 to 100.
    pub wait_for_subscribers: usize,
}

impl LeaderSimParams {
    /// Reads and validates the parameters.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] naming the first bad parameter.
    pub fn from_source(p: &dyn ParamSource) -> Result<Self, Error> {
        let log_file = params::string(p, "~log_file", "")?;
        let source = if log_file.trim().is_empty() {
            let c = params::f64_array(p, "~centre_xyz", [0.0; 3])?;
            let a = params::f64_array(p, "~amplitude_xyz", [0.0, 0.08, 0.0])?;
            LeaderSource::Script(ScriptedTrajectory {
                centre_m: Point3::new(c[0], c[1], c[2]),
                amplitude_m: Vector3::new(a[0], a[1], a[2]),
                yaw_amplitude_rad: params::f64_in(p, "~yaw_amplitude_deg", 25.0, -90.0, 90.0)?
                    .to_radians(),
                period_s: params::f64_in(p, "~period_s", 8.0, 0.01, 1e6)?,
            })
        } else {
            LeaderSource::Log(PathBuf::from(log_file))
        };
        let at_end = match params::choice(p, "~at_end", &["repeat", "stop", "exit"])? {
            "stop" => AtEnd::Stop,
            "exit" => AtEnd::Exit,
            _ => AtEnd::Repeat,
        };
        Ok(Self {
            frame_id: params::string(p, "~frame_id", "leader_base")?,
            rate_hz: params::f64_in(p, "~rate_hz", 1000.0, 1.0, 10_000.0)?,
            source,
            at_end,
            duration_s: params::f64_in(p, "~duration_s", 0.0, 0.0, 1e6)?,
            #[allow(
                clippy::cast_possible_truncation,
                clippy::cast_sign_loss,
                reason = "in [0, 100]"
            )]
            wait_for_subscribers: params::f64_in(p, "~wait_for_subscribers", 0.0, 0.0, 100.0)?
                .round() as usize,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{MapParams, ParamValue};

    #[test]
    fn plain_logs_parse_and_start_at_zero() {
        let log = LeaderLog::parse("time_s,x_m,y_m,z_m,qx,qy,qz,qw\n10.0,0.01,0,0,0,0,0.7071,0.7071\n10.001,0.02,0,0,0,0,0,1\n")
            .unwrap();
        assert_eq!(log.samples().len(), 2);
        assert_eq!(log.samples()[0].time_s, 0.0);
        assert!((log.duration_s() - 0.001).abs() < 1e-12);
        let yaw = log.samples()[0].pose.rotation.euler_angles().2;
        assert!((yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-4);
    }

    #[test]
    fn teleop_sim_recordings_parse_with_their_euler_angles() {
        let text = "time_s,step,leader_x_m,leader_y_m,leader_z_m,leader_pitch_rad,leader_roll_rad,leader_yaw_rad\n\
                    0.0,0,0.0,0.1,0.0,0.0,0.0,0.5\n0.001,0,0.0,0.1,0.0,0.1,0.0,0.5\n";
        let log = LeaderLog::parse(text).unwrap();
        let (x, y, z) = log.samples()[1].pose.rotation.euler_angles();
        assert!((x - 0.1).abs() < 1e-12 && y.abs() < 1e-12 && (z - 0.5).abs() < 1e-12);
        assert!((log.samples()[0].pose.translation.vector.y - 0.1).abs() < 1e-15);
    }

    #[test]
    fn bad_rows_name_their_line_and_column() {
        let e = LeaderLog::parse("time_s,x_m,y_m,z_m\n0,0,0,0\n0.001,nan,0,0\n").unwrap_err();
        assert_eq!(
            e,
            (3, "column x_m is nan, allowed a finite number".to_owned())
        );
        let e = LeaderLog::parse("time_s,x_m,y_m,z_m\n0,0,0,0\n0,0,0,0\n").unwrap_err();
        assert_eq!(e.0, 3);
        let e = LeaderLog::parse("time_s,x_m,y_m\n0,0,0\n").unwrap_err();
        assert_eq!(e.0, 1);
        let e = LeaderLog::parse("time_s,x_m,y_m,z_m\n0,0,abc,0\n").unwrap_err();
        assert_eq!(e, (2, "column y_m is \"abc\", not a number".to_owned()));
        let e = LeaderLog::parse("time_s,x_m,y_m,z_m,qx,qy,qz,qw\n0,0,0,0,0,0,0,0\n").unwrap_err();
        assert!(e.1.starts_with("quaternion has norm 0"), "{e:?}");
        assert!(LeaderLog::parse("").is_err());
        assert!(LeaderLog::parse("time_s,x_m,y_m,z_m\n").is_err());
    }

    #[test]
    fn the_script_goes_out_and_back() {
        let s = ScriptedTrajectory {
            centre_m: Point3::origin(),
            amplitude_m: Vector3::new(0.0, 0.08, 0.0),
            yaw_amplitude_rad: 0.4,
            period_s: 8.0,
        };
        assert!(s.pose_at(0.0).translation.vector.norm() < 1e-15);
        assert!((s.pose_at(2.0).translation.vector.y - 0.08).abs() < 1e-12);
        assert!((s.pose_at(2.0).rotation.euler_angles().2 - 0.4).abs() < 1e-12);
        assert!((s.pose_at(6.0).translation.vector.y + 0.08).abs() < 1e-12);
    }

    #[test]
    fn parameters_pick_the_source() {
        let p = LeaderSimParams::from_source(&MapParams::new()).unwrap();
        assert!(matches!(p.source, LeaderSource::Script(_)));
        assert_eq!(p.at_end, AtEnd::Repeat);
        let p = LeaderSimParams::from_source(
            &MapParams::new()
                .with("~log_file", ParamValue::String("/tmp/x.csv".into()))
                .with("~at_end", ParamValue::String("exit".into())),
        )
        .unwrap();
        assert_eq!(p.source, LeaderSource::Log(PathBuf::from("/tmp/x.csv")));
        assert_eq!(p.at_end, AtEnd::Exit);
    }
}
