//! `Idempotency-Key` on POST: a retried request with the same key and body gets the first
//! answer again (status and body, with `Idempotent-Replayed: true`) instead of being
//! carried out twice; the same key with another body is a 409. Answers are stored durably
//! and kept at least 24 hours. Server faults (5xx) are not stored: the key is freed so
//! that a retry is carried out.

use axum::body::{Body, to_bytes};
use axum::extract::{Request, State};
use axum::http::{HeaderValue, Method, StatusCode, header};
use axum::response::{IntoResponse, Response};

use super::SharedState;
use super::error::ApiError;
use super::middleware::Rest;
use crate::problem::{Category, Problem};
use crate::service::auth::Principal;
use crate::store::Claim;

/// The request header.
pub const IDEMPOTENCY_KEY: &str = "idempotency-key";

/// The header on a replayed answer.
pub const REPLAYED: &str = "idempotent-replayed";

fn conflict(slug: &'static str, title: &'static str, detail: String) -> Response {
    ApiError::from(Problem::new(Category::Conflict, slug, title, detail)).into_response()
}

/// The middleware (`limit` is the body limit, bytes).
pub async fn layer<R: Rest>(
    State((state, limits)): State<(SharedState, crate::config::Limits)>,
    req: Request,
    next: R,
) -> Response {
    if req.method() != Method::POST {
        return next.run(req).await;
    }
    let limit = limits.body_limit_for(
        req.extensions()
            .get::<axum::extract::MatchedPath>()
            .map_or("", |m| m.as_str()),
    );
    let Some(key) = req.headers().get(IDEMPOTENCY_KEY).cloned() else {
        return next.run(req).await;
    };
    let key = match key.to_str() {
        Ok(k) if !k.is_empty() && k.len() <= 255 && k.bytes().all(|b| b.is_ascii_graphic()) => {
            k.to_string()
        }
        _ => {
            return ApiError::from(Problem::invalid(
                "Idempotency-Key must be 1-255 visible ASCII characters",
            ))
            .into_response();
        }
    };
    // Keys are the caller's own: two tokens that happen to pick one key never see each
    // other's answers. (Names hold no space, so the scoped key is unambiguous.)
    let shown = key.clone();
    let key = match req.extensions().get::<Principal>() {
        Some(p) => format!("{} {key}", p.name),
        None => key,
    };
    let method = req.method().to_string();
    let path = req.uri().path().to_string();
    let (parts, body) = req.into_parts();
    let bytes = match to_bytes(body, limit).await {
        Ok(b) => b,
        Err(_) => {
            return ApiError::from(Problem::new(
                Category::TooLarge,
                "body-too-large",
                "Request body too large",
                format!("the body is over the limit of {limit} bytes"),
            ))
            .into_response();
        }
    };
    match state.claim_idempotent(&key, &method, &path, &bytes).await {
        Err(p) => ApiError::from(p).into_response(),
        Ok(Claim::Mismatch) => conflict(
            "idempotency-key-reused",
            "Idempotency key reused",
            format!(
                "the Idempotency-Key {shown:?} was used for a different request; use a new key for a new request"
            ),
        ),
        Ok(Claim::InProgress) => {
            let mut r = conflict(
                "idempotency-key-in-progress",
                "Request in progress",
                format!(
                    "the request with Idempotency-Key {shown:?} has not finished; retry shortly"
                ),
            );
            r.headers_mut()
                .insert(header::RETRY_AFTER, HeaderValue::from_static("1"));
            r
        }
        Ok(Claim::Replay {
            status,
            content_type,
            body,
        }) => {
            let mut r = Response::new(Body::from(body));
            *r.status_mut() = StatusCode::from_u16(status).unwrap_or(StatusCode::OK);
            if let Some(ct) = content_type.and_then(|c| HeaderValue::from_str(&c).ok()) {
                r.headers_mut().insert(header::CONTENT_TYPE, ct);
            }
            r.headers_mut()
                .insert(REPLAYED, HeaderValue::from_static("true"));
            r
        }
        Ok(Claim::Fresh) => {
            let response = next
                .run(Request::from_parts(parts, Body::from(bytes)))
                .await;
            let (parts, body) = response.into_parts();
            let Ok(body) = to_bytes(body, usize::MAX).await else {
                let _ = state.release_idempotent(&key, &method, &path).await;
                return ApiError::internal(
                    &"the answer could not be read for the idempotency record",
                )
                .into_response();
            };
            let stored = if parts.status.is_server_error() {
                state.release_idempotent(&key, &method, &path).await
            } else {
                let ct = parts
                    .headers
                    .get(header::CONTENT_TYPE)
                    .and_then(|v| v.to_str().ok());
                state
                    .complete_idempotent(&key, &method, &path, parts.status.as_u16(), ct, &body)
                    .await
            };
            if let Err(p) = stored {
                // The request was carried out but its answer is not on record: say so
                // rather than answer as if a retry were safe.
                tracing::error!(key, detail = %p.detail, "idempotency record not stored");
            }
            Response::from_parts(parts, Body::from(body))
        }
    }
}
