//! Placements (plans), their state machine history, and verifications.
//!
//! `proposed → approved → uplinked → verified | needs_iteration`, with `rejected` from
//! proposed or approved, and `superseded` when a newer plan replaces a proposed or approved
//! one. Every change of status is an event row with actor, sol, time and comment.

use sqlx::pool::PoolConnection;
use sqlx::{Sqlite, Transaction};

use super::auth::{
    AuditContext, NewAudit, commit_audited, insert_audit_rows, insert_audit_rows_then,
    mark_written, push_audit_insert,
};
use super::observations::{NewObservation, insert_observation};
use super::{Store, StoreError, now};

/// A query of a rover's placements (the reviewer's queue); filters are optional.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct PlacementQuery {
    /// Rover row id.
    pub rover_id: i64,
    /// Only this status.
    pub status: Option<String>,
    /// Only this tool.
    pub tool: Option<String>,
    /// Planned on this sol or later.
    pub sol_min: Option<i64>,
    /// Planned on this sol or earlier.
    pub sol_max: Option<i64>,
    /// Proposed by this token name.
    pub proposed_by: Option<String>,
    /// Only placements older than this id (the previous page's last).
    pub before_id: Option<i64>,
    /// Page size.
    pub limit: i64,
}

/// The writer connection, held by [`super::PlacementQueue`] from one group of plans to
/// the next while more are waiting. Dropping it hands it back to the pool.
#[derive(Debug)]
pub(super) struct WriteConnection(PoolConnection<Sqlite>);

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
    /// The audit row of the request that proposes it, written with it.
    pub audit: Option<AuditContext>,
}

row_struct! {
    /// A stored placement.
    #[derive(Debug, Clone, PartialEq)]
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
        /// SHA-256 (hex) of the uplink product frozen at approval.
        pub content_sha256: Option<String>,
        /// The uplink product frozen at approval: canonical JSON (RFC 8785).
        pub uplink_product: Option<String>,
    }
}

row_struct! {
    /// One status change.
    #[derive(Debug, Clone, PartialEq)]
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
        /// The uplink product's SHA-256 an approval froze or an uplink sent.
        pub content_sha256: Option<String>,
    }
}

row_struct! {
    /// A verification row.
    #[derive(Debug, Clone, PartialEq)]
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
    /// The request's audit row, written with the verification.
    pub audit: Option<AuditContext>,
}

/// What a placement must still be for a review step: its models current and its source
/// vectors accepted, checked inside the step's own transaction.
#[derive(Debug, Clone, PartialEq)]
pub struct Currency<'a> {
    /// The plan's arm-model row.
    pub arm_model_id: i64,
    /// The stereo-pair rows the plan depends on beyond its sources' (its target's); the
    /// pairs its source vectors were measured with are added from the vectors.
    pub stereo_pair_ids: &'a [i64],
    /// The correction vectors it applies.
    pub source_correction_ids: &'a [i64],
}

/// The frozen product of an approval, or the product an uplink sends.
#[derive(Debug, Clone, PartialEq)]
pub enum Freeze<'a> {
    /// Approval: store this product and its hash.
    Approve {
        /// Canonical JSON.
        product: &'a str,
        /// Its SHA-256, hex.
        sha256: &'a str,
    },
    /// Uplink: the stored hash must be this one.
    Uplink {
        /// SHA-256 recomputed from the plan, hex.
        sha256: &'a str,
    },
}

/// The versions a plan was made with and what is current now.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanVersions {
    /// The plan's arm-model version and the rover's current one.
    pub arm: (i64, i64),
    /// Stereo pairs: (row id, name, version, current version).
    pub pairs: Vec<(i64, String, i64, i64)>,
    /// Source vectors: (correction id, still accepted).
    pub sources: Vec<(i64, bool)>,
}

impl PlanVersions {
    /// What is no longer current, in words (empty when everything is).
    pub fn changes(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.arm.0 != self.arm.1 {
            out.push(format!(
                "the plan used arm model version {}, but version {} is current",
                self.arm.0, self.arm.1
            ));
        }
        for (_, name, v, current) in &self.pairs {
            if v != current {
                out.push(format!(
                    "the plan used stereo pair {name:?} version {v}, but version {current} is current"
                ));
            }
        }
        for (id, accepted) in &self.sources {
            if !accepted {
                out.push(format!("source vector {id} has since been rejected"));
            }
        }
        out
    }
}

/// The versions of `c` now, read on `conn`.
async fn versions_in(
    conn: &mut sqlx::SqliteConnection,
    rover_id: i64,
    c: &Currency<'_>,
) -> Result<PlanVersions, StoreError> {
    let arm: (i64, i64) = sqlx::query_as(
        "SELECT a.version, (SELECT MAX(version) FROM arm_models WHERE rover_id = ?) FROM arm_models a WHERE a.id = ?",
    )
    .bind(rover_id)
    .bind(c.arm_model_id)
    .fetch_optional(&mut *conn)
    .await?
    .ok_or_else(|| StoreError::Corrupt(format!("arm model {} is missing", c.arm_model_id)))?;
    // The sources first: the stereo pairs their vectors were measured with count too.
    let mut sources = Vec::with_capacity(c.source_correction_ids.len());
    let mut pair_ids: Vec<i64> = c.stereo_pair_ids.to_vec();
    for id in c.source_correction_ids {
        let (accepted, pair): (i64, i64) =
            sqlx::query_as("SELECT accepted, stereo_pair_id FROM corrections WHERE id = ?")
                .bind(id)
                .fetch_optional(&mut *conn)
                .await?
                .ok_or_else(|| StoreError::Corrupt(format!("correction {id} is missing")))?;
        sources.push((*id, accepted == 1));
        pair_ids.push(pair);
    }
    pair_ids.sort_unstable();
    pair_ids.dedup();
    let mut pairs = Vec::with_capacity(pair_ids.len());
    for id in pair_ids {
        let p: (String, i64, i64) = sqlx::query_as(
            "SELECT s.name, s.version, (SELECT MAX(version) FROM stereo_pairs t WHERE t.rover_id = s.rover_id AND t.name = s.name)
             FROM stereo_pairs s WHERE s.id = ?",
        )
        .bind(id)
        .fetch_optional(&mut *conn)
        .await?
        .ok_or_else(|| StoreError::Corrupt(format!("stereo pair {id} is missing")))?;
        pairs.push((id, p.0, p.1, p.2));
    }
    Ok(PlanVersions {
        arm,
        pairs,
        sources,
    })
}

async fn insert_event(
    tx: &mut Transaction<'_, Sqlite>,
    placement_id: i64,
    from: Option<&str>,
    t: &Transition<'_>,
    at: &str,
    content_sha256: Option<&str>,
) -> Result<(), StoreError> {
    sqlx::query("INSERT INTO placement_events (placement_id, from_status, to_status, actor, sol, comment, at, content_sha256) VALUES (?, ?, ?, ?, ?, ?, ?, ?)")
        .bind(placement_id)
        .bind(from)
        .bind(t.to)
        .bind(t.actor)
        .bind(t.sol)
        .bind(t.comment)
        .bind(at)
        .bind(content_sha256)
        .execute(&mut **tx)
        .await?;
    Ok(())
}

/// Columns of a placement read back after an insert.
const PLACEMENT_COLUMNS: &str = "id, rover_id, sol, tool, arm_model_id, stereo_pair_id, status, iteration, previous_placement_id, plan_json, created_at, updated_at, created_by, content_sha256, uplink_product";

/// Insert proposed placements in one statement, returned in the order given; the
/// `placement_created` trigger writes each one's creation event (actor, sol, comment, time)
/// in the same statement, so the statement is atomic on its own.
///
/// The statement is stepped to completion (`fetch_all`): in autocommit mode SQLite commits
/// when the statement is reset, but runs its WAL auto-checkpoint only when a step returns
/// DONE, so stopping at the first row (`fetch_one`) starved every checkpoint and the WAL
/// grew by every placement ever written (2.6 GB in a load run).
///
/// `before` is SQL run first in the same round trip to the writer's thread (`BEGIN
/// IMMEDIATE;` for a group), or empty.
async fn insert_placements<'e, E: sqlx::SqliteExecutor<'e>>(
    executor: E,
    before: &str,
    batch: &[&NewPlacement],
) -> Result<Vec<PlacementRecord>, StoreError> {
    if batch.is_empty() {
        return Ok(Vec::new());
    }
    let mut q = sqlx::QueryBuilder::<Sqlite>::new(before);
    push_placement_insert(&mut q, None, batch);
    let rows: Vec<PlacementRecord> = q.build_query_as().fetch_all(executor).await?;
    read_back(rows, None, batch)
}

/// A group of first plans with the ids `first_id, first_id + 1, …`, their creation events
/// (the trigger's) and audit rows, and the commit: the whole transaction in one round trip
/// to the writer's thread. For a queue that has held the writer connection since its last
/// group, and so knows the ids that follow it. Were an id taken after all, the insert
/// would fail on the primary key and the transaction stay open, for the caller to roll
/// back; the rows read back are checked against the batch after the commit.
async fn insert_group_at(
    conn: &mut sqlx::SqliteConnection,
    first_id: i64,
    batch: &[&NewPlacement],
) -> Result<Vec<PlacementRecord>, StoreError> {
    let audit: Vec<NewAudit> = batch
        .iter()
        .zip(first_id..)
        .filter_map(|(p, id)| p.audit.as_ref().map(|a| a.row(Some(id))))
        .collect();
    let mut q = sqlx::QueryBuilder::<Sqlite>::new("BEGIN IMMEDIATE; ");
    push_placement_insert(&mut q, Some(first_id), batch);
    if !audit.is_empty() {
        q.push("; ");
        push_audit_insert(&mut q, &audit);
    }
    q.push("; COMMIT");
    let rows: Vec<PlacementRecord> = q.build_query_as().fetch_all(&mut *conn).await?;
    read_back(rows, Some(first_id), batch).map_err(|e| match e {
        StoreError::Corrupt(why) => StoreError::Corrupt(format!("{why} (committed)")),
        other => other,
    })
}

/// Push the insert of `batch` as proposed plans (ids from `first_id` when given), with
/// `RETURNING` the stored rows.
fn push_placement_insert<'a>(
    q: &mut sqlx::QueryBuilder<'a, Sqlite>,
    first_id: Option<i64>,
    batch: &'a [&'a NewPlacement],
) {
    let at = now();
    q.push(if first_id.is_some() {
        "INSERT INTO placements (id, rover_id, sol, tool, arm_model_id, stereo_pair_id, status, iteration, previous_placement_id, plan_json, created_at, updated_at, created_by, created_comment) "
    } else {
        "INSERT INTO placements (rover_id, sol, tool, arm_model_id, stereo_pair_id, status, iteration, previous_placement_id, plan_json, created_at, updated_at, created_by, created_comment) "
    });
    q.push_values(batch.iter().enumerate(), |mut row, (k, p)| {
        if let Some(first) = first_id {
            row.push_bind(first + k as i64);
        }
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
}

/// The rows an insert of `batch` returned, in the batch's order, checked against it (and
/// against the ids given from `first_id`).
fn read_back(
    mut rows: Vec<PlacementRecord>,
    first_id: Option<i64>,
    batch: &[&NewPlacement],
) -> Result<Vec<PlacementRecord>, StoreError> {
    // SQLite does not promise RETURNING's order, but row ids are given in VALUES order.
    rows.sort_by_key(|r| r.id);
    let matches = rows.len() == batch.len()
        && rows.iter().zip(batch).enumerate().all(|(k, (r, p))| {
            first_id.is_none_or(|first| r.id == first + k as i64)
                && r.rover_id == p.rover_id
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
    content_sha256: Option<&str>,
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
    insert_event(tx, id, Some(&status), t, &at, content_sha256).await
}

fn one(mut rows: Vec<PlacementRecord>) -> Result<PlacementRecord, StoreError> {
    rows.pop()
        .ok_or_else(|| StoreError::Corrupt("an insert returned no placement".into()))
}

impl Store {
    /// The writer connection, for [`Store::create_placements_on`]. Other writers wait
    /// until it is dropped.
    ///
    /// # Errors
    /// From the pool.
    pub(super) async fn write_connection(&self) -> Result<WriteConnection, StoreError> {
        Ok(WriteConnection(self.write.acquire().await?))
    }

    /// Store several proposed first plans (none superseding another) in one transaction,
    /// with their audit rows: all or none. Records come back in the order given. Used by
    /// [`super::PlacementQueue`] to commit concurrent plans together, on a writer
    /// connection it holds. The connection comes back with the outcome unless it had to
    /// be closed (a failed rollback), so that the queue can commit the next group on it at
    /// once.
    ///
    /// `next_id`: the id that follows the last placement, when the caller knows it (it
    /// has held the connection since it stored that one); the transaction then takes one
    /// round trip to the writer's thread instead of two.
    ///
    /// # Errors
    /// From the database; nothing is stored then, except that [`StoreError::Corrupt`]
    /// means the rows read back disagree with the batch, and with a `next_id` that is
    /// found after the commit: the group may be stored, so it must not be retried.
    pub(super) async fn create_placements_on(
        &self,
        mut conn: WriteConnection,
        next_id: Option<i64>,
        batch: &[&NewPlacement],
    ) -> (
        Option<WriteConnection>,
        Result<Vec<PlacementRecord>, StoreError>,
    ) {
        // The insert, its read-back and the audit rows are one transaction. Without
        // `next_id` it takes two round trips to the writer's thread (`BEGIN` with the
        // insert, the audit rows with `COMMIT`), since the audit rows name the ids the
        // insert gave; when the read-back fails, the rows roll back with it, so the
        // queue's plan-by-plan retry cannot store a plan twice. Under load the writer is
        // the bottleneck, and each round trip is two thread wake-ups on a busy machine.
        if batch.is_empty() {
            return (Some(conn), Ok(Vec::new()));
        }
        let result = async {
            if let Some(first) = next_id {
                return insert_group_at(&mut conn.0, first, batch).await;
            }
            let rows = insert_placements(&mut *conn.0, "BEGIN IMMEDIATE; ", batch).await?;
            let audit: Vec<NewAudit> = batch
                .iter()
                .zip(&rows)
                .filter_map(|(p, r)| p.audit.as_ref().map(|a| a.row(Some(r.id))))
                .collect();
            insert_audit_rows_then(&mut conn.0, &audit, "COMMIT").await?;
            Ok::<_, StoreError>(rows)
        }
        .await;
        match result {
            Ok(rows) => {
                for p in batch {
                    mark_written(p.audit.as_ref());
                }
                (Some(conn), Ok(rows))
            }
            Err(e) => {
                // Undo whatever the group began. `ROLLBACK` also fails when no
                // transaction is open (`BEGIN` itself failed, or SQLite already rolled
                // back); the connection is then closed, so that the pool's next one
                // certainly starts outside a transaction.
                if sqlx::query("ROLLBACK").execute(&mut *conn.0).await.is_err() {
                    let _ = conn.0.close().await;
                    return (None, Err(e));
                }
                (Some(conn), Err(e))
            }
        }
    }

    /// Store a proposed plan; with `supersedes` (a placement id and the status it was
    /// read in), mark that plan superseded in the same transaction, provided it is still
    /// in that status. Its creation event has the record's `created_at` as time,
    /// `p.actor`, `p.sol` and `p.comment`; both plans get an audit row.
    ///
    /// # Errors
    /// [`StoreError::NotFound`] or [`StoreError::Conflict`] for the superseded plan.
    pub async fn create_placement(
        &self,
        p: &NewPlacement,
        supersedes: Option<(i64, &str)>,
    ) -> Result<PlacementRecord, StoreError> {
        let mut tx = self.write.begin().await?;
        let rec = one(insert_placements(&mut *tx, "", &[p]).await?)?;
        let id = rec.id;
        let mut audit: Vec<NewAudit> = p.audit.iter().map(|a| a.row(Some(id))).collect();
        if let Some((old, status)) = supersedes {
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
                    from: &[status],
                    to: "superseded",
                    actor: &p.actor,
                    sol: p.sol,
                    comment: &comment,
                },
                None,
            )
            .await?;
            if let Some(a) = &p.audit {
                let mut row = a.row(Some(old));
                row.action = "placement.supersede".to_string();
                row.resource = format!("/v1/placements/{old}");
                row.status = 200;
                audit.push(row);
            }
        }
        insert_audit_rows(&mut tx, &audit).await?;
        tx.commit().await?;
        mark_written(p.audit.as_ref());
        Ok(rec)
    }

    /// The versions a plan depends on, and what is current now.
    ///
    /// # Errors
    /// [`StoreError::Corrupt`] when a referenced row is missing.
    pub async fn plan_versions(
        &self,
        rover_id: i64,
        c: &Currency<'_>,
    ) -> Result<PlanVersions, StoreError> {
        let mut conn = self.pool.acquire().await?;
        versions_in(&mut conn, rover_id, c).await
    }

    /// A rover's placements, newest first, filtered, after the cursor `before_id`; at most
    /// `limit`, and the next page's cursor.
    ///
    /// # Errors
    /// From the database.
    pub async fn placements_page(
        &self,
        q: &PlacementQuery,
    ) -> Result<(Vec<PlacementRecord>, Option<i64>), StoreError> {
        let mut b = sqlx::QueryBuilder::<Sqlite>::new("SELECT ");
        b.push(PLACEMENT_COLUMNS)
            .push(" FROM placements WHERE rover_id = ")
            .push_bind(q.rover_id);
        if let Some(st) = &q.status {
            b.push(" AND status = ").push_bind(st.clone());
        }
        if let Some(t) = &q.tool {
            b.push(" AND tool = ").push_bind(t.clone());
        }
        if let Some(x) = q.sol_min {
            b.push(" AND sol >= ").push_bind(x);
        }
        if let Some(x) = q.sol_max {
            b.push(" AND sol <= ").push_bind(x);
        }
        if let Some(who) = &q.proposed_by {
            b.push(" AND created_by = ").push_bind(who.clone());
        }
        if let Some(before) = q.before_id {
            b.push(" AND id < ").push_bind(before);
        }
        b.push(" ORDER BY id DESC LIMIT ").push_bind(q.limit + 1);
        let rows: Vec<PlacementRecord> = b.build_query_as().fetch_all(&self.pool).await?;
        Ok(super::split_page(rows, q.limit, |r| r.id))
    }

    /// The plans whose frozen product the integrity check rebuilds: with `all`, every
    /// plan that was ever approved; otherwise those that can still fly or are flying
    /// (approved, uplinked). Approved or uplinked plans without a product are included
    /// (so that the check reports them).
    ///
    /// # Errors
    /// From the database.
    pub async fn frozen_placements(&self, all: bool) -> Result<Vec<PlacementRecord>, StoreError> {
        let which = if all {
            "content_sha256 IS NOT NULL OR status IN ('approved', 'uplinked')"
        } else {
            "status IN ('approved', 'uplinked')"
        };
        let q = format!("SELECT {PLACEMENT_COLUMNS} FROM placements WHERE {which} ORDER BY id");
        Ok(sqlx::query_as::<_, PlacementRecord>(&q)
            .fetch_all(&self.pool)
            .await?)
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

    /// Change a placement's status if it is in one of `t.from`. With `currency`, the
    /// plan's models must still be current and its sources accepted (`stale-model`
    /// otherwise); with `freeze`, an approval stores its product and hash, and an uplink
    /// must carry the stored hash (`content-mismatch` otherwise). The event records the
    /// hash. All of it, with the audit row, in one transaction.
    ///
    /// # Errors
    /// [`StoreError::NotFound`], [`StoreError::Conflict`] for an illegal transition,
    /// [`StoreError::Refused`] as above; nothing changes then.
    pub async fn transition(
        &self,
        id: i64,
        t: &Transition<'_>,
        currency: Option<&Currency<'_>>,
        freeze: Option<&Freeze<'_>>,
        audit: Option<&AuditContext>,
    ) -> Result<PlacementRecord, StoreError> {
        let started = std::time::Instant::now();
        let mut tx = self.write.begin().await?;
        if let Some(c) = currency {
            let rover_id: i64 = sqlx::query_scalar("SELECT rover_id FROM placements WHERE id = ?")
                .bind(id)
                .fetch_optional(&mut *tx)
                .await?
                .ok_or_else(|| StoreError::NotFound(format!("placement {id}")))?;
            let changes = versions_in(&mut tx, rover_id, c).await?.changes();
            if !changes.is_empty() {
                return Err(StoreError::Refused {
                    slug: "stale-model",
                    message: format!(
                        "placement {id} cannot become {}: {}; plan again (a plan that supersedes this one)",
                        t.to,
                        changes.join("; ")
                    ),
                });
            }
        }
        let hash = match freeze {
            None => None,
            Some(Freeze::Approve { product, sha256 }) => {
                sqlx::query(
                    "UPDATE placements SET content_sha256 = ?, uplink_product = ? WHERE id = ?",
                )
                .bind(*sha256)
                .bind(*product)
                .bind(id)
                .execute(&mut *tx)
                .await?;
                Some(*sha256)
            }
            Some(Freeze::Uplink { sha256 }) => {
                let stored: Option<Option<String>> =
                    sqlx::query_scalar("SELECT content_sha256 FROM placements WHERE id = ?")
                        .bind(id)
                        .fetch_optional(&mut *tx)
                        .await?;
                let stored =
                    stored.ok_or_else(|| StoreError::NotFound(format!("placement {id}")))?;
                if stored.as_deref() != Some(*sha256) {
                    return Err(StoreError::Refused {
                        slug: "content-mismatch",
                        message: format!(
                            "placement {id}'s uplink content hashes to {sha256}, but its approval froze {}: what would fly is not what was approved; nothing was uplinked",
                            stored
                                .as_deref()
                                .unwrap_or("no hash (approved before products were frozen)")
                        ),
                    });
                }
                Some(*sha256)
            }
        };
        transition_in(&mut tx, id, t, hash).await?;
        commit_audited(tx, audit, Some(id)).await?;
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
            None,
        )
        .await?;
        let (observation_id, correction_id, observed_at) =
            insert_observation(&mut tx, &v.observation).await?;
        let next_id = match &v.next {
            Some(p) => Some(one(insert_placements(&mut *tx, "", &[p]).await?)?.id),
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
        commit_audited(tx, v.audit.as_ref(), Some(rec.id)).await?;
        crate::metrics::global().record_db_write(started.elapsed().as_secs_f64());
        Ok((rec, correction_id, observed_at))
    }

    /// (distance to the applied vector, final error) of every verification of a rover's
    /// placements that applied a vector, oldest first: the data of its locality model.
    /// Unless `all_versions`, only placements planned with the rover's current arm-model
    /// version and verified through the current version of their stereo pair: a new
    /// version changes the errors the model describes. `CROSS JOIN` makes SQLite walk the
    /// verifications and look the rest up, not scan every placement of the rover (2 ms per
    /// plan at 40,000 placements, against 3 µs).
    ///
    /// # Errors
    /// [`StoreError::Sqlx`].
    pub async fn locality_history(
        &self,
        rover_id: i64,
        all_versions: bool,
    ) -> Result<Vec<(f64, f64)>, StoreError> {
        let rows: Vec<(f64, f64)> = sqlx::query_as(
            "SELECT v.source_distance_m, v.final_error_m FROM verifications v
             CROSS JOIN placements p ON p.id = v.placement_id
             CROSS JOIN observations o ON o.id = v.observation_id
             CROSS JOIN arm_models am ON am.id = p.arm_model_id
             CROSS JOIN stereo_pairs sp ON sp.id = o.stereo_pair_id
             WHERE p.rover_id = ?1 AND v.source_distance_m IS NOT NULL
               AND (?2 OR (am.version = (SELECT MAX(version) FROM arm_models WHERE rover_id = ?1)
                   AND sp.version = (SELECT MAX(s2.version) FROM stereo_pairs s2
                                     WHERE s2.rover_id = ?1 AND s2.name = sp.name)))
             ORDER BY v.id",
        )
        .bind(rover_id)
        .bind(all_versions)
        .fetch_all(&self.pool)
        .await?;
        Ok(rows)
    }
}
