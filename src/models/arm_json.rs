//! The JSON schema of an arm model (`epec-arm-model/1`).
//!
//! ```json
//! {
//!   "schema": "epec-arm-model/1",
//!   "name": "Opportunity (MER-B) Instrument Deployment Device",
//!   "source": "where the numbers come from",
//!   "joints": [
//!     {"name": "azimuth", "a_m": 0.062443, "d_m": 0.048494, "alpha_rad": 1.5707963267948966,
//!      "theta_offset_rad": 0.0, "limits_rad": [-1.6, 1.6]}
//!   ],
//!   "rover_from_base": {"translation_m": [0.56245, -0.1599, -0.18654],
//!                       "rotation": [[1,0,0],[0,1,0],[0,0,1]]},
//!   "tools": [
//!     {"name": "mi", "kind": "instrument", "on_turret": {"length_m": 0.1306, "angle_rad": 0.0}},
//!     {"name": "fid", "kind": "fiducial",
//!      "turret_from_tool": {"translation_m": [0.0, 0.02, 0.05], "rotation": [[1,0,0],[0,1,0],[0,0,1]]}},
//!     {"name": "tag", "kind": "fiducial", "corners": {"square_side_m": 0.04},
//!      "turret_from_tool": {"translation_m": [0.0, -0.02, 0.05], "rotation": [[1,0,0],[0,1,0],[0,0,1]]}}
//!   ]
//! }
//! ```
//!
//! * `joints`: standard DH per joint (metres, radians); `theta_offset_rad` defaults to 0;
//!   `limits_rad` is optional (`[min, max]` on q) or `null`; `encoder_sigma_rad` (default
//!   0.001, at most 0.1) is the σ of the joint's angle reading, for vector covariances.
//! * `rover_from_base`: the arm base frame in the rover frame; `rotation` is row-major and
//!   must be orthonormal to about 1e-6 (it is re-orthonormalized).
//! * `tools`: each either `on_turret` (MER convention: at `(L·sin θ, 0, L·cos θ)` in the
//!   turret frame, rotated about the turret y-axis by θ) or a general `turret_from_tool`
//!   pose. `kind` is `instrument` (default) or `fiducial`; any tool frame can serve as the
//!   fiducial of an observation.
//! * `corners` (fiducials only, optional): the corner layout a full-pose observation fits,
//!   either `{"square_side_m": s}` — a square tag in the fiducial's x–y plane centred on its
//!   origin, corners in the order (−s/2, −s/2, 0), (s/2, −s/2, 0), (s/2, s/2, 0),
//!   (−s/2, s/2, 0) — or `{"points_m": [[x, y, z], ...]}`, 3 to 64 points in the fiducial
//!   frame, not all on one line. Observations give the corners' pixels in this order.
//! * `appearance` (fiducials only, optional): what the detector looks for. Either
//!   `{"kind": "ring", "inner_radius_m": r1, "outer_radius_m": r2, "polarity": "bright"}`
//!   (`"dark"`), an annulus in the fiducial's x–y plane centred on its origin with
//!   `0 ≤ r1 < r2 ≤ 0.5` m (`r1` 0 is a disc), or `{"kind": "apriltag", "family":
//!   "tag36h11", "id": n}`, which needs `corners.square_side_m` (the black border's outer
//!   edge), its corners reported in the layout's order with x to the right and y up when
//!   the tag is seen from the front (z toward the viewer).

use nalgebra::{IsometryMatrix3, Matrix3, Translation3, Vector3};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::geometry::kinematics::{
    Appearance, ArmModel, DhJoint, KinematicsError, Polarity, TagFamily, ToolFrame, ToolKind,
    turret_tool,
};
use crate::geometry::se3::rotation_from_matrix;

/// The schema tag written in every arm-model document.
pub const ARM_SCHEMA: &str = "epec-arm-model/1";

/// An arm model that could not be read.
#[derive(Debug, Error)]
pub enum ArmModelError {
    /// Not valid JSON, or not of the schema's shape.
    #[error("arm model is not valid JSON of the epec-arm-model/1 schema: {0}")]
    Json(#[from] serde_json::Error),
    /// The schema tag is unknown.
    #[error("unknown arm-model schema {0:?}; expected \"epec-arm-model/1\"")]
    Schema(String),
    /// A value is invalid.
    #[error("{0}")]
    Invalid(String),
    /// The model failed validation.
    #[error(transparent)]
    Model(#[from] KinematicsError),
}

/// A rigid transform on the wire: translation (m) and a row-major rotation matrix.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseDoc {
    /// Translation, metres.
    pub translation_m: [f64; 3],
    /// Row-major rotation matrix.
    pub rotation: [[f64; 3]; 3],
}

impl PoseDoc {
    /// Convert to a transform, re-orthonormalizing the rotation.
    ///
    /// # Errors
    /// A message for non-finite values or a matrix that is not a rotation.
    pub fn to_isometry(&self, what: &str) -> Result<IsometryMatrix3<f64>, String> {
        let t = Vector3::from(self.translation_m);
        if !t.iter().all(|x| x.is_finite()) {
            return Err(format!("{what}.translation_m must be finite"));
        }
        let m = Matrix3::from_fn(|i, j| self.rotation[i][j]);
        let r = rotation_from_matrix(&m).map_err(|e| format!("{what}.rotation: {e}"))?;
        Ok(IsometryMatrix3::from_parts(Translation3::from(t), r))
    }

    /// The wire form of a transform.
    pub fn from_isometry(t: &IsometryMatrix3<f64>) -> Self {
        let m = t.rotation.matrix();
        PoseDoc {
            translation_m: t.translation.vector.into(),
            rotation: [0, 1, 2].map(|i| [m[(i, 0)], m[(i, 1)], m[(i, 2)]]),
        }
    }
}

/// One joint on the wire.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointDoc {
    /// Joint name.
    pub name: String,
    /// DH a, metres.
    pub a_m: f64,
    /// DH d, metres.
    pub d_m: f64,
    /// DH α, radians.
    pub alpha_rad: f64,
    /// θ offset, radians.
    #[serde(default)]
    pub theta_offset_rad: f64,
    /// Optional `[min, max]` on q, radians.
    #[serde(default)]
    pub limits_rad: Option<[f64; 2]>,
    /// σ of the joint's angle reading, radians (default 0.001).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub encoder_sigma_rad: Option<f64>,
}

/// MER's turret-tool convention.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OnTurretDoc {
    /// Distance from the turret origin, metres.
    pub length_m: f64,
    /// Rotation about the turret y-axis, radians.
    pub angle_rad: f64,
}

/// One tool frame on the wire.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ToolDoc {
    /// Tool name, unique within the arm.
    pub name: String,
    /// `instrument` (default) or `fiducial`.
    #[serde(default = "default_kind")]
    pub kind: String,
    /// MER-style placement.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub on_turret: Option<OnTurretDoc>,
    /// General placement.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turret_from_tool: Option<PoseDoc>,
    /// A fiducial's corner layout, for full-pose observations.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub corners: Option<CornersDoc>,
    /// What a fiducial looks like, for the detector.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub appearance: Option<AppearanceDoc>,
}

/// A fiducial's appearance on the wire, by `kind`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", deny_unknown_fields)]
pub enum AppearanceDoc {
    /// `{"kind": "ring", "inner_radius_m": r1, "outer_radius_m": r2, "polarity": "bright"}`.
    #[serde(rename = "ring")]
    Ring {
        /// Inner radius, metres.
        inner_radius_m: f64,
        /// Outer radius, metres.
        outer_radius_m: f64,
        /// `bright` or `dark`.
        polarity: String,
    },
    /// `{"kind": "apriltag", "family": "tag36h11", "id": n}`.
    #[serde(rename = "apriltag")]
    AprilTag {
        /// Only `tag36h11`.
        family: String,
        /// The tag's id.
        id: u32,
    },
}

impl AppearanceDoc {
    /// The appearance, with the polarity and family names checked (the sizes are checked
    /// by the arm model).
    ///
    /// # Errors
    /// A message naming the tool and the value.
    pub fn to_appearance(&self, tool: &str) -> Result<Appearance, String> {
        match self {
            AppearanceDoc::Ring {
                inner_radius_m,
                outer_radius_m,
                polarity,
            } => Ok(Appearance::Ring {
                inner_radius_m: *inner_radius_m,
                outer_radius_m: *outer_radius_m,
                polarity: match polarity.as_str() {
                    "bright" => Polarity::Bright,
                    "dark" => Polarity::Dark,
                    other => {
                        return Err(format!(
                            "tool {tool:?}: appearance.polarity must be \"bright\" or \"dark\", got {other:?}"
                        ));
                    }
                },
            }),
            AppearanceDoc::AprilTag { family, id } => Ok(Appearance::AprilTag {
                family: match family.as_str() {
                    "tag36h11" => TagFamily::Tag36h11,
                    other => {
                        return Err(format!(
                            "tool {tool:?}: appearance.family must be \"tag36h11\", got {other:?}"
                        ));
                    }
                },
                id: *id,
            }),
        }
    }
}

/// A fiducial's corner layout on the wire: exactly one of the two fields.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CornersDoc {
    /// A square tag of this side, metres, in the fiducial's x–y plane, centred.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub square_side_m: Option<f64>,
    /// Any points in the fiducial frame, metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points_m: Option<Vec<[f64; 3]>>,
}

/// Largest square tag side accepted, metres: a tag sits on an arm's turret, so a metre is
/// already far beyond any real one; larger is a unit error (millimetres sent as metres).
pub const MAX_SQUARE_SIDE_M: f64 = 1.0;

/// The corners of a square tag of side `side_m`, in the documented order.
pub fn square_corners(side_m: f64) -> Vec<Vector3<f64>> {
    let h = side_m / 2.0;
    vec![
        Vector3::new(-h, -h, 0.0),
        Vector3::new(h, -h, 0.0),
        Vector3::new(h, h, 0.0),
        Vector3::new(-h, h, 0.0),
    ]
}

impl CornersDoc {
    /// The layout's points.
    ///
    /// # Errors
    /// A message for both or neither field, or a side that is not positive, finite and at
    /// most [`MAX_SQUARE_SIDE_M`] (the points themselves are checked by the arm model).
    pub fn points(&self, tool: &str) -> Result<Vec<Vector3<f64>>, String> {
        match (self.square_side_m, &self.points_m) {
            (Some(s), None) => {
                if !(s.is_finite() && s > 0.0 && s <= MAX_SQUARE_SIDE_M) {
                    return Err(format!(
                        "tool {tool:?}: corners.square_side_m must be in (0, {MAX_SQUARE_SIDE_M}] m, got {s}"
                    ));
                }
                Ok(square_corners(s))
            }
            (None, Some(p)) => Ok(p.iter().map(|x| Vector3::from(*x)).collect()),
            _ => Err(format!(
                "tool {tool:?}: corners needs exactly one of square_side_m and points_m"
            )),
        }
    }
}

fn default_kind() -> String {
    "instrument".into()
}

/// A whole arm-model document.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmModelDoc {
    /// Must be `epec-arm-model/1`.
    pub schema: String,
    /// Human-readable name.
    #[serde(default)]
    pub name: String,
    /// Provenance of the numbers.
    #[serde(default)]
    pub source: String,
    /// The joints, base first.
    pub joints: Vec<JointDoc>,
    /// The base frame in the rover frame.
    pub rover_from_base: PoseDoc,
    /// The tool frames.
    pub tools: Vec<ToolDoc>,
    /// How far from its kinematic position the arm may put a fiducial before any
    /// correction, metres (0 to 0.2): the image detector's search window when a request
    /// gives none (25 mm when neither does).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a_priori_error_m: Option<f64>,
}

impl ArmModelDoc {
    /// Validate and convert to an [`ArmModel`].
    ///
    /// # Errors
    /// [`ArmModelError`] for an unknown schema, a bad transform, a tool with neither or
    /// both placements, an unknown tool kind, or a model that fails validation.
    pub fn to_model(&self) -> Result<ArmModel, ArmModelError> {
        if self.schema != ARM_SCHEMA {
            return Err(ArmModelError::Schema(self.schema.clone()));
        }
        let joints = self
            .joints
            .iter()
            .map(|j| DhJoint {
                name: j.name.clone(),
                a_m: j.a_m,
                d_m: j.d_m,
                alpha_rad: j.alpha_rad,
                theta_offset_rad: j.theta_offset_rad,
                limits_rad: j.limits_rad,
                encoder_sigma_rad: j
                    .encoder_sigma_rad
                    .unwrap_or(crate::geometry::kinematics::DEFAULT_ENCODER_SIGMA_RAD),
            })
            .collect();
        let base = self
            .rover_from_base
            .to_isometry("rover_from_base")
            .map_err(ArmModelError::Invalid)?;
        let mut tools = Vec::with_capacity(self.tools.len());
        for t in &self.tools {
            let kind = match t.kind.as_str() {
                "instrument" => ToolKind::Instrument,
                "fiducial" => ToolKind::Fiducial,
                other => {
                    return Err(ArmModelError::Invalid(format!(
                        "tool {:?}: kind must be \"instrument\" or \"fiducial\", got {other:?}",
                        t.name
                    )));
                }
            };
            let pose = match (&t.on_turret, &t.turret_from_tool) {
                (Some(o), None) => {
                    if !(o.length_m.is_finite() && o.angle_rad.is_finite()) {
                        return Err(ArmModelError::Invalid(format!(
                            "tool {:?}: on_turret values must be finite",
                            t.name
                        )));
                    }
                    turret_tool(o.length_m, o.angle_rad)
                }
                (None, Some(p)) => p
                    .to_isometry(&format!("tool {:?} turret_from_tool", t.name))
                    .map_err(ArmModelError::Invalid)?,
                _ => {
                    return Err(ArmModelError::Invalid(format!(
                        "tool {:?}: give exactly one of on_turret and turret_from_tool",
                        t.name
                    )));
                }
            };
            let corners_m = match &t.corners {
                None => Vec::new(),
                Some(c) => c.points(&t.name).map_err(ArmModelError::Invalid)?,
            };
            tools.push(ToolFrame {
                name: t.name.clone(),
                kind,
                turret_from_tool: pose,
                corners_m,
                appearance: match &t.appearance {
                    None => None,
                    Some(a) => Some(a.to_appearance(&t.name).map_err(ArmModelError::Invalid)?),
                },
            });
        }
        Ok(ArmModel::new(joints, base, tools)?.with_a_priori_error_m(self.a_priori_error_m)?)
    }
}

/// Parse and validate an arm-model document.
///
/// # Errors
/// As [`ArmModelDoc::to_model`], plus JSON errors.
pub fn parse_arm_model(text: &str) -> Result<(ArmModelDoc, ArmModel), ArmModelError> {
    let doc: ArmModelDoc = serde_json::from_str(text)?;
    let model = doc.to_model()?;
    Ok((doc, model))
}
