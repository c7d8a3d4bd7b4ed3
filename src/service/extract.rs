//! Request extractors whose rejections are problem documents (axum's own answer in plain text, with statuses
//! that differ from ours).
//!
//! * [`JsonBody`]: `Content-Type` must be JSON (else 415); the body must fit the limit (413); it must be JSON
//!   (400, `malformed-json`); it must match the document's shape (422 naming the field's JSON pointer — unknown
//!   fields, wrong types, missing fields, unknown `kind`).
//! * [`JobId`]: the `{id}` path segment must be a UUID (400, parameter `id`).
//! * [`ListParams`]: `GET /v1/jobs` query parameters (400 naming the parameter).

use axum::body::Bytes;
use axum::extract::{FromRequest, FromRequestParts, Request};
use axum::http::header;
use axum::http::request::Parts;
use serde::Serialize;
use serde::de::DeserializeOwned;
use uuid::Uuid;

use super::problem::ApiError;
use crate::documents::api::JobStatusKind;

/// A JSON request body parsed into `T`.
pub struct JsonBody<T>(pub T);

fn is_json(content_type: &str) -> bool {
    let essence = content_type.split(';').next().unwrap_or("").trim().to_ascii_lowercase();
    essence == "application/json" || (essence.starts_with("application/") && essence.ends_with("+json"))
}

impl<S: Send + Sync, T: DeserializeOwned + Serialize> FromRequest<S> for JsonBody<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, ApiError> {
        let ct = req.headers().get(header::CONTENT_TYPE).and_then(|v| v.to_str().ok()).unwrap_or("");
        if !is_json(ct) {
            return Err(ApiError::UnsupportedMediaType);
        }
        let limit = req.extensions().get::<BodyLimit>().map_or(usize::MAX, |l| l.0);
        let bytes = Bytes::from_request(req, state).await.map_err(|rejection| {
            if rejection.status() == axum::http::StatusCode::PAYLOAD_TOO_LARGE {
                ApiError::PayloadTooLarge { limit }
            } else {
                ApiError::MalformedJson(format!("reading the body failed: {}", rejection.body_text()))
            }
        })?;
        parse_json(&bytes).map(JsonBody)
    }
}

/// The configured body limit, put into request extensions by the server so rejections can name it.
#[derive(Debug, Clone, Copy)]
pub struct BodyLimit(pub usize);

/// Parse a JSON document, classifying errors as malformed JSON (400) or a wrong shape (422 with a pointer).
///
/// The body is read once as a `serde_json::Value` (the syntax check: broken JSON, trailing characters included, is
/// a 400 whatever its shape), which then also serves the pointer search and the array check below, and once into
/// `T` (through `serde_path_to_error`, for the failing field's path).
pub fn parse_json<T: DeserializeOwned + Serialize>(bytes: &[u8]) -> Result<T, ApiError> {
    let input: serde_json::Value = serde_json::from_slice(bytes).map_err(|e| ApiError::MalformedJson(e.to_string()))?;
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let value: T = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let mut pointer = pointer_of_path(e.path());
        let inner = e.into_inner();
        match inner.classify() {
            serde_json::error::Category::Data => {
                let reason = data_reason(&inner);
                if pointer.is_empty() {
                    // internally tagged enums (`kind`) buffer their content, so serde loses the path inside them
                    pointer = super::locate::locate(&input, &reason).unwrap_or_default();
                }
                ApiError::invalid_field(pointer, reason)
            }
            _ => ApiError::MalformedJson(inner.to_string()),
        }
    })?;
    de.end().map_err(|e| ApiError::MalformedJson(e.to_string()))?;
    // serde's derived `Deserialize` also accepts a JSON *array* for a struct (fields by position: `"model": []` is
    // a model block with every default), which the schema forbids. No serde attribute turns that off, so the parsed
    // document is serialized back and compared with the input: wherever the input has an array and the document an
    // object, the request is refused naming that pointer. (Found by schemathesis, ST201.)
    if let Ok(parsed) = serde_json::to_value(&value)
        && let Some(pointer) = array_for_object(&input, &parsed, String::new())
    {
        return Err(ApiError::invalid_field(pointer, "expected an object, got an array"));
    }
    Ok(value)
}

fn array_for_object(input: &serde_json::Value, parsed: &serde_json::Value, at: String) -> Option<String> {
    use serde_json::Value;
    match (input, parsed) {
        (Value::Array(_), Value::Object(_)) => Some(at),
        (Value::Array(a), Value::Array(b)) => {
            a.iter().zip(b).enumerate().find_map(|(i, (x, y))| array_for_object(x, y, format!("{at}/{i}")))
        }
        (Value::Object(a), Value::Object(b)) => a.iter().find_map(|(k, x)| {
            let key = k.replace('~', "~0").replace('/', "~1");
            b.get(k).and_then(|y| array_for_object(x, y, format!("{at}/{key}")))
        }),
        _ => None,
    }
}

/// serde's message without its " at line 1 column 42" suffix (the pointer says where).
fn data_reason(e: &serde_json::Error) -> String {
    let msg = e.to_string();
    match msg.rfind(" at line ") {
        Some(i) => msg[..i].to_owned(),
        None => msg,
    }
}

/// `serde_path_to_error`'s path (`bar.overhang_m`, `segments[1]`) as a JSON pointer (`/bar/overhang_m`).
fn pointer_of_path(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut p = String::new();
    for seg in path.iter() {
        match seg {
            Segment::Seq { index } => p.push_str(&format!("/{index}")),
            Segment::Map { key } | Segment::Enum { variant: key } => {
                p.push('/');
                p.push_str(&key.replace('~', "~0").replace('/', "~1"));
            }
            Segment::Unknown => {}
        }
    }
    p
}

/// The `{id}` of `/v1/jobs/{id}…`.
pub struct JobId(pub Uuid);

impl<S: Send + Sync> FromRequestParts<S> for JobId {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, ApiError> {
        let axum::extract::Path(raw) = axum::extract::Path::<String>::from_request_parts(parts, state)
            .await
            .map_err(|e| ApiError::bad_parameter("id", e.body_text()))?;
        Uuid::parse_str(&raw)
            .map(JobId)
            .map_err(|_| ApiError::bad_parameter("id", format!("not a job id (a UUID): {raw:?}")))
    }
}

/// Largest and default page size of `GET /v1/jobs`.
pub const MAX_PAGE: u32 = 100;
pub const DEFAULT_PAGE: u32 = 20;

/// Query parameters of `GET /v1/jobs`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ListParams {
    pub status: Option<JobStatusKind>,
    pub kind: Option<String>,
    pub limit: u32,
    pub cursor: Option<Uuid>,
}

impl<S: Send + Sync> FromRequestParts<S> for ListParams {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, _state: &S) -> Result<Self, ApiError> {
        parse_list_query(parts.uri.query().unwrap_or(""))
    }
}

/// Parse `status`, `kind`, `limit` and `cursor`; anything else, or a repeated parameter, is a 400.
/// The `key=value` pairs of a query string, in order; a malformed string or a key given twice is a 400 naming it.
pub fn unique_query_pairs(query: &str) -> Result<Vec<(String, String)>, ApiError> {
    let pairs: Vec<(String, String)> = serde_urlencoded::from_str(query)
        .map_err(|e| ApiError::bad_parameter("query", format!("not a valid query string: {e}")))?;
    for (i, (k, _)) in pairs.iter().enumerate() {
        if pairs[..i].iter().any(|(seen, _)| seen == k) {
            return Err(ApiError::bad_parameter(k.clone(), "given more than once"));
        }
    }
    Ok(pairs)
}

pub fn parse_list_query(query: &str) -> Result<ListParams, ApiError> {
    let mut out = ListParams { limit: DEFAULT_PAGE, ..ListParams::default() };
    for (k, v) in unique_query_pairs(query)? {
        match k.as_str() {
            "status" => {
                out.status = Some(JobStatusKind::parse(&v).ok_or_else(|| {
                    ApiError::bad_parameter(
                        "status",
                        format!("{v:?} is not one of queued, running, succeeded, failed, cancelled"),
                    )
                })?)
            }
            "kind" => {
                if v.is_empty() || v.len() > 64 || !v.bytes().all(|b| b.is_ascii_lowercase() || b == b'_') {
                    return Err(ApiError::bad_parameter("kind", format!("{v:?} is not a job kind")));
                }
                out.kind = Some(v);
            }
            "limit" => {
                out.limit = v.parse::<u32>().ok().filter(|n| (1..=MAX_PAGE).contains(n)).ok_or_else(|| {
                    ApiError::bad_parameter("limit", format!("must be an integer in 1…{MAX_PAGE}, got {v:?}"))
                })?
            }
            "cursor" => {
                out.cursor = Some(Uuid::parse_str(&v).map_err(|_| {
                    ApiError::bad_parameter("cursor", "not a cursor returned by this API (next_cursor)")
                })?)
            }
            other => return Err(ApiError::bad_parameter(other, "unknown parameter")),
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::documents::JobDocument;

    fn pointer(e: ApiError) -> (u16, Option<String>) {
        let p = e.to_problem();
        (p.status, p.errors.first().and_then(|e| e.pointer.clone().or(e.parameter.clone())))
    }

    #[test]
    fn json_errors_are_classified_and_located() {
        let bad = parse_json::<JobDocument>(b"{\"kind\": \"modal\",").unwrap_err();
        assert_eq!(pointer(bad), (400, None));
        let e = parse_json::<JobDocument>(br#"{"kind":"modal","modes":"two"}"#).unwrap_err();
        assert_eq!(pointer(e).0, 422);
        let e = parse_json::<JobDocument>(br#"{"kind":"nope"}"#).unwrap_err();
        assert_eq!(pointer(e).0, 422);
        let e = parse_json::<JobDocument>(b"{} x").unwrap_err();
        assert_eq!(pointer(e).0, 400);
        assert!(is_json("application/json; charset=utf-8") && is_json("application/merge-patch+json"));
        assert!(!is_json("text/plain") && !is_json(""));
    }

    #[test]
    fn list_parameters() {
        let p = parse_list_query("status=running&limit=5&kind=modal").unwrap();
        assert_eq!((p.status, p.limit, p.kind.as_deref()), (Some(JobStatusKind::Running), 5, Some("modal")));
        assert_eq!(parse_list_query("").unwrap().limit, DEFAULT_PAGE);
        for (q, param) in [
            ("limit=0", "limit"),
            ("limit=101", "limit"),
            ("limit=x", "limit"),
            ("status=done", "status"),
            ("cursor=abc", "cursor"),
            ("foo=1", "foo"),
            ("limit=1&limit=2", "limit"),
            ("kind=Modal%20X", "kind"),
        ] {
            assert_eq!(pointer(parse_list_query(q).unwrap_err()), (400, Some(param.into())), "{q}");
        }
    }
}
