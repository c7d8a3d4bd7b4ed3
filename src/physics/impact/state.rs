//! The public state and result types of an impact-damper run: the initial state, the run settings, and what a run
//! returns (time series, RMS, energy ledger, per-ball and integrator statistics). Separate from [`super::sim`] so
//! that the driver file holds only the integration; these types are what callers (jobs, DTOs) name.

use super::ImpactError;
use super::free::BallState;

/// Full initial state: modal coordinates q, q̇ (index 2·mode + plane, plane 0 = X) and the balls.
#[derive(Debug, Clone, PartialEq)]
pub struct InitialState {
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub balls: Vec<BallState>,
    /// The contact law's memory: the approach speed δ̇⁻ [m/s] of each ball's open contact (`None`: not touching).
    /// Empty, or one entry per ball. A final state carries it, so a run continued from it is the same hybrid
    /// system as one uninterrupted run; a ball that starts touching without it takes its normal speed (at least
    /// the floor) as δ̇⁻ — for a ball resting on the wall that is the floor, i.e. a very stiff dashpot.
    pub contact_approach_speed_m_s: Vec<Option<f64>>,
}

impl InitialState {
    /// A state with no open contacts recorded.
    pub fn new(q: Vec<f64>, qd: Vec<f64>, balls: Vec<BallState>) -> Self {
        InitialState { q, qd, balls, contact_approach_speed_m_s: Vec::new() }
    }
}

/// How long and how finely to run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSettings {
    /// End time [s].
    pub t_end_s: f64,
    /// Start of the measured (post-transient) window [s].
    pub t_measure_from_s: f64,
    /// Output / RMS sampling step [s].
    pub sample_dt_s: f64,
    /// Largest number of points in the returned (decimated) time series.
    pub max_output_points: usize,
    /// Relative tolerance of the contact-phase integrator.
    pub rtol: f64,
    /// Step limit (all phases).
    pub max_steps: u64,
    /// Number of equal windows of the measured span whose RMS values are reported (settling check).
    pub windows: usize,
}

impl RunSettings {
    /// Check the run length, window, sampling step and tolerance (field names as in the job document).
    pub(super) fn validate(&self) -> Result<(), ImpactError> {
        if !(self.t_end_s.is_finite() && self.t_end_s > 0.0) {
            return Err(ImpactError::invalid("duration", format!("must be > 0, got {} s", self.t_end_s)));
        }
        if !(self.t_measure_from_s >= 0.0 && self.t_measure_from_s < self.t_end_s) {
            return Err(ImpactError::invalid("transient", "the measured window must be inside the run".into()));
        }
        if !(self.sample_dt_s > 0.0 && self.sample_dt_s < self.t_end_s - self.t_measure_from_s) {
            return Err(ImpactError::invalid("sample_dt_s", "must be > 0 and shorter than the measured window".into()));
        }
        if !(self.rtol > 1e-13 && self.rtol < 1e-2) {
            return Err(ImpactError::invalid(
                "relative_tolerance",
                format!("must be in (1e-13, 1e-2), got {}", self.rtol),
            ));
        }
        Ok(())
    }
}

/// Integrator statistics, reported with every result.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SolverStats {
    pub steps: u64,
    pub rejected_steps: u64,
    pub rhs_evaluations: u64,
    pub contacts: u64,
    pub min_step_s: f64,
    pub free_flight_intervals: u64,
    /// Onsets located (bracket refinements).
    pub events_located: u64,
    /// Near-grazing approaches that stayed unresolved at the finest subdivision (< 1.7e-9·c from the wall).
    pub grazing_unresolved: u64,
}

/// Energy ledger over the whole run [J]; it must close: W = D_modal + D_contact + D_friction + ΔE.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EnergyLedger {
    pub external_work_j: f64,
    pub modal_damping_loss_j: f64,
    pub contact_dissipation_j: f64,
    pub friction_loss_j: f64,
    /// Change of bar kinetic + strain energy.
    pub delta_bar_energy_j: f64,
    /// Change of ball kinetic (translation + spin) + gravitational potential energy.
    pub delta_ball_energy_j: f64,
    /// Change of elastic energy stored in open contacts.
    pub delta_contact_elastic_j: f64,
    pub balance_residual_j: f64,
    /// |residual| / |external work|.
    pub balance_relative_error: f64,
}

/// Per-ball statistics (impact counts in the measured window).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BallStats {
    pub impacts_measured: u64,
    pub impacts_total: u64,
    /// Fraction of the measured window spent in contact.
    pub contact_fraction: f64,
    pub mean_impact_speed_m_s: f64,
    pub max_impact_speed_m_s: f64,
    /// Onsets whose approach speed was below the floor (raised to it).
    pub floored_onsets: u64,
    /// Mean resultant length of the doubled impact angles in [0, 1]: 1 = all impacts along one axis (collinear).
    pub impact_axis_concentration: f64,
    /// Direction of that axis [rad] from +X.
    pub impact_axis_rad: f64,
}

/// Result of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct SimOutput {
    /// RMS of the tip displacement over the measured window [m] (Eq. 51), X and Y.
    pub rms_tip_m: [f64; 2],
    /// RMS of X over each of `windows` equal parts of the measured window [m].
    pub window_rms_x_m: Vec<f64>,
    /// First-harmonic tip response at the first harmonic force's ω over the measured window, per axis (X, Y) the
    /// `[cos, sin]` amplitudes [m] of the least-squares fit tip ≈ c0 + a cos ωt + b sin ωt; `None` without a
    /// harmonic force or when the window is too short to resolve ω.
    pub first_harmonic_tip_m: Option<[[f64; 2]; 2]>,
    /// Decimated time series: t, tip x, tip y.
    pub t_s: Vec<f64>,
    pub tip_m: [Vec<f64>; 2],
    /// Decimated ball centre positions relative to the moving cavity centre [m], per ball.
    pub ball_rel_m: Vec<Vec<[f64; 2]>>,
    pub ledger: EnergyLedger,
    pub balls: Vec<BallStats>,
    pub solver: SolverStats,
    pub final_state: InitialState,
}
