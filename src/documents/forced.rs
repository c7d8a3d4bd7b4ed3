//! The `forced_response` and `frf_sweep` job documents (impact-damper bar under harmonic tip forces): the request
//! shapes (damper, excitation, simulation, ratio range) that `parametric_map` and `stability` share, and their
//! validation into jobs. The result documents are in [`super::forced_result`] (re-exported here).

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::DtoError;
use super::bar::{BarDoc, ClampDoc, ModelDoc, boring_bar};
pub use super::forced_result::{
    BallDoc, EnergyDoc, ForcedResponseResultDoc, FrfSweepResultDoc, ImpactModelDoc, PeakDoc, RunSummaryDoc,
    SolverStatsDoc, StatsDoc, SweepPartDoc, SweepPointDoc, TimeSeriesDoc,
};
use crate::jobs::forced::{Drive, ForcedResponseJob, FrfSweepJob, ImpactSetup, SimulationSettings};
use crate::jobs::impact::{DamperSpec, LawKind};
use crate::jobs::modal::MAX_JOB_MODES;
use crate::jobs::peak_search::PeakSearchPlan;
use crate::physics::contact::HertzGeometry;
use crate::physics::impact::ForceSeries;

#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum ContactLawDoc {
    Hertz,
    KelvinVoigt,
    HuntCrossley,
    LankaraniNikravesh,
    #[default]
    Flores,
    HuGuo,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum HertzGeometryDoc {
    /// Ball inside a cylinder: conforming, elliptical Hertz contact (default).
    #[default]
    ConformingCylinder,
    /// The thesis's Eq. (44): 1/R* = 1/r_b + 1/R_c.
    ThesisConvex,
}

/// The impact damper: balls in an axial cavity. Diametral clearance = cavity Ø − ball Ø (the thesis's 0.33 mm
/// "gap"); the radial free travel of a ball centre is half of it (0.165 mm).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"balls": 11, "ball_diameter_m": 0.008, "ball_mass_kg": 0.0021071,
    "cavity_diameter_m": 0.00833, "restitution": 0.6, "friction_coefficient": 0.1}))]
pub struct DamperDoc {
    /// Number of balls.
    pub balls: usize,
    pub ball_diameter_m: f64,
    /// Ball mass [kg]; or give `ball_density_kg_m3`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ball_mass_kg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ball_density_kg_m3: Option<f64>,
    /// Default: the bar's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ball_youngs_modulus_pa: Option<f64>,
    /// Default: the bar's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ball_poisson_ratio: Option<f64>,
    /// Moment of inertia about the bar axis [kg·m²]; default solid sphere 2/5 m r².
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ball_inertia_kg_m2: Option<f64>,
    pub cavity_diameter_m: f64,
    /// Ball centres, distance from the tip [m]; default thesis Eq. (50): 0.025 + r_b(2n−1) + A + nB, A = B = 0.083 mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub positions_from_tip_m: Option<Vec<f64>>,
    /// Coefficient of restitution e in (0, 1] (not given in the thesis; 0.6 is our documented default).
    #[serde(default = "default_restitution")]
    pub restitution: f64,
    /// Coulomb friction coefficient μ ≥ 0 (not given in the thesis; default 0.1).
    #[serde(default = "default_friction")]
    pub friction_coefficient: f64,
    /// Speed scale of the tanh regularisation of Coulomb friction [m/s]; default 1e-3.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction_regularisation_m_s: Option<f64>,
    #[serde(default)]
    pub contact_law: ContactLawDoc,
    #[serde(default)]
    pub hertz_geometry: HertzGeometryDoc,
    /// Linear stiffness of the Kelvin–Voigt law [N/m] (required for `kelvin_voigt`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kelvin_voigt_stiffness_n_m: Option<f64>,
    /// Gravity in the cross-section (X radial, Y tangential) [m/s²]; default [0, −9.81].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity_m_s2: Option<[f64; 2]>,
    /// Approach speeds below this are raised to it [m/s]; default 1e-4.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub approach_speed_floor_m_s: Option<f64>,
}

fn default_restitution() -> f64 {
    0.6
}
fn default_friction() -> f64 {
    0.1
}

/// Harmonic tip force amplitudes; `force_y_n` defaults to 1.2·`force_x_n` (thesis Section 4.2.3).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ExcitationDoc {
    /// F_x0 [N] (radial); default 1.78.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force_x_n: Option<f64>,
    /// F_y0 [N] (tangential); default 1.2·F_x0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force_y_n: Option<f64>,
    /// Ω/ω1 (forced_response only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frequency_ratio: Option<f64>,
    /// Excitation frequency [Hz] (forced_response only; instead of frequency_ratio).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frequency_hz: Option<f64>,
    /// A sampled tip-force series instead of the harmonic (forced_response only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub series: Option<SeriesDoc>,
}

/// Sampled tip forces, linearly interpolated, zero after the last sample.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SeriesDoc {
    pub dt_s: f64,
    pub force_x_n: Vec<f64>,
    pub force_y_n: Vec<f64>,
    /// Run length [s]; default the series length.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    /// Start of the measured window [s]; default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transient_s: Option<f64>,
    /// Output/RMS sampling step [s]; default dt_s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample_dt_s: Option<f64>,
}

/// Run length and resolution (defaults: 200 transient + 600 measured periods, 32 samples per period, rtol 1e-7).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct SimulationDoc {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transient_periods: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub measured_periods: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub samples_per_period: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relative_tolerance: Option<f64>,
    /// Largest number of points of returned time series (2…1000000); default 4000.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_output_points: Option<usize>,
    /// Windows of the measured span whose RMS is reported (settling check); default 4.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub windows: Option<usize>,
}

/// A range of Ω/ω1: `count` points from `from` to `to` inclusive.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RatioRangeDoc {
    pub from: f64,
    pub to: f64,
    pub count: usize,
}

/// How a sweep's peak search runs (defaults: 6 coarse points, resolution 0.0125, 2 members minimum, 2 % standard
/// error).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PeakSearchDoc {
    /// Ω/ω1 range searched.
    pub from: f64,
    pub to: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coarse_points: Option<usize>,
    /// Ω/ω1 spacing around the maximum where halving stops.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resolution: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_members: Option<usize>,
    /// Target standard error of the mean |G| at the maximum, relative to it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relative_standard_error: Option<f64>,
}

impl PeakSearchDoc {
    /// The default search over [from, to].
    pub fn over(from: f64, to: f64) -> Self {
        PeakSearchDoc {
            from,
            to,
            coarse_points: None,
            resolution: None,
            min_members: None,
            relative_standard_error: None,
        }
    }

    fn plan(&self, max_members: usize) -> PeakSearchPlan {
        PeakSearchPlan {
            from_ratio: self.from,
            to_ratio: self.to,
            coarse_points: self.coarse_points.unwrap_or(6),
            resolution_ratio: self.resolution.unwrap_or(0.0125),
            min_members: self.min_members.unwrap_or(2),
            max_members,
            relative_standard_error: self.relative_standard_error.unwrap_or(0.02),
        }
    }
}

/// `{"kind": "forced_response", ...}`: one excitation (harmonic or series) → time series, RMS, ledger, balls.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ForcedResponseJobDoc {
    pub bar: BarDoc,
    pub clamp: ClampDoc,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelDoc>,
    /// Bending modes per plane (default 2, thesis Eq. 48).
    #[serde(default = "default_modes")]
    pub modes: usize,
    /// Modal damping ratios ζ_i (one value or one per mode).
    pub modal_damping: Vec<f64>,
    /// Without a damper: the standard bar.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damper: Option<DamperDoc>,
    pub excitation: ExcitationDoc,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub simulation: Option<SimulationDoc>,
    /// Initial ball states per run (seeded); default 1.
    #[serde(default = "default_one")]
    pub ensemble: usize,
    #[serde(default)]
    pub seed: u64,
}

/// `{"kind": "frf_sweep", ...}`: |G| over Ω/ω1 for the standard and/or impact-damper bar, peak and ζ_eq.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"bar": {"overhang_m": 0.112, "diameter_m": 0.016, "area_m2": 1.64e-4,
    "second_moment_m4": 2.84e-9, "density_kg_m3": 7860, "youngs_modulus_pa": 2.0e11, "poisson_ratio": 0.33},
    "clamp": {"length_m": 0.105, "winkler_modulus_n_m2": 4.25e10}, "modes": 2, "modal_damping": [0.0045, 0.0045],
    "damper": {"balls": 11, "ball_diameter_m": 0.008, "ball_mass_kg": 0.0021071, "cavity_diameter_m": 0.00833,
               "restitution": 0.6, "friction_coefficient": 0.1},
    "excitation": {"force_x_n": 1.78, "force_y_n": 2.136},
    "frequency_ratio": {"from": 0.9, "to": 1.1, "count": 21}, "ensemble": 5, "seed": 1}))]
pub struct FrfSweepJobDoc {
    pub bar: BarDoc,
    pub clamp: ClampDoc,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelDoc>,
    #[serde(default = "default_modes")]
    pub modes: usize,
    pub modal_damping: Vec<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damper: Option<DamperDoc>,
    pub excitation: ExcitationDoc,
    /// A range of Ω/ω1 …
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frequency_ratio: Option<RatioRangeDoc>,
    /// … or an explicit list.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frequency_ratios: Option<Vec<f64>>,
    /// Also run the standard bar at every point (default true for a grid; always without a damper). A peak search
    /// runs the damped bar only (absent or false).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub include_standard: Option<bool>,
    /// Locate the damped bar's resonance peak adaptively instead of a grid (instead of `frequency_ratio(s)`):
    /// coarse points, the spacing halved around the maximum of the ensemble-mean |G|, members added there (up to
    /// `ensemble`) until its standard error meets the target. The peak is the located maximum, with `zeta_eq_safe`
    /// from its one-sided 95 % upper bound.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak_search: Option<PeakSearchDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub simulation: Option<SimulationDoc>,
    #[serde(default = "default_one")]
    pub ensemble: usize,
    #[serde(default)]
    pub seed: u64,
}

fn default_modes() -> usize {
    2
}
fn default_one() -> usize {
    1
}

fn finite(pointer: &str, v: f64) -> Result<f64, DtoError> {
    if v.is_finite() { Ok(v) } else { Err(DtoError::new(pointer, format!("must be finite, got {v}"))) }
}

fn damper_spec(d: &DamperDoc, bar: &BarDoc) -> Result<DamperSpec, DtoError> {
    let mass = match (d.ball_mass_kg, d.ball_density_kg_m3) {
        (Some(m), None) => m,
        (None, Some(rho)) => {
            if !(rho.is_finite() && rho > 0.0) {
                return Err(DtoError::new("/damper/ball_density_kg_m3", format!("must be > 0, got {rho}")));
            }
            rho * std::f64::consts::PI / 6.0 * d.ball_diameter_m.powi(3)
        }
        (Some(_), Some(_)) => {
            return Err(DtoError::new(
                "/damper/ball_density_kg_m3",
                "give ball_mass_kg or ball_density_kg_m3, not both".into(),
            ));
        }
        (None, None) => return Err(DtoError::new("/damper/ball_mass_kg", "required (or ball_density_kg_m3)".into())),
    };
    let law = match d.contact_law {
        ContactLawDoc::Hertz => LawKind::Hertz,
        ContactLawDoc::KelvinVoigt => LawKind::KelvinVoigt,
        ContactLawDoc::HuntCrossley => LawKind::HuntCrossley,
        ContactLawDoc::LankaraniNikravesh => LawKind::LankaraniNikravesh,
        ContactLawDoc::Flores => LawKind::Flores,
        ContactLawDoc::HuGuo => LawKind::HuGuo,
    };
    if law == LawKind::KelvinVoigt && d.kelvin_voigt_stiffness_n_m.is_none() {
        return Err(DtoError::new("/damper/kelvin_voigt_stiffness_n_m", "required for the kelvin_voigt law".into()));
    }
    Ok(DamperSpec {
        balls: d.balls,
        ball_diameter_m: d.ball_diameter_m,
        ball_mass_kg: mass,
        ball_youngs_modulus_pa: d.ball_youngs_modulus_pa.unwrap_or(bar.youngs_modulus_pa),
        ball_poisson_ratio: d.ball_poisson_ratio.unwrap_or(bar.poisson_ratio),
        ball_inertia_kg_m2: d.ball_inertia_kg_m2,
        cavity_diameter_m: d.cavity_diameter_m,
        positions_from_tip_m: d.positions_from_tip_m.clone(),
        restitution: d.restitution,
        friction_coefficient: d.friction_coefficient,
        friction_regularisation_m_s: d.friction_regularisation_m_s.unwrap_or(1e-3),
        law,
        kelvin_voigt_stiffness_n_m: d.kelvin_voigt_stiffness_n_m.unwrap_or(0.0),
        hertz_geometry: match d.hertz_geometry {
            HertzGeometryDoc::ConformingCylinder => HertzGeometry::ConformingCylinder,
            HertzGeometryDoc::ThesisConvex => HertzGeometry::ThesisConvex,
        },
        gravity_m_s2: d.gravity_m_s2.unwrap_or([0.0, -9.81]),
        approach_speed_floor_m_s: d.approach_speed_floor_m_s.unwrap_or(1e-4),
    })
}

/// The impact setup of a forced, sweep or map document (checked when the job is built from it).
#[allow(clippy::too_many_arguments)]
pub(super) fn setup(
    bar: &BarDoc,
    clamp: &ClampDoc,
    model: Option<&ModelDoc>,
    modes: usize,
    modal_damping: &[f64],
    damper: Option<&DamperDoc>,
    exc: &ExcitationDoc,
    sim: Option<&SimulationDoc>,
    ensemble: usize,
    seed: u64,
) -> Result<ImpactSetup, DtoError> {
    if modes == 0 || modes > MAX_JOB_MODES {
        return Err(DtoError::new("/modes", format!("must be between 1 and {MAX_JOB_MODES}, got {modes}")));
    }
    let bb = boring_bar(bar, clamp, model)?;
    let fx = finite("/excitation/force_x_n", exc.force_x_n.unwrap_or(1.78))?;
    let fy = finite("/excitation/force_y_n", exc.force_y_n.unwrap_or(1.2 * fx))?;
    let d = SimulationSettings::default();
    let s = sim.cloned().unwrap_or_default();
    let out = ImpactSetup {
        bar: bb,
        modes,
        modal_damping: modal_damping.to_vec(),
        damper: damper.map(|d| damper_spec(d, bar)).transpose()?,
        force_x_n: fx,
        force_y_n: fy,
        simulation: SimulationSettings {
            transient_periods: s.transient_periods.unwrap_or(d.transient_periods),
            measured_periods: s.measured_periods.unwrap_or(d.measured_periods),
            samples_per_period: s.samples_per_period.unwrap_or(d.samples_per_period),
            relative_tolerance: s.relative_tolerance.unwrap_or(d.relative_tolerance),
            max_output_points: s.max_output_points.unwrap_or(d.max_output_points),
            windows: s.windows.unwrap_or(d.windows),
        },
        ensemble,
        seed,
    };
    Ok(out)
}

impl TryFrom<&ForcedResponseJobDoc> for ForcedResponseJob {
    type Error = DtoError;
    fn try_from(d: &ForcedResponseJobDoc) -> Result<Self, DtoError> {
        let s = setup(
            &d.bar,
            &d.clamp,
            d.model.as_ref(),
            d.modes,
            &d.modal_damping,
            d.damper.as_ref(),
            &d.excitation,
            d.simulation.as_ref(),
            d.ensemble,
            d.seed,
        )?;
        let e = &d.excitation;
        let drive = match (e.frequency_ratio, e.frequency_hz, &e.series) {
            (Some(r), None, None) => Drive::Harmonic { frequency_ratio: finite("/excitation/frequency_ratio", r)? },
            (None, Some(f), None) => {
                if !(f.is_finite() && f > 0.0) {
                    return Err(DtoError::new("/excitation/frequency_hz", format!("must be > 0, got {f}")));
                }
                // the ratio needs ω1: solve the modes once here (cheap) to convert
                let m = crate::physics::beam::ModalSolution::solve(
                    &s.bar.beam_model().map_err(|e| DtoError::from_beam(e, "/model"))?,
                    1,
                )
                .map_err(|e| DtoError::from_beam(e, "/model"))?;
                Drive::Harmonic { frequency_ratio: f / m.modes()[0].frequency_hz }
            }
            (None, None, Some(series)) => {
                if e.force_x_n.is_some() || e.force_y_n.is_some() {
                    return Err(DtoError::new(
                        "/excitation/force_x_n",
                        "a series carries its own forces; remove the amplitudes".into(),
                    ));
                }
                let n = series.force_x_n.len();
                let dur = series.duration_s.unwrap_or(series.dt_s * (n.max(1) - 1) as f64);
                let tr = series.transient_s.unwrap_or(0.0);
                let sdt = series.sample_dt_s.unwrap_or(series.dt_s);
                let fs = ForceSeries {
                    dt_s: series.dt_s,
                    force_x_n: series.force_x_n.clone(),
                    force_y_n: series.force_y_n.clone(),
                };
                Drive::Series { series: fs, duration_s: dur, transient_s: tr, sample_dt_s: sdt }
            }
            (None, None, None) => {
                return Err(DtoError::new(
                    "/excitation/frequency_ratio",
                    "give frequency_ratio, frequency_hz or series".into(),
                ));
            }
            _ => {
                return Err(DtoError::new(
                    "/excitation",
                    "give exactly one of frequency_ratio, frequency_hz, series".into(),
                ));
            }
        };
        ForcedResponseJob::new(s, drive).map_err(DtoError::from_job)
    }
}

impl TryFrom<&FrfSweepJobDoc> for FrfSweepJob {
    type Error = DtoError;
    fn try_from(d: &FrfSweepJobDoc) -> Result<Self, DtoError> {
        let e = &d.excitation;
        if e.frequency_ratio.is_some() || e.frequency_hz.is_some() || e.series.is_some() {
            return Err(DtoError::new(
                "/excitation",
                "a sweep sets the frequencies itself; give only force amplitudes".into(),
            ));
        }
        let s = setup(
            &d.bar,
            &d.clamp,
            d.model.as_ref(),
            d.modes,
            &d.modal_damping,
            d.damper.as_ref(),
            &d.excitation,
            d.simulation.as_ref(),
            d.ensemble,
            d.seed,
        )?;
        if let Some(ps) = &d.peak_search {
            if d.frequency_ratio.is_some() || d.frequency_ratios.is_some() {
                return Err(DtoError::new("/peak_search", "give a peak search or frequency_ratio(s), not both".into()));
            }
            if d.include_standard == Some(true) {
                return Err(DtoError::new(
                    "/include_standard",
                    "a peak search runs the damped bar only; the standard bar's peak is Eq. (52) of its ζ".into(),
                ));
            }
            return FrfSweepJob::peak_search(s, ps.plan(d.ensemble)).map_err(DtoError::from_job);
        }
        let ratios = match (&d.frequency_ratio, &d.frequency_ratios) {
            (Some(r), None) => {
                if !(r.from.is_finite() && r.from > 0.0) {
                    return Err(DtoError::new("/frequency_ratio/from", format!("must be > 0, got {}", r.from)));
                }
                if !(r.to.is_finite() && r.to > r.from) {
                    return Err(DtoError::new("/frequency_ratio/to", format!("must be > from, got {}", r.to)));
                }
                if r.count < 2 || r.count > 10_000 {
                    return Err(DtoError::new("/frequency_ratio/count", format!("must be 2…10000, got {}", r.count)));
                }
                (0..r.count).map(|i| r.from + (r.to - r.from) * i as f64 / (r.count - 1) as f64).collect()
            }
            (None, Some(list)) => {
                for (i, v) in list.iter().enumerate() {
                    finite(&format!("/frequency_ratios/{i}"), *v)?;
                }
                list.clone()
            }
            (None, None) => return Err(DtoError::new("/frequency_ratio", "required (or frequency_ratios)".into())),
            (Some(_), Some(_)) => {
                return Err(DtoError::new(
                    "/frequency_ratios",
                    "give frequency_ratio or frequency_ratios, not both".into(),
                ));
            }
        };
        FrfSweepJob::new(s, ratios, d.include_standard.unwrap_or(true)).map_err(DtoError::from_job)
    }
}
