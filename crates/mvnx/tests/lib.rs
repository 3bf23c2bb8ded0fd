//! Integration tests of the mvnx crate, public API only.
#![allow(
    clippy::unwrap_used,
    reason = "test helpers outside #[test] functions panic on failure by design"
)]

use std::io::Write as _;

use mvnx::rula_core::reba::profile::{MeasuredArm, MeasuredPosture, TaskInputs};
use mvnx::rula_core::reba::{RebaRisk, WorseSide};
use mvnx::synthetic::{self, SyntheticPose};
use mvnx::{
    AnteroposteriorAxis, Channel, ChannelSet, Configuration, Frame, FrameKind, FrameScorer,
    Handedness, Header, LegsSource, MvnxError, OptimalRule, OptimalSearch, OptimalSettings, Reader,
    ReaderSettings, ScoringSettings, Writer, WriterSettings,
};
use nalgebra::Point3;

fn header(configuration: Configuration) -> Header {
    synthetic::header(configuration, 60.0, 4)
}

/// A recording: the three special frames, then `poses` as normal frames.
fn recording(header: &Header, poses: &[SyntheticPose], settings: WriterSettings) -> Vec<u8> {
    let mut writer = Writer::new(Vec::new(), header, settings).unwrap();
    for kind in [FrameKind::Identity, FrameKind::TPose, FrameKind::TPoseIsb] {
        writer
            .write_frame(&synthetic::special_frame(header, kind))
            .unwrap();
    }
    for (i, pose) in poses.iter().enumerate() {
        let index = i as u64;
        let frame = synthetic::frame(header, pose, index, (index as f64) * 1000.0 / 60.0);
        writer.write_frame(&frame).unwrap();
    }
    writer.finish().unwrap()
}

fn read_all(bytes: Vec<u8>) -> (Header, Vec<Result<Frame, MvnxError>>) {
    let reader = Reader::from_read(std::io::Cursor::new(bytes)).unwrap();
    let header = reader.header().clone();
    (header, reader.frames().collect())
}

fn varied_pose(i: usize) -> SyntheticPose {
    let t = i as f64 * 0.37;
    let mut pose = SyntheticPose::default();
    pose.measured.trunk_flexion_deg = 25.0 * t.sin().abs();
    pose.measured.neck_flexion_deg = 15.0 * (1.3 * t).cos();
    pose.measured.right_arm.shoulder_flexion_deg = 60.0 * (0.7 * t).sin();
    pose.measured.left_knee_flexion_deg = 35.0 * (0.2 * t).sin().abs();
    pose.heading_deg = 10.0 * t;
    pose.pelvis_m = Point3::new(0.1 * t, -0.05 * t, 0.95);
    pose
}

#[test]
fn write_then_read_gives_identical_header_and_frames() {
    let h = header(Configuration::FullBody);
    let poses: Vec<_> = (0..40).map(varied_pose).collect();
    let bytes = recording(&h, &poses, WriterSettings::default());
    let (read_header, frames) = read_all(bytes.clone());
    // The security code comes after the frames: the header read up front lacks it.
    assert_eq!(
        read_header,
        Header {
            security_code: None,
            ..h.clone()
        }
    );
    let mut all = Reader::from_read(std::io::Cursor::new(bytes))
        .unwrap()
        .frames();
    for frame in all.by_ref() {
        frame.unwrap();
    }
    assert_eq!(all.header(), &h);
    assert_eq!(frames.len(), 43);
    let frames: Vec<Frame> = frames.into_iter().map(Result::unwrap).collect();
    assert_eq!(frames[0].kind, FrameKind::Identity);
    assert_eq!(frames[1].kind, FrameKind::TPose);
    assert_eq!(frames[2].kind, FrameKind::TPoseIsb);
    assert_eq!(frames[0].index, None);
    for (i, pose) in poses.iter().enumerate() {
        let expected = synthetic::frame(&h, pose, i as u64, (i as f64) * 1000.0 / 60.0);
        let got = &frames[i + 3];
        assert_eq!(got.kind, FrameKind::Normal);
        assert_eq!(got.index, Some(i as i64));
        assert_eq!(got.ordinal, i as u64 + 3);
        assert_eq!(got.time_ms.to_bits(), expected.time_ms.to_bits());
        for channel in Channel::ALL {
            let (a, b) = (expected.channel(channel), got.channel(channel));
            assert_eq!(a.is_some(), b.is_some(), "{channel:?}");
            if let (Some(a), Some(b)) = (a, b) {
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(a), bits(b), "{channel:?} of frame {i}");
            }
        }
    }
}

#[test]
fn gzip_files_are_read_transparently_and_match_plain_ones() {
    let h = header(Configuration::UpperBody);
    let poses: Vec<_> = (0..10).map(varied_pose).collect();
    let plain = recording(&h, &poses, WriterSettings { decimals: Some(6) });
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    gz.write_all(&plain).unwrap();
    let compressed = gz.finish().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("take.mvnx.gz");
    std::fs::write(&path, &compressed).unwrap();
    let from_file: Vec<Frame> = Reader::open(&path)
        .unwrap()
        .frames()
        .map(Result::unwrap)
        .collect();
    let (_, from_plain) = read_all(plain);
    let from_plain: Vec<Frame> = from_plain.into_iter().map(Result::unwrap).collect();
    assert_eq!(from_file, from_plain);
    // Six decimals: every value within half a unit of the last digit.
    let expected = synthetic::frame(&h, &poses[3], 3, 50.0);
    let got = from_file[6].channel(Channel::Position).unwrap();
    for (a, b) in expected.channel(Channel::Position).unwrap().iter().zip(got) {
        assert!((a - b).abs() <= 5e-7 + 1e-12, "{a} vs {b}");
    }
}

#[test]
fn a_truncated_file_yields_the_frames_so_far_then_an_error_with_its_place() {
    let h = header(Configuration::FullBody);
    let poses: Vec<_> = (0..20).map(varied_pose).collect();
    let bytes = recording(&h, &poses, WriterSettings { decimals: Some(6) });
    // Cut in the middle of the 11th normal frame's text.
    let text = String::from_utf8(bytes.clone()).unwrap();
    let start = frame_start(&text, 10);
    let cut = start + 2000;
    let (_, frames) = read_all(bytes[..cut].to_vec());
    let ok = frames.iter().take_while(|f| f.is_ok()).count();
    assert_eq!(ok, 3 + 10);
    assert_eq!(frames.len(), ok + 1, "one error, then the iterator ends");
    let error = frames.last().unwrap().as_ref().unwrap_err();
    match error {
        MvnxError::Truncated { location, element } => {
            assert!(
                location.offset as usize <= cut && location.offset > 0,
                "{location}"
            );
            assert!(location.line > 100, "{location}");
            assert!(!element.is_empty());
        }
        other => panic!("expected truncation, got {other}"),
    }
    // The message names the line, the byte offset and the element.
    let message = error.to_string();
    assert!(
        message.contains("line ") && message.contains("byte "),
        "{message}"
    );
}

/// The byte position of the `<frame>` start tag with `index`.
fn frame_start(text: &str, index: usize) -> usize {
    let attribute = format!(" index=\"{index}\"");
    text.match_indices("<frame ")
        .map(|(at, _)| at)
        .find(|&at| {
            let end = at + text[at..].find('>').unwrap();
            text[at..end].contains(&attribute)
        })
        .unwrap()
}

/// Replaces the first `<element>...</element>` of the frame with `index` by `replacement`.
fn corrupt(bytes: &[u8], index: usize, element: &str, replacement: &str) -> Vec<u8> {
    let text = String::from_utf8(bytes.to_vec()).unwrap();
    let frame_at = frame_start(&text, index);
    let open = format!("<{element}>");
    let close = format!("</{element}>");
    let start = frame_at + text[frame_at..].find(&open).unwrap() + open.len();
    let end = start + text[start..].find(&close).unwrap();
    format!("{}{}{}", &text[..start], replacement, &text[end..]).into_bytes()
}

#[test]
fn a_wrong_value_count_spoils_only_its_frame_and_names_line_element_and_counts() {
    let h = header(Configuration::FullBody);
    let poses: Vec<_> = (0..6).map(varied_pose).collect();
    let bytes = recording(&h, &poses, WriterSettings { decimals: Some(6) });
    let bad = corrupt(&bytes, 2, "jointAngle", "1 2 3");
    let bad_text = String::from_utf8(bad.clone()).unwrap();
    let line_of_frame = bad_text[..frame_start(&bad_text, 2)].matches('\n').count() as u64 + 1;
    let (_, frames) = read_all(bad);
    assert_eq!(frames.len(), 9);
    assert_eq!(frames.iter().filter(|f| f.is_err()).count(), 1);
    match frames[5].as_ref().unwrap_err() {
        MvnxError::WrongCount {
            element,
            frame,
            expected,
            found,
            location,
            ..
        } => {
            assert_eq!(element, "jointAngle");
            assert_eq!(*frame, 2);
            assert_eq!((*expected, *found), (66, 3));
            // jointAngle is on one of the lines after the frame's start tag.
            assert!(location.line > line_of_frame && location.line < line_of_frame + 20);
        }
        other => panic!("expected a count error, got {other}"),
    }
    assert_eq!(frames[6].as_ref().unwrap().index, Some(3));
}

#[test]
fn channels_that_are_not_parsed_are_still_counted() {
    let h = header(Configuration::FullBody);
    let bytes = recording(
        &h,
        &[varied_pose(0), varied_pose(1)],
        WriterSettings::default(),
    );
    let bad = corrupt(&bytes, 1, "velocity", "0 0 0");
    let settings = ReaderSettings {
        channels: ChannelSet::NONE.with(Channel::JointAngle),
        ..ReaderSettings::default()
    };
    let reader = Reader::from_read_with(std::io::Cursor::new(bad), settings).unwrap();
    let frames: Vec<_> = reader.frames().collect();
    let good = frames[3].as_ref().unwrap();
    assert!(good.channel(Channel::JointAngle).is_some());
    assert!(good.channel(Channel::Velocity).is_none());
    assert!(matches!(
        frames[4].as_ref().unwrap_err(),
        MvnxError::WrongCount { element, found: 3, expected: 69, .. } if element == "velocity"
    ));
}

#[test]
fn a_bad_number_names_its_position_and_text() {
    let h = header(Configuration::FullBody);
    let bytes = recording(&h, &[varied_pose(0)], WriterSettings::default());
    let position_text = {
        let frame = synthetic::frame(&h, &varied_pose(0), 0, 0.0);
        let mut values: Vec<String> = frame
            .channel(Channel::Position)
            .unwrap()
            .iter()
            .map(f64::to_string)
            .collect();
        values[4] = "1.2.3".to_owned();
        values.join(" ")
    };
    let bad = corrupt(&bytes, 0, "position", &position_text);
    let (_, frames) = read_all(bad);
    match frames[3].as_ref().unwrap_err() {
        MvnxError::InvalidNumber {
            position, token, ..
        } => assert_eq!((*position, token.as_str()), (4, "1.2.3")),
        other => panic!("{other}"),
    }
    for token in ["NaN", "inf"] {
        let bad = corrupt(&bytes, 0, "centerOfMass", &format!("0 {token} 1"));
        let (_, frames) = read_all(bad);
        assert!(
            matches!(frames[3], Err(MvnxError::InvalidNumber { .. })),
            "{token}"
        );
    }
}

#[test]
fn wrong_roots_versions_and_namespaces_are_rejected() {
    type Check = fn(&MvnxError) -> bool;
    let cases: [(&str, Check); 5] = [
        ("<svg></svg>", |e| matches!(e, MvnxError::NotMvnx { .. })),
        ("", |e| matches!(e, MvnxError::NotMvnx { .. })),
        (
            r#"<mvnx version="5"><subject/></mvnx>"#,
            |e| matches!(e, MvnxError::UnsupportedVersion { version, .. } if version == "5"),
        ),
        (
            r#"<mvnx xmlns="http://example.com/other" version="4"></mvnx>"#,
            |e| matches!(e, MvnxError::WrongNamespace { .. }),
        ),
        (
            r#"<mvnx version="4"><subject label="x" frameRate="60" segmentCount="0"><segments></segments>"#,
            |e| matches!(e, MvnxError::Truncated { .. }),
        ),
    ];
    for (text, check) in cases {
        let error = Reader::new(text.as_bytes()).unwrap_err();
        assert!(check(&error), "{text}: {error}");
    }
}

#[test]
fn declared_counts_must_match_the_lists() {
    let h = header(Configuration::FullBody);
    let bytes = recording(&h, &[], WriterSettings::default());
    let text = String::from_utf8(bytes).unwrap();
    let bad = text.replace("jointCount=\"22\"", "jointCount=\"21\"");
    let error = Reader::new(bad.as_bytes()).unwrap_err();
    assert!(matches!(error, MvnxError::HeaderMismatch { .. }), "{error}");
    assert!(error.to_string().contains("jointCount"), "{error}");
}

#[test]
fn prefixed_namespace_and_mvnx_3_files_read_the_same() {
    let mut h = header(Configuration::FullBody);
    h.mvnx_version = 3;
    let bytes = recording(&h, &[varied_pose(1)], WriterSettings::default());
    let text = String::from_utf8(bytes).unwrap();
    // Bind the namespace to a prefix and use it on every element.
    let prefixed = text
        .replace(
            "xmlns=\"http://www.xsens.com/mvn/mvnx\"",
            "xmlns:m=\"http://www.xsens.com/mvn/mvnx\"",
        )
        .replace("</", "</m:")
        .replace('<', "<m:")
        .replace("<m:/m:", "</m:")
        .replace("<m:?xml", "<?xml");
    let (plain_header, plain_frames) = read_all(text.into_bytes());
    let (prefixed_header, prefixed_frames) = read_all(prefixed.into_bytes());
    assert_eq!(plain_header.mvnx_version, 3);
    assert_eq!(plain_header, prefixed_header);
    assert_eq!(plain_frames.len(), prefixed_frames.len());
    for (a, b) in plain_frames.iter().zip(&prefixed_frames) {
        let (mut a, mut b) = (a.as_ref().unwrap().clone(), b.as_ref().unwrap().clone());
        // The prefixes move every element: the same frames, at other bytes.
        assert_eq!(a.location.line, b.location.line);
        (a.location, b.location) = (mvnx::Location::default(), mvnx::Location::default());
        assert_eq!(a, b);
    }
}

#[test]
fn foreign_elements_are_skipped_and_unknown_frame_elements_kept() {
    let h = header(Configuration::FullBody);
    let bytes = recording(&h, &[varied_pose(0)], WriterSettings::default());
    let text = String::from_utf8(bytes)
        .unwrap()
        .replace(
            "<sensors>",
            "<x:extra xmlns:x=\"urn:other\"><x:deep>1</x:deep></x:extra><sensors>",
        )
        .replace("</centerOfMass>", "</centerOfMass><marker>Label A</marker>");
    let (header, frames) = read_all(text.into_bytes());
    assert_eq!(header.sensors.len(), 17);
    let frame = frames[3].as_ref().unwrap();
    assert_eq!(
        frame.other,
        vec![("marker".to_owned(), "Label A".to_owned())]
    );
}

#[test]
fn files_far_longer_than_the_element_limit_read_fine() {
    // Many frames, a small limit: only single elements count against it.
    let h = header(Configuration::FullBody);
    let poses: Vec<_> = (0..200).map(varied_pose).collect();
    let bytes = recording(&h, &poses, WriterSettings { decimals: Some(6) });
    assert!(bytes.len() > 40 * 4096);
    let settings = ReaderSettings {
        max_element_bytes: 4096,
        ..ReaderSettings::default()
    };
    let reader = Reader::from_read_with(std::io::Cursor::new(bytes), settings).unwrap();
    assert_eq!(reader.frames().map(Result::unwrap).count(), 203);
}

#[test]
fn an_element_longer_than_the_limit_is_an_error_not_an_allocation() {
    let h = header(Configuration::FullBody);
    let bytes = recording(&h, &[varied_pose(0)], WriterSettings::default());
    let huge = vec!["0"; 1_000_000].join(" ");
    let bad = corrupt(&bytes, 0, "velocity", &huge);
    let settings = ReaderSettings {
        max_element_bytes: 64 << 10,
        ..ReaderSettings::default()
    };
    let reader = Reader::from_read_with(std::io::Cursor::new(bad), settings).unwrap();
    let frames: Vec<_> = reader.frames().collect();
    assert!(
        matches!(frames.last().unwrap(), Err(MvnxError::TooLarge { limit_bytes, .. }) if *limit_bytes == 64 << 10),
        "{:?}",
        frames.last().unwrap().as_ref().err()
    );
}

#[test]
fn lookups_use_the_files_names_not_positions() {
    // Reverse the joint and segment lists: arrays follow the header's order.
    let mut reversed = header(Configuration::FullBody);
    reversed.joints.reverse();
    reversed.segments.reverse();
    let normal = header(Configuration::FullBody);
    let pose = varied_pose(3);
    let task = TaskInputs::default();
    let score = |h: &Header| {
        let bytes = recording(h, &[pose], WriterSettings::default());
        let (header, frames) = read_all(bytes);
        let scorer = FrameScorer::new(&header, ScoringSettings::standard(task)).unwrap();
        scorer.score(frames[3].as_ref().unwrap()).unwrap()
    };
    let (a, b) = (score(&normal), score(&reversed));
    assert_eq!(a.reba, b.reba);
    assert_eq!(a.measured, b.measured);
    assert_eq!(a.points, b.points);
    let elbow = normal.joint("jRightElbow").unwrap();
    assert_eq!(elbow.0, 8);
    assert_eq!(reversed.joint("jRightElbow").unwrap().0, 13);
    assert!(matches!(
        normal.joint("jNope"),
        Err(MvnxError::UnknownJoint { available, .. }) if available.contains("jRightElbow")
    ));
}

fn pose_with(f: impl FnOnce(&mut MeasuredPosture)) -> SyntheticPose {
    let mut pose = SyntheticPose::default();
    f(&mut pose.measured);
    pose
}

fn score_pose(
    pose: &SyntheticPose,
    settings: ScoringSettings,
    configuration: Configuration,
) -> mvnx::FrameScore {
    let h = header(configuration);
    let bytes = recording(&h, &[*pose], WriterSettings { decimals: Some(6) });
    let (header, frames) = read_all(bytes);
    FrameScorer::new(&header, settings)
        .unwrap()
        .score(frames[3].as_ref().unwrap())
        .unwrap()
}

#[test]
fn joint_angles_reach_the_worksheet_and_score_as_published() {
    // Trunk 30° flexion → 3, neck 25° → 2, legs straight → 1: Table A(3, 2, 1) = 4.
    // Right arm: shoulder 50° → 3, elbow 80° → 1, wrist 0° → 1: Table B(3, 1, 1) = 3.
    // Left arm neutral (elbow 80°): Table B(1, 1, 1) = 1. Table C(4, 3) = 4. REBA 4, medium.
    let pose = pose_with(|m| {
        m.trunk_flexion_deg = 30.0;
        m.neck_flexion_deg = 25.0;
        m.left_knee_flexion_deg = 10.0;
        m.right_knee_flexion_deg = 10.0;
        m.right_arm = MeasuredArm {
            shoulder_flexion_deg: 50.0,
            elbow_flexion_deg: 80.0,
            ..MeasuredArm::default()
        };
    });
    for settings in [
        ScoringSettings::standard(TaskInputs::default()),
        ScoringSettings::imu_thesis(TaskInputs::default()),
    ] {
        let s = score_pose(&pose, settings, Configuration::FullBody);
        assert!(
            (s.measured.trunk_flexion_deg - 30.0).abs() < 1e-4,
            "{}",
            s.measured.trunk_flexion_deg
        );
        assert_eq!(s.measured.neck_flexion_deg, 25.0);
        assert_eq!(s.measured.right_arm.shoulder_flexion_deg, 50.0);
        assert_eq!(
            (
                s.reba.trunk.total,
                s.reba.neck.total,
                s.reba.legs.total,
                s.reba.table_a
            ),
            (3, 2, 1, 4)
        );
        assert_eq!(s.reba.right.table_b, 3);
        assert_eq!(s.reba.left.table_b, 1);
        assert_eq!(s.reba.worse_side, WorseSide::Right);
        assert_eq!(s.reba.score, 4);
        assert_eq!(s.reba.risk, RebaRisk::Medium);
        assert_eq!(s.legs, LegsSource::Measured);
    }
}

#[test]
fn the_thesis_trunk_angle_is_unsigned_and_the_sagittal_one_signed() {
    let pose = pose_with(|m| m.trunk_flexion_deg = -25.0);
    let thesis = score_pose(
        &pose,
        ScoringSettings::imu_thesis(TaskInputs::default()),
        Configuration::FullBody,
    );
    let standard = score_pose(
        &pose,
        ScoringSettings::standard(TaskInputs::default()),
        Configuration::FullBody,
    );
    assert!((thesis.measured.trunk_flexion_deg - 25.0).abs() < 1e-4);
    assert!((standard.measured.trunk_flexion_deg + 25.0).abs() < 1e-4);
    // Extension beyond 20° scores 3 in the published method; flexion (20, 60] too.
    assert_eq!(standard.reba.trunk.base, 3);
    assert_eq!(thesis.reba.trunk.base, 3);
    // A turned body: the sagittal angle follows the pelvis heading.
    let mut turned = pose_with(|m| m.trunk_flexion_deg = 40.0);
    turned.heading_deg = 120.0;
    let s = score_pose(
        &turned,
        ScoringSettings::standard(TaskInputs::default()),
        Configuration::FullBody,
    );
    assert!(
        (s.measured.trunk_flexion_deg - 40.0).abs() < 1e-4,
        "{}",
        s.measured.trunk_flexion_deg
    );
}

#[test]
fn upper_body_recordings_flag_their_legs_as_assumed() {
    let pose = pose_with(|m| {
        m.left_knee_flexion_deg = 70.0;
        m.right_knee_flexion_deg = 70.0;
    });
    let upper = score_pose(
        &pose,
        ScoringSettings::standard(TaskInputs::default()),
        Configuration::UpperBody,
    );
    assert_eq!(upper.legs, LegsSource::AssumedUpperBody);
    assert!(upper.legs.assumed());
    assert_eq!(upper.reba.legs.total, 1);
    let full = score_pose(
        &pose,
        ScoringSettings::standard(TaskInputs::default()),
        Configuration::FullBody,
    );
    assert_eq!(full.legs, LegsSource::Measured);
    // Bilateral support + knees > 60° → 1 + 2.
    assert_eq!(full.reba.legs.total, 3);
    // A full-body file whose leg angles are all exactly zero is flagged too.
    let standing = score_pose(
        &SyntheticPose::default(),
        ScoringSettings::standard(TaskInputs::default()),
        Configuration::FullBody,
    );
    assert_eq!(standing.legs, LegsSource::AssumedZeroAngles);
}

/// Scores of a trace written as poses: `score_of[i]` chosen by trunk flexion.
fn trace(levels: &[u8]) -> Vec<SyntheticPose> {
    // Standard profile, everything else neutral: trunk 0° → trunk 1, Table A 1, REBA 1;
    // trunk 70° → trunk 4, Table A 3, REBA 2; plus neck 30° → neck 2, Table A 5, REBA 4.
    levels
        .iter()
        .enumerate()
        .map(|(i, &level)| {
            let mut pose = SyntheticPose::default();
            pose.measured.trunk_flexion_deg = if level == 0 { 0.0 } else { 70.0 };
            pose.measured.neck_flexion_deg = if level >= 2 { 30.0 } else { 0.0 };
            // Knees slightly bent so the legs count as measured.
            pose.measured.left_knee_flexion_deg = 5.0;
            pose.measured.right_knee_flexion_deg = 5.0;
            // Hand moves so each frame's position is distinct.
            pose.right_hand_m = Some(Point3::new(0.60 + 0.001 * i as f64, -0.2, 1.10));
            pose.left_hand_m = Some(Point3::new(0.30, 0.2, 0.90 + 0.001 * i as f64));
            pose
        })
        .collect()
}

fn optimal(levels: &[u8], settings: OptimalSettings) -> mvnx::OptimalFrame {
    let h = header(Configuration::FullBody);
    let bytes = recording(&h, &trace(levels), WriterSettings::default());

    mvnx::optimal_frame_from_read(
        std::io::Cursor::new(bytes),
        &ScoringSettings::standard(TaskInputs::default()),
        &settings,
    )
    .unwrap()
}

#[test]
fn when_every_frame_is_skipped_the_error_says_why() {
    let h = header(Configuration::FullBody);
    let bytes = recording(&h, &trace(&[0, 1, 2]), WriterSettings::default());
    let search = |load_kg: f64| {
        mvnx::optimal_frame_from_read(
            std::io::Cursor::new(bytes.clone()),
            &ScoringSettings::standard(TaskInputs {
                load: mvnx::rula_core::reba::RebaLoad {
                    load_kg,
                    shock: false,
                },
                ..TaskInputs::default()
            }),
            &OptimalSettings::new(Handedness::Right),
        )
    };
    assert!(search(0.0).is_ok());
    // A load rula-core rejects fails every frame: the error names the count and the reason.
    let error = search(-3.0).unwrap_err();
    let message = error.to_string();
    assert!(matches!(error, MvnxError::NoFrames { .. }), "{message}");
    assert!(message.contains("3 frames were skipped"), "{message}");
    assert!(message.contains("load.load_kg"), "{message}");
}

#[test]
fn first_minimum_takes_a_lone_spike_and_the_run_rule_the_plateau_centre() {
    // A one-frame dip at frame 2, then a plateau at the low level over frames 10..=20.
    let mut levels = vec![1u8; 30];
    levels[2] = 0;
    for l in &mut levels[10..=20] {
        *l = 0;
    }
    let first = optimal(
        &levels,
        OptimalSettings::new(Handedness::Right).with_rule(OptimalRule::FirstMinimum),
    );
    assert_eq!(first.frame_index, 2);
    assert_eq!(first.rule, OptimalRule::FirstMinimum);
    let run = optimal(&levels, OptimalSettings::new(Handedness::Right));
    assert_eq!(run.frame_index, 15, "centre of 10..=20");
    assert_eq!(run.run_frames, 11);
    assert_eq!(run.reba, first.reba);
    // Without the median filter the lone dip is a run of one: the plateau still wins by length.
    let unfiltered = optimal(
        &levels,
        OptimalSettings::new(Handedness::Right).with_rule(OptimalRule::LongestRunCentre {
            median_window_frames: 1,
        }),
    );
    assert_eq!(unfiltered.frame_index, 15);
    // A lone dip with no plateau: the median filter removes it, the longest run at the
    // higher level wins instead.
    let mut spike = vec![1u8; 9];
    spike[4] = 0;
    let filtered = optimal(&spike, OptimalSettings::new(Handedness::Right));
    assert_ne!(filtered.frame_index, 4);
    assert_eq!(filtered.run_frames, 9);
    assert_eq!(
        optimal(&spike, OptimalSettings::thesis(Handedness::Right)).frame_index,
        4
    );
}

#[test]
fn h_and_d_come_from_the_dominant_hand_toe_and_pelvis_with_d_clamped() {
    let levels = vec![0u8; 5];
    // Frame 2 (centre): right hand (0.602, -0.2, 1.10), right toe (0.15, -0.1, 0.03), pelvis (0, 0, 0.95).
    let right = optimal(&levels, OptimalSettings::new(Handedness::Right));
    assert_eq!(right.frame_index, 2);
    assert!((right.h_m - (1.10 - 0.03)).abs() < 1e-12, "{}", right.h_m);
    assert!((right.d_unclamped_m - 0.602).abs() < 1e-12);
    assert!((right.d_m - 0.602).abs() < 1e-12 && !right.d_clamped);
    // Left hand (0.30, 0.2, 0.902): d = 0.30 → clamped to 0.5.
    let left = optimal(&levels, OptimalSettings::new(Handedness::Left));
    assert!((left.h_m - (0.902 - 0.03)).abs() < 1e-12);
    assert!((left.d_unclamped_m - 0.30).abs() < 1e-12);
    assert_eq!(left.d_m, 0.5);
    assert!(left.d_clamped);
    // The thesis's axis is global y: the right hand is 0.2 m to the right (y = −0.2) → clamped to 0.5.
    let thesis = optimal(&levels, OptimalSettings::thesis(Handedness::Right));
    assert_eq!(thesis.axis, nalgebra::Vector3::y());
    assert!((thesis.d_unclamped_m + 0.2).abs() < 1e-12);
    assert_eq!(thesis.d_m, 0.5);
    let _ = AnteroposteriorAxis::GlobalX;
}

#[test]
fn the_search_over_nothing_is_an_error_and_bad_settings_are_rejected() {
    let search = OptimalSearch::new(OptimalSettings::new(Handedness::Right)).unwrap();
    assert!(matches!(search.finish(), Err(MvnxError::NoFrames { .. })));
    let mut settings = OptimalSettings::new(Handedness::Right);
    settings.d_min_m = 0.9;
    assert!(matches!(
        OptimalSearch::new(settings),
        Err(MvnxError::InvalidSetting { .. })
    ));
    let even = OptimalSettings::new(Handedness::Right).with_rule(OptimalRule::LongestRunCentre {
        median_window_frames: 4,
    });
    assert!(matches!(
        OptimalSearch::new(even),
        Err(MvnxError::InvalidSetting { .. })
    ));
}

/// The scripted motion of the committed fixtures: ground truth per frame.
///
/// Frames 0..10 stand neutral (knees 5°); 10..20 bend the trunk to 40° with the
/// right shoulder at 60° and the elbow at 110°; 20..30 reach overhead (right
/// shoulder 100°, neck 25° extension = −25°); 30..40 stand again.
fn fixture_pose(i: usize) -> SyntheticPose {
    let mut pose = SyntheticPose::default();
    let m = &mut pose.measured;
    m.left_knee_flexion_deg = 5.0;
    m.right_knee_flexion_deg = 5.0;
    match i {
        10..20 => {
            m.trunk_flexion_deg = 40.0;
            m.right_arm.shoulder_flexion_deg = 60.0;
            m.right_arm.elbow_flexion_deg = 110.0;
            m.left_knee_flexion_deg = 35.0;
            m.right_knee_flexion_deg = 35.0;
        }
        20..30 => {
            m.right_arm.shoulder_flexion_deg = 100.0;
            m.right_arm.shoulder_abduction_deg = 35.0;
            m.neck_flexion_deg = -25.0;
            m.trunk_twist_deg = 12.0;
        }
        _ => {}
    }
    pose.right_hand_m = Some(Point3::new(0.55, -0.25, 1.0 + 0.01 * i as f64));
    pose
}

/// The worksheet by hand for the fixture's phases (standard profile, no load,
/// good coupling, no activity), from the published tables in the spec.
fn fixture_expected(i: usize, configuration: &Configuration) -> u8 {
    match i {
        // Trunk 1, neck 1, legs 1 → A 1; arms: upper 1, lower 1 (80°), wrist 1 → B 1; C(1, 1) = 1.
        0..10 | 30.. => 1,
        // Trunk 40° → 3, neck 1, legs: bilateral 1 + knees 35° → +1 = 2 (upper body: 1).
        // Table A(3, 1, 2) = 4, (3, 1, 1) = 2. Right arm: upper 60° → 3, lower 110° → 2,
        // wrist 1 → Table B(3, 2, 1) = 4. C(4, 4) = 4; C(2, 4) = 3.
        10..20 => {
            if configuration.legs_measured() {
                4
            } else {
                3
            }
        }
        // Trunk 0° → 1, +1 twisted (12° > 10°) → 2; neck extension → 2; legs 1:
        // Table A(2, 2, 1) = 3. Right arm: upper 100° → 4, +1 abducted (35° ≥ 20°) → 5,
        // lower 1, wrist 1 → Table B(5, 1, 1) = 6. C(3, 6) = 5.
        _ => 5,
    }
}

fn fixture_bytes(configuration: Configuration) -> Vec<u8> {
    let h = synthetic::header(configuration, 60.0, 4);
    let poses: Vec<_> = (0..40).map(fixture_pose).collect();
    recording(&h, &poses, WriterSettings { decimals: Some(6) })
}

fn fixture_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures")
}

/// `MVNX_WRITE_FIXTURES=1 cargo test -p mvnx --test lib fixtures` rewrites the committed
/// fixtures and the fuzz seeds; without it the test checks they are what the writer makes.
#[test]
fn fixtures_are_what_the_writer_makes() {
    let full = fixture_bytes(Configuration::FullBody);
    let upper = fixture_bytes(Configuration::UpperBody);
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
    gz.write_all(&upper).unwrap();
    let upper_gz = gz.finish().unwrap();
    let dir = fixture_dir();
    if std::env::var_os("MVNX_WRITE_FIXTURES").is_some() {
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("full_body.mvnx"), &full).unwrap();
        std::fs::write(dir.join("upper_body.mvnx.gz"), &upper_gz).unwrap();
        write_fuzz_seeds();
    }
    assert_eq!(std::fs::read(dir.join("full_body.mvnx")).unwrap(), full);
    // Gzip output may differ between flate2 backends: compare the decompressed text.
    let committed = Reader::open(&dir.join("upper_body.mvnx.gz")).unwrap();
    let (_, regenerated) = read_all(upper);
    let committed: Vec<Frame> = committed.frames().map(Result::unwrap).collect();
    let regenerated: Vec<Frame> = regenerated.into_iter().map(Result::unwrap).collect();
    assert_eq!(committed, regenerated);
}

#[test]
fn the_fixtures_hold_their_known_angles_and_score_as_worked_by_hand() {
    for (file, configuration) in [
        ("full_body.mvnx", Configuration::FullBody),
        ("upper_body.mvnx.gz", Configuration::UpperBody),
    ] {
        let reader = Reader::open(&fixture_dir().join(file)).unwrap();
        let header = reader.header().clone();
        assert_eq!(header.subject.configuration, configuration);
        let scorer =
            FrameScorer::new(&header, ScoringSettings::standard(TaskInputs::default())).unwrap();
        let shoulder = header.joint("jRightShoulder").unwrap();
        let mut normal = 0;
        for frame in reader.frames() {
            let frame = frame.unwrap();
            if frame.kind != FrameKind::Normal {
                continue;
            }
            let i = frame.index.unwrap() as usize;
            let truth = fixture_pose(i);
            let angle = frame.joint_angle(shoulder).unwrap();
            assert!((angle.z - truth.measured.right_arm.shoulder_flexion_deg).abs() <= 5e-7);
            assert!((angle.x - truth.measured.right_arm.shoulder_abduction_deg).abs() <= 5e-7);
            let score = scorer.score(&frame).unwrap();
            assert_eq!(
                score.reba.score,
                fixture_expected(i, &configuration),
                "{file} frame {i}"
            );
            assert_eq!(
                score.legs.assumed(),
                configuration == Configuration::UpperBody
            );
            normal += 1;
        }
        assert_eq!(normal, 40);
    }
}

/// Small inputs for the fuzzer: valid files of both versions and configurations,
/// a prefixed namespace, a truncated file and one with a wrong count.
fn write_fuzz_seeds() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/seeds/reader");
    std::fs::create_dir_all(&dir).unwrap();
    let small = |configuration, version| {
        let h = synthetic::header(configuration, 60.0, version);
        recording(
            &h,
            &[fixture_pose(0), fixture_pose(15)],
            WriterSettings { decimals: Some(3) },
        )
    };
    let full = small(Configuration::FullBody, 4);
    let text = String::from_utf8(full.clone()).unwrap();
    let seeds: Vec<(&str, Vec<u8>)> = vec![
        ("full_body_v4.mvnx", full.clone()),
        ("upper_body_v3.mvnx", small(Configuration::UpperBody, 3)),
        ("truncated.mvnx", full[..full.len() * 2 / 3].to_vec()),
        ("wrong_count.mvnx", corrupt(&full, 1, "jointAngle", "1 2 3")),
        (
            "prefixed.mvnx",
            text.replace(
                "xmlns=\"http://www.xsens.com/mvn/mvnx\"",
                "xmlns:m=\"http://www.xsens.com/mvn/mvnx\"",
            )
            .replace("</", "</m:")
            .replace('<', "<m:")
            .replace("<m:/m:", "</m:")
            .replace("<m:?xml", "<?xml")
            .into_bytes(),
        ),
        (
            "empty_frames.mvnx",
            recording(
                &synthetic::header(Configuration::FullBody, 60.0, 4),
                &[],
                WriterSettings::default(),
            ),
        ),
    ];
    for (name, bytes) in seeds {
        std::fs::write(dir.join(name), bytes).unwrap();
    }
}

#[test]
fn a_pass_stops_at_its_observers_error_and_keeps_what_a_truncated_file_gave() {
    use mvnx::pass::{NoRows, PassSettings, RecordingPass, StreamErrors};
    let h = header(Configuration::FullBody);
    let bytes = recording(&h, &trace(&[1, 0, 2, 1, 0, 1]), WriterSettings::default());
    let settings = PassSettings::new(
        ScoringSettings::standard(TaskInputs::default()),
        OptimalSettings::new(Handedness::Right).with_rule(OptimalRule::FirstMinimum),
    );
    // An observer that fails at its third row: the pass ends there, naming that frame.
    let mut rows = 0;
    let mut reader = Reader::new(bytes.as_slice()).unwrap();
    let error = RecordingPass::run(&mut reader, &settings, &mut |_: &mvnx::FrameScore| {
        rows += 1;
        if rows == 3 {
            return Err(std::io::Error::other("disk full"));
        }
        Ok(())
    })
    .unwrap_err();
    assert!(matches!(error, MvnxError::Rows { frame: 2, .. }), "{error}");
    assert!(error.to_string().contains("disk full"), "{error}");
    assert_eq!(rows, 3);
    // The file cut inside its fifth normal frame: with KeepFramesRead the four before it count.
    let text = String::from_utf8(bytes).unwrap();
    let cut = text.match_indices("<frame ").nth(3 + 4).unwrap().0 + 40;
    let truncated = &text.as_bytes()[..cut];
    let mut reader = Reader::new(truncated).unwrap();
    let fail = RecordingPass::run(&mut reader, &settings, &mut NoRows).unwrap_err();
    assert!(matches!(fail, MvnxError::Truncated { .. }), "{fail}");
    let keep = PassSettings {
        stream_errors: StreamErrors::KeepFramesRead,
        ..settings
    };
    let mut reader = Reader::new(truncated).unwrap();
    let report = RecordingPass::run(&mut reader, &keep, &mut NoRows).unwrap();
    assert!(report.truncated.is_some());
    assert_eq!(report.frames_scored, 4);
    // Levels 1, 0, 2, 1: the first minimum is frame 1 (REBA 1).
    let best = report.optimal_frame().unwrap();
    assert_eq!((best.frame_index, best.reba), (1, 1));
}
