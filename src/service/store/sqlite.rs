//! The embedded SQLite store: one file (WAL, `synchronous=FULL`, busy timeout), for a single server process.
//!
//! All writes go through a pool of exactly one connection, so this process never competes with itself for
//! SQLite's single write lock (no `SQLITE_BUSY` under bursts: writers queue on the pool instead); reads use a
//! separate small pool, which WAL lets run beside the writer. `synchronous=FULL` makes a commit durable on disk
//! before `POST /v1/jobs` answers 202, which is the promise "an accepted job is never lost" (power loss
//! included, not only `kill -9`). Only one server process may use a file: it re-queues every running unit at
//! start-up (see [`Store::requeue_all_running`]); scale-out uses PostgreSQL.

use std::path::Path;
use std::str::FromStr;
use std::time::Duration;

use sqlx::pool::PoolConnection;
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};
use sqlx::{Row, Sqlite, SqliteConnection, SqlitePool, Transaction};
use uuid::Uuid;

use super::{
    Backend, Beat, BeatAck, Claim, Completion, JobRow, ListQuery, NewJob, Outcome, QueueStats, Readiness, Store,
    StoreError, StoreFuture, StoredBlob, Submitted, UnitKey, UploadMeta, WorkerLease, claim, now_ms, parse_id,
};
use crate::documents::api::JobStatusKind;

static MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("./migrations/sqlite");

/// The SQLite store.
pub struct SqliteStore {
    writer: SqlitePool,
    reader: SqlitePool,
}

impl SqliteStore {
    /// Open (creating if needed) the database file and apply the migrations.
    pub async fn open(path: &Path) -> Result<Self, StoreError> {
        let opts = SqliteConnectOptions::from_str("sqlite:")
            .map_err(|e| StoreError::Open(e.to_string()))?
            .filename(path)
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            .synchronous(SqliteSynchronous::Full)
            .busy_timeout(Duration::from_secs(10))
            .foreign_keys(true);
        let writer = SqlitePoolOptions::new()
            .max_connections(1)
            .acquire_timeout(Duration::from_secs(30))
            .connect_with(opts.clone())
            .await
            .map_err(|e| StoreError::Open(format!("{}: {e}", path.display())))?;
        MIGRATOR.run(&writer).await.map_err(|e| StoreError::Migration(e.to_string()))?;
        let reader = SqlitePoolOptions::new()
            .max_connections(4)
            .acquire_timeout(Duration::from_secs(30))
            .connect_with(opts)
            .await
            .map_err(|e| StoreError::Open(format!("{}: {e}", path.display())))?;
        Ok(SqliteStore { writer, reader })
    }
}

impl SqliteStore {
    /// A connection for reads (WAL lets them run beside the writer).
    async fn read(&self) -> Result<PoolConnection<Sqlite>, StoreError> {
        Ok(self.reader.acquire().await?)
    }

    /// A write transaction on the single writer, taking SQLite's write lock at once (`BEGIN IMMEDIATE`), so that
    /// what it reads cannot change before it writes.
    async fn write(&self) -> Result<Transaction<'_, Sqlite>, StoreError> {
        Ok(self.writer.begin_with("BEGIN IMMEDIATE").await?)
    }

    /// Submit: de-duplication, the queue bound and the insert in one write transaction.
    async fn submit_unit(&self, job: &NewJob, max_queue: u64) -> Result<Submitted, StoreError> {
        let now = now_ms();
        let mut tx = self.write().await?;
        let existing = sqlx::query_as::<_, JobRow>(select_jobs!(
            "WHERE input_sha256 = $1 AND solver_version = $2 AND status IN ('queued', 'running', 'succeeded')"
        ))
        .bind(&job.input_sha256)
        .bind(&job.solver_version)
        .fetch_optional(&mut *tx)
        .await?;
        if let Some(row) = existing {
            return Ok(Submitted::Existing(row));
        }
        let depth: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM jobs WHERE status IN ('queued', 'running')")
            .fetch_one(&mut *tx)
            .await?;
        if u64::try_from(depth).unwrap_or(0) >= max_queue {
            return Ok(Submitted::QueueFull);
        }
        let id = job.id.to_string();
        let parts = i64::try_from(job.parts_total).unwrap_or(i64::MAX);
        sqlx::query(
            "INSERT INTO jobs (id, kind, status, input, input_sha256, solver_version, parts_total,
                               created_at, updated_at)
             VALUES ($1, $2, 'queued', $3, $4, $5, $6, $7, $7)",
        )
        .bind(&id)
        .bind(&job.kind)
        .bind(&job.input)
        .bind(&job.input_sha256)
        .bind(&job.solver_version)
        .bind(parts)
        .bind(now)
        .execute(&mut *tx)
        .await?;
        let row = created_row(&mut tx, &id, parts).await?;
        tx.commit().await?;
        Ok(Submitted::Created(row))
    }

    /// Claim the oldest unit (a merge first, then parts and whole jobs in submission order) in one write transaction.
    async fn claim_unit(&self, w: &WorkerLease) -> Result<Option<Claim>, StoreError> {
        let now = now_ms();
        let expires = now.saturating_add(w.lease_ms());
        let mut tx = self.write().await?;
        let merge: Option<(String, String, String, i64)> = sqlx::query_as(
            "UPDATE jobs SET lease_owner = $1, lease_expires_at = $2, attempts = attempts + 1, updated_at = $3
             WHERE id = (SELECT id FROM jobs
                         WHERE status = 'running' AND parts_total > 1 AND parts_done = parts_total
                           AND lease_owner IS NULL AND cancel_requested = FALSE AND solver_version = $4
                         ORDER BY created_at, id LIMIT 1)
             RETURNING id, kind, input, parts_total",
        )
        .bind(&w.worker_id)
        .bind(expires)
        .bind(now)
        .bind(&w.solver_version)
        .fetch_optional(&mut *tx)
        .await?;
        if let Some((id, kind, input, parts)) = merge {
            tx.commit().await?;
            return Ok(Some(claim(UnitKey::Merge(parse_id(&id)?), kind, input, parts)));
        }
        let part: Option<(i64, String, i64)> = sqlx::query_as(
            "SELECT j.created_at, p.job_id, p.idx FROM job_parts p JOIN jobs j ON j.id = p.job_id
             WHERE p.status = 'queued' AND j.status IN ('queued', 'running') AND j.cancel_requested = FALSE
               AND j.solver_version = $1
             ORDER BY j.created_at, j.id, p.idx LIMIT 1",
        )
        .bind(&w.solver_version)
        .fetch_optional(&mut *tx)
        .await?;
        let whole: Option<(i64, String)> = sqlx::query_as(
            "SELECT created_at, id FROM jobs
             WHERE status = 'queued' AND parts_total = 1 AND cancel_requested = FALSE AND solver_version = $1
             ORDER BY created_at, id LIMIT 1",
        )
        .bind(&w.solver_version)
        .fetch_optional(&mut *tx)
        .await?;
        let take_part = match (&part, &whole) {
            (Some(p), Some(j)) => (p.0, &p.1) <= (j.0, &j.1),
            (Some(_), None) => true,
            (None, _) => false,
        };
        let claimed = if take_part {
            let (_, job_id, idx) = part.expect("checked");
            sqlx::query(
                "UPDATE job_parts SET status = 'running', lease_owner = $3, lease_expires_at = $4,
                        attempts = attempts + 1, progress = 0.0
                 WHERE job_id = $1 AND idx = $2",
            )
            .bind(&job_id)
            .bind(idx)
            .bind(&w.worker_id)
            .bind(expires)
            .execute(&mut *tx)
            .await?;
            let (kind, input, parts): (String, String, i64) = sqlx::query_as(
                "UPDATE jobs SET status = 'running', started_at = COALESCE(started_at, $2), updated_at = $2
                 WHERE id = $1 RETURNING kind, input, parts_total",
            )
            .bind(&job_id)
            .bind(now)
            .fetch_one(&mut *tx)
            .await?;
            let idx = u64::try_from(idx).map_err(|_| StoreError::Corrupt("negative part index".into()))?;
            Some(claim(UnitKey::Part(parse_id(&job_id)?, idx), kind, input, parts))
        } else if let Some((_, id)) = whole {
            let (kind, input, parts): (String, String, i64) = sqlx::query_as(
                "UPDATE jobs SET status = 'running', lease_owner = $2, lease_expires_at = $3,
                        started_at = COALESCE(started_at, $4), attempts = attempts + 1, updated_at = $4
                 WHERE id = $1 RETURNING kind, input, parts_total",
            )
            .bind(&id)
            .bind(&w.worker_id)
            .bind(expires)
            .bind(now)
            .fetch_one(&mut *tx)
            .await?;
            Some(claim(UnitKey::Job(parse_id(&id)?), kind, input, parts))
        } else {
            None
        };
        tx.commit().await?;
        Ok(claimed)
    }
}

store_impl!(
    store = SqliteStore,
    conn = SqliteConnection,
    backend = Backend::Sqlite,
    now = "CAST(unixepoch('now', 'subsec') * 1000 AS INTEGER)",
    greatest = "MAX",
    lock_part = "",
    insert_parts = "WITH RECURSIVE s(i) AS (SELECT 0 UNION ALL SELECT i + 1 FROM s WHERE i + 1 < $2)
                    INSERT INTO job_parts (job_id, idx, status) SELECT $1, i, 'queued' FROM s"
);
