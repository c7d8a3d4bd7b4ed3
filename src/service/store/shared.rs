//! The store logic both backends share, written once: the [`Store`](super::Store) implementation of a backend is
//! `store_impl!` expanded in that backend's module with its connection type and its SQL dialect, so the two
//! backends cannot drift apart in the state machine (leases, heartbeats, completion, cancellation, re-queueing).
//!
//! A macro rather than functions generic over `sqlx::Database`: every query binds and decodes several types, and
//! generic code would have to restate each `Encode`/`Decode`/`Type` bound for every function; expanded per backend
//! the code stays concrete and the compiler checks each expansion against its own driver.
//!
//! What the dialects differ in, and is passed in:
//! * `now`: the SQL expression of milliseconds since the Unix epoch — this process's clock in SQLite (it is the
//!   database's too), the database server's clock in PostgreSQL, so that worker hosts with skewed clocks agree on
//!   lease expiry;
//! * `greatest`: the two-argument maximum (`MAX` in SQLite, `GREATEST` in PostgreSQL);
//! * `lock_part`: what locks a part's row while its completion is recorded (nothing in SQLite, whose write
//!   transaction already excludes every other writer; `FOR UPDATE OF p` in PostgreSQL, so a concurrent re-queue of
//!   an expired lease waits for us or we for it).
//!
//! What each backend keeps for itself, as inherent methods the expansion calls: `read` (a connection for reads),
//! `write` (a write transaction: `BEGIN IMMEDIATE` on SQLite's single writer, a plain transaction on PostgreSQL),
//! `submit_unit` (de-duplication and the queue bound: one transaction in SQLite, one conditional insert racing
//! other servers in PostgreSQL) and `claim_unit` (`FOR UPDATE SKIP LOCKED` in PostgreSQL).

/// `Store for $store`, with the shared queries on `$conn` (see the module documentation).
macro_rules! store_impl {
    (store = $store:ty, conn = $conn:ty, backend = $backend:expr, now = $now:literal, greatest = $greatest:literal,
     lock_part = $lock_part:literal, insert_parts = $insert_parts:literal) => {
        async fn job_by_id(c: &mut $conn, id: &str) -> Result<Option<JobRow>, StoreError> {
            Ok(sqlx::query_as::<_, JobRow>(select_jobs!("WHERE id = $1")).bind(id).fetch_optional(&mut *c).await?)
        }

        /// The parts of a new split job (`parts` > 1: `$insert_parts` inserts rows 0..parts), then the job's row as
        /// inserted.
        async fn created_row(c: &mut $conn, id: &str, parts: i64) -> Result<JobRow, StoreError> {
            if parts > 1 {
                sqlx::query($insert_parts).bind(id).bind(parts).execute(&mut *c).await?;
            }
            job_by_id(c, id).await?.ok_or_else(|| StoreError::Database("insert lost".into()))
        }

        /// Cancel a job whose cancellation was requested once nothing of it runs any more.
        async fn settle_cancel(c: &mut $conn, id: &str) -> Result<(), StoreError> {
            sqlx::query(concat!(
                "UPDATE jobs SET status = 'cancelled', finished_at = ",
                $now,
                ", updated_at = ",
                $now,
                " WHERE id = $1 AND cancel_requested = TRUE AND status IN ('queued', 'running') AND lease_owner IS NULL
                   AND NOT EXISTS (SELECT 1 FROM job_parts p WHERE p.job_id = jobs.id AND p.status = 'running')"
            ))
            .bind(id)
            .execute(&mut *c)
            .await?;
            Ok(())
        }

        /// Fail a job that is not finished yet.
        async fn fail_job(c: &mut $conn, id: &str, error: &str) -> Result<(), StoreError> {
            sqlx::query(concat!(
                "UPDATE jobs SET status = 'failed', error = $2, finished_at = ",
                $now,
                ", updated_at = ",
                $now,
                ", lease_owner = NULL, lease_expires_at = NULL WHERE id = $1 AND status IN ('queued', 'running')"
            ))
            .bind(id)
            .bind(error)
            .execute(&mut *c)
            .await?;
            Ok(())
        }

        /// Re-queue every unit whose lease has expired (`all_running`: every running unit, whatever its lease);
        /// units already claimed `max_attempts` times fail instead.
        async fn requeue(c: &mut $conn, all_running: bool, max_attempts: u32) -> Result<u64, StoreError> {
            let abandoned = super::abandoned_error(max_attempts);
            let max = i64::from(max_attempts);
            let failed = sqlx::query(concat!(
                "UPDATE jobs SET status = 'failed', error = $2, finished_at = ",
                $now,
                ", updated_at = ",
                $now,
                ", lease_owner = NULL, lease_expires_at = NULL
                 WHERE status = 'running' AND lease_owner IS NOT NULL AND attempts >= $3
                   AND ($1 OR lease_expires_at < ",
                $now,
                ")"
            ))
            .bind(all_running)
            .bind(&abandoned)
            .bind(max)
            .execute(&mut *c)
            .await?
            .rows_affected();
            let jobs = sqlx::query(concat!(
                "UPDATE jobs SET status = CASE WHEN parts_total = 1 THEN 'queued' ELSE status END,
                        progress = CASE WHEN parts_total = 1 THEN 0.0 ELSE progress END,
                        lease_owner = NULL, lease_expires_at = NULL, updated_at = ",
                $now,
                " WHERE status = 'running' AND lease_owner IS NOT NULL AND ($1 OR lease_expires_at < ",
                $now,
                ")"
            ))
            .bind(all_running)
            .execute(&mut *c)
            .await?
            .rows_affected();
            let poison: Vec<String> = sqlx::query_scalar(concat!(
                "SELECT DISTINCT job_id FROM job_parts WHERE status = 'running' AND attempts >= $2
                   AND ($1 OR lease_expires_at < ",
                $now,
                ")"
            ))
            .bind(all_running)
            .bind(max)
            .fetch_all(&mut *c)
            .await?;
            for id in &poison {
                fail_job(c, id, &abandoned).await?;
            }
            let parts = sqlx::query(concat!(
                "UPDATE job_parts SET status = 'queued', progress = 0.0, lease_owner = NULL, lease_expires_at = NULL
                 WHERE status = 'running' AND ($1 OR lease_expires_at < ",
                $now,
                ")"
            ))
            .bind(all_running)
            .execute(&mut *c)
            .await?
            .rows_affected();
            sqlx::query(concat!(
                "UPDATE jobs SET status = 'cancelled', finished_at = ",
                $now,
                ", updated_at = ",
                $now,
                " WHERE cancel_requested = TRUE AND status IN ('queued', 'running') AND lease_owner IS NULL
                   AND NOT EXISTS (SELECT 1 FROM job_parts p WHERE p.job_id = jobs.id AND p.status = 'running')"
            ))
            .execute(&mut *c)
            .await?;
            Ok(failed + jobs + parts)
        }

        /// Record the end of a part whose lease is ours and whose job is running.
        async fn complete_part(c: &mut $conn, id: &str, idx: i64, outcome: Outcome) -> Result<Completion, StoreError> {
            match outcome {
                Outcome::PartDone(blob) => {
                    sqlx::query(concat!(
                        "UPDATE job_parts SET status = 'done', progress = 1.0, result = $1, result_encoding = $2,
                                finished_at = ",
                        $now,
                        ", lease_owner = NULL, lease_expires_at = NULL WHERE job_id = $3 AND idx = $4"
                    ))
                    .bind(&blob.bytes)
                    .bind(blob.encoding())
                    .bind(id)
                    .bind(idx)
                    .execute(&mut *c)
                    .await?;
                    // the write on the job row serialises concurrent part completions: each increment counts once
                    let (done, total, cancel): (i64, i64, bool) = sqlx::query_as(concat!(
                        "UPDATE jobs SET parts_done = parts_done + 1,
                                progress = CAST(parts_done + 1 AS DOUBLE PRECISION) / parts_total, updated_at = ",
                        $now,
                        " WHERE id = $1 RETURNING parts_done, parts_total, cancel_requested"
                    ))
                    .bind(id)
                    .fetch_one(&mut *c)
                    .await?;
                    if cancel {
                        settle_cancel(c, id).await?;
                        return Ok(Completion::Recorded);
                    }
                    Ok(if done == total { Completion::LastPart } else { Completion::Recorded })
                }
                Outcome::Failed(err) => {
                    fail_job(c, id, &err).await?;
                    Ok(Completion::Recorded)
                }
                Outcome::Cancelled => {
                    sqlx::query(
                        "UPDATE job_parts SET status = 'queued', progress = 0.0, lease_owner = NULL,
                                lease_expires_at = NULL
                         WHERE job_id = $1 AND idx = $2",
                    )
                    .bind(id)
                    .bind(idx)
                    .execute(&mut *c)
                    .await?;
                    settle_cancel(c, id).await?;
                    Ok(Completion::Recorded)
                }
                Outcome::Succeeded(_) => Err(StoreError::Database("a whole-job result for a part".into())),
            }
        }

        impl Store for $store {
            fn backend(&self) -> Backend {
                $backend
            }

            fn readiness(&self) -> StoreFuture<'_, Readiness> {
                Box::pin(async move {
                    let mut c = self.read().await?;
                    let database =
                        sqlx::query("SELECT 1").execute(&mut *c).await.map(|_| ()).map_err(|e| e.to_string());
                    let migrations = match sqlx::query_scalar::<_, i64>(
                        "SELECT version FROM _sqlx_migrations WHERE success = TRUE ORDER BY version",
                    )
                    .fetch_all(&mut *c)
                    .await
                    {
                        Ok(applied) => super::missing_migrations(&MIGRATOR, &applied),
                        Err(e) => Err(e.to_string()),
                    };
                    Ok(Readiness { database, migrations })
                })
            }

            fn submit<'a>(&'a self, job: &'a NewJob, max_queue: u64) -> StoreFuture<'a, Submitted> {
                Box::pin(self.submit_unit(job, max_queue))
            }

            fn get(&self, id: Uuid) -> StoreFuture<'_, Option<JobRow>> {
                Box::pin(async move {
                    let mut c = self.read().await?;
                    job_by_id(&mut c, &id.to_string()).await
                })
            }

            fn list<'a>(&'a self, q: &'a ListQuery) -> StoreFuture<'a, Vec<JobRow>> {
                Box::pin(async move {
                    let mut c = self.read().await?;
                    Ok(sqlx::query_as::<_, JobRow>(select_jobs!(
                        "WHERE (CAST($1 AS TEXT) IS NULL OR status = $1) AND (CAST($2 AS TEXT) IS NULL OR kind = $2)
                           AND (CAST($3 AS TEXT) IS NULL OR id < $3)
                         ORDER BY id DESC LIMIT $4"
                    ))
                    .bind(q.status.map(JobStatusKind::as_str))
                    .bind(q.kind.as_deref())
                    .bind(q.before.map(|u| u.to_string()))
                    .bind(i64::from(q.limit))
                    .fetch_all(&mut *c)
                    .await?)
                })
            }

            fn result(&self, id: Uuid) -> StoreFuture<'_, Option<StoredBlob>> {
                Box::pin(async move {
                    let mut c = self.read().await?;
                    let row = sqlx::query(
                        "SELECT result, result_encoding FROM jobs WHERE id = $1 AND status = 'succeeded'
                           AND result IS NOT NULL",
                    )
                    .bind(id.to_string())
                    .fetch_optional(&mut *c)
                    .await?;
                    row.map(|r| StoredBlob::from_db(r.get("result"), r.get::<&str, _>("result_encoding"))).transpose()
                })
            }

            fn request_cancel(&self, id: Uuid) -> StoreFuture<'_, Option<JobRow>> {
                Box::pin(async move {
                    let id = id.to_string();
                    let mut tx = self.write().await?;
                    sqlx::query(concat!(
                        "UPDATE jobs SET cancel_requested = TRUE, updated_at = ",
                        $now,
                        " WHERE id = $1 AND status IN ('queued', 'running')"
                    ))
                    .bind(&id)
                    .execute(&mut *tx)
                    .await?;
                    settle_cancel(&mut tx, &id).await?;
                    let row = job_by_id(&mut tx, &id).await?;
                    tx.commit().await?;
                    Ok(row)
                })
            }

            fn stats(&self) -> StoreFuture<'_, QueueStats> {
                Box::pin(async move {
                    let mut c = self.read().await?;
                    let rows: Vec<(String, i64)> = sqlx::query_as("SELECT status, COUNT(*) FROM jobs GROUP BY status")
                        .fetch_all(&mut *c)
                        .await?;
                    let parts: Vec<(String, i64)> = sqlx::query_as(
                        "SELECT p.status, COUNT(*) FROM job_parts p JOIN jobs j ON j.id = p.job_id
                         WHERE j.status IN ('queued', 'running') AND p.status IN ('queued', 'running')
                         GROUP BY p.status",
                    )
                    .fetch_all(&mut *c)
                    .await?;
                    Ok(super::stats_from(rows, parts))
                })
            }

            fn claim<'a>(&'a self, w: &'a WorkerLease) -> StoreFuture<'a, Option<Claim>> {
                Box::pin(self.claim_unit(w))
            }

            fn heartbeat<'a>(&'a self, w: &'a WorkerLease, beats: &'a [Beat]) -> StoreFuture<'a, Vec<BeatAck>> {
                Box::pin(async move {
                    let mut tx = self.write().await?;
                    let mut acks = Vec::with_capacity(beats.len());
                    for b in beats {
                        let id = b.key.job_id().to_string();
                        let ack = match b.key {
                            UnitKey::Job(_) | UnitKey::Merge(_) => {
                                let progress = matches!(b.key, UnitKey::Job(_)).then_some(b.progress.clamp(0.0, 1.0));
                                let cancel: Option<bool> = sqlx::query_scalar(concat!(
                                    "UPDATE jobs SET lease_expires_at = ",
                                    $now,
                                    " + $1, progress = COALESCE($2, progress), updated_at = ",
                                    $now,
                                    " WHERE id = $3 AND lease_owner = $4 AND status = 'running'
                                     RETURNING cancel_requested"
                                ))
                                .bind(w.lease_ms())
                                .bind(progress)
                                .bind(&id)
                                .bind(&w.worker_id)
                                .fetch_optional(&mut *tx)
                                .await?;
                                let alive = cancel.is_some();
                                BeatAck { key: b.key, alive, cancel_requested: cancel.unwrap_or(false) }
                            }
                            UnitKey::Part(_, idx) => {
                                let renewed = sqlx::query(concat!(
                                    "UPDATE job_parts SET lease_expires_at = ",
                                    $now,
                                    " + $1, progress = $2
                                     WHERE job_id = $3 AND idx = $4 AND lease_owner = $5 AND status = 'running'"
                                ))
                                .bind(w.lease_ms())
                                .bind(b.progress.clamp(0.0, 1.0))
                                .bind(&id)
                                .bind(super::idx_i64(idx))
                                .bind(&w.worker_id)
                                .execute(&mut *tx)
                                .await?
                                .rows_affected()
                                    == 1;
                                let job: Option<(String, bool)> =
                                    sqlx::query_as("SELECT status, cancel_requested FROM jobs WHERE id = $1")
                                        .bind(&id)
                                        .fetch_optional(&mut *tx)
                                        .await?;
                                let (running, cancel) = job.map_or((false, false), |(s, c)| (s == "running", c));
                                BeatAck { key: b.key, alive: renewed && running, cancel_requested: cancel }
                            }
                        };
                        acks.push(ack);
                    }
                    tx.commit().await?;
                    Ok(acks)
                })
            }

            fn complete<'a>(
                &'a self,
                w: &'a WorkerLease,
                key: UnitKey,
                outcome: Outcome,
            ) -> StoreFuture<'a, Completion> {
                Box::pin(async move {
                    let id = key.job_id().to_string();
                    let mut tx = self.write().await?;
                    let done = match (key, outcome) {
                        (UnitKey::Job(_) | UnitKey::Merge(_), Outcome::Succeeded(blob)) => {
                            let n = sqlx::query(concat!(
                                "UPDATE jobs SET status = 'succeeded', progress = 1.0, parts_done = parts_total,
                                        result = $1, result_encoding = $2, finished_at = ",
                                $now,
                                ", updated_at = ",
                                $now,
                                ", lease_owner = NULL, lease_expires_at = NULL
                                 WHERE id = $3 AND lease_owner = $4 AND status = 'running'"
                            ))
                            .bind(&blob.bytes)
                            .bind(blob.encoding())
                            .bind(&id)
                            .bind(&w.worker_id)
                            .execute(&mut *tx)
                            .await?
                            .rows_affected();
                            if n == 1 {
                                // the merged result holds everything the parts did
                                sqlx::query("DELETE FROM job_parts WHERE job_id = $1")
                                    .bind(&id)
                                    .execute(&mut *tx)
                                    .await?;
                            }
                            super::recorded(n)
                        }
                        (UnitKey::Job(_) | UnitKey::Merge(_), outcome @ (Outcome::Failed(_) | Outcome::Cancelled)) => {
                            let (status, error) = match outcome {
                                Outcome::Failed(err) => ("failed", Some(err)),
                                _ => ("cancelled", None),
                            };
                            super::recorded(
                                sqlx::query(concat!(
                                    "UPDATE jobs SET status = $1, error = COALESCE($2, error), finished_at = ",
                                    $now,
                                    ", updated_at = ",
                                    $now,
                                    ", lease_owner = NULL, lease_expires_at = NULL
                                     WHERE id = $3 AND lease_owner = $4 AND status = 'running'"
                                ))
                                .bind(status)
                                .bind(error)
                                .bind(&id)
                                .bind(&w.worker_id)
                                .execute(&mut *tx)
                                .await?
                                .rows_affected(),
                            )
                        }
                        (UnitKey::Part(_, idx), outcome) => {
                            let idx = super::idx_i64(idx);
                            let mine: Option<String> = sqlx::query_scalar(concat!(
                                "SELECT p.job_id FROM job_parts p JOIN jobs j ON j.id = p.job_id
                                 WHERE p.job_id = $1 AND p.idx = $2 AND p.lease_owner = $3 AND p.status = 'running'
                                   AND j.status = 'running'",
                                $lock_part
                            ))
                            .bind(&id)
                            .bind(idx)
                            .bind(&w.worker_id)
                            .fetch_optional(&mut *tx)
                            .await?;
                            if mine.is_none() {
                                Completion::LeaseLost
                            } else {
                                complete_part(&mut tx, &id, idx, outcome).await?
                            }
                        }
                        (UnitKey::Job(_) | UnitKey::Merge(_), Outcome::PartDone(_)) => {
                            return Err(StoreError::Database("a part result for a whole job".into()));
                        }
                    };
                    tx.commit().await?;
                    Ok(done)
                })
            }

            fn load_parts(&self, id: Uuid) -> StoreFuture<'_, Vec<StoredBlob>> {
                Box::pin(async move {
                    let mut c = self.read().await?;
                    let rows = sqlx::query(
                        "SELECT result, result_encoding FROM job_parts WHERE job_id = $1 AND status = 'done'
                         ORDER BY idx",
                    )
                    .bind(id.to_string())
                    .fetch_all(&mut *c)
                    .await?;
                    rows.into_iter()
                        .map(|r| StoredBlob::from_db(r.get("result"), r.get::<&str, _>("result_encoding")))
                        .collect()
                })
            }

            fn release<'a>(&'a self, w: &'a WorkerLease, key: UnitKey) -> StoreFuture<'a, ()> {
                Box::pin(async move {
                    let id = key.job_id().to_string();
                    let mut tx = self.write().await?;
                    match key {
                        UnitKey::Job(_) | UnitKey::Merge(_) => {
                            sqlx::query(concat!(
                                "UPDATE jobs SET status = CASE WHEN parts_total = 1 THEN 'queued' ELSE status END,
                                        progress = CASE WHEN parts_total = 1 THEN 0.0 ELSE progress END,
                                        attempts = ",
                                $greatest,
                                "(attempts - 1, 0), lease_owner = NULL, lease_expires_at = NULL, updated_at = ",
                                $now,
                                " WHERE id = $1 AND lease_owner = $2 AND status = 'running'"
                            ))
                            .bind(&id)
                            .bind(&w.worker_id)
                            .execute(&mut *tx)
                            .await?;
                        }
                        UnitKey::Part(_, idx) => {
                            sqlx::query(concat!(
                                "UPDATE job_parts SET status = 'queued', progress = 0.0, attempts = ",
                                $greatest,
                                "(attempts - 1, 0), lease_owner = NULL, lease_expires_at = NULL
                                 WHERE job_id = $1 AND idx = $2 AND lease_owner = $3 AND status = 'running'"
                            ))
                            .bind(&id)
                            .bind(super::idx_i64(idx))
                            .bind(&w.worker_id)
                            .execute(&mut *tx)
                            .await?;
                        }
                    }
                    settle_cancel(&mut tx, &id).await?;
                    tx.commit().await?;
                    Ok(())
                })
            }

            fn requeue_expired(&self, max_attempts: u32) -> StoreFuture<'_, u64> {
                Box::pin(async move {
                    let mut tx = self.write().await?;
                    let n = requeue(&mut tx, false, max_attempts).await?;
                    tx.commit().await?;
                    Ok(n)
                })
            }

            fn requeue_all_running(&self) -> StoreFuture<'_, u64> {
                Box::pin(async move {
                    let mut tx = self.write().await?;
                    // a lease of a previous process: expired by definition; `max_attempts` stays effective
                    let n = requeue(&mut tx, true, u32::MAX).await?;
                    tx.commit().await?;
                    Ok(n)
                })
            }

            fn put_upload<'a>(
                &'a self,
                meta: &'a UploadMeta,
                content: &'a [u8],
            ) -> StoreFuture<'a, (UploadMeta, bool)> {
                Box::pin(async move {
                    let mut tx = self.write().await?;
                    let inserted = sqlx::query(concat!(
                        "INSERT INTO uploads (id, filename, size_bytes, content, created_at) VALUES ($1, $2, $3, $4, ",
                        $now,
                        ") ON CONFLICT (id) DO NOTHING"
                    ))
                    .bind(&meta.id)
                    .bind(&meta.filename)
                    .bind(meta.size_bytes)
                    .bind(content)
                    .execute(&mut *tx)
                    .await?
                    .rows_affected()
                        == 1;
                    let row = sqlx::query("SELECT id, filename, size_bytes, created_at FROM uploads WHERE id = $1")
                        .bind(&meta.id)
                        .fetch_one(&mut *tx)
                        .await?;
                    tx.commit().await?;
                    Ok((super::upload_meta_of(&row), inserted))
                })
            }

            fn upload<'a>(&'a self, id: &'a str) -> StoreFuture<'a, Option<(UploadMeta, Vec<u8>)>> {
                Box::pin(async move {
                    let mut c = self.read().await?;
                    let row =
                        sqlx::query("SELECT id, filename, size_bytes, created_at, content FROM uploads WHERE id = $1")
                            .bind(id)
                            .fetch_optional(&mut *c)
                            .await?;
                    Ok(row.map(|r| (super::upload_meta_of(&r), r.get::<Vec<u8>, _>("content"))))
                })
            }
        }
    };
}
