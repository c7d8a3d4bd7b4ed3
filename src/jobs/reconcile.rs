//! The `reconcile` job: locate where the model and the measurements disagree, name the left-out physics, model it
//! and show the fit improve (see `physics::reconcile`).

use super::JobError;
use crate::physics::reconcile::{ReconcileError, ReconcileProblem, ReconcileReport, reconcile};
use crate::physics::{Cancel, Progress};

/// A validated reconcile job.
#[derive(Debug, Clone)]
pub struct ReconcileJob {
    pub problem: ReconcileProblem,
}

/// Its result.
#[derive(Debug, Clone)]
pub struct ReconcileOutput {
    pub report: ReconcileReport,
}

/// Run a reconcile job (progress in [0, 1], cancellation polled at every model evaluation).
pub fn run(job: &ReconcileJob, progress: &dyn Progress, cancel: &dyn Cancel) -> Result<ReconcileOutput, JobError> {
    reconcile(&job.problem, progress, cancel).map(|report| ReconcileOutput { report }).map_err(|e| match e {
        ReconcileError::Cancelled => JobError::Cancelled,
        ReconcileError::Invalid { field, reason } => JobError::Invalid { field, reason },
        ReconcileError::Recording { index, source, .. } => {
            JobError::Invalid { field: format!("records[{index}].recording"), reason: source.to_string() }
        }
        other => JobError::Reconcile(other),
    })
}
