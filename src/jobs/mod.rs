//! The application layer: every job kind as a variant of one closed enum, and one function that runs any of them.
//!
//! Job specs here are validated domain values (built from wire documents by `documents`); outputs are domain
//! results that `documents` turns into JSON. The CLI (`boresim run`) and the HTTP workers both call [`run`], so a
//! job document means the same thing everywhere.

pub mod cost;
pub mod cutting;
pub mod cutting_scan;
pub mod forced;
pub mod impact;
pub mod map;
pub mod modal;
pub mod overhang;
pub mod peak_search;
pub mod reconcile;
pub mod recordings;
pub mod stability;

use crate::physics::{Cancel, Progress};

/// Version of the numerical code stored with every result (bump when results may change). solver-2: map defaults
/// (200-period settling, continuation), continued runs keep the contact memory, fast tanh in the friction law.
pub const SOLVER_VERSION: &str = concat!("boresim-", env!("CARGO_PKG_VERSION"), "/solver-2");

/// A validated job.
#[derive(Debug, Clone)]
pub enum JobSpec {
    Modal(modal::ModalJob),
    ForcedResponse(forced::ForcedResponseJob),
    FrfSweep(forced::FrfSweepJob),
    ParametricMap(map::ParametricMapJob),
    Stability(stability::StabilityJob),
    Cutting(cutting::CuttingJob),
    CuttingScan(cutting_scan::CuttingScanJob),
    OverhangLimit(Box<overhang::OverhangLimitJob>),
    RecordingAnalysis(recordings::RecordingAnalysisJob),
    Reconcile(Box<reconcile::ReconcileJob>),
}

impl JobSpec {
    /// The job document's `kind` tag.
    pub fn kind(&self) -> &'static str {
        match self {
            JobSpec::Modal(_) => "modal",
            JobSpec::ForcedResponse(_) => "forced_response",
            JobSpec::FrfSweep(_) => "frf_sweep",
            JobSpec::ParametricMap(_) => "parametric_map",
            JobSpec::Stability(_) => "stability",
            JobSpec::Cutting(_) => "cutting",
            JobSpec::CuttingScan(_) => "cutting_scan",
            JobSpec::OverhangLimit(_) => "overhang_limit",
            JobSpec::RecordingAnalysis(_) => "recording_analysis",
            JobSpec::Reconcile(_) => "reconcile",
        }
    }
}

/// The result of a job.
#[derive(Debug, Clone)]
pub enum JobOutput {
    Modal(modal::ModalOutput),
    ForcedResponse(Box<forced::ForcedResponseOutput>),
    FrfSweep(forced::FrfSweepOutput),
    ParametricMap(map::ParametricMapOutput),
    Stability(stability::StabilityOutput),
    Cutting(Box<cutting::CuttingOutput>),
    CuttingScan(Box<cutting_scan::CuttingScanOutput>),
    OverhangLimit(Box<overhang::OverhangLimitOutput>),
    RecordingAnalysis(recordings::RecordingAnalysisOutput),
    Reconcile(Box<reconcile::ReconcileOutput>),
}

/// Why a job did not produce a result.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    #[error(transparent)]
    Beam(#[from] crate::physics::beam::BeamError),
    #[error("cancelled")]
    Cancelled,
    #[error("{field}: {reason}")]
    Invalid { field: String, reason: String },
    /// The impact solver could not integrate this input; the error carries its numbers (time, step, limit).
    #[error(transparent)]
    Impact(crate::physics::impact::ImpactError),
    /// The stability computation failed (e.g. a non-finite intermediate, with the quantity and its value).
    #[error(transparent)]
    Stability(crate::physics::stability::StabilityError),
    /// A reconcile run failed, with its cause (the record, the reasons each record was skipped, …).
    #[error(transparent)]
    Reconcile(crate::physics::reconcile::ReconcileError),
    /// Parts or a merge that do not fit together: a bug, not the input's fault (reported, never a panic).
    #[error("internal: {0}")]
    Internal(String),
}

/// Output of one part of a split job (see [`parts`]). The service persists each part as it completes, so a
/// restarted server or another worker resumes without recomputing finished parts.
#[derive(Debug, Clone)]
pub enum PartOutput {
    FrfSweep(forced::SweepPart),
    MapCell(map::MapCell),
    ScanCell(Box<cutting_scan::ScanCell>),
}

/// How many independent parts a job splits into (1 = not split: call [`run`]). Parts of one job can run on any
/// worker in any order; [`merge`] of all parts in index order equals [`run`] of the whole job exactly.
pub fn parts(spec: &JobSpec) -> usize {
    match spec {
        JobSpec::Modal(_)
        | JobSpec::ForcedResponse(_)
        | JobSpec::Stability(_)
        | JobSpec::Cutting(_)
        | JobSpec::OverhangLimit(_)
        | JobSpec::RecordingAnalysis(_)
        | JobSpec::Reconcile(_) => 1,
        JobSpec::FrfSweep(j) => forced::sweep_parts(j),
        JobSpec::ParametricMap(j) => map::cells(j),
        JobSpec::CuttingScan(j) => cutting_scan::cells(j),
    }
}

/// Run part `index` (0-based, < [`parts`]) of a split job.
pub fn run_part(
    spec: &JobSpec,
    index: usize,
    progress: &dyn Progress,
    cancel: &dyn Cancel,
) -> Result<PartOutput, JobError> {
    match spec {
        JobSpec::FrfSweep(j) => Ok(PartOutput::FrfSweep(forced::run_sweep_part(j, index, progress, cancel)?)),
        JobSpec::ParametricMap(j) => Ok(PartOutput::MapCell(map::run_cell(j, index, progress, cancel)?)),
        JobSpec::CuttingScan(j) => {
            Ok(PartOutput::ScanCell(Box::new(cutting_scan::run_cell(j, index, progress, cancel)?)))
        }
        _ => Err(JobError::Invalid {
            field: "kind".into(),
            reason: format!("{} jobs are not split (part {index} requested)", spec.kind()),
        }),
    }
}

/// Merge the outputs of all parts (in index order) into the job's output.
pub fn merge(spec: &JobSpec, parts: Vec<PartOutput>) -> Result<JobOutput, JobError> {
    match spec {
        JobSpec::FrfSweep(j) => {
            let ps = parts
                .into_iter()
                .map(|p| match p {
                    PartOutput::FrfSweep(s) => Ok(s),
                    _ => Err(JobError::Internal("a sweep part of another kind".into())),
                })
                .collect::<Result<Vec<_>, _>>()?;
            Ok(JobOutput::FrfSweep(forced::merge_sweep(j, &ps)?))
        }
        JobSpec::ParametricMap(j) => {
            let cs = parts
                .into_iter()
                .map(|p| match p {
                    PartOutput::MapCell(c) => Ok(c),
                    _ => Err(JobError::Internal("a map part of another kind".into())),
                })
                .collect::<Result<Vec<_>, _>>()?;
            Ok(JobOutput::ParametricMap(map::merge(j, cs)?))
        }
        JobSpec::CuttingScan(j) => {
            let cs = parts
                .into_iter()
                .map(|p| match p {
                    PartOutput::ScanCell(c) => Ok(*c),
                    _ => Err(JobError::Internal("a scan part of another kind".into())),
                })
                .collect::<Result<Vec<_>, _>>()?;
            Ok(JobOutput::CuttingScan(Box::new(cutting_scan::merge(j, cs)?)))
        }
        _ => Err(JobError::Invalid { field: "kind".into(), reason: format!("{} jobs are not split", spec.kind()) }),
    }
}

/// Runs `n` independent cells of a split job on the rayon pool, reporting the share done, and returns them in index
/// order (the whole-job path of maps and scans; the service runs the same cells as parts).
pub(crate) fn run_cells<T: Send>(
    n: usize,
    progress: &dyn Progress,
    cell: impl Fn(usize) -> Result<T, JobError> + Sync,
) -> Result<Vec<T>, JobError> {
    use rayon::prelude::*;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let out: Vec<Result<T, JobError>> = (0..n)
        .into_par_iter()
        .map(|i| {
            let r = cell(i);
            let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress.report(d as f64 / n as f64);
            r
        })
        .collect();
    out.into_iter().collect()
}

/// Run a job to completion (or cancellation) on the calling thread.
pub fn run(spec: &JobSpec, progress: &dyn Progress, cancel: &dyn Cancel) -> Result<JobOutput, JobError> {
    if cancel.is_cancelled() {
        return Err(JobError::Cancelled);
    }
    let out = match spec {
        JobSpec::Modal(job) => JobOutput::Modal(modal::run(job)?),
        JobSpec::ForcedResponse(job) => JobOutput::ForcedResponse(Box::new(forced::run_forced(job, progress, cancel)?)),
        JobSpec::FrfSweep(job) => JobOutput::FrfSweep(forced::run_sweep(job, progress, cancel)?),
        JobSpec::ParametricMap(job) => JobOutput::ParametricMap(map::run(job, progress, cancel)?),
        JobSpec::Stability(job) => JobOutput::Stability(stability::run(job, progress, cancel)?),
        JobSpec::Cutting(job) => JobOutput::Cutting(Box::new(cutting::run(job, progress, cancel)?)),
        JobSpec::CuttingScan(job) => JobOutput::CuttingScan(Box::new(cutting_scan::run(job, progress, cancel)?)),
        JobSpec::OverhangLimit(job) => JobOutput::OverhangLimit(Box::new(overhang::run(job, progress, cancel)?)),
        JobSpec::RecordingAnalysis(job) => JobOutput::RecordingAnalysis(recordings::run(job, progress, cancel)?),
        JobSpec::Reconcile(job) => JobOutput::Reconcile(Box::new(reconcile::run(job, progress, cancel)?)),
    };
    progress.report(1.0);
    Ok(out)
}
