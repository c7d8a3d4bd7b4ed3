//! `/v1/uploads`: recording files for `recording_analysis` (and `reconcile`) jobs.
//!
//! A file is uploaded once as `multipart/form-data` (one part named `file`, optionally a part `sha256` with the
//! client's checksum, which must match) and stored in the store under the hex SHA-256 of its bytes. Jobs reference
//! it as `"file": "upload:<sha256>"`; the reference names exactly those bytes, so a job's canonical document (its
//! de-duplication key) also fixes its input data. Uploading the same bytes again stores nothing new.
//!
//! The JSON body limit does not apply here; the upload limit (`--upload-limit`) does, counted while streaming.

use axum::extract::multipart::MultipartRejection;
use axum::extract::rejection::PathRejection;
use axum::extract::{Multipart, Path, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use chrono::{TimeZone, Utc};

use crate::documents::api::{UploadDoc, UploadForm};
use crate::service::canonical::sha256_hex_bytes;
use crate::service::problem::ApiError;
use crate::service::responses::problems;
use crate::service::state::AppState;
use crate::service::store::UploadMeta;
use crate::service::uploaded::{UPLOAD_PREFIX, is_sha256_hex};

problems!(UploadProblems: 400, 401, 413, 415, 422, 500, 503);
problems!(UploadGetProblems: 400, 401, 404, 500, 503);

fn upload_doc(meta: &UploadMeta, deduplicated: bool) -> UploadDoc {
    UploadDoc {
        id: meta.id.clone(),
        reference: format!("{UPLOAD_PREFIX}{}", meta.id),
        filename: meta.filename.clone(),
        size_bytes: u64::try_from(meta.size_bytes).unwrap_or(0),
        created_at: Utc.timestamp_millis_opt(meta.created_at).single().unwrap_or_default(),
        deduplicated,
    }
}

/// Upload a recording file.
///
/// `multipart/form-data` with one part `file` (with a file name) and optionally a part `sha256` (hex) that must
/// equal the SHA-256 of the file. **201** with the upload's id and the `ref` to put in a job's `file`; **200** when
/// the same bytes were uploaded before (`deduplicated: true`). **413** beyond the upload limit; **422** for an empty
/// file, a missing `file` part or a checksum mismatch.
#[utoipa::path(post, path = "/v1/uploads", tag = "uploads", operation_id = "upload_file",
    request_body(content = UploadForm, content_type = "multipart/form-data", description = "The file"),
    responses(
        (status = 201, description = "Stored", body = UploadDoc,
            headers(("Location" = String, description = "`/v1/uploads/{id}`"))),
        (status = 200, description = "These bytes were stored before (`deduplicated: true`)", body = UploadDoc,
            headers(("Location" = String, description = "`/v1/uploads/{id}`"))),
        UploadProblems
    ),
    security(("bearer" = [])))]
pub async fn upload(
    State(s): State<AppState>,
    multipart: Result<Multipart, MultipartRejection>,
) -> Result<Response, ApiError> {
    let mut multipart = multipart.map_err(|_| ApiError::UnsupportedMediaType)?;
    let limit = s.limits.upload_limit;
    let bad = |pointer: &str, reason: String| ApiError::invalid_field(pointer, reason);
    let mut file: Option<(String, Vec<u8>)> = None;
    let mut claimed: Option<String> = None;
    loop {
        let field = match multipart.next_field().await {
            Ok(Some(f)) => f,
            Ok(None) => break,
            Err(e) if e.status() == StatusCode::PAYLOAD_TOO_LARGE => {
                return Err(ApiError::PayloadTooLarge { limit });
            }
            Err(e) => return Err(ApiError::MalformedJson(format!("malformed multipart body: {e}"))),
        };
        match field.name().unwrap_or("") {
            "file" => {
                if file.is_some() {
                    return Err(bad("/file", "give exactly one part named `file`".into()));
                }
                let name = field.file_name().unwrap_or("upload").to_owned();
                let bytes = read_part(field, limit).await?;
                file = Some((name, bytes));
            }
            "sha256" => {
                let text = String::from_utf8_lossy(&read_part(field, 256).await?).into_owned();
                claimed = Some(text.trim().to_ascii_lowercase());
            }
            other => {
                return Err(bad(
                    &format!("/{other}"),
                    "unknown part; the form has `file` and optionally `sha256`".into(),
                ));
            }
        }
    }
    let Some((filename, bytes)) = file else {
        return Err(bad("/file", "missing: send the recording as the multipart part `file`".into()));
    };
    if bytes.is_empty() {
        return Err(bad("/file", format!("'{filename}' is empty (0 bytes)")));
    }
    // hashing up to the upload limit is CPU work: off the async threads
    let (id, bytes) = tokio::task::spawn_blocking(move || (sha256_hex_bytes(&bytes), bytes))
        .await
        .map_err(|e| ApiError::Internal(format!("upload hashing task: {e}")))?;
    if let Some(c) = claimed {
        if !is_sha256_hex(&c) {
            return Err(bad("/sha256", format!("must be 64 hex digits, got {c:?}")));
        }
        if c != id {
            return Err(bad(
                "/sha256",
                format!("checksum mismatch: the received bytes hash to {id}, the client said {c} (corrupted upload?)"),
            ));
        }
    }
    let meta = UploadMeta { id: id.clone(), filename, size_bytes: bytes.len() as i64, created_at: 0 };
    let (stored, created) = s.store.put_upload(&meta, &bytes).await?;
    metrics::counter!("boresim_uploads_total", "deduplicated" => if created { "false" } else { "true" }).increment(1);
    let status = if created { StatusCode::CREATED } else { StatusCode::OK };
    let mut resp = (status, axum::Json(upload_doc(&stored, !created))).into_response();
    if let Ok(v) = HeaderValue::from_str(&format!("/v1/uploads/{id}")) {
        resp.headers_mut().insert(header::LOCATION, v);
    }
    Ok(resp)
}

/// An upload's metadata.
#[utoipa::path(get, path = "/v1/uploads/{id}", tag = "uploads", operation_id = "get_upload",
    params(("id" = String, Path, description = "Hex SHA-256 of the file", pattern = "^[0-9a-f]{64}$")),
    responses((status = 200, description = "The upload", body = UploadDoc), UploadGetProblems),
    security((), ("bearer" = [])))]
pub async fn get_upload(
    State(s): State<AppState>,
    path: Result<Path<String>, PathRejection>,
) -> Result<axum::Json<UploadDoc>, ApiError> {
    let Path(id) = path.map_err(|e| ApiError::bad_parameter("id", e.body_text()))?;
    if !is_sha256_hex(&id) {
        return Err(ApiError::bad_parameter("id", format!("must be 64 lower-case hex digits, got {id:?}")));
    }
    let (meta, _) = s.store.upload(&id).await?.ok_or_else(|| ApiError::NotFound(format!("upload {id}")))?;
    Ok(axum::Json(upload_doc(&meta, true)))
}

/// A part's bytes, refusing more than `limit` (counted while streaming: the JSON body limit is off on this route).
async fn read_part(mut field: axum::extract::multipart::Field<'_>, limit: usize) -> Result<Vec<u8>, ApiError> {
    let mut bytes = Vec::new();
    loop {
        match field.chunk().await {
            Ok(Some(chunk)) => {
                if bytes.len() + chunk.len() > limit {
                    return Err(ApiError::PayloadTooLarge { limit });
                }
                bytes.extend_from_slice(&chunk);
            }
            Ok(None) => return Ok(bytes),
            Err(e) if e.status() == StatusCode::PAYLOAD_TOO_LARGE => return Err(ApiError::PayloadTooLarge { limit }),
            Err(e) => return Err(ApiError::MalformedJson(format!("malformed multipart body: {e}"))),
        }
    }
}
