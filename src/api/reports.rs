//! Reports: the degradation report, its plots, the field plot and exports.

use axum::Json;
use axum::extract::State;

use super::error::{ApiError, ApiPath, ApiQuery};
use super::{ProblemDoc, SharedState};
use crate::present::plots::{degradation_plot, field_plot, locality_plot};
use crate::service::reports::MAX_FIELD_ARROWS;
use crate::wire::{
    CSV_HEADER, DegradationQuery, DegradationResponse, EXPORT_PAGE, HistoryFormat,
    degradation_response, export_rows, render_rows,
};

/// Arm and camera degradation: per-sol medians of the correction magnitude and
/// components, a Theil–Sen trend with its 95 % interval, the sol where a change began,
/// and alerts, for the workspace and for each cell.
#[utoipa::path(get, path = "/v1/rovers/{rover}/reports/degradation", tag = "reports",
    params(("rover" = String, Path, description = "Rover name"), DegradationQuery),
    responses((status = 200, body = DegradationResponse), (status = 404, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn degradation(
    State(state): State<SharedState>,
    ApiPath(rover): ApiPath<String>,
    ApiQuery(q): ApiQuery<DegradationQuery>,
) -> Result<Json<DegradationResponse>, ApiError> {
    state.rover(&rover).await?;
    let input = q.params().input(state.report_settings())?;
    let mut view = state.degradation_report(&rover, &input).await?;
    if let Some(key) = q.cell {
        view.report.cells.retain(|c| c.key == key);
    }
    Ok(Json(degradation_response(view)))
}

/// An SVG answer.
fn svg(text: String) -> axum::response::Response {
    use axum::response::IntoResponse;
    ([(axum::http::header::CONTENT_TYPE, "image/svg+xml")], text).into_response()
}

/// The degradation report as a plot: magnitude and each component against sol, with the
/// Theil–Sen line, its 95 % band and the change sol (the workspace, or `cell`).
#[utoipa::path(get, path = "/v1/rovers/{rover}/reports/degradation.svg", tag = "reports",
    params(("rover" = String, Path, description = "Rover name"), DegradationQuery),
    responses((status = 200, content_type = "image/svg+xml", body = String), (status = 404, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn degradation_svg(
    State(state): State<SharedState>,
    ApiPath(rover): ApiPath<String>,
    ApiQuery(q): ApiQuery<DegradationQuery>,
) -> Result<axum::response::Response, ApiError> {
    state.rover(&rover).await?;
    let input = q.params().input(state.report_settings())?;
    let view = state.degradation_report(&rover, &input).await?;
    let text = degradation_plot(&view, q.cell)?;
    Ok(svg(text))
}

/// The stored correction field, from above and from the side, arrows coloured by sol:
/// every vector the history query picks from `cursor` on (up to `limit` when given, and at
/// most 20,000).
#[utoipa::path(get, path = "/v1/rovers/{rover}/corrections/field.svg", tag = "reports",
    params(("rover" = String, Path, description = "Rover name"), crate::wire::CorrectionsQuery),
    responses((status = 200, content_type = "image/svg+xml", body = String), (status = 404, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn field_svg(
    State(state): State<SharedState>,
    ApiPath(rover): ApiPath<String>,
    ApiQuery(q): ApiQuery<crate::wire::CorrectionsQuery>,
) -> Result<axum::response::Response, ApiError> {
    state.rover(&rover).await?;
    if q.format.is_some() {
        return Err(ApiError::from(crate::problem::Problem::invalid(
            "format does not apply to a plot",
        )));
    }
    let filter = crate::wire::convert::corrections_filter(&q)?;
    let limit = q.limit.map_or(MAX_FIELD_ARROWS, |l| {
        (l.max(1) as usize).min(MAX_FIELD_ARROWS)
    });
    let vectors = state.all_corrections(&rover, &filter, Some(limit)).await?;
    Ok(svg(field_plot(&rover, &vectors)?))
}

/// A plan's predicted error against distance to its source vector, with the rover's
/// verified placements (distance to the vector they reused, final error) behind it.
#[utoipa::path(get, path = "/v1/placements/{id}/locality.svg", tag = "reports",
    params(("id" = i64, Path, description = "Placement id"), crate::wire::LocalityQuery),
    responses((status = 200, content_type = "image/svg+xml", body = String), (status = 404, body = ProblemDoc), (status = 422, body = ProblemDoc)))]
pub async fn locality_svg(
    State(state): State<SharedState>,
    ApiPath(id): ApiPath<i64>,
    ApiQuery(q): ApiQuery<crate::wire::LocalityQuery>,
) -> Result<axum::response::Response, ApiError> {
    let (view, history, model) = state
        .locality_data(id, q.versions == crate::wire::LocalityVersions::All)
        .await?;
    Ok(svg(locality_plot(&view, &history, model.as_ref())?))
}

/// The whole filtered history from `filter.after_id` on, as a stream of text chunks: one
/// page of [`EXPORT_PAGE`] vectors read and rendered at a time, so a mission's history
/// never sits in memory at once.
pub fn export_stream(
    state: SharedState,
    rover: String,
    filter: crate::service::input::CorrectionFilter,
    format: HistoryFormat,
) -> impl futures_util::Stream<Item = Result<String, std::io::Error>> {
    let start = crate::service::input::CorrectionFilter {
        limit: EXPORT_PAGE,
        ..filter
    };
    futures_util::stream::unfold(Some((start, true)), move |next| {
        let (state, rover) = (state.clone(), rover.clone());
        async move {
            let (filter, first) = next?;
            let chunk = async {
                let (page, cursor) = state.export_page(&rover, &filter).await?;
                let rows = export_rows(page)?;
                let mut text = if first && format == HistoryFormat::Csv {
                    CSV_HEADER.to_string()
                } else {
                    String::new()
                };
                text.push_str(&render_rows(&rows, format)?);
                Ok::<_, ApiError>((text, cursor))
            }
            .await;
            match chunk {
                Ok((text, cursor)) => {
                    let after = cursor.map(|c| {
                        (
                            crate::service::input::CorrectionFilter {
                                after_id: Some(c),
                                ..filter.clone()
                            },
                            false,
                        )
                    });
                    Some((Ok(text), after))
                }
                Err(e) => {
                    tracing::error!(error = ?e, "export stopped");
                    Some((
                        Err(std::io::Error::other(
                            "export stopped: the database could not be read",
                        )),
                        None,
                    ))
                }
            }
        }
    })
}
