//! Time-domain identification of several modes from one decay: band choice per mode, then
//! log decrement, Hilbert envelope, amplitude dependence per mode, and one parametric
//! multi-mode fit over all of them. Shared by the free-decay and the impact-test paths.
//!
//! Band per mode: the filter extends `E = min(0.4 f, ½ gap to each neighbour, distance to
//! 0.98 × Nyquist)` either side of the peak, flat over the inner half and raised-cosine over
//! the outer half, so neighbouring modes are rejected while the mode's own spectral line
//! (much narrower than E for ζ ≪ 0.1) passes untouched.
//!
//! Stationary tones: a peak whose band-passed envelope does not decay (σ ≤ 0, or less than
//! 30 % amplitude loss over its window) is a stationary line — mains hum, a running machine —
//! not a structural mode; it is dropped with a `StationaryTone` warning.
//!
//! Parametric fit: on the mean-removed decay from the onset plus a guard, low-passed above the
//! highest mode band when that is well below Nyquist (removes unmodelled higher modes), up to
//! the latest end of the per-mode windows.

use super::AnalysisOptions;
use super::amplitude::{AmplitudeDependence, amplitude_dependent_damping};
use super::damping::{
    DampingEstimate, EnvelopeFit, LogDecrement, hilbert_envelope_damping, isolate_mode, log_decrement_damping,
};
use super::filter::{Band, lowpass_zero_phase};
use super::modal_fit::{FittedMode, ModeGuess, fit_damped_sinusoids};
use super::types::{Warning, WarningCode};

/// Outcome of the time-domain methods for one mode.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DecayModeOutcome {
    pub hilbert: Option<EnvelopeFit>,
    pub log_decrement: Option<LogDecrement>,
    pub amplitude_dependence: Option<AmplitudeDependence>,
    pub parametric: Option<(FittedMode, DampingEstimate)>,
    /// The peak is a stationary tone, not a decaying mode.
    pub stationary: bool,
    /// The band envelope's level at the start of the decay over the band noise (`None`: the mode could not be
    /// isolated).
    pub snr_at_start: Option<f64>,
    /// The band envelope had not fallen to its end level by the end of the record.
    pub truncated: bool,
    /// Time from the hit to the start of the envelope's window (the band filter's guard) [s].
    pub start_delay_s: Option<f64>,
}

/// Filter bands for modes at `frequencies_hz` (sorted ascending).
pub fn mode_bands(frequencies_hz: &[f64], sample_rate_hz: f64) -> Vec<Band> {
    let nyq = 0.49 * sample_rate_hz;
    frequencies_hz
        .iter()
        .enumerate()
        .map(|(i, &f)| {
            let mut e = 0.4 * f;
            if i > 0 {
                e = e.min(0.5 * (f - frequencies_hz[i - 1]));
            }
            if i + 1 < frequencies_hz.len() {
                e = e.min(0.5 * (frequencies_hz[i + 1] - f));
            }
            e = e.min(nyq - f);
            Band::around(f, 0.5 * e, 0.5 * e)
        })
        .collect()
}

fn method_failed(warnings: &mut Vec<Warning>, channel: &str, f: f64, method: &str, why: String) {
    warnings.push(
        Warning::new(WarningCode::MethodInvalid, format!("mode at {f:.3} Hz: {method} not available: {why}"))
            .with_channel(channel)
            .with_value(f),
    );
}

/// Runs the per-mode methods and the multi-mode fit on decay `x` (SI, mean removed) whose
/// onset is sample `onset`; `fit_guard` extra samples are skipped before the parametric fit
/// (e.g. the force pulse). `damping_hints` seed the fit when a mode's envelope fit fails.
#[allow(clippy::too_many_arguments)]
pub fn analyze_decay(
    x: &[f64],
    sample_rate_hz: f64,
    onset: usize,
    fit_guard: usize,
    frequencies_hz: &[f64],
    damping_hints: &[Option<f64>],
    options: &AnalysisOptions,
    channel: &str,
    warnings: &mut Vec<Warning>,
) -> Vec<DecayModeOutcome> {
    let bands = mode_bands(frequencies_hz, sample_rate_hz);
    let mut out = vec![DecayModeOutcome::default(); frequencies_hz.len()];
    let mut window_end_samples = onset;
    for (r, (&f, band)) in frequencies_hz.iter().zip(&bands).enumerate() {
        let mode = match isolate_mode(x, sample_rate_hz, onset, band, &options.isolation) {
            Ok(m) => m,
            Err(e) => {
                method_failed(warnings, channel, f, "time-domain methods", e.to_string());
                continue;
            }
        };
        let upsample = (mode.sample_rate_hz / sample_rate_hz).round() as usize;
        out[r].snr_at_start = Some(mode.snr_at_start);
        out[r].truncated = mode.truncated;
        out[r].start_delay_s = Some(mode.time_s(mode.window.0));
        if mode.snr_at_start < 3.0 * options.isolation.min_snr {
            warnings.push(
                Warning::new(
                    WarningCode::LowSignalToNoise,
                    format!("mode at {f:.3} Hz starts only {:.1}x above its band noise", mode.snr_at_start),
                )
                .with_channel(channel)
                .with_value(mode.snr_at_start),
            );
        }
        if mode.truncated {
            warnings.push(
                Warning::new(
                    WarningCode::TruncatedDecay,
                    format!("mode at {f:.3} Hz has not decayed by the end of the record"),
                )
                .with_channel(channel)
                .with_value(f),
            );
        }
        match hilbert_envelope_damping(&mode) {
            Ok(h) => {
                let span_s = (mode.window.1 - mode.window.0) as f64 / mode.sample_rate_hz;
                if !super::error::positive(h.sigma_per_s) || h.sigma_per_s * span_s < 0.36 {
                    out[r].stationary = true;
                }
                out[r].hilbert = Some(h);
            }
            Err(e) => method_failed(warnings, channel, f, "Hilbert envelope", e.to_string()),
        }
        if out[r].stationary {
            continue;
        }
        window_end_samples = window_end_samples.max(mode.window.1 / upsample.max(1));
        match log_decrement_damping(&mode) {
            Ok(l) => out[r].log_decrement = Some(l),
            Err(e) => method_failed(warnings, channel, f, "log decrement", e.to_string()),
        }
        let fnat = out[r].hilbert.as_ref().map_or(f, |h| h.natural_frequency_hz());
        match amplitude_dependent_damping(&mode, fnat, &options.amplitude_dependence) {
            Ok(a) => out[r].amplitude_dependence = Some(a),
            Err(e) => method_failed(warnings, channel, f, "amplitude dependence", e.to_string()),
        }
    }
    if options.parametric_fit {
        parametric(
            x,
            sample_rate_hz,
            onset,
            fit_guard,
            window_end_samples,
            frequencies_hz,
            damping_hints,
            &bands,
            &mut out,
            channel,
            warnings,
        );
    }
    out
}

#[allow(clippy::too_many_arguments)]
fn parametric(
    x: &[f64],
    sample_rate_hz: f64,
    onset: usize,
    fit_guard: usize,
    end: usize,
    frequencies_hz: &[f64],
    damping_hints: &[Option<f64>],
    bands: &[Band],
    out: &mut [DecayModeOutcome],
    channel: &str,
    warnings: &mut Vec<Warning>,
) {
    let idx: Vec<usize> = (0..out.len()).filter(|&r| !out[r].stationary).collect();
    if idx.is_empty() {
        return;
    }
    let guesses: Vec<ModeGuess> = idx
        .iter()
        .map(|&r| {
            let h = out[r].hilbert.as_ref().filter(|h| h.damping.valid);
            ModeGuess {
                frequency_hz: h.map_or(frequencies_hz[r], |h| h.natural_frequency_hz()),
                damping_ratio: h
                    .map(|h| h.damping.damping_ratio)
                    .or(damping_hints[r])
                    .filter(|z| *z > 0.0 && *z < 0.5)
                    .unwrap_or(0.01),
            }
        })
        .collect();
    let top = idx.iter().map(|&r| bands[r].stop_high_hz).fold(0.0, f64::max);
    let nyq = 0.5 * sample_rate_hz;
    let (signal, guard, bandwidth) = if 1.3 * top < 0.9 * nyq {
        match lowpass_zero_phase(x, sample_rate_hz, top, 1.3 * top) {
            Ok(y) => (y, ((4.0 / (0.3 * top)) * sample_rate_hz).ceil() as usize, Some(1.15 * top)),
            Err(e) => {
                method_failed(warnings, channel, frequencies_hz[idx[0]], "parametric fit", e.to_string());
                return;
            }
        }
    } else {
        (x.to_vec(), 0, None)
    };
    let start = onset + fit_guard.max(guard).max(10);
    let end = end.min(signal.len());
    if end <= start {
        method_failed(
            warnings,
            channel,
            frequencies_hz[idx[0]],
            "parametric fit",
            "no samples between the guard time and the end of the decay windows".into(),
        );
        return;
    }
    match fit_damped_sinusoids(&signal[start..end], sample_rate_hz, &guesses, bandwidth) {
        Ok(fit) => {
            if !fit.converged {
                warnings.push(
                    Warning::new(
                        WarningCode::FitNotConverged,
                        format!("parametric multi-mode fit: {}", fit.termination),
                    )
                    .with_channel(channel),
                );
            }
            for (k, &r) in idx.iter().enumerate() {
                let m = fit.modes[k];
                let mut notes = Vec::new();
                let mut valid = fit.converged;
                if !fit.converged {
                    notes.push(format!("fit did not converge ({})", fit.termination));
                }
                if (m.natural_frequency_hz / guesses[k].frequency_hz - 1.0).abs() > 0.05 {
                    valid = false;
                    notes.push(format!(
                        "fitted frequency {:.3} Hz moved > 5 % from the start value {:.3} Hz",
                        m.natural_frequency_hz, guesses[k].frequency_hz
                    ));
                }
                if !(m.damping_ratio > 0.0 && m.damping_ratio < 0.5) || m.damping_std > 0.5 * m.damping_ratio {
                    valid = false;
                    notes.push(format!("damping {:.3e} ± {:.1e} not determined", m.damping_ratio, m.damping_std));
                }
                out[r].parametric = Some((
                    m,
                    DampingEstimate { damping_ratio: m.damping_ratio, std_uncertainty: m.damping_std, valid, notes },
                ));
            }
        }
        Err(e) => method_failed(warnings, channel, frequencies_hz[idx[0]], "parametric fit", e.to_string()),
    }
}
