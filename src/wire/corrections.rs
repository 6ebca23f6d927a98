//! The correction history: its query, its items and pages.

use super::*;
use nalgebra::Vector3;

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

/// The wire form of a page of correction history; `near` gives each item its distance.
/// The CLI's `epec history` prints the same.
pub fn correction_page(
    items: Vec<crate::store::CorrectionRecord>,
    next: Option<i64>,
    near: Option<[f64; 3]>,
) -> CorrectionPage {
    let near = near.map(Vector3::from);
    let items = items
        .into_iter()
        .map(|c| CorrectionItem {
            covariance_m2: c
                .covariance_m2
                .as_ref()
                .map(|v| crate::service::observations::covariance_view(v).0),
            sigma_m: c
                .covariance_m2
                .as_ref()
                .map(|v| crate::service::observations::covariance_view(v).1),
            pose_correction: crate::service::observations::stored_pose_correction(&c),
            distance_m: near.map(|p| (Vector3::from(c.location_m) - p).norm()),
            id: c.id,
            sol: c.sol,
            location_m: c.location_m,
            correction_m: c.correction_m,
            correction_norm_m: c.norm_m,
            accepted: c.accepted,
            observation_id: c.observation_id,
            arm_model_version: c.arm_model_version,
            stereo_pair: VersionRef {
                name: c.stereo_pair_name,
                version: c.stereo_pair_version,
            },
            cell_key: c.cell_key,
            gravity_rover: c.gravity_rover,
            created_at: c.created_at,
        })
        .collect();
    CorrectionPage {
        items,
        next_cursor: next.map(|n| n.to_string()),
    }
}
