//! The one error type of the HTTP edge, mapped once to RFC 9457 `application/problem+json` responses.
//!
//! Handlers return `Result<_, ApiError>`. Every variant knows its status code and problem `type`; internal
//! failures are logged here with their cause and answered with a generic 500, never with the cause itself.
//! The request path (`instance`) and `x-request-id` are not known where an error is built, so
//! [`ApiError::into_response`] leaves the rendered [`ProblemDoc`] in the response's extensions and the
//! [`add_request_context`] middleware fills them in before the body is written.

use std::time::Duration;

use axum::extract::Request;
use axum::http::{HeaderValue, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use super::store::StoreError;
use crate::documents::DtoError;
use crate::documents::problem::{FieldErrorDoc, ProblemDoc};

/// The media type of every error body.
pub const PROBLEM_JSON: &str = "application/problem+json";

/// Everything that can go wrong in a request, by what the client should do about it.
#[derive(Debug, thiserror::Error)]
pub enum ApiError {
    /// The body is not JSON at all (syntax error, truncated, number out of range).
    #[error("malformed JSON: {0}")]
    MalformedJson(String),
    /// A query or path parameter is not acceptable.
    #[error("{parameter}: {reason}")]
    BadParameter { parameter: String, reason: String },
    /// The body is not `application/json`.
    #[error("unsupported media type")]
    UnsupportedMediaType,
    /// The body exceeds the configured limit.
    #[error("body larger than {limit} bytes")]
    PayloadTooLarge { limit: usize },
    /// The document is JSON but not a valid job (shape or physics); each entry names a field.
    #[error("invalid input: {detail}")]
    Invalid { detail: String, errors: Vec<FieldErrorDoc> },
    /// The job is valid but larger than this server's compute budget.
    #[error("too large: {reason}")]
    TooLarge { pointer: String, reason: String },
    /// A solver could not compute this (valid) input, or produced non-finite values.
    #[error("computation failed: {0}")]
    ComputeFailed(String),
    #[error("missing or invalid API key")]
    Unauthorized,
    #[error("not found: {0}")]
    NotFound(String),
    #[error("method not allowed")]
    MethodNotAllowed,
    #[error("conflict: {0}")]
    Conflict(String),
    /// The queue is at its maximum depth.
    #[error("queue full")]
    QueueFull { retry_after: Duration },
    /// Too many synchronous computations in flight, or the database is unreachable.
    #[error("unavailable: {detail}")]
    Unavailable { detail: String, retry_after: Duration },
    /// A synchronous computation exceeded its time limit.
    #[error("timed out after {0:?}")]
    Timeout(Duration),
    /// A bug or an infrastructure failure: the cause is logged, not returned.
    #[error("internal error: {0}")]
    Internal(String),
}

impl ApiError {
    /// A 422 for one field.
    pub fn invalid_field(pointer: impl Into<String>, reason: impl Into<String>) -> Self {
        let (pointer, reason) = (pointer.into(), reason.into());
        ApiError::Invalid {
            detail: format!("the job document is not valid: {pointer}: {reason}"),
            errors: vec![FieldErrorDoc::at_pointer(pointer, reason)],
        }
    }

    pub fn bad_parameter(parameter: impl Into<String>, reason: impl Into<String>) -> Self {
        ApiError::BadParameter { parameter: parameter.into(), reason: reason.into() }
    }

    fn status(&self) -> StatusCode {
        match self {
            ApiError::MalformedJson(_) | ApiError::BadParameter { .. } => StatusCode::BAD_REQUEST,
            ApiError::UnsupportedMediaType => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            ApiError::PayloadTooLarge { .. } => StatusCode::PAYLOAD_TOO_LARGE,
            ApiError::Invalid { .. } | ApiError::TooLarge { .. } | ApiError::ComputeFailed(_) => {
                StatusCode::UNPROCESSABLE_ENTITY
            }
            ApiError::Unauthorized => StatusCode::UNAUTHORIZED,
            ApiError::NotFound(_) => StatusCode::NOT_FOUND,
            ApiError::MethodNotAllowed => StatusCode::METHOD_NOT_ALLOWED,
            ApiError::Conflict(_) => StatusCode::CONFLICT,
            ApiError::QueueFull { .. } => StatusCode::TOO_MANY_REQUESTS,
            ApiError::Unavailable { .. } => StatusCode::SERVICE_UNAVAILABLE,
            ApiError::Timeout(_) => StatusCode::GATEWAY_TIMEOUT,
            ApiError::Internal(_) => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }

    /// (type slug, title); the README lists every slug.
    fn kind(&self) -> (&'static str, &'static str) {
        match self {
            ApiError::MalformedJson(_) => ("malformed-json", "Malformed JSON"),
            ApiError::BadParameter { .. } => ("bad-parameter", "Bad parameter"),
            ApiError::UnsupportedMediaType => ("unsupported-media-type", "Unsupported media type"),
            ApiError::PayloadTooLarge { .. } => ("payload-too-large", "Payload too large"),
            ApiError::Invalid { .. } => ("invalid-input", "Invalid input"),
            ApiError::TooLarge { .. } => ("job-too-large", "Job exceeds the compute budget"),
            ApiError::ComputeFailed(_) => ("computation-failed", "Computation failed"),
            ApiError::Unauthorized => ("unauthorized", "Unauthorized"),
            ApiError::NotFound(_) => ("not-found", "Not found"),
            ApiError::MethodNotAllowed => ("method-not-allowed", "Method not allowed"),
            ApiError::Conflict(_) => ("conflict", "Conflict"),
            ApiError::QueueFull { .. } => ("queue-full", "Queue full"),
            ApiError::Unavailable { .. } => ("unavailable", "Service unavailable"),
            ApiError::Timeout(_) => ("timeout", "Computation timed out"),
            ApiError::Internal(_) => ("internal", "Internal server error"),
        }
    }

    fn detail_and_errors(&self) -> (String, Vec<FieldErrorDoc>) {
        match self {
            ApiError::MalformedJson(e) => (format!("the body is not valid JSON: {e}"), vec![]),
            ApiError::BadParameter { parameter, reason } => (
                format!("parameter `{parameter}`: {reason}"),
                vec![FieldErrorDoc::at_parameter(parameter.clone(), reason.clone())],
            ),
            ApiError::UnsupportedMediaType => {
                ("send the document with `Content-Type: application/json`".into(), vec![])
            }
            ApiError::PayloadTooLarge { limit } => (format!("the body exceeds the limit of {limit} bytes"), vec![]),
            ApiError::Invalid { detail, errors } => (detail.clone(), errors.clone()),
            ApiError::TooLarge { pointer, reason } => (
                format!("the job exceeds this server's compute budget: {reason}"),
                vec![FieldErrorDoc::at_pointer(pointer.clone(), reason.clone())],
            ),
            ApiError::ComputeFailed(d) => (d.clone(), vec![]),
            ApiError::Unauthorized => {
                ("this endpoint needs `Authorization: Bearer <API key>` with a configured key".into(), vec![])
            }
            ApiError::NotFound(what) => (format!("{what} does not exist"), vec![]),
            ApiError::MethodNotAllowed => ("the resource does not support this method (see `Allow`)".into(), vec![]),
            ApiError::Conflict(d) => (d.clone(), vec![]),
            ApiError::QueueFull { retry_after } => {
                (format!("the job queue is at its maximum depth; retry after {} s", retry_after.as_secs()), vec![])
            }
            ApiError::Unavailable { detail, .. } => (detail.clone(), vec![]),
            ApiError::Timeout(d) => (
                format!(
                    "the computation did not finish within {} s; submit it to POST /v1/jobs instead",
                    d.as_secs_f64()
                ),
                vec![],
            ),
            ApiError::Internal(_) => ("an internal error occurred; it has been logged".into(), vec![]),
        }
    }

    /// The problem document of this error (without request context).
    pub fn to_problem(&self) -> ProblemDoc {
        let (slug, title) = self.kind();
        let (detail, errors) = self.detail_and_errors();
        ProblemDoc {
            type_uri: format!("/problems/{slug}"),
            title: title.into(),
            status: self.status().as_u16(),
            detail,
            instance: None,
            errors,
            request_id: None,
        }
    }
}

impl From<DtoError> for ApiError {
    fn from(e: DtoError) -> Self {
        ApiError::invalid_field(e.pointer, e.reason)
    }
}

impl From<StoreError> for ApiError {
    fn from(e: StoreError) -> Self {
        match e {
            StoreError::Unavailable(detail) => {
                tracing::warn!(error = %detail, "database unavailable");
                ApiError::Unavailable {
                    detail: "the database is unavailable; retry shortly".into(),
                    retry_after: Duration::from_secs(2),
                }
            }
            other => ApiError::Internal(other.to_string()),
        }
    }
}

/// Marker left in a response's extensions by [`ApiError::into_response`].
#[derive(Clone)]
struct Problem(ProblemDoc);

/// Render a problem document as a response.
pub fn problem_response(status: StatusCode, doc: &ProblemDoc) -> Response {
    let body = serde_json::to_vec(doc).unwrap_or_else(|_| b"{}".to_vec());
    let mut resp = (status, body).into_response();
    resp.headers_mut().insert(header::CONTENT_TYPE, HeaderValue::from_static(PROBLEM_JSON));
    resp
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let status = self.status();
        if let ApiError::Internal(cause) = &self {
            tracing::error!(%cause, "internal error");
        }
        let doc = self.to_problem();
        let mut resp = problem_response(status, &doc);
        let retry = match &self {
            ApiError::QueueFull { retry_after } | ApiError::Unavailable { retry_after, .. } => Some(*retry_after),
            _ => None,
        };
        if let Some(r) = retry {
            resp.headers_mut().insert(header::RETRY_AFTER, HeaderValue::from(r.as_secs().max(1)));
        }
        if matches!(self, ApiError::Unauthorized) {
            resp.headers_mut().insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
        }
        resp.extensions_mut().insert(Problem(doc));
        resp
    }
}

/// Middleware: complete every problem response with `instance` (the request path) and `request_id`.
pub async fn add_request_context(req: Request, next: Next) -> Response {
    let path = req.uri().path().to_owned();
    let request_id = req.headers().get("x-request-id").and_then(|v| v.to_str().ok()).map(str::to_owned);
    let resp = next.run(req).await;
    let Some(Problem(mut doc)) = resp.extensions().get::<Problem>().cloned() else {
        return resp;
    };
    doc.instance = Some(path);
    doc.request_id = request_id;
    let (mut parts, _) = resp.into_parts();
    parts.extensions.remove::<Problem>();
    let body = serde_json::to_vec(&doc).unwrap_or_else(|_| b"{}".to_vec());
    parts.headers.remove(header::CONTENT_LENGTH);
    Response::from_parts(parts, axum::body::Body::from(body))
}

/// Fallback for unknown paths.
pub async fn not_found(req: Request) -> ApiError {
    ApiError::NotFound(format!("`{}`", req.uri().path()))
}

/// Fallback for known paths with a method they do not support (axum adds `Allow`).
pub async fn method_not_allowed() -> ApiError {
    ApiError::MethodNotAllowed
}

/// Body of a 500 for a handler that panicked (tower-http `CatchPanic`); the panic is logged, not returned.
pub fn panic_response(panic: Box<dyn std::any::Any + Send + 'static>) -> Response {
    let msg = panic
        .downcast_ref::<String>()
        .map(String::as_str)
        .or_else(|| panic.downcast_ref::<&str>().copied())
        .unwrap_or("(non-string panic)");
    ApiError::Internal(format!("handler panicked: {msg}")).into_response()
}
