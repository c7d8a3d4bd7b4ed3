//! Step 6, *report*: predicted vs measured before (calibrated baseline) and after (chosen model) per record and
//! mode, the residual map, record summaries, and the data behind the SVG plots ([`super::plots`]).

use super::ReconcileError;
use super::candidates::Candidate;
use super::context::Fitted;
use super::features::{FeatureKind, FeatureSet, RecordFeatures};
use super::forward::{Evaluator, PredictedModes};
use super::plots::{self, DampingPoint, FrequencyPoint, FrfOverlay};
use super::problem::ReconcileProblem;
use super::report::{ModeComparison, Plot, RecordSummary, ResidualCell};

fn prediction_of(eval: &Evaluator, f: &Fitted) -> Result<Vec<PredictedModes>, ReconcileError> {
    eval.predict(&f.fit.theta)?
        .into_iter()
        .map(|p| p.ok_or_else(|| ReconcileError::Numerical("a record was not solved".into())))
        .collect()
}

/// What a report shows beside its verdict: per-record summaries, measured against modelled modes, the residual map
/// and the plots.
pub struct Presentation {
    pub records: Vec<RecordSummary>,
    pub comparisons: Vec<ModeComparison>,
    pub residual_map: Vec<ResidualCell>,
    pub plots: Vec<Plot>,
}

/// The presentation of a baseline and the model after the `chosen` explanation (the baseline again when none).
pub fn present(
    chosen: &[Candidate],
    problem: &ReconcileProblem,
    set: &FeatureSet,
    measured: &[RecordFeatures],
    (base, base_eval): (&Fitted, &Evaluator),
    (after, after_eval): (&Fitted, &Evaluator),
) -> Result<Presentation, ReconcileError> {
    let mut out =
        Presentation { records: Vec::new(), comparisons: Vec::new(), residual_map: Vec::new(), plots: Vec::new() };
    let pb = prediction_of(base_eval, base)?;
    let pa = prediction_of(after_eval, after)?;
    let (mb, ma) = (&base.fit.matching, &after.fit.matching);
    let all: Vec<usize> = (0..set.len()).collect();
    let values_b = base_eval.model_values(&base.fit.theta, mb, &all)?;
    let values_a = after_eval.model_values(&after.fit.theta, ma, &all)?;
    for (r, rec) in problem.records.iter().enumerate() {
        out.records.push(RecordSummary {
            name: rec.name.clone(),
            overhang_m: rec.bar.bar.overhang_m,
            modes_measured: measured[r].modes.len(),
            analysis_warnings: measured[r]
                .analysis
                .as_ref()
                .map(|a| a.warnings.iter().map(|w| w.to_string()).collect())
                .unwrap_or_default(),
            rejected_peaks_hz: measured[r].rejected_peaks_hz.clone(),
        });
        for (i, m) in measured[r].modes.iter().enumerate() {
            let (jb, ja) = (mb[r][i], ma[r][i]);
            let sigma = set
                .features
                .iter()
                .find(|f| f.record == r && f.mode == i && f.kind == FeatureKind::Frequency)
                .map_or(m.frequency_std_hz, |f| f.sigma);
            out.comparisons.push(ModeComparison {
                record: rec.name.clone(),
                mode: i + 1,
                measured_hz: m.frequency_hz,
                measured_sigma_hz: sigma,
                baseline_hz: pb[r].frequency_hz[jb],
                after_hz: pa[r].frequency_hz[ja],
                measured_damping: m.damping.map(|d| d.0),
                baseline_damping: pb[r].damping[jb],
                after_damping: pa[r].damping[ja],
                measured_peak_m_n: m.peak_receptance_m_n,
                baseline_peak_m_n: base_eval.peak_receptance(&pb[r], &mb[r], r, jb),
                after_peak_m_n: after_eval.peak_receptance(&pa[r], &ma[r], r, ja),
            });
        }
    }
    for (fi, f) in set.features.iter().enumerate() {
        let jb = mb[f.record][f.mode];
        let exp = matches!(f.kind, FeatureKind::PeakAmplitude | FeatureKind::ModalConstant);
        let shown = |v: f64| if exp { v.exp() } else { v };
        let (kind, window, measured_value) = match f.kind {
            FeatureKind::Frequency => ("frequency", None, f.measured),
            FeatureKind::Damping => ("damping", None, f.measured),
            FeatureKind::DampingLevel { .. } => ("damping_level", None, f.measured),
            FeatureKind::DampingSlope { .. } => ("damping_slope_per_m", None, f.measured),
            FeatureKind::PeakAmplitude => ("peak_amplitude", None, f.measured.exp()),
            FeatureKind::ModalConstant => ("modal_constant", None, f.measured.exp()),
            FeatureKind::ModalPhase => ("modal_phase_rad", None, f.measured),
        };
        out.residual_map.push(ResidualCell {
            record: problem.records[f.record].name.clone(),
            mode: f.mode + 1,
            model_mode: jb + 1,
            kind,
            window,
            frequency_hz: measured[f.record].modes[f.mode].frequency_hz,
            measured: measured_value,
            sigma: f.sigma,
            baseline: shown(values_b[fi]),
            after: shown(values_a[fi]),
            residual_baseline: base.residuals[fi],
            residual_after: after.residuals[fi],
        });
    }
    out.plots =
        make_plots(chosen, &out.comparisons, problem, measured, (&pb, base_eval, base), (&pa, after_eval, after))?;
    Ok(out)
}

type Side<'a> = (&'a [PredictedModes], &'a Evaluator<'a>, &'a Fitted);

fn make_plots(
    chosen: &[Candidate],
    comparisons: &[ModeComparison],
    problem: &ReconcileProblem,
    measured: &[RecordFeatures],
    (pb, eb, fb): Side,
    (pa, ea, fa): Side,
) -> Result<Vec<Plot>, ReconcileError> {
    let overhangs: Vec<f64> = problem.records.iter().map(|r| r.bar.bar.overhang_m).collect();
    let distinct = overhangs.windows(2).all(|w| w[0] != w[1]);
    let (x, x_label): (Vec<f64>, &str) = if distinct && problem.records.len() > 1 {
        (overhangs.iter().map(|o| o * 1e3).collect(), "overhang [mm]")
    } else {
        ((0..problem.records.len()).map(|i| (i + 1) as f64).collect(), "record number [–]")
    };
    let after_label = if chosen.is_empty() {
        "after (no physics accepted)".to_string()
    } else {
        format!("after: {}", chosen.iter().map(|c| c.name()).collect::<Vec<_>>().join(" + "))
    };
    let mut points = Vec::new();
    for c in comparisons {
        let r = problem.records.iter().position(|x| x.name == c.record).unwrap_or(0);
        points.push(FrequencyPoint {
            x: x[r],
            model_mode: fb.fit.matching[r][c.mode - 1] + 1,
            measured_hz: c.measured_hz,
            sigma_hz: c.measured_sigma_hz,
            baseline_hz: c.baseline_hz,
            after_hz: c.after_hz,
        });
    }
    let mut out = vec![
        Plot {
            name: "frequency_vs_record".into(),
            svg: plots::frequencies(&points, x_label, &after_label).map_err(ReconcileError::Plot)?,
        },
        Plot {
            name: "frequency_error_vs_record".into(),
            svg: plots::frequency_errors(&points, x_label, &after_label).map_err(ReconcileError::Plot)?,
        },
    ];
    // FRF overlays for records whose analysis carries a receptance
    for (r, m) in measured.iter().enumerate() {
        let Some(a) = &m.analysis else { continue };
        if a.plot.magnitude_unit != "m/N" || a.plot.frequency_hz.len() < 8 {
            continue;
        }
        let f: Vec<f64> = a.plot.frequency_hz.iter().copied().filter(|f| *f > 0.0).collect();
        let skip = a.plot.frequency_hz.len() - f.len();
        let meas: Vec<f64> = a.plot.magnitude[skip..].to_vec();
        let overlay = FrfOverlay {
            record: problem.records[r].name.clone(),
            baseline: f.iter().map(|&x| eb.receptance(&fb.fit.theta, &pb[r], x)).collect(),
            after: f.iter().map(|&x| ea.receptance(&fa.fit.theta, &pa[r], x)).collect(),
            frequency_hz: f,
            measured: meas,
        };
        out.push(Plot {
            name: format!("frf_{}", sanitize(&problem.records[r].name)),
            svg: plots::frf(&overlay, &after_label).map_err(ReconcileError::Plot)?,
        });
    }
    // damping over the decay (mode 1 windows of every record)
    let friction = fa.layout.extension(&fa.fit.theta, &problem.options).friction;
    let mut dpts = Vec::new();
    for (r, m) in measured.iter().enumerate() {
        if let Some(mm) = m.modes.first() {
            let w = 2.0 * std::f64::consts::PI * mm.frequency_hz;
            for win in &mm.windows {
                let xd = win.amplitude_si / w.powi(m.response_order);
                let j = fa.fit.matching[r][0];
                // a modal-force friction is a decrement only at one mode of one overhang
                let added = friction.map_or(0.0, |fr| {
                    fr.for_mode(j, pa[r].sensor_shape[j], 2.0 * std::f64::consts::PI * pa[r].frequency_hz[j]).at(xd)
                });
                dpts.push(DampingPoint {
                    record: problem.records[r].name.clone(),
                    displacement_m: xd,
                    measured: win.damping_ratio,
                    sigma: win.std,
                    baseline: pb[r].damping[fb.fit.matching[r][0]],
                    after: pa[r].damping[j] + added,
                });
            }
        }
    }
    if !dpts.is_empty() {
        out.push(Plot {
            name: "damping_vs_amplitude_mode1".into(),
            svg: plots::damping(&dpts, &after_label).map_err(ReconcileError::Plot)?,
        });
    }
    Ok(out)
}

fn sanitize(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_lowercase() } else { '_' }).collect()
}
