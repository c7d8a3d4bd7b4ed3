//! The `forced_response` and `frf_sweep` jobs: the bar (with or without impact damper) under harmonic tip forces.
//!
//! Normalisation (issue 3): |G| = √2·X_rms / X_st1 with X_st1 = F_x0 Φ1(tip)²/ω1², the mode-1 static tip
//! deflection under the same force, so the standard bar's peak is exactly Eq. (52), 1/(2ζ√(1−ζ²)); the all-modes
//! normalisation uses Σ Φ_i(tip)²/ω_i² instead.
//!
//! Steady state (documented rule): every run lasts `transient_periods` + `measured_periods` forcing periods
//! (defaults 200 + 600); the RMS is taken over the measured periods only, and the RMS of each of `windows` equal
//! parts of that span is reported so that settling can be judged (`settling_spread` = (max − min)/mean).
//!
//! Ensembles: the motion is chaotic near resonance and several attractors coexist, so every frequency point runs
//! `ensemble` seeded initial ball states; the FRF is the ensemble mean, and the peak's ζ_eq carries a bootstrap
//! standard error over members.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use rustfft::num_complex::Complex64;

use super::JobError;
use super::impact::{BuiltSystem, DamperSpec, build, initial_state};
use super::peak_search::{PeakSearchPlan, SearchPeak};
use crate::physics::beam::BoringBar;
use crate::physics::impact::{
    Excitation, ForceSeries, HarmonicForce, ImpactError, RunSettings, SimOutput, SolverStats, simulate,
};
pub use crate::physics::response::{Peak, Stats, find_peak, trajectory_class, zeta_from_gain};
use crate::physics::{Cancel, Progress, progress::SubProgress};

/// Run length and resolution.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulationSettings {
    pub transient_periods: f64,
    pub measured_periods: f64,
    pub samples_per_period: usize,
    pub relative_tolerance: f64,
    pub max_output_points: usize,
    pub windows: usize,
}

impl Default for SimulationSettings {
    fn default() -> Self {
        SimulationSettings {
            transient_periods: 200.0,
            measured_periods: 600.0,
            samples_per_period: 32,
            relative_tolerance: 1e-7,
            max_output_points: 4000,
            windows: 4,
        }
    }
}

/// Everything common to the impact jobs: a plain value, checked when a job is built from it (the jobs keep it
/// private, so a built job's setup stays checked).
#[derive(Debug, Clone)]
pub struct ImpactSetup {
    pub bar: BoringBar,
    pub modes: usize,
    pub modal_damping: Vec<f64>,
    pub damper: Option<DamperSpec>,
    /// Harmonic amplitudes F_x0, F_y0 [N] (thesis: 1.78 N and 1.2·F_x0).
    pub force_x_n: f64,
    pub force_y_n: f64,
    pub simulation: SimulationSettings,
    pub ensemble: usize,
    pub seed: u64,
}

/// What drives a forced-response run.
#[derive(Debug, Clone)]
pub enum Drive {
    /// Harmonic at Ω = ratio · ω1.
    Harmonic { frequency_ratio: f64 },
    /// A sampled tip-force series (no harmonic), run for `duration_s`, measured after `transient_s`.
    Series { series: ForceSeries, duration_s: f64, transient_s: f64, sample_dt_s: f64 },
}

/// A validated forced-response job: built only by [`ForcedResponseJob::new`], which checks everything once, so the
/// run trusts it.
#[derive(Debug, Clone)]
pub struct ForcedResponseJob {
    setup: ImpactSetup,
    drive: Drive,
}

impl ForcedResponseJob {
    /// Check the setup (bar, damping, damper, forces, run settings, ensemble) and the drive; errors name the job
    /// document's fields.
    pub fn new(setup: ImpactSetup, drive: Drive) -> Result<Self, JobError> {
        check_setup(&setup)?;
        let bad = |f: &str, r: String| Err(JobError::Invalid { field: f.into(), reason: r });
        match &drive {
            Drive::Harmonic { frequency_ratio } => check_ratio("excitation.frequency_ratio", *frequency_ratio)?,
            Drive::Series { series, duration_s: dur, transient_s: tr, sample_dt_s: sdt } => {
                if !(dur.is_finite() && *dur > 0.0 && *dur <= 100.0) {
                    return bad("excitation.series.duration_s", format!("must be in (0, 100] s, got {dur}"));
                }
                if !(tr.is_finite() && *tr >= 0.0 && tr < dur) {
                    return bad("excitation.series.transient_s", format!("must be in [0, duration), got {tr}"));
                }
                if !(sdt.is_finite() && *sdt > 0.0 && *sdt < dur - tr) {
                    return bad("excitation.series.sample_dt_s", format!("must be in (0, measured span), got {sdt}"));
                }
                Excitation { harmonics: vec![], series: Some(series.clone()) }
                    .validate()
                    .map_err(|e| JobError::Invalid { field: "excitation.series".into(), reason: e.to_string() })?;
            }
        }
        Ok(ForcedResponseJob { setup, drive })
    }

    pub fn setup(&self) -> &ImpactSetup {
        &self.setup
    }

    pub fn drive(&self) -> &Drive {
        &self.drive
    }
}

/// A validated FRF sweep: built only by [`FrfSweepJob::new`]; its parts and merge trust it.
#[derive(Debug, Clone)]
pub struct FrfSweepJob {
    setup: ImpactSetup,
    /// The grid (empty for a peak search).
    frequency_ratios: Vec<f64>,
    /// Locate the damped bar's peak adaptively instead of running a grid ([`super::peak_search`]).
    peak_search: Option<PeakSearchPlan>,
    /// Also run the standard bar (no balls) at every point.
    include_standard: bool,
}

impl FrfSweepJob {
    /// Check the setup and the frequency points (1…10000, each in (0.05, 20)).
    pub fn new(setup: ImpactSetup, frequency_ratios: Vec<f64>, include_standard: bool) -> Result<Self, JobError> {
        check_setup(&setup)?;
        if frequency_ratios.is_empty() || frequency_ratios.len() > 10_000 {
            return Err(JobError::Invalid {
                field: "frequency_ratio".into(),
                reason: format!("needs 1…10000 points, got {}", frequency_ratios.len()),
            });
        }
        for (i, r) in frequency_ratios.iter().enumerate() {
            check_ratio(&format!("frequency_ratio[{i}]"), *r)?;
        }
        Ok(FrfSweepJob { setup, frequency_ratios, peak_search: None, include_standard })
    }

    /// A peak search of the damped bar (no grid, no standard bar): `plan.max_members` is the setup's ensemble.
    pub fn peak_search(setup: ImpactSetup, plan: PeakSearchPlan) -> Result<Self, JobError> {
        check_setup(&setup)?;
        if setup.damper.is_none() {
            return Err(JobError::Invalid {
                field: "peak_search".into(),
                reason: "a peak search locates the impact-damper bar's peak and needs a damper".into(),
            });
        }
        if plan.max_members != setup.ensemble {
            return Err(JobError::Internal(format!(
                "peak search: max_members {} is not the ensemble {}",
                plan.max_members, setup.ensemble
            )));
        }
        plan.check()?;
        Ok(FrfSweepJob { setup, frequency_ratios: Vec::new(), peak_search: Some(plan), include_standard: false })
    }

    pub fn peak_search_plan(&self) -> Option<&PeakSearchPlan> {
        self.peak_search.as_ref()
    }

    pub fn setup(&self) -> &ImpactSetup {
        &self.setup
    }

    pub fn frequency_ratios(&self) -> &[f64] {
        &self.frequency_ratios
    }

    pub fn include_standard(&self) -> bool {
        self.include_standard
    }
}

/// One run's summary (what a sweep part persists).
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    pub rms_tip_m: [f64; 2],
    pub window_rms_x_m: Vec<f64>,
    pub ledger_relative_error: f64,
    pub solver: SolverStats,
    pub impacts: u64,
    /// X's first harmonic at the forcing frequency, `[cos, sin]` amplitudes [m] (see
    /// [`SimOutput::first_harmonic_tip_m`]); `None` when the run could not resolve it.
    pub first_harmonic_x_m: Option<[f64; 2]>,
}

impl RunSummary {
    fn of(o: &SimOutput) -> Self {
        RunSummary {
            rms_tip_m: o.rms_tip_m,
            first_harmonic_x_m: o.first_harmonic_tip_m.map(|h| h[0]),
            window_rms_x_m: o.window_rms_x_m.clone(),
            ledger_relative_error: o.ledger.balance_relative_error,
            solver: o.solver,
            impacts: o.balls.iter().map(|b| b.impacts_total).sum(),
        }
    }
    /// (max − min)/mean of the window RMS values.
    pub fn settling_spread(&self) -> f64 {
        let s = Stats::of(&self.window_rms_x_m);
        if s.mean > 0.0 { (s.max - s.min) / s.mean } else { 0.0 }
    }
}

/// Static normalisations and model facts reported with every impact result.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelFacts {
    pub frequencies_hz: Vec<f64>,
    pub phi_tip: Vec<f64>,
    pub static_mode1_m: f64,
    pub static_all_modes_m: f64,
    pub ball_positions_from_tip_m: Vec<f64>,
    pub hertz_constant: f64,
    pub diametral_clearance_m: Option<f64>,
    pub radial_free_travel_m: Option<f64>,
}

fn facts(b: &BuiltSystem, setup: &ImpactSetup) -> ModelFacts {
    ModelFacts {
        frequencies_hz: b.frequencies_hz.clone(),
        phi_tip: b.phi_tip.clone(),
        static_mode1_m: b.static_mode1_m_per_n * setup.force_x_n,
        static_all_modes_m: b.static_all_modes_m_per_n * setup.force_x_n,
        ball_positions_from_tip_m: b.ball_positions_from_tip_m.clone(),
        hertz_constant: b.hertz_constant,
        diametral_clearance_m: setup.damper.as_ref().map(|d| d.diametral_clearance_m()),
        radial_free_travel_m: setup.damper.as_ref().map(|d| d.radial_free_travel_m()),
    }
}

/// Every check of a setup: damping ratios and damper against the bar, forces, run settings, ensemble.
pub(super) fn check_setup(s: &ImpactSetup) -> Result<(), JobError> {
    super::impact::validate(&s.bar, s.modes, &s.modal_damping, s.damper.as_ref())?;
    let bad = |f: &str, r: String| Err(JobError::Invalid { field: f.into(), reason: r });
    for (f, v) in [("excitation.force_x_n", s.force_x_n), ("excitation.force_y_n", s.force_y_n)] {
        if !v.is_finite() || v.abs() > 1e5 {
            return bad(f, format!("must be finite and |F| <= 1e5 N, got {v}"));
        }
    }
    let sim = &s.simulation;
    if !(sim.transient_periods.is_finite() && sim.transient_periods >= 0.0) {
        return bad("simulation.transient_periods", format!("must be >= 0, got {}", sim.transient_periods));
    }
    if !(sim.measured_periods.is_finite() && sim.measured_periods >= 1.0) {
        return bad("simulation.measured_periods", format!("must be >= 1, got {}", sim.measured_periods));
    }
    if !(4..=1024).contains(&sim.samples_per_period) {
        return bad("simulation.samples_per_period", format!("must be 4…1024, got {}", sim.samples_per_period));
    }
    if !(sim.relative_tolerance > 1e-12 && sim.relative_tolerance <= 1e-3) {
        return bad(
            "simulation.relative_tolerance",
            format!("must be in (1e-12, 1e-3], got {}", sim.relative_tolerance),
        );
    }
    if !(2..=1_000_000).contains(&sim.max_output_points) {
        return bad(
            "simulation.max_output_points",
            format!("must be 2…1000000 (a bound, not a clamp), got {}", sim.max_output_points),
        );
    }
    if !(1..=64).contains(&sim.windows) {
        return bad("simulation.windows", format!("must be 1…64, got {}", sim.windows));
    }
    if s.ensemble == 0 || s.ensemble > 1000 {
        return bad("ensemble", format!("must be 1…1000, got {}", s.ensemble));
    }
    Ok(())
}

fn map_impact(e: ImpactError) -> JobError {
    match e {
        ImpactError::Cancelled => JobError::Cancelled,
        ImpactError::Invalid { field, reason } => JobError::Invalid { field, reason },
        other => JobError::Impact(other),
    }
}

/// Run one member (or the standard bar when `built` has no balls) at Ω = ratio·ω1.
fn run_harmonic(
    built: &BuiltSystem,
    setup: &ImpactSetup,
    ratio: f64,
    member: usize,
    progress: &dyn Progress,
    cancel: &dyn Cancel,
) -> Result<SimOutput, JobError> {
    let w = ratio * built.omega1_rad_s;
    let period = 2.0 * std::f64::consts::PI / w;
    let s = &setup.simulation;
    let exc = Excitation {
        harmonics: vec![HarmonicForce {
            force_x_n: setup.force_x_n,
            force_y_n: setup.force_y_n,
            omega_rad_s: w,
            phase_x_rad: 0.0,
            phase_y_rad: 0.0,
        }],
        series: None,
    };
    let set = RunSettings {
        t_end_s: (s.transient_periods + s.measured_periods) * period,
        t_measure_from_s: s.transient_periods * period,
        sample_dt_s: period / s.samples_per_period as f64,
        max_output_points: s.max_output_points,
        rtol: s.relative_tolerance,
        max_steps: 2_000_000_000,
        windows: s.windows,
    };
    let init = initial_state(&built.system, setup.seed, member);
    simulate(&built.system, &exc, &init, &set, progress, cancel).map_err(map_impact)
}

fn check_ratio(field: &str, r: f64) -> Result<(), JobError> {
    if !(r.is_finite() && r > 0.05 && r < 20.0) {
        return Err(JobError::Invalid { field: field.into(), reason: format!("must be in (0.05, 20), got {r}") });
    }
    Ok(())
}

/// The forced-response result.
#[derive(Debug, Clone)]
pub struct ForcedResponseOutput {
    pub facts: ModelFacts,
    pub excitation_frequency_hz: Option<f64>,
    pub frequency_ratio: Option<f64>,
    pub rms_x_m: Stats,
    pub rms_y_m: Stats,
    /// √2·mean X_rms / X_st1 (mode-1 normalisation) and with the all-modes static deflection.
    pub gain_mode1: f64,
    pub gain_all_modes: f64,
    pub members: Vec<RunSummary>,
    /// Member 0 in full (time series, trajectories, ledger, ball statistics).
    pub first: SimOutput,
    pub ball_classes: Vec<u8>,
    pub measured_periods: f64,
}

pub fn run_forced(
    job: &ForcedResponseJob,
    progress: &dyn Progress,
    cancel: &dyn Cancel,
) -> Result<ForcedResponseOutput, JobError> {
    let setup = &job.setup;
    let built = build(&setup.bar, setup.modes, &setup.modal_damping, setup.damper.as_ref())?;
    let n = if setup.damper.is_some() { setup.ensemble } else { 1 };
    let (outs, ratio, f_hz, measured_periods) = match &job.drive {
        Drive::Harmonic { frequency_ratio } => {
            let outs: Vec<Result<SimOutput, JobError>> = (0..n)
                .into_par_iter()
                .map(|m| {
                    let sub = SubProgress { parent: progress, start: m as f64 / n as f64, width: 1.0 / n as f64 };
                    run_harmonic(&built, setup, *frequency_ratio, m, &sub, cancel)
                })
                .collect();
            let f = frequency_ratio * built.omega1_rad_s / (2.0 * std::f64::consts::PI);
            (outs, Some(*frequency_ratio), Some(f), setup.simulation.measured_periods)
        }
        Drive::Series { series, duration_s, transient_s, sample_dt_s } => {
            let exc = Excitation { harmonics: Vec::new(), series: Some(series.clone()) };
            let set = RunSettings {
                t_end_s: *duration_s,
                t_measure_from_s: *transient_s,
                sample_dt_s: *sample_dt_s,
                max_output_points: setup.simulation.max_output_points,
                rtol: setup.simulation.relative_tolerance,
                max_steps: 2_000_000_000,
                windows: setup.simulation.windows,
            };
            let outs: Vec<Result<SimOutput, JobError>> = (0..n)
                .into_par_iter()
                .map(|m| {
                    let init = initial_state(&built.system, setup.seed, m);
                    let sub = SubProgress { parent: progress, start: m as f64 / n as f64, width: 1.0 / n as f64 };
                    simulate(&built.system, &exc, &init, &set, &sub, cancel).map_err(map_impact)
                })
                .collect();
            let periods = (duration_s - transient_s) * built.omega1_rad_s / (2.0 * std::f64::consts::PI);
            (outs, None, None, periods)
        }
    };
    let outs: Vec<SimOutput> = outs.into_iter().collect::<Result<_, _>>()?;
    let xs: Vec<f64> = outs.iter().map(|o| o.rms_tip_m[0]).collect();
    let ys: Vec<f64> = outs.iter().map(|o| o.rms_tip_m[1]).collect();
    let rms_x = Stats::of(&xs);
    let st1 = built.static_mode1_m_per_n * setup.force_x_n;
    let st_all = built.static_all_modes_m_per_n * setup.force_x_n;
    let first = outs[0].clone();
    let ball_classes = first.balls.iter().map(|b| trajectory_class(b, measured_periods)).collect();
    Ok(ForcedResponseOutput {
        facts: facts(&built, setup),
        excitation_frequency_hz: f_hz,
        frequency_ratio: ratio,
        gain_mode1: if st1 != 0.0 { 2f64.sqrt() * rms_x.mean / st1.abs() } else { 0.0 },
        gain_all_modes: if st_all != 0.0 { 2f64.sqrt() * rms_x.mean / st_all.abs() } else { 0.0 },
        rms_x_m: rms_x,
        rms_y_m: Stats::of(&ys),
        members: outs.iter().map(RunSummary::of).collect(),
        first,
        ball_classes,
        measured_periods,
    })
}

/// One part of a sweep: a (point, member) run of the damped bar, or the standard bar at a point.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPart {
    pub point: usize,
    /// Ensemble member, or `None` for the standard bar.
    pub member: Option<usize>,
    pub run: RunSummary,
}

/// Parts per frequency point.
fn parts_per_point(job: &FrfSweepJob) -> (usize, bool) {
    let members = if job.setup.damper.is_some() { job.setup.ensemble } else { 0 };
    let standard = job.include_standard || job.setup.damper.is_none();
    (members + usize::from(standard), standard)
}

/// Parts of a grid sweep (one per point and member); a peak search is one part: its rounds depend on each other.
pub fn sweep_parts(job: &FrfSweepJob) -> usize {
    if job.peak_search.is_some() {
        return 1;
    }
    parts_per_point(job).0 * job.frequency_ratios.len()
}

/// Run part `index` of a sweep.
pub fn run_sweep_part(
    job: &FrfSweepJob,
    index: usize,
    progress: &dyn Progress,
    cancel: &dyn Cancel,
) -> Result<SweepPart, JobError> {
    let (per, standard) = parts_per_point(job);
    if job.peak_search.is_some() || index >= per * job.frequency_ratios.len() {
        return Err(JobError::Invalid { field: "part".into(), reason: format!("part {index} out of range") });
    }
    let (point, k) = (index / per, index % per);
    let is_standard = standard && k == per - 1;
    let ratio = job.frequency_ratios[point];
    let damper = if is_standard { None } else { job.setup.damper.as_ref() };
    let built = build(&job.setup.bar, job.setup.modes, &job.setup.modal_damping, damper)?;
    let out = run_harmonic(&built, &job.setup, ratio, if is_standard { 0 } else { k }, progress, cancel)?;
    Ok(SweepPart { point, member: (!is_standard).then_some(k), run: RunSummary::of(&out) })
}

/// One frequency point of the merged sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPoint {
    pub frequency_ratio: f64,
    pub frequency_hz: f64,
    /// Damped bar over the ensemble (absent without a damper).
    pub rms_x_m: Option<Stats>,
    pub rms_y_m: Option<Stats>,
    pub gain: Option<Stats>,
    pub gain_all_modes_mean: Option<f64>,
    pub standard_rms_x_m: Option<f64>,
    pub standard_gain: Option<f64>,
    /// First-harmonic receptance X/F_x [m/N] of the damped bar, ensemble mean, as (real, imaginary): the force is
    /// F_x sin ωt, the tip's first harmonic a cos ωt + b sin ωt, so G = (b + i a)/F_x. `None` without a damper or
    /// when a member could not resolve the harmonic.
    pub receptance_m_per_n: Option<Complex64>,
    /// The same for the standard bar.
    pub standard_receptance_m_per_n: Option<Complex64>,
    pub max_ledger_error: f64,
    pub max_settling_spread: f64,
    pub contacts: u64,
}

#[derive(Debug, Clone)]
pub struct FrfSweepOutput {
    pub facts: ModelFacts,
    pub points: Vec<SweepPoint>,
    /// Peak of the damped bar (or of the standard bar when there is no damper).
    pub peak: Peak,
    pub standard_peak: Option<Peak>,
    pub ensemble: usize,
    /// How a peak search located `peak` (`None` for a grid sweep).
    pub search: Option<Box<SearchPeak>>,
}

/// Merge all parts (index order) into the sweep result.
pub fn merge_sweep(job: &FrfSweepJob, parts: &[SweepPart]) -> Result<FrfSweepOutput, JobError> {
    let (per, standard) = parts_per_point(job);
    let np = job.frequency_ratios.len();
    if parts.len() != per * np {
        return Err(JobError::Internal(format!("sweep merge needs {} parts, got {}", per * np, parts.len())));
    }
    let setup = &job.setup;
    let built = build(&setup.bar, setup.modes, &setup.modal_damping, setup.damper.as_ref())?;
    let g_of = gain_of(&built, setup);
    let members = if setup.damper.is_some() { setup.ensemble } else { 0 };
    // member-by-point gains for the bootstrap
    let mut gains = vec![vec![0.0; np]; members];
    let mut points = Vec::with_capacity(np);
    for p in 0..np {
        let chunk = &parts[p * per..(p + 1) * per];
        for (k, part) in chunk.iter().enumerate() {
            let expect_member = if standard && k == per - 1 { None } else { Some(k) };
            if part.point != p || part.member != expect_member {
                return Err(JobError::Internal(format!("sweep part {} is out of order", p * per + k)));
            }
        }
        let damped: Vec<&RunSummary> = chunk.iter().filter(|c| c.member.is_some()).map(|c| &c.run).collect();
        let std_part = chunk.iter().find(|c| c.member.is_none()).map(|c| &c.run);
        for (m, d) in damped.iter().enumerate() {
            gains[m][p] = g_of(d.rms_tip_m[0]);
        }
        points.push(sweep_point(&built, setup, job.frequency_ratios[p], &damped, std_part));
    }
    let ratios = &job.frequency_ratios;
    let standard_curve: Option<Vec<f64>> =
        standard.then(|| points.iter().map(|p| p.standard_gain.unwrap_or(0.0)).collect());
    let standard_peak = standard_curve.as_ref().map(|g| find_peak(ratios, g));
    let peak = if members > 0 {
        let mean: Vec<f64> = points.iter().map(|p| p.gain.map_or(0.0, |g| g.mean)).collect();
        let mut pk = find_peak(ratios, &mean);
        if members > 1 {
            // bootstrap over members (jointly across points: they share initial states)
            let mut rng = ChaCha8Rng::seed_from_u64(setup.seed ^ 0xB007_5743);
            let b_count = 200;
            let mut zs = Vec::with_capacity(b_count);
            for _ in 0..b_count {
                let pick: Vec<usize> = (0..members).map(|_| rng.random_range(0..members)).collect();
                let curve: Vec<f64> =
                    (0..np).map(|p| pick.iter().map(|&m| gains[m][p]).sum::<f64>() / members as f64).collect();
                zs.push(find_peak(ratios, &curve).zeta_eq);
            }
            pk.zeta_eq_std = Some(Stats::of(&zs).std);
        }
        pk
    } else {
        standard_peak.ok_or_else(|| JobError::Internal("sweep without damper must include the standard bar".into()))?
    };
    Ok(FrfSweepOutput {
        facts: facts(&built, setup),
        points,
        peak,
        standard_peak,
        ensemble: setup.ensemble,
        search: None,
    })
}

/// |G| of a tip RMS: √2·X_rms / X_st1 (mode-1 static deflection under F_x0).
fn gain_of(built: &BuiltSystem, setup: &ImpactSetup) -> impl Fn(f64) -> f64 + Sync + use<> {
    let st1 = (built.static_mode1_m_per_n * setup.force_x_n).abs();
    move |x: f64| if st1 > 0.0 { 2f64.sqrt() * x / st1 } else { 0.0 }
}

/// One merged frequency point from its damped members' runs and the standard bar's run.
fn sweep_point(
    built: &BuiltSystem,
    setup: &ImpactSetup,
    ratio: f64,
    damped: &[&RunSummary],
    std_run: Option<&RunSummary>,
) -> SweepPoint {
    let g_of = gain_of(built, setup);
    let st_all = (built.static_all_modes_m_per_n * setup.force_x_n).abs();
    let xs: Vec<f64> = damped.iter().map(|d| d.rms_tip_m[0]).collect();
    let ys: Vec<f64> = damped.iter().map(|d| d.rms_tip_m[1]).collect();
    let gs: Vec<f64> = xs.iter().map(|x| g_of(*x)).collect();
    let receptance = |r: &RunSummary| {
        r.first_harmonic_x_m.filter(|_| setup.force_x_n != 0.0).map(|[a, b]| Complex64::new(b, a) / setup.force_x_n)
    };
    let member_receptances: Option<Vec<Complex64>> = damped.iter().map(|d| receptance(d)).collect();
    let all = damped.iter().copied().chain(std_run);
    SweepPoint {
        frequency_ratio: ratio,
        frequency_hz: ratio * built.omega1_rad_s / (2.0 * std::f64::consts::PI),
        rms_x_m: (!xs.is_empty()).then(|| Stats::of(&xs)),
        rms_y_m: (!ys.is_empty()).then(|| Stats::of(&ys)),
        gain: (!gs.is_empty()).then(|| Stats::of(&gs)),
        gain_all_modes_mean: (!xs.is_empty() && st_all > 0.0).then(|| 2f64.sqrt() * Stats::of(&xs).mean / st_all),
        standard_rms_x_m: std_run.map(|s| s.rms_tip_m[0]),
        standard_gain: std_run.map(|s| g_of(s.rms_tip_m[0])),
        receptance_m_per_n: member_receptances
            .filter(|g| !g.is_empty())
            .map(|g| g.iter().sum::<Complex64>() / g.len() as f64),
        standard_receptance_m_per_n: std_run.and_then(receptance),
        max_ledger_error: all.clone().map(|c| c.ledger_relative_error).fold(0.0, f64::max),
        max_settling_spread: all.clone().map(|c| c.settling_spread()).fold(0.0, f64::max),
        contacts: all.map(|c| c.solver.contacts).sum(),
    }
}

/// A peak search in this process: each round's runs in parallel on the rayon pool ([`super::peak_search`]).
fn run_peak_search(
    job: &FrfSweepJob,
    plan: &PeakSearchPlan,
    progress: &dyn Progress,
    cancel: &dyn Cancel,
) -> Result<FrfSweepOutput, JobError> {
    let setup = &job.setup;
    let built = build(&setup.bar, setup.modes, &setup.modal_damping, setup.damper.as_ref())?;
    let g_of = gain_of(&built, setup);
    let batch = super::peak_search::parallel_batch(|ratio, member| {
        run_harmonic(&built, setup, ratio, member, &crate::physics::NoProgress, cancel).map(|o| RunSummary::of(&o))
    });
    let outcome = super::peak_search::search(
        plan,
        batch,
        |r: &RunSummary| g_of(r.rms_tip_m[0]),
        |done, typical| progress.report((done as f64 / typical as f64).min(0.99)),
    )?;
    let points: Vec<SweepPoint> = outcome
        .points
        .iter()
        .map(|(ratio, runs)| sweep_point(&built, setup, *ratio, &runs.iter().collect::<Vec<_>>(), None))
        .collect();
    let pk = outcome.peak;
    let peak = Peak {
        gain: pk.gain,
        frequency_ratio: pk.frequency_ratio,
        zeta_eq: pk.zeta_eq,
        zeta_eq_std: pk.zeta_eq_std,
        half_power_zeta: None,
        grid_gain: pk.grid_gain,
        grid_frequency_ratio: pk.grid_frequency_ratio,
        fitted: false,
    };
    Ok(FrfSweepOutput {
        facts: facts(&built, setup),
        points,
        peak,
        standard_peak: None,
        ensemble: setup.ensemble,
        search: Some(Box::new(pk)),
    })
}

/// Run a whole sweep in this process (parts in parallel on the rayon pool, merged in index order).
pub fn run_sweep(job: &FrfSweepJob, progress: &dyn Progress, cancel: &dyn Cancel) -> Result<FrfSweepOutput, JobError> {
    if let Some(plan) = &job.peak_search {
        return run_peak_search(job, plan, progress, cancel);
    }
    let n = sweep_parts(job);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let parts: Vec<Result<SweepPart, JobError>> = (0..n)
        .into_par_iter()
        .map(|i| {
            let r = run_sweep_part(job, i, &crate::physics::NoProgress, cancel);
            let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress.report(d as f64 / n as f64);
            r
        })
        .collect();
    let parts: Vec<SweepPart> = parts.into_iter().collect::<Result<_, _>>()?;
    merge_sweep(job, &parts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sdof_fit_recovers_the_exact_peak() {
        let zeta: f64 = 0.0045;
        let ratios: Vec<f64> = (0..21).map(|i| 0.99 + 0.001 * i as f64).collect();
        let g: Vec<f64> =
            ratios.iter().map(|r| 1.0 / ((1.0 - r * r).powi(2) + (2.0 * zeta * r).powi(2)).sqrt()).collect();
        let p = find_peak(&ratios, &g);
        let exact = 1.0 / (2.0 * zeta * (1.0 - zeta * zeta).sqrt());
        assert!(p.fitted);
        assert!((p.gain / exact - 1.0).abs() < 1e-9, "{} vs {exact}", p.gain);
        assert!((p.zeta_eq / zeta - 1.0).abs() < 1e-9);
        assert!((p.half_power_zeta.unwrap() / zeta - 1.0).abs() < 0.01);
        assert!((p.frequency_ratio - (1.0 - 2.0 * zeta * zeta).sqrt()).abs() < 1e-9);
    }

    /// The standard bar is linear: its swept first-harmonic receptance is the modal sum
    /// Σ Φ_k(tip)² / (ω_k² − Ω² + 2iζ_k ω_k Ω), phase included, once the start-up transient has died out.
    #[test]
    fn the_standard_bars_swept_receptance_is_the_modal_sum() {
        let zeta = [0.05, 0.05];
        let setup = ImpactSetup {
            bar: BoringBar::thesis(0.112, 4.25e10),
            modes: 2,
            modal_damping: zeta.to_vec(),
            damper: None,
            force_x_n: 1.78,
            force_y_n: 0.0,
            // 60 periods at ζ = 0.05 leave exp(−2π·0.05·60) ≈ 6e−9 of the transient
            simulation: SimulationSettings { transient_periods: 60.0, measured_periods: 20.0, ..Default::default() },
            ensemble: 1,
            seed: 1,
        };
        let ratios = vec![0.5, 0.95, 1.0, 1.4];
        let job = FrfSweepJob::new(setup.clone(), ratios.clone(), true).unwrap();
        let out = run_sweep(&job, &crate::physics::NoProgress, &crate::physics::NeverCancel).unwrap();
        let built = build(&setup.bar, setup.modes, &setup.modal_damping, None).unwrap();
        for (p, r) in out.points.iter().zip(&ratios) {
            let w = r * built.omega1_rad_s;
            let exact: Complex64 = built
                .system
                .modes
                .iter()
                .zip(zeta)
                .map(|(m, z)| {
                    let wk = m.omega_rad_s;
                    m.phi_tip * m.phi_tip / Complex64::new(wk * wk - w * w, 2.0 * z * wk * w)
                })
                .sum();
            let g = p.standard_receptance_m_per_n.expect("resolved");
            assert!((g - exact).norm() / exact.norm() < 1e-4, "ratio {r}: {g} vs {exact}");
        }
    }

    #[test]
    fn stats_are_textbook() {
        let s = Stats::of(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!((s.mean, s.median, s.min, s.max, s.n), (2.5, 2.5, 1.0, 4.0, 4));
        assert!((s.std - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
    }
}
