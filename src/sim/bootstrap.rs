//! Bias-corrected and accelerated (BCa) bootstrap confidence intervals over simulation
//! members.
//!
//! The members of a set are independent draws of the hardware, so the mean error over
//! them is a sample mean whose uncertainty the bootstrap estimates without assuming a
//! distribution: resample the members with replacement `RESAMPLES` times and recompute
//! the statistic. The errors are skewed (a norm, with heavy tails for the camera sets).
//! The plain percentile interval (the 2.5 % and 97.5 % quantiles of the recomputed values)
//! does not correct for that: its tails miss unevenly, by O(1/√n). BCa (Efron 1987) moves
//! the two quantiles by a bias correction `z₀` (how far the resamples' median is from the
//! estimate) and an acceleration `a` (the skew of the jackknife's leave-one-out
//! statistics), which makes each tail right to O(1/n):
//!
//! `α₁,₂ = Φ(z₀ + (z₀ + z_{α})/(1 − a·(z₀ + z_{α})))` for `z_{α} = ∓1.96`.
//!
//! **Assumption**: the statistic is smooth in the members (a mean or a ratio of means).
//! BCa moves the interval toward the long tail; it does not widen it. On exponential
//! errors (tested below, 1,000 samples each) it misses 7.7 % above and 3.3 % below at
//! n = 20 where the percentile misses 9.4 % and 1.6 %, and 3.7 % / 3.1 % at n = 100
//! against 4.4 % / 2.2 %; both cover 89 % at n = 20 and 93 % at n = 100. So at 20
//! members a skewed set's interval is short by about 6 %, whichever is used. A reduction `mean(before) / mean(after)` is resampled in
//! pairs (one member gives both), so the correlation between the two is kept.

use rand::Rng;

/// Bootstrap resamples. With 2,000 the Monte Carlo error of a 2.5 % quantile is about
/// `√(0.025·0.975/2000)/φ(1.96) ≈ 0.06` standard errors of the statistic: small against
/// the interval's half-width of 1.96.
pub const RESAMPLES: usize = 2000;

/// The `p` quantile of sorted `values` (type 7: linear between order statistics).
fn quantile(values: &[f64], p: f64) -> f64 {
    let h = p.clamp(0.0, 1.0) * (values.len() - 1) as f64;
    let lo = h.floor() as usize;
    let hi = h.ceil() as usize;
    values[lo] + (h - lo as f64) * (values[hi] - values[lo])
}

/// 95 % BCa interval of `statistic` over resamples of `0..n`: `statistic` receives the
/// drawn indices. `None` when `n` is 0 or a statistic is not finite.
fn interval<R: Rng>(
    n: usize,
    rng: &mut R,
    mut statistic: impl FnMut(&[usize]) -> f64,
) -> Option<[f64; 2]> {
    if n == 0 {
        return None;
    }
    let all: Vec<usize> = (0..n).collect();
    let estimate = statistic(&all);
    if !estimate.is_finite() {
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
    stats.sort_by(f64::total_cmp);
    // Bias correction: the share of resamples below the estimate (ties count half),
    // kept within half a resample of 0 and 1 so that z₀ stays finite.
    let below = stats.iter().filter(|&&s| s < estimate).count() as f64
        + 0.5 * stats.iter().filter(|&&s| s == estimate).count() as f64;
    let b = RESAMPLES as f64;
    let z0 = probit((below / b).clamp(0.5 / b, 1.0 - 0.5 / b));
    // Acceleration from the jackknife: a = Σd³ / (6·(Σd²)^{3/2}), d = mean − θ₍ᵢ₎.
    let mut acceleration = 0.0;
    if n > 1 {
        let mut rest = Vec::with_capacity(n - 1);
        let mut leave: Vec<f64> = Vec::with_capacity(n);
        for i in 0..n {
            rest.clear();
            rest.extend((0..n).filter(|&k| k != i));
            let s = statistic(&rest);
            if !s.is_finite() {
                return None;
            }
            leave.push(s);
        }
        let mean = leave.iter().sum::<f64>() / n as f64;
        let (d2, d3) = leave.iter().fold((0.0, 0.0), |(a2, a3), &x| {
            let d = mean - x;
            (a2 + d * d, a3 + d * d * d)
        });
        if d2 > 0.0 {
            acceleration = d3 / (6.0 * d2.powf(1.5));
        }
    }
    let adjusted = |z: f64| {
        let w = z0 + z;
        let denominator = 1.0 - acceleration * w;
        // A denominator ≤ 0 (an acceleration beyond any smooth statistic's) would fold
        // the tail over; the percentile's own level is then the honest fallback.
        if denominator > 0.0 {
            phi(z0 + w / denominator)
        } else {
            phi(z)
        }
    };
    let (lo, hi) = (adjusted(-Z_975), adjusted(Z_975));
    let out = [quantile(&stats, lo), quantile(&stats, hi)];
    out.iter().all(|x| x.is_finite()).then_some(out)
}

/// The 97.5 % point of the standard normal.
const Z_975: f64 = 1.959_963_984_540_054;

fn phi(z: f64) -> f64 {
    use statrs::distribution::{ContinuousCDF, Normal};
    Normal::standard().cdf(z)
}

fn probit(p: f64) -> f64 {
    use statrs::distribution::{ContinuousCDF, Normal};
    Normal::standard().inverse_cdf(p)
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
        // A bootstrap interval of a normal mean at n = 100 covers about 94.5 % (it is
        // slightly narrow: it uses the plug-in sd, a factor √((n−1)/n); BCa's z₀ and a are
        // then near 0 and it is the percentile interval). Over 400 trials
        // the count's sd is √(0.95·0.05/400) ≈ 1.1 %; ±3.5 sd about 94.5 % is
        // [0.907, 0.983].
        assert!((0.907..=0.983).contains(&coverage), "coverage {coverage}");
    }

    #[test]
    fn on_skewed_errors_bca_tracks_the_exact_interval_better_than_the_percentile() {
        // Exponential errors: the exact 95 % interval of the mean θ is known, 2n·x̄/θ ~
        // χ²(2n), so [2n·x̄/χ²₀.₉₇₅, 2n·x̄/χ²₀.₀₂₅]. Its long side is the upper one, which
        // the percentile interval (quantiles of the resampled means, computed here
        // independently) places too low: its error there is O(1/√n), BCa's O(1/n).
        // Over 1,000 samples at n = 20 and at n = 100, on the same samples:
        // * BCa's upper endpoint is nearer the exact one on average than the percentile's;
        // * BCa misses above less often than the percentile, and its two tails' misses
        //   are nearer each other's (an equal-tailed interval misses 2.5 % on each side);
        //   the total coverage is about the percentile's: BCa moves the interval, it does
        //   not widen it;
        // * at n = 100 BCa covers 95 % within [0.919, 0.971]: its O(1/n) error (1 %)
        //   below, and 3 binomial SE of 1,000 trials (2.1 %) either side. At n = 20 no
        //   band is claimed: every bootstrap interval of a skewed mean is short there (the
        //   sample's sd is low exactly when its mean is), and the figure is reported.
        use statrs::distribution::{ChiSquared, ContinuousCDF};
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        let exp = rand_distr::Exp::new(1.0).expect("rate");
        for n in [20usize, 100] {
            let chi = ChiSquared::new(2.0 * n as f64).expect("dof");
            let q_lo = chi.inverse_cdf(0.025);
            let trials = 1000;
            let (mut covered, mut pct_covered) = (0, 0);
            let (mut bca_above, mut pct_above) = (0, 0);
            let (mut bca_below, mut pct_below) = (0, 0);
            let (mut bca_gap, mut pct_gap) = (0.0, 0.0);
            for _ in 0..trials {
                let v: Vec<f64> = (0..n).map(|_| exp.sample(&mut rng)).collect();
                let mean = v.iter().sum::<f64>() / n as f64;
                let exact_hi = 2.0 * n as f64 * mean / q_lo;
                let [lo, hi] = mean_interval(&v, &mut rng).expect("interval");
                let mut means: Vec<f64> = (0..RESAMPLES)
                    .map(|_| (0..n).map(|_| v[rng.random_range(0..n)]).sum::<f64>() / n as f64)
                    .collect();
                means.sort_by(f64::total_cmp);
                let (pct_lo, pct_hi) = (quantile(&means, 0.025), quantile(&means, 0.975));
                covered += usize::from(lo <= 1.0 && 1.0 <= hi);
                pct_covered += usize::from(pct_lo <= 1.0 && 1.0 <= pct_hi);
                bca_above += usize::from(hi < 1.0);
                pct_above += usize::from(pct_hi < 1.0);
                bca_below += usize::from(lo > 1.0);
                pct_below += usize::from(pct_lo > 1.0);
                bca_gap += (hi / exact_hi - 1.0).abs();
                pct_gap += (pct_hi / exact_hi - 1.0).abs();
            }
            let coverage = covered as f64 / trials as f64;
            eprintln!(
                "n {n}: coverage BCa {coverage}, percentile {}; misses above/below: BCa {bca_above}/{bca_below}, percentile {pct_above}/{pct_below}; mean |upper/exact − 1|: BCa {:.4}, percentile {:.4}",
                pct_covered as f64 / trials as f64,
                bca_gap / trials as f64,
                pct_gap / trials as f64
            );
            assert!(bca_gap < pct_gap, "n {n}: {bca_gap} against {pct_gap}");
            assert!(
                bca_above < pct_above,
                "n {n}: {bca_above} against {pct_above}"
            );
            assert!(
                bca_above.abs_diff(bca_below) < pct_above.abs_diff(pct_below),
                "n {n}: tails {bca_above}/{bca_below} against {pct_above}/{pct_below}"
            );
            if n == 100 {
                assert!((0.919..=0.971).contains(&coverage), "coverage {coverage}");
            }
        }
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
