//! Impact-damper bar: balls in an axial cavity of a vibrating modal bar (thesis Sections 3.1.2, 4.2.1; Eqs. 38–49).
//!
//! The bar is its first N mass-normalised modes in the radial X and tangential Y planes (Eq. 48) with modal damping
//! ζ_i (Eq. 49); each ball j has x, y and spin (3 DOF) at its axial position z_j and touches the cavity wall when its
//! centre's offset from the moving cavity centre Σ Φ_i(z_j) q_i exceeds the radial free travel c. Normal forces come
//! from a [`ContactLaw`], tangential forces from regularised Coulomb friction on the relative velocity of the
//! contact points (ball spin included); the reactions load the modes through Φ_i(z_j).
//!
//! Integration is hybrid and event driven ([`sim`]): while no ball touches the wall, the bar is linear and the balls
//! fly ballistically, so both are propagated **exactly** (closed-form damped-oscillator and parabolic motion) and
//! contact onsets are found by bracketing the gap function; while any ball touches, the coupled system is integrated
//! by an embedded Dormand–Prince 5(4) pair with error control, and releases/onsets are located on its dense output.
//! The approach speed δ̇⁻ of every contact is therefore the real one at the located onset.

pub mod excitation;
pub mod free;
mod rhs;
pub mod rk;
mod sampler;
pub mod sim;
pub mod state;
pub mod timing;

pub use excitation::{Excitation, ForceSeries, HarmonicForce};
pub(crate) use rhs::tanh_fast;
pub use sim::{BallState, BallStats, EnergyLedger, InitialState, RunSettings, SimOutput, SolverStats, simulate};

use crate::physics::contact::ContactLaw;

/// One bending mode as the impact model sees it (both planes share it, thesis Section 4.2.3).
#[derive(Debug, Clone, PartialEq)]
pub struct ModalDof {
    pub omega_rad_s: f64,
    pub damping_ratio: f64,
    /// Φ_i at the tip [1/√kg].
    pub phi_tip: f64,
}

/// One ball.
#[derive(Debug, Clone, PartialEq)]
pub struct Ball {
    pub mass_kg: f64,
    pub radius_m: f64,
    /// Moment of inertia about the bar axis [kg·m²] (solid sphere: 2/5 m r²).
    pub inertia_kg_m2: f64,
    /// Φ_i(z_j) of every mode at the ball centre.
    pub phi: Vec<f64>,
}

/// Regularised Coulomb friction F_t = −μ F_n tanh(v_t / v_reg).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Friction {
    pub coefficient: f64,
    /// Slip-speed scale of the tanh regularisation [m/s] (removes the sign discontinuity; see README).
    pub regularisation_speed_m_s: f64,
}

/// The bar + balls system.
#[derive(Debug, Clone, PartialEq)]
pub struct ImpactSystem {
    pub modes: Vec<ModalDof>,
    pub balls: Vec<Ball>,
    /// Radial free travel of a ball centre, c = (D_cavity − d_ball)/2 [m].
    pub free_travel_m: f64,
    /// Hertz constant K [N/m^1.5] of the ball–cavity pair.
    pub hertz_constant: f64,
    pub law: ContactLaw,
    pub friction: Friction,
    /// Gravity in the cross-section plane [m/s²], (g_x, g_y); the thesis's Eq. (47) has (0, −9.81).
    pub gravity_m_s2: [f64; 2],
    /// Approach speeds below this are raised to it [m/s]: the dissipative laws divide by δ̇⁻, and a resting ball
    /// would otherwise get an unbounded damping coefficient. Counted in the statistics.
    pub approach_speed_floor_m_s: f64,
}

/// Errors of the impact model and its integration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImpactError {
    #[error("{field}: {reason}")]
    Invalid { field: String, reason: String },
    #[error("step size {step_s:e} s fell below the minimum at t = {time_s} s")]
    StepSizeTooSmall { time_s: f64, step_s: f64 },
    #[error("more than {max_steps} steps; raise the limit or shorten the run")]
    TooManySteps { max_steps: u64 },
    #[error("the state became non-finite at t = {time_s} s")]
    NonFinite { time_s: f64 },
    #[error("cancelled")]
    Cancelled,
}

impl ImpactError {
    pub fn invalid(field: impl Into<String>, reason: String) -> Self {
        ImpactError::Invalid { field: field.into(), reason }
    }
}

impl ImpactSystem {
    /// Check the physical ranges (field names as in the job document).
    pub fn validate(&self) -> Result<(), ImpactError> {
        if self.modes.is_empty() {
            return Err(ImpactError::invalid("modes", "at least one mode".into()));
        }
        for (i, m) in self.modes.iter().enumerate() {
            if !(m.omega_rad_s.is_finite() && m.omega_rad_s > 0.0) {
                return Err(ImpactError::invalid(format!("modes[{i}]"), "frequency must be > 0".into()));
            }
            if !(m.damping_ratio.is_finite() && m.damping_ratio >= 0.0 && m.damping_ratio < 1.0) {
                return Err(ImpactError::invalid(
                    format!("modal_damping[{i}]"),
                    format!("must be in [0, 1), got {}", m.damping_ratio),
                ));
            }
        }
        if !(self.free_travel_m.is_finite() && self.free_travel_m > 0.0) {
            return Err(ImpactError::invalid(
                "damper.cavity_diameter_m",
                "the ball must be smaller than the cavity".into(),
            ));
        }
        for (j, b) in self.balls.iter().enumerate() {
            if b.phi.len() != self.modes.len() {
                return Err(ImpactError::invalid(format!("damper.balls[{j}]"), "needs Φ for every mode".into()));
            }
            if !(b.mass_kg > 0.0 && b.mass_kg.is_finite() && b.inertia_kg_m2 > 0.0 && b.radius_m > 0.0) {
                return Err(ImpactError::invalid(
                    format!("damper.balls[{j}]"),
                    "mass, radius and inertia must be > 0".into(),
                ));
            }
        }
        if !(self.hertz_constant.is_finite() && self.hertz_constant > 0.0) {
            return Err(ImpactError::invalid("damper.contact", "Hertz constant must be > 0".into()));
        }
        if !(self.friction.coefficient.is_finite() && self.friction.coefficient >= 0.0) {
            return Err(ImpactError::invalid(
                "damper.friction_coefficient",
                format!("must be >= 0, got {}", self.friction.coefficient),
            ));
        }
        if !(self.friction.regularisation_speed_m_s.is_finite() && self.friction.regularisation_speed_m_s > 0.0) {
            return Err(ImpactError::invalid("damper.friction_regularisation_m_s", "must be > 0".into()));
        }
        if !(self.approach_speed_floor_m_s.is_finite() && self.approach_speed_floor_m_s > 0.0) {
            return Err(ImpactError::invalid("damper.approach_speed_floor_m_s", "must be > 0".into()));
        }
        if self.gravity_m_s2.iter().any(|g| !g.is_finite()) {
            return Err(ImpactError::invalid("damper.gravity_m_s2", "must be finite".into()));
        }
        if let Some(e) = self.law.restitution()
            && !(e > 0.0 && e <= 1.0)
        {
            return Err(ImpactError::invalid("damper.restitution", format!("must be in (0, 1], got {e}")));
        }
        Ok(())
    }

    /// Number of modal coordinates (modes × 2 planes).
    pub fn n_q(&self) -> usize {
        2 * self.modes.len()
    }
}

#[cfg(test)]
mod tests;
