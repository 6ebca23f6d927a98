//! Validated inputs of the use cases.
//!
//! Entry points build these once from their wire or command-line form (`api::convert`,
//! the CLI); a value of these types cannot hold a non-finite number, a sol out of range or
//! a vector of the wrong length, so the use cases never check them again. What can only be
//! checked against a rover's models (the joint count of its arm, a pixel inside a named
//! camera's image, a known tool) is checked by the use case that resolves those models.

use std::sync::Arc;

use nalgebra::Vector2;

use super::auth::{Principal, Role, Roles};
use super::records::PixelTarget;
use crate::epec::apply::Policy;
use crate::geometry::kinematics::IkTarget;
use crate::problem::{Category, Problem};
use crate::store::AuditContext;

/// Largest sol accepted (MER's missions lasted about 2,200 and 5,100 sols).
pub const MAX_SOL: i64 = 1_000_000;

/// A sol number in `0..=MAX_SOL`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct Sol(i64);

impl Sol {
    /// Check a sol.
    ///
    /// # Errors
    /// Invalid input outside `0..=MAX_SOL`.
    pub fn new(s: i64) -> Result<Sol, Problem> {
        if (0..=MAX_SOL).contains(&s) {
            Ok(Sol(s))
        } else {
            Err(Problem::invalid(format!(
                "sol must be between 0 and {MAX_SOL}, got {s}"
            )))
        }
    }

    /// The number.
    pub fn get(self) -> i64 {
        self.0
    }
}

/// A finite number.
///
/// # Errors
/// Invalid input naming `name`.
pub fn finite(x: f64, name: &str) -> Result<f64, Problem> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(Problem::invalid(format!("{name} must be finite, got {x}")))
    }
}

/// [`finite`], the name made only when `x` is not finite: for a path every request
/// takes (each placement checks five numbers).
///
/// # Errors
/// As [`finite`].
pub fn finite_or(x: f64, name: impl FnOnce() -> String) -> Result<f64, Problem> {
    if x.is_finite() {
        Ok(x)
    } else {
        finite(x, &name())
    }
}

/// A pixel with finite coordinates, as sent and as a vector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pixel([f64; 2]);

impl Pixel {
    /// Check a pixel.
    ///
    /// # Errors
    /// Invalid input naming the coordinate.
    pub fn new(v: &[f64; 2], name: &str) -> Result<Pixel, Problem> {
        for (i, x) in v.iter().enumerate() {
            finite(*x, &format!("{name}[{i}]"))?;
        }
        Ok(Pixel(*v))
    }

    /// As sent.
    pub fn raw(&self) -> [f64; 2] {
        self.0
    }

    /// As a vector.
    pub fn vector(&self) -> Vector2<f64> {
        Vector2::from(self.0)
    }
}

/// What the images show of a fiducial.
#[derive(Debug, Clone, PartialEq)]
pub enum Sighting {
    /// One pixel in each image: a point fiducial (or the origin of any fiducial).
    Point {
        /// The fiducial in the left image.
        left: Pixel,
        /// The fiducial in the right image.
        right: Pixel,
    },
    /// Each corner's pixels `[left, right]`, in the order of the fiducial's corner layout.
    Corners(Vec<[Pixel; 2]>),
}

impl Sighting {
    /// Check what an observation request sent: `left_pixel` and `right_pixel`, or
    /// `corners` (1 to [`crate::geometry::kinematics::MAX_CORNERS`] pairs), not both.
    ///
    /// # Errors
    /// Invalid input naming the field.
    pub fn new(
        left: Option<&[f64; 2]>,
        right: Option<&[f64; 2]>,
        corners: Option<&[([f64; 2], [f64; 2])]>,
    ) -> Result<Sighting, Problem> {
        use crate::geometry::kinematics::MAX_CORNERS;
        match (left, right, corners) {
            (Some(l), Some(r), None) => Ok(Sighting::Point {
                left: Pixel::new(l, "left_pixel")?,
                right: Pixel::new(r, "right_pixel")?,
            }),
            (None, None, Some(c)) => {
                if c.is_empty() || c.len() > MAX_CORNERS {
                    return Err(Problem::invalid(format!(
                        "corners holds 1 to {MAX_CORNERS} corners, got {}",
                        c.len()
                    ))
                    .with("field", serde_json::json!("corners")));
                }
                c.iter()
                    .enumerate()
                    .map(|(i, (l, r))| {
                        Ok([
                            Pixel::new(l, &format!("corners[{i}].left_pixel"))?,
                            Pixel::new(r, &format!("corners[{i}].right_pixel"))?,
                        ])
                    })
                    .collect::<Result<Vec<_>, Problem>>()
                    .map(Sighting::Corners)
            }
            _ => Err(Problem::invalid(
                "give either left_pixel and right_pixel (a point fiducial) or corners (a fiducial with a corner layout), not both"
                    .to_string(),
            )
            .with("field", serde_json::json!("corners"))),
        }
    }

    /// The pixels stored in an observation's left/right columns: the fiducial's, or the
    /// corners' mean.
    pub fn summary_pixels(&self) -> ([f64; 2], [f64; 2]) {
        match self {
            Sighting::Point { left, right } => (left.raw(), right.raw()),
            Sighting::Corners(c) => {
                let n = c.len() as f64;
                let mean = |eye: usize| {
                    let (x, y) = c.iter().fold((0.0, 0.0), |(x, y), p| {
                        (x + p[eye].raw()[0], y + p[eye].raw()[1])
                    });
                    [x / n, y / n]
                };
                (mean(0), mean(1))
            }
        }
    }
}

/// Finite joint angles, radians (the count is checked against the arm that uses them).
#[derive(Debug, Clone, PartialEq)]
pub struct JointAngles(Vec<f64>);

impl JointAngles {
    /// Check joint angles.
    ///
    /// # Errors
    /// Invalid input naming the first non-finite angle.
    pub fn new(q: &[f64], name: &str) -> Result<JointAngles, Problem> {
        for (i, x) in q.iter().enumerate() {
            finite(*x, &format!("{name}[{i}]"))?;
        }
        Ok(JointAngles(q.to_vec()))
    }

    /// The angles.
    pub fn as_slice(&self) -> &[f64] {
        &self.0
    }
}

/// A placement accuracy, metres: finite and positive. Plans and verifications share this
/// one rule: a zero tolerance can never be met by a measured position, so it would only
/// turn every verification into an iteration.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd)]
pub struct Tolerance(f64);

impl Tolerance {
    /// Check a tolerance, taking `default` when absent.
    ///
    /// # Errors
    /// Invalid input for zero, a negative or a non-finite value.
    pub fn or(x: Option<f64>, default: f64, name: &str) -> Result<Tolerance, Problem> {
        let v = x.unwrap_or(default);
        if v.is_finite() && v > 0.0 {
            Ok(Tolerance(v))
        } else {
            Err(Problem::invalid(format!(
                "{name} must be finite and positive, got {v}"
            )))
        }
    }

    /// Metres.
    pub fn m(self) -> f64 {
        self.0
    }
}

/// A tool pose target with finite numbers.
///
/// # Errors
/// Invalid input naming the field.
pub fn ik_target(
    position_m: &[f64; 3],
    azimuth_rad: f64,
    elevation_rad: f64,
    name: &str,
) -> Result<IkTarget, Problem> {
    for (i, x) in position_m.iter().enumerate() {
        finite_or(*x, || format!("{name}.position_m[{i}]"))?;
    }
    Ok(IkTarget {
        position_m: (*position_m).into(),
        azimuth_rad: finite_or(azimuth_rad, || format!("{name}.azimuth_rad"))?,
        elevation_rad: finite_or(elevation_rad, || format!("{name}.elevation_rad"))?,
    })
}

/// Who asks for a change: the name of the token the request was made with. A request
/// may still say who it is (an `actor` body field, an `X-Epec-Actor` header), but only
/// its own token's name is accepted.
///
/// It also carries what the change's audit row needs ([`AuditContext`]), which the store
/// writes inside the change's own transaction, and the token's roles, for the rules that
/// depend on them (superseding an approved plan needs a reviewer).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Actor {
    name: Arc<str>,
    roles: Option<Roles>,
    audit: Option<AuditContext>,
}

impl Actor {
    /// The actor of a request by `principal` whose body or headers named `claimed`
    /// (surrounding white space dropped).
    ///
    /// # Errors
    /// Forbidden (`actor-mismatch`) when a claimed name is not the principal's.
    pub fn of(principal: &Principal, claimed: &[Option<&str>]) -> Result<Actor, Problem> {
        for c in claimed.iter().flatten() {
            if c.trim() != &*principal.name {
                return Err(Problem::new(
                    Category::Forbidden,
                    "actor-mismatch",
                    "Actor is not the token's holder",
                    format!(
                        "the request names actor {c:?}, but its token is {:?}; a change is always attributed to its token's name",
                        principal.name
                    ),
                )
                .with("token_name", serde_json::json!(principal.name)));
            }
        }
        Ok(Actor {
            name: principal.name.clone(),
            roles: Some(principal.roles.clone()),
            audit: None,
        })
    }

    /// The actor of a command-line tool, named by its `--actor` (whoever may write the
    /// database file acts there; the name is what the record keeps). Its changes are
    /// audited as `cli:<user>` doing `action`.
    ///
    /// # Errors
    /// Invalid input for an empty name, one over 64 characters or one with control
    /// characters.
    pub fn local(name: &str, action: &str) -> Result<Actor, Problem> {
        let n = name.trim();
        if n.is_empty() || n.chars().count() > 64 || n.chars().any(char::is_control) {
            return Err(Problem::invalid(format!(
                "--actor must be 1 to 64 characters without control characters, got {name:?}"
            )));
        }
        Ok(Actor {
            name: n.into(),
            roles: None,
            audit: Some(AuditContext::cli(action, "")),
        })
    }

    /// The same actor, its changes audited with `audit`.
    pub fn with_audit(mut self, audit: AuditContext) -> Actor {
        self.audit = Some(audit);
        self
    }

    /// The name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The audit context of its change, if it is audited.
    pub fn audit(&self) -> Option<&AuditContext> {
        self.audit.as_ref()
    }

    /// Whether the actor holds `role` (a command-line actor holds none).
    pub fn has(&self, role: Role) -> bool {
        self.roles.as_ref().is_some_and(|r| r.has(role))
    }
}

/// |g| may differ from 1 by this much. Labels print six significant digits, so a unit
/// vector reads within about 1e-5 of unit length; 1e-3 leaves room for that rounding and
/// still refuses an acceleration sent in m/s² (3.71 on Mars) or an unnormalized vector.
pub const GRAVITY_UNIT_TOLERANCE: f64 = 1e-3;

/// The gravity direction in the rover frame: finite, of unit length within
/// [`GRAVITY_UNIT_TOLERANCE`]. Kept as sent; angles use it normalized.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gravity([f64; 3]);

impl Gravity {
    /// Check a gravity direction.
    ///
    /// # Errors
    /// Invalid input naming `name` for a non-finite component or a length off 1.
    pub fn new(v: &[f64; 3], name: &str) -> Result<Gravity, Problem> {
        for (i, x) in v.iter().enumerate() {
            finite(*x, &format!("{name}[{i}]"))?;
        }
        let n = nalgebra::Vector3::from(*v).norm();
        if (n - 1.0).abs() > GRAVITY_UNIT_TOLERANCE {
            return Err(Problem::invalid(format!(
                "{name} must be a unit vector (the gravity direction in the rover frame, length within {GRAVITY_UNIT_TOLERANCE} of 1), got length {n}"
            ))
            .with("field", serde_json::json!(name)));
        }
        Ok(Gravity(*v))
    }

    /// As sent.
    pub fn raw(&self) -> [f64; 3] {
        self.0
    }

    /// The angle to another gravity direction (either length), radians, from `atan2` of
    /// the cross and dot products (accurate for small angles, where `acos` is not).
    pub fn angle_to_rad(&self, other: &[f64; 3]) -> f64 {
        let a = nalgebra::Vector3::from(self.0);
        let b = nalgebra::Vector3::from(*other);
        a.cross(&b).norm().atan2(a.dot(&b))
    }
}

/// A placement's attitude filter: the rover's gravity direction now and the largest angle
/// a source's may differ from it. The angle needs the direction and lies in 0 to π.
///
/// # Errors
/// Invalid input naming the field.
pub fn attitude_filter(
    gravity_rover: Option<&[f64; 3]>,
    max_gravity_angle_rad: Option<f64>,
) -> Result<(Option<Gravity>, Option<f64>), Problem> {
    let g = gravity_rover
        .map(|g| Gravity::new(g, "gravity_rover"))
        .transpose()?;
    let max = match max_gravity_angle_rad {
        None => None,
        Some(a) => {
            let a = finite(a, "max_gravity_angle_rad")?;
            if !(0.0..=std::f64::consts::PI).contains(&a) {
                return Err(Problem::invalid(format!(
                    "max_gravity_angle_rad must be between 0 and π, got {a}"
                ))
                .with("field", serde_json::json!("max_gravity_angle_rad")));
            }
            if g.is_none() {
                return Err(Problem::invalid(
                    "max_gravity_angle_rad needs gravity_rover, the rover's gravity direction now, to compare the vectors' with".to_string(),
                )
                .with("field", serde_json::json!("gravity_rover")));
            }
            Some(a)
        }
    };
    Ok((g, max))
}

/// Most joint temperatures one observation may carry.
pub const MAX_TEMPERATURES: usize = 32;

/// Longest temperature name, characters.
pub const MAX_TEMPERATURE_NAME: usize = 64;

/// Coldest and warmest temperature accepted, °C: absolute zero, and a value no arm
/// hardware reaches; beyond either the number is in another unit (kelvin or °F).
pub const TEMPERATURE_RANGE_C: (f64, f64) = (-273.15, 200.0);

/// Joint temperatures by name, °C: at most [`MAX_TEMPERATURES`] named readings, each
/// finite and within [`TEMPERATURE_RANGE_C`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Temperatures(std::collections::BTreeMap<String, f64>);

impl Temperatures {
    /// Check temperatures.
    ///
    /// # Errors
    /// Invalid input naming the reading.
    pub fn new(
        t: &std::collections::BTreeMap<String, f64>,
        name: &str,
    ) -> Result<Temperatures, Problem> {
        if t.len() > MAX_TEMPERATURES {
            return Err(Problem::invalid(format!(
                "{name} holds {} readings; at most {MAX_TEMPERATURES} are accepted",
                t.len()
            )));
        }
        let (lo, hi) = TEMPERATURE_RANGE_C;
        for (k, v) in t {
            if k.is_empty()
                || k.chars().count() > MAX_TEMPERATURE_NAME
                || k.chars().any(char::is_control)
            {
                return Err(Problem::invalid(format!(
                    "{name} names must be 1 to {MAX_TEMPERATURE_NAME} characters without control characters, got {k:?}"
                )));
            }
            let x = finite(*v, &format!("{name}[{k:?}]"))?;
            if !(lo..=hi).contains(&x) {
                return Err(Problem::invalid(format!(
                    "{name}[{k:?}] = {x} °C is outside {lo} to {hi} °C (is it in kelvin or °F?)"
                )));
            }
        }
        Ok(Temperatures(t.clone()))
    }

    /// The readings.
    pub fn readings(&self) -> &std::collections::BTreeMap<String, f64> {
        &self.0
    }
}

/// A fiducial observation: the joints the arm sat at and the fiducial's pixels in one
/// stereo pair's images.
#[derive(Debug, Clone, PartialEq)]
pub struct ObservationInput {
    /// Sol of the images.
    pub sol: Sol,
    /// The tool frame that is the fiducial.
    pub fiducial: String,
    /// Joint angles at image time.
    pub joints: JointAngles,
    /// Stereo pair name (its current version is used).
    pub stereo_pair: String,
    /// The fiducial's pixels, or its corners'.
    pub sighting: Sighting,
    /// What the fiducial detector said, when given (checked).
    pub detector: Option<super::records::Detector>,
    /// The product ids of the images' labels, when it was read from them.
    pub source_products: Vec<String>,
    /// The gravity direction in the rover frame at image time, when known.
    pub gravity_rover: Option<Gravity>,
    /// Joint temperatures at image time (empty when not given).
    pub temperatures_c: Temperatures,
}

/// Where a placement should go.
#[derive(Debug, Clone, PartialEq)]
pub enum TargetSpec {
    /// A tool pose in the rover frame.
    Pose(IkTarget),
    /// Stereo pixels of the target (triangulated with the pair's current version) and the
    /// pointing.
    Pixels {
        /// What was sent, kept with the plan.
        sent: PixelTarget,
        /// Left pixel.
        left: Pixel,
        /// Right pixel.
        right: Pixel,
        /// Azimuth of the tool z-axis, radians.
        azimuth_rad: f64,
        /// Elevation of the tool z-axis, radians.
        elevation_rad: f64,
    },
}

/// A request for a corrected placement.
#[derive(Debug, Clone, PartialEq)]
pub struct PlacementInput {
    /// Sol of the plan.
    pub sol: Sol,
    /// Who plans.
    pub actor: Actor,
    /// The tool to place.
    pub tool: String,
    /// How the correction is chosen.
    pub policy: Policy,
    /// Accuracy the placement must reach.
    pub tolerance_m: Tolerance,
    /// The target.
    pub target: TargetSpec,
    /// A comment for the history.
    pub comment: String,
    /// A proposed or approved placement this one replaces.
    pub supersedes: Option<i64>,
    /// The rover's gravity direction now, to compare with each source's.
    pub gravity_rover: Option<Gravity>,
    /// Use only vectors measured with gravity within this angle of `gravity_rover`,
    /// radians (0 to π; needs `gravity_rover`).
    pub max_gravity_angle_rad: Option<f64>,
    /// Apply this cached correction instead of choosing among vectors (`policy` is then
    /// `Nearest` with the reuse radius).
    pub cached_correction_id: Option<i64>,
    /// Correct the pointing with a full-pose correction's rotation.
    pub apply_pointing_correction: bool,
}

/// A request to cache the observations of one arm pose.
#[derive(Debug, Clone, PartialEq)]
pub struct CacheInput {
    /// The fiducial.
    pub fiducial: String,
    /// Stereo pair name (its current version; every member was computed with it).
    pub stereo_pair: String,
    /// The arm pose.
    pub joints: JointAngles,
    /// Largest difference per joint between a member's joints and `joints`, radians.
    pub joint_tolerance_rad: f64,
    /// Who caches.
    pub actor: Actor,
    /// A comment.
    pub comment: String,
}

/// Default joint tolerance of a cache, radians: at the arm's reach of about 1 m, 1 mrad
/// moves the fiducial by about a millimetre, below the noise of one hazcam sighting
/// (several millimetres along the range), so observations commanded to one pose and
/// read back within it are the same pose for the average.
pub const DEFAULT_CACHE_JOINT_TOLERANCE_RAD: f64 = 1e-3;

/// Largest joint tolerance of a cache, radians: 0.05 rad moves the fiducial by about 5 cm,
/// a different pose, not a repeat of one.
pub const MAX_CACHE_JOINT_TOLERANCE_RAD: f64 = 0.05;

/// A review decision on a placement.
#[derive(Debug, Clone, PartialEq)]
pub struct TransitionInput {
    /// Sol of the decision.
    pub sol: Sol,
    /// Who decides.
    pub actor: Actor,
    /// Why.
    pub comment: String,
}

/// The fiducial seen after an uplinked placement moved the arm.
#[derive(Debug, Clone, PartialEq)]
pub struct VerificationInput {
    /// The observation (its sol is the verification's).
    pub observation: ObservationInput,
    /// Who verifies.
    pub actor: Actor,
    /// The tolerance the client believes the plan has. The verification is always judged
    /// against the tolerance that was approved; one that differs is refused, so that a
    /// verification can never loosen what the reviewer approved.
    pub tolerance_m: Option<Tolerance>,
    /// A comment for the history.
    pub comment: String,
}

/// Largest page of correction history.
pub const MAX_PAGE: i64 = 1000;

/// Largest `near` radius, metres (beyond the arm's reach of any rover).
pub const MAX_NEAR_RADIUS_M: f64 = 10.0;

/// A correction-history query.
#[derive(Debug, Clone, PartialEq)]
pub struct CorrectionFilter {
    /// Only vectors anchored within this distance (metres, 0 to 10) of this point.
    pub near: Option<([f64; 3], f64)>,
    /// Only accepted vectors.
    pub accepted_only: bool,
    /// Sol range, inclusive.
    pub sol_min: Option<Sol>,
    /// Sol range, inclusive.
    pub sol_max: Option<Sol>,
    /// Only ids after this one (the page cursor).
    pub after_id: Option<i64>,
    /// Page size, 1 to 1000.
    pub limit: i64,
}

/// An arm model that parsed and validated, as the text it is stored as.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmModelText(String);

impl ArmModelText {
    /// Validate an arm-model document and render its stored text.
    ///
    /// # Errors
    /// Invalid input naming what is wrong with the model.
    pub fn new(doc: &crate::models::ArmModelDoc) -> Result<ArmModelText, Problem> {
        doc.to_model().map_err(Problem::from)?;
        serde_json::to_string_pretty(doc)
            .map(ArmModelText)
            .map_err(|e| super::internal(&e))
    }

    /// The stored text.
    pub fn text(&self) -> &str {
        &self.0
    }
}

/// A stereo pair whose cameras parsed, as the JPL text they are stored as.
#[derive(Debug, Clone, PartialEq)]
pub struct StereoPairText {
    name: String,
    left: String,
    right: String,
    notes: String,
    pixel_sigma_px: f64,
}

/// Default pixel σ of a stereo pair's fiducial detection, pixels: a sub-pixel detector on
/// a high-contrast fiducial resolves about a third of a pixel.
pub const DEFAULT_PIXEL_SIGMA_PX: f64 = 0.3;

/// Largest pixel σ a stereo pair may state, pixels.
pub const MAX_PIXEL_SIGMA_PX: f64 = 10.0;

impl StereoPairText {
    /// A pair from its cameras (and the comment lines to keep with each).
    ///
    /// # Errors
    /// Invalid input for an empty, overlong or control-character name.
    pub fn new(
        name: &str,
        left: (&crate::geometry::camera::CameraModel, &[String]),
        right: (&crate::geometry::camera::CameraModel, &[String]),
        notes: &str,
    ) -> Result<StereoPairText, Problem> {
        if name.trim().is_empty() || name.len() > 64 || name.chars().any(char::is_control) {
            return Err(Problem::invalid(
                "a stereo pair name must have 1-64 characters and no control characters",
            ));
        }
        use crate::geometry::camera_file::write_model_file;
        Ok(StereoPairText {
            name: name.to_string(),
            left: write_model_file(left.0, left.1),
            right: write_model_file(right.0, right.1),
            notes: notes.to_string(),
            pixel_sigma_px: DEFAULT_PIXEL_SIGMA_PX,
        })
    }

    /// The same pair with its fiducial detection's pixel σ.
    ///
    /// # Errors
    /// Invalid input for a σ outside (0, [`MAX_PIXEL_SIGMA_PX`]] px.
    pub fn with_pixel_sigma_px(mut self, sigma_px: f64) -> Result<StereoPairText, Problem> {
        if !(sigma_px.is_finite() && sigma_px > 0.0 && sigma_px <= MAX_PIXEL_SIGMA_PX) {
            return Err(Problem::invalid(format!(
                "pixel_sigma_px must be in (0, {MAX_PIXEL_SIGMA_PX}] px, got {sigma_px}"
            ))
            .with("field", serde_json::json!("pixel_sigma_px")));
        }
        self.pixel_sigma_px = sigma_px;
        Ok(self)
    }

    /// Name, left text, right text, notes, pixel σ.
    pub fn parts(&self) -> (&str, &str, &str, &str, f64) {
        (
            &self.name,
            &self.left,
            &self.right,
            &self.notes,
            self.pixel_sigma_px,
        )
    }
}

/// The id a page cursor stands for (`next_cursor` of a previous page).
///
/// # Errors
/// Invalid input for a cursor that is not one this service gave.
pub fn cursor_id(cursor: Option<&str>) -> Result<Option<i64>, Problem> {
    cursor
        .map(|c| {
            c.parse::<i64>().map_err(|_| {
                Problem::invalid(format!("cursor {c:?} is not one this service issued"))
            })
        })
        .transpose()
}

/// A page size: 1 to `max`.
///
/// # Errors
/// Invalid input naming the range.
pub fn page_limit(limit: i64, max: i64) -> Result<i64, Problem> {
    if (1..=max).contains(&limit) {
        Ok(limit)
    } else {
        Err(
            Problem::invalid(format!("limit must be between 1 and {max}, got {limit}"))
                .with("field", serde_json::json!("limit")),
        )
    }
}

/// A rover name: 1–64 of lowercase letters, digits, `-` and `_`, starting alphanumeric.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RoverName(String);

impl RoverName {
    /// Check a rover name.
    ///
    /// # Errors
    /// Invalid input for any other name.
    pub fn new(name: &str) -> Result<RoverName, Problem> {
        let ok = !name.is_empty()
            && name.len() <= 64
            && name
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-' || c == '_')
            && name
                .chars()
                .next()
                .is_some_and(|c| c.is_ascii_alphanumeric());
        if ok {
            Ok(RoverName(name.to_string()))
        } else {
            Err(Problem::invalid(format!(
                "invalid rover name {name:?}: use 1-64 lowercase letters, digits, - and _"
            )))
        }
    }

    /// The name.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

/// A new rover with its first arm model and stereo pairs (distinct names).
#[derive(Debug, Clone, PartialEq)]
pub struct NewRoverInput {
    /// Its name.
    pub name: RoverName,
    /// Display name (the name when empty).
    pub display_name: String,
    /// Notes.
    pub notes: String,
    /// Arm model, version 1.
    pub arm: ArmModelText,
    /// Stereo pairs, version 1 each.
    pub pairs: Vec<StereoPairText>,
}

impl CorrectionFilter {
    /// Check a history query: a finite point with a radius in `[0, MAX_NEAR_RADIUS_M]`,
    /// sols in range, a page size in `1..=MAX_PAGE` (default 100), and a cursor that is an
    /// id this service issued.
    ///
    /// # Errors
    /// Invalid input naming the parameter.
    pub fn new(
        near: Option<([f64; 3], f64)>,
        accepted_only: bool,
        sol_min: Option<i64>,
        sol_max: Option<i64>,
        cursor: Option<&str>,
        limit: Option<i64>,
    ) -> Result<CorrectionFilter, Problem> {
        if let Some((p, r)) = near {
            for (i, x) in p.iter().enumerate() {
                finite(*x, &format!("near[{i}]"))?;
            }
            if !(r.is_finite() && (0.0..=MAX_NEAR_RADIUS_M).contains(&r)) {
                return Err(Problem::invalid(format!(
                    "radius_m must be between 0 and {MAX_NEAR_RADIUS_M}, got {r}"
                )));
            }
        }
        let limit = page_limit(limit.unwrap_or(100), MAX_PAGE)?;
        let after_id = cursor_id(cursor)?;
        let bound =
            |name: &str, s: Option<i64>| s.map(|s| Sol::new(s).map_err(|e| e.at(name))).transpose();
        Ok(CorrectionFilter {
            near,
            accepted_only,
            sol_min: bound("sol_min", sol_min)?,
            sol_max: bound("sol_max", sol_max)?,
            after_id,
            limit,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_target_names_its_first_non_finite_field_and_passes_finite_ones_unchanged() {
        let t = ik_target(&[0.5, -0.25, 1e-300], -3.0, 1.5, "target").expect("finite");
        assert_eq!(
            (t.position_m.x, t.position_m.y, t.position_m.z),
            (0.5, -0.25, 1e-300)
        );
        assert_eq!((t.azimuth_rad, t.elevation_rad), (-3.0, 1.5));
        let bad = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
        for x in bad {
            for (i, field) in ["position_m[0]", "position_m[1]", "position_m[2]"]
                .iter()
                .enumerate()
            {
                let mut p = [0.1, 0.2, 0.3];
                p[i] = x;
                let e = ik_target(&p, 0.0, 0.0, "target").expect_err("non-finite position");
                assert!(
                    e.detail
                        .starts_with(&format!("target.{field} must be finite")),
                    "{}",
                    e.detail
                );
            }
            let e = ik_target(&[0.1, 0.2, 0.3], x, 0.0, "t").expect_err("azimuth");
            assert!(
                e.detail.starts_with("t.azimuth_rad must be finite"),
                "{}",
                e.detail
            );
            let e = ik_target(&[0.1, 0.2, 0.3], 0.0, x, "t").expect_err("elevation");
            assert!(
                e.detail.starts_with("t.elevation_rad must be finite"),
                "{}",
                e.detail
            );
        }
    }

    #[test]
    fn gravity_angles_are_exact_at_small_and_large_angles_and_any_length() {
        // Closed form: the angle between (0, 0, 1) and (sin t, 0, cos t) is t. acos of the
        // dot product would lose half the digits near 0 (acos(1 - t²/2) for t = 1e-9
        // rounds to 0 or 1.5e-8); atan2 keeps them.
        let level = Gravity::new(&[0.0, 0.0, 1.0], "g").expect("unit");
        for t in [1e-9, 1e-4, 0.2, 1.5, 3.0] {
            let g = [f64::sin(t), 0.0, f64::cos(t)];
            let got = level.angle_to_rad(&g);
            assert!(
                (got - t).abs() <= 4.0 * f64::EPSILON * t.max(1.0),
                "{t}: {got}"
            );
            // The other vector's length does not matter.
            let long = g.map(|x| x * 1.0004);
            assert!((level.angle_to_rad(&long) - t).abs() <= 4.0 * f64::EPSILON * t.max(1.0));
        }
        // Labels print six digits: a printed unit vector is accepted, m/s² is not.
        assert!(Gravity::new(&[0.140262, 0.0243029, 0.989816], "g").is_ok());
        assert!(Gravity::new(&[0.0, 0.0, 3.71], "g").is_err());
        assert!(Gravity::new(&[f64::NAN, 0.0, 1.0], "g").is_err());
    }

    #[test]
    fn the_attitude_filter_needs_a_direction_and_an_angle_in_range() {
        let level = [0.0, 0.0, 1.0];
        assert!(attitude_filter(None, None).is_ok_and(|(g, a)| g.is_none() && a.is_none()));
        assert!(attitude_filter(Some(&level), Some(0.0)).is_ok());
        assert!(attitude_filter(Some(&level), Some(std::f64::consts::PI)).is_ok());
        assert!(attitude_filter(None, Some(0.1)).is_err());
        for bad in [-1e-12, 3.2, f64::INFINITY, f64::NAN] {
            assert!(attitude_filter(Some(&level), Some(bad)).is_err(), "{bad}");
        }
    }

    #[test]
    fn temperatures_refuse_other_units_and_bad_names() {
        let ok: std::collections::BTreeMap<String, f64> =
            [("TURRET JOINT 5".to_string(), 11.9669)].into();
        assert!(Temperatures::new(&ok, "t").is_ok());
        for (name, value) in [
            ("TURRET JOINT 5", 285.0), // kelvin
            ("TURRET JOINT 5", -300.0),
            ("", 1.0),
            ("JOINT\n1", 1.0),
            ("TURRET JOINT 5", f64::NAN),
        ] {
            let t = [(name.to_string(), value)].into();
            assert!(Temperatures::new(&t, "t").is_err(), "{name:?} = {value}");
        }
        let many: std::collections::BTreeMap<String, f64> = (0..=MAX_TEMPERATURES)
            .map(|i| (format!("J{i}"), 0.0))
            .collect();
        assert!(Temperatures::new(&many, "t").is_err());
    }
}
