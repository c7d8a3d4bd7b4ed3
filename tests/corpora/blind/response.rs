//! Response of the modal model to hammer pulses.
//!
//! Each mode obeys q̈ + 2ζωq̇ + ω²q = φ_hit F(t) [q in m·√kg, φ in 1/√kg]; the sensor sees a = φ_sensor q̈ [m/s²].
//! With the pole p = −ζω + iω_d and Z(t) = ∫ F(s) e^{p(t−s)} ds (so q = φ_hit Im Z / ω_d), Z advances exactly,
//! Z(t_n) = e^{pΔt} Z(t_{n−1}) + ∫_{t_{n−1}}^{t_n} F(s) e^{p(t_n − s)} ds, and a = φ_s φ_h [Im(p² Z)/ω_d + F(t)].
//!
//! `filtered` (all sets but the friction one): the analog chain H_f(s) = Π_j (−q_j)/(s − q_j) times the
//! accelerance Σ_k A_k s²/((s − p_k)(s − p̄_k)) is strictly proper, so its partial fractions give the output as
//! Σ_poles r_i Z_i(t): residues A_k p_k² H_f(p_k)/(p_k − p̄_k) at the mode poles and ρ_j H_struct(q_j) at the
//! filter poles (ρ_j the residue of H_f), each Z_i advanced exactly at the sample instants with the pulse integral
//! by Gauss–Legendre quadrature — no oversampling, no aliasing inside the simulation, no bilinear warp.
//!
//! `acceleration` (the friction set, on a grid M ≥ 8 times finer than the record, filtered by the caller):
//! linear modes as above with the blow's grid samples linearly interpolated (first-order hold, exact); Coulomb
//! modes (dry friction −F_c sign q̇): Runge–Kutta 4 with sign regularised by tanh(q̇/v_ε) while the hammer acts,
//! then the exact piecewise solution between the zeros of q̇ (half a damped period apart), sticking when
//! ω²|q| ≤ F_c at a velocity zero.

use super::dmath as dm;
use super::fe::gauss_legendre;
use nalgebra::Complex;
use std::f64::consts::PI;

type C64 = Complex<f64>;

/// A hammer pulse: F(t) = peak · s(t) on [t0, t0 + tau], s = sin(π(t−t0)/τ) or its 1.5 power (Hertz-like).
#[derive(Clone, Copy, Debug)]
pub struct Pulse {
    pub t0: f64,
    pub tau: f64,
    pub peak: f64,
    pub hertz: bool,
}

impl Pulse {
    pub fn force(&self, t: f64) -> f64 {
        if t <= self.t0 || t >= self.t0 + self.tau {
            return 0.0;
        }
        let s = dm::sin(PI * (t - self.t0) / self.tau).max(0.0);
        self.peak * if self.hertz { s * s.sqrt() } else { s }
    }

    /// ∫ over [a, b] ∩ pulse of F(s) e^{p(t_ref − s)} ds.
    fn integral(&self, a: f64, b: f64, p: C64, t_ref: f64, gl: &[(f64, f64)]) -> C64 {
        let (a, b) = (a.max(self.t0), b.min(self.t0 + self.tau));
        if b <= a {
            return C64::new(0.0, 0.0);
        }
        let len = b - a;
        let nsub = (len * (dm::cabs(p) / PI + 24.0 / self.tau)).ceil().max(1.0) as usize;
        let h = len / nsub as f64;
        let mut acc = C64::new(0.0, 0.0);
        for k in 0..nsub {
            let c = a + (k as f64 + 0.5) * h;
            for (x, w) in gl {
                let s = c + 0.5 * h * x;
                acc += dm::cexp(p * (t_ref - s)) * (self.force(s) * w * 0.5 * h);
            }
        }
        acc
    }
}

/// ∫ F(t) e^{−iω(t − t0)} dt of a set of pulses (t0 of the first): the spectrum of the blow at ω [rad/s].
pub fn blow_spectrum(pulses: &[Pulse], w: f64) -> C64 {
    let gl = gauss_legendre(8);
    let t0 = pulses[0].t0;
    let p = C64::new(0.0, w);
    pulses.iter().map(|q| q.integral(q.t0, q.t0 + q.tau, p, t0, &gl)).sum()
}

/// One mode as seen by the hammer and the sensor.
#[derive(Clone, Copy, Debug)]
pub struct ModeDyn {
    /// natural circular frequency ω [rad/s]
    pub w: f64,
    pub zeta: f64,
    /// mass-normalised displacement at the hit and at the sensor [1/√kg]
    pub phi_hit: f64,
    pub phi_sensor: f64,
    /// Coulomb force on the modal coordinate [N/√kg]; 0 for a purely viscous mode
    pub friction: f64,
}

/// ∫_0^h F(s) e^{p(h − s)} ds for F linear from f0 to f1 over the step h (first-order hold, exact).
fn foh(p: C64, h: f64, f0: f64, f1: f64) -> C64 {
    let x = p * h;
    // (e^x − 1)/x and (e^x − 1 − x)/x², by their series where x is small (no cancellation)
    let (g1, g2) = if dm::cabs(x) < 0.05 {
        let (mut t1, mut t2) = (C64::new(0.0, 0.0), C64::new(0.0, 0.0));
        let mut xk = C64::new(1.0, 0.0);
        let mut fact = 1.0;
        for k in 0..10 {
            fact *= (k + 1) as f64;
            t1 += xk / fact;
            t2 += xk / (fact * (k + 2) as f64);
            xk *= x;
        }
        (t1, t2)
    } else {
        let e = dm::cexp(x);
        ((e - 1.0) / x, (e - 1.0 - x) / (x * x))
    };
    g1 * (f0 * h) + g2 * ((f1 - f0) * h)
}

/// Sensor acceleration [m/s²] on the grid t_n = n·dt, n < n_pts (not yet filtered). The blow enters as the
/// piecewise-linear interpolant of its samples on this grid, in every mode, the feed-through and (by the caller)
/// the force channel alike, so that the two channels see one and the same input.
pub fn acceleration(modes: &[ModeDyn], pulses: &[Pulse], dt: f64, n_pts: usize) -> Vec<f64> {
    let mut out = vec![0.0; n_pts];
    if pulses.is_empty() {
        return out;
    }
    let t_first = pulses.iter().map(|p| p.t0).fold(f64::INFINITY, f64::min);
    let t_last = pulses.iter().map(|p| p.t0 + p.tau).fold(0.0, f64::max);
    let n_a = ((t_first / dt).floor() as usize).min(n_pts);
    let n_b = ((t_last / dt).ceil() as usize + 1).min(n_pts);
    let fs: Vec<f64> = (0..n_b).map(|n| pulses.iter().map(|p| p.force(n as f64 * dt)).sum()).collect();
    // direct feed-through of the viscous modes, a = Σ φ_s φ_h F(t) + …
    let a_sum: f64 = modes.iter().filter(|m| m.friction == 0.0).map(|m| m.phi_hit * m.phi_sensor).sum();
    for (o, f) in out.iter_mut().zip(&fs).skip(n_a) {
        *o += a_sum * f;
    }
    // amplitude scale for dropping negligible tails
    let amp: Vec<f64> =
        modes.iter().map(|m| (m.phi_hit * m.phi_sensor).abs() * m.w * dm::cabs(blow_spectrum(pulses, m.w))).collect();
    let thr = 1e-12 * amp.iter().fold(0.0, |a: f64, b| a.max(*b));
    for (m, a0) in modes.iter().zip(&amp) {
        if *a0 < thr {
            continue;
        }
        if m.friction > 0.0 {
            coulomb_mode(m, &fs, pulses, dt, n_a, thr, &mut out);
            continue;
        }
        let wd = m.w * (1.0 - m.zeta * m.zeta).sqrt();
        let p = C64::new(-m.zeta * m.w, wd);
        let step = dm::cexp(p * dt);
        let c = p * p * (m.phi_hit * m.phi_sensor / wd);
        let mut z = C64::new(0.0, 0.0);
        for (n, o) in out.iter_mut().enumerate().skip(n_a) {
            z *= step;
            if n < n_b && n > 0 {
                z += foh(p, dt, fs[n - 1], fs[n]);
            }
            let v = c.re * z.im + c.im * z.re;
            *o += v;
            if n >= n_b && (n & 63) == 0 && dm::cabs(c * z) < thr {
                break;
            }
        }
    }
    out
}

/// A mode with dry friction: accumulate φ_s q̈ into `out`. `fs` are the blow's samples on the grid (the input
/// is their linear interpolant, as for the linear modes).
fn coulomb_mode(m: &ModeDyn, fs: &[f64], pulses: &[Pulse], dt: f64, n_a: usize, thr: f64, out: &mut [f64]) {
    let (w, z, fc) = (m.w, m.zeta, m.friction);
    let n_b = fs.len();
    // velocity scale of this blow and the regularisation v_ε far below it
    let v_amp = m.phi_hit.abs() * dm::cabs(blow_spectrum(pulses, w));
    let v_eps = 1e-3 * v_amp.max(1e-300);
    let tau_min = pulses.iter().map(|p| p.tau).fold(f64::INFINITY, f64::min);
    let h_max = (2.0 * PI / w / 200.0).min(tau_min / 400.0).min(0.5 * v_eps / fc);
    let sub = (dt / h_max).ceil().max(1.0) as usize;
    let h = dt / sub as f64;
    let rhs = |f: f64, q: f64, v: f64| m.phi_hit * f - 2.0 * z * w * v - w * w * q - fc * dm::tanh(v / v_eps);
    let (mut q, mut v) = (0.0, 0.0);
    let n_end = n_b.min(out.len());
    for (n, o) in out.iter_mut().enumerate().take(n_end).skip(n_a + 1) {
        let (f0, f1) = (fs[n - 1], fs[n]);
        let lin = |s: f64| f0 + (f1 - f0) * s / dt; // s from the grid point n − 1
        for k in 0..sub {
            let s0 = k as f64 * h;
            let (fa, fm, fb) = (lin(s0), lin(s0 + 0.5 * h), lin(s0 + h));
            let (k1q, k1v) = (v, rhs(fa, q, v));
            let (k2q, k2v) = (v + 0.5 * h * k1v, rhs(fm, q + 0.5 * h * k1q, v + 0.5 * h * k1v));
            let (k3q, k3v) = (v + 0.5 * h * k2v, rhs(fm, q + 0.5 * h * k2q, v + 0.5 * h * k2v));
            let (k4q, k4v) = (v + h * k3v, rhs(fb, q + h * k3q, v + h * k3v));
            q += h / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q);
            v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        }
        *o += m.phi_sensor * rhs(f1, q, v);
    }
    // free motion from grid point n_end − 1 on: exact piecewise solution
    let wd = w * (1.0 - z * z).sqrt();
    let p = C64::new(-z * w, wd);
    let half = PI / wd;
    let mut t_seg = (n_end.max(n_a + 1) - 1) as f64 * dt;
    let mut n = n_end.max(n_a + 1);
    while n < out.len() {
        if v == 0.0 && w * w * q.abs() <= fc {
            return; // stuck: no more motion, no acceleration
        }
        let s = if v != 0.0 { v.signum() } else { -q.signum() };
        let c = -s * fc / (w * w);
        let b1 = q - c;
        let b2 = (v + z * w * b1) / wd;
        let cc = C64::new(b1, -b2); // x − c = Re(C e^{pτ})
        let pc = p * cc;
        // next zero of ẋ = Re(pC e^{pτ}) = |pC| e^{−ζωτ} cos(ω_d τ + arg pC)
        let mut tz = (0.5 * PI - dm::carg(pc)).rem_euclid(PI) / wd;
        if tz < 1e-9 * half {
            tz += half;
        }
        let t_end = t_seg + tz;
        let acc_c = p * p * cc * m.phi_sensor;
        let mut e = dm::cexp(p * (n as f64 * dt - t_seg));
        let step = dm::cexp(p * dt);
        while n < out.len() && (n as f64) * dt < t_end {
            out[n] += (acc_c * e).re;
            e *= step;
            n += 1;
        }
        let ez = dm::cexp(p * tz);
        q = c + (cc * ez).re;
        v = 0.0;
        t_seg = t_end;
        if dm::cabs(acc_c * ez) < thr {
            return;
        }
    }
}

/// One pole of a filtered response and its residue; its contribution is Re(r Z) for a real pole and 2 Re(r Z)
/// for one of a conjugate pair (the upper one is kept).
#[derive(Clone, Copy, Debug)]
pub struct Term {
    pub pole: C64,
    pub res: C64,
    pub weight: f64,
}

/// Residues of the strictly proper, unit-DC-gain H(s) = Π(−q_i)/Π(s − q_i) at its (distinct) poles.
fn filter_residues(q: &[C64]) -> Vec<C64> {
    let k: C64 = q.iter().map(|p| -p).product();
    (0..q.len()).map(|j| k / (0..q.len()).filter(|&i| i != j).map(|i| q[j] - q[i]).product::<C64>()).collect()
}

fn eval_filter(q: &[C64], s: C64) -> C64 {
    q.iter().map(|p| -p / (s - p)).product()
}

/// Upper-half-plane poles weigh 2 (conjugate partner implied), real poles 1, lower ones are dropped.
fn weight(p: C64) -> f64 {
    if p.im.abs() <= 1e-12 * dm::cabs(p) {
        1.0
    } else if p.im > 0.0 {
        2.0
    } else {
        0.0
    }
}

/// Terms of the filtered force: H_f F.
pub fn force_terms(q: &[C64]) -> Vec<Term> {
    q.iter()
        .zip(filter_residues(q))
        .map(|(p, r)| Term { pole: *p, res: r, weight: weight(*p) })
        .filter(|t| t.weight > 0.0)
        .collect()
}

/// Terms of the filtered acceleration: H_f(s) Σ_k A_k s²/((s − p_k)(s − p̄_k)) F.
pub fn accel_terms(modes: &[ModeDyn], q: &[C64]) -> Vec<Term> {
    let poles: Vec<(C64, f64)> = modes
        .iter()
        .map(|m| (C64::new(-m.zeta * m.w, m.w * (1.0 - m.zeta * m.zeta).sqrt()), m.phi_hit * m.phi_sensor))
        .collect();
    let h_struct = |s: C64| -> C64 { poles.iter().map(|(p, a)| s * s * *a / ((s - p) * (s - p.conj()))).sum() };
    let mut out: Vec<Term> = poles
        .iter()
        .map(|(p, a)| Term { pole: *p, res: p * p * *a * eval_filter(q, *p) / (p - p.conj()), weight: 2.0 })
        .collect();
    for (qj, rho) in q.iter().zip(filter_residues(q)) {
        let w = weight(*qj);
        if w > 0.0 {
            out.push(Term { pole: *qj, res: rho * h_struct(*qj), weight: w });
        }
    }
    out
}

/// Σ terms on the output grid t_n = n·dt, n < n_pts.
pub fn filtered(terms: &[Term], pulses: &[Pulse], dt: f64, n_pts: usize) -> Vec<f64> {
    let mut out = vec![0.0; n_pts];
    if pulses.is_empty() {
        return out;
    }
    let gl = gauss_legendre(8);
    let t_first = pulses.iter().map(|p| p.t0).fold(f64::INFINITY, f64::min);
    let t_last = pulses.iter().map(|p| p.t0 + p.tau).fold(0.0, f64::max);
    let n_a = ((t_first / dt).floor() as usize).min(n_pts);
    let n_b = ((t_last / dt).ceil() as usize + 1).min(n_pts);
    let mut zs: Vec<C64> = vec![C64::new(0.0, 0.0); terms.len()];
    // through the blow: all terms, exact pulse integrals
    for (n, o) in out.iter_mut().enumerate().take(n_b).skip(n_a) {
        let t = n as f64 * dt;
        for (tm, z) in terms.iter().zip(zs.iter_mut()) {
            *z *= dm::cexp(tm.pole * dt);
            for q in pulses {
                *z += q.integral(t - dt, t, tm.pole, t, &gl);
            }
            *o += tm.weight * (tm.res * *z).re;
        }
    }
    // free decay: one complex multiplication per term and sample, dropped once negligible
    let amp: Vec<f64> = terms.iter().zip(&zs).map(|(t, z)| t.weight * dm::cabs(t.res * z)).collect();
    let thr = 1e-12 * amp.iter().fold(0.0, |a: f64, b| a.max(*b));
    for ((tm, z0), a0) in terms.iter().zip(&zs).zip(&amp) {
        if *a0 <= thr {
            continue;
        }
        let step = dm::cexp(tm.pole * dt);
        let mut c = tm.res * *z0 * tm.weight;
        for (n, o) in out.iter_mut().enumerate().skip(n_b) {
            c *= step;
            *o += c.re;
            if (n & 255) == 0 && dm::cabs(c) < thr {
                break;
            }
        }
    }
    out
}
