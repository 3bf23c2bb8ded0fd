//! Self-occlusion checks against the renderer's truth: the ray-cast body knows what hides
//! each joint (`SyntheticFrame::occluder_in_front_m`, `head_occluder_in_front_m`); the checks
//! see only the keypoints and the depth image.

#![allow(
    clippy::unwrap_used,
    reason = "test helpers outside #[test] functions: a failure is a test failure"
)]

use depth_pose::synthetic::{self, RenderSettings, Scene};
use depth_pose::{Frame, HandleRotation, Joint, KeypointMiss, LiveRula, Unknown, UpAxis, report};

/// How the ROS integration tests spoil a keypoint of a `depth-pose synth` sequence.
#[derive(Clone, Copy)]
enum Spoil {
    /// `keypoint_scores[joint] = 0.1`.
    LowScore(usize),
    /// `keypoint_scores[joint] = None`.
    NullScore(usize),
    /// `keypoints[joint] = [nan, nan]`, written by Python's `json.dump` as `NaN`.
    NanPixel(usize),
}

/// What the head check did on one sequence.
#[derive(Debug, Default)]
struct HeadFirings {
    frames: u32,
    /// Frames whose ears were reported occluded by the neck check.
    flagged: u32,
    /// Of those, the least the renderer's occluder lies in front of the head's surface, m.
    least_truth_in_front_m: Option<f64>,
    /// Frames where the renderer has something at least 12 cm in front of the head's surface
    /// (the check's 8 cm and a margin), and of those, how many were flagged.
    hidden: u32,
    hidden_flagged: u32,
    /// The hidden frames not flagged: frame, the renderer's occluder in front, the neck's
    /// flexion and side bend as reported (the truth is 0).
    missed: Vec<String>,
    /// Shoulders and hips the torso check reported occluded (joint-frames): of those, how
    /// many another body part hides (the renderer's occluder in front of the joint's surface,
    /// its least distance in m), the others being hidden behind their own limb (the upper arm
    /// raised toward the camera, seen end-on: `SyntheticFrame::unoccluded` false).
    torso_flagged: u32,
    torso_flagged_behind_other_part: u32,
    least_torso_truth_in_front_m: Option<f64>,
    /// Frames with a full RULA, and frames whose keypoints the right arm and the neck need
    /// (both shoulders, the right elbow and wrist, the head) are all clear by the renderer and
    /// unspoiled (the seated hips' surface is the thighs': never clear).
    scored: u32,
    all_clear: u32,
    /// Of the clear frames, those without a full RULA.
    clear_missed: Vec<String>,
}

/// `depth-pose synth --distance-m 1.6 --azimuth-deg 20 --z16 --seed SEED --frames FRAMES` scored
/// as `depth-pose score --settings settings.json --timestamps timestamps.csv --handle
/// handle.csv` scores it, with the keypoints spoiled and the times (100 + i/32 s) that
/// crates/drivers-ros/tests/ros/integration.py and crates/drivers-ros2/tests/ros2/integration.py
/// give it.
fn head_check_on_ros_sequence(
    seed: u64,
    frames: u32,
    spoils: &[(u32, Spoil)],
    torso_check: bool,
) -> HeadFirings {
    let scene = Scene::try_d435_oblique(1.6, 20.0).unwrap();
    // As `synth` writes settings.json.
    let mut settings = scene.settings();
    settings.body.up_axis = UpAxis::Gravity;
    if let Some(o) = settings.occlusion.as_mut() {
        o.torso_check = torso_check;
    }
    let mut live = LiveRula::new(scene.intrinsics, settings).unwrap();
    let mut out = HeadFirings::default();
    for i in 0..frames {
        let t = f64::from(i) / 30.0;
        let op = synthetic::synth_sequence_operator(t);
        let frame = scene
            .render(
                &op,
                &RenderSettings::default(),
                synthetic::synth_sequence_render_seed(seed, i),
            )
            .unwrap();
        // The keypoint file as synth writes it and the test spoils it, read as score reads it.
        let instance = depth_pose::Instance {
            keypoints: frame.keypoints,
            bbox: None,
            bbox_score: Some(0.99),
        };
        let mut json: serde_json::Value =
            serde_json::from_str(&depth_pose::mmpose::to_inferencer_json(&[instance])).unwrap();
        for (_, spoil) in spoils.iter().filter(|(at, _)| *at == i) {
            match *spoil {
                Spoil::LowScore(j) => json[0]["keypoint_scores"][j] = serde_json::json!(0.1),
                Spoil::NullScore(j) => json[0]["keypoint_scores"][j] = serde_json::Value::Null,
                Spoil::NanPixel(j) => json[0]["keypoints"][j] = serde_json::json!("NAN_PIXEL"),
            }
        }
        let text = json.to_string().replace("\"NAN_PIXEL\"", "[NaN, NaN]");
        let parsed = depth_pose::mmpose::parse_mmpose(&text).unwrap();
        let keypoints = parsed[0].instances[0].keypoints;
        let phase = 2.0 * std::f64::consts::PI * t / 3.0;
        let handle = HandleRotation {
            yaw_deg: (8.0 * (0.3 * phase).sin() * 100.0).round() / 100.0,
            roll_deg: (20.0 * (0.2 * phase).sin() * 100.0).round() / 100.0,
        };
        let r = live.process(&Frame {
            time_s: 100.0 + f64::from(i) / 32.0,
            keypoints: Some(&keypoints),
            depth: frame.depth.view(),
            handle: Some(handle),
        });
        out.frames += 1;
        let occluded = report::occluded_joints(&r);
        let by_neck = matches!(
            r.neck.reason(),
            Some(Unknown::Keypoint {
                miss: KeypointMiss::Occluded {
                    segment: "neck",
                    ..
                },
                ..
            })
        );
        let flagged = occluded.contains(&Joint::LeftEar) && occluded.contains(&Joint::RightEar);
        assert_eq!(flagged, by_neck, "frame {i}: {:?}", r.neck.reason());
        let truth = frame.head_occluder_in_front_m;
        if flagged {
            out.flagged += 1;
            out.least_truth_in_front_m =
                Some(out.least_truth_in_front_m.map_or(truth, |m| m.min(truth)));
            // Every firing is a head truly hidden: something else is first on the ray through
            // the head's centre, clearly in front of the head's surface.
            assert!(
                truth > 0.04,
                "seed {seed}, frame {i}: ears reported occluded, but the renderer has {truth:.3} m in front of the head"
            );
        }
        // Every shoulder or hip the torso check reports is truly hidden: its depth is not its
        // own surface near it (another body part, or its own limb seen end-on, in front).
        for joint in TORSO_JOINTS {
            if occluded.contains(&joint) {
                let in_front = frame.occluder_in_front_m[joint.index()];
                out.torso_flagged += 1;
                if in_front > 0.04 {
                    out.torso_flagged_behind_other_part += 1;
                    out.least_torso_truth_in_front_m = Some(
                        out.least_torso_truth_in_front_m
                            .map_or(in_front, |m| m.min(in_front)),
                    );
                }
                assert!(
                    !frame.unoccluded[joint.index()],
                    "seed {seed}, frame {i}: {joint:?} reported occluded, but the renderer has its own surface first ({in_front:.3} m in front of it)"
                );
            }
        }
        out.scored += u32::from(r.right.full_rula.is_known());
        let needed = [
            Joint::LeftShoulder,
            Joint::RightShoulder,
            Joint::RightElbow,
            Joint::RightWrist,
        ];
        let spoiled = spoils.iter().any(|(at, _)| *at == i);
        if !spoiled && truth == 0.0 && needed.iter().all(|j| frame.unoccluded[j.index()]) {
            out.all_clear += 1;
            if let Some(reason) = r.right.full_rula.reason() {
                out.clear_missed.push(format!("frame {i}: {reason}"));
            }
        }
        if truth >= 0.12 {
            out.hidden += 1;
            out.hidden_flagged += u32::from(flagged);
            // Not flagged: recorded with the neck the pipeline then reports (truly 0).
            if !flagged {
                let neck = r.neck.known().copied();
                out.missed.push(format!(
                    "frame {i}: {truth:.3} m in front, neck {:?}",
                    neck.map(|n| (n.flexion_deg.round(), n.side_bend_deg.round()))
                ));
            }
        }
    }
    out
}

#[test]
#[allow(
    clippy::print_stdout,
    reason = "the counts, shown with --nocapture, are what docs/depth-pose.md reports"
)]
fn the_head_check_fires_only_on_truly_hidden_heads_in_the_ros_tests_sequences() {
    // crates/drivers-ros/tests/ros/integration.py: 48 frames, seed 7.
    let ros1_spoils = [
        (20, Spoil::LowScore(10)),
        (21, Spoil::LowScore(10)),
        (30, Spoil::NullScore(8)),
        (36, Spoil::NanPixel(8)),
    ];
    // crates/drivers-ros2/tests/ros2/integration.py: 40 frames, seed 11.
    let ros2_spoils = [
        (18, Spoil::LowScore(10)),
        (19, Spoil::LowScore(10)),
        (26, Spoil::NullScore(8)),
        (33, Spoil::NanPixel(8)),
    ];
    let default_torso_check = depth_pose::OcclusionSettings::default().torso_check;
    let ros1 = head_check_on_ros_sequence(7, 48, &ros1_spoils, default_torso_check);
    let ros2 = head_check_on_ros_sequence(11, 40, &ros2_spoils, default_torso_check);
    // And with the torso check the other way.
    let ros1_other = head_check_on_ros_sequence(7, 48, &ros1_spoils, !default_torso_check);
    let ros2_other = head_check_on_ros_sequence(11, 40, &ros2_spoils, !default_torso_check);
    println!(
        "ROS 1 sequence: {ros1:?}\nROS 2 sequence: {ros2:?}\ntorso check {}: ROS 1 {ros1_other:?}\nROS 2 {ros2_other:?}",
        !default_torso_check
    );
    // The ROS tests' guard on the frames scored alike (`known >= 9`): 11 frames of each
    // sequence have every keypoint the right arm and the neck need clear and unspoiled, and
    // all of them are scored but two whose clear right wrist the forearm check takes for
    // occluded (5-8 cm in front of where the calibrated forearm allows): at least 9, with the
    // torso check on or off.
    for r in [&ros1, &ros2, &ros1_other, &ros2_other] {
        assert_eq!(r.all_clear, 11, "{r:?}");
        assert!(r.clear_missed.len() <= 2, "{r:?}");
        assert!(
            r.clear_missed
                .iter()
                .all(|m| m.contains("right_wrist occluded")),
            "{r:?}"
        );
        assert!(r.scored >= 9, "{r:?}");
    }
    // The check fires in these sequences (the raised right hand passes before the face).
    assert!(ros1.flagged + ros2.flagged >= 10, "{ros1:?} {ros2:?}");
}

/// Shoulders and hips in a sweep: hidden (the renderer has another body part at least 10 cm
/// in front of the joint's own surface on its centre ray, and the depth image's median over
/// the keypoint's patch, the depth the joint reads, is at least 10 cm in front of it too) and
/// clear (`SyntheticFrame::unoccluded`, and the patch's median within 10 cm of the joint's
/// surface), and how many of each the torso check reported occluded. A joint whose centre ray
/// is hidden but whose patch still reads its own surface (the occluder's edge crosses the
/// patch) is *grazed*: its depth is its own, an error for no angle, and it is counted apart.
#[derive(Debug, Default, Clone, Copy)]
struct TorsoCounts {
    hidden: u32,
    hidden_reported: u32,
    clear: u32,
    clear_reported: u32,
    grazed: u32,
    grazed_reported: u32,
}

impl std::ops::AddAssign for TorsoCounts {
    fn add_assign(&mut self, o: Self) {
        self.hidden += o.hidden;
        self.hidden_reported += o.hidden_reported;
        self.clear += o.clear;
        self.clear_reported += o.clear_reported;
        self.grazed += o.grazed;
        self.grazed_reported += o.grazed_reported;
    }
}

/// How far in front of `joint`'s own surface (its true centre less the renderer's depth
/// offset, along its ray) the median of the depth image's valid pixels over the square patch
/// of half-size `radius_px` about its keypoint lies, metres (`None`: no keypoint or no valid
/// pixel). Computed from the image alone, not by the pipeline's patch depth.
fn patch_in_front_m(
    frame: &synthetic::SyntheticFrame,
    joint: Joint,
    radius_px: u32,
) -> Option<f64> {
    let px = frame.keypoints.get(joint)?.pixel;
    let view = frame.depth.view();
    let (u0, v0) = (px.x.round() as i64, px.y.round() as i64);
    let r = i64::from(radius_px);
    let mut z = Vec::new();
    for v in v0 - r..=v0 + r {
        for u in u0 - r..=u0 + r {
            let (Ok(u), Ok(v)) = (u32::try_from(u), u32::try_from(v)) else {
                continue;
            };
            if let Some(d) = view.raw(u, v).filter(|d| *d > 0) {
                z.push(f64::from(d) * view.depth_scale_m());
            }
        }
    }
    if z.is_empty() {
        return None;
    }
    z.sort_by(f64::total_cmp);
    let median_z = z[z.len() / 2];
    let c = frame.truth_in_camera[joint.index()];
    let r = c.coords.norm();
    let offset = depth_pose::JointDepthOffsets::default().of(joint);
    let surface_z = c.z * (r - offset) / r;
    Some(surface_z - median_z)
}

/// What a hidden joint's depth must read in front of its own surface, and the most a clear
/// one's may, metres: the renderer's 10 cm for the centre ray.
const PATCH_HIDDEN_M: f64 = 0.10;

impl TorsoCounts {
    fn recall(&self) -> f64 {
        f64::from(self.hidden_reported) / f64::from(self.hidden.max(1))
    }
    fn false_alarms(&self) -> f64 {
        f64::from(self.clear_reported) / f64::from(self.clear.max(1))
    }
}

const CALIBRATION_FRAMES: u64 = 20;

const TORSO_JOINTS: [Joint; 4] = [
    Joint::LeftShoulder,
    Joint::RightShoulder,
    Joint::LeftHip,
    Joint::RightHip,
];

/// One camera placement: 15 calibration frames of a relaxed operator, then `postures` random
/// postures (both arms anywhere from hanging to raised forward, across or out, the trunk
/// leaning 0–30°, the head bent and turned), single noisy frames. Returns (shoulders, hips,
/// whether the torso calibrated in the relaxed frames).
fn torso_sweep_at(
    scene: &Scene,
    stance: synthetic::Stance,
    postures: u32,
    seed: u64,
) -> (TorsoCounts, TorsoCounts, bool) {
    use synthetic::{ArmPose, Operator};
    let mut settings = depth_pose::LiveSettings {
        filter: None,
        ..scene.settings()
    };
    if let Some(o) = settings.occlusion.as_mut() {
        o.torso_check = true;
    }
    let radius_px = settings.depth.patch_radius_px;
    let mut live = LiveRula::new(scene.intrinsics, settings).unwrap();
    let relaxed_arm = ArmPose {
        flexion_deg: 10.0,
        abduction_deg: 15.0,
        elbow_bend_deg: 20.0,
        humeral_rotation_deg: 0.0,
    };
    let relaxed = Operator {
        stance,
        right: relaxed_arm,
        left: relaxed_arm,
        ..Operator::default()
    };
    let mut rng = synthetic::Rng::new(seed);
    let mut t = 0.0;
    for i in 0..CALIBRATION_FRAMES {
        let frame = scene
            .render(&relaxed, &RenderSettings::default(), seed + 100 + i)
            .unwrap();
        t += 1.0 / 30.0;
        live.process(&Frame {
            time_s: t,
            keypoints: Some(&frame.keypoints),
            depth: frame.depth.view(),
            handle: None,
        });
    }
    let (mut shoulders, mut hips) = (TorsoCounts::default(), TorsoCounts::default());
    if live.calibrated_torso_m().is_none() {
        // Fewer than 15 of the relaxed frames had a planar torso: the check never starts
        // here (the placement is reported as uncalibrated, its joints are not counted).
        return (shoulders, hips, false);
    }
    for i in 0..postures {
        let arm = |r: &mut synthetic::Rng| ArmPose {
            flexion_deg: r.range(-15.0, 110.0),
            abduction_deg: r.range(0.0, 40.0),
            elbow_bend_deg: r.range(30.0, 130.0),
            humeral_rotation_deg: r.range(-40.0, 40.0),
        };
        let op = Operator {
            stance,
            right: arm(&mut rng),
            left: arm(&mut rng),
            trunk_flexion_deg: rng.range(0.0, 30.0),
            neck_flexion_deg: rng.range(0.0, 25.0),
            neck_twist_deg: rng.range(-30.0, 30.0),
            ..Operator::default()
        };
        let frame = scene
            .render(&op, &RenderSettings::default(), seed + 1000 + u64::from(i))
            .unwrap();
        t += 1.0 / 30.0;
        let r = live.process(&Frame {
            time_s: t,
            keypoints: Some(&frame.keypoints),
            depth: frame.depth.view(),
            handle: None,
        });
        let lifted = live.lift(&frame.keypoints, &frame.depth.view());
        for joint in TORSO_JOINTS {
            let i = joint.index();
            if lifted.get(joint).is_err() {
                continue; // no depth or outside the image: nothing to check
            }
            let reported = matches!(
                r.joints[i].reason(),
                Some(Unknown::Keypoint {
                    miss: KeypointMiss::Occluded {
                        segment: "torso",
                        ..
                    },
                    ..
                })
            );
            let counts = if i <= Joint::RightShoulder.index() {
                &mut shoulders
            } else {
                &mut hips
            };
            let patch = patch_in_front_m(&frame, joint, radius_px);
            let diag = |what: &str| {
                if std::env::var_os("TORSO_DIAG").is_some() {
                    let truth = frame.truth_in_camera[i];
                    let got = lifted.get(joint).ok();
                    let err = got.map(|g| g.coords.norm() - truth.coords.norm());
                    print_diag(&format!(
                        "{what} {joint:?} reported {reported} centre {:.3} patch {patch:?} lifted-range-err {err:?} trunk {:.0} seed {seed} i {i}",
                        frame.occluder_in_front_m[i], op.trunk_flexion_deg
                    ));
                }
            };
            if frame.occluder_in_front_m[i] >= 0.10 {
                if patch.is_some_and(|p| p >= PATCH_HIDDEN_M) {
                    counts.hidden += 1;
                    counts.hidden_reported += u32::from(reported);
                    if !reported {
                        diag("missed");
                    }
                } else {
                    counts.grazed += 1;
                    counts.grazed_reported += u32::from(reported);
                    diag("grazed");
                }
            } else if frame.unoccluded[i] && patch.is_some_and(|p| p < PATCH_HIDDEN_M) {
                counts.clear += 1;
                counts.clear_reported += u32::from(reported);
                if reported {
                    diag("false");
                }
            } else if frame.unoccluded[i] {
                diag("clear-centre-patch-hidden");
            }
        }
    }
    (shoulders, hips, true)
}

/// One row of the sweep: a stance at one azimuth, over (elevation, distance) placements.
#[derive(Debug, Clone, Copy)]
struct SweepRow {
    azimuth_deg: f64,
    stance: synthetic::Stance,
    placements: u32,
    uncalibrated: u32,
    shoulders: TorsoCounts,
    hips: TorsoCounts,
}

fn torso_sweep(
    azimuths: &[f64],
    stances: &[synthetic::Stance],
    placements: &[(f64, f64)],
    postures: u32,
    first_seed: u64,
) -> Vec<SweepRow> {
    let mut out = Vec::new();
    let mut seed = first_seed;
    for &azimuth_deg in azimuths {
        for &stance in stances {
            let mut row = SweepRow {
                azimuth_deg,
                stance,
                placements: 0,
                uncalibrated: 0,
                shoulders: TorsoCounts::default(),
                hips: TorsoCounts::default(),
            };
            for &(elevation, distance) in placements {
                {
                    let scene = Scene::d435_placed(distance, azimuth_deg, elevation);
                    let (a, b, calibrated) =
                        torso_sweep_at(&scene, stance, postures, seed * 10_000);
                    seed += 1;
                    row.placements += 1;
                    row.uncalibrated += u32::from(!calibrated);
                    row.shoulders += a;
                    row.hips += b;
                }
            }
            out.push(row);
        }
    }
    out
}

#[allow(
    clippy::print_stdout,
    reason = "the figures, shown with --nocapture, are what docs/depth-pose.md reports"
)]
fn report_torso(rows: &[SweepRow]) -> TorsoCounts {
    let mut all = TorsoCounts::default();
    for r in rows {
        let (a, b) = (r.shoulders, r.hips);
        println!(
            "| {:>2}° | {:?} | {} of {} | {} / {} ({:.1} %) | {} / {} ({:.2} %) | {} / {} ({:.1} %) | {} / {} ({:.2} %) | {} / {}, {} / {} |",
            r.azimuth_deg,
            r.stance,
            r.placements - r.uncalibrated,
            r.placements,
            a.hidden_reported,
            a.hidden,
            100.0 * a.recall(),
            a.clear_reported,
            a.clear,
            100.0 * a.false_alarms(),
            b.hidden_reported,
            b.hidden,
            100.0 * b.recall(),
            b.clear_reported,
            b.clear,
            100.0 * b.false_alarms(),
            a.grazed_reported,
            a.grazed,
            b.grazed_reported,
            b.grazed
        );
        all += a;
        all += b;
    }
    println!(
        "all: {all:?}, recall {:.1} %, false alarms {:.2} %",
        100.0 * all.recall(),
        100.0 * all.false_alarms()
    );
    all
}

/// Asserts at least 90 % of hidden shoulders and of hidden hips reported, and at most
/// `max_false_alarms` of clear ones (shoulders, hips; the figure: 1 %), with at least
/// `least_hidden` hidden joints of each kind.
#[allow(
    clippy::print_stdout,
    reason = "the counts, shown with --nocapture, are what docs/depth-pose.md reports"
)]
fn assert_torso_figures(
    what: &str,
    shoulders: TorsoCounts,
    hips: TorsoCounts,
    max_false_alarms: [f64; 2],
    least_hidden: u32,
) {
    assert_torso_bounds(
        what,
        shoulders,
        hips,
        [0.90; 2],
        max_false_alarms,
        least_hidden,
    );
}

/// [`assert_torso_figures`] with the least share of hidden joints reported given too
/// (shoulders, hips).
#[allow(
    clippy::print_stdout,
    reason = "the counts, shown with --nocapture, are what docs/depth-pose.md reports"
)]
fn assert_torso_bounds(
    what: &str,
    shoulders: TorsoCounts,
    hips: TorsoCounts,
    least_recall: [f64; 2],
    max_false_alarms: [f64; 2],
    least_hidden: u32,
) {
    println!("{what}: shoulders {shoulders:?}, hips {hips:?}");
    for (((joints, c), max_false_alarms), least_recall) in
        [("shoulders", shoulders), ("hips", hips)]
            .into_iter()
            .zip(max_false_alarms)
            .zip(least_recall)
    {
        assert!(
            c.hidden >= least_hidden,
            "{what}: only {} hidden {joints}",
            c.hidden
        );
        assert!(
            c.recall() >= least_recall,
            "{what}: {} of {} hidden {joints} reported",
            c.hidden_reported,
            c.hidden
        );
        assert!(
            c.false_alarms() <= max_false_alarms,
            "{what}: {} of {} clear {joints} reported occluded",
            c.clear_reported,
            c.clear
        );
    }
}

#[allow(
    clippy::print_stdout,
    reason = "diagnostics, with TORSO_DIAG set and --nocapture"
)]
fn print_diag(line: &str) {
    println!("{line}");
}

fn sum(rows: &[SweepRow], keep: impl Fn(&SweepRow) -> bool) -> (TorsoCounts, TorsoCounts) {
    let (mut s, mut h) = (TorsoCounts::default(), TorsoCounts::default());
    for r in rows.iter().filter(|r| keep(r)) {
        s += r.shoulders;
        h += r.hips;
    }
    (s, h)
}

#[test]
fn hidden_shoulders_and_hips_are_reported_occluded_after_calibration() {
    // A slice of the sweep below: standing, 15 and 30 degrees, 3 placements each.
    let rows = torso_sweep(
        &[15.0, 30.0],
        &[synthetic::Stance::Standing],
        &[(10.0, 1.3), (30.0, 2.0), (-10.0, 3.0)],
        16,
        1,
    );
    let (s, h) = sum(&rows, |_| true);
    // 2 % here: with some 160 clear joints of each kind a single false alarm is 0.6 %; the
    // issue's 1 % is asserted over the full sweep's 2000.
    assert_torso_figures("standing, 15-30 deg", s, h, [0.02; 2], 10);
}

#[test]
fn hidden_shoulders_and_hips_of_a_seated_operator_are_reported_occluded_after_calibration() {
    // A slice of the sweep below: seated (the thighs hide the hips' own surface), 15 to 60
    // degrees (at 60 the far shoulder is behind the chest in the relaxed calibration frames).
    let rows = torso_sweep(
        &[15.0, 30.0, 45.0, 60.0],
        &[synthetic::Stance::Seated],
        &[(10.0, 1.3), (30.0, 2.0), (30.0, 3.0)],
        16,
        1,
    );
    let (s, h) = sum(&rows, |_| true);
    // What is met here (docs/depth-pose.md): 38 of 38 hidden hips and 18 of 22 hidden
    // shoulders found, none of 219 clear shoulders and 152 clear hips flagged. Shoulders at
    // 80 %: with 22 hidden ones each is 4.5 %; the 90 % is asserted over the full
    // sweep's 77.
    assert_torso_bounds("seated, 15-60 deg", s, h, [0.80, 0.95], [0.01; 2], 10);
}

#[test]
#[ignore = "the full sweep for docs/depth-pose.md (about 6 min): cargo test -p depth-pose --test occlusion -- --ignored --nocapture"]
fn torso_occlusion_sweep() {
    use synthetic::Stance;
    // TORSO_SWEEP_SEED: the first placement's seed (default 1; a second sweep on fresh
    // noise and postures: 1000).
    let first_seed = std::env::var("TORSO_SWEEP_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let mut placements = Vec::new();
    for elevation in [-10.0, 10.0, 30.0] {
        for distance in [1.3, 2.0, 3.0] {
            placements.push((elevation, distance));
        }
    }
    let rows = torso_sweep(
        &[0.0, 15.0, 30.0, 45.0, 60.0],
        &[Stance::Standing, Stance::Seated],
        &placements,
        20,
        first_seed,
    );
    report_torso(&rows);
    let standing = sum(&rows, |r| r.stance == Stance::Standing);
    let seated = sum(&rows, |r| r.stance == Stance::Seated);
    let shown = |(s, h): (TorsoCounts, TorsoCounts)| {
        format!(
            "shoulders {}/{} hidden ({:.1} %), {}/{} clear ({:.2} %), {}/{} grazed; hips {}/{} hidden ({:.1} %), {}/{} clear ({:.2} %), {}/{} grazed",
            s.hidden_reported,
            s.hidden,
            100.0 * s.recall(),
            s.clear_reported,
            s.clear,
            100.0 * s.false_alarms(),
            s.grazed_reported,
            s.grazed,
            h.hidden_reported,
            h.hidden,
            100.0 * h.recall(),
            h.clear_reported,
            h.clear,
            100.0 * h.false_alarms(),
            h.grazed_reported,
            h.grazed
        )
    };
    println!(
        "standing, 0-60 deg: {}\nseated, 0-60 deg: {}",
        shown(standing),
        shown(seated)
    );
    // The 90 % and 1 %, shoulders and hips (met at the default seed; with
    // TORSO_SWEEP_SEED=1000 the seated shoulders are not: docs/depth-pose.md).
    for (what, (s, h)) in [
        ("standing, 0-60 deg", standing),
        ("seated, 0-60 deg", seated),
    ] {
        assert_torso_figures(what, s, h, [0.01; 2], 10);
    }
}

#[test]
fn a_torso_tolerance_out_of_range_is_an_error_naming_it() {
    let scene = Scene::d435_front(1.5);
    for bad in [0.01, 0.6, f64::NAN] {
        let mut settings = scene.settings();
        settings.occlusion = Some(depth_pose::OcclusionSettings {
            torso_tolerance_m: bad,
            ..depth_pose::OcclusionSettings::default()
        });
        let e = LiveRula::new(scene.intrinsics, settings).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!("setting occlusion.torso_tolerance_m = {bad} is invalid: [0.02, 0.5] m")
        );
    }
}
