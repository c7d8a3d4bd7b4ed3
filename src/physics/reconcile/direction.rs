//! Does a candidate's physics push the model *toward* the measurements where the baseline misses, or away?
//!
//! A fit can only say how well a candidate does after every parameter (the baseline's included) has moved to
//! compensate. A claim such as "the gap at short overhangs is shear deformation" is more direct: with everything
//! else as calibrated, adding the physics must move the model toward the measurements where it misses. Here each
//! fitted single candidate is added, at its fitted strength, twice:
//!
//! * to the baseline **as given** (the user's values of the uncertain parameters): the change Δ = r_cand − r_base
//!   of every frequency the baseline misses beyond 3σ is compared with the sign of the miss, score
//!   Σ −sign(r)·Δ / Σ |Δ| ∈ [−1, 1];
//! * to the **calibrated** baseline, with the part of Δ that re-calibrating the uncertain parameters absorbs
//!   projected out (the columns of the calibrated fit's Jacobian): alignment cos(−r, Δ⊥) ∈ [−1, 1], i.e. whether
//!   what the physics adds beyond a re-calibration has the shape of the residuals at all.
//!
//! What re-calibration leaves must be ≥ 1σ (norm of Δ⊥) for its alignment to count; below that the effect is
//! *absorbed* (indistinguishable from re-calibrating). `contradicts` (the data contradict the explanation,
//! whatever its fit statistics): as given it moves the model away (score < −0.5) and re-calibration does not
//! rescue it (absorbed, or alignment ≤ 0.1), or its unabsorbed part is anti-aligned (alignment < −0.3) and as
//! given it does not help (score ≤ 0.5). `supports`: unabsorbed alignment > 0.3 and not away as given, or absorbed
//! and toward as given (score > 0.5). `no_effect`: changes below 0.5σ both ways. Otherwise `mixed`.

use super::ReconcileError;
use super::candidates::Candidate;
use super::context::{Context, Fitted};
use super::features::FeatureKind;

const SIGNIFICANT: f64 = 3.0;
const NO_EFFECT_SIGMA: f64 = 0.5;
const ABSORBED_SIGMA: f64 = 1.0;

/// The outcome of a direction check.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    Supports,
    Contradicts,
    Mixed,
    NoEffect,
}

impl Direction {
    pub fn name(&self) -> &'static str {
        match self {
            Direction::Supports => "supports",
            Direction::Contradicts => "contradicts",
            Direction::Mixed => "mixed",
            Direction::NoEffect => "no_effect",
        }
    }
}

/// One candidate's direction check.
#[derive(Debug, Clone, PartialEq)]
pub struct DirectionCheck {
    pub candidate: Candidate,
    pub direction: Direction,
    /// Against the baseline as the user gave it: Σ −sign(r)·Δ / Σ |Δ| over its misfit frequencies (0: none).
    pub score_as_given: f64,
    /// Against the calibrated baseline, after the part of the change that re-calibrating the uncertain parameters
    /// absorbs is projected out: cos(−r, Δ⊥) over all features (0 when nothing is left).
    pub score_recalibrated: f64,
    /// Misfit features (as given) moved toward / away from the measurement.
    pub toward: usize,
    pub away: usize,
    /// In words, with the largest changes.
    pub text: String,
}

struct Side {
    score: f64,
    toward: usize,
    away: usize,
    max_change: f64,
    detail: Vec<String>,
}

/// Sign agreement of the change `d` (candidate − baseline residuals) with the misses `r` of the baseline, over the
/// frequency features the baseline misses beyond 3σ.
fn side(ctx: &Context, r: &[f64], d: &[f64]) -> Side {
    let set = ctx.set;
    let misfit: Vec<usize> = (0..set.len())
        .filter(|&i| set.features[i].kind == FeatureKind::Frequency && r[i].abs() > SIGNIFICANT)
        .collect();
    let (mut sum, mut abs) = (0.0, 0.0);
    let (mut toward, mut away) = (0, 0);
    let mut changes: Vec<(f64, usize)> = Vec::new();
    for &i in &misfit {
        let s = -r[i].signum() * d[i];
        sum += s;
        abs += d[i].abs();
        if d[i].abs() >= NO_EFFECT_SIGMA {
            if s > 0.0 {
                toward += 1;
            } else {
                away += 1;
            }
        }
        changes.push((d[i].abs(), i));
    }
    changes.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let detail = changes
        .iter()
        .take(3)
        .map(|&(_, i)| {
            let ft = &set.features[i];
            let model = ft.measured + r[i] * ft.sigma;
            format!(
                "{} mode {}: model {:.1} % {} the measurement, the candidate moves it by {:+.1} %",
                ctx.problem.records[ft.record].name,
                ft.mode + 1,
                100.0 * (model / ft.measured - 1.0).abs(),
                if r[i] < 0.0 { "below" } else { "above" },
                100.0 * d[i] * ft.sigma / model
            )
        })
        .collect();
    Side {
        score: if abs > 0.0 { sum / abs } else { 0.0 },
        toward,
        away,
        max_change: changes.first().map_or(0.0, |c| c.0),
        detail,
    }
}

/// Δ with the columns of `j` (the baseline's re-calibration directions) projected out.
fn project_out(j: Option<&nalgebra::DMatrix<f64>>, d: &[f64]) -> Vec<f64> {
    let v = nalgebra::DVector::from_column_slice(d);
    let Some(j) = j.filter(|j| j.nrows() == d.len() && j.ncols() > 0) else { return d.to_vec() };
    let svd = j.clone().svd(true, true);
    let smax = svd.singular_values.iter().copied().fold(0.0, f64::max);
    match svd.solve(&v, smax * 1e-10) {
        Ok(c) if smax > 0.0 => (v - j * c).iter().copied().collect(),
        _ => d.to_vec(),
    }
}

/// Direction checks of the fitted single candidates, against the baseline as given and as calibrated.
pub fn checks(
    ctx: &Context,
    base: &Fitted,
    singles: &[(Candidate, &Fitted)],
) -> Result<Vec<DirectionCheck>, ReconcileError> {
    let problem = ctx.problem;
    let nb = base.fit.theta.len();
    let all: Vec<usize> = (0..ctx.set.len()).collect();
    let given: Vec<f64> = problem
        .uncertain
        .iter()
        .zip(&base.fit.theta)
        .map(|(u, &fitted)| u.parameter.belief(&problem.records[0].bar, &problem.baseline).unwrap_or(fitted))
        .collect();
    let base_eval = ctx.evaluator(base.layout.clone(), vec![true; problem.records.len()]);
    let given_matching = base_eval.matching(&given)?;
    let r_given = base_eval.residuals(&given, &given_matching, &all)?;
    let mut out = Vec::new();
    for (c, f) in singles {
        let own = &f.fit.theta[nb.min(f.fit.theta.len())..];
        let eval = ctx.evaluator(f.layout.clone(), vec![true; problem.records.len()]);
        // as given: the user's baseline values plus the candidate at its fitted strength
        let theta_g: Vec<f64> = given.iter().chain(own).copied().collect();
        // recalibrated: the calibrated values plus the candidate, minus what re-calibration absorbs
        let theta_c: Vec<f64> = base.fit.theta.iter().chain(own).copied().collect();
        // The candidate's fitted strength on another baseline can leave the bar's valid range (a mouth land of 400x
        // on a modulus calibrated at its bound: 4e15 N/m²); its check is then not made (its fit and score stand)
        // rather than failing the whole job.
        let residuals_at = |theta: &[f64]| eval.matching(theta).and_then(|m| eval.residuals(theta, &m, &all));
        let (rg, rc) = match (residuals_at(&theta_g), residuals_at(&theta_c)) {
            (Ok(rg), Ok(rc)) => (rg, rc),
            (Err(ReconcileError::Cancelled), _) | (_, Err(ReconcileError::Cancelled)) => {
                return Err(ReconcileError::Cancelled);
            }
            (Err(ReconcileError::Beam { .. }), _) | (_, Err(ReconcileError::Beam { .. })) => continue,
            (Err(e), _) | (_, Err(e)) => return Err(e),
        };
        let dg: Vec<f64> = rg.iter().zip(&r_given).map(|(a, b)| a - b).collect();
        let g = side(ctx, &r_given, &dg);
        let dc: Vec<f64> = rc.iter().zip(&base.residuals).map(|(a, b)| a - b).collect();
        let dp = project_out(base.fit.jacobian.as_ref(), &dc);
        let norm_d = dp.iter().map(|x| x * x).sum::<f64>().sqrt();
        let norm_r = base.residuals.iter().map(|x| x * x).sum::<f64>().sqrt();
        let cos = if norm_d > 0.0 && norm_r > 0.0 {
            -dp.iter().zip(&base.residuals).map(|(a, b)| a * b).sum::<f64>() / (norm_d * norm_r)
        } else {
            0.0
        };
        let effect = g.max_change >= NO_EFFECT_SIGMA || norm_d >= NO_EFFECT_SIGMA;
        // what is left after re-calibration must be at least 1σ for its shape to count
        let absorbed = norm_d < ABSORBED_SIGMA;
        let direction = if !effect {
            Direction::NoEffect
        } else if (g.score < -0.5 && (absorbed || cos <= 0.1)) || (!absorbed && cos < -0.3 && g.score <= 0.5) {
            Direction::Contradicts
        } else if (!absorbed && cos > 0.3 && g.score >= -0.5) || (absorbed && g.score > 0.5) {
            Direction::Supports
        } else {
            Direction::Mixed
        };
        let head = match direction {
            Direction::NoEffect => {
                format!("at its fitted strength it changes no misfit frequency by more than {NO_EFFECT_SIGMA}σ")
            }
            Direction::Supports => "its physics moves the model toward the measurements".to_string(),
            Direction::Contradicts => "the data contradict it: its physics moves the model away from the \
                                       measurements where the model misses"
                .to_string(),
            Direction::Mixed => "mixed: it moves some misfits toward the measurements and others away".to_string(),
        };
        let recal = if absorbed {
            format!(
                "against the calibrated baseline, re-calibrating the uncertain parameters absorbs its effect ({norm_d:.1}σ \
                 left: indistinguishable from a re-calibration)"
            )
        } else {
            format!(
                "against the calibrated baseline, what re-calibration cannot absorb ({norm_d:.1}σ) has alignment \
                 {cos:+.2} with the residuals"
            )
        };
        let mut text = format!(
            "{}: {head} (against the baseline as given: of the misses beyond 3σ {} move toward, {} away, score \
             {:+.2}; {recal})",
            c.name(),
            g.toward,
            g.away,
            g.score,
        );
        if !g.detail.is_empty() && direction != Direction::NoEffect {
            text.push_str(&format!("; as given: {}", g.detail.join("; ")));
        }
        out.push(DirectionCheck {
            candidate: *c,
            direction,
            score_as_given: g.score,
            score_recalibrated: cos,
            toward: g.toward,
            away: g.away,
            text,
        });
    }
    Ok(out)
}
