//! `epec simulate`: the EPEC paper's simulation (Table 2 and the locality study).

use std::borrow::Cow;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::Deserialize;
use serde_json::{Value, json};

use super::arm::ArmSource;
use super::camera::load_model;
use super::{Output, parse_json, read_text, with_service};
use crate::epec::locality::LineFit;
use crate::problem::{Category, Problem};
use crate::report::sim_report::{
    correction_field_svg, error_vs_distance_svg, field_csv, markdown_table, samples_csv,
    seeds_table,
};
use crate::sim::{
    ErrorSet, GridSpec, PAPER_TABLE2, SeedSpread, SetResult, SimModels, Stats, TABLE1,
    disparity_sensitivity_m_per_px, paper_reduction_interval, run, spread_over_seeds,
    target_grid_with,
};

/// Arguments of `epec simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Error sets: `all` or a comma-separated list of Arm1..3, Cam1..3, All1..3 (or of the
    /// names in `--errors`).
    #[arg(long, default_value = "all")]
    pub sets: String,
    /// An error-set file (JSON `{"sets": [{"name", "arm_length_mm", "arm_angle_deg",
    /// "cam_center_mm", "cam_pointing_deg", "cam_image_center_px", "cam_scale_px"}]}`,
    /// σ per parameter class as in the paper's Table 1) instead of the built-in sets.
    #[arg(long)]
    pub errors: Option<PathBuf>,
    /// Gaussian noise on every perceived pixel coordinate, pixels (default 0: exact images,
    /// as the paper's Table 2 reads; 0.3 with --compare, whose sightings carry noise).
    #[arg(long)]
    pub pixel_sigma_px: Option<f64>,
    /// The comparison study instead of Table 2: EPEC (nearest vector), DH-Tune, HIPS and
    /// both from the same sightings, judged by the true error at every grid target.
    #[arg(long)]
    pub compare: bool,
    /// Sightings per member for --compare, spread over the workspace.
    #[arg(long, default_value_t = 12)]
    pub compare_sightings: usize,
    /// Repeat the study over this many seeds (seed, seed+1, …) and report the spread.
    #[arg(long, default_value_t = 1)]
    pub seeds: u64,
    /// The nominal arm model (epec-arm-model/1 JSON) instead of Opportunity's IDD.
    #[arg(long, conflicts_with = "db")]
    pub arm_model: Option<PathBuf>,
    /// The tool that is both the target and the fiducial (default: mi).
    #[arg(long)]
    pub tool: Option<String>,
    /// The nominal left camera (a JPL camera-model file or PDS label); needs --right.
    #[arg(long, requires = "right", conflicts_with = "db")]
    pub left: Option<PathBuf>,
    /// The nominal right camera; needs --left. Errors go in the left eye only.
    #[arg(long, requires = "left", conflicts_with = "db")]
    pub right: Option<PathBuf>,
    /// The target grid (JSON: x_m, y_m as [min, max], z_m, spacing_m, azimuth_rad,
    /// elevation_rad, margin_px; missing fields keep the default plane).
    #[arg(long)]
    pub grid: Option<PathBuf>,
    /// Study a stored rover's current arm model and stereo pair from this database.
    #[arg(long, requires = "rover")]
    pub db: Option<PathBuf>,
    /// The stored rover (with --db).
    #[arg(long, requires = "db")]
    pub rover: Option<String>,
    /// The stored rover's stereo pair (with --db).
    #[arg(long, default_value = "front_hazcam")]
    pub pair: String,
    /// Members per set (default 100; 20 with --compare).
    #[arg(long)]
    pub members: Option<usize>,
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

/// One set of an error-set file; a class left out has no error.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ErrorSetFileEntry {
    name: String,
    #[serde(default)]
    arm_length_mm: f64,
    #[serde(default)]
    arm_angle_deg: f64,
    #[serde(default)]
    cam_center_mm: f64,
    #[serde(default)]
    cam_pointing_deg: f64,
    #[serde(default)]
    cam_image_center_px: f64,
    #[serde(default)]
    cam_scale_px: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ErrorSetFile {
    sets: Vec<ErrorSetFileEntry>,
}

/// Most sets an error-set file may hold.
const MAX_FILE_SETS: usize = 64;

fn load_error_sets(path: &Path) -> Result<Vec<ErrorSet>, Problem> {
    let file: ErrorSetFile = parse_json(&read_text(path)?, &path.display().to_string())?;
    if file.sets.is_empty() || file.sets.len() > MAX_FILE_SETS {
        return Err(Problem::invalid(format!(
            "{}: an error-set file holds 1 to {MAX_FILE_SETS} sets",
            path.display()
        )));
    }
    let mut sets: Vec<ErrorSet> = Vec::with_capacity(file.sets.len());
    for e in file.sets {
        let set = ErrorSet {
            name: Cow::Owned(e.name.trim().to_string()),
            arm_length_mm: e.arm_length_mm,
            arm_angle_deg: e.arm_angle_deg,
            cam_center_mm: e.cam_center_mm,
            cam_pointing_deg: e.cam_pointing_deg,
            cam_image_center_px: e.cam_image_center_px,
            cam_scale_px: e.cam_scale_px,
        };
        set.validate()
            .map_err(|m| Problem::invalid(format!("{}: {m}", path.display())))?;
        if sets.iter().any(|s| s.name.eq_ignore_ascii_case(&set.name)) {
            return Err(Problem::invalid(format!(
                "{}: error set {:?} is given twice",
                path.display(),
                set.name
            )));
        }
        sets.push(set);
    }
    Ok(sets)
}

fn parse_sets(text: &str, available: &[ErrorSet]) -> Result<Vec<ErrorSet>, Problem> {
    if text.trim().eq_ignore_ascii_case("all") {
        return Ok(available.to_vec());
    }
    let names: Vec<&str> = available.iter().map(|s| s.name.as_ref()).collect();
    text.split(',')
        .map(|n| {
            available
                .iter()
                .find(|s| s.name.eq_ignore_ascii_case(n.trim()))
                .cloned()
                .ok_or_else(|| {
                    Problem::invalid(format!(
                        "unknown error set {:?}; expected all or one of {}",
                        n.trim(),
                        names.join(", ")
                    ))
                })
        })
        .collect()
}

/// The grid file: every field optional, the default plane's value where missing.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct GridFile {
    x_m: Option<[f64; 2]>,
    y_m: Option<[f64; 2]>,
    z_m: Option<f64>,
    spacing_m: Option<f64>,
    azimuth_rad: Option<f64>,
    elevation_rad: Option<f64>,
    margin_px: Option<f64>,
}

fn load_grid(path: &Path) -> Result<GridSpec, Problem> {
    let f: GridFile = parse_json(&read_text(path)?, &path.display().to_string())?;
    let d = GridSpec::default();
    let spec = GridSpec {
        x_m: f.x_m.unwrap_or(d.x_m),
        y_m: f.y_m.unwrap_or(d.y_m),
        z_m: f.z_m.unwrap_or(d.z_m),
        spacing_m: f.spacing_m.unwrap_or(d.spacing_m),
        azimuth_rad: f.azimuth_rad.unwrap_or(d.azimuth_rad),
        elevation_rad: f.elevation_rad.unwrap_or(d.elevation_rad),
        margin_px: f.margin_px.unwrap_or(d.margin_px),
    };
    spec.validate()
        .map_err(|m| Problem::invalid(format!("{}: {m}", path.display())))?;
    Ok(spec)
}

/// The nominal models of the run and where they came from.
fn load_models(args: &SimulateArgs) -> Result<(SimModels, Value), Problem> {
    let builtin = SimModels::mer_b();
    let tool = args.tool.clone().unwrap_or_else(|| builtin.tool.clone());
    let invalid = |m: String| Problem::invalid(m);
    if let (Some(db), Some(rover)) = (&args.db, &args.rover) {
        if !db.is_file() {
            return Err(Problem::invalid(format!("no database at {}", db.display())));
        }
        let (models, pair, cams) = with_service(db, async |s| {
            s.current_arm_and_pair(rover, &args.pair).await
        })?;
        let (left, right) = (cams.0.clone(), cams.1.clone());
        let sim = SimModels::new((*models.arm).clone(), &tool, left, right).map_err(invalid)?;
        let source = json!({
            "source": "database",
            "rover": rover,
            "arm_model_version": models.arm_rec.version,
            "stereo_pair": pair.name,
            "stereo_pair_version": pair.version,
            "tool": tool,
        });
        return Ok((sim, source));
    }
    let arm = match &args.arm_model {
        Some(path) => ArmSource {
            rover: None,
            arm_model: Some(path.clone()),
        }
        .load()?,
        None => builtin.arm.clone(),
    };
    let (left, right) = match (&args.left, &args.right) {
        (Some(l), Some(r)) => (load_model(l)?.model, load_model(r)?.model),
        _ => (builtin.left.clone(), builtin.right.clone()),
    };
    let sim = SimModels::new(arm, &tool, left, right).map_err(invalid)?;
    let path = |p: &Option<PathBuf>| p.as_ref().map(|p| p.display().to_string());
    let source = json!({
        "source": if args.arm_model.is_some() || args.left.is_some() { "files" } else { "built-in" },
        "arm_model": path(&args.arm_model).unwrap_or_else(|| "built-in mer-b IDD".into()),
        "left": path(&args.left).unwrap_or_else(|| "built-in CAHV from the mer-b front hazcam".into()),
        "right": path(&args.right).unwrap_or_else(|| "built-in: the left moved 0.10 m along H'".into()),
        "tool": tool,
    });
    Ok((sim, source))
}

fn stats_json(s: &Stats, ci: Option<[f64; 2]>) -> Value {
    json!({
        "mean": s.mean * 1e3,
        "sd": s.sd * 1e3,
        "ci95": ci.map(|[lo, hi]| [lo * 1e3, hi * 1e3]),
    })
}

fn reduction_json(r: f64, ci: Option<[f64; 2]>) -> Value {
    json!({"value": r.is_finite().then_some(r), "ci95": ci})
}

fn spread_json(s: &Stats, scale: f64) -> Value {
    json!({"mean": s.mean * scale, "sd": s.sd * scale})
}

/// The spread over seeds as JSON (millimetres, and reductions as ratios).
pub fn spread_json_doc(spread: &[SeedSpread]) -> Value {
    Value::Array(
        spread
            .iter()
            .map(|s| {
                json!({
                    "name": s.name,
                    "before_mm": spread_json(&s.before_m, 1e3),
                    "after_mm": spread_json(&s.after_m, 1e3),
                    "after_two_iterations_mm": spread_json(&s.after_two_m, 1e3),
                    "reduction": spread_json(&s.reduction, 1.0),
                    "reduction_two_iterations": spread_json(&s.reduction_two, 1.0),
                })
            })
            .collect(),
    )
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
            let paper = PAPER_TABLE2
                .iter()
                .find(|(n, _)| *n == r.set.name)
                .map(|(_, v)| {
                    let (red, ci) = paper_reduction_interval(v);
                    json!({
                        "before_mm": {"mean": v[0], "sd": v[1]},
                        "after_mm": {"mean": v[2], "sd": v[3]},
                        "reduction": {"value": red, "ci95": ci},
                    })
                });
            let iv = &r.intervals;
            json!({
                "name": r.set.name,
                "members": r.members,
                "at_target": {
                    "before_mm": stats_json(&r.before_m, iv.before_m),
                    "after_mm": stats_json(&r.after_m, iv.after_m),
                    "after_two_iterations_mm": stats_json(&r.after_two_m, iv.after_two_m),
                    "reduction": reduction_json(r.reduction(), iv.reduction),
                    "reduction_two_iterations": reduction_json(r.reduction_two(), iv.reduction_two),
                    "members_evaluated": r.before_m.n,
                    "noise_floor_rms_mm": r.noise_floor_rms_m.map(|v| v * 1e3),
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

/// The whole document of a run: the first seed's sets, the settings, and the spread over
/// seeds when there were several.
fn run_document(
    runs: &[Vec<SetResult>],
    run: &RunInfo,
    grid_targets: usize,
    elapsed_s: f64,
) -> Value {
    let mut doc = results_json(runs.first().map_or(&[][..], |r| r), grid_targets, elapsed_s);
    doc["pixel_sigma_px"] = json!(run.pixel_sigma_px);
    doc["seed"] = json!(run.seed);
    doc["seeds"] = json!(runs.len());
    doc["members_per_set"] = json!(run.members);
    doc["models"] = run.models.clone();
    doc["disparity_sensitivity_mm_per_px"] =
        json!(run.disparity_sensitivity_m_per_px.map(|v| v * 1e3));
    if runs.len() > 1 {
        doc["seed_spread"] = spread_json_doc(&spread_over_seeds(runs));
    }
    doc
}

struct RunInfo {
    pixel_sigma_px: f64,
    seed: u64,
    members: usize,
    models: Value,
    disparity_sensitivity_m_per_px: Option<f64>,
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
    let members = args.members.unwrap_or(if args.compare { 20 } else { 100 });
    if members == 0 || members > 100_000 {
        return Err(Problem::invalid("--members must be between 1 and 100000"));
    }
    let pixel_sigma_px = args
        .pixel_sigma_px
        .unwrap_or(if args.compare { 0.3 } else { 0.0 });
    if args.compare && !(1..=200).contains(&args.compare_sightings) {
        return Err(Problem::invalid(
            "--compare-sightings must be between 1 and 200",
        ));
    }
    if args.seeds == 0 || args.seeds > 100 {
        return Err(Problem::invalid("--seeds must be between 1 and 100"));
    }
    if args.seed.checked_add(args.seeds - 1).is_none() {
        return Err(Problem::invalid("--seed plus --seeds overflows"));
    }
    let available = match &args.errors {
        Some(path) => load_error_sets(path)?,
        None => TABLE1.to_vec(),
    };
    let sets = parse_sets(&args.sets, &available)?;
    let spec = match &args.grid {
        Some(path) => load_grid(path)?,
        None => GridSpec::default(),
    };
    let (models, source) = load_models(&args)?;
    let models = models
        .with_pixel_sigma(pixel_sigma_px)
        .map_err(|m| Problem::invalid(format!("--pixel-sigma-px: {m}")))?;
    let start = Instant::now();
    let grid = target_grid_with(&models, &spec);
    if grid.targets.is_empty() {
        return Err(Problem::new(
            Category::Impossible,
            "empty-grid",
            "No simulation targets",
            "no grid target is both reachable by the arm and in view of both cameras",
        ));
    }
    if args.compare {
        return run_compare(&args, &models, &grid, &sets, members, pixel_sigma_px, start);
    }
    let total = sets.len() as u64 * args.seeds;
    let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::hidden());
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} sets")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_message("simulating");
    let terminal = std::io::stderr().is_terminal();
    let mut runs = Vec::with_capacity(args.seeds as usize);
    for k in 0..args.seeds {
        let done_before = k * sets.len() as u64;
        runs.push(run(&models, &grid, &sets, members, args.seed + k, |done| {
            // Show the bar only on a terminal and only once the run has taken a second.
            if terminal && start.elapsed().as_secs_f64() > 1.0 && bar.is_hidden() {
                bar.set_draw_target(ProgressDrawTarget::stderr());
            }
            bar.set_position(done_before + done as u64);
        }));
    }
    bar.finish_and_clear();
    let elapsed_s = start.elapsed().as_secs_f64();
    let info = RunInfo {
        pixel_sigma_px,
        seed: args.seed,
        members,
        models: source,
        disparity_sensitivity_m_per_px: disparity_sensitivity_m_per_px(
            &models,
            &grid.targets[grid.workspace_centre],
        ),
    };
    let doc = run_document(&runs, &info, grid.targets.len(), elapsed_s);
    let results = &runs[0];
    let spread = (runs.len() > 1).then(|| spread_over_seeds(&runs));
    let mut table = markdown_table(results);
    if let Some(s) = &spread {
        table.push('\n');
        table.push_str(&seeds_table(s, runs.len()));
    }
    if let Some(dir) = &args.out {
        let write = out_writer(dir)?;
        write(
            "simulation.json",
            &serde_json::to_string_pretty(&doc).unwrap_or_default(),
        )?;
        write("table2.md", &table)?;
        write("locality_samples.csv", &samples_csv(results))?;
        write("correction_field.csv", &field_csv(results, &grid))?;
        for r in results {
            let name = file_stem(&r.set.name);
            error_vs_distance_svg(r, &dir.join(format!("error_vs_distance_{name}.svg")))
                .map_err(|e| io_problem("figure", e))?;
            correction_field_svg(r, &grid, &dir.join(format!("correction_field_{name}.svg")))
                .map_err(|e| io_problem("figure", e))?;
        }
    }
    if args.json {
        Ok(Output::Json(doc))
    } else {
        let floor = results
            .first()
            .and_then(|r| r.noise_floor_rms_m)
            .map_or(String::new(), |f| {
                format!(", noise floor {:.3} mm RMS", f * 1e3)
            });
        print!(
            "EPEC simulation: {} grid targets, {} members per set, seed {}{}, image noise {} px{}, {:.2} s\n\n{}",
            grid.targets.len(),
            members,
            args.seed,
            if args.seeds > 1 {
                format!(" (and {} more)", args.seeds - 1)
            } else {
                String::new()
            },
            pixel_sigma_px,
            floor,
            elapsed_s,
            table
        );
        Ok(Output::Done)
    }
}

/// `epec simulate --compare`.
fn run_compare(
    args: &SimulateArgs,
    models: &SimModels,
    grid: &crate::sim::Grid,
    sets: &[ErrorSet],
    members: usize,
    pixel_sigma_px: f64,
    start: Instant,
) -> Result<Output, Problem> {
    use crate::sim::compare::compare_set;
    let results: Vec<_> = sets
        .iter()
        .enumerate()
        .map(|(i, s)| {
            compare_set(
                models,
                grid,
                s,
                crate::sim::set_index(s, i),
                members,
                args.compare_sightings,
                pixel_sigma_px,
                args.seed,
            )
        })
        .collect();
    let elapsed_s = start.elapsed().as_secs_f64();
    let doc = json!({
        "compare": results.iter().map(|r| json!({
            "name": r.set.name,
            "members": r.members,
            "sightings": r.sightings,
            "pixel_sigma_px": r.pixel_sigma_px,
            "methods": r.methods.iter().map(|m| json!({
                "method": m.method,
                "error_mm": stats_json(&m.error_m, m.ci95_m),
                "failed_fits": m.failed_fits,
                "samples": m.samples.len(),
            })).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "grid_targets": grid.targets.len(),
        "seed": args.seed,
        "elapsed_s": elapsed_s,
    });
    let table = crate::report::sim_report::compare_table(&results);
    if let Some(dir) = &args.out {
        let write = out_writer(dir)?;
        write(
            "compare.json",
            &serde_json::to_string_pretty(&doc).unwrap_or_default(),
        )?;
        write("compare.md", &table)?;
        for r in &results {
            let path = dir.join(format!("compare_{}.svg", file_stem(&r.set.name)));
            crate::report::sim_report::compare_svg(r, &path)
                .map_err(|e| io_problem("figure", e))?;
        }
    }
    if args.json {
        return Ok(Output::Json(doc));
    }
    print!(
        "EPEC against DH-Tune and HIPS: {} grid targets, {} members per set, {} sightings each at {} px, seed {}, {:.2} s\n\n{}",
        grid.targets.len(),
        members,
        args.compare_sightings,
        pixel_sigma_px,
        args.seed,
        elapsed_s,
        table
    );
    Ok(Output::Done)
}

/// Create `dir` and return a writer of named text files in it (a problem naming the path
/// on failure).
fn out_writer(dir: &Path) -> Result<impl Fn(&str, &str) -> Result<(), Problem> + '_, Problem> {
    std::fs::create_dir_all(dir).map_err(|e| io_problem(&dir.display().to_string(), e))?;
    Ok(move |name: &str, text: &str| {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|e| io_problem(&path.display().to_string(), e))
    })
}

/// A set's name as a file-name part: lower case, anything but letters and digits as `_`.
fn file_stem(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect()
}
