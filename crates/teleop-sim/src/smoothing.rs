//! Gaussian smoothing of a uniformly sampled trace, as the thesis applies to its RULA plots.

/// Smooths `samples` (uniformly spaced `dt_s` apart) with a Gaussian kernel of standard deviation
/// `sigma_s`, truncated at four standard deviations, mirroring the trace at both ends
/// (`scipy.ndimage.gaussian_filter1d`'s default `reflect` mode).
///
/// Returns a copy of `samples` when `sigma_s` or `dt_s` is not positive and finite.
#[must_use]
pub fn gaussian_smooth(samples: &[f64], dt_s: f64, sigma_s: f64) -> Vec<f64> {
    let n = samples.len();
    if n == 0 || !(sigma_s > 0.0 && sigma_s.is_finite() && dt_s > 0.0 && dt_s.is_finite()) {
        return samples.to_vec();
    }
    let sigma = sigma_s / dt_s;
    let radius = (4.0 * sigma).ceil().min(1e7) as usize;
    let kernel: Vec<f64> = (0..=radius)
        .map(|k| (-0.5 * (k as f64 / sigma).powi(2)).exp())
        .collect();
    let norm: f64 = kernel[0] + 2.0 * kernel[1..].iter().sum::<f64>();
    // Reflect: index -1 maps to 0, -2 to 1, n to n-1 (scipy "reflect" = half-sample symmetric).
    let at = |i: isize| -> f64 {
        let n = n as isize;
        let period = 2 * n;
        let mut j = i.rem_euclid(period);
        if j >= n {
            j = period - 1 - j;
        }
        samples[j as usize]
    };
    (0..n as isize)
        .map(|i| {
            let mut acc = kernel[0] * at(i);
            for (k, w) in kernel.iter().enumerate().skip(1) {
                let k = k as isize;
                acc += w * (at(i - k) + at(i + k));
            }
            acc / norm
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_stays_constant() {
        let out = gaussian_smooth(&[3.0; 50], 0.01, 0.1);
        assert!(out.iter().all(|v| (v - 3.0).abs() < 1e-12));
    }

    #[test]
    fn a_step_is_smoothed_to_the_normal_cdf() {
        // A unit step at the midpoint, sigma = 10 samples: value 10 samples after the step is
        // Phi(1 - 0.05) for the half-sample offset; compare with the normal CDF (erf series).
        let n = 400;
        let step: Vec<f64> = (0..n).map(|i| if i >= n / 2 { 1.0 } else { 0.0 }).collect();
        let out = gaussian_smooth(&step, 1.0, 10.0);
        // Sample i = n/2 + 10 sits 10.5 samples after the step edge (which lies at n/2 - 0.5).
        let z: f64 = 10.5 / 10.0;
        let phi = 0.5 * (1.0 + erf(z / std::f64::consts::SQRT_2));
        assert!(
            (out[n / 2 + 10] - phi).abs() < 2e-3,
            "{} vs {phi}",
            out[n / 2 + 10]
        );
        // Symmetry about the edge.
        assert!((out[n / 2 + 10] + out[n / 2 - 11] - 1.0).abs() < 1e-9);
    }

    /// Abramowitz–Stegun 7.1.26 (|error| < 1.5e-7).
    fn erf(x: f64) -> f64 {
        let t = 1.0 / (1.0 + 0.327_591_1 * x.abs());
        let y = 1.0
            - (((((1.061_405_429 * t - 1.453_152_027) * t) + 1.421_413_741) * t - 0.284_496_736)
                * t
                + 0.254_829_592)
                * t
                * (-x * x).exp();
        if x >= 0.0 { y } else { -y }
    }
}
