//! The parallel sweep of the 4-DoF arm: every elbow point that passes the thesis's
//! filter × every elbow bend × every upper-arm rotation, scored with rula-core's
//! arm-only RULA (neutral wrist).
//!
//! Scoring uses rula-core's component functions, never a copy of the rules: the
//! upper-arm score once per elbow (`ArmRulaSettings::upper_arm` of `shoulder_angles`),
//! the lower-arm score per configuration (`ArmRulaSettings::lower_arm`: the bend band
//! and the wrist-x midline rule) and RULA Table A (`tables::rula_table_a`, looked up
//! once into a 6 × 3 table at the neutral wrist).
//!
//! Work is split over elbows with rayon; per-elbow results are concatenated in elbow
//! order, so the output is identical whatever the number of threads.

use nalgebra::Point3;
use rayon::prelude::*;
use rula_core::arm::{ArmRulaSettings, shoulder_angles};
use rula_core::tables::rula_table_a;
use serde::Serialize;

use crate::arm_model::{ElbowFrame, fibonacci_sphere, thesis_elbow_filter};
use crate::profile::{AngleRange, OperatorProfile, SweepSettings};

/// Elbows per rayon task: large enough to amortise scheduling, small enough to balance.
const ELBOWS_PER_TASK: usize = 32;

/// Counts of one sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct SweepStats {
    /// Elbow points generated on the sphere.
    pub elbow_points: u32,
    /// Elbow points kept by the thesis's filter.
    pub elbows_kept: u32,
    /// Configurations scored (kept elbows × bends × rotations).
    pub configurations: u64,
    /// Configurations per arm-only RULA score; index = score (0 unused, 1..=9).
    pub per_score: [u64; 10],
}

/// Every wrist position of a sweep with its arm-only RULA score (the thesis's Fig. 3a).
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledCloud {
    /// Wrist positions in the arm's shoulder frame (x lateral), metres.
    pub points_m: Vec<Point3<f64>>,
    /// The arm-only RULA score (1..=9) of each point's configuration.
    pub scores: Vec<u8>,
}

/// The precomputed sampling of one sweep (elbow frames with their upper-arm scores,
/// bend and rotation sines and cosines, the Table A lookup).
#[derive(Debug, Clone)]
pub struct SweepPlan {
    elbows: Vec<(ElbowFrame, u8)>,
    bends: Vec<(f64, f64, f64)>,
    rotations: Vec<(f64, f64)>,
    /// Per elbow (as `elbows`), which rotations the anatomical limits allow (bit `k` of word
    /// `k / 64`); empty when the profile sets none (every rotation allowed).
    allowed: Vec<Vec<u64>>,
    forearm_m: f64,
    rula: ArmRulaSettings,
    table: [[u8; 4]; 7],
    elbow_points: u32,
}

impl SweepPlan {
    /// Plans the sweep of `profile`'s arm with the sampling `sweep` (usually `profile.sweep`).
    /// The profile is assumed validated.
    #[must_use]
    pub fn new(profile: &OperatorProfile, sweep: &SweepSettings) -> Self {
        let rula = profile.rula;
        let elbows: Vec<(ElbowFrame, u8)> =
            fibonacci_sphere(sweep.elbow_points, profile.upper_arm_m)
                .into_iter()
                .filter(|e| thesis_elbow_filter(e, sweep.elbow_filter_y_min_m))
                .filter_map(|e| {
                    let upper = rula.upper_arm(shoulder_angles(&e)).total;
                    ElbowFrame::new(e).map(|frame| (frame, upper))
                })
                .collect();
        let bends = sweep
            .elbow_bend_deg
            .samples_deg()
            .into_iter()
            .map(|deg| {
                let (s, c) = deg.to_radians().sin_cos();
                (deg, c, s)
            })
            .collect();
        let rotation_deg = sweep.upper_arm_rotation_deg.samples_deg();
        let rotations = rotation_deg
            .iter()
            .map(|deg| {
                let (s, c) = deg.to_radians().sin_cos();
                (c, s)
            })
            .collect();
        let allowed = match &sweep.humeral_rotation {
            None => Vec::new(),
            Some(limits) => elbows
                .iter()
                .map(|(frame, _)| {
                    let mut bits = vec![0u64; rotation_deg.len().div_ceil(64)];
                    for (k, &deg) in rotation_deg.iter().enumerate() {
                        if limits.allows_deg(frame.internal_rotation_deg(deg)) {
                            bits[k / 64] |= 1 << (k % 64);
                        }
                    }
                    bits
                })
                .collect(),
        };
        Self {
            elbows,
            bends,
            rotations,
            allowed,
            forearm_m: profile.forearm_m,
            rula,
            table: neutral_wrist_table(),
            elbow_points: sweep.elbow_points,
        }
    }

    /// The elbows' indices in chunks of [`ELBOWS_PER_TASK`], in order, for rayon.
    fn elbow_chunks(&self) -> impl IndexedParallelIterator<Item = std::ops::Range<usize>> + '_ {
        let n = self.elbows.len();
        (0..n.div_ceil(ELBOWS_PER_TASK))
            .into_par_iter()
            .map(move |c| c * ELBOWS_PER_TASK..((c + 1) * ELBOWS_PER_TASK).min(n))
    }

    /// Number of configurations this plan scores.
    #[must_use]
    pub fn configurations(&self) -> u64 {
        if self.allowed.is_empty() {
            return (self.elbows.len() * self.bends.len() * self.rotations.len()) as u64;
        }
        let pairs: u64 = self
            .allowed
            .iter()
            .map(|bits| bits.iter().map(|w| u64::from(w.count_ones())).sum::<u64>())
            .sum();
        pairs * self.bends.len() as u64
    }

    /// Scores every configuration of one elbow, handing each wrist and score to `visit`.
    #[inline]
    fn sweep_elbow(&self, index: usize, mut visit: impl FnMut(Point3<f64>, u8)) {
        let (frame, upper) = &self.elbows[index];
        let row = &self.table[usize::from(*upper).min(6)];
        let allowed = self.allowed.get(index);
        for &(bend_deg, cos_bend, sin_bend) in &self.bends {
            let along = frame.elbow_m + self.forearm_m * cos_bend * frame.u;
            let across_v = self.forearm_m * sin_bend * frame.v;
            let across_n = self.forearm_m * sin_bend * frame.n;
            for (k, &(cos_rot, sin_rot)) in self.rotations.iter().enumerate() {
                if allowed.is_some_and(|bits| bits[k / 64] & (1 << (k % 64)) == 0) {
                    continue;
                }
                let wrist = along + cos_rot * across_v + sin_rot * across_n;
                let lower = self.rula.lower_arm(bend_deg, wrist.x).total;
                visit(wrist, row[usize::from(lower).min(3)]);
            }
        }
    }

    /// A dense plan for locating the RULA-1 set: `locator`'s finer sampling, keeping only the
    /// elbows and bends that can score 1 (decided with rula-core's own functions: an elbow
    /// whose upper-arm score has a 1 in its Table A row, a bend whose lower-arm score at a
    /// wrist inside the midline band has one).
    #[must_use]
    pub fn locator(profile: &OperatorProfile, locator: &LocatorSettings) -> Self {
        let sweep = SweepSettings {
            elbow_points: locator.elbow_points,
            elbow_bend_deg: AngleRange {
                step_deg: locator.step_deg,
                ..profile.sweep.elbow_bend_deg
            },
            upper_arm_rotation_deg: AngleRange {
                step_deg: locator.step_deg,
                ..profile.sweep.upper_arm_rotation_deg
            },
            ..profile.sweep
        };
        let mut plan = Self::new(profile, &sweep);
        let table = plan.table;
        let can_score_1 =
            |upper: u8| (1..=3).any(|lower| table[usize::from(upper).min(6)][lower] == 1);
        if plan.allowed.is_empty() {
            plan.elbows.retain(|(_, upper)| can_score_1(*upper));
        } else {
            let (elbows, allowed) = plan
                .elbows
                .iter()
                .zip(&plan.allowed)
                .filter(|((_, upper), _)| can_score_1(*upper))
                .map(|(e, a)| (*e, a.clone()))
                .unzip();
            (plan.elbows, plan.allowed) = (elbows, allowed);
        }
        let mid_x = 0.5 * (plan.rula.wrist_x_min_m + plan.rula.wrist_x_max_m);
        let rula = plan.rula;
        plan.bends.retain(|(deg, _, _)| {
            let lower = usize::from(rula.lower_arm(*deg, mid_x).total).min(3);
            (1..=6).any(|upper| table[upper][lower] == 1)
        });
        plan
    }

    /// Folds `visit` over every RULA-1 wrist of the plan, in parallel; `merge` must be
    /// commutative and associative (min, max, bitwise or) for a thread-independent result.
    pub fn fold_rula1<T: Send>(
        &self,
        init: impl Fn() -> T + Sync + Send,
        visit: impl Fn(&mut T, Point3<f64>) + Sync + Send,
        merge: impl Fn(T, T) -> T + Sync + Send,
    ) -> T {
        self.elbow_chunks()
            .map(|chunk| {
                let mut acc = init();
                for elbow in chunk {
                    self.sweep_elbow(elbow, |wrist, score| {
                        if score == 1 {
                            visit(&mut acc, wrist);
                        }
                    });
                }
                acc
            })
            .reduce(&init, &merge)
    }

    fn stats(&self, per_score: [u64; 10]) -> SweepStats {
        SweepStats {
            elbow_points: self.elbow_points,
            elbows_kept: self.elbows.len() as u32,
            configurations: self.configurations(),
            per_score,
        }
    }

    /// Scores every configuration and keeps only the counts per score (the throughput benchmark).
    #[must_use]
    pub fn count(&self) -> SweepStats {
        let per_score = self
            .elbow_chunks()
            .map(|chunk| {
                let mut counts = [0u64; 10];
                for elbow in chunk {
                    self.sweep_elbow(elbow, |_, score| counts[usize::from(score).min(9)] += 1);
                }
                counts
            })
            .reduce(|| [0u64; 10], add_counts);
        self.stats(per_score)
    }

    /// Scores every configuration and keeps the wrists whose score is 1 (the RULA-1 cloud),
    /// in elbow, bend, rotation order.
    #[must_use]
    pub fn rula1_cloud(&self) -> (Vec<Point3<f64>>, SweepStats) {
        let parts: Vec<(Vec<Point3<f64>>, [u64; 10])> = self
            .elbow_chunks()
            .map(|chunk| {
                let mut counts = [0u64; 10];
                let mut points = Vec::new();
                for elbow in chunk {
                    self.sweep_elbow(elbow, |wrist, score| {
                        counts[usize::from(score).min(9)] += 1;
                        if score == 1 {
                            points.push(wrist);
                        }
                    });
                }
                (points, counts)
            })
            .collect();
        let mut per_score = [0u64; 10];
        let mut points = Vec::with_capacity(parts.iter().map(|p| p.0.len()).sum());
        for (part, counts) in parts {
            points.extend(part);
            per_score = add_counts(per_score, counts);
        }
        (points, self.stats(per_score))
    }

    /// Scores every configuration and keeps every wrist with its score (the labelled cloud).
    #[must_use]
    pub fn labelled_cloud(&self) -> (LabelledCloud, SweepStats) {
        let parts: Vec<(Vec<Point3<f64>>, Vec<u8>)> = self
            .elbow_chunks()
            .map(|chunk| {
                let per_elbow = self.bends.len() * self.rotations.len();
                let mut points = Vec::with_capacity(chunk.len() * per_elbow);
                let mut scores = Vec::with_capacity(chunk.len() * per_elbow);
                for elbow in chunk {
                    self.sweep_elbow(elbow, |wrist, score| {
                        points.push(wrist);
                        scores.push(score);
                    });
                }
                (points, scores)
            })
            .collect();
        let mut cloud = LabelledCloud {
            points_m: Vec::with_capacity(self.configurations() as usize),
            scores: Vec::with_capacity(self.configurations() as usize),
        };
        let mut per_score = [0u64; 10];
        for (points, scores) in parts {
            for &s in &scores {
                per_score[usize::from(s).min(9)] += 1;
            }
            cloud.points_m.extend(points);
            cloud.scores.extend(scores);
        }
        (cloud, self.stats(per_score))
    }
}

fn add_counts(mut a: [u64; 10], b: [u64; 10]) -> [u64; 10] {
    for (x, y) in a.iter_mut().zip(b) {
        *x += y;
    }
    a
}

/// RULA Table A at the neutral wrist (wrist 1, twist 1), indexed `[upper 1..=6][lower 1..=3]`.
fn neutral_wrist_table() -> [[u8; 4]; 7] {
    let mut table = [[9u8; 4]; 7];
    for (upper, row) in table.iter_mut().enumerate().skip(1) {
        for (lower, cell) in row.iter_mut().enumerate().skip(1) {
            *cell = rula_table_a(upper as u8, lower as u8, 1, 1).unwrap_or(9);
        }
    }
    table
}

/// The dense sampling that locates the RULA-1 set for the reconstruction (only
/// configurations that can score 1 are visited, so it is cheap).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocatorSettings {
    /// Fibonacci elbow points on the whole sphere. Default 48,000 (about 0.9° apart).
    pub elbow_points: u32,
    /// Bend and rotation step, degrees. Default 1.25 (under 6.5 mm at the wrist).
    pub step_deg: f64,
}

impl Default for LocatorSettings {
    fn default() -> Self {
        Self {
            elbow_points: 48_000,
            step_deg: 1.25,
        }
    }
}

impl LocatorSettings {
    /// The default sampling, refined for grids finer than 5 mm so that the RULA-1 wrists
    /// stay closer together than the band (elbow points × (5 mm / resolution)², steps ×
    /// resolution / 5 mm).
    #[must_use]
    pub fn for_resolution(resolution_m: f64) -> Self {
        let scale = (0.005 / resolution_m).max(1.0);
        let default = Self::default();
        Self {
            elbow_points: (f64::from(default.elbow_points) * scale * scale).min(2.0e6) as u32,
            step_deg: default.step_deg / scale,
        }
    }
}

/// The RULA-1 cloud of `profile`'s own sweep.
#[must_use]
pub fn sweep_rula1(profile: &OperatorProfile) -> (Vec<Point3<f64>>, SweepStats) {
    SweepPlan::new(profile, &profile.sweep).rula1_cloud()
}

/// The labelled cloud of `profile`'s arm sampled with `sweep`.
#[must_use]
pub fn sweep_labelled(
    profile: &OperatorProfile,
    sweep: &SweepSettings,
) -> (LabelledCloud, SweepStats) {
    SweepPlan::new(profile, sweep).labelled_cloud()
}

#[cfg(test)]
#[allow(
    clippy::field_reassign_with_default,
    reason = "tests read better as default-then-tweak"
)]
mod tests {
    use super::*;
    use rula_core::arm::{ArmPosture, score_arm};

    fn small_profile() -> OperatorProfile {
        let mut p = OperatorProfile::default();
        p.sweep = SweepSettings::preview();
        p.sweep.elbow_points = 300;
        p
    }

    #[test]
    fn every_labelled_configuration_scores_as_rula_core_scores_the_posture() {
        // Independent check: rebuild each posture and score it with score_arm.
        let p = small_profile();
        let plan = SweepPlan::new(&p, &p.sweep);
        let (cloud, stats) = plan.labelled_cloud();
        assert_eq!(cloud.points_m.len() as u64, stats.configurations);
        let per_elbow = plan.bends.len() * plan.rotations.len();
        for (i, (w, &score)) in cloud
            .points_m
            .iter()
            .zip(&cloud.scores)
            .enumerate()
            .step_by(7)
        {
            let elbow = plan.elbows[i / per_elbow].0.elbow_m;
            let bend = plan.bends[(i % per_elbow) / plan.rotations.len()].0;
            if bend < 1e-9 {
                continue; // rula-core measures a straight arm exactly; skip rounding at 0°.
            }
            let posture = ArmPosture::try_new(elbow, *w, 0.0, 0.0).unwrap();
            let reference = score_arm(&posture, &p.rula);
            // Exactly at a band edge (60°, 100°) the recomputed bend may differ by rounding.
            if (reference.elbow_bend_deg - 60.0).abs() < 1e-6
                || (reference.elbow_bend_deg - 100.0).abs() < 1e-6
            {
                continue;
            }
            assert_eq!(
                score, reference.score,
                "configuration {i}: elbow {elbow}, wrist {w}"
            );
        }
    }

    #[test]
    fn rula1_cloud_is_the_score_1_part_of_the_labelled_cloud_and_counts_agree() {
        let p = small_profile();
        let plan = SweepPlan::new(&p, &p.sweep);
        let (cloud, labelled_stats) = plan.labelled_cloud();
        let (rula1, stats) = plan.rula1_cloud();
        assert_eq!(stats, labelled_stats);
        assert_eq!(plan.count(), stats);
        let expected: Vec<_> = cloud
            .points_m
            .iter()
            .zip(&cloud.scores)
            .filter(|(_, s)| **s == 1)
            .map(|(w, _)| *w)
            .collect();
        assert_eq!(rula1, expected);
        assert_eq!(stats.per_score[1], rula1.len() as u64);
        assert_eq!(stats.per_score.iter().sum::<u64>(), stats.configurations);
        assert!(!rula1.is_empty());
        // Scores 7..9 need a bad wrist, which the sweep does not model (the thesis saw none).
        assert_eq!(stats.per_score[0], 0);
    }

    #[test]
    fn default_sweep_histogram_matches_the_numpy_peer() {
        // Reference: benches/numpy_sweep.py, an independent vectorised implementation of
        // the same sweep with RULA Table A transcribed from the published worksheet.
        let p = OperatorProfile::default();
        let stats = SweepPlan::new(&p, &p.sweep).count();
        assert_eq!(stats.configurations, 13_729_392);
        assert_eq!(
            stats.per_score,
            [
                0, 46_077, 573_258, 4_163_403, 5_652_654, 1_686_513, 1_607_487, 0, 0, 0
            ]
        );
    }

    #[test]
    fn result_is_identical_whatever_the_number_of_threads() {
        let p = small_profile();
        let run = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| sweep_rula1(&p))
        };
        let one = run(1);
        assert_eq!(one, run(2));
        assert_eq!(one, run(5));
    }

    /// With the anatomical limits, the sweep keeps exactly the configurations of the full sweep
    /// whose axial rotation is within them (recomputed here from each wrist).
    #[test]
    fn anatomical_sweep_keeps_the_full_sweeps_configurations_within_the_limits() {
        let mut thesis = small_profile();
        thesis.sweep.humeral_rotation = None;
        let mut anatomical = thesis.clone();
        anatomical.sweep.humeral_rotation = Some(crate::HumeralRotationLimits::NORMATIVE);
        let full = SweepPlan::new(&thesis, &thesis.sweep);
        let limited = SweepPlan::new(&anatomical, &anatomical.sweep);
        let (full_cloud, _) = full.labelled_cloud();
        let (limited_cloud, stats) = limited.labelled_cloud();
        let per_elbow = full.bends.len() * full.rotations.len();
        let mut expected = Vec::new();
        for (i, (&w, &score)) in full_cloud
            .points_m
            .iter()
            .zip(&full_cloud.scores)
            .enumerate()
        {
            let frame = full.elbows[i / per_elbow].0;
            let internal = frame.internal_rotation_deg(frame.rotation_deg(&w));
            let bend = full.bends[(i % per_elbow) / full.rotations.len()].0;
            // A straight arm's wrist does not depend on the rotation; its angle is arbitrary.
            if bend == 0.0 || (-90.0 - 1e-6..=70.0 + 1e-6).contains(&internal) {
                expected.push((w, score));
            }
        }
        assert_eq!(stats.configurations as usize, limited_cloud.points_m.len());
        assert!(expected.len() < full_cloud.points_m.len());
        let got: Vec<_> = limited_cloud
            .points_m
            .iter()
            .copied()
            .zip(limited_cloud.scores.iter().copied())
            .collect();
        // Straight arms are kept for the rotations the limits allow only: compare the bent ones.
        let bent = |v: &[(Point3<f64>, u8)]| -> Vec<(Point3<f64>, u8)> {
            v.iter()
                .copied()
                .filter(|(w, _)| (w.coords.norm() - 0.59).abs() > 1e-9)
                .collect()
        };
        assert_eq!(bent(&got), bent(&expected));
    }

    #[test]
    fn rula1_wrists_respect_the_elbow_band_and_the_midline() {
        let p = small_profile();
        let (rula1, _) = sweep_rula1(&p);
        let r_min =
            (0.3f64.powi(2) + 0.29f64.powi(2) + 2.0 * 0.3 * 0.29 * 100f64.to_radians().cos())
                .sqrt();
        let r_max =
            (0.3f64.powi(2) + 0.29f64.powi(2) + 2.0 * 0.3 * 0.29 * 60f64.to_radians().cos()).sqrt();
        for w in &rula1 {
            let r = w.coords.norm();
            assert!(r >= r_min - 1e-9 && r <= r_max + 1e-9, "{r}");
            assert!(w.x >= -0.15 - 1e-12 && w.x <= 0.10 + 1e-12);
        }
    }
}
