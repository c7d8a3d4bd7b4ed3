//! Envelopes of the HTTP API around job documents: job status, submission answer, listing, health, uploads and the
//! safe-depth pending answer.
//!
//! Kept apart from the job and result documents (`mod.rs`, `modal.rs`, …) because these shapes belong to the
//! queue, not to any job kind: adding a kind never touches this file.

use chrono::{DateTime, Utc};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::problem::FieldErrorDoc;

/// Where a job is in its life.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum JobStatusKind {
    /// Accepted, waiting for a worker.
    Queued,
    /// A worker (or, for split jobs, several) is computing it.
    Running,
    /// Finished; `GET /v1/jobs/{id}/result` returns its result.
    Succeeded,
    /// Finished without a result; `error` says why.
    Failed,
    /// Cancelled by `DELETE /v1/jobs/{id}`.
    Cancelled,
}

impl JobStatusKind {
    pub const ALL: [JobStatusKind; 5] = [
        JobStatusKind::Queued,
        JobStatusKind::Running,
        JobStatusKind::Succeeded,
        JobStatusKind::Failed,
        JobStatusKind::Cancelled,
    ];

    /// The name used on the wire and in the database.
    pub fn as_str(self) -> &'static str {
        match self {
            JobStatusKind::Queued => "queued",
            JobStatusKind::Running => "running",
            JobStatusKind::Succeeded => "succeeded",
            JobStatusKind::Failed => "failed",
            JobStatusKind::Cancelled => "cancelled",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.as_str() == s)
    }

    /// Succeeded, failed or cancelled: nothing will change any more.
    pub fn is_finished(self) -> bool {
        matches!(self, JobStatusKind::Succeeded | JobStatusKind::Failed | JobStatusKind::Cancelled)
    }
}

/// Parts of a split job (a job that is not split has one part).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct PartsDoc {
    pub done: u64,
    pub total: u64,
}

/// The class of a job's failure (a closed set: clients may match on it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum JobErrorCode {
    /// A solver found the input invalid; `errors` names the field.
    InvalidInput,
    /// The solver could not compute this input.
    ComputationFailed,
    /// The solver produced a non-finite number; no result is stored.
    NonFiniteResult,
    /// A bug, logged on the server.
    Internal,
    /// The job lost its worker too many times (crash, kill or lost lease) and is not retried.
    Abandoned,
    /// The stored document no longer parses in this version.
    UnreadableInput,
}

impl JobErrorCode {
    pub fn as_str(self) -> &'static str {
        match self {
            JobErrorCode::InvalidInput => "invalid_input",
            JobErrorCode::ComputationFailed => "computation_failed",
            JobErrorCode::NonFiniteResult => "non_finite_result",
            JobErrorCode::Internal => "internal",
            JobErrorCode::Abandoned => "abandoned",
            JobErrorCode::UnreadableInput => "unreadable_input",
        }
    }
}

impl std::fmt::Display for JobErrorCode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Why a job failed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct JobErrorDoc {
    pub code: JobErrorCode,
    /// Human-readable explanation.
    pub message: String,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub errors: Vec<FieldErrorDoc>,
    /// For `computation_failed` and `abandoned`: the cause with its numbers (where the solver stopped, which
    /// quantity, how many attempts, …).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub details: Option<FailureDetailsDoc>,
}

/// The cause of a failed computation, with the numbers a user needs to act on it (`cause` names which).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(tag = "cause", rename_all = "snake_case", deny_unknown_fields)]
pub enum FailureDetailsDoc {
    /// The impact solver's adaptive step fell below its minimum (a contact too stiff for the step control).
    StepSizeTooSmall {
        /// Simulated time where it happened [s].
        time_s: f64,
        /// The step it had shrunk to [s].
        step_s: f64,
    },
    /// The impact solver needed more steps than its limit.
    TooManySteps { max_steps: u64 },
    /// The integrated state became NaN or infinite.
    NonFiniteState {
        /// Simulated time where it happened [s].
        time_s: f64,
    },
    /// The bar can move as a rigid body: no foundation, clamped end or spring holds it.
    BarNotHeld {
        /// The reconcile record whose bar it was (absent for a single-bar job).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        record: Option<String>,
    },
    /// A step of the exact beam solution failed at a frequency.
    BeamNumerical {
        what: String,
        omega_rad_s: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        record: Option<String>,
    },
    /// A stability quantity came out NaN or infinite.
    NonFiniteIntermediate {
        quantity: String,
        /// The value as text (`NaN`, `inf`, `-inf`): JSON has no number for it.
        value: String,
    },
    /// The analysis found no usable mode in a reconcile record.
    NoModesInRecord { record: String },
    /// No reconcile record could be used: why each was skipped.
    NoUsableRecords { reasons: String },
    /// Another numerical step failed.
    Numerical { what: String },
    /// A plot could not be drawn.
    Plot { what: String },
    /// The job lost its worker this many times (crash, kill or lost lease) and is not retried.
    WorkerLost { attempts: u32 },
}

/// Links to the job's resources.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct JobLinksDoc {
    #[serde(rename = "self")]
    pub self_: String,
    pub result: String,
}

/// The state of a job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct JobStatusDoc {
    /// The job id (UUID v7: ids sort by submission time).
    pub id: uuid::Uuid,
    /// The job document's `kind`.
    pub kind: String,
    pub status: JobStatusKind,
    /// Fraction done in [0, 1].
    pub progress: f64,
    pub parts: PartsDoc,
    /// `DELETE` was called while the job was running; it stops at its next cancellation check.
    pub cancel_requested: bool,
    /// SHA-256 (hex) of the canonical job document (keys sorted, numbers re-serialised): identical documents
    /// share one job.
    pub input_sha256: String,
    /// Version of the numerical code that computes (or computed) the job.
    pub solver_version: String,
    /// How many times a worker took the job (more than 1 after a crash or a lost lease).
    pub attempts: u32,
    pub created_at: DateTime<Utc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub started_at: Option<DateTime<Utc>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub finished_at: Option<DateTime<Utc>>,
    /// Set when `status` is `failed`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<JobErrorDoc>,
    pub links: JobLinksDoc,
}

/// Answer to `POST /v1/jobs`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SubmittedDoc {
    /// `true` (with status 200) when an identical document was already queued, running or succeeded: that job is
    /// returned and nothing is recomputed. `false` (with status 202) for a new job.
    pub deduplicated: bool,
    pub job: JobStatusDoc,
}

/// A page of `GET /v1/jobs`, newest first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct JobListDoc {
    pub jobs: Vec<JobStatusDoc>,
    /// Pass as `cursor` to get the next (older) page; absent on the last page.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub next_cursor: Option<String>,
}

/// Answer of `GET /healthz`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct HealthDoc {
    /// Always `ok`: the process is up and answering.
    pub status: String,
    pub version: String,
    pub solver_version: String,
}

/// Answer of `GET /readyz` (status 200 when every check is `ok`, else 503).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ReadyDoc {
    /// `ready` or `not_ready`.
    pub status: String,
    /// `sqlite` or `postgres`.
    pub backend: String,
    /// `ok` or the error.
    pub database: String,
    /// `ok`, or which migrations are missing.
    pub migrations: String,
    /// `ok`, `none` (this process runs no workers) or why the workers are not alive.
    pub workers: String,
}

/// Body of `POST /v1/modal`: a modal job document, exactly as for `boresim run` (with `"kind": "modal"`).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ModalRequestDoc {
    Modal(super::modal::ModalJobDoc),
}

impl From<ModalRequestDoc> for super::JobDocument {
    fn from(d: ModalRequestDoc) -> Self {
        match d {
            ModalRequestDoc::Modal(m) => super::JobDocument::Modal(m),
        }
    }
}

/// The form of `POST /v1/uploads` (for the OpenAPI document).
#[derive(ToSchema)]
pub struct UploadForm {
    /// The recording file (any of the formats of `recording_analysis`); its file name is kept for messages.
    #[schema(value_type = String, format = Binary)]
    pub file: Vec<u8>,
    /// Optional hex SHA-256 of the file computed by the client; a mismatch is rejected (422).
    pub sha256: Option<String>,
}

/// A stored upload.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct UploadDoc {
    /// Hex SHA-256 of the bytes: the upload's id.
    pub id: String,
    /// What a job document's `file` says to use this upload: `upload:<id>`.
    #[serde(rename = "ref")]
    pub reference: String,
    /// The file name of the first upload of these bytes.
    pub filename: String,
    pub size_bytes: u64,
    pub created_at: chrono::DateTime<Utc>,
    /// `true` when these bytes were already stored (nothing new was written).
    pub deduplicated: bool,
}

/// Why `POST /v1/safe-depth` answered 202: the one state it can be waiting in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum SafeDepthPendingStatus {
    /// The damper's ζ_eq is being computed by an `frf_sweep` job.
    ComputingDamperDamping,
}

/// Answer while the damper's ζ_eq is being computed.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct SafeDepthPendingDoc {
    /// Always `computing_damper_damping`.
    pub status: SafeDepthPendingStatus,
    pub message: String,
    /// The `frf_sweep` job computing ζ_eq (poll `job.links.self`); repeat this request when it has succeeded.
    pub job: JobStatusDoc,
}

#[cfg(test)]
mod job_error_code_tests {
    use super::JobErrorCode;

    #[test]
    fn the_code_names_are_the_serialised_ones() {
        use JobErrorCode::*;
        for c in [InvalidInput, ComputationFailed, NonFiniteResult, Internal, Abandoned, UnreadableInput] {
            assert_eq!(serde_json::to_value(c).unwrap(), serde_json::json!(c.as_str()));
            assert_eq!(serde_json::from_value::<JobErrorCode>(serde_json::json!(c.as_str())).unwrap(), c);
        }
    }
}

/// A plot a result has: `GET url` answers it as `image/svg+xml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct PlotLinkDoc {
    /// `[a-z0-9_]{1,64}`.
    pub name: String,
    pub title: String,
    pub url: String,
}

/// Answer to `GET /v1/jobs/{id}/plots`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct PlotListDoc {
    pub plots: Vec<PlotLinkDoc>,
}

/// A file format of `GET /v1/jobs/{id}/result?format=…`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ExportFormatDoc {
    /// The result document.
    Json,
    /// One table of the result (`table`), RFC 4180, header row with units in the names.
    Csv,
    /// CutPro text: frequency, real and imaginary receptance (m/N).
    Frf,
    /// Universal File Format dataset 58 (ASCII).
    Uff58,
}

/// An export a result offers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ExportLinkDoc {
    pub format: ExportFormatDoc,
    /// The CSV table (`format=csv` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub table: Option<String>,
    pub title: String,
    pub url: String,
    /// The file name the download carries (`Content-Disposition`).
    pub filename: String,
}

/// Answer to `GET /v1/jobs/{id}/exports`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ExportListDoc {
    pub exports: Vec<ExportLinkDoc>,
}
