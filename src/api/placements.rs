//! Placements: plan (sol 2), review, uplink, verify (sol 3), iterate.

use axum::Json;
use axum::extract::State;
use axum::http::{StatusCode, header};
use axum::response::IntoResponse;

use super::auth::Caller;
use super::error::{ApiError, ApiPath, ApiQuery, LazyJson};
use super::{ProblemDoc, SharedState, created, created_bytes};
use crate::service::input::Sol;
use crate::service::placements::{PlacementFilter, PlacementView};
use crate::wire::convert::{placement, transition as transition_input, verification};
use crate::wire::observation_response;
use crate::wire::{
    Event, PlacementListQuery, PlacementPage, PlacementRequest, PlacementResponse,
    TransitionRequest, VerificationRequest, VerificationResponse, VerificationSummary,
};

/// The wire form of a placement.
pub(super) fn placement_response(v: PlacementView) -> PlacementResponse {
    PlacementResponse {
        id: v.rec.id,
        rover: v.rover,
        sol: v.rec.sol,
        tool: v.rec.tool,
        status: v.rec.status,
        iteration: v.rec.iteration,
        previous_placement_id: v.rec.previous_placement_id,
        arm_model_version: v.arm_model_version,
        plan: v.plan,
        content_sha256: v.rec.content_sha256,
        history: v
            .history
            .into_iter()
            .map(|e| Event {
                from_status: e.from_status,
                to_status: e.to_status,
                actor: e.actor,
                sol: e.sol,
                comment: e.comment,
                at: e.at,
                content_sha256: e.content_sha256,
            })
            .collect(),
        verifications: v
            .verifications
            .into_iter()
            .map(|v| VerificationSummary {
                id: v.id,
                sol: v.sol,
                final_error_m: v.final_error_m,
                tolerance_m: v.tolerance_m,
                status: v.status,
                observation_id: v.observation_id,
                next_placement_id: v.next_placement_id,
            })
            .collect(),
        created_at: v.rec.created_at,
        updated_at: v.rec.updated_at,
    }
}

/// Plan a corrected placement for review.
#[utoipa::path(post, path = "/v1/rovers/{rover}/placements", tag = "placements", request_body = PlacementRequest,
    params(("rover" = String, Path, description = "Rover name")),
    responses((status = 201, body = PlacementResponse), (status = 404, body = ProblemDoc), (status = 409, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn create_placement(
    State(state): State<SharedState>,
    ApiPath(rover): ApiPath<String>,
    caller: Caller,
    body: LazyJson<PlacementRequest>,
) -> Result<axum::response::Response, ApiError> {
    state.rover(&rover).await?;
    let body = body.parse()?;
    let input = placement(&body, caller.actor(body.actor.as_deref())?)?;
    let mut view = state.plan(&rover, input).await?;
    // A new plan's stored text is its serialization: the answer copies it.
    let plan_json = std::mem::take(&mut view.rec.plan_json);
    let doc = placement_response(view);
    let location = format!("/v1/placements/{}", doc.id);
    Ok(match doc.to_json_bytes(&plan_json) {
        Some(bytes) => created_bytes(location, bytes),
        None => created(location, doc).into_response(),
    })
}

/// A rover's placements, newest first, filtered and paged: the reviewer's queue. Check
/// it before repeating a request whose answer was lost.
#[utoipa::path(get, path = "/v1/rovers/{rover}/placements", tag = "placements",
    params(("rover" = String, Path, description = "Rover name"), PlacementListQuery),
    responses((status = 200, body = PlacementPage), (status = 404, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn list_placements(
    State(state): State<SharedState>,
    ApiPath(rover): ApiPath<String>,
    ApiQuery(q): ApiQuery<PlacementListQuery>,
) -> Result<Json<PlacementPage>, ApiError> {
    let sol = |s: Option<i64>, field: &str| {
        s.map(|x| {
            Sol::new(x)
                .map(Sol::get)
                .map_err(|p| p.with("field", serde_json::json!(field)))
        })
        .transpose()
    };
    let filter = PlacementFilter {
        status: q.status,
        tool: q.tool,
        sol_min: sol(q.sol_min, "sol_min")?,
        sol_max: sol(q.sol_max, "sol_max")?,
        proposed_by: q.proposed_by,
        before_id: crate::service::input::cursor_id(q.cursor.as_deref())?,
        limit: q.limit.unwrap_or(50),
    };
    let (items, next) = state.placement_page(&rover, filter).await?;
    Ok(Json(PlacementPage {
        items: items.into_iter().map(placement_response).collect(),
        next_cursor: next.map(|n| n.to_string()),
    }))
}

/// The uplink product frozen at approval: canonical JSON (RFC 8785), the same bytes every
/// time, with `ETag: "sha256:<hex>"`. These are the bytes the sequencing tools receive.
#[utoipa::path(get, path = "/v1/placements/{id}/uplink-product", tag = "placements", params(("id" = i64, Path, description = "Placement id")),
    responses((status = 200, content_type = "application/json", body = Object), (status = 404, body = ProblemDoc), (status = 409, body = ProblemDoc)))]
pub async fn uplink_product(
    State(state): State<SharedState>,
    ApiPath(id): ApiPath<i64>,
) -> Result<impl IntoResponse, ApiError> {
    let p = state.uplink_product(id).await?;
    Ok((
        [
            (header::CONTENT_TYPE, "application/json".to_string()),
            (header::ETAG, format!("\"sha256:{}\"", p.sha256)),
        ],
        p.json,
    ))
}

/// One placement with its history and verifications.
#[utoipa::path(get, path = "/v1/placements/{id}", tag = "placements", params(("id" = i64, Path, description = "Placement id")),
    responses((status = 200, body = PlacementResponse), (status = 404, body = ProblemDoc)))]
pub async fn get_placement(
    State(state): State<SharedState>,
    ApiPath(id): ApiPath<i64>,
) -> Result<Json<PlacementResponse>, ApiError> {
    Ok(Json(placement_response(state.placement(id).await?)))
}

async fn transition(
    state: &SharedState,
    id: i64,
    caller: &Caller,
    body: LazyJson<TransitionRequest>,
    from: &[&str],
    to: &str,
) -> Result<Json<PlacementResponse>, ApiError> {
    state.placement_exists(id).await?;
    let body = body.parse()?;
    let input = transition_input(&body, caller.actor(body.actor.as_deref())?)?;
    let view = state.transition(id, &input, from, to).await?;
    Ok(Json(placement_response(view)))
}

/// Approve a proposed placement after review.
#[utoipa::path(post, path = "/v1/placements/{id}/approve", tag = "placements", request_body = TransitionRequest,
    params(("id" = i64, Path, description = "Placement id")),
    responses((status = 200, body = PlacementResponse), (status = 404, body = ProblemDoc), (status = 409, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn approve(
    State(state): State<SharedState>,
    ApiPath(id): ApiPath<i64>,
    caller: Caller,
    body: LazyJson<TransitionRequest>,
) -> Result<Json<PlacementResponse>, ApiError> {
    transition(&state, id, &caller, body, &["proposed"], "approved").await
}

/// Reject a proposed or approved placement.
#[utoipa::path(post, path = "/v1/placements/{id}/reject", tag = "placements", request_body = TransitionRequest,
    params(("id" = i64, Path, description = "Placement id")),
    responses((status = 200, body = PlacementResponse), (status = 404, body = ProblemDoc), (status = 409, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn reject(
    State(state): State<SharedState>,
    ApiPath(id): ApiPath<i64>,
    caller: Caller,
    body: LazyJson<TransitionRequest>,
) -> Result<Json<PlacementResponse>, ApiError> {
    let from = ["proposed", "approved"];
    transition(&state, id, &caller, body, &from, "rejected").await
}

/// Mark an approved placement as uplinked.
#[utoipa::path(post, path = "/v1/placements/{id}/uplink", tag = "placements", request_body = TransitionRequest,
    params(("id" = i64, Path, description = "Placement id")),
    responses((status = 200, body = PlacementResponse), (status = 404, body = ProblemDoc), (status = 409, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn uplink(
    State(state): State<SharedState>,
    ApiPath(id): ApiPath<i64>,
    caller: Caller,
    body: LazyJson<TransitionRequest>,
) -> Result<Json<PlacementResponse>, ApiError> {
    transition(&state, id, &caller, body, &["approved"], "uplinked").await
}

/// Verify an uplinked placement from the fiducial seen after the move. Within the
/// tolerance it is `verified`; otherwise `needs_iteration` with the next iteration proposed.
#[utoipa::path(post, path = "/v1/placements/{id}/verification", tag = "placements", request_body = VerificationRequest,
    params(("id" = i64, Path, description = "Placement id")),
    responses((status = 201, body = VerificationResponse), (status = 404, body = ProblemDoc), (status = 409, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn verify(
    State(state): State<SharedState>,
    ApiPath(id): ApiPath<i64>,
    caller: Caller,
    body: LazyJson<VerificationRequest>,
) -> Result<(StatusCode, Json<VerificationResponse>), ApiError> {
    state.placement_exists(id).await?;
    let body = body.parse()?;
    let input = verification(&body, caller.actor(body.actor.as_deref())?)?;
    let out = state.verify(id, &input).await?;
    Ok((
        StatusCode::CREATED,
        Json(VerificationResponse {
            id: out.rec.id,
            placement_id: id,
            final_error_m: out.final_error_m,
            status: out.status.into(),
            tolerance_m: out.tolerance_m,
            vision_tool_position_m: out.vision_tool_position_m.into(),
            observation: observation_response(out.observation)?,
            next_placement: out.next_placement.map(|p| Box::new(placement_response(p))),
            warnings: out.warnings,
            joint_tracking_rad: out.joint_tracking_rad,
        }),
    ))
}
