//! Configuration of `boresim serve` and `boresim worker`: clap flags, each with a `BORESIM_*` environment fallback.
//!
//! Loaded once in `main` (or built from an argument list in tests with [`ServeArgs::from_args`]) and passed down
//! explicitly. The README's configuration table lists every option; keep the two in step.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use clap::{Args, Parser, ValueEnum};

fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(2, |n| n.get())
}

/// Where the queue and results live.
#[derive(Debug, Clone, Args)]
pub struct StoreArgs {
    /// Directory of the embedded SQLite database (`boresim.sqlite`); created on first start.
    #[arg(long, env = "BORESIM_DATA_DIR", default_value = "./data")]
    pub data_dir: PathBuf,
    /// `postgres://user:password@host:port/db` for scale-out, or `sqlite:PATH`; default: the SQLite file in
    /// `--data-dir`. (Deliberately not `DATABASE_URL`, which would reach sqlx at build time.)
    #[arg(long = "database", env = "BORESIM_DATABASE_URL", hide_env_values = true)]
    pub database_url: Option<String>,
    /// A file holding the database URL (a Docker/Compose or Kubernetes secret), so the password stays out of the
    /// environment and the process list; trailing whitespace is ignored. Conflicts with `--database`.
    #[arg(long = "database-file", env = "BORESIM_DATABASE_URL_FILE", conflicts_with = "database_url")]
    pub database_url_file: Option<PathBuf>,
}

impl StoreArgs {
    /// The database URL: `--database`, else the contents of `--database-file`, else `None` (embedded SQLite).
    pub fn resolved_database_url(&self) -> Result<Option<String>, String> {
        if let Some(url) = &self.database_url {
            return Ok(Some(url.clone()));
        }
        let Some(path) = &self.database_url_file else {
            return Ok(None);
        };
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("reading the database URL file {}: {e}", path.display()))?;
        let url = text.trim();
        if url.is_empty() {
            return Err(format!("the database URL file {} is empty", path.display()));
        }
        Ok(Some(url.to_string()))
    }
}

/// How this process works on the queue.
#[derive(Debug, Clone, Args)]
pub struct WorkerArgs {
    /// Threads of the job pool (rayon), i.e. units computed at once; 0 = no workers in this process (API only).
    #[arg(long, env = "BORESIM_WORKER_THREADS", default_value_t = default_threads())]
    pub worker_threads: usize,
    /// Lease of a claimed job or part [s]: a worker that stops heart-beating loses its work after this long.
    #[arg(long, env = "BORESIM_LEASE_SECS", default_value_t = 30.0)]
    pub lease_secs: f64,
    /// Heartbeat period [ms]: renews leases, writes progress (so at most 1000/heartbeat_ms writes/s per unit)
    /// and reads cancel flags set by other processes.
    #[arg(long, env = "BORESIM_HEARTBEAT_MS", default_value_t = 500)]
    pub heartbeat_ms: u64,
    /// Poll period of an idle worker [ms] (work submitted to this same process wakes it at once).
    #[arg(long, env = "BORESIM_POLL_MS", default_value_t = 500)]
    pub poll_ms: u64,
    /// On SIGTERM/SIGINT, how long running jobs may take to finish before their leases are released [s].
    #[arg(long, env = "BORESIM_SHUTDOWN_GRACE_SECS", default_value_t = 30.0)]
    pub shutdown_grace_secs: f64,
    /// A job or part whose lease expired this many times fails as `abandoned` instead of being retried.
    #[arg(long, env = "BORESIM_MAX_ATTEMPTS", default_value_t = 5)]
    pub max_attempts: u32,
}

impl WorkerArgs {
    pub fn lease(&self) -> Duration {
        Duration::from_secs_f64(self.lease_secs.max(0.1))
    }
    pub fn grace(&self) -> Duration {
        Duration::from_secs_f64(self.shutdown_grace_secs.max(0.0))
    }
}

/// Log line format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LogFormat {
    Text,
    Json,
}

/// `boresim serve`.
#[derive(Debug, Clone, Args)]
pub struct ServeArgs {
    /// Address to listen on (`127.0.0.1:0` picks a free port).
    #[arg(long, env = "BORESIM_ADDR", default_value = "127.0.0.1:8080")]
    pub addr: SocketAddr,
    #[command(flatten)]
    pub store: StoreArgs,
    #[command(flatten)]
    pub worker: WorkerArgs,
    /// Maximum unfinished (queued + running) jobs; beyond it `POST /v1/jobs` answers 429 with Retry-After.
    #[arg(long, env = "BORESIM_MAX_QUEUE", default_value_t = 10_000)]
    pub max_queue: u64,
    /// Comma-separated API keys. When set, POST and DELETE need `Authorization: Bearer <key>`; off by default.
    #[arg(long, env = "BORESIM_API_KEYS", value_delimiter = ',', hide_env_values = true)]
    pub api_keys: Vec<String>,
    /// Comma-separated read keys. When set, reading stored data (GET/HEAD under `/v1/`: jobs, results, plots,
    /// exports, uploads) needs `Authorization: Bearer <key>` with a read key or an API key; off by default.
    #[arg(long, env = "BORESIM_READ_KEYS", value_delimiter = ',', hide_env_values = true)]
    pub read_keys: Vec<String>,
    /// Comma-separated origins allowed by CORS (`*` for any); none by default (no CORS headers).
    #[arg(long, env = "BORESIM_CORS_ORIGINS", value_delimiter = ',')]
    pub cors_origins: Vec<String>,
    /// Largest accepted request body [bytes]; larger ones get 413.
    #[arg(long, env = "BORESIM_BODY_LIMIT", default_value_t = 1 << 20)]
    pub body_limit: usize,
    /// Largest recording file accepted by `POST /v1/uploads` [bytes]; larger ones get 413.
    #[arg(long, env = "BORESIM_UPLOAD_LIMIT", default_value_t = 64 << 20)]
    pub upload_limit: usize,
    /// Time limit of `POST /v1/modal` [s]; beyond it the answer is 504.
    #[arg(long, env = "BORESIM_SYNC_TIMEOUT_SECS", default_value_t = 30.0)]
    pub sync_timeout_secs: f64,
    /// Threads of the pool for synchronous computations (apart from the job pool, so that interactive requests
    /// never wait behind long jobs).
    #[arg(long, env = "BORESIM_SYNC_THREADS", default_value_t = default_threads())]
    pub sync_threads: usize,
    /// Compute budget of one synchronous request [work units ≈ core-ms]; larger jobs get 422 (use /v1/jobs).
    #[arg(long, env = "BORESIM_SYNC_MAX_WORK_UNITS", default_value_t = 1_000.0)]
    pub sync_max_work_units: f64,
    /// Compute budget of one job [work units ≈ core-ms]; larger jobs get 422 naming the field to reduce.
    #[arg(long, env = "BORESIM_MAX_WORK_UNITS", default_value_t = 3.6e7)]
    pub max_work_units: f64,
    /// Most parts one split job may have.
    #[arg(long, env = "BORESIM_MAX_PARTS", default_value_t = 100_000)]
    pub max_parts: usize,
    #[arg(long, env = "BORESIM_LOG_FORMAT", value_enum, default_value_t = LogFormat::Text)]
    pub log_format: LogFormat,
}

impl ServeArgs {
    /// Parse from an argument list (without the program name), with the same env fallbacks as the CLI.
    pub fn from_args<I, T>(args: I) -> Result<Self, clap::Error>
    where
        I: IntoIterator<Item = T>,
        T: Into<std::ffi::OsString> + Clone,
    {
        #[derive(Parser)]
        struct Wrapper {
            #[command(flatten)]
            serve: ServeArgs,
        }
        let argv = std::iter::once(std::ffi::OsString::from("serve")).chain(args.into_iter().map(Into::into));
        Ok(Wrapper::try_parse_from(argv)?.serve)
    }

    pub fn sync_timeout(&self) -> Duration {
        Duration::from_secs_f64(self.sync_timeout_secs.max(0.001))
    }

    /// The configured API keys, without empty entries.
    pub fn keys(&self) -> Vec<String> {
        trimmed(&self.api_keys)
    }

    /// The configured read keys, without empty entries.
    pub fn read_keys(&self) -> Vec<String> {
        trimmed(&self.read_keys)
    }
}

fn trimmed(keys: &[String]) -> Vec<String> {
    keys.iter().map(|k| k.trim().to_owned()).filter(|k| !k.is_empty()).collect()
}

/// `boresim worker`.
#[derive(Debug, Clone, Args)]
pub struct WorkerCmdArgs {
    #[command(flatten)]
    pub store: StoreArgs,
    #[command(flatten)]
    pub worker: WorkerArgs,
    /// Serve `/metrics` (Prometheus: this process's job durations by kind, unit and outcome) and `/healthz` on this
    /// address; off when absent (a worker otherwise serves no HTTP).
    #[arg(long, env = "BORESIM_METRICS_ADDR")]
    pub metrics_addr: Option<SocketAddr>,
    #[arg(long, env = "BORESIM_LOG_FORMAT", value_enum, default_value_t = LogFormat::Text)]
    pub log_format: LogFormat,
}

/// The `/healthz` URL of a server listening on `addr` (`host:port`); an unspecified host (0.0.0.0, [::]) is reached
/// on the loopback address.
pub fn healthz_url(addr: Option<&str>) -> String {
    let addr = addr.map(str::trim).filter(|a| !a.is_empty()).unwrap_or("127.0.0.1:8080");
    let addr = match addr.rsplit_once(':') {
        Some(("0.0.0.0", port)) => format!("127.0.0.1:{port}"),
        Some(("[::]", port)) => format!("[::1]:{port}"),
        _ => addr.to_string(),
    };
    format!("http://{addr}/healthz")
}

/// Install the tracing subscriber (`RUST_LOG` filters; default `info`).
pub fn init_logging(format: LogFormat) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let builder = tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr);
    let _ = match format {
        LogFormat::Json => builder.json().flatten_event(true).with_current_span(true).try_init(),
        LogFormat::Text => builder.try_init(),
    };
}

#[cfg(test)]
mod tests {
    /// The container health check (`boresim healthcheck` without `--url`) follows the address the server was told
    /// to listen on.
    #[test]
    fn the_health_check_follows_boresim_addr() {
        use super::healthz_url;
        assert_eq!(healthz_url(None), "http://127.0.0.1:8080/healthz");
        assert_eq!(healthz_url(Some("0.0.0.0:9000")), "http://127.0.0.1:9000/healthz");
        assert_eq!(healthz_url(Some("[::]:8081")), "http://[::1]:8081/healthz");
        assert_eq!(healthz_url(Some("10.0.0.5:80")), "http://10.0.0.5:80/healthz");
        assert_eq!(healthz_url(Some(" ")), "http://127.0.0.1:8080/healthz");
    }
    use super::*;

    #[test]
    fn defaults_and_flags() {
        let a =
            ServeArgs::from_args(["--addr", "127.0.0.1:0", "--api-keys", "a, b,,", "--worker-threads", "3"]).unwrap();
        assert_eq!(a.addr.port(), 0);
        assert_eq!(a.keys(), vec!["a", "b"]);
        assert_eq!(a.worker.worker_threads, 3);
        assert_eq!(a.store.data_dir, PathBuf::from("./data"));
        assert!(ServeArgs::from_args(["--max-queue", "x"]).is_err());
    }

    /// A secret file holds the URL (with the password) instead of the environment; an empty or missing file is
    /// an error naming the file, and giving both forms is refused.
    #[test]
    fn the_database_url_can_come_from_a_secret_file() {
        let dir = std::env::temp_dir().join(format!("boresim-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("url");
        std::fs::write(&file, "postgres://u:secret@db:5432/b\n").unwrap();
        let path = file.to_str().unwrap();
        let a = ServeArgs::from_args(["--database-file", path]).unwrap();
        assert_eq!(a.store.resolved_database_url().unwrap().as_deref(), Some("postgres://u:secret@db:5432/b"));
        std::fs::write(&file, "  \n").unwrap();
        let e = ServeArgs::from_args(["--database-file", path]).unwrap().store.resolved_database_url().unwrap_err();
        assert!(e.contains("is empty") && e.contains(path), "{e}");
        let missing = dir.join("absent");
        let e = ServeArgs::from_args(["--database-file", missing.to_str().unwrap()])
            .unwrap()
            .store
            .resolved_database_url()
            .unwrap_err();
        assert!(e.contains("absent"), "{e}");
        assert!(ServeArgs::from_args(["--database", "sqlite:x", "--database-file", path]).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
