//! What a result looks like to a person or to another program: `GET /v1/jobs/{id}/result` (JSON, or an export with
//! `format=csv|frf|uff58`), `/plots` (the names of its plots) and `/plots/{name}` (one as SVG), and `/exports` (the
//! files it offers). Drawn by `crate::render` from the stored result document, on the blocking pool (a long time
//! series takes milliseconds to draw).

use axum::extract::State;
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use uuid::Uuid;

use super::jobs::stored_result;
use crate::documents::JobResultDoc;
use crate::documents::api::{ExportFormatDoc, ExportLinkDoc, ExportListDoc, PlotLinkDoc, PlotListDoc};
use crate::render::{self, ExportFormat, RenderError};
use crate::service::extract::JobId;
use crate::service::problem::ApiError;
use crate::service::responses::problems;
use crate::service::state::AppState;
use crate::service::store::JobRow;

problems!(ResultProblems: 400, 401, 404, 409, 500, 503);
problems!(PlotProblems: 400, 401, 404, 409, 500, 503);
problems!(ListProblems: 400, 401, 404, 409, 500, 503);

fn render_error(e: RenderError, parameter: &str) -> ApiError {
    match e {
        RenderError::UnknownPlot { .. } | RenderError::UnknownTable { .. } => ApiError::NotFound(e.to_string()),
        RenderError::NotAvailable(reason) => ApiError::bad_parameter(parameter, reason),
        RenderError::NoData => ApiError::Conflict(e.to_string()),
        RenderError::Draw(_) | RenderError::Format(_) => ApiError::Internal(e.to_string()),
    }
}

/// The stored result as a document, with its row.
async fn stored_doc(s: &AppState, id: Uuid) -> Result<(JobRow, Vec<u8>, JobResultDoc), ApiError> {
    let (row, bytes) = stored_result(s, id).await?;
    let (bytes, doc) = tokio::task::spawn_blocking(move || {
        let doc = serde_json::from_slice::<JobResultDoc>(&bytes);
        (bytes, doc)
    })
    .await
    .map_err(|e| ApiError::Internal(format!("decoding a result: {e}")))?;
    let doc = doc.map_err(|e| ApiError::Internal(format!("job {id}: stored result unreadable: {e}")))?;
    Ok((row, bytes, doc))
}

fn format_doc(f: ExportFormat) -> ExportFormatDoc {
    match f {
        ExportFormat::Json => ExportFormatDoc::Json,
        ExportFormat::Csv => ExportFormatDoc::Csv,
        ExportFormat::CutproFrf => ExportFormatDoc::Frf,
        ExportFormat::Uff58 => ExportFormatDoc::Uff58,
    }
}

/// The file name of an export: `boresim-<kind>-<id>.<suffix>`.
pub fn filename(kind: &str, id: Uuid, suffix: &str) -> String {
    format!("boresim-{kind}-{id}.{suffix}")
}

/// Query of `GET /v1/jobs/{id}/result`.
#[derive(Debug, Default, PartialEq)]
pub struct ResultQuery {
    pub format: Option<ExportFormat>,
    pub table: Option<String>,
}

/// Parse `format` and `table`; anything else, or a repeated parameter, is a 400.
pub fn parse_result_query(query: &str) -> Result<ResultQuery, ApiError> {
    let mut out = ResultQuery::default();
    for (k, v) in crate::service::extract::unique_query_pairs(query)? {
        match k.as_str() {
            "format" => {
                out.format = Some(ExportFormat::parse(&v).ok_or_else(|| {
                    ApiError::bad_parameter("format", format!("{v:?} is not one of json, csv, frf, uff58"))
                })?)
            }
            "table" => {
                if v.is_empty() || v.len() > 64 || !v.bytes().all(|b| b.is_ascii_lowercase() || b == b'_') {
                    return Err(ApiError::bad_parameter("table", format!("{v:?} is not a table name")));
                }
                out.table = Some(v);
            }
            other => {
                return Err(ApiError::bad_parameter(other, "unknown parameter; this route takes format and table"));
            }
        }
    }
    if out.table.is_some() && out.format != Some(ExportFormat::Csv) {
        return Err(ApiError::bad_parameter("table", "applies to format=csv only"));
    }
    Ok(out)
}

fn attachment(resp: &mut Response, content_type: &'static str, name: &str) {
    let h = resp.headers_mut();
    h.insert(header::CONTENT_TYPE, HeaderValue::from_static(content_type));
    if let Ok(v) = HeaderValue::from_str(&format!("attachment; filename=\"{name}\"")) {
        h.insert(header::CONTENT_DISPOSITION, v);
    }
}

/// The result of a succeeded job: its JSON document, or an export of it.
///
/// Without `format` the result document (JSON). With `format`, a file to open elsewhere, named by
/// `Content-Disposition` (`boresim-<kind>-<id>.<suffix>`): `json` the document; `csv` one table of it (`table`,
/// default the first; `GET …/exports` lists them: FRF points, lobes and envelope, map cells, modes, analysis
/// tables); `frf` the CutPro text of a complex receptance (a `modal` result with `frf`, or a sweep's first-harmonic
/// tip receptance); `uff58` a UFF 58b dataset of the same receptance. **400** naming `format` for a format the
/// result does not offer (e.g. `frf` of a stability result), **404** for an unknown table, **409** while the job
/// has no result.
#[utoipa::path(get, path = "/v1/jobs/{id}/result", tag = "jobs", operation_id = "get_job_result",
    params(("id" = Uuid, Path, description = "Job id"),
        ("format" = Option<ExportFormatDoc>, Query, description = "Export format (default: the JSON document)"),
        ("table" = Option<String>, Query, description = "CSV table (format=csv only)", pattern = "^[a-z_]{1,64}$")),
    responses((status = 200, description = "The result document, or the export",
        content((JobResultDoc = "application/json"), (String = "text/csv"), (String = "text/plain"))), ResultProblems),
    security((), ("bearer" = [])))]
pub async fn result(State(s): State<AppState>, JobId(id): JobId, uri: axum::http::Uri) -> Result<Response, ApiError> {
    let q = parse_result_query(uri.query().unwrap_or(""))?;
    let Some(format) = q.format else {
        let (_, json) = stored_result(&s, id).await?;
        let mut resp = (StatusCode::OK, json).into_response();
        resp.headers_mut().insert(header::CONTENT_TYPE, HeaderValue::from_static("application/json"));
        return Ok(resp);
    };
    let (row, json, doc) = stored_doc(&s, id).await?;
    let (bytes, suffix) = if format == ExportFormat::Json {
        (json, "json".to_owned())
    } else {
        let table = q.table.clone();
        let out = tokio::task::spawn_blocking(move || render::export(&doc, format, table.as_deref()))
            .await
            .map_err(|e| ApiError::Internal(format!("export: {e}")))?
            .map_err(|e| render_error(e, "format"))?;
        (out.bytes, out.suffix)
    };
    let mut resp = (StatusCode::OK, bytes).into_response();
    attachment(&mut resp, format.content_type(), &filename(&row.kind, id, &suffix));
    Ok(resp)
}

/// The plots a succeeded job's result has.
///
/// Every kind has plots: modal (mode shapes, receptance), frf_sweep (|G| of the standard and the damper bar with
/// the fitted peak, the ensemble spread), forced_response (tip orbit, time series, ball trajectories and classes),
/// parametric_map (heat maps with the optimum and the thesis's region), stability (lobes and envelope, chatter
/// frequency), recording_analysis (spectrum or H1, coherence, decay with its fit, damping against amplitude),
/// reconcile (before and after). **409** while the job has no result.
#[utoipa::path(get, path = "/v1/jobs/{id}/plots", tag = "jobs", operation_id = "list_job_plots",
    params(("id" = Uuid, Path, description = "Job id")),
    responses((status = 200, description = "The plots", body = PlotListDoc), ListProblems),
    security((), ("bearer" = [])))]
pub async fn plots(State(s): State<AppState>, JobId(id): JobId) -> Result<axum::Json<PlotListDoc>, ApiError> {
    let (_, _, doc) = stored_doc(&s, id).await?;
    let plots = render::plot_entries(&doc)
        .into_iter()
        .map(|p| PlotLinkDoc { url: format!("/v1/jobs/{id}/plots/{}", p.name), name: p.name, title: p.title })
        .collect();
    Ok(axum::Json(PlotListDoc { plots }))
}

/// The files a succeeded job's result can be downloaded as (`GET url`).
#[utoipa::path(get, path = "/v1/jobs/{id}/exports", tag = "jobs", operation_id = "list_job_exports",
    params(("id" = Uuid, Path, description = "Job id")),
    responses((status = 200, description = "The exports", body = ExportListDoc), ListProblems),
    security((), ("bearer" = [])))]
pub async fn exports(State(s): State<AppState>, JobId(id): JobId) -> Result<axum::Json<ExportListDoc>, ApiError> {
    let (row, _, doc) = stored_doc(&s, id).await?;
    let exports = render::export_entries(&doc)
        .into_iter()
        .map(|e| {
            let suffix = match e.table {
                Some(t) => format!("{t}.csv"),
                None => e.format.extension().to_owned(),
            };
            let url = match e.table {
                Some(t) => format!("/v1/jobs/{id}/result?format=csv&table={t}"),
                None => format!("/v1/jobs/{id}/result?format={}", e.format.name()),
            };
            ExportLinkDoc {
                format: format_doc(e.format),
                table: e.table.map(str::to_owned),
                title: e.title,
                url,
                filename: filename(&row.kind, id, &suffix),
            }
        })
        .collect();
    Ok(axum::Json(ExportListDoc { exports }))
}

/// One plot of a succeeded job's result, as an SVG image (`GET …/plots` lists the names).
///
/// **404** when the result has no plot of that name (the message lists the ones it has); **409** while the job has
/// no result.
#[utoipa::path(get, path = "/v1/jobs/{id}/plots/{name}", tag = "jobs", operation_id = "get_job_plot",
    params(("id" = Uuid, Path, description = "Job id"),
        ("name" = String, Path, description = "Plot name (`GET /v1/jobs/{id}/plots`)", pattern = "^[a-z0-9_]{1,64}$")),
    responses((status = 200, description = "The plot", content_type = "image/svg+xml", body = String), PlotProblems),
    security((), ("bearer" = [])))]
pub async fn plot(
    State(s): State<AppState>,
    path: Result<axum::extract::Path<(String, String)>, axum::extract::rejection::PathRejection>,
) -> Result<Response, ApiError> {
    let axum::extract::Path((raw, name)) = path.map_err(|e| ApiError::bad_parameter("id", e.body_text()))?;
    let id =
        Uuid::parse_str(&raw).map_err(|_| ApiError::bad_parameter("id", format!("not a job id (a UUID): {raw:?}")))?;
    if name.is_empty()
        || name.len() > 64
        || !name.bytes().all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_')
    {
        return Err(ApiError::bad_parameter("name", format!("a plot name is [a-z0-9_]{{1,64}}, got {name:?}")));
    }
    let (_, _, doc) = stored_doc(&s, id).await?;
    let svg = tokio::task::spawn_blocking(move || render::plot(&doc, &name))
        .await
        .map_err(|e| ApiError::Internal(format!("plot: {e}")))?
        .map_err(|e| render_error(e, "name"))?;
    let mut resp = (StatusCode::OK, svg).into_response();
    resp.headers_mut().insert(header::CONTENT_TYPE, HeaderValue::from_static("image/svg+xml"));
    Ok(resp)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn result_query_is_strict() {
        assert_eq!(parse_result_query("").unwrap(), ResultQuery::default());
        let q = parse_result_query("format=csv&table=modes").unwrap();
        assert_eq!((q.format, q.table.as_deref()), (Some(ExportFormat::Csv), Some("modes")));
        for bad in ["format=xls", "format=csv&format=csv", "table=modes", "format=frf&table=modes", "x=1", "table=A"] {
            assert!(parse_result_query(bad).is_err(), "{bad}");
        }
    }
}
