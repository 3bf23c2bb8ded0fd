//! Integration tests of rula-core's public API.
//!
//! Reference values come from the published methods: the tables are parsed from the
//! spec's text (`tests/fixtures/published_tables.txt`, copied verbatim), and the
//! worksheet cases are worked by hand from the worksheets' rules.

use std::collections::BTreeMap;

use proptest::prelude::*;
use rula_core::arm::{ArmPosture, ArmRulaSettings, score_arm};
use rula_core::nalgebra::Point3;
use rula_core::reba::profile::{MeasuredPosture, RebaProfile, TaskInputs};
use rula_core::reba::{
    Coupling, LegSupport, RebaPosture, RebaRisk, RebaSettings, WorseSide, score_reba,
};
use rula_core::rula::{
    LoadPattern, RulaAction, RulaForce, RulaLegs, RulaPosture, RulaSettings, WristTwist, score_rula,
};
use rula_core::{RulaError, tables};

const TABLES: &str = include_str!("fixtures/published_tables.txt");

/// Parses one table of the fixture: row keys (left of the first `|`) → cell values.
fn table(name: &str) -> BTreeMap<Vec<u8>, Vec<u8>> {
    let start = TABLES
        .find(&format!("## {name}\n"))
        .expect("table in fixture");
    let body = &TABLES[start..]
        .lines()
        .skip(2)
        .take_while(|l| !l.trim().is_empty())
        .collect::<Vec<_>>();
    let mut rows = BTreeMap::new();
    for line in body {
        let (keys, cells) = line.split_once('|').expect("row with a |");
        let keys: Vec<u8> = keys
            .split_whitespace()
            .map(|k| k.trim_end_matches('+').parse().expect("row key"))
            .collect();
        let cells: Vec<u8> = cells
            .split(|c: char| c.is_whitespace() || c == '|')
            .filter(|c| !c.is_empty())
            .map(|c| c.parse().expect("cell"))
            .collect();
        rows.insert(keys, cells);
    }
    rows
}

/// Compares every cell of the fixture's table `name` with `lookup(row keys, column index)`.
#[track_caller]
fn check_table(name: &str, rows: usize, columns: usize, lookup: impl Fn(&[u8], u8) -> Option<u8>) {
    let t = table(name);
    assert_eq!(t.len(), rows, "{name}: row count");
    for (keys, cells) in &t {
        assert_eq!(cells.len(), columns, "{name} {keys:?}: column count");
        for (c, &expected) in cells.iter().enumerate() {
            let c = u8::try_from(c).expect("tables have fewer than 256 columns");
            assert_eq!(
                lookup(keys, c),
                Some(expected),
                "{name} row {keys:?} column {c}"
            );
        }
    }
}

#[test]
fn rula_table_a_matches_every_published_cell() {
    // Columns: wrist 1..=4 × twist 1..=2.
    check_table("rula_a", 18, 8, |k, c| {
        tables::rula_table_a(k[0], k[1], c / 2 + 1, c % 2 + 1)
    });
}

#[test]
fn rula_table_b_matches_every_published_cell() {
    // Columns: trunk 1..=6 × legs 1..=2.
    check_table("rula_b", 6, 12, |k, c| {
        tables::rula_table_b(k[0], c / 2 + 1, c % 2 + 1)
    });
}

#[test]
fn rula_table_c_matches_every_published_cell_including_the_open_ends() {
    check_table("rula_c", 8, 7, |k, c| tables::rula_table_c(k[0], c + 1));
    // The "8+" row and the "7+" column stand for every larger score.
    check_table("rula_c", 8, 7, |k, c| {
        let row = if k[0] == 8 { 11 } else { k[0] };
        let column = if c == 6 { 10 } else { c + 1 };
        tables::rula_table_c(row, column)
    });
}

#[test]
fn reba_table_a_matches_every_published_cell() {
    // Columns: neck 1..=3 × legs 1..=4.
    check_table("reba_a", 5, 12, |k, c| {
        tables::reba_table_a(k[0], c / 4 + 1, c % 4 + 1)
    });
}

#[test]
fn reba_table_b_matches_every_published_cell() {
    // Columns: lower arm 1..=2 × wrist 1..=3.
    check_table("reba_b", 6, 6, |k, c| {
        tables::reba_table_b(k[0], c / 3 + 1, c % 3 + 1)
    });
}

#[test]
fn reba_table_c_matches_every_published_cell() {
    check_table("reba_c", 12, 12, |k, c| tables::reba_table_c(k[0], c + 1));
}

#[test]
fn tables_refuse_out_of_range_indices() {
    assert_eq!(tables::rula_table_a(0, 1, 1, 1), None);
    assert_eq!(tables::rula_table_a(7, 1, 1, 1), None);
    assert_eq!(tables::rula_table_a(1, 4, 1, 1), None);
    assert_eq!(tables::rula_table_a(1, 1, 5, 1), None);
    assert_eq!(tables::rula_table_a(1, 1, 1, 3), None);
    assert_eq!(tables::rula_table_b(7, 1, 1), None);
    assert_eq!(tables::rula_table_c(0, 1), None);
    assert_eq!(tables::reba_table_a(6, 1, 1), None);
    assert_eq!(tables::reba_table_a(1, 4, 1), None);
    assert_eq!(tables::reba_table_b(1, 3, 1), None);
    assert_eq!(tables::reba_table_c(13, 1), None);
    assert_eq!(tables::reba_table_c(1, 0), None);
}

#[test]
fn irregular_cells_are_where_the_tables_are_not_monotone() {
    // Cells that break the "more is never less" pattern in the published tables; a
    // generated or smoothed table would get them wrong.
    assert_eq!(tables::rula_table_b(1, 1, 2), Some(3)); // T1L2 = 3 > T2L1 = 2
    assert_eq!(tables::rula_table_b(1, 2, 1), Some(2));
    assert_eq!(tables::rula_table_a(3, 1, 1, 2), Some(3)); // UA3 LA1 W1T2 = UA3 LA1 W1T1
    assert_eq!(tables::rula_table_a(2, 3, 1, 1), Some(3)); // UA2 LA3 = 3 = UA3 LA1
    assert_eq!(tables::reba_table_a(1, 3, 1), Some(3)); // N3 jumps by 2 from N2
    assert_eq!(tables::reba_table_b(1, 2, 1), Some(1)); // LA2 W1 = LA1 W1 for UA1
    assert_eq!(tables::reba_table_c(5, 1), Some(4));
    assert_eq!(tables::reba_table_c(6, 1), Some(6)); // jumps by 2
}

fn rula_posture() -> RulaPosture {
    RulaPosture::neutral()
}

#[test]
fn rula_worksheet_example_worked_by_hand() {
    // Upper arm 50° flexion, abducted → 3 + 1 = 4; lower arm 110° → 2, out to the
    // side → 3; wrist 20° → 3, deviated → 4; twist end of range → 2.
    // Table A (4, 3, W4, T2) = 6; static +1; 2–10 kg intermittent +1 → C = 8.
    // Neck 25° → 3, twisted → 4; trunk 30° → 3, side-bent → 4; legs not supported → 2.
    // Table B (N4, T4, L2) = 7; muscle 0, force 0 → D = 7. Table C (8+, 7+) = 7.
    let mut p = rula_posture();
    p.upper_arm.flexion_deg = 50.0;
    p.upper_arm.abducted = true;
    p.lower_arm.flexion_deg = 110.0;
    p.lower_arm.across_midline_or_out_to_side = true;
    p.wrist.flexion_deg = -20.0;
    p.wrist.deviated = true;
    p.wrist.twist = WristTwist::EndOfRange;
    p.arm_load.static_or_repeated = true;
    p.arm_load.force = RulaForce::Intermittent2To10Kg;
    p.neck.flexion_deg = 25.0;
    p.neck.twisted = true;
    p.trunk.flexion_deg = 30.0;
    p.trunk.side_bent = true;
    p.legs = RulaLegs::NotSupported;
    let s = score_rula(&p, &RulaSettings::default()).unwrap();
    assert_eq!(
        (
            s.upper_arm.total,
            s.lower_arm.total,
            s.wrist.total,
            s.wrist_twist
        ),
        (4, 3, 4, 2)
    );
    assert_eq!(s.table_a, 6);
    assert_eq!(s.score_c, 8);
    assert_eq!((s.neck.total, s.trunk.total, s.legs), (4, 4, 2));
    assert_eq!(s.table_b, 7);
    assert_eq!(s.score_d, 7);
    assert_eq!(s.score, 7);
    assert_eq!(s.action, RulaAction::InvestigateAndChangeImmediately);
}

#[test]
fn rula_neutral_posture_is_acceptable() {
    let s = score_rula(&rula_posture(), &RulaSettings::default()).unwrap();
    assert_eq!((s.table_a, s.table_b, s.score), (1, 1, 1));
    assert_eq!(s.action, RulaAction::Acceptable);
}

#[test]
fn rula_band_boundaries_on_both_sides() {
    let s = RulaSettings::default();
    let ua = |deg: f64| {
        let mut p = rula_posture();
        p.upper_arm.flexion_deg = deg;
        score_rula(&p, &s).unwrap().upper_arm.base
    };
    for (deg, want) in [
        (-20.0, 1),
        (-20.01, 2),
        (20.0, 1),
        (20.01, 2),
        (45.0, 2),
        (45.01, 3),
        (90.0, 3),
        (90.01, 4),
    ] {
        assert_eq!(ua(deg), want, "upper arm {deg}");
    }
    let la = |deg: f64| {
        let mut p = rula_posture();
        p.lower_arm.flexion_deg = deg;
        score_rula(&p, &s).unwrap().lower_arm.base
    };
    for (deg, want) in [(59.99, 2), (60.0, 1), (100.0, 1), (100.01, 2)] {
        assert_eq!(la(deg), want, "lower arm {deg}");
    }
    let wr = |deg: f64| {
        let mut p = rula_posture();
        p.wrist.flexion_deg = deg;
        score_rula(&p, &s).unwrap().wrist.base
    };
    for (deg, want) in [(0.0, 1), (0.01, 2), (-15.0, 2), (15.0, 2), (15.01, 3)] {
        assert_eq!(wr(deg), want, "wrist {deg}");
    }
    let neck = |deg: f64| {
        let mut p = rula_posture();
        p.neck.flexion_deg = deg;
        score_rula(&p, &s).unwrap().neck.base
    };
    for (deg, want) in [
        (-0.01, 4),
        (0.0, 1),
        (10.0, 1),
        (10.01, 2),
        (20.0, 2),
        (20.01, 3),
    ] {
        assert_eq!(neck(deg), want, "neck {deg}");
    }
    let trunk = |deg: f64| {
        let mut p = rula_posture();
        p.trunk.flexion_deg = deg;
        score_rula(&p, &s).unwrap().trunk.base
    };
    for (deg, want) in [
        (0.0, 1),
        (0.01, 2),
        (20.0, 2),
        (20.01, 3),
        (60.0, 3),
        (60.01, 4),
    ] {
        assert_eq!(trunk(deg), want, "trunk {deg}");
    }
    // The upright tolerance is a parameter.
    let tolerant = RulaSettings {
        trunk_upright_tolerance_deg: 5.0,
        ..RulaSettings::default()
    };
    let mut p = rula_posture();
    p.trunk.flexion_deg = 4.9;
    assert_eq!(score_rula(&p, &tolerant).unwrap().trunk.base, 1);
}

#[test]
fn rula_adjustments_add_one_each_and_supported_never_goes_below_one() {
    let mut p = rula_posture();
    p.upper_arm.supported_or_leaning = true;
    let s = score_rula(&p, &RulaSettings::default()).unwrap();
    assert_eq!(s.upper_arm.total, 1);
    p.neck.twisted = true;
    p.neck.side_bent = true;
    p.trunk.twisted = true;
    p.trunk.side_bent = true;
    let s = score_rula(&p, &RulaSettings::default()).unwrap();
    assert_eq!(s.neck.total, 3);
    assert_eq!(s.trunk.total, 3);
}

#[test]
fn rula_force_bands_from_load() {
    assert_eq!(
        RulaForce::from_load(2.0, LoadPattern::StaticOrRepeated).unwrap(),
        RulaForce::Light
    );
    assert_eq!(
        RulaForce::from_load(2.01, LoadPattern::Intermittent).unwrap(),
        RulaForce::Intermittent2To10Kg
    );
    assert_eq!(
        RulaForce::from_load(10.0, LoadPattern::StaticOrRepeated).unwrap(),
        RulaForce::Static2To10Kg
    );
    assert_eq!(
        RulaForce::from_load(10.01, LoadPattern::StaticOrRepeated).unwrap(),
        RulaForce::Heavy
    );
    assert_eq!(
        RulaForce::from_load(12.0, LoadPattern::Intermittent).unwrap(),
        RulaForce::Static2To10Kg
    );
    assert_eq!(
        RulaForce::from_load(0.5, LoadPattern::Shock).unwrap(),
        RulaForce::Heavy
    );
    assert!(RulaForce::from_load(-1.0, LoadPattern::Intermittent).is_err());
}

#[test]
fn reba_worksheet_example_worked_by_hand() {
    // Neck 25° → 2, twisted → 3. Trunk 45° → 3, side-bent → 4. Legs unilateral → 2,
    // knee 45° → +1 → 3. Table A (T4, N3, L3) = 8. Load 7 kg → 1, shock → 2. A = 10.
    // Right: upper arm 100° → 4, abducted → 5; lower arm 40° → 2; wrist 20° → 2,
    // twisted → 3: Table B (5, 2, 3) = 8, coupling poor +2 → B = 10.
    // Left: neutral → Table B 1 + 2 = 3. Worse side right. Table C (10, 10) = 12.
    // Activity static + repeated = 2 → REBA 14, very high.
    let mut p = RebaPosture::neutral();
    p.neck.flexion_deg = 25.0;
    p.neck.twisted_or_side_bent = true;
    p.trunk.flexion_deg = 45.0;
    p.trunk.twisted_or_side_bent = true;
    p.legs.support = LegSupport::Unilateral;
    p.legs.knee_flexion_deg = 45.0;
    p.load.load_kg = 7.0;
    p.load.shock = true;
    p.right.upper_arm_flexion_deg = 100.0;
    p.right.abducted_or_rotated = true;
    p.right.elbow_flexion_deg = 40.0;
    p.right.wrist_flexion_deg = 20.0;
    p.right.wrist_deviated_or_twisted = true;
    p.coupling = Coupling::Poor;
    p.activity.static_posture = true;
    p.activity.repeated_small_range = true;
    let s = score_reba(&p, &RebaSettings::default()).unwrap();
    assert_eq!((s.neck.total, s.trunk.total, s.legs.total), (3, 4, 3));
    assert_eq!(s.table_a, 8);
    assert_eq!(s.load, 2);
    assert_eq!(s.score_a, 10);
    assert_eq!(
        (
            s.right.upper_arm.total,
            s.right.lower_arm.total,
            s.right.wrist.total
        ),
        (5, 2, 3)
    );
    assert_eq!(s.right.table_b, 8);
    assert_eq!(s.right.score_b, 10);
    assert_eq!(s.left.score_b, 3);
    assert_eq!(s.worse_side, WorseSide::Right);
    assert_eq!(s.table_c, 12);
    assert_eq!(s.score, 14);
    assert_eq!(s.risk, RebaRisk::VeryHigh);
}

#[test]
fn reba_band_boundaries_on_both_sides() {
    let set = RebaSettings::default();
    let with = |f: &dyn Fn(&mut RebaPosture)| {
        let mut p = RebaPosture::neutral();
        f(&mut p);
        score_reba(&p, &set).unwrap()
    };
    for (deg, want) in [(-0.01, 2), (0.0, 1), (20.0, 1), (20.01, 2)] {
        assert_eq!(
            with(&|p| p.neck.flexion_deg = deg).neck.base,
            want,
            "neck {deg}"
        );
    }
    for (deg, want) in [
        (-20.01, 3),
        (-20.0, 2),
        (-0.01, 2),
        (0.0, 1),
        (0.01, 2),
        (20.0, 2),
        (20.01, 3),
        (60.0, 3),
        (60.01, 4),
    ] {
        assert_eq!(
            with(&|p| p.trunk.flexion_deg = deg).trunk.base,
            want,
            "trunk {deg}"
        );
    }
    for (deg, want) in [(30.0, 1), (30.01, 2), (60.0, 2), (60.01, 3)] {
        assert_eq!(
            with(&|p| p.legs.knee_flexion_deg = deg).legs.total,
            want,
            "knee {deg}"
        );
    }
    assert_eq!(
        with(&|p| {
            p.legs.knee_flexion_deg = 90.0;
            p.legs.sitting = true;
        })
        .legs
        .total,
        1,
        "sitting knees are not penalised"
    );
    for (kg, want) in [(5.0, 0), (5.01, 1), (10.0, 1), (10.01, 2)] {
        assert_eq!(with(&|p| p.load.load_kg = kg).load, want, "load {kg}");
    }
    for (deg, want) in [
        (-20.0, 1),
        (-20.01, 2),
        (20.0, 1),
        (20.01, 2),
        (45.0, 2),
        (45.01, 3),
        (90.0, 3),
        (90.01, 4),
    ] {
        assert_eq!(
            with(&|p| p.left.upper_arm_flexion_deg = deg)
                .left
                .upper_arm
                .base,
            want,
            "upper arm {deg}"
        );
    }
    for (deg, want) in [(59.99, 2), (60.0, 1), (100.0, 1), (100.01, 2)] {
        assert_eq!(
            with(&|p| p.left.elbow_flexion_deg = deg)
                .left
                .lower_arm
                .base,
            want,
            "elbow {deg}"
        );
    }
    for (deg, want) in [(-15.0, 1), (15.0, 1), (15.01, 2), (-15.01, 2)] {
        assert_eq!(
            with(&|p| p.left.wrist_flexion_deg = deg).left.wrist.base,
            want,
            "wrist {deg}"
        );
    }
}

#[test]
fn reba_risk_levels() {
    assert_eq!(RebaRisk::of(1), RebaRisk::Negligible);
    assert_eq!(RebaRisk::of(2), RebaRisk::Low);
    assert_eq!(RebaRisk::of(3), RebaRisk::Low);
    assert_eq!(RebaRisk::of(4), RebaRisk::Medium);
    assert_eq!(RebaRisk::of(7), RebaRisk::Medium);
    assert_eq!(RebaRisk::of(8), RebaRisk::High);
    assert_eq!(RebaRisk::of(10), RebaRisk::High);
    assert_eq!(RebaRisk::of(11), RebaRisk::VeryHigh);
    assert_eq!(RebaRisk::of(15), RebaRisk::VeryHigh);
}

#[test]
fn reba_reports_the_worse_side() {
    let mut p = RebaPosture::neutral();
    p.left.upper_arm_flexion_deg = 95.0;
    let s = score_reba(&p, &RebaSettings::default()).unwrap();
    assert_eq!(s.worse_side, WorseSide::Left);
    assert_eq!(
        s.table_c,
        tables::reba_table_c(s.score_a, s.left.score_b).unwrap()
    );
    let s = score_reba(&RebaPosture::neutral(), &RebaSettings::default()).unwrap();
    assert_eq!(s.worse_side, WorseSide::Equal);
}

#[test]
fn invalid_inputs_are_errors_naming_the_field() {
    let mut p = RebaPosture::neutral();
    p.right.elbow_flexion_deg = f64::NAN;
    let e = score_reba(&p, &RebaSettings::default()).unwrap_err();
    assert!(
        matches!(
            e,
            RulaError::NotFinite {
                field: "right.elbow_flexion_deg",
                ..
            }
        ),
        "{e}"
    );
    let mut p = RebaPosture::neutral();
    p.load.load_kg = -3.0;
    let e = score_reba(&p, &RebaSettings::default()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "load.load_kg = -3 is outside the allowed range [0, 1000]"
    );
    let mut p = rula_posture();
    p.trunk.flexion_deg = f64::INFINITY;
    assert!(score_rula(&p, &RulaSettings::default()).is_err());
    let bad = RebaSettings {
        upright_tolerance_deg: -1.0,
    };
    assert!(score_reba(&RebaPosture::neutral(), &bad).is_err());
}

#[test]
fn values_beyond_a_bands_end_score_in_the_end_band_and_only_impossible_ones_are_errors() {
    let reba = |f: &dyn Fn(&mut RebaPosture)| {
        let mut p = RebaPosture::neutral();
        f(&mut p);
        score_reba(&p, &RebaSettings::default())
    };
    // A real hyperextended elbow (test_mocap.mvnx, jLeftElbow Z = -32.105178 in frame 37):
    // the worksheet's lower-arm bands are [60, 100] → 1 and "< 60 or > 100" → 2, so -32° is 2.
    // Table B (UA 1, LA 2, W 1) = 1 as printed, the same as the other side's (1, 1, 1) = 1.
    let s = reba(&|p| p.left.elbow_flexion_deg = -32.105_178).unwrap();
    assert_eq!((s.left.lower_arm.base, s.left.lower_arm.total), (2, 2));
    assert_eq!(s.left.table_b, 1);
    assert_eq!(s.score, 1);
    // At the ends of the allowed range, and just inside the old -30° limit.
    for elbow in [-180.0, -30.000_001, -90.0, 180.0] {
        let s = reba(&|p| p.right.elbow_flexion_deg = elbow).unwrap();
        assert_eq!(s.right.lower_arm.total, 2, "{elbow}");
    }
    // A hyperextended knee: the knee adjustment's first band is "≤ 30°" → +0.
    for knee in [-5.0, -45.0, -180.0] {
        let s = reba(&|p| p.legs.knee_flexion_deg = knee).unwrap();
        assert_eq!((s.legs.adjustment, s.legs.total), (0, 1), "{knee}");
    }
    // Beyond a half turn is not a rotation angle any system reports; NaN and infinities are not numbers.
    for bad in [-180.000_001, 180.5, -1e9, f64::NAN, f64::NEG_INFINITY] {
        let e = reba(&|p| p.left.elbow_flexion_deg = bad).unwrap_err();
        assert!(
            matches!(
                e,
                RulaError::OutOfRange {
                    field: "left.elbow_flexion_deg",
                    min: -180.0,
                    max: 180.0,
                    ..
                } | RulaError::NotFinite {
                    field: "left.elbow_flexion_deg",
                    ..
                }
            ),
            "{bad}: {e}"
        );
        assert!(reba(&|p| p.legs.knee_flexion_deg = bad).is_err(), "{bad}");
    }
    assert_eq!(
        reba(&|p| p.right.elbow_flexion_deg = -200.0)
            .unwrap_err()
            .to_string(),
        "right.elbow_flexion_deg = -200 is outside the allowed range [-180, 180]"
    );
    // The measured-angle profile: a hyperextended knee and elbow are scored, not rejected.
    let mut m = MeasuredPosture::neutral();
    m.left_knee_flexion_deg = -35.0;
    m.right_arm.elbow_flexion_deg = -40.0;
    let s = RebaProfile::standard()
        .score(&m, &TaskInputs::default())
        .unwrap();
    assert_eq!((s.legs.total, s.right.lower_arm.total), (1, 2));
    m.left_knee_flexion_deg = -181.0;
    assert!(
        RebaProfile::standard()
            .score(&m, &TaskInputs::default())
            .is_err()
    );
    // RULA: lower arm "< 60° or > 100°" → 2, hyperextension included.
    let mut p = rula_posture();
    p.lower_arm.flexion_deg = -31.0;
    let s = score_rula(&p, &RulaSettings::default()).unwrap();
    assert_eq!(s.lower_arm.base, 2);
    p.lower_arm.flexion_deg = -180.5;
    assert!(score_rula(&p, &RulaSettings::default()).is_err());
}

#[test]
fn imu_profile_follows_the_thesis_and_fixes_its_bugs() {
    let profile = RebaProfile::imu_thesis();
    let task = TaskInputs::default();
    // Both twist and side bend beyond the thesis's thresholds: one +1, never two.
    let mut m = MeasuredPosture::neutral();
    m.trunk_twist_deg = 5.0;
    m.trunk_lateral_bend_deg = 5.0;
    m.trunk_flexion_deg = 70.0;
    let s = profile.score(&m, &task).unwrap();
    assert_eq!(s.trunk.total, 5);
    // The left knee is tested as the left knee (the thesis's code tested the right one).
    let mut m = MeasuredPosture::neutral();
    m.left_knee_flexion_deg = 45.0;
    let s = profile.score(&m, &task).unwrap();
    assert_eq!(s.legs.total, 3, "different knee scores: 2 + max(1, 0)");
    m.right_knee_flexion_deg = 50.0;
    let s = profile.score(&m, &task).unwrap();
    assert_eq!(s.legs.total, 2, "equal knee scores: 1 + 1");
    // Upright only at exactly 0° in the thesis's profile; tolerance in the standard one.
    let mut m = MeasuredPosture::neutral();
    m.trunk_flexion_deg = 1.0;
    assert_eq!(profile.score(&m, &task).unwrap().trunk.total, 2);
    assert_eq!(
        RebaProfile::standard()
            .score(&m, &task)
            .unwrap()
            .trunk
            .total,
        1
    );
    // Abduction ≥ 30° in the thesis's profile.
    let mut m = MeasuredPosture::neutral();
    m.right_arm.shoulder_abduction_deg = 25.0;
    assert!(
        !profile
            .posture(&m, &task)
            .unwrap()
            .right
            .abducted_or_rotated
    );
    assert!(
        RebaProfile::standard()
            .posture(&m, &task)
            .unwrap()
            .right
            .abducted_or_rotated
    );
    // Exactly 10 kg is scored (+1), not left out as in the thesis's code.
    let task10 = TaskInputs {
        load: rula_core::reba::RebaLoad {
            load_kg: 10.0,
            shock: false,
        },
        ..TaskInputs::default()
    };
    assert_eq!(
        profile
            .score(&MeasuredPosture::neutral(), &task10)
            .unwrap()
            .load,
        1
    );
}

#[test]
fn task_inputs_are_checked_as_the_posture_checks_the_load() {
    let with_load = |load_kg: f64| TaskInputs {
        load: rula_core::reba::RebaLoad {
            load_kg,
            shock: false,
        },
        ..TaskInputs::default()
    };
    for load_kg in [0.0, 4.9, 1000.0] {
        assert!(with_load(load_kg).validate().is_ok(), "{load_kg}");
        // What validate accepts, scoring accepts.
        assert!(
            RebaProfile::standard()
                .score(&MeasuredPosture::neutral(), &with_load(load_kg))
                .is_ok()
        );
    }
    for load_kg in [-0.1, 1000.5, f64::NAN, f64::INFINITY] {
        let error = with_load(load_kg).validate().unwrap_err();
        assert!(
            matches!(
                error,
                RulaError::OutOfRange {
                    field: "load.load_kg",
                    ..
                } | RulaError::NotFinite {
                    field: "load.load_kg",
                    ..
                }
            ),
            "{load_kg}: {error}"
        );
        // And what it rejects, scoring rejects: every frame would fail.
        assert!(
            RebaProfile::standard()
                .score(&MeasuredPosture::neutral(), &with_load(load_kg))
                .is_err()
        );
    }
}

#[test]
fn arm_only_rula_matches_hand_worked_postures() {
    let s = ArmRulaSettings::default();
    let score = |e: [f64; 3], w: [f64; 3], yaw: f64, roll: f64| {
        score_arm(
            &ArmPosture::try_new(Point3::from(e), Point3::from(w), yaw, roll).unwrap(),
            &s,
        )
    };
    // Arm reaching forward and up: pitch 90° exactly → 3; elbow straight → 2; wrist
    // x = 0 → no midline; yaw 10° → wrist 2; roll 20° → twist 2. Table A (3, 2, 2, 2) = 4.
    let r = score([0.0, 0.3, 0.0], [0.0, 0.59, 0.0], 10.0, 20.0);
    assert_eq!(
        (r.upper_arm.total, r.lower_arm.total, r.wrist, r.wrist_twist),
        (3, 2, 2, 2)
    );
    assert_eq!(r.score, 4);
    // Elbow out to the side at 30° abduction, forearm forward: pitch 0 → 1, abducted → 2;
    // bend 90° → 1, wrist x = 0.15 > 0.10 → +1 = 2; Table A (2, 2, 1, 1) = 3.
    let x = 0.3 * 30f64.to_radians().sin();
    let z = -0.3 * 30f64.to_radians().cos();
    let r = score([x, 0.0, z], [x, 0.29, z], 0.0, 0.0);
    assert_eq!((r.upper_arm.total, r.lower_arm.total), (2, 2));
    assert_eq!(r.score, 3);
}

fn any_rula_posture() -> impl Strategy<Value = RulaPosture> {
    (
        (
            -180.0..180.0f64,
            any::<bool>(),
            any::<bool>(),
            any::<bool>(),
        ),
        (-180.0..=180.0f64, any::<bool>()),
        (-180.0..180.0f64, any::<bool>(), any::<bool>()),
        (-180.0..180.0f64, any::<bool>(), any::<bool>()),
        (
            -180.0..180.0f64,
            any::<bool>(),
            any::<bool>(),
            any::<bool>(),
        ),
        (any::<bool>(), any::<bool>(), 0u8..4, any::<bool>(), 0u8..4),
    )
        .prop_map(|(ua, la, w, n, t, (legs, am, af, bm, bf))| {
            let force = |i| match i {
                0 => RulaForce::Light,
                1 => RulaForce::Intermittent2To10Kg,
                2 => RulaForce::Static2To10Kg,
                _ => RulaForce::Heavy,
            };
            let mut p = RulaPosture::neutral();
            p.upper_arm.flexion_deg = ua.0;
            p.upper_arm.shoulder_raised = ua.1;
            p.upper_arm.abducted = ua.2;
            p.upper_arm.supported_or_leaning = ua.3;
            p.lower_arm.flexion_deg = la.0;
            p.lower_arm.across_midline_or_out_to_side = la.1;
            p.wrist.flexion_deg = w.0;
            p.wrist.deviated = w.1;
            p.wrist.twist = if w.2 {
                WristTwist::EndOfRange
            } else {
                WristTwist::MidRange
            };
            p.neck.flexion_deg = n.0;
            p.neck.twisted = n.1;
            p.neck.side_bent = n.2;
            p.trunk.flexion_deg = t.0;
            p.trunk.twisted = t.1;
            p.trunk.side_bent = t.2;
            p.trunk.well_supported_sitting = t.3;
            p.legs = if legs {
                RulaLegs::NotSupported
            } else {
                RulaLegs::Supported
            };
            p.arm_load.static_or_repeated = am;
            p.arm_load.force = force(af);
            p.body_load.static_or_repeated = bm;
            p.body_load.force = force(bf);
            p
        })
}

fn any_reba_posture() -> impl Strategy<Value = RebaPosture> {
    let arm = (
        -180.0..180.0f64,
        any::<bool>(),
        any::<bool>(),
        any::<bool>(),
        -180.0..=180.0f64,
        -180.0..180.0f64,
        any::<bool>(),
    )
        .prop_map(|(ua, ab, sr, sup, el, wr, dev)| rula_core::reba::RebaArm {
            upper_arm_flexion_deg: ua,
            abducted_or_rotated: ab,
            shoulder_raised: sr,
            supported_or_gravity_assisted: sup,
            elbow_flexion_deg: el,
            wrist_flexion_deg: wr,
            wrist_deviated_or_twisted: dev,
        });
    (
        (
            -180.0..180.0f64,
            any::<bool>(),
            -180.0..180.0f64,
            any::<bool>(),
        ),
        (any::<bool>(), -180.0..=180.0f64, any::<bool>()),
        arm.clone(),
        arm,
        (
            0.0..30.0f64,
            any::<bool>(),
            0u8..4,
            any::<bool>(),
            any::<bool>(),
            any::<bool>(),
        ),
    )
        .prop_map(
            |(nt, legs, left, right, (kg, shock, coupling, a1, a2, a3))| {
                let mut p = RebaPosture::neutral();
                p.neck.flexion_deg = nt.0;
                p.neck.twisted_or_side_bent = nt.1;
                p.trunk.flexion_deg = nt.2;
                p.trunk.twisted_or_side_bent = nt.3;
                p.legs.support = if legs.0 {
                    LegSupport::Unilateral
                } else {
                    LegSupport::Bilateral
                };
                p.legs.knee_flexion_deg = legs.1;
                p.legs.sitting = legs.2;
                p.left = left;
                p.right = right;
                p.load.load_kg = kg;
                p.load.shock = shock;
                p.coupling = [
                    Coupling::Good,
                    Coupling::Fair,
                    Coupling::Poor,
                    Coupling::Unacceptable,
                ][usize::from(coupling)];
                p.activity.static_posture = a1;
                p.activity.repeated_small_range = a2;
                p.activity.rapid_large_change = a3;
                p
            },
        )
}

proptest! {
    #[test]
    fn rula_scores_stay_in_range(p in any_rula_posture()) {
        let s = score_rula(&p, &RulaSettings::default()).unwrap();
        prop_assert!((1..=7).contains(&s.score));
        prop_assert!((1..=9).contains(&s.table_a) && (1..=9).contains(&s.table_b));
        prop_assert_eq!(s.action, RulaAction::of(s.score));
    }

    #[test]
    fn reba_scores_stay_in_range(p in any_reba_posture()) {
        let s = score_reba(&p, &RebaSettings::default()).unwrap();
        prop_assert!((1..=15).contains(&s.score));
        prop_assert!((1..=12).contains(&s.score_a));
        prop_assert!((1..=12).contains(&s.left.score_b) && (1..=12).contains(&s.right.score_b));
        prop_assert_eq!(s.risk, RebaRisk::of(s.score));
    }

    #[test]
    fn reba_never_scores_lower_when_one_component_worsens(
        p in any_reba_posture(),
        which in 0usize..8,
    ) {
        let base = score_reba(&p, &RebaSettings::default()).unwrap();
        let mut worse = p;
        match which {
            0 => worse.neck.twisted_or_side_bent = true,
            1 => worse.trunk.twisted_or_side_bent = true,
            2 => worse.right.abducted_or_rotated = true,
            3 => worse.left.wrist_deviated_or_twisted = true,
            4 => worse.load.shock = true,
            5 => worse.activity.rapid_large_change = true,
            6 => worse.legs.support = LegSupport::Unilateral,
            _ => worse.coupling = Coupling::Unacceptable,
        }
        let worse_score = score_reba(&worse, &RebaSettings::default()).unwrap();
        prop_assert!(worse_score.score >= base.score, "{} < {}", worse_score.score, base.score);
    }

    #[test]
    fn rula_never_scores_lower_when_one_component_worsens(
        p in any_rula_posture(),
        which in 0usize..8,
    ) {
        let base = score_rula(&p, &RulaSettings::default()).unwrap();
        let mut worse = p;
        match which {
            0 => worse.upper_arm.shoulder_raised = true,
            1 => worse.lower_arm.across_midline_or_out_to_side = true,
            2 => worse.wrist.deviated = true,
            3 => worse.wrist.twist = WristTwist::EndOfRange,
            4 => worse.neck.side_bent = true,
            5 => worse.trunk.twisted = true,
            6 => worse.arm_load.static_or_repeated = true,
            _ => worse.body_load.force = RulaForce::Heavy,
        }
        let worse_score = score_rula(&worse, &RulaSettings::default()).unwrap();
        prop_assert!(worse_score.score >= base.score);
    }

    #[test]
    fn arm_only_rula_stays_in_range_and_rula_one_means_both_parts_one(
        e in (-0.4..0.4f64, -0.4..0.4f64, -0.4..0.4f64),
        w in (-0.8..0.8f64, -0.8..0.8f64, -0.8..0.8f64),
    ) {
        let e = Point3::new(e.0, e.1, e.2);
        let w = Point3::new(w.0, w.1, w.2);
        if let Ok(posture) = ArmPosture::try_new(e, w, 0.0, 0.0) {
            let r = score_arm(&posture, &ArmRulaSettings::default());
            prop_assert!((1..=9).contains(&r.score));
            prop_assert_eq!(r.score == 1, r.upper_arm.total == 1 && r.lower_arm.total == 1);
        }
    }

    #[test]
    fn serde_round_trips(p in any_reba_posture(), q in any_rula_posture()) {
        let json = serde_json::to_string(&p).unwrap();
        prop_assert_eq!(serde_json::from_str::<RebaPosture>(&json).unwrap(), p);
        let json = serde_json::to_string(&q).unwrap();
        prop_assert_eq!(serde_json::from_str::<RulaPosture>(&json).unwrap(), q);
        let s = score_reba(&p, &RebaSettings::default()).unwrap();
        let json = serde_json::to_string(&s).unwrap();
        prop_assert_eq!(serde_json::from_str::<rula_core::reba::RebaScore>(&json).unwrap(), s);
    }
}

#[test]
fn arm_posture_deserialisation_validates() {
    let ok: ArmPosture = serde_json::from_str(
        r#"{"elbow_in_shoulder_m":[0,0,-0.3],"wrist_in_shoulder_m":[0,0.29,-0.3]}"#,
    )
    .unwrap();
    assert_eq!(score_arm(&ok, &ArmRulaSettings::default()).score, 1);
    let json = serde_json::to_string(&ok).unwrap();
    assert_eq!(serde_json::from_str::<ArmPosture>(&json).unwrap(), ok);
    let bad = serde_json::from_str::<ArmPosture>(
        r#"{"elbow_in_shoulder_m":[0,0,0],"wrist_in_shoulder_m":[0,0.29,-0.3]}"#,
    );
    assert!(bad.unwrap_err().to_string().contains("upper_arm"));
}
