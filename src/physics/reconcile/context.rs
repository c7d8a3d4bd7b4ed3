//! What every fit of one reconciliation shares ([`Context`]: the problem, its measured features, the validation
//! groups) and what a fit yields ([`Fitted`]: the optimum, its residuals and held-out predictions). The driver
//! ([`super::run`]), the selection ([`super::select`]) and the checks that refit models ([`super::direction`],
//! [`super::discriminate`]) all build on this; it names none of them.
//!
//! Validation (held-out error): the features of each validation group (one **configuration** — all records of one
//! set-up, e.g. both hits at one overhang — for leave-one-out) are removed, the model is stepped (or refitted) on the
//! rest and predicts them; the held-out RMS is the RMS of those normalised prediction errors over all groups. A
//! configuration's own damping ratios are nuisance parameters: in its held-out prediction they are profiled on its
//! own damping features, so what is scored is the damping *pattern* inside it (between hits, over a decay), which is
//! all a model can predict. Each held-out error is studentised: divided by √(σ² + the prediction's own variance),
//! the latter J_i C J_iᵀ from the training features (see [`studentised`]).
//!
//! Parallel work (folds, Jacobian columns) is collected in index order, so results are identical for any number of
//! threads.

use rayon::prelude::*;

use super::ReconcileError;
use super::features::{FeatureSet, RecordFeatures};
use super::fit::{FitResult, fit_multistart, fit_once};
use super::forward::{Evaluator, Layout};
use super::problem::{ReconcileProblem, Validation};
use crate::physics::Cancel;

/// A fitted model with its held-out predictions.
#[derive(Debug, Clone)]
pub struct Fitted {
    pub layout: Layout,
    pub fit: FitResult,
    /// Normalised residuals of every feature at the all-data optimum.
    pub residuals: Vec<f64>,
    /// Held-out normalised prediction errors (feature index, residual).
    pub heldout: Vec<(usize, f64)>,
    pub solves: usize,
    /// Damping ratios profiled out of the fit (one per configuration and model mode with damping features).
    pub profiled: usize,
}

/// Held-out (feature index, residual) pairs of one validation fold, and the modal solves it spent.
type FoldOutcome = (Vec<(usize, f64)>, usize);

/// What every fit of one reconciliation shares.
pub struct Context<'a> {
    pub problem: &'a ReconcileProblem,
    pub measured: &'a [RecordFeatures],
    pub set: &'a FeatureSet,
    pub groups: Vec<Vec<usize>>,
    pub cancel: &'a dyn Cancel,
}

impl Context<'_> {
    pub fn evaluator(&self, layout: Layout, active: Vec<bool>) -> Evaluator<'_> {
        Evaluator::new(
            &self.problem.records,
            self.measured,
            self.set,
            &self.problem.baseline,
            &self.problem.options,
            layout,
            active,
            self.cancel,
            self.problem.damping,
        )
    }

    fn all_active(&self) -> Vec<bool> {
        vec![true; self.problem.records.len()]
    }

    /// Fit `layout` on all features from `starts`, then run the validation folds.
    pub fn fit_model(&self, layout: Layout, starts: &[Vec<f64>], null_first: bool) -> Result<Fitted, ReconcileError> {
        self.fit_model_keep(layout, starts, null_first, 1)
    }

    /// [`Context::fit_model`] refining the `keep` best scanned starts by Levenberg–Marquardt.
    pub fn fit_model_keep(
        &self,
        layout: Layout,
        starts: &[Vec<f64>],
        null_first: bool,
        keep: usize,
    ) -> Result<Fitted, ReconcileError> {
        let all: Vec<usize> = (0..self.set.len()).collect();
        let patience = self.problem.options.max_lm_patience;
        let eval = self.evaluator(layout.clone(), self.all_active());
        let fit = fit_multistart(&eval, &all, starts, keep, null_first, patience)?;
        let residuals = eval.residuals(&fit.theta, &fit.matching, &all)?;
        let profiled = eval.profiled_parameters(&fit.matching, &all);
        let mut solves = eval.solves();
        let refit = self.problem.options.validation_refit;
        let folds: Vec<Result<FoldOutcome, ReconcileError>> = self
            .groups
            .par_iter()
            .map(|g| {
                if refit {
                    self.fold(&layout, &fit, g, patience)
                } else {
                    self.gauss_newton_fold(&layout, &fit, &residuals, g)
                }
            })
            .collect();
        let mut heldout = Vec::new();
        for f in folds {
            let (h, s) = f?;
            heldout.extend(h);
            solves += s;
        }
        Ok(Fitted { layout, fit, residuals, heldout, solves, profiled })
    }

    /// Which parameters the features outside `group` inform, and which features of `group` can be predicted at
    /// all. In the fit's unbounded variables u (scale ~1 across the bounds) a parameter is informed when the
    /// training features' curvature Σ J_ik² exceeds 1, i.e. they pin u_k to better than ±1. A held-out feature that
    /// moves by more than 0.1 σ per unit of an uninformed u_k — e.g. the damping of a mode only the held-out record
    /// shows — says nothing about the physics and is left out of the held-out error, for every model alike.
    fn informed(&self, full: &FitResult, group: &[usize]) -> (Vec<bool>, Vec<usize>) {
        let Some(j) = &full.jacobian else { return (Vec::new(), group.to_vec()) };
        let n = j.ncols();
        let mut col = vec![0.0f64; n];
        for i in (0..self.set.len()).filter(|i| !group.contains(i)) {
            for (k, c) in col.iter_mut().enumerate() {
                *c += j[(i, k)] * j[(i, k)];
            }
        }
        let informed: Vec<bool> = col.iter().map(|&c| c > 1.0).collect();
        let keep: Vec<usize> =
            group.iter().copied().filter(|&i| (0..n).all(|k| informed[k] || j[(i, k)].abs() <= 0.1)).collect();
        (informed, self.without_lone_damping(full, keep))
    }

    /// Under per-configuration damping, a held-out damping-level feature alone in its (configuration, model mode)
    /// group is fitted exactly by its own profiled ratio and says nothing: it is not scored.
    fn without_lone_damping(&self, full: &FitResult, keep: Vec<usize>) -> Vec<usize> {
        if !matches!(self.problem.damping, super::problem::DampingModel::PerConfiguration { .. }) {
            return keep;
        }
        let key = |i: usize| {
            let f = &self.set.features[i];
            (self.problem.records[f.record].configuration.clone(), full.matching[f.record][f.mode])
        };
        keep.iter()
            .copied()
            .filter(|&i| {
                !self.set.features[i].kind.is_damping_level()
                    || keep
                        .iter()
                        .filter(|&&o| o != i && self.set.features[o].kind.is_damping_level() && key(o) == key(i))
                        .count()
                        >= 1
            })
            .collect()
    }

    /// Held-out prediction of `group` after one Gauss–Newton step of the training features from the all-data
    /// optimum (ridge-regularised by a unit prior on the step in u), evaluated exactly at the stepped parameters.
    /// Uninformed parameters stay where they are (their features are not scored, see [`Context::informed`]).
    fn gauss_newton_fold(
        &self,
        layout: &Layout,
        full: &FitResult,
        residuals: &[f64],
        group: &[usize],
    ) -> Result<FoldOutcome, ReconcileError> {
        let n = layout.len();
        let bounds = layout.bounds();
        let (informed, keep) = self.informed(full, group);
        if keep.is_empty() {
            return Ok((Vec::new(), 0));
        }
        let mut u = full.u.clone();
        // the prediction's own variance per kept feature (in σ² of that feature), J_i A⁻¹ J_iᵀ over the informed
        // parameters: a held-out error is scored against measurement and prediction uncertainty together
        let mut spread = vec![0.0; keep.len()];
        if let Some(j) = &full.jacobian {
            let mut a = nalgebra::DMatrix::<f64>::zeros(n, n);
            let mut b = nalgebra::DVector::<f64>::zeros(n);
            for i in (0..self.set.len()).filter(|i| !group.contains(i)) {
                let row = j.row(i);
                a += row.transpose() * row;
                b += row.transpose() * residuals[i];
            }
            // ridge (a unit prior on the step in u) keeps weakly informed directions from jumping
            for k in 0..n {
                a[(k, k)] += 1.0;
            }
            let svd = a.svd(true, true);
            let smax = svd.singular_values.iter().copied().fold(0.0, f64::max);
            if smax > 0.0
                && let Ok(cov) = svd.clone().pseudo_inverse(smax * 1e-12)
            {
                for (s, &i) in spread.iter_mut().zip(&keep) {
                    let row: Vec<f64> = j.row(i).iter().copied().collect();
                    *s = prediction_variance(&row, &cov, &informed);
                }
            }
            if smax > 0.0
                && let Ok(mut delta) = svd.solve(&b, smax * 1e-12)
            {
                // a linearisation is only trusted a few units of u away (near a bound σ(u) is flat)
                let big = delta.iter().fold(0.0f64, |m, d| m.max(d.abs()));
                if big > 2.0 {
                    delta *= 2.0 / big;
                }
                for k in 0..n {
                    if informed[k] && delta[k].is_finite() {
                        u[k] -= delta[k];
                    }
                }
            }
        }
        let theta: Vec<f64> = bounds.iter().zip(&u).map(|(b, &x)| super::fit::from_u(b, x)).collect();
        let mut target = vec![false; self.problem.records.len()];
        for &i in &keep {
            target[self.set.features[i].record] = true;
        }
        let predict = self.evaluator(layout.clone(), target);
        let r = predict.residuals(&theta, &full.matching, &keep)?;
        let studentised = r.iter().zip(&spread).map(|(&r, &v)| studentised(r, v));
        Ok((keep.into_iter().zip(studentised).collect(), predict.solves()))
    }

    fn fold(
        &self,
        layout: &Layout,
        full: &FitResult,
        group: &[usize],
        patience: usize,
    ) -> Result<FoldOutcome, ReconcileError> {
        let train: Vec<usize> = (0..self.set.len()).filter(|i| !group.contains(i)).collect();
        if train.len() < layout.len() + 1 {
            return Ok((Vec::new(), 0));
        }
        let mut active = vec![false; self.problem.records.len()];
        for &i in &train {
            active[self.set.features[i].record] = true;
        }
        let eval = self.evaluator(layout.clone(), active);
        let fit = fit_once(&eval, &train, &full.matching, &full.theta, patience.min(15))?;
        let (_, keep) = self.informed(full, group);
        if keep.is_empty() {
            return Ok((Vec::new(), eval.solves()));
        }
        let mut target = vec![false; self.problem.records.len()];
        for &i in &keep {
            target[self.set.features[i].record] = true;
        }
        let predict = self.evaluator(layout.clone(), target);
        let r = predict.residuals(&fit.theta, &full.matching, &keep)?;
        Ok((keep.into_iter().zip(r).collect(), eval.solves() + predict.solves()))
    }
}

/// J_i C J_iᵀ over the informed parameters: the variance of a held-out prediction in units of its feature's σ², for
/// the feature's Jacobian row `row` (d residual / d u) and the training fit's covariance `cov` of u (ridge included).
fn prediction_variance(row: &[f64], cov: &nalgebra::DMatrix<f64>, informed: &[bool]) -> f64 {
    let mut v = 0.0;
    for (k, a) in row.iter().enumerate().filter(|(k, _)| informed[*k]) {
        for (l, b) in row.iter().enumerate().filter(|(l, _)| informed[*l]) {
            v += a * cov[(k, l)] * b;
        }
    }
    v.max(0.0)
}

/// A held-out prediction error `r` (in σ of the measurement) over the total standard deviation of measurement and
/// prediction, `v` the prediction's variance from [`prediction_variance`]: the studentised (predictive) residual.
/// A model whose training data leave a parameter loose predicts with that looseness; scoring its error against the
/// measurement's σ alone would call a wide prediction wrong by the width it openly has.
fn studentised(r: f64, v: f64) -> f64 {
    r / (1.0 + v.max(0.0)).sqrt()
}

/// The groups of features held out together, and the rule in words.
pub fn validation_groups(problem: &ReconcileProblem, set: &FeatureSet) -> (Vec<Vec<usize>>, String) {
    let by = |pred: &dyn Fn(usize) -> bool| -> Vec<usize> { (0..set.len()).filter(|&i| pred(i)).collect() };
    match &problem.validation {
        Validation::LeaveOneRecordOut => {
            let mut configs: Vec<&str> = Vec::new();
            for r in &problem.records {
                if !configs.contains(&r.configuration.as_str()) {
                    configs.push(&r.configuration);
                }
            }
            (
                configs
                    .iter()
                    .map(|c| by(&|i| problem.records[set.features[i].record].configuration == *c))
                    .filter(|g| !g.is_empty())
                    .collect(),
                format!(
                    "leave one configuration out: each of the {} configurations ({} records) is predicted by the model \
                     fitted on the others",
                    configs.len(),
                    problem.records.len()
                ),
            )
        }
        Validation::LeaveOneModeOut => {
            let max_mode = set.features.iter().map(|f| f.mode).max().unwrap_or(0);
            if max_mode == 0 {
                return (
                    Vec::new(),
                    "no validation possible: one mode per record and fewer than 3 records; candidates cannot be \
                     accepted"
                        .into(),
                );
            }
            (
                (0..=max_mode).map(|m| by(&|i| set.features[i].mode == m)).filter(|g| !g.is_empty()).collect(),
                format!(
                    "leave one mode out (fewer than 3 records): each of the {} measured mode numbers is predicted by \
                     the model refitted on the others",
                    max_mode + 1
                ),
            )
        }
        Validation::Holdout(names) => {
            let idx: Vec<usize> =
                problem.records.iter().enumerate().filter(|(_, r)| names.contains(&r.name)).map(|(i, _)| i).collect();
            (
                vec![by(&|i| idx.contains(&set.features[i].record))],
                format!("hold-out: records {} are predicted by the model fitted on the others", names.join(", ")),
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_held_out_error_counts_against_measurement_and_prediction_spread() {
        // one parameter u, residuals r_i = x_i·(u − u*) in σ: training curvature Σx² plus the unit ridge gives
        // var(u) = 1/(Σx² + 1), so a held-out feature of slope x_h predicts with variance x_h²/(Σx² + 1)
        let train = [2.0, -1.0, 0.5];
        let curvature: f64 = train.iter().map(|x| x * x).sum::<f64>() + 1.0;
        let cov = nalgebra::DMatrix::from_element(1, 1, 1.0 / curvature);
        let v = prediction_variance(&[3.0], &cov, &[true]);
        assert!((v - 9.0 / curvature).abs() < 1e-12, "{v}");
        // an uninformed parameter adds no spread (it is held fixed and its features are not scored)
        assert_eq!(prediction_variance(&[3.0], &cov, &[false]), 0.0);
        // a 4σ miss predicted with a spread of √15 σ of its own is a miss of one total standard deviation (√(1 + 15))
        assert!((studentised(4.0, 15.0) - 1.0).abs() < 1e-12);
        assert_eq!(studentised(-2.0, 0.0), -2.0);
        // a cross term: two informed parameters with correlated training errors
        let cov = nalgebra::DMatrix::from_row_slice(2, 2, &[0.5, -0.25, -0.25, 0.5]);
        let v = prediction_variance(&[1.0, 1.0], &cov, &[true, true]);
        assert!((v - 0.5).abs() < 1e-12, "{v}");
    }
}
