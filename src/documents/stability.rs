//! The `stability` job document, the safe-depth request (CAM endpoint) and their results.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::bar::{BarDoc, ClampDoc, ModelDoc, boring_bar};
use super::forced::{DamperDoc, ExcitationDoc, FrfSweepJobDoc, PeakSearchDoc, RatioRangeDoc, SimulationDoc};
pub use super::stability_band::{BandDoc, StabilityBandDoc};
use super::{DtoError, JobDocument};
use crate::jobs::forced::FrfSweepJob;
use crate::jobs::stability::{Band, Confidence, ConfidentLimit, ModeSource, StabilityJob, StabilityOutput, ZetaEq};
use crate::physics::stability::{
    BetterSpeedKind, EnvelopePoint, Mode, ModeUncertainty, SafeDepth, SafeDepthQuery, SpeedRange,
    rpm_from_cutting_speed,
};

/// A measured (tap-test) or given mode at the tool point.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ToolModeDoc {
    pub natural_frequency_hz: f64,
    pub stiffness_n_m: f64,
    pub damping_ratio: f64,
    /// α_j from the chip-thickness normal [deg]; default 0.
    #[serde(default)]
    pub direction_deg: f64,
    /// Standard uncertainties of f_n, k and ζ (as a recording analysis reports them, or by hand), for a safe depth
    /// at a `confidence` or a stability job's `band`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uncertainty: Option<ModeUncertaintyDoc>,
}

/// Standard uncertainties of one mode (each ≥ 0, default 0: known exactly).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct ModeUncertaintyDoc {
    #[serde(default)]
    pub natural_frequency_hz: f64,
    #[serde(default)]
    pub stiffness_n_m: f64,
    #[serde(default)]
    pub damping_ratio: f64,
}

/// A safe depth at a confidence: the limit it rests on is exceeded by the true one with this probability, under the
/// modes' stated uncertainties (seeded Monte Carlo, with the linearised value beside it).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ConfidenceDoc {
    /// In (0.5, 1), e.g. 0.95.
    pub probability: f64,
    /// Monte Carlo draws (100…100000); default 2000.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub draws: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
}

/// The answer's part at a confidence.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct SafeDepthConfidenceDoc {
    pub probability: f64,
    /// The (1 − probability) quantile of the limit at this speed [m] (Monte Carlo) …
    pub limit_depth_m: f64,
    /// … that over the safety factor [m]: the safe depth at this confidence.
    pub safe_depth_m: f64,
    /// The same quantile from the linearised limit (normal with `linearised_std_m`) [m].
    pub linearised_limit_depth_m: f64,
    pub linearised_std_m: f64,
    pub draws: usize,
}

/// Either explicit modes, or the number of bar modes to use with `bar` + `clamp`.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(untagged)]
pub enum ModesDoc {
    Count(usize),
    List(Vec<ToolModeDoc>),
}

#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RpmRangeDoc {
    pub from: f64,
    pub to: f64,
}

/// Insert geometry: κ_r, the entering angle (default 90°: the chip-thickness normal is radial).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct InsertDoc {
    #[serde(default = "ninety")]
    pub entering_angle_deg: f64,
}

fn ninety() -> f64 {
    90.0
}

/// Settings of the impact-damper sweep that gives ζ_eq. Default: a peak search over Ω/ω1 0.85 … 1.1 (see
/// `frf_sweep`'s `peak_search`) with up to 5 members per point, and ζ_eq from the one-sided 95 % upper bound of the
/// located peak gain (the safe side). With `frequency_ratio` a grid instead (ζ_eq from the SDOF fit, as before).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct DamperSweepDoc {
    /// A grid of Ω/ω1 instead of the peak search.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frequency_ratio: Option<RatioRangeDoc>,
    /// The peak search's settings (default over 0.85 … 1.1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak_search: Option<PeakSearchDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ensemble: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub simulation: Option<SimulationDoc>,
}

/// Cutting data of a stability diagram.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CuttingDoc {
    /// K_f [N/m²] (required: the thesis gives none for its hardened steel).
    pub specific_cutting_force_n_m2: f64,
}

/// `{"kind": "stability", ...}`: stability lobes, envelope, a_lim,min and Eq. (54) for comparison.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"modes": [{"natural_frequency_hz": 725.15, "stiffness_n_m": 1.2e6, "damping_ratio": 0.0045,
    "direction_deg": 0}], "force_angle_deg": 0, "cutting": {"specific_cutting_force_n_m2": 2.0e9},
    "spindle_speed_rpm": {"from": 1000, "to": 20000}}))]
pub struct StabilityJobDoc {
    /// Explicit modes, or the number of bar modes (with `bar` and `clamp`).
    pub modes: ModesDoc,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bar: Option<BarDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clamp: Option<ClampDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelDoc>,
    /// Bar modes' damping (one value or one per mode).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub modal_damping: Option<Vec<f64>>,
    /// Impact damper: mode 1 takes the ζ_eq of its FRF sweep.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damper: Option<DamperDoc>,
    /// Force amplitudes of the damper sweep (default thesis 1.78 N / 1.2×).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub excitation: Option<ExcitationDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damper_sweep: Option<DamperSweepDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub insert: Option<InsertDoc>,
    /// β, the cutting force's angle from the chip-thickness normal [deg]; default 0.
    #[serde(default)]
    pub force_angle_deg: f64,
    pub cutting: CuttingDoc,
    pub spindle_speed_rpm: RpmRangeDoc,
    /// Most points per returned lobe; default 400.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_points_per_lobe: Option<usize>,
    /// Also the uncertainty band of the envelope (explicit modes with `uncertainty`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub band: Option<BandDoc>,
}

/// The parts a stability-type document shares (also the `cutting` job's).
pub(super) struct Source<'a> {
    pub modes: &'a ModesDoc,
    pub bar: Option<&'a BarDoc>,
    pub clamp: Option<&'a ClampDoc>,
    pub model: Option<&'a ModelDoc>,
    pub modal_damping: Option<&'a Vec<f64>>,
    pub damper: Option<&'a DamperDoc>,
    pub excitation: Option<&'a ExcitationDoc>,
    pub damper_sweep: Option<&'a DamperSweepDoc>,
    pub insert: Option<&'a InsertDoc>,
}

impl Source<'_> {
    /// The impact-damper sweep document whose ζ_eq this configuration needs (its canonical form is the cache key).
    fn sweep_document(&self) -> Result<Option<FrfSweepJobDoc>, DtoError> {
        let (Some(damper), Some(bar), Some(clamp)) = (self.damper, self.bar, self.clamp) else { return Ok(None) };
        let ModesDoc::Count(n) = self.modes else {
            return Err(DtoError::new(
                "/damper",
                "a damper needs the bar model (modes as a count with bar and clamp)".into(),
            ));
        };
        let sweep = self.damper_sweep.cloned().unwrap_or_default();
        let (frequency_ratio, peak_search, include_standard) = match (sweep.frequency_ratio, sweep.peak_search) {
            (Some(_), Some(_)) => {
                return Err(DtoError::new(
                    "/damper_sweep/peak_search",
                    "give a peak search or a frequency_ratio grid, not both".into(),
                ));
            }
            (Some(grid), None) => (Some(grid), None, Some(false)),
            (None, search) => (None, Some(search.unwrap_or_else(|| PeakSearchDoc::over(0.85, 1.1))), None),
        };
        Ok(Some(FrfSweepJobDoc {
            bar: bar.clone(),
            clamp: clamp.clone(),
            model: self.model.cloned(),
            modes: *n,
            modal_damping: self.modal_damping.cloned().unwrap_or_else(|| vec![0.0045]),
            damper: Some(damper.clone()),
            excitation: self.excitation.cloned().unwrap_or(ExcitationDoc {
                force_x_n: None,
                force_y_n: None,
                frequency_ratio: None,
                frequency_hz: None,
                series: None,
            }),
            frequency_ratio,
            frequency_ratios: None,
            include_standard,
            peak_search,
            simulation: sweep.simulation,
            ensemble: sweep.ensemble.unwrap_or(5),
            seed: sweep.seed.unwrap_or(1),
        }))
    }

    pub(super) fn mode_source(&self, zeta_override: Option<f64>) -> Result<ModeSource, DtoError> {
        match self.modes {
            ModesDoc::List(list) => {
                for (name, present) in
                    [("bar", self.bar.is_some()), ("clamp", self.clamp.is_some()), ("damper", self.damper.is_some())]
                {
                    if present {
                        return Err(DtoError::new(
                            format!("/{name}"),
                            "explicit modes are given; remove the bar model".into(),
                        ));
                    }
                }
                Ok(ModeSource::Explicit(
                    list.iter()
                        .map(|m| Mode {
                            natural_frequency_hz: m.natural_frequency_hz,
                            stiffness_n_m: m.stiffness_n_m,
                            damping_ratio: m.damping_ratio,
                            direction_deg: m.direction_deg,
                        })
                        .collect(),
                ))
            }
            ModesDoc::Count(n) => {
                let (Some(bar), Some(clamp)) = (self.bar, self.clamp) else {
                    return Err(DtoError::new("/bar", "required with a mode count (or give explicit modes)".into()));
                };
                if *n == 0 || *n > crate::jobs::modal::MAX_JOB_MODES {
                    return Err(DtoError::new(
                        "/modes",
                        format!("must be 1…{}, got {n}", crate::jobs::modal::MAX_JOB_MODES),
                    ));
                }
                let bb = boring_bar(bar, clamp, self.model)?;
                let damper_sweep = match (&zeta_override, self.sweep_document()?) {
                    (None, Some(doc)) => Some(Box::new(FrfSweepJob::try_from(&doc).map_err(under_damper_sweep)?)),
                    _ => None,
                };
                let modal_damping = self.modal_damping.cloned().unwrap_or_else(|| vec![0.0045]);
                for (i, z) in modal_damping.iter().enumerate() {
                    if !(z.is_finite() && *z > 0.0 && *z < 1.0) {
                        return Err(DtoError::new(
                            format!("/modal_damping/{i}"),
                            format!("must be in (0, 1), got {z}"),
                        ));
                    }
                }
                Ok(ModeSource::Bar {
                    bar: Box::new(bb),
                    modes: *n,
                    modal_damping,
                    entering_angle_deg: self.insert.map_or(90.0, |i| i.entering_angle_deg),
                    damper_sweep,
                    mode1_damping_override: zeta_override,
                })
            }
        }
    }
}

/// A sweep document's error as this document's: the sweep's own settings live under `/damper_sweep`.
fn under_damper_sweep(mut e: DtoError) -> DtoError {
    let own = ["/peak_search", "/frequency_ratio", "/simulation", "/ensemble", "/seed"];
    if own.iter().any(|p| e.pointer == *p || e.pointer.starts_with(&format!("{p}/"))) {
        e.pointer = format!("/damper_sweep{}", e.pointer);
    }
    e
}

fn speed_range(r: &RpmRangeDoc, pointer: &str) -> Result<SpeedRange, DtoError> {
    if !(r.from.is_finite() && r.from > 0.0) {
        return Err(DtoError::new(format!("{pointer}/from"), format!("must be > 0 rpm, got {}", r.from)));
    }
    if !(r.to.is_finite() && r.to > r.from) {
        return Err(DtoError::new(format!("{pointer}/to"), format!("must be > from ({}), got {}", r.from, r.to)));
    }
    Ok(SpeedRange { from_rpm: r.from, to_rpm: r.to })
}

impl StabilityJobDoc {
    fn source(&self) -> Source<'_> {
        Source {
            modes: &self.modes,
            bar: self.bar.as_ref(),
            clamp: self.clamp.as_ref(),
            model: self.model.as_ref(),
            modal_damping: self.modal_damping.as_ref(),
            damper: self.damper.as_ref(),
            excitation: self.excitation.as_ref(),
            damper_sweep: self.damper_sweep.as_ref(),
            insert: self.insert.as_ref(),
        }
    }
}

/// The band request with the explicit modes' uncertainties (a mode without `uncertainty` is known exactly); a bar
/// model's modes have none: refused naming `/band`.
fn band_request(b: &BandDoc, modes: &ModesDoc) -> Result<Band, DtoError> {
    let ModesDoc::List(list) = modes else {
        return Err(DtoError::new(
            "/band",
            "a band needs explicit modes with their uncertainty (a bar model's modes have none)".into(),
        ));
    };
    Ok(Band {
        uncertainties: list.iter().map(|m| uncertainty(m.uncertainty.unwrap_or_default())).collect(),
        probabilities: b.probabilities.clone(),
        draws: b.draws,
        seed: b.seed,
        speeds: b.speeds,
    })
}

fn uncertainty(u: ModeUncertaintyDoc) -> ModeUncertainty {
    ModeUncertainty {
        natural_frequency_hz: u.natural_frequency_hz,
        stiffness_n_m: u.stiffness_n_m,
        damping_ratio: u.damping_ratio,
    }
}

impl TryFrom<&StabilityJobDoc> for StabilityJob {
    type Error = DtoError;
    fn try_from(d: &StabilityJobDoc) -> Result<Self, DtoError> {
        let band = d.band.as_ref().map(|b| band_request(b, &d.modes)).transpose()?;
        let job = StabilityJob::new(
            d.source().mode_source(None)?,
            d.force_angle_deg,
            d.cutting.specific_cutting_force_n_m2,
            speed_range(&d.spindle_speed_rpm, "/spindle_speed_rpm")?,
            d.max_points_per_lobe.unwrap_or(400),
        )
        .map_err(DtoError::from_job)?;
        match band {
            Some(b) => job.with_band(b).map_err(DtoError::from_job),
            None => Ok(job),
        }
    }
}

/// Safe-depth cutting data: K_f, the speed (directly or from cutting speed and bore), and a safety factor ≥ 1.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SafeCuttingDoc {
    pub specific_cutting_force_n_m2: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spindle_speed_rpm: Option<f64>,
    /// v_c [m/min]; with `bore_diameter_m` instead of `spindle_speed_rpm` (n = v_c/(πD)).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cutting_speed_m_min: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bore_diameter_m: Option<f64>,
    /// Safe depth = stability limit / safety factor (≥ 1); default 1.5.
    #[serde(default = "one_five")]
    pub safety_factor: f64,
}

fn one_five() -> f64 {
    1.5
}

/// `POST /v1/safe-depth`: how deep may this bar cut at this speed without chatter?
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"bar": {"overhang_m": 0.112, "diameter_m": 0.016, "area_m2": 1.64e-4,
    "second_moment_m4": 2.84e-9, "density_kg_m3": 7860, "youngs_modulus_pa": 2.0e11, "poisson_ratio": 0.33},
    "clamp": {"length_m": 0.105, "winkler_modulus_n_m2": 4.25e10}, "modal_damping": [0.0045],
    "cutting": {"specific_cutting_force_n_m2": 2.0e9, "spindle_speed_rpm": 3000, "safety_factor": 1.5},
    "search_range_rpm": {"from": 1000, "to": 6000}}))]
pub struct SafeDepthRequestDoc {
    /// Explicit modes, or the number of bar modes (default 2 with `bar` and `clamp`).
    #[serde(default = "two_modes")]
    pub modes: ModesDoc,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bar: Option<BarDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clamp: Option<ClampDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub modal_damping: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damper: Option<DamperDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub excitation: Option<ExcitationDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damper_sweep: Option<DamperSweepDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub insert: Option<InsertDoc>,
    #[serde(default)]
    pub force_angle_deg: f64,
    pub cutting: SafeCuttingDoc,
    /// Where to look for speeds that allow deeper cuts; default 0.5 … 1.5 × the speed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub search_range_rpm: Option<RpmRangeDoc>,
    /// Also the safe depth at this confidence (explicit modes with `uncertainty`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub confidence: Option<ConfidenceDoc>,
}

fn two_modes() -> ModesDoc {
    ModesDoc::Count(2)
}

impl SafeDepthRequestDoc {
    fn source(&self) -> Source<'_> {
        Source {
            modes: &self.modes,
            bar: self.bar.as_ref(),
            clamp: self.clamp.as_ref(),
            model: self.model.as_ref(),
            modal_damping: self.modal_damping.as_ref(),
            damper: self.damper.as_ref(),
            excitation: self.excitation.as_ref(),
            damper_sweep: self.damper_sweep.as_ref(),
            insert: self.insert.as_ref(),
        }
    }

    /// The confidence request, with the explicit modes' uncertainties; `None` without `confidence`.
    pub fn confidence(&self) -> Result<Option<Confidence>, DtoError> {
        let Some(c) = &self.confidence else { return Ok(None) };
        let ModesDoc::List(list) = &self.modes else {
            return Err(DtoError::new(
                "/confidence",
                "a confidence needs explicit modes with their uncertainty (a bar model's modes have none)".into(),
            ));
        };
        Ok(Some(Confidence {
            uncertainties: list.iter().map(|m| uncertainty(m.uncertainty.unwrap_or_default())).collect(),
            probability: c.probability,
            draws: c.draws.unwrap_or(2000),
            seed: c.seed.unwrap_or(1),
        }))
    }

    /// The impact-damper FRF sweep whose ζ_eq this request needs, as a job document (its canonical form is the key
    /// of the ζ_eq cache in the store); `None` without a damper.
    pub fn damper_sweep_document(&self) -> Result<Option<JobDocument>, DtoError> {
        Ok(self.source().sweep_document()?.map(JobDocument::FrfSweep))
    }

    /// The validated stability job and query. With a damper, `zeta_eq` (cached) avoids re-running the sweep; without
    /// it the sweep runs inside the job.
    pub fn to_job(&self, zeta_eq: Option<f64>) -> Result<(StabilityJob, SafeDepthQuery), DtoError> {
        let c = &self.cutting;
        let n = match (c.spindle_speed_rpm, c.cutting_speed_m_min, c.bore_diameter_m) {
            (Some(n), None, None) => n,
            (None, Some(v), Some(d)) => rpm_from_cutting_speed(v, d).map_err(|e| {
                let p = if e.to_string().contains("bore") {
                    "/cutting/bore_diameter_m"
                } else {
                    "/cutting/cutting_speed_m_min"
                };
                DtoError::new(p, e.to_string())
            })?,
            (None, Some(_), None) => {
                return Err(DtoError::new("/cutting/bore_diameter_m", "required with cutting_speed_m_min".into()));
            }
            (None, None, _) => {
                return Err(DtoError::new(
                    "/cutting/spindle_speed_rpm",
                    "give spindle_speed_rpm or cutting_speed_m_min + bore_diameter_m".into(),
                ));
            }
            _ => return Err(DtoError::new("/cutting/spindle_speed_rpm", "give the speed one way only".into())),
        };
        if !(n.is_finite() && n > 0.0) {
            return Err(DtoError::new("/cutting/spindle_speed_rpm", format!("must be > 0, got {n}")));
        }
        let range = match &self.search_range_rpm {
            Some(r) => speed_range(r, "/search_range_rpm")?,
            None => SpeedRange { from_rpm: 0.5 * n, to_rpm: 1.5 * n },
        };
        if !range.contains(n) {
            return Err(DtoError::new(
                "/cutting/spindle_speed_rpm",
                format!("{n} rpm lies outside the search range {} … {} rpm", range.from_rpm, range.to_rpm),
            ));
        }
        let sf = c.safety_factor;
        if !(sf.is_finite() && sf >= 1.0) {
            return Err(DtoError::new("/cutting/safety_factor", format!("must be >= 1 (limit / factor), got {sf}")));
        }
        let job = StabilityJob::new(
            self.source().mode_source(zeta_eq)?,
            self.force_angle_deg,
            c.specific_cutting_force_n_m2,
            range,
            50,
        )
        .map_err(DtoError::from_job)
        .map_err(|e| {
            if e.pointer.starts_with("/cutting/specific") || e.pointer.starts_with("/spindle_speed_rpm") {
                DtoError { pointer: e.pointer.replace("/spindle_speed_rpm", "/search_range_rpm"), reason: e.reason }
            } else {
                e
            }
        })?;
        Ok((job, SafeDepthQuery { spindle_speed_rpm: n, safety_factor: sf, search_range_rpm: None }))
    }
}

/// One lobe point.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct LobePointDoc {
    pub spindle_speed_rpm: f64,
    pub depth_m: f64,
    pub chatter_frequency_hz: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct LobeDoc {
    pub index: u32,
    pub points: Vec<LobePointDoc>,
}

#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct EnvelopePointDoc {
    pub spindle_speed_rpm: f64,
    pub depth_m: f64,
    pub chatter_frequency_hz: f64,
    pub lobe_index: u32,
}

impl From<&EnvelopePoint> for EnvelopePointDoc {
    fn from(p: &EnvelopePoint) -> Self {
        EnvelopePointDoc {
            spindle_speed_rpm: p.spindle_speed_rpm,
            depth_m: p.depth_m,
            chatter_frequency_hz: p.chatter_frequency_hz,
            lobe_index: p.lobe_index,
        }
    }
}

/// Result of a `stability` job.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct StabilityResultDoc {
    /// a_lim,min [m]: below it every speed is stable.
    pub min_depth_m: f64,
    pub min_depth_chatter_frequency_hz: f64,
    /// Thesis Eq. (54), 2kζ(1+ζ)/(K_f μ), for a single mode.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub eq54_sdof_min_depth_m: Option<f64>,
    /// Eq. (54) per mode acting alone.
    pub mode_min_depth_m: Vec<Option<f64>>,
    pub directional_factors: Vec<f64>,
    pub lobes: Vec<LobeDoc>,
    pub envelope: Vec<EnvelopePointDoc>,
    /// The modes used (from the bar model when given).
    pub modes: Vec<ToolModeDoc>,
    /// ζ_eq of the impact damper (mode 1) and its bootstrap error.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zeta_eq: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zeta_eq_std: Option<f64>,
    /// What `zeta_eq` is: `peak_search_upper_95` (ζ at the one-sided 95 % upper bound of a peak search's peak
    /// gain, the safe side), `grid_sdof_fit` (SDOF fit of a grid sweep) or `given`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zeta_eq_basis: Option<String>,
    /// With `band`: the envelope's uncertainty band (the `modes` above then carry their `uncertainty`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub band: Option<StabilityBandDoc>,
}

pub(super) fn modes_doc(m: &[Mode]) -> Vec<ToolModeDoc> {
    m.iter()
        .map(|m| ToolModeDoc {
            natural_frequency_hz: m.natural_frequency_hz,
            stiffness_n_m: m.stiffness_n_m,
            damping_ratio: m.damping_ratio,
            direction_deg: m.direction_deg,
            uncertainty: None,
        })
        .collect()
}

impl From<&StabilityOutput> for StabilityResultDoc {
    fn from(o: &StabilityOutput) -> Self {
        let d = &o.diagram;
        StabilityResultDoc {
            min_depth_m: d.min_depth_m,
            min_depth_chatter_frequency_hz: d.min_depth_chatter_frequency_hz,
            eq54_sdof_min_depth_m: d.eq54_sdof_min_depth_m,
            mode_min_depth_m: d.mode_min_depth_m.clone(),
            directional_factors: d.directional_factors.clone(),
            lobes: d
                .lobes
                .iter()
                .map(|l| LobeDoc {
                    index: l.index,
                    points: l
                        .points
                        .iter()
                        .map(|p| LobePointDoc {
                            spindle_speed_rpm: p.spindle_speed_rpm,
                            depth_m: p.depth_m,
                            chatter_frequency_hz: p.chatter_frequency_hz,
                        })
                        .collect(),
                })
                .collect(),
            envelope: d.envelope.iter().map(EnvelopePointDoc::from).collect(),
            modes: match &o.band {
                None => modes_doc(&o.modes),
                Some(b) => modes_doc(&o.modes)
                    .into_iter()
                    .zip(&b.uncertainties)
                    .map(|(m, u)| ToolModeDoc {
                        uncertainty: Some(ModeUncertaintyDoc {
                            natural_frequency_hz: u.natural_frequency_hz,
                            stiffness_n_m: u.stiffness_n_m,
                            damping_ratio: u.damping_ratio,
                        }),
                        ..m
                    })
                    .collect(),
            },
            zeta_eq: o.zeta_eq.map(|z| z.value),
            zeta_eq_std: o.zeta_eq.and_then(|z| z.std),
            zeta_eq_basis: o.zeta_eq.map(|z| z.basis.as_str().to_string()),
            band: o.band.as_ref().map(StabilityBandDoc::from),
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct BetterSpeedDoc {
    pub spindle_speed_rpm: f64,
    pub limit_depth_m: f64,
    pub safe_depth_m: f64,
    pub lobe_index: u32,
    pub chatter_frequency_hz: f64,
    /// `nearest_peak_below`, `nearest_peak_above` or `deepest_in_range`.
    pub kind: String,
}

/// Answer of `POST /v1/safe-depth`.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct SafeDepthResultDoc {
    pub spindle_speed_rpm: f64,
    /// Recommended maximum depth of cut [m] = limit / safety factor.
    pub safe_depth_m: f64,
    /// Stability limit at this speed [m].
    pub limit_depth_m: f64,
    pub safety_factor: f64,
    pub limiting_lobe: u32,
    pub chatter_frequency_hz: f64,
    /// a_lim,min [m].
    pub min_depth_m: f64,
    pub better_speeds: Vec<BetterSpeedDoc>,
    pub modes: Vec<ToolModeDoc>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zeta_eq: Option<f64>,
    /// What `zeta_eq` is: `peak_search_upper_95` (the default sweep: ζ at the one-sided 95 % upper bound of the
    /// located peak gain, the safe side) or `grid_sdof_fit` (a `frequency_ratio` grid's SDOF fit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub zeta_eq_basis: Option<String>,
    /// With `confidence`: the safe depth at that confidence.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub confidence: Option<SafeDepthConfidenceDoc>,
    /// With `?plots=true`: the stability limit over the search range that the answer was read from.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub envelope: Vec<EnvelopePointDoc>,
    /// With `?plots=true`: `lobes`, the envelope with the chosen speed, its safe depth and the better speeds
    /// marked (SVG).
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub plots: std::collections::BTreeMap<String, String>,
}

impl SafeDepthResultDoc {
    /// The same answer with its safe depth at a confidence.
    pub fn with_confidence(mut self, c: &ConfidentLimit) -> Self {
        self.confidence = Some(SafeDepthConfidenceDoc {
            probability: c.probability,
            limit_depth_m: c.limit_m,
            safe_depth_m: c.limit_m / self.safety_factor,
            linearised_limit_depth_m: c.linearised_limit_m,
            linearised_std_m: c.linearised_std_m,
            draws: c.draws,
        });
        self
    }

    /// The same answer with its envelope (the plot is drawn by the render layer from it).
    pub fn with_envelope(mut self, sd: &SafeDepth) -> Self {
        self.envelope = sd.envelope.iter().map(EnvelopePointDoc::from).collect();
        self
    }

    /// The answer; `zeta_eq` is the damper's ζ in mode 1 and what it was read from.
    pub fn new(sd: &SafeDepth, modes: &[Mode], zeta_eq: Option<ZetaEq>) -> Self {
        SafeDepthResultDoc {
            spindle_speed_rpm: sd.spindle_speed_rpm,
            safe_depth_m: sd.safe_depth_m,
            limit_depth_m: sd.limit_depth_m,
            safety_factor: sd.safety_factor,
            limiting_lobe: sd.limiting_lobe,
            chatter_frequency_hz: sd.chatter_frequency_hz,
            min_depth_m: sd.min_depth_m,
            better_speeds: sd
                .better_speeds
                .iter()
                .map(|b| BetterSpeedDoc {
                    spindle_speed_rpm: b.spindle_speed_rpm,
                    limit_depth_m: b.limit_depth_m,
                    safe_depth_m: b.safe_depth_m,
                    lobe_index: b.lobe_index,
                    chatter_frequency_hz: b.chatter_frequency_hz,
                    kind: match b.kind {
                        BetterSpeedKind::NearestPeakBelow => "nearest_peak_below",
                        BetterSpeedKind::NearestPeakAbove => "nearest_peak_above",
                        BetterSpeedKind::DeepestInRange => "deepest_in_range",
                    }
                    .into(),
                })
                .collect(),
            modes: modes_doc(modes),
            zeta_eq: zeta_eq.map(|z| z.value),
            zeta_eq_basis: zeta_eq.map(|z| z.basis.as_str().to_string()),
            confidence: None,
            envelope: Vec::new(),
            plots: Default::default(),
        }
    }
}
