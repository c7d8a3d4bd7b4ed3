//! The result of a reconciliation: where the mismatch is, the ranked candidates with their fitted parameters and
//! scores, the chosen explanation in plain words, predictions before/after per record and mode, what remains
//! unexplained, and the SVG plots.

use super::candidates::Candidate;

/// A fitted parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterEstimate {
    pub name: String,
    pub unit: &'static str,
    pub value: f64,
    /// Standard uncertainty from the fit Jacobian (Birge-inflated); `None` if the data do not identify it.
    pub std: Option<f64>,
    /// The value sits on its bound: the uncertainty is one-sided.
    pub at_bound: bool,
}

/// One model (the baseline, a candidate, or a pair) fitted and scored.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelScore {
    /// `baseline`, a candidate's name, or `a + b`.
    pub label: String,
    pub candidates: Vec<Candidate>,
    pub parameters: Vec<ParameterEstimate>,
    /// χ² of the fit on all records (normalised residuals).
    pub chi2: f64,
    pub n_features: usize,
    pub n_parameters: usize,
    /// √(χ²/n): RMS normalised residual of the fit.
    pub train_rms: f64,
    /// RMS normalised residual of the held-out predictions (`None` if no validation was possible).
    pub heldout_rms: Option<f64>,
    pub heldout_features: usize,
    /// Bayesian information criterion χ² + p ln n.
    pub bic: f64,
    /// Corrected Akaike criterion χ² + 2p + 2p(p+1)/(n − p − 1).
    pub aicc: f64,
    /// BIC of the reference (baseline, or the single a pair extends) minus this model's.
    pub delta_bic: f64,
    /// Held-out RMS of the reference over this model's, over all held-out features or over those this model moves by
    /// more than 1σ against the reference, the larger (`None`: nothing to compare); see
    /// [`super::select::heldout_gain`].
    pub heldout_gain: Option<f64>,
    /// How many held-out features the gain is measured on.
    pub heldout_gain_features: usize,
    /// The held-out normalised residuals (feature index, residual), for the gains of the models that extend this one.
    pub heldout_residuals: Vec<(usize, f64)>,
    /// Beats its reference beyond noise by the acceptance rule (and is plausible).
    pub accepted: bool,
    /// Why the fitted values are not a physical explanation (empty: plausible); an implausible model is never
    /// accepted.
    pub implausible: Vec<String>,
    /// BIC(baseline) − BIC(this model) and held-out gain over the baseline (for pairs, against the baseline rather than
    /// the single they extend); used by the ambiguity rule.
    pub delta_bic_vs_baseline: f64,
    pub heldout_gain_vs_baseline: Option<f64>,
    /// χ² and the held-out error are what the measurement noise explains.
    pub consistent_with_noise: bool,
    /// The fitted physics in words.
    pub explanation: String,
    /// LM evaluations spent (fits and validation folds).
    pub evaluations: usize,
}

/// A candidate that does not apply to this problem, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct NotApplicable {
    pub candidate: Candidate,
    pub reason: String,
}

/// A candidate whose fit failed (reported, never hidden).
#[derive(Debug, Clone, PartialEq)]
pub struct FailedFit {
    pub label: String,
    pub reason: String,
}

/// One feature's residual under the baseline and the chosen model (the residual map: per record, mode, kind,
/// frequency band and time window).
#[derive(Debug, Clone, PartialEq)]
pub struct ResidualCell {
    pub record: String,
    /// 1-based index of the measured mode in its record.
    pub mode: usize,
    /// 1-based model mode it was matched to (baseline).
    pub model_mode: usize,
    /// `frequency`, `damping`, `damping_window`, `peak_amplitude`.
    pub kind: &'static str,
    /// Time window index for `damping_window`.
    pub window: Option<usize>,
    pub frequency_hz: f64,
    pub measured: f64,
    pub sigma: f64,
    pub baseline: f64,
    pub after: f64,
    pub residual_baseline: f64,
    pub residual_after: f64,
}

/// Measured and predicted values of one measured mode.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeComparison {
    pub record: String,
    pub mode: usize,
    pub measured_hz: f64,
    /// σ used in the fit (reported uncertainty with the floor).
    pub measured_sigma_hz: f64,
    pub baseline_hz: f64,
    pub after_hz: f64,
    pub measured_damping: Option<f64>,
    pub baseline_damping: f64,
    pub after_damping: f64,
    pub measured_peak_m_n: Option<f64>,
    pub baseline_peak_m_n: f64,
    pub after_peak_m_n: f64,
}

/// A record as measured.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordSummary {
    pub name: String,
    pub overhang_m: f64,
    pub modes_measured: usize,
    pub analysis_warnings: Vec<String>,
    /// Spectral peaks not used as modes (no valid frequency estimate, or no decaying response) [Hz].
    pub rejected_peaks_hz: Vec<f64>,
}

/// A record left out of the reconciliation, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct SkippedRecord {
    pub name: String,
    pub reason: String,
}

/// An SVG plot.
#[derive(Debug, Clone, PartialEq)]
pub struct Plot {
    pub name: String,
    pub svg: String,
}

/// The reconciliation report.
#[derive(Debug, Clone, PartialEq)]
pub struct ReconcileReport {
    pub records: Vec<RecordSummary>,
    /// The validation split in words.
    pub validation: String,
    /// The acceptance rule in words.
    pub rule: String,
    /// Where the baseline fails, in words.
    pub findings: Vec<String>,
    pub baseline: ModelScore,
    /// Every fitted candidate and pair, best (lowest BIC) first.
    pub ranked: Vec<ModelScore>,
    pub not_applicable: Vec<NotApplicable>,
    pub failed: Vec<FailedFit>,
    /// The accepted explanation (empty: no missing physics found).
    pub chosen: Vec<Candidate>,
    /// The conclusion in plain words.
    pub verdict: String,
    /// What remains unexplained after the chosen model, in words.
    pub unexplained: Vec<String>,
    pub comparisons: Vec<ModeComparison>,
    pub residual_map: Vec<ResidualCell>,
    pub plots: Vec<Plot>,
    /// Per fitted candidate: does its physics move the model toward the measurements where the baseline misses?
    pub direction_checks: Vec<super::direction::DirectionCheck>,
    /// Total forward-model evaluations.
    pub evaluations: usize,
    /// Records that could not be used (analysis failed, double hit, saturated sensor …), with the reason.
    pub skipped: Vec<SkippedRecord>,
    /// Other explanations the data cannot tell from the chosen one (the ambiguity rule in `rule`).
    pub ambiguous_with: Vec<Vec<Candidate>>,
    /// The measurement that would best tell the chosen explanation from its alternatives, in words.
    pub discriminating_measurement: Option<String>,
    /// Agreement of the records of each configuration (several hits of one set-up), in words.
    pub configuration_notes: Vec<String>,
}

impl ReconcileReport {
    /// The chosen model's score (the baseline when nothing was accepted).
    pub fn chosen_score(&self) -> &ModelScore {
        self.ranked.iter().find(|m| !self.chosen.is_empty() && m.candidates == self.chosen).unwrap_or(&self.baseline)
    }
}
