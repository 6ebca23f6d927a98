//! Identifications and the model versions proposed from them.

use super::auth::{AuditContext, commit_audited};
use super::rovers::{insert_arm, insert_pair};
use super::{ArmModelRecord, NewPair, StereoPairRecord, Store, StoreError, now};

row_struct! {
    /// An accepted point observation of a stereo pair, as the identification reads it.
    #[derive(Debug, Clone, PartialEq)]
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

row_struct! {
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

row_struct! {
    /// A proposed model version.
    #[derive(Debug, Clone, PartialEq)]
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
        audit: Option<&AuditContext>,
    ) -> Result<(i64, String), StoreError> {
        let created_at = now();
        let started = std::time::Instant::now();
        let mut tx = self.write.begin().await?;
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
        .fetch_one(&mut *tx)
        .await?;
        commit_audited(tx, audit, Some(id)).await?;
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

    /// Store the proposals of one identification (`(kind, model JSON)` each), all in one
    /// transaction: either every sibling is proposed or none is.
    ///
    /// # Errors
    /// [`StoreError`]; nothing is stored then.
    pub async fn insert_proposals(
        &self,
        identification_id: i64,
        rover_id: i64,
        proposals: &[(&'static str, String)],
        proposed_by: &str,
        audit: Option<&AuditContext>,
    ) -> Result<Vec<ProposalRecord>, StoreError> {
        let mut tx = self.write.begin().await?;
        let at = now();
        let mut out = Vec::with_capacity(proposals.len());
        for (kind, model_json) in proposals {
            let rec: ProposalRecord = sqlx::query_as(
                "INSERT INTO model_proposals (identification_id, rover_id, kind, model_json, proposed_by,
                    proposed_at, status) VALUES (?, ?, ?, ?, ?, ?, 'proposed') RETURNING *",
            )
            .bind(identification_id)
            .bind(rover_id)
            .bind(*kind)
            .bind(model_json)
            .bind(proposed_by)
            .bind(&at)
            .fetch_one(&mut *tx)
            .await?;
            out.push(rec);
        }
        commit_audited(tx, audit, None).await?;
        Ok(out)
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

    /// Approve a proposal, all in one transaction: check that it is still `proposed` and
    /// that the model version its identification was fitted to is still the current one,
    /// create the new version from `model`, and mark the proposal approved with it.
    /// Two approvals at once: one succeeds, the other finds the proposal approved.
    ///
    /// # Errors
    /// [`StoreError::NotFound`] for an unknown proposal; [`StoreError::Refused`] with
    /// `already-approved` or `model-changed` (nothing is stored then); the table's check
    /// refuses an approver who is the proposer.
    pub async fn approve_proposal(
        &self,
        proposal_id: i64,
        approved_by: &str,
        model: ApprovedModel<'_>,
        audit: Option<&AuditContext>,
    ) -> Result<NewVersion, StoreError> {
        let mut tx = self.write.begin().await?;
        let row: Option<(String, i64, i64, i64, Option<i64>)> = sqlx::query_as(
            "SELECT p.status, p.rover_id, i.arm_model_id, i.stereo_pair_id, p.version
             FROM model_proposals p JOIN identifications i ON i.id = p.identification_id WHERE p.id = ?",
        )
        .bind(proposal_id)
        .fetch_optional(&mut *tx)
        .await?;
        let (status, rover_id, base_arm, base_pair, version) =
            row.ok_or_else(|| StoreError::NotFound(format!("model proposal {proposal_id}")))?;
        if status != "proposed" {
            return Err(StoreError::Refused {
                slug: "already-approved",
                message: format!(
                    "model proposal {proposal_id} was approved already (version {version:?})"
                ),
            });
        }
        let made = match model {
            ApprovedModel::Arm(json) => {
                let (current_id, current): (i64, i64) = sqlx::query_as(
                    "SELECT id, version FROM arm_models WHERE rover_id = ? ORDER BY version DESC LIMIT 1",
                )
                .bind(rover_id)
                .fetch_one(&mut *tx)
                .await?;
                if current_id != base_arm {
                    let base: i64 =
                        sqlx::query_scalar("SELECT version FROM arm_models WHERE id = ?")
                            .bind(base_arm)
                            .fetch_one(&mut *tx)
                            .await?;
                    return Err(StoreError::Refused {
                        slug: "model-changed",
                        message: format!(
                            "model proposal {proposal_id} was fitted to arm model version {base}, but version {current} is current now: identify again against it"
                        ),
                    });
                }
                NewVersion::Arm(insert_arm(&mut tx, rover_id, current + 1, json).await?)
            }
            ApprovedModel::Pair(pair) => {
                let (name, base): (String, i64) =
                    sqlx::query_as("SELECT name, version FROM stereo_pairs WHERE id = ?")
                        .bind(base_pair)
                        .fetch_one(&mut *tx)
                        .await?;
                if name != pair.0 {
                    return Err(StoreError::Corrupt(format!(
                        "model proposal {proposal_id} names stereo pair {:?}, its identification {name:?}",
                        pair.0
                    )));
                }
                let (current_id, current): (i64, i64) = sqlx::query_as(
                    "SELECT id, version FROM stereo_pairs WHERE rover_id = ? AND name = ? ORDER BY version DESC LIMIT 1",
                )
                .bind(rover_id)
                .bind(&name)
                .fetch_one(&mut *tx)
                .await?;
                if current_id != base_pair {
                    return Err(StoreError::Refused {
                        slug: "model-changed",
                        message: format!(
                            "model proposal {proposal_id} was fitted to stereo pair {name:?} version {base}, but version {current} is current now: identify again against it"
                        ),
                    });
                }
                NewVersion::Pair(insert_pair(&mut tx, rover_id, current + 1, pair).await?)
            }
        };
        let new_version = match &made {
            NewVersion::Arm(a) => a.version,
            NewVersion::Pair(p) => p.version,
        };
        let done = sqlx::query(
            "UPDATE model_proposals SET status = 'approved', approved_by = ?, approved_at = ?, version = ?
             WHERE id = ? AND status = 'proposed'",
        )
        .bind(approved_by)
        .bind(now())
        .bind(new_version)
        .bind(proposal_id)
        .execute(&mut *tx)
        .await?;
        if done.rows_affected() != 1 {
            return Err(StoreError::Refused {
                slug: "already-approved",
                message: format!("model proposal {proposal_id} was approved meanwhile"),
            });
        }
        commit_audited(tx, audit, None).await?;
        Ok(made)
    }
}

/// The model an approved proposal becomes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ApprovedModel<'a> {
    /// An arm model (its JSON).
    Arm(&'a str),
    /// A stereo pair.
    Pair(NewPair<'a>),
}

/// The version an approval created.
#[derive(Debug, Clone, PartialEq)]
pub enum NewVersion {
    /// A new arm-model version.
    Arm(ArmModelRecord),
    /// A new stereo-pair version.
    Pair(StereoPairRecord),
}
