//! Observations (of fiducials, for corrections or verifications) and the correction vector
//! each one yields.

use sqlx::{Sqlite, Transaction};

use super::auth::{AuditContext, commit_audited};
use super::corrections::{CorrectionRecord, PoseCorrectionRecord, cell_key};
use super::{Store, StoreError, now};

/// An observation to store, with everything computed from it.
#[derive(Debug, Clone, PartialEq)]
pub struct NewObservation {
    /// Rover row id.
    pub rover_id: i64,
    /// Sol of the images.
    pub sol: i64,
    /// `observation` or `verification`.
    pub purpose: &'static str,
    /// Fiducial frame name.
    pub fiducial: String,
    /// Joint angles as JSON.
    pub joints_json: String,
    /// Arm-model row used.
    pub arm_model_id: i64,
    /// Stereo-pair row used.
    pub stereo_pair_id: i64,
    /// Left pixel.
    pub left_px: [f64; 2],
    /// Right pixel.
    pub right_px: [f64; 2],
    /// `p_kin`, metres.
    pub kinematic_m: [f64; 3],
    /// `p_vis`, metres.
    pub stereo_m: [f64; 3],
    /// Ray gap, metres.
    pub ray_gap_m: f64,
    /// Convergence angle, radians.
    pub convergence_angle_rad: f64,
    /// Ranges along the rays, metres.
    pub range_m: [f64; 2],
    /// Reprojection residuals, pixels.
    pub reprojection_px: [f64; 2],
    /// Predicted σ, metres.
    pub predicted_sigma_m: f64,
    /// Flags as JSON.
    pub flags_json: String,
    /// Whether the vector may be applied.
    pub accepted: bool,
    /// The product ids of the labels it was read from, as JSON (none when typed in).
    pub source_products_json: Option<String>,
    /// The gravity direction in the rover frame at image time (a unit vector), when given.
    pub gravity_rover: Option<[f64; 3]>,
    /// Joint temperatures at image time as a JSON object of °C, when given.
    pub temperatures_c_json: Option<String>,
    /// For a full-pose observation: its corners and fit as JSON (the service's shape).
    pub pose_json: Option<String>,
    /// For a full-pose observation: the rotation part of its pose correction.
    pub pose_correction: Option<PoseCorrectionRecord>,
    /// The correction's covariance, m², upper triangle `xx, xy, xz, yy, yz, zz`.
    pub covariance_m2: Option<[f64; 6]>,
    /// What the fiducial detector reported, as JSON.
    pub detector_json: Option<String>,
    /// Crops of the images around the fiducial, for an observation made from images
    /// (written with the observation; read back by [`Store::observation_crop`]).
    pub crops: Vec<NewCrop>,
}

/// A stored crop with its observation's id and eye first.
type CropRowOf = (
    i64,
    String,
    Vec<u8>,
    i64,
    i64,
    f64,
    f64,
    f64,
    f64,
    Option<String>,
);

/// A crop of one eye's image around the fiducial.
#[derive(Debug, Clone, PartialEq)]
pub struct NewCrop {
    /// `left` or `right`.
    pub eye: &'static str,
    /// A grey PNG of the sensor's values.
    pub png: Vec<u8>,
    /// The image pixel of the crop's first pixel.
    pub origin_px: [i64; 2],
    /// Where the fiducial was found, image pixels.
    pub found_px: [f64; 2],
    /// Where the arm predicted it, image pixels.
    pub predicted_px: [f64; 2],
    /// A tag's four corners found, image pixels, in the layout's order (empty for a ring).
    pub corners_px: Vec<[f64; 2]>,
}

impl NewObservation {
    /// The correction `p_kin − p_vis` and its length, as stored.
    pub fn correction(&self) -> ([f64; 3], f64) {
        let c = [
            self.kinematic_m[0] - self.stereo_m[0],
            self.kinematic_m[1] - self.stereo_m[1],
            self.kinematic_m[2] - self.stereo_m[2],
        ];
        (c, (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt())
    }

    /// The correction record this observation was stored with, given what the insert
    /// returned and the model versions used.
    pub fn correction_record(
        &self,
        observation_id: i64,
        correction_id: i64,
        created_at: &str,
        arm_model_version: i64,
        stereo_pair: (&str, i64),
    ) -> CorrectionRecord {
        let (correction_m, norm_m) = self.correction();
        CorrectionRecord {
            id: correction_id,
            rover_id: self.rover_id,
            observation_id,
            sol: self.sol,
            arm_model_id: self.arm_model_id,
            stereo_pair_id: self.stereo_pair_id,
            location_m: self.stereo_m,
            correction_m,
            norm_m,
            cell_key: cell_key(&self.stereo_m),
            accepted: self.accepted,
            created_at: created_at.to_string(),
            arm_model_version,
            stereo_pair_name: stereo_pair.0.to_string(),
            stereo_pair_version: stereo_pair.1,
            gravity_rover: self.gravity_rover,
            fiducial: self.fiducial.clone(),
            pose_correction: self.pose_correction,
            covariance_m2: self.covariance_m2,
        }
    }
}

/// A stored observation.
#[derive(Debug, Clone, PartialEq)]
pub struct ObservationRecord {
    /// Row id.
    pub id: i64,
    /// What was stored.
    pub data: NewObservation,
    /// RFC 3339.
    pub created_at: String,
    /// Its correction vector's id.
    pub correction_id: i64,
}

row_struct! {
    struct ObservationRow {
        id: i64,
        rover_id: i64,
        sol: i64,
        purpose: String,
        fiducial: String,
        joints_json: String,
        arm_model_id: i64,
        stereo_pair_id: i64,
        left_x_px: f64,
        left_y_px: f64,
        right_x_px: f64,
        right_y_px: f64,
        kin_x_m: f64,
        kin_y_m: f64,
        kin_z_m: f64,
        vis_x_m: f64,
        vis_y_m: f64,
        vis_z_m: f64,
        ray_gap_m: f64,
        convergence_angle_rad: f64,
        range_left_m: f64,
        range_right_m: f64,
        reprojection_left_px: f64,
        reprojection_right_px: f64,
        predicted_sigma_m: f64,
        flags_json: String,
        accepted: i64,
        created_at: String,
        correction_id: i64,
        source_products_json: Option<String>,
        gravity_x_rover: Option<f64>,
        gravity_y_rover: Option<f64>,
        gravity_z_rover: Option<f64>,
        temperatures_c_json: Option<String>,
        pose_json: Option<String>,
        detector_json: Option<String>,
        pose_correction_json: Option<String>,
        cov_xx_m2: Option<f64>,
        cov_xy_m2: Option<f64>,
        cov_xz_m2: Option<f64>,
        cov_yy_m2: Option<f64>,
        cov_yz_m2: Option<f64>,
        cov_zz_m2: Option<f64>,
    }
}

impl TryFrom<ObservationRow> for ObservationRecord {
    type Error = StoreError;
    fn try_from(r: ObservationRow) -> Result<Self, StoreError> {
        let purpose = match r.purpose.as_str() {
            "observation" => "observation",
            "verification" => "verification",
            other => {
                return Err(StoreError::Corrupt(format!(
                    "observation {} has purpose {other:?}",
                    r.id
                )));
            }
        };
        Ok(ObservationRecord {
            id: r.id,
            data: NewObservation {
                rover_id: r.rover_id,
                sol: r.sol,
                purpose,
                fiducial: r.fiducial,
                joints_json: r.joints_json,
                arm_model_id: r.arm_model_id,
                stereo_pair_id: r.stereo_pair_id,
                left_px: [r.left_x_px, r.left_y_px],
                right_px: [r.right_x_px, r.right_y_px],
                kinematic_m: [r.kin_x_m, r.kin_y_m, r.kin_z_m],
                stereo_m: [r.vis_x_m, r.vis_y_m, r.vis_z_m],
                ray_gap_m: r.ray_gap_m,
                convergence_angle_rad: r.convergence_angle_rad,
                range_m: [r.range_left_m, r.range_right_m],
                reprojection_px: [r.reprojection_left_px, r.reprojection_right_px],
                predicted_sigma_m: r.predicted_sigma_m,
                flags_json: r.flags_json,
                accepted: r.accepted != 0,
                source_products_json: r.source_products_json,
                gravity_rover: gravity(
                    r.id,
                    [r.gravity_x_rover, r.gravity_y_rover, r.gravity_z_rover],
                )?,
                temperatures_c_json: r.temperatures_c_json,
                pose_json: r.pose_json,
                detector_json: r.detector_json,
                crops: Vec::new(),
                pose_correction: r
                    .pose_correction_json
                    .as_deref()
                    .map(PoseCorrectionRecord::from_json)
                    .transpose()?,
                covariance_m2: match [
                    r.cov_xx_m2,
                    r.cov_xy_m2,
                    r.cov_xz_m2,
                    r.cov_yy_m2,
                    r.cov_yz_m2,
                    r.cov_zz_m2,
                ] {
                    [Some(a), Some(b), Some(c), Some(d), Some(e), Some(f)] => {
                        Some([a, b, c, d, e, f])
                    }
                    [None, None, None, None, None, None] => None,
                    _ => {
                        return Err(StoreError::Corrupt(format!(
                            "observation {} has a partial covariance",
                            r.id
                        )));
                    }
                },
            },
            created_at: r.created_at,
            correction_id: r.correction_id,
        })
    }
}

/// A stored gravity vector: all three components or none.
fn gravity(id: i64, g: [Option<f64>; 3]) -> Result<Option<[f64; 3]>, StoreError> {
    match g {
        [Some(x), Some(y), Some(z)] => Ok(Some([x, y, z])),
        [None, None, None] => Ok(None),
        _ => Err(StoreError::Corrupt(format!(
            "observation {id} has a partial gravity vector"
        ))),
    }
}

/// Insert an observation and its correction (anchored at `p_vis`, with its R*Tree row)
/// inside `tx`.
pub(super) async fn insert_observation(
    tx: &mut Transaction<'_, Sqlite>,
    o: &NewObservation,
) -> Result<(i64, i64, String), StoreError> {
    let created_at = now();
    let id: i64 = sqlx::query_scalar(
        "INSERT INTO observations (rover_id, sol, purpose, fiducial, joints_json, arm_model_id, stereo_pair_id,
            left_x_px, left_y_px, right_x_px, right_y_px, kin_x_m, kin_y_m, kin_z_m, vis_x_m, vis_y_m, vis_z_m,
            ray_gap_m, convergence_angle_rad, range_left_m, range_right_m, reprojection_left_px, reprojection_right_px,
            predicted_sigma_m, flags_json, accepted, created_at, source_products_json,
            gravity_x_rover, gravity_y_rover, gravity_z_rover, temperatures_c_json, pose_json, detector_json)
         VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?) RETURNING id",
    )
    .bind(o.rover_id)
    .bind(o.sol)
    .bind(o.purpose)
    .bind(&o.fiducial)
    .bind(&o.joints_json)
    .bind(o.arm_model_id)
    .bind(o.stereo_pair_id)
    .bind(o.left_px[0])
    .bind(o.left_px[1])
    .bind(o.right_px[0])
    .bind(o.right_px[1])
    .bind(o.kinematic_m[0])
    .bind(o.kinematic_m[1])
    .bind(o.kinematic_m[2])
    .bind(o.stereo_m[0])
    .bind(o.stereo_m[1])
    .bind(o.stereo_m[2])
    .bind(o.ray_gap_m)
    .bind(o.convergence_angle_rad)
    .bind(o.range_m[0])
    .bind(o.range_m[1])
    .bind(o.reprojection_px[0])
    .bind(o.reprojection_px[1])
    .bind(o.predicted_sigma_m)
    .bind(&o.flags_json)
    .bind(i64::from(o.accepted))
    .bind(&created_at)
    .bind(&o.source_products_json)
    .bind(o.gravity_rover.map(|g| g[0]))
    .bind(o.gravity_rover.map(|g| g[1]))
    .bind(o.gravity_rover.map(|g| g[2]))
    .bind(&o.temperatures_c_json)
    .bind(&o.pose_json)
    .bind(&o.detector_json)
    .fetch_one(&mut **tx)
    .await?;
    let (c, norm) = o.correction();
    let [x, y, z] = o.stereo_m;
    let key = cell_key(&o.stereo_m);
    let correction_id: i64 = sqlx::query_scalar(
        "INSERT INTO corrections (rover_id, observation_id, sol, arm_model_id, stereo_pair_id, x_m, y_m, z_m, cx_m, cy_m, cz_m, norm_m, cell_key, accepted, created_at,
            gravity_x_rover, gravity_y_rover, gravity_z_rover, fiducial, pose_correction_json,
            cov_xx_m2, cov_xy_m2, cov_xz_m2, cov_yy_m2, cov_yz_m2, cov_zz_m2)
         VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?) RETURNING id",
    )
    .bind(o.rover_id)
    .bind(id)
    .bind(o.sol)
    .bind(o.arm_model_id)
    .bind(o.stereo_pair_id)
    .bind(x)
    .bind(y)
    .bind(z)
    .bind(c[0])
    .bind(c[1])
    .bind(c[2])
    .bind(norm)
    .bind(key)
    .bind(i64::from(o.accepted))
    .bind(&created_at)
    .bind(o.gravity_rover.map(|g| g[0]))
    .bind(o.gravity_rover.map(|g| g[1]))
    .bind(o.gravity_rover.map(|g| g[2]))
    .bind(&o.fiducial)
    .bind(
        o.pose_correction
            .as_ref()
            .map(PoseCorrectionRecord::to_json)
            .transpose()?,
    )
    .bind(o.covariance_m2.map(|c| c[0]))
    .bind(o.covariance_m2.map(|c| c[1]))
    .bind(o.covariance_m2.map(|c| c[2]))
    .bind(o.covariance_m2.map(|c| c[3]))
    .bind(o.covariance_m2.map(|c| c[4]))
    .bind(o.covariance_m2.map(|c| c[5]))
    .fetch_one(&mut **tx)
    .await?;
    sqlx::query("INSERT INTO corrections_rtree (id, min_x, max_x, min_y, max_y, min_z, max_z) VALUES (?, ?, ?, ?, ?, ?, ?)")
        .bind(correction_id)
        .bind(x)
        .bind(x)
        .bind(y)
        .bind(y)
        .bind(z)
        .bind(z)
        .execute(&mut **tx)
        .await?;
    for c in &o.crops {
        sqlx::query(
            "INSERT INTO observation_crops (observation_id, eye, png, origin_sample_px, origin_line_px,
                found_sample_px, found_line_px, predicted_sample_px, predicted_line_px, corners_json)
             VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
        )
        .bind(id)
        .bind(c.eye)
        .bind(&c.png)
        .bind(c.origin_px[0])
        .bind(c.origin_px[1])
        .bind(c.found_px[0])
        .bind(c.found_px[1])
        .bind(c.predicted_px[0])
        .bind(c.predicted_px[1])
        .bind(if c.corners_px.is_empty() {
            None
        } else {
            Some(serde_json::to_string(&c.corners_px).map_err(|e| StoreError::Corrupt(e.to_string()))?)
        })
        .execute(&mut **tx)
        .await?;
    }
    Ok((id, correction_id, created_at))
}

impl Store {
    /// Store observations (and their corrections) all or nothing; returns each
    /// `(observation id, correction id, created_at)`.
    ///
    /// # Errors
    /// [`StoreError`]; on any error nothing is stored.
    pub async fn insert_observations(
        &self,
        items: &[NewObservation],
        audit: Option<&AuditContext>,
    ) -> Result<Vec<(i64, i64, String)>, StoreError> {
        let started = std::time::Instant::now();
        let mut tx = self.write.begin().await?;
        let mut out = Vec::with_capacity(items.len());
        for o in items {
            out.push(insert_observation(&mut tx, o).await?);
        }
        // One row for the request: a single observation is named by its id, a batch by
        // the path it was posted to.
        let id = match out.as_slice() {
            [(id, _, _)] => Some(*id),
            _ => None,
        };
        commit_audited(tx, audit, id).await?;
        crate::metrics::global().record_db_write(started.elapsed().as_secs_f64());
        Ok(out)
    }

    /// The crops of the observations `ids` (those made from images), with their
    /// observation's id, in one query.
    ///
    /// # Errors
    /// A database failure.
    pub async fn observation_crops(&self, ids: &[i64]) -> Result<Vec<(i64, NewCrop)>, StoreError> {
        let list = serde_json::to_string(ids).map_err(|e| StoreError::Corrupt(e.to_string()))?;
        let rows: Vec<CropRowOf> = sqlx::query_as(
            "SELECT observation_id, eye, png, origin_sample_px, origin_line_px, found_sample_px,
                found_line_px, predicted_sample_px, predicted_line_px, corners_json
             FROM observation_crops WHERE observation_id IN (SELECT value FROM json_each(?))
             ORDER BY observation_id, eye",
        )
        .bind(list)
        .fetch_all(&self.pool)
        .await?;
        rows.into_iter()
            .map(|(id, eye, png, os, ol, fs, fl, ps, pl, corners)| {
                let corners_px = match corners {
                    None => Vec::new(),
                    Some(text) => serde_json::from_str(&text).map_err(|e| {
                        StoreError::Corrupt(format!("the corners of observation {id}'s crop: {e}"))
                    })?,
                };
                Ok((
                    id,
                    NewCrop {
                        eye: if eye == "left" { "left" } else { "right" },
                        png,
                        origin_px: [os, ol],
                        found_px: [fs, fl],
                        predicted_px: [ps, pl],
                        corners_px,
                    },
                ))
            })
            .collect()
    }

    /// The crop of one eye of an observation, when it was made from images.
    ///
    /// # Errors
    /// [`StoreError::NotFound`] when the observation has no crop for that eye.
    pub async fn observation_crop(&self, id: i64, eye: &str) -> Result<NewCrop, StoreError> {
        self.observation_crops(&[id])
            .await?
            .into_iter()
            .find(|(_, c)| c.eye == eye)
            .map(|(_, c)| c)
            .ok_or_else(|| StoreError::NotFound(format!("the {eye} crop of observation {id}")))
    }

    /// An observation by id.
    ///
    /// # Errors
    /// [`StoreError::NotFound`].
    pub async fn observation(&self, id: i64) -> Result<ObservationRecord, StoreError> {
        let row = sqlx::query_as::<_, ObservationRow>(
            "SELECT o.*, c.id AS correction_id, c.pose_correction_json, c.cov_xx_m2, c.cov_xy_m2, c.cov_xz_m2, c.cov_yy_m2, c.cov_yz_m2, c.cov_zz_m2 FROM observations o JOIN corrections c ON c.observation_id = o.id WHERE o.id = ?",
        )
        .bind(id)
        .fetch_optional(&self.pool)
        .await?
        .ok_or_else(|| StoreError::NotFound(format!("observation {id}")))?;
        row.try_into()
    }
}
