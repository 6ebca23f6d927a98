//! The HTTP API (axum): router, authentication and the access table, middleware, the
//! OpenAPI document, problem+json errors, and a handler per operation.
//!
//! A handler extracts its request (a wire type of `crate::wire`), converts it once to the
//! validated inputs of the application layer (`crate::wire::convert`; validation errors
//! arise there), calls one use case of `crate::service` (or, for the stateless geometry
//! tools, one `geometry` function), and answers the result's wire form (or a page from
//! `crate::present`). Handlers hold no workflow logic and no SQL. Every 4xx and 5xx is RFC
//! 9457 problem+json.

pub mod admin;
pub mod auth;
pub mod cached;
pub mod error;
mod geometry;
pub mod idempotency;
pub mod identify;
pub mod images;
pub mod middleware;
mod observations;
pub mod openapi;
mod placements;
pub mod reports;
pub mod review;
mod rovers;
pub mod waypoints;

use std::net::SocketAddr;
use std::path::Path;
use std::sync::Arc;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::http::{StatusCode, header};
use axum::response::IntoResponse;
use axum::routing::{get, post};
use utoipa::OpenApi;
use utoipa_swagger_ui::SwaggerUi;

pub use crate::config::{BODY_LIMIT_BYTES, Limits, ServeConfig};
use crate::problem::{Category, Problem};
use crate::service::{Service, ServiceSettings};
use crate::store::StoreError;
use error::ApiError;

/// A 201 answer with the `Location` of what was made.
pub type Created<T> = (StatusCode, [(header::HeaderName, String); 1], axum::Json<T>);

/// A 201 answer for `body`, made at `location`.
pub fn created<T>(location: String, body: T) -> Created<T> {
    (
        StatusCode::CREATED,
        [(header::LOCATION, location)],
        axum::Json(body),
    )
}

/// A 201 with `Location` and a JSON body already written as bytes.
pub fn created_bytes(location: String, body: Vec<u8>) -> axum::response::Response {
    use axum::response::IntoResponse;
    (
        StatusCode::CREATED,
        [
            (header::LOCATION, location),
            (header::CONTENT_TYPE, "application/json".to_string()),
        ],
        body,
    )
        .into_response()
}

/// What the handlers share: the application layer.
pub type AppState = Service;

/// The state as handlers receive it.
pub type SharedState = Arc<AppState>;

/// The OpenAPI document.
#[derive(OpenApi)]
#[openapi(
    info(
        title = "epec",
        description = "EPEC ground-operations planning for planetary rover arms: correction vectors from fiducial observations, corrected placements with a review workflow, and the geometry tools behind them. Units are in every field name; errors are RFC 9457 problem+json."
    ),
    paths(
        health,
        ready,
        metrics_handler,
        rovers::list_rovers,
        rovers::get_rover,
        rovers::create_rover,
        rovers::add_arm_model,
        rovers::add_stereo_pair,
        observations::create_observation,
        observations::create_observation_batch,
        observations::create_observation_from_labels,
        images::create_observation_from_images,
        observations::get_observation,
        images::get_crop,
        observations::list_corrections,
        cached::create_cached,
        cached::list_cached,
        cached::get_cached,
        identify::create_identification,
        identify::list_identifications,
        identify::get_identification,
        identify::propose,
        identify::approve_proposal,
        reports::degradation,
        reports::degradation_svg,
        reports::field_svg,
        reports::locality_svg,
        review::review,
        placements::create_placement,
        placements::list_placements,
        placements::get_placement,
        placements::uplink_product,
        placements::approve,
        placements::reject,
        placements::uplink,
        placements::verify,
        geometry::project,
        geometry::unproject,
        geometry::triangulate,
        geometry::fk,
        geometry::ik,
        waypoints::waypoint_check,
        admin::list_tokens,
        admin::get_token,
        admin::create_token,
        admin::revoke_token,
        admin::audit,
    ),
    components(schemas(ProblemDoc, crate::wire::IkAllResponse, crate::wire::LocalityVersions))
)]
pub struct ApiDoc;

/// An RFC 9457 problem (extra members carry what was measured).
#[derive(utoipa::ToSchema, serde::Serialize)]
#[schema(as = Problem)]
pub struct ProblemDoc {
    /// URI naming the problem kind, `urn:epec:problem:<slug>`.
    #[serde(rename = "type")]
    pub type_uri: String,
    /// Short summary.
    pub title: String,
    /// HTTP status.
    pub status: u16,
    /// This occurrence.
    pub detail: String,
}

/// The committed OpenAPI document as YAML ([`openapi::document`]).
pub fn openapi_yaml() -> String {
    openapi::yaml()
}

/// Liveness and database check.
#[utoipa::path(get, path = "/healthz", tag = "service", responses((status = 200, body = crate::wire::Health), (status = 503, body = ProblemDoc)))]
async fn health(
    axum::extract::State(state): axum::extract::State<SharedState>,
) -> Result<axum::Json<crate::wire::Health>, ApiError> {
    if state.healthy().await {
        Ok(axum::Json(crate::wire::Health {
            status: "ok".into(),
            version: env!("CARGO_PKG_VERSION").into(),
        }))
    } else {
        Err(ApiError::with_status(
            StatusCode::SERVICE_UNAVAILABLE,
            Problem::new(
                Category::Internal,
                "database-unavailable",
                "Database unavailable",
                "the database does not answer",
            ),
        ))
    }
}

/// Readiness: the database answers a real query (the rovers it holds), and the frozen
/// uplink product of every plan that can still fly (approved or uplinked) still matches its
/// plan (rechecked at most once a minute).
#[utoipa::path(get, path = "/readyz", tag = "service", responses((status = 200, body = crate::wire::Ready), (status = 503, body = ProblemDoc)))]
async fn ready(
    axum::extract::State(state): axum::extract::State<SharedState>,
) -> Result<axum::Json<crate::wire::Ready>, ApiError> {
    match state.ready().await {
        Ok((rovers, frozen_plans_checked)) => Ok(axum::Json(crate::wire::Ready {
            status: "ready".into(),
            rovers,
            frozen_plans_checked,
        })),
        Err(p) => Err(ApiError::with_status(
            StatusCode::SERVICE_UNAVAILABLE,
            Problem::new(
                Category::Internal,
                "not-ready",
                "Not ready",
                format!("not ready: {}", p.detail),
            ),
        )),
    }
}

/// Prometheus text exposition of the process's metrics: requests and latency histograms
/// by route, method and status; database write latency; group-commit sizes; stored vectors.
#[utoipa::path(get, path = "/metrics", tag = "service", responses((status = 200, content_type = "text/plain", body = String)))]
async fn metrics_handler(
    axum::extract::State(state): axum::extract::State<SharedState>,
) -> impl IntoResponse {
    (
        [(header::CONTENT_TYPE, "text/plain; version=0.0.4")],
        crate::metrics::global().render(state.stored_vectors()),
    )
}

async fn openapi_handler() -> impl IntoResponse {
    ([(header::CONTENT_TYPE, "application/yaml")], openapi_yaml())
}

async fn not_found() -> ApiError {
    ApiError::not_found("no such resource")
}

async fn method_not_allowed() -> ApiError {
    ApiError::with_status(
        StatusCode::METHOD_NOT_ALLOWED,
        Problem::new(
            Category::InvalidInput,
            "method-not-allowed",
            "Method not allowed",
            "this resource does not accept that method",
        ),
    )
}

/// The router with the default [`Limits`], for tests.
pub fn app(state: SharedState) -> Router {
    app_with(state, Limits::default())
}

/// The router, for [`serve`].
pub fn app_with(state: SharedState, limits: Limits) -> Router {
    let v1 = Router::new()
        .route(
            "/rovers",
            get(rovers::list_rovers).post(rovers::create_rover),
        )
        .route("/rovers/{rover}", get(rovers::get_rover))
        .route("/rovers/{rover}/arm-models", post(rovers::add_arm_model))
        .route(
            "/rovers/{rover}/stereo-pairs",
            post(rovers::add_stereo_pair),
        )
        .route(
            "/rovers/{rover}/observations",
            post(observations::create_observation),
        )
        .route(
            "/rovers/{rover}/observations/batch",
            post(observations::create_observation_batch),
        )
        .route(
            "/rovers/{rover}/observations/from-labels",
            post(observations::create_observation_from_labels),
        )
        .route(
            "/rovers/{rover}/observations/from-images",
            post(images::create_observation_from_images)
                .layer(DefaultBodyLimit::max(limits.image_body_limit_bytes)),
        )
        .route("/observations/{id}", get(observations::get_observation))
        .route("/observations/{id}/crops/{eye}", get(images::get_crop))
        .route(
            "/rovers/{rover}/cached-corrections",
            get(cached::list_cached).post(cached::create_cached),
        )
        .route(
            "/rovers/{rover}/cached-corrections/{id}",
            get(cached::get_cached),
        )
        .route(
            "/rovers/{rover}/identifications",
            get(identify::list_identifications).post(identify::create_identification),
        )
        .route(
            "/rovers/{rover}/identifications/{id}",
            get(identify::get_identification),
        )
        .route(
            "/rovers/{rover}/identifications/{id}/propose",
            post(identify::propose),
        )
        .route(
            "/rovers/{rover}/model-proposals/{id}/approve",
            post(identify::approve_proposal),
        )
        .route(
            "/rovers/{rover}/corrections",
            get(observations::list_corrections),
        )
        .route(
            "/rovers/{rover}/reports/degradation",
            get(reports::degradation),
        )
        .route(
            "/rovers/{rover}/reports/degradation.svg",
            get(reports::degradation_svg),
        )
        .route(
            "/rovers/{rover}/corrections/field.svg",
            get(reports::field_svg),
        )
        .route("/placements/{id}/locality.svg", get(reports::locality_svg))
        .route("/placements/{id}/review", get(review::review))
        .route(
            "/rovers/{rover}/placements",
            get(placements::list_placements).post(placements::create_placement),
        )
        .route(
            "/placements/{id}/uplink-product",
            get(placements::uplink_product),
        )
        .route("/placements/{id}", get(placements::get_placement))
        .route("/placements/{id}/approve", post(placements::approve))
        .route("/placements/{id}/reject", post(placements::reject))
        .route("/placements/{id}/uplink", post(placements::uplink))
        .route("/placements/{id}/verification", post(placements::verify))
        .route("/geometry/project", post(geometry::project))
        .route("/geometry/unproject", post(geometry::unproject))
        .route("/geometry/triangulate", post(geometry::triangulate))
        .route("/geometry/fk", post(geometry::fk))
        .route("/geometry/ik", post(geometry::ik))
        .route("/waypoints/check", post(waypoints::waypoint_check))
        .route("/tokens", get(admin::list_tokens).post(admin::create_token))
        .route("/tokens/{name}", get(admin::get_token))
        .route("/tokens/{name}/revoke", post(admin::revoke_token))
        .route("/audit", get(admin::audit));
    let router = Router::new()
        .route("/healthz", get(health))
        .route("/readyz", get(ready))
        .route("/metrics", get(metrics_handler))
        .route("/openapi.yaml", get(openapi_handler))
        .nest("/v1", v1)
        .merge(
            SwaggerUi::new("/docs")
                .external_url_unchecked("/openapi.json", openapi::document())
                // Swagger UI's default validator badge sends the document to an outside
                // host; a mission support area has none, and the document is ours.
                .config(utoipa_swagger_ui::Config::default().validator_url("none")),
        )
        .fallback(not_found)
        .method_not_allowed_fallback(method_not_allowed);
    with_layers(router, state, limits, LAYERS)
}

/// How many request layers [`with_layers`] knows.
const LAYERS: usize = 4;

/// `router` with the outermost `layers` (0–[`LAYERS`]) of the request layers, innermost
/// first when all are on: the body limit, idempotency, authentication, then the request
/// id, timeout, log line and metrics (`middleware::around`) around everything.
fn with_layers(
    mut router: Router<SharedState>,
    state: SharedState,
    limits: Limits,
    layers: usize,
) -> Router {
    if layers >= 4 {
        router = router.layer(DefaultBodyLimit::max(limits.body_limit_bytes));
    }
    if layers >= 3 {
        // The three layers in one `from_fn` (see `middleware::Rest`).
        let all = Layers {
            around: Arc::new(middleware::Shared::new(limits)),
            auth: auth::AuthState::new(state.clone(), &limits),
            idempotency: (state.clone(), limits),
        };
        return router
            .layer(axum::middleware::from_fn_with_state(all, run_layers))
            .with_state(state);
    }
    // One `from_fn` a layer: only `bare_router` asks for fewer than three.
    if layers >= 2 {
        router = router.layer(axum::middleware::from_fn_with_state(
            auth::AuthState::new(state.clone(), &limits),
            auth::layer::<axum::middleware::Next>,
        ));
    }
    if layers >= 1 {
        router = router.layer(axum::middleware::from_fn_with_state(
            Arc::new(middleware::Shared::new(limits)),
            middleware::around::<axum::middleware::Next>,
        ));
    }
    router.with_state(state)
}

/// The states of the three request layers.
#[derive(Clone)]
struct Layers {
    around: Arc<middleware::Shared>,
    auth: Arc<auth::AuthState>,
    idempotency: (SharedState, Limits),
}

/// The request id, timeout, log line and metrics, then authentication, then idempotency,
/// then the router.
async fn run_layers(
    axum::extract::State(all): axum::extract::State<Layers>,
    req: axum::extract::Request,
    next: axum::middleware::Next,
) -> axum::response::Response {
    let rest = ThenAuth {
        auth: all.auth,
        idempotency: all.idempotency,
        next,
    };
    middleware::around(axum::extract::State(all.around), req, rest).await
}

/// Authentication, then idempotency, then the router.
struct ThenAuth {
    auth: Arc<auth::AuthState>,
    idempotency: (SharedState, Limits),
    next: axum::middleware::Next,
}

impl middleware::Rest for ThenAuth {
    fn run(
        self,
        req: axum::extract::Request,
    ) -> impl std::future::Future<Output = axum::response::Response> + Send {
        let rest = ThenIdempotency {
            idempotency: self.idempotency,
            next: self.next,
        };
        auth::layer(axum::extract::State(self.auth), req, rest)
    }
}

/// Idempotency, then the router.
struct ThenIdempotency {
    idempotency: (SharedState, Limits),
    next: axum::middleware::Next,
}

impl middleware::Rest for ThenIdempotency {
    fn run(
        self,
        req: axum::extract::Request,
    ) -> impl std::future::Future<Output = axum::response::Response> + Send {
        idempotency::layer(axum::extract::State(self.idempotency), req, self.next)
    }
}

/// `/healthz` alone, with the outermost `layers` (0–4) of [`app_with`]'s request layers:
/// 0 none; 1 the request id, timeout, log line and metrics (`middleware::around`); 2 and
/// authentication; 3 and idempotency; 4 and the body limit (all of them). The reference
/// against which `benches/load.sh` measures what the layers cost, one at a time. Not
/// served by `epec`; used by `examples/bare_serve.rs` only.
#[doc(hidden)]
pub fn bare_router(state: SharedState, limits: Limits, layers: usize) -> Router {
    let router = Router::new().route("/healthz", get(health));
    with_layers(router, state, limits, layers.min(LAYERS))
}

/// Open the store, seed it, and build the state (the application layer over it).
///
/// # Errors
/// [`StoreError`] when the database cannot be opened, migrated or seeded.
pub async fn open_state(db: &Path) -> Result<SharedState, StoreError> {
    open_state_with(db, ServiceSettings::default()).await
}

/// [`open_state`] with explicit settings.
///
/// # Errors
/// As [`open_state`].
pub async fn open_state_with(
    db: &Path,
    settings: ServiceSettings,
) -> Result<SharedState, StoreError> {
    Ok(Arc::new(Service::open_with(db, settings).await?))
}

/// Run the service until SIGINT or SIGTERM, then finish in-flight requests and close the
/// database.
///
/// # Errors
/// `database-in-use` (naming the holder's PID) when another process serves the same
/// file; `serve-failed` when the database or the listener cannot be set up.
pub async fn serve(config: ServeConfig) -> Result<(), Problem> {
    let failed = |detail: String| {
        Problem::new(
            Category::Internal,
            "serve-failed",
            "The service could not run",
            detail,
        )
    };
    // One owner per database: a second server would keep its own caches and index and
    // silently disagree with this one. Held until the process ends.
    let _lock = crate::store::DbLock::acquire(&config.db).map_err(|e| match e {
        crate::store::LockError::Held { holder_pid, .. } => Problem::new(
            Category::Conflict,
            "database-in-use",
            "The database is served by another process",
            e.to_string(),
        )
        .with("holder_pid", serde_json::json!(holder_pid))
        .with("db", serde_json::json!(config.db.display().to_string())),
        other => failed(other.to_string()),
    })?;
    let state = open_state_with(&config.db, config.settings)
        .await
        .map_err(|e| failed(format!("cannot open {}: {e}", config.db.display())))?;
    match state.bootstrap_token().await {
        Ok(None) => {}
        Ok(Some(t)) => {
            eprintln!(
                "epec: the database had no tokens, so it now has one admin token named {:?}. \
                 It is shown only this once and stored only as a hash; keep it, use it to make \
                 named tokens (epec token create, or POST /v1/tokens), then revoke it:\n{}",
                t.name, t.token
            );
            tracing::warn!(token = %t.name, "bootstrap admin token created");
        }
        Err(p) => return Err(failed(format!("cannot read the tokens: {}", p.detail))),
    }
    let listener = tokio::net::TcpListener::bind(config.bind)
        .await
        .map_err(|e| failed(format!("cannot listen on {}: {e}", config.bind)))?;
    let addr = listener.local_addr().map_err(|e| failed(e.to_string()))?;
    tracing::info!(%addr, db = %config.db.display(), "epec listening");
    eprintln!(
        "epec listening on http://{addr} (database {}; API docs at http://{addr}/docs)",
        config.db.display()
    );
    let store = state.store.clone();
    // Responses are written whole; Nagle's algorithm could only hold a segment back.
    let listener = axum::serve::ListenerExt::tap_io(listener, |tcp| {
        if let Err(e) = tcp.set_nodelay(true) {
            tracing::debug!(error = %e, "TCP_NODELAY not set");
        }
    });
    let app = app_with(state, config.limits).into_make_service_with_connect_info::<SocketAddr>();
    axum::serve(listener, app)
        .with_graceful_shutdown(shutdown_signal())
        .await
        .map_err(|e| failed(e.to_string()))?;
    store.close().await;
    tracing::info!("epec stopped");
    Ok(())
}

async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let terminate = std::future::pending::<()>();
    tokio::select! {
        () = ctrl_c => {},
        () = terminate => {},
    }
    tracing::info!("shutdown signal received");
}
