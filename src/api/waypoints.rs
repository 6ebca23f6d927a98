//! Waypoint completion by plane crossing.

use axum::Json;

use super::ProblemDoc;
use super::error::{ApiError, ApiJson};
use crate::wire::waypoints::{WaypointCheckRequest, WaypointCheckResponse, check};

/// Waypoint completion by plane crossing: each waypoint is achieved when N consecutive
/// measurements have crossed the plane through it normal to its approach (`u·w ≤ 0`),
/// within its rotation bound; waypoints are taken in order.
#[utoipa::path(post, path = "/v1/waypoints/check", tag = "geometry", request_body = WaypointCheckRequest,
    responses((status = 200, body = WaypointCheckResponse), (status = 422, body = ProblemDoc)))]
pub async fn waypoint_check(
    ApiJson(req): ApiJson<WaypointCheckRequest>,
) -> Result<Json<WaypointCheckResponse>, ApiError> {
    Ok(Json(check(&req)?))
}
