//! The `epec` command line: argument parsing, JSON output and exit codes.
//!
//! Every command prints one JSON document on stdout and exits 0 on success. Bad input
//! exits 2 and an impossible computation exits 3; both print a JSON problem
//! (`{"type","title","detail",…}`) on stderr. Vector arguments are comma-separated and may
//! start with a minus sign (`--point -1,0.5,0.2`).

mod arm;
mod backup;
mod cache;
mod camera;
mod detect;
mod healthcheck;
mod history;
mod identify;
mod label;
mod log_line;
mod log_writer;
mod placement;
mod pose;
mod report;
mod simulate;
mod stereo;
mod token;
mod waypoint;

use std::io::Write;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use serde_json::Value;

pub use crate::problem::parse_list;
use crate::problem::{Category, Problem};

pub use arm::ArmCommand;
pub use backup::BackupArgs;
pub use cache::{CacheCommand, ObserveArgs};
pub use camera::CameraCommand;
pub use detect::{DetectArgs, ImageArgs};
pub use healthcheck::HealthcheckArgs;
pub use history::HistoryArgs;
pub use identify::IdentifyArgs;
pub use label::LabelCommand;
pub use pose::PoseCommand;
pub use report::ReportCommand;
pub use simulate::SimulateArgs;
pub use stereo::StereoCommand;
pub use token::TokenCommand;
pub use waypoint::WaypointCommand;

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
    /// MER image labels (PDS3): info, check.
    #[command(subcommand)]
    Label(LabelCommand),
    /// Arm tools: fk, ik.
    #[command(subcommand)]
    Arm(ArmCommand),
    /// Record a fiducial observation (point or full-pose) in a database file: stdin is
    /// the body of `POST /v1/rovers/{rover}/observations`, stdout its answer; or, with
    /// `--left` and `--right`, find the fiducial in two image products and record that.
    Observe(ObserveArgs),
    /// Find a fiducial in two image products (MER PDS3, PNG, TIFF) where the arm says it
    /// is, and print the detections (nothing is stored).
    Detect(DetectArgs),
    /// Cached corrections in a database file: create (average the observations of one
    /// arm pose), list, show.
    #[command(subcommand)]
    Cache(CacheCommand),
    /// Which model is wrong: fit the arm model (DH-Tune), the cameras (HIPS-like) or
    /// both to a database file's stored sightings, store the result and print it (the
    /// same as `POST /v1/rovers/{rover}/identifications`).
    Identify(IdentifyArgs),
    /// Waypoint completion by plane crossing: check.
    #[command(subcommand)]
    Waypoint(WaypointCommand),
    /// The EPEC paper's simulation: Table 2 and the locality study.
    Simulate(SimulateArgs),
    /// Run the HTTP service on a SQLite file (created, migrated and seeded on first start).
    Serve(ServeArgs),
    /// Print the OpenAPI document (the committed openapi.yaml is this output).
    Openapi,
    /// Correction history of a rover from a database file (the same query and JSON as
    /// `GET /v1/rovers/{rover}/corrections`).
    History(HistoryArgs),
    /// Operator reports from a database file: degradation (JSON, or JSON and SVG plots
    /// with --out).
    #[command(subcommand)]
    Report(ReportCommand),
    /// A consistent copy of a database file (safe while the service runs), checked.
    Backup(BackupArgs),
    /// Bearer tokens of a database file: create, list, revoke (also while the service
    /// runs on it).
    #[command(subcommand)]
    Token(TokenCommand),
    /// Recompute every approved plan's frozen uplink product and its hash (exit 0 when
    /// all match, 2 naming each plan that does not).
    Check(placement::CheckArgs),
    /// Placements in a database file: export (the frozen uplink product, byte for byte).
    #[command(subcommand)]
    Placement(placement::PlacementCommand),
    /// Ask a running service for its health (exit 0 healthy, 1 not): for container
    /// health checks on machines without curl.
    Healthcheck(HealthcheckArgs),
}

/// Arguments of `epec serve`.
#[derive(Debug, clap::Args)]
pub struct ServeArgs {
    /// SQLite database file.
    #[arg(long, env = "EPEC_DB", default_value = "epec.db")]
    pub db: std::path::PathBuf,
    /// Address to listen on.
    #[arg(long, env = "EPEC_BIND", default_value = "127.0.0.1:8080")]
    pub bind: std::net::SocketAddr,
    /// Largest difference per joint between a verification's joints and the uplinked
    /// plan's, radians.
    #[arg(long, env = "EPEC_TRACKING_TOLERANCE_RAD", default_value_t = crate::service::DEFAULT_TRACKING_TOLERANCE_RAD)]
    pub tracking_tolerance_rad: f64,
    /// When a write is acknowledged: `full` (synced to disk at every commit, survives a
    /// power cut) or `normal` (synced at checkpoints; for scratch databases).
    #[arg(long, env = "EPEC_SYNCHRONOUS", default_value = "full")]
    pub synchronous: crate::store::Durability,
    /// Largest request body, bytes.
    #[arg(long, env = "EPEC_BODY_LIMIT_BYTES", default_value_t = crate::config::BODY_LIMIT_BYTES)]
    pub body_limit_bytes: usize,
    /// Largest body of `POST /v1/rovers/{rover}/observations/from-images`, bytes.
    #[arg(long, env = "EPEC_IMAGE_BODY_LIMIT_BYTES", default_value_t = crate::config::IMAGE_BODY_LIMIT_BYTES)]
    pub image_body_limit_bytes: usize,
    /// Longest a request may take, seconds (then 503 `request-timeout`).
    #[arg(long, env = "EPEC_REQUEST_TIMEOUT_S", default_value_t = 30.0)]
    pub request_timeout_s: f64,
    /// Requests handled at once (more wait for a slot, within the timeout).
    #[arg(long, env = "EPEC_CONCURRENCY", default_value_t = 256)]
    pub concurrency: usize,
    /// Requests a second one token may make, sustained; 0 turns the limit off.
    #[arg(long, env = "EPEC_RATE_LIMIT_PER_S", default_value_t = crate::config::DEFAULT_RATE_PER_S)]
    pub rate_limit_per_s: f64,
    /// Requests one token may make at once above the sustained rate.
    #[arg(long, env = "EPEC_RATE_LIMIT_BURST", default_value_t = crate::config::DEFAULT_RATE_BURST)]
    pub rate_limit_burst: f64,
    /// Requests a second one peer address may make without a valid token, sustained
    /// (then 429); 0 turns the limit off.
    #[arg(long, env = "EPEC_ANONYMOUS_RATE_LIMIT_PER_S", default_value_t = crate::config::DEFAULT_ANONYMOUS_RATE_PER_S)]
    pub anonymous_rate_limit_per_s: f64,
    /// Requests without a valid token one peer address may make at once.
    #[arg(long, env = "EPEC_ANONYMOUS_RATE_LIMIT_BURST", default_value_t = crate::config::DEFAULT_ANONYMOUS_RATE_BURST)]
    pub anonymous_rate_limit_burst: f64,
    /// Refusals without a valid token are audited as one row per peer address, route and
    /// window of this many seconds (1 to 3600), with a count.
    #[arg(long, env = "EPEC_AUDIT_COALESCE_S", default_value_t = crate::config::DEFAULT_AUDIT_COALESCE_S)]
    pub audit_coalesce_s: u64,
    /// Log lines as `text` or `json` (one JSON object a line, with the request id).
    #[arg(long, env = "EPEC_LOG_FORMAT", default_value = "text", value_parser = ["text", "json"])]
    pub log_format: String,
    /// Degradation report: alert when the recent median correction exceeds this, mm.
    #[arg(long, env = "EPEC_REPORT_THRESHOLD_MM", default_value_t = crate::report::degradation::DEFAULT_LEVEL_THRESHOLD_MM)]
    pub report_threshold_mm: f64,
    /// Degradation report: alert when a significant trend is steeper than this, mm per
    /// 100 sols.
    #[arg(long, env = "EPEC_REPORT_TREND_THRESHOLD_MM_PER_100_SOLS", default_value_t = crate::report::degradation::DEFAULT_TREND_THRESHOLD_MM_PER_100_SOLS)]
    pub report_trend_threshold_mm_per_100_sols: f64,
    /// Degradation report: alert when a detected change shifts the magnitude by this, mm.
    #[arg(long, env = "EPEC_REPORT_SHIFT_THRESHOLD_MM", default_value_t = crate::report::degradation::DEFAULT_SHIFT_THRESHOLD_MM)]
    pub report_shift_threshold_mm: f64,
    /// Degradation report: the recent level is the median over this many last sols.
    #[arg(long, env = "EPEC_REPORT_RECENT_SOLS", default_value_t = crate::report::degradation::DEFAULT_RECENT_SOLS)]
    pub report_recent_sols: i64,
    /// Probability that the outlier test flags a good correction vector (1e-9 to 0.1).
    #[arg(long, env = "EPEC_OUTLIER_FALSE_ALARM_PROBABILITY", default_value_t = crate::epec::outlier::DEFAULT_FALSE_ALARM_PROBABILITY)]
    pub outlier_false_alarm_probability: f64,
}

/// What keeps `epec serve`'s log writer running: hold it until the service has stopped;
/// dropping it writes out the lines still held.
pub struct LogGuard(#[allow(dead_code)] Option<log_writer::BatchGuard>);

/// Bytes of lines the log writer holds before it drops new ones (and counts them in
/// `epec_log_lines_dropped_total`): a request never waits for stderr. At the ~200 bytes
/// of a request line this is about 100,000 lines, many seconds of the fastest load
/// measured, against the writer's 10 ms between batches.
const LOG_BUFFER_BYTES: usize = 20 << 20;

/// Set up `epec serve`'s log: `RUST_LOG` or `info`, text (or `json`) lines on stderr,
/// written in batches by a background thread so that no request waits on the terminal or
/// the pipe (when that thread cannot be started, lines are written directly).
pub fn serve_logging(json: bool) -> LogGuard {
    let filter = log_filter(std::env::var("RUST_LOG").ok().as_deref());
    let ansi = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let (writer, guard) = match log_writer::batch_writer(std::io::stderr(), LOG_BUFFER_BYTES) {
        Ok((writer, guard, dropped)) => {
            crate::metrics::watch_log_drops(dropped);
            (log_writer::Sink::Batched(writer), Some(guard))
        }
        Err(_) => (log_writer::Sink::Stderr, None),
    };
    use tracing_subscriber::layer::SubscriberExt;
    use tracing_subscriber::util::SubscriberInitExt;
    // The subscriber's own level is the filter's most verbose one, so that a callsite the
    // filter turns off everywhere is off before it is ever asked about.
    let most = tracing_subscriber::Layer::<tracing_subscriber::Registry>::max_level_hint(&filter)
        .unwrap_or(tracing_subscriber::filter::LevelFilter::TRACE);
    let builder = tracing_subscriber::fmt()
        .with_max_level(most)
        .with_writer(writer);
    let _ = if json {
        builder
            .json()
            .flatten_event(true)
            .finish()
            .with(filter)
            .try_init()
    } else if ansi {
        builder.with_ansi(true).finish().with(filter).try_init()
    } else {
        // The full format's layout, written without its colour machinery.
        builder
            .with_ansi(false)
            .event_format(log_line::PlainLine)
            .fmt_fields(log_line::PlainFields)
            .finish()
            .with(filter)
            .try_init()
    };
    LogGuard(guard)
}

/// The log filter when `RUST_LOG` is unset or unreadable.
pub const DEFAULT_LOG_FILTER: &str = "info,sqlx=warn,tower_http=warn";

/// `epec serve`'s log filter from `RUST_LOG`: comma-separated `level` and `target=level`
/// directives (`info,epec=debug,sqlx=warn`; the longest matching target prefix wins). A
/// value that does not parse is ignored for [`DEFAULT_LOG_FILTER`], as is an unset one.
/// (These are `tracing_subscriber`'s `Targets`: no span or field directives, which spared
/// the build a regular-expression engine.)
pub fn log_filter(rust_log: Option<&str>) -> tracing_subscriber::filter::Targets {
    use tracing_subscriber::filter::{LevelFilter, Targets};
    rust_log
        .and_then(|v| v.parse::<Targets>().ok())
        .or_else(|| DEFAULT_LOG_FILTER.parse().ok())
        // Not reached: the readme test parses the constant.
        .unwrap_or_else(|| Targets::new().with_default(LevelFilter::INFO))
}

/// What `epec serve` runs with, from its arguments; the binary hands it to the HTTP layer
/// (`crate::api::serve`) on [`block_on`].
///
/// # Errors
/// Invalid input for a setting out of range.
pub fn serve_config(args: ServeArgs) -> Result<crate::config::ServeConfig, Problem> {
    if !(args.request_timeout_s.is_finite()
        && args.request_timeout_s > 0.0
        && args.request_timeout_s <= 3600.0)
    {
        return Err(Problem::invalid(format!(
            "--request-timeout-s must be in (0, 3600], got {}",
            args.request_timeout_s
        )));
    }
    let rate_ok = |x: f64| x.is_finite() && x >= 0.0;
    if !(rate_ok(args.rate_limit_per_s)
        && rate_ok(args.rate_limit_burst)
        && args.rate_limit_burst >= 1.0)
    {
        return Err(Problem::invalid(format!(
            "--rate-limit-per-s must be finite and at least 0 (0: no limit), and --rate-limit-burst at least 1; got {} and {}",
            args.rate_limit_per_s, args.rate_limit_burst
        )));
    }
    let anonymous_ok = rate_ok(args.anonymous_rate_limit_per_s)
        && rate_ok(args.anonymous_rate_limit_burst)
        && args.anonymous_rate_limit_burst >= 1.0
        && (1..=3600).contains(&args.audit_coalesce_s);
    if !anonymous_ok {
        return Err(Problem::invalid(format!(
            "--anonymous-rate-limit-per-s must be finite and at least 0, --anonymous-rate-limit-burst at least 1, and --audit-coalesce-s in [1, 3600]; got {}, {} and {}",
            args.anonymous_rate_limit_per_s, args.anonymous_rate_limit_burst, args.audit_coalesce_s
        )));
    }
    if args.concurrency == 0 || args.body_limit_bytes < 1024 || args.image_body_limit_bytes < 1024 {
        return Err(Problem::invalid(
            "--concurrency must be positive, and --body-limit-bytes and --image-body-limit-bytes at least 1024",
        ));
    }
    let limits = crate::config::Limits {
        body_limit_bytes: args.body_limit_bytes,
        image_body_limit_bytes: args.image_body_limit_bytes,
        request_timeout: std::time::Duration::from_secs_f64(args.request_timeout_s),
        concurrency: args.concurrency,
        rate_per_s: args.rate_limit_per_s,
        rate_burst: args.rate_limit_burst,
        anonymous_rate_per_s: args.anonymous_rate_limit_per_s,
        anonymous_rate_burst: args.anonymous_rate_limit_burst,
        audit_coalesce_s: args.audit_coalesce_s,
    };
    let settings = crate::service::ServiceSettings {
        tracking_tolerance_rad: args.tracking_tolerance_rad,
        durability: args.synchronous,
        report: crate::report::degradation::Settings {
            level_threshold_mm: args.report_threshold_mm,
            trend_threshold_mm_per_100_sols: args.report_trend_threshold_mm_per_100_sols,
            shift_threshold_mm: args.report_shift_threshold_mm,
            recent_sols: args.report_recent_sols,
            ..crate::report::degradation::Settings::default()
        },
        outlier_false_alarm_probability: args.outlier_false_alarm_probability,
    }
    .validated()?;
    Ok(crate::config::ServeConfig {
        db: args.db,
        bind: args.bind,
        settings,
        limits,
    })
}

/// Run `work` to its end on a multi-threaded runtime (the service's `serve`).
///
/// # Errors
/// Internal when the runtime cannot start; otherwise what `work` answers.
pub fn block_on(
    work: impl std::future::Future<Output = Result<(), Problem>>,
) -> Result<Output, Problem> {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| Problem::new(Category::Internal, "runtime", "Cannot start", e.to_string()))?;
    runtime.block_on(work)?;
    Ok(Output::Done)
}

/// A command's outcome: a JSON document, text, or output already written (batch modes).
pub enum Output {
    /// Print this on stdout.
    Json(Value),
    /// Print this text on stdout as it is.
    Text(String),
    /// The command wrote its own output.
    Done,
}

/// Exit code for a problem category.
pub fn exit_code(category: Category) -> u8 {
    match category {
        Category::InvalidInput
        | Category::NotFound
        | Category::Conflict
        | Category::TooLarge
        | Category::Unauthenticated
        | Category::Forbidden
        | Category::RateLimited => 2,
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

/// Run a parsed command.
pub fn run(command: Command) -> ExitCode {
    let result = match command {
        Command::Camera(c) => camera::run(c),
        Command::Stereo(c) => stereo::run(c),
        Command::Pose(c) => pose::run(c),
        Command::Arm(c) => arm::run(c),
        Command::Waypoint(c) => waypoint::run(c),
        Command::Observe(a) => cache::run_observe(a),
        Command::Detect(a) => detect::run_detect(a),
        Command::Cache(c) => cache::run(c),
        Command::Identify(a) => identify::run(a),
        Command::Label(c) => label::run(c),
        Command::Simulate(a) => simulate::run_simulate(a),
        // The binary runs these two on the HTTP layer (`crate::api`), which the command
        // line does not reach.
        Command::Serve(_) | Command::Openapi => Err(Problem::new(
            Category::Internal,
            "dispatch",
            "Not a command-line tool",
            "serve and openapi are run by the epec binary",
        )),
        Command::Healthcheck(a) => healthcheck::run(&a),
        Command::History(a) => history::run(a),
        Command::Report(c) => report::run(c),
        Command::Backup(a) => backup::run(&a),
        Command::Token(c) => token::run(c),
        Command::Check(a) => placement::run_check(&a),
        Command::Placement(c) => placement::run(c),
    };
    finish(result)
}

/// Print a command's outcome and give its exit code.
pub fn finish(result: Result<Output, Problem>) -> ExitCode {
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
        Ok(Output::Text(t)) => {
            let mut out = std::io::stdout().lock();
            match out.write_all(t.as_bytes()) {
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

/// Open the service over a database file (created and migrated if missing), run `work`
/// on it in a one-thread runtime, and close the file.
///
/// # Errors
/// Internal when the runtime or the database cannot be set up; else what `work` answers.
pub fn with_service<T>(
    db: &std::path::Path,
    work: impl AsyncFnOnce(&crate::service::Service) -> Result<T, Problem>,
) -> Result<T, Problem> {
    let failed = |d: String| Problem::new(Category::Internal, "database", "Database failure", d);
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| failed(e.to_string()))?;
    runtime.block_on(async {
        let service = crate::service::Service::open(db)
            .await
            .map_err(|e| failed(format!("cannot open {}: {e}", db.display())))?;
        let out = work(&service).await;
        service.store.close().await;
        out
    })
}

/// Own a database file for a write from the command line: the service keeps an index of
/// every stored vector, which a vector written beside it would be missing from. `instead`
/// says what to do while a service owns the file.
///
/// # Errors
/// Conflict (`database-in-use`) while another process holds the file's lock.
pub fn own(db: &std::path::Path, instead: &str) -> Result<crate::store::DbLock, Problem> {
    crate::store::DbLock::acquire(db).map_err(|e| {
        Problem::new(
            Category::Conflict,
            "database-in-use",
            "The database is served by another process",
            format!("{e}; {instead} instead"),
        )
    })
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
