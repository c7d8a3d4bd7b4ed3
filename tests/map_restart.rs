//! The L/D = 7 thesis map (8 gap × 10 force cells) as a job over REST: it shows progress, and a server restart
//! midway keeps every finished cell — none is computed again (same finish time, one attempt), the rest complete.
//! Simulation lengths are test-sized (the layout, queue and resume are under test, not the converged RMS).
//!
//! A test binary of its own (not a module of `tests/integration/`): it counts computed cells on the process-global
//! metrics recorder, which the other tests' map jobs would add to if they shared the process.

mod common;

use std::collections::BTreeMap;

use std::time::{Duration, Instant};

use common::{Backend, TestDb, TestServer};
use serde_json::{Value, json};

fn thesis_map_test_size() -> Value {
    let p = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/thesis/parametric_map_ld7_gap_force.json");
    let mut d: Value = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
    assert_eq!(d["axes"][0]["values"].as_array().unwrap().len() * d["axes"][1]["values"].as_array().unwrap().len(), 80);
    d["ensemble"] = json!(1);
    d["simulation"] = json!({"transient_periods": 8, "measured_periods": 12});
    d["search"] = json!({"coarse_points": 3, "refine_steps": 0, "continuation_transient_periods": 4});
    d
}

/// (idx → (finished_at, attempts)) of the job's finished parts, read from the SQLite file (parts rows live until
/// the merge).
async fn done_parts(db: &TestDb, id: &str) -> BTreeMap<i64, (i64, i64)> {
    let url = format!("sqlite:{}?mode=ro", db.dir.path().join("boresim.sqlite").display());
    let pool = sqlx::SqlitePool::connect(&url).await.expect("open the store read-only");
    let rows: Vec<(i64, i64, i64)> = sqlx::query_as(
        "SELECT idx, finished_at, attempts FROM job_parts WHERE job_id = $1 AND status = 'done' ORDER BY idx",
    )
    .bind(id)
    .fetch_all(&pool)
    .await
    .unwrap();
    pool.close().await;
    rows.into_iter().map(|(i, f, a)| (i, (f, a))).collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn thesis_map_survives_a_restart_without_recomputing_finished_cells() {
    let db = TestDb::new(Backend::Sqlite).await;
    let s = TestServer::start(&db, &["--worker-threads", "1"]).await;
    let (status, id) = s.submit(&thesis_map_test_size()).await;
    assert_eq!(status, 202);

    // progress is visible while it runs: some cells done, not all
    let job = s.wait_for(&id, Duration::from_secs(600), |j| j["parts"]["done"].as_u64().unwrap_or(0) >= 12).await;
    assert_eq!(job["parts"]["total"], json!(80));
    let progress = job["progress"].as_f64().unwrap();
    assert!(progress > 0.0 && progress < 1.0, "progress {progress} midway");
    s.stop().await;

    let before = done_parts(&db, &id).await;
    assert!(before.len() >= 12 && before.len() < 80, "stopped midway: {} of 80 cells done", before.len());
    assert!(before.values().all(|&(_, attempts)| attempts == 1));

    // a new server process on the same store finishes the job
    let s = TestServer::start(&db, &["--worker-threads", "2"]).await;
    let t = Instant::now();
    let job = s
        .wait_for(&id, Duration::from_secs(600), |j| j["status"] != json!("running") && j["status"] != json!("queued"))
        .await;
    assert_eq!(job["status"], json!("succeeded"), "{job}");
    // every cell was computed exactly once over both processes: the per-unit duration summary (one recorder per
    // test process, shared by both servers) counts 80 succeeded map parts, so no finished cell ran again
    let metrics = s.client.get(s.url("/metrics")).send().await.unwrap().text().await.unwrap();
    let computed: f64 = metrics
        .lines()
        .filter(|l| {
            l.starts_with("boresim_job_duration_seconds_count{")
                && l.contains(r#"kind="parametric_map""#)
                && l.contains(r#"unit="part""#)
                && l.contains(r#"outcome="succeeded""#)
        })
        .filter_map(|l| l.rsplit(' ').next()?.parse::<f64>().ok())
        .sum();
    assert_eq!(
        computed,
        80.0,
        "map cells computed over both processes (finished before the restart: {})",
        before.len()
    );
    let result = s.get_json(&format!("/v1/jobs/{id}/result")).await;
    let cells = result["cells"].as_array().expect("cells");
    assert_eq!(cells.len(), 80);
    println!(
        "restart: {} of 80 cells were done before; the rest took {:.1} s",
        before.len(),
        t.elapsed().as_secs_f64()
    );
    s.stop().await;
}
