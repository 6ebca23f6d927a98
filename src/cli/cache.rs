//! `epec observe` and `epec cache`: recording an observation (point or full-pose) and
//! caching repeated observations of one arm pose in a database file, with the JSON of
//! the matching API requests on standard input and their answers on standard output.

use std::path::PathBuf;

use clap::{Args, Subcommand};

use super::{Output, own, parse_json, read_stdin, with_service};
use crate::problem::Problem;
use crate::service::input::Actor;
use crate::wire::{CacheRequest, CachedCorrectionList, ObservationRequest};

/// Arguments of `epec observe`.
#[derive(Debug, Args)]
pub struct ObserveArgs {
    /// The service's SQLite database file.
    #[arg(long)]
    pub db: PathBuf,
    /// Rover name.
    #[arg(long)]
    pub rover: String,
    /// Images to find the fiducial in, instead of the JSON on stdin.
    #[command(flatten)]
    pub images: super::detect::ImageArgs,
}

/// Cache commands.
#[derive(Debug, Subcommand)]
pub enum CacheCommand {
    /// Average the accepted observations of one arm pose into a cached correction: stdin
    /// is the body of `POST /v1/rovers/{rover}/cached-corrections`
    /// (`{"fiducial","stereo_pair","joints_rad":[..],"joint_tolerance_rad"?,"comment"?}`).
    Create {
        /// The service's SQLite database file.
        #[arg(long)]
        db: PathBuf,
        /// Rover name.
        #[arg(long)]
        rover: String,
        /// Who caches (kept with the record).
        #[arg(long)]
        actor: String,
    },
    /// A rover's cached corrections.
    List {
        /// The service's SQLite database file.
        #[arg(long)]
        db: PathBuf,
        /// Rover name.
        #[arg(long)]
        rover: String,
    },
    /// One cached correction.
    Show {
        /// The service's SQLite database file.
        #[arg(long)]
        db: PathBuf,
        /// Rover name.
        #[arg(long)]
        rover: String,
        /// Its id.
        #[arg(long)]
        id: i64,
    },
}

fn json(v: impl serde::Serialize) -> Result<Output, Problem> {
    serde_json::to_value(v)
        .map(Output::Json)
        .map_err(|e| crate::service::internal(&e))
}

/// Record an observation from the JSON of `POST /v1/rovers/{rover}/observations`.
///
/// # Errors
/// As the endpoint; conflict while a service owns the file.
pub fn run_observe(a: ObserveArgs) -> Result<Output, Problem> {
    if let Some(input) = a.images.input()? {
        return super::detect::run_observe_images(&a.db, &a.rover, &input);
    }
    let req: ObservationRequest = parse_json(&read_stdin()?, "the observation")?;
    let input = crate::wire::convert::observation(&req)?;
    let _lock = own(
        &a.db,
        &format!(
            "post it to the service (POST /v1/rovers/{}/observations)",
            a.rover
        ),
    )?;
    let recorded = with_service(&a.db, async |s| {
        let audit = crate::store::AuditContext::cli("observation.create", "/v1/observations/{id}");
        s.record_observation(&a.rover, &input, Some(&audit)).await
    })?;
    json(crate::wire::observation_response(recorded)?)
}

/// Run a cache command.
///
/// # Errors
/// As the endpoints; conflict while a service owns the file for `create`.
pub fn run(command: CacheCommand) -> Result<Output, Problem> {
    use crate::wire::{MAX_CACHED_PAGE, cached_response};
    match command {
        CacheCommand::Create { db, rover, actor } => {
            let req: CacheRequest = parse_json(&read_stdin()?, "the cache request")?;
            let actor = Actor::local(&actor, "cached_correction.create")?;
            if let Some(named) = &req.actor
                && named.trim() != actor.name()
            {
                return Err(Problem::invalid(format!(
                    "the request names actor {named:?} but --actor is {:?}",
                    actor.name()
                )));
            }
            let input = crate::wire::cache_input(&req, actor)?;
            let _lock = own(
                &db,
                &format!("post it to the service (POST /v1/rovers/{rover}/cached-corrections)"),
            )?;
            let view = with_service(&db, async |s| s.cache_correction(&rover, &input).await)?;
            json(cached_response(view))
        }
        CacheCommand::List { db, rover } => {
            let items = with_service(&db, async |s| {
                let mut items = Vec::new();
                let mut after = None;
                loop {
                    let (page, next) = s.cached_corrections(&rover, after, MAX_CACHED_PAGE).await?;
                    items.extend(page.into_iter().map(cached_response));
                    match next {
                        Some(n) => after = Some(n),
                        None => return Ok(items),
                    }
                }
            })?;
            json(CachedCorrectionList {
                items,
                next_cursor: None,
            })
        }
        CacheCommand::Show { db, rover, id } => {
            let view = with_service(&db, async |s| s.cached_correction(&rover, id).await)?;
            json(cached_response(view))
        }
    }
}
