//! Amplitude-dependent damping: ζ over successive windows of a mode's decay against the
//! window's mean amplitude, and a regression test of whether ζ changes with amplitude.
//!
//! Why: viscous (linear) damping gives the same ζ at every amplitude; micro-slip friction in
//! a clamp dissipates more per cycle at larger amplitude, so ζ *rises with amplitude* during
//! the decay. The isolated mode's robust window is cut into consecutive, non-overlapping
//! windows of `cycles_per_window` cycles — shorter, down to `min_cycles_per_window`, when the
//! decay is too short for [`TARGET_WINDOWS`] windows of that length (dry friction stops a
//! decay within a few tens of cycles, and its rising ζ at falling amplitude is the evidence);
//! each gets a Hilbert-envelope fit (ζ_i) and its mean envelope (A_i, SI unit of the response).
//! An ordinary least-squares line `ζ = ζ_0 + s·A` is fitted; the slope's t-statistic
//! `s / SE(s)` with `n − 2` degrees of freedom gives a two-sided p-value, and the dependence is called `significant` when `p < significance_level`
//! (default 0.05). The confidence interval of the slope at `1 − significance_level` is
//! reported too. The per-window ζ_i are treated as independent (windows do not overlap).

use super::damping::{ModeDecay, envelope_fit_range};
use super::error::{SignalError, check_fraction, check_positive};
use super::stats::{linear_fit, student_t_quantile, student_t_two_sided_p};

/// Number of windows a decay is cut into when it is too short for windows of `cycles_per_window`.
pub const TARGET_WINDOWS: usize = 8;

/// Options of the amplitude-dependence analysis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AmplitudeDependenceOptions {
    /// Window length [cycles] when the decay is long enough for [`TARGET_WINDOWS`] of them.
    pub cycles_per_window: f64,
    /// Shortest window [cycles] a short decay is cut into (two periods: the envelope fit sees the carrier twice).
    pub min_cycles_per_window: f64,
    pub min_windows: usize,
    pub significance_level: f64,
}

impl Default for AmplitudeDependenceOptions {
    fn default() -> Self {
        Self { cycles_per_window: 15.0, min_cycles_per_window: 2.0, min_windows: 4, significance_level: 0.05 }
    }
}

/// One window of the decay.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AmplitudeWindow {
    pub start_s: f64,
    pub end_s: f64,
    pub mean_amplitude: f64,
    pub damping_ratio: f64,
}

/// Regression of ζ on amplitude.
#[derive(Debug, Clone, PartialEq)]
pub struct AmplitudeDependence {
    pub windows: Vec<AmplitudeWindow>,
    /// SI unit of the amplitudes (the response channel's; set by the analysis, "" here).
    pub amplitude_unit: &'static str,
    /// ζ at zero amplitude (intercept).
    pub damping_at_zero_amplitude: f64,
    /// dζ / dA per SI unit of the response amplitude.
    pub slope_per_unit: f64,
    pub slope_std_error: f64,
    pub t_statistic: f64,
    pub p_value: f64,
    /// Confidence interval of the slope at `1 − significance_level`.
    pub slope_confidence_interval: (f64, f64),
    pub significance_level: f64,
    /// p < significance_level.
    pub significant: bool,
}

/// Windows the mode's robust window and tests ζ against amplitude.
pub fn amplitude_dependent_damping(
    mode: &ModeDecay,
    natural_frequency_hz: f64,
    options: &AmplitudeDependenceOptions,
) -> Result<AmplitudeDependence, SignalError> {
    check_positive("natural_frequency_hz", natural_frequency_hz)?;
    check_positive("cycles_per_window", options.cycles_per_window)?;
    check_positive("min_cycles_per_window", options.min_cycles_per_window)?;
    if options.min_cycles_per_window > options.cycles_per_window {
        return Err(SignalError::InvalidParameter {
            name: "min_cycles_per_window",
            value: options.min_cycles_per_window,
            expected: "must not exceed cycles_per_window",
        });
    }
    check_fraction("significance_level", options.significance_level)?;
    let (a, b) = mode.window;
    let span_cycles = (b - a) as f64 / mode.sample_rate_hz * natural_frequency_hz;
    let cycles = (span_cycles / TARGET_WINDOWS as f64).clamp(options.min_cycles_per_window, options.cycles_per_window);
    let len = ((cycles / natural_frequency_hz) * mode.sample_rate_hz).ceil() as usize;
    let count = (b - a) / len.max(1);
    if count < options.min_windows.max(3) {
        return Err(SignalError::TooFewSamples {
            channel: "response".into(),
            found: count,
            min: options.min_windows.max(3),
            purpose: "amplitude windows (decay too short for the requested cycles per window)",
        });
    }
    let mut windows = Vec::with_capacity(count);
    for k in 0..count {
        let (s, e) = (a + k * len, a + (k + 1) * len);
        let fit = envelope_fit_range(mode, s, e)?;
        let mean_amp = mode.analytic[s..e].iter().map(|c| c.norm()).sum::<f64>() / (e - s) as f64;
        windows.push(AmplitudeWindow {
            start_s: mode.time_s(s),
            end_s: mode.time_s(e),
            mean_amplitude: mean_amp,
            damping_ratio: fit.damping.damping_ratio,
        });
    }
    let x: Vec<f64> = windows.iter().map(|w| w.mean_amplitude).collect();
    let y: Vec<f64> = windows.iter().map(|w| w.damping_ratio).collect();
    let fit = linear_fit(&x, &y)?;
    let dof = fit.dof();
    let (t_statistic, p_value) = if fit.slope_std_error > 0.0 {
        let t = fit.slope / fit.slope_std_error;
        (t, student_t_two_sided_p(t, dof))
    } else {
        // A perfect line: infinitely significant unless the slope is exactly zero.
        if fit.slope == 0.0 { (0.0, 1.0) } else { (f64::MAX.copysign(fit.slope), 0.0) }
    };
    let q = student_t_quantile(1.0 - 0.5 * options.significance_level, dof);
    Ok(AmplitudeDependence {
        windows,
        amplitude_unit: "",
        damping_at_zero_amplitude: fit.intercept,
        slope_per_unit: fit.slope,
        slope_std_error: fit.slope_std_error,
        t_statistic,
        p_value,
        slope_confidence_interval: (fit.slope - q * fit.slope_std_error, fit.slope + q * fit.slope_std_error),
        significance_level: options.significance_level,
        significant: p_value < options.significance_level,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::signal::damping::{IsolationOptions, isolate_mode};
    use crate::physics::signal::filter::Band;
    use std::f64::consts::PI;

    /// Decay whose instantaneous damping ratio is ζ(A) = ζ0 + k·A (integrated envelope ODE).
    fn decay(fs: f64, n: usize, f0: f64, zeta0: f64, k: f64) -> Vec<f64> {
        let w = 2.0 * PI * f0;
        let mut amp = 1.0;
        let mut phase: f64 = 0.0;
        let dt = 1.0 / fs;
        let mut out = vec![0.0; 100];
        for _ in 0..n {
            out.push(amp * phase.sin());
            amp *= (-(zeta0 + k * amp) * w * dt).exp();
            phase += w * dt;
        }
        out
    }

    #[test]
    fn friction_like_damping_is_significant_and_viscous_is_not() {
        let fs = 4000.0;
        let band = Band::around(50.0, 15.0, 10.0);
        let opts = AmplitudeDependenceOptions::default();
        let friction = decay(fs, 40_000, 50.0, 0.004, 0.01);
        let m = isolate_mode(&friction, fs, 100, &band, &IsolationOptions::default()).unwrap();
        let dep = amplitude_dependent_damping(&m, 50.0, &opts).unwrap();
        assert!(dep.significant, "{dep:?}");
        assert!((dep.slope_per_unit / 0.01 - 1.0).abs() < 0.1, "{dep:?}");
        let viscous = decay(fs, 40_000, 50.0, 0.006, 0.0);
        let m = isolate_mode(&viscous, fs, 100, &band, &IsolationOptions::default()).unwrap();
        let dep = amplitude_dependent_damping(&m, 50.0, &opts).unwrap();
        assert!(dep.slope_per_unit.abs() < 5e-4, "{dep:?}");
    }

    /// A decay too short for four windows of 15 cycles is cut into eight shorter ones (at least two cycles each) and
    /// its slope ζ(A) = ζ0 + k·A is still recovered.
    #[test]
    fn a_short_decay_gets_eight_shorter_windows() {
        let (fs, f0, k) = (4000.0, 50.0, 0.01);
        let band = Band::around(f0, 15.0, 10.0);
        let opts = AmplitudeDependenceOptions::default();
        let short = decay(fs, 6000, f0, 0.003, k);
        let m = isolate_mode(&short, fs, 100, &band, &IsolationOptions::default()).unwrap();
        let span_cycles = (m.window.1 - m.window.0) as f64 / m.sample_rate_hz * f0;
        assert!(span_cycles < 4.0 * opts.cycles_per_window, "the test wants a short decay: {span_cycles} cycles");
        let dep = amplitude_dependent_damping(&m, f0, &opts).unwrap();
        assert_eq!(dep.windows.len(), TARGET_WINDOWS, "{dep:?}");
        let cycles = (dep.windows[0].end_s - dep.windows[0].start_s) * f0;
        assert!(cycles >= opts.min_cycles_per_window && cycles < opts.cycles_per_window, "{cycles}");
        assert!(dep.significant, "{dep:?}");
        assert!((dep.slope_per_unit / k - 1.0).abs() < 0.15, "{dep:?}");
        // the shortest window may not exceed the longest
        let bad = AmplitudeDependenceOptions { min_cycles_per_window: 20.0, ..opts };
        assert!(amplitude_dependent_damping(&m, f0, &bad).is_err());
    }
}
