//! The result documents of the `forced_response` and `frf_sweep` jobs (and the sweep part persisted between
//! workers), with their conversions from the job outputs. Separate from the request documents in
//! [`super::forced`], which the `parametric_map` and `stability` documents share; a result names no request type.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::jobs::forced::{
    ForcedResponseOutput, FrfSweepOutput, ModelFacts, Peak, RunSummary, Stats, SweepPart, find_peak,
};
use crate::physics::impact::SolverStats;

/// Sample statistics over an ensemble.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
pub struct StatsDoc {
    pub mean: f64,
    pub median: f64,
    pub std: f64,
    pub min: f64,
    pub max: f64,
    pub n: usize,
}

impl From<&Stats> for StatsDoc {
    fn from(s: &Stats) -> Self {
        StatsDoc { mean: s.mean, median: s.median, std: s.std, min: s.min, max: s.max, n: s.n }
    }
}

/// Integrator statistics.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
pub struct SolverStatsDoc {
    pub steps: u64,
    pub rejected_steps: u64,
    pub rhs_evaluations: u64,
    pub contacts: u64,
    pub min_step_s: f64,
    pub free_flight_intervals: u64,
    pub events_located: u64,
    pub grazing_unresolved: u64,
}

impl From<&SolverStats> for SolverStatsDoc {
    fn from(s: &SolverStats) -> Self {
        SolverStatsDoc {
            steps: s.steps,
            rejected_steps: s.rejected_steps,
            rhs_evaluations: s.rhs_evaluations,
            contacts: s.contacts,
            min_step_s: s.min_step_s,
            free_flight_intervals: s.free_flight_intervals,
            events_located: s.events_located,
            grazing_unresolved: s.grazing_unresolved,
        }
    }
}

impl From<&SolverStatsDoc> for SolverStats {
    fn from(s: &SolverStatsDoc) -> Self {
        SolverStats {
            steps: s.steps,
            rejected_steps: s.rejected_steps,
            rhs_evaluations: s.rhs_evaluations,
            contacts: s.contacts,
            min_step_s: s.min_step_s,
            free_flight_intervals: s.free_flight_intervals,
            events_located: s.events_located,
            grazing_unresolved: s.grazing_unresolved,
        }
    }
}

/// Model facts reported with impact results.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct ImpactModelDoc {
    pub natural_frequencies_hz: Vec<f64>,
    pub tip_phi: Vec<f64>,
    /// X_st1 = F_x0 Φ1(tip)²/ω1² [m] (the |G| normalisation).
    pub static_mode1_deflection_m: f64,
    /// F_x0 Σ Φ_i(tip)²/ω_i² [m].
    pub static_all_modes_deflection_m: f64,
    pub ball_positions_from_tip_m: Vec<f64>,
    /// Hertz constant of the ball–cavity pair [N/m^1.5].
    pub hertz_constant_n_m1_5: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diametral_clearance_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radial_free_travel_m: Option<f64>,
}

impl From<&ModelFacts> for ImpactModelDoc {
    fn from(f: &ModelFacts) -> Self {
        ImpactModelDoc {
            natural_frequencies_hz: f.frequencies_hz.clone(),
            tip_phi: f.phi_tip.clone(),
            static_mode1_deflection_m: f.static_mode1_m,
            static_all_modes_deflection_m: f.static_all_modes_m,
            ball_positions_from_tip_m: f.ball_positions_from_tip_m.clone(),
            hertz_constant_n_m1_5: f.hertz_constant,
            diametral_clearance_m: f.diametral_clearance_m,
            radial_free_travel_m: f.radial_free_travel_m,
        }
    }
}

/// One run's summary.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
pub struct RunSummaryDoc {
    pub rms_x_m: f64,
    pub rms_y_m: f64,
    /// RMS of X over equal windows of the measured span.
    pub window_rms_x_m: Vec<f64>,
    pub ledger_relative_error: f64,
    pub impacts: u64,
    pub solver: SolverStatsDoc,
    /// X's first harmonic at the forcing frequency: the `[cos, sin]` amplitudes [m] of the least-squares fit
    /// x ≈ c0 + a cos ωt + b sin ωt over the measured window (the force is F_x sin ωt); absent when unresolved.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub first_harmonic_x_m: Option<[f64; 2]>,
}

impl From<&RunSummary> for RunSummaryDoc {
    fn from(r: &RunSummary) -> Self {
        RunSummaryDoc {
            rms_x_m: r.rms_tip_m[0],
            rms_y_m: r.rms_tip_m[1],
            window_rms_x_m: r.window_rms_x_m.clone(),
            ledger_relative_error: r.ledger_relative_error,
            impacts: r.impacts,
            solver: (&r.solver).into(),
            first_harmonic_x_m: r.first_harmonic_x_m,
        }
    }
}

impl From<&RunSummaryDoc> for RunSummary {
    fn from(r: &RunSummaryDoc) -> Self {
        RunSummary {
            rms_tip_m: [r.rms_x_m, r.rms_y_m],
            window_rms_x_m: r.window_rms_x_m.clone(),
            ledger_relative_error: r.ledger_relative_error,
            solver: (&r.solver).into(),
            impacts: r.impacts,
            first_harmonic_x_m: r.first_harmonic_x_m,
        }
    }
}

/// The persisted form of one sweep part.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SweepPartDoc {
    pub point: usize,
    /// Ensemble member; absent for the standard bar.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub member: Option<usize>,
    pub run: RunSummaryDoc,
}

impl From<&SweepPart> for SweepPartDoc {
    fn from(p: &SweepPart) -> Self {
        SweepPartDoc { point: p.point, member: p.member, run: (&p.run).into() }
    }
}

impl From<&SweepPartDoc> for SweepPart {
    fn from(p: &SweepPartDoc) -> Self {
        SweepPart { point: p.point, member: p.member, run: (&p.run).into() }
    }
}

/// Energy ledger [J].
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct EnergyDoc {
    pub external_work_j: f64,
    pub modal_damping_loss_j: f64,
    pub contact_dissipation_j: f64,
    pub friction_loss_j: f64,
    pub delta_bar_energy_j: f64,
    pub delta_ball_energy_j: f64,
    pub delta_contact_elastic_j: f64,
    pub balance_residual_j: f64,
    pub balance_relative_error: f64,
}

/// A ball's statistics and decimated trajectory (relative to the moving cavity centre).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct BallDoc {
    pub position_from_tip_m: f64,
    /// Thesis Table 8 class 1–4 (README: criterion).
    pub trajectory_class: u8,
    pub impacts_measured: u64,
    pub impacts_total: u64,
    pub contact_fraction: f64,
    pub mean_impact_speed_m_s: f64,
    pub max_impact_speed_m_s: f64,
    pub floored_onsets: u64,
    pub impact_axis_concentration: f64,
    pub impact_axis_deg: f64,
    pub trajectory_x_m: Vec<f64>,
    pub trajectory_y_m: Vec<f64>,
}

/// Decimated tip displacement.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct TimeSeriesDoc {
    pub t_s: Vec<f64>,
    pub tip_x_m: Vec<f64>,
    pub tip_y_m: Vec<f64>,
}

/// Result of a `forced_response` job.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct ForcedResponseResultDoc {
    pub model: ImpactModelDoc,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub excitation_frequency_hz: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frequency_ratio: Option<f64>,
    pub rms_x_m: StatsDoc,
    pub rms_y_m: StatsDoc,
    /// √2·mean X_rms / X_st1.
    pub gain: f64,
    pub gain_all_modes: f64,
    pub members: Vec<RunSummaryDoc>,
    /// Member 0.
    pub time_series: TimeSeriesDoc,
    pub balls: Vec<BallDoc>,
    pub energy: EnergyDoc,
    pub solver: SolverStatsDoc,
}

impl From<&ForcedResponseOutput> for ForcedResponseResultDoc {
    fn from(o: &ForcedResponseOutput) -> Self {
        let f = &o.first;
        let l = &f.ledger;
        ForcedResponseResultDoc {
            model: (&o.facts).into(),
            excitation_frequency_hz: o.excitation_frequency_hz,
            frequency_ratio: o.frequency_ratio,
            rms_x_m: (&o.rms_x_m).into(),
            rms_y_m: (&o.rms_y_m).into(),
            gain: o.gain_mode1,
            gain_all_modes: o.gain_all_modes,
            members: o.members.iter().map(Into::into).collect(),
            time_series: TimeSeriesDoc { t_s: f.t_s.clone(), tip_x_m: f.tip_m[0].clone(), tip_y_m: f.tip_m[1].clone() },
            balls: f
                .balls
                .iter()
                .enumerate()
                .map(|(j, b)| BallDoc {
                    position_from_tip_m: o.facts.ball_positions_from_tip_m.get(j).copied().unwrap_or(0.0),
                    trajectory_class: o.ball_classes[j],
                    impacts_measured: b.impacts_measured,
                    impacts_total: b.impacts_total,
                    contact_fraction: b.contact_fraction,
                    mean_impact_speed_m_s: b.mean_impact_speed_m_s,
                    max_impact_speed_m_s: b.max_impact_speed_m_s,
                    floored_onsets: b.floored_onsets,
                    impact_axis_concentration: b.impact_axis_concentration,
                    impact_axis_deg: b.impact_axis_rad.to_degrees(),
                    trajectory_x_m: f.ball_rel_m[j].iter().map(|r| r[0]).collect(),
                    trajectory_y_m: f.ball_rel_m[j].iter().map(|r| r[1]).collect(),
                })
                .collect(),
            energy: EnergyDoc {
                external_work_j: l.external_work_j,
                modal_damping_loss_j: l.modal_damping_loss_j,
                contact_dissipation_j: l.contact_dissipation_j,
                friction_loss_j: l.friction_loss_j,
                delta_bar_energy_j: l.delta_bar_energy_j,
                delta_ball_energy_j: l.delta_ball_energy_j,
                delta_contact_elastic_j: l.delta_contact_elastic_j,
                balance_residual_j: l.balance_residual_j,
                balance_relative_error: l.balance_relative_error,
            },
            solver: (&f.solver).into(),
        }
    }
}

/// A resonance peak.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct PeakDoc {
    /// |G|max.
    pub gain: f64,
    /// Ω/ω1 at the peak.
    pub frequency_ratio: f64,
    /// From Eq. (52).
    pub zeta_eq: f64,
    /// Bootstrap standard error over ensemble members.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zeta_eq_std: Option<f64>,
    /// Half-power bandwidth estimate where both −3 dB points lie inside the sweep.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub half_power_zeta: Option<f64>,
    pub grid_gain: f64,
    pub grid_frequency_ratio: f64,
    /// `sdof_fit` (vertex of 1/|G|² quadratic in Ω²), `grid_max`, or `located_max` (a peak search: the larger of
    /// the grid maximum and the three-point vertex around it).
    pub method: String,
}

impl From<&Peak> for PeakDoc {
    fn from(p: &Peak) -> Self {
        PeakDoc {
            gain: p.gain,
            frequency_ratio: p.frequency_ratio,
            zeta_eq: p.zeta_eq,
            zeta_eq_std: p.zeta_eq_std,
            half_power_zeta: p.half_power_zeta,
            grid_gain: p.grid_gain,
            grid_frequency_ratio: p.grid_frequency_ratio,
            method: if p.fitted { "sdof_fit".into() } else { "grid_max".into() },
        }
    }
}

/// One frequency point of a sweep.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct SweepPointDoc {
    pub frequency_ratio: f64,
    pub frequency_hz: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rms_x_m: Option<StatsDoc>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rms_y_m: Option<StatsDoc>,
    /// |G| of the damped bar over the ensemble.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gain: Option<StatsDoc>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gain_all_modes: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub standard_rms_x_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub standard_gain: Option<f64>,
    /// First-harmonic receptance X/F_x of the damped bar [m/N], ensemble mean of the members' complex values:
    /// real and imaginary parts (the FRF's phase, which `gain` — an RMS ratio — does not carry).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub receptance_real_m_n: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub receptance_imag_m_n: Option<f64>,
    /// The same for the standard bar.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub standard_receptance_real_m_n: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub standard_receptance_imag_m_n: Option<f64>,
    pub max_ledger_error: f64,
    pub max_settling_spread: f64,
    pub contacts: u64,
}

/// Result of a `frf_sweep` job.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct FrfSweepResultDoc {
    pub model: ImpactModelDoc,
    pub points: Vec<SweepPointDoc>,
    /// Damped bar's peak (the standard bar's without a damper).
    pub peak: PeakDoc,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub standard_peak: Option<PeakDoc>,
    /// ζ_eq(damped) / ζ(standard), when both exist.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zeta_ratio: Option<f64>,
    /// Most members per point.
    pub ensemble: usize,
    /// How a peak search located `peak` (absent for a grid).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak_search: Option<Box<PeakSearchResultDoc>>,
    /// With a peak search: the SDOF fit (1/|G|² quadratic in Ω²) over its points, a shape diagnostic beside the
    /// located maximum.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sdof_fit: Option<Box<PeakDoc>>,
}

/// How a peak search ended.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct PeakSearchResultDoc {
    /// Standard error of the ensemble-mean |G| at the maximum.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gain_standard_error: Option<f64>,
    pub members_at_peak: usize,
    /// Ω/ω1 distance from the maximum to its farther evaluated neighbour.
    pub local_spacing_ratio: f64,
    /// ζ_eq at the one-sided 95 % upper bound of the peak gain (|G| + 1.645 SE): what stability and safe depth use.
    pub zeta_eq_safe: f64,
    /// The standard-error target was met (`false`: the ensemble limit was reached first).
    pub target_met: bool,
    /// The maximum is an end of the searched range: the peak may lie outside it.
    pub at_range_edge: bool,
    pub runs: usize,
    pub rounds: usize,
}

impl From<&FrfSweepOutput> for FrfSweepResultDoc {
    fn from(o: &FrfSweepOutput) -> Self {
        let has_damper = o.points.first().is_some_and(|p| p.gain.is_some());
        FrfSweepResultDoc {
            model: (&o.facts).into(),
            points: o
                .points
                .iter()
                .map(|p| SweepPointDoc {
                    frequency_ratio: p.frequency_ratio,
                    frequency_hz: p.frequency_hz,
                    rms_x_m: p.rms_x_m.as_ref().map(Into::into),
                    rms_y_m: p.rms_y_m.as_ref().map(Into::into),
                    gain: p.gain.as_ref().map(Into::into),
                    gain_all_modes: p.gain_all_modes_mean,
                    standard_rms_x_m: p.standard_rms_x_m,
                    standard_gain: p.standard_gain,
                    receptance_real_m_n: p.receptance_m_per_n.map(|g| g.re),
                    receptance_imag_m_n: p.receptance_m_per_n.map(|g| g.im),
                    standard_receptance_real_m_n: p.standard_receptance_m_per_n.map(|g| g.re),
                    standard_receptance_imag_m_n: p.standard_receptance_m_per_n.map(|g| g.im),
                    max_ledger_error: p.max_ledger_error,
                    max_settling_spread: p.max_settling_spread,
                    contacts: p.contacts,
                })
                .collect(),
            peak: PeakDoc {
                method: if o.search.is_some() { "located_max".into() } else { PeakDoc::from(&o.peak).method },
                ..(&o.peak).into()
            },
            standard_peak: o.standard_peak.as_ref().map(Into::into),
            zeta_ratio: match (&o.standard_peak, has_damper) {
                (Some(s), true) => Some(o.peak.zeta_eq / s.zeta_eq),
                _ => None,
            },
            ensemble: o.ensemble,
            peak_search: o.search.as_ref().map(|pk| {
                Box::new(PeakSearchResultDoc {
                    gain_standard_error: pk.gain_standard_error,
                    members_at_peak: pk.members_at_peak,
                    local_spacing_ratio: pk.local_spacing_ratio,
                    zeta_eq_safe: pk.zeta_eq_safe,
                    target_met: pk.target_met,
                    at_range_edge: pk.at_range_edge,
                    runs: pk.runs,
                    rounds: pk.rounds,
                })
            }),
            sdof_fit: o.search.as_ref().map(|_| {
                let ratios: Vec<f64> = o.points.iter().map(|p| p.frequency_ratio).collect();
                let mean: Vec<f64> = o.points.iter().map(|p| p.gain.map_or(0.0, |g| g.mean)).collect();
                Box::new((&find_peak(&ratios, &mean)).into())
            }),
        }
    }
}
