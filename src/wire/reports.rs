//! Reports: the degradation report's query and answer, and the correction history's
//! export formats (CSV and JSON lines) with their rows.

use super::*;
use crate::report::degradation::{Cell, Group};
use crate::service::reports::{DegradationParams, DegradationView};

/// Query of the degradation report and its plot.
#[derive(
    Debug, Clone, PartialEq, Default, Serialize, Deserialize, ToSchema, utoipa::IntoParams,
)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct DegradationQuery {
    /// First sol, inclusive.
    pub sol_min: Option<i64>,
    /// Last sol, inclusive.
    pub sol_max: Option<i64>,
    /// Cell edge, metres, 0.005 to 1 (default 0.05, the store's cells).
    pub cell_m: Option<f64>,
    /// Alert when the recent median magnitude exceeds this, mm (default 20 or `serve`'s
    /// `--report-threshold-mm`).
    pub threshold_mm: Option<f64>,
    /// Alert when a significant trend is steeper than this, mm per 100 sols (default 2).
    pub trend_threshold_mm_per_100_sols: Option<f64>,
    /// Alert when a detected change shifts the magnitude by at least this, mm (default 1).
    pub shift_threshold_mm: Option<f64>,
    /// The recent level is the median over this many last sols (default 30).
    pub recent_sols: Option<i64>,
    /// Only vectors measured with this fiducial (tool frame).
    pub tool: Option<String>,
    /// Vectors of every arm-model and stereo-pair version, not only the current ones.
    pub all_versions: Option<bool>,
    /// Include every vector (`series`), not only the per-sol medians.
    pub series: Option<bool>,
    /// Only this cell (its key): the answer's `cells` hold it alone, and the plot shows
    /// it instead of the whole workspace.
    pub cell: Option<i64>,
}

impl DegradationQuery {
    /// As the service takes it.
    pub fn params(&self) -> DegradationParams {
        DegradationParams {
            sol_min: self.sol_min,
            sol_max: self.sol_max,
            cell_m: self.cell_m,
            threshold_mm: self.threshold_mm,
            trend_threshold_mm_per_100_sols: self.trend_threshold_mm_per_100_sols,
            shift_threshold_mm: self.shift_threshold_mm,
            recent_sols: self.recent_sols,
            tool: self.tool.clone(),
            all_versions: self.all_versions.unwrap_or(false),
            series: self.series.unwrap_or(false),
        }
    }
}

/// The settings a report was made with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ReportSettings {
    /// Cell edge, metres.
    pub cell_m: f64,
    /// Level threshold, mm.
    pub threshold_mm: f64,
    /// Trend threshold, mm per 100 sols.
    pub trend_threshold_mm_per_100_sols: f64,
    /// Shift threshold, mm.
    pub shift_threshold_mm: f64,
    /// Recent window, sols.
    pub recent_sols: i64,
    /// Family-wise false-alarm probability of the change test.
    pub change_alpha: f64,
}

/// The model versions of the vectors a report read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Versions {
    /// Arm-model versions.
    pub arm_model_versions: Vec<i64>,
    /// Stereo pairs and versions.
    pub stereo_pairs: Vec<VersionRef>,
}

/// A degradation report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct DegradationResponse {
    /// Rover name.
    pub rover: String,
    /// Whether every model version was read (else only the current ones).
    pub all_versions: bool,
    /// The versions of the vectors read.
    pub versions: Versions,
    /// The fiducial filter, if any.
    pub tool: Option<String>,
    /// Sol range asked for.
    pub sol_min: Option<i64>,
    /// Sol range asked for.
    pub sol_max: Option<i64>,
    /// Settings used.
    pub settings: ReportSettings,
    /// How the alerts are held to a false-alarm rate across the cells and series (always
    /// over the whole report, also when `cell` shows one cell).
    pub multiple_testing: crate::report::degradation::MultipleTesting,
    /// The whole workspace.
    pub overall: Group,
    /// Each cell holding vectors, by key.
    pub cells: Vec<Cell>,
}

/// The wire form of a report (the CLI prints the same).
pub fn degradation_response(v: DegradationView) -> DegradationResponse {
    let s = v.settings;
    DegradationResponse {
        rover: v.rover,
        all_versions: v.selection.all_versions,
        versions: Versions {
            arm_model_versions: v.versions.arm_model_versions,
            stereo_pairs: v
                .versions
                .stereo_pairs
                .into_iter()
                .map(|(name, version)| VersionRef { name, version })
                .collect(),
        },
        tool: v.selection.tool,
        sol_min: v.selection.sol_min.map(|s| s.get()),
        sol_max: v.selection.sol_max.map(|s| s.get()),
        settings: ReportSettings {
            cell_m: s.cell_m,
            threshold_mm: s.level_threshold_mm,
            trend_threshold_mm_per_100_sols: s.trend_threshold_mm_per_100_sols,
            shift_threshold_mm: s.shift_threshold_mm,
            recent_sols: s.recent_sols,
            change_alpha: s.change_alpha,
        },
        multiple_testing: v.report.multiple_testing,
        overall: v.report.overall,
        cells: v.report.cells,
    }
}

/// The formats of the correction history.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HistoryFormat {
    /// One JSON page.
    Json,
    /// CSV, the whole filtered history.
    Csv,
    /// JSON lines, the whole filtered history.
    Jsonl,
}

impl HistoryFormat {
    /// From `format=` (first) or the `Accept` header.
    ///
    /// # Errors
    /// Invalid input for an unknown format.
    pub fn choose(
        format: Option<&str>,
        accept: Option<&str>,
    ) -> Result<HistoryFormat, crate::problem::Problem> {
        match format {
            Some("json") => Ok(HistoryFormat::Json),
            Some("csv") => Ok(HistoryFormat::Csv),
            Some("jsonl") => Ok(HistoryFormat::Jsonl),
            Some(other) => Err(crate::problem::Problem::invalid(format!(
                "format must be json, csv or jsonl, got {other:?}"
            ))),
            None => {
                let accept = accept.unwrap_or("");
                Ok(if accept.contains("text/csv") {
                    HistoryFormat::Csv
                } else if accept.contains("application/x-ndjson")
                    || accept.contains("application/jsonl")
                {
                    HistoryFormat::Jsonl
                } else {
                    HistoryFormat::Json
                })
            }
        }
    }

    /// The media type of an export.
    pub fn content_type(self) -> &'static str {
        match self {
            HistoryFormat::Json => "application/json",
            HistoryFormat::Csv => "text/csv; charset=utf-8",
            HistoryFormat::Jsonl => "application/x-ndjson",
        }
    }
}

/// One exported correction vector: where, what, how good, and from which models.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ExportRow {
    /// Correction id.
    pub correction_id: i64,
    /// Source observation.
    pub observation_id: i64,
    /// Sol.
    pub sol: i64,
    /// Fiducial it was measured with.
    pub fiducial: String,
    /// Anchor (`p_vis`), metres.
    pub location_m: [f64; 3],
    /// `p_kin − p_vis`, metres.
    pub correction_m: [f64; 3],
    /// Its length, metres.
    pub correction_norm_m: f64,
    /// Whether it may be applied.
    pub accepted: bool,
    /// 5 cm cell key.
    pub cell_key: i64,
    /// Stereo ray gap, metres.
    pub ray_gap_m: f64,
    /// Angle between the rays, radians.
    pub convergence_angle_rad: f64,
    /// Predicted position σ, metres.
    pub predicted_sigma_m: f64,
    /// Reprojection residuals, pixels.
    pub reprojection_residual_px: [f64; 2],
    /// Quality-flag codes.
    pub flags: Vec<String>,
    /// Arm-model version.
    pub arm_model_version: i64,
    /// Stereo pair and version.
    pub stereo_pair: VersionRef,
    /// Gravity direction in the rover frame (null when not recorded).
    pub gravity_rover: Option<[f64; 3]>,
    /// RFC 3339.
    /// Covariance of the correction, m² (stereo from the pair's pixel σ, plus kinematics
    /// from the arm model's joint-reading σ; null for vectors stored before covariances
    /// were kept).
    #[serde(default)]
    pub covariance_m2: Option<[[f64; 3]; 3]>,
    /// Standard deviations along the covariance's principal axes, largest first, m.
    #[serde(default)]
    #[schema(min_items = 3, max_items = 3)]
    pub sigma_m: Option<[f64; 3]>,
    /// For a full-pose vector: its pose correction (null for a point vector).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose_correction: Option<crate::service::records::PoseCorrectionDto>,
    pub created_at: String,
}

/// The CSV header of an export.
pub const CSV_HEADER: &str = "correction_id,observation_id,sol,fiducial,x_m,y_m,z_m,cx_m,cy_m,cz_m,correction_norm_m,accepted,cell_key,ray_gap_m,convergence_angle_rad,predicted_sigma_m,reprojection_left_px,reprojection_right_px,flags,arm_model_version,stereo_pair,stereo_pair_version,gravity_x_rover,gravity_y_rover,gravity_z_rover,pointing_azimuth_rad,pointing_elevation_rad,rotation_angle_rad,sigma_1_m,sigma_2_m,sigma_3_m,created_at\n";

/// A CSV field: quoted (with doubled quotes) when it holds a comma, quote or line break;
/// a leading `=`, `+`, `-` or `@` is kept as text by a leading quote mark inside the
/// quotes, so that a spreadsheet does not run a name as a formula.
fn csv_text(s: &str) -> String {
    let formula = s.starts_with(['=', '+', '-', '@']);
    if formula || s.contains([',', '"', '\n', '\r']) {
        let body = s.replace('"', "\"\"");
        if formula {
            format!("\"'{body}\"")
        } else {
            format!("\"{body}\"")
        }
    } else {
        s.to_string()
    }
}

/// The export rows of a page.
///
/// # Errors
/// Internal when a stored flag list does not parse.
pub fn export_rows(
    page: Vec<(
        crate::store::CorrectionRecord,
        crate::store::ObservationQuality,
    )>,
) -> Result<Vec<ExportRow>, crate::problem::Problem> {
    page.into_iter()
        .map(|(c, q)| {
            let flags: Vec<crate::service::records::FlagDto> =
                serde_json::from_str(&q.flags_json).map_err(|e| crate::service::internal(&e))?;
            let (covariance_m2, sigma_m) = c
                .covariance_m2
                .as_ref()
                .map(crate::service::observations::covariance_view)
                .unzip();
            Ok(ExportRow {
                covariance_m2,
                sigma_m,
                pose_correction: crate::service::observations::stored_pose_correction(&c),
                correction_id: c.id,
                observation_id: c.observation_id,
                sol: c.sol,
                fiducial: c.fiducial,
                location_m: c.location_m,
                correction_m: c.correction_m,
                correction_norm_m: c.norm_m,
                accepted: c.accepted,
                cell_key: c.cell_key,
                ray_gap_m: q.ray_gap_m,
                convergence_angle_rad: q.convergence_angle_rad,
                predicted_sigma_m: q.predicted_sigma_m,
                reprojection_residual_px: [q.reprojection_left_px, q.reprojection_right_px],
                flags: flags.into_iter().map(|f| f.code).collect(),
                arm_model_version: c.arm_model_version,
                stereo_pair: VersionRef {
                    name: c.stereo_pair_name,
                    version: c.stereo_pair_version,
                },
                gravity_rover: c.gravity_rover,
                created_at: c.created_at,
            })
        })
        .collect()
}

/// Rows as CSV lines or JSON lines (without the CSV header).
///
/// # Errors
/// Internal when a row does not serialize.
pub fn render_rows(
    rows: &[ExportRow],
    format: HistoryFormat,
) -> Result<String, crate::problem::Problem> {
    use std::fmt::Write as _;
    let mut out = String::new();
    for r in rows {
        match format {
            HistoryFormat::Csv => {
                let g = |i: usize| r.gravity_rover.map_or(String::new(), |g| g[i].to_string());
                let sigma = |i: usize| r.sigma_m.map_or(String::new(), |s| s[i].to_string());
                let pose = |f: &dyn Fn(&crate::service::records::PoseCorrectionDto) -> f64| {
                    r.pose_correction
                        .as_ref()
                        .map_or(String::new(), |p| f(p).to_string())
                };
                let _ = writeln!(
                    out,
                    "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                    r.correction_id,
                    r.observation_id,
                    r.sol,
                    csv_text(&r.fiducial),
                    r.location_m[0],
                    r.location_m[1],
                    r.location_m[2],
                    r.correction_m[0],
                    r.correction_m[1],
                    r.correction_m[2],
                    r.correction_norm_m,
                    r.accepted,
                    r.cell_key,
                    r.ray_gap_m,
                    r.convergence_angle_rad,
                    r.predicted_sigma_m,
                    r.reprojection_residual_px[0],
                    r.reprojection_residual_px[1],
                    csv_text(&r.flags.join(" ")),
                    r.arm_model_version,
                    csv_text(&r.stereo_pair.name),
                    r.stereo_pair.version,
                    g(0),
                    g(1),
                    g(2),
                    pose(&|p| p.pointing_correction_rad[0]),
                    pose(&|p| p.pointing_correction_rad[1]),
                    pose(&|p| p.angle_rad),
                    sigma(0),
                    sigma(1),
                    sigma(2),
                    r.created_at
                );
            }
            HistoryFormat::Jsonl | HistoryFormat::Json => {
                out.push_str(&serde_json::to_string(r).map_err(|e| crate::service::internal(&e))?);
                out.push('\n');
            }
        }
    }
    Ok(out)
}

/// Page size of an export's reads.
pub const EXPORT_PAGE: i64 = 1000;

/// Which verifications a locality plot shows.
#[derive(Debug, Clone, Copy, Default, Deserialize, utoipa::IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct LocalityQuery {
    /// `current` (the default): the verifications of the current arm-model and
    /// stereo-pair versions, which the plans' predictions rest on; `all`: every version's,
    /// with the model refitted to them.
    #[serde(default)]
    pub versions: LocalityVersions,
}

/// The versions a locality plot covers: `current` or `all`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum LocalityVersions {
    /// The current arm-model and stereo-pair versions.
    #[default]
    Current,
    /// Every version.
    All,
}
