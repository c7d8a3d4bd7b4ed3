//! The `recording_analysis` job document (a recording-set manifest: bar/clamp as the user knows them, and per
//! recording the file, format, channel map with units, sampling, positions and notes) and its result.
//!
//! Files are references: the CLI resolves them relative to the job file; the service resolves upload ids (content
//! hashes, `POST /v1/uploads`). Resolution goes through [`FileResolver`], so the conversion stays pure.

use serde::{Deserialize, Serialize};
use serde_json::Value;
use utoipa::ToSchema;

use super::DtoError;
use crate::documents::manifest::{OptionsDto, RecordingDto, parse_manifest};
use crate::formats::FormatError;
use crate::formats::read::{ReadOptions, read_recording};
use crate::jobs::recordings::{ReadRecording, RecordingAnalysisJob, RecordingAnalysisOutput};
use crate::physics::signal::{AnalysisKind, RecordingAnalysis, Warning, WarningCode};

/// Reads the bytes behind a manifest's `file` reference.
pub trait FileResolver {
    fn read(&self, file: &str) -> Result<Vec<u8>, String>;
}

/// A resolver for documents that must not reference files (the plain `TryFrom` path).
pub struct NoFiles;
impl FileResolver for NoFiles {
    fn read(&self, file: &str) -> Result<Vec<u8>, String> {
        Err(format!(
            "cannot read '{file}' here: recording files are resolved by the CLI (paths relative to the job file) or the \
             service (upload ids from POST /v1/uploads)"
        ))
    }
}

/// Resolves paths relative to a directory (the CLI).
pub struct DirResolver(pub std::path::PathBuf);
impl FileResolver for DirResolver {
    fn read(&self, file: &str) -> Result<Vec<u8>, String> {
        let p = self.0.join(file);
        crate::formats::read_path(&p).map_err(|e| format!("{}: {e}", p.display()))
    }
}

/// `{"kind": "recording_analysis", ...}`: the recording-set manifest (see README for every field).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"recordings": [{"file": "timeseries_data.lvm", "format": "lvm",
    "channels": [{"index": 1, "quantity": "acceleration", "unit": "g"}], "notes": "steel cantilever free decay"}],
    "options": {"kind": "free_decay", "frequency_range_hz": [2, 300], "max_modes": 3}}))]
pub struct RecordingAnalysisJobDoc {
    /// Free-form notes on the bar as the user knows it (any keys, e.g. the modal job's names or a description): kept
    /// with the job, not read by the analysis, which needs no model.
    #[serde(default, skip_serializing_if = "Value::is_null")]
    #[schema(value_type = Object)]
    pub bar: Value,
    /// Free-form notes on the clamp (any keys): kept with the job, not read by the analysis.
    #[serde(default, skip_serializing_if = "Value::is_null")]
    #[schema(value_type = Object)]
    pub clamp: Value,
    /// Per recording: `file`, `format` (csv|wav|npy|lvm|uff58|frf), `channels` [{column|index, quantity, unit,
    /// calibration}], `sample_rate_hz`, `time_column`, `overhang_m`, `sensor_from_tip_m`, `impact_from_tip_m`, `notes`.
    pub recordings: Vec<RecordingDto>,
    /// Analysis options (kind auto|impact|free_decay|cutting, frequency_range_hz, max_modes, windows, thresholds …).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub options: Option<OptionsDto>,
}

fn format_err(e: FormatError) -> DtoError {
    match e {
        FormatError::Manifest { pointer, reason } => DtoError::new(pointer, reason),
        other => DtoError::new("", other.to_string()),
    }
}

impl RecordingAnalysisJobDoc {
    /// The `file` references, in order (the service prefetches them).
    pub fn file_refs(&self) -> Vec<String> {
        self.recordings.iter().map(|r| r.file.clone()).collect()
    }

    /// Validate, read every file through `files`, and build the job.
    pub fn to_job(&self, files: &dyn FileResolver) -> Result<RecordingAnalysisJob, DtoError> {
        let text = serde_json::to_string(self).map_err(|e| DtoError::new("", e.to_string()))?;
        let manifest = parse_manifest(&text).map_err(format_err)?;
        let mut recordings = Vec::with_capacity(manifest.recordings.len());
        for (i, spec) in manifest.recordings.iter().enumerate() {
            let bytes = files.read(&spec.file).map_err(|e| DtoError::new(format!("/recordings/{i}/file"), e))?;
            let (recording, read_warnings) = read_recording(&spec.file, &bytes, spec, &ReadOptions::default())
                .map_err(|e| DtoError::new(format!("/recordings/{i}"), e.to_string()))?;
            recordings.push(ReadRecording { recording, read_warnings, file: spec.file.clone() });
        }
        Ok(RecordingAnalysisJob { recordings, options: manifest.options })
    }
}

/// A value with its standard uncertainty and validity.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct EstimateDoc {
    pub value: f64,
    pub std_uncertainty: f64,
    pub valid: bool,
}

/// A damping ratio by one method.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct DampingDoc {
    pub damping_ratio: f64,
    pub std_uncertainty: f64,
    pub valid: bool,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct DampingByMethodDoc {
    /// Thesis Eqs. (34)–(35) over n cycles of the band-passed decay.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub log_decrement: Option<DampingDoc>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub half_power: Option<DampingDoc>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hilbert_envelope: Option<DampingDoc>,
    /// Nonlinear least squares of damped sinusoids, uncertainty from the Jacobian.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub parametric: Option<DampingDoc>,
    /// Rational-fraction fit of H1 (impact records), corrected for the exponential window: the preferred value.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub modal_fit: Option<DampingDoc>,
}

/// How an impact record's mode was identified: its fitted modal constant and the detection test it passed.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct IdentificationDoc {
    /// Modal constant r = φ(sensor)·φ(hit) of the receptance [1/kg], real and imaginary parts.
    pub modal_constant_re_per_kg: f64,
    pub modal_constant_im_per_kg: f64,
    /// Standard uncertainty of |r| relative to |r|.
    pub modal_constant_rel_std: f64,
    /// Phase of the fitted receptance at the natural frequency [rad].
    pub receptance_phase_rad: f64,
    /// Noise-normalised residual power of the line when it was detected, and the threshold it passed.
    pub detection_statistic: f64,
    pub detection_threshold: f64,
    /// The mode's receptance peak over the H1 noise at its frequency.
    pub peak_snr: f64,
}

/// A line at an integer multiple of a mode (nonlinearity), not a mode.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct HarmonicDoc {
    pub frequency_hz: f64,
    /// Index into `modes` of the parent mode.
    pub of_mode: usize,
    pub order: u32,
    pub relative_level: f64,
}

/// A significant line not accepted as a mode.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct RejectedLineDoc {
    pub frequency_hz: f64,
    pub reason: String,
}

/// The detection test as applied to an impact record.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct DetectionDoc {
    /// Family-wise probability that noise alone yields a mode in this record.
    pub false_alarm_rate: f64,
    pub threshold: f64,
    pub bins_searched: usize,
    pub band_low_hz: f64,
    pub band_high_hz: f64,
    /// RMS of the measured noise floor of the response (SI).
    pub noise_rms: f64,
    pub final_max_statistic: f64,
}

/// Agreement of several hits in one record.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct HitConsistencyDoc {
    pub hits: usize,
    /// Per mode: largest frequency difference between hits in standard uncertainties.
    pub frequency_spread_sigma: Vec<f64>,
    /// Per mode: largest damping difference between hits in standard uncertainties.
    pub damping_spread_sigma: Vec<f64>,
    /// Per mode: the damping ratio of each hit.
    pub damping_per_hit: Vec<Vec<f64>>,
    pub consistent: bool,
}

#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct StiffnessDoc {
    /// Eq. (36): 1/(2 h_c) [N/m].
    pub dynamic_stiffness_n_m: f64,
    /// Eq. (37): k_do/ζ [N/m].
    pub static_stiffness_n_m: f64,
    /// 1/(2ζ|H(f_n)|) from the receptance [N/m].
    pub modal_stiffness_n_m: f64,
    pub receptance_peak_m_n: f64,
    pub accelerance_peak_m_s2_n: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct AmplitudeWindowDoc {
    pub start_s: f64,
    pub end_s: f64,
    pub mean_amplitude: f64,
    pub damping_ratio: f64,
}

/// ζ against amplitude over successive windows, with the slope's significance (clamp friction shows up here).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct AmplitudeDependenceDoc {
    pub windows: Vec<AmplitudeWindowDoc>,
    pub amplitude_unit: String,
    pub damping_at_zero_amplitude: f64,
    pub slope_per_unit: f64,
    pub slope_std_error: f64,
    pub p_value: f64,
    pub significance_level: f64,
    pub significant: bool,
}

#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct RecordedModeDoc {
    pub frequency_hz: EstimateDoc,
    pub peak_frequency_hz: f64,
    pub prominence_db: f64,
    pub damping: DampingByMethodDoc,
    pub amplitude: f64,
    pub amplitude_unit: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub coherence_at_peak: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<StiffnessDoc>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub amplitude_dependence: Option<AmplitudeDependenceDoc>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub identification: Option<IdentificationDoc>,
}

/// What a warning is about (a closed set: clients may match on it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum WarningCodeDoc {
    /// Flat runs at the extreme values: the sensor or ADC saturated.
    Clipping,
    /// A second force pulse above a fraction of the first inside one record.
    DoubleHit,
    /// Fewer pre-trigger samples than requested before the hit onset.
    ShortPretrigger,
    /// Time stamps not uniform; the series was resampled.
    IrregularSampling,
    /// A gap in the time stamps was bridged by interpolation.
    SamplingGap,
    /// The −3 dB width spans too few frequency bins for half-power damping.
    ResolutionLimitedHalfPower,
    /// Coherence below the threshold at a mode.
    LowCoherence,
    /// Drift / low-frequency content removed (detrend or high-pass in integration).
    DriftRemoved,
    /// Exponential window applied; its added damping was subtracted.
    ExponentialWindowCorrected,
    /// Coherence is trivially 1 with a single average.
    SingleAverage,
    /// Response not decayed at the end of the record (leakage).
    TruncatedDecay,
    /// A damping/frequency method could not produce a valid estimate.
    MethodInvalid,
    /// Nonlinear fit did not converge or produced unphysical parameters.
    FitNotConverged,
    /// Signal barely above the noise floor.
    LowSignalToNoise,
    /// Fewer modes found than requested.
    FewerModesThanRequested,
    /// Cutting record classified as unstable (chatter).
    ChatterDetected,
    /// A spectral peak whose envelope does not decay: a stationary tone, not a mode.
    StationaryTone,
    /// Close lines that are one mode whose decay is not exponential (e.g. dry friction), merged into one.
    NonExponentialDecay,
}

impl From<WarningCode> for WarningCodeDoc {
    fn from(c: WarningCode) -> Self {
        match c {
            WarningCode::Clipping => WarningCodeDoc::Clipping,
            WarningCode::DoubleHit => WarningCodeDoc::DoubleHit,
            WarningCode::ShortPretrigger => WarningCodeDoc::ShortPretrigger,
            WarningCode::IrregularSampling => WarningCodeDoc::IrregularSampling,
            WarningCode::SamplingGap => WarningCodeDoc::SamplingGap,
            WarningCode::ResolutionLimitedHalfPower => WarningCodeDoc::ResolutionLimitedHalfPower,
            WarningCode::LowCoherence => WarningCodeDoc::LowCoherence,
            WarningCode::DriftRemoved => WarningCodeDoc::DriftRemoved,
            WarningCode::ExponentialWindowCorrected => WarningCodeDoc::ExponentialWindowCorrected,
            WarningCode::SingleAverage => WarningCodeDoc::SingleAverage,
            WarningCode::TruncatedDecay => WarningCodeDoc::TruncatedDecay,
            WarningCode::MethodInvalid => WarningCodeDoc::MethodInvalid,
            WarningCode::FitNotConverged => WarningCodeDoc::FitNotConverged,
            WarningCode::LowSignalToNoise => WarningCodeDoc::LowSignalToNoise,
            WarningCode::FewerModesThanRequested => WarningCodeDoc::FewerModesThanRequested,
            WarningCode::ChatterDetected => WarningCodeDoc::ChatterDetected,
            WarningCode::StationaryTone => WarningCodeDoc::StationaryTone,
            WarningCode::NonExponentialDecay => WarningCodeDoc::NonExponentialDecay,
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct WarningDoc {
    pub code: WarningCodeDoc,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub channel: Option<String>,
    pub message: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub value: Option<f64>,
}

#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct PlotDoc {
    pub frequency_hz: Vec<f64>,
    pub magnitude: Vec<f64>,
    pub magnitude_unit: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub phase_rad: Option<Vec<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub coherence: Option<Vec<f64>>,
}

#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct CuttingDoc {
    pub accel_rms_m_s2: f64,
    pub dominant_frequency_hz: f64,
    pub threshold_rms_m_s2: f64,
    /// Thesis criterion: acceleration RMS below the threshold (100 m/s² by default).
    pub stable: bool,
}

#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct RecordingResultDoc {
    pub file: String,
    /// `impact`, `free_decay`, `cutting` or `frf`.
    pub kind: String,
    pub modes: Vec<RecordedModeDoc>,
    pub warnings: Vec<WarningDoc>,
    pub hits: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sample_rate_hz: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub analysis_start_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exponential_tau_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cutting: Option<CuttingDoc>,
    /// Impact records: lines at integer multiples of a mode.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub harmonics: Vec<HarmonicDoc>,
    /// Impact records: significant lines that were not accepted as modes.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rejected_lines: Vec<RejectedLineDoc>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub detection: Option<DetectionDoc>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hit_consistency: Option<HitConsistencyDoc>,
    /// Peak force of each hit [N].
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub hit_peaks_n: Vec<f64>,
    pub plot: PlotDoc,
}

/// Result of a `recording_analysis` job.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct RecordingAnalysisResultDoc {
    pub recordings: Vec<RecordingResultDoc>,
}

pub fn warning_doc(w: &Warning) -> WarningDoc {
    WarningDoc { code: w.code.into(), channel: w.channel.clone(), message: w.message.clone(), value: w.value }
}

fn damping(d: &Option<crate::physics::signal::DampingEstimate>) -> Option<DampingDoc> {
    d.as_ref().map(|d| DampingDoc {
        damping_ratio: d.damping_ratio,
        std_uncertainty: d.std_uncertainty,
        valid: d.valid,
        notes: d.notes.clone(),
    })
}

fn recording_doc(file: &str, a: &RecordingAnalysis) -> RecordingResultDoc {
    RecordingResultDoc {
        file: file.to_string(),
        kind: match a.kind {
            AnalysisKind::Auto => "auto",
            AnalysisKind::Impact => "impact",
            AnalysisKind::FreeDecay => "free_decay",
            AnalysisKind::Cutting => "cutting",
            AnalysisKind::Frf => "frf",
        }
        .into(),
        modes: a
            .modes
            .iter()
            .map(|m| RecordedModeDoc {
                frequency_hz: EstimateDoc {
                    value: m.frequency_hz.value,
                    std_uncertainty: m.frequency_hz.std_uncertainty,
                    valid: m.frequency_hz.valid,
                },
                peak_frequency_hz: m.peak_frequency_hz,
                prominence_db: m.prominence_db,
                damping: DampingByMethodDoc {
                    log_decrement: damping(&m.damping.log_decrement),
                    half_power: damping(&m.damping.half_power),
                    hilbert_envelope: damping(&m.damping.hilbert_envelope),
                    parametric: damping(&m.damping.parametric),
                    modal_fit: damping(&m.damping.modal_fit),
                },
                amplitude: m.amplitude,
                amplitude_unit: m.amplitude_unit.to_string(),
                coherence_at_peak: m.coherence_at_peak,
                stiffness: m.stiffness.as_ref().map(|s| StiffnessDoc {
                    dynamic_stiffness_n_m: s.dynamic_stiffness_n_per_m,
                    static_stiffness_n_m: s.static_stiffness_n_per_m,
                    modal_stiffness_n_m: s.modal_stiffness_n_per_m,
                    receptance_peak_m_n: s.receptance_peak_m_per_n,
                    accelerance_peak_m_s2_n: s.accelerance_peak_m_s2_per_n,
                }),
                amplitude_dependence: m.amplitude_dependence.as_ref().map(|d| AmplitudeDependenceDoc {
                    windows: d
                        .windows
                        .iter()
                        .map(|w| AmplitudeWindowDoc {
                            start_s: w.start_s,
                            end_s: w.end_s,
                            mean_amplitude: w.mean_amplitude,
                            damping_ratio: w.damping_ratio,
                        })
                        .collect(),
                    amplitude_unit: d.amplitude_unit.to_string(),
                    damping_at_zero_amplitude: d.damping_at_zero_amplitude,
                    slope_per_unit: d.slope_per_unit,
                    slope_std_error: d.slope_std_error,
                    p_value: d.p_value,
                    significance_level: d.significance_level,
                    significant: d.significant,
                }),
                identification: m.identification.map(|i| IdentificationDoc {
                    modal_constant_re_per_kg: i.modal_constant_re,
                    modal_constant_im_per_kg: i.modal_constant_im,
                    modal_constant_rel_std: i.modal_constant_rel_std,
                    receptance_phase_rad: i.receptance_phase_rad,
                    detection_statistic: i.statistic,
                    detection_threshold: i.threshold,
                    peak_snr: i.peak_snr,
                }),
            })
            .collect(),
        warnings: a.warnings.iter().map(warning_doc).collect(),
        hits: a.hits,
        sample_rate_hz: a.sample_rate_hz,
        analysis_start_s: a.analysis_start_s,
        exponential_tau_s: a.exponential_tau_s,
        cutting: a.cutting.map(|c| CuttingDoc {
            accel_rms_m_s2: c.accel_rms_m_s2,
            dominant_frequency_hz: c.dominant_frequency_hz,
            threshold_rms_m_s2: c.threshold_rms_m_s2,
            stable: c.stable,
        }),
        harmonics: a
            .harmonics
            .iter()
            .map(|h| HarmonicDoc {
                frequency_hz: h.frequency_hz,
                of_mode: h.of_mode,
                order: h.order,
                relative_level: h.relative_level,
            })
            .collect(),
        rejected_lines: a
            .rejected_lines
            .iter()
            .map(|r| RejectedLineDoc { frequency_hz: r.frequency_hz, reason: r.reason.clone() })
            .collect(),
        detection: a.detection.map(|d| DetectionDoc {
            false_alarm_rate: d.false_alarm_rate,
            threshold: d.threshold,
            bins_searched: d.bins_searched,
            band_low_hz: d.band_hz.0,
            band_high_hz: d.band_hz.1,
            noise_rms: d.noise_rms,
            final_max_statistic: d.final_max_statistic,
        }),
        hit_consistency: a.hit_consistency.as_ref().map(|h| HitConsistencyDoc {
            hits: h.hits,
            frequency_spread_sigma: h.modes.iter().map(|m| m.0).collect(),
            damping_spread_sigma: h.modes.iter().map(|m| m.1).collect(),
            damping_per_hit: h.modes.iter().map(|m| m.2.clone()).collect(),
            consistent: h.consistent,
        }),
        hit_peaks_n: a.hit_peaks_n.clone(),
        plot: PlotDoc {
            frequency_hz: a.plot.frequency_hz.clone(),
            magnitude: a.plot.magnitude.clone(),
            magnitude_unit: a.plot.magnitude_unit.clone(),
            phase_rad: a.plot.phase_rad.clone(),
            coherence: a.plot.coherence.clone(),
        },
    }
}

impl From<&RecordingAnalysisOutput> for RecordingAnalysisResultDoc {
    fn from(o: &RecordingAnalysisOutput) -> Self {
        RecordingAnalysisResultDoc { recordings: o.analyses.iter().map(|(f, a)| recording_doc(f, a)).collect() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The wire names are what they were when the code was written from the domain name (`DoubleHit` →
    /// `double_hit`), for every code.
    #[test]
    fn warning_codes_keep_their_wire_names() {
        fn snake(s: &str) -> String {
            let mut out = String::new();
            for (i, c) in s.chars().enumerate() {
                if c.is_uppercase() && i > 0 {
                    out.push('_');
                }
                out.extend(c.to_lowercase());
            }
            out
        }
        use WarningCode::*;
        let all = [
            Clipping,
            DoubleHit,
            ShortPretrigger,
            IrregularSampling,
            SamplingGap,
            ResolutionLimitedHalfPower,
            LowCoherence,
            DriftRemoved,
            ExponentialWindowCorrected,
            SingleAverage,
            TruncatedDecay,
            MethodInvalid,
            FitNotConverged,
            LowSignalToNoise,
            FewerModesThanRequested,
            ChatterDetected,
            StationaryTone,
            NonExponentialDecay,
        ];
        for c in all {
            let wire = serde_json::to_value(WarningCodeDoc::from(c)).unwrap();
            assert_eq!(wire, serde_json::Value::String(snake(&format!("{c:?}"))));
        }
    }
}
