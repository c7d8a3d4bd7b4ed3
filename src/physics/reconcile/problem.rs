//! The inputs of a reconciliation: the baseline the user believes, the records (derived measurements or raw
//! recordings), which baseline parameters are uncertain (with bounds), the validation split, the candidate library
//! to try and the options of the noise model and the acceptance rule.
//!
//! Everything here is a validated domain value: [`ReconcileProblem::validate`] checks every field once and names it
//! with the job document's dotted path (`records[2].measured.modes[0].frequency_std_hz`, `uncertain[1].min`, …).

use super::ReconcileError;
// the search scale and the cavity geometry belong to the candidate library (which the problem lists)
use super::candidates::Candidate;
pub use super::candidates::{CavityGeometry, Scale};
use crate::physics::beam::{BoringBar, ClampSpec};
use crate::physics::signal::{AnalysisOptions, Recording};

/// A baseline parameter the user declares uncertain (the closed list the job document accepts).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BaselineParameter {
    /// `clamp.winkler_modulus_n_m2`: the Winkler modulus of the clamp [N/m²]; with several segments, all are scaled
    /// together (their ratios are the user's belief).
    ClampWinklerModulus,
    /// `bar.youngs_modulus_pa` [Pa].
    YoungsModulus,
    /// `bar.density_kg_m3` [kg/m³].
    Density,
    /// `clamp.mouth_rotational_spring_n_m_rad` [N·m/rad].
    MouthRotationalSpring,
    /// `model.tip_mass.mass_kg` [kg] (a tip mass whose value is unknown, e.g. the aluminium strip's 5–10 g).
    TipMass,
    /// `modal_damping[k]`: viscous damping ratio of model mode k (0-based) [-].
    ModalDamping { mode: usize },
}

impl BaselineParameter {
    /// The job document's name of the parameter.
    pub fn name(&self) -> String {
        match self {
            BaselineParameter::ClampWinklerModulus => "clamp.winkler_modulus_n_m2".into(),
            BaselineParameter::YoungsModulus => "bar.youngs_modulus_pa".into(),
            BaselineParameter::Density => "bar.density_kg_m3".into(),
            BaselineParameter::MouthRotationalSpring => "clamp.mouth_rotational_spring_n_m_rad".into(),
            BaselineParameter::TipMass => "model.tip_mass.mass_kg".into(),
            BaselineParameter::ModalDamping { mode } => format!("modal_damping[{mode}]"),
        }
    }

    /// SI unit of the value.
    pub fn unit(&self) -> &'static str {
        match self {
            BaselineParameter::ClampWinklerModulus => "N/m^2",
            BaselineParameter::YoungsModulus => "Pa",
            BaselineParameter::Density => "kg/m^3",
            BaselineParameter::MouthRotationalSpring => "N*m/rad",
            BaselineParameter::TipMass => "kg",
            BaselineParameter::ModalDamping { .. } => "-",
        }
    }

    /// True if the parameter changes the beam (a new modal solve is needed), false for damping.
    pub fn is_structural(&self) -> bool {
        !matches!(self, BaselineParameter::ModalDamping { .. })
    }

    /// The user's belief for this parameter in `bar` (`None` when the bar does not carry it, e.g. no tip mass).
    pub fn belief(&self, bar: &BoringBar, baseline: &Baseline) -> Option<f64> {
        match self {
            BaselineParameter::ClampWinklerModulus => match &bar.clamp {
                ClampSpec::Winkler { segments } => segments.first().map(|s| s.winkler_modulus_n_m2),
                ClampSpec::Rigid => None,
            },
            BaselineParameter::YoungsModulus => Some(bar.bar.material.youngs_modulus_pa),
            BaselineParameter::Density => Some(bar.bar.material.density_kg_m3),
            BaselineParameter::MouthRotationalSpring => bar.mouth_rotational_spring_n_m_rad,
            BaselineParameter::TipMass => bar.tip_mass.map(|t| t.mass_kg),
            BaselineParameter::ModalDamping { mode } => baseline.damping_of(*mode),
        }
    }
}

/// A declared-uncertain baseline parameter with its search bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UncertainParameter {
    pub parameter: BaselineParameter,
    pub min: f64,
    pub max: f64,
    pub scale: Scale,
}

/// The modal side of the baseline that is not part of the bar: how many modes matter and their damping.
#[derive(Debug, Clone, PartialEq)]
pub struct Baseline {
    /// Number of model modes the user cares about (≥ 1); the solver computes at least the measured count + 2.
    pub modes: usize,
    /// Viscous modal damping ratios ζ_k (the last one repeats for higher modes).
    pub modal_damping: Vec<f64>,
}

impl Baseline {
    /// ζ of mode `k` (0-based), the last given value repeating.
    pub fn damping_of(&self, k: usize) -> Option<f64> {
        self.modal_damping.get(k.min(self.modal_damping.len().saturating_sub(1))).copied()
    }
}

/// One derived measurement of a mode (from a table or an earlier analysis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DerivedMode {
    pub frequency_hz: f64,
    /// Standard uncertainty of the frequency [Hz].
    pub frequency_std_hz: f64,
    /// Damping ratio and its standard uncertainty, if measured.
    pub damping: Option<(f64, f64)>,
}

/// Where a record's measured features come from.
#[derive(Debug, Clone, PartialEq)]
// a handful of records per job: boxing the analysis options would buy nothing
#[allow(clippy::large_enum_variant)]
pub enum RecordSource {
    /// Frequencies (and optionally damping) already derived.
    Derived(Vec<DerivedMode>),
    /// A recording (time series or FRF) analysed by `analyze_recording` with these options.
    Recording { recording: Box<Recording>, analysis: AnalysisOptions },
}

/// One record: a test configuration (its own bar, e.g. one overhang), where the sensor and the hit were, and what
/// was measured.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordInput {
    pub name: String,
    /// Records with the same key are one configuration (same set-up: e.g. two hits at one overhang); they share the
    /// modal damping under [`DampingModel::PerConfiguration`] and are held out together in validation.
    pub configuration: String,
    /// The baseline bar of this record (the job's baseline with the record's overrides applied).
    pub bar: BoringBar,
    /// Sensor position, distance from the tip [m].
    pub sensor_from_tip_m: f64,
    /// Impact (force) position, distance from the tip [m].
    pub impact_from_tip_m: f64,
    pub source: RecordSource,
}

/// How modal damping enters the reconciliation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DampingModel {
    /// Every configuration has its own damping ratio per mode (clamped bars damp differently at every overhang):
    /// nuisance parameters profiled out of every fit within `[min, max]`. Damping physics (friction) is judged only
    /// on evidence inside a configuration: the change of damping during a decay and between hit levels. The default
    /// when `modal_damping` is declared uncertain.
    PerConfiguration { min: f64, max: f64 },
    /// One damping ratio per model mode, shared by all configurations (the `modal_damping` parameters in
    /// `uncertain` are fitted): the user ties them.
    Tied,
    /// The baseline's damping ratios are known: damping features are compared with them.
    Known,
    /// No damping features (modal damping neither uncertain nor declared known).
    Ignored,
}

impl DampingModel {
    /// True if damping features enter the residuals.
    pub fn uses_damping(&self) -> bool {
        !matches!(self, DampingModel::Ignored)
    }
}

impl RecordInput {
    /// Sample rate and declared low-pass of a time-series recording (what decides which modes above the Nyquist
    /// frequency can alias into the band); `None` for derived data, FRFs and recordings without a declared filter.
    pub fn acquisition(&self) -> Option<(f64, crate::physics::signal::Lowpass)> {
        use crate::physics::signal::RecordingData;
        let RecordSource::Recording { recording, .. } = &self.source else { return None };
        let RecordingData::TimeSeries(ts) = &recording.data else { return None };
        recording.meta.chain.lowpass.map(|lp| (ts.sample_rate_hz, lp))
    }
}

/// Which records (or modes) are kept out of the fit to measure the held-out error.
#[derive(Debug, Clone, PartialEq)]
pub enum Validation {
    /// Each record in turn is held out; the model is refitted on the others and predicts it.
    LeaveOneRecordOut,
    /// Each mode number (over all records) in turn is held out (for sets with fewer than 3 records).
    LeaveOneModeOut,
    /// The named records are held out once.
    Holdout(Vec<String>),
}

/// The acceptance rule: when a candidate counts as physics the data demand.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AcceptanceRule {
    /// BIC(baseline) − BIC(candidate) must exceed this (default 10: "very strong" evidence, Kass & Raftery).
    pub min_delta_bic: f64,
    /// Held-out RMS error of the baseline over the candidate's must exceed this factor (default 3: the improvement the
    /// issue asks a concealed effect to show), over all held-out features or over those the candidate moves by more
    /// than 1σ.
    pub min_heldout_gain: f64,
    /// "Consistent with noise": χ² ≤ dof + this × √(2 dof) and held-out RMS² ≤ 1 + this × √(2 / n_heldout)
    /// (default 3, i.e. about the 0.2 % upper tail).
    pub noise_sigmas: f64,
    /// An explanation must fit: χ²/n of the model with it at most this (default 100, residuals of 10σ on average).
    /// A candidate that lowers a gross mismatch by orders of magnitude but leaves it gross has not explained it —
    /// something else is missing as well — and is reported as a partial improvement, never as the missing physics.
    pub max_chi2_per_feature: f64,
}

impl Default for AcceptanceRule {
    fn default() -> Self {
        Self { min_delta_bic: 10.0, min_heldout_gain: 3.0, noise_sigmas: 3.0, max_chi2_per_feature: 100.0 }
    }
}

/// Options of the noise model, the search and the acceptance rule. Defaults per field.
#[derive(Debug, Clone, PartialEq)]
pub struct ReconcileOptions {
    /// Relative floor of a frequency's standard uncertainty (repeatability of re-clamped hammer tests); default 2e-4.
    pub frequency_floor_rel: f64,
    /// Relative floor of a damping ratio's uncertainty; default 0.05.
    pub damping_floor_rel: f64,
    /// Floor of the uncertainty of ln |H| at a peak (FRF amplitude, resolution and leakage); default 0.05.
    pub amplitude_floor_rel: f64,
    pub acceptance: AcceptanceRule,
    /// Try pairs of the best candidates when no single one brings the residuals down to noise; default true.
    pub try_pairs: bool,
    /// How many of the best single candidates are paired; default 4.
    pub pair_pool: usize,
    /// Hollow-bar candidate geometry.
    pub cavity: CavityGeometry,
    /// Damping ratio of the mounted-sensor resonance candidate; default 0.02.
    pub sensor_resonance_damping: f64,
    /// Order of the anti-alias (Butterworth) candidate when it is known; default `None`: orders 2, 4, 6 and 8 are
    /// fitted in turn as forms of the candidate, the best kept.
    pub anti_alias_order: Option<u32>,
    /// Largest number of LM evaluations per fit, in units of (parameters + 1); default 20.
    pub max_lm_patience: usize,
    /// Validation folds refit by Levenberg–Marquardt (true) or take one Gauss–Newton step from the all-data optimum
    /// and evaluate the held-out features there (false, default: exact for models linear in their parameters and
    /// an order of magnitude cheaper).
    pub validation_refit: bool,
}

impl Default for ReconcileOptions {
    fn default() -> Self {
        Self {
            frequency_floor_rel: 2e-4,
            damping_floor_rel: 0.05,
            amplitude_floor_rel: 0.05,
            acceptance: AcceptanceRule::default(),
            try_pairs: true,
            pair_pool: 4,
            cavity: CavityGeometry::default(),
            sensor_resonance_damping: 0.02,
            anti_alias_order: None,
            max_lm_patience: 20,
            validation_refit: false,
        }
    }
}

/// A complete reconciliation request.
#[derive(Debug, Clone, PartialEq)]
pub struct ReconcileProblem {
    pub(super) baseline: Baseline,
    pub(super) records: Vec<RecordInput>,
    pub(super) uncertain: Vec<UncertainParameter>,
    pub(super) validation: Validation,
    pub(super) candidates: Vec<Candidate>,
    pub(super) options: ReconcileOptions,
    pub(super) damping: DampingModel,
}

fn invalid(field: impl Into<String>, reason: impl Into<String>) -> ReconcileError {
    ReconcileError::Invalid { field: field.into(), reason: reason.into() }
}

fn finite_positive(field: &str, v: f64) -> Result<(), ReconcileError> {
    if !(v.is_finite() && v > 0.0) { Err(invalid(field, format!("must be finite and > 0, got {v}"))) } else { Ok(()) }
}

impl ReconcileProblem {
    /// The problem, checked once (every field; errors name the document path): a built problem is valid, and
    /// [`super::reconcile`] trusts it. Its fields are visible to the reconcile modules only.
    pub fn new(
        baseline: Baseline,
        records: Vec<RecordInput>,
        uncertain: Vec<UncertainParameter>,
        validation: Validation,
        candidates: Vec<Candidate>,
        options: ReconcileOptions,
        damping: DampingModel,
    ) -> Result<Self, ReconcileError> {
        let p = ReconcileProblem { baseline, records, uncertain, validation, candidates, options, damping };
        p.validate()?;
        Ok(p)
    }

    pub fn baseline(&self) -> &Baseline {
        &self.baseline
    }

    pub fn records(&self) -> &[RecordInput] {
        &self.records
    }

    pub fn uncertain(&self) -> &[UncertainParameter] {
        &self.uncertain
    }

    pub fn candidates(&self) -> &[Candidate] {
        &self.candidates
    }

    pub fn options(&self) -> &ReconcileOptions {
        &self.options
    }

    fn validate(&self) -> Result<(), ReconcileError> {
        let b = &self.baseline;
        if b.modes == 0 || b.modes > 10 {
            return Err(invalid("baseline.modes", format!("must be between 1 and 10, got {}", b.modes)));
        }
        if b.modal_damping.is_empty() {
            return Err(invalid("baseline.modal_damping", "give at least one damping ratio"));
        }
        for (i, z) in b.modal_damping.iter().enumerate() {
            if !(z.is_finite() && *z > 0.0 && *z < 1.0) {
                return Err(invalid(format!("baseline.modal_damping[{i}]"), format!("must be in (0, 1), got {z}")));
            }
        }
        if self.records.is_empty() {
            return Err(invalid("records", "at least one record is needed"));
        }
        if self.records.len() > 64 {
            return Err(invalid("records", format!("at most 64 records, got {}", self.records.len())));
        }
        for (i, r) in self.records.iter().enumerate() {
            let p = format!("records[{i}]");
            if r.name.trim().is_empty() {
                return Err(invalid(format!("{p}.name"), "must not be empty"));
            }
            if r.configuration.trim().is_empty() {
                return Err(invalid(format!("{p}.configuration"), "must not be empty"));
            }
            if self.records[..i].iter().any(|o| o.name == r.name) {
                return Err(invalid(format!("{p}.name"), format!("'{}' is used by an earlier record", r.name)));
            }
            r.bar.beam_model().map_err(|e| ReconcileError::Beam { record: r.name.clone(), source: e })?;
            let tip = r.bar.tip_z_m();
            for (f, v) in [("sensor_from_tip_m", r.sensor_from_tip_m), ("impact_from_tip_m", r.impact_from_tip_m)] {
                if !(v.is_finite() && (0.0..=tip).contains(&v)) {
                    return Err(invalid(format!("{p}.{f}"), format!("{v} m is not on the bar (0 … {tip} m)")));
                }
            }
            if let RecordSource::Derived(modes) = &r.source {
                if modes.is_empty() {
                    return Err(invalid(format!("{p}.measured.modes"), "give at least one mode"));
                }
                for (k, m) in modes.iter().enumerate() {
                    let q = format!("{p}.measured.modes[{k}]");
                    finite_positive(&format!("{q}.frequency_hz"), m.frequency_hz)?;
                    finite_positive(&format!("{q}.frequency_std_hz"), m.frequency_std_hz)?;
                    if k > 0 && m.frequency_hz <= modes[k - 1].frequency_hz {
                        return Err(invalid(
                            format!("{q}.frequency_hz"),
                            "modes must be listed in ascending frequency",
                        ));
                    }
                    if let Some((z, s)) = m.damping {
                        if !(z.is_finite() && z > 0.0 && z < 1.0) {
                            return Err(invalid(format!("{q}.damping_ratio"), format!("must be in (0, 1), got {z}")));
                        }
                        finite_positive(&format!("{q}.damping_std"), s)?;
                    }
                }
            }
        }
        if let DampingModel::PerConfiguration { min, max } = self.damping
            && !(min.is_finite() && max.is_finite() && min > 0.0 && min < max && max < 1.0)
        {
            return Err(invalid("uncertain.modal_damping", format!("need 0 < min < max < 1, got [{min}, {max}]")));
        }
        let tied = self.uncertain.iter().any(|u| matches!(u.parameter, BaselineParameter::ModalDamping { .. }));
        if tied && self.damping != DampingModel::Tied {
            return Err(invalid(
                "uncertain",
                "modal_damping parameters are fitted only when damping is tied across configurations",
            ));
        }
        for (i, u) in self.uncertain.iter().enumerate() {
            let p = format!("uncertain[{i}]");
            if !(u.min.is_finite() && u.max.is_finite() && u.min < u.max) {
                return Err(invalid(format!("{p}.max"), format!("need finite min < max, got [{}, {}]", u.min, u.max)));
            }
            if u.scale == Scale::Log && u.min <= 0.0 {
                return Err(invalid(format!("{p}.min"), format!("a log scale needs min > 0, got {}", u.min)));
            }
            if u.min < 0.0 {
                return Err(invalid(format!("{p}.min"), format!("physical parameters are >= 0, got {}", u.min)));
            }
            if self.uncertain[..i].iter().any(|o| o.parameter == u.parameter) {
                return Err(invalid(format!("{p}.parameter"), format!("{} is listed twice", u.parameter.name())));
            }
            match u.parameter {
                BaselineParameter::ClampWinklerModulus => {
                    if let Some(r) = self.records.iter().find(|r| matches!(r.bar.clamp, ClampSpec::Rigid)) {
                        return Err(invalid(
                            format!("{p}.parameter"),
                            format!("record '{}' has a rigid clamp: it has no Winkler modulus", r.name),
                        ));
                    }
                }
                BaselineParameter::ModalDamping { mode } if mode >= 10 => {
                    return Err(invalid(format!("{p}.parameter"), format!("mode index {mode} must be < 10")));
                }
                BaselineParameter::ModalDamping { .. } if u.max >= 1.0 => {
                    return Err(invalid(format!("{p}.max"), format!("a damping ratio stays < 1, got {}", u.max)));
                }
                _ => {}
            }
            if let Some(v) = u.parameter.belief(&self.records[0].bar, b)
                && !(u.min..=u.max).contains(&v)
            {
                return Err(invalid(
                    format!("{p}.min"),
                    format!("the baseline value {v} {} lies outside [{}, {}]", u.parameter.unit(), u.min, u.max),
                ));
            }
        }
        if let Validation::Holdout(names) = &self.validation {
            if names.is_empty() {
                return Err(invalid("validation.holdout", "name at least one record"));
            }
            for (i, n) in names.iter().enumerate() {
                if !self.records.iter().any(|r| &r.name == n) {
                    return Err(invalid(format!("validation.holdout[{i}]"), format!("no record named '{n}'")));
                }
            }
            if names.len() >= self.records.len() {
                return Err(invalid("validation.holdout", "at least one record must stay in the fit"));
            }
        }
        if self.validation == Validation::LeaveOneRecordOut && self.records.len() < 3 {
            return Err(invalid(
                "validation",
                format!("leave-one-record-out needs >= 3 records, got {}", self.records.len()),
            ));
        }
        for (i, c) in self.candidates.iter().enumerate() {
            if self.candidates[..i].contains(c) {
                return Err(invalid(format!("candidates[{i}]"), format!("'{}' is listed twice", c.name())));
            }
        }
        let o = &self.options;
        for (f, v) in [
            ("options.frequency_floor_rel", o.frequency_floor_rel),
            ("options.damping_floor_rel", o.damping_floor_rel),
            ("options.amplitude_floor_rel", o.amplitude_floor_rel),
            ("options.sensor_resonance_damping", o.sensor_resonance_damping),
            ("options.cavity.start_from_tip_m", o.cavity.start_from_tip_m),
            ("options.cavity.length_m", o.cavity.length_m),
            ("options.cavity.ball_pitch_m", o.cavity.ball_pitch_m),
            ("options.acceptance.min_heldout_gain", o.acceptance.min_heldout_gain),
            ("options.acceptance.noise_sigmas", o.acceptance.noise_sigmas),
            ("options.acceptance.max_chi2_per_feature", o.acceptance.max_chi2_per_feature),
        ] {
            finite_positive(f, v)?;
        }
        if !o.acceptance.min_delta_bic.is_finite() || o.acceptance.min_delta_bic < 0.0 {
            return Err(invalid("options.acceptance.min_delta_bic", "must be finite and >= 0"));
        }
        if o.sensor_resonance_damping >= 1.0 {
            return Err(invalid("options.sensor_resonance_damping", "must be < 1"));
        }
        if let Some(n) = o.anti_alias_order.filter(|n| !(1..=8).contains(n)) {
            return Err(invalid("options.anti_alias_order", format!("must be 1…8, got {n}")));
        }
        if !(1..=8).contains(&o.pair_pool) {
            return Err(invalid("options.pair_pool", format!("must be 1…8, got {}", o.pair_pool)));
        }
        if !(5..=500).contains(&o.max_lm_patience) {
            return Err(invalid("options.max_lm_patience", format!("must be 5…500, got {}", o.max_lm_patience)));
        }
        Ok(())
    }
}
