//! Identifications (which model is wrong) and the model versions proposed from them.

use axum::Json;
use axum::extract::State;

use super::auth::Caller;
use super::error::{ApiError, ApiPath, ApiQuery, LazyJson};
use super::{Created, ProblemDoc, SharedState, created};
use crate::wire::{
    ActorRequest, IdentificationList, IdentificationListQuery, IdentificationRequest,
    IdentificationResponse, MAX_IDENTIFICATION_PAGE, ModelProposalList, ModelProposalResponse,
    identification_response, identify_input, proposal_response,
};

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
