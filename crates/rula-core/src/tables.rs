//! The published score tables, as printed in the spec (`ergonomic-scoring.md`).
//!
//! RULA: McAtamney & Corlett (1993), Tables A, B and C.
//! REBA: Hignett & McAtamney (2000), Tables A, B and C.
//! Every lookup takes 1-based scores, as the worksheets do, and returns `None`
//! outside the table instead of panicking.

/// RULA Table A: rows upper arm 1..=6 × lower arm 1..=3; columns wrist 1..=4 × twist 1..=2.
const RULA_A: [[u8; 8]; 18] = [
    [1, 2, 2, 2, 2, 3, 3, 3],
    [2, 2, 2, 2, 3, 3, 3, 3],
    [2, 3, 3, 3, 3, 3, 4, 4],
    [2, 3, 3, 3, 3, 4, 4, 4],
    [3, 3, 3, 3, 3, 4, 4, 4],
    [3, 4, 4, 4, 4, 4, 5, 5],
    [3, 3, 4, 4, 4, 4, 5, 5],
    [3, 4, 4, 4, 4, 4, 5, 5],
    [4, 4, 4, 4, 4, 5, 5, 5],
    [4, 4, 4, 4, 4, 5, 5, 5],
    [4, 4, 4, 4, 4, 5, 5, 5],
    [4, 4, 4, 5, 5, 5, 6, 6],
    [5, 5, 5, 5, 5, 6, 6, 7],
    [5, 6, 6, 6, 6, 7, 7, 7],
    [6, 6, 6, 7, 7, 7, 7, 8],
    [7, 7, 7, 7, 7, 8, 8, 9],
    [8, 8, 8, 8, 8, 9, 9, 9],
    [9, 9, 9, 9, 9, 9, 9, 9],
];

/// RULA Table B: rows neck 1..=6; columns trunk 1..=6 × legs 1..=2.
const RULA_B: [[u8; 12]; 6] = [
    [1, 3, 2, 3, 3, 4, 5, 5, 6, 6, 7, 7],
    [2, 3, 2, 3, 4, 5, 5, 5, 6, 7, 7, 7],
    [3, 3, 3, 4, 4, 5, 5, 6, 6, 7, 7, 7],
    [5, 5, 5, 6, 6, 7, 7, 7, 7, 7, 8, 8],
    [7, 7, 7, 7, 7, 8, 8, 8, 8, 8, 8, 8],
    [8, 8, 8, 8, 8, 8, 8, 9, 9, 9, 9, 9],
];

/// RULA Table C: rows score C 1..=8 (8 means 8+); columns score D 1..=7 (7 means 7+).
const RULA_C: [[u8; 7]; 8] = [
    [1, 2, 3, 3, 4, 5, 5],
    [2, 2, 3, 4, 4, 5, 5],
    [3, 3, 3, 4, 4, 5, 6],
    [3, 3, 3, 4, 5, 6, 6],
    [4, 4, 4, 5, 6, 7, 7],
    [4, 4, 5, 6, 6, 7, 7],
    [5, 5, 6, 6, 7, 7, 7],
    [5, 5, 6, 7, 7, 7, 7],
];

/// REBA Table A: rows trunk 1..=5; columns neck 1..=3 × legs 1..=4.
const REBA_A: [[u8; 12]; 5] = [
    [1, 2, 3, 4, 1, 2, 3, 4, 3, 3, 5, 6],
    [2, 3, 4, 5, 3, 4, 5, 6, 4, 5, 6, 7],
    [2, 4, 5, 6, 4, 5, 6, 7, 5, 6, 7, 8],
    [3, 5, 6, 7, 5, 6, 7, 8, 6, 7, 8, 9],
    [4, 6, 7, 8, 6, 7, 8, 9, 7, 8, 9, 9],
];

/// REBA Table B: rows upper arm 1..=6; columns lower arm 1..=2 × wrist 1..=3.
const REBA_B: [[u8; 6]; 6] = [
    [1, 2, 2, 1, 2, 3],
    [1, 2, 3, 2, 3, 4],
    [3, 4, 5, 4, 5, 5],
    [4, 5, 5, 5, 6, 7],
    [6, 7, 8, 7, 8, 8],
    [7, 8, 8, 8, 9, 9],
];

/// REBA Table C: rows score A 1..=12; columns score B 1..=12.
const REBA_C: [[u8; 12]; 12] = [
    [1, 1, 1, 2, 3, 3, 4, 5, 6, 7, 7, 7],
    [1, 2, 2, 3, 4, 4, 5, 6, 6, 7, 7, 8],
    [2, 3, 3, 3, 4, 5, 6, 7, 7, 8, 8, 8],
    [3, 4, 4, 4, 5, 6, 7, 8, 8, 9, 9, 9],
    [4, 4, 4, 5, 6, 7, 8, 8, 9, 9, 9, 9],
    [6, 6, 6, 7, 8, 8, 9, 9, 10, 10, 10, 10],
    [7, 7, 7, 8, 9, 9, 9, 10, 10, 11, 11, 11],
    [8, 8, 8, 9, 10, 10, 10, 10, 10, 11, 11, 11],
    [9, 9, 9, 10, 10, 10, 11, 11, 11, 12, 12, 12],
    [10, 10, 10, 11, 11, 11, 11, 12, 12, 12, 12, 12],
    [11, 11, 11, 11, 12, 12, 12, 12, 12, 12, 12, 12],
    [12, 12, 12, 12, 12, 12, 12, 12, 12, 12, 12, 12],
];

/// Zero-based index of a 1-based score, if it lies in `1..=max`.
#[inline]
fn idx(score: u8, max: u8) -> Option<usize> {
    (1..=max).contains(&score).then(|| usize::from(score - 1))
}

/// RULA Table A: upper arm 1..=6, lower arm 1..=3, wrist 1..=4, wrist twist 1..=2.
#[inline]
#[must_use]
pub fn rula_table_a(upper_arm: u8, lower_arm: u8, wrist: u8, twist: u8) -> Option<u8> {
    let row = idx(upper_arm, 6)? * 3 + idx(lower_arm, 3)?;
    let col = idx(wrist, 4)? * 2 + idx(twist, 2)?;
    Some(RULA_A[row][col])
}

/// RULA Table B: neck 1..=6, trunk 1..=6, legs 1..=2.
#[inline]
#[must_use]
pub fn rula_table_b(neck: u8, trunk: u8, legs: u8) -> Option<u8> {
    let col = idx(trunk, 6)? * 2 + idx(legs, 2)?;
    Some(RULA_B[idx(neck, 6)?][col])
}

/// RULA Table C: score C >= 1 (8 and above share a row), score D >= 1 (7 and above share a column).
#[inline]
#[must_use]
pub fn rula_table_c(score_c: u8, score_d: u8) -> Option<u8> {
    let row = idx(score_c.min(8), 8)?;
    let col = idx(score_d.min(7), 7)?;
    Some(RULA_C[row][col])
}

/// REBA Table A: trunk 1..=5, neck 1..=3, legs 1..=4.
#[inline]
#[must_use]
pub fn reba_table_a(trunk: u8, neck: u8, legs: u8) -> Option<u8> {
    let col = idx(neck, 3)? * 4 + idx(legs, 4)?;
    Some(REBA_A[idx(trunk, 5)?][col])
}

/// REBA Table B: upper arm 1..=6, lower arm 1..=2, wrist 1..=3.
#[inline]
#[must_use]
pub fn reba_table_b(upper_arm: u8, lower_arm: u8, wrist: u8) -> Option<u8> {
    let col = idx(lower_arm, 2)? * 3 + idx(wrist, 3)?;
    Some(REBA_B[idx(upper_arm, 6)?][col])
}

/// REBA Table C: score A 1..=12, score B 1..=12.
#[inline]
#[must_use]
pub fn reba_table_c(score_a: u8, score_b: u8) -> Option<u8> {
    Some(REBA_C[idx(score_a, 12)?][idx(score_b, 12)?])
}
