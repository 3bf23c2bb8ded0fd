//! Parsing whitespace-separated number lists, the bulk of an MVNX file.
//!
//! MVN writes fixed-point decimals ("-0.857073"). For those the fast path
//! computes `mantissa / 10^k` with both operands exact in f64 (mantissa
//! below 2^53, k at most 22), which IEEE division rounds correctly: the
//! result is bit-identical to `str::parse::<f64>` (Clinger's fast path).
//! Everything else (exponents, long mantissas) goes through `str::parse`.

/// Powers of ten exactly representable in f64.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Largest integer below which every integer is exact in f64.
const EXACT_INT: u64 = 1 << 53;

#[inline]
fn is_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\n' | b'\r')
}

/// Parses one token; `None` when it is not a finite number.
#[inline]
pub(crate) fn parse_token(token: &[u8]) -> Option<f64> {
    if let Some(v) = parse_fast(token) {
        return Some(v);
    }
    let s = std::str::from_utf8(token).ok()?;
    let v: f64 = s.parse().ok()?;
    v.is_finite().then_some(v)
}

#[inline]
fn parse_fast(token: &[u8]) -> Option<f64> {
    let (negative, digits) = match token.first()? {
        b'-' => (true, &token[1..]),
        b'+' => (false, &token[1..]),
        _ => (false, token),
    };
    let mut mantissa: u64 = 0;
    let mut frac_digits: usize = 0;
    let mut seen_dot = false;
    let mut seen_digit = false;
    for &b in digits {
        match b {
            b'0'..=b'9' => {
                mantissa = mantissa.checked_mul(10)?.checked_add(u64::from(b - b'0'))?;
                seen_digit = true;
                if seen_dot {
                    frac_digits += 1;
                }
            }
            b'.' if !seen_dot => seen_dot = true,
            _ => return None,
        }
    }
    if !seen_digit || mantissa >= EXACT_INT || frac_digits >= POW10.len() {
        return None;
    }
    #[allow(
        clippy::cast_precision_loss,
        reason = "mantissa < 2^53 is exact in f64"
    )]
    let value = mantissa as f64 / POW10[frac_digits];
    Some(if negative { -value } else { value })
}

/// What went wrong in a list: the 0-based position and the token.
#[derive(Debug)]
pub(crate) struct BadToken {
    pub(crate) position: usize,
    pub(crate) token: String,
}

/// Parses every token of `text` into `out` (appending).
pub(crate) fn parse_list(text: &[u8], out: &mut Vec<f64>) -> Result<(), BadToken> {
    let mut i = 0;
    let n = text.len();
    while i < n {
        while i < n && is_space(text[i]) {
            i += 1;
        }
        if i == n {
            break;
        }
        let start = i;
        while i < n && !is_space(text[i]) {
            i += 1;
        }
        let token = &text[start..i];
        match parse_token(token) {
            Some(v) => out.push(v),
            None => {
                return Err(BadToken {
                    position: out.len(),
                    token: String::from_utf8_lossy(&token[..token.len().min(64)]).into_owned(),
                });
            }
        }
    }
    Ok(())
}

/// Counts the whitespace-separated tokens of `text` without parsing them.
pub(crate) fn count_tokens(text: &[u8]) -> usize {
    let mut count = 0;
    let mut in_token = false;
    for &b in text {
        let space = is_space(b);
        if !space && !in_token {
            count += 1;
        }
        in_token = !space;
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn fixed_point_values_parse_like_std() {
        for s in [
            "0",
            "-0",
            "0.000000",
            "-0.000000",
            "1.5",
            "-0.857073",
            "124.786828",
            "+3.25",
            "1e3",
            "1E-7",
            "123456789012345678901234567890",
            "0.1",
            "9007199254740993",
            "1.7976931348623157e308",
        ] {
            let expected: f64 = s.parse().unwrap();
            let got = parse_token(s.as_bytes()).unwrap();
            assert_eq!(got.to_bits(), expected.to_bits(), "{s}");
        }
    }

    #[test]
    fn garbage_and_non_finite_are_rejected() {
        for s in [
            "",
            "-",
            ".",
            "1.2.3",
            "abc",
            "nan",
            "NaN",
            "inf",
            "-infinity",
            "1e400",
            "1,5",
        ] {
            assert!(parse_token(s.as_bytes()).is_none(), "{s}");
        }
    }

    #[test]
    fn lists_report_the_bad_position() {
        let mut out = Vec::new();
        let err = parse_list(b" 1 2\n\tx3 4", &mut out).unwrap_err();
        assert_eq!(err.position, 2);
        assert_eq!(err.token, "x3");
        assert_eq!(count_tokens(b" 1 2\n\tx3 4 "), 4);
        assert_eq!(count_tokens(b""), 0);
    }

    proptest! {
        #[test]
        fn fast_path_agrees_with_std_on_mvn_style_decimals(v in -1.0e6f64..1.0e6, decimals in 0usize..12) {
            let s = format!("{v:.decimals$}");
            let expected: f64 = s.parse().unwrap();
            prop_assert_eq!(parse_token(s.as_bytes()).unwrap().to_bits(), expected.to_bits());
        }

        #[test]
        fn shortest_representation_round_trips(v in proptest::num::f64::NORMAL | proptest::num::f64::ZERO) {
            let s = format!("{v}");
            prop_assert_eq!(parse_token(s.as_bytes()).unwrap().to_bits(), v.to_bits());
        }
    }
}
