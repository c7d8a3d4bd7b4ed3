//! Drawing the concealed effect's parameters, and how the truth describes them.

use super::chain::{Chain, Extras};
use super::dmath as dm;
use super::filter::{Family, Lowpass, Resonance};
use super::model::Effect;
use super::rnd::Rnd;
use serde_json::{Value, json};

/// The fixed effect names (as written in truth.json).
pub const NAMES: [&str; 10] = [
    "timoshenko",
    "tip_mass",
    "sensor_mass",
    "clamp_mouth_land",
    "clamp_mouth_spring",
    "machine_base_mode",
    "amplitude_dependent_damping",
    "hollow_with_balls",
    "sensor_resonance",
    "anti_alias_filter",
];

/// Number of per-mode factors drawn (modal damping spread, friction ratios); mode k uses entry k mod this.
pub const PER_MODE: usize = 48;

/// What the effect draw needs to know about the set.
pub struct Context<'a> {
    pub chain: &'a Chain,
    /// first bending frequencies [Hz] of the effect-free bar at every overhang (true k)
    pub f1: &'a [f64],
    /// highest effect-free bar mode below the declared anti-alias corner [Hz] (over all overhangs)
    pub f_top: f64,
}

/// Draw the parameters of effect `name`. `None` means the draw is impossible with this chain (redraw the chain).
pub fn draw(name: &str, cx: &Context, r: &mut Rnd) -> Option<Effect> {
    Some(match name {
        "timoshenko" => Effect::Timoshenko,
        "tip_mass" => {
            Effect::TipMass { m: r.uniform(0.005, 0.015), e: r.uniform(0.003, 0.010), r_g: r.uniform(0.002, 0.005) }
        }
        "sensor_mass" => Effect::SensorMass { m: r.uniform(0.005, 0.015), h: r.uniform(0.008, 0.015) },
        "clamp_mouth_land" => Effect::MouthLand {
            land: r.uniform(0.003, 0.012),
            land_factor: r.log_uniform(5.0, 20.0),
            rear_frac: r.uniform(0.3, 0.6),
            rear_factor: r.uniform(0.3, 0.8),
        },
        "clamp_mouth_spring" => Effect::MouthSpring { k_theta: r.log_uniform(1e4, 2e5) },
        "machine_base_mode" => {
            let lo = cx.f1.iter().fold(f64::INFINITY, |a, b| a.min(*b));
            let hi = cx.f1.iter().fold(0.0, |a: f64, b| a.max(*b));
            let mass = r.log_uniform(0.3, 3.0);
            let f_h = r.log_uniform(lo * 1.03, hi / 1.03);
            let rocking = r.chance(0.5).then(|| (r.log_uniform(1e-4, 1e-3), f_h * r.uniform(1.2, 2.5)));
            Effect::Housing { mass, f_h, rocking, zeta_h: r.uniform(0.01, 0.05) }
        }
        "amplitude_dependent_damping" => {
            Effect::Friction { ratio: (0..PER_MODE).map(|_| r.uniform(0.5, 2.0)).collect() }
        }
        "hollow_with_balls" => Effect::Hollow {
            d: r.uniform(0.006, 0.010),
            from_tip: r.uniform(0.020, 0.030),
            len: r.uniform(0.100, 0.180),
            ball_ratio: r.chance(0.5).then(|| r.uniform(0.90, 0.97)),
        },
        "sensor_resonance" => {
            let f = r.uniform(1.3, 3.0) * cx.f_top;
            let zeta = r.uniform(0.01, 0.05);
            if f > 0.45 * cx.chain.fs {
                return None;
            }
            Effect::SensorResonance { f, zeta }
        }
        "anti_alias_filter" => {
            let family = if r.chance(0.5) { Family::Butterworth } else { Family::Bessel };
            let order = 2 + r.index(5);
            Effect::ExtraFilter(Lowpass { family, order, corner_hz: r.uniform(0.5, 1.5) * cx.f_top })
        }
        _ => return None,
    })
}

/// The response-channel dynamics of a chain effect.
pub fn extras(e: &Effect) -> Extras {
    match e {
        Effect::SensorResonance { f, zeta } => {
            Extras { resonance: Some(Resonance { f_hz: *f, zeta: *zeta }), extra: None }
        }
        Effect::ExtraFilter(l) => Extras { resonance: None, extra: Some(*l) },
        _ => Extras::default(),
    }
}

/// Whether the draw has free parameters (else redrawing it is pointless).
pub fn has_parameters(name: &str) -> bool {
    name != "timoshenko"
}

/// A sentence on the form, and the parameters with units in the keys.
pub fn describe(e: &Effect, declared_sensor: Option<f64>) -> (String, Value) {
    match e {
        Effect::None => ("nothing concealed: the declared model with the true bushing modulus".into(), json!({})),
        Effect::Timoshenko => (
            "Timoshenko beam everywhere: shear area kappa*A with Cowper kappa = 6(1+nu)/(7+6nu), G = E/(2(1+nu)), \
             rotary inertia rho*I per length"
                .into(),
            json!({"kappa": 6.0 * 1.33 / (7.0 + 6.0 * 0.33), "G_Pa": 2.0e11 / 2.66}),
        ),
        Effect::TipMass { m, e, r_g } => (
            "rigid body fixed to the tip, its centre of mass offset axially beyond the tip: mass matrix \
             m[[1, e], [e, e^2 + r_g^2]] on the tip's (v, theta)"
                .into(),
            json!({"mass_kg": m, "offset_beyond_tip_m": e, "radius_of_gyration_m": r_g,
                   "rotary_inertia_about_tip_kg_m2": m * (r_g * r_g + e * e)}),
        ),
        Effect::SensorMass { m, h } => (
            "accelerometer mounting block at the sensor position: point mass with rotary inertia m*h^2/3 \
             (the declared sensor mass, if any, is there as well)"
                .into(),
            json!({"block_mass_kg": m, "block_height_m": h, "rotary_inertia_kg_m2": m * h * h / 3.0,
                   "declared_sensor_mass_kg": declared_sensor,
                   "total_sensor_mass_kg": m + declared_sensor.unwrap_or(0.0)}),
        ),
        Effect::MouthLand { land, land_factor, rear_frac, rear_factor } => (
            "bushing in three pieces from the mouth backwards: a hard land, the middle at k, a soft rear".into(),
            json!({"land_length_m": land, "land_modulus_factor": land_factor,
                   "rear_length_m": rear_frac * super::model::L2, "rear_length_fraction_of_L2": rear_frac,
                   "rear_modulus_factor": rear_factor}),
        ),
        Effect::MouthSpring { k_theta } => (
            "rotational spring to ground at the clamp mouth node (z = L2), bushing uniform".into(),
            json!({"k_theta_n_m_per_rad": k_theta}),
        ),
        Effect::Housing { mass, f_h, rocking, zeta_h } => (
            "the bushing is carried by a rigid housing on a ground spring (and a rocking spring about the mouth); \
             the Winkler foundation acts on bar minus housing; modal damping mixed by the housing's share of the \
             kinetic energy"
                .into(),
            json!({"housing_mass_kg": mass, "housing_uncoupled_frequency_hz": f_h,
                   "ground_spring_n_m": mass * dm::powi(2.0 * std::f64::consts::PI * f_h, 2),
                   "rocking_inertia_kg_m2": rocking.map(|r| r.0),
                   "rocking_uncoupled_frequency_hz": rocking.map(|r| r.1),
                   "rocking_spring_n_m_per_rad": rocking.map(|r| r.0 * dm::powi(2.0 * std::f64::consts::PI * r.1, 2)),
                   "housing_zeta": zeta_h}),
        ),
        Effect::Friction { .. } => (
            "dry (Coulomb) friction at the clamp: every mode below the anti-alias corner has a constant friction \
             force -F_c sign(dq/dt) on its mass-normalised coordinate besides its viscous damping; the same F_c at \
             every overhang"
                .into(),
            json!({}),
        ),
        Effect::Hollow { d, from_tip, len, ball_ratio } => (
            "the declared coolant hole is enlarged over a length of the bar; optionally touching steel balls in it \
             (lumped masses at their centres, no stiffness)"
                .into(),
            json!({"enlarged_bore_diameter_m": d, "enlarged_from_tip_m": from_tip, "enlarged_length_m": len,
                   "ball_diameter_m": ball_ratio.map(|r| r * d), "ball_to_bore_ratio": ball_ratio}),
        ),
        Effect::SensorResonance { f, zeta } => (
            "accelerometer mounted resonance on the response channel: 1/(1 - r^2 + 2i zeta_s r), r = f/f_s".into(),
            json!({"f_s_hz": f, "zeta_s": zeta}),
        ),
        Effect::ExtraFilter(l) => (
            "an undeclared analog low-pass (signal conditioner) on the response channel only; corner = -3 dB".into(),
            json!({"type": l.family.name(), "order": l.order, "corner_hz": l.corner_hz}),
        ),
    }
}
