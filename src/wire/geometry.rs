//! The stateless geometry tools.

use super::*;
use utoipa::openapi::schema::{ArrayBuilder, ObjectBuilder, Type};
use utoipa::openapi::{RefOr, Schema};

/// `POST /v1/geometry/project`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ProjectRequest {
    /// The camera.
    pub camera: CameraInput,
    /// Rover-frame point, metres.
    #[schema(min_items = 3, max_items = 3)]
    pub point_m: [f64; 3],
}

/// Projection result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ProjectResponse {
    /// `(sample, line)`.
    #[schema(min_items = 2, max_items = 2)]
    pub pixel: [f64; 2],
    /// Distance along A, metres.
    pub range_m: f64,
    /// d(pixel)/d(point), pixels per metre.
    #[schema(schema_with = matrix_2x3)]
    pub jacobian_px_per_m: [[f64; 3]; 2],
    /// Whether the pixel is on the image.
    pub in_image: bool,
    /// Warnings about the camera models as given (an axis that is not unit length).
    pub warnings: Vec<WarningDto>,
}

/// `POST /v1/geometry/unproject`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct UnprojectRequest {
    /// The camera.
    pub camera: CameraInput,
    /// `(sample, line)`.
    #[schema(min_items = 2, max_items = 2)]
    pub pixel: [f64; 2],
}

/// A ray.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct UnprojectResponse {
    /// Origin, metres.
    #[schema(min_items = 3, max_items = 3)]
    pub origin_m: [f64; 3],
    /// Unit direction.
    #[schema(min_items = 3, max_items = 3)]
    pub direction: [f64; 3],
    /// Whether the pixel is on the image.
    pub in_image: bool,
    /// Warnings about the camera models as given (an axis that is not unit length).
    pub warnings: Vec<WarningDto>,
}

/// `POST /v1/geometry/triangulate`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct TriangulateRequest {
    /// Left camera.
    pub left: CameraInput,
    /// Right camera.
    pub right: CameraInput,
    /// Left pixel.
    #[schema(min_items = 2, max_items = 2)]
    pub left_pixel: [f64; 2],
    /// Right pixel.
    #[schema(min_items = 2, max_items = 2)]
    pub right_pixel: [f64; 2],
    /// Pixel σ for the covariance (default 0.5), in (0, 100].
    #[serde(default)]
    #[schema(exclusive_minimum = 0.0, maximum = 100.0)]
    pub sigma_px: Option<f64>,
    /// Minimum convergence angle, radians (default 0.005).
    #[serde(default)]
    pub min_convergence_rad: Option<f64>,
}

/// A triangulated point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct TriangulateResponse {
    /// Midpoint of closest approach, metres.
    #[schema(min_items = 3, max_items = 3)]
    pub point_m: [f64; 3],
    /// Ray gap, metres.
    pub ray_gap_m: f64,
    /// Angle between the rays, radians.
    pub convergence_angle_rad: f64,
    /// Distance along each ray, metres.
    #[schema(min_items = 2, max_items = 2)]
    pub range_m: [f64; 2],
    /// Position covariance for `sigma_px`, m².
    #[schema(schema_with = matrix_3x3)]
    pub covariance_m2: [[f64; 3]; 3],
    /// Warnings about the camera models as given (an axis that is not unit length).
    pub warnings: Vec<WarningDto>,
}

/// The arm for `fk` and `ik`: a registered rover's current model, or a model document.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct FkRequest {
    /// Rover name (its current arm model).
    #[serde(default)]
    pub rover: Option<String>,
    /// Or an `epec-arm-model/1` document.
    #[serde(default)]
    #[schema(value_type = Option<Object>)]
    pub arm_model: Option<Value>,
    /// Tool name.
    pub tool: String,
    /// Joint angles, radians.
    pub joints_rad: Vec<f64>,
}

/// A tool pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FkResponse {
    /// Tool point, metres.
    #[schema(min_items = 3, max_items = 3)]
    pub position_m: [f64; 3],
    /// Row-major rotation.
    #[schema(schema_with = matrix_3x3)]
    pub rotation: [[f64; 3]; 3],
    /// Azimuth, radians.
    pub azimuth_rad: f64,
    /// Elevation, radians.
    pub elevation_rad: f64,
}

/// `POST /v1/geometry/ik`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct IkRequest {
    /// Rover name (its current arm model).
    #[serde(default)]
    pub rover: Option<String>,
    /// Or an `epec-arm-model/1` document.
    #[serde(default)]
    #[schema(value_type = Option<Object>)]
    pub arm_model: Option<Value>,
    /// Tool name.
    pub tool: String,
    /// Target.
    pub target: TargetPose,
    /// Keep this joint vector's branch and return the nearest solution (each angle at most
    /// 100 rad in magnitude). With `all`, order the solutions by distance from it instead.
    #[serde(default)]
    pub seed_joints_rad: Option<Vec<f64>>,
    /// List every solution (`{"solutions": [...]}`), nearest the seed (or zero) first.
    #[serde(default)]
    pub all: bool,
}

/// An IK solution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(as = IkSolution)]
pub struct IkSolutionDto {
    /// Joint angles, radians.
    pub joints_rad: Vec<f64>,
    /// Position residual, metres.
    pub position_residual_m: f64,
    /// Pointing residual, radians.
    pub pointing_residual_rad: f64,
    /// Configuration branch.
    pub branch: String,
    /// Solution minus seed, radians (seeded solves).
    pub joint_change_rad: Option<Vec<f64>>,
}

/// All IK solutions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct IkAllResponse {
    /// Distinct solutions within limits.
    pub solutions: Vec<IkSolutionDto>,
}

/// A `rows × cols` matrix of numbers as nested arrays of fixed lengths.
fn matrix(rows: usize, cols: usize) -> RefOr<Schema> {
    let row = ArrayBuilder::new()
        .items(ObjectBuilder::new().schema_type(Type::Number).format(Some(
            utoipa::openapi::SchemaFormat::KnownFormat(utoipa::openapi::KnownFormat::Double),
        )))
        .min_items(Some(cols))
        .max_items(Some(cols));
    RefOr::T(Schema::Array(
        ArrayBuilder::new()
            .items(row)
            .min_items(Some(rows))
            .max_items(Some(rows))
            .description(Some(format!("{rows}×{cols}, row-major")))
            .build(),
    ))
}

/// Schema of a 3×3 matrix.
pub fn matrix_3x3() -> RefOr<Schema> {
    matrix(3, 3)
}

/// Schema of a 2×3 matrix.
pub fn matrix_2x3() -> RefOr<Schema> {
    matrix(2, 3)
}
