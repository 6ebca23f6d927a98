//! The database file itself: who owns it (a lock file beside it) and online copies.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::str::FromStr;

use sqlx::ConnectOptions;
use sqlx::sqlite::SqliteConnectOptions;

use super::StoreError;

/// An exclusive claim on a database file, held for as long as the value lives: the lock
/// file `<db>.lock` beside it, locked by the operating system (so a crashed holder frees
/// it) and holding the holder's PID for the message another process prints.
#[derive(Debug)]
pub struct DbLock {
    _file: File,
    /// The lock file.
    pub path: PathBuf,
}

/// Why a database could not be claimed.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// Another process holds it.
    #[error("{db} is already served by process {holder_pid} (lock file {lock})")]
    Held {
        /// The database.
        db: String,
        /// The lock file.
        lock: String,
        /// The PID written by the holder (0 when unreadable).
        holder_pid: u32,
    },
    /// The lock file could not be opened or written.
    #[error("cannot use the lock file {lock}: {source}")]
    Io {
        /// The lock file.
        lock: String,
        /// Why.
        source: std::io::Error,
    },
}

/// The lock file of a database.
pub fn lock_path(db: &Path) -> PathBuf {
    let mut name = db.as_os_str().to_owned();
    name.push(".lock");
    PathBuf::from(name)
}

impl DbLock {
    /// Claim `db` for this process.
    ///
    /// # Errors
    /// [`LockError::Held`] with the holder's PID when another process has it.
    pub fn acquire(db: &Path) -> Result<DbLock, LockError> {
        let path = lock_path(db);
        let io = |source| LockError::Io {
            lock: path.display().to_string(),
            source,
        };
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(io)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let mut text = String::new();
                let _ = file.read_to_string(&mut text);
                return Err(LockError::Held {
                    db: db.display().to_string(),
                    lock: path.display().to_string(),
                    holder_pid: text.trim().parse().unwrap_or(0),
                });
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(io(e)),
        }
        file.set_len(0).map_err(io)?;
        file.seek(SeekFrom::Start(0)).map_err(io)?;
        writeln!(file, "{}", std::process::id()).map_err(io)?;
        file.sync_all().map_err(io)?;
        Ok(DbLock { _file: file, path })
    }
}

/// What an online copy holds.
#[derive(Debug, Clone, PartialEq)]
pub struct BackupReport {
    /// The copy.
    pub out: PathBuf,
    /// Its size, bytes.
    pub bytes: u64,
    /// `PRAGMA integrity_check` of the copy (`ok` when sound).
    pub integrity: String,
    /// Rows in the copy: observations, corrections, placements.
    pub counts: [i64; 3],
}

/// Copy a database, consistently, while a service may be writing to it: `VACUUM INTO`
/// on a read-only connection reads one snapshot of the WAL database and writes a
/// compact, self-contained file (no WAL beside it). The copy is then opened and checked.
///
/// # Errors
/// [`StoreError::Conflict`] when `out` exists (nothing is overwritten); database errors.
pub async fn backup(db: &Path, out: &Path) -> Result<BackupReport, StoreError> {
    if out.exists() {
        return Err(StoreError::Conflict(format!(
            "{} exists; a backup never overwrites a file",
            out.display()
        )));
    }
    let source = SqliteConnectOptions::from_str("sqlite:")?
        .filename(db)
        .read_only(true)
        .busy_timeout(std::time::Duration::from_secs(5));
    let mut conn = source.connect().await?;
    let target = out
        .to_str()
        .ok_or_else(|| StoreError::Conflict(format!("{} is not UTF-8", out.display())))?;
    sqlx::query("VACUUM INTO ?")
        .bind(target)
        .execute(&mut conn)
        .await?;
    drop(conn);
    let mut copy = SqliteConnectOptions::from_str("sqlite:")?
        .filename(out)
        .read_only(true)
        .connect()
        .await?;
    let integrity: String = sqlx::query_scalar("PRAGMA integrity_check")
        .fetch_one(&mut copy)
        .await?;
    let mut counts = [0; 3];
    for (i, table) in ["observations", "corrections", "placements"]
        .iter()
        .enumerate()
    {
        counts[i] = sqlx::query_scalar(&format!("SELECT count(*) FROM {table}"))
            .fetch_one(&mut copy)
            .await?;
    }
    let bytes = std::fs::metadata(out).map(|m| m.len()).unwrap_or(0);
    Ok(BackupReport {
        out: out.to_path_buf(),
        bytes,
        integrity,
        counts,
    })
}
