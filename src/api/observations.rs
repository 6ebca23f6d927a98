//! Fiducial observations and the correction history they build.

use axum::Json;
use axum::extract::State;
use axum::http::StatusCode;
use nalgebra::Vector3;

use super::auth::Caller;
use super::convert::{corrections_filter, label_observation, observation};
use super::dto::{
    CorrectionItem, CorrectionPage, CorrectionsQuery, LabelObservationRequest,
    ObservationBatchRequest, ObservationBatchResponse, ObservationRequest, ObservationResponse,
    PoseDetail, VersionRef,
};
use super::error::{ApiError, ApiPath, ApiQuery, LazyJson};
use super::reports::{HistoryFormat, export_stream};
use super::{Created, ProblemDoc, SharedState, created};
use crate::service::observations::RecordedObservation;

/// The wire form of a stored observation.
pub fn response(o: RecordedObservation) -> Result<ObservationResponse, ApiError> {
    let (c, norm) = o.data.correction();
    let pose: Option<PoseDetail> = o
        .data
        .pose_json
        .as_deref()
        .map(serde_json::from_str)
        .transpose()
        .map_err(|e| ApiError::internal(&e))?;
    let (corners, pose_correction, fit_rms_residual_m, kinematic_rotation, stereo_rotation) =
        match pose {
            Some(p) => (
                Some(p.corners),
                Some(p.pose_correction),
                Some(p.fit_rms_residual_m),
                Some(p.kinematic_rotation),
                Some(p.stereo_rotation),
            ),
            None => (None, None, None, None, None),
        };
    let (covariance_m2, sigma_m) = o
        .data
        .covariance_m2
        .as_ref()
        .map(crate::service::observations::covariance_view)
        .unzip();
    Ok(ObservationResponse {
        detector: o
            .data
            .detector_json
            .as_deref()
            .map(serde_json::from_str)
            .transpose()
            .map_err(|e| ApiError::internal(&e))?,
        covariance_m2,
        sigma_m,
        corners,
        pose_correction,
        fit_rms_residual_m,
        kinematic_rotation,
        stereo_rotation,
        id: o.id,
        rover: o.rover,
        purpose: o.data.purpose.to_string(),
        sol: o.data.sol,
        fiducial: o.data.fiducial,
        joints_rad: serde_json::from_str(&o.data.joints_json)
            .map_err(|e| ApiError::internal(&e))?,
        arm_model_version: o.arm_model_version,
        stereo_pair: VersionRef {
            name: o.stereo_pair.0,
            version: o.stereo_pair.1,
        },
        left_pixel: o.data.left_px,
        right_pixel: o.data.right_px,
        kinematic_position_m: o.data.kinematic_m,
        stereo_position_m: o.data.stereo_m,
        correction_m: c,
        correction_norm_m: norm,
        correction_id: o.correction_id,
        ray_gap_m: o.data.ray_gap_m,
        convergence_angle_rad: o.data.convergence_angle_rad,
        range_m: o.data.range_m,
        reprojection_residual_px: o.data.reprojection_px,
        predicted_sigma_m: o.data.predicted_sigma_m,
        accepted: o.data.accepted,
        source_products: match &o.data.source_products_json {
            Some(j) => serde_json::from_str(j).map_err(|e| ApiError::internal(&e))?,
            None => Vec::new(),
        },
        gravity_rover: o.data.gravity_rover,
        temperatures_c: match &o.data.temperatures_c_json {
            Some(j) => serde_json::from_str(j).map_err(|e| ApiError::internal(&e))?,
            None => std::collections::BTreeMap::new(),
        },
        flags: o.flags,
        created_at: o.created_at,
    })
}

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
        return Ok(Json(correction_page(items, next, filter.near.map(|(p, _)| p))).into_response());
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

/// The wire form of a page of correction history; `near` gives each item its distance.
/// The CLI's `epec history` prints the same.
pub fn correction_page(
    items: Vec<crate::store::CorrectionRecord>,
    next: Option<i64>,
    near: Option<[f64; 3]>,
) -> CorrectionPage {
    let near = near.map(Vector3::from);
    let items = items
        .into_iter()
        .map(|c| CorrectionItem {
            covariance_m2: c
                .covariance_m2
                .as_ref()
                .map(|v| crate::service::observations::covariance_view(v).0),
            sigma_m: c
                .covariance_m2
                .as_ref()
                .map(|v| crate::service::observations::covariance_view(v).1),
            pose_correction: crate::service::observations::stored_pose_correction(&c),
            distance_m: near.map(|p| (Vector3::from(c.location_m) - p).norm()),
            id: c.id,
            sol: c.sol,
            location_m: c.location_m,
            correction_m: c.correction_m,
            correction_norm_m: c.norm_m,
            accepted: c.accepted,
            observation_id: c.observation_id,
            arm_model_version: c.arm_model_version,
            stereo_pair: VersionRef {
                name: c.stereo_pair_name,
                version: c.stereo_pair_version,
            },
            cell_key: c.cell_key,
            gravity_rover: c.gravity_rover,
            created_at: c.created_at,
        })
        .collect();
    CorrectionPage {
        items,
        next_cursor: next.map(|n| n.to_string()),
    }
}
