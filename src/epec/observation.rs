//! One fiducial observation: `p_kin` from forward kinematics, `p_vis` from stereo, and the
//! correction `c = p_kin − p_vis` anchored at `p_vis` (EPEC paper §3, eq. 1), with the
//! quality figures and flags that decide whether the vector may be used.
//!
//! Attempt 2 on Mars (EPEC paper, Table 3) failed because sunlight saturated the image near
//! the fiducial: a doubtful observation must be visible as such, never silently applied.

use nalgebra::{Matrix3, Vector2, Vector3};
use thiserror::Error;

use crate::geometry::camera::CameraModel;
use crate::geometry::kinematics::{ArmModel, KinematicsError};
use crate::geometry::stereo::{
    StereoError, StereoSettings, Triangulation, position_covariance, ray_gap_sigma_m,
    triangulate_pixels,
};

/// How many standard deviations of the predicted ray gap an honest sighting may reach
/// before the gap rejects it: the signed gap is Gaussian to first order, and
/// `P(|N(0, 1)| > 3.29) = 0.001`, so the noise alone rejects one sighting in a thousand
/// wherever this, not the fixed floor, sets the limit. Far or noisy sightings need it: at
/// 0.5 px a hazcam point 1 m away has a gap σ of about 1.55 mm (`√2·σ·R/f` with the
/// hazcam's f ≈ 455 px), and a fixed 2 mm would reject one honest sighting in five.
/// A fiducial mistaken in one eye is several pixels off across the epipolar line, many σ.
pub const RAY_GAP_SIGMAS: f64 = 3.29;

/// The chance that noise alone makes the ray-gap test reject an honest observation,
/// however many points it has.
pub const RAY_GAP_FALSE_ALARM: f64 = 0.001;

/// How many standard deviations of its predicted gap each of an observation's `points`
/// sightings may reach. The points' gaps are independent (each point's pixels carry their
/// own noise), so testing each at `1 − (1 − α)^(1/k)` (Šidák) rejects an honest
/// observation with probability α = [`RAY_GAP_FALSE_ALARM`]: [`RAY_GAP_SIGMAS`] (3.29) for
/// a point, 3.66 for a tag's four corners, which at 3.29 each would reject 0.4 % of honest
/// tags.
pub fn ray_gap_sigmas(points: usize) -> f64 {
    use statrs::distribution::{ContinuousCDF, Normal};
    let k = points.max(1) as f64;
    // 1 − (1 − α)^(1/k) without cancellation: −expm1(ln(1 − α)/k).
    let per_point = -((-RAY_GAP_FALSE_ALARM).ln_1p() / k).exp_m1();
    match Normal::new(0.0, 1.0) {
        Ok(n) => n.inverse_cdf(1.0 - per_point / 2.0),
        Err(_) => RAY_GAP_SIGMAS,
    }
}

/// Thresholds for the quality flags.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QualitySettings {
    /// A ray gap above this rejects the observation, metres, unless the pixel noise
    /// (`sigma_px`) explains it: the limit of each sighting is the larger of this and
    /// [`ray_gap_sigmas`] standard deviations of its gap (3.29 for a point).
    pub max_ray_gap_m: f64,
    /// A fiducial closer than this to an image border is flagged (not rejected), pixels.
    pub edge_margin_px: f64,
    /// A correction longer than this is implausible and rejected, metres. MER corrections
    /// are millimetres to about a centimetre (EPEC paper, Table 3: 5–12 mm).
    pub max_correction_m: f64,
    /// Pixel noise assumed for the predicted position σ, pixels.
    pub sigma_px: f64,
    /// A full-pose fit rejects a corner that lies farther than this from the fitted
    /// layout, metres, when the fitted corner also lands more than
    /// `max_fit_reprojection_px` from its observed pixel in an image.
    pub max_fit_residual_m: f64,
    /// See `max_fit_residual_m`, pixels.
    pub max_fit_reprojection_px: f64,
    /// A full-pose correction that turns the fiducial by more than this is implausible and
    /// rejected, radians.
    pub max_pointing_correction_rad: f64,
    /// Triangulation settings.
    pub stereo: StereoSettings,
}

impl Default for QualitySettings {
    fn default() -> Self {
        QualitySettings {
            max_ray_gap_m: 0.002,
            edge_margin_px: 20.0,
            max_correction_m: 0.03,
            sigma_px: 0.5,
            // A corner is off its layout when it is both far in metres and lands far from
            // its pixels. Metres alone misjudge: at hazcam range (0.7 m) 0.5 px of noise
            // moves a triangulated corner by about 8 mm along the range, so honest corners
            // pass 5 mm. In pixels, the refined fit of honest corners at 0.5 px stays within
            // 1.8 px of every pixel (2,000 simulated hazcam sightings of a 4 cm tag: median
            // of the worst corner 0.86 px, 99th percentile 1.5 px), while a swapped corner
            // lands about 10 px off.
            max_fit_residual_m: 0.005,
            max_fit_reprojection_px: 3.0,
            // MER's pointing errors are a few milliradians to a degree (0.017 rad); one
            // hazcam sighting at 0.5 px of a 4 cm tag seen nearly edge-on (the tests'
            // geometry) scatters by about 0.02 rad (99th percentile 0.05 rad; out-of-plane
            // tilt is the noisiest axis of a fiducial pose), and such sightings are what a
            // cache averages. 0.2 rad (11°) is beyond
            // both, while corners given one place round turn a square tag by π/2.
            max_pointing_correction_rad: 0.2,
            stereo: StereoSettings::default(),
        }
    }
}

impl QualitySettings {
    /// Check that every threshold is finite and positive.
    ///
    /// # Errors
    /// [`ObservationError::InvalidSetting`] naming the first bad threshold.
    pub fn validate(&self) -> Result<(), ObservationError> {
        for (name, x) in [
            ("max_ray_gap_m", self.max_ray_gap_m),
            ("edge_margin_px", self.edge_margin_px),
            ("max_correction_m", self.max_correction_m),
            ("sigma_px", self.sigma_px),
            ("max_fit_residual_m", self.max_fit_residual_m),
            ("max_fit_reprojection_px", self.max_fit_reprojection_px),
            (
                "max_pointing_correction_rad",
                self.max_pointing_correction_rad,
            ),
        ] {
            if !(x.is_finite() && x >= 0.0) {
                return Err(ObservationError::InvalidSetting(name));
            }
        }
        Ok(())
    }
}

/// A quality flag on an observation.
#[derive(Debug, Clone, PartialEq)]
pub enum Flag {
    /// The rays miss each other by more than the threshold (rejects).
    RayGapLarge {
        /// Measured gap, metres.
        ray_gap_m: f64,
        /// Threshold, metres.
        max_m: f64,
    },
    /// A fiducial pixel is outside its image (rejects).
    OutsideImage {
        /// `left` or `right`.
        eye: &'static str,
    },
    /// A fiducial pixel is near an image border, where noise rises (warns).
    NearImageEdge {
        /// `left` or `right`.
        eye: &'static str,
        /// Distance to the nearest border, pixels.
        distance_px: f64,
    },
    /// The correction is longer than is plausible (rejects).
    CorrectionImplausible {
        /// Its length, metres.
        norm_m: f64,
        /// The bound, metres.
        max_m: f64,
    },
    /// A full-pose fit leaves a corner far from the rigid layout (rejects).
    FitResidualLarge {
        /// 0-based index of the worst corner.
        corner: usize,
        /// Its distance from the fitted layout, metres.
        residual_m: f64,
        /// How far the fitted corner lands from its observed pixel, worse eye, pixels.
        reprojection_px: f64,
        /// Threshold, metres.
        max_m: f64,
    },
    /// A full-pose correction turns the fiducial implausibly far (rejects).
    PointingImplausible {
        /// Rotation angle of the correction, radians.
        angle_rad: f64,
        /// The bound, radians.
        max_rad: f64,
    },
    /// The fiducial detector saw saturated pixels in the fiducial (rejects): a clipped
    /// intensity profile moves a centroid or a corner by an amount the detector cannot
    /// estimate; sun glint did this to EPEC's attempt 2 on Mars (Table 3).
    Saturated {
        /// Share of the fiducial's pixels that were saturated, 0 to 1.
        fraction: f64,
    },
    /// The vector is not significantly different from zero: applying it is no better
    /// than not (warns).
    NotSignificant {
        /// `√(cᵀΣ⁻¹c)`.
        mahalanobis: f64,
        /// The bound it is under, `√χ²₃(0.95)`.
        bound: f64,
    },
    /// The vector disagrees with its neighbours (rejects; set by the calibrated outlier
    /// test).
    Outlier {
        /// Mahalanobis distance from the neighbours' centre, with the combined covariance.
        mahalanobis: f64,
        /// The distance a clean vector exceeds with `false_alarm_probability`.
        threshold: f64,
        /// The test's false-alarm probability.
        false_alarm_probability: f64,
        /// Neighbours in the centre.
        neighbours: usize,
    },
}

impl Flag {
    /// True when the flag makes the observation unusable.
    pub fn rejects(&self) -> bool {
        !matches!(
            self,
            Flag::NearImageEdge { .. } | Flag::NotSignificant { .. }
        )
    }

    /// A stable snake_case code.
    pub fn code(&self) -> &'static str {
        match self {
            Flag::RayGapLarge { .. } => "ray_gap_large",
            Flag::OutsideImage { .. } => "outside_image",
            Flag::NearImageEdge { .. } => "near_image_edge",
            Flag::CorrectionImplausible { .. } => "correction_implausible",
            Flag::FitResidualLarge { .. } => "fit_residual_large",
            Flag::NotSignificant { .. } => "not_significant",
            Flag::Saturated { .. } => "saturated",
            Flag::PointingImplausible { .. } => "pointing_implausible",
            Flag::Outlier { .. } => "outlier",
        }
    }

    /// A sentence for people.
    pub fn message(&self) -> String {
        match self {
            Flag::RayGapLarge { ray_gap_m, max_m } => {
                format!(
                    "stereo rays miss by {ray_gap_m:.6} m (limit {max_m:.6} m at this range and pixel noise): check the fiducial pixels"
                )
            }
            Flag::OutsideImage { eye } => format!("the {eye} pixel is outside the image"),
            Flag::NearImageEdge { eye, distance_px } => {
                format!(
                    "the {eye} pixel is {distance_px:.1} px from the image border, where noise rises"
                )
            }
            Flag::CorrectionImplausible { norm_m, max_m } => {
                format!("correction of {norm_m:.6} m exceeds the plausibility bound {max_m} m")
            }
            Flag::FitResidualLarge {
                corner,
                residual_m,
                reprojection_px,
                max_m,
            } => format!(
                "corner {corner} lies {residual_m:.6} m ({reprojection_px:.1} px) from the fitted layout (limit {max_m} m): check the corner pixels and their order"
            ),
            Flag::Saturated { fraction } => format!(
                "the detector reports {:.1} % of the fiducial's pixels saturated: a clipped fiducial cannot be located (sun glint made EPEC's attempt 2 on Mars miss)",
                fraction * 100.0
            ),
            Flag::NotSignificant { mahalanobis, bound } => format!(
                "the correction is {mahalanobis:.2} of its own standard deviations from zero (under {bound:.2}, the 95 % bound of a zero vector): applying it is no better than not"
            ),
            Flag::PointingImplausible { angle_rad, max_rad } => format!(
                "the pose correction turns the fiducial by {angle_rad:.6} rad (bound {max_rad} rad): check the corner order"
            ),
            Flag::Outlier {
                mahalanobis,
                threshold,
                false_alarm_probability,
                neighbours,
            } => format!(
                "correction disagrees with its {neighbours} neighbours: {mahalanobis:.2} standard deviations from their centre, beyond {threshold:.2} (which a good vector passes with probability {false_alarm_probability})"
            ),
        }
    }
}

/// What an observation is made of.
#[derive(Debug, Clone, PartialEq)]
pub struct ObservationInput {
    /// Joint angles at which the images were taken, radians.
    pub joints_rad: Vec<f64>,
    /// The fiducial's tool-frame name.
    pub fiducial: String,
    /// Fiducial pixel in the left image.
    pub left_pixel: Vector2<f64>,
    /// Fiducial pixel in the right image.
    pub right_pixel: Vector2<f64>,
}

/// A computed observation.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// Where kinematics puts the fiducial, metres.
    pub kinematic_position_m: Vector3<f64>,
    /// Where stereo puts it, metres (the vector's anchor).
    pub stereo_position_m: Vector3<f64>,
    /// `p_kin − p_vis`, metres.
    pub correction_m: Vector3<f64>,
    /// Distance between the two closest points of the stereo rays, metres.
    pub ray_gap_m: f64,
    /// Angle between the rays, radians.
    pub convergence_angle_rad: f64,
    /// Distances along the left and right rays, metres.
    pub range_m: [f64; 2],
    /// Distance from `p_vis` reprojected to each observed pixel, pixels.
    pub reprojection_residual_px: [f64; 2],
    /// Predicted position standard deviation along its worst axis for the settings' pixel
    /// σ, metres.
    pub predicted_sigma_m: f64,
    /// Covariance of the correction, m²: the stereo position's (pixel σ through the
    /// camera Jacobians) plus the kinematic position's (each joint's reading σ through the
    /// arm Jacobian); the two are independent.
    pub covariance_m2: Matrix3<f64>,
    /// Quality flags.
    pub flags: Vec<Flag>,
}

impl Observation {
    /// True when no flag rejects the observation.
    pub fn accepted(&self) -> bool {
        !self.flags.iter().any(Flag::rejects)
    }

    /// The length of the correction, metres.
    pub fn correction_norm_m(&self) -> f64 {
        self.correction_m.norm()
    }
}

/// Why an observation could not be computed at all.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ObservationError {
    /// Forward kinematics refused the joints or fiducial.
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    /// Stereo could not triangulate the pixels.
    #[error(transparent)]
    Stereo(#[from] StereoError),
    /// A threshold is unusable.
    #[error("invalid quality setting {0}")]
    InvalidSetting(&'static str),
}

/// Compute an observation and its quality.
///
/// # Errors
/// [`ObservationError`] when the fiducial or joints are invalid or the pixels cannot be
/// triangulated (parallel rays, behind a camera, non-finite pixels). A triangulation that
/// succeeds but looks doubtful is not an error: it comes back flagged.
pub fn observe(
    arm: &ArmModel,
    left: &CameraModel,
    right: &CameraModel,
    input: &ObservationInput,
    settings: &QualitySettings,
) -> Result<Observation, ObservationError> {
    settings.validate()?;
    let p_kin = arm.forward(&input.fiducial, &input.joints_rad)?.position_m;
    let seen = sight_point(
        left,
        right,
        &input.left_pixel,
        &input.right_pixel,
        settings,
        1,
    )?;
    let p_vis = seen.triangulation.point_m;
    let correction_m = p_kin - p_vis;
    let covariance_m2 =
        seen.covariance_m2 + arm.position_covariance(&input.fiducial, &input.joints_rad)?;
    let mut flags = seen.flags;
    flag_not_significant(&mut flags, &correction_m, &covariance_m2);
    flag_implausible(&mut flags, &correction_m, settings);
    let tri = &seen.triangulation;
    Ok(Observation {
        kinematic_position_m: p_kin,
        stereo_position_m: p_vis,
        correction_m,
        ray_gap_m: tri.ray_gap_m,
        convergence_angle_rad: tri.convergence_angle_rad,
        range_m: [tri.range_left_m, tri.range_right_m],
        reprojection_residual_px: seen.reprojection_residual_px,
        predicted_sigma_m: seen.predicted_sigma_m,
        covariance_m2,
        flags,
    })
}

/// `χ²₃(0.95)`: 95 % of zero-mean normal 3-vectors have `cᵀΣ⁻¹c` below it (the inverse
/// of the regularized gamma function P(3/2, x/2) at 0.95).
pub const CHI2_3_95: f64 = 7.814_727_903_251_178;

/// `cᵀΣ⁻¹c`, or `None` when `Σ` is not positive definite.
pub fn mahalanobis_squared(c: &Vector3<f64>, cov: &Matrix3<f64>) -> Option<f64> {
    let ch = cov.cholesky()?;
    Some(c.dot(&ch.solve(c)))
}

/// Flag a correction that its own noise could make from a zero vector.
pub(super) fn flag_not_significant(
    flags: &mut Vec<Flag>,
    correction_m: &Vector3<f64>,
    cov: &Matrix3<f64>,
) {
    if let Some(d2) = mahalanobis_squared(correction_m, cov)
        && d2 < CHI2_3_95
    {
        flags.push(Flag::NotSignificant {
            mahalanobis: d2.sqrt(),
            bound: CHI2_3_95.sqrt(),
        });
    }
}

/// Flag a correction longer than the plausibility bound.
pub(super) fn flag_implausible(
    flags: &mut Vec<Flag>,
    correction_m: &Vector3<f64>,
    settings: &QualitySettings,
) {
    let norm = correction_m.norm();
    if norm > settings.max_correction_m {
        flags.push(Flag::CorrectionImplausible {
            norm_m: norm,
            max_m: settings.max_correction_m,
        });
    }
}

/// One point seen in both images: its triangulation, predicted σ, reprojection residuals
/// and the flags of the point itself (ray gap, pixels off or near the image border).
pub(super) struct PointSighting {
    pub triangulation: Triangulation,
    pub covariance_m2: Matrix3<f64>,
    pub predicted_sigma_m: f64,
    pub reprojection_residual_px: [f64; 2],
    pub flags: Vec<Flag>,
}

/// Triangulate one point and judge its sighting, as one of `points` sightings of an
/// observation (the ray-gap limit is per observation: [`ray_gap_sigmas`]).
pub(super) fn sight_point(
    left: &CameraModel,
    right: &CameraModel,
    lp: &Vector2<f64>,
    rp: &Vector2<f64>,
    settings: &QualitySettings,
    points: usize,
) -> Result<PointSighting, ObservationError> {
    let tri = triangulate_pixels(left, right, lp, rp, &settings.stereo)?;
    let p_vis = tri.point_m;
    let cov = position_covariance(left, right, lp, rp, settings.sigma_px, &settings.stereo)?;
    let predicted_sigma_m = cov.symmetric_eigenvalues().max().max(0.0).sqrt();
    let gap_limit_m = settings.max_ray_gap_m.max(
        ray_gap_sigmas(points)
            * ray_gap_sigma_m(left, right, lp, rp, settings.sigma_px, &settings.stereo)?,
    );
    let reproject = |cam: &CameraModel, px: &Vector2<f64>| {
        cam.project_point(&p_vis)
            .map_or(f64::INFINITY, |q| (q - px).norm())
    };
    let reprojection_residual_px = [reproject(left, lp), reproject(right, rp)];
    let mut flags = Vec::new();
    if tri.ray_gap_m > gap_limit_m {
        flags.push(Flag::RayGapLarge {
            ray_gap_m: tri.ray_gap_m,
            max_m: gap_limit_m,
        });
    }
    for (eye, cam, px) in [("left", left, lp), ("right", right, rp)] {
        if !cam.contains(px) {
            flags.push(Flag::OutsideImage { eye });
        } else if let Some(d) = cam.border_distance_px(px)
            && d < settings.edge_margin_px
        {
            flags.push(Flag::NearImageEdge {
                eye,
                distance_px: d,
            });
        }
    }
    Ok(PointSighting {
        triangulation: tri,
        covariance_m2: cov,
        predicted_sigma_m,
        reprojection_residual_px,
        flags,
    })
}

/// The vision-estimated position of a tool: `FK(tool) − c` (EPEC paper §3): where the same
/// cameras would see the tool, given the correction measured near it.
///
/// # Errors
/// [`KinematicsError`] for an unknown tool or bad joints.
pub fn vision_estimated_position(
    arm: &ArmModel,
    tool: &str,
    joints_rad: &[f64],
    correction_m: &Vector3<f64>,
) -> Result<Vector3<f64>, KinematicsError> {
    Ok(arm.forward(tool, joints_rad)?.position_m - correction_m)
}
