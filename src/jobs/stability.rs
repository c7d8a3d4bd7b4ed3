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
    BandQuery, LimitBand, MAX_DRAWS, Mode, ModeUncertainty, SafeDepth, SafeDepthQuery, SpeedRange, StabilityDiagram,
    StabilityError, StabilityProblem, limit_band, safe_depth as kernel_safe_depth, stability_diagram,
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
    /// The envelope's uncertainty band, when asked for (explicit modes only).
    band: Option<Band>,
}

/// The uncertainty band of a stability job's envelope: the explicit modes' standard uncertainties and where and how
/// to propagate them (the band kernel, [`limit_band`], at evenly spaced speeds over the job's range).
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// One per explicit mode.
    pub uncertainties: Vec<ModeUncertainty>,
    /// Probabilities of the quantiles, each in (0, 1), ascending without repeats.
    pub probabilities: Vec<f64>,
    /// Monte Carlo draws, [`MIN_BAND_DRAWS`] … [`MAX_DRAWS`].
    pub draws: usize,
    pub seed: u64,
    /// Evenly spaced speeds over the job's range, ends included: [`BAND_SPEEDS`].
    pub speeds: usize,
}

/// Fewest Monte Carlo draws of a band or a confidence (fewer leave the 5 % quantile to a handful of draws).
pub const MIN_BAND_DRAWS: usize = 100;

/// How many speeds a band may have.
pub const BAND_SPEEDS: std::ops::RangeInclusive<usize> = 2..=2000;

/// What a band's Monte Carlo draws (the `basis` of the result's band).
pub const BAND_BASIS: &str = "every draw takes each mode's natural frequency, stiffness and damping ratio from \
    independent normal distributions about the given values with the given standard uncertainties, truncated to \
    f > 0, k > 0, 0 < ζ < 1 (redrawn outside), and solves the exact stability limit at every band speed; the \
    linearised quantiles are nominal + z_p · σ, σ from a central-difference gradient";

/// The band of a job's result: the kernel's quantiles and what they were drawn with.
#[derive(Debug, Clone, PartialEq)]
pub struct StabilityBand {
    pub band: LimitBand,
    pub uncertainties: Vec<ModeUncertainty>,
    pub seed: u64,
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
            band: None,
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

    pub fn band(&self) -> Option<&Band> {
        self.band.as_ref()
    }

    /// The same job with an uncertainty band of its envelope, checked (errors name the job document's fields:
    /// `band`, `band.probabilities[i]`, `band.draws`, `band.speeds`, `modes[j].uncertainty.…`).
    pub fn with_band(mut self, band: Band) -> Result<Self, JobError> {
        let invalid = |field: String, reason: String| Err(JobError::Invalid { field, reason });
        let ModeSource::Explicit(modes) = &self.source else {
            return invalid(
                "band".into(),
                "a band needs explicit modes with their uncertainty (a bar model's modes have none)".into(),
            );
        };
        if band.uncertainties.len() != modes.len() {
            return invalid(
                "band".into(),
                format!("{} uncertainties for {} modes", band.uncertainties.len(), modes.len()),
            );
        }
        for (j, u) in band.uncertainties.iter().enumerate() {
            for (name, v) in [
                ("natural_frequency_hz", u.natural_frequency_hz),
                ("stiffness_n_m", u.stiffness_n_m),
                ("damping_ratio", u.damping_ratio),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    return invalid(
                        format!("modes[{j}].uncertainty.{name}"),
                        format!("must be finite and >= 0, got {v}"),
                    );
                }
            }
        }
        if band.uncertainties.iter().all(|u| *u == ModeUncertainty::default()) {
            return invalid(
                "band".into(),
                "no mode has an uncertainty: give modes[].uncertainty (standard uncertainties of f, k, ζ)".into(),
            );
        }
        if band.probabilities.is_empty() || band.probabilities.len() > 20 {
            return invalid(
                "band.probabilities".into(),
                format!("give 1…20 probabilities, got {}", band.probabilities.len()),
            );
        }
        for (i, p) in band.probabilities.iter().enumerate() {
            if !(p.is_finite() && *p > 0.0 && *p < 1.0) {
                return invalid(format!("band.probabilities[{i}]"), format!("must be in (0, 1), got {p}"));
            }
            if i > 0 && *p <= band.probabilities[i - 1] {
                return invalid(
                    format!("band.probabilities[{i}]"),
                    format!("must be above the one before ({}): ascending, no repeats", band.probabilities[i - 1]),
                );
            }
        }
        if !(MIN_BAND_DRAWS..=MAX_DRAWS).contains(&band.draws) {
            return invalid("band.draws".into(), format!("must be {MIN_BAND_DRAWS}…{MAX_DRAWS}, got {}", band.draws));
        }
        if !BAND_SPEEDS.contains(&band.speeds) {
            return invalid(
                "band.speeds".into(),
                format!("must be {}…{}, got {}", BAND_SPEEDS.start(), BAND_SPEEDS.end(), band.speeds),
            );
        }
        self.band = Some(band);
        Ok(self)
    }
}

/// `n` evenly spaced speeds over the range, both ends included (n ≥ 2).
pub fn band_speeds(range: SpeedRange, n: usize) -> Vec<f64> {
    let step = (range.to_rpm - range.from_rpm) / (n - 1) as f64;
    (0..n).map(|i| if i + 1 == n { range.to_rpm } else { range.from_rpm + step * i as f64 }).collect()
}

#[derive(Debug, Clone)]
pub struct StabilityOutput {
    pub diagram: StabilityDiagram,
    pub modes: Vec<Mode>,
    /// ζ_eq and its bootstrap error when a damper sweep ran.
    pub zeta_eq: Option<ZetaEq>,
    /// The envelope's uncertainty band, when the job asked for one.
    pub band: Option<StabilityBand>,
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
    let p = problem(job, modes.clone());
    let diagram = stability_diagram(&p).map_err(job_error)?;
    let band = match &job.band {
        None => None,
        Some(b) => {
            if cancel.is_cancelled() {
                return Err(JobError::Cancelled);
            }
            progress.report(0.05);
            let q = BandQuery {
                spindle_speeds_rpm: band_speeds(job.spindle_speed_rpm, b.speeds),
                probabilities: b.probabilities.clone(),
                draws: b.draws,
                seed: b.seed,
            };
            let band = limit_band(&p, &b.uncertainties, &q).map_err(|e| band_error(e, true))?;
            Some(StabilityBand { band, uncertainties: b.uncertainties.clone(), seed: b.seed })
        }
    };
    Ok(StabilityOutput { diagram, modes, zeta_eq, band })
}

/// A band kernel error with the document's names: the uncertainties live in the modes; a band's probabilities,
/// draws and speeds under `band` (a confidence checks its own before the kernel sees them).
fn band_error(e: StabilityError, band: bool) -> JobError {
    match job_error(e) {
        JobError::Invalid { field, reason } if field.starts_with("uncertainty") => JobError::Invalid {
            field: field.replacen("uncertainty[", "modes[", 1).replacen("].", "].uncertainty.", 1),
            reason,
        },
        JobError::Invalid { field, reason } if band && (field.starts_with("probabilities") || field == "draws") => {
            JobError::Invalid { field: format!("band.{field}"), reason }
        }
        JobError::Invalid { field, reason } if band && field.starts_with("spindle_speeds_rpm") => {
            JobError::Invalid { field: "band.speeds".into(), reason }
        }
        other => other,
    }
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
    if !(MIN_BAND_DRAWS..=MAX_DRAWS).contains(&c.draws) {
        return Err(JobError::Invalid {
            field: "confidence.draws".into(),
            reason: format!("must be {MIN_BAND_DRAWS}…{MAX_DRAWS}, got {}", c.draws),
        });
    }
    let q = BandQuery {
        spindle_speeds_rpm: vec![spindle_speed_rpm],
        probabilities: vec![1.0 - c.probability],
        draws: c.draws,
        seed: c.seed,
    };
    let band = limit_band(&problem(job, modes.clone()), &c.uncertainties, &q).map_err(|e| band_error(e, false))?;
    Ok(ConfidentLimit {
        probability: c.probability,
        nominal_limit_m: band.nominal_m[0],
        limit_m: band.monte_carlo_m[0][0],
        linearised_limit_m: band.linearised_m[0][0],
        linearised_std_m: band.linearised_std_m[0],
        draws: band.draws,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::stability::limit_depth_at;
    use crate::physics::{NeverCancel, NoProgress};

    const RANGE: SpeedRange = SpeedRange { from_rpm: 4000.0, to_rpm: 20000.0 };

    /// The thesis bar's first mode (725 Hz, tip stiffness 1.2e6 N/m, ζ 0.02), K_f 2e9 N/m².
    fn sdof_job() -> StabilityJob {
        let mode = Mode::sdof(725.0, 1.2e6, 0.02);
        StabilityJob::new(ModeSource::Explicit(vec![mode]), 0.0, 2e9, RANGE, 100).unwrap()
    }

    fn band(uncertainty: ModeUncertainty) -> Band {
        Band {
            uncertainties: vec![uncertainty],
            probabilities: vec![0.05, 0.5, 0.95],
            draws: 2000,
            seed: 7,
            speeds: 200,
        }
    }

    /// Issue 15 item 5 through the `stability` job: the SDOF mode with k and ζ uncertain (3 % and 5 % standard
    /// uncertainties) and f_n known exactly, so that the lobes do not move in speed and the limit at a speed is
    /// proportional to k and smooth in ζ: linearisation holds. At all 200 band speeds (4000…20000 rpm, lobe flanks
    /// and pocket peaks included) the 5 % and 95 % quantiles of 2000 Monte Carlo draws and of the linearisation agree
    /// within 5 % (asserted; the largest difference is printed), and the 5 % quantile — both ways — lies below the
    /// nominal limit at every band speed, that limit solved here speed by speed on its own (`limit_depth_at`); the
    /// band's nominal equals it to 1e-12.
    #[test]
    fn the_jobs_band_agrees_with_its_linearisation_and_lies_below_the_envelope() {
        let u = ModeUncertainty { natural_frequency_hz: 0.0, stiffness_n_m: 0.03 * 1.2e6, damping_ratio: 0.05 * 0.02 };
        let job = sdof_job().with_band(band(u)).unwrap();
        let start = std::time::Instant::now();
        let out = run(&job, &NoProgress, &NeverCancel).unwrap();
        let elapsed = start.elapsed();
        let b = &out.band.as_ref().expect("asked for").band;
        assert_eq!(b.spindle_speeds_rpm.len(), 200);
        assert_eq!((b.spindle_speeds_rpm[0], b.spindle_speeds_rpm[199]), (4000.0, 20000.0));
        assert_eq!(b.monte_carlo_m.len(), 3);
        let p = problem(&job, out.modes.clone());
        let (mut worst, mut worst_at) = (0.0f64, 0.0);
        let mut lowest_margin = f64::INFINITY;
        for (s, &n) in b.spindle_speeds_rpm.iter().enumerate() {
            for i in [0, 2] {
                let (mc, lin) = (b.monte_carlo_m[i][s], b.linearised_m[i][s]);
                let d = (mc / lin - 1.0).abs();
                assert!(d < 0.05, "{n} rpm, p {}: MC {mc:e} vs linearised {lin:e}", b.probabilities[i]);
                if d > worst {
                    (worst, worst_at) = (d, n);
                }
            }
            let nominal = limit_depth_at(&p, n).unwrap().depth_m;
            assert!((b.nominal_m[s] / nominal - 1.0).abs() < 1e-12, "{n} rpm: {} vs {nominal}", b.nominal_m[s]);
            assert!(b.monte_carlo_m[0][s] < nominal && b.linearised_m[0][s] < nominal, "{n} rpm");
            lowest_margin = lowest_margin.min(1.0 - b.monte_carlo_m[0][s] / nominal);
            assert!(b.monte_carlo_m[0][s] < b.monte_carlo_m[1][s] && b.monte_carlo_m[1][s] < b.monte_carlo_m[2][s]);
        }
        println!(
            "band of 2000 draws at 200 speeds in {elapsed:.2?}: MC and linearised 5 %/95 % quantiles within {:.2} % \
             (worst at {worst_at:.0} rpm); the 5 % quantile at least {:.1} % below the nominal limit",
            100.0 * worst,
            100.0 * lowest_margin
        );
        // seeded: the same band again
        assert_eq!(run(&job, &NoProgress, &NeverCancel).unwrap().band, out.band);
    }

    #[test]
    fn a_band_is_checked_by_field() {
        let u = ModeUncertainty { natural_frequency_hz: 1.0, stiffness_n_m: 1e4, damping_ratio: 1e-3 };
        let field = |b: Band| match sdof_job().with_band(b) {
            Err(JobError::Invalid { field, .. }) => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(field(Band { probabilities: vec![0.05, 1.2], ..band(u) }), "band.probabilities[1]");
        assert_eq!(field(Band { probabilities: vec![0.5, 0.5], ..band(u) }), "band.probabilities[1]");
        assert_eq!(field(Band { probabilities: vec![0.0], ..band(u) }), "band.probabilities[0]");
        assert_eq!(field(Band { probabilities: vec![], ..band(u) }), "band.probabilities");
        assert_eq!(field(Band { draws: 99, ..band(u) }), "band.draws");
        assert_eq!(field(Band { draws: MAX_DRAWS + 1, ..band(u) }), "band.draws");
        assert_eq!(field(Band { speeds: 1, ..band(u) }), "band.speeds");
        assert_eq!(field(Band { speeds: 2001, ..band(u) }), "band.speeds");
        assert_eq!(field(band(ModeUncertainty { damping_ratio: -1e-3, ..u })), "modes[0].uncertainty.damping_ratio");
        assert_eq!(field(band(ModeUncertainty::default())), "band");
        let bar = ModeSource::Bar {
            bar: Box::new(crate::physics::beam::BoringBar::thesis(0.112, 4.25e10)),
            modes: 2,
            modal_damping: vec![0.0045],
            entering_angle_deg: 90.0,
            damper_sweep: None,
            mode1_damping_override: None,
        };
        let job = StabilityJob::new(bar, 0.0, 2e9, RANGE, 100).unwrap();
        assert!(matches!(job.with_band(band(u)), Err(JobError::Invalid { field, .. }) if field == "band"));
        assert!(sdof_job().with_band(band(u)).is_ok());
    }

    #[test]
    fn band_speeds_are_evenly_spaced_with_both_ends() {
        let s = band_speeds(RANGE, 5);
        assert_eq!(s, vec![4000.0, 8000.0, 12000.0, 16000.0, 20000.0]);
    }
}
