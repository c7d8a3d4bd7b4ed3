//! Impact-test path of `analyze_recording`.
//!
//! 1. **Hits**: pulses in the force channel (several hits in one long record are cut into equal-length records); a
//!    pulse counts as a hit only if it stands ≥ 20 robust standard deviations above the force channel's noise (a
//!    record where the hammer missed is refused, not analysed as noise); checks for double hits, short pre-trigger and
//!    clipping.
//! 2. **Spectra**: force window on the force, and, only if the response has not decayed within the record, one
//!    exponential window on both channels (its added decay 1/τ is subtracted exactly from every pole). A declared
//!    filter on one channel only is divided out of H1; a filter on both channels cancels and needs nothing.
//! 3. **Noise floor** of the response channel from the record itself ([`super::noise`]).
//! 4. **Modes** by the greedy significance test and the rational-fraction fit of H1 ([`super::modal_id`]): a line is a
//!    mode only when it is significant at the family-wise false-alarm rate `false_alarm_rate` (default 10⁻³ per
//!    record) against the noise floor, decays, and is resolved from its neighbours. Frequency, damping, modal
//!    constant (amplitude and phase) come from that fit, read at the identified pole.
//! 5. **Stationary tones** (mains hum, a running machine) are dropped: a tone is there before the hit (a sinusoid fit
//!    over the pre-trigger) or does not decay over the record while the fitted pole says it should.
//!    **One mode whose decay is not exponential** (dry friction: a linear envelope), which the fit describes as a
//!    comb of close poles, is merged back into one mode ([`super::satellites`]).
//!    **A line the time domain does not see** is dropped: on the strongest hit its band envelope starts below
//!    `WEAK_START_SNR` (2) times the band noise and does not decay over the record, although its pole says it
//!    still rings (more than 1/e of its amplitude) when the envelope's window starts.
//! 6. **Harmonics**: a weaker line at an integer multiple (2…8) of a stronger mode, within the frequency uncertainty,
//!    is reported as a harmonic (a nonlinearity hint), not as a mode.
//! 7. Half-power damping, stiffness (thesis Eqs. 36–37), coherence, and the time-domain methods (log decrement,
//!    Hilbert envelope, parametric decay fit, damping against amplitude) on the strongest hit's response, as extra
//!    evidence; their failure (e.g. a decay of 25 samples) never removes a mode (only the unseen-line test of 5
//!    does, when the envelope was measured).
//! 8. With several hits, every mode is refitted hit by hit and the spread reported ([`HitConsistency`]).

use rustfft::num_complex::Complex64;

use super::analysis_types::{
    AnalysisOptions, DampingByMethod, DetectionSummary, Estimate, ExponentialWindow, Harmonic, ModeIdentification,
    ModeResult, RecordingAnalysis, RejectedLine,
};
use super::chain::MeasurementChain;
use super::damping::{DampingEstimate, half_power_damping};
use super::decay_modes::analyze_decay;
use super::error::SignalError;
use super::line_checks::{HitCut, hit_consistency, stationary};
use super::modal_id::{HitSpectrum, IdentifyOptions, identify, poles_receptance};
use super::noise::noise_floor;
use super::outputs::{clipping_warning, plot_from, resolution_warning};
use super::preprocess::{
    Pulse, check_pretrigger, detect_double_hit, exponential_tau_for_end_value, exponential_window,
    exponential_window_added_damping, find_pulses, force_window,
};
use super::spectrum::{Peak, real_fft};
use super::stats::median_mad;
use super::stiffness::stiffness_estimate;
use super::types::{Channel, Frf, FrfKind, TimeSeries, Warning, WarningCode};

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

/// Mode from a receptance FRF peak: half-power (minus exponential-window damping), amplitude, stiffness, coherence.
#[allow(clippy::too_many_arguments)]
pub(crate) fn frf_mode(
    rec: &Frf,
    mag: &[f64],
    peak: &Peak,
    resolution_hz: f64,
    coherence: Option<&[f64]>,
    exp_tau_s: Option<f64>,
    options: &AnalysisOptions,
    channel: &str,
    warnings: &mut Vec<Warning>,
) -> ModeResult {
    let hp_est = half_power(rec, mag, peak.index, resolution_hz, exp_tau_s, options, channel, warnings);
    let coherence_at_peak = coherence.map(|c| c[peak.index]);
    coherence_warning(coherence_at_peak, peak.frequency_hz, options, channel, warnings);
    // Accelerance peak near the mode (within ±2 bins of the receptance peak).
    let w = |i: usize| TWO_PI * rec.frequency_hz[i];
    let lo = peak.index.saturating_sub(2);
    let hi = (peak.index + 3).min(mag.len());
    let (acc_i, acc_peak) = (lo..hi)
        .map(|i| (i, mag[i] * w(i) * w(i)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap_or((peak.index, mag[peak.index] * w(peak.index).powi(2)));
    let stiffness = hp_est
        .as_ref()
        .filter(|d| d.damping_ratio > 0.0)
        .and_then(|d| stiffness_estimate(acc_peak, rec.frequency_hz[acc_i], peak.magnitude, d.damping_ratio).ok());
    ModeResult {
        frequency_hz: Estimate {
            value: peak.frequency_hz,
            std_uncertainty: (rec.frequency_hz[1] - rec.frequency_hz[0]) / 12f64.sqrt(),
            valid: true,
        },
        peak_frequency_hz: peak.frequency_hz,
        prominence_db: peak.prominence_db,
        damping: DampingByMethod { half_power: hp_est, ..Default::default() },
        amplitude: peak.magnitude,
        amplitude_unit: "m/N",
        coherence_at_peak,
        stiffness,
        amplitude_dependence: None,
        identification: None,
    }
}

#[allow(clippy::too_many_arguments)]
fn half_power(
    rec: &Frf,
    mag: &[f64],
    index: usize,
    resolution_hz: f64,
    exp_tau_s: Option<f64>,
    options: &AnalysisOptions,
    channel: &str,
    warnings: &mut Vec<Warning>,
) -> Option<DampingEstimate> {
    match half_power_damping(&rec.frequency_hz, mag, index, resolution_hz, options.half_power_min_bins) {
        Ok(mut hp) => {
            if let Some(tau) = exp_tau_s
                && let Ok(added) = exponential_window_added_damping(tau, hp.peak_frequency_hz)
            {
                let corrected = hp.damping.damping_ratio - added;
                hp.damping.notes.push(format!("exponential window (tau = {tau:.4} s) added {added:.3e}; subtracted"));
                if !super::error::positive(corrected) {
                    hp.damping.valid = false;
                    hp.damping.notes.push("correction leaves no positive damping: window too strong".into());
                }
                hp.damping.damping_ratio = corrected;
            }
            if hp.width_bins < options.half_power_min_bins {
                warnings.push(resolution_warning(channel, &hp));
            }
            Some(hp.damping)
        }
        Err(e) => {
            warnings.push(
                Warning::new(
                    WarningCode::MethodInvalid,
                    format!("mode at {:.3} Hz: half-power: {e}", rec.frequency_hz[index]),
                )
                .with_channel(channel),
            );
            None
        }
    }
}

fn coherence_warning(
    coherence: Option<f64>,
    frequency_hz: f64,
    options: &AnalysisOptions,
    channel: &str,
    warnings: &mut Vec<Warning>,
) {
    if let Some(c) = coherence
        && c < options.min_coherence
    {
        warnings.push(
            Warning::new(
                WarningCode::LowCoherence,
                format!("coherence {c:.3} at the mode at {frequency_hz:.3} Hz is below {}", options.min_coherence),
            )
            .with_channel(channel)
            .with_value(c),
        );
    }
}

/// Robust standard deviation of `x` (1.4826 × median absolute deviation from the median).
fn robust_std(x: &[f64]) -> f64 {
    median_mad(x).map_or(0.0, |(_, s)| s)
}

pub(crate) fn impact(
    ts: &TimeSeries,
    force_ch: &Channel,
    response_ch: &Channel,
    options: &AnalysisOptions,
    chain: &MeasurementChain,
    out: &mut RecordingAnalysis,
) -> Result<(), SignalError> {
    let fs = ts.sample_rate_hz;
    let kind = FrfKind::from_response(response_ch.quantity).ok_or_else(|| SignalError::MissingChannel {
        what: "response",
        reason: "response channel must be acceleration, velocity or displacement".into(),
    })?;
    let order = response_ch.quantity.derivative_order().unwrap_or(2);
    let f = force_ch.samples_si();
    let mut y = response_ch.samples_si();
    for (ch, sig) in [(force_ch, &f), (response_ch, &y)] {
        if let Some((w, _)) = clipping_warning(sig, ch, ts, options.clipping_min_run) {
            out.warnings.push(w);
        }
    }
    let pulses = find_pulses(&f, fs, options.hit_threshold_fraction, options.min_hit_spacing_s)?;
    let first = *pulses.first().ok_or_else(|| SignalError::NoHitFound {
        channel: force_ch.name.clone(),
        reason: "force channel has no pulse above the hit threshold".into(),
    })?;
    // A hit must stand out of the force channel's own noise; otherwise the hammer missed and the "pulse" is noise.
    let force_noise = robust_std(&f);
    let strongest_peak = pulses.iter().map(|p| p.peak_value.abs()).fold(0.0, f64::max);
    if force_noise > 0.0 && strongest_peak < 20.0 * force_noise {
        return Err(SignalError::NoHitFound {
            channel: force_ch.name.clone(),
            reason: format!(
                "the largest force excursion ({strongest_peak:.4} N) is only {:.1} times the channel's noise \
                 ({force_noise:.2e} N robust std): no hammer hit in this record",
                strongest_peak / force_noise
            ),
        });
    }
    let pre = first.onset_index.min((0.01 * fs).ceil() as usize);
    if let Some(w) = check_pretrigger(first.onset_index, fs, options.min_pretrigger_s, &force_ch.name) {
        out.warnings.push(w);
    }
    let n = f.len();
    let mut len = n - (pulses[pulses.len() - 1].onset_index - pre);
    for w in pulses.windows(2) {
        len = len.min(w[1].onset_index - w[0].onset_index);
    }
    if len < 64 {
        return Err(SignalError::TooFewSamples {
            channel: force_ch.name.clone(),
            found: len,
            min: 64,
            purpose: "samples per hit record",
        });
    }
    // Response baseline from the pre-trigger of the first hit (or the record mean).
    let base = if first.onset_index > 16 {
        y[..first.onset_index].iter().sum::<f64>() / first.onset_index as f64
    } else {
        y.iter().sum::<f64>() / n as f64
    };
    y.iter_mut().for_each(|v| *v -= base);
    // the response channel's noise floor, measured from the record itself
    let nf = noise_floor(&y, fs)?;
    let noise_std = nf.rms();
    let mut cuts = Vec::with_capacity(pulses.len());
    let mut tau_used: Option<f64> = None;
    let mut strongest = 0;
    for (j, p) in pulses.iter().enumerate() {
        let s = p.onset_index - pre;
        let fr: Vec<f64> = f[s..s + len].iter().map(|v| v - p.baseline).collect();
        let yr = y[s..s + len].to_vec();
        let local =
            Pulse { onset_index: pre, peak_index: p.peak_index - s, end_index: (p.end_index - s).min(len - 1), ..*p };
        let width = local.width_samples();
        if let Some((idx, ratio)) =
            detect_double_hit(&fr, fs, &local, options.double_hit_fraction, (2 * width) as f64 / fs, len)
        {
            out.warnings.push(
                Warning::new(
                    WarningCode::DoubleHit,
                    format!(
                        "hit {j}: second force pulse of {:.0} % of the first at {:.4} s after the onset",
                        100.0 * ratio,
                        (idx - pre) as f64 / fs
                    ),
                )
                .with_channel(&force_ch.name)
                .with_value(ratio),
            );
        }
        if p.peak_value.abs() > pulses[strongest].peak_value.abs() {
            strongest = j;
        }
        out.hit_peaks_n.push(p.peak_value.abs());
        // Exponential window only if the response has not decayed within the record: its last 5 % still carries
        // clearly more than the channel's noise (and more than 1 % of the peak).
        let peak_y = yr.iter().map(|v| v.abs()).fold(0.0, f64::max);
        let tail = &yr[len - len / 20..];
        let tail_rms = (tail.iter().map(|v| v * v).sum::<f64>() / tail.len() as f64).sqrt();
        let undecayed = tail_rms > 0.01 * peak_y && tail_rms > 3.0 * noise_std;
        let after_s = (len - pre) as f64 / fs;
        let tau = match options.exponential_window {
            ExponentialWindow::Off => {
                if undecayed {
                    out.warnings.push(
                        Warning::new(
                            WarningCode::TruncatedDecay,
                            format!(
                                "hit {j}: response tail RMS is {:.1} % of its peak and no exponential window is allowed: leakage",
                                100.0 * tail_rms / peak_y
                            ),
                        )
                        .with_channel(&response_ch.name),
                    );
                }
                None
            }
            ExponentialWindow::Auto { end_value } => {
                if undecayed {
                    Some(tau_used.map_or_else(|| exponential_tau_for_end_value(after_s, end_value), Ok)?)
                } else {
                    tau_used
                }
            }
            ExponentialWindow::TimeConstant { tau_s } => Some(tau_s),
        };
        if tau.is_some() {
            tau_used = tau;
        }
        let fw = if options.force_window {
            force_window(len, &local, width.div_ceil(2).max(2), width.max(2))
        } else {
            vec![1.0; len]
        };
        cuts.push(HitCut { force: fr, response: yr, force_window: fw, pulse: local });
    }
    let ew = match tau_used {
        Some(tau) => exponential_window(len, pre, fs, tau)?,
        None => vec![1.0; len],
    };
    if let Some(tau) = tau_used {
        out.warnings.push(
            Warning::new(
                WarningCode::ExponentialWindowCorrected,
                format!(
                    "exponential window tau = {tau:.4} s on both channels; its added decay 1/tau is subtracted from \
                     every fitted pole (and 1/(tau*omega_n) from half-power values)"
                ),
            )
            .with_value(tau),
        );
    }
    out.exponential_tau_s = tau_used;
    out.hits = cuts.len();
    out.analysis_start_s = Some(ts.time_s(first.onset_index));
    if cuts.len() == 1 {
        out.warnings.push(Warning::new(
            WarningCode::SingleAverage,
            "one hit: coherence is 1 by construction and says nothing about noise",
        ));
    }

    // spectra, with the declared chain divided out of the response
    let bins = len / 2 + 1;
    let df = fs / len as f64;
    let freq: Vec<f64> = (0..bins).map(|k| k as f64 * df).collect();
    let factor: Vec<Complex64> = freq.iter().map(|&fr| chain.h1_factor(fr)).collect();
    let spectra: Vec<HitSpectrum> = cuts
        .iter()
        .map(|c| {
            let fwin: Vec<f64> = c.force.iter().zip(&c.force_window).zip(&ew).map(|((a, b), w)| a * b * w).collect();
            let ywin: Vec<f64> = c.response.iter().zip(&ew).map(|(a, w)| a * w).collect();
            let fy = real_fft(&fwin, len);
            let yy: Vec<Complex64> = real_fft(&ywin, len).iter().zip(&factor).map(|(v, g)| v / g).collect();
            HitSpectrum { force: fy, response: yy }
        })
        .collect();
    let sum_w2: f64 = ew.iter().map(|w| w * w).sum();
    let noise_power: Vec<f64> =
        freq.iter().zip(&factor).map(|(&fr, g)| nf.at(fr) * sum_w2 / g.norm_sqr().max(1e-300)).collect();
    let band_hz = options.frequency_range_hz.unwrap_or((5.0 * df, 0.45 * fs));
    let id = identify(
        &freq,
        &spectra,
        &noise_power,
        order,
        &IdentifyOptions { false_alarm: options.false_alarm_rate, max_modes: options.max_modes, band_hz },
    )?;
    out.detection = Some(DetectionSummary {
        false_alarm_rate: options.false_alarm_rate,
        threshold: id.threshold,
        bins_searched: id.bins_searched,
        band_hz,
        noise_rms: nf.rms(),
        final_max_statistic: id.final_max_statistic,
    });
    out.rejected_lines =
        id.rejected.iter().map(|r| RejectedLine { frequency_hz: r.frequency_hz, reason: r.reason.clone() }).collect();

    // receptance FRF for plots, half-power and coherence
    let est = super::frf_est::estimate_frf(
        &cuts
            .iter()
            .map(|c| super::frf_est::HitRecord {
                force: c.force.iter().zip(&c.force_window).zip(&ew).map(|((a, b), w)| a * b * w).collect(),
                response: c.response.iter().zip(&ew).map(|(a, w)| a * w).collect(),
            })
            .collect::<Vec<_>>(),
        fs,
        kind,
    )?;
    let mut h1 = est.h1_frf();
    for (v, g) in h1.values.iter_mut().zip(&est.frequency_hz) {
        *v /= chain.h1_factor(*g);
    }
    let rec = h1.to_receptance()?;
    let mag: Vec<f64> = rec.values.iter().map(|v| v.norm()).collect();

    // poles with the exponential window's decay removed
    let shift = tau_used.map_or(0.0, |t| 1.0 / t);
    let mut poles: Vec<(super::modal_id::FittedPole, &super::modal_id::IdentifiedMode)> = Vec::new();
    for m in &id.modes {
        let mut p = m.pole;
        if shift > 0.0 {
            let lam = p.lambda();
            let sigma = -lam.re - shift;
            if sigma <= 0.0 {
                out.rejected_lines.push(RejectedLine {
                    frequency_hz: p.frequency_hz,
                    reason: "no decay left once the exponential window's is removed: not a mode".into(),
                });
                continue;
            }
            let wn = sigma.hypot(lam.im);
            let z_std_rel = p.damping_std / p.damping_ratio;
            p.frequency_hz = wn / TWO_PI;
            p.damping_ratio = sigma / wn;
            p.damping_std = z_std_rel * (-lam.re) / wn;
            p.modal_constant = Complex64::new(0.0, 2.0 * lam.im) * p.residue;
        }
        poles.push((p, m));
    }
    // stationary tones
    let first_cut = &cuts[0];
    let mut kept = Vec::with_capacity(poles.len());
    for (p, m) in poles {
        match stationary(first_cut, fs, &p, noise_std, len) {
            Some(why) => {
                out.warnings.push(
                    Warning::new(
                        WarningCode::StationaryTone,
                        format!(
                            "line at {:.3} Hz is a stationary tone (e.g. mains), not a mode: {why}",
                            p.frequency_hz
                        ),
                    )
                    .with_channel(&response_ch.name)
                    .with_value(p.frequency_hz),
                );
            }
            None => kept.push((p, m)),
        }
    }
    // one mode with a non-exponential decay, fitted as a comb of close poles, is one mode again
    let ring = super::satellites::RingRecord {
        response: &first_cut.response,
        sample_rate_hz: fs,
        onset: first_cut.pulse.onset_index,
        after_pulse: first_cut.pulse.end_index + 1,
    };
    let merged = super::satellites::merge_nonexponential(&kept.iter().map(|k| k.0).collect::<Vec<_>>(), Some(&ring));
    if !merged.is_empty() {
        let mut drop = vec![false; kept.len()];
        for g in &merged {
            out.warnings.push(
                Warning::new(
                    WarningCode::NonExponentialDecay,
                    format!(
                        "lines at {} Hz are one mode at {:.3} Hz whose free decay is not exponential (no beating; \
                         {:.0} % of their modal constants turned against their sum): amplitude-dependent damping, \
                         e.g. dry friction; reported as one mode with its equivalent damping ratio {:.4}",
                        g.members
                            .iter()
                            .map(|&i| format!("{:.1}", kept[i].0.frequency_hz))
                            .collect::<Vec<_>>()
                            .join(", "),
                        g.pole.frequency_hz,
                        100.0 * g.perpendicular_fraction,
                        g.pole.damping_ratio
                    ),
                )
                .with_channel(&response_ch.name)
                .with_value(g.pole.frequency_hz),
            );
            kept[g.members[0]].0 = g.pole;
            for &i in &g.members[1..] {
                drop[i] = true;
            }
        }
        kept = kept.into_iter().zip(drop).filter(|(_, d)| !d).map(|(k, _)| k).collect();
    }
    // harmonics: weaker lines at integer multiples of a stronger mode
    let level = |p: &super::modal_id::FittedPole| p.modal_constant.norm() / (2.0 * p.damping_ratio);
    let mut is_harmonic = vec![None; kept.len()];
    for j in 0..kept.len() {
        for i in 0..kept.len() {
            if i == j || is_harmonic[i].is_some() || level(&kept[i].0) <= level(&kept[j].0) {
                continue;
            }
            let (fi, fj) = (kept[i].0.frequency_hz, kept[j].0.frequency_hz);
            let nmul = (fj / fi).round();
            if !(2.0..=8.0).contains(&nmul) {
                continue;
            }
            let tol = (3.0 * (std_sq(&kept[j].0) + nmul * nmul * std_sq(&kept[i].0)).sqrt()).max(1.5 * df);
            if (fj - nmul * fi).abs() <= tol {
                is_harmonic[j] = Some((i, nmul as u32));
                break;
            }
        }
    }
    let mut final_modes: Vec<(super::modal_id::FittedPole, &super::modal_id::IdentifiedMode)> = Vec::new();
    let mut harmonic_of: Vec<(usize, u32, super::modal_id::FittedPole)> = Vec::new();
    for (j, km) in kept.iter().enumerate() {
        match is_harmonic[j] {
            Some((i, nmul)) => harmonic_of.push((i, nmul, km.0)),
            None => final_modes.push(*km),
        }
    }
    for (i, nmul, p) in harmonic_of {
        let parent = kept[i].0;
        let idx = final_modes.iter().position(|m| m.0 == parent).unwrap_or(0);
        out.harmonics.push(Harmonic {
            frequency_hz: p.frequency_hz,
            of_mode: idx,
            order: nmul,
            relative_level: p.modal_constant.norm() / parent.modal_constant.norm().max(1e-300),
        });
        out.warnings.push(
            Warning::new(
                WarningCode::MethodInvalid,
                format!(
                    "line at {:.3} Hz is {}× the mode at {:.3} Hz: a harmonic (nonlinearity in the structure or the \
                     chain), reported under harmonics, not as a mode",
                    p.frequency_hz, nmul, parent.frequency_hz
                ),
            )
            .with_channel(&response_ch.name),
        );
    }
    // time-domain methods on the strongest hit's unwindowed response: extra evidence, and one test of their own
    let strong = &cuts[strongest];
    let guard = (strong.pulse.end_index - strong.pulse.onset_index) + 2 * strong.pulse.width_samples();
    let decay_of = |modes: &[(super::modal_id::FittedPole, &super::modal_id::IdentifiedMode)],
                    warnings: &mut Vec<Warning>| {
        let freqs: Vec<f64> = modes.iter().map(|m| m.0.frequency_hz).collect();
        let hints: Vec<Option<f64>> = modes.iter().map(|m| Some(m.0.damping_ratio)).collect();
        analyze_decay(
            &strong.response,
            fs,
            strong.pulse.onset_index,
            guard,
            &freqs,
            &hints,
            options,
            &response_ch.name,
            warnings,
        )
    };
    let mut td_warnings = Vec::new();
    let mut outcomes = decay_of(&final_modes, &mut td_warnings);
    // A line the time domain does not see is not a mode: its band envelope starts within WEAK_START_SNR of the band
    // noise and does not decay over the record. The spectral test passed it, but a hit's response is a decay that
    // starts where the hit is; a line that is never above the noise after the hit and keeps its level is a noise or
    // interference line the family-wise test let through.
    // The test is made only where the envelope's window starts while the pole says the line still rings (it keeps
    // more than 1/e of its amplitude after the band filter's guard): a well-damped mode between close neighbours,
    // whose narrow band needs a guard longer than its decay, is not judged by an envelope that starts after it.
    let unseen: Vec<bool> = outcomes
        .iter()
        .zip(&final_modes)
        .map(|(o, m)| {
            let rings = o.start_delay_s.is_some_and(|t| -m.0.lambda().re * t < 1.0);
            rings && o.truncated && o.snr_at_start.is_some_and(|s| s < WEAK_START_SNR)
        })
        .collect();
    if unseen.iter().any(|&u| u) {
        let mut new_index = Vec::with_capacity(final_modes.len());
        let mut kept_modes = Vec::with_capacity(final_modes.len());
        for (i, (m, &u)) in final_modes.iter().zip(&unseen).enumerate() {
            if u {
                new_index.push(None);
                out.rejected_lines.push(RejectedLine {
                    frequency_hz: m.0.frequency_hz,
                    reason: format!(
                        "not seen in the time domain: its band envelope starts only {:.1}x above the band noise \
                         (< {WEAK_START_SNR}) and does not decay over the record: not a response to the hit",
                        outcomes[i].snr_at_start.unwrap_or(0.0)
                    ),
                });
            } else {
                new_index.push(Some(kept_modes.len()));
                kept_modes.push(*m);
            }
        }
        out.harmonics.retain_mut(|h| match new_index.get(h.of_mode).copied().flatten() {
            Some(k) => {
                h.of_mode = k;
                true
            }
            None => false,
        });
        final_modes = kept_modes;
        td_warnings.clear();
        outcomes = decay_of(&final_modes, &mut td_warnings);
    }
    if final_modes.is_empty() {
        let note = if id.modes.is_empty() {
            String::new()
        } else {
            format!(
                "; lines set apart as stationary tones or harmonics: {}",
                id.modes.iter().map(|m| format!("{:.1} Hz", m.pole.frequency_hz)).collect::<Vec<_>>().join(", ")
            )
        };
        return Err(SignalError::NoSignificantMode {
            low_hz: band_hz.0,
            high_hz: band_hz.1,
            false_alarm_rate: options.false_alarm_rate,
            best_statistic: id.final_max_statistic,
            threshold: id.threshold,
            note,
        });
    }
    let all_poles: Vec<super::modal_id::FittedPole> = final_modes.iter().map(|m| m.0).collect();
    let mut modes: Vec<ModeResult> = Vec::with_capacity(final_modes.len());
    for (p, m) in &final_modes {
        // nearest bin of the receptance FRF (which starts above DC), walked to the local maximum of |H|
        let mut k = rec.frequency_hz.partition_point(|f| *f < p.frequency_hz).min(rec.frequency_hz.len() - 1);
        if k > 0 && (rec.frequency_hz[k] - p.frequency_hz).abs() > (rec.frequency_hz[k - 1] - p.frequency_hz).abs() {
            k -= 1;
        }
        for _ in 0..3 {
            if k > 0 && mag[k - 1] > mag[k] {
                k -= 1;
            } else if k + 1 < mag.len() && mag[k + 1] > mag[k] {
                k += 1;
            }
        }
        let rec_at = poles_receptance(&all_poles, p.frequency_hz);
        let peak = Peak {
            index: k,
            frequency_hz: p.frequency_hz,
            magnitude: rec_at.norm(),
            prominence_db: 10.0 * m.statistic.max(1e-300).log10(),
        };
        let mut mr = frf_mode(
            &rec,
            &mag,
            &peak,
            est.resolution_hz,
            Some(&est.coherence),
            tau_used,
            options,
            &response_ch.name,
            &mut out.warnings,
        );
        mr.frequency_hz = Estimate { value: p.frequency_hz, std_uncertainty: p.frequency_std_hz, valid: true };
        mr.peak_frequency_hz = m.detected_at_hz;
        mr.amplitude = rec_at.norm();
        let mut notes = Vec::new();
        let valid = p.damping_std < 0.5 * p.damping_ratio;
        if !valid {
            notes.push(format!("damping {:.3e} ± {:.1e} not determined", p.damping_ratio, p.damping_std));
        }
        mr.damping.modal_fit =
            Some(DampingEstimate { damping_ratio: p.damping_ratio, std_uncertainty: p.damping_std, valid, notes });
        let w = TWO_PI * p.frequency_hz;
        mr.stiffness = stiffness_estimate(rec_at.norm() * w * w, p.frequency_hz, rec_at.norm(), p.damping_ratio).ok();
        mr.identification = Some(ModeIdentification {
            modal_constant_re: p.modal_constant.re,
            modal_constant_im: p.modal_constant.im,
            modal_constant_rel_std: p.modal_constant_rel_std,
            receptance_phase_rad: rec_at.arg(),
            statistic: m.statistic,
            threshold: id.threshold,
            peak_snr: m.peak_snr,
        });
        modes.push(mr);
    }
    out.warnings.extend(td_warnings.into_iter().filter(|w| w.code != WarningCode::StationaryTone));
    for (m, o) in modes.iter_mut().zip(outcomes) {
        m.damping.log_decrement = o.log_decrement.map(|l| l.damping);
        m.damping.hilbert_envelope = o.hilbert.map(|h| h.damping);
        m.damping.parametric = o.parametric.map(|(_, d)| d);
        // The windows of the time-domain envelope are trusted only where that envelope reproduces the H1 fit's
        // damping on the whole decay (within 25 %): a decay of a few dozen samples, or a mode the band filter cannot
        // isolate, gives windows that describe the filter, not the structure.
        // A mode merged from a comb is non-exponential by that finding: its envelope's exponential fit is only
        // asked to be within a factor of two of the equivalent ratio (the windows are the evidence of the shape).
        let fit_zeta = m.damping.modal_fit.as_ref().map(|d| d.damping_ratio);
        let non_exponential = merged.iter().any(|g| g.pole.frequency_hz == m.frequency_hz.value);
        let agrees = match (fit_zeta, m.damping.hilbert_envelope.as_ref()) {
            (Some(z), Some(h)) if non_exponential => h.valid && (h.damping_ratio / z).ln().abs() <= 2f64.ln(),
            (Some(z), Some(h)) => h.valid && (h.damping_ratio / z - 1.0).abs() <= 0.25,
            _ => false,
        };
        m.amplitude_dependence = o.amplitude_dependence.filter(|_| agrees).map(|mut a| {
            a.amplitude_unit = response_ch.quantity.si_unit();
            a
        });
    }
    if spectra.len() > 1 {
        out.hit_consistency = Some(hit_consistency(&freq, &spectra, &noise_power, order, &all_poles, df));
        if let Some(hc) = &out.hit_consistency
            && !hc.consistent
        {
            out.warnings.push(Warning::new(
                WarningCode::MethodInvalid,
                "the hits of this record disagree beyond their uncertainty (see hit_consistency): a changing set-up or \
                 amplitude-dependent damping",
            ));
        }
    }
    out.modes = modes;
    let (mut plot, idx) = plot_from(&rec.frequency_hz, &mag, "m/N", options.max_plot_points);
    plot.phase_rad = Some(idx.iter().map(|&i| rec.values[i].arg()).collect());
    plot.coherence = Some(idx.iter().map(|&i| est.coherence[i]).collect());
    out.plot = plot;
    Ok(())
}

/// A line whose band envelope starts within this factor of the band noise after the hit, and does not decay, is not
/// taken for a mode (see [`impact`]).
const WEAK_START_SNR: f64 = 2.0;

fn std_sq(p: &super::modal_id::FittedPole) -> f64 {
    let s = p.frequency_std_hz;
    if s.is_finite() { s * s } else { 0.0 }
}
