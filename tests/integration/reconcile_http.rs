//! A `reconcile` job over REST: submitted to `POST /v1/jobs`, it runs on the service's worker and its stored result
//! equals what `boresim run` computes, with the SVG plots in the result's top-level `plots` object, each served as
//! `image/svg+xml` by `GET /v1/jobs/{id}/plots/{name}`. The thesis Table 4 document, restricted to the shear
//! candidate; and the steel cantilever's recording uploaded to `POST /v1/uploads` and referenced by its id.

use crate::common;

use common::{Backend, TestDb, TestServer, local_result, upload_file};
use serde_json::{Value, json};

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn reconcile_runs_over_rest_with_its_plots() {
    let db = TestDb::new(Backend::Sqlite).await;
    let s = TestServer::start(&db, &[]).await;
    let mut doc: Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/reconcile/thesis_table4.json"))
            .unwrap(),
    )
    .unwrap();
    doc["candidates"] = json!(["timoshenko"]);
    let (status, id) = s.submit(&doc).await;
    assert_eq!(status, 202);
    let job = s.wait_finished(&id).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    assert_eq!(job["kind"], "reconcile");
    assert_eq!(job["progress"], 1.0);
    let result: Value = s.get_json(&format!("/v1/jobs/{id}/result")).await;
    assert!(result == local_result(&doc), "the service computes what `boresim run` computes");
    let plots = result["plots"].as_object().unwrap();
    assert!(plots.contains_key("frequency_vs_record"));
    assert!(plots.values().all(|p| p.as_str().unwrap().starts_with("<svg")));
    for (name, svg) in plots {
        let r = s.get(&format!("/v1/jobs/{id}/plots/{name}")).await;
        assert_eq!(r.status(), 200, "plot {name}");
        assert_eq!(r.headers()["content-type"], "image/svg+xml");
        assert_eq!(r.text().await.unwrap(), svg.as_str().unwrap(), "plot {name} is served as stored");
    }
    let r = s.get(&format!("/v1/jobs/{id}/plots/no_such_plot")).await;
    assert_eq!(r.status(), 404);
    assert!(r.text().await.unwrap().contains("frequency_vs_record"), "the 404 lists the plots there are");

    // a recording path cannot be resolved by the service (paths are for the CLI): 422 naming the field
    let mut steel: Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/reconcile/steel_cantilever.json"))
            .unwrap(),
    )
    .unwrap();
    steel["candidates"] = json!(["timoshenko"]);
    let r = s.post_json("/v1/jobs", &steel).await;
    assert_eq!(r.status(), 422);
    let body: Value = r.json().await.unwrap();
    assert!(body.to_string().contains("/records/0/recording/file"), "{body}");

    // the same recording uploaded and referenced by id: the job runs over REST and serves its plots
    let lvm = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/real/steel-cantilever-impulse/timeseries_data.lvm"
    ))
    .unwrap();
    let (status, up) = upload_file(&s, "timeseries_data.lvm", &lvm).await;
    assert_eq!(status, 201, "{up}");
    steel["records"][0]["recording"]["file"] = up["ref"].clone();
    let (status, id) = s.submit(&steel).await;
    assert_eq!(status, 202);
    let job = s.wait_finished(&id).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    let result: Value = s.get_json(&format!("/v1/jobs/{id}/result")).await;
    let name = result["plots"].as_object().unwrap().keys().next().unwrap().clone();
    let r = s.get(&format!("/v1/jobs/{id}/plots/{name}")).await;
    assert_eq!(r.status(), 200);
    assert!(r.text().await.unwrap().starts_with("<svg"));
    s.stop().await;
}
