//! The SVG plots as the API and the command line answer them: each plot's title and data
//! from a report, a history or a placement, drawn by `crate::report::plots`.

use crate::problem::{Category, Problem};
use crate::service::reports::DegradationView;

fn plot_failed(e: &crate::report::plots::PlotError) -> Problem {
    crate::service::internal(e)
}

/// The degradation plot of a report: the workspace, or one cell.
///
/// # Errors
/// Not found for a cell the report does not hold; internal when drawing fails.
pub fn degradation_plot(view: &DegradationView, cell: Option<i64>) -> Result<String, Problem> {
    let (group, place) = match cell {
        None => (&view.report.overall, "workspace".to_string()),
        Some(key) => match view.report.cells.iter().find(|c| c.key == key) {
            Some(c) => (
                &c.group,
                format!(
                    "cell {key} at ({:.3}, {:.3}, {:.3}) m",
                    c.centre_m[0], c.centre_m[1], c.centre_m[2]
                ),
            ),
            None => {
                return Err(Problem::new(
                    Category::NotFound,
                    "not-found",
                    "Not found",
                    format!("rover {} has no vectors in cell {key}", view.rover),
                ));
            }
        },
    };
    let title = format!(
        "{}: correction over sols, {place}, {} vectors",
        view.rover, group.vectors
    );
    crate::report::plots::degradation_svg(&title, group).map_err(|e| plot_failed(&e))
}

/// The field plot of some vectors.
///
/// # Errors
/// Internal when drawing fails.
pub fn field_plot(
    rover: &str,
    vectors: &[crate::store::CorrectionRecord],
) -> Result<String, Problem> {
    let arrows: Vec<crate::report::plots::FieldArrow> = vectors
        .iter()
        .map(|c| crate::report::plots::FieldArrow {
            sol: c.sol,
            location_m: c.location_m,
            correction_m: c.correction_m,
        })
        .collect();
    crate::report::plots::field_svg(&format!("{rover} correction field"), &arrows)
        .map_err(|e| plot_failed(&e))
}

/// The locality plot of a placement: its plan against the rover's verified history
/// `(distance to the reused vector, final error)` and the fitted locality model.
///
/// # Errors
/// Internal when drawing fails.
pub fn locality_plot(
    view: &crate::service::placements::PlacementView,
    history: &[(f64, f64)],
    model: Option<&crate::epec::locality::LocalityModel>,
) -> Result<String, Problem> {
    let plan = view
        .plan
        .reuse_distance()
        .map(|d| (d, view.plan.predicted_error_m));
    let data = crate::report::plots::LocalityPlot {
        model: model.map(|m| (m.k0, m.k1, m.k2)),
        history: history.to_vec(),
        plan,
    };
    let title = format!(
        "placement {}: predicted error against distance to the reused vector",
        view.rec.id
    );
    crate::report::plots::locality_svg(&title, &data).map_err(|e| plot_failed(&e))
}
