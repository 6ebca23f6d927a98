//! `epec backup`: a consistent copy of a database file, safe while the service runs.

use std::path::PathBuf;

use clap::Args;
use serde_json::json;

use super::Output;
use crate::problem::{Category, Problem};

/// Arguments of `epec backup`.
#[derive(Debug, Args)]
pub struct BackupArgs {
    /// The service's SQLite database file.
    #[arg(long, env = "EPEC_DB")]
    pub db: PathBuf,
    /// The copy to write (must not exist).
    #[arg(long)]
    pub out: PathBuf,
}

/// Copy and check.
///
/// # Errors
/// Invalid input for a missing database, conflict for an existing `--out`, internal when
/// the copy fails (exit 1).
pub fn run(args: &BackupArgs) -> Result<Output, Problem> {
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| Problem::new(Category::Internal, "runtime", "Cannot start", e.to_string()))?;
    let report = runtime.block_on(crate::service::backup(&args.db, &args.out))?;
    Ok(Output::Json(json!({
        "db": args.db.display().to_string(),
        "out": report.out.display().to_string(),
        "bytes": report.bytes,
        "integrity_check": report.integrity,
        "observations": report.counts[0],
        "corrections": report.counts[1],
        "placements": report.counts[2],
    })))
}
