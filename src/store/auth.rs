//! Tokens and the audit trail.
//!
//! A token row holds the SHA-256 of the token, never the token. Audit rows are only ever
//! inserted: the `audit_log_no_update` and `audit_log_no_delete` triggers refuse anything
//! else, and no function here issues an UPDATE or DELETE on `audit_log`.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use sqlx::{Sqlite, SqliteConnection, Transaction};

use super::{Store, StoreError, now};

/// Longest request path an audit row keeps, characters (a longer one is cut, marked `…`).
pub const AUDIT_PATH_MAX_CHARS: usize = 256;

/// `s` cut to `max` characters, with `…` for what was cut.
pub fn cut(s: &str, max: usize) -> String {
    if s.chars().count() <= max {
        s.to_string()
    } else {
        let mut t: String = s.chars().take(max.saturating_sub(1)).collect();
        t.push('…');
        t
    }
}

/// Who is changing what: the audit row that a change writes inside its own transaction,
/// so that no change is committed without its row and no row claims a change that was
/// rolled back.
///
/// The entry point (the HTTP layer, a command-line tool) fills it in; the store writes
/// it with the mutation and marks it [`AuditContext::written`] once the transaction has
/// committed.
#[derive(Debug, Clone)]
pub struct AuditContext {
    /// Who: a token's name, `cli:<user>` for a command-line tool, `system` for the
    /// service itself.
    pub principal: Arc<str>,
    /// Comma-separated roles (empty for the command line and the system).
    pub roles: Arc<str>,
    /// What, e.g. `placement.approve`.
    pub action: Arc<str>,
    /// HTTP method, or `CLI`.
    pub method: Arc<str>,
    /// Request path or command line (cut to [`AUDIT_PATH_MAX_CHARS`]).
    pub path: Arc<str>,
    /// What the change is done to; `{id}` stands for the id of the row it creates.
    pub resource: Arc<str>,
    /// The request id (empty for the command line).
    pub request_id: Arc<str>,
    /// The status a success answers: 201 for a creation, 200 otherwise; 0 off HTTP.
    pub status: u16,
    written: Arc<AtomicBool>,
}

impl PartialEq for AuditContext {
    fn eq(&self, o: &Self) -> bool {
        (
            &self.principal,
            &self.roles,
            &self.action,
            &self.method,
            &self.path,
            &self.resource,
            &self.request_id,
            self.status,
        ) == (
            &o.principal,
            &o.roles,
            &o.action,
            &o.method,
            &o.path,
            &o.resource,
            &o.request_id,
            o.status,
        )
    }
}

impl Eq for AuditContext {}

/// The name of the person running a command-line tool, from the environment.
fn login_name() -> String {
    ["USER", "LOGNAME", "USERNAME"]
        .iter()
        .find_map(|k| std::env::var(k).ok().filter(|v| !v.trim().is_empty()))
        .unwrap_or_else(|| "unknown".to_string())
}

impl AuditContext {
    /// A context for a change made over HTTP.
    #[expect(
        clippy::too_many_arguments,
        reason = "one field each, named at the call"
    )]
    pub fn http(
        principal: &str,
        roles: &str,
        action: &str,
        method: &str,
        path: &str,
        resource: &str,
        request_id: &str,
        status: u16,
    ) -> AuditContext {
        AuditContext {
            principal: principal.into(),
            roles: roles.into(),
            action: action.into(),
            method: method.into(),
            path: cut(path, AUDIT_PATH_MAX_CHARS).into(),
            resource: resource.into(),
            request_id: request_id.into(),
            status,
            written: Arc::default(),
        }
    }

    /// A context off HTTP: no roles, no request id, status 0.
    fn off_http(principal: String, method: &str, path: &str, action: &str, resource: &str) -> Self {
        AuditContext {
            principal: principal.into(),
            roles: "".into(),
            action: action.into(),
            method: method.into(),
            path: cut(path, AUDIT_PATH_MAX_CHARS).into(),
            resource: resource.into(),
            request_id: "".into(),
            status: 0,
            written: Arc::default(),
        }
    }

    /// A context for a command-line tool run by the logged-in user (`cli:<user>`),
    /// doing `action` to `resource`; the command line is the path.
    pub fn cli(action: &str, resource: &str) -> AuditContext {
        let line: Vec<String> = std::env::args().collect();
        let principal = format!("cli:{}", login_name());
        Self::off_http(principal, "CLI", &line.join(" "), action, resource)
    }

    /// A context for what the service does by itself (the first token, say).
    pub fn system(action: &str, resource: &str) -> AuditContext {
        Self::off_http("system".to_string(), "SYSTEM", "", action, resource)
    }

    /// The same context for another resource (`{id}` allowed).
    pub fn with_resource(mut self, resource: &str) -> AuditContext {
        self.resource = resource.into();
        self
    }

    /// Whether a committed transaction holds this context's row.
    pub fn written(&self) -> bool {
        self.written.load(Ordering::Acquire)
    }

    /// The row for the change, `{id}` in the resource replaced by `id`.
    pub fn row(&self, id: Option<i64>) -> NewAudit {
        let resource = match id {
            Some(id) => self.resource.replace("{id}", &id.to_string()),
            None => self.resource.to_string(),
        };
        NewAudit {
            principal: Some(self.principal.to_string()),
            roles: self.roles.to_string(),
            action: self.action.to_string(),
            method: self.method.to_string(),
            path: self.path.to_string(),
            resource,
            request_id: self.request_id.to_string(),
            outcome: "ok".to_string(),
            status: self.status,
            detail: None,
            count: 1,
        }
    }
}

/// Write `rows` on `conn` (inside the caller's transaction).
pub(super) async fn insert_audit_rows(
    conn: &mut SqliteConnection,
    rows: &[NewAudit],
) -> Result<(), StoreError> {
    insert_audit_rows_then(conn, rows, "").await
}

/// [`insert_audit_rows`], then the statement `then` (`COMMIT`, say) in the same round
/// trip to the writer's thread; `then` alone without rows.
pub(super) async fn insert_audit_rows_then(
    conn: &mut SqliteConnection,
    rows: &[NewAudit],
    then: &str,
) -> Result<(), StoreError> {
    if rows.is_empty() {
        if !then.is_empty() {
            sqlx::query(then).execute(&mut *conn).await?;
        }
        return Ok(());
    }
    let mut q = sqlx::QueryBuilder::<Sqlite>::new("");
    push_audit_insert(&mut q, rows);
    if !then.is_empty() {
        q.push("; ").push(then);
    }
    q.build().execute(&mut *conn).await?;
    Ok(())
}

/// Push `INSERT INTO audit_log … VALUES …` for `rows` (at least one) onto `q`.
pub(super) fn push_audit_insert<'a>(q: &mut sqlx::QueryBuilder<'a, Sqlite>, rows: &'a [NewAudit]) {
    let at = now();
    q.push(
        "INSERT INTO audit_log (at, principal, roles, action, method, path, resource, request_id, outcome, status, detail, count) ",
    );
    q.push_values(rows, |mut row, a| {
        row.push_bind(at.clone())
            .push_bind(&a.principal)
            .push_bind(&a.roles)
            .push_bind(&a.action)
            .push_bind(&a.method)
            .push_bind(cut(&a.path, AUDIT_PATH_MAX_CHARS))
            .push_bind(cut(&a.resource, AUDIT_PATH_MAX_CHARS))
            .push_bind(&a.request_id)
            .push_bind(&a.outcome)
            .push_bind(i64::from(a.status))
            .push_bind(&a.detail)
            .push_bind(a.count);
    });
}

/// Write the change's audit row in `tx` (`id`: the created row, for `{id}`), commit, and
/// mark the context written. Without a context the transaction is committed alone (only
/// the service's own seeding and tests do that).
///
/// # Errors
/// From the database: nothing is committed then, the change included.
pub(super) async fn commit_audited(
    mut tx: Transaction<'_, Sqlite>,
    audit: Option<&AuditContext>,
    id: Option<i64>,
) -> Result<(), StoreError> {
    if let Some(a) = audit {
        insert_audit_rows(&mut tx, &[a.row(id)]).await?;
    }
    tx.commit().await?;
    if let Some(a) = audit {
        a.written.store(true, Ordering::Release);
    }
    Ok(())
}

/// Mark contexts whose rows a committed transaction held (group commits).
pub(super) fn mark_written(audit: Option<&AuditContext>) {
    if let Some(a) = audit {
        a.written.store(true, Ordering::Release);
    }
}

row_struct! {
    /// A stored token (its hash, not the token).
    #[derive(Debug, Clone, PartialEq, Eq)]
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
    /// How many requests the row stands for (refusals without a valid token are
    /// coalesced per peer, route and minute); 1 otherwise.
    pub count: i64,
}

row_struct! {
    /// A stored audit row.
    #[derive(Debug, Clone, PartialEq, Eq)]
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
        /// How many requests the row stands for.
        pub count: i64,
    }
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
        audit: Option<&AuditContext>,
    ) -> Result<TokenRecord, StoreError> {
        let mut tx = self.write.begin().await?;
        let rec = sqlx::query_as::<_, TokenRecord>(
            "INSERT INTO tokens (name, roles, sha256, created_at) VALUES (?, ?, ?, ?) RETURNING *",
        )
        .bind(name)
        .bind(roles)
        .bind(sha256)
        .bind(now())
        .fetch_all(&mut *tx)
        .await
        .map_err(|e| StoreError::from_insert(e, &format!("a token named {name:?}")))?
        .pop()
        .ok_or_else(|| StoreError::Corrupt("a token insert returned no row".into()))?;
        commit_audited(tx, audit, Some(rec.id)).await?;
        Ok(rec)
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
    pub async fn revoke_token(
        &self,
        name: &str,
        audit: Option<&AuditContext>,
    ) -> Result<TokenRecord, StoreError> {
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
        commit_audited(tx, audit, Some(rec.id)).await?;
        Ok(rec)
    }

    /// Append audit rows, all in one transaction (one commit for a group of requests).
    ///
    /// # Errors
    /// From the database; none is stored then.
    pub async fn append_audit(&self, rows: &[NewAudit]) -> Result<(), StoreError> {
        if rows.is_empty() {
            return Ok(());
        }
        let mut conn = self.write.acquire().await?;
        insert_audit_rows(&mut conn, rows).await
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
