//! Identifications (which model is wrong) and the model versions proposed from them.

use axum::Json;
use axum::extract::State;

use super::auth::Caller;
use super::dto::{
    ActorRequest, IdentificationList, IdentificationListQuery, IdentificationRequest,
    IdentificationResponse, ModelProposalList, ModelProposalResponse, VersionRef,
};
use super::error::{ApiError, ApiPath, ApiQuery, LazyJson};
use super::{Created, ProblemDoc, SharedState, created};
use crate::epec::identify::{PRIOR_SCALE_RANGE, Scope};
use crate::problem::Problem;
use crate::service::identify::{IdentificationView, IdentifyInput, ProposalView};
use crate::service::input::{Actor, Sol, finite};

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

/// Fit the rover's current arm model and/or stereo pair to its accepted point sightings
/// (regularized Levenberg–Marquardt toward the nominal models), and store the result:
/// every parameter's delta with its standard error, the combinations the data cannot
/// separate, the residual before and after and on sols left out, and the field-shape
/// diagnosis.
#[utoipa::path(post, path = "/v1/rovers/{rover}/identifications", tag = "identifications", request_body = IdentificationRequest,
    params(("rover" = String, Path, description = "Rover name")),
    responses((status = 201, body = IdentificationResponse), (status = 404, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn create_identification(
    State(state): State<SharedState>,
    ApiPath(rover): ApiPath<String>,
    caller: Caller,
    body: LazyJson<IdentificationRequest>,
) -> Result<Created<IdentificationResponse>, ApiError> {
    state.rover(&rover).await?;
    let req = body.parse()?;
    let input = identify_input(&req, caller.actor(req.actor.as_deref())?)?;
    let doc = identification_response(state.identify_models(&rover, &input).await?);
    Ok(created(
        format!("/v1/rovers/{rover}/identifications/{}", doc.id),
        doc,
    ))
}

/// A rover's identifications, by id.
#[utoipa::path(get, path = "/v1/rovers/{rover}/identifications", tag = "identifications",
    params(("rover" = String, Path, description = "Rover name"), IdentificationListQuery),
    responses((status = 200, body = IdentificationList), (status = 404, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn list_identifications(
    State(state): State<SharedState>,
    ApiPath(rover): ApiPath<String>,
    ApiQuery(q): ApiQuery<IdentificationListQuery>,
) -> Result<Json<IdentificationList>, ApiError> {
    let limit = crate::service::input::page_limit(
        q.limit.unwrap_or(MAX_IDENTIFICATION_PAGE),
        MAX_IDENTIFICATION_PAGE,
    )?;
    let after = crate::service::input::cursor_id(q.cursor.as_deref())?;
    let (items, next) = state.identifications(&rover, after, limit).await?;
    Ok(Json(IdentificationList {
        items: items.into_iter().map(identification_response).collect(),
        next_cursor: next.map(|n| n.to_string()),
    }))
}

/// One identification.
#[utoipa::path(get, path = "/v1/rovers/{rover}/identifications/{id}", tag = "identifications",
    params(("rover" = String, Path, description = "Rover name"), ("id" = i64, Path, description = "Identification id")),
    responses((status = 200, body = IdentificationResponse), (status = 404, body = ProblemDoc)))]
pub async fn get_identification(
    State(state): State<SharedState>,
    ApiPath((rover, id)): ApiPath<(String, i64)>,
) -> Result<Json<IdentificationResponse>, ApiError> {
    Ok(Json(identification_response(
        state.identification(&rover, id).await?,
    )))
}

/// Propose the adjusted models of an identification as new model versions (one proposal
/// per model it adjusted). They become versions, and current, only when a second person
/// approves them.
#[utoipa::path(post, path = "/v1/rovers/{rover}/identifications/{id}/propose", tag = "identifications", request_body = ActorRequest,
    params(("rover" = String, Path, description = "Rover name"), ("id" = i64, Path, description = "Identification id")),
    responses((status = 201, body = ModelProposalList), (status = 404, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn propose(
    State(state): State<SharedState>,
    ApiPath((rover, id)): ApiPath<(String, i64)>,
    caller: Caller,
    body: LazyJson<ActorRequest>,
) -> Result<Created<ModelProposalList>, ApiError> {
    let req = body.parse()?;
    let actor = caller.actor(req.actor.as_deref())?;
    let items: Vec<ModelProposalResponse> = state
        .propose_models(&rover, id, &actor)
        .await?
        .into_iter()
        .map(proposal_response)
        .collect();
    Ok(created(
        format!("/v1/rovers/{rover}/identifications/{id}"),
        ModelProposalList { items },
    ))
}

/// Approve a proposed model version: it becomes the rover's newest version and current.
/// The person who proposed it may not approve it (the two-person rule).
#[utoipa::path(post, path = "/v1/rovers/{rover}/model-proposals/{id}/approve", tag = "identifications", request_body = ActorRequest,
    params(("rover" = String, Path, description = "Rover name"), ("id" = i64, Path, description = "Proposal id")),
    responses((status = 200, body = ModelProposalResponse), (status = 403, body = ProblemDoc), (status = 404, body = ProblemDoc), (status = 409, body = ProblemDoc)))]
pub async fn approve_proposal(
    State(state): State<SharedState>,
    ApiPath((rover, id)): ApiPath<(String, i64)>,
    caller: Caller,
    body: LazyJson<ActorRequest>,
) -> Result<Json<ModelProposalResponse>, ApiError> {
    let req = body.parse()?;
    let actor = caller.actor(req.actor.as_deref())?;
    Ok(Json(proposal_response(
        state.approve_proposal(&rover, id, &actor).await?,
    )))
}
