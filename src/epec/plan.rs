//! Planning a placement (sol 2 of MER's loop, `docs/method.md`): choose the correction for the
//! designated target, solve IK for the uncorrected and the corrected target (the latter
//! seeded with the former, so a millimetre correction never flips the arm), predict the
//! error of the reuse, and say every doubt as a warning for the people who review it.
//!
//! Also the look-and-move step after a verification (sol 3): where the cameras saw the
//! tool, and the next commanded target.

use nalgebra::{Rotation3, Vector3};

use super::apply::{AppliedCorrection, Policy, StoredCorrection, select_correction};
use super::locality::LocalityModel;
use super::observation::vision_estimated_position;
use crate::geometry::kinematics::{
    ArmModel, IkError, IkSettings, IkTarget, azimuth_elevation_of, pointing_direction, wrap_angle,
};

/// A correction older than this many sols gets a warning.
pub const STALE_AFTER_SOLS: i64 = 30;

/// A joint moving more than this between the uncorrected and corrected solutions gets a
/// warning, radians.
pub const LARGE_JOINT_CHANGE_RAD: f64 = 0.1;

/// A warning for reviewers.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Warning {
    /// Stable snake_case code.
    pub code: &'static str,
    /// A sentence with the numbers.
    pub message: String,
}

fn warn(code: &'static str, message: String) -> Warning {
    Warning { code, message }
}

/// What a plan is made from.
#[derive(Debug, Clone)]
pub struct PlanRequest<'a> {
    /// The arm model (current version).
    pub arm: &'a ArmModel,
    /// The tool to place.
    pub tool: &'a str,
    /// The designated target.
    pub target: IkTarget,
    /// Stored vectors near the target (any order).
    pub candidates: &'a [StoredCorrection],
    /// How to pick among them.
    pub policy: Policy,
    /// The rover's locality model, when its history is long enough.
    pub locality: Option<LocalityModel>,
    /// The sol the plan is made on.
    pub sol: i64,
    /// IK settings.
    pub ik: IkSettings,
    /// Accuracy the placement must reach, metres (for the predicted-error warning).
    pub tolerance_m: f64,
    /// A correction chosen beforehand (a cached correction), used instead of choosing
    /// among `candidates` by `policy` (whose radius the warnings still quote).
    pub fixed: Option<AppliedCorrection>,
    /// The rotation of a full-pose correction to apply to the designated pointing
    /// (`R_kin·R_visᵀ`), when the plan applies one.
    pub pointing: Option<Rotation3<f64>>,
}

/// A computed plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The designated target.
    pub target: IkTarget,
    /// The target to command: `t + c`, pointing as designated or, with a pointing
    /// correction, the designated pointing turned by its rotation.
    pub corrected_target: IkTarget,
    /// Commanded minus designated azimuth and elevation, radians (zero without a pointing
    /// correction; the azimuth difference wrapped to (−π, π]).
    pub pointing_change_rad: [f64; 2],
    /// The correction and where it came from.
    pub correction: AppliedCorrection,
    /// Joints for the corrected target, radians.
    pub joints_rad: Vec<f64>,
    /// Joints for the uncorrected target, radians.
    pub uncorrected_joints_rad: Vec<f64>,
    /// Corrected minus uncorrected joints, radians.
    pub joint_change_rad: Vec<f64>,
    /// Configuration branch of both solutions.
    pub branch: String,
    /// Position residual of the corrected solution, metres.
    pub position_residual_m: f64,
    /// Pointing residual of the corrected solution, radians.
    pub pointing_residual_rad: f64,
    /// Expected error of the reuse from the locality model, metres.
    pub predicted_error_m: Option<f64>,
    /// Its 95 % upper prediction bound, metres.
    pub predicted_error_upper_m: Option<f64>,
    /// The distance both are judged at ([`AppliedCorrection::reuse_distance_m`]).
    pub reuse_distance_m: Option<f64>,
    /// Doubts for the reviewers.
    pub warnings: Vec<Warning>,
}

/// Which IK failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// The designated target itself cannot be solved.
    #[error("designated target: {0}")]
    Target(IkError),
    /// The corrected target cannot be solved in the uncorrected solution's branch.
    #[error("corrected target: {0}")]
    Corrected(IkError),
}

impl PlanError {
    /// The IK error inside.
    pub fn ik(&self) -> &IkError {
        match self {
            PlanError::Target(e) | PlanError::Corrected(e) => e,
        }
    }
}

/// Plan a placement.
///
/// # Errors
/// [`PlanError`] when IK fails for the designated or the corrected target.
pub fn plan_placement(req: &PlanRequest<'_>) -> Result<Plan, PlanError> {
    let uncorrected = req
        .arm
        .inverse(req.tool, &req.target, None, &req.ik)
        .map_err(PlanError::Target)?;
    let correction = match &req.fixed {
        Some(c) => c.clone(),
        None => select_correction(&req.target.position_m, req.candidates, &req.policy),
    };
    let (azimuth_rad, elevation_rad) = match &req.pointing {
        None => (req.target.azimuth_rad, req.target.elevation_rad),
        Some(rotation) => azimuth_elevation_of(
            &(rotation * pointing_direction(req.target.azimuth_rad, req.target.elevation_rad)),
        ),
    };
    let corrected_target = IkTarget {
        position_m: req.target.position_m + correction.vector_m,
        azimuth_rad,
        elevation_rad,
    };
    let pointing_change_rad = [
        wrap_angle(azimuth_rad - req.target.azimuth_rad),
        elevation_rad - req.target.elevation_rad,
    ];
    let corrected = req
        .arm
        .inverse(
            req.tool,
            &corrected_target,
            Some(&uncorrected.joints_rad),
            &req.ik,
        )
        .map_err(PlanError::Corrected)?;
    let joint_change_rad: Vec<f64> = corrected
        .joints_rad
        .iter()
        .zip(&uncorrected.joints_rad)
        .map(|(a, b)| a - b)
        .collect();

    let mut warnings = Vec::new();
    match (&req.policy, correction.sources.is_empty(), correction.nearest_accepted_distance_m) {
        (Policy::None, _, _) => warnings.push(warn(
            "not_corrected",
            "policy none: the target is commanded without correction".into(),
        )),
        (_, true, Some(d)) => warnings.push(warn(
            "no_correction_in_range",
            format!(
                "no accepted correction within {} m of the target (nearest is {d:.3} m away): the target is not corrected",
                req.policy.max_distance_m().unwrap_or(0.0)
            ),
        )),
        (_, true, None) => warnings.push(warn(
            "no_correction_in_range",
            format!(
                "no accepted correction for this arm model within {} m of the target: the target is not corrected",
                req.policy.max_distance_m().unwrap_or(0.0)
            ),
        )),
        _ => {}
    }
    if let Some(oldest) = correction.sources.iter().map(|s| s.sol).min() {
        let age = req.sol - oldest;
        if age >= STALE_AFTER_SOLS {
            warnings.push(warn(
                "stale_correction",
                format!("the correction was measured on sol {oldest}, {age} sols before this plan; the arm or cameras may have changed"),
            ));
        }
        if age < 0 {
            warnings.push(warn(
                "correction_from_later_sol",
                format!(
                    "the correction comes from sol {oldest}, after this plan's sol {}",
                    req.sol
                ),
            ));
        }
    }
    // A blend is one reuse at its sources' weighted mean distance, as its verification is
    // stored in the history the model and its bound were fitted to.
    let reuse_distance_m = correction.reuse_distance_m();
    let (predicted_error_m, predicted_error_upper_m) = match (&req.locality, reuse_distance_m) {
        (Some(model), Some(d)) => (
            Some(model.predicted_error_m(d)),
            model.predicted_error_upper_m(d),
        ),
        _ => (None, None),
    };
    match predicted_error_m {
        Some(e) if e > req.tolerance_m => warnings.push(warn(
            "predicted_error_above_tolerance",
            format!(
                "the locality model predicts {e:.6} m of error for this reuse, above the {} m tolerance: consider imaging the fiducial near the target",
                req.tolerance_m
            ),
        )),
        None if !correction.sources.is_empty() => warnings.push(warn(
            "no_locality_model",
            "too few verifications to predict the error of this reuse".into(),
        )),
        _ => {}
    }
    let max_change = joint_change_rad.iter().map(|x| x.abs()).fold(0.0, f64::max);
    if max_change > LARGE_JOINT_CHANGE_RAD {
        warnings.push(warn(
            "large_joint_change",
            format!("the correction moves a joint by {max_change:.3} rad: the arm is near a singularity here"),
        ));
    }
    Ok(Plan {
        target: req.target,
        corrected_target,
        pointing_change_rad,
        correction,
        joints_rad: corrected.joints_rad,
        uncorrected_joints_rad: uncorrected.joints_rad,
        joint_change_rad,
        branch: corrected.branch.label(),
        position_residual_m: corrected.position_residual_m,
        pointing_residual_rad: corrected.pointing_residual_rad,
        predicted_error_m,
        predicted_error_upper_m,
        reuse_distance_m,
        warnings,
    })
}

/// Where the cameras saw the tool after a move, and what to do next.
#[derive(Debug, Clone, PartialEq)]
pub struct LookAndMove {
    /// Where the cameras see the tool: `FK(tool) − c`, metres.
    pub vision_tool_position_m: Vector3<f64>,
    /// `|vision_tool_position − target|`, metres.
    pub final_error_m: f64,
    /// True within the tolerance.
    pub verified: bool,
    /// For a miss: the next commanded target, `commanded + (target − seen)`.
    pub next_commanded: Option<IkTarget>,
}

/// The look-and-move step (EPEC paper §3; `docs/method.md`): with the verification's own
/// correction `c` measured at the tool, the cameras see the tool at `FK(tool) − c`; a miss
/// moves the next command by the same amount.
///
/// # Errors
/// [`crate::geometry::kinematics::KinematicsError`] for an unknown tool or bad joints.
pub fn look_and_move(
    arm: &ArmModel,
    tool: &str,
    joints_rad: &[f64],
    correction_m: &Vector3<f64>,
    target: &IkTarget,
    commanded: &IkTarget,
    tolerance_m: f64,
) -> Result<LookAndMove, crate::geometry::kinematics::KinematicsError> {
    let seen = vision_estimated_position(arm, tool, joints_rad, correction_m)?;
    let miss = target.position_m - seen;
    let final_error_m = miss.norm();
    let verified = final_error_m <= tolerance_m;
    Ok(LookAndMove {
        vision_tool_position_m: seen,
        final_error_m,
        verified,
        next_commanded: (!verified).then(|| IkTarget {
            position_m: commanded.position_m + miss,
            ..*commanded
        }),
    })
}
