//! `POST /v1/modal`: synchronous modal analysis for interactive and CAM use.
//!
//! No queue and no database: the document is validated, checked against the (smaller) synchronous budget and
//! computed on the synchronous rayon pool under a time limit. A bounded number of computations may be in flight
//! (queued on the pool or running); beyond it the answer is 503 with Retry-After, so a burst cannot pile up
//! unbounded work behind the timeout.

use std::panic::AssertUnwindSafe;

use axum::extract::State;
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};

use crate::documents::api::ModalRequestDoc;
use crate::documents::{JobDocument, JobResultDoc, job_error_pointer};
use crate::jobs::{self, JobError, JobSpec};
use crate::physics::NoProgress;
use crate::physics::progress::CancelFlag;
use crate::service::extract::JsonBody;
use crate::service::finite::first_non_finite;
use crate::service::problem::ApiError;
use crate::service::responses::problems;
use crate::service::routes::jobs::check_budget;
use crate::service::state::AppState;

problems!(ModalProblems: 400, 401, 413, 415, 422, 500, 503, 504);

/// Modal analysis, answered directly.
///
/// The modal job document (as for `POST /v1/jobs`); the answer is its result document. For jobs beyond the
/// synchronous budget (large FRF grids), 422 names the field; submit those to `POST /v1/jobs`.
#[utoipa::path(post, path = "/v1/modal", tag = "modal", operation_id = "modal_sync",
    request_body(content = ModalRequestDoc, content_type = "application/json", description = "A modal job document"),
    responses((status = 200, description = "The modal result", body = JobResultDoc), ModalProblems),
    security(("bearer" = [])))]
pub async fn modal(State(s): State<AppState>, JsonBody(req): JsonBody<ModalRequestDoc>) -> Result<Response, ApiError> {
    let doc = JobDocument::from(req);
    let spec = JobSpec::try_from(&doc)?;
    check_budget(&spec, s.limits.sync_max_work_units, 1)?;
    let json = on_sync_pool(&s, move |flag| compute(&spec, flag)).await?;
    let mut resp = (StatusCode::OK, json).into_response();
    resp.headers_mut().insert(header::CONTENT_TYPE, HeaderValue::from_static("application/json"));
    Ok(resp)
}

/// Run `f` on the synchronous pool under the synchronous time limit (cancelled when it runs out), with a bounded
/// number in flight (503 beyond it). Shared by the synchronous routes.
pub async fn on_sync_pool<T: Send + 'static>(
    s: &AppState,
    f: impl FnOnce(&CancelFlag) -> Result<T, ApiError> + Send + 'static,
) -> Result<T, ApiError> {
    let permit = s.sync_slots.clone().try_acquire_owned().map_err(|_| ApiError::Unavailable {
        detail: "too many synchronous computations in flight; retry shortly or use POST /v1/jobs".into(),
        retry_after: std::time::Duration::from_secs(1),
    })?;
    let cancel = CancelFlag::default();
    let flag = cancel.clone();
    let (tx, rx) = tokio::sync::oneshot::channel();
    s.sync_pool.spawn(move || {
        let r = std::panic::catch_unwind(AssertUnwindSafe(|| f(&flag)));
        drop(permit);
        let _ = tx.send(r);
    });
    match tokio::time::timeout(s.limits.sync_timeout, rx).await {
        Err(_) => {
            cancel.cancel();
            Err(ApiError::Timeout(s.limits.sync_timeout))
        }
        Ok(Err(_)) => Err(ApiError::Internal("the computation thread vanished".into())),
        Ok(Ok(Err(_panic))) => Err(ApiError::Internal("a solver panicked".into())),
        Ok(Ok(Ok(r))) => r,
    }
}

/// Run, check finiteness, serialise (all on the pool).
fn compute(spec: &JobSpec, cancel: &CancelFlag) -> Result<Vec<u8>, ApiError> {
    let out = jobs::run(spec, &NoProgress, cancel).map_err(|e| match e {
        JobError::Cancelled => ApiError::ComputeFailed("cancelled".into()),
        other => match job_error_pointer(&other) {
            Some(p) => ApiError::invalid_field(p.pointer, p.reason),
            // valid input the solver cannot handle (e.g. a bar with nothing holding it): the input's problem,
            // not the server's
            None => ApiError::ComputeFailed(format!("the solver could not compute this input: {other}")),
        },
    })?;
    let doc = JobResultDoc::from(&out);
    if let Some(pointer) = first_non_finite(&doc) {
        return Err(ApiError::ComputeFailed(format!(
            "the solver produced a non-finite value at {pointer} of the result; the input is outside the model's \
             numerical range"
        )));
    }
    serde_json::to_vec(&doc).map_err(|e| ApiError::Internal(format!("serialising the result: {e}")))
}
