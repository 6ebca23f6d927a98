//! Rovers and their versioned arm models and stereo pairs.

use sqlx::{Sqlite, Transaction};

use super::auth::{AuditContext, commit_audited};
use super::{Store, StoreError, now};

row_struct! {
    /// A rover.
    #[derive(Debug, Clone, PartialEq)]
    pub struct RoverRecord {
        /// Row id.
        pub id: i64,
        /// Unique short name, e.g. `mer-b`.
        pub name: String,
        /// Human name.
        pub display_name: String,
        /// Provenance notes.
        pub notes: String,
        /// RFC 3339.
        pub created_at: String,
    }
}

row_struct! {
    /// One version of a rover's arm model.
    #[derive(Debug, Clone, PartialEq)]
    pub struct ArmModelRecord {
        /// Row id.
        pub id: i64,
        /// Owner.
        pub rover_id: i64,
        /// 1, 2, …
        pub version: i64,
        /// The `epec-arm-model/1` document.
        pub model_json: String,
        /// RFC 3339.
        pub created_at: String,
    }
}

row_struct! {
    /// One version of a named stereo pair.
    #[derive(Debug, Clone, PartialEq)]
    pub struct StereoPairRecord {
        /// Row id.
        pub id: i64,
        /// Owner.
        pub rover_id: i64,
        /// Pair name, e.g. `front_hazcam`.
        pub name: String,
        /// 1, 2, …
        pub version: i64,
        /// Left eye, JPL text.
        pub left_model: String,
        /// Right eye, JPL text.
        pub right_model: String,
        /// Provenance notes.
        pub notes: String,
        /// RFC 3339.
        pub created_at: String,
        /// σ of its fiducial detection, pixels.
        pub pixel_sigma_px: f64,
    }
}

/// A new stereo pair (name, left text, right text, notes, pixel σ).
pub type NewPair<'a> = (&'a str, &'a str, &'a str, &'a str, f64);

pub(super) async fn insert_pair(
    tx: &mut Transaction<'_, Sqlite>,
    rover_id: i64,
    version: i64,
    pair: NewPair<'_>,
) -> Result<StereoPairRecord, StoreError> {
    let (name, left, right, notes, pixel_sigma_px) = pair;
    sqlx::query_as::<_, StereoPairRecord>(
        "INSERT INTO stereo_pairs (rover_id, name, version, left_model, right_model, notes, created_at, pixel_sigma_px)
         VALUES (?, ?, ?, ?, ?, ?, ?, ?) RETURNING *",
    )
    .bind(rover_id)
    .bind(name)
    .bind(version)
    .bind(left)
    .bind(right)
    .bind(notes)
    .bind(now())
    .bind(pixel_sigma_px)
    .fetch_one(&mut **tx)
    .await
    .map_err(|e| StoreError::from_insert(e, &format!("stereo pair {name:?} version {version}")))
}

pub(super) async fn insert_arm(
    tx: &mut Transaction<'_, Sqlite>,
    rover_id: i64,
    version: i64,
    json: &str,
) -> Result<ArmModelRecord, StoreError> {
    sqlx::query_as::<_, ArmModelRecord>(
        "INSERT INTO arm_models (rover_id, version, model_json, created_at) VALUES (?, ?, ?, ?) RETURNING *",
    )
    .bind(rover_id)
    .bind(version)
    .bind(json)
    .bind(now())
    .fetch_one(&mut **tx)
    .await
    .map_err(|e| StoreError::from_insert(e, &format!("arm model version {version}")))
}

impl Store {
    /// Create a rover with its first arm model and stereo pairs, in one transaction.
    ///
    /// # Errors
    /// [`StoreError::Conflict`] when the name is taken or a pair name repeats.
    pub async fn create_rover(
        &self,
        name: &str,
        display_name: &str,
        notes: &str,
        arm_model_json: &str,
        pairs: &[NewPair<'_>],
        audit: Option<&AuditContext>,
    ) -> Result<RoverRecord, StoreError> {
        let mut tx = self.write.begin().await?;
        let rover = sqlx::query_as::<_, RoverRecord>(
            "INSERT INTO rovers (name, display_name, notes, created_at) VALUES (?, ?, ?, ?) RETURNING *",
        )
        .bind(name)
        .bind(display_name)
        .bind(notes)
        .bind(now())
        .fetch_one(&mut *tx)
        .await
        .map_err(|e| StoreError::from_insert(e, &format!("rover {name:?}")))?;
        insert_arm(&mut tx, rover.id, 1, arm_model_json).await?;
        for pair in pairs {
            insert_pair(&mut tx, rover.id, 1, *pair).await?;
        }
        commit_audited(tx, audit, Some(rover.id)).await?;
        Ok(rover)
    }

    /// All rovers, by name.
    ///
    /// # Errors
    /// [`StoreError::Sqlx`].
    pub async fn list_rovers(&self) -> Result<Vec<RoverRecord>, StoreError> {
        Ok(
            sqlx::query_as::<_, RoverRecord>("SELECT * FROM rovers ORDER BY name")
                .fetch_all(&self.pool)
                .await?,
        )
    }

    /// A rover by name.
    ///
    /// # Errors
    /// [`StoreError::NotFound`].
    pub async fn rover(&self, name: &str) -> Result<RoverRecord, StoreError> {
        sqlx::query_as::<_, RoverRecord>("SELECT * FROM rovers WHERE name = ?")
            .bind(name)
            .fetch_optional(&self.pool)
            .await?
            .ok_or_else(|| StoreError::NotFound(format!("rover {name:?}")))
    }

    /// A rover by id.
    ///
    /// # Errors
    /// [`StoreError::NotFound`].
    pub async fn rover_by_id(&self, id: i64) -> Result<RoverRecord, StoreError> {
        sqlx::query_as::<_, RoverRecord>("SELECT * FROM rovers WHERE id = ?")
            .bind(id)
            .fetch_optional(&self.pool)
            .await?
            .ok_or_else(|| StoreError::NotFound(format!("rover {id}")))
    }

    /// The latest arm model of a rover.
    ///
    /// # Errors
    /// [`StoreError::NotFound`] when the rover has none.
    pub async fn current_arm_model(&self, rover_id: i64) -> Result<ArmModelRecord, StoreError> {
        sqlx::query_as::<_, ArmModelRecord>(
            "SELECT * FROM arm_models WHERE rover_id = ? ORDER BY version DESC LIMIT 1",
        )
        .bind(rover_id)
        .fetch_optional(&self.pool)
        .await?
        .ok_or_else(|| StoreError::NotFound(format!("arm model of rover {rover_id}")))
    }

    /// An arm model version by row id.
    ///
    /// # Errors
    /// [`StoreError::NotFound`].
    pub async fn arm_model(&self, id: i64) -> Result<ArmModelRecord, StoreError> {
        sqlx::query_as::<_, ArmModelRecord>("SELECT * FROM arm_models WHERE id = ?")
            .bind(id)
            .fetch_optional(&self.pool)
            .await?
            .ok_or_else(|| StoreError::NotFound(format!("arm model {id}")))
    }

    /// Add a new arm-model version. With `expected_current_version`, refuse unless the
    /// rover's current version is exactly that (optimistic concurrency).
    ///
    /// # Errors
    /// [`StoreError::Conflict`] on a version mismatch or a concurrent insert.
    pub async fn add_arm_model(
        &self,
        rover_id: i64,
        json: &str,
        expected_current_version: Option<i64>,
        audit: Option<&AuditContext>,
    ) -> Result<ArmModelRecord, StoreError> {
        let mut tx = self.write.begin().await?;
        let current: i64 = sqlx::query_scalar(
            "SELECT COALESCE(MAX(version), 0) FROM arm_models WHERE rover_id = ?",
        )
        .bind(rover_id)
        .fetch_one(&mut *tx)
        .await?;
        if let Some(expected) = expected_current_version
            && expected != current
        {
            return Err(StoreError::Conflict(format!(
                "the current arm model is version {current}, not {expected}"
            )));
        }
        let rec = insert_arm(&mut tx, rover_id, current + 1, json).await?;
        commit_audited(tx, audit, Some(rec.id)).await?;
        Ok(rec)
    }

    /// The latest version of every stereo pair of a rover, by name.
    ///
    /// # Errors
    /// [`StoreError::Sqlx`].
    pub async fn current_stereo_pairs(
        &self,
        rover_id: i64,
    ) -> Result<Vec<StereoPairRecord>, StoreError> {
        Ok(sqlx::query_as::<_, StereoPairRecord>(
            "SELECT * FROM stereo_pairs s WHERE rover_id = ?
               AND version = (SELECT MAX(version) FROM stereo_pairs t WHERE t.rover_id = s.rover_id AND t.name = s.name)
             ORDER BY name",
        )
        .bind(rover_id)
        .fetch_all(&self.pool)
        .await?)
    }

    /// The latest version of a named stereo pair.
    ///
    /// # Errors
    /// [`StoreError::NotFound`].
    pub async fn current_stereo_pair(
        &self,
        rover_id: i64,
        name: &str,
    ) -> Result<StereoPairRecord, StoreError> {
        sqlx::query_as::<_, StereoPairRecord>(
            "SELECT * FROM stereo_pairs WHERE rover_id = ? AND name = ? ORDER BY version DESC LIMIT 1",
        )
        .bind(rover_id)
        .bind(name)
        .fetch_optional(&self.pool)
        .await?
        .ok_or_else(|| StoreError::NotFound(format!("stereo pair {name:?}")))
    }

    /// A stereo-pair version by row id.
    ///
    /// # Errors
    /// [`StoreError::NotFound`].
    pub async fn stereo_pair(&self, id: i64) -> Result<StereoPairRecord, StoreError> {
        sqlx::query_as::<_, StereoPairRecord>("SELECT * FROM stereo_pairs WHERE id = ?")
            .bind(id)
            .fetch_optional(&self.pool)
            .await?
            .ok_or_else(|| StoreError::NotFound(format!("stereo pair {id}")))
    }

    /// Add a new version of a stereo pair (version 1 when the name is new).
    ///
    /// # Errors
    /// [`StoreError::Conflict`] on a version mismatch or a concurrent insert.
    pub async fn add_stereo_pair(
        &self,
        rover_id: i64,
        pair: NewPair<'_>,
        expected_current_version: Option<i64>,
        audit: Option<&AuditContext>,
    ) -> Result<StereoPairRecord, StoreError> {
        let mut tx = self.write.begin().await?;
        let current: i64 = sqlx::query_scalar(
            "SELECT COALESCE(MAX(version), 0) FROM stereo_pairs WHERE rover_id = ? AND name = ?",
        )
        .bind(rover_id)
        .bind(pair.0)
        .fetch_one(&mut *tx)
        .await?;
        if let Some(expected) = expected_current_version
            && expected != current
        {
            return Err(StoreError::Conflict(format!(
                "the current version of stereo pair {:?} is {current}, not {expected}",
                pair.0
            )));
        }
        let rec = insert_pair(&mut tx, rover_id, current + 1, pair).await?;
        commit_audited(tx, audit, Some(rec.id)).await?;
        Ok(rec)
    }
}
