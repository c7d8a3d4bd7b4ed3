//! RFC 9457 problem documents (`application/problem+json`): the one error shape of every HTTP response.
//!
//! `type` is a relative URI (`/problems/<slug>`) naming the kind of problem; each slug is listed in the README.
//! `errors` is our extension: one entry per offending input, naming a JSON pointer into the request body
//! (`pointer`) or a query/path parameter (`parameter`), with the reason.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// One offending input of a request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FieldErrorDoc {
    /// JSON pointer (RFC 6901) into the request body, e.g. `/bar/overhang_m`; `""` is the whole document.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pointer: Option<String>,
    /// Name of the query or path parameter, e.g. `limit`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parameter: Option<String>,
    /// Why it was rejected.
    pub reason: String,
}

impl FieldErrorDoc {
    pub fn at_pointer(pointer: impl Into<String>, reason: impl Into<String>) -> Self {
        FieldErrorDoc { pointer: Some(pointer.into()), parameter: None, reason: reason.into() }
    }
    pub fn at_parameter(parameter: impl Into<String>, reason: impl Into<String>) -> Self {
        FieldErrorDoc { pointer: None, parameter: Some(parameter.into()), reason: reason.into() }
    }
}

/// A problem document (RFC 9457) with the `errors` and `request_id` extensions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(example = json!({"type": "/problems/invalid-input", "title": "Invalid input", "status": 422,
    "detail": "the job document is not valid: /clamp/winkler_modulus_n_m2: must be > 0, got 0",
    "instance": "/v1/jobs", "errors": [{"pointer": "/clamp/winkler_modulus_n_m2", "reason": "must be > 0, got 0"}],
    "request_id": "0b6e4d0e-3c1a-4f7e-9d59-5b1b1c7d2f10"}))]
pub struct ProblemDoc {
    /// URI reference naming the problem kind (`/problems/<slug>`).
    #[serde(rename = "type")]
    pub type_uri: String,
    /// Short, human-readable summary of the problem kind.
    pub title: String,
    /// The HTTP status code.
    pub status: u16,
    /// Explanation specific to this occurrence.
    pub detail: String,
    /// The request path that caused it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub instance: Option<String>,
    /// The offending inputs (empty when the problem is not about one field).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub errors: Vec<FieldErrorDoc>,
    /// The request's `x-request-id`, for support.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub request_id: Option<String>,
}
