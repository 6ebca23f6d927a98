//! Cached corrections: repeated observations of one arm pose averaged into one estimate.

use axum::Json;
use axum::extract::State;

use super::auth::Caller;
use super::error::{ApiError, ApiPath, ApiQuery, LazyJson};
use super::{Created, ProblemDoc, SharedState, created};
use crate::wire::{
    CacheRequest, CachedCorrectionList, CachedCorrectionResponse, CachedListQuery, MAX_CACHED_PAGE,
    cache_input, cached_response,
};

/// Cache a correction: average the accepted observations of one arm pose (the fiducial,
/// its joints within `joint_tolerance_rad`, the current arm model and the pair's current
/// version) into one estimate; on SE(3) when every member is a full-pose sighting. The
/// observations stay in history; caching again makes a new cached correction.
#[utoipa::path(post, path = "/v1/rovers/{rover}/cached-corrections", tag = "cached corrections", request_body = CacheRequest,
    params(("rover" = String, Path, description = "Rover name")),
    responses((status = 201, body = CachedCorrectionResponse), (status = 404, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn create_cached(
    State(state): State<SharedState>,
    ApiPath(rover): ApiPath<String>,
    caller: Caller,
    body: LazyJson<CacheRequest>,
) -> Result<Created<CachedCorrectionResponse>, ApiError> {
    state.rover(&rover).await?;
    let req = body.parse()?;
    let input = cache_input(&req, caller.actor(req.actor.as_deref())?)?;
    let view = state.cache_correction(&rover, &input).await?;
    let doc = cached_response(view);
    Ok(created(
        format!("/v1/rovers/{rover}/cached-corrections/{}", doc.id),
        doc,
    ))
}

/// A rover's cached corrections, by id.
#[utoipa::path(get, path = "/v1/rovers/{rover}/cached-corrections", tag = "cached corrections",
    params(("rover" = String, Path, description = "Rover name"), CachedListQuery),
    responses((status = 200, body = CachedCorrectionList), (status = 404, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn list_cached(
    State(state): State<SharedState>,
    ApiPath(rover): ApiPath<String>,
    ApiQuery(q): ApiQuery<CachedListQuery>,
) -> Result<Json<CachedCorrectionList>, ApiError> {
    let limit =
        crate::service::input::page_limit(q.limit.unwrap_or(MAX_CACHED_PAGE), MAX_CACHED_PAGE)?;
    let after = crate::service::input::cursor_id(q.cursor.as_deref())?;
    let (items, next) = state.cached_corrections(&rover, after, limit).await?;
    Ok(Json(CachedCorrectionList {
        items: items.into_iter().map(cached_response).collect(),
        next_cursor: next.map(|n| n.to_string()),
    }))
}

/// One cached correction.
#[utoipa::path(get, path = "/v1/rovers/{rover}/cached-corrections/{id}", tag = "cached corrections",
    params(("rover" = String, Path, description = "Rover name"), ("id" = i64, Path, description = "Cached correction id")),
    responses((status = 200, body = CachedCorrectionResponse), (status = 404, body = ProblemDoc)))]
pub async fn get_cached(
    State(state): State<SharedState>,
    ApiPath((rover, id)): ApiPath<(String, i64)>,
) -> Result<Json<CachedCorrectionResponse>, ApiError> {
    Ok(Json(cached_response(
        state.cached_correction(&rover, id).await?,
    )))
}
