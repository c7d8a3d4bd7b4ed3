//! Over HTTP: recording uploads (multipart, content-hash ids, limits, checksums) used by `recording_analysis` jobs,
//! bad recordings answered with 422 naming the field, and `POST /v1/safe-depth` (immediate, 202 + job link for an
//! uncached damper, cached answer once the sweep succeeded, 422 for bad cutting data).

use crate::common;

use std::time::{Duration, Instant};

use common::{Backend, TestDb, TestServer, modal_job, upload_file};
use serde_json::{Value, json};
use sha2::{Digest, Sha256};

const BOUNDARY: &str = "boresim-test-boundary-7d3f";

/// A multipart/form-data body built by hand (so that malformed and edge cases are exact).
fn multipart(parts: &[(&str, Option<&str>, &[u8])]) -> Vec<u8> {
    let mut body = Vec::new();
    for (name, filename, bytes) in parts {
        body.extend_from_slice(format!("--{BOUNDARY}\r\n").as_bytes());
        match filename {
            Some(f) => body.extend_from_slice(
                format!(
                    "Content-Disposition: form-data; name=\"{name}\"; filename=\"{f}\"\r\nContent-Type: \
                     application/octet-stream\r\n\r\n"
                )
                .as_bytes(),
            ),
            None => {
                body.extend_from_slice(format!("Content-Disposition: form-data; name=\"{name}\"\r\n\r\n").as_bytes())
            }
        }
        body.extend_from_slice(bytes);
        body.extend_from_slice(b"\r\n");
    }
    body.extend_from_slice(format!("--{BOUNDARY}--\r\n").as_bytes());
    body
}

async fn upload(s: &TestServer, parts: &[(&str, Option<&str>, &[u8])]) -> (u16, Value) {
    let r = s
        .client
        .post(s.url("/v1/uploads"))
        .header("content-type", format!("multipart/form-data; boundary={BOUNDARY}"))
        .body(multipart(parts))
        .send()
        .await
        .expect("request");
    let status = r.status().as_u16();
    let text = r.text().await.unwrap();
    (status, serde_json::from_str(&text).unwrap_or(Value::String(text)))
}

fn sha256_hex(b: &[u8]) -> String {
    Sha256::digest(b).iter().map(|x| format!("{x:02x}")).collect()
}

fn pointers(problem: &Value) -> Vec<String> {
    problem["errors"].as_array().into_iter().flatten().filter_map(|e| e["pointer"].as_str().map(String::from)).collect()
}

fn real(path: &str) -> Vec<u8> {
    std::fs::read(format!("{}/tests/data/real/{path}", env!("CARGO_MANIFEST_DIR"))).expect("real recording")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn uploads_are_content_addressed_limited_and_checked() {
    let db = TestDb::new(Backend::Sqlite).await;
    let s = TestServer::start(&db, &["--upload-limit", "2000000"]).await;
    let lvm = real("steel-cantilever-impulse/timeseries_data.lvm");
    let id = sha256_hex(&lvm);

    let (status, doc) = upload(&s, &[("file", Some("timeseries_data.lvm"), &lvm)]).await;
    assert_eq!(status, 201, "{doc}");
    assert_eq!(doc["id"], json!(id));
    assert_eq!(doc["ref"], json!(format!("upload:{id}")));
    assert_eq!(doc["size_bytes"], json!(lvm.len()));
    assert_eq!(doc["deduplicated"], json!(false));

    // the same bytes again (with the right checksum): stored once, answered 200
    let (status, again) = upload(&s, &[("sha256", None, id.as_bytes()), ("file", Some("copy.lvm"), &lvm)]).await;
    assert_eq!(status, 200, "{again}");
    assert_eq!(again["deduplicated"], json!(true));
    assert_eq!(again["filename"], json!("timeseries_data.lvm"), "the first upload's name is kept");
    let meta = s.get_json(&format!("/v1/uploads/{id}")).await;
    assert_eq!(meta["size_bytes"], json!(lvm.len()));

    // a checksum that does not match the bytes
    let wrong = "0".repeat(64);
    let (status, p) = upload(&s, &[("file", Some("x.csv"), b"t,a\n0,1\n"), ("sha256", None, wrong.as_bytes())]).await;
    assert_eq!(status, 422, "{p}");
    assert_eq!(pointers(&p), vec!["/sha256"]);
    assert!(p["detail"].as_str().unwrap().contains("checksum mismatch"), "{p}");
    // empty file, no file part, unknown part
    let (status, p) = upload(&s, &[("file", Some("empty.csv"), b"")]).await;
    assert_eq!((status, pointers(&p)), (422, vec!["/file".to_string()]), "{p}");
    let (status, p) = upload(&s, &[("sha256", None, id.as_bytes())]).await;
    assert_eq!((status, pointers(&p)), (422, vec!["/file".to_string()]), "{p}");
    let (status, p) = upload(&s, &[("file", Some("a.csv"), b"1"), ("comment", None, b"hi")]).await;
    assert_eq!((status, pointers(&p)), (422, vec!["/comment".to_string()]), "{p}");
    // beyond the upload limit (2 MB here): 413, nothing stored
    let big = vec![b'1'; 2_000_001];
    let (status, p) = upload(&s, &[("file", Some("big.csv"), &big)]).await;
    assert_eq!(status, 413, "{p}");
    let r = s.get(&format!("/v1/uploads/{}", sha256_hex(&big))).await;
    assert_eq!(r.status().as_u16(), 404);
    // not multipart: 415 problem; a bad id: 400 naming the parameter
    let r = s.post_json("/v1/uploads", &json!({"file": "x"})).await;
    assert_eq!(r.status().as_u16(), 415);
    assert_eq!(r.headers()["content-type"], "application/problem+json");
    let r = s.get("/v1/uploads/not-a-hash").await;
    assert_eq!(r.status().as_u16(), 400);

    // a recording_analysis job over REST on the upload: the steel cantilever's first modes
    let mut manifest: Value = serde_json::from_slice(&real("steel-cantilever-impulse/manifest.json")).unwrap();
    manifest["kind"] = json!("recording_analysis");
    manifest["recordings"][0]["file"] = json!(format!("upload:{id}"));
    let (status, job) = s.submit(&manifest).await;
    assert_eq!(status, 202);
    let done = s.wait_finished(&job).await;
    assert_eq!(done["status"], json!("succeeded"), "{done}");
    let result = s.get_json(&format!("/v1/jobs/{job}/result")).await;
    let f1 = result.pointer("/recordings/0/modes/0/frequency_hz/value").and_then(Value::as_f64);
    let f1 =
        f1.unwrap_or_else(|| panic!("no first mode in {}", &result.to_string()[..2000.min(result.to_string().len())]));
    assert!((f1 - 6.62).abs() / 6.62 < 0.01, "steel cantilever mode 1 {f1} Hz (documented 6.62)");
    // the service refuses paths and unknown uploads, naming the field
    for (file, says) in [
        ("timeseries_data.lvm".to_string(), "POST /v1/uploads"),
        (format!("upload:{}", "a".repeat(64)), "no upload with id"),
    ] {
        let mut m = manifest.clone();
        m["recordings"][0]["file"] = json!(file);
        let r = s.post_json("/v1/jobs", &m).await;
        assert_eq!(r.status().as_u16(), 422);
        let p: Value = r.json().await.unwrap();
        assert_eq!(pointers(&p), vec!["/recordings/0/file"], "{p}");
        assert!(p["detail"].as_str().unwrap().contains(says), "{p}");
    }
    s.stop().await;
}

/// Bad recordings sent over REST: each a 422 whose error names the recording (and says what is wrong).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_recordings_over_rest_are_422_naming_the_problem() {
    let db = TestDb::new(Backend::Sqlite).await;
    let s = TestServer::start(&db, &[]).await;
    let csv_job = |file: &str, extra: Value| {
        let mut rec = json!({"file": file, "format": "csv", "time_column": "t",
            "channels": [{"column": "a", "quantity": "acceleration", "unit": "m/s^2"}]});
        for (k, v) in extra.as_object().unwrap() {
            rec[k] = v.clone();
        }
        json!({"kind": "recording_analysis", "recordings": [rec], "options": {"kind": "free_decay"}})
    };
    let cases: Vec<(&str, Vec<u8>, Value, &str)> = vec![
        ("nan", b"t,a\n0,1\n0.001,NaN\n0.002,1\n".to_vec(), json!({}), "value is nan"),
        (
            "non-monotonic time",
            b"t,a\n0,1\n0.002,2\n0.001,1\n0.003,0\n".to_vec(),
            json!({}),
            "time stamps must strictly increase",
        ),
        ("missing column", b"t,b\n0,1\n0.001,2\n".to_vec(), json!({}), "column 'a' not found"),
        (
            "wrong unit",
            b"t,a\n0,1\n0.001,2\n".to_vec(),
            json!({"channels": [{"column": "a", "quantity": "acceleration", "unit": "furlong"}]}),
            "unknown unit",
        ),
        ("unsupported format", b"t,a\n0,1\n".to_vec(), json!({"format": "xlsx"}), "unsupported format"),
        ("not numbers", b"t,a\n0,x\n0.001,y\n".to_vec(), json!({}), "is not a number"),
    ];
    for (what, bytes, extra, says) in cases {
        let (status, up) = upload(&s, &[("file", Some("rec.csv"), &bytes)]).await;
        assert!(status == 201 || status == 200, "{what}: upload {status} {up}");
        let job = csv_job(up["ref"].as_str().unwrap(), extra);
        let r = s.post_json("/v1/jobs", &job).await;
        let status = r.status().as_u16();
        let p: Value = r.json().await.unwrap();
        assert_eq!(status, 422, "{what}: {p}");
        let ptrs = pointers(&p);
        assert!(ptrs.iter().all(|q| q.starts_with("/recordings/0")), "{what}: pointers {ptrs:?}");
        let detail = p["detail"].as_str().unwrap().to_lowercase();
        assert!(detail.contains(says), "{what}: {detail:?} should mention {says:?}");
    }
    s.stop().await;
}

fn safe_depth_standard() -> Value {
    let path = format!("{}/examples/thesis/safe_depth_ld7_standard.json", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn safe_depth_damper() -> Value {
    let path = format!("{}/examples/thesis/safe_depth_ld7_impact_damper.json", env!("CARGO_MANIFEST_DIR"));
    let mut d: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    // a short sweep (test size): the mechanism, not the converged ζ_eq, is under test here
    d["damper_sweep"] = json!({"frequency_ratio": {"from": 0.9, "to": 1.1, "count": 5}, "ensemble": 1,
        "simulation": {"transient_periods": 20, "measured_periods": 30}});
    d
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn safe_depth_answers_caches_the_damper_and_names_bad_cutting_data() {
    let db = TestDb::new(Backend::Sqlite).await;
    let s = TestServer::start(&db, &[]).await;

    // standard bar: immediate answer, the same numbers as the library
    let req = safe_depth_standard();
    let r = s.post_json("/v1/safe-depth", &req).await;
    assert_eq!(r.status().as_u16(), 200);
    let std_doc: Value = r.json().await.unwrap();
    let sd = std_doc["safe_depth_m"].as_f64().unwrap();
    let lim = std_doc["limit_depth_m"].as_f64().unwrap();
    assert!(sd > 0.0 && (sd - lim / 1.5).abs() <= 1e-12 * lim, "{std_doc}");
    assert!(std_doc["min_depth_m"].as_f64().unwrap() <= lim * (1.0 + 1e-12));

    // bad cutting data: 422 naming the field
    for (field, value, pointer) in [
        ("specific_cutting_force_n_m2", json!(0.0), "/cutting/specific_cutting_force_n_m2"),
        ("specific_cutting_force_n_m2", json!(-2e9), "/cutting/specific_cutting_force_n_m2"),
        ("safety_factor", json!(-1.0), "/cutting/safety_factor"),
    ] {
        let mut bad = req.clone();
        bad["cutting"][field] = value;
        let r = s.post_json("/v1/safe-depth", &bad).await;
        assert_eq!(r.status().as_u16(), 422, "{field}");
        let p: Value = r.json().await.unwrap();
        assert_eq!(pointers(&p), vec![pointer], "{p}");
    }
    let mut bad = req.clone();
    bad["cutting"] = json!({"specific_cutting_force_n_m2": 2e9, "spindle_speed_rpm": 9000, "safety_factor": 1.5});
    let r = s.post_json("/v1/safe-depth", &bad).await;
    assert_eq!(r.status().as_u16(), 422, "rpm outside the search range");
    let p: Value = r.json().await.unwrap();
    assert_eq!(pointers(&p), vec!["/cutting/spindle_speed_rpm"], "{p}");

    // impact damper, ζ_eq unknown: 202 with the sweep job's link; asking again while it runs gives the same job
    let id_req = safe_depth_damper();
    let r = s.post_json("/v1/safe-depth", &id_req).await;
    assert_eq!(r.status().as_u16(), 202);
    let location = r.headers()["location"].to_str().unwrap().to_owned();
    assert!(r.headers().contains_key("retry-after"));
    let pending: Value = r.json().await.unwrap();
    assert_eq!(pending["job"]["kind"], json!("frf_sweep"), "{pending}");
    let job = pending["job"]["id"].as_str().unwrap().to_owned();
    assert_eq!(location, format!("/v1/jobs/{job}"));
    let done = s.wait_finished(&job).await;
    assert_eq!(done["status"], json!("succeeded"), "{done}");
    let sweep = s.get_json(&format!("/v1/jobs/{job}/result")).await;
    let zeta = sweep["peak"]["zeta_eq"].as_f64().unwrap();
    // the plot route: the sweep's own plot, a plot it does not have, an unknown job and a bad name
    let r = s.get(&format!("/v1/jobs/{job}/plots/frf")).await;
    assert_eq!(r.status().as_u16(), 200);
    assert!(r.text().await.unwrap().contains("<svg"));
    let r = s.get(&format!("/v1/jobs/{job}/plots/lobes")).await;
    assert_eq!(r.status().as_u16(), 404);
    assert!(r.text().await.unwrap().contains("frf"), "the 404 lists the plots the result has");
    assert_eq!(s.get("/v1/jobs/01a27007-8937-743c-9beb-1d58f9c54b6c/plots/frf").await.status().as_u16(), 404);
    assert_eq!(s.get(&format!("/v1/jobs/{job}/plots/Bad-Name")).await.status().as_u16(), 400);

    // now cached: 200 with the sweep's ζ_eq in mode 1, no new job
    let r = s.post_json("/v1/safe-depth", &id_req).await;
    assert_eq!(r.status().as_u16(), 200);
    let id_doc: Value = r.json().await.unwrap();
    assert_eq!(id_doc["zeta_eq"].as_f64(), Some(zeta), "{id_doc}");
    assert_eq!(id_doc["modes"][0]["damping_ratio"].as_f64(), Some(zeta));
    let jobs = s.get_json("/v1/jobs?kind=frf_sweep").await;
    assert_eq!(jobs["jobs"].as_array().unwrap().len(), 1, "the cached request queued nothing");

    // latency of cached requests (printed for the README; not asserted: timing is not a test)
    let mut ms = Vec::new();
    for _ in 0..60 {
        let t = Instant::now();
        let r = s.post_json("/v1/safe-depth", &id_req).await;
        assert_eq!(r.status().as_u16(), 200);
        let _ = r.bytes().await.unwrap();
        ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    ms.sort_by(f64::total_cmp);
    println!(
        "cached POST /v1/safe-depth (test profile, this machine): p50 {:.1} ms, p99 {:.1} ms over {} requests",
        ms[ms.len() / 2],
        ms[(ms.len() * 99).div_ceil(100) - 1],
        ms.len()
    );
    s.stop().await;
}

/// Issue 14 item 2 / issue 15 item 4: the default damper sweep is a peak search (one part, rounds of parallel
/// runs), and the answer rests on its safe-side ζ_eq — the one at the upper 95 % bound of the located peak gain —
/// and says so. Short runs (test size): the flow and the choice of ζ are under test, not its converged value.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_default_damper_sweep_is_a_peak_search_read_on_the_safe_side() {
    let db = TestDb::new(Backend::Sqlite).await;
    let s = TestServer::start(&db, &[]).await;
    let mut req = safe_depth_damper();
    req["damper_sweep"] = json!({"peak_search": {"from": 0.9, "to": 1.1, "coarse_points": 3, "resolution": 0.05},
        "ensemble": 3, "simulation": {"transient_periods": 20, "measured_periods": 30}});
    // a bad search setting is a 422 under /damper_sweep, before anything is queued
    let mut bad = req.clone();
    bad["damper_sweep"]["peak_search"]["resolution"] = json!(0.5);
    let r = s.post_json("/v1/safe-depth", &bad).await;
    assert_eq!(r.status().as_u16(), 422);
    let p: Value = r.json().await.unwrap();
    assert_eq!(pointers(&p), vec!["/damper_sweep/peak_search/resolution"], "{p}");
    let mut both = req.clone();
    both["damper_sweep"]["frequency_ratio"] = json!({"from": 0.9, "to": 1.1, "count": 5});
    let r = s.post_json("/v1/safe-depth", &both).await;
    assert_eq!(r.status().as_u16(), 422, "a grid and a search at once");

    let r = s.post_json("/v1/safe-depth", &req).await;
    assert_eq!(r.status().as_u16(), 202);
    let pending: Value = r.json().await.unwrap();
    assert_eq!(pending["job"]["parts"]["total"].as_u64(), Some(1), "a search is one part: {pending}");
    let job = pending["job"]["id"].as_str().unwrap().to_owned();
    let done = s.wait_finished(&job).await;
    assert_eq!(done["status"], json!("succeeded"), "{done}");
    let sweep = s.get_json(&format!("/v1/jobs/{job}/result")).await;
    assert_eq!(sweep["peak"]["method"], json!("located_max"), "{}", sweep["peak"]);
    let search = &sweep["peak_search"];
    let (z, z_safe) = (sweep["peak"]["zeta_eq"].as_f64().unwrap(), search["zeta_eq_safe"].as_f64().unwrap());
    assert!(z_safe > 0.0 && z_safe <= z, "safe side: {z_safe} vs {z}");
    assert!(search["runs"].as_u64().unwrap() >= 6, "{search}");
    assert!(sweep["sdof_fit"]["zeta_eq"].as_f64().is_some(), "the SDOF fit stays beside it");
    // points sorted, every member counted
    let pts = sweep["points"].as_array().unwrap();
    let ratios: Vec<f64> = pts.iter().map(|p| p["frequency_ratio"].as_f64().unwrap()).collect();
    assert!(ratios.windows(2).all(|w| w[0] < w[1]), "{ratios:?}");
    let members: u64 = pts.iter().map(|p| p["gain"]["n"].as_u64().unwrap()).sum();
    assert_eq!(members, search["runs"].as_u64().unwrap());

    let r = s.post_json("/v1/safe-depth", &req).await;
    assert_eq!(r.status().as_u16(), 200);
    let doc: Value = r.json().await.unwrap();
    assert_eq!(doc["zeta_eq"].as_f64(), Some(z_safe), "{doc}");
    assert_eq!(doc["zeta_eq_basis"], json!("peak_search_upper_95"));
    assert_eq!(doc["modes"][0]["damping_ratio"].as_f64(), Some(z_safe));
    s.stop().await;
}

/// Issue 12: with read keys set, listing jobs, a job, its result and an upload's metadata need a read key (or
/// the write key); a read key does not write; health, metrics and the OpenAPI document stay open.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn read_keys_guard_jobs_results_and_uploads() {
    let db = TestDb::new(Backend::Sqlite).await;
    let s = TestServer::start(&db, &["--api-keys", "w-key", "--read-keys", "r-one,r-two"]).await;
    let get = |path: String, key: Option<&'static str>| {
        let mut r = s.client.get(s.url(&path));
        if let Some(k) = key {
            r = r.header("authorization", format!("Bearer {k}"));
        }
        r.send()
    };
    // a job and an upload to read, submitted with the write key
    let r = s
        .client
        .post(s.url("/v1/jobs"))
        .header("authorization", "Bearer w-key")
        .json(&modal_job(7))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 202);
    let id = r.json::<Value>().await.unwrap()["job"]["id"].as_str().unwrap().to_owned();
    let lvm = real("steel-cantilever-impulse/timeseries_data.lvm");
    let r = s
        .client
        .post(s.url("/v1/uploads"))
        .header("authorization", "Bearer w-key")
        .header("content-type", format!("multipart/form-data; boundary={BOUNDARY}"))
        .body(multipart(&[("file", Some("timeseries_data.lvm"), &lvm)]))
        .send()
        .await
        .unwrap();
    assert!(r.status().is_success(), "{}", r.status());
    let upload = r.json::<Value>().await.unwrap()["id"].as_str().unwrap().to_owned();
    // wait for the result with a read key
    let t = std::time::Instant::now();
    loop {
        let j: Value = get(format!("/v1/jobs/{id}"), Some("r-two")).await.unwrap().json().await.unwrap();
        if j["status"] == "succeeded" {
            break;
        }
        assert!(t.elapsed() < std::time::Duration::from_secs(60), "{j}");
        tokio::time::sleep(std::time::Duration::from_millis(20)).await;
    }
    for path in [
        "/v1/jobs".to_owned(),
        format!("/v1/jobs/{id}"),
        format!("/v1/jobs/{id}/result"),
        format!("/v1/uploads/{upload}"),
    ] {
        let r = get(path.clone(), None).await.unwrap();
        assert_eq!(r.status(), 401, "{path} without a key");
        assert_eq!(r.headers()["www-authenticate"], "Bearer");
        assert_eq!(get(path.clone(), Some("r-three")).await.unwrap().status(), 401, "{path} with a wrong key");
        assert_eq!(get(path.clone(), Some("r-one")).await.unwrap().status(), 200, "{path} with a read key");
        assert_eq!(get(path.clone(), Some("w-key")).await.unwrap().status(), 200, "{path} with the write key");
    }
    // a read key does not write; health, metrics and the documents stay open
    let r = s.client.post(s.url("/v1/jobs")).header("authorization", "Bearer r-one").json(&modal_job(7)).send();
    assert_eq!(r.await.unwrap().status(), 401);
    for open in ["/healthz", "/metrics", "/openapi.json"] {
        assert_eq!(get(open.to_owned(), None).await.unwrap().status(), 200, "{open}");
    }
    s.stop().await;
}

/// Issue 12: uploads are hashed and recordings parsed and validated off the async threads. The server here shares a
/// single async thread with its client (a current-thread runtime), so a handler doing that work on it would stall
/// every other request until it finished. While a 40 MB recording is uploaded and then validated at submission
/// (each taking far longer than a `/healthz` round trip), `/healthz` is polled: it must keep answering during both,
/// and during the submission never wait as long as the parsing takes (checked to fail with the parse moved back
/// onto the async thread).
#[tokio::test(flavor = "current_thread")]
async fn healthz_answers_while_a_large_upload_is_hashed_and_parsed() {
    use std::fmt::Write as _;
    let db = TestDb::new(Backend::Sqlite).await;
    // no job workers: the queued analysis is not the point, only the request path is
    let s = TestServer::start(&db, &["--worker-threads", "0"]).await;
    // a hammer record at 51.2 kHz, 40 s: a 0.2 ms half-sine hit of 100 N and a decaying 900 Hz response
    let fs = 51_200.0;
    let mut csv = String::from("time_s,force_N,accel_m_s2\n");
    for i in 0..2_048_000usize {
        let t = i as f64 / fs;
        let f =
            if (0.01..0.0102).contains(&t) { 100.0 * (std::f64::consts::PI * (t - 0.01) / 2e-4).sin() } else { 0.0 };
        let tau = (t - 0.01).max(0.0);
        let a = if t >= 0.01 { 50.0 * (-0.005 * 2.0 * std::f64::consts::PI * 900.0 * tau).exp() } else { 0.0 }
            * (2.0 * std::f64::consts::PI * 900.0 * tau).sin();
        writeln!(csv, "{t:.6},{f:.4},{a:.4}").unwrap();
    }
    let bytes = csv.into_bytes();
    assert!(bytes.len() > 40_000_000, "{} bytes", bytes.len());
    // polls /healthz until `done` is set; returns how many 200s came back meanwhile and the longest wait for one
    let poll = |done: std::sync::Arc<std::sync::atomic::AtomicBool>| {
        let (client, url) = (s.client.clone(), s.url("/healthz"));
        async move {
            let (mut ok, mut last, mut gap) = (0usize, Instant::now(), Duration::ZERO);
            while !done.load(std::sync::atomic::Ordering::SeqCst) {
                if client.get(&url).send().await.is_ok_and(|r| r.status() == 200) {
                    ok += 1;
                    gap = gap.max(last.elapsed());
                    last = Instant::now();
                }
                tokio::time::sleep(Duration::from_millis(5)).await;
            }
            (ok, gap.max(last.elapsed()))
        }
    };
    let done = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let up = {
        let (done, bytes, s) = (done.clone(), &bytes, &s);
        async move {
            let r = upload_file(s, "big.csv", bytes).await;
            done.store(true, std::sync::atomic::Ordering::SeqCst);
            r
        }
    };
    let ((status, doc), during_upload) = tokio::join!(up, poll(done.clone()));
    assert_eq!(status, 201, "{doc}");
    let id = doc["id"].as_str().unwrap().to_owned();
    let job = json!({
        "kind": "recording_analysis",
        "recordings": [{
            "file": format!("upload:{id}"), "format": "csv", "time_column": "time_s",
            "channels": [
                {"column": "force_N", "quantity": "force", "unit": "N"},
                {"column": "accel_m_s2", "quantity": "acceleration", "unit": "m/s2"}
            ]
        }]
    });
    let done = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let t = Instant::now();
    let sub = {
        let (done, job, s) = (done.clone(), &job, &s);
        async move {
            let r = s.post_json("/v1/jobs", job).await;
            done.store(true, std::sync::atomic::Ordering::SeqCst);
            let status = r.status().as_u16();
            (status, r.json::<Value>().await.unwrap())
        }
    };
    let ((status, answer), during_submission) = tokio::join!(sub, poll(done.clone()));
    let submission = t.elapsed();
    assert_eq!(status, 202, "{answer}");
    println!(
        "healthz during the upload: {during_upload:?}; during the {submission:?} submission: {during_submission:?}"
    );
    assert!(during_upload.0 >= 3, "/healthz answered {} times during the upload", during_upload.0);
    // Parsing the recording is most of the submission (measured: 2.0 s of 2.2 s when it was done on the async
    // thread, when /healthz waited 2.0 s for an answer; off it the longest wait was 62 ms of 2.8 s): a wait of a
    // third of the submission means the async thread was blocked.
    let (answers, longest) = during_submission;
    assert!(
        answers >= 3 && longest < submission / 3,
        "/healthz answered {answers} times during the {submission:?} submission that parsed the recording, the \
         longest wait {longest:?}: the request path blocked the async thread"
    );
    s.stop().await;
}
