//! Reports over a rover's stored vectors: degradation trends and the selection they and
//! the exports share.

use std::collections::HashMap;

use super::input::{CorrectionFilter, Sol};
use super::{Service, internal, read};
use crate::epec::locality::fit_locality;
use crate::problem::{Problem, finite_result};
use crate::report::degradation::{Report, ReportError, Sample, Settings, degradation};
use crate::store::{CorrectionRecord, ObservationQuality};

/// Which vectors a report reads.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Selection {
    /// Sol range, inclusive.
    pub sol_min: Option<Sol>,
    /// Sol range, inclusive.
    pub sol_max: Option<Sol>,
    /// Only vectors measured with this fiducial.
    pub tool: Option<String>,
    /// Every arm-model and stereo-pair version, not only the current ones.
    pub all_versions: bool,
}

/// A degradation-report request: the selection and the settings (the service's defaults
/// with the query's overrides, checked).
#[derive(Debug, Clone, PartialEq)]
pub struct DegradationInput {
    /// Which vectors.
    pub selection: Selection,
    /// Thresholds and options.
    pub settings: Settings,
}

/// A model version a report read vectors of.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct VersionsUsed {
    /// Arm-model versions.
    pub arm_model_versions: Vec<i64>,
    /// Stereo pairs `(name, version)`.
    pub stereo_pairs: Vec<(String, i64)>,
}

/// A degradation report with what it was made from.
#[derive(Debug, Clone, PartialEq)]
pub struct DegradationView {
    /// Rover name.
    pub rover: String,
    /// The selection.
    pub selection: Selection,
    /// The settings used.
    pub settings: Settings,
    /// The versions of the vectors read.
    pub versions: VersionsUsed,
    /// The report.
    pub report: Report,
}

/// Most stored vectors the field plot of a review page (or `field.svg`) draws: a plot of
/// more would be megabytes no one can read.
pub const MAX_FIELD_ARROWS: usize = 20_000;

/// A source vector of a plan as the review page shows it: the plan's record of it, the
/// stored vector (`None` when it is no longer found) and its observation's flags.
#[derive(Debug, Clone)]
pub struct ReviewSource {
    /// The plan's record of the source (distance, weight, sol).
    pub source: crate::service::records::Source,
    /// The stored vector.
    pub record: Option<CorrectionRecord>,
    /// Its observation's quality flags.
    pub flags: Vec<crate::service::records::FlagDto>,
    /// Its observation's crops, when it was made from images: `(eye, crop)`.
    pub crops: Vec<(&'static str, super::images::CropView)>,
}

/// Everything the review page of a placement shows, read by [`Service::review_view`] in a
/// bounded number of queries whatever the plan holds.
#[derive(Debug, Clone)]
pub struct ReviewView {
    /// The placement with its status history and verifications.
    pub placement: super::placements::PlacementView,
    /// The rover's verified placements: (distance to the vector they reused, final error).
    pub locality_history: Vec<(f64, f64)>,
    /// The locality model fitted to them.
    pub locality_model: Option<crate::epec::locality::LocalityModel>,
    /// The plan's sources, in the plan's order.
    pub sources: Vec<ReviewSource>,
    /// The stored field near the target (within the plan's reuse radius, at least 5 cm;
    /// at most [`MAX_FIELD_ARROWS`] vectors).
    pub field: Vec<CorrectionRecord>,
}

impl Service {
    /// The review page's data of placement `id`: the placement, its locality data, its
    /// sources with their flags (two queries for any number of sources) and the field near
    /// its target (one).
    ///
    /// # Errors
    /// Not found for an unknown placement.
    pub async fn review_view(&self, id: i64) -> Result<ReviewView, Problem> {
        let (placement, locality_history, locality_model) = self.locality_data(id, false).await?;
        let plan = &placement.plan;
        let ids: Vec<i64> = plan
            .correction
            .sources
            .iter()
            .map(|s| s.correction_id)
            .collect();
        let with_flags = self.sources_with_flags(&ids).await?;
        let observation_ids: Vec<i64> = with_flags
            .iter()
            .filter_map(|(r, _)| r.as_ref().map(|r| r.observation_id))
            .collect();
        let mut crops_of: HashMap<i64, Vec<(&'static str, super::images::CropView)>> =
            HashMap::new();
        for (id, crop) in self.store.observation_crops(&observation_ids).await? {
            crops_of
                .entry(id)
                .or_default()
                .push((crop.eye, super::images::crop_view(&crop)?));
        }
        let sources = plan
            .correction
            .sources
            .iter()
            .zip(with_flags)
            .map(|(s, (record, flags))| ReviewSource {
                source: s.clone(),
                crops: record
                    .as_ref()
                    .and_then(|r| crops_of.remove(&r.observation_id))
                    .unwrap_or_default(),
                record,
                flags,
            })
            .collect();
        let radius = plan.correction.max_distance_m.unwrap_or(0.1).max(0.05);
        let near = CorrectionFilter::new(
            Some((plan.target.position_m, radius)),
            true,
            None,
            None,
            None,
            Some(super::input::MAX_PAGE),
        )?;
        let field = self
            .all_corrections(&placement.rover, &near, Some(MAX_FIELD_ARROWS))
            .await?;
        Ok(ReviewView {
            placement,
            locality_history,
            locality_model,
            sources,
            field,
        })
    }
}

impl Service {
    /// A page of correction history with each vector's stereo quality, for exports.
    ///
    /// # Errors
    /// As [`Service::corrections`]; internal when an observation is missing.
    pub async fn export_page(
        &self,
        rover: &str,
        filter: &CorrectionFilter,
    ) -> Result<(Vec<(CorrectionRecord, ObservationQuality)>, Option<i64>), Problem> {
        let (items, next) = self.corrections(rover, filter).await?;
        let ids: Vec<i64> = items.iter().map(|c| c.observation_id).collect();
        let quality: HashMap<i64, ObservationQuality> = self
            .store
            .observation_quality(&ids)
            .await?
            .into_iter()
            .map(|q| (q.id, q))
            .collect();
        let rows = items
            .into_iter()
            .map(|c| {
                let q = quality.get(&c.observation_id).cloned().ok_or_else(|| {
                    super::internal(&format!(
                        "observation {} of correction {} is missing",
                        c.observation_id, c.id
                    ))
                })?;
                Ok((c, q))
            })
            .collect::<Result<Vec<_>, Problem>>()?;
        Ok((rows, next))
    }

    /// Every vector the history filter picks from its cursor on (up to `limit` when
    /// given), for the field plot.
    ///
    /// # Errors
    /// As [`Service::corrections`].
    pub async fn all_corrections(
        &self,
        rover: &str,
        filter: &CorrectionFilter,
        limit: Option<usize>,
    ) -> Result<Vec<CorrectionRecord>, Problem> {
        let mut page = CorrectionFilter {
            limit: super::input::MAX_PAGE,
            ..filter.clone()
        };
        let mut out = Vec::new();
        loop {
            let (items, next) = self.corrections(rover, &page).await?;
            out.extend(items);
            if let Some(l) = limit
                && out.len() >= l
            {
                out.truncate(l);
                return Ok(out);
            }
            match next {
                Some(n) => page.after_id = Some(n),
                None => return Ok(out),
            }
        }
    }

    /// What a placement's locality plot shows: the plan, the rover's verified history
    /// `(distance to the reused vector, final error)` and its fitted model. The history
    /// and model are those of the current arm-model and stereo-pair versions, or of every
    /// version with `all_versions` (the model then fitted to them for this answer only).
    ///
    /// # Errors
    /// Not found for an unknown placement.
    pub async fn locality_data(
        &self,
        id: i64,
        all_versions: bool,
    ) -> Result<
        (
            super::placements::PlacementView,
            Vec<(f64, f64)>,
            Option<crate::epec::locality::LocalityModel>,
        ),
        Problem,
    > {
        let view = self.placement(id).await?;
        let history = self
            .store
            .locality_history(view.rec.rover_id, all_versions)
            .await?;
        let model = match all_versions {
            true if history.len() >= super::MIN_LOCALITY_SAMPLES => {
                let pairs = history.clone();
                tokio::task::spawn_blocking(move || fit_locality(&pairs).ok())
                    .await
                    .map_err(|e| internal(&e))?
            }
            true => None,
            false => self.locality_model(view.rec.rover_id).await?,
        };
        Ok((view, history, model))
    }

    /// One stored correction vector.
    ///
    /// # Errors
    /// Not found for an unknown id.
    pub async fn correction(&self, id: i64) -> Result<CorrectionRecord, Problem> {
        Ok(self.store.correction(id).await?)
    }

    /// The source vectors of a plan with their observations' flags, in two queries
    /// whatever their number (a cached correction's sources are up to 1,000 members):
    /// `(record, flags)` per id asked, the record `None` for a vector not found.
    ///
    /// # Errors
    /// From the database; internal for a stored flag list that does not parse.
    pub async fn sources_with_flags(
        &self,
        ids: &[i64],
    ) -> Result<
        Vec<(
            Option<CorrectionRecord>,
            Vec<crate::service::records::FlagDto>,
        )>,
        Problem,
    > {
        let records = self.store.corrections_by_id(ids).await?;
        let obs_ids: Vec<i64> = records.iter().map(|r| r.observation_id).collect();
        let quality = self.store.observation_quality(&obs_ids).await?;
        let mut flags_of = std::collections::HashMap::new();
        for q in quality {
            let flags: Vec<crate::service::records::FlagDto> =
                serde_json::from_str(&q.flags_json).map_err(|e| super::internal(&e))?;
            flags_of.insert(q.id, flags);
        }
        let by_id: std::collections::HashMap<i64, CorrectionRecord> =
            records.into_iter().map(|r| (r.id, r)).collect();
        Ok(ids
            .iter()
            .map(|id| {
                let rec = by_id.get(id).cloned();
                let flags = rec
                    .as_ref()
                    .and_then(|r| flags_of.get(&r.observation_id).cloned())
                    .unwrap_or_default();
                (rec, flags)
            })
            .collect())
    }

    /// The default report settings (`serve` flags).
    pub fn report_settings(&self) -> Settings {
        self.settings.report
    }

    /// The accepted vectors of a rover that `selection` picks, by id: of the current
    /// arm-model and stereo-pair versions unless `all_versions`.
    ///
    /// # Errors
    /// Not found for an unknown rover.
    pub async fn selected_vectors(
        &self,
        rover: &str,
        selection: &Selection,
    ) -> Result<Vec<CorrectionRecord>, Problem> {
        let view = self.rover_detail(rover).await?;
        let pair_ids: Vec<i64> = view.pairs.iter().map(|p| p.id).collect();
        let m = read(&self.vectors);
        let mut out: Vec<CorrectionRecord> = m
            .get(&view.rover.id)
            .map(|index| {
                index
                    .iter()
                    .filter(|c| {
                        c.accepted
                            && (selection.all_versions
                                || (c.arm_model_id == view.arm.id
                                    && pair_ids.contains(&c.stereo_pair_id)))
                            && selection.sol_min.is_none_or(|s| c.sol >= s.get())
                            && selection.sol_max.is_none_or(|s| c.sol <= s.get())
                            && selection.tool.as_ref().is_none_or(|t| &c.fiducial == t)
                    })
                    .cloned()
                    .collect()
            })
            .unwrap_or_default();
        out.sort_by_key(|c| c.id);
        Ok(out)
    }

    /// The degradation report of a rover.
    ///
    /// # Errors
    /// Not found for an unknown rover; invalid input for a bad setting.
    pub async fn degradation_report(
        &self,
        rover: &str,
        input: &DegradationInput,
    ) -> Result<DegradationView, Problem> {
        let vectors = self.selected_vectors(rover, &input.selection).await?;
        let mut arms: Vec<i64> = vectors.iter().map(|c| c.arm_model_version).collect();
        arms.sort_unstable();
        arms.dedup();
        let mut pairs: Vec<(String, i64)> = vectors
            .iter()
            .map(|c| (c.stereo_pair_name.clone(), c.stereo_pair_version))
            .collect();
        pairs.sort();
        pairs.dedup();
        let samples: Vec<Sample> = vectors
            .iter()
            .map(|c| Sample {
                id: c.id,
                sol: c.sol,
                location_m: c.location_m,
                correction_m: c.correction_m,
            })
            .collect();
        let settings = input.settings;
        let report =
            super::observations::off_the_async_workers(|| degradation(&samples, &settings))
                .map_err(|e| match e {
                    ReportError::Setting(detail) => Problem::invalid(detail),
                    ReportError::NonFinite(q) => match finite_result([f64::NAN], q) {
                        Err(p) => p,
                        Ok(()) => Problem::invalid(e.to_string()),
                    },
                })?;
        Ok(DegradationView {
            rover: rover.to_string(),
            selection: input.selection.clone(),
            settings,
            versions: VersionsUsed {
                arm_model_versions: arms,
                stereo_pairs: pairs,
            },
            report,
        })
    }
}

/// A degradation request as sent: each setting may override the service's default.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DegradationParams {
    /// Sol range, inclusive.
    pub sol_min: Option<i64>,
    /// Sol range, inclusive.
    pub sol_max: Option<i64>,
    /// Cell edge, metres.
    pub cell_m: Option<f64>,
    /// Level threshold, mm.
    pub threshold_mm: Option<f64>,
    /// Trend threshold, mm per 100 sols.
    pub trend_threshold_mm_per_100_sols: Option<f64>,
    /// Shift threshold, mm.
    pub shift_threshold_mm: Option<f64>,
    /// Recent window, sols.
    pub recent_sols: Option<i64>,
    /// Only this fiducial's vectors.
    pub tool: Option<String>,
    /// Every model version.
    pub all_versions: bool,
    /// Every vector in the answer.
    pub series: bool,
}

impl DegradationParams {
    /// Checked, over `defaults`.
    ///
    /// # Errors
    /// Invalid input naming the parameter.
    pub fn input(&self, defaults: Settings) -> Result<DegradationInput, Problem> {
        let bound =
            |name: &str, s: Option<i64>| s.map(|s| Sol::new(s).map_err(|e| e.at(name))).transpose();
        let selection = Selection {
            sol_min: bound("sol_min", self.sol_min)?,
            sol_max: bound("sol_max", self.sol_max)?,
            tool: self.tool.clone(),
            all_versions: self.all_versions,
        };
        if let (Some(a), Some(b)) = (selection.sol_min, selection.sol_max)
            && a > b
        {
            return Err(Problem::invalid(format!(
                "sol_min {} is after sol_max {}",
                a.get(),
                b.get()
            )));
        }
        let settings = Settings {
            cell_m: self.cell_m.unwrap_or(defaults.cell_m),
            level_threshold_mm: self.threshold_mm.unwrap_or(defaults.level_threshold_mm),
            trend_threshold_mm_per_100_sols: self
                .trend_threshold_mm_per_100_sols
                .unwrap_or(defaults.trend_threshold_mm_per_100_sols),
            shift_threshold_mm: self
                .shift_threshold_mm
                .unwrap_or(defaults.shift_threshold_mm),
            recent_sols: self.recent_sols.unwrap_or(defaults.recent_sols),
            change_alpha: defaults.change_alpha,
            include_series: self.series,
        };
        crate::report::degradation::check_settings(&settings)
            .map_err(|e| Problem::invalid(e.to_string()))?;
        Ok(DegradationInput {
            selection,
            settings,
        })
    }
}
