//! Recording fiducial observations (single and batch), reading them back, and the
//! correction history they build.

use std::collections::HashMap;
use std::sync::Arc;

use nalgebra::Vector3;

use super::input::{CorrectionFilter, ObservationInput, Pixel, Sighting};
use super::records::{CornerResult, FlagDto, PoseCorrectionDto, PoseDetail};
use super::{RoverModels, Service, internal, unknown};
use crate::epec::locality::LocalityModel;
use crate::epec::observation::{Flag, Observation, QualitySettings, observe};
use crate::epec::outlier::{
    CalibratedSettings, FieldVariation, Neighbour, calibrated_outlier_test,
};
use crate::epec::pose::{
    CornerPixels, PoseCorrection, PoseObservation, PoseObservationInput, observe_pose,
};
use crate::geometry::camera::CameraModel;
use crate::problem::{Problem, finite_result};
use crate::store::{
    AuditContext, CorrectionQuery, CorrectionRecord, NewObservation, PoseCorrectionRecord,
    StereoPairRecord,
};

/// Neighbours within this distance take part in the outlier test, metres.
pub const OUTLIER_RADIUS_M: f64 = 0.10;

/// At most this many of the nearest neighbours take part (a robust median needs a few
/// dozen, not every vector of a dense store).
pub const OUTLIER_NEIGHBOURS: usize = 25;

/// Largest batch of observations, to bound one transaction.
pub const MAX_BATCH: usize = 1000;

/// An observation as computed, before it is stored.
pub(super) struct Computed {
    pub observation: Observation,
    pub new: NewObservation,
    pub flags: Vec<FlagDto>,
    pub pair: StereoPairRecord,
}

/// A stored observation with what was computed from it.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedObservation {
    /// Observation id.
    pub id: i64,
    /// Its correction vector's id.
    pub correction_id: i64,
    /// Rover name.
    pub rover: String,
    /// What was stored.
    pub data: NewObservation,
    /// Quality flags.
    pub flags: Vec<FlagDto>,
    /// Arm-model version used.
    pub arm_model_version: i64,
    /// Stereo-pair name and version used.
    pub stereo_pair: (String, i64),
    /// RFC 3339.
    pub created_at: String,
}

/// Run CPU-heavy work where it does not stall the async workers: on a multi-threaded
/// runtime (the service) the worker hands its other tasks over while `work` runs; on a
/// current-thread runtime (a command-line tool) there are no other tasks to stall.
pub(super) fn off_the_async_workers<T>(work: impl FnOnce() -> T) -> T {
    match tokio::runtime::Handle::try_current().map(|h| h.runtime_flavor()) {
        Ok(tokio::runtime::RuntimeFlavor::MultiThread) => tokio::task::block_in_place(work),
        _ => work(),
    }
}

/// A stored upper triangle as the symmetric matrix.
pub fn symmetric(c: &[f64; 6]) -> nalgebra::Matrix3<f64> {
    nalgebra::Matrix3::new(c[0], c[1], c[2], c[1], c[3], c[4], c[2], c[4], c[5])
}

/// The upper triangle `xx, xy, xz, yy, yz, zz` of a symmetric matrix, as stored.
pub fn upper_triangle(m: &nalgebra::Matrix3<f64>) -> [f64; 6] {
    [
        m[(0, 0)],
        m[(0, 1)],
        m[(0, 2)],
        m[(1, 1)],
        m[(1, 2)],
        m[(2, 2)],
    ]
}

/// A stored covariance as a row-major matrix, and the standard deviations along its
/// principal axes, largest first, m.
pub fn covariance_view(c: &[f64; 6]) -> ([[f64; 3]; 3], [f64; 3]) {
    let m = symmetric(c);
    let mut e: Vec<f64> = m
        .symmetric_eigenvalues()
        .iter()
        .map(|x| x.max(0.0).sqrt())
        .collect();
    e.sort_by(|a, b| b.total_cmp(a));
    (rows(&m), [e[0], e[1], e[2]])
}

/// A row-major matrix.
pub(super) fn rows(m: &nalgebra::Matrix3<f64>) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|i| [m[(i, 0)], m[(i, 1)], m[(i, 2)]])
}

/// The wire form of a pose correction, its numbers checked finite.
pub(super) fn pose_correction_dto(c: &PoseCorrection) -> Result<PoseCorrectionDto, Problem> {
    let rotation = rows(c.rotation.matrix());
    let dto = PoseCorrectionDto {
        rotation,
        translation_m: c.translation_m.into(),
        pointing_correction_rad: c.pointing_correction_rad,
        angle_rad: angle_of_rows(&rotation),
    };
    finite_result(
        dto.rotation
            .iter()
            .flatten()
            .chain(&dto.translation_m)
            .chain(&dto.pointing_correction_rad)
            .chain([&dto.angle_rad])
            .copied(),
        "pose_correction",
    )?;
    Ok(dto)
}

/// The pose correction of a stored full-pose vector (its translation is the vector).
pub fn stored_pose_correction(c: &CorrectionRecord) -> Option<PoseCorrectionDto> {
    c.pose_correction
        .as_ref()
        .map(|p| pose_correction_of_record(p, c.correction_m))
}

/// The wire form of a stored pose correction whose translation is `translation_m`.
pub(super) fn pose_correction_of_record(
    p: &PoseCorrectionRecord,
    translation_m: [f64; 3],
) -> PoseCorrectionDto {
    PoseCorrectionDto {
        rotation: p.rotation,
        translation_m,
        pointing_correction_rad: p.pointing_correction_rad,
        angle_rad: angle_of_rows(&p.rotation),
    }
}

/// A row-major matrix as a matrix.
pub(super) fn matrix_of_rows(r: &[[f64; 3]; 3]) -> nalgebra::Matrix3<f64> {
    nalgebra::Matrix3::from_fn(|i, j| r[i][j])
}

/// The angle of a row-major rotation, radians: computed from the numbers as stored, so
/// that an answer and every later read of it agree to the bit.
fn angle_of_rows(r: &[[f64; 3]; 3]) -> f64 {
    let q = nalgebra::UnitQuaternion::from_rotation_matrix(
        &nalgebra::Rotation3::from_matrix_unchecked(matrix_of_rows(r)),
    );
    crate::geometry::se3::so3_log(&q).norm()
}

/// What a full-pose fit found, as stored and answered.
fn pose_detail(p: &PoseObservation, sent: &[[Pixel; 2]]) -> Result<PoseDetail, Problem> {
    let corners: Vec<CornerResult> = p
        .corners
        .iter()
        .zip(sent)
        .map(|(c, [l, r])| CornerResult {
            left_pixel: l.raw(),
            right_pixel: r.raw(),
            stereo_position_m: c.stereo_position_m.into(),
            ray_gap_m: c.ray_gap_m,
            fit_residual_m: c.fit_residual_m,
            fit_reprojection_px: c.fit_reprojection_px,
        })
        .collect();
    for c in &corners {
        finite_result(
            c.stereo_position_m
                .iter()
                .chain(&c.fit_reprojection_px)
                .chain([&c.ray_gap_m, &c.fit_residual_m])
                .copied(),
            "corners",
        )?;
    }
    let detail = PoseDetail {
        corners,
        fit_rms_residual_m: p.fit_rms_residual_m,
        kinematic_rotation: rows(&p.kinematic_pose.rotation.to_rotation_matrix().into_inner()),
        stereo_rotation: rows(&p.stereo_pose.rotation.to_rotation_matrix().into_inner()),
        pose_correction: pose_correction_dto(&p.correction)?,
    };
    finite_result(
        detail
            .kinematic_rotation
            .iter()
            .chain(&detail.stereo_rotation)
            .flatten()
            .chain([&detail.fit_rms_residual_m])
            .copied(),
        "pose fit",
    )?;
    Ok(detail)
}

fn flag_dto(f: &Flag) -> FlagDto {
    FlagDto {
        code: f.code().into(),
        message: f.message(),
        rejects: f.rejects(),
    }
}

impl Service {
    /// Compute an observation with `models` and test it against its stored neighbours
    /// (and `extra_neighbours`, the accepted `(anchor, vector, covariance)`s of earlier
    /// items of the same batch).
    pub(super) async fn compute(
        &self,
        models: &RoverModels,
        input: &ObservationInput,
        purpose: &'static str,
        extra_neighbours: &[(Vector3<f64>, Vector3<f64>, nalgebra::Matrix3<f64>)],
    ) -> Result<Computed, Problem> {
        let pair = self
            .pair_models(models.rover.id, &input.stereo_pair)
            .await?;
        let growth = self.locality_model(models.rover.id).await?;
        self.compute_with(
            models,
            &pair,
            input,
            purpose,
            extra_neighbours,
            growth.as_ref(),
        )
    }

    /// The CPU part of [`Service::compute`], with the stereo pair resolved.
    fn compute_with(
        &self,
        models: &RoverModels,
        (pair, cams): &(StereoPairRecord, Arc<(CameraModel, CameraModel)>),
        input: &ObservationInput,
        purpose: &'static str,
        extra_neighbours: &[(Vector3<f64>, Vector3<f64>, nalgebra::Matrix3<f64>)],
        growth: Option<&LocalityModel>,
    ) -> Result<Computed, Problem> {
        let arm = &models.arm;
        let q = input.joints.as_slice();
        if q.len() != arm.joints().len() {
            return Err(Problem::invalid(format!(
                "joints_rad needs {} joint angles, got {}",
                arm.joints().len(),
                q.len()
            )));
        }
        if arm.tool(&input.fiducial).is_err() {
            return Err(unknown("fiducial", &input.fiducial));
        }
        // A fiducial cannot be seen off the image: such pixels are a mistake, not a doubt.
        let named_pixels: Vec<(String, &Pixel, String)> = match &input.sighting {
            Sighting::Point { left, right } => vec![
                ("left".into(), left, "left_pixel".into()),
                ("right".into(), right, "right_pixel".into()),
            ],
            Sighting::Corners(c) => c
                .iter()
                .enumerate()
                .flat_map(|(i, [l, r])| {
                    [
                        ("left".to_string(), l, format!("corners[{i}].left_pixel")),
                        ("right".to_string(), r, format!("corners[{i}].right_pixel")),
                    ]
                })
                .collect(),
        };
        for (eye, p, name) in &named_pixels {
            let cam = if eye == "left" { &cams.0 } else { &cams.1 };
            let v = p.vector();
            if !cam.contains(&v) {
                let dims = cam.dimensions_px().unwrap_or([0, 0]);
                return Err(Problem::invalid(format!(
                    "{name} ({}, {}) is outside the {eye} image ({} x {} px)",
                    v.x, v.y, dims[0], dims[1]
                ))
                .with("field", serde_json::json!(name)));
            }
        }
        let settings = QualitySettings {
            sigma_px: pair.pixel_sigma_px,
            ..QualitySettings::default()
        };
        let (mut observation, pose) = match &input.sighting {
            Sighting::Point { left, right } => {
                let obs_input = crate::epec::observation::ObservationInput {
                    joints_rad: q.to_vec(),
                    fiducial: input.fiducial.clone(),
                    left_pixel: left.vector(),
                    right_pixel: right.vector(),
                };
                let o =
                    observe(arm, &cams.0, &cams.1, &obs_input, &settings).map_err(Problem::from)?;
                (o, None)
            }
            Sighting::Corners(c) => {
                let pose_input = PoseObservationInput {
                    joints_rad: q.to_vec(),
                    fiducial: input.fiducial.clone(),
                    corners: c
                        .iter()
                        .map(|[l, r]| CornerPixels {
                            left_px: l.vector(),
                            right_px: r.vector(),
                        })
                        .collect(),
                };
                let p = observe_pose(arm, &cams.0, &cams.1, &pose_input, &settings)
                    .map_err(Problem::from)?;
                let detail = pose_detail(&p, c)?;
                (p.observation, Some(detail))
            }
        };
        let o = &observation;
        for (values, quantity) in [
            (o.kinematic_position_m.as_slice(), "kinematic_position_m"),
            (o.stereo_position_m.as_slice(), "stereo_position_m"),
            (o.correction_m.as_slice(), "correction_m"),
            (
                &[o.ray_gap_m, o.convergence_angle_rad, o.predicted_sigma_m][..],
                "stereo quality figures",
            ),
            (&o.range_m[..], "range_m"),
            (&o.reprojection_residual_px[..], "reprojection_residual_px"),
            (o.covariance_m2.as_slice(), "covariance_m2"),
        ] {
            finite_result(values.iter().copied(), quantity)?;
        }
        if let Some(fraction) = input.detector.and_then(|d| d.saturation_fraction)
            && fraction > 0.0
        {
            observation.flags.push(Flag::Saturated { fraction });
        }
        if observation.accepted() {
            let p = observation.stereo_position_m;
            let stored = self.nearest_vectors(
                models.rover.id,
                models.arm_rec.id,
                &p.into(),
                OUTLIER_RADIUS_M,
                OUTLIER_NEIGHBOURS,
            );
            // A vector stored before covariances were kept stands in with the new one's
            // (the same place, so nearly the same stereo geometry).
            let own = observation.covariance_m2;
            let mut neighbours: Vec<Neighbour> = stored
                .iter()
                .map(|(c, _)| Neighbour {
                    correction_m: Vector3::from(c.correction_m),
                    covariance_m2: c.covariance_m2.as_ref().map_or(own, symmetric),
                    offset_m: Vector3::from(c.location_m) - p,
                })
                .collect();
            neighbours.extend(
                extra_neighbours
                    .iter()
                    .filter(|(at, _, _)| (at - p).norm() <= OUTLIER_RADIUS_M)
                    .map(|(at, c, cov)| Neighbour {
                        correction_m: *c,
                        covariance_m2: *cov,
                        offset_m: at - p,
                    }),
            );
            let test = calibrated_outlier_test(
                &observation.correction_m,
                &own,
                &neighbours,
                &CalibratedSettings {
                    false_alarm_probability: self.settings.outlier_false_alarm_probability,
                    // The rover's locality growth, or the prior until it has one.
                    field: Some(growth.map_or(FieldVariation::PRIOR, |m| {
                        FieldVariation::from_growth(m.k1, m.k2)
                    })),
                },
            )
            .map_err(|e| Problem::invalid(e.to_string()))?;
            if let (true, Some(d2)) = (test.is_outlier, test.mahalanobis_squared) {
                observation.flags.push(Flag::Outlier {
                    mahalanobis: d2.sqrt(),
                    threshold: test.threshold.sqrt(),
                    false_alarm_probability: self.settings.outlier_false_alarm_probability,
                    neighbours: test.neighbours_used,
                });
            }
        }
        let flags: Vec<FlagDto> = observation.flags.iter().map(flag_dto).collect();
        let new = NewObservation {
            rover_id: models.rover.id,
            sol: input.sol.get(),
            purpose,
            fiducial: input.fiducial.clone(),
            joints_json: serde_json::to_string(q).map_err(|e| internal(&e))?,
            arm_model_id: models.arm_rec.id,
            stereo_pair_id: pair.id,
            left_px: input.sighting.summary_pixels().0,
            right_px: input.sighting.summary_pixels().1,
            kinematic_m: observation.kinematic_position_m.into(),
            stereo_m: observation.stereo_position_m.into(),
            ray_gap_m: observation.ray_gap_m,
            convergence_angle_rad: observation.convergence_angle_rad,
            range_m: observation.range_m,
            reprojection_px: observation.reprojection_residual_px,
            predicted_sigma_m: observation.predicted_sigma_m,
            flags_json: serde_json::to_string(&flags).map_err(|e| internal(&e))?,
            accepted: observation.accepted(),
            source_products_json: if input.source_products.is_empty() {
                None
            } else {
                Some(serde_json::to_string(&input.source_products).map_err(|e| internal(&e))?)
            },
            gravity_rover: input.gravity_rover.map(|g| g.raw()),
            temperatures_c_json: if input.temperatures_c.readings().is_empty() {
                None
            } else {
                Some(
                    serde_json::to_string(input.temperatures_c.readings())
                        .map_err(|e| internal(&e))?,
                )
            },
            pose_correction: pose.as_ref().map(|d| PoseCorrectionRecord {
                rotation: d.pose_correction.rotation,
                pointing_correction_rad: d.pose_correction.pointing_correction_rad,
            }),
            covariance_m2: Some(upper_triangle(&observation.covariance_m2)),
            crops: Vec::new(),
            detector_json: input
                .detector
                .as_ref()
                .map(serde_json::to_string)
                .transpose()
                .map_err(|e| internal(&e))?,
            pose_json: pose
                .as_ref()
                .map(serde_json::to_string)
                .transpose()
                .map_err(|e| internal(&e))?,
        };
        Ok(Computed {
            observation,
            new,
            flags,
            pair: pair.clone(),
        })
    }

    /// The correction record of a committed observation.
    pub(super) fn committed_vector(
        models: &RoverModels,
        c: &Computed,
        observation_id: i64,
        correction_id: i64,
        created_at: &str,
    ) -> CorrectionRecord {
        c.new.correction_record(
            observation_id,
            correction_id,
            created_at,
            models.arm_rec.version,
            (&c.pair.name, c.pair.version),
        )
    }

    pub(super) async fn store_computed(
        &self,
        models: &RoverModels,
        computed: Vec<Computed>,
        audit: Option<&AuditContext>,
    ) -> Result<Vec<RecordedObservation>, Problem> {
        let news: Vec<NewObservation> = computed.iter().map(|c| c.new.clone()).collect();
        let ids = self.store.insert_observations(&news, audit).await?;
        self.commit_vectors(ids.iter().zip(&computed).map(|((oid, cid, created), c)| {
            Self::committed_vector(models, c, *oid, *cid, created)
        }));
        Ok(ids
            .into_iter()
            .zip(computed)
            .map(|((id, correction_id, created_at), c)| RecordedObservation {
                id,
                correction_id,
                rover: models.rover.name.clone(),
                data: c.new,
                flags: c.flags,
                arm_model_version: models.arm_rec.version,
                stereo_pair: (c.pair.name, c.pair.version),
                created_at,
            })
            .collect())
    }

    /// Record a fiducial observation: computes `p_kin`, `p_vis`, the correction and its
    /// quality, tests it against its neighbours, and stores both.
    ///
    /// # Errors
    /// Not found for an unknown rover; invalid input for a wrong joint count, an unknown
    /// fiducial or stereo pair, or pixels off the image; impossible when the stereo rays
    /// cannot be triangulated.
    pub async fn record_observation(
        &self,
        rover: &str,
        input: &ObservationInput,
        audit: Option<&AuditContext>,
    ) -> Result<RecordedObservation, Problem> {
        let models = self.current_models(rover).await?;
        let computed = self.compute(&models, input, "observation", &[]).await?;
        self.store_computed(&models, vec![computed], audit)
            .await?
            .pop()
            .ok_or_else(|| internal(&"no observation stored"))
    }

    /// Record a sol's observations at once: all are stored, or none (the first invalid
    /// one is named in the problem's `location`, `observations[i]`). Each is tested against
    /// the stored vectors and the accepted ones before it in the batch.
    ///
    /// # Errors
    /// As [`Service::record_observation`], and invalid input for an empty batch or one
    /// over [`MAX_BATCH`].
    pub async fn record_batch(
        &self,
        rover: &str,
        inputs: &[ObservationInput],
        audit: Option<&AuditContext>,
    ) -> Result<Vec<RecordedObservation>, Problem> {
        if inputs.is_empty() || inputs.len() > MAX_BATCH {
            return Err(Problem::invalid(format!(
                "a batch holds 1 to {MAX_BATCH} observations"
            )));
        }
        let models = self.current_models(rover).await?;
        let mut pairs = HashMap::new();
        for (i, o) in inputs.iter().enumerate() {
            if !pairs.contains_key(&o.stereo_pair) {
                let pair = self
                    .pair_models(models.rover.id, &o.stereo_pair)
                    .await
                    .map_err(|e| e.at(&format!("observations[{i}]")))?;
                pairs.insert(o.stereo_pair.clone(), pair);
            }
        }
        let growth = self.locality_model(models.rover.id).await?;
        // Up to a thousand triangulations with covariances: not on an async worker.
        let computed = off_the_async_workers(|| {
            let mut computed = Vec::with_capacity(inputs.len());
            let mut earlier: Vec<(Vector3<f64>, Vector3<f64>, nalgebra::Matrix3<f64>)> = Vec::new();
            for (i, o) in inputs.iter().enumerate() {
                let pair = &pairs[&o.stereo_pair];
                let c = self
                    .compute_with(&models, pair, o, "observation", &earlier, growth.as_ref())
                    .map_err(|e| e.at(&format!("observations[{i}]")))?;
                if c.new.accepted {
                    earlier.push((
                        c.observation.stereo_position_m,
                        c.observation.correction_m,
                        c.observation.covariance_m2,
                    ));
                }
                computed.push(c);
            }
            Ok::<_, Problem>(computed)
        })?;
        self.store_computed(&models, computed, audit).await
    }

    /// One stored observation.
    ///
    /// # Errors
    /// Not found for an unknown id.
    pub async fn observation(&self, id: i64) -> Result<RecordedObservation, Problem> {
        let rec = self.store.observation(id).await?;
        let rover = self.store.rover_by_id(rec.data.rover_id).await?;
        let arm = self.store.arm_model(rec.data.arm_model_id).await?;
        let pair = self.store.stereo_pair(rec.data.stereo_pair_id).await?;
        let flags: Vec<FlagDto> =
            serde_json::from_str(&rec.data.flags_json).map_err(|e| internal(&e))?;
        Ok(RecordedObservation {
            id: rec.id,
            correction_id: rec.correction_id,
            rover: rover.name,
            data: rec.data,
            flags,
            arm_model_version: arm.version,
            stereo_pair: (pair.name, pair.version),
            created_at: rec.created_at,
        })
    }

    /// Correction history of a rover, by id: near a point (from the in-memory index, with
    /// each vector's distance), or all, filtered by sol and acceptance; a page and the
    /// cursor of the next one.
    ///
    /// # Errors
    /// Not found for an unknown rover.
    pub async fn corrections(
        &self,
        rover: &str,
        filter: &CorrectionFilter,
    ) -> Result<(Vec<CorrectionRecord>, Option<i64>), Problem> {
        let rover = self.rover(rover).await?;
        let sol_min = filter.sol_min.map(|s| s.get());
        let sol_max = filter.sol_max.map(|s| s.get());
        match filter.near {
            // Near a point, the in-memory index answers (the same filters as the SQL below).
            Some((p, r)) => {
                // The page size goes into the index's walk: one more than a page is
                // kept (to know whether another follows), never every match.
                let page = usize::try_from(filter.limit).unwrap_or(0).saturating_add(1);
                let mut found: Vec<CorrectionRecord> =
                    self.vectors_near_first(rover.id, &p, r, page, |c| {
                        (!filter.accepted_only || c.accepted)
                            && sol_min.is_none_or(|s| c.sol >= s)
                            && sol_max.is_none_or(|s| c.sol <= s)
                            && filter.after_id.is_none_or(|a| c.id > a)
                    });
                let next = (found.len() as i64 > filter.limit).then(|| {
                    found.truncate(filter.limit as usize);
                    found.last().map(|c| c.id)
                });
                Ok((found, next.flatten()))
            }
            None => Ok(self
                .store
                .corrections(&CorrectionQuery {
                    rover_id: rover.id,
                    near: None,
                    arm_model_id: None,
                    accepted_only: filter.accepted_only,
                    sol_min,
                    sol_max,
                    after_id: filter.after_id,
                    limit: filter.limit,
                })
                .await?),
        }
    }
}
