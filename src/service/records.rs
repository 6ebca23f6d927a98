//! The documents the workflow stores and shows as they are: a plan as it was computed
//! (kept as JSON with the placement, returned unchanged by every later read) and the
//! quality flags of an observation. They are the record people review, so their shape is
//! fixed here, once, for the store and for the wire; `api::dto` re-exports them.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// A tool pose target: position plus pointing of the tool's z-axis (MER's azimuth and
/// elevation; rover frame, z down, so positive elevation points down).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct TargetPose {
    /// Tool point in the rover frame, metres.
    #[schema(min_items = 3, max_items = 3)]
    pub position_m: [f64; 3],
    /// Azimuth of the tool z-axis, radians.
    pub azimuth_rad: f64,
    /// Elevation of the tool z-axis, radians.
    pub elevation_rad: f64,
}

/// A target designated by its stereo pixels (triangulated with the named pair's current
/// version) plus pointing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PixelTarget {
    /// Stereo pair name.
    pub stereo_pair: String,
    /// Target pixel in the left image.
    #[schema(min_items = 2, max_items = 2)]
    pub left_pixel: [f64; 2],
    /// Target pixel in the right image.
    #[schema(min_items = 2, max_items = 2)]
    pub right_pixel: [f64; 2],
    /// Azimuth of the tool z-axis, radians.
    pub azimuth_rad: f64,
    /// Elevation of the tool z-axis, radians.
    pub elevation_rad: f64,
}

/// A quality flag.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FlagDto {
    /// Stable code.
    pub code: String,
    /// A sentence with the numbers.
    pub message: String,
    /// True when the flag keeps the vector from being applied.
    pub rejects: bool,
}

/// One vector that contributed to a correction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SourceDto {
    /// Correction id.
    pub correction_id: i64,
    /// Distance from the target, metres.
    pub distance_m: f64,
    /// Its sol.
    pub sol: i64,
    /// Weight in the blend.
    pub weight: f64,
    /// Angle between its gravity direction and the plan's `gravity_rover`, radians (null
    /// when either is unknown).
    #[serde(default)]
    pub gravity_angle_rad: Option<f64>,
}

/// The correction a plan applies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct CorrectionDto {
    /// Added to the target position, metres.
    #[schema(min_items = 3, max_items = 3)]
    pub vector_m: [f64; 3],
    /// `nearest`, `idw`, `none`, or `iteration` for a plan that follows a verification.
    pub policy: String,
    /// Reuse radius, metres.
    pub max_distance_m: Option<f64>,
    /// The vectors used, nearest first.
    pub sources: Vec<SourceDto>,
    /// Distance to the nearest applicable vector, metres.
    pub nearest_distance_m: Option<f64>,
    /// The rover's gravity direction the plan was made for (null when not given).
    #[serde(default)]
    #[schema(min_items = 3, max_items = 3)]
    pub gravity_rover: Option<[f64; 3]>,
    /// The attitude filter applied, radians (null: none).
    #[serde(default)]
    pub max_gravity_angle_rad: Option<f64>,
}

/// A warning for reviewers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct WarningDto {
    /// Stable code.
    pub code: String,
    /// A sentence with the numbers.
    pub message: String,
}

/// A target given as pixels, with its triangulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct TriangulatedTarget {
    /// What was sent.
    pub pixels: PixelTarget,
    /// Stereo-pair version used.
    pub stereo_pair_version: i64,
    /// Ray gap, metres.
    pub ray_gap_m: f64,
}

/// The immutable part of a placement (stored as it was computed).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct PlanDoc {
    /// The designated target.
    pub target: TargetPose,
    /// Present when the target was given as pixels.
    pub target_pixels: Option<TriangulatedTarget>,
    /// The target to command.
    pub corrected_target: TargetPose,
    /// The correction.
    pub correction: CorrectionDto,
    /// Joints for the corrected target, radians.
    pub joints_rad: Vec<f64>,
    /// Joints for the uncorrected target, radians.
    pub uncorrected_joints_rad: Vec<f64>,
    /// Corrected minus uncorrected, radians.
    pub joint_change_rad: Vec<f64>,
    /// Configuration branch.
    pub branch: String,
    /// IK position residual, metres.
    pub position_residual_m: f64,
    /// IK pointing residual, radians.
    pub pointing_residual_rad: f64,
    /// Predicted error of the reuse, metres (null without a locality model).
    pub predicted_error_m: Option<f64>,
    /// Accuracy required, metres.
    pub tolerance_m: f64,
    /// Warnings.
    pub warnings: Vec<WarningDto>,
}
