//! The HTTP API (axum): router, handlers per resource, wire types and errors.
//!
//! A handler extracts its request DTO, converts it to domain types (validation errors
//! arise there), calls the domain (`epec`, `geometry`), persists through `store`, and maps
//! the result to a response DTO. Every 4xx and 5xx is RFC 9457 problem+json.

pub mod convert;
pub mod dto;
pub mod error;
mod geometry;
mod observations;
mod placements;
mod rovers;

use std::collections::HashMap;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, RwLock};

use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::http::{StatusCode, header};
use axum::response::IntoResponse;
use axum::routing::{get, post};
use tower_http::trace::TraceLayer;
use utoipa::OpenApi;
use utoipa_swagger_ui::SwaggerUi;

use crate::epec::locality::{LocalityModel, fit_locality};
use crate::geometry::camera::CameraModel;
use crate::geometry::camera_file::parse_model_file;
use crate::geometry::kinematics::ArmModel;
use crate::geometry::spatial::SpatialIndex;
use crate::models::parse_arm_model;
use crate::problem::{Category, Problem};
use crate::store::{
    ArmModelRecord, CorrectionQuery, CorrectionRecord, PlacementQueue, RoverRecord,
    StereoPairRecord, Store, StoreError,
};
use error::ApiError;

/// Largest request body accepted, bytes.
pub const BODY_LIMIT_BYTES: usize = 1 << 20;

/// Parsed models by row id. Model rows never change, so entries never go stale.
#[derive(Debug, Default)]
pub struct ModelCache {
    arms: RwLock<HashMap<i64, Arc<ArmModel>>>,
    pairs: RwLock<HashMap<i64, Arc<(CameraModel, CameraModel)>>>,
}

impl ModelCache {
    /// The parsed arm of a stored version.
    ///
    /// # Errors
    /// 500 when a stored model no longer parses (it was validated on the way in).
    pub fn arm(&self, rec: &ArmModelRecord) -> Result<Arc<ArmModel>, ApiError> {
        if let Some(a) = self.arms.read().ok().and_then(|m| m.get(&rec.id).cloned()) {
            return Ok(a);
        }
        let (_, model) = parse_arm_model(&rec.model_json).map_err(|e| {
            ApiError::internal(&StoreError::Corrupt(format!("arm model {}: {e}", rec.id)))
        })?;
        let model = Arc::new(model);
        if let Ok(mut m) = self.arms.write() {
            m.insert(rec.id, model.clone());
        }
        Ok(model)
    }

    /// The parsed cameras of a stored stereo-pair version.
    ///
    /// # Errors
    /// 500 when a stored model no longer parses.
    pub fn pair(
        &self,
        rec: &StereoPairRecord,
    ) -> Result<Arc<(CameraModel, CameraModel)>, ApiError> {
        if let Some(p) = self.pairs.read().ok().and_then(|m| m.get(&rec.id).cloned()) {
            return Ok(p);
        }
        let parse = |t: &str| {
            parse_model_file(t).map(|f| f.model).map_err(|e| {
                ApiError::internal(&StoreError::Corrupt(format!("stereo pair {}: {e}", rec.id)))
            })
        };
        let pair = Arc::new((parse(&rec.left_model)?, parse(&rec.right_model)?));
        if let Ok(mut m) = self.pairs.write() {
            m.insert(rec.id, pair.clone());
        }
        Ok(pair)
    }
}

/// Shared state of the handlers.
///
/// Rover records never change and model versions only change through this service, so
/// both are cached in-process (the cache is updated when a version is added). One service
/// process owns a database file; several processes on one file would each keep their own
/// cache and could plan with a model version another process has replaced.
#[derive(Debug)]
pub struct AppState {
    /// The database.
    pub store: Store,
    /// Group commit of new first plans.
    pub placements: PlacementQueue,
    /// Parsed models.
    pub cache: ModelCache,
    rovers: RwLock<HashMap<String, RoverRecord>>,
    current_arms: RwLock<HashMap<i64, ArmModelRecord>>,
    current_pairs: RwLock<HashMap<(i64, String), StereoPairRecord>>,
    vectors: RwLock<HashMap<i64, SpatialIndex<CorrectionRecord>>>,
    locality: RwLock<HashMap<i64, Option<LocalityModel>>>,
    locality_generation: AtomicU64,
}

/// Verifications needed before the locality model predicts errors.
pub const MIN_LOCALITY_SAMPLES: usize = 3;

impl AppState {
    /// State over an opened store; starts the placement queue's task.
    ///
    /// # Panics
    /// Outside a Tokio runtime.
    pub fn new(store: Store) -> AppState {
        AppState {
            placements: PlacementQueue::start(store.clone()),
            store,
            cache: ModelCache::default(),
            rovers: RwLock::default(),
            current_arms: RwLock::default(),
            current_pairs: RwLock::default(),
            vectors: RwLock::default(),
            locality: RwLock::default(),
            locality_generation: AtomicU64::new(0),
        }
    }

    /// The rover's locality model from its verification history (`None` below
    /// [`MIN_LOCALITY_SAMPLES`]), fitted once and kept until the next verification.
    ///
    /// # Errors
    /// From the store.
    pub async fn locality_model(&self, rover_id: i64) -> Result<Option<LocalityModel>, StoreError> {
        if let Some(m) = self
            .locality
            .read()
            .ok()
            .and_then(|m| m.get(&rover_id).copied())
        {
            return Ok(m);
        }
        let generation = self.locality_generation.load(Ordering::Acquire);
        let history = self.store.locality_history(rover_id).await?;
        let model = if history.len() >= MIN_LOCALITY_SAMPLES {
            fit_locality(&history).ok()
        } else {
            None
        };
        // A verification committed while we read: do not cache what may predate it.
        if self.locality_generation.load(Ordering::Acquire) == generation {
            if let Ok(mut m) = self.locality.write() {
                m.insert(rover_id, model);
            }
        }
        Ok(model)
    }

    /// Drop the cached locality model after a verification of the rover was stored.
    pub fn forget_locality(&self, rover_id: i64) {
        self.locality_generation.fetch_add(1, Ordering::AcqRel);
        if let Ok(mut m) = self.locality.write() {
            m.remove(&rover_id);
        }
    }

    /// Load every stored correction vector into the in-memory spatial index. The database
    /// (and its R*Tree) stays the record; the index serves the hot lookups without a
    /// database round trip each, and is appended to after every commit.
    ///
    /// # Errors
    /// From the store.
    pub async fn load_vectors(&self) -> Result<usize, StoreError> {
        let mut total = 0;
        for rover in self.store.list_rovers().await? {
            let mut after_id = None;
            loop {
                let (page, next) = self
                    .store
                    .corrections(&CorrectionQuery {
                        rover_id: rover.id,
                        after_id,
                        limit: 1000,
                        ..CorrectionQuery::default()
                    })
                    .await?;
                total += page.len();
                self.index_vectors(page);
                match next {
                    Some(n) => after_id = Some(n),
                    None => break,
                }
            }
        }
        Ok(total)
    }

    /// Add committed vectors to the index (ids already present are ignored).
    pub fn index_vectors(&self, records: impl IntoIterator<Item = CorrectionRecord>) {
        if let Ok(mut m) = self.vectors.write() {
            for r in records {
                let p = nalgebra::Vector3::from(r.location_m);
                m.entry(r.rover_id).or_default().insert(r.id, p, r);
            }
        }
    }

    /// The `k` accepted vectors of an arm-model version nearest `point` within
    /// `radius_m`, nearest first, equal distances to the latest sol then the latest id.
    pub fn nearest_vectors(
        &self,
        rover_id: i64,
        arm_model_id: i64,
        point: &[f64; 3],
        radius_m: f64,
        k: usize,
    ) -> Vec<(CorrectionRecord, f64)> {
        let Ok(m) = self.vectors.read() else {
            return Vec::new();
        };
        let Some(index) = m.get(&rover_id) else {
            return Vec::new();
        };
        index
            .nearest(
                &nalgebra::Vector3::from(*point),
                radius_m,
                k,
                |c| c.accepted && c.arm_model_id == arm_model_id,
                |a, b| b.sol.cmp(&a.sol).then(b.id.cmp(&a.id)),
            )
            .into_iter()
            .map(|(c, d)| (c.clone(), d))
            .collect()
    }

    /// Vectors within `radius_m` of `point` passing `keep`, by id.
    pub fn vectors_near(
        &self,
        rover_id: i64,
        point: &[f64; 3],
        radius_m: f64,
        keep: impl Fn(&CorrectionRecord) -> bool,
    ) -> Vec<(CorrectionRecord, f64)> {
        let Ok(m) = self.vectors.read() else {
            return Vec::new();
        };
        let Some(index) = m.get(&rover_id) else {
            return Vec::new();
        };
        let mut out: Vec<(CorrectionRecord, f64)> = index
            .within(&nalgebra::Vector3::from(*point), radius_m, keep)
            .into_iter()
            .map(|(c, d)| (c.clone(), d))
            .collect();
        out.sort_by_key(|(c, _)| c.id);
        out
    }

    /// A rover by name.
    ///
    /// # Errors
    /// 404 for an unknown rover.
    pub async fn rover(&self, name: &str) -> Result<RoverRecord, StoreError> {
        if let Some(r) = self.rovers.read().ok().and_then(|m| m.get(name).cloned()) {
            return Ok(r);
        }
        let r = self.store.rover(name).await?;
        if let Ok(mut m) = self.rovers.write() {
            m.insert(name.to_string(), r.clone());
        }
        Ok(r)
    }

    /// The current arm-model version of a rover.
    ///
    /// # Errors
    /// From the store.
    pub async fn current_arm(&self, rover_id: i64) -> Result<ArmModelRecord, StoreError> {
        if let Some(r) = self
            .current_arms
            .read()
            .ok()
            .and_then(|m| m.get(&rover_id).cloned())
        {
            return Ok(r);
        }
        let r = self.store.current_arm_model(rover_id).await?;
        self.set_current_arm(&r);
        Ok(r)
    }

    /// Record a new current arm-model version.
    pub fn set_current_arm(&self, rec: &ArmModelRecord) {
        if let Ok(mut m) = self.current_arms.write() {
            m.insert(rec.rover_id, rec.clone());
        }
    }

    /// The current version of a named stereo pair.
    ///
    /// # Errors
    /// From the store (`NotFound` for an unknown pair).
    pub async fn current_pair(
        &self,
        rover_id: i64,
        name: &str,
    ) -> Result<StereoPairRecord, StoreError> {
        let key = (rover_id, name.to_string());
        if let Some(r) = self
            .current_pairs
            .read()
            .ok()
            .and_then(|m| m.get(&key).cloned())
        {
            return Ok(r);
        }
        let r = self.store.current_stereo_pair(rover_id, name).await?;
        self.set_current_pair(&r);
        Ok(r)
    }

    /// Record a new current stereo-pair version.
    pub fn set_current_pair(&self, rec: &StereoPairRecord) {
        if let Ok(mut m) = self.current_pairs.write() {
            m.insert((rec.rover_id, rec.name.clone()), rec.clone());
        }
    }
}

/// The state as handlers receive it.
pub type SharedState = Arc<AppState>;

/// The OpenAPI document.
#[derive(OpenApi)]
#[openapi(
    info(title = "epec", description = "EPEC ground-operations planning for planetary rover arms: correction vectors from fiducial observations, corrected placements with a review workflow, and the geometry tools behind them. Units are in every field name; errors are RFC 9457 problem+json."),
    paths(
        health,
        rovers::list_rovers, rovers::get_rover, rovers::create_rover, rovers::add_arm_model, rovers::add_stereo_pair,
        observations::create_observation, observations::create_observation_batch, observations::get_observation, observations::list_corrections,
        placements::create_placement, placements::get_placement, placements::approve, placements::reject, placements::uplink, placements::verify,
        geometry::project, geometry::unproject, geometry::triangulate, geometry::fk, geometry::ik,
    ),
    components(schemas(ProblemDoc)),
    tags((name = "rovers"), (name = "observations"), (name = "placements"), (name = "geometry"), (name = "service"))
)]
pub struct ApiDoc;

/// An RFC 9457 problem (extra members carry what was measured).
#[derive(utoipa::ToSchema, serde::Serialize)]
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

/// The committed OpenAPI document as YAML.
pub fn openapi_yaml() -> String {
    ApiDoc::openapi()
        .to_yaml()
        .unwrap_or_else(|e| format!("# cannot render the OpenAPI document: {e}\n"))
}

/// Liveness and database check.
#[utoipa::path(get, path = "/healthz", tag = "service", responses((status = 200, body = dto::Health), (status = 503, body = ProblemDoc)))]
async fn health(
    axum::extract::State(state): axum::extract::State<SharedState>,
) -> Result<axum::Json<dto::Health>, ApiError> {
    if state.store.ping().await {
        Ok(axum::Json(dto::Health {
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

/// The router, for tests and for [`serve`].
pub fn app(state: SharedState) -> Router {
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
        .route("/observations/{id}", get(observations::get_observation))
        .route(
            "/rovers/{rover}/corrections",
            get(observations::list_corrections),
        )
        .route(
            "/rovers/{rover}/placements",
            post(placements::create_placement),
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
        .route("/geometry/ik", post(geometry::ik));
    Router::new()
        .route("/healthz", get(health))
        .route("/openapi.yaml", get(openapi_handler))
        .nest("/v1", v1)
        .merge(
            SwaggerUi::new("/docs")
                .url("/openapi.json", ApiDoc::openapi())
                // Swagger UI's default validator badge sends the document to an outside
                // host; a mission support area has none, and the document is ours.
                .config(utoipa_swagger_ui::Config::default().validator_url("none")),
        )
        .fallback(not_found)
        .method_not_allowed_fallback(method_not_allowed)
        .layer(DefaultBodyLimit::max(BODY_LIMIT_BYTES))
        .layer(TraceLayer::new_for_http())
        .with_state(state)
}

/// Seed the built-in rovers that are missing. Returns the names seeded.
///
/// # Errors
/// [`StoreError`] from the inserts.
pub async fn seed_builtins(store: &Store) -> Result<Vec<String>, StoreError> {
    let mut seeded = Vec::new();
    for b in crate::models::builtin_rovers() {
        match store.rover(b.id).await {
            Ok(_) => continue,
            Err(StoreError::NotFound(_)) => {}
            Err(e) => return Err(e),
        }
        let pairs: Vec<(&str, &str, &str, &str)> = b
            .pairs
            .iter()
            .map(|p| (p.name, p.left_text, p.right_text, b.notes))
            .collect();
        store
            .create_rover(b.id, b.name, b.notes, b.arm_text, &pairs)
            .await?;
        seeded.push(b.id.to_string());
    }
    Ok(seeded)
}

/// Service configuration.
#[derive(Debug, Clone)]
pub struct ServeConfig {
    /// SQLite file.
    pub db: PathBuf,
    /// Address to listen on.
    pub bind: SocketAddr,
}

/// Open the store, seed it, and build the state.
///
/// # Errors
/// [`StoreError`] when the database cannot be opened, migrated or seeded.
pub async fn open_state(db: &Path) -> Result<SharedState, StoreError> {
    let store = Store::open(db).await?;
    let seeded = seed_builtins(&store).await?;
    if !seeded.is_empty() {
        tracing::info!(rovers = ?seeded, "seeded built-in rovers");
    }
    let state = AppState::new(store);
    let started = std::time::Instant::now();
    let vectors = state.load_vectors().await?;
    let elapsed_ms = started.elapsed().as_secs_f64() * 1e3;
    tracing::info!(vectors, elapsed_ms, "correction vectors indexed");
    Ok(Arc::new(state))
}

/// Run the service until SIGINT or SIGTERM, then finish in-flight requests and close the
/// database.
///
/// # Errors
/// A message when the database or the listener cannot be set up.
pub async fn serve(config: ServeConfig) -> Result<(), String> {
    let state = open_state(&config.db)
        .await
        .map_err(|e| format!("cannot open {}: {e}", config.db.display()))?;
    let listener = tokio::net::TcpListener::bind(config.bind)
        .await
        .map_err(|e| format!("cannot listen on {}: {e}", config.bind))?;
    let addr = listener.local_addr().map_err(|e| e.to_string())?;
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
    axum::serve(listener, app(state))
        .with_graceful_shutdown(shutdown_signal())
        .await
        .map_err(|e| e.to_string())?;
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
