//! The durable job queue and result store: one async [`Store`] trait, two implementations
//! ([`sqlite::SqliteStore`], the embedded default, and [`postgres::PgStore`], for scale-out).
//!
//! Why a hand-written queue instead of apalis: we need per-job progress, cooperative cancel, canonical-hash
//! de-duplication, split jobs whose parts persist and merge, and resumable maps, all in our own tables. A queue
//! library would own only the claim and the lease (two SQL statements here) while bringing its own pitfalls (seen
//! when apalis was evaluated for this project): a `_sqlx_migrations` table shared with ours, worker names that must
//! be unique per process, queues named after Rust type names.
//!
//! The model (both backends; see `migrations/`):
//! * `jobs`: one row per accepted job — canonical input, its SHA-256, status, progress, lease, result (gzip when
//!   large), error. A job that is not split is the unit a worker claims.
//! * `job_parts`: one row per part of a split job (`jobs::parts(spec) > 1`). Workers claim parts one at a time
//!   with a lease; a finished part stores its result and is never recomputed. When the last part is done the job
//!   becomes claimable as a *merge* unit, which loads the parts in index order and stores the merged result.
//! * Claims set `lease_owner`/`lease_expires_at`; workers renew leases with heartbeats (which also carry progress
//!   and read the cancel flag); an expired lease returns the job or part to the queue (`requeue_expired`).
//!
//! Timestamps are milliseconds since the Unix epoch (`BIGINT`): SQLite takes them from this machine's clock (in SQL,
//! `unixepoch('now', 'subsec')`, or in Rust, the same clock: the database is embedded), PostgreSQL from the database's
//! clock, so that worker hosts with skewed clocks still agree on lease expiry.
//!
//! The logic both backends share is written once (`shared.rs`, `store_impl!`); each backend keeps only its pools,
//! its write transaction, submission and the claim.

/// `SELECT <the columns of JobRow> FROM jobs <rest>`, for both backends.
macro_rules! select_jobs {
    ($rest:literal) => {
        concat!(
            "SELECT id, kind, status, progress, parts_total, parts_done, cancel_requested, input_sha256, ",
            "solver_version, attempts, created_at, started_at, finished_at, error FROM jobs ",
            $rest
        )
    };
}

#[macro_use]
mod shared;
pub mod postgres;
pub mod sqlite;

use std::future::Future;
use std::io::{Read, Write};
use std::pin::Pin;
use std::time::Duration;

use uuid::Uuid;

use crate::documents::api::{FailureDetailsDoc, JobErrorCode, JobErrorDoc, JobStatusKind};

/// Errors of the store.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// The database cannot be reached (or timed out handing out a connection): worth a retry.
    #[error("database unavailable: {0}")]
    Unavailable(String),
    /// Any other database error.
    #[error("database error: {0}")]
    Database(String),
    /// A stored value could not be decoded.
    #[error("corrupt stored data: {0}")]
    Corrupt(String),
    #[error("migration failed: {0}")]
    Migration(String),
    #[error("cannot open the database: {0}")]
    Open(String),
}

impl From<sqlx::Error> for StoreError {
    fn from(e: sqlx::Error) -> Self {
        match e {
            sqlx::Error::PoolTimedOut | sqlx::Error::PoolClosed | sqlx::Error::Io(_) => {
                StoreError::Unavailable(e.to_string())
            }
            other => StoreError::Database(other.to_string()),
        }
    }
}

/// A boxed future of a store operation (the trait is used as `dyn Store`).
pub type StoreFuture<'a, T> = Pin<Box<dyn Future<Output = Result<T, StoreError>> + Send + 'a>>;

/// Which database a store uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    Sqlite,
    Postgres,
}

impl Backend {
    pub fn as_str(self) -> &'static str {
        match self {
            Backend::Sqlite => "sqlite",
            Backend::Postgres => "postgres",
        }
    }
}

/// Results larger than this are stored gzip-compressed.
pub const COMPRESS_ABOVE_BYTES: usize = 8 * 1024;

/// A stored JSON document (a result or a part result), compressed when large.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredBlob {
    pub bytes: Vec<u8>,
    pub gzip: bool,
}

impl StoredBlob {
    /// Wrap JSON bytes, compressing them when they are large.
    pub fn encode(json: Vec<u8>) -> Self {
        if json.len() <= COMPRESS_ABOVE_BYTES {
            return StoredBlob { bytes: json, gzip: false };
        }
        let mut enc = flate2::write::GzEncoder::new(Vec::with_capacity(json.len() / 4), flate2::Compression::fast());
        match enc.write_all(&json).and_then(|()| enc.finish()) {
            Ok(bytes) => StoredBlob { bytes, gzip: true },
            // compressing into memory cannot fail short of allocation failure; store uncompressed then
            Err(_) => StoredBlob { bytes: json, gzip: false },
        }
    }

    /// The JSON bytes.
    pub fn decode(self) -> Result<Vec<u8>, StoreError> {
        if !self.gzip {
            return Ok(self.bytes);
        }
        let mut out = Vec::with_capacity(self.bytes.len() * 4);
        flate2::read::GzDecoder::new(&self.bytes[..])
            .read_to_end(&mut out)
            .map_err(|e| StoreError::Corrupt(format!("gzip: {e}")))?;
        Ok(out)
    }

    pub(crate) fn encoding(&self) -> &'static str {
        if self.gzip { "gzip" } else { "identity" }
    }

    pub(crate) fn from_db(bytes: Vec<u8>, encoding: &str) -> Result<Self, StoreError> {
        match encoding {
            "gzip" => Ok(StoredBlob { bytes, gzip: true }),
            "identity" => Ok(StoredBlob { bytes, gzip: false }),
            other => Err(StoreError::Corrupt(format!("unknown result encoding {other:?}"))),
        }
    }
}

/// A job to insert.
#[derive(Debug, Clone)]
pub struct NewJob {
    pub id: Uuid,
    pub kind: String,
    /// Canonical JSON of the job document.
    pub input: String,
    /// SHA-256 (hex) of `input`.
    pub input_sha256: String,
    pub parts_total: u64,
    pub solver_version: String,
}

/// Outcome of [`Store::submit`].
#[derive(Debug, Clone)]
pub enum Submitted {
    /// Inserted (and committed).
    Created(JobRow),
    /// An identical document (same hash and solver version) is queued, running or succeeded: that job.
    Existing(JobRow),
    /// The queue is at its maximum depth; nothing was inserted.
    QueueFull,
}

/// One job as stored.
#[derive(Debug, Clone, PartialEq, sqlx::FromRow)]
pub struct JobRow {
    pub id: String,
    pub kind: String,
    pub status: String,
    pub progress: f64,
    pub parts_total: i64,
    pub parts_done: i64,
    pub cancel_requested: bool,
    pub input_sha256: String,
    pub solver_version: String,
    pub attempts: i64,
    pub created_at: i64,
    pub started_at: Option<i64>,
    pub finished_at: Option<i64>,
    /// JSON of `documents::api::JobErrorDoc`.
    pub error: Option<String>,
}

impl JobRow {
    pub fn status_kind(&self) -> Result<JobStatusKind, StoreError> {
        JobStatusKind::parse(&self.status).ok_or_else(|| StoreError::Corrupt(format!("status {:?}", self.status)))
    }
}

/// Filters and page of [`Store::list`].
#[derive(Debug, Clone, Default)]
pub struct ListQuery {
    pub status: Option<JobStatusKind>,
    pub kind: Option<String>,
    /// Only jobs older than this id (the previous page's last id).
    pub before: Option<Uuid>,
    pub limit: u32,
}

/// Counts for metrics.
#[derive(Debug, Clone, Default)]
pub struct QueueStats {
    pub jobs_by_status: Vec<(JobStatusKind, u64)>,
    pub parts_queued: u64,
    pub parts_running: u64,
}

impl QueueStats {
    pub fn jobs(&self, status: JobStatusKind) -> u64 {
        self.jobs_by_status.iter().find(|(s, _)| *s == status).map_or(0, |(_, n)| *n)
    }
}

/// Database and migration health.
#[derive(Debug, Clone)]
pub struct Readiness {
    pub database: Result<(), String>,
    pub migrations: Result<(), String>,
}

/// Identity and lease terms of a worker process.
#[derive(Debug, Clone)]
pub struct WorkerLease {
    /// Unique per process (host, pid, random).
    pub worker_id: String,
    pub lease: Duration,
    /// Workers only claim jobs accepted for their own solver version (rolling upgrades never mix results).
    pub solver_version: String,
}

impl WorkerLease {
    pub(crate) fn lease_ms(&self) -> i64 {
        i64::try_from(self.lease.as_millis()).unwrap_or(i64::MAX / 4)
    }
}

/// A claimable unit of work.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum UnitKey {
    /// A job that is not split: run it whole.
    Job(Uuid),
    /// Part `index` of a split job.
    Part(Uuid, u64),
    /// All parts of a split job are done: merge them.
    Merge(Uuid),
}

impl UnitKey {
    pub fn job_id(&self) -> Uuid {
        match *self {
            UnitKey::Job(id) | UnitKey::Part(id, _) | UnitKey::Merge(id) => id,
        }
    }
}

/// A claimed unit.
#[derive(Debug, Clone)]
pub struct Claim {
    pub key: UnitKey,
    /// Canonical JSON of the job document.
    pub input: String,
    pub kind: String,
    pub parts_total: u64,
}

/// Heartbeat of one running unit.
#[derive(Debug, Clone, Copy)]
pub struct Beat {
    pub key: UnitKey,
    pub progress: f64,
}

/// Answer to a heartbeat.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeatAck {
    pub key: UnitKey,
    /// The lease is still ours and the unit still wanted (false: stop and discard the work).
    pub alive: bool,
    /// `DELETE /v1/jobs/{id}` was called: stop at the next check.
    pub cancel_requested: bool,
}

/// How a unit ended.
#[derive(Debug, Clone)]
pub enum Outcome {
    /// A whole job or a merge produced the job's result.
    Succeeded(StoredBlob),
    /// A part produced its result.
    PartDone(StoredBlob),
    /// The job failed (JSON of `JobErrorDoc`); for a part, the whole job fails.
    Failed(String),
    /// The unit stopped because the job's cancellation was requested.
    Cancelled,
}

/// What [`Store::complete`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Completion {
    /// Recorded.
    Recorded,
    /// Recorded, and it was the last part: the job is ready to merge.
    LastPart,
    /// The lease was no longer ours (expired and re-queued, or the job ended): nothing was written.
    LeaseLost,
}

/// An uploaded file's metadata (`POST /v1/uploads`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UploadMeta {
    /// Hex SHA-256 of the bytes.
    pub id: String,
    pub filename: String,
    pub size_bytes: i64,
    pub created_at: i64,
}

/// The queue and result store.
pub trait Store: Send + Sync + 'static {
    fn backend(&self) -> Backend;

    /// Database reachable and every embedded migration applied.
    fn readiness(&self) -> StoreFuture<'_, Readiness>;

    /// Insert a job (and its part rows) unless an identical one exists or the queue holds `max_queue` unfinished
    /// jobs. Committed before it returns.
    fn submit<'a>(&'a self, job: &'a NewJob, max_queue: u64) -> StoreFuture<'a, Submitted>;

    fn get(&self, id: Uuid) -> StoreFuture<'_, Option<JobRow>>;

    /// Newest first.
    fn list<'a>(&'a self, q: &'a ListQuery) -> StoreFuture<'a, Vec<JobRow>>;

    /// The stored result of a succeeded job.
    fn result(&self, id: Uuid) -> StoreFuture<'_, Option<StoredBlob>>;

    /// Request cancellation: a queued job (or a split job with no part running) is cancelled at once; a running
    /// one gets its flag set. Returns the row afterwards; finished jobs are returned unchanged.
    fn request_cancel(&self, id: Uuid) -> StoreFuture<'_, Option<JobRow>>;

    fn stats(&self) -> StoreFuture<'_, QueueStats>;

    /// Claim the oldest claimable unit (a merge first, then the older of the next part and the next whole job).
    fn claim<'a>(&'a self, w: &'a WorkerLease) -> StoreFuture<'a, Option<Claim>>;

    /// Renew the leases of running units, store their progress and read their cancel flags.
    fn heartbeat<'a>(&'a self, w: &'a WorkerLease, beats: &'a [Beat]) -> StoreFuture<'a, Vec<BeatAck>>;

    /// Record how a unit ended (only if its lease is still ours).
    fn complete<'a>(&'a self, w: &'a WorkerLease, key: UnitKey, outcome: Outcome) -> StoreFuture<'a, Completion>;

    /// Results of all parts of a job, in index order.
    fn load_parts(&self, id: Uuid) -> StoreFuture<'_, Vec<StoredBlob>>;

    /// Give a unit back to the queue (graceful shutdown): no attempt is counted against it.
    fn release<'a>(&'a self, w: &'a WorkerLease, key: UnitKey) -> StoreFuture<'a, ()>;

    /// Return units whose lease expired to the queue; a unit claimed `max_attempts` times fails its job instead
    /// (a job that kills its worker must not kill every worker in turn). Also settles pending cancellations.
    fn requeue_expired(&self, max_attempts: u32) -> StoreFuture<'_, u64>;

    /// Start-up of the single-process SQLite server: every running unit belonged to a previous process of this
    /// server (which is gone), so re-queue them all without waiting for their leases to expire.
    fn requeue_all_running(&self) -> StoreFuture<'_, u64>;

    /// Store an uploaded file under its content hash `meta.id` unless it is already there. Returns the stored
    /// metadata (the first upload's, for a duplicate) and whether this call created it.
    fn put_upload<'a>(&'a self, meta: &'a UploadMeta, content: &'a [u8]) -> StoreFuture<'a, (UploadMeta, bool)>;

    /// An upload's metadata and bytes.
    fn upload<'a>(&'a self, id: &'a str) -> StoreFuture<'a, Option<(UploadMeta, Vec<u8>)>>;
}

/// Read an upload row's metadata columns.
pub(crate) fn upload_meta_of<R: sqlx::Row>(r: &R) -> UploadMeta
where
    for<'c> &'c str: sqlx::ColumnIndex<R>,
    for<'q> String: sqlx::Decode<'q, R::Database> + sqlx::Type<R::Database>,
    for<'q> i64: sqlx::Decode<'q, R::Database> + sqlx::Type<R::Database>,
{
    UploadMeta {
        id: r.get("id"),
        filename: r.get("filename"),
        size_bytes: r.get("size_bytes"),
        created_at: r.get("created_at"),
    }
}

/// Open the store named by the configuration: a PostgreSQL URL, a `sqlite:` URL, or the default SQLite file.
pub async fn open(database_url: Option<&str>, data_dir: &std::path::Path) -> Result<Box<dyn Store>, StoreError> {
    match database_url {
        Some(url) if url.starts_with("postgres://") || url.starts_with("postgresql://") => {
            Ok(Box::new(postgres::PgStore::connect(url).await?))
        }
        Some(url) if url.starts_with("sqlite:") => {
            let path = url.trim_start_matches("sqlite://").trim_start_matches("sqlite:");
            Ok(Box::new(sqlite::SqliteStore::open(std::path::Path::new(path)).await?))
        }
        Some(other) => Err(StoreError::Open(format!(
            "unsupported database URL {:?}: use postgres://… or sqlite:PATH",
            redact_url(other)
        ))),
        None => {
            std::fs::create_dir_all(data_dir)
                .map_err(|e| StoreError::Open(format!("creating {}: {e}", data_dir.display())))?;
            Ok(Box::new(sqlite::SqliteStore::open(&data_dir.join("boresim.sqlite")).await?))
        }
    }
}

/// A database URL without its password, for logs and errors.
pub fn redact_url(url: &str) -> String {
    match (url.find("://"), url.rfind('@')) {
        (Some(s), Some(at)) if at > s => {
            let creds = &url[s + 3..at];
            let user = creds.split(':').next().unwrap_or("");
            format!("{}{}:***{}", &url[..s + 3], user, &url[at..])
        }
        _ => url.to_owned(),
    }
}

/// Milliseconds since the Unix epoch from this process's clock.
pub(crate) fn now_ms() -> i64 {
    chrono::Utc::now().timestamp_millis()
}

/// The `JobErrorDoc` of a job that lost its worker `max_attempts` times.
pub(crate) fn abandoned_error(max_attempts: u32) -> String {
    let doc = JobErrorDoc {
        code: JobErrorCode::Abandoned,
        message: format!(
            "the job lost its worker {max_attempts} times (crash, kill or lost lease); it is not retried again"
        ),
        errors: Vec::new(),
        details: Some(FailureDetailsDoc::WorkerLost { attempts: max_attempts }),
    };
    serde_json::to_string(&doc).unwrap_or_default()
}

/// A claimed unit from its row.
fn claim(key: UnitKey, kind: String, input: String, parts_total: i64) -> Claim {
    Claim { key, kind, input, parts_total: u64::try_from(parts_total).unwrap_or(1) }
}

/// A part index as the databases store it.
fn idx_i64(idx: u64) -> i64 {
    i64::try_from(idx).unwrap_or(i64::MAX)
}

/// A conditional update on a unit's lease: it counted when it changed one row, else the lease was lost.
fn recorded(rows: u64) -> Completion {
    if rows == 1 { Completion::Recorded } else { Completion::LeaseLost }
}

pub(crate) fn parse_id(s: &str) -> Result<Uuid, StoreError> {
    Uuid::parse_str(s).map_err(|e| StoreError::Corrupt(format!("job id {s:?}: {e}")))
}

pub(crate) fn stats_from(jobs: Vec<(String, i64)>, parts: Vec<(String, i64)>) -> QueueStats {
    let count = |n: i64| u64::try_from(n).unwrap_or(0);
    QueueStats {
        jobs_by_status: jobs.into_iter().filter_map(|(s, n)| JobStatusKind::parse(&s).map(|k| (k, count(n)))).collect(),
        parts_queued: parts.iter().filter(|(s, _)| s == "queued").map(|(_, n)| count(*n)).sum(),
        parts_running: parts.iter().filter(|(s, _)| s == "running").map(|(_, n)| count(*n)).sum(),
    }
}

/// `Ok` when every embedded migration is among the applied versions.
pub(crate) fn missing_migrations(m: &sqlx::migrate::Migrator, applied: &[i64]) -> Result<(), String> {
    let missing: Vec<String> =
        m.iter().filter(|mig| !applied.contains(&mig.version)).map(|mig| mig.version.to_string()).collect();
    if missing.is_empty() { Ok(()) } else { Err(format!("not applied: {}", missing.join(", "))) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blobs_compress_only_when_large_and_round_trip() {
        let small = StoredBlob::encode(b"{\"a\":1}".to_vec());
        assert!(!small.gzip);
        let big_json = format!("[{}]", vec!["1.2345"; 10_000].join(","));
        let big = StoredBlob::encode(big_json.clone().into_bytes());
        assert!(big.gzip && big.bytes.len() < big_json.len() / 4);
        assert_eq!(big.decode().unwrap(), big_json.into_bytes());
    }

    #[test]
    fn urls_are_redacted() {
        assert_eq!(redact_url("postgres://u:secret@h:5432/db"), "postgres://u:***@h:5432/db");
        assert_eq!(redact_url("sqlite:x.db"), "sqlite:x.db");
    }
}
