//! Where to look: the fiducial's kinematic position projected into an image, and the
//! window of pixels that holds it whatever the arm's error.
//!
//! The window's half-side is the largest pixel move that the position uncertainty can
//! make, `s_max(J)·(e_arm + 3·√λ_max(Σ))` (J the 2 × 3 projection Jacobian at the
//! predicted point, `e_arm` the a-priori arm error taken as a bound, Σ the correction
//! vector's covariance), grown by 10 % for the projection's curvature over that move (the
//! hazcam's scale changes by under 5 % over 25 mm at arm range), plus the fiducial's own
//! projected radius and [`EDGE_MARGIN_PX`] for the blur of its edge.

use nalgebra::{Matrix3, Vector2, Vector3};
use thiserror::Error;

use crate::geometry::camera::{CameraError, CameraModel};

/// The a-priori arm error used when neither the request nor the rover gives one, metres:
/// MER's uncorrected placement errors reach 10–20 mm (EPEC paper, Table 3), so 25 mm
/// holds them with room.
pub const DEFAULT_ARM_ERROR_M: f64 = 0.025;

/// Largest a-priori arm error accepted, metres (the arm model's bound).
pub const MAX_ARM_ERROR_M: f64 = crate::geometry::kinematics::MAX_A_PRIORI_ERROR_M;

/// Pixels added around the fiducial's projected radius for its blurred edge: 4σ of a
/// 0.75 px blur.
pub const EDGE_MARGIN_PX: f64 = 3.0;

/// Largest window side searched, pixels; a larger window is refused, not searched.
pub const MAX_WINDOW_SIDE_PX: i64 = 512;

/// A rectangle of whole pixels, inclusive at both ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PixelRect {
    /// First `(sample, line)`.
    pub min_px: [i64; 2],
    /// Last `(sample, line)`.
    pub max_px: [i64; 2],
}

impl PixelRect {
    /// Samples across.
    pub fn width(&self) -> i64 {
        self.max_px[0] - self.min_px[0] + 1
    }

    /// Lines down.
    pub fn height(&self) -> i64 {
        self.max_px[1] - self.min_px[1] + 1
    }

    /// True when the pixel (a centre) lies in the rectangle's pixels.
    pub fn contains(&self, p: &Vector2<f64>) -> bool {
        (self.min_px[0] as f64 - 0.5..=self.max_px[0] as f64 + 0.5).contains(&p.x)
            && (self.min_px[1] as f64 - 0.5..=self.max_px[1] as f64 + 0.5).contains(&p.y)
    }
}

/// Where the fiducial should be in one image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchWindow {
    /// The kinematic position's pixel.
    pub predicted_pixel: Vector2<f64>,
    /// The pixels searched (clipped to the image).
    pub rect: PixelRect,
    /// How far from the prediction the fiducial's centre may be, pixels.
    pub search_radius_px: f64,
    /// The fiducial's projected outer radius, pixels.
    pub fiducial_radius_px: f64,
    /// How far from the kinematic position the fiducial may be, metres.
    pub bound_m: f64,
}

/// A window that cannot be made.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum WindowError {
    /// The predicted point does not project (behind the camera, say).
    #[error("the fiducial's predicted position does not project: {0}")]
    Projection(#[from] CameraError),
    /// The camera model carries no image size.
    #[error("the camera model has no image size")]
    NoImageSize,
    /// The window lies off the image.
    #[error("the search window around pixel ({0:.1}, {1:.1}) lies off the image")]
    OffImage(f64, f64),
    /// The window is larger than [`MAX_WINDOW_SIDE_PX`].
    #[error(
        "the search window would be {0} pixels across, beyond {MAX_WINDOW_SIDE_PX}: lower the a-priori arm error"
    )]
    TooLarge(i64),
    /// A setting is out of range.
    #[error("{0}")]
    Invalid(String),
}

/// The window of `camera`'s image that holds a fiducial of radius `radius_m` predicted at
/// `predicted_m`, given the a-priori arm error and the vector covariance.
///
/// # Errors
/// [`WindowError`] for an arm error out of `[0, MAX_ARM_ERROR_M]`, a covariance that is
/// not finite, a point that does not project, a window off the image or too large.
pub fn search_window(
    camera: &CameraModel,
    predicted_m: &Vector3<f64>,
    radius_m: f64,
    arm_error_m: f64,
    covariance_m2: Option<&Matrix3<f64>>,
) -> Result<SearchWindow, WindowError> {
    if !(arm_error_m.is_finite() && (0.0..=MAX_ARM_ERROR_M).contains(&arm_error_m)) {
        return Err(WindowError::Invalid(format!(
            "arm_error_m must be in [0, {MAX_ARM_ERROR_M}] m, got {arm_error_m}"
        )));
    }
    let sigma_m = match covariance_m2 {
        None => 0.0,
        Some(c) => {
            if !c.iter().all(|x| x.is_finite()) {
                return Err(WindowError::Invalid("the covariance is not finite".into()));
            }
            c.symmetric_eigenvalues().max().max(0.0).sqrt()
        }
    };
    let bound_m = arm_error_m + 3.0 * sigma_m;
    let proj = camera.project(predicted_m)?;
    let scale = proj.jacobian_px_per_m.singular_values().max();
    let search_radius_px = 1.1 * scale * bound_m;
    let fiducial_radius_px = 1.1 * scale * radius_m;
    let half = search_radius_px + fiducial_radius_px + EDGE_MARGIN_PX;
    let [w, h] = camera.dimensions_px().ok_or(WindowError::NoImageSize)?;
    let p = proj.pixel;
    let side = (2.0 * half).ceil() as i64 + 1;
    if side > MAX_WINDOW_SIDE_PX {
        return Err(WindowError::TooLarge(side));
    }
    let lo = |c: f64| (c - half).floor() as i64;
    let hi = |c: f64| (c + half).ceil() as i64;
    let rect = PixelRect {
        min_px: [lo(p.x).max(0), lo(p.y).max(0)],
        max_px: [hi(p.x).min(i64::from(w) - 1), hi(p.y).min(i64::from(h) - 1)],
    };
    if rect.width() <= 0 || rect.height() <= 0 {
        return Err(WindowError::OffImage(p.x, p.y));
    }
    Ok(SearchWindow {
        predicted_pixel: p,
        rect,
        search_radius_px,
        fiducial_radius_px,
        bound_m,
    })
}
