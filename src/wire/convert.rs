//! From wire types to the use cases' validated inputs (`crate::service::input`): every
//! number is checked here, once, where a bad value becomes a 422 problem that names the
//! field. The use cases never check these values again.

use nalgebra::{Vector2, Vector3};

use super::{
    CameraInput, CameraJson, CorrectionsQuery, CreateRoverRequest, ObservationRequest,
    PlacementRequest, StereoPairInput, TargetInput, TargetPose, TransitionRequest,
    VerificationRequest,
};
use crate::epec::apply::Policy;
use crate::geometry::camera::{CahvoreType, CameraKind, CameraModel, CameraVectors};
use crate::geometry::kinematics::IkTarget;
use crate::problem::{Problem, parse_list};
use crate::service::input::{
    Actor, ArmModelText, CorrectionFilter, Gravity, JointAngles, NewRoverInput, ObservationInput,
    Pixel, PlacementInput, RoverName, Sighting, Sol, StereoPairText, TargetSpec, Temperatures,
    Tolerance, TransitionInput, VerificationInput, attitude_filter, finite, ik_target,
};
use crate::service::placements::DEFAULT_TOLERANCE_M;

pub use crate::service::placements::target_doc as target_dto;

/// A finite 3-vector.
pub fn vec3(v: &[f64; 3], name: &str) -> Result<Vector3<f64>, Problem> {
    for (i, x) in v.iter().enumerate() {
        finite(*x, &format!("{name}[{i}]"))?;
    }
    Ok(Vector3::from(*v))
}

/// A finite pixel.
pub fn pixel(v: &[f64; 2], name: &str) -> Result<Vector2<f64>, Problem> {
    Ok(Pixel::new(v, name)?.vector())
}

/// Joint angles: the arm's count, all finite.
pub fn joints(q: &[f64], expected: usize, name: &str) -> Result<Vec<f64>, Problem> {
    if q.len() != expected {
        return Err(Problem::invalid(format!(
            "{name} needs {expected} joint angles, got {}",
            q.len()
        )));
    }
    Ok(JointAngles::new(q, name)?.as_slice().to_vec())
}

/// An IK target from its wire form.
pub fn target(t: &TargetPose, name: &str) -> Result<IkTarget, Problem> {
    ik_target(&t.position_m, t.azimuth_rad, t.elevation_rad, name)
}

/// The parts of an observation (shared by observations and verifications).
#[allow(clippy::too_many_arguments)]
fn observation_parts(
    sol: i64,
    fiducial: &str,
    joints_rad: &[f64],
    stereo_pair: &str,
    left_pixel: Option<&[f64; 2]>,
    right_pixel: Option<&[f64; 2]>,
    corners: Option<&[super::CornerPixelsInput]>,
    detector: Option<&super::Detector>,
    gravity_rover: Option<&[f64; 3]>,
    temperatures_c: Option<&std::collections::BTreeMap<String, f64>>,
) -> Result<ObservationInput, Problem> {
    Ok(ObservationInput {
        gravity_rover: gravity_rover
            .map(|g| Gravity::new(g, "gravity_rover"))
            .transpose()?,
        temperatures_c: match temperatures_c {
            Some(t) => Temperatures::new(t, "temperatures_c")?,
            None => Temperatures::default(),
        },
        sol: Sol::new(sol)?,
        joints: JointAngles::new(joints_rad, "joints_rad")?,
        detector: match detector {
            Some(d) => {
                d.check().map_err(|m| {
                    Problem::invalid(m).with("field", serde_json::json!("detector"))
                })?;
                Some(*d)
            }
            None => None,
        },
        sighting: Sighting::new(
            left_pixel,
            right_pixel,
            corners
                .map(|c| {
                    c.iter()
                        .map(|k| (k.left_pixel, k.right_pixel))
                        .collect::<Vec<_>>()
                })
                .as_deref(),
        )?,
        fiducial: fiducial.to_string(),
        stereo_pair: stereo_pair.to_string(),
        source_products: Vec::new(),
    })
}

/// An observation request.
pub fn observation(req: &ObservationRequest) -> Result<ObservationInput, Problem> {
    observation_parts(
        req.sol,
        &req.fiducial,
        &req.joints_rad,
        &req.stereo_pair,
        req.left_pixel.as_ref(),
        req.right_pixel.as_ref(),
        req.corners.as_deref(),
        req.detector.as_ref(),
        req.gravity_rover.as_ref(),
        req.temperatures_c.as_ref(),
    )
}

/// A label observation: both labels parsed (a bad one is a 422 naming it, its line and
/// key), the pixels checked.
pub fn label_observation(
    req: &super::LabelObservationRequest,
) -> Result<crate::service::labels::LabelObservationInput, Problem> {
    let parse = |text: &str, name: &str| {
        crate::formats::mer_label::MerLabel::parse(text).map_err(|e| Problem::from(e).at(name))
    };
    Ok(crate::service::labels::LabelObservationInput {
        left: parse(&req.left_label, "left_label")?,
        right: parse(&req.right_label, "right_label")?,
        fiducial: req.fiducial.clone(),
        left_pixel: Pixel::new(&req.left_pixel, "left_pixel")?,
        right_pixel: Pixel::new(&req.right_pixel, "right_pixel")?,
    })
}

/// A placement request by `who` (the API's caller, checked against the body's `actor`).
pub fn placement(req: &PlacementRequest, who: Actor) -> Result<PlacementInput, Problem> {
    let sol = Sol::new(req.sol)?;
    let policy_name = req.policy.as_deref().unwrap_or("nearest");
    // `cached` applies one cached correction within the reuse radius: `nearest` over it.
    let cached = policy_name == "cached";
    match (cached, req.cached_correction_id) {
        (true, None) => {
            return Err(Problem::invalid("policy cached needs cached_correction_id")
                .with("field", serde_json::json!("cached_correction_id")));
        }
        (false, Some(_)) => {
            return Err(Problem::invalid("cached_correction_id needs policy cached")
                .with("field", serde_json::json!("policy")));
        }
        _ => {}
    }
    let policy = Policy::parse(
        if cached { "nearest" } else { policy_name },
        req.max_distance_m,
        req.k,
    )
    .map_err(|e| Problem::invalid(e.to_string()))?;
    let policy = match (req.idw_weighting.as_deref(), policy) {
        (None | Some("distance"), p) => p,
        (
            Some("inverse_covariance"),
            Policy::Idw {
                k, max_distance_m, ..
            },
        ) => Policy::Idw {
            k,
            max_distance_m,
            by_covariance: true,
        },
        (Some("inverse_covariance"), _) => {
            return Err(Problem::invalid("idw_weighting needs policy idw")
                .with("field", serde_json::json!("idw_weighting")));
        }
        (Some(other), _) => {
            return Err(Problem::invalid(format!(
                "idw_weighting must be distance or inverse_covariance, got {other:?}"
            ))
            .with("field", serde_json::json!("idw_weighting")));
        }
    };
    let apply_pointing_correction = req.apply_pointing_correction.unwrap_or(false);
    if apply_pointing_correction && policy == Policy::None {
        return Err(Problem::invalid(
            "apply_pointing_correction needs a correction policy (nearest, idw or cached), not none",
        )
        .with("field", serde_json::json!("apply_pointing_correction")));
    }
    let tolerance_m = Tolerance::or(req.tolerance_m, DEFAULT_TOLERANCE_M, "tolerance_m")?;
    let target = match &req.target {
        TargetInput::Pose(p) => TargetSpec::Pose(target(p, "target")?),
        TargetInput::Pixels(px) => TargetSpec::Pixels {
            left: Pixel::new(&px.left_pixel, "target.left_pixel")?,
            right: Pixel::new(&px.right_pixel, "target.right_pixel")?,
            azimuth_rad: finite(px.azimuth_rad, "target.azimuth_rad")?,
            elevation_rad: finite(px.elevation_rad, "target.elevation_rad")?,
            sent: px.clone(),
        },
    };
    let (gravity_rover, max_gravity_angle_rad) =
        attitude_filter(req.gravity_rover.as_ref(), req.max_gravity_angle_rad)?;
    Ok(PlacementInput {
        gravity_rover,
        max_gravity_angle_rad,
        sol,
        actor: who,
        tool: req.tool.clone(),
        policy,
        tolerance_m,
        target,
        comment: req.comment.clone().unwrap_or_default(),
        supersedes: req.supersedes,
        cached_correction_id: req.cached_correction_id,
        apply_pointing_correction,
    })
}

/// A review decision by `actor`.
pub fn transition(req: &TransitionRequest, actor: Actor) -> Result<TransitionInput, Problem> {
    Ok(TransitionInput {
        sol: Sol::new(req.sol)?,
        actor,
        comment: req.comment.clone(),
    })
}

/// A verification request by `actor`.
pub fn verification(req: &VerificationRequest, actor: Actor) -> Result<VerificationInput, Problem> {
    let tolerance_m = req
        .tolerance_m
        .map(|t| Tolerance::or(Some(t), DEFAULT_TOLERANCE_M, "tolerance_m"))
        .transpose()?;
    Ok(VerificationInput {
        observation: observation_parts(
            req.sol,
            &req.fiducial,
            &req.joints_rad,
            &req.stereo_pair,
            req.left_pixel.as_ref(),
            req.right_pixel.as_ref(),
            req.corners.as_deref(),
            req.detector.as_ref(),
            req.gravity_rover.as_ref(),
            req.temperatures_c.as_ref(),
        )?,
        actor,
        tolerance_m,
        comment: req.comment.clone().unwrap_or_default(),
    })
}

/// A correction-history query.
pub fn corrections_filter(q: &CorrectionsQuery) -> Result<CorrectionFilter, Problem> {
    let near = match (&q.near, q.radius_m) {
        (Some(text), Some(r)) => {
            let p = parse_list(text, 3, "near")?;
            Some(([p[0], p[1], p[2]], r))
        }
        (None, None) => None,
        _ => return Err(Problem::invalid("near and radius_m go together")),
    };
    CorrectionFilter::new(
        near,
        q.accepted_only.unwrap_or(false),
        q.sol_min,
        q.sol_max,
        q.cursor.as_deref(),
        q.limit,
    )
}

/// An arm-model document from its JSON.
pub fn arm_model(value: &serde_json::Value) -> Result<ArmModelText, Problem> {
    let doc: crate::models::ArmModelDoc = serde_json::from_value(value.clone())
        .map_err(|e| Problem::from(crate::models::ArmModelError::from(e)).at("arm_model"))?;
    ArmModelText::new(&doc).map_err(|e| e.at("arm_model"))
}

/// A stereo pair; `location` prefixes the camera fields in errors (`stereo_pairs[0].`).
pub fn stereo_pair(p: &StereoPairInput, location: &str) -> Result<StereoPairText, Problem> {
    let (l, lc) = camera(&p.left, &format!("{location}left"))?;
    let (r, rc) = camera(&p.right, &format!("{location}right"))?;
    let text = StereoPairText::new(&p.name, (&l, &lc), (&r, &rc), &p.notes)?;
    Ok(match p.pixel_sigma_px {
        Some(s) => text.with_pixel_sigma_px(s)?,
        None => text,
    })
}

/// A new rover.
pub fn new_rover(req: &CreateRoverRequest) -> Result<NewRoverInput, Problem> {
    let name = RoverName::new(&req.name)?;
    let arm = arm_model(&req.arm_model)?;
    let pairs = req
        .stereo_pairs
        .iter()
        .enumerate()
        .map(|(i, p)| stereo_pair(p, &format!("stereo_pairs[{i}].")))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(NewRoverInput {
        name,
        display_name: req.display_name.clone(),
        notes: req.notes.clone(),
        arm,
        pairs,
    })
}

/// A camera model from JSON vectors or JPL text, with the comments to keep.
pub fn camera(input: &CameraInput, name: &str) -> Result<(CameraModel, Vec<String>), Problem> {
    match input {
        // A model file, or a PDS image label read for its GEOMETRIC_CAMERA_MODEL.
        CameraInput::Text(text) => {
            let file =
                crate::formats::camera_from_text(text).map_err(|e| Problem::from(e).at(name))?;
            Ok((file.model, file.comments))
        }
        CameraInput::Json(j) => Ok((camera_json(j).map_err(|e| e.at(name))?, Vec::new())),
    }
}

fn camera_json(j: &CameraJson) -> Result<CameraModel, Problem> {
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
            return Err(Problem::invalid(format!(
                "kind {:?} with cahvore_type {:?} and linearity {:?} is not a camera model: use cahv, cahvor, or cahvore with cahvore_type 1, 2, or 3 plus linearity",
                j.kind, j.cahvore_type, j.linearity
            )));
        }
    };
    let needs_or = !matches!(kind, CameraKind::Cahv);
    let needs_e = matches!(kind, CameraKind::Cahvore { .. });
    let req = |v: Option<[f64; 3]>, n: &str, needed: bool| -> Result<Vector3<f64>, Problem> {
        match (v, needed) {
            (Some(x), true) => vec3(&x, n),
            (None, true) => Err(Problem::invalid(format!("a {} model needs {n}", j.kind))),
            (Some(_), false) => Err(Problem::invalid(format!("a {} model has no {n}", j.kind))),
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
    CameraModel::new(kind, vectors, j.dimensions_px).map_err(Problem::from)
}
