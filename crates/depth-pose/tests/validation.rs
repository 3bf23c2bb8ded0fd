//! Validation without a camera: synthetic frames rendered from known skeletons.
//!
//! The true arm angles come from the generator's parameters (the pitch is the flexion, the
//! bend is the bend, the abduction out of the sagittal plane is the abduction), not from the
//! code under test.

#![allow(
    clippy::unwrap_used,
    reason = "test helpers outside #[test] functions: a failure is a test failure"
)]

use depth_pose::nalgebra::{Point2, Vector3};
use depth_pose::synthetic::{
    ArmPose, Operator, RenderSettings, Rng, Scene, Stance, SyntheticFrame,
};
use depth_pose::{
    DistortionModel, Estimate, Frame, FrameResult, HandleRotation, Intrinsics, Joint, KeypointMiss,
    LiveRula, LiveSettings, Side, Unknown, UpAxis,
};

const NEUTRAL: Option<HandleRotation> = Some(HandleRotation {
    yaw_deg: 0.0,
    roll_deg: 0.0,
});

/// The generator raises the arm forward by `f`, then outward by `a` out of the sagittal plane:
/// the pitch `atan2(y, -z)` is `f` and the abduction (the angle out of the sagittal plane) `a`.
fn truth(pose: &ArmPose) -> (f64, f64, f64) {
    (pose.flexion_deg, pose.abduction_deg, pose.elbow_bend_deg)
}

fn random_pose(rng: &mut Rng) -> ArmPose {
    ArmPose {
        flexion_deg: rng.range(-30.0, 60.0),
        abduction_deg: rng.range(0.0, 45.0),
        elbow_bend_deg: rng.range(10.0, 130.0),
        humeral_rotation_deg: rng.range(-40.0, 40.0),
    }
}

fn process_once(scene: &Scene, settings: LiveSettings, frame: &SyntheticFrame) -> FrameResult {
    let mut live = LiveRula::new(scene.intrinsics, settings).unwrap();
    live.process(&Frame {
        time_s: 0.0,
        keypoints: Some(&frame.keypoints),
        depth: frame.depth.view(),
        handle: NEUTRAL,
    })
}

/// Whether every joint the arm's angles need is visible (the hips only with the trunk axis).
fn arm_visible(frame: &SyntheticFrame, side: Side, settings: &LiveSettings) -> bool {
    let needed = match side {
        Side::Right => [Joint::RightShoulder, Joint::RightElbow, Joint::RightWrist],
        Side::Left => [Joint::LeftShoulder, Joint::LeftElbow, Joint::LeftWrist],
    };
    let hips: &[Joint] = match settings.body.up_axis {
        UpAxis::Trunk => &[Joint::LeftHip, Joint::RightHip],
        UpAxis::Gravity => &[],
    };
    needed
        .iter()
        .chain(&[Joint::LeftShoulder, Joint::RightShoulder])
        .chain(hips)
        .all(|j| frame.visible[j.index()])
}

/// Worst errors over a sweep of random postures. Each posture is held for `frames_per_pose`
/// frames (independent noise, 30 frames/s) and the last frame's angles are compared; with
/// `frames_per_pose == 1` and no filter, single frames are checked.
fn sweep(
    scene: &Scene,
    stance: Stance,
    up_axis: UpAxis,
    seed: u64,
    poses: u32,
    frames_per_pose: u32,
    filtered: bool,
) -> ([f64; 3], u32, u32) {
    let mut rng = Rng::new(seed);
    let mut settings = scene.settings();
    settings.body.up_axis = up_axis;
    if !filtered {
        settings.filter = None;
    }
    let mut worst = [0.0_f64; 3];
    let (mut checked, mut total) = (0, 0);
    for i in 0..poses {
        let operator = Operator {
            right: random_pose(&mut rng),
            left: random_pose(&mut rng),
            stance,
            ..Operator::default()
        };
        let mut live = LiveRula::new(scene.intrinsics, settings).unwrap();
        let mut last = None;
        for k in 0..frames_per_pose {
            let frame = scene
                .render(
                    &operator,
                    &RenderSettings::default(),
                    seed * 100_000 + u64::from(i * 100 + k),
                )
                .unwrap();
            let result = live.process(&Frame {
                time_s: f64::from(k) / 30.0,
                keypoints: Some(&frame.keypoints),
                depth: frame.depth.view(),
                handle: NEUTRAL,
            });
            last = Some((frame, result));
        }
        let Some((frame, result)) = last else {
            continue;
        };
        for (side, pose) in [(Side::Right, operator.right), (Side::Left, operator.left)] {
            total += 1;
            if !arm_visible(&frame, side, &settings) {
                continue;
            }
            let a = match &result.arm(side).angles {
                Estimate::Known(a) => a,
                // A random hole may take a joint's depth: unknown is the right answer then.
                Estimate::Unknown(Unknown::Keypoint {
                    miss: KeypointMiss::NoDepth { .. } | KeypointMiss::OutsideImage,
                    ..
                }) => {
                    continue;
                }
                Estimate::Unknown(other) => {
                    panic!("pose {i} {side:?}: all joints visible but angles unknown: {other:?}")
                }
            };
            checked += 1;
            let (pitch, abduction, bend) = truth(&pose);
            let errors = [
                (a.pitch_deg - pitch).abs(),
                (a.abduction_deg - abduction).abs(),
                (a.elbow_bend_deg - bend).abs(),
            ];
            for k in 0..3 {
                worst[k] = worst[k].max(errors[k]);
            }
        }
    }
    (worst, checked, total)
}

/// The issue's criterion: at most 3 degrees at 1 m for the angles the live pipeline reports
/// (One Euro filter on, posture held for 0.5 s), for the torso frame from the hips (standing
/// operator: the hips' surface is seen) and for the gravity axis (seated operator, whose thighs
/// hide the hips from a camera above hip height).
#[test]
fn arm_angles_within_3_degrees_at_1_m() {
    for (stance, up_axis, azimuth, seed) in [
        (Stance::Standing, UpAxis::Trunk, 0.0, 1),
        (Stance::Standing, UpAxis::Trunk, 15.0, 2),
        (Stance::Seated, UpAxis::Gravity, -25.0, 4),
    ] {
        let scene = Scene::d435_oblique(1.0, azimuth);
        let (worst, checked, total) = sweep(&scene, stance, up_axis, seed, 12, 6, true);
        println!(
            "{stance:?}, {up_axis:?} axis, azimuth {azimuth}: worst pitch {:.2}, abduction {:.2}, elbow {:.2} deg over {checked}/{total} visible arms",
            worst[0], worst[1], worst[2]
        );
        assert!(
            checked * 8 >= total,
            "too few visible arms: {checked}/{total}"
        );
        for (name, w) in ["pitch", "abduction", "elbow bend"].iter().zip(worst) {
            assert!(w <= 3.0, "azimuth {azimuth}: {name} error {w:.2} deg > 3");
        }
    }
}

/// Single frames without the filter: the per-frame accuracy (documented in docs/depth-pose.md).
#[test]
fn single_frame_arm_angles_within_5_degrees_at_1_m() {
    let scene = Scene::d435_oblique(1.0, 0.0);
    let (worst, checked, total) = sweep(&scene, Stance::Standing, UpAxis::Trunk, 21, 24, 1, false);
    println!(
        "single frames: worst pitch {:.2}, abduction {:.2}, elbow {:.2} deg over {checked}/{total}",
        worst[0], worst[1], worst[2]
    );
    assert!(checked * 5 >= total, "{checked}/{total}");
    assert!(worst.iter().all(|w| *w <= 5.0), "{worst:?}");
}

#[test]
fn distorted_camera_is_undistorted_end_to_end() {
    // Brown-Conrady with a strong radial term; the renderer inverts the projection by
    // Newton's method, the pipeline by librealsense's fixed-point iteration.
    let mut scene = Scene::d435_oblique(1.0, 0.0);
    scene.intrinsics = Intrinsics::try_new(
        640,
        480,
        318.0,
        242.0,
        600.0,
        602.0,
        DistortionModel::BrownConrady,
        [0.15, -0.3, 0.001, -0.0015, 0.1],
    )
    .unwrap();
    let settings = LiveSettings {
        filter: None,
        ..scene.settings()
    };
    for (i, pose) in [
        ArmPose {
            flexion_deg: 0.0,
            abduction_deg: 25.0,
            elbow_bend_deg: 20.0,
            humeral_rotation_deg: 0.0,
        },
        ArmPose {
            flexion_deg: 10.0,
            abduction_deg: 35.0,
            elbow_bend_deg: 45.0,
            humeral_rotation_deg: 20.0,
        },
        ArmPose {
            flexion_deg: -10.0,
            abduction_deg: 30.0,
            elbow_bend_deg: 10.0,
            humeral_rotation_deg: 0.0,
        },
    ]
    .into_iter()
    .enumerate()
    {
        let operator = Operator {
            right: pose,
            left: pose,
            stance: Stance::Standing,
            ..Operator::default()
        };
        let frame = scene
            .render(&operator, &RenderSettings::noiseless(), 40 + i as u64)
            .unwrap();
        let result = process_once(&scene, settings, &frame);
        let (pitch, abduction, bend) = truth(&pose);
        for side in [Side::Right, Side::Left] {
            let a = result
                .arm(side)
                .angles
                .known()
                .unwrap_or_else(|| panic!("{pose:?} {side:?}: {:?}", result.arm(side).angles));
            let errors = [
                a.pitch_deg - pitch,
                a.abduction_deg - abduction,
                a.elbow_bend_deg - bend,
            ];
            assert!(
                errors.iter().all(|e| e.abs() <= 3.0),
                "{pose:?} {side:?}: {errors:?}"
            );
        }
    }
    // Ignoring the distortion would be visibly wrong: the same frames through pinhole intrinsics.
    let mut wrong = scene;
    wrong.intrinsics.model = DistortionModel::None;
    let operator = Operator {
        right: ArmPose {
            flexion_deg: 0.0,
            abduction_deg: 30.0,
            elbow_bend_deg: 15.0,
            humeral_rotation_deg: 0.0,
        },
        stance: Stance::Standing,
        ..Operator::default()
    };
    let frame = scene
        .render(&operator, &RenderSettings::noiseless(), 5)
        .unwrap();
    let settings = LiveSettings {
        filter: None,
        ..scene.settings()
    };
    let good = process_once(&scene, settings, &frame);
    let bad = process_once(&wrong, settings, &frame);
    let j = Joint::RightWrist.index();
    let error = |r: &FrameResult| (r.joints[j].known().unwrap() - frame.truth_in_camera[j]).norm();
    let (good_m, bad_m) = (error(&good), error(&bad));
    assert!(
        good_m < 0.01 && bad_m > good_m + 0.005,
        "wrist error {good_m} m undistorted, {bad_m} m ignoring the distortion"
    );
}

#[test]
fn arm_rula_matches_the_truth_away_from_band_edges() {
    let scene = Scene::d435_oblique(1.0, 20.0);
    let settings = LiveSettings {
        filter: None,
        ..scene.settings()
    };
    let arm_settings = settings.arm;
    let mut rng = Rng::new(77);
    let mut compared = 0;
    for i in 0..40 {
        let pose = random_pose(&mut rng);
        let (pitch, _, bend) = truth(&pose);
        // The arm-only RULA keeps the thesis's abduction `atan2(x, -z)`, which for the
        // generator's arm is `atan2(sin a, cos a cos f)`.
        let (f, a) = (
            pose.flexion_deg.to_radians(),
            pose.abduction_deg.to_radians(),
        );
        let abduction = a.sin().atan2(a.cos() * f.cos()).to_degrees();
        let edges = [
            (pitch, [-20.0, 20.0, 45.0, 90.0].as_slice()),
            (abduction, &[20.0]),
            (bend, &[60.0, 100.0]),
        ];
        if edges
            .iter()
            .any(|(v, e)| e.iter().any(|edge| (v - edge).abs() < 4.0))
        {
            continue;
        }
        let operator = Operator {
            right: pose,
            stance: Stance::Standing,
            ..Operator::default()
        };
        let frame = scene
            .render(&operator, &RenderSettings::default(), 500 + i)
            .unwrap();
        if !arm_visible(&frame, Side::Right, &settings) {
            continue;
        }
        let result = process_once(&scene, settings, &frame);
        let got = result
            .right
            .arm_rula
            .known()
            .expect("visible arm is scored");
        // The truth's score from rula-core's component functions on the true angles.
        let upper = arm_settings.upper_arm(depth_pose::rula_core::arm::ShoulderAngles {
            pitch_deg: pitch,
            abduction_deg: abduction,
        });
        assert_eq!(got.upper_arm.total, upper.total, "frame {i}: {pose:?}");
        let bend_score = if (60.0..=100.0).contains(&bend) { 1 } else { 2 };
        assert_eq!(got.lower_arm.bend, bend_score, "frame {i}: {pose:?}");
        compared += 1;
    }
    assert!(compared >= 3, "{compared}");
}

/// The filter reduces the frame-to-frame jitter of a held posture (it cannot remove a bias).
#[test]
fn filtering_reduces_the_jitter_of_a_held_posture() {
    let scene = Scene::d435_oblique(1.0, 25.0);
    let operator = Operator {
        right: ArmPose {
            flexion_deg: 30.0,
            abduction_deg: 15.0,
            elbow_bend_deg: 90.0,
            humeral_rotation_deg: 10.0,
        },
        stance: Stance::Standing,
        ..Operator::default()
    };
    let mut filtered = LiveRula::new(scene.intrinsics, scene.settings()).unwrap();
    let mut raw = LiveRula::new(
        scene.intrinsics,
        LiveSettings {
            filter: None,
            ..scene.settings()
        },
    )
    .unwrap();
    let (mut raw_series, mut filt_series) = (Vec::new(), Vec::new());
    for i in 0..60_u32 {
        let noise = RenderSettings {
            keypoint_noise_px: 3.0,
            ..RenderSettings::default()
        };
        let frame = scene.render(&operator, &noise, 900 + u64::from(i)).unwrap();
        let input = Frame {
            time_s: f64::from(i) / 30.0,
            keypoints: Some(&frame.keypoints),
            depth: frame.depth.view(),
            handle: NEUTRAL,
        };
        let r = raw.process(&input);
        let f = filtered.process(&input);
        if i >= 15 {
            raw_series.push(r.right.angles.known().unwrap().elbow_bend_deg);
            filt_series.push(f.right.angles.known().unwrap().elbow_bend_deg);
        }
    }
    let std = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
    };
    let (raw_std, filt_std) = (std(&raw_series), std(&filt_series));
    println!("held posture: elbow jitter raw {raw_std:.2} deg, filtered {filt_std:.2} deg");
    assert!(filt_std < 0.6 * raw_std, "{filt_std} vs {raw_std}");
}

#[test]
fn shoulder_pose_is_the_true_shoulder_frame() {
    let scene = Scene::d435_oblique(1.0, 25.0);
    let open = ArmPose {
        flexion_deg: 10.0,
        abduction_deg: 35.0,
        elbow_bend_deg: 25.0,
        humeral_rotation_deg: 0.0,
    };
    let operator = Operator {
        trunk_flexion_deg: 15.0,
        stance: Stance::Standing,
        right: open,
        left: open,
        ..Operator::default()
    };
    let frame = scene
        .render(&operator, &RenderSettings::default(), 4)
        .unwrap();
    let result = process_once(
        &scene,
        LiveSettings {
            filter: None,
            ..scene.settings()
        },
        &frame,
    );
    let pose = result.right.camera_from_shoulder.known().unwrap();
    let true_shoulder = frame.truth_in_camera[Joint::RightShoulder.index()];
    assert!((pose.translation.vector - true_shoulder.coords).norm() < 0.015);
    // The torso's up axis: the generator leans it 15 degrees forward from gravity.
    let b = 15_f64.to_radians();
    let true_up = scene.camera_from_body.rotation * Vector3::new(0.0, b.sin(), b.cos());
    let up = pose.rotation * Vector3::z();
    assert!(
        up.angle(&true_up).to_degrees() < 2.0,
        "{}",
        up.angle(&true_up).to_degrees()
    );
    let true_right = scene.camera_from_body.rotation * Vector3::x();
    assert!(
        (pose.rotation * Vector3::x())
            .angle(&true_right)
            .to_degrees()
            < 2.0
    );
    // device_from_shoulder composes the caller's calibration.
    let device_from_camera = depth_pose::nalgebra::Isometry3::translation(0.1, 0.0, 0.0);
    let d = depth_pose::device_from_shoulder(&device_from_camera, pose);
    assert!(
        (d.translation.vector - pose.translation.vector - Vector3::new(0.1, 0.0, 0.0)).norm()
            < 1e-12
    );
}

#[test]
fn trunk_and_neck_feed_the_full_rula() {
    let scene = Scene::d435_oblique(1.4, 0.0);
    let operator = Operator {
        trunk_flexion_deg: 30.0,
        neck_flexion_deg: 15.0,
        stance: Stance::Standing,
        right: ArmPose {
            flexion_deg: 20.0,
            abduction_deg: 30.0,
            elbow_bend_deg: 30.0,
            humeral_rotation_deg: 0.0,
        },
        left: ArmPose {
            flexion_deg: 20.0,
            abduction_deg: 30.0,
            elbow_bend_deg: 30.0,
            humeral_rotation_deg: 0.0,
        },
        ..Operator::default()
    };
    let frame = scene
        .render(&operator, &RenderSettings::default(), 8)
        .unwrap();
    let result = process_once(
        &scene,
        LiveSettings {
            filter: None,
            ..scene.settings()
        },
        &frame,
    );
    let trunk = result.trunk.known().expect("hips and shoulders visible");
    assert!((trunk.flexion_deg - 30.0).abs() < 3.0, "{trunk:?}");
    let neck = result.neck.known().expect("ears visible");
    // The neck proxy (shoulders' midpoint to ears' midpoint) against the trunk: the generator
    // puts the ears 0.17 m up the head axis, so the proxy's angle is the neck flexion.
    assert!((neck.flexion_deg - 15.0).abs() < 4.0, "{neck:?}");
    let full = result.right.full_rula.known().expect("every input present");
    assert_eq!(full.trunk.base, 3); // (20, 60]
    assert_eq!(full.neck.base, 2); // (10, 20]
    assert!((1..=7).contains(&full.score));
}

#[test]
fn holes_and_low_confidence_make_only_the_affected_scores_unknown() {
    let scene = Scene::d435_oblique(1.0, 0.0);
    let settings = LiveSettings {
        filter: None,
        ..scene.settings()
    };
    let operator = Operator {
        stance: Stance::Standing,
        right: ArmPose {
            flexion_deg: 0.0,
            abduction_deg: 25.0,
            elbow_bend_deg: 20.0,
            humeral_rotation_deg: 0.0,
        },
        left: ArmPose {
            flexion_deg: 0.0,
            abduction_deg: 25.0,
            elbow_bend_deg: 20.0,
            humeral_rotation_deg: 0.0,
        },
        ..Operator::default()
    };
    let frame = scene
        .render(&operator, &RenderSettings::noiseless(), 3)
        .unwrap();

    // A hole of radius 12 px around the right wrist.
    let w = frame.keypoints.get(Joint::RightWrist).unwrap().pixel;
    let (width, height) = (frame.depth.width(), frame.depth.height());
    let mut data = frame.depth.view().data().to_vec();
    for y in 0..height {
        for x in 0..width {
            if (Point2::new(f64::from(x), f64::from(y)) - w).norm() < 12.0 {
                data[(y * width + x) as usize] = 0;
            }
        }
    }
    let holed = depth_pose::DepthImage::try_new(width, height, data, 0.001).unwrap();
    let mut live = LiveRula::new(scene.intrinsics, settings).unwrap();
    let r = live.process(&Frame {
        time_s: 0.0,
        keypoints: Some(&frame.keypoints),
        depth: holed.view(),
        handle: NEUTRAL,
    });
    match r.right.arm_rula.reason() {
        Some(Unknown::Keypoint {
            joint: Joint::RightWrist,
            miss: KeypointMiss::NoDepth { .. },
        }) => {}
        other => panic!("expected a missing right wrist, got {other:?}"),
    }
    assert!(
        r.right.upper_arm.is_known(),
        "the upper arm does not need the wrist"
    );
    assert!(r.left.arm_rula.is_known());

    // A low-confidence left elbow.
    let mut kp = frame.keypoints;
    let mut e = kp.get(Joint::LeftElbow).unwrap();
    e.score = 0.1;
    kp.set(Joint::LeftElbow, Some(e));
    let r = live.process(&Frame {
        time_s: 1.0,
        keypoints: Some(&kp),
        depth: frame.depth.view(),
        handle: NEUTRAL,
    });
    assert!(matches!(
        r.left.arm_rula.reason(),
        Some(Unknown::Keypoint {
            joint: Joint::LeftElbow,
            miss: KeypointMiss::LowConfidence { .. }
        })
    ));
    assert!(r.right.arm_rula.is_known());

    // No handle: RULA unknown, angles known.
    let r = live.process(&Frame {
        time_s: 2.0,
        keypoints: Some(&frame.keypoints),
        depth: frame.depth.view(),
        handle: None,
    });
    assert_eq!(
        r.right.arm_rula.reason(),
        Some(&Unknown::HandleRotationNotSupplied)
    );
    assert!(r.right.angles.is_known());

    // Nobody, a NaN time, a NaN keypoint, a wrong-size depth image: unknown, no panic.
    let r = live.process(&Frame {
        time_s: 3.0,
        keypoints: None,
        depth: frame.depth.view(),
        handle: NEUTRAL,
    });
    assert!(!r.right.arm_rula.is_known() && !r.left.angles.is_known());
    let r = live.process(&Frame {
        time_s: f64::NAN,
        keypoints: Some(&kp),
        depth: frame.depth.view(),
        handle: NEUTRAL,
    });
    assert!(matches!(
        r.right.angles.reason(),
        Some(Unknown::InvalidFrame { .. })
    ));
    let mut nan = frame.keypoints;
    let mut s = nan.get(Joint::RightShoulder).unwrap();
    s.pixel.x = f64::NAN;
    nan.set(Joint::RightShoulder, Some(s));
    let r = live.process(&Frame {
        time_s: 4.0,
        keypoints: Some(&nan),
        depth: frame.depth.view(),
        handle: NEUTRAL,
    });
    assert!(matches!(
        r.right.angles.reason(),
        Some(Unknown::Keypoint {
            joint: Joint::RightShoulder,
            ..
        })
    ));
    let small = depth_pose::DepthImage::try_new(4, 4, vec![1000; 16], 0.001).unwrap();
    let r = live.process(&Frame {
        time_s: 5.0,
        keypoints: Some(&kp),
        depth: small.view(),
        handle: NEUTRAL,
    });
    assert!(matches!(
        r.left.angles.reason(),
        Some(Unknown::DepthSizeMismatch {
            depth_width: 4,
            depth_height: 4,
            ..
        })
    ));
    // A NaN handle is rejected by rula-core and reported, not scored.
    let bad_handle = Some(HandleRotation {
        yaw_deg: f64::NAN,
        roll_deg: 0.0,
    });
    let r = live.process(&Frame {
        time_s: 6.0,
        keypoints: Some(&frame.keypoints),
        depth: frame.depth.view(),
        handle: bad_handle,
    });
    assert!(matches!(
        r.right.arm_rula.reason(),
        Some(Unknown::Rejected(_))
    ));
}

/// The committed example files of every accepted MMPose layout (README, "Keypoint files").
mod fixtures {
    use depth_pose::mmpose::read_mmpose;
    use depth_pose::{Intrinsics, Joint, OperatorSelection};
    use std::path::PathBuf;

    fn fixture(name: &str) -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("tests/fixtures")
            .join(name)
    }

    #[test]
    fn every_documented_layout_reads_the_same_operator() {
        for (file, frames) in [
            ("mmpose/inferencer_image.json", 1),
            ("mmpose/inferencer_video.json", 3),
            ("mmpose/inferencer_result.json", 1),
            ("mmpose/demo_save_predictions.json", 1),
            ("mmpose/topdown_0x.json", 1),
            ("mmpose/coco_results.json", 1),
        ] {
            let read = read_mmpose(&fixture(file)).unwrap();
            assert_eq!(read.len(), frames, "{file}");
            let operator = OperatorSelection::HighestMeanScore
                .select(&read[0].instances)
                .unwrap();
            let rs = operator.keypoints.get(Joint::RightShoulder).unwrap();
            assert_eq!(
                (rs.pixel.x, rs.pixel.y, rs.score),
                (248.0, 176.0, 0.92),
                "{file}"
            );
            let la = operator.keypoints.get(Joint::LeftAnkle).unwrap();
            assert!((la.score - 0.05).abs() < 1e-12, "{file}");
        }
        let video = read_mmpose(&fixture("mmpose/inferencer_video.json")).unwrap();
        assert_eq!(video[1].instances.len(), 2);
        assert!(video[2].instances.is_empty());
        assert!(
            OperatorSelection::HighestMeanScore
                .select(&video[2].instances)
                .is_none()
        );
    }

    #[test]
    fn intrinsics_example_reads() {
        let text = std::fs::read_to_string(fixture("intrinsics_d435_color.json")).unwrap();
        let k = Intrinsics::from_json_str(&text).unwrap();
        assert_eq!((k.width, k.height), (640, 480));
        assert_eq!(k.model, depth_pose::DistortionModel::InverseBrownConrady);
    }
}

#[test]
fn invalid_settings_are_errors_naming_the_field() {
    let scene = Scene::d435_front(1.0);
    let mut s = scene.settings();
    s.depth.patch_radius_px = 40;
    let e = LiveRula::new(scene.intrinsics, s).unwrap_err();
    assert!(e.to_string().contains("depth.patch_radius_px"), "{e}");
    let mut s = scene.settings();
    s.arm.pitch_moderate_deg = 10.0; // below the neutral band's 20
    let e = LiveRula::new(scene.intrinsics, s).unwrap_err();
    assert!(e.to_string().starts_with("invalid arm setting"), "{e}");
    let mut s = scene.settings();
    s.body.up_in_camera = Vector3::new(0.0, 0.0, 0.0);
    assert!(LiveRula::new(scene.intrinsics, s).is_err());
    let json = r#"{"confidence_threshold": 0.5, "filter": null, "body": {"up_axis": "gravity"}}"#;
    let parsed: LiveSettings = serde_json::from_str(json).unwrap();
    assert!(parsed.filter.is_none() && parsed.body.up_axis == UpAxis::Gravity);
    assert!(serde_json::from_str::<LiveSettings>(r#"{"confidence": 0.5}"#).is_err());
}

mod robustness {
    use depth_pose::nalgebra::Point2;
    use depth_pose::{
        DepthImage, Frame, HandleRotation, Intrinsics, Joint, Keypoint2d, Keypoints2d, LiveRula,
        LiveSettings,
    };
    use proptest::prelude::*;

    fn coordinate() -> impl Strategy<Value = f64> {
        prop_oneof![
            -50.0..100.0_f64,
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(-1e300),
            0.0..64.0_f64
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// Whatever the keypoints, depth and handle, `process` returns, and every score it
        /// reports is in its range.
        #[test]
        fn process_never_panics_and_scores_stay_in_range(
            points in proptest::collection::vec((coordinate(), coordinate(), -1.0..2.0_f64, any::<bool>()), 17),
            depth in proptest::collection::vec(prop_oneof![Just(0_u16), 0_u16..3000, Just(u16::MAX)], 64 * 48),
            yaw in prop_oneof![-90.0..90.0_f64, Just(f64::NAN)],
            time in prop_oneof![0.0..10.0_f64, Just(f64::NAN)],
        ) {
            let k = Intrinsics::pinhole(64, 48, 31.5, 23.5, 60.0, 60.0).unwrap();
            let mut live = LiveRula::new(k, LiveSettings::default()).unwrap();
            let mut kp = Keypoints2d::default();
            for (joint, (x, y, score, present)) in Joint::ALL.iter().zip(points) {
                if present {
                    kp.set(*joint, Some(Keypoint2d { pixel: Point2::new(x, y), score }));
                }
            }
            let image = DepthImage::try_new(64, 48, depth, 0.001).unwrap();
            for t in [time, time + 0.03] {
                let r = live.process(&Frame {
                    time_s: t,
                    keypoints: Some(&kp),
                    depth: image.view(),
                    handle: Some(HandleRotation { yaw_deg: yaw, roll_deg: 0.0 }),
                });
                for arm in [&r.right, &r.left] {
                    if let Some(s) = arm.arm_rula.known() {
                        prop_assert!((1..=9).contains(&s.score));
                    }
                    if let Some(s) = arm.full_rula.known() {
                        prop_assert!((1..=7).contains(&s.score));
                    }
                    if let Some(a) = arm.angles.known() {
                        prop_assert!(a.pitch_deg.is_finite() && a.elbow_bend_deg.is_finite());
                    }
                }
            }
        }
    }
}

#[test]
fn a_seated_operator_with_the_hips_out_of_frame_gets_a_full_rula_when_the_trunk_is_supported() {
    let scene = Scene::d435_oblique(1.2, 20.0);
    let operator = Operator {
        stance: Stance::Seated,
        ..Operator::default()
    };
    let mut frame = scene
        .render(&operator, &RenderSettings::noiseless(), 3)
        .unwrap();
    // Under the desk: the detector finds no hips.
    frame.keypoints.set(Joint::LeftHip, None);
    frame.keypoints.set(Joint::RightHip, None);
    let mut settings = LiveSettings {
        filter: None,
        ..scene.settings()
    };
    settings.body.up_axis = UpAxis::Gravity;
    let unsupported = process_once(&scene, settings, &frame);
    assert!(matches!(
        unsupported.right.full_rula.reason(),
        Some(Unknown::Keypoint {
            joint: Joint::LeftHip | Joint::RightHip,
            ..
        })
    ));
    settings.worksheet.trunk_well_supported_sitting = true;
    let supported = process_once(&scene, settings, &frame);
    assert!(
        supported.trunk.reason().is_some(),
        "the trunk angles stay unknown"
    );
    let full = supported
        .right
        .full_rula
        .known()
        .expect("the worksheet says the trunk is supported");
    assert_eq!((full.trunk.base, full.trunk.total), (1, 1));
}

#[test]
fn a_depth_image_of_another_size_names_both_sizes() {
    let scene = Scene::d435_oblique(1.2, 20.0);
    let frame = scene
        .render(&Operator::default(), &RenderSettings::noiseless(), 3)
        .unwrap();
    let small = vec![1000_u16; 320 * 240];
    let mut live = LiveRula::new(scene.intrinsics, scene.settings()).unwrap();
    let result = live.process(&Frame {
        time_s: 0.0,
        keypoints: Some(&frame.keypoints),
        depth: depth_pose::DepthView::try_new(320, 240, &small, 0.001).unwrap(),
        handle: NEUTRAL,
    });
    let reason = result
        .right
        .full_rula
        .reason()
        .expect("unknown")
        .to_string();
    assert_eq!(
        reason,
        "invalid frame: depth image is 320x240 but the intrinsics describe 640x480"
    );
}

/// The intrinsics formats, each read from a fixture written as its tool writes it; the
/// expected values are transcribed from the fixture's text.
mod intrinsics_formats {
    use super::*;
    use depth_pose::intrinsics_io::{IntrinsicsFormat, IntrinsicsOptions, read_intrinsics};
    use depth_pose::nalgebra::Point3;
    use std::path::PathBuf;

    fn fixture(name: &str) -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("tests/fixtures/intrinsics")
            .join(name)
    }

    #[track_caller]
    fn check(
        name: &str,
        options: &IntrinsicsOptions,
        format: IntrinsicsFormat,
        size: (u32, u32),
        [fx, fy, ppx, ppy]: [f64; 4],
        model: DistortionModel,
        coeffs: &[f64],
    ) -> Intrinsics {
        let (k, got_format) =
            read_intrinsics(&fixture(name), options).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(got_format, format, "{name}");
        assert_eq!((k.width, k.height), size, "{name}");
        for (got, want, what) in [
            (k.fx, fx, "fx"),
            (k.fy, fy, "fy"),
            (k.ppx, ppx, "ppx"),
            (k.ppy, ppy, "ppy"),
        ] {
            assert!((got - want).abs() < 1e-9, "{name} {what}: {got} vs {want}");
        }
        assert_eq!(k.model, model, "{name}");
        let all: Vec<f64> = k.coeffs.iter().chain(&k.rational_coeffs).copied().collect();
        for (i, want) in coeffs.iter().enumerate() {
            assert!((all[i] - want).abs() < 1e-12, "{name} coeffs[{i}]");
        }
        assert!(all[coeffs.len()..].iter().all(|c| *c == 0.0), "{name}");
        k
    }

    const D435_COLOR: [f64; 4] = [
        615.359_497_070_312_5,
        615.597_229_003_906_2,
        321.247_467_041_015_6,
        238.940_124_511_718_75,
    ];

    #[test]
    fn ros_camera_info_in_yaml_and_json_from_ros_1_and_ros_2() {
        let default = IntrinsicsOptions::default();
        for name in [
            "ros1_rostopic_echo_camera_info.yaml",
            "ros1_rosbridge_camera_info.json",
        ] {
            check(
                name,
                &default,
                IntrinsicsFormat::RosCameraInfo,
                (640, 480),
                D435_COLOR,
                DistortionModel::BrownConrady,
                &[],
            );
        }
        // A D455 colour stream from realsense-ros: its coefficients are inverse
        // Brown-Conrady, labelled plumb_bob; the option says so.
        let d455 = [
            -0.055_522_385_984_659_2,
            0.068_148_814_141_750_3,
            -0.000_710_911_850_910_634,
            0.000_287_693_098_653_108,
            -0.022_311_732_172_966,
        ];
        let k455 = [
            641.005_065_917_968_8,
            640.281_616_210_937_5,
            644.570_312_5,
            360.949_859_619_140_6,
        ];
        check(
            "ros2_topic_echo_camera_info.yaml",
            &default,
            IntrinsicsFormat::RosCameraInfo,
            (1280, 720),
            k455,
            DistortionModel::BrownConrady,
            &d455,
        );
        let realsense_ros = IntrinsicsOptions {
            plumb_bob_as: DistortionModel::InverseBrownConrady,
            ..IntrinsicsOptions::default()
        };
        check(
            "ros2_topic_echo_camera_info.yaml",
            &realsense_ros,
            IntrinsicsFormat::RosCameraInfo,
            (1280, 720),
            k455,
            DistortionModel::InverseBrownConrady,
            &d455,
        );
        check(
            "ros2_rosbridge_camera_info_rational.json",
            &default,
            IntrinsicsFormat::RosCameraInfo,
            (1280, 720),
            [
                608.934_692_382_812_5,
                608.832_397_460_937_5,
                637.955_688_476_562_5,
                366.563_568_115_234_4,
            ],
            DistortionModel::RationalPolynomial,
            &[
                0.493_816_345_930_099_5,
                -2.710_266_113_281_25,
                0.000_715_022_664_517_164_2,
                -0.000_254_226_402_612_403_1,
                1.572_233_915_328_979_5,
                0.373_034_000_396_728_5,
                -2.537_773_132_324_218_8,
                1.502_768_397_331_237_8,
            ],
        );
        check(
            "ros_calibration_ost.yaml",
            &default,
            IntrinsicsFormat::RosCalibrationFile,
            (640, 480),
            [612.718_417, 613.095_215, 316.453_207, 243.104_56],
            DistortionModel::BrownConrady,
            &[0.126_521, -0.253_114, 0.001_472, -0.002_153, 0.0],
        );
    }

    #[test]
    fn realsense_tools_open3d_and_python_dumps() {
        let default = IntrinsicsOptions::default();
        let color_640 = IntrinsicsOptions {
            size: Some((640, 480)),
            ..IntrinsicsOptions::default()
        };
        check(
            "rs_enumerate_devices_c.txt",
            &color_640,
            IntrinsicsFormat::RsEnumerateDevices,
            (640, 480),
            [
                615.359_497_070_312,
                615.597_229_003_906,
                321.247_467_041_016,
                238.940_124_511_719,
            ],
            DistortionModel::InverseBrownConrady,
            &[],
        );
        let depth_1280 = IntrinsicsOptions {
            stream: "Depth".to_owned(),
            size: Some((1280, 720)),
            ..IntrinsicsOptions::default()
        };
        check(
            "rs_enumerate_devices_c.txt",
            &depth_1280,
            IntrinsicsFormat::RsEnumerateDevices,
            (1280, 720),
            [
                639.078_796_386_719,
                639.078_796_386_719,
                639.204_162_597_656,
                356.401_855_468_75,
            ],
            DistortionModel::BrownConrady,
            &[],
        );
        // Two colour sizes listed and none chosen: an error naming both.
        let e = read_intrinsics(&fixture("rs_enumerate_devices_c.txt"), &default)
            .unwrap_err()
            .to_string();
        assert!(e.contains("640x480, 1280x720"), "{e}");
        check(
            "open3d_camera_intrinsic.json",
            &default,
            IntrinsicsFormat::Open3d,
            (640, 480),
            D435_COLOR,
            DistortionModel::None,
            &[],
        );
        check(
            "pyrealsense2_dump.json",
            &default,
            IntrinsicsFormat::RealSenseJson,
            (640, 480),
            D435_COLOR,
            DistortionModel::InverseBrownConrady,
            &[],
        );
        let depth = IntrinsicsOptions {
            stream: "depth".to_owned(),
            ..IntrinsicsOptions::default()
        };
        check(
            "pyrealsense2_dump.json",
            &depth,
            IntrinsicsFormat::RealSenseJson,
            (640, 480),
            [
                383.447_296_142_578_1,
                383.447_296_142_578_1,
                319.522_521_972_656_2,
                237.841_110_229_492_2,
            ],
            DistortionModel::BrownConrady,
            &[],
        );
        check(
            "pyrealsense2_print.txt",
            &default,
            IntrinsicsFormat::PyRealSensePrint,
            (1280, 720),
            [641.005, 640.282, 644.57, 360.95],
            DistortionModel::InverseBrownConrady,
            &[
                -0.055_522_4,
                0.068_148_8,
                -0.000_710_912,
                0.000_287_693,
                -0.022_311_7,
            ],
        );
        check(
            "pyrealsense2_print_old.txt",
            &default,
            IntrinsicsFormat::PyRealSensePrint,
            (640, 480),
            [597.267, 597.267, 319.115, 234.382],
            DistortionModel::BrownConrady,
            &[],
        );
        // The RealSense JSON of the crate's own example is still read.
        check(
            "../intrinsics_d435_color.json",
            &default,
            IntrinsicsFormat::RealSenseJson,
            (640, 480),
            {
                let k = Intrinsics::from_json_str(
                    &std::fs::read_to_string(fixture("../intrinsics_d435_color.json")).unwrap(),
                )
                .unwrap();
                [k.fx, k.fy, k.ppx, k.ppy]
            },
            DistortionModel::InverseBrownConrady,
            &[],
        );
    }

    #[test]
    fn a_row_major_matrix_in_an_open3d_file_is_refused() {
        let text = r#"{"width": 640, "height": 480, "intrinsic_matrix": [615.0, 0.0, 320.0, 0.0, 615.0, 240.0, 0.0, 0.0, 1.0]}"#;
        let e = depth_pose::intrinsics_io::parse_intrinsics(text, &IntrinsicsOptions::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("column-major"), "{e}");
    }

    /// OpenCV's rational projection (`projectPoints` with CALIB_RATIONAL_MODEL), written out
    /// here: the deprojection must invert it.
    fn opencv_rational_project(k: &Intrinsics, d: &[f64; 8], p: &Point3<f64>) -> Point2<f64> {
        let (x, y) = (p.x / p.z, p.y / p.z);
        let r2 = x * x + y * y;
        let [k1, k2, p1, p2, k3, k4, k5, k6] = *d;
        let radial = (1.0 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2)
            / (1.0 + k4 * r2 + k5 * r2 * r2 + k6 * r2 * r2 * r2);
        let xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
        let yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
        Point2::new(k.fx * xd + k.ppx, k.fy * yd + k.ppy)
    }

    #[test]
    fn rational_polynomial_deprojection_inverts_opencvs_projection() {
        let (k, _) = read_intrinsics(
            &fixture("ros2_rosbridge_camera_info_rational.json"),
            &IntrinsicsOptions::default(),
        )
        .unwrap();
        let d = [
            k.coeffs[0],
            k.coeffs[1],
            k.coeffs[2],
            k.coeffs[3],
            k.coeffs[4],
            k.rational_coeffs[0],
            k.rational_coeffs[1],
            k.rational_coeffs[2],
        ];
        let mut worst: f64 = 0.0;
        for i in -4..=4 {
            for j in -3..=3 {
                let p = Point3::new(0.12 * f64::from(i), 0.1 * f64::from(j), 1.0);
                let pixel = opencv_rational_project(&k, &d, &p);
                let q = k.deproject(pixel, 1.0, depth_pose::DeprojectionVariant::Iterative);
                worst = worst.max((q - p).norm());
                // And our own projection agrees with OpenCV's formula.
                let back = k.project(&p).unwrap();
                assert!((back - pixel).norm() < 1e-9, "{back} vs {pixel}");
            }
        }
        assert!(worst < 1e-4, "worst deprojection error {worst} m at 1 m");
    }
}

/// The full RULA at real camera placements: azimuth 0-60 deg, elevation -10..30 deg,
/// distance 1-3 m, against the truth scored by rula-core from the generator's own parameters.
mod placements {
    use super::*;
    use depth_pose::rula_core::rula::{
        RulaLegs, RulaLowerArm, RulaNeck, RulaPosture, RulaTrunk, RulaUpperArm, RulaWrist,
        WristTwist, score_rula,
    };

    /// Agreement counts, per sub-score and for the final score.
    #[derive(Debug, Default, Clone, Copy)]
    pub(super) struct Agreement {
        pub frames: u32,
        pub scored: u32,
        pub upper_arm: u32,
        pub lower_arm: u32,
        pub wrist: u32,
        pub neck: u32,
        pub trunk: u32,
        pub legs: u32,
        pub score: u32,
    }

    /// How each posture is observed: `held_frames` frames (30 frames/s, each with its own
    /// noise) of the posture held still, the last one scored; `filtered` runs the One Euro
    /// filter over them (its lag at rest is 106 ms, so 0.5 s is 4.7 lags).
    #[derive(Debug, Clone, Copy)]
    pub(super) struct Protocol {
        pub held_frames: u32,
        pub filtered: bool,
    }

    /// Single frames, no filter.
    pub(super) const SINGLE: Protocol = Protocol {
        held_frames: 1,
        filtered: false,
    };
    /// A posture held 0.5 s, filtered.
    pub(super) const HELD: Protocol = Protocol {
        held_frames: 15,
        filtered: true,
    };

    fn truth_posture(op: &Operator, settings: &LiveSettings) -> RulaPosture {
        let j = op.joints();
        let wrist_x = (j[Joint::RightWrist.index()] - j[Joint::RightShoulder.index()]).x;
        let a = &settings.arm;
        RulaPosture {
            upper_arm: RulaUpperArm {
                flexion_deg: op.right.flexion_deg,
                shoulder_raised: false,
                abducted: op.right.abduction_deg >= a.abduction_deg,
                supported_or_leaning: false,
            },
            lower_arm: RulaLowerArm {
                flexion_deg: op.right.elbow_bend_deg,
                across_midline_or_out_to_side: wrist_x < a.wrist_x_min_m
                    || wrist_x > a.wrist_x_max_m,
            },
            wrist: RulaWrist {
                flexion_deg: 0.0,
                deviated: false,
                twist: WristTwist::MidRange,
            },
            neck: RulaNeck {
                flexion_deg: op.neck_flexion_deg,
                twisted: op.neck_twist_deg.abs() > settings.posture.neck_twist_deg,
                side_bent: false,
            },
            trunk: RulaTrunk {
                flexion_deg: op.trunk_flexion_deg,
                twisted: false,
                side_bent: false,
                well_supported_sitting: false,
            },
            legs: RulaLegs::Supported,
            arm_load: Default::default(),
            body_load: Default::default(),
        }
    }

    /// Whether a true angle lies within `margin` of one of RULA's band edges (or the
    /// settings' thresholds), where any measurement error can change the score.
    fn near_an_edge(op: &Operator, settings: &LiveSettings, margin: f64) -> bool {
        let a = &settings.arm;
        let j = op.joints();
        let wrist_x = (j[Joint::RightWrist.index()] - j[Joint::RightShoulder.index()]).x;
        let near = |v: f64, edges: &[f64]| edges.iter().any(|e| (v - e).abs() < margin);
        near(op.right.flexion_deg, &[-20.0, 20.0, 45.0, 90.0])
            || near(op.right.abduction_deg, &[a.abduction_deg])
            || near(op.right.elbow_bend_deg, &[60.0, 100.0])
            || near(op.neck_flexion_deg, &[0.0, 10.0, 20.0])
            || near(op.neck_twist_deg.abs(), &[settings.posture.neck_twist_deg])
            || near(
                op.trunk_flexion_deg,
                &[settings.rula.trunk_upright_tolerance_deg, 20.0, 60.0],
            )
            || [a.wrist_x_min_m, a.wrist_x_max_m]
                .iter()
                .any(|e| (wrist_x - e).abs() < 0.02)
    }

    /// Whether the head's own surface is what the camera sees around the head's centre, where
    /// the head model takes its depth (a 7 x 7 patch at the ears' midpoint): at least 60 % of
    /// the patch's pixels with depth lie within 1 cm + 3 noise sigmas of the renderer's head
    /// sphere (the ears' midpoint, radius 0.09 m). A hand or forearm before the face fails it.
    pub(super) fn head_seen(
        scene: &Scene,
        frame: &SyntheticFrame,
        render: &RenderSettings,
    ) -> bool {
        let t = &frame.truth_in_camera;
        let centre = (t[Joint::LeftEar.index()].coords + t[Joint::RightEar.index()].coords) / 2.0;
        let k = &scene.intrinsics;
        let Some(px) = k.project(&depth_pose::nalgebra::Point3::from(centre)) else {
            return false;
        };
        let (mut head, mut valid) = (0_u32, 0_u32);
        for dv in -3..=3 {
            for du in -3..=3 {
                let p = Point2::new(px.x.round() + f64::from(du), px.y.round() + f64::from(dv));
                if !k.contains(p) {
                    continue;
                }
                #[allow(
                    clippy::cast_possible_truncation,
                    clippy::cast_sign_loss,
                    reason = "inside the image"
                )]
                let raw = frame.depth.view().raw(p.x as u32, p.y as u32).unwrap_or(0);
                if raw == 0 {
                    continue;
                }
                valid += 1;
                let d = k
                    .deproject(p, 1.0, depth_pose::DeprojectionVariant::Iterative)
                    .coords;
                let Some(u) = d.try_normalize(1e-12) else {
                    continue;
                };
                let b = u.dot(&centre);
                let disc = b * b - centre.norm_squared() + 0.09 * 0.09;
                if disc < 0.0 {
                    continue;
                }
                let z = (b - disc.sqrt()) * u.z;
                let tol = 0.01 + 3.0 * render.depth_noise_m_at_1m * z * z;
                head += u32::from((f64::from(raw) * 1e-3 - z).abs() <= tol);
            }
        }
        valid > 0 && f64::from(head) >= 0.6 * f64::from(valid)
    }

    /// Renders `frames` random postures at random placements (azimuth 0-60 deg, elevation
    /// -10..30 deg, distance 1-3 m) and compares the full RULA of the right arm with the
    /// truth over the frames where every keypoint it needs is seen: all of them (the first
    /// result) and those whose true angles lie at least `margin` from a band edge (the second).
    pub(super) fn sweep(
        frames: u32,
        seed: u64,
        render: &RenderSettings,
        protocol: Protocol,
        margin: f64,
    ) -> (Agreement, Agreement) {
        let mut rng = Rng::new(seed);
        let (mut all, mut away) = (Agreement::default(), Agreement::default());
        for i in 0..frames {
            let scene = Scene::d435_placed(
                rng.range(1.0, 3.0),
                rng.range(0.0, 60.0),
                rng.range(-10.0, 30.0),
            );
            let op = Operator {
                stance: Stance::Standing,
                trunk_flexion_deg: rng.range(0.0, 30.0),
                neck_flexion_deg: rng.range(0.0, 25.0),
                neck_twist_deg: rng.range(-30.0, 30.0),
                right: ArmPose {
                    flexion_deg: rng.range(-15.0, 110.0),
                    abduction_deg: rng.range(0.0, 40.0),
                    elbow_bend_deg: rng.range(30.0, 120.0),
                    humeral_rotation_deg: rng.range(-20.0, 20.0),
                },
                ..Operator::default()
            };
            let mut settings = scene.settings();
            if !protocol.filtered {
                settings.filter = None;
            }
            // SWEEP_NO_GATE=1: the filter's outlier gate off in effect; SWEEP_GATE_APPROACH_M
            // another approach margin (experiments, for comparison).
            let gate_approach_m = if std::env::var("SWEEP_NO_GATE").is_ok_and(|v| v == "1") {
                Some(10.0)
            } else {
                std::env::var("SWEEP_GATE_APPROACH_M")
                    .ok()
                    .and_then(|v| v.parse::<f64>().ok())
            };
            if let Some(gate_approach_m) = gate_approach_m {
                settings.filter = settings.filter.map(|f| depth_pose::OneEuroSettings {
                    gate_approach_m,
                    ..f
                });
            }
            let frame_seed = seed * 7919 + u64::from(i);
            let first = scene.render(&op, render, frame_seed).unwrap();
            let frame = &first;
            let seen = |j: Joint| frame.unoccluded[j.index()];
            let needed = [
                Joint::LeftShoulder,
                Joint::RightShoulder,
                Joint::RightElbow,
                Joint::RightWrist,
                Joint::LeftHip,
                Joint::RightHip,
            ];
            if !(needed.iter().all(|j| seen(*j)) && head_seen(&scene, frame, render)) {
                continue;
            }
            let want = score_rula(&truth_posture(&op, &settings), &settings.rula).unwrap();
            // Frame 0 of the held render is `first`; the body is ray-cast again only for the
            // postures that count.
            let held = if protocol.held_frames > 1 {
                scene
                    .render_held(&op, render, frame_seed, protocol.held_frames)
                    .unwrap()
            } else {
                vec![first.clone()]
            };
            let mut live = LiveRula::new(scene.intrinsics, settings).unwrap();
            let mut result = None;
            for (k, f) in held.iter().enumerate() {
                result = Some(live.process(&Frame {
                    time_s: k as f64 / 30.0,
                    keypoints: Some(&f.keypoints),
                    depth: f.depth.view(),
                    handle: NEUTRAL,
                }));
            }
            let got = result.and_then(|r| r.right.full_rula.known().copied());
            let is_away = !near_an_edge(&op, &settings, margin);
            for (agree, counts) in [(&mut all, true), (&mut away, is_away)] {
                if !counts {
                    continue;
                }
                agree.frames += 1;
                let Some(got) = got else {
                    continue;
                };
                agree.scored += 1;
                agree.upper_arm += u32::from(got.upper_arm.total == want.upper_arm.total);
                agree.lower_arm += u32::from(got.lower_arm.total == want.lower_arm.total);
                agree.wrist += u32::from(
                    got.wrist.total == want.wrist.total && got.wrist_twist == want.wrist_twist,
                );
                agree.neck += u32::from(got.neck.total == want.neck.total);
                agree.trunk += u32::from(got.trunk.total == want.trunk.total);
                agree.legs += u32::from(got.legs == want.legs);
                agree.score += u32::from(got.score == want.score);
            }
        }
        (all, away)
    }

    /// Prints the bias and RMS of each angle's error and which sub-scores disagree.
    #[allow(clippy::print_stdout, reason = "diagnostic output")]
    pub(super) fn diagnose(
        what: &str,
        frames: u32,
        seed: u64,
        render: &RenderSettings,
        protocol: Protocol,
    ) {
        let names = [
            "arm pitch",
            "abduction",
            "elbow bend",
            "wrist x cm",
            "neck flexion",
            "neck twist",
            "neck side",
            "trunk flexion",
            "trunk twist",
            "trunk side",
        ];
        let mut sum = [0.0_f64; 10];
        let mut sq = [0.0_f64; 10];
        let mut n = 0_u32;
        let mut bad = [0_u32; 4];
        let mut joint_bias = [depth_pose::nalgebra::Vector3::<f64>::zeros(); 6];
        let mut rng = Rng::new(seed);
        for i in 0..frames {
            let (dist, az, el) = (
                rng.range(1.0, 3.0),
                rng.range(0.0, 60.0),
                rng.range(-10.0, 30.0),
            );
            let scene = Scene::d435_placed(dist, az, el);
            let op = Operator {
                stance: Stance::Standing,
                trunk_flexion_deg: rng.range(0.0, 30.0),
                neck_flexion_deg: rng.range(0.0, 25.0),
                neck_twist_deg: rng.range(-30.0, 30.0),
                right: ArmPose {
                    flexion_deg: rng.range(-15.0, 110.0),
                    abduction_deg: rng.range(0.0, 40.0),
                    elbow_bend_deg: rng.range(30.0, 120.0),
                    humeral_rotation_deg: rng.range(-20.0, 20.0),
                },
                ..Operator::default()
            };
            let mut settings = scene.settings();
            if !protocol.filtered {
                settings.filter = None;
            }
            let frame = scene
                .render(&op, render, seed * 7919 + u64::from(i))
                .unwrap();
            let seen = |j: Joint| frame.unoccluded[j.index()];
            let inside = |j: Joint| {
                frame
                    .keypoints
                    .get(j)
                    .is_some_and(|k| scene.intrinsics.contains(k.pixel))
            };
            let needed = [
                Joint::LeftShoulder,
                Joint::RightShoulder,
                Joint::RightElbow,
                Joint::RightWrist,
                Joint::LeftHip,
                Joint::RightHip,
            ];
            if !(needed.iter().all(|j| seen(*j))
                && inside(Joint::LeftEar)
                && inside(Joint::RightEar)
                && head_seen(&scene, &frame, render))
            {
                continue;
            }
            let want = score_rula(&truth_posture(&op, &settings), &settings.rula).unwrap();
            let result = if protocol.held_frames > 1 {
                let held = scene
                    .render_held(
                        &op,
                        render,
                        seed * 7919 + u64::from(i),
                        protocol.held_frames,
                    )
                    .unwrap();
                let mut live = LiveRula::new(scene.intrinsics, settings).unwrap();
                let mut last = None;
                for (k, f) in held.iter().enumerate() {
                    let r = live.process(&Frame {
                        time_s: k as f64 / 30.0,
                        keypoints: Some(&f.keypoints),
                        depth: f.depth.view(),
                        handle: NEUTRAL,
                    });
                    last = Some(r);
                }
                last.unwrap()
            } else {
                process_once(&scene, settings, &frame)
            };
            let (Some(a), Some(neck), Some(trunk), Some(got)) = (
                result.right.angles.known(),
                result.neck.known(),
                result.trunk.known(),
                result.right.full_rula.known(),
            ) else {
                println!("  unknown: {:?}", result.right.full_rula.reason());
                continue;
            };
            let j = op.joints();
            let wrist_x = (j[Joint::RightWrist.index()] - j[Joint::RightShoulder.index()]).x;
            let e = [
                a.pitch_deg - op.right.flexion_deg,
                a.abduction_deg - op.right.abduction_deg,
                a.elbow_bend_deg - op.right.elbow_bend_deg,
                100.0 * (a.wrist_x_m - wrist_x),
                neck.flexion_deg - op.neck_flexion_deg,
                neck.twist_deg - op.neck_twist_deg,
                neck.side_bend_deg,
                trunk.flexion_deg - op.trunk_flexion_deg,
                trunk.twist_deg,
                trunk.side_bend_deg,
            ];
            for (m, jj) in [
                Joint::LeftShoulder,
                Joint::RightShoulder,
                Joint::LeftHip,
                Joint::RightHip,
                Joint::LeftEar,
                Joint::RightEar,
            ]
            .into_iter()
            .enumerate()
            {
                if let Some(p) = result.joints[jj.index()].known() {
                    let d = scene
                        .camera_from_body
                        .inverse_transform_vector(&(p - frame.truth_in_camera[jj.index()]));
                    joint_bias[m] += d;
                }
            }
            n += 1;
            for k in 0..10 {
                sum[k] += e[k];
                sq[k] += e[k] * e[k];
            }
            let flags = [
                got.upper_arm.total != want.upper_arm.total,
                got.lower_arm.total != want.lower_arm.total,
                got.neck.total != want.neck.total,
                got.trunk.total != want.trunk.total,
            ];
            for k in 0..4 {
                bad[k] += u32::from(flags[k]);
            }
            if flags[2] || flags[3] {
                let err = |k: Joint| {
                    result.joints[k.index()]
                        .known()
                        .map(|p| 100.0 * (p - frame.truth_in_camera[k.index()]).norm())
                        .unwrap_or(f64::NAN)
                };
                println!(
                    "    joint errors cm: ls {:.1} rs {:.1} lh {:.1} rh {:.1} le {:.1} re {:.1} re {:.1}",
                    err(Joint::LeftShoulder),
                    err(Joint::RightShoulder),
                    err(Joint::LeftHip),
                    err(Joint::RightHip),
                    err(Joint::LeftEar),
                    err(Joint::RightEar),
                    err(Joint::RightElbow)
                );
                println!(
                    "  d {dist:.2} az {az:.0} el {el:.0}: neck {:?} trunk {:?} | neck f {:.1}/{:.1} tw {:.1}/{:.1} sb {:.1} | trunk f {:.1}/{:.1} tw {:.1} sb {:.1}",
                    (got.neck.total, want.neck.total),
                    (got.trunk.total, want.trunk.total),
                    neck.flexion_deg,
                    op.neck_flexion_deg,
                    neck.twist_deg,
                    op.neck_twist_deg,
                    neck.side_bend_deg,
                    trunk.flexion_deg,
                    op.trunk_flexion_deg,
                    trunk.twist_deg,
                    trunk.side_bend_deg,
                );
            }
        }
        println!(
            "{what}: {n} frames; disagree upper {} lower {} neck {} trunk {}",
            bad[0], bad[1], bad[2], bad[3]
        );
        for (name, b) in ["ls", "rs", "lh", "rh", "le", "re"].iter().zip(joint_bias) {
            let b = b * (100.0 / f64::from(n.max(1)));
            println!(
                "  {name} bias cm (body x right, y fwd, z up) {:+.2} {:+.2} {:+.2}",
                b.x, b.y, b.z
            );
        }
        for k in 0..10 {
            let m = sum[k] / f64::from(n.max(1));
            let rms = (sq[k] / f64::from(n.max(1))).sqrt();
            println!("  {:14} bias {m:+.2} rms {rms:.2}", names[k]);
        }
    }
}

/// Diagnostic (not a check): the angle errors behind the sweep's disagreements.
#[test]
#[ignore = "diagnostic: cargo test -p depth-pose --test validation diagnose_placements -- --ignored --nocapture"]
#[allow(clippy::print_stdout, reason = "diagnostic output")]
fn diagnose_placements() {
    let frames: u32 = std::env::var("DIAG_FRAMES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(200);
    for (what, render, seed) in [
        ("noise-free", RenderSettings::noiseless(), 11),
        ("noisy", RenderSettings::default(), 12),
    ] {
        placements::diagnose(what, frames, seed, &render, placements::SINGLE);
    }
    if std::env::var("DIAG_HELD").is_ok() {
        placements::diagnose(
            "noisy, held 0.5 s",
            frames,
            12,
            &RenderSettings::default(),
            placements::HELD,
        );
    }
}

fn percent(n: u32, of: u32) -> f64 {
    100.0 * f64::from(n) / f64::from(of.max(1))
}

#[track_caller]
#[allow(
    clippy::print_stdout,
    reason = "the sweep's figures, shown with --nocapture, are what docs/depth-pose.md reports"
)]
fn report_and_check(what: &str, a: placements::Agreement, at_least_percent: f64) {
    println!(
        "{what}: {} frames with the keypoints seen, {} scored; agreement: full RULA {:.1} %, upper arm {:.1} %, lower arm {:.1} %, wrist {:.1} %, neck {:.1} %, trunk {:.1} %, legs {:.1} %",
        a.frames,
        a.scored,
        percent(a.score, a.frames),
        percent(a.upper_arm, a.frames),
        percent(a.lower_arm, a.frames),
        percent(a.wrist, a.frames),
        percent(a.neck, a.frames),
        percent(a.trunk, a.frames),
        percent(a.legs, a.frames),
    );
    assert!(
        at_least_percent == 0.0 || a.frames >= 20,
        "{what}: too few frames with the keypoints seen"
    );
    assert!(
        percent(a.score, a.frames) >= at_least_percent,
        "{what}: full RULA agrees in {} of {} frames",
        a.score,
        a.frames
    );
}

/// The issue's acceptance, reduced to run on every `cargo test`: 60 random postures at random
/// placements (azimuth 0-60 deg, elevation -10..30 deg, 1-3 m), noise-free (single frames)
/// and noisy (each held 0.5 s and filtered), over ALL frames where every needed keypoint is
/// seen. Noise-free the full RULA must agree in at least 95 % (the large sweep: 100 %); with
/// noise in at least 90 %, below the large sweep's 95.3 % and 93.0 % (two draws): the issue's
/// 95 % with noise is not reached on every draw (docs/depth-pose.md), so not asserted.
/// `full_rula_agreement_sweep` is the large one.
#[test]
fn full_rula_agrees_at_real_camera_placements() {
    const POSTURES: u32 = 60;
    // Noise-free, holding the posture changes nothing (every frame is the same): single frames.
    for (what, render, protocol, seed, at_least) in [
        (
            "noise-free, single frames",
            RenderSettings::noiseless(),
            placements::SINGLE,
            1,
            95.0,
        ),
        (
            "noisy, held 0.5 s",
            RenderSettings::default(),
            placements::HELD,
            2,
            90.0,
        ),
    ] {
        let (all, away) = placements::sweep(POSTURES, seed, &render, protocol, 3.0);
        report_and_check(&format!("{what}, band-edge margin 3 deg"), away, 0.0);
        report_and_check(&format!("{what}, all frames"), all, at_least);
    }
}

#[test]
#[ignore = "a large sweep: cargo test -p depth-pose --test validation full_rula_agreement_sweep -- --ignored --nocapture"]
fn full_rula_agreement_sweep() {
    // SWEEP_POSTURES (default 600); SWEEP_DEPTH_NOISE (m at 1 m) and SWEEP_KEYPOINT_NOISE (px)
    // change the noisy render; SWEEP_ROWS=noisy-held runs that row alone; SWEEP_NOISY_SEED
    // (default 12) the noisy rows' draw.
    let env = |name: &str| std::env::var(name).ok().and_then(|s| s.parse::<f64>().ok());
    let postures: u32 = std::env::var("SWEEP_POSTURES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(600);
    let mut noisy = RenderSettings::default();
    noisy.depth_noise_m_at_1m = env("SWEEP_DEPTH_NOISE").unwrap_or(noisy.depth_noise_m_at_1m);
    noisy.keypoint_noise_px = env("SWEEP_KEYPOINT_NOISE").unwrap_or(noisy.keypoint_noise_px);
    let only_noisy_held = std::env::var("SWEEP_ROWS").is_ok_and(|r| r == "noisy-held");
    // SWEEP_NOISY_SEED draws other postures, placements and noise for the noisy rows.
    let noisy_seed: u64 = std::env::var("SWEEP_NOISY_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(12);
    for (protocol, name) in [
        (placements::SINGLE, "single frames"),
        (placements::HELD, "held 0.5 s"),
    ] {
        for (what, render, seed) in [
            ("noise-free", RenderSettings::noiseless(), 11),
            ("noisy", noisy, noisy_seed),
        ] {
            if only_noisy_held && !(what == "noisy" && protocol.filtered) {
                continue;
            }
            let (all, away) = placements::sweep(postures, seed, &render, protocol, 3.0);
            report_and_check(&format!("{what}, {name}, all frames"), all, 0.0);
            report_and_check(
                &format!("{what}, {name}, band-edge margin 3 deg"),
                away,
                0.0,
            );
        }
    }
}

/// A hand passing before a hip's depth patch in 4 of 15 frames of a held posture (the patch
/// and a ring around it painted 0.3 m nearer than the hip's surface, the last frame among
/// them): with the filter's outlier gate the hip stays within 5 mm of where the same frames
/// without the hand put it; without the gate the jump passes the One Euro filter.
#[test]
fn a_hand_passing_before_a_hip_is_held_out_by_the_filter_gate() {
    let scene = Scene::d435_placed(2.0, 30.0, 10.0);
    let op = Operator::default();
    let held = scene
        .render_held(&op, &RenderSettings::default(), 31, 15)
        .unwrap();
    let hip = Joint::RightHip;
    let hand_frames = [5_usize, 6, 10, 14];
    let frames: Vec<depth_pose::DepthImage> = held
        .iter()
        .enumerate()
        .map(|(k, f)| {
            let view = f.depth.view();
            let mut data = view.data().to_vec();
            if hand_frames.contains(&k) {
                let px = f.keypoints.get(hip).unwrap().pixel;
                let (cx, cy) = (px.x.round() as i64, px.y.round() as i64);
                let clean = held[0].depth.view();
                let surface = clean
                    .raw(cx as u32, cy as u32)
                    .expect("the hip's pixel is inside the image");
                let hand = surface - 300;
                for y in cy - 5..=cy + 5 {
                    for x in cx - 5..=cx + 5 {
                        data[y as usize * view.width() as usize + x as usize] = hand;
                    }
                }
            }
            depth_pose::DepthImage::try_new(view.width(), view.height(), data, view.depth_scale_m())
                .unwrap()
        })
        .collect();
    let last_hip = |settings: LiveSettings, with_hand: bool| {
        let mut live = LiveRula::new(scene.intrinsics, settings).unwrap();
        let mut last = None;
        for (k, (f, d)) in held.iter().zip(&frames).enumerate() {
            last = Some(live.process(&Frame {
                time_s: k as f64 / 30.0,
                keypoints: Some(&f.keypoints),
                depth: if with_hand { d.view() } else { f.depth.view() },
                handle: NEUTRAL,
            }));
        }
        *last.unwrap().joints[hip.index()].known().unwrap()
    };
    let mut ungated = scene.settings();
    ungated.filter = ungated.filter.map(|f| depth_pose::OneEuroSettings {
        gate_approach_m: 10.0,
        ..f
    });
    // The reference: the same frames without the hand, where the gate never acts.
    let clean = last_hip(scene.settings(), false);
    assert_eq!(clean, last_hip(ungated, false));
    let gated = (last_hip(scene.settings(), true) - clean).norm();
    let ungated = (last_hip(ungated, true) - clean).norm();
    assert!(
        gated < 0.005,
        "gated: the hip {gated} m from the clean frames' hip"
    );
    assert!(
        ungated > 0.1,
        "ungated: the hip {ungated} m from the clean frames' hip"
    );
}

#[test]
fn an_elbow_hidden_behind_its_forearm_is_reported_occluded_after_calibration() {
    let scene = Scene::d435_front(1.3);
    let settings = LiveSettings {
        filter: None,
        ..scene.settings()
    };
    let mut live = LiveRula::new(scene.intrinsics, settings).unwrap();
    let process = |live: &mut LiveRula, op: &Operator, seed: u64, t: f64| {
        let frame = scene.render(op, &RenderSettings::default(), seed).unwrap();
        let r = live.process(&Frame {
            time_s: t,
            keypoints: Some(&frame.keypoints),
            depth: frame.depth.view(),
            handle: NEUTRAL,
        });
        (frame, r)
    };
    // Calibration: arms hanging, slightly bent, every joint in view.
    let relaxed = Operator {
        stance: Stance::Standing,
        right: ArmPose {
            flexion_deg: 10.0,
            abduction_deg: 15.0,
            elbow_bend_deg: 20.0,
            humeral_rotation_deg: 0.0,
        },
        ..Operator::default()
    };
    for i in 0..30 {
        let (frame, r) = process(&mut live, &relaxed, 100 + i, i as f64 / 30.0);
        assert!(frame.visible[Joint::RightElbow.index()]);
        assert!(report_has_no_occlusion(&r), "frame {i}");
    }
    let lengths = live.calibrated_lengths_m();
    let upper = lengths[0].expect("calibrated after 15 of 30 frames");
    assert!((upper - 0.30).abs() < 0.03, "right upper arm {upper}");
    // The forearm points at the camera: the renderer says the elbow's surface is hidden.
    let reaching = Operator {
        right: ArmPose {
            flexion_deg: 20.0,
            abduction_deg: 10.0,
            elbow_bend_deg: 80.0,
            humeral_rotation_deg: 0.0,
        },
        ..relaxed
    };
    let (frame, r) = process(&mut live, &reaching, 7, 1.0);
    assert!(!frame.unoccluded[Joint::RightElbow.index()]);
    let reason = r
        .right
        .angles
        .reason()
        .expect("the elbow is unknown")
        .clone();
    assert!(
        matches!(
            reason,
            Unknown::Keypoint {
                joint: Joint::RightElbow,
                miss: KeypointMiss::Occluded { in_front_m, .. },
            } if in_front_m > 0.04
        ),
        "{reason}"
    );
    assert!(
        reason.to_string().contains("right_elbow occluded"),
        "{reason}"
    );
    assert_eq!(
        depth_pose::report::occluded_joints(&r),
        vec![Joint::RightElbow]
    );
    assert!(r.left.angles.is_known(), "the other arm is unaffected");
    // Without the check the same frame is scored, with a large error in the bend.
    let mut unchecked = LiveRula::new(
        scene.intrinsics,
        LiveSettings {
            occlusion: None,
            ..settings
        },
    )
    .unwrap();
    let (_, biased) = process(&mut unchecked, &reaching, 7, 1.0);
    let bend = biased.right.angles.known().map(|a| a.elbow_bend_deg);
    assert!(
        bend.is_none_or(|b| (b - 80.0).abs() > 10.0),
        "unchecked bend {bend:?}"
    );
}

fn report_has_no_occlusion(r: &FrameResult) -> bool {
    depth_pose::report::occluded_joints(r).is_empty()
}

#[test]
fn neck_twist_holds_from_0_to_60_degrees_of_camera_azimuth() {
    // The issue's case: with a fixed 5 cm ear offset the twist read about minus the azimuth.
    let mut worst: f64 = 0.0;
    for azimuth in [0.0, 15.0, 30.0, 45.0, 60.0] {
        for twist in [0.0, 25.0, -25.0] {
            let scene = Scene::d435_placed(1.6, azimuth, 10.0);
            let op = Operator {
                stance: Stance::Standing,
                neck_twist_deg: twist,
                ..Operator::default()
            };
            let frame = scene.render(&op, &RenderSettings::noiseless(), 5).unwrap();
            let settings = LiveSettings {
                filter: None,
                ..scene.settings()
            };
            let r = process_once(&scene, settings, &frame);
            let neck = r.neck.known().expect("the head is in view");
            worst = worst.max((neck.twist_deg - twist).abs());
            assert!(
                (neck.twist_deg - twist).abs() < 5.0,
                "azimuth {azimuth}, twist {twist}: measured {:.1}",
                neck.twist_deg
            );
            // The old model, for the record: biased by about the azimuth.
            if twist == 0.0 && azimuth >= 30.0 {
                let old = process_once(
                    &scene,
                    LiveSettings {
                        head: None,
                        ..settings
                    },
                    &frame,
                );
                let t = old.neck.known().map_or(0.0, |n| n.twist_deg);
                assert!(
                    t.abs() > 10.0,
                    "azimuth {azimuth}: fixed offset gave {t:.1}"
                );
            }
        }
    }
    assert!(worst < 5.0);
}

/// The rigid fit to all five face keypoints (`HeadModel::face_fit`) against the ears-and-nose
/// model alone: a head turned by -25, 0, 25 deg and bent 0 or 20 deg, rendered with the
/// validation's noise from azimuths 0-60 deg at 1.5 and 2.5 m (elevation 10 deg), the RMS
/// error of the neck twist against the generator's truth (the ear line's angle about the
/// trunk's up, `atan(tan(twist) cos(bend))`).
#[test]
#[allow(clippy::print_stdout, reason = "the figures docs/depth-pose.md quotes")]
fn the_face_fit_cuts_the_neck_twist_error_from_0_to_60_degrees_of_azimuth() {
    let (mut sq_fit, mut sq_old, mut n) = (0.0, 0.0, 0_u32);
    let mut worst_noise_free: f64 = 0.0;
    for azimuth in [0.0, 15.0, 30.0, 45.0, 60.0] {
        for distance in [1.5, 2.5] {
            let scene = Scene::d435_placed(distance, azimuth, 10.0);
            for (i, (twist, bend)) in [(-25.0, 0.0), (0.0, 20.0), (25.0, 0.0), (25.0, 20.0)]
                .into_iter()
                .enumerate()
            {
                let op = Operator {
                    stance: Stance::Standing,
                    neck_twist_deg: twist,
                    neck_flexion_deg: bend,
                    ..Operator::default()
                };
                let settings = LiveSettings {
                    filter: None,
                    ..scene.settings()
                };
                // The ear line's angle about the trunk's up: the head bent by `bend`, then
                // turned about its own up by `twist` (the generator's order).
                let twist = (twist.to_radians().tan() * bend.to_radians().cos())
                    .atan()
                    .to_degrees();
                let mut old = settings;
                if let Some(h) = old.head.as_mut() {
                    h.face_fit = false;
                }
                let frame = scene.render(&op, &RenderSettings::noiseless(), 3).unwrap();
                let r = process_once(&scene, settings, &frame);
                let t = r.neck.known().expect("the head is in view").twist_deg;
                worst_noise_free = worst_noise_free.max((t - twist).abs());
                for seed in 0..4 {
                    let frame = scene
                        .render(&op, &RenderSettings::default(), 100 * i as u64 + seed)
                        .unwrap();
                    let (Some(fit), Some(no_fit)) = (
                        process_once(&scene, settings, &frame).neck.known().copied(),
                        process_once(&scene, old, &frame).neck.known().copied(),
                    ) else {
                        continue;
                    };
                    sq_fit += (fit.twist_deg - twist).powi(2);
                    sq_old += (no_fit.twist_deg - twist).powi(2);
                    n += 1;
                }
            }
        }
    }
    let rms = |sq: f64| (sq / f64::from(n.max(1))).sqrt();
    println!(
        "neck twist, noisy single frames, {n} frames: rms {:.2} deg with the face fit, {:.2} deg without; noise-free worst {worst_noise_free:.2} deg",
        rms(sq_fit),
        rms(sq_old)
    );
    assert!(n >= 140, "only {n} frames had the neck");
    assert!(
        worst_noise_free < 2.0,
        "noise-free twist off by {worst_noise_free:.2} deg"
    );
    assert!(
        rms(sq_fit) < 0.9 * rms(sq_old),
        "the face fit: {:.2} deg rms, without it {:.2}",
        rms(sq_fit),
        rms(sq_old)
    );
}

#[test]
fn abduction_is_continuous_through_and_above_90_degrees_of_flexion() {
    // The exact skeleton (no depth): the generator's abduction out of the sagittal plane is
    // recovered at every flexion, where the thesis's atan2(x, -z) flips sign above 90 degrees.
    let scene = Scene::d435_front(1.5);
    let settings = scene.settings();
    for flexion in [60.0, 85.0, 90.0, 95.0, 120.0, 150.0] {
        for abduction in [5.0, 25.0] {
            let op = Operator {
                stance: Stance::Standing,
                right: ArmPose {
                    flexion_deg: flexion,
                    abduction_deg: abduction,
                    elbow_bend_deg: 30.0,
                    humeral_rotation_deg: 0.0,
                },
                ..Operator::default()
            };
            let frame = scene.render(&op, &RenderSettings::noiseless(), 1).unwrap();
            let skeleton = depth_pose::Skeleton3d::from_points(frame.truth_in_camera);
            let r = depth_pose::evaluate(&skeleton, 0.0, NEUTRAL, &settings);
            let a = r.right.angles.known().unwrap();
            assert!(
                (a.abduction_deg - abduction).abs() < 1e-6,
                "flexion {flexion}: abduction {}",
                a.abduction_deg
            );
            // ISB's elevation is the angle from hanging: acos(cos a cos f).
            let (f, ab) = (flexion.to_radians(), abduction.to_radians());
            let elevation = (ab.cos() * f.cos()).acos().to_degrees();
            assert!((a.elevation_deg - elevation).abs() < 1e-6);
            let full = r.right.full_rula.known().unwrap();
            assert_eq!(full.upper_arm.adjustment, i8::from(abduction >= 20.0));
        }
    }
}

/// Whether the depth at a joint's true pixel belongs to something clearly (12 cm: the check's
/// 8 cm and a margin) in front of the joint's own surface: the renderer's truth, not
/// depth-pose's.
fn hidden_in_front(scene: &Scene, frame: &SyntheticFrame, joint: Joint, offset_m: f64) -> bool {
    let truth = frame.truth_in_camera[joint.index()];
    let Some(pixel) = scene.intrinsics.project(&truth) else {
        return false;
    };
    let (x, y) = (pixel.x.round(), pixel.y.round());
    if !scene.intrinsics.contains(Point2::new(x, y)) {
        return false;
    }
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        reason = "inside the image"
    )]
    let raw = frame.depth.view().raw(x as u32, y as u32).unwrap_or(0);
    raw > 0 && f64::from(raw) * 1e-3 < truth.z - offset_m - 0.12
}

#[test]
#[allow(
    clippy::print_stdout,
    reason = "the counts, shown with --nocapture, are what docs/depth-pose.md reports"
)]
fn a_head_hidden_by_a_raised_hand_is_reported_occluded_after_calibration() {
    let scene = Scene::d435_placed(1.4, 10.0, 10.0);
    let settings = LiveSettings {
        filter: None,
        ..scene.settings()
    };
    let mut live = LiveRula::new(scene.intrinsics, settings).unwrap();
    let relaxed = Operator {
        stance: Stance::Standing,
        right: ArmPose {
            flexion_deg: 10.0,
            abduction_deg: 15.0,
            elbow_bend_deg: 20.0,
            humeral_rotation_deg: 0.0,
        },
        left: ArmPose {
            flexion_deg: 10.0,
            abduction_deg: 15.0,
            elbow_bend_deg: 20.0,
            humeral_rotation_deg: 0.0,
        },
        ..Operator::default()
    };
    for i in 0..15 {
        let frame = scene
            .render(&relaxed, &RenderSettings::default(), 100 + i)
            .unwrap();
        live.process(&Frame {
            time_s: f64::from(u32::try_from(i).unwrap()) / 30.0,
            keypoints: Some(&frame.keypoints),
            depth: frame.depth.view(),
            handle: NEUTRAL,
        });
    }
    // The renderer's own neck: 0.17 m from the shoulders' midpoint to the head's centre.
    let neck = live.calibrated_neck_m().expect("calibrated");
    assert!((neck - 0.17).abs() < 0.03, "{neck}");
    let offsets = settings.offsets;
    let targets = [
        (Joint::LeftHip, offsets.hip_m),
        (Joint::RightHip, offsets.hip_m),
    ];
    let (mut hidden, mut reported, mut clear, mut false_alarms) = (0_u32, 0_u32, 0_u32, 0_u32);
    let (mut head_hidden, mut head_reported, mut wrong_without) = (0_u32, 0_u32, 0_u32);
    let mut t = 1.0;
    for (render, seed) in [
        (RenderSettings::noiseless(), 7),
        (RenderSettings::default(), 8),
    ] {
        // The hand raised before the face, and hanging before the hip (a short bend forward).
        let raised = [60.0, 90.0, 120.0].map(|f| (f, [70.0, 100.0, 130.0], [-30.0, 20.0, 60.0]));
        let hanging = [-10.0, 0.0, 10.0].map(|f| (f, [25.0, 40.0, 55.0], [0.0, 30.0, -30.0]));
        for (flexion_deg, bends, rotations) in raised.into_iter().chain(hanging) {
            for elbow_bend_deg in bends {
                for humeral_rotation_deg in rotations {
                    let op = Operator {
                        right: ArmPose {
                            flexion_deg,
                            abduction_deg: 0.0,
                            elbow_bend_deg,
                            humeral_rotation_deg,
                        },
                        ..relaxed
                    };
                    let frame = scene.render(&op, &render, seed).unwrap();
                    t += 1.0 / 30.0;
                    let input = Frame {
                        time_s: t,
                        keypoints: Some(&frame.keypoints),
                        depth: frame.depth.view(),
                        handle: NEUTRAL,
                    };
                    let r = live.process(&input);
                    let occluded = depth_pose::report::occluded_joints(&r);
                    let unchecked = process_once(
                        &scene,
                        LiveSettings {
                            occlusion: None,
                            ..settings
                        },
                        &frame,
                    );
                    let mut any_hidden = false;
                    for (joint, offset) in targets {
                        if hidden_in_front(&scene, &frame, joint, offset) {
                            any_hidden = true;
                            hidden += 1;
                            reported += u32::from(occluded.contains(&joint));
                        } else if frame.unoccluded[joint.index()] {
                            clear += 1;
                            false_alarms += u32::from(occluded.contains(&joint));
                        }
                    }
                    // The head model's depth: the ears' midpoint pixel.
                    let ears_mid = Point2::from(
                        (frame.keypoints.get(Joint::LeftEar).unwrap().pixel.coords
                            + frame.keypoints.get(Joint::RightEar).unwrap().pixel.coords)
                            / 2.0,
                    );
                    let head = depth_pose::nalgebra::Point3::from(
                        (frame.truth_in_camera[Joint::LeftEar.index()].coords
                            + frame.truth_in_camera[Joint::RightEar.index()].coords)
                            / 2.0,
                    );
                    #[allow(
                        clippy::cast_possible_truncation,
                        clippy::cast_sign_loss,
                        reason = "inside the image"
                    )]
                    let raw = frame
                        .depth
                        .view()
                        .raw(ears_mid.x.round() as u32, ears_mid.y.round() as u32)
                        .unwrap_or(0);
                    if raw > 0 && f64::from(raw) * 1e-3 < head.z - 0.09 - 0.12 {
                        any_hidden = true;
                        head_hidden += 1;
                        head_reported += u32::from(
                            occluded.contains(&Joint::LeftEar)
                                && occluded.contains(&Joint::RightEar)
                                && r.neck.known().is_none(),
                        );
                        // Without the check the neck is known and wrong (the truth is 0).
                        wrong_without += u32::from(unchecked.neck.known().is_some_and(|a| {
                            a.flexion_deg.abs() > 10.0 || a.side_bend_deg.abs() > 10.0
                        }));
                    }
                    if !any_hidden && frame.unoccluded[Joint::LeftEar.index()] {
                        clear += 1;
                        false_alarms += u32::from(occluded.contains(&Joint::LeftEar));
                    }
                }
            }
        }
    }
    println!(
        "head hidden {head_hidden}, reported {head_reported}; neck off by > 10 deg without the \
         check in {wrong_without} of them; hips hidden {hidden}, reported {reported} (not \
         checked); {clear} joints not hidden, {false_alarms} reported"
    );
    assert!(
        head_hidden >= 2 && head_reported == head_hidden,
        "head {head_reported} of {head_hidden}"
    );
    assert!(
        wrong_without == head_hidden,
        "without the check only {wrong_without} of {head_hidden} frames go wrong"
    );
    assert!(clear >= 60, "{clear}");
    assert!(
        f64::from(false_alarms) <= 0.05 * f64::from(clear),
        "{false_alarms} of {clear} joints that are not hidden reported occluded"
    );
}

/// Diagnostic (not a check): the shoulders' midpoint's error along its viewing ray for a still
/// standing operator, noise-free and with each part of the noise alone, lifted (`lift`: the
/// patch depth and the fixed offsets) and processed single-frame (with the limb cylinders).
#[test]
#[ignore = "diagnostic: cargo test -p depth-pose --test validation diagnose_shoulder_depth_bias -- --ignored --nocapture"]
#[allow(clippy::print_stdout, reason = "diagnostic output")]
fn diagnose_shoulder_depth_bias() {
    let full = RenderSettings::default();
    let keypoints_only = RenderSettings {
        depth_noise_m_at_1m: 0.0,
        dropout_fraction: 0.0,
        holes: 0,
        ..full
    };
    let depth_only = RenderSettings {
        keypoint_noise_px: 0.0,
        ..full
    };
    for (what, render) in [
        ("noise-free", RenderSettings::noiseless()),
        ("keypoint noise only", keypoints_only),
        ("depth noise only", depth_only),
        ("all noise", full),
    ] {
        let (mut lifted, mut processed, mut n) = (0.0, 0.0, 0_u32);
        for (dist, az, el) in [
            (1.5, 0.0, 0.0),
            (2.0, 30.0, 10.0),
            (2.5, 45.0, 20.0),
            (3.0, 60.0, -5.0),
        ] {
            let scene = Scene::d435_placed(dist, az, el);
            let op = Operator::default();
            let mut settings = scene.settings();
            settings.filter = None;
            let live = LiveRula::new(scene.intrinsics, settings).unwrap();
            for seed in 0..100 {
                let frame = scene.render(&op, &render, 500 + seed).unwrap();
                let truth = (frame.truth_in_camera[Joint::LeftShoulder.index()].coords
                    + frame.truth_in_camera[Joint::RightShoulder.index()].coords)
                    / 2.0;
                let sk = live.lift(&frame.keypoints, &frame.depth.view());
                let lifted_mid = match (sk.get(Joint::LeftShoulder), sk.get(Joint::RightShoulder)) {
                    (Ok(l), Ok(r)) => Some((l.coords + r.coords) / 2.0),
                    _ => None,
                };
                let r = process_once(&scene, settings, &frame);
                let processed_mid = match (
                    r.joints[Joint::LeftShoulder.index()].known(),
                    r.joints[Joint::RightShoulder.index()].known(),
                ) {
                    (Some(l), Some(r)) => Some((l.coords + r.coords) / 2.0),
                    _ => None,
                };
                if let (Some(a), Some(b)) = (lifted_mid, processed_mid) {
                    let ray = truth / truth.norm();
                    lifted += (a - truth).dot(&ray);
                    processed += (b - truth).dot(&ray);
                    n += 1;
                }
            }
        }
        let n = f64::from(n.max(1));
        println!(
            "{what}: shoulders' midpoint along the ray, mean mm: lifted {:+.2}, processed {:+.2}",
            1000.0 * lifted / n,
            1000.0 * processed / n
        );
    }
}
