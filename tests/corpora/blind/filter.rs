//! Analog low-pass filters of the measurement chain and their simulation.
//!
//! Method (stated as the brief asks): the continuous signal is evaluated on an oversampled grid (M ≥ 8 times the
//! record's sample rate), each analog filter is turned into a cascade of biquads by the bilinear transform with the
//! characteristic frequency pre-warped (corner for low-passes, resonance for the sensor), the cascade runs over the
//! fine grid, and every M-th sample is kept.

use super::dmath as dm;
use nalgebra::Complex;
use std::f64::consts::PI;

type C64 = Complex<f64>;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Family {
    Butterworth,
    Bessel,
}

impl Family {
    pub fn name(self) -> &'static str {
        match self {
            Family::Butterworth => "butterworth",
            Family::Bessel => "bessel",
        }
    }
}

/// An analog low-pass of `order` with its −3 dB corner at `corner_hz` [Hz] (Bessel: magnitude-normalised).
#[derive(Clone, Copy, Debug)]
pub struct Lowpass {
    pub family: Family,
    pub order: usize,
    pub corner_hz: f64,
}

/// One analog section with unit DC gain: first order ω0/(s + ω0) or second order ω0²/(s² + a1 s + ω0²).
#[derive(Clone, Copy, Debug)]
pub enum Section {
    First { w0: f64 },
    Second { w0: f64, a1: f64 },
}

impl Section {
    /// Analog transfer at s = iω.
    pub fn at(&self, w: f64) -> C64 {
        let s = C64::new(0.0, w);
        match *self {
            Section::First { w0 } => C64::new(w0, 0.0) / (s + w0),
            Section::Second { w0, a1 } => C64::new(w0 * w0, 0.0) / (s * s + s * a1 + w0 * w0),
        }
    }

    /// Poles [rad/s] of the section (both of a pair).
    pub fn poles(&self) -> Vec<C64> {
        match *self {
            Section::First { w0 } => vec![C64::new(-w0, 0.0)],
            Section::Second { w0, a1 } => {
                let disc = a1 * a1 - 4.0 * w0 * w0;
                let d = if disc >= 0.0 { C64::new(disc.sqrt(), 0.0) } else { C64::new(0.0, (-disc).sqrt()) };
                vec![(-d - a1) * 0.5, (d - a1) * 0.5]
            }
        }
    }

    fn scaled(&self, f: f64) -> Section {
        match *self {
            Section::First { w0 } => Section::First { w0: w0 * f },
            Section::Second { w0, a1 } => Section::Second { w0: w0 * f, a1: a1 * f },
        }
    }
}

/// Normalised poles (−3 dB at 1 rad/s), left half plane, one of each conjugate pair plus the real one.
fn unit_poles(family: Family, n: usize) -> Vec<C64> {
    match family {
        Family::Butterworth => (1..=n)
            .map(|k| dm::polar(1.0, PI * (2 * k + n - 1) as f64 / (2 * n) as f64))
            .filter(|p| p.im >= -1e-12)
            .collect(),
        Family::Bessel => {
            // reverse Bessel polynomial θ_n(s) = Σ a_k s^k, a_k = (2n−k)! / (2^(n−k) k! (n−k)!)
            let fact = |m: usize| (1..=m).fold(1.0, |a, b| a * b as f64);
            let a: Vec<f64> =
                (0..=n).map(|k| fact(2 * n - k) / (dm::powi(2.0, (n - k) as u32) * fact(k) * fact(n - k))).collect();
            let roots = durand_kerner(&a);
            // magnitude normalisation: |θ(0)/θ(iω)| = 1/√2 at ω3
            let mag = |w: f64| {
                let s = C64::new(0.0, w);
                let mut v = C64::new(0.0, 0.0);
                for c in a.iter().rev() {
                    v = v * s + c;
                }
                a[0] / dm::cabs(v)
            };
            let (mut lo, mut hi): (f64, f64) = (1e-3, 1e3);
            for _ in 0..200 {
                let mid = (lo * hi).sqrt();
                if mag(mid) > std::f64::consts::FRAC_1_SQRT_2 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let w3 = (lo * hi).sqrt();
            roots.into_iter().filter(|p| p.im >= -1e-9).map(|p| p / w3).collect()
        }
    }
}

/// All roots of Σ a_k s^k (a_n ≠ 0) by the Durand–Kerner iteration (fine for the low orders used here).
fn durand_kerner(a: &[f64]) -> Vec<C64> {
    let n = a.len() - 1;
    let lead = a[n];
    let eval = |s: C64| {
        let mut v = C64::new(0.0, 0.0);
        for c in a.iter().rev() {
            v = v * s + c / lead;
        }
        v
    };
    let mut r: Vec<C64> = (0..n).map(|k| dm::polar(1.5, 0.4 + 2.0 * PI * k as f64 / n as f64)).collect();
    for _ in 0..500 {
        let mut delta: f64 = 0.0;
        for i in 0..n {
            let mut den = C64::new(1.0, 0.0);
            for j in 0..n {
                if i != j {
                    den *= r[i] - r[j];
                }
            }
            let d = eval(r[i]) / den;
            r[i] -= d;
            delta = delta.max(dm::cabs(d));
        }
        if delta < 1e-15 {
            break;
        }
    }
    r
}

impl Lowpass {
    /// Analog sections with the corner at `corner_hz`.
    pub fn sections(&self) -> Vec<Section> {
        let wc = 2.0 * PI * self.corner_hz;
        unit_poles(self.family, self.order)
            .into_iter()
            .map(|p| {
                if p.im.abs() < 1e-9 {
                    Section::First { w0: -p.re * wc }
                } else {
                    Section::Second { w0: dm::cabs(p) * wc, a1: -2.0 * p.re * wc }
                }
            })
            .collect()
    }

    /// Analog transfer at frequency f [Hz].
    pub fn at(&self, f: f64) -> C64 {
        self.sections().iter().map(|s| s.at(2.0 * PI * f)).product()
    }

    /// Bilinear cascade for a grid of rate `rate` [Hz], corner pre-warped.
    pub fn digital(&self, rate: f64) -> Cascade {
        let warp = prewarp(self.corner_hz, rate);
        Cascade::bilinear(&self.sections().iter().map(|s| s.scaled(warp)).collect::<Vec<_>>(), rate)
    }
}

/// Ratio K·tan(ωT/2)/ω that maps an analog frequency so that the bilinear transform puts it back at `f`.
fn prewarp(f: f64, rate: f64) -> f64 {
    let w = 2.0 * PI * f;
    2.0 * rate * dm::tan(w / (2.0 * rate)) / w
}

/// The accelerometer's mounted resonance ω_s²/(s² + 2ζ_s ω_s s + ω_s²), i.e. 1/(1 − r² + 2iζ_s r).
#[derive(Clone, Copy, Debug)]
pub struct Resonance {
    pub f_hz: f64,
    pub zeta: f64,
}

impl Resonance {
    pub fn section(&self) -> Section {
        let w = 2.0 * PI * self.f_hz;
        Section::Second { w0: w, a1: 2.0 * self.zeta * w }
    }
    pub fn at(&self, f: f64) -> C64 {
        self.section().at(2.0 * PI * f)
    }
    pub fn digital(&self, rate: f64) -> Cascade {
        Cascade::bilinear(&[self.section().scaled(prewarp(self.f_hz, rate))], rate)
    }
}

/// A cascade of digital biquads b(z)/a(z) in transposed direct form II.
pub struct Cascade {
    sec: Vec<[f64; 5]>,
}

impl Cascade {
    fn bilinear(sections: &[Section], rate: f64) -> Cascade {
        let k = 2.0 * rate;
        let sec = sections
            .iter()
            .map(|s| match *s {
                Section::First { w0 } => {
                    let d0 = k + w0;
                    [w0 / d0, w0 / d0, 0.0, (w0 - k) / d0, 0.0]
                }
                Section::Second { w0, a1 } => {
                    let a0 = w0 * w0;
                    let d0 = k * k + a1 * k + a0;
                    let d1 = 2.0 * (a0 - k * k);
                    let d2 = k * k - a1 * k + a0;
                    [a0 / d0, 2.0 * a0 / d0, a0 / d0, d1 / d0, d2 / d0]
                }
            })
            .collect();
        Cascade { sec }
    }

    /// Filter `x` in place (zero initial state).
    pub fn run(&self, x: &mut [f64]) {
        let mut st = vec![[0.0; 2]; self.sec.len()];
        for v in x.iter_mut() {
            *v = self.step(&mut st, *v);
        }
    }

    /// Filter two channels in place with the same cascade (one pass: independent recursions overlap).
    pub fn run2(&self, x: &mut [f64], y: &mut [f64]) {
        let mut sx = vec![[0.0; 2]; self.sec.len()];
        let mut sy = vec![[0.0; 2]; self.sec.len()];
        for (a, b) in x.iter_mut().zip(y.iter_mut()) {
            *a = self.step(&mut sx, *a);
            *b = self.step(&mut sy, *b);
        }
    }

    /// One sample through all sections (transposed direct form II).
    #[inline(always)]
    fn step(&self, st: &mut [[f64; 2]], mut v: f64) -> f64 {
        for (c, s) in self.sec.iter().zip(st.iter_mut()) {
            let [b0, b1, b2, a1, a2] = *c;
            let y = b0 * v + s[0];
            s[0] = b1 * v - a1 * y + s[1];
            s[1] = b2 * v - a2 * y;
            // flush decaying states before they turn subnormal (far below any signal; subnormals are ~100× slower)
            if s[0].abs() < 1e-200 && s[1].abs() < 1e-200 {
                *s = [0.0; 2];
            }
            v = y;
        }
        v
    }
}
