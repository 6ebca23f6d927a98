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
use axum::http::{HeaderValue, Method, StatusCode, header};
use axum::response::{IntoResponse, Response};

use super::SharedState;
use super::error::{ApiError, ProblemSlug};
use super::idempotency::REPLAYED;
use super::middleware::{RequestId, Rest};
use crate::config::Limits;
use crate::problem::{Category, Problem};
use crate::service::auth::{Principal, Role, missing_role};
use crate::service::input::Actor;
use crate::store::{AuditContext, NewAudit};

/// The header that can name the actor of a request (only the token's own name is
/// accepted).
pub const ACTOR_HEADER: &str = "x-epec-actor";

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
        "/v1/rovers/{rover}/observations/from-images" if post => {
            change("observation.create_from_images", Planner)
        }
        "/v1/observations/{id}" if get => read("observation.read"),
        "/v1/observations/{id}/crops/{eye}" if get => read("observation.crop"),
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
        "/v1/tokens/{name}" if get => Access {
            need: Need::Role(Admin),
            ..read("token.read")
        },
        "/v1/tokens/{name}/revoke" if post => change("token.revoke", Admin),
        "/v1/rovers/{rover}/placements" if get => read("placement.list"),
        "/v1/placements/{id}/uplink-product" if get => read("placement.uplink_product"),
        "/v1/audit" if get => Access {
            need: Need::Role(Admin),
            ..read("audit.read")
        },
        r if r.starts_with("/v1/geometry/") && post => read("geometry.compute"),
        "/v1/waypoints/check" if post => read("waypoint.check"),
        _ => read("unknown"),
    }
}

/// The path without its verb (`/v1/placements/12/approve` → `/v1/placements/12`).
fn without_verb(path: &str) -> Option<&str> {
    [
        "/approve",
        "/reject",
        "/uplink",
        "/verification",
        "/revoke",
        "/arm-models",
        "/stereo-pairs",
        "/propose",
    ]
    .iter()
    .find_map(|verb| path.strip_suffix(verb))
}

/// What a change was done to: the created resource (`Location`) when there is one, else
/// the path without its verb.
fn resource(path: &str, location: Option<&str>) -> String {
    if let Some(l) = location {
        return l.to_string();
    }
    without_verb(path).unwrap_or(path).to_string()
}

/// What a successful change of `route` (at `path`) is done to, as the audit row written
/// in its transaction names it (`{id}`: the row it creates; the same as the `Location`
/// answered), and the status it answers.
pub fn change_target(route: &str, path: &str) -> (String, u16) {
    match route {
        "/v1/rovers/{rover}/placements" => ("/v1/placements/{id}".into(), 201),
        "/v1/rovers/{rover}/observations"
        | "/v1/rovers/{rover}/observations/from-labels"
        | "/v1/rovers/{rover}/observations/from-images" => ("/v1/observations/{id}".into(), 201),
        "/v1/rovers/{rover}/cached-corrections" | "/v1/rovers/{rover}/identifications" => {
            (format!("{path}/{{id}}"), 201)
        }
        r if r.ends_with("/approve")
            || r.ends_with("/reject")
            || r.ends_with("/uplink")
            || r.ends_with("/revoke") =>
        {
            (resource(path, None), 200)
        }
        _ => (resource(path, None), 201),
    }
}

/// One token bucket.
#[derive(Debug, Clone, Copy)]
struct Bucket {
    tokens: f64,
    at: Instant,
}

/// Most buckets a limiter keeps (see [`RateLimiter::charge`]).
const MAX_BUCKETS: usize = 10_000;

/// Per-caller token buckets: each caller (a token's name, or a peer address for requests
/// without a valid token) may make `rate_per_s` requests a second sustained, and `burst`
/// at once.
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
        if buckets.len() >= MAX_BUCKETS && !buckets.contains_key(name) {
            // A bucket that has refilled to its burst is the same as no bucket: drop
            // those, so that many callers (many peer addresses) cannot grow the map
            // without end. If every one is still draining, the new caller waits.
            let (rate, burst) = (self.rate_per_s, self.burst);
            buckets.retain(|_, b| b.tokens + now.duration_since(b.at).as_secs_f64() * rate < burst);
            if buckets.len() >= MAX_BUCKETS {
                return Some(1.0 / self.rate_per_s);
            }
        }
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

/// Most (peer, route, window) keys of refusals held for coalescing; refusals beyond it
/// are counted under one overflow key per route and window.
const MAX_COALESCED: usize = 10_000;

/// Refusals of requests without a valid token, coalesced: one audit row per peer
/// address, route and window, with the count of requests it stands for. A flood of them
/// then costs one row a minute per peer and route, not one row (and one trip through the
/// single writer) a request.
#[derive(Debug)]
struct Refusals {
    window_s: u64,
    pending: Mutex<HashMap<(String, String, u64), NewAudit>>,
}

impl Refusals {
    fn window_now(&self) -> u64 {
        let secs = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0);
        secs / self.window_s.max(1)
    }

    fn add(&self, peer: &str, route: &str, row: NewAudit) {
        let window = self.window_now();
        let mut pending = self
            .pending
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let mut key = (peer.to_string(), route.to_string(), window);
        if pending.len() >= MAX_COALESCED && !pending.contains_key(&key) {
            key.0 = "overflow".to_string();
        }
        pending
            .entry(key)
            .and_modify(|r| r.count += 1)
            .or_insert(row);
    }

    /// The rows of windows that have closed (all of them with `all`).
    fn take_due(&self, all: bool) -> Vec<NewAudit> {
        let window = self.window_now();
        let mut pending = self
            .pending
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let due: Vec<_> = pending
            .keys()
            .filter(|k| all || k.2 < window)
            .cloned()
            .collect();
        due.into_iter().filter_map(|k| pending.remove(&k)).collect()
    }
}

/// What the layer shares: the service, the rate buckets and the coalesced refusals.
#[derive(Debug)]
pub struct AuthState {
    service: SharedState,
    limiter: RateLimiter,
    anonymous: RateLimiter,
    refusals: Arc<Refusals>,
    /// The body limits, bytes: a change's body is read within its route's before its
    /// task starts.
    limits: Limits,
    /// Image requests being read or worked on ([`crate::config::IMAGE_CONCURRENCY`]).
    images: tokio::sync::Semaphore,
}

impl AuthState {
    /// The layer's state over `service` with the rate limits of `limits`. On a Tokio
    /// runtime it starts the task that writes the coalesced refusals of each closed
    /// window.
    pub fn new(service: SharedState, limits: &Limits) -> Arc<AuthState> {
        let refusals = Arc::new(Refusals {
            window_s: limits.audit_coalesce_s.max(1),
            pending: Mutex::default(),
        });
        if let Ok(rt) = tokio::runtime::Handle::try_current() {
            let weak = Arc::downgrade(&refusals);
            let writer = service.clone();
            let tick = std::time::Duration::from_secs(limits.audit_coalesce_s.clamp(1, 5));
            rt.spawn(async move {
                loop {
                    tokio::time::sleep(tick).await;
                    // The router (and so the refusals) is gone: write what is left.
                    let (rows, last) = match weak.upgrade() {
                        Some(r) => (r.take_due(false), false),
                        None => break,
                    };
                    if !rows.is_empty()
                        && let Err(p) = writer.audit_rows(&rows).await
                    {
                        tracing::error!(detail = %p.detail, rows = rows.len(), "coalesced refusals not audited");
                    }
                    if last {
                        break;
                    }
                }
            });
        }
        Arc::new(AuthState {
            service,
            limiter: RateLimiter::new(limits.rate_per_s, limits.rate_burst),
            anonymous: RateLimiter::new(limits.anonymous_rate_per_s, limits.anonymous_rate_burst),
            refusals,
            limits: *limits,
            images: tokio::sync::Semaphore::new(crate::config::IMAGE_CONCURRENCY),
        })
    }
}

impl Drop for AuthState {
    fn drop(&mut self) {
        let rows = self.refusals.take_due(true);
        if rows.is_empty() {
            return;
        }
        let writer = self.service.clone();
        if let Ok(rt) = tokio::runtime::Handle::try_current() {
            rt.spawn(async move {
                if let Err(p) = writer.audit_rows(&rows).await {
                    tracing::error!(detail = %p.detail, "coalesced refusals not audited at shutdown");
                }
            });
        }
    }
}

/// A 429 with `Retry-After`.
fn too_many(detail: String, wait_s: f64) -> Response {
    let mut r = ApiError::from(
        Problem::new(
            Category::RateLimited,
            "rate-limited",
            "Too many requests",
            detail,
        )
        .with("retry_after_s", serde_json::json!(wait_s)),
    )
    .into_response();
    let secs = wait_s.ceil().max(1.0) as u64;
    r.headers_mut()
        .insert(header::RETRY_AFTER, HeaderValue::from(secs));
    r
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
        let r = too_many(
            format!(
                "token {:?} is over its limit of {} requests a second (burst {}); retry after the time in Retry-After",
                principal.name, state.limiter.rate_per_s, state.limiter.burst
            ),
            wait_s,
        );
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

/// The peer address of a request (`unknown` when the server was not told it).
fn peer(req: &Request) -> String {
    req.extensions()
        .get::<axum::extract::ConnectInfo<std::net::SocketAddr>>()
        .map(|c| c.0.ip().to_string())
        .unwrap_or_else(|| "unknown".to_string())
}

/// The audit row of a request answered `response` that the handler's own transaction did
/// not write.
fn audit_row(
    principal: Option<&Principal>,
    access: Access,
    method: &Method,
    path: &str,
    request_id: String,
    response: &Response,
) -> NewAudit {
    let status = response.status();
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
    NewAudit {
        principal: principal.map(|p| p.name.to_string()),
        roles: principal.map(|p| p.roles.joined()).unwrap_or_default(),
        action: access.action.to_string(),
        method: method.to_string(),
        path: crate::store::cut(path, crate::store::AUDIT_PATH_MAX_CHARS),
        resource: resource(path, location),
        request_id,
        outcome: outcome.to_string(),
        status: status.as_u16(),
        detail: response
            .extensions()
            .get::<ProblemSlug>()
            .map(|s| s.0.to_string()),
        count: 1,
    }
}

/// Run an admitted change and audit what its handler's transaction did not: a replayed
/// answer, a refusal, a failure. A successful change wrote its own row with the change.
async fn run_admitted<R: Rest>(
    state: Arc<AuthState>,
    principal: Principal,
    access: Access,
    route: String,
    mut req: Request,
    next: R,
) -> Response {
    let method = req.method().clone();
    let path = req.uri().path().to_string();
    let request_id = req
        .extensions()
        .get::<RequestId>()
        .map(|r| r.0.clone())
        .unwrap_or_default();
    let context = access.mutation.then(|| {
        let (resource, status) = change_target(&route, &path);
        AuditContext::http(
            &principal.name,
            &principal.roles.joined(),
            access.action,
            method.as_str(),
            &path,
            &resource,
            &request_id,
            status,
        )
    });
    if let Some(c) = &context {
        req.extensions_mut().insert(c.clone());
    }
    req.extensions_mut().insert(principal.clone());
    let response = next.run(req).await;
    let Some(context) = context else {
        return response;
    };
    let replayed = response.headers().contains_key(REPLAYED);
    if response.status().is_success() && !replayed && context.written() {
        return response;
    }
    // A dry run of the image route changes nothing: its row is written here, with the
    // status it answered.
    let dry_run = route == crate::config::IMAGE_ROUTE && response.status() == StatusCode::OK;
    if response.status().is_success() && !replayed && !dry_run {
        tracing::error!(%path, action = access.action, "a change answered success without its audit row in its transaction; audited after it");
    }
    let row = audit_row(
        Some(&principal),
        access,
        &method,
        &path,
        request_id,
        &response,
    );
    if let Err(p) = state.service.audit(row).await {
        tracing::error!(detail = %p.detail, %path, "audit row not stored");
    }
    response
}

/// The layer.
pub async fn layer<R: Rest>(
    State(state): State<Arc<AuthState>>,
    req: Request,
    next: R,
) -> Response {
    // The matched route is shared (`Arc<str>` inside); it is copied only for a change.
    let matched = req.extensions().get::<MatchedPath>().cloned();
    let route = matched.as_ref().map_or("", MatchedPath::as_str);
    let method = req.method().clone();
    let access = access(&method, route, req.uri().path());
    if access.need == Need::Public {
        return next.run(req).await;
    }
    match admit(&state, req.headers(), access).await {
        Ok(principal) if access.mutation => {
            // The body is read here, on the request's own future, so that a request whose
            // body has not arrived when it times out (or whose client goes away) ends with
            // it: a body that arrives after the 503 starts nothing.
            let limit = state.limits.body_limit_for(route);
            // An image request holds megabytes: only a few are read at once.
            let _image_slot = if route == crate::config::IMAGE_ROUTE {
                match state.images.acquire().await {
                    Ok(p) => Some(p),
                    Err(_) => {
                        return ApiError::internal(&"the image slots are closed").into_response();
                    }
                }
            } else {
                None
            };
            let (parts, body) = req.into_parts();
            let bytes = match axum::body::to_bytes(body, limit).await {
                Ok(b) => b,
                Err(_) => {
                    return ApiError::from(crate::problem::Problem::new(
                        crate::problem::Category::TooLarge,
                        "body-too-large",
                        "Request body too large",
                        format!(
                            "the body is over the limit of {limit} bytes, or could not be read"
                        ),
                    ))
                    .into_response();
                }
            };
            let req = Request::from_parts(parts, axum::body::Body::from(bytes));
            // A change then runs to completion on its own task, its in-memory follow-ups
            // (index, caches) included, even when the client goes away or the request
            // times out after the commit: the future dropped then is only this one.
            let task = tokio::spawn(run_admitted(
                state.clone(),
                principal,
                access,
                route.to_string(),
                req,
                next,
            ));
            match task.await {
                Ok(r) => r,
                Err(e) => {
                    ApiError::internal(&format!("a change's task failed: {e}")).into_response()
                }
            }
        }
        Ok(principal) => {
            // A read has no audit context and no row: it only carries the principal.
            let mut req = req;
            req.extensions_mut().insert(principal);
            next.run(req).await
        }
        Err((Some(principal), response)) => {
            let request_id = req
                .extensions()
                .get::<RequestId>()
                .map(|r| r.0.clone())
                .unwrap_or_default();
            let row = audit_row(
                Some(&principal),
                access,
                &method,
                req.uri().path(),
                request_id,
                &response,
            );
            if let Err(p) = state.service.audit(row).await {
                tracing::error!(detail = %p.detail, "audit row not stored");
            }
            response
        }
        Err((None, response)) => {
            // No valid token: limited per peer address, audited coalesced.
            let peer = peer(&req);
            let response = match state.anonymous.charge(&peer) {
                None => response,
                Some(wait_s) => too_many(
                    format!(
                        "{peer} sent more than {} requests a second without a valid token; retry after the time in Retry-After",
                        state.anonymous.rate_per_s
                    ),
                    wait_s,
                ),
            };
            let request_id = req
                .extensions()
                .get::<RequestId>()
                .map(|r| r.0.clone())
                .unwrap_or_default();
            let mut row = audit_row(
                None,
                access,
                &method,
                req.uri().path(),
                request_id,
                &response,
            );
            row.resource = format!("peer:{peer}");
            let key_route = if route.is_empty() { "unmatched" } else { route };
            state
                .refusals
                .add(&peer, &format!("{method} {key_route}"), row);
            response
        }
    }
}

/// The caller of a handler: its principal, and the actor its headers claim.
#[derive(Debug, Clone)]
pub struct Caller {
    /// Who the token says.
    pub principal: Principal,
    claimed: Option<String>,
    audit: Option<AuditContext>,
}

impl Caller {
    /// The actor of a change, given the `actor` the body named (if any).
    ///
    /// # Errors
    /// 403 `actor-mismatch` when the body or the `X-Epec-Actor` header names someone
    /// other than the token's holder.
    pub fn actor(&self, body: Option<&str>) -> Result<Actor, ApiError> {
        let actor = Actor::of(&self.principal, &[body, self.claimed.as_deref()])?;
        Ok(match &self.audit {
            Some(a) => actor.with_audit(a.clone()),
            None => actor,
        })
    }

    /// [`Caller::actor`] for a change whose audit row names `resource` (a creation whose
    /// name is in its body: a rover, a token).
    ///
    /// # Errors
    /// As [`Caller::actor`].
    pub fn actor_at(&self, body: Option<&str>, resource: &str) -> Result<Actor, ApiError> {
        let actor = Actor::of(&self.principal, &[body, self.claimed.as_deref()])?;
        Ok(match &self.audit {
            Some(a) => actor.with_audit(a.clone().with_resource(resource)),
            None => actor,
        })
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
        let audit = parts.extensions.get::<AuditContext>().cloned();
        Ok(Caller {
            principal,
            claimed,
            audit,
        })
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
        // At 0.1 requests a second one request refills in 10 s: however long this
        // machine stalls between the calls below (measured), the wait is 10 s less that.
        let limiter = RateLimiter::new(0.1, 3.0);
        let started = Instant::now();
        for _ in 0..3 {
            assert!(limiter.charge("a").is_none());
        }
        let wait = limiter.charge("a").expect("over the burst");
        let passed = started.elapsed().as_secs_f64();
        assert!(
            wait <= 10.0 && wait >= 10.0 - passed - 1e-9,
            "{wait} after {passed} s"
        );
        assert!(limiter.charge("b").is_none(), "buckets are per token");
        assert!(
            RateLimiter::new(0.0, 1.0).charge("a").is_none(),
            "0 is no limit"
        );
    }
}
