//! Signal processing and modal identification for measured vibration recordings (hammer
//! tests, free decays, cutting vibration): pre-processing, spectra and FRF estimation,
//! damping by log decrement / half-power / Hilbert envelope / parametric fit, amplitude
//! dependence, integration, stiffness, cutting verdicts, and the `analyze_recording` entry
//! point. Everything is pure computation on the domain types of [`types`].

pub mod amplitude;
pub mod analysis_types;
pub mod analyze;
pub mod chain;
pub mod cutting;
pub mod damping;
pub mod decay_modes;
pub mod error;
pub mod filter;
pub mod frf_est;
pub mod impact;
pub mod integrate;
mod line_checks;
pub mod modal_fit;
pub mod modal_id;
pub mod noise;
pub mod outputs;
pub mod preprocess;
pub mod rational_fit;
pub mod resample;
pub mod satellites;
pub mod spectrum;
pub mod stats;
pub mod stiffness;
pub mod types;

pub use amplitude::{AmplitudeDependence, AmplitudeDependenceOptions, amplitude_dependent_damping};
pub use analysis_types::{
    AnalysisKind, AnalysisOptions, CuttingSummary, DampingByMethod, DetectionSummary, Estimate, ExponentialWindow,
    Harmonic, HitConsistency, ModeIdentification, ModeResult, PlotData, RecordingAnalysis, RejectedLine,
};
pub use analyze::analyze_recording;
pub use chain::{FilterChannels, FilterKind, Lowpass, MeasurementChain};
pub use cutting::{CuttingAnalysis, analyze_cutting};
pub use damping::{
    DampingEstimate, EnvelopeFit, HalfPower, IsolationOptions, LogDecrement, ModeDecay, damping_from_log_decrement,
    half_power_damping, hilbert_envelope_damping, isolate_mode, log_decrement_damping, log_decrement_from_amplitudes,
};
pub use error::SignalError;
pub use filter::{Band, analytic_bandpass, bandpass_zero_phase};
pub use frf_est::{FrfEstimate, HitRecord, estimate_frf};
pub use integrate::{Integrated, IntegrationMethod, integrate_acceleration};
pub use modal_fit::{DecayFit, FittedMode, ModeGuess, fit_damped_sinusoids};
pub use preprocess::{
    ClippingReport, Detrend, Pulse, detect_clipping, detect_double_hit, detrend, exponential_window,
    exponential_window_added_damping, find_pulses, force_window,
};
pub use resample::{Interpolation, ResampleOptions, SamplingReport, assess_sampling, resample_uniform};
pub use spectrum::{Peak, PeakCriteria, Spectrum, SpectrumWindow, amplitude_spectrum, find_peaks};
pub use stiffness::{StiffnessEstimate, modal_stiffness, stiffness_estimate, thesis_stiffness};
pub use types::{
    Channel, Frf, FrfKind, IrregularSeries, Quantity, Recording, RecordingData, RecordingMeta, TimeSeries, Warning,
    WarningCode,
};
