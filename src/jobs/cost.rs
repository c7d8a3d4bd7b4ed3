//! Compute budgets: an estimate of how much work a job is, before it is queued.
//!
//! The service rejects a job whose estimate exceeds its configured limits with a 422 that names the field driving
//! the cost ([`JobCost::driver`]), so a client learns *what* to shrink instead of waiting for a job that would tie
//! up a worker for hours. Estimates only need to be right within a small factor; they are never used to schedule.
//!
//! Unit: one work unit is roughly one millisecond of one core of a release build. When adding a job kind, add an
//! arm that multiplies its size parameters (simulated seconds × balls × ensemble members × frequency points, …)
//! and name the parameter that dominates as `driver`.

use super::JobSpec;
use super::forced::{Drive, FrfSweepJob, ImpactSetup};
use super::modal::ModalJob;
use super::stability::ModeSource;
use crate::physics::signal::types::RecordingData;

/// The estimated size of a job.
#[derive(Debug, Clone, PartialEq)]
pub struct JobCost {
    /// Estimated work [≈ core-milliseconds, release build].
    pub work_units: f64,
    /// Parts the job splits into (as [`super::parts`]).
    pub parts: usize,
    /// Dotted name (job document names, as in `JobError::Invalid`) of the parameter that drives the cost: the field
    /// a client should reduce when the job is too big.
    pub driver: &'static str,
}

/// Estimate the cost of a job.
pub fn cost(spec: &JobSpec) -> JobCost {
    match spec {
        JobSpec::Modal(job) => modal(job, super::parts(spec)),
        JobSpec::ForcedResponse(job) => {
            let periods = match &job.drive() {
                Drive::Harmonic { .. } => {
                    job.setup().simulation.transient_periods + job.setup().simulation.measured_periods
                }
                // a sampled force: about one period per millisecond near the first mode of a boring bar
                Drive::Series { duration_s, .. } => duration_s * 1000.0,
            };
            let runs = job.setup().ensemble.max(1) as f64;
            let driver = if runs > 1.0 { "ensemble" } else { "simulation.measured_periods" };
            JobCost { work_units: runs * per_run(job.setup(), periods, true), parts: 1, driver }
        }
        JobSpec::FrfSweep(job) => sweep(job, super::parts(spec)),
        JobSpec::ParametricMap(job) => {
            let s = &job.setup().simulation;
            let periods = s.transient_periods + s.measured_periods;
            // each cell: a coarse grid plus golden-section steps, each an ensemble of damped runs
            let evaluations = (job.search().coarse_points + job.search().refine_steps) as f64;
            let per_cell = evaluations * job.setup().ensemble.max(1) as f64 * per_run(job.setup(), periods, true);
            let cells = super::parts(spec);
            let driver = if job.setup().ensemble > cells { "ensemble" } else { "axes" };
            JobCost { work_units: cells as f64 * per_cell, parts: cells, driver }
        }
        JobSpec::Stability(job) => {
            // lobes are cheap (a few thousand FRF evaluations); a damper sweep for ζ_eq dominates when present
            let lobes = 1.0 + 1e-3 * job.max_points_per_lobe() as f64 * 10.0;
            let sweep_units = match job.source() {
                ModeSource::Bar { damper_sweep: Some(s), mode1_damping_override: None, .. } => {
                    sweep(s, super::parts(&JobSpec::FrfSweep((**s).clone()))).work_units
                }
                _ => 0.0,
            };
            let band_units = job.band().map_or(0.0, |b| band(b, job.source()));
            let driver = if band_units > lobes.max(sweep_units) {
                "band.draws"
            } else if sweep_units > lobes {
                "damper"
            } else {
                "max_points_per_lobe"
            };
            JobCost { work_units: lobes + sweep_units + band_units, parts: 1, driver }
        }
        JobSpec::Cutting(job) => cutting(job),
        JobSpec::CuttingScan(job) => {
            let cells = super::parts(spec);
            let per_cell = job.first_cell().map_or(1.0, |c| cutting(&c).work_units);
            JobCost { work_units: cells as f64 * per_cell, parts: cells, driver: "depth_of_cut_m" }
        }
        JobSpec::OverhangLimit(job) => {
            let costs: Vec<JobCost> = job.cases().iter().map(|c| cutting(&c.job)).collect();
            let sweeps = costs.iter().filter(|c| c.driver == "damper").count();
            let driver = if sweeps > 0 { "damper" } else { "length_to_diameter" };
            JobCost { work_units: costs.iter().map(|c| c.work_units).sum(), parts: 1, driver }
        }
        JobSpec::RecordingAnalysis(job) => {
            // FFTs and fits: roughly linear in the samples read (files are already parsed at validation)
            let samples: usize = job
                .recordings
                .iter()
                .map(|r| match &r.recording.data {
                    RecordingData::TimeSeries(t) => t.len() * t.channels.len().max(1),
                    RecordingData::Frf(_) => 10_000,
                })
                .sum();
            JobCost { work_units: 1.0 + 1e-4 * samples as f64, parts: 1, driver: "recordings" }
        }
        JobSpec::Reconcile(job) => reconcile(job),
    }
}

/// A band: every draw (and two per uncertain parameter for the gradient) builds the chatter grid, ~0.1 core-ms
/// per mode, and solves the limit at every band speed, ~5 µs per mode and speed.
fn band(b: &super::stability::Band, source: &ModeSource) -> f64 {
    let modes = match source {
        ModeSource::Explicit(m) => m.len(),
        ModeSource::Bar { modes, .. } => *modes,
    } as f64;
    let solves = (b.draws + 1 + 6 * b.uncertainties.len()) as f64;
    solves * modes * (0.1 + 5e-3 * b.speeds as f64)
}

/// A cut: ~0.3 µs per RK4 step and mode (release), the steps fixed by the fastest mode; a bar source is costed
/// at its first modes' typical 1 kHz (a slender bar's are below), and a damper sweep adds its own cost.
fn cutting(job: &super::cutting::CuttingJob) -> JobCost {
    let cut = job.cut();
    let (modes, f_max, duration) = match job.source() {
        ModeSource::Explicit(m) => {
            (m.len(), m.iter().map(|m| m.natural_frequency_hz).fold(0.0, f64::max), job.duration_s(m))
        }
        ModeSource::Bar { modes, .. } => (*modes, 1000.0 * *modes as f64, cut.duration_s.unwrap_or(2.0)),
    };
    let steps = duration * f_max * f64::from(cut.steps_per_mode_period);
    let sim = 1.0 + 3e-4 * steps * modes as f64;
    let sweep_units = match job.source() {
        ModeSource::Bar { damper_sweep: Some(s), mode1_damping_override: None, .. } => {
            sweep(s, super::parts(&JobSpec::FrfSweep((**s).clone()))).work_units
        }
        _ => 0.0,
    };
    let driver = if sweep_units > sim { "damper" } else { "simulation.duration_s" };
    JobCost { work_units: sim + sweep_units, parts: 1, driver }
}

/// Reconcile: the recordings are analysed once (linear in samples); then every model (baseline, each candidate,
/// the pairs) is fitted by Levenberg–Marquardt from a few starts, each evaluation one modal solve per record
/// (~2 core-ms for a few modes).
fn reconcile(job: &super::reconcile::ReconcileJob) -> JobCost {
    use crate::physics::reconcile::RecordSource;
    let p = &job.problem;
    let samples: usize = p
        .records()
        .iter()
        .map(|r| match &r.source {
            RecordSource::Derived(_) => 0,
            RecordSource::Recording { recording, .. } => match &recording.data {
                RecordingData::TimeSeries(t) => t.len() * t.channels.len().max(1),
                RecordingData::Frf(_) => 10_000,
            },
        })
        .sum();
    let analysis = 1e-4 * samples as f64;
    let pool = p.options().pair_pool.min(p.candidates().len()) as f64;
    let pairs = if p.options().try_pairs { pool * (pool - 1.0) / 2.0 } else { 0.0 };
    let models = 1.0 + p.candidates().len() as f64 + pairs;
    let evaluations = (p.options().max_lm_patience * (p.uncertain().len() + 3)) as f64;
    let per_solve = 0.5 * (p.baseline().modes as f64 + 2.0);
    let fits = models * evaluations * p.records().len() as f64 * per_solve;
    let driver = if analysis > fits { "records" } else { "candidates" };
    JobCost { work_units: 1.0 + analysis + fits, parts: 1, driver }
}

/// One impact simulation: ~0.4 core-ms per excitation period with the thesis's 11 balls (measured on the
/// impact benchmark: 0.2–0.3 wall-s per simulated second at ~725 Hz), scaling with the number of bodies; a bar
/// without balls integrates a few modes only.
fn per_run(setup: &ImpactSetup, periods: f64, with_damper: bool) -> f64 {
    let balls = if with_damper { setup.damper.as_ref().map_or(0, |d| d.balls) } else { 0 } as f64;
    let modes = setup.modes.max(1) as f64 / 2.0;
    periods * 0.4 * modes * (1.0 + balls) / 12.0
}

/// A sweep: its parts are (frequency point × ensemble member) runs, plus a standard-bar run per point.
fn sweep(job: &FrfSweepJob, parts: usize) -> JobCost {
    let s = &job.setup().simulation;
    let periods = s.transient_periods + s.measured_periods;
    if let Some(plan) = job.peak_search_plan() {
        // the rounds depend on the results; the typical count is the estimate (within the small factor asked)
        let runs = plan.typical_runs() as f64;
        return JobCost { work_units: runs * per_run(job.setup(), periods, true), parts, driver: "ensemble" };
    }
    let points = job.frequency_ratios().len() as f64;
    let members = if job.setup().damper.is_some() { job.setup().ensemble as f64 } else { 0.0 };
    let standard = job.include_standard() || job.setup().damper.is_none();
    let per_point = members * per_run(job.setup(), periods, true)
        + if standard { per_run(job.setup(), periods, false) } else { 0.0 };
    let driver = if points >= members { "frequency_ratio.count" } else { "ensemble" };
    JobCost { work_units: points * per_point, parts, driver }
}

/// Modal: a few ms per mode for the root search, plus the FRF (modes × frequencies) and the sampled shapes.
fn modal(job: &ModalJob, parts: usize) -> JobCost {
    let modes = job.modes() as f64;
    let frf_points = job.frf().map_or(0, |f| f.frequencies_hz.len()) as f64;
    let shape_points = (job.shape_points() + job.evaluate_from_tip_m().len()) as f64;
    let solve = 2.0 * modes;
    let frf = 2e-3 * modes * frf_points;
    let shapes = 1e-3 * modes * shape_points;
    let driver = if frf >= solve.max(shapes) {
        "frf.frequency_hz.count"
    } else if shapes > solve {
        "shape_points"
    } else {
        "modes"
    };
    JobCost { work_units: solve + frf + shapes, parts, driver }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::jobs::modal::FrfRequest;
    use crate::physics::beam::BoringBar;

    fn job(modes: usize, frf_points: usize) -> JobSpec {
        JobSpec::Modal(
            ModalJob::new(
                BoringBar::thesis(0.112, 4.25e10),
                modes,
                101,
                vec![],
                (frf_points > 0).then(|| FrfRequest {
                    output_from_tip_m: 0.0,
                    input_from_tip_m: 0.0,
                    damping_ratios: vec![0.01],
                    frequencies_hz: vec![100.0; frf_points],
                }),
            )
            .unwrap(),
        )
    }

    #[test]
    fn modal_cost_grows_with_its_size_and_names_the_driver() {
        let small = cost(&job(2, 0));
        assert_eq!(small.parts, 1);
        assert_eq!(small.driver, "modes");
        assert!(small.work_units < 10.0);
        let big = cost(&job(10, 100_000));
        assert_eq!(big.driver, "frf.frequency_hz.count");
        assert!(big.work_units > 100.0 * small.work_units);
    }

    /// A stability band costs about its draws × speeds (2000 × 200 on one mode: ≈ 2 core-seconds) and names
    /// `band.draws`; without a band the lobes are a few units.
    #[test]
    fn a_stability_band_dominates_its_jobs_cost() {
        use crate::jobs::stability::{Band, StabilityJob};
        use crate::physics::stability::{Mode, ModeUncertainty, SpeedRange};
        let modes = ModeSource::Explicit(vec![Mode::sdof(725.0, 1.2e6, 0.02)]);
        let plain = StabilityJob::new(modes, 0.0, 2e9, SpeedRange { from_rpm: 4000.0, to_rpm: 20000.0 }, 400).unwrap();
        let u = ModeUncertainty { natural_frequency_hz: 1.0, stiffness_n_m: 1e4, damping_ratio: 1e-3 };
        let band = Band { uncertainties: vec![u], probabilities: vec![0.05, 0.95], draws: 2000, seed: 1, speeds: 200 };
        let c0 = cost(&JobSpec::Stability(plain.clone()));
        let c1 = cost(&JobSpec::Stability(plain.with_band(band).unwrap()));
        assert_eq!((c0.driver, c1.driver), ("max_points_per_lobe", "band.draws"));
        assert!(
            c0.work_units < 10.0 && (1000.0..5000.0).contains(&c1.work_units),
            "{} {}",
            c0.work_units,
            c1.work_units
        );
    }
}
