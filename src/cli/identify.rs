//! `epec identify`: which model is wrong, from a database file's stored sightings.

use std::path::PathBuf;

use clap::Args;

use super::{Output, own, with_service};
use crate::problem::Problem;
use crate::service::input::Actor;
use crate::wire::IdentificationRequest;
use crate::wire::{identification_response, identify_input};

/// Arguments of `epec identify`.
#[derive(Debug, Args)]
pub struct IdentifyArgs {
    /// The service's SQLite database file.
    #[arg(long)]
    pub db: PathBuf,
    /// Rover name.
    #[arg(long)]
    pub rover: String,
    /// `arm` (DH-Tune), `camera` (HIPS-like) or `both`.
    #[arg(long)]
    pub model: String,
    /// First sol of the sightings (inclusive).
    #[arg(long)]
    pub sol_min: Option<i64>,
    /// Last sol (inclusive).
    #[arg(long)]
    pub sol_max: Option<i64>,
    /// Multiplies every prior σ (1: the EPEC paper's Table 1 levels).
    #[arg(long)]
    pub prior_scale: Option<f64>,
    /// The stereo pair whose sightings to use.
    #[arg(long, default_value = "front_hazcam")]
    pub pair: String,
    /// Who asks (recorded with the result).
    #[arg(long, default_value = "local")]
    pub actor: String,
    /// Print the whole stored result as JSON (the API's answer) instead of a summary.
    #[arg(long)]
    pub json: bool,
}

/// Run and store an identification.
///
/// # Errors
/// As `POST /v1/rovers/{rover}/identifications`; conflict while a service owns the file.
pub fn run(a: IdentifyArgs) -> Result<Output, Problem> {
    if !a.db.is_file() {
        return Err(Problem::invalid(format!(
            "no database at {}",
            a.db.display()
        )));
    }
    let req = IdentificationRequest {
        model: a.model.clone(),
        sol_min: a.sol_min,
        sol_max: a.sol_max,
        prior_scale: a.prior_scale,
        stereo_pair: Some(a.pair.clone()),
        actor: None,
    };
    let input = identify_input(&req, Actor::local(&a.actor, "identification.create")?)?;
    let _lock = own(
        &a.db,
        &format!(
            "post it to the service (POST /v1/rovers/{}/identifications)",
            a.rover
        ),
    )?;
    let view = with_service(&a.db, async |s| s.identify_models(&a.rover, &input).await)?;
    let doc = identification_response(view);
    if a.json {
        return serde_json::to_value(doc)
            .map(Output::Json)
            .map_err(|e| crate::service::internal(&e));
    }
    let r = &doc.result;
    println!(
        "identification {} of {} ({}; arm model v{}, {} v{}): {} sightings over {} sols\n\n{}\n",
        doc.id,
        doc.rover,
        doc.model,
        doc.arm_model_version,
        doc.stereo_pair.name,
        doc.stereo_pair.version,
        r.sightings,
        r.sols,
        r.diagnosis.summary
    );
    println!("| parameter | delta | standard error | unit |\n|---|---|---|---|");
    for p in &r.parameters {
        println!(
            "| {} | {:.6e} | {:.3e} | {} |",
            p.name, p.delta, p.standard_error, p.unit
        );
    }
    for f in &r.cross_validation_failures {
        println!(
            "\nLeave-one-sol-out: sol {} could not be predicted: {}",
            f.sol, f.reason
        );
    }
    if !r.unidentifiable.is_empty() {
        println!("\nCannot be separated by these sightings:");
        for c in &r.unidentifiable {
            let names: Vec<String> = c
                .parameters
                .iter()
                .map(|l| format!("{} ({:+.2})", l.name, l.loading))
                .collect();
            println!(
                "  singular value {:.3e}: {}",
                c.singular_value,
                names.join(", ")
            );
        }
    }
    Ok(Output::Done)
}
