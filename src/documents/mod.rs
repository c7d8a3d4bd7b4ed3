//! Wire types, a layer of their own below the service and the CLI: the job documents accepted by `boresim run` and
//! `POST /v1/jobs`, the result documents, the recording-set manifest and the API envelopes.
//!
//! Architecture invariant: this is the only place that knows JSON shapes. Every document is parsed with
//! `deny_unknown_fields` (a typo is an error, not a silently ignored option) and converted with `TryFrom` into a
//! validated [`JobSpec`]; every error names the offending field as a JSON pointer.

pub mod api;
pub mod bar;
pub mod cutting;
pub mod forced;
pub mod forced_result;
pub mod manifest;
pub mod map;
pub mod modal;
pub mod overhang;
pub mod patch;
pub mod problem;
pub mod reconcile;
pub mod reconcile_result;
pub mod recordings;
pub mod stability;
pub mod stability_band;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::jobs::{JobError, JobOutput, JobSpec, PartOutput};
use crate::physics::beam::BeamError;

/// An input error: the JSON pointer of the offending field and the reason.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{pointer}: {reason}")]
pub struct DtoError {
    pub pointer: String,
    pub reason: String,
}

impl DtoError {
    pub fn new(pointer: impl Into<String>, reason: String) -> Self {
        DtoError { pointer: pointer.into(), reason }
    }

    /// A job's construction error as this document's error: an input error gets its field's pointer, anything else
    /// its message at the document root.
    pub fn from_job(e: JobError) -> Self {
        job_error_pointer(&e).unwrap_or_else(|| DtoError::new("", e.to_string()))
    }

    /// Map a domain validation error (dotted names such as `clamp.segments[1].length_m`) to this document's
    /// pointers; model extensions live under `model_prefix`.
    pub fn from_beam(e: BeamError, model_prefix: &str) -> Self {
        match e {
            BeamError::Invalid { field, reason } => DtoError { pointer: pointer_of(&field, model_prefix), reason },
            other => DtoError { pointer: String::new(), reason: other.to_string() },
        }
    }
}

/// `a.b[2].c` → `/a/b/2/c`, with model extensions under `model_prefix` and the mouth spring under `/clamp`.
pub fn pointer_of(dotted: &str, model_prefix: &str) -> String {
    let mut p = String::new();
    let first = dotted.split(['.', '[']).next().unwrap_or("");
    match first {
        "bore" | "tip_mass" | "point_masses" => p.push_str(model_prefix),
        "mouth_rotational_spring_n_m_rad" => p.push_str("/clamp"),
        _ => {}
    }
    for part in dotted.split('.') {
        for (i, piece) in part.split('[').enumerate() {
            let piece = if i > 0 { piece.trim_end_matches(']') } else { piece };
            if !piece.is_empty() {
                p.push('/');
                p.push_str(piece);
            }
        }
    }
    p
}

/// A job document: the same JSON for `boresim run JOB.json` and `POST /v1/jobs`.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum JobDocument {
    /// Natural frequencies, mode shapes, stiffness (and an optional FRF) of a bar in its clamp.
    Modal(modal::ModalJobDoc),
    /// One harmonic excitation (or force series) of the bar with or without impact damper.
    ForcedResponse(forced::ForcedResponseJobDoc),
    /// |G| over a range of Ω/ω1, peak and equivalent damping (standard and/or impact-damper bar).
    FrfSweep(forced::FrfSweepJobDoc),
    /// Peak response and ζ_eq of the damped bar over a grid of design/load parameters.
    ParametricMap(map::ParametricMapJobDoc),
    /// Stability lobe diagram from explicit modes or the bar model (with the damper's ζ_eq when given).
    Stability(stability::StabilityJobDoc),
    /// One boring cut simulated in time: regenerative chip, tool leaving the cut, verdict and the linear answer.
    Cutting(Box<cutting::CuttingJobDoc>),
    /// Simulated stability over depth × spindle speed (cells are parts), the simulated boundary over the lobes.
    CuttingScan(Box<cutting::CuttingScanJobDoc>),
    /// The longest stable overhang of a bar family for one cut, by the linear route and by simulation.
    OverhangLimit(Box<overhang::OverhangLimitJobDoc>),
    /// Hammer tests, free decays and cutting records in: frequencies, damping, stiffness, FRFs out.
    RecordingAnalysis(recordings::RecordingAnalysisJobDoc),
    /// Locate, explain and model the mismatch between simulation and measured recordings.
    Reconcile(Box<reconcile::ReconcileJobDoc>),
}

impl JobDocument {
    /// Recording files the document references (to be resolved before [`to_spec`]).
    pub fn file_refs(&self) -> Vec<String> {
        match self {
            JobDocument::RecordingAnalysis(d) => d.file_refs(),
            JobDocument::Reconcile(d) => d.file_refs(),
            _ => Vec::new(),
        }
    }
}

/// Validate a document into a job, reading referenced recording files through `files`.
pub fn to_spec(doc: &JobDocument, files: &dyn recordings::FileResolver) -> Result<JobSpec, DtoError> {
    match doc {
        JobDocument::RecordingAnalysis(d) => Ok(JobSpec::RecordingAnalysis(d.to_job(files)?)),
        JobDocument::Reconcile(d) => Ok(JobSpec::Reconcile(Box::new(d.to_job(files)?))),
        other => JobSpec::try_from(other),
    }
}

impl TryFrom<&JobDocument> for JobSpec {
    type Error = DtoError;
    fn try_from(doc: &JobDocument) -> Result<Self, DtoError> {
        Ok(match doc {
            JobDocument::Modal(d) => JobSpec::Modal(d.try_into()?),
            JobDocument::ForcedResponse(d) => JobSpec::ForcedResponse(d.try_into()?),
            JobDocument::FrfSweep(d) => JobSpec::FrfSweep(d.try_into()?),
            JobDocument::ParametricMap(d) => JobSpec::ParametricMap(d.try_into()?),
            JobDocument::Stability(d) => JobSpec::Stability(d.try_into()?),
            JobDocument::Cutting(d) => JobSpec::Cutting(d.as_ref().try_into()?),
            JobDocument::CuttingScan(d) => JobSpec::CuttingScan(d.as_ref().try_into()?),
            JobDocument::OverhangLimit(d) => JobSpec::OverhangLimit(Box::new(d.as_ref().try_into()?)),
            JobDocument::RecordingAnalysis(d) => JobSpec::RecordingAnalysis(d.to_job(&recordings::NoFiles)?),
            JobDocument::Reconcile(d) => JobSpec::Reconcile(Box::new(d.to_job(&recordings::NoFiles)?)),
        })
    }
}

/// A job's result document.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum JobResultDoc {
    Modal(modal::ModalResultDoc),
    ForcedResponse(Box<forced_result::ForcedResponseResultDoc>),
    FrfSweep(forced_result::FrfSweepResultDoc),
    ParametricMap(map::ParametricMapResultDoc),
    Stability(stability::StabilityResultDoc),
    Cutting(Box<cutting::CuttingResultDoc>),
    CuttingScan(Box<cutting::CuttingScanResultDoc>),
    OverhangLimit(Box<overhang::OverhangLimitResultDoc>),
    RecordingAnalysis(recordings::RecordingAnalysisResultDoc),
    Reconcile(Box<reconcile_result::ReconcileResultDoc>),
}

impl From<&JobOutput> for JobResultDoc {
    fn from(out: &JobOutput) -> Self {
        match out {
            JobOutput::Modal(m) => JobResultDoc::Modal(m.into()),
            JobOutput::ForcedResponse(f) => JobResultDoc::ForcedResponse(Box::new(f.as_ref().into())),
            JobOutput::FrfSweep(f) => JobResultDoc::FrfSweep(f.into()),
            JobOutput::ParametricMap(m) => JobResultDoc::ParametricMap(m.into()),
            JobOutput::Stability(s) => JobResultDoc::Stability(s.into()),
            JobOutput::Cutting(c) => JobResultDoc::Cutting(Box::new(c.as_ref().into())),
            JobOutput::CuttingScan(c) => JobResultDoc::CuttingScan(Box::new(c.as_ref().into())),
            JobOutput::OverhangLimit(o) => JobResultDoc::OverhangLimit(Box::new(o.as_ref().into())),
            JobOutput::RecordingAnalysis(r) => JobResultDoc::RecordingAnalysis(r.into()),
            JobOutput::Reconcile(r) => JobResultDoc::Reconcile(Box::new(r.as_ref().into())),
        }
    }
}

/// The persisted form of one part of a split job ([`crate::jobs::PartOutput`]); round-trips through JSON so that
/// any worker can store a part and any other can merge them.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PartResultDoc {
    FrfSweep(forced_result::SweepPartDoc),
    MapCell(map::MapCellDoc),
    ScanCell(Box<cutting::ScanCellDoc>),
}

impl From<&PartOutput> for PartResultDoc {
    fn from(p: &PartOutput) -> Self {
        match p {
            PartOutput::FrfSweep(s) => PartResultDoc::FrfSweep(s.into()),
            PartOutput::MapCell(c) => PartResultDoc::MapCell(c.into()),
            PartOutput::ScanCell(c) => PartResultDoc::ScanCell(Box::new(c.as_ref().into())),
        }
    }
}

impl TryFrom<&PartResultDoc> for PartOutput {
    type Error = DtoError;
    fn try_from(p: &PartResultDoc) -> Result<Self, DtoError> {
        Ok(match p {
            PartResultDoc::FrfSweep(s) => PartOutput::FrfSweep(s.into()),
            PartResultDoc::MapCell(c) => PartOutput::MapCell(c.into()),
            PartResultDoc::ScanCell(c) => PartOutput::ScanCell(Box::new(c.as_ref().try_into()?)),
        })
    }
}

/// Map a job failure that concerns the input to a pointer (validation done inside a solver), otherwise `None`.
pub fn job_error_pointer(e: &JobError) -> Option<DtoError> {
    match e {
        JobError::Beam(BeamError::Invalid { field, reason }) => {
            Some(DtoError { pointer: pointer_of(field, "/model"), reason: reason.clone() })
        }
        JobError::Invalid { field, reason } => {
            Some(DtoError { pointer: pointer_of(field, "/model"), reason: reason.clone() })
        }
        _ => None,
    }
}

/// The cause and numbers of a computation failure (`None` for input errors, which [`job_error_pointer`] names, for
/// cancellation and for internal errors).
pub fn job_failure_details(e: &JobError) -> Option<api::FailureDetailsDoc> {
    use crate::physics::impact::ImpactError;
    use crate::physics::reconcile::ReconcileError;
    use crate::physics::stability::StabilityError;
    use api::FailureDetailsDoc as D;
    let beam = |b: &BeamError, record: Option<&String>| match b {
        BeamError::NotSupported => Some(D::BarNotHeld { record: record.cloned() }),
        BeamError::Numerical { what, omega_rad_s } => {
            Some(D::BeamNumerical { what: (*what).to_string(), omega_rad_s: *omega_rad_s, record: record.cloned() })
        }
        BeamError::Invalid { .. } => None,
    };
    match e {
        JobError::Beam(b) => beam(b, None),
        JobError::Impact(i) => match i {
            ImpactError::StepSizeTooSmall { time_s, step_s } => {
                Some(D::StepSizeTooSmall { time_s: *time_s, step_s: *step_s })
            }
            ImpactError::TooManySteps { max_steps } => Some(D::TooManySteps { max_steps: *max_steps }),
            ImpactError::NonFinite { time_s } => Some(D::NonFiniteState { time_s: *time_s }),
            ImpactError::Invalid { .. } | ImpactError::Cancelled => None,
        },
        JobError::Stability(StabilityError::NonFiniteResult { quantity, value }) => {
            Some(D::NonFiniteIntermediate { quantity: (*quantity).to_string(), value: value.to_string() })
        }
        JobError::Reconcile(r) => match r {
            ReconcileError::Beam { record, source } => beam(source, Some(record)),
            ReconcileError::NoModes { record } => Some(D::NoModesInRecord { record: record.clone() }),
            ReconcileError::NoUsableRecords { reasons } => Some(D::NoUsableRecords { reasons: reasons.clone() }),
            ReconcileError::Numerical(what) => Some(D::Numerical { what: what.clone() }),
            ReconcileError::Plot(what) => Some(D::Plot { what: what.clone() }),
            ReconcileError::Invalid { .. } | ReconcileError::Recording { .. } | ReconcileError::Cancelled => None,
        },
        JobError::Stability(_) | JobError::Invalid { .. } | JobError::Cancelled | JobError::Internal(_) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failures_keep_their_numbers() {
        use crate::physics::impact::ImpactError;
        use api::FailureDetailsDoc as D;
        let e = JobError::Impact(ImpactError::StepSizeTooSmall { time_s: 0.25, step_s: 1e-15 });
        let d = job_failure_details(&e).unwrap();
        assert_eq!(d, D::StepSizeTooSmall { time_s: 0.25, step_s: 1e-15 });
        let v = serde_json::to_value(&d).unwrap();
        assert_eq!(v, serde_json::json!({"cause": "step_size_too_small", "time_s": 0.25, "step_s": 1e-15}));
        let e = JobError::Stability(crate::physics::stability::StabilityError::NonFiniteResult {
            quantity: "a_lim",
            value: f64::NAN,
        });
        assert_eq!(
            job_failure_details(&e),
            Some(D::NonFiniteIntermediate { quantity: "a_lim".into(), value: "NaN".into() })
        );
        let e = JobError::Reconcile(crate::physics::reconcile::ReconcileError::Beam {
            record: "L/D 7".into(),
            source: BeamError::NotSupported,
        });
        assert_eq!(job_failure_details(&e), Some(D::BarNotHeld { record: Some("L/D 7".into()) }));
        // input errors are named by pointer, not here
        let e = JobError::Invalid { field: "bar.overhang_m".into(), reason: "must be > 0".into() };
        assert_eq!(job_failure_details(&e), None);
        assert_eq!(job_failure_details(&JobError::Internal("x".into())), None);
    }

    #[test]
    fn pointers_follow_the_document() {
        assert_eq!(pointer_of("bar.overhang_m", "/model"), "/bar/overhang_m");
        assert_eq!(pointer_of("clamp.segments[1].length_m", "/model"), "/clamp/segments/1/length_m");
        assert_eq!(pointer_of("point_masses[0].mass_kg", "/model"), "/model/point_masses/0/mass_kg");
        assert_eq!(pointer_of("mouth_rotational_spring_n_m_rad", "/model"), "/clamp/mouth_rotational_spring_n_m_rad");
        assert_eq!(pointer_of("modes", "/model"), "/modes");
    }
}
