//! Bounded nonlinear least squares on the normalised residuals: Levenberg–Marquardt (the `levenberg-marquardt`
//! crate, MINPACK's algorithm) in an unbounded variable u with θ = lo + (hi − lo)·(1 + sin u)/2 (MINUIT's bounded
//! transform; on a log axis for log-scaled parameters), a forward-difference Jacobian whose columns are computed in parallel
//! and collected in index order (identical for any thread count), a coarse multi-start scan, and parameter
//! uncertainties from the Jacobian at the optimum.
//!
//! Uncertainties: Cov_u = (JᵀJ)⁺ (SVD pseudo-inverse, residuals are already normalised by their σ), mapped to θ
//! by dθ/du, inflated by the Birge ratio max(1, χ²/dof) so a model that does not fit to noise does not claim
//! noise-level precision. A parameter whose fitted value sits within 0.1 % of the range from a bound is flagged
//! `at_bound` (its uncertainty is then one-sided and reported as such, never clamped).

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{DMatrix, DVector, Dyn, Owned};
use rayon::prelude::*;

use super::ReconcileError;
use super::forward::{Bound, Evaluator};
use super::matching::Matching;
use super::problem::Scale;

/// Where σ(u) may start: a start value is moved this close to a bound at most (a search start, not an input).
const START_MARGIN: f64 = 1e-6;
/// Forward-difference step in u.
const FD_STEP: f64 = 1e-6;

/// Position t ∈ [0, 1] in the range from the unbounded variable (MINUIT's transform: t = (1 + sin u)/2). Unlike a
/// logistic map it keeps a usable gradient: a step past a bound comes back inside, so a parameter pushed to a bound
/// early in a fit is not trapped there.
fn position(u: f64) -> f64 {
    0.5 * (1.0 + u.sin())
}

/// θ of one parameter from its unbounded variable.
pub fn from_u(b: &Bound, u: f64) -> f64 {
    let t = position(u);
    match b.scale {
        Scale::Linear => b.min + (b.max - b.min) * t,
        Scale::Log => (b.min.ln() + (b.max.ln() - b.min.ln()) * t).exp(),
    }
}

/// dθ/du.
fn dtheta_du(b: &Bound, u: f64) -> f64 {
    let dt = 0.5 * u.cos();
    match b.scale {
        Scale::Linear => (b.max - b.min) * dt,
        Scale::Log => from_u(b, u) * (b.max.ln() - b.min.ln()) * dt,
    }
}

/// Unbounded variable of a value (moved inside by [`START_MARGIN`] of the range if it sits on a bound).
pub fn to_u(b: &Bound, x: f64) -> f64 {
    let t = match b.scale {
        Scale::Linear => (x - b.min) / (b.max - b.min),
        Scale::Log => (x.ln() - b.min.ln()) / (b.max.ln() - b.min.ln()),
    };
    let t = t.clamp(START_MARGIN, 1.0 - START_MARGIN);
    // One period up (the transform is 2π-periodic): MINPACK's trust region starts at `factor·‖u‖`, so a start at
    // u = 0 — the middle of the range, e.g. 1e11 in [1e9, 1e13] on a log axis — would never move.
    (2.0 * t - 1.0).asin() + 2.0 * std::f64::consts::PI
}

/// The outcome of one fit.
#[derive(Debug, Clone, PartialEq)]
pub struct FitResult {
    pub theta: Vec<f64>,
    /// Standard uncertainty of each parameter (`None` if not identified by the data).
    pub std: Vec<Option<f64>>,
    pub at_bound: Vec<bool>,
    /// χ² over the fitted features.
    pub chi2: f64,
    pub matching: Matching,
    pub evaluations: usize,
    pub termination: String,
    /// Unbounded variables at the optimum.
    pub u: Vec<f64>,
    /// Jacobian of the fitted residuals with respect to u at the optimum (rows in the order of the features fitted).
    pub jacobian: Option<DMatrix<f64>>,
}

struct Problem<'e, 'a> {
    eval: &'e Evaluator<'a>,
    which: &'e [usize],
    matching: &'e Matching,
    bounds: Vec<Bound>,
    u: DVector<f64>,
    r: Option<DVector<f64>>,
    error: Option<ReconcileError>,
    evaluations: usize,
}

impl Problem<'_, '_> {
    fn theta(&self, u: &DVector<f64>) -> Vec<f64> {
        self.bounds.iter().zip(u.iter()).map(|(b, &u)| from_u(b, u)).collect()
    }

    fn eval_at(&self, u: &DVector<f64>) -> Result<DVector<f64>, ReconcileError> {
        let r = self.eval.residuals(&self.theta(u), self.matching, self.which)?;
        Ok(DVector::from_vec(r))
    }

    fn jacobian_at(&self, u: &DVector<f64>, r0: &DVector<f64>) -> Result<DMatrix<f64>, ReconcileError> {
        let n = u.len();
        let cols: Vec<Result<DVector<f64>, ReconcileError>> = (0..n)
            .into_par_iter()
            .map(|j| {
                let mut up = u.clone();
                let h = FD_STEP * (1.0 + u[j].abs());
                up[j] += h;
                Ok((self.eval_at(&up)? - r0) / h)
            })
            .collect();
        let mut jac = DMatrix::zeros(r0.len(), n);
        for (j, c) in cols.into_iter().enumerate() {
            jac.set_column(j, &c?);
        }
        Ok(jac)
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_, '_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.u = x.clone();
        self.evaluations += 1;
        match self.eval_at(x) {
            Ok(r) => self.r = Some(r),
            Err(e) => {
                self.r = None;
                self.error.get_or_insert(e);
            }
        }
    }

    fn params(&self) -> DVector<f64> {
        self.u.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.r.clone()
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let r0 = self.r.as_ref()?;
        self.jacobian_at(&self.u, r0).ok()
    }
}

/// χ² of the features `which` at `theta` with the matching found there.
pub fn scan_cost(eval: &Evaluator, theta: &[f64], which: &[usize]) -> Result<(f64, Matching), ReconcileError> {
    let m = eval.matching(theta)?;
    let r = eval.residuals(theta, &m, which)?;
    Ok((r.iter().map(|x| x * x).sum(), m))
}

/// One Levenberg–Marquardt run from `start` with a fixed matching.
pub fn fit_once(
    eval: &Evaluator,
    which: &[usize],
    matching: &Matching,
    start: &[f64],
    patience: usize,
) -> Result<FitResult, ReconcileError> {
    let bounds = eval.layout.bounds();
    let u0 = DVector::from_iterator(bounds.len(), bounds.iter().zip(start).map(|(b, &x)| to_u(b, x)));
    let mut p = Problem { eval, which, matching, bounds, u: u0.clone(), r: None, error: None, evaluations: 0 };
    let termination;
    if u0.is_empty() {
        p.set_params(&u0);
        termination = "no parameters".to_string();
    } else {
        p.set_params(&u0);
        if let Some(e) = p.error.take() {
            return Err(e);
        }
        let lm = LevenbergMarquardt::new().with_ftol(1e-5).with_xtol(1e-10).with_gtol(1e-10).with_patience(patience);
        let (solved, report) = lm.minimize(p);
        p = solved;
        termination = format!("{:?}", report.termination);
        // the crate leaves the best point set; recompute to be sure it is the one we report
        let u = p.u.clone();
        p.set_params(&u);
    }
    if let Some(e) = p.error.take() {
        return Err(e);
    }
    let r = p.r.clone().ok_or_else(|| ReconcileError::Numerical("fit ended without residuals".into()))?;
    let chi2 = r.iter().map(|x| x * x).sum::<f64>();
    let theta = p.theta(&p.u);
    let n = p.u.len();
    let mut std = vec![None; n];
    let mut at_bound = vec![false; n];
    let mut jacobian = None;
    if n > 0 {
        let jac = p.jacobian_at(&p.u, &r)?;
        let dof = (r.len() as f64 - n as f64).max(1.0);
        let birge = (chi2 / dof).max(1.0);
        let jtj = jac.transpose() * &jac;
        let svd = jtj.svd(true, true);
        let smax = svd.singular_values.iter().copied().fold(0.0, f64::max);
        if let Some(cov) = svd.pseudo_inverse(smax * 1e-14).ok().filter(|_| smax > 0.0) {
            for j in 0..n {
                let d = dtheta_du(&p.bounds[j], p.u[j]);
                let s = (cov[(j, j)] * birge).sqrt() * d.abs();
                std[j] = (s.is_finite() && cov[(j, j)] < 1e12).then_some(s);
            }
        }
        for (j, flag) in at_bound.iter_mut().enumerate() {
            let t = position(p.u[j]);
            *flag = !(1e-3..=1.0 - 1e-3).contains(&t);
        }
        jacobian = Some(jac);
    }
    Ok(FitResult {
        theta,
        std,
        at_bound,
        chi2,
        matching: matching.clone(),
        evaluations: p.evaluations,
        termination,
        u: p.u.iter().copied().collect(),
        jacobian,
    })
}

/// Multi-start fit: χ² is scanned over `starts` (in parallel, index order), the best `keep` starts are refined by
/// LM, the matching is redone at the optimum and the fit repeated (at most 3 rounds) until it is stable. With
/// `null_first`, `starts[0]` is the candidate's null point (the baseline): it is always refined, and so is the best
/// of the other starts — at the null a candidate's effect is flat (and the baseline's parameters have absorbed
/// what they could of it), so it must be approached from inside as well.
pub fn fit_multistart(
    eval: &Evaluator,
    which: &[usize],
    starts: &[Vec<f64>],
    keep: usize,
    null_first: bool,
    patience: usize,
) -> Result<FitResult, ReconcileError> {
    let scanned: Vec<Result<(f64, Matching), ReconcileError>> =
        starts.par_iter().map(|s| scan_cost(eval, s, which)).collect();
    let mut ranked: Vec<(usize, f64, Matching)> = Vec::new();
    let mut first_err = None;
    for (i, s) in scanned.into_iter().enumerate() {
        match s {
            Ok((c, m)) if c.is_finite() => ranked.push((i, c, m)),
            Ok(_) => {}
            Err(ReconcileError::Cancelled) => return Err(ReconcileError::Cancelled),
            Err(e) => {
                first_err.get_or_insert(e);
            }
        }
    }
    if ranked.is_empty() {
        return Err(first_err.unwrap_or_else(|| ReconcileError::Numerical("no start could be evaluated".into())));
    }
    ranked.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    let chosen: Vec<(usize, f64, Matching)> = if null_first && starts.len() > 1 {
        let mut v: Vec<(usize, f64, Matching)> = ranked.iter().filter(|r| r.0 == 0).cloned().collect();
        v.extend(ranked.iter().filter(|r| r.0 != 0).take(keep.max(1)).cloned());
        v
    } else {
        ranked.into_iter().take(keep.max(1)).collect()
    };
    let mut best: Option<FitResult> = None;
    for (i, _, m0) in chosen {
        let mut matching = m0;
        let mut start = starts[i].clone();
        let mut result = None;
        for _round in 0..3 {
            let r = match fit_once(eval, which, &matching, &start, patience) {
                Ok(r) => r,
                Err(ReconcileError::Cancelled) => return Err(ReconcileError::Cancelled),
                Err(e) => {
                    first_err.get_or_insert(e);
                    break;
                }
            };
            let rematched = eval.matching(&r.theta)?;
            let stable = rematched == matching;
            start = r.theta.clone();
            result = Some(r);
            if stable {
                break;
            }
            matching = rematched;
        }
        if let Some(r) = result
            && best.as_ref().is_none_or(|b| r.chi2 < b.chi2)
        {
            best = Some(r);
        }
    }
    best.ok_or_else(|| first_err.unwrap_or_else(|| ReconcileError::Numerical("every fit failed".into())))
}

/// Cartesian product of per-parameter start lists, capped at `cap` points (first values vary slowest).
pub fn start_grid(base: &[f64], lists: &[Vec<f64>], cap: usize) -> Vec<Vec<f64>> {
    let mut grid: Vec<Vec<f64>> = vec![Vec::new()];
    for l in lists {
        let mut next = Vec::new();
        for g in &grid {
            for v in l {
                let mut x = g.clone();
                x.push(*v);
                next.push(x);
            }
        }
        grid = next;
    }
    if grid.len() > cap {
        // keep an even spread of the product
        let step = grid.len() as f64 / cap as f64;
        grid = (0..cap).map(|i| grid[(i as f64 * step) as usize].clone()).collect();
    }
    grid.into_iter()
        .map(|tail| {
            let mut s = base.to_vec();
            s.extend(tail);
            s
        })
        .collect()
}
