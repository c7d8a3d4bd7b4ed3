//! The characteristic root of the linearised cut that governs its growth, for comparison with the simulation.

use nalgebra::Complex;

use crate::physics::stability::{EnvelopePoint, limit_depth_at};

use super::{CuttingError, CuttingProblem, Validated, stability_problem, validate};

type C = Complex<f64>;

/// D(s) = 1 + K_f a (1 − e^{−sT}) G_or(s) and its derivative.
fn characteristic(v: &Validated, depth_m: f64, s: C) -> (C, C) {
    let mut g = C::new(0.0, 0.0);
    let mut dg = C::new(0.0, 0.0);
    for m in &v.modes {
        let mu = m.force_share * m.normal_share;
        let den = s * s + s * m.two_zeta_omega + m.omega_sq;
        g += mu / (m.mass_kg * den);
        dg -= mu * (2.0 * s + m.two_zeta_omega) / (m.mass_kg * den * den);
    }
    let e = (-s * v.revolution_s).exp();
    let c = v.k_f * depth_m;
    (1.0 + c * (1.0 - e) * g, c * (v.revolution_s * e * g + (1.0 - e) * dg))
}

fn newton(v: &Validated, depth_m: f64, mut s: C) -> Option<C> {
    for _ in 0..60 {
        let (d, dd) = characteristic(v, depth_m, s);
        let step = d / dd;
        if !step.re.is_finite() || !step.im.is_finite() {
            return None;
        }
        s -= step;
        if step.norm() <= 1e-13 * s.norm().max(1.0) {
            return Some(s);
        }
    }
    None
}

/// The root s (1/s) of the linearised cut's characteristic equation that crosses the imaginary axis at the
/// stability limit of this speed: found on the axis at the limit depth (the stability kernel's envelope point,
/// s = i ω_c) and followed by Newton continuation to the problem's depth of cut. Re s is the growth rate of the
/// regenerative mode (> 0: chatter), Im s its circular frequency. `None` when the continuation loses the root
/// (far from the limit other roots may take over).
pub fn characteristic_root(p: &CuttingProblem) -> Result<Option<C>, CuttingError> {
    let limit = limit_depth_at(&stability_problem(p), p.spindle_speed_rpm)?;
    characteristic_root_from(p, &limit)
}

/// [`characteristic_root`] from an already computed limit at the problem's speed.
pub fn characteristic_root_from(p: &CuttingProblem, limit: &EnvelopePoint) -> Result<Option<C>, CuttingError> {
    let v = validate(p)?;
    let omega_c = 2.0 * std::f64::consts::PI * limit.chatter_frequency_hz;
    let mut s = C::new(0.0, omega_c);
    const STEPS: usize = 32;
    for i in 1..=STEPS {
        let depth = limit.depth_m + (p.depth_of_cut_m - limit.depth_m) * i as f64 / STEPS as f64;
        match newton(&v, depth, s) {
            Some(next) => s = next,
            None => return Ok(None),
        }
    }
    Ok(Some(s))
}
