//! The ROS 2 commander's core over a recorded input, without ROS: what the node computes
//! from the same messages (`sync: leader`, one step per leader message). The integration
//! tests compare the node's references with this.
//!
//! `commander_replay --ros-args [the node's arguments] < input.csv > references.csv`
//!
//! Input lines: `J,q1,...,q7` (a `/joint_states` in chain order) or
//! `L,stamp_ns,frame_id,x,y,z,qx,qy,qz,qw` (a leader PoseStamped). Output: one line
//! `stamp_ns,x,y,z,qx,qy,qz,qw` per reference sent (the base frame), with the stamp of the
//! leader message it came from.

use std::io::{BufRead, Write};
use std::process::ExitCode;

use drivers_ros::gate::Stamp;
use drivers_ros2::args::RosArgs;
use drivers_ros2::commander::CommanderRun;
use drivers_ros2::msg;
use drivers_ros2::params::ParamSet;

/// The most input lines read (a bound on the input).
const MAX_LINES: usize = 10_000_000;

fn main() -> ExitCode {
    match replay() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            #[allow(clippy::print_stderr, reason = "a command-line tool's error")]
            {
                eprintln!("commander_replay: {e}");
            }
            ExitCode::FAILURE
        }
    }
}

fn replay() -> Result<(), String> {
    let args = RosArgs::parse(std::env::args().skip(1)).map_err(|e| e.to_string())?;
    let name = args.node_name_or("commander").to_owned();
    let params = ParamSet::load(&args, args.namespace(), &name).map_err(|e| e.to_string())?;
    let mut run = CommanderRun::from_source(&params).map_err(|e| e.to_string())?;
    let io = run.io().clone();
    let leader_frame = run.params().leader_frame.clone();
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    for (index, line) in std::io::stdin().lock().lines().enumerate() {
        let n = index + 1;
        if n > MAX_LINES {
            return Err(format!("more than {MAX_LINES} input lines"));
        }
        let line = line.map_err(|e| format!("line {n}: {e}"))?;
        let fields: Vec<&str> = line.trim().split(',').collect();
        let num = |i: usize| -> Result<f64, String> {
            fields
                .get(i)
                .and_then(|s| s.trim().parse::<f64>().ok())
                .ok_or_else(|| format!("line {n}: field {} is not a number", i + 1))
        };
        match fields.first().copied() {
            Some("J") => {
                let q = (1..=7).map(num).collect::<Result<Vec<_>, _>>()?;
                let m = msg::JointState {
                    name: io.joint_names.clone(),
                    position: q,
                    ..msg::JointState::default()
                };
                run.joint_states(&m).map_err(|e| format!("line {n}: {e}"))?;
            }
            Some("L") => {
                let stamp_ns: u64 = fields
                    .get(1)
                    .and_then(|s| s.trim().parse().ok())
                    .ok_or_else(|| format!("line {n}: field 2 is not a stamp in ns"))?;
                let mut m = msg::PoseStamped::default();
                m.header.stamp = msg::Time::from_nanos(stamp_ns);
                m.header.frame_id = fields.get(2).copied().unwrap_or_default().to_owned();
                m.pose.position = msg::Point {
                    x: num(3)?,
                    y: num(4)?,
                    z: num(5)?,
                };
                m.pose.orientation = msg::Quaternion {
                    x: num(6)?,
                    y: num(7)?,
                    z: num(8)?,
                    w: num(9)?,
                };
                let input = io.pose_input(&m, &leader_frame);
                // Rejected messages change nothing, as in the node.
                if let Ok(fresh) = run.leader(&input, Stamp::from_nanos(stamp_ns)) {
                    let step = run.step(Some(fresh));
                    if let (Some(r), Some(s)) = (step.reference_in_base, step.leader_stamp_ns) {
                        let t = r.translation.vector;
                        let q = r.rotation.coords;
                        writeln!(
                            out,
                            "{s},{:.17e},{:.17e},{:.17e},{:.17e},{:.17e},{:.17e},{:.17e}",
                            t.x, t.y, t.z, q.x, q.y, q.z, q.w
                        )
                        .map_err(|e| format!("cannot write the output: {e}"))?;
                    }
                }
            }
            _ => return Err(format!("line {n}: not `J,...` or `L,...`")),
        }
    }
    out.flush()
        .map_err(|e| format!("cannot write the output: {e}"))
}
