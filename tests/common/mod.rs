//! Test harness shared by the integration tests: start the real server in-process on port 0 with a fresh
//! database (a temporary SQLite file, or a fresh schema of the PostgreSQL named by `BORESIM_TEST_PG_URL`), talk
//! to it over HTTP, poll with timeouts (never sleep as synchronisation). `synth` is the independent synthetic
//! signal generator of the recording tests.

#![allow(dead_code)] // each test binary uses a different subset

pub mod cases;
pub mod synth;

use std::time::{Duration, Instant};

use boresim::service::config::ServeArgs;
use boresim::service::server::{Server, spawn};
use serde_json::{Value, json};

/// Which database a test server uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    Sqlite,
    Postgres,
}

/// The PostgreSQL base URL for tests; tests on PostgreSQL fail loudly without it (`tests/pg.rs` runs none of them
/// unless `tests/pg/run.sh` has exported it).
pub fn pg_base_url() -> String {
    std::env::var("BORESIM_TEST_PG_URL").expect("BORESIM_TEST_PG_URL must be set for the PostgreSQL tests")
}

/// A fresh, empty schema on the test PostgreSQL; the URL selects it through `search_path`.
pub async fn fresh_pg_url() -> String {
    let base = pg_base_url();
    let schema = format!("t_{}", uuid::Uuid::new_v4().simple());
    let pool = sqlx::PgPool::connect(&base).await.expect("connect to BORESIM_TEST_PG_URL");
    sqlx::query(sqlx::AssertSqlSafe(format!("CREATE SCHEMA {schema}"))).execute(&pool).await.expect("create schema");
    pool.close().await;
    let sep = if base.contains('?') { '&' } else { '?' };
    format!("{base}{sep}options[search_path]={schema}")
}

/// A database for a test: the directory (SQLite) and/or URL (PostgreSQL) to pass to servers, reusable across
/// restarts.
pub struct TestDb {
    pub backend: Backend,
    pub dir: tempfile::TempDir,
    pub url: Option<String>,
}

impl TestDb {
    pub async fn new(backend: Backend) -> Self {
        let dir = tempfile::tempdir().expect("tempdir");
        let url = match backend {
            Backend::Sqlite => None,
            Backend::Postgres => Some(fresh_pg_url().await),
        };
        TestDb { backend, dir, url }
    }

    /// `--data-dir`/`--database` arguments for this database.
    pub fn args(&self) -> Vec<String> {
        let mut a = vec!["--data-dir".to_owned(), self.dir.path().display().to_string()];
        if let Some(u) = &self.url {
            a.extend(["--database".to_owned(), u.clone()]);
        }
        a
    }
}

/// A running test server.
pub struct TestServer {
    pub base: String,
    pub client: reqwest::Client,
    server: Option<Server>,
}

impl TestServer {
    /// Start a server on `db` with extra flags (defaults: 2 worker threads, fast heartbeats).
    pub async fn start(db: &TestDb, extra: &[&str]) -> Self {
        let mut args: Vec<String> = vec![
            "--addr".into(),
            "127.0.0.1:0".into(),
            "--worker-threads".into(),
            "2".into(),
            "--sync-threads".into(),
            "2".into(),
            "--heartbeat-ms".into(),
            "100".into(),
            "--poll-ms".into(),
            "100".into(),
            "--shutdown-grace-secs".into(),
            "10".into(),
        ];
        // a flag in `extra` replaces its default (clap refuses a flag given twice)
        for pair in extra.chunks(2) {
            if let Some(i) = args.iter().position(|a| a == pair[0]) {
                args.drain(i..i + 2);
            }
        }
        args.extend(db.args());
        args.extend(extra.iter().map(|s| s.to_string()));
        let cfg = ServeArgs::from_args(&args).expect("test configuration parses");
        let server = spawn(cfg).await.expect("server starts");
        let base = format!("http://{}", server.addr);
        let client = reqwest::Client::builder().timeout(Duration::from_secs(120)).build().unwrap();
        TestServer { base, client, server: Some(server) }
    }

    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    pub async fn post_json(&self, path: &str, body: &Value) -> reqwest::Response {
        self.client.post(self.url(path)).json(body).send().await.expect("request")
    }

    pub async fn get(&self, path: &str) -> reqwest::Response {
        self.client.get(self.url(path)).send().await.expect("request")
    }

    pub async fn get_json(&self, path: &str) -> Value {
        let r = self.get(path).await;
        assert!(r.status().is_success(), "GET {path}: {}", r.status());
        r.json().await.expect("JSON")
    }

    /// Submit a job; returns (status, id).
    pub async fn submit(&self, doc: &Value) -> (u16, String) {
        let r = self.post_json("/v1/jobs", doc).await;
        let status = r.status().as_u16();
        let body: Value = r.json().await.expect("JSON");
        assert!(status == 202 || status == 200, "submit answered {status}: {body}");
        (status, body["job"]["id"].as_str().expect("id").to_owned())
    }

    /// Poll a job until it satisfies `done` (or time out).
    pub async fn wait_for(&self, id: &str, timeout: Duration, done: impl Fn(&Value) -> bool) -> Value {
        let start = Instant::now();
        loop {
            let job = self.get_json(&format!("/v1/jobs/{id}")).await;
            if done(&job) {
                return job;
            }
            assert!(start.elapsed() < timeout, "job {id} did not get there within {timeout:?}: {job}");
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }

    /// Poll until the job is finished.
    pub async fn wait_finished(&self, id: &str) -> Value {
        self.wait_for(id, Duration::from_secs(120), |j| {
            matches!(j["status"].as_str(), Some("succeeded" | "failed" | "cancelled"))
        })
        .await
    }

    pub async fn stop(mut self) {
        if let Some(s) = self.server.take() {
            s.shutdown().await.expect("clean shutdown");
        }
    }
}

/// The thesis example job `examples/thesis/NAME.json`.
pub fn example(name: &str) -> Value {
    let path = format!("{}/examples/thesis/{name}.json", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(path).expect("example")).expect("example JSON")
}

/// A valid modal job, varied by `i` (distinct documents).
pub fn modal_job(i: usize) -> Value {
    let mut d = example("modal_table2_ld7");
    d["bar"]["overhang_m"] = json!(0.1 + 0.0001 * i as f64);
    d
}

/// A modal job that takes seconds (10 modes, 100 000 FRF points, fine shapes).
pub fn slow_modal_job(i: usize) -> Value {
    let mut d = modal_job(i);
    d["modes"] = json!(10);
    d["shape_points"] = json!(2001);
    d["frf"] = json!({"damping_ratios": [0.01], "frequency_hz": {"from": 0.0, "to": 20000.0, "count": 100000}});
    d
}

/// What `boresim run` (the library's `jobs::run`) gives for a document: the reference for service results.
pub fn local_result(doc: &Value) -> Value {
    use boresim::documents::{JobDocument, JobResultDoc};
    use boresim::jobs::{self, JobSpec};
    use boresim::physics::{NeverCancel, NoProgress};
    let d: JobDocument = serde_json::from_value(doc.clone()).expect("document");
    let spec = JobSpec::try_from(&d).expect("valid");
    let out = jobs::run(&spec, &NoProgress, &NeverCancel).expect("runs");
    serde_json::to_value(JobResultDoc::from(&out)).unwrap()
}

/// Upload a file to `POST /v1/uploads` as multipart/form-data (built by hand: reqwest is compiled without its
/// multipart feature); returns the status and the JSON answer.
pub async fn upload_file(s: &TestServer, filename: &str, bytes: &[u8]) -> (u16, Value) {
    const B: &str = "boresim-common-boundary";
    let mut body = format!(
        "--{B}\r\nContent-Disposition: form-data; name=\"file\"; filename=\"{filename}\"\r\nContent-Type: \
         application/octet-stream\r\n\r\n"
    )
    .into_bytes();
    body.extend_from_slice(bytes);
    body.extend_from_slice(format!("\r\n--{B}--\r\n").as_bytes());
    let r = s
        .client
        .post(s.url("/v1/uploads"))
        .header("content-type", format!("multipart/form-data; boundary={B}"))
        .body(body)
        .send()
        .await
        .expect("request");
    let status = r.status().as_u16();
    (status, r.json().await.expect("JSON"))
}
