//! Group commit of new placements.
//!
//! Every write goes through the single writer connection, one round trip to its thread
//! each. Under load the plans that arrive while one insert runs wait in this queue and are
//! then inserted together, in one statement: one round trip and one commit for the group.
//! A group that fails is retried one plan at a time, so one bad plan fails alone and every
//! caller gets its own answer.
//!
//! While plans keep arriving, the queue keeps the writer connection from one group to the
//! next (at most [`HOLD_GROUPS`] groups). Handing it back to the pool costs a spawned task
//! and a ping round trip to the writer's thread before the next group can have it (a fifth
//! of a group's time under load). And while it holds the connection nobody else can store
//! a placement, so the queue knows the next group's ids: that group's audit rows, which
//! name them, go with the insert and the commit in one round trip instead of two.

use tokio::sync::{mpsc, oneshot};

use super::placements::WriteConnection;
use super::{NewAudit, NewPlacement, PlacementRecord, Store, StoreError};

/// Most plans committed together.
pub const MAX_GROUP: usize = 64;

/// Most consecutive groups committed on one hold of the writer connection. The pool
/// queues other writers (a review, an observation, the audit queue) in order, so one of
/// them waits at most this many groups, a few tens of milliseconds under load, for its
/// turn.
pub const HOLD_GROUPS: u32 = 8;

/// Plans waiting before callers wait to enqueue.
const QUEUE_DEPTH: usize = 1024;

type Reply = oneshot::Sender<Result<PlacementRecord, StoreError>>;

/// Handle to the queue; cheap to clone. The committing task ends when every handle is
/// dropped.
#[derive(Debug, Clone)]
pub struct PlacementQueue {
    tx: mpsc::Sender<(NewPlacement, Reply)>,
}

impl PlacementQueue {
    /// Start the committing task on the current Tokio runtime.
    ///
    /// # Panics
    /// Outside a Tokio runtime.
    pub fn start(store: Store) -> PlacementQueue {
        let (tx, rx) = mpsc::channel(QUEUE_DEPTH);
        tokio::spawn(commit_loop(store, rx));
        PlacementQueue { tx }
    }

    /// Store a proposed first plan (one that supersedes none), committed with whatever
    /// other plans are waiting.
    ///
    /// # Errors
    /// From the database, for this plan alone.
    pub async fn insert(&self, plan: NewPlacement) -> Result<PlacementRecord, StoreError> {
        let (reply, answer) = oneshot::channel();
        self.tx
            .send((plan, reply))
            .await
            .map_err(|_| StoreError::Sqlx(sqlx::Error::PoolClosed))?;
        answer
            .await
            .map_err(|_| StoreError::Sqlx(sqlx::Error::WorkerCrashed))?
    }
}

async fn commit_loop(store: Store, mut rx: mpsc::Receiver<(NewPlacement, Reply)>) {
    let mut group = Vec::with_capacity(MAX_GROUP);
    // The connection kept from the last group, how many groups it has committed, and the
    // id after that group's last plan.
    let mut held: Option<(WriteConnection, u32, i64)> = None;
    while rx.recv_many(&mut group, MAX_GROUP).await > 0 {
        let plans: Vec<&NewPlacement> = group.iter().map(|(p, _)| p).collect();
        let started = std::time::Instant::now();
        let (conn, groups, next_id) = match held.take() {
            Some((conn, groups, next_id)) => (Ok(conn), groups, Some(next_id)),
            None => (store.write_connection().await, 0, None),
        };
        let (conn, result) = match conn {
            Ok(conn) => store.create_placements_on(conn, next_id, &plans).await,
            Err(e) => (None, Err(e)),
        };
        crate::metrics::global().record_db_write(started.elapsed().as_secs_f64());
        if result.is_ok() {
            crate::metrics::global().record_group(plans.len());
        }
        // Keep the connection for a group that is already waiting; otherwise (and always
        // before the plan-by-plan retry below, which needs it) hand it back.
        // (Not near the end of the id range: there SQLite picks the ids itself.)
        let last_id = result
            .as_ref()
            .ok()
            .and_then(|recs| recs.last())
            .map(|r| r.id)
            .filter(|&last| last.checked_add(MAX_GROUP as i64 + 1).is_some());
        held = match (conn, last_id) {
            (Some(conn), Some(last)) if groups + 1 < HOLD_GROUPS && !rx.is_empty() => {
                Some((conn, groups + 1, last + 1))
            }
            _ => None,
        };
        match result {
            Ok(records) => {
                for ((_, reply), rec) in group.drain(..).zip(records) {
                    // A caller that went away no longer needs its answer.
                    let _ = reply.send(Ok(rec));
                }
            }
            Err(e) if group.len() == 1 => {
                if let Some((_, reply)) = group.pop() {
                    let _ = reply.send(Err(e));
                }
            }
            Err(StoreError::Corrupt(why)) => {
                // The rows read back disagree with the group: it may be stored, and a
                // plan-by-plan retry could store it twice.
                tracing::error!(error = %why, plans = group.len(), "group insert read back wrongly");
                for (_, reply) in group.drain(..) {
                    let _ = reply.send(Err(StoreError::Corrupt(why.clone())));
                }
            }
            Err(e) => {
                tracing::warn!(error = %e, plans = group.len(), "group insert failed; inserting one by one");
                for (plan, reply) in group.drain(..) {
                    let _ = reply.send(store.create_placement(&plan, None).await);
                }
            }
        }
    }
}

type AuditReply = oneshot::Sender<Result<(), StoreError>>;

/// Group commit of audit rows: the rows of the requests answered while one insert runs
/// are appended together, one commit for the group, so that under `synchronous=FULL` the
/// audit trail costs one disk sync per group rather than one per request. Each caller
/// waits for its row to be committed.
#[derive(Debug, Clone)]
pub struct AuditQueue {
    tx: mpsc::Sender<(NewAudit, AuditReply)>,
}

impl AuditQueue {
    /// Start the committing task on the current Tokio runtime.
    ///
    /// # Panics
    /// Outside a Tokio runtime.
    pub fn start(store: Store) -> AuditQueue {
        let (tx, rx) = mpsc::channel(QUEUE_DEPTH);
        tokio::spawn(audit_loop(store, rx));
        AuditQueue { tx }
    }

    /// Append one row, committed with whatever other rows are waiting.
    ///
    /// # Errors
    /// From the database.
    pub async fn append(&self, row: NewAudit) -> Result<(), StoreError> {
        let (reply, answer) = oneshot::channel();
        self.tx
            .send((row, reply))
            .await
            .map_err(|_| StoreError::Sqlx(sqlx::Error::PoolClosed))?;
        answer
            .await
            .map_err(|_| StoreError::Sqlx(sqlx::Error::WorkerCrashed))?
    }
}

async fn audit_loop(store: Store, mut rx: mpsc::Receiver<(NewAudit, AuditReply)>) {
    // Audit rows are small: a larger group than the plans' costs nothing.
    const MAX_AUDIT_GROUP: usize = 256;
    let mut group = Vec::with_capacity(MAX_AUDIT_GROUP);
    while rx.recv_many(&mut group, MAX_AUDIT_GROUP).await > 0 {
        let (rows, replies): (Vec<NewAudit>, Vec<AuditReply>) = group.drain(..).unzip();
        let result = store.append_audit(&rows).await;
        if let Err(e) = &result {
            tracing::error!(error = %e, rows = rows.len(), "audit rows not stored");
        }
        for reply in replies {
            let _ = reply.send(match &result {
                Ok(()) => Ok(()),
                Err(e) => Err(StoreError::Corrupt(format!("audit append failed: {e}"))),
            });
        }
    }
}
