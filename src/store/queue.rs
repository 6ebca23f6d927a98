//! Group commit of new placements.
//!
//! Every write goes through the single writer connection, one round trip to its thread
//! each. Under load the plans that arrive while one insert runs wait in this queue and are
//! then inserted together, in one statement: one round trip and one commit for the group.
//! A group that fails is retried one plan at a time, so one bad plan fails alone and every
//! caller gets its own answer.

use tokio::sync::{mpsc, oneshot};

use super::{NewAudit, NewPlacement, PlacementRecord, Store, StoreError};

/// Most plans committed together.
pub const MAX_GROUP: usize = 64;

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
    while rx.recv_many(&mut group, MAX_GROUP).await > 0 {
        let plans: Vec<&NewPlacement> = group.iter().map(|(p, _)| p).collect();
        let started = std::time::Instant::now();
        let result = store.create_placements(&plans).await;
        crate::metrics::global().record_db_write(started.elapsed().as_secs_f64());
        if result.is_ok() {
            crate::metrics::global().record_group(plans.len());
        }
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
