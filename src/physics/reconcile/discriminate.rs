//! Which measurement would tell two explanations apart when the data fit both about as well.
//!
//! Each fitted explanation is a complete model, so it predicts records that were never made. For every proposal
//! below, both models predict the same hypothetical records and the largest difference between them is expressed in
//! the standard uncertainty such a measurement would have (the frequency floor `frequency_floor_rel`·f, 5 % on a modal
//! constant, 5 % on a damping ratio); the proposal with the largest separation is named:
//!
//! * **move the accelerometer** (to the tip, 40, 60 or 80 mm behind it) at the measured overhangs: a sensor mass moves
//!   with it, a tip mass does not, and mode shapes differ along the bar;
//! * **another overhang** (six between 0.75× the shortest and 1.25× the longest measured): effects at the tip, the
//!   mouth or the base scale differently with the free length;
//! * **a higher mode** at the measured overhangs (the first model mode above the highest one measured);
//! * **another hit level** (3× and ⅓ of the strongest hit): only amplitude-dependent damping changes with it.

use super::ReconcileError;
use super::context::{Context, Fitted};
use super::features::{FeatureSet, RecordFeatures};
use super::forward::{Evaluator, PredictedModes};
use super::report::ModelScore;

/// A proposal and the separation it would give.
struct Proposal {
    words: String,
    sigma: f64,
}

fn predict(
    ctx: &Context,
    fitted: &Fitted,
    records: &[super::problem::RecordInput],
) -> Result<Vec<PredictedModes>, ReconcileError> {
    let measured: Vec<RecordFeatures> = records.iter().map(|_| RecordFeatures::empty()).collect();
    let set = FeatureSet { features: Vec::new(), uses_damping: false };
    let mut baseline = ctx.problem.baseline.clone();
    baseline.modes = baseline.modes.max(4);
    let eval = Evaluator::new(
        records,
        &measured,
        &set,
        &baseline,
        &ctx.problem.options,
        fitted.layout.clone(),
        vec![true; records.len()],
        ctx.cancel,
        ctx.problem.damping,
    );
    Ok(eval.predict(&fitted.fit.theta)?.into_iter().flatten().collect())
}

/// One record per configuration (the first of each).
fn one_per_configuration(ctx: &Context) -> Vec<super::problem::RecordInput> {
    let mut out: Vec<super::problem::RecordInput> = Vec::new();
    for r in &ctx.problem.records {
        if !out.iter().any(|o| o.configuration == r.configuration) {
            out.push(r.clone());
        }
    }
    out
}

/// Largest separation between two predictions of the same records over their first `modes` modes: (σ, words).
fn separation(
    a: &[PredictedModes],
    b: &[PredictedModes],
    records: &[super::problem::RecordInput],
    modes: std::ops::Range<usize>,
    floor_rel: f64,
    with_amplitude: bool,
) -> (f64, String) {
    let mut best = (0.0, String::new());
    for (r, (pa, pb)) in a.iter().zip(b).enumerate() {
        for k in modes.clone() {
            if k >= pa.frequency_hz.len() || k >= pb.frequency_hz.len() {
                continue;
            }
            let (fa, fb) = (pa.frequency_hz[k], pb.frequency_hz[k]);
            let s = (fa - fb).abs() / (floor_rel * 0.5 * (fa + fb));
            if s > best.0 {
                best = (s, format!("mode {} at {}: {fa:.1} vs {fb:.1} Hz", k + 1, records[r].name));
            }
            if with_amplitude {
                let (ca, cb) =
                    (pa.modal_constant[k].abs() * pa.chain_gain[k], pb.modal_constant[k].abs() * pb.chain_gain[k]);
                if ca > 0.0 && cb > 0.0 {
                    let s = (ca / cb).ln().abs() / 0.05;
                    if s > best.0 {
                        best = (
                            s,
                            format!(
                                "the modal constant of mode {} at {}: {ca:.3e} vs {cb:.3e} 1/kg",
                                k + 1,
                                records[r].name
                            ),
                        );
                    }
                }
            }
        }
    }
    best
}

/// The measurement that best separates `chosen` from every alternative (the weakest separation over the alternatives
/// is what a proposal is worth), in words; `None` when no proposal separates them by 3σ.
pub fn best_measurement(
    ctx: &Context,
    chosen: &Fitted,
    alternatives: &[(&Fitted, &ModelScore)],
) -> Result<Option<String>, ReconcileError> {
    let floor = ctx.problem.options.frequency_floor_rel;
    let base = one_per_configuration(ctx);
    let mut proposals: Vec<Proposal> = Vec::new();
    let eval_all = |records: &[super::problem::RecordInput],
                    modes: std::ops::Range<usize>,
                    amp: bool|
     -> Result<(f64, String), ReconcileError> {
        let pa = predict(ctx, chosen, records)?;
        let mut worst = (f64::INFINITY, String::new());
        for (f, _) in alternatives {
            let pb = predict(ctx, f, records)?;
            let s = separation(&pa, &pb, records, modes.clone(), floor, amp);
            if s.0 < worst.0 {
                worst = s;
            }
        }
        Ok(worst)
    };
    let measured_modes = ctx.measured.iter().map(|m| m.modes.len()).max().unwrap_or(1).max(1);
    // move the sensor
    let current = ctx.problem.records.first().map_or(0.0, |r| r.sensor_from_tip_m);
    for s in [0.0, 0.04, 0.06, 0.08] {
        if (s - current).abs() < 0.005 {
            continue;
        }
        let recs: Vec<_> = base
            .iter()
            .filter(|r| s < r.bar.bar.overhang_m)
            .map(|r| {
                let mut r = r.clone();
                r.sensor_from_tip_m = s;
                r
            })
            .collect();
        if recs.is_empty() {
            continue;
        }
        let (sigma, what) = eval_all(&recs, 0..measured_modes, true)?;
        let place = if s == 0.0 { "to the tip".to_string() } else { format!("to {:.0} mm behind the tip", 1e3 * s) };
        proposals.push(Proposal { words: format!("move the accelerometer {place} ({what})"), sigma });
    }
    // another overhang
    let lo = base.iter().map(|r| r.bar.bar.overhang_m).fold(f64::INFINITY, f64::min);
    let hi = base.iter().map(|r| r.bar.bar.overhang_m).fold(0.0, f64::max);
    if let Some(template) = base.first() {
        for i in 0..6 {
            let l = 0.75 * lo + (1.25 * hi - 0.75 * lo) * i as f64 / 5.0;
            if base.iter().any(|r| (r.bar.bar.overhang_m - l).abs() < 0.1 * l) {
                continue;
            }
            let mut r = template.clone();
            r.bar.bar.overhang_m = l;
            r.name = format!("overhang {:.3} m", l);
            if r.bar.beam_model().is_err() || r.sensor_from_tip_m >= l {
                continue;
            }
            let (sigma, what) = eval_all(std::slice::from_ref(&r), 0..measured_modes, false)?;
            proposals.push(Proposal { words: format!("measure at an overhang of {:.0} mm ({what})", 1e3 * l), sigma });
        }
    }
    // a higher mode
    let (sigma, what) = eval_all(&base, measured_modes..measured_modes + 1, false)?;
    proposals.push(Proposal { words: format!("identify mode {} ({what})", measured_modes + 1), sigma });
    // another hit level (only friction changes with it)
    if let Some(p) = hit_level(ctx, chosen, alternatives)? {
        proposals.push(p);
    }
    let best = proposals.into_iter().filter(|p| p.sigma.is_finite()).max_by(|a, b| a.sigma.total_cmp(&b.sigma));
    Ok(best.filter(|p| p.sigma >= 3.0).map(|p| format!("{}: the explanations then differ by {:.0}σ", p.words, p.sigma)))
}

/// Hit the measured configurations 3× harder and 3× softer: the whole-decay damping a friction model predicts changes,
/// the others' does not.
fn hit_level(
    ctx: &Context,
    chosen: &Fitted,
    alternatives: &[(&Fitted, &ModelScore)],
) -> Result<Option<Proposal>, ReconcileError> {
    let models: Vec<&Fitted> = std::iter::once(chosen).chain(alternatives.iter().map(|(f, _)| *f)).collect();
    let mut ratios: Vec<Vec<f64>> = Vec::new();
    for f in &models {
        let eval = ctx.evaluator(f.layout.clone(), vec![true; ctx.problem.records.len()]);
        let pred = eval.predict_with_damping(&f.fit.theta, &f.fit.matching)?;
        let friction = eval.friction(&f.fit.theta);
        let mut v = Vec::new();
        for (r, p) in pred.iter().enumerate() {
            let Some(p) = p else { continue };
            let Some(fh) = ctx.measured[r].pulse_spectrum(p.frequency_hz[0]) else { continue };
            let w = 2.0 * std::f64::consts::PI * p.frequency_hz[0];
            let x0 = p.modal_constant[0].abs() * fh / w;
            let z0 = p.damping[0];
            let z = |x: f64| friction.map_or(z0, |fr| fr.effective(z0, x));
            v.push((z(3.0 * x0) / z(x0 / 3.0)).ln());
        }
        ratios.push(v);
    }
    if ratios.iter().any(|v| v.is_empty()) {
        return Ok(None);
    }
    let mut worst = f64::INFINITY;
    for other in &ratios[1..] {
        let s = ratios[0].iter().zip(other).map(|(a, b)| (a - b).abs() / 0.07).fold(0.0, f64::max);
        worst = worst.min(s);
    }
    Ok(Some(Proposal {
        words: "hit each overhang once 3× harder and once 3× softer and compare the mode-1 damping".into(),
        sigma: worst,
    }))
}
