//! Exact free-flight propagation: the linear modal bar (closed-form damped oscillators driven by the tip
//! excitation) and ballistic balls, plus the contact-onset search on the gap function.
//!
//! Onset search: the gap g_j(t) = |r_j|² − c² of every ball is sampled every Δs (a sixteenth of the fastest period
//! in the model) with exact values and derivatives; a sign change brackets an onset, refined by the Illinois
//! method on the exact g. A step whose cubic Hermite interpolant of g comes within a margin of zero without a sign
//! change is bisected (exact evaluations) so that grazing contacts shorter than Δs are not missed.

use super::excitation::Excitation;
use super::{ImpactSystem, ModalDof};

/// State of one ball: centre position in the cross-section [m] (absolute, the undeformed bar axis at origin),
/// velocity [m/s] and spin about the bar axis [rad/s].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BallState {
    pub x_m: f64,
    pub y_m: f64,
    pub vx_m_s: f64,
    pub vy_m_s: f64,
    pub spin_rad_s: f64,
}

/// One bending mode's fixed coefficients; both planes (X, Y) share them.
#[derive(Debug, Clone, Copy)]
struct ModeCoef {
    omega: f64,
    zeta: f64,
    omega_d: f64,
    /// generalised-force coefficient Φ_i(tip)
    phi_tip: f64,
}

/// Harmonic steady-state response of one mode: p_d = Σ a_d sin(Ωt + θ_d) per plane d.
#[derive(Debug, Clone)]
struct Steady {
    /// (a_x, a_y, Ω, θ_x, θ_y)
    terms: Vec<(f64, f64, f64, f64, f64)>,
}

/// The bar between contacts: exact q(t), q̇(t) for t ≥ t_ref on one excitation segment.
///
/// Both planes of a mode share ω, ζ and (for the thesis's in-phase forces) the forcing phase, so one exponential and
/// two sin/cos pairs per mode serve four modal coordinates.
#[derive(Debug, Clone)]
pub struct FreeBar {
    t_ref: f64,
    modes: Vec<ModeCoef>,
    steady: Vec<Steady>,
    /// homogeneous displacement and velocity at `t_ref`, index 2·mode + plane
    h0: Vec<f64>,
    hd0: Vec<f64>,
    /// series segment the anchor belongs to (the interval must not cross its end)
    seg: Option<usize>,
}

impl FreeBar {
    /// Precompute the steady harmonic responses (they do not depend on the state).
    pub fn new(sys: &ImpactSystem, exc: &Excitation) -> Self {
        let mut modes = Vec::new();
        let mut steady = Vec::new();
        for m in &sys.modes {
            modes.push(coef(m));
            let mut terms = Vec::new();
            for h in &exc.harmonics {
                let w = h.omega_rad_s;
                let re = m.omega_rad_s.powi(2) - w * w;
                let im = 2.0 * m.damping_ratio * m.omega_rad_s * w;
                let den = re * re + im * im;
                let (hr, hi) = (re / den, -im / den);
                let mag = (hr * hr + hi * hi).sqrt();
                let arg = hi.atan2(hr);
                terms.push((
                    m.phi_tip * h.force_x_n * mag,
                    m.phi_tip * h.force_y_n * mag,
                    w,
                    h.phase_x_rad + arg,
                    h.phase_y_rad + arg,
                ));
            }
            steady.push(Steady { terms });
        }
        let n = 2 * sys.modes.len();
        FreeBar { t_ref: 0.0, modes, steady, h0: vec![0.0; n], hd0: vec![0.0; n], seg: exc.segment_index(0.0) }
    }

    /// Particular solution (p, ṗ) of mode i in both planes at time t.
    #[inline]
    fn particular(&self, i: usize, exc: &Excitation, t: f64) -> [(f64, f64); 2] {
        let mut out = [(0.0, 0.0); 2];
        for &(ax, ay, w, thx, thy) in &self.steady[i].terms {
            let (sx, cx) = (w * t + thx).sin_cos();
            let (sy, cy) = if thy == thx { (sx, cx) } else { (w * t + thy).sin_cos() };
            out[0].0 += ax * sx;
            out[0].1 += ax * w * cx;
            out[1].0 += ay * sy;
            out[1].1 += ay * w * cy;
        }
        if self.seg.is_some() {
            let c = &self.modes[i];
            for (d, o) in out.iter_mut().enumerate() {
                let (ps, pds) = exc.series_particular(self.seg, d, c.phi_tip, c.omega, c.zeta, t);
                o.0 += ps;
                o.1 += pds;
            }
        }
        out
    }

    /// Re-anchor at time t with state (q, q̇) (interleaved index k = 2·mode + dir).
    pub fn anchor(&mut self, exc: &Excitation, t: f64, q: &[f64], qd: &[f64]) {
        self.t_ref = t;
        self.seg = exc.segment_index(t);
        for i in 0..self.modes.len() {
            let p = self.particular(i, exc, t);
            for (d, (pp, ppd)) in p.iter().enumerate() {
                self.h0[2 * i + d] = q[2 * i + d] - pp;
                self.hd0[2 * i + d] = qd[2 * i + d] - ppd;
            }
        }
    }

    /// q and q̇ at time t ≥ t_ref.
    #[inline]
    pub fn eval(&self, exc: &Excitation, t: f64, q: &mut [f64], qd: &mut [f64]) {
        let tau = t - self.t_ref;
        for (i, c) in self.modes.iter().enumerate() {
            let e = (-c.zeta * c.omega * tau).exp();
            let (s, co) = (c.omega_d * tau).sin_cos();
            let p = self.particular(i, exc, t);
            for (d, (pp, ppd)) in p.iter().enumerate() {
                let k = 2 * i + d;
                let (h0, hd0) = (self.h0[k], self.hd0[k]);
                let b = (hd0 + c.zeta * c.omega * h0) / c.omega_d;
                q[k] = e * (h0 * co + b * s) + pp;
                qd[k] = e * (hd0 * co - (c.omega * c.omega * h0 + c.zeta * c.omega * hd0) / c.omega_d * s) + ppd;
            }
        }
    }
}

fn coef(m: &ModalDof) -> ModeCoef {
    ModeCoef {
        omega: m.omega_rad_s,
        zeta: m.damping_ratio,
        omega_d: m.omega_rad_s * (1.0 - m.damping_ratio * m.damping_ratio).sqrt(),
        phi_tip: m.phi_tip,
    }
}

/// Ball position and velocity after a ballistic flight of τ seconds.
#[inline]
pub fn ballistic(b: &BallState, g: [f64; 2], tau: f64) -> BallState {
    BallState {
        x_m: b.x_m + b.vx_m_s * tau + 0.5 * g[0] * tau * tau,
        y_m: b.y_m + b.vy_m_s * tau + 0.5 * g[1] * tau * tau,
        vx_m_s: b.vx_m_s + g[0] * tau,
        vy_m_s: b.vy_m_s + g[1] * tau,
        spin_rad_s: b.spin_rad_s,
    }
}

/// Cavity centre (u, v) and its velocity at ball `phi` from the modal state.
#[inline]
pub fn cavity(phi: &[f64], q: &[f64], qd: &[f64]) -> ([f64; 2], [f64; 2]) {
    let (mut c, mut cd) = ([0.0; 2], [0.0; 2]);
    for (i, p) in phi.iter().enumerate() {
        for d in 0..2 {
            c[d] += p * q[2 * i + d];
            cd[d] += p * qd[2 * i + d];
        }
    }
    (c, cd)
}

/// Gap function g = |r|² − c² and its rate for a ball relative to the cavity centre.
#[inline]
pub fn gap(b: &BallState, c: [f64; 2], cd: [f64; 2], free_travel: f64) -> (f64, f64) {
    let (rx, ry) = (b.x_m - c[0], b.y_m - c[1]);
    let (vx, vy) = (b.vx_m_s - cd[0], b.vy_m_s - cd[1]);
    (rx * rx + ry * ry - free_travel * free_travel, 2.0 * (rx * vx + ry * vy))
}

/// Largest value of the cubic Hermite interpolant of (g0, ġ0) → (g1, ġ1) at its interior critical points in a step
/// of length h (−∞ when it has none: then the cubic is monotone and its extremes are the known end values).
pub fn hermite_max(g0: f64, gd0: f64, g1: f64, gd1: f64, h: f64) -> f64 {
    let a1 = h * gd0;
    let a2 = 3.0 * (g1 - g0) - h * (2.0 * gd0 + gd1);
    let a3 = 2.0 * (g0 - g1) + h * (gd0 + gd1);
    let val = |s: f64| g0 + s * (a1 + s * (a2 + s * a3));
    let mut best = f64::NEG_INFINITY;
    // roots of a1 + 2 a2 s + 3 a3 s² in (0, 1)
    let (qa, qb, qc) = (3.0 * a3, 2.0 * a2, a1);
    if qa.abs() < 1e-300 {
        if qb.abs() > 1e-300 {
            let s = -qc / qb;
            if s > 0.0 && s < 1.0 {
                best = best.max(val(s));
            }
        }
    } else {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc >= 0.0 {
            let sq = disc.sqrt();
            for s in [(-qb + sq) / (2.0 * qa), (-qb - sq) / (2.0 * qa)] {
                if s > 0.0 && s < 1.0 {
                    best = best.max(val(s));
                }
            }
        }
    }
    best
}

/// Upper bound of the cubic Hermite interpolant over the step: the largest Bernstein control value
/// (g0, g0 + hġ0/3, g1 − hġ1/3, g1) — the convex-hull property makes it a cheap, safe first test.
#[inline]
pub fn hermite_bound(g0: f64, gd0: f64, g1: f64, gd1: f64, h: f64) -> f64 {
    g0.max(g1).max(g0 + h * gd0 / 3.0).max(g1 - h * gd1 / 3.0)
}

/// Root of f on [lo, hi] with f(lo) < 0 ≤ f(hi) (Illinois false position), to a time tolerance.
pub fn illinois(mut f: impl FnMut(f64) -> f64, mut lo: f64, mut hi: f64, mut flo: f64, mut fhi: f64, tol: f64) -> f64 {
    let mut side = 0i8;
    for _ in 0..200 {
        if hi - lo <= tol {
            break;
        }
        let mut t = (lo * fhi - hi * flo) / (fhi - flo);
        if !(t > lo && t < hi) {
            t = 0.5 * (lo + hi);
        }
        let ft = f(t);
        if ft >= 0.0 {
            hi = t;
            fhi = ft;
            if side == 1 {
                flo *= 0.5;
            }
            side = 1;
        } else {
            lo = t;
            flo = ft;
            if side == -1 {
                fhi *= 0.5;
            }
            side = -1;
        }
    }
    hi
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::contact::ContactLaw;
    use crate::physics::impact::{Friction, HarmonicForce};

    #[test]
    fn exact_bar_matches_the_oscillator_equation() {
        let sys = ImpactSystem {
            modes: vec![
                ModalDof { omega_rad_s: 4556.0, damping_ratio: 0.0045, phi_tip: 4.93 },
                ModalDof { omega_rad_s: 28209.0, damping_ratio: 0.01, phi_tip: 4.89 },
            ],
            balls: vec![],
            free_travel_m: 1.65e-4,
            hertz_constant: 1e10,
            law: ContactLaw::Hertz,
            friction: Friction { coefficient: 0.1, regularisation_speed_m_s: 1e-3 },
            gravity_m_s2: [0.0, -9.81],
            approach_speed_floor_m_s: 1e-4,
        };
        let exc = Excitation {
            harmonics: vec![HarmonicForce {
                force_x_n: 1.78,
                force_y_n: 2.136,
                omega_rad_s: 4400.0,
                phase_x_rad: 0.0,
                phase_y_rad: 0.0,
            }],
            series: None,
        };
        let mut bar = FreeBar::new(&sys, &exc);
        let q0 = [1e-6, -2e-6, 3e-7, 0.0];
        let qd0 = [0.01, 0.0, -0.02, 0.005];
        bar.anchor(&exc, 0.37, &q0, &qd0);
        let (mut q, mut qd) = ([0.0; 4], [0.0; 4]);
        bar.eval(&exc, 0.37, &mut q, &mut qd);
        for k in 0..4 {
            assert!((q[k] - q0[k]).abs() < 1e-18 && (qd[k] - qd0[k]).abs() < 1e-15);
        }
        // residual of q̈ + 2ζωq̇ + ω²q = φF by central differences
        let h = 1e-8;
        let t = 0.37 + 3.1e-4;
        let (mut qp, mut qdp, mut qm, mut qdm) = ([0.0; 4], [0.0; 4], [0.0; 4], [0.0; 4]);
        bar.eval(&exc, t + h, &mut qp, &mut qdp);
        bar.eval(&exc, t - h, &mut qm, &mut qdm);
        bar.eval(&exc, t, &mut q, &mut qd);
        let f = exc.force(t);
        for (k, m) in [0usize, 0, 1, 1].iter().enumerate() {
            let md = &sys.modes[*m];
            let qdd = (qdp[k] - qdm[k]) / (2.0 * h);
            let res = qdd + 2.0 * md.damping_ratio * md.omega_rad_s * qd[k] + md.omega_rad_s.powi(2) * q[k]
                - md.phi_tip * f[k % 2];
            assert!(res.abs() < 1e-4 * (md.omega_rad_s.powi(2) * q[k].abs()).max(1.0), "k {k}: {res}");
        }
    }

    #[test]
    fn hermite_max_finds_interior_peak() {
        // g(s) = −(s − 0.5)² + 0.01 on [0, 1]: g0 = g1 = −0.24, g'(0) = 1, g'(1) = −1
        let m = hermite_max(-0.24, 1.0, -0.24, -1.0, 1.0);
        assert!((m - 0.01).abs() < 1e-12, "{m}");
        // monotone: no interior maximum
        assert_eq!(hermite_max(-0.1, -1.0, -1.1, -1.0, 1.0), f64::NEG_INFINITY);
    }
}
