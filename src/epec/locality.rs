//! How far a correction vector can be reused: `residual ≈ k1·d + k2·d²` with `k1, k2 ≥ 0`
//! (EPEC paper §5–6: residual error after reuse at distance d grows linearly for arm-model
//! errors and quadratically for camera-intrinsic errors).
//!
//! The fit is a two-variable non-negative least squares, solved exactly by checking the
//! unconstrained optimum and, if it leaves the feasible quadrant, the two one-variable
//! optima on its edges (the KKT conditions of a convex quadratic in two variables).

use thiserror::Error;

/// A fitted locality model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalityModel {
    /// Linear growth, metres of residual per metre of distance.
    pub k1: f64,
    /// Quadratic growth, metres of residual per square metre.
    pub k2: f64,
    /// Number of (distance, residual) pairs fitted.
    pub samples: usize,
    /// Root-mean-square misfit of the model, metres.
    pub rms_misfit_m: f64,
    /// The misfit's scale against distance, `|r − ŷ| ≈ a + b·d` (`a, b ≥ 0`; metres and
    /// metres per metre).
    pub misfit_scale: (f64, f64),
    /// The 95 % conformal quantile of `(r − ŷ)/(a + b·d)`; `None` below
    /// [`MIN_BOUND_SAMPLES`].
    pub bound_quantile: Option<f64>,
}

/// Fewest pairs for a 95 % bound: the conformal quantile is the ⌈0.95·(n + 1)⌉-th smallest
/// standardized misfit, which exists for n ≥ 19.
pub const MIN_BOUND_SAMPLES: usize = 19;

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
    /// Predicted residual of reusing a vector at distance `distance_m`, metres.
    pub fn predicted_error_m(&self, distance_m: f64) -> f64 {
        self.k1 * distance_m + self.k2 * distance_m * distance_m
    }

    /// The 95 % upper prediction bound for the residual of one new reuse at
    /// `distance_m`: `ŷ(d) + q·(a + b·d)`, where `a + b·d` is the misfit's scale fitted to
    /// `|r − ŷ|` against distance (the scatter grows with distance as the residual does)
    /// and `q` the conformal quantile of the standardized misfits (`docs/method.md`).
    /// `None` with fewer than [`MIN_BOUND_SAMPLES`] samples.
    pub fn predicted_error_upper_m(&self, distance_m: f64) -> Option<f64> {
        let q = self.bound_quantile?;
        let (a, b) = self.misfit_scale;
        let upper = self.predicted_error_m(distance_m) + q * (a + b * distance_m);
        upper.is_finite().then_some(upper)
    }

    /// The largest distance at which the predicted residual stays within
    /// `required_accuracy_m`; infinite when the model predicts no growth.
    pub fn reuse_radius_m(&self, required_accuracy_m: f64) -> f64 {
        let e = required_accuracy_m.max(0.0);
        if self.k2 > 0.0 {
            // Positive root of k2·d² + k1·d − e = 0, written to avoid cancellation.
            2.0 * e / (self.k1 + (self.k1 * self.k1 + 4.0 * self.k2 * e).sqrt())
        } else if self.k1 > 0.0 {
            e / self.k1
        } else {
            f64::INFINITY
        }
    }
}

/// Fit `residual ≈ k1·d + k2·d²`, `k1, k2 ≥ 0`, to `(distance_m, residual_m)` pairs.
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
    // Normal equations in (k1, k2) with regressors d and d².
    let (mut s11, mut s12, mut s22, mut b1, mut b2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for &(d, r) in pairs {
        let d2 = d * d;
        s11 += d * d;
        s12 += d * d2;
        s22 += d2 * d2;
        b1 += d * r;
        b2 += d2 * r;
    }
    if s11 == 0.0 {
        return Err(LocalityError::Degenerate);
    }
    let sse = |k1: f64, k2: f64| -> f64 {
        pairs
            .iter()
            .map(|&(d, r)| (r - k1 * d - k2 * d * d).powi(2))
            .sum()
    };
    let mut candidates = vec![(b1 / s11, 0.0), (0.0, b2 / s22), (0.0, 0.0)];
    let det = s11 * s22 - s12 * s12;
    if det > 1e-300 * s11 * s22 {
        candidates.push(((b1 * s22 - b2 * s12) / det, (b2 * s11 - b1 * s12) / det));
    }
    let (k1, k2) = candidates
        .into_iter()
        .filter(|(a, b)| *a >= 0.0 && *b >= 0.0 && a.is_finite() && b.is_finite())
        .min_by(|x, y| sse(x.0, x.1).total_cmp(&sse(y.0, y.1)))
        .unwrap_or((0.0, 0.0));
    // The misfit's scale: |r − ŷ| against d by least squares, clamped to a, b ≥ 0, with a
    // floor of a thousandth of the mean misfit so that no standardized misfit divides by 0.
    let abs: Vec<(f64, f64)> = pairs
        .iter()
        .map(|&(d, r)| (d, (r - k1 * d - k2 * d * d).abs()))
        .collect();
    let mean_abs = abs.iter().map(|p| p.1).sum::<f64>() / abs.len() as f64;
    let (a, b) = match fit_line(&abs) {
        Some(l) if l.slope >= 0.0 && l.intercept >= 0.0 => (l.intercept, l.slope),
        Some(LineFit { slope, .. }) if slope >= 0.0 => {
            // A negative intercept: the line through the origin instead.
            let sdd: f64 = abs.iter().map(|p| p.0 * p.0).sum();
            let sdr: f64 = abs.iter().map(|p| p.0 * p.1).sum();
            (0.0, if sdd > 0.0 { sdr / sdd } else { 0.0 })
        }
        _ => (mean_abs, 0.0),
    };
    let a = a.max(mean_abs * 1e-3).max(f64::MIN_POSITIVE);
    let bound_quantile = (pairs.len() >= MIN_BOUND_SAMPLES).then(|| {
        let mut z: Vec<f64> = pairs
            .iter()
            .map(|&(d, r)| (r - k1 * d - k2 * d * d) / (a + b * d))
            .collect();
        z.sort_by(f64::total_cmp);
        let rank = (0.95 * (pairs.len() as f64 + 1.0)).ceil() as usize;
        z[rank.min(z.len()) - 1]
    });
    Ok(LocalityModel {
        k1,
        k2,
        samples: pairs.len(),
        rms_misfit_m: (sse(k1, k2) / pairs.len() as f64).sqrt(),
        misfit_scale: (a, b),
        bound_quantile,
    })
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

    #[test]
    fn recovers_a_pure_linear_and_a_pure_quadratic_trend() {
        let lin: Vec<(f64, f64)> = (0..20)
            .map(|i| f64::from(i) * 0.01)
            .map(|d| (d, 0.03 * d))
            .collect();
        let m = fit_locality(&lin).expect("fits");
        assert!((m.k1 - 0.03).abs() < 1e-12 && m.k2.abs() < 1e-10);
        let quad: Vec<(f64, f64)> = (0..20)
            .map(|i| f64::from(i) * 0.01)
            .map(|d| (d, 0.5 * d * d))
            .collect();
        let m = fit_locality(&quad).expect("fits");
        assert!(m.k1.abs() < 1e-10 && (m.k2 - 0.5).abs() < 1e-9);
    }

    #[test]
    fn recovers_a_mixed_trend_and_clamps_negative_coefficients_to_zero() {
        let mixed: Vec<(f64, f64)> = (1..30)
            .map(|i| f64::from(i) * 0.01)
            .map(|d| (d, 0.01 * d + 0.2 * d * d))
            .collect();
        let m = fit_locality(&mixed).expect("fits");
        assert!((m.k1 - 0.01).abs() < 1e-10 && (m.k2 - 0.2).abs() < 1e-9);
        // A decreasing quadratic part must not give k2 < 0.
        let concave: Vec<(f64, f64)> = (1..30)
            .map(|i| f64::from(i) * 0.01)
            .map(|d| (d, 0.05 * d - 0.1 * d * d))
            .collect();
        let m = fit_locality(&concave).expect("fits");
        assert!(m.k1 > 0.0 && m.k2 == 0.0);
    }

    #[test]
    fn predicted_error_and_reuse_radius_are_inverse() {
        let m = LocalityModel {
            k1: 0.01,
            k2: 0.2,
            samples: 1,
            rms_misfit_m: 0.0,
            misfit_scale: (0.0, 0.0),
            bound_quantile: None,
        };
        let r = m.reuse_radius_m(0.001);
        assert!((m.predicted_error_m(r) - 0.001).abs() < 1e-15);
        let flat = LocalityModel {
            k1: 0.0,
            k2: 0.0,
            samples: 1,
            rms_misfit_m: 0.0,
            misfit_scale: (0.0, 0.0),
            bound_quantile: None,
        };
        assert!(flat.reuse_radius_m(0.001).is_infinite());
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
