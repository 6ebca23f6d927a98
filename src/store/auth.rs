//! Tokens and the audit trail.
//!
//! A token row holds the SHA-256 of the token, never the token. Audit rows are only ever
//! inserted: the `audit_log_no_update` and `audit_log_no_delete` triggers refuse anything
//! else, and no function here issues an UPDATE or DELETE on `audit_log`.

use sqlx::{FromRow, Sqlite};

use super::{Store, StoreError, now};

/// A stored token (its hash, not the token).
#[derive(Debug, Clone, PartialEq, Eq, FromRow)]
pub struct TokenRecord {
    /// Row id.
    pub id: i64,
    /// Unique name: the actor of everything done with the token.
    pub name: String,
    /// Comma-separated roles.
    pub roles: String,
    /// SHA-256 of the token.
    pub sha256: Vec<u8>,
    /// RFC 3339.
    pub created_at: String,
    /// RFC 3339, when revoked.
    pub revoked_at: Option<String>,
}

/// One audit row to append.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NewAudit {
    /// Token name; none when the request carried no valid token.
    pub principal: Option<String>,
    /// Comma-separated roles of the token (empty without one).
    pub roles: String,
    /// What was attempted, e.g. `placement.approve`.
    pub action: String,
    /// HTTP method.
    pub method: String,
    /// Request path.
    pub path: String,
    /// What it was done to, e.g. `/v1/placements/12`.
    pub resource: String,
    /// The request id (also returned as `X-Request-Id`).
    pub request_id: String,
    /// `ok`, `replayed`, `refused` or `failed`.
    pub outcome: String,
    /// HTTP status answered.
    pub status: u16,
    /// The problem type slug of a refusal or failure.
    pub detail: Option<String>,
}

/// A stored audit row.
#[derive(Debug, Clone, PartialEq, Eq, FromRow)]
pub struct AuditRecord {
    /// Row id (increasing with time).
    pub id: i64,
    /// RFC 3339, when the answer was given.
    pub at: String,
    /// Token name, if any.
    pub principal: Option<String>,
    /// Comma-separated roles.
    pub roles: String,
    /// What was attempted.
    pub action: String,
    /// HTTP method.
    pub method: String,
    /// Request path.
    pub path: String,
    /// What it was done to.
    pub resource: String,
    /// The request id.
    pub request_id: String,
    /// `ok`, `replayed`, `refused` or `failed`.
    pub outcome: String,
    /// HTTP status.
    pub status: i64,
    /// Problem type slug.
    pub detail: Option<String>,
}

/// A query of the audit trail; every filter is optional.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct AuditQuery {
    /// Exact token name.
    pub principal: Option<String>,
    /// Exact action.
    pub action: Option<String>,
    /// Exact resource.
    pub resource: Option<String>,
    /// Earliest time, RFC 3339 (inclusive).
    pub since: Option<String>,
    /// Latest time, RFC 3339 (exclusive).
    pub until: Option<String>,
    /// Only rows after this id (the previous page's last).
    pub after_id: Option<i64>,
    /// Page size.
    pub limit: i64,
}

impl Store {
    /// Store a new token.
    ///
    /// # Errors
    /// [`StoreError::Conflict`] when the name (or, impossibly, the hash) exists.
    pub async fn create_token(
        &self,
        name: &str,
        roles: &str,
        sha256: &[u8],
    ) -> Result<TokenRecord, StoreError> {
        sqlx::query_as::<_, TokenRecord>(
            "INSERT INTO tokens (name, roles, sha256, created_at) VALUES (?, ?, ?, ?) RETURNING *",
        )
        .bind(name)
        .bind(roles)
        .bind(sha256)
        .bind(now())
        .fetch_all(&self.write)
        .await
        .map_err(|e| StoreError::from_insert(e, &format!("a token named {name:?}")))?
        .pop()
        .ok_or_else(|| StoreError::Corrupt("a token insert returned no row".into()))
    }

    /// Every token, revoked ones too, by name.
    ///
    /// # Errors
    /// From the database.
    pub async fn tokens(&self) -> Result<Vec<TokenRecord>, StoreError> {
        Ok(
            sqlx::query_as::<_, TokenRecord>("SELECT * FROM tokens ORDER BY name")
                .fetch_all(&self.pool)
                .await?,
        )
    }

    /// Revoke the token named `name`.
    ///
    /// # Errors
    /// [`StoreError::NotFound`] for an unknown name, [`StoreError::Conflict`] when it is
    /// already revoked.
    pub async fn revoke_token(&self, name: &str) -> Result<TokenRecord, StoreError> {
        let mut tx = self.write.begin().await?;
        let rec: Option<TokenRecord> = sqlx::query_as("SELECT * FROM tokens WHERE name = ?")
            .bind(name)
            .fetch_optional(&mut *tx)
            .await?;
        let rec = rec.ok_or_else(|| StoreError::NotFound(format!("token {name:?}")))?;
        if let Some(at) = rec.revoked_at {
            return Err(StoreError::Conflict(format!(
                "token {name:?} was already revoked at {at}"
            )));
        }
        let rec: TokenRecord =
            sqlx::query_as("UPDATE tokens SET revoked_at = ? WHERE id = ? RETURNING *")
                .bind(now())
                .bind(rec.id)
                .fetch_one(&mut *tx)
                .await?;
        tx.commit().await?;
        Ok(rec)
    }

    /// Append audit rows, all in one transaction (one commit for a group of requests).
    ///
    /// # Errors
    /// From the database; none is stored then.
    pub async fn append_audit(&self, rows: &[&NewAudit]) -> Result<(), StoreError> {
        if rows.is_empty() {
            return Ok(());
        }
        let at = now();
        let mut q = sqlx::QueryBuilder::<Sqlite>::new(
            "INSERT INTO audit_log (at, principal, roles, action, method, path, resource, request_id, outcome, status, detail) ",
        );
        q.push_values(rows, |mut row, a| {
            row.push_bind(at.clone())
                .push_bind(&a.principal)
                .push_bind(&a.roles)
                .push_bind(&a.action)
                .push_bind(&a.method)
                .push_bind(&a.path)
                .push_bind(&a.resource)
                .push_bind(&a.request_id)
                .push_bind(&a.outcome)
                .push_bind(i64::from(a.status))
                .push_bind(&a.detail);
        });
        q.build().execute(&self.write).await?;
        Ok(())
    }

    /// A page of the audit trail, oldest first.
    ///
    /// # Errors
    /// From the database.
    pub async fn audit(&self, query: &AuditQuery) -> Result<Vec<AuditRecord>, StoreError> {
        let mut q = sqlx::QueryBuilder::<Sqlite>::new("SELECT * FROM audit_log WHERE 1 = 1");
        if let Some(p) = &query.principal {
            q.push(" AND principal = ").push_bind(p);
        }
        if let Some(a) = &query.action {
            q.push(" AND action = ").push_bind(a);
        }
        if let Some(r) = &query.resource {
            q.push(" AND resource = ").push_bind(r);
        }
        if let Some(s) = &query.since {
            q.push(" AND at >= ").push_bind(s);
        }
        if let Some(u) = &query.until {
            q.push(" AND at < ").push_bind(u);
        }
        if let Some(id) = query.after_id {
            q.push(" AND id > ").push_bind(id);
        }
        q.push(" ORDER BY id LIMIT ").push_bind(query.limit);
        Ok(q.build_query_as().fetch_all(&self.pool).await?)
    }
}
