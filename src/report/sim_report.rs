//! Tables, CSV and SVG figures of a simulation run.
//!
//! The Markdown table sets our at-target figures beside the paper's Table 2; the SVG
//! figures are the paper's error-against-distance plots (Figs 4–13) and the correction
//! field seen from above (Figs 3 and 15).

use std::fmt::Write as _;
use std::path::Path;

use plotters::prelude::*;

use crate::sim::{
    Anchor, Grid, PAPER_TABLE2, SeedSpread, SetResult, Stats, paper_reduction_interval,
};

fn paper(name: &str) -> Option<[f64; 4]> {
    PAPER_TABLE2
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, v)| *v)
}

/// `mean ± sd [lo, hi]` in millimetres from metres.
fn mm_cell(s: &Stats, ci: Option<[f64; 2]>, digits: usize) -> String {
    let ci = ci.map_or(String::new(), |[lo, hi]| {
        format!(" [{:.digits$}, {:.digits$}]", lo * 1e3, hi * 1e3)
    });
    format!("{:.digits$} ± {:.digits$}{ci}", s.mean * 1e3, s.sd * 1e3)
}

/// `r× [lo, hi]`.
fn reduction_cell(r: f64, ci: Option<[f64; 2]>) -> String {
    let ci = ci.map_or(String::new(), |[lo, hi]| format!(" [{lo:.1}, {hi:.1}]"));
    format!("{r:.1}×{ci}")
}

/// The Markdown table: ours beside the paper's Table 2 (mean ± sd over members, with the
/// 95 % bootstrap interval of the mean in brackets), plus the locality fits.
pub fn markdown_table(results: &[SetResult]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "| set | members | before (mm) | after 1 iter. (mm) | reduction | after 2 iter. (mm) | reduction 2 iter. | paper before (mm) | paper after (mm) | paper reduction | linear slope (mm/m, R²) | quadratic coeff. (mm/m², R²) | failed evaluations |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in results {
        let p = paper(&r.set.name);
        let fmt_fit = |f: Option<crate::epec::locality::LineFit>| {
            f.map_or("–".to_string(), |f| {
                format!("{:.1} ({:.2})", f.slope, f.r2)
            })
        };
        let iv = &r.intervals;
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.set.name,
            r.before_m.n,
            mm_cell(&r.before_m, iv.before_m, 2),
            mm_cell(&r.after_m, iv.after_m, 3),
            reduction_cell(r.reduction(), iv.reduction),
            mm_cell(&r.after_two_m, iv.after_two_m, 3),
            reduction_cell(r.reduction_two(), iv.reduction_two),
            p.map_or("–".into(), |p| format!("{} ± {}", p[0], p[1])),
            p.map_or("–".into(), |p| format!("{} ± {}", p[2], p[3])),
            p.map_or("–".into(), |p| {
                let (r, ci) = paper_reduction_interval(&p);
                reduction_cell(r, Some(ci))
            }),
            fmt_fit(r.linear_mm),
            fmt_fit(r.quadratic_mm),
            r.failures,
        );
    }
    out
}

/// The spread of a study repeated over seeds: mean ± sd over seeds of each study's mean.
pub fn seeds_table(spread: &[SeedSpread], seeds: usize) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "Over {seeds} seeds (mean ± sd over seeds of each study's figure):\n\n| set | before (mm) | after 1 iter. (mm) | reduction | after 2 iter. (mm) | reduction 2 iter. |\n|---|---|---|---|---|---|"
    );
    for s in spread {
        let _ = writeln!(
            out,
            "| {} | {:.2} ± {:.2} | {:.3} ± {:.3} | {:.1} ± {:.1}× | {:.3} ± {:.3} | {:.1} ± {:.1}× |",
            s.name,
            s.before_m.mean * 1e3,
            s.before_m.sd * 1e3,
            s.after_m.mean * 1e3,
            s.after_m.sd * 1e3,
            s.reduction.mean,
            s.reduction.sd,
            s.after_two_m.mean * 1e3,
            s.after_two_m.sd * 1e3,
            s.reduction_two.mean,
            s.reduction_two.sd,
        );
    }
    out
}

/// Locality samples as CSV: `set,anchor,member,target,distance_m,error_mm`.
pub fn samples_csv(results: &[SetResult]) -> String {
    let mut out = String::from("set,anchor,member,target,distance_m,error_mm\n");
    for r in results {
        for s in &r.samples {
            let _ = writeln!(
                out,
                "{},{},{},{},{:.6},{:.6}",
                r.set.name,
                s.anchor.name(),
                s.member,
                s.target,
                s.distance_m,
                s.error_m * 1e3
            );
        }
    }
    out
}

/// Member 0's correction field as CSV: `set,x_m,y_m,z_m,cx_mm,cy_mm,cz_mm`.
pub fn field_csv(results: &[SetResult], grid: &Grid) -> String {
    let mut out = String::from("set,x_m,y_m,z_m,cx_mm,cy_mm,cz_mm\n");
    for r in results {
        for (i, c) in &r.field {
            let p = grid.targets[*i].position_m;
            let _ = writeln!(
                out,
                "{},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4}",
                r.set.name,
                p.x,
                p.y,
                p.z,
                c.x * 1e3,
                c.y * 1e3,
                c.z * 1e3
            );
        }
    }
    out
}

/// Why a figure could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot draw {path}: {message}")]
pub struct PlotError {
    /// The file.
    pub path: String,
    /// What went wrong.
    pub message: String,
}

fn plot_err(path: &Path, e: impl std::fmt::Display) -> PlotError {
    PlotError {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// The most points drawn in one scatter plot.
const MAX_SCATTER_POINTS: usize = 4000;

/// Final error against distance from the anchor for one set, with both fits (the fits use
/// every sample; the scatter shows at most 4,000 of them).
///
/// # Errors
/// [`PlotError`] when the file cannot be written.
pub fn error_vs_distance_svg(result: &SetResult, path: &Path) -> Result<(), PlotError> {
    let root = SVGBackend::new(path, (800, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
    let max_d = result
        .samples
        .iter()
        .map(|s| s.distance_m)
        .fold(0.0, f64::max)
        .max(0.01);
    // Clip the vertical axis at the 99th percentile so a few outliers do not flatten it.
    let mut errs: Vec<f64> = result.samples.iter().map(|s| s.error_m * 1e3).collect();
    errs.sort_by(f64::total_cmp);
    let max_e = errs
        .get(((errs.len() as f64) * 0.99) as usize)
        .copied()
        .unwrap_or(1.0)
        .max(1e-3);
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "{}: final error after reusing a correction vs distance",
                result.set.name
            ),
            ("sans-serif", 20),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..max_d * 1.02, 0.0..max_e * 1.05)
        .map_err(|e| plot_err(path, e))?;
    chart
        .configure_mesh()
        .x_desc("distance from where the vector was measured (m)")
        .y_desc("final error (mm)")
        .draw()
        .map_err(|e| plot_err(path, e))?;
    let colours = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
    ];
    // Every sample enters the fits; the scatter shows a deterministic stride of them so a
    // figure stays a few hundred kilobytes.
    let stride = (result.samples.len() / MAX_SCATTER_POINTS).max(1);
    for (anchor, colour) in Anchor::ALL.iter().zip(colours) {
        let pts: Vec<(f64, f64)> = result
            .samples
            .iter()
            .step_by(stride)
            .filter(|s| s.anchor == *anchor && s.error_m * 1e3 <= max_e * 1.05)
            .map(|s| (s.distance_m, s.error_m * 1e3))
            .collect();
        chart
            .draw_series(
                pts.iter()
                    .map(|p| Circle::new(*p, 1, colour.mix(0.35).filled())),
            )
            .map_err(|e| plot_err(path, e))?
            .label(anchor.name())
            .legend(move |(x, y)| Circle::new((x, y), 4, colour.filled()));
    }
    let steps: Vec<f64> = (0..=100).map(|i| max_d * f64::from(i) / 100.0).collect();
    if let Some(f) = result.linear_mm {
        chart
            .draw_series(LineSeries::new(
                steps.iter().map(|d| (*d, f.intercept + f.slope * d)),
                BLACK.stroke_width(2),
            ))
            .map_err(|e| plot_err(path, e))?
            .label(format!(
                "linear: {:.2} + {:.1}·d (R² {:.2})",
                f.intercept, f.slope, f.r2
            ))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
    }
    if let Some(f) = result.quadratic_mm {
        chart
            .draw_series(LineSeries::new(
                steps.iter().map(|d| (*d, f.intercept + f.slope * d * d)),
                RED.stroke_width(2),
            ))
            .map_err(|e| plot_err(path, e))?
            .label(format!(
                "quadratic: {:.2} + {:.1}·d² (R² {:.2})",
                f.intercept, f.slope, f.r2
            ))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(|e| plot_err(path, e))?;
    root.present().map_err(|e| plot_err(path, e))
}

/// Member 0's correction vectors over the grid, seen from above (x forward up the page,
/// y to the right), arrows scaled so the longest is 4 cm on the plot.
///
/// # Errors
/// [`PlotError`] when the file cannot be written.
pub fn correction_field_svg(result: &SetResult, grid: &Grid, path: &Path) -> Result<(), PlotError> {
    let root = SVGBackend::new(path, (700, 640)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
    let (mut ymin, mut ymax, mut xmin, mut xmax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for t in &grid.targets {
        ymin = ymin.min(t.position_m.y);
        ymax = ymax.max(t.position_m.y);
        xmin = xmin.min(t.position_m.x);
        xmax = xmax.max(t.position_m.x);
    }
    let longest = result
        .field
        .iter()
        .map(|(_, c)| c.xy().norm())
        .fold(0.0, f64::max)
        .max(1e-9);
    let scale = 0.04 / longest;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "{}: correction field, member 0 (longest {:.1} mm)",
                result.set.name,
                longest * 1e3
            ),
            ("sans-serif", 20),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d((ymin - 0.06)..(ymax + 0.06), (xmin - 0.06)..(xmax + 0.06))
        .map_err(|e| plot_err(path, e))?;
    chart
        .configure_mesh()
        .x_desc("rover y (m, right)")
        .y_desc("rover x (m, forward)")
        .draw()
        .map_err(|e| plot_err(path, e))?;
    for (i, c) in &result.field {
        let p = grid.targets[*i].position_m;
        let from = (p.y, p.x);
        let to = (p.y + c.y * scale, p.x + c.x * scale);
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![from, to],
                BLUE.stroke_width(1),
            )))
            .map_err(|e| plot_err(path, e))?;
        chart
            .draw_series(std::iter::once(Circle::new(from, 2, BLUE.filled())))
            .map_err(|e| plot_err(path, e))?;
    }
    root.present().map_err(|e| plot_err(path, e))
}

/// The comparison table: per set and method, the mean true error over the grid targets
/// (mean ± sd over members, 95 % bootstrap interval of the mean), mm.
pub fn compare_table(results: &[crate::sim::compare::SetComparison]) -> String {
    let mut out = String::new();
    let methods = crate::sim::compare::METHODS;
    let _ = writeln!(
        out,
        "| set | members | sightings | {} |",
        methods
            .iter()
            .map(|m| format!("{m} (mm)"))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    let _ = writeln!(out, "|---|---|---|{}", "---|".repeat(methods.len()));
    for r in results {
        let cells: Vec<String> = r
            .methods
            .iter()
            .map(|m| {
                let mut cell = mm_cell(&m.error_m, m.ci95_m, 2);
                if m.failed_fits > 0 {
                    cell.push_str(&format!(" ({} failed)", m.failed_fits));
                }
                cell
            })
            .collect();
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} |",
            r.set.name,
            r.members,
            r.sightings,
            cells.join(" | ")
        );
    }
    out
}

/// Error against distance to the nearest sighting, one line per method (mean in 5 cm
/// bins with at least 10 samples).
///
/// # Errors
/// [`PlotError`] when the file cannot be written.
pub fn compare_svg(
    result: &crate::sim::compare::SetComparison,
    path: &Path,
) -> Result<(), PlotError> {
    const BIN_M: f64 = 0.05;
    let root = SVGBackend::new(path, (800, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
    let lines: Vec<(&str, Vec<(f64, f64)>)> = result
        .methods
        .iter()
        .map(|m| {
            let mut bins: Vec<(f64, usize)> = Vec::new();
            for &(d, e) in &m.samples {
                if !d.is_finite() {
                    continue;
                }
                let b = (d / BIN_M) as usize;
                if bins.len() <= b {
                    bins.resize(b + 1, (0.0, 0));
                }
                bins[b].0 += e * 1e3;
                bins[b].1 += 1;
            }
            let pts = bins
                .iter()
                .enumerate()
                .filter(|(_, (_, n))| *n >= 10)
                .map(|(i, (s, n))| ((i as f64 + 0.5) * BIN_M, s / *n as f64))
                .collect();
            (m.method, pts)
        })
        .collect();
    let max_d = lines
        .iter()
        .flat_map(|(_, p)| p.iter().map(|x| x.0))
        .fold(BIN_M, f64::max);
    let max_e = lines
        .iter()
        .flat_map(|(_, p)| p.iter().map(|x| x.1))
        .fold(1e-3, f64::max);
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "{}: true final error against distance to the nearest sighting",
                result.set.name
            ),
            ("sans-serif", 20),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..max_d * 1.05, 0.0..max_e * 1.05)
        .map_err(|e| plot_err(path, e))?;
    chart
        .configure_mesh()
        .x_desc("distance to the nearest sighting (m)")
        .y_desc("mean true error (mm)")
        .draw()
        .map_err(|e| plot_err(path, e))?;
    let colours = [
        RGBColor(120, 120, 120),
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
    ];
    for ((name, pts), colour) in lines.into_iter().zip(colours) {
        chart
            .draw_series(LineSeries::new(pts, colour.stroke_width(2)))
            .map_err(|e| plot_err(path, e))?
            .label(name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| plot_err(path, e))?;
    root.present().map_err(|e| plot_err(path, e))?;
    Ok(())
}
