//! The undeclared measurement chain a candidate adds on the response channel (a mounted sensor's resonance, an
//! analog low-pass): its complex gain at a frequency, whose modulus scales a mode's modal constant and whose phase
//! turns it away from real.

use nalgebra::Complex;

use super::candidates::Extension;
use super::problem::ReconcileOptions;

/// Measurement-chain gain |G(f)| of the extension.
pub fn chain_gain(ext: &Extension, frequency_hz: f64, options: &ReconcileOptions) -> f64 {
    chain_response(ext, frequency_hz, options).norm()
}

/// The complex gain G(f) of the extension's undeclared chain on the response channel: the mounted sensor's
/// resonance 1/(1 − r² + 2iζ_s r) and an analog Butterworth low-pass of the extension's order (its poles on the unit
/// circle, G = Π (−p_k)/(iω/ω_c − p_k): |G|² = 1/(1 + (f/f_c)^2n)).
pub fn chain_response(ext: &Extension, frequency_hz: f64, options: &ReconcileOptions) -> Complex<f64> {
    let mut g = Complex::new(1.0, 0.0);
    if let Some(fs) = ext.sensor_resonance_hz {
        let r = frequency_hz / fs;
        g /= Complex::new(1.0 - r * r, 2.0 * options.sensor_resonance_damping * r);
    }
    if let Some((fc, order)) = ext.anti_alias {
        let n = order.max(1);
        let s = Complex::new(0.0, frequency_hz / fc);
        for k in 1..=n {
            let angle = std::f64::consts::PI * (2 * k + n - 1) as f64 / (2 * n) as f64;
            let p = Complex::from_polar(1.0, angle);
            g *= -p / (s - p);
        }
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ext(fc: Option<f64>, fs: Option<f64>) -> Extension {
        Extension { anti_alias: fc.map(|f| (f, 4)), sensor_resonance_hz: fs, ..Extension::default() }
    }

    #[test]
    fn butterworth_gain_and_phase() {
        let o = ReconcileOptions::default();
        let e = ext(Some(1000.0), None);
        for f in [10.0, 300.0, 1000.0, 3000.0] {
            let expect = 1.0 / (1.0 + (f / 1000.0f64).powi(8)).sqrt();
            assert!((chain_gain(&e, f, &o) - expect).abs() < 1e-12, "{f}");
            for n in [1u32, 2, 6, 8] {
                let e = Extension { anti_alias: Some((1000.0, n)), ..Extension::default() };
                let expect = 1.0 / (1.0 + (f / 1000.0f64).powi(2 * n as i32)).sqrt();
                assert!((chain_gain(&e, f, &o) - expect).abs() < 1e-12, "{f} order {n}");
            }
        }
        // order 2: −90° at the corner
        let e2 = Extension { anti_alias: Some((1000.0, 2)), ..Extension::default() };
        assert!((chain_response(&e2, 1000.0, &o).arg() + std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        // order 4: −180° at the corner, and −2.6131·(f/f_c) rad well below it (Σ 1/sin θ_k, the DC group delay)
        assert!((chain_response(&e, 1000.0, &o).arg().abs() - std::f64::consts::PI).abs() < 1e-9);
        assert!((chain_response(&e, 1.0, &o).arg() / 1e-3 + 2.613_125_929_752_753).abs() < 1e-4);
        // a sensor resonance turns the phase by −atan(2ζr/(1 − r²)) below f_s
        let e = ext(None, Some(2000.0));
        let r: f64 = 0.5;
        let z = o.sensor_resonance_damping;
        assert!((chain_response(&e, 1000.0, &o).arg() + (2.0 * z * r).atan2(1.0 - r * r)).abs() < 1e-12);
        assert_eq!(chain_response(&ext(None, None), 500.0, &o).arg(), 0.0);
    }
}
