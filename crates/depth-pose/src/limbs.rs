//! Surface-to-centre offsets from the limbs' cylinders, not only the joints' spheres.
//!
//! [`crate::JointDepthOffsets`] moves each lifted keypoint a fixed distance `r` along its
//! viewing ray: exact where the ray meets the joint's own round end (a sphere of radius `r`).
//! A joint in the middle of a limb (the elbow between upper arm and forearm, the wrist between
//! forearm and hand, each hip on the pelvis between the hip joints) is also inside a cylinder
//! of about that radius running along the limb. Where the limb runs from the joint toward the
//! camera, the ray to the joint's centre meets that cylinder first, `r / sin θ` in front of the
//! centre (`θ` the angle between the ray and the limb), so a fixed `r` places the joint too
//! near the camera. In an oblique view this moves the far hip forward by 1.5 cm (30° of
//! azimuth) to 10 cm (60°), which turns the hip line and tilts the trunk axis.
//!
//! [`apply_limb_offsets`] re-places those joints: from the limbs' directions as first lifted,
//! each joint's offset becomes the largest of its sphere's `r` and `r_limb / sin θ` over the
//! limbs that meet its ray in front of it (the ray's hit lies on the limb's side within the
//! limb's length), at most [`MAX_OFFSET_FACTOR`] times `r`, in a few passes (the directions
//! move a little with the joints).
//!
//! **The lower trunk.** Seen from above with the trunk leaning toward the camera, a hip's ray
//! meets the belly before the pelvis: the lower trunk rises from the hip line along the trunk's
//! axis (hips' midpoint to shoulders' midpoint). Beside each hip it is modelled as a capsule of
//! the trunk's half depth (0.09 m) whose axis runs parallel to the trunk's, 7 cm from the hip
//! toward the other hip, from 5 cm above the hip line to half the trunk's length: the
//! validation body's lower trunk (`crate::synthetic`), the same way every radius here is the
//! validation body's. Without it, a standing operator leaning 20-30° seen from 20-30° above
//! had a hip 2-3 cm too near the camera, the trunk's flexion read 1.4° low and the neck's (against
//! the trunk) as much high; on the placement sweep, noise-free, the trunk flexion's bias fell
//! from -0.49° to -0.08°, the trunk twist's rms error from 2.6° to 0.5°.
//!
//! The upper arm leaving a shoulder toward the camera moves it back too, but only the shoulder
//! nearer the camera is re-placed: the far arm's elbow is often hidden behind the trunk, its
//! depth the chest's, and the far shoulder then went 4-10 cm too far back (tried on the
//! placement sweep); the near arm is on the camera's side of the trunk.

use nalgebra::{Point3, Vector3};

use crate::coco::Joint;
use crate::estimate::KeypointMiss;
use crate::live::JointDepthOffsets;

/// The largest offset, as a multiple of the joint's own: a limb seen nearly end-on (`sin θ`
/// below 1/3) hides the joint behind it, and the depth says nothing better then.
pub const MAX_OFFSET_FACTOR: f64 = 3.0;

/// The hand continues the forearm past the wrist; its half thickness relative to the wrist's
/// offset (an adult hand is about 2.5 cm thick over the palm against a 3 cm wrist radius).
const HAND_RADIUS_FRACTION: f64 = 0.8;

/// The hand's length from the wrist keypoint toward the knuckles, metres.
const HAND_LENGTH_M: f64 = 0.08;

/// Passes of [`apply_limb_offsets`]: the limbs' directions move with the joints (a fixed
/// point; four passes bring a far hip seen at 45° within 1 mm).
const PASSES: usize = 4;

/// A joint, its own offset, and up to two limbs leaving it (the joint at the limb's other end,
/// the limb's radius).
type Limb = (Joint, f64, [Option<(Joint, f64)>; 2]);

type Lifted = Result<Point3<f64>, KeypointMiss>;

/// How far in front of the joint `j` its viewing ray meets a limb of radius `radius_m` running
/// from `j` along the unit direction `u` for `length_m`, if it does.
fn limb_hit(j: &Point3<f64>, u: &Vector3<f64>, length_m: f64, radius_m: f64) -> Option<f64> {
    let d = j.coords.try_normalize(1e-9)?;
    // Back along the ray from the joint (toward the camera) is -d; the limb is met there
    // only where it runs toward the camera (u . d < 0).
    let c = u.dot(&d);
    if c >= 0.0 {
        return None;
    }
    let sin = (1.0 - c * c).max(0.0).sqrt();
    let t = radius_m / sin.max(1e-6);
    // The hit's place along the limb: t |c| from the joint.
    (t * -c <= length_m).then_some(t)
}

/// The joints re-placed and the limbs that may hide each one's centre behind their side.
fn limbs(offsets: &JointDepthOffsets) -> [Limb; 8] {
    let shoulder = offsets.shoulder_m;
    let hip = offsets.hip_m;
    let elbow = offsets.elbow_m;
    let wrist = offsets.wrist_m;
    [
        // The upper arm leaves the shoulder with the elbow's radius (the nearer shoulder only,
        // see the module docs).
        (
            Joint::LeftShoulder,
            shoulder,
            [Some((Joint::LeftElbow, elbow)), None],
        ),
        (
            Joint::RightShoulder,
            shoulder,
            [Some((Joint::RightElbow, elbow)), None],
        ),
        // The pelvis runs between the hips; the thigh is thinner than the pelvis.
        (Joint::LeftHip, hip, [Some((Joint::RightHip, hip)), None]),
        (Joint::RightHip, hip, [Some((Joint::LeftHip, hip)), None]),
        // The upper arm has the elbow's radius, the forearm the wrist's.
        (
            Joint::LeftElbow,
            elbow,
            [
                Some((Joint::LeftShoulder, elbow)),
                Some((Joint::LeftWrist, wrist)),
            ],
        ),
        (
            Joint::RightElbow,
            elbow,
            [
                Some((Joint::RightShoulder, elbow)),
                Some((Joint::RightWrist, wrist)),
            ],
        ),
        // The forearm toward the elbow; the hand (beyond the wrist) is handled apart.
        (
            Joint::LeftWrist,
            wrist,
            [Some((Joint::LeftElbow, wrist)), None],
        ),
        (
            Joint::RightWrist,
            wrist,
            [Some((Joint::RightElbow, wrist)), None],
        ),
    ]
}

/// The lower trunk beside each hip: a capsule of this radius (the trunk's half depth)...
const LOWER_TRUNK_RADIUS_M: f64 = 0.09;
/// ...whose axis runs parallel to the trunk's this far from the hip toward the other hip...
const LOWER_TRUNK_MEDIAL_M: f64 = 0.07;
/// ...from this far above the hip line (its round end) to half the trunk's length.
const LOWER_TRUNK_START_M: f64 = 0.05;

/// How far in front of the hip `joint` its viewing ray enters the lower trunk beside it
/// (module docs), if it does: the first of the capsule's side and round end along the ray
/// from the camera. `None` for other joints or while a shoulder or hip is unknown.
fn lower_trunk_hit(points: &[Lifted; 17], joint: Joint) -> Option<f64> {
    let other = match joint {
        Joint::LeftHip => Joint::RightHip,
        Joint::RightHip => Joint::LeftHip,
        _ => return None,
    };
    let p = |j: Joint| points[j.index()].ok();
    let (ls, rs, hip, other_hip) = (
        p(Joint::LeftShoulder)?,
        p(Joint::RightShoulder)?,
        p(joint)?,
        p(other)?,
    );
    let axis = (ls.coords + rs.coords - hip.coords - other_hip.coords) / 2.0;
    let length = axis.norm() / 2.0 - LOWER_TRUNK_START_M;
    let u = axis.try_normalize(1e-6)?;
    let inward = other_hip - hip;
    let inward = (inward - inward.dot(&u) * u).try_normalize(1e-6)?;
    // The capsule's axis from its round end `a`, camera frame.
    let a = hip.coords + LOWER_TRUNK_MEDIAL_M * inward + LOWER_TRUNK_START_M * u;
    let range = hip.coords.norm();
    let d = hip.coords.try_normalize(1e-9)?;
    let r = LOWER_TRUNK_RADIUS_M;
    // Entry of the ray `lambda d` into the infinite cylinder, kept where it lies along the
    // capsule's straight part; and into the sphere of the round end.
    let mut entry = f64::INFINITY;
    let d_perp = d - d.dot(&u) * u;
    let a_perp = a - a.dot(&u) * u;
    let qa = d_perp.norm_squared();
    let qb = d_perp.dot(&a_perp);
    let qc = a_perp.norm_squared() - r * r;
    let disc = qb * qb - qa * qc;
    if qa > 1e-12 && disc >= 0.0 {
        let lambda = (qb - disc.sqrt()) / qa;
        let along = (lambda * d - a).dot(&u);
        if (0.0..=length.max(0.0)).contains(&along) {
            entry = entry.min(lambda);
        }
    }
    let b = d.dot(&a);
    let disc = b * b - a.norm_squared() + r * r;
    if disc >= 0.0 {
        entry = entry.min(b - disc.sqrt());
    }
    let in_front = range - entry;
    (in_front.is_finite() && in_front > 0.0).then_some(in_front)
}

/// Whether `joint` is the shoulder farther from the camera (both shoulders known).
fn far_shoulder(points: &[Lifted; 17], joint: Joint) -> bool {
    let other = match joint {
        Joint::LeftShoulder => Joint::RightShoulder,
        Joint::RightShoulder => Joint::LeftShoulder,
        _ => return false,
    };
    match (points[joint.index()], points[other.index()]) {
        (Ok(a), Ok(b)) => a.coords.norm() > b.coords.norm(),
        _ => true,
    }
}

/// Re-places hips, elbows, wrists and the nearer shoulder behind the limb cylinders their rays meet first (module
/// docs). `points` are the joints as lifted with `offsets`' fixed distances; a joint whose
/// neighbours are unknown keeps its fixed offset.
pub fn apply_limb_offsets(points: &mut [Lifted; 17], offsets: &JointDepthOffsets) {
    if !offsets.limb_cylinders {
        return;
    }
    let table = limbs(offsets);
    // The fixed offset each joint was lifted with, then the one applied so far.
    let mut applied = table.map(|(_, r, _)| r);
    for _ in 0..PASSES {
        let current = *points;
        for (k, (joint, r, neighbours)) in table.iter().enumerate() {
            let Ok(j) = current[joint.index()] else {
                continue;
            };
            if far_shoulder(&current, *joint) {
                continue;
            }
            let mut offset = *r;
            for (other, radius) in neighbours.iter().flatten() {
                let Ok(o) = current[other.index()] else {
                    continue;
                };
                let Some(u) = (o - j).try_normalize(1e-6) else {
                    continue;
                };
                if let Some(t) = limb_hit(&j, &u, (o - j).norm(), *radius) {
                    offset = offset.max(t);
                }
                // The hand continues the forearm beyond the wrist.
                if matches!(joint, Joint::LeftWrist | Joint::RightWrist) {
                    if let Some(t) = limb_hit(&j, &-u, HAND_LENGTH_M, HAND_RADIUS_FRACTION * radius)
                    {
                        offset = offset.max(t);
                    }
                }
            }
            // The lower trunk rises from the hips along the trunk's axis (hips' midpoint to
            // shoulders' midpoint): seen from above with the trunk leaning toward the camera,
            // a hip's ray meets the belly before the pelvis.
            if let Some(t) = lower_trunk_hit(&current, *joint) {
                offset = offset.max(t);
            }
            let offset = offset.min(MAX_OFFSET_FACTOR * r);
            let range = j.coords.norm();
            if range > 0.0 {
                let moved = j.coords * ((range + offset - applied[k]) / range);
                points[joint.index()] = Ok(Point3::from(moved));
                applied[k] = offset;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lower_trunk_is_met_where_a_march_along_the_hip_ray_first_enters_it() {
        // A trunk leaning toward a camera 25 degrees above: hips 2 m ahead, 0.3 m apart, the
        // shoulders 0.5 m up the leaning axis. Brute force: march from the camera along the
        // left hip's ray to the first point within 0.09 m of the capsule's axis segment.
        let lean = 20_f64.to_radians();
        let el = 25_f64.to_radians();
        // Body (x right, y forward, z up) to camera: the camera looks along -y from above.
        let to_cam = |b: Vector3<f64>| {
            let (x, y, z) = (b.x, b.y, b.z);
            // Camera axes in the body frame: right -x, down, forward (toward the body).
            let fwd = Vector3::new(0.0, -el.cos(), -el.sin());
            let down = Vector3::new(0.0, el.sin(), -el.cos());
            let right = Vector3::new(-1.0, 0.0, 0.0);
            let p = Vector3::new(x, y, z) - Vector3::new(0.0, 2.0 * el.cos(), 2.0 * el.sin());
            Point3::new(p.dot(&right), p.dot(&down), p.dot(&fwd))
        };
        let up = Vector3::new(0.0, lean.sin(), lean.cos());
        let mut points = [Err(KeypointMiss::NotDetected); 17];
        let lh_b = Vector3::new(-0.15, 0.0, 0.0);
        let rh_b = Vector3::new(0.15, 0.0, 0.0);
        points[Joint::LeftHip.index()] = Ok(to_cam(lh_b));
        points[Joint::RightHip.index()] = Ok(to_cam(rh_b));
        points[Joint::LeftShoulder.index()] = Ok(to_cam(Vector3::new(-0.19, 0.0, 0.0) + 0.5 * up));
        points[Joint::RightShoulder.index()] = Ok(to_cam(Vector3::new(0.19, 0.0, 0.0) + 0.5 * up));
        let got = lower_trunk_hit(&points, Joint::LeftHip).unwrap();
        let j = to_cam(lh_b);
        let a = to_cam(lh_b + Vector3::new(0.07, 0.0, 0.0) + 0.05 * up);
        let b = to_cam(lh_b + Vector3::new(0.07, 0.0, 0.0) + 0.25 * up);
        let seg = b - a;
        let dist = |p: Point3<f64>| {
            let t = ((p - a).dot(&seg) / seg.norm_squared()).clamp(0.0, 1.0);
            (p - (a + t * seg)).norm()
        };
        let d = j.coords.try_normalize(1e-9).unwrap();
        let mut lambda = 0.0;
        while dist(Point3::from(lambda * d)) > 0.09 {
            lambda += 1e-5;
        }
        let want = j.coords.norm() - lambda;
        assert!(
            want > 0.08,
            "the belly is well in front of the hip here: {want}"
        );
        assert!((got - want).abs() < 1e-4, "{got} against {want}");
        // Only hips have a lower trunk beside them.
        assert!(lower_trunk_hit(&points, Joint::Nose).is_none());
    }

    #[test]
    fn a_limb_toward_the_camera_is_met_r_over_sin_theta_in_front() {
        // Joint 2 m ahead; a limb toward the camera at 30 degrees from the ray: 0.1 / sin 30.
        let j = Point3::new(0.0, 0.0, 2.0);
        let a = 30_f64.to_radians();
        let u = Vector3::new(a.sin(), 0.0, -a.cos());
        let t = limb_hit(&j, &u, 1.0, 0.1).unwrap();
        assert!((t - 0.2).abs() < 1e-12, "{t}");
        // Brute force: march back along the ray to the first point 0.1 from the limb's axis.
        let d = Vector3::z();
        let mut s = 0.5;
        let dist = |s: f64| {
            let p = j - s * d;
            let w = p - j;
            (w - w.dot(&u) * u).norm()
        };
        while dist(s) > 0.1 {
            s -= 1e-5;
        }
        assert!((s - t).abs() < 1e-4, "{s} vs {t}");
        // Away from the camera, or too short to reach the hit: not met.
        assert!(limb_hit(&j, &-u, 1.0, 0.1).is_none());
        assert!(limb_hit(&j, &u, 0.1, 0.1).is_none());
    }

    #[test]
    fn the_far_hip_of_an_oblique_view_moves_back_and_the_near_one_stays() {
        // Hips 0.3 m apart across the line of sight at 45 degrees; the right hip is nearer.
        let a = 45_f64.to_radians();
        let mid = Vector3::new(0.0, 0.0, 2.0);
        let across = Vector3::new(a.cos(), 0.0, -a.sin());
        let truth_l = Point3::from(mid - 0.15 * across);
        let truth_r = Point3::from(mid + 0.15 * across);
        let o = JointDepthOffsets::default();
        // What the fixed offset gives for a cylinder of radius 0.1 seen at angle theta: the
        // surface r / sin(theta) in front, then 0.1 behind it.
        let ray_l = truth_l.coords / truth_l.coords.norm();
        let sin_l = (1.0 - ray_l.dot(&across).powi(2)).sqrt();
        let lifted_l = Point3::from(truth_l.coords - (0.1 / sin_l - 0.1) * ray_l);
        let mut points = [Err(KeypointMiss::NotDetected); 17];
        points[Joint::LeftHip.index()] = Ok(lifted_l);
        points[Joint::RightHip.index()] = Ok(truth_r);
        apply_limb_offsets(&mut points, &o);
        let l = points[Joint::LeftHip.index()].unwrap();
        let r = points[Joint::RightHip.index()].unwrap();
        assert!((l - truth_l).norm() < 0.001, "{}", (l - truth_l).norm());
        assert!((r - truth_r).norm() < 1e-12);
        // Turned off: unchanged.
        let mut off = [Err(KeypointMiss::NotDetected); 17];
        off[Joint::LeftHip.index()] = Ok(lifted_l);
        off[Joint::RightHip.index()] = Ok(truth_r);
        apply_limb_offsets(
            &mut off,
            &JointDepthOffsets {
                limb_cylinders: false,
                ..o
            },
        );
        assert_eq!(off[Joint::LeftHip.index()], Ok(lifted_l));
    }
}
