//! Reading MMPose's JSON keypoint output.
//!
//! Accepted layouts (examples in `tests/fixtures/mmpose/`, described in the README):
//!
//! 1. **MMPose 1.x inferencer, one image** (`MMPoseInferencer(..., pred_out_dir=...)`): a
//!    list of instances, each `{"keypoints": [[x, y], ...], "keypoint_scores": [s, ...],
//!    "bbox": [[x1, y1, x2, y2]], "bbox_score": s}` (`bbox` and `bbox_score` optional).
//! 2. **MMPose 1.x inferencer, video**: a list of `{"frame_id": n, "instances": [...]}`.
//! 3. **The inferencer's result dict**: `{"predictions": [[instance, ...], ...]}` (a batch of
//!    images) or `{"predictions": [instance, ...]}`.
//! 4. **MMPose 1.x demo** (`topdown_demo_with_mmdet.py --save-predictions`):
//!    `{"meta_info": {...}, "instance_info": [...]}` with instances, or with
//!    `{"frame_id", "instances"}` entries for a video.
//! 5. **MMPose 0.x top-down results**: a list of `{"bbox": [x1, y1, x2, y2, score],
//!    "keypoints": [[x, y, score], ...]}`.
//! 6. **COCO results format**: `"keypoints": [x1, y1, s1, x2, y2, s2, ...]` (flat) with an
//!    optional `"score"`.
//!
//! A single instance object at the top level is accepted too. Keypoint counts of 17 (COCO),
//! 26 (Halpe-26) and 133 (COCO-WholeBody) are accepted; the first 17 are the COCO body
//! keypoints in all three, and the rest are ignored. A `null` coordinate marks a keypoint as
//! not detected. Anything else is an error naming the JSON path.

use std::path::Path;

use nalgebra::Point2;
use serde_json::Value;

use crate::coco::{Instance, Keypoint2d, Keypoints2d};
use crate::error::DepthPoseError;

/// Keypoint counts whose first 17 entries are the COCO-17 body keypoints.
pub const ACCEPTED_KEYPOINT_COUNTS: [usize; 3] = [17, 26, 133];

/// The people detected in one image.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MmposeFrame {
    /// The file's frame number, where it gives one (video layouts). MMPose's demo counts
    /// video frames from 1.
    pub frame_id: Option<u64>,
    /// The COCO `image_id` of the frame's instances (COCO results files, split by it).
    pub image_id: Option<u64>,
    /// The people, in the file's order.
    pub instances: Vec<Instance>,
}

/// Parses MMPose JSON text into frames (one frame for single-image layouts).
///
/// # Errors
/// [`DepthPoseError::Json`] when the text is not JSON, [`DepthPoseError::Keypoints`] naming
/// the JSON path when it is not one of the accepted layouts.
pub fn parse_mmpose(text: &str) -> Result<Vec<MmposeFrame>, DepthPoseError> {
    let text = non_finite_to_null(text);
    let value: Value =
        serde_json::from_str(&text).map_err(|e| DepthPoseError::json("mmpose keypoints", &e))?;
    parse_value(&value)
}

/// Python's `json.dump` (what MMPose writes with) spells a non-finite float as the bare
/// tokens `NaN`, `Infinity` and `-Infinity`, which are not JSON. Outside strings they are
/// replaced by `null` (a keypoint or score that is not a number is "not detected"); the
/// replacement keeps every other byte and every line break, so the line numbers of later
/// errors hold.
pub(crate) fn non_finite_to_null(text: &str) -> std::borrow::Cow<'_, str> {
    if !(text.contains("NaN") || text.contains("Infinity")) {
        return std::borrow::Cow::Borrowed(text);
    }
    let bytes = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let (mut i, mut in_string, mut escaped) = (0, false, false);
    let mut copied = 0;
    while i < bytes.len() {
        let b = bytes[i];
        if in_string {
            if escaped {
                escaped = false;
            } else if b == b'\\' {
                escaped = true;
            } else if b == b'"' {
                in_string = false;
            }
            i += 1;
            continue;
        }
        if b == b'"' {
            in_string = true;
            i += 1;
            continue;
        }
        let token = ["-Infinity", "Infinity", "NaN"]
            .into_iter()
            .find(|t| text[i..].starts_with(t));
        let boundary = |j: usize| j >= bytes.len() || !bytes[j].is_ascii_alphanumeric();
        if let Some(t) = token.filter(|t| boundary(i + t.len()) && (i == 0 || boundary(i - 1))) {
            out.push_str(&text[copied..i]);
            out.push_str("null");
            i += t.len();
            copied = i;
        } else {
            i += 1;
        }
    }
    out.push_str(&text[copied..]);
    std::borrow::Cow::Owned(out)
}

/// Reads an MMPose JSON file (see [`parse_mmpose`]).
///
/// # Errors
/// [`DepthPoseError::Io`] when the file cannot be read; otherwise as [`parse_mmpose`].
pub fn read_mmpose(path: &Path) -> Result<Vec<MmposeFrame>, DepthPoseError> {
    let text = std::fs::read_to_string(path).map_err(|cause| DepthPoseError::Io {
        path: path.to_owned(),
        cause,
    })?;
    parse_mmpose(&text)
}

fn err(at: &str, reason: impl Into<String>) -> DepthPoseError {
    DepthPoseError::Keypoints {
        at: if at.is_empty() {
            "$".to_owned()
        } else {
            at.to_owned()
        },
        reason: reason.into(),
    }
}

fn parse_value(value: &Value) -> Result<Vec<MmposeFrame>, DepthPoseError> {
    match value {
        Value::Array(items) => parse_list(items, ""),
        Value::Object(map) => {
            if let Some(info) = map.get("instance_info") {
                let Value::Array(items) = info else {
                    return Err(err("instance_info", "expected a list"));
                };
                parse_list(items, "instance_info")
            } else if let Some(predictions) = map.get("predictions") {
                let Value::Array(items) = predictions else {
                    return Err(err("predictions", "expected a list"));
                };
                parse_list(items, "predictions")
            } else if map.contains_key("keypoints") {
                Ok(vec![MmposeFrame {
                    frame_id: None,
                    image_id: None,
                    instances: vec![parse_instance(value, "")?],
                }])
            } else {
                Err(err(
                    "",
                    "expected a list of instances, a list of frames, or an object with \
                     \"instance_info\", \"predictions\" or \"keypoints\"",
                ))
            }
        }
        _ => Err(err("", "expected a json list or object")),
    }
}

/// A list of instances (one frame), of `{"frame_id", "instances"}` frames, or of instance lists.
fn parse_list(items: &[Value], at: &str) -> Result<Vec<MmposeFrame>, DepthPoseError> {
    let Some(first) = items.first() else {
        return Ok(vec![MmposeFrame::default()]);
    };
    let is_frame = |v: &Value| v.get("instances").is_some();
    if is_frame(first) {
        items
            .iter()
            .enumerate()
            .map(|(i, item)| {
                let here = format!("{at}[{i}]");
                let Some(Value::Array(instances)) = item.get("instances") else {
                    return Err(err(&here, "expected a frame with an \"instances\" list"));
                };
                let frame_id = match item.get("frame_id") {
                    None | Some(Value::Null) => None,
                    Some(v) => Some(v.as_u64().ok_or_else(|| {
                        err(&format!("{here}.frame_id"), "expected an integer >= 0")
                    })?),
                };
                let instances = parse_instances(instances, &format!("{here}.instances"))?;
                Ok(MmposeFrame {
                    frame_id,
                    image_id: None,
                    instances,
                })
            })
            .collect()
    } else if first.is_array() {
        items
            .iter()
            .enumerate()
            .map(|(i, item)| {
                let here = format!("{at}[{i}]");
                let Value::Array(instances) = item else {
                    return Err(err(&here, "expected a list of instances"));
                };
                Ok(MmposeFrame {
                    frame_id: None,
                    image_id: None,
                    instances: parse_instances(instances, &here)?,
                })
            })
            .collect()
    } else if items.iter().all(|v| v.get("image_id").is_some()) {
        // A COCO results file: one list for a whole data set, split by `image_id` (in the
        // order each id first appears).
        let mut frames: Vec<MmposeFrame> = Vec::new();
        for (i, item) in items.iter().enumerate() {
            let here = format!("{at}[{i}]");
            let id = item
                .get("image_id")
                .and_then(Value::as_u64)
                .ok_or_else(|| err(&format!("{here}.image_id"), "expected an integer >= 0"))?;
            let instance = parse_instance(item, &here)?;
            match frames.iter_mut().find(|f| f.image_id == Some(id)) {
                Some(frame) => frame.instances.push(instance),
                None => frames.push(MmposeFrame {
                    frame_id: None,
                    image_id: Some(id),
                    instances: vec![instance],
                }),
            }
        }
        Ok(frames)
    } else {
        Ok(vec![MmposeFrame {
            frame_id: None,
            image_id: None,
            instances: parse_instances(items, at)?,
        }])
    }
}

fn parse_instances(items: &[Value], at: &str) -> Result<Vec<Instance>, DepthPoseError> {
    items
        .iter()
        .enumerate()
        .map(|(i, item)| parse_instance(item, &format!("{at}[{i}]")))
        .collect()
}

fn number(value: &Value, at: &str) -> Result<Option<f64>, DepthPoseError> {
    match value {
        Value::Null => Ok(None),
        Value::Number(n) => n
            .as_f64()
            .map(Some)
            .ok_or_else(|| err(at, "number out of range")),
        _ => Err(err(at, format!("expected a number, got {value}"))),
    }
}

fn parse_instance(value: &Value, at: &str) -> Result<Instance, DepthPoseError> {
    let Value::Object(map) = value else {
        return Err(err(at, "expected an instance object with \"keypoints\""));
    };
    let kp_at = format!("{at}.keypoints");
    let Some(Value::Array(raw)) = map.get("keypoints") else {
        return Err(err(&kp_at, "missing or not a list"));
    };
    // (x, y, score-from-the-triple) per keypoint.
    let mut triples: Vec<(Option<f64>, Option<f64>, Option<f64>)> = Vec::with_capacity(raw.len());
    if raw.iter().all(|v| v.is_number() || v.is_null()) && !raw.is_empty() {
        if raw.len() % 3 != 0 {
            return Err(err(
                &kp_at,
                format!(
                    "a flat list must hold x, y, score triples; got {} numbers",
                    raw.len()
                ),
            ));
        }
        for (i, chunk) in raw.chunks(3).enumerate() {
            let here = format!("{kp_at}[{}]", 3 * i);
            triples.push((
                number(&chunk[0], &here)?,
                number(&chunk[1], &here)?,
                number(&chunk[2], &here)?,
            ));
        }
    } else {
        for (i, point) in raw.iter().enumerate() {
            let here = format!("{kp_at}[{i}]");
            let Value::Array(xy) = point else {
                return Err(err(&here, "expected [x, y] or [x, y, score]"));
            };
            match xy.len() {
                2 => triples.push((number(&xy[0], &here)?, number(&xy[1], &here)?, None)),
                3 => triples.push((
                    number(&xy[0], &here)?,
                    number(&xy[1], &here)?,
                    number(&xy[2], &here)?,
                )),
                n => return Err(err(&here, format!("expected 2 or 3 values, got {n}"))),
            }
        }
    }
    if !ACCEPTED_KEYPOINT_COUNTS.contains(&triples.len()) {
        return Err(err(
            &kp_at,
            format!(
                "{} keypoints; accepted: 17 (COCO), 26 (Halpe-26), 133 (COCO-WholeBody), whose first 17 are COCO-17",
                triples.len()
            ),
        ));
    }
    let scores: Option<Vec<Option<f64>>> = match map.get("keypoint_scores") {
        None | Some(Value::Null) => None,
        Some(Value::Array(s)) => {
            let here = format!("{at}.keypoint_scores");
            if s.len() != triples.len() {
                return Err(err(
                    &here,
                    format!("{} scores for {} keypoints", s.len(), triples.len()),
                ));
            }
            Some(
                s.iter()
                    .enumerate()
                    .map(|(i, v)| number(v, &format!("{here}[{i}]")))
                    .collect::<Result<_, _>>()?,
            )
        }
        Some(_) => {
            return Err(err(
                &format!("{at}.keypoint_scores"),
                "expected a list of numbers",
            ));
        }
    };
    let mut keypoints = Keypoints2d::default();
    for (i, joint) in crate::Joint::ALL.iter().enumerate() {
        let (x, y, triple_score) = triples[i];
        let score = match &scores {
            Some(s) => s[i],
            None => triple_score,
        };
        let Some(score) = score else {
            if scores.is_none() && triple_score.is_none() && x.is_some() {
                return Err(err(
                    &format!("{kp_at}[{i}]"),
                    "no score: give \"keypoint_scores\" or [x, y, score] keypoints",
                ));
            }
            continue;
        };
        if let (Some(x), Some(y)) = (x, y) {
            keypoints.set(
                *joint,
                Some(Keypoint2d {
                    pixel: Point2::new(x, y),
                    score,
                }),
            );
        }
    }
    let bbox = match map.get("bbox") {
        None | Some(Value::Null) => None,
        Some(b) => Some(parse_bbox(b, &format!("{at}.bbox"))?),
    };
    // COCO results (`image_id`, `category_id`) give the box as [x, y, width, height].
    let coco_xywh = map.contains_key("image_id") && map.contains_key("category_id");
    let bbox = bbox.map(|(b, score)| {
        if coco_xywh {
            ([b[0], b[1], b[0] + b[2], b[1] + b[3]], score)
        } else {
            (b, score)
        }
    });
    let bbox_score = match map.get("bbox_score").or_else(|| map.get("score")) {
        None | Some(Value::Null) => bbox.and_then(|(_, s)| s),
        Some(Value::Array(a)) if a.len() == 1 => number(&a[0], &format!("{at}.bbox_score"))?,
        Some(v) => number(v, &format!("{at}.bbox_score"))?,
    };
    Ok(Instance {
        keypoints,
        bbox: bbox.map(|(b, _)| b),
        bbox_score,
    })
}

/// `[x1, y1, x2, y2]`, `[x1, y1, x2, y2, score]` or `[[x1, y1, x2, y2]]`.
fn parse_bbox(value: &Value, at: &str) -> Result<([f64; 4], Option<f64>), DepthPoseError> {
    let Value::Array(items) = value else {
        return Err(err(at, "expected [x1, y1, x2, y2]"));
    };
    if items.len() == 1 && items[0].is_array() {
        return parse_bbox(&items[0], &format!("{at}[0]"));
    }
    if items.len() != 4 && items.len() != 5 {
        return Err(err(
            at,
            format!(
                "expected [x1, y1, x2, y2] or [x1, y1, x2, y2, score], got {} values",
                items.len()
            ),
        ));
    }
    let mut b = [0.0; 4];
    for (i, slot) in b.iter_mut().enumerate() {
        *slot = number(&items[i], &format!("{at}[{i}]"))?
            .ok_or_else(|| err(&format!("{at}[{i}]"), "null corner"))?;
    }
    let score = if items.len() == 5 {
        number(&items[4], &format!("{at}[4]"))?
    } else {
        None
    };
    Ok((b, score))
}

/// Writes instances in the MMPose 1.x inferencer's per-image layout (layout 1), the form
/// [`parse_mmpose`] reads back. Keypoints that are `None` are written as `null`.
#[must_use]
pub fn to_inferencer_json(instances: &[Instance]) -> String {
    let list: Vec<Value> = instances
        .iter()
        .map(|inst| {
            let points = inst.keypoints.as_array();
            let keypoints: Vec<Value> = points
                .iter()
                .map(|k| match k {
                    Some(k) => serde_json::json!([k.pixel.x, k.pixel.y]),
                    None => serde_json::json!([null, null]),
                })
                .collect();
            let scores: Vec<Value> = points
                .iter()
                .map(|k| k.map_or(Value::Null, |k| serde_json::json!(k.score)))
                .collect();
            let mut obj = serde_json::Map::new();
            obj.insert("keypoints".to_owned(), Value::Array(keypoints));
            obj.insert("keypoint_scores".to_owned(), Value::Array(scores));
            if let Some(b) = inst.bbox {
                obj.insert("bbox".to_owned(), serde_json::json!([b]));
            }
            if let Some(s) = inst.bbox_score {
                obj.insert("bbox_score".to_owned(), serde_json::json!(s));
            }
            Value::Object(obj)
        })
        .collect();
    Value::Array(list).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Joint;

    fn seventeen_pairs() -> String {
        (0..17)
            .map(|i| format!("[{}, {}]", 100 + i, 200 + i))
            .collect::<Vec<_>>()
            .join(", ")
    }

    #[test]
    fn inferencer_layout_with_separate_scores() {
        let scores = (0..17)
            .map(|i| format!("{}", 0.5 + f64::from(i) / 100.0))
            .collect::<Vec<_>>()
            .join(", ");
        let text = format!(
            r#"[{{"keypoints": [{}], "keypoint_scores": [{scores}], "bbox": [[1.0, 2.0, 300.0, 400.0]], "bbox_score": 0.97}}]"#,
            seventeen_pairs()
        );
        let frames = parse_mmpose(&text).unwrap();
        assert_eq!(frames.len(), 1);
        let inst = &frames[0].instances[0];
        let rs = inst.keypoints.get(Joint::RightShoulder).unwrap();
        assert!((rs.pixel.x - 106.0).abs() < 1e-12 && (rs.pixel.y - 206.0).abs() < 1e-12);
        assert!((rs.score - 0.56).abs() < 1e-12);
        assert_eq!(inst.bbox, Some([1.0, 2.0, 300.0, 400.0]));
        assert_eq!(inst.bbox_score, Some(0.97));
    }

    #[test]
    fn python_nan_and_infinity_tokens_are_missing_keypoints_not_a_broken_frame() {
        // What `json.dump` writes for float('nan') and float('inf'): bare tokens.
        let mut points: Vec<String> = (0..17)
            .map(|i| format!("[{}, {}]", 100 + i, 200 + i))
            .collect();
        points[9] = "[NaN, NaN]".to_owned();
        points[10] = "[Infinity, -Infinity]".to_owned();
        let mut scores: Vec<String> = (0..17).map(|_| "0.9".to_owned()).collect();
        scores[5] = "NaN".to_owned();
        let text = format!(
            "[{{\"keypoints\": [{}], \"keypoint_scores\": [{}], \"note\": \"NaN stays in strings\"}}]",
            points.join(", "),
            scores.join(", ")
        );
        let frames = parse_mmpose(&text).unwrap();
        let k = &frames[0].instances[0].keypoints;
        assert_eq!(k.get(Joint::LeftWrist), None);
        assert_eq!(k.get(Joint::RightWrist), None);
        assert_eq!(
            k.get(Joint::LeftShoulder),
            None,
            "a NaN score is no detection"
        );
        assert!(k.get(Joint::RightShoulder).is_some());
        assert_eq!(
            non_finite_to_null(r#"{"a": "NaN", "b": NaN, "c": [-Infinity]}"#),
            r#"{"a": "NaN", "b": null, "c": [null]}"#
        );
    }

    #[test]
    fn old_top_down_triples_and_flat_coco_results() {
        let triples = (0..17)
            .map(|i| format!("[{}, {}, 0.9]", i, 2 * i))
            .collect::<Vec<_>>()
            .join(", ");
        let text = format!(r#"[{{"bbox": [0, 0, 10, 20, 0.8], "keypoints": [{triples}]}}]"#);
        let frames = parse_mmpose(&text).unwrap();
        let inst = &frames[0].instances[0];
        assert_eq!(
            inst.keypoints.get(Joint::LeftWrist).unwrap().pixel,
            Point2::new(9.0, 18.0)
        );
        assert_eq!(inst.bbox_score, Some(0.8));
        let flat = (0..17)
            .map(|i| format!("{i}, {}, 0.7", 2 * i))
            .collect::<Vec<_>>()
            .join(", ");
        let text = format!(
            r#"[{{"image_id": 1, "category_id": 1, "keypoints": [{flat}], "score": 0.6}}]"#
        );
        let inst = parse_mmpose(&text).unwrap()[0].instances[0];
        assert_eq!(
            inst.keypoints.get(Joint::RightAnkle).unwrap().pixel,
            Point2::new(16.0, 32.0)
        );
        assert_eq!(inst.bbox_score, Some(0.6));
    }

    #[test]
    fn video_layouts_give_one_frame_each() {
        let inst = format!(
            r#"{{"keypoints": [{}], "keypoint_scores": [{}]}}"#,
            seventeen_pairs(),
            vec!["1"; 17].join(",")
        );
        let text = format!(
            r#"[{{"frame_id": 0, "instances": [{inst}]}}, {{"frame_id": 1, "instances": []}}]"#
        );
        let frames = parse_mmpose(&text).unwrap();
        assert_eq!(frames.len(), 2);
        assert_eq!(frames[1].frame_id, Some(1));
        assert!(frames[1].instances.is_empty());
        let demo = format!(
            r#"{{"meta_info": {{}}, "instance_info": [{{"frame_id": 1, "instances": [{inst}, {inst}]}}]}}"#
        );
        assert_eq!(parse_mmpose(&demo).unwrap()[0].instances.len(), 2);
        let result = format!(r#"{{"predictions": [[{inst}]], "visualization": []}}"#);
        assert_eq!(parse_mmpose(&result).unwrap()[0].instances.len(), 1);
    }

    #[test]
    fn halpe_26_keeps_the_first_17() {
        let pairs = (0..26)
            .map(|i| format!("[{i}, {i}]"))
            .collect::<Vec<_>>()
            .join(", ");
        let text = format!(
            r#"{{"keypoints": [{pairs}], "keypoint_scores": [{}]}}"#,
            vec!["0.9"; 26].join(",")
        );
        let inst = parse_mmpose(&text).unwrap()[0].instances[0];
        assert_eq!(
            inst.keypoints.get(Joint::RightAnkle).unwrap().pixel,
            Point2::new(16.0, 16.0)
        );
    }

    #[test]
    fn null_keypoints_are_not_detected() {
        let mut pairs: Vec<String> = (0..17).map(|i| format!("[{i}, {i}]")).collect();
        pairs[9] = "[null, null]".to_owned();
        let text = format!(
            r#"[{{"keypoints": [{}], "keypoint_scores": [{}]}}]"#,
            pairs.join(","),
            vec!["0.9"; 17].join(",")
        );
        let inst = parse_mmpose(&text).unwrap()[0].instances[0];
        assert!(inst.keypoints.get(Joint::LeftWrist).is_none());
        assert!(inst.keypoints.get(Joint::RightWrist).is_some());
    }

    #[test]
    fn inferencer_json_round_trips() {
        let mut keypoints = Keypoints2d::default();
        keypoints.set(
            Joint::RightElbow,
            Some(Keypoint2d {
                pixel: Point2::new(12.5, 99.25),
                score: 0.875,
            }),
        );
        let inst = Instance {
            keypoints,
            bbox: Some([1.0, 2.0, 3.0, 4.0]),
            bbox_score: Some(0.5),
        };
        let back = parse_mmpose(&to_inferencer_json(&[inst])).unwrap();
        assert_eq!(back[0].instances, vec![inst]);
    }

    #[test]
    fn errors_name_the_json_path() {
        let pairs = (0..16)
            .map(|i| format!("[{i}, {i}]"))
            .collect::<Vec<_>>()
            .join(", ");
        let e = parse_mmpose(&format!(
            r#"[{{"keypoints": [{pairs}], "keypoint_scores": []}}]"#
        ))
        .unwrap_err();
        assert!(
            e.to_string().contains("[0].keypoints") && e.to_string().contains("16 keypoints"),
            "{e}"
        );
        let e =
            parse_mmpose(&format!(r#"[{{"keypoints": [{}]}}]"#, seventeen_pairs())).unwrap_err();
        assert!(e.to_string().contains("no score"), "{e}");
        let e = parse_mmpose(r#"[{"keypoints": [[1, "a"]]}]"#).unwrap_err();
        assert!(e.to_string().contains("[0].keypoints[0]"), "{e}");
        let e = parse_mmpose(&format!(
            r#"[{{"keypoints": [{}], "keypoint_scores": [1]}}]"#,
            seventeen_pairs()
        ))
        .unwrap_err();
        assert!(e.to_string().contains("keypoint_scores"), "{e}");
        assert!(matches!(
            parse_mmpose("[1, 2"),
            Err(DepthPoseError::Json { .. })
        ));
        assert!(parse_mmpose(r#"{"foo": 1}"#).is_err());
        assert_eq!(parse_mmpose("[]").unwrap(), vec![MmposeFrame::default()]);
    }
}
