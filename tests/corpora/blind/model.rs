//! The thesis bar, the concealed effects' structural forms and the model of one configuration.

use super::fe::{BarModel, Housing, MeshSpec, Modes, RigidMass, Section};
use super::filter::Lowpass;
use std::f64::consts::PI;

/// bar diameter [m]
pub const D: f64 = 0.016;
/// Young's modulus [Pa]
pub const E: f64 = 2.0e11;
/// density [kg/m³]
pub const RHO: f64 = 7860.0;
/// section area with the flats [m²]
pub const A0: f64 = 1.64e-4;
/// second moment of area with the flats [m⁴]
pub const I0: f64 = 2.84e-9;
/// Poisson's ratio
pub const NU: f64 = 0.33;
/// clamped length in the bushing [m]
pub const L2: f64 = 0.105;

/// A concealed effect with its drawn parameters (SI units).
#[derive(Clone, Debug)]
pub enum Effect {
    None,
    Timoshenko,
    /// rigid body at the tip: mass, axial offset of its centre beyond the tip, radius of gyration about the centre
    TipMass {
        m: f64,
        e: f64,
        r_g: f64,
    },
    /// accelerometer / mounting block at the sensor: mass, height (rotary inertia m h²/3)
    SensorMass {
        m: f64,
        h: f64,
    },
    /// bushing in three pieces from the mouth backwards
    MouthLand {
        land: f64,
        land_factor: f64,
        rear_frac: f64,
        rear_factor: f64,
    },
    /// rotational spring at the mouth [N·m/rad]
    MouthSpring {
        k_theta: f64,
    },
    /// housing on ground springs: mass [kg], uncoupled frequency [Hz], rocking (J [kg·m²], frequency [Hz]), ζ_h
    Housing {
        mass: f64,
        f_h: f64,
        rocking: Option<(f64, f64)>,
        zeta_h: f64,
    },
    /// dry friction: per-mode ratio of the equivalent Coulomb damping at 1/10 of the initial amplitude to ζ
    Friction {
        ratio: Vec<f64>,
    },
    /// enlarged bore: diameter, start behind the tip, length towards the back, balls (diameter ratio to the bore)
    Hollow {
        d: f64,
        from_tip: f64,
        len: f64,
        ball_ratio: Option<f64>,
    },
    /// accelerometer mounted resonance
    SensorResonance {
        f: f64,
        zeta: f64,
    },
    /// extra undeclared low-pass on the response channel
    ExtraFilter(Lowpass),
}

impl Effect {
    pub fn structural(&self) -> bool {
        !matches!(
            self,
            Effect::None | Effect::Friction { .. } | Effect::SensorResonance { .. } | Effect::ExtraFilter(_)
        )
    }
}

/// What is fixed for a set besides the effect.
#[derive(Clone, Debug)]
pub struct Rig {
    /// true Winkler modulus of the bushing [N/m²]
    pub k_true: f64,
    /// declared (and real) coolant hole diameter [m]
    pub bore: Option<f64>,
    /// declared (and real) sensor mass [kg], a point mass
    pub sensor_mass: Option<f64>,
    /// accelerometer and hammer positions behind the tip [m]
    pub sensor_from_tip: f64,
    pub hammer_from_tip: f64,
}

/// Overhang L1 = (L/D)·D [m] of an L/D given to 0.01 (computed in whole hundredths of a millimetre·16).
pub fn overhang(ld: f64) -> f64 {
    (ld * 100.0).round() * 16.0 / 100_000.0
}

/// Section of the bar with a central bore of diameter d [m] (0 = solid).
pub fn section(d: f64) -> Section {
    let a = A0 - PI * d * d / 4.0;
    let i = I0 - PI * d * d * d * d / 64.0;
    let g = E / (2.0 * (1.0 + NU));
    let kappa = 6.0 * (1.0 + NU) / (7.0 + 6.0 * NU); // Cowper, solid circle
    Section { ei: E * i, rho_a: RHO * a, rho_i: RHO * i, kga: kappa * g * a }
}

/// Cavity of the hollow effect at overhang L1 [m]: (z_start, z_end) [m], stopping 2 mm before the back end.
pub fn cavity(l1: f64, from_tip: f64, len: f64) -> (f64, f64) {
    let tip = L2 + l1;
    let zb = tip - from_tip;
    ((zb - len).max(0.002), zb)
}

/// Ball centres [m] and the ball mass [kg] of the hollow effect: touching balls from the tip-side end.
pub fn balls(za: f64, zb: f64, d_ball: f64) -> (Vec<f64>, f64) {
    let n = ((zb - za) / d_ball + 1e-9).floor() as usize;
    let z = (0..n).map(|i| zb - d_ball * (i as f64 + 0.5)).collect();
    (z, RHO * PI * d_ball * d_ball * d_ball / 6.0)
}

/// The model of overhang L/D = `ld` with bushing modulus `k`: the truth (with the effect) or the user's belief.
pub fn build(rig: &Rig, effect: &Effect, ld: f64, truth: bool, k: f64) -> BarModel {
    let l1 = overhang(ld);
    let length = L2 + l1;
    let zs = length - rig.sensor_from_tip;
    let zh = length - rig.hammer_from_tip;
    let base = section(rig.bore.unwrap_or(0.0));
    let fx = if truth { effect.clone() } else { Effect::None };
    let mut m = BarModel {
        length,
        sections: vec![(0.0, base)],
        foundation: vec![(0.0, L2, k)],
        timoshenko: matches!(fx, Effect::Timoshenko),
        masses: Vec::new(),
        rot_springs: Vec::new(),
        housing: None,
        nodes: vec![zs, zh, L2, length],
        k_mesh: None,
    };
    if let Some(ms) = rig.sensor_mass {
        m.masses.push(RigidMass { z: zs, m: ms, e: 0.0, j: 0.0 });
    }
    match fx {
        Effect::TipMass { m: mt, e, r_g } => {
            m.masses.push(RigidMass { z: length, m: mt, e, j: mt * (r_g * r_g + e * e) });
        }
        Effect::SensorMass { m: mb, h } => m.masses.push(RigidMass { z: zs, m: mb, e: 0.0, j: mb * h * h / 3.0 }),
        Effect::MouthLand { land, land_factor, rear_frac, rear_factor } => {
            let rear = rear_frac * L2;
            m.foundation = vec![(0.0, rear, k * rear_factor), (rear, L2 - land, k), (L2 - land, L2, k * land_factor)];
        }
        Effect::MouthSpring { k_theta } => m.rot_springs.push((L2, k_theta)),
        Effect::Housing { mass, f_h, rocking, .. } => {
            let w = 2.0 * PI * f_h;
            m.housing = Some(Housing {
                mass,
                k_t: mass * w * w,
                rocking: rocking.map(|(j, fr)| (j, j * (2.0 * PI * fr) * (2.0 * PI * fr))),
                z_pivot: L2,
            });
        }
        Effect::Hollow { d, from_tip, len, ball_ratio } => {
            let (za, zb) = cavity(l1, from_tip, len);
            m.sections = vec![(0.0, base), (za, section(d)), (zb, base)];
            if let Some(r) = ball_ratio {
                let (zc, mb) = balls(za, zb, r * d);
                m.masses.extend(zc.into_iter().map(|z| RigidMass { z, m: mb, e: 0.0, j: 0.0 }));
            }
        }
        _ => {}
    }
    m
}

/// Assemble and solve one model.
pub fn solve(model: &BarModel, spec: MeshSpec, with_vectors: bool) -> Result<Modes, String> {
    super::fe::solve(model.assemble(spec, L2), with_vectors)
}
