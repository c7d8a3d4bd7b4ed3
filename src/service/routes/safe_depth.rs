//! `POST /v1/safe-depth`: how deep may this bar cut at this spindle speed without chatter? (CAM use.)
//!
//! Without an impact damper the answer is computed at once (modal solve + lobes, milliseconds). With a damper the
//! first mode's damping is the damper's ζ_eq, which needs an FRF sweep (minutes). That sweep is an ordinary
//! `frf_sweep` job whose canonical document is the cache key: the store's de-duplication finds it when it exists.
//! - sweep succeeded before → its ζ_eq is read from the stored result and the answer is immediate (**200**);
//! - otherwise the sweep is queued (or found queued/running) and the answer is **202** with the job's link and
//!   `Retry-After`; the CAM client polls the job and repeats the same request when it has succeeded.
//!
//! A sweep never fits the synchronous budget (seconds at least), so the route does not wait for one.

use axum::extract::State;
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};

use crate::documents::api::{JobStatusDoc, JobStatusKind, SafeDepthPendingDoc, SafeDepthPendingStatus};
use crate::documents::job_error_pointer;
use crate::documents::stability::{SafeDepthRequestDoc, SafeDepthResultDoc};
use crate::jobs::JobError;
use crate::jobs::stability::{ZetaBasis, ZetaEq, confident_limit, safe_depth as compute_safe_depth};
use crate::physics::NoProgress;
use crate::service::extract::JsonBody;
use crate::service::finite::first_non_finite;
use crate::service::problem::ApiError;
use crate::service::responses::problems;
use crate::service::routes::jobs::{stored_result_value, submit_document};
use crate::service::routes::modal::on_sync_pool;
use crate::service::state::AppState;

problems!(SafeDepthProblems: 400, 401, 413, 415, 422, 429, 500, 503, 504);

/// How long a CAM client should wait before asking again while the damper's sweep runs.
const SWEEP_RETRY: std::time::Duration = std::time::Duration::from_secs(30);

/// Safe depth of cut at a spindle speed.
///
/// Bar + clamp (or explicit tap-test modes), optional impact damper, cutting data (`specific_cutting_force_n_m2`,
/// `spindle_speed_rpm` or `cutting_speed_m_min` + `bore_diameter_m`, `safety_factor` ≥ 1) → `safe_depth_m` =
/// stability limit / safety factor at that speed, the limiting lobe and chatter frequency, a_lim,min, and nearby
/// speeds (within `search_range_rpm`) that allow deeper cuts. Bad cutting data is **422** naming the field.
///
/// With a damper whose ζ_eq is not yet known, the sweep that computes it is queued (cached in the store by its
/// canonical document) and the answer is **202** with the job's `Location`; once that job has succeeded the same
/// request answers **200** in milliseconds.
#[utoipa::path(post, path = "/v1/safe-depth", tag = "cam", operation_id = "safe_depth",
    params(("plots" = Option<bool>, Query,
        description = "`true`: the answer also carries `envelope` and `plots.lobes` (SVG: the envelope over the search range with the chosen speed, its safe depth and the better speeds marked)")),
    request_body(content = SafeDepthRequestDoc, content_type = "application/json", description = "Bar, damper, cutting data"),
    responses(
        (status = 200, description = "The safe depth", body = SafeDepthResultDoc),
        (status = 202, description = "The damper's ζ_eq is being computed; poll the job, then repeat the request",
            body = SafeDepthPendingDoc,
            headers(("Location" = String, description = "The sweep job's URL, `/v1/jobs/{id}`"),
                ("Retry-After" = u64, description = "Seconds before asking again"))),
        SafeDepthProblems
    ),
    security(("bearer" = [])))]
pub async fn safe_depth(
    State(s): State<AppState>,
    uri: axum::http::Uri,
    JsonBody(req): JsonBody<SafeDepthRequestDoc>,
) -> Result<Response, ApiError> {
    let with_plots = parse_plots_query(uri.query().unwrap_or(""))?;
    // every field (cutting data included) is checked before anything is queued
    req.to_job(None)?;
    let zeta_eq = match req.damper_sweep_document()? {
        None => None,
        Some(sweep) => {
            let submitted = submit_document(&s, &sweep).await?;
            if submitted.job.status != JobStatusKind::Succeeded {
                return Ok(pending(submitted.job));
            }
            Some(cached_zeta_eq(&s, &submitted.job).await?)
        }
    };
    let (job, query) = req.to_job(zeta_eq.map(|z| z.0))?;
    let confidence = req.confidence()?;
    let doc = on_sync_pool(&s, move |cancel| {
        let (sd, (modes, zeta)) = compute_safe_depth(&job, &query, &NoProgress, cancel).map_err(|e| match e {
            JobError::Cancelled => ApiError::ComputeFailed("cancelled".into()),
            other => match job_error_pointer(&other) {
                Some(p) => ApiError::invalid_field(p.pointer, p.reason),
                None => ApiError::ComputeFailed(format!("the safe depth could not be computed: {other}")),
            },
        })?;
        // the job saw the cached ζ as given; the answer names where the cache got it
        let zeta = zeta.map(|z| ZetaEq { basis: zeta_eq.map_or(z.basis, |c| c.1), ..z });
        let mut doc = SafeDepthResultDoc::new(&sd, &modes, zeta);
        if let Some(c) = &confidence {
            let cl = confident_limit(&job, query.spindle_speed_rpm, c).map_err(|e| match job_error_pointer(&e) {
                Some(p) => ApiError::invalid_field(p.pointer, p.reason),
                None => ApiError::ComputeFailed(format!("the safe depth at a confidence: {e}")),
            })?;
            doc = doc.with_confidence(&cl);
        }
        if with_plots {
            doc = doc.with_envelope(&sd);
        }
        if let Some(pointer) = first_non_finite(&doc) {
            return Err(ApiError::ComputeFailed(format!("non-finite value at {pointer} of the result")));
        }
        if with_plots {
            let svg = crate::render::safe_depth_plot(&doc)
                .map_err(|e| ApiError::Internal(format!("the safe-depth plot: {e}")))?;
            doc.plots.insert("lobes".into(), svg);
        }
        Ok(doc)
    })
    .await?;
    Ok((StatusCode::OK, axum::Json(doc)).into_response())
}

/// `plots=true|false`; anything else, or a repeated parameter, is a 400.
fn parse_plots_query(query: &str) -> Result<bool, ApiError> {
    let pairs: Vec<(String, String)> = serde_urlencoded::from_str(query)
        .map_err(|e| ApiError::bad_parameter("query", format!("not a valid query string: {e}")))?;
    let mut plots = None;
    for (k, v) in pairs {
        if k != "plots" {
            return Err(ApiError::bad_parameter(k, "unknown parameter; this route takes plots"));
        }
        if plots.is_some() {
            return Err(ApiError::bad_parameter("plots", "given more than once"));
        }
        plots = Some(match v.as_str() {
            "true" => true,
            "false" => false,
            other => return Err(ApiError::bad_parameter("plots", format!("{other:?} is not true or false"))),
        });
    }
    Ok(plots.unwrap_or(false))
}

fn pending(job: JobStatusDoc) -> Response {
    let location = job.links.self_.clone();
    let doc = SafeDepthPendingDoc {
        status: SafeDepthPendingStatus::ComputingDamperDamping,
        message: format!(
            "the impact damper's equivalent damping for this configuration is not known yet; job {} ({}) computes \
             it — poll {location} and repeat this request when it has succeeded",
            job.id,
            job.status.as_str()
        ),
        job,
    };
    let mut resp = (StatusCode::ACCEPTED, axum::Json(doc)).into_response();
    if let Ok(v) = HeaderValue::from_str(&location) {
        resp.headers_mut().insert(header::LOCATION, v);
    }
    resp.headers_mut().insert(header::RETRY_AFTER, HeaderValue::from(SWEEP_RETRY.as_secs()));
    resp
}

/// ζ_eq of a succeeded sweep job, from its stored result: a peak search's safe-side `peak_search.zeta_eq_safe`, a
/// grid's `peak.zeta_eq` (the same choice as [`crate::jobs::stability::sweep_zeta_eq`]).
async fn cached_zeta_eq(s: &AppState, job: &JobStatusDoc) -> Result<(f64, ZetaBasis), ApiError> {
    let (_, json) = stored_result_value(s, job.id).await?;
    let (pointer, basis) = if json.get("peak_search").is_some() {
        ("/peak_search/zeta_eq_safe", ZetaBasis::PeakSearchUpper95)
    } else {
        ("/peak/zeta_eq", ZetaBasis::GridSdofFit)
    };
    let z = json
        .pointer(pointer)
        .and_then(serde_json::Value::as_f64)
        .ok_or_else(|| ApiError::Internal(format!("job {}: the stored sweep result has no {pointer}", job.id)))?;
    if !(z.is_finite() && z > 0.0 && z < 1.0) {
        return Err(ApiError::ComputeFailed(format!(
            "the damper sweep (job {}) gave ζ_eq = {z}, outside (0, 1): no stability limit can be built on it; \
             widen the sweep's frequency range",
            job.id
        )));
    }
    Ok((z, basis))
}
