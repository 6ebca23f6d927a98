//! `epec history`: the correction history of a rover from a database file, through the
//! same use case as `GET /v1/rovers/{rover}/corrections`, with the same JSON.

use std::path::PathBuf;

use clap::Args;
use nalgebra::Vector3;
use serde_json::{Value, json};

use super::{Output, parse_list};
use crate::problem::{Category, Problem};
use crate::service::Service;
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
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| internal(e.to_string()))?;
    let page = runtime.block_on(async {
        let service = Service::open(&args.db)
            .await
            .map_err(|e| internal(format!("cannot open {}: {e}", args.db.display())))?;
        let page = service.corrections(&args.rover, &filter).await;
        service.store.close().await;
        page
    })?;
    let (items, next) = page;
    let centre = filter.near.map(|(p, _)| Vector3::from(p));
    let items: Vec<Value> = items
        .into_iter()
        .map(|c| {
            json!({
                "id": c.id,
                "sol": c.sol,
                "location_m": c.location_m,
                "correction_m": c.correction_m,
                "correction_norm_m": c.norm_m,
                "accepted": c.accepted,
                "observation_id": c.observation_id,
                "arm_model_version": c.arm_model_version,
                "stereo_pair": {"name": c.stereo_pair_name, "version": c.stereo_pair_version},
                "cell_key": c.cell_key,
                "created_at": c.created_at,
                "distance_m": centre.map(|p| (Vector3::from(c.location_m) - p).norm()),
            })
        })
        .collect();
    Ok(Output::Json(json!({
        "items": items,
        "next_cursor": next.map(|n| n.to_string()),
    })))
}
