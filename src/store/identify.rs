//! Identifications and the model versions proposed from them.

use sqlx::FromRow;

use super::{Store, StoreError, now};

/// An accepted point observation of a stereo pair, as the identification reads it.
#[derive(Debug, Clone, PartialEq, FromRow)]
pub struct IdentificationSighting {
    /// Observation id.
    pub id: i64,
    /// Its sol.
    pub sol: i64,
    /// The fiducial.
    pub fiducial: String,
    /// Joint angles as JSON.
    pub joints_json: String,
    /// Left pixel.
    pub left_x_px: f64,
    /// Left pixel.
    pub left_y_px: f64,
    /// Right pixel.
    pub right_x_px: f64,
    /// Right pixel.
    pub right_y_px: f64,
    /// The pixel σ of the pair version it was made with.
    pub pixel_sigma_px: f64,
}

/// An identification to store.
#[derive(Debug, Clone, PartialEq)]
pub struct NewIdentification {
    /// Rover row.
    pub rover_id: i64,
    /// `arm`, `camera` or `both`.
    pub scope: &'static str,
    /// Sol range asked for.
    pub sol_min: Option<i64>,
    /// Sol range asked for.
    pub sol_max: Option<i64>,
    /// Prior scale.
    pub prior_scale: f64,
    /// The nominal arm-model row.
    pub arm_model_id: i64,
    /// The nominal stereo-pair row.
    pub stereo_pair_id: i64,
    /// Observation ids used, JSON.
    pub observation_ids_json: String,
    /// The result, JSON.
    pub result_json: String,
    /// Who asked.
    pub actor: String,
}

/// A stored identification.
#[derive(Debug, Clone, PartialEq)]
pub struct IdentificationRecord {
    /// Row id.
    pub id: i64,
    /// What was stored.
    pub data: NewIdentification,
    /// Version of the arm model fitted.
    pub arm_model_version: i64,
    /// Name and version of the pair fitted.
    pub stereo_pair: (String, i64),
    /// RFC 3339.
    pub created_at: String,
}

#[derive(FromRow)]
struct IdentificationRow {
    id: i64,
    rover_id: i64,
    scope: String,
    sol_min: Option<i64>,
    sol_max: Option<i64>,
    prior_scale: f64,
    arm_model_id: i64,
    stereo_pair_id: i64,
    observation_ids_json: String,
    result_json: String,
    actor: String,
    created_at: String,
    arm_model_version: i64,
    stereo_pair_name: String,
    stereo_pair_version: i64,
}

impl TryFrom<IdentificationRow> for IdentificationRecord {
    type Error = StoreError;
    fn try_from(r: IdentificationRow) -> Result<Self, StoreError> {
        let scope = match r.scope.as_str() {
            "arm" => "arm",
            "camera" => "camera",
            "both" => "both",
            other => {
                return Err(StoreError::Corrupt(format!(
                    "identification {} has scope {other:?}",
                    r.id
                )));
            }
        };
        Ok(IdentificationRecord {
            id: r.id,
            data: NewIdentification {
                rover_id: r.rover_id,
                scope,
                sol_min: r.sol_min,
                sol_max: r.sol_max,
                prior_scale: r.prior_scale,
                arm_model_id: r.arm_model_id,
                stereo_pair_id: r.stereo_pair_id,
                observation_ids_json: r.observation_ids_json,
                result_json: r.result_json,
                actor: r.actor,
            },
            arm_model_version: r.arm_model_version,
            stereo_pair: (r.stereo_pair_name, r.stereo_pair_version),
            created_at: r.created_at,
        })
    }
}

const SELECT_IDENTIFICATION: &str = "SELECT i.*, a.version AS arm_model_version, s.name AS stereo_pair_name, s.version AS stereo_pair_version
     FROM identifications i JOIN arm_models a ON a.id = i.arm_model_id JOIN stereo_pairs s ON s.id = i.stereo_pair_id";

/// A proposed model version.
#[derive(Debug, Clone, PartialEq, FromRow)]
pub struct ProposalRecord {
    /// Row id.
    pub id: i64,
    /// The identification it came from.
    pub identification_id: i64,
    /// Rover row.
    pub rover_id: i64,
    /// `arm_model` or `stereo_pair`.
    pub kind: String,
    /// The model: an arm-model document, or `{"name", "left", "right", "pixel_sigma_px"}`.
    pub model_json: String,
    /// Who proposed it.
    pub proposed_by: String,
    /// RFC 3339.
    pub proposed_at: String,
    /// `proposed` or `approved`.
    pub status: String,
    /// Who approved it.
    pub approved_by: Option<String>,
    /// RFC 3339.
    pub approved_at: Option<String>,
    /// The version it became.
    pub version: Option<i64>,
}

impl Store {
    /// Accepted point observations (not verifications, not full-pose sightings) made with
    /// any version of the rover's named stereo pair, within the sol range, by id; at most
    /// `limit`.
    ///
    /// # Errors
    /// [`StoreError::Sqlx`].
    pub async fn identification_sightings(
        &self,
        rover_id: i64,
        pair: &str,
        sol_min: Option<i64>,
        sol_max: Option<i64>,
        limit: i64,
    ) -> Result<Vec<IdentificationSighting>, StoreError> {
        Ok(sqlx::query_as::<_, IdentificationSighting>(
            "SELECT o.id, o.sol, o.fiducial, o.joints_json, o.left_x_px, o.left_y_px, o.right_x_px,
                    o.right_y_px, s.pixel_sigma_px
             FROM observations o JOIN stereo_pairs s ON s.id = o.stereo_pair_id
             WHERE o.rover_id = ? AND s.name = ? AND o.accepted = 1 AND o.purpose = 'observation'
               AND o.pose_json IS NULL
               AND (? IS NULL OR o.sol >= ?) AND (? IS NULL OR o.sol <= ?)
             ORDER BY o.id LIMIT ?",
        )
        .bind(rover_id)
        .bind(pair)
        .bind(sol_min)
        .bind(sol_min)
        .bind(sol_max)
        .bind(sol_max)
        .bind(limit)
        .fetch_all(&self.pool)
        .await?)
    }

    /// Store an identification; returns its id and creation time.
    ///
    /// # Errors
    /// [`StoreError`].
    pub async fn insert_identification(
        &self,
        k: &NewIdentification,
    ) -> Result<(i64, String), StoreError> {
        let created_at = now();
        let started = std::time::Instant::now();
        let id: i64 = sqlx::query_scalar(
            "INSERT INTO identifications (rover_id, scope, sol_min, sol_max, prior_scale, arm_model_id,
                stereo_pair_id, observation_ids_json, result_json, actor, created_at)
             VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?) RETURNING id",
        )
        .bind(k.rover_id)
        .bind(k.scope)
        .bind(k.sol_min)
        .bind(k.sol_max)
        .bind(k.prior_scale)
        .bind(k.arm_model_id)
        .bind(k.stereo_pair_id)
        .bind(&k.observation_ids_json)
        .bind(&k.result_json)
        .bind(&k.actor)
        .bind(&created_at)
        .fetch_one(&self.write)
        .await?;
        crate::metrics::global().record_db_write(started.elapsed().as_secs_f64());
        Ok((id, created_at))
    }

    /// An identification by id.
    ///
    /// # Errors
    /// [`StoreError::NotFound`].
    pub async fn identification(&self, id: i64) -> Result<IdentificationRecord, StoreError> {
        sqlx::query_as::<_, IdentificationRow>(&format!("{SELECT_IDENTIFICATION} WHERE i.id = ?"))
            .bind(id)
            .fetch_optional(&self.pool)
            .await?
            .ok_or_else(|| StoreError::NotFound(format!("identification {id}")))?
            .try_into()
    }

    /// A rover's identifications by id, after `after_id`, at most `limit`, and the cursor
    /// of the next page.
    ///
    /// # Errors
    /// [`StoreError`].
    pub async fn identifications(
        &self,
        rover_id: i64,
        after_id: Option<i64>,
        limit: i64,
    ) -> Result<(Vec<IdentificationRecord>, Option<i64>), StoreError> {
        self.rover_page::<IdentificationRow, IdentificationRecord>(
            SELECT_IDENTIFICATION,
            "i",
            rover_id,
            after_id,
            limit,
            |r| r.id,
        )
        .await
    }

    /// Store a proposal.
    ///
    /// # Errors
    /// [`StoreError`].
    pub async fn insert_proposal(
        &self,
        identification_id: i64,
        rover_id: i64,
        kind: &'static str,
        model_json: &str,
        proposed_by: &str,
    ) -> Result<ProposalRecord, StoreError> {
        let id: i64 = sqlx::query_scalar(
            "INSERT INTO model_proposals (identification_id, rover_id, kind, model_json, proposed_by,
                proposed_at, status) VALUES (?, ?, ?, ?, ?, ?, 'proposed') RETURNING id",
        )
        .bind(identification_id)
        .bind(rover_id)
        .bind(kind)
        .bind(model_json)
        .bind(proposed_by)
        .bind(now())
        .fetch_one(&self.write)
        .await?;
        self.proposal(id).await
    }

    /// A proposal by id.
    ///
    /// # Errors
    /// [`StoreError::NotFound`].
    pub async fn proposal(&self, id: i64) -> Result<ProposalRecord, StoreError> {
        sqlx::query_as::<_, ProposalRecord>("SELECT * FROM model_proposals WHERE id = ?")
            .bind(id)
            .fetch_optional(&self.pool)
            .await?
            .ok_or_else(|| StoreError::NotFound(format!("model proposal {id}")))
    }

    /// Mark a proposal approved by `approved_by` as having become `version`. Returns
    /// false when it was no longer `proposed` (approved meanwhile).
    ///
    /// # Errors
    /// [`StoreError`]; the table's check refuses an approver who is the proposer.
    pub async fn approve_proposal(
        &self,
        id: i64,
        approved_by: &str,
        version: i64,
    ) -> Result<bool, StoreError> {
        let done = sqlx::query(
            "UPDATE model_proposals SET status = 'approved', approved_by = ?, approved_at = ?, version = ?
             WHERE id = ? AND status = 'proposed'",
        )
        .bind(approved_by)
        .bind(now())
        .bind(version)
        .bind(id)
        .execute(&self.write)
        .await?;
        Ok(done.rows_affected() == 1)
    }
}
