//! The machine-base candidate as a coupled substructure: the bar's fixed-base modes plus the base's rigid motions.
//!
//! The clamp (rigid clamp or bushing housing) is carried by a base of mass m_b on a spring k_b = m_b (2π f_b)² to
//! ground; in the rocking form the base also rotates about the clamp mouth z_p (rotary inertia J_b about the mouth,
//! rocking spring k_r = J_b (2π f_r)²), as a housing on a compliant mounting does. Writing the bar's deflection as
//! base motion plus deflection relative to the base, w = u_b + α (z − z_p) + Σ_k Φ_k q_k (Φ_k the bar's
//! mass-normalised fixed-base modes; the clamp's foundation acts on the relative deflection and rigid motion bends
//! nothing, so the potential energy is the fixed-base modes' plus the base springs'), gives the (N + 2)-DOF system
//!
//! ```text
//! [ I    Γ        Γα       ] [q̈ ]   [ diag ω_k²  0    0  ] [q ]
//! [ Γᵀ   M + m_b  S        ] [ü_b] + [ 0         k_b  0  ] [u_b] = generalised forces,
//! [ Γαᵀ  S        I_p + J_b] [α̈ ]   [ 0         0   k_r ] [α ]
//! ```
//!
//! with participation factors Γ_k = ∫ρA Φ_k dz + Σ m_i Φ_k(z_i), Γα_k = ∫ρA Φ_k (z − z_p) dz + Σ m_i Φ_k(z_i)
//! (z_i − z_p) + Σ J_i Φ'_k(z_i), M the bar's total mass, S = ∫ρA (z − z_p) dz + Σ m_i (z_i − z_p) its first and
//! I_p = ∫ρA (z − z_p)² dz + Σ m_i (z_i − z_p)² + Σ J_i its second moment about the mouth (the distributed rotary
//! inertia ρI of the section is left out: (r/L)² of I_p). The translation-only form drops the last row and column.
//! Using the exact M, S, I_p (rather than sums over the truncated modes) lets the mass of the higher modes move with
//! the base, the usual static correction. The coupled modes are mass-normalised; their damping is the
//! modal-strain-energy mix of the bar modes' ζ_k and the base's ζ_b (both base springs).

use nalgebra::{DMatrix, DVector};

use super::ReconcileError;
use super::candidates::BaseMotion;
use crate::physics::beam::{Attachment, ModalSolution};

/// Gauss–Legendre 4-point rule on [0, 1].
const GL4: [(f64, f64); 4] = [
    (0.069_431_844_202_973_71, 0.173_927_422_568_726_9),
    (0.330_009_478_207_571_9, 0.326_072_577_431_273_1),
    (0.669_990_521_792_428_1, 0.326_072_577_431_273_1),
    (0.930_568_155_797_026_3, 0.173_927_422_568_726_9),
];

/// What the base's rigid motions couple to: the participation factors of every solved mode and the bar's rigid-body
/// inertia about the clamp mouth, with the sensor's and impact point's lever arms.
#[derive(Debug, Clone, PartialEq)]
pub struct Participation {
    /// Γ_k [√kg].
    pub translation: Vec<f64>,
    /// Γα_k [√kg·m].
    pub rocking: Vec<f64>,
    /// Total mass M [kg].
    pub mass_kg: f64,
    /// First moment S about the mouth [kg·m].
    pub first_moment_kg_m: f64,
    /// Second moment I_p about the mouth [kg·m²].
    pub inertia_kg_m2: f64,
    /// z − z_p of the sensor and of the impact point [m].
    pub sensor_arm_m: f64,
    pub impact_arm_m: f64,
}

/// [`Participation`] of a solution about the pivot `pivot_z_m` (the clamp mouth), for a sensor at `sensor_z_m` and
/// an impact at `impact_z_m`.
pub fn participation(
    sol: &ModalSolution,
    pivot_z_m: f64,
    sensor_z_m: f64,
    impact_z_m: f64,
) -> Result<Participation, ReconcileError> {
    let model = sol.model();
    let rho = model.material().density_kg_m3;
    let len = model.length_m();
    let n = sol.modes().len();
    let num = |e: crate::physics::beam::BeamError| ReconcileError::Numerical(e.to_string());
    let mut p = Participation {
        translation: vec![0.0; n],
        rocking: vec![0.0; n],
        mass_kg: model.mass_kg(),
        first_moment_kg_m: 0.0,
        inertia_kg_m2: 0.0,
        sensor_arm_m: sensor_z_m - pivot_z_m,
        impact_arm_m: impact_z_m - pivot_z_m,
    };
    let mut z0 = 0.0;
    for s in model.spans() {
        let pieces = ((s.length_m / len) * 60.0).ceil().max(2.0) as usize;
        let h = s.length_m / pieces as f64;
        let rho_a = rho * s.section.area_m2;
        for piece in 0..pieces {
            for (x, w) in GL4 {
                let z = z0 + (piece as f64 + x) * h;
                let (dm, arm) = (w * h * rho_a, z - pivot_z_m);
                p.first_moment_kg_m += dm * arm;
                p.inertia_kg_m2 += dm * arm * arm;
                for k in 0..n {
                    let phi = sol.phi(k, z).map_err(num)?;
                    p.translation[k] += dm * phi;
                    p.rocking[k] += dm * phi * arm;
                }
            }
        }
        z0 += s.length_m;
    }
    for a in model.attachments() {
        if let Attachment::PointMass { z_m, mass_kg, rotary_inertia_kg_m2 } = *a {
            let arm = z_m - pivot_z_m;
            p.first_moment_kg_m += mass_kg * arm;
            p.inertia_kg_m2 += mass_kg * arm * arm + rotary_inertia_kg_m2;
            for k in 0..n {
                let f = sol.field(k, z_m).map_err(num)?;
                p.translation[k] += mass_kg * f[0];
                p.rocking[k] += mass_kg * f[0] * arm + rotary_inertia_kg_m2 * f[1];
            }
        }
    }
    Ok(p)
}

/// One coupled mode.
#[derive(Debug, Clone, PartialEq)]
pub struct CoupledMode {
    pub frequency_hz: f64,
    /// Mass-normalised deflection at the sensor and at the impact point [1/√kg].
    pub at_sensor: f64,
    pub at_impact: f64,
    /// Strain-energy fractions of the bar modes (first N) and of the base springs (last); they sum to 1.
    pub energy_weights: Vec<f64>,
}

/// Coupled modes of the bar (fixed-base ω_k, Φ_k at sensor and impact) on the base.
pub fn coupled_modes(
    omega_rad_s: &[f64],
    phi_sensor: &[f64],
    phi_impact: &[f64],
    part: &Participation,
    base: &BaseMotion,
) -> Result<Vec<CoupledMode>, ReconcileError> {
    let n = omega_rad_s.len();
    let two_pi = 2.0 * std::f64::consts::PI;
    let k_b = base.mass_kg * (two_pi * base.frequency_hz).powi(2);
    // the base's DOFs after the bar's: translation, then (rocking form) rotation about the mouth
    let rock = base.rocking.map(|(f, j)| (j, j * (two_pi * f).powi(2)));
    let dofs = n + 1 + usize::from(rock.is_some());
    let mut m = DMatrix::<f64>::identity(dofs, dofs);
    let mut kd = DMatrix::<f64>::zeros(dofs, dofs);
    for k in 0..n {
        m[(k, n)] = part.translation[k];
        m[(n, k)] = part.translation[k];
        kd[(k, k)] = omega_rad_s[k] * omega_rad_s[k];
    }
    m[(n, n)] = part.mass_kg + base.mass_kg;
    kd[(n, n)] = k_b;
    if let Some((j, k_r)) = rock {
        let r = n + 1;
        for k in 0..n {
            m[(k, r)] = part.rocking[k];
            m[(r, k)] = part.rocking[k];
        }
        m[(n, r)] = part.first_moment_kg_m;
        m[(r, n)] = part.first_moment_kg_m;
        m[(r, r)] = part.inertia_kg_m2 + j;
        kd[(r, r)] = k_r;
    }
    let chol = m.cholesky().ok_or_else(|| {
        ReconcileError::Numerical("coupled base mass matrix is not positive definite (participation too large)".into())
    })?;
    let l = chol.l();
    let fail = || ReconcileError::Numerical("coupled base: triangular solve failed".into());
    let a = l.solve_lower_triangular(&kd).ok_or_else(fail)?;
    let c = l.solve_lower_triangular(&a.transpose()).ok_or_else(fail)?;
    let c = (&c + c.transpose()) * 0.5;
    let eig = c.symmetric_eigen();
    let mut order: Vec<usize> = (0..dofs).collect();
    order.sort_by(|&x, &y| eig.eigenvalues[x].total_cmp(&eig.eigenvalues[y]));
    let lt = l.transpose();
    let mut out = Vec::with_capacity(dofs);
    for &idx in &order {
        let lambda = eig.eigenvalues[idx];
        if !(lambda.is_finite() && lambda > 0.0) {
            return Err(ReconcileError::Numerical(format!("coupled base eigenvalue {lambda} is not positive")));
        }
        let y: DVector<f64> = eig.eigenvectors.column(idx).into_owned();
        let v = lt.solve_upper_triangular(&y).ok_or_else(fail)?;
        let rot = if rock.is_some() { v[n + 1] } else { 0.0 };
        let at = |phi: &[f64], arm: f64| (0..n).map(|k| phi[k] * v[k]).sum::<f64>() + v[n] + rot * arm;
        let mut energy_weights: Vec<f64> = (0..n).map(|k| omega_rad_s[k].powi(2) * v[k] * v[k] / lambda).collect();
        energy_weights.push((k_b * v[n] * v[n] + rock.map_or(0.0, |(_, k_r)| k_r * rot * rot)) / lambda);
        out.push(CoupledMode {
            frequency_hz: lambda.sqrt() / two_pi,
            at_sensor: at(phi_sensor, part.sensor_arm_m),
            at_impact: at(phi_impact, part.impact_arm_m),
            energy_weights,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A participation with given total mass, factors and rigid-body moments (sensor and impact arm 0).
    fn rigid(mass: f64, gamma: &[f64], gamma_rock: &[f64], first: f64, inertia: f64) -> Participation {
        Participation {
            translation: gamma.to_vec(),
            rocking: gamma_rock.to_vec(),
            mass_kg: mass,
            first_moment_kg_m: first,
            inertia_kg_m2: inertia,
            sensor_arm_m: 0.0,
            impact_arm_m: 0.0,
        }
    }

    #[test]
    fn rigid_bar_translating_and_rocking_matches_the_two_dof_rigid_body() {
        // A bar whose only mode is far above the base moves as a rigid body with it: with (u_b, α) the 2-DOF system
        // [[M + m_b, S], [S, I_p + J_b]] (ü, α̈) + diag(k_b, k_r) (u, α) = 0, whose det(K − λM) = 0 is a quadratic.
        let two_pi = 2.0 * std::f64::consts::PI;
        let w = vec![two_pi * 1.0e6];
        let (mass, first, inertia) = (2.0, 0.3, 0.1);
        let base = BaseMotion { frequency_hz: 100.0, mass_kg: 8.0, rocking: Some((150.0, 0.05)) };
        let mut part = rigid(mass, &[0.0], &[0.0], first, inertia);
        part.sensor_arm_m = 0.2;
        let modes = coupled_modes(&w, &[0.0], &[0.0], &part, &base).unwrap();
        let k_b = 8.0 * (two_pi * 100.0f64).powi(2);
        let k_r = 0.05 * (two_pi * 150.0f64).powi(2);
        let (a, b, d) = (mass + 8.0, first, inertia + 0.05);
        let (qa, qb, qc) = (a * d - b * b, -(a * k_r + d * k_b), k_b * k_r);
        let disc = (qb * qb - 4.0 * qa * qc).sqrt();
        let expected = [(-qb - disc) / (2.0 * qa), (-qb + disc) / (2.0 * qa)].map(|l: f64| l.sqrt() / two_pi);
        for (m, f) in modes.iter().zip(expected) {
            assert!((m.frequency_hz / f - 1.0).abs() < 1e-10, "{} vs {f}", m.frequency_hz);
            assert!((m.energy_weights.iter().sum::<f64>() - 1.0).abs() < 1e-10);
        }
        // the sensor, 0.2 m beyond the mouth, moves u + 0.2 α; mass-normalised: (u, α) M (u, α)ᵀ = 1
        for m in &modes[..2] {
            let lambda = (two_pi * m.frequency_hz).powi(2);
            // eigenvector of the 2×2 up to scale: (k_r − λ d, λ b)
            let (u, al) = (k_r - lambda * d, lambda * b);
            let norm = (a * u * u + 2.0 * b * u * al + d * al * al).sqrt();
            assert!((((u + 0.2 * al) / norm).abs() - m.at_sensor.abs()).abs() < 1e-9 * m.at_sensor.abs().max(1.0));
        }
        // rocking infinitely stiff recovers the translation-only form
        let stiff = BaseMotion { rocking: Some((3.0e5, 0.05)), ..base };
        let trans = BaseMotion { rocking: None, ..base };
        let (m1, m2) = (
            coupled_modes(&w, &[0.0], &[0.0], &part, &stiff).unwrap(),
            coupled_modes(&w, &[0.0], &[0.0], &part, &trans).unwrap(),
        );
        assert!((m1[0].frequency_hz / m2[0].frequency_hz - 1.0).abs() < 1e-6);
    }

    #[test]
    fn rigid_mass_on_spring_limit() {
        // A bar whose only mode is far above the base: the base mode is sqrt(k_b / (m_b + M)).
        let w = vec![2.0 * std::f64::consts::PI * 1.0e5];
        let part = rigid(2.0, &[0.0], &[0.0], 0.0, 1.0);
        let base = BaseMotion { frequency_hz: 100.0, mass_kg: 8.0, rocking: None };
        let modes = coupled_modes(&w, &[1.0], &[1.0], &part, &base).unwrap();
        let kb = 8.0 * (2.0 * std::f64::consts::PI * 100.0f64).powi(2);
        let expected = (kb / 10.0).sqrt() / (2.0 * std::f64::consts::PI);
        assert!((modes[0].frequency_hz / expected - 1.0).abs() < 1e-12);
        // mass-normalised base motion: u_b = 1/sqrt(m_b + M)
        assert!((modes[0].at_sensor - 1.0 / 10f64.sqrt()).abs() < 1e-12);
        assert!((modes[0].energy_weights[1] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn two_dof_chain_matches_closed_form() {
        // One bar mode as an SDOF (modal mass 1, Γ = 1, M = 1 means the whole mass participates):
        // a 2-DOF chain m1 = m_b on k_b, m2 = 1 on k = ω²: eigenvalues of the classical 2-DOF system.
        let (k, kb, mb) = (4.0e6_f64, 1.0e6_f64, 2.0_f64);
        let w = vec![k.sqrt()];
        let f_b = (kb / mb).sqrt() / (2.0 * std::f64::consts::PI);
        let base = BaseMotion { frequency_hz: f_b, mass_kg: mb, rocking: None };
        let modes = coupled_modes(&w, &[1.0], &[1.0], &rigid(1.0, &[1.0], &[0.0], 0.0, 1.0), &base).unwrap();
        // closed form for masses m2 = 1 (bar, relative coordinate x = u_b + q), m1 = mb (base)
        let (m1, m2) = (mb, 1.0);
        let a = m1 * m2;
        let b = -(m1 * k + m2 * (k + kb));
        let c = k * kb;
        let disc = (b * b - 4.0 * a * c).sqrt();
        let l1 = (-b - disc) / (2.0 * a);
        let l2 = (-b + disc) / (2.0 * a);
        let two_pi = 2.0 * std::f64::consts::PI;
        assert!((modes[0].frequency_hz / (l1.sqrt() / two_pi) - 1.0).abs() < 1e-10);
        assert!((modes[1].frequency_hz / (l2.sqrt() / two_pi) - 1.0).abs() < 1e-10);
        for m in &modes {
            assert!((m.energy_weights.iter().sum::<f64>() - 1.0).abs() < 1e-10);
        }
    }
}
