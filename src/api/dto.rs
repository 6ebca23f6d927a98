//! Wire types: JSON in snake_case with units in field names, and their OpenAPI schemas.
//! Conversions to the use cases' validated inputs happen once, in `convert`. The stored
//! documents (plans, flags) are defined by the service and re-exported here.

use serde::{Deserialize, Serialize};
use serde_json::Value;
use utoipa::ToSchema;

pub use crate::service::records::{
    CacheMember, CachedDetail, CornerResult, Correction, Detector, FlagDto, PixelTarget, PlanDoc,
    Pointing, PoseCorrectionDto, PoseDetail, Source, TargetPose, TriangulatedTarget, WarningDto,
};

/// A placement target: a pose, or stereo pixels plus pointing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(untagged)]
pub enum TargetInput {
    /// Position and pointing.
    Pose(TargetPose),
    /// Stereo pixels and pointing.
    Pixels(PixelTarget),
}

/// A camera model as JSON vectors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(as = CameraVectors)]
#[serde(deny_unknown_fields)]
pub struct CameraJson {
    /// `cahv`, `cahvor` or `cahvore`.
    pub kind: String,
    /// CAHVORE type 1 (perspective), 2 (fisheye) or 3 (general).
    #[serde(default)]
    pub cahvore_type: Option<u8>,
    /// CAHVORE linearity (type 3 only; 1 for type 1, 0 for type 2).
    #[serde(default)]
    pub linearity: Option<f64>,
    /// Centre, metres.
    #[schema(min_items = 3, max_items = 3)]
    pub c: [f64; 3],
    /// Unit optical axis.
    #[schema(min_items = 3, max_items = 3)]
    pub a: [f64; 3],
    /// Horizontal vector, pixels.
    #[schema(min_items = 3, max_items = 3)]
    pub h: [f64; 3],
    /// Vertical vector, pixels.
    #[schema(min_items = 3, max_items = 3)]
    pub v: [f64; 3],
    /// Unit distortion axis (CAHVOR, CAHVORE).
    #[serde(default)]
    #[schema(min_items = 3, max_items = 3)]
    pub o: Option<[f64; 3]>,
    /// Radial distortion (CAHVOR, CAHVORE).
    #[serde(default)]
    #[schema(min_items = 3, max_items = 3)]
    pub r: Option<[f64; 3]>,
    /// Entrance-pupil terms (CAHVORE).
    #[serde(default)]
    #[schema(min_items = 3, max_items = 3)]
    pub e: Option<[f64; 3]>,
    /// Image size `[width, height]`, pixels.
    #[serde(default)]
    #[schema(min_items = 2, max_items = 2)]
    pub dimensions_px: Option<[u32; 2]>,
}

/// A camera model: JPL text (as in a `.cahvore` file), a PDS image label (its
/// `GEOMETRIC_CAMERA_MODEL` is read), or JSON vectors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(untagged)]
pub enum CameraInput {
    /// The JPL camera-model file text.
    Text(String),
    /// JSON vectors.
    Json(Box<CameraJson>),
}

/// A stereo pair to register (a new version when the name exists).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct StereoPairInput {
    /// Pair name, e.g. `front_hazcam`.
    pub name: String,
    /// σ of the fiducial detection in these images, pixels (0 to 10; default 0.3): the
    /// stereo part of every correction vector's covariance.
    #[serde(default)]
    pub pixel_sigma_px: Option<f64>,
    /// Left eye.
    pub left: CameraInput,
    /// Right eye.
    pub right: CameraInput,
    /// Provenance notes (say here when an eye is a stand-in).
    #[serde(default)]
    pub notes: String,
    /// Refuse with 409 unless the pair's current version is this (0 for a new name).
    #[serde(default)]
    pub expected_current_version: Option<i64>,
}

/// `POST /v1/rovers`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateRoverRequest {
    /// Unique short name (lowercase letters, digits, `-` and `_`).
    pub name: String,
    /// Human name.
    #[serde(default)]
    pub display_name: String,
    /// Provenance notes.
    #[serde(default)]
    pub notes: String,
    /// An `epec-arm-model/1` document.
    #[schema(value_type = Object)]
    pub arm_model: Value,
    /// Its stereo pairs.
    #[serde(default)]
    pub stereo_pairs: Vec<StereoPairInput>,
}

/// `POST /v1/rovers/{rover}/arm-models`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ArmModelRequest {
    /// An `epec-arm-model/1` document.
    #[schema(value_type = Object)]
    pub arm_model: Value,
    /// Refuse with 409 unless the current version is this.
    #[serde(default)]
    pub expected_current_version: Option<i64>,
}

/// A model version reference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct VersionRef {
    /// Name (stereo pairs) or `arm`.
    pub name: String,
    /// Version number.
    pub version: i64,
}

/// A rover in a listing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RoverSummary {
    /// Short name.
    pub name: String,
    /// Human name.
    pub display_name: String,
    /// Provenance notes.
    pub notes: String,
    /// Current arm-model version.
    pub arm_model_version: i64,
    /// Current stereo-pair versions.
    pub stereo_pairs: Vec<VersionRef>,
    /// RFC 3339.
    pub created_at: String,
}

/// `GET /v1/rovers`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RoverList {
    /// The rovers.
    pub items: Vec<RoverSummary>,
}

/// An arm-model version.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ArmModelVersion {
    /// Version number.
    pub version: i64,
    /// The document.
    #[schema(value_type = Object)]
    pub arm_model: Value,
    /// RFC 3339.
    pub created_at: String,
}

/// A stereo-pair version.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct StereoPairVersion {
    /// Pair name.
    pub name: String,
    /// Version number.
    pub version: i64,
    /// Left eye, JPL text.
    pub left_model: String,
    /// Right eye, JPL text.
    pub right_model: String,
    /// Provenance notes.
    pub notes: String,
    /// RFC 3339.
    pub created_at: String,
    /// σ of its fiducial detection, pixels.
    pub pixel_sigma_px: f64,
}

/// `GET /v1/rovers/{rover}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RoverDetail {
    /// Short name.
    pub name: String,
    /// Human name.
    pub display_name: String,
    /// Provenance notes.
    pub notes: String,
    /// Current arm model.
    pub arm_model: ArmModelVersion,
    /// Current stereo pairs.
    pub stereo_pairs: Vec<StereoPairVersion>,
    /// RFC 3339.
    pub created_at: String,
}

/// One corner of a fiducial in both images.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CornerPixelsInput {
    /// The corner in the left image `(sample, line)`.
    #[schema(min_items = 2, max_items = 2)]
    pub left_pixel: [f64; 2],
    /// The corner in the right image.
    #[schema(min_items = 2, max_items = 2)]
    pub right_pixel: [f64; 2],
}

/// A fiducial observation from one sol's stereo images.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ObservationRequest {
    /// Sol of the images.
    pub sol: i64,
    /// Fiducial tool-frame name.
    pub fiducial: String,
    /// Joint angles when the images were taken, radians.
    pub joints_rad: Vec<f64>,
    /// Stereo pair name.
    pub stereo_pair: String,
    /// Fiducial pixel, left image `(sample, line)`; with `right_pixel`, for a point
    /// fiducial (or a fiducial's origin). Give these or `corners`.
    #[serde(default)]
    #[schema(min_items = 2, max_items = 2)]
    pub left_pixel: Option<[f64; 2]>,
    /// Fiducial pixel, right image.
    #[serde(default)]
    #[schema(min_items = 2, max_items = 2)]
    pub right_pixel: Option<[f64; 2]>,
    /// For a fiducial with a corner layout in the arm model: each corner's pixels, in the
    /// layout's order (in place of `left_pixel` and `right_pixel`). The service
    /// triangulates each corner and fits the fiducial's pose.
    #[serde(default)]
    #[schema(min_items = 1, max_items = 64)]
    pub corners: Option<Vec<CornerPixelsInput>>,
    /// What the fiducial detector reported (`saturation_fraction`, `contrast`, `score`):
    /// any saturated pixel in the fiducial rejects the vector (`saturated`).
    #[serde(default)]
    pub detector: Option<Detector>,
    /// The gravity direction in the rover frame when the images were taken (a unit
    /// vector; its length may differ from 1 by at most 1e-3). Arm droop changes with
    /// tilt, so placements can prefer vectors measured at a similar attitude.
    #[serde(default)]
    #[schema(min_items = 3, max_items = 3)]
    pub gravity_rover: Option<[f64; 3]>,
    /// Joint temperatures when the images were taken, °C by name (at most 32; −273.15
    /// to 200 °C).
    #[serde(default)]
    pub temperatures_c: Option<std::collections::BTreeMap<String, f64>>,
}

/// A batch of observations, stored all or nothing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ObservationBatchRequest {
    /// The observations.
    pub observations: Vec<ObservationRequest>,
}

/// The outlier test of a new vector against its stored neighbours.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Outlier {
    /// Neighbours within 0.10 m (same arm model, accepted).
    pub neighbours: usize,
    /// Robust z-score; null with fewer than 3 neighbours.
    pub score: Option<f64>,
    /// Median neighbour vector, metres (null without neighbours).
    #[schema(min_items = 3, max_items = 3)]
    pub median_m: Option<[f64; 3]>,
}

/// A stored observation with what was computed from it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ObservationResponse {
    /// Observation id.
    pub id: i64,
    /// Rover name.
    pub rover: String,
    /// `observation` or `verification`.
    pub purpose: String,
    /// Sol of the images.
    pub sol: i64,
    /// Fiducial.
    pub fiducial: String,
    /// Joint angles, radians.
    pub joints_rad: Vec<f64>,
    /// Arm-model version used.
    pub arm_model_version: i64,
    /// Stereo pair and version used.
    pub stereo_pair: VersionRef,
    /// Left pixel (for a full-pose observation, the corners' mean pixel).
    #[schema(min_items = 2, max_items = 2)]
    pub left_pixel: [f64; 2],
    /// Right pixel (likewise).
    #[schema(min_items = 2, max_items = 2)]
    pub right_pixel: [f64; 2],
    /// `p_kin`, metres (for a full-pose observation, of the fiducial's origin; likewise
    /// `p_vis` is the fitted origin, the ray gap, reprojection residuals and predicted σ
    /// the worst corner's, the convergence angle the narrowest, the ranges the corners'
    /// mean).
    #[schema(min_items = 3, max_items = 3)]
    pub kinematic_position_m: [f64; 3],
    /// `p_vis` (the vector's anchor), metres.
    #[schema(min_items = 3, max_items = 3)]
    pub stereo_position_m: [f64; 3],
    /// `p_kin − p_vis`, metres.
    #[schema(min_items = 3, max_items = 3)]
    pub correction_m: [f64; 3],
    /// Its length, metres.
    pub correction_norm_m: f64,
    /// Id of the stored correction vector.
    pub correction_id: i64,
    /// Stereo ray gap, metres.
    pub ray_gap_m: f64,
    /// Angle between the rays, radians.
    pub convergence_angle_rad: f64,
    /// Distance along each ray, metres.
    #[schema(min_items = 2, max_items = 2)]
    pub range_m: [f64; 2],
    /// Reprojection residual of `p_vis` in each eye, pixels.
    #[schema(min_items = 2, max_items = 2)]
    pub reprojection_residual_px: [f64; 2],
    /// Predicted stereo position σ along its worst axis for the pair's pixel σ, metres.
    pub predicted_sigma_m: f64,
    /// Whether the vector may be applied.
    pub accepted: bool,
    /// Quality flags.
    pub flags: Vec<FlagDto>,
    /// RFC 3339.
    pub created_at: String,
    /// Covariance of the correction, m² (stereo from the pair's pixel σ, plus kinematics
    /// from the arm model's joint-reading σ; null for vectors stored before covariances
    /// were kept).
    #[serde(default)]
    pub covariance_m2: Option<[[f64; 3]; 3]>,
    /// Standard deviations along the covariance's principal axes, largest first, m.
    #[serde(default)]
    #[schema(min_items = 3, max_items = 3)]
    pub sigma_m: Option<[f64; 3]>,
    /// What the fiducial detector reported, when given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detector: Option<Detector>,
    /// For a full-pose observation: each corner's pixels, triangulation and fit residual,
    /// in the layout's order (null for a point observation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub corners: Option<Vec<CornerResult>>,
    /// For a full-pose observation: the pose correction (null for a point observation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose_correction: Option<PoseCorrectionDto>,
    /// For a full-pose observation: root mean square of the corners' fit residuals,
    /// metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit_rms_residual_m: Option<f64>,
    /// For a full-pose observation: the fiducial's rotation by kinematics, row-major.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kinematic_rotation: Option<[[f64; 3]; 3]>,
    /// For a full-pose observation: the fiducial's rotation fitted to its corners.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stereo_rotation: Option<[[f64; 3]; 3]>,
    /// The product ids of the labels it was read from (empty when typed in).
    pub source_products: Vec<String>,
    /// The gravity direction in the rover frame at image time (null when not given).
    #[schema(min_items = 3, max_items = 3)]
    pub gravity_rover: Option<[f64; 3]>,
    /// Joint temperatures at image time, °C by name (empty when not given).
    pub temperatures_c: std::collections::BTreeMap<String, f64>,
}

/// The response of a batch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ObservationBatchResponse {
    /// In request order.
    pub items: Vec<ObservationResponse>,
}

/// Query of `GET /v1/rovers/{rover}/corrections`.
#[derive(
    Debug, Clone, PartialEq, Default, Serialize, Deserialize, ToSchema, utoipa::IntoParams,
)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct CorrectionsQuery {
    /// `X,Y,Z` in metres: only vectors anchored within `radius_m` of it.
    pub near: Option<String>,
    /// Radius for `near`, metres (required with it).
    pub radius_m: Option<f64>,
    /// First sol, inclusive.
    pub sol_min: Option<i64>,
    /// Last sol, inclusive.
    pub sol_max: Option<i64>,
    /// Page size, 1–1000 (default 100).
    pub limit: Option<i64>,
    /// `next_cursor` of the previous page.
    pub cursor: Option<String>,
    /// Only vectors that may be applied.
    pub accepted_only: Option<bool>,
    /// `json` (default: one page), or an export of the whole filtered history from
    /// `cursor` on: `csv` (as `Accept: text/csv` asks) or `jsonl` (one JSON object a
    /// line). An export takes no `limit`.
    pub format: Option<String>,
}

/// A correction vector in the history.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct CorrectionItem {
    /// Correction id.
    pub id: i64,
    /// Sol of its observation.
    pub sol: i64,
    /// Anchor (`p_vis`), metres.
    #[schema(min_items = 3, max_items = 3)]
    pub location_m: [f64; 3],
    /// `p_kin − p_vis`, metres.
    #[schema(min_items = 3, max_items = 3)]
    pub correction_m: [f64; 3],
    /// Its length, metres.
    pub correction_norm_m: f64,
    /// Whether it may be applied.
    pub accepted: bool,
    /// Source observation.
    pub observation_id: i64,
    /// Arm-model version it was computed with.
    pub arm_model_version: i64,
    /// Stereo pair and version.
    pub stereo_pair: VersionRef,
    /// 5 cm workspace-cell key.
    pub cell_key: i64,
    /// Distance from `near`, metres (with `near` only).
    pub distance_m: Option<f64>,
    /// Gravity direction in the rover frame when its images were taken (null when not
    /// given).
    #[schema(min_items = 3, max_items = 3)]
    pub gravity_rover: Option<[f64; 3]>,
    /// Covariance of the correction, m² (stereo from the pair's pixel σ, plus kinematics
    /// from the arm model's joint-reading σ; null for vectors stored before covariances
    /// were kept).
    #[serde(default)]
    pub covariance_m2: Option<[[f64; 3]; 3]>,
    /// Standard deviations along the covariance's principal axes, largest first, m.
    #[serde(default)]
    #[schema(min_items = 3, max_items = 3)]
    pub sigma_m: Option<[f64; 3]>,
    /// For a full-pose vector: its pose correction (null for a point vector).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose_correction: Option<PoseCorrectionDto>,
    /// RFC 3339.
    pub created_at: String,
}

/// A page of correction history.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct CorrectionPage {
    /// The vectors, by id.
    pub items: Vec<CorrectionItem>,
    /// Pass as `cursor` for the next page; null on the last.
    pub next_cursor: Option<String>,
}

/// `POST /v1/rovers/{rover}/placements`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PlacementRequest {
    /// Sol the plan is made on.
    pub sol: i64,
    /// Instrument to place.
    pub tool: String,
    /// The designated target.
    pub target: TargetInput,
    /// `nearest` (default), `idw`, `none`, or `cached` with `cached_correction_id`.
    #[serde(default)]
    pub policy: Option<String>,
    /// Reuse radius, metres (default 0.10).
    #[serde(default)]
    pub max_distance_m: Option<f64>,
    /// Neighbours for `idw` (default 4).
    #[serde(default)]
    pub k: Option<usize>,
    /// Accuracy the placement must reach, metres (default 0.001).
    #[serde(default)]
    pub tolerance_m: Option<f64>,
    /// Who proposes it (or the `X-Epec-Actor` header).
    #[serde(default)]
    pub actor: Option<String>,
    /// Why.
    #[serde(default)]
    pub comment: Option<String>,
    /// A proposed or approved placement this one replaces.
    #[serde(default)]
    pub supersedes: Option<i64>,
    /// The rover's gravity direction in the rover frame now (a unit vector): each
    /// source's angle from it is reported.
    #[serde(default)]
    #[schema(min_items = 3, max_items = 3)]
    pub gravity_rover: Option<[f64; 3]>,
    /// Use only vectors whose gravity direction is within this angle of `gravity_rover`,
    /// radians (0 to π; needs `gravity_rover`; vectors of unknown attitude are passed
    /// over).
    #[serde(default)]
    pub max_gravity_angle_rad: Option<f64>,
    /// With `policy` `cached`: the cached correction to apply (its mean vector, and its
    /// rotation when `apply_pointing_correction` is set).
    #[serde(default)]
    pub cached_correction_id: Option<i64>,
    /// Also correct the pointing (azimuth and elevation) with a full-pose correction's
    /// rotation: the cached correction's with `policy` `cached`, else the nearest
    /// accepted full-pose vector within `max_distance_m`. Default false (EPEC's position
    /// correction only, pointing as designated).
    #[serde(default)]
    pub apply_pointing_correction: Option<bool>,
    /// With `policy` `idw`: `distance` (default, weights 1/d) or `inverse_covariance`
    /// (matrix weights Σ⁻¹/d, so each axis leans on the vectors that measured it best;
    /// distance weights when a source has no covariance).
    #[serde(default)]
    pub idw_weighting: Option<String>,
}

/// One status change.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Event {
    /// Before (null at creation).
    pub from_status: Option<String>,
    /// After.
    pub to_status: String,
    /// Who.
    pub actor: String,
    /// Sol.
    pub sol: i64,
    /// Why.
    pub comment: String,
    /// RFC 3339.
    pub at: String,
    /// SHA-256 of the uplink product this approval froze or this uplink sent (null for
    /// the other steps).
    #[serde(default)]
    pub content_sha256: Option<String>,
}

/// A verification summary in a placement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct VerificationSummary {
    /// Verification id.
    pub id: i64,
    /// Sol of the images.
    pub sol: i64,
    /// Final error, metres.
    pub final_error_m: f64,
    /// Tolerance, metres.
    pub tolerance_m: f64,
    /// `verified` or `needs_iteration`.
    pub status: String,
    /// Its observation.
    pub observation_id: i64,
    /// The next iteration's placement.
    pub next_placement_id: Option<i64>,
}

/// A placement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct PlacementResponse {
    /// Placement id.
    pub id: i64,
    /// Rover name.
    pub rover: String,
    /// Sol planned.
    pub sol: i64,
    /// Tool.
    pub tool: String,
    /// `proposed`, `approved`, `uplinked`, `verified`, `needs_iteration`, `rejected` or
    /// `superseded`.
    pub status: String,
    /// 1 for a first plan.
    pub iteration: i64,
    /// The plan this one follows.
    pub previous_placement_id: Option<i64>,
    /// Arm-model version used.
    pub arm_model_version: i64,
    /// The plan.
    #[serde(flatten)]
    pub plan: PlanDoc,
    /// SHA-256 (hex) of the uplink product frozen at approval (null before approval):
    /// `GET /v1/placements/{id}/uplink-product` answers those bytes.
    #[serde(default)]
    pub content_sha256: Option<String>,
    /// Status history, oldest first.
    pub history: Vec<Event>,
    /// Verifications, oldest first.
    pub verifications: Vec<VerificationSummary>,
    /// RFC 3339.
    pub created_at: String,
    /// RFC 3339.
    pub updated_at: String,
}

/// `POST /v1/placements/{id}/approve | reject | uplink`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct TransitionRequest {
    /// Sol of the decision.
    pub sol: i64,
    /// Why.
    pub comment: String,
    /// Who (or the `X-Epec-Actor` header); required.
    #[serde(default)]
    pub actor: Option<String>,
}

/// `POST /v1/placements/{id}/verification`: the fiducial seen after the move.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct VerificationRequest {
    /// Sol of the images.
    pub sol: i64,
    /// Fiducial tool-frame name.
    pub fiducial: String,
    /// Joint angles reported after the move, radians.
    pub joints_rad: Vec<f64>,
    /// Stereo pair name.
    pub stereo_pair: String,
    /// Fiducial pixel, left image `(sample, line)`; with `right_pixel`, for a point
    /// fiducial (or a fiducial's origin). Give these or `corners`.
    #[serde(default)]
    #[schema(min_items = 2, max_items = 2)]
    pub left_pixel: Option<[f64; 2]>,
    /// Fiducial pixel, right image.
    #[serde(default)]
    #[schema(min_items = 2, max_items = 2)]
    pub right_pixel: Option<[f64; 2]>,
    /// For a fiducial with a corner layout in the arm model: each corner's pixels, in the
    /// layout's order (in place of `left_pixel` and `right_pixel`). The service
    /// triangulates each corner and fits the fiducial's pose.
    #[serde(default)]
    #[schema(min_items = 1, max_items = 64)]
    pub corners: Option<Vec<CornerPixelsInput>>,
    /// What the fiducial detector reported (`saturation_fraction`, `contrast`, `score`):
    /// any saturated pixel in the fiducial rejects the vector (`saturated`).
    #[serde(default)]
    pub detector: Option<Detector>,
    /// The gravity direction in the rover frame when the images were taken (a unit
    /// vector; its length may differ from 1 by at most 1e-3). Arm droop changes with
    /// tilt, so placements can prefer vectors measured at a similar attitude.
    #[serde(default)]
    #[schema(min_items = 3, max_items = 3)]
    pub gravity_rover: Option<[f64; 3]>,
    /// Joint temperatures when the images were taken, °C by name (at most 32; −273.15
    /// to 200 °C).
    #[serde(default)]
    pub temperatures_c: Option<std::collections::BTreeMap<String, f64>>,
    /// Optional, metres. The verification is always judged against the tolerance the plan
    /// was approved with; a value other than that one is refused (422
    /// `tolerance-mismatch`) and nothing is stored.
    #[serde(default)]
    pub tolerance_m: Option<f64>,
    /// Who (or the `X-Epec-Actor` header); required.
    #[serde(default)]
    pub actor: Option<String>,
    /// Comment.
    #[serde(default)]
    pub comment: Option<String>,
}

/// The outcome of a verification.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct VerificationResponse {
    /// Verification id.
    pub id: i64,
    /// Placement verified.
    pub placement_id: i64,
    /// `|vision-estimated tool position − target|`, metres.
    pub final_error_m: f64,
    /// `verified` or `needs_iteration`.
    pub status: String,
    /// Tolerance used, metres.
    pub tolerance_m: f64,
    /// Where the cameras see the tool, metres.
    #[schema(min_items = 3, max_items = 3)]
    pub vision_tool_position_m: [f64; 3],
    /// The verification's observation (its vector is stored).
    pub observation: ObservationResponse,
    /// The next iteration, proposed, for a miss.
    pub next_placement: Option<Box<PlacementResponse>>,
    /// Warnings.
    pub warnings: Vec<WarningDto>,
    /// Reported minus uplinked joints, radians, each the short way round. A verification
    /// whose joints differ from the plan's by more than the service's tracking tolerance
    /// (default 0.01 rad) is refused with `joints-off-plan` and stores nothing.
    pub joint_tracking_rad: Vec<f64>,
}

/// `POST /v1/geometry/project`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ProjectRequest {
    /// The camera.
    pub camera: CameraInput,
    /// Rover-frame point, metres.
    #[schema(min_items = 3, max_items = 3)]
    pub point_m: [f64; 3],
}

/// Projection result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ProjectResponse {
    /// `(sample, line)`.
    #[schema(min_items = 2, max_items = 2)]
    pub pixel: [f64; 2],
    /// Distance along A, metres.
    pub range_m: f64,
    /// d(pixel)/d(point), pixels per metre.
    #[schema(schema_with = crate::api::openapi::matrix_2x3)]
    pub jacobian_px_per_m: [[f64; 3]; 2],
    /// Whether the pixel is on the image.
    pub in_image: bool,
    /// Warnings about the camera models as given (an axis that is not unit length).
    pub warnings: Vec<WarningDto>,
}

/// `POST /v1/geometry/unproject`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct UnprojectRequest {
    /// The camera.
    pub camera: CameraInput,
    /// `(sample, line)`.
    #[schema(min_items = 2, max_items = 2)]
    pub pixel: [f64; 2],
}

/// A ray.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct UnprojectResponse {
    /// Origin, metres.
    #[schema(min_items = 3, max_items = 3)]
    pub origin_m: [f64; 3],
    /// Unit direction.
    #[schema(min_items = 3, max_items = 3)]
    pub direction: [f64; 3],
    /// Whether the pixel is on the image.
    pub in_image: bool,
    /// Warnings about the camera models as given (an axis that is not unit length).
    pub warnings: Vec<WarningDto>,
}

/// `POST /v1/geometry/triangulate`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct TriangulateRequest {
    /// Left camera.
    pub left: CameraInput,
    /// Right camera.
    pub right: CameraInput,
    /// Left pixel.
    #[schema(min_items = 2, max_items = 2)]
    pub left_pixel: [f64; 2],
    /// Right pixel.
    #[schema(min_items = 2, max_items = 2)]
    pub right_pixel: [f64; 2],
    /// Pixel σ for the covariance (default 0.5), in (0, 100].
    #[serde(default)]
    #[schema(exclusive_minimum = 0.0, maximum = 100.0)]
    pub sigma_px: Option<f64>,
    /// Minimum convergence angle, radians (default 0.005).
    #[serde(default)]
    pub min_convergence_rad: Option<f64>,
}

/// A triangulated point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct TriangulateResponse {
    /// Midpoint of closest approach, metres.
    #[schema(min_items = 3, max_items = 3)]
    pub point_m: [f64; 3],
    /// Ray gap, metres.
    pub ray_gap_m: f64,
    /// Angle between the rays, radians.
    pub convergence_angle_rad: f64,
    /// Distance along each ray, metres.
    #[schema(min_items = 2, max_items = 2)]
    pub range_m: [f64; 2],
    /// Position covariance for `sigma_px`, m².
    #[schema(schema_with = crate::api::openapi::matrix_3x3)]
    pub covariance_m2: [[f64; 3]; 3],
    /// Warnings about the camera models as given (an axis that is not unit length).
    pub warnings: Vec<WarningDto>,
}

/// The arm for `fk` and `ik`: a registered rover's current model, or a model document.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct FkRequest {
    /// Rover name (its current arm model).
    #[serde(default)]
    pub rover: Option<String>,
    /// Or an `epec-arm-model/1` document.
    #[serde(default)]
    #[schema(value_type = Option<Object>)]
    pub arm_model: Option<Value>,
    /// Tool name.
    pub tool: String,
    /// Joint angles, radians.
    pub joints_rad: Vec<f64>,
}

/// A tool pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FkResponse {
    /// Tool point, metres.
    #[schema(min_items = 3, max_items = 3)]
    pub position_m: [f64; 3],
    /// Row-major rotation.
    #[schema(schema_with = crate::api::openapi::matrix_3x3)]
    pub rotation: [[f64; 3]; 3],
    /// Azimuth, radians.
    pub azimuth_rad: f64,
    /// Elevation, radians.
    pub elevation_rad: f64,
}

/// `POST /v1/geometry/ik`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct IkRequest {
    /// Rover name (its current arm model).
    #[serde(default)]
    pub rover: Option<String>,
    /// Or an `epec-arm-model/1` document.
    #[serde(default)]
    #[schema(value_type = Option<Object>)]
    pub arm_model: Option<Value>,
    /// Tool name.
    pub tool: String,
    /// Target.
    pub target: TargetPose,
    /// Keep this joint vector's branch and return the nearest solution (each angle at most
    /// 100 rad in magnitude). With `all`, order the solutions by distance from it instead.
    #[serde(default)]
    pub seed_joints_rad: Option<Vec<f64>>,
    /// List every solution (`{"solutions": [...]}`), nearest the seed (or zero) first.
    #[serde(default)]
    pub all: bool,
}

/// An IK solution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(as = IkSolution)]
pub struct IkSolutionDto {
    /// Joint angles, radians.
    pub joints_rad: Vec<f64>,
    /// Position residual, metres.
    pub position_residual_m: f64,
    /// Pointing residual, radians.
    pub pointing_residual_rad: f64,
    /// Configuration branch.
    pub branch: String,
    /// Solution minus seed, radians (seeded solves).
    pub joint_change_rad: Option<Vec<f64>>,
}

/// All IK solutions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct IkAllResponse {
    /// Distinct solutions within limits.
    pub solutions: Vec<IkSolutionDto>,
}

/// `GET /readyz`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Ready {
    /// `ready`.
    pub status: String,
    /// Rovers in the database (read with a real query).
    pub rovers: i64,
    /// Approved and uplinked plans (those that can still fly) whose frozen uplink product
    /// was rebuilt and matched.
    pub frozen_plans_checked: usize,
}

/// `GET /healthz`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Health {
    /// `ok`.
    pub status: String,
    /// Crate version.
    pub version: String,
}

/// `POST /v1/tokens`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct TokenRequest {
    /// Unique name, the actor of everything done with the token: 1–64 letters, digits,
    /// `.`, `_`, `@`, `-`.
    #[schema(min_length = 1, max_length = 64, pattern = "^[A-Za-z0-9._@-]{1,64}$")]
    pub name: String,
    /// Its roles: viewer, planner, reviewer, operator, admin.
    #[schema(min_items = 1, max_items = 5)]
    pub roles: Vec<String>,
}

/// A token as listed (never its secret).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(as = TokenInfo)]
pub struct TokenInfoDto {
    /// Name.
    pub name: String,
    /// Roles.
    pub roles: Vec<String>,
    /// RFC 3339.
    pub created_at: String,
    /// RFC 3339, when revoked.
    pub revoked_at: Option<String>,
}

/// A token just made: `token` is shown this once and stored only as a hash.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(as = IssuedToken)]
pub struct IssuedTokenDto {
    /// Name.
    pub name: String,
    /// Roles.
    pub roles: Vec<String>,
    /// The bearer token.
    pub token: String,
    /// RFC 3339.
    pub created_at: String,
}

/// `GET /v1/tokens`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct TokenList {
    /// Every token, by name.
    pub items: Vec<TokenInfoDto>,
}

/// Query of `GET /v1/audit`.
#[derive(
    Debug, Clone, PartialEq, Default, Serialize, Deserialize, ToSchema, utoipa::IntoParams,
)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct AuditQueryParams {
    /// Token name.
    pub principal: Option<String>,
    /// Action, e.g. `placement.approve`.
    pub action: Option<String>,
    /// Resource, e.g. `/v1/placements/12`.
    pub resource: Option<String>,
    /// Earliest time, RFC 3339 UTC, inclusive.
    pub since: Option<String>,
    /// Latest time, RFC 3339 UTC, exclusive.
    pub until: Option<String>,
    /// Page size, 1–1000 (default 100).
    #[param(minimum = 1, maximum = 1000)]
    pub limit: Option<i64>,
    /// `next_cursor` of the previous page.
    pub cursor: Option<String>,
}

/// One audit row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct AuditEntry {
    /// Row id (increasing).
    pub id: i64,
    /// RFC 3339, when answered.
    pub at: String,
    /// Token name; null when the request had no valid token.
    pub principal: Option<String>,
    /// The token's roles.
    pub roles: Vec<String>,
    /// What was attempted.
    pub action: String,
    /// HTTP method.
    pub method: String,
    /// Request path.
    pub path: String,
    /// What it was done to.
    pub resource: String,
    /// Request id (`X-Request-Id`).
    pub request_id: String,
    /// `ok`, `replayed`, `refused` or `failed`.
    pub outcome: String,
    /// HTTP status answered.
    pub status: i64,
    /// Problem type slug of a refusal or failure.
    pub detail: Option<String>,
    /// How many requests the row stands for: refusals without a valid token are
    /// coalesced to one row per peer address, route and minute; 1 for every other row.
    pub count: i64,
}

/// `GET /v1/audit`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct AuditPage {
    /// Oldest first.
    pub items: Vec<AuditEntry>,
    /// Cursor of the next page, if there may be one.
    pub next_cursor: Option<String>,
}

/// `POST /v1/rovers/{rover}/observations/from-labels`: joints, sol and cameras from the two
/// images' PDS labels, the fiducial's pixels from the operator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct LabelObservationRequest {
    /// The left image's PDS3 label (ODL text).
    #[schema(min_length = 1)]
    pub left_label: String,
    /// The right image's PDS3 label.
    #[schema(min_length = 1)]
    pub right_label: String,
    /// The tool frame that is the fiducial.
    pub fiducial: String,
    /// The fiducial in the left image `(sample, line)`.
    #[schema(min_items = 2, max_items = 2)]
    pub left_pixel: [f64; 2],
    /// The fiducial in the right image.
    #[schema(min_items = 2, max_items = 2)]
    pub right_pixel: [f64; 2],
}

/// `POST /v1/rovers/{rover}/cached-corrections`: which arm pose to cache.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CacheRequest {
    /// The fiducial observed.
    pub fiducial: String,
    /// Stereo pair name (its current version; only observations made with it are averaged).
    pub stereo_pair: String,
    /// The arm pose, radians.
    pub joints_rad: Vec<f64>,
    /// Largest difference per joint between an observation's joints and `joints_rad`,
    /// radians (0 to 0.05; default 0.001).
    #[serde(default)]
    pub joint_tolerance_rad: Option<f64>,
    /// Who (or the `X-Epec-Actor` header).
    #[serde(default)]
    pub actor: Option<String>,
    /// Comment.
    #[serde(default)]
    pub comment: Option<String>,
}

/// A cached correction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct CachedCorrectionResponse {
    /// Id.
    pub id: i64,
    /// Rover name.
    pub rover: String,
    /// The fiducial.
    pub fiducial: String,
    /// `pose` (an SE(3) mean of full-pose sightings) or `position` (a mean of positions).
    pub kind: String,
    /// How many observations it averages.
    pub count: i64,
    /// The last member's sol.
    pub sol: i64,
    /// Arm-model version of every member.
    pub arm_model_version: i64,
    /// Stereo pair and version of every member.
    pub stereo_pair: VersionRef,
    /// The mean seen position of the fiducial (its anchor), metres.
    #[schema(min_items = 3, max_items = 3)]
    pub anchor_m: [f64; 3],
    /// Mean kinematic minus mean seen position, metres.
    #[schema(min_items = 3, max_items = 3)]
    pub correction_m: [f64; 3],
    /// Its length, metres.
    pub correction_norm_m: f64,
    /// The correction between the mean kinematic and mean seen poses (kind `pose`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose_correction: Option<PoseCorrectionDto>,
    /// Members, spread, running spread and plateau.
    pub detail: CachedDetail,
    /// Who made it.
    pub actor: String,
    /// RFC 3339.
    pub created_at: String,
}

/// A page of cached corrections.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct CachedCorrectionList {
    /// The page, by id.
    pub items: Vec<CachedCorrectionResponse>,
    /// Cursor of the next page, when there is one.
    pub next_cursor: Option<String>,
}

/// Paging of cached corrections.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct CachedListQuery {
    /// At most this many (1 to 100; default 100).
    #[param(minimum = 1, maximum = 100)]
    pub limit: Option<i64>,
    /// `next_cursor` of the previous page.
    pub cursor: Option<String>,
}

/// Fit a rover's models to its stored sightings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct IdentificationRequest {
    /// `arm` (DH-Tune: DH parameters and base), `camera` (HIPS-like: both eyes' centre,
    /// rotation, image centre and scale) or `both`.
    pub model: String,
    /// First sol of the sightings (inclusive; none: from the first).
    pub sol_min: Option<i64>,
    /// Last sol (inclusive; none: to the last).
    pub sol_max: Option<i64>,
    /// Multiplies every prior σ (1: the EPEC paper's Table 1 levels; 1e-3 to 1e6).
    pub prior_scale: Option<f64>,
    /// The stereo pair whose sightings to use (default `front_hazcam`).
    pub stereo_pair: Option<String>,
    /// Who asks (must be the token's name when given).
    pub actor: Option<String>,
}

/// An identification as stored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct IdentificationResponse {
    /// Id.
    pub id: i64,
    /// Rover.
    pub rover: String,
    /// `arm`, `camera` or `both`.
    pub model: String,
    /// Sol range asked for.
    pub sol_min: Option<i64>,
    /// Sol range asked for.
    pub sol_max: Option<i64>,
    /// Prior scale used.
    pub prior_scale: f64,
    /// The arm-model version fitted (the nominal).
    pub arm_model_version: i64,
    /// The stereo pair and version fitted.
    pub stereo_pair: VersionRef,
    /// The observations used.
    pub observation_ids: Vec<i64>,
    /// What the fit found.
    #[serde(flatten)]
    pub result: crate::service::records::IdentificationResult,
    /// Who asked.
    pub actor: String,
    /// RFC 3339.
    pub created_at: String,
}

/// A page of identifications.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct IdentificationList {
    /// By id.
    pub items: Vec<IdentificationResponse>,
    /// Cursor of the next page, if any.
    pub next_cursor: Option<String>,
}

/// Who makes a proposal or approves one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema, Default)]
#[serde(deny_unknown_fields)]
pub struct ActorRequest {
    /// Who (must be the token's name when given).
    pub actor: Option<String>,
}

/// A model version proposed from an identification.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ModelProposalResponse {
    /// Id.
    pub id: i64,
    /// Rover.
    pub rover: String,
    /// The identification it came from.
    pub identification_id: i64,
    /// `arm_model` or `stereo_pair`.
    pub kind: String,
    /// `proposed`, or `approved` once a second person approved it.
    pub status: String,
    /// The model: an epec-arm-model/1 document, or `{name, left, right, pixel_sigma_px}`
    /// with the cameras as JPL model texts.
    #[schema(value_type = Object)]
    pub model: serde_json::Value,
    /// Who proposed it.
    pub proposed_by: String,
    /// RFC 3339.
    pub proposed_at: String,
    /// Who approved it.
    pub approved_by: Option<String>,
    /// RFC 3339.
    pub approved_at: Option<String>,
    /// The version it became (current from its approval).
    pub version: Option<i64>,
}

/// The proposals made from an identification.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ModelProposalList {
    /// One per model the identification adjusted.
    pub items: Vec<ModelProposalResponse>,
}

/// Paging of identifications.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct IdentificationListQuery {
    /// At most this many (1 to 50; default 50).
    #[param(minimum = 1, maximum = 50)]
    pub limit: Option<i64>,
    /// `next_cursor` of the previous page.
    pub cursor: Option<String>,
}

/// A page of a rover's placements, newest first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct PlacementPage {
    /// The placements.
    pub items: Vec<PlacementResponse>,
    /// Pass as `cursor` for the next (older) page; null on the last.
    pub next_cursor: Option<String>,
}

/// Filters of the placement queue.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct PlacementListQuery {
    /// Only this status: proposed, approved, uplinked, verified, needs_iteration,
    /// rejected or superseded.
    pub status: Option<String>,
    /// Only this tool.
    pub tool: Option<String>,
    /// Planned on this sol or later (0 to 1,000,000).
    #[param(minimum = 0, maximum = 1_000_000)]
    pub sol_min: Option<i64>,
    /// Planned on this sol or earlier (0 to 1,000,000).
    #[param(minimum = 0, maximum = 1_000_000)]
    pub sol_max: Option<i64>,
    /// Proposed by this token name.
    pub proposed_by: Option<String>,
    /// At most this many (1 to 100; default 50).
    #[param(minimum = 1, maximum = 100)]
    pub limit: Option<i64>,
    /// `next_cursor` of the previous page.
    pub cursor: Option<String>,
}
