//! Modal identification of a hammer-test FRF: which spectral lines are modes (a significance test against the
//! record's measured noise floor), and each mode's natural frequency, damping ratio and complex modal constant with
//! standard uncertainties (a rational-fraction fit of H1).
//!
//! The model and its fit (variable projection, uncertainties) are in [`super::rational_fit`]; this file is the
//! detection.
//!
//! **Detection (greedy, with a stated false-alarm rate).** Start from the residual terms alone. Repeatedly: the
//! residual response spectrum of every hit, `Y_j − F_j·H_model`, is compared with the noise floor, `z_k = Σ_j |Y_jk −
//! F_jk H_k|² / (S_y(f_k) Σw²)`, which is Gamma(n_hits, 1) in every bin when the model explains everything but noise
//! ([`super::noise`]). The largest local maximum of `z` is a candidate when it exceeds the family-wise threshold
//! `T(α, bins, n_hits)`; it becomes a mode when the joint fit of it with its neighbours converges to a decaying pole
//! (0 < ζ < 0.45, not at a bound) separated from the others by at least half their mean half-power bandwidth, that
//! improves the fit by at least `T` (Δχ²/2 ≥ T), and whose own peak stands √T noise deviations above the floor.
//! The loop stops when no bin is significant. A strong mode's skirt therefore never spawns false peaks (it is part of
//! the model), and noise peaks stay out at the rate α per record.

use rustfft::num_complex::Complex64;

use super::error::SignalError;
use super::noise::significance_threshold;
pub use super::rational_fit::{FittedPole, FrfData, GroupFit, PoleGuess, fit_group, poles_receptance};
use super::rational_fit::{SMOOTH_POWERS, TWO_PI, ZETA_MIN, basis, linear_solve, s_pow, smooth_terms};

/// The most damping a line may have and still count as a resonance (a wider hump is a smooth background).
const ZETA_ACCEPT: f64 = 0.15;

/// One hit's windowed spectra (same length and bins as every other hit of the record).
#[derive(Debug, Clone)]
pub struct HitSpectrum {
    pub force: Vec<Complex64>,
    pub response: Vec<Complex64>,
}

/// Options of [`identify`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdentifyOptions {
    /// Family-wise false-alarm probability per record (default 1e-3).
    pub false_alarm: f64,
    /// Most modes kept (the most significant first).
    pub max_modes: usize,
    /// Search band [Hz].
    pub band_hz: (f64, f64),
}

/// A candidate line that was not accepted, with the reason.
#[derive(Debug, Clone, PartialEq)]
pub struct RejectedLine {
    pub frequency_hz: f64,
    /// Its detection statistic z (noise-normalised residual power).
    pub statistic: f64,
    pub reason: String,
}

/// An identified mode with its detection statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct IdentifiedMode {
    pub pole: FittedPole,
    /// Frequency of the residual line it was found at [Hz].
    pub detected_at_hz: f64,
    /// Detection statistic z at that line (threshold in [`Identification::threshold`]).
    pub statistic: f64,
    /// Peak of the mode's own receptance over the H1 noise at its frequency (amplitude SNR).
    pub peak_snr: f64,
}

/// Result of [`identify`].
#[derive(Debug, Clone, PartialEq)]
pub struct Identification {
    /// The averaged H1 (measured quantity per N) and its per-bin standard deviation.
    pub h1: Vec<Complex64>,
    pub sigma: Vec<f64>,
    /// Ascending in frequency.
    pub modes: Vec<IdentifiedMode>,
    pub rejected: Vec<RejectedLine>,
    /// Detection threshold on z, and the number of bins it covers.
    pub threshold: f64,
    pub bins_searched: usize,
    /// Largest z left in the residual at the end (below the threshold unless the mode cap stopped the search).
    pub final_max_statistic: f64,
}

/// Local half-band of a pole in bins.
fn half_band_bins(frequency_hz: f64, zeta: f64, df: f64) -> usize {
    let hw = (8.0 * zeta * frequency_hz).max(8.0 * df).min(0.2 * frequency_hz);
    (hw / df).ceil() as usize
}

/// Merges poles into groups whose local bands overlap; returns (band, pole indices).
fn groups(poles: &[PoleGuess], df: f64, limits: (usize, usize)) -> Vec<((usize, usize), Vec<usize>)> {
    let mut order: Vec<usize> = (0..poles.len()).collect();
    order.sort_by(|&a, &b| poles[a].frequency_hz.total_cmp(&poles[b].frequency_hz));
    let mut out: Vec<((usize, usize), Vec<usize>)> = Vec::new();
    for i in order {
        let c = (poles[i].frequency_hz / df).round() as usize;
        let h = half_band_bins(poles[i].frequency_hz, poles[i].damping_ratio, df);
        let lo = c.saturating_sub(h).max(limits.0);
        let hi = (c + h + 1).min(limits.1);
        match out.last_mut() {
            Some((band, idx)) if lo <= band.1 => {
                band.1 = band.1.max(hi);
                idx.push(i);
            }
            _ => out.push(((lo, hi), vec![i])),
        }
    }
    out
}

/// Global model over the search band: the poles' modal terms plus residual terms fitted over the whole band.
fn global_model(data: &FrfData, limits: (usize, usize), poles: &[FittedPole]) -> Vec<Complex64> {
    let n = data.h.len();
    let mut base = vec![Complex64::new(0.0, 0.0); n];
    for (k, b) in base.iter_mut().enumerate().take(limits.1).skip(limits.0) {
        let s = Complex64::new(0.0, TWO_PI * data.frequency_hz[k]);
        *b = s_pow(s, data.order) * poles_receptance(poles, data.frequency_hz[k]);
    }
    // residual terms by weighted linear least squares on what the poles leave
    let resid: Vec<Complex64> = data.h.iter().zip(&base).map(|(h, b)| h - b).collect();
    let rdata = FrfData { frequency_hz: data.frequency_hz, h: &resid, sigma: data.sigma, order: data.order };
    if let Some((coef, _)) = linear_solve(&rdata, limits, &[], SMOOTH_POWERS.len()) {
        for (k, b) in base.iter_mut().enumerate().take(limits.1).skip(limits.0) {
            let s = Complex64::new(0.0, TWO_PI * data.frequency_hz[k]);
            let mut bs = Vec::new();
            basis(s, data.order, &[], SMOOTH_POWERS.len(), &mut bs);
            *b += bs.iter().zip(&coef).map(|(v, c)| v * c).sum::<Complex64>();
        }
    }
    base
}

/// Identifies the modes of a record from its hits' spectra. `noise_power[k]` is the response noise power expected in
/// bin k of one hit's (windowed) response spectrum, `S_y(f_k)·Σw²`.
pub fn identify(
    frequency_hz: &[f64],
    hits: &[HitSpectrum],
    noise_power: &[f64],
    order: i32,
    options: &IdentifyOptions,
) -> Result<Identification, SignalError> {
    let nbins = frequency_hz.len();
    if hits.is_empty() || nbins < 16 || noise_power.len() != nbins {
        return Err(SignalError::Numerical { what: "modal identification", reason: "no hit spectra".into() });
    }
    let df = frequency_hz[1] - frequency_hz[0];
    let mut h1 = vec![Complex64::new(0.0, 0.0); nbins];
    let mut sigma = vec![f64::INFINITY; nbins];
    for k in 1..nbins {
        let gff: f64 = hits.iter().map(|h| h.force[k].norm_sqr()).sum();
        let gfy: Complex64 = hits.iter().map(|h| h.force[k].conj() * h.response[k]).sum();
        if gff > 0.0 && noise_power[k] > 0.0 {
            h1[k] = gfy / gff;
            sigma[k] = (noise_power[k] / gff).sqrt();
        }
    }
    let lo = frequency_hz.partition_point(|f| *f < options.band_hz.0).max(1);
    let hi = frequency_hz.partition_point(|f| *f <= options.band_hz.1).min(nbins);
    if hi < lo + 16 {
        return Err(SignalError::InvalidFrequencyRange {
            low_hz: options.band_hz.0,
            high_hz: options.band_hz.1,
            reason: "fewer than 16 frequency bins to search",
        });
    }
    let limits = (lo, hi);
    let threshold = significance_threshold(options.false_alarm, hi - lo, hits.len());
    let data = FrfData { frequency_hz, h: &h1, sigma: &sigma, order };
    let mut poles: Vec<FittedPole> = Vec::new();
    let mut stats: Vec<(f64, f64)> = Vec::new();
    let mut rejected = Vec::new();
    let mut claimed = vec![false; nbins];
    let statistic = |model: &[Complex64], k: usize| -> f64 {
        hits.iter().map(|h| (h.response[k] - h.force[k] * model[k]).norm_sqr()).sum::<f64>() / noise_power[k]
    };
    let mut final_max = 0.0;
    for _attempt in 0..(4 * options.max_modes + 12) {
        let model = global_model(&data, limits, &poles);
        let z: Vec<f64> = (0..nbins).map(|k| if k >= lo && k < hi { statistic(&model, k) } else { 0.0 }).collect();
        let best = (lo.max(1)..hi.min(nbins - 1))
            .filter(|&k| !claimed[k] && z[k] >= z[k - 1] && z[k] >= z[k + 1])
            .max_by(|&a, &b| z[a].total_cmp(&z[b]));
        let Some(kb) = best else { break };
        final_max = z[kb];
        if z[kb] < threshold || poles.len() >= options.max_modes {
            break;
        }
        // seed: parabolic peak of ln z, damping from the −3 dB width of the residual FRF
        let (a, b, c) = (z[kb - 1].max(1e-300).ln(), z[kb].ln(), z[kb + 1].max(1e-300).ln());
        let den = a - 2.0 * b + c;
        let off = if den < 0.0 { (0.5 * (a - c) / den).clamp(-0.5, 0.5) } else { 0.0 };
        let f0 = frequency_hz[kb] + off * df;
        let half = 0.5 * z[kb];
        let mut l = kb;
        while l > lo && z[l] > half {
            l -= 1;
        }
        let mut r = kb;
        while r + 1 < hi && z[r] > half {
            r += 1;
        }
        let zeta0 = (((r - l) as f64 * df) / (2.0 * f0)).clamp(0.5 * df / f0, 0.3);
        let cand = PoleGuess { frequency_hz: f0, damping_ratio: zeta0 };
        match try_add(&data, limits, &poles, cand, threshold, df) {
            Ok(new_poles) => {
                poles = new_poles;
                stats.push((f0, z[kb]));
            }
            Err(reason) => {
                let w = half_band_bins(f0, zeta0.min(0.02), df).div_ceil(2).max(3);
                for cl in claimed.iter_mut().take((kb + w + 1).min(nbins)).skip(kb.saturating_sub(w)) {
                    *cl = true;
                }
                rejected.push(RejectedLine { frequency_hz: f0, statistic: z[kb], reason });
            }
        }
    }
    // final estimates: each group refitted in its own band
    let guesses: Vec<PoleGuess> =
        poles.iter().map(|p| PoleGuess { frequency_hz: p.frequency_hz, damping_ratio: p.damping_ratio }).collect();
    let mut final_poles = poles.clone();
    for (band, idx) in groups(&guesses, df, limits) {
        let g: Vec<PoleGuess> = idx.iter().map(|&i| guesses[i]).collect();
        // keep the refit only if every pole stays a resonance near where the greedy search put it
        if let Ok(fit) = fit_group(&data, band, &g)
            && fit.poles.iter().zip(&idx).all(|(p, &i)| {
                p.damping_ratio <= ZETA_ACCEPT
                    && (p.frequency_hz - guesses[i].frequency_hz).abs()
                        <= (0.5 * guesses[i].damping_ratio * guesses[i].frequency_hz).max(2.0 * df)
            })
        {
            for (j, &i) in idx.iter().enumerate() {
                final_poles[i] = fit.poles[j];
            }
        }
    }
    let mut modes: Vec<IdentifiedMode> = final_poles
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let k = ((p.frequency_hz / df).round() as usize).clamp(1, nbins - 1);
            let s = Complex64::new(0.0, TWO_PI * p.frequency_hz);
            let own = (s_pow(s, order) * p.receptance(p.frequency_hz)).norm();
            IdentifiedMode {
                pole: *p,
                detected_at_hz: stats.get(i).map_or(p.frequency_hz, |s| s.0),
                statistic: stats.get(i).map_or(f64::NAN, |s| s.1),
                peak_snr: own / sigma[k],
            }
        })
        .collect();
    modes.sort_by(|a, b| a.pole.frequency_hz.total_cmp(&b.pole.frequency_hz));
    Ok(Identification { h1, sigma, modes, rejected, threshold, bins_searched: hi - lo, final_max_statistic: final_max })
}

/// Tries to add the candidate pole: joint fit with the poles whose bands overlap it, then the acceptance checks.
fn try_add(
    data: &FrfData,
    limits: (usize, usize),
    poles: &[FittedPole],
    cand: PoleGuess,
    threshold: f64,
    df: f64,
) -> Result<Vec<FittedPole>, String> {
    let mut guesses: Vec<PoleGuess> =
        poles.iter().map(|p| PoleGuess { frequency_hz: p.frequency_hz, damping_ratio: p.damping_ratio }).collect();
    guesses.push(cand);
    let ci = guesses.len() - 1;
    let grp = groups(&guesses, df, limits);
    let (band, idx) = grp.into_iter().find(|(_, idx)| idx.contains(&ci)).ok_or("no band")?;
    let others: Vec<usize> = idx.iter().copied().filter(|&i| i != ci).collect();
    // the fit without the candidate in the same band (reference χ²)
    let chi2_without = if others.is_empty() {
        let l: Vec<Complex64> = Vec::new();
        linear_solve(data, band, &l, smooth_terms(band.1 - band.0)).map(|(_, c)| c).ok_or("band not solvable")?
    } else {
        let g: Vec<PoleGuess> = others.iter().map(|&i| guesses[i]).collect();
        fit_group(data, band, &g).map_err(|e| e.to_string())?.chi2
    };
    let mut best: Option<GroupFit> = None;
    for zf in [1.0, 3.0, 1.0 / 3.0] {
        let mut g: Vec<PoleGuess> = idx.iter().map(|&i| guesses[i]).collect();
        let pos = idx.iter().position(|&i| i == ci).unwrap_or(0);
        g[pos].damping_ratio = (cand.damping_ratio * zf).clamp(2.0 * ZETA_MIN, 0.3);
        if let Ok(fit) = fit_group(data, band, &g)
            && best.as_ref().is_none_or(|b| fit.chi2 < b.chi2)
        {
            best = Some(fit);
        }
    }
    let fit = best.ok_or("the joint fit failed")?;
    let pos = idx.iter().position(|&i| i == ci).unwrap_or(0);
    let newp = fit.poles[pos];
    if newp.damping_ratio <= 1.001 * ZETA_MIN * 2.0 {
        return Err(format!("damping ratio {:.2e} at its bound: not a decaying mode", newp.damping_ratio));
    }
    if newp.damping_ratio > ZETA_ACCEPT {
        return Err(format!(
            "damping ratio {:.3} above {ZETA_ACCEPT}: a smooth background, not a resonance",
            newp.damping_ratio
        ));
    }
    let f_band = (data.frequency_hz[band.0], data.frequency_hz[band.1 - 1]);
    if newp.frequency_hz < f_band.0 || newp.frequency_hz > f_band.1 {
        return Err(format!("the fitted pole ran out of its band (to {:.2} Hz)", newp.frequency_hz));
    }
    let half_width = newp.damping_ratio * newp.frequency_hz;
    let search = (data.frequency_hz[limits.0], data.frequency_hz[limits.1 - 1]);
    if newp.frequency_hz + half_width > search.1 || newp.frequency_hz - half_width < search.0 {
        return Err(format!(
            "its resonance ({:.1} ± {:.1} Hz) is not inside the searched band {:.1}–{:.1} Hz",
            newp.frequency_hz, half_width, search.0, search.1
        ));
    }
    for (j, p) in fit.poles.iter().enumerate() {
        if j == pos {
            continue;
        }
        let sep = (p.frequency_hz - newp.frequency_hz).abs();
        let need = (2.0 * df).max(0.5 * (p.damping_ratio * p.frequency_hz + newp.damping_ratio * newp.frequency_hz));
        if sep < need {
            return Err(format!(
                "within {:.2} Hz of the mode at {:.2} Hz (needs {:.2} Hz): not resolved from it",
                sep, p.frequency_hz, need
            ));
        }
    }
    let gain = 0.5 * (chi2_without - fit.chi2);
    if gain < threshold {
        return Err(format!("improves the fit by {gain:.1} < {threshold:.1}"));
    }
    let k = ((newp.frequency_hz / df).round() as usize).clamp(1, data.h.len() - 1);
    let s = Complex64::new(0.0, TWO_PI * newp.frequency_hz);
    let own = (s_pow(s, data.order) * newp.receptance(newp.frequency_hz)).norm();
    if own < threshold.sqrt() * data.sigma[k] {
        return Err(format!("its peak is only {:.1} noise deviations high", own / data.sigma[k]));
    }
    let mut out: Vec<FittedPole> = poles.to_vec();
    for (j, &i) in idx.iter().enumerate() {
        if i == ci {
            out.push(fit.poles[j]);
        } else {
            out[i] = fit.poles[j];
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::signal::spectrum::real_fft;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
        let u1: f64 = rng.random::<f64>().max(1e-300);
        let u2: f64 = rng.random::<f64>();
        (-2.0 * u1.ln()).sqrt() * (TWO_PI * u2).cos()
    }

    /// Acceleration of modes (f, ζ, r) after a unit impulse at t = 10/fs, through an ideal anti-alias filter on both
    /// channels: simulated 8× oversampled (impulse in one fine sample, exact modal response including its r·δ term),
    /// brick-walled at the target Nyquist frequency in the frequency domain, then decimated.
    fn record(modes: &[(f64, f64, f64)], fs: f64, n: usize, noise: f64, seed: u64) -> (Vec<f64>, Vec<f64>) {
        use crate::physics::signal::spectrum::real_ifft;
        let over = 8;
        let m = n * over;
        let fo = fs * over as f64;
        let i0 = 10 * over;
        let mut f = vec![0.0; m];
        let mut y = vec![0.0; m];
        f[i0] = fo;
        y[i0] += modes.iter().map(|m| m.2).sum::<f64>() * fo;
        for (i, yi) in y.iter_mut().enumerate().skip(i0) {
            let t = (i - i0) as f64 / fo;
            for &(fr, z, r) in modes {
                let wn = TWO_PI * fr;
                let wd = wn * (1.0 - z * z).sqrt();
                let sg = z * wn;
                let e = (-sg * t).exp();
                let (s, c) = (wd * t).sin_cos();
                *yi += r * e * ((sg * sg - wd * wd) * s - 2.0 * sg * wd * c) / wd;
            }
        }
        let brick = |x: &[f64]| -> Vec<f64> {
            let mut sp = real_fft(x, m);
            let keep = n / 2;
            for v in sp.iter_mut().skip(keep) {
                *v = Complex64::new(0.0, 0.0);
            }
            real_ifft(&sp, m).iter().step_by(over).copied().collect()
        };
        let f = brick(&f);
        let mut y = brick(&y);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for v in y.iter_mut() {
            *v += noise * gaussian(&mut rng);
        }
        (f, y)
    }

    #[test]
    fn a_fast_decay_near_nyquist_is_found_and_fitted() {
        // L/D 3 of the thesis bar: 3247.6 Hz, ζ = 0.025 at 12.8 kHz (4 samples per cycle, decays in ~25 samples)
        let fs = 12_800.0;
        let n = 12_800;
        let modes = [(3247.6, 0.025, 25.0)];
        let (f, y) = record(&modes, fs, n, 0.02, 3);
        let fy = real_fft(&f, n);
        let yy = real_fft(&y, n);
        let freq: Vec<f64> = (0..fy.len()).map(|k| k as f64 * fs / n as f64).collect();
        let noise_power = vec![0.02 * 0.02 * n as f64; fy.len()];
        let id = identify(
            &freq,
            &[HitSpectrum { force: fy, response: yy }],
            &noise_power,
            2,
            &IdentifyOptions { false_alarm: 1e-3, max_modes: 8, band_hz: (20.0, 0.45 * fs) },
        )
        .unwrap();
        assert_eq!(id.modes.len(), 1, "{:?}", id.modes);
        let p = id.modes[0].pole;
        assert!((p.frequency_hz / 3247.6 - 1.0).abs() < 1e-3, "{p:?}");
        assert!((p.damping_ratio / 0.025 - 1.0).abs() < 0.03, "{p:?}");
        assert!((p.modal_constant.re / 25.0 - 1.0).abs() < 0.02, "{p:?}");
        assert!(p.modal_constant.im.abs() < 0.05 * 25.0, "{p:?}");
    }

    #[test]
    fn pure_noise_yields_no_mode() {
        let fs = 10_000.0;
        let n = 8192;
        let mut spurious = 0;
        for seed in 0..20 {
            let (f, y) = record(&[], fs, n, 0.1, 100 + seed);
            let fy = real_fft(&f, n);
            let yy = real_fft(&y, n);
            let freq: Vec<f64> = (0..fy.len()).map(|k| k as f64 * fs / n as f64).collect();
            let noise_power = vec![0.01 * n as f64; fy.len()];
            let id = identify(
                &freq,
                &[HitSpectrum { force: fy, response: yy }],
                &noise_power,
                2,
                &IdentifyOptions { false_alarm: 1e-3, max_modes: 8, band_hz: (20.0, 0.45 * fs) },
            )
            .unwrap();
            spurious += id.modes.len();
        }
        assert_eq!(spurious, 0);
    }

    #[test]
    fn two_modes_of_very_different_damping() {
        let fs = 25_600.0;
        let n = 25_600;
        let modes = [(763.7, 0.0045, 24.0), (4755.4, 0.0045, 24.0), (2100.0, 0.03, 2.0)];
        let (f, y) = record(&modes, fs, n, 0.05, 5);
        let fy = real_fft(&f, n);
        let yy = real_fft(&y, n);
        let freq: Vec<f64> = (0..fy.len()).map(|k| k as f64 * fs / n as f64).collect();
        let noise_power = vec![0.05 * 0.05 * n as f64; fy.len()];
        let id = identify(
            &freq,
            &[HitSpectrum { force: fy, response: yy }],
            &noise_power,
            2,
            &IdentifyOptions { false_alarm: 1e-3, max_modes: 8, band_hz: (20.0, 0.45 * fs) },
        )
        .unwrap();
        assert_eq!(id.modes.len(), 3, "{:?}", id.modes);
        for (m, (ft, zt, _)) in id.modes.iter().zip([modes[0], modes[2], modes[1]]) {
            let p = m.pole;
            // within four standard uncertainties (or 2e-5 / 1e-3 relative), and the uncertainties themselves small
            assert!((p.frequency_hz - ft).abs() < (4.0 * p.frequency_std_hz).max(2e-5 * ft), "{p:?} vs {ft}");
            assert!((p.damping_ratio - zt).abs() < (4.0 * p.damping_std).max(1e-3 * zt), "{p:?} vs {zt}");
            assert!(p.frequency_std_hz < 1e-3 * ft && p.damping_std < 0.05 * zt, "{p:?}");
        }
    }
}
