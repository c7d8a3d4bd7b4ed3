//! Domain types for measured vibration recordings: channels, uniformly and irregularly
//! sampled series, frequency-response functions, recordings with their test metadata, and
//! warnings.
//!
//! Why these shapes: readers of every file format produce exactly these types, and every
//! processing kernel consumes them, so format quirks stop at the `formats` boundary. Samples
//! are kept in the unit of the file together with a scale factor to SI (`unit_scale_to_si`);
//! converting lazily keeps what was read inspectable and makes the conversion explicit.
//! Warnings are data (not log lines) so a service can return them to the user next to the
//! numbers they qualify.

use rustfft::num_complex::Complex64;

use super::error::{SignalError, check_finite, check_sample_rate};

/// Physical quantity a channel measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Quantity {
    Force,
    Acceleration,
    Velocity,
    Displacement,
}

impl Quantity {
    /// SI unit symbol of the quantity.
    pub fn si_unit(self) -> &'static str {
        match self {
            Quantity::Force => "N",
            Quantity::Acceleration => "m/s^2",
            Quantity::Velocity => "m/s",
            Quantity::Displacement => "m",
        }
    }

    /// Lower-case name used in manifests and messages.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Force => "force",
            Quantity::Acceleration => "acceleration",
            Quantity::Velocity => "velocity",
            Quantity::Displacement => "displacement",
        }
    }

    /// Power of (i ω) that turns displacement into this quantity (0, 1, 2); `None` for force.
    pub fn derivative_order(self) -> Option<i32> {
        match self {
            Quantity::Displacement => Some(0),
            Quantity::Velocity => Some(1),
            Quantity::Acceleration => Some(2),
            Quantity::Force => None,
        }
    }
}

/// One measured channel. `samples * unit_scale_to_si` is the signal in SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    pub name: String,
    pub quantity: Quantity,
    pub unit_scale_to_si: f64,
    pub samples: Vec<f64>,
}

impl Channel {
    pub fn new(name: impl Into<String>, quantity: Quantity, unit_scale_to_si: f64, samples: Vec<f64>) -> Self {
        Self { name: name.into(), quantity, unit_scale_to_si, samples }
    }

    /// Samples converted to SI units.
    pub fn samples_si(&self) -> Vec<f64> {
        self.samples.iter().map(|v| v * self.unit_scale_to_si).collect()
    }

    /// Checks the scale factor and that every sample is finite.
    pub fn validate(&self) -> Result<(), SignalError> {
        if !self.unit_scale_to_si.is_finite() || self.unit_scale_to_si == 0.0 {
            return Err(SignalError::InvalidUnitScale { channel: self.name.clone(), scale: self.unit_scale_to_si });
        }
        check_finite(&self.name, &self.samples)
    }
}

fn validate_channels(channels: &[Channel]) -> Result<(), SignalError> {
    let first = channels.first().ok_or(SignalError::NoChannels)?;
    for ch in channels {
        ch.validate()?;
        if ch.samples.len() != first.samples.len() {
            return Err(SignalError::ChannelLengthMismatch {
                channel: ch.name.clone(),
                reference: first.name.clone(),
                expected: first.samples.len(),
                found: ch.samples.len(),
            });
        }
    }
    Ok(())
}

/// Uniformly sampled multi-channel record: sample `i` is at `start_s + i / sample_rate_hz`.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeSeries {
    pub sample_rate_hz: f64,
    pub start_s: f64,
    pub channels: Vec<Channel>,
}

impl TimeSeries {
    /// Builds and validates a series (rate > 0, ≥ 1 channel, equal lengths, finite samples).
    pub fn new(sample_rate_hz: f64, start_s: f64, channels: Vec<Channel>) -> Result<Self, SignalError> {
        let ts = Self { sample_rate_hz, start_s, channels };
        ts.validate()?;
        Ok(ts)
    }

    pub fn validate(&self) -> Result<(), SignalError> {
        check_sample_rate(self.sample_rate_hz)?;
        if !self.start_s.is_finite() {
            return Err(SignalError::NonFiniteTime { index: 0 });
        }
        validate_channels(&self.channels)
    }

    /// Number of samples per channel.
    pub fn len(&self) -> usize {
        self.channels.first().map_or(0, |c| c.samples.len())
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Length of the record in seconds (`len / fs`).
    pub fn duration_s(&self) -> f64 {
        self.len() as f64 / self.sample_rate_hz
    }

    /// Time of sample `index`.
    pub fn time_s(&self, index: usize) -> f64 {
        self.start_s + index as f64 / self.sample_rate_hz
    }

    /// First channel measuring `quantity`.
    pub fn channel_by_quantity(&self, quantity: Quantity) -> Option<&Channel> {
        self.channels.iter().find(|c| c.quantity == quantity)
    }

    /// First channel with the given name.
    pub fn channel_by_name(&self, name: &str) -> Option<&Channel> {
        self.channels.iter().find(|c| c.name == name)
    }

    /// Appends records of identical layout end to end (e.g. one file per hammer hit), so
    /// that hit segmentation can treat them as one long record.
    pub fn concatenate(parts: &[TimeSeries]) -> Result<TimeSeries, SignalError> {
        let first = parts.first().ok_or(SignalError::NoChannels)?;
        first.validate()?;
        let mut out = first.clone();
        for part in &parts[1..] {
            part.validate()?;
            // Rates derived from time stamps differ in the last digits; 1e-9 relative is equal.
            if (part.sample_rate_hz / first.sample_rate_hz - 1.0).abs() > 1e-9 {
                return Err(SignalError::InvalidParameter {
                    name: "sample_rate_hz",
                    value: part.sample_rate_hz,
                    expected: "every concatenated record must have the first record's sample rate",
                });
            }
            if part.channels.len() != first.channels.len() {
                return Err(SignalError::ChannelLengthMismatch {
                    channel: "<channel count>".into(),
                    reference: "<first record>".into(),
                    expected: first.channels.len(),
                    found: part.channels.len(),
                });
            }
            for (dst, src) in out.channels.iter_mut().zip(&part.channels) {
                if dst.quantity != src.quantity || dst.unit_scale_to_si != src.unit_scale_to_si {
                    return Err(SignalError::MissingChannel {
                        what: "matching",
                        reason: format!(
                            "channel '{}' differs in quantity or unit between concatenated records",
                            src.name
                        ),
                    });
                }
                dst.samples.extend_from_slice(&src.samples);
            }
        }
        Ok(out)
    }
}

/// Irregularly time-stamped record (e.g. MEMS loggers polled over I²C).
#[derive(Debug, Clone, PartialEq)]
pub struct IrregularSeries {
    pub time_s: Vec<f64>,
    pub channels: Vec<Channel>,
}

impl IrregularSeries {
    /// Checks finite, strictly increasing time stamps and channels matching their count.
    pub fn validate(&self) -> Result<(), SignalError> {
        validate_channels(&self.channels)?;
        if self.time_s.len() != self.channels[0].samples.len() {
            return Err(SignalError::ChannelLengthMismatch {
                channel: self.channels[0].name.clone(),
                reference: "time".into(),
                expected: self.time_s.len(),
                found: self.channels[0].samples.len(),
            });
        }
        validate_time_stamps(&self.time_s)
    }
}

/// Checks time stamps for NaN/inf and strict monotonicity.
pub fn validate_time_stamps(time_s: &[f64]) -> Result<(), SignalError> {
    for (i, t) in time_s.iter().enumerate() {
        if !t.is_finite() {
            return Err(SignalError::NonFiniteTime { index: i });
        }
        if i > 0 && *t <= time_s[i - 1] {
            return Err(SignalError::NonMonotonicTime { index: i, previous_s: time_s[i - 1], current_s: *t });
        }
    }
    Ok(())
}

/// What an FRF relates to force: displacement (m/N), velocity (m/s/N) or acceleration (m/s²/N).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FrfKind {
    Receptance,
    Mobility,
    Accelerance,
}

impl FrfKind {
    /// FRF kind produced by a response channel of the given quantity over force.
    pub fn from_response(quantity: Quantity) -> Option<FrfKind> {
        match quantity {
            Quantity::Displacement => Some(FrfKind::Receptance),
            Quantity::Velocity => Some(FrfKind::Mobility),
            Quantity::Acceleration => Some(FrfKind::Accelerance),
            Quantity::Force => None,
        }
    }

    /// SI unit of the FRF values.
    pub fn si_unit(self) -> &'static str {
        match self {
            FrfKind::Receptance => "m/N",
            FrfKind::Mobility => "m/s/N",
            FrfKind::Accelerance => "m/s^2/N",
        }
    }

    fn derivative_order(self) -> i32 {
        match self {
            FrfKind::Receptance => 0,
            FrfKind::Mobility => 1,
            FrfKind::Accelerance => 2,
        }
    }
}

/// Frequency-response function in SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct Frf {
    pub frequency_hz: Vec<f64>,
    pub values: Vec<Complex64>,
    pub kind: FrfKind,
}

impl Frf {
    /// Checks equal lengths, ≥ 1 point, finite values, and strictly increasing frequencies ≥ 0.
    pub fn validate(&self) -> Result<(), SignalError> {
        if self.frequency_hz.is_empty() {
            return Err(SignalError::InvalidFrf { reason: "no frequency points".into() });
        }
        if self.frequency_hz.len() != self.values.len() {
            return Err(SignalError::InvalidFrf {
                reason: format!("{} frequencies but {} values", self.frequency_hz.len(), self.values.len()),
            });
        }
        for (i, (f, v)) in self.frequency_hz.iter().zip(&self.values).enumerate() {
            if !f.is_finite() || *f < 0.0 {
                return Err(SignalError::InvalidFrf {
                    reason: format!("frequency at index {i} is {f} Hz (must be finite and >= 0)"),
                });
            }
            if i > 0 && *f <= self.frequency_hz[i - 1] {
                return Err(SignalError::InvalidFrf {
                    reason: format!(
                        "frequencies must strictly increase: index {i} has {f} Hz after {} Hz",
                        self.frequency_hz[i - 1]
                    ),
                });
            }
            if !v.re.is_finite() || !v.im.is_finite() {
                return Err(SignalError::InvalidFrf { reason: format!("value at index {i} ({f} Hz) is not finite") });
            }
        }
        Ok(())
    }

    /// Converts to receptance (m/N) by dividing by (i ω)^order, ω = 2π f.
    ///
    /// Accelerance → receptance divides by −ω² (thesis Eq. (36) writes the division by
    /// (2π f)² with f in Hz; the sign only rotates the phase by 180°). Points at f = 0 cannot be
    /// converted and are dropped; an FRF with only f = 0 is an error.
    pub fn to_receptance(&self) -> Result<Frf, SignalError> {
        self.validate()?;
        let order = self.kind.derivative_order();
        let mut frequency_hz = Vec::with_capacity(self.frequency_hz.len());
        let mut values = Vec::with_capacity(self.values.len());
        for (f, v) in self.frequency_hz.iter().zip(&self.values) {
            if order > 0 && *f <= 0.0 {
                continue;
            }
            let iw = Complex64::new(0.0, 2.0 * std::f64::consts::PI * f);
            frequency_hz.push(*f);
            values.push(*v / iw.powi(order));
        }
        if frequency_hz.is_empty() {
            return Err(SignalError::InvalidFrf { reason: "only f = 0 points; cannot convert to receptance".into() });
        }
        Ok(Frf { frequency_hz, values, kind: FrfKind::Receptance })
    }
}

/// Payload of a recording: a time record or an FRF measured elsewhere.
#[derive(Debug, Clone, PartialEq)]
pub enum RecordingData {
    TimeSeries(TimeSeries),
    Frf(Frf),
}

/// Test set-up metadata; lengths are measured from the free tip of the bar.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RecordingMeta {
    pub overhang_m: Option<f64>,
    pub sensor_from_tip_m: Option<f64>,
    pub impact_from_tip_m: Option<f64>,
    pub notes: String,
    /// The measurement chain as declared (filters, sensor mass); default: nothing declared.
    pub chain: super::chain::MeasurementChain,
}

/// One named recording (file or upload) with its data and set-up metadata.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    pub name: String,
    pub data: RecordingData,
    pub meta: RecordingMeta,
}

/// Kind of a data-quality or method-validity warning.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum WarningCode {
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

/// A warning attached to an analysis result.
#[derive(Debug, Clone, PartialEq)]
pub struct Warning {
    pub code: WarningCode,
    pub channel: Option<String>,
    pub message: String,
    pub value: Option<f64>,
}

impl Warning {
    pub fn new(code: WarningCode, message: impl Into<String>) -> Self {
        Self { code, channel: None, message: message.into(), value: None }
    }

    pub fn with_channel(mut self, channel: impl Into<String>) -> Self {
        self.channel = Some(channel.into());
        self
    }

    pub fn with_value(mut self, value: f64) -> Self {
        self.value = value.is_finite().then_some(value);
        self
    }
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:?}", self.code)?;
        if let Some(ch) = &self.channel {
            write!(f, " [{ch}]")?;
        }
        write!(f, ": {}", self.message)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accelerance_to_receptance_divides_by_minus_omega_squared() {
        let f = 10.0;
        let w = 2.0 * std::f64::consts::PI * f;
        let frf = Frf {
            frequency_hz: vec![0.0, f],
            values: vec![Complex64::new(1.0, 0.0), Complex64::new(-w * w * 2e-6, 0.0)],
            kind: FrfKind::Accelerance,
        };
        let r = frf.to_receptance().unwrap();
        assert_eq!(r.frequency_hz, vec![f]); // f = 0 dropped
        assert!((r.values[0].re - 2e-6).abs() < 1e-18);
        assert!(r.values[0].im.abs() < 1e-18);
    }

    #[test]
    fn time_series_rejects_mismatched_channels_and_nan() {
        let a = Channel::new("a", Quantity::Force, 1.0, vec![0.0; 4]);
        let b = Channel::new("b", Quantity::Acceleration, 1.0, vec![0.0; 3]);
        let err = TimeSeries::new(100.0, 0.0, vec![a.clone(), b]).unwrap_err();
        assert!(matches!(err, SignalError::ChannelLengthMismatch { found: 3, .. }));
        let c = Channel::new("c", Quantity::Force, 1.0, vec![0.0, f64::NAN, 0.0, 0.0]);
        let err = TimeSeries::new(100.0, 0.0, vec![a, c]).unwrap_err();
        assert!(matches!(err, SignalError::NonFiniteSample { index: 1, .. }));
        assert!(TimeSeries::new(0.0, 0.0, vec![]).is_err());
    }

    #[test]
    fn concatenate_appends_samples() {
        let a = TimeSeries::new(10.0, 0.0, vec![Channel::new("x", Quantity::Force, 1.0, vec![1.0, 2.0])]).unwrap();
        let b = TimeSeries::concatenate(&[a.clone(), a]).unwrap();
        assert_eq!(b.channels[0].samples, vec![1.0, 2.0, 1.0, 2.0]);
    }
}
