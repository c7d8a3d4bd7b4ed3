//! Normal contact between a ball and the cavity wall: Hertz stiffness and the dissipative force laws.
//!
//! Shape (after Project Chrono's SMC split): materials → a combined Hertz constant for the pair ([`HertzPair`]) →
//! a pluggable force law ([`ContactLaw`]) that maps penetration δ, its rate δ̇ and the approach speed at onset
//! δ̇⁻ to a normal force.
//!
//! ## Hertz stiffness of a ball in a cylindrical cavity (conforming contact)
//! A ball of radius r_b touching the inside of a cylinder of radius R_c is a *conforming* contact: in the
//! cross-section plane the relative curvature is 1/r_b − 1/R_c (the surfaces nest), along the axis it is 1/r_b
//! (ball on a straight generator). The contact is elliptical. With A = 1/(2R_a) and B = 1/(2R_b) the half relative
//! curvatures (R_a ≥ R_b), Hertz theory (Johnson, *Contact Mechanics*, 1985, §4.2) gives the eccentricity e of the
//! contact ellipse from B/A = ((a/b)² E(e) − K(e)) / (K(e) − E(e)), a/b = 1/√(1−e²), and then
//! δ = (p0 b/E*) K(e) with A = (p0/E*)(b/a²)(K(e) − E(e))/e². Eliminating a, b and p0 (derivation in the README)
//! gives F = K_h δ^{3/2} with
//!
//!   K_h = (2π/3) E* √((K(e) − E(e))/A) / (e K(e)^{3/2}),
//!
//! which tends to the circular (4/3) E* √R as e → 0 (unit-tested). For the thesis's ball (Ø8 mm) in its Ø8.33 mm
//! cavity the conforming constant is about 3× the convex–convex form the thesis prints (Eq. 44,
//! 1/R* = 1/r_b + 1/R_c), which is kept as [`HertzGeometry::ThesisConvex`].

use std::f64::consts::PI;

/// Which geometry defines the Hertz constant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HertzGeometry {
    /// Ball inside a cylinder: conforming, elliptical contact (default; derived above).
    ConformingCylinder,
    /// The thesis's Eq. (43)–(44): circular contact with 1/R* = 1/r_b + 1/R_c.
    ThesisConvex,
}

/// Elastic constants of one body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Elastic {
    pub youngs_modulus_pa: f64,
    pub poisson_ratio: f64,
}

/// Combined modulus 1/E* = (1−ν1²)/E1 + (1−ν2²)/E2 [Pa].
pub fn combined_modulus_pa(a: Elastic, b: Elastic) -> f64 {
    1.0 / ((1.0 - a.poisson_ratio.powi(2)) / a.youngs_modulus_pa
        + (1.0 - b.poisson_ratio.powi(2)) / b.youngs_modulus_pa)
}

/// Complete elliptic integrals K(m) and E(m) of parameter m = e² by the arithmetic–geometric mean.
pub fn elliptic_k_e(m: f64) -> (f64, f64) {
    let (mut a, mut b) = (1.0, (1.0 - m).sqrt());
    let mut c_sum = 0.5 * m; // Σ 2^(n−1) c_n², c_0² = m
    let mut pow2 = 0.5;
    for _ in 0..40 {
        let an = 0.5 * (a + b);
        let bn = (a * b).sqrt();
        let cn = 0.5 * (a - b);
        pow2 *= 2.0;
        c_sum += pow2 * cn * cn;
        a = an;
        b = bn;
        if cn.abs() < 1e-17 * a {
            break;
        }
    }
    let k = PI / (2.0 * a);
    (k, k * (1.0 - c_sum))
}

/// Hertz constant K_h [N/m^1.5] for principal relative radii `r_a_m ≥ r_b_m` (both > 0) and combined modulus E*.
pub fn hertz_constant_elliptical(r_a_m: f64, r_b_m: f64, e_star_pa: f64) -> f64 {
    let (ra, rb) = if r_a_m >= r_b_m { (r_a_m, r_b_m) } else { (r_b_m, r_a_m) };
    let ratio = ra / rb; // B/A ≥ 1
    if ratio < 1.0 + 1e-9 {
        return 4.0 / 3.0 * e_star_pa * ra.sqrt();
    }
    // B/A as a function of m = e² increases monotonically from 1 (m→0) to ∞ (m→1): bisect on m.
    let f = |m: f64| {
        let (k, e) = elliptic_k_e(m);
        (e / (1.0 - m) - k) / (k - e)
    };
    let (mut lo, mut hi) = (1e-12, 1.0 - 1e-15);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) < ratio {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let m = 0.5 * (lo + hi);
    let (k, e) = elliptic_k_e(m);
    let a_half_curv = 1.0 / (2.0 * ra);
    2.0 * PI / 3.0 * e_star_pa * ((k - e) / a_half_curv).sqrt() / (m.sqrt() * k.powf(1.5))
}

/// Hertz constant of a ball (radius `r_ball`) inside a cylindrical cavity (radius `r_cavity` > `r_ball`).
pub fn hertz_ball_in_cavity(geometry: HertzGeometry, r_ball_m: f64, r_cavity_m: f64, e_star_pa: f64) -> f64 {
    match geometry {
        HertzGeometry::ConformingCylinder => {
            // circumferential: nested curvatures; axial: ball on a straight generator
            let r_circ = 1.0 / (1.0 / r_ball_m - 1.0 / r_cavity_m);
            hertz_constant_elliptical(r_circ, r_ball_m, e_star_pa)
        }
        HertzGeometry::ThesisConvex => {
            let r_star = 1.0 / (1.0 / r_ball_m + 1.0 / r_cavity_m);
            4.0 / 3.0 * e_star_pa * r_star.sqrt()
        }
    }
}

/// A normal-force law. Each variant carries exactly its parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactLaw {
    /// Elastic Hertz, F = K δ^{3/2}: no dissipation (restitution 1).
    Hertz,
    /// Linear spring–dashpot F = k δ + c δ̇ (thesis Eq. 2), k [N/m] and c [N·s/m]; force clipped at zero (no
    /// adhesion). [`ContactLaw::kelvin_voigt_from_restitution`] sets c from e by Eq. (3).
    KelvinVoigt { stiffness_n_m: f64, damping_n_s_m: f64 },
    /// Hunt & Crossley (1975): F = K δ^{3/2} (1 + χ δ̇/δ̇⁻), χ = 3(1−e)/2 (Eq. 6).
    HuntCrossley { restitution: f64 },
    /// Lankarani & Nikravesh (1990): χ = 3(1−e²)/4 (Eq. 7).
    LankaraniNikravesh { restitution: f64 },
    /// Flores et al. (2011): χ = 8(1−e)/(5e) (Eq. 8, Eq. 14/42 of the thesis; the default).
    Flores { restitution: f64 },
    /// Hu & Guo (2015): χ = 3(1−e)/(2e) (Eq. 9).
    HuGuo { restitution: f64 },
}

impl ContactLaw {
    /// Kelvin–Voigt with the damping of thesis Eq. (3): c = 2 (−ln e)/√(π² + ln² e) · √(m_eff k).
    pub fn kelvin_voigt_from_restitution(stiffness_n_m: f64, restitution: f64, effective_mass_kg: f64) -> Self {
        let l = restitution.ln();
        let zeta = -l / (PI * PI + l * l).sqrt();
        ContactLaw::KelvinVoigt {
            stiffness_n_m,
            damping_n_s_m: 2.0 * zeta * (effective_mass_kg * stiffness_n_m).sqrt(),
        }
    }

    /// The hysteresis factor χ of the Hertz-type laws (0 for Hertz; `None` for Kelvin–Voigt).
    pub fn hysteresis_factor(&self) -> Option<f64> {
        match *self {
            ContactLaw::Hertz => Some(0.0),
            ContactLaw::KelvinVoigt { .. } => None,
            ContactLaw::HuntCrossley { restitution: e } => Some(1.5 * (1.0 - e)),
            ContactLaw::LankaraniNikravesh { restitution: e } => Some(0.75 * (1.0 - e * e)),
            ContactLaw::Flores { restitution: e } => Some(8.0 * (1.0 - e) / (5.0 * e)),
            ContactLaw::HuGuo { restitution: e } => Some(1.5 * (1.0 - e) / e),
        }
    }

    /// The requested coefficient of restitution, if the law has one.
    pub fn restitution(&self) -> Option<f64> {
        match *self {
            ContactLaw::Hertz => Some(1.0),
            ContactLaw::KelvinVoigt { .. } => None,
            ContactLaw::HuntCrossley { restitution }
            | ContactLaw::LankaraniNikravesh { restitution }
            | ContactLaw::Flores { restitution }
            | ContactLaw::HuGuo { restitution } => Some(restitution),
        }
    }

    /// Normal force on penetration δ ≥ 0 with rate δ̇ (positive = approaching) and onset speed δ̇⁻ > 0.
    /// Returns (total force ≥ 0, elastic part). The elastic part is conservative; total − elastic dissipates.
    #[inline]
    pub fn force(&self, k_hertz: f64, delta: f64, delta_dot: f64, approach_speed: f64) -> (f64, f64) {
        if delta <= 0.0 {
            return (0.0, 0.0);
        }
        match *self {
            ContactLaw::KelvinVoigt { stiffness_n_m, damping_n_s_m } => {
                let el = stiffness_n_m * delta;
                ((el + damping_n_s_m * delta_dot).max(0.0), el)
            }
            _ => {
                let chi = self.hysteresis_factor().unwrap_or(0.0);
                let el = k_hertz * delta * delta.sqrt();
                ((el * (1.0 + chi * delta_dot / approach_speed)).max(0.0), el)
            }
        }
    }

    /// Elastic energy stored at penetration δ [J].
    pub fn elastic_energy(&self, k_hertz: f64, delta: f64) -> f64 {
        if delta <= 0.0 {
            return 0.0;
        }
        match *self {
            ContactLaw::KelvinVoigt { stiffness_n_m, .. } => 0.5 * stiffness_n_m * delta * delta,
            _ => 0.4 * k_hertz * delta * delta * delta.sqrt(),
        }
    }
}

/// Exact rebound ratio v_out/v_in of a Hertz-type law F = K δ^n (1 + χ δ̇/δ̇⁻) hitting a rigid wall, for any n and K.
///
/// From m v dv/dδ = −K δ^n (1 + α v), α = χ/v_in, integrating over compression and restitution gives
/// ∫_{−v_out}^{v_in} v/(1+αv) dv = 0, i.e. x − ln(1+x) = −y − ln(1−y) with x = χ, y = χ v_out/v_in, as long as the
/// force stays non-negative (y < 1); beyond that the force is clipped at zero and the ball leaves when 1 + α v = 0,
/// i.e. y = 1. This is the laws' own published restitution relation (e.g. Flores et al., Nonlinear Dyn. 2011).
pub fn hertz_type_rebound_ratio(chi: f64) -> f64 {
    if chi <= 0.0 {
        return 1.0;
    }
    let target = chi - (1.0 + chi).ln();
    let h = |y: f64| -y - (1.0 - y).ln();
    if h(1.0 - 1e-15) < target {
        return 1.0 / chi;
    }
    let (mut lo, mut hi) = (0.0, 1.0 - 1e-15);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if h(mid) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi) / chi
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn elliptic_integrals_known_values() {
        // K(0.5) = 1.8540746773013719, E(0.5) = 1.3506438810476755 (Abramowitz & Stegun Table 17.1, m = 0.5)
        let (k, e) = elliptic_k_e(0.5);
        assert_relative_eq!(k, 1.854_074_677_301_371_9, max_relative = 1e-14);
        assert_relative_eq!(e, 1.350_643_881_047_675_5, max_relative = 1e-14);
        let (k, e) = elliptic_k_e(0.0);
        assert_relative_eq!(k, PI / 2.0, max_relative = 1e-15);
        assert_relative_eq!(e, PI / 2.0, max_relative = 1e-15);
    }

    #[test]
    fn elliptical_hertz_tends_to_circular() {
        let e_star = 1.1e11;
        let circ = 4.0 / 3.0 * e_star * 0.004_f64.sqrt();
        assert_relative_eq!(hertz_constant_elliptical(0.004, 0.004, e_star), circ, max_relative = 1e-12);
        assert_relative_eq!(hertz_constant_elliptical(0.004 * (1.0 + 1e-6), 0.004, e_star), circ, max_relative = 1e-5);
    }

    #[test]
    fn elliptical_hertz_matches_hamrock_brewe_approximation() {
        // Hamrock & Brewe (1983): k = 1.0339 α^0.636, ℰ = 1.0003 + 0.5968/α, ℱ = 1.5277 + 0.6023 ln α,
        // δ = ℱ [ (9/(2ℰR)) (W/(π k E'))² ]^{1/3}, 1/R = 1/Rx + 1/Ry, α = Ry/Rx, E' = 2E*. Stated accuracy ~3 %.
        let e_star = 1.122e11;
        for alpha in [2.0f64, 5.0, 25.0] {
            let (rx, ry) = (0.004, 0.004 * alpha);
            let r = 1.0 / (1.0 / rx + 1.0 / ry);
            let kk = 1.0339 * alpha.powf(0.636);
            let ee = 1.0003 + 0.5968 / alpha;
            let ff = 1.5277 + 0.6023 * alpha.ln();
            let w = 10.0;
            let delta = ff * (9.0 / (2.0 * ee * r) * (w / (PI * kk * 2.0 * e_star)).powi(2)).cbrt();
            let k_hb = w / delta.powf(1.5);
            let k_exact = hertz_constant_elliptical(ry, rx, e_star);
            assert_relative_eq!(k_exact, k_hb, max_relative = 0.03);
        }
    }

    #[test]
    fn conforming_cavity_is_stiffer_than_thesis_form() {
        let e_star = combined_modulus_pa(
            Elastic { youngs_modulus_pa: 2e11, poisson_ratio: 0.33 },
            Elastic { youngs_modulus_pa: 2e11, poisson_ratio: 0.33 },
        );
        let conf = hertz_ball_in_cavity(HertzGeometry::ConformingCylinder, 0.004, 0.004165, e_star);
        let thesis = hertz_ball_in_cavity(HertzGeometry::ThesisConvex, 0.004, 0.004165, e_star);
        assert!(conf > 2.0 * thesis && conf < 5.0 * thesis, "conforming {conf:e} thesis {thesis:e}");
    }

    #[test]
    fn rebound_relation_reproduces_independent_flores_figures() {
        // independent implementation (force clipped at zero, approach speed frozen at onset): 0.363/0.577/0.789/0.947
        for (e, expected) in [(0.4, 0.363), (0.6, 0.577), (0.8, 0.789), (0.95, 0.947)] {
            let chi = ContactLaw::Flores { restitution: e }.hysteresis_factor().unwrap();
            assert_relative_eq!(hertz_type_rebound_ratio(chi), expected, max_relative = 0.002);
        }
    }
}
