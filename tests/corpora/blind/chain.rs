//! The measurement chain: sample rate, record length, anti-alias filter, noise, mains, ADC; and the synthesis of
//! one sampled record from the modal model.

use super::dmath as dm;
use super::filter::{Family, Lowpass, Resonance};
use super::response::{ModeDyn, Pulse, accel_terms, acceleration, filtered, force_terms};
use super::rnd::Rnd;
use nalgebra::Complex;
use std::f64::consts::PI;

type C64 = Complex<f64>;

pub const RATES: [f64; 10] = [6400.0, 8192.0, 10240.0, 12800.0, 16384.0, 20480.0, 25600.0, 32768.0, 51200.0, 102400.0];

/// Mains pick-up on the acceleration: fundamental [Hz], its level above the noise RMS [dB], 3rd-harmonic ratio.
#[derive(Clone, Copy, Debug)]
pub struct Mains {
    pub f: f64,
    pub level_db: f64,
    pub third: f64,
}

/// One set's measurement chain.
#[derive(Clone, Debug)]
pub struct Chain {
    /// sample rate [Hz], samples per record
    pub fs: f64,
    pub n: usize,
    pub anti_alias: Lowpass,
    /// time of the hit after the record start [s]
    pub pretrigger: f64,
    /// accelerometer 10–30 mm and hammer 0–3 mm behind the tip [m]
    pub sensor_from_tip: f64,
    pub hammer_from_tip: f64,
    /// force noise RMS [N]
    pub force_noise: f64,
    pub mains: Option<Mains>,
    /// 16-bit ADC ranges as multiples of the channel peak (force, acceleration)
    pub adc: Option<(f64, f64)>,
    /// pulse shape sin^1.5 (else half-sine) and nominal duration [s]
    pub hertz: bool,
    pub tau: f64,
}

impl Chain {
    pub fn draw(r: &mut Rnd) -> Chain {
        let fs = RATES[r.index(RATES.len())];
        let n = loop {
            let t = r.log_uniform(0.25, 4.0);
            if fs * t <= 262144.0 {
                break (fs * t).round() as usize;
            }
        };
        // a corner set to 10 Hz, positions to 0.5 mm, the pre-trigger to 0.1 ms: what a rig's user writes down
        let round = |x: f64, q: f64| (x / q).round() * q;
        let anti_alias = if r.chance(0.5) {
            let corner_hz = round(r.uniform(0.30, 0.45) * fs, 10.0);
            Lowpass { family: Family::Butterworth, order: 4 + r.index(5), corner_hz }
        } else {
            let corner_hz = round(r.uniform(0.30, 0.45) * fs, 10.0);
            Lowpass { family: Family::Bessel, order: 4 + r.index(3), corner_hz }
        };
        let pretrigger = round(r.uniform(2.0, 50.0), 0.1) / 1000.0;
        let sensor_from_tip = round(r.uniform(10.0, 30.0), 0.5) / 1000.0;
        let hammer_from_tip = round(r.uniform(0.0, 3.0), 0.5) / 1000.0;
        let force_noise = r.log_uniform(0.002, 0.02);
        let mains = r.chance(0.3).then(|| Mains {
            f: if r.chance(0.5) { 50.0 } else { 60.0 },
            level_db: r.uniform(15.0, 25.0),
            third: r.uniform(0.1, 0.6),
        });
        let adc = r.chance(0.2).then(|| (r.uniform(1.5, 4.0), r.uniform(1.5, 4.0)));
        let hertz = r.chance(0.5);
        let tau = r.uniform(1.0e-4, 5.0e-4);
        Chain { fs, n, anti_alias, pretrigger, sensor_from_tip, hammer_from_tip, force_noise, mains, adc, hertz, tau }
    }

    /// Oversampling factor M (power of two, ≥ 8, grid ≥ ~100 kHz where the record is short enough).
    pub fn oversample(&self) -> usize {
        let mut m = 8;
        while (m as f64) * self.fs < 1.0e5 && 2 * m * self.n <= (1 << 21) {
            m *= 2;
        }
        m
    }

    pub fn record_length(&self) -> f64 {
        self.n as f64 / self.fs
    }
}

/// Undeclared response-channel dynamics (chain effects).
#[derive(Clone, Copy, Debug, Default)]
pub struct Extras {
    pub resonance: Option<Resonance>,
    pub extra: Option<Lowpass>,
}

/// All analog poles [rad/s] of the force channel and of the response channel.
fn chain_poles(chain: &Chain, x: &Extras) -> (Vec<C64>, Vec<C64>) {
    let f: Vec<C64> = chain.anti_alias.sections().iter().flat_map(|s| s.poles()).collect();
    let mut a = f.clone();
    if let Some(r) = x.resonance {
        a.extend(r.section().poles());
    }
    if let Some(l) = x.extra {
        a.extend(l.sections().iter().flat_map(|s| s.poles()));
    }
    (f, a)
}

/// Clean sampled channels (force [N], acceleration [m/s²]) after the analog chain, no noise.
///
/// Linear modes: the exact pole–residue evaluation at the sample instants (`response::filtered`). With dry
/// friction (nonlinear modes): the continuous response on a grid M ≥ 8 times finer, the analog filters as
/// bilinear-transformed (pre-warped) biquads over it, then every M-th sample — both channels the same way.
pub fn clean_record(chain: &Chain, modes: &[ModeDyn], pulses: &[Pulse], x: &Extras) -> (Vec<f64>, Vec<f64>) {
    if modes.iter().all(|m| m.friction == 0.0) {
        let (qf, qa) = chain_poles(chain, x);
        let dt = 1.0 / chain.fs;
        return (
            filtered(&force_terms(&qf), pulses, dt, chain.n),
            filtered(&accel_terms(modes, &qa), pulses, dt, chain.n),
        );
    }
    let m = chain.oversample();
    let rate = chain.fs * m as f64;
    let dt = 1.0 / rate;
    let n_pts = (chain.n - 1) * m + 1;
    let mut acc = acceleration(modes, pulses, dt, n_pts);
    let mut force: Vec<f64> = (0..n_pts).map(|i| pulses.iter().map(|p| p.force(i as f64 * dt)).sum()).collect();
    chain.anti_alias.digital(rate).run2(&mut force, &mut acc);
    if let Some(res) = x.resonance {
        res.digital(rate).run(&mut acc);
    }
    if let Some(lp) = x.extra {
        lp.digital(rate).run(&mut acc);
    }
    let keep = |v: Vec<f64>| v.into_iter().step_by(m).collect::<Vec<f64>>();
    (keep(force), keep(acc))
}

/// Noise levels of one configuration (fixed by its first hit).
#[derive(Clone, Copy, Debug)]
pub struct ConfigNoise {
    pub snr_db: f64,
    /// accelerometer noise RMS [m/s²]
    pub accel_rms: f64,
    /// ADC full ranges (force [N], acceleration [m/s²]) when quantised
    pub range: Option<(f64, f64)>,
    /// DC offsets (force [N], acceleration [m/s²]) of this configuration's channels
    pub dc: (f64, f64),
}

pub fn peak(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |a: f64, b| a.max(b.abs()))
}

impl ConfigNoise {
    pub fn draw(chain: &Chain, first_force: &[f64], first_acc: &[f64], r: &mut Rnd) -> ConfigNoise {
        let snr_db = r.uniform(35.0, 60.0);
        let pa = peak(first_acc);
        let accel_rms = pa * dm::pow(10.0, -snr_db / 20.0);
        let dc = (r.uniform(-0.3, 0.3), pa * r.uniform(-0.02, 0.02));
        let range = chain.adc.map(|(rf, ra)| (rf * (peak(first_force) + dc.0.abs()), ra * (pa + dc.1.abs())));
        ConfigNoise { snr_db, accel_rms, range, dc }
    }
}

/// Clip window of a saturating accelerometer: (level as a fraction of the clean peak, duration [s]).
#[derive(Clone, Copy, Debug)]
pub struct Saturation {
    pub frac: f64,
    pub window: f64,
}

/// Add what the real chain adds, in the order it happens: saturation, noise, mains, DC offsets, ADC.
pub fn finish(
    chain: &Chain,
    noise: &ConfigNoise,
    sat: Option<Saturation>,
    force: &mut [f64],
    acc: &mut [f64],
    r: &mut Rnd,
) {
    if let Some(s) = sat {
        let lim = s.frac * peak(acc);
        let i0 = (chain.pretrigger * chain.fs) as usize;
        let i1 = (((chain.pretrigger + s.window) * chain.fs) as usize).min(acc.len());
        for v in &mut acc[i0..i1] {
            *v = v.clamp(-lim, lim);
        }
    }
    let mains = chain.mains.map(|mn| {
        let a1 = noise.accel_rms * dm::pow(10.0, mn.level_db / 20.0) * 2f64.sqrt();
        (mn.f, a1, mn.third * a1, r.uniform(0.0, 2.0 * PI), r.uniform(0.0, 2.0 * PI))
    });
    for (i, (f, a)) in force.iter_mut().zip(acc.iter_mut()).enumerate() {
        let t = i as f64 / chain.fs;
        *f += chain.force_noise * r.normal() + noise.dc.0;
        *a += noise.accel_rms * r.normal() + noise.dc.1;
        if let Some((fm, a1, a3, p1, p3)) = mains {
            *a += a1 * dm::sin(2.0 * PI * fm * t + p1) + a3 * dm::sin(6.0 * PI * fm * t + p3);
        }
    }
    if let Some((rf, ra)) = noise.range {
        quantise(force, rf);
        quantise(acc, ra);
    }
}

/// 16-bit ADC of full range ±r: round to the LSB 2r/65536 and clip to the codes −32768…32767.
fn quantise(x: &mut [f64], r: f64) {
    let lsb = 2.0 * r / 65536.0;
    for v in x.iter_mut() {
        *v = (*v / lsb).round().clamp(-32768.0, 32767.0) * lsb;
    }
}
