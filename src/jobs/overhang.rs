//! The `overhang_limit` job (issue 15 item 3): for one cut and one bar family (standard, or impact damper with its
//! ball rule), every overhang of a list simulated as a `cutting` job and answered by the linear route beside it; the
//! longest stable overhang by each, and which one limits.
//!
//! What "simulation" means here: the time-domain cut of `physics::cutting` with the bar's modes. An impact-damper
//! bar is simulated with its balls in the bar by default (`simulation.damper_model` `balls`: contact, friction and
//! gravity of the impact solver, the bar at its own modal damping), so that route is independent of the ζ_eq the
//! linear route rests on; with `zeta_eq` it enters with mode 1's ζ_eq and repeats the linear answer up to the
//! nonlinearity of the chip breaking off.

use super::JobError;
use super::cutting::{CuttingJob, CuttingOutput, run as run_cut};
use super::stability::ModeSource;
use crate::physics::cutting::Verdict;
use crate::physics::progress::SubProgress;
use crate::physics::{Cancel, Progress};

/// Most overhangs in one job.
pub const MAX_OVERHANGS: usize = 40;

/// One overhang of the family, with its cut.
#[derive(Debug, Clone)]
pub struct OverhangCase {
    pub overhang_m: f64,
    pub length_to_diameter: f64,
    /// Balls by the family's rule (impact-damper family).
    pub balls: Option<usize>,
    pub job: CuttingJob,
}

#[derive(Debug, Clone)]
pub struct OverhangLimitJob {
    cases: Vec<OverhangCase>,
}

/// Which answer limits the overhang.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Limiting {
    /// The linear route allows a shorter overhang than the simulation.
    Linear,
    Simulation,
    /// Both give the same longest overhang.
    Both,
}

#[derive(Debug, Clone)]
pub struct OverhangLimitOutput {
    pub cases: Vec<(OverhangCase, CuttingOutput)>,
    /// The longest overhang up to which every listed overhang is stable, by the linear route and by simulation
    /// (m); `None` when the shortest already chatters.
    pub longest_stable_linear_m: Option<f64>,
    pub longest_stable_simulated_m: Option<f64>,
    pub limiting: Limiting,
}

impl OverhangLimitJob {
    /// The cases in increasing overhang (checked to be so).
    pub fn new(cases: Vec<OverhangCase>) -> Result<Self, JobError> {
        if cases.is_empty() || cases.len() > MAX_OVERHANGS {
            return Err(JobError::Invalid {
                field: "length_to_diameter".into(),
                reason: format!("give 1…{MAX_OVERHANGS} overhangs, got {}", cases.len()),
            });
        }
        if cases.windows(2).any(|w| w[1].overhang_m <= w[0].overhang_m) {
            return Err(JobError::Invalid {
                field: "length_to_diameter".into(),
                reason: "overhangs must be strictly increasing".into(),
            });
        }
        Ok(OverhangLimitJob { cases })
    }

    pub fn cases(&self) -> &[OverhangCase] {
        &self.cases
    }

    /// Whether any case runs a damper sweep (the costly part).
    pub fn sweeps(&self) -> usize {
        self.cases
            .iter()
            .filter(|c| {
                matches!(c.job.source(), ModeSource::Bar { damper_sweep: Some(_), mode1_damping_override: None, .. })
            })
            .count()
    }
}

/// Linear verdict of one case: stable when the lobe limit at the speed is deeper than the cut (no limit in the
/// band: stable).
pub fn linear_stable(o: &CuttingOutput) -> bool {
    o.linear.is_none_or(|l| l.limit.depth_m > o.cut.depth_of_cut_m)
}

fn longest(cases: &[(OverhangCase, CuttingOutput)], stable: impl Fn(&CuttingOutput) -> bool) -> Option<f64> {
    let mut best = None;
    for (c, o) in cases {
        if !stable(o) {
            break;
        }
        best = Some(c.overhang_m);
    }
    best
}

pub fn run(
    job: &OverhangLimitJob,
    progress: &dyn Progress,
    cancel: &dyn Cancel,
) -> Result<OverhangLimitOutput, JobError> {
    let n = job.cases.len() as f64;
    let mut cases = Vec::with_capacity(job.cases.len());
    for (i, c) in job.cases.iter().enumerate() {
        if cancel.is_cancelled() {
            return Err(JobError::Cancelled);
        }
        let sub = SubProgress { parent: progress, start: i as f64 / n, width: 1.0 / n };
        let out = run_cut(&c.job, &sub, cancel).map_err(|e| at_case(e, i))?;
        cases.push((c.clone(), out));
    }
    let longest_stable_linear_m = longest(&cases, linear_stable);
    let longest_stable_simulated_m = longest(&cases, |o| o.run.verdict == Verdict::Stable);
    let limiting = match (longest_stable_linear_m, longest_stable_simulated_m) {
        (a, b) if a == b => Limiting::Both,
        (None, _) => Limiting::Linear,
        (_, None) => Limiting::Simulation,
        (Some(a), Some(b)) => {
            if a < b {
                Limiting::Linear
            } else {
                Limiting::Simulation
            }
        }
    };
    Ok(OverhangLimitOutput { cases, longest_stable_linear_m, longest_stable_simulated_m, limiting })
}

/// An input error found while solving case `i` (e.g. a bar that the modal model refuses) names that case.
fn at_case(e: JobError, i: usize) -> JobError {
    match e {
        JobError::Invalid { field, reason } => JobError::Invalid { field, reason: format!("overhang {i}: {reason}") },
        other => other,
    }
}
