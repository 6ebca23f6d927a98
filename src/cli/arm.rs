//! `epec arm fk | ik`, including the JSON-lines batch mode for ops scripts.

use std::io::{BufRead, BufWriter, Write};
use std::path::PathBuf;

use clap::{Args, Subcommand};
use nalgebra::Vector3;
use serde::Deserialize;
use serde_json::{Value, json};

use super::{Output, mat3_json, parse_list, read_text, vec3_json};
use crate::geometry::kinematics::{ArmModel, IkSettings, IkSolution, IkTarget};
use crate::models::{builtin_rover, parse_arm_model};
use crate::problem::{Category, Problem};

/// Which arm model to use.
#[derive(Debug, Args)]
#[group(required = true, multiple = false)]
pub struct ArmSource {
    /// A built-in rover: mer-a (Spirit) or mer-b (Opportunity).
    #[arg(long)]
    pub rover: Option<String>,
    /// An arm-model JSON file (schema epec-arm-model/1).
    #[arg(long)]
    pub arm_model: Option<PathBuf>,
}

impl ArmSource {
    /// Load the arm.
    ///
    /// # Errors
    /// An invalid-input problem for an unknown rover or a bad file.
    pub fn load(&self) -> Result<ArmModel, Problem> {
        match (&self.rover, &self.arm_model) {
            (Some(r), _) => builtin_rover(r).map(|b| b.arm).ok_or_else(|| {
                Problem::new(
                    Category::InvalidInput,
                    "unknown-rover",
                    "Unknown rover",
                    format!("no built-in rover {r:?}; expected mer-a or mer-b"),
                )
            }),
            (None, Some(path)) => {
                let text = read_text(path)?;
                let (_, model) = parse_arm_model(&text).map_err(|e| {
                    let mut p = Problem::from(e);
                    p.detail = format!("{}: {}", path.display(), p.detail);
                    p
                })?;
                Ok(model)
            }
            (None, None) => Err(Problem::invalid("give --rover or --arm-model")),
        }
    }
}

/// Arm commands.
#[derive(Debug, Subcommand)]
pub enum ArmCommand {
    /// Forward kinematics of a tool.
    Fk {
        #[command(flatten)]
        source: ArmSource,
        /// Tool name (turret, mi, rat, mb, apxs for the MER arms).
        #[arg(long)]
        tool: String,
        /// Joint angles, radians: Q1,Q2,Q3,Q4,Q5.
        #[arg(long, allow_hyphen_values = true)]
        joints: String,
    },
    /// Inverse kinematics of a tool for a target X,Y,Z,AZ,EL.
    Ik {
        #[command(flatten)]
        source: ArmSource,
        /// Tool name.
        #[arg(long)]
        tool: String,
        /// Target: X,Y,Z (m), azimuth, elevation (rad). Not used with --batch.
        #[arg(long, allow_hyphen_values = true, required_unless_present = "batch")]
        target: Option<String>,
        /// Seed joints: keep the seed's branch and return the nearest solution.
        #[arg(long, allow_hyphen_values = true)]
        seed: Option<String>,
        /// List every distinct solution (with --seed: nearest the seed first, each with its
        /// joint change and whether it is in the seed's branch).
        #[arg(long)]
        all: bool,
        /// Read JSON lines `{"target":[5],"seed":[5]}` on stdin; write one line each.
        #[arg(long, conflicts_with_all = ["target", "seed", "all"])]
        batch: bool,
        /// Position tolerance for a solution, metres.
        #[arg(long, default_value_t = 1e-9)]
        position_tolerance_m: f64,
        /// Pointing tolerance for a solution, radians.
        #[arg(long, default_value_t = 1e-9)]
        pointing_tolerance_rad: f64,
    },
}

/// An IK solution as JSON.
pub fn solution_json(s: &IkSolution) -> Value {
    let mut v = json!({
        "joints_rad": s.joints_rad,
        "position_residual_m": s.position_residual_m,
        "pointing_residual_rad": s.pointing_residual_rad,
        "branch": s.branch.label(),
    });
    if let (Some(change), Some(obj)) = (&s.joint_change_rad, v.as_object_mut()) {
        obj.insert("joint_change_rad".into(), json!(change));
    }
    v
}

fn target_from(values: &[f64]) -> IkTarget {
    IkTarget {
        position_m: Vector3::new(values[0], values[1], values[2]),
        azimuth_rad: values[3],
        elevation_rad: values[4],
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BatchLine {
    target: Vec<f64>,
    #[serde(default)]
    seed: Option<Vec<f64>>,
}

fn check_numbers(values: &[f64], n: usize, what: &str) -> Result<(), Problem> {
    if values.len() != n {
        return Err(Problem::invalid(format!(
            "{what} needs {n} numbers, got {}",
            values.len()
        )));
    }
    if !values.iter().all(|x| x.is_finite()) {
        return Err(Problem::invalid(format!("{what} has a non-finite number")));
    }
    Ok(())
}

fn batch_line(
    arm: &ArmModel,
    tool: &str,
    settings: &IkSettings,
    line: &str,
) -> Result<Value, Problem> {
    let input: BatchLine =
        serde_json::from_str(line).map_err(|e| Problem::invalid(format!("batch line: {e}")))?;
    check_numbers(&input.target, 5, "target")?;
    if let Some(s) = &input.seed {
        check_numbers(s, arm.joints().len(), "seed")?;
    }
    let sol = arm.inverse(
        tool,
        &target_from(&input.target),
        input.seed.as_deref(),
        settings,
    )?;
    Ok(solution_json(&sol))
}

pub(super) fn run(cmd: ArmCommand) -> Result<Output, Problem> {
    match cmd {
        ArmCommand::Fk {
            source,
            tool,
            joints,
        } => {
            let arm = source.load()?;
            let q = parse_list(&joints, arm.joints().len(), "--joints")?;
            let pose = arm.forward(&tool, &q)?;
            Ok(Output::Json(json!({
                "position_m": vec3_json(&pose.position_m),
                "rotation": mat3_json(&pose.rotation),
                "azimuth_rad": pose.azimuth_rad,
                "elevation_rad": pose.elevation_rad,
            })))
        }
        ArmCommand::Ik {
            source,
            tool,
            target,
            seed,
            all,
            batch,
            position_tolerance_m,
            pointing_tolerance_rad,
        } => {
            let arm = source.load()?;
            // Fail on an unknown tool before reading any batch input.
            arm.tool(&tool)?;
            let settings = IkSettings {
                position_tolerance_m,
                pointing_tolerance_rad,
                ..IkSettings::default()
            };
            if batch {
                let stdin = std::io::stdin().lock();
                let mut out = BufWriter::new(std::io::stdout().lock());
                let (mut total, mut failed) = (0usize, 0usize);
                for line in stdin.lines() {
                    let line = line.map_err(|e| {
                        Problem::invalid(format!("cannot read standard input: {e}"))
                    })?;
                    if line.trim().is_empty() {
                        continue;
                    }
                    total += 1;
                    let v = match batch_line(&arm, &tool, &settings, &line) {
                        Ok(v) => v,
                        Err(p) => {
                            failed += 1;
                            json!({"error": p.to_json()})
                        }
                    };
                    writeln!(out, "{v}").map_err(|e| {
                        Problem::new(Category::Internal, "io", "Output failed", e.to_string())
                    })?;
                }
                out.flush().map_err(|e| {
                    Problem::new(Category::Internal, "io", "Output failed", e.to_string())
                })?;
                if failed > 0 {
                    // Every line was answered; the exit code says not all succeeded.
                    return Err(Problem::new(
                        Category::Impossible,
                        "batch-incomplete",
                        "Some batch lines failed",
                        format!(
                            "{failed} of {total} lines failed; each has its problem on its own output line"
                        ),
                    )
                    .with("failed", json!(failed))
                    .with("lines", json!(total)));
                }
                return Ok(Output::Done);
            }
            let t = parse_list(target.as_deref().unwrap_or(""), 5, "--target")?;
            let target = target_from(&t);
            let seed = match seed {
                Some(s) => Some(parse_list(&s, arm.joints().len(), "--seed")?),
                None => None,
            };
            if all {
                // With a seed: nearest the seed first, each with its joint change and
                // whether it is in the seed's branch (the one a seeded solve may return).
                let sols = arm.inverse_all_near(&tool, &target, seed.as_deref(), &settings)?;
                let seed_branch = match &seed {
                    Some(s) => Some(arm.branch(&tool, s)?),
                    None => None,
                };
                let solutions: Vec<Value> = sols
                    .iter()
                    .map(|s| {
                        let mut v = solution_json(s);
                        if let (Some(b), Some(obj)) = (&seed_branch, v.as_object_mut()) {
                            obj.insert("in_seed_branch".into(), json!(b.compatible(&s.branch)));
                        }
                        v
                    })
                    .collect();
                let mut out = json!({ "solutions": solutions });
                if let (Some(b), Some(obj)) = (&seed_branch, out.as_object_mut()) {
                    obj.insert("seed_branch".into(), json!(b.label()));
                }
                return Ok(Output::Json(out));
            }
            let sol = arm.inverse(&tool, &target, seed.as_deref(), &settings)?;
            Ok(Output::Json(solution_json(&sol)))
        }
    }
}
