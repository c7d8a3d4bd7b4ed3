//! The rational-fraction fit of a hammer-test FRF by variable projection: poles, residues and the smooth
//! background of one band, with standard uncertainties. Separate from [`super::modal_id`], which decides *which*
//! lines are modes (the detection loop) and calls this fit for every candidate and every final group.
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

use nalgebra::{DMatrix, DVector};
use rustfft::num_complex::Complex64;

use super::error::SignalError;

pub(super) const TWO_PI: f64 = 2.0 * std::f64::consts::PI;
pub(super) const ZETA_MIN: f64 = 1e-5;
const ZETA_MAX: f64 = 0.45;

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

pub(super) fn s_pow(s: Complex64, order: i32) -> Complex64 {
    s.powi(order)
}

/// Smooth background terms of the receptance, in the order they are added: U (constant: modes above), L/s² (modes
/// below), then, for the whole-band background, s⁻¹, s, s² (what out-of-band modes, aliasing and channel delays
/// leave over a wide band).
pub(super) const SMOOTH_POWERS: [i32; 5] = [0, -2, -1, 1, 2];

/// Number of smooth background terms for a band of `bins` bins.
pub(super) fn smooth_terms(bins: usize) -> usize {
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
pub(super) fn basis(s: Complex64, order: i32, lambdas: &[Complex64], smooth: usize, out: &mut Vec<Complex64>) {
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
pub(super) fn linear_solve(
    data: &FrfData,
    band: (usize, usize),
    lambdas: &[Complex64],
    smooth: usize,
) -> Option<(Vec<f64>, f64)> {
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
