//! The application layer: the use cases of the EPEC workflow, shared by every entry point
//! (the HTTP API, and the command-line tools that work on a database file).
//!
//! A use case takes validated inputs ([`input`]: built once, at the entry point, and unable
//! to hold a bad number), resolves the rover's models, calls `epec` and `geometry` for the
//! method and `store` for persistence, and returns domain results or a [`Problem`]. It
//! owns what the process keeps in memory: the rover and model-version caches, the parsed
//! models, the locality models, and the spatial index of the stored correction vectors.
//! The rule "every committed vector is in the index" is kept in one place
//! ([`Service::commit_vectors`]).
//!
//! Dependencies: `service` → `epec`, `geometry`, `models`, `store`, `problem`. Nothing
//! here knows HTTP (no axum, no status codes) or the command line; `api` and `cli` depend
//! on this module, never the other way round.

pub mod auth;
pub mod cache;
pub mod identify;
pub mod images;
pub mod input;
pub mod labels;
pub mod observations;
pub mod placements;
pub mod records;
pub mod reports;
pub mod rovers;
pub mod uplink;

use std::collections::HashMap;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, RwLock};

use nalgebra::Vector3;

use crate::epec::locality::{LocalityModel, fit_locality};
use crate::geometry::camera::CameraModel;
use crate::geometry::camera_file::parse_model_file;
use crate::geometry::kinematics::ArmModel;
use crate::geometry::spatial::SpatialIndex;
use crate::models::parse_arm_model;
use crate::problem::{Category, Problem};
use crate::store::{
    ArmModelRecord, AuditQueue, BackupReport, CorrectionQuery, CorrectionRecord, Durability,
    PlacementQueue, RoverRecord, StereoPairRecord, Store, StoreError,
};

/// Read a lock whose holder panicked as the data it protects. The caches and the index are
/// only ever added to, whole entries at a time, so what a panicking writer left is still
/// true; reading it as empty would hide committed vectors from every lookup.
fn read<T>(lock: &RwLock<T>) -> std::sync::RwLockReadGuard<'_, T> {
    lock.read().unwrap_or_else(|poisoned| {
        tracing::error!("a lock was poisoned by a panic; using its data");
        poisoned.into_inner()
    })
}

/// Write a lock, as [`read`] does.
fn write<T>(lock: &RwLock<T>) -> std::sync::RwLockWriteGuard<'_, T> {
    lock.write().unwrap_or_else(|poisoned| {
        tracing::error!("a lock was poisoned by a panic; using its data");
        poisoned.into_inner()
    })
}

/// Bytes as lowercase hex digits.
pub(crate) fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Verifications needed before the locality model predicts errors.
pub const MIN_LOCALITY_SAMPLES: usize = 3;

/// A fault of ours (a stored document that no longer parses, a serialization failure):
/// logged with its cause, masked in what callers show.
pub fn internal(cause: &dyn std::fmt::Display) -> Problem {
    tracing::error!(error = %cause, "internal error");
    Problem::new(
        Category::Internal,
        "internal",
        "Internal error",
        "the service failed; the cause is in its log",
    )
}

impl From<StoreError> for Problem {
    fn from(e: StoreError) -> Self {
        match e {
            StoreError::NotFound(what) => Problem::new(
                Category::NotFound,
                "not-found",
                "Not found",
                format!("{what} not found"),
            ),
            StoreError::Conflict(msg) => {
                Problem::new(Category::Conflict, "conflict", "Conflict", msg)
            }
            StoreError::Refused { slug, message } => {
                Problem::new(Category::Conflict, slug, "Conflict", message)
            }
            other => internal(&other),
        }
    }
}

/// A 422 naming a reference in the input that does not exist.
pub fn unknown(what: &str, name: &str) -> Problem {
    Problem::new(
        Category::InvalidInput,
        "unknown-reference",
        "Unknown reference",
        format!("no {what} {name:?}"),
    )
    .with("name", serde_json::json!(name))
}

/// Parsed models by row id. Model rows never change, so entries never go stale.
#[derive(Debug, Default)]
struct ModelCache {
    arms: RwLock<HashMap<i64, Arc<ArmModel>>>,
    pairs: RwLock<HashMap<i64, Arc<(CameraModel, CameraModel)>>>,
}

impl ModelCache {
    fn arm(&self, rec: &ArmModelRecord) -> Result<Arc<ArmModel>, Problem> {
        if let Some(a) = read(&self.arms).get(&rec.id).cloned() {
            return Ok(a);
        }
        let (_, model) = parse_arm_model(&rec.model_json)
            .map_err(|e| internal(&StoreError::Corrupt(format!("arm model {}: {e}", rec.id))))?;
        let model = Arc::new(model);
        write(&self.arms).insert(rec.id, model.clone());
        Ok(model)
    }

    fn pair(&self, rec: &StereoPairRecord) -> Result<Arc<(CameraModel, CameraModel)>, Problem> {
        if let Some(p) = read(&self.pairs).get(&rec.id).cloned() {
            return Ok(p);
        }
        let parse = |t: &str| {
            parse_model_file(t)
                .map(|f| f.model)
                .map_err(|e| internal(&StoreError::Corrupt(format!("stereo pair {}: {e}", rec.id))))
        };
        let pair = Arc::new((parse(&rec.left_model)?, parse(&rec.right_model)?));
        write(&self.pairs).insert(rec.id, pair.clone());
        Ok(pair)
    }
}

/// A rover with the arm-model version a use case works with, parsed.
#[derive(Debug, Clone)]
pub struct RoverModels {
    /// The rover.
    pub rover: Arc<RoverRecord>,
    /// The arm-model version.
    pub arm_rec: Arc<ArmModelRecord>,
    /// The parsed arm.
    pub arm: Arc<ArmModel>,
}

/// Default largest difference, per joint, between the joints a verification reports and
/// the uplinked plan's, radians. The IDD's joint servos settle to a few milliradians of
/// their command; 0.01 rad is several times that, and at the arm's ~0.8 m reach it is
/// about 8 mm at the tool, the size of the corrections themselves, so a larger difference
/// means the arm did not execute this plan and its images cannot verify it.
pub const DEFAULT_TRACKING_TOLERANCE_RAD: f64 = 0.01;

/// Settings of the use cases.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServiceSettings {
    /// See [`DEFAULT_TRACKING_TOLERANCE_RAD`].
    pub tracking_tolerance_rad: f64,
    /// When commits are acknowledged (default: synced to disk, `FULL`).
    pub durability: Durability,
    /// Default thresholds of the degradation report (a query may override each).
    pub report: crate::report::degradation::Settings,
    /// Probability that the outlier test flags a good vector.
    pub outlier_false_alarm_probability: f64,
}

impl Default for ServiceSettings {
    fn default() -> Self {
        ServiceSettings {
            tracking_tolerance_rad: DEFAULT_TRACKING_TOLERANCE_RAD,
            durability: Durability::Full,
            report: crate::report::degradation::Settings::default(),
            outlier_false_alarm_probability: crate::epec::outlier::DEFAULT_FALSE_ALARM_PROBABILITY,
        }
    }
}

impl ServiceSettings {
    /// Check the settings.
    ///
    /// # Errors
    /// Invalid input for a tracking tolerance that is not finite and in (0, π].
    pub fn validated(self) -> Result<ServiceSettings, Problem> {
        crate::report::degradation::check_settings(&self.report)
            .map_err(|e| Problem::invalid(format!("report defaults: {e}")))?;
        let p = self.outlier_false_alarm_probability;
        if !(1e-9..=0.1).contains(&p) {
            return Err(Problem::invalid(format!(
                "the outlier test's false-alarm probability must be in [1e-9, 0.1], got {p}"
            )));
        }
        let t = self.tracking_tolerance_rad;
        if t.is_finite() && t > 0.0 && t <= std::f64::consts::PI {
            Ok(self)
        } else {
            Err(Problem::invalid(format!(
                "the tracking tolerance must be in (0, pi] rad, got {t}"
            )))
        }
    }
}

/// The use cases over one database.
///
/// Rover records never change and model versions only change through this service, so
/// both are cached in-process (the cache is updated when a version is added). One service
/// process owns a database file; several processes on one file would each keep their own
/// cache and index.
#[derive(Debug)]
pub struct Service {
    /// The database (public for tests and tools that inspect it directly).
    pub store: Store,
    settings: ServiceSettings,
    placements: PlacementQueue,
    cache: ModelCache,
    rovers: RwLock<HashMap<String, Arc<RoverRecord>>>,
    current_arms: RwLock<HashMap<i64, Arc<ArmModelRecord>>>,
    current_pairs: RwLock<HashMap<(i64, String), StereoPairRecord>>,
    vectors: RwLock<HashMap<i64, SpatialIndex<CorrectionRecord>>>,
    locality: RwLock<HashMap<i64, Option<LocalityModel>>>,
    locality_generation: AtomicU64,
    tokens: RwLock<auth::TokenCache>,
    audit: AuditQueue,
    identifications_running: std::sync::Mutex<std::collections::HashSet<i64>>,
    integrity: std::sync::Mutex<Option<(std::time::Instant, uplink::IntegrityReport)>>,
}

/// How long `/readyz` keeps the integrity check's answer before it checks again.
pub const INTEGRITY_RECHECK: std::time::Duration = std::time::Duration::from_secs(60);

impl Service {
    /// The service over an opened store; starts the placement queue's task.
    ///
    /// # Panics
    /// Outside a Tokio runtime.
    pub fn new(store: Store) -> Service {
        Service::with_settings(store, ServiceSettings::default())
    }

    /// The service with explicit settings (checked by [`ServiceSettings::validated`]).
    ///
    /// # Panics
    /// Outside a Tokio runtime.
    pub fn with_settings(store: Store, settings: ServiceSettings) -> Service {
        // Expired idempotency keys go in the background, through the index on their
        // time, in small batches: never on a request's path.
        let pruner = store.clone();
        tokio::spawn(async move {
            const BATCH: i64 = 500;
            loop {
                loop {
                    match pruner.prune_idempotency(BATCH).await {
                        Ok(n) if n as i64 == BATCH => tokio::task::yield_now().await,
                        Ok(_) => break,
                        Err(e) => {
                            tracing::warn!(error = %e, "expired idempotency keys not pruned");
                            break;
                        }
                    }
                }
                tokio::time::sleep(std::time::Duration::from_secs(600)).await;
            }
        });
        store.start_checkpointer();
        Service {
            settings,
            placements: PlacementQueue::start(store.clone()),
            audit: AuditQueue::start(store.clone()),
            tokens: RwLock::default(),
            store,
            cache: ModelCache::default(),
            rovers: RwLock::default(),
            current_arms: RwLock::default(),
            current_pairs: RwLock::default(),
            vectors: RwLock::default(),
            locality: RwLock::default(),
            locality_generation: AtomicU64::new(0),
            identifications_running: std::sync::Mutex::default(),
            integrity: std::sync::Mutex::default(),
        }
    }

    /// Open (create and migrate) a database, seed the built-in rovers that are missing,
    /// and index its correction vectors.
    ///
    /// # Errors
    /// [`StoreError`] when the database cannot be opened, migrated, seeded or read.
    pub async fn open(db: &Path) -> Result<Service, StoreError> {
        Service::open_with(db, ServiceSettings::default()).await
    }

    /// [`Service::open`] with explicit settings.
    ///
    /// # Errors
    /// As [`Service::open`].
    pub async fn open_with(db: &Path, settings: ServiceSettings) -> Result<Service, StoreError> {
        let store = Store::open_with(db, settings.durability).await?;
        let seeded = seed_builtins(&store).await?;
        if !seeded.is_empty() {
            tracing::info!(rovers = ?seeded, "seeded built-in rovers");
        }
        let service = Service::with_settings(store, settings);
        let started = std::time::Instant::now();
        let vectors = service.load_vectors().await?;
        let elapsed_ms = started.elapsed().as_secs_f64() * 1e3;
        tracing::info!(vectors, elapsed_ms, "correction vectors indexed");
        Ok(service)
    }

    /// Whether the database answers.
    pub async fn healthy(&self) -> bool {
        self.store.ping().await
    }

    /// Claim an idempotency key for a request (its method, path and body). The caller
    /// scopes keys to the principal (two tokens' keys never meet).
    ///
    /// # Errors
    /// From the store.
    pub async fn claim_idempotent(
        &self,
        key: &str,
        method: &str,
        path: &str,
        body: &[u8],
    ) -> Result<crate::store::Claim, Problem> {
        use sha2::Digest;
        let digest = sha2::Sha256::digest(body);
        Ok(self
            .store
            .claim_idempotent(key, method, path, &hex(&digest))
            .await?)
    }

    /// Store the answer of a claimed request.
    ///
    /// # Errors
    /// From the store.
    pub async fn complete_idempotent(
        &self,
        key: &str,
        method: &str,
        path: &str,
        status: u16,
        content_type: Option<&str>,
        body: &[u8],
    ) -> Result<(), Problem> {
        Ok(self
            .store
            .complete_idempotent(key, method, path, status, content_type, body)
            .await?)
    }

    /// Free a claimed key whose request failed on our side, so a retry is carried out.
    ///
    /// # Errors
    /// From the store.
    pub async fn release_idempotent(
        &self,
        key: &str,
        method: &str,
        path: &str,
    ) -> Result<(), Problem> {
        Ok(self.store.release_idempotent(key, method, path).await?)
    }

    /// Correction vectors in the in-memory index (every committed vector).
    pub fn stored_vectors(&self) -> usize {
        read(&self.vectors).values().map(SpatialIndex::len).sum()
    }

    /// Readiness: the number of rovers, read with a real query, and the integrity check
    /// of the frozen uplink products ([`Service::check_integrity`]), run at most every
    /// [`INTEGRITY_RECHECK`] (its answer is kept in between).
    ///
    /// # Errors
    /// From the database; conflict `integrity-check-failed` naming the plans whose
    /// product does not match.
    pub async fn ready(&self) -> Result<(i64, usize), Problem> {
        let rovers = self.store.count_rovers().await?;
        let cached = self
            .integrity
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .as_ref()
            .filter(|(at, _)| at.elapsed() < INTEGRITY_RECHECK)
            .map(|(_, r)| r.clone());
        let report = match cached {
            Some(r) => r,
            None => {
                let r = self.check_integrity(false).await?;
                *self
                    .integrity
                    .lock()
                    .unwrap_or_else(std::sync::PoisonError::into_inner) =
                    Some((std::time::Instant::now(), r.clone()));
                r
            }
        };
        if let Some(first) = report.mismatches.first() {
            return Err(Problem::new(
                Category::Conflict,
                "integrity-check-failed",
                "Integrity check failed",
                format!(
                    "{} of {} frozen plans do not match what was approved (placement {}: {}); run epec check",
                    report.mismatches.len(),
                    report.checked,
                    first.placement_id,
                    first.detail
                ),
            ));
        }
        Ok((rovers, report.checked))
    }

    /// The rover's locality model from the verifications of its current arm-model and
    /// stereo-pair versions (`None` below [`MIN_LOCALITY_SAMPLES`]), fitted once, off the
    /// request threads (the bound refits once per verification left out), and kept until
    /// the next verification or version.
    async fn locality_model(&self, rover_id: i64) -> Result<Option<LocalityModel>, StoreError> {
        if let Some(m) = read(&self.locality).get(&rover_id).cloned() {
            return Ok(m);
        }
        let generation = self.locality_generation.load(Ordering::Acquire);
        let history = self.store.locality_history(rover_id, false).await?;
        let model = if history.len() >= MIN_LOCALITY_SAMPLES {
            tokio::task::spawn_blocking(move || fit_locality(&history).ok())
                .await
                .map_err(|e| {
                    StoreError::Corrupt(format!(
                        "the locality model of rover {rover_id} could not be fitted: {e}"
                    ))
                })?
        } else {
            None
        };
        // A verification committed while we read: do not cache what may predate it.
        if self.locality_generation.load(Ordering::Acquire) == generation {
            write(&self.locality).insert(rover_id, model.clone());
        }
        Ok(model)
    }

    /// Drop the cached locality model after a verification of the rover was stored.
    fn forget_locality(&self, rover_id: i64) {
        self.locality_generation.fetch_add(1, Ordering::AcqRel);
        write(&self.locality).remove(&rover_id);
    }

    /// Load every stored correction vector into the in-memory spatial index. The database
    /// (and its R*Tree) stays the record; the index serves the hot lookups without a
    /// database round trip each.
    async fn load_vectors(&self) -> Result<usize, StoreError> {
        let mut total = 0;
        for rover in self.store.list_rovers().await? {
            // A rover's vectors are gathered and then indexed at once: into an empty
            // index they are bulk-loaded.
            let mut all = Vec::new();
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
                all.extend(page);
                match next {
                    Some(n) => after_id = Some(n),
                    None => break,
                }
            }
            self.commit_vectors(all);
        }
        Ok(total)
    }

    /// Index vectors that are committed to the database (ids already present are
    /// ignored). Every path that commits a vector calls this with what its transaction
    /// returned, before anything else that could fail.
    fn commit_vectors(&self, records: impl IntoIterator<Item = CorrectionRecord>) {
        let mut m = write(&self.vectors);
        let mut records = records.into_iter().peekable();
        // Runs of one rover's vectors go in together (bulk-loaded into an empty index).
        while let Some(rover_id) = records.peek().map(|r| r.rover_id) {
            let run = std::iter::from_fn(|| records.next_if(|r| r.rover_id == rover_id));
            m.entry(rover_id)
                .or_default()
                .extend(run.map(|r| (r.id, Vector3::from(r.location_m), r)));
        }
    }

    /// The `k` accepted vectors of an arm-model version nearest `point` within
    /// `radius_m`, nearest first, equal distances to the latest sol then the latest id.
    fn nearest_vectors(
        &self,
        rover_id: i64,
        arm_model_id: i64,
        point: &[f64; 3],
        radius_m: f64,
        k: usize,
    ) -> Vec<(CorrectionRecord, f64)> {
        self.nearest_vectors_where(rover_id, arm_model_id, point, radius_m, k, |_| true)
    }

    /// As [`Service::nearest_vectors`], among the vectors that also pass `keep`.
    fn nearest_vectors_where(
        &self,
        rover_id: i64,
        arm_model_id: i64,
        point: &[f64; 3],
        radius_m: f64,
        k: usize,
        keep: impl Fn(&CorrectionRecord) -> bool,
    ) -> Vec<(CorrectionRecord, f64)> {
        let m = read(&self.vectors);
        let Some(index) = m.get(&rover_id) else {
            return Vec::new();
        };
        index
            .nearest(
                &Vector3::from(*point),
                radius_m,
                k,
                |c| c.accepted && c.arm_model_id == arm_model_id && keep(c),
                |a, b| b.sol.cmp(&a.sol).then(b.id.cmp(&a.id)),
            )
            .into_iter()
            .map(|(c, d)| (c.clone(), d))
            .collect()
    }

    /// The first `limit` vectors by id within `radius_m` of `point` passing `keep`.
    fn vectors_near_first(
        &self,
        rover_id: i64,
        point: &[f64; 3],
        radius_m: f64,
        limit: usize,
        keep: impl Fn(&CorrectionRecord) -> bool,
    ) -> Vec<CorrectionRecord> {
        let m = read(&self.vectors);
        let Some(index) = m.get(&rover_id) else {
            return Vec::new();
        };
        index
            .within_first(&Vector3::from(*point), radius_m, limit, |c| c.id, keep)
            .into_iter()
            .map(|(c, _)| c.clone())
            .collect()
    }

    /// A rover by name.
    ///
    /// # Errors
    /// Not found for an unknown rover.
    pub async fn rover(&self, name: &str) -> Result<Arc<RoverRecord>, Problem> {
        if let Some(r) = read(&self.rovers).get(name).cloned() {
            return Ok(r);
        }
        let r = Arc::new(self.store.rover(name).await?);
        write(&self.rovers).insert(name.to_string(), Arc::clone(&r));
        Ok(r)
    }

    /// The current arm-model version of a rover.
    async fn current_arm(&self, rover_id: i64) -> Result<Arc<ArmModelRecord>, StoreError> {
        if let Some(r) = read(&self.current_arms).get(&rover_id).cloned() {
            return Ok(r);
        }
        let r = self.store.current_arm_model(rover_id).await?;
        self.set_current_arm(&r);
        Ok(Arc::new(r))
    }

    /// Record a committed arm-model version as current unless a newer one is already
    /// (two commits may report back in either order; the newest version is current).
    fn set_current_arm(&self, rec: &ArmModelRecord) {
        let mut arms = write(&self.current_arms);
        match arms.get(&rec.rover_id) {
            Some(have) if have.version >= rec.version => {}
            _ => {
                arms.insert(rec.rover_id, Arc::new(rec.clone()));
                drop(arms);
                self.forget_locality(rec.rover_id);
            }
        }
    }

    /// The current version of a named stereo pair.
    async fn current_pair(
        &self,
        rover_id: i64,
        name: &str,
    ) -> Result<StereoPairRecord, StoreError> {
        let key = (rover_id, name.to_string());
        if let Some(r) = read(&self.current_pairs).get(&key).cloned() {
            return Ok(r);
        }
        let r = self.store.current_stereo_pair(rover_id, name).await?;
        self.set_current_pair(&r);
        Ok(r)
    }

    /// As [`Service::set_current_arm`], for a stereo pair.
    fn set_current_pair(&self, rec: &StereoPairRecord) {
        let mut pairs = write(&self.current_pairs);
        let key = (rec.rover_id, rec.name.clone());
        match pairs.get(&key) {
            Some(have) if have.version >= rec.version => {}
            _ => {
                pairs.insert(key, rec.clone());
                drop(pairs);
                self.forget_locality(rec.rover_id);
            }
        }
    }

    /// A rover with its current arm model, parsed.
    ///
    /// # Errors
    /// Not found for an unknown rover; internal when the stored model does not parse.
    pub async fn current_models(&self, rover_name: &str) -> Result<RoverModels, Problem> {
        let rover = self.rover(rover_name).await?;
        let arm_rec = self.current_arm(rover.id).await?;
        let arm = self.cache.arm(&arm_rec)?;
        Ok(RoverModels {
            rover,
            arm_rec,
            arm,
        })
    }

    /// A rover's current arm model and the current cameras of one of its stereo pairs,
    /// with their versions (what `epec simulate --db` studies).
    ///
    /// # Errors
    /// Not found for an unknown rover or pair; internal when a stored model does not parse.
    pub async fn current_arm_and_pair(
        &self,
        rover_name: &str,
        pair_name: &str,
    ) -> Result<
        (
            RoverModels,
            StereoPairRecord,
            Arc<(CameraModel, CameraModel)>,
        ),
        Problem,
    > {
        let models = self.current_models(rover_name).await?;
        let (rec, cams) = self.pair_models(models.rover.id, pair_name).await?;
        Ok((models, rec, cams))
    }

    /// The current version of a rover's named stereo pair, with its cameras.
    async fn pair_models(
        &self,
        rover_id: i64,
        name: &str,
    ) -> Result<(StereoPairRecord, Arc<(CameraModel, CameraModel)>), Problem> {
        let rec = match self.current_pair(rover_id, name).await {
            Ok(r) => r,
            Err(StoreError::NotFound(_)) => return Err(unknown("stereo pair", name)),
            Err(e) => return Err(e.into()),
        };
        let cams = self.cache.pair(&rec)?;
        Ok((rec, cams))
    }
}

/// Copy a database while a service may be writing to it, and check the copy.
///
/// # Errors
/// Invalid input when `db` is not a file; conflict when `out` exists; internal when the
/// copy fails its integrity check.
pub async fn backup(db: &Path, out: &Path) -> Result<BackupReport, Problem> {
    if !db.is_file() {
        return Err(Problem::invalid(format!("no database at {}", db.display())));
    }
    let report = crate::store::backup(db, out).await?;
    if report.integrity != "ok" {
        return Err(Problem::new(
            Category::Internal,
            "backup-corrupt",
            "The copy failed its integrity check",
            format!("{}: {}", out.display(), report.integrity),
        ));
    }
    Ok(report)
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
        let pairs: Vec<crate::store::NewPair<'_>> = b
            .pairs
            .iter()
            .map(|p| {
                (
                    p.name,
                    p.left_text,
                    p.right_text,
                    b.notes,
                    input::DEFAULT_PIXEL_SIGMA_PX,
                )
            })
            .collect();
        store
            .create_rover(
                b.id,
                b.name,
                b.notes,
                b.arm_text,
                &pairs,
                Some(&crate::store::AuditContext::system(
                    "rover.seed",
                    &format!("/v1/rovers/{}", b.id),
                )),
            )
            .await?;
        seeded.push(b.id.to_string());
    }
    Ok(seeded)
}
