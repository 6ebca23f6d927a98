//! The plan review page (`crate::present::review` renders it).

use axum::extract::State;
use axum::response::{IntoResponse, Response};

use super::error::{ApiError, ApiPath};
use super::{ProblemDoc, SharedState};
use crate::present::review::{CONTENT_SECURITY_POLICY, render};

/// The review page of a placement: targets, the correction and its sources, joints and
/// their changes, the predicted error with its basis, every warning, the locality and
/// field plots, the history and the verifications. Self-contained HTML.
#[utoipa::path(get, path = "/v1/placements/{id}/review", tag = "reports",
    params(("id" = i64, Path, description = "Placement id")),
    responses((status = 200, content_type = "text/html", body = String), (status = 404, body = ProblemDoc)))]
pub async fn review(
    State(state): State<SharedState>,
    ApiPath(id): ApiPath<i64>,
) -> Result<Response, ApiError> {
    let page = render(&state.review_view(id).await?)?;
    Ok((
        [
            (axum::http::header::CONTENT_TYPE, "text/html; charset=utf-8"),
            (
                axum::http::header::CONTENT_SECURITY_POLICY,
                CONTENT_SECURITY_POLICY,
            ),
        ],
        page,
    )
        .into_response())
}
