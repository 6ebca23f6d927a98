//! Fiducial observations and the correction history they build.

use std::sync::Arc;

use axum::Json;
use axum::extract::State;
use axum::http::StatusCode;
use nalgebra::Vector3;

use super::convert::{joints, pixel, sol, unknown};
use super::dto::{
    CorrectionItem, CorrectionPage, CorrectionsQuery, FlagDto, ObservationBatchRequest,
    ObservationBatchResponse, ObservationRequest, ObservationResponse, VersionRef,
};
use super::error::{ApiError, ApiJson, ApiPath, ApiQuery};
use super::{ProblemDoc, SharedState};
use crate::epec::observation::{Flag, Observation, ObservationInput, QualitySettings, observe};
use crate::epec::outlier::{DEFAULT_MIN_MAD_M, DEFAULT_OUTLIER_THRESHOLD, outlier_test};
use crate::geometry::camera::CameraModel;
use crate::geometry::kinematics::ArmModel;
use crate::problem::{Problem, parse_list};
use crate::store::{
    ArmModelRecord, CorrectionQuery, NewObservation, RoverRecord, StereoPairRecord, StoreError,
};

/// Neighbours within this distance take part in the outlier test, metres.
pub const OUTLIER_RADIUS_M: f64 = 0.10;

/// At most this many of the nearest neighbours take part (a robust median needs a few
/// dozen, not every vector of a dense store).
pub const OUTLIER_NEIGHBOURS: usize = 25;

/// What a computed observation needs to be stored and shown.
pub(super) struct Computed {
    pub observation: Observation,
    pub new: NewObservation,
    pub flags: Vec<FlagDto>,
    pub pair: StereoPairRecord,
}

fn flag_dto(f: &Flag) -> FlagDto {
    FlagDto {
        code: f.code().into(),
        message: f.message(),
        rejects: f.rejects(),
    }
}

/// The models an observation of `rover` is computed with.
pub(super) struct Models {
    pub rover: RoverRecord,
    pub arm_rec: ArmModelRecord,
    pub arm: Arc<ArmModel>,
}

pub(super) async fn current_models(
    state: &SharedState,
    rover_name: &str,
) -> Result<Models, ApiError> {
    let rover = state.rover(rover_name).await?;
    let arm_rec = state.current_arm(rover.id).await?;
    let arm = state.cache.arm(&arm_rec)?;
    Ok(Models {
        rover,
        arm_rec,
        arm,
    })
}

pub(super) async fn pair_models(
    state: &SharedState,
    rover_id: i64,
    name: &str,
) -> Result<(StereoPairRecord, Arc<(CameraModel, CameraModel)>), ApiError> {
    let rec = match state.current_pair(rover_id, name).await {
        Ok(r) => r,
        Err(StoreError::NotFound(_)) => return Err(unknown("stereo pair", name)),
        Err(e) => return Err(e.into()),
    };
    let cams = state.cache.pair(&rec)?;
    Ok((rec, cams))
}

/// The raw parts of an observation request (shared with verifications).
pub(super) struct ObservationParts<'a> {
    pub sol: i64,
    pub fiducial: &'a str,
    pub joints_rad: &'a [f64],
    pub stereo_pair: &'a str,
    pub left_pixel: &'a [f64; 2],
    pub right_pixel: &'a [f64; 2],
}

/// Validate and compute an observation, test it against its stored neighbours (and
/// `extra_neighbours`, the accepted vectors of earlier items of the same batch).
pub(super) async fn compute(
    state: &SharedState,
    models: &Models,
    parts: &ObservationParts<'_>,
    purpose: &'static str,
    extra_neighbours: &[(Vector3<f64>, Vector3<f64>)],
) -> Result<Computed, ApiError> {
    let arm: &ArmModel = &models.arm;
    let arm_model_id = models.arm_rec.id;
    let sol = sol(parts.sol)?;
    let q = joints(parts.joints_rad, arm.joints().len(), "joints_rad")?;
    let lp = pixel(parts.left_pixel, "left_pixel")?;
    let rp = pixel(parts.right_pixel, "right_pixel")?;
    if arm.tool(parts.fiducial).is_err() {
        return Err(unknown("fiducial", parts.fiducial));
    }
    let (pair, cams) = pair_models(state, models.rover.id, parts.stereo_pair).await?;
    // A fiducial cannot be seen off the image: such pixels are a mistake, not a doubt.
    for (eye, cam, p, name) in [
        ("left", &cams.0, &lp, "left_pixel"),
        ("right", &cams.1, &rp, "right_pixel"),
    ] {
        if !cam.contains(p) {
            let dims = cam.dimensions_px().unwrap_or([0, 0]);
            return Err(Problem::invalid(format!(
                "{name} ({}, {}) is outside the {eye} image ({} x {} px)",
                p.x, p.y, dims[0], dims[1]
            ))
            .with("field", serde_json::json!(name))
            .into());
        }
    }
    let input = ObservationInput {
        joints_rad: q.clone(),
        fiducial: parts.fiducial.to_string(),
        left_pixel: lp,
        right_pixel: rp,
    };
    let mut observation = observe(arm, &cams.0, &cams.1, &input, &QualitySettings::default())
        .map_err(Problem::from)?;
    if observation.accepted() {
        let p = observation.stereo_position_m;
        let stored = state.nearest_vectors(
            models.rover.id,
            arm_model_id,
            &p.into(),
            OUTLIER_RADIUS_M,
            OUTLIER_NEIGHBOURS,
        );
        let mut neighbours: Vec<Vector3<f64>> = stored
            .iter()
            .map(|(c, _)| Vector3::from(c.correction_m))
            .collect();
        neighbours.extend(
            extra_neighbours
                .iter()
                .filter(|(at, _)| (at - p).norm() <= OUTLIER_RADIUS_M)
                .map(|(_, c)| *c),
        );
        let test = outlier_test(
            &observation.correction_m,
            &neighbours,
            DEFAULT_OUTLIER_THRESHOLD,
            DEFAULT_MIN_MAD_M,
        );
        if let (true, Some(score)) = (test.is_outlier, test.score) {
            observation.flags.push(Flag::Outlier { score });
        }
    }
    let flags: Vec<FlagDto> = observation.flags.iter().map(flag_dto).collect();
    let new = NewObservation {
        rover_id: models.rover.id,
        sol,
        purpose,
        fiducial: parts.fiducial.to_string(),
        joints_json: serde_json::to_string(&q).map_err(|e| ApiError::internal(&e))?,
        arm_model_id,
        stereo_pair_id: pair.id,
        left_px: *parts.left_pixel,
        right_px: *parts.right_pixel,
        kinematic_m: observation.kinematic_position_m.into(),
        stereo_m: observation.stereo_position_m.into(),
        ray_gap_m: observation.ray_gap_m,
        convergence_angle_rad: observation.convergence_angle_rad,
        range_m: observation.range_m,
        reprojection_px: observation.reprojection_residual_px,
        predicted_sigma_m: observation.predicted_sigma_m,
        flags_json: serde_json::to_string(&flags).map_err(|e| ApiError::internal(&e))?,
        accepted: observation.accepted(),
    };
    Ok(Computed {
        observation,
        new,
        flags,
        pair,
    })
}

fn sub3(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// The response for a stored observation.
#[expect(
    clippy::too_many_arguments,
    reason = "the response joins the row with its provenance"
)]
pub(super) fn response(
    id: i64,
    correction_id: i64,
    rover: &str,
    new: &NewObservation,
    flags: Vec<FlagDto>,
    arm_model_version: i64,
    pair: &StereoPairRecord,
    created_at: String,
) -> Result<ObservationResponse, ApiError> {
    let c = sub3(&new.kinematic_m, &new.stereo_m);
    Ok(ObservationResponse {
        id,
        rover: rover.to_string(),
        purpose: new.purpose.to_string(),
        sol: new.sol,
        fiducial: new.fiducial.clone(),
        joints_rad: serde_json::from_str(&new.joints_json).map_err(|e| ApiError::internal(&e))?,
        arm_model_version,
        stereo_pair: VersionRef {
            name: pair.name.clone(),
            version: pair.version,
        },
        left_pixel: new.left_px,
        right_pixel: new.right_px,
        kinematic_position_m: new.kinematic_m,
        stereo_position_m: new.stereo_m,
        correction_m: c,
        correction_norm_m: (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt(),
        correction_id,
        ray_gap_m: new.ray_gap_m,
        convergence_angle_rad: new.convergence_angle_rad,
        range_m: new.range_m,
        reprojection_residual_px: new.reprojection_px,
        predicted_sigma_m: new.predicted_sigma_m,
        accepted: new.accepted,
        flags,
        created_at,
    })
}

fn parts(req: &ObservationRequest) -> ObservationParts<'_> {
    ObservationParts {
        sol: req.sol,
        fiducial: &req.fiducial,
        joints_rad: &req.joints_rad,
        stereo_pair: &req.stereo_pair,
        left_pixel: &req.left_pixel,
        right_pixel: &req.right_pixel,
    }
}

async fn store_and_respond(
    state: &SharedState,
    models: &Models,
    computed: Vec<Computed>,
) -> Result<Vec<ObservationResponse>, ApiError> {
    let news: Vec<NewObservation> = computed.iter().map(|c| c.new.clone()).collect();
    let ids = state.store.insert_observations(&news).await?;
    state.index_vectors(ids.iter().zip(&computed).map(|((oid, cid, created), c)| {
        c.new.correction_record(
            *oid,
            *cid,
            created,
            models.arm_rec.version,
            (&c.pair.name, c.pair.version),
        )
    }));
    ids.into_iter()
        .zip(computed)
        .map(|((oid, cid, created), c)| {
            response(
                oid,
                cid,
                &models.rover.name,
                &c.new,
                c.flags,
                models.arm_rec.version,
                &c.pair,
                created,
            )
        })
        .collect()
}

/// Post a fiducial observation: computes `p_kin`, `p_vis`, the correction and its quality,
/// tests it against its neighbours, and stores both.
#[utoipa::path(post, path = "/v1/rovers/{rover}/observations", tag = "observations", request_body = ObservationRequest,
    params(("rover" = String, Path, description = "Rover name")),
    responses((status = 201, body = ObservationResponse), (status = 404, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn create_observation(
    State(state): State<SharedState>,
    ApiPath(rover): ApiPath<String>,
    ApiJson(req): ApiJson<ObservationRequest>,
) -> Result<(StatusCode, Json<ObservationResponse>), ApiError> {
    let models = current_models(&state, &rover).await?;
    let computed = compute(&state, &models, &parts(&req), "observation", &[]).await?;
    let mut out = store_and_respond(&state, &models, vec![computed]).await?;
    let first = out
        .pop()
        .ok_or_else(|| ApiError::internal(&"no observation stored"))?;
    Ok((StatusCode::CREATED, Json(first)))
}

/// Post a sol's observations at once: all are stored, or none (the first invalid one is
/// named in the problem's `location`).
#[utoipa::path(post, path = "/v1/rovers/{rover}/observations/batch", tag = "observations", request_body = ObservationBatchRequest,
    params(("rover" = String, Path, description = "Rover name")),
    responses((status = 201, body = ObservationBatchResponse), (status = 404, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn create_observation_batch(
    State(state): State<SharedState>,
    ApiPath(rover): ApiPath<String>,
    ApiJson(req): ApiJson<ObservationBatchRequest>,
) -> Result<(StatusCode, Json<ObservationBatchResponse>), ApiError> {
    if req.observations.is_empty() || req.observations.len() > 1000 {
        return Err(Problem::invalid("a batch holds 1 to 1000 observations").into());
    }
    let models = current_models(&state, &rover).await?;
    let mut computed = Vec::with_capacity(req.observations.len());
    let mut earlier: Vec<(Vector3<f64>, Vector3<f64>)> = Vec::new();
    for (i, o) in req.observations.iter().enumerate() {
        let c = compute(&state, &models, &parts(o), "observation", &earlier)
            .await
            .map_err(|e| e.at(&format!("observations[{i}]")))?;
        if c.new.accepted {
            earlier.push((c.observation.stereo_position_m, c.observation.correction_m));
        }
        computed.push(c);
    }
    let items = store_and_respond(&state, &models, computed).await?;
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
    let rec = state.store.observation(id).await?;
    let rover = state.store.rover_by_id(rec.data.rover_id).await?;
    let arm = state.store.arm_model(rec.data.arm_model_id).await?;
    let pair = state.store.stereo_pair(rec.data.stereo_pair_id).await?;
    let flags: Vec<FlagDto> =
        serde_json::from_str(&rec.data.flags_json).map_err(|e| ApiError::internal(&e))?;
    Ok(Json(response(
        rec.id,
        rec.correction_id,
        &rover.name,
        &rec.data,
        flags,
        arm.version,
        &pair,
        rec.created_at.clone(),
    )?))
}

/// Correction history: by location (`near` + `radius_m`), sol range, paged by id.
#[utoipa::path(get, path = "/v1/rovers/{rover}/corrections", tag = "observations",
    params(("rover" = String, Path, description = "Rover name"), CorrectionsQuery),
    responses((status = 200, body = CorrectionPage), (status = 404, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn list_corrections(
    State(state): State<SharedState>,
    ApiPath(rover): ApiPath<String>,
    ApiQuery(q): ApiQuery<CorrectionsQuery>,
) -> Result<Json<CorrectionPage>, ApiError> {
    let rover = state.rover(&rover).await?;
    let near = match (&q.near, q.radius_m) {
        (Some(text), Some(r)) => {
            let p = parse_list(text, 3, "near")?;
            if !(r.is_finite() && (0.0..=10.0).contains(&r)) {
                return Err(Problem::invalid(format!(
                    "radius_m must be between 0 and 10, got {r}"
                ))
                .into());
            }
            Some(([p[0], p[1], p[2]], r))
        }
        (None, None) => None,
        _ => return Err(Problem::invalid("near and radius_m go together").into()),
    };
    let limit = q.limit.unwrap_or(100);
    if !(1..=1000).contains(&limit) {
        return Err(
            Problem::invalid(format!("limit must be between 1 and 1000, got {limit}")).into(),
        );
    }
    let after_id = match &q.cursor {
        None => None,
        Some(c) => Some(c.parse::<i64>().map_err(|_| {
            Problem::invalid(format!("cursor {c:?} is not one this service issued"))
        })?),
    };
    for (name, s) in [("sol_min", q.sol_min), ("sol_max", q.sol_max)] {
        if let Some(s) = s {
            sol(s).map_err(|e| e.at(name))?;
        }
    }
    let accepted_only = q.accepted_only.unwrap_or(false);
    let (items, next) = match near {
        // Near a point, the in-memory index answers (the same filters as the SQL below).
        Some((p, r)) => {
            let mut found: Vec<_> = state
                .vectors_near(rover.id, &p, r, |c| {
                    (!accepted_only || c.accepted)
                        && q.sol_min.is_none_or(|s| c.sol >= s)
                        && q.sol_max.is_none_or(|s| c.sol <= s)
                        && after_id.is_none_or(|a| c.id > a)
                })
                .into_iter()
                .map(|(c, _)| c)
                .collect();
            let next = (found.len() as i64 > limit).then(|| {
                found.truncate(limit as usize);
                found.last().map(|c| c.id)
            });
            (found, next.flatten())
        }
        None => {
            state
                .store
                .corrections(&CorrectionQuery {
                    rover_id: rover.id,
                    near: None,
                    arm_model_id: None,
                    accepted_only,
                    sol_min: q.sol_min,
                    sol_max: q.sol_max,
                    after_id,
                    limit,
                })
                .await?
        }
    };
    let items = items
        .into_iter()
        .map(|c| CorrectionItem {
            distance_m: near.map(|(p, _)| (Vector3::from(c.location_m) - Vector3::from(p)).norm()),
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
            created_at: c.created_at,
        })
        .collect();
    Ok(Json(CorrectionPage {
        items,
        next_cursor: next.map(|n| n.to_string()),
    }))
}
