//! The `reconcile` job document (its result document is in [`super::reconcile_result`], re-exported here).
//!
//! ```json
//! {"kind": "reconcile",
//!  "baseline": {"bar": {...}, "clamp": {...}, "model": {...}, "modes": 3, "modal_damping": [0.01]},
//!  "records": [{"name": "L/D 3", "overrides": {"bar": {"overhang_m": 0.048}}, "sensor_from_tip_m": 0.02,
//!               "measured": {"modes": [{"frequency_hz": 3677.3, "frequency_std_hz": 36.8}]}},
//!              {"name": "L/D 9", "overrides": {"bar": {"overhang_m": 0.144}},
//!               "recording": {"file": "ld9.csv", "format": "csv", "channels": [...]}}],
//!  "uncertain": [{"parameter": "clamp.winkler_modulus_n_m2", "min": 1e9, "max": 1e13, "scale": "log"},
//!                {"parameter": "modal_damping", "min": 1e-4, "max": 0.2}],
//!  "validation": "leave_one_out" | "leave_one_mode_out" | {"holdout": ["L/D 3"]},
//!  "candidates": "all" | ["timoshenko", "tip_mass", ...],
//!  "options": {"frequency_floor_rel": 2e-4, "analysis": {...manifest analysis options...}}}
//! ```
//!
//! `overrides` are merged into the baseline's `bar`/`clamp`/`model` objects (JSON merge patch, RFC 7396), so a
//! record only states what differs. A `recording` is one manifest recording entry (the recordings manifest's
//! fields); its `file` is resolved by the caller — relative to the job file in the CLI, an upload id in the
//! service — through the resolver given to [`ReconcileJobDoc::to_job`]. Documents with derived measurements
//! only convert with plain `TryFrom`.
//!
//! `validation` `leave_one_out` holds out each record in turn (each mode number when there are fewer than 3
//! records); `modal_damping` in `uncertain` stands for one parameter per baseline mode.

use serde::{Deserialize, Serialize};
use serde_json::Value;
use utoipa::ToSchema;

use super::DtoError;
use super::bar::{BarDoc, ClampDoc, ModelDoc, boring_bar};
pub use super::reconcile_result::{
    ComparisonDoc, DirectionCheckDoc, ModelScoreDoc, ParameterDoc, ReconcileResultDoc, RecordSummaryDoc, ResidualDoc,
    SkippedDoc,
};
use super::recordings::FileResolver;
use crate::documents::manifest::{OptionsDto, RecordingDto};
use crate::documents::patch::{BarPatchDoc, ClampPatchDoc, ModelPatchDoc};
use crate::formats::FormatError;
use crate::formats::read::{ReadOptions, read_recording};
use crate::jobs::reconcile::ReconcileJob;
use crate::physics::reconcile::{
    AcceptanceRule, Baseline, BaselineParameter, Candidate, CavityGeometry, DampingModel, DerivedMode,
    ReconcileOptions, ReconcileProblem, RecordInput, RecordSource, Scale, UncertainParameter, Validation,
};
use crate::physics::signal::AnalysisOptions;

/// The model the user believes.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BaselineDoc {
    pub bar: BarDoc,
    pub clamp: ClampDoc,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelDoc>,
    /// Number of model modes that matter (1–10).
    pub modes: usize,
    /// Viscous modal damping ratios (the last repeats).
    pub modal_damping: Vec<f64>,
}

/// Partial bar/clamp/model objects merged into the baseline's for one record.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct OverridesDoc {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bar: Option<BarPatchDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clamp: Option<ClampPatchDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelPatchDoc>,
}

/// One derived measurement of a mode.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MeasuredModeDoc {
    pub frequency_hz: f64,
    /// Standard uncertainty [Hz].
    pub frequency_std_hz: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping_ratio: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping_std: Option<f64>,
}

/// Derived measurements of one record.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MeasuredDoc {
    pub modes: Vec<MeasuredModeDoc>,
}

/// One record: a configuration and what was measured (`measured` or `recording`, not both).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RecordDoc {
    pub name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub overrides: Option<OverridesDoc>,
    /// Sensor position from the tip [m]; default: the recording's, else 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor_from_tip_m: Option<f64>,
    /// Hit position from the tip [m]; default: the recording's, else 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub impact_from_tip_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub measured: Option<MeasuredDoc>,
    /// One recordings-manifest entry (`file`, `format`, `channels`, `chain`, …).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recording: Option<RecordingDto>,
    /// Records with the same configuration are one set-up (e.g. two hits at one overhang): they share modal damping
    /// and are held out together. Default: records with identical `overrides` are one configuration.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub configuration: Option<String>,
}

/// How modal damping enters: `per_configuration` (default when `modal_damping` is uncertain: every configuration
/// has its own ratios, profiled out), `tied` (one ratio per mode for all configurations, the `modal_damping`
/// parameters fitted), `known` (the baseline's ratios are taken as measured truth).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum DampingDoc {
    PerConfiguration,
    Tied,
    Known,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ScaleDoc {
    Linear,
    Log,
}

/// A declared-uncertain baseline parameter.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct UncertainDoc {
    /// `clamp.winkler_modulus_n_m2`, `bar.youngs_modulus_pa`, `bar.density_kg_m3`,
    /// `clamp.mouth_rotational_spring_n_m_rad`, `model.tip_mass.mass_kg`, `modal_damping` or `modal_damping[k]`.
    pub parameter: String,
    pub min: f64,
    pub max: f64,
    /// Default `log` when min > 0, else `linear`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<ScaleDoc>,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ValidationNameDoc {
    LeaveOneOut,
    LeaveOneModeOut,
}

/// Named records held out.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct HoldoutDoc {
    pub holdout: Vec<String>,
}

#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(untagged)]
pub enum ValidationDoc {
    Named(ValidationNameDoc),
    Holdout(HoldoutDoc),
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum AllDoc {
    All,
}

#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(untagged)]
pub enum CandidatesDoc {
    All(AllDoc),
    List(Vec<String>),
}

/// Geometry of the hollow-bar candidate.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct CavityDoc {
    pub start_from_tip_m: Option<f64>,
    pub length_m: Option<f64>,
    pub ball_pitch_m: Option<f64>,
}

/// Options; every field optional (defaults in `ReconcileOptions`).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct ReconcileOptionsDoc {
    pub frequency_floor_rel: Option<f64>,
    pub damping_floor_rel: Option<f64>,
    pub amplitude_floor_rel: Option<f64>,
    pub min_delta_bic: Option<f64>,
    pub min_heldout_gain: Option<f64>,
    pub noise_sigmas: Option<f64>,
    /// An explanation must leave χ²/n at most this (default 100).
    pub max_chi2_per_feature: Option<f64>,
    pub try_pairs: Option<bool>,
    pub pair_pool: Option<usize>,
    pub cavity: Option<CavityDoc>,
    pub sensor_resonance_damping: Option<f64>,
    /// Butterworth order (1…8) of the undeclared low-pass candidate, if known; omitted: orders 2, 4, 6 and 8 are
    /// each fitted and the best kept.
    pub anti_alias_order: Option<u32>,
    pub max_lm_patience: Option<usize>,
    /// Refit every validation fold (slower) instead of one Gauss–Newton step; default false.
    pub validation_refit: Option<bool>,
    /// Recording analysis options (the recordings manifest's `options`).
    pub analysis: Option<OptionsDto>,
}

/// `{"kind": "reconcile", ...}`: locate, explain and model the mismatch between the model and measurements.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ReconcileJobDoc {
    pub baseline: BaselineDoc,
    pub records: Vec<RecordDoc>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub uncertain: Vec<UncertainDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub validation: Option<ValidationDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub candidates: Option<CandidatesDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub options: Option<ReconcileOptionsDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<DampingDoc>,
}

/// RFC 7396 JSON merge patch.
fn merge_patch(target: &mut Value, patch: &Value) {
    if let Value::Object(p) = patch {
        if !target.is_object() {
            *target = Value::Object(serde_json::Map::new());
        }
        if let Value::Object(t) = target {
            for (k, v) in p {
                if v.is_null() {
                    t.remove(k);
                } else {
                    merge_patch(t.entry(k.clone()).or_insert(Value::Null), v);
                }
            }
        }
    } else {
        *target = patch.clone();
    }
}

fn merged<T: Serialize + for<'de> Deserialize<'de>, P: Serialize>(
    base: &T,
    patch: Option<&P>,
    pointer: &str,
) -> Result<T, DtoError> {
    let Some(p) = patch else {
        return serde_json::from_value(serde_json::to_value(base).map_err(|e| DtoError::new(pointer, e.to_string()))?)
            .map_err(|e| DtoError::new(pointer, e.to_string()));
    };
    let p = serde_json::to_value(p).map_err(|e| DtoError::new(pointer, e.to_string()))?;
    let mut v = serde_json::to_value(base).map_err(|e| DtoError::new(pointer, e.to_string()))?;
    merge_patch(&mut v, &p);
    serde_json::from_value(v).map_err(|e| DtoError::new(pointer, e.to_string()))
}

fn format_error(e: FormatError, prefix: &str) -> DtoError {
    match e {
        FormatError::Manifest { pointer, reason } => DtoError::new(pointer, reason),
        other => DtoError::new(prefix, other.to_string()),
    }
}

fn parameter_of(name: &str, modes: usize, pointer: &str) -> Result<Vec<BaselineParameter>, DtoError> {
    Ok(match name {
        "clamp.winkler_modulus_n_m2" => vec![BaselineParameter::ClampWinklerModulus],
        "bar.youngs_modulus_pa" => vec![BaselineParameter::YoungsModulus],
        "bar.density_kg_m3" => vec![BaselineParameter::Density],
        "clamp.mouth_rotational_spring_n_m_rad" => vec![BaselineParameter::MouthRotationalSpring],
        "model.tip_mass.mass_kg" => vec![BaselineParameter::TipMass],
        "modal_damping" => (0..modes).map(|mode| BaselineParameter::ModalDamping { mode }).collect(),
        other => {
            let k = other
                .strip_prefix("modal_damping[")
                .and_then(|s| s.strip_suffix(']'))
                .and_then(|s| s.parse::<usize>().ok())
                .ok_or_else(|| {
                    DtoError::new(
                        pointer,
                        format!(
                            "unknown parameter '{other}' (clamp.winkler_modulus_n_m2, bar.youngs_modulus_pa, \
                             bar.density_kg_m3, clamp.mouth_rotational_spring_n_m_rad, model.tip_mass.mass_kg, \
                             modal_damping, modal_damping[k])"
                        ),
                    )
                })?;
            vec![BaselineParameter::ModalDamping { mode: k }]
        }
    })
}

fn options_of(doc: Option<&ReconcileOptionsDoc>) -> Result<(ReconcileOptions, AnalysisOptions), DtoError> {
    let mut o = ReconcileOptions::default();
    let Some(d) = doc else { return Ok((o, AnalysisOptions::default())) };
    let set = |dst: &mut f64, v: Option<f64>| {
        if let Some(v) = v {
            *dst = v;
        }
    };
    set(&mut o.frequency_floor_rel, d.frequency_floor_rel);
    set(&mut o.damping_floor_rel, d.damping_floor_rel);
    set(&mut o.amplitude_floor_rel, d.amplitude_floor_rel);
    set(&mut o.sensor_resonance_damping, d.sensor_resonance_damping);
    let mut rule = AcceptanceRule::default();
    set(&mut rule.min_delta_bic, d.min_delta_bic);
    set(&mut rule.min_heldout_gain, d.min_heldout_gain);
    set(&mut rule.noise_sigmas, d.noise_sigmas);
    set(&mut rule.max_chi2_per_feature, d.max_chi2_per_feature);
    o.acceptance = rule;
    if let Some(b) = d.try_pairs {
        o.try_pairs = b;
    }
    if let Some(p) = d.pair_pool {
        o.pair_pool = p;
    }
    if let Some(n) = d.anti_alias_order {
        o.anti_alias_order = Some(n);
    }
    if let Some(n) = d.max_lm_patience {
        o.max_lm_patience = n;
    }
    if let Some(b) = d.validation_refit {
        o.validation_refit = b;
    }
    if let Some(c) = &d.cavity {
        let mut g = CavityGeometry::default();
        set(&mut g.start_from_tip_m, c.start_from_tip_m);
        set(&mut g.length_m, c.length_m);
        set(&mut g.ball_pitch_m, c.ball_pitch_m);
        o.cavity = g;
    }
    let analysis = match &d.analysis {
        None => AnalysisOptions::default(),
        Some(dto) => dto.to_options().map_err(|e| match e {
            FormatError::Manifest { pointer, reason } => {
                DtoError::new(pointer.replacen("/options", "/options/analysis", 1), reason)
            }
            other => DtoError::new("/options/analysis", other.to_string()),
        })?,
    };
    Ok((o, analysis))
}

impl ReconcileJobDoc {
    /// The recording `file` references, in order (the service prefetches them).
    pub fn file_refs(&self) -> Vec<String> {
        self.records.iter().filter_map(|r| r.recording.as_ref().map(|x| x.file.clone())).collect()
    }

    /// Build the validated job; `files` reads recording files ([`super::recordings::NoFiles`] for documents with derived measurements
    /// only).
    pub fn to_job(&self, files: &dyn FileResolver) -> Result<ReconcileJob, DtoError> {
        let b = &self.baseline;
        let base_bar = boring_bar(&b.bar, &b.clamp, b.model.as_ref()).map_err(|e| prefix(e, "/baseline"))?;
        let _ = base_bar;
        let (options, analysis) = options_of(self.options.as_ref())?;
        let mut records = Vec::with_capacity(self.records.len());
        for (i, r) in self.records.iter().enumerate() {
            let p = format!("/records/{i}");
            let ov = r.overrides.clone().unwrap_or_default();
            let bar: BarDoc = merged(&b.bar, ov.bar.as_ref(), &format!("{p}/overrides/bar"))?;
            let clamp: ClampDoc = merged(&b.clamp, ov.clamp.as_ref(), &format!("{p}/overrides/clamp"))?;
            let model: Option<ModelDoc> = match (&b.model, &ov.model) {
                (m, None) => m.clone(),
                (m, Some(patch)) => {
                    Some(merged(&m.clone().unwrap_or_default(), Some(patch), &format!("{p}/overrides/model"))?)
                }
            };
            let bar = boring_bar(&bar, &clamp, model.as_ref()).map_err(|e| prefix(e, &format!("{p}/overrides")))?;
            let (source, meta) = match (&r.measured, &r.recording) {
                (Some(m), None) => (
                    RecordSource::Derived(
                        m.modes
                            .iter()
                            .enumerate()
                            .map(|(k, x)| {
                                let damping = match (x.damping_ratio, x.damping_std) {
                                    (Some(z), Some(s)) => Ok(Some((z, s))),
                                    (None, None) => Ok(None),
                                    _ => Err(DtoError::new(
                                        format!("{p}/measured/modes/{k}/damping_std"),
                                        "give damping_ratio and damping_std together".into(),
                                    )),
                                }?;
                                Ok(DerivedMode {
                                    frequency_hz: x.frequency_hz,
                                    frequency_std_hz: x.frequency_std_hz,
                                    damping,
                                })
                            })
                            .collect::<Result<Vec<_>, DtoError>>()?,
                    ),
                    None,
                ),
                (None, Some(dto)) => {
                    let rp = format!("{p}/recording");
                    let spec = dto.to_spec(&rp).map_err(|e| format_error(e, &rp))?;
                    let bytes = files.read(&spec.file).map_err(|e| DtoError::new(format!("{rp}/file"), e))?;
                    let (rec, _warnings) = read_recording(&r.name, &bytes, &spec, &ReadOptions::default())
                        .map_err(|e| format_error(e, &format!("{rp}/file")))?;
                    let meta = rec.meta.clone();
                    (RecordSource::Recording { recording: Box::new(rec), analysis: analysis.clone() }, Some(meta))
                }
                (Some(_), Some(_)) => {
                    return Err(DtoError::new(format!("{p}/recording"), "give measured or recording, not both".into()));
                }
                (None, None) => {
                    return Err(DtoError::new(format!("{p}/measured"), "give measured or recording".into()));
                }
            };
            let sensor = r.sensor_from_tip_m.or(meta.as_ref().and_then(|m| m.sensor_from_tip_m)).unwrap_or(0.0);
            let impact = r.impact_from_tip_m.or(meta.as_ref().and_then(|m| m.impact_from_tip_m)).unwrap_or(0.0);
            let mut bar = bar;
            // a declared sensor mass is part of the structure the model carries
            if let Some(m) = meta.as_ref().and_then(|m| m.chain.sensor_mass_kg) {
                bar.point_masses.push(crate::physics::beam::PointMassSpec {
                    position_from_tip_m: sensor,
                    mass_kg: m,
                    rotary_inertia_kg_m2: 0.0,
                });
            }
            let configuration = match &r.configuration {
                Some(c) if c.trim().is_empty() => {
                    return Err(DtoError::new(format!("{p}/configuration"), "must not be empty".into()));
                }
                Some(c) => c.clone(),
                None => serde_json::to_string(&r.overrides.clone().unwrap_or_default())
                    .map_err(|e| DtoError::new(format!("{p}/overrides"), e.to_string()))?,
            };
            records.push(RecordInput {
                name: r.name.clone(),
                configuration,
                bar,
                sensor_from_tip_m: sensor,
                impact_from_tip_m: impact,
                source,
            });
        }
        let mut uncertain = Vec::new();
        let mut origin = Vec::new();
        for (i, u) in self.uncertain.iter().enumerate() {
            let ps = parameter_of(&u.parameter, b.modes, &format!("/uncertain/{i}/parameter"))?;
            let scale = match u.scale {
                Some(ScaleDoc::Linear) => Scale::Linear,
                Some(ScaleDoc::Log) => Scale::Log,
                None if u.min > 0.0 => Scale::Log,
                None => Scale::Linear,
            };
            for parameter in ps {
                uncertain.push(UncertainParameter { parameter, min: u.min, max: u.max, scale });
                origin.push(i);
            }
        }
        let damped: Vec<&UncertainParameter> =
            uncertain.iter().filter(|u| matches!(u.parameter, BaselineParameter::ModalDamping { .. })).collect();
        let bounds = damped.first().map(|u| (u.min.max(1e-6), u.max));
        let damping = match (self.damping, bounds) {
            (None | Some(DampingDoc::PerConfiguration), Some((min, max))) => {
                DampingModel::PerConfiguration { min, max }
            }
            (Some(DampingDoc::PerConfiguration), None) => DampingModel::PerConfiguration { min: 1e-5, max: 0.5 },
            (Some(DampingDoc::Tied), Some(_)) => DampingModel::Tied,
            (Some(DampingDoc::Tied), None) => {
                return Err(DtoError::new(
                    "/damping",
                    "tied damping fits the modal_damping parameters: declare modal_damping in uncertain".into(),
                ));
            }
            (Some(DampingDoc::Known), Some(_)) => {
                return Err(DtoError::new(
                    "/damping",
                    "damping declared known, but modal_damping is listed as uncertain".into(),
                ));
            }
            (Some(DampingDoc::Known), None) => DampingModel::Known,
            (None, None) => DampingModel::Ignored,
        };
        if damping != DampingModel::Tied {
            let keep: Vec<bool> =
                uncertain.iter().map(|u| !matches!(u.parameter, BaselineParameter::ModalDamping { .. })).collect();
            let mut k = keep.iter();
            origin.retain(|_| *k.next().unwrap_or(&true));
            uncertain.retain(|u| !matches!(u.parameter, BaselineParameter::ModalDamping { .. }));
        }
        let validation = match &self.validation {
            None | Some(ValidationDoc::Named(ValidationNameDoc::LeaveOneOut)) => {
                if records.len() >= 3 {
                    Validation::LeaveOneRecordOut
                } else {
                    Validation::LeaveOneModeOut
                }
            }
            Some(ValidationDoc::Named(ValidationNameDoc::LeaveOneModeOut)) => Validation::LeaveOneModeOut,
            Some(ValidationDoc::Holdout(h)) => Validation::Holdout(h.holdout.clone()),
        };
        let candidates = match &self.candidates {
            None | Some(CandidatesDoc::All(_)) => Candidate::ALL.to_vec(),
            Some(CandidatesDoc::List(names)) => names
                .iter()
                .enumerate()
                .map(|(i, n)| {
                    Candidate::from_name(n).ok_or_else(|| {
                        DtoError::new(
                            format!("/candidates/{i}"),
                            format!(
                                "unknown candidate '{n}' ({})",
                                Candidate::ALL.iter().map(|c| c.name()).collect::<Vec<_>>().join(", ")
                            ),
                        )
                    })
                })
                .collect::<Result<Vec<_>, _>>()?,
        };
        let problem = ReconcileProblem::new(
            Baseline { modes: b.modes, modal_damping: b.modal_damping.clone() },
            records,
            uncertain,
            validation,
            candidates,
            options,
            damping,
        )
        .map_err(|e| match e {
            crate::physics::reconcile::ReconcileError::Invalid { field, reason } => {
                // uncertain[i] of the domain may come from one expanded document entry
                let field = remap_uncertain(&field, &origin);
                DtoError::new(super::pointer_of(&field, "/baseline/model"), reason)
            }
            other => DtoError::new("", other.to_string()),
        })?;
        Ok(ReconcileJob { problem })
    }
}

fn remap_uncertain(field: &str, origin: &[usize]) -> String {
    if let Some(rest) = field.strip_prefix("uncertain[")
        && let Some((idx, tail)) = rest.split_once(']')
        && let Ok(i) = idx.parse::<usize>()
        && let Some(o) = origin.get(i)
    {
        return format!("uncertain[{o}]{tail}");
    }
    field.to_string()
}

fn prefix(e: DtoError, p: &str) -> DtoError {
    DtoError { pointer: format!("{p}{}", e.pointer), reason: e.reason }
}

impl TryFrom<&ReconcileJobDoc> for ReconcileJob {
    type Error = DtoError;
    fn try_from(d: &ReconcileJobDoc) -> Result<Self, DtoError> {
        d.to_job(&super::recordings::NoFiles)
    }
}
