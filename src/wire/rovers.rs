//! Rovers and their arm-model and stereo-pair versions.

use super::*;

/// A stereo pair to register (a new version when the name exists).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct StereoPairInput {
    /// Pair name, e.g. `front_hazcam`.
    pub name: String,
    /// σ of the fiducial detection in these images, pixels (0 to 10; default 0.3): the
    /// stereo part of every correction vector's covariance.
    #[serde(default)]
    pub pixel_sigma_px: Option<f64>,
    /// Left eye.
    pub left: CameraInput,
    /// Right eye.
    pub right: CameraInput,
    /// Provenance notes (say here when an eye is a stand-in).
    #[serde(default)]
    pub notes: String,
    /// Refuse with 409 unless the pair's current version is this (0 for a new name).
    #[serde(default)]
    pub expected_current_version: Option<i64>,
}

/// `POST /v1/rovers`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateRoverRequest {
    /// Unique short name (lowercase letters, digits, `-` and `_`).
    pub name: String,
    /// Human name.
    #[serde(default)]
    pub display_name: String,
    /// Provenance notes.
    #[serde(default)]
    pub notes: String,
    /// An `epec-arm-model/1` document.
    #[schema(value_type = Object)]
    pub arm_model: Value,
    /// Its stereo pairs.
    #[serde(default)]
    pub stereo_pairs: Vec<StereoPairInput>,
}

/// `POST /v1/rovers/{rover}/arm-models`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ArmModelRequest {
    /// An `epec-arm-model/1` document.
    #[schema(value_type = Object)]
    pub arm_model: Value,
    /// Refuse with 409 unless the current version is this.
    #[serde(default)]
    pub expected_current_version: Option<i64>,
}

/// A rover in a listing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RoverSummary {
    /// Short name.
    pub name: String,
    /// Human name.
    pub display_name: String,
    /// Provenance notes.
    pub notes: String,
    /// Current arm-model version.
    pub arm_model_version: i64,
    /// Current stereo-pair versions.
    pub stereo_pairs: Vec<VersionRef>,
    /// RFC 3339.
    pub created_at: String,
}

/// `GET /v1/rovers`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RoverList {
    /// The rovers.
    pub items: Vec<RoverSummary>,
}

/// An arm-model version.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ArmModelVersion {
    /// Version number.
    pub version: i64,
    /// The document.
    #[schema(value_type = Object)]
    pub arm_model: Value,
    /// RFC 3339.
    pub created_at: String,
}

/// A stereo-pair version.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct StereoPairVersion {
    /// Pair name.
    pub name: String,
    /// Version number.
    pub version: i64,
    /// Left eye, JPL text.
    pub left_model: String,
    /// Right eye, JPL text.
    pub right_model: String,
    /// Provenance notes.
    pub notes: String,
    /// RFC 3339.
    pub created_at: String,
    /// σ of its fiducial detection, pixels.
    pub pixel_sigma_px: f64,
}

/// `GET /v1/rovers/{rover}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RoverDetail {
    /// Short name.
    pub name: String,
    /// Human name.
    pub display_name: String,
    /// Provenance notes.
    pub notes: String,
    /// Current arm model.
    pub arm_model: ArmModelVersion,
    /// Current stereo pairs.
    pub stereo_pairs: Vec<StereoPairVersion>,
    /// RFC 3339.
    pub created_at: String,
}
