//! The `epec` command line: argument parsing, JSON output and exit codes.
//!
//! Every command prints one JSON document on stdout and exits 0 on success. Bad input
//! exits 2 and an impossible computation exits 3; both print a JSON problem
//! (`{"type","title","detail",…}`) on stderr. Vector arguments are comma-separated and may
//! start with a minus sign (`--point -1,0.5,0.2`).

mod arm;
mod camera;
mod pose;
mod simulate;
mod stereo;

use std::io::Write;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use serde_json::Value;

use crate::problem::{Category, Problem};

pub use arm::ArmCommand;
pub use camera::CameraCommand;
pub use pose::PoseCommand;
pub use simulate::SimulateArgs;
pub use stereo::StereoCommand;

/// EPEC ground tools for planetary rover arms.
#[derive(Debug, Parser)]
#[command(name = "epec", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Camera-model tools: project, unproject, info.
    #[command(subcommand)]
    Camera(CameraCommand),
    /// Stereo tools: triangulate.
    #[command(subcommand)]
    Stereo(StereoCommand),
    /// Pose tools: average, fit.
    #[command(subcommand)]
    Pose(PoseCommand),
    /// Arm tools: fk, ik.
    #[command(subcommand)]
    Arm(ArmCommand),
    /// The EPEC paper's simulation: Table 2 and the locality study.
    Simulate(SimulateArgs),
}

/// A command's outcome: a JSON document, or output already written (batch modes).
pub enum Output {
    /// Print this on stdout.
    Json(Value),
    /// The command wrote its own output.
    Done,
}

/// Exit code for a problem category.
pub fn exit_code(category: Category) -> u8 {
    match category {
        Category::InvalidInput | Category::NotFound | Category::Conflict | Category::TooLarge => 2,
        Category::Impossible => 3,
        Category::Internal => 1,
    }
}

/// Print a problem on stderr and return its exit code.
pub fn report(problem: &Problem) -> ExitCode {
    let mut err = std::io::stderr().lock();
    let _ = writeln!(err, "{}", problem.to_json());
    ExitCode::from(exit_code(problem.category))
}

/// Run a parsed non-service command.
pub fn run(command: Command) -> ExitCode {
    let result = match command {
        Command::Camera(c) => camera::run(c),
        Command::Stereo(c) => stereo::run(c),
        Command::Pose(c) => pose::run(c),
        Command::Arm(c) => arm::run(c),
        Command::Simulate(a) => simulate::run_simulate(a),
    };
    match result {
        Ok(Output::Json(v)) => {
            let mut out = std::io::stdout().lock();
            match writeln!(out, "{v}") {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => report(&Problem::new(
                    Category::Internal,
                    "io",
                    "Output failed",
                    e.to_string(),
                )),
            }
        }
        Ok(Output::Done) => ExitCode::SUCCESS,
        Err(p) => report(&p),
    }
}

/// Turn a clap error into an exit: help and version print normally and exit 0, anything
/// else is a JSON problem with exit 2.
pub fn usage_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    match e.kind() {
        ErrorKind::DisplayHelp
        | ErrorKind::DisplayVersion
        | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            let _ = e.print();
            if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            }
        }
        _ => report(&Problem::new(
            Category::InvalidInput,
            "invalid-usage",
            "Invalid command line",
            e.render().to_string().trim().to_string(),
        )),
    }
}

/// Parse `"x,y,z"` into exactly `n` finite numbers.
///
/// # Errors
/// An invalid-input problem naming `what`.
pub fn parse_list(text: &str, n: usize, what: &str) -> Result<Vec<f64>, Problem> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != n {
        return Err(Problem::invalid(format!(
            "{what} needs {n} comma-separated numbers, got {} in {text:?}",
            parts.len()
        )));
    }
    parts
        .iter()
        .map(|p| {
            let x: f64 = p
                .parse()
                .map_err(|_| Problem::invalid(format!("{what}: {p:?} is not a number")))?;
            if x.is_finite() {
                Ok(x)
            } else {
                Err(Problem::invalid(format!("{what}: {p} is not finite")))
            }
        })
        .collect()
}

/// Read a whole file as text.
///
/// # Errors
/// An invalid-input problem naming the path.
pub fn read_text(path: &std::path::Path) -> Result<String, Problem> {
    std::fs::read_to_string(path)
        .map_err(|e| Problem::invalid(format!("cannot read {}: {e}", path.display())))
}

/// Read all of standard input.
///
/// # Errors
/// An invalid-input problem.
pub fn read_stdin() -> Result<String, Problem> {
    let mut s = String::new();
    std::io::Read::read_to_string(&mut std::io::stdin(), &mut s)
        .map_err(|e| Problem::invalid(format!("cannot read standard input: {e}")))?;
    Ok(s)
}

/// Parse a JSON document of type `T`, as an invalid-input problem on failure.
///
/// # Errors
/// An invalid-input problem with serde's message (which names line and column).
pub fn parse_json<T: serde::de::DeserializeOwned>(text: &str, what: &str) -> Result<T, Problem> {
    serde_json::from_str(text).map_err(|e| Problem::invalid(format!("{what}: {e}")))
}

/// A 3-vector as a JSON array.
pub fn vec3_json(v: &nalgebra::Vector3<f64>) -> Value {
    serde_json::json!([v.x, v.y, v.z])
}

/// A 3×3 matrix as row-major JSON.
pub fn mat3_json(m: &nalgebra::Matrix3<f64>) -> Value {
    serde_json::json!([
        [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
        [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
        [m[(2, 0)], m[(2, 1)], m[(2, 2)]]
    ])
}
