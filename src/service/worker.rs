//! Workers: claim units (whole jobs, parts of split jobs, merges) from the [`Store`] and compute them on a
//! dedicated rayon pool — never on tokio's threads.
//!
//! One dispatcher task claims a unit whenever a pool thread is free; each unit runs in `catch_unwind` (a panic
//! fails that job, not the process) with a [`Cancel`] flag that solvers poll and a [`Progress`] sink that only
//! stores a number. A keeper task sends one heartbeat per `heartbeat` period for all running units: it renews
//! their leases, writes their progress (so progress reaches the database at a bounded rate, whatever the solver
//! reports) and reads cancel flags that another process may have set. A unit whose lease was lost is stopped and
//! its work discarded; someone else owns it now.
//!
//! Shutdown: stop claiming, let running units finish up to the grace period, then flag the rest and give their
//! leases back so another worker (or this server after a restart) takes them at once.

use std::collections::HashMap;
use std::panic::AssertUnwindSafe;
use std::sync::atomic::{AtomicU8, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tokio::sync::{Notify, Semaphore, oneshot, watch};
use tokio::task::JoinHandle;
use uuid::Uuid;

use super::finite::first_non_finite;
use super::store::{Beat, Claim, Completion, Outcome, Store, StoredBlob, UnitKey, WorkerLease};
use super::uploaded::{UploadFiles, prefetch};
use crate::documents::api::{JobErrorCode, JobErrorDoc};
use crate::documents::problem::FieldErrorDoc;
use crate::documents::{JobDocument, JobResultDoc, PartResultDoc, job_error_pointer, job_failure_details, to_spec};
use crate::jobs::{self, JobError, JobSpec, PartOutput};
use crate::physics::progress::CancelFlag;
use crate::physics::{Cancel, Progress};

/// Worker settings (from [`super::config::WorkerArgs`]).
#[derive(Debug, Clone)]
pub struct WorkerOptions {
    pub threads: usize,
    pub lease: Duration,
    pub heartbeat: Duration,
    pub poll: Duration,
    pub max_attempts: u32,
}

/// Why a running unit was asked to stop (kept in an `AtomicU8` as its discriminant).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
enum Stop {
    /// Not asked to stop.
    No = 0,
    /// The user cancelled the job.
    User = 1,
    /// Another worker holds the unit now: its result must not be recorded.
    LeaseLost = 2,
    /// This server shuts down: the unit is released for another worker.
    Shutdown = 3,
}

impl Stop {
    fn from_u8(v: u8) -> Stop {
        match v {
            1 => Stop::User,
            2 => Stop::LeaseLost,
            3 => Stop::Shutdown,
            _ => Stop::No,
        }
    }
}

/// Shared state of one running unit.
struct Running {
    progress: AtomicU64,
    cancel: CancelFlag,
    why: AtomicU8,
}

impl Running {
    fn stop(&self, why: Stop) {
        // the first reason wins: a lost lease must not be turned into a user cancel later
        let _ = self.why.compare_exchange(Stop::No as u8, why as u8, Ordering::SeqCst, Ordering::SeqCst);
        self.cancel.cancel();
    }
    fn why(&self) -> Stop {
        Stop::from_u8(self.why.load(Ordering::SeqCst))
    }
}

/// The solver's progress sink: remembers the latest fraction; the keeper writes it back.
struct UnitProgress(Arc<Running>);
impl Progress for UnitProgress {
    fn report(&self, fraction: f64) {
        if fraction.is_finite() {
            self.0.progress.store(fraction.clamp(0.0, 1.0).to_bits(), Ordering::Relaxed);
        }
    }
}

struct Shared {
    store: Arc<dyn Store>,
    pool: rayon::ThreadPool,
    lease: WorkerLease,
    opts: WorkerOptions,
    running: Mutex<HashMap<UnitKey, Arc<Running>>>,
    /// Poked when work may be claimable (a submission in this process, a last part done).
    wake: Notify,
    /// Poked when a unit ends (shutdown waits on it).
    unit_ended: Notify,
}

impl Shared {
    fn running(&self) -> std::sync::MutexGuard<'_, HashMap<UnitKey, Arc<Running>>> {
        // a poisoned map only means a panic elsewhere while holding it; the data (Arcs) is still consistent
        self.running.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

/// A running worker (dispatcher + keeper tasks + the rayon pool).
pub struct Worker {
    shared: Arc<Shared>,
    stop: watch::Sender<bool>,
    tasks: Mutex<Vec<JoinHandle<()>>>,
}

/// Errors starting a worker.
#[derive(Debug, thiserror::Error)]
#[error("cannot build the worker thread pool: {0}")]
pub struct WorkerStartError(String);

impl Worker {
    /// Start claiming and computing. Must be called inside a tokio runtime.
    pub fn start(store: Arc<dyn Store>, opts: WorkerOptions) -> Result<Arc<Worker>, WorkerStartError> {
        let threads = opts.threads.max(1);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("boresim-job-{i}"))
            .build()
            .map_err(|e| WorkerStartError(e.to_string()))?;
        let host = std::env::var("HOSTNAME").unwrap_or_else(|_| "host".into());
        let lease = WorkerLease {
            worker_id: format!("{host}-{}-{}", std::process::id(), Uuid::new_v4().simple()),
            lease: opts.lease,
            solver_version: jobs::SOLVER_VERSION.to_owned(),
        };
        tracing::info!(worker_id = %lease.worker_id, threads, backend = store.backend().as_str(), "worker started");
        let shared = Arc::new(Shared {
            store,
            pool,
            lease,
            opts: WorkerOptions { threads, ..opts },
            running: Mutex::new(HashMap::new()),
            wake: Notify::new(),
            unit_ended: Notify::new(),
        });
        let (stop, stop_rx) = watch::channel(false);
        let dispatcher = tokio::spawn(dispatch(shared.clone(), stop_rx.clone()));
        let keeper = tokio::spawn(keep(shared.clone(), stop_rx));
        Ok(Arc::new(Worker { shared, stop, tasks: Mutex::new(vec![dispatcher, keeper]) }))
    }

    /// The id this worker writes into `lease_owner`.
    pub fn id(&self) -> &str {
        &self.shared.lease.worker_id
    }

    /// Work was submitted: claim it without waiting for the next poll.
    pub fn wake(&self) {
        self.shared.wake.notify_one();
    }

    /// Stop the units of `job` running in this process now (other processes see the flag at their heartbeat).
    pub fn cancel_local(&self, job: Uuid) {
        for (key, r) in self.shared.running().iter() {
            if key.job_id() == job {
                r.stop(Stop::User);
            }
        }
    }

    /// Number of units computing right now.
    pub fn busy(&self) -> usize {
        self.shared.running().len()
    }

    /// `Ok` while the dispatcher and keeper tasks run.
    pub fn alive(&self) -> Result<(), String> {
        let tasks = self.tasks.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if *self.stop.borrow() {
            return Err("shutting down".into());
        }
        if tasks.iter().any(JoinHandle::is_finished) { Err("a worker task has stopped".into()) } else { Ok(()) }
    }

    /// Graceful stop: no new claims; running units get `grace` to finish; the rest are stopped and their leases
    /// released (re-queued) so they are not lost nor wait for lease expiry.
    pub async fn shutdown(&self, grace: Duration) {
        let _ = self.stop.send(true);
        let deadline = tokio::time::Instant::now() + grace;
        loop {
            let ended = self.shared.unit_ended.notified();
            if self.shared.running().is_empty() {
                break;
            }
            if tokio::time::timeout_at(deadline, ended).await.is_err() {
                break;
            }
        }
        let left: Vec<(UnitKey, Arc<Running>)> = self.shared.running().iter().map(|(k, r)| (*k, r.clone())).collect();
        for (key, r) in &left {
            r.stop(Stop::Shutdown);
            if let Err(e) = self.shared.store.release(&self.shared.lease, *key).await {
                tracing::warn!(?key, error = %e, "could not release a lease; it will expire instead");
            }
        }
        if !left.is_empty() {
            tracing::info!(released = left.len(), "released unfinished units to the queue");
        }
        let tasks = std::mem::take(&mut *self.tasks.lock().unwrap_or_else(std::sync::PoisonError::into_inner));
        for t in tasks {
            t.abort();
        }
    }
}

fn stopped(stop: &watch::Receiver<bool>) -> bool {
    *stop.borrow()
}

/// Claim a unit whenever a pool thread is free.
async fn dispatch(shared: Arc<Shared>, mut stop: watch::Receiver<bool>) {
    let slots = Arc::new(Semaphore::new(shared.opts.threads));
    let requeue_every = (shared.opts.lease / 3).clamp(Duration::from_millis(200), Duration::from_secs(10));
    let mut last_requeue: Option<Instant> = None;
    'outer: loop {
        let permit = tokio::select! {
            p = slots.clone().acquire_owned() => match p { Ok(p) => p, Err(_) => break },
            _ = stop.changed() => break,
        };
        loop {
            if stopped(&stop) {
                break 'outer;
            }
            if last_requeue.is_none_or(|t| t.elapsed() >= requeue_every) {
                last_requeue = Some(Instant::now());
                match shared.store.requeue_expired(shared.opts.max_attempts).await {
                    Ok(0) => {}
                    Ok(n) => tracing::info!(units = n, "re-queued units whose lease expired"),
                    Err(e) => tracing::warn!(error = %e, "re-queueing expired leases failed"),
                }
            }
            match shared.store.claim(&shared.lease).await {
                Ok(Some(claim)) => {
                    tokio::spawn(run_unit(shared.clone(), claim, permit));
                    break;
                }
                Ok(None) => {
                    tokio::select! {
                        _ = shared.wake.notified() => {}
                        _ = tokio::time::sleep(shared.opts.poll) => {}
                        _ = stop.changed() => {}
                    }
                }
                Err(e) => {
                    tracing::warn!(error = %e, "claiming work failed; retrying");
                    tokio::select! {
                        _ = tokio::time::sleep(shared.opts.poll.max(Duration::from_millis(200))) => {}
                        _ = stop.changed() => {}
                    }
                }
            }
        }
    }
}

/// Heartbeats for every running unit, once per period.
async fn keep(shared: Arc<Shared>, _stop: watch::Receiver<bool>) {
    let mut tick = tokio::time::interval(shared.opts.heartbeat);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        tick.tick().await;
        let units: Vec<(UnitKey, Arc<Running>)> = shared.running().iter().map(|(k, r)| (*k, r.clone())).collect();
        if units.is_empty() {
            continue;
        }
        let beats: Vec<Beat> = units
            .iter()
            .map(|(k, r)| Beat { key: *k, progress: f64::from_bits(r.progress.load(Ordering::Relaxed)) })
            .collect();
        match shared.store.heartbeat(&shared.lease, &beats).await {
            Ok(acks) => {
                for ack in acks {
                    let Some((_, r)) = units.iter().find(|(k, _)| *k == ack.key) else { continue };
                    if !ack.alive {
                        tracing::warn!(key = ?ack.key, "lease lost; stopping and discarding this unit");
                        r.stop(Stop::LeaseLost);
                    } else if ack.cancel_requested {
                        r.stop(Stop::User);
                    }
                }
            }
            // leases outlive a few missed beats; if the database stays away they expire and others retry
            Err(e) => tracing::warn!(error = %e, "heartbeat failed"),
        }
    }
}

/// Why a computation gave no result.
enum Failure {
    Cancelled,
    Error(JobErrorDoc),
}

fn error_doc(code: JobErrorCode, message: String, errors: Vec<FieldErrorDoc>) -> JobErrorDoc {
    JobErrorDoc { code, message, errors, details: None }
}

fn job_failure(e: JobError) -> Failure {
    if matches!(e, JobError::Cancelled) {
        return Failure::Cancelled;
    }
    match job_error_pointer(&e) {
        Some(p) => Failure::Error(error_doc(
            JobErrorCode::InvalidInput,
            format!("{}: {}", p.pointer, p.reason),
            vec![FieldErrorDoc::at_pointer(p.pointer, p.reason)],
        )),
        None => {
            let code = if matches!(e, JobError::Internal(_)) {
                JobErrorCode::Internal
            } else {
                JobErrorCode::ComputationFailed
            };
            let details = job_failure_details(&e);
            Failure::Error(JobErrorDoc { code, message: e.to_string(), errors: vec![], details })
        }
    }
}

fn doc_of(input: &str) -> Result<JobDocument, Failure> {
    serde_json::from_str(input).map_err(|e| {
        Failure::Error(error_doc(
            JobErrorCode::UnreadableInput,
            format!("the stored job document no longer parses: {e}"),
            vec![],
        ))
    })
}

/// The uploaded files a stored job references (read before the computation leaves the async side).
async fn files_of(shared: &Shared, doc: &JobDocument) -> Result<UploadFiles, Failure> {
    let refs = doc.file_refs();
    if refs.is_empty() {
        return Ok(UploadFiles::default());
    }
    prefetch(shared.store.as_ref(), &refs).await.map_err(|e| {
        Failure::Error(error_doc(JobErrorCode::Internal, format!("reading the job's uploaded files: {e}"), vec![]))
    })
}

/// Parse the stored canonical input back into a validated spec.
fn spec_of(doc: &JobDocument, files: &UploadFiles) -> Result<JobSpec, Failure> {
    to_spec(doc, files).map_err(|e| {
        Failure::Error(error_doc(
            JobErrorCode::InvalidInput,
            format!("{}: {}", e.pointer, e.reason),
            vec![FieldErrorDoc::at_pointer(e.pointer, e.reason)],
        ))
    })
}

/// Serialise a result after checking that every number in it is finite.
fn finite_json<T: serde::Serialize>(doc: &T) -> Result<StoredBlob, Failure> {
    if let Some(pointer) = first_non_finite(doc) {
        return Err(Failure::Error(error_doc(
            JobErrorCode::NonFiniteResult,
            format!("the solver produced a non-finite value at {pointer} of the result; no result is stored"),
            vec![],
        )));
    }
    let json = serde_json::to_vec(doc).map_err(|e| {
        Failure::Error(error_doc(JobErrorCode::Internal, format!("serialising the result: {e}"), vec![]))
    })?;
    Ok(StoredBlob::encode(json))
}

/// Run `f` on the pool, catching panics.
async fn on_pool<T: Send + 'static>(
    pool: &rayon::ThreadPool,
    f: impl FnOnce() -> Result<T, Failure> + Send + 'static,
) -> Result<T, Failure> {
    let (tx, rx) = oneshot::channel();
    pool.spawn(move || {
        let r = std::panic::catch_unwind(AssertUnwindSafe(f));
        let _ = tx.send(r);
    });
    match rx.await {
        Ok(Ok(r)) => r,
        Ok(Err(panic)) => {
            let msg = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| (*s).to_owned()))
                .unwrap_or_else(|| "(non-string panic)".into());
            tracing::error!(panic = %msg, "a solver panicked");
            Err(Failure::Error(error_doc(
                JobErrorCode::Internal,
                "the solver panicked on this job (a bug; it has been logged)".into(),
                vec![],
            )))
        }
        Err(_) => Err(Failure::Error(error_doc(JobErrorCode::Internal, "the worker thread vanished".into(), vec![]))),
    }
}

/// Compute a claimed unit.
async fn compute(shared: &Shared, claim: &Claim, running: &Arc<Running>) -> Result<StoredBlob, Failure> {
    // the stored document is parsed once per unit: for its upload references here, into the spec on the pool
    let doc = doc_of(&claim.input)?;
    let progress = UnitProgress(running.clone());
    let cancel = running.cancel.clone();
    let files = files_of(shared, &doc).await?;
    match claim.key {
        UnitKey::Job(_) => {
            on_pool(&shared.pool, move || {
                let spec = spec_of(&doc, &files)?;
                let out = jobs::run(&spec, &progress, &cancel).map_err(job_failure)?;
                finite_json(&JobResultDoc::from(&out))
            })
            .await
        }
        UnitKey::Part(_, index) => {
            on_pool(&shared.pool, move || {
                let spec = spec_of(&doc, &files)?;
                let index = usize::try_from(index).unwrap_or(usize::MAX);
                let out = jobs::run_part(&spec, index, &progress, &cancel).map_err(job_failure)?;
                finite_json(&PartResultDoc::from(&out))
            })
            .await
        }
        UnitKey::Merge(id) => {
            let blobs = shared.store.load_parts(id).await.map_err(|e| {
                Failure::Error(error_doc(JobErrorCode::Internal, format!("loading the parts to merge: {e}"), vec![]))
            })?;
            let expected = claim.parts_total;
            on_pool(&shared.pool, move || {
                if cancel.is_cancelled() {
                    return Err(Failure::Cancelled);
                }
                let spec = spec_of(&doc, &files)?;
                if blobs.len() as u64 != expected {
                    return Err(Failure::Error(error_doc(
                        JobErrorCode::Internal,
                        format!("{} of {expected} part results are stored", blobs.len()),
                        vec![],
                    )));
                }
                let parts = blobs.into_iter().map(decode_part).collect::<Result<Vec<PartOutput>, Failure>>()?;
                let out = jobs::merge(&spec, parts).map_err(job_failure)?;
                progress.report(1.0);
                finite_json(&JobResultDoc::from(&out))
            })
            .await
        }
    }
}

fn decode_part(blob: StoredBlob) -> Result<PartOutput, Failure> {
    let bad = |m: String| {
        Failure::Error(error_doc(JobErrorCode::Internal, format!("a stored part result is unreadable: {m}"), vec![]))
    };
    let json = blob.decode().map_err(|e| bad(e.to_string()))?;
    let doc: PartResultDoc = serde_json::from_slice(&json).map_err(|e| bad(e.to_string()))?;
    PartOutput::try_from(&doc).map_err(|e| bad(e.to_string()))
}

fn unit_label(key: &UnitKey) -> &'static str {
    match key {
        UnitKey::Job(_) => "job",
        UnitKey::Part(..) => "part",
        UnitKey::Merge(_) => "merge",
    }
}

/// Compute one unit and record how it ended.
async fn run_unit(shared: Arc<Shared>, claim: Claim, permit: tokio::sync::OwnedSemaphorePermit) {
    let running = Arc::new(Running {
        progress: AtomicU64::new(0),
        cancel: CancelFlag::default(),
        why: AtomicU8::new(Stop::No as u8),
    });
    shared.running().insert(claim.key, running.clone());
    let started = Instant::now();
    let span =
        tracing::info_span!("unit", job = %claim.key.job_id(), kind = %claim.kind, unit = unit_label(&claim.key));
    let result = {
        let _e = span.enter();
        tracing::debug!("claimed");
        drop(_e);
        compute(&shared, &claim, &running).await
    };
    let why = running.why();
    let (outcome, label) = match (result, why) {
        (_, Stop::LeaseLost) => (None, "lease_lost"),
        (Err(Failure::Cancelled), Stop::Shutdown) => (None, "released"),
        (Err(Failure::Cancelled), _) => (Some(Outcome::Cancelled), "cancelled"),
        (Ok(blob), _) => {
            let o =
                if matches!(claim.key, UnitKey::Part(..)) { Outcome::PartDone(blob) } else { Outcome::Succeeded(blob) };
            (Some(o), "succeeded")
        }
        (Err(Failure::Error(doc)), _) => {
            let _e = span.enter();
            tracing::info!(code = %doc.code, message = %doc.message, "job failed");
            (Some(Outcome::Failed(serde_json::to_string(&doc).unwrap_or_default())), "failed")
        }
    };
    // the outcome label says what is durable: a result computed but not stored (lease lost, store unreachable,
    // the server stopping meanwhile) is computed again by whoever claims the unit next, so it is not "succeeded"
    let stored = match outcome {
        Some(o) => record(&shared, claim.key, o, &span).await,
        None if why == Stop::Shutdown => {
            if let Err(e) = shared.store.release(&shared.lease, claim.key).await {
                tracing::warn!(parent: &span, error = %e, "could not release the lease; it will expire instead");
            }
            true
        }
        None => true,
    };
    let label = if stored { label } else { "unrecorded" };
    metrics::histogram!("boresim_job_duration_seconds", "kind" => claim.kind.clone(),
        "unit" => unit_label(&claim.key), "outcome" => label)
    .record(started.elapsed().as_secs_f64());
    shared.running().remove(&claim.key);
    drop(permit);
    shared.unit_ended.notify_waiters();
}

/// Write an outcome, retrying a few times through short database outages (a result is worth keeping); whether it
/// was stored.
async fn record(shared: &Shared, key: UnitKey, outcome: Outcome, span: &tracing::Span) -> bool {
    let mut delay = Duration::from_millis(200);
    for attempt in 1..=5 {
        match shared.store.complete(&shared.lease, key, outcome.clone()).await {
            Ok(Completion::LastPart) => {
                // the merge is claimable now; this process may take it at once
                shared.wake.notify_one();
                return true;
            }
            Ok(Completion::Recorded) => return true,
            Ok(Completion::LeaseLost) => {
                tracing::warn!(parent: span, "lease lost before the result was stored; discarded");
                return false;
            }
            Err(e) if attempt < 5 => {
                tracing::warn!(parent: span, error = %e, attempt, "storing the outcome failed; retrying");
                tokio::time::sleep(delay).await;
                delay *= 2;
            }
            Err(e) => {
                tracing::error!(parent: span, error = %e, "storing the outcome failed; the lease will expire and the unit be retried");
            }
        }
    }
    false
}
