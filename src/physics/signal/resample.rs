//! Irregular time stamps: assessment (is this uniform sampling with rounded stamps, or truly
//! irregular polling with gaps?) and resampling onto a uniform grid.
//!
//! Assessment: a straight line `t_k = t_0 + k·Δt` is fitted to the stamps (endpoints, which
//! is exact for uniform sampling). If every stamp lies within `uniform_tolerance` (default 5 %)
//! of a step from that line, the record is uniform and its rate is `1/Δt` — this is how a
//! LabVIEW file whose stamps are printed with 6 decimals is recognised as uniform at
//! 1651.6 Hz even though successive differences jitter by ±0.2 %. Otherwise the record is
//! irregular; steps longer than `gap_factor` (default 3) × the median step are gaps.
//!
//! Resampling: onto `t_0 + k/f_s` at the median rate (or a given rate) by linear or
//! shape-preserving cubic (PCHIP, Fritsch–Carlson/Butland slopes on the non-uniform grid)
//! interpolation. PCHIP is the default because it never overshoots: a saturated (flat) run
//! stays exactly flat at the rail value, so the clipping detector still sees it after
//! resampling (an ordinary cubic would overshoot the rail at the run's edges). Its error near
//! smooth extrema is about `A (ω h)² / 8` (≈ 1e-4 relative for 20 Hz at 4 kHz). Gaps are
//! bridged by the same interpolant; one summary warning gives their number and the longest,
//! and the five longest get their own warning, because the values inside a gap are invented.
//!
//! Anti-aliasing: interpolation is a mild low-pass (linear: |sinc|² of the step; cubic:
//! flatter), so content near the new Nyquist frequency is attenuated. It cannot remove
//! aliasing that happened when the logger sampled without an analogue anti-alias filter;
//! analyses should therefore stay well below half the median rate (the analysis defaults use
//! at most 0.4 × f_s).

use super::error::{SignalError, check_positive};
use super::stats::median;
use super::types::{Channel, IrregularSeries, TimeSeries, Warning, WarningCode, validate_time_stamps};

/// Interpolation used by [`resample_uniform`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interpolation {
    Linear,
    /// Shape-preserving piecewise cubic Hermite (PCHIP).
    Pchip,
}

/// Options of the sampling assessment and resampler.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResampleOptions {
    pub interpolation: Interpolation,
    /// Target rate; `None` = median rate of the stamps.
    pub sample_rate_hz: Option<f64>,
    /// Max deviation of a stamp from the uniform line, as a fraction of the step, to still
    /// call the record uniform.
    pub uniform_tolerance: f64,
    /// A step longer than this multiple of the median step is a gap.
    pub gap_factor: f64,
}

impl Default for ResampleOptions {
    fn default() -> Self {
        Self { interpolation: Interpolation::Pchip, sample_rate_hz: None, uniform_tolerance: 0.05, gap_factor: 3.0 }
    }
}

/// A gap in the time stamps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gap {
    /// Index of the stamp after the gap.
    pub index: usize,
    pub start_s: f64,
    pub duration_s: f64,
}

/// What the time stamps look like.
#[derive(Debug, Clone, PartialEq)]
pub struct SamplingReport {
    pub median_step_s: f64,
    /// `(N-1)/(t_last - t_0)`.
    pub mean_rate_hz: f64,
    /// RMS of (step − median step) / median step.
    pub relative_step_jitter: f64,
    /// Max |t_k − line| / Δt.
    pub max_deviation_steps: f64,
    pub gaps: Vec<Gap>,
    pub is_uniform: bool,
}

/// Assesses a vector of strictly increasing, finite time stamps (≥ 3).
pub fn assess_sampling(time_s: &[f64], options: &ResampleOptions) -> Result<SamplingReport, SignalError> {
    validate_time_stamps(time_s)?;
    let n = time_s.len();
    if n < 3 {
        return Err(SignalError::TooFewSamples {
            channel: "time".into(),
            found: n,
            min: 3,
            purpose: "assessing the sampling",
        });
    }
    let steps: Vec<f64> = time_s.windows(2).map(|w| w[1] - w[0]).collect();
    let median_step_s = median(&steps).unwrap_or(0.0);
    let span = time_s[n - 1] - time_s[0];
    let dt = span / (n - 1) as f64;
    let max_dev = time_s.iter().enumerate().map(|(k, t)| (t - (time_s[0] + k as f64 * dt)).abs()).fold(0.0, f64::max);
    let jitter =
        (steps.iter().map(|s| ((s - median_step_s) / median_step_s).powi(2)).sum::<f64>() / steps.len() as f64).sqrt();
    let gaps = steps
        .iter()
        .enumerate()
        .filter(|(_, s)| **s > options.gap_factor * median_step_s)
        .map(|(i, s)| Gap { index: i + 1, start_s: time_s[i], duration_s: *s })
        .collect::<Vec<_>>();
    let max_deviation_steps = max_dev / dt;
    // Stamps printed with a fixed number of decimals (1 µs for 6) deviate from the uniform line by up to half their
    // resolution however regular the clock: that rounding is tolerated on top of `uniform_tolerance`.
    let rounding_steps = stamp_quantum(time_s).map_or(0.0, |q| 0.5 * q * 1.01 / dt);
    Ok(SamplingReport {
        median_step_s,
        mean_rate_hz: 1.0 / dt,
        relative_step_jitter: jitter,
        max_deviation_steps,
        is_uniform: max_deviation_steps <= options.uniform_tolerance.max(rounding_steps) && gaps.is_empty(),
        gaps,
    })
}

/// The resolution the stamps were written with: the largest power of ten (10⁻¹ … 10⁻⁹ s) of which every stamp is a
/// whole multiple (to 10⁻³ of it), or `None` when they are not rounded to decimals.
fn stamp_quantum(time_s: &[f64]) -> Option<f64> {
    (1..=9).map(|e| 10f64.powi(-e)).find(|&q| {
        time_s.iter().all(|t| {
            let x = t / q;
            (x - x.round()).abs() <= 1e-3 + 4e-16 * x.abs()
        })
    })
}

/// Converts an irregular series to a uniform one. Uniform-with-rounded-stamps records keep
/// their samples (rate from the endpoint line); irregular ones are interpolated.
pub fn resample_uniform(
    series: &IrregularSeries,
    options: &ResampleOptions,
) -> Result<(TimeSeries, Vec<Warning>), SignalError> {
    series.validate()?;
    let report = assess_sampling(&series.time_s, options)?;
    let t = &series.time_s;
    let mut warnings = Vec::new();
    if report.is_uniform && options.sample_rate_hz.is_none() {
        let ts = TimeSeries::new(report.mean_rate_hz, t[0], series.channels.clone())?;
        return Ok((ts, warnings));
    }
    let rate = match options.sample_rate_hz {
        Some(r) => {
            check_positive("sample_rate_hz", r)?;
            r
        }
        None => 1.0 / report.median_step_s,
    };
    let span = t[t.len() - 1] - t[0];
    let n_out = (span * rate).floor() as usize + 1;
    warnings.push(
        Warning::new(
            WarningCode::IrregularSampling,
            format!(
                "time stamps irregular (step jitter {:.1} % RMS, max deviation {:.1} steps); resampled to {:.3} Hz by {:?} interpolation",
                100.0 * report.relative_step_jitter,
                report.max_deviation_steps,
                rate,
                options.interpolation
            ),
        )
        .with_value(report.relative_step_jitter),
    );
    let mut longest = report.gaps.clone();
    longest.sort_by(|a, b| b.duration_s.total_cmp(&a.duration_s));
    if let Some(g) = longest.first() {
        warnings.push(
            Warning::new(
                WarningCode::SamplingGap,
                format!(
                    "{} steps longer than {} x the median step {:.4} ms bridged by interpolation; longest {:.2} ms at t = {:.4} s",
                    report.gaps.len(),
                    options.gap_factor,
                    report.median_step_s * 1e3,
                    g.duration_s * 1e3,
                    g.start_s
                ),
            )
            .with_value(report.gaps.len() as f64),
        );
    }
    for g in longest.iter().take(5) {
        warnings.push(
            Warning::new(
                WarningCode::SamplingGap,
                format!(
                    "gap of {:.2} ms at t = {:.4} s (index {}) bridged by interpolation",
                    g.duration_s * 1e3,
                    g.start_s,
                    g.index
                ),
            )
            .with_value(g.duration_s),
        );
    }
    let grid: Vec<f64> = (0..n_out).map(|k| t[0] + k as f64 / rate).collect();
    let channels = series
        .channels
        .iter()
        .map(|ch| Channel {
            name: ch.name.clone(),
            quantity: ch.quantity,
            unit_scale_to_si: ch.unit_scale_to_si,
            samples: interpolate(t, &ch.samples, &grid, options.interpolation),
        })
        .collect();
    Ok((TimeSeries::new(rate, t[0], channels)?, warnings))
}

/// PCHIP slope at stamp `i`: zero where the secants change sign or one is zero (no
/// overshoot), else the weighted harmonic mean of Fritsch–Butland; one-sided at the ends.
fn slope(t: &[f64], y: &[f64], i: usize) -> f64 {
    let n = t.len();
    if i == 0 {
        (y[1] - y[0]) / (t[1] - t[0])
    } else if i == n - 1 {
        (y[n - 1] - y[n - 2]) / (t[n - 1] - t[n - 2])
    } else {
        let h0 = t[i] - t[i - 1];
        let h1 = t[i + 1] - t[i];
        let d0 = (y[i] - y[i - 1]) / h0;
        let d1 = (y[i + 1] - y[i]) / h1;
        if d0 * d1 <= 0.0 {
            0.0
        } else {
            let w1 = 2.0 * h1 + h0;
            let w2 = h1 + 2.0 * h0;
            (w1 + w2) / (w1 / d0 + w2 / d1)
        }
    }
}

/// Interpolates `(t, y)` at sorted `grid` points inside `[t_0, t_last]`.
fn interpolate(t: &[f64], y: &[f64], grid: &[f64], method: Interpolation) -> Vec<f64> {
    let mut out = Vec::with_capacity(grid.len());
    let mut j = 0;
    for &g in grid {
        while j + 2 < t.len() && t[j + 1] < g {
            j += 1;
        }
        let (t0, t1) = (t[j], t[j + 1]);
        let h = t1 - t0;
        let u = ((g - t0) / h).clamp(0.0, 1.0);
        let v = match method {
            Interpolation::Linear => y[j] + u * (y[j + 1] - y[j]),
            Interpolation::Pchip => {
                let (m0, m1) = (slope(t, y, j) * h, slope(t, y, j + 1) * h);
                let u2 = u * u;
                let u3 = u2 * u;
                (2.0 * u3 - 3.0 * u2 + 1.0) * y[j]
                    + (u3 - 2.0 * u2 + u) * m0
                    + (-2.0 * u3 + 3.0 * u2) * y[j + 1]
                    + (u3 - u2) * m1
            }
        };
        out.push(v);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::signal::types::Quantity;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn rounded_stamps_are_uniform() {
        let t: Vec<f64> = (0..1000).map(|k| (k as f64 * 6.0547e-4 * 1e6).round() / 1e6).collect();
        let r = assess_sampling(&t, &ResampleOptions::default()).unwrap();
        assert!(r.is_uniform, "{r:?}");
        assert!((r.mean_rate_hz - 1.0 / 6.0547e-4).abs() < 0.05);
    }

    #[test]
    fn jittered_stamps_with_gap_are_resampled_accurately() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut t = Vec::new();
        let mut now = 0.0;
        for k in 0..4000 {
            t.push(now);
            let base = 2.5e-4 * (0.6 + 0.8 * rng.random::<f64>());
            now += if k == 2000 { 6e-3 } else { base };
        }
        let f0 = 20.0;
        let y: Vec<f64> = t.iter().map(|ti| (2.0 * std::f64::consts::PI * f0 * ti).sin()).collect();
        let s =
            IrregularSeries { time_s: t.clone(), channels: vec![Channel::new("a", Quantity::Acceleration, 1.0, y)] };
        let (ts, w) = resample_uniform(&s, &ResampleOptions::default()).unwrap();
        assert!(w.iter().any(|w| w.code == WarningCode::IrregularSampling));
        // One summary warning plus one for the (only) gap.
        assert_eq!(w.iter().filter(|w| w.code == WarningCode::SamplingGap).count(), 2);
        // PCHIP error for a 20 Hz sine at ~4 kHz is ~A (ωh)²/8 ≈ 1e-4 away from the gap.
        for k in (0..ts.len()).step_by(37) {
            let tk = ts.time_s(k);
            if (tk - t[2000]).abs() < 0.01 {
                continue;
            }
            let exact = (2.0 * std::f64::consts::PI * f0 * tk).sin();
            assert!((ts.channels[0].samples[k] - exact).abs() < 3e-4, "{k}");
        }
    }

    #[test]
    fn pchip_keeps_saturated_runs_flat() {
        let t: Vec<f64> = (0..200).map(|k| k as f64 * 1e-3 + 1e-4 * ((k * 7 % 5) as f64)).collect();
        let y: Vec<f64> = t.iter().map(|ti| (3.0 * (40.0 * ti).sin()).clamp(-2.0, 2.0)).collect();
        let s = IrregularSeries { time_s: t, channels: vec![Channel::new("a", Quantity::Acceleration, 1.0, y)] };
        let (ts, _) = resample_uniform(&s, &ResampleOptions::default()).unwrap();
        let max = ts.channels[0].samples.iter().copied().fold(f64::MIN, f64::max);
        assert!(max <= 2.0 + 1e-12, "overshoot {max}");
    }

    #[test]
    fn non_monotonic_is_error() {
        let r = assess_sampling(&[0.0, 1.0, 0.5, 2.0], &ResampleOptions::default());
        assert!(matches!(r, Err(SignalError::NonMonotonicTime { index: 2, .. })));
    }
}
