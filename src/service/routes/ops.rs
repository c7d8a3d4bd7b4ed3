//! Operations endpoints: liveness, readiness, Prometheus metrics and the OpenAPI document.

use axum::extract::State;
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};

use crate::documents::api::{HealthDoc, ReadyDoc};
use crate::service::metrics::set_queue_gauges;
use crate::service::responses::problems;
use crate::service::state::AppState;

problems!(MetricsProblems: 500, 503);

/// Liveness: the process answers.
#[utoipa::path(get, path = "/healthz", tag = "operations", operation_id = "healthz",
    responses((status = 200, description = "Alive", body = HealthDoc)))]
pub async fn healthz() -> axum::Json<HealthDoc> {
    axum::Json(HealthDoc {
        status: "ok".into(),
        version: env!("CARGO_PKG_VERSION").into(),
        solver_version: crate::jobs::SOLVER_VERSION.into(),
    })
}

/// Readiness: the database answers, every migration is applied, and this process's workers run.
#[utoipa::path(get, path = "/readyz", tag = "operations", operation_id = "readyz",
    responses(
        (status = 200, description = "Ready", body = ReadyDoc),
        (status = 503, description = "Not ready; the failing check says why", body = ReadyDoc),
    ))]
pub async fn readyz(State(s): State<AppState>) -> Response {
    let (database, migrations) = match s.store.readiness().await {
        Ok(r) => (r.database, r.migrations),
        Err(e) => (Err(e.to_string()), Err("unknown (database unreachable)".into())),
    };
    let workers = match &s.worker {
        None => Ok("none".to_owned()),
        Some(w) => w.alive().map(|()| "ok".to_owned()),
    };
    let ready = database.is_ok() && migrations.is_ok() && workers.is_ok();
    let text = |r: Result<(), String>| r.map_or_else(|e| e, |()| "ok".to_owned());
    let doc = ReadyDoc {
        status: if ready { "ready" } else { "not_ready" }.into(),
        backend: s.store.backend().as_str().into(),
        database: text(database),
        migrations: text(migrations),
        workers: workers.unwrap_or_else(|e| e),
    };
    let status = if ready { StatusCode::OK } else { StatusCode::SERVICE_UNAVAILABLE };
    (status, axum::Json(doc)).into_response()
}

/// Prometheus metrics (text exposition format).
///
/// `boresim_jobs{status}`, `boresim_queue_depth` (queued jobs + queued parts), `boresim_parts_running`,
/// `boresim_job_duration_seconds{kind,unit,outcome}`, `boresim_http_requests_total` and
/// `boresim_http_request_duration_seconds{method,route,status}`, `boresim_jobs_submitted_total`,
/// `boresim_jobs_rejected_total`.
#[utoipa::path(get, path = "/metrics", tag = "operations", operation_id = "metrics",
    responses((status = 200, description = "Metrics", body = String, content_type = "text/plain"), MetricsProblems))]
pub async fn metrics(State(s): State<AppState>) -> Result<Response, crate::service::problem::ApiError> {
    let stats = s.store.stats().await?;
    set_queue_gauges(&stats);
    let mut resp = s.metrics.render().into_response();
    resp.headers_mut().insert(header::CONTENT_TYPE, HeaderValue::from_static("text/plain; version=0.0.4"));
    Ok(resp)
}

/// The OpenAPI document of this server (the same as `openapi/openapi.json` in the repository).
pub async fn openapi_json(State(s): State<AppState>) -> Response {
    let mut resp = s.openapi_json.clone().into_response();
    resp.headers_mut().insert(header::CONTENT_TYPE, HeaderValue::from_static("application/json"));
    resp
}
