//! One error type for every handler, written as RFC 9457 problem+json.
//!
//! Domain errors arrive as [`Problem`]s (one mapping, in `crate::problem`); store errors map
//! here. Internal errors are logged with their cause and masked on the wire.

use axum::extract::rejection::{PathRejection, QueryRejection};
use axum::extract::{FromRequest, FromRequestParts, Request};
use axum::http::request::Parts;
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::de::DeserializeOwned;
use serde_json::json;

use crate::problem::{Category, Problem};
use crate::store::StoreError;

/// An error response.
#[derive(Debug)]
pub struct ApiError {
    /// HTTP status.
    pub status: StatusCode,
    /// The problem.
    pub problem: Problem,
}

/// Status for a category.
pub fn status_for(category: Category) -> StatusCode {
    match category {
        Category::InvalidInput | Category::Impossible => StatusCode::UNPROCESSABLE_ENTITY,
        Category::NotFound => StatusCode::NOT_FOUND,
        Category::Conflict => StatusCode::CONFLICT,
        Category::TooLarge => StatusCode::PAYLOAD_TOO_LARGE,
        Category::Unauthenticated => StatusCode::UNAUTHORIZED,
        Category::Forbidden => StatusCode::FORBIDDEN,
        Category::RateLimited => StatusCode::TOO_MANY_REQUESTS,
        Category::Internal => StatusCode::INTERNAL_SERVER_ERROR,
    }
}

impl ApiError {
    /// An error with an explicit status.
    pub fn with_status(status: StatusCode, problem: Problem) -> Self {
        ApiError { status, problem }
    }

    /// 404 for a named thing.
    pub fn not_found(what: impl Into<String>) -> Self {
        Problem::new(Category::NotFound, "not-found", "Not found", what).into()
    }

    /// 500, logged and masked.
    pub fn internal(cause: &dyn std::fmt::Display) -> Self {
        crate::service::internal(cause).into()
    }

    /// Prefix the detail with where the problem was found (e.g. `observations[3]`).
    pub fn at(mut self, location: &str) -> Self {
        self.problem = self.problem.at(location);
        self
    }
}

impl From<Problem> for ApiError {
    fn from(problem: Problem) -> Self {
        ApiError {
            status: status_for(problem.category),
            problem,
        }
    }
}

impl From<StoreError> for ApiError {
    fn from(e: StoreError) -> Self {
        Problem::from(e).into()
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let mut body = self.problem.to_json();
        if let Some(obj) = body.as_object_mut() {
            obj.insert("status".into(), json!(self.status.as_u16()));
        }
        let mut r = (
            self.status,
            [(header::CONTENT_TYPE, "application/problem+json")],
            body.to_string(),
        )
            .into_response();
        r.extensions_mut().insert(ProblemSlug(self.problem.slug));
        r
    }
}

/// The problem slug of an error response, for the audit trail (a response extension,
/// never sent).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ProblemSlug(pub &'static str);

/// A JSON body whose every failure is a problem: 415 without a JSON content type, 413 over
/// the size limit, 400 for text that is not JSON, and 422 for JSON of the wrong shape
/// (missing or unknown fields, wrong array lengths, wrong types) or with a number beyond
/// the range of f64 (JSON has no NaN or infinity; `1e999` is the way to send one). The
/// body is parsed to a `serde_json::Value` first so that shape errors are never reported
/// as syntax errors, then deserialized with the path of the offending field.
#[derive(Debug, Clone, Copy, Default)]
pub struct ApiJson<T>(pub T);

impl<S, T> FromRequest<S> for ApiJson<T>
where
    T: DeserializeOwned,
    S: Send + Sync,
{
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        LazyJson::<T>::from_request(req, state)
            .await?
            .parse()
            .map(ApiJson)
    }
}

/// A JSON body read but not yet judged: a handler of a resource named in the path first
/// checks that the resource exists, then calls [`LazyJson::parse`], so that an unknown
/// resource is a 404 whatever the body holds. Only a body over the size limit (413) is
/// refused before the handler runs, because it cannot be read. [`LazyJson::parse`] fails
/// as [`ApiJson`] does.
#[derive(Debug)]
pub struct LazyJson<T> {
    body: Result<axum::body::Bytes, ApiError>,
    json_type: bool,
    _target: std::marker::PhantomData<fn() -> T>,
}

impl<S, T> FromRequest<S> for LazyJson<T>
where
    T: DeserializeOwned,
    S: Send + Sync,
{
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        let json_type = req
            .headers()
            .get(header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.split(';').next())
            .map(|m| {
                let m = m.trim().to_ascii_lowercase();
                m == "application/json" || (m.starts_with("application/") && m.ends_with("+json"))
            })
            .unwrap_or(false);
        let body = match axum::body::Bytes::from_request(req, state).await {
            Ok(b) => Ok(b),
            Err(r) if r.status() == StatusCode::PAYLOAD_TOO_LARGE => {
                return Err(ApiError::from(Problem::new(
                    Category::TooLarge,
                    "body-too-large",
                    "Request body too large",
                    r.body_text(),
                )));
            }
            Err(r) => Err(ApiError::with_status(
                r.status(),
                Problem::new(
                    Category::InvalidInput,
                    "bad-request",
                    "Bad request",
                    r.body_text(),
                ),
            )),
        };
        Ok(LazyJson {
            body,
            json_type,
            _target: std::marker::PhantomData,
        })
    }
}

impl<T: DeserializeOwned> LazyJson<T> {
    /// The body as a `T`.
    ///
    /// # Errors
    /// 415 without a JSON content type, 400 for text that is not JSON, 422 for JSON of the
    /// wrong shape or with a number beyond the range of f64.
    pub fn parse(self) -> Result<T, ApiError> {
        if !self.json_type {
            return Err(ApiError::with_status(
                StatusCode::UNSUPPORTED_MEDIA_TYPE,
                Problem::new(
                    Category::InvalidInput,
                    "unsupported-media-type",
                    "Expected application/json",
                    "send the body with Content-Type: application/json",
                ),
            ));
        }
        let bytes = self.body?;
        // A body that reads as a `T` directly is the `T` the two steps below make (they
        // parse with the same parser and accept whatever it accepts, duplicate keys
        // aside, where the value keeps the last); only a refused body pays for the
        // value, which tells malformed text (400) from the wrong shape (422) and names
        // the field. The value was about a twentieth of a new placement's server
        // instructions (callgrind under `benches/load.sh`).
        if let Ok(t) = serde_json::from_slice::<T>(&bytes) {
            return Ok(t);
        }
        let value: serde_json::Value = serde_json::from_slice(&bytes).map_err(|e| {
            let detail = e.to_string();
            if detail.contains("number out of range") {
                ApiError::from(Problem::new(
                    Category::InvalidInput,
                    "non-finite",
                    "Non-finite number",
                    format!("a number is beyond the range of f64 (non-finite): {detail}"),
                ))
            } else {
                ApiError::with_status(
                    StatusCode::BAD_REQUEST,
                    Problem::new(
                        Category::InvalidInput,
                        "malformed-json",
                        "Malformed JSON",
                        detail,
                    ),
                )
            }
        })?;
        serde_path_to_error::deserialize(value).map_err(|e| {
            let path = e.path().to_string();
            let detail = if path == "." {
                e.inner().to_string()
            } else {
                format!("{path}: {}", e.inner())
            };
            Problem::invalid(detail).with("field", json!(path)).into()
        })
    }
}

/// `axum::extract::Query` whose rejections are 422 problems.
#[derive(Debug, Clone, Copy, Default)]
pub struct ApiQuery<T>(pub T);

impl<S, T> FromRequestParts<S> for ApiQuery<T>
where
    T: DeserializeOwned,
    S: Send + Sync,
{
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, Self::Rejection> {
        axum::extract::Query::<T>::from_request_parts(parts, state)
            .await
            .map(|q| ApiQuery(q.0))
            .map_err(|r: QueryRejection| Problem::invalid(r.body_text()).into())
    }
}

/// `axum::extract::Path` whose rejections are problems (an id that is not a number names
/// nothing: 404).
#[derive(Debug, Clone, Copy, Default)]
pub struct ApiPath<T>(pub T);

impl<S, T> FromRequestParts<S> for ApiPath<T>
where
    T: DeserializeOwned + Send,
    S: Send + Sync,
{
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, Self::Rejection> {
        axum::extract::Path::<T>::from_request_parts(parts, state)
            .await
            .map(|p| ApiPath(p.0))
            .map_err(|r: PathRejection| ApiError::not_found(r.body_text()))
    }
}
