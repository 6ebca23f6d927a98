//! What a MER EDR/RDR label says about the image: product, sol, rover, instrument and
//! eye; the camera model (`GEOMETRIC_CAMERA_MODEL`); the arm's joint encoders and
//! potentiometers at image time, its joint temperatures and the gravity vector in the
//! rover frame (`IDD_ARTICULATION_STATE`); and the onboard estimate of the tool pose
//! (`IDD_COORDINATE_SYSTEM`). Keys are as in the MER camera EDR software interface
//! specification (JPL D-22846); `docs/labels.md` lists the ones read and how.

use nalgebra::Vector3;
use thiserror::Error;

use super::odl::{Item, Label, OdlError, Value, find};
use crate::geometry::camera::{CahvoreType, CameraError, CameraKind, CameraModel, CameraVectors};

/// Temperatures at or beyond this magnitude are the labels' "no reading" (they print
/// `1e+30`).
pub const NO_READING: f64 = 1e29;

/// A label whose content is not what a MER image label holds.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LabelError {
    /// The ODL text does not parse.
    #[error("{0}")]
    Syntax(#[from] OdlError),
    /// A key is missing or its value is malformed.
    #[error("line {line}: {key}: {message}")]
    Key {
        /// 1-based line (of the group when the key is missing).
        line: usize,
        /// The key, with its group (`GEOMETRIC_CAMERA_MODEL.MODEL_COMPONENT_2`).
        key: String,
        /// What is wrong.
        message: String,
    },
    /// The camera model in the label is not a valid model.
    #[error("line {line}: GEOMETRIC_CAMERA_MODEL: {source}")]
    Camera {
        /// Line of the group.
        line: usize,
        /// Why.
        source: CameraError,
    },
}

impl LabelError {
    /// The line the error names.
    pub fn line(&self) -> usize {
        match self {
            LabelError::Syntax(e) => e.line,
            LabelError::Key { line, .. } | LabelError::Camera { line, .. } => *line,
        }
    }
}

fn key_error(line: usize, key: &str, message: impl Into<String>) -> LabelError {
    LabelError::Key {
        line,
        key: key.to_string(),
        message: message.into(),
    }
}

/// The camera model of a label.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelCamera {
    /// The model (image size from the `IMAGE` object when it is there).
    pub model: CameraModel,
    /// `CALIBRATION_SOURCE_ID`.
    pub calibration_source_id: Option<String>,
    /// `REFERENCE_COORD_SYSTEM_NAME` (e.g. `ROVER_FRAME`).
    pub reference_frame: Option<String>,
    /// `REFERENCE_COORD_SYSTEM_INDEX` (the rover-motion counter the frame belongs to).
    pub reference_index: Vec<i64>,
    /// Line of the group.
    pub line: usize,
}

/// The arm's state at image time.
#[derive(Debug, Clone, PartialEq)]
pub struct IddState {
    /// Joints 1–5 from the encoders, radians (the joint angles used).
    pub encoders_rad: [f64; 5],
    /// Joints 1–5 from the potentiometers, radians, when the label has them.
    pub potentiometers_rad: Option<[f64; 5]>,
    /// `ARTICULATION_DEVICE_MODE` (e.g. `FREE SPACE`).
    pub mode: Option<String>,
    /// Joint temperatures by name, °C (none where the label has no reading).
    pub temperatures_c: Vec<(String, Option<f64>)>,
    /// The gravity vector in the rover frame (as the label gives it).
    pub gravity_rover: Option<[f64; 3]>,
    /// `ARTICULATION_DEV_INSTRUMENT_ID`: the instrument the state refers to.
    pub instrument: Option<String>,
}

/// The onboard estimate of a tool frame in the rover frame.
#[derive(Debug, Clone, PartialEq)]
pub struct ToolPose {
    /// `COORDINATE_SYSTEM_NAME` (e.g. `APXS_FRAME`).
    pub frame: String,
    /// `ORIGIN_OFFSET_VECTOR`, metres.
    pub position_m: [f64; 3],
    /// `ORIGIN_ROTATION_QUATERNION` `(s, x, y, z)`.
    pub quaternion: [f64; 4],
    /// `REFERENCE_COORD_SYSTEM_NAME`.
    pub reference_frame: Option<String>,
}

/// Everything read from one MER image label.
#[derive(Debug, Clone, PartialEq)]
pub struct MerLabel {
    /// `PRODUCT_ID`.
    pub product_id: String,
    /// `PLANET_DAY_NUMBER`.
    pub sol: i64,
    /// `INSTRUMENT_HOST_ID` (`MER1`, `MER2`).
    pub host_id: String,
    /// `INSTRUMENT_ID` (e.g. `FRONT_HAZCAM_LEFT`).
    pub instrument_id: String,
    /// `FRAME_ID` (`LEFT`, `RIGHT`), when given.
    pub frame: Option<String>,
    /// `ROVER_MOTION_COUNTER`.
    pub rover_motion_counter: Vec<i64>,
    /// `ROVER_MOTION_COUNTER_NAME`.
    pub rover_motion_counter_names: Vec<String>,
    /// The camera model.
    pub camera: LabelCamera,
    /// The arm's state, when the label has an `IDD_ARTICULATION_STATE` group.
    pub idd: Option<IddState>,
    /// The onboard tool pose, when the label has an `IDD_COORDINATE_SYSTEM` group.
    pub tool_pose: Option<ToolPose>,
}

/// The rover a MER host id names: `(service name, mission name)`. MER1 is Opportunity
/// (MER-B), MER2 is Spirit (MER-A).
pub fn rover_of_host(host_id: &str) -> Option<(&'static str, &'static str)> {
    match host_id {
        "MER1" => Some(("mer-b", "Opportunity")),
        "MER2" => Some(("mer-a", "Spirit")),
        _ => None,
    }
}

/// The built-in tool a label's IDD frame names.
pub fn tool_of_frame(frame: &str) -> Option<&'static str> {
    match frame {
        "APXS_FRAME" => Some("apxs"),
        "MI_FRAME" => Some("mi"),
        "RAT_FRAME" => Some("rat"),
        "MB_FRAME" => Some("mb"),
        _ => None,
    }
}

fn text<'a>(
    items: &'a [Item],
    group: &str,
    key: &str,
    at: usize,
) -> Result<(&'a str, usize), LabelError> {
    let name = qualified(group, key);
    let (v, line) = find(items, key).ok_or_else(|| key_error(at, &name, "missing"))?;
    v.as_text()
        .map(|t| (t, line))
        .ok_or_else(|| key_error(line, &name, "expected a single value, found a list"))
}

fn qualified(group: &str, key: &str) -> String {
    if group.is_empty() {
        key.to_string()
    } else {
        format!("{group}.{key}")
    }
}

fn number(v: &Value, name: &str) -> Result<f64, LabelError> {
    let t = v
        .as_text()
        .ok_or_else(|| key_error(v.line(), name, "expected a number, found a list"))?;
    let x: f64 = t
        .parse()
        .map_err(|_| key_error(v.line(), name, format!("{t:?} is not a number")))?;
    if x.is_finite() {
        Ok(x)
    } else {
        Err(key_error(v.line(), name, format!("{t} is not finite")))
    }
}

fn list<'a>(
    items: &'a [Item],
    group: &str,
    key: &str,
    at: usize,
) -> Result<(&'a [Value], usize), LabelError> {
    let name = qualified(group, key);
    let (v, line) = find(items, key).ok_or_else(|| key_error(at, &name, "missing"))?;
    match v {
        Value::List { items, .. } => Ok((items.as_slice(), line)),
        _ => Err(key_error(line, &name, "expected a list ( … )")),
    }
}

fn numbers<const N: usize>(
    items: &[Item],
    group: &str,
    key: &str,
    at: usize,
) -> Result<[f64; N], LabelError> {
    let name = qualified(group, key);
    let (vals, line) = list(items, group, key, at)?;
    if vals.len() != N {
        return Err(key_error(
            line,
            &name,
            format!("expected {N} components, found {}", vals.len()),
        ));
    }
    let mut out = [0.0; N];
    for (o, v) in out.iter_mut().zip(vals) {
        *o = number(v, &name)?;
    }
    Ok(out)
}

fn integers(vals: &[Value], name: &str) -> Result<Vec<i64>, LabelError> {
    vals.iter()
        .map(|v| {
            let t = v.as_text().unwrap_or("");
            t.parse::<i64>()
                .map_err(|_| key_error(v.line(), name, format!("{t:?} is not an integer")))
        })
        .collect()
}

fn texts(vals: &[Value]) -> Vec<String> {
    vals.iter()
        .map(|v| v.as_text().unwrap_or("").to_string())
        .collect()
}

fn camera(label: &Label) -> Result<LabelCamera, LabelError> {
    const G: &str = "GEOMETRIC_CAMERA_MODEL";
    let (items, at) = label
        .block(G)
        .ok_or_else(|| key_error(1, G, "the label has no GEOMETRIC_CAMERA_MODEL group"))?;
    let (model_type, type_line) = text(items, G, "MODEL_TYPE", at)?;
    let vec3 = |n: usize| -> Result<Vector3<f64>, LabelError> {
        numbers::<3>(items, G, &format!("MODEL_COMPONENT_{n}"), at).map(Vector3::from)
    };
    let scalar = |n: usize| -> Result<f64, LabelError> {
        let key = format!("MODEL_COMPONENT_{n}");
        let (v, _) =
            find(items, &key).ok_or_else(|| key_error(at, &qualified(G, &key), "missing"))?;
        number(v, &qualified(G, &key))
    };
    let (c, a, h, v) = (vec3(1)?, vec3(2)?, vec3(3)?, vec3(4)?);
    let zero = Vector3::zeros();
    let (kind, o, r, e) = match model_type {
        "CAHV" => (CameraKind::Cahv, a, zero, zero),
        "CAHVOR" => (CameraKind::Cahvor, vec3(5)?, vec3(6)?, zero),
        "CAHVORE" => {
            let t = scalar(8)?;
            let linearity = scalar(9)?;
            let model_type = match t {
                1.0 => CahvoreType::Perspective,
                2.0 => CahvoreType::Fisheye,
                3.0 => CahvoreType::General,
                other => {
                    return Err(key_error(
                        find(items, "MODEL_COMPONENT_8").map_or(at, |(_, l)| l),
                        &qualified(G, "MODEL_COMPONENT_8"),
                        format!("the CAHVORE type must be 1, 2 or 3, found {other}"),
                    ));
                }
            };
            (
                CameraKind::Cahvore {
                    model_type,
                    linearity,
                },
                vec3(5)?,
                vec3(6)?,
                vec3(7)?,
            )
        }
        other => {
            return Err(key_error(
                type_line,
                &qualified(G, "MODEL_TYPE"),
                format!("unknown camera model type {other:?} (CAHV, CAHVOR or CAHVORE)"),
            ));
        }
    };
    let dimensions = label.block("IMAGE").and_then(|(img, _)| {
        let get = |k: &str| {
            find(img, k)
                .and_then(|(v, _)| v.as_text())
                .and_then(|t| t.parse::<u32>().ok())
        };
        Some([get("LINE_SAMPLES")?, get("LINES")?])
    });
    let model = CameraModel::new(
        kind,
        CameraVectors {
            c,
            a,
            h,
            v,
            o,
            r,
            e,
        },
        dimensions,
    )
    .map_err(|source| LabelError::Camera { line: at, source })?;
    let reference_index = match find(items, "REFERENCE_COORD_SYSTEM_INDEX") {
        Some((Value::List { items: vals, .. }, _)) => {
            integers(vals, &qualified(G, "REFERENCE_COORD_SYSTEM_INDEX"))?
        }
        Some((v, _)) => vec![number(v, &qualified(G, "REFERENCE_COORD_SYSTEM_INDEX"))? as i64],
        None => Vec::new(),
    };
    Ok(LabelCamera {
        model,
        calibration_source_id: find(items, "CALIBRATION_SOURCE_ID")
            .and_then(|(v, _)| v.as_text())
            .map(str::to_string),
        reference_frame: find(items, "REFERENCE_COORD_SYSTEM_NAME")
            .and_then(|(v, _)| v.as_text())
            .map(str::to_string),
        reference_index,
        line: at,
    })
}

fn idd(label: &Label) -> Result<Option<IddState>, LabelError> {
    const G: &str = "IDD_ARTICULATION_STATE";
    let Some((items, at)) = label.block(G) else {
        return Ok(None);
    };
    let (angles, line) = list(items, G, "ARTICULATION_DEVICE_ANGLE", at)?;
    let (names, _) = list(items, G, "ARTICULATION_DEVICE_ANGLE_NAME", at)?;
    let names = texts(names);
    let name = qualified(G, "ARTICULATION_DEVICE_ANGLE");
    if names.len() != angles.len() {
        return Err(key_error(
            line,
            &name,
            format!(
                "{} angles but {} names in ARTICULATION_DEVICE_ANGLE_NAME",
                angles.len(),
                names.len()
            ),
        ));
    }
    let pick = |sensor: &str| -> Result<Option<[f64; 5]>, LabelError> {
        let mut out = [None; 5];
        for (v, n) in angles.iter().zip(&names) {
            let Some(j) = n
                .strip_prefix("JOINT ")
                .and_then(|r| r.chars().next())
                .and_then(|c| c.to_digit(10))
            else {
                continue;
            };
            if n.ends_with(sensor) && (1..=5).contains(&j) {
                if let Some(u) = match v {
                    Value::Scalar { unit, .. } => unit.as_deref(),
                    _ => None,
                } && u != "rad"
                {
                    return Err(key_error(
                        v.line(),
                        &name,
                        format!("unit <{u}>, expected <rad>"),
                    ));
                }
                out[j as usize - 1] = Some(number(v, &name)?);
            }
        }
        if out.iter().all(Option::is_none) {
            return Ok(None);
        }
        let mut q = [0.0; 5];
        for (i, x) in out.iter().enumerate() {
            q[i] =
                x.ok_or_else(|| key_error(line, &name, format!("no JOINT {} {sensor}", i + 1)))?;
        }
        Ok(Some(q))
    };
    let encoders_rad = pick("ENCODER")?
        .ok_or_else(|| key_error(line, &name, "no joint encoder angles (JOINT n …-ENCODER)"))?;
    let potentiometers_rad = pick("POTENTIOMETER")?;
    let mut temperatures_c = Vec::new();
    if let (Some((Value::List { items: t, .. }, tline)), Some((Value::List { items: tn, .. }, _))) = (
        find(items, "ARTICULATION_DEVICE_TEMP"),
        find(items, "ARTICULATION_DEVICE_TEMP_NAME"),
    ) {
        let tname = qualified(G, "ARTICULATION_DEVICE_TEMP");
        if t.len() != tn.len() {
            return Err(key_error(
                tline,
                &tname,
                "temperatures and their names differ in count",
            ));
        }
        for (v, n) in t.iter().zip(texts(tn)) {
            let x = number(v, &tname)?;
            temperatures_c.push((n, (x.abs() < NO_READING).then_some(x)));
        }
    }
    let gravity_rover = match find(items, "ARTICULATION_DEV_VECTOR_NAME") {
        Some((v, _)) if v.as_text() == Some("GRAVITY") => {
            Some(numbers::<3>(items, G, "ARTICULATION_DEV_VECTOR", at)?)
        }
        _ => None,
    };
    let text_of = |k: &str| {
        find(items, k)
            .and_then(|(v, _)| v.as_text())
            .map(str::to_string)
    };
    Ok(Some(IddState {
        encoders_rad,
        potentiometers_rad,
        mode: text_of("ARTICULATION_DEVICE_MODE"),
        temperatures_c,
        gravity_rover,
        instrument: text_of("ARTICULATION_DEV_INSTRUMENT_ID"),
    }))
}

fn tool_pose(label: &Label) -> Result<Option<ToolPose>, LabelError> {
    const G: &str = "IDD_COORDINATE_SYSTEM";
    let Some((items, at)) = label.block(G) else {
        return Ok(None);
    };
    let (frame, _) = text(items, G, "COORDINATE_SYSTEM_NAME", at)?;
    Ok(Some(ToolPose {
        frame: frame.to_string(),
        position_m: numbers::<3>(items, G, "ORIGIN_OFFSET_VECTOR", at)?,
        quaternion: numbers::<4>(items, G, "ORIGIN_ROTATION_QUATERNION", at)?,
        reference_frame: find(items, "REFERENCE_COORD_SYSTEM_NAME")
            .and_then(|(v, _)| v.as_text())
            .map(str::to_string),
    }))
}

impl MerLabel {
    /// Read a MER image label (the ODL text; anything after `END` is ignored).
    ///
    /// # Errors
    /// [`LabelError`] naming the line and the key.
    pub fn parse(text_in: &str) -> Result<MerLabel, LabelError> {
        let label = Label::parse(text_in)?;
        let top = label.items.as_slice();
        let (product_id, _) = text(top, "", "PRODUCT_ID", 1)?;
        let (sol_text, sol_line) = text(top, "", "PLANET_DAY_NUMBER", 1)?;
        let sol = sol_text.parse::<i64>().map_err(|_| {
            key_error(
                sol_line,
                "PLANET_DAY_NUMBER",
                format!("{sol_text:?} is not a sol number"),
            )
        })?;
        let (host_id, _) = text(top, "", "INSTRUMENT_HOST_ID", 1)?;
        let (instrument_id, _) = text(top, "", "INSTRUMENT_ID", 1)?;
        let frame = label
            .get("FRAME_ID")
            .and_then(|(v, _)| v.as_text())
            .map(str::to_string);
        let (rover_motion_counter, rover_motion_counter_names) = match (
            label.get("ROVER_MOTION_COUNTER"),
            label.get("ROVER_MOTION_COUNTER_NAME"),
        ) {
            (Some((Value::List { items: c, .. }, _)), names) => (
                integers(c, "ROVER_MOTION_COUNTER")?,
                match names {
                    Some((Value::List { items: n, .. }, _)) => texts(n),
                    _ => Vec::new(),
                },
            ),
            _ => (Vec::new(), Vec::new()),
        };
        Ok(MerLabel {
            product_id: product_id.to_string(),
            sol,
            host_id: host_id.to_string(),
            instrument_id: instrument_id.to_string(),
            frame,
            rover_motion_counter,
            rover_motion_counter_names,
            camera: camera(&label)?,
            idd: idd(&label)?,
            tool_pose: tool_pose(&label)?,
        })
    }
}
