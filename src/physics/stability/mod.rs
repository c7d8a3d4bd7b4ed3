//! Regenerative-chatter stability of turning and boring: stability lobe diagrams, the
//! absolute limit a_lim,min, and the safe depth of cut at a spindle speed.
//!
//! # Model
//! Classical one-regeneration-per-revolution theory (Tlusty; Altintas, *Manufacturing
//! Automation*, ch. 3; Schmitz & Smith, *Machining Dynamics*, turning chapter). The
//! dynamic chip thickness h = y(t − T) − y(t) (T = 60/n the revolution period, y the tool
//! displacement along the surface normal) drives the force F = K_f · a · h, so the
//! characteristic equation is
//!
//! ```text
//!     1 + K_f · a · (1 − e^(−iωT)) · G_or(iω) = 0,     G_or(ω) = Σ_j μ_j G_j(ω),
//!     G_j(ω) = 1 / (k_j (1 − r² + 2iζ_j r)),  r = ω/ω_nj.
//! ```
//!
//! Its roots on the imaginary axis give, for every chatter frequency ω_c with
//! Re G_or(ω_c) < 0,
//!
//! ```text
//!     a_lim = −1 / (2 K_f Re G_or(ω_c)),
//!     ψ = atan2(Im G_or, Re G_or) ∈ (−π, π],   ε = 3π + 2ψ reduced to (0, 2π),
//!     n_k = 60 ω_c / (2πk + ε)  rev/min,   k = 0, 1, 2, …   (ω_c in rad/s).
//! ```
//!
//! ε branch: for a single mode with μ > 0, chatter lies above resonance, Im G < 0,
//! ψ ∈ (−π, −π/2) and ε = 3π + 2ψ ∈ (π, 2π) needs no reduction; a mode with μ < 0
//! chatters below resonance, ψ ∈ (π/2, π] and ε = 3π + 2ψ − 4π ∈ (0, π]. Reducing to
//! (0, 2π) makes k = 0, 1, 2, … enumerate every solution exactly once (unit-tested).
//!
//! The thesis' Eq. (54), a_lim = (k/K_f)·2ζ(1+ζ), is the exact minimum of the SDOF
//! curve (attained at r = √(1+2ζ)); it is reported as `eq54_sdof_min_depth_m`. Its
//! Eq. (55) is misprinted and not used.
//!
//! # Angle convention
//! Both angles are measured from the surface normal n — the chip-thickness direction,
//! pointing from the cut surface into the tool, so that a tool displacement y along +n
//! thins the current chip — and both are positive in the same rotational sense. F is the
//! cutting force acting on the tool; for β = 0 it pushes the tool straight out of the cut.
//!
//! ```text
//!              n  (surface normal = chip-thickness direction)
//!              ^
//!              |         F  (cutting force on the tool, at β from n)
//!              |  β     /
//!              |       /              u_j  (direction of mode j, at α_j from n)
//!              |      /         __.-'
//!              |     /    __.-'
//!              |    / __-'    α_j
//!              |   /-'
//!     =========o=================================  cut surface
//!           tool tip      (β and α_j positive in the same sense, here clockwise)
//!
//!     μ_j = cos(β − α_j) · cos(α_j)
//! ```
//!
//! cos(β − α_j) projects the force onto mode j, cos(α_j) projects the mode's
//! displacement back onto n (Schmitz & Smith, turning stability). Altintas' shaping
//! example (force along the normal, modes at θ_j) is β = 0, α_j = θ_j, μ_j = cos²θ_j.
//! A plain SDOF is α = β = 0, μ = 1. A mode set whose μ_j are all 0, or whose oriented
//! receptance never has a negative real part, is rejected with
//! [`StabilityError::NoChatterPossible`].
//!
//! # What is computed, and how accurately
//! * `grid`: one adaptive chatter-frequency grid shared by all lobes (phase steps
//!   ≤ 0.01 rad, depth steps ≤ 1 %, dense patches at every resonance).
//! * `lobes`: every lobe k that reaches the speed range below the display ceiling; lobe
//!   points are exact evaluations, range ends solved exactly.
//! * `envelope`: the exact stability limit on a speed grid uniform in T plus exact lobe
//!   intersections and lobe minima; a_lim,min refined by golden section.
//! * `safe_depth`: envelope / safety factor at one speed (the factor must be ≥ 1; a
//!   factor below 1 is refused because it would recommend cuts beyond the limit), and
//!   the nearest deeper pocket peaks below and above plus the deepest speed in range.
//!
//! Cutting speed to spindle speed: [`rpm_from_cutting_speed`], n = v_c / (π D).

mod band;
mod envelope;
mod error;
mod grid;
mod lobes;
mod model;
mod numeric;
mod safe_depth;

#[cfg(test)]
mod acceptance_tests;
#[cfg(test)]
mod property_tests;
#[cfg(test)]
mod test_support;

pub use band::{BandQuery, LimitBand, MAX_DRAWS, ModeUncertainty, limit_band, normal_quantile};
pub use envelope::EnvelopePoint;
pub use error::StabilityError;
pub use lobes::{Lobe, LobePoint, MAX_LOBES};
pub use model::{
    DEFAULT_DEPTH_CEILING_RATIO, DIRECTIONAL_FACTOR_ZERO, MAX_MODES, MAX_POINTS_PER_LOBE, MAX_SPINDLE_SPEED_RPM,
    MIN_POINTS_PER_LOBE, Mode, NATURAL_FREQUENCY_RANGE_HZ, SPECIFIC_CUTTING_FORCE_RANGE_N_M2, STIFFNESS_RANGE_N_M,
    SpeedRange, StabilityProblem, directional_factor, rpm_from_cutting_speed,
};
pub use safe_depth::{BetterSpeed, BetterSpeedKind, SafeDepth, SafeDepthQuery, safe_depth};

use std::f64::consts::PI;

use error::check_result;
use grid::ChatterGrid;

/// A complete stability lobe diagram.
#[derive(Debug, Clone, PartialEq)]
pub struct StabilityDiagram {
    /// Lobe branches, ordered by lobe number then chatter frequency.
    pub lobes: Vec<Lobe>,
    /// Exact lower envelope (stability limit), ascending in speed, including the lobe
    /// intersections (pocket peaks) and the speeds of the lobe minima.
    pub envelope: Vec<EnvelopePoint>,
    /// a_lim,min: global minimum of a_lim over all chatter frequencies (m). Below this
    /// depth every speed is stable.
    pub min_depth_m: f64,
    /// Chatter frequency at a_lim,min (Hz).
    pub min_depth_chatter_frequency_hz: f64,
    /// Smallest envelope depth inside the speed range (m); equals `min_depth_m` when a
    /// lobe minimum falls inside the range.
    pub envelope_min_depth_m: f64,
    /// Speed of `envelope_min_depth_m` (rev/min).
    pub envelope_min_speed_rpm: f64,
    /// Thesis Eq. (54) for a single mode with μ > 0: 2kζ(1+ζ)/(K_f μ) (μ = 1 for a plain
    /// SDOF). `None` for several modes.
    pub eq54_sdof_min_depth_m: Option<f64>,
    /// Closed-form a_lim,min of each input mode acting alone: 2kζ(1+ζ)/(K_f μ) for
    /// μ > 0, 2kζ(1−ζ)/(K_f |μ|) for μ < 0 (chatter below resonance), `None` for μ = 0.
    pub mode_min_depth_m: Vec<Option<f64>>,
    /// μ_j of every input mode, in input order.
    pub directional_factors: Vec<f64>,
    /// Display ceiling applied to `lobes` (m).
    pub lobe_depth_ceiling_m: f64,
    /// Modelled chatter band (Hz), see the `grid` module docs.
    pub chatter_band_from_hz: f64,
    pub chatter_band_to_hz: f64,
}

/// Most lobe numbers that the top of the chatter band may reach at the lowest speed
/// (bounds the work of one fixed-speed root search).
const MAX_BAND_LOBES: u64 = 1_000_000;

/// Refuses speed ranges that would need more than [`MAX_LOBES`] lobes at the dominant
/// chatter frequency (k ≈ 60 ω_c / (2π n_min)), or more than 10⁶ at the top of the band.
fn check_lobe_count(grid: &ChatterGrid, from_rpm: f64) -> Result<(), StabilityError> {
    let lobes_at = |omega: f64| 60.0 * omega / (2.0 * PI * from_rpm);
    for (k_est, max_lobes) in
        [(lobes_at(grid.global_min.omega_rad_s), MAX_LOBES), (lobes_at(grid.omega_hi_rad_s), MAX_BAND_LOBES)]
    {
        if k_est.is_nan() || k_est > max_lobes as f64 {
            return Err(StabilityError::TooManyLobes {
                from_rpm,
                lobe_count: k_est.min(u64::MAX as f64) as u64,
                max_lobes,
            });
        }
    }
    Ok(())
}

fn mode_min_depths(p: &StabilityProblem, mu: &[f64]) -> Vec<Option<f64>> {
    p.modes
        .iter()
        .zip(mu)
        .map(|(m, &mu)| {
            let z = m.damping_ratio;
            let base = 2.0 * m.stiffness_n_m * z / (p.specific_cutting_force_n_m2 * mu.abs());
            if mu > 0.0 {
                Some(base * (1.0 + z))
            } else if mu < 0.0 {
                Some(base * (1.0 - z))
            } else {
                None
            }
        })
        .collect()
}

/// Validates the modes, directions and K_f of `p` (and its speed range) by the rules of every stability
/// computation, for kernels that reuse them (the time-domain cutting simulation).
pub(crate) fn validate_modes(p: &StabilityProblem) -> Result<(), StabilityError> {
    model::validate_problem(p).map(|_| ())
}

/// Computes the stability lobe diagram of `p`.
pub fn stability_diagram(p: &StabilityProblem) -> Result<StabilityDiagram, StabilityError> {
    let sys = model::validate_problem(p)?;
    let range = p.spindle_speed_rpm;
    let grid = ChatterGrid::build(&sys, range.to_rpm)?;
    check_lobe_count(&grid, range.from_rpm)?;
    let min_depth_m = grid.global_min.depth_m;
    let ceiling_m = match p.lobe_depth_ceiling_m {
        Some(d) => d,
        None => check_result("lobe depth ceiling", DEFAULT_DEPTH_CEILING_RATIO * min_depth_m)?,
    };
    let lobes = lobes::build_lobes(&sys, &grid, &range, ceiling_m, p.max_points_per_lobe)?;
    let envelope = envelope::build_envelope(&sys, &grid, &range, "spindle_speed_rpm")?;
    let env_min = envelope.iter().min_by(|a, b| a.depth_m.total_cmp(&b.depth_m)).copied().ok_or(
        StabilityError::NoLimitAtSpeed { field: "spindle_speed_rpm".to_owned(), spindle_speed_rpm: range.from_rpm },
    )?;
    let mode_min_depth_m = mode_min_depths(p, &sys.directional_factors);
    let eq54_sdof_min_depth_m = match (p.modes.len(), sys.directional_factors.first()) {
        (1, Some(&mu)) if mu > 0.0 => mode_min_depth_m[0],
        _ => None,
    };
    for d in mode_min_depth_m.iter().flatten() {
        check_result("closed-form mode minimum depth", *d)?;
    }
    Ok(StabilityDiagram {
        lobes,
        envelope,
        min_depth_m,
        min_depth_chatter_frequency_hz: grid.global_min.omega_rad_s / (2.0 * PI),
        envelope_min_depth_m: env_min.depth_m,
        envelope_min_speed_rpm: env_min.spindle_speed_rpm,
        eq54_sdof_min_depth_m,
        mode_min_depth_m,
        directional_factors: sys.directional_factors.clone(),
        lobe_depth_ceiling_m: ceiling_m,
        chatter_band_from_hz: grid.omega_lo_rad_s / (2.0 * PI),
        chatter_band_to_hz: grid.omega_hi_rad_s / (2.0 * PI),
    })
}

/// The exact stability limit (envelope value, limiting lobe, chatter frequency) at one
/// spindle speed inside the problem's range, without building the whole diagram.
pub fn limit_depth_at(p: &StabilityProblem, spindle_speed_rpm: f64) -> Result<EnvelopePoint, StabilityError> {
    let sys = model::validate_problem(p)?;
    let range = p.spindle_speed_rpm;
    error::require_positive("spindle_speed_rpm", spindle_speed_rpm)?;
    if !range.contains(spindle_speed_rpm) {
        return Err(StabilityError::SpeedOutsideRange {
            field: "spindle_speed_rpm".to_owned(),
            value: spindle_speed_rpm,
            from_rpm: range.from_rpm,
            to_rpm: range.to_rpm,
        });
    }
    let grid = ChatterGrid::build(&sys, range.to_rpm)?;
    check_lobe_count(&grid, range.from_rpm)?;
    envelope::limit_at_speed(&sys, &grid, spindle_speed_rpm)
        .ok_or(StabilityError::NoLimitAtSpeed { field: "spindle_speed_rpm".to_owned(), spindle_speed_rpm })
}
