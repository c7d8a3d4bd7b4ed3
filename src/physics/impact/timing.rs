//! Timing of one Hertz-type impact on a rigid wall, in the contact law's own scaled variables: the numbers an
//! impulse model of short impacts would need besides the restitution (how long the ball is held, when the impulse
//! acts). Not used by the solver yet (issue 14). It lives under `impact` rather than `contact` because it reuses the
//! solver's Hermite interpolant and root finder, and `contact` sits below `impact`.

use super::free::illinois;
use super::rk::hermite;

/// Timing of a Hertz-type impact on a rigid wall, in the law's own scaled variables: δ in units of
/// δ* = (m v_in²/K)^{1/(n+1)} and t in units of δ*/v_in the motion is x'' = −x^n (1 + χ x'), x(0) = 0, x'(0) = 1,
/// whatever m, K and v_in — so one solve per (χ, n) serves every impact of a law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImpactTiming {
    /// v_out / v_in ([`hertz_type_rebound_ratio`](crate::physics::contact::hertz_type_rebound_ratio) in closed form; here from the integration, as a check).
    pub rebound_ratio: f64,
    /// Contact duration t_c in units of δ*/v_in: t_c = `duration_scaled` · (m/K)^{1/(n+1)} · v_in^{(1−n)/(n+1)}.
    pub duration_scaled: f64,
    /// Time of the force's centroid ∫t F dt / ∫F dt as a fraction of t_c (0.5 for an elastic impact).
    pub centroid_fraction: f64,
    /// Largest penetration in units of δ*.
    pub max_penetration_scaled: f64,
}

/// [`ImpactTiming`] of F = K δ^n (1 + χ δ̇/δ̇⁻) on a rigid wall (χ ≥ 0, n ≥ 1): the numbers an impulse model of
/// short impacts needs besides the restitution (when the impulse acts, how long the ball is held).
///
/// Hand-written classical RK4 on the scaled equation with a fixed step of 1e-4 (~35 k steps, well under a
/// millisecond, once per law): the right-hand side is only C^1 at x = 0 (x^n), which an adaptive controller would
/// chase for nothing; the end of contact (x back to 0, or the force reaching zero first for large χ) is located
/// by cubic Hermite interpolation in the last step ([`hermite`], [`illinois`]).
pub fn hertz_type_impact_timing(chi: f64, n: f64) -> ImpactTiming {
    let h = 1e-4;
    let acc = |x: f64, v: f64| -> f64 { if x <= 0.0 { 0.0 } else { -(x.powf(n) * (1.0 + chi * v)).max(0.0) } };
    let (mut t, mut x, mut v) = (0.0_f64, 0.0_f64, 1.0_f64);
    // ∫F dt and ∫t F dt with F = −x'' (trapezoid on the same steps; the step error dominates either way)
    let (mut imp, mut first_moment) = (0.0, 0.0);
    let mut f_prev = 0.0;
    let mut x_max: f64 = 0.0;
    loop {
        let (k1x, k1v) = (v, acc(x, v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v));
        let x1 = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        let v1 = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if t >= 1e3 {
            // no rebound within 1e3 scaled times (non-finite or nonsensical χ, n): nothing meaningful to return
            let nan = f64::NAN;
            return ImpactTiming {
                rebound_ratio: nan,
                duration_scaled: nan,
                centroid_fraction: nan,
                max_penetration_scaled: nan,
            };
        }
        if x1 <= 0.0 {
            // root of the step's cubic Hermite x(s), x(0) = x > 0 ≥ x(1) = x1, as the rise of −x (the impact solver's interpolant and
            // root finder)
            let (a0, a1) = (acc(x, v), acc(x1.max(0.0), v1));
            let s = illinois(|s| -hermite(x, v, x1, v1, h, s), 0.0, 1.0, -x, -x1, 1e-15);
            let t_end = t + s * h;
            let v_end = v + (v1 - v) * s;
            let f_end = -(a0 + (a1 - a0) * s);
            imp += 0.5 * (f_prev + f_end) * s * h;
            first_moment += 0.5 * (f_prev * t + f_end * t_end) * s * h;
            return ImpactTiming {
                rebound_ratio: -v_end,
                duration_scaled: t_end,
                centroid_fraction: first_moment / imp / t_end,
                max_penetration_scaled: x_max,
            };
        }
        let f1 = -acc(x1, v1);
        imp += 0.5 * (f_prev + f1) * h;
        first_moment += 0.5 * (f_prev * t + f1 * (t + h)) * h;
        f_prev = f1;
        t += h;
        x = x1;
        v = v1;
        x_max = x_max.max(x);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::contact::{ContactLaw, hertz_type_rebound_ratio};
    use approx::assert_relative_eq;

    /// Against an independent solve (SciPy `solve_ivp`, rtol 1e-12, of x'' = −max(x, 0)^1.5 (1 + χ x') with a
    /// terminal event at x = 0; run 2026-12-25): Flores e = 0.6 → v_out/v_in 0.57728, t_c 3.49492, centroid 0.3660;
    /// e = 0.8 → 0.78854, 3.31252, 0.4409; e = 0.95 → 0.94683, 3.23658, 0.4863. Elastic Hertz: the classical
    /// t_c = 2.9432 (5/4)^{2/5} = 3.2180 δ*/v_in (Johnson, Contact Mechanics §11.4) and a symmetric pulse.
    #[test]
    fn impact_timing_matches_an_independent_solve() {
        for (e, rebound, duration, centroid) in
            [(0.6, 0.57728, 3.49492, 0.3660), (0.8, 0.78854, 3.31252, 0.4409), (0.95, 0.94683, 3.23658, 0.4863)]
        {
            let chi = ContactLaw::Flores { restitution: e }.hysteresis_factor().unwrap();
            let t = hertz_type_impact_timing(chi, 1.5);
            assert_relative_eq!(t.rebound_ratio, rebound, max_relative = 2e-5);
            assert_relative_eq!(t.rebound_ratio, hertz_type_rebound_ratio(chi), max_relative = 1e-7);
            assert_relative_eq!(t.duration_scaled, duration, max_relative = 2e-5);
            assert_relative_eq!(t.centroid_fraction, centroid, max_relative = 5e-4);
        }
        let elastic = hertz_type_impact_timing(0.0, 1.5);
        assert_relative_eq!(elastic.rebound_ratio, 1.0, max_relative = 1e-8);
        assert_relative_eq!(elastic.duration_scaled, 2.9432 * 1.25_f64.powf(0.4), max_relative = 2e-4);
        assert_relative_eq!(elastic.centroid_fraction, 0.5, max_relative = 1e-6);
        // elastic peak penetration: x_max^{5/2} = 5/4 (all kinetic energy stored, 0.4 x^{5/2} = ½)
        assert_relative_eq!(elastic.max_penetration_scaled, 1.25_f64.powf(0.4), max_relative = 1e-6);
    }
}
