//! Adaptive location of the impact-damper bar's resonance peak (issue 14 item 2, issue 15 item 4): the fewest
//! simulations that fix the maximum of the ensemble-mean gain and its standard error, instead of a dense grid of
//! frequency points × a fixed ensemble.
//!
//! Rounds, each one batch of independent runs (both cores busy):
//! 1. a coarse grid of `coarse_points` ratios over the range, `min_members` members each;
//! 2. while a neighbour of the current maximum of the ensemble-mean gain lies farther than `resolution_ratio`, the
//!    midpoints between the maximum and its neighbours (spacing halves around the peak);
//! 3. while the relative standard error of the mean gain at the maximum exceeds `relative_standard_error` and fewer
//!    than `max_members` ran there, members are added to the maximum and its two neighbours (to the count the
//!    error predicts, n·(SE/target)²) — then back to 2, since the maximum may move.
//!
//! The peak is the maximum of the ensemble mean, not the vertex of an SDOF fit over the whole peak (an impact
//! damper's peak is not an SDOF's: the wide fit understates a sharp one, issue 15): the larger of the grid maximum
//! and the vertex of the SDOF fit ([`find_peak`]) through the maximum and its two neighbours — the three-point
//! parabola of 1/|G|² in Ω², which only corrects the grid's discretisation and never lowers the estimate. Its uncertainty is the standard error of the mean
//! at the maximum; [`SearchPeak::zeta_eq_safe`] is ζ_eq from the one-sided 95 % upper bound of the gain — the value
//! a stability limit may rest on.
//!
//! Deterministic: every decision depends only on the results of earlier rounds, and member m at a ratio always
//! starts from the same seeded initial state, so the answer does not depend on the thread count.

use rayon::prelude::*;

use super::JobError;
use crate::physics::response::{Stats, find_peak, zeta_from_gain};

/// One-sided 95 % quantile of the normal distribution (the safe-side bound of the peak gain).
pub const SAFE_SIDE_Z: f64 = 1.644_853_626_951_472_2;

/// How the peak is searched.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeakSearchPlan {
    pub from_ratio: f64,
    pub to_ratio: f64,
    /// Coarse grid points over [from, to] (≥ 3).
    pub coarse_points: usize,
    /// Stop halving the spacing around the maximum at this Ω/ω1 spacing.
    pub resolution_ratio: f64,
    /// Members at every point (≥ 2: a standard error needs two).
    pub min_members: usize,
    /// Most members at a point (the job's `ensemble`).
    pub max_members: usize,
    /// Target relative standard error of the mean gain at the maximum.
    pub relative_standard_error: f64,
}

impl PeakSearchPlan {
    /// Check the plan; errors name the job document's fields (`peak_search.…`).
    pub fn check(&self) -> Result<(), JobError> {
        let bad = |f: &str, r: String| Err(JobError::Invalid { field: format!("peak_search.{f}"), reason: r });
        if !(self.from_ratio.is_finite() && self.from_ratio > 0.05) {
            return bad("from", format!("must be > 0.05, got {}", self.from_ratio));
        }
        if !(self.to_ratio.is_finite() && self.to_ratio > self.from_ratio && self.to_ratio < 20.0) {
            return bad("to", format!("must be in (from, 20), got {}", self.to_ratio));
        }
        if !(3..=200).contains(&self.coarse_points) {
            return bad("coarse_points", format!("must be 3…200, got {}", self.coarse_points));
        }
        let coarse = (self.to_ratio - self.from_ratio) / (self.coarse_points - 1) as f64;
        if !(self.resolution_ratio.is_finite() && self.resolution_ratio >= 1e-5 && self.resolution_ratio <= coarse) {
            return bad(
                "resolution",
                format!("must be in [1e-5, the coarse spacing {coarse:.6}], got {}", self.resolution_ratio),
            );
        }
        if !(2..=1000).contains(&self.min_members) {
            return bad("min_members", format!("must be 2…1000, got {}", self.min_members));
        }
        if self.max_members < self.min_members {
            return Err(JobError::Invalid {
                field: "ensemble".into(),
                reason: format!(
                    "a peak search's ensemble is its most members per point and must be >= min_members {}, got {}",
                    self.min_members, self.max_members
                ),
            });
        }
        if !(self.relative_standard_error.is_finite()
            && self.relative_standard_error > 0.0
            && self.relative_standard_error < 1.0)
        {
            return bad("relative_standard_error", format!("must be in (0, 1), got {}", self.relative_standard_error));
        }
        Ok(())
    }

    /// Runs a search typically needs (coarse grid, two new points per halving of the spacing, members at three
    /// points):
    /// for cost estimates and progress, not a bound.
    pub fn typical_runs(&self) -> usize {
        let coarse = (self.to_ratio - self.from_ratio) / (self.coarse_points - 1) as f64;
        let halvings = (coarse / self.resolution_ratio).log2().ceil().max(0.0) as usize;
        self.coarse_points * self.min_members
            + 2 * halvings * self.min_members
            + 3 * (self.max_members - self.min_members)
    }
}

/// The located peak.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchPeak {
    /// max(grid maximum, three-point vertex) of the ensemble-mean |G|.
    pub gain: f64,
    pub frequency_ratio: f64,
    /// The largest ensemble-mean gain of an evaluated point, and where.
    pub grid_gain: f64,
    pub grid_frequency_ratio: f64,
    /// Standard error of the mean gain at the maximum (`None` with one member).
    pub gain_standard_error: Option<f64>,
    pub members_at_peak: usize,
    /// Ω/ω1 distance from the maximum to its farther evaluated neighbour.
    pub local_spacing_ratio: f64,
    /// From Eq. (52) at `gain`.
    pub zeta_eq: f64,
    /// ζ_eq's standard error, propagated from the gain's.
    pub zeta_eq_std: Option<f64>,
    /// ζ_eq at the one-sided 95 % upper bound of the gain (gain + 1.645 SE): the safe side for stability.
    pub zeta_eq_safe: f64,
    /// The standard-error target was met (or else `max_members` ran out).
    pub target_met: bool,
    /// The maximum is the first or last point of the range: the peak may lie outside it.
    pub at_range_edge: bool,
    pub runs: usize,
    pub rounds: usize,
}

/// The evaluated points (ascending ratio), each with its runs in member order, and the peak.
pub struct SearchOutcome<T> {
    pub points: Vec<(f64, Vec<T>)>,
    pub peak: SearchPeak,
}

/// Run the search. `run_batch` evaluates (ratio, member) requests — any order, in parallel if it likes — and returns
/// one result per request in request order; `gain` reads |G| from a result; `progress` gets runs done and the
/// typical total.
pub fn search<T>(
    plan: &PeakSearchPlan,
    mut run_batch: impl FnMut(&[(f64, usize)]) -> Result<Vec<T>, JobError>,
    gain: impl Fn(&T) -> f64,
    mut progress: impl FnMut(usize, usize),
) -> Result<SearchOutcome<T>, JobError> {
    plan.check()?;
    let typical = plan.typical_runs();
    let mut points: Vec<(f64, Vec<T>)> = Vec::new();
    let mut runs = 0usize;
    let mut rounds = 0usize;
    let coarse: Vec<(f64, usize)> = (0..plan.coarse_points)
        .flat_map(|i| {
            let r = plan.from_ratio + (plan.to_ratio - plan.from_ratio) * i as f64 / (plan.coarse_points - 1) as f64;
            (0..plan.min_members).map(move |m| (r, m))
        })
        .collect();
    let mut requests = coarse;
    // each round either halves a spacing (bounded by the resolution) or adds members (bounded by max_members), and
    // a halving never undoes members, so the loop ends; the cap only guards against a bug
    let mut target_met = false;
    loop {
        if !requests.is_empty() {
            let results = run_batch(&requests)?;
            if results.len() != requests.len() {
                return Err(JobError::Internal(format!(
                    "peak search: {} results for {} runs",
                    results.len(),
                    requests.len()
                )));
            }
            for (&(r, m), res) in requests.iter().zip(results) {
                let at = match points.iter().position(|p| p.0 == r) {
                    Some(i) => i,
                    None => {
                        let i = points.partition_point(|p| p.0 < r);
                        points.insert(i, (r, Vec::new()));
                        i
                    }
                };
                if points[at].1.len() != m {
                    return Err(JobError::Internal(format!("peak search: member {m} at {r} out of order")));
                }
                points[at].1.push(res);
            }
            runs += requests.len();
            rounds += 1;
            progress(runs, typical.max(runs + 1));
        }
        if rounds > 10_000 {
            return Err(JobError::Internal("peak search did not settle in 10000 rounds".into()));
        }
        let (means, imax) = mean_gains(&points, &gain);
        let r0 = points[imax].0;
        requests = Vec::new();
        for nb in neighbours(imax, points.len()) {
            let gap = (points[nb].0 - r0).abs();
            if gap > plan.resolution_ratio * (1.0 + 1e-9) {
                let mid = 0.5 * (points[nb].0 + r0);
                requests.extend((0..plan.min_members).map(|m| (mid, m)));
            }
        }
        if !requests.is_empty() {
            continue;
        }
        let s = &means[imax];
        let se_rel = if s.n >= 2 && s.mean > 0.0 { s.std / (s.n as f64).sqrt() / s.mean } else { f64::INFINITY };
        if se_rel <= plan.relative_standard_error {
            target_met = true;
            break;
        }
        if s.n >= plan.max_members {
            break;
        }
        let predicted = (s.n as f64 * (se_rel / plan.relative_standard_error).powi(2)).ceil();
        let need = if predicted.is_finite() { (predicted as usize).clamp(s.n + 1, plan.max_members) } else { s.n + 1 };
        let last = (imax + 1).min(points.len() - 1);
        for (r, done) in points[imax.saturating_sub(1)..=last].iter() {
            requests.extend((done.len()..need).map(|m| (*r, m)));
        }
    }
    let peak = locate(&points, &gain, target_met, runs, rounds);
    progress(runs, runs);
    Ok(SearchOutcome { points, peak })
}

fn locate<T>(
    points: &[(f64, Vec<T>)],
    gain: &impl Fn(&T) -> f64,
    target_met: bool,
    runs: usize,
    rounds: usize,
) -> SearchPeak {
    let (means, imax) = mean_gains(points, gain);
    let (r0, g0) = (points[imax].0, means[imax].mean);
    let (mut gain_peak, mut ratio_peak) = (g0, r0);
    if imax > 0 && imax + 1 < points.len() {
        // the SDOF fit (1/|G|² quadratic in Ω²) through the maximum and its two neighbours: exact interpolation
        let three = imax - 1..=imax + 1;
        let fit = find_peak(
            &points[three.clone()].iter().map(|p| p.0).collect::<Vec<_>>(),
            &means[three].iter().map(|m| m.mean).collect::<Vec<_>>(),
        );
        if fit.fitted && fit.gain > g0 {
            gain_peak = fit.gain;
            ratio_peak = fit.frequency_ratio;
        }
    }
    let n = means[imax].n;
    let se = (n >= 2).then(|| means[imax].std / (n as f64).sqrt());
    let spacing = neighbours(imax, points.len()).map(|i| (points[i].0 - r0).abs()).fold(0.0, f64::max);
    let zeta_eq = zeta_from_gain(gain_peak);
    SearchPeak {
        gain: gain_peak,
        frequency_ratio: ratio_peak,
        grid_gain: g0,
        grid_frequency_ratio: r0,
        gain_standard_error: se,
        members_at_peak: n,
        local_spacing_ratio: spacing,
        zeta_eq,
        zeta_eq_std: se.map(|e| 0.5 * (zeta_from_gain((gain_peak - e).max(1.0)) - zeta_from_gain(gain_peak + e))),
        zeta_eq_safe: zeta_from_gain(gain_peak + SAFE_SIDE_Z * se.unwrap_or(0.0)),
        target_met,
        at_range_edge: imax == 0 || imax + 1 == points.len(),
        runs,
        rounds,
    }
}

/// The ensemble statistics of the gain at every point, and the index of the largest mean.
fn mean_gains<T>(points: &[(f64, Vec<T>)], gain: &impl Fn(&T) -> f64) -> (Vec<Stats>, usize) {
    let means: Vec<Stats> = points.iter().map(|p| Stats::of(&p.1.iter().map(gain).collect::<Vec<_>>())).collect();
    let imax = (0..points.len()).max_by(|&a, &b| means[a].mean.total_cmp(&means[b].mean)).unwrap_or(0);
    (means, imax)
}

/// The indices next to `i` among `len` points.
fn neighbours(i: usize, len: usize) -> impl Iterator<Item = usize> {
    [i.checked_sub(1), (i + 1 < len).then_some(i + 1)].into_iter().flatten()
}

/// A batch runner on the rayon pool: every request of a round in parallel, results in request order.
pub fn parallel_batch<T: Send>(
    run: impl Fn(f64, usize) -> Result<T, JobError> + Sync,
) -> impl FnMut(&[(f64, usize)]) -> Result<Vec<T>, JobError> {
    move |reqs: &[(f64, usize)]| reqs.par_iter().map(|&(r, m)| run(r, m)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn sdof(r: f64, zeta: f64) -> f64 {
        1.0 / ((1.0 - r * r).powi(2) + (2.0 * zeta * r).powi(2)).sqrt()
    }

    fn plan() -> PeakSearchPlan {
        PeakSearchPlan {
            from_ratio: 0.85,
            to_ratio: 1.1,
            coarse_points: 6,
            resolution_ratio: 0.0125,
            min_members: 2,
            max_members: 8,
            relative_standard_error: 0.02,
        }
    }

    /// Noise-free SDOF: the three-point vertex in (Ω², 1/|G|²) is exact, so the peak is Eq. (52)'s whatever the grid.
    #[test]
    fn finds_an_sdof_peak_exactly_from_a_few_points() {
        for zeta in [0.01, 0.03, 0.06] {
            let out = search(&plan(), |reqs| Ok(reqs.iter().map(|&(r, _)| sdof(r, zeta)).collect()), |g| *g, |_, _| {})
                .unwrap();
            let exact = 1.0 / (2.0 * zeta * (1.0f64 - zeta * zeta).sqrt());
            assert!((out.peak.gain / exact - 1.0).abs() < 1e-9, "ζ {zeta}: {} vs {exact}", out.peak.gain);
            assert!((out.peak.zeta_eq / zeta - 1.0).abs() < 1e-9);
            assert!(out.peak.local_spacing_ratio <= 0.0125 + 1e-12);
            assert!(out.peak.target_met && !out.peak.at_range_edge);
            // no noise: the two members agree, so no members beyond the minimum ran
            assert_eq!(out.peak.members_at_peak, 2);
            assert!(out.peak.runs <= 6 * 2 + 3 * 2 * 2, "{} runs", out.peak.runs);
            assert_eq!(out.peak.zeta_eq_safe, out.peak.zeta_eq);
        }
    }

    /// A sharp peak on a broad one (a known curve: a light resonance at Ω/ω1 0.95 riding on a heavily damped one, as
    /// the L/D 9 ensemble mean looks): the SDOF fit over the half-power points of a 26-point grid — what a grid sweep
    /// reports as its `peak` — averages the two and misses the maximum, the located peak does not.
    #[test]
    fn a_sharp_peak_is_located_where_the_sdof_fit_misses_it() {
        let curve = |r: f64| 0.6 * sdof(r, 0.06) + 0.35 * sdof(r / 0.95, 0.012);
        let truth = (0..=250_000).map(|i| curve(0.85 + 0.25 * i as f64 / 250_000.0)).fold(0.0, f64::max);
        let out = search(&plan(), |reqs| Ok(reqs.iter().map(|&(r, _)| curve(r)).collect()), |g| *g, |_, _| {}).unwrap();
        let grid: Vec<f64> = (0..26).map(|i| 0.85 + 0.01 * i as f64).collect();
        let fit = find_peak(&grid, &grid.iter().map(|&r| curve(r)).collect::<Vec<_>>());
        let (located, fitted) = (out.peak.gain / truth - 1.0, fit.gain / truth - 1.0);
        eprintln!(
            "true max {truth:.3}; located {:.3} ({:+.1} %); SDOF fit {:.3} ({:+.1} %)",
            out.peak.gain,
            100.0 * located,
            fit.gain,
            100.0 * fitted
        );
        // measured: located +0.1 %, SDOF fit −9.1 % (true maximum 18.58)
        assert!(located.abs() < 0.01, "located peak {} vs {truth}", out.peak.gain);
        assert!(fitted < -0.05, "the SDOF fit was expected to miss: {} vs {truth}", fit.gain);
        assert!(out.peak.zeta_eq < fit.zeta_eq, "ζ from the located peak must be the smaller (safe) one");
    }

    /// Members scatter (seeded noise of 5 % per run): members are added until the standard error meets the target,
    /// the estimate lies within a few standard errors of the truth, and the safe-side ζ is below the estimate.
    #[test]
    fn adds_members_until_the_standard_error_meets_the_target() {
        let zeta = 0.03;
        let noise = |r: f64, m: usize| {
            let mut rng = ChaCha8Rng::seed_from_u64((r * 1e9) as u64 ^ (m as u64).wrapping_mul(0x9E37_79B9));
            1.0 + 0.05 * (rng.random::<f64>() * 2.0 - 1.0) * 3f64.sqrt()
        };
        let mut p = plan();
        p.max_members = 64;
        let out =
            search(&p, |reqs| Ok(reqs.iter().map(|&(r, m)| sdof(r, zeta) * noise(r, m)).collect()), |g| *g, |_, _| {})
                .unwrap();
        let pk = out.peak;
        let se = pk.gain_standard_error.unwrap();
        assert!(pk.target_met, "{pk:?}");
        assert!(se / pk.grid_gain <= 0.02);
        assert!(pk.members_at_peak > 2, "noise this large needs more than two members: {pk:?}");
        let exact = 1.0 / (2.0 * zeta * (1.0f64 - zeta * zeta).sqrt());
        assert!((pk.gain - exact).abs() < 4.0 * se + 0.03 * exact, "{} vs {exact} (se {se})", pk.gain);
        assert!(pk.zeta_eq_safe < pk.zeta_eq);
        // the points come out sorted and each holds its members in order
        assert!(out.points.windows(2).all(|w| w[0].0 < w[1].0));
    }

    /// The same answer whatever order a batch is run in (the real runner is parallel).
    #[test]
    fn the_outcome_does_not_depend_on_the_batch_order() {
        let f = |r: f64, m: usize| sdof(r, 0.02) * (1.0 + 0.03 * ((r * 1e4) as usize + 7 * m).rem_euclid(5) as f64);
        let a = search(&plan(), |reqs| Ok(reqs.iter().map(|&(r, m)| f(r, m)).collect()), |g| *g, |_, _| {}).unwrap();
        let b = search(
            &plan(),
            |reqs| {
                let mut idx: Vec<usize> = (0..reqs.len()).collect();
                idx.reverse();
                let mut out = vec![0.0; reqs.len()];
                for i in idx {
                    out[i] = f(reqs[i].0, reqs[i].1);
                }
                Ok(out)
            },
            |g| *g,
            |_, _| {},
        )
        .unwrap();
        assert_eq!(a.peak, b.peak);
    }

    #[test]
    fn a_maximum_at_the_range_end_is_flagged() {
        let out = search(&plan(), |reqs| Ok(reqs.iter().map(|&(r, _)| r).collect()), |g| *g, |_, _| {}).unwrap();
        assert!(out.peak.at_range_edge);
        assert_eq!(out.peak.grid_frequency_ratio, 1.1);
    }

    #[test]
    fn plans_are_checked_with_field_names() {
        let mut p = plan();
        p.resolution_ratio = 0.2;
        let e = p.check().unwrap_err().to_string();
        assert!(e.starts_with("peak_search.resolution"), "{e}");
        let mut p = plan();
        p.max_members = 1;
        assert!(p.check().unwrap_err().to_string().starts_with("ensemble"));
        let mut p = plan();
        p.relative_standard_error = f64::NAN;
        assert!(p.check().is_err());
    }
}
