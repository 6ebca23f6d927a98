//! Fiducial observations and the correction history they build.

use axum::Json;
use axum::extract::State;
use axum::http::StatusCode;

use super::auth::Caller;
use super::error::{ApiError, ApiPath, ApiQuery, LazyJson};
use super::reports::export_stream;
use super::{Created, ProblemDoc, SharedState, created};
use crate::wire::convert::{corrections_filter, label_observation, observation};
use crate::wire::{
    CorrectionPage, CorrectionsQuery, HistoryFormat, LabelObservationRequest,
    ObservationBatchRequest, ObservationBatchResponse, ObservationRequest, ObservationResponse,
    correction_page, observation_response as response,
};

/// Post a fiducial observation: computes `p_kin`, `p_vis`, the correction and its quality,
/// tests it against its neighbours, and stores both.
#[utoipa::path(post, path = "/v1/rovers/{rover}/observations", tag = "observations", request_body = ObservationRequest,
    params(("rover" = String, Path, description = "Rover name")),
    responses((status = 201, body = ObservationResponse), (status = 404, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn create_observation(
    State(state): State<SharedState>,
    ApiPath(rover): ApiPath<String>,
    caller: Caller,
    body: LazyJson<ObservationRequest>,
) -> Result<Created<ObservationResponse>, ApiError> {
    state.rover(&rover).await?;
    let actor = caller.actor(None)?;
    let input = observation(&body.parse()?)?;
    let recorded = state
        .record_observation(&rover, &input, actor.audit())
        .await?;
    let doc = response(recorded)?;
    Ok(created(format!("/v1/observations/{}", doc.id), doc))
}

/// Post an observation as two image labels and the fiducial's pixels: the joints, sol
/// and cameras come from the labels (their cameras must be one of the rover's current
/// stereo pairs); answers as a posted observation does, with the labels' product ids.
#[utoipa::path(post, path = "/v1/rovers/{rover}/observations/from-labels", tag = "observations", request_body = LabelObservationRequest,
    params(("rover" = String, Path, description = "Rover name")),
    responses((status = 201, body = ObservationResponse), (status = 404, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn create_observation_from_labels(
    State(state): State<SharedState>,
    ApiPath(rover): ApiPath<String>,
    caller: Caller,
    body: LazyJson<LabelObservationRequest>,
) -> Result<Created<ObservationResponse>, ApiError> {
    state.rover(&rover).await?;
    let actor = caller.actor(None)?;
    let input = label_observation(&body.parse()?)?;
    let recorded = state
        .record_from_labels(&rover, &input, actor.audit())
        .await?;
    let doc = response(recorded)?;
    Ok(created(format!("/v1/observations/{}", doc.id), doc))
}

/// Post a sol's observations at once: all are stored, or none (the first invalid one is
/// named in the problem's `location`).
#[utoipa::path(post, path = "/v1/rovers/{rover}/observations/batch", tag = "observations", request_body = ObservationBatchRequest,
    params(("rover" = String, Path, description = "Rover name")),
    responses((status = 201, body = ObservationBatchResponse), (status = 404, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn create_observation_batch(
    State(state): State<SharedState>,
    ApiPath(rover): ApiPath<String>,
    caller: Caller,
    body: LazyJson<ObservationBatchRequest>,
) -> Result<(StatusCode, Json<ObservationBatchResponse>), ApiError> {
    state.rover(&rover).await?;
    let actor = caller.actor(None)?;
    let req = body.parse()?;
    let inputs = req
        .observations
        .iter()
        .enumerate()
        .map(|(i, o)| observation(o).map_err(|e| e.at(&format!("observations[{i}]"))))
        .collect::<Result<Vec<_>, _>>()?;
    let items = state
        .record_batch(&rover, &inputs, actor.audit())
        .await?
        .into_iter()
        .map(response)
        .collect::<Result<Vec<_>, _>>()?;
    Ok((
        StatusCode::CREATED,
        Json(ObservationBatchResponse { items }),
    ))
}

/// One observation.
#[utoipa::path(get, path = "/v1/observations/{id}", tag = "observations", params(("id" = i64, Path, description = "Observation id")),
    responses((status = 200, body = ObservationResponse), (status = 404, body = ProblemDoc)))]
pub async fn get_observation(
    State(state): State<SharedState>,
    ApiPath(id): ApiPath<i64>,
) -> Result<Json<ObservationResponse>, ApiError> {
    Ok(Json(response(state.observation(id).await?)?))
}

/// Correction history: by location (`near` + `radius_m`), sol range, paged by id; or the
/// whole filtered history as CSV (`format=csv` or `Accept: text/csv`) or JSON lines
/// (`format=jsonl`), streamed.
#[utoipa::path(get, path = "/v1/rovers/{rover}/corrections", tag = "corrections",
    params(("rover" = String, Path, description = "Rover name"), CorrectionsQuery),
    responses((status = 200, content((CorrectionPage = "application/json"), (String = "text/csv"), (String = "application/x-ndjson"))),
        (status = 404, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn list_corrections(
    State(state): State<SharedState>,
    ApiPath(rover): ApiPath<String>,
    headers: axum::http::HeaderMap,
    ApiQuery(q): ApiQuery<CorrectionsQuery>,
) -> Result<axum::response::Response, ApiError> {
    use axum::response::IntoResponse;
    state.rover(&rover).await?;
    let accept = headers
        .get(axum::http::header::ACCEPT)
        .and_then(|v| v.to_str().ok());
    let format = HistoryFormat::choose(q.format.as_deref(), accept)?;
    let filter = corrections_filter(&q)?;
    if format == HistoryFormat::Json {
        let (items, next) = state.corrections(&rover, &filter).await?;
        let page = correction_page(items, next, filter.near.map(|(p, _)| p));
        return Ok((
            [(axum::http::header::CONTENT_TYPE, "application/json")],
            page.to_json_bytes(),
        )
            .into_response());
    }
    if q.limit.is_some() {
        return Err(ApiError::from(crate::problem::Problem::invalid(
            "an export holds the whole filtered history: limit pages the JSON answer only",
        )));
    }
    let body = axum::body::Body::from_stream(export_stream(state.clone(), rover, filter, format));
    Ok((
        [(axum::http::header::CONTENT_TYPE, format.content_type())],
        body,
    )
        .into_response())
}
