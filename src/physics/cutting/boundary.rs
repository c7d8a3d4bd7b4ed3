//! The simulated stability limit at one speed: bisection in depth of cut on the simulation's verdict.

use crate::physics::progress::{Cancel, NoProgress};

use super::{CuttingError, CuttingProblem, Verdict, simulate};

/// The simulated limit at one speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimulatedLimit {
    /// Geometric mean of the final bracket (m).
    pub depth_m: f64,
    /// Deepest cut found stable and shallowest found chattering (m).
    pub stable_depth_m: f64,
    pub chatter_depth_m: f64,
    /// Simulations run.
    pub runs: usize,
}

/// Bisects (geometrically) the depth of cut of `template` between `stable_depth_m` and `chatter_depth_m` until
/// they are within `rel_tol` of each other; the ends are simulated first and must give the verdicts their names
/// say.
pub fn simulated_limit(
    template: &CuttingProblem,
    stable_depth_m: f64,
    chatter_depth_m: f64,
    rel_tol: f64,
    cancel: &dyn Cancel,
) -> Result<SimulatedLimit, CuttingError> {
    if !(rel_tol.is_finite() && rel_tol > 0.0 && rel_tol < 1.0) {
        return Err(CuttingError::OutOfRange { field: "rel_tol", value: rel_tol, min: 0.0, max: 1.0 });
    }
    let verdict = |depth: f64| -> Result<Verdict, CuttingError> {
        let mut p = template.clone();
        p.depth_of_cut_m = depth;
        Ok(simulate(&p, &NoProgress, cancel)?.verdict)
    };
    let (mut lo, mut hi) = (stable_depth_m, chatter_depth_m);
    if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi > lo) {
        return Err(CuttingError::NoBracket {
            field: "depth_of_cut_m",
            reason: format!("a bracket needs 0 < stable depth < chatter depth, got {lo} and {hi} m"),
        });
    }
    if verdict(lo)? != Verdict::Stable {
        return Err(CuttingError::NoBracket { field: "depth_of_cut_m", reason: format!("{lo} m already chatters") });
    }
    if verdict(hi)? != Verdict::Chatter {
        return Err(CuttingError::NoBracket { field: "depth_of_cut_m", reason: format!("{hi} m is still stable") });
    }
    let mut runs = 2;
    while hi / lo - 1.0 > rel_tol {
        let mid = (lo * hi).sqrt();
        runs += 1;
        match verdict(mid)? {
            Verdict::Stable => lo = mid,
            Verdict::Chatter => hi = mid,
        }
    }
    Ok(SimulatedLimit { depth_m: (lo * hi).sqrt(), stable_depth_m: lo, chatter_depth_m: hi, runs })
}
