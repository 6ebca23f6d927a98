//! Authentication, authorization, the per-token rate limit and the audit trail, for every
//! request, in one layer.
//!
//! Every route is in [`access`]'s table with the role it needs and whether it changes
//! anything. The layer reads `Authorization: Bearer <token>` (401 without a valid one,
//! with `WWW-Authenticate`), charges the token's rate bucket (429 with `Retry-After`),
//! checks the role (403), and hands the handler the [`Principal`] as a request extension.
//! After the handler answers, every mutation and every refusal (401, 403, 429, and any
//! refused or failed mutation) is appended to the audit trail before the answer is sent.
//! `/healthz`, `/readyz`, `/openapi.yaml`, `/openapi.json` and `/docs` need no token.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use axum::extract::{FromRequestParts, MatchedPath, Request, State};
use axum::http::request::Parts;
use axum::http::{HeaderValue, Method, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use super::SharedState;
use super::convert::ACTOR_HEADER;
use super::error::{ApiError, ProblemSlug};
use super::idempotency::REPLAYED;
use super::middleware::{Limits, RequestId};
use crate::problem::{Category, Problem};
use crate::service::auth::{Principal, Role, missing_role};
use crate::service::input::Actor;
use crate::store::NewAudit;

/// What a route needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Need {
    /// Nothing: health, readiness, the API document.
    Public,
    /// Any valid token (every role may read and use the stateless geometry tools).
    AnyRole,
    /// A token with this role.
    Role(Role),
}

/// A route's entry in the access table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Access {
    /// The action's name in the audit trail.
    pub action: &'static str,
    /// What it needs.
    pub need: Need,
    /// Whether it changes what is stored (always audited).
    pub mutation: bool,
}

const fn read(action: &'static str) -> Access {
    Access {
        action,
        need: Need::AnyRole,
        mutation: false,
    }
}

const fn change(action: &'static str, role: Role) -> Access {
    Access {
        action,
        need: Need::Role(role),
        mutation: true,
    }
}

/// Whether a path is served without a token.
pub fn is_public(path: &str) -> bool {
    matches!(
        path,
        "/healthz" | "/readyz" | "/openapi.yaml" | "/openapi.json" | "/docs"
    ) || path.starts_with("/docs/")
}

/// The access table: what each route (as matched, e.g. `/v1/placements/{id}/approve`)
/// needs for each method. A route or method not listed needs any valid token, so that an
/// unknown path answers 401 before 404 and says nothing to a caller without one.
pub fn access(method: &Method, route: &str, path: &str) -> Access {
    use Role::{Admin, Operator, Planner, Reviewer};
    if is_public(path) {
        return Access {
            action: "public.read",
            need: Need::Public,
            mutation: false,
        };
    }
    let get = *method == Method::GET || *method == Method::HEAD;
    let post = *method == Method::POST;
    match route {
        "/metrics" if get => read("metrics.read"),
        "/v1/rovers" if get => read("rover.list"),
        "/v1/rovers" if post => change("rover.create", Admin),
        "/v1/rovers/{rover}" if get => read("rover.read"),
        "/v1/rovers/{rover}/arm-models" if post => change("arm_model.create", Admin),
        "/v1/rovers/{rover}/stereo-pairs" if post => change("stereo_pair.create", Admin),
        "/v1/rovers/{rover}/observations" if post => change("observation.create", Planner),
        "/v1/rovers/{rover}/observations/batch" if post => {
            change("observation.create_batch", Planner)
        }
        "/v1/rovers/{rover}/observations/from-labels" if post => {
            change("observation.create_from_labels", Planner)
        }
        "/v1/observations/{id}" if get => read("observation.read"),
        "/v1/rovers/{rover}/cached-corrections" if post => {
            change("cached_correction.create", Planner)
        }
        "/v1/rovers/{rover}/cached-corrections" if get => read("cached_correction.list"),
        "/v1/rovers/{rover}/cached-corrections/{id}" if get => read("cached_correction.read"),
        "/v1/rovers/{rover}/identifications" if post => change("identification.create", Planner),
        "/v1/rovers/{rover}/identifications" if get => read("identification.list"),
        "/v1/rovers/{rover}/identifications/{id}" if get => read("identification.read"),
        "/v1/rovers/{rover}/identifications/{id}/propose" if post => {
            change("model_proposal.create", Planner)
        }
        "/v1/rovers/{rover}/model-proposals/{id}/approve" if post => {
            change("model_proposal.approve", Reviewer)
        }
        "/v1/rovers/{rover}/corrections" if get => read("correction.list"),
        "/v1/rovers/{rover}/corrections/field.svg" if get => read("correction.field_plot"),
        "/v1/rovers/{rover}/reports/degradation" if get => read("report.degradation"),
        "/v1/rovers/{rover}/reports/degradation.svg" if get => read("report.degradation_plot"),
        "/v1/placements/{id}/locality.svg" if get => read("placement.locality_plot"),
        "/v1/placements/{id}/review" if get => read("placement.review"),
        "/v1/rovers/{rover}/placements" if post => change("placement.create", Planner),
        "/v1/placements/{id}" if get => read("placement.read"),
        "/v1/placements/{id}/approve" if post => change("placement.approve", Reviewer),
        "/v1/placements/{id}/reject" if post => change("placement.reject", Reviewer),
        "/v1/placements/{id}/uplink" if post => change("placement.uplink", Operator),
        "/v1/placements/{id}/verification" if post => change("placement.verify", Operator),
        "/v1/tokens" if get => Access {
            need: Need::Role(Admin),
            ..read("token.list")
        },
        "/v1/tokens" if post => change("token.create", Admin),
        "/v1/tokens/{name}/revoke" if post => change("token.revoke", Admin),
        "/v1/audit" if get => Access {
            need: Need::Role(Admin),
            ..read("audit.read")
        },
        r if r.starts_with("/v1/geometry/") && post => read("geometry.compute"),
        "/v1/waypoints/check" if post => read("waypoint.check"),
        _ => read("unknown"),
    }
}

/// What a change was done to: the created resource (`Location`) when there is one, else
/// the path without its verb (`/v1/placements/12/approve` → `/v1/placements/12`).
fn resource(path: &str, location: Option<&str>) -> String {
    if let Some(l) = location {
        return l.to_string();
    }
    for verb in [
        "/approve",
        "/reject",
        "/uplink",
        "/verification",
        "/revoke",
        "/arm-models",
        "/stereo-pairs",
    ] {
        if let Some(base) = path.strip_suffix(verb) {
            return base.to_string();
        }
    }
    path.to_string()
}

/// One token bucket.
#[derive(Debug, Clone, Copy)]
struct Bucket {
    tokens: f64,
    at: Instant,
}

/// Per-token token buckets: each token may make `rate_per_s` requests a second
/// sustained, and `burst` at once.
#[derive(Debug)]
pub struct RateLimiter {
    rate_per_s: f64,
    burst: f64,
    buckets: Mutex<HashMap<String, Bucket>>,
}

impl RateLimiter {
    /// A limiter; a rate of 0 (or less) limits nothing.
    pub fn new(rate_per_s: f64, burst: f64) -> RateLimiter {
        RateLimiter {
            rate_per_s,
            burst: burst.max(1.0),
            buckets: Mutex::new(HashMap::new()),
        }
    }

    /// Charge one request to `name`'s bucket: `None` when allowed, else the seconds until
    /// one request is allowed again.
    pub fn charge(&self, name: &str) -> Option<f64> {
        if self.rate_per_s <= 0.0 {
            return None;
        }
        let now = Instant::now();
        let mut buckets = self
            .buckets
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let b = buckets.entry(name.to_string()).or_insert(Bucket {
            tokens: self.burst,
            at: now,
        });
        let refill = now.duration_since(b.at).as_secs_f64() * self.rate_per_s;
        b.tokens = (b.tokens + refill).min(self.burst);
        b.at = now;
        if b.tokens >= 1.0 {
            b.tokens -= 1.0;
            None
        } else {
            Some((1.0 - b.tokens) / self.rate_per_s)
        }
    }
}

/// What the layer shares: the service and the rate buckets.
#[derive(Debug)]
pub struct AuthState {
    service: SharedState,
    limiter: RateLimiter,
}

impl AuthState {
    /// The layer's state over `service` with the rate limit of `limits`.
    pub fn new(service: SharedState, limits: &Limits) -> Arc<AuthState> {
        Arc::new(AuthState {
            service,
            limiter: RateLimiter::new(limits.rate_per_s, limits.rate_burst),
        })
    }
}

fn challenge(problem: Problem, error: Option<&str>) -> Response {
    let mut r = ApiError::from(problem).into_response();
    let value = match error {
        Some(e) => format!("Bearer realm=\"epec\", error=\"{e}\""),
        None => "Bearer realm=\"epec\"".to_string(),
    };
    if let Ok(v) = HeaderValue::from_str(&value) {
        r.headers_mut().insert(header::WWW_AUTHENTICATE, v);
    }
    r
}

/// The bearer token of a request, if it sent one in the usual form.
fn bearer(parts: &axum::http::HeaderMap) -> Result<Option<&str>, ()> {
    let Some(v) = parts.get(header::AUTHORIZATION) else {
        return Ok(None);
    };
    let v = v.to_str().map_err(|_| ())?;
    let (scheme, token) = v.split_once(' ').ok_or(())?;
    if !scheme.eq_ignore_ascii_case("bearer") || token.trim().is_empty() {
        return Err(());
    }
    Ok(Some(token.trim()))
}

/// Authenticate and authorize, then decide on the answer without running the handler:
/// `Err` is the refusal to send.
async fn admit(
    state: &AuthState,
    headers: &axum::http::HeaderMap,
    access: Access,
) -> Result<Principal, (Option<Principal>, Response)> {
    let token = match bearer(headers) {
        Ok(Some(t)) => t,
        Ok(None) => {
            return Err((
                None,
                challenge(
                    Problem::new(
                        Category::Unauthenticated,
                        "unauthenticated",
                        "Authentication required",
                        "send a token as Authorization: Bearer <token> (epec token create makes one)",
                    ),
                    None,
                ),
            ));
        }
        Err(()) => {
            return Err((
                None,
                challenge(
                    Problem::new(
                        Category::Unauthenticated,
                        "unauthenticated",
                        "Authentication required",
                        "the Authorization header must be `Bearer <token>`",
                    ),
                    Some("invalid_request"),
                ),
            ));
        }
    };
    let principal = match state.service.authenticate(token).await {
        Ok(p) => p,
        Err(p) if p.category == Category::Unauthenticated => {
            return Err((None, challenge(p, Some("invalid_token"))));
        }
        Err(p) => return Err((None, ApiError::from(p).into_response())),
    };
    if let Some(wait_s) = state.limiter.charge(&principal.name) {
        let mut r = ApiError::from(
            Problem::new(
                Category::RateLimited,
                "rate-limited",
                "Too many requests",
                format!(
                    "token {:?} is over its limit of {} requests a second (burst {}); retry after the time in Retry-After",
                    principal.name, state.limiter.rate_per_s, state.limiter.burst
                ),
            )
            .with("retry_after_s", serde_json::json!(wait_s)),
        )
        .into_response();
        let secs = wait_s.ceil().max(1.0) as u64;
        r.headers_mut()
            .insert(header::RETRY_AFTER, HeaderValue::from(secs));
        return Err((Some(principal), r));
    }
    if let Need::Role(role) = access.need
        && !principal.roles.has(role)
    {
        let r = ApiError::from(missing_role(&principal, role, access.action)).into_response();
        return Err((Some(principal), r));
    }
    Ok(principal)
}

/// The layer.
pub async fn layer(State(state): State<Arc<AuthState>>, mut req: Request, next: Next) -> Response {
    let path = req.uri().path().to_string();
    let route = req
        .extensions()
        .get::<MatchedPath>()
        .map(|p| p.as_str().to_string())
        .unwrap_or_default();
    let method = req.method().clone();
    let access = access(&method, &route, &path);
    if access.need == Need::Public {
        return next.run(req).await;
    }
    let request_id = req
        .extensions()
        .get::<RequestId>()
        .map(|r| r.0.clone())
        .unwrap_or_default();
    let (principal, response) = match admit(&state, req.headers(), access).await {
        Ok(p) => {
            req.extensions_mut().insert(p.clone());
            (Some(p), next.run(req).await)
        }
        Err((p, r)) => (p, r),
    };
    let status = response.status();
    let refused_by_auth = matches!(status.as_u16(), 401 | 403 | 429);
    if access.mutation || refused_by_auth {
        let outcome = if response.headers().contains_key(REPLAYED) {
            "replayed"
        } else if status.is_success() {
            "ok"
        } else if status.is_server_error() {
            "failed"
        } else {
            "refused"
        };
        let location = response
            .headers()
            .get(header::LOCATION)
            .and_then(|v| v.to_str().ok());
        let row = NewAudit {
            principal: principal.as_ref().map(|p| p.name.clone()),
            roles: principal
                .as_ref()
                .map(|p| p.roles.joined())
                .unwrap_or_default(),
            action: access.action.to_string(),
            method: method.to_string(),
            path: path.clone(),
            resource: resource(&path, location),
            request_id,
            outcome: outcome.to_string(),
            status: status.as_u16(),
            detail: response
                .extensions()
                .get::<ProblemSlug>()
                .map(|s| s.0.to_string()),
        };
        if let Err(p) = state.service.audit(row).await {
            // The change (if any) is done and cannot be taken back; the log says so.
            tracing::error!(detail = %p.detail, %path, "audit row not stored");
        }
    }
    response
}

/// The caller of a handler: its principal, and the actor its headers claim.
#[derive(Debug, Clone)]
pub struct Caller {
    /// Who the token says.
    pub principal: Principal,
    claimed: Option<String>,
}

impl Caller {
    /// The actor of a change, given the `actor` the body named (if any).
    ///
    /// # Errors
    /// 403 `actor-mismatch` when the body or the `X-Epec-Actor` header names someone
    /// other than the token's holder.
    pub fn actor(&self, body: Option<&str>) -> Result<Actor, ApiError> {
        Ok(Actor::of(
            &self.principal,
            &[body, self.claimed.as_deref()],
        )?)
    }
}

impl<S: Send + Sync> FromRequestParts<S> for Caller {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, _: &S) -> Result<Self, Self::Rejection> {
        let principal = parts
            .extensions
            .get::<Principal>()
            .cloned()
            .ok_or_else(|| {
                ApiError::internal(&"a protected handler ran without an authenticated principal")
            })?;
        let claimed = parts.headers.get(ACTOR_HEADER).map(|v| {
            v.to_str()
                .map(str::to_string)
                // A header that is not text cannot be the token's name.
                .unwrap_or_else(|_| "\u{fffd}".to_string())
        });
        Ok(Caller { principal, claimed })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_mutating_route_needs_a_role_and_reads_need_a_token() {
        let post = Method::POST;
        for (route, role) in [
            ("/v1/rovers", Role::Admin),
            ("/v1/rovers/{rover}/observations", Role::Planner),
            ("/v1/rovers/{rover}/placements", Role::Planner),
            ("/v1/placements/{id}/approve", Role::Reviewer),
            ("/v1/placements/{id}/reject", Role::Reviewer),
            ("/v1/placements/{id}/uplink", Role::Operator),
            ("/v1/placements/{id}/verification", Role::Operator),
            ("/v1/tokens", Role::Admin),
        ] {
            let a = access(&post, route, route);
            assert_eq!(a.need, Need::Role(role), "{route}");
            assert!(a.mutation, "{route}");
        }
        assert_eq!(access(&Method::GET, "", "/nowhere").need, Need::AnyRole);
        assert_eq!(access(&Method::GET, "", "/healthz").need, Need::Public);
        assert_eq!(
            access(&Method::GET, "", "/docs/index.html").need,
            Need::Public
        );
        assert_eq!(
            access(&Method::GET, "/v1/audit", "/v1/audit").need,
            Need::Role(Role::Admin)
        );
    }

    #[test]
    fn resources_drop_the_verb_or_take_the_location() {
        assert_eq!(
            resource("/v1/placements/12/approve", None),
            "/v1/placements/12"
        );
        assert_eq!(
            resource("/v1/rovers/x/placements", Some("/v1/placements/3")),
            "/v1/placements/3"
        );
        assert_eq!(resource("/v1/rovers/x/arm-models", None), "/v1/rovers/x");
    }

    #[test]
    fn buckets_allow_the_burst_then_refuse_with_a_wait() {
        let limiter = RateLimiter::new(10.0, 3.0);
        for _ in 0..3 {
            assert!(limiter.charge("a").is_none());
        }
        let wait = limiter.charge("a").expect("over the burst");
        // One request refills in 1/rate = 0.1 s, less the few microseconds that passed.
        assert!(wait > 0.09 && wait <= 0.1, "{wait}");
        assert!(limiter.charge("b").is_none(), "buckets are per token");
        assert!(
            RateLimiter::new(0.0, 1.0).charge("a").is_none(),
            "0 is no limit"
        );
    }
}
