//! Intrinsics as the real tools write them.
//!
//! [`parse_intrinsics`] recognises the format from the text (the table in
//! `docs/depth-pose.md`, a fixture of each in `tests/fixtures/intrinsics/`):
//!
//! - **RealSense JSON** (`width, height, ppx, ppy, fx, fy, model, coeffs`), and what people dump
//!   from pyrealsense2: `cx`/`cy` for `ppx`/`ppy`, widths as floats (`640.0`), `model` as
//!   `distortion.inverse_brown_conrady`, the object nested under a stream (`color.intrinsics`,
//!   `color_intrinsics`, `intrinsics`).
//! - **pyrealsense2's `print(intrinsics)`**: `[ 640x480  p[321.2 238.1]  f[615.4 615.6]  Inverse
//!   Brown Conrady [0 0 0 0 0] ]` (current) or `width: 640, height: 480, ppx: ..., model: Brown
//!   Conrady, coeffs: [0, 0, 0, 0, 0]` (older releases).
//! - **`rs-enumerate-devices -c`**: the ` Intrinsic of "Color" / 640x480 / {...}` blocks; the
//!   stream and the size are chosen by [`IntrinsicsOptions`].
//! - **Open3D `camera_intrinsic.json`** (`intrinsic_matrix`, nine numbers, column-major as
//!   Open3D writes Eigen's matrix): no distortion.
//! - **ROS `sensor_msgs/CameraInfo`**: `rostopic echo` (ROS 1, `K`, `D`) or `ros2 topic echo`
//!   (ROS 2, `k`, `d`) YAML, the same as JSON (rosbridge, `--json`), and the
//!   `camera_calibration_parsers` file (`camera_matrix: {data: [...]}`,
//!   `distortion_coefficients`). `distortion_model`: `plumb_bob`, `rational_polynomial`,
//!   `equidistant`. realsense-ros labels every non-fisheye stream `plumb_bob`, including the
//!   D400 colour stream whose coefficients are inverse Brown–Conrady:
//!   [`IntrinsicsOptions::plumb_bob_as`] says which is meant.

use std::path::Path;

use serde_json::{Map, Value};

use crate::camera::{DistortionModel, Intrinsics, split_coeffs};
use crate::error::DepthPoseError;

/// Choices a file may leave open.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IntrinsicsOptions {
    /// The stream to take from a file that lists several (`rs-enumerate-devices -c`, a dump
    /// with `color` and `depth`): matched case-insensitively, `Color` by default.
    pub stream: String,
    /// The image size to take from `rs-enumerate-devices -c` (which lists every resolution);
    /// `None` accepts a stream listed at one size only.
    pub size: Option<(u32, u32)>,
    /// What a ROS `plumb_bob` means. Default [`DistortionModel::BrownConrady`] (ROS's and
    /// OpenCV's meaning); [`DistortionModel::InverseBrownConrady`] for the colour stream of a
    /// D400 camera published by realsense-ros, which labels its inverse coefficients
    /// `plumb_bob`. Both are the pinhole model when the coefficients are zero (D435 colour).
    pub plumb_bob_as: DistortionModel,
}

impl Default for IntrinsicsOptions {
    fn default() -> Self {
        Self {
            stream: "Color".to_owned(),
            size: None,
            plumb_bob_as: DistortionModel::BrownConrady,
        }
    }
}

/// The format a file was read as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum IntrinsicsFormat {
    /// RealSense's JSON fields (and pyrealsense2 dumps of them).
    RealSenseJson,
    /// pyrealsense2's `print(intrinsics)`.
    PyRealSensePrint,
    /// `rs-enumerate-devices -c`.
    RsEnumerateDevices,
    /// Open3D's `camera_intrinsic.json`.
    Open3d,
    /// A ROS `CameraInfo` message (ROS 1 or ROS 2, YAML or JSON).
    RosCameraInfo,
    /// A `camera_calibration_parsers` YAML file.
    RosCalibrationFile,
}

impl IntrinsicsFormat {
    /// A short name for messages.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::RealSenseJson => "realsense json",
            Self::PyRealSensePrint => "pyrealsense2 print",
            Self::RsEnumerateDevices => "rs-enumerate-devices -c",
            Self::Open3d => "open3d camera_intrinsic.json",
            Self::RosCameraInfo => "ros camera_info",
            Self::RosCalibrationFile => "ros calibration file",
        }
    }
}

fn bad(format: &'static str, at: impl Into<String>, reason: impl Into<String>) -> DepthPoseError {
    DepthPoseError::IntrinsicsFile {
        format,
        at: at.into(),
        reason: reason.into(),
    }
}

/// Reads intrinsics from a file in any of the module's formats.
///
/// # Errors
/// [`DepthPoseError::Io`] when the file cannot be read; otherwise as [`parse_intrinsics`].
pub fn read_intrinsics(
    path: &Path,
    options: &IntrinsicsOptions,
) -> Result<(Intrinsics, IntrinsicsFormat), DepthPoseError> {
    let text = std::fs::read_to_string(path).map_err(|cause| DepthPoseError::Io {
        path: path.to_owned(),
        cause,
    })?;
    parse_intrinsics(&text, options)
}

/// Parses intrinsics in any of the module's formats, recognised from the text.
///
/// # Errors
/// [`DepthPoseError::IntrinsicsFile`] naming the format, the field (or line) and what is
/// expected; [`DepthPoseError::InvalidIntrinsics`] for values [`Intrinsics::try_new`] refuses.
pub fn parse_intrinsics(
    text: &str,
    options: &IntrinsicsOptions,
) -> Result<(Intrinsics, IntrinsicsFormat), DepthPoseError> {
    let trimmed = text.trim_start();
    if text.contains("Intrinsic of \"") {
        return Ok((
            rs_enumerate(text, options)?,
            IntrinsicsFormat::RsEnumerateDevices,
        ));
    }
    if trimmed.starts_with('[') && trimmed.contains("p[") {
        return Ok((
            pyrealsense_print(trimmed)?,
            IntrinsicsFormat::PyRealSensePrint,
        ));
    }
    if trimmed.starts_with("width:") && trimmed.contains(", ppx:") {
        return Ok((
            pyrealsense_old_print(trimmed)?,
            IntrinsicsFormat::PyRealSensePrint,
        ));
    }
    let value: Value = if trimmed.starts_with('{') {
        serde_json::from_str(text).map_err(|e| DepthPoseError::json("intrinsics", &e))?
    } else {
        yaml_to_json(text)?
    };
    from_value(&value, options)
}

fn yaml_to_json(text: &str) -> Result<Value, DepthPoseError> {
    use yaml_rust::{Yaml, YamlLoader};
    fn convert(y: &Yaml) -> Value {
        match y {
            Yaml::Real(_) => y.as_f64().map_or(Value::Null, |f| {
                serde_json::Number::from_f64(f).map_or(Value::Null, Value::Number)
            }),
            Yaml::Integer(i) => Value::from(*i),
            Yaml::String(s) => Value::String(s.clone()),
            Yaml::Boolean(b) => Value::Bool(*b),
            Yaml::Array(a) => Value::Array(a.iter().map(convert).collect()),
            Yaml::Hash(h) => Value::Object(
                h.iter()
                    .filter_map(|(k, v)| {
                        let key = match k {
                            Yaml::String(s) => s.clone(),
                            Yaml::Integer(i) => i.to_string(),
                            _ => return None,
                        };
                        Some((key, convert(v)))
                    })
                    .collect(),
            ),
            _ => Value::Null,
        }
    }
    let docs = YamlLoader::load_from_str(text).map_err(|e| {
        bad(
            "yaml",
            format!(
                "line {}, column {}",
                e.marker().line() + 1,
                e.marker().col() + 1
            ),
            e.to_string(),
        )
    })?;
    // `rostopic echo` ends each message with `---`: the first document is the message.
    docs.iter()
        .map(convert)
        .find(Value::is_object)
        .ok_or_else(|| bad("yaml", "$", "no mapping in the file"))
}

/// A JSON number, or a float string, as f64.
fn num(map: &Map<String, Value>, keys: &[&'static str]) -> Option<(&'static str, f64)> {
    keys.iter()
        .find_map(|k| map.get(*k).and_then(Value::as_f64).map(|v| (*k, v)))
}

fn need(
    format: &'static str,
    map: &Map<String, Value>,
    keys: &[&'static str],
) -> Result<f64, DepthPoseError> {
    num(map, keys)
        .map(|(_, v)| v)
        .ok_or_else(|| bad(format, keys.join(" or "), "missing or not a number"))
}

/// A size given as an integer or an integral float (`640.0`, as Python dumps write).
fn size(
    format: &'static str,
    map: &Map<String, Value>,
    keys: &[&'static str],
) -> Result<u32, DepthPoseError> {
    let v = need(format, map, keys)?;
    if v.fract() == 0.0 && (1.0..=65_535.0).contains(&v) {
        #[allow(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            reason = "checked: an integer in [1, 65535]"
        )]
        Ok(v as u32)
    } else {
        Err(bad(
            format,
            keys[0],
            format!("{v} is not a whole number of pixels in [1, 65535]"),
        ))
    }
}

fn numbers(format: &'static str, at: &str, value: &Value) -> Result<Vec<f64>, DepthPoseError> {
    let Value::Array(items) = value else {
        return Err(bad(format, at, "expected a list of numbers"));
    };
    items
        .iter()
        .enumerate()
        .map(|(i, v)| {
            v.as_f64()
                .ok_or_else(|| bad(format, format!("{at}[{i}]"), format!("{v} is not a number")))
        })
        .collect()
}

fn model_from(
    format: &'static str,
    field: &str,
    value: Option<&Value>,
    plumb_bob_as: DistortionModel,
) -> Result<DistortionModel, DepthPoseError> {
    let model = match value {
        None | Some(Value::Null) => return Ok(DistortionModel::None),
        Some(Value::String(s)) if s.trim().is_empty() => return Ok(DistortionModel::None),
        Some(Value::String(s)) if s.trim().eq_ignore_ascii_case("plumb_bob") => {
            return Ok(plumb_bob_as);
        }
        Some(Value::String(s)) => DistortionModel::from_name(s),
        Some(Value::Number(n)) => DistortionModel::from_name(&n.to_string()),
        Some(_) => None,
    };
    model.ok_or_else(|| {
        bad(
            format,
            field,
            format!(
                "unknown distortion model {}; allowed: none, plumb_bob, rational_polynomial, \
                 equidistant, brown_conrady, inverse_brown_conrady, kannala_brandt4, ftheta",
                value.map_or_else(String::new, ToString::to_string)
            ),
        )
    })
}

fn build(
    format: &'static str,
    (width, height): (u32, u32),
    [fx, fy, ppx, ppy]: [f64; 4],
    model: DistortionModel,
    coeffs: &[f64],
) -> Result<Intrinsics, DepthPoseError> {
    // ROS writes an empty `D` (or zeros) for undistorted images.
    if model == DistortionModel::None && coeffs.iter().any(|c| *c != 0.0) {
        return Err(bad(
            format,
            "coeffs",
            "non-zero distortion coefficients without a distortion model",
        ));
    }
    let (five, rational) = split_coeffs(model, coeffs)?;
    Intrinsics::try_new(width, height, ppx, ppy, fx, fy, model, five)?
        .with_rational_coeffs(rational)
}

/// The object holding the intrinsics: the top level, or nested under the stream
/// (`color.intrinsics`, `color_intrinsics`, `color`) or `intrinsics`.
fn find_object<'a>(map: &'a Map<String, Value>, stream: &str) -> Option<&'a Map<String, Value>> {
    let has_focal = |m: &Map<String, Value>| {
        m.contains_key("fx")
            || m.contains_key("K")
            || m.contains_key("k")
            || m.contains_key("intrinsic_matrix")
            || m.contains_key("camera_matrix")
    };
    if has_focal(map) {
        return Some(map);
    }
    let stream = stream.to_ascii_lowercase();
    let candidates = [
        stream.clone(),
        format!("{stream}_intrinsics"),
        format!("{stream}_intrinsic"),
        "intrinsics".to_owned(),
        "intrinsic".to_owned(),
    ];
    for key in &candidates {
        let found = map
            .iter()
            .find(|(k, _)| k.to_ascii_lowercase() == *key)
            .and_then(|(_, v)| v.as_object());
        if let Some(m) = found.and_then(|inner| find_object(inner, &stream)) {
            return Some(m);
        }
    }
    None
}

fn from_value(
    value: &Value,
    options: &IntrinsicsOptions,
) -> Result<(Intrinsics, IntrinsicsFormat), DepthPoseError> {
    let Some(top) = value.as_object() else {
        return Err(bad("intrinsics", "$", "expected an object"));
    };
    let Some(map) = find_object(top, &options.stream) else {
        return Err(bad(
            "intrinsics",
            "$",
            format!(
                "no intrinsics found: expected fx/fy (RealSense), K or k (ROS camera_info), \
                 camera_matrix (ROS calibration file) or intrinsic_matrix (Open3D), at the top \
                 level or under {:?}, \"{}_intrinsics\" or \"intrinsics\"",
                options.stream.to_ascii_lowercase(),
                options.stream.to_ascii_lowercase()
            ),
        ));
    };
    if let Some(matrix) = map.get("intrinsic_matrix") {
        const F: &str = "open3d camera_intrinsic.json";
        let m = numbers(F, "intrinsic_matrix", matrix)?;
        if m.len() != 9 {
            return Err(bad(
                F,
                "intrinsic_matrix",
                format!("{} numbers, expected 9", m.len()),
            ));
        }
        // Column-major: [fx, 0, 0, 0, fy, 0, cx, cy, 1].
        if m[2] != 0.0 || m[5] != 0.0 || (m[8] - 1.0).abs() > 1e-12 {
            return Err(bad(
                F,
                "intrinsic_matrix",
                format!(
                    "{m:?} is not column-major [fx, 0, 0, 0, fy, 0, cx, cy, 1] as Open3D writes \
                     it (a row-major matrix has cx, cy at [2] and [5])"
                ),
            ));
        }
        let k = build(
            F,
            (size(F, map, &["width"])?, size(F, map, &["height"])?),
            [m[0], m[4], m[6], m[7]],
            DistortionModel::None,
            &[],
        )?;
        return Ok((k, IntrinsicsFormat::Open3d));
    }
    if let Some(matrix) = map.get("camera_matrix") {
        const F: &str = "ros calibration file";
        let data = |key: &str| -> Result<Vec<f64>, DepthPoseError> {
            match map.get(key).and_then(|v| v.get("data")) {
                Some(d) => numbers(F, &format!("{key}.data"), d),
                None => Ok(Vec::new()),
            }
        };
        let Some(d) = matrix.get("data") else {
            return Err(bad(F, "camera_matrix.data", "missing"));
        };
        let k = numbers(F, "camera_matrix.data", d)?;
        if k.len() != 9 {
            return Err(bad(
                F,
                "camera_matrix.data",
                format!("{} numbers, expected 9 (row-major 3x3)", k.len()),
            ));
        }
        let model = model_from(
            F,
            "distortion_model",
            map.get("distortion_model"),
            options.plumb_bob_as,
        )?;
        let coeffs = data("distortion_coefficients")?;
        let model = default_ros_model(model, &coeffs, options);
        let k = build(
            F,
            (
                size(F, map, &["image_width"])?,
                size(F, map, &["image_height"])?,
            ),
            [k[0], k[4], k[2], k[5]],
            model,
            &coeffs,
        )?;
        return Ok((k, IntrinsicsFormat::RosCalibrationFile));
    }
    if let Some((kkey, kvalue)) = ["K", "k"]
        .iter()
        .find_map(|key| map.get(*key).map(|v| (*key, v)))
    {
        const F: &str = "ros camera_info";
        let k = numbers(F, kkey, kvalue)?;
        if k.len() != 9 {
            return Err(bad(
                F,
                kkey,
                format!("{} numbers, expected 9 (row-major 3x3)", k.len()),
            ));
        }
        let dkey = if kkey == "K" { "D" } else { "d" };
        let coeffs = match map
            .get(dkey)
            .or_else(|| map.get(&dkey.to_ascii_uppercase()))
        {
            None | Some(Value::Null) => Vec::new(),
            Some(v) => numbers(F, dkey, v)?,
        };
        let model = model_from(
            F,
            "distortion_model",
            map.get("distortion_model"),
            options.plumb_bob_as,
        )?;
        let model = default_ros_model(model, &coeffs, options);
        if model == DistortionModel::RationalPolynomial && coeffs.len() != 8 && !coeffs.is_empty() {
            return Err(bad(
                F,
                dkey,
                format!(
                    "rational_polynomial has 8 coefficients [k1, k2, p1, p2, k3, k4, k5, k6], got {}",
                    coeffs.len()
                ),
            ));
        }
        if k[0] == 0.0 {
            return Err(bad(
                F,
                kkey,
                "fx is 0: an uncalibrated camera (ROS publishes K = 0 when it has no calibration)",
            ));
        }
        let intrinsics = build(
            F,
            (size(F, map, &["width"])?, size(F, map, &["height"])?),
            [k[0], k[4], k[2], k[5]],
            model,
            &coeffs,
        )?;
        return Ok((intrinsics, IntrinsicsFormat::RosCameraInfo));
    }
    const F: &str = "realsense json";
    let model = model_from(F, "model", map.get("model"), DistortionModel::BrownConrady)?;
    let coeffs = match map.get("coeffs") {
        None | Some(Value::Null) => Vec::new(),
        Some(v) => numbers(F, "coeffs", v)?,
    };
    let k = build(
        F,
        (size(F, map, &["width"])?, size(F, map, &["height"])?),
        [
            need(F, map, &["fx"])?,
            need(F, map, &["fy"])?,
            need(F, map, &["ppx", "cx"])?,
            need(F, map, &["ppy", "cy"])?,
        ],
        model,
        &coeffs,
    )?;
    Ok((k, IntrinsicsFormat::RealSenseJson))
}

/// A ROS message with no model but coefficients is `plumb_bob` (5) or
/// `rational_polynomial` (8), as ROS's own `image_geometry` assumes.
fn default_ros_model(
    model: DistortionModel,
    coeffs: &[f64],
    options: &IntrinsicsOptions,
) -> DistortionModel {
    if model != DistortionModel::None || coeffs.iter().all(|c| *c == 0.0) {
        model
    } else if coeffs.len() == 8 {
        DistortionModel::RationalPolynomial
    } else {
        options.plumb_bob_as
    }
}

/// `rs-enumerate-devices -c`: blocks headed ` Intrinsic of "<stream>" / WxH / {formats}`.
fn rs_enumerate(text: &str, options: &IntrinsicsOptions) -> Result<Intrinsics, DepthPoseError> {
    const F: &str = "rs-enumerate-devices -c";
    let lines: Vec<&str> = text.lines().collect();
    let mut found: Vec<(usize, String, (u32, u32))> = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let Some(rest) = line.trim().strip_prefix("Intrinsic of \"") else {
            continue;
        };
        let Some((name, tail)) = rest.split_once('"') else {
            continue;
        };
        let dims = tail
            .trim_start_matches([' ', '/'])
            .split_whitespace()
            .next()
            .and_then(|d| d.split_once('x'))
            .and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?)));
        if let Some(dims) = dims {
            found.push((i, name.to_owned(), dims));
        }
    }
    let matching: Vec<&(usize, String, (u32, u32))> = found
        .iter()
        .filter(|(_, name, dims)| {
            name.eq_ignore_ascii_case(&options.stream) && options.size.is_none_or(|s| s == *dims)
        })
        .collect();
    let listed = || {
        found
            .iter()
            .map(|(_, n, (w, h))| format!("{n} {w}x{h}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let &(start, _, (w, h)) = match matching.as_slice() {
        [one] => *one,
        [] => {
            return Err(bad(
                F,
                format!("stream {:?}", options.stream),
                format!(
                    "no intrinsics for {:?}{}; the file lists: {}",
                    options.stream,
                    options
                        .size
                        .map_or_else(String::new, |(w, h)| format!(" at {w}x{h}")),
                    listed()
                ),
            ));
        }
        several => {
            return Err(bad(
                F,
                format!("stream {:?}", options.stream),
                format!(
                    "listed at {} sizes ({}): choose one",
                    several.len(),
                    several
                        .iter()
                        .map(|(_, _, (w, h))| format!("{w}x{h}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        }
    };
    let mut map = Map::new();
    let mut coeffs = Vec::new();
    let mut model = None;
    for (offset, line) in lines[start + 1..].iter().enumerate() {
        let line_no = start + offset + 2;
        let Some((key, value)) = line.split_once(':') else {
            if line.trim().is_empty() || line.contains("NOT available") {
                break;
            }
            continue;
        };
        let key = key.trim();
        let value = value.trim();
        match key {
            "Width" | "Height" | "PPX" | "PPY" | "Fx" | "Fy" => {
                let v: f64 = value.parse().map_err(|_| {
                    bad(
                        F,
                        format!("line {line_no}, {key}"),
                        format!("{value:?} is not a number"),
                    )
                })?;
                map.insert(key.to_ascii_lowercase(), Value::from(v));
            }
            "Distortion" => model = Some(value.to_owned()),
            "Coeffs" => {
                coeffs = value
                    .split_whitespace()
                    .map(|c| {
                        c.parse::<f64>().map_err(|_| {
                            bad(
                                F,
                                format!("line {line_no}, Coeffs"),
                                format!("{c:?} is not a number"),
                            )
                        })
                    })
                    .collect::<Result<_, _>>()?;
            }
            "FOV (deg)" => break,
            _ if key.starts_with("Intrinsic of") => break,
            _ => {}
        }
    }
    let model = model_from(
        F,
        "Distortion",
        model.map(Value::String).as_ref(),
        DistortionModel::BrownConrady,
    )?;
    let k = build(
        F,
        (size(F, &map, &["width"])?, size(F, &map, &["height"])?),
        [
            need(F, &map, &["fx"])?,
            need(F, &map, &["fy"])?,
            need(F, &map, &["ppx"])?,
            need(F, &map, &["ppy"])?,
        ],
        model,
        &coeffs,
    )?;
    if (k.width, k.height) != (w, h) {
        return Err(bad(
            F,
            format!("line {}", start + 1),
            format!(
                "the header says {w}x{h} but the block {}x{}",
                k.width, k.height
            ),
        ));
    }
    Ok(k)
}

fn parse_floats(format: &'static str, at: &str, text: &str) -> Result<Vec<f64>, DepthPoseError> {
    text.split(|c: char| c.is_whitespace() || c == ',')
        .filter(|t| !t.is_empty())
        .map(|t| {
            t.parse::<f64>()
                .map_err(|_| bad(format, at, format!("{t:?} is not a number")))
        })
        .collect()
}

/// `[ 640x480  p[321.2 238.1]  f[615.4 615.6]  Inverse Brown Conrady [0 0 0 0 0] ]`.
fn pyrealsense_print(text: &str) -> Result<Intrinsics, DepthPoseError> {
    const F: &str = "pyrealsense2 print";
    let inner = text
        .trim()
        .strip_prefix('[')
        .and_then(|t| t.strip_suffix(']'))
        .ok_or_else(|| {
            bad(
                F,
                "$",
                "expected [ WxH  p[ppx ppy]  f[fx fy]  Model [coeffs] ]",
            )
        })?
        .trim();
    let (dims, rest) = inner
        .split_once(char::is_whitespace)
        .ok_or_else(|| bad(F, "size", "expected WxH first"))?;
    let (w, h) = dims
        .split_once('x')
        .and_then(|(w, h)| Some((w.parse::<u32>().ok()?, h.parse::<u32>().ok()?)))
        .ok_or_else(|| bad(F, "size", format!("{dims:?} is not WxH")))?;
    let bracket = |tag: &str, rest: &str| -> Result<(Vec<f64>, usize), DepthPoseError> {
        let start = rest
            .find(tag)
            .ok_or_else(|| bad(F, tag.to_owned(), "missing"))?
            + tag.len();
        let end = rest[start..]
            .find(']')
            .ok_or_else(|| bad(F, tag.to_owned(), "unclosed ["))?
            + start;
        Ok((parse_floats(F, tag, &rest[start..end])?, end + 1))
    };
    let (p, after_p) = bracket("p[", rest)?;
    let (f, after_f) = bracket("f[", rest)?;
    if p.len() != 2 || f.len() != 2 {
        return Err(bad(F, "p[] f[]", "expected two numbers in each"));
    }
    let tail = &rest[after_p.max(after_f)..];
    let open = tail
        .rfind('[')
        .ok_or_else(|| bad(F, "coeffs", "missing [k1 k2 p1 p2 k3]"))?;
    let model_name = tail[..open].trim();
    let close = tail[open..]
        .find(']')
        .ok_or_else(|| bad(F, "coeffs", "unclosed ["))?
        + open;
    let coeffs = parse_floats(F, "coeffs", &tail[open + 1..close])?;
    let model = model_from(
        F,
        "model",
        Some(&Value::String(model_name.to_owned())),
        DistortionModel::BrownConrady,
    )?;
    build(F, (w, h), [f[0], f[1], p[0], p[1]], model, &coeffs)
}

/// `width: 640, height: 480, ppx: 319.1, ppy: 234.4, fx: 597.3, fy: 597.3, model: Brown
/// Conrady, coeffs: [0, 0, 0, 0, 0]` (pyrealsense2 before 2.35).
fn pyrealsense_old_print(text: &str) -> Result<Intrinsics, DepthPoseError> {
    const F: &str = "pyrealsense2 print";
    let (head, coeffs) = text
        .split_once("coeffs:")
        .ok_or_else(|| bad(F, "coeffs", "missing"))?;
    let coeffs = coeffs
        .trim()
        .trim_start_matches('[')
        .split(']')
        .next()
        .unwrap_or_default();
    let coeffs = parse_floats(F, "coeffs", coeffs)?;
    let mut map = Map::new();
    let mut model = None;
    for part in head.split(',') {
        let Some((key, value)) = part.split_once(':') else {
            continue;
        };
        let (key, value) = (key.trim(), value.trim());
        if key == "model" {
            model = Some(Value::String(value.to_owned()));
        } else if let Ok(v) = value.parse::<f64>() {
            map.insert(key.to_owned(), Value::from(v));
        }
    }
    let model = model_from(F, "model", model.as_ref(), DistortionModel::BrownConrady)?;
    build(
        F,
        (size(F, &map, &["width"])?, size(F, &map, &["height"])?),
        [
            need(F, &map, &["fx"])?,
            need(F, &map, &["fy"])?,
            need(F, &map, &["ppx"])?,
            need(F, &map, &["ppy"])?,
        ],
        model,
        &coeffs,
    )
}

/// Intrinsics from the fields of a `sensor_msgs/CameraInfo` message (a ROS node's
/// subscription), read by the same rules as a `camera_info` file.
///
/// # Errors
/// As [`parse_intrinsics`] for a `camera_info`.
pub fn from_camera_info(
    width: u32,
    height: u32,
    distortion_model: &str,
    d: &[f64],
    k: &[f64; 9],
    options: &IntrinsicsOptions,
) -> Result<Intrinsics, DepthPoseError> {
    let value = serde_json::json!({
        "width": width,
        "height": height,
        "distortion_model": distortion_model,
        "d": d,
        "k": k,
    });
    from_value(&value, options).map(|(k, _)| k)
}
