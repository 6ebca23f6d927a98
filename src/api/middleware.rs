//! What wraps every request: a request id (taken from `X-Request-Id` when the caller sent
//! a usable one, made otherwise, and always returned), the concurrency limit, the request
//! timeout, one log line, and the request metrics (`crate::metrics`).

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use axum::extract::{MatchedPath, Request, State};
use axum::http::{HeaderValue, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use tokio::sync::Semaphore;
use tracing::Instrument;

use super::error::ApiError;
use crate::config::Limits;
use crate::problem::{Category, Problem};

/// What follows a request layer: the router (axum's [`Next`]), or the next layer run
/// inside the same `from_fn`. `epec serve` runs its three layers as one `from_fn`
/// (`run_layers` in `api/mod.rs`): each `from_fn` boxes the service after it and its
/// future for every request, and doing so three times instead of once cost 8,300
/// instructions per `/healthz` in allocation and copying (callgrind; benches/README.md).
pub trait Rest: Send + 'static {
    /// Run the rest of the stack on `req`.
    fn run(self, req: Request) -> impl std::future::Future<Output = Response> + Send;
}

impl Rest for Next {
    fn run(self, req: Request) -> impl std::future::Future<Output = Response> + Send {
        Next::run(self, req)
    }
}

/// The request-id header.
pub const REQUEST_ID: &str = "x-request-id";

/// The id of the request being handled (a request extension).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RequestId(pub String);

/// What the middleware shares.
#[derive(Debug)]
pub struct Shared {
    pub(super) limits: Limits,
    pub(super) slots: Semaphore,
    prefix: String,
    counter: AtomicU64,
}

impl Shared {
    /// Middleware state for `limits`.
    pub fn new(limits: Limits) -> Shared {
        // A per-process prefix keeps ids unique across restarts of the service.
        let prefix = format!("{:08x}", rand::random::<u32>());
        Shared {
            slots: Semaphore::new(limits.concurrency.max(1)),
            limits,
            prefix,
            counter: AtomicU64::new(0),
        }
    }

    fn next_id(&self) -> String {
        let n = self.counter.fetch_add(1, Ordering::Relaxed) + 1;
        format!("{}-{n}", self.prefix)
    }
}

/// A caller's request id is kept when it is 1–64 visible ASCII characters.
fn usable(id: &str) -> bool {
    !id.is_empty() && id.len() <= 64 && id.bytes().all(|b| b.is_ascii_graphic())
}

fn timed_out(limit: Duration) -> Response {
    ApiError::with_status(
        StatusCode::SERVICE_UNAVAILABLE,
        Problem::new(
            Category::Internal,
            "request-timeout",
            "Request timed out",
            format!(
                "the request took longer than the service's limit of {} s; a write may still have been carried out, so check (GET) before repeating it",
                limit.as_secs_f64()
            ),
        ),
    )
    .into_response()
}

/// The middleware.
pub async fn around<R: Rest>(State(shared): State<Arc<Shared>>, req: Request, next: R) -> Response {
    let started = Instant::now();
    let id = req
        .headers()
        .get(REQUEST_ID)
        .and_then(|v| v.to_str().ok())
        .filter(|v| usable(v))
        .map(str::to_string)
        .unwrap_or_else(|| shared.next_id());
    let method = req.method().clone();
    // The matched route is shared (`Arc<str>` inside): no copy per request. The path is
    // copied only when the log line that prints it is on.
    let matched = req.extensions().get::<MatchedPath>().cloned();
    let route = matched.as_ref().map_or("unmatched", MatchedPath::as_str);
    let path = tracing::enabled!(tracing::Level::INFO).then(|| req.uri().path().to_string());
    let mut req = req;
    req.extensions_mut().insert(RequestId(id.clone()));
    let span = tracing::info_span!("request", request_id = %id, %method, %route);
    let limit = shared.limits.request_timeout;
    let work = async {
        let _slot = shared.slots.acquire().await;
        next.run(req).await
    };
    let mut response = match tokio::time::timeout(limit, work.instrument(span.clone())).await {
        Ok(r) => r,
        Err(_) => timed_out(limit),
    };
    let status = response.status();
    let seconds = started.elapsed().as_secs_f64();
    // The method label takes only the methods the router serves: any other word a
    // client sends would be a new time series each.
    let method_label: &'static str = match method.as_str() {
        "GET" => "GET",
        "HEAD" => "HEAD",
        "POST" => "POST",
        "OPTIONS" => "OPTIONS",
        _ => "other",
    };
    crate::metrics::global().record_request(route, method_label, status.as_u16(), seconds);
    if let Some(path) = path {
        span.in_scope(|| {
            tracing::info!(
                status = status.as_u16(),
                path = %path,
                // To the microsecond: the clock's digits beyond it are noise.
                latency_ms = (seconds * 1e6).round() / 1e3,
                "request"
            );
        });
    }
    if let Ok(v) = HeaderValue::from_str(&id) {
        response.headers_mut().insert(REQUEST_ID, v);
    }
    response
}

#[cfg(test)]
mod tests {
    use super::usable;

    #[test]
    fn request_ids_from_callers_are_kept_only_when_printable_and_short() {
        assert!(usable("ops-script-42"));
        assert!(!usable(""));
        assert!(!usable("has space"));
        assert!(!usable(&"x".repeat(65)));
    }
}
