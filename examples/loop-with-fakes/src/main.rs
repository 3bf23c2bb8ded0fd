//! teleop-runtime's loop against its in-memory fakes, without ROS or hardware:
//! `cargo run -p loop-with-fakes`.
//!
//! A scripted hand moves a 1 kHz leader handle into a 10 cm cube EW, out past its +x face
//! (velocity mode: the follower keeps moving while the hand holds against the spring) until
//! the reference reaches the safety box, and back. Half-way the velocity gain is doubled at
//! run time, and a change the controller cannot take is refused. The loop is paced on a fake
//! clock, so the three seconds take no real time; the report lines are what an adapter logs.
#![allow(clippy::print_stdout, reason = "an example prints its report")]

use std::ops::ControlFlow;

use teleop_runtime::fakes::{FakeBodyTracker, FakeClock, FakeFollower, FakeTracking};
use teleop_runtime::modal_controller::ew_query::{ErgonomicWorkspace, shapes};
use teleop_runtime::modal_controller::haptics::Wrench;
use teleop_runtime::modal_controller::nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};
use teleop_runtime::modal_controller::{ControllerKind, LeaderSample, RotationLaw};
use teleop_runtime::{
    Clock, LeaderDevice, LoopSettings, ParameterChange, Ports, SafetyBox, TeleopLoop,
};

/// A leader device driven by a script of the hand's position over time, reading the loop's
/// clock (a real device driver would read its own stamps).
#[derive(Debug, Clone)]
struct ScriptedLeader {
    now_s: f64,
    last_wrench: Wrench,
}

impl ScriptedLeader {
    /// Where the hand holds the handle at `t_s`: at the centre for 0.2 s, out to 7 cm along
    /// +x (2 cm past the cube's face) by 0.6 s, there until 2.2 s, back to the centre by 2.6 s.
    fn position(t_s: f64) -> Point3<f64> {
        let x = if t_s < 0.2 {
            0.0
        } else if t_s < 0.6 {
            0.07 * (t_s - 0.2) / 0.4
        } else if t_s < 2.2 {
            0.07
        } else {
            (0.07 * (1.0 - (t_s - 2.2) / 0.4)).max(0.0)
        };
        Point3::new(x, 0.0, 0.0)
    }
}

impl LeaderDevice for ScriptedLeader {
    fn latest_sample(&mut self) -> Option<LeaderSample> {
        Some(LeaderSample::new(
            self.now_s,
            Self::position(self.now_s),
            UnitQuaternion::identity(),
        ))
    }

    fn render_wrench(&mut self, wrench: &Wrench) {
        self.last_wrench = *wrench;
    }
}

/// What the run did, for the test and the summary.
#[derive(Debug, Clone)]
struct Summary {
    lines: Vec<String>,
    start_x_m: f64,
    farthest_x_m: f64,
    final_x_m: f64,
    box_max_x_m: f64,
    changes_applied: usize,
    changes_refused: usize,
    cycles: u64,
}

fn run() -> Result<Summary, Box<dyn std::error::Error>> {
    let (vertices, triangles) = shapes::axis_aligned_box(
        Point3::new(-0.05, -0.05, -0.05),
        Point3::new(0.05, 0.05, 0.05),
    );
    let ew = ErgonomicWorkspace::from_mesh(vertices, triangles)?;
    // The follower is measured here at start-up; the reference starts from it.
    let measured = Isometry3::from_parts(
        Translation3::new(0.673, 0.0, 0.576),
        UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0),
    );
    let mut follower = FakeFollower::at(measured);
    follower.tracking = FakeTracking::Perfect;
    let mut settings = LoopSettings::new(ControllerKind::Proposed);
    settings.safety_box = SafetyBox::new(Point3::new(0.2, -0.6, 0.1), Point3::new(0.75, 0.6, 1.1));
    let box_max_x_m = settings.safety_box.max_in_base_m.x;
    let ports = Ports {
        leader: ScriptedLeader {
            now_s: 0.0,
            last_wrench: Wrench::zero(),
        },
        follower,
        body: FakeBodyTracker::default(),
        clock: FakeClock::default(),
    };
    let mut lp = TeleopLoop::new(settings, &ew, ports)?;
    let mut lines = Vec::new();
    let (mut farthest_x_m, mut applied, mut refused) = (measured.translation.vector.x, 0, 0);
    lp.run_paced(|lp, report| {
        #[allow(clippy::cast_precision_loss, reason = "ns to s for the script")]
        let t_s = lp.ports().clock.now_ns() as f64 * 1e-9;
        lp.ports_mut().leader.now_s = t_s;
        if report.armed {
            lines.push(format!("{t_s:.3} s: armed (the handle is inside the EW)"));
        }
        if report.fault_changed {
            match &report.fault {
                Some(fault) => lines.push(format!("{t_s:.3} s: {fault}")),
                None => lines.push(format!(
                    "{t_s:.3} s: cleared; running, translation={} rotation={}",
                    report.translation_mode, report.rotation_mode
                )),
            }
        }
        if let Some(r) = report.reference_sent {
            farthest_x_m = farthest_x_m.max(r.translation.vector.x);
        }
        if report.cycle == 1000 {
            // At a cycle boundary: twice the velocity gain, then a change that is refused.
            let mut faster = lp.settings().controller;
            faster.velocity_scale_m_per_s_per_n *= 2.0;
            match lp.request_change(ParameterChange::Controller(faster)) {
                Ok(()) => {
                    applied += 1;
                    lines.push(format!(
                        "{t_s:.3} s: applied velocity_scale_m_per_s_per_n = {}",
                        faster.velocity_scale_m_per_s_per_n
                    ));
                }
                Err(e) => lines.push(format!("{t_s:.3} s: {e}")),
            }
            let mut other = faster;
            other.rotation_law = RotationLaw::ThesisEuler;
            if let Err(e) = lp.request_change(ParameterChange::Controller(other)) {
                refused += 1;
                lines.push(format!("{t_s:.3} s: {e}"));
            }
        }
        if report.cycle + 1 >= 3000 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    });
    let timing = lp.timing();
    lines.push(format!(
        "{} cycles at {:.1} Hz (fake clock), {} overruns, step time p99 {} us (1 us bins)",
        timing.period.ticks(),
        timing.period.rate_hz().unwrap_or(0.0),
        timing.overruns,
        timing.step_time.quantile_ns(0.99).unwrap_or(0) / 1000
    ));
    Ok(Summary {
        lines,
        start_x_m: measured.translation.vector.x,
        farthest_x_m,
        final_x_m: lp.last_reference_sent().translation.vector.x,
        box_max_x_m,
        changes_applied: applied,
        changes_refused: refused,
        cycles: timing.period.ticks(),
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let summary = run()?;
    for line in &summary.lines {
        println!("{line}");
    }
    println!(
        "{} cycles; reference x: start {:.4} m, farthest {:.4} m (safety box up to {} m), end {:.4} m; {} change applied, {} refused",
        summary.cycles,
        summary.start_x_m,
        summary.farthest_x_m,
        summary.box_max_x_m,
        summary.final_x_m,
        summary.changes_applied,
        summary.changes_refused
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_example_reindexes_to_the_box_and_reports_each_step() {
        let s = run().unwrap();
        assert_eq!(s.cycles, 3000);
        assert_eq!((s.changes_applied, s.changes_refused), (1, 1));
        // Velocity mode carried the reference to the box and no farther.
        assert!(s.farthest_x_m <= s.box_max_x_m, "{s:?}");
        assert!(s.farthest_x_m > s.box_max_x_m - 1e-3, "{s:?}");
        let text = s.lines.join("\n");
        assert!(
            text.contains("armed (the handle is inside the EW)"),
            "{text}"
        );
        assert!(
            text.contains("reference reached the safety box (x = "),
            "{text}"
        );
        assert!(text.contains("`rotation_law` cannot change"), "{text}");
        // On the way back the hand is outside the EW for its first 2 cm (velocity mode, still
        // pushing toward the box, held there) and inside for 5 cm: pose mode, 1:1.
        assert!((s.farthest_x_m - s.final_x_m - 0.05).abs() < 2e-3, "{s:?}");
    }
}
