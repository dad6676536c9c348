//! The statistics of a batch: a success rate's interval and percentiles of small samples.

/// z of a two-sided 95 % interval.
pub const Z_95: f64 = 1.959_964;

/// The Wilson score interval of `k` successes in `n` trials: unlike the normal approximation it
/// stays inside [0, 1] and is not degenerate at 0/n and n/n, which a good batch often is.
/// `n = 0` says nothing: [0, 1].
pub fn wilson(k: u64, n: u64, z: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let z2 = z * z;
    let denom = 1.0 + z2 / n;
    let center = (p + z2 / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / denom;
    // At 0/n and n/n the bound is exactly 0 or 1; rounding would leave 1e-16 of it.
    let lo = if k == 0.0 {
        0.0
    } else {
        (center - half).max(0.0)
    };
    let hi = if k == n {
        1.0
    } else {
        (center + half).min(1.0)
    };
    (lo, hi)
}

/// The nearest-rank percentile of `sorted` (ascending): the smallest value with at least `p` %
/// of the values at or below it. It is always one of the values (a capture time that happened),
/// and needs no interpolation rule. `None` for no values.
pub fn percentile(sorted: &[f64], p: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let rank = ((p / 100.0) * sorted.len() as f64).ceil() as usize;
    Some(sorted[rank.clamp(1, sorted.len()) - 1])
}
#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: (f64, f64), b: (f64, f64)) -> bool {
        (a.0 - b.0).abs() < 5e-5 && (a.1 - b.1).abs() < 5e-5
    }

    #[test]
    fn wilson_known_values() {
        assert!(
            close(wilson(8, 10, Z_95), (0.4902, 0.9433)),
            "{:?}",
            wilson(8, 10, Z_95)
        );
        assert!(
            close(wilson(0, 10, Z_95), (0.0, 0.2775)),
            "{:?}",
            wilson(0, 10, Z_95)
        );
        assert!(
            close(wilson(10, 10, Z_95), (0.7225, 1.0)),
            "{:?}",
            wilson(10, 10, Z_95)
        );
        assert!(
            close(wilson(97, 100, Z_95), (0.9155, 0.9897)),
            "{:?}",
            wilson(97, 100, Z_95)
        );
        assert_eq!(wilson(0, 0, Z_95), (0.0, 1.0));
    }

    #[test]
    fn nearest_rank_percentiles() {
        let v: Vec<f64> = (1..=10).map(f64::from).collect();
        assert_eq!(percentile(&v, 50.0), Some(5.0));
        assert_eq!(percentile(&v, 90.0), Some(9.0));
        assert_eq!(percentile(&v, 100.0), Some(10.0));
        assert_eq!(percentile(&v, 0.0), Some(1.0));
        assert_eq!(percentile(&[3.5], 90.0), Some(3.5));
        assert_eq!(percentile(&[], 50.0), None);
        assert_eq!(percentile(&[1.0, 2.0, 3.0], 50.0), Some(2.0));
    }
}
