//! Camera intrinsics in the RealSense layout and pixel ↔ point (de)projection.
//!
//! Conventions follow librealsense (`doc/projection.md`): pixel `[0, 0]` is the centre of
//! the top-left pixel, `+u` right, `+v` down; points are in metres with `+x` right, `+y`
//! down, `+z` forward, origin at the imager's centre. `coeffs` are `[k1, k2, p1, p2, k3]`.
//!
//! Two deprojection variants exist in librealsense's history and both are implemented
//! ([`DeprojectionVariant`]); see `docs/depth-pose.md` for the choice.

use nalgebra::{Point2, Point3};
use serde::{Deserialize, Serialize};

use crate::error::DepthPoseError;

/// The distortion model of a stream (librealsense's `rs2_distortion`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DistortionModel {
    /// Rectilinear images, no distortion.
    None,
    /// Brown–Conrady with the tangential terms applied to the radially distorted point
    /// (forward only: librealsense cannot deproject it, and neither can we).
    ModifiedBrownConrady,
    /// "Inverse" Brown–Conrady: the colour stream of D400 cameras often reports it.
    InverseBrownConrady,
    /// The F-theta fisheye model (`coeffs[0]` is the field-of-view parameter).
    Ftheta,
    /// The standard (OpenCV `plumb_bob`) Brown–Conrady model; D400 depth streams report it
    /// with all-zero coefficients.
    BrownConrady,
    /// The Kannala–Brandt equidistant fisheye model with four coefficients.
    KannalaBrandt4,
    /// OpenCV's rational model (ROS `rational_polynomial`): the radial factor
    /// `(1 + k1 r² + k2 r⁴ + k3 r⁶) / (1 + k4 r² + k5 r⁴ + k6 r⁶)` with the tangential terms
    /// of `plumb_bob`; `k4..k6` are [`Intrinsics::rational_coeffs`].
    RationalPolynomial,
}

impl DistortionModel {
    /// Parses the names people write for a model: `brown_conrady`, `Brown Conrady`,
    /// `RS2_DISTORTION_BROWN_CONRADY`, `distortion.brown_conrady` (pyrealsense2) or the
    /// `rs2_distortion` number (0 none, 1 modified, 2 inverse, 3 ftheta, 4 Brown–Conrady,
    /// 5 Kannala–Brandt 4). ROS's `plumb_bob` maps to Brown–Conrady and `equidistant` to
    /// Kannala–Brandt 4.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        let lower = name.trim().to_ascii_lowercase().replace([' ', '-'], "_");
        let bare = lower
            .strip_prefix("rs2_distortion_")
            .or_else(|| lower.strip_prefix("distortion."))
            .unwrap_or(&lower);
        Some(match bare {
            "none" | "0" => Self::None,
            "modified_brown_conrady" | "1" => Self::ModifiedBrownConrady,
            "inverse_brown_conrady" | "2" => Self::InverseBrownConrady,
            "ftheta" | "3" => Self::Ftheta,
            "brown_conrady" | "plumb_bob" | "4" => Self::BrownConrady,
            "kannala_brandt4" | "kannala_brandt_4" | "equidistant" | "5" => Self::KannalaBrandt4,
            "rational_polynomial" => Self::RationalPolynomial,
            _ => return None,
        })
    }

    /// The `snake_case` name used in our JSON files.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::ModifiedBrownConrady => "modified_brown_conrady",
            Self::InverseBrownConrady => "inverse_brown_conrady",
            Self::Ftheta => "ftheta",
            Self::BrownConrady => "brown_conrady",
            Self::KannalaBrandt4 => "kannala_brandt4",
            Self::RationalPolynomial => "rational_polynomial",
        }
    }
}

/// Which librealsense deprojection to mirror for [`DistortionModel::InverseBrownConrady`].
///
/// The two differ only when the stream reports inverse Brown–Conrady with non-zero
/// coefficients; D435 colour streams usually report zeros, and then both give the pinhole result.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DeprojectionVariant {
    /// librealsense since PR #8523 (merged March 2021, `src/rs.cpp`): ten fixed-point
    /// iterations that invert `rs2_project_point_to_pixel`, so projecting the result gives
    /// back the pixel. The default: it is what every current SDK does.
    #[default]
    Iterative,
    /// The older header-only `rsutil.h`: one closed-form evaluation of the polynomial,
    /// the coefficients read as undistortion coefficients. Choose it for data whose
    /// intrinsics were calibrated against that behaviour.
    ClosedForm,
}

/// Intrinsics of one stream, with RealSense's field names (`rs2_intrinsics`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Intrinsics {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Principal point, horizontal, in pixels from the centre of the top-left pixel.
    pub ppx: f64,
    /// Principal point, vertical, in pixels.
    pub ppy: f64,
    /// Focal length in multiples of the pixel width.
    pub fx: f64,
    /// Focal length in multiples of the pixel height.
    pub fy: f64,
    /// Distortion model.
    pub model: DistortionModel,
    /// Distortion coefficients `[k1, k2, p1, p2, k3]` (Kannala–Brandt: `[k1, k2, k3, k4, 0]`;
    /// F-theta: `[w, 0, 0, 0, 0]`).
    pub coeffs: [f64; 5],
    /// `[k4, k5, k6]` of [`DistortionModel::RationalPolynomial`] (the denominator of its
    /// radial factor); zero and unused for every other model.
    #[serde(default)]
    pub rational_coeffs: [f64; 3],
}

/// The JSON form: the model may be a name or a number, and `coeffs` may be shorter than 5.
#[derive(Deserialize)]
struct IntrinsicsJson {
    width: u32,
    height: u32,
    ppx: f64,
    ppy: f64,
    fx: f64,
    fy: f64,
    #[serde(default)]
    model: Option<serde_json::Value>,
    #[serde(default)]
    coeffs: Vec<f64>,
}

/// The radial factor's numerator and denominator of the Brown–Conrady family at `r2`.
fn radial(coeffs: &[f64; 5], rational: &[f64; 3], r2: f64) -> (f64, f64) {
    let [k1, k2, _, _, k3] = *coeffs;
    let [k4, k5, k6] = *rational;
    (
        1.0 + ((k3 * r2 + k2) * r2 + k1) * r2,
        1.0 + ((k6 * r2 + k5) * r2 + k4) * r2,
    )
}

impl Intrinsics {
    /// Checks and builds intrinsics.
    ///
    /// # Errors
    /// [`DepthPoseError::InvalidIntrinsics`] naming the field when a size is zero, a focal
    /// length is not positive and finite, a principal point or coefficient is not finite, or
    /// the model is [`DistortionModel::ModifiedBrownConrady`] (it cannot be deprojected).
    #[allow(
        clippy::too_many_arguments,
        reason = "mirrors rs2_intrinsics field by field"
    )]
    pub fn try_new(
        width: u32,
        height: u32,
        ppx: f64,
        ppy: f64,
        fx: f64,
        fy: f64,
        model: DistortionModel,
        coeffs: [f64; 5],
    ) -> Result<Self, DepthPoseError> {
        let bad = |field: &'static str, reason: String| DepthPoseError::InvalidIntrinsics {
            field,
            reason,
        };
        if width == 0 || height == 0 {
            return Err(bad(
                "width/height",
                format!("image size {width}x{height} must be at least 1x1"),
            ));
        }
        for (field, value) in [("fx", fx), ("fy", fy)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(bad(field, format!("{value} must be a finite number > 0")));
            }
        }
        for (field, value) in [("ppx", ppx), ("ppy", ppy)] {
            if !value.is_finite() {
                return Err(bad(field, format!("{value} must be finite")));
            }
        }
        if let Some(i) = coeffs.iter().position(|c| !c.is_finite()) {
            return Err(bad(
                "coeffs",
                format!("coeffs[{i}] = {} must be finite", coeffs[i]),
            ));
        }
        if model == DistortionModel::ModifiedBrownConrady {
            return Err(bad(
                "model",
                "modified_brown_conrady is forward-only: librealsense cannot deproject it; \
                 use the stream's inverse or standard Brown-Conrady intrinsics"
                    .to_owned(),
            ));
        }
        if model == DistortionModel::Ftheta && coeffs[0].abs() < 1e-12 {
            return Err(bad(
                "coeffs",
                "ftheta needs a non-zero coeffs[0]".to_owned(),
            ));
        }
        Ok(Self {
            width,
            height,
            ppx,
            ppy,
            fx,
            fy,
            model,
            coeffs,
            rational_coeffs: [0.0; 3],
        })
    }

    /// Sets `[k4, k5, k6]` of [`DistortionModel::RationalPolynomial`].
    ///
    /// # Errors
    /// [`DepthPoseError::InvalidIntrinsics`] when a coefficient is not finite, or non-zero for
    /// another model (they would be ignored).
    pub fn with_rational_coeffs(mut self, k4_k6: [f64; 3]) -> Result<Self, DepthPoseError> {
        if let Some(i) = k4_k6.iter().position(|c| !c.is_finite()) {
            return Err(DepthPoseError::InvalidIntrinsics {
                field: "coeffs",
                reason: format!("coeffs[{}] = {} must be finite", i + 5, k4_k6[i]),
            });
        }
        if self.model != DistortionModel::RationalPolynomial && k4_k6.iter().any(|c| *c != 0.0) {
            return Err(DepthPoseError::InvalidIntrinsics {
                field: "coeffs",
                reason: format!(
                    "{} takes 5 coefficients; k4..k6 {k4_k6:?} belong to rational_polynomial",
                    self.model.name()
                ),
            });
        }
        self.rational_coeffs = k4_k6;
        Ok(self)
    }

    /// Pinhole intrinsics without distortion (model `none`).
    ///
    /// # Errors
    /// As [`Intrinsics::try_new`].
    pub fn pinhole(
        width: u32,
        height: u32,
        ppx: f64,
        ppy: f64,
        fx: f64,
        fy: f64,
    ) -> Result<Self, DepthPoseError> {
        Self::try_new(
            width,
            height,
            ppx,
            ppy,
            fx,
            fy,
            DistortionModel::None,
            [0.0; 5],
        )
    }

    /// Reads intrinsics from JSON with RealSense's field names, for example
    /// `{"width": 640, "height": 480, "ppx": 321.2, "ppy": 238.9, "fx": 615.4, "fy": 615.6,
    /// "model": "inverse_brown_conrady", "coeffs": [0, 0, 0, 0, 0]}`. A missing `model` means
    /// `none`; missing trailing coefficients are zero.
    ///
    /// # Errors
    /// [`DepthPoseError::Json`] for malformed JSON or missing fields,
    /// [`DepthPoseError::InvalidIntrinsics`] for values [`Intrinsics::try_new`] rejects.
    pub fn from_json_str(text: &str) -> Result<Self, DepthPoseError> {
        let raw: IntrinsicsJson =
            serde_json::from_str(text).map_err(|e| DepthPoseError::json("intrinsics", &e))?;
        let model = match &raw.model {
            None | Some(serde_json::Value::Null) => Some(DistortionModel::None),
            Some(serde_json::Value::Number(n)) => DistortionModel::from_name(&n.to_string()),
            Some(serde_json::Value::String(s)) => DistortionModel::from_name(s),
            Some(_) => Option::None,
        }
        .ok_or_else(|| DepthPoseError::InvalidIntrinsics {
            field: "model",
            reason: format!(
                "unknown distortion model {}; allowed: none, brown_conrady, inverse_brown_conrady, \
                 kannala_brandt4, ftheta (or the rs2_distortion number)",
                raw.model
                    .as_ref()
                    .map_or_else(String::new, ToString::to_string)
            ),
        })?;
        let (coeffs, rational) = split_coeffs(model, &raw.coeffs)?;
        Self::try_new(
            raw.width, raw.height, raw.ppx, raw.ppy, raw.fx, raw.fy, model, coeffs,
        )?
        .with_rational_coeffs(rational)
    }

    /// Deprojects a pixel with a depth (the point's `z`, metres) to a point in the camera frame,
    /// as `rs2_deproject_pixel_to_point` does for the chosen variant.
    ///
    /// Brown–Conrady (standard) always uses the iterative inversion: the old `rsutil.h`
    /// asserted on it and otherwise ignored the coefficients, which no one should mirror.
    #[must_use]
    pub fn deproject(
        &self,
        pixel: Point2<f64>,
        depth_m: f64,
        variant: DeprojectionVariant,
    ) -> Point3<f64> {
        let ray = self.ray(pixel, variant);
        Point3::new(depth_m * ray.0, depth_m * ray.1, depth_m)
    }

    /// The normalised image coordinates `(x, y)` of a pixel (the ray through it is `(x, y, 1)`).
    #[must_use]
    pub fn ray(&self, pixel: Point2<f64>, variant: DeprojectionVariant) -> (f64, f64) {
        let x = (pixel.x - self.ppx) / self.fx;
        let y = (pixel.y - self.ppy) / self.fy;
        let [k1, k2, p1, p2, k3] = self.coeffs;
        // All-zero coefficients (what D435 streams report) are the pinhole model in every
        // variant of the Brown-Conrady family: skip the iterations.
        let zero = self.coeffs.iter().all(|c| *c == 0.0);
        match self.model {
            DistortionModel::None | DistortionModel::ModifiedBrownConrady => (x, y),
            DistortionModel::InverseBrownConrady
            | DistortionModel::BrownConrady
            | DistortionModel::RationalPolynomial
                if zero && self.rational_coeffs.iter().all(|c| *c == 0.0) =>
            {
                (x, y)
            }
            DistortionModel::InverseBrownConrady => match variant {
                DeprojectionVariant::ClosedForm => {
                    let r2 = x * x + y * y;
                    let f = 1.0 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2;
                    let ux = x * f + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
                    let uy = y * f + 2.0 * p2 * x * y + p1 * (r2 + 2.0 * y * y);
                    (ux, uy)
                }
                DeprojectionVariant::Iterative => {
                    // Inverts the projection with tangential terms on the radially
                    // distorted point (x_q = x f(r²)).
                    let (mut ux, mut uy) = (x, y);
                    for _ in 0..10 {
                        let r2 = ux * ux + uy * uy;
                        let icdist = 1.0 / (1.0 + ((k3 * r2 + k2) * r2 + k1) * r2);
                        let xq = ux / icdist;
                        let yq = uy / icdist;
                        let dx = 2.0 * p1 * xq * yq + p2 * (r2 + 2.0 * xq * xq);
                        let dy = 2.0 * p2 * xq * yq + p1 * (r2 + 2.0 * yq * yq);
                        ux = (x - dx) * icdist;
                        uy = (y - dy) * icdist;
                    }
                    (ux, uy)
                }
            },
            DistortionModel::BrownConrady | DistortionModel::RationalPolynomial => {
                // OpenCV's `undistortPoints` fixed point (the rational model's denominator is
                // 1 for plain Brown-Conrady).
                let rational = if self.model == DistortionModel::RationalPolynomial {
                    self.rational_coeffs
                } else {
                    [0.0; 3]
                };
                let (mut ux, mut uy) = (x, y);
                for _ in 0..10 {
                    let r2 = ux * ux + uy * uy;
                    let (num, den) = radial(&self.coeffs, &rational, r2);
                    let icdist = den / num;
                    let dx = 2.0 * p1 * ux * uy + p2 * (r2 + 2.0 * ux * ux);
                    let dy = 2.0 * p2 * ux * uy + p1 * (r2 + 2.0 * uy * uy);
                    ux = (x - dx) * icdist;
                    uy = (y - dy) * icdist;
                }
                (ux, uy)
            }
            DistortionModel::Ftheta => {
                // The exact inverse of the F-theta projection, r_d = atan(2 r tan(w/2)) / w.
                // librealsense's deprojection divides by atan(2 tan(w/2)) instead of
                // 2 tan(w/2), which does not invert its own projection; we do not mirror that
                // (F-theta is a T265 fisheye model, no D400 stream uses it).
                let rd = x.hypot(y).max(f64::EPSILON);
                let w = k1;
                let r = (w * rd).tan() / (2.0 * (w / 2.0).tan());
                (x * r / rd, y * r / rd)
            }
            DistortionModel::KannalaBrandt4 => {
                let rd = x.hypot(y).max(f64::EPSILON);
                let [c1, c2, c3, c4, _] = self.coeffs;
                let mut theta = rd;
                for _ in 0..4 {
                    let t2 = theta * theta;
                    let f = theta * (1.0 + t2 * (c1 + t2 * (c2 + t2 * (c3 + t2 * c4)))) - rd;
                    if f.abs() < f64::EPSILON {
                        break;
                    }
                    let df =
                        1.0 + t2 * (3.0 * c1 + t2 * (5.0 * c2 + t2 * (7.0 * c3 + 9.0 * t2 * c4)));
                    theta -= f / df;
                }
                let r = theta.tan();
                (x * r / rd, y * r / rd)
            }
        }
    }

    /// Projects a camera-frame point to a pixel, as the current `rs2_project_point_to_pixel`
    /// does: standard Brown–Conrady for [`DistortionModel::BrownConrady`], tangential terms on
    /// the radially distorted point for the (modified and) inverse model.
    ///
    /// Returns `None` for points at or behind the camera (`z <= 0`).
    #[must_use]
    pub fn project(&self, point: &Point3<f64>) -> Option<Point2<f64>> {
        if point.z.is_nan() || point.z <= 0.0 {
            return None;
        }
        let mut x = point.x / point.z;
        let mut y = point.y / point.z;
        let [k1, k2, p1, p2, k3] = self.coeffs;
        match self.model {
            DistortionModel::None => {}
            DistortionModel::ModifiedBrownConrady | DistortionModel::InverseBrownConrady => {
                let r2 = x * x + y * y;
                let f = 1.0 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2;
                x *= f;
                y *= f;
                let dx = x + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
                let dy = y + 2.0 * p2 * x * y + p1 * (r2 + 2.0 * y * y);
                x = dx;
                y = dy;
            }
            DistortionModel::BrownConrady | DistortionModel::RationalPolynomial => {
                let r2 = x * x + y * y;
                let (num, den) = radial(&self.coeffs, &self.rational_coeffs, r2);
                let f = num / den;
                let dx = x * f + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
                let dy = y * f + 2.0 * p2 * x * y + p1 * (r2 + 2.0 * y * y);
                x = dx;
                y = dy;
            }
            DistortionModel::Ftheta => {
                let r = x.hypot(y).max(f64::EPSILON);
                let w = k1;
                let rd = (1.0 / w) * (2.0 * r * (w / 2.0).tan()).atan();
                x *= rd / r;
                y *= rd / r;
            }
            DistortionModel::KannalaBrandt4 => {
                let r = x.hypot(y).max(f64::EPSILON);
                let [c1, c2, c3, c4, _] = self.coeffs;
                let theta = r.atan();
                let t2 = theta * theta;
                let series = 1.0 + t2 * (c1 + t2 * (c2 + t2 * (c3 + t2 * c4)));
                let rd = theta * series;
                x *= rd / r;
                y *= rd / r;
            }
        }
        Some(Point2::new(x * self.fx + self.ppx, y * self.fy + self.ppy))
    }

    /// Whether a pixel lies inside the image (pixel centres `0..width-1`, `0..height-1`,
    /// with half a pixel of border).
    #[must_use]
    pub fn contains(&self, pixel: Point2<f64>) -> bool {
        pixel.x >= -0.5
            && pixel.y >= -0.5
            && pixel.x < f64::from(self.width) - 0.5
            && pixel.y < f64::from(self.height) - 0.5
    }
}

/// Splits a coefficient list into `[k1, k2, p1, p2, k3]` and the rational model's
/// `[k4, k5, k6]`; missing trailing coefficients are zero.
pub(crate) fn split_coeffs(
    model: DistortionModel,
    given: &[f64],
) -> Result<([f64; 5], [f64; 3]), DepthPoseError> {
    let max = if model == DistortionModel::RationalPolynomial {
        8
    } else {
        5
    };
    if given.len() > max {
        return Err(DepthPoseError::InvalidIntrinsics {
            field: "coeffs",
            reason: format!(
                "{} coefficients given, at most {max} allowed for {} ({})",
                given.len(),
                model.name(),
                if max == 8 {
                    "[k1, k2, p1, p2, k3, k4, k5, k6]"
                } else {
                    "[k1, k2, p1, p2, k3]"
                }
            ),
        });
    }
    let mut coeffs = [0.0; 5];
    let mut rational = [0.0; 3];
    for (i, c) in given.iter().enumerate() {
        if i < 5 {
            coeffs[i] = *c;
        } else {
            rational[i - 5] = *c;
        }
    }
    Ok((coeffs, rational))
}

impl<'de> Deserialize<'de> for Intrinsics {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let value = serde_json::Value::deserialize(deserializer)?;
        Self::from_json_str(&value.to_string()).map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn d435_like(model: DistortionModel, coeffs: [f64; 5]) -> Intrinsics {
        Intrinsics::try_new(640, 480, 321.5, 238.25, 615.0, 616.0, model, coeffs).unwrap()
    }

    #[test]
    fn pinhole_deprojection_matches_the_formula() {
        let k = d435_like(DistortionModel::None, [0.0; 5]);
        let p = k.deproject(
            Point2::new(400.0, 100.0),
            1.25,
            DeprojectionVariant::Iterative,
        );
        assert_relative_eq!(p.x, 1.25 * (400.0 - 321.5) / 615.0, epsilon = 1e-12);
        assert_relative_eq!(p.y, 1.25 * (100.0 - 238.25) / 616.0, epsilon = 1e-12);
        assert_relative_eq!(p.z, 1.25, epsilon = 1e-12);
    }

    #[test]
    fn zero_coefficients_give_the_pinhole_result_for_every_model_and_variant() {
        let pinhole = d435_like(DistortionModel::None, [0.0; 5]);
        for model in [
            DistortionModel::BrownConrady,
            DistortionModel::InverseBrownConrady,
        ] {
            let k = d435_like(model, [0.0; 5]);
            for variant in [
                DeprojectionVariant::Iterative,
                DeprojectionVariant::ClosedForm,
            ] {
                let a = k.deproject(Point2::new(17.0, 460.0), 0.9, variant);
                let b = pinhole.deproject(Point2::new(17.0, 460.0), 0.9, variant);
                assert_relative_eq!(a, b, epsilon = 1e-12);
            }
        }
    }

    /// The old rsutil.h closed form, evaluated by hand for one pixel.
    #[test]
    fn closed_form_inverse_brown_conrady_matches_a_hand_computation() {
        let k = Intrinsics::try_new(
            640,
            480,
            320.0,
            240.0,
            600.0,
            600.0,
            DistortionModel::InverseBrownConrady,
            [0.1, -0.05, 0.001, -0.002, 0.01],
        )
        .unwrap();
        // x = (500 - 320) / 600 = 0.3, y = (90 - 240) / 600 = -0.25.
        // r2 = 0.09 + 0.0625 = 0.1525; f = 1 + 0.01525 - 0.05 * 0.023256 + 0.01 * 0.003547 = 1.0141227.
        let (x, y, r2) = (0.3_f64, -0.25_f64, 0.1525_f64);
        let f = 1.0 + 0.1 * r2 - 0.05 * r2.powi(2) + 0.01 * r2.powi(3);
        let ux = x * f + 2.0 * 0.001 * x * y + (-0.002) * (r2 + 2.0 * x * x);
        let uy = y * f + 2.0 * (-0.002) * x * y + 0.001 * (r2 + 2.0 * y * y);
        let p = k.deproject(
            Point2::new(500.0, 90.0),
            2.0,
            DeprojectionVariant::ClosedForm,
        );
        assert_relative_eq!(p.x, 2.0 * ux, epsilon = 1e-12);
        assert_relative_eq!(p.y, 2.0 * uy, epsilon = 1e-12);
        // Spelled out: ux = 0.3042368 - 0.00015 - 0.000665, uy = -0.2535307 + 0.0003 + 0.0002775.
        assert_relative_eq!(p.x, 2.0 * 0.303_421_796, epsilon = 1e-8);
        assert_relative_eq!(p.y, 2.0 * -0.252_953_163, epsilon = 1e-8);
    }

    /// The iterative variants invert the projection (a second formulation: the forward model).
    #[test]
    fn iterative_deprojection_inverts_the_projection() {
        for model in [
            DistortionModel::BrownConrady,
            DistortionModel::InverseBrownConrady,
        ] {
            let k = d435_like(model, [0.12, -0.21, 0.0012, -0.0008, 0.09]);
            for &(u, v) in &[
                (320.0, 240.0),
                (10.0, 12.0),
                (630.0, 470.0),
                (100.0, 400.0),
                (500.0, 50.0),
            ] {
                let p = k.deproject(Point2::new(u, v), 1.0, DeprojectionVariant::Iterative);
                let back = k.project(&p).unwrap();
                assert!(
                    (back.x - u).abs() < 0.02 && (back.y - v).abs() < 0.02,
                    "{model:?} ({u}, {v}) -> {back}"
                );
            }
        }
    }

    #[test]
    fn fisheye_models_round_trip() {
        let kb = d435_like(
            DistortionModel::KannalaBrandt4,
            [-0.01, 0.04, -0.04, 0.007, 0.0],
        );
        let ft = d435_like(DistortionModel::Ftheta, [0.92, 0.0, 0.0, 0.0, 0.0]);
        for k in [kb, ft] {
            for &(x, y) in &[(0.1, -0.2), (0.4, 0.3), (-0.6, 0.05)] {
                let p = Point3::new(x, y, 1.0);
                let px = k.project(&p).unwrap();
                let q = k.deproject(px, 1.0, DeprojectionVariant::Iterative);
                assert_relative_eq!(q, p, epsilon = 1e-5);
            }
        }
    }

    #[test]
    fn the_two_variants_differ_for_nonzero_inverse_coefficients() {
        let k = d435_like(
            DistortionModel::InverseBrownConrady,
            [0.12, -0.21, 0.0012, -0.0008, 0.09],
        );
        let a = k.deproject(Point2::new(20.0, 20.0), 1.0, DeprojectionVariant::Iterative);
        let b = k.deproject(
            Point2::new(20.0, 20.0),
            1.0,
            DeprojectionVariant::ClosedForm,
        );
        assert!((a - b).norm() > 1e-3);
    }

    #[test]
    fn json_with_realsense_fields_and_names() {
        let k = Intrinsics::from_json_str(
            r#"{"width": 640, "height": 480, "ppx": 321.2, "ppy": 238.9, "fx": 615.4, "fy": 615.6,
                "model": "RS2_DISTORTION_INVERSE_BROWN_CONRADY", "coeffs": [0.1, 0, 0, 0, 0]}"#,
        )
        .unwrap();
        assert_eq!(k.model, DistortionModel::InverseBrownConrady);
        assert_relative_eq!(k.coeffs[0], 0.1);
        assert_eq!(
            DistortionModel::from_name("distortion.brown_conrady"),
            Some(DistortionModel::BrownConrady)
        );
        assert_eq!(
            DistortionModel::from_name("Inverse Brown Conrady"),
            Some(DistortionModel::InverseBrownConrady)
        );
        assert_eq!(
            DistortionModel::from_name("4"),
            Some(DistortionModel::BrownConrady)
        );
        let numeric = Intrinsics::from_json_str(
            r#"{"width": 2, "height": 2, "ppx": 1, "ppy": 1, "fx": 1, "fy": 1, "model": 2}"#,
        )
        .unwrap();
        assert_eq!(numeric.model, DistortionModel::InverseBrownConrady);
    }

    #[test]
    fn bad_intrinsics_are_errors_naming_the_field() {
        let err = Intrinsics::from_json_str(
            r#"{"width": 640, "height": 480, "ppx": 1, "ppy": 1, "fx": -3, "fy": 1}"#,
        )
        .unwrap_err();
        assert!(err.to_string().contains("fx"), "{err}");
        let err = Intrinsics::from_json_str(
            r#"{"width": 640, "height": 480, "ppx": 1, "ppy": 1, "fx": 3, "fy": 1, "model": "modified_brown_conrady"}"#,
        )
        .unwrap_err();
        assert!(err.to_string().contains("model"), "{err}");
        let err = Intrinsics::from_json_str(
            r#"{"width": 640, "height": 480, "ppx": 1, "ppy": 1, "fx": 3, "fy": 1, "model": "x"}"#,
        )
        .unwrap_err();
        assert!(
            err.to_string().contains("unknown distortion model"),
            "{err}"
        );
        let err = Intrinsics::from_json_str(r#"{"width": 640}"#).unwrap_err();
        assert!(matches!(err, DepthPoseError::Json { line: 1, .. }), "{err}");
        // The place is given once (serde_json's own " at line 1 column 14" is cut).
        assert_eq!(err.to_string().matches("line 1").count(), 1, "{err}");
        assert!(err.to_string().contains("missing field `height`"), "{err}");
    }
}
