//! Tokens and the audit log.

use super::*;

/// `POST /v1/tokens`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct TokenRequest {
    /// Unique name, the actor of everything done with the token: 1–64 letters, digits,
    /// `.`, `_`, `@`, `-`.
    #[schema(min_length = 1, max_length = 64, pattern = "^[A-Za-z0-9._@-]{1,64}$")]
    pub name: String,
    /// Its roles, each once: viewer, planner, reviewer, operator, admin.
    #[schema(min_items = 1, max_items = 5)]
    pub roles: Vec<String>,
}

/// A token as listed (never its secret).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(as = TokenInfo)]
pub struct TokenInfoDto {
    /// Name.
    pub name: String,
    /// Roles.
    pub roles: Vec<String>,
    /// RFC 3339.
    pub created_at: String,
    /// RFC 3339, when revoked.
    pub revoked_at: Option<String>,
}

/// A token just made: `token` is shown this once and stored only as a hash.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(as = IssuedToken)]
pub struct IssuedTokenDto {
    /// Name.
    pub name: String,
    /// Roles.
    pub roles: Vec<String>,
    /// The bearer token.
    pub token: String,
    /// RFC 3339.
    pub created_at: String,
}

/// `GET /v1/tokens`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct TokenList {
    /// Every token, by name.
    pub items: Vec<TokenInfoDto>,
}

/// Query of `GET /v1/audit`.
#[derive(
    Debug, Clone, PartialEq, Default, Serialize, Deserialize, ToSchema, utoipa::IntoParams,
)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct AuditQueryParams {
    /// Token name.
    pub principal: Option<String>,
    /// Action, e.g. `placement.approve`.
    pub action: Option<String>,
    /// Resource, e.g. `/v1/placements/12`.
    pub resource: Option<String>,
    /// Earliest time, RFC 3339 UTC, inclusive.
    pub since: Option<String>,
    /// Latest time, RFC 3339 UTC, exclusive.
    pub until: Option<String>,
    /// Page size, 1–1000 (default 100).
    #[param(minimum = 1, maximum = 1000)]
    pub limit: Option<i64>,
    /// `next_cursor` of the previous page.
    pub cursor: Option<String>,
}

/// One audit row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct AuditEntry {
    /// Row id (increasing).
    pub id: i64,
    /// RFC 3339, when answered.
    pub at: String,
    /// Token name; null when the request had no valid token.
    pub principal: Option<String>,
    /// The token's roles.
    pub roles: Vec<String>,
    /// What was attempted.
    pub action: String,
    /// HTTP method.
    pub method: String,
    /// Request path.
    pub path: String,
    /// What it was done to.
    pub resource: String,
    /// Request id (`X-Request-Id`).
    pub request_id: String,
    /// `ok`, `replayed`, `refused` or `failed`.
    pub outcome: String,
    /// HTTP status answered.
    pub status: i64,
    /// Problem type slug of a refusal or failure.
    pub detail: Option<String>,
    /// How many requests the row stands for: refusals without a valid token are
    /// coalesced to one row per peer address, route and minute; 1 for every other row.
    pub count: i64,
}

/// `GET /v1/audit`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct AuditPage {
    /// Oldest first.
    pub items: Vec<AuditEntry>,
    /// Cursor of the next page, if there may be one.
    pub next_cursor: Option<String>,
}

/// The store's query of an audit-log request.
///
/// # Errors
/// Invalid input for a cursor that is not one.
pub fn audit_query(
    q: AuditQueryParams,
) -> Result<crate::store::AuditQuery, crate::problem::Problem> {
    let after_id = crate::service::input::cursor_id(q.cursor.as_deref())?;
    Ok(crate::store::AuditQuery {
        principal: q.principal,
        action: q.action,
        resource: q.resource,
        since: q.since,
        until: q.until,
        after_id,
        limit: q.limit.unwrap_or(100),
    })
}

/// The wire form of a page of the audit log.
pub fn audit_page(rows: Vec<crate::store::AuditRecord>, next: Option<i64>) -> AuditPage {
    let items = rows
        .into_iter()
        .map(|r| AuditEntry {
            id: r.id,
            at: r.at,
            principal: r.principal,
            roles: r
                .roles
                .split(',')
                .filter(|s| !s.is_empty())
                .map(str::to_string)
                .collect(),
            action: r.action,
            method: r.method,
            path: r.path,
            resource: r.resource,
            request_id: r.request_id,
            outcome: r.outcome,
            status: r.status,
            detail: r.detail,
            count: r.count,
        })
        .collect();
    AuditPage {
        items,
        next_cursor: next.map(|n| n.to_string()),
    }
}
