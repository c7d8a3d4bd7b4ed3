//! Scoring and selection: how a fitted model is scored, when it counts as missing physics (the acceptance rule),
//! when another explanation fits about as well (the ambiguity rule), and the verdict in words.
//!
//! **Acceptance** ([`super::problem::AcceptanceRule`]): a candidate is accepted when BIC(reference) − BIC(candidate) >
//! `min_delta_bic` (10) **and** held-out RMS(reference) / held-out RMS(candidate) > `min_heldout_gain` (3), over all
//! held-out features or over those the candidate moves by more than 1σ against the reference ([`heldout_gain`]) —
//! or, when the candidate is consistent with noise both in training and on the held-out features, the held-out χ²
//! falls by more than `min_delta_bic` ([`heldout_delta_chi2`]: the same strong-evidence scale out of sample; a ratio
//! cannot exceed how far the reference misses, so a mismatch of a few σ that the candidate removes to noise could
//! never show a 3× gain) —
//! **and** it
//! fits (χ²/n ≤ `max_chi2_per_feature`, 100: a model that still misses by 10σ on average has not explained the
//! mismatch, however much it lowered it) **and** its fitted values are physically plausible
//! ([`Candidate::implausible`]: no parameter pinned to a search bound, no bore over 60 % of the diameter, no base
//! mass over 100 bars, …). The reference is the calibrated baseline (for a pair,
//! the best accepted single it extends, else the baseline). Of the accepted the lowest BIC wins; pairs are tried when
//! the best single does not reach noise. Nothing accepted = no missing physics claimed.
//!
//! **Ambiguity**: another fitted model B is an equally good explanation of the chosen A when B is plausible, explains
//! something (BIC(baseline) − BIC(B) > `min_delta_bic`), fits (χ²/n ≤ `max_chi2_per_feature`), its candidates are
//! not A's plus more (a refinement of A is not an alternative to it), and BIC(B) − BIC(A) < `min_delta_bic` (10: "strong" evidence on the Kass–Raftery scale
//! is what it takes to prefer one over the other). B need not pass the held-out test itself: when the data cannot
//! prefer A to B, A's held-out success does not make B wrong, and naming A alone would claim more than the data say.
//! The verdict then says "A or B" and names the measurement that would tell them apart ([`super::discriminate`]).
//!
//! BIC counts every fitted parameter: the declared-uncertain ones, the candidate's, and the profiled per-configuration
//! damping ratios (the same for every model of one reconciliation, so they cancel in every ΔBIC).

use super::candidates::{Candidate, CandidateContext};
use super::context::Fitted;
use super::direction::{Direction, DirectionCheck};
use super::problem::{AcceptanceRule, ReconcileProblem};
use super::report::{ModelScore, ParameterEstimate};

/// Score a fitted model against a reference score (`None`: this is the baseline) and the baseline.
pub fn score(
    label: String,
    candidates: Vec<Candidate>,
    fitted: &Fitted,
    reference: Option<&ModelScore>,
    baseline: Option<&ModelScore>,
    problem: &ReconcileProblem,
    cctx: &CandidateContext,
) -> ModelScore {
    let n = fitted.residuals.len();
    let p = fitted.layout.len() + fitted.profiled;
    let chi2: f64 = fitted.residuals.iter().map(|r| r * r).sum();
    let nf = n.max(1) as f64;
    let bic = chi2 + p as f64 * nf.ln();
    let aicc =
        if n > p + 1 { chi2 + 2.0 * p as f64 + 2.0 * (p * (p + 1)) as f64 / (n - p - 1) as f64 } else { f64::INFINITY };
    let heldout_rms = (!fitted.heldout.is_empty())
        .then(|| (fitted.heldout.iter().map(|(_, r)| r * r).sum::<f64>() / fitted.heldout.len() as f64).sqrt());
    let rule = &problem.options.acceptance;
    let dof = (n as f64 - p as f64).max(1.0);
    let chi2_ok = chi2 <= dof + rule.noise_sigmas * (2.0 * dof).sqrt();
    let ho_ok = match heldout_rms {
        Some(h) => h * h <= 1.0 + rule.noise_sigmas * (2.0 / fitted.heldout.len() as f64).sqrt(),
        None => true,
    };
    let versus = |r: &ModelScore| {
        let (gain, features) = heldout_gain(&r.heldout_residuals, &fitted.heldout);
        (r.bic - bic, gain, features)
    };
    let (delta_bic, heldout_gain, heldout_gain_features) = reference.map_or((0.0, None, 0), versus);
    let (delta_bic_vs_baseline, heldout_gain_vs_baseline, _) = baseline.map_or((0.0, None, 0), versus);
    let nb = fitted.layout.baseline.len();
    let mut implausible = Vec::new();
    let mut j = nb;
    for (c, ps) in &fitted.layout.candidates {
        let k = ps.len();
        implausible.extend(c.implausible(ps, &fitted.fit.theta[j..j + k], &fitted.fit.at_bound[j..j + k], cctx));
        j += k;
    }
    // predicts better out of sample: by the gain ratio, or — once the model explains the data to noise in and out of
    // sample, where a ratio is capped by how little the reference misses — by the held-out Δχ² on the same scale
    // as ΔBIC (see the module documentation)
    let heldout_delta = reference.and_then(|r| heldout_delta_chi2(&r.heldout_residuals, &fitted.heldout));
    let predicts = heldout_gain.is_some_and(|g| g > rule.min_heldout_gain)
        || (chi2_ok && ho_ok && heldout_delta.is_some_and(|d| d > rule.min_delta_bic));
    let accepted = reference.is_some()
        && implausible.is_empty()
        && chi2 / nf <= rule.max_chi2_per_feature
        && delta_bic > rule.min_delta_bic
        && predicts;
    let names = fitted.layout.names();
    let parameters = names
        .into_iter()
        .enumerate()
        .map(|(i, (name, unit))| ParameterEstimate {
            name,
            unit,
            value: fitted.fit.theta[i],
            std: fitted.fit.std[i],
            at_bound: fitted.fit.at_bound[i],
        })
        .collect();
    let explanation = if candidates.is_empty() {
        "the calibrated baseline".to_string()
    } else {
        fitted
            .layout
            .candidate_values(&fitted.fit.theta)
            .iter()
            .map(|(c, ps, v)| c.explain(ps, v))
            .collect::<Vec<_>>()
            .join("; and ")
    };
    ModelScore {
        label,
        candidates,
        parameters,
        chi2,
        n_features: n,
        n_parameters: p,
        train_rms: (chi2 / nf).sqrt(),
        heldout_rms,
        heldout_features: fitted.heldout.len(),
        bic,
        aicc,
        delta_bic,
        heldout_gain,
        heldout_gain_features,
        heldout_residuals: fitted.heldout.clone(),
        accepted,
        implausible,
        delta_bic_vs_baseline,
        heldout_gain_vs_baseline,
        consistent_with_noise: chi2_ok && ho_ok,
        explanation,
        evaluations: fitted.solves,
    }
}

/// Held-out gain of a model over its reference and how many held-out features it is measured on: the larger of
/// RMS(reference) / RMS(model) over all held-out features each scores and over the features the model moves
/// ([`moved_gain`]). Counted, the features a model does not move dilute its gain by whatever else the reference
/// misses (a friction model cannot move a frequency); left out, many small improvements below 1σ each would not
/// count — either way of looking can show the model predicting better, and neither alone is the fuller view.
pub fn heldout_gain(reference: &[(usize, f64)], model: &[(usize, f64)]) -> (Option<f64>, usize) {
    let rms = |r: &[(usize, f64)]| (r.iter().map(|(_, x)| x * x).sum::<f64>() / r.len().max(1) as f64).sqrt();
    let all = (!reference.is_empty() && !model.is_empty()).then(|| rms(reference) / rms(model).max(1e-12));
    match (all, moved_gain(reference, model)) {
        (Some(a), (Some(m), n)) if m > a => (Some(m), n),
        (Some(a), _) => (Some(a), model.len()),
        (None, moved) => moved,
    }
}

/// The held-out χ² the model saves against its reference, over the held-out features both score: Σ r_ref² − Σ r²
/// (−2 ln of their predictive likelihood ratio); `None` when they share none.
pub fn heldout_delta_chi2(reference: &[(usize, f64)], model: &[(usize, f64)]) -> Option<f64> {
    let (mut d, mut n) = (0.0, 0usize);
    for (rr, r) in shared_residuals(reference, model) {
        d += rr * rr - r * r;
        n += 1;
    }
    (n > 0).then_some(d)
}

/// The held-out residuals both the reference and the model score, paired by feature as `(r_ref, r)`, in the
/// model's order (so sums over them do not depend on a hash order).
fn shared_residuals<'a>(
    reference: &[(usize, f64)],
    model: &'a [(usize, f64)],
) -> impl Iterator<Item = (f64, f64)> + 'a {
    let by_feature: std::collections::HashMap<usize, f64> = reference.iter().copied().collect();
    model.iter().filter_map(move |(i, r)| by_feature.get(i).map(|rr| (*rr, *r)))
}

/// Held-out gain over the held-out features both score and the model moves by more than [`MOVED_SIGMA`]
/// (|r − r_ref| > 1), and how many those are; `None` when it moves none. The moved ones are picked by how much the
/// prediction changes, not by whether it improves, so a model that moves them the wrong way loses.
pub fn moved_gain(reference: &[(usize, f64)], model: &[(usize, f64)]) -> (Option<f64>, usize) {
    let (mut ref_sq, mut model_sq, mut n) = (0.0, 0.0, 0usize);
    for (rr, r) in shared_residuals(reference, model).filter(|(rr, r)| (r - rr).abs() > MOVED_SIGMA) {
        ref_sq += rr * rr;
        model_sq += r * r;
        n += 1;
    }
    ((n > 0).then(|| (ref_sq / model_sq.max(1e-24)).sqrt()), n)
}

/// A held-out feature counts for a model's held-out gain when the model moves its prediction by more than this many
/// standard deviations against the reference.
pub const MOVED_SIGMA: f64 = 1.0;

/// The other explanations the data cannot tell from `chosen` (the ambiguity rule), best first.
pub fn alternatives<'a>(
    chosen: &ModelScore,
    models: &[(&'a Fitted, &'a ModelScore)],
    rule: &AcceptanceRule,
) -> Vec<(&'a Fitted, &'a ModelScore)> {
    let mut out: Vec<(&Fitted, &ModelScore)> = models
        .iter()
        .copied()
        .filter(|(_, s)| {
            s.label != chosen.label
                && s.implausible.is_empty()
                && !chosen.candidates.iter().all(|c| s.candidates.contains(c))
                && s.delta_bic_vs_baseline > rule.min_delta_bic
                && s.chi2 / s.n_features.max(1) as f64 <= rule.max_chi2_per_feature
                && s.bic - chosen.bic < rule.min_delta_bic
        })
        .collect();
    out.sort_by(|a, b| a.1.bic.total_cmp(&b.1.bic).then_with(|| a.1.label.cmp(&b.1.label)));
    // an alternative that only adds to another alternative is a refinement of it, not a separate explanation
    let keep: Vec<bool> = out
        .iter()
        .map(|(_, s)| {
            !out.iter().any(|(_, o)| {
                o.label != s.label
                    && o.candidates.len() < s.candidates.len()
                    && o.candidates.iter().all(|c| s.candidates.contains(c))
            })
        })
        .collect();
    out.into_iter().zip(keep).filter(|(_, k)| *k).map(|(m, _)| m).collect()
}

/// The acceptance and ambiguity rules in words.
pub fn rule_text(problem: &ReconcileProblem) -> String {
    let r = &problem.options.acceptance;
    format!(
        "a candidate is accepted when BIC(baseline) − BIC(candidate) > {} and the held-out RMS error falls by more than \
         {}× against the calibrated baseline (over all held-out features or over those the candidate moves by more \
         than 1σ) or, for a candidate consistent with noise in training and held out, the held-out χ² falls by more \
         than {}, it fits (χ²/n ≤ {}), and its fitted values are physically plausible (no parameter on a search \
         bound, no bore wider than 60 % of the diameter, no base mass over 100 bars); the lowest BIC of the accepted \
         wins; when it is not consistent with noise (χ² ≤ dof + {}·√(2 dof) and held-out RMS² ≤ 1 + \
         {}·√(2/n)), pairs of the {} best candidates are tried and accepted by the same rule against it; another \
         plausible explanation that fits, improves on the baseline and whose BIC is within {} of the chosen one's (and \
         that is not the chosen one plus more) makes the verdict \"A or B\"; nothing accepted = no missing physics \
         claimed",
        r.min_delta_bic,
        r.min_heldout_gain,
        r.min_delta_bic,
        r.max_chi2_per_feature,
        r.noise_sigmas,
        r.noise_sigmas,
        problem.options.pair_pool,
        r.min_delta_bic
    )
}

fn names(cs: &[Candidate]) -> String {
    cs.iter().map(|c| c.description()).collect::<Vec<_>>().join(" together with ")
}

/// The conclusion in plain words.
pub fn verdict(
    base: &ModelScore,
    chosen: Option<(&[Candidate], &ModelScore)>,
    alternatives: &[(&Fitted, &ModelScore)],
    discriminating: Option<&str>,
    ranked: &[ModelScore],
    checks: &[DirectionCheck],
    rule: &AcceptanceRule,
) -> String {
    let ho = |s: &ModelScore| s.heldout_rms.map_or("n/a".to_string(), |h| format!("{h:.2}"));
    let mut v = match chosen {
        Some((cs, s)) if !alternatives.is_empty() => {
            let alts: Vec<String> = alternatives
                .iter()
                .map(|(_, a)| {
                    format!("{} (ΔBIC {:.1}; fitted: {})", names(&a.candidates), a.bic - s.bic, a.explanation)
                })
                .collect();
            format!(
                "Missing physics found, but the data cannot tell which: {} or {}. Best: {} (fitted: {}; held-out RMS {} → \
                 {}, ΔBIC = {:.1} against the baseline). No single one of them is claimed.{}",
                names(cs),
                alts.join(" or "),
                s.label,
                s.explanation,
                ho(base),
                ho(s),
                base.bic - s.bic,
                discriminating.map_or(String::new(), |d| format!(" To tell them apart: {d}."))
            )
        }
        Some((cs, s)) => format!(
            "Missing physics found: {}. Fitted: {}. Held-out RMS error {} → {} (×{:.1}), ΔBIC = {:.1}; the residuals \
             {} consistent with the measurement noise (χ²/n = {:.2}).",
            names(cs),
            s.explanation,
            ho(base),
            ho(s),
            base.heldout_rms.zip(s.heldout_rms).map_or(f64::NAN, |(a, b)| a / b),
            base.bic - s.bic,
            if s.consistent_with_noise { "are" } else { "are not yet" },
            s.chi2 / s.n_features.max(1) as f64,
        ),
        None if base.consistent_with_noise => format!(
            "No missing physics: the calibrated baseline explains the measurements within their noise (χ²/n = {:.2}, \
             held-out RMS {}).",
            base.chi2 / base.n_features.max(1) as f64,
            ho(base)
        ),
        None => {
            let best = ranked.first().map_or("none fitted".to_string(), |b| {
                format!(
                    "best: {} with ΔBIC = {:.1}, held-out ×{:.2}{}",
                    b.label,
                    b.delta_bic,
                    b.heldout_gain.unwrap_or(f64::NAN),
                    if !b.implausible.is_empty() {
                        format!(", not an explanation: {}", b.implausible.join("; "))
                    } else if b.chi2 / b.n_features.max(1) as f64 > rule.max_chi2_per_feature {
                        format!(
                            ", not an explanation: it leaves χ²/n = {:.1} (above {}), so something else is missing as \
                             well",
                            b.chi2 / b.n_features.max(1) as f64,
                            rule.max_chi2_per_feature
                        )
                    } else {
                        String::new()
                    }
                )
            });
            format!(
                "No candidate in the library explains the mismatch beyond noise ({best}); the mismatch remains \
                 unexplained (baseline χ²/n = {:.2}, held-out RMS {}). No physics is claimed.",
                base.chi2 / base.n_features.max(1) as f64,
                ho(base)
            )
        }
    };
    let implausible: Vec<String> = ranked
        .iter()
        .filter(|s| !s.implausible.is_empty() && s.delta_bic_vs_baseline > 10.0 && s.candidates.len() == 1)
        .take(3)
        .map(|s| format!("{} ({})", s.label, s.implausible.join("; ")))
        .collect();
    if !implausible.is_empty() && chosen.is_none() {
        v.push_str(&format!(
            " Fits that improve the numbers but are not physical explanations: {}.",
            implausible.join(", ")
        ));
    }
    let contradicted: Vec<&str> =
        checks.iter().filter(|d| d.direction == Direction::Contradicts).map(|d| d.candidate.name()).collect();
    if !contradicted.is_empty() {
        v.push_str(&format!(
            " The data contradict {}: added to the baseline, that physics moves the model away from the measurements \
             where it misses, and re-calibration does not turn it into an explanation (see direction_checks).",
            contradicted.join(", ")
        ));
    }
    v
}

#[cfg(test)]
mod tests {
    use super::{heldout_delta_chi2, heldout_gain, moved_gain};

    #[test]
    fn the_held_out_chi2_saving_is_counted_on_the_shared_features() {
        // a friction model that brings three 2.5σ held-out misses to 1σ: a gain of only 2.5, but χ² 18.75 → 3
        let reference = [(0, 2.5), (1, -2.5), (2, 2.5), (3, 0.3)];
        let model = [(0, 1.0), (1, -1.0), (2, 1.0), (3, 0.3), (9, 0.5)];
        let d = heldout_delta_chi2(&reference, &model).unwrap();
        assert!((d - 15.75).abs() < 1e-12, "{d}");
        let (g, _) = heldout_gain(&reference, &model[..4]);
        assert!((g.unwrap() - 2.5).abs() < 1e-12, "{g:?}");
        // a model that predicts worse saves a negative amount; nothing shared: no saving at all
        assert!(heldout_delta_chi2(&model, &reference).unwrap() < 0.0);
        assert_eq!(heldout_delta_chi2(&reference, &[(7, 0.0)]), None);
    }

    #[test]
    fn the_gain_counts_only_the_features_a_model_moves() {
        // a damping model: it moves the two slopes (9σ → 1σ, 6σ → 2σ) and none of the frequencies it cannot move
        // (a 10σ frequency misfit left as it is, and one moved by 0.5σ)
        let reference = [(0, 10.0), (1, 3.0), (2, 9.0), (3, 6.0)];
        let model = [(0, 10.0), (1, 2.5), (2, 1.0), (3, 2.0)];
        let (gain, n) = moved_gain(&reference, &model);
        assert_eq!(n, 2);
        assert!((gain.unwrap() - (117.0f64 / 5.0).sqrt()).abs() < 1e-12, "{gain:?}");
        // over all four the misfit it cannot touch would hide it: √(226/109.25) = 1.44
        // a model that moves features the wrong way loses on them
        let worse = [(0, 10.0), (1, 3.0), (2, 12.0), (3, 9.0)];
        assert!(moved_gain(&reference, &worse).0.unwrap() < 1.0);
        // nothing moved, or nothing in common: no gain at all
        assert_eq!(moved_gain(&reference, &reference), (None, 0));
        assert_eq!(moved_gain(&reference, &[(7, 0.0)]), (None, 0));
        // the held-out gain is the larger view: here the moved features'
        assert_eq!(heldout_gain(&reference, &model), moved_gain(&reference, &model));
        // many small improvements, none beyond 1σ: over all features (√(4/0.16) = 5 on four features)
        let small = [(0, 0.2), (1, 0.2), (2, 0.2), (3, 0.2)];
        let ones = [(0, 1.0), (1, 1.0), (2, 1.0), (3, 1.0)];
        assert_eq!(moved_gain(&ones, &small), (None, 0));
        let (g, n) = heldout_gain(&ones, &small);
        assert!((g.unwrap() - 5.0).abs() < 1e-12 && n == 4, "{g:?} {n}");
        assert_eq!(heldout_gain(&[], &small), (None, 0));
    }
}
