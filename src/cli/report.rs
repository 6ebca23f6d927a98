//! `epec report`: operator reports from a database file, through the same use cases and
//! wire types as the API (`GET /v1/rovers/{rover}/reports/degradation` and its plots).

use std::path::PathBuf;

use clap::{Args, Subcommand};

use super::Output;
use crate::problem::{Category, Problem};
use crate::service::reports::DegradationParams;

/// Reports.
#[derive(Debug, Subcommand)]
pub enum ReportCommand {
    /// Arm and camera degradation: trends, change sols and alerts per cell and overall
    /// (the JSON of `GET /v1/rovers/{rover}/reports/degradation`).
    Degradation(DegradationArgs),
    /// A placement's review page and locality plot, written as files (the pages of
    /// `GET /v1/placements/{id}/review` and `/locality.svg`).
    Review(ReviewArgs),
}

/// Arguments of `epec report review`.
#[derive(Debug, Args)]
pub struct ReviewArgs {
    /// SQLite database file of the service (must exist; not one a running service owns).
    #[arg(long, env = "EPEC_DB")]
    pub db: PathBuf,
    /// Placement id.
    #[arg(long)]
    pub placement: i64,
    /// Directory for `review-ID.html` and `locality-ID.svg` (created when missing).
    #[arg(long)]
    pub out: PathBuf,
}

/// Arguments of `epec report degradation`.
#[derive(Debug, Args)]
pub struct DegradationArgs {
    /// SQLite database file of the service (must exist; not one a running service owns).
    #[arg(long, env = "EPEC_DB")]
    pub db: PathBuf,
    /// Rover name.
    #[arg(long)]
    pub rover: String,
    /// First sol, inclusive.
    #[arg(long)]
    pub sol_min: Option<i64>,
    /// Last sol, inclusive.
    #[arg(long)]
    pub sol_max: Option<i64>,
    /// Cell edge, metres (default 0.05, the store's cells).
    #[arg(long)]
    pub cell_m: Option<f64>,
    /// Alert when the recent median magnitude exceeds this, mm (default 20).
    #[arg(long)]
    pub threshold_mm: Option<f64>,
    /// Alert when a significant trend is steeper than this, mm per 100 sols (default 2).
    #[arg(long)]
    pub trend_threshold_mm_per_100_sols: Option<f64>,
    /// Alert when a detected change shifts the magnitude by at least this, mm (default 1).
    #[arg(long)]
    pub shift_threshold_mm: Option<f64>,
    /// The recent level is the median over this many last sols (default 30).
    #[arg(long)]
    pub recent_sols: Option<i64>,
    /// Only vectors measured with this fiducial.
    #[arg(long)]
    pub tool: Option<String>,
    /// Vectors of every arm-model and stereo-pair version.
    #[arg(long)]
    pub all_versions: bool,
    /// Include every vector, not only the per-sol medians.
    #[arg(long)]
    pub series: bool,
    /// Only this cell (its key); the plot shows it instead of the workspace.
    #[arg(long)]
    pub cell: Option<i64>,
    /// Print the report as JSON (the default without --out).
    #[arg(long, conflicts_with = "out")]
    pub json: bool,
    /// Write degradation.json, degradation.svg and field.svg into this directory
    /// (created when missing) and print their paths.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

fn io_failed(what: &std::path::Path, e: &std::io::Error) -> Problem {
    Problem::new(
        Category::InvalidInput,
        "io",
        "Cannot write",
        format!("cannot write {}: {e}", what.display()),
    )
}

/// Run a report.
///
/// # Errors
/// Invalid input for bad arguments or a missing file; not found for an unknown rover or
/// cell.
pub fn run(command: ReportCommand) -> Result<Output, Problem> {
    let a = match command {
        ReportCommand::Degradation(a) => a,
        ReportCommand::Review(r) => return review(&r),
    };
    if !a.db.is_file() {
        return Err(Problem::invalid(format!(
            "no database at {}",
            a.db.display()
        )));
    }
    let params = DegradationParams {
        sol_min: a.sol_min,
        sol_max: a.sol_max,
        cell_m: a.cell_m,
        threshold_mm: a.threshold_mm,
        trend_threshold_mm_per_100_sols: a.trend_threshold_mm_per_100_sols,
        shift_threshold_mm: a.shift_threshold_mm,
        recent_sols: a.recent_sols,
        tool: a.tool.clone(),
        all_versions: a.all_versions,
        series: a.series,
    };
    let want_plots = a.out.is_some();
    let (mut view, vectors) = super::with_service(&a.db, async |service| {
        let input = params.input(service.report_settings())?;
        let view = service.degradation_report(&a.rover, &input).await?;
        let vectors = if want_plots {
            service.selected_vectors(&a.rover, &input.selection).await?
        } else {
            Vec::new()
        };
        Ok((view, vectors))
    })?;
    let plot = match (&a.out, a.cell) {
        (Some(_), cell) => Some(crate::present::plots::degradation_plot(&view, cell)?),
        (None, _) => None,
    };
    if let Some(key) = a.cell {
        view.report.cells.retain(|c| c.key == key);
    }
    let doc = serde_json::to_value(crate::wire::degradation_response(view))
        .map_err(|e| Problem::new(Category::Internal, "json", "Output failed", e.to_string()))?;
    let Some(dir) = a.out else {
        return Ok(Output::Json(doc));
    };
    std::fs::create_dir_all(&dir).map_err(|e| io_failed(&dir, &e))?;
    let field = crate::present::plots::field_plot(&a.rover, &vectors)?;
    let files = [
        ("degradation.json", format!("{doc}\n")),
        ("degradation.svg", plot.unwrap_or_default()),
        ("field.svg", field),
    ];
    let mut written = Vec::new();
    for (name, text) in files {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|e| io_failed(&path, &e))?;
        written.push(path.display().to_string());
    }
    Ok(Output::Json(serde_json::json!({ "written": written })))
}

/// Write a placement's review page and locality plot.
fn review(a: &ReviewArgs) -> Result<Output, Problem> {
    if !a.db.is_file() {
        return Err(Problem::invalid(format!(
            "no database at {}",
            a.db.display()
        )));
    }
    let review = super::with_service(&a.db, async |service| {
        service.review_view(a.placement).await
    })?;
    let page = crate::present::review::render(&review)?;
    let plot = crate::present::plots::locality_plot(
        &review.placement,
        &review.locality_history,
        review.locality_model.as_ref(),
    )?;
    std::fs::create_dir_all(&a.out).map_err(|e| io_failed(&a.out, &e))?;
    let mut written = Vec::new();
    for (name, text) in [
        (format!("review-{}.html", a.placement), page),
        (format!("locality-{}.svg", a.placement), plot),
    ] {
        let path = a.out.join(name);
        std::fs::write(&path, text).map_err(|e| io_failed(&path, &e))?;
        written.push(path.display().to_string());
    }
    Ok(Output::Json(serde_json::json!({ "written": written })))
}
