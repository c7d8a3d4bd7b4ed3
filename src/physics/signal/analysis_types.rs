//! Options and result types of `analyze_recording`: what can be asked for (with documented
//! defaults) and what comes back per mode (frequency with uncertainty, damping by method,
//! amplitude, stiffness, amplitude dependence), plus warnings and plotting arrays.
//!
//! Kept apart from the algorithms so the service layer can depend on the shapes alone.

use super::amplitude::{AmplitudeDependence, AmplitudeDependenceOptions};
use super::damping::{DampingEstimate, IsolationOptions};
use super::spectrum::SpectrumWindow;
use super::stiffness::StiffnessEstimate;
use super::types::{Warning, WarningCode};

/// Which analysis to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AnalysisKind {
    /// Impact if a force channel exists, else free decay (FRF data: FRF analysis).
    Auto,
    Impact,
    FreeDecay,
    Cutting,
    /// Set in results for FRF recordings.
    Frf,
}

/// Exponential window policy for impact tests.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ExponentialWindow {
    Off,
    /// Only if the response's last 5 % still exceeds 1 % of its peak; then the window falls to
    /// `end_value` at the record end.
    Auto {
        end_value: f64,
    },
    TimeConstant {
        tau_s: f64,
    },
}

/// Analysis options. Defaults are listed per field.
#[derive(Debug, Clone, PartialEq)]
pub struct AnalysisOptions {
    /// Default `Auto`.
    pub kind: AnalysisKind,
    /// Search range for modes; default `None` = [5 × resolution, 0.4 × fs].
    pub frequency_range_hz: Option<(f64, f64)>,
    /// Most prominent peaks kept; default 5.
    pub max_modes: usize,
    /// Default 10 dB.
    pub min_prominence_db: f64,
    /// Default `None` = 3 × resolution.
    pub min_mode_separation_hz: Option<f64>,
    /// Window for free-decay spectra; default `None` (see `spectrum.rs`).
    pub spectrum_window: SpectrumWindow,
    /// Default 4.
    pub zero_pad_factor: usize,
    /// Error instead of a free-decay analysis when no force channel exists (H1 requested);
    /// default false.
    pub require_force: bool,
    /// Onset threshold as a fraction of the peak; default 0.05.
    pub trigger_fraction: f64,
    /// Pulses above this fraction of the largest are separate hits; default 0.5.
    pub hit_threshold_fraction: f64,
    /// Hits closer than this are one hit; default 0.2 s.
    pub min_hit_spacing_s: f64,
    /// Second pulse above this fraction of the first → `DoubleHit`; default 0.1.
    pub double_hit_fraction: f64,
    /// Default 1 ms.
    pub min_pretrigger_s: f64,
    /// Default true.
    pub force_window: bool,
    /// Default `Auto { end_value: 0.01 }`.
    pub exponential_window: ExponentialWindow,
    /// `LowCoherence` below this at a mode; default 0.9.
    pub min_coherence: f64,
    /// Default 5 bins.
    pub half_power_min_bins: f64,
    pub isolation: IsolationOptions,
    pub amplitude_dependence: AmplitudeDependenceOptions,
    /// Default true.
    pub parametric_fit: bool,
    /// Thesis threshold; default 100 m/s².
    pub cutting_threshold_rms_m_s2: f64,
    /// Default 2000.
    pub max_plot_points: usize,
    /// Family-wise probability that pure noise yields a mode in one record (impact records); default 1e-3. The
    /// detection test is in `noise.rs` / `modal_id.rs`.
    pub false_alarm_rate: f64,
    /// Flat run length counted as clipping; default 3 samples.
    pub clipping_min_run: usize,
}

impl Default for AnalysisOptions {
    fn default() -> Self {
        Self {
            kind: AnalysisKind::Auto,
            frequency_range_hz: None,
            max_modes: 5,
            min_prominence_db: 10.0,
            min_mode_separation_hz: None,
            spectrum_window: SpectrumWindow::None,
            zero_pad_factor: 4,
            require_force: false,
            trigger_fraction: 0.05,
            hit_threshold_fraction: 0.5,
            min_hit_spacing_s: 0.2,
            double_hit_fraction: 0.1,
            min_pretrigger_s: 1e-3,
            force_window: true,
            exponential_window: ExponentialWindow::Auto { end_value: 0.01 },
            min_coherence: 0.9,
            half_power_min_bins: 5.0,
            isolation: IsolationOptions::default(),
            amplitude_dependence: AmplitudeDependenceOptions::default(),
            parametric_fit: true,
            cutting_threshold_rms_m_s2: 100.0,
            max_plot_points: 2000,
            false_alarm_rate: 1e-3,
            clipping_min_run: 3,
        }
    }
}

/// A value with standard uncertainty and validity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    pub value: f64,
    pub std_uncertainty: f64,
    pub valid: bool,
}

/// Damping ratio of one mode by each method (`None` = not applicable / failed, see warnings).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DampingByMethod {
    pub log_decrement: Option<DampingEstimate>,
    pub half_power: Option<DampingEstimate>,
    pub hilbert_envelope: Option<DampingEstimate>,
    pub parametric: Option<DampingEstimate>,
    /// Rational-fraction fit of H1 (impact records; corrected for the exponential window), see `rational_fit.rs`.
    pub modal_fit: Option<DampingEstimate>,
}

impl DampingByMethod {
    /// Preferred valid value: the H1 modal fit, parametric, Hilbert, log decrement, half-power.
    pub fn best(&self) -> Option<&DampingEstimate> {
        [&self.modal_fit, &self.parametric, &self.hilbert_envelope, &self.log_decrement, &self.half_power]
            .into_iter()
            .flatten()
            .find(|d| d.valid)
    }
}

/// One identified mode.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeResult {
    /// Undamped natural frequency (parametric fit, else envelope/phase fit, else spectrum).
    pub frequency_hz: Estimate,
    /// Interpolated spectral / FRF peak.
    pub peak_frequency_hz: f64,
    pub prominence_db: f64,
    pub damping: DampingByMethod,
    /// Free decay: envelope at the onset (SI response unit); FRF: |receptance| peak (m/N).
    pub amplitude: f64,
    pub amplitude_unit: &'static str,
    pub coherence_at_peak: Option<f64>,
    pub stiffness: Option<StiffnessEstimate>,
    pub amplitude_dependence: Option<AmplitudeDependence>,
    /// Impact records: the fitted modal constant and how the line was detected.
    pub identification: Option<ModeIdentification>,
}

/// How an impact record's mode was identified (see `modal_id.rs`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeIdentification {
    /// Modal constant r = φ(sensor)·φ(hit) of the receptance, complex [1/kg]: real for a real normal mode once the
    /// declared chain is divided out.
    pub modal_constant_re: f64,
    pub modal_constant_im: f64,
    /// Standard uncertainty of |r| relative to |r|.
    pub modal_constant_rel_std: f64,
    /// Phase of the receptance at the identified natural frequency [rad] (−π/2 for an isolated real mode with r > 0).
    pub receptance_phase_rad: f64,
    /// Detection statistic z of the line (noise-normalised residual power) and the threshold it passed.
    pub statistic: f64,
    pub threshold: f64,
    /// The mode's own receptance peak over the H1 noise at its frequency.
    pub peak_snr: f64,
}

/// A spectral line at an integer multiple of a mode: a sign of nonlinearity (clipping, contact, rattling), not a mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Harmonic {
    pub frequency_hz: f64,
    /// Index (in `modes`) of the mode it is a harmonic of, and the multiple.
    pub of_mode: usize,
    pub order: u32,
    /// Its modal-constant magnitude relative to the parent's.
    pub relative_level: f64,
}

/// A significant line that was not accepted as a mode, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct RejectedLine {
    pub frequency_hz: f64,
    pub reason: String,
}

/// The detection test of an impact analysis, as applied.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectionSummary {
    pub false_alarm_rate: f64,
    /// Threshold on z and the number of frequency bins it was applied to.
    pub threshold: f64,
    pub bins_searched: usize,
    /// Search band [Hz].
    pub band_hz: (f64, f64),
    /// RMS of the response channel's measured noise floor (SI).
    pub noise_rms: f64,
    /// Largest z left unexplained by the modes found.
    pub final_max_statistic: f64,
}

/// Agreement of the hits of one record (several hits): per mode the largest frequency and damping differences between
/// single-hit fits, in standard uncertainties.
#[derive(Debug, Clone, PartialEq)]
pub struct HitConsistency {
    pub hits: usize,
    /// Per mode: (frequency spread / σ, damping spread / σ, damping of each hit).
    pub modes: Vec<(f64, f64, Vec<f64>)>,
    pub consistent: bool,
}

/// Arrays for plotting, at most `max_plot_points` long (peak-preserving decimation).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlotData {
    pub frequency_hz: Vec<f64>,
    pub magnitude: Vec<f64>,
    pub magnitude_unit: String,
    pub phase_rad: Option<Vec<f64>>,
    pub coherence: Option<Vec<f64>>,
}

/// Cutting verdict (arrays are in `plot`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CuttingSummary {
    pub accel_rms_m_s2: f64,
    pub dominant_frequency_hz: f64,
    pub threshold_rms_m_s2: f64,
    pub stable: bool,
}

/// Result of [`analyze_recording`].
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingAnalysis {
    pub name: String,
    pub kind: AnalysisKind,
    pub modes: Vec<ModeResult>,
    pub warnings: Vec<Warning>,
    pub plot: PlotData,
    pub hits: usize,
    pub sample_rate_hz: Option<f64>,
    /// Start of the analysed part (after clipping, at the onset), s.
    pub analysis_start_s: Option<f64>,
    pub exponential_tau_s: Option<f64>,
    pub cutting: Option<CuttingSummary>,
    /// Impact records: lines at integer multiples of a mode (not modes).
    pub harmonics: Vec<Harmonic>,
    /// Impact records: significant lines not accepted as modes.
    pub rejected_lines: Vec<RejectedLine>,
    pub detection: Option<DetectionSummary>,
    pub hit_consistency: Option<HitConsistency>,
    /// Peak force of each hit [N] (impact records).
    pub hit_peaks_n: Vec<f64>,
}

impl RecordingAnalysis {
    pub(crate) fn new(name: &str, kind: AnalysisKind) -> Self {
        Self {
            name: name.to_string(),
            kind,
            modes: Vec::new(),
            warnings: Vec::new(),
            plot: PlotData::default(),
            hits: 0,
            sample_rate_hz: None,
            analysis_start_s: None,
            exponential_tau_s: None,
            cutting: None,
            harmonics: Vec::new(),
            rejected_lines: Vec::new(),
            detection: None,
            hit_consistency: None,
            hit_peaks_n: Vec::new(),
        }
    }

    /// True if any warning has `code`.
    pub fn has_warning(&self, code: WarningCode) -> bool {
        self.warnings.iter().any(|w| w.code == code)
    }
}
