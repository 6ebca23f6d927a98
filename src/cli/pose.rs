//! `epec pose average | fit`, reading JSON on standard input.

use clap::Subcommand;
use nalgebra::{Isometry3, IsometryMatrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::Deserialize;
use serde_json::{Value, json};

use super::{Output, parse_json, read_stdin};
use crate::geometry::registration::fit_rigid;
use crate::geometry::se3::{DEFAULT_MEAN_MAX_ITERATIONS, DEFAULT_MEAN_TOLERANCE, se3_mean};
use crate::models::PoseDoc;
use crate::problem::Problem;

/// Pose commands.
#[derive(Debug, Subcommand)]
pub enum PoseCommand {
    /// Average poses on SE(3): stdin `{"poses":[{"rotation":[[..]],"translation_m":[..]}]}`.
    Average {
        /// Stop when the step is below this (rad and m).
        #[arg(long, default_value_t = DEFAULT_MEAN_TOLERANCE)]
        tolerance: f64,
        /// Iteration cap.
        #[arg(long, default_value_t = DEFAULT_MEAN_MAX_ITERATIONS)]
        max_iterations: usize,
    },
    /// Fit a rigid transform: stdin `{"model_points_m":[[..]],"observed_points_m":[[..]]}`.
    Fit,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct AverageInput {
    poses: Vec<PoseDoc>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FitInput {
    model_points_m: Vec<[f64; 3]>,
    observed_points_m: Vec<[f64; 3]>,
}

fn to_quaternion_pose(t: &IsometryMatrix3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        t.translation,
        UnitQuaternion::from_rotation_matrix(&t.rotation),
    )
}

/// A pose as `{"rotation":[[..]],"translation_m":[..]}`.
pub fn pose_json(t: &Isometry3<f64>) -> Value {
    let m = IsometryMatrix3::from_parts(
        Translation3::from(t.translation.vector),
        Rotation3::from(t.rotation),
    );
    let doc = PoseDoc::from_isometry(&m);
    json!({"rotation": doc.rotation, "translation_m": doc.translation_m})
}

pub(super) fn run(cmd: PoseCommand) -> Result<Output, Problem> {
    match cmd {
        PoseCommand::Average {
            tolerance,
            max_iterations,
        } => {
            let input: AverageInput = parse_json(&read_stdin()?, "pose average input")?;
            let poses = input
                .poses
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    p.to_isometry(&format!("poses[{i}]"))
                        .map(|t| to_quaternion_pose(&t))
                })
                .collect::<Result<Vec<_>, String>>()
                .map_err(Problem::invalid)?;
            let mean = se3_mean(&poses, tolerance, max_iterations)?;
            Ok(Output::Json(json!({
                "pose": pose_json(&mean.pose),
                "iterations": mean.iterations,
            })))
        }
        PoseCommand::Fit => {
            let input: FitInput = parse_json(&read_stdin()?, "pose fit input")?;
            let model: Vec<Vector3<f64>> = input
                .model_points_m
                .iter()
                .map(|p| Vector3::from(*p))
                .collect();
            let observed: Vec<Vector3<f64>> = input
                .observed_points_m
                .iter()
                .map(|p| Vector3::from(*p))
                .collect();
            let fit = fit_rigid(&model, &observed)?;
            Ok(Output::Json(json!({
                "pose": pose_json(&fit.observed_from_model),
                "rms_residual_m": fit.rms_residual_m,
                "residuals_m": fit.residuals_m,
            })))
        }
    }
}
