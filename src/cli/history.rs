//! `epec history`: the correction history of a rover from a database file, through the
//! same use case as `GET /v1/rovers/{rover}/corrections`, mapped to the same wire type.

use std::path::PathBuf;

use clap::Args;

use super::{Output, parse_list};
use crate::problem::{Category, Problem};
use crate::service::input::CorrectionFilter;

/// Arguments of `epec history`.
#[derive(Debug, Args)]
pub struct HistoryArgs {
    /// SQLite database file of the service (must exist).
    #[arg(long, env = "EPEC_DB")]
    pub db: PathBuf,
    /// Rover name.
    #[arg(long)]
    pub rover: String,
    /// Only vectors anchored near this point: X,Y,Z (m, rover frame). Needs --radius-m.
    #[arg(long, allow_hyphen_values = true, requires = "radius_m")]
    pub near: Option<String>,
    /// Radius around --near, metres.
    #[arg(long, requires = "near")]
    pub radius_m: Option<f64>,
    /// First sol, inclusive.
    #[arg(long)]
    pub sol_min: Option<i64>,
    /// Last sol, inclusive.
    #[arg(long)]
    pub sol_max: Option<i64>,
    /// Only accepted vectors.
    #[arg(long)]
    pub accepted_only: bool,
    /// Page size (1 to 1000, default 100).
    #[arg(long)]
    pub limit: Option<i64>,
    /// The `next_cursor` of the previous page.
    #[arg(long)]
    pub cursor: Option<String>,
}

fn internal(detail: String) -> Problem {
    Problem::new(Category::Internal, "database", "Database failure", detail)
}

/// Run the query.
///
/// # Errors
/// Invalid input for bad arguments or a missing file; not found for an unknown rover.
pub fn run(args: HistoryArgs) -> Result<Output, Problem> {
    let near = match (&args.near, args.radius_m) {
        (Some(text), Some(r)) => {
            let p = parse_list(text, 3, "--near")?;
            Some(([p[0], p[1], p[2]], r))
        }
        _ => None,
    };
    let filter = CorrectionFilter::new(
        near,
        args.accepted_only,
        args.sol_min,
        args.sol_max,
        args.cursor.as_deref(),
        args.limit,
    )?;
    if !args.db.is_file() {
        return Err(Problem::invalid(format!(
            "no database at {}",
            args.db.display()
        )));
    }
    let page = super::with_service(&args.db, async |service| {
        service.corrections(&args.rover, &filter).await
    })?;
    let (items, next) = page;
    let doc = crate::api::correction_page(items, next, filter.near.map(|(p, _)| p));
    serde_json::to_value(doc)
        .map(Output::Json)
        .map_err(|e| internal(e.to_string()))
}
