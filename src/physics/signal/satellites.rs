//! One mode whose free decay is not exponential, fitted as a comb of close poles, is put back together.
//!
//! A rational-fraction fit describes every line by exponentially decaying poles. A mode whose decay is not
//! exponential (dry friction removes a constant amplitude per cycle, so the envelope falls linearly and the motion
//! stops in finite time) is represented by a *comb*: a strong pole with weaker ones beside it, spaced about a
//! half-power bandwidth apart, that pass every significance test. They are not modes: reporting them as such makes
//! every later comparison match the wrong lines.
//!
//! **The test** (both must hold for a group of neighbouring poles, each within two half-power bandwidths of the next):
//! 1. *No beating.* The group's analytic impulse response `e(t) = |Σ R_k e^{λ_k t}|` never rises by more than
//!    [`RISE_MAX`] above its running minimum while it is above [`ENVELOPE_FLOOR`] of its maximum. Two genuine modes
//!    of comparable strength beat (their envelope rises again after each null); a comb builds one decaying envelope.
//! 2. *Not collinear.* The modal constant of a real normal mode is real once the declared chain is divided out, and
//!    two genuine modes seen through the same (even undeclared) chain are rotated alike, so their constants lie on
//!    one line through the origin. A comb's members are turned against their sum: the fraction of Σ|r_k| that is
//!    perpendicular to `S = Σ r_k` exceeds [`PERPENDICULAR_MIN`] and is significant (Σ (perp_k/σ_k)² >
//!    [`CHI2_MIN`], σ_k the member's |r| uncertainty).
//!
//! The merged mode has the modal constant `S`, the frequency of the group's receptance peak, and the damping ratio
//! of one mode with that constant and that peak (`ζ = |S| / (2 ω² |H(ω)|)`: the equivalent viscous damping that sets
//! the FRF peak, which is what a friction model's equivalent damping predicts).

use rustfft::num_complex::Complex64;

use super::rational_fit::{FittedPole, TWO_PI};
/// Largest rise of the envelope above its running minimum that still counts as one decay.
pub const RISE_MAX: f64 = 1.5;
/// Fraction of the envelope's maximum below which its shape is not judged (the comb's tail rings at a low level).
pub const ENVELOPE_FLOOR: f64 = 0.1;
/// Least fraction of the members' |r| perpendicular to their sum.
pub const PERPENDICULAR_MIN: f64 = 0.1;
/// Least significance Σ (perp_k/σ_k)² of the perpendicular part (five standard deviations for one member).
pub const CHI2_MIN: f64 = 25.0;

/// A group of poles found to be one mode.
#[derive(Debug, Clone, PartialEq)]
pub struct MergedMode {
    pub pole: FittedPole,
    /// Indices of the input poles it replaces (ascending in frequency); the first is the strongest.
    pub members: Vec<usize>,
    /// Fraction of the members' |r| perpendicular to their sum.
    pub perpendicular_fraction: f64,
    /// Largest rise of the envelope above its running minimum.
    pub envelope_rise: f64,
}

/// Lowest and highest frequency of a group [Hz].
fn frequency_span(poles: &[&FittedPole]) -> (f64, f64) {
    let f_lo = poles.iter().map(|p| p.frequency_hz).fold(f64::INFINITY, f64::min);
    (f_lo, poles.iter().map(|p| p.frequency_hz).fold(0.0, f64::max))
}

/// Largest ratio of the analytic envelope to its running minimum while above the floor.
fn envelope_rise(poles: &[&FittedPole]) -> f64 {
    let (f_lo, f_hi) = frequency_span(poles);
    let slowest = poles.iter().map(|p| -p.lambda().re).fold(f64::INFINITY, f64::min).max(1e-9);
    let t_end = 6.0 / slowest;
    let dt = (1.0 / (16.0 * (f_hi - f_lo).max(1e-9))).min(t_end / 64.0);
    let n = ((t_end / dt).ceil() as usize).clamp(64, 20_000);
    let dt = t_end / n as f64;
    let env: Vec<f64> = (0..=n)
        .map(|i| {
            let t = i as f64 * dt;
            poles.iter().map(|p| p.residue * (p.lambda() * t).exp()).sum::<Complex64>().norm()
        })
        .collect();
    let e_max = env.iter().copied().fold(0.0, f64::max);
    let mut run_min = f64::INFINITY;
    let mut rise: f64 = 1.0;
    for &e in &env {
        run_min = run_min.min(e);
        if e > ENVELOPE_FLOOR * e_max && run_min > 0.0 {
            rise = rise.max(e / run_min);
        }
    }
    rise
}

/// Fraction of Σ|r| perpendicular to S = Σr, and the significance Σ (perp/σ)² of that perpendicular part.
fn perpendicular(poles: &[&FittedPole]) -> (f64, f64) {
    let s: Complex64 = poles.iter().map(|p| p.modal_constant).sum();
    if s.norm() == 0.0 {
        return (1.0, f64::INFINITY);
    }
    let u = s.conj() / s.norm();
    let total: f64 = poles.iter().map(|p| p.modal_constant.norm()).sum();
    let mut perp = 0.0;
    let mut chi2 = 0.0;
    for p in poles {
        let x = (p.modal_constant * u).im;
        perp += x.abs();
        let sd = (p.modal_constant.norm() * p.modal_constant_rel_std).max(1e-300);
        chi2 += (x / sd).powi(2);
    }
    (perp / total.max(1e-300), chi2)
}

/// The merged pole of a group: constant S, frequency of the group's receptance peak, the equivalent damping there.
fn merged_pole(poles: &[&FittedPole]) -> FittedPole {
    let (f_lo, f_hi) = frequency_span(poles);
    let at = |f: f64| poles.iter().map(|p| p.receptance(f)).sum::<Complex64>().norm();
    let span = (f_hi - f_lo).max(1e-9);
    let (mut f_best, mut h_best) = (f_lo, at(f_lo));
    let steps = 400;
    for i in 0..=steps {
        let f = f_lo - 0.1 * span + 1.2 * span * i as f64 / steps as f64;
        let h = at(f);
        if h > h_best {
            (f_best, h_best) = (f, h);
        }
    }
    let s: Complex64 = poles.iter().map(|p| p.modal_constant).sum();
    let w = TWO_PI * f_best;
    let zeta = (s.norm() / (2.0 * w * w * h_best.max(1e-300))).clamp(1e-5, 0.45);
    let strongest = poles.iter().max_by(|a, b| a.modal_constant.norm().total_cmp(&b.modal_constant.norm())).unwrap();
    let total: f64 = poles.iter().map(|p| p.modal_constant.norm()).sum();
    let rel_std =
        poles.iter().map(|p| p.modal_constant.norm() * p.modal_constant_rel_std).sum::<f64>() / total.max(1e-300);
    let wd = w * (1.0 - zeta * zeta).sqrt();
    FittedPole {
        frequency_hz: f_best,
        // at least a quarter of the standard deviation of a uniform spread over the comb: where one line of a comb
        // sits is less certain than any one member's fit says
        frequency_std_hz: poles.iter().map(|p| p.frequency_std_hz).fold(0.0, f64::max).max(span / 12f64.sqrt() / 4.0),
        damping_ratio: zeta,
        damping_std: zeta * (strongest.damping_std / strongest.damping_ratio).max(rel_std),
        residue: s / Complex64::new(0.0, 2.0 * wd),
        modal_constant: s,
        modal_constant_rel_std: rel_std,
    }
}

/// Finds the groups of `poles` (any order) that are one mode with a non-exponential decay.
pub fn merge_nonexponential(poles: &[FittedPole]) -> Vec<MergedMode> {
    let mut order: Vec<usize> = (0..poles.len()).collect();
    order.sort_by(|&a, &b| poles[a].frequency_hz.total_cmp(&poles[b].frequency_hz));
    let bw = |p: &FittedPole| p.damping_ratio * p.frequency_hz;
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for &i in &order {
        match groups.last_mut() {
            Some(g)
                if {
                    let j = *g.last().unwrap();
                    poles[i].frequency_hz - poles[j].frequency_hz < 2.0 * (bw(&poles[i]) + bw(&poles[j]))
                } =>
            {
                g.push(i)
            }
            _ => groups.push(vec![i]),
        }
    }
    let mut out = Vec::new();
    for g in groups.into_iter().filter(|g| g.len() > 1) {
        let members: Vec<&FittedPole> = g.iter().map(|&i| &poles[i]).collect();
        let rise = envelope_rise(&members);
        let (frac, chi2) = perpendicular(&members);
        if rise <= RISE_MAX && frac > PERPENDICULAR_MIN && chi2 > CHI2_MIN {
            let mut idx = g.clone();
            idx.sort_by(|&a, &b| poles[b].modal_constant.norm().total_cmp(&poles[a].modal_constant.norm()));
            let mut rest = idx.split_off(1);
            rest.sort_by(|&a, &b| poles[a].frequency_hz.total_cmp(&poles[b].frequency_hz));
            idx.extend(rest);
            out.push(MergedMode {
                pole: merged_pole(&members),
                members: idx,
                perpendicular_fraction: frac,
                envelope_rise: rise,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pole(f: f64, zeta: f64, r: Complex64) -> FittedPole {
        let w = TWO_PI * f;
        let wd = w * (1.0 - zeta * zeta).sqrt();
        FittedPole {
            frequency_hz: f,
            frequency_std_hz: 0.01,
            damping_ratio: zeta,
            damping_std: 0.01 * zeta,
            residue: r / Complex64::new(0.0, 2.0 * wd),
            modal_constant: r,
            modal_constant_rel_std: 0.02,
        }
    }

    #[test]
    fn a_conjugate_pair_is_one_mode_with_its_summed_constant() {
        // the pair a linear-envelope decay is fitted with: residues turned ±56° against their real sum
        let poles =
            [pole(1441.8, 0.0202, Complex64::new(8.91, 14.8)), pole(1479.4, 0.0187, Complex64::new(8.94, -14.8))];
        let m = merge_nonexponential(&poles);
        assert_eq!(m.len(), 1, "{m:?}");
        let p = m[0].pole;
        assert!((p.modal_constant.re - 17.85).abs() < 1e-9 && p.modal_constant.im.abs() < 1e-9, "{p:?}");
        assert!(p.frequency_hz > 1441.8 && p.frequency_hz < 1479.4, "{p:?}");
        // one mode with the summed constant and this damping has the group's peak
        let w = TWO_PI * p.frequency_hz;
        let group_peak = (poles[0].receptance(p.frequency_hz) + poles[1].receptance(p.frequency_hz)).norm();
        assert!((p.modal_constant.norm() / (2.0 * p.damping_ratio * w * w) / group_peak - 1.0).abs() < 1e-9);
    }

    #[test]
    fn two_real_modes_stay_two() {
        // equal real constants one bandwidth apart (e.g. the two bending planes of a bar with flats): collinear
        let poles = [pole(1000.0, 0.01, Complex64::new(10.0, 0.0)), pole(1020.0, 0.01, Complex64::new(10.0, 0.2))];
        assert!(merge_nonexponential(&poles).is_empty());
        // opposite signs (a housing mode veering with a bar mode), both turned 40° by an undeclared filter
        let rot = Complex64::from_polar(1.0, 0.7);
        let poles = [pole(1000.0, 0.01, rot * 10.0), pole(1030.0, 0.01, rot * -6.0)];
        assert!(merge_nonexponential(&poles).is_empty());
    }

    #[test]
    fn beating_modes_stay_two_even_when_turned() {
        // constants at ±50°, two bandwidths apart (so grouped) and lightly damped: the envelope beats
        let poles = [
            pole(1000.0, 0.004, Complex64::from_polar(10.0, 0.9)),
            pole(1015.0, 0.004, Complex64::from_polar(10.0, -0.9)),
        ];
        let rise = envelope_rise(&[&poles[0], &poles[1]]);
        assert!(rise > 2.0, "{rise}");
        assert!(merge_nonexponential(&poles).is_empty());
    }

    /// A dry-friction decay end to end: x'' + 2ζωx' + ω²x = −F sign(x') after a unit impulse (r = 20/kg), its
    /// acceleration sampled at 12.8 kHz with noise, identified as the analysis does, then merged.
    #[test]
    fn a_dry_friction_decay_is_one_mode_after_the_merge() {
        use super::super::modal_id::{HitSpectrum, IdentifyOptions, identify};
        use super::super::spectrum::real_fft;
        use rand::{RngExt, SeedableRng};
        let (fs, n, f0, zeta, r) = (12_800.0, 12_800usize, 1200.0, 0.004, 20.0);
        let w = TWO_PI * f0;
        let fric = 0.25 * w * w * 20.0 / (w * 400.0); // stops after ~100 cycles: 4F/ω² per cycle of Q0 = r/ω
        let i0 = 20;
        let sub = 16;
        let h = 1.0 / (fs * sub as f64);
        let (mut x, mut v) = (0.0f64, r);
        let mut accel = vec![0.0; n];
        let acc =
            |x: f64, v: f64| -2.0 * zeta * w * v - w * w * x - if v.abs() > 1e-12 { fric * v.signum() } else { 0.0 };
        for a in accel.iter_mut().skip(i0) {
            *a = acc(x, v);
            for _ in 0..sub {
                // RK4 on (x, v); the motion stops when the friction exceeds the spring force at rest
                let (k1x, k1v) = (v, acc(x, v));
                let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
                let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
                let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v));
                x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
                v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
                if v.abs() < fric * h && (w * w * x).abs() <= fric {
                    v = 0.0;
                }
            }
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let noise = 1e-3 * accel.iter().fold(0.0f64, |m, a| m.max(a.abs()));
        for a in accel.iter_mut() {
            let u1: f64 = rng.random::<f64>().max(1e-300);
            let u2: f64 = rng.random::<f64>();
            *a += noise * (-2.0 * u1.ln()).sqrt() * (TWO_PI * u2).cos();
        }
        let mut force = vec![0.0; n];
        force[i0] = fs;
        let fy = real_fft(&force, n);
        // the impulse acts between samples i0 and i0 + 1: the response starts at i0 with x(0) = 0, v(0) = r
        let yy = real_fft(&accel, n);
        let freq: Vec<f64> = (0..fy.len()).map(|k| k as f64 * fs / n as f64).collect();
        let id = identify(
            &freq,
            &[HitSpectrum { force: fy, response: yy }],
            &vec![noise * noise * n as f64; freq.len()],
            2,
            &IdentifyOptions { false_alarm: 1e-3, max_modes: 8, band_hz: (200.0, 3000.0) },
        )
        .unwrap();
        let poles: Vec<FittedPole> = id.modes.iter().map(|m| m.pole).collect();
        assert!(poles.len() >= 2, "a dry-friction decay is a comb of poles to the fit: {poles:?}");
        let merged = merge_nonexponential(&poles);
        assert_eq!(merged.len(), 1, "{poles:?}");
        assert_eq!(merged[0].members.len(), poles.len(), "{merged:?}");
        let p = merged[0].pole;
        assert!((p.frequency_hz / f0 - 1.0).abs() < 0.01, "{p:?}");
        assert!((p.modal_constant.norm() / r - 1.0).abs() < 0.15, "{p:?}");
        assert!(p.damping_ratio > zeta, "friction adds to the viscous ratio: {p:?}");
    }

    #[test]
    fn far_apart_modes_are_not_grouped() {
        let poles = [pole(500.0, 0.01, Complex64::new(3.0, 3.0)), pole(3000.0, 0.01, Complex64::new(3.0, -3.0))];
        assert!(merge_nonexponential(&poles).is_empty());
    }
}
