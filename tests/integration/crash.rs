//! Durability: the server **process** is killed with SIGKILL while jobs are running, restarted on the same
//! SQLite file, and every job accepted with 202 reaches `succeeded` with the same result as an uninterrupted run
//! (the library's `jobs::run`, which is what an uninterrupted server computes — `tests/integration/http_api.rs` checks that).
//! The first job is a split frequency sweep: parts finished before the kill are kept (the restarted server's
//! count of done parts never goes back) and the merged result equals the uninterrupted one exactly.

use crate::common;

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::{example, local_result, modal_job, slow_modal_job};
use serde_json::Value;

struct Proc {
    child: Child,
    base: String,
}

/// Start `boresim serve` on a free port and read the address it prints.
fn start(data: &std::path::Path, threads: &str) -> Proc {
    let mut child = Command::new(env!("CARGO_BIN_EXE_boresim"))
        .args(["serve", "--addr", "127.0.0.1:0", "--worker-threads", threads, "--heartbeat-ms", "100"])
        .arg("--data-dir")
        .arg(data)
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("start the binary");
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
    let base = line.trim().strip_prefix("boresim listening on ").expect("address line").to_owned();
    Proc { child, base }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn sigkill_while_running_then_restart_finishes_every_accepted_job() {
    let dir = tempfile::tempdir().unwrap();
    let client = reqwest::Client::new();
    let mut p = start(dir.path(), "2");
    // a split sweep first (12 parts of ~0.5 s), slow modal jobs (seconds each), then a batch of quick ones
    let mut sweep = example("frf_sweep_table7_impact_damper");
    sweep["frequency_ratio"]["count"] = serde_json::json!(4);
    sweep["ensemble"] = serde_json::json!(2);
    let mut docs: Vec<Value> = vec![sweep];
    docs.extend((0..3).map(slow_modal_job));
    docs.extend((0..40).map(|i| modal_job(500 + i)));
    let mut ids = Vec::new();
    for d in &docs {
        let r = client.post(format!("{}/v1/jobs", p.base)).json(d).send().await.unwrap();
        assert_eq!(r.status(), 202);
        ids.push(r.json::<Value>().await.unwrap()["job"]["id"].as_str().unwrap().to_owned());
    }
    // wait until the sweep is partly done, then kill -9
    let t = Instant::now();
    let done_at_kill = loop {
        let j: Value = client.get(format!("{}/v1/jobs/{}", p.base, ids[0])).send().await.unwrap().json().await.unwrap();
        let (done, total) = (j["parts"]["done"].as_u64().unwrap(), j["parts"]["total"].as_u64().unwrap());
        if done >= 2 {
            assert!(done < total, "the sweep finished before the kill; make it longer: {j}");
            break done;
        }
        assert!(t.elapsed() < Duration::from_secs(120), "the sweep never progressed: {j}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    p.child.kill().unwrap(); // SIGKILL
    p.child.wait().unwrap();

    let mut p = start(dir.path(), "2");
    let j: Value = client.get(format!("{}/v1/jobs/{}", p.base, ids[0])).send().await.unwrap().json().await.unwrap();
    assert!(j["parts"]["done"].as_u64().unwrap() >= done_at_kill, "finished parts are kept: {j}");
    let mut was_interrupted = false;
    for (doc, id) in docs.iter().zip(&ids) {
        let t = Instant::now();
        let job = loop {
            let j: Value = client.get(format!("{}/v1/jobs/{id}", p.base)).send().await.unwrap().json().await.unwrap();
            if matches!(j["status"].as_str(), Some("succeeded" | "failed" | "cancelled")) {
                break j;
            }
            assert!(t.elapsed() < Duration::from_secs(180), "job {id} did not finish after the restart: {j}");
            tokio::time::sleep(Duration::from_millis(50)).await;
        };
        assert_eq!(job["status"], "succeeded", "{job}");
        was_interrupted |= job["attempts"].as_u64().unwrap() > 1 || job["kind"] == "frf_sweep";
        let result: Value =
            client.get(format!("{}/v1/jobs/{id}/result", p.base)).send().await.unwrap().json().await.unwrap();
        assert!(result == local_result(doc), "job {id}: result differs from an uninterrupted run");
    }
    assert!(was_interrupted, "at least one job was running at the kill and was computed again");
    p.child.kill().unwrap();
    p.child.wait().unwrap();
}
