//! Shared set-up of the impact-damper jobs: the damper's description, its validation, and the construction of the
//! modal impact system (modes from the exact modal solver, Φ at the ball centres, Hertz constant of the pair).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::JobError;
use crate::physics::beam::{BoringBar, ModalSolution};
use crate::physics::contact::{ContactLaw, Elastic, HertzGeometry, combined_modulus_pa, hertz_ball_in_cavity};
use crate::physics::impact::{Ball, BallState, Friction, ImpactSystem, InitialState, ModalDof};

/// Which dissipative law; the restitution comes from the damper.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LawKind {
    Hertz,
    KelvinVoigt,
    HuntCrossley,
    LankaraniNikravesh,
    Flores,
    HuGuo,
}

/// Thesis Eq. (50) offsets: first ball centre at 25 mm + r_b + A + B from the tip, then one diameter + B apart.
pub const EQ50_FIRST_OFFSET_M: f64 = 0.025;
/// A = B = 0.083 mm (Section 4.2.3).
pub const EQ50_A_M: f64 = 0.000083;
pub const EQ50_B_M: f64 = 0.000083;

/// The impact damper: balls in an axial cavity.
#[derive(Debug, Clone, PartialEq)]
pub struct DamperSpec {
    pub balls: usize,
    pub ball_diameter_m: f64,
    pub ball_mass_kg: f64,
    pub ball_youngs_modulus_pa: f64,
    pub ball_poisson_ratio: f64,
    /// Moment of inertia about the bar axis; `None` = solid sphere 2/5 m r².
    pub ball_inertia_kg_m2: Option<f64>,
    pub cavity_diameter_m: f64,
    /// Ball centres, distance from the tip [m]; `None` = Eq. (50).
    pub positions_from_tip_m: Option<Vec<f64>>,
    pub restitution: f64,
    pub friction_coefficient: f64,
    pub friction_regularisation_m_s: f64,
    pub law: LawKind,
    /// Linear stiffness for Kelvin–Voigt [N/m] (ignored by the Hertz-type laws).
    pub kelvin_voigt_stiffness_n_m: f64,
    pub hertz_geometry: HertzGeometry,
    pub gravity_m_s2: [f64; 2],
    pub approach_speed_floor_m_s: f64,
}

impl DamperSpec {
    /// Diametral clearance, cavity Ø − ball Ø [m] (the thesis's "clearance gap", 0.33 mm).
    pub fn diametral_clearance_m(&self) -> f64 {
        self.cavity_diameter_m - self.ball_diameter_m
    }
    /// Radial free travel of a ball centre, half the diametral clearance [m] (0.165 mm).
    pub fn radial_free_travel_m(&self) -> f64 {
        0.5 * self.diametral_clearance_m()
    }
    /// Ball centre distances from the tip [m].
    pub fn positions_m(&self) -> Vec<f64> {
        match &self.positions_from_tip_m {
            Some(p) => p.clone(),
            None => {
                let rb = 0.5 * self.ball_diameter_m;
                (1..=self.balls)
                    .map(|n| EQ50_FIRST_OFFSET_M + rb * (2 * n - 1) as f64 + EQ50_A_M + n as f64 * EQ50_B_M)
                    .collect()
            }
        }
    }
}

fn bad(field: impl Into<String>, reason: String) -> JobError {
    JobError::Invalid { field: field.into(), reason }
}

/// A bar (with or without damper) ready to simulate.
#[derive(Debug, Clone)]
pub struct BuiltSystem {
    pub system: ImpactSystem,
    /// ω1 [rad/s] (the frequency-ratio reference).
    pub omega1_rad_s: f64,
    pub frequencies_hz: Vec<f64>,
    pub phi_tip: Vec<f64>,
    /// Mode-1 static tip deflection per newton, Φ1(tip)²/ω1² [m/N] (the |G| normalisation).
    pub static_mode1_m_per_n: f64,
    /// All-modes static tip deflection per newton, Σ Φ_i(tip)²/ω_i² [m/N].
    pub static_all_modes_m_per_n: f64,
    pub ball_positions_from_tip_m: Vec<f64>,
    pub hertz_constant: f64,
}

/// Validate the damper against the bar and build the modal impact system.
pub fn build(
    bar: &BoringBar,
    modes: usize,
    modal_damping: &[f64],
    damper: Option<&DamperSpec>,
) -> Result<BuiltSystem, JobError> {
    validate(bar, modes, modal_damping, damper)?;
    let model = bar.beam_model()?;
    let sol = ModalSolution::solve(&model, modes)?;
    let tip = bar.tip_z_m();
    let zeta = |i: usize| modal_damping[i.min(modal_damping.len() - 1)];
    let modal: Vec<ModalDof> = sol
        .modes()
        .iter()
        .enumerate()
        .map(|(i, m)| ModalDof { omega_rad_s: m.omega_rad_s, damping_ratio: zeta(i), phi_tip: m.tip_phi })
        .collect();
    let static1 = modal[0].phi_tip.powi(2) / modal[0].omega_rad_s.powi(2);
    let static_all = modal.iter().map(|m| m.phi_tip.powi(2) / m.omega_rad_s.powi(2)).sum();
    let mut balls = Vec::new();
    let mut positions = Vec::new();
    let (mut free_travel, mut k_hertz, mut law) = (1.0, 1.0, ContactLaw::Hertz);
    let mut friction = Friction { coefficient: 0.0, regularisation_speed_m_s: 1e-3 };
    let (mut gravity, mut floor) = ([0.0, -9.81], 1e-4);
    if let Some(d) = damper {
        positions = d.positions_m();
        let rb = 0.5 * d.ball_diameter_m;
        let inertia = d.ball_inertia_kg_m2.unwrap_or(0.4 * d.ball_mass_kg * rb * rb);
        for p in &positions {
            let phi = (0..modes).map(|i| sol.phi(i, tip - p)).collect::<Result<Vec<_>, _>>()?;
            balls.push(Ball { mass_kg: d.ball_mass_kg, radius_m: rb, inertia_kg_m2: inertia, phi });
        }
        free_travel = d.radial_free_travel_m();
        let e_star = combined_modulus_pa(
            Elastic { youngs_modulus_pa: d.ball_youngs_modulus_pa, poisson_ratio: d.ball_poisson_ratio },
            Elastic {
                youngs_modulus_pa: bar.bar.material.youngs_modulus_pa,
                poisson_ratio: bar.bar.material.poisson_ratio,
            },
        );
        k_hertz = hertz_ball_in_cavity(d.hertz_geometry, rb, 0.5 * d.cavity_diameter_m, e_star);
        let e = d.restitution;
        law = match d.law {
            LawKind::Hertz => ContactLaw::Hertz,
            LawKind::KelvinVoigt => {
                ContactLaw::kelvin_voigt_from_restitution(d.kelvin_voigt_stiffness_n_m, e, d.ball_mass_kg)
            }
            LawKind::HuntCrossley => ContactLaw::HuntCrossley { restitution: e },
            LawKind::LankaraniNikravesh => ContactLaw::LankaraniNikravesh { restitution: e },
            LawKind::Flores => ContactLaw::Flores { restitution: e },
            LawKind::HuGuo => ContactLaw::HuGuo { restitution: e },
        };
        friction =
            Friction { coefficient: d.friction_coefficient, regularisation_speed_m_s: d.friction_regularisation_m_s };
        gravity = d.gravity_m_s2;
        floor = d.approach_speed_floor_m_s;
    }
    let system = ImpactSystem {
        modes: modal.clone(),
        balls,
        free_travel_m: free_travel,
        hertz_constant: k_hertz,
        law,
        friction,
        gravity_m_s2: gravity,
        approach_speed_floor_m_s: floor,
    };
    system.validate().map_err(|e| bad("damper", e.to_string()))?;
    Ok(BuiltSystem {
        omega1_rad_s: modal[0].omega_rad_s,
        frequencies_hz: modal.iter().map(|m| m.omega_rad_s / (2.0 * std::f64::consts::PI)).collect(),
        phi_tip: modal.iter().map(|m| m.phi_tip).collect(),
        system,
        static_mode1_m_per_n: static1,
        static_all_modes_m_per_n: static_all,
        ball_positions_from_tip_m: positions,
        hertz_constant: k_hertz,
    })
}

/// Check the damping ratios and the damper against the bar without solving anything (used at submission).
pub fn validate(
    bar: &BoringBar,
    modes: usize,
    modal_damping: &[f64],
    damper: Option<&DamperSpec>,
) -> Result<(), JobError> {
    if modal_damping.is_empty() || (modal_damping.len() != 1 && modal_damping.len() != modes) {
        return Err(bad("modal_damping", format!("give 1 or {modes} damping ratios, got {}", modal_damping.len())));
    }
    for (i, z) in modal_damping.iter().enumerate() {
        if !(z.is_finite() && *z > 0.0 && *z < 1.0) {
            return Err(bad(format!("modal_damping[{i}]"), format!("must be in (0, 1), got {z}")));
        }
    }
    match damper {
        Some(d) => validate_damper(d, bar),
        None => Ok(()),
    }
}

fn validate_damper(d: &DamperSpec, bar: &BoringBar) -> Result<(), JobError> {
    let pos = |f: &str, v: f64, max: f64| -> Result<(), JobError> {
        if !(v.is_finite() && v > 0.0 && v <= max) {
            return Err(bad(format!("damper.{f}"), format!("must be in (0, {max}], got {v}")));
        }
        Ok(())
    };
    if d.balls == 0 || d.balls > 200 {
        return Err(bad("damper.balls", format!("must be 1…200, got {}", d.balls)));
    }
    pos("ball_diameter_m", d.ball_diameter_m, 1.0)?;
    pos("cavity_diameter_m", d.cavity_diameter_m, 1.0)?;
    pos("ball_mass_kg", d.ball_mass_kg, 10.0)?;
    pos("ball_youngs_modulus_pa", d.ball_youngs_modulus_pa, 2e12)?;
    if !(d.ball_poisson_ratio.is_finite() && d.ball_poisson_ratio > -1.0 && d.ball_poisson_ratio < 0.5) {
        return Err(bad("damper.ball_poisson_ratio", format!("must lie in (-1, 0.5), got {}", d.ball_poisson_ratio)));
    }
    if let Some(j) = d.ball_inertia_kg_m2 {
        pos("ball_inertia_kg_m2", j, 1.0)?;
    }
    if d.ball_diameter_m >= d.cavity_diameter_m {
        return Err(bad(
            "damper.ball_diameter_m",
            format!("the ball (Ø{} m) must be smaller than the cavity (Ø{} m)", d.ball_diameter_m, d.cavity_diameter_m),
        ));
    }
    if d.cavity_diameter_m >= bar.bar.diameter_m {
        return Err(bad(
            "damper.cavity_diameter_m",
            format!("the cavity (Ø{} m) must be smaller than the bar (Ø{} m)", d.cavity_diameter_m, bar.bar.diameter_m),
        ));
    }
    if !(d.restitution.is_finite() && d.restitution > 0.0 && d.restitution <= 1.0) {
        return Err(bad("damper.restitution", format!("must be in (0, 1], got {}", d.restitution)));
    }
    if !(d.friction_coefficient.is_finite() && d.friction_coefficient >= 0.0 && d.friction_coefficient <= 2.0) {
        return Err(bad("damper.friction_coefficient", format!("must be in [0, 2], got {}", d.friction_coefficient)));
    }
    pos("friction_regularisation_m_s", d.friction_regularisation_m_s, 1.0)?;
    pos("approach_speed_floor_m_s", d.approach_speed_floor_m_s, 1.0)?;
    if d.law == LawKind::KelvinVoigt {
        pos("kelvin_voigt_stiffness_n_m", d.kelvin_voigt_stiffness_n_m, 1e15)?;
    }
    if d.gravity_m_s2.iter().any(|g| !g.is_finite() || g.abs() > 1e3) {
        return Err(bad("damper.gravity_m_s2", "must be finite and |g| <= 1000 m/s²".into()));
    }
    let positions = d.positions_m();
    if let Some(p) = &d.positions_from_tip_m
        && p.len() != d.balls
    {
        return Err(bad("damper.positions_from_tip_m", format!("needs {} positions, got {}", d.balls, p.len())));
    }
    let rb = 0.5 * d.ball_diameter_m;
    let tip = bar.tip_z_m();
    for (i, p) in positions.iter().enumerate() {
        let field = if d.positions_from_tip_m.is_some() {
            format!("damper.positions_from_tip_m[{i}]")
        } else {
            "damper.balls".to_string()
        };
        if !p.is_finite() || *p < rb || *p > tip - rb {
            return Err(bad(
                field,
                format!("ball centre {p} m from the tip lies outside the bar (needs {rb} … {} m)", tip - rb),
            ));
        }
    }
    let mut sorted: Vec<(usize, f64)> = positions.iter().copied().enumerate().collect();
    sorted.sort_by(|a, b| a.1.total_cmp(&b.1));
    for w in sorted.windows(2) {
        if w[1].1 - w[0].1 < d.ball_diameter_m * (1.0 - 1e-9) {
            return Err(bad(
                format!("damper.positions_from_tip_m[{}]", w[1].0),
                format!(
                    "balls at {} m and {} m from the tip overlap (centres closer than Ø{} m)",
                    w[0].1, w[1].1, d.ball_diameter_m
                ),
            ));
        }
    }
    Ok(())
}

/// Seeded initial state of ensemble member `member`: bar at rest, balls at rest, uniformly spread over 90 % of the
/// free-travel disk. The seed depends only on (seed, member), so every frequency point of a sweep starts member k
/// from the same ball positions (common random numbers) and the result is independent of scheduling.
pub fn initial_state(sys: &ImpactSystem, seed: u64, member: usize) -> InitialState {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (member as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let r_max = 0.9 * sys.free_travel_m;
    let balls = sys
        .balls
        .iter()
        .map(|_| {
            let r = r_max * rng.random::<f64>().sqrt();
            let th = 2.0 * std::f64::consts::PI * rng.random::<f64>();
            BallState { x_m: r * th.cos(), y_m: r * th.sin(), vx_m_s: 0.0, vy_m_s: 0.0, spin_rad_s: 0.0 }
        })
        .collect();
    InitialState::new(vec![0.0; sys.n_q()], vec![0.0; sys.n_q()], balls)
}
