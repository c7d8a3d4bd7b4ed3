//! Step 1, *measure*: turn each record into features with uncertainties, and lay the features out as the residual
//! vector every model is scored on.
//!
//! Per measured mode: the natural frequency (± its reported uncertainty, with a relative floor for test
//! repeatability), the damping ratio (best method ± uncertainty), the damping over successive time windows of the
//! decay against the window's amplitude (the decay envelope, from `analyze_recording`'s amplitude-dependence
//! regression), and the FRF peak |H| when a force was measured.
//!
//! Decay envelope: the per-window ζ_i (time windows of the decay, `analyze_recording`'s amplitude-dependence
//! windows) are regressed on the mode's displacement amplitude X_i at the sensor, ζ = ζ̄ + b·(X − X̄); the two
//! features are the level ζ̄ at the windows' mean amplitude and the slope b — sufficient statistics of the windows
//! under a damping linear in amplitude, and uncorrelated. Their σ come from the windows' scatter about the line
//! (s² = SSR/(n − 2); σ(ζ̄) = s/√n, σ(b) = s/√Sxx), with floors (floor·ζ̄, and floor·ζ̄ over the amplitude span for
//! the slope) because neighbouring windows share noise. The baseline predicts b = 0: a trend is a residual over
//! *time* (early vs late in the decay).

use super::problem::{ReconcileOptions, RecordInput, RecordSource};
use crate::physics::signal::{RecordingAnalysis, analyze_recording};

/// One time window of a mode's decay.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DampingWindow {
    pub start_s: f64,
    /// Mean envelope amplitude in the SI unit of the response.
    pub amplitude_si: f64,
    pub damping_ratio: f64,
    pub std: f64,
}

/// A measured mode of one record.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredMode {
    pub frequency_hz: f64,
    /// Reported standard uncertainty (before the floor) [Hz].
    pub frequency_std_hz: f64,
    /// Best damping ratio and its standard uncertainty.
    pub damping: Option<(f64, f64)>,
    pub windows: Vec<DampingWindow>,
    /// |H| at the receptance peak [m/N] (FRF records; impact records carry the modal constant instead).
    pub peak_receptance_m_n: Option<f64>,
    /// |r| of the fitted modal constant [1/kg] and its relative standard uncertainty (impact records).
    pub modal_constant: Option<(f64, f64)>,
    /// Phase of the fitted modal constant, folded to (−π/2, π/2] (its sign is not compared) [rad]: 0 for a real
    /// normal mode once the declared chain is divided out; an undeclared filter or sensor resonance on one channel
    /// turns it by that channel's phase at the mode (impact records).
    pub modal_phase_rad: Option<f64>,
    /// The line stays at one frequency across configurations while the bar's modes move
    /// ([`mark_persistent_lines`]): a line of the fixture, sensor or housing, not of the bar. A model may leave it
    /// unmatched at a fixed cost ([`super::forward`]'s unexplained-line entries).
    pub persistent_line: bool,
}

/// Everything measured in one record.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordFeatures {
    /// Ascending in frequency.
    pub modes: Vec<MeasuredMode>,
    /// Power of iω from displacement to the response quantity of the windows' amplitudes (2 = acceleration).
    pub response_order: i32,
    /// The recording analysis, when the record was a recording.
    pub analysis: Option<RecordingAnalysis>,
    /// Spectral peaks of the analysis not used as modes (no valid frequency, or no decay) [Hz].
    pub rejected_peaks_hz: Vec<f64>,
    /// The strongest force pulse (samples [N] around its peak, sample interval [s]), for impact records.
    pub force_pulse: Option<(Vec<f64>, f64)>,
}

impl RecordFeatures {
    /// |F̂(ω)| = |∫ F(t) e^{−iωt} dt| of the force pulse at `frequency_hz` [N·s] (`None` without a force).
    pub fn pulse_spectrum(&self, frequency_hz: f64) -> Option<f64> {
        let (f, dt) = self.force_pulse.as_ref()?;
        let w = 2.0 * std::f64::consts::PI * frequency_hz;
        let (mut re, mut im) = (0.0, 0.0);
        for (i, v) in f.iter().enumerate() {
            let t = i as f64 * dt;
            re += v * (w * t).cos() * dt;
            im -= v * (w * t).sin() * dt;
        }
        Some(re.hypot(im))
    }

    /// An empty feature record (a hypothetical record that is only predicted, never measured).
    pub fn empty() -> Self {
        RecordFeatures {
            modes: Vec::new(),
            response_order: 2,
            analysis: None,
            rejected_peaks_hz: Vec::new(),
            force_pulse: None,
        }
    }
}

/// The strongest pulse of a force channel: the samples where |F| stays above 2 % of its peak around the peak.
fn force_pulse(recording: &crate::physics::signal::Recording) -> Option<(Vec<f64>, f64)> {
    use crate::physics::signal::{Quantity, RecordingData};
    let RecordingData::TimeSeries(ts) = &recording.data else { return None };
    let ch = ts.channel_by_quantity(Quantity::Force)?;
    let f = ch.samples_si();
    let n = f.len();
    if n < 8 {
        return None;
    }
    let mut sorted = f.clone();
    sorted.sort_by(f64::total_cmp);
    let baseline = sorted[n / 2];
    let (ip, peak) = f.iter().map(|v| v - baseline).enumerate().max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))?;
    if peak == 0.0 {
        return None;
    }
    let above = |i: usize| ((f[i] - baseline) / peak) > 0.02;
    let mut a = ip;
    while a > 0 && above(a - 1) {
        a -= 1;
    }
    let mut b = ip;
    while b + 1 < n && above(b + 1) {
        b += 1;
    }
    let a = a.saturating_sub(1);
    let b = (b + 1).min(n - 1);
    Some(((a..=b).map(|i| f[i] - baseline).collect(), 1.0 / ts.sample_rate_hz))
}

/// Why a record cannot be used (it is skipped and reported, the reconciliation goes on with the others).
pub fn unusable_reason(analysis: &RecordingAnalysis) -> Option<String> {
    use crate::physics::signal::{Quantity, WarningCode};
    let _ = Quantity::Force;
    for w in &analysis.warnings {
        match w.code {
            WarningCode::DoubleHit => {
                return Some(format!("double hit: {} (the excitation is not one clean pulse)", w.message));
            }
            WarningCode::Clipping if analysis.kind == crate::physics::signal::AnalysisKind::Impact => {
                return Some(format!(
                    "saturated channel{}: {}",
                    w.channel.as_deref().map(|c| format!(" '{c}'")).unwrap_or_default(),
                    w.message
                ));
            }
            _ => {}
        }
    }
    None
}

/// Relative frequency window within which lines of different configurations count as the same line.
pub const PERSISTENT_TOLERANCE: f64 = 0.015;

/// Marks the *persistent lines*: a measured line is one when lines within ±[`PERSISTENT_TOLERANCE`] of it appear in
/// at least three configurations whose lowest measured modes span more than a factor 1.3 — the bar changed between
/// them (its modes scale as 1/L²), the line did not. Two configurations can share a bar frequency by chance (mode 1
/// of one overhang on mode 2 of another, a length ratio of 2.5), three cannot over L/D 3…10. Returns each persistent
/// line (its mean frequency) with the configurations it was seen in.
pub fn mark_persistent_lines(configurations: &[&str], measured: &mut [RecordFeatures]) -> Vec<(f64, Vec<String>)> {
    let lowest: Vec<f64> =
        measured.iter().map(|m| m.modes.iter().map(|x| x.frequency_hz).fold(f64::INFINITY, f64::min)).collect();
    let mut flags: Vec<Vec<bool>> = measured.iter().map(|m| vec![false; m.modes.len()]).collect();
    let mut lines: Vec<(f64, Vec<String>)> = Vec::new();
    for r in 0..measured.len() {
        for i in 0..measured[r].modes.len() {
            let f = measured[r].modes[i].frequency_hz;
            let mut configs: Vec<&str> = Vec::new();
            let mut members: Vec<(usize, usize)> = Vec::new();
            let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
            for (o, m) in measured.iter().enumerate() {
                for (k, x) in m.modes.iter().enumerate() {
                    if (x.frequency_hz / f - 1.0).abs() <= PERSISTENT_TOLERANCE {
                        members.push((o, k));
                        if !configs.contains(&configurations[o]) {
                            configs.push(configurations[o]);
                            lo = lo.min(lowest[o]);
                            hi = hi.max(lowest[o]);
                        }
                    }
                }
            }
            if configs.len() >= 3 && hi > 1.3 * lo {
                for &(o, k) in &members {
                    flags[o][k] = true;
                }
                if !lines.iter().any(|(g, _)| (g / f - 1.0).abs() <= PERSISTENT_TOLERANCE) {
                    let mean = members.iter().map(|&(o, k)| measured[o].modes[k].frequency_hz).sum::<f64>()
                        / members.len() as f64;
                    lines.push((mean, configs.iter().map(|c| c.to_string()).collect()));
                }
            }
        }
    }
    for (m, fl) in measured.iter_mut().zip(flags) {
        for (x, f) in m.modes.iter_mut().zip(fl) {
            x.persistent_line = f;
        }
    }
    lines.sort_by(|a, b| a.0.total_cmp(&b.0));
    lines
}

/// Analyse one record. `Err` is the reason the record is unusable.
pub fn measure(record: &RecordInput) -> Result<RecordFeatures, String> {
    match &record.source {
        RecordSource::Derived(modes) => Ok(RecordFeatures {
            modes: modes
                .iter()
                .map(|m| MeasuredMode {
                    frequency_hz: m.frequency_hz,
                    frequency_std_hz: m.frequency_std_hz,
                    damping: m.damping,
                    windows: Vec::new(),
                    peak_receptance_m_n: None,
                    modal_constant: None,
                    modal_phase_rad: None,
                    persistent_line: false,
                })
                .collect(),
            response_order: 0,
            analysis: None,
            rejected_peaks_hz: Vec::new(),
            force_pulse: None,
        }),
        RecordSource::Recording { recording, analysis } => {
            let a = analyze_recording(recording, analysis).map_err(|e| format!("recording analysis failed: {e}"))?;
            if let Some(why) = unusable_reason(&a) {
                return Err(why);
            }
            let mut modes: Vec<MeasuredMode> = Vec::new();
            let mut order = 2;
            let mut rejected: Vec<f64> = a.rejected_lines.iter().map(|r| r.frequency_hz).collect();
            for m in &a.modes {
                if !(m.frequency_hz.valid && m.frequency_hz.value.is_finite() && m.frequency_hz.value > 0.0) {
                    rejected.push(m.peak_frequency_hz);
                    continue;
                }
                // A mode must show a decay: a line identified by the impact analysis passed its significance and
                // decay tests; otherwise a peak without any valid time-domain damping estimate (log decrement,
                // Hilbert envelope or parametric fit) is noise or leakage, not a mode.
                let decays = m.identification.is_some()
                    || [&m.damping.parametric, &m.damping.hilbert_envelope, &m.damping.log_decrement]
                        .into_iter()
                        .flatten()
                        .any(|d| d.valid);
                if !decays {
                    rejected.push(m.peak_frequency_hz);
                    continue;
                }
                let std = if m.frequency_hz.std_uncertainty.is_finite() && m.frequency_hz.std_uncertainty > 0.0 {
                    m.frequency_hz.std_uncertainty
                } else {
                    // no usable uncertainty: the floor alone
                    0.0
                };
                let damping = m
                    .damping
                    .best()
                    .filter(|d| d.damping_ratio.is_finite() && d.damping_ratio > 0.0 && d.damping_ratio < 1.0)
                    .map(|d| (d.damping_ratio, if d.std_uncertainty.is_finite() { d.std_uncertainty } else { 0.0 }));
                let mut windows = Vec::new();
                if let Some(ad) = &m.amplitude_dependence {
                    order = match ad.amplitude_unit {
                        "m" => 0,
                        "m/s" => 1,
                        _ => 2,
                    };
                    windows = window_features(ad);
                }
                let modal_constant = m.identification.and_then(|i| {
                    let r = i.modal_constant_re.hypot(i.modal_constant_im);
                    (r.is_finite() && r > 0.0).then_some((r, i.modal_constant_rel_std.max(0.0)))
                });
                let modal_phase_rad = m.identification.and_then(|i| {
                    let phase = fold_half_turn(i.modal_constant_im.atan2(i.modal_constant_re));
                    (modal_constant.is_some() && phase.is_finite()).then_some(phase)
                });
                let peak = (modal_constant.is_none()
                    && m.amplitude_unit == "m/N"
                    && m.amplitude.is_finite()
                    && m.amplitude > 0.0)
                    .then_some(m.amplitude);
                modes.push(MeasuredMode {
                    frequency_hz: m.frequency_hz.value,
                    frequency_std_hz: std,
                    damping,
                    windows,
                    peak_receptance_m_n: peak,
                    modal_constant,
                    modal_phase_rad,
                    persistent_line: false,
                });
            }
            modes.sort_by(|x, y| x.frequency_hz.total_cmp(&y.frequency_hz));
            modes.dedup_by(|b, a| (b.frequency_hz / a.frequency_hz - 1.0).abs() < 1e-6);
            if modes.is_empty() {
                return Err("no usable mode was identified".into());
            }
            rejected.sort_by(f64::total_cmp);
            Ok(RecordFeatures {
                modes,
                response_order: order,
                analysis: Some(a),
                rejected_peaks_hz: rejected,
                force_pulse: force_pulse(recording),
            })
        }
    }
}

fn window_features(ad: &crate::physics::signal::AmplitudeDependence) -> Vec<DampingWindow> {
    let w: Vec<_> = ad
        .windows
        .iter()
        .filter(|w| {
            w.damping_ratio.is_finite()
                && w.damping_ratio > 0.0
                && w.mean_amplitude.is_finite()
                && w.mean_amplitude > 0.0
        })
        .collect();
    let n = w.len();
    if n < 4 {
        return Vec::new();
    }
    let nf = n as f64;
    let mx = w.iter().map(|w| w.mean_amplitude).sum::<f64>() / nf;
    let my = w.iter().map(|w| w.damping_ratio).sum::<f64>() / nf;
    let sxx: f64 = w.iter().map(|w| (w.mean_amplitude - mx).powi(2)).sum();
    let sxy: f64 = w.iter().map(|w| (w.mean_amplitude - mx) * (w.damping_ratio - my)).sum();
    let b = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let ssr: f64 = w.iter().map(|w| (w.damping_ratio - my - b * (w.mean_amplitude - mx)).powi(2)).sum();
    let s = (ssr / (nf - 2.0)).sqrt();
    w.iter()
        .map(|x| DampingWindow {
            start_s: x.start_s,
            amplitude_si: x.mean_amplitude,
            damping_ratio: x.damping_ratio,
            std: s,
        })
        .collect()
}

/// What a residual compares.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FeatureKind {
    /// Natural frequency [Hz].
    Frequency,
    /// Damping ratio (whole decay) [-].
    Damping,
    /// Damping ratio of the decay windows at their mean displacement amplitude `displacement_m` at the sensor;
    /// `inverse_mean_per_m` is the windows' mean of 1/X (what a Coulomb term c/X averages to).
    DampingLevel { displacement_m: f64, inverse_mean_per_m: f64 },
    /// Slope of the windows' damping ratio over the displacement amplitude at the sensor [1/m]; `inverse_slope` is the
    /// least-squares slope of 1/X over X across the same windows [1/m²] (what a Coulomb term c/X shows as a slope).
    DampingSlope { inverse_slope: f64 },
    /// ln |H| at the receptance peak (FRF records).
    PeakAmplitude,
    /// ln |r| of the fitted modal constant (impact records).
    ModalConstant,
    /// Phase of the fitted modal constant folded to (−π/2, π/2] [rad] (impact records).
    ModalPhase,
}

/// An angle folded to (−π/2, π/2] by adding or subtracting half turns (the phase of a quantity whose sign is not
/// compared).
pub fn fold_half_turn(phase_rad: f64) -> f64 {
    let pi = std::f64::consts::PI;
    let mut x = phase_rad.rem_euclid(pi);
    if x > 0.5 * pi {
        x -= pi;
    }
    x
}

impl FeatureKind {
    /// Damping-level features (they carry the configuration's damping ratio).
    pub fn is_damping_level(&self) -> bool {
        matches!(self, FeatureKind::Damping | FeatureKind::DampingLevel { .. })
    }
}

/// One scalar feature: `residual = (prediction − measured) / sigma`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Feature {
    pub record: usize,
    /// Index of the measured mode in its record.
    pub mode: usize,
    pub kind: FeatureKind,
    pub measured: f64,
    pub sigma: f64,
}

/// The residual layout shared by every model of one reconciliation.
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureSet {
    pub features: Vec<Feature>,
    /// Damping features are part of the residuals.
    pub uses_damping: bool,
}

impl FeatureSet {
    /// Lay out the features of all records. Damping features enter only when `uses_damping` (damping declared
    /// uncertain, per configuration or tied, or declared known): otherwise a damping level the user got wrong would
    /// pass for missing physics.
    pub fn build(records: &[RecordFeatures], options: &ReconcileOptions, uses_damping: bool) -> FeatureSet {
        let mut features = Vec::new();
        for (r, rec) in records.iter().enumerate() {
            for (i, m) in rec.modes.iter().enumerate() {
                let f = m.frequency_hz;
                let sigma_f = m.frequency_std_hz.hypot(options.frequency_floor_rel * f);
                features.push(Feature {
                    record: r,
                    mode: i,
                    kind: FeatureKind::Frequency,
                    measured: f,
                    sigma: sigma_f,
                });
                if let Some((c, rel)) = m.modal_constant {
                    features.push(Feature {
                        record: r,
                        mode: i,
                        kind: FeatureKind::ModalConstant,
                        measured: c.ln(),
                        sigma: rel.hypot(options.amplitude_floor_rel),
                    });
                    // the same complex uncertainty bounds the phase: a relative error ε of r turns it by ≤ ε rad
                    if let Some(phase) = m.modal_phase_rad {
                        features.push(Feature {
                            record: r,
                            mode: i,
                            kind: FeatureKind::ModalPhase,
                            measured: phase,
                            sigma: rel.hypot(options.amplitude_floor_rel),
                        });
                    }
                } else if let Some(h) = m.peak_receptance_m_n {
                    features.push(Feature {
                        record: r,
                        mode: i,
                        kind: FeatureKind::PeakAmplitude,
                        measured: h.ln(),
                        sigma: options.amplitude_floor_rel,
                    });
                }
                if !uses_damping {
                    continue;
                }
                if m.windows.len() >= 4 {
                    let w_omega = 2.0 * std::f64::consts::PI * f;
                    let x: Vec<f64> =
                        m.windows.iter().map(|w| w.amplitude_si / w_omega.powi(rec.response_order)).collect();
                    let y: Vec<f64> = m.windows.iter().map(|w| w.damping_ratio).collect();
                    let n = x.len() as f64;
                    let xm = x.iter().sum::<f64>() / n;
                    let ym = y.iter().sum::<f64>() / n;
                    let inv: Vec<f64> = x.iter().map(|v| 1.0 / v).collect();
                    let im = inv.iter().sum::<f64>() / n;
                    let sxx: f64 = x.iter().map(|v| (v - xm).powi(2)).sum();
                    let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - xm) * (b - ym)).sum();
                    let sxi: f64 = x.iter().zip(&inv).map(|(a, b)| (a - xm) * (b - im)).sum();
                    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
                    let ssr: f64 = x.iter().zip(&y).map(|(a, b)| (b - ym - slope * (a - xm)).powi(2)).sum();
                    let s_res = (ssr / (n - 2.0)).sqrt();
                    let span = x.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                        - x.iter().copied().fold(f64::INFINITY, f64::min);
                    let floor = options.damping_floor_rel * ym;
                    features.push(Feature {
                        record: r,
                        mode: i,
                        kind: FeatureKind::DampingLevel { displacement_m: xm, inverse_mean_per_m: im },
                        measured: ym,
                        sigma: (s_res / n.sqrt()).max(floor),
                    });
                    if sxx > 0.0 && span > 0.0 {
                        features.push(Feature {
                            record: r,
                            mode: i,
                            kind: FeatureKind::DampingSlope { inverse_slope: sxi / sxx },
                            measured: slope,
                            sigma: (s_res / sxx.sqrt()).max(floor / span),
                        });
                    }
                } else if let Some((z, s)) = m.damping {
                    features.push(Feature {
                        record: r,
                        mode: i,
                        kind: FeatureKind::Damping,
                        measured: z,
                        sigma: s.hypot(options.damping_floor_rel * z),
                    });
                }
            }
        }
        FeatureSet { features, uses_damping }
    }

    pub fn len(&self) -> usize {
        self.features.len()
    }

    pub fn is_empty(&self) -> bool {
        self.features.is_empty()
    }
}

#[cfg(test)]
mod persistent_tests {
    use super::*;

    #[test]
    fn phases_fold_to_the_nearest_half_turn() {
        let pi = std::f64::consts::PI;
        for (x, folded) in [(0.3, 0.3), (-0.3, -0.3), (pi - 0.2, -0.2), (-pi + 0.2, 0.2), (2.0 * pi + 0.1, 0.1)] {
            assert!((fold_half_turn(x) - folded).abs() < 1e-12, "{x} -> {}", fold_half_turn(x));
        }
        // the interval is (−π/2, π/2]
        assert!((fold_half_turn(0.5 * pi) - 0.5 * pi).abs() < 1e-12);
        assert!((fold_half_turn(-0.5 * pi) - 0.5 * pi).abs() < 1e-12);
    }

    fn rec(freqs: &[f64]) -> RecordFeatures {
        let mut r = RecordFeatures::empty();
        r.modes = freqs
            .iter()
            .map(|&f| MeasuredMode {
                frequency_hz: f,
                frequency_std_hz: 0.1,
                damping: None,
                windows: Vec::new(),
                peak_receptance_m_n: None,
                modal_constant: None,
                modal_phase_rad: None,
                persistent_line: false,
            })
            .collect();
        r
    }

    #[test]
    fn a_line_that_stays_while_the_bar_moves_is_persistent() {
        // bar modes scale as 1/L²; a 2349 Hz sensor line is in every record, within 0.3 %
        let mut m = vec![rec(&[2349.0, 2641.0]), rec(&[1394.0, 2350.5]), rec(&[867.0, 2346.0]), rec(&[486.0, 2352.0])];
        let configs = ["a", "b", "c", "d"];
        let lines = mark_persistent_lines(&configs, &mut m);
        assert_eq!(lines.len(), 1, "{lines:?}");
        assert!((lines[0].0 - 2349.4).abs() < 1.0 && lines[0].1.len() == 4, "{lines:?}");
        let flags: Vec<Vec<bool>> = m.iter().map(|r| r.modes.iter().map(|x| x.persistent_line).collect()).collect();
        assert_eq!(flags, vec![vec![true, false], vec![false, true], vec![false, true], vec![false, true]]);
    }

    #[test]
    fn two_configurations_sharing_a_frequency_or_repeat_hits_are_not() {
        // mode 1 of one overhang on mode 2 of another (a length ratio of 2.5), and repeat hits of one configuration
        let mut m = vec![rec(&[3100.0]), rec(&[495.0, 3105.0]), rec(&[3101.0]), rec(&[1200.0])];
        let configs = ["a", "b", "a", "c"];
        assert!(mark_persistent_lines(&configs, &mut m).is_empty());
        assert!(m.iter().all(|r| r.modes.iter().all(|x| !x.persistent_line)));
    }
}
