//! Step 3, *locate*: say in words where a fitted model fails, from its normalised residuals — per mode across the
//! records (runs of consecutive records with significant residuals of one sign), per FRF peak, per damping level,
//! and per time window of the decays (damping early vs late).
//!
//! "Significant" means |residual| > 3 (three standard uncertainties of the measurement, floors included).

use super::ReconcileError;
use super::context::Fitted;
use super::features::{FeatureKind, FeatureSet, RecordFeatures};
use super::forward::{Evaluator, PredictedModes};
use super::problem::ReconcileProblem;

const SIGNIFICANT: f64 = 3.0;

struct Entry {
    record: usize,
    rel_percent: f64,
    z: f64,
}

fn records_span(problem: &ReconcileProblem, a: usize, b: usize) -> String {
    let (x, y) = (&problem.records[a].name, &problem.records[b].name);
    if a == b { x.clone() } else { format!("{x} … {y}") }
}

fn describe_runs(problem: &ReconcileProblem, what: &str, entries: &[Entry], quantity: &str) -> Option<String> {
    let sig: Vec<bool> = entries.iter().map(|e| e.z.abs() > SIGNIFICANT).collect();
    if !sig.iter().any(|s| *s) {
        return None;
    }
    let mut parts = Vec::new();
    let mut i = 0;
    while i < entries.len() {
        if !sig[i] {
            i += 1;
            continue;
        }
        let sign = entries[i].z.signum();
        let mut j = i;
        while j + 1 < entries.len() && sig[j + 1] && entries[j + 1].z.signum() == sign {
            j += 1;
        }
        let run = &entries[i..=j];
        let mean = run.iter().map(|e| e.rel_percent).sum::<f64>() / run.len() as f64;
        let zmax = run.iter().map(|e| e.z.abs()).fold(0.0, f64::max);
        parts.push(format!(
            "{}: model {} {:.1} % {} the measurement (up to {:.0}σ)",
            records_span(problem, run[0].record, run[run.len() - 1].record),
            quantity,
            mean.abs(),
            if mean < 0.0 { "below" } else { "above" },
            zmax
        ));
        i = j + 1;
    }
    let quiet: Vec<&Entry> = entries.iter().zip(&sig).filter(|(_, s)| !**s).map(|(e, _)| e).collect();
    let tail = if quiet.is_empty() {
        String::new()
    } else {
        let m = quiet.iter().map(|e| e.rel_percent.abs()).fold(0.0, f64::max);
        format!("; elsewhere within noise (|error| ≤ {m:.2} %)")
    };
    Some(format!("{what}: {}{tail}", parts.join("; ")))
}

/// Findings for a fitted model, most important first.
pub fn findings(
    problem: &ReconcileProblem,
    set: &FeatureSet,
    measured: &[RecordFeatures],
    fitted: &Fitted,
    eval: &Evaluator,
) -> Result<Vec<String>, ReconcileError> {
    let pred: Vec<Option<PredictedModes>> = eval.predict_with_damping(&fitted.fit.theta, &fitted.fit.matching)?;
    let matching = &fitted.fit.matching;
    let res = &fitted.residuals;
    let mut scored: Vec<(f64, String)> = Vec::new();
    let friction = fitted.layout.extension(&fitted.fit.theta, &problem.options).friction;
    let extra = |x: f64| friction.map_or(0.0, |fr| fr.at(x));

    // frequencies and FRF peaks, per matched model mode
    for (kind, label) in [
        (FeatureKind::Frequency, "frequency"),
        (FeatureKind::PeakAmplitude, "FRF peak"),
        (FeatureKind::ModalConstant, "modal constant"),
    ] {
        let mut modes: Vec<usize> = set
            .features
            .iter()
            .filter(|f| std::mem::discriminant(&f.kind) == std::mem::discriminant(&kind))
            .map(|f| matching[f.record][f.mode])
            .collect();
        modes.sort_unstable();
        modes.dedup();
        for j in modes {
            let mut entries = Vec::new();
            for (fi, f) in set.features.iter().enumerate() {
                if std::mem::discriminant(&f.kind) != std::mem::discriminant(&kind) || matching[f.record][f.mode] != j {
                    continue;
                }
                let Some(p) = pred[f.record].as_ref().filter(|p| !p.is_ghost(j)) else { continue };
                let rel = match kind {
                    FeatureKind::Frequency => 100.0 * (p.frequency_hz[j] / f.measured - 1.0),
                    _ => 100.0 * ((res[fi] * f.sigma).exp() - 1.0),
                };
                entries.push(Entry { record: f.record, rel_percent: rel, z: res[fi] });
            }
            entries.sort_by_key(|e| e.record);
            let worst = entries.iter().map(|e| e.z.abs()).fold(0.0, f64::max);
            let what = format!("mode {} {label}", j + 1);
            let quantity = match kind {
                FeatureKind::Frequency => "frequency",
                FeatureKind::ModalConstant => "modal constant",
                _ => "peak |H|",
            };
            if let Some(s) = describe_runs(problem, &what, &entries, quantity) {
                scored.push((worst, s));
            }
        }
    }

    // measured modes without a counterpart
    for (r, m) in measured.iter().enumerate() {
        let Some(p) = &pred[r] else { continue };
        for (i, mm) in m.modes.iter().enumerate() {
            let j = matching[r][i];
            if p.is_ghost(j) {
                scored.push((
                    1e6,
                    format!(
                        "{}: the measured mode at {:.1} Hz has no counterpart in the model (left unexplained: no model \
                         mode lies near it)",
                        problem.records[r].name, mm.frequency_hz
                    ),
                ));
                continue;
            }
            let ratio = p.frequency_hz[j] / mm.frequency_hz;
            if ratio.ln().abs() > 0.15 {
                scored.push((
                    1e6,
                    format!(
                        "{}: the measured mode at {:.1} Hz has no counterpart in the model (matched to model mode {} \
                         at {:.1} Hz)",
                        problem.records[r].name,
                        mm.frequency_hz,
                        j + 1,
                        p.frequency_hz[j]
                    ),
                ));
            }
        }
    }

    // damping level and decay envelope (time windows)
    let mut modes: Vec<usize> = set
        .features
        .iter()
        .filter(|f| matches!(f.kind, FeatureKind::Damping | FeatureKind::DampingLevel { .. }))
        .map(|f| matching[f.record][f.mode])
        .collect();
    modes.sort_unstable();
    modes.dedup();
    for j in modes {
        let mut level = Vec::new();
        let mut trends: Vec<(usize, f64, f64, f64)> = Vec::new(); // record, measured early/late, model, χ²/n
        for (r, m) in measured.iter().enumerate() {
            let Some(p) = &pred[r] else { continue };
            for (i, mm) in m.modes.iter().enumerate() {
                if matching[r][i] != j {
                    continue;
                }
                let idx: Vec<usize> = set
                    .features
                    .iter()
                    .enumerate()
                    .filter(|(_, f)| {
                        f.record == r
                            && f.mode == i
                            && matches!(f.kind, FeatureKind::Damping | FeatureKind::DampingLevel { .. })
                    })
                    .map(|(k, _)| k)
                    .collect();
                if idx.is_empty() {
                    continue;
                }
                let mean_res = idx.iter().map(|&k| res[k]).sum::<f64>() / idx.len() as f64;
                let mean_meas = idx.iter().map(|&k| set.features[k].measured).sum::<f64>() / idx.len() as f64;
                let z = mean_res * (idx.len() as f64).sqrt();
                level.push(Entry { record: r, rel_percent: 100.0 * (p.damping[j] / mean_meas - 1.0), z });
                let slope_z = set
                    .features
                    .iter()
                    .enumerate()
                    .find(|(_, f)| f.record == r && f.mode == i && matches!(f.kind, FeatureKind::DampingSlope { .. }))
                    .map(|(k, _)| res[k]);
                if let (true, Some(z)) = (mm.windows.len() >= 4, slope_z) {
                    let chi = z * z;
                    let first = &mm.windows[0];
                    let last = &mm.windows[mm.windows.len() - 1];
                    let w = 2.0 * std::f64::consts::PI * mm.frequency_hz;
                    let x = |a: f64| a / w.powi(m.response_order);
                    let model_ratio =
                        (p.damping[j] + extra(x(first.amplitude_si))) / (p.damping[j] + extra(x(last.amplitude_si)));
                    trends.push((r, first.damping_ratio / last.damping_ratio, model_ratio, chi));
                }
            }
        }
        if let Some(s) = describe_runs(problem, &format!("mode {} damping", j + 1), &level, "damping") {
            let worst = level.iter().map(|e| e.z.abs()).fold(0.0, f64::max);
            scored.push((worst, s));
        }
        let bad: Vec<&(usize, f64, f64, f64)> = trends.iter().filter(|t| t.3 > SIGNIFICANT * SIGNIFICANT).collect();
        if !bad.is_empty() {
            let lo = bad.iter().map(|t| t.1).fold(f64::INFINITY, f64::min);
            let hi = bad.iter().map(|t| t.1).fold(0.0, f64::max);
            let mlo = bad.iter().map(|t| t.2).fold(f64::INFINITY, f64::min);
            let mhi = bad.iter().map(|t| t.2).fold(0.0, f64::max);
            let names: Vec<&str> = bad.iter().map(|t| problem.records[t.0].name.as_str()).collect();
            scored.push((
                bad.iter().map(|t| t.3).fold(0.0, f64::max).sqrt(),
                format!(
                    "mode {} damping changes with amplitude during the decay in {} of {} records ({}): early/late \
                     ratio {} measured, {} in the model",
                    j + 1,
                    bad.len(),
                    trends.len(),
                    names.join(", "),
                    range_text(lo, hi),
                    range_text(mlo, mhi)
                ),
            ));
        }
    }
    scored.sort_by(|a, b| b.0.total_cmp(&a.0).then_with(|| a.1.cmp(&b.1)));
    Ok(scored.into_iter().map(|(_, s)| s).collect())
}

fn range_text(lo: f64, hi: f64) -> String {
    if (hi / lo - 1.0).abs() < 0.05 { format!("{:.2}", 0.5 * (lo + hi)) } else { format!("{lo:.2}–{hi:.2}") }
}
