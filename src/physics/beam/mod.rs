//! Bending of a boring bar: the beam model, its exact modal solution and an independent finite-element check.
//!
//! * [`model`]: the general beam (spans, foundations, attachments, supports, theory).
//! * [`boring_bar`]: the thesis's bar-in-a-bushing and its extensions, built into a [`BeamModel`].
//! * [`dsm`]: exact dynamic stiffness of short matrix-exponential pieces + Wittrick–Williams count (the general
//!   path: any theory, the reference).
//! * `member` + `fast`: closed-form Euler–Bernoulli members, analytic J0, count-bracketed Brent iteration (the
//!   production path for Euler–Bernoulli models).
//! * [`modal`]: frequencies, mass-normalised shapes, static stiffness, receptance.
//! * [`fem`]: Hermite / Timoshenko finite elements with consistent mass, used to cross-check the exact path.

pub mod boring_bar;
pub mod dsm;
mod fast;
pub use fast::GENERAL_PATH_STIFF_LIMIT;
pub mod fem;
mod member;
pub mod modal;
pub mod model;
mod roots;

#[cfg(test)]
mod tests;

pub use boring_bar::{BoreSpec, BoringBar, ClampSegment, ClampSpec, PointMassSpec};
pub use modal::{MAX_MODES, ModalSolution, Mode, SolverDiagnostics, static_tip_stiffness};
pub use model::{Attachment, BeamModel, BeamTheory, EndSupport, Material, Section, Span};

/// Errors of the beam models and solvers.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BeamError {
    /// An input is out of its physical range; `field` is the dotted path of the job document's name.
    #[error("{field}: {reason}")]
    Invalid { field: String, reason: String },
    /// The bar can move as a rigid body (no foundation, clamp or spring holds it).
    #[error("the bar is not held: it needs a foundation, a clamped/pinned end or springs to have a static stiffness")]
    NotSupported,
    /// A numerical step failed; carries the frequency where it happened.
    #[error("numerical failure: {what} (at ω = {omega_rad_s} rad/s)")]
    Numerical { what: &'static str, omega_rad_s: f64 },
}

impl BeamError {
    pub fn invalid(field: impl Into<String>, reason: String) -> Self {
        BeamError::Invalid { field: field.into(), reason }
    }
}
