//! `epec check` and `epec placement export`: the integrity of the frozen uplink products
//! in a database file, and the product of one placement, byte for byte as the service
//! answers it (also while the service runs on the file).

use std::io::Write;
use std::path::PathBuf;

use clap::{Args, Subcommand};
use serde_json::json;

use super::{Output, with_service};
use crate::problem::{Category, Problem};

/// `epec check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// SQLite database file.
    #[arg(long, env = "EPEC_DB")]
    pub db: PathBuf,
}

/// The placement subcommands.
#[derive(Debug, Subcommand)]
pub enum PlacementCommand {
    /// Print a placement's frozen uplink product: the exact bytes of `GET
    /// /v1/placements/{id}/uplink-product` (canonical JSON), nothing added.
    Export(ExportArgs),
}

/// `epec placement export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// SQLite database file.
    #[arg(long, env = "EPEC_DB")]
    pub db: PathBuf,
    /// Placement id.
    #[arg(long)]
    pub id: i64,
}

/// Recompute every frozen plan's product and hash. Exit 0 when all match; otherwise a
/// problem `integrity-check-failed` naming each mismatch, exit 2.
///
/// # Errors
/// As above; internal when the file cannot be read.
pub fn run_check(a: &CheckArgs) -> Result<Output, Problem> {
    let report = with_service(&a.db, async |s| s.check_integrity(true).await)?;
    let mismatches: Vec<_> = report
        .mismatches
        .iter()
        .map(|m| json!({"placement_id": m.placement_id, "detail": m.detail}))
        .collect();
    if mismatches.is_empty() {
        return Ok(Output::Json(json!({
            "status": "ok",
            "frozen_plans_checked": report.checked,
        })));
    }
    Err(Problem::new(
        Category::Conflict,
        "integrity-check-failed",
        "Integrity check failed",
        format!(
            "{} of {} frozen plans do not match what was approved; none of them may be uplinked",
            mismatches.len(),
            report.checked
        ),
    )
    .with("frozen_plans_checked", json!(report.checked))
    .with("mismatches", json!(mismatches)))
}

/// Run a placement command.
///
/// # Errors
/// Not found for an unknown placement; conflict `not-approved` before approval.
pub fn run(command: PlacementCommand) -> Result<Output, Problem> {
    match command {
        PlacementCommand::Export(a) => {
            let p = with_service(&a.db, async |s| s.uplink_product(a.id).await)?;
            let mut out = std::io::stdout().lock();
            out.write_all(p.json.as_bytes())
                .and_then(|()| out.flush())
                .map(|()| Output::Done)
                .map_err(|e| Problem::new(Category::Internal, "io", "Output failed", e.to_string()))
        }
    }
}
