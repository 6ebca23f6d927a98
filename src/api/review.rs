//! The plan review page: one self-contained HTML page (inline CSS and SVG, no script, no
//! outside request) with everything a reviewer checks before approving a placement.

use std::fmt::Write as _;

use axum::extract::State;
use axum::response::{IntoResponse, Response};

use super::error::{ApiError, ApiPath};
use super::{ProblemDoc, SharedState};
use crate::service::records::{FlagDto, Source};
use crate::store::CorrectionRecord;

/// Text made safe for HTML element content and quoted attribute values.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// The page's policy: nothing may be fetched, run or sent; only the inline style and the
/// inline SVG render.
pub const CONTENT_SECURITY_POLICY: &str = "default-src 'none'; style-src 'unsafe-inline'; img-src data:; form-action 'none'; base-uri 'none'; frame-ancestors 'none'";

const STYLE: &str = "body{font-family:sans-serif;margin:1.5em;max-width:1000px;color:#111}
h1{font-size:1.5em}h2{font-size:1.15em;margin-top:1.6em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;margin:.4em 0}td,th{border:1px solid #bbb;padding:.2em .5em;text-align:right}
th{background:#eee}td.t,th.t{text-align:left}.warn{background:#fff1c2;border:2px solid #d08000;padding:.6em 1em;margin:1em 0}
.warn h2{border:none;margin:0 0 .3em 0;color:#8a4b00}.status{display:inline-block;padding:.1em .6em;border-radius:.3em;background:#ddd}
.ok{color:#0a6b0a}.bad{color:#a00000}figure{margin:1em 0}figcaption{font-size:.9em;color:#444}";

fn mm(v: f64) -> String {
    format!("{:.3}", v * 1e3)
}

fn vec_mm(v: &[f64; 3]) -> String {
    format!("({}, {}, {})", mm(v[0]), mm(v[1]), mm(v[2]))
}

fn vec_m(v: &[f64; 3]) -> String {
    format!("({:.5}, {:.5}, {:.5})", v[0], v[1], v[2])
}

/// A source vector with what the page shows of it.
struct SourceRow {
    source: Source,
    record: Option<CorrectionRecord>,
    flags: Vec<FlagDto>,
}

/// A pose correction's rotation angle and pointing change, milliradians.
fn pose_mrad(p: &crate::service::records::PoseCorrectionDto) -> String {
    format!(
        "{:.2}, {:+.2}, {:+.2}",
        p.angle_rad * 1e3,
        p.pointing_correction_rad[0] * 1e3,
        p.pointing_correction_rad[1] * 1e3
    )
}

/// The pointing section: whether the plan corrected the pointing, from which source,
/// and by how much.
fn pointing_section(p: Option<&crate::service::records::Pointing>) -> String {
    let Some(p) = p else {
        return "<h2>Pointing</h2><p id=\"pointing\">This plan predates pointing corrections: the pointing is as designated.</p>".into();
    };
    if !p.applied {
        let why = if p.requested {
            "a pointing correction was asked for, but no full-pose source was in range (see the warnings)"
        } else {
            "no pointing correction was asked for"
        };
        return format!("<h2>Pointing</h2><p id=\"pointing\">Pointing as designated: {why}.</p>");
    }
    let source = match (p.correction_id, p.cached_correction_id) {
        (Some(c), _) => format!("full-pose vector {c} (one sighting)"),
        (None, Some(k)) => format!("cached correction {k}"),
        (None, None) => "?".into(),
    };
    format!(
        "<h2>Pointing</h2><p id=\"pointing\">Pointing corrected from <b>{source}</b>, sol {}, {} mm from the target: turned by <b>{:.2} mrad</b>; commanded minus designated azimuth {:+.2} mrad, elevation {:+.2} mrad.</p>",
        p.sol.map_or("?".into(), |s| s.to_string()),
        p.distance_m.map_or("?".into(), mm),
        p.angle_rad.unwrap_or(f64::NAN) * 1e3,
        p.pointing_change_rad[0] * 1e3,
        p.pointing_change_rad[1] * 1e3
    )
}

/// Render the page (the CLI's `epec report review` writes the same).
///
/// # Errors
/// Not found for an unknown placement.
#[allow(clippy::too_many_lines)]
pub async fn render(state: &crate::service::Service, id: i64) -> Result<String, ApiError> {
    let (view, history, model) = state.locality_data(id).await?;
    let plan = &view.plan;
    // Two queries for every source, however many there are.
    let ids: Vec<i64> = plan
        .correction
        .sources
        .iter()
        .map(|s| s.correction_id)
        .collect();
    let sources: Vec<SourceRow> = plan
        .correction
        .sources
        .iter()
        .zip(state.sources_with_flags(&ids).await?)
        .map(|(s, (record, flags))| SourceRow {
            source: s.clone(),
            record,
            flags,
        })
        .collect();
    let radius = plan.correction.max_distance_m.unwrap_or(0.1).max(0.05);
    let near = crate::service::input::CorrectionFilter::new(
        Some((plan.target.position_m, radius)),
        true,
        None,
        None,
        None,
        Some(crate::service::input::MAX_PAGE),
    )?;
    let field_vectors = state
        .all_corrections(&view.rover, &near, Some(super::reports::MAX_FIELD_ARROWS))
        .await?;
    let field = super::reports::field_plot(&view.rover, &field_vectors)?;
    let locality = super::reports::locality_plot(state, id).await?;
    let e = escape;
    let mut h = String::new();
    let rec = &view.rec;
    let _ = write!(
        h,
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>Placement {id} review</title><style>{STYLE}</style></head><body>"
    );
    let _ = write!(
        h,
        "<h1>Placement {id}: {} on {}, sol {}</h1><p>Status <span class=\"status\" id=\"status\">{}</span> · iteration {} · proposed by <b>{}</b> on {} · arm model v{}</p>",
        e(&rec.tool),
        e(&view.rover),
        rec.sol,
        e(&rec.status),
        rec.iteration,
        e(&rec.created_by),
        e(&rec.created_at),
        view.arm_model_version
    );
    if plan.warnings.is_empty() {
        h.push_str("<p class=\"ok\" id=\"warnings\">No warnings.</p>");
    } else {
        let _ = write!(
            h,
            "<div class=\"warn\" id=\"warnings\" role=\"alert\"><h2>{} warning{}</h2><ul>",
            plan.warnings.len(),
            if plan.warnings.len() == 1 { "" } else { "s" }
        );
        for w in &plan.warnings {
            let _ = write!(h, "<li><b>{}</b>: {}</li>", e(&w.code), e(&w.message));
        }
        h.push_str("</ul></div>");
    }
    h.push_str("<h2>Targets</h2><table><tr><th class=\"t\"></th><th>position (m)</th><th>azimuth (rad)</th><th>elevation (rad)</th></tr>");
    for (name, t) in [
        ("requested", &plan.target),
        ("corrected (commanded)", &plan.corrected_target),
    ] {
        let _ = write!(
            h,
            "<tr><td class=\"t\">{name}</td><td>{}</td><td>{:.6}</td><td>{:.6}</td></tr>",
            vec_m(&t.position_m),
            t.azimuth_rad,
            t.elevation_rad
        );
    }
    h.push_str("</table>");
    if let Some(px) = &plan.target_pixels {
        let _ = write!(
            h,
            "<p>Designated in stereo pair {} v{}: rays miss by {} mm.</p>",
            e(&px.pixels.stereo_pair),
            px.stereo_pair_version,
            mm(px.ray_gap_m)
        );
    }
    let c = &plan.correction;
    let _ = write!(
        h,
        "<h2>Correction</h2><p>Vector <b>{} mm</b> (|c| = {} mm), policy <b>{}</b>{}; nearest applicable vector {}.</p>",
        vec_mm(&c.vector_m),
        mm((c.vector_m[0].powi(2) + c.vector_m[1].powi(2) + c.vector_m[2].powi(2)).sqrt()),
        e(&c.policy),
        c.max_distance_m
            .map_or(String::new(), |d| format!(" within {} mm", mm(d))),
        c.nearest_distance_m
            .map_or("none".to_string(), |d| format!("{} mm away", mm(d)))
    );
    if let Some(k) = c.cached_correction_id {
        let _ = write!(
            h,
            "<p id=\"cached\">The vector is cached correction {k}: the mean of the {} observations below.</p>",
            sources.len()
        );
    }
    if let Some(g) = c.gravity_rover {
        let _ = write!(
            h,
            "<p>Rover gravity direction now ({:.5}, {:.5}, {:.5}){}.</p>",
            g[0],
            g[1],
            g[2],
            c.max_gravity_angle_rad.map_or(String::new(), |a| format!(
                "; only vectors within {a} rad of it"
            ))
        );
    }
    h.push_str("<table id=\"sources\"><tr><th>correction</th><th>sol</th><th>distance (mm)</th><th>weight</th><th>vector (mm)</th><th>gravity angle (rad)</th><th>pose: rotation, Δaz, Δel (mrad)</th><th class=\"t\">quality flags</th><th class=\"t\">models</th></tr>");
    if sources.is_empty() {
        h.push_str("<tr><td class=\"t\" colspan=\"9\">no stored vector was applied</td></tr>");
    }
    for s in &sources {
        let flags = if s.flags.is_empty() {
            "none".to_string()
        } else {
            s.flags
                .iter()
                .map(|f| e(&f.code))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let pose = s
            .record
            .as_ref()
            .and_then(crate::service::observations::stored_pose_correction)
            .map_or("point".to_string(), |p| pose_mrad(&p));
        let (vector, models) = match &s.record {
            Some(r) => (
                vec_mm(&r.correction_m),
                format!(
                    "arm v{}, {} v{}",
                    r.arm_model_version,
                    e(&r.stereo_pair_name),
                    r.stereo_pair_version
                ),
            ),
            None => ("?".into(), "?".into()),
        };
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:.4}</td><td>{vector}</td><td>{}</td><td>{pose}</td><td class=\"t\">{flags}</td><td class=\"t\">{models}</td></tr>",
            s.source.correction_id,
            s.source.sol,
            mm(s.source.distance_m),
            s.source.weight,
            s.source
                .gravity_angle_rad
                .map_or("–".into(), |a| format!("{a:.4}"))
        );
    }
    h.push_str("</table>");
    h.push_str(&pointing_section(plan.pointing.as_ref()));
    let _ = write!(
        h,
        "<h2>Joints</h2><p>Branch <b>{}</b>; IK residuals {} mm and {:.2e} rad.</p><table id=\"joints\"><tr><th>joint</th><th>uncorrected (rad)</th><th>commanded (rad)</th><th>change (rad)</th><th>change (deg)</th></tr>",
        e(&plan.branch),
        mm(plan.position_residual_m),
        plan.pointing_residual_rad
    );
    for (i, q) in plan.joints_rad.iter().enumerate() {
        let u = plan
            .uncorrected_joints_rad
            .get(i)
            .copied()
            .unwrap_or(f64::NAN);
        let d = plan.joint_change_rad.get(i).copied().unwrap_or(f64::NAN);
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{u:.6}</td><td>{q:.6}</td><td>{d:+.6}</td><td>{:+.4}</td></tr>",
            i + 1,
            d.to_degrees()
        );
    }
    h.push_str("</table>");
    let basis = match model {
        Some(m) => format!(
            "from the rover's locality model, error = {:.4}·d + {:.4}·d² (m), fitted to {} verified placements (rms misfit {} mm)",
            m.k1,
            m.k2,
            m.samples,
            mm(m.rms_misfit_m)
        ),
        None => format!(
            "no locality model yet ({} verified placements with a reused vector; more are needed)",
            history.len()
        ),
    };
    let _ = write!(
        h,
        "<h2>Predicted error</h2><p id=\"predicted\">{}{}; tolerance {} mm. Basis: {basis}.</p>",
        plan.predicted_error_m
            .map_or("no prediction".to_string(), |p| format!(
                "<b>{} mm</b>",
                mm(p)
            )),
        plan.predicted_error_upper_m
            .map_or(String::new(), |u| format!(
                " (95 % upper bound <b>{} mm</b>)",
                mm(u)
            )),
        mm(plan.tolerance_m)
    );
    let _ = write!(
        h,
        "<figure>{locality}<figcaption>Predicted error against distance to the reused vector, with the rover's verified placements.</figcaption></figure><figure>{field}<figcaption>Stored vectors within {} mm of the target.</figcaption></figure>",
        mm(radius)
    );
    h.push_str("<h2>History</h2><table id=\"history\"><tr><th class=\"t\">from</th><th class=\"t\">to</th><th class=\"t\">who</th><th>sol</th><th class=\"t\">comment</th><th class=\"t\">at</th></tr>");
    for ev in &view.history {
        let _ = write!(
            h,
            "<tr><td class=\"t\">{}</td><td class=\"t\">{}</td><td class=\"t\">{}</td><td>{}</td><td class=\"t\">{}</td><td class=\"t\">{}</td></tr>",
            e(ev.from_status.as_deref().unwrap_or("–")),
            e(&ev.to_status),
            e(&ev.actor),
            ev.sol,
            e(&ev.comment),
            e(&ev.at)
        );
    }
    h.push_str("</table><h2>Verifications</h2>");
    if view.verifications.is_empty() {
        h.push_str("<p id=\"verifications\">None yet.</p>");
    } else {
        h.push_str("<table id=\"verifications\"><tr><th>id</th><th>sol</th><th>final error (mm)</th><th>tolerance (mm)</th><th class=\"t\">status</th><th class=\"t\">next</th></tr>");
        for v in &view.verifications {
            let class = if v.status == "verified" { "ok" } else { "bad" };
            let _ = write!(
                h,
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"t {class}\">{}</td><td class=\"t\">{}</td></tr>",
                v.id,
                v.sol,
                mm(v.final_error_m),
                mm(v.tolerance_m),
                e(&v.status),
                v.next_placement_id
                    .map_or("–".into(), |n| format!("placement {n}"))
            );
        }
        h.push_str("</table>");
    }
    h.push_str("</body></html>\n");
    Ok(h)
}

/// The review page of a placement: targets, the correction and its sources, joints and
/// their changes, the predicted error with its basis, every warning, the locality and
/// field plots, the history and the verifications. Self-contained HTML.
#[utoipa::path(get, path = "/v1/placements/{id}/review", tag = "reports",
    params(("id" = i64, Path, description = "Placement id")),
    responses((status = 200, content_type = "text/html", body = String), (status = 404, body = ProblemDoc)))]
pub async fn review(
    State(state): State<SharedState>,
    ApiPath(id): ApiPath<i64>,
) -> Result<Response, ApiError> {
    let page = render(&state, id).await?;
    Ok((
        [
            (axum::http::header::CONTENT_TYPE, "text/html; charset=utf-8"),
            (
                axum::http::header::CONTENT_SECURITY_POLICY,
                CONTENT_SECURITY_POLICY,
            ),
        ],
        page,
    )
        .into_response())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escaping_leaves_no_markup() {
        assert_eq!(
            escape("<script>alert('x') & \"y\"</script>"),
            "&lt;script&gt;alert(&#39;x&#39;) &amp; &quot;y&quot;&lt;/script&gt;"
        );
    }
}
