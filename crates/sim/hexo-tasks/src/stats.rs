//! Success-rate statistics for evaluation tables.

/// Wilson score interval of `successes` out of `trials` at z = 1.96 (95 %); `(0, 1)` for no
/// trials. Unlike the normal approximation it stays inside [0, 1] and is honest at 0 % and 100 %.
#[must_use]
pub fn wilson95(successes: u32, trials: u32) -> (f64, f64) {
    if trials == 0 {
        return (0.0, 1.0);
    }
    let z = 1.959_963_984_540_054_f64;
    let n = f64::from(trials);
    let p = f64::from(successes) / n;
    let z2 = z * z;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = z / (1.0 + z2 / n) * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_published_values() {
        // 0/10: [0, 0.2775]; 10/10: [0.7225, 1]; 190/200: [0.9103, 0.9727] (standard tables).
        let (lo, hi) = wilson95(0, 10);
        assert!(lo.abs() < 1e-12 && (hi - 0.2775).abs() < 1e-4, "{lo} {hi}");
        let (lo, hi) = wilson95(10, 10);
        assert!((lo - 0.7225).abs() < 1e-4 && (hi - 1.0).abs() < 1e-12);
        let (lo, hi) = wilson95(190, 200);
        assert!(
            (lo - 0.9103).abs() < 1e-3 && (hi - 0.9727).abs() < 1e-3,
            "{lo} {hi}"
        );
        assert_eq!(wilson95(0, 0), (0.0, 1.0));
    }
}
