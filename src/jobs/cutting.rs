//! The `cutting` job: one regenerative boring cut simulated in time (`physics::cutting`), with the tool-point modes
//! of a `stability` job (explicit, or the bar model), and the linear route's answer for the same cut beside it (the
//! stability limit at this speed and the characteristic root). With an impact damper the cut is simulated with the
//! balls in the bar (the impact solver's model, [`DamperModel::Balls`], the default) or with mode 1 at the damper's
//! ζ_eq ([`DamperModel::ZetaEq`]); the linear route always uses ζ_eq.

use nalgebra::Complex;

use super::JobError;
use super::impact::{build, initial_state};
use super::stability::{ModeSource, StabilityJob, ZetaEq, job_error, modes};
use crate::physics::cutting::{
    BallCut, BallCutStats, CuttingError, CuttingProblem, CuttingRun, characteristic_root_from, simulate,
    simulate_with_balls,
};
use crate::physics::progress::SubProgress;
use crate::physics::stability::{EnvelopePoint, Mode, SpeedRange, StabilityProblem, limit_depth_at};
use crate::physics::{Cancel, Progress};

/// Settled decay times of the least-damped mode in a default run: the fit skips 40 % of the run, so the
/// non-dominant roots have decayed by e^{-16} where it starts.
const DEFAULT_DECAY_TIMES: f64 = 40.0;
/// Fewest revolutions of a default run.
const DEFAULT_MIN_REVOLUTIONS: f64 = 20.0;

/// The cut and the simulation's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct CutSpec {
    pub specific_cutting_force_n_m2: f64,
    pub depth_of_cut_m: f64,
    pub feed_m_per_rev: f64,
    pub spindle_speed_rpm: f64,
    /// `None`: 40 decay times 1/(ζω) of the least-damped mode (with the balls in the cut: of the bar's own modal
    /// damping, not ζ_eq), at least 20 revolutions.
    pub duration_s: Option<f64>,
    pub steps_per_mode_period: u32,
    pub rms_acceleration_limit_m_s2: f64,
    /// How an impact damper enters the simulated cut (ignored without one).
    pub damper_model: DamperModel,
    /// Relative tolerance of the integrator with balls.
    pub relative_tolerance: f64,
}

/// How an impact damper enters the simulated cut.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DamperModel {
    /// The balls in the bar: contact, friction and gravity of the impact solver, the bar at its own modal damping.
    Balls,
    /// Mode 1 at the damper's ζ_eq (the linear route's modes).
    ZetaEq,
}

#[derive(Debug, Clone)]
pub struct CuttingJob {
    /// The mode source, angle and K_f, as a stability job over a speed range ending at the cut's speed.
    modes: StabilityJob,
    force_angle_deg: f64,
    cut: CutSpec,
}

/// The linear route's answer at the cut's speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearPrediction {
    /// Stability limit (envelope) at this speed.
    pub limit: EnvelopePoint,
    /// The characteristic root followed from the limit to the cut's depth (1/s); `None` if the continuation lost
    /// it.
    pub root: Option<Complex<f64>>,
}

#[derive(Debug, Clone)]
pub struct CuttingOutput {
    pub cut: CutSpec,
    pub duration_s: f64,
    pub force_angle_deg: f64,
    pub modes: Vec<Mode>,
    pub zeta_eq: Option<ZetaEq>,
    pub run: CuttingRun,
    /// With the balls in the cut: what they and the integrator did.
    pub balls: Option<BallCutStats>,
    /// `None` when no lobe reaches this speed inside the chatter band.
    pub linear: Option<LinearPrediction>,
}

/// The kernel's field names as the job document's.
fn document_field(kernel_field: &str) -> String {
    match kernel_field {
        "duration_s" | "steps_per_mode_period" | "rms_acceleration_limit_m_s2" => format!("simulation.{kernel_field}"),
        "spindle_speed_rpm" => "cutting.spindle_speed_rpm".into(),
        other => other.into(),
    }
}

fn cutting_error(e: CuttingError) -> JobError {
    match e {
        CuttingError::Stability(s) => job_error(s),
        CuttingError::Cancelled => JobError::Cancelled,
        CuttingError::OutOfRange { field: "relative_tolerance", .. } => {
            JobError::Invalid { field: "simulation.relative_tolerance".into(), reason: e.to_string() }
        }
        CuttingError::NotPositive { field, .. }
        | CuttingError::OutOfRange { field, .. }
        | CuttingError::NoBracket { field, .. } => {
            JobError::Invalid { field: document_field(field), reason: e.to_string() }
        }
        CuttingError::NonFinite { .. } => JobError::Invalid { field: "cutting".into(), reason: e.to_string() },
        CuttingError::Damper { field, reason } => JobError::Invalid { field, reason },
        CuttingError::TooManySteps { .. } | CuttingError::TooManyAdaptiveSteps { .. } => {
            JobError::Invalid { field: "simulation.duration_s".into(), reason: e.to_string() }
        }
    }
}

impl CuttingJob {
    /// Checks the cut, the settings and the mode source (explicit modes fully; a bar's modes when solved).
    pub fn new(source: ModeSource, force_angle_deg: f64, cut: CutSpec) -> Result<Self, JobError> {
        let n = cut.spindle_speed_rpm;
        if !(n.is_finite() && n > 0.0) {
            return Err(JobError::Invalid {
                field: "cutting.spindle_speed_rpm".into(),
                reason: format!("must be a finite number > 0 rpm, got {n}"),
            });
        }
        let range = SpeedRange { from_rpm: 0.5 * n, to_rpm: n };
        let stability = StabilityJob::new(source, force_angle_deg, cut.specific_cutting_force_n_m2, range, 50)
            .map_err(|e| rename_speed(e, "cutting.spindle_speed_rpm"))?;
        if let Some(d) = cut.duration_s
            && !(d.is_finite() && d > 0.0)
        {
            return Err(JobError::Invalid {
                field: "simulation.duration_s".into(),
                reason: format!("must be a finite number > 0 s, got {d}"),
            });
        }
        let rtol = cut.relative_tolerance;
        if !(rtol.is_finite() && rtol > 1e-13 && rtol < 1e-2) {
            return Err(JobError::Invalid {
                field: "simulation.relative_tolerance".into(),
                reason: format!("must lie in (1e-13, 1e-2), got {rtol}"),
            });
        }
        let job = CuttingJob { modes: stability, force_angle_deg, cut };
        // The kernel's own checks of everything but the bar's modes, on a probe mode where they are not yet known.
        let p = match job.modes.source() {
            ModeSource::Explicit(m) => job.problem(m.clone()),
            ModeSource::Bar { .. } => {
                // the step count needs the bar's frequencies: checked when they are known
                CuttingProblem { duration_s: 1e-3, ..job.problem(vec![Mode::sdof(1000.0, 1e6, 0.01)]) }
            }
        };
        crate::physics::cutting::validate_only(&p).map_err(cutting_error)?;
        Ok(job)
    }

    pub fn cut(&self) -> &CutSpec {
        &self.cut
    }

    pub fn source(&self) -> &ModeSource {
        self.modes.source()
    }

    /// The simulated duration for these modes (s).
    pub fn duration_s(&self, modes: &[Mode]) -> f64 {
        self.cut.duration_s.unwrap_or_else(|| {
            let slowest = modes
                .iter()
                .map(|m| 2.0 * std::f64::consts::PI * m.natural_frequency_hz * m.damping_ratio)
                .fold(f64::INFINITY, f64::min);
            (DEFAULT_DECAY_TIMES / slowest).max(DEFAULT_MIN_REVOLUTIONS * 60.0 / self.cut.spindle_speed_rpm)
        })
    }

    fn problem(&self, modes: Vec<Mode>) -> CuttingProblem {
        CuttingProblem {
            duration_s: self.duration_s(&modes),
            modes,
            force_angle_deg: self.force_angle_deg,
            specific_cutting_force_n_m2: self.cut.specific_cutting_force_n_m2,
            depth_of_cut_m: self.cut.depth_of_cut_m,
            feed_m_per_rev: self.cut.feed_m_per_rev,
            spindle_speed_rpm: self.cut.spindle_speed_rpm,
            steps_per_mode_period: self.cut.steps_per_mode_period,
            rms_acceleration_limit_m_s2: self.cut.rms_acceleration_limit_m_s2,
        }
    }
}

/// The speed range's field names as the cut's speed.
fn rename_speed(e: JobError, field: &str) -> JobError {
    match e {
        JobError::Invalid { field: f, reason } if f.starts_with("spindle_speed_rpm") => {
            JobError::Invalid { field: field.into(), reason }
        }
        other => other,
    }
}

/// Runs the cut: the modes (with the damper's sweep first when one is needed), the simulation, and the linear
/// prediction beside it.
pub fn run(job: &CuttingJob, progress: &dyn Progress, cancel: &dyn Cancel) -> Result<CuttingOutput, JobError> {
    let has_sweep = matches!(job.source(), ModeSource::Bar { damper_sweep: Some(_), mode1_damping_override: None, .. });
    let sweep_share = match (has_sweep, job.cut.damper_model) {
        (false, _) => 0.0,
        (true, DamperModel::Balls) => 0.5,
        (true, DamperModel::ZetaEq) => 0.8,
    };
    let (ms, zeta_eq) = modes(&job.modes, &SubProgress { parent: progress, start: 0.0, width: sweep_share }, cancel)?;
    let problem = job.problem(ms.clone());
    let sim_progress = SubProgress { parent: progress, start: sweep_share, width: 1.0 - sweep_share };
    let (run, balls, duration_s) = match (job.cut.damper_model, job.source()) {
        (DamperModel::Balls, ModeSource::Bar { damper_sweep: Some(sweep), entering_angle_deg, .. }) => {
            let setup = sweep.setup();
            let built = build(&setup.bar, setup.modes, &setup.modal_damping, setup.damper.as_ref())?;
            let initial_balls = initial_state(&built.system, setup.seed, 0).balls;
            // by default 40 decay times of the bar's own damping: the balls may damp it much less than ζ_eq says
            let duration_s = job.cut.duration_s.unwrap_or_else(|| {
                let slowest =
                    built.system.modes.iter().map(|m| m.omega_rad_s * m.damping_ratio).fold(f64::INFINITY, f64::min);
                (DEFAULT_DECAY_TIMES / slowest).max(DEFAULT_MIN_REVOLUTIONS * 60.0 / job.cut.spindle_speed_rpm)
            });
            let cut = BallCut {
                system: built.system,
                initial_balls,
                direction_deg: 90.0 - entering_angle_deg,
                force_angle_deg: job.force_angle_deg,
                specific_cutting_force_n_m2: job.cut.specific_cutting_force_n_m2,
                depth_of_cut_m: job.cut.depth_of_cut_m,
                feed_m_per_rev: job.cut.feed_m_per_rev,
                spindle_speed_rpm: job.cut.spindle_speed_rpm,
                duration_s,
                relative_tolerance: job.cut.relative_tolerance,
                rms_acceleration_limit_m_s2: job.cut.rms_acceleration_limit_m_s2,
            };
            let out = simulate_with_balls(&cut, &sim_progress, cancel).map_err(cutting_error)?;
            (out.run, Some(out.stats), duration_s)
        }
        _ => (simulate(&problem, &sim_progress, cancel).map_err(cutting_error)?, None, problem.duration_s),
    };
    let stab = StabilityProblem {
        modes: ms.clone(),
        force_angle_deg: job.force_angle_deg,
        specific_cutting_force_n_m2: job.cut.specific_cutting_force_n_m2,
        spindle_speed_rpm: SpeedRange { from_rpm: 0.5 * job.cut.spindle_speed_rpm, to_rpm: job.cut.spindle_speed_rpm },
        max_points_per_lobe: 50,
        lobe_depth_ceiling_m: None,
    };
    let linear = match limit_depth_at(&stab, job.cut.spindle_speed_rpm) {
        Ok(limit) => {
            Some(LinearPrediction { limit, root: characteristic_root_from(&problem, &limit).map_err(cutting_error)? })
        }
        Err(crate::physics::stability::StabilityError::NoLimitAtSpeed { .. }) => None,
        Err(e) => return Err(job_error(e)),
    };
    Ok(CuttingOutput {
        cut: job.cut.clone(),
        duration_s,
        force_angle_deg: job.force_angle_deg,
        modes: ms,
        zeta_eq,
        run,
        balls,
        linear,
    })
}
