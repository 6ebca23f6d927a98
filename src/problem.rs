//! One description of every failure, shared by the CLI (exit codes, JSON on stderr) and
//! the HTTP API (RFC 9457 problem+json).
//!
//! A [`Problem`] carries a [`Category`] (which decides the exit code or HTTP status), a
//! stable slug for the `type` URI, a title, a detail sentence, and extra members with what
//! was measured (`residual_m`, `line`, …). Domain errors convert into it with `From`, so
//! the mapping lives in exactly one place.

use serde_json::{Map, Value, json};

use crate::epec::observation::ObservationError;
use crate::formats::mer_label::LabelError;
use crate::geometry::camera::CameraError;
use crate::geometry::camera_file::ModelFileError;
use crate::geometry::kinematics::{IkError, KinematicsError};
use crate::geometry::registration::RegistrationError;
use crate::geometry::se3::Se3Error;
use crate::geometry::stereo::StereoError;
use crate::models::ArmModelError;

/// What kind of failure, independent of transport.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Category {
    /// The input is malformed or out of range (CLI exit 2, HTTP 422 or 400).
    InvalidInput,
    /// The input is well formed but the computation cannot succeed (CLI exit 3, HTTP 422).
    Impossible,
    /// A named thing does not exist (HTTP 404).
    NotFound,
    /// The request conflicts with the current state (HTTP 409).
    Conflict,
    /// The request body is too large (HTTP 413).
    TooLarge,
    /// No valid credentials (HTTP 401).
    Unauthenticated,
    /// The credentials do not permit this (HTTP 403): a missing role, another actor
    /// named, the two-person rule.
    Forbidden,
    /// Too many requests from one token (HTTP 429).
    RateLimited,
    /// A fault of ours (CLI exit 1, HTTP 500).
    Internal,
}

/// A transport-independent problem description.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// Category deciding the exit code or status.
    pub category: Category,
    /// Stable identifier, the last part of the `type` URI.
    pub slug: &'static str,
    /// Short summary that does not change between occurrences.
    pub title: &'static str,
    /// This occurrence, in a sentence.
    pub detail: String,
    /// Extra members (measured values).
    pub extra: Map<String, Value>,
}

/// Base of every problem `type` URI.
pub const TYPE_BASE: &str = "urn:epec:problem:";

impl Problem {
    /// A problem with no extra members.
    pub fn new(
        category: Category,
        slug: &'static str,
        title: &'static str,
        detail: impl Into<String>,
    ) -> Self {
        Problem {
            category,
            slug,
            title,
            detail: detail.into(),
            extra: Map::new(),
        }
    }

    /// Invalid input with a detail.
    pub fn invalid(detail: impl Into<String>) -> Self {
        Problem::new(
            Category::InvalidInput,
            "invalid-input",
            "Invalid input",
            detail,
        )
    }

    /// Add an extra member. Non-finite numbers become `null` (JSON has no NaN).
    pub fn with(mut self, key: &str, value: Value) -> Self {
        self.extra.insert(key.to_string(), value);
        self
    }

    /// Prefix the detail with where the problem was found (e.g. `observations[3]`) and
    /// record it as `location`.
    pub fn at(mut self, location: &str) -> Self {
        self.detail = format!("{location}: {}", self.detail);
        self.extra.insert("location".into(), json!(location));
        self
    }

    /// The `type` URI.
    pub fn type_uri(&self) -> String {
        format!("{TYPE_BASE}{}", self.slug)
    }

    /// The problem as a JSON object with `type`, `title`, `detail` and the extras (the
    /// HTTP layer adds `status`).
    pub fn to_json(&self) -> Value {
        let mut obj = Map::new();
        obj.insert("type".into(), json!(self.type_uri()));
        obj.insert("title".into(), json!(self.title));
        obj.insert("detail".into(), json!(self.detail));
        for (k, v) in &self.extra {
            obj.insert(k.clone(), v.clone());
        }
        Value::Object(obj)
    }
}

/// Check that every number of a computed `quantity` is finite before it is answered or
/// stored: inputs near the edge of f64's range can overflow in the middle of a
/// computation, and JSON would carry the result as `null`.
///
/// # Errors
/// An impossible-computation problem (`non-finite-result`) naming the quantity.
pub fn finite_result(values: impl IntoIterator<Item = f64>, quantity: &str) -> Result<(), Problem> {
    if values.into_iter().all(f64::is_finite) {
        Ok(())
    } else {
        Err(Problem::new(
            Category::Impossible,
            "non-finite-result",
            "Computed value is not finite",
            format!("the computed {quantity} is not finite (it overflowed): check the magnitudes of the inputs"),
        )
        .with("quantity", json!(quantity)))
    }
}

/// A finite number as JSON, or `null`.
pub fn num(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

impl From<CameraError> for Problem {
    fn from(e: CameraError) -> Self {
        let detail = e.to_string();
        match e {
            CameraError::BehindCamera { range_m } => Problem::new(
                Category::Impossible,
                "behind-camera",
                "Point is behind the camera",
                detail,
            )
            .with("range_m", num(range_m)),
            CameraError::ThetaOutOfBounds {
                theta_rad,
                linearity,
            } => Problem::new(
                Category::Impossible,
                "angle-out-of-bounds",
                "Ray angle out of the model's bounds",
                detail,
            )
            .with("theta_rad", num(theta_rad))
            .with("linearity", num(linearity)),
            CameraError::NoConvergence {
                iterations,
                last_step,
                ..
            } => Problem::new(
                Category::Impossible,
                "no-convergence",
                "Iterative solve did not converge",
                detail,
            )
            .with("iterations", json!(iterations))
            .with("last_step", num(last_step)),
            CameraError::Degenerate(_) => Problem::new(
                Category::InvalidInput,
                "degenerate-camera-model",
                "Degenerate camera model",
                detail,
            ),
            CameraError::NonFinite(_) => Problem::new(
                Category::InvalidInput,
                "non-finite",
                "Non-finite number",
                detail,
            ),
        }
    }
}

impl From<StereoError> for Problem {
    fn from(e: StereoError) -> Self {
        let detail = e.to_string();
        match e {
            StereoError::NearlyParallel {
                convergence_angle_rad,
                min_convergence_rad,
            } => Problem::new(
                Category::Impossible,
                "parallel-rays",
                "Stereo rays are nearly parallel",
                detail,
            )
            .with("convergence_angle_rad", num(convergence_angle_rad))
            .with("min_convergence_rad", num(min_convergence_rad)),
            StereoError::BehindCamera { eye, range_m } => Problem::new(
                Category::Impossible,
                "behind-camera",
                "Point is behind the camera",
                detail,
            )
            .with("eye", json!(eye))
            .with("range_m", num(range_m)),
            StereoError::Camera { eye, source } => {
                let mut p = Problem::from(source);
                p.detail = detail;
                p.with("eye", json!(eye))
            }
            StereoError::InvalidSetting(_) => Problem::invalid(detail),
        }
    }
}

impl From<Se3Error> for Problem {
    fn from(e: Se3Error) -> Self {
        let detail = e.to_string();
        match e {
            Se3Error::NoConvergence {
                iterations,
                last_step,
                tolerance,
                ..
            } => Problem::new(
                Category::Impossible,
                "no-convergence",
                "Iterative solve did not converge",
                detail,
            )
            .with("iterations", json!(iterations))
            .with("last_step", num(last_step))
            .with("tolerance", num(tolerance)),
            Se3Error::NotARotation(_) => Problem::new(
                Category::InvalidInput,
                "not-a-rotation",
                "Matrix is not a rotation",
                detail,
            ),
            Se3Error::Empty | Se3Error::InvalidSetting(_) => Problem::invalid(detail),
        }
    }
}

impl From<RegistrationError> for Problem {
    fn from(e: RegistrationError) -> Self {
        Problem::invalid(e.to_string())
    }
}

impl From<KinematicsError> for Problem {
    fn from(e: KinematicsError) -> Self {
        let detail = e.to_string();
        match e {
            KinematicsError::UnknownTool(name) => Problem::new(
                Category::InvalidInput,
                "unknown-tool",
                "Unknown tool or fiducial",
                detail,
            )
            .with("tool", json!(name)),
            KinematicsError::OutsideLimits {
                joint,
                value_rad,
                min_rad,
                max_rad,
                ..
            } => Problem::new(
                Category::InvalidInput,
                "outside-joint-limits",
                "Joint angle outside its limits",
                detail,
            )
            .with("joint", json!(joint))
            .with("value_rad", num(value_rad))
            .with("limits_rad", json!([num(min_rad), num(max_rad)])),
            _ => Problem::invalid(detail),
        }
    }
}

impl From<IkError> for Problem {
    fn from(e: IkError) -> Self {
        let detail = e.to_string();
        match e {
            IkError::Kinematics(k) => Problem::from(k),
            IkError::NotFiveJoints(_) => Problem::invalid(detail),
            IkError::Unreachable {
                position_residual_m,
                pointing_residual_rad,
                best_joints_rad,
            } => Problem::new(
                Category::Impossible,
                "ik-unreachable",
                "Target is out of the arm's reach",
                detail,
            )
            .with("position_residual_m", num(position_residual_m))
            .with("pointing_residual_rad", num(pointing_residual_rad))
            .with(
                "best_joints_rad",
                Value::Array(best_joints_rad.into_iter().map(num).collect()),
            ),
            IkError::OutsideLimits { count, first } => Problem::new(
                Category::Impossible,
                "ik-outside-limits",
                "Every IK solution violates a joint limit",
                detail,
            )
            .with("solutions_rejected", json!(count))
            .with("first_violation", json!(first.to_string())),
            IkError::BranchUnavailable {
                seed_branch,
                available,
            } => Problem::new(
                Category::Impossible,
                "ik-branch-unavailable",
                "No IK solution in the seed's configuration branch",
                detail,
            )
            .with("seed_branch", json!(seed_branch))
            .with("available_branches", json!(available)),
        }
    }
}

impl From<ModelFileError> for Problem {
    fn from(e: ModelFileError) -> Self {
        Problem::new(
            Category::InvalidInput,
            "malformed-camera-model",
            "Malformed camera-model file",
            e.to_string(),
        )
        .with("line", json!(e.line))
    }
}

impl From<ArmModelError> for Problem {
    fn from(e: ArmModelError) -> Self {
        Problem::new(
            Category::InvalidInput,
            "invalid-arm-model",
            "Invalid arm model",
            e.to_string(),
        )
    }
}

/// Parse `"x,y,z"` into exactly `n` finite numbers.
///
/// # Errors
/// An invalid-input problem naming `what`.
pub fn parse_list(text: &str, n: usize, what: &str) -> Result<Vec<f64>, Problem> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != n {
        return Err(Problem::invalid(format!(
            "{what} needs {n} comma-separated numbers, got {} in {text:?}",
            parts.len()
        )));
    }
    parts
        .iter()
        .map(|p| {
            let x: f64 = p
                .parse()
                .map_err(|_| Problem::invalid(format!("{what}: {p:?} is not a number")))?;
            if x.is_finite() {
                Ok(x)
            } else {
                Err(Problem::invalid(format!("{what}: {p} is not finite")))
            }
        })
        .collect()
}

impl From<ObservationError> for Problem {
    fn from(e: ObservationError) -> Self {
        match e {
            ObservationError::Kinematics(k) => Problem::from(k),
            ObservationError::Stereo(s) => Problem::from(s),
            ObservationError::InvalidSetting(_) => Problem::invalid(e.to_string()),
        }
    }
}

impl From<crate::epec::pose::PoseObservationError> for Problem {
    fn from(e: crate::epec::pose::PoseObservationError) -> Self {
        use crate::epec::pose::PoseObservationError as E;
        let detail = e.to_string();
        match e {
            E::Observation(o) => Problem::from(o),
            E::Corner { corner, source } => Problem::from(source).at(&format!("corners[{corner}]")),
            E::NoLayout(_) | E::CornerCount { .. } | E::Fit(_) => {
                Problem::invalid(detail).with("field", json!("corners"))
            }
            E::NotInView | E::NoConvergence { .. } | E::Undetermined => Problem::new(
                Category::Impossible,
                "pose-fit-failed",
                "The fiducial's pose cannot be fitted",
                detail,
            ),
        }
    }
}

impl From<crate::epec::cache::CacheError> for Problem {
    fn from(e: crate::epec::cache::CacheError) -> Self {
        use crate::epec::cache::CacheError as E;
        match e {
            E::Mean(m) => Problem::from(m),
            E::TooFew(_) | E::LengthMismatch { .. } => Problem::new(
                Category::InvalidInput,
                "too-few-observations",
                "Too few observations to cache",
                e.to_string(),
            ),
        }
    }
}

impl From<LabelError> for Problem {
    fn from(e: LabelError) -> Self {
        let key = match &e {
            LabelError::Key { key, .. } => Some(key.clone()),
            LabelError::Camera { .. } => Some("GEOMETRIC_CAMERA_MODEL".to_string()),
            LabelError::Syntax(_) => None,
        };
        Problem::new(
            Category::InvalidInput,
            "malformed-label",
            "Malformed PDS label",
            e.to_string(),
        )
        .with("line", json!(e.line()))
        .with("key", json!(key))
    }
}

impl From<crate::formats::CameraTextError> for Problem {
    fn from(e: crate::formats::CameraTextError) -> Self {
        match e {
            crate::formats::CameraTextError::File(e) => e.into(),
            crate::formats::CameraTextError::Label(e) => e.into(),
        }
    }
}
