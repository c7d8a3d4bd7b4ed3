//! Prometheus metrics: HTTP latencies (middleware here), job durations (recorded by the worker), and gauges of
//! the queue (jobs by status, queue depth) read from the store at scrape time, so they are right for the whole
//! deployment when several processes share one PostgreSQL queue.

use std::sync::OnceLock;
use std::time::Instant;

use axum::extract::{MatchedPath, Request};
use axum::middleware::Next;
use axum::response::Response;
use metrics_exporter_prometheus::{Matcher, PrometheusBuilder, PrometheusHandle};

use super::store::QueueStats;
use crate::documents::api::JobStatusKind;

/// The process-wide recorder (a metrics recorder is global; tests with several servers share it).
pub fn handle() -> PrometheusHandle {
    static HANDLE: OnceLock<PrometheusHandle> = OnceLock::new();
    HANDLE
        .get_or_init(|| {
            let buckets = [0.001, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0, 60.0, 300.0];
            let builder = PrometheusBuilder::new()
                .set_buckets_for_metric(Matcher::Suffix("_seconds".into()), &buckets)
                .expect("static, non-empty bucket list");
            match builder.install_recorder() {
                Ok(h) => h,
                // another recorder is installed (embedding application): render an empty registry of our own
                Err(_) => PrometheusBuilder::new().build_recorder().handle(),
            }
        })
        .clone()
}

/// Middleware: count requests and time them, by method, route template and status.
pub async fn track_http(req: Request, next: Next) -> Response {
    let started = Instant::now();
    let method = req.method().as_str().to_owned();
    let route = req.extensions().get::<MatchedPath>().map_or_else(|| "unmatched".to_owned(), |m| m.as_str().to_owned());
    let resp = next.run(req).await;
    let status = resp.status().as_u16().to_string();
    let labels = [("method", method), ("route", route), ("status", status)];
    metrics::counter!("boresim_http_requests_total", &labels).increment(1);
    metrics::histogram!("boresim_http_request_duration_seconds", &labels).record(started.elapsed().as_secs_f64());
    resp
}

/// Publish the queue gauges from a fresh count.
pub fn set_queue_gauges(stats: &QueueStats) {
    for s in JobStatusKind::ALL {
        metrics::gauge!("boresim_jobs", "status" => s.as_str()).set(stats.jobs(s) as f64);
    }
    let depth = stats.jobs(JobStatusKind::Queued) + stats.parts_queued;
    metrics::gauge!("boresim_queue_depth").set(depth as f64);
    metrics::gauge!("boresim_parts_running").set(stats.parts_running as f64);
}
