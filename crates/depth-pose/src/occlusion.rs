//! Self-occlusion of the shoulders and hips, from a calibrated torso.
//!
//! A body part in front of a shoulder or a hip gives its keypoint that part's depth: the
//! lifted joint comes out nearer the camera than it is, never farther. The four torso joints
//! (left and right shoulder, left and right hip) are a nearly rigid, nearly planar, symmetric
//! quadrilateral (an isosceles trapezoid).
//!
//! **Where the check sees the joints** ([`torso_for_check`]). A fixed surface-to-centre offset
//! is wrong wherever a limb leaving the joint runs toward the camera: the pelvis for the far
//! hip of an oblique view, the upper arm for the nearer shoulder
//! ([`crate::limbs::apply_limb_offsets`]), and, not in that module, the thigh of a seated
//! operator (toward a frontal camera it hides the hip's own surface: the hips came out
//! 7-40 cm too near, and a torso calibrated that way changed shape with the trunk's lean and
//! put the misfit on a shoulder) and the lower trunk leaning toward a camera above. Each hip is
//! re-placed behind those; a hip whose ray runs along its thigh past the knee (or meets it
//! more than [`crate::limbs::MAX_OFFSET_FACTOR`] offsets in front) is *free*: its depth is only
//! a bound. A joint taken as hidden keeps its first lifted place, and the others are re-placed
//! without it (a hidden hip would turn the pelvis and move the other hip).
//!
//! **Calibration** ([`TorsoCalibration`]): the six distances' medians over the first frames
//! whose torso is coplanar (within [`PLANAR_M`]) and symmetric (within [`SYMMETRY_M`]), or
//! whose one hidden (or free) joint the other three and the symmetry place on its ray behind
//! its depth: at 60° the far shoulder is behind the chest seen from below even in a relaxed
//! posture, and a torso calibrated with it there is the wrong shape.
//!
//! **The check** ([`hidden_torso_joints`]): each frame's four joints are explained by the
//! hypothesis that fits best: none hidden, or one or two hidden, each hidden joint moved back
//! along its own viewing ray by at least the tolerance (occlusion only brings a depth nearer),
//! free hips moved back at no cost. A hypothesis's cost is the squared misfit of the six
//! distances (scale [`LENGTH_SCALE_M`]) and of the trapezoid's closure `(RS − LS) − k (RH −
//! LH)`, `k` the calibrated shoulder-to-hip width ratio, which moves linearly with a joint's
//! depth even where every distance is across the line of sight (a frontal view), scale
//! [`CLOSURE_SCALE_M`], plus [`HIDDEN_PENALTY`] per hidden joint. The distances tell which
//! joint of a diagonal pair moved (the closure alone cannot).
//!
//! Two joints are the most a frame can lose this way, three moved in all: with three hidden,
//! one visible joint and the calibrated shape do not place the torso.

use nalgebra::{Point3, Vector3};

use crate::coco::Joint;
use crate::estimate::KeypointMiss;
use crate::live::JointDepthOffsets;

/// The torso joints, in the order used here: left shoulder, right shoulder, left hip, right
/// hip (COCO indices).
pub(crate) const TORSO: [usize; 4] = [5, 6, 11, 12];

/// The six distances: the shoulder line, the hip line, the left and right sides, the two
/// diagonals (indices into [`TORSO`]).
const PAIRS: [(usize, usize); 6] = [(0, 1), (2, 3), (0, 2), (1, 3), (0, 3), (1, 2)];

/// The plausible range of each distance for calibration, metres.
const PAIR_RANGE_M: [[f64; 2]; 6] = [
    [0.2, 0.6],
    [0.12, 0.5],
    [0.25, 0.8],
    [0.25, 0.8],
    [0.3, 1.0],
    [0.3, 1.0],
];

/// A calibration frame's torso must be this planar: the fourth joint within this distance of
/// the plane of the other three, metres. A frame with a torso joint already hidden (the far
/// shoulder behind the chest in an oblique view) is not taken.
pub(crate) const PLANAR_M: f64 = 0.04;
/// A calibration frame's torso must be this symmetric: its two sides, and its two diagonals,
/// equal within this, metres. A torso is symmetric; a frame whose far shoulder is behind the
/// chest (an oblique view from below) is not, though it can be planar.
pub(crate) const SYMMETRY_M: f64 = 0.03;
/// Misfit of a distance counted as one unit of cost, metres.
pub(crate) const LENGTH_SCALE_M: f64 = 0.02;
/// Misfit of the trapezoid's closure counted as one unit of cost, metres.
pub(crate) const CLOSURE_SCALE_M: f64 = 0.03;
/// Cost of declaring a joint hidden (a visible joint must misfit by more than this).
pub(crate) const HIDDEN_PENALTY: f64 = 16.0;
/// How far behind its lifted place a hidden joint is searched, beyond the tolerance, metres.
const SEARCH_M: f64 = 0.6;
/// The coarse search's step, then the fine one's, metres.
const COARSE_STEP_M: f64 = 0.05;
const FINE_STEP_M: f64 = 0.01;

/// The calibrated torso: six distances (metres) once calibrated.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TorsoCalibration {
    samples: [[f64; MAX_SAMPLES]; 6],
    count: usize,
    lengths_m: Option<[f64; 6]>,
}

const MAX_SAMPLES: usize = 64;

impl TorsoCalibration {
    pub(crate) const EMPTY: Self = Self {
        samples: [[0.0; MAX_SAMPLES]; 6],
        count: 0,
        lengths_m: None,
    };

    /// The six calibrated distances: shoulder line, hip line, left side, right side, left
    /// shoulder to right hip, right shoulder to left hip.
    pub(crate) fn lengths_m(&self) -> Option<[f64; 6]> {
        self.lengths_m
    }

    /// Takes one frame's torso for calibration ([`calibration_torso`]) when its distances are
    /// plausible. `place` is as for [`hidden_torso_joints`].
    pub(crate) fn add(
        &mut self,
        place: impl Fn(u32) -> Option<Placed>,
        wanted: usize,
        tolerance_m: f64,
    ) {
        let wanted = wanted.clamp(1, MAX_SAMPLES);
        if self.lengths_m.is_some() || self.count >= wanted {
            return;
        }
        let Some(p) = calibration_torso(place, tolerance_m) else {
            return;
        };
        let d = PAIRS.map(|(a, b)| (p[a] - p[b]).norm());
        if !d
            .iter()
            .zip(PAIR_RANGE_M)
            .all(|(l, [lo, hi])| (lo..=hi).contains(l))
        {
            return;
        }
        for (s, l) in self.samples.iter_mut().zip(d) {
            s[self.count] = l;
        }
        self.count += 1;
        if self.count == wanted {
            let n = self.count;
            self.lengths_m = Some(std::array::from_fn(|i| {
                let s = &mut self.samples[i][..n];
                s.sort_by(f64::total_cmp);
                s[n / 2]
            }));
        }
    }
}

/// The torso a calibration frame gives: the four joints when they are coplanar within
/// [`PLANAR_M`] and symmetric within [`SYMMETRY_M`]. Otherwise, when exactly one joint lies in
/// front of where the other three and the torso's symmetry put it (its partner mirrored
/// across the other pair's perpendicular bisector plane: an isosceles trapezoid), by at least
/// `tolerance_m`, and its pixel ray passes within [`PLANAR_M`] of that place, the three with
/// that place: the joint is hidden (the far shoulder behind the chest seen from below, the
/// near hip behind the hanging arm seen from above) and the other three say where it is.
/// A free hip (its depth only a bound, [`torso_for_check`]) is completed in the same way when
/// it is the only one; with both hips free the frame does not calibrate. `None` when neither
/// holds.
fn calibration_torso(
    place: impl Fn(u32) -> Option<Placed>,
    tolerance_m: f64,
) -> Option<[Point3<f64>; 4]> {
    let (p, free) = place(0)?;
    let frees = free.iter().filter(|f| **f).count();
    let d = PAIRS.map(|(a, b)| (p[a] - p[b]).norm());
    if frees == 0
        && planar_deviation_m(&p) <= PLANAR_M
        && (d[2] - d[3]).abs() <= SYMMETRY_M
        && (d[4] - d[5]).abs() <= SYMMETRY_M
    {
        return Some(p);
    }
    if frees > 1 {
        return None;
    }
    let mut found = None;
    for j in 0..4 {
        if frees == 1 && !free[j] {
            continue;
        }
        // The three others re-placed without this one.
        let Some((p, _)) = place(1 << j) else {
            continue;
        };
        // The partner across the symmetry, and the other pair, whose bisector is the mirror.
        let (partner, a, b) = match j {
            0 => (1, 2, 3),
            1 => (0, 2, 3),
            2 => (3, 0, 1),
            _ => (2, 0, 1),
        };
        let Some(e) = (p[b] - p[a]).try_normalize(1e-9) else {
            continue;
        };
        let mid = Point3::from((p[a].coords + p[b].coords) / 2.0);
        let q = p[partner] - 2.0 * (p[partner] - mid).dot(&e) * e;
        let Some(ray) = p[j].coords.try_normalize(1e-9) else {
            continue;
        };
        let along = q.coords.dot(&ray);
        let off_ray = (q.coords - along * ray).norm();
        // A free hip's depth is only a bound: its place need only be behind it.
        let least = if free[j] { -PLANAR_M } else { tolerance_m };
        if off_ray <= PLANAR_M && along - p[j].coords.norm() >= least {
            if found.is_some() {
                return None;
            }
            let mut c = p;
            c[j] = q;
            found = Some(c);
        }
    }
    found
}

/// The distance of the fourth point from the plane of the first three, metres (infinite when
/// those are collinear).
fn planar_deviation_m(p: &[Point3<f64>; 4]) -> f64 {
    let n = (p[1] - p[0]).cross(&(p[2] - p[0]));
    match n.try_normalize(1e-12) {
        Some(n) => (p[3] - p[0]).dot(&n).abs(),
        None => f64::INFINITY,
    }
}

/// Joint centres in [`TORSO`]'s order and which are free, as [`torso_for_check`] places them.
pub(crate) type Placed = ([Point3<f64>; 4], [bool; 4]);

/// The thigh's radius as a fraction of the hip's depth offset (the renderer's 7 cm thigh
/// against its 10 cm pelvis; an adult thigh just below the groin is about 14 cm thick).
const THIGH_RADIUS_FRACTION: f64 = 0.7;

/// The lower trunk's depth in front of the hips' plane, at the hips' lateral place, as a
/// fraction of the hip's depth offset (the renderer's: 5.7 cm against the pelvis's 10 cm; the
/// trunk is rounder than the pelvis is wide). A trunk leaning toward a camera above hides the
/// hips' own surface behind it.
const TRUNK_RADIUS_FRACTION: f64 = 0.6;

/// Passes of the thigh's re-placement of a hip (its direction moves with the hip).
const THIGH_PASSES: usize = 4;

/// Where the ray to a hip meets a limb leaving it: its thigh (the cylinder from the hip to
/// the knee) or its side of the lower trunk (toward the shoulder).
enum LimbHit {
    /// Not in front of the hip: the thigh runs away from the camera.
    None,
    /// On the thigh's side, this far in front of the hip's centre, metres.
    Side(f64),
    /// Past the limb's end: the ray runs along it (for the thigh, its depth is then the
    /// knee's or the shin's).
    Past,
}

fn limb_hit(hip: &Point3<f64>, knee: &Point3<f64>, radius_m: f64) -> LimbHit {
    let (Some(d), Some(u)) = (
        hip.coords.try_normalize(1e-9),
        (knee - hip).try_normalize(1e-6),
    ) else {
        return LimbHit::None;
    };
    let c = u.dot(&d);
    if c >= 0.0 {
        return LimbHit::None;
    }
    let sin = (1.0 - c * c).max(0.0).sqrt();
    let t = radius_m / sin.max(1e-6);
    if t * -c > (knee - hip).norm() {
        LimbHit::Past
    } else {
        LimbHit::Side(t)
    }
}

/// The torso joints as the check sees them, from the joints lifted with `offsets`' fixed
/// distances: re-placed behind the limb cylinders their rays meet first
/// ([`crate::limbs::apply_limb_offsets`]: the pelvis for a hip, the upper arm for the nearer
/// shoulder), and each hip behind its thigh where the knee is known (a seated operator's
/// thighs run toward a frontal camera and hide the hips' own surface). A hip whose ray meets
/// the thigh more than [`crate::limbs::MAX_OFFSET_FACTOR`] times its offset in front, or runs
/// past the knee, is *free*: its depth says only that the hip lies behind it. `None` when a
/// torso joint is unknown. The joints in `without` (a bit set over [`TORSO`]) are taken as
/// hidden: they stay where first lifted (their depth is their occluder's, so a re-placement
/// from it says nothing), and the others are re-placed without them (a hidden hip's place
/// would turn the pelvis, and so move the other hip).
pub(crate) fn torso_for_check(
    lifted: &[Result<Point3<f64>, KeypointMiss>; 17],
    offsets: &JointDepthOffsets,
    without: u32,
) -> Option<Placed> {
    let mut corrected = *lifted;
    for (k, i) in TORSO.into_iter().enumerate() {
        if without & (1 << k) != 0 {
            corrected[i] = Err(KeypointMiss::NotDetected);
        }
    }
    crate::limbs::apply_limb_offsets(&mut corrected, offsets);
    let mut p = [Point3::origin(); 4];
    for (k, (q, i)) in p.iter_mut().zip(TORSO).enumerate() {
        *q = if without & (1 << k) != 0 {
            lifted[i].ok()?
        } else {
            corrected[i].ok()?
        };
    }
    let mut free = [false; 4];
    if !offsets.limb_cylinders {
        return Some((p, free));
    }
    let radius = THIGH_RADIUS_FRACTION * offsets.hip_m;
    let cap = crate::limbs::MAX_OFFSET_FACTOR * offsets.hip_m;
    let trunk_radius = TRUNK_RADIUS_FRACTION * offsets.hip_m;
    for (k, hip, knee, shoulder) in [
        (2, Joint::LeftHip, Joint::LeftKnee, 0),
        (3, Joint::RightHip, Joint::RightKnee, 1),
    ] {
        if without & (1 << k) != 0 {
            continue;
        }
        let Ok(first) = lifted[hip.index()] else {
            continue;
        };
        let Some(ray) = first.coords.try_normalize(1e-9) else {
            continue;
        };
        let knee = lifted[knee.index()].ok();
        let shoulder = (without & (1 << shoulder) == 0).then_some(p[shoulder]);
        // The surface seen, and the offset the pelvis gave.
        let surface_m = first.coords.norm() - offsets.hip_m;
        let applied = p[k].coords.norm() - surface_m;
        for _ in 0..THIGH_PASSES {
            let mut offset = applied;
            if let Some(knee) = knee {
                match limb_hit(&p[k], &knee, radius) {
                    LimbHit::None => {}
                    LimbHit::Past => {
                        free[k] = true;
                        break;
                    }
                    LimbHit::Side(t) if t > cap => {
                        free[k] = true;
                        break;
                    }
                    LimbHit::Side(t) => offset = offset.max(t),
                }
            }
            if let Some(shoulder) = shoulder
                && let LimbHit::Side(t) = limb_hit(&p[k], &shoulder, trunk_radius)
            {
                offset = offset.max(t.min(cap));
            }
            p[k] = Point3::from(ray * (surface_m + offset));
        }
    }
    Some((p, free))
}

/// The cost of the torso with the joints at `ranges` along `rays` (unit vectors).
fn cost(rays: &[Vector3<f64>; 4], ranges: &[f64; 4], lengths: &[f64; 6]) -> f64 {
    let p: [Vector3<f64>; 4] = std::array::from_fn(|i| rays[i] * ranges[i]);
    let mut c = 0.0;
    for ((a, b), l) in PAIRS.iter().zip(lengths) {
        c += (((p[*a] - p[*b]).norm() - l) / LENGTH_SCALE_M).powi(2);
    }
    let k = lengths[0] / lengths[1];
    let closure = (p[1] - p[0]) - k * (p[3] - p[2]);
    c + (closure.norm() / CLOSURE_SCALE_M).powi(2)
}

/// The least cost with the joints `moved` (indices into [`TORSO`], at most three) each moved
/// back along its ray by `lo..=lo + SEARCH_M` from `measured` (its `lo` beside it), the others
/// where measured: a coarse grid, then a pattern search. Returns the cost and the moves.
fn fit_moved(
    rays: &[Vector3<f64>; 4],
    measured: &[f64; 4],
    moved: &[(usize, f64)],
    lengths: &[f64; 6],
) -> (f64, [f64; 4]) {
    let n = moved.len();
    let step = if n <= 2 {
        COARSE_STEP_M
    } else {
        2.0 * COARSE_STEP_M
    };
    let per_dim = (SEARCH_M / step).round() as usize + 1;
    let eval = |s: &[f64; 4]| {
        let ranges: [f64; 4] = std::array::from_fn(|i| measured[i] + s[i]);
        cost(rays, &ranges, lengths)
    };
    let mut best_s = [0.0; 4];
    for (j, lo) in moved {
        best_s[*j] = *lo;
    }
    let mut best_c = eval(&best_s);
    let total = per_dim.pow(n as u32);
    for g in 0..total {
        let mut s = [0.0; 4];
        let mut rest = g;
        for (j, lo) in moved {
            s[*j] = lo + (rest % per_dim) as f64 * step;
            rest /= per_dim;
        }
        let c = eval(&s);
        if c < best_c {
            (best_s, best_c) = (s, c);
        }
    }
    // Pattern search about the best grid point, within the bounds.
    let mut h = step / 2.0;
    while h >= FINE_STEP_M / 2.0 {
        let mut improved = false;
        for (j, lo) in moved {
            for sign in [-1.0, 1.0] {
                let mut s = best_s;
                s[*j] = (s[*j] + sign * h).clamp(*lo, lo + SEARCH_M);
                let c = eval(&s);
                if c < best_c {
                    (best_s, best_c) = (s, c);
                    improved = true;
                }
            }
        }
        if !improved {
            h /= 2.0;
        }
    }
    (best_c, best_s)
}

/// The best hypothesis for one frame's torso: for each of the four joints, `Some(metres)` it
/// was moved back when taken as hidden. `place(hidden)` gives the joint centres in
/// [`TORSO`]'s order with the joints of the bit set `hidden` as first lifted and the others
/// as the check re-places them ([`torso_for_check`]), and which are *free* (a hip seen along
/// its thigh, whose depth says only that it lies at least that far: moved back at no cost,
/// never reported); `lengths` is the calibration, `tolerance_m` the least move of a hidden
/// joint.
pub(crate) fn hidden_torso_joints(
    place: impl Fn(u32) -> Option<Placed>,
    lengths: &[f64; 6],
    tolerance_m: f64,
) -> [Option<f64>; 4] {
    let Some((_, free)) = place(0) else {
        return [None; 4];
    };
    let free_count = free.iter().filter(|f| **f).count();
    let mut best_cost = f64::INFINITY;
    let mut best = [None; 4];
    // None, one or two of the checked joints hidden (a bit set over `TORSO`); at most three
    // joints moved in all.
    for hidden in 0_u32..16 {
        let count = hidden.count_ones() as usize;
        if (0..4).any(|j| free[j] && hidden & (1 << j) != 0) || count > 2 || count + free_count > 3
        {
            continue;
        }
        let Some((points, _)) = place(hidden) else {
            continue;
        };
        let mut rays = [Vector3::zeros(); 4];
        let mut measured = [0.0; 4];
        for i in 0..4 {
            measured[i] = points[i].coords.norm();
            match points[i].coords.try_normalize(1e-9) {
                Some(d) => rays[i] = d,
                None => return [None; 4],
            }
        }
        let mut moved = [(0, 0.0); 4];
        let mut n = 0;
        for (j, is_free) in free.iter().enumerate() {
            if *is_free || hidden & (1 << j) != 0 {
                moved[n] = (j, if *is_free { 0.0 } else { tolerance_m });
                n += 1;
            }
        }
        let (c, s) = fit_moved(&rays, &measured, &moved[..n], lengths);
        let total = c + count as f64 * HIDDEN_PENALTY;
        if total < best_cost {
            best_cost = total;
            best = [None; 4];
            for j in (0..4).filter(|j| hidden & (1 << j) != 0) {
                best[j] = Some(s[j]);
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A frontal torso 1.5 m away: shoulders 0.38 m apart, hips 0.30, 0.5 m apart vertically,
    /// turned `yaw` radians about the vertical.
    fn torso(yaw: f64) -> [Point3<f64>; 4] {
        let (c, s) = (yaw.cos(), yaw.sin());
        let place = |x: f64, y: f64| Point3::new(c * x, y, 1.5 + s * x);
        [
            place(-0.19, -0.25),
            place(0.19, -0.25),
            place(-0.15, 0.25),
            place(0.15, 0.25),
        ]
    }

    fn calibrated(p: &[Point3<f64>; 4]) -> [f64; 6] {
        let mut cal = TorsoCalibration::EMPTY;
        for _ in 0..5 {
            cal.add(|_| Some((*p, [false; 4])), 5, 0.06);
        }
        cal.lengths_m().unwrap()
    }

    #[test]
    fn a_joint_brought_forward_along_its_ray_is_the_one_found_hidden() {
        for yaw in [0.0_f64, 0.3, -0.5] {
            let truth = torso(yaw);
            let lengths = calibrated(&truth);
            assert!((lengths[0] - 0.38).abs() < 1e-9 && (lengths[1] - 0.30).abs() < 1e-9);
            assert_eq!(
                hidden_torso_joints(|_| Some((truth, [false; 4])), &lengths, 0.06),
                [None; 4]
            );
            for j in 0..4 {
                for forward in [0.15, 0.3] {
                    let mut p = truth;
                    let r = p[j].coords.norm();
                    p[j] = Point3::from(p[j].coords * ((r - forward) / r));
                    let found = hidden_torso_joints(|_| Some((p, [false; 4])), &lengths, 0.06);
                    let moved =
                        found[j].unwrap_or_else(|| panic!("yaw {yaw} joint {j}: {found:?}"));
                    assert!((moved - forward).abs() < 0.02, "{moved}");
                    assert_eq!(found.iter().flatten().count(), 1, "{found:?}");
                }
            }
        }
    }

    #[test]
    fn a_torso_with_one_hidden_joint_calibrates_from_the_other_three_and_its_symmetry() {
        let truth = torso(0.4);
        let expected = calibrated(&truth);
        for j in 0..4 {
            // Brought 15 cm forward along its ray, as a body part in front of it does.
            let mut p = truth;
            p[j] = Point3::from(p[j].coords * ((p[j].coords.norm() - 0.15) / p[j].coords.norm()));
            let mut cal = TorsoCalibration::EMPTY;
            cal.add(|_| Some((p, [false; 4])), 1, 0.06);
            let lengths = cal.lengths_m().unwrap_or_else(|| panic!("joint {j}"));
            for (a, b) in lengths.iter().zip(expected) {
                assert!(
                    (a - b).abs() < 1e-9,
                    "joint {j}: {lengths:?} vs {expected:?}"
                );
            }
            // Moved back instead (not what occlusion does): not taken.
            let mut q = truth;
            q[j] = Point3::from(q[j].coords * ((q[j].coords.norm() + 0.15) / q[j].coords.norm()));
            let mut cal = TorsoCalibration::EMPTY;
            cal.add(|_| Some((q, [false; 4])), 1, 0.06);
            assert!(cal.lengths_m().is_none(), "joint {j}");
        }
    }
}
