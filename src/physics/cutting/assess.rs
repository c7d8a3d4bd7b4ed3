//! What a simulated cut's series say: the RMS values, the chatter frequency, the growth of the regenerative mode and
//! the verdict. Shared by the linear kernel ([`super::sim`]) and the kernel with the impact damper's balls
//! ([`super::balls`]); only how the growth is read differs ([`Reading`]).

use crate::physics::signal::spectrum::{SpectrumWindow, amplitude_spectrum, interpolate_peak_log};
use crate::physics::signal::stats::linear_fit;

/// Share of the run (from its start) skipped before the growth rate is fitted: the engagement transient and the
/// non-dominant roots decay there.
const FIT_SKIP_FRACTION: f64 = 0.4;
/// Chatter periods per RMS window of the growth fit.
const PERIODS_PER_WINDOW: f64 = 4.0;
/// Fewest RMS windows a growth fit needs.
const MIN_WINDOWS: usize = 6;
/// The growth fit ends where |y − y_eq| last exceeds this share of the steady deflection (the engagement transient
/// starts at about the steady deflection; round-off of y is ~1e-16 of it, far below).
const FLOOR_RELATIVE: f64 = 1e-9;
/// … or of this share of the feed when the steady deflection is smaller (modes nearly perpendicular to the force).
const FLOOR_FEED_SHARE: f64 = 1e-6;
/// With balls: a slope counts as growth or decay only beyond this many standard errors.
const SIGNIFICANCE_SE: f64 = 2.0;
/// With balls: the cut is stable when the vibration over the run's last tenth (RMS about its mean) is below this
/// share of the steady deflection — the engagement transient, which starts at about the steady deflection, has died
/// out by a factor of 100. A vibration the balls hold at an amplitude (a limit cycle, chaotic or not) is chatter,
/// whatever the slope of a fit through it says.
const DECAYED_RELATIVE: f64 = 1e-2;
/// … over this share of the run, at its end.
const DECAYED_WINDOW: f64 = 0.1;

/// What decided the verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VerdictBasis {
    /// The sign of the fitted growth rate of the regenerative mode (the tool stayed in the cut in the settled window).
    GrowthRate,
    /// The tool still left the cut in the settled window.
    LeftTheCut,
    /// Neither could be assessed (too short a run for a fit, the tool in the cut): called stable, with the fit
    /// missing in the result.
    NoGrowthFit,
    /// With balls: the vibration did not die out (over the run's last tenth it is above 1 % of the steady
    /// deflection) and did not grow significantly — a limit cycle the balls hold (chatter held at an amplitude, not
    /// removed).
    LimitCycle,
    /// With balls: the vibration died out (below 1 % of the steady deflection over the run's last tenth): stable.
    Decayed,
}

/// Stable or chatter, by the regenerative criterion.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    Stable,
    Chatter,
}

/// The fitted growth of the regenerative mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GrowthFit {
    /// Slope of ln RMS(y − y_eq) (1/s): > 0 grows, < 0 decays.
    pub rate_per_s: f64,
    /// Its standard error from the regression (1/s).
    pub std_error_per_s: f64,
    /// Fit window (s).
    pub from_s: f64,
    pub to_s: f64,
    /// RMS windows in the fit.
    pub windows: usize,
}

/// The outcome of one simulated cut.
#[derive(Debug, Clone, PartialEq)]
pub struct CuttingRun {
    /// Integration step (s) and steps per revolution (the kernel with balls: its smallest step, and 0).
    pub step_s: f64,
    pub steps_per_revolution: usize,
    /// Interval of the stored series (s); sample i is at i · sample_interval_s.
    pub sample_interval_s: f64,
    /// Tool displacement along n, out of the cut (m).
    pub normal_displacement_m: Vec<f64>,
    /// Tool displacement along the in-plane tangent t (m).
    pub tangent_displacement_m: Vec<f64>,
    /// Tool acceleration along n (m/s²).
    pub normal_acceleration_m_s2: Vec<f64>,
    /// Chip thickness h (m), negative while out of the cut.
    pub chip_thickness_m: Vec<f64>,
    /// y_eq, the steady cut's deflection along n (m).
    pub steady_deflection_m: f64,
    /// Start of the settled window (s): the run's second half.
    pub settled_from_s: f64,
    /// Share of the settled window spent out of the cut.
    pub out_of_cut_fraction: f64,
    /// First time after the first revolution the tool left the cut (s).
    pub first_exit_s: Option<f64>,
    /// RMS acceleration along n over the settled window (m/s²).
    pub rms_acceleration_m_s2: f64,
    /// RMS of y − y_eq over the settled window (m).
    pub rms_vibration_m: f64,
    /// Dominant frequency of y − y_eq in the analysed window (Hz).
    pub chatter_frequency_hz: Option<f64>,
    pub growth: Option<GrowthFit>,
    pub verdict: Verdict,
    pub verdict_basis: VerdictBasis,
    /// RMS acceleration above the shop-floor limit.
    pub shop_floor_chatter: bool,
    pub rms_acceleration_limit_m_s2: f64,
}

/// How the growth of the regenerative mode is read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Reading {
    /// A linear structure: the deviation from the steady deflection y_eq, chatter when the slope is positive.
    Linear,
    /// With balls: the deviation from each window's mean (resting balls shift the equilibrium slightly); stable only
    /// when the vibration has died out by the run's end, else chatter — growing (slope beyond two standard errors)
    /// or held as a limit cycle.
    Nonlinear,
}

/// The stored series of a run, every `sample_dt` seconds from t = 0.
#[derive(Debug, Clone, Default)]
pub(crate) struct Series {
    pub sample_dt: f64,
    pub y: Vec<f64>,
    pub x: Vec<f64>,
    pub a: Vec<f64>,
    pub h: Vec<f64>,
}

/// The facts of a run its integrator counted.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Facts {
    pub step_s: f64,
    pub steps_per_revolution: usize,
    pub steady_deflection_m: f64,
    pub feed_m: f64,
    pub settled_from_s: f64,
    /// First sample of the settled window.
    pub settled_sample: usize,
    pub out_of_cut_fraction: f64,
    /// The tool left the cut somewhere in the settled window.
    pub left_cut_settled: bool,
    /// First exit after the first revolution: time (s) and the sample it falls in.
    pub first_exit: Option<(f64, usize)>,
    /// The sample of the last step spent out of the cut (any time).
    pub last_exit_sample: Option<usize>,
    pub rms_acceleration_limit_m_s2: f64,
}

/// Reads the series: RMS values, chatter frequency, growth fit and verdict.
pub(crate) fn assess(s: Series, f: Facts, reading: Reading) -> CuttingRun {
    let steady = f.steady_deflection_m;
    let n_s = s.y.len();
    let settled_sample = f.settled_sample.min(n_s - 1);
    let rms =
        |x: &[f64], offset: f64| (x.iter().map(|a| (a - offset) * (a - offset)).sum::<f64>() / x.len() as f64).sqrt();
    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    let rms_acceleration_m_s2 = rms(&s.a[settled_sample..], 0.0);
    let rms_vibration_m = rms(&s.y[settled_sample..], steady);

    // Growth fit: over the last (1 − skip) of the run, ending where the tool first leaves the cut, or where a
    // decaying vibration has fallen to the floor (below it the deviation is the round-off of y_eq, and its RMS no
    // longer decays).
    let exit_sample = match f.first_exit {
        Some((_, i)) => i.min(n_s),
        None => n_s,
    };
    let floor = FLOOR_RELATIVE * steady.abs().max(FLOOR_FEED_SHARE * f.feed_m);
    let (start_sample, end_sample) = match reading {
        Reading::Linear => {
            let above = s.y[..exit_sample].iter().rposition(|y| (y - steady).abs() >= floor).map_or(0, |i| i + 1);
            let end = exit_sample.min(above);
            ((FIT_SKIP_FRACTION * end as f64) as usize, end)
        }
        // with balls the tool may leave the cut in the engagement transient and settle back into it: the fit
        // starts after the last exit — unless the tool still leaves it in the settled window (that decides the
        // verdict), when the growth up to the first exit is fitted as for the linear kernel; the windows below the
        // floor are dropped by the fit itself (about each window's mean)
        Reading::Nonlinear if f.left_cut_settled => ((FIT_SKIP_FRACTION * exit_sample as f64) as usize, exit_sample),
        Reading::Nonlinear => {
            let skip = (FIT_SKIP_FRACTION * n_s as f64) as usize;
            (f.last_exit_sample.map_or(skip, |i| skip.max(i + 1)).min(n_s), n_s)
        }
    };
    let analysed = if end_sample > start_sample + 8 { start_sample..end_sample } else { settled_sample..n_s };
    let centre = match reading {
        Reading::Linear => steady,
        Reading::Nonlinear => mean(&s.y[analysed.clone()]),
    };
    let chatter_frequency_hz = dominant_frequency(&s.y[analysed.clone()], centre, s.sample_dt);
    let growth = match chatter_frequency_hz {
        Some(fc) if end_sample > start_sample + 8 => {
            let seg = &s.y[start_sample..end_sample];
            let fit = match reading {
                Reading::Linear => growth_fit(seg, Centre::Fixed(steady), s.sample_dt, fc, 0.0),
                Reading::Nonlinear => growth_fit(seg, Centre::WindowMean, s.sample_dt, fc, floor),
            };
            fit.map(|mut g| {
                g.from_s += start_sample as f64 * s.sample_dt;
                g.to_s += start_sample as f64 * s.sample_dt;
                g
            })
        }
        _ => None,
    };
    let decayed = || {
        let tail = &s.y[((1.0 - DECAYED_WINDOW) * n_s as f64) as usize..];
        rms(tail, mean(tail)) < DECAYED_RELATIVE * steady.abs().max(FLOOR_FEED_SHARE * f.feed_m)
    };
    let (verdict, verdict_basis) = if f.left_cut_settled {
        (Verdict::Chatter, VerdictBasis::LeftTheCut)
    } else {
        match (reading, growth) {
            (Reading::Linear, Some(g)) => {
                (if g.rate_per_s > 0.0 { Verdict::Chatter } else { Verdict::Stable }, VerdictBasis::GrowthRate)
            }
            (Reading::Linear, None) => (Verdict::Stable, VerdictBasis::NoGrowthFit),
            (Reading::Nonlinear, _) if decayed() => (Verdict::Stable, VerdictBasis::Decayed),
            (Reading::Nonlinear, Some(g)) if g.rate_per_s > SIGNIFICANCE_SE * g.std_error_per_s => {
                (Verdict::Chatter, VerdictBasis::GrowthRate)
            }
            (Reading::Nonlinear, _) => (Verdict::Chatter, VerdictBasis::LimitCycle),
        }
    };
    CuttingRun {
        step_s: f.step_s,
        steps_per_revolution: f.steps_per_revolution,
        sample_interval_s: s.sample_dt,
        normal_displacement_m: s.y,
        tangent_displacement_m: s.x,
        normal_acceleration_m_s2: s.a,
        chip_thickness_m: s.h,
        steady_deflection_m: steady,
        settled_from_s: f.settled_from_s,
        out_of_cut_fraction: f.out_of_cut_fraction,
        first_exit_s: f.first_exit.map(|(t, _)| t),
        rms_acceleration_m_s2,
        rms_vibration_m,
        chatter_frequency_hz,
        growth,
        verdict,
        verdict_basis,
        shop_floor_chatter: rms_acceleration_m_s2 > f.rms_acceleration_limit_m_s2,
        rms_acceleration_limit_m_s2: f.rms_acceleration_limit_m_s2,
    }
}

/// The highest peak of the Hann-windowed amplitude spectrum of x − offset (log-parabola interpolated), or `None`
/// for a segment too short or without vibration.
fn dominant_frequency(x: &[f64], offset: f64, dt: f64) -> Option<f64> {
    if x.len() < 16 {
        return None;
    }
    let centred: Vec<f64> = x.iter().map(|a| a - offset).collect();
    let spectrum = amplitude_spectrum(&centred, 1.0 / dt, SpectrumWindow::Hann, 4).ok()?;
    let k = (1..spectrum.amplitude.len()).max_by(|&a, &b| spectrum.amplitude[a].total_cmp(&spectrum.amplitude[b]))?;
    if spectrum.amplitude[k] <= 0.0 || !spectrum.amplitude[k].is_finite() {
        return None;
    }
    let (offset_bins, _) = interpolate_peak_log(&spectrum.amplitude, k);
    Some((k as f64 + offset_bins) * spectrum.bin_hz)
}

/// What a window's RMS is taken about.
#[derive(Debug, Clone, Copy)]
enum Centre {
    Fixed(f64),
    WindowMean,
}

/// Slope of ln RMS(x − centre) over consecutive windows of four periods of `frequency_hz`; trailing windows whose
/// RMS is below `floor` are left out (a vibration decayed to the floor no longer has a trend).
fn growth_fit(x: &[f64], centre: Centre, dt: f64, frequency_hz: f64, floor: f64) -> Option<GrowthFit> {
    let window = ((PERIODS_PER_WINDOW / frequency_hz) / dt).round() as usize;
    if window < 4 {
        return None;
    }
    let count = x.len() / window;
    if count < MIN_WINDOWS {
        return None;
    }
    let mut t = Vec::with_capacity(count);
    let mut ln_rms = Vec::with_capacity(count);
    let mut last_above = 0;
    for w in 0..count {
        let seg = &x[w * window..(w + 1) * window];
        let c = match centre {
            Centre::Fixed(c) => c,
            Centre::WindowMean => seg.iter().sum::<f64>() / window as f64,
        };
        let ms = seg.iter().map(|a| (a - c) * (a - c)).sum::<f64>() / window as f64;
        if ms > 0.0 && ms.is_finite() {
            t.push((w as f64 + 0.5) * window as f64 * dt);
            ln_rms.push(0.5 * ms.ln());
            if ms.sqrt() >= floor {
                last_above = t.len();
            }
        }
    }
    t.truncate(last_above);
    ln_rms.truncate(last_above);
    if t.len() < MIN_WINDOWS {
        return None;
    }
    let fit = linear_fit(&t, &ln_rms).ok()?;
    Some(GrowthFit {
        rate_per_s: fit.slope,
        std_error_per_s: fit.slope_std_error,
        from_s: 0.0,
        to_s: t[t.len() - 1] + 0.5 * window as f64 * dt,
        windows: t.len(),
    })
}
