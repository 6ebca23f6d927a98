//! Rovers and their versioned models.

use axum::Json;
use axum::extract::State;
use axum::http::StatusCode;

use super::convert::{camera, camera_text, rover_name};
use super::dto::{
    ArmModelRequest, ArmModelVersion, CreateRoverRequest, RoverDetail, RoverList, RoverSummary,
    StereoPairInput, StereoPairVersion, VersionRef,
};
use super::error::{ApiError, ApiJson, ApiPath};
use super::{ProblemDoc, SharedState};
use crate::models::ArmModelDoc;
use crate::problem::Problem;
use crate::store::{ArmModelRecord, RoverRecord, StereoPairRecord};

fn arm_doc(value: &serde_json::Value) -> Result<(String, ArmModelDoc), ApiError> {
    let doc: ArmModelDoc = serde_json::from_value(value.clone()).map_err(|e| {
        ApiError::from(Problem::from(crate::models::ArmModelError::from(e))).at("arm_model")
    })?;
    doc.to_model()
        .map_err(|e| ApiError::from(Problem::from(e)).at("arm_model"))?;
    let text = serde_json::to_string_pretty(&doc).map_err(|e| ApiError::internal(&e))?;
    Ok((text, doc))
}

fn pair_texts(p: &StereoPairInput, index: usize) -> Result<(String, String), ApiError> {
    let (l, lc) = camera(&p.left, &format!("stereo_pairs[{index}].left"))?;
    let (r, rc) = camera(&p.right, &format!("stereo_pairs[{index}].right"))?;
    if p.name.trim().is_empty() || p.name.len() > 64 || p.name.chars().any(char::is_control) {
        return Err(Problem::invalid(
            "a stereo pair name must have 1-64 characters and no control characters",
        )
        .into());
    }
    Ok((camera_text(&l, &lc), camera_text(&r, &rc)))
}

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
    }
}

async fn detail(state: &SharedState, rover: &RoverRecord) -> Result<RoverDetail, ApiError> {
    let arm = state.store.current_arm_model(rover.id).await?;
    let pairs = state.store.current_stereo_pairs(rover.id).await?;
    Ok(RoverDetail {
        name: rover.name.clone(),
        display_name: rover.display_name.clone(),
        notes: rover.notes.clone(),
        arm_model: arm_version(&arm)?,
        stereo_pairs: pairs.iter().map(pair_version).collect(),
        created_at: rover.created_at.clone(),
    })
}

/// List the rovers with their current model versions.
#[utoipa::path(get, path = "/v1/rovers", tag = "rovers", responses((status = 200, body = RoverList)))]
pub async fn list_rovers(State(state): State<SharedState>) -> Result<Json<RoverList>, ApiError> {
    let mut items = Vec::new();
    for r in state.store.list_rovers().await? {
        let arm = state.store.current_arm_model(r.id).await?;
        let pairs = state.store.current_stereo_pairs(r.id).await?;
        items.push(RoverSummary {
            name: r.name,
            display_name: r.display_name,
            notes: r.notes,
            arm_model_version: arm.version,
            stereo_pairs: pairs
                .into_iter()
                .map(|p| VersionRef {
                    name: p.name,
                    version: p.version,
                })
                .collect(),
            created_at: r.created_at,
        });
    }
    Ok(Json(RoverList { items }))
}

/// One rover with its current arm model and stereo pairs.
#[utoipa::path(get, path = "/v1/rovers/{rover}", tag = "rovers", params(("rover" = String, Path, description = "Rover name")),
    responses((status = 200, body = RoverDetail), (status = 404, body = ProblemDoc)))]
pub async fn get_rover(
    State(state): State<SharedState>,
    ApiPath(name): ApiPath<String>,
) -> Result<Json<RoverDetail>, ApiError> {
    let rover = state.store.rover(&name).await?;
    Ok(Json(detail(&state, &rover).await?))
}

/// Register a rover with its arm model (version 1) and stereo pairs.
#[utoipa::path(post, path = "/v1/rovers", tag = "rovers", request_body = CreateRoverRequest,
    responses((status = 201, body = RoverDetail), (status = 409, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn create_rover(
    State(state): State<SharedState>,
    ApiJson(req): ApiJson<CreateRoverRequest>,
) -> Result<(StatusCode, Json<RoverDetail>), ApiError> {
    let name = rover_name(&req.name)?;
    let (arm_text, _) = arm_doc(&req.arm_model)?;
    let mut texts = Vec::with_capacity(req.stereo_pairs.len());
    for (i, p) in req.stereo_pairs.iter().enumerate() {
        if req.stereo_pairs[..i].iter().any(|q| q.name == p.name) {
            return Err(
                Problem::invalid(format!("stereo pair {:?} is given twice", p.name)).into(),
            );
        }
        texts.push(pair_texts(p, i)?);
    }
    let pairs: Vec<(&str, &str, &str, &str)> = req
        .stereo_pairs
        .iter()
        .zip(&texts)
        .map(|(p, (l, r))| (p.name.as_str(), l.as_str(), r.as_str(), p.notes.as_str()))
        .collect();
    let display = if req.display_name.is_empty() {
        name
    } else {
        req.display_name.as_str()
    };
    let rover = state
        .store
        .create_rover(name, display, &req.notes, &arm_text, &pairs)
        .await?;
    Ok((StatusCode::CREATED, Json(detail(&state, &rover).await?)))
}

/// Register a new arm-model version (history is kept; observations and plans record the
/// version they used).
#[utoipa::path(post, path = "/v1/rovers/{rover}/arm-models", tag = "rovers", request_body = ArmModelRequest,
    params(("rover" = String, Path, description = "Rover name")),
    responses((status = 201, body = ArmModelVersion), (status = 404, body = ProblemDoc), (status = 409, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn add_arm_model(
    State(state): State<SharedState>,
    ApiPath(name): ApiPath<String>,
    ApiJson(req): ApiJson<ArmModelRequest>,
) -> Result<(StatusCode, Json<ArmModelVersion>), ApiError> {
    let rover = state.rover(&name).await?;
    let (text, _) = arm_doc(&req.arm_model)?;
    let rec = state
        .store
        .add_arm_model(rover.id, &text, req.expected_current_version)
        .await?;
    state.set_current_arm(&rec);
    Ok((StatusCode::CREATED, Json(arm_version(&rec)?)))
}

/// Register a stereo pair, or a new version of one. Cameras are JPL text or JSON vectors.
#[utoipa::path(post, path = "/v1/rovers/{rover}/stereo-pairs", tag = "rovers", request_body = StereoPairInput,
    params(("rover" = String, Path, description = "Rover name")),
    responses((status = 201, body = StereoPairVersion), (status = 404, body = ProblemDoc), (status = 409, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn add_stereo_pair(
    State(state): State<SharedState>,
    ApiPath(name): ApiPath<String>,
    ApiJson(req): ApiJson<StereoPairInput>,
) -> Result<(StatusCode, Json<StereoPairVersion>), ApiError> {
    let rover = state.rover(&name).await?;
    let (l, r) = pair_texts(&req, 0).map_err(|mut e| {
        e.problem.detail = e.problem.detail.replace("stereo_pairs[0].", "");
        e
    })?;
    let rec = state
        .store
        .add_stereo_pair(
            rover.id,
            (&req.name, &l, &r, &req.notes),
            req.expected_current_version,
        )
        .await?;
    state.set_current_pair(&rec);
    Ok((StatusCode::CREATED, Json(pair_version(&rec))))
}
