//! The measurement chain a user can declare for a recording: an analog low-pass (anti-alias or signal-conditioner
//! filter) with its corner, order, type and the channels it acts on, and a known sensor mass.
//!
//! Why it matters: H1 = Y/F is a ratio, so a filter that acts on **both** channels cancels in it exactly and must
//! never be "found" as missing physics; a filter on one channel only distorts H1 by its complex response
//! `G(iω)`, which the analysis divides out when it is declared. The responses are the analog prototypes
//! (Butterworth: maximally flat; Bessel: maximally flat group delay, normalised to −3 dB at the corner), evaluated
//! exactly from their poles/polynomials.

use rustfft::num_complex::Complex64;

use super::error::SignalError;

/// Analog low-pass family.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FilterKind {
    Butterworth,
    Bessel,
}

/// Which channels a declared filter acts on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FilterChannels {
    Both,
    Response,
    Force,
}

/// A declared analog low-pass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lowpass {
    /// −3 dB corner [Hz].
    pub corner_hz: f64,
    /// Order 1…10.
    pub order: u32,
    pub kind: FilterKind,
    pub channels: FilterChannels,
}

impl Lowpass {
    /// Validated constructor; `field` names the filter in errors.
    pub fn new(corner_hz: f64, order: u32, kind: FilterKind, channels: FilterChannels) -> Result<Self, SignalError> {
        if !(corner_hz.is_finite() && corner_hz > 0.0) {
            return Err(SignalError::InvalidParameter {
                name: "lowpass.corner_hz",
                value: corner_hz,
                expected: "must be finite and > 0",
            });
        }
        if !(1..=10).contains(&order) {
            return Err(SignalError::InvalidParameter {
                name: "lowpass.order",
                value: order as f64,
                expected: "must be 1…10",
            });
        }
        Ok(Self { corner_hz, order, kind, channels })
    }

    /// Complex response G(i 2π f) (1 at DC).
    pub fn response(&self, frequency_hz: f64) -> Complex64 {
        let x = frequency_hz / self.corner_hz;
        match self.kind {
            FilterKind::Butterworth => butterworth(self.order, x),
            FilterKind::Bessel => {
                let w0 = bessel_corner(self.order);
                bessel(self.order, x * w0)
            }
        }
    }
}

/// Normalised Butterworth response at s = i x (corner 1 rad/s): Π 1/(s − p_k), poles on the unit circle.
fn butterworth(n: u32, x: f64) -> Complex64 {
    let s = Complex64::new(0.0, x);
    let mut g = Complex64::new(1.0, 0.0);
    for k in 0..n {
        let th = std::f64::consts::PI * (2.0 * k as f64 + n as f64 + 1.0) / (2.0 * n as f64);
        let p = Complex64::new(th.cos(), th.sin());
        g *= -p / (s - p);
    }
    g
}

/// Reverse Bessel polynomial θ_n(s) coefficients, a_k = (2n−k)! / (2^{n−k} k! (n−k)!).
fn bessel_coefficients(n: u32) -> Vec<f64> {
    let fact = |m: u32| (1..=m).fold(1.0f64, |a, b| a * b as f64);
    (0..=n).map(|k| fact(2 * n - k) / (2f64.powi((n - k) as i32) * fact(k) * fact(n - k))).collect()
}

/// Bessel response θ_n(0)/θ_n(s) at s = i w (delay-normalised prototype).
fn bessel(n: u32, w: f64) -> Complex64 {
    let a = bessel_coefficients(n);
    let s = Complex64::new(0.0, w);
    let mut p = Complex64::new(0.0, 0.0);
    for c in a.iter().rev() {
        p = p * s + c;
    }
    a[0] / p
}

/// Frequency (in the delay-normalised prototype's units) where |θ_n(0)/θ_n(iw)| = 1/√2.
fn bessel_corner(n: u32) -> f64 {
    let target = std::f64::consts::FRAC_1_SQRT_2;
    let (mut lo, mut hi) = (1e-3, 100.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if bessel(n, mid).norm() > target { lo = mid } else { hi = mid }
    }
    0.5 * (lo + hi)
}

/// What the user knows about the measurement chain of one recording.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MeasurementChain {
    pub lowpass: Option<Lowpass>,
    /// Mass of the sensor at its position [kg], part of the structure the model must carry.
    pub sensor_mass_kg: Option<f64>,
}

impl MeasurementChain {
    /// The factor by which the declared chain multiplies H1 = Y/F at `frequency_hz` (1 when a filter acts on both
    /// channels or none is declared).
    pub fn h1_factor(&self, frequency_hz: f64) -> Complex64 {
        match self.lowpass {
            Some(lp) => match lp.channels {
                FilterChannels::Both => Complex64::new(1.0, 0.0),
                FilterChannels::Response => lp.response(frequency_hz),
                FilterChannels::Force => 1.0 / lp.response(frequency_hz),
            },
            None => Complex64::new(1.0, 0.0),
        }
    }

    /// The response channel's own attenuation |G| at `frequency_hz` (the filter acts on it: both or response).
    pub fn response_gain(&self, frequency_hz: f64) -> f64 {
        match self.lowpass {
            Some(lp) if lp.channels != FilterChannels::Force => lp.response(frequency_hz).norm(),
            _ => 1.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corners_are_minus_3_db_and_orders_roll_off() {
        for kind in [FilterKind::Butterworth, FilterKind::Bessel] {
            for n in 1..=8 {
                let lp = Lowpass::new(1000.0, n, kind, FilterChannels::Both).unwrap();
                assert!((lp.response(1000.0).norm() - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-9, "{kind:?} {n}");
                assert!((lp.response(1e-3).norm() - 1.0).abs() < 1e-9);
            }
        }
        // Butterworth magnitude 1/sqrt(1 + x^2n)
        let lp = Lowpass::new(4500.0, 8, FilterKind::Butterworth, FilterChannels::Both).unwrap();
        let x: f64 = 4755.35 / 4500.0;
        assert!((lp.response(4755.35).norm() - 1.0 / (1.0 + x.powi(16)).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn bessel_order_2_is_the_known_polynomial() {
        // θ_2(s) = s² + 3s + 3
        assert_eq!(bessel_coefficients(2), vec![3.0, 3.0, 1.0]);
        assert_eq!(bessel_coefficients(3), vec![15.0, 15.0, 6.0, 1.0]);
    }

    #[test]
    fn a_filter_on_both_channels_cancels_in_h1() {
        let c = MeasurementChain {
            lowpass: Some(Lowpass::new(4500.0, 8, FilterKind::Butterworth, FilterChannels::Both).unwrap()),
            sensor_mass_kg: None,
        };
        assert_eq!(c.h1_factor(5000.0), Complex64::new(1.0, 0.0));
    }
}
