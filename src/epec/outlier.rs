//! The outlier test of a new correction vector against its neighbours: a Mahalanobis
//! distance with the vectors' covariances and the correction field's own variation, held
//! to a χ²₃ quantile, so that its false-alarm rate is a stated probability
//! (`docs/method.md`).
//!
//! The arm's error is locally almost constant (EPEC paper §3), so a vector far from the
//! vectors measured near it, beyond what their noise and the field's variation allow, is
//! more likely a bad observation than a real change. With fewer than three neighbours the
//! test abstains.
//!
//! The field is smooth: neighbours on one side of the new vector share most of their
//! offset from it, so averaging them does not average that offset away. The test models
//! the field by its structure function `G(h) = E|f(x + h) − f(x)|²` ([`FieldVariation`]):
//! the neighbours' offsets from the new vector's field value then have the covariance
//! `(G(hᵢ) + G(hⱼ) − G(hᵢⱼ))/6` per axis (the variogram identity), and the centre is the
//! generalized least-squares (kriging) estimate of the field at the new vector's anchor,
//! with its exact covariance. Treating the offsets as independent, as the test once did,
//! flagged 0.5 % of clean vectors instead of 0.1 % when neighbours shared an offset, and
//! 8 % before any locality model existed (no variation at all).
//!
//! (It replaces a screen by the median absolute deviation, `|c − median| / (1.4826·MAD)`
//! against 3.5: that constant is the one-dimensional one applied to three-dimensional
//! distances, so its false-alarm rate was not what 3.5 suggests, and it knew nothing of a
//! vector's own noise.)

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use super::observation::mahalanobis_squared as quad;

/// Default false-alarm probability of the calibrated outlier test: one clean vector in a
/// thousand is flagged.
pub const DEFAULT_FALSE_ALARM_PROBABILITY: f64 = 0.001;

/// Fewest neighbours the calibrated test compares against; with fewer it abstains.
pub const MIN_NEIGHBOURS: usize = 3;

/// Most neighbours the test uses, the nearest: beyond a couple of dozen the far ones add
/// little to the centre, and the work grows as their cube.
pub const MAX_NEIGHBOURS: usize = 25;

/// The field's growth assumed before a rover has a locality model, metres of change per
/// metre: the linear growth the EPEC paper's simulation measures at its Table 1 level-2
/// errors of arm and cameras together (All2, 137.6 mm/m; `docs/simulation.md`). A real
/// field smoother than that makes the test conservative until the locality model takes
/// over; one rougher than All2 would make it alarm more often than its setting.
pub const PRIOR_GROWTH_PER_M: f64 = 0.14;

/// A neighbour is left out of the centre when its leave-one-out residual lies beyond this
/// χ²₃ quantile: a clean neighbour is dropped about once in 10⁴ screenings, a grossly wrong
/// one always.
const NEIGHBOUR_CUT_PROBABILITY: f64 = 1e-4;

/// The neighbours' scatter is taken as a sign of unmodelled variation, and every
/// covariance scaled by it, only when it exceeds the χ² quantile of this probability for
/// its degrees of freedom: so clean neighbours (whose scatter passes it 99 % of the time)
/// leave the false-alarm rate at its setting.
const SCATTER_INFLATION_PROBABILITY: f64 = 0.01;

/// How the correction field varies with separation: its structure function
/// `G(h) = E|f(x + h) − f(x)|²`, m², summed over the three axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FieldVariation {
    /// A field with a Gaussian correlation of length `length_m` and `rms_per_axis_m` per
    /// axis: `G(h) = 6σ²(1 − exp(−h²/(2ℓ²)))`, about `(3σ²/ℓ²)·h²` at small h.
    Gaussian {
        /// Rms of the field per axis, metres.
        rms_per_axis_m: f64,
        /// Correlation length, metres.
        length_m: f64,
    },
    /// Values independent from place to place, `rms_per_axis_m` per axis:
    /// `G(h) = 6σ²` for any `h > 0`.
    Independent {
        /// Rms of the field per axis, metres.
        rms_per_axis_m: f64,
    },
}

/// The correlation length of the field a growth stands for ([`FieldVariation::from_growth`]):
/// the arm's own scale (its links are about half a metre), over which joint and link
/// errors change the tool's error.
pub const GROWTH_LENGTH_M: f64 = 0.5;

/// The distance up to which [`FieldVariation::from_growth`] matches a growth: the service's
/// 10 cm neighbourhood.
const GROWTH_MATCH_M: f64 = 0.1;

impl FieldVariation {
    /// The field assumed before a locality model exists: the growth
    /// [`PRIOR_GROWTH_PER_M`] as [`FieldVariation::from_growth`] makes it.
    pub const PRIOR: FieldVariation = FieldVariation::Gaussian {
        // k·ℓ/√3, ℓ = GROWTH_LENGTH_M (√3 written out: `sqrt` is not const).
        rms_per_axis_m: PRIOR_GROWTH_PER_M * GROWTH_LENGTH_M / 1.732_050_807_568_877_2,
        length_m: GROWTH_LENGTH_M,
    };

    /// The field a locality model's growth `G(h) = k1²h² + k2²h⁴` stands for: a Gaussian
    /// field of correlation length [`GROWTH_LENGTH_M`] whose `G` grows as `k²h²` at small
    /// h, `k² = k1² + k2²·(0.1 m)²`, so that it is at least the growth up to the 10 cm
    /// neighbourhood. Taken literally, `k1²h²` alone would be an exactly linear field, one
    /// that leaves no room for the curvature every real field has (a field with
    /// 0.14 m/m of growth over half a metre bends by about a millimetre over 10 cm, as
    /// much as the stereo noise across the range), and `h⁴` growth is not a valid
    /// variogram at all.
    pub fn from_growth(k1: f64, k2: f64) -> FieldVariation {
        let k = (k1 * k1 + (k2 * GROWTH_MATCH_M).powi(2)).sqrt();
        FieldVariation::Gaussian {
            rms_per_axis_m: k * GROWTH_LENGTH_M / 3f64.sqrt(),
            length_m: GROWTH_LENGTH_M,
        }
    }

    /// `G(h)`, m².
    pub fn structure_m2(&self, h_m: f64) -> f64 {
        match *self {
            FieldVariation::Gaussian {
                rms_per_axis_m,
                length_m,
            } => {
                6.0 * rms_per_axis_m.powi(2)
                    * -(-(h_m * h_m) / (2.0 * length_m * length_m)).exp_m1()
            }
            FieldVariation::Independent { rms_per_axis_m } => {
                if h_m > 0.0 {
                    6.0 * rms_per_axis_m.powi(2)
                } else {
                    0.0
                }
            }
        }
    }

    fn is_valid(&self) -> bool {
        let ok = |x: f64| x.is_finite() && x >= 0.0;
        match *self {
            FieldVariation::Gaussian {
                rms_per_axis_m,
                length_m,
            } => ok(rms_per_axis_m) && length_m.is_finite() && length_m > 0.0,
            FieldVariation::Independent { rms_per_axis_m } => ok(rms_per_axis_m),
        }
    }
}

/// A neighbouring vector as the calibrated test sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Neighbour {
    /// Its correction, metres.
    pub correction_m: Vector3<f64>,
    /// Its covariance, m².
    pub covariance_m2: Matrix3<f64>,
    /// Its anchor minus the new vector's, metres.
    pub offset_m: Vector3<f64>,
}

/// How the calibrated test judges.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibratedSettings {
    /// Probability that a clean vector is flagged, in (0, 0.5).
    pub false_alarm_probability: f64,
    /// How the field varies between anchors: the locality model's growth
    /// ([`FieldVariation::from_growth`]), or [`FieldVariation::PRIOR`] before there is one;
    /// `None` for a field taken as constant.
    pub field: Option<FieldVariation>,
}

impl Default for CalibratedSettings {
    fn default() -> Self {
        CalibratedSettings {
            false_alarm_probability: DEFAULT_FALSE_ALARM_PROBABILITY,
            field: Some(FieldVariation::PRIOR),
        }
    }
}

/// The outcome of the calibrated test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibratedOutlierTest {
    /// The neighbours' estimate of the field at the new vector's anchor, metres.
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

/// The kriging of a set of neighbours: the field's estimate at the new vector's anchor,
/// its covariance, each neighbour's leave-one-out residual χ² and the set's scatter χ².
struct Kriging {
    centre_m: Vector3<f64>,
    centre_cov: Matrix3<f64>,
    loo_d2: Vec<f64>,
    scatter: f64,
}

/// The covariance of the neighbours' offsets from the field at the new anchor, per axis:
/// `Γᵢⱼ = (G(hᵢ) + G(hⱼ) − G(hᵢⱼ))/6`, projected onto the positive semi-definite matrices
/// (round-off can leave it a little indefinite).
fn offset_covariance(set: &[Neighbour], field: Option<&FieldVariation>) -> DMatrix<f64> {
    let k = set.len();
    let Some(field) = field else {
        return DMatrix::zeros(k, k);
    };
    let g0: Vec<f64> = set
        .iter()
        .map(|n| field.structure_m2(n.offset_m.norm()))
        .collect();
    let gamma = DMatrix::from_fn(k, k, |i, j| {
        let gij = field.structure_m2((set[i].offset_m - set[j].offset_m).norm());
        (g0[i] + g0[j] - gij) / 6.0
    });
    let eig = gamma.symmetric_eigen();
    let clipped = eig.eigenvalues.map(|l| l.max(0.0));
    &eig.eigenvectors * DMatrix::from_diagonal(&clipped) * eig.eigenvectors.transpose()
}

/// Generalized least squares of the field at the new anchor from `set`, whose offsets
/// have covariance `gamma` (per axis; the three axes alike and independent). With the
/// neighbours' total covariance `C = diag(Σᵢ) + Γ ⊗ I₃` and `Q = C⁻¹`: the centre's
/// information is `U = Σᵢⱼ Qᵢⱼ` and the centre `U⁻¹ Σᵢⱼ Qᵢⱼ cⱼ`. With
/// `P = Q − Q𝟙U⁻¹𝟙ᵀQ`, the leave-one-out residual of neighbour j is `Pⱼⱼ⁻¹(Pc)ⱼ` with
/// covariance `Pⱼⱼ⁻¹` (Dubrule's cross-validation identity), and `cᵀPc` is the scatter,
/// χ² with `3(k − 1)` degrees of freedom. `None` when a matrix is singular.
fn krige(set: &[Neighbour], gamma: &DMatrix<f64>) -> Option<Kriging> {
    let k = set.len();
    let n = 3 * k;
    let mut c = DMatrix::zeros(n, n);
    let mut values = DVector::zeros(n);
    for (i, a) in set.iter().enumerate() {
        c.view_mut((3 * i, 3 * i), (3, 3))
            .copy_from(&a.covariance_m2);
        values.rows_mut(3 * i, 3).copy_from(&a.correction_m);
        for j in 0..k {
            for axis in 0..3 {
                c[(3 * i + axis, 3 * j + axis)] += gamma[(i, j)];
            }
        }
    }
    let q = c.cholesky()?.inverse();
    // Q𝟙: the sum of each block row of Q, an n × 3 matrix.
    let mut q1 = DMatrix::zeros(n, 3);
    for j in 0..k {
        q1 += q.columns(3 * j, 3);
    }
    let mut u = Matrix3::zeros();
    for i in 0..k {
        u += q1.fixed_view::<3, 3>(3 * i, 0);
    }
    let centre_cov = u.try_inverse()?;
    let qc = &q * &values;
    let mut sum_qc = Vector3::zeros();
    for i in 0..k {
        sum_qc += qc.fixed_rows::<3>(3 * i);
    }
    let centre_m = centre_cov * sum_qc;
    let u_inv = DMatrix::from_iterator(3, 3, centre_cov.iter().copied());
    let p = &q - &q1 * &u_inv * q1.transpose();
    let pc = &p * &values;
    let loo_d2 = (0..k)
        .map(|j| {
            let block: Matrix3<f64> = p.fixed_view::<3, 3>(3 * j, 3 * j).into_owned();
            let r: Vector3<f64> = pc.fixed_rows::<3>(3 * j).into_owned();
            // (Pc)ⱼᵀ·Pⱼⱼ⁻¹·(Pc)ⱼ: the residual Pⱼⱼ⁻¹(Pc)ⱼ against its covariance Pⱼⱼ⁻¹.
            block
                .try_inverse()
                .map_or(f64::INFINITY, |inv| r.dot(&(inv * r)))
        })
        .collect();
    let scatter = values.dot(&pc);
    let finite = centre_m
        .iter()
        .chain(centre_cov.iter())
        .all(|x| x.is_finite());
    (finite && scatter.is_finite()).then_some(Kriging {
        centre_m,
        centre_cov,
        loo_d2,
        scatter,
    })
}

/// The calibrated outlier test (`docs/method.md`): the new vector `c` (covariance `Σ_c`)
/// against the neighbours' estimate of the field at its anchor, by the Mahalanobis
/// distance with the combined covariance, held to the χ²₃ quantile of
/// `1 − false_alarm_probability`.
///
/// The nearest [`MAX_NEIGHBOURS`] are used. Their offsets from the new vector's field
/// value are correlated as the field's structure function says; the centre is their
/// generalized least-squares estimate, whose covariance is exact for clean neighbours.
/// Neighbours are screened one out at a time: the one whose leave-one-out residual is
/// largest goes while it is beyond the 1 − 10⁻⁴ χ²₃ quantile. When the neighbours'
/// scatter exceeds the 99 % quantile of its χ² (3·(k − 1) degrees of freedom), every
/// covariance is scaled by the observed ratio. For a clean vector, clean neighbours and
/// a field whose structure function is the one given, the distance is then
/// χ²₃-distributed and the false-alarm rate is the setting's.
///
/// # Errors
/// [`OutlierError::InvalidSetting`] for a false-alarm probability outside (0, 0.5) or an
/// invalid field variation.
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
    if settings.field.is_some_and(|f| !f.is_valid()) {
        return Err(OutlierError::InvalidSetting(
            "the field variation must be finite and non-negative (a positive length)",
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
    let mut usable: Vec<Neighbour> = neighbours
        .iter()
        .filter(|n| {
            n.correction_m
                .iter()
                .chain(n.covariance_m2.iter())
                .chain(n.offset_m.iter())
                .all(|x| x.is_finite())
                && n.covariance_m2.cholesky().is_some()
        })
        .copied()
        .collect();
    usable.sort_by(|a, b| a.offset_m.norm().total_cmp(&b.offset_m.norm()));
    usable.truncate(MAX_NEIGHBOURS);
    if usable.len() < MIN_NEIGHBOURS {
        return Ok(abstain(Vector3::zeros(), usable.len(), 0));
    }
    let field = settings.field.as_ref();
    // Leave-one-out screening: the worst residual beyond the cut goes, and the kriging
    // repeats on the rest.
    let cut = chi2_quantile(3.0, 1.0 - NEIGHBOUR_CUT_PROBABILITY);
    let mut kept = usable.clone();
    let fit = loop {
        if kept.len() < MIN_NEIGHBOURS {
            let dropped = usable.len() - kept.len();
            return Ok(abstain(Vector3::zeros(), kept.len(), dropped));
        }
        let Some(fit) = krige(&kept, &offset_covariance(&kept, field)) else {
            let dropped = usable.len() - kept.len();
            return Ok(abstain(Vector3::zeros(), kept.len(), dropped));
        };
        let worst = fit
            .loo_d2
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(i, d2)| (i, *d2));
        match worst {
            Some((i, d2)) if d2 > cut => {
                kept.remove(i);
            }
            _ => break fit,
        }
    };
    let dropped = usable.len() - kept.len();
    let dof = 3.0 * (kept.len() as f64 - 1.0);
    let scatter_inflation = if fit.scatter > chi2_quantile(dof, 1.0 - SCATTER_INFLATION_PROBABILITY)
    {
        fit.scatter / dof
    } else {
        1.0
    };
    let combined = (candidate_cov_m2 + fit.centre_cov) * scatter_inflation;
    let d2 = quad(&(candidate_m - fit.centre_m), &combined);
    Ok(CalibratedOutlierTest {
        centre_m: fit.centre_m,
        mahalanobis_squared: d2,
        threshold,
        scatter_inflation,
        is_outlier: d2.is_some_and(|d| d > threshold),
        neighbours_used: kept.len(),
        neighbours_dropped: dropped,
    })
}
