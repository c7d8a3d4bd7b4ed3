//! The result document of the `reconcile` job (verdict, ranked models, comparisons, residual map, plots,
//! direction checks) and its conversion from the report. Separate from the request document in
//! [`super::reconcile`] (baseline, records, merge-patch overrides, recordings): a result names no request type.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::jobs::reconcile::ReconcileOutput;
use crate::physics::reconcile::report::{ModelScore, ReconcileReport};

/// A fitted parameter.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct ParameterDoc {
    pub name: String,
    pub unit: String,
    pub value: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub std: Option<f64>,
    pub at_bound: bool,
}

/// A fitted and scored model.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct ModelScoreDoc {
    pub label: String,
    pub candidates: Vec<String>,
    pub parameters: Vec<ParameterDoc>,
    pub chi2: f64,
    pub n_features: usize,
    pub n_parameters: usize,
    pub train_rms: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub heldout_rms: Option<f64>,
    pub heldout_features: usize,
    pub bic: f64,
    pub aicc: Option<f64>,
    pub delta_bic: f64,
    /// Held-out RMS of the reference over this model's, the larger over all held-out features and over those this
    /// model moves by more than 1σ against the reference; `heldout_gain_features` says over how many.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub heldout_gain: Option<f64>,
    pub heldout_gain_features: usize,
    pub accepted: bool,
    /// Why the fitted values are not a physical explanation (empty: plausible); an implausible model is never
    /// accepted.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub implausible: Vec<String>,
    /// Against the baseline (for pairs `delta_bic`/`heldout_gain` are against the single they extend).
    pub delta_bic_vs_baseline: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub heldout_gain_vs_baseline: Option<f64>,
    pub consistent_with_noise: bool,
    pub explanation: String,
    pub modal_solves: usize,
}

impl From<&ModelScore> for ModelScoreDoc {
    fn from(s: &ModelScore) -> Self {
        ModelScoreDoc {
            label: s.label.clone(),
            candidates: s.candidates.iter().map(|c| c.name().to_string()).collect(),
            parameters: s
                .parameters
                .iter()
                .map(|p| ParameterDoc {
                    name: p.name.clone(),
                    unit: p.unit.to_string(),
                    value: p.value,
                    std: p.std,
                    at_bound: p.at_bound,
                })
                .collect(),
            chi2: s.chi2,
            n_features: s.n_features,
            n_parameters: s.n_parameters,
            train_rms: s.train_rms,
            heldout_rms: s.heldout_rms,
            heldout_features: s.heldout_features,
            bic: s.bic,
            aicc: s.aicc.is_finite().then_some(s.aicc),
            delta_bic: s.delta_bic,
            heldout_gain: s.heldout_gain,
            heldout_gain_features: s.heldout_gain_features,
            accepted: s.accepted,
            implausible: s.implausible.clone(),
            delta_bic_vs_baseline: s.delta_bic_vs_baseline,
            heldout_gain_vs_baseline: s.heldout_gain_vs_baseline,
            consistent_with_noise: s.consistent_with_noise,
            explanation: s.explanation.clone(),
            modal_solves: s.evaluations,
        }
    }
}

/// Measured vs predicted, one measured mode of one record.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct ComparisonDoc {
    pub record: String,
    pub mode: usize,
    pub measured_hz: f64,
    pub measured_sigma_hz: f64,
    pub baseline_hz: f64,
    pub after_hz: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub measured_damping: Option<f64>,
    pub baseline_damping: f64,
    pub after_damping: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub measured_peak_m_n: Option<f64>,
    pub baseline_peak_m_n: f64,
    pub after_peak_m_n: f64,
}

/// One residual of the residual map.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct ResidualDoc {
    pub record: String,
    pub mode: usize,
    pub model_mode: usize,
    pub kind: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub window: Option<usize>,
    pub frequency_hz: f64,
    pub measured: f64,
    pub sigma: f64,
    pub baseline: f64,
    pub after: f64,
    pub residual_baseline: f64,
    pub residual_after: f64,
}

/// A record as measured.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct RecordSummaryDoc {
    pub name: String,
    pub overhang_m: f64,
    pub modes_measured: usize,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub analysis_warnings: Vec<String>,
    /// Spectral peaks not used as modes (no decay, no valid frequency) [Hz].
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rejected_peaks_hz: Vec<f64>,
}

/// A candidate that does not apply, or a fit that failed.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct SkippedDoc {
    pub label: String,
    pub reason: String,
}

/// Does a candidate's physics move the calibrated model toward the measurements where it misses?
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct DirectionCheckDoc {
    pub candidate: String,
    /// `supports`, `contradicts`, `mixed` or `no_effect`.
    pub direction: String,
    /// Against the baseline as given: Σ −sign(r)·Δ / Σ |Δ| over its misfit frequencies, in [−1, 1].
    pub score_as_given: f64,
    /// Against the calibrated baseline, re-calibration projected out: cos(−r, Δ⊥), in [−1, 1].
    pub score_recalibrated: f64,
    pub toward: usize,
    pub away: usize,
    pub text: String,
}

/// Result of a `reconcile` job.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct ReconcileResultDoc {
    pub verdict: String,
    pub chosen: Vec<String>,
    /// Other explanations the data cannot tell from `chosen` (each a list of candidate names): the answer is "chosen
    /// or one of these".
    pub ambiguous_with: Vec<Vec<String>>,
    /// The measurement that would best tell `chosen` from `ambiguous_with`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub discriminating_measurement: Option<String>,
    /// Records left out (analysis failed, double hit, saturated sensor …) with the reason.
    pub skipped: Vec<SkippedDoc>,
    /// How the records of each configuration (repeat hits of one set-up) agree.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub configuration_notes: Vec<String>,
    pub findings: Vec<String>,
    pub unexplained: Vec<String>,
    pub validation: String,
    pub rule: String,
    pub baseline: ModelScoreDoc,
    pub ranked: Vec<ModelScoreDoc>,
    pub not_applicable: Vec<SkippedDoc>,
    pub failed: Vec<SkippedDoc>,
    pub records: Vec<RecordSummaryDoc>,
    pub comparisons: Vec<ComparisonDoc>,
    pub residual_map: Vec<ResidualDoc>,
    /// SVG plots by short name (`before_after_frequencies`, ...): the CLI writes each to `<name>.svg`, the service
    /// serves them as `image/svg+xml`.
    pub plots: std::collections::BTreeMap<String, String>,
    pub direction_checks: Vec<DirectionCheckDoc>,
    pub modal_solves: usize,
    pub solver_version: String,
}

impl From<&ReconcileReport> for ReconcileResultDoc {
    fn from(r: &ReconcileReport) -> Self {
        ReconcileResultDoc {
            verdict: r.verdict.clone(),
            chosen: r.chosen.iter().map(|c| c.name().to_string()).collect(),
            ambiguous_with: r
                .ambiguous_with
                .iter()
                .map(|cs| cs.iter().map(|c| c.name().to_string()).collect())
                .collect(),
            discriminating_measurement: r.discriminating_measurement.clone(),
            skipped: r.skipped.iter().map(|s| SkippedDoc { label: s.name.clone(), reason: s.reason.clone() }).collect(),
            configuration_notes: r.configuration_notes.clone(),
            findings: r.findings.clone(),
            unexplained: r.unexplained.clone(),
            validation: r.validation.clone(),
            rule: r.rule.clone(),
            baseline: (&r.baseline).into(),
            ranked: r.ranked.iter().map(Into::into).collect(),
            not_applicable: r
                .not_applicable
                .iter()
                .map(|n| SkippedDoc { label: n.candidate.name().into(), reason: n.reason.clone() })
                .collect(),
            failed: r.failed.iter().map(|f| SkippedDoc { label: f.label.clone(), reason: f.reason.clone() }).collect(),
            records: r
                .records
                .iter()
                .map(|x| RecordSummaryDoc {
                    name: x.name.clone(),
                    overhang_m: x.overhang_m,
                    modes_measured: x.modes_measured,
                    analysis_warnings: x.analysis_warnings.clone(),
                    rejected_peaks_hz: x.rejected_peaks_hz.clone(),
                })
                .collect(),
            comparisons: r
                .comparisons
                .iter()
                .map(|c| ComparisonDoc {
                    record: c.record.clone(),
                    mode: c.mode,
                    measured_hz: c.measured_hz,
                    measured_sigma_hz: c.measured_sigma_hz,
                    baseline_hz: c.baseline_hz,
                    after_hz: c.after_hz,
                    measured_damping: c.measured_damping,
                    baseline_damping: c.baseline_damping,
                    after_damping: c.after_damping,
                    measured_peak_m_n: c.measured_peak_m_n,
                    baseline_peak_m_n: c.baseline_peak_m_n,
                    after_peak_m_n: c.after_peak_m_n,
                })
                .collect(),
            residual_map: r
                .residual_map
                .iter()
                .map(|c| ResidualDoc {
                    record: c.record.clone(),
                    mode: c.mode,
                    model_mode: c.model_mode,
                    kind: c.kind.to_string(),
                    window: c.window,
                    frequency_hz: c.frequency_hz,
                    measured: c.measured,
                    sigma: c.sigma,
                    baseline: c.baseline,
                    after: c.after,
                    residual_baseline: c.residual_baseline,
                    residual_after: c.residual_after,
                })
                .collect(),
            plots: r.plots.iter().map(|p| (p.name.clone(), p.svg.clone())).collect(),
            direction_checks: r
                .direction_checks
                .iter()
                .map(|d| DirectionCheckDoc {
                    candidate: d.candidate.name().into(),
                    direction: d.direction.name().into(),
                    score_as_given: d.score_as_given,
                    score_recalibrated: d.score_recalibrated,
                    toward: d.toward,
                    away: d.away,
                    text: d.text.clone(),
                })
                .collect(),
            modal_solves: r.evaluations,
            solver_version: crate::jobs::SOLVER_VERSION.into(),
        }
    }
}

impl From<&ReconcileOutput> for ReconcileResultDoc {
    fn from(o: &ReconcileOutput) -> Self {
        (&o.report).into()
    }
}
