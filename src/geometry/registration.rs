//! Rigid registration of two point sets by SVD (Arun, Huang & Blostein 1987; Umeyama 1991,
//! without scale), as used by Ranger/EASE to fit a fiducial's pose to its triangulated
//! corners (the Ranger/EASE truss-assembly paper, §III-A; `docs/method.md`).
//!
//! A square fiducial's corners are coplanar, so the cross-covariance has rank 2 and the
//! plain `V·Uᵀ` can be a reflection; the determinant fix (flip the singular vector of the
//! smallest singular value) is therefore mandatory, not an edge case.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use thiserror::Error;

use super::is_finite3;

/// Relative size of the second singular value of the centred points below which a set
/// counts as collinear.
const COLLINEAR_RATIO: f64 = 1e-9;

/// Why a fit was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RegistrationError {
    /// The two sets differ in size.
    #[error("model has {model} points but observed has {observed}")]
    LengthMismatch {
        /// Number of model points.
        model: usize,
        /// Number of observed points.
        observed: usize,
    },
    /// Fewer than three point pairs.
    #[error("a rigid fit needs at least 3 points, got {0}")]
    TooFewPoints(usize),
    /// A set's points lie on one line, so the rotation about it is undetermined.
    #[error("the {0} points are collinear")]
    Collinear(&'static str),
    /// A coordinate was NaN or infinite.
    #[error("{0} point {1} has a non-finite coordinate")]
    NonFinite(&'static str, usize),
}

/// A rigid fit `observed ≈ R·model + t`.
#[derive(Debug, Clone, PartialEq)]
pub struct RigidFit {
    /// The fitted transform, observed frame from model frame.
    pub observed_from_model: Isometry3<f64>,
    /// `|R·mᵢ + t − oᵢ|` for each pair, metres.
    pub residuals_m: Vec<f64>,
    /// Root mean square of the residuals, metres.
    pub rms_residual_m: f64,
}

fn centred(points: &[Vector3<f64>]) -> (Vector3<f64>, Vec<Vector3<f64>>) {
    let n = points.len() as f64;
    let centroid = points.iter().fold(Vector3::zeros(), |a, p| a + p) / n;
    (centroid, points.iter().map(|p| p - centroid).collect())
}

fn is_collinear(points: &[Vector3<f64>]) -> bool {
    let scatter = points
        .iter()
        .fold(Matrix3::zeros(), |acc, p| acc + p * p.transpose());
    let mut sv: Vec<f64> = scatter.singular_values().iter().copied().collect();
    sv.sort_by(|a, b| b.total_cmp(a));
    // Singular values of the scatter matrix are squared spreads.
    sv[0] == 0.0 || sv[1] <= sv[0] * COLLINEAR_RATIO * COLLINEAR_RATIO
}

/// Fit the rotation and translation that best map `model` onto `observed` in the
/// least-squares sense, with `det R = +1` always.
///
/// # Errors
/// [`RegistrationError`] for different set sizes, fewer than 3 points, non-finite
/// coordinates, or a collinear set.
pub fn fit_rigid(
    model: &[Vector3<f64>],
    observed: &[Vector3<f64>],
) -> Result<RigidFit, RegistrationError> {
    if model.len() != observed.len() {
        return Err(RegistrationError::LengthMismatch {
            model: model.len(),
            observed: observed.len(),
        });
    }
    if model.len() < 3 {
        return Err(RegistrationError::TooFewPoints(model.len()));
    }
    for (name, set) in [("model", model), ("observed", observed)] {
        if let Some(i) = set.iter().position(|p| !is_finite3(p)) {
            return Err(RegistrationError::NonFinite(name, i));
        }
    }
    let (m_bar, mc) = centred(model);
    let (o_bar, oc) = centred(observed);
    if is_collinear(&mc) {
        return Err(RegistrationError::Collinear("model"));
    }
    if is_collinear(&oc) {
        return Err(RegistrationError::Collinear("observed"));
    }
    let h = mc
        .iter()
        .zip(&oc)
        .fold(Matrix3::zeros(), |acc, (m, o)| acc + m * o.transpose());
    let svd = h.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(RegistrationError::Collinear("model"));
    };
    let mut v = v_t.transpose();
    if (v * u.transpose()).determinant() < 0.0 {
        let smallest = svd.singular_values.imin();
        let mut col = v.column_mut(smallest);
        col *= -1.0;
    }
    let r = v * u.transpose();
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    let t = o_bar - rotation * m_bar;
    let transform = Isometry3::from_parts(Translation3::from(t), rotation);
    let residuals_m: Vec<f64> = model
        .iter()
        .zip(observed)
        .map(|(m, o)| (transform * nalgebra::Point3::from(*m) - nalgebra::Point3::from(*o)).norm())
        .collect();
    let rms_residual_m =
        (residuals_m.iter().map(|r| r * r).sum::<f64>() / residuals_m.len() as f64).sqrt();
    Ok(RigidFit {
        observed_from_model: transform,
        residuals_m,
        rms_residual_m,
    })
}
