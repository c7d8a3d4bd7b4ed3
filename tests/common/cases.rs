//! Integration test cases written once and run against each backend: `tests/integration/http_api.rs` instantiates
//! them on SQLite, `tests/pg.rs` on PostgreSQL (with `backend_cases!`).

use std::time::Duration;

use serde_json::{Value, json};

use super::{Backend, TestDb, TestServer, example, local_result, modal_job, slow_modal_job};

/// Generate one `#[tokio::test]` per case for a backend.
#[macro_export]
macro_rules! backend_cases {
    ($backend:expr; $($name:ident),+ $(,)?) => {
        $(
            #[tokio::test(flavor = "multi_thread", worker_threads = 4)]
            async fn $name() {
                common::cases::$name($backend).await
            }
        )+
    };
}

/// The cases every backend runs, named once: `with_shared_cases!(m; args)` expands to `m!(args; case, case, …)`.
#[macro_export]
macro_rules! with_shared_cases {
    ($m:ident; $($args:tt)*) => {
        $m! {$($args)*;
            submit_poll_result_for_every_example,
            identical_resubmission_is_deduplicated,
            cancel_queued_and_finished,
            cancel_running,
            pagination_and_filters,
            restart_finishes_accepted_jobs,
            shutdown_releases_running_jobs,
            queue_full_is_429,
            cancel_running_sweep,
        }
    };
}

/// Every job kind of `examples/thesis/` (its cheapest example, shrunk to test size): submit → poll → result,
/// equal to the library's result for the same document (split kinds go through parts and merge).
pub async fn submit_poll_result_for_every_example(backend: Backend) {
    use boresim::documents::JobDocument;
    use boresim::jobs::{JobSpec, cost::cost};
    let db = TestDb::new(backend).await;
    let s = TestServer::start(&db, &[]).await;
    let mut cheapest: std::collections::BTreeMap<String, (f64, String, Value)> = Default::default();
    for e in std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/thesis")).unwrap() {
        let path = e.unwrap().path();
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        let doc = small(serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap());
        // request documents of other endpoints (e.g. safe-depth) are not job documents
        let Ok(parsed) = serde_json::from_value::<JobDocument>(doc.clone()) else { continue };
        let Ok(spec) = JobSpec::try_from(&parsed) else { continue };
        let units = cost(&spec).work_units;
        let kind = spec.kind().to_owned();
        if cheapest.get(&kind).is_none_or(|(u, _, _)| units < *u) {
            cheapest.insert(kind, (units, name, doc));
        }
    }
    for kind in ["modal", "forced_response", "frf_sweep", "parametric_map", "stability"] {
        assert!(cheapest.contains_key(kind), "no example of {kind}");
    }
    let mut ids = Vec::new();
    for (kind, (_, name, doc)) in &cheapest {
        let r = s.post_json("/v1/jobs", doc).await;
        assert_eq!(r.status(), 202, "{name}");
        let loc = r.headers()["location"].to_str().unwrap().to_owned();
        let body: Value = r.json().await.unwrap();
        assert_eq!(body["deduplicated"], false);
        assert_eq!(body["job"]["kind"], kind.as_str());
        assert_eq!(loc, format!("/v1/jobs/{}", body["job"]["id"].as_str().unwrap()));
        ids.push((name.clone(), doc.clone(), body["job"]["id"].as_str().unwrap().to_owned()));
    }
    for (name, doc, id) in &ids {
        let job = s.wait_finished(id).await;
        assert_eq!(job["status"], "succeeded", "{name}: {job}");
        assert_eq!(job["progress"], 1.0);
        assert_eq!(job["parts"]["done"], job["parts"]["total"]);
        assert!(job["started_at"].is_string() && job["finished_at"].is_string());
        let result: Value = s.get_json(&format!("/v1/jobs/{id}/result")).await;
        assert!(result == local_result(doc), "{name}: the service computes what `boresim run` computes");
    }
    s.stop().await;
}

/// An example shrunk to test size (a debug build): sweeps keep at most 3 frequency points and 2 ensemble members
/// (a split job of up to 9 parts), maps two cells of one axis, and both simulate short runs.
pub fn small(mut doc: Value) -> Value {
    let short = json!({"transient_periods": 20, "measured_periods": 40});
    if doc["kind"] == "frf_sweep" {
        if let Some(c) = doc["frequency_ratio"]["count"].as_u64() {
            doc["frequency_ratio"]["count"] = json!(c.min(3));
        }
        if let Some(e) = doc["ensemble"].as_u64() {
            doc["ensemble"] = json!(e.min(2));
        }
        doc["simulation"] = short;
    } else if doc["kind"] == "parametric_map" {
        let axis = &doc["axes"][0];
        let values: Vec<Value> =
            axis["values"].as_array().map(|v| v.iter().take(2).cloned().collect()).unwrap_or_default();
        doc["axes"] = json!([{"parameter": axis["parameter"].clone(), "values": values}]);
        doc["ensemble"] = json!(1);
        doc["search"] = json!({"coarse_points": 3, "refine_steps": 1});
        doc["simulation"] = short;
    }
    doc
}

/// The same document (keys reordered, numbers spelled differently) returns the existing job: 200, same id.
pub async fn identical_resubmission_is_deduplicated(backend: Backend) {
    let db = TestDb::new(backend).await;
    let s = TestServer::start(&db, &[]).await;
    let doc = example("modal_table2_ld5");
    let (st, id) = s.submit(&doc).await;
    assert_eq!(st, 202);
    // the file's own text: other key order, `7860` for 7860.0, and a number respelled
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/thesis/modal_table2_ld5.json");
    let text = std::fs::read_to_string(path).unwrap().replace("200000000000.0", "2e11");
    assert!(text.contains("2e11") && text.contains("7860,"));
    let same: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(local_result(&same), local_result(&doc), "the two spellings are the same job");
    let r =
        s.client.post(s.url("/v1/jobs")).header("content-type", "application/json").body(text).send().await.unwrap();
    assert_eq!(r.status(), 200);
    let body: Value = r.json().await.unwrap();
    assert_eq!((body["deduplicated"].as_bool(), body["job"]["id"].as_str()), (Some(true), Some(id.as_str())));
    s.wait_finished(&id).await;
    let (st, again) = s.submit(&doc).await;
    assert_eq!((st, again.as_str()), (200, id.as_str()), "a succeeded job is reused too");
    let list = s.get_json("/v1/jobs").await;
    assert_eq!(list["jobs"].as_array().unwrap().len(), 1, "nothing was computed twice");
    s.stop().await;
}

/// Queued jobs are cancelled at once; finished ones answer 409; a cancelled document can be submitted again.
pub async fn cancel_queued_and_finished(backend: Backend) {
    let db = TestDb::new(backend).await;
    let s = TestServer::start(&db, &["--worker-threads", "0"]).await;
    let (_, id) = s.submit(&modal_job(1)).await;
    let r = s.client.delete(s.url(&format!("/v1/jobs/{id}"))).send().await.unwrap();
    assert_eq!(r.status(), 200);
    let job: Value = r.json().await.unwrap();
    assert_eq!(job["status"], "cancelled");
    let r = s.client.delete(s.url(&format!("/v1/jobs/{id}"))).send().await.unwrap();
    assert_eq!(r.status(), 409, "cancelling a finished job");
    assert_eq!(r.headers()["content-type"], "application/problem+json");
    let r = s.get(&format!("/v1/jobs/{id}/result")).await;
    assert_eq!(r.status(), 409, "a cancelled job has no result");
    let (st, new_id) = s.submit(&modal_job(1)).await;
    assert_eq!(st, 202, "a cancelled job's document is computed again when resubmitted");
    assert_ne!(new_id, id);
    s.stop().await;
}

/// A running job answers DELETE with 202 and `cancel_requested`; it then ends (cancelled, or succeeded if the
/// solver finished before its next check).
pub async fn cancel_running(backend: Backend) {
    let db = TestDb::new(backend).await;
    let s = TestServer::start(&db, &["--worker-threads", "1"]).await;
    let (_, id) = s.submit(&slow_modal_job(2)).await;
    s.wait_for(&id, Duration::from_secs(60), |j| j["status"] == "running").await;
    let r = s.get(&format!("/v1/jobs/{id}/result")).await;
    assert_eq!(r.status(), 409, "result of a running job");
    let r = s.client.delete(s.url(&format!("/v1/jobs/{id}"))).send().await.unwrap();
    let status = r.status();
    let job: Value = r.json().await.unwrap();
    if status == 202 {
        assert_eq!(job["cancel_requested"], true);
        let end = s.wait_finished(&id).await;
        assert!(matches!(end["status"].as_str(), Some("cancelled" | "succeeded")), "{end}");
    } else {
        // the job finished between the poll and the DELETE
        assert_eq!(status, 409, "{job}");
    }
    s.stop().await;
}

/// Pages of `limit` with `next_cursor`, newest first, and the status/kind filters.
pub async fn pagination_and_filters(backend: Backend) {
    let db = TestDb::new(backend).await;
    let s = TestServer::start(&db, &["--worker-threads", "0"]).await;
    let mut ids = Vec::new();
    for i in 0..7 {
        ids.push(s.submit(&modal_job(100 + i)).await.1);
    }
    ids.reverse(); // newest first
    let mut seen = Vec::new();
    let mut cursor: Option<String> = None;
    let mut pages = 0;
    loop {
        let path = match &cursor {
            Some(c) => format!("/v1/jobs?limit=3&cursor={c}"),
            None => "/v1/jobs?limit=3".into(),
        };
        let page = s.get_json(&path).await;
        pages += 1;
        seen.extend(page["jobs"].as_array().unwrap().iter().map(|j| j["id"].as_str().unwrap().to_owned()));
        match page["next_cursor"].as_str() {
            Some(c) => cursor = Some(c.to_owned()),
            None => break,
        }
    }
    assert_eq!((pages, &seen), (3, &ids));
    let count = |v: Value| v["jobs"].as_array().unwrap().len();
    assert_eq!(count(s.get_json("/v1/jobs?status=queued&limit=100").await), 7);
    assert_eq!(count(s.get_json("/v1/jobs?status=succeeded").await), 0);
    assert_eq!(count(s.get_json("/v1/jobs?kind=modal&limit=10").await), 7);
    assert_eq!(count(s.get_json("/v1/jobs?kind=frf_sweep").await), 0);
    s.stop().await;
}

/// Jobs accepted by a server that stopped before computing them are computed by the next one.
pub async fn restart_finishes_accepted_jobs(backend: Backend) {
    let db = TestDb::new(backend).await;
    let s = TestServer::start(&db, &["--worker-threads", "0"]).await;
    let ids: Vec<String> = futures_ids(&s, 5).await;
    s.stop().await;
    let s = TestServer::start(&db, &[]).await;
    for id in &ids {
        assert_eq!(s.wait_finished(id).await["status"], "succeeded");
    }
    s.stop().await;
}

async fn futures_ids(s: &TestServer, n: usize) -> Vec<String> {
    let mut ids = Vec::new();
    for i in 0..n {
        ids.push(s.submit(&modal_job(200 + i)).await.1);
    }
    ids
}

/// Graceful shutdown with no grace: the running job's lease is released (it is queued again, with no attempt
/// counted), and the next server finishes it.
pub async fn shutdown_releases_running_jobs(backend: Backend) {
    let db = TestDb::new(backend).await;
    let s = TestServer::start(&db, &["--worker-threads", "1", "--shutdown-grace-secs", "0"]).await;
    let (_, id) = s.submit(&slow_modal_job(3)).await;
    s.wait_for(&id, Duration::from_secs(60), |j| j["status"] == "running").await;
    s.stop().await;
    let s = TestServer::start(&db, &["--worker-threads", "0"]).await;
    let job = s.get_json(&format!("/v1/jobs/{id}")).await;
    // a job that happened to finish during shutdown is fine too; it must not stay running
    assert!(matches!(job["status"].as_str(), Some("queued" | "succeeded")), "{job}");
    if job["status"] == "queued" {
        assert_eq!(job["attempts"], 0, "a released lease is not a failed attempt");
    }
    s.stop().await;
    let s = TestServer::start(&db, &[]).await;
    assert_eq!(s.wait_finished(&id).await["status"], "succeeded");
    s.stop().await;
}

/// Beyond `--max-queue` unfinished jobs: 429 with Retry-After; an identical document is still answered (200).
pub async fn queue_full_is_429(backend: Backend) {
    let db = TestDb::new(backend).await;
    let s = TestServer::start(&db, &["--worker-threads", "0", "--max-queue", "2"]).await;
    s.submit(&modal_job(1)).await;
    s.submit(&modal_job(2)).await;
    let r = s.post_json("/v1/jobs", &modal_job(3)).await;
    assert_eq!(r.status(), 429);
    assert!(r.headers()["retry-after"].to_str().unwrap().parse::<u64>().unwrap() >= 1);
    let p: Value = r.json().await.unwrap();
    assert_eq!(p["type"], "/problems/queue-full");
    assert_eq!(s.submit(&modal_job(1)).await.0, 200);
    s.stop().await;
}

/// A sweep long enough to be cancelled or killed midway (12 parts of ~0.5 s in a debug build).
pub fn long_sweep() -> Value {
    let mut d = example("frf_sweep_table7_impact_damper");
    d["frequency_ratio"]["count"] = json!(4);
    d["ensemble"] = json!(2);
    d
}

/// A running split job stops at its next check: remaining parts are not computed and it ends `cancelled`.
pub async fn cancel_running_sweep(backend: Backend) {
    let db = TestDb::new(backend).await;
    let s = TestServer::start(&db, &[]).await;
    let (_, id) = s.submit(&long_sweep()).await;
    s.wait_for(&id, Duration::from_secs(120), |j| j["parts"]["done"].as_u64() >= Some(1)).await;
    let r = s.client.delete(s.url(&format!("/v1/jobs/{id}"))).send().await.unwrap();
    assert!(r.status() == 202 || r.status() == 200, "{}", r.status());
    let end = s.wait_finished(&id).await;
    assert_eq!(end["status"], "cancelled", "{end}");
    assert!(end["parts"]["done"].as_u64() < end["parts"]["total"].as_u64(), "{end}");
    assert_eq!(s.get(&format!("/v1/jobs/{id}/result")).await.status(), 409);
    s.stop().await;
}
