//! Top level: `analyze_recording` turns one [`Recording`] into modal data — per mode the
//! natural frequency (with uncertainty), the damping ratio by every applicable method (value,
//! uncertainty, validity), amplitude, stiffness, amplitude dependence — plus warnings and
//! bounded plotting arrays.
//!
//! Paths (chosen by [`AnalysisKind`], `Auto` = impact if a force channel exists, else free
//! decay):
//! * **Impact**: hits are found in the force channel (several hits in one long record are
//!   segmented into equal-length records), checked for double hits / short pre-trigger /
//!   clipping, windowed (force window; exponential window on both channels only if the response
//!   has not decayed), averaged into H1/H2/coherence; modes are picked on |H1| receptance,
//!   damped by half-power (corrected for the exponential window) and, in the time domain, from
//!   the strongest hit's response. Stiffness by thesis Eqs. (36)–(37) and `1/(2ζ|H|)`.
//! * **Free decay** (no force): onset from the response, analysis after any clipped part;
//!   modes from the boxcar amplitude spectrum of the decay (zero-padded), damping by
//!   half-power, log decrement, Hilbert envelope and the parametric fit. No stiffness (no force).
//! * **FRF** recordings: peaks, half-power damping, stiffness.
//! * **Cutting**: RMS / spectrum / dominant frequency / stable verdict.

use super::analysis_types::{
    AnalysisKind, AnalysisOptions, CuttingSummary, DampingByMethod, Estimate, ExponentialWindow, ModeResult,
    RecordingAnalysis,
};
use super::cutting::analyze_cutting;
use super::damping::{DampingEstimate, half_power_damping};
use super::decay_modes::{DecayModeOutcome, analyze_decay};
use super::error::SignalError;
use super::impact::{frf_mode, impact};
use super::outputs::{clipping_warning, plot_from, resolution_warning};
use super::preprocess::{Detrend, detrend, response_onset};
use super::spectrum::{PeakCriteria, amplitude_spectrum, find_peaks};
use super::types::{Channel, Frf, Quantity, Recording, RecordingData, TimeSeries, Warning, WarningCode};
/// Analyses one recording.
pub fn analyze_recording(recording: &Recording, options: &AnalysisOptions) -> Result<RecordingAnalysis, SignalError> {
    match &recording.data {
        RecordingData::Frf(frf) => analyze_frf(&recording.name, frf, options),
        RecordingData::TimeSeries(ts) => {
            ts.validate()?;
            let force = ts.channel_by_quantity(Quantity::Force);
            let response = ts.channels.iter().find(|c| c.quantity != Quantity::Force).ok_or_else(|| {
                SignalError::MissingChannel {
                    what: "response",
                    reason: "no acceleration, velocity or displacement channel".into(),
                }
            })?;
            let kind = match (options.kind, force) {
                (AnalysisKind::Auto | AnalysisKind::Impact, Some(_)) => AnalysisKind::Impact,
                (AnalysisKind::Impact, None) => return Err(missing_force()),
                (_, None) if options.require_force => return Err(missing_force()),
                (AnalysisKind::Auto, None) => AnalysisKind::FreeDecay,
                (k, _) => k,
            };
            if ts.len() < MIN_SAMPLES {
                return Err(SignalError::TooFewSamples {
                    channel: response.name.clone(),
                    found: ts.len(),
                    min: MIN_SAMPLES,
                    purpose: "an analysis",
                });
            }
            check_not_constant(response)?;
            let mut out = RecordingAnalysis::new(&recording.name, kind);
            out.sample_rate_hz = Some(ts.sample_rate_hz);
            match kind {
                AnalysisKind::Cutting => cutting(ts, response, options, &mut out)?,
                AnalysisKind::Impact => {
                    let force = force.ok_or_else(missing_force)?;
                    check_not_constant(force)?;
                    match impact(ts, force, response, options, &recording.meta.chain, &mut out) {
                        Err(e @ SignalError::NoSignificantMode { .. }) => {
                            out = noise_limited_retry(ts, force, response, options, recording, kind).ok_or(e)?;
                        }
                        r => r?,
                    }
                }
                _ => free_decay(ts, response, options, &mut out)?,
            }
            Ok(out)
        }
    }
}

/// The second chance of an impact record in which no mode was significant over the whole record: a response that
/// rings for a few milliseconds of a record seconds long (a well-damped mode at a short overhang: ζ = 0.025 at
/// 3.2 kHz decays in 2 ms) leaves its spectrum under the noise of every other sample. When the response has died into
/// its noise well before the end (the last sample standing 5 robust standard deviations out lies in the first eighth
/// of the record after the hit), the analysis is run again under a *noise-limiting* exponential window whose time
/// constant is that ring time (at least 10 ms): the noise after the ring is weighted down, and the window's added
/// decay 1/τ is subtracted exactly from every pole as for any exponential window. Only with the automatic window
/// (a user's own window choice is kept); the original error stands when the retry finds nothing either.
fn noise_limited_retry(
    ts: &TimeSeries,
    force: &Channel,
    response: &Channel,
    options: &AnalysisOptions,
    recording: &Recording,
    kind: AnalysisKind,
) -> Option<RecordingAnalysis> {
    if !matches!(options.exponential_window, ExponentialWindow::Auto { .. }) {
        return None;
    }
    let fs = ts.sample_rate_hz;
    let f = force.samples_si();
    let y = response.samples_si();
    let onset = f.iter().enumerate().max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))?.0;
    let (centre, mad) = super::stats::median_mad(&y)?;
    if mad <= 0.0 {
        return None;
    }
    let last = (onset..y.len()).rev().find(|&i| (y[i] - centre).abs() > 5.0 * mad)?;
    let ring_s = (last - onset) as f64 / fs;
    let after_s = (y.len() - onset) as f64 / fs;
    if ring_s > after_s / 8.0 {
        return None;
    }
    let tau_s = ring_s.max(0.01);
    let retry_options =
        AnalysisOptions { exponential_window: ExponentialWindow::TimeConstant { tau_s }, ..options.clone() };
    let mut out = RecordingAnalysis::new(&recording.name, kind);
    out.sample_rate_hz = Some(fs);
    impact(ts, force, response, &retry_options, &recording.meta.chain, &mut out).ok()?;
    out.warnings.push(
        Warning::new(
            WarningCode::ExponentialWindowCorrected,
            format!(
                "no mode was significant over the whole record: the response rings above its noise for {ring_s:.4} s of \
                 the {after_s:.3} s after the hit, so it was analysed under a noise-limiting exponential window \
                 (tau = {tau_s:.4} s, its added decay subtracted from every pole)"
            ),
        )
        .with_channel(&response.name)
        .with_value(tau_s),
    );
    Some(out)
}

/// Shortest record worth analysing (a few cycles of anything above the 5-bin range floor).
const MIN_SAMPLES: usize = 64;

fn missing_force() -> SignalError {
    SignalError::MissingChannel {
        what: "force",
        reason: "H1/H2 estimation (impact analysis) was requested but the recording has no force channel".into(),
    }
}

fn check_not_constant(ch: &Channel) -> Result<(), SignalError> {
    let first = ch.samples.first().copied().unwrap_or(0.0);
    if ch.samples.iter().all(|v| *v == first) {
        return Err(SignalError::ConstantSignal { channel: ch.name.clone(), value: first });
    }
    Ok(())
}

pub(crate) fn search_range(options: &AnalysisOptions, resolution_hz: f64, fs: f64) -> (f64, f64) {
    options.frequency_range_hz.unwrap_or((5.0 * resolution_hz, 0.4 * fs))
}

pub(crate) fn criteria(options: &AnalysisOptions, range: (f64, f64), resolution_hz: f64) -> PeakCriteria {
    PeakCriteria {
        low_hz: range.0,
        high_hz: range.1,
        min_prominence_db: options.min_prominence_db,
        max_peaks: options.max_modes,
        min_separation_hz: options.min_mode_separation_hz.unwrap_or(3.0 * resolution_hz),
        resolution_hz,
    }
}

pub(crate) fn fewer_modes_warning(out: &mut RecordingAnalysis, found: usize, wanted: usize) {
    if found < wanted {
        out.warnings.push(
            Warning::new(
                WarningCode::FewerModesThanRequested,
                format!("{found} modes found, up to {wanted} requested"),
            )
            .with_value(found as f64),
        );
    }
}

/// Combines the time-domain outcome into a mode result.
pub(crate) fn mode_from_decay(
    peak_frequency_hz: f64,
    prominence_db: f64,
    spectral_uncertainty_hz: f64,
    outcome: DecayModeOutcome,
    half_power: Option<DampingEstimate>,
    si_unit: &'static str,
) -> ModeResult {
    let mut frequency_hz = Estimate { value: peak_frequency_hz, std_uncertainty: spectral_uncertainty_hz, valid: true };
    if let Some(h) = outcome.hilbert.as_ref().filter(|h| h.damping.valid) {
        frequency_hz =
            Estimate { value: h.natural_frequency_hz(), std_uncertainty: h.damped_frequency_std_hz, valid: true };
    }
    if let Some((m, _)) = outcome.parametric.as_ref().filter(|(_, d)| d.valid) {
        frequency_hz =
            Estimate { value: m.natural_frequency_hz, std_uncertainty: m.natural_frequency_std_hz, valid: true };
    }
    ModeResult {
        frequency_hz,
        peak_frequency_hz,
        prominence_db,
        amplitude: outcome.hilbert.as_ref().map_or(0.0, |h| h.amplitude_at_onset),
        amplitude_unit: si_unit,
        damping: DampingByMethod {
            log_decrement: outcome.log_decrement.map(|l| l.damping),
            half_power,
            hilbert_envelope: outcome.hilbert.map(|h| h.damping),
            parametric: outcome.parametric.map(|(_, d)| d),
            modal_fit: None,
        },
        coherence_at_peak: None,
        stiffness: None,
        amplitude_dependence: outcome.amplitude_dependence.map(|mut a| {
            a.amplitude_unit = si_unit;
            a
        }),
        identification: None,
    }
}

fn free_decay(
    ts: &TimeSeries,
    response: &Channel,
    options: &AnalysisOptions,
    out: &mut RecordingAnalysis,
) -> Result<(), SignalError> {
    let fs = ts.sample_rate_hz;
    let mut x = response.samples_si();
    detrend(&mut x, Detrend::Mean);
    let mut start = 0;
    if let Some((w, last)) = clipping_warning(&x, response, ts, options.clipping_min_run) {
        // Use only the part after the last saturated sample (plus 10 ms for the sensor to
        // recover); a clipped decay is not a decay.
        start = last + 1 + (0.01 * fs).ceil() as usize;
        out.warnings.push(w);
    }
    if start + 64 >= x.len() {
        return Err(SignalError::TooFewSamples {
            channel: response.name.clone(),
            found: x.len().saturating_sub(start),
            min: 64,
            purpose: "a free-decay analysis after the clipped part",
        });
    }
    let onset = start + response_onset(&x[start..], options.trigger_fraction)?;
    out.analysis_start_s = Some(ts.time_s(onset));
    let seg = &x[onset..];
    let spec = amplitude_spectrum(seg, fs, options.spectrum_window, options.zero_pad_factor)?;
    let range = search_range(options, spec.raw_resolution_hz, fs);
    let peaks = find_peaks(&spec.frequency_hz, &spec.amplitude, &criteria(options, range, spec.raw_resolution_hz))?;
    if peaks.is_empty() {
        return Err(SignalError::NoModesFound {
            low_hz: range.0,
            high_hz: range.1,
            min_prominence_db: options.min_prominence_db,
        });
    }
    let freqs: Vec<f64> = peaks.iter().map(|p| p.frequency_hz).collect();
    let half_powers: Vec<Option<DampingEstimate>> = peaks
        .iter()
        .map(|p| {
            match half_power_damping(
                &spec.frequency_hz,
                &spec.amplitude,
                p.index,
                spec.raw_resolution_hz,
                options.half_power_min_bins,
            ) {
                Ok(hp) => {
                    if !hp.damping.valid {
                        out.warnings.push(resolution_warning(&response.name, &hp));
                    }
                    Some(hp.damping)
                }
                Err(e) => {
                    out.warnings.push(
                        Warning::new(
                            WarningCode::MethodInvalid,
                            format!("mode at {:.3} Hz: half-power: {e}", p.frequency_hz),
                        )
                        .with_channel(&response.name),
                    );
                    None
                }
            }
        })
        .collect();
    let hints: Vec<Option<f64>> = half_powers.iter().map(|h| h.as_ref().map(|d| d.damping_ratio)).collect();
    let outcomes = analyze_decay(&x, fs, onset, 0, &freqs, &hints, options, &response.name, &mut out.warnings);
    for ((peak, outcome), hp) in peaks.iter().zip(outcomes).zip(half_powers) {
        if outcome.stationary {
            out.warnings.push(stationary_warning(&response.name, peak.frequency_hz));
            continue;
        }
        out.modes.push(mode_from_decay(
            peak.frequency_hz,
            peak.prominence_db,
            spec.bin_hz / 12f64.sqrt(),
            outcome,
            hp,
            response.quantity.si_unit(),
        ));
    }
    let found = out.modes.len();
    fewer_modes_warning(out, found, options.max_modes);
    let (plot, _) =
        plot_from(&spec.frequency_hz, &spec.amplitude, response.quantity.si_unit(), options.max_plot_points);
    out.plot = plot;
    Ok(())
}

pub(crate) fn stationary_warning(channel: &str, f: f64) -> Warning {
    Warning::new(
        WarningCode::StationaryTone,
        format!("peak at {f:.3} Hz does not decay: stationary tone (e.g. mains), not a mode; dropped"),
    )
    .with_channel(channel)
    .with_value(f)
}

fn cutting(
    ts: &TimeSeries,
    response: &Channel,
    options: &AnalysisOptions,
    out: &mut RecordingAnalysis,
) -> Result<(), SignalError> {
    if response.quantity != Quantity::Acceleration {
        return Err(SignalError::MissingChannel {
            what: "acceleration",
            reason: format!(
                "cutting verdict needs acceleration, channel '{}' is {}",
                response.name,
                response.quantity.name()
            ),
        });
    }
    let fs = ts.sample_rate_hz;
    let a = response.samples_si();
    if let Some((w, _)) = clipping_warning(&a, response, ts, options.clipping_min_run) {
        out.warnings.push(w);
    }
    let range = options.frequency_range_hz.unwrap_or((1.0, 0.4 * fs));
    let c = analyze_cutting(&a, fs, range, options.cutting_threshold_rms_m_s2)?;
    if !c.stable {
        out.warnings.push(
            Warning::new(
                WarningCode::ChatterDetected,
                format!(
                    "acceleration RMS {:.1} m/s^2 >= {:.1} m/s^2: unstable cut (chatter at {:.1} Hz)",
                    c.accel_rms_m_s2, c.threshold_rms_m_s2, c.dominant_frequency_hz
                ),
            )
            .with_channel(&response.name)
            .with_value(c.accel_rms_m_s2),
        );
    }
    out.cutting = Some(CuttingSummary {
        accel_rms_m_s2: c.accel_rms_m_s2,
        dominant_frequency_hz: c.dominant_frequency_hz,
        threshold_rms_m_s2: c.threshold_rms_m_s2,
        stable: c.stable,
    });
    let (plot, _) = plot_from(&c.frequency_hz, &c.amplitude_m_s2, "m/s^2", options.max_plot_points);
    out.plot = plot;
    Ok(())
}

fn analyze_frf(name: &str, frf: &Frf, options: &AnalysisOptions) -> Result<RecordingAnalysis, SignalError> {
    let mut out = RecordingAnalysis::new(name, AnalysisKind::Frf);
    let rec = frf.to_receptance()?;
    let mag: Vec<f64> = rec.values.iter().map(|v| v.norm()).collect();
    if rec.frequency_hz.len() < 5 {
        return Err(SignalError::InvalidFrf {
            reason: format!("{} points, at least 5 needed", rec.frequency_hz.len()),
        });
    }
    let df = rec.frequency_hz[1] - rec.frequency_hz[0];
    let range =
        options.frequency_range_hz.unwrap_or((rec.frequency_hz[0], rec.frequency_hz[rec.frequency_hz.len() - 1]));
    let peaks = find_peaks(&rec.frequency_hz, &mag, &criteria(options, range, df))?;
    if peaks.is_empty() {
        return Err(SignalError::NoModesFound {
            low_hz: range.0,
            high_hz: range.1,
            min_prominence_db: options.min_prominence_db,
        });
    }
    for p in &peaks {
        out.modes.push(frf_mode(&rec, &mag, p, df, None, None, options, "frf", &mut out.warnings));
    }
    let found = out.modes.len();
    fewer_modes_warning(&mut out, found, options.max_modes);
    let (mut plot, idx) = plot_from(&rec.frequency_hz, &mag, "m/N", options.max_plot_points);
    plot.phase_rad = Some(idx.iter().map(|&i| rec.values[i].arg()).collect());
    out.plot = plot;
    Ok(out)
}
