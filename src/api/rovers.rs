//! Rovers and their versioned models.

use axum::Json;
use axum::extract::State;
use axum::http::StatusCode;

use super::auth::Caller;
use super::error::{ApiError, ApiJson, ApiPath, LazyJson};
use super::{Created, ProblemDoc, SharedState, created};
use crate::service::rovers::RoverView;
use crate::store::{ArmModelRecord, StereoPairRecord};
use crate::wire::convert::{arm_model, new_rover, stereo_pair};
use crate::wire::{
    ArmModelRequest, ArmModelVersion, CreateRoverRequest, RoverDetail, RoverList, RoverSummary,
    StereoPairInput, StereoPairVersion, VersionRef,
};

fn arm_version(rec: &ArmModelRecord) -> Result<ArmModelVersion, ApiError> {
    Ok(ArmModelVersion {
        version: rec.version,
        arm_model: serde_json::from_str(&rec.model_json).map_err(|e| ApiError::internal(&e))?,
        created_at: rec.created_at.clone(),
    })
}

fn pair_version(rec: &StereoPairRecord) -> StereoPairVersion {
    StereoPairVersion {
        name: rec.name.clone(),
        version: rec.version,
        left_model: rec.left_model.clone(),
        right_model: rec.right_model.clone(),
        notes: rec.notes.clone(),
        created_at: rec.created_at.clone(),
        pixel_sigma_px: rec.pixel_sigma_px,
    }
}

fn detail(v: &RoverView) -> Result<RoverDetail, ApiError> {
    Ok(RoverDetail {
        name: v.rover.name.clone(),
        display_name: v.rover.display_name.clone(),
        notes: v.rover.notes.clone(),
        arm_model: arm_version(&v.arm)?,
        stereo_pairs: v.pairs.iter().map(pair_version).collect(),
        created_at: v.rover.created_at.clone(),
    })
}

/// List the rovers with their current model versions.
#[utoipa::path(get, path = "/v1/rovers", tag = "rovers", responses((status = 200, body = RoverList)))]
pub async fn list_rovers(State(state): State<SharedState>) -> Result<Json<RoverList>, ApiError> {
    let items = state
        .rovers()
        .await?
        .into_iter()
        .map(|v| RoverSummary {
            name: v.rover.name,
            display_name: v.rover.display_name,
            notes: v.rover.notes,
            arm_model_version: v.arm.version,
            stereo_pairs: v
                .pairs
                .into_iter()
                .map(|p| VersionRef {
                    name: p.name,
                    version: p.version,
                })
                .collect(),
            created_at: v.rover.created_at,
        })
        .collect();
    Ok(Json(RoverList { items }))
}

/// One rover with its current arm model and stereo pairs.
#[utoipa::path(get, path = "/v1/rovers/{rover}", tag = "rovers", params(("rover" = String, Path, description = "Rover name")),
    responses((status = 200, body = RoverDetail), (status = 404, body = ProblemDoc)))]
pub async fn get_rover(
    State(state): State<SharedState>,
    ApiPath(name): ApiPath<String>,
) -> Result<Json<RoverDetail>, ApiError> {
    Ok(Json(detail(&state.rover_detail(&name).await?)?))
}

/// Register a rover with its arm model (version 1) and stereo pairs.
#[utoipa::path(post, path = "/v1/rovers", tag = "rovers", request_body = CreateRoverRequest,
    responses((status = 201, body = RoverDetail), (status = 409, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn create_rover(
    State(state): State<SharedState>,
    caller: Caller,
    ApiJson(req): ApiJson<CreateRoverRequest>,
) -> Result<Created<RoverDetail>, ApiError> {
    let actor = caller.actor_at(None, &format!("/v1/rovers/{}", req.name))?;
    let input = new_rover(&req)?;
    let view = state.create_rover(&input, actor.audit()).await?;
    let doc = detail(&view)?;
    Ok(created(format!("/v1/rovers/{}", doc.name), doc))
}

/// Register a new arm-model version (history is kept; observations and plans record the
/// version they used).
#[utoipa::path(post, path = "/v1/rovers/{rover}/arm-models", tag = "rovers", request_body = ArmModelRequest,
    params(("rover" = String, Path, description = "Rover name")),
    responses((status = 201, body = ArmModelVersion), (status = 404, body = ProblemDoc), (status = 409, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn add_arm_model(
    State(state): State<SharedState>,
    ApiPath(name): ApiPath<String>,
    caller: Caller,
    body: LazyJson<ArmModelRequest>,
) -> Result<(StatusCode, Json<ArmModelVersion>), ApiError> {
    state.rover(&name).await?;
    let actor = caller.actor(None)?;
    let req = body.parse()?;
    let arm = arm_model(&req.arm_model)?;
    let rec = state
        .add_arm_model(&name, &arm, req.expected_current_version, actor.audit())
        .await?;
    Ok((StatusCode::CREATED, Json(arm_version(&rec)?)))
}

/// Register a stereo pair, or a new version of one. Cameras are JPL text or JSON vectors.
#[utoipa::path(post, path = "/v1/rovers/{rover}/stereo-pairs", tag = "rovers", request_body = StereoPairInput,
    params(("rover" = String, Path, description = "Rover name")),
    responses((status = 201, body = StereoPairVersion), (status = 404, body = ProblemDoc), (status = 409, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn add_stereo_pair(
    State(state): State<SharedState>,
    ApiPath(name): ApiPath<String>,
    caller: Caller,
    body: LazyJson<StereoPairInput>,
) -> Result<(StatusCode, Json<StereoPairVersion>), ApiError> {
    state.rover(&name).await?;
    let actor = caller.actor(None)?;
    let req = body.parse()?;
    let pair = stereo_pair(&req, "")?;
    let rec = state
        .add_stereo_pair(&name, &pair, req.expected_current_version, actor.audit())
        .await?;
    Ok((StatusCode::CREATED, Json(pair_version(&rec))))
}
