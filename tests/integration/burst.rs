//! Backpressure under a burst: 1,000 concurrent submissions against a small queue bound. Every request is
//! answered 202 or 429 (nothing else: no 5xx, no timeouts), every 202 job finishes, and the store holds exactly
//! the accepted jobs — none lost, none duplicated.

use crate::common;

use std::collections::HashSet;

use common::{Backend, TestDb, TestServer, modal_job};
use serde_json::Value;

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_burst_of_1000_submissions_is_accepted_or_refused_and_nothing_is_lost() {
    let db = TestDb::new(Backend::Sqlite).await;
    let s = TestServer::start(&db, &["--max-queue", "150"]).await;
    let client = reqwest::Client::builder().pool_max_idle_per_host(1000).build().unwrap();
    let mut tasks = Vec::new();
    for i in 0..1000 {
        let (client, url, doc) = (client.clone(), s.url("/v1/jobs"), modal_job(10_000 + i));
        tasks.push(tokio::spawn(async move {
            let r = client.post(url).json(&doc).send().await.expect("answered");
            let status = r.status().as_u16();
            let body: Value = r.json().await.expect("JSON");
            (status, body)
        }));
    }
    let mut accepted = Vec::new();
    let mut refused = 0;
    for t in tasks {
        let (status, body) = t.await.unwrap();
        match status {
            202 => accepted.push(body["job"]["id"].as_str().unwrap().to_owned()),
            429 => {
                assert_eq!(body["type"], "/problems/queue-full");
                refused += 1;
            }
            other => panic!("unexpected {other}: {body}"),
        }
    }
    println!("burst: {} accepted (202), {refused} refused (429)", accepted.len());
    assert_eq!(accepted.len() + refused, 1000);
    assert!(accepted.len() >= 150, "at least a queue's worth is accepted");
    let unique: HashSet<&String> = accepted.iter().collect();
    assert_eq!(unique.len(), accepted.len(), "no id handed out twice");
    for id in &accepted {
        assert_eq!(s.wait_finished(id).await["status"], "succeeded", "{id}");
    }
    // the store holds exactly the accepted jobs
    let mut stored = HashSet::new();
    let mut cursor: Option<String> = None;
    loop {
        let path = match &cursor {
            Some(c) => format!("/v1/jobs?limit=100&cursor={c}"),
            None => "/v1/jobs?limit=100".into(),
        };
        let page = s.get_json(&path).await;
        for j in page["jobs"].as_array().unwrap() {
            assert!(stored.insert(j["id"].as_str().unwrap().to_owned()), "listed twice");
            assert_eq!(j["attempts"], 1, "computed exactly once");
        }
        match page["next_cursor"].as_str() {
            Some(c) => cursor = Some(c.to_owned()),
            None => break,
        }
    }
    assert_eq!(stored, accepted.into_iter().collect::<HashSet<_>>());
    s.stop().await;
}
