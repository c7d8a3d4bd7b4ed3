//! The PostgreSQL store, for scale-out: any number of `boresim serve` and `boresim worker` processes share it.
//!
//! The same tables and state machine as the SQLite store; the differences are those of a shared database:
//! claims pick rows with `FOR UPDATE SKIP LOCKED`, so concurrent workers never take the same unit and never wait
//! for each other; times come from the database clock (`clock_timestamp()`); nothing is re-queued at start-up
//! (other processes may be alive) — only expired leases return work to the queue.

use std::time::Duration;

use sqlx::pool::PoolConnection;
use sqlx::postgres::{PgConnectOptions, PgPoolOptions};
use sqlx::{PgConnection, PgPool, Postgres, Row, Transaction};
use uuid::Uuid;

use super::{
    Backend, Beat, BeatAck, Claim, Completion, JobRow, ListQuery, NewJob, Outcome, QueueStats, Readiness, Store,
    StoreError, StoreFuture, StoredBlob, Submitted, UnitKey, UploadMeta, WorkerLease, claim, parse_id,
};
use crate::documents::api::JobStatusKind;

static MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("./migrations/postgres");

/// Milliseconds since the epoch from the database clock (a literal for `concat!`; the same as `store_impl!`'s `now`).
macro_rules! now_ms {
    () => {
        "(extract(epoch from clock_timestamp()) * 1000)::bigint"
    };
}

/// The PostgreSQL store.
pub struct PgStore {
    pool: PgPool,
}

impl PgStore {
    /// Connect and apply the migrations (sqlx serialises concurrent migrators with an advisory lock).
    pub async fn connect(url: &str) -> Result<Self, StoreError> {
        let opts: PgConnectOptions =
            url.parse().map_err(|e| StoreError::Open(format!("{}: {e}", super::redact_url(url))))?;
        let pool = PgPoolOptions::new()
            .max_connections(16)
            .acquire_timeout(Duration::from_secs(30))
            .connect_with(opts)
            .await
            .map_err(|e| StoreError::Open(format!("{}: {e}", super::redact_url(url))))?;
        MIGRATOR.run(&pool).await.map_err(|e| StoreError::Migration(e.to_string()))?;
        Ok(PgStore { pool })
    }
}

impl PgStore {
    /// Claim the next whole job, if any (skipping rows other workers are claiming right now).
    async fn claim_whole(&self, w: &WorkerLease) -> Result<Option<Claim>, StoreError> {
        const SQL: &str = concat!(
            "UPDATE jobs SET status = 'running', lease_owner = $1, lease_expires_at = ",
            now_ms!(),
            " + $2, started_at = COALESCE(started_at, ",
            now_ms!(),
            "), attempts = attempts + 1, updated_at = ",
            now_ms!(),
            " WHERE id = (SELECT id FROM jobs
                          WHERE status = 'queued' AND parts_total = 1 AND NOT cancel_requested AND solver_version = $3
                          ORDER BY created_at, id LIMIT 1 FOR UPDATE SKIP LOCKED)
              AND status = 'queued'
             RETURNING id, kind, input, parts_total"
        );
        self.claim_job_row(SQL, w, UnitKey::Job).await
    }

    /// Claim the next part of the oldest split job, if any.
    async fn claim_part(&self, w: &WorkerLease) -> Result<Option<Claim>, StoreError> {
        let mut tx = self.pool.begin().await?;
        let part: Option<(String, i64)> = sqlx::query_as(concat!(
            "UPDATE job_parts SET status = 'running', lease_owner = $1, lease_expires_at = ",
            now_ms!(),
            " + $2, attempts = attempts + 1, progress = 0.0
             WHERE (job_id, idx) = (SELECT p.job_id, p.idx FROM job_parts p JOIN jobs j ON j.id = p.job_id
                                    WHERE p.status = 'queued' AND j.status IN ('queued', 'running')
                                      AND NOT j.cancel_requested AND j.solver_version = $3
                                    ORDER BY j.created_at, j.id, p.idx LIMIT 1 FOR UPDATE OF p SKIP LOCKED)
               AND status = 'queued'
             RETURNING job_id, idx"
        ))
        .bind(&w.worker_id)
        .bind(w.lease_ms())
        .bind(&w.solver_version)
        .fetch_optional(&mut *tx)
        .await?;
        let Some((job_id, idx)) = part else {
            tx.commit().await?;
            return Ok(None);
        };
        sqlx::query(concat!(
            "UPDATE jobs SET status = 'running', started_at = COALESCE(started_at, ",
            now_ms!(),
            "), updated_at = ",
            now_ms!(),
            " WHERE id = $1 AND status = 'queued'"
        ))
        .bind(&job_id)
        .execute(&mut *tx)
        .await?;
        let (kind, input, parts): (String, String, i64) =
            sqlx::query_as("SELECT kind, input, parts_total FROM jobs WHERE id = $1")
                .bind(&job_id)
                .fetch_one(&mut *tx)
                .await?;
        tx.commit().await?;
        let idx = u64::try_from(idx).map_err(|_| StoreError::Corrupt("negative part index".into()))?;
        Ok(Some(claim(UnitKey::Part(parse_id(&job_id)?, idx), kind, input, parts)))
    }

    /// Claim the merge of a split job whose parts are all done, if any.
    async fn claim_merge(&self, w: &WorkerLease) -> Result<Option<Claim>, StoreError> {
        const SQL: &str = concat!(
            "UPDATE jobs SET lease_owner = $1, lease_expires_at = ",
            now_ms!(),
            " + $2, attempts = attempts + 1, updated_at = ",
            now_ms!(),
            " WHERE id = (SELECT id FROM jobs
                          WHERE status = 'running' AND parts_total > 1 AND parts_done = parts_total
                            AND lease_owner IS NULL AND NOT cancel_requested AND solver_version = $3
                          ORDER BY created_at, id LIMIT 1 FOR UPDATE SKIP LOCKED)
              AND lease_owner IS NULL
             RETURNING id, kind, input, parts_total"
        );
        self.claim_job_row(SQL, w, UnitKey::Merge).await
    }

    /// Run a claim statement on `jobs` (binds: worker, lease [ms], solver version; returns the claimed row).
    async fn claim_job_row(
        &self,
        sql: &'static str,
        w: &WorkerLease,
        key: fn(Uuid) -> UnitKey,
    ) -> Result<Option<Claim>, StoreError> {
        let row: Option<(String, String, String, i64)> = sqlx::query_as(sql)
            .bind(&w.worker_id)
            .bind(w.lease_ms())
            .bind(&w.solver_version)
            .fetch_optional(&self.pool)
            .await?;
        row.map(|(id, kind, input, parts)| Ok(claim(key(parse_id(&id)?), kind, input, parts))).transpose()
    }

    /// A connection for reads.
    async fn read(&self) -> Result<PoolConnection<Postgres>, StoreError> {
        Ok(self.pool.acquire().await?)
    }

    /// A write transaction (row locks and conditional updates keep concurrent processes apart).
    async fn write(&self) -> Result<Transaction<'_, Postgres>, StoreError> {
        Ok(self.pool.begin().await?)
    }

    /// Submit: an identical job is returned; otherwise one conditional insert bounded by the queue depth.
    async fn submit_unit<'a>(&'a self, job: &'a NewJob, max_queue: u64) -> Result<Submitted, StoreError> {
        let existing = |c: &'a PgPool| async move {
            sqlx::query_as::<_, JobRow>(select_jobs!(
                "WHERE input_sha256 = $1 AND solver_version = $2 AND status IN ('queued', 'running', 'succeeded')"
            ))
            .bind(&job.input_sha256)
            .bind(&job.solver_version)
            .fetch_optional(c)
            .await
        };
        if let Some(row) = existing(&self.pool).await? {
            return Ok(Submitted::Existing(row));
        }
        let id = job.id.to_string();
        let parts = i64::try_from(job.parts_total).unwrap_or(i64::MAX);
        let mut tx = self.pool.begin().await?;
        // the depth check and the insert are one statement; concurrent submitters may overshoot the limit by
        // the number of in-flight inserts, which a queue bound does not need to be exact about
        let inserted: Option<String> = sqlx::query_scalar(concat!(
            "INSERT INTO jobs (id, kind, status, input, input_sha256, solver_version, parts_total,
                               created_at, updated_at)
             SELECT $1, $2, 'queued', $3, $4, $5, $6, ",
            now_ms!(),
            ", ",
            now_ms!(),
            " WHERE (SELECT COUNT(*) FROM jobs WHERE status IN ('queued', 'running')) < $7
             ON CONFLICT (input_sha256, solver_version) WHERE status IN ('queued', 'running', 'succeeded')
             DO NOTHING RETURNING id"
        ))
        .bind(&id)
        .bind(&job.kind)
        .bind(&job.input)
        .bind(&job.input_sha256)
        .bind(&job.solver_version)
        .bind(parts)
        .bind(i64::try_from(max_queue).unwrap_or(i64::MAX))
        .fetch_optional(&mut *tx)
        .await?;
        if inserted.is_none() {
            tx.rollback().await?;
            // lost a race with an identical submission, or the queue is full
            return Ok(match existing(&self.pool).await? {
                Some(row) => Submitted::Existing(row),
                None => Submitted::QueueFull,
            });
        }
        let row = created_row(&mut tx, &id, parts).await?;
        tx.commit().await?;
        Ok(Submitted::Created(row))
    }

    /// Claim the oldest unit: a merge first, then parts and whole jobs in submission order.
    async fn claim_unit(&self, w: &WorkerLease) -> Result<Option<Claim>, StoreError> {
        if let Some(c) = self.claim_merge(w).await? {
            return Ok(Some(c));
        }
        // FIFO across both kinds of unit: look at the oldest candidate of each (without locking), claim from
        // the older kind first; a lost race just falls through to the other kind
        let part_at: Option<(i64, String)> = sqlx::query_as(
            "SELECT j.created_at, j.id FROM job_parts p JOIN jobs j ON j.id = p.job_id
             WHERE p.status = 'queued' AND j.status IN ('queued', 'running') AND NOT j.cancel_requested
               AND j.solver_version = $1
             ORDER BY j.created_at, j.id LIMIT 1",
        )
        .bind(&w.solver_version)
        .fetch_optional(&self.pool)
        .await?;
        let whole_at: Option<(i64, String)> = sqlx::query_as(
            "SELECT created_at, id FROM jobs
             WHERE status = 'queued' AND parts_total = 1 AND NOT cancel_requested AND solver_version = $1
             ORDER BY created_at, id LIMIT 1",
        )
        .bind(&w.solver_version)
        .fetch_optional(&self.pool)
        .await?;
        let parts_first = match (&part_at, &whole_at) {
            (Some(p), Some(j)) => p <= j,
            (Some(_), None) => true,
            (None, _) => false,
        };
        if parts_first {
            if let Some(c) = self.claim_part(w).await? {
                return Ok(Some(c));
            }
            self.claim_whole(w).await
        } else {
            if let Some(c) = self.claim_whole(w).await? {
                return Ok(Some(c));
            }
            self.claim_part(w).await
        }
    }
}

store_impl!(
    store = PgStore,
    conn = PgConnection,
    backend = Backend::Postgres,
    now = "(extract(epoch from clock_timestamp()) * 1000)::bigint",
    greatest = "GREATEST",
    lock_part = " FOR UPDATE OF p",
    insert_parts = "INSERT INTO job_parts (job_id, idx, status)
                    SELECT $1, i, 'queued' FROM generate_series(0::bigint, $2::bigint - 1) AS i"
);
