//! Pre-processing of impact and free-decay records: detrending, hit (pulse) detection and
//! segmentation, force and exponential windows with the correction of the damping the
//! exponential window adds, and the data-quality detectors (clipping, double hit, short
//! pre-trigger).
//!
//! Why: an FRF or a damping value is only as trustworthy as the record it came from. These
//! functions find what a careful experimenter would check by eye and report it as
//! [`Warning`]s instead of silently producing numbers.
//!
//! Exponential-window correction: multiplying a decay `e^{-σ t}` by `w(t) = e^{-t/τ}` gives
//! `e^{-(σ + 1/τ) t}`, i.e. the window adds `Δσ = 1/τ` to every mode. With `σ = ζ ω_n`, the
//! added damping ratio is `ζ_added = 1 / (τ ω_n)`, `ω_n = 2π f_n`; identified damping is
//! corrected by subtracting it. (Exact for the decay rate; for half-power widths it holds to
//! first order in ζ, which is the regime of lightly damped bars.)

use super::error::{SignalError, check_finite, check_fraction, check_positive, check_sample_rate};
use super::stats::median;
use super::types::{Warning, WarningCode};

/// Detrending mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Detrend {
    None,
    Mean,
    Linear,
}

/// Removes the mean or the least-squares line from `x` in place.
pub fn detrend(x: &mut [f64], mode: Detrend) {
    let n = x.len();
    if n == 0 {
        return;
    }
    match mode {
        Detrend::None => {}
        Detrend::Mean => {
            let m = x.iter().sum::<f64>() / n as f64;
            x.iter_mut().for_each(|v| *v -= m);
        }
        Detrend::Linear => {
            if n < 2 {
                x[0] = 0.0;
                return;
            }
            let nf = n as f64;
            let mt = (nf - 1.0) / 2.0;
            let my = x.iter().sum::<f64>() / nf;
            let mut sxy = 0.0;
            let mut sxx = 0.0;
            for (i, v) in x.iter().enumerate() {
                let dt = i as f64 - mt;
                sxy += dt * (v - my);
                sxx += dt * dt;
            }
            let slope = sxy / sxx;
            for (i, v) in x.iter_mut().enumerate() {
                *v -= my + slope * (i as f64 - mt);
            }
        }
    }
}

/// A detected force pulse (hammer hit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pulse {
    /// First sample of the pulse (threshold crossing walked back to the baseline).
    pub onset_index: usize,
    pub peak_index: usize,
    /// Last sample of the pulse above the end threshold.
    pub end_index: usize,
    /// Baseline-corrected peak value (signed).
    pub peak_value: f64,
    /// Baseline (median of the record) that was removed.
    pub baseline: f64,
}

impl Pulse {
    pub fn width_samples(&self) -> usize {
        self.end_index - self.onset_index + 1
    }
}

/// Finds all pulses whose |peak| exceeds `threshold_fraction` of the record's largest
/// |deviation from the baseline|, at least `min_spacing_s` apart (later pulses within the
/// spacing belong to the same hit).
///
/// The baseline is the median of the record: a hammer pulse occupies a tiny fraction of the
/// samples, so the median is the offset of the conditioning amplifier.
pub fn find_pulses(
    force: &[f64],
    sample_rate_hz: f64,
    threshold_fraction: f64,
    min_spacing_s: f64,
) -> Result<Vec<Pulse>, SignalError> {
    check_sample_rate(sample_rate_hz)?;
    check_fraction("threshold_fraction", threshold_fraction)?;
    check_positive("min_spacing_s", min_spacing_s)?;
    check_finite("force", force)?;
    let baseline = median(force).unwrap_or(0.0);
    let dev: Vec<f64> = force.iter().map(|v| (v - baseline).abs()).collect();
    let peak = dev.iter().copied().fold(0.0, f64::max);
    if !super::error::positive(peak) {
        return Ok(Vec::new());
    }
    let threshold = threshold_fraction * peak;
    // A pulse ends where the deviation drops below 2 % of its own peak; the onset is the
    // last sample before the threshold crossing whose deviation is still below that level.
    let spacing = (min_spacing_s * sample_rate_hz).ceil() as usize;
    let mut pulses = Vec::new();
    let mut i = 0;
    while i < dev.len() {
        if dev[i] < threshold {
            i += 1;
            continue;
        }
        let search_end = (i + spacing).min(dev.len());
        let peak_index = (i..search_end).max_by(|&a, &b| dev[a].total_cmp(&dev[b])).unwrap_or(i);
        let level = 0.02 * dev[peak_index];
        let mut onset = i;
        while onset > 0 && dev[onset - 1] > level {
            onset -= 1;
        }
        let mut end = peak_index;
        while end + 1 < dev.len() && dev[end + 1] > level {
            end += 1;
        }
        pulses.push(Pulse {
            onset_index: onset,
            peak_index,
            end_index: end,
            peak_value: force[peak_index] - baseline,
            baseline,
        });
        i = search_end.max(end + 1);
    }
    Ok(pulses)
}

/// Onset of a free decay from the response alone: first sample whose |deviation from the
/// median| exceeds `fraction` of the maximum deviation.
pub fn response_onset(x: &[f64], fraction: f64) -> Result<usize, SignalError> {
    check_fraction("trigger_fraction", fraction)?;
    check_finite("response", x)?;
    let baseline = median(x).unwrap_or(0.0);
    let peak = x.iter().map(|v| (v - baseline).abs()).fold(0.0, f64::max);
    if !super::error::positive(peak) {
        return Err(SignalError::ConstantSignal { channel: "response".into(), value: baseline });
    }
    Ok(x.iter().position(|v| (v - baseline).abs() >= fraction * peak).unwrap_or(0))
}

/// Force window: 1 from `margin` samples before the pulse onset to `margin` after its end,
/// half-cosine tapers of `taper` samples outside that, 0 elsewhere. Suppresses the noise of
/// the force channel after the hit, which otherwise dominates the force spectrum's tail.
pub fn force_window(n: usize, pulse: &Pulse, margin: usize, taper: usize) -> Vec<f64> {
    let start = pulse.onset_index.saturating_sub(margin);
    let end = (pulse.end_index + margin).min(n.saturating_sub(1));
    let mut w = vec![0.0; n];
    for (i, wi) in w.iter_mut().enumerate() {
        *wi = if i >= start && i <= end {
            1.0
        } else if i < start && start - i <= taper {
            let u = (start - i) as f64 / (taper + 1) as f64;
            0.5 + 0.5 * (std::f64::consts::PI * u).cos()
        } else if i > end && i - end <= taper {
            let u = (i - end) as f64 / (taper + 1) as f64;
            0.5 + 0.5 * (std::f64::consts::PI * u).cos()
        } else {
            0.0
        };
    }
    w
}

/// Exponential window `w(t) = exp(-(t - t_start)/τ)` for samples after `start_index`, 1 before.
pub fn exponential_window(
    n: usize,
    start_index: usize,
    sample_rate_hz: f64,
    tau_s: f64,
) -> Result<Vec<f64>, SignalError> {
    check_sample_rate(sample_rate_hz)?;
    check_positive("tau_s", tau_s)?;
    Ok((0..n)
        .map(|i| if i <= start_index { 1.0 } else { (-((i - start_index) as f64 / sample_rate_hz) / tau_s).exp() })
        .collect())
}

/// Time constant making the exponential window fall to `end_value` at `duration_s` after its
/// start: `τ = −T / ln(end_value)`.
pub fn exponential_tau_for_end_value(duration_s: f64, end_value: f64) -> Result<f64, SignalError> {
    check_positive("duration_s", duration_s)?;
    check_fraction("end_value", end_value)?;
    Ok(-duration_s / end_value.ln())
}

/// Damping ratio an exponential window of time constant `tau_s` adds to a mode at
/// `natural_frequency_hz`: `ζ_added = 1 / (τ · 2π f_n)`.
pub fn exponential_window_added_damping(tau_s: f64, natural_frequency_hz: f64) -> Result<f64, SignalError> {
    check_positive("tau_s", tau_s)?;
    check_positive("natural_frequency_hz", natural_frequency_hz)?;
    Ok(1.0 / (tau_s * 2.0 * std::f64::consts::PI * natural_frequency_hz))
}

/// Result of the clipping detector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClippingReport {
    /// Samples lying on a flat run at the maximum or minimum value.
    pub clipped_samples: usize,
    /// Number of such runs.
    pub runs: usize,
    pub first_index: usize,
    pub last_index: usize,
    pub max_value: f64,
    pub min_value: f64,
}

/// Detects saturation: samples lying within a relative tolerance (1e-6 of the full range) of
/// the record's maximum or minimum value. A real peak of a finely digitised vibration signal
/// reaches its extreme once; a saturated sensor or ADC sits on the rail again and again.
/// Reported when ≥ 8 samples are at the rails and one rail carries ≥ 2 runs of ≥ `min_run`
/// consecutive samples (flat tops of a slow signal) or ≥ 4 separate runs (a fast signal
/// touching the rail every cycle). One flat top per rail, e.g. quantisation at the largest
/// positive and negative peaks of a decay, is not reported. A rail within a quarter of the
/// range of the record's median is not a rail: a hammer's force pulse is one-sided, and when
/// the ADC step is as coarse as the noise (a range set for a hard hit, then a soft one) the
/// lowest noise level recurs hundreds of times right beside the zero line; a saturated
/// channel sits on a rail the signal reaches only in its excursions.
pub fn detect_clipping(x: &[f64], min_run: usize) -> Option<ClippingReport> {
    if x.len() < 3 || min_run < 2 {
        return None;
    }
    let max = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let min = x.iter().copied().fold(f64::INFINITY, f64::min);
    let range = max - min;
    if !super::error::positive(range) {
        return None;
    }
    let tol = 1e-6 * range;
    let median = {
        let mut v = x.to_vec();
        let mid = v.len() / 2;
        *v.select_nth_unstable_by(mid, f64::total_cmp).1
    };
    let mut clipped = 0;
    let mut runs = 0;
    let mut saturated_rail = false;
    let mut first = usize::MAX;
    let mut last = 0;
    for extreme in [max, min] {
        if (extreme - median).abs() < 0.25 * range {
            continue;
        }
        let mut rail_runs = 0;
        let mut rail_long_runs = 0;
        let mut run_start: Option<usize> = None;
        for i in 0..=x.len() {
            let on = i < x.len() && (x[i] - extreme).abs() <= tol;
            match (on, run_start) {
                (true, None) => run_start = Some(i),
                (false, Some(s)) => {
                    let len = i - s;
                    runs += 1;
                    rail_runs += 1;
                    clipped += len;
                    if len >= min_run {
                        rail_long_runs += 1;
                    }
                    first = first.min(s);
                    last = last.max(i - 1);
                    run_start = None;
                }
                _ => {}
            }
        }
        saturated_rail |= rail_long_runs >= 2 || rail_runs >= 4;
    }
    (clipped >= 8 && saturated_rail).then_some(ClippingReport {
        clipped_samples: clipped,
        runs,
        first_index: first,
        last_index: last,
        max_value: max,
        min_value: min,
    })
}

/// Looks for a second pulse after `pulse` whose |peak| exceeds `fraction` of the first, from
/// `dead_time_s` after the first pulse's end to `search_end` (exclusive). Returns
/// `(index, ratio)` of the largest such excursion.
pub fn detect_double_hit(
    force: &[f64],
    sample_rate_hz: f64,
    pulse: &Pulse,
    fraction: f64,
    dead_time_s: f64,
    search_end: usize,
) -> Option<(usize, f64)> {
    let start = pulse.end_index + (dead_time_s * sample_rate_hz).ceil() as usize;
    let end = search_end.min(force.len());
    if start >= end || pulse.peak_value == 0.0 {
        return None;
    }
    let peak = pulse.peak_value.abs();
    let (idx, dev) = (start..end).map(|i| (i, (force[i] - pulse.baseline).abs())).max_by(|a, b| a.1.total_cmp(&b.1))?;
    let ratio = dev / peak;
    (ratio >= fraction).then_some((idx, ratio))
}

/// Warning if fewer than `min_pretrigger_s` of record precede the onset.
pub fn check_pretrigger(
    onset_index: usize,
    sample_rate_hz: f64,
    min_pretrigger_s: f64,
    channel: &str,
) -> Option<Warning> {
    let pre_s = onset_index as f64 / sample_rate_hz;
    (pre_s < min_pretrigger_s).then(|| {
        Warning::new(
            WarningCode::ShortPretrigger,
            format!(
                "only {:.3} ms ({} samples) before the hit onset, {:.3} ms requested: the baseline and the start of the pulse may be cut",
                pre_s * 1e3,
                onset_index,
                min_pretrigger_s * 1e3
            ),
        )
        .with_channel(channel)
        .with_value(pre_s)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn half_sine(n: usize, at: usize, width: usize, amp: f64) -> Vec<f64> {
        let mut f = vec![0.0; n];
        for k in 0..width {
            f[at + k] = amp * (std::f64::consts::PI * (k as f64 + 0.5) / width as f64).sin();
        }
        f
    }

    #[test]
    fn pulses_and_double_hit() {
        let fs = 10_000.0;
        let mut f = half_sine(10_000, 100, 10, 50.0);
        let second = half_sine(10_000, 400, 10, 20.0);
        f.iter_mut().zip(&second).for_each(|(a, b)| *a += b);
        let pulses = find_pulses(&f, fs, 0.5, 0.2).unwrap();
        assert_eq!(pulses.len(), 1);
        let p = pulses[0];
        assert_eq!(p.onset_index, 100);
        assert_eq!(p.end_index, 109);
        let (idx, ratio) = detect_double_hit(&f, fs, &p, 0.1, 0.001, 10_000).unwrap();
        assert!((400..410).contains(&idx));
        assert!((ratio - 0.4).abs() < 0.02);
    }

    #[test]
    fn exponential_window_added_damping_value() {
        // τ = 0.1 s at 100 Hz: 1/(0.1·2π·100) = 0.0159155.
        let z = exponential_window_added_damping(0.1, 100.0).unwrap();
        assert!((z - 0.015_915_494).abs() < 1e-8);
        let tau = exponential_tau_for_end_value(1.0, 0.01).unwrap();
        assert!((tau - 1.0 / 100f64.ln()).abs() < 1e-12);
        let w = exponential_window(11, 0, 10.0, tau).unwrap();
        assert!((w[10] - 0.01).abs() < 1e-12);
    }

    #[test]
    fn clipping_detected_on_saturated_sine() {
        let x: Vec<f64> = (0..2000).map(|i| (2.0 * (i as f64 * 0.05).sin()).clamp(-1.5, 1.5)).collect();
        let c = detect_clipping(&x, 3).unwrap();
        assert!(c.runs >= 4 && c.clipped_samples > 100, "{c:?}");
        let clean: Vec<f64> = (0..2000).map(|i| (i as f64 * 0.05).sin()).collect();
        assert!(detect_clipping(&clean, 3).is_none());
        // A decay quantised to 100 levels has one flat top at its largest peak: not clipping.
        let quantised: Vec<f64> =
            (0..2000).map(|i| (100.0 * (-(i as f64) * 0.002).exp() * (i as f64 * 0.05).sin()).round()).collect();
        assert!(detect_clipping(&quantised, 3).is_none());
        // A soft hit behind a range set for a hard one: noise of 0.6 ADC steps around an offset of -12 steps, one
        // 45 N pulse. The lowest noise level recurs hundreds of times beside the zero line: not a rail.
        let step = 2.0 * 782.8 / 65536.0;
        let mut state = 12345u64;
        let mut noise = || {
            // a small LCG and the sum of 12 uniforms: an approximately Gaussian draw, deterministic
            (0..12)
                .map(|_| {
                    state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    (state >> 11) as f64 / (1u64 << 53) as f64
                })
                .sum::<f64>()
                - 6.0
        };
        let force: Vec<f64> = (0..30000)
            .map(|i| {
                let t = i as f64 - 1000.0;
                let pulse = if (0.0..30.0).contains(&t) { 45.0 * (std::f64::consts::PI * t / 30.0).sin() } else { 0.0 };
                ((pulse + 0.6 * step * noise()) / step).round() * step - 12.0 * step
            })
            .collect();
        assert!(detect_clipping(&force, 3).is_none());
        // the same rule without the median test would have called it saturated: the lowest level recurs
        let lowest = force.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(force.iter().filter(|&&f| (f - lowest).abs() < 1e-9).count() >= 4);
    }

    #[test]
    fn linear_detrend_removes_line() {
        let mut x: Vec<f64> = (0..100).map(|i| 3.0 + 0.2 * i as f64).collect();
        detrend(&mut x, Detrend::Linear);
        assert!(x.iter().all(|v| v.abs() < 1e-10));
    }
}
