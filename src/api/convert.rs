//! From wire types to domain types: every number is checked here, where a bad value
//! becomes a 422 problem that names the field.

use axum::http::HeaderMap;
use nalgebra::{Vector2, Vector3};

use super::dto::{CameraInput, CameraJson, TargetPose};
use super::error::ApiError;
use crate::geometry::camera::{CahvoreType, CameraKind, CameraModel, CameraVectors};
use crate::geometry::camera_file::{parse_model_file, write_model_file};
use crate::geometry::kinematics::IkTarget;
use crate::problem::{Category, Problem};

/// The header that can carry the actor of a request.
pub const ACTOR_HEADER: &str = "x-epec-actor";

fn invalid(detail: String) -> ApiError {
    Problem::invalid(detail).into()
}

/// A finite number.
pub fn finite(x: f64, name: &str) -> Result<f64, ApiError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(invalid(format!("{name} must be finite, got {x}")))
    }
}

/// A finite 3-vector.
pub fn vec3(v: &[f64; 3], name: &str) -> Result<Vector3<f64>, ApiError> {
    for (i, x) in v.iter().enumerate() {
        finite(*x, &format!("{name}[{i}]"))?;
    }
    Ok(Vector3::from(*v))
}

/// A finite pixel.
pub fn pixel(v: &[f64; 2], name: &str) -> Result<Vector2<f64>, ApiError> {
    for (i, x) in v.iter().enumerate() {
        finite(*x, &format!("{name}[{i}]"))?;
    }
    Ok(Vector2::from(*v))
}

/// A sol number.
pub fn sol(s: i64) -> Result<i64, ApiError> {
    if (0..=1_000_000).contains(&s) {
        Ok(s)
    } else {
        Err(invalid(format!(
            "sol must be between 0 and 1000000, got {s}"
        )))
    }
}

/// Joint angles: the arm's count, all finite.
pub fn joints(q: &[f64], expected: usize, name: &str) -> Result<Vec<f64>, ApiError> {
    if q.len() != expected {
        return Err(invalid(format!(
            "{name} needs {expected} joint angles, got {}",
            q.len()
        )));
    }
    for (i, x) in q.iter().enumerate() {
        finite(*x, &format!("{name}[{i}]"))?;
    }
    Ok(q.to_vec())
}

/// A non-negative finite length with a default.
pub fn length_or(x: Option<f64>, default: f64, name: &str) -> Result<f64, ApiError> {
    let v = x.unwrap_or(default);
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(invalid(format!(
            "{name} must be finite and non-negative, got {v}"
        )))
    }
}

/// An IK target from its wire form.
pub fn target(t: &TargetPose, name: &str) -> Result<IkTarget, ApiError> {
    Ok(IkTarget {
        position_m: vec3(&t.position_m, &format!("{name}.position_m"))?,
        azimuth_rad: finite(t.azimuth_rad, &format!("{name}.azimuth_rad"))?,
        elevation_rad: finite(t.elevation_rad, &format!("{name}.elevation_rad"))?,
    })
}

/// The wire form of an IK target.
pub fn target_dto(t: &IkTarget) -> TargetPose {
    TargetPose {
        position_m: t.position_m.into(),
        azimuth_rad: t.azimuth_rad,
        elevation_rad: t.elevation_rad,
    }
}

/// The actor of a request: the body's `actor`, else the `X-Epec-Actor` header. Required:
/// every step of the review workflow is attributed.
pub fn actor(body: Option<&str>, headers: &HeaderMap) -> Result<String, ApiError> {
    let from_header = headers.get(ACTOR_HEADER).and_then(|v| v.to_str().ok());
    let a = body.or(from_header).map(str::trim).unwrap_or("");
    if a.is_empty() {
        return Err(invalid(format!(
            "actor is required: give \"actor\" in the body or the {ACTOR_HEADER} header"
        )));
    }
    if a.len() > 200 {
        return Err(invalid("actor must be at most 200 characters".into()));
    }
    Ok(a.to_string())
}

/// A rover name: 1–64 of lowercase letters, digits, `-` and `_`, starting alphanumeric.
pub fn rover_name(name: &str) -> Result<&str, ApiError> {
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
        Ok(name)
    } else {
        Err(invalid(format!(
            "invalid rover name {name:?}: use 1-64 lowercase letters, digits, - and _"
        )))
    }
}

/// A camera model from JSON vectors or JPL text, with the comments to keep.
pub fn camera(input: &CameraInput, name: &str) -> Result<(CameraModel, Vec<String>), ApiError> {
    match input {
        CameraInput::Text(text) => {
            let file =
                parse_model_file(text).map_err(|e| ApiError::from(Problem::from(e)).at(name))?;
            Ok((file.model, file.comments))
        }
        CameraInput::Json(j) => Ok((camera_json(j).map_err(|e| e.at(name))?, Vec::new())),
    }
}

fn camera_json(j: &CameraJson) -> Result<CameraModel, ApiError> {
    let kind = match (j.kind.as_str(), j.cahvore_type, j.linearity) {
        ("cahv", None, None) => CameraKind::Cahv,
        ("cahvor", None, None) => CameraKind::Cahvor,
        ("cahvore", Some(1), None | Some(1.0)) => CameraKind::Cahvore {
            model_type: CahvoreType::Perspective,
            linearity: 1.0,
        },
        ("cahvore", Some(2), None | Some(0.0)) => CameraKind::Cahvore {
            model_type: CahvoreType::Fisheye,
            linearity: 0.0,
        },
        ("cahvore", Some(3), Some(l)) => CameraKind::Cahvore {
            model_type: CahvoreType::General,
            linearity: finite(l, "linearity")?,
        },
        _ => {
            return Err(invalid(format!(
                "kind {:?} with cahvore_type {:?} and linearity {:?} is not a camera model: use cahv, cahvor, or cahvore with cahvore_type 1, 2, or 3 plus linearity",
                j.kind, j.cahvore_type, j.linearity
            )));
        }
    };
    let needs_or = !matches!(kind, CameraKind::Cahv);
    let needs_e = matches!(kind, CameraKind::Cahvore { .. });
    let req = |v: Option<[f64; 3]>, n: &str, needed: bool| -> Result<Vector3<f64>, ApiError> {
        match (v, needed) {
            (Some(x), true) => vec3(&x, n),
            (None, true) => Err(invalid(format!("a {} model needs {n}", j.kind))),
            (Some(_), false) => Err(invalid(format!("a {} model has no {n}", j.kind))),
            (None, false) => Ok(Vector3::zeros()),
        }
    };
    let a = vec3(&j.a, "a")?;
    let vectors = CameraVectors {
        c: vec3(&j.c, "c")?,
        a,
        h: vec3(&j.h, "h")?,
        v: vec3(&j.v, "v")?,
        o: if needs_or {
            req(j.o, "o", true)?
        } else {
            req(j.o, "o", false).map(|_| a)?
        },
        r: req(j.r, "r", needs_or)?,
        e: req(j.e, "e", needs_e)?,
    };
    CameraModel::new(kind, vectors, j.dimensions_px).map_err(|e| Problem::from(e).into())
}

/// The JPL text a camera model is stored as.
pub fn camera_text(model: &CameraModel, comments: &[String]) -> String {
    write_model_file(model, comments)
}

/// 422 naming a reference in the body that does not exist.
pub fn unknown(what: &str, name: &str) -> ApiError {
    Problem::new(
        Category::InvalidInput,
        "unknown-reference",
        "Unknown reference",
        format!("no {what} {name:?}"),
    )
    .with("name", serde_json::json!(name))
    .into()
}
