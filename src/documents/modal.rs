//! The `modal` job document and its result document.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::DtoError;
use super::bar::{BarDoc, ClampDoc, ModelDoc, boring_bar};
use crate::jobs::modal::{FrfRequest, ModalJob, ModalOutput};

/// A frequency grid [Hz]: `count` points from `from` to `to` inclusive.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct HzRangeDoc {
    pub from: f64,
    pub to: f64,
    pub count: usize,
}

/// Largest FRF grid a modal job computes.
pub const MAX_FRF_POINTS: usize = 100_000;

impl HzRangeDoc {
    pub fn values(&self, pointer: &str) -> Result<Vec<f64>, DtoError> {
        if !(self.from.is_finite() && self.from >= 0.0) {
            return Err(DtoError::new(format!("{pointer}/from"), format!("must be >= 0 Hz, got {}", self.from)));
        }
        if !(self.to.is_finite() && self.to > self.from) {
            return Err(DtoError::new(
                format!("{pointer}/to"),
                format!("must be > from ({}), got {}", self.from, self.to),
            ));
        }
        if self.count < 2 || self.count > MAX_FRF_POINTS {
            return Err(DtoError::new(
                format!("{pointer}/count"),
                format!("must be in 2…{MAX_FRF_POINTS}, got {}", self.count),
            ));
        }
        Ok((0..self.count).map(|i| self.from + (self.to - self.from) * i as f64 / (self.count - 1) as f64).collect())
    }
}

/// Receptance request.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FrfDoc {
    /// Response point, distance from the tip [m]; default 0 (tip).
    #[serde(default)]
    pub output_from_tip_m: f64,
    /// Force point, distance from the tip [m]; default 0 (tip).
    #[serde(default)]
    pub input_from_tip_m: f64,
    /// Modal damping ratios ζ_k (the last one repeats for higher modes).
    pub damping_ratios: Vec<f64>,
    pub frequency_hz: HzRangeDoc,
}

/// `{"kind": "modal", ...}`: natural frequencies, shapes and stiffness of a bar clamped in a bushing.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"bar": {"overhang_m": 0.112, "diameter_m": 0.016, "area_m2": 1.64e-4,
    "second_moment_m4": 2.84e-9, "density_kg_m3": 7860, "youngs_modulus_pa": 2.0e11, "poisson_ratio": 0.33},
    "clamp": {"length_m": 0.105, "winkler_modulus_n_m2": 4.25e10}, "modes": 2}))]
pub struct ModalJobDoc {
    pub bar: BarDoc,
    pub clamp: ClampDoc,
    /// Optional model extensions (Timoshenko, masses, bore).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelDoc>,
    /// Number of modes, 1–10.
    pub modes: usize,
    /// Points per sampled shape (z = 0 … tip), 2–2001; default 101.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shape_points: Option<usize>,
    /// Extra points (distance from the tip [m]) where every Φ is evaluated exactly.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub evaluate_from_tip_m: Vec<f64>,
    /// Optional receptance FRF by modal superposition.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frf: Option<FrfDoc>,
}

impl TryFrom<&ModalJobDoc> for ModalJob {
    type Error = DtoError;
    fn try_from(d: &ModalJobDoc) -> Result<Self, DtoError> {
        let bar = boring_bar(&d.bar, &d.clamp, d.model.as_ref())?;
        let frf = match &d.frf {
            None => None,
            Some(f) => Some(FrfRequest {
                output_from_tip_m: f.output_from_tip_m,
                input_from_tip_m: f.input_from_tip_m,
                damping_ratios: f.damping_ratios.clone(),
                frequencies_hz: f.frequency_hz.values("/frf/frequency_hz")?,
            }),
        };
        ModalJob::new(bar, d.modes, d.shape_points.unwrap_or(101), d.evaluate_from_tip_m.clone(), frf)
            .map_err(DtoError::from_job)
    }
}

/// A sampled mode shape.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct ShapeDoc {
    /// Axial coordinate [m], z = 0 at the back end of the clamp.
    pub z_m: Vec<f64>,
    /// Mass-normalised deflection Φ(z) [1/√kg].
    pub phi: Vec<f64>,
}

/// One mode of the result.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct ModeDoc {
    pub number: usize,
    pub frequency_hz: f64,
    pub omega_rad_s: f64,
    /// Φ at the tip [1/√kg] (sign convention: positive).
    pub tip_phi: f64,
    /// ω²/Φ(tip)² [N/m]: the SDOF stiffness that reproduces this mode at the tip.
    pub tip_modal_stiffness_n_m: f64,
    /// 1/Φ(tip)² [kg].
    pub tip_modal_mass_kg: f64,
    pub shape: ShapeDoc,
    /// Φ at the requested `evaluate_from_tip_m` points, same order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub phi_at_points: Vec<f64>,
}

/// Solver diagnostics.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct ModalSolverDoc {
    /// `exact_dynamic_stiffness` (Wittrick–Williams count + bisection).
    pub method: String,
    pub solver_version: String,
    pub pieces: usize,
    pub count_evaluations: usize,
    pub relative_tolerance: f64,
    pub max_shape_residual: f64,
    pub max_normalisation_error: f64,
}

/// A receptance FRF.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct FrfResultDoc {
    pub output_from_tip_m: f64,
    pub input_from_tip_m: f64,
    pub frequency_hz: Vec<f64>,
    /// Real part [m/N].
    pub real_m_n: Vec<f64>,
    /// Imaginary part [m/N].
    pub imag_m_n: Vec<f64>,
}

/// Result of a `modal` job.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct ModalResultDoc {
    /// L2 + L1 [m]; the tip is at z = total_length_m.
    pub total_length_m: f64,
    pub clamp_length_m: f64,
    pub mass_kg: f64,
    /// Exact static tip stiffness under a tip load [N/m].
    pub static_tip_stiffness_n_m: f64,
    pub modes: Vec<ModeDoc>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub evaluate_from_tip_m: Vec<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frf: Option<FrfResultDoc>,
    pub solver: ModalSolverDoc,
}

impl From<&ModalOutput> for ModalResultDoc {
    fn from(o: &ModalOutput) -> Self {
        ModalResultDoc {
            total_length_m: o.total_length_m,
            clamp_length_m: o.clamp_length_m,
            mass_kg: o.mass_kg,
            static_tip_stiffness_n_m: o.static_tip_stiffness_n_m,
            modes: o
                .modes
                .iter()
                .map(|m| ModeDoc {
                    number: m.number,
                    frequency_hz: m.frequency_hz,
                    omega_rad_s: m.omega_rad_s,
                    tip_phi: m.tip_phi,
                    tip_modal_stiffness_n_m: m.tip_modal_stiffness_n_m,
                    tip_modal_mass_kg: m.tip_modal_mass_kg,
                    shape: ShapeDoc { z_m: m.shape_z_m.clone(), phi: m.shape_phi.clone() },
                    phi_at_points: m.phi_at_points.clone(),
                })
                .collect(),
            evaluate_from_tip_m: o.evaluate_from_tip_m.clone(),
            frf: o.frf.as_ref().map(|(req, h)| FrfResultDoc {
                output_from_tip_m: req.output_from_tip_m,
                input_from_tip_m: req.input_from_tip_m,
                frequency_hz: req.frequencies_hz.clone(),
                real_m_n: h.iter().map(|c| c.re).collect(),
                imag_m_n: h.iter().map(|c| c.im).collect(),
            }),
            solver: ModalSolverDoc {
                method: "exact_dynamic_stiffness".into(),
                solver_version: crate::jobs::SOLVER_VERSION.into(),
                pieces: o.diagnostics.pieces,
                count_evaluations: o.diagnostics.count_evaluations,
                relative_tolerance: o.diagnostics.relative_tolerance,
                max_shape_residual: o.diagnostics.max_shape_residual,
                max_normalisation_error: o.diagnostics.max_normalisation_error,
            },
        }
    }
}
