//! The closed library of left-out physics: one [`Candidate`] variant per hypothesis, each a parametrised
//! [`Extension`] of the baseline model with physical bounds.
//!
//! A candidate only *describes* its extension (parameters, bounds, start values, plain words); the forward model
//! ([`super::forward`]) knows how to evaluate an [`Extension`], so adding a hypothesis is adding one variant here
//! (its arms in `name`, `parameters`, `extend` and `explain`), plus an `Extension` field if it needs a new kind
//! of physics.
//!
//! | variant | physics | parameters |
//! |---|---|---|
//! | `Timoshenko` | shear deformation + rotary inertia (κ from the bar) | — |
//! | `TipMass` | head/insert/screw at the tip | m [kg], J [kg·m²] |
//! | `SensorMass` | accelerometer mass at the record's sensor position | m [kg] |
//! | `ClampMouthLand` | non-uniform clamp: a stiffer land of the bushing at the mouth (two segments) | l [m], k_land/k |
//! | `ClampMouthSpring` | rotational spring at the clamp mouth (Winkler: added; rigid clamp: replaces the rigid rotation) | k_r [N·m/rad] |
//! | `MachineBaseMode` | the clamp carried by a base mass on a spring (turret/machine mode), coupled substructure; a second form also rocks about the mouth | f_b [Hz], m_b [kg], ζ_b (+ f_r [Hz], J_b [kg·m²]) |
//! | `AmplitudeDependentDamping` | friction, as forms ([`Friction`]): micro-slip ζ_k = ζ_k0 + γ·X_k (X_k the mode's displacement amplitude at the sensor); dry friction ζ_k0 + c/X_k; one modal force F on every mode; one force F_j per mode (a joint's friction projected on each mode) | γ [1/m]; c [m]; F [N/√kg]; F_1…F_m |
//! | `HollowWithBalls` | the bar is bored (cavity geometry in the options; a second form fits the bore's length) and carries lumped ball masses | d_i [m], (ℓ [m],) fill [-] |
//! | `SensorResonance` | mounted-accelerometer resonance, gain 1/|1 − r² + 2iζ_s r| on the response | f_s [Hz] |
//! | `AntiAliasFilter` | a Butterworth low-pass on the response channel only; its order unknown (2, 4, 6 and 8 fitted as forms) unless the options fix it | f_c [Hz] |

use super::friction::{COULOMB_MODE_FORCE, COULOMB_PER_MODE_FIRST};
pub use super::friction::{FRICTION_MODES_MAX, Friction};

/// How a bounded parameter is searched: on a linear or a logarithmic axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    Linear,
    Log,
}

/// Fixed geometry of the hollow-bar candidate (the impact-damper cavity of the thesis by default).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CavityGeometry {
    /// Distance from the tip to the cavity's near end [m]; default 0.025 (thesis Eq. 50).
    pub start_from_tip_m: f64,
    /// Cavity length [m], cut at 2 mm before the back end of short bars; default 0.18.
    pub length_m: f64,
    /// Spacing of the lumped ball masses [m]; default 0.00833 (ball Ø8 mm + clearance).
    pub ball_pitch_m: f64,
}

impl Default for CavityGeometry {
    fn default() -> Self {
        Self { start_from_tip_m: 0.025, length_m: 0.18, ball_pitch_m: 0.00833 }
    }
}

/// Whether a bored-bar parameter list is the second form, with the bore's length fitted ([`Candidate::forms`]).
fn fits_bore_length(params: &[ParamDef]) -> bool {
    params.get(1).is_some_and(|p| p.name == "bore_length_m")
}

/// One hypothesis of left-out physics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Candidate {
    Timoshenko,
    TipMass,
    SensorMass,
    ClampMouthLand,
    ClampMouthSpring,
    MachineBaseMode,
    AmplitudeDependentDamping,
    HollowWithBalls,
    SensorResonance,
    AntiAliasFilter,
}

/// A candidate's parameter: name, unit, bounds, axis and start values for the multi-start search.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamDef {
    pub name: &'static str,
    pub unit: &'static str,
    pub min: f64,
    pub max: f64,
    pub scale: Scale,
    /// Start values (inside the bounds) tried by the coarse scan before the local fit.
    pub starts: Vec<f64>,
    /// The value at which the effect vanishes (or nearly: the candidate then equals the baseline); always scanned.
    pub null: f64,
}

/// Facts about the problem that decide a candidate's applicability and scale its bounds.
#[derive(Debug, Clone, PartialEq)]
pub struct CandidateContext {
    pub all_winkler: bool,
    pub baseline_timoshenko: bool,
    pub any_bore: bool,
    /// Largest coolant hole (along the whole bar) over the records [m]; 0 if none.
    pub coolant_hole_m: f64,
    /// Largest beam mass over the records [kg].
    pub bar_mass_max_kg: f64,
    pub diameter_m: f64,
    /// E·I of the first record [N·m²].
    pub bending_stiffness_n_m2: f64,
    pub overhang_min_m: f64,
    /// Shortest mouth-side clamp segment over the records [m] (Winkler clamps).
    pub mouth_segment_min_m: f64,
    pub measured_min_hz: f64,
    pub measured_max_hz: f64,
    /// Largest sensor distance from the tip over the records [m].
    pub sensor_max_from_tip_m: f64,
    pub has_amplitude_features: bool,
    pub has_damping_windows: bool,
    /// Some configuration has two or more records (e.g. a soft repeat hit).
    pub has_repeat_configurations: bool,
    pub damping_fitted: bool,
    /// Mean measured damping ratio.
    pub mean_damping: f64,
    /// Largest displacement amplitude at the sensor in the damping windows or at the start of a decay [m].
    pub max_window_displacement_m: f64,
    /// Range over the measured modes of πω²/(2|Φ(sensor)|) [N/(√kg·m)]: a dry-friction decrement c [m] times it is
    /// the modal friction force (empty range (∞, 0) without modal constants).
    pub modal_force_per_decrement: (f64, f64),
    /// Frequencies of the baseline's worst-fitting measured modes (seeds for the base-mode search).
    pub suspicious_hz: Vec<f64>,
    /// Length of the declared cavity geometry (the options') [m]: the bored-bar candidate's second form frees it.
    pub cavity_length_m: f64,
    /// Butterworth orders the undeclared low-pass is fitted with, one form each (the options' order, or 2, 4, 6, 8).
    pub anti_alias_orders: Vec<u32>,
    /// Measured modes (by number within a record) that carry damping features: the per-mode friction form's forces.
    pub friction_modes: usize,
}

/// The undeclared low-pass's cut-off parameter, one name per Butterworth order (the form carries its order in its
/// parameter's name, as the other candidates' forms do).
const ANTI_ALIAS_CUTOFF: [&str; 8] = [
    "cutoff_hz_order_1",
    "cutoff_hz_order_2",
    "cutoff_hz_order_3",
    "cutoff_hz_order_4",
    "cutoff_hz_order_5",
    "cutoff_hz_order_6",
    "cutoff_hz_order_7",
    "cutoff_hz_order_8",
];

/// The Butterworth order of an anti-alias form's cut-off parameter (4 for an unknown name).
fn anti_alias_order_of(name: Option<&str>) -> u32 {
    name.and_then(|n| ANTI_ALIAS_CUTOFF.iter().position(|x| *x == n)).map_or(4, |i| i as u32 + 1)
}

/// The extension a candidate (or a pair) makes to the baseline; `None`/`false` = not extended.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Extension {
    pub timoshenko: bool,
    /// Added tip mass [kg] and rotary inertia [kg·m²].
    pub tip_mass: Option<(f64, f64)>,
    /// Mass at each record's sensor position [kg].
    pub sensor_mass_kg: Option<f64>,
    /// Mouth land length [m] and its modulus over the clamp's.
    pub mouth_land: Option<(f64, f64)>,
    /// Rotational spring at the mouth [N·m/rad].
    pub mouth_spring_n_m_rad: Option<f64>,
    /// Base (machine) mode under the clamp.
    pub base: Option<BaseMode>,
    /// Amplitude-dependent (friction) damping and its form.
    pub friction: Option<Friction>,
    /// Cavity inner diameter [m] and ball fill fraction, with the fixed geometry.
    pub cavity: Option<(f64, f64, CavityGeometry)>,
    pub sensor_resonance_hz: Option<f64>,
    /// Undeclared low-pass on the response: cut-off [Hz] and Butterworth order.
    pub anti_alias: Option<(f64, u32)>,
}

/// The base under the clamp: uncoupled translation frequency f_b [Hz] and mass m_b [kg], and optionally rocking
/// about the mouth: uncoupled frequency f_r [Hz] and rotary inertia J_b [kg·m²].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseMotion {
    pub frequency_hz: f64,
    pub mass_kg: f64,
    pub rocking: Option<(f64, f64)>,
}

/// The machine base carrying the clamp: its rigid motions (translation, and rocking in the second form) and the
/// base's damping ratio.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseMode {
    pub motion: BaseMotion,
    pub damping_ratio: f64,
}

impl Extension {
    /// True if the beam itself changes (a modal solve per record is needed).
    pub fn is_structural(&self) -> bool {
        self.timoshenko
            || self.tip_mass.is_some()
            || self.sensor_mass_kg.is_some()
            || self.mouth_land.is_some()
            || self.mouth_spring_n_m_rad.is_some()
            || self.cavity.is_some()
    }
}

fn log_starts(min: f64, max: f64, n: usize) -> Vec<f64> {
    let (a, b) = (min.ln(), max.ln());
    (0..n).map(|i| (a + (b - a) * (i as f64 + 0.5) / n as f64).exp()).collect()
}

fn lin_starts(min: f64, max: f64, fractions: &[f64]) -> Vec<f64> {
    fractions.iter().map(|f| min + (max - min) * f).collect()
}

impl Candidate {
    /// Every candidate, in a fixed order.
    pub const ALL: [Candidate; 10] = [
        Candidate::Timoshenko,
        Candidate::TipMass,
        Candidate::SensorMass,
        Candidate::ClampMouthLand,
        Candidate::ClampMouthSpring,
        Candidate::MachineBaseMode,
        Candidate::AmplitudeDependentDamping,
        Candidate::HollowWithBalls,
        Candidate::SensorResonance,
        Candidate::AntiAliasFilter,
    ];

    /// The job document's name.
    pub fn name(&self) -> &'static str {
        match self {
            Candidate::Timoshenko => "timoshenko",
            Candidate::TipMass => "tip_mass",
            Candidate::SensorMass => "sensor_mass",
            Candidate::ClampMouthLand => "clamp_mouth_land",
            Candidate::ClampMouthSpring => "clamp_mouth_spring",
            Candidate::MachineBaseMode => "machine_base_mode",
            Candidate::AmplitudeDependentDamping => "amplitude_dependent_damping",
            Candidate::HollowWithBalls => "hollow_with_balls",
            Candidate::SensorResonance => "sensor_resonance",
            Candidate::AntiAliasFilter => "anti_alias_filter",
        }
    }

    /// Parse a job-document name.
    pub fn from_name(name: &str) -> Option<Candidate> {
        Candidate::ALL.into_iter().find(|c| c.name() == name)
    }

    /// The physics in plain words.
    pub fn description(&self) -> &'static str {
        match self {
            Candidate::Timoshenko => "shear deformation and rotary inertia of the bar (Timoshenko beam)",
            Candidate::TipMass => "a mass with rotary inertia at the tip (head, insert, screw)",
            Candidate::SensorMass => "the accelerometer's mass at the sensor position",
            Candidate::ClampMouthLand => "a non-uniform clamp: a stiffer land of the bushing at the mouth",
            Candidate::ClampMouthSpring => "a rotational spring at the clamp mouth",
            Candidate::MachineBaseMode => "the clamp carried by a base mass on a spring (a machine/turret mode)",
            Candidate::AmplitudeDependentDamping => "friction damping that grows with the vibration amplitude",
            Candidate::HollowWithBalls => "a bored (hollow) bar carrying lumped ball masses",
            Candidate::SensorResonance => "the mounted resonance of the accelerometer amplifying high modes",
            Candidate::AntiAliasFilter => "a low-pass (anti-alias) filter on the response channel only",
        }
    }

    /// Parameters with bounds and starts, or why the candidate does not apply to this problem.
    pub fn parameters(&self, c: &CandidateContext) -> Result<Vec<ParamDef>, String> {
        let m = c.bar_mass_max_kg;
        let d = c.diameter_m;
        Ok(match self {
            Candidate::Timoshenko => {
                if c.baseline_timoshenko {
                    return Err("the baseline already is a Timoshenko beam".into());
                }
                vec![]
            }
            Candidate::TipMass => vec![
                ParamDef {
                    name: "mass_kg",
                    unit: "kg",
                    min: 0.0,
                    max: m,
                    scale: Scale::Linear,
                    starts: lin_starts(0.0, m, &[0.01, 0.05, 0.2]),
                    null: 0.0,
                },
                ParamDef {
                    name: "rotary_inertia_kg_m2",
                    unit: "kg*m^2",
                    min: 0.0,
                    max: m * d * d,
                    scale: Scale::Linear,
                    starts: lin_starts(0.0, m * d * d, &[0.002, 0.05]),
                    null: 0.0,
                },
            ],
            Candidate::SensorMass => {
                if c.sensor_max_from_tip_m < 1e-3 {
                    return Err("every sensor sits at the tip: a sensor mass is a tip mass (see tip_mass)".into());
                }
                vec![ParamDef {
                    name: "mass_kg",
                    unit: "kg",
                    min: 0.0,
                    max: 0.5 * m,
                    scale: Scale::Linear,
                    starts: lin_starts(0.0, 0.5 * m, &[0.01, 0.05, 0.2]),
                    null: 0.0,
                }]
            }
            Candidate::ClampMouthLand => {
                if !c.all_winkler {
                    return Err("needs a Winkler (bushing) clamp in every record".into());
                }
                let lmax = 0.5 * c.mouth_segment_min_m;
                vec![
                    ParamDef {
                        name: "land_length_m",
                        unit: "m",
                        min: 0.02 * lmax,
                        max: lmax,
                        scale: Scale::Linear,
                        starts: lin_starts(0.02 * lmax, lmax, &[0.1, 0.4, 0.8]),
                        null: 0.5 * lmax,
                    },
                    ParamDef {
                        name: "land_modulus_ratio",
                        unit: "-",
                        min: 1.0,
                        max: 1000.0,
                        scale: Scale::Log,
                        starts: vec![2.0, 10.0, 100.0],
                        null: 1.0,
                    },
                ]
            }
            Candidate::ClampMouthSpring => {
                let scale = c.bending_stiffness_n_m2 / c.overhang_min_m;
                vec![ParamDef {
                    name: "stiffness_n_m_rad",
                    unit: "N*m/rad",
                    min: 1e-3 * scale,
                    max: 1e3 * scale,
                    scale: Scale::Log,
                    starts: log_starts(1e-3 * scale, 1e3 * scale, 5),
                    null: if c.all_winkler { 1e-3 * scale } else { 1e3 * scale },
                }]
            }
            Candidate::MachineBaseMode => {
                let (lo, hi) = (0.2 * c.measured_min_hz, 3.0 * c.measured_max_hz);
                let mut fs = log_starts(lo, hi, 6);
                fs.extend(c.suspicious_hz.iter().copied().filter(|f| *f > lo && *f < hi));
                let mut v = vec![
                    ParamDef {
                        name: "frequency_hz",
                        unit: "Hz",
                        min: lo,
                        max: hi,
                        scale: Scale::Log,
                        starts: fs,
                        null: hi,
                    },
                    ParamDef {
                        name: "mass_kg",
                        unit: "kg",
                        min: 0.1 * m,
                        max: 1000.0 * m,
                        scale: Scale::Log,
                        starts: vec![1.0 * m, 10.0 * m],
                        null: 1000.0 * m,
                    },
                ];
                if c.damping_fitted {
                    v.push(ParamDef {
                        name: "damping_ratio",
                        unit: "-",
                        min: 0.002,
                        max: 0.2,
                        scale: Scale::Log,
                        starts: vec![0.02],
                        null: 0.02,
                    });
                }
                v
            }
            Candidate::AmplitudeDependentDamping => {
                if !(c.damping_fitted && (c.has_damping_windows || c.has_repeat_configurations)) {
                    return Err("needs modal damping declared uncertain and damping measured over time windows of a \
                                decay or at two hit levels of one configuration"
                        .into());
                }
                let g = c.mean_damping / c.max_window_displacement_m;
                vec![ParamDef {
                    name: "gain_per_m",
                    unit: "1/m",
                    min: 1e-3 * g,
                    max: 1e2 * g,
                    scale: Scale::Log,
                    starts: log_starts(1e-3 * g, 1e2 * g, 5),
                    null: 1e-3 * g,
                }]
            }
            Candidate::HollowWithBalls => {
                if c.any_bore {
                    return Err("the baseline bar already has a partial bore (cavity)".into());
                }
                // a coolant hole along the bar is enlarged: the bore starts just wider than it
                let lo = (0.1 * d).max(1.05 * c.coolant_hole_m);
                vec![
                    ParamDef {
                        name: "inner_diameter_m",
                        unit: "m",
                        min: lo,
                        max: 0.8 * d,
                        scale: Scale::Linear,
                        starts: lin_starts(lo, 0.8 * d, &[0.3, 0.7]),
                        null: lo,
                    },
                    ParamDef {
                        name: "ball_fill",
                        unit: "-",
                        min: 0.0,
                        max: 1.0,
                        scale: Scale::Linear,
                        starts: vec![0.2, 0.6],
                        null: 0.65,
                    },
                ]
            }
            Candidate::SensorResonance => {
                if !c.has_amplitude_features {
                    return Err("needs FRF amplitudes (impact recordings with force, or FRFs)".into());
                }
                // the resonance may lie inside the measured band: it then shows as a line of its own at f_s in
                // every record (the forward model offers it to the matching), and the modes above it roll off
                let (lo, hi) = (c.measured_min_hz, 30.0 * c.measured_max_hz);
                let mut starts = log_starts(lo, hi, 5);
                starts.extend(c.suspicious_hz.iter().copied().filter(|f| *f > lo && *f < hi));
                vec![ParamDef {
                    name: "frequency_hz",
                    unit: "Hz",
                    min: lo,
                    max: hi,
                    scale: Scale::Log,
                    starts,
                    null: hi,
                }]
            }
            Candidate::AntiAliasFilter => {
                if !c.has_amplitude_features {
                    return Err("needs FRF amplitudes (impact recordings with force, or FRFs)".into());
                }
                let (lo, hi) = (0.3 * c.measured_max_hz, 10.0 * c.measured_max_hz);
                let order = c.anti_alias_orders.first().copied().unwrap_or(4).clamp(1, 8);
                vec![ParamDef {
                    name: ANTI_ALIAS_CUTOFF[order as usize - 1],
                    unit: "Hz",
                    min: lo,
                    max: hi,
                    scale: Scale::Log,
                    starts: log_starts(lo, hi, 5),
                    null: hi,
                }]
            }
        })
    }

    /// The alternative parametrisations (forms) of this candidate that are fitted in turn, the best kept: friction as
    /// micro-slip (ζ₀ + γX), as dry Coulomb friction with one decrement at the sensor (ζ₀ + c/X) and as dry friction
    /// of one modal force (c = 2F|Φ(sensor)|/(πω²) per mode and overhang); two bored-bar forms; the machine base
    /// translating, or translating and rocking about the mouth; one form for the others.
    pub fn forms(&self, c: &CandidateContext) -> Result<Vec<Vec<ParamDef>>, String> {
        let first = self.parameters(c)?;
        if *self == Candidate::HollowWithBalls {
            // the bore's length is often not known either (a coolant hole enlarged over part of the bar): a second
            // form fits it, between a fifth and 1.5× the declared cavity's, from the same start
            let l = c.cavity_length_m;
            let mut free = first.clone();
            free.insert(
                1,
                ParamDef {
                    name: "bore_length_m",
                    unit: "m",
                    min: 0.2 * l,
                    max: 1.5 * l,
                    scale: Scale::Linear,
                    starts: lin_starts(0.2 * l, 1.5 * l, &[0.3, 0.7]),
                    null: l,
                },
            );
            return Ok(vec![first, free]);
        }
        if *self == Candidate::MachineBaseMode {
            // a housing on a compliant mounting also rocks about the mouth: a second form adds the rotation (its
            // frequency and rotary inertia; rigid rocking, the null, is the translation-only form)
            let (lo, f_max) = (0.2 * c.measured_min_hz, c.measured_max_hz);
            let hi = 30.0 * f_max;
            let j = c.bar_mass_max_kg * c.diameter_m * c.diameter_m;
            let mut rocking = first.clone();
            rocking.insert(
                2,
                ParamDef {
                    name: "rocking_frequency_hz",
                    unit: "Hz",
                    min: lo,
                    max: hi,
                    scale: Scale::Log,
                    starts: log_starts(c.measured_min_hz, 3.0 * f_max, 3),
                    null: hi,
                },
            );
            rocking.insert(
                3,
                ParamDef {
                    name: "rocking_inertia_kg_m2",
                    unit: "kg*m^2",
                    min: 1e-3 * j,
                    max: 1e3 * j,
                    scale: Scale::Log,
                    starts: vec![0.1 * j, 1.0 * j],
                    null: 1.0 * j,
                },
            );
            return Ok(vec![first, rocking]);
        }
        if *self == Candidate::AntiAliasFilter {
            // a signal conditioner's low-pass is of an order nobody wrote down: each order is a form, the best kept
            // (the magnitude alone cannot tell them apart near the corner, the phase it turns the modal constants by
            // over several modes can)
            let forms = c
                .anti_alias_orders
                .iter()
                .map(|&n| {
                    let mut p = first.clone();
                    p[0].name = ANTI_ALIAS_CUTOFF[n.clamp(1, 8) as usize - 1];
                    p
                })
                .collect();
            return Ok(forms);
        }
        if *self != Candidate::AmplitudeDependentDamping {
            return Ok(vec![first]);
        }
        let x = c.max_window_displacement_m;
        let z = c.mean_damping;
        let coulomb = vec![ParamDef {
            name: "coulomb_amplitude_m",
            unit: "m",
            min: 1e-4 * z * x,
            max: 3.0 * z * x,
            scale: Scale::Log,
            starts: log_starts(1e-4 * z * x, 3.0 * z * x, 5),
            null: 1e-4 * z * x,
        }];
        let (lo, hi) = c.modal_force_per_decrement;
        if !(lo.is_finite() && hi > 0.0) {
            return Ok(vec![first, coulomb]);
        }
        let (f_min, f_max) = (1e-4 * z * x * lo, 3.0 * z * x * hi);
        let modal = vec![ParamDef {
            name: "coulomb_modal_force_n_per_sqrt_kg",
            unit: "N/kg^0.5",
            min: f_min,
            max: f_max,
            scale: Scale::Log,
            starts: log_starts(f_min, f_max, 5),
            null: f_min,
        }];
        // the joint's force projects onto each mode by its shape there: one force per mode that shows damping
        let per_mode: Vec<ParamDef> = COULOMB_MODE_FORCE[..c.friction_modes.min(FRICTION_MODES_MAX)]
            .iter()
            .map(|&name| ParamDef { name, ..modal[0].clone() })
            .collect();
        if per_mode.len() < 2 {
            return Ok(vec![first, coulomb, modal]);
        }
        Ok(vec![first, coulomb, modal, per_mode])
    }

    /// Add this candidate's physics with parameter `values` (in the order of [`Candidate::parameters`]) to `ext`.
    pub fn extend(&self, ext: &mut Extension, params: &[ParamDef], values: &[f64], cavity: CavityGeometry) {
        let v = |i: usize| values.get(i).copied().unwrap_or(0.0);
        let form = params.first().map(|p| p.name);
        match self {
            Candidate::Timoshenko => ext.timoshenko = true,
            Candidate::TipMass => ext.tip_mass = Some((v(0), v(1))),
            Candidate::SensorMass => ext.sensor_mass_kg = Some(v(0)),
            Candidate::ClampMouthLand => ext.mouth_land = Some((v(0), v(1))),
            Candidate::ClampMouthSpring => ext.mouth_spring_n_m_rad = Some(v(0)),
            Candidate::MachineBaseMode => {
                let named = |n: &str| params.iter().position(|p| p.name == n).map(v);
                ext.base = Some(BaseMode {
                    motion: BaseMotion {
                        frequency_hz: v(0),
                        mass_kg: v(1),
                        rocking: named("rocking_frequency_hz").zip(named("rocking_inertia_kg_m2")),
                    },
                    damping_ratio: named("damping_ratio").unwrap_or(0.02),
                });
            }
            Candidate::AmplitudeDependentDamping => {
                ext.friction = Some(match form {
                    Some("coulomb_amplitude_m") => Friction::Coulomb { amplitude_m: v(0) },
                    Some("coulomb_modal_force_n_per_sqrt_kg") => Friction::CoulombModal { force_n_per_sqrt_kg: v(0) },
                    Some(COULOMB_PER_MODE_FIRST) => {
                        let mut forces = [0.0; FRICTION_MODES_MAX];
                        for (k, f) in forces.iter_mut().enumerate().take(params.len()) {
                            *f = v(k);
                        }
                        Friction::CoulombPerMode { forces }
                    }
                    _ => Friction::Linear { gain_per_m: v(0) },
                })
            }
            Candidate::HollowWithBalls if fits_bore_length(params) => {
                ext.cavity = Some((v(0), v(2), CavityGeometry { length_m: v(1), ..cavity }))
            }
            Candidate::HollowWithBalls => ext.cavity = Some((v(0), v(1), cavity)),
            Candidate::SensorResonance => ext.sensor_resonance_hz = Some(v(0)),
            Candidate::AntiAliasFilter => ext.anti_alias = Some((v(0), anti_alias_order_of(form))),
        }
    }

    /// Why the fitted values are not a physical explanation for this bar (empty: plausible): a parameter pinned to a
    /// search bound (other than the value at which the effect vanishes, or a physical limit such as an empty or full
    /// cavity), or values no real set-up has (a bore wider than 60 % of the diameter, a base mass over 100 bars).
    pub fn implausible(
        &self,
        params: &[ParamDef],
        values: &[f64],
        at_bound: &[bool],
        c: &CandidateContext,
    ) -> Vec<String> {
        let mut why = Vec::new();
        for (k, p) in params.iter().enumerate() {
            let v = values.get(k).copied().unwrap_or(f64::NAN);
            let pinned = at_bound.get(k).copied().unwrap_or(false);
            let natural = (v - p.null).abs() <= 1e-3 * (p.max - p.min).abs()
                || matches!(p.name, "ball_fill" | "rotary_inertia_kg_m2");
            if pinned && !natural {
                why.push(format!("{}.{} = {v:.4e} {} sits on its search bound", self.name(), p.name, p.unit));
            }
        }
        let v = |i: usize| values.get(i).copied().unwrap_or(f64::NAN);
        match self {
            Candidate::HollowWithBalls if v(0) > 0.6 * c.diameter_m => why.push(format!(
                "a bore of Ø{:.2} mm is wider than 60 % of the bar's Ø{:.1} mm",
                1e3 * v(0),
                1e3 * c.diameter_m
            )),
            Candidate::MachineBaseMode if v(1) > 100.0 * c.bar_mass_max_kg => why.push(format!(
                "a base mass of {:.3} kg is {:.0} times the bar's mass: an uncoupled extra mode, not a mode of the \
                 bar's support",
                v(1),
                v(1) / c.bar_mass_max_kg
            )),
            Candidate::TipMass if v(0) > 0.5 * c.bar_mass_max_kg => {
                why.push(format!("a tip mass of {:.1} g is over half the bar's mass", 1e3 * v(0)))
            }
            Candidate::SensorMass if v(0) > 0.25 * c.bar_mass_max_kg => {
                why.push(format!("a sensor of {:.1} g is over a quarter of the bar's mass", 1e3 * v(0)))
            }
            _ => {}
        }
        why
    }

    /// The fitted physics in plain words.
    pub fn explain(&self, params: &[ParamDef], values: &[f64]) -> String {
        let v = |i: usize| values.get(i).copied().unwrap_or(f64::NAN);
        let form = params.first().map(|p| p.name);
        match self {
            Candidate::Timoshenko => "the bar deforms in shear and has rotary inertia (Timoshenko beam)".into(),
            Candidate::TipMass => {
                format!(
                    "a tip mass of {:.1} g with rotary inertia {:.3e} kg·m² (head, insert, screw)",
                    1e3 * v(0),
                    v(1)
                )
            }
            Candidate::SensorMass => format!("a sensor mass of {:.1} g at the accelerometer position", 1e3 * v(0)),
            Candidate::ClampMouthLand => format!(
                "the clamp is stiffer at its mouth: a {:.1} mm land with {:.1}× the bushing's Winkler modulus",
                1e3 * v(0),
                v(1)
            ),
            Candidate::ClampMouthSpring => format!("a rotational spring of {:.3e} N·m/rad at the clamp mouth", v(0)),
            Candidate::MachineBaseMode => {
                let named = |n: &str| params.iter().position(|p| p.name == n).map(v);
                format!(
                    "the clamp sits on a machine mode: base mass {:.3} kg on a spring, uncoupled frequency {:.1} Hz{}{}",
                    v(1),
                    v(0),
                    match named("rocking_frequency_hz").zip(named("rocking_inertia_kg_m2")) {
                        Some((f, j)) => format!(
                            ", rocking about the clamp mouth with {j:.3e} kg·m² on a rocking spring (uncoupled \
                             {f:.1} Hz)"
                        ),
                        None => String::new(),
                    },
                    named("damping_ratio").map_or(String::new(), |z| format!(", damping {z:.4}"))
                )
            }
            Candidate::AmplitudeDependentDamping => {
                if form == Some("coulomb_modal_force_n_per_sqrt_kg") {
                    format!(
                        "dry (Coulomb) friction: a constant force of {:.3e} N/√kg on every mode's mass-normalised \
                         coordinate, the same at every overhang (each cycle loses 4F/ω² of the modal amplitude): \
                         damping rises as the vibration dies out and is higher after a softer hit",
                        v(0)
                    )
                } else if form == Some(COULOMB_PER_MODE_FIRST) {
                    let forces: Vec<String> =
                        (0..params.len()).map(|k| format!("mode {}: {:.3e}", k + 1, v(k))).collect();
                    format!(
                        "dry (Coulomb) friction at a joint: a constant force on each mode's mass-normalised \
                         coordinate ({} N/√kg), each the same at every overhang (each cycle loses 4F/ω² of the modal \
                         amplitude): damping rises as the vibration dies out and is higher after a softer hit",
                        forces.join(", ")
                    )
                } else if form == Some("coulomb_amplitude_m") {
                    format!(
                        "dry (Coulomb) friction: each cycle loses a constant {:.3} nm of the mode's amplitude at the \
                         sensor (ζ = ζ₀ + c/X, c = {:.3e} m): damping rises as the vibration dies out",
                        2e9 * std::f64::consts::PI * v(0),
                        v(0)
                    )
                } else {
                    format!(
                        "friction damping: ζ rises by {:.3e} per µm of the mode's displacement amplitude at the sensor",
                        1e-6 * v(0)
                    )
                }
            }
            Candidate::HollowWithBalls if fits_bore_length(params) => format!(
                "the bar is bored to Ø{:.2} mm over {:.0} mm and carries balls filling {:.0} % of the cavity's mass",
                1e3 * v(0),
                1e3 * v(1),
                100.0 * v(2)
            ),
            Candidate::HollowWithBalls => format!(
                "the bar is bored to Ø{:.2} mm and carries balls filling {:.0} % of the cavity's mass",
                1e3 * v(0),
                100.0 * v(1)
            ),
            Candidate::SensorResonance => {
                format!("the accelerometer's mounted resonance at {:.0} Hz amplifies the high modes", v(0))
            }
            Candidate::AntiAliasFilter => {
                let order = anti_alias_order_of(params.first().map(|p| p.name));
                format!(
                    "the response channel passes a low-pass filter (Butterworth, order {order}) with cut-off {:.0} Hz",
                    v(0)
                )
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn param(name: &'static str) -> ParamDef {
        ParamDef { name, unit: "", min: 0.0, max: 1.0, scale: Scale::Linear, starts: vec![0.5], null: 0.0 }
    }

    #[test]
    fn the_per_mode_friction_form_gives_each_mode_its_force() {
        let p = [param(COULOMB_MODE_FORCE[0]), param(COULOMB_MODE_FORCE[1])];
        let mut ext = Extension::default();
        Candidate::AmplitudeDependentDamping.extend(&mut ext, &p, &[0.4, 0.02], CavityGeometry::default());
        assert_eq!(ext.friction, Some(Friction::CoulombPerMode { forces: [0.4, 0.02, 0.0] }));
        let words = Candidate::AmplitudeDependentDamping.explain(&p, &[0.4, 0.02]);
        assert!(words.contains("mode 1: 4.000e-1") && words.contains("mode 2: 2.000e-2"), "{words}");
    }

    #[test]
    fn bored_bar_forms_use_the_declared_or_the_fitted_length() {
        let declared = CavityGeometry::default();
        // first form (Ø, fill): the declared cavity
        let mut ext = Extension::default();
        let p = [param("inner_diameter_m"), param("ball_fill")];
        Candidate::HollowWithBalls.extend(&mut ext, &p, &[0.008, 0.4], declared);
        assert_eq!(ext.cavity, Some((0.008, 0.4, declared)));
        // second form (Ø, ℓ, fill): the same start and pitch, the fitted length
        let mut ext = Extension::default();
        let p = [param("inner_diameter_m"), param("bore_length_m"), param("ball_fill")];
        Candidate::HollowWithBalls.extend(&mut ext, &p, &[0.008, 0.12, 0.4], declared);
        assert_eq!(ext.cavity, Some((0.008, 0.4, CavityGeometry { length_m: 0.12, ..declared })));
        let words = Candidate::HollowWithBalls.explain(&p, &[0.008, 0.12, 0.4]);
        assert!(words.contains("Ø8.00 mm over 120 mm") && words.contains("40 %"), "{words}");
    }

    #[test]
    fn each_low_pass_form_carries_its_order_into_the_extension() {
        // the form's order travels in its parameter's name, every order 1…8 round-trips, an unknown name is order 4
        for n in 1..=8u32 {
            let mut ext = Extension::default();
            let p = [param(ANTI_ALIAS_CUTOFF[n as usize - 1])];
            Candidate::AntiAliasFilter.extend(&mut ext, &p, &[1500.0], CavityGeometry::default());
            assert_eq!(ext.anti_alias, Some((1500.0, n)));
            let words = Candidate::AntiAliasFilter.explain(&p, &[1500.0]);
            assert!(words.contains(&format!("order {n}")) && words.contains("1500 Hz"), "{words}");
        }
        assert_eq!(anti_alias_order_of(Some("cutoff_hz")), 4);
        assert_eq!(anti_alias_order_of(None), 4);
    }
}
