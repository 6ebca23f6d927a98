//! `epec simulate`: the EPEC paper's simulation (Table 2 and the locality study).

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde_json::{Value, json};

use super::Output;
use crate::epec::locality::LineFit;
use crate::problem::{Category, Problem};
use crate::report::sim_report::{
    correction_field_svg, error_vs_distance_svg, field_csv, markdown_table, samples_csv,
};
use crate::sim::{
    ErrorSet, PAPER_TABLE2, SetResult, SimModels, Stats, TABLE1, error_set, run, target_grid,
};

/// Arguments of `epec simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Error sets: `all` or a comma-separated list of Arm1..3, Cam1..3, All1..3.
    #[arg(long, default_value = "all")]
    pub sets: String,
    /// Members per set.
    #[arg(long, default_value_t = 100)]
    pub members: usize,
    /// RNG seed; the same seed gives the same output.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print JSON instead of the Markdown table.
    #[arg(long)]
    pub json: bool,
    /// Also write JSON, CSV and SVG figures into this directory.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

fn parse_sets(text: &str) -> Result<Vec<ErrorSet>, Problem> {
    if text.trim().eq_ignore_ascii_case("all") {
        return Ok(TABLE1.to_vec());
    }
    text.split(',')
        .map(|n| {
            error_set(n.trim()).ok_or_else(|| {
                Problem::invalid(format!(
                    "unknown error set {:?}; expected all or Arm1..3, Cam1..3, All1..3",
                    n.trim()
                ))
            })
        })
        .collect()
}

fn stats_json(s: &Stats) -> Value {
    json!({"mean": s.mean * 1e3, "sd": s.sd * 1e3})
}

fn fit_json(f: Option<LineFit>, coeff: &str) -> Value {
    match f {
        Some(f) => json!({"intercept_mm": f.intercept, coeff: f.slope, "r2": f.r2}),
        None => Value::Null,
    }
}

/// The JSON document of a run.
pub fn results_json(results: &[SetResult], grid_targets: usize, elapsed_s: f64) -> Value {
    let sets: Vec<Value> = results
        .iter()
        .map(|r| {
            let paper = PAPER_TABLE2.iter().find(|(n, _)| *n == r.set.name).map(|(_, v)| {
                json!({"before_mm": {"mean": v[0], "sd": v[1]}, "after_mm": {"mean": v[2], "sd": v[3]}})
            });
            json!({
                "name": r.set.name,
                "members": r.members,
                "at_target": {
                    "before_mm": stats_json(&r.before_m),
                    "after_mm": stats_json(&r.after_m),
                    "after_two_iterations_mm": stats_json(&r.after_two_m),
                    "members_evaluated": r.before_m.n,
                },
                "locality": {
                    "linear": fit_json(r.linear_mm, "slope_mm_per_m"),
                    "quadratic": fit_json(r.quadratic_mm, "coeff_mm_per_m2"),
                    "samples": r.samples.len(),
                },
                "failed_evaluations": r.failures,
                "paper_table2": paper,
            })
        })
        .collect();
    json!({"sets": sets, "grid_targets": grid_targets, "elapsed_s": elapsed_s})
}

fn io_problem(what: &str, e: impl std::fmt::Display) -> Problem {
    Problem::new(
        Category::InvalidInput,
        "output-failed",
        "Cannot write output",
        format!("{what}: {e}"),
    )
}

pub(super) fn run_simulate(args: SimulateArgs) -> Result<Output, Problem> {
    let sets = parse_sets(&args.sets)?;
    if args.members == 0 || args.members > 100_000 {
        return Err(Problem::invalid("--members must be between 1 and 100000"));
    }
    let start = Instant::now();
    let models = SimModels::mer_b();
    let grid = target_grid(&models);
    if grid.targets.is_empty() {
        return Err(Problem::new(
            Category::Impossible,
            "empty-grid",
            "No simulation targets",
            "no grid target is both reachable and visible",
        ));
    }
    let bar = ProgressBar::with_draw_target(Some(sets.len() as u64), ProgressDrawTarget::hidden());
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} sets")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_message("simulating");
    let terminal = std::io::stderr().is_terminal();
    let results = run(&models, &grid, &sets, args.members, args.seed, |done| {
        // Show the bar only on a terminal and only once the run has taken a second.
        if terminal && start.elapsed().as_secs_f64() > 1.0 && bar.is_hidden() {
            bar.set_draw_target(ProgressDrawTarget::stderr());
        }
        bar.set_position(done as u64);
    });
    bar.finish_and_clear();
    let elapsed_s = start.elapsed().as_secs_f64();
    let doc = results_json(&results, grid.targets.len(), elapsed_s);
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).map_err(|e| io_problem(&dir.display().to_string(), e))?;
        let write = |name: &str, text: &str| {
            let path = dir.join(name);
            std::fs::write(&path, text).map_err(|e| io_problem(&path.display().to_string(), e))
        };
        write(
            "simulation.json",
            &serde_json::to_string_pretty(&doc).unwrap_or_default(),
        )?;
        write("table2.md", &markdown_table(&results))?;
        write("locality_samples.csv", &samples_csv(&results))?;
        write("correction_field.csv", &field_csv(&results, &grid))?;
        for r in &results {
            let name = r.set.name.to_ascii_lowercase();
            error_vs_distance_svg(r, &dir.join(format!("error_vs_distance_{name}.svg")))
                .map_err(|e| io_problem("figure", e))?;
            correction_field_svg(r, &grid, &dir.join(format!("correction_field_{name}.svg")))
                .map_err(|e| io_problem("figure", e))?;
        }
    }
    if args.json {
        Ok(Output::Json(doc))
    } else {
        print!(
            "EPEC simulation: {} grid targets, {} members per set, seed {}, {:.2} s\n\n{}",
            grid.targets.len(),
            args.members,
            args.seed,
            elapsed_s,
            markdown_table(&results)
        );
        Ok(Output::Done)
    }
}
