//! How far a correction vector can be reused, and how sure that is.
//!
//! The final error of a verified placement is modelled as
//! `ŷ(d)² = k0² + k1²·d² + k2²·d⁴`, `k0, k1, k2 ≥ 0`, d the distance from the reused vector:
//! - `k0` is the floor, the error at d = 0. It is the noise of the two looks a verification
//!   compares (the vector's own and the verification's), which no reuse distance removes.
//! - `k1·d` is the growth from arm-model errors and `k2·d²` the growth from camera-intrinsic
//!   errors (EPEC paper §5–6). They are added in quadrature with the floor and with each
//!   other because they are independent errors: the expected square of a sum of independent
//!   zero-mean errors is the sum of their expected squares.
//!
//! So `ŷ(d)²` is linear in `(k0², k1², k2²)`: the fit is a non-negative least squares of the
//! squared final errors on `(1, d², d⁴)`, solved exactly (the convex quadratic's optimum is
//! the best of the unconstrained optima on the faces of the non-negative octant), each
//! squared error weighted by `1/E[r²]²`, because the spread of a squared error grows as its
//! square, with `E[r²]` taken from its neighbours in distance (no iteration).
//!
//! The 95 % upper bound is a jackknife+ bound (Barber, Candès, Ramdas and Tibshirani, "Predictive
//! inference with the jackknife+", Annals of Statistics, 2021) on standardized misfits: see
//! [`LocalityModel::predicted_error_upper_m`].

use std::sync::Arc;

use nalgebra::{Matrix3, Vector3};
use thiserror::Error;

/// How many neighbours in distance set a pair's weight ([`local_weights`]): enough that
/// their mean squared error is known to within about a third (relative SD √(2/k) for
/// range-dominated, χ²₁-like errors), few enough to follow the error's growth across the
/// history's distances.
const LOCAL_NEIGHBOURS: usize = 15;

/// Fewest pairs for a 95 % bound: the jackknife+ quantile is the ⌈0.95·(n + 1)⌉-th
/// smallest of n values, which exists for n ≥ 19.
pub const MIN_BOUND_SAMPLES: usize = 19;

/// Most pairs a model is fitted on: the most recent ones. The bound refits once per pair
/// left out (n² work when a verification arrives), and a rover's few hundred verifications
/// over a mission stay well within it.
pub const MAX_SAMPLES: usize = 500;

/// `c(d) = √(s + p·d² + t·d⁴)`, `s, p, t ≥ 0`: the shape of both the prediction and the
/// misfit's scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quadrature {
    /// The constant term, m².
    pub s: f64,
    /// The term in d², m²/m².
    pub p: f64,
    /// The term in d⁴, m²/m⁴.
    pub t: f64,
}

impl Quadrature {
    /// `c(d)`, metres.
    pub fn at(&self, d: f64) -> f64 {
        let d2 = d * d;
        (self.s + self.p * d2 + self.t * d2 * d2).sqrt()
    }
}

/// What the jackknife+ bound keeps of one left-out pair: the fit without it and its
/// standardized misfit against that fit.
#[derive(Debug, Clone, Copy, PartialEq)]
struct LeftOut {
    mean: Quadrature,
    scale: Quadrature,
    score: f64,
}

/// A fitted locality model.
#[derive(Debug, Clone, PartialEq)]
pub struct LocalityModel {
    /// The floor: the predicted error of a reuse at distance 0, metres.
    pub k0: f64,
    /// Linear growth, metres of error per metre of distance.
    pub k1: f64,
    /// Quadratic growth, metres of error per square metre.
    pub k2: f64,
    /// Number of (distance, error) pairs fitted.
    pub samples: usize,
    /// Root-mean-square misfit of the model, metres.
    pub rms_misfit_m: f64,
    /// The fits with one pair left out, for the bound; empty below [`MIN_BOUND_SAMPLES`].
    left_out: Arc<[LeftOut]>,
}

/// Why a fit was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LocalityError {
    /// No pairs.
    #[error("a locality fit needs at least one (distance, residual) pair")]
    Empty,
    /// A pair is non-finite or negative.
    #[error("pair {0} has a negative or non-finite distance or residual")]
    InvalidPair(usize),
    /// All distances are zero: growth with distance is undetermined.
    #[error("all distances are zero; growth with distance cannot be fitted")]
    Degenerate,
}

impl LocalityModel {
    /// A model from its coefficients alone, with no bound (for tests and plots).
    pub fn from_coefficients(k0: f64, k1: f64, k2: f64) -> Self {
        Self {
            k0,
            k1,
            k2,
            samples: 0,
            rms_misfit_m: 0.0,
            left_out: Arc::from(Vec::new()),
        }
    }

    fn mean(&self) -> Quadrature {
        Quadrature {
            s: self.k0 * self.k0,
            p: self.k1 * self.k1,
            t: self.k2 * self.k2,
        }
    }

    /// Predicted error of reusing a vector at distance `distance_m`, metres:
    /// `√(k0² + k1²d² + k2²d⁴)`.
    pub fn predicted_error_m(&self, distance_m: f64) -> f64 {
        self.mean().at(distance_m)
    }

    /// The growth alone, `√(k1²d² + k2²d⁴)`, metres: how much the correction field itself
    /// varies over `distance_m`, without the looks' noise floor.
    pub fn growth_m(&self, distance_m: f64) -> f64 {
        Quadrature {
            s: 0.0,
            ..self.mean()
        }
        .at(distance_m)
    }

    /// The 95 % upper prediction bound for the error of one new reuse at `distance_m`.
    ///
    /// Each verification `i` is left out in turn; the model and the misfit's scale
    /// `σ(d)` (the same quadrature shape, fitted to the squared misfits) are refitted
    /// without it, and its standardized misfit `zᵢ = (rᵢ − ŷ₋ᵢ(dᵢ))/σ₋ᵢ(dᵢ)` is kept. The
    /// bound is the ⌈0.95·(n + 1)⌉-th smallest of `ŷ₋ᵢ(d) + zᵢ·σ₋ᵢ(d)`. Because every
    /// misfit is judged by a fit that did not see it, the bound is not fitted in-sample.
    /// For exchangeable verifications the jackknife+ theorem guarantees coverage of at least
    /// 90 % (1 − 2α) whatever the fit; for a stable fit it covers close to 95 %
    /// (`docs/method.md` gives the measured figures). `None` below [`MIN_BOUND_SAMPLES`].
    pub fn predicted_error_upper_m(&self, distance_m: f64) -> Option<f64> {
        let n = self.left_out.len();
        if n < MIN_BOUND_SAMPLES || !distance_m.is_finite() {
            return None;
        }
        let mut values: Vec<f64> = self
            .left_out
            .iter()
            .map(|l| l.mean.at(distance_m) + l.score * l.scale.at(distance_m))
            .collect();
        let rank = conformal_rank(n);
        let (_, kth, _) = values.select_nth_unstable_by(rank - 1, f64::total_cmp);
        let upper = *kth;
        upper.is_finite().then_some(upper)
    }

    /// The largest distance at which the predicted error stays within
    /// `required_accuracy_m`: 0 when the floor alone reaches it, infinite when the model
    /// predicts no growth.
    pub fn reuse_radius_m(&self, required_accuracy_m: f64) -> f64 {
        let e = required_accuracy_m.max(0.0);
        let room = e * e - self.k0 * self.k0;
        if room <= 0.0 {
            return 0.0;
        }
        let (p, t) = (self.k1 * self.k1, self.k2 * self.k2);
        if t > 0.0 {
            // Positive root u = d² of t·u² + p·u − room = 0, written to avoid cancellation.
            (2.0 * room / (p + (p * p + 4.0 * t * room).sqrt())).sqrt()
        } else if p > 0.0 {
            (room / p).sqrt()
        } else {
            f64::INFINITY
        }
    }
}

/// The rank of the 95 % conformal quantile among n values, ⌈0.95·(n + 1)⌉, computed in
/// integers (19·(n + 1)/20 rounded up) so that no rounding moves it.
fn conformal_rank(n: usize) -> usize {
    (19 * (n + 1)).div_ceil(20)
}

/// Fit the locality model to `(distance_m, final_error_m)` pairs, oldest first; the most
/// recent [`MAX_SAMPLES`] are used.
///
/// # Errors
/// [`LocalityError`] for no pairs, invalid pairs, or all distances zero.
pub fn fit_locality(pairs: &[(f64, f64)]) -> Result<LocalityModel, LocalityError> {
    if pairs.is_empty() {
        return Err(LocalityError::Empty);
    }
    if let Some(i) = pairs
        .iter()
        .position(|(d, r)| !(d.is_finite() && r.is_finite() && *d >= 0.0 && *r >= 0.0))
    {
        return Err(LocalityError::InvalidPair(i));
    }
    let pairs = &pairs[pairs.len().saturating_sub(MAX_SAMPLES)..];
    let squared: Vec<(f64, f64)> = pairs.iter().map(|&(d, r)| (d, r * r)).collect();
    let (mean, _) = fit_parts(pairs, &squared, None).ok_or(LocalityError::Degenerate)?;
    let n = pairs.len();
    let sse: f64 = pairs.iter().map(|&(d, r)| (r - mean.at(d)).powi(2)).sum();
    let left_out: Vec<LeftOut> = if n >= MIN_BOUND_SAMPLES {
        (0..n)
            .map(|i| {
                let (m, s) = fit_parts(pairs, &squared, Some(i))?;
                let (d, r) = pairs[i];
                let score = (r - m.at(d)) / s.at(d);
                score.is_finite().then_some(LeftOut {
                    mean: m,
                    scale: s,
                    score,
                })
            })
            // One failed refit (all other distances zero) leaves the model without a bound.
            .collect::<Option<Vec<_>>>()
            .unwrap_or_default()
    } else {
        Vec::new()
    };
    let model = LocalityModel {
        k0: mean.s.sqrt(),
        k1: mean.p.sqrt(),
        k2: mean.t.sqrt(),
        samples: n,
        rms_misfit_m: (sse / n as f64).sqrt(),
        left_out: Arc::from(left_out),
    };
    if [model.k0, model.k1, model.k2, model.rms_misfit_m]
        .iter()
        .all(|x| x.is_finite())
    {
        Ok(model)
    } else {
        Err(LocalityError::Degenerate)
    }
}

/// The model and the misfit's scale fitted without pair `skip`. `squared` holds the
/// pairs' squared errors.
fn fit_parts(
    pairs: &[(f64, f64)],
    squared: &[(f64, f64)],
    skip: Option<usize>,
) -> Option<(Quadrature, Quadrature)> {
    let mean = fit_quadrature(squared, skip)?;
    let misfits: Vec<(f64, f64)> = pairs
        .iter()
        .map(|&(d, r)| (d, (r - mean.at(d)).powi(2)))
        .collect();
    let mut scale = fit_quadrature(&misfits, skip)?;
    // A floor of a millionth of the mean squared misfit (a thousandth of its rms), so that
    // no standardized misfit divides by zero.
    let kept = misfits.len() - usize::from(skip.is_some());
    let mean_misfit2 = misfits
        .iter()
        .enumerate()
        .filter(|(i, _)| Some(*i) != skip)
        .map(|(_, m)| m.1)
        .sum::<f64>()
        / kept.max(1) as f64;
    scale.s = scale.s.max(mean_misfit2 * 1e-6).max(f64::MIN_POSITIVE);
    Some((mean, scale))
}

/// Weighted non-negative least squares of `y2 ≈ s + p·d² + t·d⁴` over the pairs
/// `(d, y2)` but `skip`, each weighted by [`local_weights`]. `None` with no pairs or all
/// distances zero.
fn fit_quadrature(pairs: &[(f64, f64)], skip: Option<usize>) -> Option<Quadrature> {
    let weights = local_weights(pairs, skip);
    let used = || {
        pairs
            .iter()
            .zip(&weights)
            .enumerate()
            .filter(move |(i, _)| Some(*i) != skip)
            .map(|(_, (p, w))| (p.0, p.1, *w))
    };
    let count = used().count();
    if count == 0 {
        return None;
    }
    // Distances in units of their rms, so that the normal matrix is well conditioned.
    let mean_u = used().map(|(d, _, _)| d * d).sum::<f64>() / count as f64;
    if !(mean_u > 0.0 && mean_u.is_finite()) {
        return None;
    }
    let mut a = Matrix3::zeros();
    let mut b = Vector3::zeros();
    for (d, y2, w) in used() {
        let u = d * d / mean_u;
        let f = Vector3::new(1.0, u, u * u);
        a += w * f * f.transpose();
        b += w * y2 * f;
    }
    let theta = nnls3(&a, &b);
    let fit = Quadrature {
        s: theta[0],
        p: theta[1] / mean_u,
        t: theta[2] / (mean_u * mean_u),
    };
    (fit.s.is_finite() && fit.p.is_finite() && fit.t.is_finite()).then_some(fit)
}

/// The weight of each pair (0 for `skip`): `1/m²`, `m` the mean `y2` of the
/// [`LOCAL_NEIGHBOURS`] pairs nearest it in distance, itself excluded. The spread of a
/// squared error grows as its square, so `1/E[y2]²` is the efficient weight; taking `E[y2]`
/// from the neighbours rather than from a previous fit leaves no feedback through which a
/// few small errors could pull the fit down onto themselves, and leaving the pair out of its
/// own mean keeps its weight independent of its value, which keeps the fit unbiased.
fn local_weights(pairs: &[(f64, f64)], skip: Option<usize>) -> Vec<f64> {
    let mut order: Vec<usize> = (0..pairs.len()).filter(|i| Some(*i) != skip).collect();
    order.sort_by(|&a, &b| pairs[a].0.total_cmp(&pairs[b].0));
    let n = order.len();
    let k = LOCAL_NEIGHBOURS.min(n.saturating_sub(1));
    let mean_y2 = order.iter().map(|&i| pairs[i].1).sum::<f64>() / n.max(1) as f64;
    let floor = (mean_y2 * 1e-6).max(f64::MIN_POSITIVE);
    let mut weights = vec![0.0; pairs.len()];
    for (rank, &i) in order.iter().enumerate() {
        if k == 0 {
            weights[i] = 1.0;
            continue;
        }
        // Widen a window about the pair's rank, taking the nearer side each step.
        let (mut lo, mut hi) = (rank, rank);
        let mut sum = 0.0;
        for _ in 0..k {
            let left = (lo > 0).then(|| pairs[i].0 - pairs[order[lo - 1]].0);
            let right = (hi + 1 < n).then(|| pairs[order[hi + 1]].0 - pairs[i].0);
            let take_left = match (left, right) {
                (Some(l), Some(r)) => l <= r,
                (l, _) => l.is_some(),
            };
            if take_left {
                lo -= 1;
                sum += pairs[order[lo]].1;
            } else {
                hi += 1;
                sum += pairs[order[hi]].1;
            }
        }
        let m = (sum / k as f64).max(floor);
        weights[i] = 1.0 / (m * m);
    }
    weights
}

/// `argmin θᵀAθ − 2bᵀθ` over `θ ≥ 0` for a positive semi-definite `A`: the best of the
/// unconstrained optima on the octant's faces (each face's free variables solved, the
/// others zero; a face whose matrix is singular is skipped, its optimum lying on a smaller
/// face). The origin is always feasible, so there is an answer.
fn nnls3(a: &Matrix3<f64>, b: &Vector3<f64>) -> Vector3<f64> {
    let mut best = (0.0, Vector3::zeros());
    for mask in 1u8..8 {
        let (mut m, mut r) = (*a, *b);
        for k in 0..3 {
            if mask & (1 << k) == 0 {
                m.row_mut(k).fill(0.0);
                m.column_mut(k).fill(0.0);
                m[(k, k)] = 1.0;
                r[k] = 0.0;
            }
        }
        let Some(chol) = m.cholesky() else { continue };
        let l = chol.l();
        // A pivot below 10⁻⁷ of its diagonal's root: the face's variables are collinear
        // to within round-off (squared: 10⁻¹⁴ of the diagonal, above f64's 2·10⁻¹⁶).
        if (0..3).any(|k| l[(k, k)] <= 1e-7 * m[(k, k)].sqrt()) {
            continue;
        }
        let theta = chol.solve(&r);
        if theta.iter().any(|x| !x.is_finite() || *x < 0.0) {
            continue;
        }
        let cost = theta.dot(&(a * theta)) - 2.0 * b.dot(&theta);
        if cost < best.0 {
            best = (cost, theta);
        }
    }
    best.1
}

/// An ordinary least-squares line `y ≈ intercept + slope·x` with its R².
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineFit {
    /// Intercept.
    pub intercept: f64,
    /// Slope.
    pub slope: f64,
    /// Coefficient of determination (1 − SSE/SST; 0 when y is constant).
    pub r2: f64,
}

/// Fit `y ≈ a + b·x` by least squares. `None` for fewer than 2 points or constant x.
pub fn fit_line(points: &[(f64, f64)]) -> Option<LineFit> {
    let n = points.len() as f64;
    if points.len() < 2 {
        return None;
    }
    let mx = points.iter().map(|p| p.0).sum::<f64>() / n;
    let my = points.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let syy: f64 = points.iter().map(|p| (p.1 - my).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let sse: f64 = points
        .iter()
        .map(|p| (p.1 - intercept - slope * p.0).powi(2))
        .sum();
    let r2 = if syy > 0.0 { 1.0 - sse / syy } else { 0.0 };
    Some(LineFit {
        intercept,
        slope,
        r2,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn exact(k0: f64, k1: f64, k2: f64) -> Vec<(f64, f64)> {
        (0..30)
            .map(|i| f64::from(i) * 0.005)
            .map(|d| {
                (
                    d,
                    (k0 * k0 + (k1 * d).powi(2) + (k2 * d * d).powi(2)).sqrt(),
                )
            })
            .collect()
    }

    #[test]
    fn recovers_a_floor_a_linear_and_a_quadratic_growth_alone_and_together() {
        for (k0, k1, k2) in [
            (0.0, 0.03, 0.0),
            (0.0, 0.0, 0.5),
            (0.0025, 0.0, 0.0),
            (0.0025, 0.02, 0.0),
            (0.001, 0.01, 0.2),
        ] {
            let m = fit_locality(&exact(k0, k1, k2)).expect("fits");
            let close = |got: f64, want: f64| (got - want).abs() <= 1e-9 * want.max(1e-3);
            assert!(
                close(m.k0, k0) && close(m.k1, k1) && close(m.k2, k2) && m.rms_misfit_m < 1e-12,
                "({k0}, {k1}, {k2}) fitted as ({}, {}, {})",
                m.k0,
                m.k1,
                m.k2
            );
        }
    }

    #[test]
    fn an_error_that_falls_with_distance_is_a_floor_with_no_growth() {
        let falling: Vec<(f64, f64)> = (1..30)
            .map(|i| f64::from(i) * 0.003)
            .map(|d| (d, 0.01 - 0.05 * d))
            .collect();
        let m = fit_locality(&falling).expect("fits");
        assert!(m.k1 == 0.0 && m.k2 == 0.0, "{m:?}");
        // With no growth the floor² is a weighted mean of the squared errors: within their
        // range, and below their plain mean, since the far, small errors weigh most.
        let ms = falling.iter().map(|p| p.1 * p.1).sum::<f64>() / falling.len() as f64;
        let least = falling.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        assert!(
            m.k0 > least && m.k0 < ms.sqrt(),
            "{} vs {}",
            m.k0,
            ms.sqrt()
        );
    }

    #[test]
    fn predicted_error_and_reuse_radius_are_inverse_and_the_floor_caps_the_radius() {
        let m = LocalityModel::from_coefficients(0.0005, 0.01, 0.2);
        let r = m.reuse_radius_m(0.001);
        assert!(
            r > 0.0 && (m.predicted_error_m(r) - 0.001).abs() < 1e-15,
            "{r}"
        );
        assert!((m.growth_m(r).powi(2) + 0.0005f64.powi(2) - 0.001f64.powi(2)).abs() < 1e-18);
        let flat = LocalityModel::from_coefficients(0.0, 0.0, 0.0);
        assert!(flat.reuse_radius_m(0.001).is_infinite());
        // A floor at or above the accuracy asked for: no distance reaches it.
        let noisy = LocalityModel::from_coefficients(0.0025, 0.02, 0.0);
        assert_eq!(noisy.reuse_radius_m(0.001), 0.0);
        assert_eq!(noisy.reuse_radius_m(0.0025), 0.0);
        assert!(noisy.predicted_error_upper_m(0.01).is_none());
    }

    #[test]
    fn the_conformal_rank_is_the_ceiling_of_95_percent_of_n_plus_1() {
        for n in 1..2000usize {
            let want = (0.95 * (n as f64 + 1.0) - 1e-9).ceil() as usize;
            assert_eq!(conformal_rank(n), want, "n = {n}");
        }
        assert_eq!(conformal_rank(19), 19);
        assert_eq!(conformal_rank(18), 19);
    }

    #[test]
    fn only_the_most_recent_pairs_are_fitted() {
        let mut pairs = vec![(0.01, 1.0); 10];
        pairs.extend(exact(0.0025, 0.02, 0.0).iter().cycle().take(MAX_SAMPLES));
        let m = fit_locality(&pairs).expect("fits");
        assert_eq!(m.samples, MAX_SAMPLES);
        assert!((m.k0 - 0.0025).abs() < 1e-12, "{m:?}");
    }

    #[test]
    fn invalid_inputs_are_refused() {
        assert_eq!(fit_locality(&[]), Err(LocalityError::Empty));
        assert_eq!(
            fit_locality(&[(0.1, f64::NAN)]),
            Err(LocalityError::InvalidPair(0))
        );
        assert_eq!(
            fit_locality(&[(0.0, 0.1), (0.0, 0.2)]),
            Err(LocalityError::Degenerate)
        );
    }

    #[test]
    fn fit_line_recovers_a_line_with_r2_one() {
        let pts: Vec<(f64, f64)> = (0..10)
            .map(|i| (f64::from(i), 2.0 + 0.5 * f64::from(i)))
            .collect();
        let f = fit_line(&pts).expect("fits");
        assert!(
            (f.intercept - 2.0).abs() < 1e-12
                && (f.slope - 0.5).abs() < 1e-12
                && (f.r2 - 1.0).abs() < 1e-12
        );
        assert!(fit_line(&[(1.0, 1.0)]).is_none());
    }
}
