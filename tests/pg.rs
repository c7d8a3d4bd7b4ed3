//! The integration suite on PostgreSQL, run by `tests/pg/run.sh`, which starts a local cluster and exports
//! `BORESIM_TEST_PG_URL`. Each test gets a fresh schema.
//!
//! Besides the shared cases, the scale-out test: three `boresim worker` **processes** share one frequency sweep
//! through `FOR UPDATE SKIP LOCKED` claims; one is killed with SIGKILL while it holds a part; its lease expires,
//! the part returns to the queue, and the merged result is identical to a single-process run.
//!
//! Why a hand-written harness (`harness = false`): the suite used to be compiled only with a `pg-tests` feature,
//! and any feature change recompiles the crate — a second ~5-minute build in CI for a binary of 93 lines. This
//! binary is built with every `cargo test`; without `BORESIM_TEST_PG_URL` it runs **nothing** and says so (it
//! never reports a test as passed that did not run), with the URL it runs every case, two at a time, each on its
//! own runtime, and prints libtest's `test result:` line, which `tests/pg/run.sh` checks against `--list`.

mod common;

use std::future::Future;
use std::pin::Pin;
use std::process::{Child, Command, ExitCode, Stdio};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use common::cases::long_sweep;
use common::{Backend, TestDb, TestServer, local_result};
use serde_json::{Value, json};

type CaseFuture = Pin<Box<dyn Future<Output = ()>>>;
/// A named case of the suite.
type Case = (&'static str, fn() -> CaseFuture);

/// The shared cases on PostgreSQL, by name.
macro_rules! pg_cases {
    (; $($name:ident),+ $(,)?) => {
        vec![$((stringify!($name), (|| Box::pin(common::cases::$name(Backend::Postgres)) as CaseFuture) as fn() -> CaseFuture)),+]
    };
}

fn cases() -> Vec<Case> {
    let mut c = with_shared_cases!(pg_cases;);
    c.push((
        "three_worker_processes_share_a_sweep_and_survive_a_sigkill",
        (|| Box::pin(three_worker_processes_share_a_sweep_and_survive_a_sigkill()) as CaseFuture) as fn() -> CaseFuture,
    ));
    c
}

fn main() -> ExitCode {
    // libtest's flags (`--test-threads`, `--quiet`, …) are accepted and ignored; other arguments filter by name
    let args: Vec<String> = std::env::args().skip(1).collect();
    let filters: Vec<&String> = args.iter().filter(|a| !a.starts_with('-')).collect();
    let selected: Vec<_> = cases()
        .into_iter()
        .filter(|(n, _)| filters.is_empty() || filters.iter().any(|f| n.contains(f.as_str())))
        .collect();
    if args.iter().any(|a| a == "--list") {
        for (n, _) in &selected {
            println!("{n}: test");
        }
        return ExitCode::SUCCESS;
    }
    if std::env::var_os("BORESIM_TEST_PG_URL").is_none() {
        println!(
            "PostgreSQL suite NOT RUN: BORESIM_TEST_PG_URL is unset ({} tests; tests/pg/run.sh starts a cluster and runs them)",
            selected.len()
        );
        return ExitCode::SUCCESS;
    }
    println!("running {} tests", selected.len());
    let next = AtomicUsize::new(0);
    let failed = Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..2 {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(&(name, case)) = selected.get(i) else { break };
                    // a thread per case, so a panic is that case's failure and nothing else's
                    let outcome = std::thread::spawn(move || {
                        let rt = tokio::runtime::Builder::new_multi_thread()
                            .worker_threads(4)
                            .enable_all()
                            .build()
                            .expect("tokio runtime");
                        rt.block_on(case());
                    })
                    .join();
                    println!("test {name} ... {}", if outcome.is_ok() { "ok" } else { "FAILED" });
                    if outcome.is_err() {
                        failed.lock().unwrap().push(name);
                    }
                }
            });
        }
    });
    let failed = failed.into_inner().unwrap();
    let passed = selected.len() - failed.len();
    if failed.is_empty() {
        println!("test result: ok. {passed} passed; 0 failed");
        ExitCode::SUCCESS
    } else {
        println!("failures: {}", failed.join(", "));
        println!("test result: FAILED. {passed} passed; {} failed", failed.len());
        ExitCode::FAILURE
    }
}

/// A worker process; each serves its `/metrics` on `metrics_port`.
fn worker(url: &str, metrics_port: u16) -> Child {
    Command::new(env!("CARGO_BIN_EXE_boresim"))
        .args(["worker", "--worker-threads", "1", "--lease-secs", "2", "--heartbeat-ms", "200", "--poll-ms", "100"])
        .args(["--database", url, "--metrics-addr", &format!("127.0.0.1:{metrics_port}")])
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("start a worker process")
}

async fn three_worker_processes_share_a_sweep_and_survive_a_sigkill() {
    let db = TestDb::new(Backend::Postgres).await;
    let url = db.url.clone().unwrap();
    // the API server computes nothing itself: all work goes to the worker processes
    let s = TestServer::start(&db, &["--worker-threads", "0"]).await;
    let mut doc = long_sweep();
    doc["frequency_ratio"]["count"] = json!(6); // 18 parts
    let (_, id) = s.submit(&doc).await;
    let ports: Vec<u16> =
        (0..3).map(|_| std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()).collect();
    let mut workers: Vec<Child> = ports.iter().map(|p| worker(&url, *p)).collect();
    let pool = sqlx::PgPool::connect(&url).await.unwrap();
    let victim = workers[0].id();
    // kill worker 0 while it holds a part, after some parts are done (midway), once parts have been seen
    // running under at least two different workers (the union over the polls, not one snapshot)
    let t = Instant::now();
    let mut owners: std::collections::HashSet<String> = Default::default();
    loop {
        let running: Vec<String> = sqlx::query_scalar(
            "SELECT lease_owner FROM job_parts WHERE job_id = $1 AND status = 'running' AND lease_owner IS NOT NULL",
        )
        .bind(&id)
        .fetch_all(&pool)
        .await
        .unwrap();
        owners.extend(running);
        let done: i64 =
            sqlx::query_scalar("SELECT parts_done FROM jobs WHERE id = $1").bind(&id).fetch_one(&pool).await.unwrap();
        let holds: i64 = sqlx::query_scalar(
            "SELECT COUNT(*) FROM job_parts WHERE job_id = $1 AND status = 'running' AND lease_owner LIKE $2",
        )
        .bind(&id)
        .bind(format!("%-{victim}-%"))
        .fetch_one(&pool)
        .await
        .unwrap();
        if done >= 3 && holds > 0 && owners.len() >= 2 {
            break;
        }
        assert!(t.elapsed() < Duration::from_secs(180), "no midway point with worker 0 busy (done {done})");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    workers[0].kill().unwrap(); // SIGKILL
    workers[0].wait().unwrap();
    let job = s.wait_finished(&id).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    let result: Value = s.get_json(&format!("/v1/jobs/{id}/result")).await;
    assert!(result == local_result(&doc), "the merged sweep differs from a single-process run");
    // the surviving workers expose what they computed: part durations of this sweep on their own /metrics
    let mut parts_seen = 0.0;
    for port in &ports[1..] {
        let m = s.client.get(format!("http://127.0.0.1:{port}/metrics")).send().await.unwrap();
        assert_eq!(m.status(), 200);
        let text = m.text().await.unwrap();
        parts_seen += text
            .lines()
            .filter(|l| {
                l.starts_with("boresim_job_duration_seconds_count{")
                    && l.contains("kind=\"frf_sweep\"")
                    && l.contains("unit=\"part\"")
            })
            .filter_map(|l| l.rsplit(' ').next()?.parse::<f64>().ok())
            .sum::<f64>();
        let h = s.client.get(format!("http://127.0.0.1:{port}/healthz")).send().await.unwrap();
        assert_eq!(h.status(), 200);
    }
    assert!(parts_seen >= 1.0, "the surviving workers' /metrics show no sweep part");
    for w in workers.iter_mut().skip(1) {
        w.kill().unwrap();
        w.wait().unwrap();
    }
    pool.close().await;
    s.stop().await;
}
