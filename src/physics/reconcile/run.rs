//! The reconciliation driver: measure (skipping unusable records) → calibrate the baseline → fit every candidate (each
//! of its forms) → pairs when one is not enough → select with the acceptance and ambiguity rules of [`super::select`]
//! → report.
//!
//! The fitting context and held-out validation are in [`super::context`].
//!
//! Parallel work (candidates, folds, scan points, Jacobian columns) is collected in index order, so the report is
//! identical for any number of threads.

use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;

use super::ReconcileError;
use super::candidates::{Candidate, CandidateContext, ParamDef};
use super::context::{Context, Fitted, validation_groups};
use super::features::{FeatureKind, FeatureSet, RecordFeatures, measure};
use super::fit::start_grid;
use super::forward::Layout;
use super::problem::{ReconcileProblem, Scale, Validation};
use super::report::{FailedFit, ModelScore, NotApplicable, ReconcileReport, SkippedRecord};
use super::select::{self, score};
use super::{locate, present};
use crate::physics::beam::{BeamTheory, ClampSpec};
use crate::physics::{Cancel, Progress};

fn baseline_starts(problem: &ReconcileProblem) -> Vec<Vec<f64>> {
    let lists: Vec<Vec<f64>> = problem
        .uncertain
        .iter()
        .map(|u| {
            let belief = u.parameter.belief(&problem.records[0].bar, &problem.baseline);
            let mut l: Vec<f64> = belief.into_iter().collect();
            if u.parameter.is_structural() {
                // a dense scan: mode matching makes the objective piecewise, with a basin per matching
                let n = 16;
                for i in 0..n {
                    let t = (i as f64 + 0.5) / n as f64;
                    l.push(match u.scale {
                        Scale::Linear => u.min + (u.max - u.min) * t,
                        Scale::Log => (u.min.ln() + (u.max.ln() - u.min.ln()) * t).exp(),
                    });
                }
            } else if l.is_empty() {
                l.push(0.5 * (u.min + u.max));
            }
            l
        })
        .collect();
    start_grid(&[], &lists, 24)
}

pub(crate) fn candidate_context(
    problem: &ReconcileProblem,
    measured: &[RecordFeatures],
    set: &FeatureSet,
    base: &Fitted,
) -> CandidateContext {
    let recs = &problem.records;
    let models: Vec<_> = recs.iter().filter_map(|r| r.bar.beam_model().ok()).collect();
    let freqs: Vec<f64> = measured.iter().flat_map(|m| m.modes.iter().map(|x| x.frequency_hz)).collect();
    let damping: Vec<f64> =
        measured.iter().flat_map(|m| m.modes.iter().filter_map(|x| x.damping.map(|d| d.0))).collect();
    let max_disp = measured
        .iter()
        .flat_map(|m| {
            m.modes.iter().flat_map(move |x| {
                let w = 2.0 * std::f64::consts::PI * x.frequency_hz;
                x.windows.iter().map(move |win| win.amplitude_si / w.powi(m.response_order))
            })
        })
        .fold(0.0, f64::max);
    // the displacement amplitude at the sensor each hit starts a mode's decay with, |r|·|F̂(ω)|/ω, and the factor
    // πω²/(2√|r|) that turns a dry-friction decrement c [m] into a modal friction force (√|r| ≈ |Φ(sensor)|, the
    // sensor being near the hit): the friction forms' search ranges
    let mut hit_disp: Vec<(f64, f64)> = Vec::new();
    for m in measured {
        for x in &m.modes {
            let (Some((c, _)), Some(fh)) = (x.modal_constant, m.pulse_spectrum(x.frequency_hz)) else { continue };
            let w = 2.0 * std::f64::consts::PI * x.frequency_hz;
            let x0 = c * fh / w;
            if x0.is_finite() && x0 > 0.0 {
                hit_disp.push((x0, std::f64::consts::PI * w * w / (2.0 * c.sqrt())));
            }
        }
    }
    let max_disp = hit_disp.iter().map(|h| h.0).fold(max_disp, f64::max);
    let b0 = &recs[0].bar;
    CandidateContext {
        all_winkler: recs.iter().all(|r| matches!(r.bar.clamp, ClampSpec::Winkler { .. })),
        baseline_timoshenko: recs.iter().all(|r| r.bar.theory == BeamTheory::Timoshenko),
        any_bore: recs.iter().any(|r| r.bar.bore.is_some()),
        coolant_hole_m: recs.iter().map(|r| r.bar.bar.coolant_hole_diameter_m).fold(0.0, f64::max),
        bar_mass_max_kg: models.iter().map(|m| m.mass_kg()).fold(0.0, f64::max),
        diameter_m: b0.bar.diameter_m,
        bending_stiffness_n_m2: b0.bar.material.youngs_modulus_pa * b0.bar.section.second_moment_m4,
        overhang_min_m: recs.iter().map(|r| r.bar.bar.overhang_m).fold(f64::INFINITY, f64::min),
        mouth_segment_min_m: recs
            .iter()
            .filter_map(|r| match &r.bar.clamp {
                ClampSpec::Winkler { segments } => segments.first().map(|s| s.length_m),
                ClampSpec::Rigid => None,
            })
            .fold(f64::INFINITY, f64::min),
        measured_min_hz: freqs.iter().copied().fold(f64::INFINITY, f64::min),
        measured_max_hz: freqs.iter().copied().fold(0.0, f64::max),
        sensor_max_from_tip_m: recs.iter().map(|r| r.sensor_from_tip_m).fold(0.0, f64::max),
        has_amplitude_features: measured
            .iter()
            .any(|m| m.modes.iter().any(|x| x.peak_receptance_m_n.is_some() || x.modal_constant.is_some())),
        has_damping_windows: measured.iter().any(|m| m.modes.iter().any(|x| !x.windows.is_empty())),
        damping_fitted: problem.damping.uses_damping(),
        has_repeat_configurations: recs
            .iter()
            .enumerate()
            .any(|(i, r)| recs[..i].iter().any(|o| o.configuration == r.configuration)),
        mean_damping: if damping.is_empty() { 0.01 } else { damping.iter().sum::<f64>() / damping.len() as f64 },
        max_window_displacement_m: if max_disp > 0.0 { max_disp } else { 1e-6 },
        modal_force_per_decrement: (
            hit_disp.iter().map(|h| h.1).fold(f64::INFINITY, f64::min),
            hit_disp.iter().map(|h| h.1).fold(0.0, f64::max),
        ),
        suspicious_hz: persistent_then_suspicious(measured, set, &base.residuals),
        cavity_length_m: problem.options.cavity.length_m,
        anti_alias_orders: problem.options.anti_alias_order.map_or_else(|| vec![2, 4, 6, 8], |n| vec![n]),
        friction_modes: set
            .features
            .iter()
            .filter(|f| f.kind.is_damping_level())
            .map(|f| f.mode + 1)
            .max()
            .unwrap_or(0),
    }
}

/// The persistent lines (one frequency each), then the frequencies the baseline fits worst.
fn persistent_then_suspicious(measured: &[RecordFeatures], set: &FeatureSet, residuals: &[f64]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    for x in measured.iter().flat_map(|m| m.modes.iter()).filter(|x| x.persistent_line) {
        if !out.iter().any(|f| (x.frequency_hz / f - 1.0).abs() <= super::features::PERSISTENT_TOLERANCE) {
            out.push(x.frequency_hz);
        }
    }
    out.truncate(3);
    for f in suspicious_frequencies(set, residuals) {
        if !out.contains(&f) {
            out.push(f);
        }
    }
    out
}

/// Frequencies of the measured modes the baseline fits worst (seeds for searches over a frequency parameter).
fn suspicious_frequencies(set: &FeatureSet, residuals: &[f64]) -> Vec<f64> {
    let mut v: Vec<(f64, f64)> = set
        .features
        .iter()
        .zip(residuals)
        .filter(|(f, _)| f.kind == FeatureKind::Frequency)
        .map(|(f, r)| (r.abs(), f.measured))
        .collect();
    v.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.total_cmp(&b.1)));
    v.into_iter().filter(|(r, _)| *r > 3.0).take(3).map(|(_, f)| f).collect()
}

/// The records that can be used, and the ones skipped with their reason.
fn measure_all(
    problem: &ReconcileProblem,
) -> Result<(ReconcileProblem, Vec<RecordFeatures>, Vec<SkippedRecord>, String), ReconcileError> {
    let outcomes: Vec<Result<RecordFeatures, String>> = problem.records.par_iter().map(measure).collect();
    let mut records = Vec::new();
    let mut measured = Vec::new();
    let mut skipped = Vec::new();
    for (r, o) in problem.records.iter().zip(outcomes) {
        match o {
            Ok(f) => {
                records.push(r.clone());
                measured.push(f);
            }
            Err(reason) => skipped.push(SkippedRecord { name: r.name.clone(), reason }),
        }
    }
    if records.is_empty() {
        return Err(ReconcileError::NoUsableRecords {
            reasons: skipped.iter().map(|s| format!("'{}': {}", s.name, s.reason)).collect::<Vec<_>>().join("; "),
        });
    }
    let mut note = String::new();
    let configurations = {
        let mut c: Vec<&str> = records.iter().map(|r| r.configuration.as_str()).collect();
        c.sort_unstable();
        c.dedup();
        c.len()
    };
    let validation = match &problem.validation {
        Validation::LeaveOneRecordOut if configurations < 3 => {
            note = format!(
                "only {configurations} configurations remain usable, too few to leave one out: validation falls back to \
                 leaving one mode out. "
            );
            Validation::LeaveOneModeOut
        }
        Validation::Holdout(names) => {
            let kept: Vec<String> = names.iter().filter(|n| records.iter().any(|r| &r.name == *n)).cloned().collect();
            if kept.is_empty() || kept.len() >= records.len() {
                note = "the held-out records were skipped: validation falls back to leaving one mode out. ".into();
                Validation::LeaveOneModeOut
            } else {
                Validation::Holdout(kept)
            }
        }
        v => v.clone(),
    };
    let usable = ReconcileProblem { records, validation, ..problem.clone() };
    Ok((usable, measured, skipped, note))
}

/// Agreement of the records of each configuration: frequencies within their uncertainty, and damping against the hit
/// level (the evidence for amplitude-dependent damping inside one set-up).
fn configuration_notes(problem: &ReconcileProblem, measured: &[RecordFeatures]) -> Vec<String> {
    let mut notes = Vec::new();
    let mut done: Vec<&str> = Vec::new();
    for (i, r) in problem.records.iter().enumerate() {
        if done.contains(&r.configuration.as_str()) {
            continue;
        }
        done.push(&r.configuration);
        let members: Vec<usize> =
            (i..problem.records.len()).filter(|&k| problem.records[k].configuration == r.configuration).collect();
        if members.len() < 2 {
            continue;
        }
        let names: Vec<&str> = members.iter().map(|&k| problem.records[k].name.as_str()).collect();
        let (a, b) = (&measured[members[0]], &measured[members[1]]);
        let (Some(ma), Some(mb)) = (a.modes.first(), b.modes.first()) else { continue };
        let s = ma.frequency_std_hz.hypot(mb.frequency_std_hz).hypot(2e-4 * ma.frequency_hz);
        let z = (ma.frequency_hz - mb.frequency_hz).abs() / s.max(1e-300);
        let peaks = |m: &RecordFeatures| {
            m.analysis.as_ref().and_then(|x| {
                x.hit_peaks_n.iter().copied().fold(None, |acc: Option<f64>, v| Some(acc.map_or(v, |a| a.max(v))))
            })
        };
        let damping = match (ma.damping, mb.damping) {
            (Some((za, sa)), Some((zb, sb))) => format!(
                "; mode-1 damping {:.4} ± {:.4} vs {:.4} ± {:.4}{}",
                za,
                sa,
                zb,
                sb,
                match (peaks(a), peaks(b)) {
                    (Some(fa), Some(fb)) => format!(" at hit peaks {fa:.1} N and {fb:.1} N"),
                    _ => String::new(),
                }
            ),
            _ => String::new(),
        };
        notes.push(format!(
            "configuration '{}' ({}): mode-1 frequencies {:.3} and {:.3} Hz differ by {:.1}σ{}{}",
            r.configuration,
            names.join(", "),
            ma.frequency_hz,
            mb.frequency_hz,
            z,
            if z > 5.0 { " — the set-up changed between these records (re-clamped?)" } else { "" },
            damping
        ));
    }
    notes
}

/// Fit every applicable candidate (each of its forms; the form with the lower BIC is kept).
fn fit_singles(
    ctx: &Context,
    base: &Fitted,
    applicable: &[(Candidate, Vec<Vec<ParamDef>>)],
    progress: &dyn Progress,
) -> Vec<(Candidate, Result<Fitted, ReconcileError>)> {
    let problem = ctx.problem;
    let jobs: Vec<(usize, Candidate, &Vec<ParamDef>)> =
        applicable.iter().enumerate().flat_map(|(i, (c, forms))| forms.iter().map(move |p| (i, *c, p))).collect();
    // the calibrated baseline can be trapped by the very physics it lacks (a soft bushing standing in for a tip mass
    // puts k 30x below belief): a candidate started only there stays in that valley, so when the calibration moved
    // an uncertain parameter more than 2x from the user's belief, the candidate is fitted from the belief as well
    // (its own scan and refinement) and the lower chi2 kept
    let n_base = problem.uncertain.len();
    let belief: Vec<f64> = problem
        .uncertain
        .iter()
        .zip(&base.fit.theta)
        .map(|(u, t)| u.parameter.belief(&problem.records[0].bar, &problem.baseline).unwrap_or(*t))
        .collect();
    let far = |a: f64, b: f64| a > 0.0 && b > 0.0 && (a / b).ln().abs() > 2f64.ln();
    let trapped = base.fit.theta.len() == n_base && belief.iter().zip(&base.fit.theta).any(|(b, t)| far(*b, *t));
    let done = AtomicUsize::new(0);
    let total = jobs.len().max(1);
    let fits: Vec<(usize, Candidate, Result<Fitted, ReconcileError>)> = jobs
        .par_iter()
        .map(|(i, c, params)| {
            let layout = Layout { baseline: problem.uncertain.clone(), candidates: vec![(*c, (*params).clone())] };
            let lists: Vec<Vec<f64>> = params.iter().map(|p| p.starts.clone()).collect();
            // a product of more than three start lists (the rocking base form's four or five) thinned to 12 would
            // leave its last lists at their first value; scanning a start costs one forward evaluation, a fraction
            // of one Levenberg–Marquardt step, so such forms scan 48 and refine the best three (one refinement from
            // the best scanned start lands in a neighbouring valley of a 4–5-dimensional cost too often)
            let cap = if params.len() > 3 { 48 } else { 12 };
            let keep = if params.len() > 3 { 3 } else { 1 };
            let fit_from = |origin: &[f64]| {
                let mut starts = start_grid(origin, &lists, cap);
                let mut null = origin.to_vec();
                null.extend(params.iter().map(|p| p.null));
                starts.insert(0, null);
                ctx.fit_model_keep(layout.clone(), &starts, true, keep)
            };
            let r = match (fit_from(&base.fit.theta), trapped) {
                (Ok(a), true) => match fit_from(&belief) {
                    Ok(b) if b.fit.chi2 < a.fit.chi2 => Ok(b),
                    _ => Ok(a),
                },
                (r, _) => r,
            };
            let k = done.fetch_add(1, Ordering::SeqCst) + 1;
            progress.report(0.15 + 0.6 * k as f64 / total as f64);
            (*i, *c, r)
        })
        .collect();
    let bic = |f: &Fitted| {
        let chi2: f64 = f.residuals.iter().map(|r| r * r).sum();
        chi2 + (f.layout.len() + f.profiled) as f64 * (f.residuals.len().max(1) as f64).ln()
    };
    let mut out: Vec<(Candidate, Result<Fitted, ReconcileError>)> = Vec::new();
    for (i, (c, _)) in applicable.iter().enumerate() {
        let mut best: Option<Result<Fitted, ReconcileError>> = None;
        for (_, _, r) in fits.iter().filter(|(k, _, _)| *k == i) {
            best = Some(match (best.take(), r) {
                (None, r) => r.clone(),
                (Some(Ok(b)), Ok(f)) => Ok(if bic(f) < bic(&b) { f.clone() } else { b }),
                (Some(Ok(b)), Err(_)) => Ok(b),
                (Some(Err(_)), r) => r.clone(),
            });
        }
        if let Some(b) = best {
            out.push((*c, b));
        }
    }
    out
}

/// Fit pairs of the best singles.
fn fit_pairs(
    ctx: &Context,
    pool: &[&(Candidate, Fitted, ModelScore)],
) -> Vec<(Vec<Candidate>, Result<Fitted, ReconcileError>)> {
    let problem = ctx.problem;
    let mut combos = Vec::new();
    for i in 0..pool.len() {
        for j in i + 1..pool.len() {
            combos.push((pool[i], pool[j]));
        }
    }
    combos
        .par_iter()
        .map(|(a, b)| {
            let (ca, cb) = (a.0, b.0);
            let pa = a.1.layout.candidates[0].1.clone();
            let pb = b.1.layout.candidates[0].1.clone();
            let layout = Layout { baseline: problem.uncertain.clone(), candidates: vec![(ca, pa), (cb, pb)] };
            let nb = problem.uncertain.len();
            let mut start = a.1.fit.theta[..nb].to_vec();
            start.extend_from_slice(&a.1.fit.theta[nb..]);
            start.extend_from_slice(&b.1.fit.theta[nb..]);
            let mut start2 = b.1.fit.theta[..nb].to_vec();
            start2.extend_from_slice(&a.1.fit.theta[nb..]);
            start2.extend_from_slice(&b.1.fit.theta[nb..]);
            (vec![ca, cb], ctx.fit_model(layout, &[start, start2], false))
        })
        .collect()
}

/// A fitted model, its candidates and its score.
type Scored = (Vec<Candidate>, Fitted, ModelScore);

/// The validation split in words (`fallback_note` first), and its folds.
fn validation_text(problem: &ReconcileProblem, set: &FeatureSet, fallback_note: &str) -> (Vec<Vec<usize>>, String) {
    let (groups, mut text) = validation_groups(problem, set);
    text.insert_str(0, fallback_note);
    if !groups.is_empty() {
        text.push_str(if problem.options.validation_refit {
            " (each fold refitted by Levenberg–Marquardt)"
        } else {
            " (each fold: one Gauss–Newton step of the training features from the all-data fit, held-out features \
             evaluated there); held-out features that depend on a parameter only the held-out data inform (e.g. the \
             damping of a mode only that record shows) are not scored"
        });
    }
    (groups, text)
}

/// Every candidate fitted alone and scored against the baseline (in the order of `applicable`), and the fits that
/// failed.
fn scored_singles(
    ctx: &Context,
    base: &Fitted,
    base_score: &ModelScore,
    applicable: &[(Candidate, Vec<Vec<ParamDef>>)],
    cctx: &CandidateContext,
    progress: &dyn Progress,
) -> Result<(Vec<Scored>, Vec<FailedFit>), ReconcileError> {
    let (mut fitted, mut failed) = (Vec::new(), Vec::new());
    for (c, r) in fit_singles(ctx, base, applicable, progress) {
        match r {
            Ok(f) => {
                let s = score(c.name().into(), vec![c], &f, Some(base_score), Some(base_score), ctx.problem, cctx);
                fitted.push((vec![c], f, s));
            }
            Err(ReconcileError::Cancelled) => return Err(ReconcileError::Cancelled),
            Err(e) => failed.push(FailedFit { label: c.name().into(), reason: e.to_string() }),
        }
    }
    Ok((fitted, failed))
}

/// Pairs of the best single candidates, when pairs are allowed and no single one is consistent with the noise;
/// scored against the best accepted single (else the baseline). Failed fits are added to `failed`.
fn scored_pairs(
    ctx: &Context,
    singles: &[Scored],
    best_single: Option<&Scored>,
    base_score: &ModelScore,
    cctx: &CandidateContext,
    failed: &mut Vec<FailedFit>,
) -> Result<Vec<Scored>, ReconcileError> {
    let problem = ctx.problem;
    let need_pairs = best_single.is_none_or(|(_, _, s)| !s.consistent_with_noise);
    if !(problem.options.try_pairs && need_pairs) {
        return Ok(Vec::new());
    }
    let rule = problem.options.acceptance;
    let mut pool: Vec<(Candidate, Fitted, ModelScore)> = singles
        .iter()
        .filter(|(_, _, s)| s.delta_bic > rule.min_delta_bic && s.implausible.is_empty())
        .map(|(cs, f, s)| (cs[0], f.clone(), s.clone()))
        .collect();
    pool.sort_by(|a, b| a.2.bic.total_cmp(&b.2.bic));
    pool.truncate(problem.options.pair_pool);
    let pool: Vec<&(Candidate, Fitted, ModelScore)> = pool.iter().collect();
    let reference = best_single.map_or(base_score.clone(), |b| b.2.clone());
    let mut pairs = Vec::new();
    for (cs, r) in fit_pairs(ctx, &pool) {
        match r {
            Ok(f) => {
                let s = score(label_of(&cs), cs.clone(), &f, Some(&reference), Some(base_score), problem, cctx);
                pairs.push((cs, f, s));
            }
            Err(ReconcileError::Cancelled) => return Err(ReconcileError::Cancelled),
            Err(e) => failed.push(FailedFit { label: label_of(&cs), reason: e.to_string() }),
        }
    }
    Ok(pairs)
}

/// Lines that stay put across configurations, and how the records of each configuration agree, in words.
fn all_configuration_notes(
    persistent: &[(f64, Vec<String>)],
    problem: &ReconcileProblem,
    measured: &[RecordFeatures],
) -> Vec<String> {
    persistent
        .iter()
        .map(|(f, cs)| {
            format!(
                "a line at {f:.1} Hz appears at the same frequency (±{:.1} %) in {} configurations ({}) while the \
                 bar's modes move between them: a line of the fixture, sensor or housing, not a mode of the bar; \
                 a model that does not produce it leaves it unexplained at a fixed cost",
                100.0 * super::features::PERSISTENT_TOLERANCE,
                cs.len(),
                cs.join(", ")
            )
        })
        .chain(configuration_notes(problem, measured))
        .collect()
}

/// Run a reconciliation: measure, calibrate the baseline, fit the candidates alone and in pairs, select, report.
pub fn reconcile(
    problem: &ReconcileProblem,
    progress: &dyn Progress,
    cancel: &dyn Cancel,
) -> Result<ReconcileReport, ReconcileError> {
    // measure (unusable records are skipped with their reason)
    let (usable, mut measured, skipped, fallback_note) = measure_all(problem)?;
    let problem = &usable;
    let configurations: Vec<&str> = problem.records.iter().map(|r| r.configuration.as_str()).collect();
    let persistent = super::features::mark_persistent_lines(&configurations, &mut measured);
    progress.report(0.05);
    if cancel.is_cancelled() {
        return Err(ReconcileError::Cancelled);
    }
    let set = FeatureSet::build(&measured, &problem.options, problem.damping.uses_damping());
    let (groups, validation) = validation_text(problem, &set, &fallback_note);
    let ctx = Context { problem, measured: &measured, set: &set, groups, cancel };

    // calibrate the baseline
    let base_layout = Layout { baseline: problem.uncertain.clone(), candidates: Vec::new() };
    let base = ctx.fit_model_keep(base_layout, &baseline_starts(problem), false, 3)?;
    let cctx = candidate_context(problem, &measured, &set, &base);
    let base_score = score("baseline".into(), Vec::new(), &base, None, None, problem, &cctx);
    progress.report(0.15);

    // fit every applicable candidate, then pairs when one is not enough
    let (applicable, not_applicable): (Vec<_>, Vec<_>) =
        problem.candidates.iter().map(|c| (*c, c.forms(&cctx))).partition(|(_, r)| r.is_ok());
    let applicable: Vec<(Candidate, Vec<Vec<ParamDef>>)> =
        applicable.into_iter().filter_map(|(c, r)| r.ok().map(|p| (c, p))).collect();
    let not_applicable: Vec<NotApplicable> = not_applicable
        .into_iter()
        .filter_map(|(candidate, r)| r.err().map(|reason| NotApplicable { candidate, reason }))
        .collect();
    let (singles, mut failed) = scored_singles(&ctx, &base, &base_score, &applicable, &cctx, progress)?;
    let best_single = singles.iter().filter(|(_, _, s)| s.accepted).min_by(|a, b| a.2.bic.total_cmp(&b.2.bic)).cloned();
    let pairs = scored_pairs(&ctx, &singles, best_single.as_ref(), &base_score, &cctx, &mut failed)?;
    progress.report(0.9);

    // select: the best accepted pair, else the best accepted single; its alternatives and what would tell them apart
    let rule = problem.options.acceptance;
    let best_pair = pairs.iter().filter(|(_, _, s)| s.accepted).min_by(|a, b| a.2.bic.total_cmp(&b.2.bic));
    let chosen: Option<(&[Candidate], &Fitted, &ModelScore)> =
        best_pair.or(best_single.as_ref()).map(|(cs, f, s)| (cs.as_slice(), f, s));
    let all_models: Vec<(&Fitted, &ModelScore)> = singles.iter().chain(&pairs).map(|(_, f, s)| (f, s)).collect();
    let alternatives: Vec<(&Fitted, &ModelScore)> = match &chosen {
        Some((_, _, s)) => select::alternatives(s, &all_models, &rule),
        None => Vec::new(),
    };
    let ambiguous_with: Vec<Vec<Candidate>> = alternatives.iter().map(|(_, s)| s.candidates.clone()).collect();
    let discriminating_measurement = match &chosen {
        Some((_, f, _)) if !alternatives.is_empty() => super::discriminate::best_measurement(&ctx, f, &alternatives)?,
        _ => None,
    };
    let singles_ref: Vec<(Candidate, &Fitted)> = singles.iter().map(|(cs, f, _)| (cs[0], f)).collect();
    let direction_checks = super::direction::checks(&ctx, &base, &singles_ref)?;
    let mut ranked: Vec<ModelScore> = singles.iter().chain(&pairs).map(|(_, _, s)| s.clone()).collect();
    ranked.sort_by(|a, b| a.bic.total_cmp(&b.bic).then_with(|| a.label.cmp(&b.label)));

    // report: where the baseline fails, what the chosen model leaves, the verdict, the presentation
    let after = chosen.map_or(&base, |c| c.1);
    let after_eval = ctx.evaluator(after.layout.clone(), vec![true; problem.records.len()]);
    let base_eval = ctx.evaluator(base.layout.clone(), vec![true; problem.records.len()]);
    let findings = locate::findings(problem, &set, &measured, &base, &base_eval)?;
    let unexplained = match &chosen {
        Some((_, _, s)) if s.consistent_with_noise => {
            vec!["nothing beyond noise: the chosen model's residuals are consistent with the measurement noise".into()]
        }
        Some(_) => locate::findings(problem, &set, &measured, after, &after_eval)?,
        None if base_score.consistent_with_noise => Vec::new(),
        None => findings.clone(),
    };
    let verdict = select::verdict(
        &base_score,
        chosen.map(|c| (c.0, c.2)),
        &alternatives,
        discriminating_measurement.as_deref(),
        &ranked,
        &direction_checks,
        &rule,
    );
    // The verdict is what a user reads first: a record left out must be visible there, not only in a list.
    let verdict = if skipped.is_empty() {
        verdict
    } else {
        let list: Vec<String> = skipped.iter().map(|s| format!("'{}' ({})", s.name, s.reason)).collect();
        format!("{verdict} Skipped as unusable: {}.", list.join("; "))
    };
    let evaluations = base.solves + singles.iter().chain(&pairs).map(|(_, f, _)| f.solves).sum::<usize>();
    let chosen: Vec<Candidate> = chosen.map(|c| c.0.to_vec()).unwrap_or_default();
    let shown = present::present(&chosen, problem, &set, &measured, (&base, &base_eval), (after, &after_eval))?;
    let report = ReconcileReport {
        records: shown.records,
        validation,
        rule: select::rule_text(problem),
        findings,
        baseline: base_score,
        ranked,
        not_applicable,
        failed,
        chosen,
        verdict,
        unexplained,
        comparisons: shown.comparisons,
        residual_map: shown.residual_map,
        plots: shown.plots,
        direction_checks,
        evaluations,
        skipped,
        ambiguous_with,
        discriminating_measurement,
        configuration_notes: all_configuration_notes(&persistent, problem, &measured),
    };
    progress.report(1.0);
    Ok(report)
}

fn label_of(cs: &[Candidate]) -> String {
    cs.iter().map(|c| c.name()).collect::<Vec<_>>().join(" + ")
}
