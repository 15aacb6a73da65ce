//! Statistics of success rates and means: Wilson score intervals, a one-sided exact test of a
//! drop, and the standard error of a mean.

/// The Wilson score interval of `successes` out of `trials` at normal quantile `z`
/// (1.96 for 95 %). Returns `[0, 1]` for no trials.
pub fn wilson_interval(successes: usize, trials: usize, z: f64) -> [f64; 2] {
    if trials == 0 {
        return [0.0, 1.0];
    }
    let n = trials as f64;
    let p = successes as f64 / n;
    let z2 = z * z;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = z / (1.0 + z2 / n) * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    [(centre - half).max(0.0), (centre + half).min(1.0)]
}

/// The 95 % Wilson interval.
pub fn wilson95(successes: usize, trials: usize) -> [f64; 2] {
    wilson_interval(successes, trials, 1.959_963_984_540_054)
}

/// One-sided Fisher exact test that the candidate's success rate is lower than the
/// baseline's: the probability, with the margins fixed, of a candidate doing as badly as it
/// did or worse if both came from one rate. Exact for any number of trials (10 or 10,000).
pub fn fisher_one_sided_lower(candidate: (usize, usize), baseline: (usize, usize)) -> f64 {
    let (a, n1) = candidate;
    let (c, n2) = baseline;
    let k = a + c; // total successes
    let n = n1 + n2;
    let lo = k.saturating_sub(n2);
    let ln_denominator = ln_choose(n, k);
    let mut p = 0.0;
    for x in lo..=a.min(k) {
        p += (ln_choose(n1, x) + ln_choose(n2, k - x) - ln_denominator).exp();
    }
    p.min(1.0)
}

/// The standard error of the mean of `values`: the sample standard deviation (n - 1) over
/// the square root of n; 0 for fewer than two values.
pub fn standard_error(values: &[f64]) -> f64 {
    let n = values.len();
    if n < 2 {
        return 0.0;
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    let variance = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    (variance / n as f64).sqrt()
}

fn ln_choose(n: usize, k: usize) -> f64 {
    if k > n {
        return f64::NEG_INFINITY;
    }
    ln_factorial(n) - ln_factorial(k) - ln_factorial(n - k)
}

/// ln(n!), exact summation below 256 and Stirling's series above.
fn ln_factorial(n: usize) -> f64 {
    if n < 256 {
        (2..=n).map(|i| (i as f64).ln()).sum()
    } else {
        let x = n as f64;
        x * x.ln() - x + 0.5 * (2.0 * std::f64::consts::PI * x).ln() + 1.0 / (12.0 * x) - 1.0 / (360.0 * x.powi(3))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_published_values() {
        // 114/120: about [0.895, 0.977].
        let [lo, hi] = wilson95(114, 120);
        assert!((lo - 0.8951).abs() < 1e-3 && (hi - 0.9769).abs() < 1e-3, "{lo} {hi}");
        let [lo, hi] = wilson95(0, 10);
        assert!(lo == 0.0 && (hi - 0.2775).abs() < 1e-3);
        assert_eq!(wilson95(0, 0), [0.0, 1.0]);
    }

    #[test]
    fn fisher_detects_real_drops_only() {
        assert!(fisher_one_sided_lower((114, 120), (114, 120)) > 0.5);
        assert!(fisher_one_sided_lower((96, 120), (114, 120)) < 0.001);
        // Small samples: 8/10 against 10/10 is not significant at 5 %.
        assert!(fisher_one_sided_lower((8, 10), (10, 10)) > 0.05);
        // Large samples: a 1-point drop over 10,000 trials is significant.
        assert!(fisher_one_sided_lower((9400, 10000), (9500, 10000)) < 0.01);
        assert!(fisher_one_sided_lower((9500, 10000), (9500, 10000)) > 0.4);
    }

    #[test]
    fn standard_error_by_hand() {
        // Values 1, 2, 3, 4: mean 2.5, sample variance 5/3, standard error sqrt(5/12).
        assert!((standard_error(&[1.0, 2.0, 3.0, 4.0]) - (5.0f64 / 12.0).sqrt()).abs() < 1e-12);
        assert_eq!(standard_error(&[7.0; 5]), 0.0);
        assert_eq!(standard_error(&[3.0]), 0.0);
        assert_eq!(standard_error(&[]), 0.0);
    }

    #[test]
    fn stirling_agrees_with_summation() {
        let exact: f64 = (2..=300).map(|i| (i as f64).ln()).sum();
        assert!((ln_factorial(300) - exact).abs() < 1e-9);
    }
}
