//! `epec label info | check`: what a MER image label says, and how its arm state agrees
//! with the built-in arm.

use std::path::PathBuf;

use clap::Subcommand;
use nalgebra::Vector3;
use serde_json::{Value, json};

use super::{Output, read_text, vec3_json};
use crate::formats::mer_label::{MerLabel, rover_of_host, tool_of_frame};
use crate::problem::{Category, Problem};

/// Label commands.
#[derive(Debug, Subcommand)]
pub enum LabelCommand {
    /// Print what the label says: product, sol, rover, instrument, eye, rover-motion
    /// counter, camera model, the arm's encoders and potentiometers, temperatures,
    /// gravity and the onboard tool pose.
    Info {
        /// The label file (a detached `.lbl`, or the ODL header of an image).
        file: PathBuf,
    },
    /// Forward kinematics of the built-in arm at the label's encoder angles, against the
    /// label's onboard tool pose.
    Check {
        /// The label file.
        file: PathBuf,
    },
    /// Store an observation from the two images' labels and the fiducial's pixels in a
    /// database file (as `POST /v1/rovers/{rover}/observations/from-labels`; refused while
    /// a service owns the file: post to it instead).
    Observe(ObserveArgs),
}

/// Arguments of `epec label observe`.
#[derive(Debug, clap::Args)]
pub struct ObserveArgs {
    /// The service's SQLite database file.
    #[arg(long, env = "EPEC_DB")]
    pub db: PathBuf,
    /// Rover name.
    #[arg(long)]
    pub rover: String,
    /// The left image's label.
    #[arg(long)]
    pub left_label: PathBuf,
    /// The right image's label.
    #[arg(long)]
    pub right_label: PathBuf,
    /// The tool frame that is the fiducial.
    #[arg(long)]
    pub fiducial: String,
    /// The fiducial in the left image: SAMPLE,LINE.
    #[arg(long, allow_hyphen_values = true)]
    pub left_pixel: String,
    /// The fiducial in the right image: SAMPLE,LINE.
    #[arg(long, allow_hyphen_values = true)]
    pub right_pixel: String,
}

fn observe(a: ObserveArgs) -> Result<Output, Problem> {
    use crate::service::input::Pixel;
    let px = |text: &str, name: &str| -> Result<Pixel, Problem> {
        let v = super::parse_list(text, 2, name)?;
        Pixel::new(&[v[0], v[1]], name)
    };
    let input = crate::service::labels::LabelObservationInput {
        left: load_label(&a.left_label)?,
        right: load_label(&a.right_label)?,
        fiducial: a.fiducial.clone(),
        left_pixel: px(&a.left_pixel, "--left-pixel")?,
        right_pixel: px(&a.right_pixel, "--right-pixel")?,
    };
    // The service keeps an index of every stored vector: a vector written beside a
    // running service would be missing from it. Own the file for the write.
    let _lock = super::own(
        &a.db,
        &format!(
            "post the labels to the service (POST /v1/rovers/{}/observations/from-labels)",
            a.rover
        ),
    )?;
    let recorded = super::with_service(&a.db, async |service| {
        let audit = crate::store::AuditContext::cli(
            "observation.create_from_labels",
            "/v1/observations/{id}",
        );
        service
            .record_from_labels(&a.rover, &input, Some(&audit))
            .await
    })?;
    let doc = crate::wire::observation_response(recorded)?;
    serde_json::to_value(doc)
        .map(Output::Json)
        .map_err(|e| crate::service::internal(&e))
}

/// Read and parse a label file.
///
/// # Errors
/// Invalid input naming the file, the line and the key.
pub fn load_label(path: &std::path::Path) -> Result<MerLabel, Problem> {
    let text = read_text(path)?;
    MerLabel::parse(&text).map_err(|e| {
        let mut p = Problem::from(e);
        p.detail = format!("{}: {}", path.display(), p.detail);
        p
    })
}

/// The label as JSON (the `label info` document).
pub fn label_json(l: &MerLabel) -> Value {
    let cam = &l.camera.model;
    let v = cam.vectors();
    let rover = rover_of_host(&l.host_id);
    json!({
        "product_id": l.product_id,
        "sol": l.sol,
        "instrument_host_id": l.host_id,
        "rover": rover.map(|r| r.0),
        "rover_name": rover.map(|r| r.1),
        "instrument_id": l.instrument_id,
        "frame": l.frame,
        "rover_motion_counter": l.rover_motion_counter,
        "rover_motion_counter_names": l.rover_motion_counter_names,
        "camera": {
            "kind": cam.kind().name(),
            "cahvore_type": match cam.kind() {
                crate::geometry::camera::CameraKind::Cahvore { model_type, .. } => Some(model_type.code()),
                _ => None,
            },
            "linearity": match cam.kind() {
                crate::geometry::camera::CameraKind::Cahvore { linearity, .. } => Some(linearity),
                _ => None,
            },
            "c": vec3_json(&v.c), "a": vec3_json(&v.a), "h": vec3_json(&v.h), "v": vec3_json(&v.v),
            "o": vec3_json(&v.o), "r": vec3_json(&v.r), "e": vec3_json(&v.e),
            "dimensions_px": cam.dimensions_px(),
            "calibration_source_id": l.camera.calibration_source_id,
            "reference_frame": l.camera.reference_frame,
            "reference_index": l.camera.reference_index,
        },
        "idd": l.idd.as_ref().map(|s| json!({
            "encoders_rad": s.encoders_rad,
            "potentiometers_rad": s.potentiometers_rad,
            "mode": s.mode,
            "temperatures_c": s.temperatures_c.iter().map(|(n, t)| json!({"name": n, "value_c": t})).collect::<Vec<_>>(),
            "gravity_rover": s.gravity_rover,
            "instrument": s.instrument,
        })),
        "tool_pose": l.tool_pose.as_ref().map(|p| json!({
            "frame": p.frame,
            "tool": tool_of_frame(&p.frame),
            "position_m": p.position_m,
            "quaternion": p.quaternion,
            "reference_frame": p.reference_frame,
        })),
    })
}

fn impossible(slug: &'static str, detail: String) -> Problem {
    Problem::new(
        Category::Impossible,
        slug,
        "Label cannot be checked",
        detail,
    )
}

pub(super) fn run(cmd: LabelCommand) -> Result<Output, Problem> {
    match cmd {
        LabelCommand::Info { file } => Ok(Output::Json(label_json(&load_label(&file)?))),
        LabelCommand::Observe(a) => observe(a),
        LabelCommand::Check { file } => {
            let l = load_label(&file)?;
            let (rover, _) = rover_of_host(&l.host_id).ok_or_else(|| {
                impossible(
                    "unknown-rover",
                    format!("no built-in arm for host {:?}", l.host_id),
                )
            })?;
            let idd = l.idd.as_ref().ok_or_else(|| {
                impossible(
                    "no-arm-state",
                    "the label has no IDD_ARTICULATION_STATE".into(),
                )
            })?;
            let pose = l.tool_pose.as_ref().ok_or_else(|| {
                impossible(
                    "no-tool-pose",
                    "the label has no IDD_COORDINATE_SYSTEM".into(),
                )
            })?;
            let tool = tool_of_frame(&pose.frame).ok_or_else(|| {
                impossible(
                    "unknown-tool-frame",
                    format!("no built-in tool for the frame {:?}", pose.frame),
                )
            })?;
            let arm = crate::models::builtin_rover(rover)
                .ok_or_else(|| impossible("unknown-rover", format!("no built-in rover {rover}")))?
                .arm;
            let fk = arm.forward(tool, &idd.encoders_rad)?;
            let onboard = Vector3::from(pose.position_m);
            // Onboard minus kinematic: what the flight software's estimate adds to the
            // nominal model (its droop compensation above all).
            let diff = onboard - fk.position_m;
            Ok(Output::Json(json!({
                "product_id": l.product_id,
                "sol": l.sol,
                "rover": rover,
                "tool": tool,
                "joints_rad": idd.encoders_rad,
                "kinematic_position_m": vec3_json(&fk.position_m),
                "onboard_position_m": pose.position_m,
                "onboard_minus_kinematic_m": vec3_json(&diff),
                "distance_m": diff.norm(),
            })))
        }
    }
}
