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

/// A record read from a row by column name, each field from the column of its name: what
/// `#[derive(sqlx::FromRow)]` writes, without sqlx's proc-macro crate (its build compiles a
/// second SQLite, Tokio and sqlx for the compiler's host, about a tenth of the first
/// build's CPU time).
macro_rules! row_struct {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident {
            $( $(#[$field_meta:meta])* $field_vis:vis $field:ident : $ty:ty ),* $(,)?
        }
    ) => {
        $(#[$meta])*
        $vis struct $name {
            $( $(#[$field_meta])* $field_vis $field : $ty ),*
        }

        impl<'r> sqlx::FromRow<'r, sqlx::sqlite::SqliteRow> for $name {
            fn from_row(row: &'r sqlx::sqlite::SqliteRow) -> Result<Self, sqlx::Error> {
                use sqlx::Row as _;
                Ok($name {
                    $( $field: row.try_get(stringify!($field))? ),*
                })
            }
        }
    };
}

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
pub use queue::{AuditQueue, HOLD_GROUPS, MAX_GROUP, PlacementQueue};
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

/// The schema's migrations in order, embedded: version, name and SQL of each
/// `migrations/NNNN_name.sql` (a unit test holds the list to the folder).
const MIGRATIONS: [(i64, &str, &str); 13] = [
    (1, "init", include_str!("../../migrations/0001_init.sql")),
    (
        2,
        "placement_created_trigger",
        include_str!("../../migrations/0002_placement_created_trigger.sql"),
    ),
    (
        3,
        "verification_tracking",
        include_str!("../../migrations/0003_verification_tracking.sql"),
    ),
    (
        4,
        "idempotency",
        include_str!("../../migrations/0004_idempotency.sql"),
    ),
    (
        5,
        "tokens_audit",
        include_str!("../../migrations/0005_tokens_audit.sql"),
    ),
    (
        6,
        "observation_sources",
        include_str!("../../migrations/0006_observation_sources.sql"),
    ),
    (
        7,
        "attitude_temperatures",
        include_str!("../../migrations/0007_attitude_temperatures.sql"),
    ),
    (
        8,
        "full_pose_cache",
        include_str!("../../migrations/0008_full_pose_cache.sql"),
    ),
    (
        9,
        "covariances",
        include_str!("../../migrations/0009_covariances.sql"),
    ),
    (
        10,
        "identifications",
        include_str!("../../migrations/0010_identifications.sql"),
    ),
    (
        11,
        "uplink_integrity",
        include_str!("../../migrations/0011_uplink_integrity.sql"),
    ),
    (
        12,
        "observation_crops",
        include_str!("../../migrations/0012_observation_crops.sql"),
    ),
    (
        13,
        "crop_corners",
        include_str!("../../migrations/0013_crop_corners.sql"),
    ),
];

/// The migrator of [`MIGRATIONS`]: what `sqlx::migrate!("./migrations")` builds (the
/// description is the name with spaces for underscores, the checksum the SQL's SHA-384),
/// so databases migrated by earlier builds verify unchanged.
fn migrator() -> sqlx::migrate::Migrator {
    use sqlx::migrate::{Migration, MigrationType, Migrator};
    use std::borrow::Cow;
    let migrations: Vec<Migration> = MIGRATIONS
        .iter()
        .map(|&(version, name, sql)| {
            Migration::new(
                version,
                Cow::Owned(name.replace('_', " ")),
                MigrationType::Simple,
                Cow::Borrowed(sql),
                sql.starts_with("-- no-transaction"),
            )
        })
        .collect();
    Migrator {
        migrations: Cow::Owned(migrations),
        ignore_missing: false,
        locking: true,
        no_tx: false,
    }
}

/// Size the WAL file is truncated back to after a checkpoint resets it, bytes.
pub const JOURNAL_SIZE_LIMIT_BYTES: u64 = 64 * 1024 * 1024;

/// How often the background checkpoint copies the WAL into the database while commits
/// keep coming.
pub const CHECKPOINT_INTERVAL: Duration = Duration::from_millis(10);

/// How often it looks once a checkpoint has found nothing new to copy.
pub const CHECKPOINT_IDLE_INTERVAL: Duration = Duration::from_millis(100);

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
    checkpoint: SqlitePool,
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
        migrator().run(&write).await?;
        // Two readers: on a 2-core machine more SQLite worker threads only add context
        // switches (measured with benches/load.sh).
        let pool = SqlitePoolOptions::new()
            .max_connections(READ_CONNECTIONS)
            .test_before_acquire(false)
            .min_connections(1)
            .connect_with(options.clone())
            .await?;
        let checkpoint = SqlitePoolOptions::new()
            .max_connections(1)
            .test_before_acquire(false)
            .connect_lazy_with(options);
        Ok(Store {
            pool,
            write,
            checkpoint,
        })
    }

    /// Copy the WAL back into the database from a connection of its own, every
    /// [`CHECKPOINT_INTERVAL`] while commits keep coming and every
    /// [`CHECKPOINT_IDLE_INTERVAL`] once there is nothing new. SQLite runs its automatic
    /// checkpoint inside the commit that takes the WAL past 1,000 pages, and that commit's
    /// callers wait for every page it copies and for the sync of the database file; with
    /// this one ahead of it, only the pages of the last interval are left to it. A
    /// `PASSIVE` checkpoint waits for no reader or writer: it copies the frames that no
    /// reader still needs and leaves the rest for the next one. The writer's automatic
    /// checkpoint stays as it was: under a stream of commits it is the one that lets the
    /// next commit start the WAL over, so the file keeps its size.
    ///
    /// # Panics
    /// Outside a Tokio runtime.
    pub fn start_checkpointer(&self) {
        let pool = self.checkpoint.clone();
        tokio::spawn(async move {
            // A failure is logged when it starts and when it ends, not a hundred times a
            // second.
            let mut failing = false;
            // The WAL's frames and those copied, after the last checkpoint.
            let mut last: Option<(i64, i64)> = None;
            let mut wait = CHECKPOINT_IDLE_INTERVAL;
            while !pool.is_closed() {
                tokio::time::sleep(wait).await;
                match sqlx::query_as::<_, (i64, i64, i64)>("PRAGMA wal_checkpoint(PASSIVE)")
                    .fetch_all(&pool)
                    .await
                {
                    Ok(rows) => {
                        let now = rows.first().map(|&(_, frames, copied)| (frames, copied));
                        let idle = now == last && now.is_some_and(|(f, c)| f == c);
                        wait = if idle {
                            CHECKPOINT_IDLE_INTERVAL
                        } else {
                            CHECKPOINT_INTERVAL
                        };
                        last = now;
                        if failing {
                            failing = false;
                            tracing::info!("background WAL checkpoint works again");
                        }
                    }
                    Err(_) if pool.is_closed() => break,
                    Err(e) => {
                        wait = CHECKPOINT_IDLE_INTERVAL;
                        if !failing {
                            failing = true;
                            tracing::warn!(error = %e, "background WAL checkpoint failed; the writer's own checkpoint still runs");
                        }
                    }
                }
            }
        });
    }

    /// Close the pool (waits for connections to finish).
    pub async fn close(&self) {
        self.checkpoint.close().await;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn the_embedded_migrations_are_the_folder_as_sqlx_reads_it() {
        // sqlx's own reading of the folder at run time (the parser its macro uses).
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("migrations");
        let read = sqlx::migrate::Migrator::new(dir).await.expect("the folder");
        let embedded = migrator();
        assert_eq!(embedded.migrations.len(), read.migrations.len());
        for (e, r) in embedded.migrations.iter().zip(read.migrations.iter()) {
            assert_eq!(e.version, r.version);
            assert_eq!(e.description, r.description);
            assert_eq!(e.migration_type, r.migration_type);
            assert_eq!(e.sql, r.sql);
            assert_eq!(e.checksum, r.checksum, "migration {}", e.version);
            assert_eq!(e.no_tx, r.no_tx);
        }
        assert_eq!(
            (embedded.ignore_missing, embedded.locking, embedded.no_tx),
            (read.ignore_missing, read.locking, read.no_tx)
        );
    }
}
