//! A rigid fit of the head to the five COCO face keypoints (nose, eyes, ears).
//!
//! The head model of [`crate::HeadModel`] places the head's centre from the depth of its
//! visible surface and orients it from the ears and the nose. This module refines that
//! pose: the head is a rigid body carrying a template of the five face keypoints (offsets in
//! the head frame, `x` to the operator's right, `y` forward, `z` up, origin at the ears'
//! midpoint); its centre and rotation minimise the squared reprojection error of the
//! template's points against the detected pixels (each `keypoint_sigma_px`), plus the
//! centre's distance along the viewing ray from where the depth put it (`centre_depth_sigma_m`).
//! Gauss–Newton on six parameters (centre offset, rotation vector), a numerical Jacobian of
//! the camera's own projection (distortion included), from the model's first estimate.
//!
//! Why: the nose alone against the ears' midpoint gives the head's turn from two lateral
//! image offsets; the eyes add two more points that move with the turn, and every point
//! pins the centre across the line of sight. No allocation.

use nalgebra::{Matrix3, Point2, Point3, Rotation3, SMatrix, SVector, Vector3};

use crate::camera::Intrinsics;

/// The face keypoints in COCO order: nose, left eye, right eye, left ear, right ear.
pub(crate) const FACE: usize = 5;

/// What the fit needs besides the pixels.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FaceFit {
    /// The face keypoints in the head frame (COCO order), metres.
    pub template_m: [Vector3<f64>; FACE],
    /// The detector's pixel noise per coordinate.
    pub keypoint_sigma_px: f64,
    /// The centre's uncertainty along the viewing ray, metres.
    pub centre_depth_sigma_m: f64,
}

/// The fitted head: its centre (camera frame) and `camera_from_head`'s rotation (columns:
/// right, forward, up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct HeadPose {
    pub centre: Vector3<f64>,
    pub rotation: Matrix3<f64>,
}

const RESIDUALS: usize = 2 * FACE + 1;
const ITERATIONS: usize = 8;

/// Residuals of the pose `(centre, rotation)`: pixels (scaled by the pixel sigma; 0 for a
/// missing keypoint) and the centre's offset along `ray` from `centre0` (scaled by its sigma).
fn residuals(
    intrinsics: &Intrinsics,
    fit: &FaceFit,
    pixels: &[Option<Point2<f64>>; FACE],
    centre0: &Vector3<f64>,
    ray: &Vector3<f64>,
    pose: &HeadPose,
) -> Option<SVector<f64, RESIDUALS>> {
    let mut r = SVector::<f64, RESIDUALS>::zeros();
    for (k, (pixel, t)) in pixels.iter().zip(&fit.template_m).enumerate() {
        let Some(p) = pixel else { continue };
        let q = intrinsics.project(&Point3::from(pose.centre + pose.rotation * t))?;
        r[2 * k] = (q.x - p.x) / fit.keypoint_sigma_px;
        r[2 * k + 1] = (q.y - p.y) / fit.keypoint_sigma_px;
    }
    r[2 * FACE] = (pose.centre - centre0).dot(ray) / fit.centre_depth_sigma_m;
    Some(r)
}

/// The pose moved by `step`: centre offset (metres) and rotation vector (radians, camera frame).
fn moved(pose: &HeadPose, step: &SVector<f64, 6>) -> HeadPose {
    let rotation = Rotation3::new(Vector3::new(step[3], step[4], step[5])).into_inner();
    HeadPose {
        centre: pose.centre + Vector3::new(step[0], step[1], step[2]),
        rotation: rotation * pose.rotation,
    }
}

/// Refines `start` (whose centre lies on the unit viewing `ray` where the depth put it) to
/// the face keypoints; `None` when fewer than three are given or a point leaves the image
/// plane (the caller keeps `start`).
pub(crate) fn fit_face(
    intrinsics: &Intrinsics,
    fit: &FaceFit,
    pixels: &[Option<Point2<f64>>; FACE],
    ray: &Vector3<f64>,
    start: &HeadPose,
) -> Option<HeadPose> {
    if pixels.iter().filter(|p| p.is_some()).count() < 3 {
        return None;
    }
    let centre0 = start.centre;
    let mut pose = *start;
    let mut r = residuals(intrinsics, fit, pixels, &centre0, ray, &pose)?;
    for _ in 0..ITERATIONS {
        let mut jacobian = SMatrix::<f64, RESIDUALS, 6>::zeros();
        for i in 0..6 {
            // Metres for the centre, radians for the rotation: 1e-6 of either is far below
            // the pixel noise and far above rounding.
            let mut step = SVector::<f64, 6>::zeros();
            step[i] = 1e-6;
            let ri = residuals(intrinsics, fit, pixels, &centre0, ray, &moved(&pose, &step))?;
            jacobian.set_column(i, &((ri - r) / 1e-6));
        }
        let normal = jacobian.transpose() * jacobian + SMatrix::<f64, 6, 6>::identity() * 1e-9;
        let step = -normal.cholesky()?.solve(&(jacobian.transpose() * r));
        pose = moved(&pose, &step);
        // Keep the rotation orthonormal (the small-angle steps drift by rounding only).
        pose.rotation = Rotation3::from_matrix(&pose.rotation).into_inner();
        r = residuals(intrinsics, fit, pixels, &centre0, ray, &pose)?;
        if step.norm() < 1e-9 {
            break;
        }
    }
    Some(pose)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::DistortionModel;

    fn template() -> FaceFit {
        FaceFit {
            template_m: [
                Vector3::new(0.0, 0.09, -0.02),
                Vector3::new(-0.03, 0.075, 0.02),
                Vector3::new(0.03, 0.075, 0.02),
                Vector3::new(-0.075, 0.0, 0.0),
                Vector3::new(0.075, 0.0, 0.0),
            ],
            keypoint_sigma_px: 1.5,
            centre_depth_sigma_m: 0.005,
        }
    }

    /// A head 2 m in front of a distorted camera, facing it (its forward is the camera's -z,
    /// its up the camera's -y), then turned by `turn` about its up and bent by `bend` about
    /// its right axis.
    fn pose(turn_deg: f64, bend_deg: f64, centre: Vector3<f64>) -> HeadPose {
        let facing = Matrix3::from_columns(&[-Vector3::x(), -Vector3::z(), -Vector3::y()]);
        let turn = Rotation3::from_axis_angle(&Vector3::z_axis(), turn_deg.to_radians());
        let bend = Rotation3::from_axis_angle(&Vector3::x_axis(), -bend_deg.to_radians());
        HeadPose {
            centre,
            rotation: facing * turn.matrix() * bend.matrix(),
        }
    }

    fn camera() -> Intrinsics {
        Intrinsics::try_new(
            640,
            480,
            320.5,
            239.5,
            615.0,
            615.0,
            DistortionModel::BrownConrady,
            [0.1, -0.05, 0.001, -0.001, 0.0],
        )
        .unwrap()
    }

    #[test]
    fn exact_keypoints_give_back_the_pose_from_a_wrong_start() {
        let k = camera();
        let fit = template();
        for (turn, bend, centre) in [
            (25.0, 10.0, Vector3::new(0.1, -0.3, 2.0)),
            (-30.0, 20.0, Vector3::new(-0.4, 0.2, 1.2)),
            (0.0, 0.0, Vector3::new(0.0, 0.0, 3.0)),
        ] {
            let truth = pose(turn, bend, centre);
            let pixels = fit
                .template_m
                .map(|t| k.project(&Point3::from(truth.centre + truth.rotation * t)));
            let ray = centre.try_normalize(1e-9).unwrap();
            // The start: the centre 1.5 cm off across the ray, the head turned 10 degrees
            // less and bent 6 degrees more than it is.
            let across = ray.cross(&Vector3::y()).try_normalize(1e-9).unwrap();
            let start = pose(turn - 10.0, bend + 6.0, centre + 0.015 * across);
            let got = fit_face(&k, &fit, &pixels, &ray, &start).unwrap();
            assert!((got.centre - truth.centre).norm() < 1e-6, "centre {got:?}");
            // Each column's error is the rotation's angle there (radians, small angles).
            let off = (got.rotation - truth.rotation).abs().max();
            assert!(off < 1e-6, "turn {turn}, bend {bend}: off by {off}");
        }
    }

    #[test]
    fn the_depth_pins_the_centre_along_the_ray_and_two_keypoints_are_too_few() {
        let k = camera();
        let fit = template();
        let truth = pose(15.0, 5.0, Vector3::new(0.05, -0.1, 2.0));
        let mut pixels = fit
            .template_m
            .map(|t| k.project(&Point3::from(truth.centre + truth.rotation * t)));
        let ray = truth.centre.try_normalize(1e-9).unwrap();
        // Started 3 cm too far along the ray: the keypoints cannot tell depth at 2 m, the
        // depth term keeps it there (its sigma, 5 mm, against 1.5 px of 31 px of ear span).
        let start = HeadPose {
            centre: truth.centre + 0.03 * ray,
            ..truth
        };
        let got = fit_face(&k, &fit, &pixels, &ray, &start).unwrap();
        assert!(((got.centre - truth.centre).dot(&ray) - 0.03).abs() < 0.005);
        pixels[0] = None;
        pixels[1] = None;
        pixels[2] = None;
        assert!(fit_face(&k, &fit, &pixels, &ray, &truth).is_none());
    }
}
