//! SQLite persistence: the only module with SQL.
//!
//! The pool runs with WAL, a busy timeout and foreign keys on; the migrations in
//! `migrations/` are embedded and run on open. Every function that changes more than one
//! row does it in one transaction, so a failed request stores nothing. Rows are read into
//! private structs and converted to the public records with `TryFrom`, which is where a
//! corrupt row would be caught.
//!
//! Plans are stored as JSON text the API layer hands in: the store keeps them, it does not
//! interpret them.

mod auth;
mod cached;
mod corrections;
mod files;
mod idempotency;
mod identify;
mod observations;
mod placements;
mod queue;
mod rovers;

use std::path::Path;
use std::str::FromStr;
use std::time::Duration;

use sqlx::SqlitePool;
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};
use thiserror::Error;

pub use auth::{
    AUDIT_PATH_MAX_CHARS, AuditContext, AuditQuery, AuditRecord, NewAudit, TokenRecord, cut,
};
pub use cached::{CacheCandidate, CachedRecord, NewCached};
pub use corrections::{
    CELL_SIZE_M, CorrectionQuery, CorrectionRecord, ObservationQuality, PoseCorrectionRecord,
    cell_key,
};
pub use files::{BackupReport, DbLock, LockError, backup, lock_path};
pub use idempotency::{Claim, IDEMPOTENCY_TTL_S};
pub use identify::{
    ApprovedModel, IdentificationRecord, IdentificationSighting, NewIdentification, NewVersion,
    ProposalRecord,
};
pub use observations::{NewCrop, NewObservation, ObservationRecord};
pub use placements::{
    Currency, EventRecord, Freeze, NewPlacement, NewVerification, PlacementQuery, PlacementRecord,
    PlanVersions, Transition, VerificationRecord,
};
pub use queue::{AuditQueue, MAX_GROUP, PlacementQueue};
pub use rovers::{ArmModelRecord, NewPair, RoverRecord, StereoPairRecord};

/// A storage failure.
#[derive(Debug, Error)]
pub enum StoreError {
    /// The database refused or failed.
    #[error("database error: {0}")]
    Sqlx(#[from] sqlx::Error),
    /// A migration failed.
    #[error("migration failed: {0}")]
    Migrate(#[from] sqlx::migrate::MigrateError),
    /// Something named does not exist.
    #[error("{0} not found")]
    NotFound(String),
    /// The request conflicts with what is stored (duplicate, version, state).
    #[error("{0}")]
    Conflict(String),
    /// A stored row could not be read back.
    #[error("corrupt row: {0}")]
    Corrupt(String),
    /// The request conflicts with what is stored in a way that has its own name (the
    /// problem type's slug, e.g. `model-changed`).
    #[error("{message}")]
    Refused {
        /// The problem type's slug.
        slug: &'static str,
        /// What conflicts.
        message: String,
    },
}

impl StoreError {
    fn from_insert(e: sqlx::Error, what: &str) -> StoreError {
        match &e {
            sqlx::Error::Database(db) if db.is_unique_violation() => {
                StoreError::Conflict(format!("{what} already exists"))
            }
            _ => StoreError::Sqlx(e),
        }
    }
}

/// Size the WAL file is truncated back to after a checkpoint resets it, bytes.
pub const JOURNAL_SIZE_LIMIT_BYTES: u64 = 64 * 1024 * 1024;

/// Connections in the read pool.
pub const READ_CONNECTIONS: u32 = 2;

/// The current UTC time as RFC 3339 with milliseconds.
pub fn now() -> String {
    humantime::format_rfc3339_millis(std::time::SystemTime::now()).to_string()
}

/// When a commit is acknowledged relative to the disk.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Durability {
    /// `synchronous=FULL`: the WAL is synced at every commit, so a commit that returned
    /// survives a power cut. The default.
    #[default]
    Full,
    /// `synchronous=NORMAL`: synced at checkpoints only; a power cut (not a process
    /// crash) can lose the last acknowledged commits. For scratch databases and
    /// benchmarks.
    Normal,
}

impl std::str::FromStr for Durability {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "full" => Ok(Durability::Full),
            "normal" => Ok(Durability::Normal),
            other => Err(format!("synchronous must be full or normal, got {other:?}")),
        }
    }
}

/// The database: a read pool, and a single-connection write pool so that writers queue
/// here instead of sleeping in SQLite's busy handler.
#[derive(Debug, Clone)]
pub struct Store {
    pool: SqlitePool,
    write: SqlitePool,
}

/// Split a fetch of up to `limit + 1` rows into a page of at most `limit` and the cursor of
/// the next page (the last id kept) when the extra row shows there is one.
fn split_page<T>(mut rows: Vec<T>, limit: i64, id: impl Fn(&T) -> i64) -> (Vec<T>, Option<i64>) {
    if rows.len() as i64 > limit {
        rows.truncate(usize::try_from(limit).unwrap_or(0));
        let next = rows.last().map(id);
        (rows, next)
    } else {
        (rows, None)
    }
}

impl Store {
    /// One page of a rover's rows by id: `select` reads a table aliased `alias` with `id`
    /// and `rover_id` columns; rows after `after_id`, at most `limit`, and the next page's
    /// cursor.
    async fn rover_page<Row, Rec>(
        &self,
        select: &str,
        alias: &str,
        rover_id: i64,
        after_id: Option<i64>,
        limit: i64,
        id: fn(&Rec) -> i64,
    ) -> Result<(Vec<Rec>, Option<i64>), StoreError>
    where
        Row: for<'r> sqlx::FromRow<'r, sqlx::sqlite::SqliteRow> + Send + Unpin,
        Rec: TryFrom<Row, Error = StoreError>,
    {
        let rows = sqlx::query_as::<_, Row>(&format!(
            "{select} WHERE {alias}.rover_id = ? AND (? IS NULL OR {alias}.id > ?) ORDER BY {alias}.id LIMIT ?"
        ))
        .bind(rover_id)
        .bind(after_id)
        .bind(after_id)
        .bind(limit + 1)
        .fetch_all(&self.pool)
        .await?
        .into_iter()
        .map(Rec::try_from)
        .collect::<Result<Vec<Rec>, StoreError>>()?;
        Ok(split_page(rows, limit, id))
    }

    /// Open (creating if needed) and migrate the database at `path`.
    ///
    /// # Errors
    /// [`StoreError`] when the file cannot be opened or migrated.
    pub async fn open(path: &Path) -> Result<Store, StoreError> {
        Store::open_with(path, Durability::Full).await
    }

    /// [`Store::open`] with an explicit durability.
    ///
    /// # Errors
    /// As [`Store::open`].
    pub async fn open_with(path: &Path, durability: Durability) -> Result<Store, StoreError> {
        let synchronous = match durability {
            Durability::Full => SqliteSynchronous::Full,
            Durability::Normal => SqliteSynchronous::Normal,
        };
        let options = SqliteConnectOptions::from_str("sqlite:")?
            .filename(path)
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            .synchronous(synchronous)
            .busy_timeout(Duration::from_secs(5))
            .foreign_keys(true)
            // After a checkpoint resets the WAL, shrink the file back to this size: a
            // burst must not leave a WAL of its peak size behind.
            .pragma("journal_size_limit", JOURNAL_SIZE_LIMIT_BYTES.to_string());
        // An in-process SQLite connection does not go stale: the health-check ping sqlx
        // sends before every acquire is only a thread round trip.
        let write = SqlitePoolOptions::new()
            .max_connections(1)
            .test_before_acquire(false)
            // Room for a whole group's rows (and each statement's result) in the channel
            // from the writer's thread, so it never waits for the reader mid-group (the
            // default holds 50).
            .connect_with(options.clone().row_buffer_size(2 * queue::MAX_GROUP))
            .await?;
        sqlx::migrate!("./migrations").run(&write).await?;
        // Two readers: on a 2-core machine more SQLite worker threads only add context
        // switches (measured with benches/load.sh).
        let pool = SqlitePoolOptions::new()
            .max_connections(READ_CONNECTIONS)
            .test_before_acquire(false)
            .min_connections(1)
            .connect_with(options)
            .await?;
        Ok(Store { pool, write })
    }

    /// Close the pool (waits for connections to finish).
    pub async fn close(&self) {
        self.pool.close().await;
        self.write.close().await;
    }

    /// Rovers in the database: a real query through the read pool, for readiness.
    ///
    /// # Errors
    /// From the database.
    pub async fn count_rovers(&self) -> Result<i64, StoreError> {
        Ok(sqlx::query_scalar("SELECT count(*) FROM rovers")
            .fetch_one(&self.pool)
            .await?)
    }

    /// True when the database answers.
    pub async fn ping(&self) -> bool {
        sqlx::query_scalar::<_, i64>("SELECT 1")
            .fetch_one(&self.pool)
            .await
            .is_ok()
    }
}
