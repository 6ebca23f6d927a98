//! SVG plots for operators: degradation over sols, the stored correction field, and a
//! plan's predicted error against distance. Each returns the SVG text (800 px wide).

use plotters::prelude::*;

use super::degradation::{Group, Trend};

/// A plot that could not be drawn.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("plot failed: {0}")]
pub struct PlotError(pub String);

fn err(e: impl std::fmt::Display) -> PlotError {
    PlotError(e.to_string())
}

/// Plot width, pixels (readable at 800 px, the size the review page shows them).
pub const WIDTH_PX: u32 = 800;

/// Text a caption may hold: letters, digits and plain punctuation (names come from
/// users; the SVG is embedded in HTML).
pub fn caption_safe(text: &str) -> String {
    text.chars()
        .map(|c| {
            if c.is_alphanumeric() || " .,:;()+-_/%=#".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// A chart of these plots: metres, millimetres or sols on both axes.
type Chart<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// The legend, top left on a pale box.
fn legend<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>) -> Result<(), PlotError> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(err)
}

/// `lo..hi` widened by 5 % (and to a unit when flat).
fn padded(lo: f64, hi: f64) -> std::ops::Range<f64> {
    if !(lo.is_finite() && hi.is_finite()) {
        return 0.0..1.0;
    }
    let span = (hi - lo).max(1e-9);
    if span < 1e-6 {
        return (lo - 0.5)..(hi + 0.5);
    }
    (lo - 0.05 * span)..(hi + 0.05 * span)
}

/// The trend line and its band at sol `x`: `(line, low, high)`, pivoting the interval's
/// slopes about the line at the middle sol.
fn trend_at(t: &Trend, first: f64, pivot: f64, x: f64) -> Option<(f64, f64, f64)> {
    let slope = t.slope_mm_per_100_sols? / 100.0;
    let [lo, hi] = t.ci_mm_per_100_sols?;
    let y0 = t.intercept_mm?;
    let line = |x: f64| y0 + slope * (x - first);
    let yp = line(pivot);
    let a = yp + lo / 100.0 * (x - pivot);
    let b = yp + hi / 100.0 * (x - pivot);
    Some((line(x), a.min(b), a.max(b)))
}

/// Magnitude and each component of the correction against sol: the vectors (with the
/// series) and per-sol medians, the Theil–Sen line with its 95 % band, and the change sol.
///
/// # Errors
/// [`PlotError`] when drawing fails.
pub fn degradation_svg(title: &str, g: &Group) -> Result<String, PlotError> {
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (WIDTH_PX, 1100)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (head, body) = root.split_vertically(40);
        head.draw_text(
            &caption_safe(title),
            &("sans-serif", 20).into_font().color(&BLACK),
            (12, 10),
        )
        .map_err(err)?;
        let panels = body.split_evenly((4, 1));
        let names = [
            "magnitude (mm)",
            "x component (mm)",
            "y component (mm)",
            "z component (mm)",
        ];
        let [first, last] = g.sol_range.unwrap_or([0, 1]);
        let (x0, x1) = (first as f64, (last as f64).max(first as f64 + 1.0));
        let pivot = 0.5 * (x0 + x1);
        for (i, (panel, name)) in panels.iter().zip(names).enumerate() {
            // Panel 0 is the magnitude, panels 1–3 the components.
            let pick = |magnitude: f64, components: &[f64; 3]| {
                if i == 0 { magnitude } else { components[i - 1] }
            };
            let medians: Vec<(f64, f64)> = g
                .per_sol
                .iter()
                .map(|m| (m.sol as f64, pick(m.magnitude_mm, &m.components_mm)))
                .collect();
            let points: Vec<(f64, f64)> = g
                .series
                .iter()
                .flatten()
                .map(|p| (p.sol as f64, pick(p.magnitude_mm, &p.components_mm)))
                .collect();
            let trend = if i == 0 {
                &g.trend
            } else {
                &g.component_trends[i - 1]
            };
            let band: Vec<(f64, f64, f64, f64)> = (0..=50)
                .filter_map(|k| {
                    let x = x0 + (x1 - x0) * f64::from(k) / 50.0;
                    trend_at(trend, x0, pivot, x).map(|(l, a, b)| (x, l, a, b))
                })
                .collect();
            let ys = medians
                .iter()
                .chain(&points)
                .map(|p| p.1)
                .chain(band.iter().flat_map(|b| [b.2, b.3]));
            let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
                (a.min(y), b.max(y))
            });
            let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
            let mut chart = ChartBuilder::on(panel)
                .margin(10)
                .x_label_area_size(36)
                .y_label_area_size(64)
                .build_cartesian_2d(padded(x0, x1), padded(lo, hi))
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc("sol")
                .y_desc(name)
                .draw()
                .map_err(err)?;
            if band.len() > 1 {
                let mut polygon: Vec<(f64, f64)> = band.iter().map(|b| (b.0, b.3)).collect();
                polygon.extend(band.iter().rev().map(|b| (b.0, b.2)));
                chart
                    .draw_series(std::iter::once(Polygon::new(
                        polygon,
                        RGBColor(255, 127, 14).mix(0.2).filled(),
                    )))
                    .map_err(err)?;
            }
            chart
                .draw_series(
                    points
                        .iter()
                        .map(|p| Circle::new(*p, 1, RGBColor(120, 120, 120).mix(0.4).filled())),
                )
                .map_err(err)?;
            chart
                .draw_series(
                    medians
                        .iter()
                        .map(|p| Circle::new(*p, 2, RGBColor(31, 119, 180).filled())),
                )
                .map_err(err)?
                .label("per-sol median")
                .legend(|(x, y)| Circle::new((x, y), 3, RGBColor(31, 119, 180).filled()));
            if band.len() > 1 {
                let label = match (trend.slope_mm_per_100_sols, trend.ci_mm_per_100_sols) {
                    (Some(s), Some([a, b])) => {
                        format!("Theil-Sen {s:.2} mm/100 sols (95% {a:.2} to {b:.2})")
                    }
                    _ => "Theil-Sen".to_string(),
                };
                chart
                    .draw_series(LineSeries::new(
                        band.iter().map(|b| (b.0, b.1)),
                        RGBColor(255, 127, 14).stroke_width(2),
                    ))
                    .map_err(err)?
                    .label(label)
                    .legend(|(x, y)| {
                        PathElement::new(
                            vec![(x, y), (x + 20, y)],
                            RGBColor(255, 127, 14).stroke_width(2),
                        )
                    });
            }
            if i == 0
                && let Some(sol) = g.change.sol
            {
                let (ya, yb) = (padded(lo, hi).start, padded(lo, hi).end);
                let label = format!(
                    "change from sol {sol} ({}, {:+.2} mm)",
                    g.change.kind.as_deref().unwrap_or("?"),
                    g.change.shift_mm.unwrap_or(0.0)
                );
                chart
                    .draw_series(DashedLineSeries::new(
                        [(sol as f64, ya), (sol as f64, yb)],
                        6,
                        4,
                        RED.stroke_width(2),
                    ))
                    .map_err(err)?
                    .label(label)
                    .legend(|(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2))
                    });
            }
            legend(&mut chart)?;
        }
        root.present().map_err(err)?;
    }
    Ok(out)
}

/// One arrow of the field plot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldArrow {
    /// Sol it was measured on (its colour).
    pub sol: i64,
    /// Anchor (vision position), metres.
    pub location_m: [f64; 3],
    /// Correction, metres.
    pub correction_m: [f64; 3],
}

/// Colour of sol `s` in `lo..=hi`: blue (earliest) through green to red (latest).
fn sol_colour(s: i64, lo: i64, hi: i64) -> HSLColor {
    let t = if hi > lo {
        (s - lo) as f64 / (hi - lo) as f64
    } else {
        1.0
    };
    HSLColor(0.66 * (1.0 - t), 0.85, 0.45)
}

/// A round arrow length near `x` (1, 2 or 5 times a power of ten), for the scale arrow.
fn round_length(x: f64) -> f64 {
    let p = 10f64.powf(x.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * p)
        .find(|v| *v <= x)
        .unwrap_or(p)
}

/// The stored field from above (rover y across, x up the page) and from the side (x
/// across, −z up: the rover frame's z points down, so the ground is at the bottom):
/// arrows anchored at the vision positions, scaled so the longest is 8 % of the wider
/// axis, coloured by sol, with a scale arrow.
///
/// # Errors
/// [`PlotError`] when drawing fails.
pub fn field_svg(title: &str, arrows: &[FieldArrow]) -> Result<String, PlotError> {
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (WIDTH_PX, 460)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (head, body) = root.split_vertically(40);
        let (lo_sol, hi_sol) = arrows.iter().fold((i64::MAX, i64::MIN), |(a, b), v| {
            (a.min(v.sol), b.max(v.sol))
        });
        let caption = if arrows.is_empty() {
            format!("{title}: no vectors")
        } else {
            format!(
                "{title}: {} vector{}, sols {lo_sol} to {hi_sol} (blue earliest, red latest)",
                arrows.len(),
                if arrows.len() == 1 { "" } else { "s" }
            )
        };
        head.draw_text(
            &caption_safe(&caption),
            &("sans-serif", 18).into_font().color(&BLACK),
            (12, 10),
        )
        .map_err(err)?;
        let (left, right) = body.split_horizontally(WIDTH_PX / 2);
        let longest = arrows
            .iter()
            .map(|a| a.correction_m.iter().map(|c| c * c).sum::<f64>().sqrt())
            .fold(0.0, f64::max);
        // (across axis, up axis, across label, up label, sign of up)
        let views: [(usize, usize, &str, &str, f64); 2] = [
            (1, 0, "rover y (m)", "rover x (m, forward)", 1.0),
            (0, 2, "rover x (m, forward)", "rover -z (m, up)", -1.0),
        ];
        for (area, (ax, ay, xl, yl, sign)) in [left, right].iter().zip(views) {
            let range = |f: &dyn Fn(&FieldArrow) -> f64| {
                arrows
                    .iter()
                    .map(f)
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                        (a.min(v), b.max(v))
                    })
            };
            let (x_lo, x_hi) = range(&|a| a.location_m[ax]);
            let (y_lo, y_hi) = range(&|a| sign * a.location_m[ay]);
            let (x_lo, x_hi, y_lo, y_hi) = if x_lo.is_finite() {
                (x_lo, x_hi, y_lo, y_hi)
            } else {
                (0.0, 1.0, 0.0, 1.0)
            };
            let span = (x_hi - x_lo).max(y_hi - y_lo).max(0.1);
            let scale = if longest > 0.0 {
                0.08 * span / longest
            } else {
                0.0
            };
            let pad = 0.12 * span;
            let mut chart = ChartBuilder::on(area)
                .margin(10)
                .x_label_area_size(36)
                .y_label_area_size(56)
                .build_cartesian_2d((x_lo - pad)..(x_hi + pad), (y_lo - pad)..(y_hi + pad))
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc(xl)
                .y_desc(yl)
                .draw()
                .map_err(err)?;
            for a in arrows {
                let from = (a.location_m[ax], sign * a.location_m[ay]);
                let to = (
                    from.0 + a.correction_m[ax] * scale,
                    from.1 + sign * a.correction_m[ay] * scale,
                );
                let colour = sol_colour(a.sol, lo_sol, hi_sol);
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![from, to],
                        colour.stroke_width(1),
                    )))
                    .map_err(err)?;
                chart
                    .draw_series(std::iter::once(Circle::new(to, 2, colour.filled())))
                    .map_err(err)?;
            }
            if longest > 0.0 {
                let len = round_length(longest);
                let start = (x_lo - 0.8 * pad, y_lo - 0.6 * pad);
                let end = (start.0 + len * scale, start.1);
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![start, end],
                        BLACK.stroke_width(2),
                    )))
                    .map_err(err)?;
                chart
                    .draw_series(std::iter::once(Text::new(
                        format!("{:.3} mm", len * 1e3),
                        (start.0, start.1 + 0.25 * pad),
                        ("sans-serif", 13),
                    )))
                    .map_err(err)?;
            }
        }
        root.present().map_err(err)?;
    }
    Ok(out)
}

/// What the locality plot shows.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LocalityPlot {
    /// The fitted model's `(k0, k1, k2)` of `√(k0² + k1²d² + k2²d⁴)` (metres), when
    /// there is one.
    pub model: Option<(f64, f64, f64)>,
    /// The rover's verified history: (distance from the reused vector, final error),
    /// metres.
    pub history: Vec<(f64, f64)>,
    /// The plan: distance to its source vector and predicted error (when known), metres.
    pub plan: Option<(f64, Option<f64>)>,
}

/// A plan's predicted error against distance to its source vector, with the rover's
/// verified history behind it.
///
/// # Errors
/// [`PlotError`] when drawing fails.
pub fn locality_svg(title: &str, p: &LocalityPlot) -> Result<String, PlotError> {
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (WIDTH_PX, 520)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let max_d = p
            .history
            .iter()
            .map(|h| h.0)
            .chain(p.plan.map(|x| x.0))
            .fold(0.1f64, f64::max)
            * 1.1;
        let curve: Vec<(f64, f64)> = match p.model {
            Some((k0, k1, k2)) => (0..=100)
                .map(|i| {
                    let d = max_d * f64::from(i) / 100.0;
                    let e = (k0 * k0 + (k1 * d).powi(2) + (k2 * d * d).powi(2)).sqrt();
                    (d * 1e3, e * 1e3)
                })
                .collect(),
            None => Vec::new(),
        };
        let max_e = p
            .history
            .iter()
            .map(|h| h.1 * 1e3)
            .chain(curve.iter().map(|c| c.1))
            .chain(p.plan.and_then(|x| x.1).map(|e| e * 1e3))
            .fold(1.0f64, f64::max)
            * 1.1;
        let mut chart = ChartBuilder::on(&root)
            .caption(caption_safe(title), ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..max_d * 1e3, 0.0..max_e)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("distance from the reused vector (mm)")
            .y_desc("error after the placement (mm)")
            .draw()
            .map_err(err)?;
        chart
            .draw_series(
                p.history.iter().map(|h| {
                    Circle::new((h.0 * 1e3, h.1 * 1e3), 3, RGBColor(120, 120, 120).filled())
                }),
            )
            .map_err(err)?
            .label(format!("verified placements ({})", p.history.len()))
            .legend(|(x, y)| Circle::new((x, y), 3, RGBColor(120, 120, 120).filled()));
        if let Some((k0, k1, k2)) = p.model {
            chart
                .draw_series(LineSeries::new(
                    curve,
                    RGBColor(31, 119, 180).stroke_width(2),
                ))
                .map_err(err)?
                .label(format!(
                    "locality model √({:.4}² + ({:.4}·d)² + ({:.4}·d²)²) (d, error in m)",
                    k0, k1, k2
                ))
                .legend(|(x, y)| {
                    PathElement::new(
                        vec![(x, y), (x + 20, y)],
                        RGBColor(31, 119, 180).stroke_width(2),
                    )
                });
        }
        if let Some((d, e)) = p.plan {
            let y = e.map_or(0.0, |e| e * 1e3);
            let label = match e {
                Some(e) => format!(
                    "this plan: {:.1} mm away, predicted {:.3} mm",
                    d * 1e3,
                    e * 1e3
                ),
                None => format!("this plan: {:.1} mm away, no prediction", d * 1e3),
            };
            chart
                .draw_series(std::iter::once(TriangleMarker::new(
                    (d * 1e3, y),
                    8,
                    RED.filled(),
                )))
                .map_err(err)?
                .label(label)
                .legend(|(x, y)| TriangleMarker::new((x, y), 6, RED.filled()));
        }
        legend(&mut chart)?;
        root.present().map_err(err)?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scale_arrows_are_round_and_no_longer_than_the_longest_vector() {
        assert_eq!(round_length(0.0123), 0.01);
        assert_eq!(round_length(0.0071), 0.005);
        assert_eq!(round_length(0.0029), 0.002);
        assert_eq!(round_length(1.0), 1.0);
    }

    #[test]
    fn captions_keep_no_markup() {
        assert_eq!(caption_safe("mer-b <script>&"), "mer-b _script__");
    }
}
