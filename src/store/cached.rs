//! Cached corrections: the observations of one arm pose averaged into one estimate
//! (append-only; the observations stay in history).

use super::auth::{AuditContext, commit_audited};
use super::corrections::PoseCorrectionRecord;
use super::{Store, StoreError, now};

row_struct! {
    /// An accepted observation that may join a cache: what the averaging needs of it.
    #[derive(Debug, Clone, PartialEq)]
    pub struct CacheCandidate {
        /// Observation id.
        pub id: i64,
        /// Its correction's id.
        pub correction_id: i64,
        /// Its sol.
        pub sol: i64,
        /// Joint angles as JSON.
        pub joints_json: String,
        /// `p_kin`.
        pub kin_x_m: f64,
        /// `p_kin`.
        pub kin_y_m: f64,
        /// `p_kin`.
        pub kin_z_m: f64,
        /// `p_vis`.
        pub vis_x_m: f64,
        /// `p_vis`.
        pub vis_y_m: f64,
        /// `p_vis`.
        pub vis_z_m: f64,
        /// The pose fit, JSON (null for a point observation).
        pub pose_json: Option<String>,
    }
}

/// A cached correction to store.
#[derive(Debug, Clone, PartialEq)]
pub struct NewCached {
    /// Rover row id.
    pub rover_id: i64,
    /// The fiducial.
    pub fiducial: String,
    /// Arm-model row of every member.
    pub arm_model_id: i64,
    /// Stereo-pair row of every member.
    pub stereo_pair_id: i64,
    /// `pose` or `position`.
    pub kind: &'static str,
    /// Members averaged.
    pub count: i64,
    /// The latest member's sol.
    pub sol: i64,
    /// Mean seen position, metres.
    pub anchor_m: [f64; 3],
    /// Mean kinematic minus mean seen position, metres.
    pub correction_m: [f64; 3],
    /// The pose correction's rotation part (kind `pose`).
    pub pose_correction: Option<PoseCorrectionRecord>,
    /// The rest, JSON (the service's shape).
    pub detail_json: String,
    /// Who made it.
    pub actor: String,
}

/// A stored cached correction.
#[derive(Debug, Clone, PartialEq)]
pub struct CachedRecord {
    /// Row id.
    pub id: i64,
    /// What was stored.
    pub data: NewCached,
    /// Version of its arm model.
    pub arm_model_version: i64,
    /// Name and version of its stereo pair.
    pub stereo_pair: (String, i64),
    /// RFC 3339.
    pub created_at: String,
}

row_struct! {
    struct CachedRow {
        id: i64,
        rover_id: i64,
        fiducial: String,
        arm_model_id: i64,
        stereo_pair_id: i64,
        kind: String,
        count: i64,
        sol: i64,
        x_m: f64,
        y_m: f64,
        z_m: f64,
        cx_m: f64,
        cy_m: f64,
        cz_m: f64,
        pose_correction_json: Option<String>,
        detail_json: String,
        actor: String,
        created_at: String,
        arm_model_version: i64,
        stereo_pair_name: String,
        stereo_pair_version: i64,
    }
}

impl TryFrom<CachedRow> for CachedRecord {
    type Error = StoreError;
    fn try_from(r: CachedRow) -> Result<Self, StoreError> {
        let kind = match r.kind.as_str() {
            "pose" => "pose",
            "position" => "position",
            other => {
                return Err(StoreError::Corrupt(format!(
                    "cached correction {} has kind {other:?}",
                    r.id
                )));
            }
        };
        Ok(CachedRecord {
            id: r.id,
            data: NewCached {
                rover_id: r.rover_id,
                fiducial: r.fiducial,
                arm_model_id: r.arm_model_id,
                stereo_pair_id: r.stereo_pair_id,
                kind,
                count: r.count,
                sol: r.sol,
                anchor_m: [r.x_m, r.y_m, r.z_m],
                correction_m: [r.cx_m, r.cy_m, r.cz_m],
                pose_correction: r
                    .pose_correction_json
                    .as_deref()
                    .map(PoseCorrectionRecord::from_json)
                    .transpose()?,
                detail_json: r.detail_json,
                actor: r.actor,
            },
            arm_model_version: r.arm_model_version,
            stereo_pair: (r.stereo_pair_name, r.stereo_pair_version),
            created_at: r.created_at,
        })
    }
}

const SELECT_CACHED: &str = "SELECT k.*, a.version AS arm_model_version, s.name AS stereo_pair_name, s.version AS stereo_pair_version
     FROM cached_corrections k JOIN arm_models a ON a.id = k.arm_model_id JOIN stereo_pairs s ON s.id = k.stereo_pair_id";

impl Store {
    /// The accepted observations (not verifications) of one fiducial made with one
    /// arm-model and stereo-pair row, by id.
    ///
    /// # Errors
    /// [`StoreError::Sqlx`].
    pub async fn cache_candidates(
        &self,
        rover_id: i64,
        fiducial: &str,
        arm_model_id: i64,
        stereo_pair_id: i64,
    ) -> Result<Vec<CacheCandidate>, StoreError> {
        Ok(sqlx::query_as::<_, CacheCandidate>(
            "SELECT o.id, c.id AS correction_id, o.sol, o.joints_json, o.kin_x_m, o.kin_y_m, o.kin_z_m,
                    o.vis_x_m, o.vis_y_m, o.vis_z_m, o.pose_json
             FROM observations o JOIN corrections c ON c.observation_id = o.id
             WHERE o.rover_id = ? AND o.fiducial = ? AND o.arm_model_id = ? AND o.stereo_pair_id = ?
               AND o.accepted = 1 AND c.accepted = 1 AND o.purpose = 'observation'
             ORDER BY o.id",
        )
        .bind(rover_id)
        .bind(fiducial)
        .bind(arm_model_id)
        .bind(stereo_pair_id)
        .fetch_all(&self.pool)
        .await?)
    }

    /// Store a cached correction; returns its id and creation time.
    ///
    /// # Errors
    /// [`StoreError`].
    pub async fn insert_cached(
        &self,
        k: &NewCached,
        audit: Option<&AuditContext>,
    ) -> Result<(i64, String), StoreError> {
        let created_at = now();
        let started = std::time::Instant::now();
        let mut tx = self.write.begin().await?;
        let id: i64 = sqlx::query_scalar(
            "INSERT INTO cached_corrections (rover_id, fiducial, arm_model_id, stereo_pair_id, kind, count, sol,
                x_m, y_m, z_m, cx_m, cy_m, cz_m, pose_correction_json, detail_json, actor, created_at)
             VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?) RETURNING id",
        )
        .bind(k.rover_id)
        .bind(&k.fiducial)
        .bind(k.arm_model_id)
        .bind(k.stereo_pair_id)
        .bind(k.kind)
        .bind(k.count)
        .bind(k.sol)
        .bind(k.anchor_m[0])
        .bind(k.anchor_m[1])
        .bind(k.anchor_m[2])
        .bind(k.correction_m[0])
        .bind(k.correction_m[1])
        .bind(k.correction_m[2])
        .bind(
            k.pose_correction
                .as_ref()
                .map(PoseCorrectionRecord::to_json)
                .transpose()?,
        )
        .bind(&k.detail_json)
        .bind(&k.actor)
        .bind(&created_at)
        .fetch_one(&mut *tx)
        .await?;
        commit_audited(tx, audit, Some(id)).await?;
        crate::metrics::global().record_db_write(started.elapsed().as_secs_f64());
        Ok((id, created_at))
    }

    /// A cached correction by id.
    ///
    /// # Errors
    /// [`StoreError::NotFound`].
    pub async fn cached(&self, id: i64) -> Result<CachedRecord, StoreError> {
        sqlx::query_as::<_, CachedRow>(&format!("{SELECT_CACHED} WHERE k.id = ?"))
            .bind(id)
            .fetch_optional(&self.pool)
            .await?
            .ok_or_else(|| StoreError::NotFound(format!("cached correction {id}")))?
            .try_into()
    }

    /// A rover's cached corrections by id, after `after_id`, at most `limit`, and the
    /// cursor of the next page.
    ///
    /// # Errors
    /// [`StoreError`].
    pub async fn cached_list(
        &self,
        rover_id: i64,
        after_id: Option<i64>,
        limit: i64,
    ) -> Result<(Vec<CachedRecord>, Option<i64>), StoreError> {
        self.rover_page::<CachedRow, CachedRecord>(
            SELECT_CACHED,
            "k",
            rover_id,
            after_id,
            limit,
            |k| k.id,
        )
        .await
    }
}
