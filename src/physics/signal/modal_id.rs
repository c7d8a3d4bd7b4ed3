//! Modal identification of a hammer-test FRF: which spectral lines are modes (a significance test against the
//! record's measured noise floor), and each mode's natural frequency, damping ratio and complex modal constant with
//! standard uncertainties (a rational-fraction fit of H1).
//!
//! **Model.** In a band, the receptance is a sum of complex-conjugate pole pairs plus two residual terms for the modes
//! outside the band: `H(s) = Σ_k [R_k/(s − λ_k) + R̄_k/(s − λ̄_k)] + U + L/s²`, `s = iω`, `λ = −ζω_n + iω_n√(1−ζ²)`;
//! the measured quantity is `s^order · H` (order 2 for an accelerometer). `R_k` is complex, so a mode may show any
//! phase (a chain that is not the same on both channels, a slightly complex mode); the modal constant of a real
//! normal mode is `r = 2iω_d R` (= φ(sensor)·φ(hit) for a mass-normalised mode, 1/kg) and is real.
//!
//! **Fit.** Variable projection: for given poles the model is linear in the `R_k`, `U`, `L`, solved by weighted least
//! squares; Levenberg–Marquardt moves (ln ω_n, ln ζ) of every pole of a group. Every bin is weighted by the standard
//! deviation of H1 there, `σ_k² = S_y(f_k) Σw² / Σ_hits |F_k|²` (the response noise floor over the force spectrum):
//! force-spectrum notches and bands where the response drowns in noise weigh nothing, so the fit uses exactly the
//! information the record holds. Uncertainties: the Jacobian of all parameters at the optimum, scaled by
//! max(1, χ²/dof) so that model error widens them.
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

use nalgebra::{DMatrix, DVector};
use rustfft::num_complex::Complex64;

use super::error::SignalError;
use super::noise::significance_threshold;

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;
const ZETA_MIN: f64 = 1e-5;
const ZETA_MAX: f64 = 0.45;
/// The most damping a line may have and still count as a resonance (a wider hump is a smooth background).
const ZETA_ACCEPT: f64 = 0.15;

/// A measured FRF with its noise: the data every fit of this module is weighted by.
#[derive(Debug, Clone, Copy)]
pub struct FrfData<'a> {
    /// Bin frequencies [Hz], uniform from 0.
    pub frequency_hz: &'a [f64],
    /// H1 in the measured quantity per newton.
    pub h: &'a [Complex64],
    /// Standard deviation of H1 per bin (E|H1 − H|² = σ²).
    pub sigma: &'a [f64],
    /// Power of iω from displacement to the measured quantity (2 = acceleration).
    pub order: i32,
}

/// A start value for a pole.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoleGuess {
    pub frequency_hz: f64,
    pub damping_ratio: f64,
}

/// One fitted pole pair (a mode).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FittedPole {
    /// Undamped natural frequency [Hz].
    pub frequency_hz: f64,
    pub frequency_std_hz: f64,
    pub damping_ratio: f64,
    pub damping_std: f64,
    /// Residue `R` of 1/(s − λ) in receptance [m/(N·s)].
    pub residue: Complex64,
    /// Modal constant `r = 2iω_d R` in receptance units [m·s⁻²/N = 1/kg]; real for a real normal mode.
    pub modal_constant: Complex64,
    /// Standard uncertainty of |r| relative to |r|.
    pub modal_constant_rel_std: f64,
}

impl FittedPole {
    /// The pole λ = −ζω_n + iω_d [rad/s].
    pub fn lambda(&self) -> Complex64 {
        pole(self.frequency_hz, self.damping_ratio)
    }

    /// Receptance of this mode alone at `frequency_hz` [m/N].
    pub fn receptance(&self, frequency_hz: f64) -> Complex64 {
        let s = Complex64::new(0.0, TWO_PI * frequency_hz);
        let l = self.lambda();
        self.residue / (s - l) + self.residue.conj() / (s - l.conj())
    }
}

/// Result of fitting one group of poles in one band.
#[derive(Debug, Clone, PartialEq)]
pub struct GroupFit {
    pub poles: Vec<FittedPole>,
    /// Residual terms: `U` (constant) and `L` (times 1/s²) of the receptance.
    pub upper: Complex64,
    pub lower: Complex64,
    /// Bin range `[lo, hi)` fitted.
    pub band: (usize, usize),
    /// Σ over bins of 2|H1 − model|²/σ² (χ² with two degrees of freedom per bin).
    pub chi2: f64,
    pub dof: usize,
    pub converged: bool,
}

fn pole(frequency_hz: f64, zeta: f64) -> Complex64 {
    let wn = TWO_PI * frequency_hz;
    Complex64::new(-zeta * wn, wn * (1.0 - zeta * zeta).max(0.0).sqrt())
}

fn s_pow(s: Complex64, order: i32) -> Complex64 {
    s.powi(order)
}

/// Smooth background terms of the receptance, in the order they are added: U (constant: modes above), L/s² (modes
/// below), then, for the whole-band background, s⁻¹, s, s² (what out-of-band modes, aliasing and channel delays
/// leave over a wide band).
const SMOOTH_POWERS: [i32; 5] = [0, -2, -1, 1, 2];

/// Number of smooth background terms for a band of `bins` bins.
fn smooth_terms(bins: usize) -> usize {
    if bins >= 400 {
        4
    } else if bins >= 24 {
        2
    } else {
        1
    }
}

/// Basis functions of the linear parameters at one bin (measured quantity): for each pole two (Re R, Im R), then two
/// per smooth term (complex coefficient).
fn basis(s: Complex64, order: i32, lambdas: &[Complex64], smooth: usize, out: &mut Vec<Complex64>) {
    out.clear();
    let so = s_pow(s, order);
    let i = Complex64::new(0.0, 1.0);
    for &l in lambdas {
        let p = 1.0 / (s - l);
        let q = 1.0 / (s - l.conj());
        out.push(so * (p + q));
        out.push(so * i * (p - q));
    }
    for &k in &SMOOTH_POWERS[..smooth] {
        let sk = s_pow(s, order + k);
        out.push(sk);
        out.push(sk * i);
    }
}

/// Weighted linear least squares of the basis on the band; returns (coefficients, χ²).
fn linear_solve(data: &FrfData, band: (usize, usize), lambdas: &[Complex64], smooth: usize) -> Option<(Vec<f64>, f64)> {
    let p = 2 * lambdas.len() + 2 * smooth;
    let mut ata = DMatrix::<f64>::zeros(p, p);
    let mut aty = DVector::<f64>::zeros(p);
    let mut b = Vec::with_capacity(p);
    let mut rows: Vec<(Vec<Complex64>, Complex64, f64)> = Vec::with_capacity(band.1 - band.0);
    for k in band.0..band.1 {
        let sg = data.sigma[k];
        if !(sg.is_finite() && sg > 0.0) {
            continue;
        }
        let w = std::f64::consts::SQRT_2 / sg;
        let s = Complex64::new(0.0, TWO_PI * data.frequency_hz[k]);
        basis(s, data.order, lambdas, smooth, &mut b);
        rows.push((b.iter().map(|v| v * w).collect(), data.h[k] * w, w));
    }
    if rows.len() * 2 <= p {
        return None;
    }
    // column equilibration keeps the normal equations well conditioned across the bases' very different scales
    let mut scale = vec![0.0f64; p];
    for (r, _, _) in &rows {
        for (j, v) in r.iter().enumerate() {
            scale[j] += v.norm_sqr();
        }
    }
    let scale: Vec<f64> = scale.iter().map(|s| if *s > 0.0 { 1.0 / s.sqrt() } else { 1.0 }).collect();
    for (r, y, _) in &rows {
        for a in 0..p {
            let ra = r[a] * scale[a];
            aty[a] += ra.re * y.re + ra.im * y.im;
            for c in a..p {
                let rc = r[c] * scale[c];
                ata[(a, c)] += ra.re * rc.re + ra.im * rc.im;
            }
        }
    }
    for a in 0..p {
        for c in 0..a {
            ata[(a, c)] = ata[(c, a)];
        }
        ata[(a, a)] *= 1.0 + 1e-12;
    }
    let x = ata.cholesky()?.solve(&aty);
    let coef: Vec<f64> = (0..p).map(|j| x[j] * scale[j]).collect();
    let mut chi2 = 0.0;
    for (r, y, _) in &rows {
        let m: Complex64 = r.iter().zip(&coef).map(|(v, c)| v * c).sum();
        chi2 += (y - m).norm_sqr();
    }
    chi2.is_finite().then_some((coef, chi2))
}

fn lambdas_of(theta: &[f64]) -> Vec<Complex64> {
    theta.chunks(2).map(|c| pole(c[0].exp() / TWO_PI, c[1].exp())).collect()
}

fn theta_ok(theta: &[f64], band_hz: (f64, f64)) -> bool {
    theta.chunks(2).all(|c| {
        let f = c[0].exp() / TWO_PI;
        let z = c[1].exp();
        f.is_finite() && f > 0.5 * band_hz.0 && f < 2.0 * band_hz.1 && (ZETA_MIN..=ZETA_MAX).contains(&z)
    })
}

/// Fits the poles `guesses` jointly in bins `band` (Levenberg–Marquardt on ln ω_n, ln ζ; linear parameters
/// projected out).
pub fn fit_group(data: &FrfData, band: (usize, usize), guesses: &[PoleGuess]) -> Result<GroupFit, SignalError> {
    let nb = band.1.saturating_sub(band.0);
    if guesses.is_empty() || nb < 6 {
        return Err(SignalError::Numerical {
            what: "modal fit",
            reason: format!("{} poles in a band of {nb} bins", guesses.len()),
        });
    }
    let smooth = smooth_terms(nb);
    let band_hz = (data.frequency_hz[band.0], data.frequency_hz[band.1 - 1]);
    let mut theta: Vec<f64> = guesses
        .iter()
        .flat_map(|g| [(TWO_PI * g.frequency_hz).ln(), g.damping_ratio.clamp(2.0 * ZETA_MIN, 0.5 * ZETA_MAX).ln()])
        .collect();
    let chi2_at = |t: &[f64]| -> Option<f64> {
        if !theta_ok(t, band_hz) {
            return None;
        }
        linear_solve(data, band, &lambdas_of(t), smooth).map(|(_, c)| c)
    };
    let mut chi2 = chi2_at(&theta).ok_or_else(|| SignalError::Numerical {
        what: "modal fit",
        reason: "the start poles give no solvable least-squares problem".into(),
    })?;
    let np = theta.len();
    let mut mu = 1e-3;
    let mut converged = false;
    // Residual vector for the Jacobian: the weighted complex residuals, stacked real/imag.
    let residual_vec = |t: &[f64]| -> Option<Vec<f64>> {
        let l = lambdas_of(t);
        let (coef, _) = linear_solve(data, band, &l, smooth)?;
        let mut b = Vec::new();
        let mut out = Vec::with_capacity(2 * nb);
        for k in band.0..band.1 {
            let sg = data.sigma[k];
            if !(sg.is_finite() && sg > 0.0) {
                continue;
            }
            let w = std::f64::consts::SQRT_2 / sg;
            let s = Complex64::new(0.0, TWO_PI * data.frequency_hz[k]);
            basis(s, data.order, &l, smooth, &mut b);
            let m: Complex64 = b.iter().zip(&coef).map(|(v, c)| v * c).sum();
            let e = (data.h[k] - m) * w;
            out.push(e.re);
            out.push(e.im);
        }
        Some(out)
    };
    for _iter in 0..80 {
        let r0 = residual_vec(&theta).ok_or_else(|| SignalError::Numerical {
            what: "modal fit",
            reason: "least-squares problem became singular".into(),
        })?;
        let m = r0.len();
        let mut jac = DMatrix::<f64>::zeros(m, np);
        for j in 0..np {
            let h = if j % 2 == 0 { 1e-7 } else { 1e-5 };
            let mut t = theta.clone();
            t[j] += h;
            let Some(r1) = residual_vec(&t) else { continue };
            if r1.len() != m {
                continue;
            }
            for i in 0..m {
                jac[(i, j)] = (r1[i] - r0[i]) / h;
            }
        }
        let jtj = jac.transpose() * &jac;
        let jtr = jac.transpose() * DVector::from_vec(r0.clone());
        let mut improved = false;
        for _ in 0..12 {
            let mut a = jtj.clone();
            for d in 0..np {
                a[(d, d)] += mu * jtj[(d, d)].max(1e-12);
            }
            let Some(ch) = a.cholesky() else {
                mu *= 10.0;
                continue;
            };
            let delta = ch.solve(&jtr);
            // keep a step inside a trust region: at most 5 % in ω_n and a factor e in ζ per iteration
            let mut t = theta.clone();
            for d in 0..np {
                let lim = if d % 2 == 0 { 0.05 } else { 1.0 };
                t[d] -= delta[d].clamp(-lim, lim);
            }
            match chi2_at(&t) {
                Some(c) if c < chi2 => {
                    let rel = (chi2 - c) / chi2.max(1e-300);
                    theta = t;
                    chi2 = c;
                    mu = (mu / 3.0).max(1e-9);
                    improved = true;
                    if rel < 1e-10 {
                        converged = true;
                    }
                    break;
                }
                _ => mu *= 10.0,
            }
        }
        if !improved {
            converged = true;
            break;
        }
        if converged {
            break;
        }
    }
    finish(data, band, &theta, smooth, chi2, converged)
}

/// Uncertainties of every parameter from the full Jacobian at the optimum.
fn finish(
    data: &FrfData,
    band: (usize, usize),
    theta: &[f64],
    smooth: usize,
    chi2: f64,
    converged: bool,
) -> Result<GroupFit, SignalError> {
    let l = lambdas_of(theta);
    let (coef, _) = linear_solve(data, band, &l, smooth)
        .ok_or_else(|| SignalError::Numerical { what: "modal fit", reason: "singular at the optimum".into() })?;
    let np = theta.len();
    let nl = coef.len();
    // model at fixed linear coefficients, as a function of θ
    let model_at = |t: &[f64], k: usize, b: &mut Vec<Complex64>| -> Complex64 {
        let s = Complex64::new(0.0, TWO_PI * data.frequency_hz[k]);
        basis(s, data.order, &lambdas_of(t), smooth, b);
        b.iter().zip(&coef).map(|(v, c)| v * c).sum()
    };
    let mut rows = Vec::new();
    let mut b = Vec::new();
    for k in band.0..band.1 {
        let sg = data.sigma[k];
        if !(sg.is_finite() && sg > 0.0) {
            continue;
        }
        let w = std::f64::consts::SQRT_2 / sg;
        let m0 = model_at(theta, k, &mut b);
        let lin: Vec<Complex64> = b.clone();
        let mut row = vec![Complex64::new(0.0, 0.0); np + nl];
        for j in 0..np {
            let h = if j % 2 == 0 { 1e-7 } else { 1e-5 };
            let mut t = theta.to_vec();
            t[j] += h;
            row[j] = (model_at(&t, k, &mut b) - m0) / h * w;
        }
        for (j, v) in lin.iter().enumerate() {
            row[np + j] = v * w;
        }
        rows.push(row);
    }
    let m = 2 * rows.len();
    let p = np + nl;
    let dof = m.saturating_sub(p).max(1);
    let mut jtj = DMatrix::<f64>::zeros(p, p);
    let mut scale = vec![0.0f64; p];
    for r in &rows {
        for (j, v) in r.iter().enumerate() {
            scale[j] += v.norm_sqr();
        }
    }
    let scale: Vec<f64> = scale.iter().map(|s| if *s > 0.0 { 1.0 / s.sqrt() } else { 1.0 }).collect();
    for r in &rows {
        for a in 0..p {
            let ra = r[a] * scale[a];
            for c in a..p {
                let rc = r[c] * scale[c];
                jtj[(a, c)] += ra.re * rc.re + ra.im * rc.im;
            }
        }
    }
    for a in 0..p {
        for c in 0..a {
            jtj[(a, c)] = jtj[(c, a)];
        }
    }
    let s2 = (chi2 / dof as f64).max(1.0);
    let cov = jtj.clone().try_inverse().map(|c| c * s2);
    let var = |a: usize, c: usize| cov.as_ref().map_or(f64::NAN, |m| m[(a, c)] * scale[a] * scale[c]);
    let mut poles = Vec::with_capacity(l.len());
    for (k, lam) in l.iter().enumerate() {
        let wn = theta[2 * k].exp();
        let zeta = theta[2 * k + 1].exp();
        let wd = lam.im;
        let residue = Complex64::new(coef[2 * k], coef[2 * k + 1]);
        let r = Complex64::new(0.0, 2.0 * wd) * residue;
        // |r| variance through (Re R, Im R) (ω_d's share is negligible beside it)
        let (ia, ib) = (np + 2 * k, np + 2 * k + 1);
        let n = residue.norm().max(1e-300);
        let (ca, cb) = (residue.re / n, residue.im / n);
        let var_abs = ca * ca * var(ia, ia) + 2.0 * ca * cb * var(ia, ib) + cb * cb * var(ib, ib);
        poles.push(FittedPole {
            frequency_hz: wn / TWO_PI,
            frequency_std_hz: var(2 * k, 2 * k).max(0.0).sqrt() * wn / TWO_PI,
            damping_ratio: zeta,
            damping_std: var(2 * k + 1, 2 * k + 1).max(0.0).sqrt() * zeta,
            residue,
            modal_constant: r,
            modal_constant_rel_std: var_abs.max(0.0).sqrt() / n,
        });
    }
    let c0 = 2 * l.len();
    let upper = Complex64::new(coef[c0], coef[c0 + 1]);
    let lower = if smooth >= 2 { Complex64::new(coef[c0 + 2], coef[c0 + 3]) } else { Complex64::new(0.0, 0.0) };
    Ok(GroupFit { poles, upper, lower, band, chi2, dof, converged })
}

/// Receptance of a set of poles at `frequency_hz` (no residual terms).
pub fn poles_receptance(poles: &[FittedPole], frequency_hz: f64) -> Complex64 {
    poles.iter().map(|p| p.receptance(frequency_hz)).sum()
}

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
