//! `POST /v1/overhang-limit`: the longest stable overhang of a bar family for one cut (CAM tool selection). The
//! answer needs a modal solve and a simulated cut per overhang (and with an impact damper a sweep per overhang), so
//! the request is queued as an `overhang_limit` job: **202** with its `Location` (or **200** with the identical job
//! already known); the result is the job's.

use axum::extract::State;
use axum::http::StatusCode;
use axum::response::Response;

use crate::documents::JobDocument;
use crate::documents::api::SubmittedDoc;
use crate::documents::overhang::OverhangLimitJobDoc;
use crate::service::extract::JsonBody;
use crate::service::problem::ApiError;
use crate::service::responses::problems;
use crate::service::routes::jobs::{submit_document, with_location};
use crate::service::state::AppState;

problems!(OverhangProblems: 400, 401, 413, 415, 422, 429, 500, 503, 504);

/// Longest stable overhang of a bar family for a cut.
///
/// Bar + clamp (its `overhang_m` replaced per listed `length_to_diameter`), optional impact damper with its
/// `ball_rule` (default the thesis's 2·L/D − 3 balls), cutting data (K_f, `depth_of_cut_m`, `feed_m_per_rev`,
/// `spindle_speed_rpm` or `cutting_speed_m_min` + `bore_diameter_m`) → per overhang the lobe limit and margin, the
/// simulated verdict, and the longest stable overhang by each with the one that limits. Queued as an
/// `overhang_limit` job: **202** with its `Location` (poll it, then read `/v1/jobs/{id}/result`); **200** when an
/// identical request is already queued, running or done. Bad cutting or insert data is **422** naming the field.
#[utoipa::path(post, path = "/v1/overhang-limit", tag = "cam", operation_id = "overhang_limit",
    request_body(content = OverhangLimitJobDoc, content_type = "application/json", description = "Bar family and cut"),
    responses(
        (status = 202, description = "Queued as an `overhang_limit` job", body = SubmittedDoc,
            headers(("Location" = String, description = "The job's URL, `/v1/jobs/{id}`"))),
        (status = 200, description = "An identical job exists; it is returned (`deduplicated: true`)",
            body = SubmittedDoc, headers(("Location" = String, description = "The job's URL, `/v1/jobs/{id}`"))),
        OverhangProblems
    ),
    security(("bearer" = [])))]
pub async fn overhang_limit(
    State(s): State<AppState>,
    JsonBody(req): JsonBody<OverhangLimitJobDoc>,
) -> Result<Response, ApiError> {
    let submitted = submit_document(&s, &JobDocument::OverhangLimit(Box::new(req))).await?;
    let status = if submitted.deduplicated { StatusCode::OK } else { StatusCode::ACCEPTED };
    Ok(with_location(status, submitted))
}
