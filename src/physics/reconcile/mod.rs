//! Reconciliation of simulation and measurement (issue 7): locate where the model and the recordings disagree,
//! name the left-out physics from a closed library, model it, and show the fit improve — and say so plainly when
//! nothing in the library beats the baseline beyond noise.
//!
//! The steps, one module each:
//! 1. [`features`] — *measure*: records (derived tables or recordings through `analyze_recording`) become features
//!    with uncertainties: frequencies, damping (whole decay and per time window), FRF peak amplitudes.
//! 2. [`run`] — *calibrate*: the declared-uncertain baseline parameters are fitted ([`fit`], Levenberg–Marquardt on
//!    the normalised residuals of [`forward`]), with validation folds for a held-out error.
//! 3. [`locate`] — *locate*: residuals per record, mode, band and time window, in words.
//! 4. [`candidates`] — *hypothesise*: the closed library ([`Candidate`]), each an [`Extension`] of the modal model
//!    (the machine-base mode as a coupled substructure in [`coupling`]).
//! 5. [`run`] — *fit and select*: every candidate (then pairs) with the baseline's parameters, BIC/AICc and held-out
//!    error, the acceptance rule of [`problem::AcceptanceRule`]; [`direction`] checks whether each candidate's
//!    physics moves the model toward the measurements at all (how a claim like "it is shear" is tested).
//! 6. [`report`], [`present`], [`plots`] — *report*: ranked candidates, verdict, before/after, SVG plots.
//!
//! The independent corpus generators that prove the method on concealed effects live outside the shipped library,
//! in `tests/corpora/support/truth/` (development corpus) and `tests/corpora/blind/` (the blind exam).
//!
//! Pure numerics: no I/O, no serde, no async. Deterministic: parallel work is collected in index order and every
//! random number comes from a seeded generator.

pub mod candidates;
pub mod chain;
pub mod context;
pub mod coupling;
pub mod direction;
pub mod discriminate;
pub mod features;
pub mod fit;
pub mod forward;
pub mod friction;
pub mod locate;
pub mod matching;
pub mod plots;
pub mod predicted;
pub mod present;
pub mod problem;
pub mod report;
pub mod run;
pub mod select;

pub use candidates::{Candidate, Extension};
pub use problem::{
    AcceptanceRule, Baseline, BaselineParameter, CavityGeometry, DampingModel, DerivedMode, ReconcileOptions,
    ReconcileProblem, RecordInput, RecordSource, Scale, UncertainParameter, Validation,
};
pub use report::ReconcileReport;
pub use run::reconcile;

use crate::physics::beam::BeamError;
use crate::physics::signal::SignalError;

/// Why a reconciliation could not produce a report.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReconcileError {
    /// An input is out of range; `field` is the job document's dotted path.
    #[error("{field}: {reason}")]
    Invalid { field: String, reason: String },
    /// A record's bar is not a valid beam, or its modal solve failed.
    #[error("record '{record}': {source}")]
    Beam { record: String, source: BeamError },
    /// A recording could not be analysed.
    #[error("record '{record}' (records[{index}]): recording analysis failed: {source}")]
    Recording { record: String, index: usize, source: SignalError },
    /// The analysis found no usable mode in a record.
    #[error("record '{record}': no usable mode was identified")]
    NoModes { record: String },
    /// No record could be used (every one was skipped); the reasons per record.
    #[error("no usable record: {reasons}")]
    NoUsableRecords { reasons: String },
    /// A numerical step failed (reported, never a panic).
    #[error("numerical failure: {0}")]
    Numerical(String),
    /// A plot could not be drawn.
    #[error("{0}")]
    Plot(String),
    #[error("cancelled")]
    Cancelled,
}
