//! The `parametric_map` job document and its result.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::DtoError;
use super::bar::{BarDoc, ClampDoc, ModelDoc};
use super::forced::{DamperDoc, ExcitationDoc, SimulationDoc};
use super::forced_result::StatsDoc;
use crate::jobs::map::{MapAxis, MapCell, MapParameter, ParametricMapJob, ParametricMapOutput, PeakSearch};

#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum MapParameterDoc {
    /// × the base diametral clearance (cavity Ø − ball Ø); the ball diameter is kept.
    GapMultiplier,
    /// × both force amplitudes.
    ForceMultiplier,
    /// Number of balls (Eq. 50 positions).
    Balls,
    /// Overhang L1 = value × bar diameter.
    OverhangLd,
    Restitution,
    FrictionCoefficient,
}

/// One axis of the map.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MapAxisDoc {
    pub parameter: MapParameterDoc,
    pub values: Vec<f64>,
}

/// The per-cell peak search over Ω/ω1 (defaults 0.88 … 1.08, 5 coarse points, 3 golden-section steps).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct PeakSearchDoc {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub to: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coarse_points: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refine_steps: Option<usize>,
    /// Transient periods of evaluations continued from the nearest evaluated frequency (default 40).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub continuation_transient_periods: Option<f64>,
}

/// `{"kind": "parametric_map", ...}`: peak RMS, |G|max and ζ_eq of the damped bar over one to three parameters.
/// Map defaults are lighter than a sweep's (ensemble 2, 100 measured periods, rtol 1e-6; 200 transient periods for
/// a cell's first frequency, 40 for the continued ones).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ParametricMapJobDoc {
    pub bar: BarDoc,
    pub clamp: ClampDoc,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelDoc>,
    #[serde(default = "two")]
    pub modes: usize,
    pub modal_damping: Vec<f64>,
    /// The base damper; cells modify it.
    pub damper: DamperDoc,
    /// Base force amplitudes.
    pub excitation: ExcitationDoc,
    /// One to three axes; the first varies slowest.
    pub axes: Vec<MapAxisDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub search: Option<PeakSearchDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub simulation: Option<SimulationDoc>,
    /// Default 2.
    #[serde(default = "map_ensemble")]
    pub ensemble: usize,
    #[serde(default)]
    pub seed: u64,
}

/// Map defaults (a sweep's are 200 + 600 periods, rtol 1e-7, 5 members).
pub const MAP_TRANSIENT_PERIODS: f64 = 200.0;
pub const MAP_MEASURED_PERIODS: f64 = 100.0;
pub const MAP_RELATIVE_TOLERANCE: f64 = 1e-6;
pub const MAP_ENSEMBLE: usize = 2;

fn two() -> usize {
    2
}
fn map_ensemble() -> usize {
    MAP_ENSEMBLE
}

impl TryFrom<&ParametricMapJobDoc> for ParametricMapJob {
    type Error = DtoError;
    fn try_from(d: &ParametricMapJobDoc) -> Result<Self, DtoError> {
        if d.excitation.frequency_ratio.is_some()
            || d.excitation.frequency_hz.is_some()
            || d.excitation.series.is_some()
        {
            return Err(DtoError::new(
                "/excitation",
                "a map sets the frequencies itself; give only force amplitudes".into(),
            ));
        }
        // map defaults are lighter than a sweep's: only each cell's peak is needed (README: what this costs)
        let mut sim = d.simulation.clone().unwrap_or_default();
        sim.transient_periods = sim.transient_periods.or(Some(MAP_TRANSIENT_PERIODS));
        // (the first frequency of each cell settles the balls from rest; later ones continue)
        sim.measured_periods = sim.measured_periods.or(Some(MAP_MEASURED_PERIODS));
        sim.relative_tolerance = sim.relative_tolerance.or(Some(MAP_RELATIVE_TOLERANCE));
        let setup = super::forced::setup(
            &d.bar,
            &d.clamp,
            d.model.as_ref(),
            d.modes,
            &d.modal_damping,
            Some(&d.damper),
            &d.excitation,
            Some(&sim),
            d.ensemble,
            d.seed,
        )?;
        let s = d.search.clone().unwrap_or_default();
        let job = ParametricMapJob::new(
            setup,
            d.axes
                .iter()
                .map(|a| MapAxis {
                    parameter: match a.parameter {
                        MapParameterDoc::GapMultiplier => MapParameter::GapMultiplier,
                        MapParameterDoc::ForceMultiplier => MapParameter::ForceMultiplier,
                        MapParameterDoc::Balls => MapParameter::Balls,
                        MapParameterDoc::OverhangLd => MapParameter::OverhangLd,
                        MapParameterDoc::Restitution => MapParameter::Restitution,
                        MapParameterDoc::FrictionCoefficient => MapParameter::FrictionCoefficient,
                    },
                    values: a.values.clone(),
                })
                .collect(),
            PeakSearch {
                from_ratio: s.from.unwrap_or(0.88),
                to_ratio: s.to.unwrap_or(1.08),
                coarse_points: s.coarse_points.unwrap_or(5),
                refine_steps: s.refine_steps.unwrap_or(3),
                continuation_transient_periods: s.continuation_transient_periods.unwrap_or(40.0),
            },
        );
        job.map_err(DtoError::from_job)
    }
}

/// One evaluated frequency.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
pub struct EvaluationDoc {
    pub frequency_ratio: f64,
    pub rms_x_m: StatsDoc,
}

/// One cell (also the persisted part).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MapCellDoc {
    pub index: usize,
    /// Parameter values, one per axis.
    pub values: Vec<f64>,
    pub evaluations: Vec<EvaluationDoc>,
    pub peak_rms_x_m: f64,
    pub peak_frequency_ratio: f64,
    pub peak_gain: f64,
    pub zeta_eq: f64,
}

impl From<&MapCell> for MapCellDoc {
    fn from(c: &MapCell) -> Self {
        MapCellDoc {
            index: c.index,
            values: c.values.clone(),
            evaluations: c
                .evaluations
                .iter()
                .map(|e| EvaluationDoc { frequency_ratio: e.frequency_ratio, rms_x_m: (&e.rms_x_m).into() })
                .collect(),
            peak_rms_x_m: c.peak_rms_x_m,
            peak_frequency_ratio: c.peak_frequency_ratio,
            peak_gain: c.peak_gain,
            zeta_eq: c.zeta_eq,
        }
    }
}

impl From<&MapCellDoc> for MapCell {
    fn from(c: &MapCellDoc) -> Self {
        MapCell {
            index: c.index,
            values: c.values.clone(),
            evaluations: c
                .evaluations
                .iter()
                .map(|e| crate::jobs::map::Evaluation {
                    frequency_ratio: e.frequency_ratio,
                    rms_x_m: crate::jobs::forced::Stats {
                        mean: e.rms_x_m.mean,
                        median: e.rms_x_m.median,
                        std: e.rms_x_m.std,
                        min: e.rms_x_m.min,
                        max: e.rms_x_m.max,
                        n: e.rms_x_m.n,
                    },
                })
                .collect(),
            peak_rms_x_m: c.peak_rms_x_m,
            peak_frequency_ratio: c.peak_frequency_ratio,
            peak_gain: c.peak_gain,
            zeta_eq: c.zeta_eq,
        }
    }
}

/// A section of a two-axis map: the peak RMS along one axis at a fixed value of the other (thesis Figure 27).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct SectionDoc {
    /// The parameter held fixed and its value.
    pub fixed_parameter: MapParameterDoc,
    pub fixed_value: f64,
    /// The varying parameter's values and the peak RMS / ζ_eq along it.
    pub values: Vec<f64>,
    pub peak_rms_x_m: Vec<f64>,
    pub zeta_eq: Vec<f64>,
}

/// Result of a `parametric_map` job.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct ParametricMapResultDoc {
    pub axes: Vec<MapAxisDoc>,
    /// Row-major: the first axis varies slowest.
    pub cells: Vec<MapCellDoc>,
    /// Lowest peak RMS.
    pub best_rms_cell: usize,
    /// Highest ζ_eq.
    pub best_zeta_cell: usize,
    /// For two axes: every row and column of the grid.
    pub sections: Vec<SectionDoc>,
    /// What `gap_multiplier` and `force_multiplier` multiply.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base: Option<MapBaseDoc>,
}

/// The base values of a map's multipliers.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
pub struct MapBaseDoc {
    /// Cavity Ø − ball Ø [m].
    pub diametral_clearance_m: f64,
    pub force_x_n: f64,
    pub force_y_n: f64,
}

fn param_doc(p: MapParameter) -> MapParameterDoc {
    match p {
        MapParameter::GapMultiplier => MapParameterDoc::GapMultiplier,
        MapParameter::ForceMultiplier => MapParameterDoc::ForceMultiplier,
        MapParameter::Balls => MapParameterDoc::Balls,
        MapParameter::OverhangLd => MapParameterDoc::OverhangLd,
        MapParameter::Restitution => MapParameterDoc::Restitution,
        MapParameter::FrictionCoefficient => MapParameterDoc::FrictionCoefficient,
    }
}

impl From<&ParametricMapOutput> for ParametricMapResultDoc {
    fn from(o: &ParametricMapOutput) -> Self {
        let mut sections = Vec::new();
        if o.axes.len() == 2 {
            let (n0, n1) = (o.axes[0].values.len(), o.axes[1].values.len());
            for (i, v0) in o.axes[0].values.iter().enumerate() {
                let row: Vec<&MapCell> = (0..n1).map(|j| &o.cells[i * n1 + j]).collect();
                sections.push(SectionDoc {
                    fixed_parameter: param_doc(o.axes[0].parameter),
                    fixed_value: *v0,
                    values: o.axes[1].values.clone(),
                    peak_rms_x_m: row.iter().map(|c| c.peak_rms_x_m).collect(),
                    zeta_eq: row.iter().map(|c| c.zeta_eq).collect(),
                });
            }
            for (j, v1) in o.axes[1].values.iter().enumerate() {
                let col: Vec<&MapCell> = (0..n0).map(|i| &o.cells[i * n1 + j]).collect();
                sections.push(SectionDoc {
                    fixed_parameter: param_doc(o.axes[1].parameter),
                    fixed_value: *v1,
                    values: o.axes[0].values.clone(),
                    peak_rms_x_m: col.iter().map(|c| c.peak_rms_x_m).collect(),
                    zeta_eq: col.iter().map(|c| c.zeta_eq).collect(),
                });
            }
        }
        ParametricMapResultDoc {
            axes: o
                .axes
                .iter()
                .map(|a| MapAxisDoc { parameter: param_doc(a.parameter), values: a.values.clone() })
                .collect(),
            cells: o.cells.iter().map(Into::into).collect(),
            best_rms_cell: o.best_rms,
            best_zeta_cell: o.best_zeta,
            sections,
            base: Some(MapBaseDoc {
                diametral_clearance_m: o.base_diametral_clearance_m,
                force_x_n: o.base_force_n[0],
                force_y_n: o.base_force_n[1],
            }),
        }
    }
}
