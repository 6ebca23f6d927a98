//! Who may do what: bearer tokens, roles, the principal behind a request, and the audit
//! trail.
//!
//! A token is 256 random bits, shown once when made and stored only as its SHA-256 (a
//! token has the entropy of a key, so a slow password hash would add nothing). A presented
//! token is hashed and its hash looked up among the live tokens' hashes. The lookup's time
//! may depend on how the presented token's hash compares with the stored ones, but that
//! tells nothing about a token: one whose hash matched a stored hash would take a SHA-256
//! preimage to find. (An earlier version compared the hash with every live one in constant
//! time, a scan per request that grew with the number of tokens: 4 % of the server's time
//! under load with 124 tokens.) The live tokens are kept in memory and re-read from the
//! database at least every [`TOKEN_REFRESH`], so a token made or revoked with `epec token`
//! beside a running service takes effect within that time.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

use sha2::Digest;

use super::{Service, read, write};
use crate::problem::{Category, Problem};
use crate::store::{AuditContext, AuditQuery, AuditRecord, NewAudit, TokenRecord};

/// Longest a revoked token keeps working in a running service.
pub const TOKEN_REFRESH: Duration = Duration::from_secs(1);

/// After a lookup misses, the tokens are re-read only if the last read is older than this
/// (a new token works at once; random tokens cannot make the service re-read more than
/// twenty times a second).
const MISS_REFRESH: Duration = Duration::from_millis(50);

/// The name of the token `serve` makes on first start.
pub const BOOTSTRAP_NAME: &str = "bootstrap-admin";

/// What a token may be allowed to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Role {
    /// Reads (every role may read).
    Viewer,
    /// Observations and plans.
    Planner,
    /// Approve and reject.
    Reviewer,
    /// Uplink and verification.
    Operator,
    /// Rovers, model versions, tokens, audit.
    Admin,
}

impl Role {
    /// Every role, in order.
    pub const ALL: [Role; 5] = [
        Role::Viewer,
        Role::Planner,
        Role::Reviewer,
        Role::Operator,
        Role::Admin,
    ];

    /// The role's name.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Viewer => "viewer",
            Role::Planner => "planner",
            Role::Reviewer => "reviewer",
            Role::Operator => "operator",
            Role::Admin => "admin",
        }
    }

    /// A role by name.
    ///
    /// # Errors
    /// Invalid input naming the roles there are.
    pub fn parse(name: &str) -> Result<Role, Problem> {
        Role::ALL
            .into_iter()
            .find(|r| r.as_str() == name)
            .ok_or_else(|| {
                Problem::invalid(format!(
                    "unknown role {name:?}; roles are viewer, planner, reviewer, operator, admin"
                ))
            })
    }
}

/// A set of roles, sorted, without repeats, never empty.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Roles(Vec<Role>);

impl Roles {
    /// Roles from names.
    ///
    /// # Errors
    /// Invalid input for an unknown name, a name given twice, or none at all.
    pub fn parse<S: AsRef<str>>(names: &[S]) -> Result<Roles, Problem> {
        let mut roles = names
            .iter()
            .map(|n| Role::parse(n.as_ref().trim()))
            .collect::<Result<Vec<_>, _>>()?;
        roles.sort();
        // A role named twice is a mistake in what was typed: say so rather than guess.
        if let Some(w) = roles.windows(2).find(|w| w[0] == w[1]) {
            return Err(Problem::invalid(format!(
                "the role {} is named twice",
                w[0].as_str()
            )));
        }
        if roles.is_empty() {
            return Err(Problem::invalid("a token needs at least one role"));
        }
        Ok(Roles(roles))
    }

    /// Whether `role` is among them.
    pub fn has(&self, role: Role) -> bool {
        self.0.contains(&role)
    }

    /// The names.
    pub fn names(&self) -> Vec<&'static str> {
        self.0.iter().map(|r| r.as_str()).collect()
    }

    /// The comma-separated form stored and audited.
    pub fn joined(&self) -> String {
        self.names().join(",")
    }
}

/// Who is making a request: a live token's name and roles.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Principal {
    /// The token's name; the actor of everything done with it.
    pub name: Arc<str>,
    /// Its roles.
    pub roles: Roles,
}

/// A token name: 1 to 64 characters of letters, digits, `.`, `_`, `@` and `-`.
///
/// # Errors
/// Invalid input saying the rule.
pub fn check_token_name(name: &str) -> Result<(), Problem> {
    let ok = !name.is_empty()
        && name.len() <= 64
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'_' | b'@' | b'-'));
    if ok {
        Ok(())
    } else {
        Err(Problem::invalid(format!(
            "token name {name:?} must be 1 to 64 letters, digits, '.', '_', '@' or '-'"
        )))
    }
}

/// A token just made: the only time its secret exists outside the caller.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IssuedToken {
    /// Its name.
    pub name: String,
    /// Its roles.
    pub roles: Roles,
    /// The bearer token (`epec_` and 64 hex digits).
    pub token: String,
    /// RFC 3339.
    pub created_at: String,
}

/// A token as listed (no secret, no hash).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TokenInfo {
    /// Its name.
    pub name: String,
    /// Its roles.
    pub roles: Vec<String>,
    /// RFC 3339.
    pub created_at: String,
    /// RFC 3339, when revoked.
    pub revoked_at: Option<String>,
}

impl From<TokenRecord> for TokenInfo {
    fn from(r: TokenRecord) -> Self {
        TokenInfo {
            name: r.name,
            roles: r.roles.split(',').map(str::to_string).collect(),
            created_at: r.created_at,
            revoked_at: r.revoked_at,
        }
    }
}

fn sha256(token: &str) -> [u8; 32] {
    sha2::Sha256::digest(token.as_bytes()).into()
}

fn new_secret() -> String {
    let bytes: [u8; 32] = rand::random();
    format!("epec_{}", super::hex(&bytes))
}

/// The live tokens as last read.
#[derive(Debug, Default)]
pub(super) struct TokenCache {
    read_at: Option<Instant>,
    /// By the SHA-256 of the token.
    live: HashMap<[u8; 32], Principal>,
}

impl TokenCache {
    fn age(&self) -> Option<Duration> {
        self.read_at.map(|t| t.elapsed())
    }

    /// The principal whose token's hash is `hash`.
    fn find(&self, hash: &[u8; 32]) -> Option<Principal> {
        self.live.get(hash).cloned()
    }
}

fn unauthenticated(detail: &str) -> Problem {
    Problem::new(
        Category::Unauthenticated,
        "unauthenticated",
        "Authentication required",
        detail,
    )
}

/// A 403 for a principal without a role a request needs.
pub fn missing_role(principal: &Principal, needed: Role, action: &str) -> Problem {
    Problem::new(
        Category::Forbidden,
        "forbidden",
        "Not permitted",
        format!(
            "{action} needs the {} role; token {:?} has {}",
            needed.as_str(),
            principal.name,
            principal.roles.joined()
        ),
    )
    .with("needed_role", serde_json::json!(needed.as_str()))
}

impl Service {
    async fn reload_tokens(&self) -> Result<(), Problem> {
        let rows = self.store.tokens().await?;
        let mut live = HashMap::with_capacity(rows.len());
        for r in rows.into_iter().filter(|r| r.revoked_at.is_none()) {
            let Ok(hash) = <[u8; 32]>::try_from(r.sha256.as_slice()) else {
                tracing::error!(token = %r.name, "a stored token hash is not 32 bytes; token ignored");
                continue;
            };
            let names: Vec<&str> = r.roles.split(',').collect();
            match Roles::parse(&names) {
                Ok(roles) => {
                    live.insert(
                        hash,
                        Principal {
                            name: r.name.into(),
                            roles,
                        },
                    );
                }
                Err(e) => {
                    tracing::error!(token = %r.name, detail = %e.detail, "a stored token has bad roles; token ignored");
                }
            }
        }
        let mut cache = write(&self.tokens);
        cache.live = live;
        cache.read_at = Some(Instant::now());
        Ok(())
    }

    /// The principal of a bearer token.
    ///
    /// # Errors
    /// Unauthenticated for an unknown or revoked token; internal when the tokens cannot be
    /// read.
    pub async fn authenticate(&self, token: &str) -> Result<Principal, Problem> {
        let hash = sha256(token);
        // The usual case, a known token in a fresh cache, takes the read lock once.
        let fresh = {
            let cache = read(&self.tokens);
            match cache.age() {
                Some(a) if a < TOKEN_REFRESH => Some(cache.find(&hash)),
                _ => None,
            }
        };
        match fresh {
            Some(Some(p)) => return Ok(p),
            Some(None) => {}
            None => {
                self.reload_tokens().await?;
                if let Some(p) = read(&self.tokens).find(&hash) {
                    return Ok(p);
                }
            }
        }
        let age = read(&self.tokens).age();
        if age.is_none_or(|a| a >= MISS_REFRESH) {
            self.reload_tokens().await?;
            if let Some(p) = read(&self.tokens).find(&hash) {
                return Ok(p);
            }
        }
        Err(unauthenticated(
            "the bearer token is not valid (unknown or revoked)",
        ))
    }

    /// Make a token. Its secret is in the answer and nowhere else.
    ///
    /// # Errors
    /// Invalid input for a bad name; conflict when the name is taken (revoked names stay
    /// taken, so the audit trail names one holder).
    pub async fn create_token(
        &self,
        name: &str,
        roles: &Roles,
        audit: Option<&AuditContext>,
    ) -> Result<IssuedToken, Problem> {
        check_token_name(name)?;
        let token = new_secret();
        let rec = self
            .store
            .create_token(name, &roles.joined(), &sha256(&token), audit)
            .await?;
        self.reload_tokens().await?;
        Ok(IssuedToken {
            name: rec.name,
            roles: roles.clone(),
            token,
            created_at: rec.created_at,
        })
    }

    /// Every token (revoked ones too), without secrets.
    ///
    /// # Errors
    /// From the database.
    pub async fn list_tokens(&self) -> Result<Vec<TokenInfo>, Problem> {
        Ok(self
            .store
            .tokens()
            .await?
            .into_iter()
            .map(TokenInfo::from)
            .collect())
    }

    /// Revoke a token by name.
    ///
    /// # Errors
    /// Not found for an unknown name; conflict when already revoked.
    pub async fn revoke_token(
        &self,
        name: &str,
        audit: Option<&AuditContext>,
    ) -> Result<TokenInfo, Problem> {
        check_token_name(name)?;
        let rec = self.store.revoke_token(name, audit).await?;
        self.reload_tokens().await?;
        Ok(rec.into())
    }

    /// On first start, when the database holds no token at all, make an admin token
    /// named [`BOOTSTRAP_NAME`]; otherwise none. (A database whose tokens were all revoked
    /// gets no new one: `epec token create` on the file is the way back in.)
    ///
    /// # Errors
    /// From the database.
    pub async fn bootstrap_token(&self) -> Result<Option<IssuedToken>, Problem> {
        if !self.store.tokens().await?.is_empty() {
            return Ok(None);
        }
        let roles = Roles(vec![Role::Admin]);
        let audit = AuditContext::system("token.create", &format!("/v1/tokens/{BOOTSTRAP_NAME}"));
        self.create_token(BOOTSTRAP_NAME, &roles, Some(&audit))
            .await
            .map(Some)
    }

    /// Append one audit row (group-committed with others); returns once it is stored.
    ///
    /// # Errors
    /// From the database.
    pub async fn audit(&self, row: NewAudit) -> Result<(), Problem> {
        Ok(self.audit.append(row).await?)
    }

    /// Append several audit rows in one transaction (the coalesced refusals of a window).
    ///
    /// # Errors
    /// From the database; none is stored then.
    pub async fn audit_rows(&self, rows: &[NewAudit]) -> Result<(), Problem> {
        Ok(self.store.append_audit(rows).await?)
    }

    /// A page of the audit trail, oldest first, and the cursor of the next page.
    ///
    /// # Errors
    /// Invalid input for a bad time, cursor or limit; from the database.
    pub async fn audit_page(
        &self,
        mut query: AuditQuery,
    ) -> Result<(Vec<AuditRecord>, Option<i64>), Problem> {
        super::input::page_limit(query.limit, super::input::MAX_PAGE)?;
        for t in [&mut query.since, &mut query.until].into_iter().flatten() {
            let parsed = humantime::parse_rfc3339_weak(t)
                .map_err(|e| Problem::invalid(format!("{t:?} is not an RFC 3339 UTC time: {e}")))?;
            // Stored times are RFC 3339 with milliseconds and `Z`: compare in that form.
            *t = humantime::format_rfc3339_millis(parsed).to_string();
        }
        let limit = query.limit;
        let rows = self.store.audit(&query).await?;
        let next = if rows.len() as i64 == limit {
            rows.last().map(|r| r.id)
        } else {
            None
        };
        Ok((rows, next))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn secrets_are_256_bits_of_hex_and_differ() {
        let a = new_secret();
        let b = new_secret();
        assert_eq!(a.len(), 5 + 64);
        assert!(a.starts_with("epec_"));
        assert!(a[5..].bytes().all(|c| c.is_ascii_hexdigit()));
        assert_ne!(a, b);
    }

    #[test]
    fn roles_parse_sort_and_refuse_unknown_repeated_or_none() {
        let r = Roles::parse(&["operator", "viewer"]).expect("roles");
        assert_eq!(r.joined(), "viewer,operator");
        let twice = Roles::parse(&["operator", "viewer", "operator"]).expect_err("repeated");
        assert!(
            twice.detail.contains("operator is named twice"),
            "{}",
            twice.detail
        );
        assert!(Roles::parse::<&str>(&[]).is_err());
        assert!(Roles::parse(&["root"]).is_err());
    }

    #[test]
    fn token_names_are_restricted() {
        assert!(check_token_name("alice.ops@jpl").is_ok());
        assert!(check_token_name("").is_err());
        assert!(check_token_name("has space").is_err());
        assert!(check_token_name(&"a".repeat(65)).is_err());
    }

    #[test]
    fn the_cache_finds_only_an_exact_hash() {
        let p = Principal {
            name: "a".into(),
            roles: Roles(vec![Role::Viewer]),
        };
        let cache = TokenCache {
            read_at: Some(Instant::now()),
            live: HashMap::from([(sha256("epec_x"), p.clone())]),
        };
        assert_eq!(cache.find(&sha256("epec_x")), Some(p));
        assert_eq!(cache.find(&sha256("epec_y")), None);
    }
}
