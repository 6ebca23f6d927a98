//! Full-pose fiducial observations (the Ranger/EASE truss-assembly paper, §III-A): the
//! corners of a fiducial with a known layout are triangulated one by one, the layout is
//! fitted to them by rigid registration (Arun's SVD, then refined to the pose whose corners
//! reproject nearest the observed pixels), and the fitted pose is compared with the pose
//! kinematics gives. EPEC's single point yields only a position correction; the fitted
//! pose yields the pointing (azimuth and elevation) error of the tool as well.
//!
//! The correction is a rigid map from a pose as the cameras see it to the pose to command,
//! written about the fiducial's seen origin `t_vis`:
//! `x ↦ t_vis + translation + rotation·(x − t_vis)`, with `rotation = R_kin·R_visᵀ` and
//! `translation = t_kin − t_vis` (the EPEC vector of the fiducial's origin). It maps the
//! seen pose exactly onto the kinematic one, and reduces to EPEC's `t + c` when the
//! rotation is the identity. `docs/method.md` has the derivation.

use nalgebra::{
    Isometry3, Matrix3, Matrix3x6, Matrix6, Point3, Rotation3, Translation3, UnitQuaternion,
    Vector2, Vector3, Vector6,
};

use super::observation::{
    Flag, Observation, ObservationError, QualitySettings, flag_implausible, sight_point,
};
use crate::geometry::camera::CameraModel;
use crate::geometry::kinematics::{
    ArmModel, KinematicsError, azimuth_elevation, azimuth_elevation_of, pointing_direction,
    wrap_angle,
};
use crate::geometry::registration::{RegistrationError, fit_rigid};
use crate::geometry::se3::{hat, so3_log};

/// One corner seen in both images.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CornerPixels {
    /// The corner in the left image, pixels.
    pub left_px: Vector2<f64>,
    /// The corner in the right image, pixels.
    pub right_px: Vector2<f64>,
}

/// What a full-pose observation is made of.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseObservationInput {
    /// Joint angles at which the images were taken, radians.
    pub joints_rad: Vec<f64>,
    /// The fiducial's tool-frame name (it must have a corner layout).
    pub fiducial: String,
    /// Each corner's pixels, in the layout's order.
    pub corners: Vec<CornerPixels>,
}

/// One triangulated corner and how well the fitted layout meets it.
#[derive(Debug, Clone, PartialEq)]
pub struct CornerFit {
    /// Where stereo puts the corner, metres.
    pub stereo_position_m: Vector3<f64>,
    /// Gap between the corner's two rays, metres.
    pub ray_gap_m: f64,
    /// Distance from the fitted layout's corner to the triangulated one, metres.
    pub fit_residual_m: f64,
    /// How far the fitted layout's corner lands from the observed pixels when projected
    /// into each image, pixels (infinite when it cannot be projected).
    pub fit_reprojection_px: [f64; 2],
    /// Reprojection residual of the triangulated corner in each image, pixels.
    pub reprojection_residual_px: [f64; 2],
}

/// A rigid correction of a full pose (see the module text for its convention).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseCorrection {
    /// `R_kin·R_visᵀ`, in the rover frame.
    pub rotation: Rotation3<f64>,
    /// `t_kin − t_vis`, metres.
    pub translation_m: Vector3<f64>,
    /// Azimuth and elevation of the fiducial's z-axis by kinematics minus as seen,
    /// radians (the azimuth difference wrapped to (−π, π]; it is ill-conditioned when
    /// the axis is near vertical, where the rotation is what counts).
    pub pointing_correction_rad: [f64; 2],
}

impl PoseCorrection {
    /// The correction that maps the seen pose onto the kinematic one.
    pub fn between(kinematic: &Isometry3<f64>, seen: &Isometry3<f64>) -> Self {
        let r_kin = kinematic.rotation.to_rotation_matrix();
        let r_vis = seen.rotation.to_rotation_matrix();
        let (az_k, el_k) = azimuth_elevation(r_kin.matrix());
        let (az_v, el_v) = azimuth_elevation(r_vis.matrix());
        PoseCorrection {
            rotation: r_kin * r_vis.inverse(),
            translation_m: kinematic.translation.vector - seen.translation.vector,
            pointing_correction_rad: [wrap_angle(az_k - az_v), el_k - el_v],
        }
    }

    /// The rotation's angle, radians, in `[0, π]`.
    pub fn angle_rad(&self) -> f64 {
        so3_log(&UnitQuaternion::from_rotation_matrix(&self.rotation)).norm()
    }

    /// Apply the correction's rotation to a designated pointing: the azimuth and
    /// elevation to command so that the cameras see the tool point as designated.
    pub fn corrected_pointing(&self, azimuth_rad: f64, elevation_rad: f64) -> (f64, f64) {
        azimuth_elevation_of(&(self.rotation * pointing_direction(azimuth_rad, elevation_rad)))
    }
}

/// A computed full-pose observation.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseObservation {
    /// The position part, as a point observation of the fiducial's origin reports it: the
    /// kinematic and fitted origins, their difference, the worst corner's ray gap,
    /// reprojection residuals and predicted σ, the narrowest convergence, the corners'
    /// mean ranges, and every flag.
    pub observation: Observation,
    /// The fiducial's pose by kinematics, rover frame.
    pub kinematic_pose: Isometry3<f64>,
    /// The fiducial's pose fitted to the triangulated corners, rover frame.
    pub stereo_pose: Isometry3<f64>,
    /// The correction from the seen pose to the kinematic one.
    pub correction: PoseCorrection,
    /// Each corner, in the layout's order.
    pub corners: Vec<CornerFit>,
    /// Root mean square of the corners' fit residuals (fitted against triangulated
    /// corner), metres.
    pub fit_rms_residual_m: f64,
}

/// Why a full-pose observation could not be computed at all.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PoseObservationError {
    /// As for a point observation.
    #[error(transparent)]
    Observation(#[from] ObservationError),
    /// The fiducial has no corner layout.
    #[error("fiducial {0:?} has no corner layout in the arm model")]
    NoLayout(String),
    /// The corner count differs from the layout's.
    #[error("fiducial {fiducial:?} has {expected} corners, got {got}")]
    CornerCount {
        /// The fiducial.
        fiducial: String,
        /// Corners in its layout.
        expected: usize,
        /// Corners given.
        got: usize,
    },
    /// A corner could not be triangulated.
    #[error("corner {corner}: {source}")]
    Corner {
        /// 0-based corner index.
        corner: usize,
        /// Why.
        source: ObservationError,
    },
    /// The rigid fit was refused (for example, triangulated corners on one line).
    #[error("fitting the corner layout: {0}")]
    Fit(#[from] RegistrationError),
    /// The pixels do not determine all six degrees of freedom of the pose.
    #[error("the corners' pixels do not determine the fiducial's pose (singular fit)")]
    Undetermined,
    /// A fitted corner falls behind a camera.
    #[error("a fitted corner cannot be projected into both images")]
    NotInView,
    /// The reprojection refinement did not settle.
    #[error("the pose refinement did not converge in {iterations} steps (last step {last_step:e})")]
    NoConvergence {
        /// Steps taken.
        iterations: usize,
        /// Size of the last step, metres or radians.
        last_step: f64,
    },
}

impl From<KinematicsError> for PoseObservationError {
    fn from(e: KinematicsError) -> Self {
        PoseObservationError::Observation(ObservationError::Kinematics(e))
    }
}

/// Keep one flag per kind and eye: the worst (largest ray gap, nearest the border).
fn merge_flags(flags: Vec<Flag>) -> Vec<Flag> {
    let mut out: Vec<Flag> = Vec::new();
    for f in flags {
        let same = out.iter_mut().find(|g| match (&f, &**g) {
            (Flag::RayGapLarge { .. }, Flag::RayGapLarge { .. }) => true,
            (Flag::OutsideImage { eye: a }, Flag::OutsideImage { eye: b })
            | (Flag::NearImageEdge { eye: a, .. }, Flag::NearImageEdge { eye: b, .. }) => a == b,
            _ => false,
        });
        match same {
            None => out.push(f),
            Some(g) => {
                let worse = match (&f, &*g) {
                    (
                        Flag::RayGapLarge { ray_gap_m: a, .. },
                        Flag::RayGapLarge { ray_gap_m: b, .. },
                    ) => a > b,
                    (
                        Flag::NearImageEdge { distance_px: a, .. },
                        Flag::NearImageEdge { distance_px: b, .. },
                    ) => a < b,
                    _ => false,
                };
                if worse {
                    *g = f;
                }
            }
        }
    }
    out
}

/// Compute a full-pose observation and its quality.
///
/// # Errors
/// [`PoseObservationError`] for an unknown fiducial or bad joints, a fiducial without a
/// corner layout, a corner count that differs from the layout's, a corner that cannot be
/// triangulated, or corners the layout cannot be fitted to. A fit that succeeds but is
/// doubtful comes back flagged (`fit_residual_large`, `ray_gap_large`,
/// `pointing_implausible`, ...), not as an error.
pub fn observe_pose(
    arm: &ArmModel,
    left: &CameraModel,
    right: &CameraModel,
    input: &PoseObservationInput,
    settings: &QualitySettings,
) -> Result<PoseObservation, PoseObservationError> {
    settings.validate().map_err(PoseObservationError::from)?;
    let tool = arm.tool(&input.fiducial)?;
    if tool.corners_m.is_empty() {
        return Err(PoseObservationError::NoLayout(input.fiducial.clone()));
    }
    if tool.corners_m.len() != input.corners.len() {
        return Err(PoseObservationError::CornerCount {
            fiducial: input.fiducial.clone(),
            expected: tool.corners_m.len(),
            got: input.corners.len(),
        });
    }
    let fk = arm.forward(&input.fiducial, &input.joints_rad)?;
    let kinematic_pose = Isometry3::from_parts(
        Translation3::from(fk.position_m),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(fk.rotation)),
    );
    let mut sightings = Vec::with_capacity(input.corners.len());
    for (corner, c) in input.corners.iter().enumerate() {
        let s = sight_point(
            left,
            right,
            &c.left_px,
            &c.right_px,
            settings,
            input.corners.len(),
        )
        .map_err(|source| PoseObservationError::Corner { corner, source })?;
        sightings.push(s);
    }
    let points: Vec<Vector3<f64>> = sightings.iter().map(|s| s.triangulation.point_m).collect();
    let closed_form = fit_rigid(&tool.corners_m, &points)?.observed_from_model;
    let (stereo_pose, information) =
        refine_by_reprojection(left, right, &closed_form, &tool.corners_m, &input.corners)?;
    let correction = PoseCorrection::between(&kinematic_pose, &stereo_pose);

    let n = sightings.len() as f64;
    let max_of = |f: &dyn Fn(&super::observation::PointSighting) -> f64| {
        sightings.iter().map(f).fold(0.0, f64::max)
    };
    let ray_gap_m = max_of(&|s| s.triangulation.ray_gap_m);
    let convergence_angle_rad = sightings
        .iter()
        .map(|s| s.triangulation.convergence_angle_rad)
        .fold(f64::INFINITY, f64::min);
    let range_m = [
        sightings
            .iter()
            .map(|s| s.triangulation.range_left_m)
            .sum::<f64>()
            / n,
        sightings
            .iter()
            .map(|s| s.triangulation.range_right_m)
            .sum::<f64>()
            / n,
    ];
    let reprojection_residual_px = [
        max_of(&|s| s.reprojection_residual_px[0]),
        max_of(&|s| s.reprojection_residual_px[1]),
    ];
    let predicted_sigma_m = max_of(&|s| s.predicted_sigma_m);
    let corners: Vec<CornerFit> = sightings
        .iter()
        .zip(&tool.corners_m)
        .zip(&input.corners)
        .map(|((s, m), px)| {
            let fitted = (stereo_pose * Point3::from(*m)).coords;
            let off = |cam: &CameraModel, px: &Vector2<f64>| {
                cam.project_point(&fitted)
                    .map_or(f64::INFINITY, |q| (q - px).norm())
            };
            CornerFit {
                stereo_position_m: s.triangulation.point_m,
                ray_gap_m: s.triangulation.ray_gap_m,
                fit_residual_m: (fitted - s.triangulation.point_m).norm(),
                fit_reprojection_px: [off(left, &px.left_px), off(right, &px.right_px)],
                reprojection_residual_px: s.reprojection_residual_px,
            }
        })
        .collect();

    let fit_rms_residual_m = (corners
        .iter()
        .map(|c| c.fit_residual_m.powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    // The fitted origin's covariance: σ²·(JᵀJ)⁻¹ of the pixel least squares, translation
    // block (the perturbation moves the origin by ρ directly), plus kinematics.
    let stereo_cov = information
        .try_inverse()
        .map(|inv| inv.fixed_view::<3, 3>(0, 0).into_owned() * settings.sigma_px.powi(2))
        .ok_or(PoseObservationError::Undetermined)?;
    let covariance_m2 = stereo_cov + arm.position_covariance(&input.fiducial, &input.joints_rad)?;
    let mut flags = merge_flags(sightings.into_iter().flat_map(|s| s.flags).collect());
    super::observation::flag_not_significant(&mut flags, &correction.translation_m, &covariance_m2);
    // The worst corner among those far in metres and off their pixels.
    if let Some((corner, c)) = corners
        .iter()
        .enumerate()
        .filter(|(_, c)| {
            c.fit_residual_m > settings.max_fit_residual_m
                && !c
                    .fit_reprojection_px
                    .iter()
                    .all(|p| *p <= settings.max_fit_reprojection_px)
        })
        .max_by(|a, b| a.1.fit_residual_m.total_cmp(&b.1.fit_residual_m))
    {
        flags.push(Flag::FitResidualLarge {
            corner,
            residual_m: c.fit_residual_m,
            reprojection_px: c.fit_reprojection_px[0].max(c.fit_reprojection_px[1]),
            max_m: settings.max_fit_residual_m,
        });
    }
    let angle_rad = correction.angle_rad();
    if angle_rad > settings.max_pointing_correction_rad {
        flags.push(Flag::PointingImplausible {
            angle_rad,
            max_rad: settings.max_pointing_correction_rad,
        });
    }
    flag_implausible(&mut flags, &correction.translation_m, settings);
    Ok(PoseObservation {
        observation: Observation {
            kinematic_position_m: kinematic_pose.translation.vector,
            stereo_position_m: stereo_pose.translation.vector,
            correction_m: correction.translation_m,
            ray_gap_m,
            convergence_angle_rad,
            range_m,
            reprojection_residual_px,
            predicted_sigma_m,
            covariance_m2,
            flags,
        },
        kinematic_pose,
        stereo_pose,
        correction,
        corners,
        fit_rms_residual_m,
    })
}

/// Largest Gauss–Newton steps of the reprojection refinement.
const REFINE_MAX_ITERATIONS: usize = 50;

/// The refinement has converged when a step moves the pose by less than this (metres and
/// radians): far below any fiducial's noise, and well above f64 rounding of metre-sized
/// coordinates (about 1e-16 m).
const REFINE_TOLERANCE: f64 = 1e-11;

/// Sum of squared pixel residuals of a pose, or `None` when a corner cannot be projected.
fn reprojection_cost(
    cams: [&CameraModel; 2],
    pose: &Isometry3<f64>,
    layout_m: &[Vector3<f64>],
    corners: &[CornerPixels],
) -> Option<f64> {
    let mut cost = 0.0;
    for (m, c) in layout_m.iter().zip(corners) {
        let x = (pose * Point3::from(*m)).coords;
        for (cam, px) in cams.iter().zip([&c.left_px, &c.right_px]) {
            cost += (cam.project_point(&x).ok()? - px).norm_squared();
        }
    }
    Some(cost)
}

/// Refine a fitted pose to the one whose corners reproject nearest the observed pixels
/// (least squares in pixels: the maximum-likelihood pose for equal pixel noise). The
/// closed-form fit weighs every triangulated corner alike, although a corner's range is
/// many times noisier than its position across the line of sight; the refinement weighs
/// each as the cameras see it. Gauss–Newton on a left perturbation `R ← exp(ω)·R`,
/// `t ← t + ρ`, halving a step that does not lower the cost. Also returns `JᵀJ` (pixels
/// per metre and per radian, squared) at the solution: times σ_px², its inverse is the
/// pose's covariance.
fn refine_by_reprojection(
    left: &CameraModel,
    right: &CameraModel,
    start: &Isometry3<f64>,
    layout_m: &[Vector3<f64>],
    corners: &[CornerPixels],
) -> Result<(Isometry3<f64>, Matrix6<f64>), PoseObservationError> {
    let cams = [left, right];
    let no_convergence = |last_step: f64| PoseObservationError::NoConvergence {
        iterations: REFINE_MAX_ITERATIONS,
        last_step,
    };
    let mut pose = *start;
    let mut cost =
        reprojection_cost(cams, &pose, layout_m, corners).ok_or(PoseObservationError::NotInView)?;
    let mut last_step = f64::INFINITY;
    for _ in 0..REFINE_MAX_ITERATIONS {
        let mut jtj = Matrix6::<f64>::zeros();
        let mut jtr = Vector6::<f64>::zeros();
        for (m, c) in layout_m.iter().zip(corners) {
            let rm = pose.rotation * m;
            let x = rm + pose.translation.vector;
            let mut d_x = Matrix3x6::<f64>::zeros();
            d_x.fixed_view_mut::<3, 3>(0, 0)
                .copy_from(&Matrix3::identity());
            d_x.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-hat(&rm)));
            for (cam, px) in cams.iter().zip([&c.left_px, &c.right_px]) {
                let p = cam
                    .project(&x)
                    .map_err(|_| PoseObservationError::NotInView)?;
                let j = p.jacobian_px_per_m * d_x;
                let r = p.pixel - px;
                jtj += j.transpose() * j;
                jtr += j.transpose() * r;
            }
        }
        let Some(step) = jtj.cholesky().map(|ch| -ch.solve(&jtr)) else {
            return Err(no_convergence(last_step));
        };
        let mut scale = 1.0;
        let mut accepted = None;
        for _ in 0..30 {
            let d = step * scale;
            let rho = Vector3::new(d[0], d[1], d[2]);
            let omega = Vector3::new(d[3], d[4], d[5]);
            let trial = Isometry3::from_parts(
                Translation3::from(pose.translation.vector + rho),
                UnitQuaternion::from_scaled_axis(omega) * pose.rotation,
            );
            if let Some(c) = reprojection_cost(cams, &trial, layout_m, corners)
                && c <= cost
            {
                accepted = Some((trial, c, rho.norm().max(omega.norm())));
                break;
            }
            scale *= 0.5;
        }
        let Some((trial, c, moved)) = accepted else {
            // No step lowers the cost: the pose is at the minimum to rounding, if the full
            // step was already negligible.
            let full = step
                .fixed_rows::<3>(0)
                .norm()
                .max(step.fixed_rows::<3>(3).norm());
            if full <= REFINE_TOLERANCE {
                return Ok((pose, jtj));
            }
            return Err(no_convergence(full));
        };
        pose = trial;
        cost = c;
        last_step = moved;
        if moved <= REFINE_TOLERANCE {
            return Ok((pose, jtj));
        }
    }
    Err(no_convergence(last_step))
}

/// The pixels at which ideal cameras see a fiducial's corners when the fiducial's frame
/// is at `rover_from_fiducial`: for tests, simulations and planning image acquisitions.
///
/// `None` when a corner cannot be projected (behind a camera).
pub fn project_corners(
    left: &CameraModel,
    right: &CameraModel,
    rover_from_fiducial: &Isometry3<f64>,
    layout_m: &[Vector3<f64>],
) -> Option<Vec<CornerPixels>> {
    layout_m
        .iter()
        .map(|m| {
            let p = (rover_from_fiducial * Point3::from(*m)).coords;
            Some(CornerPixels {
                left_px: left.project_point(&p).ok()?,
                right_px: right.project_point(&p).ok()?,
            })
        })
        .collect()
}
