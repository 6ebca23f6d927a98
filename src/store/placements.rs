//! Placements (plans), their state machine history, and verifications.
//!
//! `proposed → approved → uplinked → verified | needs_iteration`, with `rejected` from
//! proposed or approved, and `superseded` when a newer plan replaces a proposed or approved
//! one. Every change of status is an event row with actor, sol, time and comment.

use sqlx::{FromRow, Sqlite, Transaction};

use super::observations::{NewObservation, insert_observation};
use super::{Store, StoreError, now};

/// A plan to store.
#[derive(Debug, Clone, PartialEq)]
pub struct NewPlacement {
    /// Rover row id.
    pub rover_id: i64,
    /// Sol it is planned on.
    pub sol: i64,
    /// Tool.
    pub tool: String,
    /// Arm-model row used.
    pub arm_model_id: i64,
    /// Stereo-pair row used (pixel targets and verifications).
    pub stereo_pair_id: Option<i64>,
    /// 1 for a first plan, n + 1 for the iteration after a miss.
    pub iteration: i64,
    /// The plan this one follows.
    pub previous_placement_id: Option<i64>,
    /// The plan itself (opaque JSON from the API layer).
    pub plan_json: String,
    /// Who proposed it.
    pub actor: String,
    /// Why.
    pub comment: String,
}

/// A stored placement.
#[derive(Debug, Clone, PartialEq, FromRow)]
pub struct PlacementRecord {
    /// Row id.
    pub id: i64,
    /// Rover row id.
    pub rover_id: i64,
    /// Sol planned.
    pub sol: i64,
    /// Tool.
    pub tool: String,
    /// Arm-model row used.
    pub arm_model_id: i64,
    /// Stereo-pair row used.
    pub stereo_pair_id: Option<i64>,
    /// Current status.
    pub status: String,
    /// Iteration number.
    pub iteration: i64,
    /// The plan it follows.
    pub previous_placement_id: Option<i64>,
    /// The plan JSON.
    pub plan_json: String,
    /// RFC 3339.
    pub created_at: String,
    /// RFC 3339.
    pub updated_at: String,
    /// Who proposed it (the two-person rule keeps this person from approving or
    /// uplinking it).
    pub created_by: String,
}

/// One status change.
#[derive(Debug, Clone, PartialEq, FromRow)]
pub struct EventRecord {
    /// Row id.
    pub id: i64,
    /// Placement.
    pub placement_id: i64,
    /// Status before (none for creation).
    pub from_status: Option<String>,
    /// Status after.
    pub to_status: String,
    /// Who.
    pub actor: String,
    /// On which sol.
    pub sol: i64,
    /// Why.
    pub comment: String,
    /// RFC 3339.
    pub at: String,
}

/// A verification row.
#[derive(Debug, Clone, PartialEq, FromRow)]
pub struct VerificationRecord {
    /// Row id.
    pub id: i64,
    /// Placement verified.
    pub placement_id: i64,
    /// Its observation.
    pub observation_id: i64,
    /// Sol of the images.
    pub sol: i64,
    /// Final error, metres.
    pub final_error_m: f64,
    /// Tolerance used, metres.
    pub tolerance_m: f64,
    /// Distance from the target to the vector the plan applied, metres.
    pub source_distance_m: Option<f64>,
    /// `verified` or `needs_iteration`.
    pub status: String,
    /// The next iteration's plan.
    pub next_placement_id: Option<i64>,
    /// RFC 3339.
    pub created_at: String,
    /// Reported minus commanded joints as JSON, radians (none for rows from before it
    /// was recorded).
    pub joint_tracking_json: Option<String>,
}

/// A requested status change.
#[derive(Debug, Clone, PartialEq)]
pub struct Transition<'a> {
    /// Statuses the change is legal from.
    pub from: &'a [&'a str],
    /// The new status.
    pub to: &'a str,
    /// Who.
    pub actor: &'a str,
    /// On which sol.
    pub sol: i64,
    /// Why.
    pub comment: &'a str,
}

/// A verification to store with everything it changes.
#[derive(Debug, Clone, PartialEq)]
pub struct NewVerification {
    /// Placement verified (must be `uplinked`).
    pub placement_id: i64,
    /// The verification's observation (its vector is stored too).
    pub observation: NewObservation,
    /// Final error, metres.
    pub final_error_m: f64,
    /// Tolerance, metres.
    pub tolerance_m: f64,
    /// Distance to the applied vector, metres.
    pub source_distance_m: Option<f64>,
    /// `verified` or `needs_iteration`.
    pub status: &'static str,
    /// The next iteration's plan, for a miss.
    pub next: Option<NewPlacement>,
    /// Who.
    pub actor: String,
    /// Why.
    pub comment: String,
    /// Reported minus commanded joints, radians.
    pub joint_tracking_rad: Vec<f64>,
}

async fn insert_event(
    tx: &mut Transaction<'_, Sqlite>,
    placement_id: i64,
    from: Option<&str>,
    t: &Transition<'_>,
    at: &str,
) -> Result<(), StoreError> {
    sqlx::query("INSERT INTO placement_events (placement_id, from_status, to_status, actor, sol, comment, at) VALUES (?, ?, ?, ?, ?, ?, ?)")
        .bind(placement_id)
        .bind(from)
        .bind(t.to)
        .bind(t.actor)
        .bind(t.sol)
        .bind(t.comment)
        .bind(at)
        .execute(&mut **tx)
        .await?;
    Ok(())
}

/// Columns of a placement read back after an insert.
const PLACEMENT_COLUMNS: &str = "id, rover_id, sol, tool, arm_model_id, stereo_pair_id, status, iteration, previous_placement_id, plan_json, created_at, updated_at, created_by";

/// Insert proposed placements in one statement, returned in the order given; the
/// `placement_created` trigger writes each one's creation event (actor, sol, comment, time)
/// in the same statement, so the statement is atomic on its own.
///
/// The statement is stepped to completion (`fetch_all`): in autocommit mode SQLite commits
/// when the statement is reset, but runs its WAL auto-checkpoint only when a step returns
/// DONE, so stopping at the first row (`fetch_one`) starved every checkpoint and the WAL
/// grew by every placement ever written (2.6 GB in a load run).
async fn insert_placements<'e, E: sqlx::SqliteExecutor<'e>>(
    executor: E,
    batch: &[&NewPlacement],
) -> Result<Vec<PlacementRecord>, StoreError> {
    if batch.is_empty() {
        return Ok(Vec::new());
    }
    let at = now();
    let mut q = sqlx::QueryBuilder::<Sqlite>::new(
        "INSERT INTO placements (rover_id, sol, tool, arm_model_id, stereo_pair_id, status, iteration, previous_placement_id, plan_json, created_at, updated_at, created_by, created_comment) ",
    );
    q.push_values(batch, |mut row, p| {
        row.push_bind(p.rover_id)
            .push_bind(p.sol)
            .push_bind(&p.tool)
            .push_bind(p.arm_model_id)
            .push_bind(p.stereo_pair_id)
            .push_bind("proposed")
            .push_bind(p.iteration)
            .push_bind(p.previous_placement_id)
            .push_bind(&p.plan_json)
            .push_bind(at.clone())
            .push_bind(at.clone())
            .push_bind(&p.actor)
            .push_bind(&p.comment);
    });
    q.push(" RETURNING ").push(PLACEMENT_COLUMNS);
    let mut rows: Vec<PlacementRecord> = q.build_query_as().fetch_all(executor).await?;
    // SQLite does not promise RETURNING's order, but row ids are given in VALUES order.
    rows.sort_by_key(|r| r.id);
    let matches = rows.len() == batch.len()
        && rows.iter().zip(batch).all(|(r, p)| {
            r.rover_id == p.rover_id
                && r.sol == p.sol
                && r.tool == p.tool
                && r.plan_json == p.plan_json
        });
    if !matches {
        return Err(StoreError::Corrupt(
            "the placements read back do not match those inserted".into(),
        ));
    }
    Ok(rows)
}

async fn transition_in(
    tx: &mut Transaction<'_, Sqlite>,
    id: i64,
    t: &Transition<'_>,
) -> Result<(), StoreError> {
    let status: Option<String> = sqlx::query_scalar("SELECT status FROM placements WHERE id = ?")
        .bind(id)
        .fetch_optional(&mut **tx)
        .await?;
    let status = status.ok_or_else(|| StoreError::NotFound(format!("placement {id}")))?;
    if !t.from.contains(&status.as_str()) {
        return Err(StoreError::Conflict(format!(
            "placement {id} is {status}; it can become {} only from {}",
            t.to,
            t.from.join(" or ")
        )));
    }
    let at = now();
    sqlx::query("UPDATE placements SET status = ?, updated_at = ? WHERE id = ?")
        .bind(t.to)
        .bind(&at)
        .bind(id)
        .execute(&mut **tx)
        .await?;
    insert_event(tx, id, Some(&status), t, &at).await
}

fn one(mut rows: Vec<PlacementRecord>) -> Result<PlacementRecord, StoreError> {
    rows.pop()
        .ok_or_else(|| StoreError::Corrupt("an insert returned no placement".into()))
}

impl Store {
    /// Store several proposed first plans (none superseding another) in one statement:
    /// all or none. Records come back in the order given. Used by
    /// [`super::PlacementQueue`] to commit concurrent plans together.
    ///
    /// # Errors
    /// From the database; nothing is stored then.
    pub async fn create_placements(
        &self,
        batch: &[&NewPlacement],
    ) -> Result<Vec<PlacementRecord>, StoreError> {
        // The insert and its read-back are one transaction: when the read-back fails, the
        // rows roll back with it, so the queue's plan-by-plan retry cannot store a plan
        // twice.
        let mut tx = self.write.begin().await?;
        let rows = insert_placements(&mut *tx, batch).await?;
        tx.commit().await?;
        Ok(rows)
    }

    /// Store a proposed plan; with `supersedes`, mark that plan superseded in the same
    /// transaction (it must be proposed or approved). Its creation event has the record's
    /// `created_at` as time, `p.actor`, `p.sol` and `p.comment`.
    ///
    /// # Errors
    /// [`StoreError::NotFound`] or [`StoreError::Conflict`] for the superseded plan.
    pub async fn create_placement(
        &self,
        p: &NewPlacement,
        supersedes: Option<i64>,
    ) -> Result<PlacementRecord, StoreError> {
        let Some(old) = supersedes else {
            return one(insert_placements(&self.write, &[p]).await?);
        };
        let mut tx = self.write.begin().await?;
        let rec = one(insert_placements(&mut *tx, &[p]).await?)?;
        let id = rec.id;
        {
            let rover: Option<i64> =
                sqlx::query_scalar("SELECT rover_id FROM placements WHERE id = ?")
                    .bind(old)
                    .fetch_optional(&mut *tx)
                    .await?;
            match rover {
                None => return Err(StoreError::NotFound(format!("placement {old}"))),
                Some(r) if r != p.rover_id => {
                    return Err(StoreError::Conflict(format!(
                        "placement {old} belongs to another rover"
                    )));
                }
                Some(_) => {}
            }
            let comment = format!("superseded by placement {id}");
            transition_in(
                &mut tx,
                old,
                &Transition {
                    from: &["proposed", "approved"],
                    to: "superseded",
                    actor: &p.actor,
                    sol: p.sol,
                    comment: &comment,
                },
            )
            .await?;
        }
        tx.commit().await?;
        Ok(rec)
    }

    /// A placement by id.
    ///
    /// # Errors
    /// [`StoreError::NotFound`].
    pub async fn placement(&self, id: i64) -> Result<PlacementRecord, StoreError> {
        sqlx::query_as::<_, PlacementRecord>("SELECT * FROM placements WHERE id = ?")
            .bind(id)
            .fetch_optional(&self.pool)
            .await?
            .ok_or_else(|| StoreError::NotFound(format!("placement {id}")))
    }

    /// A placement's status history, oldest first.
    ///
    /// # Errors
    /// [`StoreError::Sqlx`].
    pub async fn placement_events(&self, id: i64) -> Result<Vec<EventRecord>, StoreError> {
        Ok(sqlx::query_as::<_, EventRecord>(
            "SELECT * FROM placement_events WHERE placement_id = ? ORDER BY id",
        )
        .bind(id)
        .fetch_all(&self.pool)
        .await?)
    }

    /// A placement's verifications, oldest first.
    ///
    /// # Errors
    /// [`StoreError::Sqlx`].
    pub async fn placement_verifications(
        &self,
        id: i64,
    ) -> Result<Vec<VerificationRecord>, StoreError> {
        Ok(sqlx::query_as::<_, VerificationRecord>(
            "SELECT * FROM verifications WHERE placement_id = ? ORDER BY id",
        )
        .bind(id)
        .fetch_all(&self.pool)
        .await?)
    }

    /// Change a placement's status if it is in one of `t.from`.
    ///
    /// # Errors
    /// [`StoreError::NotFound`], or [`StoreError::Conflict`] for an illegal transition.
    pub async fn transition(
        &self,
        id: i64,
        t: &Transition<'_>,
    ) -> Result<PlacementRecord, StoreError> {
        let started = std::time::Instant::now();
        let mut tx = self.write.begin().await?;
        transition_in(&mut tx, id, t).await?;
        tx.commit().await?;
        crate::metrics::global().record_db_write(started.elapsed().as_secs_f64());
        self.placement(id).await
    }

    /// Store a verification: its observation and vector, the next plan for a miss, the
    /// verification row and the placement's new status, all in one transaction. Returns
    /// the verification, its vector's id and its observation's creation time (what the
    /// caller needs to index the committed vector without reading it back).
    ///
    /// # Errors
    /// [`StoreError::Conflict`] unless the placement is uplinked; nothing is stored then.
    pub async fn insert_verification(
        &self,
        v: &NewVerification,
    ) -> Result<(VerificationRecord, i64, String), StoreError> {
        let started = std::time::Instant::now();
        let mut tx = self.write.begin().await?;
        let placement_sol = v.observation.sol;
        transition_in(
            &mut tx,
            v.placement_id,
            &Transition {
                from: &["uplinked"],
                to: v.status,
                actor: &v.actor,
                sol: placement_sol,
                comment: &v.comment,
            },
        )
        .await?;
        let (observation_id, correction_id, observed_at) =
            insert_observation(&mut tx, &v.observation).await?;
        let next_id = match &v.next {
            Some(p) => Some(one(insert_placements(&mut *tx, &[p]).await?)?.id),
            None => None,
        };
        let rec = sqlx::query_as::<_, VerificationRecord>(
            "INSERT INTO verifications (placement_id, observation_id, sol, final_error_m, tolerance_m, source_distance_m, status, next_placement_id, created_at, joint_tracking_json)
             VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?) RETURNING *",
        )
        .bind(v.placement_id)
        .bind(observation_id)
        .bind(v.observation.sol)
        .bind(v.final_error_m)
        .bind(v.tolerance_m)
        .bind(v.source_distance_m)
        .bind(v.status)
        .bind(next_id)
        .bind(now())
        .bind(serde_json::to_string(&v.joint_tracking_rad).map_err(|e| StoreError::Corrupt(e.to_string()))?)
        .fetch_one(&mut *tx)
        .await?;
        tx.commit().await?;
        crate::metrics::global().record_db_write(started.elapsed().as_secs_f64());
        Ok((rec, correction_id, observed_at))
    }

    /// (distance to the applied vector, final error) of every verification of a rover's
    /// placements that applied a vector: the data of its locality model. `CROSS JOIN`
    /// makes SQLite walk the verifications and look placements up, not scan every placement
    /// of the rover (2 ms per plan at 40,000 placements, against 3 µs).
    ///
    /// # Errors
    /// [`StoreError::Sqlx`].
    pub async fn locality_history(&self, rover_id: i64) -> Result<Vec<(f64, f64)>, StoreError> {
        let rows: Vec<(f64, f64)> = sqlx::query_as(
            "SELECT v.source_distance_m, v.final_error_m FROM verifications v CROSS JOIN placements p ON p.id = v.placement_id
             WHERE p.rover_id = ? AND v.source_distance_m IS NOT NULL ORDER BY v.id",
        )
        .bind(rover_id)
        .fetch_all(&self.pool)
        .await?;
        Ok(rows)
    }
}
