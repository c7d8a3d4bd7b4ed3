//! The HTTP API end to end: the real server on port 0 with a temporary SQLite file, driven over HTTP.
//! Backend-independent cases live in `common/cases.rs` (also run on PostgreSQL by `tests/pg.rs`); the HTTP-edge
//! cases here (problem documents, the bad-input table, OpenAPI, auth, limits, synchronous modal) are the same
//! whatever the database.

use crate::common;
use crate::{backend_cases, with_shared_cases};

use common::{Backend, TestDb, TestServer, example, local_result, modal_job};
use serde_json::{Value, json};

with_shared_cases!(backend_cases; Backend::Sqlite);

/// One row of the bad-input table (README, "Bad inputs").
struct Bad {
    name: &'static str,
    method: &'static str,
    path: String,
    content_type: Option<&'static str>,
    body: String,
    status: u16,
    /// The named field: a body JSON pointer, or `?name` for a query/path parameter; None when the problem is
    /// about the request as a whole.
    field: Option<&'static str>,
}

fn job_with(edit: impl FnOnce(&mut Value)) -> String {
    let mut d = example("modal_table2_ld7");
    edit(&mut d);
    d.to_string()
}

fn bad_inputs(finished_id: &str, queued_id: &str) -> Vec<Bad> {
    let b = |name, body: String, status, field| Bad {
        name,
        method: "POST",
        path: "/v1/jobs".into(),
        content_type: Some("application/json"),
        body,
        status,
        field,
    };
    let get = |name, path: String, status, field| Bad {
        name,
        method: "GET",
        path,
        content_type: None,
        body: String::new(),
        status,
        field,
    };
    vec![
        b("malformed JSON", r#"{"kind": "modal", "bar": "#.into(), 400, None),
        b("trailing garbage", format!("{} x", job_with(|_| {})), 400, None),
        b("number out of range (1e400)", job_with(|_| {}).replace("0.112", "1e400"), 400, None),
        Bad { content_type: Some("text/plain"), ..b("wrong content type", job_with(|_| {}), 415, None) },
        Bad { content_type: None, ..b("no content type", job_with(|_| {}), 415, None) },
        b("unknown kind", job_with(|d| d["kind"] = json!("stress")), 422, Some("/kind")),
        b(
            "max_output_points = 1 (a bound, not a clamp)",
            {
                let mut d = example("frf_sweep_table7_standard");
                d["simulation"]["max_output_points"] = json!(1);
                d.to_string()
            },
            422,
            Some("/simulation/max_output_points"),
        ),
        b(
            "a typo in a merge patch",
            {
                let path = format!("{}/examples/reconcile/thesis_table4.json", env!("CARGO_MANIFEST_DIR"));
                let mut d: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
                d["records"][0]["overrides"]["bar"] = json!({"overhang": 0.05});
                d.to_string()
            },
            422,
            Some("/records/0/overrides/bar/overhang"),
        ),
        b("missing kind", job_with(|d| drop(d.as_object_mut().unwrap().remove("kind"))), 422, Some("/kind")),
        b("unknown field", job_with(|d| d["bar"]["colour"] = json!("red")), 422, Some("/bar/colour")),
        b("wrong type", job_with(|d| d["modes"] = json!("two")), 422, Some("/modes")),
        b("missing field", job_with(|d| drop(d.as_object_mut().unwrap().remove("modes"))), 422, Some("/modes")),
        b(
            "k = 0",
            job_with(|d| d["clamp"]["winkler_modulus_n_m2"] = json!(0)),
            422,
            Some("/clamp/winkler_modulus_n_m2"),
        ),
        b(
            "k < 0",
            job_with(|d| d["clamp"]["winkler_modulus_n_m2"] = json!(-1e10)),
            422,
            Some("/clamp/winkler_modulus_n_m2"),
        ),
        b("L1 = 0", job_with(|d| d["bar"]["overhang_m"] = json!(0)), 422, Some("/bar/overhang_m")),
        b("L1 < 0", job_with(|d| d["bar"]["overhang_m"] = json!(-0.1)), 422, Some("/bar/overhang_m")),
        b("modes = 0", job_with(|d| d["modes"] = json!(0)), 422, Some("/modes")),
        b("modes = 11", job_with(|d| d["modes"] = json!(11)), 422, Some("/modes")),
        b(
            "bore >= diameter",
            job_with(|d| d["bar"]["bore_diameter_m"] = json!(0.016)),
            422,
            Some("/bar/bore_diameter_m"),
        ),
        b("negative density", job_with(|d| d["bar"]["density_kg_m3"] = json!(-7860)), 422, Some("/bar/density_kg_m3")),
        b(
            "absurd E (negative)",
            job_with(|d| d["bar"]["youngs_modulus_pa"] = json!(-2e11)),
            422,
            Some("/bar/youngs_modulus_pa"),
        ),
        b(
            "missing clamp field",
            job_with(|d| d["clamp"] = json!({"length_m": 0.105})),
            422,
            Some("/clamp/winkler_modulus_n_m2"),
        ),
        b(
            "both clamp forms",
            job_with(|d| d["clamp"]["segments"] = json!([{"length_m": 0.1, "winkler_modulus_n_m2": 4e10}])),
            422,
            Some("/clamp/segments"),
        ),
        b("rigid clamp with length", job_with(|d| d["clamp"]["kind"] = json!("rigid")), 422, Some("/clamp/length_m")),
        b("shape_points = 1", job_with(|d| d["shape_points"] = json!(1)), 422, Some("/shape_points")),
        b("shape_points = 5000", job_with(|d| d["shape_points"] = json!(5000)), 422, Some("/shape_points")),
        b(
            "evaluation point off the bar",
            job_with(|d| d["evaluate_from_tip_m"] = json!([0.0, 5.0])),
            422,
            Some("/evaluate_from_tip_m/1"),
        ),
        b(
            "FRF to <= from",
            job_with(|d| {
                d["frf"] = json!({"damping_ratios": [0.01], "frequency_hz": {"from": 100, "to": 50, "count": 10}})
            }),
            422,
            Some("/frf/frequency_hz/to"),
        ),
        b(
            "FRF count 1",
            job_with(|d| {
                d["frf"] = json!({"damping_ratios": [0.01], "frequency_hz": {"from": 0, "to": 50, "count": 1}})
            }),
            422,
            Some("/frf/frequency_hz/count"),
        ),
        b(
            "damping ratio >= 1",
            job_with(|d| {
                d["frf"] = json!({"damping_ratios": [1.0], "frequency_hz": {"from": 0, "to": 50, "count": 10}})
            }),
            422,
            Some("/frf/damping_ratios/0"),
        ),
        b(
            "no damping ratio",
            job_with(|d| d["frf"] = json!({"damping_ratios": [], "frequency_hz": {"from": 0, "to": 50, "count": 10}})),
            422,
            Some("/frf/damping_ratios"),
        ),
        get("unknown job id", format!("/v1/jobs/{}", uuid::Uuid::new_v4()), 404, None),
        get("bad uuid", "/v1/jobs/not-a-uuid".into(), 400, Some("?id")),
        Bad { method: "DELETE", ..get("cancel a finished job", format!("/v1/jobs/{finished_id}"), 409, None) },
        get("result of an unfinished job", format!("/v1/jobs/{queued_id}/result"), 409, None),
        get("result of an unknown job", format!("/v1/jobs/{}/result", uuid::Uuid::new_v4()), 404, None),
        b(
            "oversized body (> 64 KiB here)",
            format!("{{\"kind\": \"modal\", \"pad\": \"{}\"}}", "x".repeat(70_000)),
            413,
            None,
        ),
        get("limit = 0", "/v1/jobs?limit=0".into(), 400, Some("?limit")),
        get("limit too large", "/v1/jobs?limit=1000".into(), 400, Some("?limit")),
        get("bad status filter", "/v1/jobs?status=done".into(), 400, Some("?status")),
        get("bad cursor", "/v1/jobs?cursor=xyz".into(), 400, Some("?cursor")),
        get("unknown query parameter", "/v1/jobs?sort=asc".into(), 400, Some("?sort")),
        get("unknown path", "/v2/jobs".into(), 404, None),
        Bad { method: "PUT", ..get("unsupported method", "/v1/jobs".into(), 405, None) },
        Bad {
            path: "/v1/modal".into(),
            ..b(
                "sync modal too big",
                job_with(|d| {
                    d["modes"] = json!(10);
                    d["frf"] =
                        json!({"damping_ratios": [0.01], "frequency_hz": {"from": 0, "to": 2e4, "count": 100000}});
                }),
                422,
                Some("/frf/frequency_hz/count"),
            )
        },
        Bad {
            path: "/v1/modal".into(),
            ..b("sync modal invalid", job_with(|d| d["modes"] = json!(0)), 422, Some("/modes"))
        },
        // serde would take `[]` as a model block with every default (schemathesis ST201)
        b("array for an object", job_with(|d| d["model"] = json!([])), 422, Some("/model")),
        b(
            "array for a nested object",
            job_with(|d| d["model"] = json!({"tip_mass": [0.0, 0.01]})),
            422,
            Some("/model/tip_mass"),
        ),
    ]
}

fn named_field(problem: &Value) -> Option<String> {
    let e = problem["errors"].as_array()?.first()?;
    e["pointer"].as_str().map(str::to_owned).or_else(|| e["parameter"].as_str().map(|p| format!("?{p}")))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn bad_inputs_get_problem_documents_naming_the_field() {
    let db = TestDb::new(Backend::Sqlite).await;
    // no workers: the "queued" job stays queued; the "finished" one is cancelled
    let s = TestServer::start(&db, &["--worker-threads", "0", "--body-limit", "65536"]).await;
    let (_, finished) = s.submit(&modal_job(900)).await;
    s.client.delete(s.url(&format!("/v1/jobs/{finished}"))).send().await.unwrap();
    let (_, queued) = s.submit(&modal_job(901)).await;
    let table = bad_inputs(&finished, &queued);
    assert!(table.len() >= 25);
    let mut failures = Vec::new();
    for case in &table {
        let mut req = s.client.request(case.method.parse().unwrap(), s.url(&case.path));
        if let Some(ct) = case.content_type {
            req = req.header("content-type", ct);
        }
        if !case.body.is_empty() {
            req = req.body(case.body.clone());
        }
        let r = req.send().await.unwrap();
        let status = r.status().as_u16();
        let ct = r.headers().get("content-type").map(|v| v.to_str().unwrap().to_owned()).unwrap_or_default();
        let problem: Value = r.json().await.unwrap_or(Value::Null);
        let field = named_field(&problem);
        let ok = status == case.status
            && ct == "application/problem+json"
            && problem["status"] == case.status
            && problem["type"].as_str().is_some_and(|t| t.starts_with("/problems/"))
            && field.as_deref() == case.field;
        if !ok {
            failures.push(format!("{}: got {status} {ct} {field:?} {problem}", case.name));
        }
    }
    assert!(failures.is_empty(), "{} of {} cases failed:\n{}", failures.len(), table.len(), failures.join("\n"));
    s.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn committed_openapi_equals_the_served_document() {
    let db = TestDb::new(Backend::Sqlite).await;
    let s = TestServer::start(&db, &["--worker-threads", "0"]).await;
    let served = s.get("/openapi.json").await.text().await.unwrap();
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/openapi/openapi.json");
    if std::env::var("BORESIM_WRITE_OPENAPI").as_deref() == Ok("1") {
        std::fs::write(path, &served).unwrap();
    }
    let committed = std::fs::read_to_string(path).unwrap_or_default();
    let (a, b): (Value, Value) =
        (serde_json::from_str(&served).unwrap(), serde_json::from_str(&committed).unwrap_or(Value::Null));
    assert!(a == b, "openapi/openapi.json is stale: run `cargo run -- openapi > openapi/openapi.json`");
    // every route documents the problem document for its errors, and the examples come from examples/
    assert!(a["components"]["schemas"]["ProblemDoc"].is_object());
    let submit = &a["paths"]["/v1/jobs"]["post"];
    for code in ["400", "401", "413", "415", "422", "429", "500", "503"] {
        assert!(submit["responses"][code]["content"]["application/problem+json"].is_object(), "{code}");
    }
    assert!(submit["requestBody"]["content"]["application/json"]["examples"]["modal_table2_ld7"].is_object());
    s.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn operations_endpoints_request_ids_docs_and_compression() {
    let db = TestDb::new(Backend::Sqlite).await;
    let s = TestServer::start(&db, &[]).await;
    assert_eq!(s.get_json("/healthz").await["status"], "ok");
    let ready = s.get_json("/readyz").await;
    assert_eq!(
        ready,
        json!({"status": "ready", "backend": "sqlite", "database": "ok", "migrations": "ok", "workers": "ok"})
    );
    let (_, id) = s.submit(&modal_job(5)).await;
    s.wait_finished(&id).await;
    let metrics = s.get("/metrics").await.text().await.unwrap();
    for m in [
        "boresim_http_requests_total",
        "boresim_http_request_duration_seconds_bucket",
        "boresim_queue_depth",
        "boresim_jobs{status=\"succeeded\"}",
        "boresim_job_duration_seconds_bucket",
    ] {
        assert!(metrics.contains(m), "{m} missing from /metrics");
    }
    // request ids: set when absent, propagated when given, and quoted in problems
    let r = s.client.get(s.url("/nope")).header("x-request-id", "abc-123").send().await.unwrap();
    assert_eq!(r.headers()["x-request-id"], "abc-123");
    assert_eq!(r.json::<Value>().await.unwrap()["request_id"], "abc-123");
    assert!(s.get("/healthz").await.headers().contains_key("x-request-id"));
    // the API page works offline: its HTML and the vendored bundle are served by us
    let html = s.get("/docs/").await.text().await.unwrap();
    assert!(html.contains("swagger"));
    assert!(s.get("/docs/swagger-ui-bundle.js").await.bytes().await.unwrap().len() > 1_000_000);
    let r =
        s.client.get(s.url(&format!("/v1/jobs/{id}/result"))).header("accept-encoding", "gzip").send().await.unwrap();
    assert_eq!(r.headers()["content-encoding"], "gzip");
    s.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn cors_is_off_by_default_and_configurable() {
    let db = TestDb::new(Backend::Sqlite).await;
    let s = TestServer::start(&db, &["--worker-threads", "0"]).await;
    let r = s.client.get(s.url("/healthz")).header("origin", "http://cam.example").send().await.unwrap();
    assert!(!r.headers().contains_key("access-control-allow-origin"));
    s.stop().await;
    let s = TestServer::start(&db, &["--worker-threads", "0", "--cors-origins", "http://cam.example"]).await;
    let r = s
        .client
        .request(reqwest::Method::OPTIONS, s.url("/v1/jobs"))
        .header("origin", "http://cam.example")
        .header("access-control-request-method", "POST")
        .send()
        .await
        .unwrap();
    assert_eq!(r.headers()["access-control-allow-origin"], "http://cam.example");
    s.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn api_keys_guard_mutating_endpoints() {
    let db = TestDb::new(Backend::Sqlite).await;
    let s = TestServer::start(&db, &["--api-keys", "k-one,k-two"]).await;
    let post = |key: Option<&'static str>| {
        let mut r = s.client.post(s.url("/v1/jobs")).json(&modal_job(7));
        if let Some(k) = key {
            r = r.header("authorization", format!("Bearer {k}"));
        }
        r.send()
    };
    let r = post(None).await.unwrap();
    assert_eq!(r.status(), 401);
    assert_eq!(r.headers()["www-authenticate"], "Bearer");
    assert_eq!(post(Some("k-three")).await.unwrap().status(), 401);
    assert_eq!(post(Some("k-two")).await.unwrap().status(), 202);
    assert_eq!(s.get("/v1/jobs").await.status(), 200, "reads need no key");
    s.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn synchronous_modal_answers_with_the_result() {
    let db = TestDb::new(Backend::Sqlite).await;
    let s = TestServer::start(&db, &[]).await;
    let doc = example("modal_table4_ld6");
    let r = s.post_json("/v1/modal", &doc).await;
    assert_eq!(r.status(), 200);
    assert_eq!(r.json::<Value>().await.unwrap(), local_result(&doc));
    s.stop().await;
    // a time limit below the computation's duration gives 504
    let s = TestServer::start(&db, &["--sync-timeout-secs", "0.001", "--sync-max-work-units", "1e9"]).await;
    let r = s.post_json("/v1/modal", &common::slow_modal_job(1)).await;
    assert_eq!(r.status(), 504);
    assert_eq!(r.json::<Value>().await.unwrap()["type"], "/problems/timeout");
    s.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn compute_budget_names_the_field_to_reduce() {
    let db = TestDb::new(Backend::Sqlite).await;
    let s = TestServer::start(&db, &["--max-work-units", "50"]).await;
    let mut doc = modal_job(8);
    doc["frf"] = json!({"damping_ratios": [0.01], "frequency_hz": {"from": 0, "to": 2e4, "count": 20000}});
    let r = s.post_json("/v1/jobs", &doc).await;
    assert_eq!(r.status(), 422);
    let p: Value = r.json().await.unwrap();
    assert_eq!(
        (p["type"].as_str(), named_field(&p).as_deref()),
        (Some("/problems/job-too-large"), Some("/frf/frequency_hz/count"))
    );
    assert_eq!(s.submit(&modal_job(8)).await.0, 202, "the job without the FRF fits");
    s.stop().await;
}
