//! The plan review page: one self-contained HTML page (inline CSS and SVG, no script, no
//! outside request) with everything a reviewer checks before approving a placement.

use maud::{DOCTYPE, Markup, PreEscaped, html};

use crate::problem::Problem;
use crate::service::placements::PlacementView;
use crate::service::records::{PlanDoc, WarningDto};
use crate::service::reports::{ReviewSource, ReviewView};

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
fn pointing_section(p: Option<&crate::service::records::Pointing>) -> Markup {
    html! {
        h2 { "Pointing" }
        p #pointing {
            @match p {
                None => "This plan predates pointing corrections: the pointing is as designated.",
                Some(p) => {
                    @if !p.applied {
                        "Pointing as designated: "
                        @if p.requested {
                            "a pointing correction was asked for, but no full-pose source was in range (see the warnings)"
                        } @else {
                            "no pointing correction was asked for"
                        }
                        "."
                    } @else {
                        "Pointing corrected from "
                        b {
                            @match (p.correction_id, p.cached_correction_id) {
                                (Some(c), _) => { "full-pose vector " (c) " (one sighting)" }
                                (None, Some(k)) => { "cached correction " (k) }
                                (None, None) => "?",
                            }
                        }
                        ", sol " (p.sol.map_or("?".into(), |s| s.to_string()))
                        ", " (p.distance_m.map_or("?".into(), mm)) " mm from the target: turned by "
                        b { (format!("{:.2}", p.angle_rad.unwrap_or(f64::NAN) * 1e3)) " mrad" }
                        "; commanded minus designated azimuth "
                        (format!("{:+.2}", p.pointing_change_rad[0] * 1e3)) " mrad, elevation "
                        (format!("{:+.2}", p.pointing_change_rad[1] * 1e3)) " mrad."
                    }
                }
            }
        }
    }
}

/// Render the page (the CLI's `epec report review` writes the same). The markup is a
/// compile-time maud template: every value it prints is escaped unless it is one of the
/// page's own SVG plots (`PreEscaped`, drawn by `crate::report::plots`, which escapes its
/// labels).
///
/// # Errors
/// Internal when a plot cannot be drawn.
pub fn render(review: &ReviewView) -> Result<String, Problem> {
    let view = &review.placement;
    let plan = &view.plan;
    let radius = plan.correction.max_distance_m.unwrap_or(0.1).max(0.05);
    let field = super::plots::field_plot(&view.rover, &review.field)?;
    let locality = super::plots::locality_plot(
        view,
        &review.locality_history,
        review.locality_model.as_ref(),
    )?;
    let page = html! {
        (DOCTYPE)
        html lang="en" {
            head {
                meta charset="utf-8";
                // An inline, empty icon: the browser asks the server for no favicon.
                link rel="icon" href="data:,";
                title { "Placement " (view.rec.id) " review" }
                style { (PreEscaped(STYLE)) }
            }
            body {
                (header(view))
                (warnings(&plan.warnings))
                (targets(plan))
                (correction(plan, &review.sources))
                (pointing_section(plan.pointing.as_ref()))
                (joints(plan))
                (predicted(plan, review))
                figure {
                    (PreEscaped(locality))
                    figcaption { "Predicted error against distance to the reused vector, with the rover's verified placements." }
                }
                figure {
                    (PreEscaped(field))
                    figcaption { "Stored vectors within " (mm(radius)) " mm of the target." }
                }
                (history(view))
                (verifications(view))
            }
        }
    };
    let mut text = page.into_string();
    text.push('\n');
    Ok(text)
}

fn header(view: &PlacementView) -> Markup {
    let rec = &view.rec;
    html! {
        h1 { "Placement " (rec.id) ": " (rec.tool) " on " (view.rover) ", sol " (rec.sol) }
        p {
            "Status " span.status #status { (rec.status) }
            " · iteration " (rec.iteration) " · proposed by " b { (rec.created_by) }
            " on " (rec.created_at) " · arm model v" (view.arm_model_version)
        }
    }
}

fn warnings(warnings: &[WarningDto]) -> Markup {
    html! {
        @if warnings.is_empty() {
            p.ok #warnings { "No warnings." }
        } @else {
            div.warn #warnings role="alert" {
                h2 { (warnings.len()) " warning" @if warnings.len() != 1 { "s" } }
                ul { @for w in warnings { li { b { (w.code) } ": " (w.message) } } }
            }
        }
    }
}

fn targets(plan: &PlanDoc) -> Markup {
    html! {
        h2 { "Targets" }
        table {
            tr { th.t {} th { "position (m)" } th { "azimuth (rad)" } th { "elevation (rad)" } }
            @for (name, t) in [("requested", &plan.target), ("corrected (commanded)", &plan.corrected_target)] {
                tr {
                    td.t { (name) }
                    td { (vec_m(&t.position_m)) }
                    td { (format!("{:.6}", t.azimuth_rad)) }
                    td { (format!("{:.6}", t.elevation_rad)) }
                }
            }
        }
        @if let Some(px) = &plan.target_pixels {
            p {
                "Designated in stereo pair " (px.pixels.stereo_pair) " v" (px.stereo_pair_version)
                ": rays miss by " (mm(px.ray_gap_m)) " mm."
            }
        }
    }
}

fn correction(plan: &PlanDoc, sources: &[ReviewSource]) -> Markup {
    let c = &plan.correction;
    let norm = (c.vector_m[0].powi(2) + c.vector_m[1].powi(2) + c.vector_m[2].powi(2)).sqrt();
    html! {
        h2 { "Correction" }
        p {
            "Vector " b { (vec_mm(&c.vector_m)) " mm" } " (|c| = " (mm(norm)) " mm), policy " b { (c.policy) }
            @if let Some(d) = c.max_distance_m { " within " (mm(d)) " mm" }
            "; nearest applicable vector "
            @match c.nearest_distance_m { Some(d) => { (mm(d)) " mm away" } None => "none" }
            "."
        }
        @if let Some(k) = c.cached_correction_id {
            p #cached { "The vector is cached correction " (k) ": the mean of the " (sources.len()) " observations below." }
        }
        @if let Some(g) = c.gravity_rover {
            p {
                "Rover gravity direction now " (format!("({:.5}, {:.5}, {:.5})", g[0], g[1], g[2]))
                @if let Some(a) = c.max_gravity_angle_rad { "; only vectors within " (a) " rad of it" }
                "."
            }
        }
        table #sources {
            tr {
                th { "correction" } th { "sol" } th { "distance (mm)" } th { "weight" } th { "vector (mm)" }
                th { "gravity angle (rad)" } th { "pose: rotation, Δaz, Δel (mrad)" }
                th.t { "quality flags" } th.t { "models" } th.t { "crops (found +, predicted ○)" }
            }
            @if sources.is_empty() {
                tr { td.t colspan="10" { "no stored vector was applied" } }
            }
            @for s in sources { (source_row(s)) }
        }
    }
}

fn source_row(s: &ReviewSource) -> Markup {
    let flags: Vec<&str> = s.flags.iter().map(|f| f.code.as_str()).collect();
    let pose = s
        .record
        .as_ref()
        .and_then(crate::service::observations::stored_pose_correction)
        .map_or("point".to_string(), |p| pose_mrad(&p));
    html! {
        tr {
            td { (s.source.correction_id) }
            td { (s.source.sol) }
            td { (mm(s.source.distance_m)) }
            td { (format!("{:.4}", s.source.weight)) }
            td { @match &s.record { Some(r) => (vec_mm(&r.correction_m)), None => "?" } }
            td { @match s.source.gravity_angle_rad { Some(a) => (format!("{a:.4}")), None => "–" } }
            td { (pose) }
            td.t { @if flags.is_empty() { "none" } @else { (flags.join(", ")) } }
            td.t {
                @match &s.record {
                    Some(r) => { "arm v" (r.arm_model_version) ", " (r.stereo_pair_name) " v" (r.stereo_pair_version) }
                    None => "?",
                }
            }
            td.t.crops {
                @if s.crops.is_empty() { "–" }
                @for (eye, crop) in &s.crops {
                    @if let Ok(png) = super::crops::marked_png(crop) {
                        img alt=(format!("{eye} crop")) src=(format!("data:image/png;base64,{}", base64::Engine::encode(&base64::engine::general_purpose::STANDARD, png)));
                    }
                }
            }
        }
    }
}

fn joints(plan: &PlanDoc) -> Markup {
    html! {
        h2 { "Joints" }
        p {
            "Branch " b { (plan.branch) } "; IK residuals " (mm(plan.position_residual_m))
            " mm and " (format!("{:.2e}", plan.pointing_residual_rad)) " rad."
        }
        table #joints {
            tr { th { "joint" } th { "uncorrected (rad)" } th { "commanded (rad)" } th { "change (rad)" } th { "change (deg)" } }
            @for (i, q) in plan.joints_rad.iter().enumerate() {
                @let u = plan.uncorrected_joints_rad.get(i).copied().unwrap_or(f64::NAN);
                @let d = plan.joint_change_rad.get(i).copied().unwrap_or(f64::NAN);
                tr {
                    td { (i + 1) }
                    td { (format!("{u:.6}")) }
                    td { (format!("{q:.6}")) }
                    td { (format!("{d:+.6}")) }
                    td { (format!("{:+.4}", d.to_degrees())) }
                }
            }
        }
    }
}

fn predicted(plan: &PlanDoc, review: &ReviewView) -> Markup {
    html! {
        h2 { "Predicted error" }
        p #predicted {
            @match plan.predicted_error_m { Some(p) => b { (mm(p)) " mm" }, None => "no prediction" }
            @if let Some(u) = plan.predicted_error_upper_m { " (95 % upper bound " b { (mm(u)) " mm" } ")" }
            "; tolerance " (mm(plan.tolerance_m)) " mm. Basis: "
            @match review.locality_model.as_ref() {
                Some(m) => {
                    "from the rover's locality model, error = √(k0² + (k1·d)² + (k2·d²)²) with a floor k0 = "
                    (mm(m.k0)) " mm, k1 = " (format!("{:.4}", m.k1)) ", k2 = " (format!("{:.4}", m.k2))
                    " (d in m), at d = " (plan.reuse_distance().map_or("–".to_string(), |d| format!("{} mm", mm(d))))
                    ", fitted to " (m.samples)
                    " verified placements of the current arm-model and stereo-pair versions (rms misfit " (mm(m.rms_misfit_m)) " mm)"
                }
                None => {
                    "no locality model yet (" (review.locality_history.len())
                    " verified placements with a reused vector; more are needed)"
                }
            }
            "."
        }
    }
}

fn history(view: &PlacementView) -> Markup {
    html! {
        h2 { "History" }
        table #history {
            tr { th.t { "from" } th.t { "to" } th.t { "who" } th { "sol" } th.t { "comment" } th.t { "at" } }
            @for ev in &view.history {
                tr {
                    td.t { (ev.from_status.as_deref().unwrap_or("–")) }
                    td.t { (ev.to_status) }
                    td.t { (ev.actor) }
                    td { (ev.sol) }
                    td.t { (ev.comment) }
                    td.t { (ev.at) }
                }
            }
        }
    }
}

fn verifications(view: &PlacementView) -> Markup {
    html! {
        h2 { "Verifications" }
        @if view.verifications.is_empty() {
            p #verifications { "None yet." }
        } @else {
            table #verifications {
                tr {
                    th { "id" } th { "sol" } th { "final error (mm)" } th { "tolerance (mm)" }
                    th.t { "status" } th.t { "next" }
                }
                @for v in &view.verifications {
                    tr {
                        td { (v.id) }
                        td { (v.sol) }
                        td { (mm(v.final_error_m)) }
                        td { (mm(v.tolerance_m)) }
                        td.t.ok[v.status == "verified"].bad[v.status != "verified"] { (v.status) }
                        td.t { @match v.next_placement_id { Some(n) => { "placement " (n) }, None => "–" } }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_from_the_database_is_escaped_and_the_warning_count_agrees() {
        let hostile = WarningDto {
            code: "<script>alert('x')</script>".into(),
            message: "a & \"b\" <img src=\"http://192.0.2.1/x.png\">".into(),
        };
        let html = warnings(std::slice::from_ref(&hostile)).into_string();
        assert!(
            !html.contains("<script>") && !html.contains("<img"),
            "{html}"
        );
        assert!(html.contains("&lt;script&gt;"), "{html}");
        assert!(html.contains("a &amp; &quot;b&quot; &lt;img"), "{html}");
        assert!(html.contains("<h2>1 warning</h2>"), "{html}");
        let two = warnings(&[hostile.clone(), hostile]).into_string();
        assert!(two.contains("<h2>2 warnings</h2>"), "{two}");
        assert_eq!(
            warnings(&[]).into_string(),
            "<p class=\"ok\" id=\"warnings\">No warnings.</p>"
        );
    }
}
