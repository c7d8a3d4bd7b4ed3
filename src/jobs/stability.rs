//! The `stability` job: stability lobe diagram of a boring cut, from explicit (measured) modes or from the bar's
//! modal model — with the impact damper's equivalent damping when a damper is given — and the safe depth of cut at
//! a spindle speed (the CAM endpoint uses [`safe_depth`]).
//!
//! Bar modes at the tool point: mode i of the X (radial) plane has stiffness k_i = ω_i²/Φ_i(tip)², frequency f_i and
//! damping ζ_i; its direction from the chip-thickness normal is α = 90° − κ_r (κ_r the insert's entering angle,
//! default 90°: the normal is radial, α = 0). The tangential Y plane moves along the cutting speed and does not
//! modulate the chip thickness to first order, so it does not enter (its μ would be 0). With a damper, mode 1's ζ is
//! replaced by the ζ_eq of an impact-damper FRF sweep (Eq. 52 on the ensemble-mean FRF); higher modes keep ζ_i.

use super::JobError;
use super::forced::{FrfSweepJob, FrfSweepOutput, run_sweep};
use crate::physics::beam::{BoringBar, ModalSolution};
use crate::physics::stability::{
    BandQuery, Mode, ModeUncertainty, SafeDepth, SafeDepthQuery, SpeedRange, StabilityDiagram, StabilityError,
    StabilityProblem, limit_band, safe_depth as kernel_safe_depth, stability_diagram,
};
use crate::physics::{Cancel, Progress};

/// Where the modes come from.
#[derive(Debug, Clone)]
pub enum ModeSource {
    /// Measured / given modes (tap test).
    Explicit(Vec<Mode>),
    /// The bar's modal model.
    Bar {
        bar: Box<BoringBar>,
        modes: usize,
        modal_damping: Vec<f64>,
        entering_angle_deg: f64,
        /// An impact-damper sweep whose ζ_eq replaces mode 1's damping.
        damper_sweep: Option<Box<FrfSweepJob>>,
        /// A known ζ_eq for mode 1 (e.g. cached from an earlier sweep); takes precedence over `damper_sweep`.
        mode1_damping_override: Option<f64>,
    },
}

#[derive(Debug, Clone)]
pub struct StabilityJob {
    source: ModeSource,
    force_angle_deg: f64,
    specific_cutting_force_n_m2: f64,
    spindle_speed_rpm: SpeedRange,
    max_points_per_lobe: usize,
}

impl StabilityJob {
    /// Check the cutting data, the speed range, the explicit modes or the bar source's angle and damping, once
    /// (the bar's modes themselves are checked when solved); errors name the job document's fields.
    pub fn new(
        source: ModeSource,
        force_angle_deg: f64,
        specific_cutting_force_n_m2: f64,
        spindle_speed_rpm: SpeedRange,
        max_points_per_lobe: usize,
    ) -> Result<Self, JobError> {
        let probe = match &source {
            ModeSource::Explicit(m) => m.clone(),
            ModeSource::Bar { modes, modal_damping, entering_angle_deg, .. } => {
                if !(entering_angle_deg.is_finite() && *entering_angle_deg > 0.0 && *entering_angle_deg <= 180.0) {
                    return Err(JobError::Invalid {
                        field: "insert.entering_angle_deg".into(),
                        reason: format!("must be in (0, 180], got {entering_angle_deg}"),
                    });
                }
                if modal_damping.is_empty() || (modal_damping.len() != 1 && modal_damping.len() != *modes) {
                    return Err(JobError::Invalid {
                        field: "modal_damping".into(),
                        reason: format!("give 1 or {modes} damping ratios, got {}", modal_damping.len()),
                    });
                }
                // a placeholder mode lets the kernel check K_f, the angle and the range without solving the bar
                vec![Mode { natural_frequency_hz: 1000.0, stiffness_n_m: 1e6, damping_ratio: 0.01, direction_deg: 0.0 }]
            }
        };
        let job = StabilityJob {
            source,
            force_angle_deg,
            specific_cutting_force_n_m2,
            spindle_speed_rpm,
            max_points_per_lobe,
        };
        match crate::physics::stability::limit_depth_at(&problem(&job, probe), spindle_speed_rpm.from_rpm) {
            // no limit exactly at the range end is not an input error
            Ok(_) | Err(StabilityError::NoLimitAtSpeed { .. }) => Ok(job),
            Err(other) => Err(job_error(other)),
        }
    }

    pub fn source(&self) -> &ModeSource {
        &self.source
    }

    pub fn max_points_per_lobe(&self) -> usize {
        self.max_points_per_lobe
    }
}

#[derive(Debug, Clone)]
pub struct StabilityOutput {
    pub diagram: StabilityDiagram,
    pub modes: Vec<Mode>,
    /// ζ_eq and its bootstrap error when a damper sweep ran.
    pub zeta_eq: Option<ZetaEq>,
}

/// The impact damper's equivalent damping of mode 1, its standard error, and what it was read from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZetaEq {
    pub value: f64,
    pub std: Option<f64>,
    pub basis: ZetaBasis,
}

/// Which ζ_eq went into the lobes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ZetaBasis {
    /// A peak search's one-sided 95 % upper bound of the peak gain (the safe side).
    PeakSearchUpper95,
    /// The SDOF fit of a grid sweep's ensemble-mean peak (as the thesis reads it).
    GridSdofFit,
    /// Given by the caller (e.g. cached from an earlier sweep).
    Given,
}

impl ZetaBasis {
    pub fn as_str(&self) -> &'static str {
        match self {
            ZetaBasis::PeakSearchUpper95 => "peak_search_upper_95",
            ZetaBasis::GridSdofFit => "grid_sdof_fit",
            ZetaBasis::Given => "given",
        }
    }
}

/// The tool-point modes and, with a damper, the ζ_eq that went into mode 1.
pub type ToolModes = (Vec<Mode>, Option<ZetaEq>);

/// A stability error as a job error with the document's field names.
pub fn job_error(e: StabilityError) -> JobError {
    let field = match &e {
        StabilityError::NotFinite { field, .. }
        | StabilityError::NotPositive { field, .. }
        | StabilityError::DampingRatioOutOfRange { field, .. }
        | StabilityError::EmptySpeedRange { field, .. }
        | StabilityError::SpeedRangeTooWide { field, .. }
        | StabilityError::SpeedOutsideRange { field, .. }
        | StabilityError::SafetyFactorBelowOne { field, .. }
        | StabilityError::OutOfRange { field, .. }
        | StabilityError::NoLimitAtSpeed { field, .. } => Some(field.clone()),
        StabilityError::NoModes => Some("modes".to_string()),
        StabilityError::NoChatterPossible { .. } => Some("force_angle_deg".to_string()),
        StabilityError::TooManyLobes { .. } => Some("spindle_speed_rpm.from".to_string()),
        StabilityError::NonFiniteResult { .. } => None,
    };
    match field {
        Some(f) => {
            // the kernel names the force angle under `cutting.`; the document has it at the top level
            let f = if f == "cutting.force_angle_deg" { "force_angle_deg".to_string() } else { f };
            let f = f
                .replace("spindle_speed_rpm.from_rpm", "spindle_speed_rpm.from")
                .replace("spindle_speed_rpm.to_rpm", "spindle_speed_rpm.to");
            let f = f.replace("query.", "cutting.");
            JobError::Invalid { field: f, reason: e.to_string() }
        }
        None => JobError::Stability(e),
    }
}

/// The tool-point modes of a job (runs the damper sweep if one is needed).
pub fn modes(job: &StabilityJob, progress: &dyn Progress, cancel: &dyn Cancel) -> Result<ToolModes, JobError> {
    match &job.source {
        ModeSource::Explicit(m) => Ok((m.clone(), None)),
        ModeSource::Bar { bar, modes, modal_damping, entering_angle_deg, damper_sweep, mode1_damping_override } => {
            let sol = ModalSolution::solve(&bar.beam_model()?, *modes)?;
            let zeta_eq = match (mode1_damping_override, damper_sweep) {
                (Some(z), _) => Some(ZetaEq { value: *z, std: None, basis: ZetaBasis::Given }),
                (None, Some(sweep)) => Some(sweep_zeta_eq(&run_sweep(sweep, progress, cancel)?)),
                (None, None) => None,
            };
            let alpha = 90.0 - entering_angle_deg;
            let ms = sol
                .modes()
                .iter()
                .enumerate()
                .map(|(i, m)| Mode {
                    natural_frequency_hz: m.frequency_hz,
                    stiffness_n_m: m.tip_modal_stiffness_n_m(),
                    damping_ratio: match (i, zeta_eq) {
                        (0, Some(z)) => z.value,
                        _ => modal_damping[i.min(modal_damping.len() - 1)],
                    },
                    direction_deg: alpha,
                })
                .collect();
            Ok((ms, zeta_eq))
        }
    }
}

/// The ζ_eq a stability limit rests on from a damper sweep: a peak search's safe-side bound, else the grid's fit.
pub fn sweep_zeta_eq(out: &FrfSweepOutput) -> ZetaEq {
    match &out.search {
        Some(pk) => ZetaEq { value: pk.zeta_eq_safe, std: pk.zeta_eq_std, basis: ZetaBasis::PeakSearchUpper95 },
        None => ZetaEq { value: out.peak.zeta_eq, std: out.peak.zeta_eq_std, basis: ZetaBasis::GridSdofFit },
    }
}

fn problem(job: &StabilityJob, modes: Vec<Mode>) -> StabilityProblem {
    StabilityProblem {
        modes,
        force_angle_deg: job.force_angle_deg,
        specific_cutting_force_n_m2: job.specific_cutting_force_n_m2,
        spindle_speed_rpm: job.spindle_speed_rpm,
        max_points_per_lobe: job.max_points_per_lobe,
        lobe_depth_ceiling_m: None,
    }
}

pub fn run(job: &StabilityJob, progress: &dyn Progress, cancel: &dyn Cancel) -> Result<StabilityOutput, JobError> {
    let (modes, zeta_eq) = modes(job, progress, cancel)?;
    let diagram = stability_diagram(&problem(job, modes.clone())).map_err(job_error)?;
    Ok(StabilityOutput { diagram, modes, zeta_eq })
}

/// Safe depth of cut at a spindle speed (CAM use).
pub fn safe_depth(
    job: &StabilityJob,
    query: &SafeDepthQuery,
    progress: &dyn Progress,
    cancel: &dyn Cancel,
) -> Result<(SafeDepth, ToolModes), JobError> {
    let (modes, zeta_eq) = modes(job, progress, cancel)?;
    let sd = kernel_safe_depth(&problem(job, modes.clone()), query).map_err(job_error)?;
    Ok((sd, (modes, zeta_eq)))
}

/// A safe depth at a confidence: the modes' standard uncertainties and how to propagate them.
#[derive(Debug, Clone, PartialEq)]
pub struct Confidence {
    /// One per explicit mode.
    pub uncertainties: Vec<ModeUncertainty>,
    /// c in (0.5, 1): the limit the answer rests on is exceeded by the true one with probability c.
    pub probability: f64,
    pub draws: usize,
    pub seed: u64,
}

/// The stability limit at one speed at a confidence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConfidentLimit {
    pub probability: f64,
    pub nominal_limit_m: f64,
    /// The (1 − c) quantile of the limit, Monte Carlo and linearised.
    pub limit_m: f64,
    pub linearised_limit_m: f64,
    pub linearised_std_m: f64,
    pub draws: usize,
}

/// The limit of an explicit-mode job at `spindle_speed_rpm` at the confidence (the band kernel at one speed).
pub fn confident_limit(job: &StabilityJob, spindle_speed_rpm: f64, c: &Confidence) -> Result<ConfidentLimit, JobError> {
    let ModeSource::Explicit(modes) = &job.source else {
        return Err(JobError::Invalid {
            field: "confidence".into(),
            reason: "a confidence needs explicit modes with their uncertainty (a bar model's modes have none)".into(),
        });
    };
    if !(c.probability.is_finite() && c.probability > 0.5 && c.probability < 1.0) {
        return Err(JobError::Invalid {
            field: "confidence.probability".into(),
            reason: format!("must be in (0.5, 1), got {}", c.probability),
        });
    }
    if !(100..=crate::physics::stability::MAX_DRAWS).contains(&c.draws) {
        return Err(JobError::Invalid {
            field: "confidence.draws".into(),
            reason: format!("must be 100…{}, got {}", crate::physics::stability::MAX_DRAWS, c.draws),
        });
    }
    let q = BandQuery {
        spindle_speeds_rpm: vec![spindle_speed_rpm],
        probabilities: vec![1.0 - c.probability],
        draws: c.draws,
        seed: c.seed,
    };
    let band = limit_band(&problem(job, modes.clone()), &c.uncertainties, &q).map_err(|e| match job_error(e) {
        JobError::Invalid { field, reason } if field.starts_with("uncertainty") => JobError::Invalid {
            field: field.replacen("uncertainty[", "modes[", 1).replacen("].", "].uncertainty.", 1),
            reason,
        },
        other => other,
    })?;
    Ok(ConfidentLimit {
        probability: c.probability,
        nominal_limit_m: band.nominal_m[0],
        limit_m: band.monte_carlo_m[0][0],
        linearised_limit_m: band.linearised_m[0][0],
        linearised_std_m: band.linearised_std_m[0],
        draws: band.draws,
    })
}
