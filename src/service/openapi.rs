//! The OpenAPI 3.1 document, generated from the handlers (`#[utoipa::path]`) and wire types (`ToSchema`).
//!
//! [`router`] registers every documented route once, for both axum and the document, so they cannot diverge.
//! Request examples come from `examples/` (the thesis job files), so the document shows real jobs and
//! schemathesis starts from valid ones. `openapi/openapi.json` in the repository is this document; the test
//! `tests/integration/http_api.rs` (`committed_openapi`) fails when they differ, and `cargo run -- openapi > openapi/openapi.json` regenerates it.
//!
//! Adding a job kind needs nothing here unless you want its example shown: add its file to [`EXAMPLES`].

use std::collections::BTreeMap;

use utoipa::Modify;
use utoipa::OpenApi;
use utoipa::openapi::RefOr;
use utoipa::openapi::example::ExampleBuilder;
use utoipa::openapi::security::{HttpAuthScheme, HttpBuilder, SecurityScheme};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::routes::{jobs, modal, ops, overhang, safe_depth, uploads, views};
use super::state::AppState;
use crate::documents::problem::{FieldErrorDoc, ProblemDoc};

#[derive(OpenApi)]
#[openapi(
    info(
        title = "boresim",
        description = "Boring-bar dynamics as a service: modal analysis and long simulations as durable, \
            de-duplicated jobs (`/v1/jobs`), and synchronous modal analysis (`/v1/modal`). Every error is an \
            RFC 9457 problem document (`application/problem+json`) whose `errors[]` name the offending field \
            (JSON pointer) or parameter. Mutating endpoints need `Authorization: Bearer <key>` when the server \
            is started with API keys (`BORESIM_API_KEYS`); by default they are open.",
        license(name = "MIT")
    ),
    components(schemas(ProblemDoc, FieldErrorDoc)),
    modifiers(&BearerAuth),
    tags(
        (name = "jobs", description = "Durable jobs: submit, poll, fetch results, cancel"),
        (name = "modal", description = "Synchronous modal analysis"),
        (name = "cam", description = "Safe depth of cut for CAM and shop-floor systems"),
        (name = "uploads", description = "Recording files for recording_analysis and reconcile jobs"),
        (name = "operations", description = "Health, readiness, metrics"),
    )
)]
struct ApiDoc;

struct BearerAuth;
impl Modify for BearerAuth {
    fn modify(&self, api: &mut utoipa::openapi::OpenApi) {
        let components = api.components.get_or_insert_with(Default::default);
        components.add_security_scheme(
            "bearer",
            SecurityScheme::Http(
                HttpBuilder::new()
                    .scheme(HttpAuthScheme::Bearer)
                    .description(Some("An API key: write endpoints need one when the server has API keys configured; reads under /v1/ need a read key (or an API key) when it has read keys configured"))
                    .build(),
            ),
        );
    }
}

/// Request examples: the shipped job documents (`examples/`), by name.
pub const EXAMPLES: &[(&str, &str)] = &[
    ("forced_response_ld7_id_ratio098", include_str!("../../examples/thesis/forced_response_ld7_id_ratio098.json")),
    ("frf_sweep_table7_impact_damper", include_str!("../../examples/thesis/frf_sweep_table7_impact_damper.json")),
    ("frf_sweep_table7_standard", include_str!("../../examples/thesis/frf_sweep_table7_standard.json")),
    ("parametric_map_ld7_gap_force", include_str!("../../examples/thesis/parametric_map_ld7_gap_force.json")),
    ("stability_ld7_standard", include_str!("../../examples/thesis/stability_ld7_standard.json")),
    ("stability_ld7_impact_damper", include_str!("../../examples/thesis/stability_ld7_impact_damper.json")),
    ("stability_band_sdof", include_str!("../../examples/textbook/stability_band_sdof.json")),
    ("cutting_ld45_standard", include_str!("../../examples/thesis/cutting_ld45_standard.json")),
    ("cutting_ld8_impact_damper_balls", include_str!("../../examples/cutting/cutting_ld8_impact_damper_balls.json")),
    ("cutting_scan_ld7_tap_test", include_str!("../../examples/thesis/cutting_scan_ld7_tap_test.json")),
    ("overhang_limit_table12_standard", include_str!("../../examples/thesis/overhang_limit_table12_standard.json")),
    ("modal_table2_ld3", include_str!("../../examples/thesis/modal_table2_ld3.json")),
    ("modal_table2_ld4", include_str!("../../examples/thesis/modal_table2_ld4.json")),
    ("modal_table2_ld5", include_str!("../../examples/thesis/modal_table2_ld5.json")),
    ("modal_table2_ld6", include_str!("../../examples/thesis/modal_table2_ld6.json")),
    ("modal_table2_ld7", include_str!("../../examples/thesis/modal_table2_ld7.json")),
    ("modal_table2_ld8", include_str!("../../examples/thesis/modal_table2_ld8.json")),
    ("modal_table2_ld9", include_str!("../../examples/thesis/modal_table2_ld9.json")),
    ("modal_table4_ld3", include_str!("../../examples/thesis/modal_table4_ld3.json")),
    ("modal_table4_ld4", include_str!("../../examples/thesis/modal_table4_ld4.json")),
    ("modal_table4_ld5", include_str!("../../examples/thesis/modal_table4_ld5.json")),
    ("modal_table4_ld6", include_str!("../../examples/thesis/modal_table4_ld6.json")),
    ("modal_table4_ld7", include_str!("../../examples/thesis/modal_table4_ld7.json")),
    ("modal_table4_ld8", include_str!("../../examples/thesis/modal_table4_ld8.json")),
    ("modal_table4_ld9", include_str!("../../examples/thesis/modal_table4_ld9.json")),
    ("reconcile_thesis_table4", include_str!("../../examples/reconcile/thesis_table4.json")),
];

/// `modal_table2_ld7` → "Thesis Table 2, L/D = 7 (modal)".
fn summary(name: &str, kind: &str) -> String {
    let mut words = name.split('_').skip(1);
    match (words.next(), words.next()) {
        (Some(t), Some(ld)) if t.starts_with("table") && ld.starts_with("ld") => {
            format!("Thesis Table {}, L/D = {} ({kind})", &t[5..], &ld[2..])
        }
        _ => format!("{name} ({kind})"),
    }
}

/// Attach the examples to the request bodies of `POST /v1/jobs` (all) and `POST /v1/modal` (modal ones).
fn add_examples(api: &mut utoipa::openapi::OpenApi) {
    let parsed: Vec<(&str, String, serde_json::Value)> = EXAMPLES
        .iter()
        .filter_map(|(name, text)| {
            let v: serde_json::Value = serde_json::from_str(text).ok()?;
            let kind = v.get("kind")?.as_str()?.to_owned();
            Some((*name, kind, v))
        })
        .collect();
    for (path, only_kind) in [("/v1/jobs", None), ("/v1/modal", Some("modal"))] {
        let Some(op) = api.paths.paths.get_mut(path).and_then(|p| p.post.as_mut()) else { continue };
        let Some(RefOr::T(body)) = op.request_body.as_mut() else { continue };
        let Some(RefOr::T(content)) = body.content.get_mut("application/json") else { continue };
        let mut examples = BTreeMap::new();
        for (name, kind, value) in &parsed {
            if only_kind.is_some_and(|k| k != kind) {
                continue;
            }
            let ex = ExampleBuilder::new().summary(summary(name, kind)).value(Some(value.clone())).build();
            examples.insert((*name).to_owned(), RefOr::T(ex));
        }
        content.examples = examples;
    }
}

/// Uploads stream past the JSON body limit; `POST /v1/uploads` enforces its own (`--upload-limit`).
fn no_body_limit(
    r: utoipa_axum::router::UtoipaMethodRouter<AppState>,
) -> utoipa_axum::router::UtoipaMethodRouter<AppState> {
    let (schemas, paths, method_router) = r;
    (schemas, paths, method_router.layer(axum::extract::DefaultBodyLimit::disable()))
}

/// The router of every documented route, and the document.
pub fn router() -> (axum::Router<AppState>, utoipa::openapi::OpenApi) {
    let (router, mut api) = OpenApiRouter::with_openapi(ApiDoc::openapi())
        .routes(routes!(jobs::submit, jobs::list))
        .routes(routes!(jobs::get_job, jobs::cancel))
        .routes(routes!(views::result))
        .routes(routes!(views::plots))
        .routes(routes!(views::exports))
        .routes(routes!(modal::modal))
        .routes(routes!(safe_depth::safe_depth))
        .routes(routes!(overhang::overhang_limit))
        .routes(no_body_limit(routes!(uploads::upload)))
        .routes(routes!(uploads::get_upload))
        .routes(routes!(views::plot))
        .routes(routes!(ops::healthz))
        .routes(routes!(ops::readyz))
        .routes(routes!(ops::metrics))
        .split_for_parts();
    add_examples(&mut api);
    (router, api)
}

/// The document as served at `/openapi.json` and committed as `openapi/openapi.json`.
pub fn document_json() -> String {
    let api = router().1;
    let mut doc = serde_json::to_value(&api).unwrap_or_default();
    inline_tagged_variants(&mut doc);
    add_links(&mut doc);
    let mut text = serde_json::to_string_pretty(&doc).unwrap_or_else(|_| "{}".into());
    text.push('\n');
    text
}

/// utoipa writes a variant of a `kind`-tagged enum as `allOf: [$ref Variant, {kind}]`; with the variant's
/// `additionalProperties: false` (`deny_unknown_fields`) no document can satisfy both halves (`kind` is not one
/// of the variant's properties), although serde accepts them. Replace each such branch by one object: the
/// variant's properties and `kind`, still closed to unknown fields. Generic over every kind.
fn inline_tagged_variants(doc: &mut serde_json::Value) {
    use serde_json::Value;
    let Some(schemas) = doc.pointer("/components/schemas").and_then(Value::as_object).cloned() else { return };
    let Some(out) = doc.pointer_mut("/components/schemas").and_then(Value::as_object_mut) else { return };
    for schema in out.values_mut() {
        let Some(Value::Array(branches)) = schema.get_mut("oneOf") else { continue };
        for branch in branches.iter_mut() {
            let Some(Value::Array(parts)) = branch.get("allOf") else { continue };
            let [first, tag] = parts.as_slice() else { continue };
            let Some(name) = first.get("$ref").and_then(Value::as_str).and_then(|r| r.rsplit('/').next()) else {
                continue;
            };
            let Some(variant) = schemas.get(name) else { continue };
            if variant.get("additionalProperties") != Some(&Value::Bool(false)) {
                continue;
            }
            let mut merged = variant.clone();
            if let (Some(Value::Object(props)), Some(Value::Object(tag_props))) =
                (merged.get_mut("properties"), tag.get("properties"))
            {
                for (k, v) in tag_props {
                    props.insert(k.clone(), v.clone());
                }
            }
            let mut required: Vec<Value> =
                merged.get("required").and_then(Value::as_array).cloned().unwrap_or_default();
            for r in tag.get("required").and_then(Value::as_array).into_iter().flatten() {
                if !required.contains(r) {
                    required.insert(0, r.clone());
                }
            }
            merged["required"] = Value::Array(required);
            if let Some(d) = branch.get("description") {
                merged["description"] = d.clone();
            }
            *branch = merged;
        }
    }
}

/// OpenAPI links from a submission to the job's resources, so clients (and schemathesis's stateful phase) can
/// follow the id a submission returns.
fn add_links(doc: &mut serde_json::Value) {
    let links = serde_json::json!({
        "GetJob": {"operationId": "get_job", "parameters": {"id": "$response.body#/job/id"}},
        "GetJobResult": {"operationId": "get_job_result", "parameters": {"id": "$response.body#/job/id"}},
        "CancelJob": {"operationId": "cancel_job", "parameters": {"id": "$response.body#/job/id"}},
    });
    for status in ["200", "202"] {
        if let Some(r) = doc.pointer_mut(&format!("/paths/~1v1~1jobs/post/responses/{status}")) {
            r["links"] = links.clone();
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn example_summaries() {
        assert_eq!(super::summary("modal_table2_ld7", "modal"), "Thesis Table 2, L/D = 7 (modal)");
        assert_eq!(super::summary("frf_sweep_long", "frf_sweep"), "frf_sweep_long (frf_sweep)");
    }
}
