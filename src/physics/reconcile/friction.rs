//! Amplitude-dependent damping forms of the friction candidate (split from `candidates.rs`): micro-slip that grows
//! with amplitude, and dry (Coulomb) friction as a constant decrement, as one modal force on every mode, or as one
//! force per mode. Each resolves per mode to a term added to the mode's viscous ζ₀.

/// The form of amplitude-dependent damping, as an addition to a mode's viscous ζ₀ at displacement amplitude X (at the
/// sensor): micro-slip that grows with amplitude, or dry (Coulomb) friction that loses a constant amplitude per cycle
/// (its equivalent viscous ratio falls as 1/X, and a decay ends in finite time).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Friction {
    /// ζ = ζ₀ + γ·X, γ [1/m].
    Linear { gain_per_m: f64 },
    /// ζ = ζ₀ + c/X, c [m] (the amplitude lost per cycle is 2πc).
    Coulomb { amplitude_m: f64 },
    /// Dry friction of one constant force F [N/√kg] on every mode's mass-normalised coordinate, at every
    /// configuration: for mode shape Φ(sensor) and ω it is [`Friction::Coulomb`] with c = 2F|Φ(sensor)|/(πω²)
    /// (energy lost per cycle 4FQ against 2πζω²Q²). Resolve it per mode with [`Friction::for_mode`].
    CoulombModal { force_n_per_sqrt_kg: f64 },
    /// Dry friction at a joint: one constant force per model mode, the same at every configuration. A friction force
    /// acting at the joint projects onto each mode by the mode's shape there, so the modal forces differ from mode to
    /// mode (a mode with a node at the joint feels none); `forces[j]` [N/√kg] is mode j+1's, modes past the array none.
    /// Each mode resolves as [`Friction::CoulombModal`] with its own force.
    CoulombPerMode { forces: [f64; FRICTION_MODES_MAX] },
}

/// Most model modes the per-mode dry-friction form gives a force of their own.
pub const FRICTION_MODES_MAX: usize = 3;

/// The parameter names of the per-mode dry-friction form (the first names the form).
pub(super) const COULOMB_PER_MODE_FIRST: &str = COULOMB_MODE_FORCE[0];
pub(super) const COULOMB_MODE_FORCE: [&str; FRICTION_MODES_MAX] =
    ["coulomb_mode_1_force_n_per_sqrt_kg", "coulomb_mode_2_force_n_per_sqrt_kg", "coulomb_mode_3_force_n_per_sqrt_kg"];

impl Friction {
    /// The form at model mode `mode` (0-based) with |Φ(sensor)| `sensor_shape` [1/√kg] and natural frequency `omega`
    /// [rad/s]: the modal-force forms become their decrement there; the other forms are the same at every mode.
    pub fn for_mode(self, mode: usize, sensor_shape: f64, omega: f64) -> Friction {
        let decrement = |f: f64| Friction::Coulomb {
            amplitude_m: 2.0 * f * sensor_shape.abs() / (std::f64::consts::PI * omega * omega).max(1e-300),
        };
        match self {
            Friction::CoulombModal { force_n_per_sqrt_kg: f } => decrement(f),
            Friction::CoulombPerMode { forces } => decrement(forces.get(mode).copied().unwrap_or(0.0)),
            other => other,
        }
    }

    /// The friction term at displacement amplitude `x_m` (a modal-force form must be resolved first: it adds 0).
    pub fn at(&self, x_m: f64) -> f64 {
        match *self {
            Friction::Linear { gain_per_m } => gain_per_m * x_m,
            Friction::Coulomb { amplitude_m } => amplitude_m / x_m.max(1e-300),
            Friction::CoulombModal { .. } | Friction::CoulombPerMode { .. } => 0.0,
        }
    }

    /// The equivalent viscous damping ratio of a whole decay from initial amplitude `x0_m` (the ratio with the same
    /// ∫X dt, which sets the FRF peak): micro-slip γX₀ / ln(1 + γX₀/ζ₀); Coulomb ζ₀X₀ / (X₀ − (c/ζ₀) ln(1 + ζ₀X₀/c)).
    pub fn effective(&self, zeta0: f64, x0_m: f64) -> f64 {
        match *self {
            Friction::Linear { gain_per_m } => {
                let g = gain_per_m * x0_m;
                if !(g.is_finite() && g > 1e-9 * zeta0) {
                    return zeta0;
                }
                g / (1.0 + g / zeta0).ln()
            }
            Friction::Coulomb { amplitude_m: c } => {
                if !(c.is_finite() && c > 0.0 && x0_m > 0.0) {
                    return zeta0;
                }
                let u = zeta0 * x0_m / c;
                if u < 1e-6 {
                    // pure Coulomb limit: ζ_eff = 2c/X₀ (first-order correction in u)
                    return 2.0 * c / x0_m * (1.0 + u / 3.0);
                }
                let den = x0_m - (c / zeta0) * u.ln_1p();
                if den <= 0.0 { 2.0 * c / x0_m } else { zeta0 * x0_m / den }
            }
            Friction::CoulombModal { .. } | Friction::CoulombPerMode { .. } => zeta0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_modal_friction_force_is_the_decrement_of_its_energy_balance() {
        // x'' + 2ζωx' + ω²x = −F sign(x'): per cycle friction takes 4FQ, viscous 2πζω²Q², so ζ_eq = 2F/(πω²Q); at the
        // sensor X = |Φ|Q, hence c = 2F|Φ|/(πω²) and ζ_eq = c/X
        let (f, phi, w) = (0.3, -2.5, 2.0 * std::f64::consts::PI * 700.0);
        let Friction::Coulomb { amplitude_m: c } =
            Friction::CoulombModal { force_n_per_sqrt_kg: f }.for_mode(0, phi, w)
        else {
            panic!("not resolved")
        };
        let q = 1e-5;
        let zeta_eq = 2.0 * f / (std::f64::consts::PI * w * w * q);
        assert!((Friction::Coulomb { amplitude_m: c }.at(phi.abs() * q) / zeta_eq - 1.0).abs() < 1e-12);
        // the other forms are the same at every mode
        let lin = Friction::Linear { gain_per_m: 3.0 };
        assert_eq!(lin.for_mode(0, phi, w), lin);
    }

    #[test]
    fn a_joint_force_per_mode_resolves_at_each_mode_with_its_own_force() {
        // mode j+1 takes forces[j] as its modal force, the decrement of CoulombModal with that force; past the array
        // a mode feels none
        let (phi, w) = (1.7, 2.0 * std::f64::consts::PI * 900.0);
        let per = Friction::CoulombPerMode { forces: [0.4, 0.02, 0.0] };
        for (j, f) in [0.4, 0.02].into_iter().enumerate() {
            assert_eq!(per.for_mode(j, phi, w), Friction::CoulombModal { force_n_per_sqrt_kg: f }.for_mode(j, phi, w));
        }
        assert_eq!(per.for_mode(FRICTION_MODES_MAX + 1, phi, w), Friction::Coulomb { amplitude_m: 0.0 });
        // unresolved it adds nothing, whatever the amplitude
        assert_eq!(per.at(1e-6), 0.0);
        assert_eq!(per.effective(0.01, 1e-6), 0.01);
    }
}
