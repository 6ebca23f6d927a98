//! Placements: plan (sol 2), review, uplink, verify (sol 3), iterate.

use axum::Json;
use axum::extract::State;
use axum::http::{HeaderMap, StatusCode};
use nalgebra::Vector3;

use super::convert::{actor, finite, length_or, pixel, sol, target, target_dto, unknown};
use super::dto::{
    CorrectionDto, EventDto, PlacementRequest, PlacementResponse, PlanDoc, SourceDto, TargetInput,
    TransitionRequest, TriangulatedTarget, VerificationRequest, VerificationResponse,
    VerificationSummary, WarningDto,
};
use super::error::{ApiError, ApiJson, ApiPath};
use super::observations::{
    Models, ObservationParts, compute, current_models, pair_models, response,
};
use super::{ProblemDoc, SharedState};
use crate::epec::apply::{Policy, StoredCorrection};
use crate::epec::plan::{PlanError, PlanRequest, Warning, look_and_move, plan_placement};
use crate::geometry::kinematics::{IkSettings, IkTarget};
use crate::geometry::stereo::{StereoSettings, triangulate_pixels};
use crate::problem::{Category, Problem};
use crate::store::{NewPlacement, NewVerification, PlacementRecord, Transition};

/// Default accuracy a placement must reach, metres (domain: MER placements are verified to
/// about a millimetre).
pub const DEFAULT_TOLERANCE_M: f64 = 0.001;

/// A pixel-designated target whose rays miss by more than this gets a warning, metres.
const TARGET_RAY_GAP_WARN_M: f64 = 0.002;

fn warning_dto(w: &Warning) -> WarningDto {
    WarningDto {
        code: w.code.to_string(),
        message: w.message.clone(),
    }
}

fn plan_error(e: PlanError) -> ApiError {
    let location = match e {
        PlanError::Target(_) => "target",
        PlanError::Corrected(_) => "corrected_target",
    };
    ApiError::from(Problem::from(e.ik().clone())).at(location)
}

/// The full response for a stored placement.
pub(super) async fn placement_response(
    state: &SharedState,
    rec: &PlacementRecord,
) -> Result<PlacementResponse, ApiError> {
    let rover = state.store.rover_by_id(rec.rover_id).await?;
    let arm = state.store.arm_model(rec.arm_model_id).await?;
    let plan: PlanDoc = serde_json::from_str(&rec.plan_json).map_err(|e| ApiError::internal(&e))?;
    let history = state
        .store
        .placement_events(rec.id)
        .await?
        .into_iter()
        .map(|e| EventDto {
            from_status: e.from_status,
            to_status: e.to_status,
            actor: e.actor,
            sol: e.sol,
            comment: e.comment,
            at: e.at,
        })
        .collect();
    let verifications = state
        .store
        .placement_verifications(rec.id)
        .await?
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
        .collect();
    Ok(PlacementResponse {
        id: rec.id,
        rover: rover.name,
        sol: rec.sol,
        tool: rec.tool.clone(),
        status: rec.status.clone(),
        iteration: rec.iteration,
        previous_placement_id: rec.previous_placement_id,
        arm_model_version: arm.version,
        plan,
        history,
        verifications,
        created_at: rec.created_at.clone(),
        updated_at: rec.updated_at.clone(),
    })
}

/// Plan a corrected placement for review.
#[utoipa::path(post, path = "/v1/rovers/{rover}/placements", tag = "placements", request_body = PlacementRequest,
    params(("rover" = String, Path, description = "Rover name")),
    responses((status = 201, body = PlacementResponse), (status = 404, body = ProblemDoc), (status = 409, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn create_placement(
    State(state): State<SharedState>,
    ApiPath(rover): ApiPath<String>,
    headers: HeaderMap,
    ApiJson(req): ApiJson<PlacementRequest>,
) -> Result<(StatusCode, Json<PlacementResponse>), ApiError> {
    let models = current_models(&state, &rover).await?;
    let plan_sol = sol(req.sol)?;
    let who = actor(req.actor.as_deref(), &headers)?;
    if models.arm.tool(&req.tool).is_err() {
        return Err(unknown("tool", &req.tool));
    }
    let policy = Policy::parse(
        req.policy.as_deref().unwrap_or("nearest"),
        req.max_distance_m,
        req.k,
    )
    .map_err(|e| ApiError::from(Problem::invalid(e.to_string())))?;
    let tolerance_m = length_or(req.tolerance_m, DEFAULT_TOLERANCE_M, "tolerance_m")?;
    if tolerance_m == 0.0 {
        return Err(Problem::invalid("tolerance_m must be positive").into());
    }
    let mut extra_warnings = Vec::new();
    let (ik_target, target_pixels, stereo_pair_id) = match &req.target {
        TargetInput::Pose(p) => (target(p, "target")?, None, None),
        TargetInput::Pixels(px) => {
            let (pair, cams) = pair_models(&state, models.rover.id, &px.stereo_pair).await?;
            let lp = pixel(&px.left_pixel, "target.left_pixel")?;
            let rp = pixel(&px.right_pixel, "target.right_pixel")?;
            let tri = triangulate_pixels(&cams.0, &cams.1, &lp, &rp, &StereoSettings::default())
                .map_err(|e| ApiError::from(Problem::from(e)).at("target"))?;
            if tri.ray_gap_m > TARGET_RAY_GAP_WARN_M {
                extra_warnings.push(WarningDto {
                    code: "target_ray_gap_large".into(),
                    message: format!(
                        "the target's stereo rays miss by {:.6} m: check the designated pixels",
                        tri.ray_gap_m
                    ),
                });
            }
            for (eye, cam, p) in [("left", &cams.0, lp), ("right", &cams.1, rp)] {
                if !cam.contains(&p) {
                    return Err(Problem::invalid(format!(
                        "the target's {eye} pixel is outside the image"
                    ))
                    .into());
                }
            }
            let t = IkTarget {
                position_m: tri.point_m,
                azimuth_rad: finite(px.azimuth_rad, "target.azimuth_rad")?,
                elevation_rad: finite(px.elevation_rad, "target.elevation_rad")?,
            };
            (
                t,
                Some(TriangulatedTarget {
                    pixels: px.clone(),
                    stereo_pair_version: pair.version,
                    ray_gap_m: tri.ray_gap_m,
                }),
                Some(pair.id),
            )
        }
    };
    let k = match policy {
        Policy::Idw { k, .. } => k,
        _ => 1,
    };
    let candidates: Vec<StoredCorrection> = match policy.max_distance_m() {
        None => Vec::new(),
        Some(radius) => state
            .nearest_vectors(
                models.rover.id,
                models.arm_rec.id,
                &ik_target.position_m.into(),
                radius,
                k,
            )
            .into_iter()
            .map(|(c, _)| StoredCorrection {
                id: c.id,
                sol: c.sol,
                location_m: Vector3::from(c.location_m),
                correction_m: Vector3::from(c.correction_m),
                accepted: c.accepted,
            })
            .collect(),
    };
    let locality = state.locality_model(models.rover.id).await?;
    let plan = plan_placement(&PlanRequest {
        arm: &models.arm,
        tool: &req.tool,
        target: ik_target,
        candidates: &candidates,
        policy,
        locality,
        sol: plan_sol,
        ik: IkSettings::default(),
        tolerance_m,
    })
    .map_err(plan_error)?;
    let mut warnings: Vec<WarningDto> = plan.warnings.iter().map(warning_dto).collect();
    warnings.extend(extra_warnings);
    let doc = PlanDoc {
        target: target_dto(&plan.target),
        target_pixels,
        corrected_target: target_dto(&plan.corrected_target),
        correction: CorrectionDto {
            vector_m: plan.correction.vector_m.into(),
            policy: policy.name().into(),
            max_distance_m: policy.max_distance_m(),
            sources: plan
                .correction
                .sources
                .iter()
                .map(|s| SourceDto {
                    correction_id: s.correction_id,
                    distance_m: s.distance_m,
                    sol: s.sol,
                    weight: s.weight,
                })
                .collect(),
            nearest_distance_m: plan.correction.nearest_accepted_distance_m,
        },
        joints_rad: plan.joints_rad,
        uncorrected_joints_rad: plan.uncorrected_joints_rad,
        joint_change_rad: plan.joint_change_rad,
        branch: plan.branch,
        position_residual_m: plan.position_residual_m,
        pointing_residual_rad: plan.pointing_residual_rad,
        predicted_error_m: plan.predicted_error_m,
        tolerance_m,
        warnings,
    };
    let new = NewPlacement {
        rover_id: models.rover.id,
        sol: plan_sol,
        tool: req.tool.clone(),
        arm_model_id: models.arm_rec.id,
        stereo_pair_id,
        iteration: 1,
        previous_placement_id: None,
        plan_json: serde_json::to_string(&doc).map_err(|e| ApiError::internal(&e))?,
        actor: who,
        comment: req.comment.clone().unwrap_or_default(),
    };
    let (actor, comment) = (new.actor.clone(), new.comment.clone());
    let rec = match req.supersedes {
        None => state.placements.insert(new).await?,
        Some(old) => state.store.create_placement(&new, Some(old)).await?,
    };
    // Everything the response holds is known here: build it without reading it back.
    let history = vec![EventDto {
        from_status: None,
        to_status: rec.status.clone(),
        actor,
        sol: rec.sol,
        comment,
        at: rec.created_at.clone(),
    }];
    Ok((
        StatusCode::CREATED,
        Json(PlacementResponse {
            id: rec.id,
            rover: models.rover.name.clone(),
            sol: rec.sol,
            tool: rec.tool,
            status: rec.status,
            iteration: rec.iteration,
            previous_placement_id: rec.previous_placement_id,
            arm_model_version: models.arm_rec.version,
            plan: doc,
            history,
            verifications: Vec::new(),
            created_at: rec.created_at,
            updated_at: rec.updated_at,
        }),
    ))
}

/// One placement with its history and verifications.
#[utoipa::path(get, path = "/v1/placements/{id}", tag = "placements", params(("id" = i64, Path, description = "Placement id")),
    responses((status = 200, body = PlacementResponse), (status = 404, body = ProblemDoc)))]
pub async fn get_placement(
    State(state): State<SharedState>,
    ApiPath(id): ApiPath<i64>,
) -> Result<Json<PlacementResponse>, ApiError> {
    let rec = state.store.placement(id).await?;
    Ok(Json(placement_response(&state, &rec).await?))
}

async fn transition(
    state: &SharedState,
    id: i64,
    headers: &HeaderMap,
    req: &TransitionRequest,
    from: &[&str],
    to: &str,
) -> Result<Json<PlacementResponse>, ApiError> {
    let decision_sol = sol(req.sol)?;
    let who = actor(req.actor.as_deref(), headers)?;
    let current = state.store.placement(id).await?;
    if decision_sol < current.sol {
        return Err(Problem::invalid(format!(
            "sol {decision_sol} is before the plan's sol {}",
            current.sol
        ))
        .into());
    }
    let rec = state
        .store
        .transition(
            id,
            &Transition {
                from,
                to,
                actor: &who,
                sol: decision_sol,
                comment: &req.comment,
            },
        )
        .await?;
    Ok(Json(placement_response(state, &rec).await?))
}

/// Approve a proposed placement after review.
#[utoipa::path(post, path = "/v1/placements/{id}/approve", tag = "placements", request_body = TransitionRequest,
    params(("id" = i64, Path, description = "Placement id")),
    responses((status = 200, body = PlacementResponse), (status = 404, body = ProblemDoc), (status = 409, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn approve(
    State(state): State<SharedState>,
    ApiPath(id): ApiPath<i64>,
    headers: HeaderMap,
    ApiJson(req): ApiJson<TransitionRequest>,
) -> Result<Json<PlacementResponse>, ApiError> {
    transition(&state, id, &headers, &req, &["proposed"], "approved").await
}

/// Reject a proposed or approved placement.
#[utoipa::path(post, path = "/v1/placements/{id}/reject", tag = "placements", request_body = TransitionRequest,
    params(("id" = i64, Path, description = "Placement id")),
    responses((status = 200, body = PlacementResponse), (status = 404, body = ProblemDoc), (status = 409, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn reject(
    State(state): State<SharedState>,
    ApiPath(id): ApiPath<i64>,
    headers: HeaderMap,
    ApiJson(req): ApiJson<TransitionRequest>,
) -> Result<Json<PlacementResponse>, ApiError> {
    transition(
        &state,
        id,
        &headers,
        &req,
        &["proposed", "approved"],
        "rejected",
    )
    .await
}

/// Mark an approved placement as uplinked.
#[utoipa::path(post, path = "/v1/placements/{id}/uplink", tag = "placements", request_body = TransitionRequest,
    params(("id" = i64, Path, description = "Placement id")),
    responses((status = 200, body = PlacementResponse), (status = 404, body = ProblemDoc), (status = 409, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn uplink(
    State(state): State<SharedState>,
    ApiPath(id): ApiPath<i64>,
    headers: HeaderMap,
    ApiJson(req): ApiJson<TransitionRequest>,
) -> Result<Json<PlacementResponse>, ApiError> {
    transition(&state, id, &headers, &req, &["approved"], "uplinked").await
}

/// Verify an uplinked placement from the fiducial seen after the move. Within the
/// tolerance it is `verified`; otherwise `needs_iteration` with the next iteration proposed.
#[utoipa::path(post, path = "/v1/placements/{id}/verification", tag = "placements", request_body = VerificationRequest,
    params(("id" = i64, Path, description = "Placement id")),
    responses((status = 201, body = VerificationResponse), (status = 404, body = ProblemDoc), (status = 409, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn verify(
    State(state): State<SharedState>,
    ApiPath(id): ApiPath<i64>,
    headers: HeaderMap,
    ApiJson(req): ApiJson<VerificationRequest>,
) -> Result<(StatusCode, Json<VerificationResponse>), ApiError> {
    let rec = state.store.placement(id).await?;
    if rec.status != "uplinked" {
        return Err(Problem::new(
            Category::Conflict,
            "conflict",
            "Conflict",
            format!(
                "placement {id} is {}; only an uplinked placement can be verified",
                rec.status
            ),
        )
        .into());
    }
    let who = actor(req.actor.as_deref(), &headers)?;
    let tolerance_m = length_or(req.tolerance_m, DEFAULT_TOLERANCE_M, "tolerance_m")?;
    let plan: PlanDoc = serde_json::from_str(&rec.plan_json).map_err(|e| ApiError::internal(&e))?;
    if req.sol < rec.sol {
        return Err(Problem::invalid(format!(
            "sol {} is before the plan's sol {}",
            req.sol, rec.sol
        ))
        .into());
    }
    // Verify with the arm model the plan was made with, whatever has been registered since.
    let arm_rec = state.store.arm_model(rec.arm_model_id).await?;
    let arm = state.cache.arm(&arm_rec)?;
    let rover = state.store.rover_by_id(rec.rover_id).await?;
    let models = Models {
        rover,
        arm_rec: arm_rec.clone(),
        arm: arm.clone(),
    };
    let parts = ObservationParts {
        sol: req.sol,
        fiducial: &req.fiducial,
        joints_rad: &req.joints_rad,
        stereo_pair: &req.stereo_pair,
        left_pixel: &req.left_pixel,
        right_pixel: &req.right_pixel,
    };
    let computed = compute(&state, &models, &parts, "verification", &[]).await?;
    if !computed.new.accepted {
        let codes: Vec<String> = computed
            .flags
            .iter()
            .filter(|f| f.rejects)
            .map(|f| f.code.clone())
            .collect();
        return Err(Problem::new(
            Category::Impossible,
            "verification-observation-rejected",
            "Verification observation rejected",
            format!("the verification images fail the quality checks ({}); nothing was stored, the placement stays uplinked", codes.join(", ")),
        )
        .with("flags", serde_json::to_value(&computed.flags).unwrap_or_default())
        .into());
    }
    let target_t = target(&plan.target, "plan.target")?;
    let commanded = target(&plan.corrected_target, "plan.corrected_target")?;
    let step = look_and_move(
        &arm,
        &rec.tool,
        &req.joints_rad,
        &computed.observation.correction_m,
        &target_t,
        &commanded,
        tolerance_m,
    )
    .map_err(|e| ApiError::from(Problem::from(e)))?;
    let mut warnings = Vec::new();
    let next = match &step.next_commanded {
        None => None,
        Some(next_t) => match arm.inverse(
            &rec.tool,
            next_t,
            Some(&req.joints_rad),
            &IkSettings::default(),
        ) {
            Ok(sol_next) => {
                let vector: Vector3<f64> = next_t.position_m - target_t.position_m;
                let doc = PlanDoc {
                    target: plan.target,
                    target_pixels: plan.target_pixels.clone(),
                    corrected_target: target_dto(next_t),
                    correction: CorrectionDto {
                        vector_m: vector.into(),
                        policy: "iteration".into(),
                        max_distance_m: None,
                        sources: Vec::new(),
                        nearest_distance_m: None,
                    },
                    joint_change_rad: sol_next
                        .joints_rad
                        .iter()
                        .zip(&plan.uncorrected_joints_rad)
                        .map(|(a, b)| a - b)
                        .collect(),
                    joints_rad: sol_next.joints_rad,
                    uncorrected_joints_rad: plan.uncorrected_joints_rad.clone(),
                    branch: sol_next.branch.label(),
                    position_residual_m: sol_next.position_residual_m,
                    pointing_residual_rad: sol_next.pointing_residual_rad,
                    predicted_error_m: None,
                    tolerance_m: plan.tolerance_m,
                    warnings: vec![WarningDto {
                        code: "iteration".into(),
                        message: format!(
                            "iteration {} after placement {id} missed by {:.6} m on sol {}: the command moves by the miss seen in the verification images",
                            rec.iteration + 1,
                            step.final_error_m,
                            req.sol
                        ),
                    }],
                };
                Some(NewPlacement {
                    rover_id: rec.rover_id,
                    sol: req.sol,
                    tool: rec.tool.clone(),
                    arm_model_id: rec.arm_model_id,
                    stereo_pair_id: Some(computed.pair.id),
                    iteration: rec.iteration + 1,
                    previous_placement_id: Some(id),
                    plan_json: serde_json::to_string(&doc).map_err(|e| ApiError::internal(&e))?,
                    actor: who.clone(),
                    comment: format!(
                        "next iteration proposed by the verification of placement {id}"
                    ),
                })
            }
            Err(e) => {
                warnings.push(WarningDto {
                    code: "next_iteration_unsolvable".into(),
                    message: format!("no next iteration could be planned: {e}"),
                });
                None
            }
        },
    };
    let status = if step.verified {
        "verified"
    } else {
        "needs_iteration"
    };
    let (vrec, correction_id) = state
        .store
        .insert_verification(&NewVerification {
            placement_id: id,
            observation: computed.new.clone(),
            final_error_m: step.final_error_m,
            tolerance_m,
            source_distance_m: plan.correction.sources.first().map(|s| s.distance_m),
            status,
            next,
            actor: who,
            comment: req.comment.clone().unwrap_or_default(),
        })
        .await?;
    state.forget_locality(rec.rover_id);
    let obs_rec = state.store.observation(vrec.observation_id).await?;
    state.index_vectors([computed.new.correction_record(
        obs_rec.id,
        correction_id,
        &obs_rec.created_at,
        arm_rec.version,
        (&computed.pair.name, computed.pair.version),
    )]);
    let observation = response(
        obs_rec.id,
        correction_id,
        &models.rover.name,
        &computed.new,
        computed.flags,
        arm_rec.version,
        &computed.pair,
        obs_rec.created_at,
    )?;
    let next_placement = match vrec.next_placement_id {
        Some(nid) => Some(Box::new(
            placement_response(&state, &state.store.placement(nid).await?).await?,
        )),
        None => None,
    };
    Ok((
        StatusCode::CREATED,
        Json(VerificationResponse {
            id: vrec.id,
            placement_id: id,
            final_error_m: step.final_error_m,
            status: status.into(),
            tolerance_m,
            vision_tool_position_m: step.vision_tool_position_m.into(),
            observation,
            next_placement,
            warnings,
        }),
    ))
}
