//! Idempotency keys: claim a key for a request, store its answer, replay it.

use super::{Store, StoreError, now};

/// How long an answer is kept for replay, seconds (at least the 24 h operators rely on).
pub const IDEMPOTENCY_TTL_S: i64 = 48 * 3600;

/// What a claim found.
#[derive(Debug, Clone, PartialEq)]
pub enum Claim {
    /// The key is new: carry the request out, then [`Store::complete_idempotent`].
    Fresh,
    /// The key was used for the same request, which finished: its answer.
    Replay {
        /// HTTP status.
        status: u16,
        /// Content type.
        content_type: Option<String>,
        /// Body.
        body: Vec<u8>,
    },
    /// The key was used for the same request, which has not finished.
    InProgress,
    /// The key was used for another request (another body, method or path).
    Mismatch,
}

fn unix_now() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0)
}

type Row = (String, Option<i64>, Option<String>, Option<Vec<u8>>);

impl Store {
    /// Claim `key` for a request to `method path` whose body hashes to `body_sha256`.
    ///
    /// # Errors
    /// From the database.
    pub async fn claim_idempotent(
        &self,
        key: &str,
        method: &str,
        path: &str,
        body_sha256: &str,
    ) -> Result<Claim, StoreError> {
        let mut tx = self.write.begin().await?;
        // Only this key's expired rows, through the primary key: the others are removed
        // off the request path by [`Store::prune_idempotency`].
        sqlx::query("DELETE FROM idempotency_keys WHERE key = ? AND created_unix < ?")
            .bind(key)
            .bind(unix_now() - IDEMPOTENCY_TTL_S)
            .execute(&mut *tx)
            .await?;
        // A key names one request: the same key on another method or path is a mismatch.
        let other: Option<i64> = sqlx::query_scalar(
            "SELECT 1 FROM idempotency_keys WHERE key = ? AND (method <> ? OR path <> ?) LIMIT 1",
        )
        .bind(key)
        .bind(method)
        .bind(path)
        .fetch_optional(&mut *tx)
        .await?;
        if other.is_some() {
            return Ok(Claim::Mismatch);
        }
        let row: Option<Row> = sqlx::query_as(
            "SELECT body_sha256, status, content_type, response FROM idempotency_keys WHERE key = ? AND method = ? AND path = ?",
        )
        .bind(key)
        .bind(method)
        .bind(path)
        .fetch_optional(&mut *tx)
        .await?;
        let claim = match row {
            None => {
                sqlx::query(
                    "INSERT INTO idempotency_keys (key, method, path, body_sha256, created_at, created_unix) VALUES (?, ?, ?, ?, ?, ?)",
                )
                .bind(key)
                .bind(method)
                .bind(path)
                .bind(body_sha256)
                .bind(now())
                .bind(unix_now())
                .execute(&mut *tx)
                .await?;
                Claim::Fresh
            }
            Some((hash, _, _, _)) if hash != body_sha256 => Claim::Mismatch,
            Some((_, None, _, _)) => Claim::InProgress,
            Some((_, Some(status), content_type, body)) => Claim::Replay {
                status: u16::try_from(status).unwrap_or(500),
                content_type,
                body: body.unwrap_or_default(),
            },
        };
        tx.commit().await?;
        Ok(claim)
    }

    /// Remove expired idempotency keys, at most `batch` of them, through the index on
    /// their time; returns how many were removed (a background task calls it until it
    /// returns less than `batch`).
    ///
    /// # Errors
    /// From the database.
    pub async fn prune_idempotency(&self, batch: i64) -> Result<u64, StoreError> {
        let done = sqlx::query(
            "DELETE FROM idempotency_keys WHERE rowid IN
               (SELECT rowid FROM idempotency_keys WHERE created_unix < ? LIMIT ?)",
        )
        .bind(unix_now() - IDEMPOTENCY_TTL_S)
        .bind(batch)
        .execute(&self.write)
        .await?;
        Ok(done.rows_affected())
    }

    /// Store the answer to a claimed key.
    ///
    /// # Errors
    /// From the database.
    pub async fn complete_idempotent(
        &self,
        key: &str,
        method: &str,
        path: &str,
        status: u16,
        content_type: Option<&str>,
        body: &[u8],
    ) -> Result<(), StoreError> {
        sqlx::query(
            "UPDATE idempotency_keys SET status = ?, content_type = ?, response = ? WHERE key = ? AND method = ? AND path = ?",
        )
        .bind(i64::from(status))
        .bind(content_type)
        .bind(body)
        .bind(key)
        .bind(method)
        .bind(path)
        .execute(&self.write)
        .await?;
        Ok(())
    }

    /// Give a claimed key up (the request failed on our side and may be retried).
    ///
    /// # Errors
    /// From the database.
    pub async fn release_idempotent(
        &self,
        key: &str,
        method: &str,
        path: &str,
    ) -> Result<(), StoreError> {
        sqlx::query(
            "DELETE FROM idempotency_keys WHERE key = ? AND method = ? AND path = ? AND status IS NULL",
        )
        .bind(key)
        .bind(method)
        .bind(path)
        .execute(&self.write)
        .await?;
        Ok(())
    }
}
