//! The `overhang_limit` job document (also the body of `POST /v1/overhang-limit`) and its result.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::DtoError;
use super::bar::{BarDoc, ClampDoc, ModelDoc};
use super::cutting::{CutDoc, CuttingJobDoc, CuttingSimulationDoc, ScanAxisDoc, basis_str, verdict_str};
use super::forced::{DamperDoc, ExcitationDoc};
use super::stability::{DamperSweepDoc, InsertDoc, ModesDoc, ToolModeDoc, modes_doc};
use crate::jobs::cutting::CuttingJob;
use crate::jobs::overhang::{Limiting, OverhangCase, OverhangLimitJob, OverhangLimitOutput, linear_stable};

/// The impact-damper family's ball count per overhang: round(per_length_to_diameter · L/D + offset), at least 1.
/// Default the thesis's 2·L/D − 3.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BallRuleDoc {
    pub per_length_to_diameter: f64,
    pub offset: f64,
}

impl Default for BallRuleDoc {
    fn default() -> Self {
        BallRuleDoc { per_length_to_diameter: 2.0, offset: -3.0 }
    }
}

/// `{"kind": "overhang_limit", ...}`: the longest stable overhang of a bar family for one cut, by the linear route
/// (lobes, with the damper's ζ_eq) and by simulating the cut at every listed L/D; the margin at each, and which
/// limits. Without `damper` the standard bar; with it the impact-damper bar, its ball count from `ball_rule`.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"bar": {"overhang_m": 0.112, "diameter_m": 0.016, "area_m2": 1.64e-4,
    "second_moment_m4": 2.84e-9, "density_kg_m3": 7860, "youngs_modulus_pa": 2.0e11, "poisson_ratio": 0.33},
    "clamp": {"length_m": 0.105, "winkler_modulus_n_m2": 4.25e10},
    "cutting": {"specific_cutting_force_n_m2": 2.4e8, "depth_of_cut_m": 1e-4, "feed_m_per_rev": 1.4e-4,
    "cutting_speed_m_min": 360, "bore_diameter_m": 0.04},
    "length_to_diameter": {"from": 3, "to": 6, "count": 7}}))]
pub struct OverhangLimitJobDoc {
    /// The bar; its `overhang_m` is replaced by L/D × `diameter_m` for each listed L/D.
    pub bar: BarDoc,
    pub clamp: ClampDoc,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelDoc>,
    /// Bar modes per overhang (default 2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub modes: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub modal_damping: Option<Vec<f64>>,
    /// The impact-damper family (balls per overhang from `ball_rule`; its `balls` is replaced).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damper: Option<DamperDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ball_rule: Option<BallRuleDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub excitation: Option<ExcitationDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damper_sweep: Option<DamperSweepDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub insert: Option<InsertDoc>,
    #[serde(default)]
    pub force_angle_deg: f64,
    pub cutting: CutDoc,
    /// The overhangs, as L/D.
    pub length_to_diameter: ScanAxisDoc,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub simulation: Option<CuttingSimulationDoc>,
}

impl TryFrom<&OverhangLimitJobDoc> for OverhangLimitJob {
    type Error = DtoError;
    fn try_from(d: &OverhangLimitJobDoc) -> Result<Self, DtoError> {
        if d.ball_rule.is_some() && d.damper.is_none() {
            return Err(DtoError::new("/ball_rule", "a ball rule needs a `damper` (the impact-damper family)".into()));
        }
        let rule = d.ball_rule.unwrap_or_default();
        if !(rule.per_length_to_diameter.is_finite() && rule.offset.is_finite()) {
            return Err(DtoError::new("/ball_rule", "both numbers must be finite".into()));
        }
        let ratios = d.length_to_diameter.values("/length_to_diameter")?;
        let mut cases = Vec::with_capacity(ratios.len());
        for (i, &ld) in ratios.iter().enumerate() {
            let mut bar = d.bar.clone();
            bar.overhang_m = ld * d.bar.diameter_m;
            let (damper, balls) = match &d.damper {
                Some(dm) => {
                    let n = (rule.per_length_to_diameter * ld + rule.offset).round();
                    if !(1.0..=1000.0).contains(&n) {
                        return Err(DtoError::new(
                            "/ball_rule",
                            format!("gives {n} balls at L/D {ld} (length_to_diameter value {i}); at least 1 is needed"),
                        ));
                    }
                    (Some(DamperDoc { balls: n as usize, ..dm.clone() }), Some(n as usize))
                }
                None => (None, None),
            };
            let cut_doc = CuttingJobDoc {
                modes: ModesDoc::Count(d.modes.unwrap_or(2)),
                bar: Some(bar),
                clamp: Some(d.clamp.clone()),
                model: d.model.clone(),
                modal_damping: d.modal_damping.clone(),
                damper,
                excitation: d.excitation.clone(),
                damper_sweep: d.damper_sweep.clone(),
                insert: d.insert.clone(),
                force_angle_deg: d.force_angle_deg,
                cutting: d.cutting.clone(),
                simulation: d.simulation.clone(),
            };
            let job = CuttingJob::try_from(&cut_doc)?;
            cases.push(OverhangCase { overhang_m: ld * d.bar.diameter_m, length_to_diameter: ld, balls, job });
        }
        OverhangLimitJob::new(cases).map_err(DtoError::from_job)
    }
}

/// One overhang's answers.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct OverhangCaseDoc {
    pub overhang_m: f64,
    pub length_to_diameter: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub balls: Option<usize>,
    /// The lobe limit at the cut's speed [m] (absent: no lobe reaches it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub linear_limit_m: Option<f64>,
    /// linear_limit / depth of cut: > 1 stable by the linear route.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub linear_margin: Option<f64>,
    pub linear_stable: bool,
    /// The simulated cut: `stable` or `chatter`, and what decided.
    pub simulated_verdict: String,
    pub simulated_verdict_basis: String,
    /// RMS of the simulated vibration about the steady deflection over the settled window [m].
    pub simulated_rms_vibration_m: f64,
    /// With the balls in the cut: their impacts in the settled window, and the share of it they spent touching.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub simulated_impacts_settled: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub simulated_contact_fraction: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub growth_rate_per_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chatter_frequency_hz: Option<f64>,
    pub rms_acceleration_m_s2: f64,
    pub shop_floor_chatter: bool,
    pub modes: Vec<ToolModeDoc>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zeta_eq: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zeta_eq_basis: Option<String>,
}

/// Result of an `overhang_limit` job.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct OverhangLimitResultDoc {
    /// Longest overhang up to which every listed one is stable, by the linear route [m] (absent: the shortest
    /// chatters).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub longest_stable_linear_m: Option<f64>,
    /// The same by simulation [m].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub longest_stable_simulated_m: Option<f64>,
    /// `linear`, `simulation` or `both`: which answer allows the shorter overhang.
    pub limiting: String,
    /// What the simulation contains (the balls are not in the cut yet).
    pub simulation_note: String,
    pub depth_of_cut_m: f64,
    pub spindle_speed_rpm: f64,
    pub cases: Vec<OverhangCaseDoc>,
}

impl From<&OverhangLimitOutput> for OverhangLimitResultDoc {
    fn from(o: &OverhangLimitOutput) -> Self {
        let first = o.cases.first().map(|(_, out)| out);
        OverhangLimitResultDoc {
            longest_stable_linear_m: o.longest_stable_linear_m,
            longest_stable_simulated_m: o.longest_stable_simulated_m,
            limiting: match o.limiting {
                Limiting::Linear => "linear",
                Limiting::Simulation => "simulation",
                Limiting::Both => "both",
            }
            .into(),
            simulation_note: match first.map(|c| c.balls.is_some()) {
                Some(true) => {
                    "the bar's modes in a time-domain cut (regenerative chip, tool leaving the cut) with the \
                               damper's balls in the bar (contact, friction, gravity; the bar at its own modal \
                               damping)"
                }
                _ if first.is_some_and(|c| c.zeta_eq.is_some()) => {
                    "the bar's modes in a time-domain cut (regenerative chip, tool leaving the cut); the impact \
                     damper enters with mode 1's ζ_eq (damper_model zeta_eq), its balls are not simulated"
                }
                _ => "the bar's modes in a time-domain cut (regenerative chip, tool leaving the cut)",
            }
            .into(),
            depth_of_cut_m: first.map_or(0.0, |c| c.cut.depth_of_cut_m),
            spindle_speed_rpm: first.map_or(0.0, |c| c.cut.spindle_speed_rpm),
            cases: o
                .cases
                .iter()
                .map(|(c, out)| OverhangCaseDoc {
                    overhang_m: c.overhang_m,
                    length_to_diameter: c.length_to_diameter,
                    balls: c.balls,
                    linear_limit_m: out.linear.map(|l| l.limit.depth_m),
                    linear_margin: out.linear.map(|l| l.limit.depth_m / out.cut.depth_of_cut_m),
                    linear_stable: linear_stable(out),
                    simulated_verdict: verdict_str(out.run.verdict).into(),
                    simulated_verdict_basis: basis_str(out.run.verdict_basis).into(),
                    simulated_rms_vibration_m: out.run.rms_vibration_m,
                    simulated_impacts_settled: out.balls.map(|b| b.impacts_settled),
                    simulated_contact_fraction: out.balls.map(|b| b.contact_fraction_settled),
                    growth_rate_per_s: out.run.growth.map(|g| g.rate_per_s),
                    chatter_frequency_hz: out.run.chatter_frequency_hz,
                    rms_acceleration_m_s2: out.run.rms_acceleration_m_s2,
                    shop_floor_chatter: out.run.shop_floor_chatter,
                    modes: modes_doc(&out.modes),
                    zeta_eq: out.zeta_eq.map(|z| z.value),
                    zeta_eq_basis: out.zeta_eq.map(|z| z.basis.as_str().to_string()),
                })
                .collect(),
        }
    }
}
