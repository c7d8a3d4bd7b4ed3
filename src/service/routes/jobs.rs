//! `/v1/jobs`: submit, inspect, list, cancel jobs and fetch their results.

use axum::extract::State;
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use chrono::{DateTime, TimeZone, Utc};
use uuid::Uuid;

use crate::documents::api::{
    JobErrorCode, JobErrorDoc, JobLinksDoc, JobListDoc, JobStatusDoc, JobStatusKind, PartsDoc, SubmittedDoc,
};
use crate::documents::{JobDocument, pointer_of};
use crate::jobs::{self, JobSpec, cost::cost};
use crate::service::canonical::{canonical_json, sha256_hex};
use crate::service::extract::{JobId, JsonBody, ListParams};
use crate::service::problem::ApiError;
use crate::service::responses::problems;
use crate::service::state::AppState;
use crate::service::store::{JobRow, ListQuery, NewJob, Submitted};

/// Retry-After of a 429: roughly how long a worker needs to take a few jobs off a full queue.
const QUEUE_FULL_RETRY: std::time::Duration = std::time::Duration::from_secs(5);

problems!(SubmitProblems: 400, 401, 413, 415, 422, 429, 500, 503);
problems!(ListProblems: 400, 401, 500, 503);
problems!(GetProblems: 400, 401, 404, 500, 503);
problems!(CancelProblems: 400, 401, 404, 409, 500, 503);

fn time(ms: i64) -> DateTime<Utc> {
    Utc.timestamp_millis_opt(ms).single().unwrap_or_default()
}

/// The wire form of a stored job.
pub fn status_doc(row: &JobRow) -> Result<JobStatusDoc, ApiError> {
    let id = Uuid::parse_str(&row.id).map_err(|e| ApiError::Internal(format!("stored job id {:?}: {e}", row.id)))?;
    let status = row.status_kind()?;
    let error = row.error.as_ref().map(|text| {
        serde_json::from_str::<JobErrorDoc>(text).unwrap_or_else(|_| JobErrorDoc {
            code: JobErrorCode::Internal,
            message: text.clone(),
            errors: vec![],
            details: None,
        })
    });
    Ok(JobStatusDoc {
        id,
        kind: row.kind.clone(),
        status,
        progress: if row.progress.is_finite() { row.progress.clamp(0.0, 1.0) } else { 0.0 },
        parts: PartsDoc {
            done: u64::try_from(row.parts_done).unwrap_or(0),
            total: u64::try_from(row.parts_total).unwrap_or(1),
        },
        cancel_requested: row.cancel_requested,
        input_sha256: row.input_sha256.clone(),
        solver_version: row.solver_version.clone(),
        attempts: u32::try_from(row.attempts).unwrap_or(u32::MAX),
        created_at: time(row.created_at),
        started_at: row.started_at.map(time),
        finished_at: row.finished_at.map(time),
        error,
        links: JobLinksDoc { self_: format!("/v1/jobs/{id}"), result: format!("/v1/jobs/{id}/result") },
    })
}

/// Reject a job larger than this server's budget, naming the field that drives its cost.
pub fn check_budget(spec: &JobSpec, max_work_units: f64, max_parts: usize) -> Result<(), ApiError> {
    let c = cost(spec);
    let pointer = pointer_of(c.driver, "/model");
    if c.work_units > max_work_units {
        return Err(ApiError::TooLarge {
            reason: format!(
                "estimated {:.3e} work units (≈ core-milliseconds) exceed this server's limit of {:.3e}; reduce {pointer}",
                c.work_units, max_work_units
            ),
            pointer,
        });
    }
    if c.parts > max_parts {
        return Err(ApiError::TooLarge {
            reason: format!("{} parts exceed this server's limit of {max_parts}; reduce {pointer}", c.parts),
            pointer,
        });
    }
    Ok(())
}

pub fn with_location(status: StatusCode, doc: SubmittedDoc) -> Response {
    let location = doc.job.links.self_.clone();
    let mut resp = (status, axum::Json(doc)).into_response();
    if let Ok(v) = HeaderValue::from_str(&location) {
        resp.headers_mut().insert(header::LOCATION, v);
    }
    resp
}

/// Submit a job.
///
/// The same document as `boresim run JOB.json`. It is validated (422 names the field), checked against the
/// compute budget (422 names the field to reduce), and committed to the queue before the answer: **202** with
/// the new job and its `Location`. An identical document — same canonical form (keys sorted, numbers
/// re-serialised), same solver version — that is queued, running or succeeded is not computed again: the answer is
/// **200** with that job and `"deduplicated": true`.
#[utoipa::path(post, path = "/v1/jobs", tag = "jobs", operation_id = "submit_job",
    request_body(content = JobDocument, content_type = "application/json", description = "A job document"),
    responses(
        (status = 202, description = "Accepted: a new job was queued", body = SubmittedDoc,
            headers(("Location" = String, description = "The job's URL, `/v1/jobs/{id}`"))),
        (status = 200, description = "An identical job exists; it is returned (`deduplicated: true`)",
            body = SubmittedDoc, headers(("Location" = String, description = "The job's URL, `/v1/jobs/{id}`"))),
        SubmitProblems
    ),
    security(("bearer" = [])))]
pub async fn submit(State(s): State<AppState>, JsonBody(doc): JsonBody<JobDocument>) -> Result<Response, ApiError> {
    let submitted = submit_document(&s, &doc).await?;
    let status = if submitted.deduplicated { StatusCode::OK } else { StatusCode::ACCEPTED };
    Ok(with_location(status, submitted))
}

/// Validate, budget-check and queue a document (or find its identical twin): the body of `POST /v1/jobs`, shared
/// with routes that queue work on a client's behalf (`POST /v1/safe-depth`).
pub async fn submit_document(s: &AppState, doc: &JobDocument) -> Result<SubmittedDoc, ApiError> {
    let refs = doc.file_refs();
    let spec = if refs.is_empty() {
        JobSpec::try_from(doc)?
    } else {
        let files = crate::service::uploaded::prefetch(s.store.as_ref(), &refs).await?;
        // parsing and validating recordings (up to the upload limit each) is CPU work: off the async threads
        let doc = doc.clone();
        tokio::task::spawn_blocking(move || crate::documents::to_spec(&doc, &files))
            .await
            .map_err(|e| ApiError::Internal(format!("recording validation task: {e}")))??
    };
    check_budget(&spec, s.limits.max_work_units, s.limits.max_parts)?;
    let input = canonical_json(doc).map_err(|e| ApiError::Internal(format!("canonical form: {e}")))?;
    let new = NewJob {
        id: Uuid::now_v7(),
        kind: spec.kind().to_owned(),
        input_sha256: sha256_hex(&input),
        input,
        parts_total: jobs::parts(&spec).max(1) as u64,
        solver_version: jobs::SOLVER_VERSION.to_owned(),
    };
    match s.store.submit(&new, s.limits.max_queue).await? {
        Submitted::Created(row) => {
            if let Some(w) = &s.worker {
                w.wake();
            }
            metrics::counter!("boresim_jobs_submitted_total", "kind" => new.kind.clone(), "deduplicated" => "false")
                .increment(1);
            Ok(SubmittedDoc { deduplicated: false, job: status_doc(&row)? })
        }
        Submitted::Existing(row) => {
            metrics::counter!("boresim_jobs_submitted_total", "kind" => new.kind.clone(), "deduplicated" => "true")
                .increment(1);
            Ok(SubmittedDoc { deduplicated: true, job: status_doc(&row)? })
        }
        Submitted::QueueFull => {
            metrics::counter!("boresim_jobs_rejected_total", "reason" => "queue_full").increment(1);
            Err(ApiError::QueueFull { retry_after: QUEUE_FULL_RETRY })
        }
    }
}

/// List jobs, newest first.
///
/// Filter by `status` and `kind`; page with `limit` (1–100, default 20) and the `next_cursor` of the previous
/// page.
#[utoipa::path(get, path = "/v1/jobs", tag = "jobs", operation_id = "list_jobs",
    params(
        ("status" = Option<JobStatusKind>, Query, description = "Only jobs in this state"),
        ("kind" = Option<String>, Query, description = "Only jobs of this kind", pattern = "^[a-z_]{1,64}$"),
        ("limit" = Option<u32>, Query, description = "Page size (default 20)", minimum = 1, maximum = 100),
        ("cursor" = Option<Uuid>, Query, description = "`next_cursor` of the previous page"),
    ),
    responses((status = 200, description = "A page of jobs", body = JobListDoc), ListProblems),
    security((), ("bearer" = [])))]
pub async fn list(State(s): State<AppState>, p: ListParams) -> Result<axum::Json<JobListDoc>, ApiError> {
    let q = ListQuery { status: p.status, kind: p.kind, before: p.cursor, limit: p.limit + 1 };
    let rows = s.store.list(&q).await?;
    let more = rows.len() > p.limit as usize;
    let jobs = rows.iter().take(p.limit as usize).map(status_doc).collect::<Result<Vec<_>, _>>()?;
    let next_cursor = if more { jobs.last().map(|j| j.id.to_string()) } else { None };
    Ok(axum::Json(JobListDoc { jobs, next_cursor }))
}

/// A job's status, progress and (when failed) error.
#[utoipa::path(get, path = "/v1/jobs/{id}", tag = "jobs", operation_id = "get_job",
    params(("id" = Uuid, Path, description = "Job id")),
    responses((status = 200, description = "The job", body = JobStatusDoc), GetProblems),
    security((), ("bearer" = [])))]
pub async fn get_job(State(s): State<AppState>, JobId(id): JobId) -> Result<axum::Json<JobStatusDoc>, ApiError> {
    let row = s.store.get(id).await?.ok_or_else(|| ApiError::NotFound(format!("job {id}")))?;
    Ok(axum::Json(status_doc(&row)?))
}

/// Cancel a job.
///
/// A queued job is cancelled at once (**200**, status `cancelled`). A running job gets its cancel flag
/// (**202**, `cancel_requested: true`) and stops at its next cancellation check; a job that finishes before that
/// check keeps its result. A finished job cannot be cancelled (**409**).
#[utoipa::path(delete, path = "/v1/jobs/{id}", tag = "jobs", operation_id = "cancel_job",
    params(("id" = Uuid, Path, description = "Job id")),
    responses(
        (status = 200, description = "Cancelled", body = JobStatusDoc),
        (status = 202, description = "Cancellation requested; the job stops at its next check", body = JobStatusDoc),
        CancelProblems
    ),
    security(("bearer" = [])))]
pub async fn cancel(State(s): State<AppState>, JobId(id): JobId) -> Result<Response, ApiError> {
    let before = s.store.get(id).await?.ok_or_else(|| ApiError::NotFound(format!("job {id}")))?;
    if before.status_kind()?.is_finished() {
        return Err(ApiError::Conflict(format!("job {id} is already {}; it cannot be cancelled", before.status)));
    }
    let row = s.store.request_cancel(id).await?.ok_or_else(|| ApiError::NotFound(format!("job {id}")))?;
    if let Some(w) = &s.worker {
        w.cancel_local(id);
    }
    let doc = status_doc(&row)?;
    match doc.status {
        JobStatusKind::Cancelled => Ok((StatusCode::OK, axum::Json(doc)).into_response()),
        JobStatusKind::Queued | JobStatusKind::Running => Ok((StatusCode::ACCEPTED, axum::Json(doc)).into_response()),
        other => {
            Err(ApiError::Conflict(format!("job {id} finished ({}) before it could be cancelled", other.as_str())))
        }
    }
}

/// The stored result document of a job that succeeded (its row, and the decoded JSON bytes); 404 for an unknown job,
/// 409 naming the status for one that has not succeeded. The one place that reads results back (the result and
/// plot routes, the safe-depth cache).
pub(crate) async fn stored_result(s: &AppState, id: Uuid) -> Result<(JobRow, Vec<u8>), ApiError> {
    let row = s.store.get(id).await?.ok_or_else(|| ApiError::NotFound(format!("job {id}")))?;
    let status = row.status_kind()?;
    if status != JobStatusKind::Succeeded {
        let why = match status {
            JobStatusKind::Queued | JobStatusKind::Running => "has not finished yet; poll its status",
            JobStatusKind::Failed => "failed; its status has the error",
            _ => "was cancelled",
        };
        return Err(ApiError::Conflict(format!("job {id} {why} (status {})", status.as_str())));
    }
    let blob = s.store.result(id).await?.ok_or_else(|| ApiError::Internal(format!("job {id}: result missing")))?;
    Ok((row, blob.decode()?))
}

/// [`stored_result`] parsed as JSON.
pub(crate) async fn stored_result_value(s: &AppState, id: Uuid) -> Result<(JobRow, serde_json::Value), ApiError> {
    let (row, bytes) = stored_result(s, id).await?;
    let json = serde_json::from_slice(&bytes)
        .map_err(|e| ApiError::Internal(format!("job {id}: stored result unreadable: {e}")))?;
    Ok((row, json))
}
