//! Fiducial sightings, and the wire form of a stored one.

use super::*;
use crate::problem::Problem;
use crate::service::observations::RecordedObservation;

/// One corner of a fiducial in both images.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CornerPixelsInput {
    /// The corner in the left image `(sample, line)`.
    #[schema(min_items = 2, max_items = 2)]
    pub left_pixel: [f64; 2],
    /// The corner in the right image.
    #[schema(min_items = 2, max_items = 2)]
    pub right_pixel: [f64; 2],
}

/// A fiducial observation from one sol's stereo images.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ObservationRequest {
    /// Sol of the images.
    pub sol: i64,
    /// Fiducial tool-frame name.
    pub fiducial: String,
    /// Joint angles when the images were taken, radians.
    pub joints_rad: Vec<f64>,
    /// Stereo pair name.
    pub stereo_pair: String,
    /// Fiducial pixel, left image `(sample, line)`; with `right_pixel`, for a point
    /// fiducial (or a fiducial's origin). Give these or `corners`.
    #[serde(default)]
    #[schema(min_items = 2, max_items = 2)]
    pub left_pixel: Option<[f64; 2]>,
    /// Fiducial pixel, right image.
    #[serde(default)]
    #[schema(min_items = 2, max_items = 2)]
    pub right_pixel: Option<[f64; 2]>,
    /// For a fiducial with a corner layout in the arm model: each corner's pixels, in the
    /// layout's order (in place of `left_pixel` and `right_pixel`). The service
    /// triangulates each corner and fits the fiducial's pose.
    #[serde(default)]
    #[schema(min_items = 1, max_items = 64)]
    pub corners: Option<Vec<CornerPixelsInput>>,
    /// What the fiducial detector reported (`saturation_fraction`, `contrast`, `score`):
    /// any saturated pixel in the fiducial rejects the vector (`saturated`).
    #[serde(default)]
    pub detector: Option<Detector>,
    /// The gravity direction in the rover frame when the images were taken (a unit
    /// vector; its length may differ from 1 by at most 1e-3). Arm droop changes with
    /// tilt, so placements can prefer vectors measured at a similar attitude.
    #[serde(default)]
    #[schema(min_items = 3, max_items = 3)]
    pub gravity_rover: Option<[f64; 3]>,
    /// Joint temperatures when the images were taken, °C by name (at most 32; −273.15
    /// to 200 °C).
    #[serde(default)]
    pub temperatures_c: Option<std::collections::BTreeMap<String, f64>>,
}

/// A batch of observations, stored all or nothing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ObservationBatchRequest {
    /// The observations.
    pub observations: Vec<ObservationRequest>,
}

/// The outlier test of a new vector against its stored neighbours.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Outlier {
    /// Neighbours within 0.10 m (same arm model, accepted).
    pub neighbours: usize,
    /// Robust z-score; null with fewer than 3 neighbours.
    pub score: Option<f64>,
    /// Median neighbour vector, metres (null without neighbours).
    #[schema(min_items = 3, max_items = 3)]
    pub median_m: Option<[f64; 3]>,
}

/// A stored observation with what was computed from it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ObservationResponse {
    /// Observation id.
    pub id: i64,
    /// Rover name.
    pub rover: String,
    /// `observation` or `verification`.
    pub purpose: String,
    /// Sol of the images.
    pub sol: i64,
    /// Fiducial.
    pub fiducial: String,
    /// Joint angles, radians.
    pub joints_rad: Vec<f64>,
    /// Arm-model version used.
    pub arm_model_version: i64,
    /// Stereo pair and version used.
    pub stereo_pair: VersionRef,
    /// Left pixel (for a full-pose observation, the corners' mean pixel).
    #[schema(min_items = 2, max_items = 2)]
    pub left_pixel: [f64; 2],
    /// Right pixel (likewise).
    #[schema(min_items = 2, max_items = 2)]
    pub right_pixel: [f64; 2],
    /// `p_kin`, metres (for a full-pose observation, of the fiducial's origin; likewise
    /// `p_vis` is the fitted origin, the ray gap, reprojection residuals and predicted σ
    /// the worst corner's, the convergence angle the narrowest, the ranges the corners'
    /// mean).
    #[schema(min_items = 3, max_items = 3)]
    pub kinematic_position_m: [f64; 3],
    /// `p_vis` (the vector's anchor), metres.
    #[schema(min_items = 3, max_items = 3)]
    pub stereo_position_m: [f64; 3],
    /// `p_kin − p_vis`, metres.
    #[schema(min_items = 3, max_items = 3)]
    pub correction_m: [f64; 3],
    /// Its length, metres.
    pub correction_norm_m: f64,
    /// Id of the stored correction vector.
    pub correction_id: i64,
    /// Stereo ray gap, metres.
    pub ray_gap_m: f64,
    /// Angle between the rays, radians.
    pub convergence_angle_rad: f64,
    /// Distance along each ray, metres.
    #[schema(min_items = 2, max_items = 2)]
    pub range_m: [f64; 2],
    /// Reprojection residual of `p_vis` in each eye, pixels.
    #[schema(min_items = 2, max_items = 2)]
    pub reprojection_residual_px: [f64; 2],
    /// Predicted stereo position σ along its worst axis for the pair's pixel σ, metres.
    pub predicted_sigma_m: f64,
    /// Whether the vector may be applied.
    pub accepted: bool,
    /// Quality flags.
    pub flags: Vec<FlagDto>,
    /// RFC 3339.
    pub created_at: String,
    /// Covariance of the correction, m² (stereo from the pair's pixel σ, plus kinematics
    /// from the arm model's joint-reading σ; null for vectors stored before covariances
    /// were kept).
    #[serde(default)]
    pub covariance_m2: Option<[[f64; 3]; 3]>,
    /// Standard deviations along the covariance's principal axes, largest first, m.
    #[serde(default)]
    #[schema(min_items = 3, max_items = 3)]
    pub sigma_m: Option<[f64; 3]>,
    /// What the fiducial detector reported, when given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detector: Option<Detector>,
    /// For a full-pose observation: each corner's pixels, triangulation and fit residual,
    /// in the layout's order (null for a point observation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub corners: Option<Vec<CornerResult>>,
    /// For a full-pose observation: the pose correction (null for a point observation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose_correction: Option<PoseCorrectionDto>,
    /// For a full-pose observation: root mean square of the corners' fit residuals,
    /// metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit_rms_residual_m: Option<f64>,
    /// For a full-pose observation: the fiducial's rotation by kinematics, row-major.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kinematic_rotation: Option<[[f64; 3]; 3]>,
    /// For a full-pose observation: the fiducial's rotation fitted to its corners.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stereo_rotation: Option<[[f64; 3]; 3]>,
    /// The product ids of the labels it was read from (empty when typed in).
    pub source_products: Vec<String>,
    /// The gravity direction in the rover frame at image time (null when not given).
    #[schema(min_items = 3, max_items = 3)]
    pub gravity_rover: Option<[f64; 3]>,
    /// Joint temperatures at image time, °C by name (empty when not given).
    pub temperatures_c: std::collections::BTreeMap<String, f64>,
}

/// The response of a batch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ObservationBatchResponse {
    /// In request order.
    pub items: Vec<ObservationResponse>,
}

/// `POST /v1/rovers/{rover}/observations/from-labels`: joints, sol and cameras from the two
/// images' PDS labels, the fiducial's pixels from the operator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct LabelObservationRequest {
    /// The left image's PDS3 label (ODL text).
    #[schema(min_length = 1)]
    pub left_label: String,
    /// The right image's PDS3 label.
    #[schema(min_length = 1)]
    pub right_label: String,
    /// The tool frame that is the fiducial.
    pub fiducial: String,
    /// The fiducial in the left image `(sample, line)`.
    #[schema(min_items = 2, max_items = 2)]
    pub left_pixel: [f64; 2],
    /// The fiducial in the right image.
    #[schema(min_items = 2, max_items = 2)]
    pub right_pixel: [f64; 2],
}

/// The wire form of a stored observation.
pub fn observation_response(o: RecordedObservation) -> Result<ObservationResponse, Problem> {
    let (c, norm) = o.data.correction();
    let pose: Option<PoseDetail> = o
        .data
        .pose_json
        .as_deref()
        .map(serde_json::from_str)
        .transpose()
        .map_err(|e| crate::service::internal(&e))?;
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
            .map_err(|e| crate::service::internal(&e))?,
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
            .map_err(|e| crate::service::internal(&e))?,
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
            Some(j) => serde_json::from_str(j).map_err(|e| crate::service::internal(&e))?,
            None => Vec::new(),
        },
        gravity_rover: o.data.gravity_rover,
        temperatures_c: match &o.data.temperatures_c_json {
            Some(j) => serde_json::from_str(j).map_err(|e| crate::service::internal(&e))?,
            None => std::collections::BTreeMap::new(),
        },
        flags: o.flags,
        created_at: o.created_at,
    })
}
