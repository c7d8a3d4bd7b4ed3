//! The time integration of one cut and the quantities read from it (see the module docs of `cutting`).

use crate::physics::progress::{Cancel, Progress};
use crate::physics::signal::spectrum::{SpectrumWindow, amplitude_spectrum, interpolate_peak_log};
use crate::physics::signal::stats::linear_fit;

use super::{CuttingError, CuttingProblem, SimMode, Validated, validate};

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
    /// Integration step (s) and steps per revolution.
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
    /// Share of the settled window's steps spent out of the cut.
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

/// State derivative; `z_delayed` is the surface one revolution earlier at the stage time. Returns the chip thickness
/// and the displacement y along n.
fn rhs(modes: &[SimMode], v: &Validated, q: &[f64], qd: &[f64], z_delayed: f64, acc: &mut [f64]) -> (f64, f64) {
    let y: f64 = modes.iter().zip(q).map(|(m, q)| m.normal_share * q).sum();
    let h = v.feed_m + z_delayed - y;
    let force = if h > 0.0 { v.k_f * v.depth_m * h } else { 0.0 };
    for (j, m) in modes.iter().enumerate() {
        acc[j] = m.force_share * force / m.mass_kg - m.two_zeta_omega * qd[j] - m.omega_sq * q[j];
    }
    (h, y)
}

/// Simulates one cut. Progress is reported about a hundred times; `cancel` is polled as often.
pub fn simulate(p: &CuttingProblem, progress: &dyn Progress, cancel: &dyn Cancel) -> Result<CuttingRun, CuttingError> {
    let v = validate(p)?;
    let modes = &v.modes;
    let nm = modes.len();
    let dt = v.step_s;
    let per_rev = v.steps_per_revolution;
    // Surface ring: value and slope at the last per_rev + 1 grid points (index n mod (per_rev + 1)).
    let ring = per_rev + 1;
    let mut z_val = vec![0.0; ring];
    let mut z_slope = vec![0.0; ring];
    let delayed = |z: &[f64], n: isize| -> f64 { if n < 0 { 0.0 } else { z[n as usize % ring] } };

    let mut q = vec![0.0; nm];
    let mut qd = vec![0.0; nm];
    let (mut k1q, mut k1v) = (vec![0.0; nm], vec![0.0; nm]);
    let (mut k2q, mut k2v) = (vec![0.0; nm], vec![0.0; nm]);
    let (mut k3q, mut k3v) = (vec![0.0; nm], vec![0.0; nm]);
    let (mut k4q, mut k4v) = (vec![0.0; nm], vec![0.0; nm]);
    let (mut tq, mut tv) = (vec![0.0; nm], vec![0.0; nm]);

    let n_samples = v.total_steps / v.sample_every + 1;
    let mut y_s = Vec::with_capacity(n_samples);
    let mut x_s = Vec::with_capacity(n_samples);
    let mut a_s = Vec::with_capacity(n_samples);
    let mut h_s = Vec::with_capacity(n_samples);
    let settled_step = v.total_steps / 2;
    let mut out_settled = 0usize;
    let mut first_exit: Option<usize> = None;
    let report_every = (v.total_steps / 100).max(1);

    for n in 0..=v.total_steps {
        let back = n as isize - per_rev as isize;
        let z0 = delayed(&z_val, back);
        let s0 = delayed(&z_slope, back);
        // Stage 1 (also the step's diagnostics).
        let (h, y) = rhs(modes, &v, &q, &qd, z0, &mut k1v);
        let yd: f64 = modes.iter().zip(&qd).map(|(m, v)| m.normal_share * v).sum();
        if !(y.is_finite() && yd.is_finite() && h.is_finite()) {
            return Err(CuttingError::NonFinite { time_s: n as f64 * dt });
        }
        let cutting = h > 0.0;
        let slot = n % ring;
        if cutting {
            z_val[slot] = y;
            z_slope[slot] = yd;
        } else {
            z_val[slot] = z0 + v.feed_m;
            z_slope[slot] = s0;
            if n >= per_rev && first_exit.is_none() {
                first_exit = Some(n);
            }
            if n >= settled_step {
                out_settled += 1;
            }
        }
        if n % v.sample_every == 0 {
            y_s.push(y);
            x_s.push(modes.iter().zip(&q).map(|(m, q)| m.tangent_share * q).sum());
            a_s.push(modes.iter().zip(&k1v).map(|(m, a)| m.normal_share * a).sum());
            h_s.push(h);
        }
        if n == v.total_steps {
            break;
        }
        if n % report_every == 0 {
            if cancel.is_cancelled() {
                return Err(CuttingError::Cancelled);
            }
            progress.report(n as f64 / v.total_steps as f64);
        }
        // The delayed surface at t + h/2 (cubic Hermite midpoint) and t + h.
        let z1 = delayed(&z_val, back + 1);
        let s1 = delayed(&z_slope, back + 1);
        let z_mid = 0.5 * (z0 + z1) + dt * (s0 - s1) / 8.0;
        k1q.copy_from_slice(&qd);
        for j in 0..nm {
            tq[j] = q[j] + 0.5 * dt * k1q[j];
            tv[j] = qd[j] + 0.5 * dt * k1v[j];
        }
        k2q.copy_from_slice(&tv);
        rhs(modes, &v, &tq, &tv, z_mid, &mut k2v);
        for j in 0..nm {
            tq[j] = q[j] + 0.5 * dt * k2q[j];
            tv[j] = qd[j] + 0.5 * dt * k2v[j];
        }
        k3q.copy_from_slice(&tv);
        rhs(modes, &v, &tq, &tv, z_mid, &mut k3v);
        for j in 0..nm {
            tq[j] = q[j] + dt * k3q[j];
            tv[j] = qd[j] + dt * k3v[j];
        }
        k4q.copy_from_slice(&tv);
        rhs(modes, &v, &tq, &tv, z1, &mut k4v);
        for j in 0..nm {
            q[j] += dt / 6.0 * (k1q[j] + 2.0 * k2q[j] + 2.0 * k3q[j] + k4q[j]);
            qd[j] += dt / 6.0 * (k1v[j] + 2.0 * k2v[j] + 2.0 * k3v[j] + k4v[j]);
        }
    }
    progress.report(1.0);

    let sample_dt = dt * v.sample_every as f64;
    let steady: f64 = modes.iter().map(|m| m.force_share * m.normal_share / m.stiffness_n_m).sum::<f64>()
        * v.k_f
        * v.depth_m
        * v.feed_m;
    let n_s = y_s.len();
    let settled_sample = (settled_step / v.sample_every).min(n_s - 1);
    let settled_steps = v.total_steps + 1 - settled_step;
    let out_of_cut_fraction = out_settled as f64 / settled_steps as f64;
    let rms =
        |x: &[f64], offset: f64| (x.iter().map(|a| (a - offset) * (a - offset)).sum::<f64>() / x.len() as f64).sqrt();
    let rms_acceleration_m_s2 = rms(&a_s[settled_sample..], 0.0);
    let rms_vibration_m = rms(&y_s[settled_sample..], steady);

    // Growth fit: over the last (1 − skip) of the run, ending where the tool first leaves the cut, or where a
    // decaying vibration has fallen to the floor (below it the deviation is the round-off of y_eq, and its RMS no
    // longer decays).
    let exit_sample = match first_exit {
        Some(n) => (n / v.sample_every).min(n_s),
        None => n_s,
    };
    let floor = FLOOR_RELATIVE * steady.abs().max(FLOOR_FEED_SHARE * v.feed_m);
    let above_floor = y_s[..exit_sample].iter().rposition(|y| (y - steady).abs() >= floor).map_or(0, |i| i + 1);
    let end_sample = exit_sample.min(above_floor);
    let start_sample = (FIT_SKIP_FRACTION * end_sample as f64) as usize;
    let analysed = if end_sample > start_sample + 8 { start_sample..end_sample } else { settled_sample..n_s };
    let chatter_frequency_hz = dominant_frequency(&y_s[analysed.clone()], steady, sample_dt);
    let growth = match chatter_frequency_hz {
        Some(f) if end_sample > start_sample + 8 => growth_fit(&y_s[start_sample..end_sample], steady, sample_dt, f)
            .map(|mut g| {
                g.from_s += start_sample as f64 * sample_dt;
                g.to_s += start_sample as f64 * sample_dt;
                g
            }),
        _ => None,
    };
    let (verdict, verdict_basis) = if out_settled > 0 {
        (Verdict::Chatter, VerdictBasis::LeftTheCut)
    } else if let Some(g) = growth {
        (if g.rate_per_s > 0.0 { Verdict::Chatter } else { Verdict::Stable }, VerdictBasis::GrowthRate)
    } else {
        (Verdict::Stable, VerdictBasis::NoGrowthFit)
    };
    Ok(CuttingRun {
        step_s: dt,
        steps_per_revolution: per_rev,
        sample_interval_s: sample_dt,
        normal_displacement_m: y_s,
        tangent_displacement_m: x_s,
        normal_acceleration_m_s2: a_s,
        chip_thickness_m: h_s,
        steady_deflection_m: steady,
        settled_from_s: settled_step as f64 * dt,
        out_of_cut_fraction,
        first_exit_s: first_exit.map(|n| n as f64 * dt),
        rms_acceleration_m_s2,
        rms_vibration_m,
        chatter_frequency_hz,
        growth,
        verdict,
        verdict_basis,
        shop_floor_chatter: rms_acceleration_m_s2 > p.rms_acceleration_limit_m_s2,
        rms_acceleration_limit_m_s2: p.rms_acceleration_limit_m_s2,
    })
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

/// Slope of ln RMS(x − offset) over consecutive windows of four periods of `frequency_hz`.
fn growth_fit(x: &[f64], offset: f64, dt: f64, frequency_hz: f64) -> Option<GrowthFit> {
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
    for w in 0..count {
        let seg = &x[w * window..(w + 1) * window];
        let ms = seg.iter().map(|a| (a - offset) * (a - offset)).sum::<f64>() / window as f64;
        if ms > 0.0 && ms.is_finite() {
            t.push((w as f64 + 0.5) * window as f64 * dt);
            ln_rms.push(0.5 * ms.ln());
        }
    }
    let fit = linear_fit(&t, &ln_rms).ok()?;
    Some(GrowthFit {
        rate_per_s: fit.slope,
        std_error_per_s: fit.slope_std_error,
        from_s: 0.0,
        to_s: (count * window) as f64 * dt,
        windows: t.len(),
    })
}
