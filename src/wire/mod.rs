//! Wire types: the JSON of the HTTP API and of the command line's answers (snake_case,
//! units in field names) with their OpenAPI schemas, split by resource; their mapping from
//! the service's records (`*_response`, `correction_page`); and the conversions of requests
//! to the use cases' validated inputs (`convert`). Both `api` and `cli` use this module;
//! it knows no HTTP and no command line. The stored documents (plans, flags) are defined by
//! the service and re-exported here.

pub mod cached;
pub mod convert;
pub mod corrections;
pub mod geometry;
pub mod identifications;
pub mod images;
pub mod observations;
pub mod placements;
pub mod reports;
pub mod rovers;
pub mod service;
pub mod tokens;
pub mod waypoints;

pub use cached::*;
pub use corrections::*;
pub use geometry::*;
pub use identifications::*;
pub use images::*;
pub use observations::*;
pub use placements::*;
pub use reports::*;
pub use rovers::*;
pub use service::*;
pub use tokens::*;
pub use waypoints::*;

use serde::{Deserialize, Serialize};
use serde_json::Value;
use utoipa::ToSchema;

pub use crate::service::records::{
    CacheMember, CachedDetail, CornerResult, Correction, Detector, FlagDto, PixelTarget, PlanDoc,
    Pointing, PoseCorrectionDto, PoseDetail, Source, TargetPose, TriangulatedTarget, WarningDto,
};

/// A placement target: a pose, or stereo pixels plus pointing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(untagged)]
pub enum TargetInput {
    /// Position and pointing.
    Pose(TargetPose),
    /// Stereo pixels and pointing.
    Pixels(PixelTarget),
}

/// A camera model as JSON vectors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(as = CameraVectors)]
#[serde(deny_unknown_fields)]
pub struct CameraJson {
    /// `cahv`, `cahvor` or `cahvore`.
    pub kind: String,
    /// CAHVORE type 1 (perspective), 2 (fisheye) or 3 (general).
    #[serde(default)]
    pub cahvore_type: Option<u8>,
    /// CAHVORE linearity (type 3 only; 1 for type 1, 0 for type 2).
    #[serde(default)]
    pub linearity: Option<f64>,
    /// Centre, metres.
    #[schema(min_items = 3, max_items = 3)]
    pub c: [f64; 3],
    /// Unit optical axis.
    #[schema(min_items = 3, max_items = 3)]
    pub a: [f64; 3],
    /// Horizontal vector, pixels.
    #[schema(min_items = 3, max_items = 3)]
    pub h: [f64; 3],
    /// Vertical vector, pixels.
    #[schema(min_items = 3, max_items = 3)]
    pub v: [f64; 3],
    /// Unit distortion axis (CAHVOR, CAHVORE).
    #[serde(default)]
    #[schema(min_items = 3, max_items = 3)]
    pub o: Option<[f64; 3]>,
    /// Radial distortion (CAHVOR, CAHVORE).
    #[serde(default)]
    #[schema(min_items = 3, max_items = 3)]
    pub r: Option<[f64; 3]>,
    /// Entrance-pupil terms (CAHVORE).
    #[serde(default)]
    #[schema(min_items = 3, max_items = 3)]
    pub e: Option<[f64; 3]>,
    /// Image size `[width, height]`, pixels.
    #[serde(default)]
    #[schema(min_items = 2, max_items = 2)]
    pub dimensions_px: Option<[u32; 2]>,
}

/// A camera model: JPL text (as in a `.cahvore` file), a PDS image label (its
/// `GEOMETRIC_CAMERA_MODEL` is read), or JSON vectors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(untagged)]
pub enum CameraInput {
    /// The JPL camera-model file text.
    Text(String),
    /// JSON vectors.
    Json(Box<CameraJson>),
}

/// A model version reference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct VersionRef {
    /// Name (stereo pairs) or `arm`.
    pub name: String,
    /// Version number.
    pub version: i64,
}
