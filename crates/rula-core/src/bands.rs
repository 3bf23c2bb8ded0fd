//! The one band rule of the spec: the neutral band is closed on both ends, every
//! other band is closed at its far end (`[-20, 20] → 1`, `(20, 45] → 2`, `(45, 90] → 3`).

/// Score of a flexion angle against increasing band edges, counting from `first`.
///
/// `edges = [e1, e2, ...]` gives `[.., e1] → first`, `(e1, e2] → first + 1`, … and
/// `> e_last → first + edges.len()`. NaN falls into the last (worst) band.
#[inline(always)]
pub(crate) fn above(value: f64, edges: &[f64], first: u8) -> u8 {
    let mut score = first;
    for &edge in edges {
        if value <= edge {
            return score;
        }
        score += 1;
    }
    score
}

/// True when `value` lies in the closed interval `[lo, hi]`.
#[inline]
pub(crate) fn within(value: f64, lo: f64, hi: f64) -> bool {
    value >= lo && value <= hi
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bands_close_at_their_far_end() {
        let edges = [20.0, 45.0, 90.0];
        assert_eq!(above(20.0, &edges, 1), 1);
        assert_eq!(above(20.000_001, &edges, 1), 2);
        assert_eq!(above(45.0, &edges, 1), 2);
        assert_eq!(above(90.0, &edges, 1), 3);
        assert_eq!(above(90.1, &edges, 1), 4);
        assert_eq!(above(f64::NAN, &edges, 1), 4);
    }
}
