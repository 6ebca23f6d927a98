//! The documents the workflow stores and shows as they are: a plan as it was computed
//! (kept as JSON with the placement, returned unchanged by every later read) and the
//! quality flags of an observation. They are the record people review, so their shape is
//! fixed here, once, for the store and for the wire; `api::dto` re-exports them.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// A tool pose target: position plus pointing of the tool's z-axis (MER's azimuth and
/// elevation; rover frame, z down, so positive elevation points down).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct TargetPose {
    /// Tool point in the rover frame, metres.
    #[schema(min_items = 3, max_items = 3)]
    pub position_m: [f64; 3],
    /// Azimuth of the tool z-axis, radians.
    pub azimuth_rad: f64,
    /// Elevation of the tool z-axis, radians.
    pub elevation_rad: f64,
}

/// A target designated by its stereo pixels (triangulated with the named pair's current
/// version) plus pointing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PixelTarget {
    /// Stereo pair name.
    pub stereo_pair: String,
    /// Target pixel in the left image.
    #[schema(min_items = 2, max_items = 2)]
    pub left_pixel: [f64; 2],
    /// Target pixel in the right image.
    #[schema(min_items = 2, max_items = 2)]
    pub right_pixel: [f64; 2],
    /// Azimuth of the tool z-axis, radians.
    pub azimuth_rad: f64,
    /// Elevation of the tool z-axis, radians.
    pub elevation_rad: f64,
}

/// A quality flag.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(as = Flag)]
pub struct FlagDto {
    /// Stable code.
    pub code: String,
    /// A sentence with the numbers.
    pub message: String,
    /// True when the flag keeps the vector from being applied.
    pub rejects: bool,
}

/// What the fiducial detector reported of one detection (every field optional).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Detector {
    /// Share of the fiducial's pixels that were saturated, 0 to 1; above 0 the vector is
    /// rejected (`saturated`).
    #[serde(default)]
    pub saturation_fraction: Option<f64>,
    /// Michelson contrast of the fiducial against its surround, 0 to 1 (kept and shown).
    #[serde(default)]
    pub contrast: Option<f64>,
    /// The detector's own score, on its own scale (kept and shown).
    #[serde(default)]
    pub score: Option<f64>,
    /// The fiducial edge's width σ (blur and pixel footprint), pixels: its sharpness
    /// (kept and shown).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub edge_sigma_px: Option<f64>,
    /// What the detector's fit left, as an edge displacement, pixels (kept and shown).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit_residual_px: Option<f64>,
}

impl Detector {
    /// Check the values.
    ///
    /// # Errors
    /// A message naming the field for a value out of range or not finite.
    pub fn check(&self) -> Result<(), String> {
        for (name, v) in [
            ("detector.saturation_fraction", self.saturation_fraction),
            ("detector.contrast", self.contrast),
        ] {
            if let Some(x) = v
                && !(0.0..=1.0).contains(&x)
            {
                return Err(format!("{name} must be in [0, 1], got {x}"));
            }
        }
        if let Some(s) = self.score
            && !s.is_finite()
        {
            return Err("detector.score must be finite".into());
        }
        for (name, v) in [
            ("detector.edge_sigma_px", self.edge_sigma_px),
            ("detector.fit_residual_px", self.fit_residual_px),
        ] {
            if let Some(x) = v
                && !(x.is_finite() && (0.0..=100.0).contains(&x))
            {
                return Err(format!("{name} must be in [0, 100] px, got {x}"));
            }
        }
        Ok(())
    }
}

/// A full-pose correction: the rigid map from a pose as the cameras see it to the pose to
/// command, about the fiducial's seen origin `t_vis`:
/// `x ↦ t_vis + translation_m + rotation·(x − t_vis)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(as = PoseCorrection)]
#[serde(deny_unknown_fields)]
pub struct PoseCorrectionDto {
    /// `R_kin·R_visᵀ` in the rover frame, row-major.
    pub rotation: [[f64; 3]; 3],
    /// `t_kin − t_vis` (the vector of the fiducial's origin), metres.
    #[schema(min_items = 3, max_items = 3)]
    pub translation_m: [f64; 3],
    /// Azimuth and elevation of the fiducial's z-axis, kinematic minus seen, radians (the
    /// azimuth is ill-conditioned when the axis is near vertical; the rotation is what is
    /// applied).
    #[schema(min_items = 2, max_items = 2)]
    pub pointing_correction_rad: [f64; 2],
    /// The rotation's angle, radians.
    pub angle_rad: f64,
}

/// One corner of a full-pose observation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CornerResult {
    /// The corner in the left image, as sent.
    #[schema(min_items = 2, max_items = 2)]
    pub left_pixel: [f64; 2],
    /// The corner in the right image, as sent.
    #[schema(min_items = 2, max_items = 2)]
    pub right_pixel: [f64; 2],
    /// Where stereo puts the corner, metres.
    #[schema(min_items = 3, max_items = 3)]
    pub stereo_position_m: [f64; 3],
    /// Gap between its two rays, metres.
    pub ray_gap_m: f64,
    /// Distance from the fitted layout's corner to the triangulated one, metres.
    pub fit_residual_m: f64,
    /// Distance from the fitted corner's projection to the sent pixel, left and right,
    /// pixels.
    #[schema(min_items = 2, max_items = 2)]
    pub fit_reprojection_px: [f64; 2],
}

/// What the fit of a full-pose observation found (stored with the observation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PoseDetail {
    /// Each corner, in the layout's order.
    pub corners: Vec<CornerResult>,
    /// Root mean square of the corners' fit residuals, metres.
    pub fit_rms_residual_m: f64,
    /// The fiducial's rotation by kinematics, rover frame, row-major.
    pub kinematic_rotation: [[f64; 3]; 3],
    /// The fiducial's rotation as fitted to the corners, rover frame, row-major.
    pub stereo_rotation: [[f64; 3]; 3],
    /// The correction.
    pub pose_correction: PoseCorrectionDto,
}

/// One observation a cached correction averages.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CacheMember {
    /// Observation id.
    pub observation_id: i64,
    /// Its correction vector's id.
    pub correction_id: i64,
    /// Its sol.
    pub sol: i64,
}

/// What a cached correction averaged and how spread it was (stored with it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CachedDetail {
    /// The arm pose asked for, radians.
    pub joints_rad: Vec<f64>,
    /// Largest difference per joint a member had from `joints_rad`, radians.
    pub joint_tolerance_rad: f64,
    /// The observations averaged, by id.
    pub members: Vec<CacheMember>,
    /// The mean kinematic position, metres.
    #[schema(min_items = 3, max_items = 3)]
    pub kinematic_position_m: [f64; 3],
    /// Sample standard deviation of the seen positions about their mean, metres.
    pub spread_m: f64,
    /// The same of the seen rotations, radians (null for a position cache).
    pub spread_rad: Option<f64>,
    /// Standard error of the mean position, `spread_m / √count`, metres.
    pub standard_error_m: f64,
    /// The spread of the first n members, n = 2, 3, …, metres.
    pub running_spread_m: Vec<f64>,
    /// The plateau: the first count n (10 or more) whose spread stayed within 10 % of
    /// itself through 2n members. It depends on the first 2n members only, so more members
    /// do not move it (null until 2n members confirm one, or while the spread keeps
    /// changing).
    pub plateau_count: Option<usize>,
    /// Twice the plateau count: how many Ranger's rule would collect, at most the members
    /// there are (null without a plateau).
    pub recommended_count: Option<usize>,
    /// Why a fiducial with corners was averaged by position only (some members were
    /// point sightings), when it was.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
    /// The comment it was made with.
    pub comment: String,
}

/// Whether and how a plan corrected the pointing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Pointing {
    /// Whether the plan asked for a pointing correction.
    pub requested: bool,
    /// Whether it applied one.
    pub applied: bool,
    /// The full-pose vector it came from (null when none, or from a cached correction).
    pub correction_id: Option<i64>,
    /// The cached correction it came from (null when none, or from a vector).
    pub cached_correction_id: Option<i64>,
    /// Sol of the source (the cached correction's last).
    pub sol: Option<i64>,
    /// Distance from the target to the source's anchor, metres.
    pub distance_m: Option<f64>,
    /// The rotation applied to the designated pointing, rover frame, row-major.
    pub rotation: Option<[[f64; 3]; 3]>,
    /// Its angle, radians.
    pub angle_rad: Option<f64>,
    /// Commanded minus designated azimuth and elevation, radians.
    #[schema(min_items = 2, max_items = 2)]
    pub pointing_change_rad: [f64; 2],
}

/// One vector that contributed to a correction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Source {
    /// Correction id.
    pub correction_id: i64,
    /// Distance from the target, metres.
    pub distance_m: f64,
    /// Its sol.
    pub sol: i64,
    /// Weight in the blend.
    pub weight: f64,
    /// Angle between its gravity direction and the plan's `gravity_rover`, radians (null
    /// when either is unknown).
    #[serde(default)]
    pub gravity_angle_rad: Option<f64>,
}

/// The correction a plan applies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Correction {
    /// Added to the target position, metres.
    #[schema(min_items = 3, max_items = 3)]
    pub vector_m: [f64; 3],
    /// `nearest`, `idw`, `none`, `cached`, or `iteration` for a plan that follows a
    /// verification.
    pub policy: String,
    /// Reuse radius, metres.
    pub max_distance_m: Option<f64>,
    /// The vectors used, nearest first.
    pub sources: Vec<Source>,
    /// Distance to the nearest applicable vector, metres.
    pub nearest_distance_m: Option<f64>,
    /// The rover's gravity direction the plan was made for (null when not given).
    #[serde(default)]
    #[schema(min_items = 3, max_items = 3)]
    pub gravity_rover: Option<[f64; 3]>,
    /// The attitude filter applied, radians (null: none).
    #[serde(default)]
    pub max_gravity_angle_rad: Option<f64>,
    /// The cached correction applied (policy `cached`; its members are the sources).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cached_correction_id: Option<i64>,
    /// How the sources were weighed: `distance`, `inverse_covariance` (`idw` with
    /// `idw_weighting` `inverse_covariance`, when every source has a covariance) or
    /// `equal` (a cached correction's members); absent in older plans.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weighting: Option<String>,
}

/// A warning for reviewers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(as = Warning)]
pub struct WarningDto {
    /// Stable code.
    pub code: String,
    /// A sentence with the numbers.
    pub message: String,
}

/// A target given as pixels, with its triangulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct TriangulatedTarget {
    /// What was sent.
    pub pixels: PixelTarget,
    /// Stereo-pair version used.
    pub stereo_pair_version: i64,
    /// Ray gap, metres.
    pub ray_gap_m: f64,
}

impl PlanDoc {
    /// The distance the plan's reuse is judged at: `reuse_distance_m`, or for a plan
    /// stored before it existed the weighted mean of its sources' distances.
    pub fn reuse_distance(&self) -> Option<f64> {
        self.reuse_distance_m.or_else(|| {
            crate::epec::apply::weighted_distance_m(
                self.correction
                    .sources
                    .iter()
                    .map(|s| (s.weight, s.distance_m)),
            )
        })
    }
}

/// The immutable part of a placement (stored as it was computed).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(as = Plan)]
pub struct PlanDoc {
    /// The designated target.
    pub target: TargetPose,
    /// Present when the target was given as pixels.
    pub target_pixels: Option<TriangulatedTarget>,
    /// The target to command.
    pub corrected_target: TargetPose,
    /// The correction.
    pub correction: Correction,
    /// Joints for the corrected target, radians.
    pub joints_rad: Vec<f64>,
    /// Joints for the uncorrected target, radians.
    pub uncorrected_joints_rad: Vec<f64>,
    /// Corrected minus uncorrected, radians.
    pub joint_change_rad: Vec<f64>,
    /// Configuration branch.
    pub branch: String,
    /// IK position residual, metres.
    pub position_residual_m: f64,
    /// IK pointing residual, radians.
    pub pointing_residual_rad: f64,
    /// Predicted error of the reuse, metres (null without a locality model).
    pub predicted_error_m: Option<f64>,
    /// Its 95 % upper prediction bound, metres (null below 19 verifications).
    #[serde(default)]
    pub predicted_error_upper_m: Option<f64>,
    /// The verifications the locality model behind both was fitted to (null: none yet).
    #[serde(default)]
    pub locality_samples: Option<usize>,
    /// The distance both are judged at, metres: the source's distance, or for a blend the
    /// weighted mean of its sources' distances, at which its verification also enters the
    /// locality history (null: no correction; absent in older plans).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reuse_distance_m: Option<f64>,
    /// The locality model's floor, metres: the error its verifications show at distance
    /// 0, the noise of the two looks a verification compares (null: no model; absent in
    /// older plans).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub locality_floor_m: Option<f64>,
    /// Accuracy required, metres.
    pub tolerance_m: f64,
    /// Whether the plan corrected the pointing, and from which source (absent in plans
    /// made before full-pose corrections existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pointing: Option<Pointing>,
    /// Warnings.
    pub warnings: Vec<WarningDto>,
}

/// One estimated model parameter of an identification.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct IdentifiedParameter {
    /// Stable name: `joint1.theta_offset_rad`, `joint1.d_m`, `joint1.a_m`,
    /// `joint1.alpha_rad`, … `base.translation_m.x`, `base.rotation_rad.z`, `left.c_m.x`,
    /// `left.rotation_rad.x`, `left.hc_px`, `left.vc_px`, `left.hs_px`, `left.vs_px`, and
    /// the same for `right`.
    pub name: String,
    /// Estimated minus nominal, in `unit`.
    pub delta: f64,
    /// Standard error of `delta`, in `unit`.
    pub standard_error: f64,
    /// `m`, `rad` or `px`.
    pub unit: String,
    /// The prior's σ toward nominal, in `unit`.
    pub prior_sigma: f64,
    /// The diagnosis group it belongs to.
    pub group: String,
}

/// A sol the leave-one-sol-out check could not predict.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(as = FoldFailure)]
pub struct FoldFailureDto {
    /// The sol held out.
    pub sol: i64,
    /// Why its sightings could not be predicted from the others.
    pub reason: String,
}

/// A parameter's part in an unidentifiable combination.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Loading {
    /// Parameter name.
    pub name: String,
    /// Its component of the unit direction, in prior-σ units.
    pub loading: f64,
}

/// A combination of parameters the sightings cannot separate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(as = Combination)]
pub struct CombinationDto {
    /// Singular value of the data Jacobian along it, in prior-σ units (below 1: the data
    /// know less of it than the prior does).
    pub singular_value: f64,
    /// The parameters involved (|loading| ≥ 0.2), largest first.
    pub parameters: Vec<Loading>,
}

/// One group's share of the fitted correction field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(as = Share)]
pub struct ShareDto {
    /// `joint1_offset` … `joint5_offset`, `link_lengths`, `base`, `camera_pose`,
    /// `ranging_intrinsics`.
    pub group: String,
    /// The group in words.
    pub description: String,
    /// Share of the fitted field (shares add to 1; negative opposes the rest).
    pub share: f64,
    /// Its standard deviation over posterior draws within what the data determine.
    pub share_sd: f64,
    /// Groups it shares an unidentifiable combination with.
    pub confounded_with: Vec<String>,
}

/// The field-shape diagnosis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Diagnosis {
    /// In words, for an operator.
    pub summary: String,
    /// Shares by group, largest first.
    pub shares: Vec<ShareDto>,
}

/// What an identification found (stored as it was computed).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct IdentificationResult {
    /// Every parameter fitted.
    pub parameters: Vec<IdentifiedParameter>,
    /// Combinations the data cannot separate, weakest first.
    pub unidentifiable: Vec<CombinationDto>,
    /// RMS of the correction vectors at the nominal models, metres.
    pub residual_rms_before_m: f64,
    /// RMS of the disagreement at the estimate, metres.
    pub residual_rms_after_m: f64,
    /// Leave-one-sol-out RMS disagreement, metres, over the sightings of the sols that
    /// could be predicted (null with one sol, or when none could).
    pub cross_validated_rms_m: Option<f64>,
    /// The sols the leave-one-sol-out check could not predict, each with its reason
    /// (empty for identifications stored before it was reported).
    #[serde(default)]
    pub cross_validation_failures: Vec<FoldFailureDto>,
    /// Whitened χ² per degree of freedom at the estimate (3N residuals less the
    /// effective number of parameters the data determine, p_eff = Σ s²/(1 + s²)).
    pub chi2_per_dof: f64,
    /// Fraction of the field's Σ|c|² the fit removes.
    pub explained_fraction: f64,
    /// The field-shape diagnosis.
    pub diagnosis: Diagnosis,
    /// Sightings used.
    pub sightings: usize,
    /// Distinct sols among them.
    pub sols: usize,
    /// Levenberg–Marquardt iterations.
    pub iterations: usize,
    /// The adjusted arm model as an epec-arm-model/1 document (scopes arm and both).
    #[schema(value_type = Option<Object>)]
    pub proposed_arm_model: Option<serde_json::Value>,
    /// The adjusted cameras as JPL model texts (scopes camera and both).
    pub proposed_cameras: Option<ProposedCameras>,
}

/// Adjusted cameras, as JPL model files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ProposedCameras {
    /// Left eye.
    pub left: String,
    /// Right eye.
    pub right: String,
}
