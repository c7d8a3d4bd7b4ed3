//! Checks on the lines an impact analysis identified (split from `impact.rs`): whether a line is a stationary tone
//! rather than a mode (before the hit, over the record), and whether the hits of one record agree on every mode.
//! The hit record type they read is here too.

use rustfft::num_complex::Complex64;

use super::analysis_types::HitConsistency;
use super::modal_id::{FrfData, HitSpectrum, PoleGuess, fit_group};
use super::preprocess::Pulse;

/// One hit cut out of the record: force and response from `pre` samples before the onset, the force window and the
/// pulse in local indices.
pub(super) struct HitCut {
    pub(super) force: Vec<f64>,
    pub(super) response: Vec<f64>,
    pub(super) force_window: Vec<f64>,
    pub(super) pulse: Pulse,
}

/// Amplitude of a sinusoid at `omega` (with decay `sigma` from the first sample) fitted to `x` by least squares, and
/// the amplitude's noise standard deviation for white noise of `noise_std`.
fn sinusoid_amplitude(x: &[f64], fs: f64, omega: f64, sigma: f64, noise_std: f64) -> (f64, f64) {
    let (mut scc, mut sss, mut scs, mut syc, mut sys) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (i, v) in x.iter().enumerate() {
        let t = i as f64 / fs;
        let e = (-sigma * t).exp();
        let (s, c) = (omega * t).sin_cos();
        let (c, s) = (c * e, s * e);
        scc += c * c;
        sss += s * s;
        scs += c * s;
        syc += v * c;
        sys += v * s;
    }
    let det = scc * sss - scs * scs;
    if det.abs() < 1e-30 * (scc * sss).max(1e-300) {
        return (0.0, f64::INFINITY);
    }
    let a = (syc * sss - sys * scs) / det;
    let b = (sys * scc - syc * scs) / det;
    let sd = noise_std * (2.0 / (scc + sss).max(1e-300)).sqrt();
    (a.hypot(b), sd)
}

/// Why the line of pole `p` is a stationary tone, or `None` when it behaves as a mode (absent before the hit, or
/// decaying as its pole says). `cut` is the first hit's record (pre-trigger first).
pub(super) fn stationary(
    cut: &HitCut,
    fs: f64,
    p: &super::modal_id::FittedPole,
    noise_std: f64,
    len: usize,
) -> Option<String> {
    let omega_d = p.lambda().im;
    let sigma = -p.lambda().re;
    let pre = cut.pulse.onset_index;
    let start = cut.pulse.end_index + 1;
    if start + 16 >= len {
        return None;
    }
    let post = &cut.response[start..len.min(start + ((3.0 / sigma.max(1e-9)) * fs) as usize + 16)];
    let (a_post, _) = sinusoid_amplitude(post, fs, omega_d, sigma, noise_std);
    // 1. before the hit: a mode is silent, a tone is not
    if pre >= 8 && (pre as f64 / fs) * p.frequency_hz >= 1.0 {
        let (a_pre, sd_pre) = sinusoid_amplitude(&cut.response[..pre], fs, omega_d, 0.0, noise_std);
        if a_post > 5.0 * sd_pre {
            return (a_pre > 0.3 * a_post)
                .then(|| format!("it is present before the hit ({a_pre:.3e} against {a_post:.3e} after it)"));
        }
        // a weak line: still a tone when it is significantly there before the hit (Rayleigh tail e^(-8) = 3e-4)
        if a_pre > 4.0 * sd_pre {
            return Some(format!(
                "it is present before the hit ({a_pre:.3e}, {:.1} standard errors, against {a_post:.3e} after it)",
                a_pre / sd_pre
            ));
        }
    }
    // 2. over the record: a mode decays as its pole says, a tone keeps its amplitude
    let rest = &cut.response[start..len];
    let third = rest.len() / 3;
    if third < 16 {
        return None;
    }
    let dt = 2.0 * third as f64 / fs;
    let predicted = (-sigma * dt).exp();
    if predicted >= 0.75 {
        // The record is too short to show this line decay. At a mains frequency (50 or 60 Hz or a harmonic, within
        // 0.2 %) it cannot be told from hum and is not taken for a mode; elsewhere it is kept (a lightly damped mode).
        let f = p.frequency_hz;
        let mains = [50.0, 60.0].iter().any(|&m| {
            let k = (f / m).round();
            (1.0..=8.0).contains(&k) && (f / (k * m) - 1.0).abs() < 2e-3
        });
        return mains.then(|| {
            format!(
                "it lies at a mains frequency and the record is too short to show it decay (a mode with this pole \
                 would keep {predicted:.2} of its amplitude over the record): it cannot be told from hum"
            )
        });
    }
    let (a1, _) = sinusoid_amplitude(&rest[..third], fs, omega_d, 0.0, noise_std);
    let (a3, sd3) = sinusoid_amplitude(&rest[2 * third..], fs, omega_d, 0.0, noise_std);
    if a3 > 3.0 * sd3 && a3 > 0.85 * a1 {
        return Some(format!(
            "its amplitude does not decay over the record ({:.2} of the first third in the last, a mode with this \
             pole would keep {predicted:.2})",
            a3 / a1.max(1e-300)
        ));
    }
    None
}

/// Refits every mode hit by hit and compares.
#[allow(clippy::type_complexity)] // a local accessor closure over (f, ζ, amplitude, phase) tuples
pub(super) fn hit_consistency(
    freq: &[f64],
    spectra: &[HitSpectrum],
    noise_power: &[f64],
    order: i32,
    poles: &[super::modal_id::FittedPole],
    df: f64,
) -> HitConsistency {
    let mut per_mode: Vec<Vec<(f64, f64, f64, f64)>> = vec![Vec::new(); poles.len()];
    for s in spectra {
        let h: Vec<Complex64> = s
            .force
            .iter()
            .zip(&s.response)
            .map(|(f, y)| if f.norm_sqr() > 0.0 { y / f } else { Complex64::new(0.0, 0.0) })
            .collect();
        let sigma: Vec<f64> = s
            .force
            .iter()
            .zip(noise_power)
            .map(|(f, n)| if f.norm_sqr() > 0.0 { (n / f.norm_sqr()).sqrt() } else { f64::INFINITY })
            .collect();
        let data = FrfData { frequency_hz: freq, h: &h, sigma: &sigma, order };
        for (i, p) in poles.iter().enumerate() {
            let c = (p.frequency_hz / df).round() as usize;
            let hb = ((8.0 * p.damping_ratio * p.frequency_hz).max(8.0 * df) / df).ceil() as usize;
            let band = (c.saturating_sub(hb).max(1), (c + hb + 1).min(freq.len()));
            if let Ok(fit) =
                fit_group(&data, band, &[PoleGuess { frequency_hz: p.frequency_hz, damping_ratio: p.damping_ratio }])
            {
                let q = fit.poles[0];
                per_mode[i].push((q.frequency_hz, q.frequency_std_hz, q.damping_ratio, q.damping_std));
            }
        }
    }
    let mut consistent = true;
    let modes = per_mode
        .iter()
        .map(|v| {
            if v.len() < 2 {
                return (0.0, 0.0, v.iter().map(|x| x.2).collect());
            }
            let spread = |get: &dyn Fn(&(f64, f64, f64, f64)) -> (f64, f64), floor_rel: f64| {
                let mut worst: f64 = 0.0;
                for a in 0..v.len() {
                    for b in a + 1..v.len() {
                        let (xa, sa) = get(&v[a]);
                        let (xb, sb) = get(&v[b]);
                        let s = (sa * sa + sb * sb + (floor_rel * 0.5 * (xa + xb)).powi(2)).sqrt();
                        worst = worst.max((xa - xb).abs() / s.max(1e-300));
                    }
                }
                worst
            };
            let fs_ = spread(&|x| (x.0, x.1), 2e-4);
            let zs = spread(&|x| (x.2, x.3), 0.05);
            if fs_ > 5.0 || zs > 5.0 {
                consistent = false;
            }
            (fs_, zs, v.iter().map(|x| x.2).collect())
        })
        .collect();
    HitConsistency { hits: spectra.len(), modes, consistent }
}
