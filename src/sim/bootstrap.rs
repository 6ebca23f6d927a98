//! Percentile-bootstrap confidence intervals over simulation members.
//!
//! The members of a set are independent draws of the hardware, so the mean error over
//! them is a sample mean whose uncertainty the bootstrap estimates without assuming a
//! distribution: resample the members with replacement `RESAMPLES` times, recompute the
//! statistic, and take the 2.5 % and 97.5 % quantiles of the recomputed values. The
//! errors are skewed (a norm, with heavy tails for the camera sets), which is why a
//! percentile interval is used rather than mean ± 1.96·sd/√n. A reduction `mean(before) /
//! mean(after)` is resampled in pairs (one member gives both), so the correlation between
//! the two is kept.

use rand::Rng;

/// Bootstrap resamples. With 2,000 the Monte Carlo error of a 2.5 % quantile is about
/// `√(0.025·0.975/2000)/φ(1.96) ≈ 0.06` standard errors of the statistic: small against
/// the interval's half-width of 1.96.
pub const RESAMPLES: usize = 2000;

/// The `[2.5 %, 97.5 %]` quantiles of `values` (sorted in place); `None` when empty.
fn central_95(values: &mut [f64]) -> Option<[f64; 2]> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let at = |p: f64| {
        // Linear interpolation between order statistics (type 7 quantiles).
        let h = p * (values.len() - 1) as f64;
        let lo = h.floor() as usize;
        let hi = h.ceil() as usize;
        values[lo] + (h - lo as f64) * (values[hi] - values[lo])
    };
    Some([at(0.025), at(0.975)])
}

/// 95 % percentile-bootstrap interval of `statistic` over resamples of `0..n`:
/// `statistic` receives the drawn indices. `None` when `n` is 0 or a statistic is not
/// finite.
fn interval<R: Rng>(
    n: usize,
    rng: &mut R,
    mut statistic: impl FnMut(&[usize]) -> f64,
) -> Option<[f64; 2]> {
    if n == 0 {
        return None;
    }
    let mut draws = vec![0usize; n];
    let mut stats = Vec::with_capacity(RESAMPLES);
    for _ in 0..RESAMPLES {
        for d in &mut draws {
            *d = rng.random_range(0..n);
        }
        let s = statistic(&draws);
        if !s.is_finite() {
            return None;
        }
        stats.push(s);
    }
    central_95(&mut stats)
}

/// 95 % interval of the mean of `values`.
pub fn mean_interval<R: Rng>(values: &[f64], rng: &mut R) -> Option<[f64; 2]> {
    interval(values.len(), rng, |idx| {
        idx.iter().map(|&i| values[i]).sum::<f64>() / idx.len() as f64
    })
}

/// 95 % interval of `mean(numerator) / mean(denominator)` over paired values.
/// `None` when the lengths differ, there are none, or a resample's denominator is zero.
pub fn ratio_interval<R: Rng>(
    numerator: &[f64],
    denominator: &[f64],
    rng: &mut R,
) -> Option<[f64; 2]> {
    if numerator.len() != denominator.len() {
        return None;
    }
    interval(numerator.len(), rng, |idx| {
        let num: f64 = idx.iter().map(|&i| numerator[i]).sum();
        let den: f64 = idx.iter().map(|&i| denominator[i]).sum();
        num / den
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    #[test]
    fn the_interval_covers_the_true_mean_about_95_percent_of_the_time() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let normal = Normal::new(3.0, 2.0).expect("valid");
        let trials = 400;
        let mut covered = 0;
        for _ in 0..trials {
            let v: Vec<f64> = (0..100).map(|_| normal.sample(&mut rng)).collect();
            let [lo, hi] = mean_interval(&v, &mut rng).expect("interval");
            if lo <= 3.0 && 3.0 <= hi {
                covered += 1;
            }
        }
        let coverage = covered as f64 / trials as f64;
        // A percentile bootstrap of a normal mean at n = 100 covers about 94.5 % (it is
        // slightly narrow: it uses the plug-in sd, a factor √((n−1)/n)). Over 400 trials
        // the count's sd is √(0.95·0.05/400) ≈ 1.1 %; ±3.5 sd about 94.5 % is
        // [0.907, 0.983].
        assert!((0.907..=0.983).contains(&coverage), "coverage {coverage}");
    }

    #[test]
    fn for_a_large_sample_the_half_width_is_1_96_standard_errors() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let normal = Normal::new(0.0, 1.0).expect("valid");
        let v: Vec<f64> = (0..400).map(|_| normal.sample(&mut rng)).collect();
        let mean = v.iter().sum::<f64>() / 400.0;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 399.0).sqrt();
        let [lo, hi] = mean_interval(&v, &mut rng).expect("interval");
        let expected = 1.96 * sd / 20.0;
        // The quantiles' Monte Carlo error is about 0.06 standard errors each (see
        // RESAMPLES), about 3 % of the half-width; 10 % is over 3 of those.
        assert!(((hi - lo) / 2.0 / expected - 1.0).abs() < 0.10, "{lo} {hi}");
        assert!(lo < mean && mean < hi);
    }

    #[test]
    fn a_ratio_of_identical_pairs_has_no_width_and_empty_input_none() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let a = [1.0, 2.0, 4.0, 8.0];
        let b = [0.5, 1.0, 2.0, 4.0];
        let [lo, hi] = ratio_interval(&a, &b, &mut rng).expect("interval");
        assert!((lo - 2.0).abs() < 1e-15 && (hi - 2.0).abs() < 1e-15);
        assert_eq!(mean_interval(&[], &mut rng), None);
        assert_eq!(ratio_interval(&a, &b[..3], &mut rng), None);
        assert_eq!(ratio_interval(&[1.0], &[0.0], &mut rng), None);
    }
}
