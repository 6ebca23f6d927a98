//! `epec stereo triangulate`.

use std::path::PathBuf;

use clap::Subcommand;
use nalgebra::Vector2;
use serde_json::json;

use super::camera::load_model;
use super::{Output, mat3_json, parse_list, vec3_json};
use crate::geometry::stereo::{
    DEFAULT_MIN_CONVERGENCE_RAD, StereoSettings, position_covariance, triangulate_pixels,
};
use crate::problem::Problem;

/// Stereo commands.
#[derive(Debug, Subcommand)]
pub enum StereoCommand {
    /// Triangulate a pixel pair to a rover-frame point.
    Triangulate {
        /// Left-eye camera-model file.
        #[arg(long)]
        left: PathBuf,
        /// Right-eye camera-model file.
        #[arg(long)]
        right: PathBuf,
        /// Left pixel: SAMPLE,LINE.
        #[arg(long, allow_hyphen_values = true)]
        left_pixel: String,
        /// Right pixel: SAMPLE,LINE.
        #[arg(long, allow_hyphen_values = true)]
        right_pixel: String,
        /// Pixel noise σ for the covariance, pixels.
        #[arg(long, default_value_t = 0.5, allow_hyphen_values = true)]
        sigma_px: f64,
        /// Reject ray pairs closer to parallel than this, radians.
        #[arg(long, default_value_t = DEFAULT_MIN_CONVERGENCE_RAD, allow_hyphen_values = true)]
        min_convergence_rad: f64,
    },
}

pub(super) fn run(cmd: StereoCommand) -> Result<Output, Problem> {
    let StereoCommand::Triangulate {
        left,
        right,
        left_pixel,
        right_pixel,
        sigma_px,
        min_convergence_rad,
    } = cmd;
    if !(sigma_px.is_finite() && sigma_px >= 0.0) {
        return Err(Problem::invalid(
            "--sigma-px must be finite and non-negative",
        ));
    }
    let l = load_model(&left)?.model;
    let r = load_model(&right)?.model;
    let lp = Vector2::from_vec(parse_list(&left_pixel, 2, "--left-pixel")?);
    let rp = Vector2::from_vec(parse_list(&right_pixel, 2, "--right-pixel")?);
    let settings = StereoSettings {
        min_convergence_rad,
    };
    let t = triangulate_pixels(&l, &r, &lp, &rp, &settings)?;
    let cov = position_covariance(&l, &r, &lp, &rp, sigma_px, &settings)?;
    Ok(Output::Json(json!({
        "point_m": vec3_json(&t.point_m),
        "ray_gap_m": t.ray_gap_m,
        "convergence_angle_rad": t.convergence_angle_rad,
        "range_left_m": t.range_left_m,
        "range_right_m": t.range_right_m,
        "sigma_px": sigma_px,
        "covariance_m2": mat3_json(&cov),
        "in_image": [l.contains(&lp), r.contains(&rp)],
    })))
}
