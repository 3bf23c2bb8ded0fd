//! The library on two real MVNX exports (`tests/data/`, see its README): files no code of this
//! project wrote. Reference values come from the files' text, read here by plain string
//! scanning independent of the reader, and from the published REBA bands.
#![allow(
    clippy::unwrap_used,
    reason = "test helpers outside #[test] functions panic on failure by design"
)]

use mvnx::rula_core::reba::profile::TaskInputs;
use mvnx::synthetic;
use mvnx::{
    Configuration, Frame, FrameKind, FrameScorer, Handedness, MvnxError, OptimalSettings, Reader,
    ScoringSettings, Writer, WriterSettings,
};

fn data(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn text(name: &str) -> String {
    std::fs::read_to_string(data(name)).unwrap()
}

/// Every `<frame ...>` start tag of a text, with the element's text up to `</frame>`.
fn frames_of(text: &str) -> Vec<(&str, &str)> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(start) = rest.find("<frame ") {
        let tag_end = start + rest[start..].find('>').unwrap();
        let body_end = tag_end + rest[tag_end..].find("</frame>").unwrap();
        out.push((&rest[start..=tag_end], &rest[tag_end + 1..body_end]));
        rest = &rest[body_end..];
    }
    out
}

/// The value of attribute `name` in a start tag.
fn attribute<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let at = tag.find(&key)? + key.len();
    Some(&tag[at..at + tag[at..].find('"')?])
}

/// The numbers of element `name` in a frame's text.
fn numbers(body: &str, name: &str) -> Vec<f64> {
    let open = format!("<{name}>");
    let at = body.find(&open).unwrap() + open.len();
    let end = at + body[at..].find('<').unwrap();
    body[at..end]
        .split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect()
}

/// The position of joint `label` in the file's `<joints>` list.
fn joint_position(text: &str, label: &str) -> usize {
    text.match_indices("<joint label=\"")
        .map(|(i, m)| {
            let rest = &text[i + m.len()..];
            &rest[..rest.find('"').unwrap()]
        })
        .position(|l| l == label)
        .unwrap()
}

fn read(name: &str) -> (mvnx::Header, Vec<Result<Frame, MvnxError>>) {
    let reader = Reader::open(&data(name)).unwrap();
    let header = reader.header().clone();
    (header, reader.frames().collect())
}

fn standard() -> ScoringSettings {
    ScoringSettings::standard(TaskInputs::default())
}

#[test]
fn test_mocap_scores_every_normal_frame_hyperextended_elbows_in_the_end_band() {
    let source = text("test_mocap.mvnx");
    let raw = frames_of(&source);
    let (header, frames) = read("test_mocap.mvnx");
    assert_eq!(header.mvnx_version, 4);
    assert_eq!(header.subject.configuration, Configuration::UpperBody);
    assert_eq!(frames.len(), raw.len());
    let frames: Vec<Frame> = frames.into_iter().map(Result::unwrap).collect();
    let normal: Vec<&Frame> = frames.iter().filter(|f| f.is_normal()).collect();
    let raw_normal: Vec<&(&str, &str)> = raw
        .iter()
        .filter(|(tag, _)| attribute(tag, "type") == Some("normal"))
        .collect();
    assert_eq!(normal.len(), raw_normal.len());
    assert_eq!(normal.len(), 112);
    let special: Vec<&FrameKind> = frames
        .iter()
        .filter(|f| f.is_special())
        .map(|f| &f.kind)
        .collect();
    assert_eq!(
        special,
        [
            &FrameKind::Identity,
            &FrameKind::TPose,
            &FrameKind::TPoseIsb
        ]
    );
    let elbow = joint_position(&source, "jLeftElbow");
    let scorer = FrameScorer::new(&header, standard()).unwrap();
    let mut hyperextended = 0;
    for (frame, (tag, body)) in normal.iter().zip(&raw_normal) {
        assert_eq!(
            frame.index,
            Some(attribute(tag, "index").unwrap().parse().unwrap())
        );
        let z = numbers(body, "jointAngle")[3 * elbow + 2];
        // Every normal frame is scored: the hyperextended ones too.
        let score = scorer
            .score(frame)
            .unwrap_or_else(|e| panic!("frame {}: {e}", frame.id()));
        assert_eq!(score.measured.left_arm.elbow_flexion_deg, z);
        // The published lower-arm bands: [60, 100] → 1, "< 60 or > 100" → 2.
        let band = if (60.0..=100.0).contains(&z) { 1 } else { 2 };
        assert_eq!(
            score.reba.left.lower_arm.total,
            band,
            "frame {}",
            frame.id()
        );
        if z < -30.0 {
            hyperextended += 1;
        }
    }
    // The count: -30.1 to -32.1 deg in 12 frames.
    assert_eq!(hyperextended, 12);
}

#[test]
fn mvn4_special_frames_with_negative_indices_are_special_not_errors() {
    let source = text("Meri-020.mvnx");
    let (header, frames) = read("Meri-020.mvnx");
    assert_eq!(header.mvnx_version, 3);
    // No `configuration` attribute: full body.
    assert_eq!(header.subject.configuration, Configuration::FullBody);
    let raw = frames_of(&source);
    assert_eq!(frames.len(), raw.len());
    let frames: Vec<Frame> = frames.into_iter().map(Result::unwrap).collect();
    for (frame, (tag, _)) in frames.iter().zip(&raw) {
        let index: i64 = attribute(tag, "index").unwrap().parse().unwrap();
        assert_eq!(frame.index, Some(index));
        assert_eq!(frame.kind.as_str(), attribute(tag, "type").unwrap());
        assert_eq!(frame.is_normal(), index >= 0);
        assert_eq!(frame.is_special(), index < 0);
        assert!(!frame.is_unknown_kind());
    }
    assert_eq!(frames[0].kind, FrameKind::NPose);
    assert_eq!(frames.iter().filter(|f| f.is_normal()).count(), 4);
    let scorer = FrameScorer::new(&header, standard()).unwrap();
    for frame in frames.iter().filter(|f| f.is_normal()) {
        let score = scorer.score(frame).unwrap();
        assert!(!score.legs.assumed());
    }
    let best = mvnx::optimal_frame(
        &data("Meri-020.mvnx"),
        &standard(),
        &OptimalSettings::new(Handedness::Right),
    )
    .unwrap();
    assert_eq!(best.frames_searched, 4);
    assert!(best.h_measured);
}

#[test]
fn a_frame_type_nobody_knows_is_neither_normal_nor_special() {
    let source = text("Meri-020.mvnx");
    let changed = source
        .replacen(
            "index=\"1\" tc=\"15:59:46:066\" ms=\"1478188786276\" type=\"normal\"",
            "index=\"1\" tc=\"15:59:46:066\" ms=\"1478188786276\" type=\"walking\"",
            1,
        )
        .replacen("type=\"npose\"", "type=\"npose-isb\"", 1);
    assert_ne!(changed, source);
    let frames: Vec<Frame> = Reader::from_read(std::io::Cursor::new(changed.into_bytes()))
        .unwrap()
        .frames()
        .map(Result::unwrap)
        .collect();
    // "npose-isb" with index -3: numbered as a special frame, so special.
    assert_eq!(frames[0].kind, FrameKind::Other("npose-isb".to_owned()));
    assert!(frames[0].is_special() && !frames[0].is_unknown_kind());
    // "walking" with index 1: unknown, for a tool to report.
    let walking = frames.iter().find(|f| f.index == Some(1)).unwrap();
    assert!(walking.is_unknown_kind() && !walking.is_normal());
}

#[test]
fn a_second_recording_after_the_root_is_an_error_with_its_place() {
    let source = text("Meri-020.mvnx");
    let twice = format!("{source}{source}");
    // Where the second file's root starts: the line of its second "<mvnx " (the first is in
    // a comment of the prologue), counted in the text.
    let second = twice.len() / 2;
    let root = second + twice[second..].match_indices("<mvnx ").nth(1).unwrap().0;
    let line = twice[..root].matches('\n').count() as u64 + 1;
    let reader = Reader::from_read(std::io::Cursor::new(twice.into_bytes())).unwrap();
    let results: Vec<Result<Frame, MvnxError>> = reader.frames().collect();
    // The first recording's six frames, then the error, then the end.
    assert_eq!(results.len(), 7);
    assert!(results[..6].iter().all(Result::is_ok));
    let error = results[6].as_ref().unwrap_err();
    let MvnxError::AfterRoot { location, found } = error else {
        panic!("{error}");
    };
    assert_eq!(found, "<mvnx>");
    assert_eq!(location.line, line);
    assert!(!error.is_frame_local());
    assert!(
        error
            .to_string()
            .contains("content after the root element at line")
    );
    // White space and comments after the root are allowed.
    let tail = format!("{source}\n<!-- exported -->\n\n");
    let reader = Reader::from_read(std::io::Cursor::new(tail.into_bytes())).unwrap();
    assert!(reader.frames().all(|r| r.is_ok()));
}

#[test]
fn a_zero_pelvis_quaternion_is_a_frame_error_with_its_place_never_a_nan_d() {
    let source = text("Meri-020.mvnx");
    // Frame 2's pelvis orientation (its first four values) becomes 0 0 0 0.
    let (tag, body) = frames_of(&source)
        .into_iter()
        .find(|(tag, _)| attribute(tag, "index") == Some("2"))
        .unwrap();
    let at = source.find(tag).unwrap() + tag.len();
    let q = numbers(body, "orientation");
    let old = format!(
        "<orientation>{:.6} {:.6} {:.6} {:.6} ",
        q[0], q[1], q[2], q[3]
    );
    let offset = at + source[at..].find("<orientation>").unwrap();
    assert!(
        source[offset..].starts_with(&old),
        "{}",
        &source[offset..offset + 80]
    );
    let line = source[..at].matches('\n').count() as u64 + 1;
    let changed = format!(
        "{}<orientation>0 0 0 0 {}",
        &source[..offset],
        &source[offset + old.len()..]
    );
    let mut reader = Reader::from_read(std::io::Cursor::new(changed.clone().into_bytes())).unwrap();
    let scorer = FrameScorer::new(reader.header(), standard()).unwrap();
    let mut frame = Frame::default();
    let mut errors = Vec::new();
    while reader.read_frame(&mut frame).unwrap() {
        if frame.is_normal()
            && let Err(e) = scorer.score(&frame)
        {
            errors.push(e);
        }
    }
    assert_eq!(errors.len(), 1);
    let MvnxError::NotARotation {
        frame,
        segment,
        norm,
        location,
        ..
    } = &errors[0]
    else {
        panic!("{}", errors[0]);
    };
    assert_eq!((*frame, segment.as_str(), *norm), (2, "Pelvis", 0.0));
    assert_eq!(location.line, line);
    // The search skips that frame and finds a finite d in the others, with both axes that
    // need no heading and the one that does.
    for settings in [
        OptimalSettings::new(Handedness::Right),
        OptimalSettings::thesis(Handedness::Right),
    ] {
        let best = mvnx::optimal_frame_from_read(
            std::io::Cursor::new(changed.clone().into_bytes()),
            &standard(),
            &settings,
        )
        .unwrap();
        assert_eq!(best.frames_searched, 3);
        assert!(best.d_unclamped_m.is_finite() && best.d_m.is_finite());
        assert_ne!(best.frame_index, 2);
    }
}

#[test]
fn upper_body_optimal_frames_say_h_is_not_measured() {
    let best = mvnx::optimal_frame(
        &data("test_mocap.mvnx"),
        &standard(),
        &OptimalSettings::new(Handedness::Right),
    )
    .unwrap();
    assert!(!best.h_measured);
    assert!(best.legs.assumed());
}

/// A special frame's layout: its type, its index, its attribute names, its children's names.
type SpecialLayout = (String, Option<String>, Vec<String>, Vec<String>);

/// The element and attribute layout of a recording: the subject's attribute names, the
/// header's elements, the point element, and per frame its attribute names, its type and
/// index, and its children's names.
#[derive(Debug, PartialEq)]
struct Layout {
    subject_attributes: Vec<String>,
    header_elements: Vec<String>,
    point_element: String,
    special_frames: Vec<SpecialLayout>,
    normal_frame_attributes: Vec<String>,
    normal_frame_children: Vec<String>,
}

fn names_of_attributes(tag: &str) -> Vec<String> {
    tag.split('"')
        .step_by(2)
        .filter_map(|part| part.trim().rsplit(' ').next())
        .filter_map(|part| part.strip_suffix('='))
        .map(str::to_owned)
        .collect()
}

fn children(body: &str) -> Vec<String> {
    body.match_indices('<')
        .filter(|(i, _)| !body[i + 1..].starts_with('/'))
        .map(|(i, _)| {
            let rest = &body[i + 1..];
            rest[..rest.find(['>', ' ', '/']).unwrap()].to_owned()
        })
        .collect()
}

fn layout(text: &str) -> Layout {
    let subject_at = text.find("<subject ").unwrap();
    let subject_tag = &text[subject_at..subject_at + text[subject_at..].find('>').unwrap()];
    let frames_at = text.find("<frames").unwrap();
    let header_elements = [
        "segments",
        "sensors",
        "joints",
        "ergonomicJointAngles",
        "footContactDefinition",
    ]
    .iter()
    .filter(|e| text[..frames_at].contains(&format!("<{e}>")))
    .map(|e| (*e).to_owned())
    .collect();
    let point_element = if text.contains("<pos_s>") {
        "pos_s"
    } else {
        "pos_b"
    };
    let frames = frames_of(text);
    let normal = frames
        .iter()
        .find(|(tag, _)| attribute(tag, "type") == Some("normal"))
        .unwrap();
    Layout {
        subject_attributes: names_of_attributes(subject_tag),
        header_elements,
        point_element: point_element.to_owned(),
        special_frames: frames
            .iter()
            .filter(|(tag, _)| attribute(tag, "type") != Some("normal"))
            .map(|(tag, body)| {
                (
                    attribute(tag, "type").unwrap().to_owned(),
                    attribute(tag, "index").map(str::to_owned),
                    names_of_attributes(tag),
                    children(body),
                )
            })
            .collect(),
        normal_frame_attributes: names_of_attributes(normal.0),
        normal_frame_children: children(normal.1),
    }
}

fn generated(configuration: Configuration, rate_hz: f64, version: u32) -> String {
    let header = synthetic::header(configuration, rate_hz, version);
    let mut writer =
        Writer::new(Vec::new(), &header, WriterSettings { decimals: Some(6) }).unwrap();
    for frame in synthetic::special_frames(&header) {
        writer.write_frame(&frame).unwrap();
    }
    for i in 0..4u32 {
        let time_ms = (f64::from(i) * 1000.0 / rate_hz).round();
        let pose = synthetic::task_cycle_pose(time_ms / 1000.0);
        writer
            .write_frame(&synthetic::frame(&header, &pose, u64::from(i), time_ms))
            .unwrap();
    }
    String::from_utf8(writer.finish().unwrap()).unwrap()
}

#[test]
fn the_generators_mvnx_3_is_laid_out_as_mvn_4_exports_it() {
    let real = layout(&text("Meri-020.mvnx"));
    let ours = layout(&generated(Configuration::FullBody, 240.0, 3));
    assert_eq!(ours, real);
    assert_eq!(
        real.special_frames
            .iter()
            .map(|(t, i, ..)| (t.as_str(), i.as_deref()))
            .collect::<Vec<_>>(),
        [("npose", Some("-3")), ("tpose", Some("-2"))]
    );
    // And the timecode's three frame digits at 240 Hz ("15:59:46:065").
    let first = frames_of(&generated(Configuration::FullBody, 240.0, 3))[3]
        .0
        .to_owned();
    assert_eq!(attribute(&first, "tc").unwrap().len(), "00:00:00:001".len());
}

#[test]
fn the_generators_mvnx_4_special_frames_are_as_mvn_2019_exports_them() {
    let real = layout(&text("test_mocap.mvnx"));
    let ours = layout(&generated(Configuration::UpperBody, 60.0, 4));
    assert_eq!(ours.special_frames, real.special_frames);
    assert_eq!(ours.normal_frame_attributes, real.normal_frame_attributes);
    assert_eq!(ours.point_element, real.point_element);
    assert_eq!(ours.header_elements, real.header_elements);
    // Every channel MVN 2019 writes, in its order (ours adds jointAngleErgoXZY, which this
    // export has not).
    let ours_known: Vec<&String> = ours
        .normal_frame_children
        .iter()
        .filter(|c| real.normal_frame_children.contains(c))
        .collect();
    assert_eq!(
        ours_known,
        real.normal_frame_children.iter().collect::<Vec<_>>()
    );
}

/// The recording pass on test_mocap.mvnx with a time window and the idle filter, checked
/// against its own rows: the first-minimum rule over what it kept, found by brute force.
#[test]
fn the_recording_pass_searches_only_the_frames_it_keeps() {
    use mvnx::idle::IdleSettings;
    use mvnx::pass::{self, PassSettings, TimeWindow};
    use mvnx::{FrameScore, OptimalRule};

    let optimal = OptimalSettings::new(Handedness::Right).with_rule(OptimalRule::FirstMinimum);
    let whole = PassSettings::new(standard(), optimal);
    let global = pass::run_file(&data("test_mocap.mvnx"), &whole, &mut pass::NoRows)
        .unwrap()
        .optimal
        .unwrap();
    // The old entry point is the pass over the whole recording without the idle filter.
    let old = mvnx::optimal_frame(&data("test_mocap.mvnx"), &standard(), &optimal).unwrap();
    assert_eq!(old, global);
    // A window that leaves the global optimum out, and the idle filter with a short stillness.
    let window = TimeWindow::new(Some(0.65), Some(1.9)).unwrap();
    assert!(!window.contains(global.time_s), "{}", global.time_s);
    let settings = PassSettings {
        window,
        idle: Some(IdleSettings {
            min_duration_s: 0.3,
            ..IdleSettings::default()
        }),
        ..whole.clone()
    };
    let mut rows: Vec<FrameScore> = Vec::new();
    let report = pass::run_file(
        &data("test_mocap.mvnx"),
        &settings,
        &mut |s: &FrameScore| {
            rows.push(*s);
            Ok(())
        },
    )
    .unwrap();
    assert!(report.idle_frames_dropped > 0, "{report:?}");
    assert_eq!(
        rows.len() as u64,
        report.frames_scored - report.idle_frames_dropped
    );
    assert!(rows.iter().all(|s| window.contains(s.time_s)));
    // The normal frames of the file's text inside the window (a plain scan of `time`, in
    // milliseconds, independent of the reader).
    let text = text("test_mocap.mvnx");
    let in_window = frames_of(&text)
        .iter()
        .filter(|(tag, _)| attribute(tag, "type") == Some("normal"))
        .filter(|(tag, _)| {
            let ms: f64 = attribute(tag, "time").unwrap().parse().unwrap();
            window.contains(ms / 1000.0)
        })
        .count() as u64;
    assert_eq!(report.frames_in_window, in_window);
    // First minimum by brute force over the kept rows.
    let best = rows
        .iter()
        .fold(None::<&FrameScore>, |best, s| match best {
            Some(b) if b.reba.score <= s.reba.score => Some(b),
            _ => Some(s),
        })
        .unwrap();
    let found = report.optimal_frame().unwrap();
    assert_eq!(found.ordinal, best.ordinal);
    assert_eq!(found.frames_searched, rows.len());
    assert!(window.contains(found.time_s));
    assert_ne!(found.ordinal, global.ordinal);
    // A window with no frame says so.
    let empty = PassSettings {
        window: TimeWindow::new(Some(100.0), None).unwrap(),
        ..whole
    };
    let error = pass::run_file(&data("test_mocap.mvnx"), &empty, &mut pass::NoRows)
        .unwrap()
        .optimal_frame()
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("no normal frame lies in the time window"),
        "{error}"
    );
    assert!(TimeWindow::new(Some(2.0), Some(1.0)).is_err());
    assert!(TimeWindow::new(Some(f64::NAN), None).is_err());
}
