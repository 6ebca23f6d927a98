//! The CLI's geometry tools as stateless endpoints.

use std::sync::Arc;

use axum::Json;
use axum::extract::State;

use super::error::{ApiError, ApiJson};
use super::{ProblemDoc, SharedState};
use crate::geometry::kinematics::{ArmModel, IkSettings, IkSolution};
use crate::geometry::stereo::{
    DEFAULT_MIN_CONVERGENCE_RAD, StereoSettings, position_covariance, triangulate_pixels,
};
use crate::models::ArmModelDoc;
use crate::problem::{Problem, finite_result};
use crate::wire::convert::{camera, joints, pixel, target, vec3};
use crate::wire::{
    FkRequest, FkResponse, IkAllResponse, IkRequest, IkSolutionDto, ProjectRequest,
    ProjectResponse, TriangulateRequest, TriangulateResponse, UnprojectRequest, UnprojectResponse,
    WarningDto,
};

/// Largest pixel σ accepted for a covariance, pixels.
pub const MAX_SIGMA_PX: f64 = 100.0;

fn rows3(m: &nalgebra::Matrix3<f64>) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|i| [m[(i, 0)], m[(i, 1)], m[(i, 2)]])
}

async fn arm_for(
    state: &SharedState,
    rover: Option<&str>,
    doc: Option<&serde_json::Value>,
) -> Result<Arc<ArmModel>, ApiError> {
    match (rover, doc) {
        (Some(r), None) => Ok(state.current_models(r).await?.arm),
        (None, Some(v)) => {
            let doc: ArmModelDoc = serde_json::from_value(v.clone()).map_err(|e| {
                ApiError::from(Problem::from(crate::models::ArmModelError::from(e))).at("arm_model")
            })?;
            Ok(Arc::new(doc.to_model().map_err(|e| {
                ApiError::from(Problem::from(e)).at("arm_model")
            })?))
        }
        _ => Err(Problem::invalid("give exactly one of rover and arm_model").into()),
    }
}

/// The unit-length warnings of the models used, each named by its place in the request.
fn camera_warnings(cams: &[(&str, &crate::geometry::camera::CameraModel)]) -> Vec<WarningDto> {
    cams.iter()
        .flat_map(|(name, cam)| {
            cam.unit_warnings().into_iter().map(move |w| WarningDto {
                code: "camera_axis_not_unit".into(),
                message: format!("{name}: {w}"),
            })
        })
        .collect()
}

fn solution_dto(s: IkSolution) -> IkSolutionDto {
    IkSolutionDto {
        branch: s.branch.label(),
        joints_rad: s.joints_rad,
        position_residual_m: s.position_residual_m,
        pointing_residual_rad: s.pointing_residual_rad,
        joint_change_rad: s.joint_change_rad,
    }
}

/// Project a rover-frame point through a camera.
#[utoipa::path(post, path = "/v1/geometry/project", tag = "geometry", request_body = ProjectRequest,
    responses((status = 200, body = ProjectResponse), (status = 422, body = ProblemDoc)))]
pub async fn project(
    ApiJson(req): ApiJson<ProjectRequest>,
) -> Result<Json<ProjectResponse>, ApiError> {
    let (cam, _) = camera(&req.camera, "camera")?;
    let p = cam
        .project(&vec3(&req.point_m, "point_m")?)
        .map_err(Problem::from)?;
    let j = p.jacobian_px_per_m;
    finite_result(p.pixel.iter().copied(), "pixel")?;
    finite_result([p.range_m], "range_m")?;
    finite_result(j.iter().copied(), "jacobian_px_per_m")?;
    Ok(Json(ProjectResponse {
        pixel: [p.pixel.x, p.pixel.y],
        range_m: p.range_m,
        jacobian_px_per_m: [
            [j[(0, 0)], j[(0, 1)], j[(0, 2)]],
            [j[(1, 0)], j[(1, 1)], j[(1, 2)]],
        ],
        in_image: cam.contains(&p.pixel),
        warnings: camera_warnings(&[("camera", &cam)]),
    }))
}

/// Unproject a pixel to a ray.
#[utoipa::path(post, path = "/v1/geometry/unproject", tag = "geometry", request_body = UnprojectRequest,
    responses((status = 200, body = UnprojectResponse), (status = 422, body = ProblemDoc)))]
pub async fn unproject(
    ApiJson(req): ApiJson<UnprojectRequest>,
) -> Result<Json<UnprojectResponse>, ApiError> {
    let (cam, _) = camera(&req.camera, "camera")?;
    let px = pixel(&req.pixel, "pixel")?;
    let ray = cam.unproject(&px).map_err(Problem::from)?;
    finite_result(ray.origin_m.iter().copied(), "origin_m")?;
    finite_result(ray.direction.iter().copied(), "direction")?;
    Ok(Json(UnprojectResponse {
        origin_m: ray.origin_m.into(),
        direction: ray.direction.into_inner().into(),
        in_image: cam.contains(&px),
        warnings: camera_warnings(&[("camera", &cam)]),
    }))
}

/// Triangulate a pixel pair, with the position covariance for a pixel σ.
#[utoipa::path(post, path = "/v1/geometry/triangulate", tag = "geometry", request_body = TriangulateRequest,
    responses((status = 200, body = TriangulateResponse), (status = 422, body = ProblemDoc)))]
pub async fn triangulate(
    ApiJson(req): ApiJson<TriangulateRequest>,
) -> Result<Json<TriangulateResponse>, ApiError> {
    Ok(Json(triangulated(&req)?))
}

/// The triangulation of a request: the point, its quality figures and covariance.
fn triangulated(req: &TriangulateRequest) -> Result<TriangulateResponse, Problem> {
    let (l, _) = camera(&req.left, "left")?;
    let (r, _) = camera(&req.right, "right")?;
    let lp = pixel(&req.left_pixel, "left_pixel")?;
    let rp = pixel(&req.right_pixel, "right_pixel")?;
    let settings = StereoSettings {
        min_convergence_rad: req
            .min_convergence_rad
            .unwrap_or(DEFAULT_MIN_CONVERGENCE_RAD),
    };
    let sigma_px = req.sigma_px.unwrap_or(0.5);
    // A pixel σ beyond a hundred pixels is no measurement; far beyond it the covariance
    // overflows.
    if !(sigma_px.is_finite() && sigma_px > 0.0 && sigma_px <= MAX_SIGMA_PX) {
        return Err(Problem::invalid(format!(
            "sigma_px must be in (0, {MAX_SIGMA_PX}] px, got {sigma_px}"
        )));
    }
    let t = triangulate_pixels(&l, &r, &lp, &rp, &settings).map_err(Problem::from)?;
    let cov = position_covariance(&l, &r, &lp, &rp, sigma_px, &settings).map_err(Problem::from)?;
    finite_result(t.point_m.iter().copied(), "point_m")?;
    finite_result(
        [
            t.ray_gap_m,
            t.convergence_angle_rad,
            t.range_left_m,
            t.range_right_m,
        ],
        "stereo quality figures",
    )?;
    finite_result(cov.iter().copied(), "covariance_m2")?;
    Ok(TriangulateResponse {
        point_m: t.point_m.into(),
        ray_gap_m: t.ray_gap_m,
        convergence_angle_rad: t.convergence_angle_rad,
        range_m: [t.range_left_m, t.range_right_m],
        covariance_m2: rows3(&cov),
        warnings: camera_warnings(&[("left", &l), ("right", &r)]),
    })
}

/// Forward kinematics of a tool.
#[utoipa::path(post, path = "/v1/geometry/fk", tag = "geometry", request_body = FkRequest,
    responses((status = 200, body = FkResponse), (status = 404, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn fk(
    State(state): State<SharedState>,
    ApiJson(req): ApiJson<FkRequest>,
) -> Result<Json<FkResponse>, ApiError> {
    let arm = arm_for(&state, req.rover.as_deref(), req.arm_model.as_ref()).await?;
    let q = joints(&req.joints_rad, arm.joints().len(), "joints_rad")?;
    let pose = arm.forward(&req.tool, &q).map_err(Problem::from)?;
    finite_result(pose.position_m.iter().copied(), "position_m")?;
    finite_result(pose.rotation.iter().copied(), "rotation")?;
    finite_result([pose.azimuth_rad, pose.elevation_rad], "pointing")?;
    Ok(Json(FkResponse {
        position_m: pose.position_m.into(),
        rotation: rows3(&pose.rotation),
        azimuth_rad: pose.azimuth_rad,
        elevation_rad: pose.elevation_rad,
    }))
}

/// Inverse kinematics for `(x, y, z, azimuth, elevation)`; with a seed, the nearest
/// solution in the seed's branch; with `all`, every solution.
#[utoipa::path(post, path = "/v1/geometry/ik", tag = "geometry", request_body = IkRequest,
    responses((status = 200, body = IkSolutionDto), (status = 404, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn ik(
    State(state): State<SharedState>,
    ApiJson(req): ApiJson<IkRequest>,
) -> Result<Json<serde_json::Value>, ApiError> {
    let arm = arm_for(&state, req.rover.as_deref(), req.arm_model.as_ref()).await?;
    let t = target(&req.target, "target")?;
    let settings = IkSettings::default();
    // The seed is checked whether or not every solution is asked for (with `all` it
    // orders them and gives each its joint change).
    let seed = match &req.seed_joints_rad {
        Some(s) => Some(joints(s, arm.joints().len(), "seed_joints_rad")?),
        None => None,
    };
    if req.all {
        let sols = arm
            .inverse_all_near(&req.tool, &t, seed.as_deref(), &settings)
            .map_err(Problem::from)?;
        let body = IkAllResponse {
            solutions: sols.into_iter().map(solution_dto).collect(),
        };
        return serde_json::to_value(body)
            .map(Json)
            .map_err(|e| ApiError::internal(&e));
    }
    let sol = arm
        .inverse(&req.tool, &t, seed.as_deref(), &settings)
        .map_err(Problem::from)?;
    serde_json::to_value(solution_dto(sol))
        .map(Json)
        .map_err(|e| ApiError::internal(&e))
}
