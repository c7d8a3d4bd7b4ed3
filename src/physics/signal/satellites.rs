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
//! **Unresolved lines** (Rayleigh). A record resolves two lines only if it rings long enough to show their beat: a
//! response that stays above its noise for `T` seconds has a main lobe `2/T` wide (first null to first null), and
//! lines closer than that cannot be told from one line whose decay is not exponential. The ring time of a pair is
//! measured on the record itself ([`RingRecord::ring_time_s`]: the response demodulated at the pair's centre,
//! low-passed by a triangular (twice-boxcar) filter with its null at the pair's spacing plus both bandwidths, the
//! last time after the hit it stands above [`RING_NOISE_FACTOR`] times the same filter's noise). Neighbours closer
//! than `2/T` are grouped as well, and a group whose every link is unresolved is one mode: the record holds no
//! evidence of two, so neither test above is asked of it (a comb around a decay with a symmetric envelope has real,
//! collinear sidebands of opposite sign, and the fitted envelope's extrapolation past the end of the ringing, where
//! a comb that fits a decay stopping in finite time revives, is not data).
//!
//! The merged mode has the modal constant `S` and is the one viscous mode with that constant whose receptance peaks
//! where the group's does, as high (the peak at `ω_p = ω_n √(1 − 2ζ²)`, of height `|S| / (2ζ √(1 − ζ²) ω_n²)`): the
//! equivalent viscous damping that sets the FRF peak, which is what a friction model's equivalent damping predicts.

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
/// The ring time ends where the demodulated response last stands this many times above its noise rms (a complex
/// Gaussian noise envelope exceeds it with probability e^-16 per independent sample).
pub const RING_NOISE_FACTOR: f64 = 4.0;

/// The response of one hit, to measure how long it rings in a band.
#[derive(Debug, Clone, Copy)]
pub struct RingRecord<'a> {
    /// Response samples (SI, mean removed), the hit included.
    pub response: &'a [f64],
    pub sample_rate_hz: f64,
    /// Sample of the hit onset.
    pub onset: usize,
    /// First sample after the force pulse.
    pub after_pulse: usize,
}

impl RingRecord<'_> {
    /// How long after the onset the response around `center_hz` (within ±`half_width_hz`) stands above
    /// [`RING_NOISE_FACTOR`] × its noise [s]; `None` when the record is too short to tell or nothing stands above.
    pub fn ring_time_s(&self, center_hz: f64, half_width_hz: f64) -> Option<f64> {
        let (x, fs) = (self.response, self.sample_rate_hz);
        if !(fs > 0.0 && half_width_hz > 0.0 && center_hz > 0.0) || x.len() < 64 {
            return None;
        }
        // twice-boxcar of length m: its first null at fs/m = the half-width
        let m = ((fs / half_width_hz).ceil() as usize).clamp(1, x.len() / 8);
        let w = TWO_PI * center_hz / fs;
        let z: Vec<Complex64> =
            x.iter().enumerate().map(|(i, &v)| v * Complex64::from_polar(1.0, -w * i as f64)).collect();
        let boxcar = |z: &[Complex64]| -> Vec<Complex64> {
            let mut out = Vec::with_capacity(z.len());
            let mut acc = Complex64::new(0.0, 0.0);
            for i in 0..z.len() {
                acc += z[i];
                if i >= m {
                    acc -= z[i - m];
                }
                out.push(acc / m.min(i + 1) as f64);
            }
            out
        };
        let env: Vec<f64> = boxcar(&boxcar(&z)).iter().map(|c| 2.0 * c.norm()).collect();
        // the filter delays by m samples (two boxcars of m/2 each): judge from one delay after the pulse
        let lag = m;
        let rms = |e: &[f64]| (e.iter().map(|v| v * v).sum::<f64>() / e.len().max(1) as f64).sqrt();
        let noise = if self.onset >= 6 * m {
            rms(&env[2 * m..self.onset])
        } else {
            let a = x.len() - x.len() / 5;
            if a <= self.after_pulse + lag {
                return None;
            }
            rms(&env[a..])
        };
        let start = self.after_pulse + lag;
        if start >= env.len() || noise.is_nan() || noise <= 0.0 {
            return None;
        }
        let threshold = RING_NOISE_FACTOR * noise;
        let last = (start..env.len()).rev().find(|&i| env[i] > threshold)?;
        (last > start).then(|| (last.saturating_sub(lag) as f64 - self.onset as f64).max(1.0) / fs)
    }
}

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
/// Whether `poles` (sorted by frequency) are one line with amplitude-modulation sidebands: the strongest has as
/// many members below it as above, at mirrored spacings (within [`SIDEBAND_SPACING_TOL`] of the spacing or three
/// standard deviations), and each mirrored pair, turned to the strongest's phase, is a conjugate pair (within
/// [`SIDEBAND_CONJUGATE_TOL`] of its mean |r|) that opposes the strongest line (negative summed real part). A decay
/// envelope e(t) that is real and not exponential (a linear friction decay, a decay that stops) multiplies the carrier:
/// its spectrum E(f − f0) has E(−Δ) = E(Δ)*, so the comb fitted to it has mirrored, conjugate sidebands that cut the
/// envelope. Genuine modes beside a mode have real constants of their own sign and no reason to mirror each other.
fn am_sidebands(poles: &[&FittedPole]) -> bool {
    let n = poles.len();
    if n < 3 || n.is_multiple_of(2) {
        return false;
    }
    let c = n / 2;
    let main = poles[c];
    let strongest =
        poles.iter().all(|p| std::ptr::eq(*p, main) || p.modal_constant.norm() < 0.5 * main.modal_constant.norm());
    if !strongest {
        return false;
    }
    let turn = Complex64::from_polar(1.0, -main.modal_constant.arg());
    (1..=c).all(|k| {
        let (lo, hi) = (poles[c - k], poles[c + k]);
        let (d_lo, d_hi) = (main.frequency_hz - lo.frequency_hz, hi.frequency_hz - main.frequency_hz);
        let tol =
            (SIDEBAND_SPACING_TOL * 0.5 * (d_lo + d_hi)).max(3.0 * lo.frequency_std_hz.hypot(hi.frequency_std_hz));
        let (a, b) = (lo.modal_constant * turn, hi.modal_constant * turn);
        let mean = 0.5 * (a.norm() + b.norm());
        (d_lo - d_hi).abs() <= tol && (a - b.conj()).norm() <= SIDEBAND_CONJUGATE_TOL * mean && a.re + b.re < 0.0
    })
}

/// Mirrored sidebands' spacings may differ by this fraction of their mean.
pub const SIDEBAND_SPACING_TOL: f64 = 0.1;
/// Mirrored sidebands' constants may differ from a conjugate pair by this fraction of their mean |r|.
pub const SIDEBAND_CONJUGATE_TOL: f64 = 0.35;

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

/// The merged pole of a group: constant S and the one mode with the group's receptance peak (its frequency and
/// height).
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
    // one mode (ω_n, ζ) whose receptance peaks at ω_p = ω_n √(1 − 2ζ²) with |S| / (2ζ √(1 − ζ²) ω_n²): a fixed
    // point, which matters only for the heavy equivalent damping of a short burst (ζ = 0.2 moves the peak 4 % below
    // ω_n; at ζ = 0.01 the two differ by 1e-4)
    let wp = TWO_PI * f_best;
    let mut w = wp;
    let mut zeta = 0.0f64;
    for _ in 0..50 {
        zeta = (s.norm() / (2.0 * w * w * h_best.max(1e-300) * (1.0 - zeta * zeta).sqrt())).clamp(1e-5, 0.45);
        w = wp / (1.0 - 2.0 * zeta * zeta).sqrt();
    }
    let strongest = poles.iter().max_by(|a, b| a.modal_constant.norm().total_cmp(&b.modal_constant.norm())).unwrap();
    let total: f64 = poles.iter().map(|p| p.modal_constant.norm()).sum();
    let rel_std =
        poles.iter().map(|p| p.modal_constant.norm() * p.modal_constant_rel_std).sum::<f64>() / total.max(1e-300);
    let wd = w * (1.0 - zeta * zeta).sqrt();
    FittedPole {
        frequency_hz: w / TWO_PI,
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

/// Finds the groups of `poles` (any order) that are one mode with a non-exponential decay; `ring` (the hit's
/// record, when there is one) lets lines the record cannot resolve be grouped as well.
pub fn merge_nonexponential(poles: &[FittedPole], ring: Option<&RingRecord>) -> Vec<MergedMode> {
    let mut order: Vec<usize> = (0..poles.len()).collect();
    order.sort_by(|&a, &b| poles[a].frequency_hz.total_cmp(&poles[b].frequency_hz));
    let bw = |p: &FittedPole| p.damping_ratio * p.frequency_hz;
    // (members, every link unresolved by the record)
    let mut groups: Vec<(Vec<usize>, bool)> = Vec::new();
    for &i in &order {
        let link = groups.last().map(|(g, _)| {
            let j = *g.last().unwrap();
            let (pi, pj) = (&poles[i], &poles[j]);
            let spacing = pi.frequency_hz - pj.frequency_hz;
            let unresolved = ring.is_some_and(|r| {
                r.ring_time_s(0.5 * (pi.frequency_hz + pj.frequency_hz), spacing + 2.0 * (bw(pi) + bw(pj)))
                    .is_some_and(|t| spacing < 2.0 / t)
            });
            (spacing < 2.0 * (bw(pi) + bw(pj)), unresolved)
        });
        match (groups.last_mut(), link) {
            (Some((g, all_unresolved)), Some((close, unresolved))) if close || unresolved => {
                g.push(i);
                *all_unresolved &= unresolved;
            }
            _ => groups.push((vec![i], true)),
        }
    }
    let mut out = Vec::new();
    for (g, unresolved) in groups.into_iter().filter(|(g, _)| g.len() > 1) {
        let members: Vec<&FittedPole> = g.iter().map(|&i| &poles[i]).collect();
        let rise = envelope_rise(&members);
        let (frac, chi2) = perpendicular(&members);
        let one_mode =
            unresolved || am_sidebands(&members) || (rise <= RISE_MAX && frac > PERPENDICULAR_MIN && chi2 > CHI2_MIN);
        if one_mode {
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
        let m = merge_nonexponential(&poles, None);
        assert_eq!(m.len(), 1, "{m:?}");
        let p = m[0].pole;
        assert!((p.modal_constant.re - 17.85).abs() < 1e-9 && p.modal_constant.im.abs() < 1e-9, "{p:?}");
        assert!(p.frequency_hz > 1441.8 && p.frequency_hz < 1479.4, "{p:?}");
        // one mode with the summed constant and this damping peaks where the group peaks, as high
        let (w, z) = (TWO_PI * p.frequency_hz, p.damping_ratio);
        let f_peak = p.frequency_hz * (1.0 - 2.0 * z * z).sqrt();
        let group_peak = (poles[0].receptance(f_peak) + poles[1].receptance(f_peak)).norm();
        let one_mode_peak = p.modal_constant.norm() / (2.0 * z * (1.0 - z * z).sqrt() * w * w);
        assert!((one_mode_peak / group_peak - 1.0).abs() < 1e-9, "{one_mode_peak} vs {group_peak}");
    }

    #[test]
    fn mirrored_conjugate_sidebands_are_one_mode() {
        // a soft hit's dry-friction decay (sixth blind run, L/D 7.43): a strong line with sidebands 5 Hz either side
        // whose constants, turned to its phase, are near conjugates and cut it; their perpendicular part alone is
        // not significant (chi2 20 < 25) and the record rings long enough to resolve 5 Hz
        let poles = [
            pole(662.19, 0.00446, Complex64::new(-2.353, 1.884)),
            pole(667.26, 0.00686, Complex64::new(23.04, 0.620)),
            pole(672.27, 0.00438, Complex64::new(-2.048, -2.484)),
        ];
        let m = merge_nonexponential(&poles, None);
        assert_eq!(m.len(), 1, "{m:?}");
        assert_eq!(m[0].members[0], 1);
        assert!((m[0].pole.frequency_hz / 667.26 - 1.0).abs() < 0.01, "{:?}", m[0].pole);
        // the same spacing without the mirror (collinear real lines, one of the main's own sign) stays three
        let poles = [
            pole(662.19, 0.00446, Complex64::new(-3.0, 0.0)),
            pole(667.26, 0.00686, Complex64::new(23.04, 0.0)),
            pole(672.27, 0.00438, Complex64::new(3.0, 0.0)),
        ];
        assert!(merge_nonexponential(&poles, None).is_empty());
        // genuine modes at mirrored spacings with real constants of the main's sign stay three
        let poles = [
            pole(995.0, 0.003, Complex64::new(3.0, 0.0)),
            pole(1000.0, 0.003, Complex64::new(20.0, 0.0)),
            pole(1005.0, 0.003, Complex64::new(3.0, 0.0)),
        ];
        assert!(merge_nonexponential(&poles, None).is_empty());
    }

    #[test]
    fn two_real_modes_stay_two() {
        // equal real constants one bandwidth apart (e.g. the two bending planes of a bar with flats): collinear
        let poles = [pole(1000.0, 0.01, Complex64::new(10.0, 0.0)), pole(1020.0, 0.01, Complex64::new(10.0, 0.2))];
        assert!(merge_nonexponential(&poles, None).is_empty());
        // opposite signs (a housing mode veering with a bar mode), both turned 40° by an undeclared filter
        let rot = Complex64::from_polar(1.0, 0.7);
        let poles = [pole(1000.0, 0.01, rot * 10.0), pole(1030.0, 0.01, rot * -6.0)];
        assert!(merge_nonexponential(&poles, None).is_empty());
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
        assert!(merge_nonexponential(&poles, None).is_empty());
    }

    /// Acceleration of x'' + 2ζωx' + ω²x = −F sign(x') after a unit impulse (r = 20/kg) at sample `i0`, sampled at
    /// `fs` with Gaussian noise of 1e-3 of its peak; `stop_cycles` sets F so that the motion stops after about that
    /// many cycles (each cycle loses 4F/ω² of the amplitude Q0 = r/ω).
    fn friction_decay(fs: f64, n: usize, f0: f64, zeta: f64, stop_cycles: f64, seed: u64) -> (Vec<f64>, f64) {
        use rand::{RngExt, SeedableRng};
        let (r, i0, sub) = (20.0, 20usize, 16usize);
        let w = TWO_PI * f0;
        let fric = 0.25 * w * w * r / (w * stop_cycles);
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
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let noise = 1e-3 * accel.iter().fold(0.0f64, |m, a| m.max(a.abs()));
        for a in accel.iter_mut() {
            let u1: f64 = rng.random::<f64>().max(1e-300);
            let u2: f64 = rng.random::<f64>();
            *a += noise * (-2.0 * u1.ln()).sqrt() * (TWO_PI * u2).cos();
        }
        (accel, noise)
    }

    /// The poles the analysis fits to `accel` (impulse at sample 20, so the response starts there with v(0) = r).
    fn fitted_poles(accel: &[f64], noise: f64, fs: f64) -> Vec<FittedPole> {
        use super::super::modal_id::{HitSpectrum, IdentifyOptions, identify};
        use super::super::spectrum::real_fft;
        let n = accel.len();
        let mut force = vec![0.0; n];
        force[20] = fs;
        let fy = real_fft(&force, n);
        let yy = real_fft(accel, n);
        let freq: Vec<f64> = (0..fy.len()).map(|k| k as f64 * fs / n as f64).collect();
        let id = identify(
            &freq,
            &[HitSpectrum { force: fy, response: yy }],
            &vec![noise * noise * n as f64; freq.len()],
            2,
            &IdentifyOptions { false_alarm: 1e-3, max_modes: 8, band_hz: (200.0, 3000.0) },
        )
        .unwrap();
        id.modes.iter().map(|m| m.pole).collect()
    }

    /// A dry-friction decay end to end: identified as the analysis does, then merged.
    #[test]
    fn a_dry_friction_decay_is_one_mode_after_the_merge() {
        let (fs, f0, zeta) = (12_800.0, 1200.0, 0.004);
        let (accel, noise) = friction_decay(fs, 12_800, f0, zeta, 100.0, 11);
        let poles = fitted_poles(&accel, noise, fs);
        assert!(poles.len() >= 2, "a dry-friction decay is a comb of poles to the fit: {poles:?}");
        let merged = merge_nonexponential(&poles, None);
        assert_eq!(merged.len(), 1, "{poles:?}");
        assert_eq!(merged[0].members.len(), poles.len(), "{merged:?}");
        let p = merged[0].pole;
        assert!((p.frequency_hz / f0 - 1.0).abs() < 0.01, "{p:?}");
        assert!((p.modal_constant.norm() / 20.0 - 1.0).abs() < 0.15, "{p:?}");
        assert!(p.damping_ratio > zeta, "friction adds to the viscous ratio: {p:?}");
    }

    /// A decay that dry friction stops after ten cycles (a soft hit): its comb's lines lie a main lobe of the short
    /// burst apart, which only the record's ring time shows; with it they are one mode.
    #[test]
    fn a_burst_that_stops_in_ten_cycles_is_one_mode_with_its_ring_time() {
        let (fs, f0) = (12_800.0, 1200.0);
        let (accel, noise) = friction_decay(fs, 6400, f0, 0.004, 10.0, 5);
        let poles = fitted_poles(&accel, noise, fs);
        assert!(poles.len() >= 2, "{poles:?}");
        let ring = RingRecord { response: &accel, sample_rate_hz: fs, onset: 20, after_pulse: 21 };
        // it rings for about the ten cycles (8.3 ms) the friction allows
        let t = ring.ring_time_s(f0, 300.0).unwrap();
        assert!(t > 0.004 && t < 0.012, "{t}");
        let merged = merge_nonexponential(&poles, Some(&ring));
        assert_eq!(merged.len(), 1, "{poles:?} -> {merged:?}");
        assert_eq!(merged[0].members.len(), poles.len(), "{merged:?}");
        assert!((merged[0].pole.frequency_hz / f0 - 1.0).abs() < 0.03, "{merged:?}");
    }

    /// Ring time of a viscous decay: A e^(−σt) stands above 4 × the noise until ln(A / 4s)/σ; two real modes that
    /// ring that long stay two (their spacing is over 2/T).
    #[test]
    fn ring_time_of_an_exponential_decay_and_resolved_modes_stay_two() {
        use rand::{RngExt, SeedableRng};
        let (fs, n, i0) = (12_800.0, 12_800usize, 400usize);
        let (f1, f2, zeta) = (1000.0, 1030.0, 0.002);
        let sigma = zeta * TWO_PI * f1;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let s = 0.01;
        let x: Vec<f64> = (0..n)
            .map(|i| {
                let t = (i as f64 - i0 as f64) / fs;
                let signal = if i >= i0 {
                    (-sigma * t).exp() * ((TWO_PI * f1 * t).sin() + (TWO_PI * f2 * t).sin())
                } else {
                    0.0
                };
                let u1: f64 = rng.random::<f64>().max(1e-300);
                let u2: f64 = rng.random::<f64>();
                signal + s * (-2.0 * u1.ln()).sqrt() * (TWO_PI * u2).cos()
            })
            .collect();
        let ring = RingRecord { response: &x, sample_rate_hz: fs, onset: i0, after_pulse: i0 + 1 };
        // both lines in the band: the beating envelope 2e^(−σt)|cos(πΔf t)| last tops 4 × its noise near 0.45 s
        let t = ring.ring_time_s(f1, 60.0 + 4.0 * zeta * f1).unwrap();
        assert!(t > 0.2 && t < 0.6, "two unit lines at 1e-2 noise, σ = {sigma:.1}/s: {t}");
        let poles = [pole(f1, zeta, Complex64::new(10.0, 0.0)), pole(f2, zeta, Complex64::new(10.0, 0.1))];
        assert!(2.0 / t < f2 - f1);
        assert!(merge_nonexponential(&poles, Some(&ring)).is_empty());
    }

    #[test]
    fn far_apart_modes_are_not_grouped() {
        let poles = [pole(500.0, 0.01, Complex64::new(3.0, 3.0)), pole(3000.0, 0.01, Complex64::new(3.0, -3.0))];
        assert!(merge_nonexponential(&poles, None).is_empty());
    }
}
