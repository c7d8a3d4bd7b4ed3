//! The `cutting` job document (regenerative boring simulated in time) and its result.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::DtoError;
use super::bar::{BarDoc, ClampDoc, ModelDoc};
use super::forced::{DamperDoc, ExcitationDoc};
use super::stability::{DamperSweepDoc, InsertDoc, ModesDoc, Source, ToolModeDoc, modes_doc};
use crate::jobs::cutting::{CutSpec, CuttingJob, CuttingOutput, DamperModel};
use crate::jobs::cutting_scan::{CuttingScanJob, CuttingScanOutput, MAX_AXIS_VALUES, ScanCell};
use crate::physics::cutting::{DEFAULT_STEPS_PER_MODE_PERIOD as DEFAULT_STEPS, Verdict, VerdictBasis};
use crate::physics::stability::{Mode, rpm_from_cutting_speed};

/// Buckets of the whole run's min/max envelope.
pub const ENVELOPE_BUCKETS: usize = 1000;
/// Samples of the detail at the end of the run (16 per period of the fastest mode).
pub const DETAIL_SAMPLES: usize = 2048;

/// The cut: K_f, depth, feed, and the speed (directly or from the cutting speed and the bore).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CutDoc {
    /// K_f [N/m²]: resultant force per unit chip area.
    pub specific_cutting_force_n_m2: f64,
    /// a_p [m], the chip width of the force law.
    pub depth_of_cut_m: f64,
    /// f [m/rev], the nominal chip thickness.
    pub feed_m_per_rev: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spindle_speed_rpm: Option<f64>,
    /// v_c [m/min]; with `bore_diameter_m` instead of `spindle_speed_rpm` (n = v_c/(πD)).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cutting_speed_m_min: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bore_diameter_m: Option<f64>,
}

/// Settings of the time integration.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct CuttingSimulationDoc {
    /// Simulated time [s]; default 40 decay times 1/(ζω) of the least-damped mode, at least 20 revolutions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    /// Steps per period of the fastest mode (16…4096); default 64.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps_per_mode_period: Option<u32>,
    /// Shop-floor criterion [m/s²]: RMS acceleration over the settled window above which the cut is called chatter
    /// by that criterion; default 100 (the thesis's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rms_acceleration_limit_m_s2: Option<f64>,
    /// With a `damper`: `balls` (default) simulates the balls in the bar — the impact solver's contact, friction
    /// and gravity, the bar at its own `modal_damping`, the balls starting from the damper sweep's seeded member 0;
    /// `zeta_eq` gives mode 1 the damper's ζ_eq instead (as the linear route does). Without a damper: ignored.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damper_model: Option<DamperModelDoc>,
    /// Relative tolerance of the error-controlled integrator with balls; default 1e-7 (as the forced-response
    /// jobs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relative_tolerance: Option<f64>,
}

/// How an impact damper enters a simulated cut.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum DamperModelDoc {
    Balls,
    ZetaEq,
}

impl CuttingSimulationDoc {
    /// The cut's settings with these simulation settings.
    pub(super) fn cut_spec(
        &self,
        specific_cutting_force_n_m2: f64,
        depth_of_cut_m: f64,
        feed_m_per_rev: f64,
        spindle_speed_rpm: f64,
    ) -> CutSpec {
        CutSpec {
            specific_cutting_force_n_m2,
            depth_of_cut_m,
            feed_m_per_rev,
            spindle_speed_rpm,
            duration_s: self.duration_s,
            steps_per_mode_period: self.steps_per_mode_period.unwrap_or(DEFAULT_STEPS),
            rms_acceleration_limit_m_s2: self.rms_acceleration_limit_m_s2.unwrap_or(100.0),
            damper_model: match self.damper_model {
                Some(DamperModelDoc::ZetaEq) => DamperModel::ZetaEq,
                Some(DamperModelDoc::Balls) | None => DamperModel::Balls,
            },
            relative_tolerance: self.relative_tolerance.unwrap_or(DEFAULT_RELATIVE_TOLERANCE),
        }
    }
}

/// The integrator's default tolerance with balls (the forced-response jobs').
const DEFAULT_RELATIVE_TOLERANCE: f64 = 1e-7;

/// `{"kind": "cutting", ...}`: one boring cut simulated in time, with the regenerative chip and the tool leaving
/// the cut; verdict, growth rate, chatter frequency, RMS acceleration, and the linear route's answer beside them.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"modes": [{"natural_frequency_hz": 725.0, "stiffness_n_m": 1.2e6, "damping_ratio": 0.02}],
    "cutting": {"specific_cutting_force_n_m2": 2.0e9, "depth_of_cut_m": 2.8e-5, "feed_m_per_rev": 1.4e-4,
    "spindle_speed_rpm": 12000}}))]
pub struct CuttingJobDoc {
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
    /// Impact damper: simulated as balls in the bar (`simulation.damper_model`, default `balls`); the linear route
    /// beside it gives mode 1 the ζ_eq of its FRF sweep.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damper: Option<DamperDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub excitation: Option<ExcitationDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damper_sweep: Option<DamperSweepDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub insert: Option<InsertDoc>,
    /// β, the cutting force's angle from the chip-thickness normal [deg]; default 0.
    #[serde(default)]
    pub force_angle_deg: f64,
    pub cutting: CutDoc,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub simulation: Option<CuttingSimulationDoc>,
}

impl CuttingJobDoc {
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

    /// The spindle speed: given, or from the cutting speed and the bore diameter (exactly one of the two ways).
    fn spindle_speed_rpm(&self) -> Result<f64, DtoError> {
        let c = &self.cutting;
        match (c.spindle_speed_rpm, c.cutting_speed_m_min, c.bore_diameter_m) {
            (Some(n), None, None) => Ok(n),
            (None, Some(v), Some(d)) => rpm_from_cutting_speed(v, d)
                .map_err(|e| DtoError::new(format!("/cutting/{}", e_field(&e)), e.to_string())),
            (Some(_), _, _) => Err(DtoError::new(
                "/cutting/spindle_speed_rpm",
                "give spindle_speed_rpm or cutting_speed_m_min with bore_diameter_m, not both".into(),
            )),
            (None, None, _) => Err(DtoError::new(
                "/cutting/spindle_speed_rpm",
                "required (or cutting_speed_m_min with bore_diameter_m)".into(),
            )),
            (None, Some(_), None) => {
                Err(DtoError::new("/cutting/bore_diameter_m", "required with cutting_speed_m_min".into()))
            }
        }
    }
}

/// The field a `rpm_from_cutting_speed` error names (its own field, not its message).
fn e_field(e: &crate::physics::stability::StabilityError) -> &str {
    use crate::physics::stability::StabilityError as E;
    match e {
        E::NotPositive { field, .. } | E::NotFinite { field, .. } => field,
        _ => "cutting_speed_m_min",
    }
}

impl TryFrom<&CuttingJobDoc> for CuttingJob {
    type Error = DtoError;
    fn try_from(d: &CuttingJobDoc) -> Result<Self, DtoError> {
        let sim = d.simulation.clone().unwrap_or_default();
        let cut = sim.cut_spec(
            d.cutting.specific_cutting_force_n_m2,
            d.cutting.depth_of_cut_m,
            d.cutting.feed_m_per_rev,
            d.spindle_speed_rpm()?,
        );
        CuttingJob::new(d.source().mode_source(None)?, d.force_angle_deg, cut).map_err(DtoError::from_job)
    }
}

/// The fitted growth of the regenerative mode.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct GrowthDoc {
    /// Slope of ln RMS(y − y_eq) [1/s]: > 0 grows (chatter), < 0 decays.
    pub rate_per_s: f64,
    pub std_error_per_s: f64,
    /// Fit window [s].
    pub from_s: f64,
    pub to_s: f64,
    pub windows: usize,
}

/// The linear route's answer for the same cut.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct LinearPredictionDoc {
    /// Stability limit at this speed (lobe envelope) [m].
    pub limit_depth_m: f64,
    pub chatter_frequency_hz: f64,
    pub lobe_index: u32,
    /// depth_of_cut / limit: > 1 chatters by the linear route.
    pub depth_ratio: f64,
    /// Re s of the characteristic root followed from the limit to this depth [1/s].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub root_growth_rate_per_s: Option<f64>,
    /// Im s / 2π [Hz].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub root_frequency_hz: Option<f64>,
}

/// The whole run as a min/max envelope per time bucket (growth or decay at a glance).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct CuttingEnvelopeDoc {
    /// Bucket centres [s].
    pub time_s: Vec<f64>,
    pub normal_displacement_min_m: Vec<f64>,
    pub normal_displacement_max_m: Vec<f64>,
    pub normal_acceleration_min_m_s2: Vec<f64>,
    pub normal_acceleration_max_m_s2: Vec<f64>,
}

/// The end of the run at full stored resolution: sample i at from_s + i · sample_interval_s.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct CuttingSeriesDoc {
    pub from_s: f64,
    pub sample_interval_s: f64,
    /// Tool displacement along the chip-thickness normal n, out of the cut [m].
    pub normal_displacement_m: Vec<f64>,
    /// Along the in-plane tangent [m].
    pub tangent_displacement_m: Vec<f64>,
    /// Along n [m/s²].
    pub normal_acceleration_m_s2: Vec<f64>,
    /// Negative while the tool is out of the cut [m].
    pub chip_thickness_m: Vec<f64>,
}

/// Result of a `cutting` job.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct CuttingResultDoc {
    /// `stable` or `chatter`, by the regenerative criterion (`verdict_basis` says which test decided).
    pub verdict: String,
    /// `growth_rate` (sign of the fitted growth, tool in the cut; with balls: growth beyond two standard errors),
    /// `left_the_cut` (the tool still left the cut in the settled window), `no_growth_fit` (too short a run to fit;
    /// called stable); with balls `decayed` (stable: the vibration over the run's last tenth is below 1 % of the
    /// steady deflection) or `limit_cycle` (chatter: the balls hold the vibration at an amplitude).
    pub verdict_basis: String,
    /// `none` (no damper), `balls` (the balls simulated in the cut) or `zeta_eq` (mode 1 at the damper's ζ_eq).
    pub damper_model: String,
    /// With `balls`: what the balls and the integrator did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub balls: Option<BallCutStatsDoc>,
    /// The shop-floor criterion: RMS acceleration over the settled window above `rms_acceleration_limit_m_s2`.
    pub shop_floor_chatter: bool,
    pub rms_acceleration_m_s2: f64,
    pub rms_acceleration_limit_m_s2: f64,
    /// RMS of the vibration about the steady deflection over the settled window [m].
    pub rms_vibration_m: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chatter_frequency_hz: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub growth: Option<GrowthDoc>,
    /// Share of the settled window spent out of the cut.
    pub out_of_cut_fraction: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_exit_s: Option<f64>,
    /// The steady cut's deflection along n [m].
    pub steady_deflection_m: f64,
    pub settled_from_s: f64,
    pub duration_s: f64,
    pub step_s: f64,
    pub steps_per_revolution: usize,
    pub spindle_speed_rpm: f64,
    pub depth_of_cut_m: f64,
    pub feed_m_per_rev: f64,
    pub specific_cutting_force_n_m2: f64,
    pub force_angle_deg: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub linear: Option<LinearPredictionDoc>,
    pub modes: Vec<ToolModeDoc>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zeta_eq: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zeta_eq_basis: Option<String>,
    pub envelope: CuttingEnvelopeDoc,
    /// The last samples of the run.
    pub detail: CuttingSeriesDoc,
}

/// The balls in a simulated cut.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct BallCutStatsDoc {
    /// Contacts opened over the run and in the settled window (the run's second half).
    pub impacts: u64,
    pub impacts_settled: u64,
    /// Mean over balls of the share of the settled window spent touching the wall.
    pub contact_fraction_settled: f64,
    pub steps: u64,
    pub rejected_steps: u64,
    pub min_step_s: f64,
}

/// Min and max of `x` per bucket of `size` samples.
fn min_max(x: &[f64], size: usize) -> (Vec<f64>, Vec<f64>) {
    x.chunks(size)
        .map(|c| c.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(*v), hi.max(*v))))
        .unzip()
}

fn envelope(o: &CuttingOutput) -> CuttingEnvelopeDoc {
    let r = &o.run;
    let size = r.normal_displacement_m.len().div_ceil(ENVELOPE_BUCKETS).max(1);
    let (y_lo, y_hi) = min_max(&r.normal_displacement_m, size);
    let (a_lo, a_hi) = min_max(&r.normal_acceleration_m_s2, size);
    let n = y_lo.len();
    let len = r.normal_displacement_m.len();
    CuttingEnvelopeDoc {
        time_s: (0..n)
            .map(|b| {
                let first = b * size;
                let last = ((b + 1) * size).min(len) - 1;
                0.5 * (first + last) as f64 * r.sample_interval_s
            })
            .collect(),
        normal_displacement_min_m: y_lo,
        normal_displacement_max_m: y_hi,
        normal_acceleration_min_m_s2: a_lo,
        normal_acceleration_max_m_s2: a_hi,
    }
}

fn detail(o: &CuttingOutput) -> CuttingSeriesDoc {
    let r = &o.run;
    let from = r.normal_displacement_m.len().saturating_sub(DETAIL_SAMPLES);
    CuttingSeriesDoc {
        from_s: from as f64 * r.sample_interval_s,
        sample_interval_s: r.sample_interval_s,
        normal_displacement_m: r.normal_displacement_m[from..].to_vec(),
        tangent_displacement_m: r.tangent_displacement_m[from..].to_vec(),
        normal_acceleration_m_s2: r.normal_acceleration_m_s2[from..].to_vec(),
        chip_thickness_m: r.chip_thickness_m[from..].to_vec(),
    }
}

impl From<&CuttingOutput> for CuttingResultDoc {
    fn from(o: &CuttingOutput) -> Self {
        let r = &o.run;
        CuttingResultDoc {
            verdict: verdict_str(r.verdict).into(),
            verdict_basis: basis_str(r.verdict_basis).into(),
            damper_model: match (&o.balls, o.zeta_eq) {
                (Some(_), _) => "balls",
                (None, Some(_)) => "zeta_eq",
                (None, None) => "none",
            }
            .into(),
            balls: o.balls.map(|b| BallCutStatsDoc {
                impacts: b.impacts,
                impacts_settled: b.impacts_settled,
                contact_fraction_settled: b.contact_fraction_settled,
                steps: b.steps,
                rejected_steps: b.rejected_steps,
                min_step_s: b.min_step_s,
            }),
            shop_floor_chatter: r.shop_floor_chatter,
            rms_acceleration_m_s2: r.rms_acceleration_m_s2,
            rms_acceleration_limit_m_s2: r.rms_acceleration_limit_m_s2,
            rms_vibration_m: r.rms_vibration_m,
            chatter_frequency_hz: r.chatter_frequency_hz,
            growth: r.growth.map(|g| GrowthDoc {
                rate_per_s: g.rate_per_s,
                std_error_per_s: g.std_error_per_s,
                from_s: g.from_s,
                to_s: g.to_s,
                windows: g.windows,
            }),
            out_of_cut_fraction: r.out_of_cut_fraction,
            first_exit_s: r.first_exit_s,
            steady_deflection_m: r.steady_deflection_m,
            settled_from_s: r.settled_from_s,
            duration_s: o.duration_s,
            step_s: r.step_s,
            steps_per_revolution: r.steps_per_revolution,
            spindle_speed_rpm: o.cut.spindle_speed_rpm,
            depth_of_cut_m: o.cut.depth_of_cut_m,
            feed_m_per_rev: o.cut.feed_m_per_rev,
            specific_cutting_force_n_m2: o.cut.specific_cutting_force_n_m2,
            force_angle_deg: o.force_angle_deg,
            linear: o.linear.map(|l| LinearPredictionDoc {
                limit_depth_m: l.limit.depth_m,
                chatter_frequency_hz: l.limit.chatter_frequency_hz,
                lobe_index: l.limit.lobe_index,
                depth_ratio: o.cut.depth_of_cut_m / l.limit.depth_m,
                root_growth_rate_per_s: l.root.map(|s| s.re),
                root_frequency_hz: l.root.map(|s| s.im / (2.0 * std::f64::consts::PI)),
            }),
            modes: modes_doc(&o.modes),
            zeta_eq: o.zeta_eq.map(|z| z.value),
            zeta_eq_basis: o.zeta_eq.map(|z| z.basis.as_str().to_string()),
            envelope: envelope(o),
            detail: detail(o),
        }
    }
}

// ------------------------------------------------------------------------------------------------------ the scan

/// Values of one scan axis: explicit `values`, or `count` values from `from` to `to` (evenly, or geometrically with
/// `geometric`).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ScanAxisDoc {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub values: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub to: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub count: Option<usize>,
    #[serde(default)]
    pub geometric: bool,
}

impl ScanAxisDoc {
    pub(super) fn values(&self, pointer: &str) -> Result<Vec<f64>, DtoError> {
        match (&self.values, self.from, self.to, self.count) {
            (Some(v), None, None, None) => Ok(v.clone()),
            (None, Some(from), Some(to), Some(count)) => {
                if !(1..=MAX_AXIS_VALUES).contains(&count) {
                    return Err(DtoError::new(
                        format!("{pointer}/count"),
                        format!("must be 1…{MAX_AXIS_VALUES}, got {count}"),
                    ));
                }
                if !(from.is_finite() && from > 0.0) {
                    return Err(DtoError::new(
                        format!("{pointer}/from"),
                        format!("must be a finite number > 0, got {from}"),
                    ));
                }
                if !(to.is_finite() && (to > from || (count == 1 && to == from))) {
                    return Err(DtoError::new(format!("{pointer}/to"), format!("must exceed from ({from}), got {to}")));
                }
                Ok((0..count)
                    .map(|i| {
                        let x = if count == 1 { 0.0 } else { i as f64 / (count - 1) as f64 };
                        if self.geometric { from * (to / from).powf(x) } else { from + (to - from) * x }
                    })
                    .collect())
            }
            _ => Err(DtoError::new(pointer, "give `values`, or `from`, `to` and `count`".into())),
        }
    }
}

/// The scan's cut: K_f and feed (the depth and speed are the axes).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ScanCutDoc {
    pub specific_cutting_force_n_m2: f64,
    pub feed_m_per_rev: f64,
}

/// `{"kind": "cutting_scan", ...}`: simulated stability over depth × spindle speed; every cell is a `cutting`
/// simulation (and a part of the job), the simulated boundary is drawn over the linear lobes.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CuttingScanJobDoc {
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
    pub insert: Option<InsertDoc>,
    #[serde(default)]
    pub force_angle_deg: f64,
    pub cutting: ScanCutDoc,
    pub spindle_speed_rpm: ScanAxisDoc,
    pub depth_of_cut_m: ScanAxisDoc,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub simulation: Option<CuttingSimulationDoc>,
}

impl TryFrom<&CuttingScanJobDoc> for CuttingScanJob {
    type Error = DtoError;
    fn try_from(d: &CuttingScanJobDoc) -> Result<Self, DtoError> {
        let source = Source {
            modes: &d.modes,
            bar: d.bar.as_ref(),
            clamp: d.clamp.as_ref(),
            model: d.model.as_ref(),
            modal_damping: d.modal_damping.as_ref(),
            damper: None,
            excitation: None,
            damper_sweep: None,
            insert: d.insert.as_ref(),
        };
        let sim = d.simulation.clone().unwrap_or_default();
        let speeds = d.spindle_speed_rpm.values("/spindle_speed_rpm")?;
        let depths = d.depth_of_cut_m.values("/depth_of_cut_m")?;
        let cut = sim.cut_spec(
            d.cutting.specific_cutting_force_n_m2,
            depths.first().copied().unwrap_or(0.0),
            d.cutting.feed_m_per_rev,
            speeds.first().copied().unwrap_or(0.0),
        );
        CuttingScanJob::new(source.mode_source(None)?, d.force_angle_deg, cut, speeds, depths)
            .map_err(DtoError::from_job)
    }
}

pub(super) fn verdict_str(v: Verdict) -> &'static str {
    match v {
        Verdict::Stable => "stable",
        Verdict::Chatter => "chatter",
    }
}

pub(super) fn basis_str(b: VerdictBasis) -> &'static str {
    match b {
        VerdictBasis::GrowthRate => "growth_rate",
        VerdictBasis::LeftTheCut => "left_the_cut",
        VerdictBasis::NoGrowthFit => "no_growth_fit",
        VerdictBasis::LimitCycle => "limit_cycle",
        VerdictBasis::Decayed => "decayed",
    }
}

/// One simulated cell of a scan (also the persisted part).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct ScanCellDoc {
    pub index: usize,
    pub spindle_speed_rpm: f64,
    pub depth_of_cut_m: f64,
    /// `stable` or `chatter`.
    pub verdict: String,
    pub verdict_basis: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub growth_rate_per_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chatter_frequency_hz: Option<f64>,
    pub rms_acceleration_m_s2: f64,
    pub shop_floor_chatter: bool,
    pub out_of_cut_fraction: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub linear_limit_m: Option<f64>,
    pub modes: Vec<ToolModeDoc>,
}

impl From<&ScanCell> for ScanCellDoc {
    fn from(c: &ScanCell) -> Self {
        ScanCellDoc {
            index: c.index,
            spindle_speed_rpm: c.spindle_speed_rpm,
            depth_of_cut_m: c.depth_of_cut_m,
            verdict: verdict_str(c.verdict).into(),
            verdict_basis: basis_str(c.verdict_basis).into(),
            growth_rate_per_s: c.growth_rate_per_s,
            chatter_frequency_hz: c.chatter_frequency_hz,
            rms_acceleration_m_s2: c.rms_acceleration_m_s2,
            shop_floor_chatter: c.shop_floor_chatter,
            out_of_cut_fraction: c.out_of_cut_fraction,
            linear_limit_m: c.linear_limit_m,
            modes: modes_doc(&c.modes),
        }
    }
}

impl TryFrom<&ScanCellDoc> for ScanCell {
    type Error = DtoError;
    fn try_from(c: &ScanCellDoc) -> Result<Self, DtoError> {
        let verdict = match c.verdict.as_str() {
            "stable" => Verdict::Stable,
            "chatter" => Verdict::Chatter,
            other => return Err(DtoError::new("/verdict", format!("unknown verdict {other:?}"))),
        };
        let verdict_basis = match c.verdict_basis.as_str() {
            "growth_rate" => VerdictBasis::GrowthRate,
            "left_the_cut" => VerdictBasis::LeftTheCut,
            "no_growth_fit" => VerdictBasis::NoGrowthFit,
            "limit_cycle" => VerdictBasis::LimitCycle,
            "decayed" => VerdictBasis::Decayed,
            other => return Err(DtoError::new("/verdict_basis", format!("unknown basis {other:?}"))),
        };
        Ok(ScanCell {
            index: c.index,
            spindle_speed_rpm: c.spindle_speed_rpm,
            depth_of_cut_m: c.depth_of_cut_m,
            verdict,
            verdict_basis,
            growth_rate_per_s: c.growth_rate_per_s,
            chatter_frequency_hz: c.chatter_frequency_hz,
            rms_acceleration_m_s2: c.rms_acceleration_m_s2,
            shop_floor_chatter: c.shop_floor_chatter,
            out_of_cut_fraction: c.out_of_cut_fraction,
            linear_limit_m: c.linear_limit_m,
            modes: c
                .modes
                .iter()
                .map(|m| Mode {
                    natural_frequency_hz: m.natural_frequency_hz,
                    stiffness_n_m: m.stiffness_n_m,
                    damping_ratio: m.damping_ratio,
                    direction_deg: m.direction_deg,
                })
                .collect(),
        })
    }
}

/// The simulated limit at one scanned speed.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct ScanBoundaryDoc {
    pub spindle_speed_rpm: f64,
    /// Deepest stable depth below the shallowest chattering one [m] (absent when the shallowest depth chatters).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stable_depth_m: Option<f64>,
    /// Shallowest chattering depth [m] (absent when every depth is stable).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chatter_depth_m: Option<f64>,
    /// Geometric mean of the two [m].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub depth_m: Option<f64>,
    /// The linear (lobe) limit at this speed [m].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub linear_limit_m: Option<f64>,
}

/// Result of a `cutting_scan` job.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct CuttingScanResultDoc {
    pub spindle_speed_rpm: Vec<f64>,
    pub depth_of_cut_m: Vec<f64>,
    /// Speed-major: cell i is speed i / depths, depth i % depths.
    pub cells: Vec<ScanCellDoc>,
    pub boundary: Vec<ScanBoundaryDoc>,
    /// The linear lobes' envelope over the scanned speeds.
    pub linear_envelope: Vec<super::stability::EnvelopePointDoc>,
    pub modes: Vec<ToolModeDoc>,
    pub feed_m_per_rev: f64,
    pub specific_cutting_force_n_m2: f64,
}

impl From<&CuttingScanOutput> for CuttingScanResultDoc {
    fn from(o: &CuttingScanOutput) -> Self {
        CuttingScanResultDoc {
            spindle_speed_rpm: o.speeds_rpm.clone(),
            depth_of_cut_m: o.depths_m.clone(),
            cells: o.cells.iter().map(ScanCellDoc::from).collect(),
            boundary: o
                .boundary
                .iter()
                .map(|b| ScanBoundaryDoc {
                    spindle_speed_rpm: b.spindle_speed_rpm,
                    stable_depth_m: b.stable_depth_m,
                    chatter_depth_m: b.chatter_depth_m,
                    depth_m: b.depth_m,
                    linear_limit_m: b.linear_limit_m,
                })
                .collect(),
            linear_envelope: o.linear_envelope.iter().map(super::stability::EnvelopePointDoc::from).collect(),
            modes: modes_doc(&o.modes),
            feed_m_per_rev: o.feed_m_per_rev,
            specific_cutting_force_n_m2: o.specific_cutting_force_n_m2,
        }
    }
}
