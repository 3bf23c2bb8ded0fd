//! From a worker's MVNX recording to a Sawyer handover plan (mvnx, handover):
//! `cargo run --release -p recording-to-handover [-- RECORDING.mvnx [TASK.toml]]`.
//!
//! The recording (default: `examples/data/mvnx/test_mocap.mvnx`, a real upper-body export of
//! Xsens MVN) is scored with REBA frame by frame by mvnx (the IMU thesis's profile); the
//! thesis's rule picks the optimal frame (the first frame of lowest REBA) and from it the
//! worker's point: the hand's height above the toe `h` and its forward distance from the
//! pelvis `d` (an upper-body recording does not track the toe: `h` is then the task file's
//! `worker_to_robot.hand_height_m`). handover places the task's targets (default:
//! `examples/data/handover-task.toml`, the thesis's trial type 3, a Lego board the Sawyer brings
//! to the worker, with the worker's hand height) relative to that point in the robot's base frame,
//! solves the Sawyer's inverse kinematics for each, and makes the plan: every target per cycle,
//! each move at the task's fraction of the joint limits, then a dwell.
#![allow(clippy::print_stdout, reason = "an example prints its report")]

use std::path::{Path, PathBuf};

use handover::{
    HandoverError, HandoverPlanner, Plan, TargetSet, TargetSolution, TaskDescription, WorkerPoint,
    optimal_worker_point, targets,
};
use mvnx::pass::PassSettings;
use mvnx::{Handedness, OptimalFrame, OptimalSettings, ScoringSettings};

/// What the pipeline produced.
#[derive(Debug)]
struct Handover {
    frame: OptimalFrame,
    worker: WorkerPoint,
    targets: TargetSet,
    solutions: Vec<TargetSolution>,
    /// The plan, or why none was made (a target out of the Sawyer's reach).
    plan: Result<Plan, HandoverError>,
}

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../data")
        .join(name)
}

/// The thesis's method: the IMU thesis's REBA profile, the right hand, the first minimum,
/// `d` along the global y axis.
fn plan_from(recording: &Path, task: TaskDescription) -> Result<Handover, HandoverError> {
    let scoring = ScoringSettings::imu_thesis(task.reba);
    let optimal = OptimalSettings::thesis(Handedness::Right);
    // mvnx's recording pass (here the whole recording, no idle filter), as `mvnx optimal` runs it.
    let pass = PassSettings::new(scoring, optimal);
    let (frame, worker) = optimal_worker_point(recording, &pass, &task)?;
    let targets = targets(&task, worker)?;
    let mut planner = HandoverPlanner::sawyer(task)?;
    let solutions = planner.solve(&targets)?;
    let plan = planner.plan(&targets, &solutions);
    Ok(Handover {
        frame,
        worker,
        targets,
        solutions,
        plan,
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args_os().skip(1);
    let recording = args
        .next()
        .map_or_else(|| data("mvnx/test_mocap.mvnx"), PathBuf::from);
    let task_path = args
        .next()
        .map_or_else(|| data("handover-task.toml"), PathBuf::from);
    let task = TaskDescription::read(&task_path)?;
    println!("task: {}", task.name);
    let h = plan_from(&recording, task)?;
    let f = &h.frame;
    println!(
        "{}: optimal frame {} at {:.3} s of {} searched, REBA {}",
        recording.file_name().map_or_else(
            || recording.display().to_string(),
            |n| n.to_string_lossy().into_owned()
        ),
        f.frame_index,
        f.time_s,
        f.frames_searched,
        f.reba
    );
    println!(
        "worker point: h = {:.3} m ({}), d = {:.3} m; the targets use d = {:.3} m{}",
        h.worker.h_m,
        if f.h_measured {
            "measured"
        } else {
            "not measured: upper-body recording"
        },
        h.worker.d_m,
        h.targets.d_used_m,
        if h.targets.d_clamped {
            " (clamped to the task's safety range)"
        } else {
            ""
        }
    );
    for (target, solution) in h.targets.targets.iter().zip(&h.solutions) {
        let [x, y, z] = target.position_m;
        println!(
            "target {:<9} at ({x:.3}, {y:.3}, {z:.3}) m: {}",
            target.name,
            if solution.reachable {
                format!("reachable, IK error {:.2e} m", solution.position_error_m)
            } else {
                format!(
                    "unreachable ({})",
                    solution.reason.as_deref().unwrap_or("no reason given")
                )
            }
        );
    }
    match &h.plan {
        Ok(plan) => println!(
            "plan: {} cycles, {} steps, {:.1} s of moves at least",
            plan.cycles,
            plan.steps.len(),
            plan.steps
                .iter()
                .map(|s| s.min_move_duration_s)
                .sum::<f64>()
        ),
        Err(why) => println!("no plan: {why}"),
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use handover::TargetKind;
    use mvnx::{FrameScorer, Reader};

    /// The pipeline against the thesis's definitions worked here: the first frame of lowest
    /// REBA by scanning every frame, `h` and `d` from that frame's segment positions (`h` from
    /// the task file when the legs are not tracked), and the targets from the task's formulas
    /// (`x = min(1.2 − d, 0.85)` with `d` clamped to [0.5, 0.8] m, `z = h − 0.92 + z_offset`).
    fn check_against_the_formulas(recording: &Path, task: &TaskDescription) -> Handover {
        let h = plan_from(recording, task.clone()).unwrap();

        let reader = Reader::open(recording).unwrap();
        let header = reader.header().clone();
        let scorer = FrameScorer::new(&header, ScoringSettings::imu_thesis(task.reba)).unwrap();
        let (hand, toe, pelvis) = (
            header.segment("RightHand").unwrap(),
            header.segment("RightToe").unwrap(),
            header.segment("Pelvis").unwrap(),
        );
        let mut best: Option<(u8, mvnx::Frame)> = None;
        for frame in reader.frames() {
            let frame = frame.unwrap();
            if !frame.is_normal() {
                continue;
            }
            let score = scorer.score(&frame).unwrap().reba.score;
            if best.as_ref().is_none_or(|(b, _)| score < *b) {
                best = Some((score, frame));
            }
        }
        let (score, frame) = best.unwrap();
        assert_eq!(h.frame.reba, score);
        assert_eq!(Some(h.frame.frame_index), frame.index);
        let (p_hand, p_toe, p_pelvis) = (
            frame.position(hand).unwrap(),
            frame.position(toe).unwrap(),
            frame.position(pelvis).unwrap(),
        );
        let h_expected = if h.frame.h_measured {
            (p_hand.z - p_toe.z).abs()
        } else {
            task.worker_to_robot.hand_height_m.unwrap()
        };
        assert!((h.worker.h_m - h_expected).abs() < 1e-9);
        // The worker's point carries the measured d; the task's safety range [0.5, 0.8] m
        // clamps it where the targets are placed (the thesis's policy).
        let d_measured = p_hand.y - p_pelvis.y;
        assert!(
            (h.worker.d_m - d_measured).abs() < 1e-9,
            "{} vs {d_measured}",
            h.worker.d_m
        );
        let d = d_measured.clamp(0.5, 0.8);
        assert!((h.targets.d_used_m - d).abs() < 1e-9);

        let x = (1.2 - d).min(0.85);
        let board: Vec<_> = h
            .targets
            .targets
            .iter()
            .filter(|t| t.kind == TargetKind::Board)
            .collect();
        assert_eq!(board.len(), 3);
        for t in &board {
            let spec = task.targets.iter().find(|s| s.name == t.name).unwrap();
            let z = h.worker.h_m - 0.92 + spec.z_offset_m.unwrap_or(0.0);
            assert!((t.position_m[0] - x).abs() < 1e-9, "{}", t.name);
            assert!((t.position_m[2] - z).abs() < 1e-9, "{}", t.name);
        }
        // Every target the IK reaches is solved to the millimetre; the plan exists exactly when
        // all are reached, and then has every target in every cycle.
        let all = h.solutions.iter().all(|s| s.reachable);
        for s in h.solutions.iter().filter(|s| s.reachable) {
            assert!(s.position_error_m < 1e-3, "{s:?}");
        }
        match &h.plan {
            Ok(plan) => {
                assert!(all);
                assert_eq!(plan.steps.len(), task.targets.len() * plan.cycles as usize);
            }
            Err(_) => assert!(!all),
        }
        h
    }

    /// The default run: the upper-body recording, h from the task file, a whole plan.
    #[test]
    fn the_default_recording_gives_the_thesis_plan() {
        let task = TaskDescription::read(&data("handover-task.toml")).unwrap();
        let h = check_against_the_formulas(&data("mvnx/test_mocap.mvnx"), &task);
        assert!(
            !h.frame.h_measured,
            "an upper-body recording does not track the toe"
        );
        let plan = h.plan.as_ref().unwrap();
        assert_eq!((plan.cycles, plan.steps.len()), (5, 20));
    }

    /// The full-body recording measures h (the hand's height above the toe).
    #[test]
    fn a_full_body_recording_measures_h() {
        let task = TaskDescription::read(&data("handover-task.toml")).unwrap();
        let h = check_against_the_formulas(&data("mvnx/Meri-020.mvnx"), &task);
        assert!(h.frame.h_measured);
    }
}
