//! Cached corrections, and the wire form of a stored one.

use super::*;
use crate::problem::Problem;
use crate::service::cache::CachedView;
use crate::service::input::{
    Actor, CacheInput, DEFAULT_CACHE_JOINT_TOLERANCE_RAD, JointAngles, finite,
};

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

/// Most cached corrections a page holds, and its default size.
pub const MAX_CACHED_PAGE: i64 = 100;

/// The wire form of a cached correction. The CLI's `epec cache` prints the same.
pub fn cached_response(v: CachedView) -> CachedCorrectionResponse {
    let c = v.rec.data.correction_m;
    CachedCorrectionResponse {
        id: v.rec.id,
        rover: v.rover,
        fiducial: v.rec.data.fiducial,
        kind: v.rec.data.kind.to_string(),
        count: v.rec.data.count,
        sol: v.rec.data.sol,
        arm_model_version: v.rec.arm_model_version,
        stereo_pair: VersionRef {
            name: v.rec.stereo_pair.0,
            version: v.rec.stereo_pair.1,
        },
        anchor_m: v.rec.data.anchor_m,
        correction_m: c,
        correction_norm_m: (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt(),
        pose_correction: v.pose_correction,
        detail: v.detail,
        actor: v.rec.data.actor,
        created_at: v.rec.created_at,
    }
}

/// The service input of a cache request made by `actor` (the API's caller, or the
/// command line's `--actor`).
///
/// # Errors
/// Invalid input for non-finite joints or tolerance.
pub fn cache_input(req: &CacheRequest, actor: Actor) -> Result<CacheInput, Problem> {
    Ok(CacheInput {
        fiducial: req.fiducial.clone(),
        stereo_pair: req.stereo_pair.clone(),
        joints: JointAngles::new(&req.joints_rad, "joints_rad")?,
        joint_tolerance_rad: match req.joint_tolerance_rad {
            Some(t) => finite(t, "joint_tolerance_rad")?,
            None => DEFAULT_CACHE_JOINT_TOLERANCE_RAD,
        },
        actor,
        comment: req.comment.clone().unwrap_or_default(),
    })
}
