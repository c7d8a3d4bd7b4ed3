//! Start-up and shutdown of `boresim serve` (and `boresim worker`): store, workers, router, middleware.
//!
//! [`spawn`] is what the binary and the integration tests both call: it opens (and migrates) the store, re-queues
//! what a previous SQLite server left running, starts the in-process worker, binds the address (port 0 picks a
//! free one) and serves until [`Server::shutdown`]. Shutdown is graceful: stop accepting, finish in-flight
//! requests, give running jobs the grace period, then release their leases.

use std::future::Future;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use axum::extract::{DefaultBodyLimit, Request};
use axum::http::{HeaderName, Method, header};
use axum::routing::get;
use tokio::sync::{Semaphore, oneshot};
use tokio::task::JoinHandle;
use tower::ServiceBuilder;
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::compression::CompressionLayer;
use tower_http::cors::{AllowOrigin, CorsLayer};
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::sensitive_headers::SetSensitiveRequestHeadersLayer;
use tower_http::trace::{DefaultOnResponse, TraceLayer};
use utoipa_swagger_ui::{Config, SwaggerUi};

use super::auth::{AccessKeys, ApiKeys, require_key};
use super::config::{ServeArgs, WorkerArgs, WorkerCmdArgs};
use super::extract::BodyLimit;
use super::problem::{add_request_context, method_not_allowed, not_found, panic_response};
use super::routes::{ops, page};
use super::state::{AppState, Limits, StateInner};
use super::store::{self, Backend, Store, StoreError};
use super::worker::{Worker, WorkerOptions, WorkerStartError};
use super::{metrics, openapi};

/// Why the service could not start or stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum ServiceError {
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error(transparent)]
    Worker(#[from] WorkerStartError),
    #[error("cannot listen on {addr}: {source}")]
    Bind { addr: SocketAddr, source: std::io::Error },
    #[error("server error: {0}")]
    Serve(std::io::Error),
    #[error("cannot build the synchronous thread pool: {0}")]
    Pool(String),
    #[error("invalid configuration: {0}")]
    Config(String),
}

/// A running server.
pub struct Server {
    /// The bound address (the real port when the configuration said 0).
    pub addr: SocketAddr,
    shutdown: Option<oneshot::Sender<()>>,
    task: JoinHandle<Result<(), ServiceError>>,
}

impl Server {
    /// Graceful shutdown; returns when the server and its workers have stopped.
    pub async fn shutdown(mut self) -> Result<(), ServiceError> {
        if let Some(tx) = self.shutdown.take() {
            let _ = tx.send(());
        }
        self.task.await.unwrap_or_else(|e| Err(ServiceError::Serve(std::io::Error::other(e))))
    }

    /// Serve until `signal` completes (then shut down gracefully) or the server fails.
    pub async fn run_until(mut self, signal: impl Future<Output = ()>) -> Result<(), ServiceError> {
        tokio::select! {
            () = signal => self.shutdown().await,
            r = &mut self.task => r.unwrap_or_else(|e| Err(ServiceError::Serve(std::io::Error::other(e)))),
        }
    }
}

fn worker_options(w: &WorkerArgs) -> WorkerOptions {
    WorkerOptions {
        threads: w.worker_threads,
        lease: w.lease(),
        heartbeat: Duration::from_millis(w.heartbeat_ms.max(10)),
        poll: Duration::from_millis(w.poll_ms.max(10)),
        max_attempts: w.max_attempts.max(1),
    }
}

/// Start the server described by `args`.
pub async fn spawn(args: ServeArgs) -> Result<Server, ServiceError> {
    if !(args.sync_timeout_secs > 0.0 && args.worker.lease_secs > 0.0) {
        return Err(ServiceError::Config("timeouts and leases must be > 0".into()));
    }
    let database_url = args.store.resolved_database_url().map_err(ServiceError::Config)?;
    let store: Arc<dyn Store> = Arc::from(store::open(database_url.as_deref(), &args.store.data_dir).await?);
    if store.backend() == Backend::Sqlite {
        // this server is the only user of its SQLite file: what is marked running was running in a previous
        // process of it, which is gone (crash, kill -9, power loss)
        let n = store.requeue_all_running().await?;
        if n > 0 {
            tracing::info!(units = n, "re-queued work left running by a previous process");
        }
    }
    let worker = if args.worker.worker_threads > 0 {
        Some(Worker::start(store.clone(), worker_options(&args.worker))?)
    } else {
        None
    };
    let sync_threads = args.sync_threads.max(1);
    let sync_pool = rayon::ThreadPoolBuilder::new()
        .num_threads(sync_threads)
        .thread_name(|i| format!("boresim-sync-{i}"))
        .build()
        .map_err(|e| ServiceError::Pool(e.to_string()))?;
    let state = AppState::new(StateInner {
        store,
        worker: worker.clone(),
        sync_pool,
        sync_slots: Arc::new(Semaphore::new(sync_threads * 4)),
        limits: Limits {
            max_queue: args.max_queue,
            body_limit: args.body_limit,
            upload_limit: args.upload_limit,
            sync_timeout: args.sync_timeout(),
            sync_max_work_units: args.sync_max_work_units,
            max_work_units: args.max_work_units,
            max_parts: args.max_parts,
        },
        metrics: metrics::handle(),
        openapi_json: openapi::document_json(),
    });
    let app = app(state, &args);
    let listener = tokio::net::TcpListener::bind(args.addr)
        .await
        .map_err(|source| ServiceError::Bind { addr: args.addr, source })?;
    let addr = listener.local_addr().map_err(ServiceError::Serve)?;
    tracing::info!(%addr, backend = ?database_url.as_deref().map(store::redact_url), "listening");
    let (tx, rx) = oneshot::channel::<()>();
    let grace = args.worker.grace();
    let task = tokio::spawn(async move {
        let served = axum::serve(listener, app)
            .with_graceful_shutdown(async move {
                let _ = rx.await;
                tracing::info!("shutting down: no new connections; finishing in-flight requests");
            })
            .await;
        if let Some(w) = worker {
            w.shutdown(grace).await;
        }
        tracing::info!("stopped");
        served.map_err(ServiceError::Serve)
    });
    Ok(Server { addr, shutdown: Some(tx), task })
}

/// The router with all middleware.
fn app(state: AppState, args: &ServeArgs) -> Router {
    let limit = state.limits.body_limit;
    let (api, _) = openapi::router();
    let keys = AccessKeys { write: ApiKeys::new(&args.keys()), read: ApiKeys::new(&args.read_keys()) };
    if keys.write.enabled() {
        tracing::info!(keys = args.keys().len(), "API keys required for POST and DELETE");
    }
    if keys.read.enabled() {
        tracing::info!(keys = args.read_keys().len(), "read keys (or API keys) required for GET under /v1/");
    }
    let request_id = HeaderName::from_static("x-request-id");
    let router = api
        .route("/openapi.json", get(ops::openapi_json))
        .route("/", get(page::index))
        .route("/assets/{name}", get(page::asset_named))
        .method_not_allowed_fallback(method_not_allowed)
        .fallback(not_found)
        .with_state(state)
        .merge(SwaggerUi::new("/docs").config(Config::new(["/openapi.json"])));
    let cors = cors_layer(&args.cors_origins);
    // outermost first: ids and redaction before tracing; problem context inside compression (it rewrites bodies)
    router.layer(
        ServiceBuilder::new()
            .layer(SetRequestIdLayer::new(request_id.clone(), MakeRequestUuid))
            .layer(SetSensitiveRequestHeadersLayer::new([header::AUTHORIZATION, header::COOKIE]))
            .layer(
                TraceLayer::new_for_http()
                    .make_span_with(|req: &Request| {
                        let id = req.headers().get("x-request-id").and_then(|v| v.to_str().ok()).unwrap_or("");
                        tracing::info_span!("http", method = %req.method(), path = %req.uri().path(), request_id = %id)
                    })
                    .on_response(DefaultOnResponse::new().level(tracing::Level::INFO)),
            )
            .layer(PropagateRequestIdLayer::new(request_id))
            .layer(CatchPanicLayer::custom(panic_response))
            .layer(CompressionLayer::new())
            .layer(axum::middleware::from_fn(add_request_context))
            .layer(axum::middleware::from_fn(metrics::track_http))
            .option_layer(cors)
            .layer(axum::middleware::from_fn_with_state(keys, require_key))
            .layer(DefaultBodyLimit::max(limit))
            .layer(axum::Extension(BodyLimit(limit))),
    )
}

fn cors_layer(origins: &[String]) -> Option<CorsLayer> {
    let origins: Vec<&str> = origins.iter().map(|s| s.trim()).filter(|s| !s.is_empty()).collect();
    if origins.is_empty() {
        return None;
    }
    let allow = if origins.contains(&"*") {
        AllowOrigin::any()
    } else {
        AllowOrigin::list(origins.iter().filter_map(|o| o.parse().ok()))
    };
    Some(
        CorsLayer::new()
            .allow_origin(allow)
            .allow_methods([Method::GET, Method::POST, Method::DELETE])
            .allow_headers([header::CONTENT_TYPE, header::AUTHORIZATION])
            .expose_headers([header::LOCATION, header::RETRY_AFTER, HeaderName::from_static("x-request-id")]),
    )
}

/// `boresim worker`: compute jobs from a shared PostgreSQL queue until `signal`, then shut down gracefully.
pub async fn run_worker(args: WorkerCmdArgs, signal: impl Future<Output = ()>) -> Result<(), ServiceError> {
    let database_url = args.store.resolved_database_url().map_err(ServiceError::Config)?;
    let store: Arc<dyn Store> = Arc::from(store::open(database_url.as_deref(), &args.store.data_dir).await?);
    if store.backend() != Backend::Postgres {
        return Err(ServiceError::Config(
            "`boresim worker` needs a shared PostgreSQL queue (--database postgres://…); \
             with SQLite, `boresim serve` runs its own workers"
                .into(),
        ));
    }
    if args.worker.worker_threads == 0 {
        return Err(ServiceError::Config("--worker-threads must be at least 1 for a worker process".into()));
    }
    let metrics = match args.metrics_addr {
        Some(addr) => Some(worker_metrics(addr).await?),
        None => None,
    };
    let worker = Worker::start(store, worker_options(&args.worker))?;
    signal.await;
    tracing::info!("shutting down the worker");
    worker.shutdown(args.worker.grace()).await;
    if let Some(m) = metrics {
        m.abort();
    }
    Ok(())
}

/// A worker's own small HTTP listener: `/metrics` (the process-global recorder, where the worker records its job
/// durations) and `/healthz`. The bound address is logged (useful with port 0).
async fn worker_metrics(addr: SocketAddr) -> Result<tokio::task::JoinHandle<()>, ServiceError> {
    use axum::http::{HeaderValue, header};
    use axum::response::IntoResponse;
    let handle = crate::service::metrics::handle();
    let app = axum::Router::new()
        .route(
            "/metrics",
            axum::routing::get(move || {
                let handle = handle.clone();
                async move {
                    let mut resp = handle.render().into_response();
                    resp.headers_mut()
                        .insert(header::CONTENT_TYPE, HeaderValue::from_static("text/plain; version=0.0.4"));
                    resp
                }
            }),
        )
        .route("/healthz", axum::routing::get(crate::service::routes::ops::healthz));
    let listener = tokio::net::TcpListener::bind(addr).await.map_err(|source| ServiceError::Bind { addr, source })?;
    let local = listener.local_addr().map_err(|source| ServiceError::Bind { addr, source })?;
    tracing::info!(addr = %local, "worker metrics on http://{local}/metrics");
    eprintln!("boresim worker: metrics on http://{local}/metrics");
    Ok(tokio::spawn(async move {
        if let Err(e) = axum::serve(listener, app).await {
            tracing::warn!(error = %e, "the worker's metrics listener stopped");
        }
    }))
}

/// Resolves on SIGTERM or SIGINT (Ctrl-C).
pub async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        () = ctrl_c => {}
        () = term => {}
    }
}
