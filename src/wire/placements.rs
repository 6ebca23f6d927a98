//! Placements, their transitions and verifications.

use super::*;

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
