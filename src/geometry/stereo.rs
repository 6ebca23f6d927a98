//! Stereo triangulation: the midpoint of closest approach of two rays.
//!
//! The ray gap (distance between the two closest points) and the convergence angle are
//! the quality figures EPEC stores with every observation (`docs/cameras.md`). The position
//! covariance for a pixel σ is propagated through the Jacobian of the triangulated point
//! with respect to the four pixel coordinates.

use nalgebra::{Matrix3, Matrix3x4, Vector2, Vector3};
use thiserror::Error;

use super::camera::{CameraError, CameraModel, Ray};

/// Default minimum convergence angle between the two rays: 0.005 rad (0.29°). At the
/// MER hazcams' 0.10 m baseline this allows ranges up to about 20 m.
pub const DEFAULT_MIN_CONVERGENCE_RAD: f64 = 0.005;

/// Why triangulation failed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum StereoError {
    /// The rays are closer to parallel than the configured minimum.
    #[error(
        "rays are nearly parallel: convergence angle {convergence_angle_rad} rad is below the minimum {min_convergence_rad} rad"
    )]
    NearlyParallel {
        /// The angle between the rays, radians.
        convergence_angle_rad: f64,
        /// The configured minimum, radians.
        min_convergence_rad: f64,
    },
    /// The closest point lies behind one of the cameras.
    #[error("the triangulated point is behind the {eye} camera (range {range_m} m)")]
    BehindCamera {
        /// `left` or `right`.
        eye: &'static str,
        /// The signed distance along that ray, metres.
        range_m: f64,
    },
    /// A pixel could not be unprojected.
    #[error("{eye} camera: {source}")]
    Camera {
        /// `left` or `right`.
        eye: &'static str,
        /// The camera error.
        #[source]
        source: CameraError,
    },
    /// A configuration value is unusable.
    #[error("invalid stereo setting: {0}")]
    InvalidSetting(&'static str),
}

/// Triangulation settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StereoSettings {
    /// Reject ray pairs whose angle is below this, radians.
    pub min_convergence_rad: f64,
}

impl Default for StereoSettings {
    fn default() -> Self {
        StereoSettings {
            min_convergence_rad: DEFAULT_MIN_CONVERGENCE_RAD,
        }
    }
}

/// A triangulated point and its quality figures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triangulation {
    /// The midpoint of closest approach, metres.
    pub point_m: Vector3<f64>,
    /// Distance between the two closest points, metres.
    pub ray_gap_m: f64,
    /// Angle between the two rays, radians.
    pub convergence_angle_rad: f64,
    /// Distance along the left ray to its closest point, metres.
    pub range_left_m: f64,
    /// Distance along the right ray to its closest point, metres.
    pub range_right_m: f64,
}

/// Triangulate two rays at the midpoint of their closest approach.
///
/// # Errors
/// [`StereoError::NearlyParallel`] when the convergence angle is below the minimum;
/// [`StereoError::BehindCamera`] when the closest point is behind either ray's origin;
/// [`StereoError::InvalidSetting`] for a non-finite or negative minimum angle.
pub fn triangulate(
    left: &Ray,
    right: &Ray,
    settings: &StereoSettings,
) -> Result<Triangulation, StereoError> {
    let min = settings.min_convergence_rad;
    if !min.is_finite() || min < 0.0 {
        return Err(StereoError::InvalidSetting(
            "min_convergence_rad must be finite and non-negative",
        ));
    }
    let d1 = left.direction.into_inner();
    let d2 = right.direction.into_inner();
    let b = d1.dot(&d2);
    let angle = d1.cross(&d2).norm().atan2(b);
    if angle < min || angle == 0.0 {
        return Err(StereoError::NearlyParallel {
            convergence_angle_rad: angle,
            min_convergence_rad: min,
        });
    }
    // Minimise |o1 + s·d1 − o2 − t·d2|² over s, t (unit directions).
    let w0 = left.origin_m - right.origin_m;
    let d = d1.dot(&w0);
    let e = d2.dot(&w0);
    let denom = 1.0 - b * b;
    let s = (b * e - d) / denom;
    let t = (e - b * d) / denom;
    if s <= 0.0 {
        return Err(StereoError::BehindCamera {
            eye: "left",
            range_m: s,
        });
    }
    if t <= 0.0 {
        return Err(StereoError::BehindCamera {
            eye: "right",
            range_m: t,
        });
    }
    let p1 = left.at(s);
    let p2 = right.at(t);
    Ok(Triangulation {
        point_m: (p1 + p2) * 0.5,
        ray_gap_m: (p1 - p2).norm(),
        convergence_angle_rad: angle,
        range_left_m: s,
        range_right_m: t,
    })
}

/// Unproject a pixel in each eye and triangulate.
///
/// # Errors
/// [`StereoError::Camera`] when a pixel cannot be unprojected, and the errors of
/// [`triangulate`].
pub fn triangulate_pixels(
    left: &CameraModel,
    right: &CameraModel,
    left_pixel: &Vector2<f64>,
    right_pixel: &Vector2<f64>,
    settings: &StereoSettings,
) -> Result<Triangulation, StereoError> {
    let (lr, rr) = rays_of(left, right, left_pixel, right_pixel)?;
    triangulate(&lr, &rr, settings)
}

/// The two rays of a pixel pair.
fn rays_of(
    left: &CameraModel,
    right: &CameraModel,
    left_pixel: &Vector2<f64>,
    right_pixel: &Vector2<f64>,
) -> Result<(Ray, Ray), StereoError> {
    let lr = left
        .unproject(left_pixel)
        .map_err(|source| StereoError::Camera {
            eye: "left",
            source,
        })?;
    let rr = right
        .unproject(right_pixel)
        .map_err(|source| StereoError::Camera {
            eye: "right",
            source,
        })?;
    Ok((lr, rr))
}

/// Step used for the central differences of [`pixel_jacobian`], pixels.
const PIXEL_STEP_PX: f64 = 1e-3;

/// d(point)/d(left x, left y, right x, right y) of the triangulated point, metres per
/// pixel, by central differences of the full unproject-and-triangulate chain. The chain is
/// smooth and the step (1e-3 px) keeps truncation and round-off both below 1e-9 relative.
///
/// # Errors
/// As [`triangulate_pixels`], at any of the perturbed pixels.
pub fn pixel_jacobian(
    left: &CameraModel,
    right: &CameraModel,
    left_pixel: &Vector2<f64>,
    right_pixel: &Vector2<f64>,
    settings: &StereoSettings,
) -> Result<Matrix3x4<f64>, StereoError> {
    let columns = pixel_differences(left_pixel, right_pixel, |lp, rp| {
        Ok(triangulate_pixels(left, right, lp, rp, settings)?.point_m)
    })?;
    Ok(Matrix3x4::from_columns(&columns))
}

/// Central differences (step [`PIXEL_STEP_PX`]) of `f` over the four pixel coordinates:
/// left x, left y, right x, right y.
fn pixel_differences<T>(
    left_pixel: &Vector2<f64>,
    right_pixel: &Vector2<f64>,
    f: impl Fn(&Vector2<f64>, &Vector2<f64>) -> Result<T, StereoError>,
) -> Result<[T; 4], StereoError>
where
    T: std::ops::Sub<Output = T> + std::ops::Div<f64, Output = T>,
{
    let derivative = |k: usize| {
        let mut plus = [*left_pixel, *right_pixel];
        let mut minus = plus;
        plus[k / 2][k % 2] += PIXEL_STEP_PX;
        minus[k / 2][k % 2] -= PIXEL_STEP_PX;
        Ok((f(&plus[0], &plus[1])? - f(&minus[0], &minus[1])?) / (2.0 * PIXEL_STEP_PX))
    };
    Ok([
        derivative(0)?,
        derivative(1)?,
        derivative(2)?,
        derivative(3)?,
    ])
}

/// A pixel σ must be finite and non-negative.
fn check_sigma_px(sigma_px: f64) -> Result<(), StereoError> {
    if sigma_px.is_finite() && sigma_px >= 0.0 {
        Ok(())
    } else {
        Err(StereoError::InvalidSetting(
            "sigma_px must be finite and non-negative",
        ))
    }
}

/// Position covariance (m²) of the triangulated point when each of the four pixel
/// coordinates has independent noise of standard deviation `sigma_px`: `σ²·J·Jᵀ`.
///
/// # Errors
/// [`StereoError::InvalidSetting`] for a negative or non-finite σ, and the errors of
/// [`pixel_jacobian`].
pub fn position_covariance(
    left: &CameraModel,
    right: &CameraModel,
    left_pixel: &Vector2<f64>,
    right_pixel: &Vector2<f64>,
    sigma_px: f64,
    settings: &StereoSettings,
) -> Result<Matrix3<f64>, StereoError> {
    check_sigma_px(sigma_px)?;
    let jac = pixel_jacobian(left, right, left_pixel, right_pixel, settings)?;
    Ok(jac * jac.transpose() * (sigma_px * sigma_px))
}

/// Standard deviation of the ray gap (metres) when each of the four pixel coordinates has
/// independent noise of `sigma_px`, to first order.
///
/// The gap is the length of the signed separation `s = (p₁ − p₂)·n` of the two closest
/// points along the rays' common normal `n = d₁ × d₂ / |d₁ × d₂|` (taken at the given
/// pixels), so `σ_gap = σ·|∇s|`, the gradient by central differences of the full
/// unproject-and-triangulate chain (the step of [`pixel_jacobian`]). Pixel noise across
/// the epipolar lines moves the rays apart; noise along them moves the closest points
/// along the rays and leaves the gap unchanged to first order. For a rectified pair this
/// is `√2·σ·R/f` (range `R` along the rays, focal length `f` in pixels).
///
/// # Errors
/// [`StereoError::InvalidSetting`] for a negative or non-finite σ, and the errors of
/// [`triangulate_pixels`] at any of the perturbed pixels.
pub fn ray_gap_sigma_m(
    left: &CameraModel,
    right: &CameraModel,
    left_pixel: &Vector2<f64>,
    right_pixel: &Vector2<f64>,
    sigma_px: f64,
    settings: &StereoSettings,
) -> Result<f64, StereoError> {
    check_sigma_px(sigma_px)?;
    let (l0, r0) = rays_of(left, right, left_pixel, right_pixel)?;
    // triangulate() refuses rays closer to parallel than its minimum angle, so a ray pair
    // that triangulates has a common normal.
    triangulate(&l0, &r0, settings)?;
    let normal = l0.direction.cross(&r0.direction).normalize();
    let signed_gap = |lp: &Vector2<f64>, rp: &Vector2<f64>| -> Result<f64, StereoError> {
        let (l, r) = rays_of(left, right, lp, rp)?;
        let t = triangulate(&l, &r, settings)?;
        Ok((l.at(t.range_left_m) - r.at(t.range_right_m)).dot(&normal))
    };
    let gradient = pixel_differences(left_pixel, right_pixel, signed_gap)?;
    let sigma_m = sigma_px * gradient.iter().map(|d| d * d).sum::<f64>().sqrt();
    if sigma_m.is_finite() {
        Ok(sigma_m)
    } else {
        Err(StereoError::InvalidSetting(
            "the ray gap's sensitivity to the pixels is not finite",
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Unit;

    fn ray(o: [f64; 3], d: [f64; 3]) -> Ray {
        Ray {
            origin_m: Vector3::from(o),
            direction: Unit::new_normalize(Vector3::from(d)),
        }
    }

    #[test]
    fn crossing_rays_meet_at_their_intersection() {
        let t = triangulate(
            &ray([0.0, 0.0, 0.0], [1.0, 1.0, 0.0]),
            &ray([2.0, 0.0, 0.0], [-1.0, 1.0, 0.0]),
            &StereoSettings::default(),
        )
        .expect("valid");
        assert!((t.point_m - Vector3::new(1.0, 1.0, 0.0)).norm() < 1e-15);
        assert!(t.ray_gap_m < 1e-15);
        assert!((t.convergence_angle_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert!((t.range_left_m - 2f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn skew_rays_report_their_gap_and_midpoint() {
        // Along x at z = 0 and along y at z = 0.2: closest points (0,0,0) and (0,0,0.2).
        let t = triangulate(
            &ray([-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
            &ray([0.0, -1.0, 0.2], [0.0, 1.0, 0.0]),
            &StereoSettings::default(),
        )
        .expect("valid");
        assert!((t.ray_gap_m - 0.2).abs() < 1e-15);
        assert!((t.point_m - Vector3::new(0.0, 0.0, 0.1)).norm() < 1e-15);
    }

    #[test]
    fn triangulate_rejects_parallel_rays() {
        let err = triangulate(
            &ray([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
            &ray([0.0, 0.1, 0.0], [1.0, 0.0001, 0.0]),
            &StereoSettings::default(),
        )
        .unwrap_err();
        assert!(matches!(err, StereoError::NearlyParallel { .. }));
    }

    #[test]
    fn triangulate_rejects_points_behind_a_camera() {
        let err = triangulate(
            &ray([0.0, 0.0, 0.0], [-1.0, 1.0, 0.0]),
            &ray([2.0, 0.0, 0.0], [1.0, 1.0, 0.0]),
            &StereoSettings::default(),
        )
        .unwrap_err();
        assert!(matches!(err, StereoError::BehindCamera { .. }));
    }
}
