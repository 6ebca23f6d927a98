//! `epec waypoint check`: waypoint completion by plane crossing, reading the JSON of
//! `POST /v1/waypoints/check` on standard input and printing its answer.

use clap::Subcommand;

use super::{Output, parse_json, read_stdin};
use crate::problem::{Category, Problem};
use crate::wire::waypoints::{WaypointCheckRequest, check};

/// Waypoint commands.
#[derive(Debug, Subcommand)]
pub enum WaypointCommand {
    /// When each waypoint was achieved: stdin `{"waypoints":[{"position_m":[..],
    /// "rotation_tolerance_rad":r?}],"start_m":[..],"consecutive":N,
    /// "measurements":[{"position_m":[..],"rotation":[[..]]?}]}`; prints
    /// `{"waypoints":[{"achieved":bool,"measurement_index":i|null}]}`.
    Check,
}

/// Run a waypoint command.
///
/// # Errors
/// Invalid input for JSON that does not parse or values out of range.
pub fn run(command: WaypointCommand) -> Result<Output, Problem> {
    let WaypointCommand::Check = command;
    let req: WaypointCheckRequest = parse_json(&read_stdin()?, "the waypoint check")?;
    let answer = check(&req)?;
    serde_json::to_value(answer)
        .map(Output::Json)
        .map_err(|e| Problem::new(Category::Internal, "json", "Output failed", e.to_string()))
}
