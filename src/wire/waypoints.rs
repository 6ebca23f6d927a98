//! Waypoint completion by plane crossing: `POST /v1/waypoints/check` and
//! `epec waypoint check` take the same JSON and give the same answer.

use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::convert::vec3;
use crate::epec::waypoint::{Measurement, Waypoint, check_waypoints};
use crate::geometry::se3::rotation_from_matrix;
use crate::problem::Problem;

/// Most waypoints in one check (an arm's waypoint sequence is tens long; a request one
/// over this still fits the API's body limit, so it is refused as too many, not as too
/// large).
pub const MAX_WAYPOINTS: usize = 1_000;

/// Most measurements in one check (the API's 1 MiB body holds far fewer; the CLI's stdin
/// has no such limit).
pub const MAX_MEASUREMENTS: usize = 1_000_000;

/// Largest N of consecutive crossings.
pub const MAX_CONSECUTIVE: usize = 10_000;

/// One waypoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(as = Waypoint)]
#[serde(deny_unknown_fields)]
pub struct WaypointDto {
    /// Where the tool should get to, metres.
    #[schema(min_items = 3, max_items = 3)]
    pub position_m: [f64; 3],
    /// The orientation to hold, a rotation matrix by rows (default identity: the
    /// measurements' rotations are then the orientation error itself).
    #[serde(default)]
    pub rotation: Option<[[f64; 3]; 3]>,
    /// Largest angle between the measured and the wanted orientation, radians (0 to π;
    /// none: no rotation bound).
    #[serde(default)]
    pub rotation_tolerance_rad: Option<f64>,
}

/// One measured pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(as = Measurement)]
#[serde(deny_unknown_fields)]
pub struct MeasurementDto {
    /// Measured tool position, metres.
    #[schema(min_items = 3, max_items = 3)]
    pub position_m: [f64; 3],
    /// Measured orientation, a rotation matrix by rows (needed by waypoints with a
    /// rotation bound).
    #[serde(default)]
    pub rotation: Option<[[f64; 3]; 3]>,
}

/// A waypoint check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct WaypointCheckRequest {
    /// The waypoints, in order.
    pub waypoints: Vec<WaypointDto>,
    /// Where the motion starts (the first waypoint's approach runs from here), metres.
    #[schema(min_items = 3, max_items = 3)]
    pub start_m: [f64; 3],
    /// Consecutive crossings that complete a waypoint (N, at least 1).
    pub consecutive: usize,
    /// The measured poses, in time order.
    pub measurements: Vec<MeasurementDto>,
}

/// What became of one waypoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct WaypointResult {
    /// Whether it was achieved.
    pub achieved: bool,
    /// Index of the measurement that completed its run of N crossings (null: not achieved).
    pub measurement_index: Option<usize>,
}

/// The answer of a waypoint check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct WaypointCheckResponse {
    /// One per waypoint, in order.
    pub waypoints: Vec<WaypointResult>,
}

fn rotation(m: &[[f64; 3]; 3], name: &str) -> Result<Rotation3<f64>, Problem> {
    let m = Matrix3::from_fn(|i, j| m[i][j]);
    rotation_from_matrix(&m).map_err(|e| Problem::from(e).at(name))
}

fn position(v: &[f64; 3], name: &str) -> Result<Vector3<f64>, Problem> {
    vec3(v, name)
}

/// Check a request (the API and the CLI call this).
///
/// # Errors
/// Invalid input naming the field, for bad numbers, sizes, rotations or a zero approach.
pub fn check(req: &WaypointCheckRequest) -> Result<WaypointCheckResponse, Problem> {
    if req.waypoints.len() > MAX_WAYPOINTS || req.measurements.len() > MAX_MEASUREMENTS {
        return Err(Problem::invalid(format!(
            "at most {MAX_WAYPOINTS} waypoints and {MAX_MEASUREMENTS} measurements, got {} and {}",
            req.waypoints.len(),
            req.measurements.len()
        )));
    }
    if !(1..=MAX_CONSECUTIVE).contains(&req.consecutive) {
        return Err(Problem::invalid(format!(
            "consecutive must be between 1 and {MAX_CONSECUTIVE}, got {}",
            req.consecutive
        ))
        .with("field", serde_json::json!("consecutive")));
    }
    let start = position(&req.start_m, "start_m")?;
    let waypoints = req
        .waypoints
        .iter()
        .enumerate()
        .map(|(i, w)| {
            let tolerance = match w.rotation_tolerance_rad {
                None => None,
                Some(t) if t.is_finite() && (0.0..=std::f64::consts::PI).contains(&t) => Some(t),
                Some(t) => {
                    return Err(Problem::invalid(format!(
                        "waypoints[{i}].rotation_tolerance_rad must be between 0 and π, got {t}"
                    )));
                }
            };
            Ok(Waypoint {
                position_m: position(&w.position_m, &format!("waypoints[{i}].position_m"))?,
                rotation: match &w.rotation {
                    Some(m) => rotation(m, &format!("waypoints[{i}].rotation"))?,
                    None => Rotation3::identity(),
                },
                rotation_tolerance_rad: tolerance,
            })
        })
        .collect::<Result<Vec<_>, Problem>>()?;
    let measurements = req
        .measurements
        .iter()
        .enumerate()
        .map(|(i, m)| {
            Ok(Measurement {
                position_m: position(&m.position_m, &format!("measurements[{i}].position_m"))?,
                rotation: m
                    .rotation
                    .as_ref()
                    .map(|r| rotation(r, &format!("measurements[{i}].rotation")))
                    .transpose()?,
            })
        })
        .collect::<Result<Vec<_>, Problem>>()?;
    let outcomes = check_waypoints(&start, &waypoints, &measurements, req.consecutive)
        .map_err(|e| Problem::invalid(e.to_string()))?;
    Ok(WaypointCheckResponse {
        waypoints: outcomes
            .into_iter()
            .map(|o| WaypointResult {
                achieved: o.achieved,
                measurement_index: o.measurement_index,
            })
            .collect(),
    })
}
