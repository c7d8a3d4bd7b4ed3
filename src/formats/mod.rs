//! Readers and writers of vibration-recording file formats, producing the domain types of
//! `physics::signal`: CSV, WAV, NumPy `.npy`, LabVIEW `.lvm`, UFF dataset 58 / 58b and
//! CutPro-style `.frf`, plus the recording-set manifest (the only serde file).
//!
//! Parsers take bytes or text and never touch the file system (thin `read_path` helpers do);
//! every failure is a [`FormatError`] naming the format, line/column/field and the reason, so
//! an uploaded file that cannot be used tells its owner why. Sizes declared in headers are
//! checked against [`Limits`] *before* allocating.

pub mod csv_reader;
pub mod cutpro_frf;
pub mod lvm;
pub mod npy;
pub mod read;
pub mod uff;
pub mod uff_write;
pub mod units;
pub mod wav;

use thiserror::Error;

use crate::physics::signal::{
    Channel, IrregularSeries, Quantity, RecordingMeta, ResampleOptions, SignalError, TimeSeries, Warning,
    assess_sampling, resample_uniform,
};

pub use units::{STANDARD_GRAVITY_M_S2, parse_quantity, parse_unit, parse_unit_for};

/// A validated recording entry: which file, how to read it, and where on the bar it was measured (built from the
/// manifest document in `documents::manifest`).
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingSpec {
    pub file: String,
    pub format: FormatKind,
    pub channels: Vec<ChannelSpec>,
    pub sample_rate_hz: Option<f64>,
    pub time_column: Option<ColumnRef>,
    pub meta: RecordingMeta,
}

/// Why a file could not be read or written.
#[derive(Debug, Error)]
pub enum FormatError {
    #[error("{format}: file is empty")]
    Empty { format: &'static str },

    #[error("cannot read '{path}': {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },

    #[error("{format}: line {line}, column '{column}': '{text}' is not a number")]
    NotANumber { format: &'static str, line: usize, column: String, text: String },

    #[error("{format}: line {line}, column '{column}': value is NaN or infinite")]
    NonFinite { format: &'static str, line: usize, column: String },

    #[error("{format}: time stamps must strictly increase: line {line} has t = {current_s} s after t = {previous_s} s")]
    NonMonotonicTime { format: &'static str, line: usize, previous_s: f64, current_s: f64 },

    #[error("{format}: line {line} has {found} fields, expected {expected} (mismatched channel count)")]
    FieldCount { format: &'static str, line: usize, expected: usize, found: usize },

    #[error("{format}: column '{column}' not found (available: {available})")]
    MissingColumn { format: &'static str, column: String, available: String },

    #[error("unsupported format '{name}' (supported: csv, wav, npy, lvm, uff58, frf)")]
    UnsupportedFormat { name: String },

    #[error("{format}: {what} has {samples} samples, more than the limit of {max}")]
    TooLarge { format: &'static str, what: String, samples: u64, max: u64 },

    #[error("unit '{unit}': {reason}")]
    BadUnit { unit: String, reason: String },

    #[error("{format}: sample rate {sample_rate_hz} Hz is invalid: must be finite and > 0")]
    BadSampleRate { format: &'static str, sample_rate_hz: f64 },

    #[error("{format}: {reason}")]
    Invalid { format: &'static str, reason: String },

    #[error("{format}: truncated: {what} needs {expected} bytes, only {found} present")]
    Truncated { format: &'static str, what: String, expected: u64, found: u64 },

    #[error("npy: unsupported dtype '{descr}' (supported: <f8 >f8 <f4 >f4 <i2 >i2 <i4 >i4)")]
    NpyDtype { descr: String },

    #[error("lvm: no '***End_of_Header***' line closing the {block}")]
    LvmHeaderEnd { block: String },

    #[error("uff: no dataset 58 found (datasets present: {found})")]
    UffNo58 { found: String },

    #[error("uff dataset 58 #{index} (line {line}): {reason}")]
    Uff { index: usize, line: usize, reason: String },

    #[error("manifest {pointer}: {reason}")]
    Manifest { pointer: String, reason: String },

    #[error("{format}: {source}")]
    Signal {
        format: &'static str,
        #[source]
        source: SignalError,
    },
}

/// Size limits checked before allocation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Maximum samples per channel (default 20 million: 26 min at 12.8 kHz).
    pub max_samples: usize,
    /// Maximum number of channels (default 64).
    pub max_channels: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Self { max_samples: 20_000_000, max_channels: 64 }
    }
}

impl Limits {
    pub(crate) fn check(&self, format: &'static str, what: &str, samples: u64) -> Result<(), FormatError> {
        if samples > self.max_samples as u64 {
            return Err(FormatError::TooLarge {
                format,
                what: what.to_string(),
                samples,
                max: self.max_samples as u64,
            });
        }
        Ok(())
    }
}

/// Which column/row/channel of a file a channel comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ColumnRef {
    Name(String),
    Index(usize),
}

impl std::fmt::Display for ColumnRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ColumnRef::Name(n) => write!(f, "{n}"),
            ColumnRef::Index(i) => write!(f, "#{i}"),
        }
    }
}

/// Channel mapping: where a channel comes from, what it measures and in which unit.
///
/// The stored samples are `file value × calibration`, in `unit`; `unit_scale_to_si` converts
/// that unit to SI (e.g. a WAV channel in volts with a 100 mV/g accelerometer has
/// calibration 10 (g/V) and unit `g`).
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelSpec {
    pub column: ColumnRef,
    /// Channel name; defaults to the column header or reference.
    pub name: Option<String>,
    pub quantity: Quantity,
    pub unit: String,
    pub unit_scale_to_si: f64,
    pub calibration: f64,
}

impl ChannelSpec {
    /// Mapping with a unit string checked against the quantity, calibration 1.
    pub fn new(column: ColumnRef, quantity: Quantity, unit: &str) -> Result<Self, FormatError> {
        Ok(Self {
            column,
            name: None,
            quantity,
            unit: unit.to_string(),
            unit_scale_to_si: parse_unit_for(unit, quantity)?,
            calibration: 1.0,
        })
    }

    /// Sets the calibration factor (unit per file unit); must be finite and non-zero.
    pub fn with_calibration(mut self, calibration: f64) -> Result<Self, FormatError> {
        if !calibration.is_finite() || calibration == 0.0 {
            return Err(FormatError::Invalid {
                format: "channel map",
                reason: format!("channel '{}': calibration {calibration} must be finite and non-zero", self.column),
            });
        }
        self.calibration = calibration;
        Ok(self)
    }

    pub fn with_name(mut self, name: impl Into<String>) -> Self {
        self.name = Some(name.into());
        self
    }

    pub(crate) fn channel(&self, default_name: &str, raw: Vec<f64>) -> Channel {
        let samples =
            if self.calibration == 1.0 { raw } else { raw.into_iter().map(|v| v * self.calibration).collect() };
        Channel::new(
            self.name.clone().unwrap_or_else(|| default_name.to_string()),
            self.quantity,
            self.unit_scale_to_si,
            samples,
        )
    }
}

/// Samples as read: uniform, or with irregular time stamps still to be resampled.
#[derive(Debug, Clone, PartialEq)]
pub enum SampledData {
    Uniform(TimeSeries),
    Irregular(IrregularSeries),
}

impl SampledData {
    /// Uniform series, resampling irregular stamps (with `IrregularSampling`/`SamplingGap`
    /// warnings) by [`resample_uniform`].
    pub fn into_uniform(self, options: &ResampleOptions) -> Result<(TimeSeries, Vec<Warning>), FormatError> {
        match self {
            SampledData::Uniform(ts) => Ok((ts, Vec::new())),
            SampledData::Irregular(irr) => {
                resample_uniform(&irr, options).map_err(|source| FormatError::Signal { format: "resampling", source })
            }
        }
    }
}

/// Builds uniform or irregular data from a time column (seconds) and channels; `line_of`
/// maps a sample index to the file line for error messages.
pub(crate) fn from_time_column(
    format: &'static str,
    time_s: Vec<f64>,
    channels: Vec<Channel>,
    line_of: impl Fn(usize) -> usize,
) -> Result<SampledData, FormatError> {
    for i in 1..time_s.len() {
        if time_s[i] <= time_s[i - 1] {
            return Err(FormatError::NonMonotonicTime {
                format,
                line: line_of(i),
                previous_s: time_s[i - 1],
                current_s: time_s[i],
            });
        }
    }
    if time_s.len() < 3 {
        return Err(FormatError::Invalid {
            format,
            reason: format!("{} samples; at least 3 are needed to establish the sampling", time_s.len()),
        });
    }
    let report = assess_sampling(&time_s, &ResampleOptions::default())
        .map_err(|source| FormatError::Signal { format, source })?;
    if report.is_uniform {
        let ts = TimeSeries::new(report.mean_rate_hz, time_s[0], channels)
            .map_err(|source| FormatError::Signal { format, source })?;
        Ok(SampledData::Uniform(ts))
    } else {
        let irr = IrregularSeries { time_s, channels };
        irr.validate().map_err(|source| FormatError::Signal { format, source })?;
        Ok(SampledData::Irregular(irr))
    }
}

/// Checks a sample rate given by the caller or a header.
pub(crate) fn check_rate(format: &'static str, sample_rate_hz: f64) -> Result<(), FormatError> {
    if sample_rate_hz.is_finite() && sample_rate_hz > 0.0 {
        Ok(())
    } else {
        Err(FormatError::BadSampleRate { format, sample_rate_hz })
    }
}

/// Supported formats (manifest names).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FormatKind {
    Csv,
    Wav,
    Npy,
    Lvm,
    Uff58,
    CutproFrf,
}

impl FormatKind {
    /// From a manifest name (`csv|wav|npy|lvm|uff58|frf`, also `uff`, `unv`, `58`).
    pub fn from_name(name: &str) -> Result<FormatKind, FormatError> {
        match name.trim().to_ascii_lowercase().as_str() {
            "csv" | "txt" => Ok(FormatKind::Csv),
            "wav" => Ok(FormatKind::Wav),
            "npy" => Ok(FormatKind::Npy),
            "lvm" => Ok(FormatKind::Lvm),
            "uff58" | "uff" | "unv" | "58" | "uff58b" => Ok(FormatKind::Uff58),
            "frf" | "cutpro" => Ok(FormatKind::CutproFrf),
            _ => Err(FormatError::UnsupportedFormat { name: name.to_string() }),
        }
    }

    /// Guesses the format from the first bytes (magic numbers / header lines).
    pub fn sniff(bytes: &[u8]) -> Option<FormatKind> {
        if bytes.starts_with(b"RIFF") {
            return Some(FormatKind::Wav);
        }
        if bytes.starts_with(b"\x93NUMPY") {
            return Some(FormatKind::Npy);
        }
        if bytes.starts_with(b"LabVIEW Measurement") {
            return Some(FormatKind::Lvm);
        }
        let head = String::from_utf8_lossy(&bytes[..bytes.len().min(200)]);
        if head.trim_start().starts_with("-1") {
            return Some(FormatKind::Uff58);
        }
        None
    }
}

/// Reads a whole file for a parser (the only file-system access of this module family).
pub fn read_path(path: &std::path::Path) -> Result<Vec<u8>, FormatError> {
    std::fs::read(path).map_err(|source| FormatError::Io { path: path.display().to_string(), source })
}

/// Parses a decimal number, tolerating surrounding blanks (and a `,` decimal separator when
/// `comma_decimal`); error names the line and column.
pub(crate) fn parse_number(
    format: &'static str,
    text: &str,
    line: usize,
    column: &str,
    comma_decimal: bool,
) -> Result<f64, FormatError> {
    let t = text.trim();
    let owned;
    let t = if comma_decimal {
        owned = t.replace(',', ".");
        owned.as_str()
    } else {
        t
    };
    let v: f64 = t.parse().map_err(|_| FormatError::NotANumber {
        format,
        line,
        column: column.to_string(),
        text: text.trim().to_string(),
    })?;
    if !v.is_finite() {
        return Err(FormatError::NonFinite { format, line, column: column.to_string() });
    }
    Ok(v)
}
