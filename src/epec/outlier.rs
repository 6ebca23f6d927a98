//! Outlier tests of a new correction vector against its neighbours.
//!
//! [`calibrated_outlier_test`] is the service's: a Mahalanobis distance with the vectors'
//! covariances and the locality model's growth, held to a χ²₃ quantile, so that its
//! false-alarm rate is a stated probability. [`outlier_test`] is the older screen by the
//! median absolute deviation (Hampel's robust z-score, Iglewicz & Hoaglin 1993:
//! `|x − median| / (1.4826·MAD) > 3.5`), kept for vectors without covariances; its
//! constant is the one-dimensional one applied to three-dimensional distances, so its
//! false-alarm rate is not what 3.5 suggests.
//!
//! The arm's error is locally almost constant (EPEC paper §3), so a vector far from the
//! vectors measured near it is more likely a bad observation (Mars attempt 2, Table 3) than
//! a real change. With fewer than three neighbours there is no robust spread: the test
//! abstains.

use nalgebra::{Matrix3, Vector3};

/// Default robust z-score above which a vector is an outlier.
pub const DEFAULT_OUTLIER_THRESHOLD: f64 = 3.5;

/// Default floor on the MAD, metres: neighbours that agree to the micrometre must not make
/// a 0.1 mm difference an outlier; stereo noise alone is about this size at hazcam range.
pub const DEFAULT_MIN_MAD_M: f64 = 0.0005;

/// The outcome of the test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutlierTest {
    /// Component-wise median of the neighbours' vectors, metres.
    pub median_m: Vector3<f64>,
    /// Median of the neighbours' distances from that median, metres (before the floor).
    pub mad_m: f64,
    /// `|c − median| / (1.4826·max(MAD, floor))`; `None` with fewer than 3 neighbours.
    pub score: Option<f64>,
    /// True when the score exceeds the threshold.
    pub is_outlier: bool,
    /// How many neighbours were compared.
    pub neighbours: usize,
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// Test `candidate_m` against `neighbours_m`.
pub fn outlier_test(
    candidate_m: &Vector3<f64>,
    neighbours_m: &[Vector3<f64>],
    threshold: f64,
    min_mad_m: f64,
) -> OutlierTest {
    let n = neighbours_m.len();
    if n == 0 {
        return OutlierTest {
            median_m: Vector3::zeros(),
            mad_m: 0.0,
            score: None,
            is_outlier: false,
            neighbours: 0,
        };
    }
    let mut med = Vector3::zeros();
    for k in 0..3 {
        let mut comp: Vec<f64> = neighbours_m.iter().map(|v| v[k]).collect();
        med[k] = median(&mut comp);
    }
    let mut dev: Vec<f64> = neighbours_m.iter().map(|v| (v - med).norm()).collect();
    let mad = median(&mut dev);
    let score = (n >= 3).then(|| (candidate_m - med).norm() / (1.4826 * mad.max(min_mad_m)));
    OutlierTest {
        median_m: med,
        mad_m: mad,
        score,
        is_outlier: score.is_some_and(|s| s > threshold),
        neighbours: n,
    }
}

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
    /// The locality model's residual growth `k1·d + k2·d²` (metres, d in metres): how much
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

fn quad(v: &Vector3<f64>, cov: &Matrix3<f64>) -> Option<f64> {
    let ch = cov.cholesky()?;
    Some(v.dot(&ch.solve(v)))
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
            let g = settings.growth.map_or(0.0, |(k1, k2)| {
                k1 * n.distance_m + k2 * n.distance_m.powi(2)
            });
            (
                n.correction_m,
                n.covariance_m2 + Matrix3::identity() * (g * g / 3.0),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_vector_far_from_consistent_neighbours_is_an_outlier() {
        let mm = 0.001;
        let neighbours = [
            Vector3::new(-5.0, -4.7, -1.0) * mm,
            Vector3::new(-5.2, -4.5, -1.2) * mm,
            Vector3::new(-4.8, -4.9, -0.9) * mm,
            Vector3::new(-5.1, -4.6, -1.1) * mm,
        ];
        let t = outlier_test(
            &(Vector3::new(-5.0, -4.6, -1.0) * mm),
            &neighbours,
            3.5,
            0.0005,
        );
        assert!(!t.is_outlier, "{t:?}");
        let t = outlier_test(
            &(Vector3::new(-9.0, -0.6, -7.0) * mm),
            &neighbours,
            3.5,
            0.0005,
        );
        assert!(t.is_outlier, "{t:?}");
    }

    #[test]
    fn the_test_abstains_with_fewer_than_three_neighbours() {
        let t = outlier_test(
            &Vector3::new(1.0, 0.0, 0.0),
            &[Vector3::zeros(), Vector3::zeros()],
            3.5,
            0.0005,
        );
        assert!(t.score.is_none() && !t.is_outlier);
    }

    #[test]
    fn the_mad_floor_keeps_tiny_differences_from_counting() {
        let same = [Vector3::new(0.001, 0.0, 0.0); 5];
        let t = outlier_test(&Vector3::new(0.0011, 0.0, 0.0), &same, 3.5, 0.0005);
        assert!(!t.is_outlier);
        // Distance 0.1 mm over a floor of 0.5 mm·1.4826.
        assert!((t.score.expect("scored") - 0.0001 / (1.4826 * 0.0005)).abs() < 1e-9);
    }
}
