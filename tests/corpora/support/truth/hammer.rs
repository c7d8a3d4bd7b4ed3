//! The development corpus's simulated hammer test: half-sine force pulses (one, or two for a double hit), the modal
//! response of every truth mode (up to 3× the sample rate; the anti-alias filter decides what reaches the record, and
//! what it lets through above the Nyquist frequency aliases as it would in a real DAQ), friction damping of either
//! form, the response-only chain (mounted-sensor resonance, an extra low-pass), a Butterworth anti-alias filter of
//! chosen order and corner on both channels at 8× oversampling, decimation, and then the things a real record has:
//! Gaussian noise, DC offsets, a mains tone, a saturated accelerometer.
//!
//! Per mode: q̈ + 2ζω q̇ + ω² q = Φ(hit)·F(t), response Φ(sensor)·q̈. While a pulse acts, the closed-form Duhamel
//! solution; afterwards exact free decay by a complex rotation per sample (linear damping), or an RK4 integration of
//! the mode with its friction force (micro-slip ζ = ζ₀ + γX as extra viscous damping at the current amplitude X;
//! Coulomb friction as a force −F_c·sign(q̇) regularised by tanh(q̇/v_ε), F_c = π ω² c/(2|Φ(sensor)|) so that the
//! equivalent damping is ζ₀ + c/X at sensor amplitude X).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// One truth mode as the hammer sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HammerMode {
    pub frequency_hz: f64,
    pub damping_ratio: f64,
    pub at_sensor: f64,
    pub at_impact: f64,
}

/// A force pulse.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pulse {
    pub at_s: f64,
    pub peak_n: f64,
    pub width_s: f64,
}

/// Friction damping in the sensor's displacement amplitude X.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TruthFriction {
    /// ζ = ζ₀ + γX.
    Linear { gamma_per_m: f64 },
    /// ζ = ζ₀ + c/X (dry friction, constant amplitude decrement).
    Coulomb { c_m: f64 },
}

/// Response-only measurement chain.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Chain {
    /// Mounted-sensor resonance (frequency [Hz], damping ratio).
    pub sensor_resonance: Option<(f64, f64)>,
    /// Extra Butterworth low-pass on the response (cut-off [Hz], even order 2…8).
    pub response_lowpass: Option<(f64, u32)>,
}

/// One record's acquisition.
#[derive(Debug, Clone, PartialEq)]
pub struct Acquisition {
    pub sample_rate_hz: f64,
    pub duration_s: f64,
    pub pulses: Vec<Pulse>,
    /// Butterworth anti-alias on both channels: corner [Hz], even order.
    pub anti_alias: (f64, u32),
    pub chain: Chain,
    pub friction: Option<TruthFriction>,
    pub accel_noise_std: f64,
    pub force_noise_std: f64,
    /// Mains tone on the response: frequency [Hz], amplitude [m/s²] (with a third harmonic of a third of it).
    pub hum: Option<(f64, f64)>,
    pub dc: (f64, f64),
    /// The accelerometer saturates at ± this value [m/s²] (from the hit on, for the given time [s]).
    pub clip: Option<(f64, f64)>,
    pub seed: u64,
}

#[derive(Clone, Copy)]
struct C(f64, f64);
impl C {
    fn mul(self, o: C) -> C {
        C(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
    fn div(self, o: C) -> C {
        let d = o.0 * o.0 + o.1 * o.1;
        C((self.0 * o.0 + self.1 * o.1) / d, (self.1 * o.0 - self.0 * o.1) / d)
    }
    fn exp(self) -> C {
        let e = self.0.exp();
        C(e * self.1.cos(), e * self.1.sin())
    }
    fn sub(self, o: C) -> C {
        C(self.0 - o.0, self.1 - o.1)
    }
}

/// ∫₀ᵀ sin(Ω τ) e^{−s τ} dτ.
fn pulse_integral(om: f64, s: C, t: f64) -> C {
    let a = C(-s.0, om - s.1);
    let b = C(-s.0, -om - s.1);
    let ia = C(a.0 * t, a.1 * t).exp().sub(C(1.0, 0.0)).div(a);
    let ib = C(b.0 * t, b.1 * t).exp().sub(C(1.0, 0.0)).div(b);
    let d = ia.sub(ib);
    C(d.1 / 2.0, -d.0 / 2.0)
}

/// (q, q̇, q̈) of a unit-modal-mass oscillator under F0 sin(πt/T) on [0, T], at time t ≥ 0.
pub fn linear_state(wn: f64, zeta: f64, f0: f64, tp: f64, t: f64) -> (f64, f64, f64) {
    if t <= 0.0 {
        return (0.0, 0.0, 0.0);
    }
    let sigma = zeta * wn;
    let wd = wn * (1.0 - zeta * zeta).sqrt();
    let s = C(-sigma, wd);
    let om = PI / tp;
    let i = pulse_integral(om, s, t.min(tp));
    let est = C(s.0 * t, s.1 * t).exp();
    let base = est.mul(i);
    let q = f0 / wd * base.1;
    let qd = f0 / wd * s.mul(base).1;
    let force = if t < tp { f0 * (om * t).sin() } else { 0.0 };
    let qdd = force + f0 / wd * s.mul(s).mul(base).1;
    (q, qd, qdd)
}

fn biquad(x: &mut [f64], b: [f64; 3], a: [f64; 2]) {
    let (mut x1, mut x2, mut y1, mut y2) = (0.0, 0.0, 0.0, 0.0);
    for v in x.iter_mut() {
        let x0 = *v;
        let y0 = b[0] * x0 + b[1] * x1 + b[2] * x2 - a[0] * y1 - a[1] * y2;
        x2 = x1;
        x1 = x0;
        y2 = y1;
        y1 = y0;
        *v = y0;
    }
}

/// Bilinear (pre-warped) second-order low-pass section with quality factor q.
fn lowpass_section(x: &mut [f64], fc: f64, q: f64, fs: f64) {
    let k = (PI * fc / fs).tan();
    let norm = 1.0 / (1.0 + k / q + k * k);
    let b0 = k * k * norm;
    biquad(x, [b0, 2.0 * b0, b0], [2.0 * (k * k - 1.0) * norm, (1.0 - k / q + k * k) * norm]);
}

/// Butterworth low-pass of even order as cascaded sections.
pub fn butterworth(x: &mut [f64], fc: f64, order: u32, fs: f64) {
    let n = order.max(2) / 2 * 2;
    for k in 0..n / 2 {
        let theta = PI * (2 * k + 1) as f64 / (2 * n) as f64;
        lowpass_section(x, fc, 1.0 / (2.0 * theta.cos()), fs);
    }
}

/// Mounted resonance: unit gain at DC, resonance at fr with damping ζ (H = 1 / (1 − r² + 2iζr)).
fn resonance(x: &mut [f64], fr: f64, zeta: f64, fs: f64) {
    lowpass_section(x, fr, 1.0 / (2.0 * zeta), fs);
}

pub fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

/// Displacement amplitude of `mode` at the sensor just after a pulse of `peak_n` and `width_s` [m] (linear response).
pub fn initial_displacement_amplitude(mode: &HammerMode, peak_n: f64, width_s: f64) -> f64 {
    let wn = 2.0 * PI * mode.frequency_hz;
    let z = mode.damping_ratio;
    let wd = wn * (1.0 - z * z).sqrt();
    let (q, qd, _) = linear_state(wn, z, peak_n * mode.at_impact, width_s, width_s);
    mode.at_sensor.abs() * q.hypot((qd + z * wn * q) / wd)
}

/// One mode's acceleration at the sensor on the fine grid (`fs_hi`, `n_hi` samples).
fn mode_response(m: &HammerMode, acq: &Acquisition, fs_hi: f64, n_hi: usize, out: &mut [f64]) {
    let wn = 2.0 * PI * m.frequency_hz;
    let z0 = m.damping_ratio;
    let wd = wn * (1.0 - z0 * z0).sqrt();
    let sigma = z0 * wn;
    let h = 1.0 / fs_hi;
    let t_end = acq.pulses.iter().map(|p| p.at_s + p.width_s).fold(0.0, f64::max);
    let t_cap = t_end + 40.0 / sigma.max(1e-9);
    let state = |t: f64| -> (f64, f64, f64) {
        let mut s = (0.0, 0.0, 0.0);
        for p in &acq.pulses {
            let (q, qd, qdd) = linear_state(wn, z0, p.peak_n * m.at_impact, p.width_s, t - p.at_s);
            s = (s.0 + q, s.1 + qd, s.2 + qdd);
        }
        s
    };
    let i_end = ((t_end * fs_hi).ceil() as usize).min(n_hi);
    for (i, o) in out.iter_mut().enumerate().take(i_end) {
        *o += m.at_sensor * state(i as f64 * h).2;
    }
    if i_end >= n_hi {
        return;
    }
    let t0 = i_end as f64 * h;
    let (mut q, mut qd, _) = state(t0);
    match acq.friction {
        None => {
            // exact free decay: z_n = (q − i(q̇ + σq)/ω_d) e^{(−σ + iω_d) n h}
            let (c, s) = (q, (qd + sigma * q) / wd);
            let mut zr = C(c, -s);
            let rot = C(-sigma * h, wd * h).exp();
            let lam = C(-sigma, wd);
            let lam2 = lam.mul(lam);
            for (i, o) in out.iter_mut().enumerate().skip(i_end) {
                let t = i as f64 * h;
                if t > t_cap {
                    break;
                }
                *o += m.at_sensor * zr.mul(lam2).0;
                zr = zr.mul(rot);
            }
        }
        Some(fr) => {
            let phi_s = m.at_sensor.abs().max(1e-300);
            let v_eps = 1e-6 * (qd.abs() + wn * q.abs()).max(1e-300);
            let accel = |q: f64, qd: f64| -> f64 {
                match fr {
                    TruthFriction::Linear { gamma_per_m } => {
                        let x = phi_s * q.hypot(qd / wn);
                        -2.0 * (z0 + gamma_per_m * x) * wn * qd - wn * wn * q
                    }
                    TruthFriction::Coulomb { c_m } => {
                        let fc = PI * wn * wn * c_m / (2.0 * phi_s);
                        -2.0 * z0 * wn * qd - wn * wn * q - fc * (qd / v_eps).tanh()
                    }
                }
            };
            for (i, o) in out.iter_mut().enumerate().skip(i_end) {
                if i as f64 * h > t_cap {
                    break;
                }
                *o += m.at_sensor * accel(q, qd);
                // RK4 step of (q, q̇)
                let (k1q, k1v) = (qd, accel(q, qd));
                let (k2q, k2v) = (qd + 0.5 * h * k1v, accel(q + 0.5 * h * k1q, qd + 0.5 * h * k1v));
                let (k3q, k3v) = (qd + 0.5 * h * k2v, accel(q + 0.5 * h * k2q, qd + 0.5 * h * k2v));
                let (k4q, k4v) = (qd + h * k3v, accel(q + h * k3q, qd + h * k3v));
                q += h / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q);
                qd += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            }
        }
    }
}

/// Simulate one record: (force [N], acceleration at the sensor [m/s²]) at `acq.sample_rate_hz`.
pub fn simulate(modes: &[HammerMode], acq: &Acquisition) -> (Vec<f64>, Vec<f64>) {
    const OVER: usize = 8;
    let fs = acq.sample_rate_hz;
    let fs_hi = fs * OVER as f64;
    let n = (acq.duration_s * fs).round() as usize;
    let n_hi = n * OVER;
    let mut force = vec![0.0; n_hi];
    let mut accel = vec![0.0; n_hi];
    for (i, f) in force.iter_mut().enumerate() {
        let t = i as f64 / fs_hi;
        for p in &acq.pulses {
            let tau = t - p.at_s;
            if (0.0..p.width_s).contains(&tau) {
                *f += p.peak_n * (PI * tau / p.width_s).sin();
            }
        }
    }
    for m in modes.iter().filter(|m| m.frequency_hz < 3.0 * fs) {
        mode_response(m, acq, fs_hi, n_hi, &mut accel);
    }
    if let Some((fr, z)) = acq.chain.sensor_resonance {
        resonance(&mut accel, fr, z, fs_hi);
    }
    if let Some((fc, order)) = acq.chain.response_lowpass {
        butterworth(&mut accel, fc, order, fs_hi);
    }
    butterworth(&mut force, acq.anti_alias.0, acq.anti_alias.1, fs_hi);
    butterworth(&mut accel, acq.anti_alias.0, acq.anti_alias.1, fs_hi);
    let mut rng = ChaCha8Rng::seed_from_u64(acq.seed);
    let phase: f64 = 2.0 * PI * rng.random::<f64>();
    let mut f: Vec<f64> =
        (0..n).map(|i| force[i * OVER] + acq.dc.0 + acq.force_noise_std * gaussian(&mut rng)).collect();
    let mut a: Vec<f64> = (0..n)
        .map(|i| {
            let t = i as f64 / fs;
            let hum = acq.hum.map_or(0.0, |(fh, ah)| {
                ah * (2.0 * PI * fh * t + phase).sin() + ah / 3.0 * (2.0 * PI * 3.0 * fh * t + 2.0 * phase).sin()
            });
            accel[i * OVER] + acq.dc.1 + hum + acq.accel_noise_std * gaussian(&mut rng)
        })
        .collect();
    if let Some((level, dur)) = acq.clip {
        let t0 = acq.pulses.first().map_or(0.0, |p| p.at_s);
        for (i, v) in a.iter_mut().enumerate() {
            let t = i as f64 / fs;
            if t >= t0 && t < t0 + dur {
                *v = v.clamp(acq.dc.1 - level, acq.dc.1 + level);
            }
        }
    }
    f.shrink_to_fit();
    (f, a)
}

/// Peak |acceleration| of a noise-free single-pulse response (what the SNR is set against).
pub fn clean_peak(modes: &[HammerMode], acq: &Acquisition) -> f64 {
    let clean = Acquisition {
        accel_noise_std: 0.0,
        force_noise_std: 0.0,
        hum: None,
        dc: (0.0, 0.0),
        clip: None,
        duration_s: acq.duration_s.min(0.2),
        ..acq.clone()
    };
    let (_, a) = simulate(modes, &clean);
    a.iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_form_matches_numerical_duhamel() {
        let (wn, z, f0, tp): (f64, f64, f64, f64) = (2.0 * PI * 900.0, 0.01, 3.0, 2e-4);
        let wd = wn * (1.0 - z * z).sqrt();
        for &t in &[1e-4, 2e-4, 1.3e-3] {
            let (q, _, _) = linear_state(wn, z, f0, tp, t);
            let n = 20_000;
            let upper = t.min(tp);
            let h = upper / n as f64;
            let mut acc = 0.0;
            for k in 0..=n {
                let tau = k as f64 * h;
                let w = if k == 0 || k == n { 0.5 } else { 1.0 };
                let g = (-z * wn * (t - tau)).exp() * (wd * (t - tau)).sin() / wd;
                acc += w * f0 * (PI * tau / tp).sin() * g * h;
            }
            assert!((q - acc).abs() < 1e-6 * acc.abs().max(1e-12), "t={t}: {q} vs {acc}");
        }
    }
}
