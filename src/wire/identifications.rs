//! Identifications and model proposals, and their wire forms.

use super::*;
use crate::epec::identify::{PRIOR_SCALE_RANGE, Scope};
use crate::problem::Problem;
use crate::service::identify::{IdentificationView, IdentifyInput, ProposalView};
use crate::service::input::{Actor, Sol, finite};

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

/// Most identifications a page holds, and its default size (each carries its whole
/// result).
pub const MAX_IDENTIFICATION_PAGE: i64 = 50;

/// The wire form of an identification. The CLI's `epec identify` prints the same.
pub fn identification_response(v: IdentificationView) -> IdentificationResponse {
    IdentificationResponse {
        id: v.rec.id,
        rover: v.rover,
        model: v.rec.data.scope.to_string(),
        sol_min: v.rec.data.sol_min,
        sol_max: v.rec.data.sol_max,
        prior_scale: v.rec.data.prior_scale,
        arm_model_version: v.rec.arm_model_version,
        stereo_pair: VersionRef {
            name: v.rec.stereo_pair.0,
            version: v.rec.stereo_pair.1,
        },
        observation_ids: v.observation_ids,
        result: v.result,
        actor: v.rec.data.actor,
        created_at: v.rec.created_at,
    }
}

/// The wire form of a proposal.
pub fn proposal_response(v: ProposalView) -> ModelProposalResponse {
    ModelProposalResponse {
        id: v.rec.id,
        rover: v.rover,
        identification_id: v.rec.identification_id,
        kind: v.rec.kind,
        status: v.rec.status,
        model: v.model,
        proposed_by: v.rec.proposed_by,
        proposed_at: v.rec.proposed_at,
        approved_by: v.rec.approved_by,
        approved_at: v.rec.approved_at,
        version: v.rec.version,
    }
}

/// The service input of an identification request by `actor`.
///
/// # Errors
/// Invalid input for an unknown model, a negative sol or a bad prior scale.
pub fn identify_input(req: &IdentificationRequest, actor: Actor) -> Result<IdentifyInput, Problem> {
    let scope = Scope::parse(req.model.trim()).ok_or_else(|| {
        Problem::invalid(format!(
            "model must be arm, camera or both, got {:?}",
            req.model
        ))
    })?;
    let sol = |name: &str, s: Option<i64>| {
        s.map(|s| Sol::new(s).map_err(|p| Problem::invalid(format!("{name}: {}", p.detail))))
            .transpose()
    };
    let prior_scale = match req.prior_scale {
        Some(p) => finite(p, "prior_scale")?,
        None => 1.0,
    };
    if !PRIOR_SCALE_RANGE.contains(&prior_scale) {
        return Err(Problem::invalid(format!(
            "prior_scale must be between {} and {}, got {prior_scale}",
            PRIOR_SCALE_RANGE.start(),
            PRIOR_SCALE_RANGE.end()
        )));
    }
    Ok(IdentifyInput {
        scope,
        sol_min: sol("sol_min", req.sol_min)?,
        sol_max: sol("sol_max", req.sol_max)?,
        prior_scale,
        stereo_pair: req
            .stereo_pair
            .clone()
            .unwrap_or_else(|| "front_hazcam".into()),
        actor,
    })
}
