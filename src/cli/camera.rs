//! `epec camera project | unproject | info`.

use std::path::PathBuf;

use clap::Subcommand;
use nalgebra::{Vector2, Vector3};
use serde_json::json;

use super::{Output, parse_list, read_text, vec3_json};
use crate::geometry::camera::CameraKind;
use crate::geometry::camera_file::ModelFile;
use crate::problem::Problem;

/// Camera-model commands.
#[derive(Debug, Subcommand)]
pub enum CameraCommand {
    /// Project a rover-frame point to a pixel.
    Project {
        /// JPL camera-model file, or a PDS image label.
        #[arg(long)]
        model: PathBuf,
        /// The point, metres: X,Y,Z.
        #[arg(long, allow_hyphen_values = true)]
        point: String,
    },
    /// Unproject a pixel to a ray.
    Unproject {
        /// JPL camera-model file, or a PDS image label.
        #[arg(long)]
        model: PathBuf,
        /// The pixel: SAMPLE,LINE.
        #[arg(long, allow_hyphen_values = true)]
        pixel: String,
    },
    /// Print the model kind, dimensions and internal parameters.
    Info {
        /// JPL camera-model file, or a PDS image label.
        #[arg(long)]
        model: PathBuf,
    },
}

/// Read and parse a camera-model file.
///
/// # Errors
/// An invalid-input problem for an unreadable or malformed file.
pub fn load_model(path: &std::path::Path) -> Result<ModelFile, Problem> {
    let text = read_text(path)?;
    crate::formats::camera_from_text(&text).map_err(|e| {
        let mut p = Problem::from(e);
        p.detail = format!("{}: {}", path.display(), p.detail);
        p
    })
}

pub(super) fn run(cmd: CameraCommand) -> Result<Output, Problem> {
    match cmd {
        CameraCommand::Project { model, point } => {
            let cam = load_model(&model)?.model;
            let p = Vector3::from_vec(parse_list(&point, 3, "--point")?);
            let proj = cam.project(&p)?;
            let j = proj.jacobian_px_per_m;
            Ok(Output::Json(json!({
                "pixel": [proj.pixel.x, proj.pixel.y],
                "range_m": proj.range_m,
                "jacobian_px_per_m": [[j[(0, 0)], j[(0, 1)], j[(0, 2)]], [j[(1, 0)], j[(1, 1)], j[(1, 2)]]],
                "in_image": cam.contains(&proj.pixel),
            })))
        }
        CameraCommand::Unproject { model, pixel } => {
            let cam = load_model(&model)?.model;
            let px = Vector2::from_vec(parse_list(&pixel, 2, "--pixel")?);
            let ray = cam.unproject(&px)?;
            Ok(Output::Json(json!({
                "origin_m": vec3_json(&ray.origin_m),
                "direction": vec3_json(&ray.direction),
                "in_image": cam.contains(&px),
            })))
        }
        CameraCommand::Info { model } => {
            let file = load_model(&model)?;
            let cam = &file.model;
            let ip = cam.internal();
            let (model_type, linearity) = match cam.kind() {
                CameraKind::Cahvore {
                    model_type,
                    linearity,
                } => (Some(model_type.code()), Some(linearity)),
                _ => (None, None),
            };
            Ok(Output::Json(json!({
                "kind": cam.kind().name(),
                "cahvore_type": model_type,
                "linearity": linearity,
                "dimensions_px": cam.dimensions_px(),
                "hs_px": ip.hs_px,
                "hc_px": ip.hc_px,
                "vs_px": ip.vs_px,
                "vc_px": ip.vc_px,
                "h_prime": vec3_json(&ip.h_prime),
                "v_prime": vec3_json(&ip.v_prime),
                "theta_rad": ip.theta_rad,
                "center_m": vec3_json(&cam.center_m()),
                "axis_length": cam.vectors().a.norm(),
                "distortion_axis_length": (cam.kind() != CameraKind::Cahv).then(|| cam.vectors().o.norm()),
                "range_m_meaning": cam.range_meaning(),
                "warnings": cam.unit_warnings(),
                "comments": file.comments,
            })))
        }
    }
}
