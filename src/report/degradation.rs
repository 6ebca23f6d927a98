//! Arm and camera degradation seen in the stored correction vectors.
//!
//! The EPEC paper notes that the stored vectors also observe the hardware: a field that
//! grows or shifts over the sols means a joint, a camera or the arm's mount has changed.
//! For the whole workspace and for each cell this module gives the per-sol medians of the
//! correction's magnitude and components, a robust trend (Theil–Sen with Sen's rank
//! confidence interval), the sol where a change began (a step or a change of slope, the
//! best split tested against a straight line), and alerts against thresholds.
//!
//! Per-sol medians are the unit of the statistics: every sol weighs the same however many
//! vectors it holds, and the medians make one bad vector harmless. The Theil–Sen slope of
//! n points is the median of the n(n−1)/2 pairwise slopes; it is found without listing them
//! by bisection on the slope, counting the pairs below a candidate as the inversions of
//! `y − b·x` (a merge sort, O(n log n) per step), so a mission's 5,000 sols cost
//! milliseconds.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, FisherSnedecor};
use utoipa::ToSchema;

/// One stored correction vector, as the report reads it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Correction id.
    pub id: i64,
    /// Sol of its observation.
    pub sol: i64,
    /// Anchor (the vision position), metres.
    pub location_m: [f64; 3],
    /// `p_kin − p_vis`, metres.
    pub correction_m: [f64; 3],
}

/// Thresholds and options of a report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Edge of a workspace cell, metres.
    pub cell_m: f64,
    /// Alert when the recent median magnitude exceeds this, millimetres.
    pub level_threshold_mm: f64,
    /// Alert when a significant trend is steeper than this, mm per 100 sols.
    pub trend_threshold_mm_per_100_sols: f64,
    /// Alert when a detected change shifts the magnitude by at least this, millimetres.
    pub shift_threshold_mm: f64,
    /// The recent level is the median magnitude over this many last sols.
    pub recent_sols: i64,
    /// False-alarm rate of the change test: Bonferroni over a series' split sols, then the
    /// false-discovery rate (Benjamini–Hochberg) over every series of the report.
    pub change_alpha: f64,
    /// Include every vector, not only the per-sol medians.
    pub include_series: bool,
}

/// The store's workspace cell, metres.
pub const DEFAULT_CELL_M: f64 = 0.05;

/// Default level threshold, mm: about twice the largest correction of the EPEC paper's
/// Opportunity vectors (11.9 mm, Table 3's third attempt); a field grown to that has
/// changed.
pub const DEFAULT_LEVEL_THRESHOLD_MM: f64 = 20.0;

/// Default trend threshold, mm per 100 sols: at that rate a typical 7 mm field doubles in
/// a year of operations (about 350 sols).
pub const DEFAULT_TREND_THRESHOLD_MM_PER_100_SOLS: f64 = 2.0;

/// Default shift threshold, mm: MER's 1 mm placement tolerance; a shift of that size alone
/// would use up the whole tolerance of a placement that reuses an older vector.
pub const DEFAULT_SHIFT_THRESHOLD_MM: f64 = 1.0;

/// Default recent window, sols (about a month of operations).
pub const DEFAULT_RECENT_SOLS: i64 = 30;

/// Default family-wise false-alarm probability of the change test.
pub const DEFAULT_CHANGE_ALPHA: f64 = 0.01;

/// Confidence of Sen's interval.
pub const TREND_CONFIDENCE: f64 = 0.95;

/// False-discovery rate of the trend alerts over the whole report (the workspace and
/// every cell, the magnitude and each component).
pub const TREND_FDR: f64 = 0.05;

/// Fewest sols for a slope (Sen's interval needs 5: see [`SenFit::ci`]).
pub const MIN_TREND_SOLS: usize = 3;

/// Fewest sols on each side of a split (and so fewest sols, doubled, for the change test).
pub const MIN_SEGMENT_SOLS: usize = 4;

impl Default for Settings {
    fn default() -> Self {
        Settings {
            cell_m: DEFAULT_CELL_M,
            level_threshold_mm: DEFAULT_LEVEL_THRESHOLD_MM,
            trend_threshold_mm_per_100_sols: DEFAULT_TREND_THRESHOLD_MM_PER_100_SOLS,
            shift_threshold_mm: DEFAULT_SHIFT_THRESHOLD_MM,
            recent_sols: DEFAULT_RECENT_SOLS,
            change_alpha: DEFAULT_CHANGE_ALPHA,
            include_series: false,
        }
    }
}

/// The medians of one sol.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SolMedian {
    /// Sol.
    pub sol: i64,
    /// Vectors that sol.
    pub vectors: usize,
    /// Median correction magnitude, millimetres.
    pub magnitude_mm: f64,
    /// Median of each component (x, y, z in the rover frame), millimetres.
    #[schema(min_items = 3, max_items = 3)]
    pub components_mm: [f64; 3],
}

/// One vector in a series.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SeriesPoint {
    /// Correction id.
    pub correction_id: i64,
    /// Sol.
    pub sol: i64,
    /// Magnitude, millimetres.
    pub magnitude_mm: f64,
    /// Components, millimetres.
    #[schema(min_items = 3, max_items = 3)]
    pub components_mm: [f64; 3],
}

/// A robust trend of per-sol medians.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Trend {
    /// Theil–Sen slope, mm per 100 sols (null with fewer than 3 sols).
    pub slope_mm_per_100_sols: Option<f64>,
    /// Sen's 95 % confidence interval of the slope `[low, high]`, mm per 100 sols, from
    /// the exact distribution of Kendall's S up to 100 sols (null with fewer than 5 sols:
    /// no interval between two pairwise slopes covers 95 % then).
    #[schema(min_items = 2, max_items = 2)]
    pub ci_mm_per_100_sols: Option<[f64; 2]>,
    /// The line's value at the first sol, mm (median of `y − slope·sol`, then moved there).
    pub intercept_mm: Option<f64>,
    /// Two-sided p-value of Kendall's test of no trend (exact up to 100 sols; null with
    /// fewer than 3 sols).
    pub p_value: Option<f64>,
    /// Whether the interval excludes zero (this trend alone, at 95 %).
    pub significant: bool,
    /// Whether the trend is one of the report's discoveries: its p-value passes the
    /// Benjamini–Hochberg step-up over every trend of the report at the report's
    /// `multiple_testing.trend_fdr`. Trend alerts need it.
    pub discovery: bool,
    /// Vectors behind it.
    pub vectors: usize,
    /// Sols behind it (the number of medians).
    pub sols: usize,
}

/// The change found in a series of per-sol medians (the magnitude, or a component), if any.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Change {
    /// First sol of the change (null: none detected).
    pub sol: Option<i64>,
    /// `step` (the level jumps) or `slope` (the trend bends), null without a change.
    pub kind: Option<String>,
    /// Size of the shift, mm: the step, or the bend's rise by the last sol.
    pub shift_mm: Option<f64>,
    /// Slope after the change, mm per 100 sols.
    pub slope_after_mm_per_100_sols: Option<f64>,
    /// The best split's p-value against a straight line, multiplied by the number of
    /// splits tried (Bonferroni; 1 at most). Null when too few sols were there to test.
    /// A change is detected when this p-value passes the Benjamini–Hochberg step-up over
    /// every change test of the report at `multiple_testing.change_fdr`.
    pub p_value: Option<f64>,
    /// Splits tried.
    pub candidates: usize,
}

/// An alert for operators.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Alert {
    /// `level`, `trend` or `change`.
    pub kind: String,
    /// Cell key, or null for the workspace overall.
    pub cell: Option<i64>,
    /// `x`, `y` or `z` when the alert is on one component of the correction (a field
    /// that turns without growing), null when it is on the magnitude.
    pub component: Option<String>,
    /// The sol it refers to (the last sol for a level or trend, the change's first sol).
    pub sol: i64,
    /// The value that crossed, in `unit`.
    pub value: f64,
    /// The threshold, in `unit`.
    pub threshold: f64,
    /// `mm` or `mm_per_100_sols`.
    pub unit: String,
    /// A sentence with the numbers.
    pub message: String,
}

/// The statistics of one group of vectors (a cell or the whole workspace).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Group {
    /// Vectors.
    pub vectors: usize,
    /// First and last sol (null without vectors).
    #[schema(min_items = 2, max_items = 2)]
    pub sol_range: Option<[i64; 2]>,
    /// Per-sol medians, by sol.
    pub per_sol: Vec<SolMedian>,
    /// Every vector (with `series=true` only).
    pub series: Option<Vec<SeriesPoint>>,
    /// Trend of the median magnitude.
    pub trend: Trend,
    /// Trends of the median components x, y, z.
    #[schema(min_items = 3, max_items = 3)]
    pub component_trends: Vec<Trend>,
    /// Change in the median magnitude.
    pub change: Change,
    /// Changes in the median components x, y, z.
    #[schema(min_items = 3, max_items = 3)]
    pub component_changes: Vec<Change>,
    /// Median of the per-sol median magnitudes over the last `recent_sols` sols (every
    /// sol weighs the same), mm (null without vectors).
    pub recent_level_mm: Option<f64>,
    /// Alerts.
    pub alerts: Vec<Alert>,
}

/// One workspace cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Cell {
    /// Cell key (the store's 5 cm key when `cell_m` is 0.05).
    pub key: i64,
    /// Centre of the cell, metres.
    #[schema(min_items = 3, max_items = 3)]
    pub centre_m: [f64; 3],
    /// Its statistics.
    #[serde(flatten)]
    pub group: Group,
}

/// How the report's many tests are held to a false-alarm rate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct MultipleTesting {
    /// `benjamini-hochberg`: the step-up over all tests of a kind.
    pub method: String,
    /// False-discovery rate of the trend alerts.
    pub trend_fdr: f64,
    /// Trend tests in the family (4 per group with 3 sols or more: the magnitude and
    /// each component; the workspace and every cell).
    pub trend_tests: usize,
    /// False-discovery rate of the change alerts (the `change_alpha` setting).
    pub change_fdr: f64,
    /// Change tests in the family (4 per group with 8 sols or more).
    pub change_tests: usize,
}

/// A degradation report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Report {
    /// How its alerts are held to a false-alarm rate across the cells and components:
    /// with no real trend or change anywhere, the chance of any trend alert is at most
    /// `trend_fdr` and of any change alert at most `change_fdr`.
    pub multiple_testing: MultipleTesting,
    /// The whole workspace.
    pub overall: Group,
    /// Each cell holding vectors, by key.
    pub cells: Vec<Cell>,
}

/// Why a report cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReportError {
    /// A setting out of range.
    #[error("{0}")]
    Setting(String),
    /// A computed number was not finite.
    #[error("the report's {0} came out non-finite")]
    NonFinite(&'static str),
}

/// The cell key of `p` for cells of edge `cell_m`: each axis index `floor(p/cell_m)`
/// offset by 2²⁰ and packed into 21 bits, as the store packs its 5 cm cells.
pub fn cell_key(p: &[f64; 3], cell_m: f64) -> i64 {
    const OFFSET: i64 = 1 << 20;
    const MASK: i64 = (1 << 21) - 1;
    let idx = |v: f64| (((v / cell_m).floor() as i64) + OFFSET).clamp(0, MASK);
    (idx(p[0]) << 42) | (idx(p[1]) << 21) | idx(p[2])
}

/// The centre of the cell `key`, metres.
pub fn cell_centre(key: i64, cell_m: f64) -> [f64; 3] {
    const OFFSET: i64 = 1 << 20;
    const MASK: i64 = (1 << 21) - 1;
    let axis = |shift: u32| (((key >> shift) & MASK) - OFFSET) as f64 * cell_m + cell_m / 2.0;
    [axis(42), axis(21), axis(0)]
}

fn median(v: &mut [f64]) -> f64 {
    let n = v.len();
    v.sort_unstable_by(f64::total_cmp);
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// Length of the runs the merge sorts below start from (sorted by insertion, which is
/// faster than merging for short runs).
const MERGE_RUN: usize = 16;

/// Pairs `i < j` of points sorted by distinct `x` whose slope is at most `b`: slope ≤ b
/// exactly when `y_j − b·x_j ≤ y_i − b·x_i`, so they are the (non-strict) inversions of
/// `z = y − b·x`, counted by a bottom-up merge sort.
fn pairs_at_most(x: &[f64], y: &[f64], b: f64, z: &mut Vec<f64>, tmp: &mut Vec<f64>) -> u64 {
    z.clear();
    z.extend(x.iter().zip(y).map(|(x, y)| y - b * x));
    let n = z.len();
    tmp.clear();
    tmp.resize(n, 0.0);
    let mut count = 0u64;
    // Runs of MERGE_RUN by insertion: inserting v past the earlier elements ≥ v makes one
    // pair with each.
    for start in (0..n).step_by(MERGE_RUN) {
        let end = (start + MERGE_RUN).min(n);
        for j in start + 1..end {
            let v = z[j];
            let mut p = j;
            while p > start && z[p - 1] >= v {
                z[p] = z[p - 1];
                p -= 1;
            }
            count += (j - p) as u64;
            z[p] = v;
        }
    }
    let mut width = MERGE_RUN;
    while width < n {
        let mut lo = 0;
        while lo < n {
            let mid = (lo + width).min(n);
            let hi = (lo + 2 * width).min(n);
            let (mut i, mut j, mut k) = (lo, mid, lo);
            while i < mid && j < hi {
                if z[i] < z[j] {
                    tmp[k] = z[i];
                    i += 1;
                } else {
                    // z[i..mid] are all ≥ z[j]: each makes a pair with it.
                    count += (mid - i) as u64;
                    tmp[k] = z[j];
                    j += 1;
                }
                k += 1;
            }
            tmp[k..k + (mid - i)].copy_from_slice(&z[i..mid]);
            k += mid - i;
            tmp[k..k + (hi - j)].copy_from_slice(&z[j..hi]);
            lo = hi;
        }
        std::mem::swap(z, tmp);
        width *= 2;
    }
    count
}

/// Relative width at which the bisection for a pairwise slope gives up on listing the
/// slopes of its bracket and answers the bracket's end: 1e-10 of the widest slope
/// possible, far below any figure the report prints (mm per 100 sols to 1e-3). It only
/// applies when rounding makes the listed slopes disagree with the counts.
const SLOPE_RELATIVE_TOLERANCE: f64 = 1e-10;

/// The slopes of the pairs (of points sorted by distinct `x`) counted as at most `hi` but
/// not at most `lo` by [`pairs_at_most`]. In the order of `y − lo·x` (ties: larger `x`
/// first, so that a slope equal to `lo` stays out) exactly those pairs are out of order
/// in `y − hi·x`, and a merge sort lists a sequence's out-of-order pairs in
/// O(n log n + their number).
fn slopes_between(x: &[f64], y: &[f64], lo: f64, hi: f64) -> Vec<f64> {
    let n = x.len();
    let z_lo: Vec<f64> = x.iter().zip(y).map(|(x, y)| y - lo * x).collect();
    let z_hi: Vec<f64> = x.iter().zip(y).map(|(x, y)| y - hi * x).collect();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| z_lo[a].total_cmp(&z_lo[b]).then(b.cmp(&a)));
    let mut tmp = vec![0usize; n];
    let mut out = Vec::new();
    let slope = |l: usize, r: usize| {
        let (a, b) = if l < r { (l, r) } else { (r, l) };
        (y[b] - y[a]) / (x[b] - x[a])
    };
    for start in (0..n).step_by(MERGE_RUN) {
        let end = (start + MERGE_RUN).min(n);
        for j in start + 1..end {
            let v = order[j];
            let mut p = j;
            while p > start && z_hi[order[p - 1]] >= z_hi[v] {
                out.push(slope(order[p - 1], v));
                order[p] = order[p - 1];
                p -= 1;
            }
            order[p] = v;
        }
    }
    let mut width = MERGE_RUN;
    while width < n {
        let mut start = 0;
        while start < n {
            let mid = (start + width).min(n);
            let end = (start + 2 * width).min(n);
            let (mut i, mut j, mut k) = (start, mid, start);
            while i < mid && j < end {
                if z_hi[order[i]] < z_hi[order[j]] {
                    tmp[k] = order[i];
                    i += 1;
                } else {
                    let r = order[j];
                    out.extend(order[i..mid].iter().map(|&l| slope(l, r)));
                    tmp[k] = r;
                    j += 1;
                }
                k += 1;
            }
            tmp[k..k + (mid - i)].copy_from_slice(&order[i..mid]);
            k += mid - i;
            tmp[k..k + (end - j)].copy_from_slice(&order[j..end]);
            start = end;
        }
        std::mem::swap(&mut order, &mut tmp);
        width *= 2;
    }
    out
}

/// Pairs drawn (per point) to estimate where a rank's slope lies before counting.
const SAMPLE_PAIRS_PER_POINT: usize = 4;

/// Sorted slopes of pseudo-random pairs (a fixed seed: the answers are exact whatever the
/// sample; it only sets where the search starts).
fn slope_sample(x: &[f64], y: &[f64]) -> Vec<f64> {
    use rand::{Rng, SeedableRng};
    let n = x.len();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(n as u64);
    let mut out: Vec<f64> = (0..SAMPLE_PAIRS_PER_POINT * n)
        .filter_map(|_| {
            let (a, b) = (rng.random_range(0..n), rng.random_range(0..n));
            let (a, b) = (a.min(b), a.max(b));
            (a != b).then(|| (y[b] - y[a]) / (x[b] - x[a]))
        })
        .collect();
    out.sort_unstable_by(f64::total_cmp);
    out
}

/// The widest slope of points sorted by distinct `x`: every pairwise slope lies in
/// `[-bound, bound]`.
fn slope_bound(x: &[f64], y: &[f64]) -> Option<f64> {
    let min_dx = x
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    let (lo_y, hi_y) = y
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    let bound = (hi_y - lo_y) / min_dx;
    (min_dx > 0.0 && bound.is_finite()).then_some(bound)
}

/// A bracket `(lo, hi]` with counts holding the slopes of ranks `k_min..=k_max`: from
/// `sample`'s quantiles around the ranks (± 4 binomial standard deviations), each end
/// checked by counting, else the widest bracket.
fn bracket(
    x: &[f64],
    y: &[f64],
    k_min: u64,
    k_max: u64,
    sample: &[f64],
    bound: f64,
) -> (f64, u64, f64, u64) {
    let n = x.len();
    let pairs = (n as u64) * (n as u64 - 1) / 2;
    let (mut lo, mut count_lo) = (-bound - 1.0, 0);
    let (mut hi, mut count_hi) = (bound + 1.0, pairs);
    if sample.len() >= 16 {
        let (mut z, mut tmp) = (Vec::with_capacity(n), Vec::with_capacity(n));
        let m = sample.len() as f64;
        let at = |f: f64| sample[(f.clamp(0.0, 1.0) * (m - 1.0)).round() as usize];
        let spread = |q: f64| 4.0 * (q * (1.0 - q) / m).sqrt() + 2.0 / m;
        let (q_lo, q_hi) = (k_min as f64 / pairs as f64, k_max as f64 / pairs as f64);
        let (a, b) = (at(q_lo - spread(q_lo)), at(q_hi + spread(q_hi)));
        let ca = pairs_at_most(x, y, a, &mut z, &mut tmp);
        if ca < k_min && a > lo {
            (lo, count_lo) = (a, ca);
        }
        let cb = pairs_at_most(x, y, b, &mut z, &mut tmp);
        if cb >= k_max && b < hi {
            (hi, count_hi) = (b, cb);
        }
    }
    (lo, count_lo, hi, count_hi)
}

/// Most slopes listed at once: a few times `n^1.5` (the slopes within a few binomial
/// standard deviations of a rank, for a sample of 4n pairs).
fn listing_budget(n: usize) -> u64 {
    ((n as f64).powf(1.5) * 4.0).max(256.0) as u64
}

/// The `k`-th smallest (1-based) of the pairwise slopes of points sorted by distinct `x`.
/// From a [`bracket`], bisection on the slope narrows `(lo, hi]` until it holds at most
/// [`listing_budget`] slopes; those are listed and the answer picked exactly. Should
/// rounding make the list disagree with the counts, the bisection goes on to
/// [`SLOPE_RELATIVE_TOLERANCE`] and answers the bracket's end.
fn kth_slope(x: &[f64], y: &[f64], k: u64, sample: &[f64]) -> Option<f64> {
    let n = x.len();
    let pairs = (n as u64) * (n as u64 - 1) / 2;
    if n < 2 || k == 0 || k > pairs {
        return None;
    }
    let bound = slope_bound(x, y)?;
    let (mut lo, mut count_lo, mut hi, mut count_hi) = bracket(x, y, k, k, sample, bound);
    let (mut z, mut tmp) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let tolerance = SLOPE_RELATIVE_TOLERANCE * (bound + 1.0);
    let mut listing = true;
    for _ in 0..200 {
        if listing && count_hi - count_lo <= listing_budget(n) {
            let mut between = slopes_between(x, y, lo, hi);
            if between.len() as u64 == count_hi - count_lo {
                let r = (k - count_lo - 1) as usize;
                let (_, v, _) = between.select_nth_unstable_by(r, f64::total_cmp);
                return Some(*v);
            }
            listing = false;
        }
        if hi - lo <= tolerance {
            return Some(hi);
        }
        let mid = 0.5 * (lo + hi);
        let c = pairs_at_most(x, y, mid, &mut z, &mut tmp);
        if c >= k {
            (hi, count_hi) = (mid, c);
        } else {
            (lo, count_lo) = (mid, c);
        }
    }
    (hi - lo <= tolerance).then_some(hi)
}

/// The slopes of several ranks (ascending), from one listing of a bracket holding them
/// all when it is small enough, else one search each.
fn ranked_slopes(x: &[f64], y: &[f64], ranks: &[u64]) -> Option<Vec<f64>> {
    let n = x.len();
    let sample = slope_sample(x, y);
    let bound = slope_bound(x, y)?;
    if bound == 0.0 {
        // Every y equal: every slope is 0.
        return Some(vec![0.0; ranks.len()]);
    }
    let (k_min, k_max) = (*ranks.first()?, *ranks.last()?);
    let (lo, count_lo, hi, count_hi) = bracket(x, y, k_min, k_max, &sample, bound);
    if count_hi - count_lo <= 2 * listing_budget(n) {
        let mut between = slopes_between(x, y, lo, hi);
        if between.len() as u64 == count_hi - count_lo {
            // Ranks ascending: each selection partitions what is left of the list.
            let mut out = Vec::with_capacity(ranks.len());
            let mut rest: &mut [f64] = &mut between;
            let mut offset = 0usize;
            for k in ranks {
                let r = (k - count_lo - 1) as usize;
                if r < offset {
                    out.push(*out.last()?);
                    continue;
                }
                let (_, v, right) = rest.select_nth_unstable_by(r - offset, f64::total_cmp);
                out.push(*v);
                offset = r + 1;
                rest = right;
            }
            return Some(out);
        }
    }
    ranks.iter().map(|k| kth_slope(x, y, *k, &sample)).collect()
}

/// A Theil–Sen fit with Sen's interval and Kendall's test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SenFit {
    /// The median pairwise slope, per unit of x.
    pub slope: f64,
    /// Sen's 95 % interval `[b_(m), b_(N+1−m)]` from the exact (n ≤ 100) or normal
    /// quantiles of Kendall's S; `None` below 5 points, where no interval between two
    /// pairwise slopes covers 95 %.
    pub ci: Option<[f64; 2]>,
    /// Two-sided p-value of Kendall's test of no trend (exact up to 100 points).
    pub p_value: f64,
}

/// Theil–Sen slope of points sorted by distinct `x`, Sen's 95 % interval from the ranks of
/// the pairwise slopes, and Kendall's test (no ties in x).
pub fn theil_sen(x: &[f64], y: &[f64]) -> Option<SenFit> {
    let n = x.len();
    if n < MIN_TREND_SOLS || n != y.len() {
        return None;
    }
    let pairs = (n as u64) * (n as u64 - 1) / 2;
    // The median is one rank (odd count) or the mean of two.
    let (m1, m2) = if pairs % 2 == 1 {
        (pairs.div_ceil(2), pairs.div_ceil(2))
    } else {
        (pairs / 2, pairs / 2 + 1)
    };
    let rank = super::kendall::interval_rank(n, 1.0 - TREND_CONFIDENCE);
    let ranks = match rank {
        Some(m) => vec![m.min(m1), m1, m2, (pairs + 1 - m).max(m2)],
        None => vec![m1, m2],
    };
    let v = ranked_slopes(x, y, &ranks)?;
    let (slope, ci) = match rank {
        Some(_) => (0.5 * (v[1] + v[2]), Some([v[0], v[3]])),
        None => (0.5 * (v[0] + v[1]), None),
    };
    // Kendall's S of y against x: pairs with a rising slope minus pairs with a falling
    // one, from the counts of slopes ≤ 0 and (through −y) ≥ 0.
    let (mut z, mut tmp) = (Vec::new(), Vec::new());
    let at_most_zero = pairs_at_most(x, y, 0.0, &mut z, &mut tmp);
    let minus_y: Vec<f64> = y.iter().map(|v| -v).collect();
    let at_least_zero = pairs_at_most(x, &minus_y, 0.0, &mut z, &mut tmp);
    let s = at_least_zero as i64 - at_most_zero as i64;
    Some(SenFit {
        slope,
        ci,
        p_value: super::kendall::p_value(n, s),
    })
}

/// Least squares of `y` on the columns of a 3-regressor model given by its normal
/// equations; the residual sum of squares and the coefficients.
fn fit3(
    xtx: nalgebra::Matrix3<f64>,
    xty: nalgebra::Vector3<f64>,
    yty: f64,
) -> Option<(f64, nalgebra::Vector3<f64>)> {
    let beta = xtx.cholesky()?.solve(&xty);
    let rss = (yty - beta.dot(&xty)).max(0.0);
    (rss.is_finite() && beta.iter().all(|b| b.is_finite())).then_some((rss, beta))
}

/// The best split of the medians `(x, y)` (sorted by distinct sol) into a step or a bend
/// on top of a straight line, tested against the straight line alone by an F test with
/// one extra parameter, Bonferroni-corrected for the splits tried. The best split is
/// filled in whatever its p-value; [`degradation`] keeps it only when it is a discovery.
fn detect_change(x: &[f64], y: &[f64]) -> Change {
    let n = x.len();
    let none = |p: Option<f64>, candidates| Change {
        sol: None,
        kind: None,
        shift_mm: None,
        slope_after_mm_per_100_sols: None,
        p_value: p,
        candidates,
    };
    if n < 2 * MIN_SEGMENT_SOLS {
        return none(None, 0);
    }
    // Centred, so that the normal equations stay well conditioned.
    let xm = x.iter().sum::<f64>() / n as f64;
    let ym = y.iter().sum::<f64>() / n as f64;
    let xc: Vec<f64> = x.iter().map(|v| v - xm).collect();
    let yc: Vec<f64> = y.iter().map(|v| v - ym).collect();
    let sxx: f64 = xc.iter().map(|v| v * v).sum();
    let sxy: f64 = xc.iter().zip(&yc).map(|(a, b)| a * b).sum();
    let syy: f64 = yc.iter().map(|v| v * v).sum();
    let rss0 = (syy - sxy * sxy / sxx).max(0.0);
    // Suffix sums from index k on.
    let mut suf = vec![[0.0f64; 5]; n + 1];
    for i in (0..n).rev() {
        let (a, b) = (xc[i], yc[i]);
        let s = suf[i + 1];
        suf[i] = [s[0] + 1.0, s[1] + a, s[2] + a * a, s[3] + b, s[4] + a * b];
    }
    let nf = n as f64;
    let mut best: Option<(f64, &'static str, usize, nalgebra::Vector3<f64>)> = None;
    let mut candidates = 0usize;
    for k in MIN_SEGMENT_SOLS..=(n - MIN_SEGMENT_SOLS) {
        let [c, sx, sxx_k, sy, sxy_k] = suf[k];
        // Step from point k on: regressors 1, x, [i ≥ k].
        let step_xtx = nalgebra::Matrix3::new(nf, 0.0, c, 0.0, sxx, sx, c, sx, c);
        let step_xty = nalgebra::Vector3::new(0.0, sxy, sy);
        // Bend at point k−1: regressors 1, x, max(0, x − x[k−1]).
        let t = xc[k - 1];
        let sh = sx - t * c;
        let sxh = sxx_k - t * sx;
        let shh = sxx_k - 2.0 * t * sx + t * t * c;
        let syh = sxy_k - t * sy;
        let bend_xtx = nalgebra::Matrix3::new(nf, 0.0, sh, 0.0, sxx, sxh, sh, sxh, shh);
        let bend_xty = nalgebra::Vector3::new(0.0, sxy, syh);
        for (kind, xtx, xty) in [("step", step_xtx, step_xty), ("slope", bend_xtx, bend_xty)] {
            candidates += 1;
            if let Some((rss, beta)) = fit3(xtx, xty, syy)
                && best.as_ref().is_none_or(|b| rss < b.0)
            {
                best = Some((rss, kind, k, beta));
            }
        }
    }
    let Some((rss1, kind, k, beta)) = best else {
        return none(None, candidates);
    };
    let df = nf - 3.0;
    let f = if rss1 > 0.0 {
        (rss0 - rss1).max(0.0) / (rss1 / df)
    } else if rss0 > 0.0 {
        f64::INFINITY
    } else {
        0.0
    };
    let p_single = match FisherSnedecor::new(1.0, df) {
        Ok(dist) if f.is_finite() => dist.sf(f),
        Ok(_) => 0.0,
        Err(_) => 1.0,
    };
    let p = (p_single * candidates as f64).min(1.0);
    if p.is_nan() {
        return none(None, candidates);
    }
    let last = x[n - 1];
    let (sol, shift, slope_after) = match kind {
        "step" => (x[k], beta[2], beta[1]),
        _ => (x[k - 1], beta[2] * (last - x[k - 1]), beta[1] + beta[2]),
    };
    Change {
        sol: Some(sol as i64),
        kind: Some(kind.to_string()),
        shift_mm: Some(shift),
        slope_after_mm_per_100_sols: Some(slope_after * 100.0),
        p_value: Some(p),
        candidates,
    }
}

fn trend_of(x: &[f64], y: &[f64], vectors: usize) -> Trend {
    match theil_sen(x, y) {
        Some(fit) => {
            let mut resid: Vec<f64> = x.iter().zip(y).map(|(x, y)| y - fit.slope * x).collect();
            let intercept = median(&mut resid) + fit.slope * x[0];
            Trend {
                slope_mm_per_100_sols: Some(fit.slope * 100.0),
                ci_mm_per_100_sols: fit.ci.map(|[lo, hi]| [lo * 100.0, hi * 100.0]),
                intercept_mm: Some(intercept),
                p_value: Some(fit.p_value),
                significant: fit.ci.is_some_and(|[lo, hi]| lo > 0.0 || hi < 0.0),
                discovery: false,
                vectors,
                sols: x.len(),
            }
        }
        None => Trend {
            slope_mm_per_100_sols: None,
            ci_mm_per_100_sols: None,
            intercept_mm: None,
            p_value: None,
            significant: false,
            discovery: false,
            vectors,
            sols: x.len(),
        },
    }
}

/// The statistics of one group; its alerts only the level (trends and changes are
/// alerted once the whole report's tests are known: [`alert_trends_and_changes`]).
fn group(samples: &[&Sample], cell: Option<i64>, s: &Settings) -> Group {
    let mut by_sol: BTreeMap<i64, Vec<&Sample>> = BTreeMap::new();
    for v in samples {
        by_sol.entry(v.sol).or_default().push(v);
    }
    let mm = |v: &Sample| v.correction_m.map(|c| c * 1000.0);
    let magnitude = |c: [f64; 3]| (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
    let per_sol: Vec<SolMedian> = by_sol
        .iter()
        .map(|(sol, vs)| {
            let mut mag: Vec<f64> = vs.iter().map(|v| magnitude(mm(v))).collect();
            let comp = [0, 1, 2].map(|i| {
                let mut c: Vec<f64> = vs.iter().map(|v| mm(v)[i]).collect();
                median(&mut c)
            });
            SolMedian {
                sol: *sol,
                vectors: vs.len(),
                magnitude_mm: median(&mut mag),
                components_mm: comp,
            }
        })
        .collect();
    let x: Vec<f64> = per_sol.iter().map(|m| m.sol as f64).collect();
    let y: Vec<f64> = per_sol.iter().map(|m| m.magnitude_mm).collect();
    let components: Vec<Vec<f64>> = (0..3)
        .map(|i| per_sol.iter().map(|m| m.components_mm[i]).collect())
        .collect();
    let trend = trend_of(&x, &y, samples.len());
    let component_trends = components
        .iter()
        .map(|yc| trend_of(&x, yc, samples.len()))
        .collect();
    let change = detect_change(&x, &y);
    let component_changes = components.iter().map(|yc| detect_change(&x, yc)).collect();
    let first = per_sol.first().map_or(0, |m| m.sol);
    let last = per_sol.last().map_or(0, |m| m.sol);
    // Every sol weighs the same: the median of the recent sols' medians.
    let mut recent: Vec<f64> = per_sol
        .iter()
        .filter(|m| m.sol > last - s.recent_sols)
        .map(|m| m.magnitude_mm)
        .collect();
    let recent_level_mm = (!recent.is_empty()).then(|| median(&mut recent));
    let mut alerts = Vec::new();
    if let Some(recent_level_mm) = recent_level_mm
        && recent_level_mm > s.level_threshold_mm
    {
        alerts.push(Alert {
            kind: "level".into(),
            cell,
            component: None,
            sol: last,
            value: recent_level_mm,
            threshold: s.level_threshold_mm,
            unit: "mm".into(),
            message: format!(
                "in {} the median correction over the last {} sols to sol {last} is {recent_level_mm:.2} mm, above {} mm",
                place(cell),
                s.recent_sols,
                s.level_threshold_mm
            ),
        });
    }
    let series = s.include_series.then(|| {
        let mut v: Vec<SeriesPoint> = samples
            .iter()
            .map(|v| SeriesPoint {
                correction_id: v.id,
                sol: v.sol,
                magnitude_mm: magnitude(mm(v)),
                components_mm: mm(v),
            })
            .collect();
        v.sort_by_key(|p| (p.sol, p.correction_id));
        v
    });
    Group {
        vectors: samples.len(),
        sol_range: (!samples.is_empty()).then_some([first, last]),
        per_sol,
        series,
        trend,
        component_trends,
        change,
        component_changes,
        recent_level_mm,
        alerts,
    }
}

fn place(cell: Option<i64>) -> String {
    cell.map_or("the workspace".to_string(), |k| format!("cell {k}"))
}

const COMPONENTS: [&str; 3] = ["x", "y", "z"];

/// The series of a group, magnitude first: (component name or none, trend, change).
fn series_of(g: &mut Group) -> Vec<(Option<&'static str>, &mut Trend, &mut Change)> {
    let mut out = vec![(None, &mut g.trend, &mut g.change)];
    for ((name, t), c) in COMPONENTS
        .iter()
        .zip(g.component_trends.iter_mut())
        .zip(g.component_changes.iter_mut())
    {
        out.push((Some(*name), t, c));
    }
    out
}

/// Decide the report's trends and changes together (Benjamini–Hochberg over every
/// series of every group) and alert the discoveries past their thresholds.
fn alert_trends_and_changes(
    groups: &mut [(Option<i64>, &mut Group)],
    s: &Settings,
) -> MultipleTesting {
    use super::kendall::benjamini_hochberg;
    let mut trend_p = Vec::new();
    let mut change_p = Vec::new();
    for (_, g) in groups.iter_mut() {
        for (_, t, c) in series_of(g) {
            if let Some(p) = t.p_value {
                trend_p.push(p);
            }
            if let Some(p) = c.p_value {
                change_p.push(p);
            }
        }
    }
    let trend_found = benjamini_hochberg(&trend_p, TREND_FDR);
    let change_found = benjamini_hochberg(&change_p, s.change_alpha);
    let (mut ti, mut ci) = (0usize, 0usize);
    for (cell, g) in groups.iter_mut() {
        let cell = *cell;
        let last = g.sol_range.map_or(0, |r| r[1]);
        let mut alerts: Vec<Alert> = Vec::new();
        // A component is alerted only when the magnitude is not (of the same kind): a
        // field that grows moves its components too, and one alert says it; a field that
        // turns moves only its components.
        let (mut magnitude_trend, mut magnitude_change) = (false, false);
        for (component, t, c) in series_of(g) {
            let what = component.map_or("magnitude".to_string(), |n| format!("{n} component"));
            if t.p_value.is_some() {
                t.discovery = trend_found[ti];
                ti += 1;
            }
            if let (true, Some(slope)) = (t.discovery, t.slope_mm_per_100_sols)
                && slope.abs() > s.trend_threshold_mm_per_100_sols
                && !(component.is_some() && magnitude_trend)
            {
                magnitude_trend |= component.is_none();
                alerts.push(Alert {
                    kind: "trend".into(),
                    cell,
                    component: component.map(str::to_string),
                    sol: last,
                    value: slope,
                    threshold: s.trend_threshold_mm_per_100_sols,
                    unit: "mm_per_100_sols".into(),
                    message: format!(
                        "in {} the correction's {what} changes by {slope:.2} mm per 100 sols (Kendall p = {:.2e}, a discovery at a false-discovery rate of {TREND_FDR} over the report's {} trends), steeper than {} mm per 100 sols",
                        place(cell),
                        t.p_value.unwrap_or(1.0),
                        trend_p.len(),
                        s.trend_threshold_mm_per_100_sols
                    ),
                });
            }
            if c.p_value.is_some() {
                if !change_found[ci] {
                    *c = Change {
                        sol: None,
                        kind: None,
                        shift_mm: None,
                        slope_after_mm_per_100_sols: None,
                        p_value: c.p_value,
                        candidates: c.candidates,
                    };
                }
                ci += 1;
            }
            if let (Some(sol), Some(shift)) = (c.sol, c.shift_mm)
                && shift.abs() >= s.shift_threshold_mm
                && !(component.is_some() && magnitude_change)
            {
                magnitude_change |= component.is_none();
                alerts.push(Alert {
                    kind: "change".into(),
                    cell,
                    component: component.map(str::to_string),
                    sol,
                    value: shift,
                    threshold: s.shift_threshold_mm,
                    unit: "mm".into(),
                    message: format!(
                        "in {} the correction's {what} shifted by {shift:.2} mm from sol {sol} on (a {}), at least {} mm",
                        place(cell),
                        c.kind.as_deref().unwrap_or("change"),
                        s.shift_threshold_mm
                    ),
                });
            }
        }
        g.alerts.extend(alerts);
    }
    MultipleTesting {
        method: "benjamini-hochberg".into(),
        trend_fdr: TREND_FDR,
        trend_tests: trend_p.len(),
        change_fdr: s.change_alpha,
        change_tests: change_p.len(),
    }
}

/// Check report settings.
///
/// # Errors
/// [`ReportError::Setting`] naming the setting.
pub fn check_settings(s: &Settings) -> Result<(), ReportError> {
    let bad = |name: &str, range: &str, v: f64| {
        Err(ReportError::Setting(format!(
            "{name} must be {range}, got {v}"
        )))
    };
    if !(s.cell_m.is_finite() && (0.005..=1.0).contains(&s.cell_m)) {
        return bad("cell_m", "between 0.005 and 1 m", s.cell_m);
    }
    for (name, v) in [
        ("threshold_mm", s.level_threshold_mm),
        (
            "trend_threshold_mm_per_100_sols",
            s.trend_threshold_mm_per_100_sols,
        ),
        ("shift_threshold_mm", s.shift_threshold_mm),
    ] {
        if !(v.is_finite() && v > 0.0 && v <= 1000.0) {
            return bad(name, "above 0 and at most 1000", v);
        }
    }
    if !(1..=1_000_000).contains(&s.recent_sols) {
        return bad("recent_sols", "between 1 and 1000000", s.recent_sols as f64);
    }
    if !(s.change_alpha > 0.0 && s.change_alpha < 1.0) {
        return bad(
            "change_alpha",
            "between 0 and 1 (exclusive)",
            s.change_alpha,
        );
    }
    Ok(())
}

/// The report of `samples` (already filtered to the versions and tool wanted).
///
/// # Errors
/// [`ReportError`] for a bad setting or a non-finite result. No samples make a report of
/// no cells whose overall figures are null.
pub fn degradation(samples: &[Sample], s: &Settings) -> Result<Report, ReportError> {
    check_settings(s)?;
    let all: Vec<&Sample> = samples.iter().collect();
    let mut cells: BTreeMap<i64, Vec<&Sample>> = BTreeMap::new();
    for v in samples {
        cells
            .entry(cell_key(&v.location_m, s.cell_m))
            .or_default()
            .push(v);
    }
    let cells: Vec<(i64, Vec<&Sample>)> = cells.into_iter().collect();
    let (overall, cells) = rayon::join(
        || group(&all, None, s),
        || {
            use rayon::prelude::*;
            cells
                .par_iter()
                .map(|(key, vs)| Cell {
                    key: *key,
                    centre_m: cell_centre(*key, s.cell_m),
                    group: group(vs, Some(*key), s),
                })
                .collect::<Vec<Cell>>()
        },
    );
    let (mut overall, mut cells) = (overall, cells);
    let mut groups: Vec<(Option<i64>, &mut Group)> = std::iter::once((None, &mut overall))
        .chain(cells.iter_mut().map(|c| (Some(c.key), &mut c.group)))
        .collect();
    let multiple_testing = alert_trends_and_changes(&mut groups, s);
    let report = Report {
        multiple_testing,
        overall,
        cells,
    };
    check_finite(&report)?;
    Ok(report)
}

fn group_finite(g: &Group) -> bool {
    let opt = |v: Option<f64>| v.is_none_or(f64::is_finite);
    let trend_ok = |t: &Trend| {
        opt(t.slope_mm_per_100_sols)
            && opt(t.intercept_mm)
            && t.ci_mm_per_100_sols
                .is_none_or(|c| c.iter().all(|v| v.is_finite()))
    };
    opt(g.recent_level_mm)
        && g.per_sol
            .iter()
            .all(|m| m.magnitude_mm.is_finite() && m.components_mm.iter().all(|v| v.is_finite()))
        && trend_ok(&g.trend)
        && g.component_trends.iter().all(trend_ok)
        && std::iter::once(&g.change)
            .chain(&g.component_changes)
            .all(|c| opt(c.shift_mm) && opt(c.slope_after_mm_per_100_sols) && opt(c.p_value))
        && g.component_trends.iter().all(|t| opt(t.p_value))
        && opt(g.trend.p_value)
        && g.alerts.iter().all(|a| a.value.is_finite())
}

fn check_finite(r: &Report) -> Result<(), ReportError> {
    if group_finite(&r.overall) && r.cells.iter().all(|c| group_finite(&c.group)) {
        Ok(())
    } else {
        Err(ReportError::NonFinite("statistics"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::seq::SliceRandom;
    use rand::{Rng, SeedableRng};
    use rand_distr::{Distribution, Normal};

    fn brute_slopes(x: &[f64], y: &[f64]) -> Vec<f64> {
        let mut s = Vec::new();
        for i in 0..x.len() {
            for j in i + 1..x.len() {
                s.push((y[j] - y[i]) / (x[j] - x[i]));
            }
        }
        s.sort_unstable_by(f64::total_cmp);
        s
    }

    #[test]
    fn every_rank_of_the_pairwise_slopes_matches_sorting_them_all() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for n in [2usize, 3, 7, 40] {
            let mut x: Vec<f64> = (0..n)
                .map(|i| (i * 3 + rng.random_range(0..3)) as f64)
                .collect();
            x.sort_unstable_by(f64::total_cmp);
            // Some equal y values too, where ties in z matter.
            let y: Vec<f64> = (0..n)
                .map(|_| f64::from(rng.random_range(-5i32..5)) * 0.5)
                .collect();
            let all = brute_slopes(&x, &y);
            // Listing the bracket's slopes makes the answer one of the pairs' own slopes,
            // computed the same way: equal to the sorted list's, bit for bit.
            for (r, want) in all.iter().enumerate() {
                let got = kth_slope(&x, &y, r as u64 + 1, &[]).expect("rank");
                let sampled = kth_slope(&x, &y, r as u64 + 1, &slope_sample(&x, &y)).expect("rank");
                assert_eq!(
                    got.to_bits(),
                    sampled.to_bits(),
                    "the sample only speeds it up"
                );
                let listed = ranked_slopes(&x, &y, &[r as u64 + 1]).expect("rank");
                assert_eq!(listed[0].to_bits(), want.to_bits());
                assert_eq!(
                    got.to_bits(),
                    want.to_bits(),
                    "n {n} rank {r}: {got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn theil_sen_recovers_a_line_and_shrugs_off_outliers() {
        // An exact line: every pairwise slope is 0.03, so the estimate and both interval
        // ends are 0.03.
        let x: Vec<f64> = (0..50).map(|i| f64::from(i) * 10.0).collect();
        let mut y: Vec<f64> = x.iter().map(|x| 7.0 + 0.03 * x).collect();
        let fit = theil_sen(&x, &y).expect("fit");
        let (s, ci) = (fit.slope, fit.ci.expect("50 points have an interval"));
        assert!(
            (s - 0.03).abs() < 1e-9 && (ci[0] - 0.03).abs() < 1e-9 && (ci[1] - 0.03).abs() < 1e-9
        );
        // Ten of fifty points thrown 1 m off (below the estimator's 29 % breakdown point):
        // the median slope moves, but by far less than the outliers would move a least-
        // squares line (which would tilt by metres per 100 sols).
        for i in (0..50).step_by(5) {
            y[i] += 1000.0;
        }
        let s = theil_sen(&x, &y).expect("fit").slope;
        assert!((s - 0.03).abs() < 0.01, "{s}");
    }

    #[test]
    fn sens_interval_covers_the_true_slope_as_its_exact_distribution_says() {
        // Noisy lines of n points, 2,000 each: the interval's coverage is binomial with
        // the p its exact distribution gives (1 − 2·P(Q ≤ m − 1): 118/120 = 0.983 at
        // n = 5, about 0.95–0.96 from n = 8 on), so 3 binomial standard errors either side
        // hold unless the interval is wrong; the normal ranks used before covered 66.7 %
        // at n = 3 and 91.7 % at n = 4, and those sols now get no interval at all.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let noise = Normal::new(0.0, 1.0).expect("normal");
        const TRIALS: u32 = 2000;
        for n in [3usize, 4, 5, 6, 8, 12, 30, 60] {
            let x: Vec<f64> = (0..n).map(|i| i as f64).collect();
            let Some(m) = crate::report::kendall::interval_rank(n, 0.05) else {
                let y: Vec<f64> = x.iter().map(|x| 0.2 * x).collect();
                assert_eq!(theil_sen(&x, &y).expect("slope").ci, None, "n {n}");
                assert!(n < 5);
                continue;
            };
            let p = 1.0 - 2.0 * crate::report::kendall::cdf(n, m as i64 - 1);
            let se = (p * (1.0 - p) / f64::from(TRIALS)).sqrt();
            let mut covered = 0u32;
            for _ in 0..TRIALS {
                let y: Vec<f64> = x.iter().map(|x| 0.2 * x + noise.sample(&mut rng)).collect();
                let [lo, hi] = theil_sen(&x, &y).expect("fit").ci.expect("interval");
                if lo <= 0.2 && 0.2 <= hi {
                    covered += 1;
                }
            }
            let rate = f64::from(covered) / f64::from(TRIALS);
            assert!(p >= 0.95, "n {n}: nominal {p}");
            assert!(
                (rate - p).abs() <= 3.0 * se + 1e-12,
                "n {n}: coverage {rate}, exact {p}"
            );
        }
    }

    #[test]
    fn kendalls_test_of_pure_noise_rejects_at_its_level_and_finds_a_clear_trend() {
        // 4,000 series of pure noise at n = 6 and n = 20: P(p ≤ 0.05) is the exact
        // distribution's own mass at p ≤ 0.05 (at most 0.05; 0.017 at n = 6, where S moves
        // in coarse steps), held to 3 binomial SE;
        // a slope of 1 σ per point is found in (nearly) every series of 20.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let noise = Normal::new(0.0, 1.0).expect("normal");
        const TRIALS: u32 = 4000;
        for n in [6usize, 20] {
            let x: Vec<f64> = (0..n).map(|i| i as f64).collect();
            let pairs = (n * (n - 1) / 2) as i64;
            // The exact rate: P(p ≤ 0.05) over S's null distribution (S = N − 2Q).
            let exact: f64 = (0..=pairs)
                .filter(|q| crate::report::kendall::p_value(n, pairs - 2 * q) <= 0.05)
                .map(|q| crate::report::kendall::cdf(n, q) - crate::report::kendall::cdf(n, q - 1))
                .sum();
            let mut rejected = 0u32;
            for _ in 0..TRIALS {
                let y: Vec<f64> = x.iter().map(|_| noise.sample(&mut rng)).collect();
                if theil_sen(&x, &y).expect("fit").p_value <= 0.05 {
                    rejected += 1;
                }
            }
            let rate = f64::from(rejected) / f64::from(TRIALS);
            let se = (exact * (1.0 - exact) / f64::from(TRIALS)).sqrt();
            assert!(exact <= 0.05, "n {n}: exact {exact}");
            assert!((rate - exact).abs() <= 3.0 * se, "n {n}: {rate} vs {exact}");
        }
        let x: Vec<f64> = (0..20).map(f64::from).collect();
        let mut found = 0u32;
        for _ in 0..200 {
            let y: Vec<f64> = x.iter().map(|x| x + noise.sample(&mut rng)).collect();
            if theil_sen(&x, &y).expect("fit").p_value < 1e-6 {
                found += 1;
            }
        }
        // A 1 σ step per point over 20 points leaves few discordant pairs (each pair i < j
        // is discordant with probability Φ(−(j−i)/√2), about 0.24 for neighbours and
        // below 0.08 from two apart): S is near its maximum of 190, where p < 1e-6.
        assert!(found >= 196, "{found} of 200");
    }

    /// A workspace of `cells` 5 cm cells seen by the hazcams: each cell's field is
    /// `field(cell, sol)` (mm), seen on its own sols (3 to 40 of sols 0–400), twice a sol,
    /// with the hazcams' noise: 4.9 mm along the range direction, 0.8 mm across (1σ).
    fn hazcam_workspace(
        rng: &mut rand_chacha::ChaCha8Rng,
        cells: usize,
        field: &dyn Fn(usize, i64) -> [f64; 3],
    ) -> Vec<Sample> {
        let range = Normal::new(0.0, 4.9).expect("normal");
        let across = Normal::new(0.0, 0.8).expect("normal");
        let mut out = Vec::new();
        for cell in 0..cells {
            let centre = centre_of(cell);
            // The range direction, from a camera 1 m above the rover's origin.
            let d = [centre[0], centre[1], centre[2] - 1.0];
            let norm = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let r = d.map(|v| v / norm);
            // Two directions across it.
            let a = {
                let t = [-r[1], r[0], 0.0];
                let nt = (t[0] * t[0] + t[1] * t[1]).sqrt();
                t.map(|v| v / nt)
            };
            let b = [
                r[1] * a[2] - r[2] * a[1],
                r[2] * a[0] - r[0] * a[2],
                r[0] * a[1] - r[1] * a[0],
            ];
            let n_sols = rng.random_range(3..=40usize);
            let mut sols: Vec<i64> = (0..400).collect();
            sols.shuffle(rng);
            sols.truncate(n_sols);
            for sol in sols {
                let f = field(cell, sol);
                for _ in 0..2 {
                    let (e_r, e_a, e_b) =
                        (range.sample(rng), across.sample(rng), across.sample(rng));
                    let c =
                        [0, 1, 2].map(|i| (f[i] + e_r * r[i] + e_a * a[i] + e_b * b[i]) / 1000.0);
                    out.push(Sample {
                        id: out.len() as i64,
                        sol,
                        location_m: centre,
                        correction_m: c,
                    });
                }
            }
        }
        out
    }

    /// The centre of test cell `cell`: a 16-wide grid of 5 cm cells.
    fn centre_of(cell: usize) -> [f64; 3] {
        [
            0.6 + 0.05 * (cell % 16) as f64 + 0.025,
            -0.4 + 0.05 * (cell / 16) as f64 + 0.025,
            -0.2 + 0.025,
        ]
    }

    /// A smooth 7 mm field: its direction turns slowly across the workspace.
    fn smooth_field(cell: usize) -> [f64; 3] {
        let t = cell as f64 * 0.02;
        [7.0 * t.cos(), 7.0 * t.sin() * 0.6, 7.0 * t.sin() * 0.8]
    }

    #[test]
    fn pure_noise_in_256_cells_raises_alerts_at_most_at_the_stated_rates() {
        // 300 reports of 256 cells whose field never changes, at the hazcams' real noise.
        // With no real trend or change anywhere, the Benjamini–Hochberg step-up makes any
        // trend alert at all a chance of at most TREND_FDR (5 %) per report, any change
        // alert at most change_alpha (1 %); the thresholds on top can only lower that.
        // Held to the rate plus 3 binomial SE (300 reports: 5 % + 3.8 %, 1 % + 1.7 %).
        // Before, every cell was alerted at 5 % on its own: 256 cells × 4 series made some
        // trend alert in nearly every report.
        use rand::SeedableRng;
        const REPORTS: u32 = 300;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(27);
        let (mut with_trend, mut with_change, mut tested) = (0u32, 0u32, 0usize);
        // The rule before: a series alone, its 95 % interval excluding 0.
        let mut per_series_rule = 0u32;
        for _ in 0..REPORTS {
            let samples = hazcam_workspace(&mut rng, 256, &|cell, _| smooth_field(cell));
            let r = degradation(&samples, &Settings::default()).expect("report");
            tested += r.multiple_testing.trend_tests;
            let alerts = || {
                r.cells
                    .iter()
                    .flat_map(|c| &c.group.alerts)
                    .chain(&r.overall.alerts)
            };
            with_trend += u32::from(alerts().any(|a| a.kind == "trend"));
            let steep = |t: &Trend| {
                t.significant
                    && t.slope_mm_per_100_sols
                        .is_some_and(|v| v.abs() > DEFAULT_TREND_THRESHOLD_MM_PER_100_SOLS)
            };
            per_series_rule += u32::from(r.cells.iter().map(|c| &c.group).chain([&r.overall]).any(
                |g| {
                    std::iter::once(&g.trend)
                        .chain(&g.component_trends)
                        .any(steep)
                },
            ));
            with_change += u32::from(alerts().any(|a| a.kind == "change"));
        }
        // Every cell has 3 sols or more: 4 trend tests each, and 4 for the workspace.
        assert_eq!(tested, REPORTS as usize * (256 + 1) * 4);
        let bound = |rate: f64| rate + 3.0 * (rate * (1.0 - rate) / f64::from(REPORTS)).sqrt();
        let trend_rate = f64::from(with_trend) / f64::from(REPORTS);
        let change_rate = f64::from(with_change) / f64::from(REPORTS);
        eprintln!(
            "pure noise, {REPORTS} reports of 256 cells: some trend alert in {with_trend}, some change alert in {with_change}; the per-series rule would alert in {per_series_rule}"
        );
        // The test can tell: ~1,000 series each significant alone at ~5 % (those steep
        // enough to pass the threshold are fewer) break the stated rate.
        assert!(
            f64::from(per_series_rule) / f64::from(REPORTS) > bound(TREND_FDR),
            "{per_series_rule}"
        );
        assert!(
            trend_rate <= bound(TREND_FDR),
            "trend alerts in {with_trend} of {REPORTS} reports"
        );
        assert!(
            change_rate <= bound(DEFAULT_CHANGE_ALPHA),
            "change alerts in {with_change} of {REPORTS} reports"
        );
    }

    #[test]
    fn a_field_that_turns_at_constant_magnitude_is_alerted_on_its_components() {
        // Four cells' 20 mm field turns by 90° over sols 0–400 without growing; the other
        // 252 stay still. The magnitude shows nothing, the x and y components each move by
        // 20 mm: for a cell of n ≥ 20 sols that is ~5 mm per 100 sols against the
        // per-sol median's ~3.5 mm noise, which puts Kendall's S of the component some
        // 4–6 of its standard deviations from 0, past the step-up's threshold for 8 true
        // among ~1,000 tests (p ≈ 0.05·8/1,028, z ≈ 3.5) in nearly every report. Alerted: ≥ 90 % of
        // such cells over 50 reports, a level that a component-blind report (never) fails.
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(28);
        let turning = [17usize, 90, 150, 233];
        let field = |cell: usize, sol: i64| {
            if turning.contains(&cell) {
                let t = std::f64::consts::FRAC_PI_2 * sol as f64 / 400.0;
                [20.0 * t.cos(), 20.0 * t.sin(), 0.0]
            } else {
                smooth_field(cell)
            }
        };
        let keys: Vec<i64> = turning
            .iter()
            .map(|&t| cell_key(&centre_of(t), 0.05))
            .collect();
        let (mut cells_tested, mut alerted, mut magnitude_alerts) = (0u32, 0u32, 0u32);
        for _ in 0..50 {
            let samples = hazcam_workspace(&mut rng, 256, &field);
            let r = degradation(&samples, &Settings::default()).expect("report");
            for c in &r.cells {
                if !keys.contains(&c.key) || c.group.per_sol.len() < 20 {
                    continue;
                }
                cells_tested += 1;
                let on_components = c
                    .group
                    .alerts
                    .iter()
                    .any(|a| a.kind == "trend" && a.component.is_some());
                alerted += u32::from(on_components);
                magnitude_alerts += u32::from(
                    c.group
                        .alerts
                        .iter()
                        .any(|a| a.kind == "trend" && a.component.is_none()),
                );
            }
        }
        eprintln!(
            "turning cells of 20+ sols: {cells_tested}; alerted on a component {alerted}; on the magnitude {magnitude_alerts}"
        );
        // About half the turning cells have 20 sols or more: ~100 of 200.
        assert!(cells_tested >= 50, "{cells_tested}");
        assert!(
            f64::from(alerted) >= 0.9 * f64::from(cells_tested),
            "{alerted} of {cells_tested}"
        );
        assert!(
            f64::from(magnitude_alerts) <= 0.1 * f64::from(cells_tested),
            "{magnitude_alerts} of {cells_tested}"
        );
    }

    #[test]
    fn cell_keys_match_the_stores_and_centres_fall_inside() {
        for p in [[1.01, -0.02, 0.26], [-0.3, 0.7, -0.05], [0.0, 0.0, 0.0]] {
            assert_eq!(cell_key(&p, 0.05), crate::store::cell_key(&p));
            let c = cell_centre(cell_key(&p, 0.05), 0.05);
            for i in 0..3 {
                assert!((c[i] - p[i]).abs() <= 0.025 + 1e-12, "{p:?} {c:?}");
            }
            assert_eq!(cell_key(&c, 0.05), cell_key(&p, 0.05));
        }
    }

    #[test]
    fn bad_settings_are_refused() {
        let ok = Settings::default();
        for bad in [
            Settings { cell_m: 0.0, ..ok },
            Settings {
                cell_m: f64::NAN,
                ..ok
            },
            Settings {
                level_threshold_mm: -1.0,
                ..ok
            },
            Settings {
                trend_threshold_mm_per_100_sols: f64::INFINITY,
                ..ok
            },
            Settings {
                recent_sols: 0,
                ..ok
            },
            Settings {
                change_alpha: 1.0,
                ..ok
            },
        ] {
            assert!(
                matches!(degradation(&[], &bad), Err(ReportError::Setting(_))),
                "{bad:?}"
            );
        }
        let empty = degradation(&[], &ok).expect("empty report");
        assert!(empty.cells.is_empty() && empty.overall.trend.slope_mm_per_100_sols.is_none());
        assert_eq!(empty.overall.change.sol, None);
    }
}
