//! The outlier test of a new correction vector against its neighbours: a Mahalanobis
//! distance with the vectors' covariances and the locality model's growth, held to a χ²₃
//! quantile, so that its false-alarm rate is a stated probability (`docs/method.md`).
//!
//! The arm's error is locally almost constant (EPEC paper §3), so a vector far from the
//! vectors measured near it, beyond what their noise allows, is more likely a bad
//! observation than a real change. With fewer than three neighbours the test abstains.
//!
//! (It replaces a screen by the median absolute deviation, `|c − median| / (1.4826·MAD)`
//! against 3.5: that constant is the one-dimensional one applied to three-dimensional
//! distances, so its false-alarm rate was not what 3.5 suggests, and it knew nothing of a
//! vector's own noise.)

use nalgebra::{Matrix3, Vector3};

use super::observation::mahalanobis_squared as quad;

/// Default false-alarm probability of the calibrated outlier test: one clean vector in a
/// thousand is flagged.
pub const DEFAULT_FALSE_ALARM_PROBABILITY: f64 = 0.001;

/// Fewest neighbours the calibrated test compares against; with fewer it abstains.
pub const MIN_NEIGHBOURS: usize = 3;

/// A neighbour is left out of the centre when it lies beyond this χ²₃ quantile from the
/// weighted mean of the others (with both covariances): a clean neighbour is dropped about
/// once in 10⁴ screenings, a grossly wrong one always.
const NEIGHBOUR_CUT_PROBABILITY: f64 = 1e-4;

/// The neighbours' scatter is taken as a sign of unmodelled variation, and every
/// covariance scaled by it, only when it exceeds the χ² quantile of this probability for
/// its degrees of freedom: so clean neighbours (whose scatter passes it 99 % of the time)
/// leave the false-alarm rate at its setting.
const SCATTER_INFLATION_PROBABILITY: f64 = 0.01;

/// A neighbouring vector as the calibrated test sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Neighbour {
    /// Its correction, metres.
    pub correction_m: Vector3<f64>,
    /// Its covariance, m².
    pub covariance_m2: Matrix3<f64>,
    /// Distance from its anchor to the new vector's, metres.
    pub distance_m: f64,
}

/// How the calibrated test judges.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibratedSettings {
    /// Probability that a clean vector is flagged, in (0, 0.5).
    pub false_alarm_probability: f64,
    /// The locality model's growth `√(k1²d² + k2²d⁴)` (metres, d in metres): how much
    /// the field itself may differ between the new vector's anchor and a neighbour's.
    pub growth: Option<(f64, f64)>,
}

impl Default for CalibratedSettings {
    fn default() -> Self {
        CalibratedSettings {
            false_alarm_probability: DEFAULT_FALSE_ALARM_PROBABILITY,
            growth: None,
        }
    }
}

/// The outcome of the calibrated test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibratedOutlierTest {
    /// The neighbours' robust centre, metres.
    pub centre_m: Vector3<f64>,
    /// `(c − centre)ᵀ·Σ⁻¹·(c − centre)` with Σ the combined covariance; `None` when the
    /// test abstained.
    pub mahalanobis_squared: Option<f64>,
    /// The χ²₃ quantile it is held to.
    pub threshold: f64,
    /// The factor every covariance was scaled by for the neighbours' excess scatter (1
    /// when their scatter is what their covariances say).
    pub scatter_inflation: f64,
    /// True when the distance exceeds the threshold.
    pub is_outlier: bool,
    /// Neighbours in the centre.
    pub neighbours_used: usize,
    /// Neighbours left out as themselves outlying.
    pub neighbours_dropped: usize,
}

/// Why the calibrated test could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OutlierError {
    /// A setting is out of range.
    #[error("invalid outlier-test setting: {0}")]
    InvalidSetting(&'static str),
}

fn chi2_quantile(dof: f64, p: f64) -> f64 {
    use statrs::distribution::{ChiSquared, ContinuousCDF};
    ChiSquared::new(dof).map_or(f64::INFINITY, |d| d.inverse_cdf(p))
}

/// The calibrated outlier test (`docs/method.md`): the new vector `c` (covariance `Σ_c`)
/// against the robust centre of its neighbours, by the Mahalanobis distance with the
/// combined covariance, held to the χ²₃ quantile of `1 − false_alarm_probability`.
///
/// Each neighbour's covariance is widened by the field's own variation at its distance
/// (`g(d)²/3` per axis, `g` the locality growth). Neighbours are screened one out at a
/// time: the one farthest from the weighted mean of the others goes while that distance is
/// beyond the 1 − 10⁻⁴ χ²₃ quantile. The centre is the inverse-covariance weighted mean of
/// the rest, whose covariance `(Σ Σᵢ⁻¹)⁻¹` is exact for clean neighbours. When the neighbours'
/// scatter about the centre exceeds the 99 % quantile of its χ² (3·(k − 1) degrees of
/// freedom), every covariance is scaled by the observed ratio. For a clean vector and
/// clean neighbours the distance is then χ²₃-distributed and the false-alarm rate is the
/// setting's.
///
/// # Errors
/// [`OutlierError::InvalidSetting`] for a false-alarm probability outside (0, 0.5) or a
/// negative or non-finite growth.
pub fn calibrated_outlier_test(
    candidate_m: &Vector3<f64>,
    candidate_cov_m2: &Matrix3<f64>,
    neighbours: &[Neighbour],
    settings: &CalibratedSettings,
) -> Result<CalibratedOutlierTest, OutlierError> {
    let p = settings.false_alarm_probability;
    if !(p > 0.0 && p < 0.5) {
        return Err(OutlierError::InvalidSetting(
            "false_alarm_probability must be in (0, 0.5)",
        ));
    }
    if let Some((k1, k2)) = settings.growth
        && !(k1.is_finite() && k2.is_finite() && k1 >= 0.0 && k2 >= 0.0)
    {
        return Err(OutlierError::InvalidSetting(
            "the locality growth must be finite and non-negative",
        ));
    }
    let threshold = chi2_quantile(3.0, 1.0 - p);
    let abstain = |centre_m, used, dropped| CalibratedOutlierTest {
        centre_m,
        mahalanobis_squared: None,
        threshold,
        scatter_inflation: 1.0,
        is_outlier: false,
        neighbours_used: used,
        neighbours_dropped: dropped,
    };
    let widened: Vec<(Vector3<f64>, Matrix3<f64>)> = neighbours
        .iter()
        .filter(|n| n.correction_m.iter().all(|x| x.is_finite()))
        .map(|n| {
            let g2 = settings.growth.map_or(0.0, |(k1, k2)| {
                (k1 * n.distance_m).powi(2) + (k2 * n.distance_m.powi(2)).powi(2)
            });
            (
                n.correction_m,
                n.covariance_m2 + Matrix3::identity() * (g2 / 3.0),
            )
        })
        .collect();
    if widened.len() < MIN_NEIGHBOURS {
        return Ok(abstain(Vector3::zeros(), widened.len(), 0));
    }
    // Leave-one-out screening: each neighbour against the weighted mean of the others
    // (for clean neighbours exactly χ²₃ with Σᵢ plus that mean's covariance); the worst
    // beyond the cut goes, and the screening repeats on the rest.
    let cut = chi2_quantile(3.0, 1.0 - NEIGHBOUR_CUT_PROBABILITY);
    let mut kept: Vec<(Vector3<f64>, Matrix3<f64>, Matrix3<f64>)> = widened
        .iter()
        .filter_map(|(c, cov)| cov.try_inverse().map(|inv| (*c, *cov, inv)))
        .collect();
    let centre = |set: &[(Vector3<f64>, Matrix3<f64>, Matrix3<f64>)]| {
        let info = set.iter().fold(Matrix3::zeros(), |a, (_, _, inv)| a + inv);
        let w = set
            .iter()
            .fold(Vector3::zeros(), |a, (c, _, inv)| a + inv * c);
        info.try_inverse().map(|cov| (cov * w, cov))
    };
    loop {
        if kept.len() < MIN_NEIGHBOURS {
            let dropped = widened.len() - kept.len();
            let at = centre(&kept).map_or(Vector3::zeros(), |(m, _)| m);
            return Ok(abstain(at, kept.len(), dropped));
        }
        let mut worst: Option<(usize, f64)> = None;
        for i in 0..kept.len() {
            let others: Vec<_> = kept
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, x)| *x)
                .collect();
            let Some((m, cov)) = centre(&others) else {
                continue;
            };
            let d2 = quad(&(kept[i].0 - m), &(kept[i].1 + cov)).unwrap_or(f64::INFINITY);
            if worst.is_none_or(|(_, w)| d2 > w) {
                worst = Some((i, d2));
            }
        }
        match worst {
            Some((i, d2)) if d2 > cut => {
                kept.remove(i);
            }
            _ => break,
        }
    }
    let dropped = widened.len() - kept.len();
    let Some((centre_m, centre_cov)) = centre(&kept) else {
        return Ok(abstain(Vector3::zeros(), kept.len(), dropped));
    };
    let scatter: f64 = kept
        .iter()
        .filter_map(|(c, cov, _)| quad(&(c - centre_m), cov))
        .sum();
    let dof = 3.0 * (kept.len() as f64 - 1.0);
    let scatter_inflation = if scatter > chi2_quantile(dof, 1.0 - SCATTER_INFLATION_PROBABILITY) {
        scatter / dof
    } else {
        1.0
    };
    let combined = (candidate_cov_m2 + centre_cov) * scatter_inflation;
    let d2 = quad(&(candidate_m - centre_m), &combined);
    Ok(CalibratedOutlierTest {
        centre_m,
        mahalanobis_squared: d2,
        threshold,
        scatter_inflation,
        is_outlier: d2.is_some_and(|d| d > threshold),
        neighbours_used: kept.len(),
        neighbours_dropped: dropped,
    })
}
