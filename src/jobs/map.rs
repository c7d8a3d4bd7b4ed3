//! The `parametric_map` job: the resonance peak of the impact-damper bar over a grid of design and load parameters
//! (thesis Section 4.2.5, Figures 24–28, Tables 10–11).
//!
//! Every cell is one part (persisted as it finishes, so a restarted server resumes the map) and runs a **peak
//! search** instead of a dense sweep: the ensemble-mean tip RMS is evaluated on a coarse grid of Ω/ω1, the best
//! grid point is bracketed by its neighbours, and a golden-section search refines the bracket. Only the peak is
//! needed, and this needs a fraction of the dense sweep's frequency evaluations; the README measures what the
//! shortcut costs against a dense reference.
//!
//! **Continuation.** The balls need ~200 forcing periods to settle from rest (50 periods over-estimate the RMS by
//! 60 %, measured), which would dominate the cost. So only a cell's first frequency starts from rest with the full
//! transient; every later evaluation of a member starts from the final state of that member's evaluation at the
//! nearest frequency already done, with `continuation_transient_periods` (default 40). This follows the response
//! branch like a slow sweep would (documented: on coexisting attractors it may keep the previous one).

use super::JobError;
use super::forced::{ImpactSetup, Stats, check_setup, zeta_from_gain};
use super::impact::{BuiltSystem, build, initial_state};
use crate::physics::impact::{Excitation, HarmonicForce, ImpactError, InitialState, RunSettings, simulate};
use crate::physics::{Cancel, NoProgress, Progress};

/// A swept parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MapParameter {
    /// Multiplier of the base diametral clearance (the ball stays, the cavity diameter changes).
    GapMultiplier,
    /// Multiplier of both force amplitudes.
    ForceMultiplier,
    /// Number of balls (positions by Eq. 50).
    Balls,
    /// Overhang in bar diameters.
    OverhangLd,
    Restitution,
    FrictionCoefficient,
}

impl MapParameter {
    pub fn name(&self) -> &'static str {
        match self {
            MapParameter::GapMultiplier => "gap_multiplier",
            MapParameter::ForceMultiplier => "force_multiplier",
            MapParameter::Balls => "balls",
            MapParameter::OverhangLd => "overhang_ld",
            MapParameter::Restitution => "restitution",
            MapParameter::FrictionCoefficient => "friction_coefficient",
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct MapAxis {
    pub parameter: MapParameter,
    pub values: Vec<f64>,
}

/// How each cell's peak is found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeakSearch {
    pub from_ratio: f64,
    pub to_ratio: f64,
    /// Coarse grid points (≥ 3).
    pub coarse_points: usize,
    /// Golden-section steps after bracketing.
    pub refine_steps: usize,
    /// Transient periods of evaluations continued from a neighbouring frequency's final state.
    pub continuation_transient_periods: f64,
}

/// A validated parametric map: built only by [`ParametricMapJob::new`], which checks the base setup, the axes, the
/// search and that every cell builds, once; cells, parts and the merge trust it.
#[derive(Debug, Clone)]
pub struct ParametricMapJob {
    /// Base configuration (must include a damper); cells modify it.
    setup: ImpactSetup,
    /// One to three axes (the first varies slowest).
    axes: Vec<MapAxis>,
    search: PeakSearch,
}

impl ParametricMapJob {
    pub fn new(setup: ImpactSetup, axes: Vec<MapAxis>, search: PeakSearch) -> Result<Self, JobError> {
        let job = ParametricMapJob { setup, axes, search };
        check(&job)?;
        Ok(job)
    }

    pub fn setup(&self) -> &ImpactSetup {
        &self.setup
    }

    pub fn axes(&self) -> &[MapAxis] {
        &self.axes
    }

    pub fn search(&self) -> &PeakSearch {
        &self.search
    }
}

/// One evaluated frequency of a cell's search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation {
    pub frequency_ratio: f64,
    pub rms_x_m: Stats,
}

/// A finished cell (one part).
#[derive(Debug, Clone, PartialEq)]
pub struct MapCell {
    pub index: usize,
    /// Parameter values of this cell, one per axis.
    pub values: Vec<f64>,
    pub evaluations: Vec<Evaluation>,
    pub peak_rms_x_m: f64,
    pub peak_frequency_ratio: f64,
    /// √2·peak RMS / X_st1 and ζ_eq from Eq. (52).
    pub peak_gain: f64,
    pub zeta_eq: f64,
}

#[derive(Debug, Clone)]
pub struct ParametricMapOutput {
    pub axes: Vec<MapAxis>,
    pub cells: Vec<MapCell>,
    /// Index of the cell with the lowest peak RMS, and of the one with the highest ζ_eq.
    pub best_rms: usize,
    pub best_zeta: usize,
    /// What the multipliers multiply: the damper's diametral clearance [m] and the force amplitudes F_x0, F_y0 [N].
    pub base_diametral_clearance_m: f64,
    pub base_force_n: [f64; 2],
}

pub fn cells(job: &ParametricMapJob) -> usize {
    job.axes.iter().map(|a| a.values.len()).product()
}

fn check(job: &ParametricMapJob) -> Result<(), JobError> {
    let bad = |f: String, r: String| Err(JobError::Invalid { field: f, reason: r });
    check_setup(&job.setup)?;
    if job.setup.damper.is_none() {
        return bad("damper".into(), "a parametric map needs an impact damper".into());
    }
    if job.axes.is_empty() || job.axes.len() > 3 {
        return bad("axes".into(), format!("give one to three axes, got {}", job.axes.len()));
    }
    for (i, a) in job.axes.iter().enumerate() {
        if job.axes[..i].iter().any(|b| b.parameter == a.parameter) {
            return bad(format!("axes[{i}].parameter"), format!("{} appears twice", a.parameter.name()));
        }
    }
    for (i, a) in job.axes.iter().enumerate() {
        if a.values.is_empty() || a.values.len() > 100 {
            return bad(format!("axes[{i}].values"), format!("needs 1…100 values, got {}", a.values.len()));
        }
        for (k, v) in a.values.iter().enumerate() {
            let ok = match a.parameter {
                MapParameter::GapMultiplier | MapParameter::ForceMultiplier => v.is_finite() && *v > 0.0 && *v <= 100.0,
                MapParameter::Balls => v.fract() == 0.0 && *v >= 1.0 && *v <= 200.0,
                MapParameter::OverhangLd => v.is_finite() && *v > 0.0 && *v <= 100.0,
                MapParameter::Restitution => v.is_finite() && *v > 0.0 && *v <= 1.0,
                MapParameter::FrictionCoefficient => v.is_finite() && *v >= 0.0 && *v <= 2.0,
            };
            if !ok {
                return bad(format!("axes[{i}].values[{k}]"), format!("{v} is not a valid {}", a.parameter.name()));
            }
        }
    }
    if cells(job) > 10_000 {
        return bad("axes".into(), format!("{} cells exceed the limit of 10000", cells(job)));
    }
    let s = &job.search;
    if !(s.from_ratio.is_finite() && s.from_ratio > 0.05 && s.to_ratio > s.from_ratio && s.to_ratio < 20.0) {
        return bad("search.from".into(), format!("need 0.05 < from < to < 20, got {} … {}", s.from_ratio, s.to_ratio));
    }
    if !(3..=200).contains(&s.coarse_points) {
        return bad("search.coarse_points".into(), format!("must be 3…200, got {}", s.coarse_points));
    }
    if !(s.continuation_transient_periods.is_finite() && s.continuation_transient_periods >= 0.0) {
        return bad(
            "search.continuation_transient_periods".into(),
            format!("must be >= 0, got {}", s.continuation_transient_periods),
        );
    }
    if s.refine_steps > 50 {
        return bad("search.refine_steps".into(), format!("must be <= 50, got {}", s.refine_steps));
    }
    // every cell must build (balls fit, cavity smaller than the bar, …)
    for index in 0..cells(job) {
        let setup = cell_setup(job, index)?;
        super::impact::validate(&setup.bar, setup.modes, &setup.modal_damping, setup.damper.as_ref()).map_err(|e| {
            match e {
                JobError::Invalid { field, reason } => {
                    JobError::Invalid { field, reason: format!("{reason} (cell {index}: {})", describe(job, index)) }
                }
                other => other,
            }
        })?;
    }
    Ok(())
}

fn cell_values(job: &ParametricMapJob, index: usize) -> Vec<f64> {
    let mut rest = index;
    let mut vals = vec![0.0; job.axes.len()];
    for (i, a) in job.axes.iter().enumerate().rev() {
        vals[i] = a.values[rest % a.values.len()];
        rest /= a.values.len();
    }
    vals
}

fn describe(job: &ParametricMapJob, index: usize) -> String {
    job.axes
        .iter()
        .zip(cell_values(job, index))
        .map(|(a, v)| format!("{} = {v}", a.parameter.name()))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The configuration of cell `index`.
pub fn cell_setup(job: &ParametricMapJob, index: usize) -> Result<ImpactSetup, JobError> {
    let mut s = job.setup.clone();
    let Some(d) = s.damper.as_mut() else {
        return Err(JobError::Invalid { field: "damper".into(), reason: "required".into() });
    };
    let base_gap = d.diametral_clearance_m();
    for (axis, v) in job.axes.iter().zip(cell_values(job, index)) {
        match axis.parameter {
            MapParameter::GapMultiplier => d.cavity_diameter_m = d.ball_diameter_m + v * base_gap,
            MapParameter::ForceMultiplier => {
                s.force_x_n = job.setup.force_x_n * v;
                s.force_y_n = job.setup.force_y_n * v;
            }
            MapParameter::Balls => {
                d.balls = v as usize;
                d.positions_from_tip_m = None;
            }
            MapParameter::OverhangLd => s.bar.bar.overhang_m = v * s.bar.bar.diameter_m,
            MapParameter::Restitution => d.restitution = v,
            MapParameter::FrictionCoefficient => d.friction_coefficient = v,
        }
    }
    Ok(s)
}

/// Evaluate the ensemble at `ratio`; members start from `starts` (continuation) or from rest. Returns the
/// evaluation and the members' final states.
fn evaluate(
    built: &BuiltSystem,
    setup: &ImpactSetup,
    ratio: f64,
    starts: Option<&[InitialState]>,
    continuation_transient_periods: f64,
    cancel: &dyn Cancel,
) -> Result<(Evaluation, Vec<InitialState>), JobError> {
    let w = ratio * built.omega1_rad_s;
    let period = 2.0 * std::f64::consts::PI / w;
    let sim = &setup.simulation;
    let transient = if starts.is_some() { continuation_transient_periods } else { sim.transient_periods };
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
        t_end_s: (transient + sim.measured_periods) * period,
        t_measure_from_s: transient * period,
        sample_dt_s: period / sim.samples_per_period as f64,
        max_output_points: 2,
        rtol: sim.relative_tolerance,
        max_steps: 2_000_000_000,
        windows: 1,
    };
    let mut xs = Vec::with_capacity(setup.ensemble);
    let mut finals = Vec::with_capacity(setup.ensemble);
    for m in 0..setup.ensemble {
        let init = match starts {
            Some(s) => s[m].clone(),
            None => initial_state(&built.system, setup.seed, m),
        };
        let out = simulate(&built.system, &exc, &init, &set, &NoProgress, cancel).map_err(|e| match e {
            ImpactError::Cancelled => JobError::Cancelled,
            other => JobError::Impact(other),
        })?;
        xs.push(out.rms_tip_m[0]);
        finals.push(out.final_state);
    }
    Ok((Evaluation { frequency_ratio: ratio, rms_x_m: Stats::of(&xs) }, finals))
}

/// Run one cell: coarse grid, bracket, golden-section refinement on the ensemble-mean RMS.
pub fn run_cell(
    job: &ParametricMapJob,
    index: usize,
    progress: &dyn Progress,
    cancel: &dyn Cancel,
) -> Result<MapCell, JobError> {
    if index >= cells(job) {
        return Err(JobError::Invalid { field: "part".into(), reason: format!("cell {index} out of range") });
    }
    let setup = cell_setup(job, index)?;
    let built = build(&setup.bar, setup.modes, &setup.modal_damping, setup.damper.as_ref())?;
    let s = job.search;
    let total = s.coarse_points + s.refine_steps;
    let mut evals: Vec<Evaluation> = Vec::with_capacity(total);
    // final states per evaluated frequency, for continuation
    let mut states: Vec<(f64, Vec<InitialState>)> = Vec::with_capacity(total);
    let ct = s.continuation_transient_periods;
    let eval_at = |r: f64, states: &mut Vec<(f64, Vec<InitialState>)>| -> Result<Evaluation, JobError> {
        let nearest =
            states.iter().min_by(|a, b| (a.0 - r).abs().total_cmp(&(b.0 - r).abs())).map(|(_, st)| st.as_slice());
        let (e, finals) = evaluate(&built, &setup, r, nearest, ct, cancel)?;
        states.push((r, finals));
        Ok(e)
    };
    for i in 0..s.coarse_points {
        let r = s.from_ratio + (s.to_ratio - s.from_ratio) * i as f64 / (s.coarse_points - 1) as f64;
        evals.push(eval_at(r, &mut states)?);
        progress.report(evals.len() as f64 / total as f64);
    }
    let best = (0..evals.len()).max_by(|&a, &b| evals[a].rms_x_m.mean.total_cmp(&evals[b].rms_x_m.mean)).unwrap_or(0);
    let h = (s.to_ratio - s.from_ratio) / (s.coarse_points - 1) as f64;
    let (mut a, mut b) = (evals[best].frequency_ratio - h, evals[best].frequency_ratio + h);
    a = a.max(s.from_ratio);
    b = b.min(s.to_ratio);
    // golden section (maximisation) on [a, b]
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    let mut x1 = b - phi * (b - a);
    let mut x2 = a + phi * (b - a);
    let mut f1: Option<f64> = None;
    let mut f2: Option<f64> = None;
    for _ in 0..s.refine_steps {
        if f1.is_none() {
            let e = eval_at(x1, &mut states)?;
            f1 = Some(e.rms_x_m.mean);
            evals.push(e);
        } else if f2.is_none() {
            let e = eval_at(x2, &mut states)?;
            f2 = Some(e.rms_x_m.mean);
            evals.push(e);
        }
        progress.report(evals.len() as f64 / total as f64);
        if let (Some(v1), Some(v2)) = (f1, f2) {
            if v1 > v2 {
                b = x2;
                x2 = x1;
                f2 = Some(v1);
                x1 = b - phi * (b - a);
                f1 = None;
            } else {
                a = x1;
                x1 = x2;
                f1 = Some(v2);
                x2 = a + phi * (b - a);
                f2 = None;
            }
        }
    }
    let top = evals.iter().max_by(|p, q| p.rms_x_m.mean.total_cmp(&q.rms_x_m.mean)).copied().unwrap_or(evals[0]);
    let st1 = (built.static_mode1_m_per_n * setup.force_x_n).abs();
    let gain = if st1 > 0.0 { 2f64.sqrt() * top.rms_x_m.mean / st1 } else { 0.0 };
    evals.sort_by(|p, q| p.frequency_ratio.total_cmp(&q.frequency_ratio));
    Ok(MapCell {
        index,
        values: cell_values(job, index),
        evaluations: evals,
        peak_rms_x_m: top.rms_x_m.mean,
        peak_frequency_ratio: top.frequency_ratio,
        peak_gain: gain,
        zeta_eq: zeta_from_gain(gain),
    })
}

pub fn merge(job: &ParametricMapJob, cells_in: Vec<MapCell>) -> Result<ParametricMapOutput, JobError> {
    let n = cells(job);
    if cells_in.len() != n {
        return Err(JobError::Internal(format!("map merge needs {n} cells, got {}", cells_in.len())));
    }
    for (i, c) in cells_in.iter().enumerate() {
        if c.index != i {
            return Err(JobError::Internal(format!("map cell {i} is out of order")));
        }
    }
    let best_rms = (0..n).min_by(|&a, &b| cells_in[a].peak_rms_x_m.total_cmp(&cells_in[b].peak_rms_x_m)).unwrap_or(0);
    let best_zeta = (0..n).max_by(|&a, &b| cells_in[a].zeta_eq.total_cmp(&cells_in[b].zeta_eq)).unwrap_or(0);
    Ok(ParametricMapOutput {
        axes: job.axes.clone(),
        cells: cells_in,
        best_rms,
        best_zeta,
        base_diametral_clearance_m: job.setup.damper.as_ref().map_or(0.0, |d| d.diametral_clearance_m()),
        base_force_n: [job.setup.force_x_n, job.setup.force_y_n],
    })
}

/// Run the whole map in this process (cells in parallel, merged in index order).
pub fn run(
    job: &ParametricMapJob,
    progress: &dyn Progress,
    cancel: &dyn Cancel,
) -> Result<ParametricMapOutput, JobError> {
    merge(job, super::run_cells(cells(job), progress, |i| run_cell(job, i, &NoProgress, cancel))?)
}
