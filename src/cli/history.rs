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
    /// `json` (one page), or the whole filtered history from --cursor on as `csv` or
    /// `jsonl` (the API's exports), written as it is read.
    #[arg(long, default_value = "json", value_parser = ["json", "csv", "jsonl"])]
    pub format: String,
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
    let format = crate::wire::HistoryFormat::choose(Some(&args.format), None)?;
    if format != crate::wire::HistoryFormat::Json {
        if args.limit.is_some() {
            return Err(Problem::invalid(
                "an export holds the whole filtered history: --limit pages the JSON answer only",
            ));
        }
        return export(&args, filter, format);
    }
    let page = super::with_service(&args.db, async |service| {
        service.corrections(&args.rover, &filter).await
    })?;
    let (items, next) = page;
    let doc = crate::wire::correction_page(items, next, filter.near.map(|(p, _)| p));
    serde_json::to_value(doc)
        .map(Output::Json)
        .map_err(|e| internal(e.to_string()))
}

/// Write the whole filtered history to stdout, a page at a time.
fn export(
    args: &HistoryArgs,
    filter: CorrectionFilter,
    format: crate::wire::HistoryFormat,
) -> Result<Output, Problem> {
    use crate::wire::{CSV_HEADER, EXPORT_PAGE, HistoryFormat, export_rows, render_rows};
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    let write_failed = |e: std::io::Error| internal(format!("cannot write the export: {e}"));
    if format == HistoryFormat::Csv {
        out.write_all(CSV_HEADER.as_bytes()).map_err(write_failed)?;
    }
    let mut page = CorrectionFilter {
        limit: EXPORT_PAGE,
        ..filter
    };
    super::with_service(&args.db, async |service| {
        loop {
            let (rows, next) = service.export_page(&args.rover, &page).await?;
            let text = render_rows(&export_rows(rows)?, format)?;
            out.write_all(text.as_bytes()).map_err(write_failed)?;
            match next {
                Some(n) => page.after_id = Some(n),
                None => return Ok(()),
            }
        }
    })?;
    out.flush().map_err(write_failed)?;
    Ok(Output::Done)
}
