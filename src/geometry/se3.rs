//! SO(3) and SE(3) exponential and logarithm maps, and the iterative SE(3) mean.
//!
//! Twists are ordered `(ρ, ω)`: translation part first, rotation part second, so
//! `exp((ρ, ω)) = (exp(ω), V(ω)·ρ)` with `V` the left Jacobian of SO(3) (Barfoot, *State
//! Estimation for Robotics*, §7.1.3). The mean is Algorithm 1 of the Ranger/EASE paper
//! (truss assembly with Ranger, §III-A; `docs/method.md`): start from one sample, move by the mean of the logs of the
//! residuals, stop when the step is small.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3, Vector6};
use thiserror::Error;

/// Below this rotation angle (rad) the closed forms switch to their Taylor series.
const SMALL_ANGLE_RAD: f64 = 1e-5;

/// Why a pose operation failed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Se3Error {
    /// Averaging was asked for no poses.
    #[error("cannot average an empty set of poses")]
    Empty,
    /// The iteration cap was reached before the step fell below the tolerance.
    #[error(
        "SE(3) mean did not converge in {iterations} iterations (last step {last_step} > tolerance {tolerance})"
    )]
    NoConvergence {
        /// Iterations used.
        iterations: usize,
        /// Size of the last step (max of its rotation rad and translation m norms).
        last_step: f64,
        /// The tolerance asked for.
        tolerance: f64,
        /// The estimate reached.
        best: Box<Isometry3<f64>>,
    },
    /// A matrix offered as a rotation is not one.
    #[error("not a rotation matrix: {0}")]
    NotARotation(String),
    /// A setting is unusable.
    #[error("invalid setting: {0}")]
    InvalidSetting(&'static str),
}

/// Skew-symmetric matrix `[v]×` with `[v]×·u = v × u`.
pub fn hat(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// SO(3) exponential: the rotation by `|ω|` about `ω`.
pub fn so3_exp(omega: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_scaled_axis(*omega)
}

/// SO(3) logarithm: the rotation vector, with angle in `[0, π]`.
///
/// Uses `θ = 2·atan2(|v|, w)` on the quaternion (with `w ≥ 0`), which keeps full relative
/// precision for small angles, unlike `2·acos(w)`.
pub fn so3_log(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    let (w, v) = if q.w >= 0.0 {
        (q.w, q.vector().into_owned())
    } else {
        (-q.w, -q.vector().into_owned())
    };
    let n = v.norm();
    if n < 1e-300 {
        return v * 2.0;
    }
    let theta = 2.0 * n.atan2(w);
    v * (theta / n)
}

/// The left Jacobian `V(ω)` of SO(3).
fn left_jacobian(omega: &Vector3<f64>) -> Matrix3<f64> {
    let theta = omega.norm();
    let k = hat(omega);
    let (a, b) = if theta < SMALL_ANGLE_RAD {
        let t2 = theta * theta;
        (0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0)
    } else {
        let t2 = theta * theta;
        (
            (1.0 - theta.cos()) / t2,
            (theta - theta.sin()) / (t2 * theta),
        )
    };
    Matrix3::identity() + k * a + k * k * b
}

/// The inverse of the left Jacobian of SO(3).
fn left_jacobian_inverse(omega: &Vector3<f64>) -> Matrix3<f64> {
    let theta = omega.norm();
    let k = hat(omega);
    let c = if theta < SMALL_ANGLE_RAD {
        1.0 / 12.0 + theta * theta / 720.0
    } else {
        let half = 0.5 * theta;
        (1.0 - half * half.cos() / half.sin()) / (theta * theta)
    };
    Matrix3::identity() - k * 0.5 + k * k * c
}

/// SE(3) exponential of the twist `(ρ, ω)`.
pub fn se3_exp(xi: &Vector6<f64>) -> Isometry3<f64> {
    let rho = xi.fixed_rows::<3>(0).into_owned();
    let omega = xi.fixed_rows::<3>(3).into_owned();
    Isometry3::from_parts(
        Translation3::from(left_jacobian(&omega) * rho),
        so3_exp(&omega),
    )
}

/// SE(3) logarithm: the twist `(ρ, ω)` with `|ω| ≤ π`.
pub fn se3_log(t: &Isometry3<f64>) -> Vector6<f64> {
    let omega = so3_log(&t.rotation);
    let rho = left_jacobian_inverse(&omega) * t.translation.vector;
    let mut xi = Vector6::zeros();
    xi.fixed_rows_mut::<3>(0).copy_from(&rho);
    xi.fixed_rows_mut::<3>(3).copy_from(&omega);
    xi
}

/// The result of averaging poses.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseMean {
    /// The mean pose.
    pub pose: Isometry3<f64>,
    /// Iterations used.
    pub iterations: usize,
}

/// Default tolerance on the last step of the mean: 1e-12 (rad and m).
pub const DEFAULT_MEAN_TOLERANCE: f64 = 1e-12;
/// Default iteration cap for the mean.
pub const DEFAULT_MEAN_MAX_ITERATIONS: usize = 100;

/// The iterative SE(3) mean (Ranger/EASE Alg. 1): from `μ = T₀`, repeat
/// `Δ = mean_i log(μ⁻¹·Tᵢ)`, `μ ← μ·exp(Δ)` until `max(|Δρ|, |Δω|) ≤ tolerance`.
///
/// # Errors
/// [`Se3Error::Empty`] for no poses; [`Se3Error::NoConvergence`] (with the estimate
/// reached) when `max_iterations` pass first; [`Se3Error::InvalidSetting`] for a
/// non-positive or non-finite tolerance or a zero iteration cap.
pub fn se3_mean(
    poses: &[Isometry3<f64>],
    tolerance: f64,
    max_iterations: usize,
) -> Result<PoseMean, Se3Error> {
    if !(tolerance.is_finite() && tolerance > 0.0) {
        return Err(Se3Error::InvalidSetting(
            "tolerance must be positive and finite",
        ));
    }
    if max_iterations == 0 {
        return Err(Se3Error::InvalidSetting(
            "max_iterations must be at least 1",
        ));
    }
    let first = poses.first().ok_or(Se3Error::Empty)?;
    let mut mu = *first;
    let n = poses.len() as f64;
    let mut last_step = f64::INFINITY;
    for iteration in 1..=max_iterations {
        let inv = mu.inverse();
        let delta = poses
            .iter()
            .map(|t| se3_log(&(inv * t)))
            .fold(Vector6::zeros(), |acc, x| acc + x)
            / n;
        mu *= se3_exp(&delta);
        last_step = delta
            .fixed_rows::<3>(0)
            .norm()
            .max(delta.fixed_rows::<3>(3).norm());
        if last_step <= tolerance {
            return Ok(PoseMean {
                pose: mu,
                iterations: iteration,
            });
        }
    }
    Err(Se3Error::NoConvergence {
        iterations: max_iterations,
        last_step,
        tolerance,
        best: Box::new(mu),
    })
}

/// How far from orthonormal (max |RᵀR − I| element) a matrix may be and still be
/// accepted as a rotation and re-orthonormalized.
pub const ORTHONORMAL_TOLERANCE: f64 = 1e-5;

/// Accept a nearly orthonormal matrix as a rotation, replacing it with the nearest
/// rotation (the orthogonal polar factor, `U·Vᵀ` from its SVD).
///
/// # Errors
/// [`Se3Error::NotARotation`] for non-finite entries, a deviation from orthonormality above
/// [`ORTHONORMAL_TOLERANCE`], or a negative determinant (a reflection).
pub fn rotation_from_matrix(m: &Matrix3<f64>) -> Result<Rotation3<f64>, Se3Error> {
    if !m.iter().all(|x| x.is_finite()) {
        return Err(Se3Error::NotARotation("non-finite entry".into()));
    }
    let deviation = (m.transpose() * m - Matrix3::identity()).abs().max();
    if deviation > ORTHONORMAL_TOLERANCE {
        return Err(Se3Error::NotARotation(format!(
            "RᵀR differs from I by {deviation:e} (tolerance {ORTHONORMAL_TOLERANCE:e})"
        )));
    }
    if m.determinant() <= 0.0 {
        return Err(Se3Error::NotARotation(
            "determinant is negative: a reflection".into(),
        ));
    }
    let svd = m.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(Se3Error::NotARotation("SVD failed".into()));
    };
    Ok(Rotation3::from_matrix_unchecked(u * v_t))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn so3_log_inverts_exp_including_near_pi_and_near_zero() {
        for omega in [
            Vector3::new(0.3, -0.2, 0.9),
            Vector3::new(1e-9, 2e-9, -1e-9),
            Vector3::new(0.0, 0.0, PI - 1e-9),
            Vector3::new(1.0, 1.0, 1.0).normalize() * 3.0,
        ] {
            let back = so3_log(&so3_exp(&omega));
            assert!(
                (back - omega).norm() <= 1e-12 * omega.norm().max(1.0),
                "{omega} -> {back}"
            );
        }
    }

    #[test]
    fn se3_exp_matches_the_closed_form_for_a_pure_rotation_about_z() {
        // A twist (ρ, ω) with ω = (0,0,θ), ρ = (1,0,0): the screw motion moves the origin to
        // ((sinθ)/θ, (1 − cosθ)/θ, 0).
        let theta = 0.7;
        let t = se3_exp(&Vector6::new(1.0, 0.0, 0.0, 0.0, 0.0, theta));
        let expected = Vector3::new(theta.sin() / theta, (1.0 - theta.cos()) / theta, 0.0);
        assert!((t.translation.vector - expected).norm() < 1e-15);
        let back = se3_log(&t);
        assert!((back - Vector6::new(1.0, 0.0, 0.0, 0.0, 0.0, theta)).norm() < 1e-14);
    }

    #[test]
    fn mean_of_empty_set_is_an_error() {
        assert_eq!(se3_mean(&[], 1e-12, 10), Err(Se3Error::Empty));
    }

    #[test]
    fn rotation_from_matrix_rejects_reflections_and_non_orthonormal_matrices() {
        let reflection = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
        assert!(rotation_from_matrix(&reflection).is_err());
        let skewed = Matrix3::new(1.0, 0.01, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0);
        assert!(rotation_from_matrix(&skewed).is_err());
        let nearly = Matrix3::new(1.0, 1e-7, 0.0, -1e-7, 1.0, 0.0, 0.0, 0.0, 1.0 + 1e-7);
        let r = rotation_from_matrix(&nearly).expect("close to orthonormal");
        let dev = (r.matrix().transpose() * r.matrix() - Matrix3::identity())
            .abs()
            .max();
        assert!(dev < 1e-15);
    }
}
