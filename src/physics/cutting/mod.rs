//! Regenerative boring simulated in time (issue 15 item 1): the tool's modes driven by the chip's force, with the
//! surface left one revolution earlier as the delayed input, and the tool leaving the cut when the chip vanishes.
//!
//! # Model
//! The modes are those of the stability kernel ([`crate::physics::stability::Mode`]: f_n, k, ζ and a direction α_j
//! from the surface normal n), and the force acts at β from n, with the same angle convention. Mode j's coordinate
//! q_j (displacement along its direction u_j) obeys
//!
//! ```text
//!     m_j q̈_j + 2 ζ_j m_j ω_j q̇_j + k_j q_j = cos(β − α_j) · F(t),      m_j = k_j / ω_j²,
//!     y(t) = Σ_j cos(α_j) q_j(t)                          (tool displacement along n, out of the cut),
//!     h(t) = h₀ + z(t − T) − y(t),   F(t) = K_f · a_p · max(h, 0),      T = 60 / n,
//!     z(t) = y(t)  while cutting (h > 0),   z(t) = z(t − T) + h₀  while out of the cut,
//! ```
//!
//! with h₀ the feed per revolution (the nominal chip thickness), a_p the depth of cut and z the surface left at the
//! tool's angular position, in the tool's coordinate. Before the start the surface is the nominal one (z = 0 for
//! t < 0) and the tool is at rest and undeflected: the cut begins with the chip's force switched on, the engagement
//! transient that a real cut starts with. Linearised about the steady cut, this is the stability kernel's
//! characteristic equation 1 + K_f a_p (1 − e^{−sT}) G_or(s) = 0, so the two can be compared exactly
//! ([`characteristic_root`]).
//!
//! # Integration
//! Classical fourth-order Runge–Kutta with a fixed step h = T / N, N a whole number of steps per revolution chosen so
//! that every mode has at least `steps_per_mode_period` steps per period. The delay is then a whole number of steps:
//! z(t − T) at the stage times t, t + h/2, t + h is a stored grid value or the cubic Hermite midpoint of two (value
//! and slope stored), fourth-order accurate like the integrator. Written here rather than with the impact solver's
//! adaptive Dormand–Prince: an adaptive step would need the surface interpolated at arbitrary past times and gains
//! nothing for a linear structure whose fastest mode fixes the step anyway. The impact damper's balls are in a kernel
//! of their own ([`simulate_with_balls`], module `balls`): the impact solver's modal bar, contact laws, friction and
//! gravity, integrated with its error-controlled Dormand–Prince pair and the surface history interpolated at the
//! stage times; without balls it integrates these same equations (unit-tested against this kernel).
//!
//! # Verdict
//! * the growth rate of the regenerative mode: the slope of ln RMS of y − y_eq over consecutive windows of four
//!   chatter periods, fitted over the last 60 % of the run while the tool stays in the cut (y_eq = K_f a_p h₀ Σ
//!   cos(β − α_j) cos α_j / k_j, the steady cut's deflection); chatter when it is positive;
//! * a tool that still leaves the cut in the settled window (the run's second half) chatters whatever the fit says
//!   (the regenerative mode grew until the chip broke off);
//! * the shop-floor criterion beside it: the RMS acceleration along n over the settled window against a limit
//!   (the thesis uses 100 m/s²), reported, not mixed into the verdict.

mod assess;
mod balls;
mod boundary;
mod root;
mod sim;

#[cfg(test)]
mod tests;

pub use assess::{CuttingRun, GrowthFit, Verdict, VerdictBasis};
pub use balls::{BallCut, BallCutStats, BallCuttingRun, simulate_with_balls};
pub use boundary::{SimulatedLimit, simulated_limit};
pub use root::{characteristic_root, characteristic_root_from};
pub use sim::simulate;

use std::f64::consts::PI;

use thiserror::Error;

use super::stability::{MAX_SPINDLE_SPEED_RPM, Mode, SpeedRange, StabilityError, StabilityProblem};

/// Most integration steps one run may take (≈ 1 GB·s of work at most; keeps a request from occupying a worker for
/// hours).
pub const MAX_STEPS: u64 = 40_000_000;
/// Fewest steps per period of the fastest mode accepted (below this RK4's phase error reaches 1e-4 per period).
pub const MIN_STEPS_PER_MODE_PERIOD: u32 = 16;
/// Most steps per period of the fastest mode accepted.
pub const MAX_STEPS_PER_MODE_PERIOD: u32 = 4096;
/// Default steps per period of the fastest mode.
pub const DEFAULT_STEPS_PER_MODE_PERIOD: u32 = 64;
/// Stored samples per period of the fastest mode (the series are decimated to this).
pub const SAMPLES_PER_MODE_PERIOD: u32 = 16;

/// A cut to simulate.
#[derive(Debug, Clone, PartialEq)]
pub struct CuttingProblem {
    /// Modes at the tool point (as for the stability kernel).
    pub modes: Vec<Mode>,
    /// Angle β of the cutting force from the surface normal (deg).
    pub force_angle_deg: f64,
    /// Specific cutting force K_f (N/m²).
    pub specific_cutting_force_n_m2: f64,
    /// Depth of cut a_p (m), the chip width of the force law.
    pub depth_of_cut_m: f64,
    /// Feed per revolution h₀ (m), the nominal chip thickness.
    pub feed_m_per_rev: f64,
    /// Spindle speed n (rev/min).
    pub spindle_speed_rpm: f64,
    /// Simulated duration (s).
    pub duration_s: f64,
    /// Steps per period of the fastest mode (at least; the step is also a whole fraction of a revolution).
    pub steps_per_mode_period: u32,
    /// Shop-floor criterion: RMS acceleration along n over the settled window above which the cut is called
    /// chatter by that criterion (m/s²); the thesis uses 100.
    pub rms_acceleration_limit_m_s2: f64,
}

/// Why a cutting simulation was refused or stopped.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CuttingError {
    /// The modes, angles or K_f are invalid (the stability kernel's checks, same field names).
    #[error(transparent)]
    Stability(#[from] StabilityError),
    /// A number that must be finite and > 0 is not.
    #[error("{field}: must be a finite number > 0, got {value}")]
    NotPositive { field: &'static str, value: f64 },
    /// A bounded number is outside its accepted interval.
    #[error("{field}: must lie in [{min}, {max}], got {value}")]
    OutOfRange { field: &'static str, value: f64, min: f64, max: f64 },
    /// The run would take more steps than one job may.
    #[error(
        "duration_s: {duration_s} s at {steps_per_revolution} steps per revolution needs {steps} steps, more than the {max} one run may take; shorten the run or lower steps_per_mode_period"
    )]
    TooManySteps { duration_s: f64, steps_per_revolution: u64, steps: u64, max: u64 },
    /// The error-controlled run with balls took more steps than one job may.
    #[error(
        "duration_s: the run with balls took more than {max} steps by t = {time_s} s of {duration_s} s; shorten the run or loosen relative_tolerance"
    )]
    TooManyAdaptiveSteps { duration_s: f64, time_s: f64, max: u64 },
    /// A bracket for the simulated limit does not contain a change of verdict.
    #[error("{field}: {reason}")]
    NoBracket { field: &'static str, reason: String },
    /// The impact damper's system is invalid (the impact solver's checks and field names).
    #[error("{field}: {reason}")]
    Damper { field: String, reason: String },
    /// The state overflowed (inputs too extreme for f64 arithmetic).
    #[error("the simulated state became non-finite at t = {time_s} s; the inputs are too extreme")]
    NonFinite { time_s: f64 },
    /// The caller cancelled the run.
    #[error("cancelled")]
    Cancelled,
}

fn require_positive(field: &'static str, value: f64) -> Result<f64, CuttingError> {
    if value.is_finite() && value > 0.0 { Ok(value) } else { Err(CuttingError::NotPositive { field, value }) }
}

/// Checks a problem without running it (the same checks as [`simulate`]).
pub fn validate_only(p: &CuttingProblem) -> Result<(), CuttingError> {
    validate(p).map(|_| ())
}

/// One mode with its two projections, as the integrator needs it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SimMode {
    pub omega_n_rad_s: f64,
    pub mass_kg: f64,
    pub two_zeta_omega: f64,
    pub omega_sq: f64,
    /// cos(β − α_j): the force's share on the mode.
    pub force_share: f64,
    /// cos(α_j): the mode's displacement along n.
    pub normal_share: f64,
    /// sin(α_j): the mode's displacement along the in-plane tangent t (n turned by +90° in the angles' sense).
    pub tangent_share: f64,
    pub stiffness_n_m: f64,
}

/// A validated problem.
#[derive(Debug, Clone)]
pub(crate) struct Validated {
    pub modes: Vec<SimMode>,
    pub k_f: f64,
    pub depth_m: f64,
    pub feed_m: f64,
    pub revolution_s: f64,
    pub steps_per_revolution: usize,
    pub step_s: f64,
    pub total_steps: usize,
    pub sample_every: usize,
}

impl Validated {
    /// y_eq, the steady cut's deflection along n (m): K_f a_p h₀ Σ cos(β − α_j) cos α_j / k_j.
    pub(crate) fn steady_deflection_m(&self) -> f64 {
        self.modes.iter().map(|m| m.force_share * m.normal_share / m.stiffness_n_m).sum::<f64>()
            * self.k_f
            * self.depth_m
            * self.feed_m
    }
}

/// The stability problem with the same modes, angles and K_f, over a speed range containing n.
pub(crate) fn stability_problem(p: &CuttingProblem) -> StabilityProblem {
    StabilityProblem {
        modes: p.modes.clone(),
        force_angle_deg: p.force_angle_deg,
        specific_cutting_force_n_m2: p.specific_cutting_force_n_m2,
        spindle_speed_rpm: SpeedRange { from_rpm: 0.5 * p.spindle_speed_rpm, to_rpm: p.spindle_speed_rpm },
        max_points_per_lobe: 100,
        lobe_depth_ceiling_m: None,
    }
}

fn cos_sin_deg(angle_deg: f64) -> (f64, f64) {
    let r = angle_deg.to_radians();
    (r.cos(), r.sin())
}

/// Checks every field (the modes, angles and K_f by the stability kernel's rules) and fixes the step.
pub(crate) fn validate(p: &CuttingProblem) -> Result<Validated, CuttingError> {
    let n = require_positive("spindle_speed_rpm", p.spindle_speed_rpm)?;
    if n > MAX_SPINDLE_SPEED_RPM {
        return Err(CuttingError::OutOfRange {
            field: "spindle_speed_rpm",
            value: n,
            min: 0.0,
            max: MAX_SPINDLE_SPEED_RPM,
        });
    }
    // The stability kernel's own validation of modes, directions and K_f (same field names, same limits).
    super::stability::validate_modes(&stability_problem(p))?;
    let depth_m = require_positive("cutting.depth_of_cut_m", p.depth_of_cut_m)?;
    let feed_m = require_positive("cutting.feed_m_per_rev", p.feed_m_per_rev)?;
    let duration_s = require_positive("duration_s", p.duration_s)?;
    require_positive("rms_acceleration_limit_m_s2", p.rms_acceleration_limit_m_s2)?;
    let spp = p.steps_per_mode_period;
    if !(MIN_STEPS_PER_MODE_PERIOD..=MAX_STEPS_PER_MODE_PERIOD).contains(&spp) {
        return Err(CuttingError::OutOfRange {
            field: "steps_per_mode_period",
            value: f64::from(spp),
            min: f64::from(MIN_STEPS_PER_MODE_PERIOD),
            max: f64::from(MAX_STEPS_PER_MODE_PERIOD),
        });
    }
    let (cb, sb) = cos_sin_deg(p.force_angle_deg);
    let modes: Vec<SimMode> = p
        .modes
        .iter()
        .map(|m| {
            let omega = 2.0 * PI * m.natural_frequency_hz;
            let (ca, sa) = cos_sin_deg(m.direction_deg);
            SimMode {
                omega_n_rad_s: omega,
                mass_kg: m.stiffness_n_m / (omega * omega),
                two_zeta_omega: 2.0 * m.damping_ratio * omega,
                omega_sq: omega * omega,
                force_share: cb * ca + sb * sa,
                normal_share: ca,
                tangent_share: sa,
                stiffness_n_m: m.stiffness_n_m,
            }
        })
        .collect();
    let omega_max = modes.iter().map(|m| m.omega_n_rad_s).fold(0.0, f64::max);
    let revolution_s = 60.0 / n;
    let step_max = 2.0 * PI / omega_max / f64::from(spp);
    let per_rev = (revolution_s / step_max).ceil().max(2.0);
    let total = (duration_s / (revolution_s / per_rev)).ceil();
    if !per_rev.is_finite() || !total.is_finite() || total > MAX_STEPS as f64 || per_rev > MAX_STEPS as f64 {
        return Err(CuttingError::TooManySteps {
            duration_s,
            steps_per_revolution: per_rev.min(u64::MAX as f64) as u64,
            steps: total.min(u64::MAX as f64) as u64,
            max: MAX_STEPS,
        });
    }
    let steps_per_revolution = per_rev as usize;
    let step_s = revolution_s / per_rev;
    Ok(Validated {
        modes,
        k_f: p.specific_cutting_force_n_m2,
        depth_m,
        feed_m,
        revolution_s,
        steps_per_revolution,
        step_s,
        total_steps: (total as usize).max(1),
        sample_every: (spp / SAMPLES_PER_MODE_PERIOD).max(1) as usize,
    })
}

#[cfg(test)]
mod tests_balls;
