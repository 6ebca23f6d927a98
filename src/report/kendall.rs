//! Kendall's S of n points without ties, exactly where the sols are few, and the
//! Benjamini–Hochberg step-up over many tests.
//!
//! Under "no trend" every order of the n values is equally likely, so the number Q of
//! discordant pairs (the inversions of a random permutation) has the Mahonian
//! distribution: the count of permutations of n with k inversions obeys
//! `c(n, k) = Σ_{j=0}^{min(k, n−1)} c(n−1, k−j)` (the n-th value is placed with j of the
//! others after it). `S = N − 2Q` with `N = n(n−1)/2`. Up to [`EXACT_MAX_N`] points the
//! distribution is tabulated exactly (as probabilities, so nothing overflows); above, the
//! normal approximation with its variance `n(n−1)(2n+5)/18` and a continuity correction
//! of 1 (S moves in steps of 2) is within a few parts in a thousand of it.

use std::sync::OnceLock;

/// Largest n whose null distribution is tabulated exactly (4,950 pairs; the table holds
/// about 170,000 numbers, 1.3 MB, built once in about a millisecond). Beyond it the normal
/// approximation is conservative, and its relative error in the tail (9 % at p = 0.001
/// here) halves each time n doubles.
pub const EXACT_MAX_N: usize = 100;

/// `cdf[n][k] = P(Q ≤ k)` for n points, n ≤ [`EXACT_MAX_N`].
fn tables() -> &'static [Vec<f64>] {
    static TABLES: OnceLock<Vec<Vec<f64>>> = OnceLock::new();
    TABLES.get_or_init(|| {
        let mut out = vec![vec![1.0], vec![1.0]];
        // Probabilities of Q = k for the current n.
        let mut p = vec![1.0f64];
        for n in 2..=EXACT_MAX_N {
            let pairs = n * (n - 1) / 2;
            let mut next = vec![0.0f64; pairs + 1];
            // next[k] = (1/n) Σ_{j=0}^{n−1} p[k−j]: a sliding window over p.
            let mut window = 0.0;
            for (k, slot) in next.iter_mut().enumerate() {
                if k < p.len() {
                    window += p[k];
                }
                if k >= n && k - n < p.len() {
                    window -= p[k - n];
                }
                *slot = window / n as f64;
            }
            p = next;
            let mut acc = 0.0;
            let cdf: Vec<f64> = p
                .iter()
                .map(|v| {
                    acc += v;
                    acc.min(1.0)
                })
                .collect();
            out.push(cdf);
        }
        out
    })
}

/// `P(Q ≤ k)` for n points under no trend.
pub fn cdf(n: usize, k: i64) -> f64 {
    let pairs = (n * n.saturating_sub(1) / 2) as i64;
    if k < 0 {
        return 0.0;
    }
    if k >= pairs {
        return 1.0;
    }
    if n <= EXACT_MAX_N {
        return tables()[n][k as usize];
    }
    normal_cdf(n, k)
}

/// The normal approximation of `P(Q ≤ k)`: Q = (N − S)/2, so Q ≤ k is S ≥ N − 2k, with
/// the continuity correction of S's steps of 2.
fn normal_cdf(n: usize, k: i64) -> f64 {
    let pairs = (n * n.saturating_sub(1) / 2) as i64;
    let s = pairs - 2 * k;
    upper_normal((s as f64 - 1.0) / sd_s(n))
}

/// Standard deviation of S for n points without ties.
fn sd_s(n: usize) -> f64 {
    let nf = n as f64;
    (nf * (nf - 1.0) * (2.0 * nf + 5.0) / 18.0).sqrt()
}

/// `P(Z ≥ z)` of a standard normal.
fn upper_normal(z: f64) -> f64 {
    0.5 * statrs::function::erf::erfc(z / std::f64::consts::SQRT_2)
}

/// Two-sided p-value of Kendall's test of no trend: `P(|S| ≥ |s|)` for n points. Ties
/// (an odd `N − s`) are rounded to the conservative side.
pub fn p_value(n: usize, s: i64) -> f64 {
    let pairs = (n * n.saturating_sub(1) / 2) as i64;
    let s = s.abs();
    if n < 2 || s == 0 {
        return 1.0;
    }
    // |S| ≥ s is Q ≤ (N − s)/2 or, by symmetry, as likely, Q ≥ (N + s)/2.
    let k = (pairs - s).div_euclid(2);
    (2.0 * cdf(n, k)).min(1.0)
}

/// The rank `m` of Sen's two-sided interval `[b_(m), b_(N+1−m)]` (pairwise slopes in
/// ascending order) with coverage at least `1 − alpha`: the largest m ≥ 1 with
/// `P(Q ≤ m − 1) ≤ alpha/2`, since at the true slope the slopes below it are the
/// discordant pairs of the noise. `None` when even the widest interval of two finite
/// slopes, `[b_(1), b_(N)]`, covers less (n ≤ 4 at 95 %: `P(Q = 0) = 1/n!` is 1/24).
pub fn interval_rank(n: usize, alpha: f64) -> Option<u64> {
    let pairs = (n * n.saturating_sub(1) / 2) as i64;
    if pairs < 2 || !(alpha > 0.0 && alpha < 1.0) {
        return None;
    }
    // cdf is nondecreasing: bisect for the largest m − 1 with cdf ≤ alpha/2.
    let ok = |m: i64| cdf(n, m - 1) <= alpha / 2.0;
    if !ok(1) {
        return None;
    }
    let (mut lo, mut hi) = (1i64, pairs / 2 + 1);
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if ok(mid) { lo = mid } else { hi = mid }
    }
    Some(lo as u64)
}

/// The Benjamini–Hochberg step-up at false-discovery rate `q`: the tests whose p-value is
/// at most `q·k/m`, where k is the largest rank with `p_(k) ≤ q·k/m` and m the number of
/// tests. Under independent (or positively dependent) tests the expected share of false
/// discoveries among the discoveries is at most `q·m₀/m`; when no test has an effect, the
/// chance of any discovery at all is at most q.
pub fn benjamini_hochberg(p: &[f64], q: f64) -> Vec<bool> {
    let m = p.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let mut cut = None;
    for (rank, &i) in order.iter().enumerate() {
        if p[i] <= q * (rank + 1) as f64 / m as f64 {
            cut = Some(rank);
        }
    }
    let mut out = vec![false; m];
    if let Some(cut) = cut {
        for &i in &order[..=cut] {
            out[i] = true;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Inversion counts of every permutation of n, by brute force.
    fn brute(n: usize) -> Vec<u64> {
        let mut counts = vec![0u64; n * (n - 1) / 2 + 1];
        let mut perm: Vec<usize> = (0..n).collect();
        // Heap's algorithm.
        let mut c = vec![0usize; n];
        let inv = |p: &[usize]| {
            let mut k = 0;
            for i in 0..p.len() {
                for j in i + 1..p.len() {
                    if p[i] > p[j] {
                        k += 1;
                    }
                }
            }
            k
        };
        counts[inv(&perm)] += 1;
        let mut i = 0;
        while i < n {
            if c[i] < i {
                if i % 2 == 0 {
                    perm.swap(0, i);
                } else {
                    perm.swap(c[i], i);
                }
                counts[inv(&perm)] += 1;
                c[i] += 1;
                i = 0;
            } else {
                c[i] = 0;
                i += 1;
            }
        }
        counts
    }

    #[test]
    fn the_exact_table_counts_the_inversions_of_every_permutation() {
        // The Mahonian numbers of n = 4 (OEIS A008302): 1 3 5 6 5 3 1.
        assert_eq!(brute(4), vec![1, 3, 5, 6, 5, 3, 1]);
        for n in 2..=7usize {
            let counts = brute(n);
            let total: u64 = counts.iter().sum();
            let mut acc = 0u64;
            for (k, c) in counts.iter().enumerate() {
                acc += c;
                let want = acc as f64 / total as f64;
                assert!((cdf(n, k as i64) - want).abs() < 1e-12, "n {n} k {k}");
            }
        }
    }

    #[test]
    fn the_normal_tail_is_conservative_and_closes_on_the_exact_one_like_one_over_n() {
        // S's excess kurtosis is negative (its tails are lighter than the normal's), so the
        // continuity-corrected normal p-value is at least the exact one in the tail; and
        // its relative error is of order 1/n (the Edgeworth term), so doubling n from 50
        // to the table's edge must at least nearly halve it (0.6 leaves room for the next
        // order). A wrong variance or a missing correction breaks one or the other.
        let ratio = |n: usize, z: f64| {
            let pairs = (n * (n - 1) / 2) as i64;
            let k = (pairs - (z * sd_s(n)) as i64).div_euclid(2);
            normal_cdf(n, k) / cdf(n, k)
        };
        for z in [1.96, 2.5, 3.0, 3.3] {
            let (half, edge) = (ratio(EXACT_MAX_N / 2, z), ratio(EXACT_MAX_N, z));
            assert!(half >= 1.0 && edge >= 1.0, "z {z}: {half} {edge}");
            assert!(
                edge - 1.0 <= 0.6 * (half - 1.0) + 1e-3,
                "z {z}: {half} {edge}"
            );
        }
    }

    #[test]
    fn sens_rank_has_its_coverage_and_none_exists_below_five_points() {
        assert_eq!(interval_rank(3, 0.05), None);
        assert_eq!(interval_rank(4, 0.05), None);
        // n = 5: P(Q = 0) = 1/120 ≤ 0.025 < P(Q ≤ 1) = 5/120, so m = 1, covering 118/120.
        assert_eq!(interval_rank(5, 0.05), Some(1));
        for n in 5..=60usize {
            let m = interval_rank(n, 0.05).expect("rank") as i64;
            let coverage = 1.0 - 2.0 * cdf(n, m - 1);
            assert!(coverage >= 0.95, "n {n}: {coverage}");
            // One rank further in would cover less than 95 %.
            assert!(
                1.0 - 2.0 * cdf(n, m) < 0.95,
                "n {n}: m {m} is not the largest"
            );
        }
    }

    #[test]
    fn benjamini_hochberg_matches_a_worked_example() {
        // m = 10, q = 0.05: thresholds 0.005, 0.010, 0.015, …; the third smallest (0.014)
        // is the largest p under its threshold, so the three smallest are discoveries,
        // the second (0.013, over its own 0.010) included: the step goes up, not down.
        let p = [0.2, 0.014, 0.9, 0.001, 0.04, 0.013, 0.5, 0.6, 0.7, 0.05];
        let d = benjamini_hochberg(&p, 0.05);
        let found: Vec<usize> = (0..10).filter(|&i| d[i]).collect();
        assert_eq!(found, vec![1, 3, 5]);
        assert!(benjamini_hochberg(&[0.5, 0.06], 0.05).iter().all(|d| !d));
        assert!(benjamini_hochberg(&[], 0.05).is_empty());
    }
}
