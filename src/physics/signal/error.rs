//! Error type of the signal-processing family (`physics::signal`).
//!
//! One `thiserror` enum for the whole family: every variant names the offending channel,
//! parameter or index and carries the numbers that made the input unusable, so a caller can
//! show the user *what* is wrong without reading code. Kernels never panic on bad input, never
//! clamp silently and never return NaN: they return one of these instead.

use thiserror::Error;

/// Why a signal-processing kernel refused its input or could not produce a result.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SignalError {
    #[error("sample rate must be finite and > 0 Hz, got {sample_rate_hz} Hz")]
    InvalidSampleRate { sample_rate_hz: f64 },

    #[error("parameter `{name}` = {value}: {expected}")]
    InvalidParameter { name: &'static str, value: f64, expected: &'static str },

    #[error("channel '{channel}': non-finite sample (NaN or infinity) at index {index}")]
    NonFiniteSample { channel: String, index: usize },

    #[error("channel '{channel}': unit scale to SI must be finite and non-zero, got {scale}")]
    InvalidUnitScale { channel: String, scale: f64 },

    #[error("recording has no channels")]
    NoChannels,

    #[error(
        "channel '{channel}' has {found} samples but channel '{reference}' has {expected} (channel counts must match)"
    )]
    ChannelLengthMismatch { channel: String, reference: String, expected: usize, found: usize },

    #[error("channel '{channel}': {found} samples, at least {min} needed for {purpose}")]
    TooFewSamples { channel: String, found: usize, min: usize, purpose: &'static str },

    #[error("channel '{channel}' is all zero / constant (value {value}); nothing to analyse")]
    ConstantSignal { channel: String, value: f64 },

    #[error(
        "time stamps must strictly increase: t[{index}] = {current_s} s is not after the previous stamp {previous_s} s"
    )]
    NonMonotonicTime { index: usize, previous_s: f64, current_s: f64 },

    #[error("time stamp at index {index} is not finite (NaN or infinity)")]
    NonFiniteTime { index: usize },

    #[error("{what} channel missing: {reason}")]
    MissingChannel { what: &'static str, reason: String },

    #[error("no modes found between {low_hz} Hz and {high_hz} Hz with prominence >= {min_prominence_db} dB")]
    NoModesFound { low_hz: f64, high_hz: f64, min_prominence_db: f64 },

    #[error(
        "no mode significant against the record's noise floor between {low_hz:.1} Hz and {high_hz:.1} Hz (false-alarm \
         rate {false_alarm_rate:e} per record; the strongest remaining line reached {best_statistic:.1} against the threshold \
         {threshold:.1}){note}"
    )]
    NoSignificantMode {
        low_hz: f64,
        high_hz: f64,
        false_alarm_rate: f64,
        best_statistic: f64,
        threshold: f64,
        note: String,
    },

    #[error("frequency range [{low_hz}, {high_hz}] Hz: {reason}")]
    InvalidFrequencyRange { low_hz: f64, high_hz: f64, reason: &'static str },

    #[error("FRF: {reason}")]
    InvalidFrf { reason: String },

    #[error("force channel '{channel}': no hit found ({reason})")]
    NoHitFound { channel: String, reason: String },

    #[error("{what}: {reason}")]
    Numerical { what: &'static str, reason: String },
}

/// Checks that a rate is finite and strictly positive.
pub(crate) fn check_sample_rate(sample_rate_hz: f64) -> Result<(), SignalError> {
    if sample_rate_hz.is_finite() && sample_rate_hz > 0.0 {
        Ok(())
    } else {
        Err(SignalError::InvalidSampleRate { sample_rate_hz })
    }
}

/// Checks every sample of a named slice for NaN/inf, reporting the first offender.
pub(crate) fn check_finite(channel: &str, samples: &[f64]) -> Result<(), SignalError> {
    match samples.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(SignalError::NonFiniteSample { channel: channel.to_string(), index }),
        None => Ok(()),
    }
}

/// Checks that a parameter is finite and strictly positive.
pub(crate) fn check_positive(name: &'static str, value: f64) -> Result<(), SignalError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(SignalError::InvalidParameter { name, value, expected: "must be finite and > 0" })
    }
}

/// Checks that a fraction lies strictly inside (0, 1).
pub(crate) fn check_fraction(name: &'static str, value: f64) -> Result<(), SignalError> {
    if value.is_finite() && value > 0.0 && value < 1.0 {
        Ok(())
    } else {
        Err(SignalError::InvalidParameter { name, value, expected: "must lie strictly between 0 and 1" })
    }
}

/// `x > 0` and not NaN; `!positive(x)` is the NaN-safe "not strictly positive" test.
pub(crate) fn positive(x: f64) -> bool {
    x > 0.0
}
